//! The exact block-game search (`lowerbound search-adversary`) on the boxes that take well
//! under a second: 4 x 5 at 9/8 (adversary wins) and at 2251/2000 (robot wins), on one
//! thread and on two. The long runs against the reference are in BENCHMARKS.md.
//!
//! `cargo bench --bench search`

use criterion::{Criterion, criterion_group, criterion_main};
use lowerbound::game::search::{Problem, Solver};
use std::hint::black_box;

fn solve(num: u32, den: u32, threads: usize) -> bool {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool");
    let problem = Problem::new(4, 5, num, den, true).expect("a valid problem");
    let solver = Solver::new(problem, 64 << 20, threads > 1);
    pool.install(|| solver.solve())
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("search-adversary 4x5");
    group.sample_size(10);
    for (name, num, den, expected) in [("9/8", 9, 8, true), ("2251/2000", 2251, 2000, false)] {
        for threads in [1, 2] {
            group.bench_function(format!("{name}, {threads} thread(s)"), |b| {
                b.iter(|| assert_eq!(black_box(solve(num, den, threads)), expected))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
