//! Statistics on the wire: windows, their steps and series, dispersions,
//! and the windows of a part of a split study.

use rmuq::engine::{Part, PartStep, PartWindow, SeriesRecord};
use rmuq::stats::{SeriesStep, SigmaStep, StepStats, StepSummary, Summary};
use rmuq::{Series, Window};

use super::ConvertError;
use crate::v1;

impl From<Series> for v1::Series {
    fn from(s: Series) -> v1::Series {
        match s {
            Series::Nominal => v1::Series::Nominal,
            Series::Parametric => v1::Series::Parametric,
            Series::RandomMatrix => v1::Series::RandomMatrix,
        }
    }
}

pub(super) fn series_from_pb(field: &str, value: i32) -> Result<Series, ConvertError> {
    match v1::Series::try_from(value) {
        Ok(v1::Series::Nominal) => Ok(Series::Nominal),
        Ok(v1::Series::Parametric) => Ok(Series::Parametric),
        Ok(v1::Series::RandomMatrix) => Ok(Series::RandomMatrix),
        _ => Err(ConvertError::new(field, format!("unknown series {value}"))),
    }
}

impl From<&Window> for v1::Window {
    fn from(w: &Window) -> v1::Window {
        v1::Window { total_steps: w.total_steps, steps: w.steps.iter().map(step_to_pb).collect() }
    }
}

impl TryFrom<v1::Window> for Window {
    type Error = ConvertError;

    fn try_from(w: v1::Window) -> Result<Window, ConvertError> {
        let steps = each("window.steps", w.steps, step_from_pb)?;
        same_metric_count(&steps)?;
        Ok(Window { total_steps: w.total_steps, steps, traces: Vec::new() })
    }
}

/// Every summary of a window covers the same metrics (the study's), so a
/// summary with a different count is damaged; it is named by its field.
pub(super) fn same_metric_count(steps: &[StepStats]) -> Result<(), ConvertError> {
    let mut want = None;
    for (i, step) in steps.iter().enumerate() {
        for (j, series) in step.series.iter().enumerate() {
            let Some(stats) = &series.stats else { continue };
            let count = *want.get_or_insert(stats.metrics.len());
            if stats.metrics.len() != count {
                return Err(ConvertError::new(
                    format!("window.steps[{i}].series[{j}].stats.metrics"),
                    format!("expected {count} metrics, as in the rest of the window, got {}", stats.metrics.len()),
                ));
            }
        }
    }
    Ok(())
}

/// Converts every element of a repeated field; a refused one is named by its index.
pub(super) fn each<T, U>(
    field: &str,
    items: Vec<T>,
    convert: impl Fn(&str, T) -> Result<U, ConvertError>,
) -> Result<Vec<U>, ConvertError> {
    items.into_iter().enumerate().map(|(i, x)| convert(&format!("{field}[{i}]"), x)).collect()
}

pub(super) fn step_to_pb(s: &StepStats) -> v1::StepStats {
    v1::StepStats {
        step: s.step,
        t: s.t,
        series: s.series.iter().map(series_step_to_pb).collect(),
        sigma: s.sigma.as_ref().map(v1::SigmaStep::from),
    }
}

pub(super) fn step_from_pb(field: &str, s: v1::StepStats) -> Result<StepStats, ConvertError> {
    let series = each(&format!("{field}.series"), s.series, series_step_from_pb)?;
    Ok(StepStats { step: s.step, t: s.t, series, sigma: s.sigma.map(SigmaStep::from) })
}

impl From<&SigmaStep> for v1::SigmaStep {
    fn from(g: &SigmaStep) -> v1::SigmaStep {
        v1::SigmaStep {
            sigma_m: g.sigma_m,
            sigma_c: g.sigma_c,
            sigma_e: g.sigma_e,
            sigma_g: g.sigma_g,
            clamped: g.clamped,
        }
    }
}

impl From<v1::SigmaStep> for SigmaStep {
    fn from(g: v1::SigmaStep) -> SigmaStep {
        SigmaStep { sigma_m: g.sigma_m, sigma_c: g.sigma_c, sigma_e: g.sigma_e, sigma_g: g.sigma_g, clamped: g.clamped }
    }
}

impl From<&PartWindow> for v1::PartWindow {
    fn from(w: &PartWindow) -> v1::PartWindow {
        let record = |r: &SeriesRecord| v1::SeriesRecord {
            series: v1::Series::from(r.series) as i32,
            samples: r.samples,
            running: r.running,
            redraws: r.redraws,
            columns: r.columns.iter().map(|c| v1::DoubleList { values: c.clone() }).collect(),
        };
        let steps = w.steps.iter().map(|s| v1::PartStep {
            step: s.step,
            records: s.records.iter().map(record).collect(),
            sigma: s.sigma.as_ref().map(v1::SigmaStep::from),
        });
        v1::PartWindow { steps: steps.collect() }
    }
}

/// The window of `part` that `pb` holds (its traces are not kept: servers
/// trace nothing).
pub fn part_window_from_pb(pb: v1::PartWindow, part: Part) -> Result<PartWindow, ConvertError> {
    let record = |field: &str, r: v1::SeriesRecord| -> Result<SeriesRecord, ConvertError> {
        Ok(SeriesRecord {
            series: series_from_pb(&format!("{field}.series"), r.series)?,
            samples: r.samples,
            running: r.running,
            redraws: r.redraws,
            columns: r.columns.into_iter().map(|c| c.values).collect(),
        })
    };
    let step = |field: &str, s: v1::PartStep| -> Result<PartStep, ConvertError> {
        Ok(PartStep {
            step: s.step,
            records: each(&format!("{field}.records"), s.records, record)?,
            sigma: s.sigma.map(SigmaStep::from),
        })
    };
    Ok(PartWindow { part, steps: each("steps", pb.steps, step)?, traces: Vec::new() })
}

pub(super) fn series_step_to_pb(s: &SeriesStep) -> v1::SeriesStep {
    v1::SeriesStep {
        series: v1::Series::from(s.series) as i32,
        n: s.n,
        lost: s.lost,
        redraws: s.redraws,
        stats: s.stats.as_ref().map(|st| v1::StepSummary {
            metrics: st.metrics.iter().map(metric_to_pb).collect(),
            cond_mean: st.cond_mean,
            cond_max: st.cond_max,
        }),
    }
}

pub(super) fn series_step_from_pb(field: &str, s: v1::SeriesStep) -> Result<SeriesStep, ConvertError> {
    let stats = match s.stats {
        None => None,
        Some(st) => {
            // As many as the study's mechanism reports (`StudyRecord.metrics` names them).
            let metrics: Vec<Summary> = st.metrics.iter().map(metric_from_pb).collect();
            if metrics.is_empty() {
                return Err(ConvertError::new(
                    format!("{field}.stats.metrics"),
                    "expected one summary per metric of the study's mechanism, got none",
                ));
            }
            Some(StepSummary { metrics, cond_mean: st.cond_mean, cond_max: st.cond_max })
        }
    };
    Ok(SeriesStep {
        series: series_from_pb(&format!("{field}.series"), s.series)?,
        n: s.n,
        lost: s.lost,
        redraws: s.redraws,
        stats,
    })
}

pub(super) fn metric_to_pb(m: &Summary) -> v1::MetricSummary {
    v1::MetricSummary { mean: m.mean, std: m.std, min: m.min, max: m.max, p05: m.p05, p50: m.p50, p95: m.p95 }
}

pub(super) fn metric_from_pb(m: &v1::MetricSummary) -> Summary {
    Summary { mean: m.mean, std: m.std, min: m.min, max: m.max, p05: m.p05, p50: m.p50, p95: m.p95 }
}
