//! Which instance plays each house game (a game the server plays itself with a bundled
//! strategy). The instance playing one holds a lease on it in the `games` row and renews it;
//! a game whose lease went stale (its instance stopped) is claimed by another instance, or by
//! the same one after a restart, and continued from its stored moves.

use super::{Store, StoreError};
use serde_json::Value;
use sqlx::Row;

/// A house game an instance has just claimed: its id and its stored `house` document
/// (`{"strategy", "pace_ms"}`).
#[derive(Clone, Debug, PartialEq)]
pub struct HouseClaim {
    /// The game's id.
    pub game_id: String,
    /// The strategy and pace it is played with.
    pub house: Value,
}

/// A lease renewed at this time is never stale: the game is given up.
const ABANDONED: i64 = i64::MAX;

/// Claims up to `$4` running house games whose lease was renewed before `$3`, for instance
/// `$1` at `$2`. The games are picked once, in a materialised CTE: as `id IN (SELECT ...
/// LIMIT)`, PostgreSQL may run the subquery again while updating and claim more than `$4`.
/// The outer condition repeats the inner one so that, on PostgreSQL, a row another instance
/// claimed meanwhile is re-checked and skipped rather than claimed twice.
fn claim_sql(skip_locked: bool) -> String {
    let lock = if skip_locked {
        "FOR UPDATE SKIP LOCKED"
    } else {
        ""
    };
    format!(
        "WITH picked AS MATERIALIZED (
             SELECT id FROM games
              WHERE house IS NOT NULL AND status = 'running' AND house_renewed_at < $3
              ORDER BY house_renewed_at LIMIT $4 {lock})
         UPDATE games SET house_instance = $1, house_renewed_at = $2
          WHERE house IS NOT NULL AND status = 'running' AND house_renewed_at < $3
            AND id IN (SELECT id FROM picked)
         RETURNING id, house"
    )
}

impl Store {
    /// Records that game `id` is a house game played with `house` (its strategy and pace),
    /// by `instance` from `now_ms` on.
    pub async fn set_house(
        &self,
        id: &str,
        house: &Value,
        instance: &str,
        now_ms: i64,
    ) -> Result<(), StoreError> {
        with_pool!(self, pool => {
            sqlx::query(
                "UPDATE games SET house = $2, house_instance = $3, house_renewed_at = $4
                 WHERE id = $1",
            )
            .bind(id)
            .bind(house.to_string())
            .bind(instance)
            .bind(now_ms)
            .execute(pool)
            .await?;
            Ok(())
        })
    }

    /// Claims for `instance`, at `now_ms`, up to `limit` running house games whose lease was
    /// last renewed before `stale_before_ms`, the stalest first. Each game goes to one
    /// instance only, however many ask at once.
    pub async fn claim_house_games(
        &self,
        instance: &str,
        now_ms: i64,
        stale_before_ms: i64,
        limit: u32,
    ) -> Result<Vec<HouseClaim>, StoreError> {
        let skip_locked = matches!(self, Store::Postgres(_));
        with_pool!(self, pool => {
            // Asked first with a read, so that the usual answer (none) writes nothing: every
            // instance asks every second, and a read-only store can still start.
            let any: Option<String> = sqlx::query_scalar(
                "SELECT id FROM games
                  WHERE house IS NOT NULL AND status = 'running' AND house_renewed_at < $1
                  LIMIT 1",
            )
            .bind(stale_before_ms)
            .fetch_optional(pool)
            .await?;
            if any.is_none() {
                return Ok(Vec::new());
            }
            // Built from constants only.
            let rows = sqlx::query(sqlx::AssertSqlSafe(claim_sql(skip_locked)))
                .bind(instance)
                .bind(now_ms)
                .bind(stale_before_ms)
                .bind(i64::from(limit))
                .fetch_all(pool)
                .await?;
            rows.iter()
                .map(|r| {
                    let game_id: String = r.try_get("id")?;
                    let text: String = r.try_get("house")?;
                    let house = serde_json::from_str(&text).map_err(|e| {
                        StoreError::Corrupt(format!("game {game_id}: its house document: {e}"))
                    })?;
                    Ok(HouseClaim { game_id, house })
                })
                .collect()
        })
    }

    /// Renews `instance`'s lease on house game `id` at `now_ms`; `false` when the lease is
    /// no longer its own (it went stale and another instance took the game), and the player
    /// must stop.
    pub async fn renew_house(
        &self,
        id: &str,
        instance: &str,
        now_ms: i64,
    ) -> Result<bool, StoreError> {
        with_pool!(self, pool => {
            let n = sqlx::query(
                "UPDATE games SET house_renewed_at = $3
                 WHERE id = $1 AND house_instance = $2 AND house_renewed_at <> $4",
            )
            .bind(id)
            .bind(instance)
            .bind(now_ms)
            .bind(ABANDONED)
            .execute(pool)
            .await?
            .rows_affected();
            Ok(n > 0)
        })
    }

    /// Hands back every running house game `instance` plays (a server stopping), so that
    /// another instance takes them over at once instead of after their lease.
    pub async fn release_house_games(&self, instance: &str) -> Result<(), StoreError> {
        with_pool!(self, pool => {
            sqlx::query(
                "UPDATE games SET house_renewed_at = 0
                 WHERE house_instance = $1 AND status = 'running' AND house_renewed_at <> $2",
            )
            .bind(instance)
            .bind(ABANDONED)
            .execute(pool)
            .await?;
            Ok(())
        })
    }

    /// Gives house game `id` up, if `instance` holds it: no instance claims it again (its
    /// strategy cannot go on, and would fail the same way anywhere).
    pub async fn abandon_house(&self, id: &str, instance: &str) -> Result<(), StoreError> {
        with_pool!(self, pool => {
            sqlx::query(
                "UPDATE games SET house_renewed_at = $3 WHERE id = $1 AND house_instance = $2",
            )
            .bind(id)
            .bind(instance)
            .bind(ABANDONED)
            .execute(pool)
            .await?;
            Ok(())
        })
    }
}
