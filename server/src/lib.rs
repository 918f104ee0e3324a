//! The rmuq study service: a long-running gRPC server that owns the
//! machine's cores, queues studies from many users, runs them on the core
//! engine and streams their statistics.
//!
//! The parts, one file each:
//! - [`service`]: the thin `rmuq.v1.Studies` handlers;
//! - [`run`]: the run path, in a folder of its own: the queue task that
//!   owns the queue state (what waits, what runs, who listens), with the
//!   ordering rule in [`scheduler`]; the runner of one study, storing each
//!   window before it is broadcast ([`live`]); the engine bridge; the merge
//!   and the part worker of a study split over several servers;
//! - [`follow`]: one task per WatchStudy stream (or dashboard page),
//!   replaying from the store and following the broadcast;
//! - [`store`]: persistence behind a small trait ([`store::sqlite`] is the
//!   embedded default);
//! - [`lease`]: holding a study claimed from a store several servers share
//!   ([`store::claims`]);
//! - [`retry`]: how the queue lives through a failing store, and
//!   [`health`], which tells clients while it does;
//! - [`identity`]: who is calling (socket peer credentials, bearer
//!   [`token`]s, the [`os_user`] database) and what a caller may read and
//!   change (the rule of every front end), with the per-owner [`rate`] limit;
//! - [`transport`]: the Unix socket and TCP listeners and their limits;
//! - [`metrics`]: the Prometheus endpoint, and [`throughput`], the measured
//!   rate a submission's expected run time is told from;
//! - [`dashboard`]: the queue and live studies in a browser, over the same
//!   queue, store, watches and rules;
//! - [`limits`], [`config`], [`shutdown`], [`telemetry`].
//!
//! A program embeds the server with [`start`] (the `rmuq` CLI does, when no
//! server answers) and stops it with [`ServerHandle::shutdown`]; the
//! `rmuq-server` binary is a thin wrapper over the same two calls.

pub mod config;
pub mod dashboard;
pub mod follow;
pub mod health;
pub mod identity;
pub mod idle;
pub mod lease;
pub mod limits;
pub mod live;
pub mod metrics;
pub mod os_user;
pub mod rate;
pub mod record;
pub mod retry;
pub mod run;
pub mod scheduler;
pub mod service;
pub mod shutdown;
pub mod status;
pub mod store;
pub mod telemetry;
pub mod throughput;
pub mod token;
pub mod transport;

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use rmuq_proto::StudiesServer;
use tokio::sync::{Semaphore, watch as signal};
use tokio::task::JoinHandle;
use tonic::transport::server::TcpIncoming;
use tonic::transport::{Identity as TlsIdentity, ServerTlsConfig};
use tonic_health::ServingStatus;
use tonic_health::server::HealthReporter;
use tower::limit::GlobalConcurrencyLimitLayer;
use tracing::{info, warn};

pub use config::{Config, ConfigFile, LogFormat};
pub use limits::Limits;

use crate::health::Health;
use crate::identity::{Access, Identify, Via};
use crate::rate::RateLimit;
use crate::run::Shared;
use crate::run::queue::{self, QueueHandle};
use crate::service::StudiesService;
use crate::store::{Store, StoreError};

#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("cannot open the study database: {0}")]
    Store(#[from] StoreError),
    #[error("cannot listen on {addr}: {source}")]
    Bind { addr: SocketAddr, source: std::io::Error },
    #[error("cannot serve /metrics on {addr}: {source}")]
    Metrics { addr: SocketAddr, source: std::io::Error },
    #[error("{0}")]
    Dashboard(#[from] dashboard::BindError),
    #[error("cannot listen on the socket {path}: {source}")]
    Socket { path: PathBuf, source: std::io::Error },
    #[error("cannot read {path}: {source}")]
    TlsFile { path: PathBuf, source: std::io::Error },
    #[error("TLS: {0}")]
    Tls(tonic::transport::Error),
    #[error(
        "listening on {0} (off loopback) needs TLS (--tls-cert and --tls-key), or \
         --insecure-plaintext-on-network to send tokens in the clear anyway"
    )]
    PlaintextOnNetwork(SocketAddr),
    #[error("no listener: give --socket or --listen")]
    NoListener,
    #[error("{0}")]
    Setting(String),
    #[error("cannot build the reflection service: {0}")]
    Reflection(#[from] tonic_reflection::server::Error),
}

/// A running server.
pub struct ServerHandle {
    tcp_addr: Option<SocketAddr>,
    metrics_addr: Option<SocketAddr>,
    dashboard_url: Option<String>,
    dashboard_addr: Option<SocketAddr>,
    tls: bool,
    socket: Option<PathBuf>,
    stop: signal::Sender<bool>,
    queue: QueueHandle,
    store: Arc<dyn Store>,
    health: HealthReporter,
    serve: Vec<JoinHandle<Result<(), tonic::transport::Error>>>,
    metrics_task: Option<JoinHandle<()>>,
    dashboard_task: Option<JoinHandle<()>>,
    grace: std::time::Duration,
}

type Serving = JoinHandle<Result<(), tonic::transport::Error>>;

/// Opens the database, requeues the studies a previous run left unfinished,
/// binds the socket and the TCP listener (each if configured) and starts
/// serving. Returns once both are bound.
pub async fn start(config: Config) -> Result<ServerHandle, StartError> {
    let store = store::Location::of(&config.db).open().await?;
    start_with_store(config, store).await
}

/// [`start`] on a store the caller opened (`config.db` is then only logged):
/// for another backend, or for a test that keeps a handle on the store to
/// make it fail.
pub async fn start_with_store(config: Config, store: Arc<dyn Store>) -> Result<ServerHandle, StartError> {
    config.transport.check().map_err(StartError::Setting)?;
    if config.lease < lease::MIN_LEASE {
        let least = lease::MIN_LEASE.as_secs_f64();
        return Err(StartError::Setting(format!("lease_seconds must be at least {least} (got {:?})", config.lease)));
    }
    if config.socket.is_none() && config.listen.is_none() {
        return Err(StartError::NoListener);
    }
    let tls = match (&config.tls, config.listen) {
        (Some(files), _) => Some(tls_config(files, &config)?),
        (None, Some(addr)) if transport::off_loopback(&addr) => {
            if !config.insecure_plaintext_on_network {
                return Err(StartError::PlaintextOnNetwork(addr));
            }
            warn!(%addr, "serving PLAINTEXT on a network address: bearer tokens can be read by anyone on the path");
            None
        }
        (None, _) => None,
    };
    // Bind first: a socket another server answers on is refused before
    // this one touches the queue, and a failure leaves nothing half-started.
    let socket = match &config.socket {
        Some(path) => Some(
            transport::bind_socket(path, config.socket_mode)
                .map_err(|source| StartError::Socket { path: path.clone(), source })?,
        ),
        None => None,
    };
    let tcp = match config.listen {
        Some(addr) => {
            Some(TcpIncoming::bind(addr).map_err(|source| StartError::Bind { addr, source })?.with_nodelay(Some(true)))
        }
        None => None,
    };
    let tcp_addr = match &tcp {
        Some(incoming) => Some(incoming.local_addr().map_err(|source| StartError::Bind {
            addr: config.listen.unwrap_or_else(|| SocketAddr::from(([0, 0, 0, 0], 0))),
            source,
        })?),
        None => None,
    };

    let pool = Arc::new(rmuq::thread_pool(config.threads));
    let shared = Arc::new(Shared {
        store: store.clone(),
        pool: pool.clone(),
        limits: config.limits,
        stopping: AtomicBool::new(false),
        cluster: store.claims().map(|_| lease::Cluster::new(config.server_name.clone(), config.lease)),
        metrics: Arc::new(metrics::Metrics::default()),
        throughput: Arc::new(throughput::Throughput::measured(store.as_ref()).await?),
    });
    let throughput = shared.throughput.clone();
    let metrics_listener = match config.metrics {
        Some(addr) => {
            let failed = |source| StartError::Metrics { addr, source };
            let listener = metrics::bind(addr).await.map_err(failed)?;
            let bound = listener.local_addr().map_err(failed)?;
            Some((listener, bound))
        }
        None => None,
    };
    let metrics_addr = metrics_listener.as_ref().map(|(_, bound)| *bound);
    let dashboard = match config.http {
        Some(addr) => Some(dashboard::bind(&dashboard_settings(addr, &config)).await?),
        None => None,
    };
    let dashboard_url = dashboard.as_ref().map(|d| d.url().to_owned());
    let dashboard_addr = dashboard.as_ref().map(|d| d.addr());
    let metrics = shared.metrics.clone();
    let (health, health_service) = tonic_health::server::health_reporter();
    let settings = queue::Settings {
        max_running: config.max_running,
        store_retry_for: config.store_retry_for,
        health: Health::new(health.clone()),
    };
    let queue = queue::start(shared, settings).await?;

    let (stop, stopped) = signal::channel(false);
    health.set_serving::<StudiesServer<StudiesService>>().await;
    let access = Arc::new(config.access.clone());
    let watchers = Arc::new(Semaphore::new(config.limits.max_watchers));
    let listener = Listener {
        store: store.clone(),
        queue: queue.clone(),
        config: &config,
        access: access.clone(),
        watchers: watchers.clone(),
        rate: Arc::new(
            RateLimit::new(config.transport.requests_per_second_per_owner, config.transport.request_burst_per_owner)
                .counted(metrics.clone()),
        ),
        concurrency: GlobalConcurrencyLimitLayer::new(config.transport.max_concurrent_requests),
        throughput,
        stopped: stopped.clone(),
        health_service,
        links: dashboard.as_ref().map(|d| Arc::new(d.links())),
    };
    let serves_tls = tls.is_some() && tcp.is_some();
    let mut serve: Vec<Serving> = Vec::new();
    if let Some(incoming) = socket {
        serve.push(listener.serve(Via::Socket, None, incoming)?);
    }
    if let Some(incoming) = tcp {
        serve.push(listener.serve(Via::Tcp, tls, incoming)?);
    }
    let metrics_task = metrics_listener.map(|(listener, _)| {
        let watchers = metrics::Watchers { permits: watchers.clone(), max: config.limits.max_watchers };
        metrics::serve(listener, metrics::Endpoint { metrics, store: store.clone(), watchers }, stopped.clone())
    });
    let dashboard_task = dashboard.map(|bound| {
        let parts = dashboard::Parts {
            store: store.clone(),
            queue: queue.clone(),
            access: access.clone(),
            rate: listener.rate.clone(),
            watchers: watchers.clone(),
            limits: config.limits,
        };
        dashboard::serve(bound, parts, stopped.clone())
    });
    info!(
        socket = %config.socket.as_deref().map_or("none".into(), |p| p.display().to_string()),
        tcp = %tcp_addr.map_or("none".into(), |a| a.to_string()),
        metrics = %metrics_addr.map_or("none".into(), |a| a.to_string()),
        dashboard = %dashboard_url.as_deref().unwrap_or("none"),
        db = %store::Location::of(&config.db),
        threads = pool.current_num_threads(),
        max_running = config.max_running,
        visibility = ?access.visibility,
        "serving rmuq.v1.Studies"
    );
    Ok(ServerHandle {
        tcp_addr,
        metrics_addr,
        metrics_task,
        dashboard_url,
        dashboard_addr,
        dashboard_task,
        tls: serves_tls,
        socket: config.socket.clone(),
        stop,
        queue,
        store,
        health,
        serve,
        grace: config.shutdown_grace,
    })
}

/// The dashboard's listener: its own address, the TCP listener's TLS files.
fn dashboard_settings(addr: SocketAddr, config: &Config) -> dashboard::Settings {
    dashboard::Settings {
        addr,
        hosts: config.http_hosts.clone(),
        tls: config.tls.clone(),
        insecure_plaintext_on_network: config.insecure_plaintext_on_network,
        tls_handshake_timeout: config.transport.tls_handshake_timeout(),
    }
}

/// The TLS settings of the TCP listener, from its PEM files.
fn tls_config(files: &transport::TlsFiles, config: &Config) -> Result<ServerTlsConfig, StartError> {
    let read =
        |path: &Path| std::fs::read(path).map_err(|source| StartError::TlsFile { path: path.to_owned(), source });
    let mut tls = ServerTlsConfig::new()
        .identity(TlsIdentity::from_pem(read(&files.cert)?, read(&files.key)?))
        .timeout(config.transport.tls_handshake_timeout());
    if let Some(ca) = &files.client_ca {
        tls = tls.client_ca_root(tonic::transport::Certificate::from_pem(read(ca)?));
    }
    Ok(tls)
}

/// What every listener shares; [`Listener::serve`] adds one.
struct Listener<'a, H> {
    store: Arc<dyn Store>,
    queue: QueueHandle,
    config: &'a Config,
    access: Arc<Access>,
    watchers: Arc<Semaphore>,
    rate: Arc<RateLimit>,
    concurrency: GlobalConcurrencyLimitLayer,
    throughput: Arc<throughput::Throughput>,
    stopped: signal::Receiver<bool>,
    health_service: tonic_health::pb::health_server::HealthServer<H>,
    /// Login links of the dashboard, when it is served.
    links: Option<Arc<dashboard::Links>>,
}

impl<H: tonic_health::pb::health_server::Health> Listener<'_, H> {
    fn serve<I, IO, IE>(&self, via: Via, tls: Option<ServerTlsConfig>, incoming: I) -> Result<Serving, StartError>
    where
        I: tokio_stream::Stream<Item = Result<IO, IE>> + Send + 'static,
        IO: tokio::io::AsyncRead + tokio::io::AsyncWrite + tonic::transport::server::Connected + Unpin + Send + 'static,
        IE: Into<Box<dyn std::error::Error + Send + Sync>> + Send + 'static,
    {
        let limits = self.config.limits;
        let transport = self.config.transport;
        let studies = StudiesService {
            queue: self.queue.clone(),
            store: self.store.clone(),
            limits,
            watchers: self.watchers.clone(),
            shutdown: self.stopped.clone(),
            identify: Identify {
                via,
                store: self.store.clone(),
                access: self.access.clone(),
                server_uid: os_user::current_uid(),
            },
            access: self.access.clone(),
            rate: self.rate.clone(),
            throughput: self.throughput.clone(),
            links: self.links.clone(),
        };
        let reflection = || {
            tonic_reflection::server::Builder::configure()
                .register_encoded_file_descriptor_set(rmuq_proto::FILE_DESCRIPTOR_SET)
                .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        };
        let mut builder = tonic::transport::Server::builder()
            .max_concurrent_streams(transport.max_streams_per_connection)
            .http2_max_header_list_size(transport.max_header_bytes)
            .http2_keepalive_interval(Some(transport.keepalive_interval()))
            .http2_keepalive_timeout(Some(transport.keepalive_timeout()))
            .timeout(transport.request_timeout());
        if let Some(tls) = tls {
            builder = builder.tls_config(tls).map_err(StartError::Tls)?;
        }
        let router = builder
            .trace_fn(|request| tracing::info_span!("request", method = %request.uri().path()))
            .layer(self.concurrency.clone())
            .add_service(self.health_service.clone())
            .add_service(reflection().build_v1()?)
            .add_service(reflection().build_v1alpha()?)
            .add_service(
                StudiesServer::new(studies)
                    .max_decoding_message_size(limits.max_message_bytes)
                    .max_encoding_message_size(limits.max_message_bytes),
            );
        let idle = transport.idle_timeout();
        let incoming =
            tokio_stream::StreamExt::map(incoming, move |accepted| accepted.map(|io| idle::IdleLimited::new(io, idle)));
        let mut until = self.stopped.clone();
        Ok(tokio::spawn(router.serve_with_incoming_shutdown(incoming, async move {
            let _ = until.wait_for(|stop| *stop).await;
        })))
    }
}

impl ServerHandle {
    /// The bound TCP address (the actual port when `listen` had port 0).
    pub fn tcp_addr(&self) -> Option<SocketAddr> {
        self.tcp_addr
    }

    /// The bound `/metrics` address, if it is served.
    pub fn metrics_addr(&self) -> Option<SocketAddr> {
        self.metrics_addr
    }

    /// The dashboard's address (`http://127.0.0.1:PORT`), if it is served.
    pub fn dashboard_url(&self) -> Option<&str> {
        self.dashboard_url.as_deref()
    }

    /// The dashboard's bound address (the actual port when `http` had port 0).
    pub fn dashboard_addr(&self) -> Option<SocketAddr> {
        self.dashboard_addr
    }

    /// Whether the TCP listener speaks TLS.
    pub fn tls(&self) -> bool {
        self.tls
    }

    /// The Unix socket's path.
    pub fn socket(&self) -> Option<&Path> {
        self.socket.as_deref()
    }

    /// Stops gracefully (see [`shutdown`]): no new connections, watchers end
    /// with UNAVAILABLE, running studies finish their current window, are
    /// stored and left for rerun, and the database is closed. Bounded by the
    /// configured grace period at each step.
    pub async fn shutdown(self) {
        self.health.set_service_status("", ServingStatus::NotServing).await;
        self.health.set_not_serving::<StudiesServer<StudiesService>>().await;
        let _ = self.stop.send(true);
        shutdown::within(self.grace, "stopping the running studies", self.queue.shutdown()).await;
        for mut serve in self.serve {
            match shutdown::within(self.grace, "closing client connections", &mut serve).await {
                Some(Ok(Err(e))) => warn!(error = %e, "the server stopped with an error"),
                None => serve.abort(),
                _ => {}
            }
        }
        if let Some(task) = self.metrics_task {
            task.abort();
        }
        if let Some(mut task) = self.dashboard_task {
            // Its pages end with their watch streams, which the stop ended.
            if shutdown::within(self.grace, "closing dashboard connections", &mut task).await.is_none() {
                task.abort();
            }
        }
        if let Some(path) = &self.socket {
            // The next server would replace it anyway; removing it tells clients at once.
            let _ = std::fs::remove_file(path);
        }
        if let Err(e) = self.store.close().await {
            warn!(error = %e, "closing the database");
        }
        info!("stopped");
    }
}
