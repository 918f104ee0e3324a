//! Studies on the wire: the study message and each of its sections, both
//! ways, without loss.

use std::collections::BTreeMap;

use rmuq::Study;
use rmuq::study::{
    CalibrationSpec, MechanismSpec, Names, Numbers, ParametricSpec, PrecisionSpec, RandomMatrixSpec, Sigma, TaskSpec,
    TorqueLimit, UncertaintySpec,
};

use crate::v1;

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

pub(super) fn precision_to_pb(p: &PrecisionSpec) -> v1::Precision {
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

pub(super) fn precision_from_pb(p: v1::Precision) -> PrecisionSpec {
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

pub(super) fn names_to_pb(n: &Names) -> v1::Names {
    let value = match n {
        Names::One(name) => v1::names::Value::One(name.clone()),
        Names::Many(names) => v1::names::Value::Many(v1::NameList { names: names.clone() }),
    };
    v1::Names { value: Some(value) }
}

/// `None` when nothing is set: not given.
pub(super) fn names_from_pb(n: v1::Names) -> Option<Names> {
    match n.value? {
        v1::names::Value::One(name) => Some(Names::One(name)),
        v1::names::Value::Many(list) => Some(Names::Many(list.names)),
    }
}

/// A message for a section, absent when nothing in it is set.
pub(super) fn section<T, P>(value: &T, is_empty: fn(&T) -> bool, convert: fn(&T) -> P) -> Option<P> {
    (!is_empty(value)).then(|| convert(value))
}

pub(super) fn mechanism_to_pb(m: &MechanismSpec) -> v1::Mechanism {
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

pub(super) fn mechanism_from_pb(m: v1::Mechanism) -> MechanismSpec {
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

pub(super) fn task_to_pb(t: &TaskSpec) -> v1::Task {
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

pub(super) fn torque_limit_to_pb(limit: &TorqueLimit) -> v1::TorqueLimit {
    use v1::torque_limit::Limit;
    v1::TorqueLimit {
        limit: Some(match limit {
            TorqueLimit::Named(name) => Limit::Named(name.clone()),
            TorqueLimit::Values(numbers) => Limit::Values(numbers_to_pb(numbers)),
        }),
    }
}

/// `None` for a message with nothing set, as for [`numbers_from_pb`].
pub(super) fn torque_limit_from_pb(limit: v1::TorqueLimit) -> Option<TorqueLimit> {
    use v1::torque_limit::Limit;
    match limit.limit? {
        Limit::Named(name) => Some(TorqueLimit::Named(name)),
        Limit::Values(numbers) => numbers_from_pb(numbers).map(TorqueLimit::Values),
    }
}

pub(super) fn task_from_pb(t: v1::Task) -> TaskSpec {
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

pub(super) fn uncertainty_to_pb(u: &UncertaintySpec) -> v1::Uncertainty {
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

pub(super) fn uncertainty_from_pb(u: v1::Uncertainty) -> UncertaintySpec {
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

pub(super) fn list_to_pb(values: Vec<f64>) -> v1::DoubleList {
    v1::DoubleList { values }
}

pub(super) fn numbers_to_pb(n: &Numbers) -> v1::Numbers {
    let value = match n {
        Numbers::Scalar(x) => v1::numbers::Value::Scalar(*x),
        Numbers::List(v) => v1::numbers::Value::List(list_to_pb(v.clone())),
    };
    v1::Numbers { value: Some(value) }
}

/// `None` when nothing is set (an optional field then counts as not given).
pub(super) fn numbers_from_pb(n: v1::Numbers) -> Option<Numbers> {
    match n.value? {
        v1::numbers::Value::Scalar(x) => Some(Numbers::Scalar(x)),
        v1::numbers::Value::List(l) => Some(Numbers::List(l.values)),
    }
}

pub(super) fn overrides_to_pb(map: &BTreeMap<String, Numbers>) -> BTreeMap<String, v1::Numbers> {
    map.iter().map(|(k, v)| (k.clone(), numbers_to_pb(v))).collect()
}

/// A named override with nothing set becomes an empty list, so that
/// validation refuses it by its name instead of silently dropping it.
pub(super) fn overrides_from_pb(map: BTreeMap<String, v1::Numbers>) -> BTreeMap<String, Numbers> {
    map.into_iter().map(|(k, v)| (k, numbers_from_pb(v).unwrap_or(Numbers::List(Vec::new())))).collect()
}

pub(super) fn sigma_to_pb(s: &Sigma) -> v1::Sigma {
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

pub(super) fn sigma_from_pb(s: v1::Sigma) -> Option<Sigma> {
    use v1::sigma::Schedule;
    Some(match s.schedule? {
        Schedule::Constant(x) => Sigma::Constant(x),
        Schedule::Table(table) => Sigma::Table(table.rows.iter().map(|p| [p.t, p.sigma]).collect()),
        Schedule::Calibrated(_) => Sigma::Calibrated,
    })
}
