//! The statistics rmuq reports of a metric at a step, by name: the one list
//! that `stats.csv`, an objective, a precision target and the figures read.

use serde::Serialize;

use crate::stats::Summary;

/// A statistic of a metric at one step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    Mean,
    Std,
    Min,
    Max,
    P05,
    P50,
    P95,
}

impl Statistic {
    /// Every statistic, in the order of `stats.csv`'s columns.
    pub const ALL: [Statistic; 7] = [
        Statistic::Mean,
        Statistic::Std,
        Statistic::Min,
        Statistic::Max,
        Statistic::P05,
        Statistic::P50,
        Statistic::P95,
    ];

    /// The statistics a precision target may ask for: those with a
    /// confidence interval (an extreme of the samples has none).
    pub const PRECISE: [Statistic; 5] =
        [Statistic::Mean, Statistic::Std, Statistic::P05, Statistic::P50, Statistic::P95];

    pub fn name(self) -> &'static str {
        match self {
            Statistic::Mean => "mean",
            Statistic::Std => "std",
            Statistic::Min => "min",
            Statistic::Max => "max",
            Statistic::P05 => "p05",
            Statistic::P50 => "p50",
            Statistic::P95 => "p95",
        }
    }

    pub fn from_name(name: &str) -> Option<Statistic> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// This statistic of `summary`.
    pub fn of(self, summary: &Summary) -> f64 {
        match self {
            Statistic::Mean => summary.mean,
            Statistic::Std => summary.std,
            Statistic::Min => summary.min,
            Statistic::Max => summary.max,
            Statistic::P05 => summary.p05,
            Statistic::P50 => summary.p50,
            Statistic::P95 => summary.p95,
        }
    }

    /// The probability of a quantile; `None` for the moments and extremes.
    pub fn probability(self) -> Option<f64> {
        match self {
            Statistic::P05 => Some(0.05),
            Statistic::P50 => Some(0.50),
            Statistic::P95 => Some(0.95),
            Statistic::Mean | Statistic::Std | Statistic::Min | Statistic::Max => None,
        }
    }
}
