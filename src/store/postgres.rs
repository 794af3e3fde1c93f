//! The PostgreSQL backend: a server several instances of lowerbound can share.
//!
//! The tables are those of the SQLite backend (`migrations/postgres`); JSON is kept as the text
//! serde_json wrote and u64 counters as the bits of an i64, so both backends give back exactly
//! what they were given. Every session runs with `synchronous_commit = on` whatever the
//! server's default, so a commit has reached the server's disk when it returns.

use super::{Ending, GameRecord, MoveRecord, StoreError, game_from_row, move_from_row};
use sqlx::PgPool;
use sqlx::postgres::{PgConnectOptions, PgPoolOptions};
use std::str::FromStr;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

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
];

/// Games in a PostgreSQL database.
#[derive(Clone, Debug)]
pub struct PostgresStore {
    pub(super) pool: PgPool,
}

impl PostgresStore {
    /// Connects to `url` (`postgres://USER:PASSWORD@HOST:PORT/DATABASE`, with the usual query
    /// parameters such as `sslmode` or `options=-c search_path=SCHEMA`) and migrates the
    /// database. Several servers may open the same database at once: the migrations take an
    /// advisory lock.
    pub async fn open(url: &str) -> Result<PostgresStore, StoreError> {
        let options = PgConnectOptions::from_str(url)?
            // Acknowledged moves must survive a crash of the database machine: never let a
            // server-wide `synchronous_commit = off` apply to this store.
            .options([("synchronous_commit", "on")]);
        let pool = PgPoolOptions::new()
            .max_connections(8)
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(options)
            .await?;
        super::migrator(MIGRATIONS).run(&pool).await?;
        Ok(PostgresStore { pool })
    }

    pub(super) async fn create_game(&self, g: &GameRecord) -> Result<(), StoreError> {
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_secs() as i64)
            .unwrap_or(0);
        sqlx::query(
            "INSERT INTO games (id, adversary, params, seed, max_steps, token_hash, player, status, result, created_at)
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10)",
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

    pub(super) async fn append_move(
        &self,
        game_id: &str,
        mv: &MoveRecord,
        ending: Option<&Ending>,
    ) -> Result<(), StoreError> {
        let mut tx = self.pool.begin().await?;
        sqlx::query("INSERT INTO moves (game_id, seq, moves, applied) VALUES ($1, $2, $3, $4)")
            .bind(game_id)
            .bind(mv.seq as i64)
            .bind(mv.moves.to_string())
            .bind(mv.applied as i64)
            .execute(&mut *tx)
            .await?;
        if let Some(end) = ending {
            sqlx::query("UPDATE games SET status = $1, result = $2 WHERE id = $3")
                .bind(end.status.as_str())
                .bind(end.result.to_string())
                .bind(game_id)
                .execute(&mut *tx)
                .await?;
        }
        tx.commit().await?;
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

    pub(super) async fn close(&self) {
        self.pool.close().await;
    }
}
