//! What the server allows one client: request rate, live games, WebSocket message rate, and
//! how long it may take to send a request. Every limit answers with a problem, never a 5xx.

use super::problem::ApiError;
use axum::body::{Body, Bytes, HttpBody};
use axum::extract::{ConnectInfo, Request};
use axum::http::Extensions;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::time::Duration;
use tower_governor::GovernorError;
use tower_governor::governor::GovernorConfigBuilder;
use tower_governor::key_extractor::KeyExtractor;

/// The limits a server enforces: per client, and on the tournament games it plays itself. A
/// count or rate of `0` switches that limit off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// HTTP requests per second one IP address may send, on average.
    pub requests_per_second: u32,
    /// How many requests one IP address may send at once before the rate applies.
    pub request_burst: u32,
    /// Running games one IP address may have created and not yet ended.
    pub live_games_per_client: usize,
    /// WebSocket messages per second one socket may send, on average.
    pub ws_messages_per_second: u32,
    /// How many WebSocket messages may come at once before the rate applies.
    pub ws_message_burst: u32,
    /// The time a client has to send a request's headers (and to start the next request on
    /// a kept-alive connection).
    pub header_read_timeout: Duration,
    /// The time a client has to send a request's whole body.
    pub body_read_timeout: Duration,
    /// A WebSocket that sends nothing (not even a Pong to the server's Ping) for this long is
    /// closed.
    pub ws_idle_timeout: Duration,
    /// Tournament games this instance plays itself (house and webhook entrants) at once, over
    /// every running tournament: each tournament's own `concurrency` applies within it. Many
    /// tournaments running at once then share the store and the cores with the players'
    /// requests instead of crowding them out.
    pub tournament_games_at_once: usize,
    /// A running game with no accepted request (nor its creation) for this long ends as
    /// `abandoned` and gives its place back; `None`: games never expire.
    pub game_idle_timeout: Option<Duration>,
    /// Hunts (`POST /v1/hunts`) running at once over every instance sharing the store: each
    /// takes a core while it searches (0: the server runs none).
    pub hunts_at_once: usize,
    /// How long the reply that ends a grid game waits for OPT's proof when the quick
    /// certificate leaves a gap; after it the result says `exact: false` and the proof goes
    /// on (`Duration::ZERO`: the reply never waits).
    pub opt_proof_wait: Duration,
    /// Proofs of OPT this instance runs at once after games end, each on a core (0: none,
    /// results keep their quick certificates).
    pub opt_proofs_at_once: usize,
}

impl Default for Limits {
    /// Generous limits: far above what a strategy playing at full speed over loopback sends,
    /// low enough that one client cannot take the server for itself.
    fn default() -> Limits {
        Limits {
            requests_per_second: 10_000,
            request_burst: 20_000,
            live_games_per_client: 1000,
            ws_messages_per_second: 10_000,
            ws_message_burst: 20_000,
            header_read_timeout: Duration::from_secs(10),
            body_read_timeout: Duration::from_secs(10),
            ws_idle_timeout: Duration::from_secs(300),
            tournament_games_at_once: 32,
            game_idle_timeout: Some(Duration::from_secs(900)),
            hunts_at_once: 1,
            opt_proof_wait: Duration::from_secs(2),
            opt_proofs_at_once: 1,
        }
    }
}

/// The `serve` flags that set the [`Limits`] (each also an environment variable).
#[derive(Clone, Debug, clap::Args)]
pub struct LimitArgs {
    /// HTTP requests per second one IP address may send on average (0: no limit).
    #[arg(long, env = "LOWERBOUND_REQUESTS_PER_SECOND", default_value_t = Limits::default().requests_per_second)]
    pub requests_per_second: u32,
    /// Requests one IP address may send at once before the rate applies.
    #[arg(long, env = "LOWERBOUND_REQUEST_BURST", default_value_t = Limits::default().request_burst)]
    pub request_burst: u32,
    /// Running games one IP address may have (0: no limit).
    #[arg(long, env = "LOWERBOUND_LIVE_GAMES_PER_CLIENT", default_value_t = Limits::default().live_games_per_client)]
    pub live_games_per_client: usize,
    /// WebSocket messages per second one socket may send on average (0: no limit).
    #[arg(long, env = "LOWERBOUND_WS_MESSAGES_PER_SECOND", default_value_t = Limits::default().ws_messages_per_second)]
    pub ws_messages_per_second: u32,
    /// WebSocket messages one socket may send at once before the rate applies.
    #[arg(long, env = "LOWERBOUND_WS_MESSAGE_BURST", default_value_t = Limits::default().ws_message_burst)]
    pub ws_message_burst: u32,
    /// Seconds a client has to send a request's headers.
    #[arg(long, env = "LOWERBOUND_HEADER_READ_TIMEOUT", default_value_t = Limits::default().header_read_timeout.as_secs_f64(), value_parser = seconds)]
    pub header_read_timeout: f64,
    /// Seconds a client has to send a request's body.
    #[arg(long, env = "LOWERBOUND_BODY_READ_TIMEOUT", default_value_t = Limits::default().body_read_timeout.as_secs_f64(), value_parser = seconds)]
    pub body_read_timeout: f64,
    /// Seconds a WebSocket may stay silent before it is closed.
    #[arg(long, env = "LOWERBOUND_WS_IDLE_TIMEOUT", default_value_t = Limits::default().ws_idle_timeout.as_secs_f64(), value_parser = seconds)]
    pub ws_idle_timeout: f64,
    /// Tournament games this instance plays itself at once, over all tournaments (0: no limit).
    #[arg(long, env = "LOWERBOUND_TOURNAMENT_GAMES_AT_ONCE", default_value_t = Limits::default().tournament_games_at_once)]
    pub tournament_games_at_once: usize,
    /// Seconds a running game may go without an accepted request before it ends as
    /// `abandoned` (0: never).
    #[arg(long, env = "LOWERBOUND_GAME_IDLE_TIMEOUT", default_value_t = 900.0, value_parser = seconds_or_never)]
    pub game_idle_timeout: f64,
    /// Hunts running at once over every instance sharing the store (0: none are started).
    #[arg(long, env = "LOWERBOUND_HUNTS_AT_ONCE", default_value_t = Limits::default().hunts_at_once)]
    pub hunts_at_once: usize,
    /// Seconds the reply that ends a grid game waits for OPT's proof before it answers with
    /// `exact: false` and lets the proof go on (0: it never waits).
    #[arg(long, env = "LOWERBOUND_OPT_PROOF_WAIT", default_value_t = Limits::default().opt_proof_wait.as_secs_f64(), value_parser = wait_seconds)]
    pub opt_proof_wait: f64,
    /// Proofs of OPT this instance runs at once after games end (0: none).
    #[arg(long, env = "LOWERBOUND_OPT_PROOFS_AT_ONCE", default_value_t = Limits::default().opt_proofs_at_once)]
    pub opt_proofs_at_once: usize,
}

/// A number of seconds in [0, 60]: how long a reply may be held.
fn wait_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if (0.0..=60.0).contains(&s) => Ok(s),
        _ => Err(format!(
            "{text:?} is not a number of seconds in [0, 60] (0: never wait)"
        )),
    }
}

/// A number of seconds in [0, 30 days]: 0 switches the timeout off.
fn seconds_or_never(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if (0.0..=2_592_000.0).contains(&s) => Ok(s),
        _ => Err(format!(
            "{text:?} is not a number of seconds in [0, 2592000] (0: games never expire)"
        )),
    }
}

/// A positive number of seconds, at most a day.
fn seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s > 0.0 && s <= 86_400.0 => Ok(s),
        _ => Err(format!("{text:?} is not a number of seconds in (0, 86400]")),
    }
}

impl LimitArgs {
    /// The limits these flags set.
    pub fn limits(&self) -> Limits {
        Limits {
            requests_per_second: self.requests_per_second,
            request_burst: self.request_burst,
            live_games_per_client: self.live_games_per_client,
            ws_messages_per_second: self.ws_messages_per_second,
            ws_message_burst: self.ws_message_burst,
            header_read_timeout: Duration::from_secs_f64(self.header_read_timeout),
            body_read_timeout: Duration::from_secs_f64(self.body_read_timeout),
            ws_idle_timeout: Duration::from_secs_f64(self.ws_idle_timeout),
            tournament_games_at_once: self.tournament_games_at_once,
            game_idle_timeout: (self.game_idle_timeout > 0.0)
                .then(|| Duration::from_secs_f64(self.game_idle_timeout)),
            hunts_at_once: self.hunts_at_once,
            opt_proof_wait: Duration::from_secs_f64(self.opt_proof_wait),
            opt_proofs_at_once: self.opt_proofs_at_once,
        }
    }
}

/// The client's IP address: the one the accept loop found (behind a trusted proxy, the one
/// its headers name; see `serve::ClientAddresses`), else the connection's peer; `None` for a
/// request that did not come over a socket (an in-process call).
pub fn client_ip(extensions: &Extensions) -> Option<IpAddr> {
    extensions
        .get::<super::serve::ClientAddr>()
        .map(|c| c.0)
        .or_else(|| {
            extensions
                .get::<ConnectInfo<SocketAddr>>()
                .map(|ConnectInfo(addr)| addr.ip())
        })
}

/// Rate limits by the peer's IP address; requests without one share one bucket.
#[derive(Clone, Copy, Debug)]
pub(super) struct ClientIpKey;

impl KeyExtractor for ClientIpKey {
    type Key = IpAddr;

    fn extract<T>(&self, req: &axum::http::Request<T>) -> Result<IpAddr, GovernorError> {
        Ok(client_ip(req.extensions()).unwrap_or(IpAddr::V4(Ipv4Addr::UNSPECIFIED)))
    }
}

/// Seconds to wait, rounded up, at least 1 (what `Retry-After` says).
pub(super) fn retry_after_secs(wait: Duration) -> u64 {
    wait.as_secs() + u64::from(wait.subsec_nanos() > 0).max(u64::from(wait.is_zero()))
}

/// The per-IP request rate layer, or `None` when the limit is off.
pub(super) fn request_rate_layer(
    limits: &Limits,
    shutdown: tokio_util::sync::CancellationToken,
) -> Option<
    tower_governor::GovernorLayer<
        ClientIpKey,
        governor::middleware::NoOpMiddleware<governor::clock::QuantaInstant>,
        Body,
    >,
> {
    if limits.requests_per_second == 0 {
        return None;
    }
    let period = Duration::from_nanos(1_000_000_000 / u64::from(limits.requests_per_second));
    let config = GovernorConfigBuilder::default()
        .key_extractor(ClientIpKey)
        .period(period.max(Duration::from_nanos(1)))
        .burst_size(limits.request_burst.max(1))
        .finish()?;
    // The limiter keeps a cell per address it has seen: forget the idle ones now and then,
    // so a server running for weeks does not grow with every address that ever called.
    let limiter = std::sync::Arc::downgrade(config.limiter());
    tokio::spawn(async move {
        loop {
            tokio::select! {
                () = tokio::time::sleep(Duration::from_secs(60)) => {}
                () = shutdown.cancelled() => return,
            }
            match limiter.upgrade() {
                Some(l) => l.retain_recent(),
                None => return,
            }
        }
    });
    let rate = limits.requests_per_second;
    Some(
        tower_governor::GovernorLayer::new(config).error_handler(move |e| match e {
            GovernorError::TooManyRequests { wait_time, .. } => ApiError::RateLimited {
                detail: format!(
                    "this address sends more than {rate} requests per second; wait {} s",
                    wait_time.max(1)
                ),
                retry_after: wait_time.max(1),
            }
            .into_response(),
            other => ApiError::Internal(other.to_string()).into_response(),
        }),
    )
}

/// How much more of a refused body the server reads and discards before it answers (so the
/// client, which may be writing it all before it reads, gets the answer instead of a reset).
pub const LINGER_BYTES: usize = 16 << 20;

/// How long the server spends discarding a refused body, at most.
pub const LINGER_TIME: Duration = Duration::from_secs(5);

/// Reads the whole request body within `limits.body_read_timeout` (and at most
/// [`super::MAX_BODY_BYTES`]) before the handler runs, so a client dripping its body byte by
/// byte is cut off: the per-chunk timeouts of the usual layers never fire on a steady drip.
///
/// A body over the limit is answered `413 payload_too_large`, but only after the rest of it
/// has been read and discarded (up to [`LINGER_BYTES`] more, for at most [`LINGER_TIME`]), as
/// nginx's lingering close does: closing a connection with unread data makes the kernel send
/// a reset, and a client still writing its body would see a broken pipe, not the problem.
pub(super) async fn read_body_in_time(timeout: Duration, req: Request, next: Next) -> Response {
    let (parts, mut body) = req.into_parts();
    if body.is_end_stream() {
        return next.run(Request::from_parts(parts, body)).await;
    }
    let mut buf = Vec::new();
    let read = async {
        while let Some(frame) =
            std::future::poll_fn(|cx| std::pin::Pin::new(&mut body).poll_frame(cx)).await
        {
            let frame = frame
                .map_err(|e| ApiError::Validation(format!("the body could not be read: {e}")))?;
            if let Ok(data) = frame.into_data() {
                if buf.len() + data.len() > super::MAX_BODY_BYTES {
                    return Err(ApiError::PayloadTooLarge(format!(
                        "the body is larger than the server accepts ({} bytes at most)",
                        super::MAX_BODY_BYTES
                    )));
                }
                buf.extend_from_slice(&data);
            }
        }
        Ok(())
    };
    match tokio::time::timeout(timeout, read).await {
        Ok(Ok(())) => {
            next.run(Request::from_parts(parts, Body::from(Bytes::from(buf))))
                .await
        }
        Ok(Err(problem @ ApiError::PayloadTooLarge(_))) => {
            let linger = async {
                let mut discarded = 0usize;
                while discarded < LINGER_BYTES {
                    match std::future::poll_fn(|cx| std::pin::Pin::new(&mut body).poll_frame(cx))
                        .await
                    {
                        Some(Ok(frame)) => {
                            discarded += frame.data_ref().map_or(0, |d| d.len());
                        }
                        Some(Err(_)) | None => return,
                    }
                }
            };
            let _ = tokio::time::timeout(LINGER_TIME, linger).await;
            close_after(problem.into_response())
        }
        Ok(Err(problem)) => close_after(problem.into_response()),
        Err(_) => close_after(
            ApiError::RequestTimeout(format!(
                "the body did not arrive within {} s",
                timeout.as_secs_f64()
            ))
            .into_response(),
        ),
    }
}

/// The connection is closed after this answer: the rest of the body is not worth reading.
fn close_after(mut response: Response) -> Response {
    response.headers_mut().insert(
        axum::http::header::CONNECTION,
        axum::http::HeaderValue::from_static("close"),
    );
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retry_after_rounds_up_to_whole_seconds() {
        assert_eq!(retry_after_secs(Duration::ZERO), 1);
        assert_eq!(retry_after_secs(Duration::from_millis(1)), 1);
        assert_eq!(retry_after_secs(Duration::from_secs(1)), 1);
        assert_eq!(retry_after_secs(Duration::from_millis(1001)), 2);
        assert_eq!(retry_after_secs(Duration::from_secs(7)), 7);
    }
}
