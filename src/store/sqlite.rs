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
use std::borrow::Cow;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::{Arc, OnceLock, mpsc};
use std::time::{Duration, SystemTime, UNIX_EPOCH};
use tokio::sync::oneshot;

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
        include_str!("../../migrations/sqlite/0001_games.sql"),
    ),
    (
        2,
        "tournaments",
        include_str!("../../migrations/sqlite/0002_tournaments.sql"),
    ),
    (
        3,
        "tournament claims",
        include_str!("../../migrations/sqlite/0003_tournament_claims.sql"),
    ),
    (
        4,
        "health",
        include_str!("../../migrations/sqlite/0004_health.sql"),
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

/// One game's move appends waiting for their group commit: stored all together or not at all.
#[derive(Debug)]
struct Append {
    game_id: String,
    rows: Vec<MoveRow>,
    /// A readiness probe instead of moves: `game_id` is then the instance whose `health` row
    /// is rewritten with this time (unix milliseconds), committed and synced like a move.
    probe_at: Option<i64>,
    done: oneshot::Sender<Result<(), StoreError>>,
}

/// One accepted move request as it is written.
#[derive(Debug)]
struct MoveRow {
    seq: i64,
    moves: String,
    applied: i64,
    ending: Option<(&'static str, String)>,
}

impl MoveRow {
    fn new(mv: &MoveRecord, ending: Option<&Ending>) -> MoveRow {
        MoveRow {
            seq: mv.seq as i64,
            moves: mv.moves.to_string(),
            applied: mv.applied as i64,
            ending: ending.map(|e| (e.status.as_str(), e.result.to_string())),
        }
    }
}

/// The call that makes the writer's commits durable when the flusher thread makes them so:
/// an `fdatasync` of the WAL file (tests put a fake in its place).
type SyncWal = Box<dyn FnMut() -> std::io::Result<()> + Send>;

/// The thread that syncs committed groups to disk and only then acknowledges their appends.
struct Flusher {
    /// Groups committed (to the WAL, not yet synced), in commit order.
    committed: mpsc::Sender<Vec<Append>>,
    thread: std::thread::JoinHandle<()>,
    /// Set once a sync fails: why the store takes no more moves.
    failure: Arc<OnceLock<String>>,
}

impl Flusher {
    fn start(
        sync: SyncWal,
        sync_seconds: prometheus_client::metrics::histogram::Histogram,
    ) -> std::io::Result<Flusher> {
        let (committed, queue) = mpsc::channel();
        let failure = Arc::new(OnceLock::new());
        let failed = Arc::clone(&failure);
        let thread = std::thread::Builder::new()
            .name("sqlite-flusher".into())
            .spawn(move || flush_commits(sync, queue, &failed, sync_seconds))?;
        Ok(Flusher {
            committed,
            thread,
            failure,
        })
    }

    /// Lets the flusher sync and acknowledge what it holds, and waits until it has.
    fn finish(self) {
        drop(self.committed);
        let _ = self.thread.join();
    }
}

/// What the writer thread is asked to do, in queue order.
#[derive(Debug)]
enum WriterJob {
    Append(Append),
    /// Finish everything queued before, close the connection, acknowledge and stop.
    Close(oneshot::Sender<()>),
}

/// How the writer opens the file: what the URL says besides sqlx's own options.
#[derive(Clone, Debug)]
struct WriterOptions {
    path: PathBuf,
    read_only: bool,
    synchronous: SqliteSynchronous,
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

    pub(super) async fn create_game(&self, g: &GameRecord) -> Result<(), StoreError> {
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_secs() as i64)
            .unwrap_or(0);
        sqlx::query(
            "INSERT INTO games (id, adversary, params, seed, max_steps, token_hash, player, status, result, created_at)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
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
            done: oneshot::channel().0,
        })
        .await
    }

    async fn append(&self, game_id: &str, rows: Vec<MoveRow>) -> Result<(), StoreError> {
        self.send(Append {
            game_id: game_id.to_string(),
            rows,
            probe_at: None,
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
        let rows =
            sqlx::query("SELECT seq, moves, applied FROM moves WHERE game_id = ? ORDER BY seq")
                .bind(id)
                .fetch_all(&self.pool)
                .await?;
        let moves = rows
            .iter()
            .map(|r| move_from_row(id, r))
            .collect::<Result<Vec<_>, StoreError>>()?;
        Ok(Some((game, moves)))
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

/// The writer's connection, set up as the pool's are (WAL, fsync as asked, foreign keys,
/// the same busy timeout), and the sync the flusher thread is to make if the writer leaves
/// syncing to it: with `synchronous=full` on a WAL file (`sync` stands in for the WAL's
/// `fdatasync` if given). Where the WAL file cannot be had, SQLite syncs inside each commit.
fn open_writer(
    o: &WriterOptions,
    sync: Option<SyncWal>,
) -> Result<(rusqlite::Connection, Option<SyncWal>), StoreError> {
    use rusqlite::OpenFlags;
    let access = if o.read_only {
        OpenFlags::SQLITE_OPEN_READ_ONLY
    } else {
        OpenFlags::SQLITE_OPEN_READ_WRITE
    };
    let flags = access | OpenFlags::SQLITE_OPEN_NO_MUTEX | OpenFlags::SQLITE_OPEN_URI;
    let conn = rusqlite::Connection::open_with_flags(&o.path, flags).map_err(write_error)?;
    conn.busy_timeout(BUSY_TIMEOUT).map_err(write_error)?;
    let mut pragmas = String::from("PRAGMA foreign_keys = ON;");
    if !o.read_only {
        // The pool set WAL already (it is a property of the file); said again in case.
        pragmas.push_str(" PRAGMA journal_mode = WAL;");
        // A checkpoint runs inside the commit that crosses the threshold and costs about the
        // same however many frames it folds in (the games' few distinct pages and one fsync of
        // the database file), while every append of that group waits for it: at SQLite's
        // default of 1000 frames it came every few dozen group commits and set the tail
        // latency. Ten times rarer, the WAL stays bounded (40 MB of 4 KiB pages) and is cut
        // back to `journal_size_limit` when it restarts.
        pragmas.push_str(&format!(
            " PRAGMA wal_autocheckpoint = {WAL_AUTOCHECKPOINT_FRAMES};\
             PRAGMA journal_size_limit = {WAL_SIZE_LIMIT_BYTES};"
        ));
    }
    conn.execute_batch(&pragmas).map_err(write_error)?;
    let wal_sync = if o.synchronous == SqliteSynchronous::Full && !o.read_only {
        sync.or_else(|| wal_fdatasync(&conn))
    } else {
        None
    };
    let synchronous = match o.synchronous {
        // The flusher thread syncs after the commit: the commit itself does not.
        SqliteSynchronous::Full if wal_sync.is_some() => "NORMAL",
        SqliteSynchronous::Off => "OFF",
        SqliteSynchronous::Normal => "NORMAL",
        SqliteSynchronous::Full => "FULL",
        SqliteSynchronous::Extra => "EXTRA",
    };
    conn.execute_batch(&format!("PRAGMA synchronous = {synchronous};"))
        .map_err(write_error)?;
    Ok((conn, wal_sync))
}

/// `fdatasync` of the connection's WAL file, if the database is in WAL mode and the file is
/// there to open (the pool's connections keep it, so it lives as long as the store). Syncing
/// through another descriptor of the file is enough: the kernel flushes the file, not the
/// descriptor's writes.
fn wal_fdatasync(conn: &rusqlite::Connection) -> Option<SyncWal> {
    let mode: String = conn
        .query_row("PRAGMA journal_mode", [], |row| row.get(0))
        .ok()?;
    let path = conn.path().filter(|p| !p.is_empty())?;
    if !mode.eq_ignore_ascii_case("wal") {
        return None;
    }
    match std::fs::File::open(format!("{path}-wal")) {
        Ok(wal) => Some(Box::new(move || wal.sync_data())),
        Err(e) => {
            tracing::warn!(error = %e, "no WAL file to sync beside {path}: SQLite syncs each commit");
            None
        }
    }
}

/// The writer's prepared statements, made once for the connection's lifetime.
struct Statements<'c> {
    begin: rusqlite::Statement<'c>,
    commit: rusqlite::Statement<'c>,
    rollback: rusqlite::Statement<'c>,
    insert: rusqlite::Statement<'c>,
    end_game: rusqlite::Statement<'c>,
    probe: rusqlite::Statement<'c>,
    savepoint: rusqlite::Statement<'c>,
    release: rusqlite::Statement<'c>,
    rollback_to: rusqlite::Statement<'c>,
}

impl<'c> Statements<'c> {
    fn prepare(conn: &'c rusqlite::Connection) -> rusqlite::Result<Statements<'c>> {
        Ok(Statements {
            // IMMEDIATE: take the write lock at the start, so the transaction never has to
            // upgrade a read lock (which can fail at once instead of waiting).
            begin: conn.prepare("BEGIN IMMEDIATE")?,
            commit: conn.prepare("COMMIT")?,
            rollback: conn.prepare("ROLLBACK")?,
            insert: conn.prepare(
                "INSERT INTO moves (game_id, seq, moves, applied) VALUES (?1, ?2, ?3, ?4)",
            )?,
            end_game: conn.prepare("UPDATE games SET status = ?1, result = ?2 WHERE id = ?3")?,
            probe: conn.prepare(
                "INSERT INTO health (instance, checked_at) VALUES (?1, ?2)
                 ON CONFLICT (instance) DO UPDATE SET checked_at = excluded.checked_at",
            )?,
            savepoint: conn.prepare("SAVEPOINT ending")?,
            release: conn.prepare("RELEASE ending")?,
            rollback_to: conn.prepare("ROLLBACK TO ending")?,
        })
    }
}

/// The writer thread: takes every append queued so far (at most [`MAX_GROUP`]), commits them
/// in one transaction, answers each (or has the flusher answer them once synced), and
/// repeats. Appends that arrive during a commit wait for the next one, so the group grows with
/// the load and costs nothing extra when idle.
fn write_appends(
    conn: rusqlite::Connection,
    queue: mpsc::Receiver<WriterJob>,
    mut flusher: Option<Flusher>,
    group_moves: prometheus_client::metrics::histogram::Histogram,
) {
    let mut statements = match Statements::prepare(&conn) {
        Ok(s) => Some(s),
        Err(e) => {
            tracing::warn!(error = %e, "the move writer could not prepare its statements");
            None
        }
    };
    let mut group = Vec::with_capacity(MAX_GROUP);
    let mut close = None;
    while let Ok(job) = queue.recv() {
        let mut next = Some(job);
        while let Some(job) = next.take() {
            match job {
                WriterJob::Append(a) => group.push(a),
                WriterJob::Close(ack) => {
                    close = Some(ack);
                    break;
                }
            }
            if group.len() < MAX_GROUP {
                next = queue.try_recv().ok();
            }
        }
        if !group.is_empty() {
            let failure = flusher.as_ref().and_then(|f| f.failure.get());
            match (failure, statements.as_mut()) {
                // After a failed sync nothing more is committed.
                (Some(why), _) => fail_all(group.drain(..), why),
                (None, None) => fail_all(group.drain(..), "the writer has no prepared statements"),
                (None, Some(s)) => {
                    let committed = commit_group(&conn, s, &mut group);
                    let moves: usize = committed.iter().map(|a| a.rows.len()).sum();
                    if moves > 0 {
                        group_moves.observe(moves as f64);
                    }
                    match &flusher {
                        Some(f) => {
                            if let Err(mpsc::SendError(lost)) = f.committed.send(committed) {
                                fail_all(lost.into_iter(), "the flusher thread stopped");
                            }
                        }
                        None => acknowledge(committed),
                    }
                }
            }
        }
        if let Some(ack) = close.take() {
            if let Some(f) = flusher.take() {
                f.finish();
            }
            drop(statements);
            drop(conn);
            let _ = ack.send(());
            return;
        }
    }
}

/// Commits `group` in one transaction and returns the committed appends, unanswered; answers
/// the failed ones. A failing append fails alone: SQLite undoes a failed statement by itself,
/// and an append that also ends its game runs in a savepoint, so its move is undone too if the
/// ending fails. Only an error that ends the whole transaction (the disk, not one row) fails
/// the group.
fn commit_group(
    conn: &rusqlite::Connection,
    s: &mut Statements<'_>,
    group: &mut Vec<Append>,
) -> Vec<Append> {
    if let Err(e) = s.begin.execute([]) {
        fail_all(group.drain(..), &e.to_string());
        return Vec::new();
    }
    let mut written = Vec::with_capacity(group.len());
    let mut appends = group.drain(..);
    while let Some(append) = appends.next() {
        match write_one(s, &append) {
            Ok(()) => written.push(append),
            Err(e) => {
                let message = e.to_string();
                let _ = append.done.send(Err(write_error(e)));
                if conn.is_autocommit() {
                    // SQLite rolled the whole transaction back: nothing of this group stays.
                    let why = format!("the transaction was rolled back: {message}");
                    fail_all(written.into_iter().chain(appends), &why);
                    return Vec::new();
                }
            }
        }
    }
    match s.commit.execute([]) {
        Ok(_) => written,
        Err(e) => {
            if !conn.is_autocommit() {
                let _ = s.rollback.execute([]);
            }
            fail_all(written.into_iter(), &e.to_string());
            Vec::new()
        }
    }
}

/// The flusher thread: takes every committed group queued so far, syncs the WAL once for all
/// of them, then acknowledges them, and repeats. Groups committed during a sync wait for the
/// next one, since that sync may not have covered their frames.
fn flush_commits(
    mut sync: SyncWal,
    committed: mpsc::Receiver<Vec<Append>>,
    failure: &OnceLock<String>,
    sync_seconds: prometheus_client::metrics::histogram::Histogram,
) {
    while let Ok(mut appends) = committed.recv() {
        while let Ok(more) = committed.try_recv() {
            appends.extend(more);
        }
        let started = std::time::Instant::now();
        let synced = if failure.get().is_none() {
            let synced = sync();
            sync_seconds.observe(started.elapsed().as_secs_f64());
            synced
        } else {
            Ok(())
        };
        if let Err(e) = synced {
            tracing::error!(error = %e, "fsync of the SQLite WAL failed: the store takes no more moves");
            let _ = failure.set(format!(
                "the disk did not confirm the commit (fsync of the WAL: {e}); the store takes \
                 no more moves until the server restarts"
            ));
        }
        match failure.get() {
            Some(why) => fail_all(appends.into_iter(), why),
            None => acknowledge(appends),
        }
    }
}

/// Answers every append: stored.
fn acknowledge(appends: Vec<Append>) {
    for append in appends {
        let _ = append.done.send(Ok(()));
    }
}

/// One append's statements: a single move on its own (SQLite undoes a failed statement by
/// itself); several moves, or a move that ends its game, in a savepoint, so that all of them
/// are undone if one fails.
fn write_one(s: &mut Statements<'_>, a: &Append) -> rusqlite::Result<()> {
    let insert = |s: &mut Statements<'_>, row: &MoveRow| {
        s.insert.execute(rusqlite::params![
            a.game_id,
            row.seq,
            row.moves,
            row.applied
        ])
    };
    if let Some(at) = a.probe_at {
        s.probe.execute(rusqlite::params![a.game_id, at])?;
        return Ok(());
    }
    if let [row] = &a.rows[..]
        && row.ending.is_none()
    {
        insert(s, row)?;
        return Ok(());
    }
    s.savepoint.execute([])?;
    let written = a.rows.iter().try_for_each(|row| {
        insert(s, row)?;
        if let Some((status, result)) = &row.ending {
            s.end_game
                .execute(rusqlite::params![status, result, a.game_id])?;
        }
        Ok(())
    });
    match written {
        Ok(()) => {
            s.release.execute([])?;
            Ok(())
        }
        Err(e) => {
            let _ = s.rollback_to.execute([]);
            let _ = s.release.execute([]);
            Err(e)
        }
    }
}

/// Answers every append with the failure of their group.
fn fail_all(appends: impl Iterator<Item = Append>, why: &str) {
    for append in appends {
        let _ = append
            .done
            .send(Err(StoreError::Database(sqlx::Error::Database(Box::new(
                WriteError {
                    message: format!("the group commit failed: {why}"),
                    extended_code: None,
                },
            )))));
    }
}

/// A failure of the writer's connection as a database error, like the ones sqlx reports, so
/// that callers see constraint violations the same whichever connection wrote.
fn write_error(e: rusqlite::Error) -> StoreError {
    let extended_code = match &e {
        rusqlite::Error::SqliteFailure(f, _) => Some(f.extended_code),
        _ => None,
    };
    StoreError::Database(sqlx::Error::Database(Box::new(WriteError {
        message: e.to_string(),
        extended_code,
    })))
}

/// An error of the move writer's SQLite connection.
#[derive(Debug)]
struct WriteError {
    message: String,
    /// SQLite's extended result code, when SQLite gave one.
    extended_code: Option<std::ffi::c_int>,
}

impl std::fmt::Display for WriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for WriteError {}

impl sqlx::error::DatabaseError for WriteError {
    fn message(&self) -> &str {
        &self.message
    }

    fn code(&self) -> Option<Cow<'_, str>> {
        self.extended_code.map(|c| Cow::Owned(c.to_string()))
    }

    fn as_error(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        self
    }

    fn as_error_mut(&mut self) -> &mut (dyn std::error::Error + Send + Sync + 'static) {
        self
    }

    fn into_error(self: Box<Self>) -> Box<dyn std::error::Error + Send + Sync + 'static> {
        self
    }

    fn kind(&self) -> sqlx::error::ErrorKind {
        use rusqlite::ffi;
        use sqlx::error::ErrorKind;
        match self.extended_code {
            Some(ffi::SQLITE_CONSTRAINT_PRIMARYKEY | ffi::SQLITE_CONSTRAINT_UNIQUE) => {
                ErrorKind::UniqueViolation
            }
            Some(ffi::SQLITE_CONSTRAINT_FOREIGNKEY) => ErrorKind::ForeignKeyViolation,
            Some(ffi::SQLITE_CONSTRAINT_NOTNULL) => ErrorKind::NotNullViolation,
            Some(ffi::SQLITE_CONSTRAINT_CHECK) => ErrorKind::CheckViolation,
            _ => ErrorKind::Other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::game::engine::GameStatus;
    use serde_json::json;

    fn record(id: &str) -> GameRecord {
        GameRecord {
            id: id.into(),
            adversary: "grid/corridor-2@1".into(),
            params: json!({"q": 4}),
            seed: 1,
            max_steps: None,
            token_hash: [7; 32],
            player: None,
            status: GameStatus::Running,
            result: None,
        }
    }

    fn moves(seq: u64) -> MoveRecord {
        MoveRecord {
            seq,
            moves: json!("E"),
            applied: 1,
        }
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn concurrent_appends_share_commits_and_a_bad_one_fails_alone() {
        let dir = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}?mode=rwc", dir.path().join("g.db").display());
        let store = SqliteStore::open(&url).await.unwrap();
        let games: Vec<String> = (0..40).map(|i| format!("game{i}")).collect();
        for id in &games {
            store.create_game(&record(id)).await.unwrap();
        }
        for id in &games {
            store.append_move(id, &moves(0), None).await.unwrap();
        }
        // All at once, so that they queue behind each other's commits: seq 1 for every game,
        // plus a second seq 1 for game0 (a primary-key clash) and a move of a game that does
        // not exist (a foreign-key failure).
        let mut tasks = Vec::new();
        for (i, id) in games.iter().enumerate() {
            let (store, id) = (store.clone(), id.clone());
            let ending = (i == 5).then(|| Ending {
                status: GameStatus::Finished,
                result: json!({"ratio": "1"}),
            });
            tasks.push(tokio::spawn(async move {
                store.append_move(&id, &moves(1), ending.as_ref()).await
            }));
        }
        let clash = {
            let store = store.clone();
            tokio::spawn(async move { store.append_move("game0", &moves(1), None).await })
        };
        let orphan = {
            let store = store.clone();
            tokio::spawn(async move { store.append_move("nobody", &moves(0), None).await })
        };
        let results: Vec<bool> = futures_join(tasks).await;
        let clash_ok = clash.await.unwrap().is_ok();
        assert!(
            orphan.await.unwrap().is_err(),
            "a move of no game is refused"
        );
        // Exactly one of the two seq-1 appends of game0 committed; every other game's did.
        assert_eq!(
            results.iter().filter(|ok| !**ok).count() + usize::from(!clash_ok),
            1
        );
        assert!(results[1..].iter().all(|ok| *ok));
        for (i, id) in games.iter().enumerate() {
            let (game, stored) = store.load_game(id).await.unwrap().unwrap();
            assert_eq!(stored.iter().map(|m| m.seq).collect::<Vec<_>>(), vec![0, 1]);
            let expected = if i == 5 {
                GameStatus::Finished
            } else {
                GameStatus::Running
            };
            assert_eq!(game.status, expected, "{id}");
        }
        assert!(store.load_game("nobody").await.unwrap().is_none());
        store.close().await;
        let after = store.append_move("game1", &moves(2), None).await;
        assert!(
            after.is_err(),
            "appends after close are refused, not lost silently"
        );
    }

    async fn futures_join(
        tasks: Vec<tokio::task::JoinHandle<Result<(), StoreError>>>,
    ) -> Vec<bool> {
        let mut out = Vec::new();
        for t in tasks {
            out.push(t.await.unwrap().is_ok());
        }
        out
    }

    /// A store whose WAL sync is `sync`, in a fresh directory, with games `game0..game{n}`.
    async fn store_syncing_with(sync: SyncWal, n: usize) -> (tempfile::TempDir, SqliteStore) {
        let dir = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}?mode=rwc", dir.path().join("g.db").display());
        let store = SqliteStore::open_with(&url, Some(sync)).await.unwrap();
        for i in 0..n {
            store
                .create_game(&record(&format!("game{i}")))
                .await
                .unwrap();
        }
        (dir, store)
    }

    #[test]
    fn a_full_store_on_a_file_commits_at_normal_and_leaves_the_sync_to_the_flusher() {
        let dir = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}?mode=rwc", dir.path().join("g.db").display());
        let runtime = tokio::runtime::Runtime::new().unwrap();
        let store = runtime.block_on(SqliteStore::open(&url)).unwrap();
        // The writer found the WAL file: it commits at NORMAL and its flusher syncs the WAL.
        let conn = rusqlite::Connection::open(dir.path().join("g.db")).unwrap();
        let mode: String = conn
            .query_row("PRAGMA journal_mode", [], |r| r.get(0))
            .unwrap();
        assert_eq!(mode, "wal");
        let options = WriterOptions {
            path: dir.path().join("g.db"),
            read_only: false,
            synchronous: SqliteSynchronous::Full,
        };
        let (writer, sync) = open_writer(&options, None).unwrap();
        let level: i64 = writer
            .query_row("PRAGMA synchronous", [], |r| r.get(0))
            .unwrap();
        assert_eq!(
            level, 1,
            "NORMAL: the commit leaves the sync to the flusher"
        );
        assert!(sync.is_some(), "the WAL file is there to sync");
        let asked_normal = WriterOptions {
            synchronous: SqliteSynchronous::Normal,
            ..options
        };
        let (_, sync) = open_writer(&asked_normal, None).unwrap();
        assert!(sync.is_none(), "normal asks for no sync at all");
        runtime.block_on(store.close());
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn an_append_is_acknowledged_only_after_the_wal_sync_that_follows_its_commit() {
        let (release, held) = mpsc::channel::<()>();
        let syncs = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let counted = Arc::clone(&syncs);
        let sync: SyncWal = Box::new(move || {
            // Each sync waits for the test's word.
            held.recv().map_err(std::io::Error::other)?;
            counted.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            Ok(())
        });
        let (_dir, store) = store_syncing_with(sync, 3).await;
        let pending: Vec<_> = (0..3)
            .map(|i| {
                let store = store.clone();
                tokio::spawn(async move {
                    store
                        .append_move(&format!("game{i}"), &moves(0), None)
                        .await
                })
            })
            .collect();
        // Committed, so readers see the moves, but not acknowledged: no sync has been made.
        for i in 0..3 {
            let id = format!("game{i}");
            for _ in 0..200 {
                if !store.load_game(&id).await.unwrap().unwrap().1.is_empty() {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
            assert_eq!(
                store.load_game(&id).await.unwrap().unwrap().1.len(),
                1,
                "{id}"
            );
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
        assert!(
            pending.iter().all(|p| !p.is_finished()),
            "acknowledged before the sync"
        );
        assert_eq!(syncs.load(std::sync::atomic::Ordering::SeqCst), 0);
        // Enough words for every sync the three groups can take; each append then completes.
        for _ in 0..3 {
            release.send(()).unwrap();
        }
        for p in pending {
            p.await.unwrap().unwrap();
        }
        let made = syncs.load(std::sync::atomic::Ordering::SeqCst);
        assert!((1..=3).contains(&made), "{made} syncs for three appends");
        drop(release);
        store.close().await;
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_failed_wal_sync_fails_its_appends_and_the_store_commits_nothing_after_it() {
        let sync: SyncWal = Box::new(|| Err(std::io::Error::other("the disk went away")));
        let (_dir, store) = store_syncing_with(sync, 2).await;
        let first = store
            .append_move("game0", &moves(0), None)
            .await
            .unwrap_err();
        assert!(first.to_string().contains("the disk went away"), "{first}");
        let later = store
            .append_move("game1", &moves(0), None)
            .await
            .unwrap_err();
        assert!(later.to_string().contains("no more moves"), "{later}");
        // The first was committed before its sync failed; the later one never was.
        assert_eq!(store.load_game("game0").await.unwrap().unwrap().1.len(), 1);
        assert!(
            store
                .load_game("game1")
                .await
                .unwrap()
                .unwrap()
                .1
                .is_empty()
        );
        store.close().await;
    }

    #[test]
    fn the_synchronous_parameter_is_ours_and_the_rest_goes_to_sqlx() {
        let (url, s) = split_synchronous("sqlite://a.db?mode=rwc&synchronous=off").unwrap();
        assert_eq!(url, "sqlite://a.db?mode=rwc");
        assert!(matches!(s, SqliteSynchronous::Off));
        let (url, s) = split_synchronous("sqlite://a.db?synchronous=NORMAL").unwrap();
        assert_eq!(url, "sqlite://a.db");
        assert!(matches!(s, SqliteSynchronous::Normal));
        let (url, s) = split_synchronous("sqlite://a.db?mode=rwc").unwrap();
        assert_eq!(url, "sqlite://a.db?mode=rwc");
        assert!(matches!(s, SqliteSynchronous::Full));
        let err = split_synchronous("sqlite://a.db?synchronous=sometimes").unwrap_err();
        assert!(err.to_string().contains("full"), "{err}");
    }
}
