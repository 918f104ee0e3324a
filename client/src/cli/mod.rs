//! The `rmuq` command line: argument parsing and dispatch.
//!
//! Each subcommand lives in its own file and is a thin layer over the
//! library ([`crate::local`], [`crate::output`], [`crate::figures`] and the
//! client); this module only turns arguments into calls and errors into a
//! single line and an exit code.

mod connect;
mod evaluate;
mod manage;
mod model;
mod plot;
mod run;
mod sink;
mod ui;
mod watch;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::error::{Error, Result};
use crate::figures::{Figure, Stat, TimeWindow};
use crate::record::State;

#[derive(Debug, Parser)]
#[command(
    name = "rmuq",
    version,
    about = "Monte Carlo uncertainty studies of robot dynamics (random matrices and random parameters)"
)]
pub struct Cli {
    #[command(flatten)]
    pub global: Global,
    #[command(subcommand)]
    pub command: Command,
}

/// Flags every subcommand accepts.
#[derive(Debug, Args)]
pub struct Global {
    /// Server address: unix:///PATH, https://HOST:PORT or http://127.0.0.1:PORT (default: the local
    /// socket, the first that exists of $XDG_RUNTIME_DIR/rmuq/rmuq.sock (else /tmp/rmuq-UID/rmuq.sock)
    /// and /run/rmuq/rmuq.sock; `run` starts an embedded server when nothing answers there).
    #[arg(long, global = true, env = "RMUQ_SERVER")]
    pub server: Option<String>,
    /// File holding the bearer token for a TCP server (else the RMUQ_TOKEN variable is used).
    #[arg(long, global = true, env = "RMUQ_TOKEN_FILE", value_name = "FILE")]
    pub token_file: Option<PathBuf>,
    /// CA certificate (PEM) of an https:// server, trusted instead of the system's roots.
    #[arg(long, global = true, env = "RMUQ_TLS_CA", value_name = "FILE")]
    pub tls_ca: Option<PathBuf>,
    /// Who you are, for --mine; the server knows the caller itself and refuses a request whose
    /// --owner names someone else (default: your login name).
    #[arg(long, global = true, env = "RMUQ_OWNER")]
    pub owner: Option<String>,
    /// No progress and no notes on stderr (nor `run`'s and `watch`'s closing lines on stdout).
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// Seconds one request may wait out the server's rate limit (RATE_LIMITED), retried with a
    /// jittered exponential backoff, before the refusal ends the command (0: never retried).
    #[arg(long, global = true, env = "RMUQ_RATE_LIMIT_WAIT", value_name = "SECONDS")]
    #[arg(default_value_t = 60.0, value_parser = rate_limit_wait)]
    pub rate_limit_wait: f64,
}

/// `--rate-limit-wait`: seconds in [0, 3600].
fn rate_limit_wait(text: &str) -> std::result::Result<f64, String> {
    let seconds: f64 = text.parse().map_err(|_| format!("must be a number of seconds in [0, 3600] (got {text:?})"))?;
    if !(0.0..=3600.0).contains(&seconds) {
        return Err(format!("must be a number of seconds in [0, 3600] (got {seconds})"));
    }
    Ok(seconds)
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a study to the end and write stats.csv, schedule.csv, summary.json and figures into a directory.
    Run(RunArgs),
    /// Run a batch of designs over one base study (common random numbers) and print each design's figures as CSV.
    Evaluate(EvaluateArgs),
    /// Queue a study on the server and print its id.
    Submit {
        /// The study file (TOML).
        study: PathBuf,
        /// Higher runs first.
        #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
        priority: i32,
        /// Idempotency key: submitting again with the same key and study returns the same id.
        #[arg(long)]
        request_id: Option<String>,
    },
    /// Follow a study to its end, showing progress (and writing its files with --out).
    Watch {
        id: String,
        /// Also write stats.csv, schedule.csv, summary.json and figures into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Show one study: state, progress, times, error or summary.
    Status { id: String },
    /// List studies, newest first.
    List {
        /// Only studies in this state.
        #[arg(long, value_enum)]
        state: Option<State>,
        /// Only studies of this owner (default: everyone's).
        #[arg(long = "of")]
        of_owner: Option<String>,
        /// Only my studies (those of --owner, by default my login name).
        #[arg(long, conflicts_with = "of_owner")]
        mine: bool,
    },
    /// Cancel a queued or running study.
    Cancel { id: String },
    /// Delete a finished study and its results.
    Delete { id: String },
    /// Write a study's per-step statistics to a file.
    Export {
        id: String,
        #[arg(long, value_enum)]
        format: watch::Format,
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw a figure from an output directory or a server study.
    Plot(PlotArgs),
    /// Print M, C, g, B and the tip position of a URDF robot at one state, as JSON.
    Model(ModelArgs),
    /// Sign a browser into the server's dashboard: print a one-time login link and open it.
    Ui {
        /// Only print the link (for another machine's browser, or a script).
        #[arg(long)]
        no_open: bool,
    },
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The study file (TOML).
    pub study: PathBuf,
    /// Output directory (created if missing; its files are replaced).
    #[arg(long)]
    pub out: PathBuf,
    /// Run in this process instead of on a server.
    #[arg(long)]
    pub local: bool,
    /// Engine worker threads of a local run or an embedded server (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Also write paths.csv with the per-step values of the first K samples of each series (local runs).
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub trace: usize,
    /// Do not draw figures.
    #[arg(long)]
    pub no_figures: bool,
    /// Data directory of an embedded server: its database is DIR/server.db
    /// (default: the standalone server's database, ~/.local/share/rmuq/server.db on Linux).
    #[arg(long, value_name = "DIR", env = "RMUQ_DATA_DIR")]
    pub data_dir: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// The base study file (TOML).
    pub study: PathBuf,
    /// The designs (CSV): a header of dotted field names (task.kp, mechanism.parameters.l1), one row per
    /// design, each cell a JSON value ("[20, 20, 20, 20]" quoted for a vector), empty to keep the base's.
    pub designs: PathBuf,
    /// Also write evaluation.csv and design-K/summary.json into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run in this process instead of on a server.
    #[arg(long)]
    pub local: bool,
    /// Engine worker threads of a local run or an embedded server (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Weight W of the objective column: integral of the statistic of the metric + W * integral of its
    /// std (by default e_x_mean_integral + W * e_x_std_integral; inf where the series lost a sample or the
    /// design failed).
    #[arg(long, value_name = "W", default_value_t = 0.0, allow_hyphen_values = true)]
    pub weight: f64,
    /// The metric the objective column is made of: any the study reports (e_x, e_phi, e_q, q_1, ...).
    #[arg(long, value_name = "NAME", default_value = "e_x")]
    pub metric: String,
    /// The statistic of the metric over the samples that the objective takes.
    #[arg(long, value_name = "STAT", default_value = "mean",
          value_parser = clap::builder::PossibleValuesParser::new(["mean", "std", "min", "max", "p05", "p50", "p95"]))]
    pub statistic: String,
    /// Take the statistic (and its std) at the final step instead of integrating them over t.
    #[arg(long = "final")]
    pub at_final: bool,
    /// Data directory of an embedded server (as for `run`).
    #[arg(long, value_name = "DIR", env = "RMUQ_DATA_DIR")]
    pub data_dir: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// An output directory of `rmuq run`, or the id of a study on the server; two to six of them
    /// are overlaid on one figure (`--figure compare`).
    #[arg(required = true, value_name = "ID|DIR")]
    pub sources: Vec<String>,
    /// Figure file; `.png` or `.svg`.
    #[arg(long)]
    pub out: PathBuf,
    /// Which figure (default: uncertainty when the study has uncertain series, else nominal;
    /// compare for several studies).
    #[arg(long, value_enum)]
    pub figure: Option<Figure>,
    /// The metrics to draw, by name as stats.csv gives them (default: the figure's own).
    #[arg(long, value_delimiter = ',', value_name = "NAME[,NAME]")]
    pub metric: Vec<String>,
    /// The series to draw (default: the figure's own).
    #[arg(long, value_delimiter = ',', value_name = "SERIES[,SERIES]", value_parser = crate::figures::options::parse_series)]
    pub series: Vec<rmuq::Series>,
    /// What to draw of each metric: one statistic as a line, or the bands (default: the figure's own).
    #[arg(long, value_enum)]
    pub stat: Option<Stat>,
    /// A logarithmic y axis (values at or below 0 sit on its floor).
    #[arg(long)]
    pub log: bool,
    /// Only the times from START to END, s (either side may be empty: `2:`, `:1.5`).
    #[arg(long = "t", value_name = "START:END", allow_hyphen_values = true)]
    pub t: Option<TimeWindow>,
    /// Width in pixels (default: 1200, wider for more than three columns of panels).
    #[arg(long)]
    pub width: Option<u32>,
    /// Height in pixels (default: 800, taller when the rows of panels need room).
    #[arg(long)]
    pub height: Option<u32>,
}

#[derive(Debug, Args)]
pub struct ModelArgs {
    /// The robot (URDF file).
    pub urdf: PathBuf,
    /// Joint positions (rad or m), comma-separated, one per joint in chain order (default: zeros).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_name = "Q1,Q2,...")]
    pub q: Option<Vec<f64>>,
    /// Joint velocities (rad/s or m/s), comma-separated (default: zeros).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_name = "V1,V2,...")]
    pub qd: Option<Vec<f64>>,
    /// First link of the chain, held fixed (default: the root link).
    #[arg(long)]
    pub base_link: Option<String>,
    /// Last link of the chain (default: the single leaf below the base).
    #[arg(long)]
    pub tip_link: Option<String>,
    /// Gravity in the base frame (m/s^2).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_name = "X,Y,Z", default_value = "0,0,-9.81")]
    pub gravity: Vec<f64>,
    /// Viscous damping per joint (N m s/rad or N s/m), comma-separated, in
    /// place of the file's (a study's `mechanism.damping`).
    #[arg(long, value_delimiter = ',', value_name = "D1,D2,...")]
    pub damping: Option<Vec<f64>>,
    /// The position (rad or m) of a joint off the chain, as JOINT=VALUE; may
    /// be repeated (a study's `mechanism.locked`). Default: 0 within its limits.
    #[arg(long = "locked", value_name = "JOINT=VALUE", allow_hyphen_values = true)]
    pub locked: Vec<String>,
}

/// Parses the process arguments, runs the command and returns the exit code.
pub fn main() -> i32 {
    quiet_panics();
    let cli = Cli::parse();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| execute(cli))).unwrap_or_else(|panic| {
        Err(Error::Failure(format!("internal error: {}", rmuq::engine::panic_message(&*panic))))
    });
    match outcome {
        Ok(()) => 0,
        Err(e) => {
            // Some errors are several (every bad key of a study file): one a line.
            for line in e.to_string().lines() {
                eprintln!("error: {line}");
            }
            e.exit_code()
        }
    }
}

/// Silences the default panic message and backtrace unless `RUST_BACKTRACE`
/// asks for them. A panic inside the engine comes back as its error
/// (`the engine failed: ...`) and any other one is caught by [`main`], so
/// either way the user gets the one `error:` line of every failure; the
/// default report would only repeat it in a form meant for developers.
fn quiet_panics() {
    if std::env::var_os("RUST_BACKTRACE").is_none() {
        std::panic::set_hook(Box::new(|_| {}));
    }
}

pub fn execute(cli: Cli) -> Result<()> {
    let g = &cli.global;
    match cli.command {
        Command::Run(args) => run::run(g, &args),
        Command::Evaluate(args) => evaluate::evaluate(g, &args),
        Command::Plot(args) => plot::plot(g, &args),
        Command::Model(args) => model::model(&args),
        Command::Submit { study, priority, request_id } => block_on(manage::submit(g, &study, priority, request_id)),
        Command::Watch { id, out } => block_on(watch::watch(g, &id, out.as_deref())),
        Command::Status { id } => block_on(manage::status(g, &id)),
        Command::List { state, of_owner, mine } => {
            let owner = if mine { Some(g.owner.clone().unwrap_or_else(crate::client::login_name)) } else { of_owner };
            block_on(manage::list(g, state, owner))
        }
        Command::Cancel { id } => block_on(manage::cancel(g, &id)),
        Command::Delete { id } => block_on(manage::delete(g, &id)),
        Command::Export { id, format, out } => block_on(watch::export(g, &id, format, &out)),
        Command::Ui { no_open } => block_on(ui::ui(g, no_open)),
    }
}

/// Runs a command that talks to a server. The runtime has several workers
/// because an embedded server shares it with the command.
fn block_on<T>(command: impl Future<Output = Result<T>>) -> Result<T> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| Error::Failure(format!("cannot start the async runtime: {e}")))?
        .block_on(command)
}
