//! In-process moves per second of SmartDFS: against `grid/simple-7-6@1` with 4096 blocks, and
//! on seeded random simple polygons of 1 000, 10 000 and 100 000 cells (`grid/map@1`). The
//! moves per second should stay level across the sizes: SmartDFS's work per move does not
//! grow with the polygon.
//!
//! `cargo bench --bench simple`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lowerbound::game::adversary::grid_setup;
use lowerbound::game::grid::{Cell, GridGame, GridStatus, random_simple_polygon};
use lowerbound::strategy::{SmartDfs, play_grid};
use serde_json::{Value, json};
use std::hint::black_box;

/// Plays SmartDFS to the end; returns the moves made.
fn run(id: &str, params: &Value) -> u64 {
    let setup = grid_setup(id, params).expect("valid parameters");
    let mut game = GridGame::new(setup.adversary, setup.default_max_steps);
    let status = play_grid(&mut game, &mut SmartDfs::new());
    assert_eq!(status, GridStatus::Finished);
    game.state().steps
}

fn bench(c: &mut Criterion) {
    let mut cases = vec![(
        "simple-7-6 4096 blocks".to_string(),
        "grid/simple-7-6@1",
        json!({"blocks": 4096}),
    )];
    for cells in [1_000, 10_000, 100_000] {
        let rows = random_simple_polygon(cells, 1).drawing(Cell::ORIGIN).rows;
        cases.push((
            format!("random simple polygon {cells} cells"),
            "grid/map@1",
            json!({ "rows": rows }),
        ));
    }
    let mut group = c.benchmark_group("smartdfs");
    group.sample_size(10);
    for (name, id, params) in &cases {
        let moves = run(id, params);
        group.throughput(Throughput::Elements(moves));
        group.bench_function(format!("{name} ({moves} moves)"), |b| {
            b.iter(|| black_box(run(id, params)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
