//! The service benchmark: `cargo bench -p rmuq-server --bench service [-- quick]`.
//!
//! Two figures for BENCHMARKS.md, medians of several runs:
//! - the paper's study run by the engine in-process against the same study
//!   created on a server (in this process, on a Unix socket) and watched
//!   to its summary: the service's overhead;
//! - for a 10^4-sample study, how long after the engine finished a window
//!   the watching client has it (the window's `computed_at` against the
//!   client's clock: the same machine, the same clock).

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use rmuq_proto::StudiesClient;
use rmuq_proto::v1::{self, watch_study_response::Event};
use rmuq_server::Config;
use tonic::transport::{Channel, Endpoint};

const PAPER: &str = include_str!("../../examples/paper.toml");

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn paper(quick: bool) -> rmuq::Study {
    let mut study = rmuq::Study::from_toml(PAPER).expect("examples/paper.toml parses");
    if quick {
        study.samples = Some(10);
        study.uncertainty.calibration.samples = Some(10);
    }
    study
}

/// Wall seconds of an in-process run on a pool of `threads`.
fn local(study: &rmuq::Study, threads: usize) -> f64 {
    let plan = rmuq::validate(study, &Default::default()).expect("the study is valid");
    let pool = rmuq::thread_pool(threads);
    let started = Instant::now();
    rmuq::run(&plan, &pool, &AtomicBool::new(false), &Default::default(), &mut |_| {}).expect("the study runs");
    started.elapsed().as_secs_f64()
}

fn now_seconds() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).expect("after 1970").as_secs_f64()
}

/// Creates `study` and watches it to its summary: wall seconds, and the
/// delay of every live window (receipt minus `computed_at`), seconds.
async fn through_server(client: &mut StudiesClient<Channel>, study: &rmuq::Study) -> (f64, Vec<f64>) {
    let started = Instant::now();
    let request = v1::CreateStudyRequest { study: Some(v1::Study::from(study)), ..Default::default() };
    let record = client.create_study(request).await.expect("the server takes the study").into_inner();
    let watch = v1::WatchStudyRequest { name: record.name, from_step: 0 };
    let mut stream = client.watch_study(watch).await.expect("the watch opens").into_inner();
    let mut delays = Vec::new();
    while let Some(message) = stream.message().await.expect("the stream stays up") {
        if let (Some(Event::Window(_)), Some(t)) = (&message.event, message.computed_at) {
            delays.push(now_seconds() - (t.seconds as f64 + t.nanos as f64 * 1e-9));
        }
        match message.event {
            Some(Event::Summary(_)) => break,
            Some(Event::Error(e)) => panic!("the study failed: {e:?}"),
            _ => {}
        }
    }
    (started.elapsed().as_secs_f64(), delays)
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let runs = if quick { 1 } else { 5 };
    let threads = 2;
    let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
    let dir = tempfile::tempdir().expect("a temporary directory");
    let socket = dir.path().join("bench.sock");
    let config = Config {
        socket: Some(socket.clone()),
        listen: None,
        db: dir.path().join("bench.db"),
        threads,
        ..Config::default()
    };
    runtime.block_on(async {
        let server = rmuq_server::start(config).await.expect("the server starts");
        // The local user's way in: the Unix socket, known by peer credentials.
        let channel = Endpoint::from_static("http://localhost")
            .connect_with_connector(tower::service_fn(move |_| {
                let socket = socket.clone();
                async move {
                    Ok::<_, std::io::Error>(hyper_util::rt::TokioIo::new(
                        tokio::net::UnixStream::connect(socket).await?,
                    ))
                }
            }))
            .await
            .expect("the server answers");
        let mut client = StudiesClient::new(channel).max_decoding_message_size(64 << 20);

        let study = paper(quick);
        println!("medians of {runs} runs after a warm-up, {threads} engine threads\n");
        println!("| paper study | in-process (s) | through the server (s) | overhead |");
        println!("|---|---|---|---|");
        local(&study, threads);
        through_server(&mut client, &study).await;
        let mut here = Vec::new();
        let mut there = Vec::new();
        for _ in 0..runs {
            here.push(local(&study, threads));
            there.push(through_server(&mut client, &study).await.0);
        }
        let (a, b) = (median(here), median(there));
        println!("| samples {} | {a:.3} | {b:.3} | {:+.1} % |\n", study.samples.unwrap_or(0), (b / a - 1.0) * 100.0);

        let samples = if quick { 100 } else { 10_000 };
        let text = format!(
            "samples = {samples}\nseed = 5\nwindow_steps = 10\n[task]\nt_end = 0.5\n[uncertainty]\n\
             model = \"random_matrix\"\n[uncertainty.random_matrix]\nsigma_m = 0.1\nsigma_c = 0.3\nsigma_e = 0.1\n"
        );
        let latency = rmuq::Study::from_toml(&text).expect("the latency study parses");
        let mut delays = Vec::new();
        for _ in 0..runs {
            delays.extend(through_server(&mut client, &latency).await.1);
        }
        let count = delays.len();
        delays.sort_by(f64::total_cmp);
        let p95 = delays[(count * 95 / 100).min(count - 1)];
        let worst = delays[count - 1];
        println!("| {samples}-sample windows (10 steps each) | live windows | median (ms) | p95 (ms) | max (ms) |");
        println!("|---|---|---|---|---|");
        println!(
            "| computed -> received by the watcher | {count} | {:.2} | {:.2} | {:.2} |",
            median(delays) * 1e3,
            p95 * 1e3,
            worst * 1e3
        );
        server.shutdown().await;
    });
    drop(dir);
    std::thread::sleep(Duration::from_millis(10));
}
