//! Prints the README's theory table: DFS and SmartDFS against `grid/corridor-2@1` and
//! `grid/simple-7-6@1` at a few sizes (steps, certified OPT, exact ratio, the bound the
//! adversary forces there).
//!
//! `cargo run --release --example theory_table`

use lowerbound::game::adversary::grid_setup;
use lowerbound::game::grid::{GridGame, GridStatus, grid_result};
use lowerbound::strategy::{Dfs, GridStrategy, SmartDfs, play_grid};
use serde_json::json;

fn main() {
    println!("| adversary | params | strategy | steps | OPT | ratio | bound forced |");
    println!("|---|---|---|---:|---:|---:|---|");
    let cases = [
        ("grid/corridor-2@1", json!({"q": 4})),
        ("grid/corridor-2@1", json!({"q": 16})),
        ("grid/corridor-2@1", json!({"q": 64})),
        ("grid/simple-7-6@1", json!({"blocks": 1})),
        ("grid/simple-7-6@1", json!({"blocks": 8})),
        ("grid/simple-7-6@1", json!({"blocks": 64})),
        ("grid/simple-search@2", json!({"blocks": 1})),
        ("grid/simple-search@2", json!({"blocks": 8})),
    ];
    for (id, params) in cases {
        let strategies: [(&str, Box<dyn GridStrategy>); 2] = [
            ("DFS", Box::new(Dfs::new())),
            ("SmartDFS", Box::new(SmartDfs::new())),
        ];
        for (name, mut s) in strategies {
            let setup = grid_setup(id, &params).expect("valid parameters");
            let mut game = GridGame::new(setup.adversary, setup.default_max_steps);
            let status = play_grid(&mut game, s.as_mut());
            assert_eq!(status, GridStatus::Finished, "{id} {params} {name}");
            let r = grid_result(&game).expect("the game ended");
            let ratio = r.ratio.expect("finished");
            let claimed = r
                .bound
                .claimed
                .as_ref()
                .map_or(String::new(), |c| format!(" (claimed {})", c.value));
            println!(
                "| `{id}` | {} | {name} | {} | {}{} | {} = {:.4} | {}{claimed} |",
                setup.params,
                r.steps,
                r.opt.length,
                if r.opt.exact { "" } else { " (not exact)" },
                ratio,
                ratio.to_f64(),
                r.bound.value,
            );
        }
    }
}
