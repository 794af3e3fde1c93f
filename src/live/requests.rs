//! One game's requests under the protocol's rules, in memory: the token, the retry of the
//! last request, `seq`, the illegal prefix; the reply built straight from the game's
//! observation; and the replay that rebuilds a game (and its last reply) from its stored
//! requests. The store and the cache around them are the parent module's.

use super::{LiveGame, MoveError, MoveReply};
use crate::game::engine::{Game, GameResult, GameStatus, Observation, Stop};
use crate::store::{Ending, GameRecord, MoveRecord, StoreError};
use serde::Serialize;
use serde_json::Value;
use std::sync::Arc;

/// One store error answered to several requests: the first gets the error itself, the others
/// a copy of its message (a `StoreError` is not `Clone`: it may hold a driver's error).
pub(super) struct SharedStoreError {
    first: Option<StoreError>,
    message: String,
}

impl SharedStoreError {
    pub(super) fn new(e: StoreError) -> SharedStoreError {
        SharedStoreError {
            message: e.to_string(),
            first: Some(e),
        }
    }

    /// The error for the next request that failed with it.
    pub(super) fn next_error(&mut self) -> MoveError {
        MoveError::Store(
            self.first
                .take()
                .unwrap_or_else(|| StoreError::Shared(self.message.clone())),
        )
    }
}

/// `n` failures of one store error (see [`SharedStoreError`]).
pub(super) fn fail_each(e: StoreError, n: usize) -> Vec<Result<MoveReply, MoveError>> {
    let mut failure = SharedStoreError::new(e);
    (0..n).map(|_| Err(failure.next_error())).collect()
}

/// What a request asks of a game.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Request {
    /// Moves, as the client sent them, with the client's `seq`.
    Moves(u64, Value),
    /// The player resigns (with the game's token; any `seq`).
    Resign,
    /// The server ends a game found idle when it had `at_seq` requests: only if it still has.
    Abandon {
        /// The game's request count when it was found idle.
        at_seq: u64,
    },
}

/// How a stop is stored among a game's requests: `{"end": "resigned"}` in place of moves, a
/// value no move request can hold (moves are a string or a list).
pub fn stop_record(stop: Stop) -> Value {
    serde_json::json!({ "end": stop.status().as_str() })
}

/// The stop a stored request records, if it records one.
pub fn stop_of_record(moves: &Value) -> Option<Stop> {
    match moves.get("end")?.as_str()? {
        "resigned" => Some(Stop::Resigned),
        "abandoned" => Some(Stop::Abandoned),
        _ => None,
    }
}

/// The `200` reply to a resignation.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct StopReply {
    /// The number of requests the game has accepted, the resignation included.
    pub seq: u64,
    /// `resigned` (or how the game had ended, for a game already resigned).
    pub status: GameStatus,
    /// The result: no ratio, the polygon or certificate of what was played.
    #[schema(value_type = GameResult)]
    pub result: Arc<Value>,
}

fn stop_reply(live: &LiveGame) -> MoveReply {
    MoveReply::Stopped(StopReply {
        seq: live.seq,
        status: live.game.status(),
        result: live.result.clone().expect("an ended game has its result"),
    })
}

/// A stop with the protocol's rules: the token (a resignation's), idempotence (resigning a
/// resigned game answers again), a game that ended otherwise refused.
fn apply_stop(
    live: &mut LiveGame,
    token: Option<&str>,
    stop: Stop,
    at_seq: Option<u64>,
    records: &mut Vec<(MoveRecord, Option<Ending>)>,
) -> Result<MoveReply, MoveError> {
    if stop == Stop::Resigned && !token.is_some_and(|t| live.token_matches(t)) {
        return Err(MoveError::Unauthorized);
    }
    let status = live.game.status();
    if status != GameStatus::Running {
        return match Stop::of(status) {
            Some(s) if s == stop => Ok(stop_reply(live)),
            _ => Err(MoveError::Finished(status.as_str())),
        };
    }
    if let Some(expected) = at_seq.filter(|&s| s != live.seq) {
        // Moved since it was found idle: not idle.
        return Err(MoveError::SeqMismatch {
            got: expected,
            expected: live.seq,
        });
    }
    live.game.stop(stop);
    let result = live.game.result().expect("a stopped game has a result");
    let seq = live.seq;
    live.seq += 1;
    live.result = Some(Arc::new(result.clone()));
    live.last = None;
    records.push((
        MoveRecord {
            seq,
            moves: stop_record(stop),
            applied: 0,
        },
        Some(Ending {
            status: stop.status(),
            result,
        }),
    ));
    Ok(stop_reply(live))
}

/// One request with the protocol's rules (token, retry, `seq`, the illegal prefix), applied
/// in memory; an accepted request's record joins `records`, to be stored before any reply.
pub(super) fn apply_one(
    live: &mut LiveGame,
    token: Option<&str>,
    request: Request,
    records: &mut Vec<(MoveRecord, Option<Ending>)>,
) -> Result<MoveReply, MoveError> {
    let (seq, moves) = match request {
        Request::Moves(seq, moves) => (seq, moves),
        Request::Resign => return apply_stop(live, token, Stop::Resigned, None, records),
        Request::Abandon { at_seq } => {
            return apply_stop(live, token, Stop::Abandoned, Some(at_seq), records);
        }
    };
    let authorised = token.is_some_and(|t| live.token_matches(t));
    if !authorised {
        return Err(MoveError::Unauthorized);
    }
    if let Some((last_seq, last_moves, reply)) = &live.last
        && *last_seq == seq
        && *last_moves == moves
    {
        return Ok(reply.clone());
    }
    if live.game.status() != GameStatus::Running {
        return Err(MoveError::Finished(live.game.status().as_str()));
    }
    if seq != live.seq {
        return Err(MoveError::SeqMismatch {
            got: seq,
            expected: live.seq,
        });
    }
    let parsed = live.game.parse_moves(&moves).map_err(MoveError::Invalid)?;
    let applied = live.game.apply(&parsed);
    if applied.applied == 0 {
        // Nothing changed: the request is not accepted and not logged.
        let illegal = applied
            .illegal
            .expect("an empty batch is rejected when parsed");
        let fields = IllegalMoveFields {
            applied: 0,
            index: illegal.index as u64,
            reason: illegal.reason,
            seq: live.seq,
            game_status: live.game.status(),
            observation: live.game.take_typed_observation(),
            result: None,
        };
        return Ok(MoveReply::Illegal {
            detail: illegal.detail,
            fields: Box::new(fields),
        });
    }
    let status = live.game.status();
    let result = (status != GameStatus::Running)
        .then(|| {
            let in_advance = live.certified_in_advance.as_ref().and_then(|c| c.get());
            live.game.result_with(in_advance)
        })
        .flatten();
    let ending = result.as_ref().map(|r| Ending {
        status,
        result: r.clone(),
    });
    live.seq += 1;
    live.result = result.map(Arc::new);
    let count = applied.applied as u64;
    let reply = build_reply(live, applied);
    live.last = Some((seq, moves.clone(), reply.clone()));
    records.push((
        MoveRecord {
            seq,
            moves,
            applied: count,
        },
        ending,
    ));
    Ok(reply)
}

/// The `200` reply to an accepted move request.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct MoveReplyBody {
    /// How many moves of the request were applied (all of them: a refused move is a 422).
    pub applied: u64,
    /// What the game shows after them.
    pub observation: Observation,
    /// The result, in the reply of the request that ended the game.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<GameResult>)]
    pub result: Option<Arc<Value>>,
    /// The number of move requests the game has accepted: the next request's `seq`.
    pub seq: u64,
    /// How the game stands.
    pub status: GameStatus,
}

/// Why a move was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum IllegalReason {
    /// A grid move into a cell revealed as blocked.
    Blocked,
    /// A move after the end of the game (the polygon explored, or a limit reached).
    GameOver,
    /// A line or rays command the game does not take (the detail says why).
    IllegalCommand,
}

/// The members a `422 illegal_move` problem adds: how far the request got.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct IllegalMoveFields {
    /// How many moves before the refused one were applied (they stand).
    pub applied: u64,
    /// The index of the refused move in the request.
    pub index: u64,
    /// Why it was refused.
    #[schema(value_type = IllegalReason)]
    pub reason: &'static str,
    /// The number of move requests the game has accepted (one more if `applied` > 0).
    pub seq: u64,
    /// How the game stands after the applied moves (`status` is the problem's HTTP status).
    pub game_status: GameStatus,
    /// What the game shows after the applied moves.
    pub observation: Observation,
    /// The result, when the applied moves ended the game.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<GameResult>)]
    pub result: Option<Value>,
}

/// The reply to an accepted request: the `200` body, or an illegal move's problem fields.
pub(super) fn build_reply(live: &mut LiveGame, applied: crate::game::engine::Applied) -> MoveReply {
    let status = live.game.status();
    let observation = live.game.take_typed_observation();
    match applied.illegal {
        None => MoveReply::Moved(MoveReplyBody {
            applied: applied.applied as u64,
            observation,
            result: live.result.clone(),
            seq: live.seq,
            status,
        }),
        Some(illegal) => MoveReply::Illegal {
            detail: illegal.detail,
            fields: Box::new(IllegalMoveFields {
                applied: applied.applied as u64,
                index: illegal.index as u64,
                reason: illegal.reason,
                seq: live.seq,
                game_status: status,
                observation,
                result: live.result.as_deref().cloned(),
            }),
        },
    }
}

/// Rebuilds a live game from its stored record and requests; the last request's reply is
/// rebuilt too, so a client retrying it after a restart gets the same answer.
pub fn replay(record: GameRecord, moves: &[MoveRecord]) -> Result<LiveGame, StoreError> {
    let spec = record.spec();
    let corrupt = |what: String| StoreError::Corrupt(format!("game {}: {what}", record.id));
    let (mut game, _) = Game::create(&spec).map_err(|e| corrupt(e.to_string()))?;
    game.take_observation();
    let mut live = LiveGame {
        id: record.id.clone(),
        spec,
        game,
        seq: 0,
        result: None,
        token_hash: record.token_hash,
        last: None,
        certified_in_advance: None,
    };
    replay_requests(&mut live, moves, record.result.as_ref()).map_err(corrupt)?;
    Ok(live)
}

/// Applies stored requests `moves` to `live`, which must be at the first one's `seq`: what a
/// replay does from the start and a catch-up from where a cached game stood. The reply to the
/// last is rebuilt, so that a retry of it gets the same answer. A game that ends gets
/// `stored_result` (the result as stored), or its result computed again (the same: a game is
/// deterministic). Err says which request did not replay as it was played.
pub(super) fn replay_requests(
    live: &mut LiveGame,
    moves: &[MoveRecord],
    stored_result: Option<&Value>,
) -> Result<(), String> {
    for m in moves {
        if m.seq != live.seq {
            return Err(format!("request {} has seq {}", live.seq, m.seq));
        }
        if let Some(stop) = stop_of_record(&m.moves) {
            live.game.stop(stop);
            live.seq += 1;
            live.result = stored_result
                .cloned()
                .or_else(|| live.game.result())
                .map(Arc::new);
            live.last = None;
            continue;
        }
        let parsed = live.game.parse_moves(&m.moves)?;
        let applied = live.game.apply(&parsed);
        if applied.applied as u64 != m.applied {
            return Err(format!(
                "request {} applied {} moves on replay, {} when played",
                m.seq, applied.applied, m.applied
            ));
        }
        live.seq += 1;
        if live.game.status() != GameStatus::Running {
            let in_advance = live.certified_in_advance.as_ref().and_then(|c| c.get());
            live.result = stored_result
                .cloned()
                .or_else(|| live.game.result_with(in_advance))
                .map(Arc::new);
        }
        let reply = build_reply(live, applied);
        live.last = Some((m.seq, m.moves.clone(), reply));
    }
    Ok(())
}
