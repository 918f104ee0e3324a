//! What keeps every response within `max_message_bytes`: bounded study
//! strings and encoded studies, listing pages cut by bytes, and watch
//! windows split by encoded size rather than by step count.

use rmuq_proto::error;
use rmuq_proto::v1;
use tonic::Code;

use crate::support::*;

/// A study of about `rows` × 20 encoded bytes, quick to run.
fn with_table(rows: usize, seed: u64) -> String {
    let rows: Vec<String> = (0..rows).map(|i| format!("[{}, 0.1]", i as f64 * 0.001)).collect();
    format!(
        "samples = 2\nseed = {seed}\n[task]\nt_end = 0.05\n[uncertainty]\nmodel = \"random_matrix\"\n\
         [uncertainty.random_matrix]\nsigma_m = [{}]\nsigma_c = 0\nsigma_e = 0\n",
        rows.join(", ")
    )
}

#[tokio::test]
async fn a_huge_name_or_study_is_refused_by_field_before_it_is_stored() {
    let server = TestServer::start(|c| c.limits.max_study_bytes = 16 << 10).await;
    let mut client = server.client().await;
    let mut huge = study(SMALL);
    huge.name = Some("x".repeat(2_500_000));
    let request = v1::CreateStudyRequest { study: Some(huge), ..Default::default() };
    let refused = client.create_study(request).await.unwrap_err();
    assert_eq!(refused.code(), Code::InvalidArgument);
    assert_eq!(error::field_errors(&refused)[0].field, "name", "{refused:?}");

    let refused = client.create_study(create_request(&with_table(2_000, 1))).await.unwrap_err();
    assert_eq!(refused.code(), Code::InvalidArgument);
    let fields = error::field_errors(&refused);
    assert_eq!(fields[0].field, "study", "{refused:?}");
    assert!(fields[0].message.contains("at most 16384"), "{}", fields[0].message);
    let listed = client.list_studies(v1::ListStudiesRequest::default()).await.unwrap().into_inner();
    assert!(listed.studies.is_empty(), "nothing refused was stored");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn listing_pages_are_cut_to_fit_a_message_and_page_through_everything() {
    let server = TestServer::start(|c| {
        c.limits.max_message_bytes = 64 << 10;
        c.limits.max_study_bytes = 16 << 10;
    })
    .await;
    let mut client = server.client().await;
    let mut created = Vec::new();
    for seed in 0..8 {
        created.push(create(&mut client, "ann", &with_table(700, seed)).await.name);
    }
    let mut listed = Vec::new();
    let mut token = String::new();
    let mut pages = 0;
    loop {
        let request = v1::ListStudiesRequest { page_size: 100, page_token: token.clone(), ..Default::default() };
        let page = client.list_studies(request).await.expect("every page fits in a message").into_inner();
        assert!(!page.studies.is_empty());
        listed.extend(page.studies.into_iter().map(|s| s.name));
        pages += 1;
        if page.next_page_token.is_empty() {
            break;
        }
        token = page.next_page_token;
    }
    assert!(pages > 1, "eight records of ~14 kB do not fit in one 64 kB message");
    created.reverse();
    assert_eq!(listed, created, "every study once, newest first");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn watches_of_windows_larger_than_a_message_are_split_by_size() {
    let server = TestServer::start(|c| c.limits.max_message_bytes = rmuq_server::limits::MIN_MESSAGE_BYTES).await;
    let mut client = server.client().await;
    // 201 steps of three series in one window: about 250 kB, nearly four times the limit.
    let text = SMALL.replace("window_steps = 10", "window_steps = 201").replace("t_end = 0.5", "t_end = 1.0");
    let created = create(&mut client, "ann", &text).await;
    let watched = watch(&mut client, &created.name, 0).await;
    assert!(watched.status.is_none(), "the stream ended well: {:?}", watched.status);
    let (windows, _) = direct(&text);
    assert_eq!(steps(&watched.windows), steps(&windows), "every step once, as the engine computed it");
    assert!(watched.windows.len() >= 4, "about 250 kB sent in messages of 64 kB: {}", watched.windows.len());
    server.handle.shutdown().await;
}
