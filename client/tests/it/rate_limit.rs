//! Many clients of one owner at once against the server's rate limit:
//! every run waits its turn and succeeds with the same bytes, and the
//! server's own count of admitted requests stays within the limit.
//!
//! The limit is the default rate with a burst of 50 instead of 200: on a
//! loaded machine 200 processes start over seconds, and their 400 requests
//! must surely pass the burst for the test to show anything.

use std::process::{Child, Output, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rmuq_client::client::{Client, Options};
use rmuq_client::rate_limit::Notice;
use rmuq_server::transport::Transport;

use crate::common::server::TestServer;
use crate::common::{rmuq, stderr, study};

/// Clients started at once; each run sends at least two requests (its
/// create and its watch).
const CLIENTS: usize = 200;

/// The server's settings: the default rate per owner, a burst of 50, and
/// four studies at a time so that the 200 tiny runs end in seconds.
fn limited_server() -> TestServer {
    TestServer::configured(|config| {
        config.transport = limit();
        config.max_running = 4;
    })
}

fn limit() -> Transport {
    Transport { request_burst_per_owner: 50.0, ..Transport::default() }
}

/// A study that runs in milliseconds: ten steps of four samples.
const BURST_STUDY: &str = r#"
name = "burst"
samples = 4
seed = 7
window_steps = 5

[task]
t_end = 0.05
dt = 0.005

[uncertainty]
model = "random_matrix"
"#;

/// No run of the test waits longer than this.
const BOUND: Duration = Duration::from_secs(120);

const ADMITTED: &str = "rmuq_requests_total{outcome=\"admitted\"}";
const REFUSED: &str = "rmuq_requests_total{outcome=\"rate_limited\"}";

/// The server's admitted requests over time, read from its `/metrics`
/// while the clients run: `(sent, answered, admitted)` per scrape.
struct Scrapes(Vec<(Instant, Instant, f64)>);

impl Scrapes {
    fn take(&mut self, server: &TestServer) {
        let sent = Instant::now();
        let admitted = server.counter(ADMITTED);
        self.0.push((sent, Instant::now(), admitted));
    }

    /// Between any two scrapes, no more requests were admitted than the
    /// bucket allows over the longest time that can have passed between
    /// the two reads: the burst and the rate times that time.
    fn assert_within(&self, limit: &Transport) {
        for (i, &(sent, _, before)) in self.0.iter().enumerate() {
            for &(_, answered, after) in &self.0[i + 1..] {
                let seconds = answered.duration_since(sent).as_secs_f64();
                let most = limit.request_burst_per_owner + limit.requests_per_second_per_owner * seconds;
                assert!(after - before <= most + 1.0, "{} requests admitted in {seconds:.2} s", after - before);
            }
        }
    }
}

/// Waits for `children` while scraping the server, killing them all past [`BOUND`].
fn wait_all(server: &TestServer, mut children: Vec<Child>, scrapes: &mut Scrapes) -> Vec<Output> {
    let started = Instant::now();
    while children.iter_mut().any(|c| c.try_wait().unwrap().is_none()) {
        if started.elapsed() > BOUND {
            for child in &mut children {
                let _ = child.kill();
            }
            panic!("{CLIENTS} runs did not end within {BOUND:?}");
        }
        scrapes.take(server);
        std::thread::sleep(Duration::from_millis(200));
    }
    scrapes.take(server);
    // Each wrote a few lines, which the pipes held.
    children.into_iter().map(|c| c.wait_with_output().unwrap()).collect()
}

#[test]
fn two_hundred_cli_runs_at_once_all_succeed_within_the_rate_limit() {
    let server = limited_server();
    let path = study(server.dir.path(), "burst.toml", BURST_STUDY);
    let children: Vec<Child> = (0..CLIENTS)
        .map(|i| {
            let out = server.dir.path().join(format!("out{i}"));
            rmuq()
                .args(["--server", &server.tcp, "run", path.to_str().unwrap(), "--out", out.to_str().unwrap()])
                .arg("--no-figures")
                .env("RMUQ_TOKEN", &server.token)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let mut scrapes = Scrapes(Vec::new());
    let outputs = wait_all(&server, children, &mut scrapes);
    let failed: Vec<String> = outputs.iter().filter(|o| !o.status.success()).map(stderr).collect();
    assert!(failed.is_empty(), "{} of {CLIENTS} runs failed; the first:\n{}", failed.len(), failed[0]);
    let waited = outputs.iter().filter(|o| stderr(o).contains("(RATE_LIMITED): waiting")).count();
    assert!(waited > 0, "no run said it waited: the limit was never reached, and the test shows nothing");
    let first = std::fs::read(server.dir.path().join("out0/stats.csv")).unwrap();
    for i in 1..CLIENTS {
        let csv = std::fs::read(server.dir.path().join(format!("out{i}/stats.csv"))).unwrap();
        assert!(csv == first, "run {i} wrote other statistics than run 0");
    }
    assert!(server.counter(REFUSED) > 0.0, "the server never refused a request");
    scrapes.assert_within(&limit());
}

#[test]
fn two_hundred_rust_clients_at_once_all_succeed_within_the_rate_limit() {
    let server = limited_server();
    let study = rmuq_client::study_file::parse("burst.toml", BURST_STUDY).unwrap();
    let waits = Arc::new(AtomicUsize::new(0));
    let told = waits.clone();
    let options = Options {
        on_wait: Notice::new(move |_| {
            told.fetch_add(1, Ordering::Relaxed);
        }),
        ..server.token_options()
    };
    let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let mut scrapes = Scrapes(Vec::new());
    let running = AtomicBool::new(true);
    let results = std::thread::scope(|scope| {
        let scraper = scope.spawn(|| {
            while running.load(Ordering::Relaxed) {
                scrapes.take(&server);
                std::thread::sleep(Duration::from_millis(200));
            }
            scrapes.take(&server);
        });
        let results = runtime.block_on(async {
            // Every client connects first (no request), then all run at once.
            let start = Arc::new(tokio::sync::Barrier::new(CLIENTS));
            let runs: Vec<_> = (0..CLIENTS)
                .map(|_| {
                    let (address, options, study) = (server.tcp.clone(), options.clone(), study.clone());
                    let start = start.clone();
                    tokio::spawn(async move {
                        let client = Client::connect(&address, options).await;
                        start.wait().await;
                        client?.run(&study).await
                    })
                })
                .collect();
            let all = async {
                let mut results = Vec::new();
                for run in runs {
                    results.push(run.await.unwrap());
                }
                results
            };
            tokio::time::timeout(BOUND, all).await.expect("the runs end within the bound")
        });
        running.store(false, Ordering::Relaxed);
        scraper.join().unwrap();
        results
    });
    let results: Vec<_> = results.into_iter().collect::<Result<_, _>>().expect("every run succeeds");
    assert!(waits.load(Ordering::Relaxed) > 0, "no client waited: the limit was never reached");
    assert!(server.counter(REFUSED) > 0.0, "the server never refused a request");
    for (i, result) in results.iter().enumerate() {
        assert_eq!(result.windows, results[0].windows, "run {i}");
        assert_eq!(result.summary.series, results[0].summary.series, "run {i}");
    }
    scrapes.assert_within(&limit());
}
