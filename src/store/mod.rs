//! Durable storage of games: their specs, accepted move requests and results.
//!
//! The store is the truth; live games in memory are a cache rebuilt from it by replay. A move
//! is acknowledged only after its request is appended here. Two backends do the same
//! operations: SQLite (a local file, the default) and PostgreSQL (a server several instances can
//! share); [`Store::open`] picks one by the URL's scheme.

/// Runs `$body` with `$pool` bound to the backend's pool: the body is compiled once per
/// backend, so the same query text serves both.
macro_rules! with_pool {
    ($store:expr, $pool:ident => $body:expr) => {
        match $store {
            Store::Sqlite(s) => {
                let $pool = &s.pool;
                $body
            }
            Store::Postgres(s) => {
                let $pool = &s.pool;
                $body
            }
        }
    };
}

mod house;
mod hunts;
mod postgres;
mod sqlite;
pub mod tournaments;

pub use house::HouseClaim;
pub use hunts::HuntRecord;
pub use postgres::PostgresStore;
pub use sqlite::SqliteStore;

use crate::game::engine::GameStatus;
use serde_json::Value;
use std::time::{SystemTime, UNIX_EPOCH};

/// One backend's schema migrations, compiled into the binary: `(version, description, SQL)`,
/// in the order of their files in `migrations/<backend>/`. Built at run time rather than by
/// `sqlx::migrate!`, whose macro crate compiles a second copy of every database driver (and of
/// SQLite's C source) for the compiler's host. The checksums are the macro's (SHA-384 of the
/// SQL), so a database it migrated is recognised; a test compares these with the files.
fn migrator(migrations: &[(i64, &'static str, &'static str)]) -> sqlx::migrate::Migrator {
    use sqlx::SqlSafeStr;
    use sqlx::migrate::{Migration, MigrationType, Migrator};
    Migrator::with_migrations(
        migrations
            .iter()
            .map(|&(version, description, sql)| {
                Migration::new(
                    version,
                    description.into(),
                    MigrationType::Simple,
                    sql.into_sql_str(),
                    sql.starts_with("-- no-transaction"),
                )
            })
            .collect(),
    )
}

/// A stored game, without its moves.
#[derive(Clone, Debug, PartialEq)]
pub struct GameRecord {
    /// The public id.
    pub id: String,
    /// The adversary id.
    pub adversary: String,
    /// The parameters, defaults filled in.
    pub params: Value,
    /// The seed.
    pub seed: u64,
    /// The step limit the client set, if any.
    pub max_steps: Option<u64>,
    /// SHA-256 of the move token.
    pub token_hash: [u8; 32],
    /// The player's name, if given.
    pub player: Option<String>,
    /// How the game stands.
    pub status: GameStatus,
    /// The result JSON once ended.
    pub result: Option<Value>,
}

impl GameRecord {
    /// What determines the game besides its moves: replaying the stored requests on the game
    /// this sets up gives the game back.
    pub fn spec(&self) -> crate::game::engine::GameSpec {
        crate::game::engine::GameSpec {
            adversary: self.adversary.clone(),
            params: self.params.clone(),
            seed: self.seed,
            max_steps: self.max_steps,
        }
    }
}

/// One accepted move request.
#[derive(Clone, Debug, PartialEq)]
pub struct MoveRecord {
    /// The request's `seq` (0 for the first).
    pub seq: u64,
    /// The moves as sent.
    pub moves: Value,
    /// How many were applied.
    pub applied: u64,
}

/// The end of a game, written together with its last move request.
#[derive(Clone, Debug, PartialEq)]
pub struct Ending {
    /// `finished` or `truncated`.
    pub status: GameStatus,
    /// The result JSON.
    pub result: Value,
}

/// Now, in unix milliseconds: the clock of leases (house games' and tournament claims') and of
/// the requests' times.
pub(crate) fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

/// A storage failure; the operation did not happen.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The database refused or failed.
    #[error("storage failed: {0}")]
    Database(#[from] sqlx::Error),
    /// The schema could not be brought up to date.
    #[error("storage migration failed: {0}")]
    Migration(#[from] sqlx::migrate::MigrateError),
    /// Stored data did not parse (a damaged or foreign database).
    #[error("stored data is damaged: {0}")]
    Corrupt(String),
    /// The operation is not available on this backend.
    #[error("{0}")]
    Unsupported(&'static str),
    /// A [`FaultSwitch`] refused the write (tests of store failures).
    #[error("storage failed: {0}")]
    Injected(&'static str),
    /// A failure already reported to another request, reported again to one it also failed
    /// (the requests of one WebSocket batch share their store write): its message, whole,
    /// so that a cause is said once.
    #[error("{0}")]
    Shared(String),
    /// A move request of a game the store does not have.
    #[error("there is no game {0:?} to store a move request of")]
    UnknownGame(String),
    /// Another instance stored a move request of this game first (its cache was behind):
    /// nothing was written; the game is to be reloaded and the request judged again.
    #[error("another instance stored request {seq} of game {game} first")]
    Conflict {
        /// The game.
        game: String,
        /// The seq of the first request that was not stored.
        seq: u64,
    },
    /// The lock file beside an SQLite database could not be opened or locked.
    #[error("{0}")]
    Lock(String),
    /// Another process already serves this SQLite file.
    #[error(
        "the SQLite database {path} is already served by another process ({holder} holds the \
         lock {lock}): one process per SQLite file. Stop that process, or run several \
         instances on one PostgreSQL database (--database-url postgres://USER:PASSWORD@HOST/DATABASE)"
    )]
    AlreadyServed {
        /// The database file.
        path: String,
        /// The lock file.
        lock: String,
        /// Who holds it: `pid 1234`, or `a process` when the lock file does not say.
        holder: String,
    },
    /// The URL names no supported database.
    #[error(
        "unsupported database URL {0:?}: use sqlite://PATH (add ?mode=rwc to create it) or \
         postgres://USER:PASSWORD@HOST/DATABASE"
    )]
    UnsupportedUrl(String),
}

/// A switch that makes the server's store writes fail on demand, for tests that a failing
/// store loses nothing and changes no game. A server has one only if its `Config` names one;
/// without it no write looks at it.
#[derive(Clone, Debug, Default)]
pub struct FaultSwitch(std::sync::Arc<std::sync::atomic::AtomicBool>);

impl FaultSwitch {
    /// A switch that lets writes through.
    pub fn new() -> FaultSwitch {
        FaultSwitch::default()
    }

    /// From now on, writes fail (`true`) or go through (`false`).
    pub fn fail_writes(&self, fail: bool) {
        self.0.store(fail, std::sync::atomic::Ordering::SeqCst);
    }

    /// `Err` while writes are made to fail.
    pub fn check(&self) -> Result<(), StoreError> {
        if self.0.load(std::sync::atomic::Ordering::SeqCst) {
            Err(StoreError::Injected("the fault switch refuses writes"))
        } else {
            Ok(())
        }
    }
}

/// The store the server uses.
#[derive(Clone, Debug)]
pub enum Store {
    /// An SQLite file.
    Sqlite(SqliteStore),
    /// A PostgreSQL database.
    Postgres(PostgresStore),
}

impl Store {
    /// Opens the database at `url` and migrates it: `sqlite://lowerbound.db?mode=rwc` for an
    /// SQLite file, `postgres://...` or `postgresql://...` for a PostgreSQL database.
    pub async fn open(url: &str) -> Result<Store, StoreError> {
        if url.starts_with("sqlite:") {
            Ok(Store::Sqlite(SqliteStore::open(url).await?))
        } else if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Ok(Store::Postgres(PostgresStore::open(url).await?))
        } else {
            Err(StoreError::UnsupportedUrl(url.to_string()))
        }
    }

    /// Records a new game.
    pub async fn create_game(&self, game: &GameRecord) -> Result<(), StoreError> {
        self.create_game_for(game, None).await
    }

    /// Records a new game created by the client at address `client`.
    pub async fn create_game_for(
        &self,
        game: &GameRecord,
        client: Option<&str>,
    ) -> Result<(), StoreError> {
        match self {
            Store::Sqlite(s) => s.create_game(game, client).await,
            Store::Postgres(s) => s.create_game(game, client).await,
        }
    }

    /// The running games the client at address `client` created, oldest first, at most
    /// `limit`: their ids, adversaries and creation times (unix seconds).
    pub async fn running_games_of(
        &self,
        client: &str,
        limit: i64,
    ) -> Result<Vec<(String, String, i64)>, StoreError> {
        with_pool!(self, pool => {
            let rows = sqlx::query(
                "SELECT id, adversary, created_at FROM games
                  WHERE status = 'running' AND client = $1 ORDER BY created_at, id LIMIT $2",
            )
            .bind(client)
            .bind(limit)
            .fetch_all(pool)
            .await?;
            rows.iter()
                .map(|r| {
                    Ok((
                        sqlx::Row::try_get::<String, _>(r, 0)?,
                        sqlx::Row::try_get::<String, _>(r, 1)?,
                        sqlx::Row::try_get::<i64, _>(r, 2)?,
                    ))
                })
                .collect()
        })
    }

    /// How many running games the client at address `client` created (on any instance).
    pub async fn count_running_games_of(&self, client: &str) -> Result<u64, StoreError> {
        with_pool!(self, pool => {
            let row = sqlx::query(
                "SELECT COUNT(*) FROM games WHERE status = 'running' AND client = $1",
            )
            .bind(client)
            .fetch_one(pool)
            .await?;
            Ok(sqlx::Row::try_get::<i64, _>(&row, 0)?.max(0) as u64)
        })
    }

    /// Appends an accepted move request, and the game's end if it ended with it, in one
    /// transaction: when this returns `Ok` the request is durable.
    pub async fn append_move(
        &self,
        game_id: &str,
        mv: &MoveRecord,
        ending: Option<&Ending>,
    ) -> Result<(), StoreError> {
        match self {
            Store::Sqlite(s) => s.append_move(game_id, mv, ending).await,
            Store::Postgres(s) => {
                Box::pin(s.append_moves(game_id, &[(mv.clone(), ending.cloned())])).await
            }
        }
    }

    /// Appends several accepted move requests of one game, in order, each with the game's end
    /// if it ended with it. `Err((durable, e))`: the first `durable` requests are stored, the
    /// rest are not (both backends write them all in one transaction of one group commit, so
    /// `durable` is 0). On PostgreSQL the requests are stored only if the game still has as
    /// many requests stored as the first one's seq: otherwise `StoreError::Conflict`.
    pub async fn append_moves(
        &self,
        game_id: &str,
        batch: &[(MoveRecord, Option<Ending>)],
    ) -> Result<(), (usize, StoreError)> {
        match self {
            Store::Sqlite(s) => s.append_moves(game_id, batch).await.map_err(|e| (0, e)),
            // Boxed: sqlx's query futures are kilobytes, and this future is part of every
            // move's task; unboxed, SQLite's moves would copy PostgreSQL's future size around.
            Store::Postgres(s) => Box::pin(s.append_moves(game_id, batch))
                .await
                .map_err(|e| (0, e)),
        }
    }

    /// Whether other server instances may write this store (PostgreSQL): a game cached in
    /// memory may then be behind it. An SQLite file has one server, which its lock ensures.
    pub fn is_shared(&self) -> bool {
        matches!(self, Store::Postgres(_))
    }

    /// How many move requests game `id` has stored and its token's hash, as the store has
    /// them now (`None`: no such game): what tells a cached game that it is behind.
    pub async fn game_version(&self, id: &str) -> Result<Option<(u64, [u8; 32])>, StoreError> {
        match self {
            Store::Sqlite(s) => Box::pin(s.game_version(id)).await,
            Store::Postgres(s) => Box::pin(s.game_version(id)).await,
        }
    }

    /// Replaces the stored result of ended game `id` by `new` if it is still `old` (the text
    /// the store holds, compared whole): a later proof of OPT making the result exact. Several
    /// instances may prove the same game's OPT; the first write wins and the others find
    /// `old` gone. `Ok(false)`: the result was not `old` (or there is no such game).
    pub async fn update_result(
        &self,
        id: &str,
        old: &Value,
        new: &Value,
    ) -> Result<bool, StoreError> {
        with_pool!(self, pool => {
            let done = sqlx::query(
                "UPDATE games SET result = $1 WHERE id = $2 AND status <> 'running' AND result = $3",
            )
            .bind(new.to_string())
            .bind(id)
            .bind(old.to_string())
            .execute(pool)
            .await?;
            Ok(done.rows_affected() == 1)
        })
    }

    /// Up to `limit` finished games whose stored result has a grid OPT not proven exact,
    /// newest first, with those results: the ones a proof of OPT may still make exact.
    pub async fn unproven_results(&self, limit: i64) -> Result<Vec<(String, Value)>, StoreError> {
        with_pool!(self, pool => {
            // The result is the compact text serde_json wrote, so the member reads exactly so.
            let rows = sqlx::query(
                "SELECT id, result FROM games
                  WHERE status = 'finished' AND result LIKE '%\"exact\":false%'
                  ORDER BY created_at DESC, id LIMIT $1",
            )
            .bind(limit)
            .fetch_all(pool)
            .await?;
            rows.iter()
                .map(|r| {
                    let id = sqlx::Row::try_get::<String, _>(r, 0)?;
                    let text = sqlx::Row::try_get::<String, _>(r, 1)?;
                    let result = serde_json::from_str(&text)
                        .map_err(|e| StoreError::Corrupt(format!("game {id}: result: {e}")))?;
                    Ok((id, result))
                })
                .collect()
        })
    }

    /// Writes this instance's `health` row and waits until it is committed (and synced, on
    /// SQLite, like a move): the readiness probe's proof that the store takes writes.
    pub async fn probe(&self, instance: &str) -> Result<(), StoreError> {
        let at_ms = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_millis() as i64);
        match self {
            Store::Sqlite(s) => Box::pin(s.probe(instance, at_ms)).await,
            Store::Postgres(s) => Box::pin(s.probe(instance, at_ms)).await,
        }
    }

    /// Up to `limit` running games whose newest request (or their creation, before the first)
    /// is older than `before_ms` (unix milliseconds), each with its number of requests: the
    /// games to end as abandoned, if they still have that many when they are ended.
    pub async fn idle_games(
        &self,
        before_ms: i64,
        limit: i64,
    ) -> Result<Vec<(String, u64)>, StoreError> {
        with_pool!(self, pool => {
            let rows = sqlx::query(
                "SELECT id, requests FROM (
                     SELECT g.id,
                            COALESCE((SELECT m.seq + 1 FROM moves m WHERE m.game_id = g.id
                                      ORDER BY m.seq DESC LIMIT 1), 0) AS requests,
                            COALESCE((SELECT m.at FROM moves m WHERE m.game_id = g.id
                                      ORDER BY m.seq DESC LIMIT 1), g.created_at * 1000) AS last
                       FROM games g WHERE g.status = 'running') AS r
                  WHERE last < $1 LIMIT $2",
            )
            .bind(before_ms)
            .bind(limit)
            .fetch_all(pool)
            .await?;
            rows.iter()
                .map(|r| Ok((sqlx::Row::try_get::<String, _>(r, 0)?, sqlx::Row::try_get::<i64, _>(r, 1)? as u64)))
                .collect()
        })
    }

    /// What the store measures of its group commits.
    pub fn metrics(&self) -> &crate::metrics::StoreMetrics {
        match self {
            Store::Sqlite(s) => &s.metrics,
            Store::Postgres(s) => &s.metrics,
        }
    }

    /// The game and its move requests in order, if it exists.
    pub async fn load_game(
        &self,
        id: &str,
    ) -> Result<Option<(GameRecord, Vec<MoveRecord>)>, StoreError> {
        match self {
            // Boxed, for the reason given at `append_moves`: a game is loaded only when it is
            // not in memory, but the future's size would weigh on every move.
            Store::Sqlite(s) => Box::pin(s.load_game(id)).await,
            Store::Postgres(s) => Box::pin(s.load_game(id)).await,
        }
    }

    /// Game `id`'s stored move requests from `seq` on, in order: what a cached game at `seq`
    /// misses of what other instances stored (stored requests never change, so these are
    /// exactly the missing ones).
    pub async fn moves_from(&self, id: &str, seq: u64) -> Result<Vec<MoveRecord>, StoreError> {
        match self {
            Store::Sqlite(s) => Box::pin(s.moves_from(id, seq)).await,
            Store::Postgres(s) => Box::pin(s.moves_from(id, seq)).await,
        }
    }

    /// Closes the connections, waiting for pending writes.
    pub async fn close(&self) {
        match self {
            Store::Sqlite(s) => s.close().await,
            Store::Postgres(s) => s.close().await,
        }
    }
}

pub(crate) fn status_from_str(s: &str) -> Result<GameStatus, StoreError> {
    match s {
        "running" => Ok(GameStatus::Running),
        "finished" => Ok(GameStatus::Finished),
        "truncated" => Ok(GameStatus::Truncated),
        "resigned" => Ok(GameStatus::Resigned),
        "abandoned" => Ok(GameStatus::Abandoned),
        other => Err(StoreError::Corrupt(format!(
            "unknown game status {other:?}"
        ))),
    }
}

/// Reads a `games` row (the columns of both backends' `SELECT`) into a record.
pub(crate) fn game_from_row<'r, R>(row: &'r R) -> Result<GameRecord, StoreError>
where
    R: sqlx::Row,
    for<'a> &'a str: sqlx::ColumnIndex<R>,
    String: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    i64: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    Vec<u8>: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
{
    let id: String = row.try_get("id")?;
    let json = |s: String| {
        serde_json::from_str(&s).map_err(|e| StoreError::Corrupt(format!("game {id}: {e}")))
    };
    let token_hash: Vec<u8> = row.try_get("token_hash")?;
    Ok(GameRecord {
        adversary: row.try_get("adversary")?,
        params: json(row.try_get("params")?)?,
        // u64 values are stored bit for bit in a signed 64-bit column.
        seed: row.try_get::<i64, _>("seed")? as u64,
        max_steps: row
            .try_get::<Option<i64>, _>("max_steps")?
            .map(|m| m as u64),
        token_hash: token_hash
            .try_into()
            .map_err(|_| StoreError::Corrupt(format!("game {id}: token hash")))?,
        player: row.try_get("player")?,
        status: status_from_str(&row.try_get::<String, _>("status")?)?,
        result: row
            .try_get::<Option<String>, _>("result")?
            .map(json)
            .transpose()?,
        id: id.clone(),
    })
}

/// Reads a `moves` row of game `id` into a record.
pub(crate) fn move_from_row<'r, R>(id: &str, row: &'r R) -> Result<MoveRecord, StoreError>
where
    R: sqlx::Row,
    for<'a> &'a str: sqlx::ColumnIndex<R>,
    String: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    i64: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
{
    let moves: String = row.try_get("moves")?;
    Ok(MoveRecord {
        seq: row.try_get::<i64, _>("seq")? as u64,
        moves: serde_json::from_str(&moves)
            .map_err(|e| StoreError::Corrupt(format!("game {id}: {e}")))?,
        applied: row.try_get::<i64, _>("applied")? as u64,
    })
}

#[cfg(test)]
mod tests {
    use sqlx::migrate::Migrator;
    use std::path::Path;

    /// What `sqlx::migrate!` would compile in: sqlx's own reading of the directory.
    async fn from_files(backend: &str) -> Migrator {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("migrations")
            .join(backend);
        Migrator::new(dir)
            .await
            .expect("the migrations directory reads")
    }

    #[tokio::test]
    async fn the_compiled_in_migrations_are_the_files_with_the_macros_checksums() {
        for (backend, ours) in [
            ("sqlite", super::sqlite::MIGRATIONS),
            ("postgres", super::postgres::MIGRATIONS),
        ] {
            let files = from_files(backend).await;
            let ours = super::migrator(ours);
            let summary = |m: &Migrator| {
                m.iter()
                    .map(|m| {
                        let checksum = m.checksum.to_vec();
                        (m.version, m.description.to_string(), checksum, m.no_tx)
                    })
                    .collect::<Vec<_>>()
            };
            assert_eq!(summary(&ours), summary(&files), "{backend}");
            assert!(!summary(&files).is_empty(), "{backend}");
        }
    }
}
