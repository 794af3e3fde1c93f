//! Cross-checks of the bounds, the exact search, the heuristic and the certificates.

use super::*;
use crate::grid::CellSet;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::collections::{BTreeSet, VecDeque};

fn rect(m: i32, n: i32) -> Polygon {
    Polygon::new((0..m).flat_map(|x| (0..n).map(move |y| Cell::new(x, y))))
}

fn len(w: &[Dir]) -> u64 {
    w.len() as u64
}

/// OPT by plain breadth-first search over (cell, visited set): slow, but it shares nothing
/// with the IDA* (no estimates, no table), so it is an independent oracle for tiny polygons.
fn brute_force_completion(p: &Polygon, start: Cell, visited: &CellSet, position: Cell) -> u64 {
    let cells = p.sorted_cells();
    assert!(cells.len() <= 16);
    let idx = |c: Cell| cells.iter().position(|&d| d == c);
    let full = (1u32 << cells.len()) - 1;
    let t = idx(start).unwrap();
    let x = idx(position).unwrap();
    let mut m0 = 1u32 << x;
    for c in visited {
        m0 |= 1 << idx(*c).unwrap();
    }
    let mut dist = vec![u64::MAX; cells.len() << cells.len()];
    let key = |v: usize, m: u32| (m as usize) * cells.len() + v;
    dist[key(x, m0)] = 0;
    let mut queue = VecDeque::from([(x, m0)]);
    while let Some((v, m)) = queue.pop_front() {
        let d = dist[key(v, m)];
        if v == t && m == full {
            return d;
        }
        for n in cells[v].neighbours() {
            if let Some(w) = idx(n) {
                let mw = m | 1 << w;
                if dist[key(w, mw)] == u64::MAX {
                    dist[key(w, mw)] = d + 1;
                    queue.push_back((w, mw));
                }
            }
        }
    }
    panic!("no tour: the polygon is not connected");
}

fn brute_force_opt(p: &Polygon, start: Cell) -> u64 {
    brute_force_completion(p, start, &CellSet::from_iter([start]), start)
}

/// Every fixed polyomino (up to translation) of each size 1..=max, by growing each polyomino
/// of size k by one neighbouring cell and deduplicating normalised cell lists.
fn polyominoes(max: usize) -> Vec<Vec<Vec<Cell>>> {
    let normalise = |cells: &BTreeSet<(i32, i32)>| -> Vec<(i32, i32)> {
        let mx = cells.iter().map(|c| c.0).min().unwrap();
        let my = cells.iter().map(|c| c.1).min().unwrap();
        cells.iter().map(|&(x, y)| (x - mx, y - my)).collect()
    };
    let mut levels: Vec<BTreeSet<Vec<(i32, i32)>>> = vec![BTreeSet::from([vec![(0, 0)]])];
    while levels.len() < max {
        let mut next = BTreeSet::new();
        for poly in levels.last().unwrap() {
            let set: BTreeSet<(i32, i32)> = poly.iter().copied().collect();
            for &(x, y) in poly {
                for (dx, dy) in [(0, 1), (1, 0), (0, -1), (-1, 0)] {
                    let c = (x + dx, y + dy);
                    if !set.contains(&c) {
                        let mut grown = set.clone();
                        grown.insert(c);
                        next.insert(normalise(&grown));
                    }
                }
            }
        }
        levels.push(next);
    }
    levels
        .into_iter()
        .map(|l| {
            l.into_iter()
                .map(|p| p.into_iter().map(|(x, y)| Cell::new(x, y)).collect())
                .collect()
        })
        .collect()
}

/// Whether the polygon's adjacency graph is a tree (connected, C - 1 edges).
fn is_tree(p: &Polygon) -> bool {
    let edges: usize = p
        .cells()
        .map(|c| {
            [Dir::N, Dir::E]
                .iter()
                .filter(|&&d| p.contains(c.step(d)))
                .count()
        })
        .sum();
    p.is_connected() && edges + 1 == p.len()
}

/// A random polyomino of `n` cells grown from the origin.
fn random_polyomino(rng: &mut Pcg64, n: usize, tree: bool) -> Polygon {
    let mut cells = vec![Cell::ORIGIN];
    let mut set = CellSet::from_iter([Cell::ORIGIN]);
    let mut tries = 0;
    while cells.len() < n && tries < 100 * n {
        tries += 1;
        let from = cells[rng.random_range(0..cells.len())];
        let c = from.step(Dir::ALL[rng.random_range(0..4)]);
        if set.contains(&c) {
            continue;
        }
        // For a tree, the new cell may touch only the cell it grows from.
        if tree && c.neighbours().iter().filter(|q| set.contains(q)).count() != 1 {
            continue;
        }
        set.insert(c);
        cells.push(c);
    }
    Polygon::new(cells)
}

/// The common checks for one polygon and start: bounds <= OPT <= heuristic, all witnesses
/// verify, the certificate is consistent. Returns (best lower bound, OPT, heuristic length).
fn check_all(p: &Polygon, start: Cell) -> (u64, u64, u64) {
    let lb = LowerBounds::of(p);
    let opt = exact_tour(p, start, SearchLimit::default()).expect("small polygon");
    let heur = heuristic_tour(p, start).expect("connected");
    verify_witness(p, start, &opt).unwrap();
    verify_witness(p, start, &heur).unwrap();
    assert!(
        lb.best() <= len(&opt),
        "bound {lb:?} above OPT {}",
        opt.len()
    );
    assert!(len(&opt) <= len(&heur));
    assert!(len(&heur) <= 2 * (p.len() as u64).saturating_sub(1));
    let cert = certify_opt(p, start).unwrap();
    assert_eq!(
        cert.length,
        len(&opt),
        "certify finds OPT on small polygons"
    );
    assert!(cert.exact && cert.lower_bound == cert.length);
    (lb.best(), len(&opt), len(&heur))
}

#[test]
fn polyomino_enumeration_has_the_known_counts() {
    let counts: Vec<usize> = polyominoes(8).iter().map(Vec::len).collect();
    assert_eq!(counts, [1, 2, 6, 19, 63, 216, 760, 2725]);
}

#[test]
fn every_polyomino_up_to_8_cells_from_every_start() {
    let mut checked = 0;
    for level in polyominoes(8) {
        for cells in level {
            let p = Polygon::new(cells.iter().copied());
            let tree = is_tree(&p);
            for &s in &cells {
                let (lb, opt, _) = check_all(&p, s);
                if tree {
                    assert_eq!(lb, opt, "the cut-vertex bound is OPT on trees");
                }
                if cells.len() <= 6 || s == cells[0] {
                    assert_eq!(opt, brute_force_opt(&p, s), "{cells:?} from {s}");
                }
                checked += 1;
            }
        }
    }
    // sum over k of k * (number of k-ominoes)
    assert_eq!(
        checked,
        1 + 2 * 2 + 3 * 6 + 4 * 19 + 5 * 63 + 6 * 216 + 7 * 760 + 8 * 2725
    );
}

#[test]
fn one_cell_has_the_empty_tour() {
    let p = Polygon::new([Cell::ORIGIN]);
    let lb = LowerBounds::of(&p);
    assert_eq!(lb.best(), 0);
    assert_eq!(
        exact_tour(&p, Cell::ORIGIN, SearchLimit::default()),
        Some(vec![])
    );
    assert_eq!(heuristic_tour(&p, Cell::ORIGIN), Some(vec![]));
    let cert = certify_opt(&p, Cell::ORIGIN).unwrap();
    assert_eq!((cert.length, cert.lower_bound, cert.exact), (0, 0, true));
    assert_eq!(search_ratio(&p, Cell::ORIGIN, &[]), None);
}

#[test]
fn rectangles_have_opt_mn_or_mn_plus_one() {
    for m in 2..=6 {
        for n in 2..=7 {
            let p = rect(m, n);
            let c = (m * n) as u64;
            let expect = if c.is_multiple_of(2) { c } else { c + 1 };
            let lb = LowerBounds::of(&p);
            assert_eq!(lb.best(), expect, "{m}x{n}");
            let heur = heuristic_tour(&p, Cell::ORIGIN).unwrap();
            verify_witness(&p, Cell::ORIGIN, &heur).unwrap();
            assert_eq!(len(&heur), expect, "heuristic on {m}x{n}");
            let opt = exact_tour(&p, Cell::ORIGIN, SearchLimit::default()).unwrap();
            verify_witness(&p, Cell::ORIGIN, &opt).unwrap();
            assert_eq!(len(&opt), expect, "exact on {m}x{n}");
            let cert = certify_opt(&p, Cell::ORIGIN).unwrap();
            assert!(cert.exact && cert.length == expect);
        }
    }
}

#[test]
fn trees_need_twice_their_edges() {
    // A path of 12 cells, a comb, and random trees.
    let path = Polygon::new((0..12).map(|x| Cell::new(x, 0)));
    let comb = Polygon::new(
        (0..9).map(|x| Cell::new(x, 0)).chain(
            (0..9)
                .step_by(2)
                .flat_map(|x| (1..4).map(move |y| Cell::new(x, y))),
        ),
    );
    let mut rng = Pcg64::seed_from_u64(7);
    let mut trees = vec![path, comb];
    trees.extend((0..40).map(|i| random_polyomino(&mut rng, 4 + i % 17, true)));
    for p in trees {
        assert!(is_tree(&p));
        let c = p.len() as u64;
        let lb = LowerBounds::of(&p);
        assert_eq!(lb.cut_vertex, 2 * (c - 1));
        for s in p.sorted_cells() {
            let heur = heuristic_tour(&p, s).unwrap();
            verify_witness(&p, s, &heur).unwrap();
            assert_eq!(len(&heur), 2 * (c - 1));
        }
        let s = p.sorted_cells()[0];
        let opt = exact_tour(&p, s, SearchLimit::default()).unwrap();
        assert_eq!(len(&opt), 2 * (c - 1));
        let cert = certify_opt(&p, s).unwrap();
        assert!(cert.exact && cert.length == 2 * (c - 1));
    }
}

#[test]
fn large_trees_get_an_exact_certificate_from_the_bound() {
    // A comb of 2 000 cells: far beyond the exact search, but the cut-vertex bound meets the
    // depth-first tour.
    let p = Polygon::new(
        (0..200).map(|x| Cell::new(x, 0)).chain(
            (0..200)
                .step_by(2)
                .flat_map(|x| (1..19).map(move |y| Cell::new(x, y))),
        ),
    );
    assert!(is_tree(&p));
    let cert = certify_opt(&p, Cell::ORIGIN).unwrap();
    assert!(cert.exact);
    assert_eq!(cert.length, 2 * (p.len() as u64 - 1));
}

#[test]
fn cut_vertex_bound_counts_components() {
    // A plus sign: the centre splits it into 4, the arms are leaves: 4 + 4 = 8 = 2(C-1).
    let (p, _) = Polygon::from_rows(&["#.#", "...", "#.#"], Cell::ORIGIN);
    assert_eq!(LowerBounds::of(&p).cut_vertex, 8);
    // Two 2x2 squares joined by a one-cell bridge: the bridge and its two ends are cut
    // vertices (2 components each), the other 6 cells count 1.
    let (p, _) = Polygon::from_rows(&["..#..", "....."], Cell::ORIGIN);
    let lb = LowerBounds::of(&p);
    assert_eq!(lb.cut_vertex, 6 + 3 * 2);
    assert_eq!(lb.cells, 9);
    assert_eq!(lb.colour, 10);
    assert_eq!(check_all(&p, Cell::ORIGIN).1, 12);
}

#[test]
fn completions_match_brute_force() {
    let mut rng = Pcg64::seed_from_u64(11);
    for _ in 0..200 {
        let n = rng.random_range(2..=10);
        let p = random_polyomino(&mut rng, n, false);
        let cells = p.sorted_cells();
        let start = cells[rng.random_range(0..cells.len())];
        let position = cells[rng.random_range(0..cells.len())];
        let visited: CellSet = cells
            .iter()
            .copied()
            .filter(|_| rng.random_bool(0.4))
            .chain([start])
            .collect();
        let got = exact_completion(&p, start, &visited, position, SearchLimit::default());
        assert_eq!(
            got,
            Some(brute_force_completion(&p, start, &visited, position))
        );
        // The walk itself finishes the tour.
        let walk =
            exact_completion_walk(&p, start, &visited, position, SearchLimit::default()).unwrap();
        let mut seen = visited.clone();
        seen.insert(position);
        let mut at = position;
        for d in &walk {
            at = at.step(*d);
            assert!(p.contains(at));
            seen.insert(at);
        }
        assert_eq!(at, start);
        assert_eq!(seen.len(), p.len());
    }
}

#[test]
fn exact_search_gives_up_instead_of_hanging() {
    let big = rect(9, 9);
    assert_eq!(exact_tour(&big, Cell::ORIGIN, SearchLimit::default()), None);
    let p = rect(5, 5);
    assert_eq!(exact_tour(&p, Cell::ORIGIN, SearchLimit::nodes(3)), None);
    let capped = SearchLimit {
        max_nodes: 1_000_000,
        max_length: Some(25),
    };
    assert_eq!(exact_tour(&p, Cell::ORIGIN, capped), None, "OPT is 26");
    let enough = SearchLimit {
        max_length: Some(26),
        ..capped
    };
    assert_eq!(
        exact_tour(&p, Cell::ORIGIN, enough).map(|w| w.len()),
        Some(26)
    );
    // Outside the polygon, or disconnected: no answer.
    assert_eq!(
        exact_tour(&p, Cell::new(9, 9), SearchLimit::default()),
        None
    );
    let split = Polygon::new([Cell::new(0, 0), Cell::new(2, 0)]);
    assert_eq!(
        exact_tour(&split, Cell::ORIGIN, SearchLimit::default()),
        None
    );
}

#[test]
fn certify_rejects_bad_inputs() {
    let split = Polygon::new([Cell::new(0, 0), Cell::new(2, 0)]);
    assert_eq!(
        certify_opt(&split, Cell::ORIGIN),
        Err(OptError::Disconnected)
    );
    assert_eq!(
        certify_opt(&split, Cell::new(1, 0)),
        Err(OptError::StartOutside(Cell::new(1, 0)))
    );
}

#[test]
fn tampered_witnesses_are_rejected() {
    let p = rect(2, 2);
    let s = Cell::ORIGIN;
    let good = [Dir::N, Dir::E, Dir::S, Dir::W];
    assert_eq!(verify_witness(&p, s, &good), Ok(()));
    assert_eq!(
        verify_witness(&p, s, &[Dir::N, Dir::N, Dir::S, Dir::E, Dir::S, Dir::W]),
        Err(WitnessError::LeavesPolygon {
            step: 2,
            cell: Cell::new(0, 2)
        })
    );
    assert_eq!(
        verify_witness(&p, s, &[Dir::N, Dir::S]),
        Err(WitnessError::Unvisited {
            cell: Cell::new(1, 0),
            missing: 2
        })
    );
    assert_eq!(
        verify_witness(&p, s, &[Dir::N, Dir::E, Dir::S]),
        Err(WitnessError::NotClosed {
            end: Cell::new(1, 0),
            start: s
        })
    );
    assert_eq!(
        verify_witness(&p, Cell::new(5, 5), &good),
        Err(WitnessError::StartOutside(Cell::new(5, 5)))
    );
    // Tampering with a real certificate: drop a move, swap one.
    let cert = certify_opt(&rect(4, 3), s).unwrap();
    let mut w = cert.witness.clone();
    w.pop();
    assert!(verify_witness(&rect(4, 3), s, &w).is_err());
    let mut w = cert.witness.clone();
    w[0] = w[0].reverse();
    assert!(verify_witness(&rect(4, 3), s, &w).is_err());
}

#[test]
fn search_ratio_of_a_corridor_walk_is_one() {
    let p = Polygon::new((0..10).map(|x| Cell::new(x, 0)));
    let walk: Vec<Dir> = std::iter::repeat_n(Dir::E, 9)
        .chain(std::iter::repeat_n(Dir::W, 9))
        .collect();
    assert_eq!(
        search_ratio(&p, Cell::ORIGIN, &walk),
        Some(Ratio::of_counts(1, 1))
    );
    assert_eq!(search_ratio(&p, Cell::ORIGIN, &[]), None);
}

#[test]
fn search_ratio_by_hand() {
    // The corridor [-2, 2] from 0, walked E E W W W W E E: cells 1 and 2 are found at once
    // (1/1, 2/2), -1 after 5 moves at distance 1, -2 after 6 moves at distance 2: max 5.
    let p = Polygon::new((-2..=2).map(|x| Cell::new(x, 0)));
    assert_eq!(
        search_ratio(&p, Cell::ORIGIN, &parse("EEWWWWEE")),
        Some(Ratio::of_counts(5, 1))
    );
    // A fork: a stem [0,0] [1,0] [2,0] and two arms of 2 cells north and south of [2,0],
    // walked E E N N S S S S. Found: [1,0] 1/1, [2,0] 2/2, [2,1] 3/3, [2,2] 4/4, [2,-1] 7/3,
    // [2,-2] 8/4. The maximum is the proper fraction 7/3.
    let fork = Polygon::new(
        [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2), (2, -1), (2, -2)].map(|(x, y)| Cell::new(x, y)),
    );
    assert_eq!(
        search_ratio(&fork, Cell::ORIGIN, &parse("EENNSSSS")),
        Some(Ratio::new(7, 3))
    );
    // Revisits and moves after the last new cell do not count.
    assert_eq!(
        search_ratio(&fork, Cell::ORIGIN, &parse("EENNSSSSNNWW")),
        Some(Ratio::new(7, 3))
    );
}

fn parse(s: &str) -> Vec<Dir> {
    crate::grid::parse_moves(s).unwrap()
}

/// A maze with corridors of width 2: a random depth-first maze on a `k` x `k` grid of rooms,
/// each room and each open wall drawn as 2x2 cells.
fn wide_maze(k: i32, seed: u64) -> Polygon {
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut open = CellSet::default();
    let mut seen = CellSet::from_iter([Cell::ORIGIN]);
    let mut stack = vec![Cell::ORIGIN];
    let block = |c: Cell, open: &mut CellSet| {
        for dx in 0..2 {
            for dy in 0..2 {
                open.insert(Cell::new(c.x + dx, c.y + dy));
            }
        }
    };
    block(Cell::ORIGIN, &mut open);
    while let Some(&room) = stack.last() {
        let next: Vec<Dir> = Dir::ALL
            .into_iter()
            .filter(|&d| {
                let r = room.step(d);
                (0..k).contains(&r.x) && (0..k).contains(&r.y) && !seen.contains(&r)
            })
            .collect();
        if next.is_empty() {
            stack.pop();
            continue;
        }
        let d = next[rng.random_range(0..next.len())];
        let r = room.step(d);
        seen.insert(r);
        stack.push(r);
        // Rooms sit at multiples of 3 cells; the wall between two rooms is opened 2 wide.
        let (dx, dy) = d.delta();
        let at = |c: Cell| Cell::new(3 * c.x, 3 * c.y);
        block(at(r), &mut open);
        block(
            Cell::new(at(room).x + dx * 2, at(room).y + dy * 2),
            &mut open,
        );
    }
    Polygon::new(open)
}

#[test]
fn wide_maze_heuristic_is_close_to_the_bound() {
    let p = wide_maze(30, 3);
    assert!(p.is_connected());
    let cert = certify_opt(&p, Cell::ORIGIN).unwrap();
    let ratio = cert.length as f64 / cert.lower_bound as f64;
    assert!(
        ratio < 1.15,
        "tour {} vs bound {}",
        cert.length,
        cert.lower_bound
    );
}

/// The component of `[0,0]` in a `w` x `h` rectangle with random blocked cells: polygons with
/// holes, dead ends and rooms, too large for the exact search.
fn swiss_cheese(rng: &mut Pcg64, w: i32, h: i32, blocked: f64) -> Polygon {
    let all = Polygon::new(
        (0..w)
            .flat_map(|x| (0..h).map(move |y| Cell::new(x, y)))
            .filter(|&c| c == Cell::ORIGIN || !rng.random_bool(blocked)),
    );
    Polygon::new(all.bfs(Cell::ORIGIN).into_keys())
}

#[test]
fn heuristic_tours_of_large_polygons_verify() {
    let mut rng = Pcg64::seed_from_u64(5);
    for i in 0..60 {
        let p = swiss_cheese(
            &mut rng,
            10 + i % 25,
            8 + i % 17,
            0.1 + 0.01 * f64::from(i % 30),
        );
        let cells = p.sorted_cells();
        let s = cells[rng.random_range(0..cells.len())];
        let tour = heuristic_tour(&p, s).unwrap();
        assert_eq!(verify_witness(&p, s, &tour), Ok(()));
        let c = p.len() as u64;
        assert!(LowerBounds::of(&p).best() <= len(&tour));
        assert!(len(&tour) <= 2 * (c - 1));
        let cert = certify_opt(&p, s).unwrap();
        assert!(cert.lower_bound <= cert.length && cert.length <= len(&tour));
        assert_eq!(cert.exact, cert.lower_bound == cert.length);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn random_polyominoes_are_sandwiched(seed in any::<u64>(), n in 2usize..=14, pick in any::<usize>()) {
        let mut rng = Pcg64::seed_from_u64(seed);
        let p = random_polyomino(&mut rng, n, false);
        let cells = p.sorted_cells();
        let s = cells[pick % cells.len()];
        let lb = LowerBounds::of(&p).best();
        let opt = exact_tour(&p, s, SearchLimit::default()).unwrap();
        let heur = heuristic_tour(&p, s).unwrap();
        prop_assert!(verify_witness(&p, s, &opt).is_ok());
        prop_assert!(verify_witness(&p, s, &heur).is_ok());
        prop_assert!(lb <= len(&opt));
        prop_assert!(len(&opt) <= len(&heur));
        if cells.len() <= 10 {
            prop_assert_eq!(len(&opt), brute_force_opt(&p, s));
        }
    }
}

#[test]
fn exact_search_solves_20_cell_polyominoes_within_the_default_budget() {
    let mut rng = Pcg64::seed_from_u64(20);
    for i in 0..300 {
        let p = if i % 2 == 0 {
            random_polyomino(&mut rng, 20, false)
        } else {
            swiss_cheese(&mut rng, 5, 5, 0.2)
        };
        let cells = p.sorted_cells();
        let s = cells[rng.random_range(0..cells.len())];
        let opt = exact_tour(&p, s, SearchLimit::default()).expect("solved within the budget");
        assert!(LowerBounds::of(&p).best() <= len(&opt));
        assert!(len(&opt) <= len(&heuristic_tour(&p, s).unwrap()));
    }
}

/// OPT is additive over the blocks: the block-by-block certificate of small random polygons,
/// from every kind of start, is a verified tour of exactly OPT with OPT as its lower bound.
#[test]
fn the_blocks_certificate_is_opt_on_small_polygons() {
    let mut rng = Pcg64::seed_from_u64(7);
    let mut split = 0;
    for i in 0..400 {
        let p = random_polyomino(&mut rng, 4 + i % 14, i % 5 == 0);
        let cells = p.sorted_cells();
        let s = cells[rng.random_range(0..cells.len())];
        let opt = len(&exact_tour(&p, s, SearchLimit::default()).unwrap());
        let Some(cert) = blocks::certify_by_blocks(&p, s, ProofLimit::NONE) else {
            continue;
        };
        split += 1;
        let cert = cert.unwrap();
        verify_witness(&p, s, &cert.witness).unwrap();
        assert_eq!(
            (cert.length, cert.lower_bound),
            (opt, opt),
            "{:?}",
            p.drawing(s).rows
        );
        assert!(cert.exact);
    }
    assert!(split > 200, "only {split} polygons had more than one block");
}

/// The final polygon of a `grid/simple-search@1` game of three blocks (27 cells) that the
/// single exact search left open (tour 36, bound 34): block by block, OPT is exact.
#[test]
fn chained_blocks_get_an_exact_opt() {
    let rows = [
        "#########",
        "#S...####",
        "#...#####",
        "#......##",
        "#.#...###",
        "###.....#",
        "###.#..##",
        "#####..##",
        "#########",
    ];
    let (p, starts) = Polygon::from_rows(&rows, Cell::ORIGIN);
    let start = starts[0];
    assert_eq!(p.len(), 27);
    let whole = certify_whole(&p, start, ProofLimit::NONE).unwrap();
    assert!(
        !whole.exact,
        "the single search now settles it: pick a harder polygon"
    );
    let cert = certify_opt(&p, start).unwrap();
    verify_witness(&p, start, &cert.witness).unwrap();
    assert!(cert.exact, "{cert:?}");
    assert_eq!(cert.length, cert.lower_bound);
    assert!(cert.length <= whole.length && cert.lower_bound >= whole.lower_bound);
}

/// A corridor of 100 000 cells with a room at each end: deep block trees need no deep stack.
#[test]
fn a_long_corridor_of_blocks_certifies_without_recursion() {
    let mut cells: Vec<Cell> = (0..100_000).map(|x| Cell::new(x, 0)).collect();
    for x in [0, 99_998] {
        cells.extend([Cell::new(x, 1), Cell::new(x + 1, 1)]);
    }
    let p = Polygon::new(cells);
    let cert = certify_opt(&p, Cell::ORIGIN).unwrap();
    assert!(cert.exact);
    // Each room is a 2x2 square (OPT 4), the corridor between them 99 997 bridges.
    assert_eq!(cert.length, 4 + 4 + 2 * 99_997);
}

/// OPT by Held-Karp on the cells' shortest-path distances: the shortest closed walk through
/// every cell is the shortest Hamiltonian cycle of the distance matrix (a walk between two
/// consecutive first visits is at least their distance). Dynamic programming over subsets of
/// the cells other than the start, so up to 18 cells; it shares nothing with the LP, the
/// IDA* or the breadth-first oracle above.
fn held_karp_opt(p: &Polygon, start: Cell) -> u64 {
    let cells = p.sorted_cells();
    assert!(cells.len() <= 18, "Held-Karp is for at most 18 cells");
    let n = cells.len();
    if n == 1 {
        return 0;
    }
    let s = cells.iter().position(|&c| c == start).expect("start in p");
    // The others, numbered 0..k.
    let others: Vec<usize> = (0..n).filter(|&i| i != s).collect();
    let k = others.len();
    let dist: Vec<Vec<u64>> = cells
        .iter()
        .map(|&c| {
            let d = p.bfs(c);
            cells.iter().map(|q| u64::from(d[q])).collect()
        })
        .collect();
    // best[mask * k + j]: the shortest walk from the start through exactly `mask`, ending on
    // others[j] (a member of mask).
    let mut best = vec![u64::MAX; k << k];
    for j in 0..k {
        best[(1 << j) * k + j] = dist[s][others[j]];
    }
    for mask in 1usize..1 << k {
        for j in 0..k {
            let here = best[mask * k + j];
            if here == u64::MAX || mask & 1 << j == 0 {
                continue;
            }
            for (t, &to) in others.iter().enumerate() {
                if mask & 1 << t != 0 {
                    continue;
                }
                let next = &mut best[(mask | 1 << t) * k + t];
                *next = (*next).min(here + dist[others[j]][to]);
            }
        }
    }
    let full = (1 << k) - 1;
    (0..k)
        .map(|j| best[full * k + j].saturating_add(dist[others[j]][s]))
        .min()
        .expect("at least one other cell")
}

/// The LP proof of `p` from its origin with a budget no test polygon needs: (lower bound,
/// best tour length), every tour it returns verified.
fn lp_proof(p: &Polygon, start: Cell) -> (u64, u64) {
    let g = graph::Graph::new(p);
    let s = g.index[&start];
    let upper = heuristic_tour(p, start).expect("connected").len() as u64;
    let proof = lp::prove(
        &g,
        s,
        upper,
        lp::ProofLimit {
            max_lps: 1_000_000,
            max_cells: usize::MAX,
        },
    );
    let length = match &proof.tour {
        Some(tour) => {
            verify_witness(p, start, tour).expect("the LP's tour verifies");
            tour.len() as u64
        }
        None => upper,
    };
    (proof.lower_bound, length)
}

#[test]
fn held_karp_agrees_with_breadth_first_search_on_tiny_polygons() {
    // The two oracles, on every polyomino of up to 7 cells from its first cell.
    for size in polyominoes(7) {
        for cells in size {
            let p = Polygon::new(cells.iter().copied());
            let start = p.sorted_cells()[0];
            assert_eq!(
                held_karp_opt(&p, start),
                brute_force_opt(&p, start),
                "{cells:?}"
            );
        }
    }
}

#[test]
fn the_lp_proof_meets_held_karp_up_to_18_cells() {
    let mut rng = Pcg64::seed_from_u64(34);
    let mut with_gap = 0;
    for i in 0..400 {
        let n = 4 + i % 15;
        let p = random_polyomino(&mut rng, n, false);
        let start = p.sorted_cells()[i % p.len()];
        let opt = held_karp_opt(&p, start);
        let (lower, length) = lp_proof(&p, start);
        assert_eq!(
            (lower, length),
            (opt, opt),
            "polygon {:?} from {start}",
            p.sorted_cells()
        );
        with_gap += u32::from(LowerBounds::of(&p).best() < opt);
        // The certificate with the LP never claims more than Held-Karp allows.
        let c = certify_opt_with(&p, start, CERTIFY).unwrap();
        assert!(c.lower_bound <= opt && opt <= c.length);
        assert!(!c.exact || c.length == opt);
    }
    // The sample is worth something only if the counting bounds miss OPT on part of it.
    assert!(
        with_gap >= 10,
        "only {with_gap} polygons beyond the counting bounds"
    );
}

/// A proof's restarts shuffle the edges: in every order the proof is still exact (its bound
/// is Held-Karp's OPT, its tour verifies), since the order only picks among the LP's optima
/// and the branching. The polygons are small enough that the graph's own order proves them
/// in the first attempt, so without this the shuffled orders would go unchecked here.
#[test]
fn a_proof_in_a_shuffled_edge_order_still_meets_held_karp() {
    let mut rng = Pcg64::seed_from_u64(35);
    for i in 0..120 {
        let p = random_polyomino(&mut rng, 6 + i % 13, false);
        let start = p.sorted_cells()[i % p.len()];
        let opt = held_karp_opt(&p, start);
        let g = graph::Graph::new(&p);
        let s = g.index[&start];
        let upper = heuristic_tour(&p, start).expect("connected").len() as u64;
        for order in 1..=3 {
            let limit = lp::ProofLimit {
                max_lps: 1_000_000,
                max_cells: usize::MAX,
            };
            let proof = lp::attempt(&g, s, upper, limit, order);
            let length = proof.tour.as_ref().map_or(upper, |tour| {
                verify_witness(&p, start, tour).expect("the LP's tour verifies");
                tour.len() as u64
            });
            assert_eq!(
                (proof.lower_bound, length),
                (opt, opt),
                "order {order}, polygon {:?} from {start}",
                p.sorted_cells()
            );
        }
    }
}

/// Against the exhaustive search (IDA* over visited sets), on every polygon of the random
/// map generator's first 1 000 seeds at 30 cells (odd seeds with a hole). The oracle is the
/// slow part: about a minute in a release build (the LP about 2.5 s of it), over 200 s at the
/// test profile's opt-level 1, so `.ci/run` runs it in release: `cargo test --release -p
/// lowerbound-game --lib -- --ignored first_1000_seeds`.
#[test]
#[ignore = "a minute in release, over 200 s at opt-level 1: .ci/run runs it with --release"]
fn the_lp_proof_is_opt_on_the_random_maps_first_1000_seeds_at_30_cells() {
    use crate::adversary::random::random_polygon;
    let mut beyond_counting = 0;
    for seed in 0..1000 {
        let holes = seed % 2;
        let p = random_polygon(30, holes, seed).expect("the generator makes 30 cells with a hole");
        let (lower, length) = lp_proof(&p, Cell::ORIGIN);
        assert_eq!(lower, length, "seed {seed} holes {holes}: not proved");
        // The independent oracle: the exhaustive IDA* over visited sets.
        let opt = exact_tour(&p, Cell::ORIGIN, SearchLimit::nodes(50_000_000))
            .expect("30 cells within the budget")
            .len() as u64;
        assert_eq!(length, opt, "seed {seed} holes {holes}");
        beyond_counting += u32::from(LowerBounds::of(&p).best() < opt);
    }
    assert!(beyond_counting >= 50, "{beyond_counting}");
}

#[test]
fn the_lp_bound_is_exact_arithmetic_and_never_above_opt_when_stopped_early() {
    // A budget of a single LP leaves the root unproved: the bound is whatever was proved,
    // and never above OPT.
    let mut rng = Pcg64::seed_from_u64(7);
    for i in 0..60 {
        let p = random_polyomino(&mut rng, 10 + i % 9, false);
        let start = p.sorted_cells()[0];
        let opt = held_karp_opt(&p, start);
        let g = graph::Graph::new(&p);
        for budget in [1, 2, 5, 20] {
            let proof = lp::prove(
                &g,
                g.index[&start],
                2 * (p.len() as u64 - 1),
                lp::ProofLimit {
                    max_lps: budget,
                    max_cells: usize::MAX,
                },
            );
            assert!(
                proof.lower_bound <= opt,
                "budget {budget}: {} > {opt}",
                proof.lower_bound
            );
            assert_eq!(proof.lower_bound % 2, 0);
            assert!(
                proof.lps <= budget + 2,
                "{} LPs for a budget of {budget}",
                proof.lps
            );
        }
    }
}

/// A bridge used once beside a 2 x 2 cycle used once is a violated cut that no component
/// of the LP's support shows: before the exact separation by maximum flow this 16-cell
/// polygon's proof stayed at 24 against an OPT of 26 through 10 000 LPs.
#[test]
fn the_lp_finds_the_cuts_its_components_miss() {
    let cells = [
        (1, -2),
        (2, -2),
        (-2, -1),
        (-1, -1),
        (0, -1),
        (1, -1),
        (2, -1),
        (0, 0),
        (2, 0),
        (-2, 1),
        (-1, 1),
        (0, 1),
        (2, 1),
        (-1, 2),
        (0, 2),
        (-1, 3),
    ];
    let p = Polygon::new(cells.iter().map(|&(x, y)| Cell { x, y }));
    let g = graph::Graph::new(&p);
    let upper = heuristic_tour(&p, Cell::ORIGIN).unwrap().len() as u64;
    let opt = held_karp_opt(&p, Cell::ORIGIN);
    assert_eq!(opt, 26);
    let proof = lp::prove(&g, g.index[&Cell::ORIGIN], upper, CERTIFY);
    assert_eq!(proof.lower_bound, opt);
    assert!(proof.lps <= 20, "{} LPs", proof.lps);
}

/// The iterated local search keeps to its promises: a tour that verifies, never longer than
/// the one it started from nor shorter than OPT (Held-Karp), the same one for the same seed;
/// and it does find shorter tours than the plain local search where they are to be had.
#[test]
fn kicked_tours_verify_and_never_get_longer() {
    let mut rng = Pcg64::seed_from_u64(11);
    let mut shorter = 0;
    for i in 0..60 {
        let p = random_polyomino(&mut rng, 10 + i % 9, i % 2 == 0);
        let start = p.sorted_cells()[0];
        let g = graph::Graph::new(&p);
        let s = g.index[&start];
        // The depth-first tour: a poor start, so there is something to shorten.
        let dfs = heuristic::dfs_tour(&g, s);
        let kicked = heuristic::kick_walk(&g, s, &dfs, 2_000, 500, i as u64);
        verify_witness(&p, start, &kicked).expect("a kicked tour verifies");
        assert!(kicked.len() <= dfs.len());
        assert!(kicked.len() as u64 >= held_karp_opt(&p, start));
        assert_eq!(
            kicked,
            heuristic::kick_walk(&g, s, &dfs, 2_000, 500, i as u64)
        );
        shorter += usize::from(kicked.len() < dfs.len());
    }
    assert!(shorter > 0, "no kicked tour was shorter than its start");
}
