//! What a study that goes wrong inside the engine comes to on a server:
//! samples that diverge are lost and reported, and the study succeeds with
//! the numbers of a single run; a panic in the engine (injected with
//! `RMUQ_INJECT_PANIC_AT_STEP` in the server's environment) fails the study
//! at once with its cause, on one server and in a study split into parts
//! alike, instead of taking the server down or leaving the study running.

use std::path::Path;
use std::time::{Duration, Instant};

use rmuq::Series;
use rmuq::engine::Fault;
use rmuq_proto::error::{from_rpc, reason, reason_of};
use rmuq_proto::v1::State;

use crate::fixtures::{INJECTED_PANIC, LOSSY};
use crate::postgres::Cluster;
use crate::support::*;

/// A small study with uncertain series: the injected panic fires in their first window.
const PANICS: &str = "name = \"panics\"\nsamples = 8\nwindow_steps = 5\n[task]\nt_end = 0.2\n\
                      [uncertainty]\nmodel = \"compare\"\n[uncertainty.calibration]\nsamples = 4\n";

/// The same, in parts: 40 samples in shards of 20 on a shared database.
const SPLIT_PANICS: &str = "name = \"split-panics\"\nsamples = 40\nshard_samples = 20\nwindow_steps = 5\n\
                            [task]\nt_end = 0.2\n[uncertainty]\nmodel = \"compare\"\n\
                            [uncertainty.calibration]\nsamples = 4\n";

#[tokio::test]
async fn a_diverging_study_loses_samples_and_succeeds_with_its_loss_in_the_summary() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    let name = create(&mut client, "ann", LOSSY).await.name;
    let watched = watch(&mut client, &name, 0).await;
    let summary = watched.summary();
    let rm = summary.series.iter().find(|s| s.series == Series::RandomMatrix).unwrap();
    assert!(rm.lost > 0 && rm.lost < rm.samples, "some, not all, samples are lost: {rm:?}");
    assert!(rm.first_lost_step.is_some_and(|k| k > 0 && k < summary.steps), "{rm:?}");
    assert_eq!((rm.e_x_mean_integral, rm.e_x_std_integral), (None, None), "no integral over what remains");
    let nominal = summary.series.iter().find(|s| s.series == Series::Nominal).unwrap();
    assert_eq!((nominal.lost, nominal.first_lost_step), (0, None));
    assert!(nominal.e_x_mean_integral.is_some());
    let (windows, alone) = direct(LOSSY);
    assert_eq!(csv(&watched.windows), csv(&windows), "the statistics of a single run");
    assert_eq!(summary.series, alone.series);
}

/// Asserts that a watch ended with the injected panic as a failure of the engine.
fn failed_by_the_injected_panic(watched: &Watched) {
    let error = watched.error.as_ref().unwrap_or_else(|| panic!("the study failed: {:?}", watched.status));
    assert_eq!(reason_of(&from_rpc(error)).as_deref(), Some(reason::ENGINE_FAILED), "{error:?}");
    assert!(error.message.starts_with("the engine failed: "), "{}", error.message);
    assert!(error.message.contains(Fault::MESSAGE), "{}", error.message);
    // A watch that begins after the study failed learns its state from the snapshot alone.
    let snapshot = watched.snapshot.as_ref().and_then(|s| State::try_from(s.state).ok());
    let last = watched.states.last().copied().or(snapshot);
    assert_eq!(last, Some(State::Failed), "{:?} after {snapshot:?}", watched.states);
}

/// `rmuq-server` on `db` with the engine's panic injected at step 3 ([`INJECTED_PANIC`]).
async fn faulty_server(db: &Path, socket: &Path, args: &[&str]) -> ServerProcess {
    let mut command = ServerProcess::command(db, socket, args).await;
    ServerProcess::spawn(command.env(INJECTED_PANIC.0, INJECTED_PANIC.1))
}

#[tokio::test]
async fn an_engine_panic_fails_the_study_at_once_with_its_cause() {
    let dir = tempfile::tempdir().unwrap();
    let server = faulty_server(&dir.path().join("rmuq.db"), &dir.path().join("rmuq.sock"), &[]).await;
    let mut client = connect(&server.url).await;
    let started = Instant::now();
    let name = create(&mut client, "ann", PANICS).await.name;
    let watched = watch(&mut client, &name, 0).await;
    failed_by_the_injected_panic(&watched);
    assert!(started.elapsed() < Duration::from_secs(20), "failed after {:?}", started.elapsed());
    let record = get(&mut client, &name).await;
    assert_eq!(record.state, State::Failed as i32);
    assert!(record.error.unwrap().message.contains("injected panic at step 3"));
    // The server goes on: the next study fails the same way, not a dead engine.
    let next = create(&mut client, "ann", PANICS).await.name;
    failed_by_the_injected_panic(&watch(&mut client, &next, 0).await);
}

#[tokio::test]
async fn a_split_study_whose_part_panics_fails_with_its_cause() {
    let cluster = Cluster::start();
    let dir = tempfile::tempdir().unwrap();
    let db = std::path::PathBuf::from(&cluster.url);
    let server = faulty_server(&db, &dir.path().join("rmuq.sock"), &["--lease-seconds", "1"]).await;
    let mut client = connect(&server.url).await;
    let started = Instant::now();
    let name = create(&mut client, "ann", SPLIT_PANICS).await.name;
    let watched = watch(&mut client, &name, 0).await;
    failed_by_the_injected_panic(&watched);
    assert!(started.elapsed() < Duration::from_secs(30), "failed after {:?}", started.elapsed());
    assert_eq!(get(&mut client, &name).await.state, State::Failed as i32);
}
