//! Hunts on the server (`POST /v1/hunts`): the search for the polygon on which a bundled
//! strategy does worst ([`crate::game::hunt`]), run in the background and followed at
//! `GET /v1/hunts/{id}`.
//!
//! A hunt is bounded: at most [`MAX_HUNT_GAMES`] games, [`HUNT_TIME_LIMIT`] of search, and
//! `--hunts-at-once` hunts running over every instance that shares the store (each takes a
//! core while it runs). Its progress, its best polygon so far and its result live in the
//! store, so that every instance answers for it. The instance running it renews its lease
//! with each progress write; a hunt whose instance stopped is run again, from its spec, by
//! the next instance that finds it stale (a hunt's budget is in games, so it finds the same
//! polygon). At the end the worst polygon is played on this server as a `grid/map@1` game by
//! the strategy (a house game), so that the ratio is also certified as every game's is.

use crate::game::engine::GameSpec;
use crate::game::hunt::{BoxHunt, Family, Hunt, HuntSpec, MAX_BOX_CELLS, Method, Scored};
use crate::game::ratio::Ratio;
use crate::game::strategy::GRID_STRATEGIES;
use crate::house::{HouseGames, HousePlayer, now_ms};
use crate::live::LiveGames;
use crate::store::{HuntRecord, Store, StoreError};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;
use utoipa::ToSchema;

/// The most games one hunt may play.
pub const MAX_HUNT_GAMES: u64 = 20_000;

/// The most cells a hunted polygon may have, and the longest side of a box.
pub const MAX_HUNT_CELLS: u32 = 64;

/// How long one hunt may search; then it stops with the worst polygon found so far.
pub const HUNT_TIME_LIMIT: Duration = Duration::from_secs(300);

/// How often a running hunt's progress is written (and its lease renewed).
const RENEW: Duration = Duration::from_secs(1);

/// A running hunt whose lease is older than this is run again by another instance.
const LEASE: Duration = Duration::from_secs(15);

/// How often an instance looks for stale hunts.
const DISCOVER: Duration = Duration::from_secs(5);

/// Which polygons a hunt looks at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum HuntFamily {
    /// Simple polygons (no holes).
    #[default]
    Simple,
    /// Polygons with holes.
    Holes,
}

/// How a hunt searches.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum HuntMethod {
    /// Local search from random polygons, with restarts.
    #[default]
    Local,
    /// Random polygons only (the baseline).
    Random,
    /// Every polygon of the box, the worst proven (needs `box`, of at most 49 cells).
    Exact,
}

/// A box the polygons must fit in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HuntBox {
    /// Rows, 1 to 64.
    #[serde(deserialize_with = "crate::game::json_int::u32")]
    pub rows: u32,
    /// Columns, 1 to 64.
    #[serde(deserialize_with = "crate::game::json_int::u32")]
    pub cols: u32,
}

/// A hunt to start.
#[derive(Clone, Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateHunt {
    /// The bundled grid strategy: `dfs`, `greedy`, `random`, `smartdfs`, `cellexplore`.
    #[schema(pattern = "^(dfs|greedy|random|smartdfs|cellexplore)$")]
    pub strategy: String,
    /// Simple polygons (the default) or polygons with holes.
    #[serde(default)]
    pub family: HuntFamily,
    /// Local search (the default), random sampling, or the exact search of a box.
    #[serde(default)]
    pub method: HuntMethod,
    /// The most cells a polygon may have, 2 to 64 (default 30; with `exact`, the box's).
    #[serde(default, deserialize_with = "crate::game::json_int::opt_u32")]
    pub cells: Option<u32>,
    /// A box the polygons must fit in; `exact` needs one of at most 49 cells.
    #[serde(rename = "box")]
    pub bounding_box: Option<HuntBox>,
    /// How many polygons to score, 1 to 20 000 (default 2 000); `exact` plays every polygon
    /// of its box instead.
    #[serde(default, deserialize_with = "crate::game::json_int::opt_u64")]
    pub games: Option<u64>,
    /// The seed (default 0): the same request finds the same polygon.
    #[serde(default, deserialize_with = "crate::game::json_int::opt_u64")]
    pub seed: Option<u64>,
}

/// A hunt's request with every default filled.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HuntSpecView {
    /// The strategy.
    pub strategy: String,
    /// The family.
    pub family: HuntFamily,
    /// The method.
    pub method: HuntMethod,
    /// The most cells a polygon may have.
    pub cells: u32,
    /// The box, if any.
    #[serde(rename = "box", skip_serializing_if = "Option::is_none")]
    pub bounding_box: Option<HuntBox>,
    /// The games budget (unused by `exact`).
    pub games: u64,
    /// The seed.
    pub seed: u64,
}

/// A polygon scored: its rows (as `grid/map@1` takes them), the strategy's steps, OPT
/// (proven), their ratio.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HuntPolygon {
    /// `#` blocked, `.` free, `S` the start (the lowest, leftmost cell).
    pub rows: Vec<String>,
    /// Its cells.
    pub cells: u64,
    /// The strategy's moves.
    pub steps: u64,
    /// OPT, proven.
    pub opt: u64,
    /// `steps / opt`, exact.
    pub ratio: Ratio,
}

impl From<&Scored> for HuntPolygon {
    fn from(s: &Scored) -> HuntPolygon {
        HuntPolygon {
            rows: s.rows(),
            cells: s.polygon.len() as u64,
            steps: s.steps,
            opt: s.opt,
            ratio: s.ratio.clone(),
        }
    }
}

/// How far a hunt has come.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HuntProgress {
    /// Games played (polygons scored; for `exact`, the polygons of the box played so far).
    pub games: u64,
    /// For `exact`: nodes of its tree so far (0 otherwise).
    pub nodes: u64,
    /// Milliseconds of search so far.
    pub elapsed_ms: u64,
}

/// What a hunt found.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HuntOutcome {
    /// The worst polygon (shrunk to as few cells as keep its ratio, for the local search).
    pub worst: HuntPolygon,
    /// For `exact` (absent otherwise): whether it is the proven worst of the box (the whole
    /// tree searched, every OPT proven).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub proven_worst: Option<bool>,
    /// The game on this server in which the strategy plays the polygon (a house game of
    /// `grid/map@1`): its result certifies the same ratio. Absent if it could not be
    /// started.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub game: Option<String>,
}

/// A hunt's state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum HuntStatus {
    /// Searching.
    Running,
    /// Its budget is spent: `result` holds what it found.
    Finished,
    /// Stopped at the time limit: `result` holds the worst found until then.
    Stopped,
    /// It could not run: `error` says why.
    Failed,
}

impl HuntStatus {
    fn as_str(self) -> &'static str {
        match self {
            HuntStatus::Running => "running",
            HuntStatus::Finished => "finished",
            HuntStatus::Stopped => "stopped",
            HuntStatus::Failed => "failed",
        }
    }
}

/// What is stored of a hunt beside its spec.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
struct HuntState {
    progress: HuntProgress,
    best: Option<HuntPolygon>,
    result: Option<HuntOutcome>,
    error: Option<String>,
}

/// A hunt as `GET /v1/hunts/{id}` shows it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HuntView {
    /// The id.
    pub id: String,
    /// Its state.
    pub status: HuntStatus,
    /// The request, defaults filled.
    pub spec: HuntSpecView,
    /// How far it has come.
    pub progress: HuntProgress,
    /// The worst polygon so far (as scored, before shrinking), for a live picture; absent
    /// until one is scored.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub best: Option<HuntPolygon>,
    /// What it found, once it is `finished` or `stopped` (absent before).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub result: Option<HuntOutcome>,
    /// Why it `failed` (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// When it was created, unix seconds.
    pub created_at: i64,
}

/// Why a hunt was not started.
#[derive(Debug, thiserror::Error)]
pub enum HuntError {
    /// The request is not one the server runs; the message says what would be.
    #[error("{0}")]
    Invalid(String),
    /// As many hunts as may run are running.
    #[error(
        "{running} {} running, the most this server runs at once: retry later",
        if *running == 1 { "hunt is" } else { "hunts are" }
    )]
    TooMany {
        /// How many are running.
        running: u64,
    },
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// The request checked and its defaults filled, or what is wrong with it.
pub fn validate(req: &CreateHunt) -> Result<HuntSpecView, String> {
    if !GRID_STRATEGIES.contains(&req.strategy.as_str()) {
        return Err(format!(
            "`strategy` must be a bundled grid strategy ({}), not {:?}",
            GRID_STRATEGIES.join(", "),
            req.strategy
        ));
    }
    if let Some(b) = req.bounding_box
        && !(1..=MAX_HUNT_CELLS).contains(&b.rows) | !(1..=MAX_HUNT_CELLS).contains(&b.cols)
    {
        return Err(format!(
            "`box`: rows and columns must be 1 to {MAX_HUNT_CELLS}, not {} x {}",
            b.rows, b.cols
        ));
    }
    let cells = match (req.cells, req.method, req.bounding_box) {
        (Some(c), _, _) => c,
        (None, HuntMethod::Exact, Some(b)) => (b.rows * b.cols).min(MAX_HUNT_CELLS),
        _ => 30,
    };
    if !(2..=MAX_HUNT_CELLS).contains(&cells) {
        return Err(format!(
            "`cells` must be 2 to {MAX_HUNT_CELLS}, not {cells}"
        ));
    }
    if req.method == HuntMethod::Exact {
        match req.bounding_box {
            None => {
                return Err(
                    "`method` exact searches a box: give `box` ({\"rows\": 5, \"cols\": 5})".into(),
                );
            }
            Some(b) if b.rows * b.cols > MAX_BOX_CELLS || b.rows * b.cols < 2 => {
                return Err(format!(
                    "`method` exact takes a box of 2 to {MAX_BOX_CELLS} cells, not {} x {}",
                    b.rows, b.cols
                ));
            }
            Some(_) => {}
        }
    }
    let games = req.games.unwrap_or(2000);
    if !(1..=MAX_HUNT_GAMES).contains(&games) {
        return Err(format!(
            "`games` must be 1 to {MAX_HUNT_GAMES}, not {games}"
        ));
    }
    Ok(HuntSpecView {
        strategy: req.strategy.clone(),
        family: req.family,
        method: req.method,
        cells,
        bounding_box: req.bounding_box,
        games,
        seed: req.seed.unwrap_or(0),
    })
}

/// The hunts this instance runs, and the store they live in.
#[derive(Debug)]
pub struct Hunts {
    live: Arc<LiveGames>,
    house: Arc<HouseGames>,
    shutdown: CancellationToken,
    tasks: TaskTracker,
    instance: String,
    at_once: usize,
    /// The hunts this instance is running, so that it never runs one twice.
    running: Mutex<HashSet<String>>,
}

impl Hunts {
    /// The hunts of the server over `live`'s store; at most `at_once` run over all
    /// instances (0: none may be started).
    pub fn new(
        live: Arc<LiveGames>,
        house: Arc<HouseGames>,
        shutdown: CancellationToken,
        at_once: usize,
    ) -> Arc<Hunts> {
        Arc::new(Hunts {
            live,
            house,
            shutdown,
            tasks: TaskTracker::new(),
            instance: uuid::Uuid::new_v4().simple().to_string(),
            at_once,
            running: Mutex::new(HashSet::new()),
        })
    }

    fn store(&self) -> &Store {
        self.live.store()
    }

    fn lock_running(&self) -> std::sync::MutexGuard<'_, HashSet<String>> {
        self.running.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Starts the hunt `req` for the client at `client`: its first view.
    pub async fn create(
        self: &Arc<Self>,
        req: &CreateHunt,
        client: Option<IpAddr>,
    ) -> Result<HuntView, HuntError> {
        let spec = validate(req).map_err(HuntError::Invalid)?;
        let running = self.store().count_running_hunts().await?;
        if running >= self.at_once as u64 {
            return Err(HuntError::TooMany { running });
        }
        let record = HuntRecord {
            id: uuid::Uuid::new_v4().simple().to_string(),
            spec: serde_json::to_string(&spec).map_err(|e| HuntError::Invalid(e.to_string()))?,
            status: HuntStatus::Running.as_str().into(),
            state: serde_json::to_string(&HuntState::default())
                .map_err(|e| HuntError::Invalid(e.to_string()))?,
            created_at: now_ms() / 1000,
        };
        let client = client.map(|ip| ip.to_string());
        self.store()
            .create_hunt(&record, &self.instance, now_ms(), client.as_deref())
            .await?;
        self.spawn(record.id.clone(), spec);
        Ok(view(&record)?)
    }

    /// The hunt `id` as it stands, if there is one.
    pub async fn get(&self, id: &str) -> Result<Option<HuntView>, StoreError> {
        match self.store().hunt(id).await? {
            Some(record) => Ok(Some(view(&record)?)),
            None => Ok(None),
        }
    }

    /// Runs the hunts nobody runs: on SQLite (this instance's alone) every running hunt at
    /// start, then, on every store, each hunt whose lease goes stale.
    pub async fn resume_all(self: &Arc<Self>) {
        if matches!(self.store(), Store::Sqlite(_)) {
            self.take_over(i64::MAX).await;
        }
        let this = self.clone();
        crate::every(&self.tasks, self.shutdown.clone(), DISCOVER, move || {
            let this = this.clone();
            async move { this.take_over(now_ms() - LEASE.as_millis() as i64).await }
        });
    }

    async fn take_over(self: &Arc<Self>, stale_before_ms: i64) {
        let claims = match self
            .store()
            .claim_stale_hunts(&self.instance, now_ms(), stale_before_ms)
            .await
        {
            Ok(claims) => claims,
            Err(e) => {
                tracing::warn!(error = %e, "cannot look for hunts to take over");
                return;
            }
        };
        for (id, spec) in claims {
            match serde_json::from_str::<HuntSpecView>(&spec) {
                Ok(spec) => self.spawn(id, spec),
                Err(e) => {
                    tracing::warn!(hunt = %id, error = %e, "a stored hunt's spec does not read")
                }
            }
        }
    }

    /// Waits for the hunts this instance runs to stop (after the server's shutdown: they are
    /// left running in the store, for the next instance to take over).
    pub async fn close(&self) {
        self.tasks.close();
        self.tasks.wait().await;
    }

    fn spawn(self: &Arc<Self>, id: String, spec: HuntSpecView) {
        if !self.lock_running().insert(id.clone()) {
            return;
        }
        let this = self.clone();
        self.tasks.spawn(async move {
            this.run(&id, spec).await;
            this.lock_running().remove(&id);
        });
    }

    /// Runs hunt `id` to its end, writing its progress each [`RENEW`].
    async fn run(&self, id: &str, spec: HuntSpecView) {
        let shared = Arc::new(Mutex::new(HuntState::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let mut search = tokio::task::spawn_blocking({
            let (shared, stop, spec) = (shared.clone(), stop.clone(), spec.clone());
            move || search(&spec, &shared, &stop)
        });
        let snapshot =
            |shared: &Mutex<HuntState>| shared.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let found = loop {
            tokio::select! {
                found = &mut search => break found,
                () = self.shutdown.cancelled() => {
                    // Left running in the store: the next instance (or this one restarted)
                    // runs it again.
                    stop.store(true, Ordering::Relaxed);
                    let _ = search.await;
                    return;
                }
                () = tokio::time::sleep(RENEW) => {
                    let state = snapshot(&shared);
                    match self.write(id, HuntStatus::Running, &state).await {
                        Ok(true) => {}
                        // Taken over meanwhile (this instance was thought gone): it is the
                        // other's now.
                        Ok(false) => {
                            stop.store(true, Ordering::Relaxed);
                            let _ = search.await;
                            return;
                        }
                        Err(e) => tracing::warn!(hunt = %id, error = %e, "cannot write a hunt's progress"),
                    }
                }
            }
        };
        let mut state = snapshot(&shared);
        let status = match found {
            Ok(Ok(found)) => {
                state.result = match &found.worst {
                    Some(worst) => Some(HuntOutcome {
                        worst: HuntPolygon::from(worst),
                        proven_worst: found.proven_worst,
                        game: self.replay(id, &spec, worst).await,
                    }),
                    None => None,
                };
                if found.worst.is_none() {
                    state.error = Some(
                        "no polygon was scored (none had a proven OPT and a finished game): \
                         allow more cells or games"
                            .into(),
                    );
                    HuntStatus::Failed
                } else if found.stopped {
                    HuntStatus::Stopped
                } else {
                    HuntStatus::Finished
                }
            }
            Ok(Err(e)) => {
                state.error = Some(e);
                HuntStatus::Failed
            }
            Err(e) => {
                state.error = Some(format!("the search stopped: {e}"));
                HuntStatus::Failed
            }
        };
        // The end is written until the store takes it (or the server stops).
        loop {
            match self.write(id, status, &state).await {
                Ok(_) => break,
                Err(e) => {
                    tracing::warn!(hunt = %id, error = %e, "cannot write a hunt's end");
                    tokio::select! {
                        () = self.shutdown.cancelled() => break,
                        () = tokio::time::sleep(RENEW) => {}
                    }
                }
            }
        }
    }

    async fn write(
        &self,
        id: &str,
        status: HuntStatus,
        state: &HuntState,
    ) -> Result<bool, StoreError> {
        let state = serde_json::to_string(state).map_err(|e| StoreError::Corrupt(e.to_string()))?;
        self.store()
            .update_hunt(id, &self.instance, status.as_str(), &state, now_ms())
            .await
    }

    /// Plays `worst` on this server as a `grid/map@1` house game of the strategy: its id, or
    /// `None` (logged) if the game could not be started.
    async fn replay(&self, id: &str, spec: &HuntSpecView, worst: &Scored) -> Option<String> {
        let params = serde_json::json!({"rows": worst.rows()});
        let game = GameSpec {
            adversary: "grid/map@1".into(),
            params: params.clone(),
            seed: spec.seed,
            max_steps: None,
        };
        let player = match HousePlayer::new(&spec.strategy, &game, 0) {
            Ok(Ok(player)) => player,
            Ok(Err(e)) => {
                tracing::warn!(hunt = %id, error = %e, "cannot replay a hunt's polygon");
                return None;
            }
            Err(e) => {
                tracing::warn!(hunt = %id, error = %e, "cannot replay a hunt's polygon");
                return None;
            }
        };
        let created = self
            .live
            .create(
                "grid/map@1".into(),
                params,
                Some(spec.seed),
                None,
                Some(format!("hunt {id}")),
            )
            .await;
        let created = match created {
            Ok(created) => created,
            Err(e) => {
                tracing::warn!(hunt = %id, error = %e, "cannot create a hunt's replay game");
                return None;
            }
        };
        if let Err(e) = self
            .house
            .start(player, created.id.clone(), created.token)
            .await
        {
            tracing::warn!(hunt = %id, error = %e, "cannot start a hunt's replay game");
        }
        Some(created.id)
    }
}

/// The view of a stored hunt.
fn view(record: &HuntRecord) -> Result<HuntView, StoreError> {
    let corrupt = |e: serde_json::Error| StoreError::Corrupt(format!("hunt {}: {e}", record.id));
    let spec: HuntSpecView = serde_json::from_str(&record.spec).map_err(corrupt)?;
    let state: HuntState = serde_json::from_str(&record.state).map_err(corrupt)?;
    let status = match record.status.as_str() {
        "running" => HuntStatus::Running,
        "finished" => HuntStatus::Finished,
        "stopped" => HuntStatus::Stopped,
        _ => HuntStatus::Failed,
    };
    Ok(HuntView {
        id: record.id.clone(),
        status,
        spec,
        progress: state.progress,
        best: state.best,
        result: state.result,
        error: state.error,
        created_at: record.created_at,
    })
}

/// What a search came to.
struct Found {
    worst: Option<Scored>,
    /// Stopped at the time limit.
    stopped: bool,
    proven_worst: Option<bool>,
}

/// Runs the hunt `spec` (on a blocking thread), keeping `shared` up to date, until its
/// budget, the time limit or `stop`.
fn search(
    spec: &HuntSpecView,
    shared: &Mutex<HuntState>,
    stop: &AtomicBool,
) -> Result<Found, String> {
    let started = Instant::now();
    let deadline = started + HUNT_TIME_LIMIT;
    let family = match spec.family {
        HuntFamily::Simple => Family::Simple,
        HuntFamily::Holes => Family::Holes,
    };
    let bounding_box = spec.bounding_box.map(|b| (b.rows, b.cols));
    let update = |games: u64, nodes: u64, best: Option<&Scored>| {
        let mut state = shared.lock().unwrap_or_else(|e| e.into_inner());
        state.progress = HuntProgress {
            games,
            nodes,
            elapsed_ms: started.elapsed().as_millis() as u64,
        };
        if let Some(best) = best
            && state
                .best
                .as_ref()
                .is_none_or(|b| b.ratio != best.ratio || b.cells != best.polygon.len() as u64)
        {
            state.best = Some(HuntPolygon::from(best));
        }
    };
    let mut timed_out = false;
    let mut keep_going = || {
        if Instant::now() >= deadline {
            timed_out = true;
        }
        !timed_out && !stop.load(Ordering::Relaxed)
    };
    match spec.method {
        HuntMethod::Exact => {
            let hunt = BoxHunt::new(
                &spec.strategy,
                family,
                bounding_box.ok_or("an exact hunt needs a box")?,
                spec.cells as usize,
                spec.seed,
            )
            .map_err(|e| e.to_string())?;
            let report = hunt.search(|r| {
                update(r.polygons, r.nodes, r.worst.as_ref());
                keep_going()
            });
            update(report.polygons, report.nodes, report.worst.as_ref());
            Ok(Found {
                proven_worst: Some(report.exact()),
                stopped: !report.complete,
                worst: report.worst,
            })
        }
        HuntMethod::Local | HuntMethod::Random => {
            let hunt = Hunt::new(HuntSpec {
                strategy: spec.strategy.clone(),
                family,
                max_cells: spec.cells as usize,
                bounding_box,
                games: spec.games,
                seed: spec.seed,
                method: if spec.method == HuntMethod::Random {
                    Method::Random
                } else {
                    Method::Local
                },
            })
            .map_err(|e| e.to_string())?;
            let mut stopped = false;
            let (worst, games) = hunt
                .run(|h| {
                    update(h.games(), 0, h.best());
                    let go = keep_going();
                    stopped |= !go;
                    go
                })
                .map_err(|e| e.to_string())?;
            update(games, 0, None);
            Ok(Found {
                worst,
                stopped,
                proven_worst: None,
            })
        }
    }
}
