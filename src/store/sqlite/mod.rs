//! The SQLite backend: one local file, WAL mode, full fsync on commit.
//!
//! Move appends go through one writer thread with its own synchronous SQLite connection
//! (rusqlite over the same libsqlite3 that sqlx links) and prepared statements. It commits
//! them in groups: every append queued while a commit is on its way to disk joins the next
//! transaction, so one fsync makes many games' moves durable at once, and a group costs no
//! round trips to another thread (sqlx runs each statement on its worker thread and answers
//! through a channel). Each append still returns only after its own group committed, and a
//! failing append fails alone. Everything else (creating games, reads, tournaments) goes
//! through the sqlx pool.
//!
//! With `synchronous=full` (the default) the fsync that makes a group durable is not made
//! inside its `COMMIT`: the writer commits without syncing (WAL mode, SQLite's `NORMAL`) and
//! hands the committed group to a second thread, which `fdatasync`s the WAL file and only then
//! acknowledges it. The writer meanwhile commits the next group, so the disk's wait overlaps
//! the next group's work instead of stopping it, and one sync covers every group committed
//! before it began. An acknowledged move is on disk exactly as before: its frames were written
//! to the WAL before its `COMMIT` returned, and the sync that acknowledges it started after
//! that. A checkpoint needs no help: at `NORMAL` SQLite syncs the WAL before it copies frames
//! into the database and the database after, so frames it overwrites on restarting the WAL
//! are already durable in the database. A failed sync stops the writer for good (every later
//! append fails), since after a failed fsync the kernel no longer says what reached the disk.

use super::{Ending, GameRecord, MoveRecord, StoreError, game_from_row, move_from_row};
use sqlx::Row;
use sqlx::SqlitePool;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};

use std::str::FromStr;
use std::sync::{Arc, mpsc};
use std::time::{Duration, SystemTime, UNIX_EPOCH};
use tokio::sync::oneshot;

mod writer;

use writer::*;

/// The most appends one group commit holds (a bound on one transaction's size; under load
/// the queue is drained in groups of at most this many).
const MAX_GROUP: usize = 1024;

/// WAL frames after which the writer's commit checkpoints (SQLite's default is 1000).
const WAL_AUTOCHECKPOINT_FRAMES: u32 = 10_000;

/// The size the WAL file is truncated to when it restarts after a checkpoint.
const WAL_SIZE_LIMIT_BYTES: u64 = 64 << 20;

/// How long a write waits for another connection's write lock before it fails.
const BUSY_TIMEOUT: Duration = Duration::from_secs(5);

/// The schema, one migration per file of `migrations/sqlite/` (see [`super::migrator`]).
pub(super) const MIGRATIONS: &[(i64, &str, &str)] = &[
    (
        1,
        "games",
        include_str!("../../../migrations/sqlite/0001_games.sql"),
    ),
    (
        2,
        "tournaments",
        include_str!("../../../migrations/sqlite/0002_tournaments.sql"),
    ),
    (
        3,
        "tournament claims",
        include_str!("../../../migrations/sqlite/0003_tournament_claims.sql"),
    ),
    (
        4,
        "health",
        include_str!("../../../migrations/sqlite/0004_health.sql"),
    ),
    (
        5,
        "house games",
        include_str!("../../../migrations/sqlite/0005_house_games.sql"),
    ),
    (
        6,
        "idle games",
        include_str!("../../../migrations/sqlite/0006_idle_games.sql"),
    ),
    (
        7,
        "running games by client",
        include_str!("../../../migrations/sqlite/0007_running_games_by_client.sql"),
    ),
    (
        8,
        "hunts",
        include_str!("../../../migrations/sqlite/0008_hunts.sql"),
    ),
];

/// Games in an SQLite file.
#[derive(Clone, Debug)]
pub struct SqliteStore {
    pub(super) pool: SqlitePool,
    /// The queue of the writer thread that group-commits move appends.
    appends: mpsc::Sender<WriterJob>,
    /// The lock that makes this process the file's only server, released by `close` (or when
    /// the last clone is dropped).
    lock: Arc<std::sync::Mutex<Option<ServerLock>>>,
    /// What the writer and the flusher measure.
    pub(super) metrics: crate::metrics::StoreMetrics,
}

/// An exclusive lock on `<database>-lock` beside the database file, held while the store is
/// open: a second server on the same file would keep a cache of its own and contradict the
/// first, so it is refused at start. The lock is the operating system's (released when the
/// process dies, however it dies); the file holds the holder's pid for the message.
#[derive(Debug)]
struct ServerLock {
    _file: std::fs::File,
}

impl ServerLock {
    /// Takes the lock of `database`, or says who holds it.
    fn take(database: &std::path::Path) -> Result<ServerLock, StoreError> {
        use std::io::{Read, Seek, Write};
        let mut lock_path = database.as_os_str().to_owned();
        lock_path.push("-lock");
        let lock_path = std::path::PathBuf::from(lock_path);
        let cannot = |e: std::io::Error| {
            StoreError::Lock(format!(
                "cannot lock {} (beside the database, so that one process serves it): {e}",
                lock_path.display()
            ))
        };
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(cannot)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder
                    .trim()
                    .strip_prefix("pid ")
                    .and_then(|p| p.parse::<u32>().ok())
                    .map_or_else(|| "a process".to_string(), |p| format!("pid {p}"));
                return Err(StoreError::AlreadyServed {
                    path: database.display().to_string(),
                    lock: lock_path.display().to_string(),
                    holder,
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(cannot(e)),
        }
        // Ours now: say who holds it.
        let _ = file.set_len(0);
        let _ = file.rewind();
        let _ = writeln!(file, "pid {}", std::process::id());
        Ok(ServerLock { _file: file })
    }
}

/// Splits the `synchronous=off|normal|full` query parameter (ours, not sqlx's) off `url`.
fn split_synchronous(url: &str) -> Result<(String, SqliteSynchronous), StoreError> {
    let Some((base, query)) = url.split_once('?') else {
        return Ok((url.to_string(), SqliteSynchronous::Full));
    };
    let mut synchronous = SqliteSynchronous::Full;
    let mut kept = Vec::new();
    for pair in query.split('&') {
        match pair.split_once('=') {
            Some(("synchronous", value)) => {
                synchronous = match value.to_ascii_lowercase().as_str() {
                    "full" => SqliteSynchronous::Full,
                    "normal" => SqliteSynchronous::Normal,
                    "off" => SqliteSynchronous::Off,
                    _ => {
                        return Err(StoreError::Database(sqlx::Error::Configuration(
                            format!(
                                "unknown value {value:?} for `synchronous` in the database \
                                 URL: use full (the default: every acknowledged move is on \
                                 disk), normal or off"
                            )
                            .into(),
                        )));
                    }
                }
            }
            _ => kept.push(pair),
        }
    }
    let url = if kept.is_empty() {
        base.to_string()
    } else {
        format!("{base}?{}", kept.join("&"))
    };
    Ok((url, synchronous))
}

impl SqliteStore {
    /// Opens (and with `?mode=rwc` creates) the file at `url` and migrates it.
    ///
    /// Commits are fsynced (`synchronous=full`) unless the URL says `synchronous=normal` or
    /// `synchronous=off`, which trade the durability of acknowledged moves against a crash of
    /// the machine for speed (benchmarks use it to show what durability costs).
    pub async fn open(url: &str) -> Result<SqliteStore, StoreError> {
        SqliteStore::open_with(url, None).await
    }

    /// [`SqliteStore::open`], with `sync` in place of the WAL file's `fdatasync` if given
    /// (tests use it to hold a sync back, or to fail it).
    async fn open_with(url: &str, sync: Option<SyncWal>) -> Result<SqliteStore, StoreError> {
        let (url, synchronous) = split_synchronous(url)?;
        let options = SqliteConnectOptions::from_str(&url)?
            .journal_mode(SqliteJournalMode::Wal)
            // FULL: a commit is on disk before it returns, so an acknowledged move survives a
            // crash of the machine, not only of the process.
            .synchronous(synchronous)
            .busy_timeout(BUSY_TIMEOUT)
            .foreign_keys(true);
        let path = options.get_filename().to_path_buf();
        if path.as_os_str() == ":memory:" {
            return Err(StoreError::Unsupported(
                "an in-memory SQLite database cannot be shared with the move writer: use a \
                 file, sqlite://PATH?mode=rwc",
            ));
        }
        // Before anything touches the file: a second server must not even migrate it.
        let lock = ServerLock::take(&path)?;
        let pool = SqlitePoolOptions::new()
            .max_connections(4)
            .connect_with(options.clone())
            .await?;
        super::migrator(MIGRATIONS).run(&pool).await?;
        let writer = WriterOptions {
            path,
            read_only: mode_is_read_only(&url),
            synchronous,
        };
        // Opened here, so that a file the writer cannot open fails `open`, not the first move.
        let (conn, wal_sync) = tokio::task::spawn_blocking(move || open_writer(&writer, sync))
            .await
            .map_err(|e| StoreError::Corrupt(format!("the writer could not start: {e}")))??;
        let not_started =
            |e: std::io::Error| StoreError::Corrupt(format!("the writer could not start: {e}"));
        let metrics = crate::metrics::StoreMetrics::default();
        let flusher = wal_sync
            .map(|sync| Flusher::start(sync, metrics.sync_seconds.clone()))
            .transpose()
            .map_err(not_started)?;
        let (appends, queue) = mpsc::channel();
        let group_moves = metrics.commit_group_moves.clone();
        std::thread::Builder::new()
            .name("sqlite-writer".into())
            .spawn(move || write_appends(conn, queue, flusher, group_moves))
            .map_err(not_started)?;
        Ok(SqliteStore {
            pool,
            appends,
            lock: Arc::new(std::sync::Mutex::new(Some(lock))),
            metrics,
        })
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
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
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

    /// Queues the append for the writer and waits until its group is committed.
    pub(super) async fn append_move(
        &self,
        game_id: &str,
        mv: &MoveRecord,
        ending: Option<&Ending>,
    ) -> Result<(), StoreError> {
        self.append(game_id, vec![MoveRow::new(mv, ending)]).await
    }

    /// Several requests of one game in order, in one group commit, all or none.
    pub(super) async fn append_moves(
        &self,
        game_id: &str,
        batch: &[(MoveRecord, Option<Ending>)],
    ) -> Result<(), StoreError> {
        let rows = batch
            .iter()
            .map(|(mv, ending)| MoveRow::new(mv, ending.as_ref()))
            .collect();
        self.append(game_id, rows).await
    }

    /// Rewrites `instance`'s `health` row through the move writer: committed and synced like
    /// a move, so it succeeds only when moves could be stored.
    pub(super) async fn probe(&self, instance: &str, at_ms: i64) -> Result<(), StoreError> {
        self.send(Append {
            game_id: instance.to_string(),
            rows: Vec::new(),
            probe_at: Some(at_ms),
            at_ms,
            done: oneshot::channel().0,
        })
        .await
    }

    async fn append(&self, game_id: &str, rows: Vec<MoveRow>) -> Result<(), StoreError> {
        self.send(Append {
            game_id: game_id.to_string(),
            rows,
            probe_at: None,
            at_ms: super::now_ms(),
            done: oneshot::channel().0,
        })
        .await
    }

    /// Queues `append` (its `done` replaced) for the writer and waits for its answer.
    async fn send(&self, mut append: Append) -> Result<(), StoreError> {
        let (done, committed) = oneshot::channel();
        append.done = done;
        let job = WriterJob::Append(append);
        if self.appends.send(job).is_err() {
            return Err(StoreError::Unsupported("the store is closed"));
        }
        committed
            .await
            .unwrap_or(Err(StoreError::Unsupported("the store's writer stopped")))
    }

    /// The number of move requests stored for game `id` and its token's hash.
    pub(super) async fn game_version(
        &self,
        id: &str,
    ) -> Result<Option<(u64, [u8; 32])>, StoreError> {
        let Some(row) = sqlx::query(
            "SELECT (SELECT COUNT(*) FROM moves WHERE game_id = games.id) AS stored, token_hash
             FROM games WHERE id = ?",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?
        else {
            return Ok(None);
        };
        let stored: i64 = row.try_get("stored")?;
        let hash: Vec<u8> = row.try_get("token_hash")?;
        let hash: [u8; 32] = hash
            .try_into()
            .map_err(|_| StoreError::Corrupt(format!("game {id}: a token hash of another size")))?;
        Ok(Some((stored as u64, hash)))
    }

    pub(super) async fn load_game(
        &self,
        id: &str,
    ) -> Result<Option<(GameRecord, Vec<MoveRecord>)>, StoreError> {
        let Some(row) = sqlx::query(
            "SELECT id, adversary, params, seed, max_steps, token_hash, player, status, result
             FROM games WHERE id = ?",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?
        else {
            return Ok(None);
        };
        let game = game_from_row(&row)?;
        let moves = self.moves_from(id, 0).await?;
        Ok(Some((game, moves)))
    }

    pub(super) async fn moves_from(
        &self,
        id: &str,
        seq: u64,
    ) -> Result<Vec<MoveRecord>, StoreError> {
        let rows = sqlx::query(
            "SELECT seq, moves, applied FROM moves WHERE game_id = ? AND seq >= ? ORDER BY seq",
        )
        .bind(id)
        .bind(seq as i64)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(|r| move_from_row(id, r)).collect()
    }

    pub(super) async fn close(&self) {
        let (closed, writer_closed) = oneshot::channel();
        if self.appends.send(WriterJob::Close(closed)).is_ok() {
            let _ = writer_closed.await;
        }
        self.pool.close().await;
        // The file is free for the next server.
        self.lock.lock().unwrap_or_else(|e| e.into_inner()).take();
    }
}

/// Whether the URL's `mode` query parameter opens the file read-only (`mode=ro`).
fn mode_is_read_only(url: &str) -> bool {
    url.split_once('?').is_some_and(|(_, query)| {
        query
            .split('&')
            .any(|pair| pair.eq_ignore_ascii_case("mode=ro"))
    })
}

#[cfg(test)]
mod tests;
