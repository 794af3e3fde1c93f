//! House games (`POST /v1/games` with `house`): the server plays a bundled strategy itself,
//! the game is an ordinary game, and on `grid/random@1` polygons SmartDFS and CellExplore
//! stay within the thesis' bounds (Theorem 2.9, `S <= C + E/2 - 3` on simple polygons;
//! Theorem 2.18, `S <= C + E/2 + W_cw + 3H - 2` with holes).

use crate::common::{TestApp, assert_problem};
use lowerbound::game::adversary::grid_setup;
use lowerbound::game::grid::{Cell, GridGame, GridStatus, sinuosity_cw};
use lowerbound::strategy::{CellExplore, GridStrategy, SmartDfs, play_grid};
use reqwest::Method;
use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// Creates a house game and waits until it has ended; its snapshot and result.
async fn house_game(app: &TestApp, body: Value) -> (Value, Value) {
    let (st, _, created) = app
        .call(Method::POST, "/v1/games", Some(body.clone()), None)
        .await;
    assert_eq!(st, 201, "{created}");
    assert!(
        created.get("token").is_none(),
        "a house game hands out no token"
    );
    assert_eq!(created["house"]["strategy"], body["house"]);
    let id = created["id"].as_str().unwrap().to_string();
    let snap = wait_for(app, &id, |s| s["status"] != "running").await;
    let (st, _, result) = app.get(&format!("/v1/games/{id}/result")).await;
    assert_eq!(st, 200, "{result}");
    (snap, result)
}

/// The steps of `strategy` on the same game played in process, and the game's polygon.
fn in_process(
    params: &Value,
    strategy: &mut dyn GridStrategy,
) -> (u64, lowerbound::game::grid::Polygon) {
    let s = grid_setup("grid/random@1", params).unwrap();
    let mut game = GridGame::new(s.adversary, s.default_max_steps);
    assert_eq!(play_grid(&mut game, strategy), GridStatus::Finished);
    (game.state().steps, game.polygon())
}

#[tokio::test]
async fn house_smartdfs_on_twenty_random_simple_polygons_stays_within_theorem_2_9() {
    let app = TestApp::start().await;
    for seed in 0..20u64 {
        let params = json!({"cells": 200, "holes": 0, "seed": seed});
        let (snap, result) = house_game(
            &app,
            json!({"adversary": "grid/random@1", "params": params, "house": "smartdfs"}),
        )
        .await;
        assert_eq!(snap["status"], "finished", "seed {seed}: {snap}");
        let steps = result["steps"].as_u64().unwrap();
        let cells = result["polygon"]["cells"].as_u64().unwrap();
        let edges = result["polygon"]["edges"].as_u64().unwrap();
        assert_eq!((cells, result["polygon"]["holes"].as_u64()), (200, Some(0)));
        assert!(
            steps <= cells + edges / 2 - 3,
            "seed {seed}: {steps} steps > C + E/2 - 3 = {}",
            cells + edges / 2 - 3
        );
        // The house played exactly what SmartDFS plays in process.
        let (local, _) = in_process(&params, &mut SmartDfs::new());
        assert_eq!(steps, local, "seed {seed}");
    }
    app.stop().await;
}

#[tokio::test]
async fn house_cellexplore_on_random_polygons_with_holes_stays_within_theorem_2_18() {
    let app = TestApp::start().await;
    for seed in 0..8u64 {
        let params = json!({"cells": 200, "holes": 6, "seed": seed});
        let (_, result) = house_game(
            &app,
            json!({"adversary": "grid/random@1", "params": params, "house": "cellexplore"}),
        )
        .await;
        let steps = result["steps"].as_u64().unwrap();
        let (local, polygon) = in_process(&params, &mut CellExplore::new());
        assert_eq!(steps, local, "seed {seed}");
        assert_eq!(polygon.holes(), 6);
        let heading = CellExplore::start_heading(Cell::ORIGIN, |c| polygon.contains(c));
        let w_cw = sinuosity_cw(&polygon, Cell::ORIGIN, heading);
        let bound = 200 + polygon.boundary_edges() as u64 / 2 + w_cw + 3 * 6 - 2;
        assert!(steps <= bound, "seed {seed}: {steps} > {bound}");
    }
    app.stop().await;
}

#[tokio::test]
async fn a_paced_house_game_sends_one_move_a_request_and_a_line_game_plays_too() {
    let app = TestApp::start().await;
    let (snap, result) = house_game(
        &app,
        json!({"adversary": "grid/random@1", "params": {"cells": 12, "seed": 4},
               "house": "dfs", "pace_ms": 5}),
    )
    .await;
    assert_eq!(snap["status"], "finished");
    assert_eq!(snap["seq"].as_u64(), result["steps"].as_u64(), "{snap}");
    let (snap, result) = house_game(
        &app,
        json!({"adversary": "line/door@1", "house": "doubling"}),
    )
    .await;
    assert_eq!(snap["status"], "finished", "{snap}");
    assert!(result["ratio"].is_object(), "{result}");
    app.stop().await;
}

/// Polls game `id` until `done` holds for its snapshot (at most 60 s); the snapshot.
async fn wait_for(app: &TestApp, id: &str, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let (st, _, snap) = app.get(&format!("/v1/games/{id}")).await;
        assert_eq!(st, 200, "{snap}");
        if done(&snap) {
            return snap;
        }
        assert!(Instant::now() < deadline, "{id}: waited 60 s: {snap}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test]
async fn a_house_game_goes_on_from_its_stored_moves_when_its_server_restarts() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("house.db");
    let params = json!({"cells": 40, "seed": 11});
    let app = TestApp::start_on(db.clone()).await;
    let (st, _, created) = app
        .call(
            Method::POST,
            "/v1/games",
            Some(json!({"adversary": "grid/random@1", "params": params,
                        "house": "smartdfs", "pace_ms": 10})),
            None,
        )
        .await;
    assert_eq!(st, 201, "{created}");
    let id = created["id"].as_str().unwrap().to_string();
    let before = wait_for(&app, &id, |s| s["seq"].as_u64() >= Some(5)).await;
    assert_eq!(before["status"], "running", "{before}");
    app.stop().await;

    // A new server on the same file takes the game over where it stood.
    let app = TestApp::start_on(db).await;
    let after = wait_for(&app, &id, |s| s["status"] != "running").await;
    assert_eq!(after["status"], "finished", "{after}");
    let (st, _, result) = app.get(&format!("/v1/games/{id}/result")).await;
    assert_eq!(st, 200, "{result}");
    // One move a request throughout, none sent twice, and the game SmartDFS plays alone.
    let (steps, _) = in_process(&params, &mut SmartDfs::new());
    assert_eq!(result["steps"].as_u64(), Some(steps), "{result}");
    assert_eq!(after["seq"].as_u64(), Some(steps), "{after}");
    app.stop().await;
}

#[tokio::test]
async fn house_requests_that_cannot_be_played_say_what_is_accepted() {
    let app = TestApp::start().await;
    for (body, needle) in [
        (
            json!({"adversary": "grid/random@1", "house": "doubling"}),
            "no grid strategy \"doubling\"",
        ),
        (
            json!({"adversary": "line/door@1", "house": "smartdfs"}),
            "no line strategy \"smartdfs\"",
        ),
        (
            json!({"adversary": "grid/random@1", "pace_ms": 10}),
            "`pace_ms` goes with `house`",
        ),
        (
            json!({"adversary": "grid/random@1", "house": "dfs", "pace_ms": 10001}),
            "from 0 to 10000",
        ),
        (
            json!({"adversary": "grid/random@1", "params": {"cells": 19, "holes": 1}}),
            "at most 0 holes",
        ),
        (
            json!({"adversary": "grid/random@1", "params": {"cells": 5001}}),
            "from 1 to 5000",
        ),
    ] {
        let resp = app
            .call(Method::POST, "/v1/games", Some(body.clone()), None)
            .await;
        let problem = assert_problem(&resp, 400, "validation_failed");
        let detail = problem["detail"].as_str().unwrap();
        assert!(detail.contains(needle), "{body}: {detail}");
    }
    app.stop().await;
}
