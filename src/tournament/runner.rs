//! The tournament service: creates tournaments, plays the entrants the server plays itself
//! (house strategies in process, webhook entrants over HTTP) with bounded concurrency, hands
//! games out to pull entrants, cancels, and resumes running tournaments when the server starts.
//!
//! Several instances on one PostgreSQL database share a tournament: each runs a runner for
//! every running tournament it knows of (it looks for new ones every [`DISCOVER`]), and a game
//! is played by whichever instance claims it first. A claim is renewed while the game is
//! played; one not renewed for [`LEASE`] (its instance died) returns to the pool, and the game
//! continues from its stored moves.

use super::leaderboard::{Leaderboard, leaderboard};
use super::spec::{EntrantKind, TournamentSpec};
use super::webhook::{WebhookCaller, WebhookRequest};
use crate::client::strategy_for;
use crate::game::engine::{Game, GameSpec, GameStatus};
use crate::live::{CreateError, LiveGames, MoveError, MoveReply};
use crate::store::tournaments::{
    Claimant, EntrantRecord, Progress, TournamentGame, TournamentRecord,
};
use crate::store::{GameRecord, MoveRecord, Store, StoreError};
use rand::RngCore;
use serde_json::{Value, json};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use subtle::ConstantTimeEq;
use tokio::sync::Semaphore;
use tokio::task::JoinSet;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

/// How many strategy outputs a house player sends in one move request.
const BATCH: usize = 256;
/// How soon a runner looks for work again when it found none (the wait doubles while it
/// keeps finding none, up to [`DISCOVER`]).
const POLL: Duration = Duration::from_millis(50);
/// How often an instance looks for running tournaments it has no runner for (created by
/// another instance on the same database).
pub const DISCOVER: Duration = Duration::from_secs(1);
/// How long a claim on a game the server plays stays good without being renewed.
pub const LEASE: Duration = Duration::from_secs(30);
/// How often a player renews its claim (well within [`LEASE`]).
const RENEW: Duration = Duration::from_secs(2);

/// Why a tournament request failed.
#[derive(Debug, thiserror::Error)]
pub enum TournamentError {
    /// The spec was refused.
    #[error("{0}")]
    Invalid(String),
    /// No such tournament.
    #[error("there is no tournament {0:?}")]
    NotFound(String),
    /// The entrant token is missing or wrong.
    #[error("this tournament's entrant token is required (Authorization: Bearer <token>)")]
    Unauthorized,
    /// The organiser token is missing or wrong.
    #[error(
        "this tournament's organiser token (the `token` of its creation reply) is required \
         (Authorization: Bearer <token>)"
    )]
    NotOrganiser,
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// A new tournament as the creation reply shows it.
#[derive(Debug)]
pub struct CreatedTournament {
    /// The id.
    pub id: String,
    /// The organiser's secret (shown once).
    pub token: String,
    /// The number of games.
    pub games_total: u64,
    /// `name@version` -> secret, for pull entrants (shown once).
    pub entrant_tokens: HashMap<String, String>,
    /// The same, as `(name@version, secret)` in the order of the spec's entrants.
    pub pull_entrants: Vec<(String, String)>,
}

/// The tournaments of a server.
#[derive(Debug)]
pub struct Tournaments {
    live: Arc<LiveGames>,
    shutdown: CancellationToken,
    tasks: TaskTracker,
    /// This server instance, as its claims name it.
    instance: String,
    /// The tournaments this instance runs, each with the token that stops its runner.
    runners: Mutex<HashMap<String, CancellationToken>>,
    webhooks: WebhookCaller,
    /// Permits for the games this instance plays at once, over every tournament.
    games_at_once: Arc<Semaphore>,
}

fn hash(token: &str) -> [u8; 32] {
    Sha256::digest(token.as_bytes()).into()
}

fn new_token() -> String {
    let mut bytes = [0u8; 24];
    rand::rng().fill_bytes(&mut bytes);
    hex::encode(bytes)
}

fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

fn parse_spec(record: &TournamentRecord) -> Result<TournamentSpec, StoreError> {
    serde_json::from_value(record.spec.clone())
        .map_err(|e| StoreError::Corrupt(format!("tournament {}: {e}", record.id)))
}

/// Appends one strategy output to a batch of moves (grid strings concatenate, command lists
/// extend).
fn merge(batch: Option<Value>, moves: Value) -> Value {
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

/// The game of `record` replayed through `moves`, and the observation of everything seen so
/// far (the observations in between are not taken, so they add up).
fn replayed(record: &GameRecord, moves: &[MoveRecord]) -> Result<(Game, Value), StoreError> {
    let spec = GameSpec {
        adversary: record.adversary.clone(),
        params: record.params.clone(),
        seed: record.seed,
        max_steps: record.max_steps,
    };
    let corrupt = |e: String| StoreError::Corrupt(format!("game {}: {e}", record.id));
    let (mut game, _) = Game::create(&spec).map_err(|e| corrupt(e.to_string()))?;
    for m in moves {
        let parsed = game.parse_moves(&m.moves).map_err(corrupt)?;
        game.apply(&parsed);
    }
    let observation = game.take_observation();
    Ok((game, observation))
}

/// How a server player's game ended, as the tournament records it.
type Ended = (&'static str, Option<String>);

/// A game the server plays, claimed and loaded.
#[derive(Clone, Copy)]
struct ServerGame<'a> {
    /// The tournament id.
    id: &'a str,
    /// The tournament game.
    tg: &'a TournamentGame,
    /// The ordinary game.
    record: &'a GameRecord,
    /// Its stored move requests.
    moves: &'a [MoveRecord],
    /// Its move token.
    token: &'a str,
    /// Cancelled when the player must stop.
    stop: &'a CancellationToken,
}

/// Why no game could be made ready for a tournament game.
enum GameFor {
    /// The game cannot be played (the entrant forfeits it, with this reason).
    Forfeit(String),
    /// The claim was lost while the game was being created (cancelled or taken over).
    ClaimLost,
}

/// Why a server player stopped before its game ended.
enum Stopped {
    /// The server is shutting down, the tournament was cancelled, or the claim was lost.
    Interrupted,
}

impl Tournaments {
    /// The service over `live`; its runners stop when `shutdown` is cancelled. It plays at
    /// most `games_at_once` games itself at once over all tournaments (0: no limit).
    pub fn new(
        live: Arc<LiveGames>,
        shutdown: CancellationToken,
        games_at_once: usize,
    ) -> Arc<Tournaments> {
        let games_at_once = match games_at_once {
            0 => Semaphore::MAX_PERMITS,
            n => n.min(Semaphore::MAX_PERMITS),
        };
        Arc::new(Tournaments {
            games_at_once: Arc::new(Semaphore::new(games_at_once)),
            live,
            shutdown,
            tasks: TaskTracker::new(),
            instance: uuid::Uuid::new_v4().simple().to_string(),
            runners: Mutex::new(HashMap::new()),
            webhooks: WebhookCaller::new(),
        })
    }

    fn store(&self) -> &Store {
        self.live.store()
    }

    fn lock_runners(&self) -> std::sync::MutexGuard<'_, HashMap<String, CancellationToken>> {
        // Single inserts and removes: a poisoned lock still holds a consistent map.
        self.runners.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// This instance's name in the claims it makes.
    pub fn instance(&self) -> &str {
        &self.instance
    }

    /// Waits for the runners after shutdown was cancelled.
    pub async fn close(&self) {
        self.tasks.close();
        self.tasks.wait().await;
    }

    /// Validates, records and starts a tournament.
    pub async fn create(
        self: &Arc<Self>,
        spec: TournamentSpec,
    ) -> Result<CreatedTournament, TournamentError> {
        // Validation builds every cell's game once: keep it off the async threads.
        let spec = tokio::task::spawn_blocking(move || spec.validate())
            .await
            .map_err(|e| TournamentError::Invalid(format!("validation failed: {e}")))?
            .map_err(TournamentError::Invalid)?;
        let id = uuid::Uuid::new_v4().simple().to_string();
        let token = new_token();
        let mut entrant_tokens = HashMap::new();
        let mut pull_entrants = Vec::new();
        let entrants: Vec<EntrantRecord> = spec
            .entrants
            .iter()
            .map(|e| {
                let token_hash = (e.kind == EntrantKind::Pull).then(|| {
                    let t = new_token();
                    let h = hash(&t);
                    pull_entrants.push((e.key(), t.clone()));
                    entrant_tokens.insert(e.key(), t);
                    h
                });
                EntrantRecord {
                    entrant: e.key(),
                    kind: e.kind.as_str().to_string(),
                    token_hash,
                }
            })
            .collect();
        let games: Vec<TournamentGame> = spec
            .slots()
            .into_iter()
            .enumerate()
            .map(|(i, s)| TournamentGame {
                idx: i as u64,
                entrant: spec.entrants[s.entrant].key(),
                kind: spec.entrants[s.entrant].kind.as_str().to_string(),
                cell: s.cell,
                seed: s.seed,
                game_id: None,
                status: "pending".into(),
                reason: None,
                claimed_by: None,
            })
            .collect();
        let record = TournamentRecord {
            id: id.clone(),
            name: spec.name.clone(),
            spec: serde_json::to_value(&spec)
                .map_err(|e| TournamentError::Invalid(e.to_string()))?,
            token_hash: hash(&token),
            status: "running".into(),
            games_total: games.len() as u64,
        };
        self.store()
            .create_tournament(&record, &entrants, &games)
            .await?;
        self.spawn_runner(id.clone(), Arc::new(spec));
        Ok(CreatedTournament {
            id,
            token,
            games_total: games.len() as u64,
            entrant_tokens,
            pull_entrants,
        })
    }

    /// Resumes every running tournament (on server start) and keeps looking for running
    /// tournaments this instance has no runner for. On SQLite, which only this instance
    /// uses, the games the previous run was playing go back to the pool at once; on
    /// PostgreSQL another instance may be playing them, so a game of a dead instance returns
    /// when its claim goes stale. Either way it continues from its stored moves.
    pub async fn resume_all(self: &Arc<Self>) -> Result<(), StoreError> {
        let running = self.store().running_tournaments().await?;
        for id in running {
            if matches!(self.store(), Store::Sqlite(_)) {
                self.store().release_server_games(&id).await?;
            }
            self.join(&id).await?;
        }
        let this = self.clone();
        self.tasks.spawn(async move {
            loop {
                tokio::select! {
                    () = this.shutdown.cancelled() => break,
                    () = tokio::time::sleep(DISCOVER) => {}
                }
                let running = match this.store().running_tournaments().await {
                    Ok(r) => r,
                    Err(e) => {
                        tracing::warn!(error = %e, "cannot list the running tournaments");
                        continue;
                    }
                };
                for id in running {
                    if let Err(e) = this.join(&id).await {
                        tracing::warn!(tournament = %id, error = %e, "cannot join a tournament");
                    }
                }
            }
        });
        Ok(())
    }

    /// Starts a runner for tournament `id` unless this instance has one.
    async fn join(self: &Arc<Self>, id: &str) -> Result<(), StoreError> {
        if self.lock_runners().contains_key(id) {
            return Ok(());
        }
        let Some(record) = self.store().load_tournament(id).await? else {
            return Ok(());
        };
        let spec = parse_spec(&record)?;
        self.spawn_runner(id.to_string(), Arc::new(spec));
        Ok(())
    }

    fn spawn_runner(self: &Arc<Self>, id: String, spec: Arc<TournamentSpec>) {
        let stop = self.shutdown.child_token();
        {
            let mut runners = self.lock_runners();
            if runners.contains_key(&id) {
                return;
            }
            runners.insert(id.clone(), stop.clone());
        }
        let this = self.clone();
        self.tasks.spawn(async move {
            if let Err(e) = this.run(&id, spec, &stop).await {
                tracing::warn!(tournament = %id, error = %e, "tournament runner stopped");
            }
            this.lock_runners().remove(&id);
        });
    }

    async fn run(
        self: &Arc<Self>,
        id: &str,
        spec: Arc<TournamentSpec>,
        stop: &CancellationToken,
    ) -> Result<(), StoreError> {
        let permits = Arc::new(Semaphore::new(spec.concurrency() as usize));
        let mut players = JoinSet::new();
        let mut idle = POLL;
        let result = loop {
            if stop.is_cancelled() {
                break Ok(());
            }
            // Cancelled or finished through another instance (or this one's API).
            match self.store().load_tournament(id).await {
                Ok(Some(t)) if t.status == "running" => {}
                Ok(_) => break Ok(()),
                Err(e) => break Err(e),
            }
            if let Err(e) = self
                .store()
                .sync_tournament_games(
                    id,
                    now_ms(),
                    spec.claim_timeout_ms(),
                    LEASE.as_millis() as i64,
                )
                .await
            {
                break Err(e);
            }
            let mut started = false;
            while let Ok(permit) = permits.clone().try_acquire_owned() {
                // A game needs a place within this tournament and one of the instance's.
                let Ok(instance_permit) = self.games_at_once.clone().try_acquire_owned() else {
                    break;
                };
                match self
                    .store()
                    .claim_tournament_game(id, Claimant::Server, &self.instance, now_ms())
                    .await
                {
                    Ok(Some(game)) => {
                        started = true;
                        self.live.metrics().tournament_games_claimed.inc();
                        let this = self.clone();
                        let spec = spec.clone();
                        let id = id.to_string();
                        let stop = stop.clone();
                        players.spawn(async move {
                            let _permits = (permit, instance_permit);
                            this.play_server_game(&id, &spec, game, &stop).await;
                        });
                    }
                    Ok(None) => break,
                    Err(e) => {
                        tracing::warn!(tournament = %id, error = %e, "cannot claim a game");
                        break;
                    }
                }
            }
            let progress = self.store().tournament_progress(id).await?;
            if players.is_empty() && progress.pending == 0 && progress.playing == 0 {
                self.store().finish_tournament(id).await?;
                break Ok(());
            }
            if started {
                idle = POLL;
                continue;
            }
            // Waiting for pull entrants, for a lost claim's lease or for one of the instance's
            // places: the look after the next gets further apart, up to DISCOVER, so that many
            // waiting tournaments do not keep the store busy with their polls.
            tokio::select! {
                () = stop.cancelled() => {}
                _ = players.join_next(), if !players.is_empty() => idle = POLL,
                () = tokio::time::sleep(idle) => idle = (idle * 2).min(DISCOVER),
            }
        };
        // The players stop at their next move request; a cancelled or finished tournament
        // needs them no more.
        stop.cancel();
        while players.join_next().await.is_some() {}
        result
    }

    /// Plays one game of an entrant the server plays (house or webhook) to its end, or until
    /// it is interrupted, continuing from its stored moves, and records how it ended.
    async fn play_server_game(
        &self,
        id: &str,
        spec: &TournamentSpec,
        game: TournamentGame,
        stop: &CancellationToken,
    ) {
        let outcome = self.try_play_server_game(id, spec, &game, stop).await;
        let store = self.store();
        let written = match outcome {
            Ok(Ok((status, reason))) => {
                store
                    .end_claim(id, game.idx, &self.instance, status, reason.as_deref())
                    .await
            }
            // Back to the pool; if the claim is no longer ours (a cancelled tournament, or a
            // stale claim taken over) nothing changes.
            Ok(Err(Stopped::Interrupted)) => {
                store
                    .end_claim(id, game.idx, &self.instance, "pending", None)
                    .await
            }
            Err(e) => {
                tracing::warn!(tournament = %id, game = game.idx, error = %e, "a game failed; it goes back to the pool");
                tokio::time::sleep(Duration::from_millis(200)).await;
                store
                    .end_claim(id, game.idx, &self.instance, "pending", None)
                    .await
            }
        };
        if let Err(e) = written {
            tracing::warn!(tournament = %id, game = game.idx, error = %e, "cannot record a tournament game");
        }
    }

    /// The ordinary game of tournament game `tg` and a move token for it: created on first
    /// play, else given a fresh token (tokens are not stored, and whoever held the old one
    /// no longer plays it).
    async fn game_for(
        &self,
        id: &str,
        spec: &TournamentSpec,
        tg: &TournamentGame,
    ) -> Result<Result<(String, String), GameFor>, StoreError> {
        if let Some(game_id) = &tg.game_id {
            return match self.live.reissue_token(game_id).await? {
                Some(token) => Ok(Ok((game_id.clone(), token))),
                None => Err(StoreError::Corrupt(format!("game {game_id} is missing"))),
            };
        }
        let Some(cell) = spec.cells.get(tg.cell) else {
            return Ok(Err(GameFor::Forfeit("the cell is not in the spec".into())));
        };
        let created = match self
            .live
            .create(
                cell.adversary.clone(),
                cell.params.clone(),
                Some(tg.seed),
                spec.max_steps_for(&cell.adversary),
                Some(tg.entrant.clone()),
            )
            .await
        {
            Ok(c) => c,
            Err(CreateError::Store(e)) => return Err(e),
            Err(CreateError::Setup(e)) => return Ok(Err(GameFor::Forfeit(e.to_string()))),
        };
        let linked = self
            .store()
            .set_tournament_game(id, tg.idx, &self.instance, &created.id)
            .await?;
        if !linked {
            // Cancelled (or taken over) while the game was being created: nobody plays it.
            return Ok(Err(GameFor::ClaimLost));
        }
        Ok(Ok((created.id, created.token)))
    }

    /// Whether a player may go on: not stopped, and (checked every [`RENEW`]) still holding
    /// its claim, which this renews.
    async fn may_go_on(
        &self,
        id: &str,
        idx: u64,
        stop: &CancellationToken,
        renewed: &mut Instant,
    ) -> Result<bool, StoreError> {
        if stop.is_cancelled() {
            return Ok(false);
        }
        if renewed.elapsed() >= RENEW {
            *renewed = Instant::now();
            return self
                .store()
                .renew_claim(id, idx, &self.instance, now_ms())
                .await;
        }
        Ok(true)
    }

    async fn try_play_server_game(
        &self,
        id: &str,
        spec: &TournamentSpec,
        tg: &TournamentGame,
        stop: &CancellationToken,
    ) -> Result<Result<Ended, Stopped>, StoreError> {
        let forfeit = |reason: String| Ok(Ok(("forfeit", Some(reason))));
        let Some(entrant) = spec.entrants.iter().find(|e| e.key() == tg.entrant) else {
            return forfeit("the entrant is not in the spec".into());
        };
        let (game_id, token) = match self.game_for(id, spec, tg).await? {
            Ok(g) => g,
            Err(GameFor::Forfeit(reason)) => return forfeit(reason),
            Err(GameFor::ClaimLost) => return Ok(Err(Stopped::Interrupted)),
        };
        let Some((record, moves)) = self.store().load_game(&game_id).await? else {
            return Err(StoreError::Corrupt(format!("game {game_id} is missing")));
        };
        let game = ServerGame {
            id,
            tg,
            record: &record,
            moves: &moves,
            token: &token,
            stop,
        };
        let played = match &entrant.kind {
            EntrantKind::House { strategy } => self.play_house(&game, strategy).await?,
            EntrantKind::Webhook { url } => self.play_webhook(&game, spec, url).await?,
            EntrantKind::Pull => {
                return forfeit("a pull entrant's game cannot be played by the server".into());
            }
        };
        let reason = match played {
            Err(stopped) => return Ok(Err(stopped)),
            Ok(reason) => reason,
        };
        let status = self
            .store()
            .load_game(&game_id)
            .await?
            .map(|(r, _)| r.status);
        Ok(Ok(match (status, reason) {
            (Some(GameStatus::Finished), _) => ("finished", None),
            (Some(GameStatus::Truncated), _) => (
                "forfeit",
                Some("the game was truncated at its step limit".into()),
            ),
            (_, Some(r)) => ("forfeit", Some(r)),
            (_, None) => ("forfeit", Some("the game did not end".into())),
        }))
    }

    /// Plays a house strategy on game `record` from its stored `moves`; `Ok(Some(reason))`
    /// when it had to give up.
    async fn play_house(
        &self,
        game: &ServerGame<'_>,
        strategy: &str,
    ) -> Result<Result<Option<String>, Stopped>, StoreError> {
        let ServerGame {
            id,
            tg,
            record,
            moves,
            token,
            stop,
        } = *game;
        let stored_total: u64 = moves.iter().map(|m| m.applied).sum();
        let mut seq = moves.len() as u64;
        let game_spec = GameSpec {
            adversary: record.adversary.clone(),
            params: record.params.clone(),
            seed: record.seed,
            max_steps: record.max_steps,
        };
        // The strategy plays a private copy of the game; what it does is sent to the real one
        // in batches. Moves already stored are replayed on the copy only.
        let (mut scratch, params) = match Game::create(&game_spec) {
            Ok(g) => g,
            Err(e) => return Ok(Ok(Some(e.to_string()))),
        };
        let mut strat = match strategy_for(strategy, &record.adversary, Some(tg.seed)) {
            Ok(s) => s,
            Err(e) => return Ok(Ok(Some(e.to_string()))),
        };
        if let Err(e) = strat.start(&json!({"adversary": record.adversary, "params": params})) {
            return Ok(Ok(Some(e.to_string())));
        }
        let mut observation = scratch.take_observation();
        let mut total = 0u64;
        let mut batch: Option<Value> = None;
        let mut batch_len = 0;
        let mut reason: Option<String> = None;
        let mut renewed = Instant::now();
        loop {
            let running = scratch.status() == GameStatus::Running;
            if running && reason.is_none() {
                match strat.moves(&observation) {
                    None => reason = Some("the strategy stopped before the game ended".into()),
                    Some(m) => match scratch.parse_moves(&m) {
                        Err(e) => reason = Some(format!("the strategy's moves do not parse: {e}")),
                        Ok(parsed) => {
                            let applied = scratch.apply(&parsed);
                            observation = scratch.take_observation();
                            if let Some(illegal) = applied.illegal {
                                reason = Some(format!("illegal move: {}", illegal.detail));
                            } else {
                                total += applied.applied as u64;
                                if total > stored_total {
                                    batch = Some(merge(batch.take(), m));
                                    batch_len += 1;
                                }
                            }
                        }
                    },
                }
            }
            let ended = scratch.status() != GameStatus::Running || reason.is_some();
            if batch.is_some() && (batch_len >= BATCH || ended) {
                if !self.may_go_on(id, tg.idx, stop, &mut renewed).await? {
                    return Ok(Err(Stopped::Interrupted));
                }
                let moves = batch.take().unwrap_or(Value::Null);
                batch_len = 0;
                match self
                    .live
                    .apply_moves(&record.id, Some(token), seq, moves)
                    .await
                {
                    Ok(MoveReply::Ok(_)) => seq += 1,
                    Ok(MoveReply::Illegal { detail, .. }) => {
                        return Ok(Ok(Some(format!("the server refused a move: {detail}"))));
                    }
                    Err(MoveError::Store(e)) => return Err(e),
                    Err(MoveError::Finished(_)) => break,
                    Err(e) => return Ok(Ok(Some(format!("the server refused a move: {e}")))),
                }
            }
            if ended && batch.is_none() {
                break;
            }
            if total.is_multiple_of(1024) {
                tokio::task::yield_now().await;
            }
        }
        Ok(Ok(reason))
    }

    /// Plays a webhook entrant on game `record` from its stored `moves`: each observation is
    /// posted to `url` and the answer applied for the asked `seq` only. `Ok(Some(reason))`
    /// when the game is forfeit.
    async fn play_webhook(
        &self,
        game: &ServerGame<'_>,
        spec: &TournamentSpec,
        url: &str,
    ) -> Result<Result<Option<String>, Stopped>, StoreError> {
        let ServerGame {
            id,
            tg,
            record,
            moves,
            token,
            stop,
        } = *game;
        let (replay, mut observation) = replayed(record, moves)?;
        if replay.status() != GameStatus::Running {
            return Ok(Ok(None));
        }
        let mut seq = moves.len() as u64;
        let resumed = seq > 0;
        let timeout = spec.webhook_timeout();
        let attempts = spec.webhook_attempts();
        loop {
            let request = WebhookRequest {
                tournament: id.to_string(),
                entrant: tg.entrant.clone(),
                game: record.id.clone(),
                adversary: record.adversary.clone(),
                params: record.params.clone(),
                seed: record.seed,
                seq,
                observation,
                resumed: resumed && seq == moves.len() as u64,
            };
            let store = self.store();
            let instance = self.instance.as_str();
            let idx = tg.idx;
            // Every attempt renews the claim first, so a slow endpoint never lets it go stale.
            let asked = self
                .webhooks
                .ask(url, &request, timeout, attempts, move || async move {
                    !stop.is_cancelled()
                        && store
                            .renew_claim(id, idx, instance, now_ms())
                            .await
                            .unwrap_or(false)
                })
                .await;
            let reply = match asked {
                Ok(Some(reply)) => reply,
                Ok(None) => return Ok(Err(Stopped::Interrupted)),
                Err(e) => return Ok(Ok(Some(e.to_string()))),
            };
            if stop.is_cancelled() {
                return Ok(Err(Stopped::Interrupted));
            }
            match self
                .live
                .apply_moves(&record.id, Some(token), seq, reply.moves)
                .await
            {
                Ok(MoveReply::Ok(body)) => {
                    seq = body["seq"].as_u64().unwrap_or(seq + 1);
                    if body["status"] != "running" {
                        return Ok(Ok(None));
                    }
                    observation = body["observation"].clone();
                }
                Ok(MoveReply::Illegal { detail, .. }) => {
                    return Ok(Ok(Some(format!(
                        "the webhook's moves at seq {seq} were illegal: {detail}"
                    ))));
                }
                Err(MoveError::Invalid(e)) => {
                    return Ok(Ok(Some(format!(
                        "the webhook answered nonsense at seq {seq}: its moves do not parse: {e}"
                    ))));
                }
                Err(MoveError::Store(e)) => return Err(e),
                Err(MoveError::Finished(_)) => return Ok(Ok(None)),
                Err(e) => return Ok(Ok(Some(format!("the server refused a move: {e}")))),
            }
        }
    }

    /// The tournament's record, spec and progress.
    async fn load(
        &self,
        id: &str,
    ) -> Result<(TournamentRecord, TournamentSpec, Progress), TournamentError> {
        let record = self
            .store()
            .load_tournament(id)
            .await?
            .ok_or_else(|| TournamentError::NotFound(id.to_string()))?;
        let spec = parse_spec(&record)?;
        let progress = self.store().tournament_progress(id).await?;
        Ok((record, spec, progress))
    }

    /// `GET /v1/tournaments` rows, in one query whatever their number.
    pub async fn list(&self) -> Result<Vec<Value>, TournamentError> {
        let rows = self.store().list_tournaments_with_done().await?;
        Ok(rows
            .into_iter()
            .map(|(t, done)| {
                json!({"id": t.id, "name": t.name, "status": t.status,
                       "games_total": t.games_total, "games_done": done})
            })
            .collect())
    }

    /// `GET /v1/tournaments/{id}`.
    pub async fn summary(&self, id: &str) -> Result<Value, TournamentError> {
        let (t, spec, p) = self.load(id).await?;
        let entrants: Vec<Value> = spec
            .entrants
            .iter()
            .map(|e| {
                let mut v = json!({"entrant": e.key(), "name": e.name, "version": e.version,
                                   "kind": e.kind.as_str()});
                if let EntrantKind::House { strategy } = &e.kind {
                    v["strategy"] = json!(strategy);
                }
                v
            })
            .collect();
        Ok(json!({
            "id": t.id, "name": t.name, "status": t.status, "games_total": t.games_total,
            "games_done": p.done(), "entrants": entrants, "cells": spec.cells,
            "seeds": spec.seeds(), "max_steps": spec.max_steps, "concurrency": spec.concurrency(),
            "progress": {"pending": p.pending, "playing": p.playing, "finished": p.finished,
                         "forfeit": p.forfeit, "cancelled": p.cancelled},
        }))
    }

    /// `GET /v1/tournaments/{id}/leaderboard`.
    pub async fn leaderboard(&self, id: &str) -> Result<Leaderboard, TournamentError> {
        let (_, spec, _) = self.load(id).await?;
        let outcomes = self.store().tournament_outcomes(id).await?;
        Ok(leaderboard(&spec, &outcomes))
    }

    /// `GET /v1/tournaments/{id}/games`: every game with its state, its ordinary game, its
    /// certified ratio once finished and the reason of a forfeit.
    pub async fn games(&self, id: &str) -> Result<Vec<Value>, TournamentError> {
        let (_, spec, _) = self.load(id).await?;
        let outcomes = self.store().tournament_outcomes(id).await?;
        Ok(outcomes
            .into_iter()
            .map(|o| {
                let g = o.game;
                let ratio = match g.status.as_str() {
                    "finished" => o.result.as_ref().and_then(|r| r.get("ratio")).cloned(),
                    _ => None,
                };
                json!({"idx": g.idx, "entrant": g.entrant, "kind": g.kind, "cell": g.cell,
                       "adversary": spec.cells.get(g.cell).map(|c| c.adversary.clone()),
                       "seed": g.seed, "game": g.game_id, "status": g.status,
                       "ratio": ratio, "reason": g.reason})
            })
            .collect())
    }

    /// `POST /v1/tournaments/{id}/cancel` with the organiser's `token`: stops the
    /// tournament (see [`Store::cancel_tournament`]); its runners here stop at once, those of
    /// other instances at their next look at the store. Returns the summary afterwards.
    pub async fn cancel(&self, id: &str, token: Option<&str>) -> Result<Value, TournamentError> {
        let record = self
            .store()
            .load_tournament(id)
            .await?
            .ok_or_else(|| TournamentError::NotFound(id.to_string()))?;
        let token = token.ok_or(TournamentError::NotOrganiser)?;
        if !bool::from(hash(token).ct_eq(&record.token_hash)) {
            return Err(TournamentError::NotOrganiser);
        }
        self.store().cancel_tournament(id).await?;
        if let Some(stop) = self.lock_runners().get(id) {
            stop.cancel();
        }
        self.summary(id).await
    }

    /// `POST /v1/tournaments/{id}/next`: claims a game of the pull entrant holding `token`
    /// that nobody is playing; `None` when none is left for it (or the tournament ended).
    /// A game handed out before comes with a fresh move token: the old holder can no longer
    /// move it.
    pub async fn next_game(
        &self,
        id: &str,
        token: Option<&str>,
    ) -> Result<Option<Value>, TournamentError> {
        let (record, spec, _) = self.load(id).await?;
        let token = token.ok_or(TournamentError::Unauthorized)?;
        let entrant = self
            .store()
            .entrant_by_token(id, &hash(token))
            .await?
            .filter(|e| e.kind == "pull")
            .ok_or(TournamentError::Unauthorized)?;
        if record.status != "running" {
            return Ok(None);
        }
        self.store()
            .sync_tournament_games(
                id,
                now_ms(),
                spec.claim_timeout_ms(),
                LEASE.as_millis() as i64,
            )
            .await?;
        let Some(tg) = self
            .store()
            .claim_tournament_game(
                id,
                Claimant::Pull(&entrant.entrant),
                &self.instance,
                now_ms(),
            )
            .await?
        else {
            return Ok(None);
        };
        self.live.metrics().tournament_games_claimed.inc();
        let (game_id, token) = match self.game_for(id, &spec, &tg).await? {
            Ok(g) => g,
            Err(GameFor::Forfeit(reason)) => return Err(TournamentError::Invalid(reason)),
            Err(GameFor::ClaimLost) => return Ok(None),
        };
        let (record, moves) = self
            .store()
            .load_game(&game_id)
            .await?
            .ok_or_else(|| StoreError::Corrupt(format!("game {game_id} is missing")))?;
        let (_, observation) = replayed(&record, &moves)?;
        Ok(Some(json!({
            "id": game_id, "token": token, "adversary": record.adversary,
            "params": record.params, "seq": moves.len(), "observation": observation,
            "seed": record.seed,
        })))
    }
}
