//! The named choices of a plan (the series run, the reference, the control
//! law, the integrator, when randomness is drawn), each with the word a study
//! spells it with.

use serde::Serialize;

/// Which series a study runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Model {
    Nominal,
    Parametric,
    RandomMatrix,
    /// Parametric, calibration and random-matrix on one task (the paper's Fig. 3 and 4).
    Compare,
}

impl Model {
    /// Series per step: the nominal one, and each uncertainty model it runs.
    pub fn series(self) -> u64 {
        1 + u64::from(self.runs_parametric()) + u64::from(self.runs_random_matrix())
    }

    pub const ALL: [Model; 4] = [Model::Nominal, Model::Parametric, Model::RandomMatrix, Model::Compare];

    pub fn name(self) -> &'static str {
        match self {
            Model::Nominal => "nominal",
            Model::Parametric => "parametric",
            Model::RandomMatrix => "random_matrix",
            Model::Compare => "compare",
        }
    }

    pub fn runs_parametric(self) -> bool {
        matches!(self, Model::Parametric | Model::Compare)
    }

    pub fn runs_random_matrix(self) -> bool {
        matches!(self, Model::RandomMatrix | Model::Compare)
    }

    /// The uncertain series it runs, in the order they are reported.
    pub fn uncertain_series(self) -> impl Iterator<Item = crate::stats::Series> {
        use crate::stats::Series;
        [(Series::Parametric, self.runs_parametric()), (Series::RandomMatrix, self.runs_random_matrix())]
            .into_iter()
            .filter_map(|(series, runs)| runs.then_some(series))
    }
}

/// The reference the controller tracks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Trajectory {
    /// Rest-to-rest quintic over `duration` seconds, then held.
    Quintic { duration: f64 },
    /// The target from t = 0.
    Step,
}

/// The control law (docs/model.md section 4 and "Serial robots (URDF)"),
/// always on the nominal model at the observed state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Controller {
    /// The paper's law, `tau = E~^-1 (Kp e + Kd edot)`.
    Pd,
    /// The PD law plus the nominal gravity torques, `tau = E~^-1 (Kp e + Kd edot + g(q))`.
    PdGravity,
    /// `tau = E~^-1 (M (qdd_ref + Kp e + Kd edot) + C~ qd + g)`, nominal `M`, `C~`, `g`.
    ComputedTorque,
}

impl Controller {
    pub const ALL: [Controller; 3] = [Controller::Pd, Controller::PdGravity, Controller::ComputedTorque];

    pub fn name(self) -> &'static str {
        match self {
            Controller::Pd => "pd",
            Controller::PdGravity => "pd_gravity",
            Controller::ComputedTorque => "computed_torque",
        }
    }
}

/// The time integrator (docs/model.md section 4 and "The linear implicit step").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// The paper's step: rates from the accelerations, then coordinates
    /// from the new rates, the matrices of step k held over the step.
    SemiImplicitEuler,
    /// The same step with the rate terms (`C~` with any damping, and the PD
    /// law's `Kd`) taken at the new rates and the law's `Kp` at the new
    /// coordinates, linearized: one linear solve per step, stable for
    /// stiff, light, damped joints at any step.
    LinearImplicitEuler,
}

impl Integrator {
    pub const ALL: [Integrator; 2] = [Integrator::SemiImplicitEuler, Integrator::LinearImplicitEuler];

    pub fn name(self) -> &'static str {
        match self {
            Integrator::SemiImplicitEuler => "semi_implicit_euler",
            Integrator::LinearImplicitEuler => "linear_implicit_euler",
        }
    }
}

/// When a model draws its randomness: the parametric model its parameters,
/// the random-matrix model its germs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Resample {
    EveryStep,
    OncePerSample,
}

impl Resample {
    pub const ALL: [Resample; 2] = [Resample::EveryStep, Resample::OncePerSample];

    pub fn name(self) -> &'static str {
        match self {
            Resample::EveryStep => "every_step",
            Resample::OncePerSample => "once_per_sample",
        }
    }

    /// A study's word for it, with `per_step` read as `every_step`.
    pub(crate) fn spelled(given: Option<&str>) -> Option<&str> {
        given.map(|r| if r == "per_step" { Resample::EveryStep.name() } else { r })
    }
}
