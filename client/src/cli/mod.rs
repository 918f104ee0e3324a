//! The `rmuq` command line: argument parsing and dispatch.
//!
//! Each subcommand lives in its own file and is a thin layer over the
//! library ([`crate::local`], [`crate::output`], [`crate::figures`] and the
//! client); this module only turns arguments into calls and errors into a
//! single line and an exit code.

mod plot;
mod run;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::error::Result;
use crate::figures::Figure;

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
    /// Server address (default http://127.0.0.1:50051; `run` starts an embedded server when nothing answers there).
    #[arg(long, global = true, env = "RMUQ_SERVER")]
    pub server: Option<String>,
    /// Owner name sent with every request (the server's fair share and filters use it).
    #[arg(long, global = true, env = "RMUQ_OWNER", default_value = "anonymous")]
    pub owner: String,
    /// No progress output.
    #[arg(long, short, global = true)]
    pub quiet: bool,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a study to the end and write stats.csv, schedule.csv, summary.json and figures into a directory.
    Run(RunArgs),
    /// Draw a figure from an output directory or a server study.
    Plot(PlotArgs),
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
    /// Worker threads for a local run (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Also write paths.csv with the per-step values of the first K samples of each series (local runs).
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub trace: usize,
    /// Do not draw figures.
    #[arg(long)]
    pub no_figures: bool,
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// An output directory of `rmuq run`, or the id of a study on the server.
    pub source: String,
    /// Figure file; `.png` or `.svg`.
    #[arg(long)]
    pub out: PathBuf,
    /// Which figure (default: errors when the study has uncertain series, else nominal).
    #[arg(long, value_enum)]
    pub figure: Option<Figure>,
    /// Width in pixels.
    #[arg(long, default_value_t = crate::figures::DEFAULT_SIZE.0)]
    pub width: u32,
    /// Height in pixels.
    #[arg(long, default_value_t = crate::figures::DEFAULT_SIZE.1)]
    pub height: u32,
}

/// Parses the process arguments, runs the command and returns the exit code.
pub fn main() -> i32 {
    let cli = Cli::parse();
    match execute(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}

pub fn execute(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(args) => run::run(&cli.global, &args),
        Command::Plot(args) => plot::plot(&cli.global, &args),
    }
}
