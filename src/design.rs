//! Batches of design points: one base study, many variants of a few fields,
//! all run with common random numbers.
//!
//! A design-optimisation loop compares designs (gains, a link length, a
//! dispersion) by their statistics. Comparing them on the *same* random
//! streams removes the Monte Carlo noise from the differences, so a design
//! here may change any field of the study except the seed, and every design
//! of a batch draws exactly the numbers its own single run would draw: the
//! result of design `k` equals, bit for bit, [`crate::run`] of the study
//! [`Design::apply`] makes.
//!
//! This is the one place where the override rule lives (a dotted path into
//! the study file, the value type-checked by the study's own reader, then
//! the whole study validated by [`crate::validate`]), so that every front
//! end (Python, the server, the command line) refuses a bad design with the
//! same words: `designs[3].task.kp: ...`.

use std::sync::atomic::AtomicBool;

use rayon::ThreadPool;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;

use crate::engine::{RunError, RunOptions, Update, Wants, run, run_precise};
use crate::plan::Plan;
use crate::precision::{self, Difference, Influence};
use crate::statistic::Statistic;
use crate::stats::{E_PHI, E_Q, E_X};
use crate::stats::{Series, Window};
use crate::study::Study;
use crate::summary::{RunSummary, SeriesSummary};
use crate::validate::{FieldError, InvalidStudy, Limits, validate};

/// One design point: values for some fields of the base study.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Design {
    /// `(dotted field, value)` pairs, applied in order: `("task.kp", [20, 20, 20, 20])`,
    /// `("mechanism.parameters.l1", 0.52)`. A value is written as in the
    /// study file (a number, an array, a string, a table).
    pub overrides: Vec<(String, Value)>,
}

/// Fields a design may not set, and why.
const FIXED: [(&str, &str); 1] =
    [("seed", "every design of a batch runs on the base study's seed (common random numbers); set it in the study")];

impl Design {
    /// A design from `(field, value)` pairs.
    pub fn new<S: Into<String>>(overrides: impl IntoIterator<Item = (S, Value)>) -> Design {
        Design { overrides: overrides.into_iter().map(|(k, v)| (k.into(), v)).collect() }
    }

    /// The base study with this design's fields set. Each refusal names the
    /// field as written (`task.kp`); [`prepare`] adds the design's index.
    pub fn apply(&self, base: &Study) -> Result<Study, FieldError> {
        let mut study = base.clone();
        for (field, value) in &self.overrides {
            if let Some((_, why)) = FIXED.iter().find(|(f, _)| *f == field.as_str()) {
                return Err(FieldError { field: field.clone(), message: why.to_string() });
            }
            study = set(&study, field, value)?;
        }
        Ok(study)
    }
}

/// A study from a tree of fields (a study file read as JSON, or a Python
/// dict), each refusal naming its field by its dotted path. Every leaf is
/// set on its own, by the same rule as a design's override, so an unknown
/// name or a wrong type is named where it is, which a whole-document reader
/// cannot do; all refusals are collected.
pub fn study_from_tree(tree: &Value) -> Result<Study, InvalidStudy> {
    let Value::Object(_) = tree else {
        return Err(InvalidStudy(vec![FieldError {
            field: "study".into(),
            message: "expected a table of fields".into(),
        }]));
    };
    let mut leaves = Vec::new();
    collect_leaves(tree, Vec::new(), &mut leaves);
    let mut study = Study::default();
    let mut errors = Vec::new();
    for (path, value) in leaves {
        match set_keys(&study, &path, value) {
            Ok(next) => study = next,
            Err(e) => errors.push(e),
        }
    }
    if errors.is_empty() { Ok(study) } else { Err(InvalidStudy(errors)) }
}

/// The leaves of a tree under their keys, each key as the tree has it: a
/// key may itself hold dots (`"mass.link1"` of a dispersion map).
fn collect_leaves<'v>(node: &'v Value, path: Vec<&'v str>, leaves: &mut Vec<(Vec<&'v str>, &'v Value)>) {
    match node {
        Value::Object(map) if !map.is_empty() => {
            for (key, child) in map {
                collect_leaves(child, [path.as_slice(), &[key.as_str()]].concat(), leaves);
            }
        }
        // An empty table sets nothing, as in a study file.
        Value::Object(_) => {}
        _ => leaves.push((path, node)),
    }
}

/// `study` with the field at the dotted `path` set to `value`.
fn set(study: &Study, path: &str, value: &Value) -> Result<Study, FieldError> {
    let keys: Vec<&str> = path.split('.').collect();
    if keys.iter().any(|k| k.is_empty()) {
        let message = "expected a dotted field name such as `task.kp`".into();
        return Err(FieldError { field: path.to_string(), message });
    }
    set_keys(study, &keys, value)
}

/// `study` with the field under `keys` set to `value`.
fn set_keys(study: &Study, keys: &[&str], value: &Value) -> Result<Study, FieldError> {
    let refuse = |message: String| FieldError { field: keys.join("."), message };
    let mut tree = serde_json::to_value(study).expect("a study always serializes");
    let mut node = &mut tree;
    for (depth, key) in keys.iter().enumerate() {
        let Value::Object(map) = node else {
            return Err(refuse(format!("`{}` is a value, not a table", keys[..depth].join("."))));
        };
        node = map.entry(key.to_string()).or_insert_with(|| Value::Object(Default::default()));
    }
    *node = value.clone();
    // The study's own reader is the type check: unknown names and wrong types
    // are refused exactly as in a study file, a near name suggested alike.
    serde_json::from_value(tree).map_err(|e| refuse(crate::parse::explain(&e.to_string())))
}

/// The plans of a batch: each design applied to `base` and validated.
///
/// The base study is checked first, its refusals named as in the study
/// file; then every design, its refusals named `designs[k].field`. Nothing
/// runs unless all are valid, and every refusal is reported at once.
pub fn prepare(base: &Study, designs: &[Design], limits: &Limits) -> Result<Vec<Plan>, InvalidStudy> {
    validate(base, limits)?;
    let mut errors = Vec::new();
    let mut plans = Vec::with_capacity(designs.len());
    for (k, design) in designs.iter().enumerate() {
        let named = |e: FieldError| FieldError { field: format!("designs[{k}].{}", e.field), message: e.message };
        match design.apply(base).map_err(|e| InvalidStudy(vec![e])).and_then(|s| validate(&s, limits)) {
            Ok(plan) => plans.push(plan),
            Err(InvalidStudy(refused)) => errors.extend(refused.into_iter().map(named)),
        }
    }
    if errors.is_empty() { Ok(plans) } else { Err(InvalidStudy(errors)) }
}

/// What one design's run gives: its summary (whose series carry the
/// figures an objective is made of: the integrals of the mean and the std of
/// e_x, the finals, the lost samples) and, when asked for, every window.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evaluation {
    /// The run's `summary.json`.
    pub summary: RunSummary,
    /// Every window of statistics (only when the batch keeps them).
    #[serde(skip)]
    pub windows: Option<Vec<Window>>,
    /// A design run until precise: each series' samples' shares in its
    /// objective (series that lost no sample), from which
    /// [`Evaluation::difference`] makes the interval of two designs'
    /// difference. Empty for a fixed sample count.
    #[serde(skip)]
    pub influence: Vec<(Series, Influence)>,
}

impl Evaluation {
    /// `objective(self) - objective(other)` of `series` at `weight` (see
    /// [`objective`]) with its interval at `confidence`: the designs ran with
    /// common random numbers, each to its own sample count, and their shared
    /// samples make the difference more precise than either objective.
    /// `None` unless both ran until precise and the series lost no sample in either.
    pub fn difference(&self, other: &Evaluation, series: Series, weight: f64, confidence: f64) -> Option<Difference> {
        precision::difference(share(self, series, weight)?, share(other, series, weight)?, weight, confidence)
    }
}

/// A design's influence and objective, where both are known and finite.
fn share(e: &Evaluation, series: Series, weight: f64) -> Option<(&Influence, f64)> {
    let influence = e.influence.iter().find(|(s, _)| *s == series).map(|(_, i)| i)?;
    let objective = objective(Some(&e.summary), series, weight);
    objective.is_finite().then_some((influence, objective))
}

/// One design of a batch: its evaluation, or why its run failed
/// ([`RunError::Failed`]). A failure is the design's own, so that one bad
/// design never costs the batch the others' results.
pub type Outcome = Result<Evaluation, RunError>;

/// What a design is scored by: one metric's statistic over a series, whole
/// (its integral over t) or at the final step, plus a weight times the
/// metric's std taken the same way. The default is the robust tracking
/// objective `integral of mean e_x + weight * integral of std e_x`.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    pub series: Series,
    /// A metric the study reports (`e_x`, `track_x`, `tau_max`, ...).
    pub metric: String,
    pub statistic: Statistic,
    /// `Over::Integral`: the trapezoidal integral over t; `Over::Final`: the value at the last step.
    pub over: Over,
    /// The weight of the metric's std, taken as `over` says.
    pub weight: f64,
}

/// How an [`Objective`] takes a statistic over the steps of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Over {
    Integral,
    Final,
}

impl Over {
    pub const ALL: [Over; 2] = [Over::Integral, Over::Final];

    pub fn name(self) -> &'static str {
        match self {
            Over::Integral => "integral",
            Over::Final => "final",
        }
    }

    pub fn from_name(name: &str) -> Option<Over> {
        Self::ALL.into_iter().find(|o| o.name() == name)
    }
}

impl Default for Objective {
    fn default() -> Objective {
        Objective {
            series: Series::RandomMatrix,
            metric: E_X.to_string(),
            statistic: Statistic::Mean,
            over: Over::Integral,
            weight: 0.0,
        }
    }
}

impl Objective {
    /// Refuses a metric that `plan`'s study does not report, or a weight
    /// that is not a finite number, naming the field (`objective.metric`,
    /// `objective.weight`) and what is allowed; before any design runs.
    pub fn check(&self, plan: &Plan) -> Result<(), FieldError> {
        if !plan.metrics.contains(&self.metric) {
            let message =
                format!("{:?} is not a metric this study reports; one of: {}", self.metric, plan.metrics.join(", "));
            return Err(FieldError { field: "objective.metric".into(), message });
        }
        if !self.weight.is_finite() {
            let message = format!("must be a finite number (got {})", self.weight);
            return Err(FieldError { field: "objective.weight".into(), message });
        }
        Ok(())
    }

    /// The objective of one design's summary (`None`: the design's run
    /// failed), and `inf` for a failed design, a series that lost a sample
    /// (docs/model.md, "Lost samples": a figure over the samples that remain
    /// would reward a design for losing the ones that went wrong), one the
    /// design does not run, or a metric it does not report. The one
    /// statement of the rule for every Rust front end.
    pub fn of(&self, summary: Option<&RunSummary>) -> f64 {
        let series = summary.and_then(|s| s.series.iter().find(|s| s.series == self.series));
        let Some(series) = series.filter(|s| s.lost == 0) else { return f64::INFINITY };
        if series.metrics.is_empty() {
            return self.of_older(series);
        }
        let figures = series.metric(&self.metric);
        let taken = match self.over {
            Over::Integral => figures.and_then(|f| f.integral.as_ref()),
            Over::Final => figures.and_then(|f| f.last.as_ref()),
        };
        match taken {
            Some(s) => self.statistic.of(s) + self.weight * s.std,
            None => f64::INFINITY,
        }
    }

    /// [`Objective::of`] a series summary stored before the per-metric
    /// figures were kept: only the mean and std its own fields hold.
    fn of_older(&self, s: &SeriesSummary) -> f64 {
        let (mean, std) = match (self.metric.as_str(), self.over) {
            (E_X, Over::Integral) => (s.e_x_mean_integral, s.e_x_std_integral),
            (E_X, Over::Final) => (s.final_e_x_mean, s.final_e_x_std),
            (E_PHI, Over::Final) => (s.final_e_phi_mean, s.final_e_phi_std),
            (E_Q, Over::Final) => (s.final_e_q_mean, s.final_e_q_std),
            _ => (None, None),
        };
        let value = match self.statistic {
            Statistic::Mean => mean,
            Statistic::Std => std,
            _ => None,
        };
        match (value, std) {
            (Some(value), Some(std)) => value + self.weight * std,
            _ => f64::INFINITY,
        }
    }
}

/// The robust tracking objective of `series` in one design's summary:
/// `integral of mean e_x + weight * integral of std e_x`, [`Objective::of`]
/// with the default metric and statistic.
pub fn objective(summary: Option<&RunSummary>, series: Series, weight: f64) -> f64 {
    Objective { series, weight, ..Objective::default() }.of(summary)
}

/// Designs written as `(dotted field, JSON text)` pairs, as the wire and the
/// Python package carry them; a value that is not JSON is refused as
/// `designs[k].field`, every refusal at once.
pub fn parse(designs: impl IntoIterator<Item = Vec<(String, String)>>) -> Result<Vec<Design>, InvalidStudy> {
    let mut errors = Vec::new();
    let mut parsed = Vec::new();
    for (k, pairs) in designs.into_iter().enumerate() {
        let mut overrides = Vec::with_capacity(pairs.len());
        for (field, text) in pairs {
            match serde_json::from_str(&text) {
                Ok(value) => overrides.push((field, value)),
                Err(e) => errors.push(FieldError {
                    field: format!("designs[{k}].{field}"),
                    message: format!("expected a value written as JSON (20, [20, 20], \"quintic\"): {e}"),
                }),
            }
        }
        parsed.push(Design { overrides });
    }
    if errors.is_empty() { Ok(parsed) } else { Err(InvalidStudy(errors)) }
}

/// Runs every plan of a batch on `pool`, the designs side by side (each
/// design's samples also spread over the pool), and returns their outcomes
/// in order. `full` keeps every design's windows.
///
/// A design whose run fails is reported as its own [`Outcome`] and the
/// others run to their end. Only `cancel` stops the batch as a whole: then
/// the error is the first cancelled design's, as no outcome is complete.
pub fn evaluate(plans: &[Plan], pool: &ThreadPool, cancel: &AtomicBool, full: bool) -> Result<Vec<Outcome>, RunError> {
    let outcomes: Vec<Outcome> =
        pool.install(|| plans.par_iter().map(|plan| evaluate_one(plan, pool, cancel, full)).collect());
    if let Some(&Err(RunError::Cancelled(step))) = outcomes.iter().find(|o| matches!(o, Err(RunError::Cancelled(_)))) {
        return Err(RunError::Cancelled(step));
    }
    Ok(outcomes)
}

fn evaluate_one(plan: &Plan, pool: &ThreadPool, cancel: &AtomicBool, full: bool) -> Outcome {
    let mut windows = full.then(Vec::new);
    let mut influence = Vec::new();
    let mut keep = |w: Window| {
        if let Some(kept) = windows.as_mut() {
            kept.push(w);
        }
    };
    let summary = if plan.precision.is_some() {
        let wants = Wants { pilot: false, influence: true };
        run_precise(plan, pool, cancel, &RunOptions::default(), wants, &mut |update| match update {
            Update::Final(w) => keep(w),
            Update::Influence(i) => influence = i,
            Update::Pilot(_) | Update::Check(_) | Update::Intervals(_) => {}
        })?
    } else {
        run(plan, pool, cancel, &RunOptions::default(), &mut keep)?
    };
    Ok(Evaluation { summary, windows, influence })
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    fn base() -> Study {
        Study::from_toml("samples = 3\n[task]\nt_end = 0.1\n[uncertainty]\nmodel = \"random_matrix\"\n").unwrap()
    }

    #[test]
    fn an_override_sets_the_named_field_and_nothing_else() {
        let design = Design::new([("task.kp", json!([20, 21, 22, 23])), ("mechanism.parameters.l1", json!(0.52))]);
        let study = design.apply(&base()).unwrap();
        let mut want = base();
        want.task.kp = Some(crate::study::Numbers::List(vec![20.0, 21.0, 22.0, 23.0]));
        want.mechanism.parameters.insert("l1".into(), crate::study::Numbers::Scalar(0.52));
        assert_eq!(study, want);
    }

    #[test]
    fn a_later_override_of_the_same_field_wins() {
        let design = Design::new([("task.kd", json!(3)), ("task.kd", json!(4))]);
        assert_eq!(design.apply(&base()).unwrap().task.kd, Some(crate::study::Numbers::Scalar(4.0)));
    }

    #[test]
    fn refusals_name_the_design_and_the_field() {
        let designs = [
            Design::new([("task.kp", json!(20))]),
            Design::new([("task.kpp", json!(20))]),
            Design::new([("task.kp", json!("fast"))]),
            Design::new([("task.dt", json!(-1.0))]),
            Design::new([("seed", json!(5))]),
            Design::new([("samples.x", json!(5))]),
        ];
        let refused = prepare(&base(), &designs, &Limits::default()).unwrap_err().0;
        let fields: Vec<&str> = refused.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(
            fields,
            [
                "designs[1].task.kpp",
                "designs[2].task.kp",
                "designs[3].task.dt",
                "designs[4].seed",
                "designs[5].samples.x"
            ]
        );
        assert!(refused[0].message.contains("unknown field"), "{}", refused[0].message);
        assert!(refused[1].message.contains("invalid type"), "{}", refused[1].message);
        assert!(refused[2].message.contains("got -1"), "{}", refused[2].message);
        assert!(refused[3].message.contains("common random numbers"), "{}", refused[3].message);
    }

    #[test]
    fn a_tree_reads_as_the_same_study_as_its_file() {
        let text = "samples = 4\nseed = 9\n[mechanism.parameters]\nl1 = [0.5, 0.51, 0.5]\n[task]\nkp = 16\n\
                    [uncertainty]\nmodel = \"compare\"\n[uncertainty.random_matrix]\nsigma_m = [[0.0, 0.1], [1.0, 0.2]]\n";
        let tree = json!({"samples": 4, "seed": 9, "mechanism": {"parameters": {"l1": [0.5, 0.51, 0.5]}},
            "task": {"kp": 16}, "uncertainty": {"model": "compare", "random_matrix": {"sigma_m": [[0.0, 0.1], [1.0, 0.2]]}}});
        assert_eq!(study_from_tree(&tree).unwrap(), Study::from_toml(text).unwrap());
    }

    #[test]
    fn a_tree_names_every_refused_field() {
        let tree =
            json!({"samples": "many", "task": {"dtt": 0.1, "kp": [1, "x"]}, "uncertainty": {"model": "compare"}});
        let refused = study_from_tree(&tree).unwrap_err().0;
        let fields: Vec<&str> = refused.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(fields, ["samples", "task.dtt", "task.kp"]);
        assert!(refused[1].message.ends_with("; did you mean `dt`?"), "{}", refused[1].message);
        assert!(study_from_tree(&json!([1])).is_err());
    }

    #[test]
    fn a_tree_reads_dotted_names_nested_or_whole() {
        let text = "[uncertainty.parametric.dispersion]\nmass = 0.1\n\"mass.link1\" = 0.2\n\"com.link2\" = 0.01\n\
                    \"origin.elbow\" = 0.002\n";
        // A whole dotted key is one key of the map, even beside `mass` itself.
        let whole = json!({"uncertainty": {"parametric": {"dispersion":
            {"mass": 0.1, "mass.link1": 0.2, "com.link2": 0.01, "origin.elbow": 0.002}}}});
        let nested = json!({"uncertainty": {"parametric": {"dispersion":
            {"mass": 0.1, "com": {"link2": 0.01}, "origin": {"elbow": 0.002}}}}});
        let mut want = Study::from_toml(text).unwrap();
        assert_eq!(study_from_tree(&whole).unwrap(), want);
        want.uncertainty.parametric.dispersion.remove("mass.link1");
        assert_eq!(study_from_tree(&nested).unwrap(), want);
    }

    #[test]
    fn a_value_that_is_not_json_names_its_design_and_field() {
        let pairs = vec![vec![("task.kp".to_string(), "20".to_string())], vec![("task.kd".into(), "[4, x]".into())]];
        let refused = parse(pairs).unwrap_err().0;
        assert_eq!(refused.len(), 1);
        assert_eq!(refused[0].field, "designs[1].task.kd");
        let ok = parse(vec![vec![("task.kp".to_string(), "[20, 21]".to_string())]]).unwrap();
        assert_eq!(ok[0], Design::new([("task.kp", json!([20, 21]))]));
    }

    #[test]
    fn a_design_that_loses_samples_or_fails_scores_inf_and_the_others_complete() {
        // Design 1 runs the explicit step at the edge of its stability with a
        // large dispersion of M~: its random-matrix samples diverge.
        let diverging =
            [("task.dt", json!(0.0055)), ("task.t_end", json!(1.0)), ("uncertainty.random_matrix.sigma_m", json!(0.9))];
        let designs = [Design::default(), Design::new(diverging), Design::default()];
        let plans = prepare(&base(), &designs, &Limits::default()).unwrap();
        let outcomes = evaluate(&plans, &crate::thread_pool(2), &AtomicBool::new(false), false).unwrap();
        let summaries: Vec<&RunSummary> = outcomes.iter().map(|o| &o.as_ref().unwrap().summary).collect();
        let kept = summaries[0].series.iter().find(|s| s.series == Series::RandomMatrix).unwrap();
        let (mean, std) = (kept.e_x_mean_integral.unwrap(), kept.e_x_std_integral.unwrap());
        assert_eq!(objective(Some(summaries[0]), Series::RandomMatrix, 2.0), mean + 2.0 * std);
        assert_eq!(summaries[0].series, summaries[2].series, "the lost design changed nothing of the others");
        let lost = summaries[1].series.iter().find(|s| s.series == Series::RandomMatrix).unwrap();
        assert_eq!((lost.lost, lost.e_x_mean_integral, lost.e_x_std_integral), (3, None, None));
        assert!(lost.first_lost_step.is_some());
        assert_eq!(objective(Some(summaries[1]), Series::RandomMatrix, 0.0), f64::INFINITY);
        assert_eq!(objective(Some(summaries[0]), Series::Parametric, 0.0), f64::INFINITY, "a series not run");
        assert_eq!(objective(None, Series::RandomMatrix, 0.0), f64::INFINITY, "a failed design");
    }

    #[test]
    fn an_objective_takes_any_metric_and_statistic_whole_or_final() {
        let plans = prepare(&base(), &[Design::default()], &Limits::default()).unwrap();
        let outcomes = evaluate(&plans, &crate::thread_pool(1), &AtomicBool::new(false), false).unwrap();
        let summary = &outcomes[0].as_ref().unwrap().summary;
        let rm = summary.series.iter().find(|s| s.series == Series::RandomMatrix).unwrap();
        let e_phi = rm.metric("e_phi").unwrap();
        let (last, integral) = (e_phi.last.unwrap(), e_phi.integral.unwrap());
        let scored = |statistic, over, weight| {
            let objective = Objective { metric: "e_phi".into(), statistic, over, weight, ..Objective::default() };
            objective.check(&plans[0]).unwrap();
            objective.of(Some(summary))
        };
        assert_eq!(scored(Statistic::P95, Over::Integral, 0.0), integral.p95);
        assert_eq!(scored(Statistic::Max, Over::Final, 2.0), last.max + 2.0 * last.std);
        assert_eq!(scored(Statistic::Mean, Over::Integral, 3.0), integral.mean + 3.0 * integral.std);
        // The default objective is the e_x figures' of old, and a summary
        // stored before the per-metric figures is scored by those alone.
        let old = rm.e_x_mean_integral.unwrap() + 0.5 * rm.e_x_std_integral.unwrap();
        assert_eq!(objective(Some(summary), Series::RandomMatrix, 0.5), old);
        let mut older = summary.clone();
        older.series.iter_mut().for_each(|s| s.metrics.clear());
        assert_eq!(objective(Some(&older), Series::RandomMatrix, 0.5), old);
        let final_phi = Objective { metric: "e_phi".into(), over: Over::Final, weight: 1.0, ..Objective::default() };
        assert_eq!(final_phi.of(Some(&older)), last.mean + last.std);
        assert_eq!(Objective { statistic: Statistic::P95, ..Objective::default() }.of(Some(&older)), f64::INFINITY);
    }

    #[test]
    fn an_objective_of_an_unknown_metric_is_refused_naming_the_field_and_the_metrics() {
        let plan = validate(&base(), &Limits::default()).unwrap();
        let refused = Objective { metric: "e_y".into(), ..Objective::default() }.check(&plan).unwrap_err();
        assert_eq!(refused.field, "objective.metric");
        assert!(refused.message.contains("\"e_y\"") && refused.message.contains(&plan.metrics.join(", ")), "{refused}");
        let refused = Objective { weight: f64::NAN, ..Objective::default() }.check(&plan).unwrap_err();
        assert_eq!(refused.field, "objective.weight");
    }

    #[test]
    fn a_cancelled_batch_is_one_error() {
        let plans = prepare(&base(), &[Design::default(), Design::default()], &Limits::default()).unwrap();
        let cancelled = evaluate(&plans, &crate::thread_pool(1), &AtomicBool::new(true), false);
        assert!(matches!(cancelled, Err(RunError::Cancelled(_))), "{cancelled:?}");
    }

    #[test]
    fn an_invalid_base_is_named_as_in_the_study_file() {
        let mut study = base();
        study.samples = Some(0);
        let refused = prepare(&study, &[Design::default()], &Limits::default()).unwrap_err().0;
        assert_eq!(refused[0].field, "samples");
    }
}
