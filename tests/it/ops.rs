//! What operators rely on: liveness and readiness, the Prometheus metrics (parsed by a
//! Prometheus text parser, and moving with a game), the metrics on an address of their own,
//! the JSON access log, and refusals that reach a client still writing its body.

use crate::common::{TestApp, assert_problem};
use lowerbound::store::FaultSwitch;
use serde_json::{Value, json};
use std::collections::HashMap;
use std::io::{Read, Write};

/// A scrape's samples: `(name, sorted labels)` to value.
type Samples = HashMap<(String, Vec<(String, String)>), f64>;

/// The samples of a scrape, parsed by a strict OpenMetrics parser: `(name, sorted labels)`
/// to value, with a counter under its `_total` name and a histogram as its `_count`.
fn parse_metrics(text: &str) -> Samples {
    use openmetrics_parser::{OpenMetricsValue, openmetrics::parse_openmetrics};
    let exposition = parse_openmetrics(text)
        .unwrap_or_else(|e| panic!("the metrics are not OpenMetrics text: {e:?}\n{text}"));
    let mut out = HashMap::new();
    for (name, family) in &exposition.families {
        for sample in family.iter_samples() {
            let mut labels: Vec<(String, String)> = sample
                .get_labelset()
                .expect("a sample has its family's labels")
                .iter()
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect();
            labels.sort();
            let (key, value) = match &sample.value {
                OpenMetricsValue::Counter(c) => (format!("{name}_total"), c.value.as_f64()),
                OpenMetricsValue::Gauge(v) | OpenMetricsValue::Unknown(v) => {
                    (name.clone(), v.as_f64())
                }
                OpenMetricsValue::Histogram(h) => {
                    (format!("{name}_count"), h.count.unwrap_or_default() as f64)
                }
                other => panic!("an unexpected metric type: {other:?}"),
            };
            out.insert((key, labels), value);
        }
    }
    out
}

/// The value of metric `name` with exactly `labels` (0 if absent).
fn value(samples: &Samples, name: &str, labels: &[(&str, &str)]) -> f64 {
    let mut key: Vec<(String, String)> = labels
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    key.sort();
    samples
        .get(&(name.to_string(), key))
        .copied()
        .unwrap_or(0.0)
}

async fn scrape(app: &TestApp, url: &str) -> (String, String) {
    let res = app.http.get(format!("{url}/metrics")).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let ctype = res.headers()["content-type"].to_str().unwrap().to_string();
    (ctype, res.text().await.unwrap())
}

#[tokio::test]
async fn health_and_readiness_answer_and_readiness_follows_the_store() {
    let dir = tempfile::tempdir().unwrap();
    let switch = FaultSwitch::new();
    let app = TestApp::start_with(lowerbound::Config {
        store_faults: Some(switch.clone()),
        limits: lowerbound::Limits {
            requests_per_second: 1,
            request_burst: 1,
            ..lowerbound::Limits::default()
        },
        ..lowerbound::Config::new(format!(
            "sqlite://{}?mode=rwc",
            dir.path().join("h.db").display()
        ))
    })
    .await;
    assert_eq!(
        app.get("/healthz").await,
        (200, "application/json".into(), json!({"status": "ok"}))
    );
    assert_eq!(app.get("/readyz").await.2, json!({"status": "ready"}));
    // Probes are not rate limited: the API is, at one request a second.
    for _ in 0..20 {
        assert_eq!(app.get("/readyz").await.0, 200);
        assert_eq!(app.get("/healthz").await.0, 200);
    }
    let limited = (0..3).map(|_| app.get("/v1/adversaries"));
    let statuses: Vec<u16> = futures_util::future::join_all(limited)
        .await
        .into_iter()
        .map(|r| r.0)
        .collect();
    assert!(statuses.contains(&429), "{statuses:?}");
    // The store stops taking writes: not ready, with the reason and a retry hint.
    switch.fail_writes(true);
    let res = app
        .http
        .get(format!("{}/readyz", app.url))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 503);
    assert_eq!(res.headers()["retry-after"], "1");
    let problem = assert_problem(&app.get("/readyz").await, 503, "not_ready");
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("the store does not take writes"),
        "{problem}"
    );
    assert_eq!(app.get("/healthz").await.0, 200, "alive all the same");
    switch.fail_writes(false);
    assert_eq!(app.get("/readyz").await.0, 200);
    app.stop().await;
}

#[tokio::test]
async fn the_metrics_parse_as_prometheus_text_and_move_with_a_game() {
    let app = TestApp::start().await;
    let (ctype, before) = scrape(&app, &app.url).await;
    assert!(ctype.starts_with("application/openmetrics-text"), "{ctype}");
    let before = parse_metrics(&before);
    // The corridor at q = 1, played as in the README: an illegal move, then to the end.
    let game = app.create("grid/corridor-2@1", json!({"q": 1})).await;
    assert_eq!(app.moves(&game, 0, json!("EW")).await.0, 200);
    assert_problem(
        &app.moves(&game, 1, json!("EEN")).await,
        422,
        "illegal_move",
    );
    let (st, _, end) = app.moves(&game, 2, json!("WWWE")).await;
    assert_eq!(
        (st, end["status"].as_str()),
        (200, Some("finished")),
        "{end}"
    );
    let (_, text) = scrape(&app, &app.url).await;
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        assert!(
            line.starts_with("lowerbound_"),
            "a metric without the prefix: {line}"
        );
    }
    assert!(text.ends_with("# EOF\n"));
    let after = parse_metrics(&text);
    let corridor = [("adversary", "grid/corridor-2@1")];
    let moved = |name: &str, labels: &[(&str, &str)]| {
        value(&after, name, labels) - value(&before, name, labels)
    };
    assert_eq!(moved("lowerbound_games_created_total", &corridor), 1.0);
    assert_eq!(
        moved(
            "lowerbound_games_ended_total",
            &[("adversary", "grid/corridor-2@1"), ("status", "finished")]
        ),
        1.0
    );
    // 2 + 2 + 4 steps.
    assert_eq!(moved("lowerbound_moves_applied_total", &[]), 8.0);
    let moves_ok = [
        ("method", "POST"),
        ("route", "/v1/games/{id}/moves"),
        ("status", "200"),
    ];
    assert_eq!(moved("lowerbound_http_requests_total", &moves_ok), 2.0);
    assert_eq!(
        moved(
            "lowerbound_http_requests_total",
            &[
                ("method", "POST"),
                ("route", "/v1/games/{id}/moves"),
                ("status", "422")
            ]
        ),
        1.0
    );
    assert_eq!(
        moved("lowerbound_problems_total", &[("code", "illegal_move")]),
        1.0
    );
    assert!(moved("lowerbound_http_request_duration_seconds_count", &moves_ok) >= 2.0);
    assert!(value(&after, "lowerbound_store_commit_group_moves_count", &[]) >= 3.0);
    assert!(value(&after, "lowerbound_store_sync_duration_seconds_count", &[]) >= 1.0);
    assert_eq!(
        value(&after, "lowerbound_live_games", &[]),
        0.0,
        "the game ended"
    );
    // An unknown route is counted under one label, whatever the path.
    app.get("/no/such/thing/123").await;
    let (_, text) = scrape(&app, &app.url).await;
    let last = parse_metrics(&text);
    assert_eq!(
        value(
            &last,
            "lowerbound_http_requests_total",
            &[("method", "GET"), ("route", "unmatched"), ("status", "404")]
        ),
        1.0
    );
    assert!(!text.contains("/no/such/thing"));
    app.stop().await;
}

#[tokio::test]
async fn metrics_listen_serves_the_metrics_on_their_own_address_only() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dir = tempfile::tempdir().unwrap();
    let app = TestApp::start_with(lowerbound::Config {
        metrics_listen: Some(format!("127.0.0.1:{port}").parse().unwrap()),
        ..lowerbound::Config::new(format!(
            "sqlite://{}?mode=rwc",
            dir.path().join("m.db").display()
        ))
    })
    .await;
    assert_problem(&app.get("/metrics").await, 404, "not_found");
    let (_, text) = scrape(&app, &format!("http://127.0.0.1:{port}")).await;
    assert!(text.contains("lowerbound_http_requests_total"), "{text}");
    assert_eq!(app.get("/readyz").await.0, 200);
    app.stop().await;
}

/// A plain blocking client that writes its whole 4 MiB body before reading gets the 413
/// problem every time, not a broken pipe.
#[tokio::test]
async fn a_too_large_body_is_refused_with_a_problem_the_client_reads() {
    let app = TestApp::start().await;
    let game = app.create("grid/corridor-2@1", json!({"q": 3})).await;
    let addr = app.url.trim_start_matches("http://").to_string();
    let path = format!("/v1/games/{}/moves", game["id"].as_str().unwrap());
    let token = game["token"].as_str().unwrap().to_string();
    let answers = tokio::task::spawn_blocking(move || {
        let body = format!(r#"{{"seq": 0, "moves": "{}"}}"#, "E".repeat(4 << 20));
        (0..20)
            .map(|_| {
                let mut s = std::net::TcpStream::connect(&addr).unwrap();
                let head = format!(
                    "POST {path} HTTP/1.1\r\nhost: {addr}\r\ncontent-type: application/json\r\n\
                     authorization: Bearer {token}\r\ncontent-length: {}\r\n\r\n",
                    body.len()
                );
                s.write_all(head.as_bytes()).unwrap();
                let written = s.write_all(body.as_bytes());
                let mut answer = String::new();
                let read = s.read_to_string(&mut answer);
                (written.is_ok(), read.is_ok(), answer)
            })
            .collect::<Vec<_>>()
    })
    .await
    .unwrap();
    for (written, read, answer) in answers {
        assert!(
            written && read,
            "the body or the answer was cut off: {answer:?}"
        );
        assert!(answer.starts_with("HTTP/1.1 413"), "{answer}");
        assert!(
            answer.contains("\"code\":\"payload_too_large\""),
            "{answer}"
        );
    }
    // The game is as it was.
    assert_eq!(app.snapshot(&game).await["seq"], 0);
    app.stop().await;
}

/// `serve --log-format json`: one JSON object per line, an access line per request with its
/// id (the client's, when it sends one), method, route, status and latency.
#[tokio::test]
async fn the_json_log_has_an_access_line_per_request() {
    use tokio::io::AsyncBufReadExt;
    let dir = tempfile::tempdir().unwrap();
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_lowerbound"))
        .args([
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--log-format",
            "json",
            "--database-url",
        ])
        .arg(format!(
            "sqlite://{}?mode=rwc",
            dir.path().join("j.db").display()
        ))
        .env_remove("RUST_LOG")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .unwrap();
    let mut out = tokio::io::BufReader::new(child.stdout.take().unwrap()).lines();
    let line = out.next_line().await.unwrap().unwrap();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap()
        .to_string();
    let http = lowerbound_client::http_client();
    let res = http
        .get(format!("{url}/v1/adversaries"))
        .header("x-request-id", "trace-42")
        .send()
        .await
        .unwrap();
    assert_eq!(res.headers()["x-request-id"], "trace-42");
    let res = http
        .get(format!("{url}/v1/games/nope"))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 404);
    let made_id = res.headers()["x-request-id"].to_str().unwrap().to_string();
    assert_eq!(made_id.len(), 32, "{made_id}");
    http.get(format!("{url}/healthz")).send().await.unwrap();
    // Stop it, so its log is complete.
    let pid = child.id().unwrap().to_string();
    std::process::Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap();
    let mut err = tokio::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let mut lines: Vec<Value> = Vec::new();
    while let Some(l) = err.next_line().await.unwrap() {
        lines.push(serde_json::from_str(&l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")));
    }
    child.wait().await.unwrap();
    let access: Vec<&Value> = lines
        .iter()
        .filter(|l| l["target"] == "lowerbound::access")
        .collect();
    assert_eq!(
        access.len(),
        2,
        "health probes are not logged at info: {lines:?}"
    );
    assert_eq!(access[0]["request_id"], "trace-42");
    assert_eq!(access[0]["route"], "/v1/adversaries");
    assert_eq!(access[0]["status"], 200);
    assert_eq!(access[1]["request_id"], made_id.as_str());
    assert_eq!(
        (access[1]["route"].as_str(), access[1]["status"].as_u64()),
        (Some("/v1/games/{id}"), Some(404))
    );
    assert_eq!(access[1]["problem"], "game_not_found");
    assert!(
        access
            .iter()
            .all(|l| l["latency_ms"].as_f64().is_some_and(|ms| ms >= 0.0))
    );
}

#[tokio::test]
async fn a_game_picture_is_served_as_png() {
    let app = TestApp::start().await;
    let game = app.create("grid/corridor-2@1", json!({"q": 2})).await;
    let id = game["id"].as_str().unwrap();
    let res = app
        .http
        .get(format!("{}/v1/games/{id}/picture.png?scale=2", app.url))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["content-type"], "image/png");
    let png = res.bytes().await.unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    for bad in ["scale=0", "scale=9", "scale=x", "zoom=2"] {
        let p = assert_problem(
            &app.get(&format!("/v1/games/{id}/picture.png?{bad}")).await,
            400,
            "validation_failed",
        );
        assert!(p["detail"].as_str().unwrap().contains("scale"), "{p}");
    }
    assert_problem(
        &app.get("/v1/games/nope/picture.png").await,
        404,
        "game_not_found",
    );
    app.stop().await;
}
