//! The cache and the move path against a real SQLite store.

use super::*;
use crate::store::MoveRecord;
use serde_json::json;

/// A store on a fresh temporary SQLite file (the directory lives as long as the guard).
async fn temporary_store() -> (tempfile::TempDir, Store) {
    let dir = tempfile::tempdir().unwrap();
    let url = format!("sqlite://{}?mode=rwc", dir.path().join("t.db").display());
    let store = Store::open(&url).await.unwrap();
    (dir, store)
}

#[tokio::test]
async fn only_running_games_stay_in_memory() {
    let (_dir, store) = temporary_store().await;
    let live = Arc::new(LiveGames::new(store));
    let a = live
        .create(
            "grid/map@1".into(),
            json!({"rows": ["S."]}),
            Some(1),
            None,
            None,
        )
        .await
        .unwrap();
    let b = live
        .create(
            "grid/map@1".into(),
            json!({"rows": ["S.."]}),
            Some(1),
            None,
            None,
        )
        .await
        .unwrap();
    assert_eq!(live.in_memory(), 2);
    let reply = live
        .apply_moves(&a.id, Some(&a.token), 0, json!("EW"))
        .await
        .unwrap();
    assert!(matches!(reply, MoveReply::Moved(ref r) if r.status == GameStatus::Finished));
    assert_eq!(live.in_memory(), 1, "the finished game left memory");
    // Reading it back does not bring it back into the registry.
    assert!(live.result(&a.id).await.unwrap().unwrap().is_some());
    assert!(live.get(&a.id).await.unwrap().is_some());
    assert_eq!(live.in_memory(), 1);
    assert!(live.result(&b.id).await.unwrap().unwrap().is_none());
}

#[tokio::test]
async fn games_on_one_map_share_a_certificate_made_while_they_are_played() {
    let (_dir, store) = temporary_store().await;
    let live = Arc::new(LiveGames::new(store));
    let params = json!({"map": "maze-32-32-2"});
    let mut games = Vec::new();
    for _ in 0..2 {
        let created = live
            .create("grid/map@1".into(), params.clone(), Some(1), None, None)
            .await
            .unwrap();
        let handle = live.get(&created.id).await.unwrap().unwrap();
        let certificate = handle.lock().await.certified_in_advance.clone().unwrap();
        games.push((created, certificate));
    }
    assert!(
        Arc::ptr_eq(&games[0].1, &games[1].1),
        "the second game on the map reuses the first one's certificate"
    );
    let corridor = live
        .create(
            "grid/corridor-2@1".into(),
            json!({"q": 3}),
            Some(1),
            None,
            None,
        )
        .await
        .unwrap();
    let handle = live.get(&corridor.id).await.unwrap().unwrap();
    assert!(handle.lock().await.certified_in_advance.is_none());

    let certificate = &games[0].1;
    for _ in 0..500 {
        if certificate.get().is_some() {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(10)).await;
    }
    let certificate = certificate.get().expect("certified within 5 s");
    // DFS plays the first game to the end in one request; its result carries the
    // certificate made in advance, which is the one certifying at the end gives.
    let (created, _) = &games[0];
    let (body, offline_game) = play_dfs_to_the_end(&live, created, "grid/map@1", &params).await;
    let result = body
        .result
        .expect("the reply that ends the game has its result");
    assert_eq!(*result, offline_game.result().unwrap());
    assert_eq!(result["opt"]["length"].as_u64(), Some(certificate.length));
}

#[test]
fn observations_serialise_to_the_bytes_of_their_json_values() {
    // Two copies of one game: one observed through the value, one through the typed
    // observation a reply carries.
    let spec = GameSpec {
        adversary: "grid/corridor-2@1".into(),
        params: json!({"q": 6}),
        seed: 1,
        max_steps: None,
    };
    let (mut by_value, _) = Game::create(&spec).unwrap();
    let (mut typed, _) = Game::create(&spec).unwrap();
    let mut revealed = 0;
    for moves in ["E", "EEN", "S", "WWWWW", "N"] {
        for game in [&mut by_value, &mut typed] {
            let parsed = game.parse_moves(&json!(moves)).unwrap();
            game.apply(&parsed);
        }
        let value = by_value.take_observation();
        revealed += value["revealed"].as_array().unwrap().len();
        assert_eq!(
            serde_json::to_string(&typed.take_typed_observation()).unwrap(),
            serde_json::to_string(&value).unwrap(),
            "after {moves}"
        );
    }
    assert!(revealed > 5, "the moves revealed cells ({revealed})");
}

/// The `seq` of an accepted reply, or the failure's kind.
fn outcome(reply: &Result<MoveReply, MoveError>) -> String {
    match reply {
        Ok(MoveReply::Moved(body)) => format!("ok seq {}", body.seq),
        Ok(MoveReply::Stopped(_)) => "stopped".into(),
        Ok(MoveReply::Illegal { .. }) => "illegal".into(),
        Err(MoveError::SeqMismatch { expected, .. }) => format!("mismatch {expected}"),
        Err(MoveError::Store(_)) => "store".into(),
        Err(e) => format!("{e}"),
    }
}

#[tokio::test]
async fn a_batch_is_answered_in_order_and_stored_all_or_nothing() {
    let (_dir, store) = temporary_store().await;
    let faults = FaultSwitch::new();
    let live = Arc::new(LiveGames::new(store.clone()).with_faults(Some(faults.clone())));
    let g = live
        .create(
            "grid/map@1".into(),
            json!({"rows": ["S....."]}),
            Some(1),
            None,
            None,
        )
        .await
        .unwrap();
    let token = Some(g.token.as_str());
    // Two moves, a stale seq, an identical retry of the second, a third move.
    let batch = vec![
        (0, json!("E")),
        (1, json!("E")),
        (5, json!("E")),
        (1, json!("E")),
        (2, json!("E")),
    ];
    let replies = live.apply_batch(&g.id, token, batch).await;
    let outcomes: Vec<String> = replies.iter().map(outcome).collect();
    assert_eq!(
        outcomes,
        ["ok seq 1", "ok seq 2", "mismatch 2", "ok seq 2", "ok seq 3"]
    );
    assert_eq!(replies[1].as_ref().unwrap(), replies[3].as_ref().unwrap());
    let id = g.id.clone();
    let stored = move |store: Store| {
        let id = id.clone();
        async move {
            let (_, moves) = store.load_game(&id).await.unwrap().unwrap();
            moves.iter().map(|m| m.seq).collect::<Vec<u64>>()
        }
    };
    assert_eq!(stored(store.clone()).await, [0, 1, 2]);

    // A failing write: a refusal before the first accepted request keeps its answer, the
    // rest fail, nothing is stored and the game is rebuilt from the store.
    faults.fail_writes(true);
    let batch = vec![(9, json!("E")), (3, json!("E")), (4, json!("W"))];
    let replies = live.apply_batch(&g.id, token, batch).await;
    let outcomes: Vec<String> = replies.iter().map(outcome).collect();
    assert_eq!(outcomes, ["mismatch 3", "store", "store"]);
    assert_eq!(
        live.in_memory(),
        0,
        "the game that got ahead of the store left memory"
    );
    faults.fail_writes(false);
    assert_eq!(stored(store.clone()).await, [0, 1, 2]);
    let replies = live.apply_batch(&g.id, token, vec![(3, json!("E"))]).await;
    assert_eq!(
        outcome(&replies[0]),
        "ok seq 4",
        "seq 3 is still the next one"
    );
    let snapshot = live.get(&g.id).await.unwrap().unwrap();
    assert_eq!(
        snapshot.lock().await.game.snapshot()["position"],
        json!([4, 0])
    );
}

#[tokio::test]
async fn a_request_dropped_while_its_move_is_stored_still_completes() {
    let (_dir, store) = temporary_store().await;
    let live = Arc::new(LiveGames::new(store.clone()));
    let g = live
        .create(
            "grid/map@1".into(),
            json!({"rows": ["S..."]}),
            Some(1),
            None,
            None,
        )
        .await
        .unwrap();
    // The client goes away after the first poll, while the append waits for the disk.
    let first = live.apply_moves(&g.id, Some(&g.token), 0, json!("E"));
    let _ = tokio::time::timeout(std::time::Duration::ZERO, first).await;
    // Its retry is answered, not applied again, and play continues at seq 1.
    let retry = live
        .apply_moves(&g.id, Some(&g.token), 0, json!("E"))
        .await
        .unwrap();
    let MoveReply::Moved(retry) = retry else {
        panic!("the retry was refused: {retry:?}")
    };
    assert_eq!((retry.seq, retry.applied), (1, 1));
    let next = live
        .apply_moves(&g.id, Some(&g.token), 1, json!("E"))
        .await
        .unwrap();
    assert!(
        matches!(next, MoveReply::Moved(ref r) if r.seq == 2),
        "{next:?}"
    );
    let (_, moves) = store.load_game(&g.id).await.unwrap().unwrap();
    let stored: Vec<(u64, u64)> = moves.iter().map(|m| (m.seq, m.applied)).collect();
    assert_eq!(stored, [(0, 1), (1, 1)], "each move stored once");
}

/// A fixed map and the stored requests that explore it: `S...` over `.##.`.
fn explored_map() -> (GameRecord, Vec<MoveRecord>) {
    let record = GameRecord {
        id: "caught-up".into(),
        adversary: "grid/map@1".into(),
        params: json!({"rows": ["S...", ".##."]}),
        seed: 0,
        max_steps: None,
        token_hash: [1; 32],
        player: None,
        status: GameStatus::Running,
        result: None,
    };
    let moves = [("EEE", 3), ("S", 1), ("NWWW", 4), ("S", 1), ("N", 1)]
        .iter()
        .enumerate()
        .map(|(seq, (m, applied))| MoveRecord {
            seq: seq as u64,
            moves: json!(m),
            applied: *applied,
        })
        .collect();
    (record, moves)
}

#[test]
fn a_game_caught_up_from_a_prefix_is_the_game_replayed_whole() {
    let (record, moves) = explored_map();
    let whole = replay(record.clone(), &moves).unwrap();
    assert_eq!(whole.seq, 5);
    assert!(whole.result.is_some(), "the walk explores the map");
    for cut in 0..moves.len() {
        let mut caught_up = replay(record.clone(), &moves[..cut]).unwrap();
        requests::replay_requests(&mut caught_up, &moves[cut..], None).unwrap();
        assert_eq!(caught_up.seq, whole.seq, "from {cut}");
        assert_eq!(caught_up.last, whole.last, "from {cut}: the last reply");
        assert_eq!(caught_up.result, whole.result, "from {cut}");
    }
    // Requests missing in between are refused, not skipped.
    let mut at_two = replay(record, &moves[..2]).unwrap();
    let gap = requests::replay_requests(&mut at_two, &moves[3..], None).unwrap_err();
    assert!(gap.contains("request 2 has seq 3"), "{gap}");
}

/// The first `grid/random@1` polygon of 100 cells (seeds from 0) whose quick certificate
/// leaves a gap that the proof of OPT closes, with that proof's certificate.
fn a_polygon_only_the_proof_makes_exact() -> (Value, crate::game::offline::Certificate) {
    use crate::game::adversary::random::random_polygon;
    use crate::game::grid::Cell;
    use crate::game::offline;
    for seed in 0..32 {
        let p = random_polygon(100, 0, seed).unwrap();
        if offline::certify_opt(&p, Cell::ORIGIN).unwrap().exact {
            continue;
        }
        let proof = offline::certify_opt_with(&p, Cell::ORIGIN, offline::PROOF).unwrap();
        if proof.exact {
            return (json!({"cells": 100, "holes": 0, "seed": seed}), proof);
        }
    }
    panic!("no polygon among the first 32 seeds has a gap the proof closes");
}

/// Plays DFS on game `created` (on `adversary` with `params`, seed 1) to the end in one
/// request: the reply's body, and the same game played offline.
async fn play_dfs_to_the_end(
    live: &Arc<LiveGames>,
    created: &Created,
    adversary: &str,
    params: &Value,
) -> (MoveReplyBody, Game) {
    let spec = GameSpec {
        adversary: adversary.into(),
        params: params.clone(),
        seed: 1,
        max_steps: None,
    };
    let (mut offline_game, filled) = Game::create(&spec).unwrap();
    let mut dfs = crate::game::driver::strategy_for("dfs", adversary, Some(1)).unwrap();
    dfs.start(&json!({"params": filled})).unwrap();
    let mut walk = String::new();
    let mut observation = offline_game.take_observation();
    while offline_game.status() == GameStatus::Running {
        let moves = dfs.moves(&observation).unwrap();
        walk.push_str(moves.as_str().unwrap());
        offline_game.apply(&offline_game.parse_moves(&moves).unwrap());
        observation = offline_game.take_observation();
    }
    let reply = live
        .apply_moves(&created.id, Some(&created.token), 0, json!(walk))
        .await
        .unwrap();
    let MoveReply::Moved(body) = reply else {
        panic!("the walk was refused: {reply:?}")
    };
    assert_eq!(body.status, GameStatus::Finished);
    (body, offline_game)
}

/// Creates a `grid/random@1` game with `params` and plays DFS on it to the end: its id and
/// the ending reply's result.
async fn a_random_map_game_played_by_dfs(
    live: &Arc<LiveGames>,
    params: &Value,
) -> (String, Arc<Value>) {
    let created = live
        .create("grid/random@1".into(), params.clone(), Some(1), None, None)
        .await
        .unwrap();
    let (body, _) = play_dfs_to_the_end(live, &created, "grid/random@1", params).await;
    let result = body.result.expect("the ending reply has the result");
    (created.id, result)
}

/// Checks that `result` is scored against `proof`: OPT exact, the ratio steps / OPT.
fn assert_scored_against(result: &Value, proof: &crate::game::offline::Certificate) {
    assert_eq!(result["opt"]["exact"], json!(true), "{}", result["opt"]);
    assert_eq!(result["opt"]["length"].as_u64(), Some(proof.length));
    assert_eq!(result["opt"]["lower_bound"].as_u64(), Some(proof.length));
    let steps = result["steps"].as_u64().unwrap();
    let ratio = crate::game::ratio::Ratio::of_counts(steps, proof.length);
    assert_eq!(result["ratio"], serde_json::to_value(ratio).unwrap());
}

/// Polls the stored result of game `id` until its OPT is exact (at most a minute).
async fn stored_result_once_exact(live: &LiveGames, id: &str) -> Value {
    for _ in 0..600 {
        let stored = live.result(id).await.unwrap().unwrap().unwrap();
        if stored["opt"]["exact"] == json!(true) {
            return (*stored).clone();
        }
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
    panic!("the stored result of {id} did not become exact within a minute");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_proof_done_within_the_wait_makes_the_ending_reply_exact() {
    let (params, proof) = a_polygon_only_the_proof_makes_exact();
    let (_dir, store) = temporary_store().await;
    let live =
        Arc::new(LiveGames::new(store).with_opt_proofs(1, std::time::Duration::from_secs(60)));
    let (id, result) = a_random_map_game_played_by_dfs(&live, &params).await;
    assert_scored_against(&result, &proof);
    let stored = live.result(&id).await.unwrap().unwrap().unwrap();
    assert_eq!(stored, result, "the stored result is the one replied");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_proof_after_the_reply_makes_the_stored_result_and_the_replay_exact() {
    let (params, proof) = a_polygon_only_the_proof_makes_exact();
    let (_dir, store) = temporary_store().await;
    let live = Arc::new(LiveGames::new(store).with_opt_proofs(1, std::time::Duration::ZERO));
    // Held until the game has ended, so that the proof cannot be done before its end.
    live.proofs.hold(true);
    let (id, result) = a_random_map_game_played_by_dfs(&live, &params).await;
    let replied = result;
    assert_eq!(
        replied["opt"]["exact"],
        json!(false),
        "the reply did not wait"
    );
    assert_eq!(
        live.result(&id).await.unwrap().unwrap().unwrap().as_ref(),
        &*replied,
        "stored as replied"
    );
    live.proofs.hold(false);
    let stored = stored_result_once_exact(&live, &id).await;
    assert_scored_against(&stored, &proof);
    assert_eq!(replied["steps"], stored["steps"]);
    assert_eq!(replied["decisions"], stored["decisions"]);
    assert_eq!(replied["polygon"], stored["polygon"]);
    // A replay of the game (as after a restart) gives the proven result.
    let replayed = live.load(&id).await.unwrap().unwrap();
    assert_eq!(
        replayed.lock().await.result.as_deref(),
        Some(&stored),
        "the replayed game carries the stored result"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_started_later_proves_the_results_left_with_a_gap() {
    let (params, proof) = a_polygon_only_the_proof_makes_exact();
    let (_dir, store) = temporary_store().await;
    // A server that runs no proofs leaves the result with its gap.
    let without =
        Arc::new(LiveGames::new(store.clone()).with_opt_proofs(0, std::time::Duration::ZERO));
    let (id, result) = a_random_map_game_played_by_dfs(&without, &params).await;
    assert_eq!(result["opt"]["exact"], json!(false));
    assert_eq!(
        store.unproven_results(10).await.unwrap().len(),
        1,
        "the store lists the result as unproven"
    );
    let live =
        Arc::new(LiveGames::new(store.clone()).with_opt_proofs(1, std::time::Duration::ZERO));
    live.resume_proofs().await;
    let stored = stored_result_once_exact(&live, &id).await;
    assert_scored_against(&stored, &proof);
    assert!(store.unproven_results(10).await.unwrap().is_empty());
}
