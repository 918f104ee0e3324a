//! The async client of the `rmuq.v1.Studies` service.
//!
//! It speaks the core's types ([`rmuq::Study`], [`rmuq::Window`],
//! [`rmuq::RunSummary`]) through `rmuq_proto::convert`, so a Rust caller
//! never touches a generated message. Unary calls carry a deadline; a watch
//! survives a dropped connection by reopening the stream from the step after
//! the last one it delivered, so its consumer sees every step exactly once.
//! A request the server's rate limit refuses is sent again after a backoff
//! ([`crate::rate_limit`]), the watch's opening included.
//!
//! Addresses name the transport: `unix:///run/rmuq/rmuq.sock` (a local
//! server, which knows the caller by the kernel's peer credentials: no
//! token), `https://host:port` (TLS, with a bearer token) and
//! `http://127.0.0.1:port` (plaintext TCP, loopback only, so that a token is
//! never sent in the clear over a network).

use std::future::Future;
use std::net::IpAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use rmuq::{Design, RunSummary, Study, Window};
use rmuq_proto::v1::{self, watch_study_response::Event as PbEvent};
use rmuq_proto::{OWNER_HEADER, STUDY_PREFIX, StudiesClient};
use tonic::metadata::MetadataValue;
use tonic::transport::{Certificate, Channel, ClientTlsConfig, Endpoint};
use tonic::{Code, Request};

use crate::error::{Error, Result};
use crate::rate_limit::{self, Backoff, Notice};
use crate::record::{State, StudyInfo};

/// The local servers `rmuq` looks for when none is named, in order: the
/// user's own (`$XDG_RUNTIME_DIR/rmuq/rmuq.sock`), then the system
/// service's (`/run/rmuq/rmuq.sock`).
pub fn local_sockets() -> Vec<PathBuf> {
    vec![rmuq_server::transport::default_socket(), PathBuf::from(rmuq_server::transport::SYSTEM_SOCKET)]
}

/// The local server to dial by default: the first socket of
/// [`local_sockets`] that exists, else the user's own (whose absence the
/// connection error then names).
pub fn default_server() -> String {
    let sockets = local_sockets();
    let found = sockets.iter().find(|p| p.exists()).unwrap_or(&sockets[0]);
    format!("unix://{}", found.display())
}

/// Connection settings.
#[derive(Clone, Debug)]
pub struct Options {
    /// Sent as `x-rmuq-owner` when not empty. The server refuses it unless
    /// it names the caller (the socket's OS user or the token's owner).
    pub owner: String,
    /// Bearer token for TCP servers (`RMUQ_TOKEN`, `--token-file`).
    pub token: Option<String>,
    /// CA certificate (PEM) that signs an `https://` server's certificate,
    /// trusted instead of the system's roots.
    pub tls_ca: Option<PathBuf>,
    /// Deadline of each unary call.
    pub deadline: Duration,
    /// Time allowed to open a connection.
    pub connect_timeout: Duration,
    /// Reconnection attempts in a row before a watch gives up.
    pub watch_retries: u32,
    /// How long one request may wait out the server's rate limit before its
    /// refusal is returned (zero: at once); see [`crate::rate_limit`].
    pub rate_limit_wait: Duration,
    /// Told of every such wait.
    pub on_wait: Notice,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            owner: String::new(),
            token: None,
            tls_ca: None,
            deadline: Duration::from_secs(30),
            connect_timeout: Duration::from_secs(3),
            watch_retries: 8,
            rate_limit_wait: rate_limit::DEFAULT_WAIT,
            on_wait: Notice::default(),
        }
    }
}

/// How a study is queued.
#[derive(Clone, Debug, Default)]
pub struct CreateOptions {
    /// Higher runs first.
    pub priority: i32,
    /// Idempotency key: the same key and body return the same study.
    pub request_id: String,
}

/// Which studies to list.
#[derive(Clone, Debug, Default)]
pub struct ListFilter {
    pub state: Option<State>,
    /// Only this owner's studies (`None`: everyone's).
    pub owner: Option<String>,
    /// Studies per page (0: the server's default).
    pub page_size: i32,
}

/// One event of a watch.
#[derive(Clone, Debug)]
pub enum Event {
    /// The study as it was when the watch opened (sent once).
    Snapshot(Box<StudyInfo>),
    /// Statistics for consecutive steps, never overlapping an earlier window.
    Window(Window),
    /// Steps computed by a rerun that recomputes stored steps.
    Progress { steps_done: u64, total_steps: u64 },
    /// The study entered a new state.
    State(State),
    /// The connection dropped and the watch reopened from `from_step`.
    Resumed { from_step: u64 },
    /// Last event of a succeeded study.
    Finished(Box<RunSummary>),
    /// A study run until precise: a window of its pilot's statistics, a
    /// preview that the final windows replace (sent live, never replayed).
    Pilot(Window),
    /// A study run until precise: what a check point found, per series.
    Check(Vec<(rmuq::Series, rmuq::precision::SeriesPrecision)>),
}

/// A dashboard login link (see [`Client::login_link`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoginLink {
    pub url: String,
    /// Who the browser will be signed in as.
    pub owner: String,
    /// When the link's code expires, Unix seconds.
    pub expires: Option<i64>,
}

/// A finished study: every window in step order, and its summary.
#[derive(Clone, Debug)]
pub struct StudyResult {
    pub id: String,
    pub windows: Vec<Window>,
    pub summary: RunSummary,
}

/// A connection to one server.
#[derive(Clone, Debug)]
pub struct Client {
    inner: StudiesClient<Channel>,
    options: Options,
    address: String,
}

/// `127.0.0.1:50051` or `http://127.0.0.1:50051`: the URI to dial; a
/// path (`/run/rmuq/rmuq.sock`) is a Unix socket.
pub fn normalize_address(address: &str) -> String {
    if address.contains("://") {
        address.to_string()
    } else if address.starts_with('/') {
        format!("unix://{address}")
    } else {
        format!("http://{address}")
    }
}

/// Reads a token file: its first line, trimmed (a file written by
/// `rmuq-server token create > FILE` works as is).
pub fn read_token_file(path: &Path) -> Result<String> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "read the token file", e))?;
    let token = text.lines().next().unwrap_or("").trim().to_string();
    if token.is_empty() {
        return Err(Error::Invalid(format!("the token file {} is empty", path.display())));
    }
    Ok(token)
}

/// The login name of this process's user: the owner a local server sees.
pub fn login_name() -> String {
    rmuq_server::os_user::name_of(rmuq_server::os_user::current_uid())
}

/// Whether `host` (as in a URI: `[::1]`, `localhost`, `127.0.0.1`) is this machine.
fn loopback_host(host: &str) -> bool {
    host == "localhost" || host.trim_matches(['[', ']']).parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// `abc` or `studies/abc`: the resource name.
pub fn study_name(id: &str) -> String {
    if id.starts_with(STUDY_PREFIX) { id.to_string() } else { format!("{STUDY_PREFIX}{id}") }
}

impl Client {
    /// Connects to `address`; fails at once when nothing answers there.
    pub async fn connect(address: &str, options: Options) -> Result<Client> {
        let address = normalize_address(address);
        let unreachable = |e: tonic::transport::Error| {
            Error::Unreachable(format!("no rmuq server answers at {address}: {}", transport_cause(&e)))
        };
        let bad = |why: String| Error::Invalid(format!("bad server address {address:?}: {why}"));
        let channel = if let Some(path) = address.strip_prefix("unix://") {
            if path.is_empty() {
                return Err(bad("unix:// needs an absolute path (unix:///run/rmuq/rmuq.sock)".into()));
            }
            let path = PathBuf::from(path);
            // The URI only fills the HTTP/2 authority; the connector dials the socket.
            let endpoint = Self::tuned(Endpoint::from_static("http://localhost"), &options);
            endpoint
                .connect_with_connector(tower::service_fn(move |_| {
                    let path = path.clone();
                    async move {
                        Ok::<_, std::io::Error>(hyper_util::rt::TokioIo::new(
                            tokio::net::UnixStream::connect(path).await?,
                        ))
                    }
                }))
                .await
                .map_err(unreachable)?
        } else {
            let endpoint = Endpoint::from_shared(address.clone()).map_err(|e| bad(e.to_string()))?;
            let host = endpoint.uri().host().unwrap_or_default().to_string();
            let endpoint = match endpoint.uri().scheme_str() {
                Some("https") => {
                    let tls = ClientTlsConfig::new().domain_name(host.trim_matches(['[', ']']));
                    let tls = match &options.tls_ca {
                        Some(ca) => {
                            let pem = std::fs::read(ca).map_err(|e| Error::io(ca, "read the TLS CA certificate", e))?;
                            tls.ca_certificate(Certificate::from_pem(pem))
                        }
                        None => tls.with_native_roots(),
                    };
                    endpoint.tls_config(tls).map_err(|e| bad(transport_cause(&e)))?
                }
                Some("http") if options.token.is_some() && !loopback_host(&host) => {
                    return Err(bad(format!(
                        "a token is never sent in plaintext to another machine ({host}); use https://"
                    )));
                }
                Some("http") => endpoint,
                other => return Err(bad(format!("unknown scheme {other:?}: use unix://, https:// or http://"))),
            };
            Self::tuned(endpoint, &options).connect().await.map_err(unreachable)?
        };
        Ok(Client { inner: StudiesClient::new(channel), options, address })
    }

    fn tuned(endpoint: Endpoint, options: &Options) -> Endpoint {
        endpoint
            .connect_timeout(options.connect_timeout)
            .http2_keep_alive_interval(Duration::from_secs(10))
            .keep_alive_timeout(Duration::from_secs(20))
            .keep_alive_while_idle(true)
    }

    pub fn address(&self) -> &str {
        &self.address
    }

    fn request<T>(&self, message: T, deadline: bool) -> Request<T> {
        let mut request = Request::new(message);
        if deadline {
            request.set_timeout(self.options.deadline);
        }
        if !self.options.owner.is_empty()
            && let Ok(owner) = self.options.owner.parse()
        {
            request.metadata_mut().insert(OWNER_HEADER, owner);
        }
        if let Some(token) = &self.options.token
            && let Ok(value) = MetadataValue::try_from(format!("Bearer {token}"))
        {
            request.metadata_mut().insert("authorization", value);
        }
        request
    }

    /// Sends `message` through `call` until it is answered, waiting out the
    /// server's rate limit within [`Options::rate_limit_wait`].
    async fn unary<M: Clone, T, F>(
        &self,
        message: M,
        call: impl Fn(StudiesClient<Channel>, Request<M>) -> F,
    ) -> Result<T>
    where
        F: Future<Output = Result<tonic::Response<T>, tonic::Status>>,
    {
        let mut backoff = Backoff::new(self.options.rate_limit_wait);
        loop {
            match call(self.inner.clone(), self.request(message.clone(), true)).await {
                Ok(response) => return Ok(response.into_inner()),
                Err(status) => match backoff.next(&status) {
                    Some(wait) => {
                        self.options.on_wait.tell(&wait);
                        tokio::time::sleep(wait.delay).await;
                    }
                    None => return Err(self.fail(status)),
                },
            }
        }
    }

    /// A failed unary call; a call cut by its deadline says which.
    fn fail(&self, status: tonic::Status) -> Error {
        let timed_out = matches!(status.code(), Code::Cancelled | Code::DeadlineExceeded)
            && rmuq_proto::error::reason_of(&status).is_none();
        if timed_out {
            return Error::Unreachable(format!(
                "{} did not answer within the deadline of {:?}",
                self.address, self.options.deadline
            ));
        }
        from_status(status)
    }

    /// Queues `study`; returns its record (state QUEUED).
    pub async fn create(&self, study: &Study, options: &CreateOptions) -> Result<StudyInfo> {
        let message = v1::CreateStudyRequest {
            study: Some(v1::Study::from(study)),
            priority: options.priority,
            request_id: options.request_id.clone(),
        };
        let record = self.unary(message, |mut c, r| async move { c.create_study(r).await }).await?;
        StudyInfo::from_pb(record)
    }

    pub async fn get(&self, id: &str) -> Result<StudyInfo> {
        let message = v1::GetStudyRequest { name: study_name(id) };
        let record = self.unary(message, |mut c, r| async move { c.get_study(r).await }).await?;
        StudyInfo::from_pb(record)
    }

    /// Every study that passes `filter`, newest first (all pages).
    pub async fn list(&self, filter: &ListFilter) -> Result<Vec<StudyInfo>> {
        let mut studies = Vec::new();
        let mut page_token = String::new();
        loop {
            let message = v1::ListStudiesRequest {
                page_size: filter.page_size,
                page_token: page_token.clone(),
                state: filter.state.map_or(v1::State::Unspecified, State::to_pb) as i32,
                owner: filter.owner.clone().unwrap_or_default(),
            };
            let page = self.unary(message, |mut c, r| async move { c.list_studies(r).await }).await?;
            for record in page.studies {
                studies.push(StudyInfo::from_pb(record)?);
            }
            if page.next_page_token.is_empty() {
                return Ok(studies);
            }
            page_token = page.next_page_token;
        }
    }

    pub async fn cancel(&self, id: &str) -> Result<StudyInfo> {
        let message = v1::CancelStudyRequest { name: study_name(id) };
        let record = self.unary(message, |mut c, r| async move { c.cancel_study(r).await }).await?;
        StudyInfo::from_pb(record)
    }

    pub async fn delete(&self, id: &str) -> Result<()> {
        let message = v1::DeleteStudyRequest { name: study_name(id) };
        self.unary(message, |mut c, r| async move { c.delete_study(r).await }).await?;
        Ok(())
    }

    /// A one-time link that signs a browser into the server's dashboard as
    /// this client's caller (`rmuq ui`).
    pub async fn login_link(&self) -> Result<LoginLink> {
        let message = v1::CreateLoginLinkRequest {};
        let link = self.unary(message, |mut c, r| async move { c.create_login_link(r).await }).await?;
        let seconds = link.expire_time.map(|t| t.seconds);
        Ok(LoginLink { url: link.url, owner: link.owner, expires: seconds })
    }

    /// Watches a study from `from_step` on.
    pub fn watch(&self, id: &str, from_step: u64) -> Watch {
        Watch {
            client: self.clone(),
            name: study_name(id),
            next_step: from_step,
            stream: None,
            snapshot_sent: false,
            failures: 0,
            rate_limited: Backoff::new(self.options.rate_limit_wait),
            done: false,
        }
    }

    /// Creates `study`, watches it to the end and returns all its windows and its summary.
    pub async fn run(&self, study: &Study) -> Result<StudyResult> {
        let record = self.create(study, &CreateOptions::default()).await?;
        self.result(&record.id, true).await
    }

    /// Waits for study `id` to finish; returns its summary, and its windows
    /// when `windows` (else the watch starts after the last step, so only
    /// the summary is sent).
    pub async fn result(&self, id: &str, windows: bool) -> Result<StudyResult> {
        let from_step = if windows { 0 } else { self.get(id).await?.total_steps };
        let mut watch = self.watch(id, from_step);
        let mut kept = Vec::new();
        while let Some(event) = watch.next().await {
            match event? {
                Event::Window(w) => kept.push(w),
                Event::Finished(summary) => {
                    return Ok(StudyResult { id: id.to_string(), windows: kept, summary: *summary });
                }
                _ => {}
            }
        }
        Err(Error::Failure(format!("the watch of {id} ended without a result")))
    }

    /// Queues one study per design of a batch (the server's `CreateEvaluation`):
    /// the base `study` with each design's fields set, on its seed. Returns
    /// the studies in design order; a bad design is refused before any is
    /// queued, naming `designs[k].field`.
    pub async fn create_evaluation(
        &self,
        study: &Study,
        designs: &[Design],
        options: &CreateOptions,
    ) -> Result<Vec<StudyInfo>> {
        let message = v1::CreateEvaluationRequest {
            study: Some(v1::Study::from(study)),
            designs: designs.iter().map(v1::Design::from).collect(),
            priority: options.priority,
            request_id: options.request_id.clone(),
        };
        let response = self.unary(message, |mut c, r| async move { c.create_evaluation(r).await }).await?;
        response.studies.into_iter().map(StudyInfo::from_pb).collect()
    }

    /// [`Client::create_evaluation`], then every design's result in order
    /// (with its windows when `windows`): the numbers of the core's
    /// `rmuq::evaluate`, bit for bit. As there, a design whose study failed
    /// is its own error and the others are followed to their end; anything
    /// else (the server gone, a study cancelled) ends the call.
    pub async fn evaluate(&self, study: &Study, designs: &[Design], windows: bool) -> Result<Vec<Result<StudyResult>>> {
        let records = self.create_evaluation(study, designs, &CreateOptions::default()).await?;
        let mut results = Vec::with_capacity(records.len());
        for record in records {
            results.push(self.design_result(&record.id, windows).await?);
        }
        Ok(results)
    }

    /// One design's result; the inner error is its study's own failure.
    async fn design_result(&self, id: &str, windows: bool) -> Result<Result<StudyResult>> {
        match self.result(id, windows).await {
            Ok(result) => Ok(Ok(result)),
            // The watch ends with the study's error as it ends with a lost
            // connection: the record tells the two apart.
            Err(e) if self.get(id).await.is_ok_and(|info| info.state == State::Failed) => Ok(Err(e)),
            Err(e) => Err(e),
        }
    }
}

/// A watch stream that reconnects and resumes where it left off.
pub struct Watch {
    client: Client,
    name: String,
    /// The first step not yet delivered.
    next_step: u64,
    stream: Option<tonic::Streaming<v1::WatchStudyResponse>>,
    snapshot_sent: bool,
    /// Failed attempts since the last event received.
    failures: u32,
    /// The rate limit's backoff of the stream's opening (since it last opened).
    rate_limited: Backoff,
    done: bool,
}

impl Watch {
    /// The first step not yet delivered (where a resume starts).
    pub fn next_step(&self) -> u64 {
        self.next_step
    }

    /// The next event; `None` after the final one (summary or error).
    pub async fn next(&mut self) -> Option<Result<Event>> {
        loop {
            if self.done {
                return None;
            }
            let Some(stream) = self.stream.as_mut() else {
                let message = v1::WatchStudyRequest { name: self.name.clone(), from_step: self.next_step };
                match self.client.inner.clone().watch_study(self.client.request(message, false)).await {
                    Ok(response) => {
                        self.stream = Some(response.into_inner());
                        self.rate_limited = Backoff::new(self.client.options.rate_limit_wait);
                        if self.snapshot_sent {
                            return Some(Ok(Event::Resumed { from_step: self.next_step }));
                        }
                    }
                    Err(status) => {
                        if let Some(wait) = self.rate_limited.next(&status) {
                            self.client.options.on_wait.tell(&wait);
                            tokio::time::sleep(wait.delay).await;
                        } else if let Err(e) = self.retry(status).await {
                            return Some(Err(e));
                        }
                    }
                }
                continue;
            };
            match stream.message().await {
                Ok(Some(response)) => {
                    self.failures = 0;
                    if let Some(event) = self.event(response) {
                        return Some(event);
                    }
                }
                // A stream that ends before its final event was cut, not finished.
                Ok(None) => {
                    if let Err(e) = self.retry(tonic::Status::unavailable("the stream ended early")).await {
                        return Some(Err(e));
                    }
                }
                Err(status) => {
                    if let Err(e) = self.retry(status).await {
                        return Some(Err(e));
                    }
                }
            }
        }
    }

    /// Drops the stream and waits before the next attempt, or gives up.
    async fn retry(&mut self, status: tonic::Status) -> Result<()> {
        self.stream = None;
        self.failures += 1;
        if !retryable(&status) || self.failures > self.client.options.watch_retries {
            self.done = true;
            return Err(from_status(status));
        }
        let backoff = Duration::from_millis(100 << self.failures.min(5));
        tokio::time::sleep(backoff).await;
        Ok(())
    }

    /// Turns one response into an event; `None` for what the consumer has already seen.
    fn event(&mut self, response: v1::WatchStudyResponse) -> Option<Result<Event>> {
        let event = match response.event? {
            PbEvent::Snapshot(record) => {
                if std::mem::replace(&mut self.snapshot_sent, true) {
                    return None;
                }
                StudyInfo::from_pb(record).map(|info| Event::Snapshot(Box::new(info)))
            }
            PbEvent::Window(w) => return self.window(w),
            PbEvent::Progress(p) => Ok(Event::Progress { steps_done: p.steps_done, total_steps: p.total_steps }),
            PbEvent::StateChange(c) => Ok(Event::State(State::from_pb(c.state))),
            PbEvent::Summary(s) => {
                self.done = true;
                RunSummary::try_from(s)
                    .map(|s| Event::Finished(Box::new(s)))
                    .map_err(|e| Error::Failure(format!("the server sent a malformed summary: {e}")))
            }
            PbEvent::Error(rpc) => {
                self.done = true;
                Err(from_status(rmuq_proto::error::from_rpc(&rpc)))
            }
            PbEvent::PilotWindow(w) => Window::try_from(w)
                .map(Event::Pilot)
                .map_err(|e| Error::Failure(format!("the server sent a malformed pilot window: {e}"))),
            PbEvent::PrecisionCheck(c) => rmuq_proto::convert::precision_check_from_pb(c)
                .map(Event::Check)
                .map_err(|e| Error::Failure(format!("the server sent a malformed check: {e}"))),
        };
        Some(event)
    }

    /// Keeps only steps not delivered yet; a gap is an error, never silently skipped.
    fn window(&mut self, w: v1::Window) -> Option<Result<Event>> {
        let mut window = match Window::try_from(w) {
            Ok(w) => w,
            Err(e) => {
                self.done = true;
                return Some(Err(Error::Failure(format!("the server sent a malformed window: {e}"))));
            }
        };
        window.steps.retain(|s| s.step >= self.next_step);
        let first = window.steps.first()?.step;
        if first != self.next_step {
            self.done = true;
            return Some(Err(Error::Failure(format!(
                "the server skipped steps {}..{first} of {}",
                self.next_step, self.name
            ))));
        }
        self.next_step = window.end_step();
        Some(Ok(Event::Window(window)))
    }
}

/// Whether a failed watch is worth reopening: the connection, not the request, failed.
fn retryable(status: &tonic::Status) -> bool {
    match status.code() {
        Code::Unavailable => true,
        Code::Unknown | Code::Internal | Code::Cancelled | Code::Aborted | Code::DeadlineExceeded => {
            rmuq_proto::error::reason_of(status).is_none()
        }
        _ => false,
    }
}

fn transport_cause(e: &tonic::transport::Error) -> String {
    let mut cause = e.to_string();
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        cause = s.to_string();
        source = s.source();
    }
    cause
}

/// One line for a refusal: the reason, and every refused field of an invalid study.
pub fn from_status(status: tonic::Status) -> Error {
    let fields = rmuq_proto::error::field_errors(&status);
    let reason = rmuq_proto::error::reason_of(&status);
    let message = if fields.is_empty() {
        status.message().to_string()
    } else {
        let fields: Vec<String> = fields.iter().map(|f| f.to_string()).collect();
        format!("invalid study: {}", fields.join("; "))
    };
    // The engine's own failure reads as it does in a local run (`the engine
    // failed: ...`), with where it happened.
    if reason.as_deref() == Some(rmuq_proto::error::reason::ENGINE_FAILED) {
        return Error::Failure(format!("{message} (on the server: ENGINE_FAILED)"));
    }
    let tagged = match &reason {
        Some(r) if fields.is_empty() => format!("{message} ({r})"),
        _ => message,
    };
    match status.code() {
        Code::InvalidArgument => Error::Invalid(format!("server: {tagged}")),
        Code::Unavailable if reason.is_none() => Error::Unreachable(format!("server unavailable: {tagged}")),
        Code::NotFound
        | Code::AlreadyExists
        | Code::FailedPrecondition
        | Code::ResourceExhausted
        | Code::PermissionDenied
        | Code::Unauthenticated
        | Code::Unavailable
        | Code::OutOfRange => Error::Refused(format!("server: {tagged}")),
        Code::Cancelled if reason.as_deref() == Some(rmuq_proto::error::reason::CANCELLED) => {
            Error::Cancelled(format!("server: {tagged}"))
        }
        code => Error::Failure(format!("server: {tagged} [{code:?}]")),
    }
}
