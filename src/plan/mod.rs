//! The plan: a study checked and resolved, every default filled in, which
//! is all the engine reads.
//!
//! These types say what a run is, not whether a study may be run: the
//! rules live one stage up, in [`crate::validate`], which builds a [`Plan`]
//! (and may run the engine to judge it). Nothing here imports the engine.

use serde::Serialize;

use crate::mechanism::AnyMechanism;
use crate::precision::Precision;
use crate::wishart::Ensemble;

pub mod bounds;
mod choices;
pub mod defaults;
mod schedule;
mod written;

pub use bounds::window_bytes;
pub use choices::{Controller, Integrator, Model, Resample, Trajectory};
pub use schedule::Schedule;
pub(crate) use written::groups;

/// The task, resolved.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Task {
    pub z0: Vec<f64>,
    pub z_end: Vec<f64>,
    pub t_end: f64,
    pub dt: f64,
    /// Number of steps K; statistics are reported at k = 0 ..= K, t_k = k dt.
    pub steps: usize,
    pub trajectory: Trajectory,
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    pub controller: Controller,
    pub integrator: Integrator,
    /// Rate bound of a running sample (rad/s or m/s): beyond it the sample is lost.
    pub max_rate: f64,
    /// The largest |τ_i| the law may command, per coordinate (N m or N);
    /// `None`: unsaturated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_limit: Option<Vec<f64>>,
}

/// Settings of the parametric model, resolved.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parametric {
    pub resample: Resample,
    pub max_redraws: u64,
    /// Standard deviations, flat in the mechanism's table order.
    pub std: Vec<f64>,
}

/// Settings of the random-matrix model, resolved.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RandomMatrix {
    pub ensemble: Ensemble,
    /// Fresh germs at every step, or one set per sample held for the run.
    pub resample: Resample,
    pub sigma_m: Schedule,
    pub sigma_c: Schedule,
    pub sigma_e: Schedule,
    /// The gravity germ's schedule; `None` for a mechanism without gravity.
    pub sigma_g: Option<Schedule>,
}

impl RandomMatrix {
    /// Whether any schedule needs the calibration pass.
    pub fn needs_calibration(&self) -> bool {
        [Some(&self.sigma_m), Some(&self.sigma_c), Some(&self.sigma_e), self.sigma_g.as_ref()]
            .contains(&Some(&Schedule::Calibrated))
    }
}

/// Settings of the calibration pass, resolved.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Calibration {
    pub samples: usize,
    pub sigma_max: f64,
}

/// A checked study with every default filled in: what the engine runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    pub name: String,
    pub samples: usize,
    pub seed: u64,
    pub window_steps: usize,
    /// Samples per shard of a study that servers split (the engine's parts).
    pub shard_samples: usize,
    /// The robot, as an instance carrying its data (the study names a
    /// built-in; validation turns the name into this).
    pub mechanism: AnyMechanism,
    /// Names of the metrics reported per sample and step: those the study
    /// selects (all by default), in the mechanism's order, which is the
    /// order of every `StepSummary::metrics` and `stats.csv`.
    pub metrics: Vec<String>,
    /// Nominal parameters, flat in the mechanism's table order.
    pub nominal: Vec<f64>,
    pub task: Task,
    pub model: Model,
    pub parametric: Parametric,
    pub random_matrix: RandomMatrix,
    pub calibration: Calibration,
    /// The precision target; `None`: `samples` is the sample count.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub precision: Option<Precision>,
}

impl Plan {
    /// Steps reported, K + 1 (step 0 and each of the K integration steps).
    pub fn total_steps(&self) -> u64 {
        self.task.steps as u64 + 1
    }
}
