//! The grid exploration game: a short-sighted robot on the square grid.
//!
//! The robot stands on a free cell and sees only whether its four neighbours are free. Every
//! move costs 1 and must enter a free cell. The game ends by itself when every free cell the
//! robot has seen is visited and the robot is back on the start; an adversary
//! ([`GridAdversary`]) decides the status of each cell the first time the robot sees it.
//!
//! The engine is deterministic: the same adversary, parameters and moves give the same game.

mod cell;
mod cell_bits;
pub mod generate;
pub mod generate_holes;
mod polygon;
mod result;
pub mod sinuosity;

pub use cell::{Cell, Dir, moves_to_string, parse_moves};
pub use cell_bits::CellBits;
pub use generate::{default_start, random_simple_polygon};
pub use polygon::{CellMap, CellSet, Drawing, Polygon};
pub use result::{GridResult, OptCertificate, PolygonSummary, grid_result, grid_result_with};
pub use sinuosity::{Sinuosity, sinuosity, sinuosity_cw};

use crate::game::adversary::corridor::Corridor;
use crate::game::adversary::map::MapAdversary;
use crate::game::adversary::simple::Simple;
use serde::{Deserialize, Serialize};
use std::any::Any;
use std::borrow::Cow;
use std::fmt;

/// A reason the adversary gives for what it built, pointing to a construction step of the spec.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Decision {
    /// The step count at which the decision was taken (0 = before the first move).
    pub step: u64,
    /// A stable code such as `corridor.case1`, named in the adversary's spec.
    pub code: Cow<'static, str>,
    /// A sentence for people: what was decided, where, and why.
    pub detail: Detail,
}

/// The sentence of a [`Decision`]. It serialises as that sentence (a JSON string) whatever
/// the variant; the variants only say when it is written out.
///
/// The simple-polygon adversary commits a block every 18 moves or so, and writing its sentence
/// then was a fifth of the engine's work per move, though most games never show it: its
/// [`Detail::Block`] keeps the parts and writes the sentence when it is read.
#[derive(Clone, Debug, Eq)]
pub enum Detail {
    /// The sentence, written.
    Text(String),
    /// "block `number` at `start`, mirrored or not, `moves` moves in the block": a block of a
    /// block adversary committed.
    Block {
        /// The block's 1-based number.
        number: u64,
        /// Its start cell.
        start: Cell,
        /// Whether the block is the tree's shape mirrored on the diagonal.
        mirrored: bool,
        /// The robot's moves inside the block until the commit.
        moves: u64,
    },
}

impl Detail {
    /// Whether the sentence holds `pattern`.
    pub fn contains(&self, pattern: &str) -> bool {
        match self {
            Detail::Text(text) => text.contains(pattern),
            block => block.to_string().contains(pattern),
        }
    }
}

impl fmt::Display for Detail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Detail::Text(text) => f.write_str(text),
            Detail::Block {
                number,
                start,
                mirrored,
                moves,
            } => write!(
                f,
                "block {number} at {start}, {}, {moves} moves in the block",
                if *mirrored {
                    "mirrored"
                } else {
                    "not mirrored"
                }
            ),
        }
    }
}

/// Two details are equal when their sentences are (a deserialised `Text` equals the `Block`
/// it was written from).
impl PartialEq for Detail {
    fn eq(&self, other: &Detail) -> bool {
        match (self, other) {
            (Detail::Text(a), Detail::Text(b)) => a == b,
            (
                Detail::Block {
                    number,
                    start,
                    mirrored,
                    moves,
                },
                Detail::Block {
                    number: n,
                    start: s,
                    mirrored: m,
                    moves: v,
                },
            ) => (number, start, mirrored, moves) == (n, s, m, v),
            _ => self.to_string() == other.to_string(),
        }
    }
}

impl PartialEq<&str> for Detail {
    fn eq(&self, sentence: &&str) -> bool {
        match self {
            Detail::Text(text) => text == sentence,
            block => block.to_string().as_str() == *sentence,
        }
    }
}

impl From<String> for Detail {
    fn from(text: String) -> Detail {
        Detail::Text(text)
    }
}

impl Serialize for Detail {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Detail {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Detail, D::Error> {
        String::deserialize(deserializer).map(Detail::Text)
    }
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
/// quadratic in its length). When the cells that can ever be seen are known to lie in a
/// rectangle (a fixed map), [`Knowledge::within`] finds the chunks of that rectangle through
/// a table instead of the hash map.
///
/// Chunks are offset by half a chunk from the origin, so that the start's row and column (a
/// corridor's cells) lie inside a chunk rather than on its border, where a cell's neighbours
/// belong to other chunks.
///
/// The fields are kept small (u32 counts, a sentinel instead of an `Option`): the knowledge is
/// inline in every grid game.
#[derive(Clone, Debug)]
pub struct Knowledge {
    /// The chunks, in the order they were first touched.
    chunks: Vec<Chunk>,
    /// Chunk coordinates to their index in `chunks`, for chunks outside `table`.
    index: rustc_hash::FxHashMap<ChunkKey, u32>,
    /// The chunk coordinates of `table`'s first entry.
    table_origin: ChunkKey,
    /// The width of `table` in chunks (0: no table).
    table_width: u32,
    /// For a rectangle of chunk coordinates, row by row, the index in `chunks` of each chunk
    /// or [`NO_INDEX`]; empty unless built by [`Knowledge::within`].
    table: Vec<u32>,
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

/// A table entry with no chunk yet.
const NO_INDEX: u32 = u32::MAX;

/// The largest chunk table [`Knowledge::within`] builds (a 1024 x 1024 map needs 4 225).
const MAX_TABLE: usize = 1 << 16;

impl Default for Knowledge {
    fn default() -> Knowledge {
        Knowledge {
            chunks: Vec::new(),
            index: Default::default(),
            table_origin: (0, 0),
            table_width: 0,
            table: Vec::new(),
            last_key: NO_CHUNK,
            last_index: 0,
            revealed_count: 0,
            visited_count: 0,
            unvisited_free: 0,
        }
    }
}

/// Coordinates of a chunk: a cell's coordinates plus [`CHUNK_OFFSET`], divided by 16 and
/// rounded down.
type ChunkKey = (i32, i32);

/// The side of a chunk is `1 << CHUNK_SHIFT` cells.
const CHUNK_SHIFT: i32 = 4;
const CHUNK_MASK: i32 = (1 << CHUNK_SHIFT) - 1;
/// Added to a cell's coordinates before they are split into chunk and position: the origin
/// is the middle of its chunk.
const CHUNK_OFFSET: i32 = 1 << (CHUNK_SHIFT - 1);

/// A cell's coordinates shifted by [`CHUNK_OFFSET`] (wrapping: cells far out still get some
/// chunk instead of an overflow).
#[inline(always)]
fn shifted(cell: Cell) -> (i32, i32) {
    (
        cell.x.wrapping_add(CHUNK_OFFSET),
        cell.y.wrapping_add(CHUNK_OFFSET),
    )
}

/// 16 x 16 cells, bit `16 y + x` of each map for the cell at `(x, y)` inside the chunk (in
/// shifted coordinates).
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
    let (x, y) = shifted(cell);
    let key = (x >> CHUNK_SHIFT, y >> CHUNK_SHIFT);
    let bit = (((y & CHUNK_MASK) << CHUNK_SHIFT) | (x & CHUNK_MASK)) as usize;
    (key, bit >> 6, 1u64 << (bit & 63))
}

impl Chunk {
    /// Which neighbours of `cell` (a cell of this chunk) are not revealed, as
    /// [`Knowledge::unrevealed_around`] gives them; `None` on the chunk's border, where some
    /// neighbours belong to other chunks.
    #[inline]
    fn unrevealed_inside(&self, cell: Cell) -> Option<u8> {
        let (x, y) = shifted(cell);
        let (lx, ly) = (x & CHUNK_MASK, y & CHUNK_MASK);
        if !((1..CHUNK_MASK).contains(&lx) && (1..CHUNK_MASK).contains(&ly)) {
            return None;
        }
        let i = ((ly << CHUNK_SHIFT) | lx) as usize;
        let unknown = |j: usize| u8::from((self.revealed[j >> 6] >> (j & 63)) & 1 == 0);
        let side = 1 << CHUNK_SHIFT;
        Some(unknown(i + side) | unknown(i + 1) << 1 | unknown(i - side) << 2 | unknown(i - 1) << 3)
    }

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
                    ((kx << CHUNK_SHIFT) | (b & CHUNK_MASK)).wrapping_sub(CHUNK_OFFSET),
                    ((ky << CHUNK_SHIFT) | (b >> CHUNK_SHIFT)).wrapping_sub(CHUNK_OFFSET),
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

    /// Knowledge whose cells all lie between the corners `a` and `b` (any two opposite
    /// corners, inclusive) finds their chunks through a table; cells outside still work, through
    /// the hash map. Falls back to the hash map alone if the table would be huge.
    pub fn within(a: Cell, b: Cell) -> Knowledge {
        let (ka, kb) = (locate(a).0, locate(b).0);
        let (x0, x1) = (ka.0.min(kb.0), ka.0.max(kb.0));
        let (y0, y1) = (ka.1.min(kb.1), ka.1.max(kb.1));
        let (width, height) = (x0.abs_diff(x1) as usize + 1, y0.abs_diff(y1) as usize + 1);
        let mut known = Knowledge::default();
        if width.saturating_mul(height) <= MAX_TABLE {
            known.table_origin = (x0, y0);
            known.table_width = width as u32;
            known.table = vec![NO_INDEX; width * height];
        }
        known
    }

    /// The entry of `table` for chunk `key`, if the table covers it.
    #[inline(always)]
    fn table_slot(&self, key: ChunkKey) -> Option<usize> {
        let dx = key.0.wrapping_sub(self.table_origin.0) as u32;
        let dy = key.1.wrapping_sub(self.table_origin.1) as u32;
        let slot = dy as usize * self.table_width as usize + dx as usize;
        (dx < self.table_width && slot < self.table.len()).then_some(slot)
    }

    /// [`chunk`](Knowledge::chunk) past the cache.
    #[inline(never)]
    fn chunk_by_hash(&self, key: ChunkKey) -> Option<&Chunk> {
        let i = match self.table_slot(key) {
            Some(slot) => self.table[slot],
            None => *self.index.get(&key)?,
        };
        self.chunks.get(i as usize)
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
        let slot = self.table_slot(key);
        let chunks = &mut self.chunks;
        let mut new_chunk = || {
            chunks.push(Chunk {
                key,
                revealed: [0; 4],
                free: [0; 4],
                visited: [0; 4],
            });
            u32::try_from(chunks.len() - 1).expect("fewer than 2^32 chunks")
        };
        let i = match slot {
            Some(slot) => {
                if self.table[slot] == NO_INDEX {
                    self.table[slot] = new_chunk();
                }
                self.table[slot]
            }
            None => *self.index.entry(key).or_insert_with(new_chunk),
        };
        (self.last_key, self.last_index) = (key, i);
        i
    }

    /// Visits `cell` if it is revealed free (the engine's move when the adversary tracks which
    /// cells are new): one chunk lookup for the check and the visit. Returns whether it was
    /// free.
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

    /// The engine's move into `cell`: if it is revealed free, visits it and returns which of
    /// its neighbours are not revealed yet (as
    /// [`unrevealed_around`](Knowledge::unrevealed_around)); `None` if it is not free. The
    /// whole knowledge work of a move that reveals nothing, on one chunk lookup.
    #[inline]
    fn enter_around(&mut self, cell: Cell) -> Option<u8> {
        let (key, w, bit) = locate(cell);
        let chunk = self.chunk_mut(key);
        if chunk.revealed[w] & chunk.free[w] & bit == 0 {
            return None;
        }
        let newly_visited = chunk.visited[w] & bit == 0;
        chunk.visited[w] |= bit;
        let mask = chunk.unrevealed_inside(cell);
        if newly_visited {
            self.visited_count += 1;
            self.unvisited_free -= 1;
        }
        Some(match mask {
            Some(mask) => mask,
            None => self.unrevealed_across(cell),
        })
    }

    /// Which of the four neighbours of `cell` are not revealed yet: bit 0 for N, 1 for E, 2
    /// for S, 3 for W. Away from its chunk's border this reads one chunk.
    #[inline]
    fn unrevealed_around(&self, cell: Cell) -> u8 {
        let (key, _, _) = locate(cell);
        match self.chunk(key).and_then(|c| c.unrevealed_inside(cell)) {
            Some(mask) => mask,
            None => self.unrevealed_across(cell),
        }
    }

    /// [`unrevealed_around`](Knowledge::unrevealed_around) neighbour by neighbour, for cells
    /// on a chunk's border (whose neighbours lie in up to three chunks).
    #[inline(never)]
    fn unrevealed_across(&self, cell: Cell) -> u8 {
        let (key, _, _) = locate(cell);
        let here = self.chunk(key);
        let mut mask = 0;
        for (k, c) in cell.neighbours().into_iter().enumerate() {
            let (near, w, bit) = locate(c);
            let chunk = if near == key { here } else { self.chunk(near) };
            if chunk.is_none_or(|chunk| chunk.revealed[w] & bit == 0) {
                mask |= 1 << k;
            }
        }
        mask
    }

    /// Records the reveal of the neighbours of `center` in `unrevealed` (bits as in
    /// [`unrevealed_around`](Knowledge::unrevealed_around), none of them revealed before),
    /// free where `free` has the bit. Away from a chunk's border, and with `center`'s chunk
    /// the last one written (as after a move), this writes that one chunk.
    #[inline]
    fn reveal_neighbours(&mut self, center: Cell, unrevealed: u8, free: u8) {
        let (key, _, _) = locate(center);
        let (x, y) = shifted(center);
        let (lx, ly) = (x & CHUNK_MASK, y & CHUNK_MASK);
        let inside = (1..CHUNK_MASK).contains(&lx) && (1..CHUNK_MASK).contains(&ly);
        if !(inside && self.last_key == key) {
            for (k, cell) in center.neighbours().into_iter().enumerate() {
                if unrevealed & (1 << k) != 0 {
                    self.reveal(cell, free & (1 << k) != 0);
                }
            }
            return;
        }
        let chunk = &mut self.chunks[self.last_index as usize];
        let i = ((ly << CHUNK_SHIFT) | lx) as usize;
        let side = 1 << CHUNK_SHIFT;
        let at = [i + side, i + 1, i - side, i - 1];
        let mut newly_unvisited_free = 0;
        let mut left = unrevealed;
        while left != 0 {
            let k = left.trailing_zeros() as usize;
            left &= left - 1;
            let (w, bit) = (at[k] >> 6, 1u64 << (at[k] & 63));
            chunk.revealed[w] |= bit;
            if free & (1 << k) != 0 {
                chunk.free[w] |= bit;
                newly_unvisited_free += u32::from(chunk.visited[w] & bit == 0);
            }
        }
        self.revealed_count += unrevealed.count_ones();
        self.unvisited_free += newly_unvisited_free;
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

    /// Whether `cell` is revealed free and the robot has not stood on it yet (one lookup:
    /// what a depth-first search asks of each neighbour).
    #[inline]
    pub fn is_unvisited_free(&self, cell: Cell) -> bool {
        let (key, w, bit) = locate(cell);
        self.chunk(key)
            .is_some_and(|c| c.revealed[w] & c.free[w] & !c.visited[w] & bit != 0)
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
pub trait GridAdversary: Any + fmt::Debug + Send + Sync {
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

/// A game's adversary. The fixed map, the corridor and the simple-polygon blocks, the
/// adversaries of the long games, are called directly so that their per-move work inlines
/// into the move; any other through the [`GridAdversary`] trait object.
#[derive(Debug)]
enum Adversary {
    Map(MapAdversary),
    Corridor(Corridor),
    Simple(Simple),
    Other(Box<dyn GridAdversary>),
}

impl Adversary {
    fn new(adversary: Box<dyn GridAdversary>) -> Adversary {
        let any: &dyn Any = &*adversary;
        if any.is::<MapAdversary>() {
            let any: Box<dyn Any> = adversary;
            Adversary::Map(*any.downcast().expect("checked to be a map"))
        } else if any.is::<Corridor>() {
            let any: Box<dyn Any> = adversary;
            Adversary::Corridor(*any.downcast().expect("checked to be a corridor"))
        } else if any.is::<Simple>() {
            let any: Box<dyn Any> = adversary;
            Adversary::Simple(*any.downcast().expect("checked to be the simple blocks"))
        } else {
            Adversary::Other(adversary)
        }
    }

    fn as_dyn_mut(&mut self) -> &mut dyn GridAdversary {
        match self {
            Adversary::Map(m) => m,
            Adversary::Corridor(c) => c,
            Adversary::Simple(s) => s,
            Adversary::Other(a) => &mut **a,
        }
    }

    fn as_dyn(&self) -> &dyn GridAdversary {
        match self {
            Adversary::Map(m) => m,
            Adversary::Corridor(c) => c,
            Adversary::Simple(s) => s,
            Adversary::Other(a) => &**a,
        }
    }
}

/// A grid game: the robot, the adversary, and what has been revealed.
#[derive(Debug)]
pub struct GridGame {
    state: RobotState,
    adversary: Adversary,
    decisions: Vec<Decision>,
    status: GridStatus,
    max_steps: u64,
    /// Cells revealed since the last [`take_revealed`](GridGame::take_revealed).
    fresh: Vec<Reveal>,
}

impl GridGame {
    /// Starts a game: the robot stands on `[0, 0]`, which the adversary must make free, and sees
    /// its four neighbours. `max_steps` ends a runaway game as truncated.
    pub fn new(adversary: Box<dyn GridAdversary>, max_steps: u64) -> GridGame {
        let mut adversary = Adversary::new(adversary);
        let known = match &adversary {
            Adversary::Map(map) => {
                let (north_west, south_east) = map.bounds();
                Knowledge::within(north_west, south_east)
            }
            _ => Knowledge::default(),
        };
        let mut state = RobotState {
            position: Cell::ORIGIN,
            steps: 0,
            path: Vec::new(),
            known,
        };
        let mut decisions = Vec::new();
        let start_free = adversary.as_dyn_mut().is_free(Cell::ORIGIN, &state);
        assert!(start_free, "an adversary must make the start cell free");
        state.known.reveal(Cell::ORIGIN, true);
        state.known.visit(Cell::ORIGIN);
        adversary.as_dyn_mut().after_step(&state, &mut decisions);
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
        let unrevealed = game.state.known.unrevealed_around(Cell::ORIGIN);
        game.reveal_around(unrevealed);
        game.check_end();
        game
    }

    /// Moves the robot one step. An illegal move changes nothing.
    #[inline]
    pub fn step(&mut self, dir: Dir) -> Result<(), IllegalMove> {
        if self.status != GridStatus::Running {
            return Err(IllegalMove::GameOver);
        }
        let next = self.state.position.step(dir);
        // Every neighbour of the robot is revealed, so a missing status cannot happen.
        if let Adversary::Map(map) = &mut self.adversary {
            // The map knows which cells it has shown, in the same bytes as their statuses,
            // and decides nothing after a step: the whole move is this.
            if !self.state.known.enter(next) {
                return Err(IllegalMove::Blocked(next));
            }
            self.state.position = next;
            self.state.steps += 1;
            self.state.path.push(dir);
            debug_assert_eq!(
                map.unshown_around(next),
                self.state.known.unrevealed_around(next)
            );
            let (new, free) = map.robot_moved(dir);
            debug_assert_eq!(
                map.robot_index_and(next).1,
                Some(map.robot_index_and(next).0)
            );
            if new != 0 {
                self.record_reveals(new, free);
            }
            self.check_end();
            return Ok(());
        }
        let Some(unrevealed) = self.state.known.enter_around(next) else {
            return Err(IllegalMove::Blocked(next));
        };
        self.state.position = next;
        self.state.steps += 1;
        self.state.path.push(dir);
        match &mut self.adversary {
            Adversary::Map(_) => unreachable!("a map's move returned above"),
            Adversary::Corridor(c) => c.after_step(&self.state, &mut self.decisions),
            Adversary::Simple(s) => s.after_step(&self.state, &mut self.decisions),
            Adversary::Other(a) => a.after_step(&self.state, &mut self.decisions),
        }
        // Mostly zero: a walk back over known ground reveals nothing.
        if unrevealed != 0 {
            self.reveal_around(unrevealed);
        }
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

    /// Reveals the neighbours of the robot in `unrevealed` (bits N, E, S, W), asking the
    /// adversary in that order, and lists them for the observation.
    fn reveal_around(&mut self, unrevealed: u8) {
        let center = self.state.position;
        let free = match &mut self.adversary {
            Adversary::Map(m) => {
                let (new, free) = m.show_new_around(center);
                debug_assert_eq!(new, unrevealed);
                free
            }
            Adversary::Corridor(c) => {
                let mut free = 0;
                for (k, cell) in center.neighbours().into_iter().enumerate() {
                    if unrevealed & (1 << k) != 0 {
                        free |= u8::from(c.free(cell)) << k;
                    }
                }
                free
            }
            Adversary::Simple(s) => {
                // Its answers do not depend on the reveals of this call: all four at once.
                let mut free = 0;
                for (k, cell) in center.neighbours().into_iter().enumerate() {
                    if unrevealed & (1 << k) != 0 {
                        free |= u8::from(s.free(cell)) << k;
                    }
                }
                free
            }
            Adversary::Other(a) => {
                // Another adversary may look at the reveals made so far: one at a time.
                for (k, cell) in center.neighbours().into_iter().enumerate() {
                    if unrevealed & (1 << k) != 0 {
                        let free = a.is_free(cell, &self.state);
                        self.state.known.reveal(cell, free);
                        self.fresh.push(Reveal { cell, free });
                    }
                }
                return;
            }
        };
        self.record_reveals(unrevealed, free);
    }

    /// Records the reveal of the robot's neighbours in `new` (bits N, E, S, W), free where
    /// `free` has the bit, in the knowledge and in the observation's list.
    #[inline]
    fn record_reveals(&mut self, new: u8, free: u8) {
        let center = self.state.position;
        self.state.known.reveal_neighbours(center, new, free);
        let neighbours = center.neighbours();
        // One capacity check for up to four reveals.
        self.fresh.reserve(4);
        let mut left = new;
        while left != 0 {
            let k = left.trailing_zeros() as usize;
            left &= left - 1;
            self.fresh.push(Reveal {
                cell: neighbours[k],
                free: free & (1 << k) != 0,
            });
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
        self.adversary.as_dyn().bound()
    }

    /// The final polygon of the game if it is fixed before the first move (a fixed map: its
    /// free cells reachable from the start), so that it can be certified while the game is
    /// played; `None` for an adversary that builds the polygon as the robot moves.
    pub fn final_polygon_in_advance(&self) -> Option<Polygon> {
        match &self.adversary {
            Adversary::Map(map) => Some(map.reachable_polygon()),
            _ => None,
        }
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

    /// Reveal, visit, the engine's enter, or the engine's reveal of the unrevealed
    /// neighbours; at a cell; with a status (and the neighbours' statuses, bits N, E, S, W).
    fn op() -> impl Strategy<Value = (u8, i32, i32, bool, u8)> {
        // Coordinates straddle chunk borders on both sides of zero, where the rounding of
        // negative coordinates matters.
        (0u8..4, -40i32..40, -40i32..40, any::<bool>(), 0u8..16)
    }

    /// The model's neighbours of `cell` not revealed, bits N, E, S, W.
    fn model_unrevealed(model: &Model, cell: Cell) -> u8 {
        cell.neighbours()
            .into_iter()
            .enumerate()
            .filter(|(_, c)| !model.status.contains_key(c))
            .fold(0u8, |m, (k, _)| m | 1 << k)
    }

    proptest! {
        #[test]
        fn chunked_knowledge_agrees_with_a_plain_map(
            ops in proptest::collection::vec(op(), 0..400),
            with_table in any::<bool>(),
        ) {
            // The table covers part of the cells the ops touch; the rest go through the hash.
            let mut known = if with_table {
                Knowledge::within(Cell::new(-20, 30), Cell::new(25, -35))
            } else {
                Knowledge::default()
            };
            let mut model = Model::default();
            for (kind, x, y, free, around) in ops {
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
                    2 => {
                        let free = model.status.get(&cell) == Some(&true);
                        let expected = free.then(|| model_unrevealed(&model, cell));
                        prop_assert_eq!(known.enter_around(cell), expected);
                        if free {
                            model.visit(cell);
                        }
                    }
                    _ => {
                        let unrevealed = known.unrevealed_around(cell);
                        known.reveal_neighbours(cell, unrevealed, around);
                        for (k, c) in cell.neighbours().into_iter().enumerate() {
                            if unrevealed & (1 << k) != 0 {
                                model.reveal(c, around & (1 << k) != 0);
                            }
                        }
                    }
                }
                let expected_mask = model_unrevealed(&model, cell);
                prop_assert_eq!(known.unrevealed_around(cell), expected_mask);
                prop_assert_eq!(known.status(cell), model.status.get(&cell).copied());
                prop_assert_eq!(known.is_visited(cell), model.visited.contains(&cell));
                prop_assert_eq!(
                    known.is_unvisited_free(cell),
                    model.status.get(&cell) == Some(&true) && !model.visited.contains(&cell)
                );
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
