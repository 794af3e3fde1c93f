//! The grid exploration game: a short-sighted robot on the square grid.
//!
//! The robot stands on a free cell and sees only whether its four neighbours are free. Every
//! move costs 1 and must enter a free cell. The game ends by itself when every free cell the
//! robot has seen is visited and the robot is back on the start; an adversary
//! ([`GridAdversary`]) decides the status of each cell the first time the robot sees it.
//!
//! The engine is deterministic: the same adversary, parameters and moves give the same game.

mod cell;
pub mod generate;
pub mod generate_holes;
mod polygon;
mod result;
pub mod sinuosity;

pub use cell::{Cell, Dir, moves_to_string, parse_moves};
pub use generate::{default_start, random_simple_polygon};
pub use polygon::{CellMap, CellSet, Drawing, Polygon};
pub use result::{GridResult, OptCertificate, PolygonSummary, grid_result};
pub use sinuosity::{Sinuosity, sinuosity, sinuosity_cw};

use serde::{Deserialize, Serialize};
use std::fmt;

/// A reason the adversary gives for what it built, pointing to a construction step of the spec.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Decision {
    /// The step count at which the decision was taken (0 = before the first move).
    pub step: u64,
    /// A stable code such as `corridor.case1`, named in the adversary's spec.
    pub code: String,
    /// A sentence for people: what was decided, where, and why.
    pub detail: String,
}

/// One revealed cell as the protocol shows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Reveal {
    /// The cell.
    pub cell: Cell,
    /// Whether it is free (the robot may enter it).
    pub free: bool,
}

/// Everything the robot has learned so far, and where it has been.
///
/// Stored densely in chunks of 16 x 16 cells, each three 256-bit maps (revealed, free,
/// visited), found through a hash map of chunk coordinates with a one-entry cache of the chunk
/// last written. A robot's knowledge is always near where it walked, so almost every lookup
/// hits the cache; and unlike one bitmap over the bounding box, memory stays proportional to
/// the cells seen even on polygons that wander diagonally (a staircase has a bounding box
/// quadratic in its length).
///
/// The fields are kept small (u32 counts, a sentinel instead of an `Option`): the knowledge is
/// inline in every grid game.
#[derive(Clone, Debug)]
pub struct Knowledge {
    /// The chunks, in the order they were first touched.
    chunks: Vec<Chunk>,
    /// Chunk coordinates to their index in `chunks`.
    index: rustc_hash::FxHashMap<ChunkKey, u32>,
    /// The chunk last written, so that the next access near it skips the hash; [`NO_CHUNK`]
    /// before the first write.
    last_key: ChunkKey,
    /// The index in `chunks` of `last_key`.
    last_index: u32,
    revealed_count: u32,
    visited_count: u32,
    /// Revealed free cells not yet visited; zero (with the robot home) ends the game.
    unvisited_free: u32,
}

/// A key no chunk has (chunk coordinates are cell coordinates divided by 16).
const NO_CHUNK: ChunkKey = (i32::MIN, i32::MIN);

impl Default for Knowledge {
    fn default() -> Knowledge {
        Knowledge {
            chunks: Vec::new(),
            index: Default::default(),
            last_key: NO_CHUNK,
            last_index: 0,
            revealed_count: 0,
            visited_count: 0,
            unvisited_free: 0,
        }
    }
}

/// Coordinates of a chunk: a cell's coordinates divided by 16, rounded down.
type ChunkKey = (i32, i32);

/// The side of a chunk is `1 << CHUNK_SHIFT` cells.
const CHUNK_SHIFT: i32 = 4;
const CHUNK_MASK: i32 = (1 << CHUNK_SHIFT) - 1;

/// 16 x 16 cells, bit `16 y + x` of each map for the cell at `(x, y)` inside the chunk.
#[derive(Clone, Debug)]
struct Chunk {
    key: ChunkKey,
    revealed: [u64; 4],
    free: [u64; 4],
    visited: [u64; 4],
}

/// Where a cell lives: its chunk, the word of a map and the bit in it.
#[inline]
fn locate(cell: Cell) -> (ChunkKey, usize, u64) {
    let key = (cell.x >> CHUNK_SHIFT, cell.y >> CHUNK_SHIFT);
    let bit = (((cell.y & CHUNK_MASK) << CHUNK_SHIFT) | (cell.x & CHUNK_MASK)) as usize;
    (key, bit >> 6, 1u64 << (bit & 63))
}

impl Chunk {
    /// The cells whose bit is set in `map` (one of this chunk's maps).
    fn cells(&self, map: &[u64; 4]) -> impl Iterator<Item = Cell> + '_ {
        let (kx, ky) = self.key;
        let map = *map;
        (0..4).flat_map(move |w| {
            let mut bits = map[w];
            std::iter::from_fn(move || {
                if bits == 0 {
                    return None;
                }
                let b = bits.trailing_zeros() as i32 + 64 * w as i32;
                bits &= bits - 1;
                Some(Cell::new(
                    (kx << CHUNK_SHIFT) | (b & CHUNK_MASK),
                    (ky << CHUNK_SHIFT) | (b >> CHUNK_SHIFT),
                ))
            })
        })
    }
}

impl Knowledge {
    /// The chunk holding cells of `key`, if any was written.
    #[inline(always)]
    fn chunk(&self, key: ChunkKey) -> Option<&Chunk> {
        if self.last_key == key {
            Some(&self.chunks[self.last_index as usize])
        } else {
            self.chunk_by_hash(key)
        }
    }

    /// [`chunk`](Knowledge::chunk) past the cache.
    #[inline(never)]
    fn chunk_by_hash(&self, key: ChunkKey) -> Option<&Chunk> {
        self.index.get(&key).map(|&i| &self.chunks[i as usize])
    }

    /// The chunk holding cells of `key`, created empty if needed, and remembered as the last.
    #[inline(always)]
    fn chunk_mut(&mut self, key: ChunkKey) -> &mut Chunk {
        let i = if self.last_key == key {
            self.last_index
        } else {
            self.chunk_index_by_hash(key)
        };
        &mut self.chunks[i as usize]
    }

    /// The index of the chunk of `key` (created if needed), through the hash map; it becomes
    /// the cached last chunk.
    #[inline(never)]
    fn chunk_index_by_hash(&mut self, key: ChunkKey) -> u32 {
        let chunks = &mut self.chunks;
        let i = *self.index.entry(key).or_insert_with(|| {
            chunks.push(Chunk {
                key,
                revealed: [0; 4],
                free: [0; 4],
                visited: [0; 4],
            });
            u32::try_from(chunks.len() - 1).expect("fewer than 2^32 chunks")
        });
        (self.last_key, self.last_index) = (key, i);
        i
    }

    /// Visits `cell` if it is revealed free (the engine's move): one chunk lookup for the
    /// check and the visit. Returns whether it was free.
    #[inline]
    fn enter(&mut self, cell: Cell) -> bool {
        let (key, w, bit) = locate(cell);
        let chunk = self.chunk_mut(key);
        if chunk.revealed[w] & chunk.free[w] & bit == 0 {
            return false;
        }
        if chunk.visited[w] & bit == 0 {
            chunk.visited[w] |= bit;
            self.visited_count += 1;
            self.unvisited_free -= 1;
        }
        true
    }

    /// Which of the four neighbours of `cell` are not revealed yet: bit 0 for N, 1 for E, 2
    /// for S, 3 for W. `cell` must be the last chunk written (the robot's cell after
    /// [`enter`](Knowledge::enter)); away from its chunk's border this reads that one chunk.
    #[inline]
    fn unrevealed_around(&self, cell: Cell) -> u8 {
        let (lx, ly) = (cell.x & CHUNK_MASK, cell.y & CHUNK_MASK);
        if (1..CHUNK_MASK).contains(&lx) && (1..CHUNK_MASK).contains(&ly) {
            let (key, _, _) = locate(cell);
            if let Some(chunk) = self.chunk(key) {
                let i = ((ly << CHUNK_SHIFT) | lx) as usize;
                let known = |j: usize| (chunk.revealed[j >> 6] >> (j & 63)) & 1 != 0;
                let side = 1 << CHUNK_SHIFT;
                return u8::from(!known(i + side))
                    | u8::from(!known(i + 1)) << 1
                    | u8::from(!known(i - side)) << 2
                    | u8::from(!known(i - 1)) << 3;
            }
        }
        let mut mask = 0;
        for (k, c) in cell.neighbours().into_iter().enumerate() {
            if self.status(c).is_none() {
                mask |= 1 << k;
            }
        }
        mask
    }

    /// The status of `cell` if it has been revealed: `Some(true)` free, `Some(false)` blocked.
    #[inline]
    pub fn status(&self, cell: Cell) -> Option<bool> {
        let (key, w, bit) = locate(cell);
        let chunk = self.chunk(key)?;
        (chunk.revealed[w] & bit != 0).then_some(chunk.free[w] & bit != 0)
    }

    /// Whether `cell` is revealed and free.
    #[inline]
    pub fn is_free(&self, cell: Cell) -> bool {
        self.status(cell) == Some(true)
    }

    /// Whether `cell` is revealed and blocked.
    #[inline]
    pub fn is_blocked(&self, cell: Cell) -> bool {
        self.status(cell) == Some(false)
    }

    /// Whether the robot has stood on `cell`.
    #[inline]
    pub fn is_visited(&self, cell: Cell) -> bool {
        let (key, w, bit) = locate(cell);
        self.chunk(key).is_some_and(|c| c.visited[w] & bit != 0)
    }

    /// Every revealed cell with its status, in no particular order.
    pub fn revealed(&self) -> impl Iterator<Item = Reveal> + '_ {
        self.chunks.iter().flat_map(|c| {
            c.cells(&c.revealed).map(move |cell| {
                let (_, w, bit) = locate(cell);
                Reveal {
                    cell,
                    free: c.free[w] & bit != 0,
                }
            })
        })
    }

    /// Every revealed free cell.
    pub fn free_cells(&self) -> impl Iterator<Item = Cell> + '_ {
        // `free` bits are set only together with `revealed` ones.
        self.chunks.iter().flat_map(|c| c.cells(&c.free))
    }

    /// Every visited cell, in no particular order.
    pub fn visited(&self) -> impl Iterator<Item = Cell> + '_ {
        self.chunks.iter().flat_map(|c| c.cells(&c.visited))
    }

    /// The number of revealed free cells the robot has not visited yet.
    pub fn unvisited_free(&self) -> usize {
        self.unvisited_free as usize
    }

    /// The number of visited cells.
    pub fn visited_count(&self) -> usize {
        self.visited_count as usize
    }

    /// The number of revealed cells, free or blocked.
    pub fn revealed_count(&self) -> usize {
        self.revealed_count as usize
    }

    /// Records that `cell` was revealed with status `free`. Clients that rebuild the robot's
    /// knowledge from observations call this; the engine calls it exactly once per cell.
    #[inline]
    pub fn reveal(&mut self, cell: Cell, free: bool) {
        let (key, w, bit) = locate(cell);
        let chunk = self.chunk_mut(key);
        let before = chunk.revealed[w] & bit != 0;
        chunk.revealed[w] |= bit;
        // A repeated reveal overwrites the status, as a map insert would, but counts nothing.
        if free {
            chunk.free[w] |= bit;
        } else {
            chunk.free[w] &= !bit;
        }
        if before {
            // Revealed before (a client replaying an observation twice): nothing new.
            return;
        }
        let visited = chunk.visited[w] & bit != 0;
        self.revealed_count += 1;
        if free && !visited {
            self.unvisited_free += 1;
        }
    }

    /// Records that the robot stood on `cell`.
    #[inline]
    pub fn visit(&mut self, cell: Cell) {
        let (key, w, bit) = locate(cell);
        let chunk = self.chunk_mut(key);
        if chunk.visited[w] & bit != 0 {
            return;
        }
        chunk.visited[w] |= bit;
        let free = chunk.revealed[w] & chunk.free[w] & bit != 0;
        self.visited_count += 1;
        if free {
            self.unvisited_free -= 1;
        }
    }
}

/// What an adversary may look at when it decides: the robot's whole history and knowledge.
#[derive(Clone, Debug)]
pub struct RobotState {
    /// The robot's cell.
    pub position: Cell,
    /// Moves made so far.
    pub steps: u64,
    /// The moves made so far, in order.
    pub path: Vec<Dir>,
    /// What the robot has seen and where it has been.
    pub known: Knowledge,
}

/// An adversary (or a fixed map) that decides, cell by cell, the polygon the robot explores.
///
/// The engine calls [`after_step`](GridAdversary::after_step) once the robot has entered a
/// cell (and once at creation), then [`is_free`](GridAdversary::is_free) for each neighbour of
/// that cell not yet revealed, in the order N, E, S, W. A cell's status, once returned, is
/// final: the engine never asks twice, so an adversary cannot contradict a reveal.
///
/// Adversaries must guarantee that the polygon they build is finite, so that every game ends.
pub trait GridAdversary: fmt::Debug + Send + Sync {
    /// The robot has just entered `state.position` (at creation: stands on the start). The
    /// adversary may commit to a construction here and log why in `decisions`.
    fn after_step(&mut self, state: &RobotState, decisions: &mut Vec<Decision>) {
        let _ = (state, decisions);
    }

    /// Whether `cell`, a neighbour of the robot not revealed before, is free.
    fn is_free(&mut self, cell: Cell, state: &RobotState) -> bool;

    /// The ratio this adversary forces at its parameters, as the result reports it.
    fn bound(&self) -> crate::game::Bound;
}

/// How a grid game stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GridStatus {
    /// Moves are accepted.
    Running,
    /// Every revealed free cell is visited and the robot is back on the start.
    Finished,
    /// The step limit was reached before the game finished.
    Truncated,
}

/// Why a move was refused; nothing changed and it cost nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum IllegalMove {
    /// The target cell is revealed as blocked.
    #[error("the cell {0} is blocked")]
    Blocked(Cell),
    /// The game has ended.
    #[error("the game has ended")]
    GameOver,
}

impl IllegalMove {
    /// The protocol's `reason` string.
    pub fn reason(&self) -> &'static str {
        match self {
            IllegalMove::Blocked(_) => "blocked",
            IllegalMove::GameOver => "game_over",
        }
    }
}

/// A grid game: the robot, the adversary, and what has been revealed.
#[derive(Debug)]
pub struct GridGame {
    state: RobotState,
    adversary: Box<dyn GridAdversary>,
    decisions: Vec<Decision>,
    status: GridStatus,
    max_steps: u64,
    /// Cells revealed since the last [`take_revealed`](GridGame::take_revealed).
    fresh: Vec<Reveal>,
}

impl GridGame {
    /// Starts a game: the robot stands on `[0, 0]`, which the adversary must make free, and sees
    /// its four neighbours. `max_steps` ends a runaway game as truncated.
    pub fn new(mut adversary: Box<dyn GridAdversary>, max_steps: u64) -> GridGame {
        let mut state = RobotState {
            position: Cell::ORIGIN,
            steps: 0,
            path: Vec::new(),
            known: Knowledge::default(),
        };
        let mut decisions = Vec::new();
        let start_free = adversary.is_free(Cell::ORIGIN, &state);
        assert!(start_free, "an adversary must make the start cell free");
        state.known.reveal(Cell::ORIGIN, true);
        state.known.visit(Cell::ORIGIN);
        adversary.after_step(&state, &mut decisions);
        let mut game = GridGame {
            state,
            adversary,
            decisions,
            status: GridStatus::Running,
            max_steps,
            fresh: vec![Reveal {
                cell: Cell::ORIGIN,
                free: true,
            }],
        };
        game.reveal_around();
        game.check_end();
        game
    }

    /// Moves the robot one step. An illegal move changes nothing.
    pub fn step(&mut self, dir: Dir) -> Result<(), IllegalMove> {
        if self.status != GridStatus::Running {
            return Err(IllegalMove::GameOver);
        }
        let next = self.state.position.step(dir);
        // Every neighbour of the robot is revealed, so a missing status cannot happen.
        if !self.state.known.enter(next) {
            return Err(IllegalMove::Blocked(next));
        }
        self.state.position = next;
        self.state.steps += 1;
        self.state.path.push(dir);
        self.adversary.after_step(&self.state, &mut self.decisions);
        self.reveal_around();
        self.check_end();
        Ok(())
    }

    /// Applies moves in order until the first illegal one; returns how many were applied and
    /// the error that stopped the batch, if any.
    pub fn apply(&mut self, moves: &[Dir]) -> (usize, Option<IllegalMove>) {
        for (i, &d) in moves.iter().enumerate() {
            if let Err(e) = self.step(d) {
                return (i, Some(e));
            }
        }
        (moves.len(), None)
    }

    fn reveal_around(&mut self) {
        // Mostly zero: a walk back over known ground reveals nothing.
        let unrevealed = self.state.known.unrevealed_around(self.state.position);
        if unrevealed == 0 {
            return;
        }
        for (k, cell) in self.state.position.neighbours().into_iter().enumerate() {
            if unrevealed & (1 << k) != 0 {
                let free = self.adversary.is_free(cell, &self.state);
                self.state.known.reveal(cell, free);
                self.fresh.push(Reveal { cell, free });
            }
        }
    }

    fn check_end(&mut self) {
        if self.state.known.unvisited_free == 0 && self.state.position == Cell::ORIGIN {
            self.status = GridStatus::Finished;
        } else if self.state.steps >= self.max_steps {
            self.status = GridStatus::Truncated;
        }
    }

    /// The cells revealed since the last call (on the first call: the start and its
    /// neighbours), leaving the buffer empty.
    pub fn take_revealed(&mut self) -> Vec<Reveal> {
        std::mem::take(&mut self.fresh)
    }

    /// Forgets the cells revealed since the last [`take_revealed`](GridGame::take_revealed),
    /// for callers (benchmarks, in-process strategies) that read the knowledge directly.
    pub fn clear_revealed(&mut self) {
        self.fresh.clear();
    }

    /// The robot's history and knowledge.
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    /// The adversary's decisions so far.
    pub fn decisions(&self) -> &[Decision] {
        &self.decisions
    }

    /// How the game stands.
    pub fn status(&self) -> GridStatus {
        self.status
    }

    /// The step limit.
    pub fn max_steps(&self) -> u64 {
        self.max_steps
    }

    /// The bound the adversary forces at its parameters.
    pub fn bound(&self) -> crate::game::Bound {
        self.adversary.bound()
    }

    /// The free cells revealed so far; once the game has finished this is the final polygon
    /// (every free cell adjacent to a visited cell is revealed, and all of them are visited).
    pub fn polygon(&self) -> Polygon {
        Polygon::new(self.state.known.free_cells())
    }
}

#[cfg(test)]
mod knowledge_tests {
    use super::*;
    use proptest::prelude::*;
    use rustc_hash::FxHashMap;

    /// The plain model the chunked knowledge must agree with: a map of statuses and a set of
    /// visited cells.
    #[derive(Default)]
    struct Model {
        status: FxHashMap<Cell, bool>,
        visited: CellSet,
        unvisited_free: usize,
    }

    impl Model {
        fn reveal(&mut self, cell: Cell, free: bool) {
            if self.status.insert(cell, free).is_none() && free && !self.visited.contains(&cell) {
                self.unvisited_free += 1;
            }
        }

        fn visit(&mut self, cell: Cell) {
            if self.visited.insert(cell) && self.status.get(&cell) == Some(&true) {
                self.unvisited_free -= 1;
            }
        }
    }

    /// Reveal, visit, or the engine's enter; at a cell; with a status.
    fn op() -> impl Strategy<Value = (u8, i32, i32, bool)> {
        // Coordinates straddle chunk borders on both sides of zero, where the rounding of
        // negative coordinates matters.
        (0u8..3, -40i32..40, -40i32..40, any::<bool>())
    }

    proptest! {
        #[test]
        fn chunked_knowledge_agrees_with_a_plain_map(ops in proptest::collection::vec(op(), 0..400)) {
            let mut known = Knowledge::default();
            let mut model = Model::default();
            for (kind, x, y, free) in ops {
                let cell = Cell::new(x, y);
                match kind {
                    0 => {
                        // The engine reveals a cell once; clients may repeat an observation.
                        let free = model.status.get(&cell).copied().unwrap_or(free);
                        known.reveal(cell, free);
                        model.reveal(cell, free);
                    }
                    1 => {
                        known.visit(cell);
                        model.visit(cell);
                    }
                    _ => {
                        let free = model.status.get(&cell) == Some(&true);
                        prop_assert_eq!(known.enter(cell), free);
                        if free {
                            model.visit(cell);
                        }
                    }
                }
                let expected_mask = cell
                    .neighbours()
                    .into_iter()
                    .enumerate()
                    .filter(|(_, c)| !model.status.contains_key(c))
                    .fold(0u8, |m, (k, _)| m | 1 << k);
                prop_assert_eq!(known.unrevealed_around(cell), expected_mask);
                prop_assert_eq!(known.status(cell), model.status.get(&cell).copied());
                prop_assert_eq!(known.is_visited(cell), model.visited.contains(&cell));
            }
            prop_assert_eq!(known.unvisited_free(), model.unvisited_free);
            prop_assert_eq!(known.visited_count(), model.visited.len());
            prop_assert_eq!(known.revealed_count(), model.status.len());
            let mut revealed: Vec<(Cell, bool)> = known.revealed().map(|r| (r.cell, r.free)).collect();
            revealed.sort();
            let mut expected: Vec<(Cell, bool)> = model.status.iter().map(|(&c, &f)| (c, f)).collect();
            expected.sort();
            prop_assert_eq!(revealed, expected);
            let mut free: Vec<Cell> = known.free_cells().collect();
            free.sort();
            let mut expected: Vec<Cell> = model.status.iter().filter(|e| *e.1).map(|e| *e.0).collect();
            expected.sort();
            prop_assert_eq!(free, expected);
            let mut visited: Vec<Cell> = known.visited().collect();
            visited.sort();
            let mut expected: Vec<Cell> = model.visited.iter().copied().collect();
            expected.sort();
            prop_assert_eq!(visited, expected);
            for x in -41..41 {
                for y in [-41, -17, -16, -1, 0, 15, 16, 40] {
                    let c = Cell::new(x, y);
                    prop_assert_eq!(known.status(c), model.status.get(&c).copied());
                    prop_assert_eq!(known.is_visited(c), model.visited.contains(&c));
                }
            }
        }
    }
}
