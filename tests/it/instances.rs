//! Several server processes on one PostgreSQL database behind a load balancer that routes at
//! random: every request of a game may reach any instance, and each answers as a single
//! server would. Games are played by the bundled strategies with every request (create,
//! move, retry, snapshot, result, WebSocket) sent to a random instance; they finish with the
//! results one instance alone gives, every snapshot shows every acknowledged move, a retry
//! gets the first reply, and killing an instance mid-game loses no acknowledged move.
//!
//! Needs `LOWERBOUND_TEST_POSTGRES_URL` (skipped without it, a failure under `CI=true`). One
//! SQLite file, by contrast, is served by one process: a second is refused at start.

use crate::common::pg::with_schema;
use crate::common::{TestApp, start_server_process};
use futures_util::{SinkExt, StreamExt};
use lowerbound::game::driver::strategy_for;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

/// The games each test plays: an adversary, its parameters and a bundled strategy.
fn games() -> Vec<(&'static str, Value, &'static str)> {
    vec![
        ("grid/corridor-2@1", json!({"q": 6}), "dfs"),
        ("grid/corridor-2@1", json!({"q": 9}), "smartdfs"),
        ("grid/simple-7-6@1", json!({"blocks": 3}), "dfs"),
        ("grid/simple-search@1", json!({"blocks": 2}), "greedy"),
        ("grid/map@1", json!({"map": "maze-32-32-2"}), "dfs"),
        ("grid/map@1", json!({"map": "empty-8-8"}), "cellexplore"),
        ("line/door@1", json!({"horizon": 1000}), "doubling"),
        ("rays/star@1", json!({"rays": 3, "horizon": 1024}), "cyclic"),
    ]
}

/// `(status, body)` of a request to `url`.
async fn call(
    http: &reqwest::Client,
    method: reqwest::Method,
    url: String,
    body: Option<&Value>,
    token: Option<&str>,
) -> (u16, Value) {
    let mut req = http.request(method, &url);
    if let Some(b) = body {
        req = req.json(b);
    }
    if let Some(t) = token {
        req = req.bearer_auth(t);
    }
    let res = req.send().await.unwrap_or_else(|e| panic!("{url}: {e}"));
    let status = res.status().as_u16();
    (status, res.json().await.unwrap_or(Value::Null))
}

/// What a played game came to: its result, and how many requests were acknowledged.
struct Played {
    result: Value,
    requests: u64,
}

/// Plays one game with `strategy`, sending every request to an instance `pick` chooses (a
/// random one, or always the same). After each acknowledged move it also reads the game's
/// snapshot from some instance (it must show the move) and, now and then, sends the same
/// request again to another one (it must get the same reply).
async fn play_http(
    urls: &[String],
    pick: &mut (dyn FnMut() -> usize + Send),
    (adversary, params, strategy): &(&str, Value, &str),
    seed: u64,
) -> Played {
    let http = lowerbound_client::http_client();
    let body = json!({"adversary": adversary, "params": params, "seed": seed});
    let (st, created) = call(
        &http,
        reqwest::Method::POST,
        format!("{}/v1/games", urls[pick()]),
        Some(&body),
        None,
    )
    .await;
    assert_eq!(st, 201, "{created}");
    let id = created["id"].as_str().unwrap().to_string();
    let token = created["token"].as_str().unwrap().to_string();
    let mut next = strategy_for(strategy, adversary, Some(seed)).unwrap();
    next.start(&created).unwrap();
    let mut observation = created["observation"].clone();
    let mut seq = 0u64;
    let mut status = created["status"].as_str().unwrap().to_string();
    let mut tries = 0;
    while status == "running" {
        let Some(moves) = next.moves(&observation) else {
            panic!("{strategy} stopped in a running game {id}");
        };
        let request = json!({"seq": seq, "moves": moves});
        let url = format!("{}/v1/games/{id}/moves", urls[pick()]);
        let (st, reply) = call(
            &http,
            reqwest::Method::POST,
            url,
            Some(&request),
            Some(&token),
        )
        .await;
        assert!(
            st == 200 || st == 422,
            "{adversary} seq {seq}: {st} {reply}"
        );
        tries += 1;
        if tries % 3 == 0 {
            // A retry of the same request, elsewhere: the first reply again.
            let url = format!("{}/v1/games/{id}/moves", urls[pick()]);
            let again = call(
                &http,
                reqwest::Method::POST,
                url,
                Some(&request),
                Some(&token),
            )
            .await;
            assert_eq!(again, (st, reply.clone()), "a retry of seq {seq} of {id}");
        }
        seq = reply["seq"].as_u64().unwrap();
        status = reply
            .get("game_status")
            .or(reply.get("status").filter(|s| s.is_string()))
            .and_then(Value::as_str)
            .unwrap()
            .to_string();
        observation = reply["observation"].clone();
        // Read-your-writes on any instance.
        let (st, snap) = call(
            &http,
            reqwest::Method::GET,
            format!("{}/v1/games/{id}", urls[pick()]),
            None,
            None,
        )
        .await;
        assert_eq!(st, 200);
        assert_eq!(
            snap["seq"], seq,
            "a snapshot missing an acknowledged move of {id}"
        );
        assert_eq!(snap["status"], status.as_str());
    }
    let (st, result) = call(
        &http,
        reqwest::Method::GET,
        format!("{}/v1/games/{id}/result", urls[pick()]),
        None,
        None,
    )
    .await;
    assert_eq!(st, 200, "{result}");
    Played {
        result,
        requests: seq,
    }
}

/// Plays one game over WebSockets: each stretch of moves on a socket to a random instance,
/// the next stretch on another.
async fn play_ws(
    urls: &[String],
    rng: &mut Pcg64,
    (adversary, params, strategy): &(&str, Value, &str),
    seed: u64,
) -> Played {
    let http = lowerbound_client::http_client();
    let body = json!({"adversary": adversary, "params": params, "seed": seed});
    let base = &urls[rng.random_range(0..urls.len())];
    let (st, created) = call(
        &http,
        reqwest::Method::POST,
        format!("{base}/v1/games"),
        Some(&body),
        None,
    )
    .await;
    assert_eq!(st, 201, "{created}");
    let id = created["id"].as_str().unwrap().to_string();
    let token = created["token"].as_str().unwrap().to_string();
    let mut next = strategy_for(strategy, adversary, Some(seed)).unwrap();
    next.start(&created).unwrap();
    let mut observation = created["observation"].clone();
    let (mut seq, mut running) = (0u64, true);
    while running {
        let base = &urls[rng.random_range(0..urls.len())];
        let ws = format!(
            "{}/v1/games/{id}/ws?token={token}",
            base.replace("http://", "ws://")
        );
        let (mut socket, _) = tokio_tungstenite::connect_async(ws)
            .await
            .expect("the upgrade");
        for _ in 0..rng.random_range(1..6) {
            let Some(moves) = next.moves(&observation) else {
                panic!("{strategy} stopped in a running game");
            };
            let frame = json!({"type": "move", "seq": seq, "moves": moves});
            socket
                .send(Message::Text(frame.to_string().into()))
                .await
                .unwrap();
            let reply = loop {
                match socket.next().await.expect("a reply").unwrap() {
                    Message::Text(t) => break serde_json::from_str::<Value>(t.as_str()).unwrap(),
                    _ => continue,
                }
            };
            let reply = if reply["type"] == "error" {
                assert_eq!(reply["problem"]["code"], "illegal_move", "{reply}");
                reply["problem"].clone()
            } else {
                reply
            };
            seq = reply["seq"].as_u64().unwrap();
            observation = reply["observation"].clone();
            let status = reply
                .get("game_status")
                .or(reply.get("status").filter(|s| s.is_string()))
                .and_then(Value::as_str)
                .unwrap();
            if status != "running" {
                running = false;
                break;
            }
        }
        let _ = socket.close(None).await;
    }
    let base = &urls[rng.random_range(0..urls.len())];
    let (st, result) = call(
        &http,
        reqwest::Method::GET,
        format!("{base}/v1/games/{id}/result"),
        None,
        None,
    )
    .await;
    assert_eq!(st, 200, "{result}");
    Played {
        result,
        requests: seq,
    }
}

/// How many cached games the instances found behind the store and reloaded, in all.
async fn stale_reloads(urls: &[String]) -> f64 {
    let http = lowerbound_client::http_client();
    let mut total = 0.0;
    for url in urls {
        let text = http
            .get(format!("{url}/metrics"))
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap();
        total += text
            .lines()
            .find_map(|l| l.strip_prefix("lowerbound_stale_game_reloads_total "))
            .and_then(|v| v.parse::<f64>().ok())
            .expect("the metric is there");
    }
    total
}

/// The results of the games on one instance alone, sticky: the reference.
async fn reference_results() -> Vec<(Value, u64)> {
    let app = TestApp::start().await;
    let urls = vec![app.url.clone()];
    let mut out = Vec::new();
    for (i, g) in games().iter().enumerate() {
        let played = play_http(&urls, &mut || 0, g, i as u64).await;
        out.push((played.result, played.requests));
    }
    app.stop().await;
    out
}

async fn instances(url: &str, n: usize) -> (Vec<tokio::process::Child>, Vec<String>) {
    let mut children = Vec::new();
    let mut urls = Vec::new();
    for _ in 0..n {
        let (child, u) = start_server_process(url, &[], &["--requests-per-second", "0"])
            .await
            .unwrap();
        children.push(child);
        urls.push(u);
    }
    (children, urls)
}

#[tokio::test]
async fn two_instances_answer_every_request_of_concurrent_games_routed_at_random() {
    with_schema(
        "two_instances_answer_every_request_of_concurrent_games_routed_at_random",
        |url| async move {
            let expected = reference_results().await;
            let (_children, urls) = instances(&url, 2).await;
            // Every game at once, twice over, each request to a random instance.
            let mut tasks = Vec::new();
            for round in 0..2u64 {
                for (i, g) in games().into_iter().enumerate() {
                    let urls = urls.clone();
                    tasks.push(tokio::spawn(async move {
                        let mut rng = Pcg64::seed_from_u64(round * 100 + i as u64);
                        let n = urls.len();
                        let played =
                            play_http(&urls, &mut || rng.random_range(0..n), &g, i as u64).await;
                        (i, (played.result, played.requests))
                    }));
                }
            }
            for t in tasks {
                let (i, played) = t.await.unwrap();
                assert_eq!(played, expected[i], "game {i} differs from one instance's");
            }
            // The routing did send requests to instances whose cached games were behind.
            assert!(stale_reloads(&urls).await > 10.0);
        },
    )
    .await;
}

#[tokio::test]
async fn three_instances_serve_websockets_and_lose_nothing_when_one_is_killed() {
    with_schema(
        "three_instances_serve_websockets_and_lose_nothing_when_one_is_killed",
        |url| async move {
            let expected = reference_results().await;
            let (mut children, urls) = instances(&url, 3).await;
            // WebSockets to random instances, every game at once.
            let mut tasks = Vec::new();
            for (i, g) in games().into_iter().enumerate() {
                let urls = urls.clone();
                tasks.push(tokio::spawn(async move {
                    let mut rng = Pcg64::seed_from_u64(7 + i as u64);
                    let played = play_ws(&urls, &mut rng, &g, i as u64).await;
                    (i, (played.result, played.requests))
                }));
            }
            for t in tasks {
                let (i, played) = t.await.unwrap();
                assert_eq!(played, expected[i], "game {i} over WebSockets");
            }
            // Games under way on all three; then one instance dies, and the others go on.
            let http = lowerbound_client::http_client();
            let (adversary, params, strategy) = ("grid/map@1", json!({"map": "empty-8-8"}), "dfs");
            let mut half_played = Vec::new();
            for k in 0..3u64 {
                let base = &urls[k as usize % 3];
                let body = json!({"adversary": adversary, "params": params, "seed": 4});
                let (_, created) = call(
                    &http,
                    reqwest::Method::POST,
                    format!("{base}/v1/games"),
                    Some(&body),
                    None,
                )
                .await;
                let id = created["id"].as_str().unwrap().to_string();
                let token = created["token"].as_str().unwrap().to_string();
                let mut next = strategy_for(strategy, adversary, Some(4)).unwrap();
                next.start(&created).unwrap();
                let mut observation = created["observation"].clone();
                for seq in 0..40u64 {
                    let moves = next.moves(&observation).unwrap();
                    let (st, reply) = call(
                        &http,
                        reqwest::Method::POST,
                        format!("{}/v1/games/{id}/moves", urls[(k + seq) as usize % 3]),
                        Some(&json!({"seq": seq, "moves": moves})),
                        Some(&token),
                    )
                    .await;
                    assert_eq!(st, 200, "{reply}");
                    observation = reply["observation"].clone();
                }
                half_played.push((id, token, next, observation));
            }
            children[0].start_kill().unwrap();
            children[0].wait().await.unwrap();
            let alive = &urls[1..];
            let single = {
                let app = TestApp::start().await;
                let r = play_http(
                    std::slice::from_ref(&app.url),
                    &mut || 0,
                    &(adversary, params.clone(), strategy),
                    4,
                )
                .await;
                app.stop().await;
                r.result
            };
            for (n, (id, token, mut next, mut observation)) in half_played.into_iter().enumerate() {
                let (_, snap) = call(
                    &http,
                    reqwest::Method::GET,
                    format!("{}/v1/games/{id}", alive[n % 2]),
                    None,
                    None,
                )
                .await;
                assert_eq!(
                    snap["seq"], 40,
                    "every acknowledged move survives the instance"
                );
                let mut seq = 40u64;
                loop {
                    let moves = next.moves(&observation).unwrap();
                    let (st, reply) = call(
                        &http,
                        reqwest::Method::POST,
                        format!("{}/v1/games/{id}/moves", alive[(n + seq as usize) % 2]),
                        Some(&json!({"seq": seq, "moves": moves})),
                        Some(&token),
                    )
                    .await;
                    assert_eq!(st, 200, "{reply}");
                    seq += 1;
                    observation = reply["observation"].clone();
                    if reply["status"] != "running" {
                        assert_eq!(reply["result"], single);
                        break;
                    }
                }
            }
        },
    )
    .await;
}

/// The snapshot of game `id` from `url` once `done` holds for it (at most `secs`).
async fn snapshot_when(url: &str, id: &str, secs: u64, done: impl Fn(&Value) -> bool) -> Value {
    let http = lowerbound_client::http_client();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(secs);
    loop {
        let (st, snap) = call(
            &http,
            reqwest::Method::GET,
            format!("{url}/v1/games/{id}"),
            None,
            None,
        )
        .await;
        assert_eq!(st, 200, "{snap}");
        if done(&snap) {
            return snap;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "{id}: waited {secs} s: {snap}"
        );
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
}

#[tokio::test]
async fn a_house_game_goes_on_on_another_instance_when_its_own_is_killed() {
    with_schema(
        "a_house_game_goes_on_on_another_instance_when_its_own_is_killed",
        |url| async move {
            let (mut children, urls) = instances(&url, 2).await;
            let http = lowerbound_client::http_client();
            let params = json!({"cells": 60, "seed": 3});
            let (st, created) = call(
                &http,
                reqwest::Method::POST,
                format!("{}/v1/games", urls[0]),
                Some(&json!({"adversary": "grid/random@1", "params": params,
                             "house": "dfs", "pace_ms": 20})),
                None,
            )
            .await;
            assert_eq!(st, 201, "{created}");
            let id = created["id"].as_str().unwrap().to_string();
            let before = snapshot_when(&urls[1], &id, 30, |s| s["seq"].as_u64() >= Some(5)).await;
            assert_eq!(before["status"], "running", "{before}");
            // Killed, not stopped: its lease is not handed back and must go stale.
            children[0].start_kill().unwrap();
            children[0].wait().await.unwrap();
            let after = snapshot_when(&urls[1], &id, 60, |s| s["status"] != "running").await;
            assert_eq!(after["status"], "finished", "{after}");
            // The game DFS plays alone, one move a request, none sent twice.
            let setup = lowerbound::game::adversary::grid_setup("grid/random@1", &params).unwrap();
            let mut game = lowerbound::game::grid::GridGame::new(setup.adversary, u64::MAX);
            lowerbound::strategy::play_grid(&mut game, &mut lowerbound::strategy::Dfs::new());
            let steps = game.state().steps;
            assert_eq!(after["steps"].as_u64(), Some(steps), "{after}");
            assert_eq!(after["seq"].as_u64(), Some(steps), "{after}");
        },
    )
    .await;
}

#[tokio::test]
async fn a_second_server_on_a_served_sqlite_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let db = format!("sqlite://{}?mode=rwc", dir.path().join("one.db").display());
    let (mut first, url) = start_server_process(&db, &[], &[]).await.unwrap();
    let pid = first.id().unwrap();
    let refused = start_server_process(&db, &[], &[])
        .await
        .expect_err("a second server is refused");
    assert!(
        refused.contains(&format!(
            "is already served by another process (pid {pid} holds the lock"
        )) && refused.contains("one process per SQLite file")
            && refused.contains("postgres://"),
        "{refused}"
    );
    // The first goes on serving; once it is gone, the file is free again.
    let http = lowerbound_client::http_client();
    assert_eq!(
        call(
            &http,
            reqwest::Method::GET,
            format!("{url}/healthz"),
            None,
            None
        )
        .await
        .0,
        200
    );
    first.start_kill().unwrap();
    first.wait().await.unwrap();
    let (_second, url) = start_server_process(&db, &[], &[])
        .await
        .expect("the file is free");
    assert_eq!(
        call(
            &http,
            reqwest::Method::GET,
            format!("{url}/healthz"),
            None,
            None
        )
        .await
        .0,
        200
    );
}

/// The running-games limit is the store's count: games created on one instance count on the
/// other, and a game that ends on either (resigned there, abandoned by whichever instance
/// finds it idle) gives its place back on both.
#[tokio::test]
async fn an_address_s_running_games_are_counted_over_every_instance() {
    with_schema(
        "an_address_s_running_games_are_counted_over_every_instance",
        |url| async move {
            let mut children = Vec::new();
            let mut urls = Vec::new();
            for _ in 0..2 {
                let (child, u) = start_server_process(
                    &url,
                    &[],
                    &[
                        "--requests-per-second",
                        "0",
                        "--live-games-per-client",
                        "2",
                        "--game-idle-timeout",
                        "3",
                    ],
                )
                .await
                .unwrap();
                children.push(child);
                urls.push(u);
            }
            let http = lowerbound_client::http_client();
            let post = reqwest::Method::POST;
            let create = json!({"adversary": "grid/corridor-2@1", "params": {"q": 6}});
            let new_game = |i: usize| {
                call(
                    &http,
                    post.clone(),
                    format!("{}/v1/games", urls[i]),
                    Some(&create),
                    None,
                )
            };
            let (status, a) = new_game(0).await;
            assert_eq!(status, 201, "{a}");
            let (status, b) = new_game(1).await;
            assert_eq!(status, 201, "{b}");
            // Two running games, one on each instance: the third is refused on either.
            for i in 0..2 {
                let (status, refused) = new_game(i).await;
                assert_eq!(status, 429, "instance {i}: {refused}");
                assert_eq!(refused["code"], "too_many_games");
                assert!(
                    refused["detail"]
                        .as_str()
                        .unwrap()
                        .contains("already has 2 running games"),
                    "{refused}"
                );
            }
            // The game created on instance 0 resigned on instance 1: its place comes back on 0.
            let (status, resigned) = call(
                &http,
                post.clone(),
                format!("{}/v1/games/{}/resign", urls[1], a["id"].as_str().unwrap()),
                None,
                a["token"].as_str(),
            )
            .await;
            assert_eq!(status, 200, "{resigned}");
            let (status, c) = new_game(0).await;
            assert_eq!(status, 201, "{c}");
            let (status, _) = new_game(1).await;
            assert_eq!(status, 429);
            // Nobody plays b or c: once they are abandoned, both instances take new games.
            let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
            loop {
                let (status, body) = new_game(1).await;
                if status == 201 {
                    break;
                }
                assert_eq!(status, 429, "{body}");
                assert!(
                    std::time::Instant::now() < deadline,
                    "the idle games were not abandoned"
                );
                tokio::time::sleep(std::time::Duration::from_millis(500)).await;
            }
            let (status, body) = new_game(0).await;
            assert_eq!(status, 201, "{body}");
            drop(children);
        },
    )
    .await;
}
