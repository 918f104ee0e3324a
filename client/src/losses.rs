//! Lost samples, reported loudly.
//!
//! A sample that diverges is left out of the statistics (docs/model.md,
//! "Lost samples"), so a study that lost some still ends with numbers that
//! look like any other's. What makes a loss visible is here, in one place
//! for `run`, `watch` and `status`: how a series' loss reads, the warning
//! line each lossy series gets, and the rule that a series that lost every
//! sample fails the command (after its files are written) instead of ending
//! as a success with nothing to show.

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
