//! The server's Prometheus metrics, served as OpenMetrics text at `GET /metrics` (or on the
//! address of `serve --metrics-listen`).
//!
//! Built on `prometheus-client`, the Prometheus project's own Rust client: each server has a
//! registry of its own, passed explicitly rather than held by a process-wide recorder, so the
//! servers a test process starts count apart, and every metric is a typed value (an atomic)
//! that the hot paths update without a lookup by name.
//!
//! Every name starts with `lowerbound_` and carries its unit. Label values come from closed
//! sets (route templates, methods, statuses, adversary ids of the registry, problem codes), so
//! no client can make the number of series grow.

use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{Histogram, exponential_buckets};
use prometheus_client::registry::Registry;

/// The labels of an HTTP request: the route as declared (`/v1/games/{id}/moves`, or
/// `unmatched`), the method, the status code.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct HttpLabels {
    /// The route template.
    pub route: String,
    /// The HTTP method (`GET`, `POST`, ..., `OTHER` for anything unusual).
    pub method: &'static str,
    /// The status code of the response.
    pub status: u16,
}

/// The adversary a game plays against.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct AdversaryLabels {
    /// The adversary id, e.g. `grid/corridor-2@1`.
    pub adversary: String,
}

/// How a game ended, and against which adversary.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct EndedLabels {
    /// The adversary id.
    pub adversary: String,
    /// `finished` or `truncated`.
    pub status: &'static str,
}

/// How a background proof of OPT ended.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct OutcomeLabels {
    /// `exact`, `gap` (the budget ran out), `failed`, or `refused`.
    pub outcome: &'static str,
}

/// A problem's stable code.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct ProblemLabels {
    /// The code, e.g. `illegal_move`.
    pub code: &'static str,
}

/// A histogram with these buckets.
fn histogram(start: f64, factor: f64, count: u16) -> Histogram {
    Histogram::new(exponential_buckets(start, factor, count))
}

/// The histogram of request latencies: 50 microseconds to about 26 seconds.
fn latency_histogram() -> Histogram {
    histogram(50e-6, 2.0, 20)
}

/// What the store measures about its writes: kept by the store itself (its writer may be a
/// thread of its own), registered with the server's other metrics.
#[derive(Clone, Debug)]
pub struct StoreMetrics {
    /// Move requests stored by one group commit.
    pub commit_group_moves: Histogram,
    /// How long making a group durable took: the WAL's sync on SQLite, the commit's round
    /// trip on PostgreSQL.
    pub sync_seconds: Histogram,
}

impl Default for StoreMetrics {
    fn default() -> StoreMetrics {
        StoreMetrics {
            commit_group_moves: histogram(1.0, 2.0, 14),
            sync_seconds: latency_histogram(),
        }
    }
}

/// Every metric of one server.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    /// HTTP requests answered.
    pub http_requests: Family<HttpLabels, Counter>,
    /// Their latency, from the request's arrival to its response's headers.
    pub http_duration: Family<HttpLabels, Histogram, fn() -> Histogram>,
    /// Games created.
    pub games_created: Family<AdversaryLabels, Counter>,
    /// Games ended, finished or truncated.
    pub games_ended: Family<EndedLabels, Counter>,
    /// Moves applied (single steps on the grid, commands on the line and the rays).
    pub moves_applied: Counter,
    /// Games held in memory: those being played on this instance.
    pub live_games: Gauge,
    /// Open WebSocket connections.
    pub websockets: Gauge,
    /// Tournament games this instance claimed to play.
    pub tournament_games_claimed: Counter,
    /// Problems answered (HTTP responses and WebSocket error frames), by code.
    pub problems: Family<ProblemLabels, Counter>,
    /// Cached games found behind the store (another instance had moved them on) and brought up
    /// to it: the requests they missed applied, or the game reloaded.
    pub stale_reloads: Counter,
    /// Proofs of OPT finished in the background, by outcome (`exact`, `gap`, `failed`), and
    /// those refused because as many were waiting as may.
    pub opt_proofs: Family<OutcomeLabels, Counter>,
    /// Stored results a background proof made better (OPT proven, or the gap narrowed).
    pub results_upgraded: Counter,
}

impl Metrics {
    /// The metrics of a server whose store measures `store`.
    pub fn new(store: &StoreMetrics) -> Metrics {
        let mut registry = Registry::with_prefix("lowerbound");
        let http_requests = Family::<HttpLabels, Counter>::default();
        registry.register(
            "http_requests",
            "HTTP requests answered, by route template, method and status",
            http_requests.clone(),
        );
        let http_duration =
            Family::<HttpLabels, Histogram, fn() -> Histogram>::new_with_constructor(
                latency_histogram,
            );
        // The unit is in the name rather than in UNIT metadata, which some OpenMetrics
        // parsers refuse on histograms.
        registry.register(
            "http_request_duration_seconds",
            "Time from a request's arrival to its response, by route template, method and status",
            http_duration.clone(),
        );
        let games_created = Family::<AdversaryLabels, Counter>::default();
        registry.register(
            "games_created",
            "Games created, by adversary",
            games_created.clone(),
        );
        let games_ended = Family::<EndedLabels, Counter>::default();
        registry.register(
            "games_ended",
            "Games ended, by adversary and status (finished, or truncated at the step limit)",
            games_ended.clone(),
        );
        let moves_applied = Counter::default();
        registry.register(
            "moves_applied",
            "Moves applied: grid steps, line and ray commands",
            moves_applied.clone(),
        );
        let live_games = Gauge::default();
        registry.register(
            "live_games",
            "Running games held in this instance's memory",
            live_games.clone(),
        );
        let websockets = Gauge::default();
        registry.register(
            "websocket_connections",
            "Open WebSocket connections",
            websockets.clone(),
        );
        registry.register(
            "store_commit_group_moves",
            "Move requests made durable by one group commit",
            store.commit_group_moves.clone(),
        );
        registry.register(
            "store_sync_duration_seconds",
            "Time to make one group commit durable (SQLite: the WAL sync; PostgreSQL: the commit)",
            store.sync_seconds.clone(),
        );
        let tournament_games_claimed = Counter::default();
        registry.register(
            "tournament_games_claimed",
            "Tournament games this instance claimed to play",
            tournament_games_claimed.clone(),
        );
        let problems = Family::<ProblemLabels, Counter>::default();
        registry.register(
            "problems",
            "Problems answered (HTTP and WebSocket), by code",
            problems.clone(),
        );
        let stale_reloads = Counter::default();
        registry.register(
            "stale_game_reloads",
            "Cached games found behind the shared store (another instance moved them on) and brought up to it",
            stale_reloads.clone(),
        );
        let opt_proofs = Family::<OutcomeLabels, Counter>::default();
        registry.register(
            "opt_proofs",
            "Proofs of OPT run after a game's end, by outcome (exact, gap, failed; refused: the queue was full)",
            opt_proofs.clone(),
        );
        let results_upgraded = Counter::default();
        registry.register(
            "results_upgraded",
            "Stored results a later proof of OPT made exact or narrowed",
            results_upgraded.clone(),
        );
        Metrics {
            stale_reloads,
            opt_proofs,
            results_upgraded,
            registry,
            http_requests,
            http_duration,
            games_created,
            games_ended,
            moves_applied,
            live_games,
            websockets,
            tournament_games_claimed,
            problems,
        }
    }

    /// Counts a problem answered with `code`.
    pub fn problem(&self, code: &'static str) {
        self.problems.get_or_create(&ProblemLabels { code }).inc();
    }

    /// Counts a game created against `adversary`.
    pub fn game_created(&self, adversary: &str) {
        self.games_created
            .get_or_create(&AdversaryLabels {
                adversary: adversary.to_string(),
            })
            .inc();
    }

    /// Counts a game that ended against `adversary` with `status` (`finished`, `truncated`).
    pub fn game_ended(&self, adversary: &str, status: &'static str) {
        self.games_ended
            .get_or_create(&EndedLabels {
                adversary: adversary.to_string(),
                status,
            })
            .inc();
    }

    /// The OpenMetrics text of every metric.
    pub fn encode(&self) -> String {
        let mut out = String::new();
        // Writing to a String cannot fail.
        let _ = prometheus_client::encoding::text::encode(&mut out, &self.registry);
        out
    }
}

/// The content type of [`Metrics::encode`]'s text.
pub const CONTENT_TYPE: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";
