//! The move path: a batch of requests of one game (an HTTP request is a batch of one, a
//! WebSocket's waiting frames one batch) applied under one hold of the game and made durable
//! by one store write before any reply, as a task of its own; judged again on the game as
//! stored when another instance had moved it on.

use super::proofs::{self, Ticket};
use super::requests::{Request, SharedStoreError, apply_one, fail_each};
use super::{LiveGame, LiveGames, MoveError, MoveReply, STALE_RETRIES};
use crate::game::engine::GameStatus;
use crate::store::StoreError;
use crate::store::{Ending, MoveRecord};
use serde_json::Value;
use std::sync::Arc;

impl LiveGames {
    /// Applies one move request: [`LiveGames::apply_batch`] with a batch of one.
    pub async fn apply_moves(
        self: &Arc<Self>,
        id: &str,
        token: Option<&str>,
        seq: u64,
        moves: Value,
    ) -> Result<MoveReply, MoveError> {
        self.apply_batch(id, token, vec![(seq, moves)])
            .await
            .pop()
            .expect("one reply per request")
    }

    /// Applies several move requests of one game in order (a WebSocket's frames that arrived
    /// together) under one hold of the game and one store write: one group commit makes them
    /// all durable, and every reply comes only after that. Each request gets the reply it
    /// would get alone. Should the write fail, the requests it would have stored, and those
    /// answered after them, get the store's error, and the game leaves memory (it is rebuilt
    /// from the store), so memory is never ahead of what was acknowledged.
    ///
    /// The work runs as a task of its own, so a client that disconnects while its moves are
    /// being stored cannot stop it half-way: the game in memory and the store always end up
    /// agreeing, and a retry is answered from the last reply, never applied twice.
    pub async fn apply_batch(
        self: &Arc<Self>,
        id: &str,
        token: Option<&str>,
        requests: Vec<(u64, Value)>,
    ) -> Vec<Result<MoveReply, MoveError>> {
        let requests = requests
            .into_iter()
            .map(|(seq, moves)| Request::Moves(seq, moves))
            .collect();
        self.spawn_requests(id, token, requests).await
    }

    /// Resigns game `id` with its `token`: the game ends `resigned`, with a result that has no
    /// ratio; resigning it again answers the same. The reply is [`StopReply`](super::StopReply)'s body.
    pub async fn resign(
        self: &Arc<Self>,
        id: &str,
        token: Option<&str>,
    ) -> Result<MoveReply, MoveError> {
        let mut replies = self.spawn_requests(id, token, vec![Request::Resign]).await;
        replies.pop().expect("one reply per request")
    }

    /// Ends game `id` as `abandoned` if it still has `at_seq` requests (it was found idle
    /// then); `Ok(false)` when it moved on or ended meanwhile.
    pub async fn abandon(self: &Arc<Self>, id: &str, at_seq: u64) -> Result<bool, MoveError> {
        let mut replies = self
            .spawn_requests(id, None, vec![Request::Abandon { at_seq }])
            .await;
        match replies.pop().expect("one reply per request") {
            Ok(_) => Ok(true),
            Err(MoveError::SeqMismatch { .. } | MoveError::Finished(_)) => Ok(false),
            Err(e) => Err(e),
        }
    }

    /// Applies `requests` of one game in order, as a task of its own (see
    /// [`LiveGames::apply_batch`]).
    async fn spawn_requests(
        self: &Arc<Self>,
        id: &str,
        token: Option<&str>,
        requests: Vec<Request>,
    ) -> Vec<Result<MoveReply, MoveError>> {
        let this = Arc::clone(self);
        let (id, token) = (id.to_string(), token.map(str::to_string));
        let task = tokio::spawn(async move {
            this.apply_until_current(&id, token.as_deref(), requests)
                .await
        });
        match task.await {
            Ok(replies) => replies,
            // A panic stays a panic (answered 500 by the catch-panic layer, as before).
            Err(e) if e.is_panic() => std::panic::resume_unwind(e.into_panic()),
            Err(_) => unreachable!("the move task is never aborted"),
        }
    }

    async fn apply_until_current(
        &self,
        id: &str,
        token: Option<&str>,
        requests: Vec<Request>,
    ) -> Vec<Result<MoveReply, MoveError>> {
        if !self.store.is_shared() {
            return match self.try_requests(id, token, requests, false).await {
                Attempt::Answered(replies) => replies,
                Attempt::Stale(_) => unreachable!("only a shared store finds a cache stale"),
            };
        }
        // Another instance may have moved the game on: the cached game is then judged stale
        // (by the store's version check, or a request that only a newer game would accept),
        // brought up to the store, and the requests judged again.
        let n = requests.len();
        let mut requests = requests;
        for _ in 0..STALE_RETRIES {
            let again = requests.clone();
            match self.try_requests(id, token, requests, true).await {
                Attempt::Answered(replies) => return replies,
                Attempt::Stale(_) => requests = again,
            }
        }
        match self.try_requests(id, token, requests, true).await {
            Attempt::Answered(replies) => replies,
            Attempt::Stale(e) => fail_each(e, n),
        }
    }

    /// One try at a batch. With `shared`, a cached game found to be behind the store is
    /// evicted and `Attempt::Stale` returned, with nothing answered.
    async fn try_requests(
        &self,
        id: &str,
        token: Option<&str>,
        requests: Vec<Request>,
        shared: bool,
    ) -> Attempt {
        let n = requests.len();
        let handle = match self.get(id).await {
            Ok(Some(handle)) => handle,
            Ok(None) => {
                return Attempt::Answered(
                    (0..n)
                        .map(|_| Err(MoveError::NotFound(id.into())))
                        .collect(),
                );
            }
            Err(e) => return Attempt::Answered(fail_each(e, n)),
        };
        let mut live = handle.lock().await;
        let mut records = Vec::new();
        // For each reply, how many of `records` it depends on (its request's and earlier ones).
        let mut replies = Vec::with_capacity(n);
        let loaded_at = live.seq;
        for request in requests {
            let reply = apply_one(&mut live, token, request, &mut records);
            // A first request that only a game further on (or with a reissued token) would
            // accept: the cache may be behind another instance's writes.
            if shared
                && records.is_empty()
                && replies.is_empty()
                && matches!(
                    reply,
                    Err(MoveError::Unauthorized | MoveError::SeqMismatch { .. })
                )
                && let Some(token_hash) = self.behind_store(id, loaded_at, &live).await
            {
                // Nothing was applied: the cached game is the stored one's prefix, and
                // catching up makes it the stored game (else it is loaded afresh).
                self.metrics.stale_reloads.inc();
                let caught_up = self.catch_up(id, &mut live, token_hash).await.is_ok();
                let running = live.game.status() == GameStatus::Running;
                drop(live);
                if !caught_up || !running {
                    self.evict(id, &handle);
                }
                return Attempt::Stale(StoreError::Conflict {
                    game: id.to_string(),
                    seq: loaded_at,
                });
            }
            replies.push((reply, records.len()));
        }
        if records.is_empty() {
            return Attempt::Answered(replies.into_iter().map(|(r, _)| r).collect());
        }
        let ended = live.game.status() != GameStatus::Running;
        // The game ended with this batch: its OPT is proven first if that can be done within
        // the configured wait, else after the reply.
        let proof_pending = if ended {
            self.prove_ending(&mut live, &mut records, &mut replies)
                .await
        } else {
            None
        };
        let applied: u64 = records.iter().map(|(r, _)| r.applied).sum();
        let appended = match self.check_faults() {
            Ok(()) => self.store.append_moves(id, &records).await,
            Err(e) => Err((0, e)),
        };
        match appended {
            Ok(()) => {
                self.metrics.moves_applied.inc_by(applied);
                if let Some((key, stored)) = proof_pending {
                    self.proofs
                        .upgrade_when_proven(&key, id.to_string(), stored);
                }
                if ended {
                    self.metrics
                        .game_ended(&live.spec.adversary, live.game.status().as_str());
                    drop(live);
                    self.evict(id, &handle);
                }
                Attempt::Answered(replies.into_iter().map(|(r, _)| r).collect())
            }
            Err((_, e @ StoreError::Conflict { .. })) => {
                // Another instance stored a request first: nothing of ours was written, and
                // the game in memory is ahead of nothing real. Judge the requests again on
                // the game as stored.
                drop(live);
                self.evict(id, &handle);
                self.metrics.stale_reloads.inc();
                Attempt::Stale(e)
            }
            Err((durable, e)) => {
                // The game in memory is ahead of the store: drop it, so the next request
                // rebuilds it from what was acknowledged.
                drop(live);
                self.evict(id, &handle);
                let mut failure = SharedStoreError::new(e);
                Attempt::Answered(
                    replies
                        .into_iter()
                        .map(|(reply, depends_on)| {
                            if depends_on <= durable {
                                return reply;
                            }
                            Err(failure.next_error())
                        })
                        .collect(),
                )
            }
        }
    }
}

impl LiveGames {
    /// For a batch that ended its game with a grid result whose OPT is not proven: waits up
    /// to the configured time for the proof, and if it comes puts the better result in the
    /// ending's record, the game and the replies. Otherwise the proof's key and the result as
    /// it will be stored, for the stored result to be replaced when the proof is done.
    async fn prove_ending(
        &self,
        live: &mut LiveGame,
        records: &mut [(MoveRecord, Option<Ending>)],
        replies: &mut [(Result<MoveReply, MoveError>, usize)],
    ) -> Option<(String, Value)> {
        let ending = records.iter_mut().find_map(|(_, e)| e.as_mut())?;
        if !proofs::awaits_proof(&ending.result) {
            return None;
        }
        let polygon = live.game.certified_polygon()?;
        match self.proofs.within_wait(polygon).await {
            Ticket::Proven(certificate) => {
                let better = Arc::new(proofs::upgraded(&ending.result, &certificate)?);
                ending.result = (*better).clone();
                live.result = Some(better.clone());
                for (reply, _) in replies.iter_mut() {
                    if let Ok(reply) = reply {
                        reply.replace_result(&better);
                    }
                }
                if let Some((_, _, reply)) = live.last.as_mut() {
                    reply.replace_result(&better);
                }
                None
            }
            Ticket::Pending(key) => Some((key, ending.result.clone())),
            Ticket::Refused => None,
        }
    }
}

/// One try at a batch of move requests.
enum Attempt {
    /// Every request answered.
    Answered(Vec<Result<MoveReply, MoveError>>),
    /// The cached game was behind the store and is evicted; nothing was answered or stored.
    Stale(StoreError),
}
