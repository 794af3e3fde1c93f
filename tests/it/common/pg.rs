//! A PostgreSQL schema of its own for each test, on the server `LOWERBOUND_TEST_POSTGRES_URL`
//! names, so tests run in parallel without seeing each other's games.

use sqlx::{AssertSqlSafe, Connection, PgConnection};
use std::future::Future;

/// The variable naming the test server, e.g. `postgres://USER:PASSWORD@127.0.0.1:5432/DB`.
pub const URL_VAR: &str = "LOWERBOUND_TEST_POSTGRES_URL";

/// The test server's URL. Without one a test prints a SKIP line and gets `None`, except in CI
/// (`CI=true`), where a missing server is a failure: CI must not skip these silently.
pub fn server_url(test: &str) -> Option<String> {
    match std::env::var(URL_VAR) {
        Ok(url) if !url.is_empty() => Some(url),
        _ if std::env::var("CI").as_deref() == Ok("true") => panic!(
            "{test}: {URL_VAR} is unset but CI=true; CI must run the PostgreSQL tests \
             (.ci/run starts a server and sets it)"
        ),
        _ => {
            eprintln!("SKIP {test}: no PostgreSQL server; set {URL_VAR} to run it");
            None
        }
    }
}

/// `base` with `search_path` set to `schema` for every connection made from it.
fn url_with_search_path(base: &str, schema: &str) -> String {
    let sep = if base.contains('?') { '&' } else { '?' };
    format!("{base}{sep}options=-c%20search_path%3D{schema}")
}

/// Runs `body` with the URL of a fresh, empty schema, then drops the schema, also when `body`
/// panics (the panic is passed on). Prints a SKIP line and returns when there is no server.
pub async fn with_schema<F, Fut>(test: &str, body: F)
where
    F: FnOnce(String) -> Fut,
    Fut: Future<Output = ()> + Send + 'static,
{
    let Some(base) = server_url(test) else {
        return;
    };
    let schema = format!("lb_test_{}", uuid::Uuid::new_v4().simple());
    let mut admin = PgConnection::connect(&base)
        .await
        .unwrap_or_else(|e| panic!("{test}: cannot connect to {URL_VAR}: {e}"));
    // The name is ours, letters, digits and `_`: safe to splice into the statement.
    sqlx::raw_sql(AssertSqlSafe(format!("CREATE SCHEMA {schema}")))
        .execute(&mut admin)
        .await
        .unwrap_or_else(|e| panic!("{test}: cannot create a schema: {e}"));
    let outcome = tokio::spawn(body(url_with_search_path(&base, &schema))).await;
    sqlx::raw_sql(AssertSqlSafe(format!("DROP SCHEMA {schema} CASCADE")))
        .execute(&mut admin)
        .await
        .unwrap_or_else(|e| panic!("{test}: cannot drop schema {schema}: {e}"));
    admin.close().await.ok();
    if let Err(e) = outcome {
        match e.try_into_panic() {
            Ok(panic) => std::panic::resume_unwind(panic),
            Err(e) => panic!("{test}: {e}"),
        }
    }
}
