//! Proofs of OPT that go on after a game's result is given.
//!
//! A grid result is scored against the best certificate found quickly (`offline::certify_opt`:
//! counting bounds, exact search of small polygons). When that leaves a gap, the branch and
//! cut on the tour's linear relaxation (`offline::certify_opt_with` within `offline::PROOF`)
//! usually closes it, in a fraction of a second at 100 cells but minutes at 1 000. So the
//! reply that ends a game waits for that proof only up to a configurable time; if it is not
//! done by then the result says `exact: false`, the proof goes on here, and when it ends the
//! stored result is replaced by the better one (`Store::update_result`, compared and set, so
//! that several instances proving one game agree). Replays, the result route and leaderboards
//! all read the stored result, so they take the new value from then on.
//!
//! Proofs are keyed by the polygon's drawing, so games on one map share one proof. A proof
//! starts only when a game has finished on its polygon (never for games that may not end:
//! work is spent only on results that exist). At most `at_once` proofs run, each on a thread
//! of its own (a proof cannot be interrupted half-way, and a thread outside the async runtime
//! lets the server shut down without waiting for it); at most [`PROOFS_QUEUED`] wait. A proof refused
//! because the queue is full, or lost when the server stops, leaves the result as it was
//! stored: correct, with its gap (at startup the newest such results are queued again,
//! [`LiveGames::resume_proofs`]).

use super::LiveGames;
use crate::game::grid::{Cell, GridResult, Polygon};
use crate::game::offline::{self, Certificate};
use crate::metrics::{Metrics, OutcomeLabels};
use crate::store::Store;
use serde_json::Value;
use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::watch;

/// How many polygons may wait for a proof of OPT at once. A proof asked for beyond it is
/// refused: the result keeps its gap.
pub const PROOFS_QUEUED: usize = 64;

/// How many polygons' proofs (done or not) are remembered; when more are, the finished ones
/// are forgotten (a map played again is then proven again).
const PROOFS_KEPT: usize = 256;

/// How many stored results without an exact OPT a starting server queues proofs for.
const RESUMED_AT_START: i64 = 32;

/// The background proofs of one server.
#[derive(Debug)]
pub(super) struct Proofs {
    state: Mutex<State>,
    /// Proofs running at once (0: none, every result keeps its quick certificate).
    at_once: usize,
    /// How long the reply that ends a game waits for its proof.
    wait: Duration,
    store: Store,
    metrics: Arc<Metrics>,
    /// While `true`, no new proof starts (tests hold the proofs to see a result before them).
    held: watch::Sender<bool>,
}

#[derive(Debug, Default)]
struct State {
    /// Keys of the polygons waiting for a proof, the next first.
    queue: VecDeque<String>,
    entries: HashMap<String, Entry>,
    /// Proofs running now.
    running: usize,
}

#[derive(Debug)]
struct Entry {
    /// The polygon, until its proof starts.
    polygon: Option<Polygon>,
    /// The certificate once proven (`None` until then).
    done: watch::Sender<Option<Arc<Certificate>>>,
    /// Stored results to replace once proven: game id and the result as stored.
    waiting: Vec<(String, Value)>,
}

/// What the wait for a proof came to.
#[derive(Debug)]
pub(super) enum Ticket {
    /// Proven in time: the certificate.
    Proven(Arc<Certificate>),
    /// Still being proven (or waiting to be): its key, to ask for the stored result to be
    /// replaced when it is.
    Pending(String),
    /// No proof will be made (proofs are off, or the queue is full).
    Refused,
}

/// The key of a polygon explored from the origin: its drawing.
fn key_of(polygon: &Polygon) -> String {
    polygon.drawing(Cell::ORIGIN).rows.join("\n")
}

impl Proofs {
    pub(super) fn new(
        store: Store,
        metrics: Arc<Metrics>,
        at_once: usize,
        wait: Duration,
    ) -> Proofs {
        Proofs {
            state: Mutex::new(State::default()),
            at_once,
            wait,
            store,
            metrics,
            held: watch::Sender::new(false),
        }
    }

    /// Holds every proof not yet started (`true`) or lets them go (`false`).
    #[cfg(test)]
    pub(super) fn hold(&self, held: bool) {
        self.held.send_replace(held);
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // Each change under the lock is a few field writes that cannot panic half-way.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Asks for OPT of `polygon` (explored from the origin; `key` is its [`key_of`]) to be
    /// proven: the receiver of its certificate, or `None` when no proof will be made. Must be
    /// called within the runtime (it may start a worker task).
    fn submit(
        self: &Arc<Self>,
        key: &str,
        polygon: Polygon,
    ) -> Option<watch::Receiver<Option<Arc<Certificate>>>> {
        if self.at_once == 0 {
            return None;
        }
        let mut state = self.lock();
        if let Some(entry) = state.entries.get(key) {
            return Some(entry.done.subscribe());
        }
        if state.queue.len() >= PROOFS_QUEUED {
            drop(state);
            self.metrics
                .opt_proofs
                .get_or_create(&OutcomeLabels { outcome: "refused" })
                .inc();
            return None;
        }
        if state.entries.len() >= PROOFS_KEPT {
            // Forget the proven ones nobody waits for; those queued or running stay.
            state
                .entries
                .retain(|_, e| e.done.borrow().is_none() || !e.waiting.is_empty());
        }
        let (done, receiver) = watch::channel(None);
        state.entries.insert(
            key.to_string(),
            Entry {
                polygon: Some(polygon),
                done,
                waiting: Vec::new(),
            },
        );
        state.queue.push_back(key.to_string());
        if state.running < self.at_once {
            state.running += 1;
            drop(state);
            let this = Arc::clone(self);
            tokio::spawn(async move { this.work().await });
        }
        Some(receiver)
    }

    /// Proves OPT of `polygon` if it can be done within the configured wait.
    pub(super) async fn within_wait(self: &Arc<Self>, polygon: Polygon) -> Ticket {
        let key = key_of(&polygon);
        let Some(mut receiver) = self.submit(&key, polygon) else {
            return Ticket::Refused;
        };
        let proven = tokio::time::timeout(self.wait, receiver.wait_for(Option::is_some)).await;
        match proven {
            Ok(Ok(certificate)) => Ticket::Proven(
                certificate
                    .clone()
                    .expect("wait_for returned a proven certificate"),
            ),
            // The proof failed (its sender is gone): nothing will come.
            Ok(Err(_)) => Ticket::Refused,
            Err(_) => Ticket::Pending(key),
        }
    }

    /// Replaces the stored result `stored` of game `game` once the proof `key` is done (at
    /// once if it is done already).
    pub(super) fn upgrade_when_proven(self: &Arc<Self>, key: &str, game: String, stored: Value) {
        let mut state = self.lock();
        let Some(entry) = state.entries.get_mut(key) else {
            // The proof failed meanwhile: the result keeps its gap.
            return;
        };
        let proven = entry.done.borrow().clone();
        match proven {
            Some(certificate) => {
                drop(state);
                let this = Arc::clone(self);
                tokio::spawn(async move { this.upgrade(&game, &stored, &certificate).await });
            }
            None => entry.waiting.push((game, stored)),
        }
    }

    /// A worker: proves the queued polygons one after another until the queue is empty.
    async fn work(self: Arc<Self>) {
        loop {
            // The sender lives as long as `self`, so this cannot fail.
            let _ = self.held.subscribe().wait_for(|held| !held).await;
            let next = {
                let mut state = self.lock();
                let next = state.queue.pop_front().and_then(|key| {
                    let polygon = state.entries.get_mut(&key)?.polygon.take()?;
                    Some((key, polygon))
                });
                if next.is_none() {
                    state.running -= 1;
                }
                next
            };
            let Some((key, polygon)) = next else {
                return;
            };
            let (send, proven) = tokio::sync::oneshot::channel();
            let cells = polygon.len();
            let spawned = std::thread::Builder::new()
                .name("opt-proof".into())
                .spawn(move || {
                    let _ = send.send(offline::certify_opt_with(
                        &polygon,
                        Cell::ORIGIN,
                        offline::PROOF,
                    ));
                });
            let certificate = match spawned {
                Ok(_) => match proven.await {
                    Ok(Ok(certificate)) => Some(certificate),
                    Ok(Err(e)) => {
                        tracing::warn!(cells, error = %e, "a proof of OPT failed");
                        None
                    }
                    Err(_) => {
                        tracing::warn!(cells, "a proof of OPT panicked");
                        None
                    }
                },
                Err(e) => {
                    tracing::warn!(cells, error = %e, "no thread for a proof of OPT");
                    None
                }
            };
            self.finish(&key, certificate).await;
        }
    }

    /// Publishes the outcome of proof `key` and replaces the results waiting for it.
    async fn finish(self: &Arc<Self>, key: &str, certificate: Option<Certificate>) {
        let outcome = match &certificate {
            Some(c) if c.exact => "exact",
            Some(_) => "gap",
            None => "failed",
        };
        self.metrics
            .opt_proofs
            .get_or_create(&OutcomeLabels { outcome })
            .inc();
        let waiting = {
            let mut state = self.lock();
            match certificate {
                Some(certificate) => {
                    let certificate = Arc::new(certificate);
                    let Some(entry) = state.entries.get_mut(key) else {
                        return;
                    };
                    entry.done.send_replace(Some(certificate.clone()));
                    std::mem::take(&mut entry.waiting)
                        .into_iter()
                        .map(|w| (w, certificate.clone()))
                        .collect::<Vec<_>>()
                }
                None => {
                    // Dropping the sender tells those waiting that nothing will come.
                    state.entries.remove(key);
                    Vec::new()
                }
            }
        };
        for ((game, stored), certificate) in waiting {
            self.upgrade(&game, &stored, &certificate).await;
        }
    }

    /// Replaces game `game`'s stored result `stored` by the one `certificate` gives, if it
    /// is better and the store still holds `stored`.
    async fn upgrade(&self, game: &str, stored: &Value, certificate: &Certificate) {
        let Some(better) = upgraded(stored, certificate) else {
            return;
        };
        match self.store.update_result(game, stored, &better).await {
            Ok(true) => {
                self.metrics.results_upgraded.inc();
                tracing::info!(
                    game,
                    opt = certificate.length,
                    exact = certificate.exact,
                    "result upgraded by a proof of OPT"
                );
            }
            Ok(false) => {}
            Err(e) => tracing::warn!(game, error = %e, "could not store a proven result"),
        }
    }
}

/// `stored` (a grid result) with `certificate` for its OPT, if that is an improvement: OPT
/// proven where it was not, or a tighter gap. `None` otherwise, and for other results.
pub(super) fn upgraded(stored: &Value, certificate: &Certificate) -> Option<Value> {
    let result: GridResult = serde_json::from_value(stored.clone()).ok()?;
    let better = certificate.length <= result.opt.length
        && certificate.lower_bound >= result.opt.lower_bound
        && (certificate.length, certificate.lower_bound)
            != (result.opt.length, result.opt.lower_bound);
    better.then(|| serde_json::to_value(result.with_opt(certificate)).expect("a result serialises"))
}

/// Whether `result` is a finished grid game's whose OPT is not proven: one a proof can make
/// exact.
pub(super) fn awaits_proof(result: &Value) -> bool {
    result["status"] == "finished" && result["opt"]["exact"] == Value::Bool(false)
}

impl LiveGames {
    /// Queues proofs of OPT for the newest stored results that lack one (those whose proof
    /// was refused or lost when a server stopped), so that they become exact in time. Each is
    /// replayed from the store to find its polygon.
    pub async fn resume_proofs(self: &Arc<Self>) {
        let unproven = match self.store.unproven_results(RESUMED_AT_START).await {
            Ok(unproven) => unproven,
            Err(e) => {
                tracing::warn!(error = %e, "could not look for results to prove");
                return;
            }
        };
        for (id, stored) in unproven {
            if !awaits_proof(&stored) {
                continue;
            }
            let polygon = match self.store.load_game(&id).await {
                Ok(Some((record, moves))) => super::replay(record, &moves)
                    .ok()
                    .and_then(|live| live.game.certified_polygon()),
                _ => None,
            };
            let Some(polygon) = polygon else {
                continue;
            };
            let key = key_of(&polygon);
            if self.proofs.submit(&key, polygon).is_some() {
                self.proofs.upgrade_when_proven(&key, id, stored);
            }
        }
    }
}
