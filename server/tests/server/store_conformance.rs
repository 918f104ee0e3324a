//! One suite for every store backend: the SQLite file and PostgreSQL must
//! behave the same through the `Store` trait, because the server above it
//! does not know which one it has. Each test runs on both.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use rmuq_proto::v1::State;
use rmuq_server::store::{Fence, ListQuery, Location, NewStudy, NewToken, Outcome, Store, StoreError, StoredWindow};

use crate::postgres::Cluster;
use crate::support::*;

/// A database of one backend, kept until the test ends.
enum Backend {
    Sqlite(tempfile::TempDir),
    Postgres(Cluster),
}

impl Backend {
    fn both() -> [Backend; 2] {
        [Backend::Sqlite(tempfile::tempdir().unwrap()), Backend::Postgres(Cluster::start())]
    }

    fn location(&self) -> Location {
        match self {
            Backend::Sqlite(dir) => Location::Sqlite(dir.path().join("sub/rmuq.db")),
            Backend::Postgres(cluster) => Location::Postgres(cluster.url.clone()),
        }
    }

    async fn open(&self) -> Arc<dyn Store> {
        self.location().open().await.unwrap_or_else(|e| panic!("{}: {e}", self.location()))
    }
}

fn new_study(owner: &str, request_id: &str) -> NewStudy {
    NewStudy {
        owner: owner.into(),
        priority: 0,
        request_id: request_id.into(),
        spec: vec![1, 2, 3],
        total_steps: 11,
        sample_steps: 22,
        create_time: 5,
    }
}

#[tokio::test]
async fn a_study_goes_through_its_life_and_survives_reopening() {
    for backend in Backend::both() {
        let store = backend.open().await;
        let row = store.insert(new_study("ann", "r1")).await.unwrap();
        assert_eq!((row.state, row.attempts, row.steps_done), (State::Queued, 0, 0));
        let row = store.start(row.id, 7).await.unwrap();
        assert_eq!((row.state, row.attempts, row.start_time), (State::Running, 1, Some(7)));
        let fence = Fence::Attempt(row.attempts);
        for (a, b) in [(0, 4), (4, 8), (8, 11)] {
            let window = StoredWindow { first_step: a, end_step: b, body: vec![a as u8] };
            store.put_window(row.id, fence, window).await.unwrap();
        }
        let again = StoredWindow { first_step: 4, end_step: 8, body: vec![0] };
        assert!(store.put_window(row.id, fence, again).await.is_err(), "a window is stored once");
        let from5 = store.windows(row.id, 5, 10).await.unwrap();
        assert_eq!(from5.iter().map(|w| w.first_step).collect::<Vec<_>>(), vec![4, 8]);
        assert_eq!(store.windows(row.id, 0, 1).await.unwrap().len(), 1);
        assert_eq!(store.window_at(row.id, 8).await.unwrap().unwrap().body, vec![8]);
        store.close().await.unwrap();

        let store = backend.open().await;
        let unfinished = store.unfinished().await.unwrap();
        assert_eq!(unfinished.len(), 1);
        assert_eq!(unfinished[0].steps_done, 11);
        assert_eq!(store.by_request_id("ann", "r1").await.unwrap().unwrap().id, row.id);
        assert!(store.by_request_id("bob", "r1").await.unwrap().is_none());
        store.requeue(row.id, fence).await.unwrap();
        assert_eq!(store.get(row.id).await.unwrap().unwrap().state, State::Queued);
        store.finish(row.id, fence, Outcome::Succeeded(vec![9]), 8).await.unwrap();
        let done = store.get(row.id).await.unwrap().unwrap();
        assert_eq!((done.state, done.summary, done.end_time), (State::Succeeded, Some(vec![9]), Some(8)));
        assert!(store.unfinished().await.unwrap().is_empty());
        assert!(store.delete(row.id).await.unwrap());
        assert!(!store.delete(row.id).await.unwrap());
        assert!(store.windows(row.id, 0, 10).await.unwrap().is_empty(), "windows go with their study");
        assert!(matches!(store.start(row.id, 9).await, Err(StoreError::Missing(id)) if id == row.id));
        store.close().await.unwrap();
    }
}

#[tokio::test]
async fn request_ids_are_unique_per_owner_but_empty_ones_are_not_ids() {
    for backend in Backend::both() {
        let store = backend.open().await;
        store.insert(new_study("ann", "")).await.unwrap();
        store.insert(new_study("ann", "")).await.unwrap();
        store.insert(new_study("ann", "x")).await.unwrap();
        assert!(store.insert(new_study("ann", "x")).await.is_err(), "{}", backend.location());
        let bob = store.insert(new_study("bob", "x")).await.unwrap();
        assert_eq!(store.by_request_id("bob", "x").await.unwrap().unwrap().id, bob.id);
        store.close().await.unwrap();
    }
}

#[tokio::test]
async fn a_sqlite_file_has_one_server_and_a_postgresql_database_many() {
    for backend in Backend::both() {
        let store = backend.open().await;
        match &backend {
            Backend::Sqlite(_) => {
                let refused = backend.location().open().await.err().expect("a second server is refused");
                assert!(matches!(refused, StoreError::Locked { .. }), "{refused}");
                assert!(refused.to_string().contains("in use by another rmuq server"), "{refused}");
                assert!(store.claims().is_none(), "one server's queue lives in its memory");
            }
            Backend::Postgres(_) => {
                let second = backend.open().await;
                assert!(second.claims().is_some() && store.claims().is_some(), "the database is the queue");
                second.close().await.unwrap();
            }
        }
        let beside = backend.location().open_beside_server().await.unwrap();
        assert!(beside.tokens().await.unwrap().is_empty(), "an administrative command opens beside it");
        beside.close().await.unwrap();
        store.close().await.unwrap();
        backend.open().await.close().await.unwrap();
    }
}

#[tokio::test]
async fn writes_of_an_attempt_that_no_longer_holds_the_study_change_nothing() {
    for backend in Backend::both() {
        let store = backend.open().await;
        let at = backend.location();
        let row = store.insert(new_study("ann", "")).await.unwrap();
        let first = Fence::Attempt(store.start(row.id, 1).await.unwrap().attempts);
        let window = |a: u64| StoredWindow { first_step: a, end_step: a + 1, body: vec![a as u8] };
        store.put_window(row.id, first, window(0)).await.unwrap();
        // A second run takes the study over (a restart, another server).
        let second = Fence::Attempt(store.start(row.id, 2).await.unwrap().attempts);
        assert_ne!(first, second);
        let fenced = |r: Result<(), StoreError>| matches!(r, Err(StoreError::Fenced(id)) if id == row.id);
        assert!(fenced(store.put_window(row.id, first, window(1)).await), "{at}: a late window");
        assert!(fenced(store.finish(row.id, first, Outcome::Failed(vec![1]), 3).await), "{at}: a late end");
        assert!(fenced(store.requeue(row.id, first).await), "{at}: a late requeue");
        assert!(fenced(store.finish(row.id, Fence::Queued, Outcome::Cancelled(vec![2]), 3).await), "{at}: running");
        let now = store.get(row.id).await.unwrap().unwrap();
        assert_eq!((now.state, now.steps_done, now.error), (State::Running, 1, None), "{at}: untouched");
        assert_eq!(store.windows(row.id, 0, 10).await.unwrap().len(), 1, "{at}");
        store.put_window(row.id, second, window(1)).await.unwrap();
        store.requeue(row.id, second).await.unwrap();
        // Queued again: only a cancel before it starts may end it now.
        store.finish(row.id, Fence::Queued, Outcome::Cancelled(vec![2]), 4).await.unwrap();
        assert!(fenced(store.finish(row.id, second, Outcome::Succeeded(vec![3]), 5).await), "{at}: final stays");
        let done = store.get(row.id).await.unwrap().unwrap();
        assert_eq!((done.state, done.steps_done, done.end_time), (State::Cancelled, 2, Some(4)), "{at}");
        store.close().await.unwrap();
    }
}

#[tokio::test]
async fn tokens_are_found_by_hash_until_revoked_and_stay_listed() {
    for backend in Backend::both() {
        let store = backend.open().await;
        let new =
            |hash: u8, owner: &str, admin| NewToken { hash: [hash; 32], owner: owner.into(), admin, create_time: 3 };
        let ann = store.insert_token(new(1, "ann", false)).await.unwrap();
        let root = store.insert_token(new(2, "ops", true)).await.unwrap();
        assert!(store.insert_token(new(1, "eve", false)).await.is_err(), "a hash is unique");
        assert_eq!(store.token_by_hash(&[1; 32]).await.unwrap(), Some(ann.clone()));
        assert!(store.token_by_hash(&[2; 32]).await.unwrap().unwrap().admin);
        assert_eq!(store.token_by_hash(&[9; 32]).await.unwrap(), None);
        assert!(store.revoke_token(ann.id, 4).await.unwrap());
        assert!(!store.revoke_token(ann.id, 5).await.unwrap(), "revoked once");
        assert!(!store.revoke_token(99, 5).await.unwrap());
        store.close().await.unwrap();
        let store = backend.open().await;
        let all = store.tokens().await.unwrap();
        assert_eq!(
            all.iter().map(|t| (t.id, t.revoke_time)).collect::<Vec<_>>(),
            vec![(ann.id, Some(4)), (root.id, None)]
        );
        store.close().await.unwrap();
    }
}

#[tokio::test]
async fn listing_pages_newest_first_with_filters_and_probes_leave_nothing() {
    for backend in Backend::both() {
        let store = backend.open().await;
        for i in 0..5 {
            store.insert(new_study(if i % 2 == 0 { "ann" } else { "bob" }, "")).await.unwrap();
            store.probe().await.unwrap();
        }
        let page = |before, owner: Option<&str>| ListQuery {
            before,
            limit: 2,
            state: Some(State::Queued),
            owner: owner.map(Into::into),
        };
        let ids = |rows: Vec<rmuq_server::store::StudyRow>| rows.iter().map(|r| r.id).collect::<Vec<_>>();
        assert_eq!(ids(store.list(page(None, None)).await.unwrap()), vec![5, 4], "{}", backend.location());
        assert_eq!(ids(store.list(page(Some(4), None)).await.unwrap()), vec![3, 2]);
        assert_eq!(ids(store.list(page(None, Some("ann"))).await.unwrap()), vec![5, 3]);
        let all = ListQuery { limit: 10, ..Default::default() };
        assert_eq!(store.list(all).await.unwrap().len(), 5, "probes leave nothing");
        let running = store.list(ListQuery { state: Some(State::Running), limit: 10, ..Default::default() });
        assert!(running.await.unwrap().is_empty());
        store.close().await.unwrap();
    }
}

#[tokio::test]
async fn the_store_goes_on_after_postgresql_restarts() {
    let cluster = Cluster::start();
    let store = Location::Postgres(cluster.url.clone()).open().await.unwrap();
    let row = store.insert(new_study("ann", "")).await.unwrap();
    cluster.restart();
    // The pool's connections died with the server: each call that meets a
    // dead one fails (as any store failure, which the server retries) and
    // drops it; then the pool opens new ones and everything works again.
    let mut failures = 0;
    let mut healthy_in_a_row = 0;
    while healthy_in_a_row < 20 {
        let call = async {
            store.probe().await?;
            store.get(row.id).await
        };
        match call.await {
            Ok(found) => {
                assert_eq!(found.map(|r| r.id), Some(row.id), "a committed insert survives the crash");
                healthy_in_a_row += 1;
            }
            Err(e) => {
                failures += 1;
                healthy_in_a_row = 0;
                assert!(failures <= 40, "the store did not reconnect after a restart of PostgreSQL: {e}");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    }
    store.close().await.unwrap();
}

#[tokio::test]
async fn a_server_on_postgresql_gives_the_engine_s_bytes_and_keeps_them_across_restarts() {
    let cluster = Cluster::start();
    let db = PathBuf::from(&cluster.url);
    let server = TestServer::start(|config| config.db = db.clone()).await;
    let mut client = server.client().await;
    let record = create(&mut client, "ann", SMALL).await;
    let watched = watch(&mut client, &record.name, 0).await;
    let (windows, _) = direct(SMALL);
    assert_eq!(csv(&watched.windows), csv(&windows), "the same bytes as the engine alone");
    server.handle.shutdown().await;

    let again = TestServer::start(|config| config.db = db.clone()).await;
    let mut client = again.client().await;
    let stored = watch(&mut client, &record.name, 0).await;
    assert_eq!(csv(&stored.windows), csv(&windows), "read back from PostgreSQL after a restart");
    again.handle.shutdown().await;
}
