//! The work of a study, told when it is queued: its sample-steps (what the
//! per-owner work limit counts) and, once the server has run a study, the
//! time its run is expected to take at the measured rate; a study whose work
//! alone is over the limit is refused, naming the limit and its value.

use rmuq_proto::error::{self, reason};
use rmuq_proto::v1;
use tonic::Code;

use crate::support::*;

/// 3 samples × 41 reported steps.
const SMALL_WORK: &str = "samples = 3\n[task]\nt_end = 0.2\n[uncertainty]\nmodel = \"compare\"\n";

/// The rate the server measured over `runs`: their work over their wall time.
fn rate(runs: &[(u64, f64)]) -> f64 {
    let (work, seconds) = runs.iter().fold((0.0, 0.0), |(w, s), &(work, secs)| (w + work as f64, s + secs));
    work / seconds
}

#[tokio::test]
async fn a_queued_study_is_told_its_work_and_after_a_run_its_expected_time() {
    let dir = tempfile::tempdir().unwrap();
    let config = config_in(dir.path());
    store_tokens(&config.db).await;
    let server = rmuq_server::start(config_in(dir.path())).await.unwrap();
    let mut client = connect(&format!("http://{}", server.tcp_addr().unwrap())).await;

    let first = create(&mut client, "ann", SMALL_WORK).await;
    assert_eq!((first.total_steps, first.sample_steps), (41, 3 * 41));
    assert_eq!(first.estimated_seconds, None, "nothing run yet, so no rate measured");
    assert_eq!(get(&mut client, &first.name).await.sample_steps, 3 * 41, "every record tells the work");
    let wall = watch(&mut client, &first.name, 0).await.summary().wall_seconds;
    assert!(wall > 0.0);

    let bigger = "samples = 7\n[task]\nt_end = 0.3\n";
    let second = create(&mut client, "ann", bigger).await;
    assert_eq!(second.sample_steps, 7 * 61);
    let measured = [(3 * 41, wall)];
    let expected = second.sample_steps as f64 / rate(&measured);
    let told = second.estimated_seconds.expect("a rate is measured now");
    assert!((told - expected).abs() <= 1e-12 * expected, "{told} against {expected}");
    let wall_2 = watch(&mut client, &second.name, 0).await.summary().wall_seconds;

    // An evaluation's studies are told theirs too.
    let request = v1::CreateEvaluationRequest {
        study: Some(study(SMALL_WORK)),
        designs: vec![v1::Design::default(), v1::Design::default()],
        ..Default::default()
    };
    let batch = client.create_evaluation(from("ann", request)).await.unwrap().into_inner().studies;
    let measured = [(3 * 41, wall), (7 * 61, wall_2)];
    for record in &batch {
        let told = record.estimated_seconds.unwrap();
        let expected = (3 * 41) as f64 / rate(&measured);
        assert!((told - expected).abs() <= 1e-12 * expected, "{told} against {expected}");
        watch(&mut client, &record.name, 0).await;
    }
    server.shutdown().await;

    // A restarted server measures from the studies its database holds.
    let store = rmuq_server::store::Location::of(&config_in(dir.path()).db).open().await.unwrap();
    let throughput = rmuq_server::throughput::Throughput::measured(store.as_ref()).await.unwrap();
    store.close().await.unwrap();
    let server = rmuq_server::start(config_in(dir.path())).await.unwrap();
    let mut client = connect(&format!("http://{}", server.tcp_addr().unwrap())).await;
    let after = create(&mut client, "ann", SMALL_WORK).await;
    assert!(throughput.rate().is_some_and(|r| r > 0.0));
    assert_eq!(after.estimated_seconds, throughput.estimate(3 * 41), "the stored runs' rate");
    client.cancel_study(from("ann", v1::CancelStudyRequest { name: after.name })).await.unwrap();
    server.shutdown().await;
}

#[tokio::test]
async fn a_study_whose_work_alone_is_over_the_limit_is_refused_naming_the_limit() {
    let server = TestServer::start(|c| c.limits.max_queued_sample_steps_per_owner = 100).await;
    let mut client = server.client().await;
    let refused = client.create_study(from("ann", create_request(SMALL_WORK))).await.unwrap_err();
    assert_eq!(refused.code(), Code::ResourceExhausted);
    assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::OWNER_LIMIT));
    let message = refused.message();
    assert!(message.contains("max_queued_sample_steps_per_owner = 100"), "{message}");
    assert!(message.contains("this study is 123 sample-steps"), "{message}");
    // Nothing was queued.
    let listed = client.list_studies(from("ann", v1::ListStudiesRequest::default())).await.unwrap().into_inner();
    assert!(listed.studies.is_empty());
    server.handle.shutdown().await;
}
