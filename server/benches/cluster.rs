//! The shared-database benchmark: `cargo bench -p rmuq-server --bench cluster [-- quick] [split]`
//! (`split`: only the split study).
//!
//! Figures for BENCHMARKS.md ("Several servers on one PostgreSQL"), with a
//! throwaway PostgreSQL cluster started from the system's binaries as the
//! tests start theirs:
//! - the paper study created on one server and watched to its summary, on
//!   SQLite and on PostgreSQL (medians of several runs after a warm-up): the
//!   cost of the shared store;
//! - a batch of 200 small studies (the paper's task and model, 100 samples)
//!   created at once through one server, run by one server with both cores
//!   and by three servers of one engine thread each on one database;
//! - one random-matrix study of 10⁵ samples (201 steps), whole on one
//!   server, and split in shards of 1,000 samples over 1, 2 and 3 servers.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rmuq_proto::StudiesClient;
use rmuq_proto::v1::{self, watch_study_response::Event};
use rmuq_server::{Config, ServerHandle};
use tonic::transport::{Channel, Endpoint};

#[allow(dead_code)]
#[path = "../tests/server/postgres.rs"]
mod postgres;

/// A server's engine threads and studies at once.
type Shape = (usize, usize);

const PAPER: &str = include_str!("../../examples/paper.toml");

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn paper(samples: u64) -> rmuq::Study {
    let mut study = rmuq::Study::from_toml(PAPER).expect("examples/paper.toml parses");
    study.samples = Some(samples);
    study.uncertainty.calibration.samples = Some(samples);
    study
}

async fn server(dir: &Path, name: &str, db: PathBuf, threads: usize, max_running: usize) -> ServerHandle {
    let config = Config {
        socket: Some(dir.join(format!("{name}.sock"))),
        listen: None,
        db,
        threads,
        max_running,
        server_name: Some(name.into()),
        ..Config::default()
    };
    rmuq_server::start(config).await.expect("the server starts")
}

async fn client(socket: &Path) -> StudiesClient<Channel> {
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

async fn create(client: &mut StudiesClient<Channel>, study: &rmuq::Study) -> String {
    let request = v1::CreateStudyRequest { study: Some(v1::Study::from(study)), ..Default::default() };
    client.create_study(request).await.expect("the server takes the study").into_inner().name
}

/// Watches `name` to its end; the study's sample-steps.
async fn finish(client: &mut StudiesClient<Channel>, name: String) -> u64 {
    let mut stream = client.watch_study(v1::WatchStudyRequest { name, from_step: 0 }).await.unwrap().into_inner();
    while let Some(message) = stream.message().await.expect("the stream stays up") {
        match message.event {
            Some(Event::Summary(summary)) => return summary.sample_steps,
            Some(Event::Error(error)) => panic!("the study failed: {}", error.message),
            _ => {}
        }
    }
    panic!("the stream ended without a summary")
}

/// Wall seconds of one study created and watched to its summary.
async fn one(client: &mut StudiesClient<Channel>, study: &rmuq::Study) -> f64 {
    let started = Instant::now();
    let name = create(client, study).await;
    finish(client, name).await;
    started.elapsed().as_secs_f64()
}

/// Wall seconds and sample-steps of `count` studies created at once and watched to their ends.
async fn batch(client: &mut StudiesClient<Channel>, study: &rmuq::Study, count: usize) -> (f64, u64) {
    let started = Instant::now();
    let mut names = Vec::with_capacity(count);
    for _ in 0..count {
        names.push(create(client, study).await);
    }
    let mut sample_steps = 0;
    for name in names {
        sample_steps += finish(client, name).await;
    }
    (started.elapsed().as_secs_f64(), sample_steps)
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let only_split = std::env::args().any(|a| a == "split");
    let (runs, paper_samples, studies, small_samples) = if quick { (1, 10, 6, 10) } else { (5, 500, 200, 100) };
    let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
    let dir = tempfile::tempdir().expect("a temporary directory");
    let cluster = postgres::Cluster::start();
    let pg = PathBuf::from(&cluster.url);
    runtime.block_on(async {
        if !only_split {
            shared_store(dir.path(), &pg, runs, paper_samples, studies, small_samples).await;
        }
        split(dir.path(), &pg, quick).await;
    });
    drop(cluster);
}

/// The paper study on SQLite and PostgreSQL, and the batch of small studies.
async fn shared_store(dir: &Path, pg: &Path, runs: usize, paper_samples: u64, studies: usize, small_samples: u64) {
    let pg = pg.to_path_buf();
    println!("medians of {runs} runs after a warm-up; one server with 2 engine threads\n");
    println!("| paper study ({paper_samples} samples) | SQLite (s) | PostgreSQL (s) | PostgreSQL against SQLite |");
    println!("|---|---|---|---|");
    let study = paper(paper_samples);
    let mut seconds = Vec::new();
    for (name, db) in [("sqlite", dir.join("bench.db")), ("postgres", pg.clone())] {
        let handle = server(dir, name, db, 2, 1).await;
        let mut client = client(handle.socket().unwrap()).await;
        one(&mut client, &study).await;
        let mut times = Vec::new();
        for _ in 0..runs {
            times.push(one(&mut client, &study).await);
        }
        seconds.push(median(times));
        handle.shutdown().await;
    }
    let (sqlite, postgres) = (seconds[0], seconds[1]);
    println!(
        "| created and watched to its summary | {sqlite:.3} | {postgres:.3} | {:+.1} % |\n",
        (postgres / sqlite - 1.0) * 100.0
    );

    let small = paper(small_samples);
    println!(
        "| {studies} studies of {small_samples} samples, created at once | wall (s) | studies/s | sample-steps/s |"
    );
    println!("|---|---|---|---|");
    let shapes: [(&str, PathBuf, &[Shape]); 3] = [
        ("one server on SQLite, 2 threads, 2 at once", dir.join("batch.db"), &[(2, 2)]),
        ("one server on PostgreSQL, 2 threads, 2 at once", pg.clone(), &[(2, 2)]),
        ("three servers on PostgreSQL, 1 thread each", pg.clone(), &[(1, 1), (1, 1), (1, 1)]),
    ];
    for (label, db, servers) in shapes {
        let mut handles = Vec::new();
        for (k, &(threads, max_running)) in servers.iter().enumerate() {
            handles.push(server(dir, &format!("s{k}"), db.clone(), threads, max_running).await);
        }
        let mut client = client(handles[0].socket().unwrap()).await;
        let (wall, sample_steps) = batch(&mut client, &small, studies).await;
        println!("| {label} | {wall:.2} | {:.2} | {:.3e} |", studies as f64 / wall, sample_steps as f64 / wall);
        for handle in handles {
            handle.shutdown().await;
        }
    }
}

/// One random-matrix study, whole and split over 1, 2 and 3 servers.
async fn split(dir: &Path, pg: &Path, quick: bool) {
    let (samples, shard) = if quick { (2_000, 500) } else { (100_000, 1_000) };
    println!("\n| one random-matrix study of {samples} samples, 201 steps | wall (s) | sample-steps/s |");
    println!("|---|---|---|");
    let shapes: [(&str, u64, &[Shape]); 4] = [
        ("whole, one server, 2 threads", samples, &[(2, 1)]),
        ("split in shards of {shard}, one server, 2 threads", shard, &[(2, 1)]),
        ("split, two servers, 1 thread each", shard, &[(1, 1), (1, 1)]),
        ("split, three servers, 1 thread each", shard, &[(1, 1), (1, 1), (1, 1)]),
    ];
    for (label, shard_samples, servers) in shapes {
        let mut handles = Vec::new();
        for (k, &(threads, max_running)) in servers.iter().enumerate() {
            handles.push(server(dir, &format!("r{k}"), pg.to_path_buf(), threads, max_running).await);
        }
        let mut client = client(handles[0].socket().unwrap()).await;
        let study = random_matrix(samples, shard_samples);
        let started = Instant::now();
        let name = create(&mut client, &study).await;
        let sample_steps = finish(&mut client, name).await;
        let wall = started.elapsed().as_secs_f64();
        let label = label.replace("{shard}", &shard.to_string());
        println!("| {label} | {wall:.2} | {:.3e} |", sample_steps as f64 / wall);
        for handle in handles {
            handle.shutdown().await;
        }
    }
}

/// The paper's task under the random-matrix model with constant
/// dispersions, 1 s (201 steps), in shards of `shard_samples`.
fn random_matrix(samples: u64, shard_samples: u64) -> rmuq::Study {
    let text = format!(
        "samples = {samples}\nshard_samples = {shard_samples}\nseed = 9\nwindow_steps = 20\n[task]\nt_end = 1.0\n\
         [uncertainty]\nmodel = \"random_matrix\"\n[uncertainty.random_matrix]\nsigma_m = 0.1\nsigma_c = 0.2\nsigma_e = 0.05\n"
    );
    rmuq::Study::from_toml(&text).expect("the benchmark's study parses")
}
