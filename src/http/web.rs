//! The browser page at `/`: static HTML, CSS and JavaScript embedded in the binary, speaking
//! only the public API. Nothing is loaded from the network.
//!
//! The page names its script and style sheet with a hash of their bytes (`?v=...`), so those
//! may be cached for good; the page itself is revalidated every time (`ETag`, `no-cache`).

use super::AppState;
use axum::Router;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use sha2::{Digest, Sha256};
use std::sync::OnceLock;

const INDEX_HTML: &str = include_str!("../../web/index.html");
const APP_JS: &str = include_str!("../../web/app.js");
const STYLE_CSS: &str = include_str!("../../web/style.css");

/// One embedded file with what the response needs.
struct Asset {
    body: String,
    content_type: &'static str,
    cache_control: &'static str,
    etag: String,
}

impl Asset {
    fn new(body: String, content_type: &'static str, cache_control: &'static str) -> Asset {
        let etag = format!("\"{}\"", version(&body));
        Asset {
            body,
            content_type,
            cache_control,
            etag,
        }
    }

    /// The file, or `304 Not Modified` when the browser already holds this version.
    fn respond(&'static self, request: &HeaderMap) -> Response {
        let fresh = request
            .get(header::IF_NONE_MATCH)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|tags| tags.split(',').any(|t| t.trim() == self.etag));
        let headers = [
            (
                header::CONTENT_TYPE,
                HeaderValue::from_static(self.content_type),
            ),
            (
                header::CACHE_CONTROL,
                HeaderValue::from_static(self.cache_control),
            ),
            (
                header::ETAG,
                HeaderValue::from_str(&self.etag).unwrap_or(HeaderValue::from_static("\"\"")),
            ),
            (
                header::X_CONTENT_TYPE_OPTIONS,
                HeaderValue::from_static("nosniff"),
            ),
        ];
        if fresh {
            (StatusCode::NOT_MODIFIED, headers).into_response()
        } else {
            (headers, self.body.as_str()).into_response()
        }
    }
}

/// The first 16 hex digits of the SHA-256 of `body`: a name for this version of a file.
fn version(body: &str) -> String {
    hex::encode(&Sha256::digest(body.as_bytes())[..8])
}

/// Assets whose URL carries their version never change under that URL.
const IMMUTABLE: &str = "public, max-age=31536000, immutable";

struct Assets {
    index: Asset,
    script: Asset,
    style: Asset,
}

fn assets() -> &'static Assets {
    static ASSETS: OnceLock<Assets> = OnceLock::new();
    ASSETS.get_or_init(|| {
        let index = INDEX_HTML
            .replace(
                "/assets/app.js",
                &format!("/assets/app.js?v={}", version(APP_JS)),
            )
            .replace(
                "/assets/style.css",
                &format!("/assets/style.css?v={}", version(STYLE_CSS)),
            );
        Assets {
            index: Asset::new(index, "text/html; charset=utf-8", "no-cache"),
            script: Asset::new(
                APP_JS.to_string(),
                "text/javascript; charset=utf-8",
                IMMUTABLE,
            ),
            style: Asset::new(STYLE_CSS.to_string(), "text/css; charset=utf-8", IMMUTABLE),
        }
    })
}

/// `/`, `/assets/app.js` and `/assets/style.css`. Every other path keeps the API's
/// problem+json 404.
pub fn router() -> Router<AppState> {
    Router::new()
        .route(
            "/",
            get(|h: HeaderMap| async move { assets().index.respond(&h) }),
        )
        .route(
            "/assets/app.js",
            get(|h: HeaderMap| async move { assets().script.respond(&h) }),
        )
        .route(
            "/assets/style.css",
            get(|h: HeaderMap| async move { assets().style.respond(&h) }),
        )
}
