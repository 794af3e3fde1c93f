//! Snapshot tests of the pictures (`cargo insta review` after a deliberate change), and the
//! size of a large map's picture.
//!
//! Set `LOWERBOUND_PICTURES=DIR` to also write every picture (and a PNG of it) into DIR, to
//! look at them.

use super::{game_svg, svg_to_png};
use crate::game::engine::{Game, GameSpec};
use crate::game::grid::{Dir, GridStatus};
use crate::game::line::Status;
use crate::strategy::line::{cyclic_rays, doubling, play_line, play_rays};
use crate::strategy::{Dfs, GridStrategy, play_grid};
use serde_json::{Value, json};

fn create(adversary: &str, params: Value) -> Game {
    Game::create(&GameSpec {
        adversary: adversary.into(),
        params,
        seed: 1,
        max_steps: None,
    })
    .expect("the game is created")
    .0
}

fn dfs_game(adversary: &str, params: Value) -> Game {
    let mut game = create(adversary, params);
    let Game::Grid(g) = &mut game else {
        panic!("not a grid game")
    };
    assert_eq!(play_grid(g, &mut Dfs::new()), GridStatus::Finished);
    game
}

fn picture(name: &str, game: &Game, title: &str) -> String {
    let svg = game_svg(game, title, None);
    assert_eq!(
        svg,
        game_svg(game, title, None),
        "the picture is deterministic"
    );
    if let Some(dir) = std::env::var_os("LOWERBOUND_PICTURES") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::write(dir.join(format!("{name}.svg")), &svg).unwrap();
        std::fs::write(
            dir.join(format!("{name}.png")),
            svg_to_png(&svg, 1.0).unwrap(),
        )
        .unwrap();
    }
    svg
}

#[test]
fn a_corridor_game_played_by_dfs() {
    let game = dfs_game("grid/corridor-2@1", json!({"q": 6}));
    let svg = picture("corridor-dfs", &game, "grid/corridor-2@1 q=6 · DFS");
    assert!(svg.contains("witness tour"));
    insta::assert_snapshot!(svg);
}

#[test]
fn a_finished_three_by_two_map() {
    let game = dfs_game("grid/map@1", json!({"rows": ["S..", "..."]}));
    let svg = picture("map-3x2", &game, "grid/map@1 3x2 · DFS");
    insta::assert_snapshot!(svg);
}

#[test]
fn a_running_game_shows_unknown_cells() {
    let mut game = create("grid/map@1", json!({"map": "room-32-32-4"}));
    let Game::Grid(g) = &mut game else {
        panic!("not a grid game")
    };
    let mut dfs = Dfs::new();
    for _ in 0..180 {
        let s = g.state();
        let d = dfs.next_move(s.position, &s.known).unwrap_or(Dir::N);
        if g.step(d).is_err() {
            break;
        }
    }
    assert_eq!(g.status(), GridStatus::Running);
    let svg = picture(
        "running-room",
        &game,
        "grid/map@1 room-32-32-4 · DFS, 180 steps",
    );
    assert!(svg.contains("seen free"));
    insta::assert_snapshot!(svg);
}

#[test]
fn a_line_game_played_by_doubling() {
    let mut game = create("line/door@1", json!({"horizon": "1024"}));
    let Game::Line(g) = &mut game else {
        panic!("not a line game")
    };
    let horizon = g.params().horizon.clone();
    assert_eq!(play_line(g, &mut doubling(horizon)), Status::Finished);
    let svg = picture("line-doubling", &game, "line/door@1 D=1024 · doubling");
    assert!(svg.contains("FOUND"));
    insta::assert_snapshot!(svg);
}

#[test]
fn a_rays_game_played_cyclically() {
    let mut game = create("rays/star@1", json!({"rays": 3, "horizon": "256"}));
    let Game::Rays(g) = &mut game else {
        panic!("not a rays game")
    };
    assert_eq!(play_rays(g, &mut cyclic_rays(3)), Status::Finished);
    let svg = picture("rays-cyclic", &game, "rays/star@1 m=3 D=256 · cyclic");
    assert!(svg.contains("FOUND"));
    insta::assert_snapshot!(svg);
}

/// Counts the elements of an SVG document.
fn elements(svg: &str) -> usize {
    svg.matches('<').count() - svg.matches("</").count()
}

#[test]
fn a_large_maze_stays_small() {
    let game = dfs_game("grid/map@1", json!({"map": "maze-128-128-2"}));
    let svg = picture("maze-128", &game, "grid/map@1 maze-128-128-2 · DFS");
    let Game::Grid(g) = &game else { unreachable!() };
    let cells = g.state().known.revealed().count();
    let count = elements(&svg);
    eprintln!(
        "maze-128-128-2: {} bytes, {count} elements, {cells} cells",
        svg.len()
    );
    assert!(count * 50 < cells, "{count} elements for {cells} cells");
    // 16 570 cells and 21 714 steps draw in about 60 KB; 100 KB (6 bytes a cell) leaves room
    // for a change of style, and would still load at once in a browser.
    assert!(svg.len() < 100_000, "{} bytes", svg.len());
}

/// A 316 x 316 map (about 100 000 cells) with scattered obstacles: one cell in nine blocked,
/// placed by a fixed hash, so that rows break into many runs.
fn scattered_rows(side: usize) -> Vec<String> {
    (0..side)
        .map(|y| {
            (0..side)
                .map(|x| {
                    let h = (x as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
                        ^ (y as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
                    match (x, y) {
                        (0, 0) => 'S',
                        _ if (h >> 29).is_multiple_of(9) => '#',
                        _ => '.',
                    }
                })
                .collect()
        })
        .collect()
}

/// Slow (the DFS and the certification of 100 000 cells take about two minutes in the test
/// profile): `cargo test --lib render -- --ignored`.
#[test]
#[ignore]
fn a_hundred_thousand_cells_stay_small() {
    let game = dfs_game("grid/map@1", json!({"rows": scattered_rows(316)}));
    let svg = picture("scattered-316", &game, "grid/map@1 316x316 scattered · DFS");
    let Game::Grid(g) = &game else { unreachable!() };
    let cells = g.state().known.revealed().count();
    let count = elements(&svg);
    eprintln!(
        "scattered 316x316: {} bytes, {count} elements, {cells} cells, {} steps",
        svg.len(),
        g.state().steps
    );
    assert!(cells > 95_000, "{cells} cells");
    assert!(count * 500 < cells, "{count} elements for {cells} cells");
    assert!(svg.len() < 1_500_000, "{} bytes", svg.len());
}

/// A fixed leaderboard: two entrants over three corridor sizes and two simple-polygon sizes,
/// one cell not played yet.
#[test]
fn a_tournament_plot_from_a_fixed_leaderboard() {
    use super::{PlotCell, PlotEntrant, tournament_plot_svg};
    use crate::game::ratio::Ratio;
    let cell = |adversary: &str, params: Value, bound: Option<&str>| PlotCell {
        adversary: adversary.into(),
        params,
        bound: bound.map(str::to_string),
    };
    let cells = [
        cell("grid/corridor-2@1", json!({"q": 2}), Some("4/3")),
        cell("grid/corridor-2@1", json!({"q": 8}), Some("16/9")),
        cell("grid/corridor-2@1", json!({"q": 32}), Some("64/33")),
        cell("grid/simple-7-6@1", json!({"blocks": 1}), Some("9/8")),
        cell("grid/simple-7-6@1", json!({"blocks": 4}), None),
    ];
    let r = |n: u64, d: u64| Some(Ratio::of_counts(n, d));
    let entrants = [
        PlotEntrant {
            entrant: "dfs@1".into(),
            worst: vec![r(3, 2), r(15, 8), r(63, 32), r(5, 4), None],
        },
        PlotEntrant {
            entrant: "greedy@2".into(),
            worst: vec![r(4, 3), r(2, 1), r(9, 4), r(9, 8), None],
        },
    ];
    let svg = tournament_plot_svg("tournament sizes", &cells, &entrants);
    assert_eq!(
        svg,
        tournament_plot_svg("tournament sizes", &cells, &entrants)
    );
    if let Some(dir) = std::env::var_os("LOWERBOUND_PICTURES") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::write(dir.join("tournament-plot.svg"), &svg).unwrap();
        std::fs::write(
            dir.join("tournament-plot.png"),
            svg_to_png(&svg, 1.0).unwrap(),
        )
        .unwrap();
    }
    // Two panels; each entrant is one polyline in the corridor panel (three sizes) and in the
    // simple panel (only blocks=1 played: a point, no line).
    assert_eq!(svg.matches(r#"class="entrant""#).count(), 2);
    assert_eq!(svg.matches("<circle").count(), 2 * 3 + 2);
    assert_eq!(svg.matches(r#"class="bound""#).count(), 2);
    assert_eq!(svg.matches(r#"class="limit""#).count(), 2);
    // The 7/6 of the thesis is drawn, labelled as claimed, only where it is claimed.
    assert_eq!(svg.matches(r#"class="claimed""#).count(), 1);
    assert!(svg.contains("claimed 7/6 (not certified)"));
    assert!(svg.contains("certified limit 9/8") && svg.contains("certified limit 2"));
    assert!(svg.contains("dfs@1 {&quot;q&quot;:32}: 63/32"));
    insta::assert_snapshot!(svg);
}
