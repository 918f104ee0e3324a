//! `watch`, `export` and `plot ID`: following a study's stream to its end.

use std::io::Write;
use std::path::Path;

use rmuq::{Limits, Plan, RunSummary, Window};

use super::Global;
use super::connect::connect;
use super::sink::RunSink;
use crate::client::{Client, Event};
use crate::error::{Error, Result};
use crate::progress::{Mode, Progress};
use crate::record::{State, StudyInfo};
use crate::results::Results;

/// The plan of a study the server accepted (its limits are the server's, so none apply here).
pub fn plan_of(info: &StudyInfo) -> Result<Plan> {
    let limits = Limits::UNLIMITED;
    rmuq::validate(&info.study, &limits).map_err(|e| Error::invalid_study(&format!("study {}", info.id), &e))
}

/// What happens to a followed study's snapshot and windows.
pub trait Follower {
    /// The study as the watch opened, before any window.
    fn start(&mut self, _info: &StudyInfo) -> Result<()> {
        Ok(())
    }

    fn window(&mut self, progress: &mut Progress, window: &Window) -> Result<()>;
}

/// Follows study `id` from step 0 to its end.
pub async fn follow(client: &Client, id: &str, progress: &mut Progress, to: &mut dyn Follower) -> Result<RunSummary> {
    let mut watch = client.watch(id, 0);
    while let Some(event) = watch.next().await {
        match event? {
            Event::Snapshot(info) => {
                if info.state == State::Queued {
                    progress.note(&format!("study {} is queued", info.id));
                }
                // Only for the estimates: a study the server holds that this
                // client cannot plan is still followed.
                if let Ok(plan) = plan_of(&info) {
                    progress.expect(&plan);
                }
                to.start(&info)?;
            }
            Event::State(State::Running) => progress.restart_clock(),
            Event::State(_) | Event::Progress { .. } => {}
            Event::Resumed { from_step } => {
                progress.note(&format!("connection to the server lost; resumed at step {from_step}"))
            }
            Event::Window(w) => to.window(progress, &w)?,
            Event::Pilot(w) => progress.pilot(&w),
            Event::Check(check) => progress.check(&check),
            Event::Finished(summary) => return Ok(*summary),
        }
    }
    Err(Error::Failure(format!("the watch of study {id} ended without a result")))
}

/// Shows progress only.
struct Show;

impl Follower for Show {
    fn window(&mut self, progress: &mut Progress, window: &Window) -> Result<()> {
        progress.window(window);
        Ok(())
    }
}

/// The refusal of a watch whose server sent statistics before saying which study they belong to.
fn no_snapshot() -> Error {
    Error::Failure("the server sent statistics before the study's snapshot".into())
}

/// Writes the run's files into a directory once the study is known.
struct ToDir<'a> {
    dir: &'a Path,
    sink: Option<RunSink>,
}

impl Follower for ToDir<'_> {
    fn start(&mut self, info: &StudyInfo) -> Result<()> {
        self.sink = Some(RunSink::create(self.dir, &plan_of(info)?, false)?);
        Ok(())
    }

    fn window(&mut self, progress: &mut Progress, window: &Window) -> Result<()> {
        progress.window(window);
        self.sink.as_mut().ok_or_else(no_snapshot)?.window(window)
    }
}

/// Keeps everything in memory.
#[derive(Default)]
struct Collect {
    info: Option<StudyInfo>,
    windows: Vec<Window>,
}

impl Follower for Collect {
    fn start(&mut self, info: &StudyInfo) -> Result<()> {
        self.info = Some(info.clone());
        Ok(())
    }

    fn window(&mut self, _: &mut Progress, window: &Window) -> Result<()> {
        self.windows.push(window.clone());
        Ok(())
    }
}

/// `rmuq watch ID [--out DIR]`.
pub async fn watch(global: &Global, id: &str, out: Option<&Path>) -> Result<()> {
    let client = connect(global).await?;
    let mut progress = Progress::new(Mode::detect(global.quiet));
    match out {
        None => {
            let summary = follow(&client, id, &mut progress, &mut Show).await?;
            progress.finish();
            progress.result(&format!(
                "study {id} succeeded: {} sample-steps in {:.2} s",
                summary.sample_steps, summary.wall_seconds
            ));
            crate::losses::report(&summary)
        }
        Some(dir) => {
            let mut to = ToDir { dir, sink: None };
            let summary = follow(&client, id, &mut progress, &mut to).await?;
            to.sink.ok_or_else(no_snapshot)?.finish(&summary, true, &progress)
        }
    }
}

/// Every window of study `id` from step 0, with its snapshot.
async fn collect(global: &Global, id: &str) -> Result<(StudyInfo, Vec<Window>)> {
    let client = connect(global).await?;
    let mut all = Collect::default();
    follow(&client, id, &mut Progress::new(Mode::Quiet), &mut all).await?;
    Ok((all.info.ok_or_else(no_snapshot)?, all.windows))
}

/// What `export --format` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// `stats.csv`, byte for byte as `rmuq run` writes it.
    Csv,
    /// One JSON object per step (every series, every statistic, the dispersions).
    Jsonl,
}

/// `rmuq export ID --format csv|jsonl --out FILE`.
pub async fn export(global: &Global, id: &str, format: Format, out: &Path) -> Result<()> {
    let (info, windows) = collect(global, id).await?;
    let mut bytes = Vec::new();
    match format {
        Format::Csv => {
            let metrics = plan_of(&info)?.metrics;
            writeln!(bytes, "{}", rmuq::report::STATS_HEADER).expect("writing to memory cannot fail");
            for w in &windows {
                rmuq::report::write_stats(&mut bytes, &metrics, w).expect("writing to memory cannot fail");
            }
        }
        Format::Jsonl => {
            for step in windows.iter().flat_map(|w| &w.steps) {
                serde_json::to_writer(&mut bytes, step).expect("statistics always serialize");
                bytes.push(b'\n');
            }
        }
    }
    std::fs::write(out, bytes).map_err(|e| Error::io(out, "write", e))?;
    if !global.quiet {
        let steps: usize = windows.iter().map(|w| w.steps.len()).sum();
        println!("wrote {} ({steps} steps)", out.display());
    }
    Ok(())
}

/// The results of study `id`, for `plot ID`.
pub async fn results(global: &Global, id: &str) -> Result<Results> {
    let (info, windows) = collect(global, id).await?;
    let plan = plan_of(&info)?;
    Ok(Results::from_windows(&windows, &plan))
}
