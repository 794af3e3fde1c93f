//! The exact AND-OR search of the block game: can an adaptive adversary, confined to an
//! R x W box, certify a ratio A/B against every robot? (`lowerbound search-adversary`.)
//!
//! The model (the same as the reference search's README, exact, no heuristic restriction of
//! either player):
//!
//! - The robot starts on cell (0, 0) of the box (rows southwards, columns eastwards) and sees
//!   (0, 1) and (1, 0) free; everything outside the box is blocked. Its first move is east (a
//!   first move south is answered by the mirrored strategy in the W x R box).
//! - A state is (F known free, V visited, robot cell p, steps s); the known cells are V and
//!   their neighbours. A robot move chooses a seen-free unvisited cell f and walks there on a
//!   shortest path through visited cells: any other walk reaches the same state with more
//!   steps, and the adversary's winning condition is monotone in the steps.
//! - The adversary answers a move by the status of every still-unknown box neighbour of f,
//!   pruned only by necessary conditions ([`Board::feasible`]).
//! - When every seen-free cell is visited the final polygon is P = F: it must be simple and,
//!   unless `need_exit` is off, have an exit cell; the robot's value is s + dist(p, start) and
//!   the adversary wins iff B * value >= A * OPT(P).
//! - At any robot node the adversary may "commit P = F" (block every unknown cell from now
//!   on); its value is s + the exact shortest completion. This is a line of the pure game, so
//!   it only speeds the search up.
//! - need(F, V, p), the least s with which the adversary wins, is memoised as an interval.
//! - In a square box the transpose (mirror in the diagonal) maps the game to itself, so a
//!   position and its mirror image share one memo entry, and a polygon and its mirror image
//!   one OPT entry.
//! - A commit is settled from bounds when they suffice (a greedy completion above the exact
//!   one and a colour count below it, a greedy closed walk above OPT and proven bounds below
//!   it, cached per polygon); the exact completion and the bounded exact OPT run only when
//!   the bounds leave it open.
//!
//! Parallelism: the shallow levels of the AND-OR tree run their children on a rayon pool
//! (the caller's), sharing one bounded memo; a sibling that settles its node cancels the
//! others, and cancelled results are never stored.

pub mod board;
pub mod checkpoint;
pub mod memo;
pub mod restrict;
pub mod strategy;
pub mod tours;

use crate::offline;
use board::{Board, Mask, bit};
use memo::{Interval, Memo, OptBounds, OptCache};
use rayon::prelude::*;
use restrict::{Family, Restriction};
use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use tours::{
    Bounded, Tours, cheap_opt_bound, completion_lower_bound, greedy_completion, greedy_tour,
};

/// The version of the search's model and memo layout: a checkpoint ([`checkpoint`]) is read
/// only by the version that wrote it. Raise it whenever a change alters what a memo entry or
/// an OPT entry means (the model, the key, the packing).
pub const SEARCH_VERSION: u32 = 1;

/// The states an OPT query's IDA* may enter before the polygon is handed to the linear
/// relaxation ([`Solver::opt_at_most`]). Most queries need far fewer (hundreds); the few
/// that need more can take millions, and on the final polygons of large boxes those are
/// nearly all of the search's time.
const IDA_STATES: u64 = 1_000;

/// The LP solves the relaxation may make on one such polygon.
const LP_SOLVES: u64 = 100;

/// The question: does an adversary in the box certify `num/den`?
#[derive(Clone, Debug)]
pub struct Problem {
    /// The box.
    pub board: Board,
    /// The ratio's numerator A.
    pub num: u32,
    /// The ratio's denominator B.
    pub den: u32,
    /// Whether the final polygon needs an exit cell (chainable blocks); off is the
    /// final-block variant.
    pub need_exit: bool,
    /// The answers taken away from the adversary (none: the full game).
    pub restriction: Restriction,
}

impl Problem {
    /// The problem, or why it is not acceptable (the ratio must be a fraction >= 1 with
    /// numerator and denominator at most 100 000).
    pub fn new(
        rows: u32,
        cols: u32,
        num: u32,
        den: u32,
        need_exit: bool,
    ) -> Result<Problem, String> {
        let board = Board::new(rows, cols)?;
        if den == 0 || num < den || num > 100_000 || den > 100_000 {
            return Err(format!(
                "the ratio must be A/B with 1 <= B <= A <= 100000, not {num}/{den}"
            ));
        }
        Ok(Problem {
            restriction: Restriction::new(&board, &[]),
            board,
            num,
            den,
            need_exit,
        })
    }

    /// The same problem with the adversary restricted to every one of `families`
    /// ([`restrict`]): an adversary win is still a strategy of the full game.
    pub fn restricted(mut self, families: &[Family]) -> Problem {
        self.restriction = Restriction::new(&self.board, families);
        self
    }

    /// The least robot value the adversary wins with against OPT `opt`: ceil(A opt / B)
    /// (saturated at `i32::MAX`, which no walk reaches: an unknown bound is `u32::MAX`).
    pub fn value_needed(&self, opt: u32) -> i32 {
        (u64::from(self.num) * u64::from(opt))
            .div_ceil(u64::from(self.den))
            .min(i32::MAX as u64) as i32
    }
}

/// Counters of a search, read while it runs.
#[derive(Debug, Default)]
pub struct Counters {
    /// Robot nodes expanded (not answered by the memo).
    pub robot_nodes: AtomicU64,
    /// Robot nodes answered by the memo.
    pub memo_hits: AtomicU64,
    /// Exact OPT computations (memo misses of the OPT cache).
    pub opt_calls: AtomicU64,
    /// Of those, the ones the IDA* stalled on, handed to the linear relaxation.
    pub opt_lps: AtomicU64,
    /// Exact completions computed.
    pub completions: AtomicU64,
    /// The adversary's answers at the root (known once the root is expanded): a robot win
    /// refutes each of them, an adversary win needs one.
    pub root_answers: AtomicU64,
    /// The root's answers decided so far as refuted (the robot wins below them): how far a
    /// run that ends in a robot win has come.
    pub root_refuted: AtomicU64,
}

/// A snapshot of [`Counters`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stats {
    /// Robot nodes expanded.
    pub robot_nodes: u64,
    /// Robot nodes answered by the memo.
    pub memo_hits: u64,
    /// Exact OPT computations.
    pub opt_calls: u64,
    /// Of those, the ones handed to the linear relaxation.
    pub opt_lps: u64,
    /// Exact completions.
    pub completions: u64,
}

/// The result of a node: settled, or abandoned because a sibling settled the parent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    AdversaryWins,
    RobotWins,
    Cancelled,
}

/// A chain of cancellation flags: a node is cancelled when any ancestor group is.
struct Cancel<'a> {
    flag: AtomicBool,
    parent: Option<&'a Cancel<'a>>,
}

impl Cancel<'_> {
    fn is_set(&self) -> bool {
        let mut c = Some(self);
        while let Some(x) = c {
            if x.flag.load(Ordering::Relaxed) {
                return true;
            }
            c = x.parent;
        }
        false
    }
}

/// What committing P = F is worth at a robot node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Commit {
    /// P = F is not a legal final polygon (or its completion is too large to compute).
    Illegal,
    /// It cannot win with the steps given (exact need not computed): it needs at least
    /// this many steps.
    Hopeless(i32),
    /// The adversary wins by committing iff s >= this.
    Need(i32),
    /// The adversary wins by committing with this many steps or more (an upper bound on the
    /// exact need, from a known walk through P; the exact OPT was not needed).
    WinsFrom(i32),
}

thread_local! {
    static TOURS: RefCell<Option<Tours>> = const { RefCell::new(None) };
}

/// Runs `f` with this thread's scratch for the exact tours (never held across recursion).
fn with_tours<R>(f: impl FnOnce(&mut Tours) -> R) -> R {
    TOURS.with(|t| f(t.borrow_mut().get_or_insert_with(Tours::new)))
}

/// The search, with its shared memo and counters.
pub struct Solver {
    problem: Problem,
    memo: Memo,
    opts: OptCache,
    counters: Counters,
    parallel_depth: u32,
    /// Set by [`Solver::stop`]: every node then answers `Cancelled`, so nothing more is
    /// stored and the root returns at once.
    stopped: AtomicBool,
    /// Whether mirrored positions of a square box share their memo entries.
    symmetry: bool,
}

impl Solver {
    /// A solver whose tables take about `memory_bytes`; `parallel` lets the shallow levels of
    /// the tree fork onto the current rayon pool.
    pub fn new(problem: Problem, memory_bytes: usize, parallel: bool) -> Solver {
        Solver {
            problem,
            memo: Memo::with_bytes(memory_bytes / 8 * 7),
            opts: OptCache::with_bytes(memory_bytes / 8),
            counters: Counters::default(),
            parallel_depth: if parallel { 12 } else { 0 },
            stopped: AtomicBool::new(false),
            symmetry: true,
        }
    }

    /// The same solver without the mirror symmetry of square boxes (every position is
    /// searched in its own orientation): for cross-checks and measurements.
    pub fn without_symmetry(mut self) -> Solver {
        self.symmetry = false;
        self
    }

    /// Whether this search identifies mirrored positions (square boxes only).
    fn mirrored(&self) -> bool {
        self.symmetry && self.problem.board.is_square()
    }

    /// The memo's key for (F, V, p): in a square box the smaller of the position and its
    /// mirror image (both have the same value), and whether the key is the mirror image.
    fn memo_key(&self, free: Mask, visited: Mask, at: u32) -> (Mask, Mask, u32, bool) {
        if !self.mirrored() {
            return (free, visited, at, false);
        }
        let b = &self.problem.board;
        let t = (
            b.transpose(free),
            b.transpose(visited),
            b.transpose_cell(at),
        );
        if t < (free, visited, at) {
            (t.0, t.1, t.2, true)
        } else {
            (free, visited, at, false)
        }
    }

    /// What the memo knows about (F, V, p) (a refutation in the orientation asked for).
    fn memo_get(&self, free: Mask, visited: Mask, at: u32) -> memo::Entry {
        let (f, v, a, mirror) = self.memo_key(free, visited, at);
        let mut e = self.memo.get(f, v, a);
        if mirror {
            e.refutation = e.refutation.map(|c| self.problem.board.transpose_cell(c));
        }
        e
    }

    /// [`Memo::learn`] for (F, V, p) under its memo key.
    fn memo_learn(
        &self,
        free: Mask,
        visited: Mask,
        at: u32,
        known: Interval,
        commit_from: i32,
        refutation: Option<u32>,
    ) {
        let (f, v, a, mirror) = self.memo_key(free, visited, at);
        let refutation = if mirror {
            refutation.map(|c| self.problem.board.transpose_cell(c))
        } else {
            refutation
        };
        self.memo.learn(f, v, a, known, commit_from, refutation);
    }

    /// The OPT cache's key for polygon `p`: the smaller of it and its mirror image in a
    /// square box (OPT is the same).
    fn opt_key(&self, p: Mask) -> Mask {
        if self.mirrored() {
            p.min(self.problem.board.transpose(p))
        } else {
            p
        }
    }

    /// The problem solved.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The live counters.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// How far the search has come at the root: (answers refuted, answers in all; 0 before the
    /// root is expanded). Answers decided by a memo carried over from a checkpoint count again
    /// as the run passes them, at once.
    pub fn root_progress(&self) -> (u64, u64) {
        let c = &self.counters;
        (
            c.root_refuted.load(Ordering::Relaxed),
            c.root_answers.load(Ordering::Relaxed),
        )
    }

    /// A snapshot of the counters.
    pub fn stats(&self) -> Stats {
        let c = &self.counters;
        Stats {
            robot_nodes: c.robot_nodes.load(Ordering::Relaxed),
            memo_hits: c.memo_hits.load(Ordering::Relaxed),
            opt_calls: c.opt_calls.load(Ordering::Relaxed),
            opt_lps: c.opt_lps.load(Ordering::Relaxed),
            completions: c.completions.load(Ordering::Relaxed),
        }
    }

    /// The root: the robot stood on (0, 0) seeing (0, 1) and (1, 0) free and stepped east.
    pub fn root(&self) -> (Mask, Mask, Mask) {
        let b = &self.problem.board;
        let free = bit(0) | bit(1) | bit(b.cols);
        let visited = bit(0) | bit(1);
        let known = bit(0) | b.neighbours(0);
        (free, visited, known)
    }

    /// Whether the adversary certifies the ratio in the box (the search runs to the end:
    /// nothing may call [`Solver::stop`] meanwhile).
    pub fn solve(&self) -> bool {
        self.search()
            .expect("solve() runs to the end; a stoppable run calls search()")
    }

    /// Whether the adversary certifies the ratio in the box, or `None` if [`Solver::stop`]
    /// was called before the search decided it.
    pub fn search(&self) -> Option<bool> {
        let (free, visited, known) = self.root();
        let root = Cancel {
            flag: AtomicBool::new(false),
            parent: None,
        };
        match self.adversary(free, visited, known, 1, 1, 0, &root) {
            Outcome::AdversaryWins => Some(true),
            Outcome::RobotWins => Some(false),
            Outcome::Cancelled => None,
        }
    }

    /// Makes a running [`Solver::search`] give up soon (from any thread): it returns `None`
    /// unless it has already decided. Nothing undecided is stored in the memo.
    pub fn stop(&self) {
        self.stopped.store(true, Ordering::Relaxed);
    }

    /// OPT of `p`, cached.
    pub fn opt(&self, p: Mask) -> u32 {
        match self.opt_at_most(p, u32::MAX) {
            Ok(o) => o,
            Err(_) => unreachable!("OPT is finite"),
        }
    }

    /// OPT of `p` if it is at most `limit`, else `Err` with a proven lower bound above
    /// `limit`; what is learnt is cached (a bound lets a later query start above it).
    fn opt_at_most(&self, p: Mask, limit: u32) -> Result<u32, u32> {
        let known = self.opt_bounds(p);
        let key = self.opt_key(p);
        if let Some(o) = known.value() {
            return if o <= limit { Ok(o) } else { Err(o) };
        }
        if known.lo > limit {
            return Err(known.lo);
        }
        self.counters.opt_calls.fetch_add(1, Ordering::Relaxed);
        let b = &self.problem.board;
        let (r, learnt) =
            match with_tours(|t| t.opt_at_most_within(b, p, known.lo, limit, IDA_STATES)) {
                Bounded::Done(r) => (r, None),
                Bounded::GaveUp(lo) => {
                    // A polygon the IDA* stalls on: the linear relaxation, then (rarely, when it
                    // leaves a gap) the IDA* again from the better bound, without a budget.
                    self.counters.opt_lps.fetch_add(1, Ordering::Relaxed);
                    let (lp_lo, lp_hi) = offline::opt_bounds_by_lp(
                        &b.polygon(p),
                        b.cell(0),
                        u64::from(known.hi),
                        LP_SOLVES,
                    );
                    let (lo, hi) = (lo.max(lp_lo as u32), known.hi.min(lp_hi as u32));
                    if lo == hi {
                        (
                            if hi <= limit { Ok(hi) } else { Err(hi) },
                            Some(OptBounds::exact(hi)),
                        )
                    } else {
                        (with_tours(|t| t.opt_at_most(b, p, lo, limit)), None)
                    }
                }
            };
        self.opts.put(
            key,
            learnt.unwrap_or(match r {
                Ok(o) => OptBounds::exact(o),
                Err(lb) => OptBounds {
                    lo: lb,
                    hi: u32::MAX,
                },
            }),
        );
        r
    }

    /// What is known about OPT of `p` without the exact search: the cached bounds, else the
    /// colour bound below and a greedy tour above (then cached).
    fn opt_bounds(&self, p: Mask) -> OptBounds {
        let key = self.opt_key(p);
        if let Some(known) = self.opts.get(key) {
            return known;
        }
        let b = &self.problem.board;
        let bounds = OptBounds {
            lo: cheap_opt_bound(b, p),
            hi: greedy_tour(b, p),
        };
        self.opts.put(key, bounds);
        bounds
    }

    /// The exact value of committing P = F at (F, V, p); with `steps`, may answer
    /// [`Commit::Hopeless`] without the exact need when bounds show that it cannot win with
    /// that many steps.
    fn commit(&self, free: Mask, visited: Mask, at: u32, steps: Option<i32>) -> Commit {
        let b = &self.problem.board;
        if !b.is_simple(free)
            || (self.problem.need_exit && b.exit_of(free).is_none())
            || !self.problem.restriction.allows_final(free, b.full())
        {
            return Commit::Illegal;
        }
        let Some(s) = steps else {
            self.counters.completions.fetch_add(1, Ordering::Relaxed);
            let Some(mc) = with_tours(|t| t.completion(b, free, visited, at)) else {
                return Commit::Illegal;
            };
            return Commit::Need(self.problem.value_needed(self.opt(free)) - mc as i32);
        };
        // Committing wins with s steps iff B (s + mc) >= A OPT for the exact completion mc.
        // Bounds first: the greedy completion above mc and a colour count below it, the
        // cached or cheap bounds on OPT (a greedy tour above it).
        let Some(mc_hi) = greedy_completion(b, free, visited, at) else {
            return Commit::Illegal;
        };
        let mc_lo = if free & !visited == 0 {
            // Nothing left to visit: the greedy walk is the walk home, exact.
            mc_hi
        } else {
            completion_lower_bound(b, free, visited, at).min(mc_hi)
        };
        let (mc_hi, mc_lo) = (mc_hi as i32, mc_lo as i32);
        let known = self.opt_bounds(free);
        let from = self.problem.value_needed(known.lo) - mc_hi;
        if s < from {
            return Commit::Hopeless(from);
        }
        if s >= self.problem.value_needed(known.hi) - mc_lo {
            // A known walk through P short enough against the least possible completion.
            let c = self.problem.value_needed(known.hi) - mc_lo;
            return if known.value().is_some() && mc_lo == mc_hi {
                Commit::Need(c)
            } else {
                Commit::WinsFrom(c)
            };
        }
        // The exact completion (unless its bounds meet), then the exact OPT searched only as
        // far as that completion allows: OPT above the limit loses. (Searching OPT first up
        // to the greedy completion's limit saves most exact completions but costs more in
        // the longer OPT searches than it saves.)
        let mc = if mc_lo == mc_hi {
            mc_hi
        } else {
            self.counters.completions.fetch_add(1, Ordering::Relaxed);
            let Some(mc) = with_tours(|t| t.completion(b, free, visited, at)) else {
                return Commit::Illegal;
            };
            mc as i32
        };
        if s >= self.problem.value_needed(known.hi) - mc {
            let c = self.problem.value_needed(known.hi) - mc;
            return if known.value().is_some() {
                Commit::Need(c)
            } else {
                Commit::WinsFrom(c)
            };
        }
        let limit = i64::from(self.problem.den) * i64::from(s + mc) / i64::from(self.problem.num);
        match self.opt_at_most(free, limit.clamp(0, i64::from(u32::MAX)) as u32) {
            Ok(opt) => Commit::Need(self.problem.value_needed(opt) - mc),
            Err(lb) => Commit::Hopeless(self.problem.value_needed(lb) - mc),
        }
    }

    /// The exact need of committing at (F, V, p), if the commit is legal.
    pub fn commit_need(&self, free: Mask, visited: Mask, at: u32) -> Option<i32> {
        match self.commit(free, visited, at, None) {
            Commit::Need(c) => Some(c),
            _ => None,
        }
    }

    /// The robot's moves from `at`: every seen-free unvisited cell with its distance through
    /// visited cells, nearest first (then in cell order).
    fn moves(&self, free: Mask, visited: Mask, at: u32) -> Vec<(u32, i32)> {
        let b = &self.problem.board;
        let mut out = Vec::new();
        let mut frontier = bit(at);
        let mut seen = frontier;
        let mut d = 0;
        let mut left = free & !visited;
        while frontier != 0 && left != 0 {
            let hit = b.nb4(frontier) & left;
            let mut t = hit;
            while t != 0 {
                out.push((t.trailing_zeros(), d + 1));
                t &= t - 1;
            }
            left &= !hit;
            frontier = b.nb4(frontier) & visited & !seen;
            seen |= frontier;
            d += 1;
        }
        out
    }

    /// The adversary's legal answers when the robot enters `f`: the free subsets of the
    /// unknown box neighbours that the restriction allows, fewest free first, with the new
    /// free and known sets.
    fn answers(&self, free: Mask, known: Mask, f: u32) -> Vec<(Mask, Mask, Mask)> {
        // Fewest free cells first: an answer that reveals little leaves the commit (and the
        // small blocks that win) within reach, and it is the answer that wins far more often
        // than the others, so an adversary node usually ends with its first answer (half the
        // robot nodes of most free first on 4 x 5 to 5 x 5, fewer than half in 4 x 6 at 9/8).
        const ORDER: [u32; 16] = [0, 1, 2, 4, 8, 3, 5, 6, 9, 10, 12, 7, 11, 13, 14, 15];
        let b = &self.problem.board;
        let unknown = b.neighbours(f) & !known;
        let known2 = known | unknown;
        let mut cells = [0u32; 4];
        let mut k = 0;
        let mut t = unknown;
        while t != 0 {
            cells[k] = t.trailing_zeros();
            k += 1;
            t &= t - 1;
        }
        ORDER
            .iter()
            .filter(|&&sub| sub >> k == 0)
            .filter_map(|&sub| {
                let add = (0..k)
                    .filter(|&j| sub >> j & 1 == 1)
                    .fold(0, |m, j| m | bit(cells[j]));
                let free2 = free | add;
                (self.problem.restriction.allows(add, free2, known2 & !free2)
                    && b.feasible(free2, known2, self.problem.need_exit))
                .then_some((add, free2, known2))
            })
            .collect()
    }

    /// Whether the adversary wins at robot node (F, V, K, p) with `s` steps made, reading and
    /// writing the memo.
    fn robot_wins_at(&self, free: Mask, visited: Mask, known: Mask, at: u32, s: i32) -> bool {
        let root = Cancel {
            flag: AtomicBool::new(false),
            parent: None,
        };
        self.robot(free, visited, known, at, s, u32::MAX, &root) == Outcome::AdversaryWins
    }

    #[allow(clippy::too_many_arguments)]
    fn robot(
        &self,
        free: Mask,
        visited: Mask,
        known: Mask,
        at: u32,
        s: i32,
        depth: u32,
        cancel: &Cancel<'_>,
    ) -> Outcome {
        if cancel.is_set() || self.stopped.load(Ordering::Relaxed) {
            return Outcome::Cancelled;
        }
        let e = self.memo_get(free, visited, at);
        if s >= e.need.hi {
            self.counters.memo_hits.fetch_add(1, Ordering::Relaxed);
            return Outcome::AdversaryWins;
        }
        if s <= e.need.lo {
            self.counters.memo_hits.fetch_add(1, Ordering::Relaxed);
            return Outcome::RobotWins;
        }
        self.counters.robot_nodes.fetch_add(1, Ordering::Relaxed);
        let robot_wins = |lo: i32| {
            self.memo_learn(free, visited, at, Interval { lo, hi: i32::MAX }, 0, None);
            Outcome::RobotWins
        };
        // What committing is worth; skipped when an earlier visit showed it needs more steps.
        let commit = if s >= e.commit_from {
            let commit = self.commit(free, visited, at, Some(s));
            let (hi, commit_from) = match commit {
                Commit::Illegal => (i32::MAX, i32::MAX),
                Commit::Hopeless(from) => (i32::MAX, from),
                Commit::Need(c) => (c, c),
                Commit::WinsFrom(c) => (c, 0),
            };
            self.memo_learn(
                free,
                visited,
                at,
                Interval { lo: i32::MIN, hi },
                commit_from,
                None,
            );
            commit
        } else {
            Commit::Hopeless(e.commit_from)
        };
        if let Commit::WinsFrom(c) = commit {
            // Committing wins with these steps (c <= s): the memo now holds need <= c.
            debug_assert!(c <= s);
            return Outcome::AdversaryWins;
        }
        if free & !visited == 0 {
            // Terminal: the polygon is F, the robot walks home; the commit's need is the need.
            return match commit {
                Commit::Hopeless(from) => {
                    self.memo_learn(
                        free,
                        visited,
                        at,
                        Interval {
                            lo: from - 1,
                            hi: i32::MAX,
                        },
                        0,
                        None,
                    );
                    Outcome::RobotWins
                }
                Commit::Illegal => robot_wins(i32::MAX - 1),
                Commit::WinsFrom(_) => unreachable!("answered above"),
                Commit::Need(c) => {
                    self.memo_learn(free, visited, at, Interval { lo: c - 1, hi: c }, 0, None);
                    if s >= c {
                        Outcome::AdversaryWins
                    } else {
                        Outcome::RobotWins
                    }
                }
            };
        }
        let mut hi = i32::MAX;
        if let Commit::Need(c) = commit {
            hi = c;
            if s >= c {
                return Outcome::AdversaryWins;
            }
        }
        let mut moves = self.moves(free, visited, at);
        // Nearest first; among equally near cells, the one with the most blocked or
        // out-of-box neighbours (following the walls leaves fewer pockets to come back for,
        // so the robot's refutation is usually found first).
        let b = &self.problem.board;
        let walls = |f: u32| {
            let nb = b.neighbours(f);
            4 - nb.count_ones() + (nb & known & !free).count_ones()
        };
        moves.sort_by_key(|&(f, d)| (d, std::cmp::Reverse(walls(f))));
        // The move that refuted the adversary on an earlier visit (with fewer steps) first.
        if let Some(r) = e.refutation
            && let Some(i) = moves.iter().position(|&(f, _)| f == r)
        {
            moves[..=i].rotate_right(1);
        }
        let mut refutation = None;
        let child = |&(f, d): &(u32, i32), c: &Cancel<'_>| {
            // Saturating: `robot_wins_at` searches at depth u32::MAX, below every split.
            let below = depth.saturating_add(1);
            self.adversary(free, visited | bit(f), known, f, s + d, below, c)
        };
        let outcome = if depth < self.parallel_depth && moves.len() > 1 {
            // Young brothers wait: the first (most promising) move alone, the others in
            // parallel only if it fails, so a good move order wastes no work on siblings.
            match child(&moves[0], cancel) {
                Outcome::AdversaryWins => {
                    let group = Cancel {
                        flag: AtomicBool::new(false),
                        parent: Some(cancel),
                    };
                    let results: Vec<Outcome> = moves[1..]
                        .par_iter()
                        .map(|m| {
                            let r = child(m, &group);
                            if r == Outcome::RobotWins {
                                group.flag.store(true, Ordering::Relaxed);
                            }
                            r
                        })
                        .collect();
                    if let Some(i) = results.iter().position(|&r| r == Outcome::RobotWins) {
                        refutation = Some(moves[i + 1].0);
                        Outcome::RobotWins
                    } else if results.contains(&Outcome::Cancelled) {
                        Outcome::Cancelled
                    } else {
                        Outcome::AdversaryWins
                    }
                }
                Outcome::RobotWins => {
                    refutation = Some(moves[0].0);
                    Outcome::RobotWins
                }
                Outcome::Cancelled => Outcome::Cancelled,
            }
        } else {
            let mut outcome = Outcome::AdversaryWins;
            for m in &moves {
                match child(m, cancel) {
                    Outcome::AdversaryWins => {}
                    other => {
                        refutation = Some(m.0);
                        outcome = other;
                        break;
                    }
                }
            }
            outcome
        };
        match outcome {
            Outcome::RobotWins => {
                self.memo_learn(
                    free,
                    visited,
                    at,
                    Interval {
                        lo: s,
                        hi: i32::MAX,
                    },
                    0,
                    refutation,
                );
                Outcome::RobotWins
            }
            Outcome::AdversaryWins => {
                self.memo_learn(
                    free,
                    visited,
                    at,
                    Interval {
                        lo: i32::MIN,
                        hi: s.min(hi),
                    },
                    0,
                    None,
                );
                Outcome::AdversaryWins
            }
            Outcome::Cancelled => Outcome::Cancelled,
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn adversary(
        &self,
        free: Mask,
        visited: Mask,
        known: Mask,
        f: u32,
        s: i32,
        depth: u32,
        cancel: &Cancel<'_>,
    ) -> Outcome {
        let answers = self.answers(free, known, f);
        let root = depth == 0;
        if root {
            self.counters
                .root_answers
                .store(answers.len() as u64, Ordering::Relaxed);
        }
        let refuted = |r: Outcome| {
            if root && r == Outcome::RobotWins {
                self.counters.root_refuted.fetch_add(1, Ordering::Relaxed);
            }
            r
        };
        if depth < self.parallel_depth && answers.len() > 1 {
            let group = Cancel {
                flag: AtomicBool::new(false),
                parent: Some(cancel),
            };
            let results: Vec<Outcome> = answers
                .par_iter()
                .map(|&(_, free2, known2)| {
                    let r = refuted(self.robot(free2, visited, known2, f, s, depth, &group));
                    if r == Outcome::AdversaryWins {
                        group.flag.store(true, Ordering::Relaxed);
                    }
                    r
                })
                .collect();
            return if results.contains(&Outcome::AdversaryWins) {
                Outcome::AdversaryWins
            } else if results.contains(&Outcome::Cancelled) {
                Outcome::Cancelled
            } else {
                Outcome::RobotWins
            };
        }
        for &(_, free2, known2) in &answers {
            match refuted(self.robot(free2, visited, known2, f, s, depth, cancel)) {
                Outcome::RobotWins => {}
                other => return other,
            }
        }
        Outcome::RobotWins
    }
}

#[cfg(test)]
mod tests;
