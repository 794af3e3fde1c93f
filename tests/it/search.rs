//! `lowerbound search-adversary` and `grid/simple-search@1`: the exact block-game search
//! against the reference runs (`spec/verify-grid/search76/RESULTS.md`), its strategies as
//! decision tables checked over every robot walk, and the checked-in table played through the
//! engine.

use lowerbound::certify::{certify, check_table};
use lowerbound::game::adversary::simple::decisions::DecisionTable;
use lowerbound::game::adversary::{self, grid_setup};
use lowerbound::game::grid::{Dir, GridGame, GridResult, GridStatus, grid_result};
use lowerbound::game::ratio::Ratio;
use lowerbound::game::search::{Problem, Solver};
use lowerbound::strategy::{
    Dfs, GRID_STRATEGIES, Greedy, GridStrategy, RandomWalk, SmartDfs, grid_strategy, play_grid,
};
use serde_json::json;
use std::process::Command;

const MEMORY: usize = 64 << 20;

/// Solves a box single-threaded (the tests run in parallel already).
fn solve(rows: u32, cols: u32, num: u32, den: u32, need_exit: bool) -> (bool, Solver) {
    let solver = Solver::new(
        Problem::new(rows, cols, num, den, need_exit).unwrap(),
        MEMORY,
        false,
    );
    (solver.solve(), solver)
}

#[test]
fn small_boxes_agree_with_the_reference_runs() {
    // RESULTS.md: 2x3, 3x3, 3x4, 4x4 at 7/6, robot wins (exhaustive).
    for (r, w) in [(2, 3), (3, 3), (3, 4), (4, 4)] {
        let (win, s) = solve(r, w, 7, 6, true);
        assert!(!win, "{r}x{w} at 7/6");
        assert!(s.stats().robot_nodes > 0);
        // A robot win refutes every answer of the root: the progress says so at the end.
        let (refuted, answers) = s.root_progress();
        assert!(
            answers > 0 && refuted == answers,
            "{r}x{w}: {refuted}/{answers}"
        );
    }
    // An adversary win needs one answer: the root's progress stops short of all of them or
    // counts the refuted ones before it.
    let (win, s) = solve(4, 5, 9, 8, true);
    let (refuted, answers) = s.root_progress();
    assert!(win && refuted < answers, "4x5 at 9/8: {refuted}/{answers}");
    // 4x5: 9/8 is certified, 8/7 and 9/8 + 1/2000 are not.
    assert!(solve(4, 5, 9, 8, true).0, "4x5 at 9/8");
    assert!(!solve(4, 5, 8, 7, true).0, "4x5 at 8/7");
    assert!(!solve(4, 5, 2251, 2000, true).0, "4x5 at 2251/2000");
    // Ratio 1 is always certified (the robot never beats OPT): the search agrees.
    assert!(solve(2, 3, 1, 1, true).0);
    assert!(solve(3, 3, 1, 1, false).0);
}

#[test]
fn two_threads_give_the_same_answers_as_one() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for (num, den, expected) in [(9, 8, true), (8, 7, false)] {
        let solver = Solver::new(Problem::new(4, 5, num, den, true).unwrap(), MEMORY, true);
        assert_eq!(pool.install(|| solver.solve()), expected, "{num}/{den}");
    }
}

#[test]
fn the_mirror_symmetry_of_square_boxes_changes_no_answer() {
    // Square boxes identify each position with its mirror image in the diagonal; the answers
    // (and, at ratio 1, the adversary's win) are those of the search without it.
    // The answers the reference's runs give, where there is one (RESULTS.md: robot wins at
    // 7/6 in 3 x 3 and 4 x 4; ratio 1 is always certified).
    for (n, num, den, need_exit, expected) in [
        (3, 7, 6, true, Some(false)),
        (3, 1, 1, false, Some(true)),
        (4, 7, 6, true, Some(false)),
        (4, 7, 6, false, None),
        (4, 9, 8, true, None),
        (4, 10, 9, false, None),
        (4, 1, 1, true, Some(true)),
    ] {
        let problem = Problem::new(n, n, num, den, need_exit).unwrap();
        let plain = Solver::new(problem.clone(), MEMORY, false).without_symmetry();
        let mirrored = Solver::new(problem, MEMORY, false);
        let (a, b) = (plain.solve(), mirrored.solve());
        assert_eq!(a, b, "{n}x{n} at {num}/{den}, exit {need_exit}");
        if let Some(e) = expected {
            assert_eq!(a, e, "{n}x{n} at {num}/{den}");
        }
        // Never more robot nodes than without the symmetry, beyond the noise of the
        // move order.
        let (p, m) = (plain.stats().robot_nodes, mirrored.stats().robot_nodes);
        assert!(
            m <= p + p / 10,
            "{n}x{n} at {num}/{den}: {m} robot nodes, {p} without"
        );
    }
}

#[test]
fn a_stopped_search_decides_nothing() {
    let solver = Solver::new(Problem::new(4, 5, 9, 8, true).unwrap(), MEMORY, false);
    solver.stop();
    assert_eq!(solver.search(), None);
    assert_eq!(solver.stats().robot_nodes, 0);
}

#[test]
fn a_tiny_memo_still_gives_exact_answers() {
    // 1 MiB, 37 000 slots for 70 000 robot nodes: entries are replaced all the time, the answers must not change.
    for (num, den, expected) in [(9, 8, true), (2251, 2000, false)] {
        let solver = Solver::new(Problem::new(4, 5, num, den, true).unwrap(), 1 << 20, false);
        assert_eq!(solver.solve(), expected, "{num}/{den}");
    }
}

#[test]
fn the_4x5_strategy_passes_the_walk_check_at_exactly_9_8() {
    let (win, solver) = solve(4, 5, 9, 8, true);
    assert!(win);
    let table = solver.strategy().expect("the adversary wins");
    let check = check_table(&table);
    assert_eq!(check.missing, 0, "{check:?}");
    assert_eq!(check.bad_answers, 0);
    assert!(check.violations.is_empty(), "{:?}", check.violations);
    // 9/8 is the exact value of the box: no walk does better, some walk meets it.
    assert_eq!(check.minimum, Some(Ratio::new(9, 8)));
    // The text form round-trips.
    let text = table.to_text(&["test".into()]);
    assert_eq!(DecisionTable::parse(&text).unwrap(), table);
    // The checker can fail: the same table does not certify 8/7 ...
    let mut stronger = table.clone();
    (stronger.num, stronger.den) = (8, 7);
    assert!(!check_table(&stronger).violations.is_empty());
    // ... and a table missing a reachable decision is caught.
    let mut holed = table.clone();
    let key = holed
        .decisions
        .iter()
        .find(|(_, a)| a.commit)
        .map(|(k, _)| k)
        .unwrap();
    holed.decisions.retain(|k, _| k != key);
    assert!(check_table(&holed).missing > 0);
    // No strategy when the robot wins.
    let (win, solver) = solve(4, 5, 8, 7, true);
    assert!(!win);
    assert!(solver.strategy().is_none());
}

#[test]
fn a_restricted_adversary_wins_only_with_answers_of_the_full_game() {
    use lowerbound::game::search::restrict::Family;
    let solve_restricted = |families: &[Family], num, den| {
        let problem = Problem::new(4, 5, num, den, true)
            .unwrap()
            .restricted(families);
        let solver = Solver::new(problem, MEMORY, false);
        (solver.solve(), solver)
    };
    // C16 is orthogonally convex: the orthoconvex adversary still certifies 9/8 in 4 x 5, and
    // its table passes the walk check of the full game (every robot walk, every answer legal).
    let (win, solver) = solve_restricted(&[Family::Orthoconvex], 9, 8);
    assert!(win);
    let table = solver.strategy().expect("the adversary wins");
    let check = check_table(&table);
    assert_eq!((check.missing, check.bad_answers), (0, 0), "{check:?}");
    assert!(check.violations.is_empty(), "{:?}", check.violations);
    assert_eq!(check.minimum, Some(Ratio::new(9, 8)));
    // Every polygon it ends with is orthogonally convex (checked here row by row and column
    // by column, apart from the search's masks).
    let finals = single_step_finishes(&table);
    assert!(!finals.is_empty());
    let contiguous = |cells: Vec<u32>| {
        cells.is_empty() || cells[cells.len() - 1] - cells[0] + 1 == cells.len() as u32
    };
    let row_contiguous =
        |p: u64, r: u32| contiguous((0..5).filter(|&c| p >> (r * 5 + c) & 1 == 1).collect());
    let column_contiguous =
        |p: u64, c: u32| contiguous((0..4).filter(|&r| p >> (r * 5 + c) & 1 == 1).collect());
    for &p in finals.keys() {
        assert!((0..4).all(|r| row_contiguous(p, r)), "{p:#x}");
        assert!((0..5).all(|c| column_contiguous(p, c)), "{p:#x}");
    }
    // Convex across (the columns of this box wider than tall) holds orthoconvex, so 9/8
    // stands; its table passes the walk check, and every final polygon has every column
    // contiguous.
    let (win, solver) = solve_restricted(&[Family::ConvexAcross], 9, 8);
    assert!(win);
    let table = solver.strategy().expect("the adversary wins");
    let check = check_table(&table);
    assert_eq!((check.missing, check.bad_answers), (0, 0), "{check:?}");
    assert_eq!(check.minimum, Some(Ratio::new(9, 8)));
    for &p in single_step_finishes(&table).keys() {
        assert!((0..5).all(|c| column_contiguous(p, c)), "{p:#x}");
    }
    // Fewer answers never make the adversary stronger: 9/8 + 1/2000 stays lost, and the
    // families without C16 (it needs two new free cells in one answer and holds 3 x 3
    // squares) lose 9/8 itself.
    assert!(!solve_restricted(&[Family::Orthoconvex], 2251, 2000).0);
    for family in [Family::OneCell, Family::Width(1), Family::Width(2)] {
        assert!(!solve_restricted(&[family], 9, 8).0, "{family}");
    }
    // Width 3 forbids only 4 x 4 squares, which C16 does not hold: 9/8 stands.
    assert!(solve_restricted(&[Family::Width(3)], 9, 8).0);
}

/// The fewest steps to finish every final polygon of `t`, by the plain single-step breadth
/// first enumeration of (F, V, position, committed) the level-by-level checker replaced:
/// slow and memory-hungry, but it shares no code with it.
fn single_step_finishes(t: &DecisionTable) -> std::collections::BTreeMap<u64, u32> {
    use std::collections::{BTreeMap, HashMap, VecDeque};
    let nb: Vec<u64> = (0..t.rows * t.cols).map(|i| t.neighbours(i)).collect();
    let known_of = |v: u64| {
        (0..64)
            .filter(|i| v >> i & 1 == 1)
            .fold(v, |k, i| k | nb[i])
    };
    let start = (t.initial_free(), 1u64, 0u32, false);
    let mut dist = HashMap::from([(start, 0u32)]);
    let mut queue = VecDeque::from([start]);
    let mut finishes = BTreeMap::new();
    while let Some(st) = queue.pop_front() {
        let s = dist[&st];
        let (free, visited, pos, committed) = st;
        if free & !visited == 0 && pos == 0 {
            finishes.entry(free).or_insert(s);
        }
        for j in (0..64).filter(|&j| (nb[pos as usize] & free) >> j & 1 == 1) {
            if st == start && j != 1 {
                continue;
            }
            let next = if visited >> j & 1 == 1 || committed {
                (free, visited | 1 << j, j, committed)
            } else {
                let a = t.get(free, visited | 1 << j, j).expect("a complete table");
                assert_eq!(a.reveal & known_of(visited), 0);
                (free | a.reveal, visited | 1 << j, j, a.commit)
            };
            dist.entry(next).or_insert_with(|| {
                queue.push_back(next);
                s + 1
            });
        }
    }
    finishes
}

#[test]
fn the_level_by_level_check_agrees_with_single_steps_and_prunes_only_above_the_claim() {
    let (_, solver) = solve(4, 5, 9, 8, true);
    let table = solver.strategy().expect("the adversary wins");
    let finishes = single_step_finishes(&table);
    let check = check_table(&table);
    assert_eq!(check.polygons, finishes.len() as u64);
    let opt = |free: u64| {
        let cells = (0..20)
            .filter(|i| free >> i & 1 == 1)
            .map(|i| lowerbound::game::grid::Cell::new(i % 5, -(i / 5)));
        let p = lowerbound::game::grid::Polygon::new(cells);
        let tour = lowerbound::game::offline::exact_tour(
            &p,
            lowerbound::game::grid::Cell::ORIGIN,
            lowerbound::game::offline::SearchLimit::default(),
        );
        tour.unwrap().len() as u64
    };
    let minimum = finishes
        .iter()
        .map(|(&free, &steps)| Ratio::of_counts(u64::from(steps), opt(free)))
        .min()
        .unwrap();
    assert_eq!(check.minimum, Some(minimum.clone()));
    assert_eq!(minimum, Ratio::new(9, 8));
    assert!(check.pruned > 0, "{check:?}");
    // Against a claim above the minimum, every polygon that breaks it is found: pruning
    // drops only walks that finish strictly above the claim.
    let mut stronger = table.clone();
    (stronger.num, stronger.den) = (8, 7);
    let violators = finishes
        .iter()
        .filter(|&(&free, &steps)| 8 * opt(free) > 7 * u64::from(steps))
        .count();
    assert_eq!(check_table(&stronger).violations.len(), violators);
    assert!(violators > 0);
}

#[test]
fn the_strategy_of_an_unsolved_solver_searches_every_answer_itself() {
    // Without `solve` first the memo answers nothing, so the strategy's replay searches each
    // robot node to the end, at the depth below every parallel split (it once overflowed
    // there). Its table is as good as the one from a solved memo.
    let solver = Solver::new(Problem::new(4, 5, 9, 8, true).unwrap(), 64 << 20, false);
    let table = solver.strategy().expect("the adversary wins at 9/8");
    let check = check_table(&table);
    assert_eq!((check.missing, check.bad_answers), (0, 0), "{check:?}");
    assert!(check.violations.is_empty(), "{:?}", check.violations);
    assert_eq!(check.minimum, Some(Ratio::new(9, 8)));
}

#[test]
fn the_checked_in_table_certifies_9_8_and_the_registry_says_so() {
    let info = adversary::find("grid/simple-search@1").unwrap();
    assert_eq!(info.bound.value, "9/8");
    assert_eq!(info.defaults, json!({"tree": "4x5-9-8", "blocks": 8}));
    let r = certify("grid/simple-search@1", &json!({})).unwrap();
    assert!(r.passed(), "{r}");
    assert_eq!(r.minimum, Ratio::new(9, 8));
    let text = r.to_string();
    assert!(
        text.contains(" 0 missing decisions, 0 bad answers"),
        "{text}"
    );
    assert!(text.contains(" 0 violations"), "{text}");
    for (params, needle) in [
        (json!({"tree": "5x5-7-6"}), "there is no table \"5x5-7-6\""),
        (json!({"tree": 3}), "`tree` must be the name"),
        (
            json!({"blocks": 0}),
            "`blocks` must be an integer from 1 to 4096",
        ),
        (json!({"depth": 1}), "unknown parameter"),
    ] {
        let e = grid_setup("grid/simple-search@1", &params)
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "{params}: {e}");
    }
}

fn play(params: serde_json::Value, name: &str, strategy: &mut dyn GridStrategy) -> GridResult {
    play_against("grid/simple-search@1", params, name, strategy)
}

fn play_against(
    id: &str,
    params: serde_json::Value,
    name: &str,
    strategy: &mut dyn GridStrategy,
) -> GridResult {
    let setup = grid_setup(id, &params).unwrap();
    let mut game = GridGame::new(setup.adversary, setup.default_max_steps);
    assert_eq!(
        play_grid(&mut game, strategy),
        GridStatus::Finished,
        "{name} {params}: at {} after {}, decisions {:?}, known {:?}",
        game.state().position,
        lowerbound::game::grid::moves_to_string(&game.state().path),
        game.decisions(),
        game.state().known.revealed().collect::<Vec<_>>()
    );
    grid_result(&game).unwrap()
}

/// Fresh reference strategies and random walks (a strategy object plays one game).
fn strategies() -> Vec<(String, Box<dyn GridStrategy>)> {
    let mut strategies: Vec<(String, Box<dyn GridStrategy>)> = vec![
        ("dfs".into(), Box::new(Dfs::new())),
        ("greedy".into(), Box::new(Greedy::new())),
        ("smartdfs".into(), Box::new(SmartDfs::new())),
    ];
    for seed in 0..8 {
        for budget in [5, 40, 400] {
            strategies.push((
                format!("random seed {seed} budget {budget}"),
                Box::new(RandomWalk::new(seed, budget)),
            ));
        }
    }
    for name in GRID_STRATEGIES {
        strategies.push((format!("by name {name}"), grid_strategy(name, 3).unwrap()));
    }
    strategies
}

#[test]
fn every_game_against_the_table_ends_at_9_8_or_more() {
    let mut chained = 0;
    for blocks in [1u64, 4] {
        for (name, mut s) in strategies() {
            let r = play(json!({ "blocks": blocks }), &name, s.as_mut());
            let ratio = r.ratio.clone().unwrap();
            assert!(r.opt.exact, "{name}, {blocks} blocks: {:?}", r.opt);
            assert!(
                ratio >= Ratio::new(9, 8),
                "{name}, {blocks} blocks: {ratio}"
            );
            assert_eq!(r.polygon.holes, 0, "{name}");
            assert!(!r.decisions.is_empty() && r.decisions.len() as u64 <= blocks);
            chained += usize::from(r.decisions.len() > 1);
            assert!(
                r.decisions.iter().all(|d| d.code == "search.commit"),
                "{:?}",
                r.decisions
            );
        }
    }
    // The staircase does chain (most walks do not stand on the exit before the commit).
    assert!(chained > 10, "{chained}");
}

#[test]
fn every_game_against_the_4x8_table_ends_at_17_15_or_more_with_an_exact_opt() {
    let info = adversary::find("grid/simple-search@2").unwrap();
    assert_eq!(info.bound.value, "17/15");
    assert!(info.bound.claimed.is_none());
    assert_eq!(info.defaults, json!({"tree": "4x8-17-15", "blocks": 8}));
    assert!(
        adversary::find("grid/simple-7-6@1")
            .unwrap()
            .summary
            .contains("grid/simple-search@2 (17/15)")
    );
    let (mut chained, mut tight) = (0, 0);
    for blocks in [1u64, 4] {
        for (name, mut s) in strategies() {
            let r = play_against(
                "grid/simple-search@2",
                json!({ "blocks": blocks }),
                &name,
                s.as_mut(),
            );
            let ratio = r.ratio.clone().unwrap();
            assert!(r.opt.exact, "{name}, {blocks} blocks: {:?}", r.opt);
            assert!(
                ratio >= Ratio::new(17, 15),
                "{name}, {blocks} blocks: {ratio}"
            );
            tight += usize::from(ratio == Ratio::new(17, 15));
            assert_eq!(r.polygon.holes, 0, "{name}");
            assert!(!r.decisions.is_empty() && r.decisions.len() as u64 <= blocks);
            chained += usize::from(r.decisions.len() > 1);
        }
    }
    assert!(chained > 5, "{chained}");
    eprintln!("{chained} chained, {tight} at exactly 17/15");
    // `@1` does not take the new table: its games keep their rules.
    let e = grid_setup("grid/simple-search@1", &json!({"tree": "4x8-17-15"})).unwrap_err();
    assert!(e.to_string().contains("`tree` takes \"4x5-9-8\""), "{e}");
}

#[test]
fn a_first_move_south_plays_the_mirrored_table() {
    // Cell [x, y] of the mirrored block is [-y, -x]: E and S swap, so do N and W.
    let mirror = |d: Dir| match d {
        Dir::E => Dir::S,
        Dir::S => Dir::E,
        Dir::N => Dir::W,
        Dir::W => Dir::N,
    };
    let new_game = || {
        let setup = grid_setup("grid/simple-search@1", &json!({"blocks": 2})).unwrap();
        GridGame::new(setup.adversary, 1000)
    };
    for seed in 0..20u64 {
        let (mut east, mut south) = (new_game(), new_game());
        let mut rng = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut d = Dir::E;
        for _ in 0..40 {
            east.step(d).unwrap();
            south.step(mirror(d)).unwrap();
            let transposed: Vec<(i32, i32, bool)> = south
                .state()
                .known
                .revealed()
                .map(|r| (-r.cell.y, -r.cell.x, r.free))
                .collect();
            for r in east.state().known.revealed() {
                assert!(
                    transposed.contains(&(r.cell.x, r.cell.y, r.free)),
                    "seed {seed}: {r:?}"
                );
            }
            assert_eq!(east.state().known.revealed().count(), transposed.len());
            if east.status() != GridStatus::Running {
                break;
            }
            let legal: Vec<Dir> = Dir::ALL
                .into_iter()
                .filter(|&d| east.state().known.is_free(east.state().position.step(d)))
                .collect();
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            d = legal[(rng >> 33) as usize % legal.len()];
        }
        let (de, ds) = (east.decisions(), south.decisions());
        assert_eq!(de.len(), ds.len());
        for (a, b) in de.iter().zip(ds) {
            let cells = |d: &str| {
                d.split(", ")
                    .find(|w| w.ends_with(" cells"))
                    .map(String::from)
            };
            assert_eq!(cells(&a.detail.to_string()), cells(&b.detail.to_string()));
            assert!(cells(&a.detail.to_string()).is_some(), "{a:?}");
        }
    }
}

#[test]
fn the_command_answers_writes_a_table_and_rejects_bad_input() {
    let bin = env!("CARGO_BIN_EXE_lowerbound");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.txt");
    let o = Command::new(bin)
        .args([
            "search-adversary",
            "--box",
            "4x5",
            "--ratio",
            "9/8",
            "--threads",
            "2",
            "--memory-mb",
            "64",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}");
    assert!(
        stdout.starts_with("box 4x5 ratio 9/8 exit required: adversary wins\nrobot nodes "),
        "{stdout}"
    );
    let table = DecisionTable::parse(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert!(check_table(&table).violations.is_empty());
    let o = Command::new(bin)
        .args([
            "search-adversary",
            "--box",
            "3x4",
            "--ratio",
            "7/6",
            "--no-exit",
        ])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("no exit: robot wins"));
    // A budget far below the run's length (5 x 5 at 8/7 expands hundreds of thousands of
    // robot nodes): undecided, with its own exit status.
    let o = Command::new(bin)
        .args([
            "search-adversary",
            "--box",
            "5x5",
            "--ratio",
            "8/7",
            "--threads",
            "1",
            "--time-limit",
            "0.05",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.starts_with(
            "box 5x5 ratio 8/7 exit required: undecided after 0 s (time limit)\nrobot nodes "
        ),
        "{stdout}"
    );
    for (args, needle) in [
        (vec!["--box", "9x9", "--ratio", "7/6"], "at most 64 cells"),
        (vec!["--box", "4by5", "--ratio", "7/6"], "a box is RxW"),
        (vec!["--box", "4x5", "--ratio", "7:6"], "a ratio is A/B"),
        (vec!["--box", "4x5", "--ratio", "5/6"], "1 <= B <= A"),
        (
            vec!["--box", "4x5", "--ratio", "7/6", "--memory-mb", "0"],
            "--memory-mb",
        ),
        (
            vec!["--box", "4x5", "--ratio", "7/6", "--time-limit", "0"],
            "a time limit is a number of seconds above 0",
        ),
        (
            vec!["--box", "4x5", "--ratio", "7/6", "--restrict", "convex"],
            "a restriction is one of convex-across, one-cell, orthoconvex, width-1",
        ),
    ] {
        let o = Command::new(bin)
            .arg("search-adversary")
            .args(&args)
            .output()
            .unwrap();
        assert!(!o.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// A run stopped by its time limit keeps its progress, and the same command continues it to
/// the answer an uninterrupted run gives; a checkpoint of another question is refused.
#[test]
fn a_run_stopped_by_its_time_limit_continues_from_its_checkpoint() {
    let bin = env!("CARGO_BIN_EXE_lowerbound");
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = dir.path().join("5x5.checkpoint");
    let run = |ratio: &str| {
        Command::new(bin)
            .args(["search-adversary", "--box", "5x5", "--ratio", ratio])
            .args(["--threads", "1", "--time-limit", "0.3", "--checkpoint"])
            .arg(&checkpoint)
            .output()
            .unwrap()
    };
    // 5 x 5 at 8/7 takes about 870 000 robot nodes, some seconds on one core: 0.3 s leaves
    // it undecided on any machine.
    let first = run("8/7");
    let stdout = String::from_utf8_lossy(&first.stdout);
    assert_eq!(first.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.contains("undecided after 0 s (time limit)"),
        "{stdout}"
    );
    assert!(stdout.contains("progress kept in"), "{stdout}");
    assert!(checkpoint.metadata().unwrap().len() > 0);
    let other = run("9/8");
    assert_eq!(other.status.code(), Some(1));
    let err = String::from_utf8_lossy(&other.stderr);
    assert!(
        err.contains("the checkpoint is of box 5x5 ratio 8/7")
            && err.contains("not of box 5x5 ratio 9/8"),
        "{err}"
    );
    let mut answer = run("8/7");
    // Each run continues where the last stopped, so a few runs always finish.
    for _ in 0..60 {
        if answer.status.code() != Some(3) {
            break;
        }
        answer = run("8/7");
    }
    let stdout = String::from_utf8_lossy(&answer.stdout);
    assert_eq!(answer.status.code(), Some(0), "{stdout}");
    assert!(
        stdout.starts_with("box 5x5 ratio 8/7 exit required: robot wins\n"),
        "{stdout}"
    );
    assert!(stdout.contains("with the earlier runs"), "{stdout}");
}

/// Discovery lists each table's bound without reading the table: the declared box and claim
/// must be the header's.
#[test]
fn every_checked_in_table_declares_its_own_header() {
    use lowerbound::game::adversary::simple::table::TABLES;
    for named in &TABLES {
        let t = named.table();
        assert_eq!(named.box_size, (t.rows, t.cols), "{}", named.name);
        assert_eq!(named.claim, (t.num, t.den), "{}", named.name);
        assert!(
            t.need_exit,
            "{}: a chained block needs its exit",
            named.name
        );
    }
}
