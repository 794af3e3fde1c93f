//! One game's requests under the protocol's rules, in memory: the token, the retry of the
//! last request, `seq`, the illegal prefix; the reply built straight from the game's
//! observation; and the replay that rebuilds a game (and its last reply) from its stored
//! requests. The store and the cache around them are the parent module's.

use super::{EncodedReply, LiveGame, MoveError};
use crate::game::engine::{Game, GameStatus};
use crate::store::{Ending, GameRecord, MoveRecord, StoreError};
use axum::body::Bytes;
use serde::Serialize;
use serde_json::{Value, json};
use std::sync::Arc;

/// `n` failures of one store error: the first gets it, the others a copy of its message.
pub(super) fn fail_each(e: StoreError, n: usize) -> Vec<Result<EncodedReply, MoveError>> {
    let message = e.to_string();
    let mut first = Some(e);
    (0..n)
        .map(|_| {
            Err(MoveError::Store(
                first
                    .take()
                    .unwrap_or_else(|| StoreError::Shared(message.clone())),
            ))
        })
        .collect()
}

/// One request with the protocol's rules (token, retry, `seq`, the illegal prefix), applied
/// in memory; an accepted request's record joins `records`, to be stored before any reply.
pub(super) fn apply_one(
    live: &mut LiveGame,
    token: Option<&str>,
    seq: u64,
    moves: Value,
    records: &mut Vec<(MoveRecord, Option<Ending>)>,
) -> Result<EncodedReply, MoveError> {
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
        let observation = live.game.take_observation();
        let illegal = applied
            .illegal
            .expect("an empty batch is rejected when parsed");
        return Ok(EncodedReply::Illegal {
            detail: illegal.detail,
            fields: json!({"applied": 0, "index": illegal.index, "reason": illegal.reason,
                           "seq": live.seq, "observation": observation}),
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

/// The reply to an accepted request: the `200` body serialised straight from the game (keys
/// in the order a `serde_json::Value` object has them, so the bytes are the same as before),
/// or an illegal move's problem fields.
pub(super) fn build_reply(
    live: &mut LiveGame,
    applied: crate::game::engine::Applied,
) -> EncodedReply {
    let status = live.game.status();
    match applied.illegal {
        None => {
            let mut body = Vec::with_capacity(160);
            body.extend_from_slice(b"{\"applied\":");
            write_u64(&mut body, applied.applied as u64);
            body.extend_from_slice(b",\"observation\":");
            write_observation(&mut live.game, &mut body);
            if let Some(r) = &live.result {
                body.extend_from_slice(b",\"result\":");
                serde_json::to_writer(&mut body, &**r).expect("a JSON value serialises");
            }
            body.extend_from_slice(b",\"seq\":");
            write_u64(&mut body, live.seq);
            body.extend_from_slice(b",\"status\":\"");
            body.extend_from_slice(status.as_str().as_bytes());
            body.extend_from_slice(b"\"}");
            EncodedReply::Ok(Bytes::from(body))
        }
        Some(illegal) => {
            let observation = live.game.take_observation();
            // `status` is the problem's HTTP status, so the game's goes in `game_status`.
            let mut fields = json!({"applied": applied.applied, "index": illegal.index,
                                    "reason": illegal.reason, "seq": live.seq,
                                    "game_status": status.as_str(), "observation": observation});
            if let Some(r) = &live.result {
                fields["result"] = (**r).clone();
            }
            EncodedReply::Illegal {
                detail: illegal.detail,
                fields,
            }
        }
    }
}

fn write_u64(out: &mut Vec<u8>, n: u64) {
    use std::io::Write;
    let _ = write!(out, "{n}");
}

/// A grid observation as the protocol shows it, serialised from the reveal list itself.
#[derive(Serialize)]
struct GridObservation<'a> {
    position: crate::game::grid::Cell,
    revealed: &'a [crate::game::grid::Reveal],
    steps: u64,
}

/// Takes the game's observation and appends its JSON to `out`: for a grid game straight from
/// the reveal list (the same bytes as [`Game::take_observation`]'s value serialised).
pub fn write_observation(game: &mut Game, out: &mut Vec<u8>) {
    match game {
        Game::Grid(g) => {
            let revealed = g.take_revealed();
            let s = g.state();
            let observation = GridObservation {
                position: s.position,
                revealed: &revealed,
                steps: s.steps,
            };
            serde_json::to_writer(out, &observation).expect("an observation serialises");
        }
        other => {
            serde_json::to_writer(out, &other.take_observation())
                .expect("an observation serialises");
        }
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
        _slot: None,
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
