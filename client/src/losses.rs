//! Lost samples, reported loudly.
//!
//! A sample that diverges is left out of the statistics (docs/model.md,
//! "Lost samples"), so a study that lost some still ends with numbers that
//! look like any other's. What makes a loss visible is here, in one place
//! for `run`, `watch`, `status` and `evaluate`: how a series' loss reads,
//! the warning line each lossy series gets, why a design's objective is
//! `inf`, and the rule that a series that lost every sample fails the
//! command (after its files are written) instead of ending as a success with
//! nothing to show.

use rmuq::RunSummary;
use rmuq::summary::SeriesSummary;

use crate::error::{Error, Result};

/// `0 lost`, or `3 of 20 lost from step 17`.
pub fn lost(s: &SeriesSummary) -> String {
    match s.first_lost_step {
        Some(step) if s.lost > 0 => format!("{} of {} lost from step {step}", s.lost, s.samples),
        _ => format!("{} lost", s.lost),
    }
}

/// Why a sample is lost (docs/model.md, "Lost samples"): the summary keeps
/// how many and from which step, and these are the only ways it happens.
/// The Python package's `rmuq.local.LOST_CAUSE` says the same.
pub const CAUSE: &str = "a sample is lost when it diverges (its state or a metric is not finite, a rate passes \
     task.max_rate, a URDF joint passes its limit far) or its step cannot be solved (loops that do not close, a \
     singular matrix); at the edge of the explicit step's stability, task.integrator = \"linear_implicit_euler\" \
     or smaller gains hold it";

/// One line per series of `summary` that lost samples, for a design whose
/// objective is therefore `inf`: which series, how many from which step, and why.
pub fn infinite(summary: &RunSummary) -> Vec<String> {
    let lossy = summary.series.iter().filter(|s| s.lost > 0);
    lossy
        .map(|s| {
            format!(
                "{}: objective inf: {}: {CAUSE}; an objective over the samples left would reward losing them",
                s.series.name(),
                lost(s)
            )
        })
        .collect()
}

/// A summary figure, or `n/a` where the summary has none (an integral of a
/// series that lost samples is never reported as a number).
pub fn figure(value: Option<f64>, show: impl Fn(f64) -> String) -> String {
    value.map_or_else(|| "n/a".into(), show)
}

/// Whether every sample of `s` was lost.
fn all_lost(s: &SeriesSummary) -> bool {
    s.samples > 0 && s.lost >= s.samples
}

/// One `warning: ...` line per series that lost some, not all, of its
/// samples (those that lost every sample are the error of [`check`]).
pub fn warnings(summary: &RunSummary) -> Vec<String> {
    let lossy = summary.series.iter().filter(|s| s.lost > 0 && !all_lost(s));
    lossy
        .map(|s| {
            format!(
                "warning: {}: {}; its statistics are over the samples still running, its integrals are not reported",
                s.series.name(),
                lost(s)
            )
        })
        .collect()
}

/// Fails when a series lost every sample, naming each such series.
pub fn check(summary: &RunSummary) -> Result<()> {
    let gone: Vec<String> =
        summary.series.iter().filter(|s| all_lost(s)).map(|s| format!("{} ({})", s.series.name(), lost(s))).collect();
    if gone.is_empty() {
        return Ok(());
    }
    Err(Error::Failure(format!(
        "every sample of {} was lost: no statistics are left at the end (the files are written)",
        gone.join(", ")
    )))
}

/// Prints the warnings on stderr (even with `--quiet`: a loss is a result,
/// not progress), then applies [`check`].
pub fn report(summary: &RunSummary) -> Result<()> {
    for line in warnings(summary) {
        eprintln!("{line}");
    }
    check(summary)
}
