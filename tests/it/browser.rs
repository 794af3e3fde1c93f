//! The page at `/`: its assets over HTTP, and two games played to the end in a real headless
//! Chromium driven through the Chrome DevTools protocol (over the WebSocket client the tests
//! already use), checking that the result the page shows is the API's.
//!
//! The browser tests look for Chromium at `LOWERBOUND_CHROMIUM` or `/usr/bin/chromium`. When
//! it is missing they print why and pass, except under `CI=true`, where they fail. They save
//! screenshots of the finished games (`web-grid.png`, `web-line.png`, `web-replay.png`,
//! `web-tournament.png`); `LOWERBOUND_PICTURES=docs/pictures` puts them where the README
//! shows them.

use crate::common::{TestApp, assert_problem};
use base64::Engine;
use futures_util::{SinkExt, StreamExt};
use lowerbound::game::adversary::grid_setup;
use lowerbound::game::grid::{GridGame, GridStatus, moves_to_string};
use lowerbound::strategy::{Dfs, play_grid};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio_tungstenite::tungstenite::Message;

type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// How long the page may take to show what a test waits for.
const PAGE_TIMEOUT: Duration = Duration::from_secs(60);

#[tokio::test]
async fn the_page_and_its_assets_are_served_with_types_and_cache_headers() {
    let app = TestApp::start().await;
    let page = app.http.get(format!("{}/", app.url)).send().await.unwrap();
    assert_eq!(page.status(), 200);
    assert_eq!(page.headers()["content-type"], "text/html; charset=utf-8");
    assert_eq!(page.headers()["cache-control"], "no-cache");
    let etag = page.headers()["etag"].to_str().unwrap().to_string();
    let html = page.text().await.unwrap();
    assert!(html.contains("<title>lowerbound"));
    // Nothing is loaded from the network: no absolute URL in the page, script or style.
    assert!(!loads_from_network(&html), "{html}");
    // The page names its assets by version; those versions are cached for good. The script
    // is ES modules in a folder named by their version: the entry point is in the page, and
    // every module of `web/js/` is served beside it.
    let entry: String = html[html.find("<script").expect("a script")..]
        .split('"')
        .find(|part| part.starts_with("/assets/") && part.ends_with("/js/main.js"))
        .expect("the entry module, versioned")
        .to_string();
    let folder = entry.trim_end_matches("main.js").to_string();
    let mut on_disk: Vec<String> =
        std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/web/js"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
    on_disk.sort();
    let served: Vec<String> = lowerbound::http::web::module_names()
        .map(str::to_string)
        .collect();
    assert_eq!(
        served, on_disk,
        "every module of web/js/ is served, and only those"
    );
    let css_start = html
        .find("/assets/style.css?v=")
        .expect("a versioned style sheet");
    let css: String = html[css_start..]
        .chars()
        .take_while(|c| *c != '"')
        .collect();
    let mut urls: Vec<(String, &str)> = served
        .iter()
        .map(|m| (format!("{folder}{m}"), "text/javascript; charset=utf-8"))
        .collect();
    urls.push((css, "text/css; charset=utf-8"));
    for (url, ctype) in urls {
        let name = url.clone();
        let res = app
            .http
            .get(format!("{}{url}", app.url))
            .send()
            .await
            .unwrap();
        assert_eq!(res.status(), 200, "{url}");
        assert_eq!(res.headers()["content-type"], ctype);
        assert_eq!(
            res.headers()["cache-control"],
            "public, max-age=31536000, immutable"
        );
        assert_eq!(res.headers()["x-content-type-options"], "nosniff");
        assert!(
            !loads_from_network(&res.text().await.unwrap()),
            "{name} loads from the network"
        );
    }
    // A browser holding this version gets 304 and no body.
    let again = app
        .http
        .get(format!("{}/", app.url))
        .header("if-none-match", &etag)
        .send()
        .await
        .unwrap();
    assert_eq!(again.status(), 304);
    assert!(again.text().await.unwrap().is_empty());
    // The page does not swallow the API's problem+json 404s.
    let stale = "/assets/0000000000000000/js/main.js".to_string();
    let missing = format!("{folder}nosuch.js");
    for path in [
        "/v1/nosuch",
        "/nosuch",
        "/assets/nosuch.js",
        "/assets/app.js",
        &stale,
        &missing,
    ] {
        assert_problem(&app.get(path).await, 404, "not_found");
    }
    app.stop().await;
}

/// Whether `text` names an absolute URL (the SVG namespace is a name, not a load).
fn loads_from_network(text: &str) -> bool {
    let text = text.replace("http://www.w3.org/2000/svg", "");
    text.contains("http://") || text.contains("https://") || text.contains("//cdn")
}

/// A headless Chromium with a fresh profile, and a DevTools connection to its page.
struct Browser {
    child: tokio::process::Child,
    page: Socket,
    next_id: u64,
    /// Uncaught JavaScript exceptions the page reported.
    exceptions: Vec<String>,
    _profile: tempfile::TempDir,
}

/// Where Chromium is, or why the browser tests cannot run.
fn chromium() -> Result<PathBuf, String> {
    let path = std::env::var_os("LOWERBOUND_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if path.exists() {
        Ok(path)
    } else {
        Err(format!(
            "no Chromium at {} (apt-get install chromium, or set LOWERBOUND_CHROMIUM)",
            path.display()
        ))
    }
}

/// Chromium, or `None` after saying why the test is skipped; under `CI=true` a missing
/// browser fails the test.
async fn browser_or_skip() -> Option<Browser> {
    match chromium() {
        Ok(path) => Some(Browser::launch(&path).await),
        Err(why) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("CI=true needs the browser tests: {why}")
        }
        Err(why) => {
            eprintln!("skipping the browser test: {why}");
            None
        }
    }
}

impl Browser {
    async fn launch(path: &Path) -> Browser {
        let profile = tempfile::tempdir().unwrap();
        let mut child = tokio::process::Command::new(path)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--hide-scrollbars",
                "--window-size=1440,1000",
                "--remote-debugging-port=0",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .kill_on_drop(true)
            .spawn()
            .expect("Chromium starts");
        // Chromium names its DevTools endpoint on standard error.
        let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
        let endpoint = tokio::time::timeout(PAGE_TIMEOUT, async {
            while let Some(line) = lines.next_line().await.unwrap() {
                if let Some(url) = line.strip_prefix("DevTools listening on ") {
                    return url.trim().to_string();
                }
            }
            panic!("Chromium exited without a DevTools endpoint")
        })
        .await
        .expect("Chromium names its DevTools endpoint");
        // Keep draining standard error so Chromium never blocks on a full pipe.
        tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
        let http = endpoint
            .strip_prefix("ws://")
            .and_then(|rest| rest.split('/').next())
            .expect("a ws:// endpoint")
            .to_string();
        let targets = crate::common::get_json(
            &lowerbound_client::http_client(),
            format!("http://{http}/json/list"),
        )
        .await;
        let page_url = targets
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["type"] == "page")
            .and_then(|t| t["webSocketDebuggerUrl"].as_str())
            .expect("a page target")
            .to_string();
        let (page, _) = tokio_tungstenite::connect_async(page_url).await.unwrap();
        let mut browser = Browser {
            child,
            page,
            next_id: 0,
            exceptions: Vec::new(),
            _profile: profile,
        };
        browser.call("Runtime.enable", json!({})).await;
        browser
            .call(
                "Emulation.setDeviceMetricsOverride",
                json!({"width": 1440, "height": 1000, "deviceScaleFactor": 1, "mobile": false}),
            )
            .await;
        browser
    }

    /// One DevTools command and its result (events in between are ignored).
    async fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let frame = json!({"id": id, "method": method, "params": params});
        self.page
            .send(Message::Text(frame.to_string().into()))
            .await
            .unwrap();
        loop {
            let message = tokio::time::timeout(PAGE_TIMEOUT, self.page.next())
                .await
                .unwrap_or_else(|_| panic!("{method} was not answered"))
                .expect("the DevTools connection stays open")
                .unwrap();
            let Message::Text(text) = message else {
                continue;
            };
            let reply: Value = serde_json::from_str(text.as_str()).unwrap();
            if reply["method"] == "Runtime.exceptionThrown" {
                let details = &reply["params"]["exceptionDetails"];
                self.exceptions.push(format!(
                    "{} {}",
                    details["text"], details["exception"]["description"]
                ));
            }
            if reply["id"] == id {
                assert!(reply["error"].is_null(), "{method}: {reply}");
                return reply["result"].clone();
            }
        }
    }

    /// The value of a JavaScript expression in the page.
    async fn eval(&mut self, expression: &str) -> Value {
        let r = self
            .call(
                "Runtime.evaluate",
                json!({"expression": expression, "returnByValue": true, "awaitPromise": true}),
            )
            .await;
        assert!(
            r["exceptionDetails"].is_null(),
            "{expression}: {}",
            r["exceptionDetails"]
        );
        r["result"]["value"].clone()
    }

    /// Waits until `expression` is true in the page.
    async fn wait_for(&mut self, expression: &str) {
        let start = Instant::now();
        while self.eval(&format!("Boolean({expression})")).await != json!(true) {
            assert!(
                start.elapsed() < PAGE_TIMEOUT,
                "the page never showed {expression}; it shows: {}",
                self.eval("document.body.innerText").await
            );
            tokio::time::sleep(Duration::from_millis(25)).await;
        }
    }

    async fn open(&mut self, url: &str) {
        self.call("Page.navigate", json!({ "url": url })).await;
        self.wait_for("document.readyState === 'complete'").await;
    }

    /// Presses and releases a key (`key` as in `KeyboardEvent.key`).
    async fn press(&mut self, key: &str, code: &str, key_code: u32, text: Option<&str>) {
        let mut down = json!({"type": "keyDown", "key": key, "code": code,
                              "windowsVirtualKeyCode": key_code, "nativeVirtualKeyCode": key_code});
        if let Some(t) = text {
            down["text"] = json!(t);
        }
        self.call("Input.dispatchKeyEvent", down).await;
        self.call(
            "Input.dispatchKeyEvent",
            json!({"type": "keyUp", "key": key, "code": code,
                   "windowsVirtualKeyCode": key_code, "nativeVirtualKeyCode": key_code}),
        )
        .await;
    }

    /// Focuses the input `selector`, clears it and types `text` into it.
    async fn type_into(&mut self, selector: &str, text: &str) {
        self.eval(&format!(
            "(() => {{ const i = document.querySelector({selector:?}); i.focus(); i.select(); }})()"
        ))
        .await;
        self.call("Input.insertText", json!({ "text": text })).await;
    }

    /// Chooses an adversary in the page's list, types its parameters and starts a game;
    /// returns the game's id as the page shows it.
    async fn start_game(&mut self, adversary: &str, params: &[(&str, &str)]) -> String {
        self.wait_for(&format!(
            "document.querySelector('#adversary option[value=\"{adversary}\"]')"
        ))
        .await;
        self.eval(&format!(
            "(() => {{ const s = document.querySelector('#adversary'); s.value = {adversary:?};
                       s.dispatchEvent(new Event('change')); }})()"
        ))
        .await;
        for (name, value) in params {
            self.type_into(&format!("#param-{name}"), value).await;
        }
        self.eval("document.querySelector('#start').click()").await;
        self.wait_for("document.body.dataset.gameStatus === 'running'")
            .await;
        self.eval("document.querySelector('#game-id').textContent")
            .await
            .as_str()
            .unwrap()
            .to_string()
    }

    /// The text of the element `selector`.
    async fn text(&mut self, selector: &str) -> String {
        self.eval(&format!("document.querySelector({selector:?}).textContent"))
            .await
            .as_str()
            .unwrap_or_else(|| panic!("no {selector} on the page"))
            .to_string()
    }

    /// Saves a PNG of a finished game's page to `docs/pictures/{name}`, once the server's
    /// picture of it has loaded.
    async fn screenshot(&mut self, name: &str) {
        self.wait_for(
            "(() => { const i = document.querySelector('#server-picture'); return i.complete && i.naturalWidth > 0; })()",
        )
        .await;
        self.screenshot_page(name).await;
    }

    /// Saves a PNG of the page as it is to `docs/pictures/{name}`.
    async fn screenshot_page(&mut self, name: &str) {
        let shot = self
            .call("Page.captureScreenshot", json!({"format": "png"}))
            .await;
        let png = base64::engine::general_purpose::STANDARD
            .decode(shot["data"].as_str().unwrap())
            .unwrap();
        assert!(png.starts_with(b"\x89PNG"));
        let dir = screenshot_dir();
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(name), png).unwrap();
    }

    /// Closes the browser; the page must not have thrown.
    async fn close(mut self) {
        let _ = self.call("Browser.close", json!({})).await;
        let _ = tokio::time::timeout(Duration::from_secs(10), self.child.wait()).await;
        assert!(
            self.exceptions.is_empty(),
            "the page threw: {:?}",
            self.exceptions
        );
    }
}

/// Where screenshots go: `LOWERBOUND_PICTURES` (relative to the repository; the README's are
/// made with `LOWERBOUND_PICTURES=docs/pictures`), else a folder under the build directory, so
/// that a plain test run leaves the tree as it was (every run's game ids differ).
fn screenshot_dir() -> PathBuf {
    match std::env::var_os("LOWERBOUND_PICTURES") {
        Some(dir) => Path::new(env!("CARGO_MANIFEST_DIR")).join(dir),
        None => Path::new(env!("CARGO_TARGET_TMPDIR")).join("screenshots"),
    }
}

/// A ratio as the page writes it: `num/den`, or `num` when the denominator is 1.
fn ratio_text(r: &Value) -> String {
    if r["den"] == 1 {
        r["num"].to_string()
    } else {
        format!("{}/{}", r["num"], r["den"])
    }
}

/// The key that moves the robot one step `letter`.
fn arrow(letter: char) -> (&'static str, u32) {
    match letter {
        'N' => ("ArrowUp", 38),
        'E' => ("ArrowRight", 39),
        'S' => ("ArrowDown", 40),
        'W' => ("ArrowLeft", 37),
        other => panic!("not a move: {other}"),
    }
}

#[tokio::test]
async fn a_simple_polygon_game_played_with_the_arrow_keys_shows_the_apis_result() {
    let Some(mut browser) = browser_or_skip().await else {
        return;
    };
    let app = TestApp::start().await;
    // The adversary is deterministic: DFS played here makes the same walk in the browser.
    let setup = grid_setup("grid/simple-7-6@1", &json!({"blocks": 2})).unwrap();
    let mut local = GridGame::new(setup.adversary, 100_000);
    assert_eq!(play_grid(&mut local, &mut Dfs::new()), GridStatus::Finished);
    let walk = moves_to_string(&local.state().path);

    browser.open(&format!("{}/", app.url)).await;
    let id = browser
        .start_game("grid/simple-7-6@1", &[("blocks", "2")])
        .await;
    let (first, second) = walk.split_at(walk.len() / 2);
    for (i, letter) in first.chars().enumerate() {
        let (key, code) = arrow(letter);
        browser.press(key, key, code, None).await;
        // The page shows each step once the server has answered it over the WebSocket.
        browser
            .wait_for(&format!(
                "document.querySelector('#steps').textContent === '{}'",
                i + 1
            ))
            .await;
    }
    // The rest as fast as the keys go, and one key too many: the page batches keys pressed
    // while a request is out, and the step after the end is refused (or never sent).
    let last = walk.chars().last().unwrap();
    let extra = match last {
        'N' => 'S',
        'S' => 'N',
        'E' => 'W',
        _ => 'E',
    };
    for letter in second.chars().chain([extra]) {
        let (key, code) = arrow(letter);
        browser.press(key, key, code, None).await;
    }
    browser
        .wait_for("document.body.dataset.gameStatus === 'finished' && document.querySelector('#result-ratio')")
        .await;

    let (status, _, result) = app.get(&format!("/v1/games/{id}/result")).await;
    assert_eq!(status, 200, "{result}");
    assert_eq!(result["steps"], walk.len());
    assert_eq!(browser.text("#result-status").await, "finished");
    assert_eq!(
        browser.text("#result-ratio").await,
        ratio_text(&result["ratio"])
    );
    assert_eq!(
        browser.text("#result-steps").await,
        result["steps"].to_string()
    );
    assert_eq!(
        browser.text("#result-opt").await,
        result["opt"]["length"].to_string()
    );
    let exact = if result["opt"]["exact"] == true {
        "yes"
    } else {
        "no"
    };
    assert!(browser.text("#result-exact").await.starts_with(exact));
    assert_eq!(
        browser.text("#result-bound").await,
        result["bound"]["value"].as_str().unwrap()
    );
    // The witness tour is drawn over the final polygon.
    assert_eq!(
        browser
            .eval("document.querySelectorAll('#board svg .witness').length")
            .await,
        json!(1)
    );
    browser.screenshot("web-grid.png").await;
    browser.close().await;
    app.stop().await;
}

#[tokio::test]
async fn a_line_game_played_by_typing_turn_points_shows_the_apis_result() {
    let Some(mut browser) = browser_or_skip().await else {
        return;
    };
    let app = TestApp::start().await;
    browser.open(&format!("{}/", app.url)).await;
    let id = browser
        .start_game("line/door@1", &[("horizon", "64")])
        .await;
    // Doubling, typed as turn points, one line at a time; the door is found at the latest when
    // the last turn covers both sides to the horizon.
    let turns = ["1", "-2", "4", "-8", "16", "-32", "64", "-64"];
    let mut typed = 0;
    for turn in turns {
        if browser.eval("document.body.dataset.gameStatus").await == json!("finished") {
            break;
        }
        browser.type_into("#turn", turn).await;
        browser.press("Enter", "Enter", 13, Some("\r")).await;
        typed += 1;
        browser
            .wait_for(&format!(
                "document.querySelector('#steps').textContent === '{typed}' || document.body.dataset.gameStatus === 'finished'"
            ))
            .await;
    }
    browser
        .wait_for("document.body.dataset.gameStatus === 'finished' && document.querySelector('#result-ratio')")
        .await;

    let (status, _, result) = app.get(&format!("/v1/games/{id}/result")).await;
    assert_eq!(status, 200, "{result}");
    assert_eq!(result["found"], true, "{result}");
    assert_eq!(result["commands"], typed, "{result}");
    let commands = &result["certificate"]["commands"];
    for (i, turn) in turns.iter().take(typed).enumerate() {
        assert_eq!(commands[i]["goto"], *turn, "{commands}");
    }
    assert_eq!(browser.text("#result-status").await, "finished");
    assert_eq!(
        browser.text("#result-ratio").await,
        ratio_text(&result["ratio"])
    );
    assert_eq!(browser.text("#result-steps").await, typed.to_string());
    assert_eq!(
        browser.text("#result-bound").await,
        result["bound"]["finite"].as_str().unwrap()
    );
    let target = &result["certificate"]["target"];
    assert!(
        browser
            .text("#result-target")
            .await
            .contains(target["distance"].as_str().unwrap())
    );
    browser.screenshot("web-line.png").await;
    browser.close().await;
    app.stop().await;
}

#[tokio::test]
async fn a_replay_steps_to_the_apis_result_and_a_leaderboard_shows_the_apis_ranks() {
    let Some(mut browser) = browser_or_skip().await else {
        return;
    };
    let app = TestApp::start().await;
    // A corridor game played by DFS through the API.
    let setup = grid_setup("grid/corridor-2@1", &json!({"q": 4})).unwrap();
    let mut local = GridGame::new(setup.adversary, 10_000);
    assert_eq!(play_grid(&mut local, &mut Dfs::new()), GridStatus::Finished);
    let walk = moves_to_string(&local.state().path);
    let game = app.create("grid/corridor-2@1", json!({"q": 4})).await;
    let (half, rest) = walk.split_at(walk.len() / 2);
    assert_eq!(app.moves(&game, 0, json!(half)).await.0, 200);
    let (_, _, reply) = app.moves(&game, 1, json!(rest)).await;
    let result = &reply["result"];
    let id = game["id"].as_str().unwrap();

    browser.open(&format!("{}/", app.url)).await;
    browser
        .eval("document.querySelector('#tab-replay').click()")
        .await;
    browser.type_into("#replay-id", id).await;
    browser.press("Enter", "Enter", 13, Some("\r")).await;
    browser
        .wait_for("!document.querySelector('#replay-stepper').hidden")
        .await;
    assert_eq!(
        browser.text("#replay-position").await,
        format!("step 0 of {}", walk.len())
    );
    browser
        .eval("document.querySelector('#replay-next').click()")
        .await;
    assert_eq!(
        browser.text("#replay-position").await,
        format!("step 1 of {}", walk.len())
    );
    assert!(
        browser
            .eval("document.querySelector('#replay-result-ratio')")
            .await
            .is_null()
    );
    browser
        .eval("document.querySelector('#replay-last').click()")
        .await;
    assert_eq!(
        browser.text("#replay-result-ratio").await,
        ratio_text(&result["ratio"])
    );
    browser.screenshot_page("web-replay.png").await;

    // A tournament of two house entrants: the page ranks them as the API does.
    let entrant =
        |name: &str| json!({"name": name, "version": "1", "kind": "house", "strategy": name});
    let spec = json!({"name": "corridors", "entrants": [entrant("dfs"), entrant("greedy")],
        "cells": [{"adversary": "grid/corridor-2@1", "params": {"q": 2}},
                  {"adversary": "grid/corridor-2@1", "params": {"q": 6}}]});
    let (st, _, created) = app
        .call(reqwest::Method::POST, "/v1/tournaments", Some(spec), None)
        .await;
    assert_eq!(st, 201, "{created}");
    let tid = created["id"].as_str().unwrap();
    let started = Instant::now();
    while app.get(&format!("/v1/tournaments/{tid}")).await.2["status"] != "finished" {
        assert!(started.elapsed() < PAGE_TIMEOUT);
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let (_, _, board) = app.get(&format!("/v1/tournaments/{tid}/leaderboard")).await;
    browser
        .eval("document.querySelector('#tab-tournaments').click()")
        .await;
    browser
        .wait_for(&format!(
            "document.querySelector('#tournament-list tr[data-id=\"{tid}\"]')"
        ))
        .await;
    browser
        .eval(&format!(
            "document.querySelector('#tournament-list tr[data-id=\"{tid}\"]').click()"
        ))
        .await;
    browser
        .wait_for("document.querySelectorAll('#leaderboard tr').length === 3")
        .await;
    let shown = browser
        .eval("[...document.querySelectorAll('#leaderboard tr')].slice(1).map(r => [r.cells[1].textContent, r.cells[2].textContent])")
        .await;
    let expected: Vec<Value> = board["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| json!([r["entrant"], ratio_text(&r["worst"])]))
        .collect();
    assert_eq!(shown, json!(expected));
    browser
        .wait_for("(() => { const i = document.querySelector('#plot img'); return i && i.complete && i.naturalWidth > 0; })()")
        .await;
    browser.screenshot_page("web-tournament.png").await;
    browser.close().await;
    app.stop().await;
}

impl Browser {
    /// Where the centre of the element `selector` is on the page, in CSS pixels.
    async fn centre_of(&mut self, selector: &str) -> (f64, f64) {
        let r = self
            .eval(&format!(
                "(() => {{ const b = document.querySelector({selector:?}).getBoundingClientRect();
                           return [b.x + b.width / 2, b.y + b.height / 2]; }})()"
            ))
            .await;
        (r[0].as_f64().unwrap(), r[1].as_f64().unwrap())
    }

    /// A mouse event at (x, y) with the left button (`mousePressed`, `mouseMoved` held,
    /// `mouseReleased`).
    async fn mouse(&mut self, kind: &str, (x, y): (f64, f64)) {
        let buttons = if kind == "mouseReleased" { 0 } else { 1 };
        self.call(
            "Input.dispatchMouseEvent",
            json!({"type": kind, "x": x, "y": y, "button": "left", "buttons": buttons, "clickCount": 1}),
        )
        .await;
    }

    /// Drags the mouse over the editor cells `cells` ((column, row) from the top-left), as a
    /// person paints with a pressed button.
    async fn paint(&mut self, cells: &[(u32, u32)]) {
        let at = |c: &(u32, u32)| format!("#editor rect[data-cell=\"{},{}\"]", c.0, c.1);
        let first = self.centre_of(&at(&cells[0])).await;
        self.mouse("mousePressed", first).await;
        let mut last = first;
        for c in &cells[1..] {
            last = self.centre_of(&at(c)).await;
            self.mouse("mouseMoved", last).await;
        }
        self.mouse("mouseReleased", last).await;
    }
}

#[tokio::test]
async fn the_workbench_draws_a_polygon_watches_smartdfs_and_compares_strategies() {
    let Some(mut browser) = browser_or_skip().await else {
        return;
    };
    let app = TestApp::start().await;
    browser.open(&format!("{}/", app.url)).await;
    browser
        .eval("document.querySelector('#tab-workbench').click()")
        .await;
    // A new empty 6 x 4 grid; a 4 x 2 room painted by dragging along its two rows, a tail
    // clicked cell by cell, then the start placed on the room's south-west cell.
    browser.type_into("#ed-width", "6").await;
    browser.type_into("#ed-height", "4").await;
    browser
        .eval("document.querySelector('#ed-resize').click()")
        .await;
    browser.paint(&[(1, 1), (2, 1), (3, 1), (4, 1)]).await;
    browser.paint(&[(1, 2), (2, 2), (3, 2), (4, 2)]).await;
    browser.paint(&[(4, 3)]).await;
    browser
        .eval("document.querySelector('#ed-start-mode').click()")
        .await;
    browser.paint(&[(1, 2)]).await;
    browser
        .wait_for("document.querySelector('#ed-info').textContent.startsWith('9 free cells, start at column 1, row 2')")
        .await;
    browser
        .eval("document.querySelector('#ed-export').click()")
        .await;
    let rows = browser
        .eval("document.querySelector('#ed-rows').value")
        .await;
    assert_eq!(rows, json!("######\n#....#\n#S...#\n####.#"));
    // Watch SmartDFS on it step by step to the end: the page's result is the API's.
    browser
        .wait_for("document.querySelector('#wb-source option[value=\"editor\"]')")
        .await;
    browser.type_into("#wb-speed", "5").await;
    browser
        .eval("document.querySelector('#wb-strategy').value = 'smartdfs'; document.querySelector('#wb-watch').click()")
        .await;
    browser
        .wait_for("document.querySelector('#wb-result-ratio')")
        .await;
    let id = browser
        .eval("document.querySelector('#watch-title').dataset.game")
        .await;
    let (st, _, result) = app
        .get(&format!("/v1/games/{}/result", id.as_str().unwrap()))
        .await;
    assert_eq!(st, 200, "{result}");
    assert_eq!(result["polygon"]["cells"], 9);
    assert_eq!(
        browser.text("#wb-result-ratio").await,
        ratio_text(&result["ratio"])
    );
    assert_eq!(
        browser.text("#wb-result-steps").await,
        result["steps"].to_string()
    );
    assert!(
        browser
            .text("#wb-position")
            .await
            .starts_with(&format!("step {0} of {0}", result["steps"]))
    );
    browser.screenshot_page("web-workbench.png").await;
    // A grid/random@1 polygon in the editor, then DFS and SmartDFS side by side on it.
    browser.type_into("#rnd-cells", "40").await;
    browser.type_into("#rnd-seed", "3").await;
    browser
        .eval("document.querySelector('#rnd-fill').click()")
        .await;
    browser
        .wait_for(
            "document.querySelector('#ed-info').textContent.startsWith('40 free cells, start')",
        )
        .await;
    browser
        .eval("document.querySelector('#cmp-run').click()")
        .await;
    browser
        .wait_for("document.querySelectorAll('#cmp-table tr[data-strategy]').length === 2")
        .await;
    for strategy in ["dfs", "smartdfs"] {
        let row = format!("#cmp-table tr[data-strategy=\"{strategy}\"]");
        let game = browser
            .eval(&format!("document.querySelector({row:?}).dataset.game"))
            .await;
        let (_, _, r) = app
            .get(&format!("/v1/games/{}/result", game.as_str().unwrap()))
            .await;
        assert_eq!(r["polygon"]["cells"], 40, "{r}");
        assert_eq!(
            browser.text(&format!("{row} td.ratio")).await,
            ratio_text(&r["ratio"]),
            "{strategy}"
        );
        if strategy == "dfs" {
            assert_eq!(r["steps"], 78, "DFS takes 2C - 2 steps");
        }
    }
    browser.screenshot_page("web-workbench-compare.png").await;
    browser.close().await;
    app.stop().await;
}

/// The workbench's hunt: started from the page against DFS, it ends with the API's hunt
/// result shown exactly, and "Load into the editor" puts that polygon in the editor.
#[tokio::test]
async fn the_workbench_finds_a_strategys_worst_polygon_and_loads_it() {
    let Some(mut browser) = browser_or_skip().await else {
        return;
    };
    let app = TestApp::start().await;
    browser.open(&format!("{}/", app.url)).await;
    browser
        .eval("document.querySelector('#tab-workbench').click()")
        .await;
    browser
        .wait_for("document.querySelector('#hunt-start')")
        .await;
    browser
        .eval("document.querySelector('#wb-strategy').value = 'dfs'; document.querySelector('#wb-strategy').dispatchEvent(new Event('change'))")
        .await;
    browser.type_into("#hunt-cells", "16").await;
    browser.type_into("#hunt-games", "300").await;
    browser.type_into("#hunt-seed", "4").await;
    browser
        .eval("document.querySelector('#hunt-start').click()")
        .await;
    browser
        .wait_for("document.querySelector('#hunt-ratio')")
        .await;
    let id = browser
        .eval("document.querySelector('#hunt-title').dataset.hunt")
        .await;
    let (status, _, hunt) = app
        .get(&format!("/v1/hunts/{}", id.as_str().unwrap()))
        .await;
    assert_eq!(status, 200, "{hunt}");
    assert_eq!(hunt["status"], "finished");
    assert_eq!(hunt["spec"]["strategy"], "dfs");
    assert_eq!(hunt["spec"]["cells"], 16);
    let worst = &hunt["result"]["worst"];
    assert_eq!(
        browser.text("#hunt-ratio").await,
        ratio_text(&worst["ratio"])
    );
    assert_eq!(
        browser.text("#hunt-steps").await,
        worst["steps"].to_string()
    );
    assert_eq!(browser.text("#hunt-status").await, "finished");
    browser
        .eval("document.querySelector('#hunt-load').click(); document.querySelector('#ed-export').click()")
        .await;
    let rows = browser
        .eval("document.querySelector('#ed-rows').value")
        .await;
    let expected: Vec<&str> = worst["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_str().unwrap())
        .collect();
    assert_eq!(rows, json!(expected.join("\n")));
    browser.screenshot_page("web-hunt.png").await;
    browser.close().await;
    app.stop().await;
}
