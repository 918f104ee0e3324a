//! Server processes sharing one queue: a batch spread over three, a server
//! killed, cut off from the database, restarted, or losing it for a while.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use rmuq_proto::v1::{self, State};
use tonic::Code;

use super::{Three, holding, one_thread_server_on, through_an_outage};
use crate::postgres::Cluster;
use crate::support::*;

/// The servers that ran (or run) each study, from the database.
async fn holders(cluster: &Cluster) -> Vec<(i64, Option<String>)> {
    let pool = sqlx::PgPool::connect(&cluster.url).await.unwrap();
    let rows = sqlx::query_as("SELECT id, holder FROM studies ORDER BY id").fetch_all(&pool).await.unwrap();
    pool.close().await;
    rows
}

/// A study of about a second on one thread (600 samples): long enough that a batch
/// spreads over servers that look for work every half second, even when a
/// server's first look comes late on a busy machine.
fn medium(seed: u64) -> String {
    format!(
        "name = \"medium\"\nsamples = 600\nseed = {seed}\nwindow_steps = 25\n[task]\nt_end = 2.0\n\
         [uncertainty]\nmodel = \"compare\"\n[uncertainty.calibration]\nsamples = 30\n"
    )
}

#[tokio::test]
async fn three_servers_share_a_batch_and_follow_and_cancel_each_other_s_studies() {
    let _turn = heavy().await;
    let cluster = Cluster::start();
    let three = Three::start(&cluster).await;
    let mut first = three.client(0).await;
    let mut names = Vec::new();
    for seed in 0..6 {
        names.push(create(&mut first, "ann", &medium(seed)).await.name);
    }
    // Watched on another server than the one that took it: every step once,
    // in order, the engine's bytes.
    let mut third = three.client(2).await;
    for (seed, name) in names.iter().enumerate() {
        let watched = watch(&mut third, name, 0).await;
        assert!(watched.summary.is_some(), "{name}: {:?} {:?}", watched.status, watched.error);
        assert_eq!(csv(&watched.windows), csv(&direct(&medium(seed as u64)).0), "{name}");
    }
    let ran_by: std::collections::BTreeSet<String> =
        holders(&cluster).await.into_iter().filter_map(|(_, holder)| holder).collect();
    assert_eq!(ran_by.into_iter().collect::<Vec<_>>(), ["s0", "s1", "s2"], "a batch sent to s0 ran on all three");

    // A cancel on one server of a study that another runs.
    let name = create(&mut first, "ann", &long(3)).await.name;
    wait_for(&mut first, &name, State::Running).await;
    let holder = holding(&cluster, &name).await.0.unwrap();
    let elsewhere = (0..3).find(|k| format!("s{k}") != holder).unwrap();
    let mut other = three.client(elsewhere).await;
    let cancel = v1::CancelStudyRequest { name: name.clone() };
    let cancelled = other.cancel_study(from("ann", cancel)).await.unwrap().into_inner();
    assert_eq!(cancelled.state, State::Cancelled as i32, "answered once {holder} stored it cancelled");
    let again = other.cancel_study(from("ann", v1::CancelStudyRequest { name })).await.unwrap_err();
    assert_eq!(again.code(), Code::FailedPrecondition);
}

#[tokio::test]
async fn a_server_killed_mid_study_hands_it_to_another_and_the_bytes_are_a_single_run_s() {
    let _turn = heavy().await;
    let cluster = Cluster::start();
    let mut three = Three::start(&cluster).await;
    let study = long(11);
    let mut first = three.client(0).await;
    let name = create(&mut first, "ann", &study).await.name;
    wait_for(&mut first, &name, State::Running).await;
    let holder = holding(&cluster, &name).await.0.unwrap();
    let victim: usize = holder.trim_start_matches('s').parse().unwrap();
    let watcher = (victim + 1) % 3;
    // Follow it from a server that does not run it, through the kill.
    let mut client = three.client(watcher).await;
    let request = v1::WatchStudyRequest { name: name.clone(), from_step: 0 };
    let mut stream = client.watch_study(from("ann", request)).await.unwrap().into_inner();
    let mut watched = Watched::default();
    while steps(&watched.windows).len() < 100 {
        record(&mut watched, stream.message().await.unwrap().expect("still running").event.unwrap());
    }
    three.servers[victim] = None; // SIGKILL, mid-study
    let read = async {
        while let Some(message) = stream.message().await.unwrap() {
            record(&mut watched, message.event.unwrap());
        }
    };
    tokio::time::timeout(Duration::from_secs(120), read).await.expect("another server finishes the study");
    assert!(watched.summary.is_some(), "{:?}", watched.error);
    let engine = direct(&study);
    assert_eq!(steps(&watched.windows), steps(&engine.0), "one watch, every step once, in order, unchanged");
    assert_eq!(csv(&watched.windows), csv(&engine.0), "byte for byte a single run's statistics");
    let done = get(&mut client, &name).await;
    assert_eq!((done.state, done.attempts), (State::Succeeded as i32, 2));
    let rerun_by = holding(&cluster, &name).await.0.unwrap();
    assert_ne!(rerun_by, holder, "taken over by a live server");
}

#[tokio::test]
async fn a_server_whose_postgresql_goes_away_reconnects_and_reruns_to_the_same_bytes() {
    let _turn = heavy().await;
    let cluster = Cluster::start();
    let server = one_thread_server_on(&cluster).await;
    let mut client = server.client().await;
    let study = long(5);
    let name = create(&mut client, "ann", &study).await.name;
    while get(&mut client, &name).await.steps_done < 100 {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // Down for longer than the lease: the run fails on it, and the study
    // goes back to the queue once the database is back.
    let (_cluster, done) = through_an_outage(cluster, &mut client, &name).await;
    assert_eq!(done.attempts, 2, "the run that met the outage was given back and run again, once");
    let watched = watch(&mut client, &name, 0).await;
    assert_eq!(csv(&watched.windows), csv(&direct(&study).0), "the engine's bytes, across the restart");
    server.handle.shutdown().await;
}

/// A relay between a server and PostgreSQL's Unix socket that can be cut:
/// the network between one server and the database, partitioned at will.
struct Relay {
    dir: tempfile::TempDir,
    cut: Arc<std::sync::atomic::AtomicBool>,
    links: Arc<std::sync::Mutex<Vec<tokio::task::JoinHandle<()>>>>,
    accept: tokio::task::JoinHandle<()>,
}

impl Relay {
    /// Relays to the cluster's socket (the URL's `host=` directory, default port).
    fn start(cluster: &Cluster) -> Relay {
        let target = PathBuf::from(cluster.url.split("host=").nth(1).unwrap()).join(".s.PGSQL.5432");
        let dir = tempfile::tempdir().unwrap();
        let listener = tokio::net::UnixListener::bind(dir.path().join(".s.PGSQL.5432")).unwrap();
        let cut = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let links = Arc::new(std::sync::Mutex::new(Vec::new()));
        let (cut_, links_) = (cut.clone(), links.clone());
        let accept = tokio::spawn(async move {
            while let Ok((mut near, _)) = listener.accept().await {
                if cut_.load(std::sync::atomic::Ordering::SeqCst) {
                    continue; // refused: dropped at once
                }
                let target = target.clone();
                links_.lock().unwrap().push(tokio::spawn(async move {
                    if let Ok(mut far) = tokio::net::UnixStream::connect(target).await {
                        let _ = tokio::io::copy_bidirectional(&mut near, &mut far).await;
                    }
                }));
            }
        });
        Relay { dir, cut, links, accept }
    }

    fn url(&self) -> String {
        format!("postgres://rmuq@localhost/rmuq?host={}", self.dir.path().display())
    }

    /// Cuts every connection through the relay and refuses new ones.
    fn partition(&self) {
        self.cut.store(true, std::sync::atomic::Ordering::SeqCst);
        for link in self.links.lock().unwrap().drain(..) {
            link.abort();
        }
    }

    fn heal(&self) {
        self.cut.store(false, std::sync::atomic::Ordering::SeqCst);
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.accept.abort();
        self.partition();
    }
}

#[tokio::test]
async fn a_partitioned_server_loses_its_study_to_another_and_its_late_writes_are_refused() {
    let _turn = heavy().await;
    let cluster = Cluster::start();
    let relay = Relay::start(&cluster);
    let configure = |name: &str, db: String| {
        let name = name.to_string();
        move |c: &mut rmuq_server::Config| {
            c.db = PathBuf::from(db);
            c.threads = 1;
            c.lease = Duration::from_secs(1);
            c.server_name = Some(name);
        }
    };
    let a = TestServer::start(configure("a", relay.url())).await;
    let mut client = a.client().await;
    let study = long(9);
    let name = create(&mut client, "ann", &study).await.name;
    wait_for(&mut client, &name, State::Running).await;
    assert_eq!(holding(&cluster, &name).await, (Some("a".into()), 1));
    // b starts once a holds the study, so that a is sure to be its first holder.
    let b = TestServer::start(configure("b", cluster.url.clone())).await;
    let mut other = b.client().await;
    while get(&mut other, &name).await.steps_done < 100 {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    relay.partition();
    // a's lease runs out; b takes the study over and reruns it.
    for _ in 0..200 {
        if holding(&cluster, &name).await == (Some("b".into()), 2) {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(holding(&cluster, &name).await, (Some("b".into()), 2), "taken over once a's lease ran out");
    // a comes back and gives the study it lost back to the queue: refused,
    // since b holds it. Had it been taken, the study would be claimed again.
    relay.heal();
    let watched = watch(&mut other, &name, 0).await;
    assert!(watched.summary.is_some(), "{:?}", watched.error);
    assert_eq!(csv(&watched.windows), csv(&direct(&study).0), "the bytes of a single run");
    assert_eq!(holding(&cluster, &name).await, (Some("b".into()), 2), "run by b alone after the takeover");
    a.handle.shutdown().await;
    b.handle.shutdown().await;
}

#[tokio::test]
async fn a_named_server_restarted_after_a_kill_takes_its_study_back_without_waiting_for_the_lease() {
    let _turn = heavy().await;
    let cluster = Cluster::start();
    let dir = tempfile::tempdir().unwrap();
    let (db, socket) = (PathBuf::from(&cluster.url), dir.path().join("s0.sock"));
    // A lease far longer than the study: only the name can explain a quick rerun.
    let args = ["--server-name", "s0", "--lease-seconds", "600"];
    let first = ServerProcess::start_with(&db, &socket, &args).await;
    let mut client = connect(&first.url).await;
    let study = long(13);
    let name = create(&mut client, "ann", &study).await.name;
    while get(&mut client, &name).await.steps_done < 100 {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    drop(first); // SIGKILL: its lease has ten minutes to run
    let again = ServerProcess::start_with(&db, &socket, &args).await;
    let mut client = connect(&again.url).await;
    let watched = watch(&mut client, &name, 0).await;
    assert!(watched.summary.is_some(), "{:?} {:?}", watched.status, watched.error);
    assert_eq!(csv(&watched.windows), csv(&direct(&study).0));
    assert_eq!(get(&mut client, &name).await.attempts, 2);
}
