//! `src/game/` is pure logic: it must not import a runtime, server, HTTP or database crate, so
//! that every game is deterministic and replayable. This test reads the sources and fails on
//! any such import.

use std::path::Path;

const FORBIDDEN: &[&str] = &[
    "tokio",
    "axum",
    "hyper",
    "tower",
    "sqlx",
    "reqwest",
    "tracing",
    "std::net",
    "std::fs",
    "std::time",
    "std::thread",
    "std::process",
    "rand::rng",
    "thread_rng",
];

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The lines of the `.rs` files under `src/{module}` that use one of `forbidden`.
fn offences(module: &str, forbidden: &[&str]) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("src")
        .join(module);
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    assert!(files.len() > 2, "the {module} module was not found");
    let mut offences = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for word in forbidden {
                let used = code.contains(&format!("{word}::"))
                    || code.contains(&format!("use {word}"))
                    || code.contains(&format!("{word}!"));
                if used {
                    offences.push(format!("{}:{}: {}", file.display(), n + 1, line.trim()));
                }
            }
        }
    }
    offences
}

#[test]
fn the_game_module_imports_no_runtime_server_or_database_code() {
    let offences = offences("game", FORBIDDEN);
    assert!(
        offences.is_empty(),
        "impure imports in src/game:\n{}",
        offences.join("\n")
    );
}

/// The renderer is pure too (its test module may write pictures to a folder when asked).
#[test]
fn the_render_module_imports_no_runtime_server_or_database_code() {
    let offences = offences("render", &FORBIDDEN[..6]);
    assert!(
        offences.is_empty(),
        "impure imports in src/render:\n{}",
        offences.join("\n")
    );
}
