//! The stdin/stdout bridge and the smoke run, with real programs as strategies.

use lowerbound::TemporaryServer;
use lowerbound::cli::bridge::{BridgeArgs, BridgeError, bridge_game};
use lowerbound::cli::play::GameArgs;
use lowerbound::cli::smoke::{SmokeArgs, smoke_rows};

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
        turn_timeout: 10,
        ..BridgeArgs::new(exec, game)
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
async fn misbehaving_programs_are_reported_and_their_game_is_resigned() {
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
            matches!(e, BridgeError::Timeout { seconds: 1, .. })
        }),
    ];
    for (cmd, expected) in cases {
        let mut a = args(cmd, "grid/map@1", &[r#"rows=["S.."]"#]);
        a.game.server = server.url.clone();
        a.turn_timeout = 1;
        let err = bridge_game(&a).await.unwrap_err();
        assert!(expected(&err), "{cmd}: {err}");
        // The game it left was resigned: its place is free, and the error names it.
        let game = match &err {
            BridgeError::NotMoves { game, .. }
            | BridgeError::ExitedEarly { game, .. }
            | BridgeError::Timeout { game, .. } => game.clone(),
            other => panic!("{other}"),
        };
        assert!(err.to_string().contains(&game), "{err}");
        let snapshot: serde_json::Value = lowerbound_client::http_client()
            .get(format!("{}/v1/games/{game}", server.url))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        assert_eq!(snapshot["status"], "resigned", "{cmd}: {snapshot}");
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
    let rows = smoke_rows(&SmokeArgs::new(None), &server.url).await;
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
    assert!(!lowerbound::cli::smoke::check("dfs", &forged).is_empty());
    server.stop().await;
}

/// The result of running the `lowerbound` binary: exit status, standard output and error, and
/// how long it took.
struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    seconds: f64,
}

/// Runs `lowerbound ARGS` to its end.
async fn lowerbound(args: &[&str]) -> Run {
    let started = std::time::Instant::now();
    let out = tokio::process::Command::new(env!("CARGO_BIN_EXE_lowerbound"))
        .args(args)
        .output()
        .await
        .expect("the binary runs");
    Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        seconds: started.elapsed().as_secs_f64(),
    }
}

/// Whether the process `pid` still runs (a zombie waiting to be reaped does not).
fn alive(pid: &str) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state is the field after the command name in parentheses.
        Ok(stat) => stat
            .rsplit_once(") ")
            .is_some_and(|(_, rest)| !rest.starts_with('Z') && !rest.starts_with('X')),
        Err(_) => false,
    }
}

/// Every way a bridged program can misbehave ends the bridge within its budget, with a message
/// of its own and a non-zero exit status; the program (with what it started) is killed.
#[tokio::test]
async fn each_misbehaving_program_stops_the_bridge_in_time_with_its_own_message() {
    let server = TemporaryServer::start().await.unwrap();
    let dir = tempfile::tempdir().unwrap();
    let pidfile = dir.path().join("sleeper.pid");
    // A grandchild that would outlive a program killed on its own: the group kill stops it.
    let hung = format!("sleep 300 & echo $! > {}; wait", pidfile.display());
    let cases: [(&str, &str, &str, f64); 8] = [
        (
            "only illegal moves",
            "while read l; do echo N; done",
            "the program's last 20 answers were all refused as illegal moves (the last: move 0 (N) is illegal",
            20.0,
        ),
        ("never answers", &hung, "did not answer within 1 s", 5.0),
        (
            "answers after the timeout",
            "read l; sleep 3; echo E",
            "did not answer within 1 s",
            5.0,
        ),
        (
            "crashes",
            "read l; kill -SEGV $$",
            "the program was killed by signal 11 before the game ended",
            5.0,
        ),
        (
            "garbage",
            r"read l; printf 'hello \377\n'",
            "the program wrote a line that is not moves: \"hello \u{fffd}\"",
            5.0,
        ),
        (
            "exits early",
            "read l; exit 3",
            "the program exited with status 3 before the game ended",
            5.0,
        ),
        (
            "a huge line",
            "read l; head -c 3000000 /dev/zero | tr '\\0' N; sleep 300",
            "the program wrote a line longer than 524288 bytes, so it was stopped",
            10.0,
        ),
        ("never reads", "sleep 300", "did not answer within 1 s", 5.0),
    ];
    for (what, program, message, budget) in cases {
        let run = lowerbound(&[
            "bridge",
            "--server",
            &server.url,
            "--adversary",
            "grid/map@1",
            "--param",
            r#"rows=["S.."]"#,
            "--turn-timeout",
            "1",
            "--exec",
            program,
        ])
        .await;
        assert_eq!(run.code, Some(1), "{what}: {}{}", run.stdout, run.stderr);
        assert!(
            run.stderr.contains(message),
            "{what}: expected {message:?} in {:?}",
            run.stderr
        );
        assert!(
            run.seconds < budget,
            "{what}: took {:.1} s, more than {budget} s",
            run.seconds
        );
        assert!(
            run.stderr.contains("which was resigned"),
            "{what}: {}",
            run.stderr
        );
    }
    // The hung program's grandchild was killed with its group.
    let pid = std::fs::read_to_string(&pidfile).unwrap();
    assert!(!alive(pid.trim()), "the program's sleep {pid} outlived it");
    server.stop().await;
}

/// `smoke --exec` fails every game of a bot that sends only illegal moves, and of a silent
/// one, well within a minute; `--timeout` and `--fail-fast` bound the run.
#[tokio::test]
async fn a_misbehaving_bot_fails_a_whole_family_smoke_run_within_a_minute() {
    let server = TemporaryServer::start().await.unwrap();
    let grid_games = smoke_rows(
        &SmokeArgs {
            family: Some("grid".into()),
            exec: Some("true".into()),
            turn_timeout: 1,
            ..SmokeArgs::new(None)
        },
        &server.url,
    )
    .await
    .len();
    server.stop().await;
    assert!(grid_games >= 6, "{grid_games} grid games");
    for (bot, timeout, message) in [
        (
            "while read l; do echo N; done",
            "30",
            "the program's answer was refused as an illegal move",
        ),
        ("sleep 300", "2", "did not answer within 2 s"),
    ] {
        let run = lowerbound(&[
            "smoke",
            "--family",
            "grid",
            "--turn-timeout",
            timeout,
            "--exec",
            bot,
        ])
        .await;
        assert_eq!(run.code, Some(1), "{bot}: {}{}", run.stdout, run.stderr);
        assert!(run.seconds < 60.0, "{bot}: {:.1} s", run.seconds);
        assert!(
            run.stdout
                .contains(&format!("0 passed, {grid_games} failed")),
            "{bot}: {}",
            run.stdout
        );
        let fails = run.stdout.lines().filter(|l| l.contains(message)).count();
        assert_eq!(fails, grid_games, "{bot}: {}", run.stdout);
        // The table is for people: no nulls, a dash where a failed game has no figure, and
        // the program named as it was started.
        assert!(!run.stdout.contains("null"), "{}", run.stdout);
        assert!(
            run.stdout
                .lines()
                .filter(|l| l.contains("FAIL"))
                .all(|l| l.contains("  -  ")),
            "{}",
            run.stdout
        );
        assert!(run.stdout.contains("sleep 300") || run.stdout.contains("while read l"));
    }
    // A budget for the whole run: the game being played fails, nothing more is started.
    let run = lowerbound(&[
        "smoke",
        "--family",
        "grid",
        "--timeout",
        "3",
        "--exec",
        "sleep 300",
    ])
    .await;
    assert_eq!(run.code, Some(1), "{}{}", run.stdout, run.stderr);
    assert!(run.seconds < 10.0, "{:.1} s", run.seconds);
    assert!(
        run.stdout
            .contains("the run's budget of 3 s ran out during this game")
            && run.stdout.contains("0 passed, 1 failed"),
        "{}",
        run.stdout
    );
    // --fail-fast: one failed row and done.
    let run = lowerbound(&[
        "smoke",
        "--family",
        "grid",
        "--fail-fast",
        "--exec",
        "read l; exit 4",
    ])
    .await;
    assert_eq!(run.code, Some(1));
    assert!(
        run.stdout.contains("0 passed, 1 failed") && run.stdout.contains("exited with status 4"),
        "{}",
        run.stdout
    );
}

/// Line lengths in the smoke table are decimals; `--json` keeps the exact fractions.
#[tokio::test]
async fn the_smoke_table_shows_decimals_and_the_json_exact_fractions() {
    let run = lowerbound(&["smoke", "--adversary", "line/door@1"]).await;
    assert_eq!(run.code, Some(0), "{}{}", run.stdout, run.stderr);
    let path_cells: Vec<&str> = run
        .stdout
        .lines()
        .filter_map(|l| l.split("path ").nth(1))
        .map(|rest| rest.split_whitespace().next().unwrap())
        .collect();
    assert!(!path_cells.is_empty(), "{}", run.stdout);
    for cell in &path_cells {
        assert!(
            !cell.contains('/') && cell.parse::<f64>().is_ok(),
            "{cell} is not a decimal"
        );
    }
    let run = lowerbound(&["smoke", "--adversary", "line/door@1", "--json"]).await;
    assert_eq!(run.code, Some(0));
    for line in run.stdout.lines() {
        let row: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(row["ok"], true);
        let path = row["result"]["certificate"]["path"].as_str().unwrap();
        assert!(
            lowerbound::game::ratio::Ratio::parse(path).is_some(),
            "{path}"
        );
    }
}

/// Ctrl-C (SIGINT) during a bridged game stops the bridge at once; the game it leaves is
/// resigned (its place given back), and the message names it.
#[tokio::test]
async fn an_interrupted_bridge_resigns_its_game_and_names_it() {
    let server = TemporaryServer::start().await.unwrap();
    let child = tokio::process::Command::new(env!("CARGO_BIN_EXE_lowerbound"))
        .args([
            "bridge",
            "--exec",
            "sleep 30",
            "--adversary",
            "grid/corridor-2@1",
        ])
        .args(["--server", &server.url])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id().unwrap().to_string();
    // Once the game exists (the program is thinking), interrupt.
    let http = lowerbound_client::http_client();
    let get = |path: String| {
        let request = http.get(format!("{}{path}", server.url));
        async move {
            let body: serde_json::Value = request.send().await.unwrap().json().await.unwrap();
            body
        }
    };
    let listed = || async {
        get("/v1/games?status=running".into()).await["games"]
            .as_array()
            .cloned()
            .unwrap_or_default()
    };
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    let game = loop {
        if let Some(g) = listed().await.first() {
            break g["id"].as_str().unwrap().to_string();
        }
        assert!(std::time::Instant::now() < deadline, "no game was created");
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    };
    let started = std::time::Instant::now();
    let status = std::process::Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().await.unwrap();
    assert!(
        started.elapsed().as_secs_f64() < 5.0,
        "the bridge took long to stop"
    );
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&game),
        "the message names the game: {stderr}"
    );
    assert!(listed().await.is_empty(), "the game is still running");
    let snapshot = get(format!("/v1/games/{game}")).await;
    assert_eq!(snapshot["status"], "resigned", "{snapshot}");
    server.stop().await;
}
