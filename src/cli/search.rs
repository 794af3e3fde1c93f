//! `lowerbound search-adversary`: decide whether an adversary confined to a box certifies a
//! ratio in the block game (the search itself is [`crate::game::search`]), print the answer
//! with node counts and time, and write the winning strategy as a decision table.

use crate::game::search::restrict::{Family, Restriction};
use crate::game::search::{Problem, Solver};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{Arc, Condvar, Mutex};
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
    /// Take answers away from the adversary (repeat to combine): `one-cell` (at most one new
    /// free cell per answer), `orthoconvex` (every row and column of the polygon contiguous),
    /// `convex-across` (every line across the box contiguous: the columns of a box wider than
    /// tall) or `width-1`, `width-2`, `width-3` (no square of free cells wider than that). An
    /// adversary win is still a certificate over every robot walk; a robot win proves nothing
    /// about the full game (spec/restricted-search.md).
    #[arg(long, value_name = "FAMILY", value_parser = Family::parse)]
    pub restrict: Vec<Family>,
    /// Worker threads (default: every core).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// The most memory for the memo and OPT tables, in MiB: they start small and grow as
    /// the search needs; at the bound, entries are replaced.
    #[arg(long, value_name = "M", default_value_t = 1024)]
    pub memory_mb: usize,
    /// Write the adversary's winning strategy as a decision table (when the adversary wins):
    /// the text form, or the compact binary form when FILE ends in `.lbt`.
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
    /// Keep the search's progress in FILE: written every `--checkpoint-every` seconds, when
    /// the time limit stops the run, on SIGINT or SIGTERM, and when the run decides. A run
    /// started with an existing FILE continues from it (same box, ratio, exit rule and search
    /// version, else it is refused) and reaches the same answer as an uninterrupted run.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints while the search runs.
    #[arg(long, value_name = "SECONDS", default_value_t = 600.0, value_parser = parse_seconds)]
    pub checkpoint_every: f64,
}

/// The exit status of a run stopped (by `--time-limit`, SIGINT or SIGTERM) before it decided
/// the question.
pub const UNDECIDED_STATUS: u8 = 3;

/// Where a run stands, shared by the search, the progress thread and the signal watcher.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Running,
    /// The search returned.
    Done,
    /// A signal asked the run to stop.
    Interrupted(&'static str),
}

/// The phase and a condition variable to wake the progress thread when it changes.
struct Control {
    phase: Mutex<Phase>,
    changed: Condvar,
}

impl Control {
    fn set(&self, phase: Phase) {
        let mut p = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        if *p == Phase::Running {
            *p = phase;
        }
        self.changed.notify_all();
    }

    fn get(&self) -> Phase {
        *self.phase.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Watches for SIGINT and SIGTERM on a thread of its own: the first one stops the search
/// (which then writes its checkpoint), a second one ends the process at once.
fn watch_signals(control: Arc<Control>) {
    let watch = move || {
        let Ok(rt) = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
        else {
            return;
        };
        rt.block_on(async {
            #[cfg(unix)]
            let mut term =
                match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                    Ok(s) => s,
                    Err(_) => return,
                };
            for count in 0.. {
                #[cfg(unix)]
                let name = tokio::select! {
                    _ = tokio::signal::ctrl_c() => "SIGINT",
                    _ = term.recv() => "SIGTERM",
                };
                #[cfg(not(unix))]
                let name = {
                    let _ = tokio::signal::ctrl_c().await;
                    "Ctrl-C"
                };
                if count > 0 {
                    eprintln!("lowerbound search-adversary: {name} again, stopping at once");
                    std::process::exit(128 + 2);
                }
                eprintln!("lowerbound search-adversary: {name}, stopping (again to stop at once)");
                control.set(Phase::Interrupted(name));
            }
        });
    };
    let _ = std::thread::Builder::new()
        .name("signals".into())
        .spawn(watch);
}

/// Writes the solver's checkpoint to `path` (through a temporary file beside it, synced and
/// renamed, so an interrupted write never replaces a good checkpoint); prints what it wrote.
fn save_checkpoint(solver: &Solver, path: &Path, seconds: f64) -> Result<(), String> {
    let started = Instant::now();
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = PathBuf::from(tmp);
    let write = || -> std::io::Result<u64> {
        let file = std::fs::File::create(&tmp)?;
        let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
        solver.write_checkpoint(&mut out, seconds)?;
        let file = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        let len = file.metadata()?.len();
        std::fs::rename(&tmp, path)?;
        Ok(len)
    };
    match write() {
        Ok(len) => {
            eprintln!(
                "search-adversary: checkpoint {:.1} MB -> {} ({:.1} s)",
                len as f64 / 1e6,
                path.display(),
                started.elapsed().as_secs_f64()
            );
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(format!(
                "cannot write the checkpoint {}: {e}",
                path.display()
            ))
        }
    }
}

/// Continues from the checkpoint at `path` if there is one; returns the seconds searched
/// before (0 without a checkpoint).
fn load_checkpoint(solver: &Solver, path: &Path) -> Result<f64, String> {
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0.0),
        Err(e) => {
            return Err(format!(
                "cannot read the checkpoint {}: {e}",
                path.display()
            ));
        }
    };
    let started = Instant::now();
    let mut input = std::io::BufReader::with_capacity(1 << 20, file);
    let header = solver
        .read_checkpoint(&mut input)
        .map_err(|e| format!("cannot continue from {}: {e}", path.display()))?;
    eprintln!(
        "search-adversary: continuing from {} ({} robot nodes, {:.0} s of search before; read in {:.1} s)",
        path.display(),
        header.robot_nodes,
        header.seconds,
        started.elapsed().as_secs_f64()
    );
    Ok(header.seconds)
}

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
        Ok(p) => p.restricted(&args.restrict),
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
        "box {rows}x{cols} ratio {num}/{den} {}{}",
        if args.no_exit {
            "no exit"
        } else {
            "exit required"
        },
        Restriction::label(&solver.problem().restriction.describe())
    );
    let before = match &args.checkpoint {
        Some(path) => match load_checkpoint(&solver, path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("lowerbound search-adversary: {e}");
                return ExitCode::FAILURE;
            }
        },
        None => 0.0,
    };
    let control = Arc::new(Control {
        phase: Mutex::new(Phase::Running),
        changed: Condvar::new(),
    });
    watch_signals(control.clone());
    let started = Instant::now();
    let deadline = args
        .time_limit
        .map(|t| started + Duration::from_secs_f64(t));
    let answer = std::thread::scope(|scope| {
        scope.spawn(|| {
            progress(
                &solver,
                &label,
                Clock { started, before },
                deadline,
                &control,
                args.progress_every,
                args.checkpoint
                    .as_deref()
                    .map(|p| (p, Duration::from_secs_f64(args.checkpoint_every))),
            )
        });
        let answer = pool.install(|| solver.search());
        control.set(Phase::Done);
        answer
    });
    let elapsed = started.elapsed().as_secs_f64();
    let total = before + elapsed;
    let st = solver.stats();
    let checkpointed = match &args.checkpoint {
        Some(path) => match save_checkpoint(&solver, path, total) {
            Ok(()) => true,
            Err(e) => {
                eprintln!("lowerbound search-adversary: {e}");
                false
            }
        },
        None => false,
    };
    let earlier = if before > 0.0 {
        format!(" ({total:.2} s with the earlier runs)")
    } else {
        String::new()
    };
    let Some(adversary_wins) = answer else {
        let why = match control.get() {
            Phase::Interrupted(name) => name,
            _ => "time limit",
        };
        println!("{label}: undecided after {elapsed:.0} s ({why})");
        println!(
            "robot nodes {}, memo hits {}, OPT computations {} ({} by LP), completions {}, time \
             {elapsed:.2} s{earlier}, threads {threads}, memo {} MiB",
            st.robot_nodes, st.memo_hits, st.opt_calls, st.opt_lps, st.completions, args.memory_mb
        );
        if let Some(path) = args.checkpoint.as_ref().filter(|_| checkpointed) {
            println!(
                "progress kept in {}: run the same command to continue",
                path.display()
            );
        }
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
        "robot nodes {}, memo hits {}, OPT computations {} ({} by LP), completions {}, time \
         {elapsed:.2} s{earlier}, threads {threads}, memo {} MiB",
        st.robot_nodes, st.memo_hits, st.opt_calls, st.opt_lps, st.completions, args.memory_mb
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
    let commits = table.decisions.iter().filter(|(_, a)| a.commit).count();
    let comments = vec![
        format!(
            "Written by `lowerbound search-adversary --box {rows}x{cols} --ratio {num}/{den}{}{}`.",
            if args.no_exit { " --no-exit" } else { "" },
            solver
                .problem()
                .restriction
                .families()
                .iter()
                .map(|f| format!(" --restrict {f}"))
                .collect::<String>()
        ),
        format!(
            "{} decisions, {commits} of them commits; cell (r, c) is bit r * {cols} + c.",
            table.decisions.len()
        ),
        "Format: crates/game/src/adversary/simple/decisions.rs.".into(),
    ];
    let bytes = if out.extension().is_some_and(|e| e == "lbt") {
        table.to_binary()
    } else {
        table.to_text(&comments).into_bytes()
    };
    match std::fs::write(out, &bytes) {
        Ok(()) => {
            println!(
                "table: {} decisions, {commits} commits -> {} ({} bytes)",
                table.decisions.len(),
                out.display(),
                bytes.len()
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

/// When the search started in this run, and how many seconds earlier runs searched.
#[derive(Clone, Copy)]
struct Clock {
    started: Instant,
    before: f64,
}

/// Prints a progress line every `every` seconds and writes a checkpoint every `checkpoint.1`
/// until the search is done; stops the solver at the `deadline` or when a signal came.
fn progress(
    solver: &Solver,
    label: &str,
    clock: Clock,
    deadline: Option<Instant>,
    control: &Control,
    every: u64,
    checkpoint: Option<(&Path, Duration)>,
) {
    let every = Duration::from_secs(every.max(1));
    let mut last = solver.stats().robot_nodes;
    let mut next_line = clock.started + every;
    let mut next_checkpoint = checkpoint.map(|(_, e)| clock.started + e);
    let mut phase = control.phase.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        match *phase {
            Phase::Done => return,
            Phase::Interrupted(_) => {
                solver.stop();
                return;
            }
            Phase::Running => {}
        }
        let now = Instant::now();
        if deadline.is_some_and(|d| now >= d) {
            solver.stop();
            return;
        }
        if let (Some(at), Some((path, every))) = (next_checkpoint, checkpoint)
            && now >= at
        {
            drop(phase);
            let seconds = clock.before + clock.started.elapsed().as_secs_f64();
            if let Err(e) = save_checkpoint(solver, path, seconds) {
                eprintln!("lowerbound search-adversary: {e}");
            }
            next_checkpoint = Some(Instant::now() + every);
            phase = control.phase.lock().unwrap_or_else(|e| e.into_inner());
            continue;
        }
        if now >= next_line {
            next_line += every;
            let st = solver.stats();
            let t = clock.before + clock.started.elapsed().as_secs_f64();
            let (refuted, answers) = solver.root_progress();
            eprintln!(
                "search-adversary {label}: {t:.0} s, robot nodes {} ({:.0}/s), memo hits {}, OPT {}, \
                 root answers refuted {refuted}/{answers}",
                st.robot_nodes,
                (st.robot_nodes - last) as f64 / every.as_secs_f64(),
                st.memo_hits,
                st.opt_calls
            );
            last = st.robot_nodes;
        }
        let wake = [Some(next_line), deadline, next_checkpoint]
            .into_iter()
            .flatten()
            .min()
            .unwrap_or(next_line);
        let (guard, _) = control
            .changed
            .wait_timeout(phase, wake.saturating_duration_since(Instant::now()))
            .unwrap_or_else(|e| e.into_inner());
        phase = guard;
    }
}
