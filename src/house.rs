//! House games: `POST /v1/games` with `"house": STRATEGY` makes the server play the game
//! itself with a bundled reference strategy, at the pace the request sets, as a tournament's
//! house entrant does. The game is an ordinary game (snapshot, stream, replay, picture,
//! result); this is what the workbench page shows a strategy with.
//!
//! The strategy plays a private copy of the game, whose observations it reads; what it does
//! is sent to the real game through [`LiveGames::apply_moves`], so every watcher sees the
//! moves as any client's. The instance that created the game plays it: if that instance
//! stops, the game stays where it stood, like a game whose player left.

use crate::client::{JsonStrategy, strategy_for};
use crate::game::adversary::SetupError;
use crate::game::engine::{Game, GameSpec, GameStatus};
use crate::live::{LiveGames, MoveError, MoveReply};
use serde_json::{Value, json};
use std::sync::Arc;
use std::time::Duration;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

/// The slowest pace a request may ask for, in milliseconds between moves.
pub const MAX_PACE_MS: u64 = 10_000;

/// Strategy outputs sent in one request when there is no pace to keep.
const BATCH: usize = 256;

/// A house strategy ready to play: the strategy, started on the game's parameters, and its
/// private copy of the game.
pub struct HousePlayer {
    strategy: Box<dyn JsonStrategy>,
    scratch: Game,
    name: String,
    pace: Duration,
}

impl HousePlayer {
    /// The player of strategy `name` for the game of `spec`; `Ok(Err(sentence))` when that
    /// strategy cannot play it (an unknown name, one of another family, a pace out of range),
    /// `Err` when the game itself cannot be set up (the game's creation reports that).
    pub fn new(
        name: &str,
        spec: &GameSpec,
        pace_ms: u64,
    ) -> Result<Result<HousePlayer, String>, SetupError> {
        let (scratch, params) = Game::create(spec)?;
        if pace_ms > MAX_PACE_MS {
            return Ok(Err(format!(
                "`pace_ms` must be from 0 to {MAX_PACE_MS} milliseconds, not {pace_ms}"
            )));
        }
        let started = strategy_for(name, &spec.adversary, Some(spec.seed)).and_then(|mut s| {
            s.start(&json!({"adversary": spec.adversary, "params": params}))?;
            Ok(s)
        });
        let strategy = match started {
            Ok(s) => s,
            Err(e) => return Ok(Err(e.to_string())),
        };
        Ok(Ok(HousePlayer {
            strategy,
            scratch,
            name: name.to_string(),
            pace: Duration::from_millis(pace_ms),
        }))
    }

    /// Plays game `id` with its move `token` to its end, in a task `tracker` follows, until
    /// `shutdown`.
    pub fn spawn(
        self,
        live: Arc<LiveGames>,
        id: String,
        token: String,
        tracker: &TaskTracker,
        shutdown: CancellationToken,
    ) {
        tracker.spawn(async move {
            tokio::select! {
                reason = self.play(&live, &id, &token) => {
                    if let Some(reason) = reason {
                        tracing::info!(game = %id, %reason, "a house game stopped before its end");
                    }
                }
                () = shutdown.cancelled() => {}
            }
        });
    }

    /// Plays to the end; `Some(reason)` if the strategy or the server stopped it first.
    async fn play(mut self, live: &Arc<LiveGames>, id: &str, token: &str) -> Option<String> {
        let per_request = if self.pace.is_zero() { BATCH } else { 1 };
        let mut observation = self.scratch.take_observation();
        let mut seq = 0u64;
        loop {
            let mut batch: Option<Value> = None;
            let mut outputs = 0;
            let mut stopped = None;
            while outputs < per_request && self.scratch.status() == GameStatus::Running {
                let Some(moves) = self.strategy.moves(&observation) else {
                    stopped = Some(format!("{} stopped before the game ended", self.name));
                    break;
                };
                let parsed = match self.scratch.parse_moves(&moves) {
                    Ok(p) => p,
                    Err(e) => {
                        stopped = Some(format!("{}'s moves do not parse: {e}", self.name));
                        break;
                    }
                };
                let applied = self.scratch.apply(&parsed);
                observation = self.scratch.take_observation();
                if let Some(illegal) = applied.illegal {
                    stopped = Some(format!(
                        "{} made an illegal move: {}",
                        self.name, illegal.detail
                    ));
                    break;
                }
                batch = Some(merge(batch.take(), moves));
                outputs += 1;
            }
            if let Some(moves) = batch {
                match live.apply_moves(id, Some(token), seq, moves).await {
                    Ok(MoveReply::Ok(_)) => seq += 1,
                    Ok(MoveReply::Illegal { detail, .. }) => {
                        return Some(format!("the server refused a move: {detail}"));
                    }
                    Err(MoveError::Finished(_)) => return None,
                    Err(e) => return Some(format!("the server refused a move: {e}")),
                }
            }
            if stopped.is_some() || self.scratch.status() != GameStatus::Running {
                return stopped;
            }
            if self.pace.is_zero() {
                tokio::task::yield_now().await;
            } else {
                tokio::time::sleep(self.pace).await;
            }
        }
    }
}

/// Appends one strategy output to a batch of moves (grid strings concatenate, command lists
/// extend); shared with the tournaments' house entrants.
pub(crate) fn merge(batch: Option<Value>, moves: Value) -> Value {
    match (batch, moves) {
        (None, m) => m,
        (Some(Value::String(mut a)), Value::String(b)) => {
            a.push_str(&b);
            Value::String(a)
        }
        (Some(Value::Array(mut a)), Value::Array(b)) => {
            a.extend(b);
            Value::Array(a)
        }
        (Some(a), b) => {
            // Not expected from the reference strategies: keep both as a list.
            json!([a, b])
        }
    }
}
