//! Tokens: a game moves only with its own token, and no token ever reaches the log, a
//! snapshot, a replay, a result or a picture. The server's whole tracing output, at every
//! level, is captured while games are played over HTTP and the WebSocket, in a child process
//! that runs this test alone.

use crate::common::{TestApp, assert_problem};
use futures_util::{SinkExt, StreamExt};
use reqwest::Method;
use serde_json::{Value, json};
use std::sync::{Arc, Mutex};
use tokio_tungstenite::tungstenite::Message;

/// Everything the subscriber writes.
#[derive(Clone, Default)]
struct Captured(Arc<Mutex<Vec<u8>>>);

impl std::io::Write for Captured {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[tokio::test]
async fn tokens_move_only_their_game_and_are_never_logged_or_shown() {
    // The capture is the process's global subscriber, the only one that sees the server's
    // every thread; in a process shared with other tests it would also take in, and slow
    // down, all of theirs.
    if !crate::common::alone(
        module_path!(),
        "tokens_move_only_their_game_and_are_never_logged_or_shown",
    ) {
        return;
    }
    let log = Captured::default();
    let writer = log.clone();
    tracing_subscriber::fmt()
        // Everything the server side logs; the test's own clients (which do put the token in
        // the URL they request) are left out.
        .with_env_filter(tracing_subscriber::EnvFilter::new(
            "trace,tungstenite::handshake::client=off,reqwest=off,hyper_util::client=off",
        ))
        .with_writer(move || writer.clone())
        .with_ansi(false)
        .init();
    let app = TestApp::start().await;
    let a = app.create("grid/map@1", json!({"rows": ["S..."]})).await;
    let b = app.create("grid/corridor-2@1", json!({"q": 3})).await;
    let token_a = a["token"].as_str().unwrap();
    let token_b = b["token"].as_str().unwrap();
    assert_ne!(token_a, token_b);
    let moves_b = format!("/v1/games/{}/moves", b["id"].as_str().unwrap());
    let body = json!({"seq": 0, "moves": "E"});
    // Another game's token, a prefix, a case change, none: refused, nothing applied.
    for wrong in [
        Some(token_a.to_string()),
        Some(token_b[..token_b.len() - 1].to_string()),
        Some(token_b.to_uppercase()),
        Some(format!("{token_b}0")),
        None,
    ] {
        let resp = app
            .call(Method::POST, &moves_b, Some(body.clone()), wrong.as_deref())
            .await;
        assert_problem(&resp, 401, "unauthorized");
    }
    let ws_url = |game: &Value, token: &str| {
        format!(
            "{}/v1/games/{}/ws?token={token}",
            app.url.replace("http://", "ws://"),
            game["id"].as_str().unwrap()
        )
    };
    assert!(
        tokio_tungstenite::connect_async(ws_url(&b, token_a))
            .await
            .is_err()
    );
    let (_, _, snap) = app
        .get(&format!("/v1/games/{}", b["id"].as_str().unwrap()))
        .await;
    assert_eq!(snap["seq"], 0, "a wrong token moved the game");
    // The right tokens play: a over HTTP to its end, b over the WebSocket.
    let (st, _, _) = app.moves(&a, 0, json!("EEEWWW")).await;
    assert_eq!(st, 200);
    let (mut ws, _) = tokio_tungstenite::connect_async(ws_url(&b, token_b))
        .await
        .unwrap();
    ws.send(Message::text(
        json!({"type": "move", "seq": 0, "moves": "E"}).to_string(),
    ))
    .await
    .unwrap();
    let reply = ws.next().await.unwrap().unwrap();
    assert!(
        reply.to_text().unwrap().contains("observation"),
        "{reply:?}"
    );
    ws.close(None).await.unwrap();
    let mut shown = String::new();
    for g in [&a, &b] {
        let id = g["id"].as_str().unwrap();
        for path in ["", "/replay", "/result", "/picture.svg"] {
            let res = app
                .http
                .get(format!("{}/v1/games/{id}{path}", app.url))
                .send()
                .await
                .unwrap();
            shown.push_str(&res.text().await.unwrap());
        }
    }
    app.stop().await;
    let logged = String::from_utf8(log.0.lock().unwrap().clone()).unwrap();
    assert!(
        !logged.is_empty(),
        "the capture saw nothing: the test would prove nothing"
    );
    for token in [token_a, token_b] {
        if let Some(line) = logged.lines().find(|l| l.contains(token)) {
            panic!("a token is in the log: {}", line.replace(token, "<TOKEN>"));
        }
        assert!(!shown.contains(token), "a token is shown by a GET");
        // Nor its first half (a truncated or split token is a leak too).
        assert!(
            !logged.contains(&token[..token.len() / 2]),
            "half a token is in the log"
        );
    }
    assert!(shown.contains("\"result\""), "the replay was read");
}
