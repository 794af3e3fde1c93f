//! The SQLite backend: one local file, WAL mode, full fsync on commit.
//!
//! Move appends go through one writer task that commits them in groups: every append waiting
//! while a commit is on its way to disk joins the next transaction, so one fsync makes many
//! games' moves durable at once. Each append still returns only after its own transaction
//! committed, and a failing append fails alone (its savepoint is rolled back).

use super::{Ending, GameRecord, MoveRecord, StoreError, game_from_row, move_from_row};
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteConnection, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous,
};
use sqlx::{ConnectOptions, Connection, SqlitePool};
use std::str::FromStr;
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};
use tokio::sync::{mpsc, oneshot};

/// The most appends one group commit holds (a bound on one transaction's size; under load
/// the queue is drained in groups of at most this many).
const MAX_GROUP: usize = 1024;

/// Games in an SQLite file.
#[derive(Clone, Debug)]
pub struct SqliteStore {
    pub(super) pool: SqlitePool,
    /// The queue of the writer task that group-commits move appends.
    appends: mpsc::UnboundedSender<WriterJob>,
}

/// A move append waiting for its group commit.
#[derive(Debug)]
struct Append {
    game_id: String,
    seq: i64,
    moves: String,
    applied: i64,
    ending: Option<(&'static str, String)>,
    done: oneshot::Sender<Result<(), StoreError>>,
}

/// What the writer task is asked to do, in queue order.
#[derive(Debug)]
enum WriterJob {
    Append(Append),
    /// Finish everything queued before, close the connection, acknowledge and stop.
    Close(oneshot::Sender<()>),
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
        let (url, synchronous) = split_synchronous(url)?;
        let options = SqliteConnectOptions::from_str(&url)?
            .journal_mode(SqliteJournalMode::Wal)
            // FULL: a commit is on disk before it returns, so an acknowledged move survives a
            // crash of the machine, not only of the process.
            .synchronous(synchronous)
            .busy_timeout(Duration::from_secs(5))
            .foreign_keys(true);
        let pool = SqlitePoolOptions::new()
            .max_connections(4)
            .connect_with(options.clone())
            .await?;
        sqlx::migrate!("./migrations/sqlite").run(&pool).await?;
        let writer = options.connect().await?;
        let (appends, queue) = mpsc::unbounded_channel();
        tokio::spawn(write_appends(writer, queue));
        Ok(SqliteStore { pool, appends })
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
        let (done, committed) = oneshot::channel();
        let job = WriterJob::Append(Append {
            game_id: game_id.to_string(),
            seq: mv.seq as i64,
            moves: mv.moves.to_string(),
            applied: mv.applied as i64,
            ending: ending.map(|e| (e.status.as_str(), e.result.to_string())),
            done,
        });
        if self.appends.send(job).is_err() {
            return Err(StoreError::Unsupported("the store is closed"));
        }
        committed
            .await
            .unwrap_or(Err(StoreError::Unsupported("the store's writer stopped")))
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
    }
}

/// The writer task: takes every append queued so far (at most [`MAX_GROUP`]), commits them in
/// one transaction, answers each, and repeats. Appends that arrive during a commit wait for
/// the next one, so the group grows with the load and costs nothing extra when idle.
async fn write_appends(mut conn: SqliteConnection, mut queue: mpsc::UnboundedReceiver<WriterJob>) {
    let mut group = Vec::with_capacity(MAX_GROUP);
    let mut close = None;
    while let Some(job) = queue.recv().await {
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
            commit_group(&mut conn, &mut group).await;
        }
        if let Some(ack) = close.take() {
            queue.close();
            let _ = conn.close().await;
            let _ = ack.send(());
            return;
        }
    }
}

/// Commits `group` in one transaction and answers every append. The moves go in as one
/// multi-row `INSERT` (each statement is a round trip to SQLite's worker thread, which is
/// what a group costs, not the rows); should that fail, each append is retried in its own
/// savepoint, so a bad append gets its own error and the rest of the group still commits.
async fn commit_group(conn: &mut SqliteConnection, group: &mut Vec<Append>) {
    let mut tx = match conn.begin().await {
        Ok(tx) => tx,
        Err(e) => return fail_all(group.drain(..), e),
    };
    let written: Vec<Append> = match write_all(&mut tx, group).await {
        Ok(()) => std::mem::take(group),
        Err(_) => {
            // Undo the partial group, then isolate the failing appends one by one.
            if let Err(e) = tx.rollback().await {
                return fail_all(group.drain(..), e);
            }
            tx = match conn.begin().await {
                Ok(tx) => tx,
                Err(e) => return fail_all(group.drain(..), e),
            };
            let mut written = Vec::with_capacity(group.len());
            for append in group.drain(..) {
                match write_one(&mut tx, &append).await {
                    Ok(()) => written.push(append),
                    Err(e) => {
                        let _ = append.done.send(Err(e));
                    }
                }
            }
            written
        }
    };
    match tx.commit().await {
        Ok(()) => {
            for append in written {
                let _ = append.done.send(Ok(()));
            }
        }
        Err(e) => fail_all(written.into_iter(), e),
    }
}

/// Every append of the group: one `INSERT` of all moves, then each ending's `UPDATE`.
async fn write_all(conn: &mut SqliteConnection, group: &[Append]) -> Result<(), sqlx::Error> {
    let mut insert = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
        "INSERT INTO moves (game_id, seq, moves, applied) ",
    );
    insert.push_values(group, |mut row, a| {
        row.push_bind(&a.game_id)
            .push_bind(a.seq)
            .push_bind(&a.moves)
            .push_bind(a.applied);
    });
    insert.build().execute(&mut *conn).await?;
    for a in group {
        if let Some((status, result)) = &a.ending {
            sqlx::query("UPDATE games SET status = ?, result = ? WHERE id = ?")
                .bind(*status)
                .bind(result)
                .bind(&a.game_id)
                .execute(&mut *conn)
                .await?;
        }
    }
    Ok(())
}

/// One append's statements inside a savepoint, rolled back on failure so the group goes on.
async fn write_one(conn: &mut SqliteConnection, a: &Append) -> Result<(), StoreError> {
    let mut savepoint = conn.begin().await?;
    sqlx::query("INSERT INTO moves (game_id, seq, moves, applied) VALUES (?, ?, ?, ?)")
        .bind(&a.game_id)
        .bind(a.seq)
        .bind(&a.moves)
        .bind(a.applied)
        .execute(&mut *savepoint)
        .await?;
    if let Some((status, result)) = &a.ending {
        sqlx::query("UPDATE games SET status = ?, result = ? WHERE id = ?")
            .bind(*status)
            .bind(result)
            .bind(&a.game_id)
            .execute(&mut *savepoint)
            .await?;
    }
    savepoint.commit().await?;
    Ok(())
}

/// Answers every append with the one error that failed them all (shared: `sqlx::Error` is
/// not `Clone`).
fn fail_all(appends: impl Iterator<Item = Append>, error: sqlx::Error) {
    let error = Arc::new(error);
    for append in appends {
        let _ = append.done.send(Err(StoreError::Database(sqlx::Error::Io(
            std::io::Error::other(GroupCommitError(error.clone())),
        ))));
    }
}

/// The failure of a group commit, as each append of the group reports it.
#[derive(Debug)]
struct GroupCommitError(Arc<sqlx::Error>);

impl std::fmt::Display for GroupCommitError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the group commit failed: {}", self.0)
    }
}

impl std::error::Error for GroupCommitError {}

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
