//! Webhook entrants: the server posts each observation to the entrant's URL and reads the
//! moves back.
//!
//! One request asks for the moves after one observation, numbered by the game's `seq`. A
//! request that fails (no answer within the timeout, a connection error, a status other than
//! 2xx) is sent again, identical, up to the spec's number of attempts: an entrant that
//! already answered that `seq` answers the same again (it can tell a retry by the `seq`), and
//! the server applies an answer only for the `seq` it asked, through the game's ordinary
//! move path, which refuses any other `seq`. So a retry never applies a move twice.
//! A 2xx answer that is not `{"seq": S, "moves": M}` for the asked `seq` is nonsense and
//! forfeits the game at once, as does an endpoint that keeps failing.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::time::Duration;

/// What the server posts to a webhook entrant's URL.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct WebhookRequest {
    /// The tournament id.
    pub tournament: String,
    /// The entrant, `name@version`.
    pub entrant: String,
    /// The ordinary game being played (`GET /v1/games/{id}` shows it).
    pub game: String,
    /// The adversary id.
    pub adversary: String,
    /// Its parameters, defaults filled in.
    pub params: Value,
    /// The game's seed.
    pub seed: u64,
    /// The number of the move request the answer will be: the game's accepted requests so
    /// far. A retry carries the same `seq`.
    pub seq: u64,
    /// What the robot or searcher has seen since the last answer (the whole game so far when
    /// `resumed`).
    pub observation: Value,
    /// `true` when the server restarted the game from its stored moves (after a restart or
    /// a stale claim): `observation` then covers everything seen so far.
    pub resumed: bool,
}

/// What a webhook entrant answers.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WebhookReply {
    /// The `seq` of the request it answers.
    pub seq: u64,
    /// The moves, as `POST /v1/games/{id}/moves` takes them.
    pub moves: Value,
}

/// Why asking a webhook gave no usable answer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WebhookError {
    /// Every attempt failed; the last failure is given.
    #[error("the webhook failed {attempts} times in a row at seq {seq}; the last time {last}")]
    Failed {
        /// The attempts made.
        attempts: u32,
        /// The asked `seq`.
        seq: u64,
        /// The last failure, as a phrase.
        last: String,
    },
    /// A 2xx answer that is not a reply to the request.
    #[error("the webhook answered nonsense at seq {seq}: {detail}")]
    Nonsense {
        /// The asked `seq`.
        seq: u64,
        /// What was wrong.
        detail: String,
    },
}

/// How the server calls webhooks.
#[derive(Clone, Debug)]
pub struct WebhookCaller {
    http: reqwest::Client,
}

impl Default for WebhookCaller {
    fn default() -> Self {
        WebhookCaller::new()
    }
}

/// The longest answer read from a webhook; a longer one is nonsense.
const MAX_REPLY_BYTES: usize = 4 << 20;

impl WebhookCaller {
    /// A caller with its own connection pool.
    pub fn new() -> WebhookCaller {
        WebhookCaller {
            http: lowerbound_client::http_client(),
        }
    }

    /// Asks `url` for the moves after `request`, with `timeout` for each attempt and up to
    /// `attempts` attempts, waiting a little longer between each. `before_attempt` runs
    /// before each attempt (the runner renews its claim there) and may stop the asking by
    /// returning `false`, which gives `Ok(None)`.
    pub async fn ask<F, Fut>(
        &self,
        url: &str,
        request: &WebhookRequest,
        timeout: Duration,
        attempts: u32,
        mut before_attempt: F,
    ) -> Result<Option<WebhookReply>, WebhookError>
    where
        F: FnMut() -> Fut,
        Fut: std::future::Future<Output = bool>,
    {
        let seq = request.seq;
        let mut last = String::new();
        for attempt in 1..=attempts.max(1) {
            if attempt > 1 {
                tokio::time::sleep(Duration::from_millis(50 * u64::from(attempt))).await;
            }
            if !before_attempt().await {
                return Ok(None);
            }
            match self.once(url, request, timeout).await {
                Ok(body) => return parse_reply(&body, seq).map(Some),
                Err(failure) => last = failure,
            }
        }
        Err(WebhookError::Failed {
            attempts: attempts.max(1),
            seq,
            last,
        })
    }

    /// One attempt: the 2xx body, or the failure as a phrase.
    async fn once(
        &self,
        url: &str,
        request: &WebhookRequest,
        timeout: Duration,
    ) -> Result<Vec<u8>, String> {
        let call = async {
            let res = self
                .http
                .post(url)
                .json(request)
                .send()
                .await
                .map_err(|e| {
                    format!(
                        "could not be reached ({})",
                        lowerbound_client::with_causes(&e)
                    )
                })?;
            let status = res.status();
            if !status.is_success() {
                return Err(format!("answered HTTP {status}"));
            }
            let mut body = Vec::new();
            let mut res = res;
            while let Some(chunk) = res
                .chunk()
                .await
                .map_err(|e| format!("broke off its answer ({e})"))?
            {
                body.extend_from_slice(&chunk);
                if body.len() > MAX_REPLY_BYTES {
                    // Too long to be a reply: let the parser call it nonsense.
                    break;
                }
            }
            Ok(body)
        };
        match tokio::time::timeout(timeout, call).await {
            Ok(outcome) => outcome,
            Err(_) => Err(format!("did not answer within {} ms", timeout.as_millis())),
        }
    }
}

/// Reads a 2xx answer to the request for `seq`.
pub fn parse_reply(body: &[u8], seq: u64) -> Result<WebhookReply, WebhookError> {
    let nonsense = |detail: String| WebhookError::Nonsense { seq, detail };
    if body.len() > MAX_REPLY_BYTES {
        return Err(nonsense(format!(
            "the answer is longer than {MAX_REPLY_BYTES} bytes"
        )));
    }
    let reply: WebhookReply = serde_json::from_slice(body).map_err(|e| {
        nonsense(format!(
            "the answer is not {{\"seq\": {seq}, \"moves\": M}} ({e})"
        ))
    })?;
    if reply.seq != seq {
        return Err(nonsense(format!(
            "the answer is for seq {}, but seq {seq} was asked",
            reply.seq
        )));
    }
    Ok(reply)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replies_are_read_only_for_the_asked_seq() {
        let ok = parse_reply(br#"{"seq": 3, "moves": "NE"}"#, 3).unwrap();
        assert_eq!(ok.moves, serde_json::json!("NE"));
        let wrong = parse_reply(br#"{"seq": 2, "moves": "NE"}"#, 3).unwrap_err();
        assert!(
            wrong.to_string().contains("for seq 2, but seq 3"),
            "{wrong}"
        );
        for garbage in [&b"<html>"[..], br#"{"moves": "N"}"#, br#"{"seq": 3}"#, b""] {
            assert!(matches!(
                parse_reply(garbage, 3),
                Err(WebhookError::Nonsense { seq: 3, .. })
            ));
        }
        let extra = parse_reply(br#"{"seq": 3, "moves": "N", "x": 1}"#, 3).unwrap_err();
        assert!(extra.to_string().contains("unknown field"), "{extra}");
    }
}
