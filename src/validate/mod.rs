//! Validation: from a [`Study`] as written to a [`Plan`] the engine can run.
//!
//! This is the one place where study rules live, a stage above the engine:
//! it builds the plan from the study, and last runs the nominal closed loop
//! where the integrator needs its stability judged. Every refusal names the
//! field (in the study file's dotted form, `task.dt`,
//! `uncertainty.random_matrix.sigma_c[2]`) and the allowed range, and all
//! refusals are collected, so a user fixes a file in one go. The server
//! turns the same list into gRPC field violations.

use std::fmt;

use serde::Serialize;

use crate::mechanism::Mechanism;
use crate::plan::{Model, Plan, bounds, defaults};
use crate::study::Study;

mod checker;
mod mechanism;
mod output;
mod target;
mod task;
mod uncertainty;

use checker::Checker;

/// Bounds that depend on where a study runs (the server sets its own).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest `samples` (and calibration `samples`) accepted.
    pub max_samples: u64,
    /// Largest number of time steps accepted.
    pub max_steps: u64,
    /// Most shards (of `shard_samples` samples) one series is split into.
    pub max_shards: u64,
}

impl Limits {
    /// No bound but the validation's own: for re-reading a study that
    /// some server already accepted.
    pub const UNLIMITED: Limits = Limits { max_samples: u64::MAX, max_steps: u64::MAX, max_shards: u64::MAX };
}

impl Default for Limits {
    fn default() -> Limits {
        Limits { max_samples: 1_000_000, max_steps: 1_000_000, max_shards: u64::MAX }
    }
}

/// One refused field.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct FieldError {
    /// Dotted path of the field, as in the study file.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

/// Every refused field of a study.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct InvalidStudy(pub Vec<FieldError>);

impl fmt::Display for InvalidStudy {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let lines: Vec<String> = self.0.iter().map(|e| e.to_string()).collect();
        write!(f, "invalid study: {}", lines.join("; "))
    }
}

/// Checks `study` against `limits`; on success every field is resolved.
pub fn validate(study: &Study, limits: &Limits) -> Result<Plan, InvalidStudy> {
    let mut ck = Checker::default();
    let samples = ck.count("samples", study.samples.unwrap_or(defaults::SAMPLES), 1, limits.max_samples);
    let window_steps = ck.count("window_steps", study.window_steps.unwrap_or(defaults::WINDOW_STEPS), 1, 100_000);
    let shard_samples = ck.shard_samples(study.shard_samples.unwrap_or(defaults::SHARD_SAMPLES), samples, limits);
    if let Some(name) = &study.name
        && name.chars().count() > bounds::MAX_NAME_CHARS
    {
        ck.refuse(
            "name",
            format!("must be at most {} characters (got {})", bounds::MAX_NAME_CHARS, name.chars().count()),
        );
    }
    let checked = mechanism::check_mechanism(&mut ck, &study.mechanism, &study.uncertainty.parametric);
    // Every rule about sizes (vector lengths, parameter names, sigma bounds,
    // metrics) is judged on the mechanism asked for, or not at all.
    let kind = checked.as_ref().map(|(kind, _)| kind);
    // Reachability means nothing with a refused robot: judge the poses only on a valid one.
    let robot_ok = !ck.errors.iter().any(|e| e.field.starts_with("mechanism."));
    let nominal = checked.as_ref().filter(|_| robot_ok).map(|(_, nominal)| nominal.as_slice());
    let model =
        ck.choice("uncertainty.model", study.uncertainty.model.as_deref(), Model::Nominal, &Model::ALL, Model::name);
    let task = task::check_task(&mut ck, &study.task, study.mechanism.kind.as_deref(), kind, nominal, limits);
    let parametric = uncertainty::check_parametric(&mut ck, &study.uncertainty.parametric, kind);
    let random_matrix = uncertainty::check_random_matrix(&mut ck, &study.uncertainty.random_matrix, kind);
    let calibration = uncertainty::check_calibration(
        &mut ck,
        &study.uncertainty.calibration,
        &random_matrix,
        kind.map(|k| k.dof()),
        limits,
    );
    let metrics = kind.map(|kind| output::check_metrics(&mut ck, study.metrics.as_deref(), kind));
    if let (Some(kind), Some(metrics)) = (kind, &metrics) {
        output::check_window_bytes(&mut ck, model, kind, metrics.len(), window_steps);
    }
    let precision = study
        .precision
        .as_ref()
        .and_then(|spec| target::check_precision(&mut ck, spec, samples, model, kind, task.as_ref(), limits));
    if let Some(precision) = &precision {
        target::check_precise_shards(&mut ck, precision, samples, shard_samples, limits);
    }
    if !ck.errors.is_empty() || ck.more > 0 {
        return Err(InvalidStudy(ck.into_refusals()));
    }
    let (mechanism, nominal) = checked.expect("a study without refusals has its mechanism");
    let metrics = metrics.expect("a study without refusals has its metrics");
    let plan = Plan {
        name: study.name.clone().unwrap_or_default(),
        samples: samples as usize,
        seed: study.seed.unwrap_or(defaults::SEED),
        window_steps: window_steps as usize,
        shard_samples: shard_samples as usize,
        mechanism,
        metrics,
        nominal,
        task: task.expect("a task without refusals is resolved"),
        model,
        parametric,
        random_matrix,
        calibration,
        precision,
    };
    // Last, on an otherwise valid study: it runs the nominal closed loop.
    if let Some(reason) = crate::engine::integrator_refusal(&plan) {
        return Err(InvalidStudy(vec![FieldError { field: "task.dt".into(), message: reason }]));
    }
    Ok(plan)
}
