//! Who may call and what they may do: tokens on TCP, the caller's OS user
//! on the socket, the owner rule for cancel and delete, visibility, page
//! tokens bound to their caller, the priority ceiling and the per-owner
//! limits, and the refusals of a malformed, unknown or revoked token.

use std::process::Command;
use std::time::{Duration, Instant};

use rmuq_proto::StudiesClient;
use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use rmuq_server::identity::Visibility;
use tonic::transport::Channel;
use tonic::{Code, Request};

use crate::support::*;

/// A client that adds no token.
async fn bare(server: &TestServer) -> StudiesClient<Channel> {
    StudiesClient::new(Channel::from_shared(server.url()).unwrap().connect().await.unwrap())
}

fn get_request(name: &str) -> v1::GetStudyRequest {
    v1::GetStudyRequest { name: name.into() }
}

fn with_auth<T>(value: &str, message: T) -> Request<T> {
    let mut request = Request::new(message);
    request.metadata_mut().insert("authorization", value.parse().unwrap());
    request
}

/// `rmuq-server token ...` on `db`, returning its stdout.
fn token_command(db: &std::path::Path, args: &[&str]) -> String {
    let output =
        Command::new(env!("CARGO_BIN_EXE_rmuq-server")).arg("token").args(args).arg("--db").arg(db).output().unwrap();
    assert!(output.status.success(), "token {args:?}: {}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8(output.stdout).unwrap()
}

#[tokio::test]
async fn tcp_calls_need_a_well_formed_known_unrevoked_token() {
    let server = TestServer::start(|_| {}).await;
    let mut bare = bare(&server).await;
    let missing = bare.get_study(get_request("studies/1")).await.unwrap_err();
    assert_eq!(missing.code(), Code::Unauthenticated);
    assert_eq!(error::reason_of(&missing).as_deref(), Some(reason::TOKEN_REQUIRED));
    assert!(missing.message().contains("rmuq-server token create"), "{}", missing.message());

    for (header, says) in [
        ("Basic YWxhZGRpbg==", "must be `Bearer TOKEN`"),
        ("Bearer nonsense", "malformed token"),
        (&format!("Bearer rmuq_{}", "0".repeat(64)), "unknown token"),
    ] {
        let refused = bare.get_study(with_auth(header, get_request("studies/1"))).await.unwrap_err();
        assert_eq!(refused.code(), Code::Unauthenticated, "{header}");
        assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::TOKEN_INVALID));
        assert!(refused.message().contains(says), "{header}: {}", refused.message());
    }

    // A token made by the command line while the server runs works at once,
    // and stops working at once when revoked.
    let db = server._dir.path().join("rmuq.db");
    let token = token_command(&db, &["create", "--owner", "dee"]).trim().to_string();
    let auth = format!("Bearer {token}");
    let created = bare.create_study(with_auth(&auth, create_request(SMALL))).await.unwrap().into_inner();
    assert_eq!(created.owner, "dee");
    let listing = token_command(&db, &["list"]);
    let line = listing.lines().find(|l| l.contains(" dee ")).expect("the new token is listed");
    assert!(!listing.contains(&token), "the list never shows a token");
    let id = line.split_whitespace().next().unwrap();
    assert!(token_command(&db, &["revoke", id]).contains("revoked"));
    let revoked = bare.get_study(with_auth(&auth, get_request(&created.name))).await.unwrap_err();
    assert_eq!(revoked.code(), Code::Unauthenticated);
    assert!(revoked.message().contains("was revoked"), "{}", revoked.message());
    let listing = token_command(&db, &["list"]);
    assert!(listing.lines().any(|l| l.contains(" dee ") && l.trim_end().ends_with('Z')), "{listing}");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn only_the_owner_or_an_admin_cancels_or_deletes() {
    let server = TestServer::start(|c| c.max_running = 1).await;
    let mut client = server.client().await;
    let blocker = create(&mut client, "ann", &long(3)).await;
    let queued = create(&mut client, "ann", SMALL).await;
    let refused =
        client.cancel_study(from("bob", v1::CancelStudyRequest { name: queued.name.clone() })).await.unwrap_err();
    assert_eq!(refused.code(), Code::PermissionDenied);
    assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::NOT_OWNER));
    assert_eq!(refused.message(), format!("only the owner (ann) or an admin may cancel {}", queued.name));
    assert_eq!(get(&mut client, &queued.name).await.state, State::Queued as i32, "nothing changed");

    // An admin may cancel anyone's; the owner may delete it, nobody else.
    client.cancel_study(from("ops", v1::CancelStudyRequest { name: blocker.name.clone() })).await.unwrap();
    client.cancel_study(from("ann", v1::CancelStudyRequest { name: queued.name.clone() })).await.unwrap();
    let refused =
        client.delete_study(from("bob", v1::DeleteStudyRequest { name: queued.name.clone() })).await.unwrap_err();
    assert_eq!(refused.message(), format!("only the owner (ann) or an admin may delete {}", queued.name));
    client.delete_study(from("ann", v1::DeleteStudyRequest { name: queued.name.clone() })).await.unwrap();
    client.delete_study(from("ops", v1::DeleteStudyRequest { name: blocker.name.clone() })).await.unwrap();
    server.handle.shutdown().await;
}

#[tokio::test]
async fn the_owner_header_may_only_name_the_caller() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    let mut claim = from("ann", create_request(SMALL));
    claim.metadata_mut().insert("x-rmuq-owner", "mallory".parse().unwrap());
    let refused = client.create_study(claim).await.unwrap_err();
    assert_eq!(refused.code(), Code::PermissionDenied);
    assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::OWNER_MISMATCH));
    let mut honest = from("ann", create_request(SMALL));
    honest.metadata_mut().insert("x-rmuq-owner", "ann".parse().unwrap());
    assert_eq!(client.create_study(honest).await.unwrap().into_inner().owner, "ann");

    // On the socket the owner is this process's OS user, whatever the header says.
    let me = rmuq_server::os_user::name_of(rmuq_server::os_user::current_uid());
    let mut local = server.socket_client().await;
    let mine = local.create_study(create_request(SMALL)).await.unwrap().into_inner();
    assert_eq!(mine.owner, me);
    let mut claim = Request::new(get_request(&mine.name));
    claim.metadata_mut().insert("x-rmuq-owner", "mallory".parse().unwrap());
    let refused = local.get_study(claim).await.unwrap_err();
    assert_eq!(refused.code(), Code::PermissionDenied);
    assert!(refused.message().contains("operating-system user"), "{}", refused.message());
    server.handle.shutdown().await;
}

#[tokio::test]
async fn owner_visibility_hides_other_owners_studies_except_from_admins() {
    let server = TestServer::start(|c| c.access.visibility = Visibility::Owner).await;
    let mut client = server.client().await;
    let ann = create(&mut client, "ann", SMALL).await;
    let bob = create(&mut client, "bob", SMALL).await;
    let hidden = client.get_study(from("bob", get_request(&ann.name))).await.unwrap_err();
    assert_eq!(hidden.code(), Code::NotFound, "another owner's study is not told to exist");
    let watch = client.watch_study(from("bob", v1::WatchStudyRequest { name: ann.name.clone(), from_step: 0 })).await;
    assert_eq!(watch.unwrap_err().code(), Code::NotFound);
    let cancel = client.cancel_study(from("bob", v1::CancelStudyRequest { name: ann.name.clone() })).await;
    assert_eq!(cancel.unwrap_err().code(), Code::NotFound);

    let list =
        |owner: &str, filter: &str| from(owner, v1::ListStudiesRequest { owner: filter.into(), ..Default::default() });
    let names = |r: v1::ListStudiesResponse| r.studies.into_iter().map(|s| s.name).collect::<Vec<_>>();
    assert_eq!(names(client.list_studies(list("bob", "")).await.unwrap().into_inner()), vec![bob.name.clone()]);
    assert!(names(client.list_studies(list("bob", "ann")).await.unwrap().into_inner()).is_empty());
    assert_eq!(
        names(client.list_studies(list("ops", "")).await.unwrap().into_inner()),
        vec![bob.name, ann.name.clone()]
    );
    assert_eq!(client.get_study(from("ops", get_request(&ann.name))).await.unwrap().into_inner().owner, "ann");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn a_page_token_is_refused_from_another_caller() {
    let server = TestServer::start(|c| c.max_running = 1).await;
    let mut client = server.client().await;
    for _ in 0..3 {
        create(&mut client, "ann", "[task]\nt_end = 0.05").await;
    }
    let first = from("ann", v1::ListStudiesRequest { page_size: 1, ..Default::default() });
    let token = client.list_studies(first).await.unwrap().into_inner().next_page_token;
    assert!(!token.is_empty());
    let next = |owner: &str| {
        from(owner, v1::ListStudiesRequest { page_size: 1, page_token: token.clone(), ..Default::default() })
    };
    assert_eq!(client.list_studies(next("ann")).await.unwrap().into_inner().studies.len(), 1);
    let refused = client.list_studies(next("bob")).await.unwrap_err();
    assert_eq!(refused.code(), Code::InvalidArgument);
    assert_eq!(error::field_errors(&refused)[0].field, "page_token");
    assert!(refused.message().contains("same caller"), "{}", refused.message());
    server.handle.shutdown().await;
}

#[tokio::test]
async fn unknown_and_malformed_study_names_are_told_apart() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    let missing = client.get_study(get_request("studies/999")).await.unwrap_err();
    assert_eq!((missing.code(), missing.message()), (Code::NotFound, "no study studies/999"));
    for name in ["bogus", "studies/", "studies/-1", "studies/0"] {
        let refused = client.get_study(get_request(name)).await.unwrap_err();
        assert_eq!(refused.code(), Code::InvalidArgument, "{name}");
        assert_eq!(error::field_errors(&refused)[0].field, "name");
    }
    server.handle.shutdown().await;
}

#[tokio::test]
async fn raised_priorities_are_for_admins() {
    let server = TestServer::start(|c| c.limits.max_priority = 2).await;
    let mut client = server.client().await;
    let at_ceiling = v1::CreateStudyRequest { priority: 2, ..create_request(SMALL) };
    client.create_study(from("ann", at_ceiling)).await.unwrap();
    let above = v1::CreateStudyRequest { priority: 3, ..create_request(SMALL) };
    let refused = client.create_study(from("ann", above.clone())).await.unwrap_err();
    assert_eq!(refused.code(), Code::PermissionDenied);
    assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::PRIORITY_RESERVED));
    assert!(
        refused.message().contains("priority 3") && refused.message().contains("ceiling of 2"),
        "{}",
        refused.message()
    );
    assert_eq!(client.create_study(from("ops", above)).await.unwrap().into_inner().priority, 3);
    server.handle.shutdown().await;
}

#[tokio::test]
async fn queued_work_per_owner_is_bounded_by_sample_steps() {
    // 250 samples × 1201 reported steps = 300,250 sample-steps each.
    let server = TestServer::start(|c| {
        c.max_running = 1;
        c.limits.max_queued_sample_steps_per_owner = 500_000;
    })
    .await;
    let mut client = server.client().await;
    let blocker = create(&mut client, "cy", &long(2)).await;
    wait_for(&mut client, &blocker.name, State::Running).await;
    let work = "samples = 250\n[task]\nt_end = 6.0";
    create(&mut client, "ann", work).await;
    let refused = client.create_study(from("ann", create_request(work))).await.unwrap_err();
    assert_eq!(refused.code(), Code::ResourceExhausted);
    assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::OWNER_LIMIT));
    let message = refused.message();
    assert!(message.contains("max_queued_sample_steps_per_owner = 500000"), "{message}");
    assert!(message.contains("has 300250 sample-steps queued and this study adds 300250"), "{message}");
    create(&mut client, "bob", work).await;
    client.cancel_study(from("cy", v1::CancelStudyRequest { name: blocker.name })).await.unwrap();
    server.handle.shutdown().await;
}

#[tokio::test]
async fn an_owner_at_the_running_limit_waits_without_holding_up_others() {
    let _turn = heavy().await;
    let server = TestServer::start(|c| {
        c.max_running = 2;
        c.threads = 2;
        c.limits.max_running_per_owner = 1;
    })
    .await;
    let mut client = server.client().await;
    let first = create(&mut client, "ann", &long(11)).await;
    let second = create(&mut client, "ann", &long(12)).await;
    let bob = create(&mut client, "bob", "[task]\nt_end = 0.05").await;
    wait_for(&mut client, &first.name, State::Running).await;
    wait_for(&mut client, &bob.name, State::Succeeded).await;
    assert_eq!(get(&mut client, &second.name).await.state, State::Queued as i32, "ann's second waits");
    assert_eq!(get(&mut client, &first.name).await.state, State::Running as i32);
    for study in [&first, &second] {
        client.cancel_study(from("ann", v1::CancelStudyRequest { name: study.name.clone() })).await.unwrap();
    }
    server.handle.shutdown().await;
}

#[tokio::test]
async fn an_owner_over_the_request_rate_is_slowed_and_others_are_not() {
    let server = TestServer::start(|c| {
        c.transport.requests_per_second_per_owner = 0.5;
        c.transport.request_burst_per_owner = 3.0;
    })
    .await;
    let mut client = server.client().await;
    for _ in 0..3 {
        assert_eq!(client.get_study(from("ann", get_request("studies/9"))).await.unwrap_err().code(), Code::NotFound);
    }
    let refused = client.get_study(from("ann", get_request("studies/9"))).await.unwrap_err();
    assert_eq!(refused.code(), Code::ResourceExhausted);
    assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::RATE_LIMITED));
    assert!(refused.message().contains("requests_per_second_per_owner"), "{}", refused.message());
    assert_eq!(client.get_study(from("bob", get_request("studies/9"))).await.unwrap_err().code(), Code::NotFound);
    server.handle.shutdown().await;
}

#[tokio::test]
async fn a_huge_header_is_refused_and_the_server_goes_on() {
    let server = TestServer::start(|_| {}).await;
    let mut client = server.client().await;
    let mut huge = from("ann", get_request("studies/1"));
    huge.metadata_mut().insert("x-padding", "a".repeat(64 << 10).parse().unwrap());
    let refused = client.get_study(huge).await.unwrap_err();
    assert_ne!(refused.code(), Code::Ok);
    assert_ne!(refused.code(), Code::NotFound, "the request never reached the handler");
    let mut fresh = server.client().await;
    assert_eq!(fresh.get_study(from("ann", get_request("studies/1"))).await.unwrap_err().code(), Code::NotFound);
    server.handle.shutdown().await;
}

#[tokio::test]
async fn connections_that_never_speak_cost_only_their_slot() {
    let server = TestServer::start(|_| {}).await;
    let addr = server.handle.tcp_addr().unwrap();
    let socket = server.handle.socket().unwrap().to_owned();
    let mut silent_tcp = Vec::new();
    let mut silent_unix = Vec::new();
    for _ in 0..64 {
        silent_tcp.push(tokio::net::TcpStream::connect(addr).await.unwrap());
        silent_unix.push(tokio::net::UnixStream::connect(&socket).await.unwrap());
    }
    let started = Instant::now();
    let mut client = server.client().await;
    let answered =
        tokio::time::timeout(Duration::from_secs(5), client.get_study(from("ann", get_request("studies/1")))).await;
    assert_eq!(answered.expect("answered while 128 connections sit silent").unwrap_err().code(), Code::NotFound);
    let mut local = server.socket_client().await;
    let created = tokio::time::timeout(Duration::from_secs(5), local.create_study(create_request(SMALL))).await;
    assert!(created.expect("the socket answers too").is_ok());
    assert!(started.elapsed() < Duration::from_secs(5));
    drop((silent_tcp, silent_unix));
    server.handle.shutdown().await;
}

/// Fast pings and a short idle timeout, so that the test waits seconds.
fn quick_idle(config: &mut rmuq_server::Config) {
    config.transport.keepalive_interval_seconds = 0.2;
    config.transport.keepalive_timeout_seconds = 0.3;
    config.transport.idle_timeout_seconds = 1.0;
}

#[tokio::test]
async fn a_silent_connection_is_closed_after_the_idle_timeout() {
    use tokio::io::AsyncReadExt;
    let server = TestServer::start(quick_idle).await;
    let mut tcp = tokio::net::TcpStream::connect(server.handle.tcp_addr().unwrap()).await.unwrap();
    let mut unix = tokio::net::UnixStream::connect(server.handle.socket().unwrap()).await.unwrap();
    let started = Instant::now();
    let mut sink = Vec::new();
    // The server closes: the read ends (EOF or reset) instead of waiting for ever.
    let tcp_closed = tokio::time::timeout(Duration::from_secs(20), tcp.read_to_end(&mut sink)).await;
    let unix_closed = tokio::time::timeout(Duration::from_secs(20), unix.read_to_end(&mut sink)).await;
    assert!(tcp_closed.is_ok(), "a silent TCP connection stayed open");
    assert!(unix_closed.is_ok(), "a silent Unix connection stayed open");
    assert!(started.elapsed() >= Duration::from_secs(1), "closed before the idle timeout");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn a_quiet_but_healthy_client_keeps_its_connection() {
    let server = TestServer::start(quick_idle).await;
    let connects = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let addr = server.handle.tcp_addr().unwrap();
    let counted = connects.clone();
    let channel =
        tonic::transport::Endpoint::from_shared(server.url())
            .unwrap()
            .connect_with_connector(tower::service_fn(move |_| {
                counted.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                async move {
                    Ok::<_, std::io::Error>(hyper_util::rt::TokioIo::new(tokio::net::TcpStream::connect(addr).await?))
                }
            }))
            .await
            .unwrap();
    let mut client = StudiesClient::with_interceptor(channel, Bearer);
    for _ in 0..2 {
        let missing = client.get_study(from("ann", get_request("studies/1"))).await.unwrap_err();
        assert_eq!(missing.code(), Code::NotFound);
        // Three idle timeouts without a call: the client's answers to the
        // server's pings are what keep the connection open.
        tokio::time::sleep(Duration::from_secs(3)).await;
    }
    assert_eq!(connects.load(std::sync::atomic::Ordering::SeqCst), 1, "the connection was cut and remade");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn plaintext_off_loopback_needs_the_loud_flag() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = config_in(dir.path());
    config.listen = Some("0.0.0.0:0".parse().unwrap());
    let refused = rmuq_server::start(config.clone()).await.err().expect("refused without TLS");
    assert!(refused.to_string().contains("--insecure-plaintext-on-network"), "{refused}");
    config.insecure_plaintext_on_network = true;
    let server = rmuq_server::start(config).await.expect("started with the flag");
    server.shutdown().await;
    let mut neither = config_in(dir.path());
    (neither.socket, neither.listen) = (None, None);
    assert!(rmuq_server::start(neither).await.err().unwrap().to_string().contains("no listener"));
}
