//! The reduction of recorded values into a step's statistics, shared by a
//! whole run and by the merge of a study's parts, so that the two cannot
//! differ in a single bit: both hand the same values, in the same sample
//! order, to the same functions.

use crate::stats::{Extent, Series, SeriesStep, StepSummary, Summary};

/// The statistics of one recorded value at one step: a metric's full
/// summary, or the mean and range of the condition number.
#[derive(Clone, Copy)]
pub(super) enum Column {
    Metric(Option<Summary>),
    Diagnostic(Option<Extent>),
}

impl Column {
    /// Reduces the running samples' values of one recorded value, in sample
    /// order (reordered in place): a metric in full, the diagnostic to its
    /// mean and range.
    pub(super) fn of(values: &mut [f64], metric: bool) -> Column {
        if metric { Column::Metric(Summary::of(values)) } else { Column::Diagnostic(Extent::of(values)) }
    }
}

/// A series' statistics at one step from its column summaries (the
/// metrics, then cond(E~)): `samples` held, `running` of them, `redraws`
/// made at the step.
pub(super) fn series_step(series: Series, samples: u64, running: u64, redraws: u64, columns: &[Column]) -> SeriesStep {
    let (metrics, diagnostic) = columns.split_at(columns.len() - 1);
    let summaries = metrics.iter().map(|c| match c {
        Column::Metric(summary) => *summary,
        Column::Diagnostic(_) => unreachable!("metrics come first"),
    });
    let stats = summaries.collect::<Option<Vec<Summary>>>().map(|m| {
        let [Column::Diagnostic(Some(cond))] = diagnostic else { unreachable!("cond is present whenever metrics are") };
        StepSummary { metrics: m, cond_mean: cond.mean, cond_max: cond.max }
    });
    SeriesStep { series, n: running, lost: samples - running, redraws, stats }
}
