//! RFC 9457 problem details: every error the API returns, with its status and stable code.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde_json::{Map, Value, json};

/// An API error. Each variant names its status and `code`; the detail says what was wrong and
/// what would be accepted. A 5xx never carries internal detail: that goes to the log.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// 400 `validation_failed`: the request is malformed or a value is out of range.
    #[error("{0}")]
    Validation(String),
    /// 401 `unauthorized`: a move without the game's token.
    #[error("{0}")]
    Unauthorized(String),
    /// 404 `game_not_found`.
    #[error("there is no game {0:?}")]
    GameNotFound(String),
    /// 404 `adversary_not_found`.
    #[error("{0}")]
    AdversaryNotFound(String),
    /// 404 `tournament_not_found`.
    #[error("there is no tournament {0:?}")]
    TournamentNotFound(String),
    /// 404: no hunt has this id.
    #[error("there is no hunt {0:?}")]
    HuntNotFound(String),
    /// 404 `not_found`: no such route.
    #[error("there is no resource at {0}; the API lives under /v1 (see /v1/openapi.json)")]
    RouteNotFound(String),
    /// 405 `method_not_allowed`.
    #[error("this method is not allowed on this resource")]
    MethodNotAllowed,
    /// 409 `seq_mismatch`, with `expected_seq`.
    #[error("{detail}")]
    SeqMismatch {
        /// A sentence for people.
        detail: String,
        /// The seq the game expects next.
        expected_seq: u64,
    },
    /// 409 `game_running`: the result is not ready.
    #[error("the game is still running: its result exists once it has ended")]
    GameRunning,
    /// 410 `game_finished`: a move after the end.
    #[error("{0}")]
    GameFinished(String),
    /// 413 `payload_too_large`.
    #[error("{0}")]
    PayloadTooLarge(String),
    /// 415 `unsupported_media_type`.
    #[error("{0}")]
    UnsupportedMediaType(String),
    /// 422 `illegal_move`, with `applied`, `index`, `reason`, `seq`, `observation`.
    #[error("{detail}")]
    IllegalMove {
        /// A sentence for people.
        detail: String,
        /// The extension members: how far the request got.
        fields: Box<crate::live::IllegalMoveFields>,
    },
    /// 408 `request_timeout`: the request did not arrive in time.
    #[error("{0}")]
    RequestTimeout(String),
    /// 429 `rate_limited`, with `Retry-After`: too many requests or messages; nothing was
    /// applied.
    #[error("{detail}")]
    RateLimited {
        /// A sentence for people.
        detail: String,
        /// Seconds to wait before the next try.
        retry_after: u64,
    },
    /// 429 `too_many_games`, with `Retry-After`: this client has as many running games as it
    /// may have; end one first.
    #[error("{0}")]
    TooManyGames(String),
    /// 429: as many hunts as the server runs at once are running.
    #[error("{0}")]
    TooManyHunts(String),
    /// 503 `store_unavailable`, with `Retry-After`: nothing was applied.
    #[error("the store cannot write right now, so nothing was applied; retry the same request")]
    StoreUnavailable,
    /// 503 `game_contended`, with `Retry-After`: other server instances kept storing
    /// requests of this game while this one judged the request; nothing was applied.
    #[error("{0}")]
    GameContended(String),
    /// 503 `not_ready`, with `Retry-After`: the server cannot take moves now (the store does
    /// not take writes, or the server is shutting down).
    #[error("{0}")]
    NotReady(String),
    /// 500 `internal`: a bug. Its detail is logged, never shown.
    #[error("internal error")]
    Internal(String),
}

/// The stable code of a problem response, put in its extensions so that the metrics layer
/// can count problems by code without reading the body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProblemCode(pub &'static str);

impl ApiError {
    /// The HTTP status.
    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::Validation(_) => StatusCode::BAD_REQUEST,
            ApiError::Unauthorized(_) => StatusCode::UNAUTHORIZED,
            ApiError::GameNotFound(_)
            | ApiError::AdversaryNotFound(_)
            | ApiError::TournamentNotFound(_)
            | ApiError::HuntNotFound(_)
            | ApiError::RouteNotFound(_) => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::SeqMismatch { .. } | ApiError::GameRunning => StatusCode::CONFLICT,
            ApiError::GameFinished(_) => StatusCode::GONE,
            ApiError::PayloadTooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::IllegalMove { .. } => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::RequestTimeout(_) => StatusCode::REQUEST_TIMEOUT,
            ApiError::RateLimited { .. }
            | ApiError::TooManyGames(_)
            | ApiError::TooManyHunts(_) => StatusCode::TOO_MANY_REQUESTS,
            ApiError::StoreUnavailable | ApiError::GameContended(_) | ApiError::NotReady(_) => {
                StatusCode::SERVICE_UNAVAILABLE
            }
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// The stable `code`.
    pub fn code(&self) -> &'static str {
        match self {
            ApiError::Validation(_) => "validation_failed",
            ApiError::Unauthorized(_) => "unauthorized",
            ApiError::GameNotFound(_) => "game_not_found",
            ApiError::AdversaryNotFound(_) => "adversary_not_found",
            ApiError::TournamentNotFound(_) => "tournament_not_found",
            ApiError::HuntNotFound(_) => "hunt_not_found",
            ApiError::RouteNotFound(_) => "not_found",
            ApiError::MethodNotAllowed => "method_not_allowed",
            ApiError::SeqMismatch { .. } => "seq_mismatch",
            ApiError::GameRunning => "game_running",
            ApiError::GameFinished(_) => "game_finished",
            ApiError::PayloadTooLarge(_) => "payload_too_large",
            ApiError::UnsupportedMediaType(_) => "unsupported_media_type",
            ApiError::IllegalMove { .. } => "illegal_move",
            ApiError::RequestTimeout(_) => "request_timeout",
            ApiError::RateLimited { .. } => "rate_limited",
            ApiError::TooManyGames(_) => "too_many_games",
            ApiError::TooManyHunts(_) => "too_many_hunts",
            ApiError::StoreUnavailable => "store_unavailable",
            ApiError::GameContended(_) => "game_contended",
            ApiError::NotReady(_) => "not_ready",
            ApiError::Internal(_) => "internal",
        }
    }

    fn title(&self) -> &'static str {
        match self {
            ApiError::Validation(_) => "The request is not valid",
            ApiError::Unauthorized(_) => "A token is required",
            ApiError::GameNotFound(_) => "No such game",
            ApiError::AdversaryNotFound(_) => "No such adversary",
            ApiError::TournamentNotFound(_) => "No such tournament",
            ApiError::HuntNotFound(_) => "No such hunt",
            ApiError::RouteNotFound(_) => "No such resource",
            ApiError::MethodNotAllowed => "Method not allowed",
            ApiError::SeqMismatch { .. } => "Wrong request number",
            ApiError::GameRunning => "The game is still running",
            ApiError::GameFinished(_) => "The game has ended",
            ApiError::PayloadTooLarge(_) => "The request is too large",
            ApiError::UnsupportedMediaType(_) => "Unsupported media type",
            ApiError::IllegalMove { .. } => "Illegal move",
            ApiError::RequestTimeout(_) => "The request took too long",
            ApiError::RateLimited { .. } => "Too many requests",
            ApiError::TooManyGames(_) => "Too many running games",
            ApiError::TooManyHunts(_) => "Too many running hunts",
            ApiError::StoreUnavailable => "The store is unavailable",
            ApiError::GameContended(_) => "The game is being moved elsewhere",
            ApiError::NotReady(_) => "Not ready",
            ApiError::Internal(_) => "Internal error",
        }
    }

    /// Seconds a client should wait before retrying, where the problem says so.
    pub fn retry_after(&self) -> Option<u64> {
        match self {
            ApiError::StoreUnavailable | ApiError::GameContended(_) | ApiError::NotReady(_) => {
                Some(1)
            }
            ApiError::RateLimited { retry_after, .. } => Some(*retry_after),
            // A running game ends only when its client plays it out: a minute is a guess,
            // not a promise.
            ApiError::TooManyGames(_) => Some(60),
            // A hunt takes at most 300 s.
            ApiError::TooManyHunts(_) => Some(30),
            _ => None,
        }
    }

    /// The problem document as JSON (also sent in WebSocket error frames).
    pub fn to_problem(&self) -> Value {
        let mut body = Map::new();
        body.insert(
            "type".into(),
            json!(format!("urn:lowerbound:problem:{}", self.code())),
        );
        body.insert("title".into(), json!(self.title()));
        body.insert("status".into(), json!(self.status().as_u16()));
        body.insert("detail".into(), json!(self.to_string()));
        body.insert("code".into(), json!(self.code()));
        match self {
            ApiError::SeqMismatch { expected_seq, .. } => {
                body.insert("expected_seq".into(), json!(expected_seq));
            }
            ApiError::RateLimited { retry_after, .. } => {
                body.insert("retry_after".into(), json!(retry_after));
            }
            ApiError::IllegalMove { fields, .. } => {
                if let Ok(Value::Object(f)) = serde_json::to_value(fields) {
                    body.extend(f);
                }
            }
            _ => {}
        }
        Value::Object(body)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        if let ApiError::Internal(detail) = &self {
            tracing::error!(%detail, "internal error");
        }
        let status = self.status();
        let body = self.to_problem().to_string();
        let mut response = (status, body).into_response();
        let headers = response.headers_mut();
        headers.insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/problem+json"),
        );
        if let Some(seconds) = self.retry_after() {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(seconds));
        }
        response.extensions_mut().insert(ProblemCode(self.code()));
        response
    }
}

/// A refused move's problem.
impl From<crate::live::MoveError> for ApiError {
    fn from(e: crate::live::MoveError) -> ApiError {
        use crate::live::MoveError;
        match e {
            MoveError::NotFound(id) => ApiError::GameNotFound(id),
            e @ MoveError::Unauthorized => ApiError::Unauthorized(e.to_string()),
            e @ MoveError::Finished(_) => ApiError::GameFinished(e.to_string()),
            e @ MoveError::SeqMismatch { expected, .. } => ApiError::SeqMismatch {
                detail: e.to_string(),
                expected_seq: expected,
            },
            MoveError::Invalid(detail) => ApiError::Validation(detail),
            MoveError::Store(e) => ApiError::from(e),
        }
    }
}

/// A store failure's problem: a conflict between instances that outlasted every retry is
/// `game_contended`; anything else is `store_unavailable` (logged, its cause not shown).
impl From<crate::store::StoreError> for ApiError {
    fn from(e: crate::store::StoreError) -> ApiError {
        if let crate::store::StoreError::Conflict { game, .. } = &e {
            return ApiError::GameContended(format!(
                "other server instances stored requests of game {game} while this one judged \
                 yours, several times over; nothing of it was applied: retry the same request"
            ));
        }
        tracing::warn!(error = %e, "store failure");
        ApiError::StoreUnavailable
    }
}
