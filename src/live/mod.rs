//! Live games: the in-memory cache of games being played, one owner per game.
//!
//! Each game sits behind its own async mutex, held across the store write of a move so that a
//! game's requests are applied and made durable strictly in `seq` order; different games never
//! wait for each other. A game not in memory (after a restart, or evicted after a store
//! failure) is rebuilt from the store by replaying its accepted requests.
//!
//! Several instances on one shared store (PostgreSQL) each cache the games they are asked
//! about, and any of them may be asked about any game. The store is the arbiter: a move is
//! stored only if the game still has as many requests stored as the cache had when it applied
//! the move (compared and set in the commit's own statement), so a cache that another instance
//! has overtaken is found out by its own write (or by a first request that only the newer game
//! would accept), brought up to the store, and the request judged again on the game as stored:
//! it gets the reply a single server would give. Bringing a cache up applies only the requests
//! it missed (stored requests never change), so a game played with every request sent to a
//! random instance costs each request a few stored rows, not its whole history; a cache that
//! had applied moves the store refused is reloaded instead. Reads (snapshot, result, picture,
//! the WebSocket's token check) first ask the store how many requests it holds, and bring a
//! cache that is behind up to it. With an SQLite file, which one process serves, the cache is
//! the truth and none of this is paid.
//!
//! By job: `cache` finds, loads, catches up and evicts games; `moves` is the move path
//! ([`LiveGames::apply_batch`]); `requests` holds the rules of one request and the replies'
//! bodies; `tokens` the move tokens; `in_advance` the fixed maps' certificates; `proofs` the proofs of
//! OPT that go on after a result is given; `slots` the
//! running games per client address.

use crate::game::adversary::SetupError;
use crate::game::engine::{Game, GameSpec, GameStatus};
use crate::metrics::Metrics;
use crate::store::{FaultSwitch, GameRecord, Store, StoreError};
use rand::RngCore;
use serde_json::Value;
use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};

mod cache;
mod in_advance;
mod moves;
mod proofs;
mod requests;
mod slots;
mod tokens;

use in_advance::InAdvance;
pub use requests::{
    IllegalMoveFields, IllegalReason, MoveReplyBody, StopReply, replay, stop_of_record, stop_record,
};
use slots::ClientCounts;
pub use slots::{ClaimError, ClientSlot, TooManyGames};

/// A reply to a request of the move path, typed: the HTTP and WebSocket routes write its
/// body (`src/http/`), in-process players (house games, tournaments) read it as it is. The
/// retry of a game's last request is answered with a copy (a move's reveals are inline, the
/// result shared).
#[derive(Clone, Debug, PartialEq)]
pub enum MoveReply {
    /// `200`: the moves were applied.
    Moved(MoveReplyBody),
    /// `200` to a resignation: how the game stopped.
    Stopped(StopReply),
    /// `422 illegal_move`: a prefix was applied (perhaps none); how far the request got.
    Illegal {
        /// A sentence for people.
        detail: String,
        /// The problem's extension members.
        fields: Box<IllegalMoveFields>,
    },
}

impl MoveReply {
    /// Puts `result` in place of the result this reply carries, if it carries one: a better
    /// certificate of OPT proven before the reply went out.
    fn replace_result(&mut self, result: &Arc<Value>) {
        match self {
            MoveReply::Moved(body) if body.result.is_some() => body.result = Some(result.clone()),
            MoveReply::Illegal { fields, .. } if fields.result.is_some() => {
                fields.result = Some((**result).clone());
            }
            MoveReply::Moved(_) | MoveReply::Illegal { .. } | MoveReply::Stopped(_) => {}
        }
    }
}

/// Why a move request was refused.
#[derive(Debug, thiserror::Error)]
pub enum MoveError {
    /// No such game.
    #[error("there is no game {0:?}")]
    NotFound(String),
    /// The token is missing or wrong.
    #[error("this game's token is required to move or resign it (Authorization: Bearer <token>)")]
    Unauthorized,
    /// The game has ended.
    #[error("the game has ended ({0}); its result is at /v1/games/{{id}}/result")]
    Finished(&'static str),
    /// `seq` is not the next one.
    #[error("seq {got} is not the next request number; send seq {expected}")]
    SeqMismatch {
        /// What was sent.
        got: u64,
        /// What the game expects.
        expected: u64,
    },
    /// The moves did not parse.
    #[error("{0}")]
    Invalid(String),
    /// The store could not write; nothing changed.
    #[error("the move could not be stored, so it was not applied: {0}")]
    Store(#[from] StoreError),
}

/// A game in memory with what the protocol needs around it.
#[derive(Debug)]
pub struct LiveGame {
    /// The public id.
    pub id: String,
    /// What determines the game besides its moves (`params` with defaults filled).
    pub spec: GameSpec,
    /// The game itself.
    pub game: Game,
    /// The number of accepted move requests.
    pub seq: u64,
    /// The result, computed once when the game ended.
    pub result: Option<Arc<Value>>,
    token_hash: [u8; 32],
    /// The last accepted request (`seq`, moves) and its reply.
    last: Option<(u64, Value, MoveReply)>,
    /// The certificate of the final polygon, for a game whose polygon is fixed before the
    /// first move, filled by a blocking task while the game is played.
    certified_in_advance: Option<InAdvance>,
}

/// Ends the running games that had no accepted request for `timeout` as `abandoned`, looking
/// every `timeout / 10` (at least each second, at most every 30 s), until `stop`. Each game is
/// ended only if it still has the requests it had when it was found idle, so a game moved
/// meanwhile (on any instance) is left alone; several instances may look at once.
pub async fn expire_idle_games(
    live: Arc<LiveGames>,
    timeout: std::time::Duration,
    stop: tokio_util::sync::CancellationToken,
) {
    let every = (timeout / 10).clamp(
        std::time::Duration::from_secs(1),
        std::time::Duration::from_secs(30),
    );
    let timeout_ms = i64::try_from(timeout.as_millis()).unwrap_or(i64::MAX);
    loop {
        tokio::select! {
            () = stop.cancelled() => return,
            () = tokio::time::sleep(every) => {}
        }
        let before = crate::store::now_ms().saturating_sub(timeout_ms);
        let idle = match live.store.idle_games(before, 256).await {
            Ok(idle) => idle,
            Err(e) => {
                tracing::warn!(error = %e, "could not look for idle games");
                continue;
            }
        };
        for (id, requests) in idle {
            match live.abandon(&id, requests).await {
                Ok(true) => tracing::info!(game = %id, requests, "abandoned: idle for the timeout"),
                Ok(false) => {}
                Err(e) => tracing::warn!(game = %id, error = %e, "could not end an idle game"),
            }
        }
    }
}

/// The registry of live games, backed by the store.
#[derive(Debug)]
pub struct LiveGames {
    store: Store,
    games: Mutex<HashMap<String, Arc<tokio::sync::Mutex<LiveGame>>>>,
    /// Creations in progress per client address (see [`LiveGames::claim_slot`]).
    client_games: ClientCounts,
    /// The most running games one address may have; 0: no limit.
    games_per_client: usize,
    /// Makes writes fail on demand, in tests.
    faults: Option<FaultSwitch>,
    /// Certificates of fixed maps' final polygons by adversary and parameters, shared by
    /// every game on the same map (see [`LiveGames::certify_in_advance`]).
    certified_maps: Mutex<HashMap<String, InAdvance>>,
    /// The server's metrics.
    metrics: Arc<Metrics>,
    /// Proofs of OPT going on after the results they improve were given.
    proofs: Arc<proofs::Proofs>,
    /// This server's name in the store's `health` table.
    instance: String,
    /// The last readiness probe (when it started, its answer), held while one is made.
    last_probe: tokio::sync::Mutex<Option<(std::time::Instant, Result<(), String>)>>,
}

/// How many times a move request is judged again after finding its cached game overtaken by
/// another instance, before it is answered as a conflict to retry.
const STALE_RETRIES: usize = 4;

/// A new game as the creation reply shows it.
#[derive(Debug)]
pub struct Created {
    /// The id.
    pub id: String,
    /// The move token (shown once).
    pub token: String,
    /// The adversary id.
    pub adversary: String,
    /// All parameters, defaults filled.
    pub params: Value,
    /// The first observation.
    pub observation: Value,
    /// `running`, or already ended for a one-cell polygon.
    pub status: GameStatus,
}

impl LiveGames {
    /// An empty registry over `store`.
    pub fn new(store: Store) -> LiveGames {
        let metrics = Arc::new(Metrics::new(store.metrics()));
        let defaults = crate::Limits::default();
        let proofs = Arc::new(proofs::Proofs::new(
            store.clone(),
            metrics.clone(),
            defaults.opt_proofs_at_once,
            defaults.opt_proof_wait,
        ));
        LiveGames {
            proofs,
            store,
            games: Mutex::new(HashMap::new()),
            client_games: ClientCounts::default(),
            games_per_client: 0,
            faults: None,
            certified_maps: Mutex::new(HashMap::new()),
            metrics,
            instance: uuid::Uuid::new_v4().simple().to_string(),
            last_probe: tokio::sync::Mutex::new(None),
        }
    }

    /// The server's metrics.
    pub fn metrics(&self) -> &Arc<Metrics> {
        &self.metrics
    }

    /// Whether the store takes writes now: a write of this instance's `health` row, committed
    /// (and synced) like a move, or why not. Probes that arrive while one is being made wait
    /// for the next and share its answer, so a burst of probes costs one write at a time.
    pub async fn probe(&self) -> Result<(), String> {
        let asked = std::time::Instant::now();
        let mut last = self.last_probe.lock().await;
        // A probe that started after this one was asked has answered it.
        if let Some((started, answer)) = last.as_ref()
            && *started >= asked
        {
            return answer.clone();
        }
        let started = std::time::Instant::now();
        let answer = match self.check_faults() {
            Ok(()) => self.store.probe(&self.instance).await,
            Err(e) => Err(e),
        }
        .map_err(|e| e.to_string());
        *last = Some((started, answer.clone()));
        answer
    }

    /// The registry allowing each client address at most `limit` running games (0: any).
    pub fn with_games_per_client(mut self, limit: usize) -> LiveGames {
        self.games_per_client = limit;
        self
    }

    /// The registry running at most `at_once` proofs of OPT at once after games end (0:
    /// none), the reply that ends a game waiting up to `wait` for its proof.
    pub fn with_opt_proofs(mut self, at_once: usize, wait: std::time::Duration) -> LiveGames {
        self.proofs = Arc::new(proofs::Proofs::new(
            self.store.clone(),
            self.metrics.clone(),
            at_once,
            wait,
        ));
        self
    }

    /// The registry with its writes failing whenever `faults` says so.
    pub fn with_faults(mut self, faults: Option<FaultSwitch>) -> LiveGames {
        self.faults = faults;
        self
    }

    fn check_faults(&self) -> Result<(), StoreError> {
        self.faults.as_ref().map_or(Ok(()), FaultSwitch::check)
    }

    /// Claims a place for one more running game of the client at `ip`, for
    /// [`LiveGames::create_owned`]: the running games the store holds for the address (created
    /// on any instance) and the creations in progress here must leave room. `Ok(None)` when
    /// there is no limit or no address.
    ///
    /// On one instance the limit is exact; instances creating games for one address at the
    /// same moment can each pass it once (each counts the store before the others' games are
    /// in it).
    pub async fn claim_slot(&self, ip: Option<IpAddr>) -> Result<Option<ClientSlot>, ClaimError> {
        let (Some(ip), limit @ 1..) = (ip, self.games_per_client) else {
            return Ok(None);
        };
        // Counted in progress first, so that a concurrent claim here sees this one.
        let slot = {
            let mut counts = self.client_games.lock().unwrap_or_else(|e| e.into_inner());
            *counts.entry(ip).or_insert(0) += 1;
            ClientSlot {
                ip,
                counts: self.client_games.clone(),
            }
        };
        let stored = self.store.count_running_games_of(&ip.to_string()).await?;
        let in_progress = {
            let counts = self.client_games.lock().unwrap_or_else(|e| e.into_inner());
            counts.get(&ip).copied().unwrap_or(1) as u64
        };
        // `in_progress` includes this claim.
        let running = stored + in_progress - 1;
        if running >= limit as u64 {
            return Err(TooManyGames { running, limit }.into());
        }
        Ok(Some(slot))
    }

    /// The store behind the registry.
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// Creates a game, records it, and returns its first observation and token.
    pub async fn create(
        &self,
        adversary: String,
        params: Value,
        seed: Option<u64>,
        max_steps: Option<u64>,
        player: Option<String>,
    ) -> Result<Created, CreateError> {
        self.create_owned(None, adversary, params, seed, max_steps, player)
            .await
    }

    /// [`LiveGames::create`] for the client whose claim is `slot`, given back once the game is
    /// stored (from then on the store counts it).
    pub async fn create_owned(
        &self,
        slot: Option<ClientSlot>,
        adversary: String,
        params: Value,
        seed: Option<u64>,
        max_steps: Option<u64>,
        player: Option<String>,
    ) -> Result<Created, CreateError> {
        let seed = seed.unwrap_or_else(|| rand::rng().next_u64() >> 11);
        let spec = GameSpec {
            adversary,
            params,
            seed,
            max_steps,
        };
        let (mut game, params) = Game::create(&spec)?;
        let spec = GameSpec { params, ..spec };
        let id = uuid::Uuid::new_v4().simple().to_string();
        let (token, token_hash) = tokens::new_token();
        let observation = game.take_observation();
        let status = game.status();
        let result = (status != GameStatus::Running)
            .then(|| game.result())
            .flatten();
        self.check_faults()?;
        let client = slot.as_ref().map(|s| s.ip.to_string());
        self.store
            .create_game_for(
                &GameRecord {
                    id: id.clone(),
                    adversary: spec.adversary.clone(),
                    params: spec.params.clone(),
                    seed,
                    max_steps,
                    token_hash,
                    player,
                    status,
                    result: result.clone(),
                },
                client.as_deref(),
            )
            .await?;
        let created = Created {
            id: id.clone(),
            token,
            adversary: spec.adversary.clone(),
            params: spec.params.clone(),
            observation,
            status,
        };
        let certified_in_advance = (status == GameStatus::Running)
            .then(|| self.certify_in_advance(&spec, &game))
            .flatten();
        let live = LiveGame {
            id: id.clone(),
            spec,
            game,
            seq: 0,
            result: result.map(Arc::new),
            token_hash,
            last: None,
            certified_in_advance,
        };
        self.metrics.game_created(&created.adversary);
        if status != GameStatus::Running {
            self.metrics.game_ended(&created.adversary, status.as_str());
            return Ok(created);
        }
        self.lock_map()
            .insert(id, Arc::new(tokio::sync::Mutex::new(live)));
        Ok(created)
    }
}

/// Why a game could not be created.
#[derive(Debug, thiserror::Error)]
pub enum CreateError {
    /// The adversary or its parameters were refused.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The store could not record it.
    #[error(transparent)]
    Store(#[from] StoreError),
}

#[cfg(test)]
mod tests;
