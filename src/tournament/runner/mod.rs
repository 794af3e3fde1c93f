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
use super::views::{HandedOutGame, TournamentGameView, TournamentRow, TournamentSummary};
use super::webhook::{WebhookCaller, WebhookRequest};
use crate::game::driver::strategy_for;
use crate::game::engine::{Game, GameStatus};
use crate::house::now_ms;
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

mod players;

use players::{GameFor, replayed};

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

fn parse_spec(record: &TournamentRecord) -> Result<TournamentSpec, StoreError> {
    serde_json::from_value(record.spec.clone())
        .map_err(|e| StoreError::Corrupt(format!("tournament {}: {e}", record.id)))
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
        crate::every(&self.tasks, self.shutdown.clone(), DISCOVER, move || {
            let this = this.clone();
            async move {
                let running = match this.store().running_tournaments().await {
                    Ok(r) => r,
                    Err(e) => {
                        tracing::warn!(error = %e, "cannot list the running tournaments");
                        return;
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
    pub async fn list(&self) -> Result<Vec<TournamentRow>, TournamentError> {
        let rows = self.store().list_tournaments_with_done().await?;
        Ok(rows
            .into_iter()
            .map(|(t, done)| TournamentRow::new(t, done))
            .collect())
    }

    /// `GET /v1/tournaments/{id}`.
    pub async fn summary(&self, id: &str) -> Result<TournamentSummary, TournamentError> {
        let (t, spec, p) = self.load(id).await?;
        Ok(TournamentSummary::new(t, &spec, &p))
    }

    /// `GET /v1/tournaments/{id}/leaderboard`.
    pub async fn leaderboard(&self, id: &str) -> Result<Leaderboard, TournamentError> {
        let (_, spec, _) = self.load(id).await?;
        let outcomes = self.store().tournament_outcomes(id).await?;
        Ok(leaderboard(&spec, &outcomes))
    }

    /// `GET /v1/tournaments/{id}/games`: every game with its state, its ordinary game, its
    /// certified ratio once finished and the reason of a forfeit.
    pub async fn games(&self, id: &str) -> Result<Vec<TournamentGameView>, TournamentError> {
        let (_, spec, _) = self.load(id).await?;
        let outcomes = self.store().tournament_outcomes(id).await?;
        Ok(outcomes
            .into_iter()
            .map(|o| TournamentGameView::new(o.game, o.result.as_ref(), &spec))
            .collect())
    }

    /// `POST /v1/tournaments/{id}/cancel` with the organiser's `token`: stops the
    /// tournament (see [`Store::cancel_tournament`]); its runners here stop at once, those of
    /// other instances at their next look at the store. Returns the summary afterwards.
    pub async fn cancel(
        &self,
        id: &str,
        token: Option<&str>,
    ) -> Result<TournamentSummary, TournamentError> {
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
    ) -> Result<Option<HandedOutGame>, TournamentError> {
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
        Ok(Some(HandedOutGame {
            id: game_id,
            token,
            adversary: record.adversary,
            params: record.params,
            seq: moves.len() as u64,
            observation,
            seed: record.seed,
        }))
    }
}
