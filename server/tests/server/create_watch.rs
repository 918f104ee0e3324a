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

#[tokio::test]
async fn live_windows_say_when_they_were_computed_and_replays_do_not() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    // Long enough (many windows, some seconds) that the watch below joins while it runs.
    let study = "samples = 400\nseed = 3\nwindow_steps = 10\n[task]\nt_end = 3.0\n[uncertainty]\n\
                 model = \"random_matrix\"\n[uncertainty.random_matrix]\nsigma_m = 0.1\nsigma_c = 0.3\nsigma_e = 0.1\n";
    let record = create(&mut client, "ann", study).await;
    let live = watch(&mut client, &record.name, 0).await;
    assert!(live.summary.is_some(), "{:?}", live.status);
    assert!(!live.computed_at.is_empty(), "a watch that follows a running study gets timestamped windows");
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs() as i64;
    for t in &live.computed_at {
        assert!(t.seconds <= now && t.seconds > now - 120, "computed_at {t:?} is not a recent time");
    }
    let sorted = live.computed_at.windows(2).all(|w| (w[0].seconds, w[0].nanos) <= (w[1].seconds, w[1].nanos));
    assert!(sorted, "windows are computed in step order");
    let replay = watch(&mut client, &record.name, 0).await;
    assert_eq!(replay.windows, live.windows);
    assert!(replay.computed_at.is_empty(), "replayed windows carry no computed_at");
    server.handle.shutdown().await;
}
