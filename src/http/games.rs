//! `/v1/games`: create, move, snapshot, result, replay, and the WebSocket.

use super::AppState;
use super::json::{AppJson, AppPath};
use super::problem::ApiError;
use crate::game::adversary::SetupError;
use crate::game::engine::GameStatus;
use crate::game::engine::{FamilySnapshot, GameResult, Observation};
use crate::live::{ClaimError, CreateError, MoveReply, MoveReplyBody, StopReply};
use axum::extract::State;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// The routes of this resource.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(create_game, list_running_games))
        .routes(routes!(get_game))
        .routes(routes!(post_moves))
        .routes(routes!(resign_game))
        .routes(routes!(get_result))
        .routes(routes!(get_replay))
        .routes(routes!(get_picture))
        .routes(routes!(get_picture_png))
}

/// `POST /v1/games` body.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateGame {
    /// The adversary id, e.g. `grid/corridor-2@1` (see `GET /v1/adversaries`).
    pub adversary: String,
    /// The adversary's parameters; missing ones take their defaults.
    #[serde(default)]
    #[schema(value_type = Object)]
    pub params: Value,
    /// The seed of any randomness the adversary uses (chosen by the server if absent).
    #[serde(default, deserialize_with = "crate::game::json_int::opt_u64")]
    pub seed: Option<u64>,
    /// A name for leaderboards and logs.
    pub player: Option<String>,
    /// The step limit of a grid game (default: generous, per adversary); a line or ray game
    /// ends by its own rules and refuses it.
    #[serde(default, deserialize_with = "crate::game::json_int::opt_u64")]
    pub max_steps: Option<u64>,
    /// A bundled strategy the server plays the game with itself (grid: `dfs`, `smartdfs`,
    /// `cellexplore`, `greedy`, `random`; line: `doubling`, `aware`, `optimal`, ...; rays:
    /// `cyclic`). The reply then has no token: nobody else moves in a house game.
    pub house: Option<String>,
    /// Milliseconds between the house strategy's moves (0 to 10 000, default 0: as fast as
    /// the server goes). Only with `house`.
    #[serde(default, deserialize_with = "crate::game::json_int::opt_u64")]
    pub pace_ms: Option<u64>,
}

/// `POST /v1/games/{id}/moves` body.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MoveRequest {
    /// The number of move requests this game has accepted so far (0 for the first).
    #[serde(deserialize_with = "crate::game::json_int::u64")]
    pub seq: u64,
    /// Grid: a string over `N E S W` (at most 4096 letters). Line and rays: a list of commands.
    #[schema(value_type = Moves)]
    pub moves: Value,
}

/// `POST /v1/games`'s reply: the game, its secret and what the robot or searcher sees first.
#[derive(Debug, Serialize, ToSchema)]
pub struct CreatedGame {
    /// The game id.
    pub id: String,
    /// The secret its moves need (`Authorization: Bearer`), shown once; absent for a house
    /// game, which nobody else moves.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub token: Option<String>,
    /// The adversary id.
    pub adversary: String,
    /// All its parameters, defaults filled in.
    #[schema(value_type = Object)]
    pub params: Value,
    /// `running`, or already ended (a one-cell polygon).
    pub status: GameStatus,
    /// Always 0: the number of move requests accepted so far.
    pub seq: u64,
    /// What the game shows before the first move.
    #[schema(value_type = Observation)]
    pub observation: Value,
    /// The server's own strategy and pace, for a house game.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub house: Option<HouseInfo>,
}

/// The strategy the server plays a house game with.
#[derive(Debug, Serialize, ToSchema)]
pub struct HouseInfo {
    /// The bundled strategy.
    pub strategy: String,
    /// Milliseconds between its moves.
    pub pace_ms: u64,
}

/// `GET /v1/games/{id}`: the game as it stands, enough for a client to resume.
#[derive(Debug, Serialize, ToSchema)]
pub struct GameSnapshot {
    /// The game id.
    pub id: String,
    /// The adversary id.
    pub adversary: String,
    /// All its parameters, defaults filled in.
    #[schema(value_type = Object)]
    pub params: Value,
    /// The seed of the adversary's randomness.
    pub seed: u64,
    /// How the game stands.
    pub status: GameStatus,
    /// The number of move requests accepted: the next request's `seq`.
    pub seq: u64,
    /// What the family of the game keeps.
    #[serde(flatten)]
    pub family: FamilySnapshot,
}

/// The first line of a replay: what determines the game besides its moves.
#[derive(Debug, Serialize, ToSchema)]
pub struct ReplayHeader {
    /// The replay format, 1.
    #[schema(minimum = 1, maximum = 1)]
    pub schema: u32,
    /// The adversary id.
    pub adversary: String,
    /// All its parameters, defaults filled in.
    #[schema(value_type = Object)]
    pub params: Value,
    /// The seed.
    pub seed: u64,
    /// The step limit the game was created with.
    #[schema(required)]
    pub max_steps: Option<u64>,
}

/// A replay line per accepted move request, in order.
#[derive(Debug, Serialize, ToSchema)]
pub struct ReplayMoves {
    /// The request's `seq`.
    pub seq: u64,
    /// The moves as sent.
    #[schema(value_type = Moves)]
    pub moves: Value,
    /// How many of them were applied.
    pub applied: u64,
}

/// A replay line for a request that ended the game without moves: a resignation, or the
/// server's idle timeout.
#[derive(Debug, Serialize, ToSchema)]
pub struct ReplayStop {
    /// The request's `seq`.
    pub seq: u64,
    /// How it ended the game: `resigned` or `abandoned`.
    #[schema(pattern = "^(resigned|abandoned)$")]
    pub end: String,
}

/// The last line of an ended game's replay.
#[derive(Debug, Serialize, ToSchema)]
pub struct ReplayEnd {
    /// The result, as `GET /v1/games/{id}/result` shows it.
    #[schema(value_type = GameResult)]
    pub result: Value,
}

/// One line of `GET /v1/games/{id}/replay` (NDJSON): the header, then one line per accepted
/// move request, then the result once the game has ended.
#[derive(Debug, Serialize, ToSchema)]
#[serde(untagged)]
pub enum ReplayLine {
    /// The first line.
    Header(ReplayHeader),
    /// A move request.
    Moves(ReplayMoves),
    /// The request that resigned or abandoned the game.
    Stop(ReplayStop),
    /// The last line of an ended game.
    End(ReplayEnd),
}

/// The moves of a request as JSON Schema states them (`MoveRequest.moves`, a replay's
/// `moves`): what the server parses them from is JSON, kept as it came.
pub struct Moves;

lowerbound_game::schema_from_json!(Moves, "Moves", super::document::moves_schema());

/// The longest player name accepted.
const MAX_PLAYER_LEN: usize = 100;

/// Create a game.
#[utoipa::path(post, path = "/v1/games", tag = "games", request_body = CreateGame,
    responses(
        (status = 201, description = "The game, its secret token (none for a house game: the server plays it) and the first observation", body = CreatedGame,
            headers(("Location" = String, description = "The game's URL, `/v1/games/{id}`"))),
        (status = 400, description = "validation_failed", content_type = "application/problem+json"),
        (status = 404, description = "adversary_not_found", content_type = "application/problem+json"),
        (status = 429, description = "too_many_games: this address has as many running games as it may; or rate_limited", content_type = "application/problem+json"),
    ))]
async fn create_game(
    State(state): State<AppState>,
    extensions: axum::http::Extensions,
    AppJson(req): AppJson<CreateGame>,
) -> Result<Response, ApiError> {
    if req
        .player
        .as_ref()
        .is_some_and(|p| p.chars().count() > MAX_PLAYER_LEN)
    {
        return Err(ApiError::Validation(format!(
            "`player` must be at most {MAX_PLAYER_LEN} characters"
        )));
    }
    // U+0000 fits no PostgreSQL text column: refuse it here, on every backend alike, rather
    // than let the store fail.
    if req.player.as_ref().is_some_and(|p| p.contains('\0')) {
        return Err(ApiError::Validation(
            "`player` must not contain U+0000".to_string(),
        ));
    }
    if req.pace_ms.is_some() && req.house.is_none() {
        return Err(ApiError::Validation(
            "`pace_ms` goes with `house`: it is the pace of the server's own strategy".into(),
        ));
    }
    // A house game's seed is fixed here, so that the strategy's private copy of the game is
    // the game itself.
    let seed = match &req.house {
        Some(_) => Some(req.seed.unwrap_or_else(|| rand::random::<u64>() >> 11)),
        None => req.seed,
    };
    let house = match &req.house {
        None => None,
        Some(name) => {
            let spec = crate::game::engine::GameSpec {
                adversary: req.adversary.clone(),
                params: req.params.clone(),
                seed: seed.unwrap_or_default(),
                max_steps: req.max_steps,
            };
            match crate::house::HousePlayer::new(name, &spec, req.pace_ms.unwrap_or(0)) {
                // Unknown adversaries and bad parameters get their own problems below.
                Err(_) => None,
                Ok(Err(e)) => return Err(ApiError::Validation(format!("`house`: {e}"))),
                Ok(Ok(player)) => Some(player),
            }
        }
    };
    let slot = state
        .live
        .claim_slot(super::limits::client_ip(&extensions))
        .await
        .map_err(|e| match e {
            ClaimError::TooMany(e) => ApiError::TooManyGames(e.to_string()),
            ClaimError::Store(e) => ApiError::from(e),
        })?;
    let created = state
        .live
        .create_owned(
            slot,
            req.adversary,
            req.params,
            seed,
            req.max_steps,
            req.player,
        )
        .await
        .map_err(|e| match e {
            CreateError::Setup(SetupError::UnknownAdversary(id)) => ApiError::AdversaryNotFound(
                format!("there is no adversary {id:?}; GET /v1/adversaries lists them"),
            ),
            CreateError::Setup(SetupError::InvalidParams(detail)) => ApiError::Validation(detail),
            CreateError::Store(e) => ApiError::from(e),
        })?;
    let location = format!("/v1/games/{}", created.id);
    let mut body = CreatedGame {
        id: created.id.clone(),
        token: Some(created.token.clone()),
        adversary: created.adversary,
        params: created.params,
        status: created.status,
        seq: 0,
        observation: created.observation,
        house: None,
    };
    if let (Some(player), Some(strategy)) = (house, req.house) {
        body.token = None;
        body.house = Some(HouseInfo {
            strategy,
            pace_ms: req.pace_ms.unwrap_or(0),
        });
        state.house.start(player, created.id, created.token).await?;
    }
    let mut response = (StatusCode::CREATED, axum::Json(body)).into_response();
    if let Ok(v) = HeaderValue::from_str(&location) {
        response.headers_mut().insert(header::LOCATION, v);
    }
    Ok(response)
}

/// The bearer token of a request, if it has one.
pub(super) fn bearer(headers: &HeaderMap) -> Option<&str> {
    headers
        .get(header::AUTHORIZATION)?
        .to_str()
        .ok()?
        .strip_prefix("Bearer ")
        .map(str::trim)
}

/// The request's bearer token, if it has one: read from the `Authorization` header alone,
/// without the copy of every header that the `HeaderMap` extractor makes (this is on the path
/// of every move).
pub(super) struct Bearer(Option<String>);

impl<S: Send + Sync> axum::extract::FromRequestParts<S> for Bearer {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        _state: &S,
    ) -> Result<Self, Self::Rejection> {
        Ok(Bearer(bearer(&parts.headers).map(str::to_string)))
    }
}

/// Submit moves.
#[utoipa::path(post, path = "/v1/games/{id}/moves", tag = "games", request_body = MoveRequest,
    params(("id" = String, Path, description = "The game id")),
    security(("bearer" = [])),
    responses(
        (status = 200, description = "The moves were applied", body = MoveReplyBody),
        (status = 401, description = "unauthorized", content_type = "application/problem+json"),
        (status = 409, description = "seq_mismatch, with expected_seq", content_type = "application/problem+json"),
        (status = 410, description = "game_finished", content_type = "application/problem+json"),
        (status = 422, description = "illegal_move: a prefix was applied", content_type = "application/problem+json"),
        (status = 503, description = "store_unavailable: nothing was applied", content_type = "application/problem+json"),
    ))]
async fn post_moves(
    State(state): State<AppState>,
    AppPath(id): AppPath<String>,
    Bearer(token): Bearer,
    AppJson(req): AppJson<MoveRequest>,
) -> Result<Response, ApiError> {
    let reply = state
        .live
        .apply_batch(&id, token.as_deref(), vec![(req.seq, req.moves)])
        .await
        .pop()
        .expect("one reply per request")
        .map_err(ApiError::from)?;
    match reply {
        MoveReply::Moved(body) => Ok(json_reply(&body)),
        MoveReply::Stopped(body) => Ok(json_reply(&body)),
        MoveReply::Illegal { detail, fields } => Err(ApiError::IllegalMove { detail, fields }),
    }
}

/// A reply of the move path as the bytes of its JSON body (the HTTP body, and the WebSocket
/// frame built around it).
pub(super) fn reply_bytes(body: &impl Serialize) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(160);
    serde_json::to_writer(&mut bytes, body).expect("a reply serialises");
    bytes
}

/// A `200` JSON response with `body`.
fn json_reply(body: &impl Serialize) -> Response {
    (
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json"),
        )],
        reply_bytes(body),
    )
        .into_response()
}

/// `?status=running`: which games to list.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
struct GamesQuery {
    /// Only `running`: the running games created from the caller's address. (Read only to
    /// refuse any other value.)
    #[allow(dead_code)]
    #[param(inline)]
    status: ListedStatus,
}

/// The games a listing holds: only running ones can be listed.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
enum ListedStatus {
    /// Running games.
    Running,
}

/// One running game in `GET /v1/games?status=running`.
#[derive(Debug, Serialize, ToSchema)]
pub struct RunningGame {
    /// The game id.
    pub id: String,
    /// The adversary id.
    pub adversary: String,
    /// When it was created, unix seconds.
    pub created_at: i64,
}

/// `GET /v1/games?status=running`'s reply.
#[derive(Debug, Serialize, ToSchema)]
pub struct RunningGames {
    /// The running games created from this address (behind a trusted proxy: the client's),
    /// oldest first; resign those left behind to free their places.
    pub games: Vec<RunningGame>,
}

/// The most games one listing holds.
const MAX_LISTED_GAMES: i64 = 10_000;

/// List the running games created from the caller's address: those that count against its
/// `--live-games-per-client` (the 429 `too_many_games` points here). No token is shown: a
/// game's token is known only to whoever created it.
#[utoipa::path(get, path = "/v1/games", tag = "games", params(GamesQuery),
    responses((status = 200, description = "The caller's running games", body = RunningGames)))]
async fn list_running_games(
    State(state): State<AppState>,
    extensions: axum::http::Extensions,
    super::json::AppQuery(_query): super::json::AppQuery<GamesQuery>,
) -> Result<axum::Json<RunningGames>, ApiError> {
    let games = match super::limits::client_ip(&extensions) {
        Some(ip) => state
            .live
            .store()
            .running_games_of(&ip.to_string(), MAX_LISTED_GAMES)
            .await?
            .into_iter()
            .map(|(id, adversary, created_at)| RunningGame {
                id,
                adversary,
                created_at,
            })
            .collect(),
        None => Vec::new(),
    };
    Ok(axum::Json(RunningGames { games }))
}

/// Resign the game: it ends `resigned`, with a result that has no ratio (the polygon seen so
/// far, the decisions and the steps; a line or rays game's certificate), and gives its place
/// among the address's running games back. Resigning it again answers the same.
#[utoipa::path(post, path = "/v1/games/{id}/resign", tag = "games",
    params(("id" = String, Path, description = "The game id")),
    security(("bearer" = [])),
    responses(
        (status = 200, description = "The game is resigned", body = StopReply),
        (status = 401, description = "unauthorized", content_type = "application/problem+json"),
        (status = 404, description = "game_not_found", content_type = "application/problem+json"),
        (status = 410, description = "game_finished: the game ended otherwise (finished, truncated or abandoned)", content_type = "application/problem+json"),
        (status = 503, description = "store_unavailable: nothing was applied", content_type = "application/problem+json"),
    ))]
async fn resign_game(
    State(state): State<AppState>,
    AppPath(id): AppPath<String>,
    Bearer(token): Bearer,
) -> Result<Response, ApiError> {
    match state
        .live
        .resign(&id, token.as_deref())
        .await
        .map_err(ApiError::from)?
    {
        MoveReply::Stopped(body) => Ok(json_reply(&body)),
        MoveReply::Moved(_) | MoveReply::Illegal { .. } => Err(ApiError::Internal(
            "a resignation was answered as a move".into(),
        )),
    }
}

/// Fetches a live game or answers 404.
async fn live_game(
    state: &AppState,
    id: &str,
) -> Result<std::sync::Arc<tokio::sync::Mutex<crate::live::LiveGame>>, ApiError> {
    state
        .live
        .get_current(id)
        .await
        .map_err(ApiError::from)?
        .ok_or_else(|| ApiError::GameNotFound(id.to_string()))
}

/// A snapshot of the game, enough for a client to resume.
#[utoipa::path(get, path = "/v1/games/{id}", tag = "games",
    params(("id" = String, Path, description = "The game id")),
    responses(
        (status = 200, description = "The snapshot", body = GameSnapshot),
        (status = 404, description = "game_not_found", content_type = "application/problem+json"),
    ))]
async fn get_game(
    State(state): State<AppState>,
    AppPath(id): AppPath<String>,
) -> Result<Response, ApiError> {
    let handle = live_game(&state, &id).await?;
    let live = handle.lock().await;
    let body = GameSnapshot {
        id: live.id.clone(),
        adversary: live.spec.adversary.clone(),
        params: live.spec.params.clone(),
        seed: live.spec.seed,
        status: live.game.status(),
        seq: live.seq,
        family: live.game.typed_snapshot(),
    };
    drop(live);
    Ok(axum::Json(body).into_response())
}

/// The certified result of an ended game.
///
/// A grid result whose OPT was not proven when the game ended (`opt.exact: false`; the
/// ending reply waits for the proof up to the server's `--opt-proof-wait`, 2 s by default)
/// changes once more if the proof, which goes on in the background, succeeds: from then on
/// this route, the replay and the leaderboards show the exact OPT and its ratio. Nothing
/// else in a result ever changes.
#[utoipa::path(get, path = "/v1/games/{id}/result", tag = "games",
    params(("id" = String, Path, description = "The game id")),
    responses(
        (status = 200, description = "The result with its certificate", body = GameResult),
        (status = 404, description = "game_not_found", content_type = "application/problem+json"),
        (status = 409, description = "game_running", content_type = "application/problem+json"),
    ))]
async fn get_result(
    State(state): State<AppState>,
    AppPath(id): AppPath<String>,
) -> Result<Response, ApiError> {
    match state.live.result(&id).await.map_err(ApiError::from)? {
        None => Err(ApiError::GameNotFound(id)),
        Some(None) => Err(ApiError::GameRunning),
        Some(Some(r)) => Ok(axum::Json((*r).clone()).into_response()),
    }
}

/// The game's replay as NDJSON: a header, one line per accepted move request, the result.
#[utoipa::path(get, path = "/v1/games/{id}/replay", tag = "games",
    params(("id" = String, Path, description = "The game id")),
    responses(
        (status = 200, description = "NDJSON: one JSON document per line, each a `ReplayLine` (the header, one line per accepted move request, the result once ended)", content_type = "application/x-ndjson", body = String),
        (status = 404, description = "game_not_found", content_type = "application/problem+json"),
    ))]
async fn get_replay(
    State(state): State<AppState>,
    AppPath(id): AppPath<String>,
) -> Result<Response, ApiError> {
    let (record, moves) = state
        .live
        .store()
        .load_game(&id)
        .await
        .map_err(ApiError::from)?
        .ok_or_else(|| ApiError::GameNotFound(id.clone()))?;
    let mut out = Vec::new();
    let mut line = |l: ReplayLine| {
        serde_json::to_writer(&mut out, &l).expect("a replay line serialises");
        out.push(b'\n');
    };
    line(ReplayLine::Header(ReplayHeader {
        schema: 1,
        adversary: record.adversary,
        params: record.params,
        seed: record.seed,
        max_steps: record.max_steps,
    }));
    for m in moves {
        line(match crate::live::stop_of_record(&m.moves) {
            Some(stop) => ReplayLine::Stop(ReplayStop {
                seq: m.seq,
                end: stop.status().as_str().to_string(),
            }),
            None => ReplayLine::Moves(ReplayMoves {
                seq: m.seq,
                moves: m.moves,
                applied: m.applied,
            }),
        });
    }
    if record.status != GameStatus::Running
        && let Some(result) = record.result
    {
        line(ReplayLine::End(ReplayEnd { result }));
    }
    Ok((
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/x-ndjson"),
        )],
        out,
    )
        .into_response())
}

/// The longest parameter list shown in a picture's title.
const MAX_TITLE_PARAMS: usize = 48;

/// A picture of the game as it stands: a grid game's map with the robot's path (and, once
/// ended, the witness tour), a line or rays game's excursions with the target.
#[utoipa::path(get, path = "/v1/games/{id}/picture.svg", tag = "games",
    params(("id" = String, Path, description = "The game id")),
    responses(
        (status = 200, description = "An SVG picture", content_type = "image/svg+xml", body = String),
        (status = 404, description = "game_not_found", content_type = "application/problem+json"),
    ))]
async fn get_picture(
    State(state): State<AppState>,
    AppPath(id): AppPath<String>,
) -> Result<Response, ApiError> {
    let handle = live_game(&state, &id).await?;
    let live = handle.lock().await;
    let params = live.spec.params.to_string();
    let title = if params.len() <= MAX_TITLE_PARAMS {
        format!("{} {params}", live.spec.adversary)
    } else {
        live.spec.adversary.clone()
    };
    let svg = crate::render::game_svg(&live.game, &title, live.result.as_deref());
    drop(live);
    Ok(svg_response(svg))
}

/// The most pixels a PNG picture may have (4096 x 4096): rasterising is work the server does
/// for anyone who asks, so it is bounded.
pub const MAX_PNG_PIXELS: u64 = 1 << 24;

/// `?scale=S` for the PNG picture: its schema for the document. The query is read by hand
/// ([`png_scale`]), so that a bad value gets a problem that says what is accepted.
#[allow(dead_code)]
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct PngQuery {
    /// Pixels per SVG unit, 0.25 to 4 (default 1).
    #[param(minimum = 0.25, maximum = 4.0)]
    pub scale: Option<f64>,
}

/// The picture of `GET /v1/games/{id}/picture.svg` as a PNG (rasterised by the server, with
/// its fonts), `scale` pixels per SVG unit.
#[utoipa::path(get, path = "/v1/games/{id}/picture.png", tag = "games",
    params(("id" = String, Path, description = "The game id"), PngQuery),
    responses(
        (status = 200, description = "A PNG picture", content_type = "image/png", body = Vec<u8>),
        (status = 400, description = "validation_failed: a scale outside 0.25 to 4, or a picture over 16 777 216 pixels", content_type = "application/problem+json"),
        (status = 404, description = "game_not_found", content_type = "application/problem+json"),
    ))]
async fn get_picture_png(
    State(state): State<AppState>,
    AppPath(id): AppPath<String>,
    axum::extract::RawQuery(query): axum::extract::RawQuery,
) -> Result<Response, ApiError> {
    let scale = png_scale(query.as_deref())?;
    let handle = live_game(&state, &id).await?;
    let live = handle.lock().await;
    let svg = crate::render::game_svg(&live.game, &live.spec.adversary, live.result.as_deref());
    drop(live);
    let png = tokio::task::spawn_blocking(move || {
        crate::render::svg_to_png_bounded(&svg, scale as f32, MAX_PNG_PIXELS)
    })
    .await
    .map_err(|e| ApiError::Internal(format!("the PNG task failed: {e}")))?
    .map_err(|e| match e {
        crate::render::PngError::Size(w, h) => ApiError::Validation(format!(
            "at scale {scale} the picture would be {w} x {h} pixels, more than the {MAX_PNG_PIXELS} \
             a PNG may have: ask for a smaller scale, or for the SVG"
        )),
        other => ApiError::Internal(other.to_string()),
    })?;
    Ok((
        [
            (header::CONTENT_TYPE, HeaderValue::from_static("image/png")),
            (header::CACHE_CONTROL, HeaderValue::from_static("no-store")),
        ],
        png,
    )
        .into_response())
}

/// The `scale` of a PNG request's query, or why it is refused.
fn png_scale(query: Option<&str>) -> Result<f64, ApiError> {
    let mut scale = 1.0;
    for pair in query.unwrap_or("").split('&').filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
        if key != "scale" {
            return Err(ApiError::Validation(format!(
                "unknown query parameter {key:?}: the PNG picture takes only `scale`"
            )));
        }
        scale = match value.parse::<f64>() {
            Ok(v) if (0.25..=4.0).contains(&v) => v,
            _ => {
                return Err(ApiError::Validation(format!(
                    "`scale` must be a number from 0.25 to 4, not {value:?}"
                )));
            }
        };
    }
    Ok(scale)
}

/// An SVG picture as the answer: drawn from live state, so never cached.
pub(super) fn svg_response(svg: String) -> Response {
    (
        [
            (
                header::CONTENT_TYPE,
                HeaderValue::from_static("image/svg+xml"),
            ),
            (header::CACHE_CONTROL, HeaderValue::from_static("no-store")),
        ],
        svg,
    )
        .into_response()
}
