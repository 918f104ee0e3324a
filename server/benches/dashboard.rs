//! The dashboard benchmark: `cargo bench -p rmuq-server --bench dashboard [-- quick]`.
//!
//! Two figures for BENCHMARKS.md, medians of several runs:
//! - how long a study page's data takes to load for a study of 10^4 steps
//!   and three series (the study's record and one metric's columns at the
//!   page's 2,000 points), and its `stats.csv` download, each from the
//!   first request byte to the last response byte over loopback;
//! - how much 50 open live pages (Server-Sent Events, each reading every
//!   window) slow a running study, against the same study with none,
//!   runs alternating.
//!
//! The server runs in this process on a Unix socket (where the login link
//! comes from) and a loopback dashboard, 2 engine threads; the pages are
//! plain HTTP/1.1 clients in the same process, so their reading costs the
//! same two cores the engine runs on.

use std::net::SocketAddr;
use std::path::Path;
use std::time::{Duration, Instant};

use rmuq_proto::StudiesClient;
use rmuq_proto::v1;
use rmuq_server::Config;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tonic::transport::{Channel, Endpoint};

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// A request with the session `cookie`; the whole answer's bytes.
async fn fetch(addr: SocketAddr, cookie: &str, path: &str) -> Vec<u8> {
    let mut stream = TcpStream::connect(addr).await.expect("the dashboard answers");
    let request = format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nCookie: {cookie}\r\nConnection: close\r\n\r\n");
    stream.write_all(request.as_bytes()).await.expect("the request is sent");
    let mut answer = Vec::new();
    stream.read_to_end(&mut answer).await.expect("the answer is read");
    assert!(answer.starts_with(b"HTTP/1.1 200"), "{}", String::from_utf8_lossy(&answer[..answer.len().min(300)]));
    answer
}

/// A session on the dashboard, from a login link asked for over the socket.
async fn session(client: &mut StudiesClient<Channel>, addr: SocketAddr) -> String {
    let link = client.create_login_link(v1::CreateLoginLinkRequest {}).await.expect("a login link").into_inner();
    let path = &link.url[link.url.find("/login?").expect("a login link")..];
    let mut stream = TcpStream::connect(addr).await.expect("the dashboard answers");
    let request = format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
    stream.write_all(request.as_bytes()).await.expect("the request is sent");
    let mut answer = String::new();
    stream.read_to_string(&mut answer).await.expect("the answer is read");
    let line = answer.lines().find(|l| l.to_ascii_lowercase().starts_with("set-cookie:")).expect("a cookie");
    line.split_once(':').unwrap().1.trim().split(';').next().unwrap().to_string()
}

/// Creates `study` and waits for its end; its id and its summary's engine wall time.
async fn run(client: &mut StudiesClient<Channel>, study: &rmuq::Study) -> (String, f64) {
    let request = v1::CreateStudyRequest { study: Some(v1::Study::from(study)), ..Default::default() };
    let record = client.create_study(request).await.expect("the server takes the study").into_inner();
    let watch = v1::WatchStudyRequest { name: record.name.clone(), from_step: 0 };
    let mut stream = client.watch_study(watch).await.expect("the watch opens").into_inner();
    while let Some(message) = stream.message().await.expect("the stream stays up") {
        match message.event {
            Some(v1::watch_study_response::Event::Summary(s)) => {
                return (record.name.trim_start_matches("studies/").to_string(), s.wall_seconds);
            }
            Some(v1::watch_study_response::Event::Error(e)) => panic!("the study failed: {e:?}"),
            _ => {}
        }
    }
    panic!("the watch ended without a summary")
}

/// A live page: opens the events of study `id` and reads them to their end;
/// the number of window events it got.
async fn page(addr: SocketAddr, cookie: String, id: String) -> usize {
    let mut stream = TcpStream::connect(addr).await.expect("the dashboard answers");
    let path = format!("/api/studies/{id}/events?metric=e_x&every=1&from=0");
    let request =
        format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nCookie: {cookie}\r\nAccept: text/event-stream\r\n\r\n");
    stream.write_all(request.as_bytes()).await.expect("the request is sent");
    let (mut windows, mut tail) = (0, Vec::new());
    let mut buffer = vec![0u8; 1 << 16];
    loop {
        let n = stream.read(&mut buffer).await.expect("the stream is read");
        if n == 0 {
            return windows;
        }
        tail.extend_from_slice(&buffer[..n]);
        let text = String::from_utf8_lossy(&tail).into_owned();
        windows += text.matches("event: window\n").count();
        if text.contains("event: end\n") {
            return windows;
        }
        // What follows the last whole event name may hold the start of the next.
        let counted = text.rfind("event: window\n").map_or(0, |at| at + "event: window\n".len());
        let keep = counted.max(text.len().saturating_sub(16));
        tail = text.as_bytes()[keep..].to_vec();
    }
}

async fn socket_client(socket: &Path) -> StudiesClient<Channel> {
    let socket = socket.to_owned();
    let channel = Endpoint::from_static("http://localhost")
        .connect_with_connector(tower::service_fn(move |_| {
            let socket = socket.clone();
            async move {
                Ok::<_, std::io::Error>(hyper_util::rt::TokioIo::new(tokio::net::UnixStream::connect(socket).await?))
            }
        }))
        .await
        .expect("the server answers");
    StudiesClient::new(channel).max_decoding_message_size(64 << 20)
}

fn study(text: &str) -> rmuq::Study {
    rmuq::Study::from_toml(text).expect("the benchmark's study parses")
}

async fn load_times(client: &mut StudiesClient<Channel>, addr: SocketAddr, cookie: &str, quick: bool, runs: usize) {
    // 10^4 steps (t_end / dt = 10^4), the three series of the compare model.
    let (t_end, samples) = if quick { (5.0, 4) } else { (50.0, 20) };
    let big = study(&format!(
        "samples = {samples}\nseed = 3\n[task]\nt_end = {t_end}\ndt = 0.005\nduration = 3.0\n[uncertainty]\n\
         model = \"compare\"\n[uncertainty.calibration]\nsamples = {samples}\n"
    ));
    let (id, _) = run(client, &big).await;
    let detail = format!("/api/studies/{id}");
    let stats = format!("/api/studies/{id}/stats?metric=e_x&points=2000");
    let full = format!("/api/studies/{id}/stats?metric=e_x&points=20000");
    let csv = format!("/api/studies/{id}/stats.csv");
    let steps = (t_end / 0.005) as u64 + 1;
    println!("| {steps}-step compare study, 3 series | bytes | median (ms) |");
    println!("|---|---|---|");
    for (what, paths) in [
        ("page data: record + one metric at 2,000 points", vec![detail.clone(), stats.clone()]),
        ("one metric at full resolution (every step)", vec![full]),
        ("stats.csv download (every metric)", vec![csv]),
    ] {
        let mut times = Vec::new();
        let mut bytes = 0;
        for _ in 0..=runs {
            let started = Instant::now();
            bytes = 0;
            for path in &paths {
                bytes += fetch(addr, cookie, path).await.len();
            }
            times.push(started.elapsed().as_secs_f64());
        }
        times.remove(0);
        println!("| {what} | {bytes} | {:.1} |", median(times) * 1e3);
    }
    println!();
}

/// Creates `study` with `pages` live pages open on it from before it
/// starts, and waits for its end; its summary's engine wall time.
async fn run_watched(
    client: &mut StudiesClient<Channel>,
    addr: SocketAddr,
    cookie: &str,
    study: &rmuq::Study,
    pages: usize,
) -> (f64, usize) {
    let request = v1::CreateStudyRequest { study: Some(v1::Study::from(study)), ..Default::default() };
    let record = client.create_study(request).await.expect("the server takes the study").into_inner();
    let id = record.name.trim_start_matches("studies/").to_string();
    // A page of a study that has not started yet waits for its windows.
    let readers: Vec<_> = (0..pages).map(|_| tokio::spawn(page(addr, cookie.to_string(), id.clone()))).collect();
    let mut events = 0;
    for reader in readers {
        events += reader.await.expect("a page reads to the end");
    }
    // Both arms wait the same way: by asking for the record.
    loop {
        let name = record.name.clone();
        let found = client.get_study(v1::GetStudyRequest { name }).await.expect("the study").into_inner();
        match found.summary {
            Some(summary) => return (summary.wall_seconds, events),
            None => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    }
}

async fn slowdown(client: &mut StudiesClient<Channel>, addr: SocketAddr, cookie: &str, quick: bool, runs: usize) {
    // RMUQ_BENCH_PAGES=0 measures the two arms' spread with no page at all.
    let pages = std::env::var("RMUQ_BENCH_PAGES").ok().and_then(|v| v.parse().ok()).unwrap_or(50);
    let samples = if quick { 20 } else { 2000 };
    let text = format!(
        "samples = {samples}\nseed = 1\nwindow_steps = 10\n[uncertainty]\nmodel = \"compare\"\n\
         [uncertainty.calibration]\nsamples = {samples}\n"
    );
    let watched = study(&text);
    run(client, &watched).await;
    let (mut alone, mut watched_by) = (Vec::new(), Vec::new());
    let mut events = 0;
    // The arms alternate in order (AB, BA, ...), so that a drift of the
    // machine falls on both.
    for k in 0..runs {
        for arm in if k % 2 == 0 { [0, 1] } else { [1, 0] } {
            if arm == 0 {
                alone.push(run_watched(client, addr, cookie, &watched, 0).await.0);
            } else {
                let (wall, seen) = run_watched(client, addr, cookie, &watched, pages).await;
                watched_by.push(wall);
                events = seen;
            }
        }
    }
    let (a, b) = (median(alone), median(watched_by));
    println!("| paper study, {samples} samples, windows of 10 steps | engine wall (s) |");
    println!("|---|---|");
    println!("| no page open | {a:.3} |");
    println!(
        "| {pages} live pages ({} window events each) | {b:.3} ({:+.1} %) |",
        events / pages.max(1),
        (b / a - 1.0) * 100.0
    );
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let runs = if quick { 1 } else { 5 };
    let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
    let dir = tempfile::tempdir().expect("a temporary directory");
    let socket = dir.path().join("bench.sock");
    let mut config = Config {
        socket: Some(socket.clone()),
        listen: None,
        http: Some("127.0.0.1:0".parse().expect("an address")),
        db: dir.path().join("bench.db"),
        threads: 2,
        ..Config::default()
    };
    // 50 pages of one owner open at once: no rate limit in the way.
    config.transport.requests_per_second_per_owner = 0.0;
    runtime.block_on(async {
        let server = rmuq_server::start(config).await.expect("the server starts");
        let addr = server.dashboard_addr().expect("the dashboard is served");
        let mut client = socket_client(&socket).await;
        let cookie = session(&mut client, addr).await;
        println!("medians of {runs} runs after a warm-up, 2 engine threads\n");
        load_times(&mut client, addr, &cookie, quick, runs).await;
        slowdown(&mut client, addr, &cookie, quick, runs).await;
        server.shutdown().await;
    });
    drop(dir);
    std::thread::sleep(Duration::from_millis(10));
}
