//! Validation: from a [`Study`] as written to a [`Plan`] the engine can run.
//!
//! This is the one place where study rules live. Every refusal names the
//! field (in the study file's dotted form, `task.dt`,
//! `uncertainty.random_matrix.sigma_c[2]`) and the allowed range, and all
//! refusals are collected, so a user fixes a file in one go. The server
//! turns the same list into gRPC field violations.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;

use serde::Serialize;

use crate::mechanism::urdf::{self, DISPERSIONS, URDF, Urdf, UrdfSpec};
use crate::mechanism::{AnyMechanism, Domain, MAX_METRICS, Mechanism, ParamDef};
use crate::precision::{Precision, Statistic};
use crate::serial::{DEFAULT_GRAVITY, SerialError};
use crate::study::{
    CalibrationSpec, MechanismSpec, Names, Numbers, ParametricSpec, PrecisionSpec, RandomMatrixSpec, Sigma, Study,
    TaskSpec, TorqueLimit, UncertaintySpec,
};
use crate::wishart::Ensemble;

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
    fn spelled(given: Option<&str>) -> Option<&str> {
        given.map(|r| if r == "per_step" { Resample::EveryStep.name() } else { r })
    }
}

/// A resolved dispersion schedule.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    Constant(f64),
    Table(Vec<[f64; 2]>),
    Calibrated,
}

impl Schedule {
    /// The dispersion at time `t` (`None` when it is calibrated).
    pub fn at(&self, t: f64) -> Option<f64> {
        match self {
            Schedule::Constant(s) => Some(*s),
            Schedule::Calibrated => None,
            Schedule::Table(rows) => Some(interpolate(rows, t)),
        }
    }
}

/// Piecewise-linear interpolation in `[t, sigma]` rows, held outside.
fn interpolate(rows: &[[f64; 2]], t: f64) -> f64 {
    let first = rows[0];
    let last = rows[rows.len() - 1];
    if t <= first[0] {
        return first[1];
    }
    if t >= last[0] {
        return last[1];
    }
    let k = rows.partition_point(|r| r[0] <= t);
    let ([t0, s0], [t1, s1]) = (rows[k - 1], rows[k]);
    s0 + (s1 - s0) * (t - t0) / (t1 - t0)
}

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
    /// Samples per shard of a study that servers split
    /// ([`crate::engine::parts`]).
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

/// Defaults (docs/model.md sections 4 and 5; the assumptions are documented there).
pub mod defaults {
    pub const SAMPLES: u64 = 100;
    pub const SEED: u64 = 0;
    pub const WINDOW_STEPS: u64 = 50;
    pub const SHARD_SAMPLES: u64 = 1_000;
    pub const T_END: f64 = 6.0;
    pub const DT: f64 = 0.005;
    pub const DURATION: f64 = 3.0;
    pub const KP: f64 = 15.0;
    pub const KD: f64 = 5.0;
    pub const MAX_REDRAWS: u64 = 1000;
    pub const CALIBRATION_SAMPLES: u64 = 500;
    pub const SIGMA_MAX: f64 = 0.9;
    pub const MAX_RATE: f64 = 100.0;
    pub const PRECISION_METRIC: &str = crate::stats::E_X;
    pub const PRECISION_CONFIDENCE: f64 = 0.95;
    pub const PRECISION_BLOCK: u64 = 100;
    pub const PRECISION_MAX_SAMPLES: u64 = 10_000;
}

/// Bounds on how much a study may spell out, so that no study, and no
/// refusal of one, is too large to store, list or send (a server sends a
/// study back in every record, twice once it has finished).
pub mod bounds {
    /// Longest `name`, in characters.
    pub const MAX_NAME_CHARS: usize = 200;
    /// Most rows of one dispersion table (a row per step of the default task is 1201).
    pub const MAX_TABLE_ROWS: usize = 2_000;
    /// Largest window of statistics, in encoded bytes (see [`super::window_bytes`]):
    /// the server stores a window as one row and replays 16 at once.
    pub const MAX_WINDOW_BYTES: u64 = 4 << 20;
    /// Largest `shard_samples` (any value above the study's samples means
    /// one shard).
    pub const MAX_SHARD_SAMPLES: u64 = 1_000_000_000;
    /// Refusals listed for one study; the rest are counted.
    pub const MAX_REFUSALS: usize = 50;
    /// Largest URDF document (`mechanism.urdf_text`), in bytes: a study
    /// travels in every record of it, and a 7-joint arm with inertias and
    /// limits is under 10 kB without meshes (which rmuq does not read), and
    /// half the server's default bound on a whole study leaves room for the rest.
    pub const MAX_URDF_BYTES: usize = 128 << 10;
    /// Characters of a refused value or key quoted back in a refusal.
    pub const MAX_QUOTED_CHARS: usize = 64;
    /// Largest memory a study with a precision target may hold: it keeps
    /// every sample's metrics at every step until it knows its sample count
    /// (docs/study.md, `[precision]`).
    pub const MAX_HELD_BYTES: u64 = 4 << 30;
}

/// An upper bound on the encoded size (rmuq.v1.Window) of `steps` steps of
/// `model` for a mechanism reporting `metrics` metrics, with or without
/// gravity. Per step: step and t (20 bytes and framing); per series 59 and
/// 65 per metric (7 doubles at 9 bytes with framing; 2 condition numbers,
/// 3 counters of at most 10 bytes, framing); 35 for the dispersions when the
/// random-matrix series runs, 9 more for `sigma_g`. Checked against real
/// windows in tests/it/validation.rs.
pub fn window_bytes(model: Model, metrics: usize, gravity: bool, steps: u64) -> u64 {
    let sigma = if model.runs_random_matrix() { 35 + if gravity { 9 } else { 0 } } else { 0 };
    steps * (24 + (59 + 65 * metrics as u64) * model.series() + sigma)
}

/// `text` cut to [`bounds::MAX_QUOTED_CHARS`] characters, marked when cut.
fn cut(text: &str) -> std::borrow::Cow<'_, str> {
    match text.char_indices().nth(bounds::MAX_QUOTED_CHARS) {
        Some((end, _)) => format!("{}…", &text[..end]).into(),
        None => text.into(),
    }
}

/// `text` as quoted in a refusal, cut like [`cut`].
fn quoted(text: &str) -> String {
    format!("\"{}\"", cut(text))
}

/// Collects refusals while a study is checked.
#[derive(Default)]
struct Checker {
    errors: Vec<FieldError>,
    /// Refusals past [`bounds::MAX_REFUSALS`], counted only.
    more: usize,
}

impl Checker {
    fn refuse(&mut self, field: impl Into<String>, message: impl Into<String>) {
        if self.errors.len() >= bounds::MAX_REFUSALS {
            self.more += 1;
            return;
        }
        self.errors.push(FieldError { field: field.into(), message: message.into() });
    }

    /// Refusals so far, listed or not.
    fn refusals(&self) -> usize {
        self.errors.len() + self.more
    }

    fn into_refusals(mut self) -> Vec<FieldError> {
        if self.more > 0 {
            let message = format!("{} more refusals not listed (at most {} are)", self.more, bounds::MAX_REFUSALS);
            self.errors.push(FieldError { field: "study".into(), message });
        }
        self.errors
    }

    /// A finite number, or a refusal.
    fn finite(&mut self, field: &str, x: f64) -> bool {
        if x.is_finite() {
            true
        } else {
            self.refuse(field, format!("must be a finite number (got {x})"));
            false
        }
    }

    /// A count within `[min, max]`.
    fn count(&mut self, field: &str, x: u64, min: u64, max: u64) -> u64 {
        if x < min || x > max {
            self.refuse(field, format!("must be between {min} and {max} (got {x})"));
        }
        x.clamp(min, max)
    }

    /// Samples per shard: at least 1, and few enough shards of `samples`
    /// for `limits.max_shards`. Not bounded by `max_samples`: a shard
    /// larger than the study is the whole study, and the default must hold
    /// under a server that allows fewer samples.
    fn shard_samples(&mut self, x: u64, samples: u64, limits: &Limits) -> u64 {
        let x = self.count("shard_samples", x, 1, bounds::MAX_SHARD_SAMPLES);
        let shards = samples.div_ceil(x);
        if shards > limits.max_shards {
            let least = samples.div_ceil(limits.max_shards);
            self.refuse(
                "shard_samples",
                format!(
                    "splits the {samples} samples into {shards} shards, above this server's {} (max_shards); \
                     must be between {least} and {}",
                    limits.max_shards,
                    bounds::MAX_SHARD_SAMPLES
                ),
            );
        }
        x
    }

    /// One of the named choices.
    fn choice<T: Copy>(
        &mut self,
        field: &str,
        given: Option<&str>,
        default: T,
        all: &[T],
        name: fn(T) -> &'static str,
    ) -> T {
        let Some(given) = given else { return default };
        match all.iter().copied().find(|c| name(*c) == given) {
            Some(c) => c,
            None => {
                let allowed: Vec<&str> = all.iter().map(|c| name(*c)).collect();
                self.refuse(field, format!("unknown value {}; allowed: {}", quoted(given), allowed.join(", ")));
                default
            }
        }
    }

    /// A vector of `len` finite numbers (a number is broadcast).
    fn vector(&mut self, field: &str, given: &Numbers, len: usize) -> Option<Vec<f64>> {
        let Some(v) = given.expand(len) else {
            self.refuse(field, format!("must have {len} values (got {})", given.values().len()));
            return None;
        };
        let mut ok = true;
        for (i, x) in v.iter().enumerate() {
            ok &= self.finite(&format!("{field}[{i}]"), *x);
        }
        ok.then_some(v)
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
    let checked = check_mechanism(&mut ck, &study.mechanism, &study.uncertainty.parametric);
    // Every rule about sizes (vector lengths, parameter names, sigma bounds,
    // metrics) is judged on the mechanism asked for, or not at all.
    let kind = checked.as_ref().map(|(kind, _)| kind);
    // Reachability means nothing with a refused robot: judge the poses only on a valid one.
    let robot_ok = !ck.errors.iter().any(|e| e.field.starts_with("mechanism."));
    let nominal = checked.as_ref().filter(|_| robot_ok).map(|(_, nominal)| nominal.as_slice());
    let model =
        ck.choice("uncertainty.model", study.uncertainty.model.as_deref(), Model::Nominal, &Model::ALL, Model::name);
    let task = check_task(&mut ck, &study.task, study.mechanism.kind.as_deref(), kind, nominal, limits);
    let parametric = check_parametric(&mut ck, &study.uncertainty.parametric, kind);
    let random_matrix = check_random_matrix(&mut ck, &study.uncertainty.random_matrix, kind);
    let calibration =
        check_calibration(&mut ck, &study.uncertainty.calibration, &random_matrix, kind.map(|k| k.dof()), limits);
    let metrics = kind.map(|kind| check_metrics(&mut ck, study.metrics.as_deref(), kind));
    if let (Some(kind), Some(metrics)) = (kind, &metrics) {
        check_window_bytes(&mut ck, model, kind, metrics.len(), window_steps);
    }
    let precision = study
        .precision
        .as_ref()
        .and_then(|spec| check_precision(&mut ck, spec, samples, model, kind, task.as_ref(), limits));
    if let Some(precision) = &precision {
        check_precise_shards(&mut ck, precision, samples, shard_samples, limits);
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

/// The metrics a study selects, in the mechanism's order (all of them by
/// default); each name must be one of the mechanism's, once.
fn check_metrics(ck: &mut Checker, given: Option<&[String]>, kind: &AnyMechanism) -> Vec<String> {
    let all = kind.metric_names();
    let Some(given) = given else { return all };
    let allowed = || all.join(", ");
    if given.is_empty() || given.len() > all.len() {
        let message =
            format!("must name between 1 and {} metrics (got {}); allowed: {}", all.len(), given.len(), allowed());
        ck.refuse("metrics", message);
        return all;
    }
    for (i, name) in given.iter().enumerate() {
        if !all.contains(name) {
            ck.refuse(format!("metrics[{i}]"), format!("unknown metric {}; allowed: {}", quoted(name), allowed()));
        } else if given[..i].contains(name) {
            ck.refuse(format!("metrics[{i}]"), format!("names {} a second time", quoted(name)));
        }
    }
    all.into_iter().filter(|m| given.contains(m)).collect()
}

/// Windows of `window_steps` steps of `kind`, reporting `metrics`
/// metrics, small enough to store and send.
fn check_window_bytes(ck: &mut Checker, model: Model, kind: &AnyMechanism, metrics: usize, window_steps: u64) {
    let gravity = kind.has_gravity();
    let bytes = window_bytes(model, metrics, gravity, window_steps);
    // One refusal per field: a count already out of its range says enough.
    if bytes > bounds::MAX_WINDOW_BYTES && !ck.errors.iter().any(|e| e.field == "window_steps") {
        let most = bounds::MAX_WINDOW_BYTES / window_bytes(model, metrics, gravity, 1);
        let message = format!(
            "makes windows of up to {bytes} bytes, more than {} (at most {most} steps for the {} model)",
            bounds::MAX_WINDOW_BYTES,
            model.name()
        );
        ck.refuse("window_steps", message);
    }
}

/// The precision target of a study of `samples` pilot samples, or `None`
/// with its refusals (or where the mechanism or the task was refused, whose
/// metrics and steps it is judged by).
fn check_precision(
    ck: &mut Checker,
    spec: &PrecisionSpec,
    samples: u64,
    model: Model,
    kind: Option<&AnyMechanism>,
    task: Option<&Task>,
    limits: &Limits,
) -> Option<Precision> {
    let errors_before = ck.refusals();
    let series = model.uncertain_series().count() as u64;
    if series == 0 {
        ck.refuse("precision", "needs an uncertain series to add samples to; uncertainty.model is \"nominal\"");
    }
    let metrics = names(ck, "precision.metric", spec.metric.as_ref(), defaults::PRECISION_METRIC);
    if let Some(kind) = kind {
        let known = kind.metric_names();
        for (i, name) in metrics.iter().enumerate() {
            if !known.contains(name) {
                let field =
                    if metrics.len() > 1 { format!("precision.metric[{i}]") } else { "precision.metric".into() };
                let message =
                    format!("unknown metric {} of the {}; allowed: {}", quoted(name), kind.name(), known.join(", "));
                ck.refuse(field, message);
            }
        }
    }
    let mut statistics = Vec::new();
    for name in names(ck, "precision.statistic", spec.statistic.as_ref(), Statistic::Mean.name()) {
        let s = ck.choice("precision.statistic", Some(&name), Statistic::Mean, &Statistic::ALL, Statistic::name);
        if !statistics.contains(&s) {
            statistics.push(s);
        }
    }
    let absolute = match spec.absolute {
        Some(a) if ck.finite("precision.absolute", a) && !(a > 0.0) => {
            ck.refuse(
                "precision.absolute",
                format!("must be > 0, in the metric's unit (got {a}): no interval of a random quantity has zero width"),
            );
            None
        }
        Some(a) => Some(a),
        None if spec.relative.is_some() => {
            ck.refuse(
                "precision.absolute",
                "required with precision.relative, as its floor (> 0, in the metric's unit): where an estimate is \
                 near 0 (the errors at t = 0 are exactly 0 when the robot starts on its reference, and every std is \
                 0 there) a relative target alone asks for no error at all",
            );
            None
        }
        None => {
            ck.refuse(
                "precision.absolute",
                "required: the confidence-interval half-width to reach (> 0, in the metric's unit)",
            );
            None
        }
    };
    if let Some(r) = spec.relative
        && ck.finite("precision.relative", r)
        && !(r > 0.0)
    {
        ck.refuse("precision.relative", format!("must be > 0 (got {r})"));
    }
    let confidence = spec.confidence.unwrap_or(defaults::PRECISION_CONFIDENCE);
    if ck.finite("precision.confidence", confidence) && !(confidence > 0.0 && confidence < 1.0) {
        ck.refuse("precision.confidence", format!("must satisfy 0 < confidence < 1 (got {confidence})"));
    }
    let max_samples = spec.max_samples.unwrap_or(defaults::PRECISION_MAX_SAMPLES.max(samples).min(limits.max_samples));
    let max_samples = ck.count("precision.max_samples", max_samples, samples, limits.max_samples);
    let block = spec.block.unwrap_or(defaults::PRECISION_BLOCK.min(max_samples));
    if !(1..=max_samples).contains(&block) {
        ck.refuse(
            "precision.block",
            format!("must be between 1 and precision.max_samples = {max_samples} (got {block})"),
        );
    }
    let (t, steps) = task.map(|task| check_precision_t(ck, spec.t.as_ref(), task)).unzip();
    if let (Some(kind), Some(task)) = (kind, task) {
        let per_sample = kind.metric_names().len() as u64 * 8 * (task.steps as u64 + 1) * series;
        if per_sample > 0 && max_samples.saturating_mul(per_sample) > bounds::MAX_HELD_BYTES {
            let most = bounds::MAX_HELD_BYTES / per_sample;
            let message = format!(
                "holds every sample's metrics at every step until the sample count is known: {max_samples} \
                 samples need {} MiB, more than {} MiB; at most {most} for this task and model",
                max_samples.saturating_mul(per_sample) >> 20,
                bounds::MAX_HELD_BYTES >> 20
            );
            ck.refuse("precision.max_samples", message);
        }
    }
    if ck.refusals() > errors_before {
        return None;
    }
    let (t, steps) = (t??, steps??);
    Some(Precision {
        metrics,
        statistics,
        absolute: absolute?,
        relative: spec.relative,
        confidence,
        t,
        steps,
        block: block as usize,
        max_samples: max_samples as usize,
    })
}

/// A study run until precise is split stage by stage (each stage of the
/// check grid in shards of its own): the shards of a series that runs to
/// its budget must stay within the server's `max_shards`.
fn check_precise_shards(ck: &mut Checker, precision: &Precision, samples: u64, shard_samples: u64, limits: &Limits) {
    let stages = precision.stages(samples as usize);
    let shards = |x: u64| stages.iter().map(|stage| (stage.len() as u64).div_ceil(x)).sum::<u64>();
    let found = shards(shard_samples);
    if found <= limits.max_shards {
        return;
    }
    let most = precision.max_samples as u64;
    let allowed = if shards(most) > limits.max_shards {
        format!(
            "even one shard per stage is {} shards: raise precision.block or lower precision.max_samples",
            stages.len()
        )
    } else {
        // The fewest samples per shard that fit: shards fall as shards grow.
        let (mut low, mut high) = (shard_samples + 1, most);
        while low < high {
            let mid = low + (high - low) / 2;
            if shards(mid) <= limits.max_shards { high = mid } else { low = mid + 1 }
        }
        format!("must be at least {low}")
    };
    ck.refuse(
        "shard_samples",
        format!(
            "splits the check stages of precision.max_samples = {most} samples into {found} shards, above this \
             server's {} (max_shards); {allowed}",
            limits.max_shards
        ),
    );
}

/// One name or several, at least one, each once.
fn names(ck: &mut Checker, field: &str, given: Option<&Names>, default: &str) -> Vec<String> {
    let given = given.map_or_else(|| vec![default.to_string()], |n| n.names().to_vec());
    if given.is_empty() {
        ck.refuse(field, "needs at least one name");
    }
    let mut once = Vec::new();
    for name in given {
        if !once.contains(&name) {
            once.push(name);
        }
    }
    once
}

/// The time range of a precision target and its steps (`None`: refused).
fn check_precision_t(ck: &mut Checker, given: Option<&Numbers>, task: &Task) -> (Option<[f64; 2]>, Option<Range<u64>>) {
    const FIELD: &str = "precision.t";
    let end = task.steps as f64 * task.dt;
    let [from, to] = match given.map(Numbers::values) {
        None => [0.0, end],
        Some(&[t]) => [t, t],
        Some(&[from, to]) => [from, to],
        Some(other) => {
            ck.refuse(FIELD, format!("must be one time or a range [from, to], s (got {} values)", other.len()));
            return (None, None);
        }
    };
    if !(ck.finite(FIELD, from) && ck.finite(FIELD, to)) {
        return (None, None);
    }
    if !(0.0 <= from && from <= to && to <= end + 1e-9 * task.dt) {
        ck.refuse(FIELD, format!("must satisfy 0 <= from <= to <= {end} s, the task's last step (got [{from}, {to}])"));
        return (None, None);
    }
    // The steps whose times fall in the range, read as the steps' times are written.
    let first = (from / task.dt - 1e-9).ceil().max(0.0) as u64;
    let last = ((to / task.dt + 1e-9).floor() as u64).min(task.steps as u64);
    if first > last {
        let message = format!("[{from}, {to}] s holds no step of dt = {} s; widen it or give one step's time", task.dt);
        ck.refuse(FIELD, message);
        return (None, None);
    }
    (Some([from, to]), Some(first..last + 1))
}

/// Each parameter group of `mechanism` with its range in the flat value array.
fn groups(mechanism: &dyn Mechanism) -> impl Iterator<Item = (&ParamDef, Range<usize>)> {
    mechanism.table().iter().scan(0, |offset, def| {
        let range = *offset..*offset + def.len();
        *offset = range.end;
        Some((def, range))
    })
}

/// Resolves a parameter table: `values` (flat defaults) with `overrides` by name.
fn apply_overrides(
    ck: &mut Checker,
    section: &str,
    kind: &dyn Mechanism,
    overrides: &std::collections::BTreeMap<String, Numbers>,
    values: &mut [f64],
) {
    for (name, given) in overrides {
        let field = format!("{section}.{}", cut(name));
        let Some((def, range)) = groups(kind).find(|(d, _)| &d.name == name) else {
            let allowed: Vec<&str> = kind.table().iter().map(|d| d.name.as_str()).collect();
            ck.refuse(field, format!("unknown parameter of {}; allowed: {}", kind.name(), allowed.join(", ")));
            continue;
        };
        if let Some(v) = ck.vector(&field, given, def.len()) {
            values[range].copy_from_slice(&v);
        }
    }
}

/// The mechanism asked for with its nominal parameters, or `None` with its
/// refusals (a refused mechanism has no sizes to judge the rest by).
fn check_mechanism(
    ck: &mut Checker,
    spec: &MechanismSpec,
    parametric: &ParametricSpec,
) -> Option<(AnyMechanism, Vec<f64>)> {
    let name = spec.kind.as_deref().unwrap_or("prrr3");
    let serial = name == URDF;
    if !serial {
        let given = [
            ("mechanism.urdf", spec.urdf.is_some() || spec.urdf_text.is_some()),
            ("mechanism.base_link", spec.base_link.is_some()),
            ("mechanism.tip_link", spec.tip_link.is_some()),
            ("mechanism.gravity", spec.gravity.is_some()),
            ("mechanism.gear", spec.gear.is_some()),
            ("mechanism.damping", spec.damping.is_some()),
            ("mechanism.locked", !spec.locked.is_empty()),
            ("uncertainty.parametric.dispersion", !parametric.dispersion.is_empty()),
        ];
        for (field, _) in given.iter().filter(|(_, given)| *given) {
            ck.refuse(*field, format!("applies only to mechanism.kind = \"{URDF}\" (got {})", quoted(name)));
        }
    }
    let kind = if serial {
        check_urdf(ck, spec, &parametric.dispersion).map(AnyMechanism::Urdf)?
    } else {
        let Some(kind) = AnyMechanism::builtin(name) else {
            ck.refuse(
                "mechanism.kind",
                format!("unknown value {}; allowed: {}, {URDF}", quoted(name), AnyMechanism::BUILTIN.join(", ")),
            );
            return None;
        };
        kind
    };
    let metrics = kind.metric_names().len();
    if metrics > MAX_METRICS {
        ck.refuse("mechanism.kind", format!("reports {metrics} metrics; at most {MAX_METRICS} are allowed"));
    }
    if !(1..=crate::mechanism::MAX_COORDINATES).contains(&kind.dof()) {
        ck.refuse(
            "mechanism.kind",
            format!("has {} coordinates; between 1 and {} are allowed", kind.dof(), crate::mechanism::MAX_COORDINATES),
        );
    }
    let mut nominal = kind.nominal_values();
    apply_overrides(ck, "mechanism.parameters", &kind, &spec.parameters, &mut nominal);
    for (def, range) in groups(&kind) {
        for (i, x) in nominal[range].iter().enumerate() {
            let field = format!("mechanism.parameters.{}[{i}]", def.name);
            match def.domain {
                Domain::Positive if !(*x > 0.0) => ck.refuse(field, format!("must be > 0 {} (got {x})", def.unit)),
                Domain::Sign if *x != 1.0 && *x != -1.0 => ck.refuse(field, format!("must be +1 or -1 (got {x})")),
                _ => {}
            }
        }
    }
    if let AnyMechanism::Urdf(robot) = &kind
        && !ck.errors.iter().any(|e| e.field.starts_with("mechanism.parameters"))
        && let Some(reason) = robot.unphysical(&nominal)
    {
        ck.refuse("mechanism.parameters", format!("the nominal robot is not physical: {reason}"));
    }
    Some((kind, nominal))
}

/// The URDF robot of `spec`, or `None` with its refusals.
fn check_urdf(ck: &mut Checker, spec: &MechanismSpec, dispersion: &BTreeMap<String, f64>) -> Option<Urdf> {
    let Some(text) = &spec.urdf_text else {
        ck.refuse(
            "mechanism.urdf",
            "a URDF robot needs its file: give mechanism.urdf, the path of a URDF file relative to the study \
             file (whoever reads the study sends the file's text as mechanism.urdf_text)",
        );
        return None;
    };
    if text.len() > bounds::MAX_URDF_BYTES {
        let message = format!("the URDF text has {} bytes; at most {} are allowed", text.len(), bounds::MAX_URDF_BYTES);
        ck.refuse("mechanism.urdf", message);
        return None;
    }
    let errors_before = ck.refusals();
    let gravity = spec.gravity.clone().unwrap_or(DEFAULT_GRAVITY.to_vec());
    let gravity = ck.vector("mechanism.gravity", &Numbers::List(gravity), 3);
    for (key, &value) in dispersion {
        let field = format!("uncertainty.parametric.dispersion.{}", cut(key));
        if !key.contains('.') && !DISPERSIONS.contains(&key.as_str()) {
            let message = format!(
                "unknown dispersion; allowed: {}, or one of them .<link> (.<joint> for origin)",
                DISPERSIONS.join(", ")
            );
            ck.refuse(field, message);
        } else if !(value >= 0.0) || !value.is_finite() {
            ck.refuse(field, format!("must be a finite number >= 0 (got {value})"));
        }
    }
    let (base, tip) = (spec.base_link.as_deref(), spec.tip_link.as_deref());
    let chain = match crate::serial::Chain::from_urdf_locking(text, base, tip, &spec.locked) {
        Ok(chain) => chain,
        Err(e) => {
            refuse_serial(ck, &e);
            return None;
        }
    };
    let gear = match &spec.gear {
        None => None,
        Some(given) => {
            let gear = ck.vector("mechanism.gear", given, chain.dof());
            for (i, g) in gear.iter().flatten().enumerate() {
                if !(*g > 0.0) {
                    ck.refuse(format!("mechanism.gear[{i}]"), format!("must be > 0 (got {g})"));
                }
            }
            gear
        }
    };
    let damping = match &spec.damping {
        None => None,
        Some(given) => {
            let damping = ck.vector("mechanism.damping", given, chain.dof());
            for (i, d) in damping.iter().flatten().enumerate() {
                // `vector` has refused what is not finite.
                if !(*d >= 0.0) {
                    ck.refuse(
                        format!("mechanism.damping[{i}]"),
                        format!("must be a finite number >= 0 (N m s/rad or N s/m; got {d})"),
                    );
                }
            }
            damping
        }
    };
    if ck.refusals() > errors_before {
        return None;
    }
    let spec = UrdfSpec {
        text: text.clone(),
        path: spec.urdf.clone(),
        // Resolved, so that the plan's own study gives back the same plan.
        base_link: Some(chain.base_link.clone()),
        tip_link: Some(chain.tip_link.clone()),
        gravity: nalgebra::Vector3::from_column_slice(&gravity?),
        gear: Some(gear.unwrap_or_else(|| chain.joints.iter().map(|j| j.gear).collect())),
        damping: Some(damping.unwrap_or_else(|| chain.joints.iter().map(|j| j.damping).collect())),
        // Every locked joint's position, chosen or not, so that the plan's study says them all
        // (a mimic joint's follows from its leader's).
        locked: chain.locked.iter().filter(|j| j.mimics.is_none()).map(|j| (j.name.clone(), j.position)).collect(),
        dispersions: urdf::dispersions(dispersion),
    };
    Urdf::new(spec).map_err(|e| refuse_serial(ck, &e)).ok()
}

/// A refused URDF robot, under the field it concerns.
fn refuse_serial(ck: &mut Checker, e: &SerialError) {
    let message = e.naming("mechanism.base_link", "mechanism.tip_link");
    let field = match e {
        SerialError::Value { field, reason } => {
            ck.refuse(format!("uncertainty.parametric.dispersion.{}", cut(field)), reason.clone());
            return;
        }
        SerialError::Locked { joint, reason } => {
            ck.refuse(format!("mechanism.locked.{}", cut(joint)), reason.clone());
            return;
        }
        SerialError::Structure(m)
            if m.starts_with("unknown base link") || m.contains("with base_link") || m.starts_with("no link hangs") =>
        {
            "mechanism.base_link"
        }
        SerialError::Structure(m) if m.contains("tip link") || m.contains("tip_link") => "mechanism.tip_link",
        _ => "mechanism.urdf",
    };
    ck.refuse(field, message);
}

/// The task on `kind` (`None`: the mechanism was refused, and only what
/// holds for every mechanism is judged), with `robot`'s nominal parameters
/// when its poses can be judged.
fn check_task(
    ck: &mut Checker,
    spec: &TaskSpec,
    spec_kind: Option<&str>,
    kind: Option<&AnyMechanism>,
    robot: Option<&[f64]>,
    limits: &Limits,
) -> Option<Task> {
    let errors_before = ck.refusals();
    // The study's own word, whether or not its robot was accepted.
    let serial = spec_kind == Some(URDF);
    let pose = |ck: &mut Checker, field: &str, given: &Option<Vec<f64>>, default: fn(&AnyMechanism) -> Vec<f64>| {
        let kind = kind?;
        let n = kind.dof();
        if serial && given.is_none() {
            let joints = kind.coordinates().join(", ");
            ck.refuse(field, format!("required for a URDF robot: {n} joint positions, in order {joints}"));
            return None;
        }
        let v = given.clone().unwrap_or_else(|| default(kind));
        let v = ck.vector(field, &Numbers::List(v), n)?;
        if let Some(reason) = robot.and_then(|nominal| kind.pose_refusal(nominal, &v)) {
            ck.refuse(field, reason);
        }
        Some(v)
    };
    // A URDF robot's coordinates are its joints: the study calls them q.
    let (z0_field, z_end_field) = if serial { ("task.q0", "task.q_end") } else { ("task.z0", "task.z_end") };
    let z0 = pose(ck, z0_field, &spec.z0, |k| k.default_z0());
    let z_end = pose(ck, z_end_field, &spec.z_end, |k| k.default_z_end());
    let dt = spec.dt.unwrap_or(defaults::DT);
    let t_end = spec.t_end.unwrap_or(defaults::T_END);
    let mut steps = 0;
    if ck.finite("task.dt", dt) && ck.finite("task.t_end", t_end) {
        if !(dt > 0.0) {
            ck.refuse("task.dt", format!("must be > 0 s (got {dt})"));
        } else if t_end < dt {
            ck.refuse("task.t_end", format!("must be at least task.dt = {dt} s (got {t_end})"));
        } else {
            let k = (t_end / dt + 1e-9).floor();
            if k > limits.max_steps as f64 {
                ck.refuse(
                    "task.t_end",
                    format!("t_end / dt gives {k} steps; at most {} are allowed", limits.max_steps),
                );
            } else {
                steps = k as usize;
            }
        }
    }
    let trajectory = match spec.trajectory.as_deref().unwrap_or("quintic") {
        "quintic" => {
            let duration = spec.duration.unwrap_or(defaults::DURATION);
            if ck.finite("task.duration", duration) && !(duration > 0.0) {
                ck.refuse("task.duration", format!("must be > 0 s (got {duration})"));
            }
            Trajectory::Quintic { duration }
        }
        "step" => Trajectory::Step,
        other => {
            ck.refuse("task.trajectory", format!("unknown value {}; allowed: quintic, step", quoted(other)));
            Trajectory::Step
        }
    };
    let gains = |ck: &mut Checker, field: &str, given: &Option<Numbers>, default: f64| {
        let n = kind?.dof();
        let v = ck.vector(field, given.as_ref().unwrap_or(&Numbers::Scalar(default)), n)?;
        for (i, g) in v.iter().enumerate() {
            if *g < 0.0 {
                ck.refuse(format!("{field}[{i}]"), format!("must be >= 0 (got {g})"));
            }
        }
        Some(v)
    };
    let kp = gains(ck, "task.kp", &spec.kp, defaults::KP);
    let kd = gains(ck, "task.kd", &spec.kd, defaults::KD);
    let default = if serial { Controller::PdGravity } else { Controller::Pd };
    let controller =
        ck.choice("task.controller", spec.controller.as_deref(), default, &Controller::ALL, Controller::name);
    if let Some(kind) = kind.filter(|_| !serial)
        && controller != Controller::Pd
    {
        let message = format!(
            "the {} is a horizontal built-in mechanism and runs the paper's law only; allowed: {}",
            kind.name(),
            Controller::Pd.name()
        );
        ck.refuse("task.controller", message);
    }
    // Serial robots' light, damped joints are stiff: the implicit step holds them at the default dt.
    let default = if serial { Integrator::LinearImplicitEuler } else { Integrator::SemiImplicitEuler };
    let integrator =
        ck.choice("task.integrator", spec.integrator.as_deref(), default, &Integrator::ALL, Integrator::name);
    let max_rate = spec.max_rate.unwrap_or(defaults::MAX_RATE);
    if ck.finite("task.max_rate", max_rate) && !(max_rate > 0.0) {
        ck.refuse("task.max_rate", format!("must be > 0 (rad/s or m/s; got {max_rate})"));
    }
    let torque_limit = spec.torque_limit.as_ref().zip(kind).map(|(given, kind)| check_torque_limit(ck, given, kind));
    if ck.refusals() > errors_before {
        return None;
    }
    Some(Task {
        z0: z0?,
        z_end: z_end?,
        t_end,
        dt,
        steps,
        trajectory,
        kp: kp?,
        kd: kd?,
        controller,
        integrator,
        max_rate,
        torque_limit: torque_limit.flatten(),
    })
}

/// The per-coordinate torque limits `given` names, or `None` with its refusals.
fn check_torque_limit(ck: &mut Checker, given: &TorqueLimit, kind: &AnyMechanism) -> Option<Vec<f64>> {
    const FIELD: &str = "task.torque_limit";
    let values = match given {
        TorqueLimit::Named(name) if name == URDF => {
            let AnyMechanism::Urdf(robot) = kind else {
                let message =
                    format!("\"{URDF}\" applies only to mechanism.kind = \"{URDF}\"; give the limits as numbers");
                ck.refuse(FIELD, message);
                return None;
            };
            let joints = &robot.description().chain.joints;
            let missing: Vec<&str> = joints.iter().filter(|j| j.effort.is_none()).map(|j| j.name.as_str()).collect();
            if !missing.is_empty() {
                let message = format!(
                    "\"{URDF}\": the file gives no effort limit for joint(s) {}; give the limits as numbers",
                    missing.join(", ")
                );
                ck.refuse(FIELD, message);
                return None;
            }
            // The file limits the joint's torque B τ; the law commands τ.
            joints.iter().map(|j| j.effort.unwrap_or(f64::INFINITY) / j.gear).collect()
        }
        TorqueLimit::Named(other) => {
            let message =
                format!("unknown value {}; allowed: \"{URDF}\", a number or one per coordinate", quoted(other));
            ck.refuse(FIELD, message);
            return None;
        }
        TorqueLimit::Values(numbers) => ck.vector(FIELD, numbers, kind.dof())?,
    };
    let mut ok = true;
    for (i, limit) in values.iter().enumerate() {
        if !(*limit > 0.0) {
            ck.refuse(format!("{FIELD}[{i}]"), format!("must be > 0 (N m or N; got {limit})"));
            ok = false;
        }
    }
    ok.then_some(values)
}

fn check_parametric(ck: &mut Checker, spec: &ParametricSpec, kind: Option<&AnyMechanism>) -> Parametric {
    let resample = ck.choice(
        "uncertainty.parametric.resample",
        Resample::spelled(spec.resample.as_deref()),
        Resample::EveryStep,
        &Resample::ALL,
        Resample::name,
    );
    let max_redraws =
        ck.count("uncertainty.parametric.max_redraws", spec.max_redraws.unwrap_or(defaults::MAX_REDRAWS), 0, 1_000_000);
    // Parameter names belong to one mechanism: none to judge them by without it.
    let Some(kind) = kind else { return Parametric { resample, max_redraws, std: Vec::new() } };
    let mut std = kind.std_values();
    apply_overrides(ck, "uncertainty.parametric.std", kind, &spec.std, &mut std);
    for (def, range) in groups(kind) {
        for (i, s) in std[range].iter().enumerate() {
            if *s < 0.0 {
                ck.refuse(
                    format!("uncertainty.parametric.std.{}[{i}]", def.name),
                    format!("must be >= 0 {} (got {s})", def.unit),
                );
            }
        }
    }
    Parametric { resample, max_redraws, std }
}

fn check_random_matrix(ck: &mut Checker, spec: &RandomMatrixSpec, kind: Option<&AnyMechanism>) -> RandomMatrix {
    let ensemble = ck.choice(
        "uncertainty.random_matrix.ensemble",
        spec.ensemble.as_deref(),
        Ensemble::Optimal,
        &Ensemble::ALL,
        Ensemble::name,
    );
    let resample = ck.choice(
        "uncertainty.random_matrix.resample",
        Resample::spelled(spec.resample.as_deref()),
        Resample::EveryStep,
        &Resample::ALL,
        Resample::name,
    );
    // The bound depends on the size n of the matrices.
    let limit = kind.map(|k| ensemble.sigma_limit(k.dof()));
    let mut schedule = |name: &str, given: &Option<Sigma>| {
        let field = format!("uncertainty.random_matrix.{name}");
        let in_range = |ck: &mut Checker, field: &str, s: f64| {
            if !ck.finite(field, s) {
                return;
            }
            match limit {
                Some(limit) if !(0.0..limit).contains(&s) => ck.refuse(
                    field,
                    format!("must satisfy 0 <= sigma < {limit:.4} for the {} ensemble (got {s})", ensemble.name()),
                ),
                None if !(s >= 0.0) => ck.refuse(field, format!("must be >= 0 (got {s})")),
                _ => {}
            }
        };
        match given.clone().unwrap_or(Sigma::Calibrated) {
            Sigma::Calibrated => Schedule::Calibrated,
            Sigma::Constant(s) => {
                in_range(ck, &field, s);
                Schedule::Constant(s)
            }
            Sigma::Table(rows) if rows.len() > bounds::MAX_TABLE_ROWS => {
                let message = format!("a table has at most {} rows (got {})", bounds::MAX_TABLE_ROWS, rows.len());
                ck.refuse(&field, message);
                Schedule::Constant(0.0)
            }
            Sigma::Table(rows) => {
                if rows.is_empty() {
                    ck.refuse(&field, "a table needs at least one [t, sigma] row");
                }
                for (i, [t, s]) in rows.iter().enumerate() {
                    let row = format!("{field}[{i}]");
                    if ck.finite(&row, *t) && i > 0 && !(*t > rows[i - 1][0]) {
                        ck.refuse(&row, format!("t must be strictly increasing (got {t} after {})", rows[i - 1][0]));
                    }
                    in_range(ck, &row, *s);
                }
                Schedule::Table(rows)
            }
        }
    };
    let sigma_m = schedule("sigma_m", &spec.sigma_m);
    let sigma_c = schedule("sigma_c", &spec.sigma_c);
    let sigma_e = schedule("sigma_e", &spec.sigma_e);
    let sigma_g = match kind {
        Some(kind) if !kind.has_gravity() => {
            // Without gravity a zero dispersion is the only one that means anything.
            if spec.sigma_g.as_ref().is_some_and(|s| *s != Sigma::Constant(0.0)) {
                let message = format!("the {} has no gravity term; only 0 is allowed", kind.name());
                ck.refuse("uncertainty.random_matrix.sigma_g", message);
            }
            None
        }
        // A refused mechanism may well have gravity: the schedule is judged alone.
        _ => Some(schedule("sigma_g", &spec.sigma_g)),
    };
    if resample == Resample::OncePerSample {
        let held = [("sigma_m", &sigma_m), ("sigma_c", &sigma_c), ("sigma_e", &sigma_e)];
        let held = held.into_iter().chain(sigma_g.as_ref().map(|g| ("sigma_g", g)));
        for (name, schedule) in held.filter(|(_, s)| !matches!(s, Schedule::Constant(_))) {
            ck.refuse(
                format!("uncertainty.random_matrix.{name}"),
                format!(
                    "must be a constant with resample = \"once_per_sample\": a germ held for the whole run has one \
                     dispersion (got {})",
                    match schedule {
                        Schedule::Table(_) => "a table",
                        _ => "\"calibrated\"",
                    }
                ),
            );
        }
    }
    RandomMatrix { ensemble, resample, sigma_m, sigma_c, sigma_e, sigma_g }
}

/// The calibration pass; `n` is the mechanism's coordinate count (`None`
/// for a refused mechanism, whose sigma bound is unknown).
fn check_calibration(
    ck: &mut Checker,
    spec: &CalibrationSpec,
    rm: &RandomMatrix,
    n: Option<usize>,
    limits: &Limits,
) -> Calibration {
    let samples = ck.count(
        "uncertainty.calibration.samples",
        spec.samples.unwrap_or(defaults::CALIBRATION_SAMPLES),
        2,
        limits.max_samples,
    );
    let limit = n.map(|n| rm.ensemble.sigma_limit(n));
    let sigma_max = spec.sigma_max.unwrap_or(limit.map_or(defaults::SIGMA_MAX, |l| defaults::SIGMA_MAX.min(l)));
    if ck.finite("uncertainty.calibration.sigma_max", sigma_max) {
        match limit {
            Some(limit) if !(sigma_max > 0.0 && sigma_max < limit) => ck.refuse(
                "uncertainty.calibration.sigma_max",
                format!(
                    "must satisfy 0 < sigma_max < {limit:.4} for the {} ensemble (got {sigma_max})",
                    rm.ensemble.name()
                ),
            ),
            None if !(sigma_max > 0.0) => {
                ck.refuse("uncertainty.calibration.sigma_max", format!("must be > 0 (got {sigma_max})"))
            }
            _ => {}
        }
    }
    Calibration { samples: samples as usize, sigma_max }
}

impl Plan {
    /// Steps reported, K + 1 (step 0 and each of the K integration steps).
    pub fn total_steps(&self) -> u64 {
        self.task.steps as u64 + 1
    }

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
