//! The binary as people use it: `serve` prints its address and stops on SIGTERM; `play`
//! prints steps, OPT, ratio and bound; `hunt` finds a strategy's worst polygon and the server
//! certifies it; `openapi` writes the document.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_lowerbound");

/// `lowerbound serve` on a free port with a database in `dir`: the process and its URL, read
/// from the line it prints once it accepts connections.
fn serve(dir: &std::path::Path) -> (std::process::Child, String) {
    let db = format!("sqlite://{}?mode=rwc", dir.join("cli.db").display());
    let mut server = Command::new(BIN)
        .args(["serve", "--listen", "127.0.0.1:0", "--database-url", &db])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(server.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line
        .trim()
        .strip_prefix("listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_string();
    (server, url)
}

#[test]
fn serve_then_play_dfs_over_http_then_stop() {
    let dir = tempfile::tempdir().unwrap();
    let (mut server, url) = serve(dir.path());

    let out = Command::new(BIN)
        .args([
            "play",
            "dfs",
            "--adversary",
            "grid/corridor-2@1",
            "--param",
            "q=20",
        ])
        .args(["--server", &url])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for field in ["steps", "OPT", "ratio", "bound", "exact"] {
        assert!(text.contains(field), "no {field} in:\n{text}");
    }

    let out = Command::new(BIN)
        .args([
            "play",
            "nosuch",
            "--adversary",
            "grid/corridor-2@1",
            "--server",
            &url,
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("dfs"));

    // SIGTERM: a graceful stop within a few seconds.
    let pid = server.id().to_string();
    Command::new("kill").args(["-TERM", &pid]).status().unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(status) = server.try_wait().unwrap() {
            assert!(status.success(), "the server exits cleanly: {status}");
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the server did not stop on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn openapi_writes_the_document() {
    let out = Command::new(BIN).arg("openapi").output().unwrap();
    assert!(out.status.success());
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["openapi"], "3.1.0");
}

/// `hunt` against DFS: a polygon of at most 30 cells on which DFS's 2C - 2 steps are at least
/// 1.8 OPT (what the hunt must find, issue 33), the same for the same seed, written as a MovingAI map, and replayed on a server
/// that certifies the same ratio; a strategy that does not exist is refused with the names.
#[test]
fn hunt_finds_a_worst_polygon_for_dfs_that_the_server_certifies() {
    let dir = tempfile::tempdir().unwrap();
    let (mut server, url) = serve(dir.path());
    let map = dir.path().join("worst.map");
    let hunt = |extra: &[&str]| {
        let out = Command::new(BIN)
            .args([
                "hunt",
                "--strategy",
                "dfs",
                "--cells",
                "30",
                "--games",
                "1000",
            ])
            .args(["--seed", "2", "--json"])
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let found = hunt(&["--server", &url, "--out", map.to_str().unwrap()]);
    let (num, den) = (
        found["ratio"]["num"].as_u64().unwrap(),
        found["ratio"]["den"].as_u64().unwrap(),
    );
    assert!(
        5 * num >= 9 * den,
        "DFS's worst found is only {num}/{den}: {found}"
    );
    let cells = found["cells"].as_u64().unwrap();
    assert!(cells <= 30);
    assert_eq!(
        found["steps"].as_u64(),
        Some(2 * cells - 2),
        "DFS walks 2C - 2"
    );
    assert_eq!(found["game"]["ratio"]["num"], found["ratio"]["num"]);
    assert_eq!(found["game"]["ratio"]["den"], found["ratio"]["den"]);
    let id = found["game"]["id"].as_str().unwrap();
    let picture = found["game"]["picture"].as_str().unwrap();
    assert!(picture.ends_with(&format!("/v1/games/{id}/picture.svg")));
    let text = std::fs::read_to_string(&map).unwrap();
    assert!(text.starts_with("type octile\n"), "{text}");
    // The same seed and games, without the server: the same polygon.
    assert_eq!(hunt(&[])["rows"], found["rows"]);

    let out = Command::new(BIN)
        .args(["hunt", "--strategy", "nosuch", "--games", "1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("smartdfs"));
    server.kill().unwrap();
    let _ = server.wait();
}

/// `hunt --exec`: a program (the Python DFS bot, over the bridge) is hunted on games of a
/// server the hunt starts for itself, then replayed on the server given; what it finds is a
/// DFS worst case (2C - 2 steps). `--method exact` proves the worst polygon of a box and
/// refuses a program with the reason.
#[test]
fn hunt_takes_a_program_and_proves_the_worst_of_a_box() {
    let dir = tempfile::tempdir().unwrap();
    let (mut server, url) = serve(dir.path());
    let bot = format!(
        "python3 {}/clients/python/examples/bridge_dfs.py",
        env!("CARGO_MANIFEST_DIR")
    );
    let run = |args: &[&str]| {
        let out = Command::new(BIN).arg("hunt").args(args).output().unwrap();
        (
            out.status.success(),
            serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap_or_default(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let (ok, found, stderr) = run(&[
        "--exec", &bot, "--cells", "16", "--games", "25", "--seed", "3", "--json",
    ]);
    assert!(ok, "{stderr}");
    let cells = found["cells"].as_u64().unwrap();
    assert_eq!(found["steps"].as_u64(), Some(2 * cells - 2), "{found}");
    assert_eq!(
        found["game"],
        serde_json::Value::Null,
        "no server was given"
    );
    let (ok, replayed, stderr) = run(&[
        "--exec", &bot, "--cells", "16", "--games", "25", "--seed", "3", "--json", "--server", &url,
    ]);
    assert!(ok, "{stderr}");
    assert_eq!(
        replayed["rows"], found["rows"],
        "the same seed, the same polygon"
    );
    assert_eq!(replayed["game"]["ratio"]["num"], found["ratio"]["num"]);

    // A program that dies is named with the polygon it could not play.
    let (ok, _, stderr) = run(&["--exec", "exit 3", "--games", "2"]);
    assert!(!ok);
    assert!(stderr.contains("could not play the polygon"), "{stderr}");

    let (ok, exact, stderr) = run(&[
        "--strategy",
        "dfs",
        "--method",
        "exact",
        "--box",
        "3x4",
        "--json",
    ]);
    assert!(ok, "{stderr}");
    assert_eq!(exact["exact"]["proven_worst"], true, "{exact}");
    assert!(exact["exact"]["polygons"].as_u64().unwrap() > 100);
    let (ok, _, stderr) = run(&["--exec", &bot, "--method", "exact", "--box", "3x3"]);
    assert!(!ok && stderr.contains("bundled strategy"), "{stderr}");
    let (ok, _, stderr) = run(&["--strategy", "dfs", "--method", "exact"]);
    assert!(!ok && stderr.contains("--box"), "{stderr}");
    server.kill().unwrap();
    let _ = server.wait();
}

/// Where OPT is not proven (SmartDFS on `room-32-32-4`: a witness of 860 against a lower bound
/// of 764), `play` shows the ratio as the range it is, never as a certified ratio.
#[test]
fn play_shows_an_unproven_opt_as_a_range() {
    let dir = tempfile::tempdir().unwrap();
    let (mut server, url) = serve(dir.path());
    let out = Command::new(BIN)
        .args(["play", "smartdfs", "--adversary", "grid/map@1"])
        .args(["--param", "map=room-32-32-4", "--server", &url])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let ratio = text
        .lines()
        .find(|l| l.starts_with("ratio"))
        .unwrap_or_else(|| panic!("no ratio line: {text}"));
    assert!(
        ratio.contains("at least") && ratio.contains("at most") && ratio.contains("not proven"),
        "{ratio}"
    );
    assert!(!text.contains("certified ratio"), "{text}");
    server.kill().unwrap();
    let _ = server.wait();
}
