//! Memory per game and per-move cost against the number of moves already made.
//!
//! A counting global allocator measures the bytes the Rust side holds: per idle live game
//! (created through the live registry over a temporary SQLite store, whose own page cache is
//! C memory and not counted: "beside the store"), per fully explored map game, and along a
//! game of millions of moves. Run: `cargo bench --bench memory`; figures in BENCHMARKS.md.

use lowerbound::game::adversary::grid_setup;
use lowerbound::game::grid::{Dir, GridGame, GridStatus};
use lowerbound::live::LiveGames;
use lowerbound::store::Store;
use lowerbound::strategy::{Dfs, play_grid};
use serde_json::{Value, json};
use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::sync::atomic::{AtomicIsize, Ordering};
use std::time::Instant;

/// The system allocator, counting the bytes currently allocated.
struct Counting;

static LIVE_BYTES: AtomicIsize = AtomicIsize::new(0);

// SAFETY: every call is forwarded to the system allocator with the same arguments; the
// counter only observes sizes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE_BYTES.fetch_add(layout.size() as isize, Ordering::Relaxed);
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE_BYTES.fetch_sub(layout.size() as isize, Ordering::Relaxed);
        // SAFETY: forwarded unchanged.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LIVE_BYTES.fetch_add(
            new_size as isize - layout.size() as isize,
            Ordering::Relaxed,
        );
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn live_bytes() -> isize {
    LIVE_BYTES.load(Ordering::Relaxed)
}

/// Bytes per idle live game of `adversary`: the registry's growth over `n` created games.
async fn idle_game_bytes(live: &LiveGames, adversary: &str, params: &Value, n: usize) -> f64 {
    let before = live_bytes();
    for _ in 0..n {
        live.create(adversary.into(), params.clone(), Some(1), None, None)
            .await
            .unwrap();
    }
    (live_bytes() - before) as f64 / n as f64
}

/// Bytes held by a game of `id` explored to the end by DFS (the walk excluded), and its
/// number of revealed cells.
fn explored_game_bytes(id: &str, params: &Value) -> (isize, usize, u64) {
    let before = live_bytes();
    let setup = grid_setup(id, params).unwrap();
    let mut game = GridGame::new(setup.adversary, 100_000_000);
    assert_eq!(play_grid(&mut game, &mut Dfs::new()), GridStatus::Finished);
    let bytes = live_bytes() - before;
    let cells = game.state().known.revealed_count();
    let steps = game.state().steps;
    black_box(&game);
    (bytes, cells, steps)
}

fn main() {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let url = format!(
        "sqlite://{}?mode=rwc",
        dir.path().join("memory.db").display()
    );
    println!("## Bytes per idle live game (Rust heap, beside the store)");
    println!();
    println!("| game | bytes per game |");
    println!("|---|---|");
    runtime.block_on(async {
        let live = LiveGames::new(Store::open(&url).await.unwrap());
        let cases = [
            ("grid/corridor-2@1", json!({})),
            ("grid/map@1", json!({"map": "empty-8-8"})),
            ("grid/simple-7-6@1", json!({})),
            ("line/door@1", json!({})),
            // A 10 000-cell map: the game holds the map itself.
            ("grid/map@1", json!({"map": "maze-128-128-2"})),
        ];
        for (adversary, params) in &cases {
            // Warm up (statement cache, map growth), then measure 2000 more.
            idle_game_bytes(&live, adversary, params, 200).await;
            let bytes = idle_game_bytes(&live, adversary, params, 2000).await;
            println!("| {adversary} {params} | {bytes:.0} |");
        }
        live.store().close().await;
    });
    println!();
    println!("## Bytes of a game explored to the end by DFS");
    println!();
    println!("| game | revealed cells | moves | bytes | bytes per revealed cell |");
    println!("|---|---|---|---|---|");
    for map in ["empty-8-8", "empty-32-32", "maze-32-32-2", "maze-128-128-2"] {
        let (bytes, cells, steps) = explored_game_bytes("grid/map@1", &json!({ "map": map }));
        println!(
            "| map {map} | {cells} | {steps} | {bytes} | {:.1} |",
            bytes as f64 / cells as f64
        );
    }
    let (bytes, cells, steps) = explored_game_bytes("grid/corridor-2@1", &json!({"q": 20_000}));
    println!(
        "| corridor-2 q=20000 | {cells} | {steps} | {bytes} | {:.1} |",
        bytes as f64 / cells as f64
    );
    println!();
    println!("## A game of 5 million moves on the same cells (a 2 x 2 cycle on empty-32-32)");
    println!();
    println!("| moves made before | ns per move (next 20 000) | bytes held by the game |");
    println!("|---|---|---|");
    let before = live_bytes();
    let setup = grid_setup("grid/map@1", &json!({"map": "empty-32-32"})).unwrap();
    let mut game = GridGame::new(setup.adversary, 10_000_000);
    // The start is the map's north-west corner: E, S, W, N is a closed cycle of free cells.
    let cycle: Vec<Dir> = [Dir::E, Dir::S, Dir::W, Dir::N]
        .into_iter()
        .cycle()
        .take(20_000)
        .collect();
    let mut made = 0u64;
    for checkpoint in [0u64, 1_000, 100_000, 1_000_000, 5_000_000] {
        while made < checkpoint {
            let n = ((checkpoint - made) as usize).min(cycle.len());
            let (applied, err) = game.apply(&cycle[..n]);
            assert!(err.is_none() && applied == n);
            game.clear_revealed();
            made += n as u64;
        }
        let t = Instant::now();
        let (applied, err) = game.apply(&cycle);
        let ns = t.elapsed().as_nanos() as f64 / cycle.len() as f64;
        assert!(err.is_none() && applied == cycle.len());
        game.clear_revealed();
        made += cycle.len() as u64;
        println!("| {checkpoint} | {ns:.1} | {} |", live_bytes() - before);
    }
    assert_eq!(game.status(), GridStatus::Running);
}
