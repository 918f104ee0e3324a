//! `/metrics`: a scrape after a study shows what the server did, in the
//! Prometheus text format, and on a shared database the leases too.

use std::net::SocketAddr;
use std::path::PathBuf;

use tokio::io::{AsyncReadExt, AsyncWriteExt};

use crate::postgres::Cluster;
use crate::support::*;

/// `GET path` over HTTP/1.1: the status line, the headers and the body.
async fn get_http(addr: SocketAddr, path: &str) -> (String, String) {
    let mut stream = tokio::net::TcpStream::connect(addr).await.unwrap();
    let request = format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
    stream.write_all(request.as_bytes()).await.unwrap();
    let mut response = String::new();
    stream.read_to_string(&mut response).await.unwrap();
    let (head, body) = response.split_once("\r\n\r\n").expect("a head and a body");
    (head.to_string(), body.to_string())
}

/// The value of the sample line that starts with `series` (name and labels).
fn value(body: &str, series: &str) -> f64 {
    let line = body.lines().find(|l| l.starts_with(series) && !l.starts_with('#'));
    let line = line.unwrap_or_else(|| panic!("no {series} in\n{body}"));
    line.rsplit(' ').next().unwrap().parse().unwrap()
}

#[tokio::test]
async fn a_scrape_after_a_study_counts_it_its_work_and_its_store_writes() {
    let server = TestServer::start(|c| c.metrics = Some("127.0.0.1:0".parse().unwrap())).await;
    let addr = server.handle.metrics_addr().expect("metrics are served");
    assert!(addr.ip().is_loopback());
    let mut client = server.client().await;
    let record = create(&mut client, "ann", SMALL).await;
    let watched = watch(&mut client, &record.name, 0).await;
    assert!(watched.summary.is_some());

    let (head, body) = get_http(addr, "/metrics").await;
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
    assert!(head.to_ascii_lowercase().contains("content-type: text/plain; version=0.0.4"), "{head}");
    assert_eq!(value(&body, "rmuq_studies{state=\"succeeded\"}"), 1.0);
    assert_eq!(value(&body, "rmuq_studies{state=\"queued\"}"), 0.0);
    assert_eq!(value(&body, "rmuq_running_studies"), 0.0);
    // SMALL has 12 samples.
    let steps = steps(&watched.windows).len();
    assert_eq!(value(&body, "rmuq_sample_steps_total"), (12 * steps) as f64);
    let windows = watched.windows.len() as f64;
    assert_eq!(value(&body, "rmuq_store_seconds_count{operation=\"put_window\"}"), windows);
    assert_eq!(value(&body, "rmuq_watchers"), 0.0, "the watch has ended");
    assert_eq!(value(&body, "rmuq_lease_renewals_total"), 0.0, "a SQLite server holds no leases");

    let (head, _) = get_http(addr, "/").await;
    assert!(head.starts_with("HTTP/1.1 404"), "{head}");
    server.handle.shutdown().await;
}

#[tokio::test]
async fn a_server_on_a_shared_database_reports_its_claims_and_renewals() {
    let cluster = Cluster::start();
    let db = PathBuf::from(&cluster.url);
    let server = TestServer::start(|c| {
        c.db = db.clone();
        c.metrics = Some("127.0.0.1:0".parse().unwrap());
    })
    .await;
    let mut client = server.client().await;
    let record = create(&mut client, "ann", SMALL).await;
    assert!(watch(&mut client, &record.name, 0).await.summary.is_some());
    let (_, body) = get_http(server.handle.metrics_addr().unwrap(), "/metrics").await;
    assert!(value(&body, "rmuq_lease_renewals_total") >= 1.0, "a run renews its lease at once");
    assert!(value(&body, "rmuq_store_seconds_count{operation=\"claim\"}") >= 1.0);
    assert_eq!(value(&body, "rmuq_takeovers_total"), 0.0);
    assert_eq!(value(&body, "rmuq_studies{state=\"succeeded\"}"), 1.0);
    server.handle.shutdown().await;
}
