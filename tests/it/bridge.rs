//! The stdin/stdout bridge and the smoke run, with real programs as strategies.

use lowerbound::TemporaryServer;
use lowerbound::client::GameArgs;
use lowerbound::client::bridge::{BridgeArgs, BridgeError, bridge_game};
use lowerbound::client::smoke::{SmokeArgs, smoke_rows};

fn python() -> bool {
    let ok = std::process::Command::new("python3")
        .arg("--version")
        .output()
        .is_ok();
    if !ok {
        eprintln!("SKIP: python3 is not installed; the bridge bot is a Python script");
    }
    ok
}

fn bot() -> String {
    format!(
        "python3 {}/clients/python/examples/bridge_dfs.py",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn args(exec: &str, adversary: &str, params: &[&str]) -> BridgeArgs {
    let mut game = GameArgs::new(adversary, params, "");
    game.seed = Some(3);
    BridgeArgs {
        exec: exec.to_string(),
        game,
        turn_timeout: 10,
        json: false,
    }
}

#[tokio::test]
async fn a_python_bot_plays_dfs_through_the_bridge_over_http_and_the_socket() {
    if !python() {
        return;
    }
    let server = TemporaryServer::start().await.unwrap();
    for ws in [false, true] {
        let mut a = args(&bot(), "grid/corridor-2@1", &["q=10"]);
        a.game.server = server.url.clone();
        a.game.ws = ws;
        let played = bridge_game(&a).await.expect("the bridge plays to the end");
        assert_eq!(played.status, "finished");
        let cells = played.result["polygon"]["cells"].as_u64().unwrap();
        assert_eq!(played.result["steps"].as_u64().unwrap(), 2 * cells - 2);
        assert_eq!(played.result["opt"]["exact"], true);
    }
    server.stop().await;
}

#[tokio::test]
async fn misbehaving_programs_are_reported_and_the_game_stays_resumable() {
    let server = TemporaryServer::start().await.unwrap();
    type Expect = fn(&BridgeError) -> bool;
    let cases: [(&str, Expect); 3] = [
        ("read line; echo hello", |e| {
            matches!(e, BridgeError::NotMoves { .. })
        }),
        ("read line; exit 0", |e| {
            matches!(e, BridgeError::ExitedEarly { .. })
        }),
        ("read line; sleep 5", |e| {
            matches!(e, BridgeError::Timeout(1))
        }),
    ];
    for (cmd, expected) in cases {
        let mut a = args(cmd, "grid/map@1", &[r#"rows=["S.."]"#]);
        a.game.server = server.url.clone();
        a.turn_timeout = 1;
        let err = bridge_game(&a).await.unwrap_err();
        assert!(expected(&err), "{cmd}: {err}");
    }
    // An illegal move is written back as {"problem": ...} and the game goes on.
    let cmd = r#"read l; echo N; read l; case "$l" in *'"problem"'*) echo EE;; *) exit 3;; esac; read l; echo WW; read l"#;
    let mut a = args(cmd, "grid/map@1", &[r#"rows=["S.."]"#]);
    a.game.server = server.url.clone();
    let played = bridge_game(&a)
        .await
        .expect("the game goes on after the problem line");
    assert_eq!(
        (played.status.as_str(), played.result["steps"].as_u64()),
        ("finished", Some(4))
    );
    server.stop().await;
}

#[tokio::test]
async fn the_smoke_run_passes_for_every_bundled_strategy_and_adversary() {
    let server = TemporaryServer::start().await.unwrap();
    let rows = smoke_rows(
        &SmokeArgs {
            exec: None,
            family: None,
            adversary: vec![],
            server: None,
            ws: false,
        },
        &server.url,
    )
    .await;
    assert!(rows.len() >= 15, "{} rows", rows.len());
    for family in ["grid/", "line/", "rays/"] {
        assert!(
            rows.iter().any(|r| r.adversary.starts_with(family)),
            "no {family} rows"
        );
    }
    for row in &rows {
        assert!(
            row.failures.is_empty(),
            "{} vs {}: {:?}",
            row.strategy,
            row.adversary,
            row.failures
        );
    }
    // A result that contradicts the theory is caught: a DFS result that is not 2C - 2.
    let mut forged = rows
        .iter()
        .find(|r| r.strategy == "dfs")
        .unwrap()
        .result
        .clone();
    forged["steps"] = serde_json::json!(3);
    assert!(!lowerbound::client::smoke::check("dfs", &forged).is_empty());
    server.stop().await;
}
