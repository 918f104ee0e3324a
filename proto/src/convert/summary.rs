//! The end-of-study summary on the wire, with what a precision check found
//! for each series.

use rmuq::precision::SeriesPrecision;
use rmuq::summary::{MetricFigures, SeriesSummary};
use rmuq::{RunSummary, Series, Statistic, Study};

use super::ConvertError;
use super::window::{each, metric_from_pb, metric_to_pb, series_from_pb};
use crate::v1;

impl From<&RunSummary> for v1::Summary {
    fn from(s: &RunSummary) -> v1::Summary {
        v1::Summary {
            study: Some(v1::Study::from(&s.study)),
            seed: s.seed,
            steps: s.steps,
            series: s.series.iter().map(series_summary_to_pb).collect(),
            clamped: s.clamped,
            sample_steps: s.sample_steps,
            wall_seconds: s.wall_seconds,
            sample_steps_per_second: s.sample_steps_per_second,
        }
    }
}

impl TryFrom<v1::Summary> for RunSummary {
    type Error = ConvertError;

    fn try_from(s: v1::Summary) -> Result<RunSummary, ConvertError> {
        let series = each("summary.series", s.series, series_summary_from_pb)?;
        Ok(RunSummary {
            study: s.study.map(Study::from).unwrap_or_default(),
            seed: s.seed,
            steps: s.steps,
            series,
            clamped: s.clamped,
            sample_steps: s.sample_steps,
            wall_seconds: s.wall_seconds,
            sample_steps_per_second: s.sample_steps_per_second,
        })
    }
}

pub(super) fn series_summary_to_pb(s: &SeriesSummary) -> v1::SeriesSummary {
    v1::SeriesSummary {
        series: v1::Series::from(s.series) as i32,
        samples: s.samples,
        final_e_x_mean: s.final_e_x_mean,
        final_e_x_std: s.final_e_x_std,
        final_e_phi_mean: s.final_e_phi_mean,
        final_e_phi_std: s.final_e_phi_std,
        final_e_q_mean: s.final_e_q_mean,
        final_e_q_std: s.final_e_q_std,
        e_x_mean_integral: s.e_x_mean_integral,
        e_x_std_integral: s.e_x_std_integral,
        lost: s.lost,
        redraws: s.redraws,
        first_lost_step: s.first_lost_step,
        precision: s.precision.as_ref().map(|p| series_precision_to_pb(s.series, p)),
        metrics: s.metrics.iter().map(metric_figures_to_pb).collect(),
        influence: s.influence.as_ref().map(|i| v1::SampleInfluence { mean: i.mean.clone(), std: i.std.clone() }),
    }
}

pub(super) fn metric_figures_to_pb(m: &MetricFigures) -> v1::MetricFigures {
    v1::MetricFigures {
        name: m.name.clone(),
        last: m.last.as_ref().map(metric_to_pb),
        integral: m.integral.as_ref().map(metric_to_pb),
    }
}

pub(super) fn metric_figures_from_pb(m: v1::MetricFigures) -> MetricFigures {
    MetricFigures {
        name: m.name,
        last: m.last.as_ref().map(metric_from_pb),
        integral: m.integral.as_ref().map(metric_from_pb),
    }
}

/// What a check found for `series`, on the wire.
pub fn series_precision_to_pb(series: Series, p: &SeriesPrecision) -> v1::SeriesPrecision {
    v1::SeriesPrecision {
        series: v1::Series::from(series) as i32,
        samples: p.samples,
        reached: p.reached,
        budget_stopped: p.budget_stopped,
        check: p.check,
        checks: p.checks,
        level: p.level,
        worst_step: p.worst_step,
        worst_t: p.worst_t,
        metric: p.metric.clone(),
        statistic: p.statistic.name().into(),
        estimate: p.estimate,
        half_width: p.half_width,
        target: p.target,
    }
}

/// What a check found, and for which series; the statistic must be one rmuq knows.
pub fn series_precision_from_pb(
    field: &str,
    p: v1::SeriesPrecision,
) -> Result<(Series, SeriesPrecision), ConvertError> {
    let statistic = Statistic::PRECISE.into_iter().find(|s| s.name() == p.statistic).ok_or_else(|| {
        ConvertError::new(format!("{field}.statistic"), format!("unknown statistic {:?}", p.statistic))
    })?;
    let series = series_from_pb(&format!("{field}.series"), p.series)?;
    Ok((
        series,
        SeriesPrecision {
            samples: p.samples,
            reached: p.reached,
            budget_stopped: p.budget_stopped,
            check: p.check,
            checks: p.checks,
            level: p.level,
            worst_step: p.worst_step,
            worst_t: p.worst_t,
            metric: p.metric,
            statistic,
            estimate: p.estimate,
            half_width: p.half_width,
            target: p.target,
        },
    ))
}

/// A check point on the wire.
pub fn precision_check_to_pb(check: &[(Series, SeriesPrecision)]) -> v1::PrecisionCheck {
    v1::PrecisionCheck { series: check.iter().map(|(s, p)| series_precision_to_pb(*s, p)).collect() }
}

/// A check point from the wire.
pub fn precision_check_from_pb(check: v1::PrecisionCheck) -> Result<Vec<(Series, SeriesPrecision)>, ConvertError> {
    check
        .series
        .into_iter()
        .enumerate()
        .map(|(i, p)| series_precision_from_pb(&format!("precision_check.series[{i}]"), p))
        .collect()
}

pub(super) fn series_summary_from_pb(field: &str, s: v1::SeriesSummary) -> Result<SeriesSummary, ConvertError> {
    Ok(SeriesSummary {
        series: series_from_pb(&format!("{field}.series"), s.series)?,
        samples: s.samples,
        final_e_x_mean: s.final_e_x_mean,
        final_e_x_std: s.final_e_x_std,
        final_e_phi_mean: s.final_e_phi_mean,
        final_e_phi_std: s.final_e_phi_std,
        final_e_q_mean: s.final_e_q_mean,
        final_e_q_std: s.final_e_q_std,
        e_x_mean_integral: s.e_x_mean_integral,
        e_x_std_integral: s.e_x_std_integral,
        lost: s.lost,
        redraws: s.redraws,
        first_lost_step: s.first_lost_step,
        metrics: s.metrics.into_iter().map(metric_figures_from_pb).collect(),
        precision: match s.precision {
            Some(p) => Some(series_precision_from_pb(&format!("{field}.precision"), p)?.1),
            None => None,
        },
        influence: match s.influence {
            Some(i) if i.mean.len() != i.std.len() => {
                return Err(ConvertError::new(
                    format!("{field}.influence"),
                    format!("has {} means and {} stds; one of each per sample", i.mean.len(), i.std.len()),
                ));
            }
            Some(i) => Some(rmuq::precision::Influence { mean: i.mean, std: i.std }),
            None => None,
        },
    })
}
