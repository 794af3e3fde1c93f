//! The store's contract (games and tournaments), written once and checked against every backend: SQLite (a temporary
//! file) always, PostgreSQL (a fresh schema per test) when `LOWERBOUND_TEST_POSTGRES_URL` names
//! a server.

use lowerbound::game::engine::GameStatus;
use lowerbound::store::tournaments::{Claimant, EntrantRecord, TournamentGame, TournamentRecord};
use lowerbound::store::{Ending, GameRecord, MoveRecord, Store, StoreError};
use serde_json::json;

/// Each check as two tests: `sqlite::NAME` and `postgres::NAME`.
macro_rules! for_every_backend {
    ($($check:ident),* $(,)?) => {
        mod sqlite {
            $(
                #[tokio::test]
                async fn $check() {
                    let dir = tempfile::tempdir().expect("a temporary directory");
                    let db = dir.path().join("store.db");
                    super::$check(format!("sqlite://{}?mode=rwc", db.display())).await;
                }
            )*
        }
        mod postgres {
            $(
                #[tokio::test]
                async fn $check() {
                    crate::common::pg::with_schema(
                        concat!("postgres::", stringify!($check)),
                        super::$check,
                    )
                    .await;
                }
            )*
        }
    };
}

for_every_backend!(
    a_game_comes_back_exactly_as_it_was_created,
    moves_come_back_in_seq_order,
    the_ending_is_written_with_the_last_move,
    a_duplicate_seq_is_refused_and_changes_nothing,
    a_move_for_an_unknown_game_is_refused,
    appends_committed_together_are_answered_each_on_its_own,
    house_leases_go_to_one_instance_and_come_back_when_stale_or_released,
    an_unknown_game_is_none,
    odd_and_long_ids_are_kept_apart_exactly,
    reopening_keeps_everything_and_migrates_nothing_twice,
    a_tournament_comes_back_as_it_was_created,
    concurrent_claims_never_share_a_game,
    claims_end_only_for_their_holder_and_stale_ones_return,
    pull_games_sync_with_their_ordinary_games,
    cancelling_keeps_results_and_hands_out_nothing,
    a_new_game_token_replaces_the_old_one,
    idle_games_are_the_running_ones_with_no_request_since,
    a_result_is_replaced_only_while_it_is_the_one_stored,
);

/// A finished grid game's result whose OPT certificate says `exact`.
fn with_opt(steps: u64, length: u64, exact: bool) -> Ending {
    Ending {
        status: GameStatus::Finished,
        result: json!({"status": "finished", "steps": steps,
                       "opt": {"length": length, "lower_bound": length - u64::from(!exact) * 2,
                               "exact": exact, "witness": ""}}),
    }
}

async fn a_result_is_replaced_only_while_it_is_the_one_stored(url: String) {
    let store = open(&url).await;
    for id in ["gap", "exact", "running"] {
        store.create_game(&game(id)).await.unwrap();
    }
    let gap = with_opt(30, 24, false);
    store
        .append_move("gap", &mv(0, "E"), Some(&gap))
        .await
        .unwrap();
    store
        .append_move("exact", &mv(0, "E"), Some(&with_opt(30, 24, true)))
        .await
        .unwrap();
    // Only the finished game whose OPT is open is listed.
    let unproven = store.unproven_results(10).await.unwrap();
    assert_eq!(unproven, [("gap".to_string(), gap.result.clone())]);
    let proven = with_opt(30, 22, true).result;
    // Not the stored text: nothing changes.
    assert!(
        !store
            .update_result("gap", &proven, &gap.result)
            .await
            .unwrap()
    );
    // A running game has no result to replace.
    assert!(
        !store
            .update_result("running", &json!(null), &proven)
            .await
            .unwrap()
    );
    assert!(
        store
            .update_result("gap", &gap.result, &proven)
            .await
            .unwrap()
    );
    assert_eq!(load(&store, "gap").await.0.result, Some(proven.clone()));
    // A second proof of the same game (another instance's) finds it replaced already.
    assert!(
        !store
            .update_result("gap", &gap.result, &proven)
            .await
            .unwrap()
    );
    assert_eq!(store.unproven_results(10).await.unwrap(), []);
    assert!(
        !store
            .update_result("nosuchgame", &gap.result, &proven)
            .await
            .unwrap()
    );
}

async fn idle_games_are_the_running_ones_with_no_request_since(url: String) {
    let store = open(&url).await;
    for id in ["fresh", "moved", "ended"] {
        store.create_game(&game(id)).await.unwrap();
    }
    store.append_move("moved", &mv(0, "E"), None).await.unwrap();
    store.append_move("moved", &mv(1, "W"), None).await.unwrap();
    store
        .append_move("ended", &mv(0, "E"), Some(&finished(1)))
        .await
        .unwrap();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_millis() as i64;
    // Nothing is idle since a minute ago: every game was created or moved just now.
    assert_eq!(store.idle_games(now - 60_000, 10).await.unwrap(), []);
    // Idle since a minute from now: the running games, each with its number of requests;
    // the ended one is not running.
    let mut idle = store.idle_games(now + 60_000, 10).await.unwrap();
    idle.sort();
    assert_eq!(idle, [("fresh".to_string(), 0), ("moved".to_string(), 2)]);
    assert_eq!(store.idle_games(now + 60_000, 1).await.unwrap().len(), 1);
    store.close().await;
}

async fn open(url: &str) -> Store {
    Store::open(url).await.expect("the store opens")
}

fn game(id: &str) -> GameRecord {
    GameRecord {
        id: id.to_string(),
        adversary: "grid/corridor-2@1".into(),
        params: json!({"q": 6}),
        seed: 7,
        max_steps: None,
        token_hash: [0x5a; 32],
        player: None,
        status: GameStatus::Running,
        result: None,
    }
}

fn mv(seq: u64, moves: &str) -> MoveRecord {
    MoveRecord {
        seq,
        moves: json!(moves),
        applied: moves.len() as u64,
    }
}

fn finished(steps: u64) -> Ending {
    Ending {
        status: GameStatus::Finished,
        result: json!({"status": "finished", "steps": steps, "ratio": {"num": 4, "den": 3}}),
    }
}

async fn load(store: &Store, id: &str) -> (GameRecord, Vec<MoveRecord>) {
    store
        .load_game(id)
        .await
        .expect("the load succeeds")
        .unwrap_or_else(|| panic!("game {id:?} is stored"))
}

/// Whether `e` is the database refusing a duplicate key.
fn is_unique_violation(e: &StoreError) -> bool {
    matches!(e, StoreError::Database(sqlx::Error::Database(d)) if d.is_unique_violation())
}

async fn a_game_comes_back_exactly_as_it_was_created(url: String) {
    let store = open(&url).await;
    let mut token_hash = [0u8; 32];
    for (i, b) in token_hash.iter_mut().enumerate() {
        *b = (i as u8).wrapping_mul(37) ^ 0x80;
    }
    let records = [
        GameRecord {
            id: "above-i64".into(),
            adversary: "grid/map@1".into(),
            params: json!({"rows": ["S..", "#.#"], "nested": {"f": 0.1, "big": 1e300, "neg": -3}}),
            seed: u64::MAX - 1,
            max_steps: None,
            token_hash,
            player: Some("Ada Lovelace ✓".into()),
            status: GameStatus::Running,
            result: None,
        },
        GameRecord {
            id: "edges".into(),
            seed: i64::MAX as u64 + 1,
            max_steps: Some(u64::MAX),
            token_hash: [0xff; 32],
            ..game("edges")
        },
        GameRecord {
            id: "zero".into(),
            seed: 0,
            max_steps: Some(0),
            token_hash: [0; 32],
            player: Some(String::new()),
            ..game("zero")
        },
        // A one-cell polygon ends at creation: status and result are stored with the game.
        GameRecord {
            id: "ended-at-birth".into(),
            status: GameStatus::Finished,
            result: Some(json!({"status": "finished", "steps": 0, "text": "\u{0}\"\\\n"})),
            ..game("ended-at-birth")
        },
    ];
    for r in &records {
        store.create_game(r).await.expect("the game is stored");
    }
    for r in &records {
        let (back, moves) = load(&store, &r.id).await;
        assert_eq!(&back, r);
        assert!(moves.is_empty(), "{moves:?}");
    }
    store.close().await;
}

async fn moves_come_back_in_seq_order(url: String) {
    let store = open(&url).await;
    store.create_game(&game("g")).await.unwrap();
    store.create_game(&game("other")).await.unwrap();
    // Twelve requests: sorting them as text (0, 1, 10, 11, 2, ...) would be caught.
    let sent: Vec<MoveRecord> = (0..12)
        .map(|seq| MoveRecord {
            seq,
            moves: if seq % 2 == 0 {
                json!("E".repeat(seq as usize + 1))
            } else {
                json!(["N", "S", {"odd": seq}])
            },
            applied: seq * 3,
        })
        .collect();
    for m in &sent {
        store.append_move("g", m, None).await.unwrap();
        store
            .append_move("other", &mv(m.seq, "W"), None)
            .await
            .unwrap();
    }
    let (back, moves) = load(&store, "g").await;
    assert_eq!(moves, sent);
    assert_eq!(back.status, GameStatus::Running);
    assert_eq!(back.result, None);
    assert!(load(&store, "other").await.1.iter().all(|m| m.moves == "W"));
    store.close().await;
}

async fn the_ending_is_written_with_the_last_move(url: String) {
    let store = open(&url).await;
    for (id, status) in [
        ("finishes", GameStatus::Finished),
        ("truncates", GameStatus::Truncated),
    ] {
        store.create_game(&game(id)).await.unwrap();
        store.append_move(id, &mv(0, "EW"), None).await.unwrap();
        let (before, _) = load(&store, id).await;
        assert_eq!((before.status, before.result), (GameStatus::Running, None));
        let ending = Ending {
            status,
            ..finished(8)
        };
        store
            .append_move(id, &mv(1, "EEWWWE"), Some(&ending))
            .await
            .unwrap();
        let (after, moves) = load(&store, id).await;
        assert_eq!(after.status, status);
        assert_eq!(after.result, Some(ending.result.clone()));
        assert_eq!(moves, vec![mv(0, "EW"), mv(1, "EEWWWE")]);
        assert_eq!(
            GameRecord {
                status: GameStatus::Running,
                result: None,
                ..after
            },
            game(id),
            "nothing else changed"
        );
    }
    store.close().await;
}

async fn a_duplicate_seq_is_refused_and_changes_nothing(url: String) {
    let store = open(&url).await;
    store.create_game(&game("g")).await.unwrap();
    store.append_move("g", &mv(0, "E"), None).await.unwrap();
    let before = load(&store, "g").await;

    // The same seq again, carrying an ending: the insert fails, so the ending must not land.
    // SQLite's key refuses it; PostgreSQL's version check does (the game is at seq 1).
    let e = store
        .append_move("g", &mv(0, "EWW"), Some(&finished(3)))
        .await
        .expect_err("a second request 0 is refused");
    assert!(
        is_unique_violation(&e)
            || matches!(&e, StoreError::Conflict { game, seq: 0 } if game == "g"),
        "{e:?}"
    );
    assert_eq!(load(&store, "g").await, before);

    // A duplicate game id is refused too, and the first game stays as it was.
    let e = store
        .create_game(&GameRecord {
            seed: 99,
            ..game("g")
        })
        .await
        .expect_err("a second game g is refused");
    assert!(is_unique_violation(&e), "{e:?}");
    assert_eq!(load(&store, "g").await, before);

    // The store is still usable: the next seq goes in.
    store.append_move("g", &mv(1, "W"), None).await.unwrap();
    assert_eq!(load(&store, "g").await.1.len(), 2);
    store.close().await;
}

async fn a_move_for_an_unknown_game_is_refused(url: String) {
    let store = open(&url).await;
    let e = store
        .append_move("nobody", &mv(0, "E"), Some(&finished(1)))
        .await
        .expect_err("no game, no move");
    assert!(
        matches!(&e, StoreError::Database(sqlx::Error::Database(d)) if d.is_foreign_key_violation())
            || matches!(&e, StoreError::UnknownGame(g) if g == "nobody"),
        "{e:?}"
    );
    assert!(store.load_game("nobody").await.unwrap().is_none());
    store.close().await;
}

/// Many games' appends at once, so that the store commits them in groups: the stale and the
/// unknown ones are refused, each with its own reason, and the others are stored as if alone.
async fn appends_committed_together_are_answered_each_on_its_own(url: String) {
    let store = open(&url).await;
    for g in 0..20 {
        store.create_game(&game(&format!("g{g}"))).await.unwrap();
    }
    for g in 10..20 {
        store
            .append_move(&format!("g{g}"), &mv(0, "E"), None)
            .await
            .unwrap();
    }
    // g0..g9: their first request; g10..g19: a second request 0; ghost0..ghost4: no game.
    let ids: Vec<String> = (0..20)
        .map(|g| format!("g{g}"))
        .chain((0..5).map(|g| format!("ghost{g}")))
        .collect();
    let (request, ending) = (mv(0, "W"), finished(1));
    let answers = futures_util::future::join_all(
        ids.iter()
            .map(|id| store.append_move(id, &request, Some(&ending))),
    )
    .await;
    for (id, answer) in ids.iter().zip(answers) {
        let g: usize = id
            .trim_start_matches(['g', 'h', 'o', 's', 't'])
            .parse()
            .unwrap();
        match answer {
            Ok(()) => assert!(id.starts_with('g') && g < 10, "{id} was stored"),
            Err(e) if id.starts_with("ghost") => assert!(
                matches!(&e, StoreError::Database(sqlx::Error::Database(d)) if d.is_foreign_key_violation())
                    || matches!(&e, StoreError::UnknownGame(u) if u == id),
                "{id}: {e:?}"
            ),
            Err(e) => assert!(
                g >= 10
                    && (is_unique_violation(&e)
                        || matches!(&e, StoreError::Conflict { game, seq: 0 } if game == id)),
                "{id}: {e:?}"
            ),
        }
    }
    for g in 0..20 {
        let (record, moves) = load(&store, &format!("g{g}")).await;
        if g < 10 {
            assert_eq!(moves, vec![mv(0, "W")], "g{g}");
            assert_eq!(record.status, GameStatus::Finished, "g{g}");
        } else {
            assert_eq!(moves, vec![mv(0, "E")], "g{g}");
            assert_eq!(record.status, GameStatus::Running, "g{g}");
        }
    }
    assert!(store.load_game("ghost0").await.unwrap().is_none());
    store.close().await;
}

async fn house_leases_go_to_one_instance_and_come_back_when_stale_or_released(url: String) {
    let store = open(&url).await;
    let house = json!({"strategy": "dfs", "pace_ms": 0});
    for g in 0..10 {
        let id = format!("h{g}");
        store.create_game(&game(&id)).await.unwrap();
        store.set_house(&id, &house, "a", 1_000).await.unwrap();
    }
    store.create_game(&game("plain")).await.unwrap();
    let ids = |claims: &[lowerbound::store::HouseClaim]| {
        let mut v: Vec<String> = claims.iter().map(|c| c.game_id.clone()).collect();
        v.sort();
        v
    };
    // Nothing is stale yet.
    assert!(
        store
            .claim_house_games("b", 2_000, 1_000, 100)
            .await
            .unwrap()
            .is_empty()
    );
    // Four instances at once, three games each at most: every game to exactly one of them.
    let claims = futures_util::future::join_all(
        ["b", "c", "d", "e"].map(|i| store.claim_house_games(i, 50_000, 40_000, 3)),
    )
    .await;
    let mut all: Vec<String> = Vec::new();
    for c in claims {
        let c = c.unwrap();
        assert!(c.len() <= 3);
        assert!(c.iter().all(|c| c.house == house), "{c:?}");
        all.extend(ids(&c));
    }
    // Any a claim skipped (locked by another at that moment) go to the next.
    all.extend(ids(&store
        .claim_house_games("f", 50_000, 40_000, 100)
        .await
        .unwrap()));
    all.sort();
    let expected: Vec<String> = {
        let mut v: Vec<String> = (0..10).map(|g| format!("h{g}")).collect();
        v.sort();
        v
    };
    assert_eq!(all, expected, "each house game claimed once");
    // The lease moved: the old holder cannot renew it, the new one can.
    let holder = |id: &str| {
        let store = store.clone();
        let id = id.to_string();
        async move {
            for i in ["b", "c", "d", "e", "f"] {
                if store.renew_house(&id, i, 60_000).await.unwrap() {
                    return i;
                }
            }
            panic!("{id} has no holder");
        }
    };
    assert!(!store.renew_house("h0", "a", 60_000).await.unwrap());
    let h0 = holder("h0").await;
    // Handed back, the holder's games are claimable at once.
    store.release_house_games(h0).await.unwrap();
    let back = store.claim_house_games("g", 60_001, 1, 100).await.unwrap();
    assert!(ids(&back).contains(&"h0".to_string()), "{back:?}");
    // A game given up is never claimed again; an ended one neither.
    store.abandon_house("h0", "g").await.unwrap();
    store
        .append_move("h1", &mv(0, "E"), Some(&finished(1)))
        .await
        .unwrap();
    let rest = store
        .claim_house_games("z", 70_000, i64::MAX, 100)
        .await
        .unwrap();
    let rest = ids(&rest);
    assert_eq!(rest.len(), 8, "{rest:?}");
    assert!(!rest.contains(&"h0".to_string()) && !rest.contains(&"h1".to_string()));
    assert!(!rest.contains(&"plain".to_string()));
    store.close().await;
}

async fn an_unknown_game_is_none(url: String) {
    let store = open(&url).await;
    store.create_game(&game("known")).await.unwrap();
    for id in ["unknown", "", "KNOWN", "known ", "know%", "nul\u{0}byte"] {
        assert!(
            store.load_game(id).await.expect("a lookup").is_none(),
            "{id:?}"
        );
    }
    store.close().await;
}

async fn odd_and_long_ids_are_kept_apart_exactly(url: String) {
    let store = open(&url).await;
    let long: String = "ゲーム🎲\u{202e}ʇxǝʇ\u{200d}'\"\\%_*;--".repeat(150);
    let ids = [
        long.clone(),
        format!("{long}!"),
        "e\u{301}".to_string(), // e + combining acute
        "\u{e9}".to_string(),   // é precomposed: another id, not normalised into the first
        "'; DROP TABLE games; --".to_string(),
        "x".repeat(10_000),
    ];
    for (i, id) in ids.iter().enumerate() {
        store
            .create_game(&GameRecord {
                seed: i as u64,
                player: Some(format!("{id}…")),
                ..game(id)
            })
            .await
            .unwrap_or_else(|e| panic!("game {i} is stored: {e}"));
        store
            .append_move(id, &mv(0, &"N".repeat(i + 1)), None)
            .await
            .unwrap();
    }
    for (i, id) in ids.iter().enumerate() {
        let (g, moves) = load(&store, id).await;
        assert_eq!(&g.id, id);
        assert_eq!(g.seed, i as u64);
        assert_eq!(g.player.as_deref(), Some(format!("{id}…").as_str()));
        assert_eq!(moves, vec![mv(0, &"N".repeat(i + 1))]);
    }
    store.close().await;
}

async fn reopening_keeps_everything_and_migrates_nothing_twice(url: String) {
    let store = open(&url).await;
    store.create_game(&game("g")).await.unwrap();
    store.append_move("g", &mv(0, "E"), None).await.unwrap();
    let before = load(&store, "g").await;
    store.close().await;

    for round in 1..=2u64 {
        let store = open(&url).await;
        let (g, moves) = load(&store, "g").await;
        assert_eq!(g, before.0);
        assert_eq!(moves.len() as u64, round);
        assert_eq!(moves[0], before.1[0]);
        store.append_move("g", &mv(round, "W"), None).await.unwrap();
        store.close().await;
    }
}

/// A tournament `t` of `pull` games for `p@1` and `house` games, `n` of each.
async fn tournament(store: &Store, t: &str, n: u64) -> TournamentRecord {
    let record = TournamentRecord {
        id: t.into(),
        name: format!("tournament {t} ✓"),
        spec: json!({"name": t, "nested": {"f": 0.1}}),
        token_hash: [0x11; 32],
        status: "running".into(),
        games_total: 2 * n,
    };
    let entrants = [
        EntrantRecord {
            entrant: "p@1".into(),
            kind: "pull".into(),
            token_hash: Some([0x22; 32]),
        },
        EntrantRecord {
            entrant: "h@1".into(),
            kind: "house".into(),
            token_hash: None,
        },
    ];
    let games: Vec<TournamentGame> = (0..2 * n)
        .map(|idx| TournamentGame {
            idx,
            entrant: if idx < n { "p@1" } else { "h@1" }.into(),
            kind: if idx < n { "pull" } else { "house" }.into(),
            cell: (idx % 3) as usize,
            seed: u64::MAX - idx,
            game_id: None,
            status: "pending".into(),
            reason: None,
            claimed_by: None,
        })
        .collect();
    store
        .create_tournament(&record, &entrants, &games)
        .await
        .unwrap();
    record
}

async fn a_tournament_comes_back_as_it_was_created(url: String) {
    let store = open(&url).await;
    let t = tournament(&store, "t1", 3).await;
    assert_eq!(store.load_tournament("t1").await.unwrap(), Some(t.clone()));
    assert_eq!(store.load_tournament("t2").await.unwrap(), None);
    assert_eq!(store.load_tournament("t\0").await.unwrap(), None);
    assert_eq!(store.list_tournaments().await.unwrap(), vec![t]);
    assert_eq!(
        store.running_tournaments().await.unwrap(),
        vec!["t1".to_string()]
    );
    let p = store.tournament_progress("t1").await.unwrap();
    assert_eq!((p.pending, p.playing, p.done()), (6, 0, 0));
    let e = store
        .entrant_by_token("t1", &[0x22; 32])
        .await
        .unwrap()
        .unwrap();
    assert_eq!((e.entrant.as_str(), e.kind.as_str()), ("p@1", "pull"));
    assert_eq!(
        store.entrant_by_token("t1", &[0x23; 32]).await.unwrap(),
        None
    );
    let outcomes = store.tournament_outcomes("t1").await.unwrap();
    assert_eq!(outcomes.len(), 6);
    assert_eq!(outcomes[5].game.seed, u64::MAX - 5);
    assert_eq!(outcomes[5].game.cell, 2);
    store.close().await;
}

async fn concurrent_claims_never_share_a_game(url: String) {
    let store = open(&url).await;
    tournament(&store, "t", 20).await;
    let mut tasks = Vec::new();
    for i in 0..6 {
        let store = store.clone();
        tasks.push(tokio::spawn(async move {
            let mut got = Vec::new();
            while let Some(g) = store
                .claim_tournament_game("t", Claimant::Server, &format!("i{i}"), 1)
                .await
                .unwrap()
            {
                assert_eq!(g.kind, "house");
                assert_eq!(g.status, "playing");
                assert_eq!(g.claimed_by.as_deref(), Some(format!("i{i}").as_str()));
                got.push(g.idx);
            }
            got
        }));
    }
    let mut all = Vec::new();
    for t in tasks {
        all.extend(t.await.unwrap());
    }
    all.sort();
    assert_eq!(
        all,
        (20..40).collect::<Vec<u64>>(),
        "each house game exactly once"
    );
    // The pull games are only for their entrant.
    assert!(
        store
            .claim_tournament_game("t", Claimant::Pull("x@1"), "i", 1)
            .await
            .unwrap()
            .is_none()
    );
    let g = store
        .claim_tournament_game("t", Claimant::Pull("p@1"), "i", 1)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(g.idx, 0);
    let p = store.tournament_progress("t").await.unwrap();
    assert_eq!((p.pending, p.playing), (19, 21));
    store.close().await;
}

async fn claims_end_only_for_their_holder_and_stale_ones_return(url: String) {
    let store = open(&url).await;
    tournament(&store, "t", 2).await;
    let a = store
        .claim_tournament_game("t", Claimant::Server, "a", 1_000)
        .await
        .unwrap()
        .unwrap();
    let b = store
        .claim_tournament_game("t", Claimant::Server, "b", 1_000)
        .await
        .unwrap()
        .unwrap();
    // Only the holder renews or ends its claim.
    assert!(!store.renew_claim("t", a.idx, "b", 2_000).await.unwrap());
    assert!(
        !store
            .end_claim("t", a.idx, "b", "finished", None)
            .await
            .unwrap()
    );
    assert!(store.renew_claim("t", a.idx, "a", 40_000).await.unwrap());
    // b's claim was last renewed at 1 s: with a 30 s lease it is stale at 35 s, a's is not.
    store
        .sync_tournament_games("t", 35_000, 60_000, 30_000)
        .await
        .unwrap();
    let outcomes = store.tournament_outcomes("t").await.unwrap();
    assert_eq!(outcomes[a.idx as usize].game.status, "playing");
    assert_eq!(outcomes[b.idx as usize].game.status, "pending");
    // b comes back too late: the game is no longer its own.
    assert!(!store.renew_claim("t", b.idx, "b", 36_000).await.unwrap());
    assert!(
        !store
            .end_claim("t", b.idx, "b", "finished", None)
            .await
            .unwrap()
    );
    let again = store
        .claim_tournament_game("t", Claimant::Server, "c", 36_000)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(again.idx, b.idx);
    assert!(
        store
            .end_claim("t", a.idx, "a", "forfeit", Some("why ✓"))
            .await
            .unwrap()
    );
    // On start of a single-instance database every server game is handed back.
    store.release_server_games("t").await.unwrap();
    let outcomes = store.tournament_outcomes("t").await.unwrap();
    assert_eq!(outcomes[a.idx as usize].game.status, "forfeit");
    assert_eq!(
        outcomes[a.idx as usize].game.reason.as_deref(),
        Some("why ✓")
    );
    assert_eq!(outcomes[b.idx as usize].game.status, "pending");
    assert_eq!(
        outcomes[b.idx as usize].game.claimed_by.as_deref(),
        Some("c")
    );
    store.finish_tournament("t").await.unwrap();
    assert_eq!(
        store.load_tournament("t").await.unwrap().unwrap().status,
        "finished"
    );
    assert!(store.running_tournaments().await.unwrap().is_empty());
    store.close().await;
}

async fn pull_games_sync_with_their_ordinary_games(url: String) {
    let store = open(&url).await;
    tournament(&store, "t", 3).await;
    for (i, id) in ["g0", "g1", "g2"].iter().enumerate() {
        store.create_game(&game(id)).await.unwrap();
        let g = store
            .claim_tournament_game("t", Claimant::Pull("p@1"), "i", 1_000)
            .await
            .unwrap()
            .unwrap();
        assert_eq!(g.idx, i as u64);
        assert!(
            !store
                .set_tournament_game("t", g.idx, "other", id)
                .await
                .unwrap(),
            "only the claim's holder links a game"
        );
        assert!(
            store
                .set_tournament_game("t", g.idx, "i", id)
                .await
                .unwrap()
        );
    }
    // g0 finished, g1 truncated, g2 moved at 5 s (so it is seen then, not at its claim).
    store
        .append_move("g0", &mv(0, "N"), Some(&finished(1)))
        .await
        .unwrap();
    let truncated = Ending {
        status: GameStatus::Truncated,
        result: json!({"status": "truncated"}),
    };
    store
        .append_move("g1", &mv(0, "N"), Some(&truncated))
        .await
        .unwrap();
    store.append_move("g2", &mv(0, "N"), None).await.unwrap();
    store
        .sync_tournament_games("t", 5_000, 10_000, 30_000)
        .await
        .unwrap();
    let o = store.tournament_outcomes("t").await.unwrap();
    assert_eq!(o[0].game.status, "finished");
    assert_eq!(o[0].result, Some(finished(1).result));
    assert_eq!(o[1].game.status, "forfeit");
    assert_eq!(
        o[1].game.reason.as_deref(),
        Some("the game was truncated at its step limit")
    );
    assert_eq!(o[2].game.status, "playing");
    // Unmoved for 10 s after it was last seen: back to the pool, with its game and moves.
    store
        .sync_tournament_games("t", 14_999, 10_000, 30_000)
        .await
        .unwrap();
    assert_eq!(
        store.tournament_outcomes("t").await.unwrap()[2].game.status,
        "playing"
    );
    store
        .sync_tournament_games("t", 15_000, 10_000, 30_000)
        .await
        .unwrap();
    let o = store.tournament_outcomes("t").await.unwrap();
    assert_eq!(o[2].game.status, "pending");
    assert_eq!(o[2].game.game_id.as_deref(), Some("g2"));
    assert_eq!(load(&store, "g2").await.1.len(), 1);
    store.close().await;
}

async fn cancelling_keeps_results_and_hands_out_nothing(url: String) {
    let store = open(&url).await;
    tournament(&store, "t", 3).await;
    let a = store
        .claim_tournament_game("t", Claimant::Server, "a", 1)
        .await
        .unwrap()
        .unwrap();
    assert!(
        store
            .end_claim("t", a.idx, "a", "finished", None)
            .await
            .unwrap()
    );
    let b = store
        .claim_tournament_game("t", Claimant::Server, "a", 1)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(
        store.cancel_tournament("t").await.unwrap().as_deref(),
        Some("cancelled")
    );
    assert_eq!(store.cancel_tournament("nope").await.unwrap(), None);
    assert!(
        !store
            .set_tournament_game("t", b.idx, "a", "late")
            .await
            .unwrap(),
        "a game created while the tournament was cancelled is not linked"
    );
    let p = store.tournament_progress("t").await.unwrap();
    assert_eq!(
        (p.pending, p.playing, p.finished, p.cancelled),
        (0, 0, 1, 5)
    );
    // The player of b finds its game gone; nothing is handed out any more.
    assert!(
        !store
            .end_claim("t", b.idx, "a", "finished", None)
            .await
            .unwrap()
    );
    assert!(
        store
            .claim_tournament_game("t", Claimant::Server, "a", 1)
            .await
            .unwrap()
            .is_none()
    );
    assert!(
        store
            .claim_tournament_game("t", Claimant::Pull("p@1"), "a", 1)
            .await
            .unwrap()
            .is_none()
    );
    store.finish_tournament("t").await.unwrap();
    assert_eq!(
        store.load_tournament("t").await.unwrap().unwrap().status,
        "cancelled"
    );
    assert_eq!(
        store.cancel_tournament("t").await.unwrap().as_deref(),
        Some("cancelled")
    );
    assert_eq!(store.tournament_progress("t").await.unwrap(), p);
    store.close().await;
}

async fn a_new_game_token_replaces_the_old_one(url: String) {
    let store = open(&url).await;
    store.create_game(&game("g")).await.unwrap();
    store.set_game_token_hash("g", &[0x77; 32]).await.unwrap();
    let (g, _) = load(&store, "g").await;
    assert_eq!(g.token_hash, [0x77; 32]);
    assert_eq!(
        GameRecord {
            token_hash: [0x5a; 32],
            ..g
        },
        game("g")
    );
    store.close().await;
}

#[tokio::test]
async fn a_url_of_no_supported_database_is_refused() {
    for url in ["mysql://localhost/db", "lowerbound.db", "postgre://x"] {
        let e = Store::open(url).await.expect_err(url);
        assert!(matches!(e, StoreError::UnsupportedUrl(_)), "{url}: {e:?}");
        assert!(e.to_string().contains("postgres://"), "{e}");
    }
}

/// Both URL spellings select PostgreSQL.
#[tokio::test]
async fn postgresql_urls_open_postgres_too() {
    crate::common::pg::with_schema(
        "postgresql_urls_open_postgres_too",
        |url: String| async move {
            let url = match url.strip_prefix("postgres://") {
                Some(rest) => format!("postgresql://{rest}"),
                None => url.replacen("postgresql://", "postgres://", 1),
            };
            let store = open(&url).await;
            assert!(matches!(store, Store::Postgres(_)));
            store.create_game(&game("g")).await.unwrap();
            assert_eq!(load(&store, "g").await.0, game("g"));
            store.close().await;
        },
    )
    .await;
}
