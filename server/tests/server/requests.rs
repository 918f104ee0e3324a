//! Create, get, list, cancel and delete: the unary calls and their refusals.

use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use tonic::Code;

use crate::support::*;

#[tokio::test]
async fn the_same_request_id_and_body_return_the_same_study() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    let request = || v1::CreateStudyRequest { request_id: "9b1d-1".into(), ..create_request(SMALL) };
    let first = client.create_study(from("ann", request())).await.unwrap().into_inner();
    let again = client.create_study(from("ann", request())).await.unwrap().into_inner();
    assert_eq!(again.name, first.name);
    assert_eq!(again.request_id, "9b1d-1");
    // The same study written differently (here with an explicit empty
    // section) is the same body.
    let mut reordered = request();
    reordered.study.as_mut().unwrap().uncertainty.as_mut().unwrap().parametric = Some(v1::Parametric::default());
    assert_eq!(client.create_study(from("ann", reordered)).await.unwrap().into_inner().name, first.name);

    let listed = client.list_studies(v1::ListStudiesRequest::default()).await.unwrap().into_inner();
    assert_eq!(listed.studies.len(), 1, "no second study was made");

    let changed = v1::CreateStudyRequest { request_id: "9b1d-1".into(), ..create_request("samples = 3") };
    let refused = client.create_study(from("ann", changed)).await.unwrap_err();
    assert_eq!(refused.code(), Code::AlreadyExists);
    assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::REQUEST_ID_REUSED));
    let other_priority = v1::CreateStudyRequest { priority: -1, ..request() };
    assert_eq!(client.create_study(from("ann", other_priority)).await.unwrap_err().code(), Code::AlreadyExists);
    // Request ids are per owner: bob's is his own, and does not find ann's study.
    let other_owner = client.create_study(from("bob", request())).await.unwrap().into_inner();
    assert_ne!(other_owner.name, first.name);
    server.handle.shutdown().await;
}

#[tokio::test]
async fn listing_pages_through_every_study_with_filters() {
    let server = TestServer::start(|c| c.max_running = 1).await;
    let mut client = server.client().await;
    // A long study holds the only slot, so the others stay queued.
    let blocker = create(&mut client, "cy", &long(1)).await;
    let mut made = Vec::new();
    for i in 0..7 {
        let owner = if i % 3 == 0 { "bob" } else { "ann" };
        made.push(create(&mut client, owner, &format!("samples = {}\n[task]\nt_end = 0.05", i + 1)).await.name);
    }
    let mut seen = Vec::new();
    let mut token = String::new();
    let mut pages = 0;
    loop {
        let request = v1::ListStudiesRequest { page_size: 3, page_token: token.clone(), ..Default::default() };
        let page = client.list_studies(request).await.unwrap().into_inner();
        assert!(page.studies.len() <= 3);
        seen.extend(page.studies.iter().map(|s| s.name.clone()));
        pages += 1;
        if page.next_page_token.is_empty() {
            break;
        }
        token = page.next_page_token;
    }
    assert_eq!(pages, 3);
    let mut expected: Vec<String> = made.iter().rev().cloned().collect();
    expected.push(blocker.name.clone());
    assert_eq!(seen, expected, "newest first, each once");

    let bob = v1::ListStudiesRequest { owner: "bob".into(), ..Default::default() };
    let bob = client.list_studies(bob).await.unwrap().into_inner().studies;
    assert_eq!(bob.len(), 3);
    assert!(bob.iter().all(|s| s.owner == "bob"));
    let queued = v1::ListStudiesRequest { state: State::Queued as i32, page_size: 100, ..Default::default() };
    assert_eq!(client.list_studies(queued).await.unwrap().into_inner().studies.len(), 7);

    // A token belongs to its filter.
    let first = v1::ListStudiesRequest { page_size: 2, ..Default::default() };
    let token = client.list_studies(first).await.unwrap().into_inner().next_page_token;
    let mismatched = v1::ListStudiesRequest { page_token: token, owner: "bob".into(), ..Default::default() };
    let refused = client.list_studies(mismatched).await.unwrap_err();
    assert_eq!(refused.code(), Code::InvalidArgument);
    assert_eq!(error::field_errors(&refused)[0].field, "page_token");
    let negative = client.list_studies(v1::ListStudiesRequest { page_size: -1, ..Default::default() }).await;
    assert_eq!(error::field_errors(&negative.unwrap_err())[0].field, "page_size");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn cancel_a_queued_and_a_running_study_then_delete_them() {
    let server = TestServer::start(|c| {
        c.max_running = 1;
        c.threads = 1;
    })
    .await;
    let mut client = server.client().await;
    let running = create(&mut client, "ann", &long(2)).await;
    let queued = create(&mut client, "ann", SMALL).await;
    wait_for(&mut client, &running.name, State::Running).await;

    // A running study cannot be deleted.
    let refused =
        client.delete_study(from("ann", v1::DeleteStudyRequest { name: running.name.clone() })).await.unwrap_err();
    assert_eq!(refused.code(), Code::FailedPrecondition);
    assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::STUDY_NOT_FINISHED));

    let cancelled =
        client.cancel_study(from("ann", v1::CancelStudyRequest { name: queued.name.clone() })).await.unwrap();
    let cancelled = cancelled.into_inner();
    assert_eq!(cancelled.state, State::Cancelled as i32);
    assert_eq!(cancelled.error.as_ref().unwrap().code, Code::Cancelled as i32);
    assert!(cancelled.start_time.is_none(), "it never started");

    let mut watcher = server.client().await;
    let watch_running = {
        let name = running.name.clone();
        tokio::spawn(async move { watch(&mut watcher, &name, 0).await })
    };
    let stopped =
        client.cancel_study(from("ann", v1::CancelStudyRequest { name: running.name.clone() })).await.unwrap();
    let stopped = stopped.into_inner();
    assert_eq!(stopped.state, State::Cancelled as i32, "cancel answers once the engine has stopped");
    assert!(stopped.steps_done < stopped.total_steps, "it stopped early");
    let watched = watch_running.await.unwrap();
    assert_eq!(watched.error.as_ref().unwrap().code, Code::Cancelled as i32);
    assert_eq!(watched.states.last(), Some(&State::Cancelled));
    assert_eq!(steps(&watched.windows).len() as u64, stopped.steps_done, "every stored step was streamed");

    // Finished studies cannot be cancelled; they can be deleted, with their windows.
    let again =
        client.cancel_study(from("ann", v1::CancelStudyRequest { name: queued.name.clone() })).await.unwrap_err();
    assert_eq!(again.code(), Code::FailedPrecondition);
    assert_eq!(error::reason_of(&again).as_deref(), Some(reason::STUDY_FINISHED));
    for name in [&queued.name, &running.name] {
        client.delete_study(from("ann", v1::DeleteStudyRequest { name: name.clone() })).await.unwrap();
        let gone = client.get_study(v1::GetStudyRequest { name: name.clone() }).await.unwrap_err();
        assert_eq!(gone.code(), Code::NotFound);
        let gone = client.delete_study(from("ann", v1::DeleteStudyRequest { name: name.clone() })).await.unwrap_err();
        assert_eq!(gone.code(), Code::NotFound);
        let watch = client.watch_study(v1::WatchStudyRequest { name: name.clone(), from_step: 0 }).await;
        assert_eq!(watch.unwrap_err().code(), Code::NotFound);
    }
    server.handle.shutdown().await;
}

#[tokio::test]
async fn a_finished_study_succeeds_and_cannot_be_cancelled() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    let record = create(&mut client, "ann", "[task]\nt_end = 0.05").await;
    let done = wait_for(&mut client, &record.name, State::Succeeded).await;
    assert_eq!(done.steps_done, done.total_steps);
    let refused = client.cancel_study(from("ann", v1::CancelStudyRequest { name: record.name })).await.unwrap_err();
    assert_eq!(refused.code(), Code::FailedPrecondition);
    server.handle.shutdown().await;
}

#[tokio::test]
async fn malformed_names_and_requests_name_their_field() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    for name in ["", "studies/", "studies/x", "jobs/1", "studies/0"] {
        let refused = client.get_study(v1::GetStudyRequest { name: name.into() }).await.unwrap_err();
        assert_eq!(refused.code(), Code::InvalidArgument, "{name:?}");
        assert_eq!(error::field_errors(&refused)[0].field, "name");
    }
    let missing = client.get_study(v1::GetStudyRequest { name: "studies/999".into() }).await.unwrap_err();
    assert_eq!(
        (missing.code(), error::reason_of(&missing).as_deref()),
        (Code::NotFound, Some(reason::STUDY_NOT_FOUND))
    );
    let no_study = client.create_study(v1::CreateStudyRequest::default()).await.unwrap_err();
    assert_eq!(error::field_errors(&no_study)[0].field, "study");
    let long_id = v1::CreateStudyRequest { request_id: "x".repeat(129), ..create_request(SMALL) };
    let refused = client.create_study(long_id).await.unwrap_err();
    assert_eq!(error::field_errors(&refused)[0].field, "request_id");
    server.handle.shutdown().await;
}
