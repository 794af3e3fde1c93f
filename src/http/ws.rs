//! `GET /v1/games/{id}/ws`: the move protocol over a WebSocket, with the same rules as HTTP.

use super::AppState;
use super::games::move_error;
use super::problem::ApiError;
use crate::live::MoveReply;
use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, Query, State};
use axum::response::Response;
use serde::Deserialize;
use serde_json::{Value, json};

/// The largest client frame or message accepted, in bytes (a full batch of 4096 moves with
/// its envelope fits easily).
pub const MAX_WS_MESSAGE_BYTES: usize = 16 * 1024;

/// The query of the WebSocket route.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
pub struct SocketQuery {
    /// The game's move token.
    token: Option<String>,
}

/// A client frame.
#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
enum ClientFrame {
    Move { seq: u64, moves: Value },
}

/// Play the game over a WebSocket.
#[utoipa::path(get, path = "/v1/games/{id}/ws", tag = "games",
    params(("id" = String, Path, description = "The game id"), SocketQuery),
    responses(
        (status = 101, description = "Switching to the WebSocket: client frames {\"type\": \"move\", \"seq\", \"moves\"}; server frames {\"type\": \"observation\", ...the move reply} and {\"type\": \"error\", \"problem\"}"),
        (status = 401, description = "unauthorized", content_type = "application/problem+json"),
        (status = 404, description = "game_not_found", content_type = "application/problem+json"),
    ))]
pub(super) async fn game_socket(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Query(query): Query<SocketQuery>,
    upgrade: Result<WebSocketUpgrade, axum::extract::ws::rejection::WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    // Check the game and the token before upgrading, so a bad request gets an HTTP problem.
    let handle = state
        .live
        .get(&id)
        .await
        .map_err(|_| ApiError::StoreUnavailable)?
        .ok_or_else(|| ApiError::GameNotFound(id.clone()))?;
    let token = query.token.ok_or_else(|| {
        ApiError::Unauthorized("the WebSocket needs the game's token: ?token=<token>".into())
    })?;
    if !handle.lock().await.token_matches(&token) {
        return Err(ApiError::Unauthorized(
            "the token is not this game's".into(),
        ));
    }
    let upgrade = upgrade.map_err(|rejection| {
        ApiError::Validation(format!(
            "this route is a WebSocket: open it with a GET carrying `Connection: upgrade` and \
             `Upgrade: websocket` ({rejection})"
        ))
    })?;
    Ok(upgrade
        .max_message_size(MAX_WS_MESSAGE_BYTES)
        .max_frame_size(MAX_WS_MESSAGE_BYTES)
        .on_upgrade(move |socket| {
            let tracker = state.sockets.clone();
            tracker.track_future(serve_socket(state, id, token, socket))
        }))
}

/// A socket's message rate limiter.
type MessageRate = governor::DefaultDirectRateLimiter;

fn message_rate(limits: &super::limits::Limits) -> Option<MessageRate> {
    let per_second = std::num::NonZeroU32::new(limits.ws_messages_per_second)?;
    let burst = std::num::NonZeroU32::new(limits.ws_message_burst).unwrap_or(per_second);
    Some(governor::RateLimiter::direct(
        governor::Quota::per_second(per_second).allow_burst(burst),
    ))
}

async fn serve_socket(state: AppState, id: String, token: String, mut socket: WebSocket) {
    let rate = message_rate(&state.limits);
    let idle = state.limits.ws_idle_timeout;
    // Half the idle time without a message brings a Ping; the whole of it, silence included
    // after the Ping, closes the socket.
    let mut last_heard = tokio::time::Instant::now();
    let mut pinged = false;
    loop {
        let wake = last_heard + if pinged { idle } else { idle / 2 };
        let message = tokio::select! {
            m = socket.recv() => m,
            () = state.shutdown.cancelled() => {
                let _ = socket.send(Message::Close(Some(CloseFrame {
                    code: axum::extract::ws::close_code::AWAY,
                    reason: "the server is shutting down".into(),
                }))).await;
                return;
            }
            () = tokio::time::sleep_until(wake) => {
                if pinged {
                    let _ = socket.send(Message::Close(Some(CloseFrame {
                        code: axum::extract::ws::close_code::POLICY,
                        reason: format!("idle for {} s", idle.as_secs_f64()).into(),
                    }))).await;
                    return;
                }
                pinged = true;
                if socket.send(Message::Ping(Default::default())).await.is_err() {
                    return;
                }
                continue;
            }
        };
        let Some(Ok(message)) = message else {
            return;
        };
        last_heard = tokio::time::Instant::now();
        pinged = false;
        if let Message::Close(_) = message {
            return;
        }
        if let Message::Ping(_) | Message::Pong(_) = message {
            continue;
        }
        if let Some(Err(not_until)) = rate.as_ref().map(|r| r.check()) {
            use governor::clock::{Clock, DefaultClock};
            let wait = not_until.wait_time_from(DefaultClock::default().now());
            let retry_after = super::limits::retry_after_secs(wait);
            let refused = error_frame(&ApiError::RateLimited {
                detail: format!(
                    "this socket sends more than {} messages per second; nothing was applied, \
                     wait {retry_after} s",
                    state.limits.ws_messages_per_second
                ),
                retry_after,
            });
            if socket
                .send(Message::Text(refused.to_string().into()))
                .await
                .is_err()
            {
                return;
            }
            continue;
        }
        let reply = match message {
            Message::Text(text) => answer(&state, &id, &token, text.as_str()).await,
            _ => error_frame(&ApiError::UnsupportedMediaType(
                "frames must be text frames holding JSON".into(),
            )),
        };
        if socket
            .send(Message::Text(reply.to_string().into()))
            .await
            .is_err()
        {
            return;
        }
    }
}

async fn answer(state: &AppState, id: &str, token: &str, text: &str) -> Value {
    let frame: ClientFrame = match serde_json::from_str(text) {
        Ok(f) => f,
        Err(e) => {
            return error_frame(&ApiError::Validation(format!(
                "a frame must be {{\"type\": \"move\", \"seq\": k, \"moves\": M}}: {e}"
            )));
        }
    };
    let ClientFrame::Move { seq, moves } = frame;
    match state.live.apply_moves(id, Some(token), seq, moves).await {
        Ok(MoveReply::Ok(mut body)) => {
            body["type"] = json!("observation");
            body
        }
        Ok(MoveReply::Illegal { detail, fields }) => {
            error_frame(&ApiError::IllegalMove { detail, fields })
        }
        Err(e) => error_frame(&move_error(e)),
    }
}

fn error_frame(e: &ApiError) -> Value {
    json!({"type": "error", "problem": e.to_problem()})
}
