//! Health, reflection (v1 and v1alpha) and the message-size and watcher limits.

use std::time::Duration;

use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use tonic::Code;
use tonic::transport::Channel;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::{HealthCheckRequest, health_client::HealthClient};

use crate::support::*;

#[tokio::test]
async fn health_reports_the_studies_service_serving() {
    let server = TestServer::start(|_| {}).await;
    let channel = Channel::from_shared(server.url()).unwrap().connect().await.unwrap();
    let mut health = HealthClient::new(channel);
    for service in ["", "rmuq.v1.Studies"] {
        let answer = health.check(HealthCheckRequest { service: service.into() }).await.unwrap().into_inner();
        assert_eq!(answer.status, ServingStatus::Serving as i32, "{service:?}");
    }
    let unknown = health.check(HealthCheckRequest { service: "nope".into() }).await.unwrap_err();
    assert_eq!(unknown.code(), Code::NotFound);
    server.handle.shutdown().await;
}

#[tokio::test]
async fn reflection_v1_and_v1alpha_describe_the_api() {
    use tonic_reflection::pb::{v1 as r1, v1alpha as ra};
    let server = TestServer::start(|_| {}).await;
    let channel = Channel::from_shared(server.url()).unwrap().connect().await.unwrap();

    let mut v1_client = r1::server_reflection_client::ServerReflectionClient::new(channel.clone());
    let requests = [
        r1::server_reflection_request::MessageRequest::ListServices(String::new()),
        r1::server_reflection_request::MessageRequest::FileContainingSymbol("rmuq.v1.Studies".into()),
    ]
    .map(|m| r1::ServerReflectionRequest { host: String::new(), message_request: Some(m) });
    let mut answers = v1_client.server_reflection_info(tokio_stream::iter(requests)).await.unwrap().into_inner();
    let services = answers.message().await.unwrap().unwrap().message_response.unwrap();
    let r1::server_reflection_response::MessageResponse::ListServicesResponse(list) = services else { panic!() };
    let names: Vec<String> = list.service.into_iter().map(|s| s.name).collect();
    for want in ["rmuq.v1.Studies", "grpc.health.v1.Health"] {
        assert!(names.iter().any(|n| n == want), "{want} in {names:?}");
    }
    let file = answers.message().await.unwrap().unwrap().message_response.unwrap();
    let r1::server_reflection_response::MessageResponse::FileDescriptorResponse(files) = file else { panic!() };
    assert!(!files.file_descriptor_proto.is_empty());

    let mut alpha = ra::server_reflection_client::ServerReflectionClient::new(channel);
    let request = ra::ServerReflectionRequest {
        host: String::new(),
        message_request: Some(ra::server_reflection_request::MessageRequest::ListServices(String::new())),
    };
    let mut answers = alpha.server_reflection_info(tokio_stream::iter([request])).await.unwrap().into_inner();
    let list = answers.message().await.unwrap().unwrap().message_response.unwrap();
    let ra::server_reflection_response::MessageResponse::ListServicesResponse(list) = list else { panic!() };
    assert!(list.service.iter().any(|s| s.name == "rmuq.v1.Studies"));
    server.handle.shutdown().await;
}

#[tokio::test]
async fn oversized_messages_are_refused() {
    let server = TestServer::start(|c| c.limits.max_message_bytes = 2_000).await;
    let mut client = server.client().await;
    let big = create_request(&format!("name = \"{}\"", "x".repeat(5_000)));
    let refused = client.create_study(big).await.unwrap_err();
    assert_eq!(refused.code(), Code::OutOfRange, "{}", refused.message());
    create(&mut client, "ann", SMALL).await;
    server.handle.shutdown().await;
}

#[tokio::test]
async fn watch_streams_beyond_the_limit_are_refused_until_one_closes() {
    let server = TestServer::start(|c| {
        c.max_running = 1;
        c.limits.max_watchers = 2;
    })
    .await;
    let mut client = server.client().await;
    let blocker = create(&mut client, "ann", &long(6)).await;
    let queued = create(&mut client, "ann", SMALL).await;
    let open = |name: &str| v1::WatchStudyRequest { name: name.into(), from_step: 0 };
    let first = client.watch_study(open(&queued.name)).await.unwrap();
    let _second = client.watch_study(open(&queued.name)).await.unwrap();
    let refused = client.watch_study(open(&queued.name)).await.unwrap_err();
    assert_eq!(refused.code(), Code::ResourceExhausted);
    assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::TOO_MANY_WATCHERS));
    drop(first);
    let mut reopened = None;
    for _ in 0..100 {
        if let Ok(stream) = client.watch_study(open(&queued.name)).await {
            reopened = Some(stream);
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(reopened.is_some(), "a closed stream frees its place");
    client.cancel_study(from("ann", v1::CancelStudyRequest { name: blocker.name.clone() })).await.unwrap();
    wait_for(&mut client, &queued.name, State::Succeeded).await;
    server.handle.shutdown().await;
}
