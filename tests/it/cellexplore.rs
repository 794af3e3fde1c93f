//! CellExplore (thesis Algorithm 2.3) on the corridor adversary, the bundled maps and random
//! polygons with holes: it visits every cell, returns, and stays within Theorem 2.18's
//! `S <= C + E/2 + W_cw + 3H - 2`.

use lowerbound::game::adversary::corridor::CORRIDOR_ID;
use lowerbound::game::adversary::map::BUNDLED_MAPS;
use lowerbound::game::adversary::{GridSetup, grid_setup};
use lowerbound::game::grid::generate_holes::random_polygon_with_holes;
use lowerbound::game::grid::{Cell, GridGame, GridStatus, Polygon, sinuosity_cw};
use lowerbound::strategy::{CellExplore, Dfs, play_grid};
use serde_json::{Value, json};

/// What one game of CellExplore came to.
struct Run {
    steps: u64,
    cells: u64,
    edges: u64,
    holes: u64,
    w_cw: u64,
    dfs: u64,
}

impl Run {
    /// Theorem 2.18's bound, `C + E/2 + W_cw + 3H - 2` (E is even on the grid).
    fn bound(&self) -> u64 {
        self.cells + self.edges / 2 + self.w_cw + 3 * self.holes - 2
    }
}

fn setup(id: &str, params: Value) -> GridSetup {
    grid_setup(id, &params).unwrap_or_else(|e| panic!("{id} {params}: {e}"))
}

/// Plays CellExplore and DFS against `make()`'s adversary and checks the exploration.
fn run(what: &str, make: impl Fn() -> GridSetup) -> Run {
    let s = make();
    let mut game = GridGame::new(s.adversary, s.default_max_steps);
    let mut ce = CellExplore::new();
    assert_eq!(
        play_grid(&mut game, &mut ce),
        GridStatus::Finished,
        "{what}"
    );
    let polygon = game.polygon();
    let state = game.state();
    assert_eq!(state.position, Cell::ORIGIN, "{what}: back home");
    assert_eq!(
        state.known.visited_count(),
        polygon.len(),
        "{what}: every cell"
    );
    assert_eq!(ce.rescues(), 0, "{what}: the return path missed a cell");
    let heading = CellExplore::start_heading(Cell::ORIGIN, |c| polygon.contains(c));
    let s = make();
    let mut dfs_game = GridGame::new(s.adversary, s.default_max_steps);
    assert_eq!(
        play_grid(&mut dfs_game, &mut Dfs::new()),
        GridStatus::Finished
    );
    let r = Run {
        steps: state.steps,
        cells: polygon.len() as u64,
        edges: polygon.boundary_edges() as u64,
        holes: polygon.holes() as u64,
        w_cw: sinuosity_cw(&polygon, Cell::ORIGIN, heading),
        dfs: dfs_game.state().steps,
    };
    assert!(
        r.steps <= r.bound(),
        "{what}: {} steps > C + E/2 + W_cw + 3H - 2 = {} + {} + {} + {} - 2 = {}\n{}",
        r.steps,
        r.cells,
        r.edges / 2,
        r.w_cw,
        3 * r.holes,
        r.bound(),
        polygon.drawing(Cell::ORIGIN).rows.join("\n")
    );
    r
}

fn map_setup(polygon: &Polygon) -> GridSetup {
    let rows = polygon.drawing(Cell::ORIGIN).rows;
    setup("grid/map@1", json!({ "rows": rows }))
}

const CORRIDOR_QS: [u64; 8] = [1, 2, 3, 4, 5, 8, 16, 64];

#[test]
fn cellexplore_on_the_corridor_stays_within_theorem_2_18() {
    for q in CORRIDOR_QS {
        run(&format!("corridor q = {q}"), || {
            setup(CORRIDOR_ID, json!({ "q": q }))
        });
    }
}

#[test]
fn cellexplore_on_every_bundled_map_stays_within_theorem_2_18() {
    for (name, _) in BUNDLED_MAPS {
        run(name, || setup("grid/map@1", json!({ "map": name })));
    }
}

#[test]
fn cellexplore_on_random_polygons_with_holes_stays_within_theorem_2_18() {
    let (mut with_holes, mut tight, mut needs_w) = (0, 0, 0);
    for seed in 0..1000u64 {
        let (w, h) = (4 + (seed % 12) as i32, 4 + (seed / 12 % 10) as i32);
        let obstacles = 2 + (seed % 19) as u32;
        let p = random_polygon_with_holes(seed, w, h, obstacles);
        with_holes += usize::from(p.holes() > 0);
        let r = run(
            &format!("seed {seed} ({w} x {h}, {obstacles} tries)"),
            || map_setup(&p),
        );
        tight += usize::from(r.steps == r.bound());
        needs_w += usize::from(r.steps + r.w_cw > r.bound());
    }
    eprintln!("{with_holes} of 1000 with holes; {tight} meet the bound; {needs_w} need W_cw");
    assert!(with_holes >= 250, "{with_holes}");
}

/// The table of the report:
/// `cargo test --test it cellexplore::table -- --ignored --nocapture`.
#[test]
#[ignore = "prints a table"]
fn table() {
    println!("| instance | C | E/2 | H | W_cw | CellExplore | bound | DFS 2C-2 |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut rows: Vec<(String, Run)> = BUNDLED_MAPS
        .iter()
        .map(|(name, _)| {
            (
                format!("map {name}"),
                run(name, || setup("grid/map@1", json!({ "map": name }))),
            )
        })
        .collect();
    for q in CORRIDOR_QS {
        rows.push((
            format!("corridor q = {q}"),
            run("corridor", || setup(CORRIDOR_ID, json!({ "q": q }))),
        ));
    }
    for (what, r) in rows {
        println!(
            "| {what} | {} | {} | {} | {} | {} | {} | {} |",
            r.cells,
            r.edges / 2,
            r.holes,
            r.w_cw,
            r.steps,
            r.bound(),
            r.dfs
        );
    }
}
