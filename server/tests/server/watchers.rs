//! Many watchers see every step of a study once, and one that never reads holds nothing back.

use rmuq_proto::v1::{self, State};

use crate::support::*;

const WATCHERS: usize = 50;
/// Channels the watchers share (several streams per HTTP/2 connection, as
/// real clients have them).
const CHANNELS: usize = 5;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fifty_watchers_see_every_step_and_a_stalled_one_holds_nothing_back() {
    let _turn = heavy().await;
    let server = TestServer::start(|c| c.max_running = 1).await;
    let mut client = server.client().await;
    let study = long(9);

    let watched = create(&mut client, "ann", &study).await;
    // A client that opens a stream and never reads it, on its own connection.
    let mut stalled_client = server.client().await;
    let request = v1::WatchStudyRequest { name: watched.name.clone(), from_step: 0 };
    let stalled = stalled_client.watch_study(request).await.unwrap();
    let mut channels = Vec::new();
    for _ in 0..CHANNELS {
        channels.push(server.client().await);
    }
    let watchers: Vec<_> = (0..WATCHERS)
        .map(|i| {
            let mut client = channels[i % CHANNELS].clone();
            let name = watched.name.clone();
            tokio::spawn(async move { watch(&mut client, &name, 0).await })
        })
        .collect();
    let mut results = Vec::new();
    for w in watchers {
        results.push(w.await.unwrap());
    }
    // The stream nobody reads is still open: the engine never waits for a
    // watcher, so the study ends anyway. What watchers cost in time is
    // measured, not asserted: BENCHMARKS.md has 50 live dashboard pages,
    // which read through the same watch.
    wait_for(&mut client, &watched.name, State::Succeeded).await;
    let (windows, _) = direct(&study);
    for r in &results {
        assert!(r.status.is_none(), "{:?}", r.status);
        assert_eq!(r.windows, windows, "every watcher saw every step once");
    }
    drop(stalled);
    server.handle.shutdown().await;
}

#[tokio::test]
async fn a_watcher_that_falls_behind_catches_up_from_the_store() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    // One step per window: far more events than the live broadcast keeps.
    let study = "samples = 10\nwindow_steps = 1\n[task]\nt_end = 3.0\n[uncertainty]\nmodel = \"compare\"\n[uncertainty.calibration]\nsamples = 4";
    let created = create(&mut client, "ann", study).await;
    // A small flow-control window: the server can only push a little ahead
    // of this client, so its watcher falls far behind the broadcast.
    let endpoint = tonic::transport::Endpoint::from_shared(server.url()).unwrap();
    let endpoint = endpoint.initial_stream_window_size(Some(16 << 10)).initial_connection_window_size(Some(16 << 10));
    let mut late = rmuq_proto::StudiesClient::with_interceptor(endpoint.connect().await.unwrap(), Bearer);
    let request = v1::WatchStudyRequest { name: created.name.clone(), from_step: 0 };
    let mut stream = late.watch_study(request).await.unwrap().into_inner();
    wait_for(&mut client, &created.name, State::Succeeded).await;
    let mut watched = Watched::default();
    while let Some(message) = stream.message().await.unwrap() {
        record(&mut watched, message.event.unwrap());
    }
    let (windows, _) = direct(study);
    assert_eq!(steps(&watched.windows), steps(&windows), "every step once, in order");
    assert!(watched.summary.is_some());
    server.handle.shutdown().await;
}
