//! The dashboard: the queue, live studies and comparisons in a browser,
//! served by the server itself over HTTP/1 (`--http ADDR`).
//!
//! It adds no state and no rule of its own. Its handlers sit in front of
//! the same queue task, store, watch streams and visibility and owner
//! rules as the gRPC handlers ([`crate::service`]), so a page and a
//! `rmuq` command can never disagree about who may see or cancel what; only
//! how a caller is known differs (a session cookie, opened with a one-time
//! link from `rmuq ui` or with a token: [`session`], [`login`]), and what a
//! browser must additionally be protected from ([`guard`]). The pages are
//! files compiled into the binary ([`assets`]), drawn by a vendored plotting
//! library from compact columns of statistics ([`columns`]) that live
//! windows extend ([`sse`]).
//!
//! The parts: [`routes`] (every address and the order of the checks),
//! [`api`] (the JSON), [`sse`], [`download`] (the files `rmuq run`
//! writes), [`stored`] (reading windows back), [`reply`] (responses and
//! their common headers).

pub mod api;
pub mod assets;
pub mod columns;
pub mod download;
pub mod form;
pub mod guard;
pub mod login;
pub mod reply;
pub mod routes;
pub mod session;
pub mod sse;
pub mod stored;

use std::net::SocketAddr;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use hyper_util::rt::{TokioIo, TokioTimer};
use rmuq_proto::v1;
use tokio::io::{AsyncRead, AsyncWrite};
use tokio::net::TcpListener;
use tokio::sync::{Semaphore, watch};
use tokio_rustls::TlsAcceptor;
use tokio_rustls::rustls::pki_types::pem::PemObject;
use tokio_rustls::rustls::pki_types::{CertificateDer, PrivateKeyDer};
use tonic::Status;
use tracing::{debug, warn};

use crate::identity::Access;
use crate::limits::Limits;
use crate::rate::RateLimit;
use crate::record;
use crate::run::queue::QueueHandle;
use crate::store::Store;
use crate::transport::TlsFiles;

use self::guard::Names;
use self::session::{CODE_TTL, Sessions, Who};

/// The address `--http` takes when given without one.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8780";
/// Browser connections open at once; more wait in the kernel's backlog.
const MAX_CONNECTIONS: usize = 512;
/// How long a browser may take to send a request's headers.
const HEADER_TIMEOUT: Duration = Duration::from_secs(30);

/// Where and how the dashboard listens.
#[derive(Clone, Debug)]
pub struct Settings {
    pub addr: SocketAddr,
    /// Names besides the loopback ones and the bound address that the
    /// `Host` header may carry (`--http-host`); the first is the one login
    /// links use.
    pub hosts: Vec<String>,
    /// The TCP listener's certificate and key, which the dashboard serves too.
    pub tls: Option<TlsFiles>,
    pub insecure_plaintext_on_network: bool,
    pub tls_handshake_timeout: Duration,
}

#[derive(Debug, thiserror::Error)]
pub enum BindError {
    #[error("cannot serve the dashboard on {addr}: {source}")]
    Bind { addr: SocketAddr, source: std::io::Error },
    #[error(
        "the dashboard on {0} (off loopback) needs TLS (--tls-cert and --tls-key), or \
         --insecure-plaintext-on-network to send session cookies and tokens in the clear anyway"
    )]
    PlaintextOnNetwork(SocketAddr),
    #[error("the dashboard's TLS: {0}")]
    Tls(String),
    #[error("--http-host {0:?} is not a host name (letters, digits, '.', '-', and an optional :PORT)")]
    Host(String),
}

/// The dashboard's listener, bound, before it serves.
pub struct Bound {
    listener: TcpListener,
    addr: SocketAddr,
    tls: Option<(TlsAcceptor, Duration)>,
    names: Names,
    base: String,
    sessions: Arc<Sessions>,
}

/// Whether `host` (as given to `--http-host`) is a host name, an IP or
/// `[IPv6]`, with an optional port.
fn host_name(host: &str) -> bool {
    let name = host.rsplit_once(':').filter(|(_, port)| port.parse::<u16>().is_ok()).map_or(host, |(h, _)| h);
    let bracketed = name.strip_prefix('[').and_then(|n| n.strip_suffix(']'));
    match bracketed {
        Some(ip) => ip.parse::<std::net::Ipv6Addr>().is_ok(),
        None => {
            !name.is_empty()
                && name.len() <= 253
                && name.bytes().all(|b| b.is_ascii_alphanumeric() || b"-.".contains(&b))
        }
    }
}

fn read_pem(path: &Path) -> Result<Vec<u8>, BindError> {
    std::fs::read(path).map_err(|e| BindError::Tls(format!("cannot read {}: {e}", path.display())))
}

fn acceptor(files: &TlsFiles) -> Result<TlsAcceptor, BindError> {
    let bad = |what: &str, e: &dyn std::fmt::Display| BindError::Tls(format!("{what}: {e}"));
    let certs = CertificateDer::pem_slice_iter(&read_pem(&files.cert)?)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| bad("the certificate chain", &e))?;
    let key = PrivateKeyDer::from_pem_slice(&read_pem(&files.key)?).map_err(|e| bad("the private key", &e))?;
    // ring, the provider of the gRPC listener's TLS too (it offers no
    // post-quantum key exchange, hence the deprecation).
    #[allow(deprecated)]
    let provider = Arc::new(tokio_rustls::rustls::crypto::ring::default_provider());
    let config = tokio_rustls::rustls::ServerConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .map_err(|e| bad("the protocol versions", &e))?
        .with_no_client_auth()
        .with_single_cert(certs, key)
        .map_err(|e| bad("the certificate", &e))?;
    Ok(TlsAcceptor::from(Arc::new(config)))
}

/// Binds the dashboard's listener.
pub async fn bind(settings: &Settings) -> Result<Bound, BindError> {
    if let Some(bad) = settings.hosts.iter().find(|h| !host_name(h)) {
        return Err(BindError::Host(bad.clone()));
    }
    let addr = settings.addr;
    let off_loopback = crate::transport::off_loopback(&addr);
    if off_loopback && settings.tls.is_none() {
        if !settings.insecure_plaintext_on_network {
            return Err(BindError::PlaintextOnNetwork(addr));
        }
        warn!(%addr, "serving the dashboard in PLAINTEXT on a network address: cookies and tokens can be read on the path");
    }
    let tls = match &settings.tls {
        Some(files) => Some((acceptor(files)?, settings.tls_handshake_timeout)),
        None => None,
    };
    let listener = TcpListener::bind(addr).await.map_err(|source| BindError::Bind { addr, source })?;
    let addr = listener.local_addr().map_err(|source| BindError::Bind { addr, source })?;
    let names = Names::new(addr, &settings.hosts, tls.is_some());
    let authority = match settings.hosts.first() {
        Some(host) => host.clone(),
        None if addr.ip().is_unspecified() => format!("127.0.0.1:{}", addr.port()),
        None => addr.to_string(),
    };
    let base = format!("{}://{authority}", names.scheme());
    Ok(Bound { listener, addr, tls, names, base, sessions: Arc::default() })
}

impl Bound {
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The address pages and login links use: `http://127.0.0.1:8780`.
    pub fn url(&self) -> &str {
        &self.base
    }

    /// What the gRPC service hands login links out with.
    pub fn links(&self) -> Links {
        Links { sessions: self.sessions.clone(), base: self.base.clone() }
    }
}

/// Login links, for `CreateLoginLink`.
pub struct Links {
    sessions: Arc<Sessions>,
    base: String,
}

impl Links {
    /// A one-time link that signs a browser in as `who`.
    pub fn issue(&self, who: Who) -> Result<v1::LoginLink, Status> {
        let owner = who.caller.owner.clone();
        let code = self.sessions.issue_code(who)?;
        let expires = record::now() + CODE_TTL.as_nanos() as i64;
        Ok(v1::LoginLink {
            url: format!("{}/login?code={code}", self.base),
            expire_time: Some(record::timestamp(expires)),
            owner,
        })
    }
}

/// What the handlers share: the server's own parts and the dashboard's sessions.
pub struct Dashboard {
    pub sessions: Arc<Sessions>,
    pub names: Names,
    pub store: Arc<dyn Store>,
    pub queue: QueueHandle,
    pub access: Arc<Access>,
    pub rate: Arc<RateLimit>,
    /// The limit of open watch streams, which live pages count against too.
    pub watchers: Arc<Semaphore>,
    pub limits: Limits,
    pub shutdown: watch::Receiver<bool>,
    pub labels: api::Labels,
}

/// The server's parts the dashboard is served with.
pub struct Parts {
    pub store: Arc<dyn Store>,
    pub queue: QueueHandle,
    pub access: Arc<Access>,
    pub rate: Arc<RateLimit>,
    pub watchers: Arc<Semaphore>,
    pub limits: Limits,
}

/// Serves the dashboard until `stop` turns true; open pages then end as
/// their watch streams do.
pub fn serve(bound: Bound, parts: Parts, stop: watch::Receiver<bool>) -> tokio::task::JoinHandle<()> {
    let dashboard = Arc::new(Dashboard {
        sessions: bound.sessions,
        names: bound.names,
        store: parts.store,
        queue: parts.queue,
        access: parts.access,
        rate: parts.rate,
        watchers: parts.watchers,
        limits: parts.limits,
        shutdown: stop.clone(),
        labels: api::Labels::default(),
    });
    let (listener, tls) = (bound.listener, bound.tls);
    let connections = Arc::new(Semaphore::new(MAX_CONNECTIONS));
    let mut until = stop.clone();
    tokio::spawn(async move {
        loop {
            let permit = tokio::select! {
                permit = connections.clone().acquire_owned() => permit,
                _ = until.wait_for(|stop| *stop) => return,
            };
            let Ok(permit) = permit else { return };
            let accepted = tokio::select! {
                accepted = listener.accept() => accepted,
                _ = until.wait_for(|stop| *stop) => return,
            };
            let (stream, peer) = match accepted {
                Ok(accepted) => accepted,
                Err(e) => {
                    warn!(error = %e, "dashboard: accept failed");
                    continue;
                }
            };
            let _ = stream.set_nodelay(true);
            let (dashboard, stop, tls) = (dashboard.clone(), stop.clone(), tls.clone());
            tokio::spawn(async move {
                match tls {
                    None => connection(stream, dashboard, stop).await,
                    Some((acceptor, timeout)) => match tokio::time::timeout(timeout, acceptor.accept(stream)).await {
                        Ok(Ok(stream)) => connection(stream, dashboard, stop).await,
                        Ok(Err(e)) => debug!(%peer, error = %e, "dashboard: TLS handshake failed"),
                        Err(_) => debug!(%peer, "dashboard: TLS handshake timed out"),
                    },
                }
                drop(permit);
            });
        }
    })
}

/// Serves one browser connection; a shutdown lets its current answer finish.
async fn connection<IO>(io: IO, dashboard: Arc<Dashboard>, mut stop: watch::Receiver<bool>)
where
    IO: AsyncRead + AsyncWrite + Unpin + Send + 'static,
{
    let service = hyper::service::service_fn(move |request| routes::handle(dashboard.clone(), request));
    let connection = hyper::server::conn::http1::Builder::new()
        .timer(TokioTimer::new())
        .header_read_timeout(HEADER_TIMEOUT)
        .serve_connection(TokioIo::new(io), service);
    tokio::pin!(connection);
    let stopping = async move {
        let _ = stop.wait_for(|stop| *stop).await;
    };
    let ended = tokio::select! {
        ended = connection.as_mut() => ended,
        () = stopping => {
            connection.as_mut().graceful_shutdown();
            connection.await
        }
    };
    if let Err(e) = ended {
        debug!(error = %e, "dashboard: connection ended");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_names_are_names_with_an_optional_port() {
        for good in ["rmuq.lab.example", "rmuq.lab:8443", "localhost", "10.0.0.5", "[fe80::1]:8780", "[::1]"] {
            assert!(host_name(good), "{good}");
        }
        for bad in ["", "evil/path", "a b", "x:y:z", "[nonsense]", "host:99999"] {
            assert!(!host_name(bad), "{bad}");
        }
    }
}
