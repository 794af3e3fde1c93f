//! The HTTP API v1: one router per resource, problem+json errors everywhere.

mod adversaries;
mod document;
mod games;
mod hunts;
pub mod json;
pub mod limits;
pub mod ops;
mod pictures;
pub mod problem;
pub mod serve;
mod tournaments;
pub mod web;
mod ws;

use crate::live::LiveGames;
use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::Uri;
use problem::ApiError;
use std::sync::Arc;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;
use tower_http::catch_panic::CatchPanicLayer;
use utoipa::OpenApi;
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa_axum::router::OpenApiRouter;
use utoipa_scalar::{Scalar, Servable};

pub use ws::MAX_WS_MESSAGE_BYTES;

fn panic_problem(panic: Box<dyn std::any::Any + Send + 'static>) -> axum::response::Response {
    use axum::response::IntoResponse;
    let detail = panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "a panic without a message".into());
    ApiError::Internal(detail).into_response()
}

/// The largest request body accepted, in bytes (an inline map of 512 x 512 cells fits).
pub const MAX_BODY_BYTES: usize = 512 * 1024;

/// What every handler shares.
#[derive(Clone, Debug)]
pub struct AppState {
    /// The live games and the store behind them.
    pub live: Arc<LiveGames>,
    /// Cancelled when the server shuts down; open WebSockets then close.
    pub shutdown: CancellationToken,
    /// The WebSocket tasks, so shutdown can wait for them.
    pub sockets: TaskTracker,
    /// The tournaments and their runners.
    pub tournaments: Arc<crate::tournament::Tournaments>,
    /// The games the server plays itself.
    pub house: Arc<crate::house::HouseGames>,
    /// The hunts for strategies' worst polygons.
    pub hunts: Arc<crate::hunts::Hunts>,
    /// What one client may do.
    pub limits: limits::Limits,
    /// Whether `/metrics` is served with the API (else on an address of its own).
    pub metrics_on_main: bool,
}

#[derive(OpenApi)]
#[openapi(
    info(title = "lowerbound", description = "Online exploration and search strategies against the lower-bound adversaries of competitive analysis, scored exactly with checkable certificates. The contract is spec/protocol.md."),
    modifiers(&BearerAuth),
    // The schemas no operation names by type: those written as JSON that others point to,
    // a replay's lines (its body is NDJSON text) and an illegal move's members (merged into
    // its problem by `document`).
    components(schemas(
        crate::game::line::Exact,
        crate::game::line::Side,
        crate::game::engine::GameResult,
        crate::game::engine::Observation,
        games::ReplayLine,
        crate::live::IllegalMoveFields,
        crate::live::IllegalReason,
    )),
    tags((name = "adversaries", description = "Discovery"), (name = "games", description = "Playing games"), (name = "tournaments", description = "Tournaments ranked by the worst certified ratio"), (name = "hunts", description = "The polygon on which a strategy does worst"))
)]
struct ApiDoc;

struct BearerAuth;

impl utoipa::Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(HttpBuilder::new().scheme(HttpAuthScheme::Bearer).build()),
        );
    }
}

fn api() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .merge(adversaries::router())
        .merge(games::router())
        .merge(ws::router())
        .merge(tournaments::router())
        .merge(hunts::router())
        .merge(pictures::router())
}

/// The OpenAPI document of the API: generated from the handlers, completed with what the
/// layers around them answer and the limits the server enforces (`document`).
pub fn openapi() -> serde_json::Value {
    let generated =
        serde_json::to_value(api().split_for_parts().1).expect("the generated document serialises");
    document::exact(generated)
}

/// The whole application: every route, the body limit and deadline, the per-address request
/// rate, problem+json for unknown routes.
pub fn router(state: AppState) -> Router {
    let rate_layer = limits::request_rate_layer(&state.limits, state.shutdown.clone());
    let body_timeout = state.limits.body_read_timeout;
    let metrics = state.live.metrics().clone();
    let ops = ops::router(state.clone(), state.metrics_on_main);
    let (router, _) = api().split_for_parts();
    let spec = openapi();
    let spec_json = serde_json::to_string_pretty(&spec).unwrap_or_default();
    router
        .route(
            "/v1/openapi.json",
            axum::routing::get(move || async move {
                (
                    [(axum::http::header::CONTENT_TYPE, "application/json")],
                    spec_json,
                )
            }),
        )
        .merge(Scalar::with_url("/v1/docs", spec))
        .merge(web::router())
        .fallback(|uri: Uri| async move { ApiError::RouteNotFound(uri.path().to_string()) })
        .method_not_allowed_fallback(|| async { ApiError::MethodNotAllowed })
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .layer(axum::middleware::from_fn(move |req, next| {
            limits::read_body_in_time(body_timeout, req, next)
        }))
        // The rate is checked first: a client over it costs no body read.
        .layer(tower::util::option_layer(rate_layer))
        // A bug must not drop the connection without an answer: a panic becomes a 500
        // problem (its detail logged, never shown) and the server goes on.
        .layer(CatchPanicLayer::custom(panic_problem))
        .with_state(state)
        // Probes come often and from one address: outside the rate limit and the body layers.
        .merge(ops)
        // Outermost, so that it measures every answer, the rate limit's refusals included.
        .layer(axum::middleware::from_fn_with_state(metrics, ops::observe))
}
