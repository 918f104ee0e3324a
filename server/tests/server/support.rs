//! What every server test needs: a server with its own database on a
//! loopback port 0 and a socket in a temporary directory, bearer tokens for
//! the test owners, a client, and a watch collected to its end.
//!
//! Most tests speak TCP, because one test process is one operating-system
//! user and the tests need several owners: each owner of [`OWNERS`] has a
//! token stored before the server starts, derived from its name so that
//! [`from`] can attach it. Requests without one carry `anonymous`'s token.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rmuq::{RunSummary, Window};
use rmuq_proto::StudiesClient;
use rmuq_proto::v1::{self, watch_study_response::Event};
use rmuq_server::store::{Location, NewToken};
use rmuq_server::{Config, ServerHandle};
use tonic::metadata::MetadataValue;
use tonic::service::Interceptor;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Channel, Endpoint};
use tonic::{Request, Status};

pub type Client = StudiesClient<InterceptedService<Channel, Bearer>>;

/// Owners with a token on every test server; `ops` is an admin.
pub const OWNERS: [&str; 6] = ["anonymous", "ann", "bob", "cy", "python", "ops"];

/// The test token of `owner`: well formed, and the same on every run.
pub fn token_of(owner: &str) -> String {
    let hash = rmuq_server::token::hash(&format!("test token of {owner}"));
    format!("rmuq_{}", hash.iter().map(|b| format!("{b:02x}")).collect::<String>())
}

/// Stores the tokens of [`OWNERS`] in the database `db` (a file or a URL).
pub async fn store_tokens(db: &Path) {
    let store = Location::of(db).open().await.unwrap();
    for owner in OWNERS {
        let hash = rmuq_server::token::hash(&token_of(owner));
        if store.token_by_hash(&hash).await.unwrap().is_none() {
            let new = NewToken { hash, owner: owner.into(), admin: owner == "ops", create_time: 1 };
            store.insert_token(new).await.unwrap();
        }
    }
    store.close().await.unwrap();
}

fn bearer(owner: &str) -> MetadataValue<tonic::metadata::Ascii> {
    format!("Bearer {}", token_of(owner)).parse().unwrap()
}

/// Adds `anonymous`'s token to a request that carries none.
#[derive(Clone, Copy, Debug, Default)]
pub struct Bearer;

impl Interceptor for Bearer {
    fn call(&mut self, mut request: Request<()>) -> Result<Request<()>, Status> {
        if !request.metadata().contains_key("authorization") {
            request.metadata_mut().insert("authorization", bearer("anonymous"));
        }
        Ok(request)
    }
}

/// Tests that keep the cores busy for seconds take turns, so that the one
/// that compares wall times does not measure the others.
pub async fn heavy() -> tokio::sync::MutexGuard<'static, ()> {
    static HEAVY: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
    HEAVY.lock().await
}

pub struct TestServer {
    pub handle: ServerHandle,
    /// Holds the database until the server is dropped.
    pub _dir: tempfile::TempDir,
}

impl TestServer {
    pub async fn start(configure: impl FnOnce(&mut Config)) -> TestServer {
        let dir = tempfile::tempdir().unwrap();
        let mut config = config_in(dir.path());
        configure(&mut config);
        store_tokens(&config.db).await;
        let handle = rmuq_server::start(config).await.unwrap();
        TestServer { handle, _dir: dir }
    }

    pub fn url(&self) -> String {
        format!("http://{}", self.handle.tcp_addr().expect("the test server listens on TCP"))
    }

    pub async fn client(&self) -> Client {
        connect(&self.url()).await
    }

    /// A client on the Unix socket: its owner is this process's user.
    pub async fn socket_client(&self) -> Client {
        StudiesClient::with_interceptor(unix_channel(self.handle.socket().unwrap()).await, Bearer)
    }
}

/// A test server's settings: a socket and a database in `dir`, loopback port 0.
pub fn config_in(dir: &Path) -> Config {
    Config {
        socket: Some(dir.join("rmuq.sock")),
        listen: Some("127.0.0.1:0".parse().unwrap()),
        db: dir.join("rmuq.db"),
        threads: 2,
        ..Config::default()
    }
}

pub async fn connect(url: &str) -> Client {
    let channel = Channel::from_shared(url.to_string()).unwrap().connect().await.unwrap();
    StudiesClient::with_interceptor(channel, Bearer)
}

/// A channel to the Unix socket at `path`.
pub async fn unix_channel(path: &Path) -> Channel {
    let path = path.to_owned();
    Endpoint::from_static("http://localhost")
        .connect_with_connector(tower::service_fn(move |_| {
            let path = path.clone();
            async move {
                Ok::<_, std::io::Error>(hyper_util::rt::TokioIo::new(tokio::net::UnixStream::connect(path).await?))
            }
        }))
        .await
        .unwrap()
}

/// A request from `owner` (with `owner`'s bearer token).
pub fn from<T>(owner: &str, message: T) -> Request<T> {
    let mut request = Request::new(message);
    request.metadata_mut().insert("authorization", bearer(owner));
    request
}

pub fn study(toml: &str) -> v1::Study {
    v1::Study::from(&rmuq::Study::from_toml(toml).unwrap())
}

pub fn create_request(toml: &str) -> v1::CreateStudyRequest {
    v1::CreateStudyRequest { study: Some(study(toml)), ..Default::default() }
}

pub async fn create(client: &mut Client, owner: &str, toml: &str) -> v1::StudyRecord {
    client.create_study(from(owner, create_request(toml))).await.unwrap().into_inner()
}

/// The same study run directly on the engine, in this process.
pub fn direct(toml: &str) -> (Vec<Window>, RunSummary) {
    let plan = rmuq::validate(&rmuq::Study::from_toml(toml).unwrap(), &rmuq::Limits::default()).unwrap();
    rmuq::run_to_end(&plan, &rmuq::thread_pool(1)).unwrap()
}

/// `stats.csv` and `schedule.csv` bytes of `windows`: what a user compares.
pub fn csv(windows: &[Window]) -> Vec<u8> {
    csv_of(&builtin_metrics(), windows)
}

/// [`csv`] of a mechanism with these metric names.
pub fn csv_of(metrics: &[String], windows: &[Window]) -> Vec<u8> {
    let mut out = Vec::new();
    for w in windows {
        rmuq::report::write_stats(&mut out, metrics, w).unwrap();
        rmuq::report::write_schedule(&mut out, w).unwrap();
    }
    out
}

/// Every step of `windows`, flattened (window boundaries do not matter to a reader).
pub fn steps(windows: &[Window]) -> Vec<rmuq::stats::StepStats> {
    windows.iter().flat_map(|w| w.steps.iter().cloned()).collect()
}

/// A watch stream, read to its end.
#[derive(Debug, Default)]
pub struct Watched {
    pub snapshot: Option<v1::StudyRecord>,
    pub windows: Vec<Window>,
    pub states: Vec<v1::State>,
    pub progress: Vec<v1::Progress>,
    pub summary: Option<v1::Summary>,
    pub error: Option<tonic_types::pb::Status>,
    /// Set when the stream itself failed (not the study).
    pub status: Option<Status>,
    /// `computed_at` of each window message that carried one.
    pub computed_at: Vec<prost_types::Timestamp>,
}

impl Watched {
    pub fn summary(&self) -> RunSummary {
        RunSummary::try_from(self.summary.clone().expect("the study succeeded")).unwrap()
    }
}

pub async fn watch(client: &mut Client, name: &str, from_step: u64) -> Watched {
    let request = v1::WatchStudyRequest { name: name.into(), from_step };
    let mut stream = client.watch_study(request).await.unwrap().into_inner();
    let mut watched = Watched::default();
    let read = async {
        loop {
            match stream.message().await {
                Ok(Some(message)) => {
                    watched.computed_at.extend(message.computed_at);
                    record(&mut watched, message.event.expect("every message has an event"))
                }
                Ok(None) => break,
                Err(status) => {
                    watched.status = Some(status);
                    break;
                }
            }
        }
    };
    tokio::time::timeout(Duration::from_secs(60), read).await.expect("the watch ends within a minute");
    watched
}

pub fn record(watched: &mut Watched, event: Event) {
    match event {
        Event::Snapshot(s) => {
            assert!(watched.snapshot.is_none(), "one snapshot, first");
            watched.snapshot = Some(s);
        }
        e => {
            assert!(watched.snapshot.is_some(), "the snapshot comes first");
            assert!(watched.summary.is_none() && watched.error.is_none(), "nothing after the end: {e:?}");
            match e {
                Event::Window(w) => watched.windows.push(Window::try_from(w).unwrap()),
                Event::StateChange(c) => watched.states.push(v1::State::try_from(c.state).unwrap()),
                Event::Progress(p) => watched.progress.push(p),
                Event::Summary(s) => watched.summary = Some(s),
                Event::Error(e) => watched.error = Some(e),
                // A study run until precise: live previews, which no test here reads.
                Event::PilotWindow(_) | Event::PrecisionCheck(_) => {}
                Event::Snapshot(_) => unreachable!(),
            }
        }
    }
}

pub async fn get(client: &mut Client, name: &str) -> v1::StudyRecord {
    client.get_study(v1::GetStudyRequest { name: name.into() }).await.unwrap().into_inner()
}

/// Polls until the study is in `state` (or panics after a while).
pub async fn wait_for(client: &mut Client, name: &str, state: v1::State) -> v1::StudyRecord {
    for _ in 0..600 {
        let record = get(client, name).await;
        if record.state == state as i32 {
            return record;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("{name} never reached {state:?}");
}

/// A small study of every series: quick, but with calibration, redraws and windows.
pub const SMALL: &str = r#"
name = "small"
samples = 12
seed = 5
window_steps = 10
[task]
t_end = 0.5
[uncertainty]
model = "compare"
[uncertainty.calibration]
samples = 6
"#;

/// A study that runs for a while (seconds) on one thread, in many windows.
pub fn long(seed: u64) -> String {
    format!(
        r#"
name = "long"
samples = 400
seed = {seed}
window_steps = 20
[task]
t_end = 6.0
[uncertainty]
model = "compare"
[uncertainty.calibration]
samples = 400
"#
    )
}

/// The metric names of the built-in mechanisms, which every study here uses.
fn builtin_metrics() -> Vec<String> {
    use rmuq::Mechanism;
    rmuq::AnyMechanism::builtin("prrr3").expect("a built-in").metric_names()
}

/// `rmuq-server` as a child process (killed when dropped).
pub struct ServerProcess {
    child: Option<Child>,
    pub url: String,
}

impl ServerProcess {
    /// A server on the SQLite file `db`, one engine thread, its socket beside the file.
    pub async fn start(db: &Path) -> ServerProcess {
        ServerProcess::start_with(db, &db.with_extension("sock"), &[]).await
    }

    /// A server on the database `db` (a path or a URL) with its socket at
    /// `socket`, one engine thread, and `args` besides.
    pub async fn start_with(db: &Path, socket: &Path, args: &[&str]) -> ServerProcess {
        ServerProcess::spawn(&mut ServerProcess::command(db, socket, args).await)
    }

    /// The command [`ServerProcess::start_with`] spawns (the tokens stored),
    /// for a test that sets more of its environment first.
    pub async fn command(db: &Path, socket: &Path, args: &[&str]) -> Command {
        store_tokens(db).await;
        let mut command = Command::new(env!("CARGO_BIN_EXE_rmuq-server"));
        command.args(["--listen", "127.0.0.1:0", "--threads", "1", "--shutdown-grace", "5", "--db"]).arg(db);
        command.arg("--socket").arg(socket).args(args).env("RUST_LOG", "warn");
        command
    }

    /// Starts `command` and reads where it listens: one line per listener,
    /// the socket first, then TCP (which the tests use).
    pub fn spawn(command: &mut Command) -> ServerProcess {
        let mut child = command.stdout(Stdio::piped()).spawn().expect("the server binary starts");
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let socket = lines.next().expect("a first line").unwrap();
        assert!(socket.starts_with("rmuq-server listening on unix:///"), "{socket}");
        let tcp = lines.next().expect("a second line").unwrap();
        let url = tcp.trim().strip_prefix("rmuq-server listening on ").expect("the server says where it listens");
        assert!(url.starts_with("http://127.0.0.1:"), "{url}");
        ServerProcess { url: url.to_string(), child: Some(child) }
    }

    /// Sends signal `name` (`-TERM`, `-INT`) and waits for the exit, off the
    /// runtime so that this process's clients keep answering meanwhile.
    pub async fn stop(mut self, name: &str) -> (std::process::ExitStatus, Duration) {
        let mut child = self.child.take().unwrap();
        let asked = Instant::now();
        let status = Command::new("kill").args([name, &child.id().to_string()]).status().unwrap();
        assert!(status.success());
        let exit = tokio::task::spawn_blocking(move || child.wait().unwrap()).await.unwrap();
        (exit, asked.elapsed())
    }
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}
