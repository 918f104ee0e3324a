//! The one conversion between the core's types and the wire messages.
//!
//! The CLI reads a TOML study, sends it as a message, and the server turns it
//! back into the core's [`rmuq::Study`] before validating it: if the two
//! forms could drift, a study would mean one thing locally and another on the
//! server. So every mapping lives here, each direction next to the other, and
//! the tests check the round trips.
//!
//! Studies convert without loss both ways (a message section that is absent
//! is an empty section; an unset `Numbers` or `Sigma` inside a message is
//! "not given" where the field is optional, and an empty list inside a map,
//! which validation then refuses by name). Statistics convert without loss
//! from the core to the wire; the way back checks the shape (six metrics,
//! known series) and says where it is wrong. Per-sample traces are not part
//! of the API: they stay in the process that asked for them.

use std::collections::BTreeMap;

use rmuq::engine::{Part, PartStep, PartWindow, SeriesRecord};
use rmuq::precision::{SeriesPrecision, Statistic};
use rmuq::stats::{SeriesStep, SigmaStep, StepStats, StepSummary, Summary};
use rmuq::study::{
    CalibrationSpec, MechanismSpec, Names, Numbers, ParametricSpec, PrecisionSpec, RandomMatrixSpec, Sigma, TaskSpec,
    TorqueLimit, UncertaintySpec,
};
use rmuq::summary::{MetricFigures, SeriesSummary};
use rmuq::{Design, FieldError, InvalidStudy, RunSummary, Series, Study, Window};
use tonic_types::{BadRequest, FieldViolation};

use crate::v1;

/// A message that does not have the shape of the core type it stands for.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ConvertError {
    /// Dotted path of the offending field in the message.
    pub field: String,
    pub message: String,
}

impl ConvertError {
    fn new(field: impl Into<String>, message: impl Into<String>) -> ConvertError {
        ConvertError { field: field.into(), message: message.into() }
    }
}

// ---------------------------------------------------------------- studies

impl From<&Study> for v1::Study {
    fn from(s: &Study) -> v1::Study {
        v1::Study {
            name: s.name.clone(),
            samples: s.samples,
            seed: s.seed,
            window_steps: s.window_steps,
            shard_samples: s.shard_samples,
            metrics: s.metrics.clone().map(|names| v1::NameList { names }),
            mechanism: section(&s.mechanism, MechanismSpec::is_empty, mechanism_to_pb),
            task: section(&s.task, TaskSpec::is_empty, task_to_pb),
            uncertainty: section(&s.uncertainty, UncertaintySpec::is_empty, uncertainty_to_pb),
            precision: s.precision.as_ref().map(precision_to_pb),
        }
    }
}

impl From<Study> for v1::Study {
    fn from(s: Study) -> v1::Study {
        v1::Study::from(&s)
    }
}

impl From<v1::Study> for Study {
    fn from(s: v1::Study) -> Study {
        Study {
            name: s.name,
            samples: s.samples,
            seed: s.seed,
            window_steps: s.window_steps,
            shard_samples: s.shard_samples,
            metrics: s.metrics.map(|m| m.names),
            mechanism: s.mechanism.map(mechanism_from_pb).unwrap_or_default(),
            task: s.task.map(task_from_pb).unwrap_or_default(),
            uncertainty: s.uncertainty.map(uncertainty_from_pb).unwrap_or_default(),
            precision: s.precision.map(precision_from_pb),
        }
    }
}

fn precision_to_pb(p: &PrecisionSpec) -> v1::Precision {
    v1::Precision {
        metric: p.metric.as_ref().map(names_to_pb),
        statistic: p.statistic.as_ref().map(names_to_pb),
        absolute: p.absolute,
        relative: p.relative,
        confidence: p.confidence,
        t: p.t.as_ref().map(numbers_to_pb),
        block: p.block,
        max_samples: p.max_samples,
    }
}

fn precision_from_pb(p: v1::Precision) -> PrecisionSpec {
    PrecisionSpec {
        metric: p.metric.and_then(names_from_pb),
        statistic: p.statistic.and_then(names_from_pb),
        absolute: p.absolute,
        relative: p.relative,
        confidence: p.confidence,
        t: p.t.and_then(numbers_from_pb),
        block: p.block,
        max_samples: p.max_samples,
    }
}

fn names_to_pb(n: &Names) -> v1::Names {
    let value = match n {
        Names::One(name) => v1::names::Value::One(name.clone()),
        Names::Many(names) => v1::names::Value::Many(v1::NameList { names: names.clone() }),
    };
    v1::Names { value: Some(value) }
}

/// `None` when nothing is set: not given.
fn names_from_pb(n: v1::Names) -> Option<Names> {
    match n.value? {
        v1::names::Value::One(name) => Some(Names::One(name)),
        v1::names::Value::Many(list) => Some(Names::Many(list.names)),
    }
}

/// A message for a section, absent when nothing in it is set.
fn section<T, P>(value: &T, is_empty: fn(&T) -> bool, convert: fn(&T) -> P) -> Option<P> {
    (!is_empty(value)).then(|| convert(value))
}

fn mechanism_to_pb(m: &MechanismSpec) -> v1::Mechanism {
    v1::Mechanism {
        kind: m.kind.clone(),
        parameters: overrides_to_pb(&m.parameters),
        urdf: m.urdf.clone(),
        urdf_text: m.urdf_text.clone(),
        base_link: m.base_link.clone(),
        tip_link: m.tip_link.clone(),
        gravity: m.gravity.clone().map(list_to_pb),
        gear: m.gear.as_ref().map(numbers_to_pb),
        damping: m.damping.as_ref().map(numbers_to_pb),
        locked: m.locked.clone().into_iter().collect(),
    }
}

fn mechanism_from_pb(m: v1::Mechanism) -> MechanismSpec {
    MechanismSpec {
        kind: m.kind,
        parameters: overrides_from_pb(m.parameters),
        urdf: m.urdf,
        urdf_text: m.urdf_text,
        base_link: m.base_link,
        tip_link: m.tip_link,
        gravity: m.gravity.map(|l| l.values),
        gear: m.gear.and_then(numbers_from_pb),
        damping: m.damping.and_then(numbers_from_pb),
        locked: m.locked.into_iter().collect(),
    }
}

fn task_to_pb(t: &TaskSpec) -> v1::Task {
    v1::Task {
        z0: t.z0.clone().map(list_to_pb),
        z_end: t.z_end.clone().map(list_to_pb),
        t_end: t.t_end,
        dt: t.dt,
        trajectory: t.trajectory.clone(),
        duration: t.duration,
        kp: t.kp.as_ref().map(numbers_to_pb),
        kd: t.kd.as_ref().map(numbers_to_pb),
        controller: t.controller.clone(),
        integrator: t.integrator.clone(),
        max_rate: t.max_rate,
        torque_limit: t.torque_limit.as_ref().map(torque_limit_to_pb),
    }
}

fn torque_limit_to_pb(limit: &TorqueLimit) -> v1::TorqueLimit {
    use v1::torque_limit::Limit;
    v1::TorqueLimit {
        limit: Some(match limit {
            TorqueLimit::Named(name) => Limit::Named(name.clone()),
            TorqueLimit::Values(numbers) => Limit::Values(numbers_to_pb(numbers)),
        }),
    }
}

/// `None` for a message with nothing set, as for [`numbers_from_pb`].
fn torque_limit_from_pb(limit: v1::TorqueLimit) -> Option<TorqueLimit> {
    use v1::torque_limit::Limit;
    match limit.limit? {
        Limit::Named(name) => Some(TorqueLimit::Named(name)),
        Limit::Values(numbers) => numbers_from_pb(numbers).map(TorqueLimit::Values),
    }
}

fn task_from_pb(t: v1::Task) -> TaskSpec {
    TaskSpec {
        z0: t.z0.map(|l| l.values),
        z_end: t.z_end.map(|l| l.values),
        t_end: t.t_end,
        dt: t.dt,
        trajectory: t.trajectory,
        duration: t.duration,
        kp: t.kp.and_then(numbers_from_pb),
        kd: t.kd.and_then(numbers_from_pb),
        controller: t.controller,
        integrator: t.integrator,
        max_rate: t.max_rate,
        torque_limit: t.torque_limit.and_then(torque_limit_from_pb),
    }
}

fn uncertainty_to_pb(u: &UncertaintySpec) -> v1::Uncertainty {
    v1::Uncertainty {
        model: u.model.clone(),
        parametric: section(&u.parametric, ParametricSpec::is_empty, |p| v1::Parametric {
            resample: p.resample.clone(),
            max_redraws: p.max_redraws,
            std: overrides_to_pb(&p.std),
            dispersion: p.dispersion.clone().into_iter().collect(),
        }),
        random_matrix: section(&u.random_matrix, RandomMatrixSpec::is_empty, |r| v1::RandomMatrix {
            ensemble: r.ensemble.clone(),
            resample: r.resample.clone(),
            sigma_m: r.sigma_m.as_ref().map(sigma_to_pb),
            sigma_c: r.sigma_c.as_ref().map(sigma_to_pb),
            sigma_e: r.sigma_e.as_ref().map(sigma_to_pb),
            sigma_g: r.sigma_g.as_ref().map(sigma_to_pb),
        }),
        calibration: section(&u.calibration, CalibrationSpec::is_empty, |c| v1::Calibration {
            samples: c.samples,
            sigma_max: c.sigma_max,
        }),
    }
}

fn uncertainty_from_pb(u: v1::Uncertainty) -> UncertaintySpec {
    UncertaintySpec {
        model: u.model,
        parametric: u
            .parametric
            .map(|p| ParametricSpec {
                resample: p.resample,
                max_redraws: p.max_redraws,
                std: overrides_from_pb(p.std),
                dispersion: p.dispersion.into_iter().collect(),
            })
            .unwrap_or_default(),
        random_matrix: u
            .random_matrix
            .map(|r| RandomMatrixSpec {
                ensemble: r.ensemble,
                resample: r.resample,
                sigma_m: r.sigma_m.and_then(sigma_from_pb),
                sigma_c: r.sigma_c.and_then(sigma_from_pb),
                sigma_e: r.sigma_e.and_then(sigma_from_pb),
                sigma_g: r.sigma_g.and_then(sigma_from_pb),
            })
            .unwrap_or_default(),
        calibration: u
            .calibration
            .map(|c| CalibrationSpec { samples: c.samples, sigma_max: c.sigma_max })
            .unwrap_or_default(),
    }
}

fn list_to_pb(values: Vec<f64>) -> v1::DoubleList {
    v1::DoubleList { values }
}

fn numbers_to_pb(n: &Numbers) -> v1::Numbers {
    let value = match n {
        Numbers::Scalar(x) => v1::numbers::Value::Scalar(*x),
        Numbers::List(v) => v1::numbers::Value::List(list_to_pb(v.clone())),
    };
    v1::Numbers { value: Some(value) }
}

/// `None` when nothing is set (an optional field then counts as not given).
fn numbers_from_pb(n: v1::Numbers) -> Option<Numbers> {
    match n.value? {
        v1::numbers::Value::Scalar(x) => Some(Numbers::Scalar(x)),
        v1::numbers::Value::List(l) => Some(Numbers::List(l.values)),
    }
}

fn overrides_to_pb(map: &BTreeMap<String, Numbers>) -> BTreeMap<String, v1::Numbers> {
    map.iter().map(|(k, v)| (k.clone(), numbers_to_pb(v))).collect()
}

/// A named override with nothing set becomes an empty list, so that
/// validation refuses it by its name instead of silently dropping it.
fn overrides_from_pb(map: BTreeMap<String, v1::Numbers>) -> BTreeMap<String, Numbers> {
    map.into_iter().map(|(k, v)| (k, numbers_from_pb(v).unwrap_or(Numbers::List(Vec::new())))).collect()
}

fn sigma_to_pb(s: &Sigma) -> v1::Sigma {
    use v1::sigma::Schedule;
    let schedule = match s {
        Sigma::Constant(x) => Schedule::Constant(*x),
        Sigma::Table(rows) => Schedule::Table(v1::SigmaTable {
            rows: rows.iter().map(|&[t, sigma]| v1::SigmaPoint { t, sigma }).collect(),
        }),
        Sigma::Calibrated => Schedule::Calibrated(v1::Calibrated {}),
    };
    v1::Sigma { schedule: Some(schedule) }
}

fn sigma_from_pb(s: v1::Sigma) -> Option<Sigma> {
    use v1::sigma::Schedule;
    Some(match s.schedule? {
        Schedule::Constant(x) => Sigma::Constant(x),
        Schedule::Table(table) => Sigma::Table(table.rows.iter().map(|p| [p.t, p.sigma]).collect()),
        Schedule::Calibrated(_) => Sigma::Calibrated,
    })
}

// ------------------------------------------------------------- statistics

impl From<Series> for v1::Series {
    fn from(s: Series) -> v1::Series {
        match s {
            Series::Nominal => v1::Series::Nominal,
            Series::Parametric => v1::Series::Parametric,
            Series::RandomMatrix => v1::Series::RandomMatrix,
        }
    }
}

fn series_from_pb(field: &str, value: i32) -> Result<Series, ConvertError> {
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
fn same_metric_count(steps: &[StepStats]) -> Result<(), ConvertError> {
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
fn each<T, U>(
    field: &str,
    items: Vec<T>,
    convert: impl Fn(&str, T) -> Result<U, ConvertError>,
) -> Result<Vec<U>, ConvertError> {
    items.into_iter().enumerate().map(|(i, x)| convert(&format!("{field}[{i}]"), x)).collect()
}

fn step_to_pb(s: &StepStats) -> v1::StepStats {
    v1::StepStats {
        step: s.step,
        t: s.t,
        series: s.series.iter().map(series_step_to_pb).collect(),
        sigma: s.sigma.as_ref().map(v1::SigmaStep::from),
    }
}

fn step_from_pb(field: &str, s: v1::StepStats) -> Result<StepStats, ConvertError> {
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

fn series_step_to_pb(s: &SeriesStep) -> v1::SeriesStep {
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

fn series_step_from_pb(field: &str, s: v1::SeriesStep) -> Result<SeriesStep, ConvertError> {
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

fn metric_to_pb(m: &Summary) -> v1::MetricSummary {
    v1::MetricSummary { mean: m.mean, std: m.std, min: m.min, max: m.max, p05: m.p05, p50: m.p50, p95: m.p95 }
}

fn metric_from_pb(m: &v1::MetricSummary) -> Summary {
    Summary { mean: m.mean, std: m.std, min: m.min, max: m.max, p05: m.p05, p50: m.p50, p95: m.p95 }
}

// ---------------------------------------------------------------- summary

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

fn series_summary_to_pb(s: &SeriesSummary) -> v1::SeriesSummary {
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

fn metric_figures_to_pb(m: &MetricFigures) -> v1::MetricFigures {
    v1::MetricFigures {
        name: m.name.clone(),
        last: m.last.as_ref().map(metric_to_pb),
        integral: m.integral.as_ref().map(metric_to_pb),
    }
}

fn metric_figures_from_pb(m: v1::MetricFigures) -> MetricFigures {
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
    let statistic = Statistic::ALL.into_iter().find(|s| s.name() == p.statistic).ok_or_else(|| {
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

fn series_summary_from_pb(field: &str, s: v1::SeriesSummary) -> Result<SeriesSummary, ConvertError> {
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

// ---------------------------------------------------------------- designs

/// A design's overrides, each value as its JSON text.
impl From<&Design> for v1::Design {
    fn from(d: &Design) -> v1::Design {
        let overrides =
            d.overrides.iter().map(|(field, value)| v1::Override { field: field.clone(), value: value.to_string() });
        v1::Design { overrides: overrides.collect() }
    }
}

/// The designs of a batch; a value that is not JSON is refused as
/// `designs[k].field` (by the core's [`rmuq::design::parse`]).
pub fn designs_from_pb(designs: Vec<v1::Design>) -> Result<Vec<Design>, InvalidStudy> {
    rmuq::design::parse(designs.into_iter().map(|d| d.overrides.into_iter().map(|o| (o.field, o.value)).collect()))
}

// ----------------------------------------------------------------- errors

/// One field violation per refused field, named as in the study file.
pub fn bad_request(invalid: &InvalidStudy) -> BadRequest {
    BadRequest::new(
        invalid.0.iter().map(|e| FieldViolation::new(e.field.clone(), e.message.clone())).collect::<Vec<_>>(),
    )
}

/// The refused fields a `BadRequest` names (the client's side of [`bad_request`]).
pub fn field_errors(bad: &BadRequest) -> InvalidStudy {
    InvalidStudy(
        bad.field_violations
            .iter()
            .map(|v| FieldError { field: v.field.clone(), message: v.description.clone() })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message;
    use rmuq::Mechanism;

    /// Round trip through the message *and* its wire bytes.
    fn wire_study(s: &Study) -> Study {
        let bytes = v1::Study::from(s).encode_to_vec();
        Study::from(v1::Study::decode(bytes.as_slice()).unwrap())
    }

    fn wire_window(w: &Window) -> Window {
        let bytes = v1::Window::from(w).encode_to_vec();
        Window::try_from(v1::Window::decode(bytes.as_slice()).unwrap()).unwrap()
    }

    fn examples() -> Vec<Study> {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples");
        let mut studies: Vec<Study> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| {
                let mut study = Study::from_toml(&std::fs::read_to_string(&p).unwrap()).unwrap();
                // As the study file readers do: the robot file, relative to the study.
                if let Some(urdf) = &study.mechanism.urdf {
                    let file = p.parent().unwrap().join(urdf);
                    study.mechanism.urdf_text = Some(std::fs::read_to_string(file).unwrap());
                }
                study
            })
            .collect();
        assert!(studies.len() >= 4, "the example studies are found");
        studies.sort_by(|a, b| a.name.cmp(&b.name));
        studies
    }

    #[test]
    fn equal_studies_encode_to_equal_bytes() {
        for s in examples() {
            let full = rmuq::validate(&s, &rmuq::Limits::default()).unwrap().study();
            let a = v1::Study::from(&full).encode_to_vec();
            let b = v1::Study::from(&wire_study(&full)).encode_to_vec();
            assert_eq!(a, b);
        }
    }

    #[test]
    fn empty_study_round_trips_and_sends_no_sections() {
        let pb = v1::Study::from(&Study::default());
        assert_eq!(pb, v1::Study::default());
        assert_eq!(wire_study(&Study::default()), Study::default());
    }

    #[test]
    fn example_studies_round_trip() {
        for s in examples() {
            assert_eq!(wire_study(&s), s, "{:?}", s.name);
        }
    }

    #[test]
    fn filled_in_studies_round_trip() {
        for s in examples() {
            let full = rmuq::validate(&s, &rmuq::Limits::default()).unwrap().study();
            assert_eq!(wire_study(&full), full);
        }
    }

    #[test]
    fn every_field_and_edge_value_round_trips() {
        let toml = r#"
            name = ""
            samples = 18446744073709551615
            seed = 0
            window_steps = 1
            [mechanism]
            kind = "arm2r"
            parameters = { l = [0.5, 5e-324], m = -0.0 }
            [task]
            z0 = []
            z_end = [1.7976931348623157e308, -2.2250738585072014e-308]
            t_end = 0.1
            dt = 1e-300
            trajectory = "step"
            duration = 3
            kp = [15]
            kd = 5
            [uncertainty]
            model = "compare"
            [uncertainty.parametric]
            resample = "once_per_sample"
            max_redraws = 0
            std = { l = 0.01, a = [0.0, 0.25] }
            [uncertainty.random_matrix]
            ensemble = "mean_matched"
            sigma_m = 0.1
            sigma_c = [[0.0, 0.1], [3.0, 0.4]]
            sigma_e = "calibrated"
            [uncertainty.calibration]
            samples = 2
            sigma_max = 0.9
        "#;
        let s = Study::from_toml(toml).unwrap();
        let back = wire_study(&s);
        assert_eq!(back, s);
        // -0.0 == 0.0 for PartialEq: the sign bit must survive too.
        let m = &back.mechanism.parameters["m"];
        assert!(matches!(m, Numbers::Scalar(x) if x.to_bits() == (-0.0f64).to_bits()));
        // A scalar and a one-element list stay distinct (broadcast vs. exact length).
        assert_eq!(back.task.kp, Some(Numbers::List(vec![15.0])));
        assert_eq!(back.task.kd, Some(Numbers::Scalar(5.0)));
        assert_eq!(back.task.z0, Some(vec![]));
    }

    #[test]
    fn the_serial_robots_fields_round_trip() {
        let toml = r#"
            [mechanism]
            kind = "urdf"
            urdf_text = "<robot/>"
            gear = [2, 3]
            damping = 0.5
            locked = { finger = 0.01, "head pan" = -1.5e-300 }
            [task]
            torque_limit = "urdf"
        "#;
        let s = Study::from_toml(toml).unwrap();
        assert_eq!(wire_study(&s), s);
        for limit in ["12.5", "[1, 2.5]"] {
            let s = Study::from_toml(&format!("[task]\ntorque_limit = {limit}")).unwrap();
            assert_eq!(wire_study(&s), s, "{limit}");
        }
    }

    #[test]
    fn one_section_alone_round_trips() {
        for toml in ["[task]\ndt = 0.01", "[uncertainty.calibration]\nsigma_max = 0.5", "[mechanism]\nkind = \"prrr3\""]
        {
            let s = Study::from_toml(toml).unwrap();
            assert_eq!(wire_study(&s), s, "{toml}");
        }
    }

    #[test]
    fn unset_oneofs_mean_not_given_or_are_refused_by_name() {
        let pb = v1::Study {
            task: Some(v1::Task { kp: Some(v1::Numbers { value: None }), ..Default::default() }),
            mechanism: Some(v1::Mechanism {
                kind: None,
                parameters: [("l1".to_string(), v1::Numbers { value: None })].into(),
                ..Default::default()
            }),
            uncertainty: Some(v1::Uncertainty {
                random_matrix: Some(v1::RandomMatrix {
                    sigma_m: Some(v1::Sigma { schedule: None }),
                    ..Default::default()
                }),
                ..Default::default()
            }),
            ..Default::default()
        };
        let s = Study::from(pb);
        assert_eq!(s.task.kp, None);
        assert_eq!(s.uncertainty.random_matrix.sigma_m, None);
        assert_eq!(s.mechanism.parameters["l1"], Numbers::List(vec![]));
        let refused = rmuq::validate(&s, &rmuq::Limits::default()).unwrap_err();
        assert!(refused.0.iter().any(|e| e.field == "mechanism.parameters.l1"), "{refused}");
    }

    /// Windows from a real engine run, so every shape the engine makes is covered.
    fn engine_run(toml: &str) -> (Vec<Window>, RunSummary) {
        let plan = rmuq::validate(&Study::from_toml(toml).unwrap(), &rmuq::Limits::default()).unwrap();
        rmuq::run_to_end(&plan, &rmuq::thread_pool(1)).unwrap()
    }

    const COMPARE: &str = r#"
        samples = 6
        seed = 3
        window_steps = 7
        [task]
        t_end = 0.1
        [uncertainty]
        model = "compare"
        [uncertainty.calibration]
        samples = 4
    "#;

    #[test]
    fn engine_windows_round_trip_bit_for_bit() {
        let (windows, _) = engine_run(COMPARE);
        let metrics = rmuq::mechanism::AnyMechanism::builtin("prrr3").unwrap().metric_names();
        assert!(windows.len() > 1);
        for w in &windows {
            let back = wire_window(w);
            assert_eq!(back, *w);
            // Bit-level: the CSV the client writes must be the engine's.
            let (mut a, mut b) = (Vec::new(), Vec::new());
            rmuq::report::write_stats(&mut a, &metrics, w).unwrap();
            rmuq::report::write_stats(&mut b, &metrics, &back).unwrap();
            assert_eq!(a, b);
            assert!(back.steps.iter().all(|s| s.sigma.is_some() && s.series.len() == 3));
        }
    }

    #[test]
    fn window_without_running_samples_or_sigma_round_trips() {
        let w = Window {
            total_steps: 3,
            steps: vec![StepStats {
                step: 2,
                t: 0.01,
                series: vec![SeriesStep { series: Series::Parametric, n: 0, lost: 5, redraws: 0, stats: None }],
                sigma: None,
            }],
            traces: vec![],
        };
        assert_eq!(wire_window(&w), w);
        let empty = Window { total_steps: 0, steps: vec![], traces: vec![] };
        assert_eq!(wire_window(&empty), empty);
    }

    #[test]
    fn malformed_windows_are_refused_with_the_field() {
        let (windows, _) = engine_run(COMPARE);
        let mut pb = v1::Window::from(&windows[0]);
        pb.steps[1].series[2].stats.as_mut().unwrap().metrics.pop();
        let err = Window::try_from(pb).unwrap_err();
        assert_eq!(err.field, "window.steps[1].series[2].stats.metrics");
        let mut pb = v1::Window::from(&windows[0]);
        pb.steps[0].series[1].stats.as_mut().unwrap().metrics.clear();
        assert_eq!(Window::try_from(pb).unwrap_err().field, "window.steps[0].series[1].stats.metrics");
        let mut pb = v1::Window::from(&windows[0]);
        pb.steps[0].series[0].series = 0;
        assert_eq!(Window::try_from(pb).unwrap_err().field, "window.steps[0].series[0].series");
    }

    #[test]
    fn summaries_round_trip() {
        let (_, summary) = engine_run(COMPARE);
        let bytes = v1::Summary::from(&summary).encode_to_vec();
        let back = RunSummary::try_from(v1::Summary::decode(bytes.as_slice()).unwrap()).unwrap();
        assert_eq!(back, summary);
        assert_eq!(rmuq::report::summary_json(&back), rmuq::report::summary_json(&summary));
        let (_, nominal) = engine_run("[task]\nt_end = 0.02");
        let back = RunSummary::try_from(v1::Summary::from(&nominal)).unwrap();
        assert_eq!(back, nominal);
    }

    #[test]
    fn field_errors_become_violations_and_back() {
        let invalid = rmuq::validate(
            &Study::from_toml("samples = 0\n[task]\ndt = -1\n[uncertainty]\nmodel = \"x\"").unwrap(),
            &rmuq::Limits::default(),
        )
        .unwrap_err();
        let bad = bad_request(&invalid);
        let fields: Vec<&str> = bad.field_violations.iter().map(|v| v.field.as_str()).collect();
        assert!(fields.contains(&"samples") && fields.contains(&"task.dt") && fields.contains(&"uncertainty.model"));
        assert_eq!(field_errors(&bad), invalid);
    }

    #[test]
    fn designs_round_trip_through_json_text() {
        let design = Design::new([
            ("task.kp", serde_json::json!([20, 20.5, 20, 20])),
            ("task.trajectory", serde_json::json!("step")),
            ("uncertainty.random_matrix.sigma_c", serde_json::json!([[0.0, 0.1], [3.0, 0.4]])),
        ]);
        let pb = v1::Design::decode(v1::Design::from(&design).encode_to_vec().as_slice()).unwrap();
        assert_eq!(designs_from_pb(vec![pb.clone(), pb]).unwrap(), vec![design.clone(), design]);
        let bad = v1::Design { overrides: vec![v1::Override { field: "task.kd".into(), value: "four".into() }] };
        let refused = designs_from_pb(vec![v1::Design::default(), bad]).unwrap_err();
        assert_eq!(refused.0[0].field, "designs[1].task.kd");
    }
}
