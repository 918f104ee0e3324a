//! An output directory filled window by window.
//!
//! The local run and the server run hand the same windows to the same
//! writer, which is what makes their `stats.csv` byte-identical. Rows are
//! written as each window arrives, so a long study leaves a usable partial
//! file behind if it is stopped.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use rmuq::report::{self, STATS_HEADER};
use rmuq::{Plan, RunSummary, Window};

use crate::error::{Error, Result};

pub const STATS: &str = "stats.csv";
pub const SCHEDULE: &str = "schedule.csv";
pub const SUMMARY: &str = "summary.json";
pub const PATHS: &str = "paths.csv";

/// Whether a plan produces `schedule.csv`: a random-matrix series with at
/// least one calibrated dispersion.
pub fn calibrates(plan: &Plan) -> bool {
    plan.model.runs_random_matrix() && plan.random_matrix.needs_calibration()
}

struct CsvFile {
    path: PathBuf,
    out: BufWriter<File>,
}

impl CsvFile {
    fn create(dir: &Path, name: &str, header: &str) -> Result<CsvFile> {
        let path = dir.join(name);
        let file = File::create(&path).map_err(|e| Error::io(&path, "create", e))?;
        let mut csv = CsvFile { path, out: BufWriter::new(file) };
        csv.write(|out| writeln!(out, "{header}"))?;
        Ok(csv)
    }

    fn write(&mut self, f: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>) -> Result<()> {
        f(&mut self.out).map_err(|e| Error::io(&self.path, "write", e))
    }

    fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| Error::io(&self.path, "write", e))
    }
}

/// The files of one study run in one directory.
pub struct OutputDir {
    dir: PathBuf,
    /// The plan's metric names, in the order of every window's summaries.
    metrics: Vec<String>,
    stats: CsvFile,
    schedule: Option<CsvFile>,
    paths: Option<CsvFile>,
}

impl OutputDir {
    /// Creates `dir` (and its parents) and the CSV files `plan` will fill.
    pub fn create(dir: &Path, plan: &Plan, trace: bool) -> Result<OutputDir> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create the directory", e))?;
        // A schedule or paths file from an earlier run in the same directory would be mistaken for this one's.
        for (name, wanted) in [(SCHEDULE, calibrates(plan)), (PATHS, trace)] {
            let path = dir.join(name);
            if !wanted && path.exists() {
                std::fs::remove_file(&path).map_err(|e| Error::io(&path, "remove", e))?;
            }
        }
        Ok(OutputDir {
            dir: dir.to_path_buf(),
            metrics: plan.metrics.clone(),
            stats: CsvFile::create(dir, STATS, STATS_HEADER)?,
            schedule: calibrates(plan)
                .then(|| CsvFile::create(dir, SCHEDULE, report::schedule_header(plan.random_matrix.sigma_g.is_some())))
                .transpose()?,
            paths: trace.then(|| CsvFile::create(dir, PATHS, &report::trace_header(&plan.metrics))).transpose()?,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Appends one window's rows and flushes them.
    pub fn write(&mut self, window: &Window) -> Result<()> {
        self.stats.write(|out| report::write_stats(out, &self.metrics, window))?;
        self.stats.flush()?;
        if let Some(schedule) = &mut self.schedule {
            schedule.write(|out| report::write_schedule(out, window))?;
            schedule.flush()?;
        }
        if let Some(paths) = &mut self.paths {
            paths.write(|out| report::write_traces(out, self.metrics.len(), &window.traces))?;
            paths.flush()?;
        }
        Ok(())
    }

    /// Writes `summary.json`.
    pub fn finish(self, summary: &RunSummary) -> Result<()> {
        let path = self.dir.join(SUMMARY);
        let mut text = report::summary_json(summary);
        text.push('\n');
        std::fs::write(&path, text).map_err(|e| Error::io(&path, "write", e))
    }
}
