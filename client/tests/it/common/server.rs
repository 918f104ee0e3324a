//! A real rmuq server for one test: on a Unix socket in the test's own
//! directory (what the CLI and the Python package use, as local users do),
//! and on a loopback port chosen by the system, with one bearer token (for
//! the tests that go through TCP, such as the cutting proxy), with its
//! `/metrics` on another loopback port.

use std::io::{Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use rmuq_server::store::sqlite::SqliteStore;
use rmuq_server::store::{NewToken, Store};
use rmuq_server::{Config, Limits, ServerHandle};

pub struct TestServer {
    runtime: tokio::runtime::Runtime,
    handle: Option<ServerHandle>,
    /// `unix:///tmp/.../rmuq.sock`
    pub address: String,
    /// `http://127.0.0.1:PORT`
    pub tcp: String,
    /// A token of owner `tester` for `tcp`.
    pub token: String,
    /// `http://127.0.0.1:PORT/metrics`
    pub metrics: String,
    pub dir: tempfile::TempDir,
}

impl TestServer {
    pub fn start() -> TestServer {
        TestServer::with_limits(Limits::default())
    }

    pub fn with_limits(limits: Limits) -> TestServer {
        TestServer::configured(|config| config.limits = limits)
    }

    /// A server whose settings `configure` changes from the tests' own.
    pub fn configured(configure: impl FnOnce(&mut Config)) -> TestServer {
        let dir = tempfile::tempdir().unwrap();
        let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
        let socket = dir.path().join("rmuq.sock");
        let mut config = Config {
            socket: Some(socket.clone()),
            listen: Some("127.0.0.1:0".parse().unwrap()),
            metrics: Some("127.0.0.1:0".parse().unwrap()),
            db: dir.path().join("server.db"),
            threads: 2,
            max_running: 1,
            shutdown_grace: Duration::from_secs(2),
            ..Config::default()
        };
        configure(&mut config);
        let token = rmuq_server::token::generate().unwrap();
        let handle = runtime.block_on(async {
            let store = SqliteStore::open(&config.db).await.unwrap();
            let new = NewToken {
                hash: rmuq_server::token::hash(&token),
                owner: "tester".into(),
                admin: false,
                create_time: 1,
            };
            store.insert_token(new).await.unwrap();
            store.close().await.unwrap();
            rmuq_server::start(config).await.unwrap()
        });
        let tcp = format!("http://{}", handle.tcp_addr().unwrap());
        let metrics = format!("http://{}/metrics", handle.metrics_addr().unwrap());
        let address = format!("unix://{}", socket.display());
        TestServer { runtime, handle: Some(handle), address, tcp, token, metrics, dir }
    }

    /// `host:port`, for the proxy.
    pub fn socket(&self) -> String {
        self.tcp.trim_start_matches("http://").to_string()
    }

    /// The value of the counter `name` (with its labels, as the text format
    /// writes them: `rmuq_requests_total{outcome="admitted"}`) now; 0 before it counted.
    pub fn counter(&self, name: &str) -> f64 {
        let addr = self.metrics.trim_start_matches("http://").trim_end_matches("/metrics");
        let mut stream = TcpStream::connect(addr).unwrap();
        stream.write_all(b"GET /metrics HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n").unwrap();
        let mut text = String::new();
        stream.read_to_string(&mut text).unwrap();
        let line = text.lines().find(|l| l.split_once(' ').is_some_and(|(n, _)| n == name));
        line.map_or(0.0, |l| l.rsplit(' ').next().unwrap().parse().unwrap())
    }

    /// Client options that carry this server's token.
    pub fn token_options(&self) -> rmuq_client::client::Options {
        rmuq_client::client::Options { token: Some(self.token.clone()), ..Default::default() }
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        if let Some(handle) = self.handle.take() {
            self.runtime.block_on(handle.shutdown());
        }
    }
}

/// A TCP proxy in front of a server that cuts each of its first `cuts`
/// connections once `after_bytes` have gone from the server to the client:
/// a client watching through it loses its connection mid-stream.
pub struct CuttingProxy {
    pub address: String,
    /// Connections cut so far.
    pub cut: Arc<AtomicUsize>,
}

impl CuttingProxy {
    pub fn start(upstream: String, cuts: usize, after_bytes: usize) -> CuttingProxy {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let address = format!("http://{}", listener.local_addr().unwrap());
        let cut = Arc::new(AtomicUsize::new(0));
        let counter = cut.clone();
        std::thread::spawn(move || {
            for (i, client) in listener.incoming().enumerate() {
                let Ok(client) = client else { return };
                let Ok(server) = TcpStream::connect(&upstream) else { return };
                let limit = if i < cuts { Some(after_bytes) } else { None };
                let counter = counter.clone();
                let (c2, s2) = (client.try_clone().unwrap(), server.try_clone().unwrap());
                std::thread::spawn(move || pipe(c2, s2, None, None));
                std::thread::spawn(move || pipe(server, client, limit, Some(counter)));
            }
        });
        CuttingProxy { address, cut }
    }
}

/// Copies `from` to `to`; with a `limit`, closes both ends once it is passed.
fn pipe(mut from: TcpStream, mut to: TcpStream, limit: Option<usize>, counter: Option<Arc<AtomicUsize>>) {
    let mut buf = [0u8; 4096];
    let mut total = 0;
    loop {
        let n = match from.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => n,
        };
        if to.write_all(&buf[..n]).is_err() {
            break;
        }
        total += n;
        if limit.is_some_and(|l| total >= l) {
            if let Some(c) = &counter {
                c.fetch_add(1, Ordering::SeqCst);
            }
            break;
        }
    }
    let _ = from.shutdown(Shutdown::Both);
    let _ = to.shutdown(Shutdown::Both);
}
