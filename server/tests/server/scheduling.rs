//! Queue order and the per-owner limit.

use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use tonic::Code;

use crate::support::*;

fn started(record: &v1::StudyRecord) -> (i64, i32) {
    let t = record.start_time.as_ref().expect("it ran");
    (t.seconds, t.nanos)
}

#[tokio::test]
async fn priority_first_then_owners_take_turns_then_age() {
    let server = TestServer::start(|c| {
        c.max_running = 1;
        c.limits.max_priority = 5;
    })
    .await;
    let mut client = server.client().await;
    let blocker = create(&mut client, "cy", &long(4)).await;
    wait_for(&mut client, &blocker.name, State::Running).await;
    let quick = "[task]\nt_end = 0.05";
    let mut ann = Vec::new();
    for _ in 0..4 {
        ann.push(create(&mut client, "ann", quick).await.name);
    }
    let bob = create(&mut client, "bob", quick).await.name;
    let urgent = v1::CreateStudyRequest { priority: 5, ..create_request(quick) };
    let urgent = client.create_study(from("ann", urgent)).await.unwrap().into_inner().name;
    client.cancel_study(from("cy", v1::CancelStudyRequest { name: blocker.name.clone() })).await.unwrap();

    let mut order = Vec::new();
    for name in ann.iter().chain([&bob, &urgent]) {
        let done = wait_for(&mut client, name, State::Succeeded).await;
        order.push((started(&done), name.clone()));
    }
    order.sort();
    let order: Vec<String> = order.into_iter().map(|(_, n)| n).collect();
    let expected = vec![urgent, bob, ann[0].clone(), ann[1].clone(), ann[2].clone(), ann[3].clone()];
    assert_eq!(order, expected, "priority, then bob's single study before ann's batch goes on, then age");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn an_owner_with_a_full_queue_is_refused_and_others_are_not() {
    let server = TestServer::start(|c| {
        c.max_running = 1;
        c.limits.max_queued_per_owner = 2;
    })
    .await;
    let mut client = server.client().await;
    let blocker = create(&mut client, "ann", &long(5)).await;
    wait_for(&mut client, &blocker.name, State::Running).await;
    let keyed = |key: &str| v1::CreateStudyRequest { request_id: key.into(), ..create_request(SMALL) };
    client.create_study(from("ann", keyed("a"))).await.unwrap();
    client.create_study(from("ann", keyed("b"))).await.unwrap();
    let full = client.create_study(from("ann", keyed("c"))).await.unwrap_err();
    assert_eq!(full.code(), Code::ResourceExhausted);
    assert_eq!(error::reason_of(&full).as_deref(), Some(reason::QUEUE_FULL));
    // A retry of an accepted request is still answered; another owner still queues.
    client.create_study(from("ann", keyed("b"))).await.unwrap();
    client.create_study(from("bob", create_request(SMALL))).await.unwrap();
    client.cancel_study(from("ann", v1::CancelStudyRequest { name: blocker.name })).await.unwrap();
    server.handle.shutdown().await;
}
