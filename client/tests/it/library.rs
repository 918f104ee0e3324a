//! The client library against a test server: the blocking `run`, a watch
//! that loses its connection, deadlines, refusals and paging.

use std::time::{Duration, Instant};

use crate::common::TINY_COMPARE;
use crate::common::server::{CuttingProxy, TestServer};
use rmuq::{Limits, Study, Window};
use rmuq_client::Error;
use rmuq_client::blocking;
use rmuq_client::client::{Client, Event, ListFilter, Options};

fn tiny() -> Study {
    Study::from_toml(TINY_COMPARE).unwrap()
}

/// `stats.csv` bytes of `windows`.
fn csv(windows: &[Window]) -> Vec<u8> {
    let mut out = Vec::new();
    for w in windows {
        rmuq::report::write_stats(&mut out, &builtin_metrics(), w).unwrap();
    }
    out
}

fn engine_windows(study: &Study) -> Vec<Window> {
    let plan = rmuq::validate(study, &Limits::default()).unwrap();
    rmuq::run_to_end(&plan, &rmuq::thread_pool(1)).unwrap().0
}

#[test]
fn blocking_run_returns_every_step_of_the_engine_run() {
    let server = TestServer::start();
    let client = blocking::Client::connect(&server.address, Options::default()).unwrap();
    let result = client.run(&tiny()).unwrap();
    let steps: Vec<u64> = result.windows.iter().flat_map(|w| w.steps.iter().map(|s| s.step)).collect();
    assert_eq!(steps, (0..61).collect::<Vec<u64>>());
    assert!(csv(&result.windows) == csv(&engine_windows(&tiny())), "the streamed statistics are the engine's");
    assert_eq!(result.summary.steps, 60);
    assert_eq!(client.get(&result.id).unwrap().state, rmuq_client::record::State::Succeeded);
}

#[test]
fn a_watch_that_loses_its_connection_resumes_at_the_next_step() {
    let server = TestServer::start();
    let study = Study::from_toml(&TINY_COMPARE.replace("t_end = 0.3", "t_end = 1.0").replace("= 10", "= 4")).unwrap();
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    runtime.block_on(async {
        let direct = Client::connect(&server.address, Options::default()).await.unwrap();
        let id = direct.create(&study, &Default::default()).await.unwrap().id;
        let proxy = CuttingProxy::start(server.socket(), 3, 20_000);
        let client = Client::connect(&proxy.address, server.token_options()).await.unwrap();
        let mut watch = client.watch(&id, 0);
        let (mut windows, mut resumed, mut snapshots) = (Vec::new(), Vec::new(), 0);
        while let Some(event) = watch.next().await {
            match event.unwrap() {
                Event::Window(w) => windows.push(w),
                Event::Resumed { from_step } => resumed.push(from_step),
                Event::Snapshot(_) => snapshots += 1,
                Event::Finished(_) => break,
                _ => {}
            }
        }
        assert_eq!(resumed.len(), 3, "three cuts, three resumes");
        assert_eq!(snapshots, 1, "the snapshot is delivered once");
        let steps: Vec<u64> = windows.iter().flat_map(|w| w.steps.iter().map(|s| s.step)).collect();
        assert_eq!(steps, (0..201).collect::<Vec<u64>>(), "every step once, in order");
        for from in resumed {
            assert!(steps.contains(&from) && from > 0, "resumed at a step not yet seen ({from})");
        }
        assert!(csv(&windows) == csv(&engine_windows(&study)));
    });
}

#[test]
fn a_unary_call_to_a_silent_server_ends_at_its_deadline() {
    // Accepts connections and never answers.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let address = format!("http://{}", listener.local_addr().unwrap());
    std::thread::spawn(move || {
        let held: Vec<_> = listener.incoming().take(4).collect();
        std::thread::sleep(Duration::from_secs(30));
        drop(held);
    });
    let options = Options { deadline: Duration::from_millis(300), ..Options::default() };
    let started = Instant::now();
    let outcome = blocking::Client::connect(&address, options).and_then(|c| c.get("1"));
    let err = outcome.expect_err("a silent server cannot answer");
    assert!(started.elapsed() < Duration::from_secs(10), "the call ended by itself: {err}");
    match err {
        Error::Unreachable(m) => assert!(m.contains("did not answer within the deadline of 300ms"), "{m}"),
        other => panic!("expected the deadline, got {other:?}"),
    }
}

#[test]
fn refusals_name_the_field_and_paging_returns_everything() {
    let limits = rmuq_server::Limits { max_samples: 10, ..rmuq_server::Limits::default() };
    let server = TestServer::with_limits(limits);
    let client = blocking::Client::connect(&server.address, Options::default()).unwrap();
    let mut big = tiny();
    big.samples = Some(11);
    match client.create(&big, &Default::default()) {
        Err(Error::Invalid(m)) => assert!(m.contains("samples: must be between 1 and 10 (got 11)"), "{m}"),
        other => panic!("expected an invalid study, got {other:?}"),
    }
    match client.get("999") {
        Err(Error::Refused(m)) => assert!(m.contains("STUDY_NOT_FOUND"), "{m}"),
        other => panic!("expected not found, got {other:?}"),
    }
    let ids: Vec<String> = (0..3).map(|_| client.create(&tiny(), &Default::default()).unwrap().id).collect();
    let listed = client.list(&ListFilter { page_size: 1, ..ListFilter::default() }).unwrap();
    let mut listed: Vec<String> = listed.into_iter().map(|s| s.id).collect();
    listed.sort();
    let mut want = ids.clone();
    want.sort();
    assert_eq!(listed, want, "three pages of one");
    let mine = client.list(&ListFilter { owner: Some("someone-else".into()), ..ListFilter::default() }).unwrap();
    assert!(mine.is_empty());
}

/// The metric names of the built-in mechanisms, which every study here uses.
fn builtin_metrics() -> Vec<String> {
    use rmuq::Mechanism;
    rmuq::AnyMechanism::builtin("prrr3").expect("a built-in").metric_names()
}
