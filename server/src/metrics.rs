//! `/metrics`: the numbers an operator of several servers watches, in the
//! Prometheus text format, on a listener of its own (`--metrics ADDR`).
//!
//! Counters and gauges that change as work happens (sample-steps, leases,
//! store latency) are kept here and updated where the work is done; the
//! ones that describe shared state (studies per state, watchers) are read
//! when Prometheus scrapes, so that every server of a cluster reports the
//! same study counts from the one database. It is plain HTTP/1 with no
//! authentication, and holds no owner names or study contents, so loopback
//! (or a network that only the monitoring system reaches) is the place for it.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Instant;

use http_body_util::Full;
use hyper::body::Bytes;
use hyper::{Method, Request, Response, StatusCode};
use hyper_util::rt::TokioIo;
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::encoding::prometheus_text::{CONTENT_TYPE, encode};
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{Histogram, exponential_buckets};
use prometheus_client::registry::Registry;
use rmuq_proto::v1::State;
use tokio::net::TcpListener;
use tokio::sync::{Semaphore, watch};
use tracing::{debug, warn};

use crate::store::Store;

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct StateLabel {
    state: String,
}

/// Whether the per-owner rate limit admitted a request (`admitted`) or refused it (`rate_limited`).
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct OutcomeLabel {
    outcome: &'static str,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct OperationLabel {
    operation: &'static str,
}

/// One server's metrics.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    studies: Family<StateLabel, Gauge>,
    running: Gauge,
    running_shards: Gauge,
    watchers: Gauge,
    sample_steps: Counter,
    store_seconds: Family<OperationLabel, Histogram>,
    renewals: Counter,
    takeovers: Counter,
    lost: Counter,
    requests: Family<OutcomeLabel, Counter>,
}

impl Default for Metrics {
    fn default() -> Metrics {
        let store_seconds = Family::<OperationLabel, Histogram>::new_with_constructor(|| {
            // 0.5 ms to about 8 s: a local SQLite write to a slow remote database.
            Histogram::new(exponential_buckets(0.0005, 2.0, 15))
        });
        let mut metrics = Metrics {
            registry: Registry::with_prefix("rmuq"),
            studies: Family::default(),
            running: Gauge::default(),
            running_shards: Gauge::default(),
            watchers: Gauge::default(),
            sample_steps: Counter::default(),
            store_seconds,
            renewals: Counter::default(),
            takeovers: Counter::default(),
            lost: Counter::default(),
            requests: Family::default(),
        };
        let r = &mut metrics.registry;
        r.register(
            "studies",
            "Studies in the database, by state (all servers of a shared database)",
            metrics.studies.clone(),
        );
        r.register("running_studies", "Studies running on this server", metrics.running.clone());
        r.register(
            "running_shards",
            "Parts of split studies running on this server (shared database)",
            metrics.running_shards.clone(),
        );
        r.register("watchers", "Open WatchStudy streams on this server", metrics.watchers.clone());
        r.register(
            "sample_steps",
            "Samples x steps of the windows this server computed and stored (a rerun's checked windows excluded)",
            metrics.sample_steps.clone(),
        );
        r.register(
            "store_seconds",
            "Latency of the store's calls on the running path, by operation",
            metrics.store_seconds.clone(),
        );
        r.register("lease_renewals", "Leases this server renewed (shared database)", metrics.renewals.clone());
        r.register(
            "takeovers",
            "Studies this server claimed from a holder whose lease had run out (shared database)",
            metrics.takeovers.clone(),
        );
        r.register(
            "lost_claims",
            "Runs on this server stopped because another server took their study over",
            metrics.lost.clone(),
        );
        r.register(
            "requests",
            "Requests (gRPC and dashboard) charged to the per-owner rate limit, by outcome (admitted, rate_limited)",
            metrics.requests.clone(),
        );
        metrics
    }
}

impl Metrics {
    pub fn study_started(&self) {
        self.running.inc();
    }

    pub fn study_stopped(&self) {
        self.running.dec();
    }

    pub fn part_started(&self) {
        self.running_shards.inc();
    }

    pub fn part_stopped(&self) {
        self.running_shards.dec();
    }

    pub fn computed(&self, sample_steps: u64) {
        self.sample_steps.inc_by(sample_steps);
    }

    /// Awaits the store call `call` and records how long `operation` took.
    pub async fn timed<T>(&self, operation: &'static str, call: impl Future<Output = T>) -> T {
        let started = Instant::now();
        let answer = call.await;
        let seconds = started.elapsed().as_secs_f64();
        self.store_seconds.get_or_create(&OperationLabel { operation }).observe(seconds);
        answer
    }

    pub fn renewed(&self) {
        self.renewals.inc();
    }

    pub fn took_over(&self) {
        self.takeovers.inc();
    }

    pub fn lost_claim(&self) {
        self.lost.inc();
    }

    /// One request through the rate limit, `admitted` or refused.
    pub fn request(&self, admitted: bool) {
        let outcome = if admitted { "admitted" } else { "rate_limited" };
        self.requests.get_or_create(&OutcomeLabel { outcome }).inc();
    }

    /// The text Prometheus scrapes, with the shared state read now.
    pub async fn scrape(&self, store: &dyn Store, watchers: &Watchers) -> Result<String, String> {
        let counts = self.timed("counts", store.counts()).await;
        let counts = counts.map_err(|e| format!("the store did not answer: {e}"))?;
        for state in [State::Queued, State::Running, State::Succeeded, State::Failed, State::Cancelled] {
            let n = counts.iter().find(|(s, _)| *s == state).map_or(0, |(_, n)| *n);
            let label = StateLabel { state: state.as_str_name().to_ascii_lowercase() };
            self.studies.get_or_create(&label).set(n as i64);
        }
        self.watchers.set(watchers.open() as i64);
        let mut text = String::new();
        encode(&mut text, &self.registry).map_err(|e| format!("encoding the metrics: {e}"))?;
        Ok(text)
    }
}

/// The watcher limit's semaphore, read as a count of open streams.
#[derive(Clone, Debug)]
pub struct Watchers {
    pub permits: Arc<Semaphore>,
    pub max: usize,
}

impl Watchers {
    fn open(&self) -> usize {
        self.max.saturating_sub(self.permits.available_permits())
    }
}

/// What the endpoint reads.
#[derive(Clone)]
pub struct Endpoint {
    pub metrics: Arc<Metrics>,
    pub store: Arc<dyn Store>,
    pub watchers: Watchers,
}

/// Serves `GET /metrics` on `listener` until `stop` turns true.
pub fn serve(
    listener: TcpListener,
    endpoint: Endpoint,
    mut stop: watch::Receiver<bool>,
) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        loop {
            let accepted = tokio::select! {
                accepted = listener.accept() => accepted,
                _ = stop.wait_for(|stop| *stop) => return,
            };
            let (stream, peer) = match accepted {
                Ok(accepted) => accepted,
                Err(e) => {
                    warn!(error = %e, "metrics: accept failed");
                    continue;
                }
            };
            let endpoint = endpoint.clone();
            tokio::spawn(async move {
                let service = hyper::service::service_fn(move |request| answer(endpoint.clone(), request));
                let connection =
                    hyper::server::conn::http1::Builder::new().serve_connection(TokioIo::new(stream), service);
                if let Err(e) = connection.await {
                    debug!(%peer, error = %e, "metrics: connection ended");
                }
            });
        }
    })
}

async fn answer<B>(endpoint: Endpoint, request: Request<B>) -> Result<Response<Full<Bytes>>, std::convert::Infallible> {
    let reply = |status: StatusCode, content_type: &str, body: String| {
        let mut response = Response::new(Full::new(Bytes::from(body)));
        *response.status_mut() = status;
        if let Ok(value) = content_type.parse() {
            response.headers_mut().insert(hyper::header::CONTENT_TYPE, value);
        }
        response
    };
    let text = "text/plain; charset=utf-8";
    if request.uri().path() != "/metrics" {
        return Ok(reply(StatusCode::NOT_FOUND, text, "only /metrics is served here\n".into()));
    }
    if request.method() != Method::GET {
        return Ok(reply(StatusCode::METHOD_NOT_ALLOWED, text, "GET /metrics\n".into()));
    }
    Ok(match endpoint.metrics.scrape(endpoint.store.as_ref(), &endpoint.watchers).await {
        Ok(body) => reply(StatusCode::OK, CONTENT_TYPE, body),
        Err(message) => reply(StatusCode::SERVICE_UNAVAILABLE, text, message + "\n"),
    })
}

/// Binds the metrics listener; off loopback it is allowed but logged, as
/// the endpoint has no authentication.
pub async fn bind(addr: SocketAddr) -> std::io::Result<TcpListener> {
    if !addr.ip().is_loopback() {
        warn!(%addr, "serving /metrics off loopback: anyone who reaches it can read the server's numbers");
    }
    TcpListener::bind(addr).await
}
