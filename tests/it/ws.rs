//! The WebSocket: the same rules as HTTP, error frames that keep the socket open, the frame
//! limit, games played half over HTTP and half over the socket, Close frames on shutdown.

use crate::common::{Socket, TestApp, connect};
use futures_util::{SinkExt, StreamExt};
use lowerbound_client::{Client, Outcome};
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

async fn next_json(socket: &mut Socket) -> Value {
    loop {
        match socket.next().await.expect("a frame").expect("no error") {
            Message::Text(t) => return serde_json::from_str(t.as_str()).unwrap(),
            Message::Close(frame) => return json!({"closed": frame.map(|f| f.code.to_string())}),
            _ => continue,
        }
    }
}

async fn send(socket: &mut Socket, frame: Value) -> Value {
    socket.send(Message::text(frame.to_string())).await.unwrap();
    next_json(socket).await
}

#[tokio::test]
async fn the_socket_follows_the_http_rules_and_survives_bad_frames() {
    let app = TestApp::start().await;
    let game = app
        .create("grid/map@1", json!({"rows": ["S..", "..."]}))
        .await;
    let mut ws = connect(&app, &game).await;
    let r = send(&mut ws, json!({"type": "move", "seq": 0, "moves": "E"})).await;
    assert_eq!(
        (r["type"].as_str(), r["seq"].as_u64()),
        (Some("observation"), Some(1))
    );
    // The same request again: the same reply, nothing applied twice.
    let again = send(&mut ws, json!({"type": "move", "seq": 0, "moves": "E"})).await;
    assert_eq!(again, r);
    for (frame, code) in [
        (
            json!({"type": "move", "seq": 7, "moves": "E"}),
            "seq_mismatch",
        ),
        (
            json!({"type": "move", "seq": 1, "moves": "Q"}),
            "validation_failed",
        ),
        (json!({"type": "hello"}), "validation_failed"),
        (
            json!({"type": "move", "seq": 1, "moves": "NE"}),
            "illegal_move",
        ),
    ] {
        let e = send(&mut ws, frame.clone()).await;
        assert_eq!(e["type"], "error", "{frame}: {e}");
        assert_eq!(e["problem"]["code"], code, "{frame}: {e}");
    }
    let e = {
        ws.send(Message::text("{not json")).await.unwrap();
        next_json(&mut ws).await
    };
    assert_eq!(e["problem"]["code"], "validation_failed");
    ws.send(Message::binary(vec![1, 2, 3])).await.unwrap();
    assert_eq!(
        next_json(&mut ws).await["problem"]["code"],
        "unsupported_media_type"
    );
    // Still playing: the illegal N above applied nothing, so seq is 1.
    let r = send(&mut ws, json!({"type": "move", "seq": 1, "moves": "ES"})).await;
    assert_eq!(r["seq"], 2, "{r}");
    // A frame over the limit is refused: the server says so in a close frame, 1009 (message
    // too big) with the limit as its reason.
    let huge = json!({"type": "move", "seq": 2, "moves": "W".repeat(64 * 1024)});
    let _ = ws.send(Message::text(huge.to_string())).await;
    match ws.next().await {
        Some(Ok(Message::Close(Some(frame)))) => {
            assert_eq!(u16::from(frame.code), 1009, "{frame:?}");
            assert!(frame.reason.contains("16384 bytes"), "{frame:?}");
        }
        other => panic!("expected a close frame 1009, got {other:?}"),
    }
    // The game is intact and goes on over HTTP.
    let (st, _, snap) = app
        .get(&format!("/v1/games/{}", game["id"].as_str().unwrap()))
        .await;
    assert_eq!(
        (st, snap["seq"].as_u64(), snap["steps"].as_u64()),
        (200, Some(2), Some(3))
    );
    app.stop().await;
}

#[tokio::test]
async fn a_bad_token_is_refused_before_the_upgrade() {
    let app = TestApp::start().await;
    let game = app.create("grid/map@1", json!({"rows": ["S."]})).await;
    let url = format!(
        "{}/v1/games/{}/ws?token=wrong",
        app.url.replace("http://", "ws://"),
        game["id"].as_str().unwrap()
    );
    let err = tokio_tungstenite::connect_async(url).await.unwrap_err();
    assert!(err.to_string().contains("401"), "{err}");
    app.stop().await;
}

#[tokio::test]
async fn half_over_http_half_over_the_socket_then_resume_after_a_disconnect() {
    let app = TestApp::start().await;
    let client = Client::new(&app.url);
    let mut session = client
        .create(&json!({"adversary": "grid/map@1", "params": {"rows": ["S...", "...."]}}))
        .await
        .unwrap();
    assert!(matches!(
        session.send(json!("EE")).await.unwrap(),
        Outcome::Reply(_)
    ));
    session.connect_websocket().await.unwrap();
    assert!(matches!(
        session.send(json!("E")).await.unwrap(),
        Outcome::Reply(_)
    ));
    // The client crashes: a new one resumes from the snapshot with the token.
    let (id, token) = (session.id.clone(), session.token.clone());
    drop(session);
    let mut resumed = client.resume(&id, &token).await.unwrap();
    assert_eq!(resumed.seq, 2);
    resumed.connect_websocket().await.unwrap();
    match resumed.send(json!("SWWW")).await.unwrap() {
        Outcome::Reply(r) => assert_eq!(r["status"], "running"),
        Outcome::Illegal(p) => panic!("{p}"),
    }
    match resumed.send(json!("N")).await.unwrap() {
        Outcome::Reply(r) => {
            assert_eq!(r["status"], "finished");
            assert_eq!(r["result"]["steps"], 8);
            assert_eq!(r["result"]["ratio"]["num"], 1);
        }
        Outcome::Illegal(p) => panic!("{p}"),
    }
    // A move after the end, over the socket: an error frame, game_finished.
    let err = resumed.send(json!("E")).await.unwrap_err();
    assert_eq!(err.code(), Some("game_finished"));
    app.stop().await;
}

#[tokio::test]
async fn shutdown_sends_a_close_frame_to_open_sockets() {
    let app = TestApp::start().await;
    let game = app.create("grid/map@1", json!({"rows": ["S."]})).await;
    let mut ws = connect(&app, &game).await;
    let waiter = tokio::spawn(async move { next_json(&mut ws).await });
    app.stop().await;
    let frame = waiter.await.unwrap();
    assert_eq!(frame["closed"], "1001", "{frame}");
}

#[tokio::test]
async fn frames_sent_without_waiting_are_answered_in_order_and_stored() {
    let app = TestApp::start().await;
    let game = app.create("grid/map@1", json!({"rows": ["S....."]})).await;
    let mut ws = connect(&app, &game).await;
    // Five frames in one go (they reach the server together): four moves and, in the middle,
    // a frame that is not JSON; then a stale seq.
    let frames = [
        json!({"type": "move", "seq": 0, "moves": "E"}).to_string(),
        json!({"type": "move", "seq": 1, "moves": "E"}).to_string(),
        "not json".to_string(),
        json!({"type": "move", "seq": 2, "moves": "EE"}).to_string(),
        json!({"type": "move", "seq": 1, "moves": "W"}).to_string(),
    ];
    for frame in frames {
        ws.feed(Message::text(frame)).await.unwrap();
    }
    ws.flush().await.unwrap();
    let mut replies = Vec::new();
    for _ in 0..5 {
        replies.push(next_json(&mut ws).await);
    }
    let summary: Vec<(Option<&str>, Option<u64>, Option<&str>)> = replies
        .iter()
        .map(|r| {
            (
                r["type"].as_str(),
                r["seq"].as_u64(),
                r["problem"]["code"].as_str(),
            )
        })
        .collect();
    assert_eq!(
        summary,
        [
            (Some("observation"), Some(1), None),
            (Some("observation"), Some(2), None),
            (Some("error"), None, Some("validation_failed")),
            (Some("observation"), Some(3), None),
            (Some("error"), None, Some("seq_mismatch")),
        ]
    );
    assert_eq!(replies[3]["observation"]["position"], json!([4, 0]));
    // Every acknowledged request is in the replay, once and in order.
    let replay = lowerbound_client::http_client()
        .get(format!(
            "{}/v1/games/{}/replay",
            app.url,
            game["id"].as_str().unwrap()
        ))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    let seqs: Vec<u64> = replay
        .lines()
        .skip(1)
        .map(|l| {
            serde_json::from_str::<Value>(l).unwrap()["seq"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(seqs, [0, 1, 2]);
    app.stop().await;
}

/// The handshake headers the document declares are what the server reads: `Connection`
/// holding `upgrade` in any case, `Upgrade` equal to `websocket` in any case, version 13, and a
/// key of any form. Anything else is a 400 before the upgrade.
#[tokio::test]
async fn the_handshake_the_document_declares_is_the_one_the_server_takes() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let app = TestApp::start().await;
    let (status, _, created) = app
        .call(
            reqwest::Method::POST,
            "/v1/games",
            Some(json!({"adversary": "grid/corridor-2@1"})),
            None,
        )
        .await;
    assert_eq!(status, 201);
    let path = format!(
        "/v1/games/{}/ws?token={}",
        created["id"].as_str().unwrap(),
        created["token"].as_str().unwrap()
    );
    let addr = app.url.trim_start_matches("http://").to_string();
    let handshake = |connection: &str, upgrade: &str, version: &str, key: &str| {
        format!(
            "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: {connection}\r\nUpgrade: {upgrade}\r\n\
             Sec-WebSocket-Version: {version}\r\nSec-WebSocket-Key: {key}\r\n\r\n"
        )
    };
    let status_of = |request: String| {
        let addr = addr.clone();
        async move {
            let mut stream = tokio::net::TcpStream::connect(&addr).await.unwrap();
            stream.write_all(request.as_bytes()).await.unwrap();
            let mut buf = [0u8; 64];
            let n = stream.read(&mut buf).await.unwrap();
            let head = String::from_utf8_lossy(&buf[..n]).to_string();
            head.split_whitespace()
                .nth(1)
                .unwrap_or_default()
                .to_string()
        }
    };
    for (connection, upgrade, version, key, expected) in [
        (
            "Upgrade",
            "websocket",
            "13",
            "dGhlIHNhbXBsZSBub25jZQ==",
            "101",
        ),
        ("keep-alive, UPGRADE", "WebSocket", "13", "\"&o", "101"),
        (
            "keep-alive",
            "websocket",
            "13",
            "dGhlIHNhbXBsZSBub25jZQ==",
            "400",
        ),
        (
            "Upgrade",
            "websocket2",
            "13",
            "dGhlIHNhbXBsZSBub25jZQ==",
            "400",
        ),
        (
            "Upgrade",
            "websocket",
            "12",
            "dGhlIHNhbXBsZSBub25jZQ==",
            "400",
        ),
    ] {
        assert_eq!(
            status_of(handshake(connection, upgrade, version, key)).await,
            expected,
            "Connection: {connection}, Upgrade: {upgrade}, version {version}, key {key}"
        );
    }
    let doc: Value = serde_json::from_str(&lowerbound::openapi_json()).unwrap();
    let params = doc["paths"]["/v1/games/{id}/ws"]["get"]["parameters"]
        .as_array()
        .unwrap();
    for name in [
        "Connection",
        "Upgrade",
        "Sec-WebSocket-Version",
        "Sec-WebSocket-Key",
    ] {
        assert!(
            params
                .iter()
                .any(|p| p["name"] == name && p["in"] == "header" && p["required"] == true),
            "{name} is not a required header of the socket route"
        );
    }
    app.stop().await;
}
