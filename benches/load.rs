//! Load over the network stack: single-move HTTP requests and WebSocket frames against the
//! real server, beside a trivial handler on the same server (the stack's ceiling), with the
//! store durable (every acknowledged move fsynced, group commit) and with durability off.
//!
//! Run: `cargo bench --bench load` (`-- --seconds S --connections C` to change the run;
//! `--only TEXT` keeps the rows whose name holds TEXT, beside the ceiling, and `--durable` or
//! `--no-sync` one of the two tables: for profiling one path alone; `--synchronous normal`
//! runs the table of WAL commits without fsync, which no default table shows).
//! Prints this machine's fsync latency, then one table per durability setting. Figures and
//! their reading are in BENCHMARKS.md.

use axum::Router;
use axum::body::Bytes;
use axum::extract::DefaultBodyLimit;
use futures_util::{SinkExt, StreamExt};
use hdrhistogram::Histogram;
use http_body_util::{BodyExt, Full};
use hyper_util::rt::TokioIo;
use lowerbound::game::adversary::grid_setup;
use lowerbound::game::grid::{Dir, GridGame, GridStatus, moves_to_string};
use lowerbound::http::{AppState, MAX_BODY_BYTES};
use lowerbound::live::LiveGames;
use lowerbound::store::Store;
use lowerbound::strategy::{Dfs, play_grid};
use serde_json::json;
use std::io::Write;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::net::{TcpListener, TcpStream};
use tokio_tungstenite::tungstenite::Message;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

/// The corridor the games are played on: long enough that no connection finishes its game
/// within a run (its DFS walk has 8 q moves).
const CORRIDOR_Q: u64 = 200_000;

/// Moves per frame in the batched WebSocket run (the protocol's most per request).
const BATCH: usize = 4096;

/// Frames in flight per socket in the pipelined WebSocket run (the server answers the frames
/// waiting on a socket together, after one group commit).
const WINDOW: usize = 16;

struct Options {
    seconds: f64,
    connections: usize,
    /// Only the rows whose name contains this (case-insensitive), and the ceiling; all if None.
    only: Option<String>,
    /// Only the table of one `synchronous` setting: `--durable` (full), `--no-sync` (off) or
    /// `--synchronous full|normal|off`. `normal` is not among the default tables: in WAL mode
    /// it commits without an fsync (acknowledged moves can be lost to a power cut), and shows
    /// what the fsync itself costs beside the WAL writes.
    sync: Option<String>,
}

fn options() -> Options {
    let mut o = Options {
        seconds: 3.0,
        connections: 32,
        only: None,
        sync: None,
    };
    let args: Vec<String> = std::env::args().collect();
    let mut i = 1;
    while i < args.len() {
        match args[i].as_str() {
            "--seconds" => {
                o.seconds = args[i + 1].parse().expect("--seconds takes a number");
                i += 1;
            }
            "--connections" => {
                o.connections = args[i + 1].parse().expect("--connections takes a count");
                i += 1;
            }
            "--only" => {
                o.only = Some(args[i + 1].to_lowercase());
                i += 1;
            }
            "--durable" => o.sync = Some("full".into()),
            "--no-sync" => o.sync = Some("off".into()),
            "--synchronous" => {
                let value = args[i + 1].to_lowercase();
                assert!(
                    ["full", "normal", "off"].contains(&value.as_str()),
                    "--synchronous takes full, normal or off"
                );
                o.sync = Some(value);
                i += 1;
            }
            // `cargo bench` passes `--bench`; other flags are criterion's and ignored here.
            _ => {}
        }
        i += 1;
    }
    o
}

/// The latencies and count of one run.
struct Run {
    requests: u64,
    moves: u64,
    elapsed: Duration,
    latency: Histogram<u64>,
    /// CPU time of the load generator's thread and of the whole process during the run.
    cpu: Option<(Duration, Duration)>,
}

/// User + system CPU time from a `/proc/.../stat` file (Linux; `None` elsewhere).
fn cpu_time(stat: &str) -> Option<Duration> {
    let text = std::fs::read_to_string(stat).ok()?;
    // The fields after the command name (which is in parentheses and may hold spaces).
    let fields: Vec<&str> = text.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    // The kernel reports clock ticks of 1/100 s (USER_HZ) on every usual Linux.
    Some(Duration::from_millis(ticks * 10))
}

/// CPU times (this thread, the process) so far.
fn cpu_now() -> Option<(Duration, Duration)> {
    Some((
        cpu_time("/proc/thread-self/stat")?,
        cpu_time("/proc/self/stat")?,
    ))
}

/// Runs `run` on the client runtime, measuring the CPU the generator and the server took.
fn measured(client: &tokio::runtime::Runtime, run: impl std::future::Future<Output = Run>) -> Run {
    let before = cpu_now();
    let mut result = client.block_on(run);
    result.cpu = before
        .zip(cpu_now())
        .map(|((t0, p0), (t1, p1))| (t1 - t0, p1 - p0));
    result
}

impl Run {
    fn per_second(&self, n: u64) -> f64 {
        n as f64 / self.elapsed.as_secs_f64()
    }

    fn micros(&self, q: f64) -> f64 {
        self.latency.value_at_quantile(q) as f64 / 1000.0
    }
}

fn merge(parts: Vec<(u64, u64, Histogram<u64>)>, elapsed: Duration) -> Run {
    let mut latency = Histogram::<u64>::new(3).unwrap();
    let (mut requests, mut moves) = (0, 0);
    for (r, m, h) in parts {
        requests += r;
        moves += m;
        latency.add(h).unwrap();
    }
    Run {
        requests,
        moves,
        elapsed,
        latency,
        cpu: None,
    }
}

/// The DFS walk of the benchmark corridor, as one-letter moves.
fn corridor_walk() -> Vec<Dir> {
    let setup = grid_setup("grid/corridor-2@1", &json!({"q": CORRIDOR_Q})).unwrap();
    let mut game = GridGame::new(setup.adversary, u64::MAX);
    assert_eq!(play_grid(&mut game, &mut Dfs::new()), GridStatus::Finished);
    game.state().path.clone()
}

/// fsync latency of this machine's temporary directory: 4 KiB appended and synced, `n` times
/// (what a commit of the SQLite WAL costs at least), with `fdatasync` (`full` false) or with
/// `fsync`, which also writes the inode and is what the bundled SQLite calls.
fn fsync_latency(dir: &std::path::Path, n: usize, full: bool) -> Histogram<u64> {
    let mut file = std::fs::File::create(dir.join("fsync-probe")).unwrap();
    let page = [0x5au8; 4096];
    let mut h = Histogram::<u64>::new(3).unwrap();
    for _ in 0..n {
        let t = Instant::now();
        file.write_all(&page).unwrap();
        if full {
            file.sync_all().unwrap();
        } else {
            file.sync_data().unwrap();
        }
        h.record(t.elapsed().as_nanos() as u64).unwrap();
    }
    h
}

/// The trivial handler of the ceiling: reads the body, answers a constant JSON object.
async fn trivial(body: Bytes) -> axum::response::Response {
    use axum::response::IntoResponse;
    std::hint::black_box(&body);
    (
        [(axum::http::header::CONTENT_TYPE, "application/json")],
        r#"{"seq":1,"applied":1,"status":"running"}"#,
    )
        .into_response()
}

/// The server's limits with every per-client rate and count off (timeouts as by default).
fn unlimited() -> lowerbound::http::limits::Limits {
    lowerbound::http::limits::Limits {
        requests_per_second: 0,
        live_games_per_client: 0,
        ws_messages_per_second: 0,
        ..Default::default()
    }
}

/// Starts the real application with the trivial route beside it (same server, same layers),
/// on a store opened from `database_url`.
async fn start_server(database_url: &str) -> (SocketAddr, Arc<LiveGames>, CancellationToken) {
    let store = Store::open(database_url).await.unwrap();
    let live = Arc::new(LiveGames::new(store));
    let shutdown = CancellationToken::new();
    let tournaments = lowerbound::tournament::Tournaments::new(
        live.clone(),
        shutdown.clone(),
        lowerbound::Limits::default().tournament_games_at_once,
    );
    let house = lowerbound::house::HouseGames::new(live.clone(), shutdown.clone());
    let state = AppState {
        live: live.clone(),
        shutdown: shutdown.clone(),
        sockets: TaskTracker::new(),
        tournaments,
        house: house.clone(),
        hunts: lowerbound::hunts::Hunts::new(live.clone(), house, shutdown.clone(), 1),
        // The ceiling and the game routes are measured without per-client limits: the load
        // comes from one address on purpose.
        limits: unlimited(),
        metrics_on_main: true,
    };
    let ceiling = Router::new()
        .route("/bench/trivial", axum::routing::post(trivial))
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .layer(tower_http::catch_panic::CatchPanicLayer::new());
    let app = lowerbound::app(state).merge(ceiling);
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let stop = shutdown.clone();
    tokio::spawn(async move {
        lowerbound::http::serve::serve(
            listener,
            app,
            &unlimited(),
            Default::default(),
            async move { stop.cancelled().await },
        )
        .await
        .unwrap();
    });
    (addr, live, shutdown)
}

/// A game on the benchmark corridor: its id and token.
async fn new_game(live: &LiveGames) -> (String, String) {
    let created = live
        .create(
            "grid/corridor-2@1".into(),
            json!({"q": CORRIDOR_Q}),
            Some(1),
            None,
            None,
        )
        .await
        .unwrap();
    (created.id, created.token)
}

/// `connections` keep-alive HTTP/1.1 connections, each posting one request after the other
/// for `seconds`: to the trivial route (`game` = None) or single moves of its own game.
async fn http_run(
    addr: SocketAddr,
    games: &[(String, String)],
    walk: &Arc<Vec<Dir>>,
    seconds: f64,
    trivial_route: bool,
) -> Run {
    let deadline = Instant::now() + Duration::from_secs_f64(seconds);
    let start = Instant::now();
    let mut tasks = Vec::new();
    for (id, token) in games {
        let (id, token, walk) = (id.clone(), token.clone(), walk.clone());
        tasks.push(tokio::spawn(async move {
            let stream = TcpStream::connect(addr).await.unwrap();
            stream.set_nodelay(true).unwrap();
            let (mut sender, conn) = hyper::client::conn::http1::handshake(TokioIo::new(stream))
                .await
                .unwrap();
            tokio::spawn(conn);
            let uri = if trivial_route {
                "/bench/trivial".to_string()
            } else {
                format!("/v1/games/{id}/moves")
            };
            let auth = format!("Bearer {token}");
            let mut h = Histogram::<u64>::new(3).unwrap();
            let mut seq = 0u64;
            while Instant::now() < deadline {
                let body = format!(
                    r#"{{"seq":{seq},"moves":"{}"}}"#,
                    walk[seq as usize].letter()
                );
                let request = hyper::Request::post(uri.as_str())
                    .header("host", "127.0.0.1")
                    .header("content-type", "application/json")
                    .header("authorization", auth.as_str())
                    .body(Full::new(Bytes::from(body)))
                    .unwrap();
                let t = Instant::now();
                let response = sender.send_request(request).await.unwrap();
                let status = response.status();
                let body = response.into_body().collect().await.unwrap().to_bytes();
                h.record(t.elapsed().as_nanos() as u64).unwrap();
                assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
                seq += 1;
            }
            (seq, seq, h)
        }));
    }
    let mut parts = Vec::new();
    for t in tasks {
        parts.push(t.await.unwrap());
    }
    merge(parts, start.elapsed())
}

/// `connections` WebSockets, each sending frames of `batch` moves of its own game for
/// `seconds`, with at most `window` frames in flight (sent, reply not yet read) per socket:
/// bounded, so the server is never asked more than `connections * window` at once.
async fn ws_run(
    addr: SocketAddr,
    games: &[(String, String)],
    walk: &Arc<Vec<Dir>>,
    seconds: f64,
    batch: usize,
    window: usize,
) -> Run {
    let deadline = Instant::now() + Duration::from_secs_f64(seconds);
    let start = Instant::now();
    let mut tasks = Vec::new();
    for (id, token) in games {
        let (id, token, walk) = (id.clone(), token.clone(), walk.clone());
        tasks.push(tokio::spawn(async move {
            let url = format!("ws://{addr}/v1/games/{id}/ws?token={token}");
            let (mut socket, _) = tokio_tungstenite::connect_async(url).await.unwrap();
            let mut h = Histogram::<u64>::new(3).unwrap();
            let (mut sent, mut answered) = (0u64, 0u64);
            let mut in_flight = std::collections::VecDeque::new();
            loop {
                // Top the window up while there is time and walk left.
                while in_flight.len() < window
                    && Instant::now() < deadline
                    && (sent as usize + 1) * batch <= walk.len()
                {
                    let from = sent as usize * batch;
                    let letters = moves_to_string(&walk[from..from + batch]);
                    let frame = format!(r#"{{"type":"move","seq":{sent},"moves":"{letters}"}}"#);
                    socket.feed(Message::text(frame)).await.unwrap();
                    in_flight.push_back(Instant::now());
                    sent += 1;
                }
                socket.flush().await.unwrap();
                let Some(t) = in_flight.pop_front() else {
                    break;
                };
                let reply = loop {
                    match socket.next().await.unwrap().unwrap() {
                        Message::Text(text) => break text,
                        _ => continue,
                    }
                };
                h.record(t.elapsed().as_nanos() as u64).unwrap();
                assert!(
                    reply.as_str().contains(r#""type":"observation""#),
                    "{reply}"
                );
                answered += 1;
            }
            let _ = socket.close(None).await;
            (answered, answered * batch as u64, h)
        }));
    }
    let mut parts = Vec::new();
    for t in tasks {
        parts.push(t.await.unwrap());
    }
    merge(parts, start.elapsed())
}

fn row(name: &str, run: &Run, ceiling: Option<&Run>) {
    let rate = run.per_second(run.requests);
    let ratio = ceiling
        .map(|c| format!("{:.0}%", 100.0 * rate / c.per_second(c.requests)))
        .unwrap_or_else(|| "-".into());
    // Cores busy on average: the load generator's thread, and the rest of the process (the
    // server's runtime, SQLite's writer).
    let (client_cores, server_cores) = run
        .cpu
        .map(|(client, process)| {
            let secs = run.elapsed.as_secs_f64();
            (
                format!("{:.2}", client.as_secs_f64() / secs),
                format!("{:.2}", process.saturating_sub(client).as_secs_f64() / secs),
            )
        })
        .unwrap_or_else(|| ("-".into(), "-".into()));
    println!(
        "| {name} | {:.0} | {:.0} | {ratio} | {:.0} | {:.0} | {:.0} | {client_cores} | {server_cores} |",
        rate,
        run.per_second(run.moves),
        run.micros(0.5),
        run.micros(0.99),
        run.micros(0.999),
    );
}

fn main() {
    let o = options();
    let dir = tempfile::tempdir().unwrap();
    for (call, full) in [("fdatasync", false), ("fsync", true)] {
        let h = fsync_latency(dir.path(), 300, full);
        println!(
            "fsync latency (4 KiB append + {call}, 300 times): p50 {:.0} us, p99 {:.0} us, mean {:.0} us",
            h.value_at_quantile(0.5) as f64 / 1000.0,
            h.value_at_quantile(0.99) as f64 / 1000.0,
            h.mean() / 1000.0
        );
    }
    let walk = Arc::new(corridor_walk());
    // The server gets the machine's worker threads; the load generator runs on its own
    // single thread so that it cannot starve the server of more than one core.
    let server = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    let client = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    for (label, sync) in [
        ("durable (synchronous=full)", "full"),
        ("commits without fsync (synchronous=normal)", "normal"),
        ("durability off (synchronous=off)", "off"),
    ] {
        let chosen = match &o.sync {
            Some(wanted) => wanted == sync,
            None => sync != "normal",
        };
        if !chosen {
            continue;
        }
        let url = format!(
            "sqlite://{}?mode=rwc&synchronous={sync}",
            dir.path().join(format!("load-{sync}.db")).display()
        );
        let (addr, live, shutdown) = server.block_on(start_server(&url));
        let games_for = |n: usize| -> Vec<(String, String)> {
            server.block_on(async {
                let mut games = Vec::new();
                for _ in 0..n {
                    games.push(new_game(&live).await);
                }
                games
            })
        };
        let wanted = |name: &str| {
            o.only
                .as_ref()
                .is_none_or(|only| name.to_lowercase().contains(only))
        };
        println!();
        println!(
            "{label}; {} connections, {} s per row",
            o.connections, o.seconds
        );
        println!();
        println!(
            "| run | requests/s | moves/s | of ceiling | p50 us | p99 us | p99.9 us | generator cores | server cores |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        let games = games_for(o.connections);
        let ceiling = measured(&client, http_run(addr, &games, &walk, o.seconds, true));
        row("HTTP trivial handler (ceiling)", &ceiling, None);
        let name = "HTTP single move";
        if wanted(name) {
            let moves = measured(&client, http_run(addr, &games, &walk, o.seconds, false));
            row(name, &moves, Some(&ceiling));
        }
        let name = "WebSocket single-move frames";
        if wanted(name) {
            let games = games_for(o.connections);
            let single = measured(&client, ws_run(addr, &games, &walk, o.seconds, 1, 1));
            row(name, &single, None);
        }
        let name = format!("WebSocket single-move frames, {WINDOW} in flight per socket");
        if wanted(&name) {
            let games = games_for(o.connections);
            let pipelined = measured(&client, ws_run(addr, &games, &walk, o.seconds, 1, WINDOW));
            row(&name, &pipelined, None);
        }
        let name = format!("WebSocket frames of {BATCH} moves");
        if wanted(&name) {
            let games = games_for(o.connections);
            let batched = measured(&client, ws_run(addr, &games, &walk, o.seconds, BATCH, 1));
            row(&name, &batched, None);
        }
        shutdown.cancel();
        server.block_on(async { live.store().close().await });
    }
    let _ = std::io::stdout().flush();
}
