//! Store faults: while the store cannot write, moves and creations are refused with 503 and
//! `Retry-After`, the game in memory stays as the store has it, and play goes on once the
//! store recovers.

use crate::common::{TestApp, assert_problem};
use futures_util::{SinkExt, StreamExt};
use lowerbound::store::FaultSwitch;
use reqwest::Method;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

async fn retry_after(app: &TestApp, game: &Value, seq: u64, moves: &str) -> String {
    let res = app
        .http
        .post(format!(
            "{}/v1/games/{}/moves",
            app.url,
            game["id"].as_str().unwrap()
        ))
        .bearer_auth(game["token"].as_str().unwrap())
        .json(&json!({"seq": seq, "moves": moves}))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status().as_u16(), 503);
    res.headers()["retry-after"].to_str().unwrap().to_string()
}

#[tokio::test]
async fn a_failing_store_refuses_moves_with_503_and_play_resumes_when_it_recovers() {
    let dir = tempfile::tempdir().unwrap();
    let switch = FaultSwitch::new();
    let app = TestApp::start_with(lowerbound::Config {
        store_faults: Some(switch.clone()),
        ..lowerbound::Config::new(format!(
            "sqlite://{}?mode=rwc",
            dir.path().join("f.db").display()
        ))
    })
    .await;
    let game = app
        .create("grid/map@1", json!({"rows": ["S...", "...."]}))
        .await;
    assert_eq!(app.moves(&game, 0, json!("E")).await.0, 200);
    let before = app.snapshot(&game).await;
    switch.fail_writes(true);
    // HTTP: refused, nothing applied, the retry hint present.
    let p = assert_problem(
        &app.moves(&game, 1, json!("EE")).await,
        503,
        "store_unavailable",
    );
    assert!(
        p["detail"]
            .as_str()
            .unwrap()
            .contains("nothing was applied"),
        "{p}"
    );
    assert_eq!(retry_after(&app, &game, 1, "EE").await, "1");
    assert_eq!(app.snapshot(&game).await, before);
    // Creating a game needs the store too.
    let resp = app
        .call(
            Method::POST,
            "/v1/games",
            Some(json!({"adversary": "grid/map@1", "params": {"rows": ["S."]}})),
            None,
        )
        .await;
    assert_problem(&resp, 503, "store_unavailable");
    // The WebSocket says the same in an error frame and stays open.
    let url = format!(
        "{}/v1/games/{}/ws?token={}",
        app.url.replace("http://", "ws://"),
        game["id"].as_str().unwrap(),
        game["token"].as_str().unwrap()
    );
    let (mut ws, _) = tokio_tungstenite::connect_async(url).await.unwrap();
    let frame = json!({"type": "move", "seq": 1, "moves": "EE"}).to_string();
    ws.send(Message::text(frame.clone())).await.unwrap();
    let reply: Value = match ws.next().await.unwrap().unwrap() {
        Message::Text(t) => serde_json::from_str(t.as_str()).unwrap(),
        other => panic!("{other:?}"),
    };
    assert_eq!(reply["problem"]["code"], "store_unavailable", "{reply}");
    assert_eq!(reply["problem"]["status"], 503, "{reply}");
    assert_eq!(app.snapshot(&game).await, before);
    // Recovery: the very request that failed now goes through, once.
    switch.fail_writes(false);
    ws.send(Message::text(frame)).await.unwrap();
    let reply: Value = match ws.next().await.unwrap().unwrap() {
        Message::Text(t) => serde_json::from_str(t.as_str()).unwrap(),
        other => panic!("{other:?}"),
    };
    assert_eq!(
        (reply["type"].as_str(), reply["seq"].as_u64()),
        (Some("observation"), Some(2))
    );
    let (st, _, again) = app.moves(&game, 1, json!("EE")).await;
    assert_eq!(st, 200, "{again}");
    assert_eq!(again["seq"], 2, "the retry is answered, not applied twice");
    let lines = app.replay_lines(game["id"].as_str().unwrap()).await;
    let moves: Vec<&Value> = lines[1..].iter().map(|l| &l["moves"]).collect();
    assert_eq!(moves, [&json!("E"), &json!("EE")]);
    assert_eq!(app.snapshot(&game).await["position"], json!([3, 0]));
    app.stop().await;
}

#[tokio::test]
async fn a_read_only_sqlite_file_refuses_moves_and_the_game_resumes_when_writable() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("ro.db");
    let app = TestApp::start_on(db.clone()).await;
    let game = app.create("grid/corridor-2@1", json!({"q": 4})).await;
    assert_eq!(app.moves(&game, 0, json!("E")).await.0, 200);
    let before = app.snapshot(&game).await;
    app.stop().await;
    // The same file opened read-only: reads work, writes cannot. (File permissions would
    // not stop a root process, so the server is told to open it read-only.)
    let ro = TestApp::start_with_url(format!("sqlite://{}?mode=ro", db.display())).await;
    assert_eq!(ro.snapshot(&game).await, before);
    for _ in 0..2 {
        let p = assert_problem(
            &ro.moves(&game, 1, json!("E")).await,
            503,
            "store_unavailable",
        );
        assert!(p["detail"].as_str().unwrap().contains("retry"), "{p}");
        assert_eq!(retry_after(&ro, &game, 1, "E").await, "1");
        assert_eq!(ro.snapshot(&game).await, before, "the game changed");
    }
    ro.stop().await;
    // Writable again: the refused move is the next one, accepted.
    let rw = TestApp::start_on(db).await;
    assert_eq!(rw.snapshot(&game).await, before);
    let (st, _, body) = rw.moves(&game, 1, json!("E")).await;
    assert_eq!(st, 200, "{body}");
    assert_eq!(body["seq"], 2);
    rw.stop().await;
}
