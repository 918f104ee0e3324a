//! The rmuq study service: a long-running gRPC server that owns the
//! machine's cores, queues studies from many users, runs them on the core
//! engine and streams their statistics.
//!
//! The parts, one file each:
//! - [`service`]: the thin `rmuq.v1.Studies` handlers;
//! - [`queue`]: the one task that owns the queue state (what waits, what
//!   runs, who listens), with the ordering rule in [`scheduler`];
//! - [`runner`]: one study on the engine, storing each window before it is
//!   broadcast ([`live`]);
//! - [`watch`]: one task per WatchStudy stream, replaying from the store and
//!   following the broadcast;
//! - [`store`]: persistence behind a small trait ([`store::sqlite`] is the
//!   embedded default);
//! - [`retry`]: how the queue lives through a failing store, and
//!   [`health`], which tells clients while it does;
//! - [`limits`], [`config`], [`shutdown`], [`telemetry`].
//!
//! A program embeds the server with [`start`] (the `rmuq` CLI does, when no
//! server answers) and stops it with [`ServerHandle::shutdown`]; the
//! `rmuq-server` binary is a thin wrapper over the same two calls.

pub mod config;
pub mod health;
pub mod limits;
pub mod live;
pub mod queue;
pub mod record;
pub mod retry;
pub mod runner;
pub mod scheduler;
pub mod service;
pub mod shutdown;
pub mod status;
pub mod store;
pub mod telemetry;
pub mod watch;

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use rmuq_proto::StudiesServer;
use tokio::sync::{Semaphore, watch as signal};
use tokio::task::JoinHandle;
use tonic::transport::server::TcpIncoming;
use tonic_health::ServingStatus;
use tonic_health::server::HealthReporter;
use tracing::{info, warn};

pub use config::{Config, ConfigFile, LogFormat};
pub use limits::Limits;

use crate::health::Health;
use crate::queue::QueueHandle;
use crate::service::StudiesService;
use crate::store::sqlite::SqliteStore;
use crate::store::{Store, StoreError};

/// What the queue and the runners share.
pub struct Shared {
    pub store: Arc<dyn Store>,
    /// The engine's workers, shared by every running study.
    pub pool: Arc<rayon::ThreadPool>,
    pub limits: Limits,
    /// Set once a shutdown began: a cancelled engine then means "requeue".
    pub stopping: AtomicBool,
}

#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("cannot open the study database: {0}")]
    Store(#[from] StoreError),
    #[error("cannot listen on {addr}: {source}")]
    Bind { addr: SocketAddr, source: std::io::Error },
    #[error("cannot build the reflection service: {0}")]
    Reflection(#[from] tonic_reflection::server::Error),
}

/// A running server.
pub struct ServerHandle {
    local_addr: SocketAddr,
    stop: signal::Sender<bool>,
    queue: QueueHandle,
    store: Arc<dyn Store>,
    health: HealthReporter,
    serve: JoinHandle<Result<(), tonic::transport::Error>>,
    grace: std::time::Duration,
}

/// Opens the database, requeues the studies a previous run left unfinished,
/// binds `config.listen` and starts serving. Returns once the port is bound.
pub async fn start(config: Config) -> Result<ServerHandle, StartError> {
    let store = SqliteStore::open(&config.db).await?;
    start_with_store(config, Arc::new(store)).await
}

/// [`start`] on a store the caller opened (`config.db` is then only logged):
/// for another backend, or for a test that keeps a handle on the store to
/// make it fail.
pub async fn start_with_store(config: Config, store: Arc<dyn Store>) -> Result<ServerHandle, StartError> {
    let pool = Arc::new(rmuq::thread_pool(config.threads));
    let shared = Arc::new(Shared {
        store: store.clone(),
        pool: pool.clone(),
        limits: config.limits,
        stopping: AtomicBool::new(false),
    });
    let (health, health_service) = tonic_health::server::health_reporter();
    let settings = queue::Settings {
        max_running: config.max_running,
        store_retry_for: config.store_retry_for,
        health: Health::new(health.clone()),
    };
    let queue = queue::start(shared, settings).await?;
    let incoming = TcpIncoming::bind(config.listen)
        .map_err(|source| StartError::Bind { addr: config.listen, source })?
        .with_nodelay(Some(true));
    let local_addr = incoming.local_addr().map_err(|source| StartError::Bind { addr: config.listen, source })?;

    let (stop, stopped) = signal::channel(false);
    let studies = StudiesService {
        queue: queue.clone(),
        store: store.clone(),
        limits: config.limits,
        watchers: Arc::new(Semaphore::new(config.limits.max_watchers)),
        shutdown: stopped.clone(),
    };
    health.set_serving::<StudiesServer<StudiesService>>().await;
    let reflection = || {
        tonic_reflection::server::Builder::configure()
            .register_encoded_file_descriptor_set(rmuq_proto::FILE_DESCRIPTOR_SET)
            .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
    };
    let router = tonic::transport::Server::builder()
        .trace_fn(|request| tracing::info_span!("request", method = %request.uri().path()))
        .add_service(health_service)
        .add_service(reflection().build_v1()?)
        .add_service(reflection().build_v1alpha()?)
        .add_service(
            StudiesServer::new(studies)
                .max_decoding_message_size(config.limits.max_message_bytes)
                .max_encoding_message_size(config.limits.max_message_bytes),
        );
    let mut until = stopped;
    let serve = tokio::spawn(router.serve_with_incoming_shutdown(incoming, async move {
        let _ = until.wait_for(|stop| *stop).await;
    }));
    info!(
        %local_addr,
        db = %config.db.display(),
        threads = pool.current_num_threads(),
        max_running = config.max_running,
        "serving rmuq.v1.Studies"
    );
    Ok(ServerHandle { local_addr, stop, queue, store, health, serve, grace: config.shutdown_grace })
}

impl ServerHandle {
    /// The bound address (the actual port when `listen` had port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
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
        let mut serve = self.serve;
        match shutdown::within(self.grace, "closing client connections", &mut serve).await {
            Some(Ok(Err(e))) => warn!(error = %e, "the server stopped with an error"),
            None => serve.abort(),
            _ => {}
        }
        if let Err(e) = self.store.close().await {
            warn!(error = %e, "closing the database");
        }
        info!("stopped");
    }
}
