//! Durable single moves over HTTP against real server processes: one instance on SQLite, one
//! on PostgreSQL, and two instances on one PostgreSQL database with sticky routing (each game's
//! requests to one instance) and with random routing (each request to either). The load
//! generator is this process, the servers are others, on loopback.
//!
//! Every database starts with the games of an earlier tournament (`--history N` finished games,
//! 20 000 unless told), as a server in use has: a statement that scans `games` instead of
//! looking its rows up shows in the figures, as it would in production.
//!
//! Run: `cargo bench --bench instances` (`-- --seconds S --connections C --history N --rounds R`). The PostgreSQL rows
//! need `LOWERBOUND_BENCH_POSTGRES_URL` (or `LOWERBOUND_TEST_POSTGRES_URL`): a server the bench
//! may create schemas on; without one they are skipped. Figures in BENCHMARKS.md.

use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper_util::rt::TokioIo;
use lowerbound::game::adversary::grid_setup;
use lowerbound::game::grid::{Dir, GridGame, GridStatus};
use lowerbound::strategy::{Dfs, play_grid};
use rand::{Rng, SeedableRng};
use serde_json::{Value, json};
use sqlx::{AssertSqlSafe, Connection, Executor};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::AsyncBufReadExt;
use tokio::net::TcpStream;

/// The corridor of every game: no connection finishes its game within a run.
const CORRIDOR_Q: u64 = 200_000;

/// A server process, stopped when dropped.
struct Server {
    _child: tokio::process::Child,
    addr: String,
}

async fn start(database_url: &str) -> Server {
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_lowerbound"))
        .args([
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--requests-per-second",
            "0",
        ])
        .args([
            "--live-games-per-client",
            "0",
            "--database-url",
            database_url,
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .kill_on_drop(true)
        .spawn()
        .expect("the server starts");
    let mut lines = tokio::io::BufReader::new(child.stdout.take().unwrap()).lines();
    let line = lines
        .next_line()
        .await
        .unwrap()
        .expect("the listening line");
    let addr = line.trim_start_matches("listening on http://").to_string();
    Server {
        _child: child,
        addr,
    }
}

/// One keep-alive HTTP/1.1 connection.
async fn connect(addr: &str) -> hyper::client::conn::http1::SendRequest<Full<Bytes>> {
    let stream = TcpStream::connect(addr).await.unwrap();
    stream.set_nodelay(true).unwrap();
    let (sender, conn) = hyper::client::conn::http1::handshake(TokioIo::new(stream))
        .await
        .unwrap();
    tokio::spawn(conn);
    sender
}

async fn post(
    sender: &mut hyper::client::conn::http1::SendRequest<Full<Bytes>>,
    uri: &str,
    token: Option<&str>,
    body: String,
) -> (u16, Bytes) {
    let mut request = hyper::Request::post(uri)
        .header("host", "127.0.0.1")
        .header("content-type", "application/json");
    if let Some(t) = token {
        request = request.header("authorization", format!("Bearer {t}"));
    }
    let response = sender
        .send_request(request.body(Full::new(Bytes::from(body))).unwrap())
        .await
        .unwrap();
    let status = response.status().as_u16();
    (
        status,
        response.into_body().collect().await.unwrap().to_bytes(),
    )
}

/// What one row measured.
struct Row {
    moves: u64,
    elapsed: Duration,
    latency: hdrhistogram::Histogram<u64>,
}

/// `connections` workers, each playing its own corridor game one move per request for
/// `seconds`; worker `w` creates its game on instance `w % n` and sends each move to that
/// instance (`random` false) or to a random one.
async fn run(
    servers: &[Server],
    connections: usize,
    seconds: f64,
    random: bool,
    walk: Arc<Vec<Dir>>,
) -> Row {
    let deadline = Instant::now() + Duration::from_secs_f64(seconds);
    let started = Instant::now();
    let mut tasks = Vec::new();
    let addrs: Vec<String> = servers.iter().map(|s| s.addr.clone()).collect();
    for w in 0..connections {
        let (addrs, walk) = (addrs.clone(), walk.clone());
        tasks.push(tokio::spawn(async move {
            let mut senders = Vec::new();
            for a in &addrs {
                senders.push(connect(a).await);
            }
            let home = w % addrs.len();
            let body =
                json!({"adversary": "grid/corridor-2@1", "params": {"q": CORRIDOR_Q}, "seed": 1});
            let (st, created) = post(&mut senders[home], "/v1/games", None, body.to_string()).await;
            assert_eq!(st, 201);
            let created: Value = serde_json::from_slice(&created).unwrap();
            let (id, token) = (
                created["id"].as_str().unwrap(),
                created["token"].as_str().unwrap(),
            );
            let uri = format!("/v1/games/{id}/moves");
            let mut rng = rand_pcg::Pcg64::seed_from_u64(w as u64);
            let mut latency = hdrhistogram::Histogram::<u64>::new(3).unwrap();
            let mut seq = 0u64;
            while Instant::now() < deadline {
                let to = if random {
                    rng.random_range(0..addrs.len())
                } else {
                    home
                };
                let body = format!(
                    r#"{{"seq":{seq},"moves":"{}"}}"#,
                    walk[seq as usize].letter()
                );
                let t = Instant::now();
                let (st, reply) = post(&mut senders[to], &uri, Some(token), body).await;
                latency.record(t.elapsed().as_nanos() as u64).unwrap();
                assert_eq!(st, 200, "{}", String::from_utf8_lossy(&reply));
                seq += 1;
            }
            (seq, latency)
        }));
    }
    let mut row = Row {
        moves: 0,
        elapsed: Duration::ZERO,
        latency: hdrhistogram::Histogram::new(3).unwrap(),
    };
    for t in tasks {
        let (moves, h) = t.await.unwrap();
        row.moves += moves;
        row.latency.add(h).unwrap();
    }
    row.elapsed = started.elapsed();
    row
}

/// A fresh schema on the PostgreSQL server `base` (its name joins `made`, to be dropped at the
/// end), as a URL whose connections use it.
async fn schema(base: &str, made: &mut Vec<String>) -> String {
    let name = format!("lb_bench_{}", uuid::Uuid::new_v4().simple());
    let mut admin = sqlx::PgConnection::connect(base)
        .await
        .expect("the PostgreSQL server");
    sqlx::raw_sql(AssertSqlSafe(format!("CREATE SCHEMA {name}")))
        .execute(&mut admin)
        .await
        .unwrap();
    let sep = if base.contains('?') { '&' } else { '?' };
    let url = format!("{base}{sep}options=-c%20search_path%3D{name}");
    made.push(name);
    url
}

/// Stores `n` finished games, with ids no run uses, in the database at `url` (already migrated
/// by a server): the history a server in use has.
async fn add_history(url: &str, n: u64) {
    // The same row for both backends: a finished corridor game, its token hash 32 zero bytes.
    let games = |series: &str, zeros: &str| {
        format!(
            "INSERT INTO games (id, adversary, params, seed, token_hash, status, result, created_at)
             SELECT 'history-' || i, 'grid/corridor-2@1', '{{\"q\":2}}', i, {zeros}, 'finished',
                    '{{}}', 0 FROM {series}"
        )
    };
    if url.starts_with("sqlite:") {
        let mut c = sqlx::SqliteConnection::connect(url).await.unwrap();
        c.execute(AssertSqlSafe(games(
            &format!("(WITH RECURSIVE s(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM s WHERE i < {n}) SELECT i FROM s)"),
            "zeroblob(32)",
        )))
        .await
        .unwrap();
    } else {
        let mut c = sqlx::PgConnection::connect(url).await.unwrap();
        c.execute(AssertSqlSafe(games(
            &format!("generate_series(1, {n}) AS i"),
            "decode(repeat('00', 32), 'hex')",
        )))
        .await
        .unwrap();
        c.execute("ANALYZE games").await.unwrap();
    }
}

fn main() {
    let mut seconds = 5.0;
    let mut connections = 16;
    let mut history = 20_000;
    let mut rounds = 3;
    let args: Vec<String> = std::env::args().collect();
    let mut i = 1;
    while i < args.len() {
        match args[i].as_str() {
            "--seconds" => {
                seconds = args[i + 1].parse().expect("--seconds takes a number");
                i += 1;
            }
            "--rounds" => {
                rounds = args[i + 1].parse().expect("--rounds takes a count");
                assert!(rounds > 0, "--rounds takes a count of at least 1");
                i += 1;
            }
            "--history" => {
                history = args[i + 1].parse().expect("--history takes a count");
                i += 1;
            }
            "--connections" => {
                connections = args[i + 1].parse().expect("--connections takes a count");
                i += 1;
            }
            _ => {}
        }
        i += 1;
    }
    let setup = grid_setup("grid/corridor-2@1", &json!({"q": CORRIDOR_Q})).unwrap();
    let mut game = GridGame::new(setup.adversary, u64::MAX);
    assert_eq!(play_grid(&mut game, &mut Dfs::new()), GridStatus::Finished);
    let walk = Arc::new(game.state().path.clone());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let pg = std::env::var("LOWERBOUND_BENCH_POSTGRES_URL")
        .or_else(|_| std::env::var("LOWERBOUND_TEST_POSTGRES_URL"))
        .ok()
        .filter(|u| !u.is_empty());
    println!(
        "durable single moves over HTTP, {connections} connections, {seconds} s per row, {rounds} rounds (the rows in turn, each round), server processes on loopback, {history} earlier games in each database"
    );
    let mut rows: Vec<(&str, bool, usize, bool)> = vec![("SQLite, 1 instance", false, 1, false)];
    if pg.is_some() {
        rows.extend([
            ("PostgreSQL, 1 instance", true, 1, false),
            ("PostgreSQL, 2 instances, sticky routing", true, 2, false),
            ("PostgreSQL, 2 instances, random routing", true, 2, true),
        ]);
    }
    // (moves/s, p50 ms, p99 ms) of each row, round by round.
    let mut figures: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); rows.len()];
    rt.block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let mut made = Vec::new();
        for round in 1..=rounds {
            for (k, &(name, postgres, instances, random)) in rows.iter().enumerate() {
                let url = match (&pg, postgres) {
                    (Some(base), true) => schema(base, &mut made).await,
                    _ => format!(
                        "sqlite://{}?mode=rwc",
                        dir.path().join(format!("bench-{round}.db")).display()
                    ),
                };
                let mut servers = Vec::new();
                for _ in 0..instances {
                    servers.push(start(&url).await);
                }
                add_history(&url, history).await;
                let r = run(&servers, connections, seconds, random, walk.clone()).await;
                drop(servers);
                let f = (
                    r.moves as f64 / r.elapsed.as_secs_f64(),
                    r.latency.value_at_quantile(0.5) as f64 / 1e6,
                    r.latency.value_at_quantile(0.99) as f64 / 1e6,
                );
                println!(
                    "round {round}: {name:<44} {:>7.0} moves/s, p50 {:.2} ms, p99 {:.2} ms",
                    f.0, f.1, f.2
                );
                figures[k].push(f);
            }
        }
        if let Some(base) = &pg {
            let mut admin = sqlx::PgConnection::connect(base).await.unwrap();
            for name in made {
                sqlx::raw_sql(AssertSqlSafe(format!("DROP SCHEMA {name} CASCADE")))
                    .execute(&mut admin)
                    .await
                    .unwrap();
            }
        }
    });
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!();
    println!(
        "{:<44} {:>10} {:>9} {:>9}",
        "row (medians of the rounds)", "moves/s", "p50 ms", "p99 ms"
    );
    for (k, &(name, ..)) in rows.iter().enumerate() {
        let f = &figures[k];
        println!(
            "{name:<44} {:>10.0} {:>9.2} {:>9.2}",
            median(f.iter().map(|x| x.0).collect()),
            median(f.iter().map(|x| x.1).collect()),
            median(f.iter().map(|x| x.2).collect())
        );
    }
    if rows.len() > 1 {
        // Each round's ratio compares rows measured a few seconds apart, so the machine's
        // drift between rounds cancels out of it.
        let ratios: Vec<f64> = (0..rounds)
            .map(|r| figures[1][r].0 / figures[0][r].0)
            .collect();
        let each: Vec<String> = ratios.iter().map(|x| format!("{x:.2}")).collect();
        println!(
            "PostgreSQL / SQLite, 1 instance: {} by round, median {:.2}",
            each.join(", "),
            median(ratios.clone())
        );
    } else {
        println!("PostgreSQL rows skipped: set LOWERBOUND_BENCH_POSTGRES_URL");
    }
}
