//! `rmuq run`: a study to the end, into an output directory, in-process or on a server.

use std::path::Path;

use rmuq::engine::Update;
use rmuq::{Plan, RunSummary, Study, Window};

use super::connect::connect_or_embed;
use super::watch::{Follower, follow};
use super::{Global, RunArgs};
use crate::client::CreateOptions;
use crate::error::{Error, Result};
use crate::figures;
use crate::local;
use crate::losses;
use crate::output::OutputDir;
use crate::progress::{Mode, Progress};
use crate::results::Results;
use crate::study_file;

pub fn run(global: &Global, args: &RunArgs) -> Result<()> {
    let (study, plan) = study_file::load(&args.study)?;
    let mut progress = Progress::new(Mode::detect(global.quiet));
    if args.local {
        let mut sink = RunSink::create(&args.out, &plan, args.trace > 0)?;
        let summary = local::run_updates(&plan, args.threads, args.trace, &mut |update| match update {
            Update::Final(w) => {
                progress.window(&w);
                sink.window(&w)
            }
            Update::Pilot(w) => {
                progress.pilot(&w);
                Ok(())
            }
            Update::Check(check) => {
                progress.check(&check);
                Ok(())
            }
            Update::Intervals(_) | Update::Influence(_) => Ok(()),
        })?;
        return sink.finish(&summary, !args.no_figures, &progress);
    }
    if args.trace > 0 {
        return Err(Error::Invalid("--trace needs --local: per-sample paths are not part of the server API".into()));
    }
    super::block_on(remote(global, args, &study, &plan, &mut progress))
}

/// Creates the study on a server (embedded if need be) and follows it to the end.
async fn remote(global: &Global, args: &RunArgs, study: &Study, plan: &Plan, progress: &mut Progress) -> Result<()> {
    let connection = connect_or_embed(global, args.data_dir.clone(), args.threads, progress).await?;
    let client = &connection.client;
    let record = client.create(study, &CreateOptions::default()).await?;
    progress.note(&format!("study {} created on {}: {}", record.id, client.address(), crate::record::work(&record)));
    let mut sink = RunSink::create(&args.out, plan, false)?;
    let followed = tokio::select! {
        followed = follow(client, &record.id, progress, &mut sink) => followed,
        _ = tokio::signal::ctrl_c() => {
            client.cancel(&record.id).await?;
            Err(Error::Cancelled(format!("interrupted: study {} cancelled", record.id)))
        }
    };
    let finished = followed.and_then(|summary| sink.finish(&summary, !args.no_figures, progress));
    if let Some(embedded) = connection.embedded {
        embedded.stop().await;
    }
    finished
}

impl Follower for RunSink {
    fn window(&mut self, progress: &mut Progress, window: &Window) -> Result<()> {
        progress.window(window);
        self.out.write(window)
    }
}

/// Where the windows of a run go.
pub struct RunSink {
    out: OutputDir,
}

impl RunSink {
    pub fn create(dir: &Path, plan: &Plan, trace: bool) -> Result<RunSink> {
        Ok(RunSink { out: OutputDir::create(dir, plan, trace)? })
    }

    pub fn window(&mut self, window: &Window) -> Result<()> {
        self.out.write(window)
    }

    /// Writes `summary.json` and the figures, and tells the user what came
    /// out, the samples each series lost last; fails when a series lost
    /// every sample (the files are written first).
    pub fn finish(self, summary: &RunSummary, draw: bool, progress: &Progress) -> Result<()> {
        progress.finish();
        let dir = self.out.dir().to_path_buf();
        self.out.finish(summary)?;
        let mut files: Vec<String> = vec!["stats.csv".into(), "summary.json".into()];
        for optional in ["schedule.csv", "paths.csv"] {
            if dir.join(optional).exists() {
                files.push(optional.into());
            }
        }
        if draw {
            let figures = figures::write_all(&Results::from_dir(&dir)?, &dir)?;
            files.extend(figures.iter().filter_map(|f| f.file_name()).map(|f| f.to_string_lossy().into_owned()));
        }
        for s in summary.series.iter().filter(|s| s.precision.is_some()) {
            let p = s.precision.as_ref().expect("filtered");
            progress.note(&format!("{:>13}: {}", s.series.name(), crate::progress::precision_line(p)));
        }
        for s in &summary.series {
            let final_e_x = match (s.final_e_x_mean, s.final_e_x_std) {
                (Some(m), Some(sd)) => format!("{m:.3e} ± {sd:.2e} m"),
                _ => "no sample left".into(),
            };
            progress.note(&format!(
                "{:>13}: final e_x {final_e_x}, integral of mean e_x {}, {}",
                s.series.name(),
                losses::figure(s.e_x_mean_integral, |v| format!("{v:.4e} m s")),
                losses::lost(s)
            ));
        }
        progress.note(&format!("{} sample-steps in {:.2} s", summary.sample_steps, summary.wall_seconds));
        progress.note(&format!("wrote {}: {}", dir.display(), files.join(", ")));
        losses::report(summary)
    }
}
