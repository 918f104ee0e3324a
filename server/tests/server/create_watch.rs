//! A study through the server gives the engine's numbers, bit for bit.

use rmuq_proto::v1::State;

use crate::support::*;

#[tokio::test]
async fn watched_statistics_equal_a_direct_engine_run() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    let record = create(&mut client, "ann", SMALL).await;
    assert_eq!(record.state, State::Queued as i32);
    assert_eq!(record.owner, "ann");
    assert_eq!(record.total_steps, 101);
    let watched = watch(&mut client, &record.name, 0).await;
    assert!(watched.status.is_none(), "{:?}", watched.status);
    let (windows, summary) = direct(SMALL);
    assert_eq!(watched.windows, windows);
    assert_eq!(csv(&watched.windows), csv(&windows));
    let mut got = watched.summary();
    got.wall_seconds = summary.wall_seconds;
    got.sample_steps_per_second = summary.sample_steps_per_second;
    assert_eq!(got, summary);
    assert_eq!(watched.states.last(), Some(&State::Succeeded));
    let done = get(&mut client, &record.name).await;
    assert_eq!(done.state, State::Succeeded as i32);
    assert_eq!((done.steps_done, done.attempts), (101, 1));
    assert!(done.summary.is_some() && done.end_time.is_some() && done.start_time.is_some());
    // A watch of a finished study replays it all from the store.
    let again = watch(&mut client, &record.name, 0).await;
    assert_eq!(again.windows, windows);
    assert!(again.states.is_empty(), "no live state changes for a finished study");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn watch_from_step_k_sends_steps_k_on_only() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    let record = create(&mut client, "ann", SMALL).await;
    let first = watch(&mut client, &record.name, 0).await;
    let all = steps(&first.windows);
    for k in [0, 1, 10, 37, 100, 101, 500] {
        let resumed = watch(&mut client, &record.name, k).await;
        let got = steps(&resumed.windows);
        assert_eq!(got, all[(k as usize).min(all.len())..], "from step {k}");
        assert!(resumed.summary.is_some());
    }
    server.handle.shutdown().await;
}
