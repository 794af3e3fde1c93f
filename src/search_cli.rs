//! `lowerbound search-adversary`: decide whether an adversary confined to a box certifies a
//! ratio in the block game (the search itself is [`crate::game::search`]), print the answer
//! with node counts and time, and write the winning strategy as a decision table.

use crate::game::search::{Problem, Solver};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

/// The arguments of `lowerbound search-adversary`.
#[derive(Debug, clap::Args)]
pub struct SearchArgs {
    /// The box, `RxW` (rows southwards x columns eastwards, at most 64 cells), e.g. `4x5`.
    #[arg(long = "box", value_name = "RxW", value_parser = parse_box)]
    pub box_size: (u32, u32),
    /// The ratio the adversary tries to certify, `A/B`, e.g. `9/8`.
    #[arg(long, value_name = "A/B", value_parser = parse_ratio)]
    pub ratio: (u32, u32),
    /// Do not require an exit cell (the final-block variant: the block cannot be chained).
    #[arg(long)]
    pub no_exit: bool,
    /// Worker threads (default: every core).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// The most memory for the memo and OPT tables, in MiB: they start small and grow as
    /// the search needs; at the bound, entries are replaced.
    #[arg(long, value_name = "M", default_value_t = 1024)]
    pub memory_mb: usize,
    /// Write the adversary's winning strategy as a decision table (when the adversary wins).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Seconds between progress lines on standard error.
    #[arg(long, value_name = "S", default_value_t = 5)]
    pub progress_every: u64,
    /// Give up after this many seconds of wall-clock time: the command then prints
    /// `undecided after N s` with the node counts and exits with status 3 (decided runs exit
    /// with 0, rejected arguments and errors with 1 or 2).
    #[arg(long, value_name = "SECONDS", value_parser = parse_seconds)]
    pub time_limit: Option<f64>,
}

/// The exit status of a run stopped by `--time-limit` before it decided the question.
pub const UNDECIDED_STATUS: u8 = 3;

fn parse_seconds(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 && t <= 1e9 => Ok(t),
        _ => Err(format!(
            "a time limit is a number of seconds above 0 and at most 1e9, such as 240, not {s:?}"
        )),
    }
}

fn parse_box(s: &str) -> Result<(u32, u32), String> {
    let err = || format!("a box is RxW with two integers, such as 4x5, not {s:?}");
    let (r, w) = s.split_once(['x', 'X']).ok_or_else(err)?;
    Ok((
        r.trim().parse().map_err(|_| err())?,
        w.trim().parse().map_err(|_| err())?,
    ))
}

fn parse_ratio(s: &str) -> Result<(u32, u32), String> {
    let err = || format!("a ratio is A/B with two integers, such as 9/8, not {s:?}");
    let (a, b) = s.split_once('/').ok_or_else(err)?;
    Ok((
        a.trim().parse().map_err(|_| err())?,
        b.trim().parse().map_err(|_| err())?,
    ))
}

/// Runs the command.
pub fn run(args: &SearchArgs) -> ExitCode {
    let (rows, cols) = args.box_size;
    let (num, den) = args.ratio;
    let problem = match Problem::new(rows, cols, num, den, !args.no_exit) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("lowerbound search-adversary: {e}");
            return ExitCode::FAILURE;
        }
    };
    if !(1..=1 << 20).contains(&args.memory_mb) {
        eprintln!("lowerbound search-adversary: --memory-mb takes 1 to 1048576");
        return ExitCode::FAILURE;
    }
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if !(1..=256).contains(&threads) {
        eprintln!("lowerbound search-adversary: --threads takes 1 to 256");
        return ExitCode::FAILURE;
    }
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .stack_size(64 << 20)
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("lowerbound search-adversary: cannot start {threads} threads: {e}");
            return ExitCode::FAILURE;
        }
    };
    let solver = Solver::new(problem, args.memory_mb << 20, threads > 1);
    let label = format!(
        "box {rows}x{cols} ratio {num}/{den} {}",
        if args.no_exit {
            "no exit"
        } else {
            "exit required"
        }
    );
    let started = Instant::now();
    let done = (Mutex::new(false), Condvar::new());
    let deadline = args
        .time_limit
        .map(|t| started + Duration::from_secs_f64(t));
    let answer = std::thread::scope(|scope| {
        scope.spawn(|| {
            progress(
                &solver,
                &label,
                started,
                deadline,
                &done,
                args.progress_every,
            )
        });
        let answer = pool.install(|| solver.search());
        *done.0.lock().unwrap_or_else(|e| e.into_inner()) = true;
        done.1.notify_all();
        answer
    });
    let elapsed = started.elapsed().as_secs_f64();
    let st = solver.stats();
    let Some(adversary_wins) = answer else {
        println!("{label}: undecided after {elapsed:.0} s (time limit)");
        println!(
            "robot nodes {}, memo hits {}, OPT computations {}, completions {}, time \
             {elapsed:.2} s, threads {threads}, memo {} MiB",
            st.robot_nodes, st.memo_hits, st.opt_calls, st.completions, args.memory_mb
        );
        return ExitCode::from(UNDECIDED_STATUS);
    };
    println!(
        "{label}: {}",
        if adversary_wins {
            "adversary wins"
        } else {
            "robot wins"
        }
    );
    println!(
        "robot nodes {}, memo hits {}, OPT computations {}, completions {}, time {elapsed:.2} s, \
         threads {threads}, memo {} MiB",
        st.robot_nodes, st.memo_hits, st.opt_calls, st.completions, args.memory_mb
    );
    let Some(out) = &args.out else {
        return ExitCode::SUCCESS;
    };
    if !adversary_wins {
        println!("no table written to {}: the robot wins", out.display());
        return ExitCode::SUCCESS;
    }
    let Some(table) = pool.install(|| solver.strategy()) else {
        eprintln!("lowerbound search-adversary: internal error: no strategy for a won game");
        return ExitCode::FAILURE;
    };
    let commits = table.decisions.values().filter(|a| a.commit).count();
    let comments = vec![
        format!(
            "Written by `lowerbound search-adversary --box {rows}x{cols} --ratio {num}/{den}{}`.",
            if args.no_exit { " --no-exit" } else { "" }
        ),
        format!(
            "{} decisions, {commits} of them commits; cell (r, c) is bit r * {cols} + c.",
            table.decisions.len()
        ),
        "Format: src/game/adversary/simple/decisions.rs.".into(),
    ];
    match std::fs::write(out, table.to_text(&comments)) {
        Ok(()) => {
            println!(
                "table: {} decisions, {commits} commits -> {}",
                table.decisions.len(),
                out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!(
                "lowerbound search-adversary: cannot write {}: {e}",
                out.display()
            );
            ExitCode::FAILURE
        }
    }
}

/// Prints a progress line every `every` seconds until `done` is set, and stops the solver at
/// the `deadline`.
fn progress(
    solver: &Solver,
    label: &str,
    started: Instant,
    deadline: Option<Instant>,
    done: &(Mutex<bool>, Condvar),
    every: u64,
) {
    let (lock, cv) = done;
    let mut finished = lock.lock().unwrap_or_else(|e| e.into_inner());
    let mut last = 0u64;
    let mut next_line = started + Duration::from_secs(every.max(1));
    while !*finished {
        let now = Instant::now();
        if deadline.is_some_and(|d| now >= d) {
            solver.stop();
            return;
        }
        let wake = deadline.map_or(next_line, |d| d.min(next_line));
        let (guard, _) = cv
            .wait_timeout(finished, wake.saturating_duration_since(now))
            .unwrap_or_else(|e| e.into_inner());
        finished = guard;
        if *finished || Instant::now() < next_line {
            continue;
        }
        next_line += Duration::from_secs(every.max(1));
        let st = solver.stats();
        let t = started.elapsed().as_secs_f64();
        eprintln!(
            "search-adversary {label}: {t:.0} s, robot nodes {} ({:.0}/s), memo hits {}, OPT {}",
            st.robot_nodes,
            (st.robot_nodes - last) as f64 / every.max(1) as f64,
            st.memo_hits,
            st.opt_calls
        );
        last = st.robot_nodes;
    }
}
