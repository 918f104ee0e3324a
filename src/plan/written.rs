//! The plan written back as a study, every default filled in: what
//! `summary.json` records, and what a server sends back.

use std::collections::BTreeMap;
use std::ops::Range;

use super::{Plan, Schedule, Trajectory};
use crate::mechanism::urdf;
use crate::mechanism::{AnyMechanism, Mechanism, ParamDef};
use crate::study::{
    CalibrationSpec, MechanismSpec, Names, Numbers, ParametricSpec, PrecisionSpec, RandomMatrixSpec, Sigma, Study,
    TaskSpec, TorqueLimit, UncertaintySpec,
};

/// Each parameter group of `mechanism` with its range in the flat value array.
pub(crate) fn groups(mechanism: &dyn Mechanism) -> impl Iterator<Item = (&ParamDef, Range<usize>)> {
    mechanism.table().iter().scan(0, |offset, def| {
        let range = *offset..*offset + def.len();
        *offset = range.end;
        Some((def, range))
    })
}

impl Plan {
    /// The study with every default filled in (what `summary.json` records).
    pub fn study(&self) -> Study {
        let sigma = |s: &Schedule| match s {
            Schedule::Constant(x) => Sigma::Constant(*x),
            Schedule::Table(rows) => Sigma::Table(rows.clone()),
            Schedule::Calibrated => Sigma::Calibrated,
        };
        let by_name = |values: &[f64]| {
            groups(&self.mechanism)
                .map(|(d, range)| {
                    let v = values[range].to_vec();
                    (d.name.to_string(), if v.len() == 1 { Numbers::Scalar(v[0]) } else { Numbers::List(v) })
                })
                .collect()
        };
        let (trajectory, duration) = match self.task.trajectory {
            Trajectory::Quintic { duration } => ("quintic", Some(duration)),
            Trajectory::Step => ("step", None),
        };
        Study {
            name: Some(self.name.clone()),
            samples: Some(self.samples as u64),
            seed: Some(self.seed),
            window_steps: Some(self.window_steps as u64),
            shard_samples: Some(self.shard_samples as u64),
            metrics: Some(self.metrics.clone()),
            mechanism: self.mechanism_spec(by_name(&self.nominal)),
            task: TaskSpec {
                z0: Some(self.task.z0.clone()),
                z_end: Some(self.task.z_end.clone()),
                t_end: Some(self.task.t_end),
                dt: Some(self.task.dt),
                trajectory: Some(trajectory.into()),
                duration,
                kp: Some(Numbers::List(self.task.kp.clone())),
                kd: Some(Numbers::List(self.task.kd.clone())),
                controller: Some(self.task.controller.name().into()),
                integrator: Some(self.task.integrator.name().into()),
                max_rate: Some(self.task.max_rate),
                torque_limit: self.task.torque_limit.clone().map(|v| TorqueLimit::Values(Numbers::List(v))),
            },
            uncertainty: UncertaintySpec {
                model: Some(self.model.name().into()),
                parametric: ParametricSpec {
                    resample: Some(self.parametric.resample.name().into()),
                    max_redraws: Some(self.parametric.max_redraws),
                    std: by_name(&self.parametric.std),
                    dispersion: match &self.mechanism {
                        AnyMechanism::Urdf(robot) => urdf::dispersion_map(&robot.description().spec.dispersions),
                        _ => BTreeMap::new(),
                    },
                },
                random_matrix: RandomMatrixSpec {
                    ensemble: Some(self.random_matrix.ensemble.name().into()),
                    resample: Some(self.random_matrix.resample.name().into()),
                    sigma_m: Some(sigma(&self.random_matrix.sigma_m)),
                    sigma_c: Some(sigma(&self.random_matrix.sigma_c)),
                    sigma_e: Some(sigma(&self.random_matrix.sigma_e)),
                    sigma_g: self.random_matrix.sigma_g.as_ref().map(sigma),
                },
                calibration: CalibrationSpec {
                    samples: Some(self.calibration.samples as u64),
                    sigma_max: Some(self.calibration.sigma_max),
                },
            },
            precision: self.precision.as_ref().map(|p| PrecisionSpec {
                metric: Some(Names::Many(p.metrics.clone())),
                statistic: Some(Names::Many(p.statistics.iter().map(|s| s.name().to_string()).collect())),
                absolute: Some(p.absolute),
                relative: p.relative,
                confidence: Some(p.confidence),
                t: Some(Numbers::List(p.t.to_vec())),
                block: Some(p.block as u64),
                max_samples: Some(p.max_samples as u64),
            }),
        }
    }
}

impl Plan {
    /// The mechanism section with every default filled in.
    fn mechanism_spec(&self, parameters: BTreeMap<String, Numbers>) -> MechanismSpec {
        let kind = Some(self.mechanism.name().into());
        let AnyMechanism::Urdf(robot) = &self.mechanism else {
            return MechanismSpec { kind, parameters, ..MechanismSpec::default() };
        };
        let description = robot.description();
        let (spec, chain) = (&description.spec, &description.chain);
        MechanismSpec {
            kind,
            urdf: spec.path.clone(),
            urdf_text: Some(spec.text.clone()),
            base_link: Some(chain.base_link.clone()),
            tip_link: Some(chain.tip_link.clone()),
            gravity: Some(spec.gravity.as_slice().to_vec()),
            gear: Some(Numbers::List(chain.joints.iter().map(|j| j.gear).collect())),
            damping: Some(Numbers::List(chain.joints.iter().map(|j| j.damping).collect())),
            locked: spec.locked.clone(),
            parameters,
        }
    }
}
