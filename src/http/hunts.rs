//! `/v1/hunts`: start a hunt for a bundled strategy's worst polygon, and follow it.

use super::AppState;
use super::json::{AppJson, AppPath};
use super::problem::ApiError;
use crate::hunts::{CreateHunt, HuntError, HuntView};
use axum::extract::State;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// The routes of this resource.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(create_hunt))
        .routes(routes!(get_hunt))
}

impl From<HuntError> for ApiError {
    fn from(e: HuntError) -> ApiError {
        match e {
            HuntError::Invalid(detail) => ApiError::Validation(detail),
            e @ HuntError::TooMany { .. } => ApiError::TooManyHunts(e.to_string()),
            HuntError::Store(e) => ApiError::from(e),
        }
    }
}

/// Start a hunt: the search, in the background, for the polygon on which a bundled
/// strategy does worst (steps over OPT, exact). At most 20 000 games and 300 s of search;
/// `--hunts-at-once` hunts (default 1) run at once over all the server's instances.
#[utoipa::path(post, path = "/v1/hunts", tag = "hunts", request_body = CreateHunt,
    security(()),
    responses(
        (status = 202, description = "The hunt, started: follow it at its Location", body = HuntView,
            headers(("Location" = String, description = "The hunt's URL, `/v1/hunts/{id}`"))),
        (status = 400, description = "validation_failed", content_type = "application/problem+json"),
        (status = 429, description = "too_many_hunts: as many hunts as the server runs at once are running", content_type = "application/problem+json"),
    ))]
async fn create_hunt(
    State(state): State<AppState>,
    extensions: axum::http::Extensions,
    AppJson(req): AppJson<CreateHunt>,
) -> Result<Response, ApiError> {
    let hunt = state
        .hunts
        .create(&req, super::limits::client_ip(&extensions))
        .await?;
    let location = format!("/v1/hunts/{}", hunt.id);
    let mut response = (StatusCode::ACCEPTED, axum::Json(hunt)).into_response();
    if let Ok(v) = HeaderValue::from_str(&location) {
        response.headers_mut().insert(header::LOCATION, v);
    }
    Ok(response)
}

/// A hunt: its progress and best polygon so far while it runs, and what it found (with the
/// game on this server that replays it) once it has ended.
#[utoipa::path(get, path = "/v1/hunts/{id}", tag = "hunts",
    params(("id" = String, Path, description = "The hunt id")),
    security(()),
    responses(
        (status = 200, description = "The hunt", body = HuntView),
        (status = 404, description = "hunt_not_found", content_type = "application/problem+json"),
    ))]
async fn get_hunt(
    State(state): State<AppState>,
    AppPath(id): AppPath<String>,
) -> Result<axum::Json<HuntView>, ApiError> {
    match state.hunts.get(&id).await {
        Ok(Some(hunt)) => Ok(axum::Json(hunt)),
        Ok(None) => Err(ApiError::HuntNotFound(id)),
        Err(e) => Err(ApiError::from(e)),
    }
}
