//! The bitboard OPT, completion and simplicity against the foundation's exact search and
//! polygon code on random polygons in boxes.

use super::board::{Board, Mask, bit};
use super::tours::{
    Bounded, Tours, bridge_bound, cheap_opt_bound, completion_lower_bound, greedy_tour,
};
use crate::grid::{Cell, CellSet};
use crate::offline::{SearchLimit, exact_completion, exact_tour};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// A random connected cell set of the box holding cell 0, grown cell by cell.
fn random_polygon(b: &Board, rng: &mut Pcg64, size: u32) -> Mask {
    let mut p: Mask = 1;
    while p.count_ones() < size {
        let frontier = b.nb4(p) & !p;
        let k = rng.random_range(0..frontier.count_ones());
        let mut t = frontier;
        for _ in 0..k {
            t &= t - 1;
        }
        p |= bit(t.trailing_zeros());
    }
    p
}

#[test]
fn opt_and_completion_agree_with_the_foundation_on_random_polygons() {
    let mut rng = Pcg64::seed_from_u64(11);
    let mut tours = Tours::new();
    let mut checked = 0;
    // Completions by each of the two exact methods.
    let (mut by_ida, mut by_held_karp) = (0, 0);
    for (rows, cols, trials) in [(4, 5, 150), (5, 6, 60), (3, 7, 60)] {
        let b = Board::new(rows, cols).unwrap();
        for _ in 0..trials {
            let size = rng.random_range(1..=b.cells.min(18));
            let p = random_polygon(&b, &mut rng, size);
            let poly = b.polygon(p);
            let opt = tours.opt(&b, p);
            let theirs = exact_tour(&poly, Cell::ORIGIN, SearchLimit::default())
                .expect("small polygons are solved")
                .len() as u32;
            assert_eq!(opt, theirs, "OPT of {p:x} in {rows}x{cols}");
            // The bounded query: exact when OPT is within the limit, else a proven bound
            // above the limit, from which a later query resumes.
            assert_eq!(tours.opt_at_most(&b, p, 0, opt), Ok(opt));
            if opt >= 2 {
                let Err(lb) = tours.opt_at_most(&b, p, 0, opt - 2) else {
                    panic!("OPT of {p:x} is not at most {}", opt - 2);
                };
                assert!(lb > opt - 2 && lb <= opt, "bound {lb} of {p:x}, OPT {opt}");
                assert_eq!(tours.opt_at_most(&b, p, lb, opt + 4), Ok(opt));
            }
            assert!(cheap_opt_bound(&b, p) <= opt);
            // The greedy walk is a real closed walk: never shorter than OPT.
            let walk = greedy_tour(&b, p);
            assert!(walk >= opt, "greedy walk {walk} of {p:x}, OPT {opt}");
            // A visited set: a connected prefix of a growth from 0, the robot on one of them.
            let k = rng.random_range(1..=size);
            let mut visited: Mask = 1;
            while visited.count_ones() < k {
                let frontier = b.nb4(visited) & p & !visited;
                visited |= frontier & frontier.wrapping_neg();
            }
            let cells: Vec<u32> = (0..b.cells).filter(|&i| visited >> i & 1 == 1).collect();
            let at = cells[rng.random_range(0..cells.len())];
            let set: CellSet = cells.iter().map(|&i| b.cell(i)).collect();
            let theirs = exact_completion(
                &poly,
                Cell::ORIGIN,
                &set,
                b.cell(at),
                SearchLimit::default(),
            );
            let ours = tours.completion(&b, p, visited, at);
            assert_eq!(
                ours.map(u64::from),
                theirs,
                "completion of {p:x} from {at}, V {visited:x}"
            );
            // The bounds a commit is settled with when they suffice.
            let ours = ours.expect("a connected polygon has a completion");
            let below = completion_lower_bound(&b, p, visited, at);
            let above = super::tours::greedy_completion(&b, p, visited, at).unwrap();
            assert!(
                below <= ours && ours <= above,
                "completion {ours} of {p:x} from {at}, V {visited:x}: bounds {below}, {above}"
            );
            if (p & !visited).count_ones() > super::tours::HELD_KARP_CELLS {
                by_ida += 1;
            } else {
                by_held_karp += 1;
            }
            assert_eq!(b.is_simple(p), poly.is_simple(), "simplicity of {p:x}");
            checked += 1;
        }
    }
    assert_eq!(checked, 270);
    assert!(
        by_ida >= 20 && by_held_karp >= 20,
        "both methods checked: IDA* {by_ida}, Held-Karp {by_held_karp}"
    );
}

#[test]
fn a_bounded_opt_search_gives_up_below_opt_and_the_relaxation_brackets_opt() {
    // The route of the game search's hard OPT queries: the IDA* within a few states, then
    // the branch and cut, checked against the unbounded IDA* on polygons of 20 to 40 cells.
    let b = Board::new(6, 8).unwrap();
    let mut tours = Tours::new();
    let mut rng = Pcg64::seed_from_u64(11);
    let (mut gave_up, mut proven) = (0, 0);
    for _ in 0..60 {
        let size = rng.random_range(20..=40);
        let p = random_polygon(&b, &mut rng, size);
        let opt = tours.opt(&b, p);
        match tours.opt_at_most_within(&b, p, 0, u32::MAX, 50) {
            Bounded::Done(r) => assert_eq!(r, Ok(opt), "{p:x}"),
            Bounded::GaveUp(lo) => {
                gave_up += 1;
                assert!(
                    lo <= opt && lo % 2 == 0,
                    "gave up at {lo} on {p:x}, OPT {opt}"
                );
            }
        }
        let upper = greedy_tour(&b, p);
        let (lo, hi) =
            crate::offline::opt_bounds_by_lp(&b.polygon(p), b.cell(0), upper.into(), 100);
        assert!(
            lo <= u64::from(opt) && u64::from(opt) <= hi,
            "[{lo}, {hi}] on {p:x}, OPT {opt}"
        );
        proven += usize::from(lo == hi);
    }
    // Both routes must be taken, or the brackets above were checked on nothing.
    assert!(gave_up > 0, "no search of 60 ran out of 50 states");
    assert!(proven > 0, "the relaxation proved OPT of none of 60");
}

#[test]
fn the_bridge_bound_is_exact_on_trees_and_below_opt_elsewhere() {
    let b = Board::new(4, 5).unwrap();
    let mut tours = Tours::new();
    // A path of 5 cells along the top row: 4 bridges, OPT 8.
    let path = 0b11111;
    assert_eq!(bridge_bound(&b, path), 8);
    assert_eq!(tours.opt(&b, path), 8);
    let mut rng = Pcg64::seed_from_u64(5);
    for _ in 0..100 {
        let size = rng.random_range(2..=20);
        let p = random_polygon(&b, &mut rng, size);
        assert!(bridge_bound(&b, p) <= tours.opt(&b, p), "{p:x}");
    }
}

#[test]
fn the_greedy_completion_is_an_upper_bound_and_exact_when_nothing_is_left() {
    let b = Board::new(4, 5).unwrap();
    let mut tours = Tours::new();
    let mut rng = Pcg64::seed_from_u64(3);
    for _ in 0..200 {
        let size = rng.random_range(1..=16);
        let p = random_polygon(&b, &mut rng, size);
        let mut visited: Mask = 1;
        let k = rng.random_range(1..=size);
        while visited.count_ones() < k {
            let frontier = b.nb4(visited) & p & !visited;
            visited |= frontier & frontier.wrapping_neg();
        }
        let at = 63 - visited.leading_zeros();
        let exact = tours
            .completion(&b, p, visited, at)
            .expect("a connected polygon has a completion");
        let greedy = super::tours::greedy_completion(&b, p, visited, at).unwrap();
        assert!(exact <= greedy, "{p:x} {visited:x} {at}");
        if visited == p {
            assert_eq!(exact, greedy);
        }
    }
}
