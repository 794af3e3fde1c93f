//! The hunts (`POST /v1/hunts`): their specs, progress and results, and which instance runs
//! each. An instance renews a running hunt's `renewed_at` with every progress write; one whose
//! instance stopped goes stale and is claimed by another instance (or by the same one after a
//! restart), which runs it again from its spec.

use super::{Store, StoreError};
use sqlx::Row;

/// A stored hunt.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HuntRecord {
    /// The id.
    pub id: String,
    /// The request with its defaults filled, as JSON.
    pub spec: String,
    /// `running`, `finished`, `stopped` or `failed`.
    pub status: String,
    /// The progress, the best polygon so far and the result, as JSON.
    pub state: String,
    /// When it was created, unix seconds.
    pub created_at: i64,
}

impl Store {
    /// Records a new running hunt, run by `instance` from `now_ms` on.
    pub async fn create_hunt(
        &self,
        hunt: &HuntRecord,
        instance: &str,
        now_ms: i64,
        client: Option<&str>,
    ) -> Result<(), StoreError> {
        with_pool!(self, pool => {
            sqlx::query(
                "INSERT INTO hunts (id, spec, status, state, instance, renewed_at, created_at, client)
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8)",
            )
            .bind(&hunt.id)
            .bind(&hunt.spec)
            .bind(&hunt.status)
            .bind(&hunt.state)
            .bind(instance)
            .bind(now_ms)
            .bind(hunt.created_at)
            .bind(client)
            .execute(pool)
            .await?;
            Ok(())
        })
    }

    /// The hunt `id`, if there is one.
    pub async fn hunt(&self, id: &str) -> Result<Option<HuntRecord>, StoreError> {
        with_pool!(self, pool => {
            let row = sqlx::query(
                "SELECT id, spec, status, state, created_at FROM hunts WHERE id = $1",
            )
            .bind(id)
            .fetch_optional(pool)
            .await?;
            row.map(|r| {
                Ok(HuntRecord {
                    id: r.try_get(0)?,
                    spec: r.try_get(1)?,
                    status: r.try_get(2)?,
                    state: r.try_get(3)?,
                    created_at: r.try_get(4)?,
                })
            })
            .transpose()
        })
    }

    /// Writes a running hunt's `state` and `status` for `instance`, renewing its lease:
    /// `false` (nothing written) when the hunt is no longer this instance's or no longer
    /// running.
    pub async fn update_hunt(
        &self,
        id: &str,
        instance: &str,
        status: &str,
        state: &str,
        now_ms: i64,
    ) -> Result<bool, StoreError> {
        with_pool!(self, pool => {
            let done = sqlx::query(
                "UPDATE hunts SET status = $3, state = $4, renewed_at = $5
                  WHERE id = $1 AND instance = $2 AND status = 'running'",
            )
            .bind(id)
            .bind(instance)
            .bind(status)
            .bind(state)
            .bind(now_ms)
            .execute(pool)
            .await?;
            Ok(done.rows_affected() == 1)
        })
    }

    /// How many hunts are running, on every instance.
    pub async fn count_running_hunts(&self) -> Result<u64, StoreError> {
        with_pool!(self, pool => {
            let row = sqlx::query("SELECT COUNT(*) FROM hunts WHERE status = 'running'")
                .fetch_one(pool)
                .await?;
            Ok(row.try_get::<i64, _>(0)?.max(0) as u64)
        })
    }

    /// Claims the running hunts whose lease was renewed before `stale_before_ms` for
    /// `instance` at `now_ms`, one statement each (a hunt another instance claimed meanwhile
    /// is skipped): their ids and specs.
    pub async fn claim_stale_hunts(
        &self,
        instance: &str,
        now_ms: i64,
        stale_before_ms: i64,
    ) -> Result<Vec<(String, String)>, StoreError> {
        let stale: Vec<(String, String, i64)> = with_pool!(self, pool => {
            let rows = sqlx::query(
                "SELECT id, spec, renewed_at FROM hunts
                  WHERE status = 'running' AND renewed_at < $1 ORDER BY renewed_at LIMIT 16",
            )
            .bind(stale_before_ms)
            .fetch_all(pool)
            .await?;
            rows.iter()
                .map(|r| Ok((r.try_get(0)?, r.try_get(1)?, r.try_get(2)?)))
                .collect::<Result<_, StoreError>>()?
        });
        let mut claimed = Vec::new();
        for (id, spec, renewed_at) in stale {
            // Claimed only if nobody renewed or claimed it since it was read.
            let taken = with_pool!(self, pool => {
                sqlx::query(
                    "UPDATE hunts SET instance = $2, renewed_at = $3
                      WHERE id = $1 AND status = 'running' AND renewed_at = $4",
                )
                .bind(&id)
                .bind(instance)
                .bind(now_ms)
                .bind(renewed_at)
                .execute(pool)
                .await?
                .rows_affected()
            });
            if taken == 1 {
                claimed.push((id, spec));
            }
        }
        Ok(claimed)
    }
}
