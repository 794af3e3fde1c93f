//! The JSON body extractor: every way a body can be wrong becomes our problem format.

use super::problem::ApiError;
use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{StatusCode, header};
use serde::de::DeserializeOwned;

/// A JSON object request body of type `T`; a bad body is answered with a problem that says
/// why.
#[derive(Debug, Clone, Copy, Default)]
pub struct AppJson<T>(pub T);

fn is_json_content_type(req: &Request) -> bool {
    let Some(ctype) = req
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
    else {
        return false;
    };
    let mime = ctype
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    mime == "application/json" || (mime.starts_with("application/") && mime.ends_with("+json"))
}

impl<S, T> FromRequest<S> for AppJson<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        if !is_json_content_type(&req) {
            return Err(ApiError::UnsupportedMediaType(
                "the body must be JSON, sent with Content-Type: application/json".into(),
            ));
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| {
            if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::PayloadTooLarge(format!(
                    "the body is larger than the server accepts ({} bytes at most)",
                    super::MAX_BODY_BYTES
                ))
            } else {
                ApiError::Validation(format!("the body could not be read: {rejection}"))
            }
        })?;
        // serde reads a struct from an array too (`[0, "E"]`); the protocol's bodies are
        // objects, so anything else is refused before it can be misread.
        if bytes.iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
            return Err(ApiError::Validation(
                "the body must be a JSON object".into(),
            ));
        }
        serde_json::from_slice(&bytes).map(AppJson).map_err(|e| {
            if e.is_syntax() || e.is_eof() {
                ApiError::Validation(format!("the body is not valid JSON: {e}"))
            } else {
                ApiError::Validation(format!("the JSON does not have the expected shape: {e}"))
            }
        })
    }
}

/// A path segment: axum's `Path`, its refusals (a segment that is not UTF-8, say) answered
/// as a `validation_failed` problem instead of plain text.
pub struct AppPath<T>(pub T);

impl<S, T> axum::extract::FromRequestParts<S> for AppPath<T>
where
    T: DeserializeOwned + Send,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        state: &S,
    ) -> Result<Self, Self::Rejection> {
        axum::extract::Path::<T>::from_request_parts(parts, state)
            .await
            .map(|p| AppPath(p.0))
            .map_err(|rejection| {
                ApiError::Validation(format!("the path is not usable: {}", rejection.body_text()))
            })
    }
}

/// A query string: axum's `Query`, its refusals answered as a `validation_failed` problem.
pub struct AppQuery<T>(pub T);

impl<S, T> axum::extract::FromRequestParts<S> for AppQuery<T>
where
    T: DeserializeOwned + Send,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        state: &S,
    ) -> Result<Self, Self::Rejection> {
        axum::extract::Query::<T>::from_request_parts(parts, state)
            .await
            .map(|q| AppQuery(q.0))
            .map_err(|rejection| {
                ApiError::Validation(format!(
                    "the query string is not usable: {}",
                    rejection.body_text()
                ))
            })
    }
}
