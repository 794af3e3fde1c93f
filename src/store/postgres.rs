//! The PostgreSQL backend: a server several instances of lowerbound can share.
//!
//! The tables are those of the SQLite backend (`migrations/postgres`); JSON is kept as the text
//! serde_json wrote and u64 counters as the bits of an i64, so both backends give back exactly
//! what they were given. Every session runs with `synchronous_commit = on` whatever the
//! server's default, so a commit has reached the server's disk when it returns.

use super::{Ending, GameRecord, MoveRecord, StoreError, game_from_row, move_from_row};
use crate::metrics::StoreMetrics;
use sqlx::PgPool;
use sqlx::Row;
use sqlx::postgres::{PgConnectOptions, PgPoolOptions};
use std::collections::HashMap;
use std::str::FromStr;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use tokio::sync::{Semaphore, mpsc, oneshot};

/// The schema, one migration per file of `migrations/postgres/` (see [`super::migrator`]).
pub(super) const MIGRATIONS: &[(i64, &str, &str)] = &[
    (
        1,
        "games",
        include_str!("../../migrations/postgres/0001_games.sql"),
    ),
    (
        2,
        "tournaments",
        include_str!("../../migrations/postgres/0002_tournaments.sql"),
    ),
    (
        3,
        "game versions",
        include_str!("../../migrations/postgres/0003_game_versions.sql"),
    ),
    (
        4,
        "house games",
        include_str!("../../migrations/postgres/0004_house_games.sql"),
    ),
    (
        5,
        "idle games",
        include_str!("../../migrations/postgres/0005_idle_games.sql"),
    ),
    (
        6,
        "endings and running games by client",
        include_str!("../../migrations/postgres/0006_endings_and_running_games_by_client.sql"),
    ),
    (
        7,
        "hunts",
        include_str!("../../migrations/postgres/0007_hunts.sql"),
    ),
];

/// The most games' appends one group commit takes.
const MAX_GROUP: usize = 512;

/// How many group commits may be in flight at once, each on its own connection: while one
/// waits for the server's disk, the next group is already on its way.
const GROUPS_IN_FLIGHT: usize = 2;

/// Games in a PostgreSQL database.
#[derive(Clone, Debug)]
pub struct PostgresStore {
    pub(super) pool: PgPool,
    /// The queue of the group-commit task.
    appends: mpsc::UnboundedSender<PgAppend>,
    /// What the group commits measure.
    pub(super) metrics: StoreMetrics,
}

/// One game's move requests waiting for their group commit: stored all together, and only if
/// the game is still at `first_seq` in the database.
#[derive(Debug)]
struct PgAppend {
    game_id: String,
    first_seq: u64,
    rows: Vec<(MoveRecord, Option<Ending>)>,
    done: oneshot::Sender<Result<(), StoreError>>,
}

/// The group commit: every game's version is compared and set, its move requests inserted and
/// its end recorded, in one statement (so one round trip and one commit for the whole group).
/// It returns the games it stored: a game whose stored `next_seq` is not the one its appender
/// saw is left untouched (another instance stored a request of it first), and so is a game
/// that does not exist.
///
/// `g.id = ANY($1)` is there for the planner: without it, it joins the batch (estimated at ten
/// rows whatever its size) with `games` by a sequential scan of the whole table once `games`
/// is a few pages long, so that every commit read every game ever played; with it, the games
/// of the group are found through the primary key. The plan is the same for every group, so
/// the prepared statement's generic plan serves and nothing is planned per commit.
const GROUP_COMMIT: &str = "
WITH batch AS (
    SELECT * FROM UNNEST($1::text[], $2::bigint[], $3::bigint[], $4::text[], $5::text[])
        AS b(game_id, first_seq, next_seq, status, result)
), versioned AS (
    UPDATE games g
       SET next_seq = b.next_seq,
           status = COALESCE(b.status, g.status),
           result = COALESCE(b.result, g.result)
      FROM batch b
     WHERE g.id = ANY($1::text[]) AND g.id = b.game_id AND g.next_seq = b.first_seq
    RETURNING g.id
), inserted AS (
    INSERT INTO moves (game_id, seq, moves, applied, at)
    SELECT m.game_id, m.seq, m.moves, m.applied, $10::bigint
      FROM UNNEST($6::text[], $7::bigint[], $8::text[], $9::bigint[])
        AS m(game_id, seq, moves, applied)
     WHERE m.game_id IN (SELECT id FROM versioned)
)
SELECT id FROM versioned";

/// Which of the games a group commit did not store exist: those were behind another
/// instance's write, the others are unknown. Asked only when a group left some out.
const KNOWN_GAMES: &str = "SELECT id FROM games WHERE id = ANY($1::text[])";

impl PostgresStore {
    /// Connects to `url` (`postgres://USER:PASSWORD@HOST:PORT/DATABASE`, with the usual query
    /// parameters such as `sslmode` or `options=-c search_path=SCHEMA`) and migrates the
    /// database. Several servers may open the same database at once: the migrations take an
    /// advisory lock.
    pub async fn open(url: &str) -> Result<PostgresStore, StoreError> {
        let options = PgConnectOptions::from_str(url)?
            // Acknowledged moves must survive a crash of the database machine: never let a
            // server-wide `synchronous_commit = off` apply to this store.
            .options([
                ("synchronous_commit", "on"),
                // Every statement here is prepared once per connection and looks rows up by
                // key, so one plan serves all its executions. Left to choose, PostgreSQL
                // re-plans the group commit on every call (its arrays look cheaper as
                // constants), which cost more than executing it.
                ("plan_cache_mode", "force_generic_plan"),
            ]);
        let pool = PgPoolOptions::new()
            .max_connections(8)
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(options)
            .await?;
        super::migrator(MIGRATIONS).run(&pool).await?;
        let metrics = StoreMetrics::default();
        let (appends, queue) = mpsc::unbounded_channel();
        tokio::spawn(group_commits(pool.clone(), queue, metrics.clone()));
        Ok(PostgresStore {
            pool,
            appends,
            metrics,
        })
    }

    /// Appends one game's move requests (in order, each with the game's end if it ended with
    /// it), if the game is still at the seq of the first: `Err(StoreError::Conflict)` when
    /// another instance stored a request of it meanwhile (then nothing was written).
    pub(super) async fn append_moves(
        &self,
        game_id: &str,
        batch: &[(MoveRecord, Option<Ending>)],
    ) -> Result<(), StoreError> {
        let Some(first) = batch.first() else {
            return Ok(());
        };
        let (done, stored) = oneshot::channel();
        let job = PgAppend {
            game_id: game_id.to_string(),
            first_seq: first.0.seq,
            rows: batch.to_vec(),
            done,
        };
        if self.appends.send(job).is_err() {
            return Err(StoreError::Unsupported("the store is closed"));
        }
        stored
            .await
            .unwrap_or(Err(StoreError::Unsupported("the store's writer stopped")))
    }

    /// The number of move requests stored for game `id` and its token's hash, as the
    /// database has them now (`None`: no such game).
    pub(super) async fn game_version(
        &self,
        id: &str,
    ) -> Result<Option<(u64, [u8; 32])>, StoreError> {
        if id.contains('\0') {
            return Ok(None);
        }
        let Some(row) = sqlx::query("SELECT next_seq, token_hash FROM games WHERE id = $1")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
        else {
            return Ok(None);
        };
        let seq: i64 = row.try_get("next_seq")?;
        let hash: Vec<u8> = row.try_get("token_hash")?;
        let hash: [u8; 32] = hash
            .try_into()
            .map_err(|_| StoreError::Corrupt(format!("game {id}: a token hash of another size")))?;
        Ok(Some((seq as u64, hash)))
    }

    /// Rewrites `instance`'s `health` row: a write the database must commit.
    pub(super) async fn probe(&self, instance: &str, at_ms: i64) -> Result<(), StoreError> {
        sqlx::query(
            "INSERT INTO health (instance, checked_at) VALUES ($1, $2)
             ON CONFLICT (instance) DO UPDATE SET checked_at = EXCLUDED.checked_at",
        )
        .bind(instance)
        .bind(at_ms)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    pub(super) async fn create_game(
        &self,
        g: &GameRecord,
        client: Option<&str>,
    ) -> Result<(), StoreError> {
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_secs() as i64)
            .unwrap_or(0);
        sqlx::query(
            "INSERT INTO games (id, adversary, params, seed, max_steps, token_hash, player, status, result, created_at, client)
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11)",
        )
        .bind(&g.id)
        .bind(&g.adversary)
        .bind(g.params.to_string())
        .bind(g.seed as i64)
        .bind(g.max_steps.map(|m| m as i64))
        .bind(&g.token_hash[..])
        .bind(&g.player)
        .bind(g.status.as_str())
        .bind(g.result.as_ref().map(|r| r.to_string()))
        .bind(now)
        .bind(client)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    pub(super) async fn load_game(
        &self,
        id: &str,
    ) -> Result<Option<(GameRecord, Vec<MoveRecord>)>, StoreError> {
        // PostgreSQL text cannot hold U+0000, so no stored game has such an id; asking would
        // be an encoding error rather than the "no such game" SQLite answers.
        if id.contains('\0') {
            return Ok(None);
        }
        // One snapshot for both reads, so a move appended meanwhile (by another server on the
        // same database) shows up with the game's status it wrote, or not at all.
        let mut tx = self
            .pool
            .begin_with("BEGIN ISOLATION LEVEL REPEATABLE READ, READ ONLY")
            .await?;
        let Some(row) = sqlx::query(
            "SELECT id, adversary, params, seed, max_steps, token_hash, player, status, result
             FROM games WHERE id = $1",
        )
        .bind(id)
        .fetch_optional(&mut *tx)
        .await?
        else {
            return Ok(None);
        };
        let game = game_from_row(&row)?;
        let rows =
            sqlx::query("SELECT seq, moves, applied FROM moves WHERE game_id = $1 ORDER BY seq")
                .bind(id)
                .fetch_all(&mut *tx)
                .await?;
        tx.commit().await?;
        let moves = rows
            .iter()
            .map(|r| move_from_row(id, r))
            .collect::<Result<Vec<_>, StoreError>>()?;
        Ok(Some((game, moves)))
    }

    pub(super) async fn moves_from(
        &self,
        id: &str,
        seq: u64,
    ) -> Result<Vec<MoveRecord>, StoreError> {
        if id.contains('\0') {
            return Ok(Vec::new());
        }
        let rows = sqlx::query(
            "SELECT seq, moves, applied FROM moves WHERE game_id = $1 AND seq >= $2 ORDER BY seq",
        )
        .bind(id)
        .bind(seq as i64)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(|r| move_from_row(id, r)).collect()
    }

    pub(super) async fn close(&self) {
        // Appends already queued are committed first: the pool waits for its connections.
        self.pool.close().await;
    }
}

/// The group-commit task: takes every append queued so far (at most [`MAX_GROUP`]), stores
/// them with one [`GROUP_COMMIT`] statement, answers each, and repeats, with up to
/// [`GROUPS_IN_FLIGHT`] groups being committed at once. Appends that arrive meanwhile wait for
/// the next group, so the group grows with the load. Ends when every sender is gone.
async fn group_commits(
    pool: PgPool,
    mut queue: mpsc::UnboundedReceiver<PgAppend>,
    metrics: StoreMetrics,
) {
    let in_flight = Arc::new(Semaphore::new(GROUPS_IN_FLIGHT));
    loop {
        let Ok(permit) = in_flight.clone().acquire_owned().await else {
            return;
        };
        let Some(first) = queue.recv().await else {
            return;
        };
        let mut group = vec![first];
        while group.len() < MAX_GROUP {
            match queue.try_recv() {
                Ok(a) => group.push(a),
                Err(_) => break,
            }
        }
        let pool = pool.clone();
        let metrics = metrics.clone();
        tokio::spawn(async move {
            let moves: usize = group.iter().map(|a| a.rows.len()).sum();
            let started = Instant::now();
            let outcome = commit_group(&pool, &group).await;
            metrics
                .sync_seconds
                .observe(started.elapsed().as_secs_f64());
            match outcome {
                Ok(outcomes) => {
                    metrics.commit_group_moves.observe(moves as f64);
                    for a in group {
                        let answer = match outcomes.get(&a.game_id) {
                            Some(Stored::Yes) => Ok(()),
                            Some(Stored::Behind) => Err(StoreError::Conflict {
                                game: a.game_id.clone(),
                                seq: a.first_seq,
                            }),
                            Some(Stored::Unknown) | None => {
                                Err(StoreError::UnknownGame(a.game_id.clone()))
                            }
                        };
                        let _ = a.done.send(answer);
                    }
                }
                Err(e) => {
                    let message = e.to_string();
                    for a in group {
                        let _ = a.done.send(Err(StoreError::Shared(message.clone())));
                    }
                }
            }
            drop(permit);
        });
    }
}

/// What a group commit did with one game's appends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stored {
    /// Stored.
    Yes,
    /// Not stored: the game's stored `next_seq` had moved past the appends' first seq.
    Behind,
    /// Not stored: no such game.
    Unknown,
}

/// Runs [`GROUP_COMMIT`] for `group` (and, if it left games out, [`KNOWN_GAMES`]); returns
/// what became of each game.
async fn commit_group(
    pool: &PgPool,
    group: &[PgAppend],
) -> Result<HashMap<String, Stored>, StoreError> {
    let n = group.len();
    let (mut ids, mut firsts, mut nexts, mut statuses, mut results) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let (mut move_games, mut seqs, mut texts, mut applied) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for a in group {
        let ending = a.rows.iter().find_map(|(_, e)| e.as_ref());
        ids.push(a.game_id.as_str());
        firsts.push(a.first_seq as i64);
        nexts.push(a.first_seq as i64 + a.rows.len() as i64);
        statuses.push(ending.map(|e| e.status.as_str()));
        results.push(ending.map(|e| e.result.to_string()));
        for (mv, _) in &a.rows {
            move_games.push(a.game_id.as_str());
            seqs.push(mv.seq as i64);
            texts.push(mv.moves.to_string());
            applied.push(mv.applied as i64);
        }
    }
    let stored: Vec<String> = sqlx::query_scalar(GROUP_COMMIT)
        .bind(&ids)
        .bind(&firsts)
        .bind(&nexts)
        .bind(&statuses)
        .bind(&results)
        .bind(&move_games)
        .bind(&seqs)
        .bind(&texts)
        .bind(&applied)
        .bind(super::now_ms())
        .fetch_all(pool)
        .await?;
    let mut outcomes: HashMap<String, Stored> =
        stored.into_iter().map(|id| (id, Stored::Yes)).collect();
    let left_out: Vec<&str> = ids
        .iter()
        .copied()
        .filter(|id| !outcomes.contains_key(*id))
        .collect();
    if !left_out.is_empty() {
        let known: Vec<String> = sqlx::query_scalar(KNOWN_GAMES)
            .bind(&left_out)
            .fetch_all(pool)
            .await?;
        for id in left_out {
            outcomes.insert(id.to_string(), Stored::Unknown);
        }
        for id in known {
            outcomes.insert(id, Stored::Behind);
        }
    }
    Ok(outcomes)
}
