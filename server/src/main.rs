//! `rmuq-server`: the study service as a process. Flags over an optional
//! `--config FILE` over the defaults; see `docs/server.md`. The `token`
//! subcommands manage the bearer tokens of TCP clients in the same database.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use rmuq_server::config::seconds;
use rmuq_server::identity::Visibility;
use rmuq_server::store::Location;
use rmuq_server::store::NewToken;
use rmuq_server::transport::TlsFiles;
use rmuq_server::{Config, ConfigFile, LogFormat, record, shutdown, telemetry, token};

#[derive(Parser, Debug)]
#[command(name = "rmuq-server", version, about = "The rmuq study service (gRPC, rmuq.v1.Studies)")]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    /// TOML file with any of the settings below (flags win over it).
    #[arg(long, value_name = "FILE", env = "RMUQ_SERVER_CONFIG", global = true)]
    config: Option<PathBuf>,
    /// SQLite database file, created on first start, or a PostgreSQL URL
    /// (`postgres://USER@HOST/DB`) [default: $XDG_DATA_HOME/rmuq/server.db].
    #[arg(long, value_name = "PATH", global = true)]
    db: Option<PathBuf>,

    // Listeners and identity.
    /// Unix socket for local users, who are known by their OS user [default: $XDG_RUNTIME_DIR/rmuq/rmuq.sock].
    #[arg(long, value_name = "PATH")]
    socket: Option<PathBuf>,
    /// Serve no Unix socket (then --listen is required).
    #[arg(long, conflicts_with = "socket")]
    no_socket: bool,
    /// Permission bits of the socket, octal: who may connect [default: 660, the server's user and group].
    #[arg(long, value_name = "OCTAL", value_parser = octal)]
    socket_mode: Option<u32>,
    /// Also listen on TCP here; every TCP request needs a bearer token [default: no TCP].
    #[arg(long, value_name = "ADDR")]
    listen: Option<SocketAddr>,
    /// Serve Prometheus metrics at http://ADDR/metrics (e.g. 127.0.0.1:9464) [default: not served].
    #[arg(long, value_name = "ADDR")]
    metrics: Option<SocketAddr>,
    /// Serve the dashboard (queue, live studies, comparisons) in a browser at http://ADDR/;
    /// users sign in with `rmuq ui` [default: not served; ADDR defaults to 127.0.0.1:8780].
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = rmuq_server::dashboard::DEFAULT_ADDR)]
    http: Option<SocketAddr>,
    /// A host name the dashboard answers to besides the loopback names and its address (the Host
    /// header is checked); repeat for several; the first is the one login links use.
    #[arg(long, value_name = "NAME[:PORT]")]
    http_host: Vec<String>,
    /// TLS certificate chain (PEM) of the TCP listener; required off loopback.
    #[arg(long, value_name = "FILE", requires = "tls_key")]
    tls_cert: Option<PathBuf>,
    /// TLS private key (PEM) of the TCP listener.
    #[arg(long, value_name = "FILE", requires = "tls_cert")]
    tls_key: Option<PathBuf>,
    /// Require TLS client certificates signed by this CA (PEM).
    #[arg(long, value_name = "FILE", requires = "tls_cert")]
    tls_client_ca: Option<PathBuf>,
    /// Serve plaintext TCP off loopback: tokens then travel in the clear. Logged as a warning.
    #[arg(long)]
    insecure_plaintext_on_network: bool,
    /// Who reads a study: every authenticated user, or its owner only (admins read all) [default: all].
    #[arg(long, value_enum)]
    visibility: Option<Visibility>,
    /// OS users who are admins on the socket, comma-separated (root and the server's user always are).
    #[arg(long, value_name = "USERS", value_delimiter = ',')]
    admins: Option<Vec<String>>,
    /// Members of this OS group are admins on the socket.
    #[arg(long, value_name = "GROUP")]
    admin_group: Option<String>,

    // Connection limits.
    /// HTTP/2 streams open at once on one connection [default: 64].
    #[arg(long, value_name = "N")]
    max_streams_per_connection: Option<u32>,
    /// Requests handled at once, all connections together [default: 1024].
    #[arg(long, value_name = "N")]
    max_concurrent_requests: Option<usize>,
    /// Largest request header block in bytes [default: 16384].
    #[arg(long, value_name = "BYTES")]
    max_header_bytes: Option<u32>,
    /// Seconds a unary call may take on the server [default: 60].
    #[arg(long, value_name = "SECONDS")]
    request_timeout: Option<f64>,
    /// Seconds between HTTP/2 keepalive pings [default: 30].
    #[arg(long, value_name = "SECONDS")]
    keepalive_interval: Option<f64>,
    /// Seconds a keepalive ping may go unanswered [default: 20].
    #[arg(long, value_name = "SECONDS")]
    keepalive_timeout: Option<f64>,
    /// Seconds a TLS client has for its handshake [default: 10].
    #[arg(long, value_name = "SECONDS")]
    tls_handshake_timeout: Option<f64>,
    /// Seconds a connection may go without a byte from its peer [default: 120].
    #[arg(long, value_name = "SECONDS")]
    idle_timeout: Option<f64>,
    /// Requests per second per owner, on average; 0 for no limit [default: 50].
    #[arg(long, value_name = "RATE")]
    requests_per_second_per_owner: Option<f64>,
    /// Requests one owner may send at once above the rate [default: 200].
    #[arg(long, value_name = "N")]
    request_burst_per_owner: Option<f64>,

    // Store, engine and queue.
    /// Engine worker threads, 0 for one per core [default: 0].
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Studies running at once [default: 1].
    #[arg(long, value_name = "N")]
    max_running: Option<usize>,
    /// Largest `samples` per study [default: 100000].
    #[arg(long, value_name = "N")]
    max_samples: Option<u64>,
    /// Largest number of time steps per study [default: 1000000].
    #[arg(long, value_name = "N")]
    max_steps: Option<u64>,
    /// Most shards (`samples / shard_samples`) per series of a study split over servers [default: 1000].
    #[arg(long, value_name = "N")]
    max_shards: Option<u64>,
    /// Queued studies per owner [default: 1000].
    #[arg(long, value_name = "N")]
    max_queued_per_owner: Option<usize>,
    /// Studies of one owner running at once, 0 for only --max-running [default: 0].
    #[arg(long, value_name = "N")]
    max_running_per_owner: Option<usize>,
    /// Samples × steps of one owner's queued studies, summed [default: 1000000000000].
    #[arg(long, value_name = "N")]
    max_queued_sample_steps_per_owner: Option<u64>,
    /// Highest priority a non-admin may ask for [default: 0].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    max_priority: Option<i32>,
    /// Open watch streams, all clients together [default: 1024].
    #[arg(long, value_name = "N")]
    max_watchers: Option<usize>,
    /// Largest request or response message in bytes, at least 65536 [default: 4194304].
    #[arg(long, value_name = "BYTES")]
    max_message_bytes: Option<usize>,
    /// Largest encoded study in bytes, within a quarter of a message [default: 262144].
    #[arg(long, value_name = "BYTES")]
    max_study_bytes: Option<usize>,
    /// Seconds a shutdown waits for running studies to finish their window [default: 10].
    #[arg(long, value_name = "SECONDS")]
    shutdown_grace: Option<f64>,
    /// Seconds a study whose run fails on the store (full disk, I/O error) is
    /// retried before it fails with the store's error [default: 600].
    #[arg(long, value_name = "SECONDS")]
    store_retry_for: Option<f64>,
    /// This server's name among several on one PostgreSQL, kept with the
    /// studies it holds [default: HOST:PID].
    #[arg(long, value_name = "NAME")]
    server_name: Option<String>,
    /// Seconds a claim on a study lasts unless renewed, on a PostgreSQL
    /// shared by several servers: how soon a dead server's study is taken
    /// over [default: 15].
    #[arg(long, value_name = "SECONDS")]
    lease_seconds: Option<f64>,
    /// Log line format (filter with RUST_LOG) [default: text].
    #[arg(long, value_enum)]
    log_format: Option<LogFormat>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Bearer tokens of TCP clients, in the server's database (`--db` or the config's `db`).
    #[command(subcommand)]
    Token(TokenCommand),
}

#[derive(Subcommand, Debug)]
enum TokenCommand {
    /// Create a token and print it once (only its hash is stored).
    Create {
        /// The owner every request with this token acts as.
        #[arg(long)]
        owner: String,
        /// The holder may cancel and delete every owner's studies and raise priorities.
        #[arg(long)]
        admin: bool,
    },
    /// List tokens: id, owner, admin, created, revoked (never the token).
    List,
    /// Revoke a token by its id; its next request is refused.
    Revoke { id: i64 },
}

fn octal(text: &str) -> Result<u32, String> {
    let digits = text.trim_start_matches("0o");
    match u32::from_str_radix(digits, 8) {
        Ok(mode) if mode <= 0o777 => Ok(mode),
        _ => Err(format!("must be octal permission bits from 000 to 777 (got {text:?})")),
    }
}

/// A flag's seconds over the file's (range checked with the rest of `[transport]`).
fn transport_seconds(value: Option<f64>, into: &mut f64) {
    if let Some(v) = value {
        *into = v;
    }
}

fn config(args: &Args) -> Result<(Config, LogFormat), String> {
    let file = match &args.config {
        Some(path) => ConfigFile::read(path).map_err(|e| e.to_string())?,
        None => ConfigFile::default(),
    };
    let mut config = file.apply(Config::default());
    if args.no_socket {
        config.socket = None;
    }
    config.socket = args.socket.clone().or(config.socket);
    config.socket_mode = args.socket_mode.unwrap_or(config.socket_mode);
    config.listen = args.listen.or(config.listen);
    config.metrics = args.metrics.or(config.metrics);
    config.http = args.http.or(config.http);
    if !args.http_host.is_empty() {
        config.http_hosts = args.http_host.clone();
    }
    if let (Some(cert), Some(key)) = (&args.tls_cert, &args.tls_key) {
        config.tls = Some(TlsFiles { cert: cert.clone(), key: key.clone(), client_ca: args.tls_client_ca.clone() });
    }
    config.insecure_plaintext_on_network |= args.insecure_plaintext_on_network;
    let access = &mut config.access;
    access.visibility = args.visibility.unwrap_or(access.visibility);
    access.admins = args.admins.clone().unwrap_or(std::mem::take(&mut access.admins));
    access.admin_group = args.admin_group.clone().or(access.admin_group.take());
    let transport = &mut config.transport;
    transport.max_streams_per_connection =
        args.max_streams_per_connection.unwrap_or(transport.max_streams_per_connection);
    transport.max_concurrent_requests = args.max_concurrent_requests.unwrap_or(transport.max_concurrent_requests);
    transport.max_header_bytes = args.max_header_bytes.unwrap_or(transport.max_header_bytes);
    transport_seconds(args.request_timeout, &mut transport.request_timeout_seconds);
    transport_seconds(args.keepalive_interval, &mut transport.keepalive_interval_seconds);
    transport_seconds(args.keepalive_timeout, &mut transport.keepalive_timeout_seconds);
    transport_seconds(args.tls_handshake_timeout, &mut transport.tls_handshake_timeout_seconds);
    transport_seconds(args.idle_timeout, &mut transport.idle_timeout_seconds);
    transport.requests_per_second_per_owner =
        args.requests_per_second_per_owner.unwrap_or(transport.requests_per_second_per_owner);
    transport.request_burst_per_owner = args.request_burst_per_owner.unwrap_or(transport.request_burst_per_owner);
    transport.check()?;

    config.db = args.db.clone().unwrap_or(config.db);
    config.threads = args.threads.unwrap_or(config.threads);
    config.max_running = args.max_running.unwrap_or(config.max_running);
    let limits = &mut config.limits;
    limits.max_samples = args.max_samples.unwrap_or(limits.max_samples);
    limits.max_steps = args.max_steps.unwrap_or(limits.max_steps);
    limits.max_shards = args.max_shards.unwrap_or(limits.max_shards);
    limits.max_queued_per_owner = args.max_queued_per_owner.unwrap_or(limits.max_queued_per_owner);
    limits.max_running_per_owner = args.max_running_per_owner.unwrap_or(limits.max_running_per_owner);
    limits.max_queued_sample_steps_per_owner =
        args.max_queued_sample_steps_per_owner.unwrap_or(limits.max_queued_sample_steps_per_owner);
    limits.max_priority = args.max_priority.unwrap_or(limits.max_priority);
    limits.max_watchers = args.max_watchers.unwrap_or(limits.max_watchers);
    limits.max_message_bytes = args.max_message_bytes.unwrap_or(limits.max_message_bytes);
    limits.max_study_bytes = args.max_study_bytes.unwrap_or(limits.max_study_bytes);
    if let Some(value) = args.shutdown_grace {
        config.shutdown_grace = seconds("--shutdown-grace", value)?;
    }
    if let Some(value) = args.lease_seconds {
        config.lease = seconds("--lease-seconds", value)?;
    }
    config.server_name = args.server_name.clone().or(config.server_name);
    if let Some(value) = args.store_retry_for {
        config.store_retry_for = seconds("--store-retry-for", value)?;
    }
    config.limits.check().map_err(|e| format!("--{}", e.replace('_', "-")))?;
    if config.max_running == 0 {
        return Err("--max-running must be at least 1".into());
    }
    Ok((config, args.log_format.or(file.log_format).unwrap_or_default()))
}

/// `token create|list|revoke`: straight on the database file. SQLite's WAL
/// lets this run beside a live server, which reads tokens on every request,
/// so a new token works and a revoked one fails from the next request on.
async fn tokens(command: &TokenCommand, config: &Config) -> Result<(), String> {
    let location = Location::of(&config.db);
    let store = location.open_beside_server().await.map_err(|e| format!("{location}: {e}"))?;
    let result = match command {
        TokenCommand::Create { owner, admin } => {
            let owner = owner.trim();
            if owner.is_empty() || owner.len() > 128 || owner.chars().any(char::is_control) {
                return Err("--owner must be 1 to 128 printable characters".into());
            }
            let text = token::generate().map_err(|e| e.to_string())?;
            let new =
                NewToken { hash: token::hash(&text), owner: owner.into(), admin: *admin, create_time: record::now() };
            let row = store.insert_token(new).await.map_err(|e| e.to_string())?;
            eprintln!(
                "token {} for {}{}: shown once, store it now (only its hash is kept)",
                row.id,
                row.owner,
                if row.admin { " (admin)" } else { "" }
            );
            println!("{text}");
            Ok(())
        }
        TokenCommand::List => {
            let rows = store.tokens().await.map_err(|e| e.to_string())?;
            println!("{:>5}  {:<24} {:<5}  {:<20}  revoked", "id", "owner", "admin", "created");
            for row in rows {
                let when = record::utc;
                println!(
                    "{:>5}  {:<24} {:<5}  {:<20}  {}",
                    row.id,
                    row.owner,
                    if row.admin { "yes" } else { "no" },
                    when(row.create_time),
                    row.revoke_time.map_or("-".into(), when)
                );
            }
            Ok(())
        }
        TokenCommand::Revoke { id } => match store.revoke_token(*id, record::now()).await {
            Ok(true) => {
                println!("token {id} revoked");
                Ok(())
            }
            Ok(false) => Err(format!("no unrevoked token {id} (see `rmuq-server token list`)")),
            Err(e) => Err(e.to_string()),
        },
    };
    let _ = store.close().await;
    result
}

#[tokio::main]
async fn main() -> ExitCode {
    let args = Args::parse();
    let (config, log_format) = match config(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("rmuq-server: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(Command::Token(command)) = &args.command {
        return match tokens(command, &config).await {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("rmuq-server token: {e}");
                ExitCode::FAILURE
            }
        };
    }
    telemetry::init(log_format);
    let server = match rmuq_server::start(config).await {
        Ok(server) => server,
        Err(e) => {
            eprintln!("rmuq-server: {e}");
            return ExitCode::FAILURE;
        }
    };
    // One stable line on stdout per listener, for scripts and tests that start the server on port 0.
    if let Some(path) = server.socket() {
        println!("rmuq-server listening on unix://{}", path.display());
    }
    if let Some(addr) = server.tcp_addr() {
        println!("rmuq-server listening on {}://{addr}", if server.tls() { "https" } else { "http" });
    }
    if let Some(addr) = server.metrics_addr() {
        println!("rmuq-server metrics on http://{addr}/metrics");
    }
    if let Some(url) = server.dashboard_url() {
        println!("rmuq-server dashboard on {url}/");
    }
    shutdown::signal().await;
    server.shutdown().await;
    ExitCode::SUCCESS
}
