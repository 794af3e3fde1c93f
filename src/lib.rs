//! lowerbound: online exploration and search strategies against the lower-bound adversaries of
//! competitive analysis, scored exactly, with certificates anyone can check.
//!
//! [`game`] is the pure logic (deterministic, no I/O), the `lowerbound-game` crate, with its
//! reference [`strategy`]s; [`live`], [`store`] and [`http`] serve it; [`app`] and [`run`] are
//! the seams tests and the binary start a server through.

// One unsafe call in the whole crate, allowed where it is: the bridge's `killpg`.
#![deny(unsafe_code)]

/// The games: the `lowerbound-game` crate, pure (no runtime, network or database in its tree).
pub use lowerbound_game as game;
/// The reference strategies, from the `lowerbound-game` crate.
pub use lowerbound_game::strategy;

pub mod certify;
pub mod cli;
pub mod house;
pub mod http;
pub mod hunts;
pub mod live;
pub mod metrics;
pub mod render;
pub mod store;
pub mod tournament;

use std::future::Future;
use std::sync::Arc;
use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

pub use http::limits::Limits;

/// How to run a server.
#[derive(Clone, Debug)]
pub struct Config {
    /// The database URL: `sqlite://lowerbound.db?mode=rwc` or `postgres://HOST/DATABASE`.
    pub database_url: String,
    /// What one client may do (rates, running games, timeouts).
    pub limits: Limits,
    /// A switch that makes store writes fail on demand (tests only; `None` in production).
    pub store_faults: Option<store::FaultSwitch>,
    /// Serve `/metrics` on this address instead of the API's (`serve --metrics-listen`).
    pub metrics_listen: Option<std::net::SocketAddr>,
    /// Proxies whose `Forwarded` / `X-Forwarded-For` headers say who the client is
    /// (`serve --trusted-proxy`); a connection from anywhere else is its own client.
    pub trusted_proxies: Vec<ipnet::IpNet>,
}

impl Config {
    /// A server on `database_url` with the default limits.
    pub fn new(database_url: impl Into<String>) -> Config {
        Config {
            database_url: database_url.into(),
            limits: Limits::default(),
            store_faults: None,
            metrics_listen: None,
            trusted_proxies: Vec::new(),
        }
    }
}

/// The application router over an opened store.
pub fn app(state: http::AppState) -> axum::Router {
    http::router(state)
}

/// Serves the API on `listener` until `shutdown` completes, then closes open WebSockets with
/// a Close frame, waits for them, and closes the store.
pub async fn run(
    config: Config,
    listener: TcpListener,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), RunError> {
    run_with_ready(config, listener, shutdown, || {}).await
}

/// [`run`], calling `ready` once the store is open and connections are being accepted.
pub async fn run_with_ready(
    config: Config,
    listener: TcpListener,
    shutdown: impl Future<Output = ()> + Send + 'static,
    ready: impl FnOnce(),
) -> Result<(), RunError> {
    let store = store::Store::open(&config.database_url).await?;
    let live = Arc::new(
        live::LiveGames::new(store.clone())
            .with_games_per_client(config.limits.live_games_per_client)
            .with_faults(config.store_faults.clone())
            .with_opt_proofs(
                config.limits.opt_proofs_at_once,
                config.limits.opt_proof_wait,
            ),
    );
    {
        let live = live.clone();
        tokio::spawn(async move { live.resume_proofs().await });
    }
    let shutdown_token = CancellationToken::new();
    let tournaments = tournament::Tournaments::new(
        live.clone(),
        shutdown_token.clone(),
        config.limits.tournament_games_at_once,
    );
    tournaments.resume_all().await?;
    let house = house::HouseGames::new(live.clone(), shutdown_token.clone());
    house.resume_all().await;
    let hunts = hunts::Hunts::new(
        live.clone(),
        house.clone(),
        shutdown_token.clone(),
        config.limits.hunts_at_once,
    );
    hunts.resume_all().await;
    let expiry = config.limits.game_idle_timeout.map(|timeout| {
        tokio::spawn(live::expire_idle_games(
            live.clone(),
            timeout,
            shutdown_token.clone(),
        ))
    });
    let state = http::AppState {
        house: house.clone(),
        hunts: hunts.clone(),
        live,
        shutdown: shutdown_token,
        sockets: TaskTracker::new(),
        tournaments: tournaments.clone(),
        limits: config.limits,
        metrics_on_main: config.metrics_listen.is_none(),
    };
    let cancel = state.shutdown.clone();
    let sockets = state.sockets.clone();
    let metrics_server = match config.metrics_listen {
        Some(addr) => {
            let listener = TcpListener::bind(addr).await.map_err(|e| {
                RunError::Io(std::io::Error::new(
                    e.kind(),
                    format!("cannot listen on {addr} for the metrics: {e}"),
                ))
            })?;
            let router = http::ops::metrics_router(state.clone());
            let stop = cancel.clone();
            Some(tokio::spawn(async move {
                axum::serve(listener, router)
                    .with_graceful_shutdown(async move { stop.cancelled().await })
                    .await
            }))
        }
        None => None,
    };
    let router = app(state);
    ready();
    let clients = http::serve::ClientAddresses::new(config.trusted_proxies);
    http::serve::serve(listener, router, &config.limits, clients, async move {
        shutdown.await;
        cancel.cancel();
    })
    .await
    .map_err(RunError::Io)?;
    if let Some(server) = metrics_server {
        let _ = server.await;
    }
    sockets.close();
    sockets.wait().await;
    tournaments.close().await;
    hunts.close().await;
    house.close().await;
    if let Some(expiry) = expiry {
        let _ = expiry.await;
    }
    store.close().await;
    Ok(())
}

/// Runs `step` every `period`, as a task of `tasks`, until `shutdown` is cancelled: the loop
/// with which the house games, the tournaments and the hunts each look for work another
/// instance left (a stale lease) or a peer started.
pub(crate) fn every<F, Fut>(
    tasks: &TaskTracker,
    shutdown: CancellationToken,
    period: std::time::Duration,
    mut step: F,
) where
    F: FnMut() -> Fut + Send + 'static,
    Fut: Future<Output = ()> + Send,
{
    tasks.spawn(async move {
        loop {
            tokio::select! {
                () = shutdown.cancelled() => break,
                () = tokio::time::sleep(period) => {}
            }
            step().await;
        }
    });
}

/// Why the server could not run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The store could not be opened.
    #[error(transparent)]
    Store(#[from] store::StoreError),
    /// The listener failed.
    #[error("serving failed: {0}")]
    Io(std::io::Error),
}

/// The OpenAPI document as pretty JSON, as `api/openapi.json` holds it.
pub fn openapi_json() -> String {
    let mut text =
        serde_json::to_string_pretty(&http::openapi()).expect("the OpenAPI document serialises");
    text.push('\n');
    text
}

/// A server on a free loopback port with a temporary SQLite file, for `smoke` runs and tests.
#[derive(Debug)]
pub struct TemporaryServer {
    /// `http://127.0.0.1:PORT`.
    pub url: String,
    stop: tokio::sync::oneshot::Sender<()>,
    task: tokio::task::JoinHandle<Result<(), RunError>>,
    _dir: tempfile::TempDir,
}

impl TemporaryServer {
    /// Starts it and waits until it accepts connections.
    pub async fn start() -> Result<TemporaryServer, RunError> {
        let dir = tempfile::tempdir().map_err(RunError::Io)?;
        // The file is deleted with the server, so waiting for fsync would protect nothing.
        let config = Config::new(format!(
            "sqlite://{}?mode=rwc&synchronous=off",
            dir.path().join("smoke.db").display()
        ));
        let listener = TcpListener::bind("127.0.0.1:0")
            .await
            .map_err(RunError::Io)?;
        let url = format!("http://{}", listener.local_addr().map_err(RunError::Io)?);
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let (ready_tx, ready_rx) = tokio::sync::oneshot::channel::<()>();
        let task = tokio::spawn(run_with_ready(
            config,
            listener,
            async move {
                let _ = stopped.await;
            },
            move || {
                let _ = ready_tx.send(());
            },
        ));
        if ready_rx.await.is_err() {
            // The server ended before it was ready: report why.
            return Err(match task.await {
                Ok(Err(e)) => e,
                _ => RunError::Io(std::io::Error::other("the server stopped while starting")),
            });
        }
        Ok(TemporaryServer {
            url,
            stop,
            task,
            _dir: dir,
        })
    }

    /// Stops it gracefully.
    pub async fn stop(self) {
        let _ = self.stop.send(());
        let _ = self.task.await;
    }
}
