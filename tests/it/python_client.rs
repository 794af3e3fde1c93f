//! The Python client (`clients/python`) against a real server: both examples finish with a
//! certified result, and the library follows the protocol (seq, idempotent retries, resume,
//! problems). Skipped, with a message, where `python3` is not installed.

use crate::common::TestApp;
use serde_json::Value;
use std::path::PathBuf;

fn client_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("clients/python")
}

/// The package's source (`clients/python/src/lowerbound`): what `pip install ./clients/python`
/// installs, imported from the checkout without installing it.
fn package_dir() -> PathBuf {
    client_dir().join("src")
}

fn have_python() -> bool {
    let found = std::process::Command::new("python3")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        eprintln!("skipping: python3 is not installed, so the Python client cannot be tested");
    }
    found
}

/// Runs `python3 ARGS` and returns its standard output, asserting a zero exit.
async fn python(args: &[&str]) -> String {
    let out = tokio::process::Command::new("python3")
        .args(args)
        // No __pycache__ in the source tree.
        .env("PYTHONDONTWRITEBYTECODE", "1")
        // The examples import the package as if installed.
        .env("PYTHONPATH", package_dir())
        .output()
        .await
        .expect("python3 runs");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "python3 {args:?} failed ({}):\n{stdout}\n{stderr}",
        out.status
    );
    stdout
}

/// The JSON object on the last line of an example's output.
fn last_line(stdout: &str) -> Value {
    let line = stdout.lines().last().expect("the example prints a summary");
    serde_json::from_str(line).unwrap_or_else(|e| panic!("{line:?} is not JSON: {e}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_python_examples_finish_with_certified_results() {
    if !have_python() {
        return;
    }
    let app = TestApp::start().await;
    let examples = client_dir().join("examples");
    let dfs = examples.join("dfs_grid.py");
    let dfs = dfs.to_str().unwrap();
    for params in [&["--param", "q=5"][..], &[]] {
        let mut args = vec![dfs, "--server", app.url.as_str()];
        args.extend_from_slice(params);
        let summary = last_line(&python(&args).await);
        assert_eq!(summary["status"], "finished", "{summary}");
        // DFS takes 2C - 2 steps; the server certified OPT for the ratio.
        let steps = summary["steps"].as_u64().unwrap();
        let opt = summary["opt"].as_u64().unwrap();
        assert!(opt > 0 && steps >= opt && steps <= 2 * opt, "{summary}");
        assert!(summary["ratio"]["den"].as_u64().unwrap() > 0, "{summary}");
    }
    let summary = last_line(
        &python(&[
            dfs,
            "--server",
            &app.url,
            "--adversary",
            "grid/map@1",
            "--param",
            "map=maze-32-32-2",
        ])
        .await,
    );
    assert_eq!(summary["status"], "finished", "{summary}");
    let line = examples.join("doubling_line.py");
    let summary = last_line(&python(&[line.to_str().unwrap(), "--server", &app.url]).await);
    assert_eq!(summary["status"], "finished", "{summary}");
    assert_eq!(summary["certified"], true, "{summary}");
    // Doubling against the dynamic adversary at D = 2^20 scores just under 9 (spec/line.md).
    let ratio = summary["ratio"]["value"].as_f64().unwrap();
    assert!((8.5..=9.0).contains(&ratio), "{summary}");
    app.stop().await;
}

/// The library itself: seq tracking, a repeated request answered by the idempotency rule,
/// resuming from id and token, and problems raised with their code.
const LIBRARY_CHECK: &str = r##"
import sys
sys.path.insert(0, sys.argv[1])
url = sys.argv[2]
from lowerbound import Game, ProblemError, IllegalMove, _call
g = Game.create(url, "grid/map@1", {"rows": ["#" * 5, "#S..#", "#" * 5]})
assert g.seq == 0 and g.running
first = g.move("E")
assert g.seq == 1 and first["observation"]["position"] == [1, 0], first
again = _call("POST", f"{url}/v1/games/{g.id}/moves", {"seq": 0, "moves": "E"}, g.token)
assert again == first, (again, first)
h = Game.resume(url, g.id, g.token)
assert h.seq == 1 and h.running
try:
    h.move("N")
    raise SystemExit("a blocked move was accepted")
except IllegalMove as e:
    assert e.status == 422 and e.code == "illegal_move" and e.reason == "blocked", e.problem
    assert e.applied == 0 and e.detail, e.problem
# Nothing was applied, so the request was not accepted: seq stays.
assert h.seq == 1, h.seq
try:
    Game(url, g.id, "not-the-token", seq=h.seq).move("E")
    raise SystemExit("a wrong token was accepted")
except ProblemError as e:
    assert e.status == 401 and e.code == "unauthorized", e.problem
try:
    h.result()
    raise SystemExit("a running game has a result")
except ProblemError as e:
    assert e.code == "game_running", e.problem
try:
    h.move("X")
    raise SystemExit("a bad letter was accepted")
except ProblemError as e:
    assert e.status == 400 and e.code == "validation_failed", e.problem
reply = h.move("EWW")
assert reply["status"] == "finished" and not h.running, reply
assert h.result()["steps"] == 4
print("ok")
"##;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_python_library_follows_the_protocol() {
    if !have_python() {
        return;
    }
    let app = TestApp::start().await;
    let dir = package_dir();
    let out = python(&["-c", LIBRARY_CHECK, dir.to_str().unwrap(), &app.url]).await;
    assert_eq!(out.trim(), "ok");
    app.stop().await;
}
