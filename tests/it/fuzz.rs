//! Fuzzing with proptest: arbitrary bytes and arbitrary JSON to every route, arbitrary frames
//! over the WebSocket. The answer is always a 2xx or a 4xx problem+json (never a 5xx, never a
//! dropped connection), and afterwards every game is consistent: replaying its stored log
//! gives the state the server shows. `PROPTEST_CASES` raises the case counts.

use crate::common::TestApp;
use futures_util::{SinkExt, StreamExt};
use lowerbound::game::engine::Game;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(default)
}

fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        (-1e9f64..1e9).prop_map(Value::from),
        "[NESW]{0,12}".prop_map(Value::from),
        ".{0,12}".prop_map(Value::from),
        prop::sample::select(vec![
            "grid/map@1",
            "grid/corridor-2@1",
            "grid/simple-7-6@1",
            "line/door@1",
            "rays/star@1",
            "+",
            "-",
            "1/3",
            "0.25",
        ])
        .prop_map(Value::from),
    ];
    leaf.prop_recursive(3, 24, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec(
                (
                    prop::sample::select(vec![
                        "seq",
                        "moves",
                        "adversary",
                        "params",
                        "seed",
                        "player",
                        "max_steps",
                        "rows",
                        "q",
                        "blocks",
                        "dir",
                        "length",
                        "goto",
                        "type",
                        "name",
                        "x",
                    ]),
                    inner
                ),
                0..6
            )
            .prop_map(|kv| Value::Object(
                kv.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
            )),
        ]
    })
}

/// A body: raw bytes, arbitrary JSON, or a nearly valid move or creation.
fn body() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..64),
        json_value().prop_map(|v| v.to_string().into_bytes()),
        (0u64..4, "[NESWX]{0,6}")
            .prop_map(|(seq, m)| json!({"seq": seq, "moves": m}).to_string().into_bytes()),
        (0u64..4, prop::collection::vec(json_value(), 0..3))
            .prop_map(|(seq, m)| json!({"seq": seq, "moves": m}).to_string().into_bytes()),
        json_value().prop_map(|p| json!({"adversary": "grid/corridor-2@1", "params": p})
            .to_string()
            .into_bytes()),
    ]
}

#[derive(Clone, Debug)]
struct Case {
    method: reqwest::Method,
    route: usize,
    game: usize,
    content_type: Option<&'static str>,
    token: usize,
    body: Vec<u8>,
}

fn case() -> impl Strategy<Value = Case> {
    (
        prop::sample::select(vec![
            reqwest::Method::GET,
            reqwest::Method::POST,
            reqwest::Method::PUT,
            reqwest::Method::DELETE,
        ]),
        0usize..14,
        0usize..4,
        prop::sample::select(vec![
            None,
            Some("application/json"),
            Some("text/plain"),
            Some("application/problem+json"),
        ]),
        0usize..3,
        body(),
    )
        .prop_map(|(method, route, game, content_type, token, body)| Case {
            method,
            route,
            game,
            content_type,
            token,
            body,
        })
}

fn path(route: usize, id: &str) -> String {
    match route {
        0 => "/v1/adversaries".into(),
        1 => "/v1/games".into(),
        2 => format!("/v1/games/{id}"),
        3..=5 => format!("/v1/games/{id}/moves"),
        6 => format!("/v1/games/{id}/result"),
        7 => format!("/v1/games/{id}/replay"),
        8 => format!("/v1/games/{id}/picture.svg"),
        9 => "/v1/tournaments".into(),
        10 => format!("/v1/tournaments/{id}"),
        11 => "/v1/openapi.json".into(),
        12 => format!("/v1/games/{id}/ws"),
        _ => format!("/v1/{id}/%ff/../x"),
    }
}

/// Checks the served state of every game against a replay of its stored log.
async fn assert_consistent(app: &TestApp, games: &[Value]) {
    for g in games {
        let id = g["id"].as_str().unwrap();
        let mut lines = app.replay_lines(id).await.into_iter();
        let header = lines.next().unwrap();
        let spec = crate::common::replay_spec(&header);
        let (mut game, _) = Game::create(&spec).unwrap();
        let mut seq = 0u64;
        for line in lines.filter(|l| l.get("moves").is_some()) {
            let applied = game
                .apply(&game.parse_moves(&line["moves"]).unwrap())
                .applied;
            assert_eq!(applied as u64, line["applied"].as_u64().unwrap(), "{line}");
            seq += 1;
        }
        let (st, _, snap) = app.get(&format!("/v1/games/{id}")).await;
        assert_eq!(st, 200);
        assert_eq!(snap["seq"], seq, "{snap}");
        assert_eq!(snap["status"], game.status().as_str());
        for (k, v) in game.snapshot().as_object().unwrap() {
            assert_eq!(&snap[k], v, "game {id}: {k} differs from its replay");
        }
    }
}

#[test]
fn any_request_to_any_route_gets_a_2xx_or_a_4xx_problem() {
    let rt = tokio::runtime::Runtime::new().unwrap();
    let app = rt.block_on(TestApp::start());
    let games: Vec<Value> = rt.block_on(async {
        vec![
            app.create("grid/map@1", json!({"rows": ["S...", "..#.", "...."]}))
                .await,
            app.create("grid/corridor-2@1", json!({"q": 3})).await,
            app.create("line/door@1", json!({})).await,
            app.create("rays/star@1", json!({})).await,
        ]
    });
    let mut runner = TestRunner::new(Config {
        cases: cases(256),
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&case(), |c| {
            let game = &games[c.game];
            let id = game["id"].as_str().unwrap();
            let mut req = app
                .http
                .request(
                    c.method.clone(),
                    format!("{}{}", app.url, path(c.route, id)),
                )
                .body(c.body.clone());
            if let Some(ct) = c.content_type {
                req = req.header("content-type", ct);
            }
            match c.token {
                0 => {}
                1 => req = req.bearer_auth(game["token"].as_str().unwrap()),
                _ => req = req.bearer_auth("0123456789abcdef"),
            }
            let (status, ctype, text) = rt.block_on(async {
                let res = req
                    .send()
                    .await
                    .expect("an answer, not a dropped connection");
                let status = res.status().as_u16();
                let ctype = res
                    .headers()
                    .get("content-type")
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or("")
                    .to_string();
                (status, ctype, res.text().await.unwrap())
            });
            prop_assert!(
                (200..300).contains(&status) || (400..500).contains(&status),
                "{} {} -> {status}: {text}",
                c.method,
                path(c.route, id)
            );
            if status >= 400 {
                prop_assert!(
                    ctype.starts_with("application/problem+json"),
                    "{ctype}: {text}"
                );
                let problem: Value = serde_json::from_str(&text).unwrap();
                prop_assert_eq!(&problem["status"], &json!(status));
                prop_assert!(problem["code"].is_string() && problem["detail"].is_string());
            }
            Ok(())
        })
        .unwrap();
    rt.block_on(assert_consistent(&app, &games));
    rt.block_on(app.stop());
}

/// A WebSocket frame: text (arbitrary, JSON, or a nearly valid move), binary, or a ping.
fn frame() -> impl Strategy<Value = Message> {
    prop_oneof![
        ".{0,40}".prop_map(Message::text),
        json_value().prop_map(|v| Message::text(v.to_string())),
        (0u64..6, "[NESW]{1,4}").prop_map(|(seq, m)| Message::text(
            json!({"type": "move", "seq": seq, "moves": m}).to_string()
        )),
        prop::collection::vec(any::<u8>(), 0..32).prop_map(Message::binary),
        prop::collection::vec(any::<u8>(), 0..16).prop_map(|b| Message::Ping(b.into())),
    ]
}

#[test]
fn any_websocket_frame_gets_an_observation_or_a_4xx_error_frame() {
    let rt = tokio::runtime::Runtime::new().unwrap();
    let app = rt.block_on(TestApp::start());
    let game = rt.block_on(app.create("grid/map@1", json!({"rows": ["S......", "......."]})));
    let url = format!(
        "{}/v1/games/{}/ws?token={}",
        app.url.replace("http://", "ws://"),
        game["id"].as_str().unwrap(),
        game["token"].as_str().unwrap()
    );
    // The runner takes a `Fn`: the socket is borrowed mutably case by case.
    let ws = std::cell::RefCell::new(
        rt.block_on(tokio_tungstenite::connect_async(url))
            .unwrap()
            .0,
    );
    let mut runner = TestRunner::new(Config {
        cases: cases(256),
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&frame(), |m| {
            let expects_reply = !matches!(m, Message::Ping(_));
            let mut ws = ws.borrow_mut();
            let reply = rt.block_on(async {
                ws.send(m).await.expect("the socket is open");
                loop {
                    match ws.next().await.expect("a frame").expect("no error") {
                        Message::Text(t) => return Some(t.to_string()),
                        Message::Pong(_) if !expects_reply => return None,
                        Message::Close(c) => panic!("the socket closed: {c:?}"),
                        _ => continue,
                    }
                }
            });
            let Some(reply) = reply else { return Ok(()) };
            let reply: Value = serde_json::from_str(&reply).unwrap();
            match reply["type"].as_str() {
                Some("observation") => prop_assert!(reply["seq"].is_u64()),
                Some("error") => {
                    let status = reply["problem"]["status"].as_u64().unwrap();
                    prop_assert!((400..500).contains(&status), "{reply}");
                    prop_assert!(reply["problem"]["code"].is_string());
                }
                _ => prop_assert!(false, "an unknown frame {reply}"),
            }
            Ok(())
        })
        .unwrap();
    rt.block_on(assert_consistent(&app, &[game]));
    rt.block_on(app.stop());
}
