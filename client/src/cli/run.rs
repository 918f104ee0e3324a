//! `rmuq run`: a study to the end, into an output directory.

use std::path::Path;

use rmuq::{Plan, RunSummary, Window};

use super::{Global, RunArgs};
use crate::error::Result;
use crate::figures;
use crate::local;
use crate::output::OutputDir;
use crate::progress::{Mode, Progress};
use crate::results::Results;
use crate::study_file;

pub fn run(global: &Global, args: &RunArgs) -> Result<()> {
    let (_study, plan) = study_file::load(&args.study)?;
    let mut sink = RunSink::create(&args.out, &plan, args.trace > 0, Mode::detect(global.quiet))?;
    let summary = local::run(&plan, args.threads, args.trace, &mut |w| sink.window(w))?;
    sink.finish(&summary, !args.no_figures)
}

/// Where the windows of a run go: the output files and the progress display.
pub struct RunSink {
    out: OutputDir,
    pub progress: Progress,
}

impl RunSink {
    pub fn create(dir: &Path, plan: &Plan, trace: bool, mode: Mode) -> Result<RunSink> {
        Ok(RunSink { out: OutputDir::create(dir, plan, trace)?, progress: Progress::new(mode) })
    }

    pub fn window(&mut self, window: &Window) -> Result<()> {
        self.out.write(window)?;
        self.progress.window(window);
        Ok(())
    }

    /// Writes `summary.json` and the figures, and tells the user what came out.
    pub fn finish(self, summary: &RunSummary, draw: bool) -> Result<()> {
        self.progress.finish();
        let dir = self.out.dir().to_path_buf();
        self.out.finish(summary)?;
        let mut files = vec!["stats.csv", "summary.json"].into_iter().map(|f| dir.join(f)).collect::<Vec<_>>();
        for optional in ["schedule.csv", "paths.csv"] {
            if dir.join(optional).exists() {
                files.push(dir.join(optional));
            }
        }
        if draw {
            files.extend(figures::write_all(&Results::from_dir(&dir)?, &dir)?);
        }
        for s in &summary.series {
            let final_e_x = match (s.final_e_x_mean, s.final_e_x_std) {
                (Some(m), Some(sd)) => format!("{m:.3e} ± {sd:.2e} m"),
                _ => "no sample left".into(),
            };
            self.progress.note(&format!(
                "{:>13}: final e_x {final_e_x}, integral of mean e_x {:.4e} m s, {} lost",
                s.series.name(),
                s.e_x_mean_integral,
                s.lost
            ));
        }
        self.progress.note(&format!(
            "{} sample-steps in {:.2} s; wrote {}",
            summary.sample_steps,
            summary.wall_seconds,
            files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", ")
        ));
        Ok(())
    }
}
