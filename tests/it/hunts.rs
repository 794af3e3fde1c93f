//! `POST /v1/hunts` and `GET /v1/hunts/{id}`: a hunt on the server finds what the library's
//! hunt finds for the same spec, replays its worst polygon as a game that certifies the same
//! ratio, proves the worst of a box, refuses what it cannot run with the rule, is bounded in
//! how many run at once, and goes on after a restart.

use crate::common::TestApp;
use lowerbound::game::hunt::{BoxHunt, Family, Hunt, HuntSpec, Method};
use reqwest::Method as Http;
use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// Polls the hunt at `location` until it has ended; its last view.
async fn ended(app: &TestApp, location: &str) -> Value {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let (status, _, hunt) = app.get(location).await;
        assert_eq!(status, 200, "{hunt}");
        if hunt["status"] != "running" {
            return hunt;
        }
        assert!(Instant::now() < deadline, "the hunt did not end: {hunt}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// Starts a hunt; asserts a 202 whose Location names it.
async fn start(app: &TestApp, body: Value) -> (String, Value) {
    let res = app
        .http
        .post(format!("{}/v1/hunts", app.url))
        .json(&body)
        .send()
        .await
        .unwrap();
    assert_eq!(res.status().as_u16(), 202);
    let location = res.headers()["location"].to_str().unwrap().to_string();
    let hunt: Value = res.json().await.unwrap();
    assert_eq!(
        location,
        format!("/v1/hunts/{}", hunt["id"].as_str().unwrap())
    );
    assert_eq!(hunt["status"], "running");
    (location, hunt)
}

/// The result of a game once its house player has finished it.
async fn game_result(app: &TestApp, id: &str) -> Value {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let (status, _, result) = app.get(&format!("/v1/games/{id}/result")).await;
        if status == 200 {
            return result;
        }
        assert_eq!(status, 409, "{result}");
        assert!(Instant::now() < deadline, "the replay game did not end");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

#[tokio::test]
async fn a_hunt_finds_what_the_library_finds_and_its_game_certifies_the_ratio() {
    let app = TestApp::start().await;
    let (location, _) = start(
        &app,
        json!({"strategy": "dfs", "cells": 20, "games": 400, "seed": 2}),
    )
    .await;
    let hunt = ended(&app, &location).await;
    assert_eq!(hunt["status"], "finished", "{hunt}");
    assert_eq!(hunt["progress"]["games"], 400);
    let worst = &hunt["result"]["worst"];
    let (expected, _) = Hunt::new(HuntSpec {
        strategy: "dfs".into(),
        family: Family::Simple,
        max_cells: 20,
        bounding_box: None,
        games: 400,
        seed: 2,
        method: Method::Local,
    })
    .unwrap()
    .run(|_| true)
    .unwrap();
    let expected = expected.unwrap();
    assert_eq!(worst["rows"], json!(expected.rows()));
    assert_eq!(worst["steps"], 2 * worst["cells"].as_u64().unwrap() - 2);
    let result = game_result(&app, hunt["result"]["game"].as_str().unwrap()).await;
    assert_eq!(result["opt"]["exact"], true);
    assert_eq!(result["ratio"]["num"], worst["ratio"]["num"]);
    assert_eq!(result["ratio"]["den"], worst["ratio"]["den"]);
    assert_eq!(result["polygon"]["rows"], worst["rows"]);
    app.stop().await;
}

#[tokio::test]
async fn an_exact_hunt_proves_the_worst_polygon_of_its_box() {
    let app = TestApp::start().await;
    let (location, _) = start(
        &app,
        json!({"strategy": "smartdfs", "method": "exact", "box": {"rows": 3, "cols": 4}}),
    )
    .await;
    let hunt = ended(&app, &location).await;
    assert_eq!(hunt["status"], "finished", "{hunt}");
    assert_eq!(hunt["result"]["proven_worst"], true);
    let report = BoxHunt::new("smartdfs", Family::Simple, (3, 4), 12, 0)
        .unwrap()
        .search(|_| true);
    let worst = report.worst.unwrap();
    assert_eq!(hunt["result"]["worst"]["rows"], json!(worst.rows()));
    assert_eq!(hunt["progress"]["games"], report.polygons);
    app.stop().await;
}

#[tokio::test]
async fn what_a_hunt_cannot_run_is_refused_with_the_rule() {
    let app = TestApp::start().await;
    for (body, says) in [
        (json!({"strategy": "nosuch"}), "smartdfs"),
        (
            json!({"strategy": "dfs", "cells": 1}),
            "`cells` must be 2 to 64",
        ),
        (
            json!({"strategy": "dfs", "games": 0}),
            "`games` must be 1 to 20000",
        ),
        (
            json!({"strategy": "dfs", "games": 20001}),
            "`games` must be 1 to 20000",
        ),
        (json!({"strategy": "dfs", "method": "exact"}), "give `box`"),
        (
            json!({"strategy": "dfs", "method": "exact", "box": {"rows": 7, "cols": 8}}),
            "2 to 49 cells",
        ),
        (
            json!({"strategy": "dfs", "box": {"rows": 0, "cols": 8}}),
            "rows and columns must be 1 to 64",
        ),
        (json!({"strategy": "dfs", "budget": 3}), "budget"),
        (
            json!({"strategy": "dfs", "family": "blobs"}),
            "expected `simple` or `holes`",
        ),
    ] {
        let (status, _, problem) = app
            .call(Http::POST, "/v1/hunts", Some(body.clone()), None)
            .await;
        assert_eq!(status, 400, "{body}: {problem}");
        assert_eq!(problem["code"], "validation_failed");
        assert!(
            problem["detail"].as_str().unwrap().contains(says),
            "{body}: {problem}"
        );
    }
    let (status, _, problem) = app.get("/v1/hunts/nosuch").await;
    assert_eq!(
        (status, problem["code"].as_str()),
        (404, Some("hunt_not_found"))
    );
    app.stop().await;
}

/// One hunt at a time by default: the second gets a 429 with Retry-After while the first
/// runs, and is taken once it has ended.
#[tokio::test]
async fn hunts_beyond_the_limit_wait_for_a_running_one() {
    let app = TestApp::start().await;
    let (location, _) = start(&app, json!({"strategy": "dfs", "cells": 30, "games": 2000})).await;
    let res = app
        .http
        .post(format!("{}/v1/hunts", app.url))
        .json(&json!({"strategy": "dfs"}))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status().as_u16(), 429);
    assert_eq!(res.headers()["retry-after"], "30");
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["code"], "too_many_hunts");
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("1 hunt is running")
    );
    ended(&app, &location).await;
    start(&app, json!({"strategy": "dfs", "games": 10})).await;
    app.stop().await;
}

/// A hunt running when its server stops is run again when the server comes back on the same
/// store, and finds what an uninterrupted one finds.
#[tokio::test]
async fn a_hunt_goes_on_after_its_server_restarts() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("hunts.db");
    let app = TestApp::start_on(db.clone()).await;
    let spec = json!({"strategy": "greedy", "cells": 30, "games": 12000, "seed": 5});
    let (location, _) = start(&app, spec).await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let (_, _, midway) = app.get(&location).await;
    app.stop().await;
    assert_eq!(
        midway["status"], "running",
        "the hunt ended before the restart: {midway}"
    );
    let app = TestApp::start_on(db).await;
    let hunt = ended(&app, &location).await;
    assert_eq!(hunt["status"], "finished", "{hunt}");
    let (expected, _) = Hunt::new(HuntSpec {
        strategy: "greedy".into(),
        family: Family::Simple,
        max_cells: 30,
        bounding_box: None,
        games: 12000,
        seed: 5,
        method: Method::Local,
    })
    .unwrap()
    .run(|_| true)
    .unwrap();
    assert_eq!(
        hunt["result"]["worst"]["rows"],
        json!(expected.unwrap().rows())
    );
    app.stop().await;
}

/// `lowerbound hunt --webhook URL`: a strategy served at a URL (the tournaments' webhook
/// protocol; this one is DFS and fails or stalls its first answer now and then, which the
/// retries absorb) is hunted on games of the server given, and the worst polygon is replayed
/// there: DFS's 2C - 2 steps, the server's certified ratio.
#[tokio::test]
async fn a_webhook_strategy_is_hunted_on_the_server() {
    use crate::tournament::{SharedHook, flaky_dfs, serve};
    let hook = serve(
        axum::Router::new()
            .route("/play", axum::routing::post(flaky_dfs))
            .with_state(SharedHook::default()),
    )
    .await;
    let app = TestApp::start().await;
    let out = tokio::process::Command::new(env!("CARGO_BIN_EXE_lowerbound"))
        .args([
            "hunt",
            "--webhook",
            &format!("{hook}/play"),
            "--turn-timeout",
            "1",
        ])
        .args(["--cells", "12", "--games", "12", "--seed", "3", "--json"])
        .args(["--server", &app.url])
        .output()
        .await
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let found: Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells = found["cells"].as_u64().unwrap();
    assert_eq!(found["steps"].as_u64(), Some(2 * cells - 2), "{found}");
    let id = found["game"]["id"].as_str().unwrap();
    let result = game_result(&app, id).await;
    assert_eq!(result["ratio"]["num"], found["ratio"]["num"]);
    assert_eq!(result["ratio"]["den"], found["ratio"]["den"]);
    // A URL where nothing answers stops the hunt, naming the polygon.
    let out = tokio::process::Command::new(env!("CARGO_BIN_EXE_lowerbound"))
        .args([
            "hunt",
            "--webhook",
            "http://127.0.0.1:9/none",
            "--turn-timeout",
            "1",
        ])
        .args(["--games", "2", "--server", &app.url])
        .output()
        .await
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("could not play the polygon") && stderr.contains("webhook failed"),
        "{stderr}"
    );
    app.stop().await;
}
