//! The files a study leaves behind: `stats.csv`, `schedule.csv`, `summary.json`.
//!
//! Writers take any `io::Write`, so the CLI's local run, its server run and
//! the server's export all produce the same bytes from the same windows.
//! Numbers are written in Rust's shortest round-trip form; an empty field
//! means "no sample running".

use std::io::{self, Write};

use crate::stats::{Summary, TracePoint, Window};
use crate::summary::RunSummary;

pub const STATS_HEADER: &str = "series,step,t,metric,mean,std,min,max,p05,p50,p95,n";
pub const SCHEDULE_HEADER: &str = "step,t,sigma_m,sigma_c,sigma_e,clamped";
/// `schedule.csv`'s header for a mechanism with gravity (a URDF robot).
pub const SCHEDULE_HEADER_GRAVITY: &str = "step,t,sigma_m,sigma_c,sigma_e,sigma_g,clamped";

/// `schedule.csv`'s header: `sigma_g` only where the mechanism has gravity,
/// so that the built-ins' files keep their columns.
pub fn schedule_header(gravity: bool) -> &'static str {
    if gravity { SCHEDULE_HEADER_GRAVITY } else { SCHEDULE_HEADER }
}

/// The header of `paths.csv`: one column per metric of the mechanism.
pub fn trace_header(metrics: &[String]) -> String {
    format!("series,sample,step,{}", metrics.join(","))
}

/// Writes `stats.csv` rows for `window` (step by step, series by series,
/// metric by metric), naming the metrics `metrics` (the plan's, in order).
pub fn write_stats(out: &mut impl Write, metrics: &[String], window: &Window) -> io::Result<()> {
    for step in &window.steps {
        for series in &step.series {
            for (i, metric) in metrics.iter().enumerate() {
                write!(out, "{},{},{},{},", series.series.name(), step.step, step.t, metric)?;
                match series.stats.as_ref().and_then(|s| s.metrics.get(i)) {
                    Some(Summary { mean, std, min, max, p05, p50, p95 }) => {
                        writeln!(out, "{mean},{std},{min},{max},{p05},{p50},{p95},{}", series.n)?
                    }
                    None => writeln!(out, ",,,,,,,{}", series.n)?,
                }
            }
        }
    }
    Ok(())
}

/// Writes `schedule.csv` rows for `window` (nothing if it carries no dispersions).
pub fn write_schedule(out: &mut impl Write, window: &Window) -> io::Result<()> {
    for step in &window.steps {
        if let Some(s) = step.sigma {
            write!(out, "{},{},{},{},{},", step.step, step.t, s.sigma_m, s.sigma_c, s.sigma_e)?;
            if let Some(g) = s.sigma_g {
                write!(out, "{g},")?;
            }
            writeln!(out, "{}", s.clamped)?;
        }
    }
    Ok(())
}

/// Writes `paths.csv` rows of `metrics` metrics each (traced samples;
/// empty fields once a sample is lost).
pub fn write_traces(out: &mut impl Write, metrics: usize, traces: &[TracePoint]) -> io::Result<()> {
    for p in traces {
        write!(out, "{},{},{}", p.series.name(), p.sample, p.step)?;
        match &p.values {
            Some(v) => v.iter().try_for_each(|x| write!(out, ",{x}"))?,
            None => write!(out, "{}", ",".repeat(metrics))?,
        }
        writeln!(out)?;
    }
    Ok(())
}

/// `summary.json`, pretty-printed.
pub fn summary_json(summary: &RunSummary) -> String {
    serde_json::to_string_pretty(summary).expect("a summary always serializes")
}
