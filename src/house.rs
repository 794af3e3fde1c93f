//! House games: `POST /v1/games` with `"house": STRATEGY` makes the server play the game
//! itself with a bundled reference strategy, at the pace the request sets, as a tournament's
//! house entrant does. The game is an ordinary game (snapshot, stream, replay, picture,
//! result); this is what the workbench page shows a strategy with.
//!
//! The strategy plays a private copy of the game, whose observations it reads; what it does
//! is sent to the real game through [`LiveGames::apply_moves`], so every watcher sees the
//! moves as any client's. The strategy and pace are stored with the game, and the instance
//! playing it holds a lease on it ([`LEASE`], renewed every [`RENEW`]): when that instance
//! stops (it hands its games back) or dies (its leases go stale), another instance, or the
//! same one restarted, takes the game over within [`DISCOVER`] and continues it from its
//! stored moves: the strategy replays them on its copy and goes on from where it was.

use crate::game::adversary::SetupError;
use crate::game::driver::{JsonStrategy, strategy_for};
use crate::game::engine::{Game, GameSpec, GameStatus};
use crate::live::{LiveGames, MoveError, MoveReply};
use crate::store::{HouseClaim, Store, StoreError};
use serde_json::{Value, json};
use std::collections::HashSet;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

/// The slowest pace a request may ask for, in milliseconds between moves.
pub const MAX_PACE_MS: u64 = 10_000;

/// Strategy outputs sent in one request when there is no pace to keep.
const BATCH: usize = 256;

/// How long a house game's lease stays good without being renewed: after it, the game's
/// instance is taken for dead and another takes the game over.
pub const LEASE: Duration = Duration::from_secs(10);

/// How often the instance playing a house game renews its lease (well within [`LEASE`],
/// whatever the game's pace).
pub const RENEW: Duration = Duration::from_secs(2);

/// How often an instance looks for house games whose lease went stale.
pub const DISCOVER: Duration = Duration::from_secs(1);

/// The most house games one look takes over.
const TAKE_AT_ONCE: u32 = 64;

/// A house strategy ready to play: the strategy, started on the game's parameters, and its
/// private copy of the game.
pub struct HousePlayer {
    strategy: Box<dyn JsonStrategy>,
    scratch: Game,
    name: String,
    pace: Duration,
}

/// Where a house player starts: the game's stored move requests and the moves they applied
/// (both zero for a new game). The strategy replays that many moves on its copy first.
#[derive(Clone, Copy, Debug, Default)]
struct Stored {
    requests: u64,
    applied: u64,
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

    /// The document stored with the game: what another instance needs to play it on.
    fn house(&self) -> Value {
        json!({"strategy": self.name, "pace_ms": self.pace.as_millis() as u64})
    }

    /// The player a stored `house` document describes, for the game of `spec`.
    fn from_stored(house: &Value, spec: &GameSpec) -> Result<HousePlayer, String> {
        let name = house["strategy"]
            .as_str()
            .ok_or("the stored house document names no strategy")?;
        let pace_ms = house["pace_ms"].as_u64().unwrap_or(0);
        HousePlayer::new(name, spec, pace_ms).map_err(|e| e.to_string())?
    }

    /// Plays to the end from `from`; `Some(reason)` if the strategy or the server stopped it
    /// first.
    async fn play(
        mut self,
        live: &Arc<LiveGames>,
        id: &str,
        token: &str,
        from: Stored,
    ) -> Option<String> {
        let per_request = if self.pace.is_zero() { BATCH } else { 1 };
        let mut observation = self.scratch.take_observation();
        let mut seq = from.requests;
        let mut total = 0u64;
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
                total += applied.applied as u64;
                // Moves stored before a takeover were sent already: replayed on the copy only.
                if total > from.applied {
                    batch = Some(merge(batch.take(), moves));
                    outputs += 1;
                }
            }
            if let Some(moves) = batch {
                match live.apply_moves(id, Some(token), seq, moves).await {
                    Ok(MoveReply::Moved(_) | MoveReply::Stopped(_)) => seq += 1,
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
            if self.pace.is_zero() || total <= from.applied {
                tokio::task::yield_now().await;
            } else {
                tokio::time::sleep(self.pace).await;
            }
        }
    }
}

/// The house games of an instance: it plays those it created and takes over those whose
/// lease went stale.
#[derive(Debug)]
pub struct HouseGames {
    live: Arc<LiveGames>,
    shutdown: CancellationToken,
    tasks: TaskTracker,
    /// This instance, as its leases name it.
    instance: String,
    /// The games this instance is playing, so that it never plays one twice.
    playing: Mutex<HashSet<String>>,
}

pub(crate) use crate::store::now_ms;

impl HouseGames {
    /// The house games over `live`; their players stop when `shutdown` is cancelled.
    pub fn new(live: Arc<LiveGames>, shutdown: CancellationToken) -> Arc<HouseGames> {
        Arc::new(HouseGames {
            live,
            shutdown,
            tasks: TaskTracker::new(),
            instance: uuid::Uuid::new_v4().simple().to_string(),
            playing: Mutex::new(HashSet::new()),
        })
    }

    fn store(&self) -> &Store {
        self.live.store()
    }

    fn lock_playing(&self) -> std::sync::MutexGuard<'_, HashSet<String>> {
        // Single inserts and removes: a poisoned lock still holds a consistent set.
        self.playing.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Plays game `id`, just created, with `player` and the game's move `token`: the house
    /// document is stored with the game (with this instance's lease) before the first move.
    pub async fn start(
        self: &Arc<Self>,
        player: HousePlayer,
        id: String,
        token: String,
    ) -> Result<(), StoreError> {
        self.store()
            .set_house(&id, &player.house(), &self.instance, now_ms())
            .await?;
        self.spawn(player, id, token, Stored::default());
        Ok(())
    }

    /// Takes over the house games nobody plays (on server start) and keeps looking for
    /// games whose lease goes stale. On SQLite, which only this instance uses, every running
    /// house game is taken at once; on PostgreSQL, a game another instance plays is taken
    /// only once its lease is stale.
    pub async fn resume_all(self: &Arc<Self>) {
        if matches!(self.store(), Store::Sqlite(_)) {
            // Not fatal: a store opened read-only still serves reads, and the games wait.
            if let Err(e) = self.take_over(i64::MAX).await {
                tracing::warn!(error = %e, "cannot take over the house games");
            }
        }
        let this = self.clone();
        crate::every(&self.tasks, self.shutdown.clone(), DISCOVER, move || {
            let this = this.clone();
            async move {
                let stale_before = now_ms() - LEASE.as_millis() as i64;
                if let Err(e) = this.take_over(stale_before).await {
                    tracing::warn!(error = %e, "cannot look for house games to take over");
                }
            }
        });
    }

    /// Claims the running house games whose lease was renewed before `stale_before_ms`
    /// and plays each from its stored moves.
    async fn take_over(self: &Arc<Self>, stale_before_ms: i64) -> Result<(), StoreError> {
        loop {
            let claims = self
                .store()
                .claim_house_games(&self.instance, now_ms(), stale_before_ms, TAKE_AT_ONCE)
                .await?;
            let full = claims.len() as u32 == TAKE_AT_ONCE;
            for claim in claims {
                if self.lock_playing().contains(&claim.game_id) {
                    continue;
                }
                match self.resume(&claim).await? {
                    Ok(()) => {}
                    Err(reason) => {
                        tracing::warn!(game = %claim.game_id, %reason, "a house game cannot be taken over");
                        self.store()
                            .abandon_house(&claim.game_id, &self.instance)
                            .await?;
                    }
                }
            }
            if !full {
                return Ok(());
            }
        }
    }

    /// Starts playing claimed game `claim` from its stored moves, with a fresh move token
    /// (tokens are never stored, and the old one is no longer anybody's). `Ok(Err(reason))`
    /// when the game cannot be played on (it is given up); a store error leaves the claim to
    /// go stale and be tried again.
    async fn resume(
        self: &Arc<Self>,
        claim: &HouseClaim,
    ) -> Result<Result<(), String>, StoreError> {
        let id = &claim.game_id;
        let Some((record, moves)) = self.store().load_game(id).await? else {
            return Ok(Err("the game is gone".into()));
        };
        if record.status != GameStatus::Running {
            return Ok(Ok(()));
        }
        let player = match HousePlayer::from_stored(&claim.house, &record.spec()) {
            Ok(p) => p,
            Err(reason) => return Ok(Err(reason)),
        };
        let Some(token) = self.live.reissue_token(id).await? else {
            return Ok(Err("the game is gone".into()));
        };
        let from = Stored {
            requests: moves.len() as u64,
            applied: moves.iter().map(|m| m.applied).sum(),
        };
        tracing::info!(game = %id, requests = from.requests, "taking over a house game");
        self.spawn(player, id.clone(), token, from);
        Ok(Ok(()))
    }

    /// Plays game `id` with `player` from `from`, renewing the lease, in a task of its own,
    /// until the game ends, the lease is lost or the server stops.
    fn spawn(self: &Arc<Self>, player: HousePlayer, id: String, token: String, from: Stored) {
        if !self.lock_playing().insert(id.clone()) {
            return;
        }
        let this = self.clone();
        self.tasks.spawn(async move {
            let renew = async {
                loop {
                    tokio::time::sleep(RENEW).await;
                    match this.store().renew_house(&id, &this.instance, now_ms()).await {
                        Ok(true) => {}
                        Ok(false) => return,
                        // Kept playing: the next renewal may get through, and if the lease goes
                        // stale meanwhile the instance that takes over is refused our moves.
                        Err(e) => tracing::warn!(game = %id, error = %e, "a house lease was not renewed"),
                    }
                }
            };
            tokio::select! {
                reason = player.play(&this.live, &id, &token, from) => {
                    if let Some(reason) = reason {
                        tracing::info!(game = %id, %reason, "a house game stopped before its end");
                        if let Err(e) = this.store().abandon_house(&id, &this.instance).await {
                            tracing::warn!(game = %id, error = %e, "a stopped house game was not given up");
                        }
                    }
                }
                () = renew => {
                    tracing::info!(game = %id, "another instance took this house game over");
                }
                () = this.shutdown.cancelled() => {}
            }
            this.lock_playing().remove(&id);
        });
    }

    /// Waits for the players to stop (after `shutdown`), then hands this instance's games
    /// back, so that another instance takes them over at once.
    pub async fn close(&self) {
        self.tasks.close();
        self.tasks.wait().await;
        if let Err(e) = self.store().release_house_games(&self.instance).await {
            tracing::warn!(error = %e, "the house games were not handed back");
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
