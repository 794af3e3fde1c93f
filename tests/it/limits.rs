//! Limits: moves per request, commands and digits per line request, running games per client,
//! requests per second per address, messages per second per WebSocket, slow and idle clients.
//! Every over-limit case gets its problem code (never a 5xx) and changes no game.

use crate::common::{Socket, TestApp, assert_problem, connect};
use futures_util::{SinkExt, StreamExt};
use lowerbound::Limits;
use reqwest::Method;
use serde_json::{Value, json};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_tungstenite::tungstenite::Message;

fn no_rate_limits() -> Limits {
    Limits {
        requests_per_second: 0,
        ws_messages_per_second: 0,
        ..Limits::default()
    }
}

#[tokio::test]
async fn line_requests_over_the_command_or_digit_limit_change_nothing() {
    let app = TestApp::start().await;
    let game = app.create("line/door@1", json!({})).await;
    let before = app.snapshot(&game).await;
    let step = json!({"dir": "+", "length": "1"});
    let too_many = Value::Array(vec![step.clone(); 1001]);
    let digits = |n: usize| json!([{"dir": "+", "length": "1".repeat(n)}]);
    for moves in [too_many, digits(65), json!([]), json!([{"dir": "+"}])] {
        let resp = app.moves(&game, 0, moves).await;
        let p = assert_problem(&resp, 400, "validation_failed");
        assert!(p["detail"].as_str().unwrap().len() > 20, "{p}");
        assert_eq!(app.snapshot(&game).await, before);
    }
    // At the limits themselves the request is taken.
    let (st, _, body) = app.moves(&game, 0, digits(64)).await;
    assert!(st == 200 || st == 422, "{st} {body}");
    let (st, _, body) = app.moves(&game, 1, Value::Array(vec![step; 1000])).await;
    assert!(st == 200 || st == 422 || st == 410, "{st} {body}");
    app.stop().await;
}

#[tokio::test]
async fn requests_over_the_rate_get_429_with_retry_after_and_change_nothing() {
    let app = TestApp::start_with_limits(Limits {
        requests_per_second: 1,
        request_burst: 3,
        ..Limits::default()
    })
    .await;
    let game = app.create("grid/map@1", json!({"rows": ["S.."]})).await; // 1
    let before = app.snapshot(&game).await; // 2
    assert_eq!(app.snapshot(&game).await, before); // 3
    let resp = app.moves(&game, 0, json!("E")).await; // over the burst
    let p = assert_problem(&resp, 429, "rate_limited");
    assert!(p["retry_after"].as_u64().is_some_and(|s| s >= 1), "{p}");
    let res = app
        .http
        .get(format!("{}/v1/adversaries", app.url))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status().as_u16(), 429);
    let retry: u64 = res.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!((1..=2).contains(&retry), "Retry-After {retry}");
    // After the wait the client is served again, and the refused move was never applied.
    tokio::time::sleep(Duration::from_millis(1100)).await;
    let after = app.snapshot(&game).await;
    assert_eq!(after["seq"], 0);
    assert_eq!(after, before);
    app.stop().await;
}

#[tokio::test]
async fn a_client_may_hold_only_so_many_running_games() {
    let app = TestApp::start_with_limits(Limits {
        live_games_per_client: 2,
        ..no_rate_limits()
    })
    .await;
    let a = app.create("grid/map@1", json!({"rows": ["S."]})).await;
    let _b = app.create("grid/map@1", json!({"rows": ["S."]})).await;
    let create = || {
        app.call(
            Method::POST,
            "/v1/games",
            Some(json!({"adversary": "grid/map@1", "params": {"rows": ["S."]}})),
            None,
        )
    };
    let resp = create().await;
    let p = assert_problem(&resp, 429, "too_many_games");
    assert!(p["detail"].as_str().unwrap().contains('2'), "{p}");
    let res = app
        .http
        .post(format!("{}/v1/games", app.url))
        .json(&json!({"adversary": "grid/map@1", "params": {"rows": ["S."]}}))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status().as_u16(), 429);
    assert!(res.headers().contains_key("retry-after"));
    // Ending a game gives its place back.
    let (st, _, body) = app.moves(&a, 0, json!("EW")).await;
    assert_eq!(
        (st, body["status"].as_str()),
        (200, Some("finished")),
        "{body}"
    );
    let (st, _, body) = create().await;
    assert_eq!(st, 201, "{body}");
    assert_problem(&create().await, 429, "too_many_games");
    app.stop().await;
}

async fn next_text(ws: &mut Socket) -> Value {
    loop {
        match ws.next().await.expect("a frame").expect("no error") {
            Message::Text(t) => return serde_json::from_str(t.as_str()).unwrap(),
            Message::Close(c) => panic!("closed: {c:?}"),
            _ => continue,
        }
    }
}

#[tokio::test]
async fn websocket_messages_over_the_rate_are_refused_and_apply_nothing() {
    let app = TestApp::start_with_limits(Limits {
        ws_messages_per_second: 1,
        ws_message_burst: 2,
        ..no_rate_limits()
    })
    .await;
    let game = app.create("grid/map@1", json!({"rows": ["S...."]})).await;
    let mut ws = connect(&app, &game).await;
    for seq in 0..3u64 {
        ws.send(Message::text(
            json!({"type": "move", "seq": seq, "moves": "E"}).to_string(),
        ))
        .await
        .unwrap();
    }
    assert_eq!(next_text(&mut ws).await["seq"], 1);
    assert_eq!(next_text(&mut ws).await["seq"], 2);
    let refused = next_text(&mut ws).await;
    assert_eq!(refused["type"], "error", "{refused}");
    assert_eq!(refused["problem"]["code"], "rate_limited", "{refused}");
    assert_eq!(refused["problem"]["status"], 429, "{refused}");
    assert!(
        refused["problem"]["retry_after"]
            .as_u64()
            .is_some_and(|s| s >= 1)
    );
    assert_eq!(app.snapshot(&game).await["seq"], 2);
    // The socket stays open and, after the wait, plays on.
    tokio::time::sleep(Duration::from_millis(1100)).await;
    ws.send(Message::text(
        json!({"type": "move", "seq": 2, "moves": "E"}).to_string(),
    ))
    .await
    .unwrap();
    assert_eq!(next_text(&mut ws).await["seq"], 3);
    app.stop().await;
}

#[tokio::test]
async fn a_silent_websocket_is_closed_and_a_live_one_is_kept() {
    let app = TestApp::start_with_limits(Limits {
        ws_idle_timeout: Duration::from_millis(800),
        ..no_rate_limits()
    })
    .await;
    let game = app.create("grid/map@1", json!({"rows": ["S.."]})).await;
    // A client that reads (and so answers the server's Pings) stays connected.
    let mut live = connect(&app, &game).await;
    let kept = tokio::time::timeout(Duration::from_millis(2000), async {
        loop {
            match live.next().await {
                Some(Ok(Message::Ping(_))) => continue,
                other => return other,
            }
        }
    })
    .await;
    assert!(kept.is_err(), "the answering socket was closed: {kept:?}");
    live.send(Message::text(
        json!({"type": "move", "seq": 0, "moves": "E"}).to_string(),
    ))
    .await
    .unwrap();
    assert_eq!(next_text(&mut live).await["seq"], 1);
    // A client that never reads is closed once the idle time has passed twice over at most.
    let mut silent = connect(&app, &game).await;
    tokio::time::sleep(Duration::from_millis(2000)).await;
    let close = tokio::time::timeout(Duration::from_secs(2), async {
        loop {
            match silent.next().await {
                Some(Ok(Message::Close(frame))) => return frame.map(|f| u16::from(f.code)),
                Some(Ok(_)) => continue,
                other => panic!("no Close frame: {other:?}"),
            }
        }
    })
    .await
    .expect("the silent socket was closed");
    assert_eq!(close, Some(1008));
    app.stop().await;
}

/// Whether the server closes `stream` within `within`, reading and discarding what it sends.
async fn closed_within(stream: &mut tokio::net::TcpStream, within: Duration) -> (bool, String) {
    let mut seen = Vec::new();
    let mut buf = [0u8; 4096];
    let ended = tokio::time::timeout(within, async {
        loop {
            match stream.read(&mut buf).await {
                Ok(0) | Err(_) => return,
                Ok(n) => seen.extend_from_slice(&buf[..n]),
            }
        }
    })
    .await
    .is_ok();
    (ended, String::from_utf8_lossy(&seen).into_owned())
}

fn slow_limits() -> Limits {
    Limits {
        header_read_timeout: Duration::from_millis(1000),
        body_read_timeout: Duration::from_millis(1000),
        ..no_rate_limits()
    }
}

#[tokio::test]
async fn a_client_dripping_its_headers_is_cut_off() {
    let app = TestApp::start_with_limits(slow_limits()).await;
    let addr = app.url.trim_start_matches("http://").to_string();
    let mut stream = tokio::net::TcpStream::connect(&addr).await.unwrap();
    let started = Instant::now();
    let drip = async {
        for b in b"GET /v1/adversaries HTTP/1.1\r\nHost: x\r\nX-Slow: "
            .iter()
            .cycle()
        {
            if stream.write_all(&[*b]).await.is_err() {
                return;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    };
    // The drip would go on for ever: the server must end it.
    let ended = tokio::time::timeout(Duration::from_secs(5), drip)
        .await
        .is_ok();
    let (closed, _) = closed_within(&mut stream, Duration::from_secs(5)).await;
    assert!(ended || closed, "the dripping client was not cut off");
    assert!(
        started.elapsed() < Duration::from_secs(3),
        "{:?}",
        started.elapsed()
    );
    // A connection that sends nothing at all is closed too.
    let mut idle = tokio::net::TcpStream::connect(&addr).await.unwrap();
    let started = Instant::now();
    let (closed, _) = closed_within(&mut idle, Duration::from_secs(4)).await;
    assert!(closed, "the idle connection stayed open");
    assert!(started.elapsed() >= Duration::from_millis(900));
    // Ordinary clients are unaffected.
    assert_eq!(app.get("/v1/adversaries").await.0, 200);
    app.stop().await;
}

#[tokio::test]
async fn a_client_dripping_its_body_gets_408_and_its_move_is_not_applied() {
    let app = TestApp::start_with_limits(slow_limits()).await;
    let game = app.create("grid/map@1", json!({"rows": ["S.."]})).await;
    let before = app.snapshot(&game).await;
    let addr = app.url.trim_start_matches("http://").to_string();
    let mut stream = tokio::net::TcpStream::connect(&addr).await.unwrap();
    let body = json!({"seq": 0, "moves": "E"}).to_string();
    let head = format!(
        "POST /v1/games/{}/moves HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {}\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        game["id"].as_str().unwrap(),
        game["token"].as_str().unwrap(),
        body.len() + 1000
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    let started = Instant::now();
    let drip = async {
        for b in body.bytes().chain(std::iter::repeat(b' ')) {
            if stream.write_all(&[b]).await.is_err() {
                return;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    };
    let _ = tokio::time::timeout(Duration::from_secs(4), drip).await;
    let (_, answer) = closed_within(&mut stream, Duration::from_secs(3)).await;
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains("request_timeout"), "{answer}");
    assert!(
        started.elapsed() < Duration::from_secs(4),
        "{:?}",
        started.elapsed()
    );
    assert_eq!(app.snapshot(&game).await, before);
    app.stop().await;
}

#[tokio::test]
async fn graceful_shutdown_still_closes_sockets_with_1001_under_the_new_accept_loop() {
    let app = TestApp::start_with_limits(slow_limits()).await;
    let game = app.create("grid/map@1", json!({"rows": ["S.."]})).await;
    let mut ws = connect(&app, &game).await;
    let url = app.url.clone();
    let stopping = tokio::spawn(app.stop());
    let close = tokio::time::timeout(Duration::from_secs(5), async {
        loop {
            match ws.next().await {
                Some(Ok(Message::Close(frame))) => return frame.map(|f| u16::from(f.code)),
                Some(Ok(_)) => continue,
                other => panic!("no Close frame: {other:?}"),
            }
        }
    })
    .await
    .expect("a Close frame");
    assert_eq!(close, Some(1001));
    tokio::time::timeout(Duration::from_secs(5), stopping)
        .await
        .expect("the server stopped")
        .unwrap();
    assert!(
        lowerbound_client::http_client()
            .get(format!("{url}/v1/adversaries"))
            .send()
            .await
            .is_err()
    );
}
