//! A store that fails and heals: a full disk (SQLite's `max_page_count`,
//! lowered and raised on the server's own store), a stored spec that does
//! not decode, and a second server on one database file.

use std::sync::Arc;
use std::time::{Duration, Instant};

use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use rmuq_server::store::sqlite::SqliteStore;
use rmuq_server::store::{NewStudy, Store};
use rmuq_server::{Config, ServerHandle};
use tonic::Code;
use tonic::transport::Channel;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::health_client::HealthClient;

use crate::support::*;

/// A server on a store this test keeps a handle on.
async fn server_on_store(dir: &tempfile::TempDir, retry_for: Duration) -> (ServerHandle, SqliteStore) {
    let config = Config { max_running: 1, store_retry_for: retry_for, ..config_in(dir.path()) };
    store_tokens(&config.db).await;
    let store = SqliteStore::open(&config.db).await.unwrap();
    let handle = rmuq_server::start_with_store(config, Arc::new(store.clone())).await.unwrap();
    (handle, store)
}

async fn health_of(channel: Channel, service: &str) -> ServingStatus {
    let mut health = HealthClient::new(channel);
    let request = tonic_health::pb::HealthCheckRequest { service: service.into() };
    let answer = health.check(request).await.unwrap().into_inner();
    ServingStatus::try_from(answer.status).unwrap()
}

/// Polls both health names until they say `want` (or panics after a while).
async fn wait_health(url: &str, want: ServingStatus) {
    let channel = Channel::from_shared(url.to_string()).unwrap().connect().await.unwrap();
    for _ in 0..400 {
        let overall = health_of(channel.clone(), "").await;
        let studies = health_of(channel.clone(), "rmuq.v1.Studies").await;
        if overall == want && studies == want {
            return;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    panic!("health never became {want:?}");
}

fn small(seed: u64) -> String {
    SMALL.replace("seed = 5", &format!("seed = {seed}"))
}

async fn states(client: &mut Client) -> Vec<State> {
    let request = v1::ListStudiesRequest { page_size: 100, ..Default::default() };
    let listed = client.list_studies(request).await.unwrap().into_inner();
    listed.studies.iter().map(|s| State::try_from(s.state).unwrap()).collect()
}

#[tokio::test]
async fn a_full_disk_holds_the_queue_and_every_study_finishes_when_space_returns() {
    let _heavy = heavy().await;
    let dir = tempfile::tempdir().unwrap();
    let (server, store) = server_on_store(&dir, Duration::from_secs(300)).await;
    let url = format!("http://{}", server.tcp_addr().unwrap());
    let mut client = connect(&url).await;
    wait_health(&url, ServingStatus::Serving).await;

    // The disk is full before the first window of any study can be stored.
    store.limit_pages(Some(1)).await.unwrap();
    let mut names = Vec::new();
    for seed in 1..=4 {
        let request = from("ann", create_request(&small(seed)));
        match client.create_study(request).await {
            Ok(created) => names.push((seed, created.into_inner().name)),
            // A create the store could not take says so, and is safe to retry.
            Err(refused) => {
                assert_eq!(refused.code(), Code::Unavailable, "{refused:?}");
                assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::STORE_FAILED));
            }
        }
    }
    assert!(!names.is_empty(), "a small row still fits beside the existing ones");
    wait_health(&url, ServingStatus::NotServing).await;
    // Held, not wedged: nothing runs beyond the limit, and nothing stays RUNNING.
    let held_since = Instant::now();
    while held_since.elapsed() < Duration::from_millis(1500) {
        let states = states(&mut client).await;
        assert!(states.iter().filter(|s| **s == State::Running).count() <= 1, "{states:?}");
        assert!(states.iter().all(|s| !rmuq_server::store::is_final(*s)), "nothing ends while held: {states:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }

    store.limit_pages(None).await.unwrap();
    wait_health(&url, ServingStatus::Serving).await;
    for seed in names.len() as u64 + 1..=4 {
        names.push((seed, create(&mut client, "ann", &small(seed)).await.name));
    }
    for (seed, name) in &names {
        wait_for(&mut client, name, State::Succeeded).await;
        let watched = watch(&mut client, name, 0).await;
        let (windows, _) = direct(&small(*seed));
        assert_eq!(csv(&watched.windows), csv(&windows), "{name}: the same bytes as on a healthy store");
    }
    server.shutdown().await;
}

#[tokio::test]
async fn a_store_that_never_heals_fails_the_study_after_the_retry_period() {
    let dir = tempfile::tempdir().unwrap();
    let (server, store) = server_on_store(&dir, Duration::from_millis(600)).await;
    let url = format!("http://{}", server.tcp_addr().unwrap());
    let mut client = connect(&url).await;
    // Full before the study starts: its first window cannot be stored (its row still fits).
    store.limit_pages(Some(1)).await.unwrap();
    let held = create(&mut client, "ann", SMALL).await.name;
    wait_health(&url, ServingStatus::NotServing).await;
    tokio::time::sleep(Duration::from_millis(1200)).await;
    assert_ne!(get(&mut client, &held).await.state, State::Succeeded as i32);
    // Space returns only after the period: the study has failed with the store's error.
    store.limit_pages(None).await.unwrap();
    wait_health(&url, ServingStatus::Serving).await;
    let second = held;
    let failed = watch(&mut client, &second, 0).await;
    let reason_of = |e: &tonic_types::pb::Status| error::reason_of(&error::from_rpc(e));
    match &failed.error {
        Some(e) => {
            assert_eq!(e.code, Code::Internal as i32, "{e:?}");
            assert_eq!(reason_of(e).as_deref(), Some(reason::STORE_FAILED));
            assert!(e.message.contains("retry period"), "{}", e.message);
        }
        None => panic!("{second} should have failed: {:?}", failed.states),
    }
    // A queued study that never failed on the store is not failed with it: it runs.
    let later = create(&mut client, "ann", &small(9)).await.name;
    wait_for(&mut client, &later, State::Succeeded).await;
    server.shutdown().await;
}

#[tokio::test]
async fn a_stored_spec_that_does_not_decode_fails_with_a_reason_instead_of_running_a_default() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("rmuq.db");
    let store = SqliteStore::open(&db).await.unwrap();
    let new = NewStudy {
        owner: "ann".into(),
        priority: 0,
        request_id: String::new(),
        spec: vec![0xff; 7],
        total_steps: 11,
        sample_steps: 11,
        create_time: 1,
    };
    let row = store.insert(new).await.unwrap();
    store.close().await.unwrap();
    let server = TestServerOn::start(db).await;
    let mut client = connect(&server.url()).await;
    let name = format!("studies/{}", row.id);
    let watched = watch(&mut client, &name, 0).await;
    let error = watched.error.expect("the study fails");
    assert!(error.message.contains("does not decode"), "{}", error.message);
    assert!(watched.windows.is_empty() && watched.summary.is_none());
    server.handle.shutdown().await;
}

/// A server on a given database file.
struct TestServerOn {
    handle: ServerHandle,
}

impl TestServerOn {
    async fn start(db: std::path::PathBuf) -> TestServerOn {
        let dir = db.parent().unwrap();
        let config = Config { db: db.clone(), threads: 1, ..config_in(dir) };
        store_tokens(&db).await;
        TestServerOn { handle: rmuq_server::start(config).await.unwrap() }
    }

    fn url(&self) -> String {
        format!("http://{}", self.handle.tcp_addr().unwrap())
    }
}

#[tokio::test]
async fn a_second_server_on_one_database_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("shared.db");
    let first = TestServerOn::start(db.clone()).await;
    let second = dir.path().join("second");
    std::fs::create_dir_all(&second).unwrap();
    let config = Config { db: db.clone(), ..config_in(&second) };
    let refused = rmuq_server::start(config.clone()).await.err().expect("a second server is refused");
    let message = refused.to_string();
    assert!(message.contains(&db.display().to_string()) && message.contains("another rmuq server"), "{message}");
    first.handle.shutdown().await;
    let again = rmuq_server::start(config).await.expect("the file is free once the first server stopped");
    again.shutdown().await;
}

#[tokio::test]
async fn request_ids_are_per_owner() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    let request = || v1::CreateStudyRequest { request_id: "batch-1".into(), ..create_request(SMALL) };
    let ann = client.create_study(from("ann", request())).await.unwrap().into_inner();
    let bob = client.create_study(from("bob", request())).await.unwrap().into_inner();
    assert_ne!(ann.name, bob.name, "bob's request id does not find ann's study");
    let again = client.create_study(from("ann", request())).await.unwrap().into_inner();
    assert_eq!(again.name, ann.name, "the same owner's retry is idempotent");
    server.handle.shutdown().await;
}
