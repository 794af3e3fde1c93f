//! Offline optimal tours and their certificates.
//!
//! A *tour* of a polygon P from a start cell s is a closed walk from s (a list of moves) that
//! visits every cell of P; OPT is the length of a shortest tour. A grid result reports the
//! robot's steps against a tour the server found, with a lower bound proving how close that
//! tour is to OPT ([`certify_opt`]), so that anyone can re-check the score:
//!
//! - [`verify_witness`] checks that a walk is a tour;
//! - [`LowerBounds`] are three bounds on OPT computed in O(C);
//! - [`exact_tour`] and [`exact_completion`] solve small polygons exactly (at most
//!   [`MAX_EXACT_CELLS`] cells, within a [`SearchLimit`]);
//! - [`heuristic_tour`] finds good tours of large maps quickly;
//! - [`certify_opt_with`] proves OPT on large polygons by branch and cut on the tour's
//!   linear relaxation, its bounds re-checked in exact arithmetic ([`ProofLimit`]);
//! - [`search_ratio`] scores a walk as a search path (thesis, Chapter 4).
//!
//! Everything here is pure and deterministic.

mod blocks;
mod bounds;
mod exact;
mod graph;
mod heuristic;
mod lp;
mod witness;

#[cfg(test)]
mod tests;

pub use bounds::LowerBounds;
pub use exact::{
    MAX_EXACT_CELLS, SearchLimit, exact_completion, exact_completion_walk, exact_tour,
};
pub use heuristic::heuristic_tour;
pub use lp::ProofLimit;
pub use witness::{WitnessError, verify_witness};

use crate::grid::{Cell, Dir, Polygon};
use crate::ratio::Ratio;
use graph::Graph;

/// The node budget [`certify_opt`] gives the exact search on small polygons: a few hundred
/// milliseconds at worst, so certifying never holds up a result for long.
pub const CERTIFY_NODES: u64 = 300_000;

/// The iterated local search on the tour a proof leaves above its bound: at most
/// `KICKS_PER_CELL` kicks per cell, and no more once `PATIENCE_PER_CELL` per cell in a row
/// have found nothing shorter. Only after a proof that left a gap, which took minutes: run
/// before every proof it cost more than it saved (500 cells with 25 holes, 30 seeds: 52 s
/// of proofs against 43 s, a shorter start rarely cutting a proof short), and it closed none
/// of the five gaps of 2 that proofs leave at 500 and 1 000 cells (200 000 kicks met the
/// proof's tour each time, never below). On room-32-32-4 (682 cells) 20 000 kicks from the
/// heuristic's tour of 860 found 798.
const KICKS_PER_CELL: u32 = 32;
/// See [`KICKS_PER_CELL`]: the kicks per cell in a row without a shorter tour after which
/// the search stops.
const PATIENCE_PER_CELL: u32 = 8;

/// A checkable statement about OPT for one polygon and start: a tour of `length` moves, and a
/// proof that no tour is shorter than `lower_bound`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Certificate {
    /// The length of `witness`, an upper bound on OPT.
    pub length: u64,
    /// A proven lower bound on OPT: the best of [`LowerBounds`], or OPT itself when the
    /// exhaustive search of a small polygon finished (then it is "proved by exhaustive search"
    /// and equals `length`).
    pub lower_bound: u64,
    /// Whether `lower_bound == length`, i.e. `length` is OPT.
    pub exact: bool,
    /// A tour from the start, checked by [`verify_witness`] before it is returned.
    pub witness: Vec<Dir>,
}

/// Why no certificate could be made.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum OptError {
    /// The start is not a cell of the polygon.
    #[error("the start {0} is not a cell of the polygon")]
    StartOutside(Cell),
    /// Some cell cannot be reached from the start, so no tour exists.
    #[error("the polygon is not connected, so it has no tour")]
    Disconnected,
    /// The tour found failed its own check: a bug in this module, reported rather than
    /// published, since a result must never carry a witness that does not verify.
    #[error("internal error, the witness found does not verify: {0}")]
    Witness(#[from] WitnessError),
}

/// The LP budget for a certificate that must not hold a result up: blocks up to 300 cells,
/// 200 LPs each, which proves OPT on most polygons of that size in well under a second
/// (BENCHMARKS.md, "Exact OPT"), for a caller that wants a strong certificate at once.
pub const CERTIFY: ProofLimit = ProofLimit {
    max_lps: 200,
    max_cells: 300,
};

/// The budget of a proof that may take a while (seconds to minutes at 1 000 cells): what a
/// server runs in the background when [`certify_opt`] left a gap, replacing the result it
/// gave with the proven one.
pub const PROOF: ProofLimit = ProofLimit {
    max_lps: 5_000,
    max_cells: 5_000,
};

/// The best certificate for a tour of `p` from `start` that can be found quickly (what a
/// result is first scored against): [`certify_opt_with`] without linear programming
/// ([`ProofLimit::NONE`]).
pub fn certify_opt(p: &Polygon, start: Cell) -> Result<Certificate, OptError> {
    certify_opt_with(p, start, ProofLimit::NONE)
}

/// A certificate for a tour of `p` from `start`, with up to `limit` of linear programming
/// per block (see below); deterministic, whatever the machine.
///
/// The witness starts as the heuristic tour, the lower bound as the best of [`LowerBounds`].
/// On polygons of at most [`MAX_EXACT_CELLS`] cells whose tour does not meet the bound, an
/// exact search within [`CERTIFY_NODES`] nodes may prove OPT. When that leaves OPT open, the
/// polygon is certified block by block (OPT is the sum of the OPTs of the parts that cut
/// cells separate, `blocks`), and each block still open is given to the branch and cut on
/// the tour's linear relaxation (`lp`), whose bounds are checked in exact arithmetic and
/// whose integral tours become the witness when shorter; when a block is left open, the whole
/// polygon's relaxation is tried too. The witness is always verified (in
/// release builds too: the check is linear), and an error is returned instead of a
/// certificate that does not check.
pub fn certify_opt_with(
    p: &Polygon,
    start: Cell,
    limit: ProofLimit,
) -> Result<Certificate, OptError> {
    let whole = certify_whole(p, start, ProofLimit::NONE)?;
    if whole.exact {
        return Ok(whole);
    }
    let Some(split) = blocks::certify_by_blocks(p, start, limit) else {
        // One block: the linear relaxation of the whole.
        return certify_whole(p, start, limit);
    };
    let split = split?;
    let mut lower_bound = whole.lower_bound.max(split.lower_bound);
    let mut witness = if split.length < whole.length {
        verify_witness(p, start, &split.witness)?;
        split.witness
    } else {
        whole.witness
    };
    // A block left open: the whole polygon's own proof as well. The branch and cut is
    // sensitive to the order it meets cells in, and the whole can close what its block did
    // not (a 200-cell polygon whose 187-cell block stayed at 194 against 196 through 5 000
    // LPs, while the whole was proven in 107).
    if lower_bound < witness.len() as u64 && p.len() <= limit.max_cells && limit.max_lps > 0 {
        let again = certify_whole(p, start, limit)?;
        lower_bound = lower_bound.max(again.lower_bound);
        if again.witness.len() < witness.len() {
            witness = again.witness;
        }
    }
    let length = witness.len() as u64;
    Ok(Certificate {
        length,
        lower_bound,
        exact: lower_bound == length,
        witness,
    })
}

/// Bounds on OPT of the connected polygon `p` (at least two cells) from `start` by the branch
/// and cut alone within `max_lps` LP solves, starting from a tour of length `upper`:
/// `(lower, upper)`, equal when OPT is proven. For the game search, whose own exact search
/// stalls on a few of its larger polygons; nothing here is built as a certificate (only
/// lengths are kept, and the LP's bound is exact by its own dual check).
pub(crate) fn opt_bounds_by_lp(p: &Polygon, start: Cell, upper: u64, max_lps: u64) -> (u64, u64) {
    let mut upper = upper;
    if let Some(tour) = heuristic_tour(p, start) {
        upper = upper.min(tour.len() as u64);
    }
    let lower = LowerBounds::of(p).best().min(upper);
    if lower == upper {
        return (lower, upper);
    }
    let g = Graph::new(p);
    let limit = ProofLimit {
        max_lps,
        max_cells: usize::MAX,
    };
    let proof = lp::prove(&g, g.index[&start], upper, limit);
    if let Some(tour) = proof.tour {
        upper = upper.min(tour.len() as u64);
    }
    (lower.max(proof.lower_bound).min(upper), upper)
}

/// [`certify_opt`] of `p` as one piece: the heuristic tour, the counting bounds, the exact
/// search on small polygons, and the linear relaxation within `limit` when a gap is left.
fn certify_whole(p: &Polygon, start: Cell, limit: ProofLimit) -> Result<Certificate, OptError> {
    if !p.contains(start) {
        return Err(OptError::StartOutside(start));
    }
    let mut witness = heuristic_tour(p, start).ok_or(OptError::Disconnected)?;
    let mut lower_bound = LowerBounds::of(p).best();
    // Only search when the bound leaves a gap: on trees and most rectangles it does not.
    if (witness.len() as u64) > lower_bound
        && p.len() <= MAX_EXACT_CELLS
        && let Some(opt) = exact_tour(p, start, SearchLimit::nodes(CERTIFY_NODES))
    {
        // The search is exhaustive: its length is OPT, proved, hence a lower bound.
        lower_bound = lower_bound.max(opt.len() as u64);
        if opt.len() < witness.len() {
            witness = opt;
        }
    }
    if (witness.len() as u64) > lower_bound && p.len() <= limit.max_cells && limit.max_lps > 0 {
        let g = Graph::new(p);
        let s = g.index[&start];
        let proof = lp::prove(&g, s, witness.len() as u64, limit);
        lower_bound = lower_bound.max(proof.lower_bound);
        if let Some(tour) = proof.tour
            && tour.len() < witness.len()
        {
            witness = tour;
        }
        if (witness.len() as u64) > lower_bound {
            let n = g.len() as u32;
            witness = heuristic::kick_walk(
                &g,
                s,
                &witness,
                KICKS_PER_CELL * n,
                PATIENCE_PER_CELL * n,
                0,
            );
        }
    }
    verify_witness(p, start, &witness)?;
    let length = witness.len() as u64;
    debug_assert!(lower_bound <= length, "a lower bound above a tour");
    Ok(Certificate {
        length,
        lower_bound,
        exact: lower_bound == length,
        witness,
    })
}

/// The search ratio of `path` from `start` (thesis, Definition 4.1, blind agent): the largest,
/// over cells q != `start` that the path visits, of (moves until q is first entered) /
/// (shortest-path distance from `start` to q inside `p`).
///
/// Cells the path never visits are ignored (a finished game visits all of them), and so is any
/// part of the path outside `p` (such a path is illegal anyway). `None` if the path never
/// enters a cell of `p` other than the start; the value is at least 1 otherwise.
pub fn search_ratio(p: &Polygon, start: Cell, path: &[Dir]) -> Option<Ratio> {
    let g = Graph::new(p);
    let s = *g.index.get(&start)?;
    let dist = g.bfs_all(s);
    let mut first = vec![false; g.len()];
    first[s as usize] = true;
    // The best (steps, distance) so far, compared exactly by cross-multiplication.
    let mut best: Option<(u64, u64)> = None;
    let mut at = start;
    for (i, &d) in path.iter().enumerate() {
        at = at.step(d);
        let Some(&v) = g.index.get(&at) else {
            continue;
        };
        if std::mem::replace(&mut first[v as usize], true) {
            continue;
        }
        if dist[v as usize] == u32::MAX {
            // Reached only by leaving the polygon: no shortest path to compare with.
            continue;
        }
        let (steps, sp) = (i as u64 + 1, u64::from(dist[v as usize]));
        if best.is_none_or(|(bs, bd)| {
            u128::from(steps) * u128::from(bd) > u128::from(bs) * u128::from(sp)
        }) {
            best = Some((steps, sp));
        }
    }
    best.map(|(steps, sp)| Ratio::of_counts(steps, sp))
}
