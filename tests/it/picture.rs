//! `GET /v1/games/{id}/picture.svg` and `lowerbound render`.

use crate::common::{TestApp, assert_problem};
use lowerbound::game::adversary::grid_setup;
use lowerbound::game::grid::{GridGame, moves_to_string};
use lowerbound::strategy::{Dfs, play_grid};
use serde_json::json;

const BIN: &str = env!("CARGO_BIN_EXE_lowerbound");

/// The DFS walk of a corridor game, played in process (the adversary is deterministic).
fn dfs_moves(q: u64) -> String {
    let setup = grid_setup("grid/corridor-2@1", &json!({ "q": q })).unwrap();
    let mut game = GridGame::new(setup.adversary, 10_000);
    play_grid(&mut game, &mut Dfs::new());
    moves_to_string(&game.state().path)
}

async fn picture(app: &TestApp, id: &str) -> (u16, String, String) {
    let res = app
        .http
        .get(format!("{}/v1/games/{id}/picture.svg", app.url))
        .send()
        .await
        .unwrap();
    let status = res.status().as_u16();
    let ctype = res.headers()["content-type"].to_str().unwrap().to_string();
    (status, ctype, res.text().await.unwrap())
}

#[tokio::test]
async fn the_picture_follows_the_game_and_unknown_games_are_404() {
    let app = TestApp::start().await;
    let game = app.create("grid/corridor-2@1", json!({"q": 4})).await;
    let id = game["id"].as_str().unwrap().to_string();

    let (status, ctype, running) = picture(&app, &id).await;
    assert_eq!(status, 200, "{running}");
    assert_eq!(ctype, "image/svg+xml");
    assert!(running.starts_with("<svg") && running.ends_with("</svg>\n"));
    assert!(running.contains("grid/corridor-2@1") && running.contains("running"));
    assert!(!running.contains("witness tour"));

    let (st, _, body) = app.moves(&game, 0, json!(dfs_moves(4))).await;
    assert_eq!(st, 200, "{body}");
    assert_eq!(body["status"], "finished");
    let (status, _, finished) = picture(&app, &id).await;
    assert_eq!(status, 200);
    assert!(finished.contains("finished") && finished.contains("witness tour"));
    assert!(finished.contains("ratio"));
    // The same game gives the same picture.
    assert_eq!(picture(&app, &id).await.2, finished);

    let line = app.create("line/door@1", json!({"horizon": "64"})).await;
    let (status, _, svg) = picture(&app, line["id"].as_str().unwrap()).await;
    assert_eq!(status, 200);
    assert!(svg.contains("line/door@1") && svg.contains("0 commands"));

    let missing = app.get("/v1/games/nosuchgame/picture.svg").await;
    assert_problem(&missing, 404, "game_not_found");

    // The command line fetches the same picture, as SVG or as PNG.
    let dir = tempfile::tempdir().unwrap();
    let (svg_path, png_path) = (dir.path().join("g.svg"), dir.path().join("g.png"));
    let url = app.url.clone();
    let (a, b) = (svg_path.clone(), png_path.clone());
    let id2 = id.clone();
    let outputs = tokio::task::spawn_blocking(move || {
        let run = |extra: &[&str], out: &std::path::Path| {
            std::process::Command::new(BIN)
                .args(["render", &id2, "--server", &url, "--out"])
                .arg(out)
                .args(extra)
                .output()
                .unwrap()
        };
        (run(&[], &a), run(&["--png"], &b))
    })
    .await
    .unwrap();
    assert!(outputs.0.status.success(), "{:?}", outputs.0);
    assert!(outputs.1.status.success(), "{:?}", outputs.1);
    assert_eq!(std::fs::read_to_string(&svg_path).unwrap(), finished);
    let png = std::fs::read(&png_path).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 1000);
    // A missing game fails with the server's problem.
    let url = app.url.clone();
    let missing = tokio::task::spawn_blocking(move || {
        std::process::Command::new(BIN)
            .args([
                "render",
                "nosuchgame",
                "--server",
                &url,
                "--out",
                "/dev/null",
            ])
            .output()
            .unwrap()
    })
    .await
    .unwrap();
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("game_not_found"));
    app.stop().await;
}

/// The `title` text the plot gives an entrant's point in a cell (escaped as SVG writes it).
fn point_title(entrant: &str, params: &serde_json::Value, worst: &serde_json::Value) -> String {
    let exact = if worst["den"] == 1 {
        worst["num"].to_string()
    } else {
        format!("{}/{}", worst["num"], worst["den"])
    };
    format!("{entrant} {params}: {exact}").replace('"', "&quot;")
}

#[tokio::test]
async fn a_tournament_plot_shows_every_worst_ratio_and_unknown_tournaments_are_404() {
    use std::time::{Duration, Instant};
    let app = TestApp::start().await;
    let entrant =
        |name: &str| json!({"name": name, "version": "1", "kind": "house", "strategy": name});
    let spec = json!({"name": "sizes", "entrants": [entrant("dfs"), entrant("greedy")],
        "cells": [{"adversary": "grid/corridor-2@1", "params": {"q": 2}},
                  {"adversary": "grid/corridor-2@1", "params": {"q": 4}},
                  {"adversary": "grid/corridor-2@1", "params": {"q": 8}}]});
    let (st, _, created) = app
        .call(reqwest::Method::POST, "/v1/tournaments", Some(spec), None)
        .await;
    assert_eq!(st, 201, "{created}");
    let id = created["id"].as_str().unwrap().to_string();
    let started = Instant::now();
    loop {
        let (_, _, t) = app.get(&format!("/v1/tournaments/{id}")).await;
        if t["status"] == "finished" {
            break;
        }
        assert!(started.elapsed() < Duration::from_secs(120), "{t}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let (_, _, board) = app.get(&format!("/v1/tournaments/{id}/leaderboard")).await;

    let res = app
        .http
        .get(format!("{}/v1/tournaments/{id}/plot.svg", app.url))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["content-type"], "image/svg+xml");
    let svg = res.text().await.unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("tournament sizes"));
    // One polyline per entrant, and every point the leaderboard's exact worst ratio.
    assert_eq!(svg.matches(r#"class="entrant""#).count(), 2);
    for row in board["rows"].as_array().unwrap() {
        for cell in row["per_cell"].as_array().unwrap() {
            let title = point_title(
                row["entrant"].as_str().unwrap(),
                &cell["params"],
                &cell["worst"],
            );
            assert!(svg.contains(&title), "{title} missing from the plot");
        }
    }
    // The bound at each size comes from the games' results: the line is drawn, with the limit.
    assert_eq!(svg.matches(r#"class="bound""#).count(), 1);
    assert!(svg.contains("certified limit 2"));

    let missing = app.get("/v1/tournaments/nosuch/plot.svg").await;
    assert_problem(&missing, 404, "tournament_not_found");

    // `lowerbound render --tournament` writes the same plot, or a PNG of it.
    let dir = tempfile::tempdir().unwrap();
    let (svg_path, png_path) = (dir.path().join("t.svg"), dir.path().join("t.png"));
    let url = app.url.clone();
    let (a, b, tid) = (svg_path.clone(), png_path.clone(), id.clone());
    let (as_svg, as_png, unknown) = tokio::task::spawn_blocking(move || {
        let run = |id: &str, extra: &[&str], out: &std::path::Path| {
            std::process::Command::new(BIN)
                .args(["render", "--tournament", id, "--server", &url, "--out"])
                .arg(out)
                .args(extra)
                .output()
                .unwrap()
        };
        (
            run(&tid, &[], &a),
            run(&tid, &["--png"], &b),
            run("nosuch", &[], &a),
        )
    })
    .await
    .unwrap();
    assert!(as_svg.status.success(), "{as_svg:?}");
    assert!(as_png.status.success(), "{as_png:?}");
    assert_eq!(std::fs::read_to_string(&svg_path).unwrap(), svg);
    assert!(std::fs::read(&png_path).unwrap().starts_with(b"\x89PNG"));
    assert!(!unknown.status.success());
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("404 tournament_not_found"));
    app.stop().await;
}
