//! One study split over the servers that share a database: its parts run
//! anywhere, a killed server's parts rerun elsewhere, and the bytes are
//! those of a single run.

use std::time::Duration;

use rmuq_proto::v1::{self, State};

use super::{Three, holding, id_of, one_thread_server_on, through_an_outage};
use crate::postgres::Cluster;
use crate::support::*;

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
