//! Several servers on one PostgreSQL: the database is the queue. Claims
//! keep the single server's order and limits across servers, a lease that
//! runs out hands the study to another server and fences the old holder,
//! and three real server processes share a batch, follow each other's
//! studies, cancel them, and rerun a killed one's study to the same bytes.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use rmuq_proto::v1::{self, State};
use rmuq_server::store::claims::{ClaimRequest, Renewal};
use rmuq_server::store::{Fence, Location, NewStudy, Outcome, Store, StoreError, StoredWindow, StudyId};
use tonic::Code;

use crate::postgres::Cluster;
use crate::support::*;

async fn open(cluster: &Cluster) -> Arc<dyn Store> {
    Location::Postgres(cluster.url.clone()).open().await.unwrap()
}

async fn queue(store: &Arc<dyn Store>, owner: &str, priority: i32) -> StudyId {
    let new = NewStudy {
        owner: owner.into(),
        priority,
        request_id: String::new(),
        spec: vec![1],
        total_steps: 10,
        sample_steps: 100,
        create_time: 1,
    };
    store.insert(new).await.unwrap().id
}

fn request(server: &str, lease: Duration, max_running_per_owner: usize) -> ClaimRequest {
    ClaimRequest { server: server.into(), lease, max_running_per_owner, time: 2 }
}

async fn claim(store: &Arc<dyn Store>, request: &ClaimRequest) -> Option<(StudyId, u32)> {
    let claimed = store.claims().unwrap().claim(request).await.unwrap()?;
    let row = claimed.row;
    assert_eq!(row.state, State::Running);
    assert_eq!(claimed.taken_over, row.attempts > 1, "in these tests a second attempt is always a takeover");
    Some((row.id, row.attempts))
}

#[tokio::test]
async fn claims_from_two_servers_keep_one_server_s_order_priority_then_turns_then_age() {
    let cluster = Cluster::start();
    let (a, b) = (open(&cluster).await, open(&cluster).await);
    let ann: Vec<StudyId> = [queue(&a, "ann", 0).await, queue(&a, "ann", 0).await, queue(&a, "ann", 0).await].into();
    let bob = queue(&b, "bob", 0).await;
    let cy = queue(&b, "cy", 5).await;
    let lease = Duration::from_secs(60);
    let mut order = Vec::new();
    for k in 0.. {
        let (store, server) = if k % 2 == 0 { (&a, "a") } else { (&b, "b") };
        let Some((id, attempt)) = claim(store, &request(server, lease, 0)).await else { break };
        assert_eq!(attempt, 1);
        order.push(id);
    }
    // As crate::scheduler orders one server's queue: cy's urgent study, then
    // the owners in turn, each oldest first.
    assert_eq!(order, vec![cy, ann[0], bob, ann[1], ann[2]]);
    a.close().await.unwrap();
    b.close().await.unwrap();
}

#[tokio::test]
async fn a_per_owner_running_limit_holds_across_servers() {
    let cluster = Cluster::start();
    let (a, b) = (open(&cluster).await, open(&cluster).await);
    let ann = [queue(&a, "ann", 0).await, queue(&a, "ann", 0).await];
    let bob = queue(&a, "bob", 0).await;
    let lease = Duration::from_secs(60);
    assert_eq!(claim(&a, &request("a", lease, 1)).await, Some((ann[0], 1)));
    assert_eq!(claim(&b, &request("b", lease, 1)).await, Some((bob, 1)), "ann is at her limit on server a");
    assert_eq!(claim(&b, &request("b", lease, 1)).await, None, "ann's second study waits");
    assert_eq!(b.claims().unwrap().queued_by("ann").await.unwrap(), (1, 100));
    a.finish(ann[0], Fence::Attempt(1), Outcome::Succeeded(vec![]), 3).await.unwrap();
    assert_eq!(claim(&b, &request("b", lease, 1)).await, Some((ann[1], 1)));
    assert_eq!(b.claims().unwrap().queued_by("ann").await.unwrap(), (0, 0));
    a.close().await.unwrap();
    b.close().await.unwrap();
}

#[tokio::test]
async fn a_check_point_is_recorded_by_the_holder_alone_and_read_by_every_server() {
    let cluster = Cluster::start();
    let (a, b) = (open(&cluster).await, open(&cluster).await);
    let id = queue(&a, "ann", 0).await;
    let (sa, sb) = (a.parts().unwrap(), b.parts().unwrap());
    assert_eq!(sb.last_check(id).await.unwrap(), None, "nothing before the first check");
    let fenced = |r: Result<(), StoreError>| matches!(r, Err(StoreError::Fenced(f)) if f == id);
    assert!(fenced(sa.put_check(id, Fence::Attempt(1), vec![1]).await), "no run holds the study yet");
    assert_eq!(claim(&a, &request("a", Duration::from_secs(60), 0)).await, Some((id, 1)));
    sa.put_check(id, Fence::Attempt(1), vec![1]).await.unwrap();
    sa.put_check(id, Fence::Attempt(1), vec![2]).await.unwrap();
    assert_eq!(sb.last_check(id).await.unwrap(), Some(vec![2]), "the other server reads the last one");
    assert!(fenced(sb.put_check(id, Fence::Attempt(2), vec![3]).await), "another attempt may not write");
    a.close().await.unwrap();
    b.close().await.unwrap();
}

#[tokio::test]
async fn a_lease_that_runs_out_hands_the_study_over_and_fences_the_old_holder() {
    let cluster = Cluster::start();
    let (a, b) = (open(&cluster).await, open(&cluster).await);
    let id = queue(&a, "ann", 0).await;
    let lease = Duration::from_millis(400);
    assert_eq!(claim(&a, &request("a", lease, 0)).await, Some((id, 1)));
    let window = |k: u64| StoredWindow { first_step: k, end_step: k + 1, body: vec![k as u8] };
    a.put_window(id, Fence::Attempt(1), window(0)).await.unwrap();
    for _ in 0..3 {
        // Renewed in time, the study stays a's however long it runs.
        tokio::time::sleep(lease / 2).await;
        let renewal = a.claims().unwrap().renew(id, 1, lease).await.unwrap();
        assert_eq!(renewal, Renewal { cancel_requested: false });
        assert_eq!(claim(&b, &request("b", lease, 0)).await, None);
    }
    // a stops renewing (it died, or lost the network): once the lease has
    // run out, b takes the study over as attempt 2.
    tokio::time::sleep(lease + Duration::from_millis(200)).await;
    assert_eq!(claim(&b, &request("b", lease, 0)).await, Some((id, 2)));
    let fenced = |r: Result<(), StoreError>| matches!(r, Err(StoreError::Fenced(f)) if f == id);
    assert!(matches!(a.claims().unwrap().renew(id, 1, lease).await, Err(StoreError::Fenced(_))));
    assert!(fenced(a.put_window(id, Fence::Attempt(1), window(1)).await), "a's late window is refused");
    assert!(fenced(a.finish(id, Fence::Attempt(1), Outcome::Succeeded(vec![]), 9).await), "so is its end");
    // A cancel asked anywhere reaches the holder with its next renewal.
    assert!(a.claims().unwrap().request_cancel(id).await.unwrap());
    let renewal = b.claims().unwrap().renew(id, 2, lease).await.unwrap();
    assert!(renewal.cancel_requested);
    b.finish(id, Fence::Attempt(2), Outcome::Cancelled(vec![]), 9).await.unwrap();
    let row = b.get(id).await.unwrap().unwrap();
    assert_eq!((row.state, row.attempts, row.steps_done), (State::Cancelled, 2, 1));
    assert!(!a.claims().unwrap().request_cancel(id).await.unwrap(), "a finished study is not running");
    a.close().await.unwrap();
    b.close().await.unwrap();
}

/// Three `rmuq-server` processes on one database, named s0, s1, s2.
struct Three {
    servers: Vec<Option<ServerProcess>>,
    _dir: tempfile::TempDir,
}

impl Three {
    async fn start(cluster: &Cluster) -> Three {
        let dir = tempfile::tempdir().unwrap();
        let db = PathBuf::from(&cluster.url);
        let mut servers = Vec::new();
        for k in 0..3 {
            let name = format!("s{k}");
            let socket = dir.path().join(format!("{name}.sock"));
            let args = ["--server-name", name.as_str(), "--lease-seconds", "1"];
            servers.push(Some(ServerProcess::start_with(&db, &socket, &args).await));
        }
        Three { servers, _dir: dir }
    }

    async fn client(&self, k: usize) -> Client {
        connect(&self.servers[k].as_ref().expect("that server is alive").url).await
    }
}

/// The servers that ran (or run) each study, from the database.
async fn holders(cluster: &Cluster) -> Vec<(i64, Option<String>)> {
    let pool = sqlx::PgPool::connect(&cluster.url).await.unwrap();
    let rows = sqlx::query_as("SELECT id, holder FROM studies ORDER BY id").fetch_all(&pool).await.unwrap();
    pool.close().await;
    rows
}

/// The server holding (or that last ran) the study `name`, and its attempts.
async fn holding(cluster: &Cluster, name: &str) -> (Option<String>, i64) {
    let pool = sqlx::PgPool::connect(&cluster.url).await.unwrap();
    let sql = "SELECT holder, attempts FROM studies WHERE id = $1";
    let row = sqlx::query_as(sql).bind(id_of(name)).fetch_one(&pool).await.unwrap();
    pool.close().await;
    row
}

fn id_of(name: &str) -> i64 {
    name.trim_start_matches("studies/").parse().unwrap()
}

/// A study of about a second on one thread: long enough that a batch
/// spreads over servers that look for work every half second.
fn medium(seed: u64) -> String {
    format!(
        "name = \"medium\"\nsamples = 60\nseed = {seed}\nwindow_steps = 25\n[task]\nt_end = 2.0\n\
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

/// The study `name`, asked until the server answers (it refuses with
/// UNAVAILABLE while its database is away).
async fn get_when_answered(client: &mut Client, name: &str) -> v1::StudyRecord {
    for _ in 0..400 {
        if let Ok(record) = client.get_study(v1::GetStudyRequest { name: name.into() }).await {
            return record.into_inner();
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("the server never answered for {name}");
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

/// One in-process server of one engine thread on `cluster`, with a 1 s lease.
async fn one_thread_server_on(cluster: &Cluster) -> TestServer {
    let db = PathBuf::from(&cluster.url);
    TestServer::start(|c| {
        c.db = db.clone();
        c.threads = 1;
        c.lease = Duration::from_secs(1);
    })
    .await
}

/// Stops the database for 2 s (longer than the tests' 1 s lease) and
/// returns it with the study `name`, once it has succeeded after that.
async fn through_an_outage(cluster: Cluster, client: &mut Client, name: &str) -> (Cluster, v1::StudyRecord) {
    // Off the runtime: the server runs on it, and meets the outage live.
    let outage = tokio::task::spawn_blocking(move || {
        cluster.outage(Duration::from_secs(2));
        cluster
    });
    let cluster = outage.await.unwrap();
    let mut done = get_when_answered(client, name).await;
    for _ in 0..2400 {
        if done.state == State::Succeeded as i32 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
        done = get_when_answered(client, name).await;
    }
    assert_eq!(done.state, State::Succeeded as i32, "{done:?}");
    (cluster, done)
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

#[tokio::test]
async fn a_part_s_lease_that_runs_out_hands_it_over_and_the_study_s_end_fences_every_part() {
    let cluster = Cluster::start();
    let (a, b) = (open(&cluster).await, open(&cluster).await);
    let id = queue(&a, "ann", 0).await;
    assert_eq!(claim(&a, &request("a", Duration::from_secs(60), 0)).await, Some((id, 1)));
    let (sa, sb) = (a.parts().unwrap(), b.parts().unwrap());
    // The nominal part, a parametric part and a random-matrix part.
    const ALL: [u32; 3] = [0, 1, 2];
    sa.split(id, &[(0, false), (1, false), (2, true)]).await.unwrap();
    sb.split(id, &[(0, false), (1, false), (2, true)]).await.unwrap(); // a second split (a new holder) changes nothing
    let lease = Duration::from_millis(400);
    let first = sa.claim_part("a", lease).await.unwrap().unwrap();
    assert_eq!((first.study, first.part, first.attempt, first.sigmas.as_deref()), (id, 0, 1, None));
    let second = sb.claim_part("b", lease).await.unwrap().unwrap();
    assert_eq!((second.part, second.attempt), (1, 1));
    assert!(sb.claim_part("b", lease).await.unwrap().is_none(), "the random-matrix part waits for part 0");
    sa.put_part_window(id, 0, 1, 0, vec![7]).await.unwrap();
    // a stops renewing: b takes part 0 over as attempt 2, and a is fenced.
    tokio::time::sleep(lease + Duration::from_millis(200)).await;
    sb.renew_part(id, 1, 1, Duration::from_secs(60)).await.unwrap();
    let again = sb.claim_part("b", lease).await.unwrap().unwrap();
    assert_eq!((again.part, again.attempt), (0, 2));
    let fenced = |r: Result<(), StoreError>| matches!(r, Err(StoreError::Fenced(f)) if f == id);
    assert!(fenced(sa.renew_part(id, 0, 1, lease).await));
    assert!(fenced(sa.put_part_window(id, 0, 1, 1, vec![8]).await), "a's late window is refused");
    assert!(fenced(sa.finish_part(id, 0, 1, Some(vec![1])).await), "so is its end");
    // The rerun's window 0 is the one already stored; its end hands part 2 its dispersions.
    sb.put_part_window(id, 0, 2, 0, vec![7]).await.unwrap();
    assert_eq!(sb.part_windows(id, 0, &ALL).await.unwrap(), vec![(0, vec![7])]);
    sb.finish_part(id, 0, 2, Some(vec![9, 9])).await.unwrap();
    let third = sb.claim_part("b", lease).await.unwrap().unwrap();
    assert_eq!((third.part, third.sigmas), (2, Some(vec![9, 9])));
    sb.put_part_window(id, 2, 1, 0, vec![5]).await.unwrap();
    assert_eq!(sa.part_windows_stored(id, 0, &ALL).await.unwrap(), 2);
    // The reads count and return only the parts asked for (a stage of a study run until precise).
    assert_eq!(sa.part_windows_stored(id, 0, &[1, 2]).await.unwrap(), 1);
    assert_eq!(sa.part_windows(id, 0, &[2]).await.unwrap(), vec![(2, vec![5])]);
    // A later stage's part joins the split and is claimed like the others.
    sa.split(id, &[(3, true)]).await.unwrap();
    let fourth = sa.claim_part("a", Duration::from_secs(60)).await.unwrap().unwrap();
    assert_eq!((fourth.part, fourth.sigmas), (3, Some(vec![9, 9])));
    // The study's end removes its parts: every part still running is fenced.
    a.finish(id, Fence::Attempt(1), Outcome::Cancelled(vec![]), 9).await.unwrap();
    assert!(fenced(sb.put_part_window(id, 1, 1, 0, vec![6]).await));
    assert!(fenced(sb.renew_part(id, 2, 1, lease).await));
    assert_eq!(sa.part_windows_stored(id, 0, &ALL).await.unwrap(), 0);
    assert!(sa.claim_part("a", lease).await.unwrap().is_none());
    a.close().await.unwrap();
    b.close().await.unwrap();
}

/// A study that servers sharing a database split: 240 samples in shards of
/// 20, so 25 parts (the nominal one and 12 per uncertain series).
fn split_study(seed: u64) -> String {
    format!(
        "name = \"split\"\nsamples = 240\nshard_samples = 20\nseed = {seed}\nwindow_steps = 40\n[task]\nt_end = 4.0\n\
         [uncertainty]\nmodel = \"compare\"\n[uncertainty.calibration]\nsamples = 40\n"
    )
}

/// The parts of study `id` that a server holds under a live lease: (part, holder, attempts).
async fn held_parts(cluster: &Cluster, id: i64) -> Vec<(i32, String, i64)> {
    let pool = sqlx::PgPool::connect(&cluster.url).await.unwrap();
    let sql = "SELECT part, holder, attempts FROM parts WHERE study_id = $1 AND NOT done \
               AND holder IS NOT NULL AND lease_until > clock_timestamp() ORDER BY part";
    let rows = sqlx::query_as(sql).bind(id).fetch_all(&pool).await.unwrap();
    pool.close().await;
    rows
}

async fn part_attempts(cluster: &Cluster, id: i64, part: i32) -> Option<i64> {
    let pool = sqlx::PgPool::connect(&cluster.url).await.unwrap();
    let sql = "SELECT attempts FROM parts WHERE study_id = $1 AND part = $2";
    let row = sqlx::query_scalar(sql).bind(id).bind(part).fetch_optional(&pool).await.unwrap();
    pool.close().await;
    row
}

#[tokio::test]
async fn three_servers_run_one_split_study_and_a_kill_mid_study_leaves_a_single_run_s_bytes() {
    let _turn = heavy().await;
    let cluster = Cluster::start();
    let mut three = Three::start(&cluster).await;
    let study = split_study(5);
    let mut first = three.client(0).await;
    let name = create(&mut first, "ann", &study).await.name;
    let id = id_of(&name);
    // Kill the study's holder (it merges the parts) while it runs a part of its own.
    let (victim, part, attempts) = 'found: {
        for _ in 0..600 {
            let holder = holding(&cluster, &name).await.0;
            if let Some(holder) = holder {
                let held = held_parts(&cluster, id).await;
                if let Some((part, _, attempts)) = held.iter().find(|(p, h, _)| *h == holder && *p > 2) {
                    break 'found (holder, *part, *attempts);
                }
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        panic!("the study's holder never ran a part of it");
    };
    let victim_index: usize = victim.trim_start_matches('s').parse().unwrap();
    let watcher = (victim_index + 1) % 3;
    let mut client = three.client(watcher).await;
    let request = v1::WatchStudyRequest { name: name.clone(), from_step: 0 };
    let mut stream = client.watch_study(from("ann", request)).await.unwrap().into_inner();
    three.servers[victim_index] = None; // SIGKILL, mid-part and mid-merge
    // Another server reruns the killed server's part once its lease runs out.
    let mut rerun = false;
    for _ in 0..600 {
        match part_attempts(&cluster, id, part).await {
            Some(n) if n > attempts => {
                rerun = true;
                break;
            }
            Some(_) => tokio::time::sleep(Duration::from_millis(20)).await,
            None => break,
        }
    }
    assert!(rerun, "part {part} of {victim} was taken over");
    let mut watched = Watched::default();
    let read = async {
        while let Some(message) = stream.message().await.unwrap() {
            record(&mut watched, message.event.unwrap());
        }
    };
    tokio::time::timeout(Duration::from_secs(180), read).await.expect("the other servers finish the study");
    assert!(watched.summary.is_some(), "{:?} {:?}", watched.status, watched.error);
    let engine = direct(&study);
    assert_eq!(steps(&watched.windows), steps(&engine.0), "one watch, every step once, in order, unchanged");
    assert_eq!(csv(&watched.windows), csv(&engine.0), "byte for byte one server on one thread");
    let done = get(&mut client, &name).await;
    assert_eq!((done.state, done.attempts), (State::Succeeded as i32, 2), "merged again by another holder");
    assert_ne!(holding(&cluster, &name).await.0.unwrap(), victim);
    assert_eq!(part_attempts(&cluster, id, 0).await, None, "the study's end removed its parts");
}

async fn parts_done(cluster: &Cluster, id: i64) -> i64 {
    let pool = sqlx::PgPool::connect(&cluster.url).await.unwrap();
    let sql = "SELECT count(*) FROM parts WHERE study_id = $1 AND done";
    let n = sqlx::query_scalar(sql).bind(id).fetch_one(&pool).await.unwrap();
    pool.close().await;
    n
}

#[tokio::test]
async fn a_split_study_whose_postgresql_goes_away_mid_run_ends_with_a_single_run_s_bytes() {
    let _turn = heavy().await;
    let cluster = Cluster::start();
    let server = one_thread_server_on(&cluster).await;
    let mut client = server.client().await;
    let study = split_study(8);
    let name = create(&mut client, "ann", &study).await.name;
    while parts_done(&cluster, id_of(&name)).await < 3 {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // Down for longer than the lease, while a part runs and the merge waits:
    // both stop, and run again once the database is back.
    let (_cluster, _) = through_an_outage(cluster, &mut client, &name).await;
    let watched = watch(&mut client, &name, 0).await;
    assert_eq!(csv(&watched.windows), csv(&direct(&study).0), "one server's bytes on one thread, across the outage");
    server.handle.shutdown().await;
}

/// The paper's robot on a short task, run until `e_x` is precise: both
/// uncertain series take more samples than the pilot's 30, in shards of 7
/// that divide neither the pilot nor most stages.
fn precise_study() -> String {
    "name = \"precise\"\nsamples = 30\nshard_samples = 7\nseed = 11\nwindow_steps = 7\n[mechanism]\nkind = \"prrr3\"\n\
     [task]\nz0 = [0.3, 0.3, 0.0, 0.05]\nz_end = [0.4, 0.4, 0.0, 0.05]\nt_end = 0.1\ndt = 0.005\n\
     trajectory = \"quintic\"\nduration = 0.4\nkp = [15, 15, 15, 15]\nkd = [5, 5, 5, 5]\n\
     [uncertainty]\nmodel = \"compare\"\n[uncertainty.random_matrix]\nsigma_m = \"calibrated\"\n\
     sigma_c = \"calibrated\"\nsigma_e = \"calibrated\"\n[uncertainty.calibration]\nsamples = 23\n\
     [precision]\nmetric = \"e_x\"\nstatistic = [\"mean\", \"p95\"]\nabsolute = 4e-5\nrelative = 0.05\n\
     t = [0.05, 0.1]\nblock = 10\nmax_samples = 400\n"
        .to_string()
}

/// The highest part index of study `id` in the database (`None`: no part).
async fn last_part(cluster: &Cluster, id: i64) -> Option<i32> {
    let pool = sqlx::PgPool::connect(&cluster.url).await.unwrap();
    let row = sqlx::query_scalar("SELECT max(part) FROM parts WHERE study_id = $1").bind(id).fetch_one(&pool).await;
    pool.close().await;
    row.unwrap()
}

#[tokio::test]
async fn three_servers_run_a_study_until_precise_stage_by_stage_to_the_bytes_of_one_process() {
    let _turn = heavy().await;
    let cluster = Cluster::start();
    let three = Three::start(&cluster).await;
    let study = precise_study();
    let plan = rmuq::validate(&rmuq::Study::from_toml(&study).unwrap(), &rmuq::Limits::default()).unwrap();
    let mut first = three.client(0).await;
    let name = create(&mut first, "ann", &study).await.name;
    let id = id_of(&name);
    // Watch from every server, counting the live events of the stages:
    // the server that holds the study has every one; the others read the
    // windows and the checks from the store.
    let mut streams = Vec::new();
    for k in 0..3 {
        let mut client = three.client(k).await;
        let request = v1::WatchStudyRequest { name: name.clone(), from_step: 0 };
        streams.push(client.watch_study(from("ann", request)).await.unwrap().into_inner());
    }
    let highest = std::sync::Mutex::new(None);
    let read = |mut stream: tonic::Streaming<v1::WatchStudyResponse>| {
        let (cluster, highest) = (&cluster, &highest);
        async move {
            let (mut watched, mut pilot_windows, mut checks) = (Watched::default(), 0, Vec::new());
            while let Some(message) = stream.message().await.unwrap() {
                let seen = last_part(cluster, id).await;
                let mut highest = highest.lock().unwrap();
                *highest = (*highest).max(seen);
                drop(highest);
                match message.event.unwrap() {
                    v1::watch_study_response::Event::PilotWindow(_) => pilot_windows += 1,
                    v1::watch_study_response::Event::PrecisionCheck(c) => checks.push(c),
                    event => record(&mut watched, event),
                }
            }
            (watched, pilot_windows, checks)
        }
    };
    let [s0, s1, s2] = <[_; 3]>::try_from(streams).ok().unwrap();
    let all = async { tokio::join!(read(s0), read(s1), read(s2)) };
    let (w0, w1, w2) = tokio::time::timeout(Duration::from_secs(180), all).await.expect("the servers finish the study");
    let mut watches = vec![w0, w1, w2];
    let highest = highest.into_inner().unwrap();
    let holder = (0..3).max_by_key(|&k| watches[k].1).unwrap();
    let (watched, pilot_windows, checks) = watches.swap_remove(holder);
    // The other servers' watchers read the checks from the store: some of
    // the holder's, in order, always its last; the previews are the holder's.
    for (_, previews, seen) in &watches {
        assert_eq!(*previews, 0, "the pilot's previews are the holder's alone");
        let mut rest = checks.iter();
        assert!(seen.iter().all(|c| rest.any(|h| h == c)), "another server's checks are the holder's, in order");
        assert_eq!(seen.last(), checks.last(), "another server's watcher sees the last check");
    }
    assert!(watched.summary.is_some(), "{:?} {:?}", watched.status, watched.error);
    // The run in one process: its final windows, checks and influence.
    let (mut finals, mut found, mut influence) = (Vec::new(), Vec::new(), Vec::new());
    let wants = rmuq::engine::Wants { pilot: false, influence: true };
    let pool = rmuq::thread_pool(1);
    let summary =
        rmuq::engine::run_precise(&plan, &pool, &Default::default(), &Default::default(), wants, &mut |u| match u {
            rmuq::engine::Update::Final(w) => finals.push(w),
            rmuq::engine::Update::Check(c) => found.push(c),
            rmuq::engine::Update::Influence(i) => influence = i,
            _ => {}
        })
        .unwrap();
    assert_eq!(csv(&watched.windows), csv(&finals), "the holder's watch: byte for byte the run in one process");
    for (w, _, _) in &watches {
        assert_eq!(csv(&w.windows), csv(&finals), "another server's watch: the same bytes");
    }
    assert_eq!(pilot_windows, finals.len(), "the holder shows the pilot's windows live, one per window");
    let checked: Vec<_> = found.iter().map(|c| rmuq_proto::convert::precision_check_to_pb(c)).collect();
    assert_eq!(checks, checked, "the same checks, found in the same order");
    let got = watched.summary();
    for (s, expected) in got.series.iter().zip(&summary.series) {
        assert_eq!((s.series, s.samples, &s.precision), (expected.series, expected.samples, &expected.precision));
    }
    let used: Vec<u64> = got.series[1..].iter().map(|s| s.samples).collect();
    assert!(used.iter().all(|&n| n > 30), "both series went past the pilot: {used:?}");
    // The stages were split: parts beyond the pilot's were made (the pilot
    // holds the nominal part and 5 shards of each series).
    assert!(highest.is_some_and(|p| p > 10), "later stages joined the split: highest part {highest:?}");
    // The summary keeps each series' influence, the one a run in one process finds.
    for (series, i) in &influence {
        let kept = got.series.iter().find(|s| s.series == *series).unwrap().influence.as_ref();
        assert_eq!(kept, Some(i), "{series:?}: the samples' influence is kept");
    }
    assert_eq!(influence.len(), 2);
    let listed = get(&mut first, &name).await.summary.expect("the record has the summary");
    assert!(listed.series.iter().all(|s| s.influence.is_none()), "a record leaves the influence out");
    assert_eq!(last_part(&cluster, id).await, None, "the study's end removed its parts");
}
