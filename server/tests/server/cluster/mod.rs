//! Several servers on one PostgreSQL: the database is the queue. Claims
//! keep the single server's order and limits across servers, a lease that
//! runs out hands the study to another server and fences the old holder,
//! and three real server processes share a batch, follow each other's
//! studies, cancel them, and rerun a killed one's study to the same bytes.
//!
//! The tests, by concept:
//! - [`claims`]: the store's claims and leases, of studies and of parts;
//! - [`servers`]: server processes sharing a queue, killed, partitioned,
//!   restarted, or losing the database;
//! - [`split`]: one study split over several servers.

mod claims;
mod servers;
mod split;

use std::path::PathBuf;
use std::time::Duration;

use rmuq_proto::v1::{self, State};

use crate::postgres::Cluster;
use crate::support::*;

/// Three `rmuq-server` processes on one database, named s0, s1, s2.
struct Three {
    servers: Vec<Option<ServerProcess>>,
    _dir: tempfile::TempDir,
}

impl Three {
    async fn start(cluster: &Cluster) -> Three {
        let dir = tempfile::tempdir().unwrap();
        let db = PathBuf::from(&cluster.url);
        let mut servers = Vec::new();
        for k in 0..3 {
            let name = format!("s{k}");
            let socket = dir.path().join(format!("{name}.sock"));
            let args = ["--server-name", name.as_str(), "--lease-seconds", "1"];
            servers.push(Some(ServerProcess::start_with(&db, &socket, &args).await));
        }
        Three { servers, _dir: dir }
    }

    async fn client(&self, k: usize) -> Client {
        connect(&self.servers[k].as_ref().expect("that server is alive").url).await
    }
}

/// The server holding (or that last ran) the study `name`, and its attempts.
async fn holding(cluster: &Cluster, name: &str) -> (Option<String>, i64) {
    let pool = sqlx::PgPool::connect(&cluster.url).await.unwrap();
    let sql = "SELECT holder, attempts FROM studies WHERE id = $1";
    let row = sqlx::query_as(sql).bind(id_of(name)).fetch_one(&pool).await.unwrap();
    pool.close().await;
    row
}

fn id_of(name: &str) -> i64 {
    name.trim_start_matches("studies/").parse().unwrap()
}

/// The study `name`, asked until the server answers (it refuses with
/// UNAVAILABLE while its database is away).
async fn get_when_answered(client: &mut Client, name: &str) -> v1::StudyRecord {
    for _ in 0..400 {
        if let Ok(record) = client.get_study(v1::GetStudyRequest { name: name.into() }).await {
            return record.into_inner();
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("the server never answered for {name}");
}

/// One in-process server of one engine thread on `cluster`, with a 1 s lease.
async fn one_thread_server_on(cluster: &Cluster) -> TestServer {
    let db = PathBuf::from(&cluster.url);
    TestServer::start(|c| {
        c.db = db.clone();
        c.threads = 1;
        c.lease = Duration::from_secs(1);
    })
    .await
}

/// Stops the database for 2 s (longer than the tests' 1 s lease) and
/// returns it with the study `name`, once it has succeeded after that.
async fn through_an_outage(cluster: Cluster, client: &mut Client, name: &str) -> (Cluster, v1::StudyRecord) {
    // Off the runtime: the server runs on it, and meets the outage live.
    let outage = tokio::task::spawn_blocking(move || {
        cluster.outage(Duration::from_secs(2));
        cluster
    });
    let cluster = outage.await.unwrap();
    let mut done = get_when_answered(client, name).await;
    for _ in 0..2400 {
        if done.state == State::Succeeded as i32 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
        done = get_when_answered(client, name).await;
    }
    assert_eq!(done.state, State::Succeeded as i32, "{done:?}");
    (cluster, done)
}
