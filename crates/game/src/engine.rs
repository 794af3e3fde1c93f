//! One game of any family behind one interface, as the server plays it.
//!
//! A game is fully described by its [`GameSpec`] and the move requests it accepted; the
//! server keeps nothing else, and [`Game::create`] followed by the same [`Game::apply`] calls
//! rebuilds it exactly.

use crate::adversary::{self, AnyGridAdversary, SetupError};
use crate::grid::{self, Dir, GridGame, GridStatus};
use crate::line::{self, LineCommand, LineGame, RayCommand, RaysGame};
use crate::offline::Certificate;
use crate::{AdversaryInfo, Family};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The largest `max_steps` a game may ask for (it bounds the memory of the move log).
pub const MAX_STEPS_LIMIT: u64 = 10_000_000;

/// The most moves one grid request may carry.
pub const MAX_GRID_MOVES_PER_REQUEST: usize = 4096;

/// The most commands one line or rays request may carry.
pub const MAX_LINE_COMMANDS_PER_REQUEST: usize = 1000;

/// Everything that determines a game besides its moves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GameSpec {
    /// The adversary id, e.g. `grid/corridor-2@1`.
    pub adversary: String,
    /// The parameters as given (defaults are filled in by [`Game::create`]).
    pub params: Value,
    /// The seed of any randomness the adversary uses.
    pub seed: u64,
    /// The step limit, if the client set one.
    pub max_steps: Option<u64>,
}

/// How a game stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum GameStatus {
    /// Moves are accepted.
    Running,
    /// The game ended by its own rule.
    Finished,
    /// A cap ended the game before it finished; it has no finite score.
    Truncated,
    /// The player resigned it (`POST /v1/games/{id}/resign`): it has no score.
    Resigned,
    /// Nobody sent a request for the server's idle timeout: it has no score.
    Abandoned,
}

impl GameStatus {
    /// The protocol's status string.
    pub fn as_str(self) -> &'static str {
        match self {
            GameStatus::Running => "running",
            GameStatus::Finished => "finished",
            GameStatus::Truncated => "truncated",
            GameStatus::Resigned => "resigned",
            GameStatus::Abandoned => "abandoned",
        }
    }
}

/// How a running game can be ended by someone other than its own rules.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// Its player resigned it.
    Resigned,
    /// Its player stopped sending requests.
    Abandoned,
}

impl Stop {
    /// The status a game stopped this way ends with.
    pub fn status(self) -> GameStatus {
        match self {
            Stop::Resigned => GameStatus::Resigned,
            Stop::Abandoned => GameStatus::Abandoned,
        }
    }

    /// The stop a stored status names, if it names one.
    pub fn of(status: GameStatus) -> Option<Stop> {
        match status {
            GameStatus::Resigned => Some(Stop::Resigned),
            GameStatus::Abandoned => Some(Stop::Abandoned),
            _ => None,
        }
    }
}

impl From<line::Status> for GameStatus {
    fn from(s: line::Status) -> GameStatus {
        match s {
            line::Status::Running => GameStatus::Running,
            line::Status::Finished => GameStatus::Finished,
            line::Status::Truncated => GameStatus::Truncated,
            line::Status::Resigned => GameStatus::Resigned,
            line::Status::Abandoned => GameStatus::Abandoned,
        }
    }
}

impl From<GridStatus> for GameStatus {
    fn from(s: GridStatus) -> GameStatus {
        match s {
            GridStatus::Running => GameStatus::Running,
            GridStatus::Finished => GameStatus::Finished,
            GridStatus::Truncated => GameStatus::Truncated,
            GridStatus::Resigned => GameStatus::Resigned,
            GridStatus::Abandoned => GameStatus::Abandoned,
        }
    }
}

/// Moves parsed for a game's family, ready to apply.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Moves {
    /// Grid steps.
    Grid(Vec<Dir>),
    /// Line commands.
    Line(Vec<LineCommand>),
    /// Ray excursions.
    Rays(Vec<RayCommand>),
}

impl Moves {
    /// How many moves there are.
    pub fn len(&self) -> usize {
        match self {
            Moves::Grid(m) => m.len(),
            Moves::Line(m) => m.len(),
            Moves::Rays(m) => m.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The first illegal move of a request.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Illegal {
    /// Its index in the request.
    pub index: usize,
    /// The protocol's `reason`, e.g. `blocked`.
    pub reason: &'static str,
    /// A sentence for people.
    pub detail: String,
}

/// What applying a request did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Applied {
    /// How many moves were applied (a prefix of the request).
    pub applied: usize,
    /// The move that stopped the batch, if one did.
    pub illegal: Option<Illegal>,
}

/// A game of any family.
///
/// A game played in ten lines: a 2 x 2 map explored clockwise and back, then scored exactly.
///
/// ```
/// use lowerbound_game::engine::{Game, GameSpec, GameStatus};
/// use serde_json::json;
///
/// let spec = GameSpec {
///     adversary: "grid/map@1".into(),
///     params: json!({"rows": ["S.", ".."]}),
///     seed: 0,
///     max_steps: None,
/// };
/// let (mut game, _params) = Game::create(&spec).unwrap();
/// let moves = game.parse_moves(&json!("ESWN")).unwrap();
/// assert_eq!(game.apply(&moves).applied, 4);
/// assert_eq!(game.status(), GameStatus::Finished);
/// let result = game.result().unwrap();
/// assert_eq!((result["ratio"]["num"].as_i64(), result["opt"]["length"].as_u64()), (Some(1), Some(4)));
/// ```
#[derive(Debug)]
pub enum Game {
    /// A grid exploration game (boxed: its state is several hundred bytes, and the boxes keep
    /// every variant of a live game the same small size).
    Grid(Box<GridGame<AnyGridAdversary>>),
    /// A door on a line (boxed: its state is much larger than a grid game's).
    Line(Box<LineGame>),
    /// A target on one of m rays (boxed likewise).
    Rays(Box<RaysGame>),
}

impl Game {
    /// Sets up the game `spec` describes. Returns the game and its parameters with every
    /// default filled in.
    pub fn create(spec: &GameSpec) -> Result<(Game, Value), SetupError> {
        let info = adversary::find(&spec.adversary)
            .ok_or_else(|| SetupError::UnknownAdversary(spec.adversary.clone()))?;
        if let Some(m) = spec.max_steps
            && !(1..=MAX_STEPS_LIMIT).contains(&m)
        {
            return Err(SetupError::InvalidParams(format!(
                "`max_steps` must be an integer from 1 to {MAX_STEPS_LIMIT}, not {m}"
            )));
        }
        if info.family != Family::Grid && spec.max_steps.is_some() {
            return Err(SetupError::InvalidParams(format!(
                "`max_steps` is the step limit of a grid game; a {} game ends by its own rules \
                 (its command and length limits), so leave `max_steps` out",
                if info.family == Family::Line {
                    "line"
                } else {
                    "ray"
                }
            )));
        }
        match info.family {
            Family::Grid => {
                let setup = adversary::grid_setup(info.id, &spec.params)?;
                let max_steps = spec.max_steps.unwrap_or(setup.default_max_steps);
                let game = GridGame::new(setup.adversary, max_steps);
                Ok((Game::Grid(Box::new(game)), setup.params))
            }
            Family::Line => {
                let game = LineGame::from_json(&spec.params)
                    .map_err(|e| SetupError::InvalidParams(e.to_string()))?;
                let params = game.params().to_json();
                Ok((Game::Line(Box::new(game)), params))
            }
            Family::Rays => {
                let game = RaysGame::from_json(&spec.params)
                    .map_err(|e| SetupError::InvalidParams(e.to_string()))?;
                let params = game.params().to_json();
                Ok((Game::Rays(Box::new(game)), params))
            }
        }
    }

    /// The adversary's registry entry for a game family.
    pub fn family(&self) -> Family {
        match self {
            Game::Grid(_) => Family::Grid,
            Game::Line(_) => Family::Line,
            Game::Rays(_) => Family::Rays,
        }
    }

    /// Parses a request's `moves` for this game's family; the error says what is accepted.
    pub fn parse_moves(&self, moves: &Value) -> Result<Moves, String> {
        match self {
            Game::Grid(_) => {
                let Value::String(s) = moves else {
                    return Err(format!(
                        "`moves` must be a string of the letters N, E, S, W, not {}",
                        json_kind(moves)
                    ));
                };
                if s.is_empty() || s.len() > MAX_GRID_MOVES_PER_REQUEST {
                    return Err(format!(
                        "`moves` must hold 1 to {MAX_GRID_MOVES_PER_REQUEST} letters, not {}",
                        s.len()
                    ));
                }
                grid::parse_moves(s).map(Moves::Grid).map_err(|i| {
                    format!(
                        "`moves` may contain only the letters N, E, S, W; character {i} is {:?}",
                        s[i..].chars().next().unwrap_or('?')
                    )
                })
            }
            Game::Line(g) => {
                check_command_list(
                    moves,
                    r#"{"dir": "+" | "-", "length": "g"} or {"goto": "x"}"#,
                )?;
                g.parse_commands(moves)
                    .map(Moves::Line)
                    .map_err(|e| format!("command {}: {}", e.index, e.reason))
            }
            Game::Rays(g) => {
                check_command_list(moves, r#"{"ray": j, "depth": "f"}"#)?;
                g.parse_commands(moves)
                    .map(Moves::Rays)
                    .map_err(|e| format!("command {}: {}", e.index, e.reason))
            }
        }
    }

    /// Applies parsed moves in order; the first illegal one stops the batch and changes nothing.
    pub fn apply(&mut self, moves: &Moves) -> Applied {
        match (self, moves) {
            (Game::Grid(g), Moves::Grid(m)) => {
                let (applied, err) = g.apply(m);
                Applied {
                    applied,
                    illegal: err.map(|e| Illegal {
                        index: applied,
                        reason: e.reason(),
                        detail: format!("move {applied} ({}) is illegal: {e}", m[applied]),
                    }),
                }
            }
            (Game::Line(g), Moves::Line(m)) => line_applied(g.apply(m)),
            (Game::Rays(g), Moves::Rays(m)) => line_applied(g.apply(m)),
            (game, moves) => panic!(
                "moves of another family applied to a {:?} game: {moves:?}",
                game.family()
            ),
        }
    }

    /// Ends a running game by `stop` (nothing happens to a game that has ended): it keeps
    /// what was played and what the adversary committed, and has no score.
    pub fn stop(&mut self, stop: Stop) {
        if self.status() != GameStatus::Running {
            return;
        }
        match self {
            Game::Grid(g) => g.stop(match stop {
                Stop::Resigned => GridStatus::Resigned,
                Stop::Abandoned => GridStatus::Abandoned,
            }),
            Game::Line(g) => g.stop(line_stop(stop)),
            Game::Rays(g) => g.stop(line_stop(stop)),
        }
    }

    /// How the game stands.
    pub fn status(&self) -> GameStatus {
        match self {
            Game::Grid(g) => g.status().into(),
            Game::Line(g) => g.status().into(),
            Game::Rays(g) => g.status().into(),
        }
    }

    /// The observation since the last call (grid: the cells revealed since then).
    pub fn take_observation(&mut self) -> Value {
        to_json(&self.take_typed_observation())
    }

    /// [`Game::take_observation`], typed.
    pub fn take_typed_observation(&mut self) -> Observation {
        match self {
            Game::Grid(g) => {
                // Copied out, and the game keeps its buffer: a move's few reveals fit in the
                // observation itself, so a reply costs no allocation.
                let revealed = Reveals::from_slice(g.revealed());
                g.clear_revealed();
                let s = g.state();
                Observation::Grid(GridObservation {
                    position: s.position,
                    revealed,
                    steps: s.steps,
                })
            }
            Game::Line(g) => Observation::Line(g.observation()),
            Game::Rays(g) => Observation::Line(g.observation()),
        }
    }

    /// The scored result with its certificate, once the game has ended. This can be costly on
    /// large maps (it certifies OPT); callers compute it once and keep it.
    pub fn result(&self) -> Option<Value> {
        self.result_with(None)
    }

    /// [`Game::result`] with the certificate of [`Game::final_polygon_in_advance`] computed
    /// beforehand, which a finished grid game then uses instead of certifying its polygon.
    pub fn result_with(&self, certified_in_advance: Option<&Certificate>) -> Option<Value> {
        let result = match self {
            Game::Grid(g) => GameResult::Grid(grid::grid_result_with(g, certified_in_advance)?),
            Game::Line(g) => GameResult::Line(g.result()?),
            Game::Rays(g) => GameResult::Rays(g.result()?),
        };
        Some(to_json(&result))
    }

    /// The final polygon of a grid game whose polygon is fixed before the first move (a fixed
    /// map), to be certified while the game is played ([`Game::result_with`]).
    pub fn final_polygon_in_advance(&self) -> Option<grid::Polygon> {
        match self {
            Game::Grid(g) => g.final_polygon_in_advance(),
            Game::Line(_) | Game::Rays(_) => None,
        }
    }

    /// The polygon whose OPT an ended grid game's result certifies (every free cell the
    /// robot revealed, from the start at the origin): what a later, stronger proof of OPT
    /// works on ([`grid::GridResult::with_opt`]). `None` for a running game and off the grid.
    pub fn certified_polygon(&self) -> Option<grid::Polygon> {
        match self {
            Game::Grid(g) if g.status() != grid::GridStatus::Running => Some(g.polygon()),
            Game::Grid(_) | Game::Line(_) | Game::Rays(_) => None,
        }
    }

    /// The family-specific fields of the snapshot (`GET /v1/games/{id}`).
    pub fn snapshot(&self) -> Value {
        to_json(&self.typed_snapshot())
    }

    /// [`Game::snapshot`], typed.
    pub fn typed_snapshot(&self) -> FamilySnapshot {
        match self {
            Game::Grid(g) => {
                let s = g.state();
                let mut known: Vec<grid::Reveal> = s.known.revealed().collect();
                known.sort_by_key(|r| (r.cell.y, r.cell.x));
                let mut visited: Vec<grid::Cell> = s.known.visited().collect();
                visited.sort_by_key(|c| (c.y, c.x));
                FamilySnapshot::Grid {
                    steps: s.steps,
                    position: s.position,
                    known,
                    visited,
                }
            }
            Game::Line(g) => FamilySnapshot::Line {
                observation: g.observation(),
                commands: g.commands().to_vec(),
            },
            Game::Rays(g) => FamilySnapshot::Rays {
                observation: g.observation(),
                commands: g.commands().to_vec(),
            },
        }
    }
}

/// The cells an observation reveals: held inline up to four (what one move reveals), on
/// the heap beyond.
pub type Reveals = smallvec::SmallVec<[grid::Reveal; 4]>;

/// What a grid game shows after a request (protocol `Observation`, grid form).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, utoipa::ToSchema)]
pub struct GridObservation {
    /// The robot's cell.
    pub position: grid::Cell,
    /// The cells revealed since the previous observation (the start's neighbours at first):
    /// each once, free or blocked.
    #[schema(value_type = Vec<grid::Reveal>)]
    pub revealed: Reveals,
    /// Moves made so far.
    pub steps: u64,
}

/// What a game shows after a request (protocol `Observation`): its form is the game's family.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum Observation {
    /// A grid game: the robot's cell, what it has just seen, its steps.
    Grid(GridObservation),
    /// A line or rays game: whether the target was found, and the commands accepted.
    Line(line::Observation),
}

/// The scored result of an ended game with its certificate (protocol `Result`): its form is
/// the game's family.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum GameResult {
    /// A grid game: steps over OPT, with OPT's certificate and the adversary's decisions.
    Grid(grid::GridResult),
    /// A `line/door@1` game.
    Line(line::LineResult),
    /// A `rays/star@1` game.
    Rays(line::RaysResult),
}

/// The family-specific part of a game's snapshot (`GET /v1/games/{id}`).
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum FamilySnapshot {
    /// A grid game: enough to resume exploring.
    Grid {
        /// Moves made so far.
        steps: u64,
        /// The robot's cell.
        position: grid::Cell,
        /// Every revealed cell, row by row from the south.
        known: Vec<grid::Reveal>,
        /// Every visited cell, row by row from the south.
        visited: Vec<grid::Cell>,
    },
    /// A line game: what the searcher saw and the commands it sent.
    Line {
        /// Whether the door was found, and the commands accepted.
        observation: line::Observation,
        /// The commands accepted so far.
        commands: Vec<LineCommand>,
    },
    /// A rays game: what the searcher saw and the excursions it sent.
    Rays {
        /// Whether the target was found, and the commands accepted.
        observation: line::Observation,
        /// The excursions accepted so far.
        commands: Vec<RayCommand>,
    },
}

/// The registry entry of an adversary id, if it exists.
pub fn adversary_info(id: &str) -> Option<&'static AdversaryInfo> {
    adversary::find(id)
}

fn line_stop(stop: Stop) -> line::Status {
    match stop {
        Stop::Resigned => line::Status::Resigned,
        Stop::Abandoned => line::Status::Abandoned,
    }
}

fn to_json(v: &impl Serialize) -> Value {
    serde_json::to_value(v).expect("game values serialise to JSON")
}

fn line_applied((applied, err): (usize, Option<line::IllegalCommand>)) -> Applied {
    Applied {
        applied,
        illegal: err.map(|e| Illegal {
            index: e.index,
            reason: if e.reason.starts_with("game_over") {
                "game_over"
            } else {
                "illegal_command"
            },
            detail: format!("command {} is illegal: {}", e.index, e.reason),
        }),
    }
}

/// Checks that line or rays `moves` is a list of 1 to the allowed number of objects.
fn check_command_list(moves: &Value, shape: &str) -> Result<(), String> {
    match moves {
        Value::Array(list) if !list.is_empty() && list.len() <= MAX_LINE_COMMANDS_PER_REQUEST => {
            Ok(())
        }
        Value::Array(list) => Err(format!(
            "`moves` must list 1 to {MAX_LINE_COMMANDS_PER_REQUEST} commands, not {}",
            list.len()
        )),
        other => Err(format!(
            "`moves` must be a list of commands {shape}, not {}",
            json_kind(other)
        )),
    }
}

fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}
