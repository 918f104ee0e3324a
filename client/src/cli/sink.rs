//! The sink of a run's files: the output directory that `run` and `watch
//! --out` fill window by window, and the lines that tell what came out.
//!
//! It sits below both commands (`run` follows a server's study with
//! `watch`'s follower, and `watch --out` writes what `run` writes), so
//! that neither imports the other's internals.

use std::path::Path;

use rmuq::{Plan, RunSummary, Window};

use crate::error::Result;
use crate::figures;
use crate::losses;
use crate::output::OutputDir;
use crate::progress::Progress;
use crate::results::Results;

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
    /// out on stdout (the lines docs/cli.md lists), the samples each series
    /// lost last on stderr; fails when a series lost every sample (the
    /// files are written first).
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
        if let Some(p) = summary.series.iter().find_map(|s| s.precision.as_ref()) {
            progress.result(&format!("{:>13}: {}", "precision", p.level_spent()));
        }
        for s in summary.series.iter().filter(|s| s.precision.is_some()) {
            let p = s.precision.as_ref().expect("filtered");
            progress.result(&format!("{:>13}: {}", s.series.name(), crate::progress::precision_line(p)));
        }
        for s in &summary.series {
            let final_e_x = match (s.final_e_x_mean, s.final_e_x_std) {
                (Some(m), Some(sd)) => format!("{m:.3e} ± {sd:.2e} m"),
                _ => "no sample left".into(),
            };
            progress.result(&format!(
                "{:>13}: final e_x {final_e_x}, integral of mean e_x {}, {}",
                s.series.name(),
                losses::figure(s.e_x_mean_integral, |v| format!("{v:.4e} m s")),
                losses::lost(s)
            ));
        }
        progress.result(&format!("{} sample-steps in {:.2} s", summary.sample_steps, summary.wall_seconds));
        progress.result(&format!("wrote {}: {}", dir.display(), files.join(", ")));
        losses::report(summary)
    }
}
