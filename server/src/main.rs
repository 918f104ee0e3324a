//! `rmuq-server`: the study service as a process. Flags over an optional
//! `--config FILE` over the defaults; see `docs/server.md`.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use rmuq_server::config::seconds;
use rmuq_server::{Config, ConfigFile, LogFormat, shutdown, telemetry};

#[derive(Parser, Debug)]
#[command(name = "rmuq-server", version, about = "The rmuq study service (gRPC, rmuq.v1.Studies)")]
struct Args {
    /// TOML file with any of the settings below (flags win over it).
    #[arg(long, value_name = "FILE", env = "RMUQ_SERVER_CONFIG")]
    config: Option<PathBuf>,
    /// Address to listen on [default: 127.0.0.1:50051]. Use 0.0.0.0 only deliberately.
    #[arg(long, value_name = "ADDR")]
    listen: Option<SocketAddr>,
    /// SQLite database file, created on first start [default: $XDG_DATA_HOME/rmuq/server.db].
    #[arg(long, value_name = "PATH")]
    db: Option<PathBuf>,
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
    /// Queued studies per owner [default: 1000].
    #[arg(long, value_name = "N")]
    max_queued_per_owner: Option<usize>,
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
    /// Log line format (filter with RUST_LOG) [default: text].
    #[arg(long, value_enum)]
    log_format: Option<LogFormat>,
}

fn config(args: &Args) -> Result<(Config, LogFormat), String> {
    let file = match &args.config {
        Some(path) => ConfigFile::read(path).map_err(|e| e.to_string())?,
        None => ConfigFile::default(),
    };
    let mut config = file.apply(Config::default());
    config.listen = args.listen.unwrap_or(config.listen);
    config.db = args.db.clone().unwrap_or(config.db);
    config.threads = args.threads.unwrap_or(config.threads);
    config.max_running = args.max_running.unwrap_or(config.max_running);
    let limits = &mut config.limits;
    limits.max_samples = args.max_samples.unwrap_or(limits.max_samples);
    limits.max_steps = args.max_steps.unwrap_or(limits.max_steps);
    limits.max_queued_per_owner = args.max_queued_per_owner.unwrap_or(limits.max_queued_per_owner);
    limits.max_watchers = args.max_watchers.unwrap_or(limits.max_watchers);
    limits.max_message_bytes = args.max_message_bytes.unwrap_or(limits.max_message_bytes);
    limits.max_study_bytes = args.max_study_bytes.unwrap_or(limits.max_study_bytes);
    if let Some(value) = args.shutdown_grace {
        config.shutdown_grace = seconds("--shutdown-grace", value)?;
    }
    if let Some(value) = args.store_retry_for {
        config.store_retry_for = seconds("--store-retry-for", value)?;
    }
    config.limits.check().map_err(|e| format!("--{}", e.replace('_', "-")))?;
    if config.max_running == 0 {
        return Err("--max-running must be at least 1".into());
    }
    Ok((config, args.log_format.or(file.log_format).unwrap_or_default()))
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
    telemetry::init(log_format);
    let server = match rmuq_server::start(config).await {
        Ok(server) => server,
        Err(e) => {
            eprintln!("rmuq-server: {e}");
            return ExitCode::FAILURE;
        }
    };
    // One stable line on stdout, for scripts and tests that start the server on port 0.
    println!("rmuq-server listening on {}", server.local_addr());
    shutdown::signal().await;
    server.shutdown().await;
    ExitCode::SUCCESS
}
