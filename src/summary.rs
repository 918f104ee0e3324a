//! The end-of-study summary (`summary.json`), built from the windows alone.
//!
//! Because it only reads windows, the same [`Tally`] serves the engine, the
//! server (which stores windows) and a client that watched a stream.
//!
//! Every metric the study reports gets its figures of merit here (its
//! statistics at the last step and their integrals over t, [`MetricFigures`]),
//! keyed by the metric's name, so that an objective may be made of any metric
//! and statistic. The older per-series fields (`final_e_x_mean`,
//! `e_x_mean_integral`, ...) are kept, with the same numbers, for the readers
//! that know only them.

use serde::Serialize;
use serde::ser::{SerializeMap, SerializeStruct, Serializer};

use crate::plan::Plan;
use crate::precision::{Influence, SeriesPrecision};
use crate::statistic::Statistic;
use crate::stats::{E_PHI, E_Q, E_X, Series, Summary, Window};
use crate::study::Study;

/// What `summary.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// The study as run, with every default filled in.
    pub study: Study,
    pub seed: u64,
    /// Steps K (statistics at k = 0 ..= K).
    pub steps: u64,
    pub series: Vec<SeriesSummary>,
    /// Matrix-steps whose calibrated dispersion was clamped to `sigma_max`.
    pub clamped: u64,
    /// Sample evaluations: samples x (K + 1) per series, plus calibration draws x (K + 1).
    pub sample_steps: u64,
    pub wall_seconds: f64,
    pub sample_steps_per_second: f64,
}

/// Per-series results.
///
/// Written to JSON by hand ([`Serialize`] below) for one reason: a field of
/// a metric the mechanism does not report is left out (`final_e_phi_*` for a
/// URDF robot, `final_e_q_*` for the built-ins), while one it reports but
/// that has no value (every sample lost) is `null`, as before.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesSummary {
    pub series: Series,
    pub samples: u64,
    /// Mean and std of e_x (m) and e_phi (rad) at the final step (`None` if
    /// every sample was lost, or the mechanism reports no such metric).
    pub final_e_x_mean: Option<f64>,
    pub final_e_x_std: Option<f64>,
    pub final_e_phi_mean: Option<f64>,
    pub final_e_phi_std: Option<f64>,
    /// Mean and std of e_q (the joint error of a URDF robot, which has no
    /// e_phi) at the final step; absent for the built-ins.
    pub final_e_q_mean: Option<f64>,
    pub final_e_q_std: Option<f64>,
    /// Trapezoidal integral over t of the mean e_x, m s. `None` (null)
    /// where the series lost a sample: an integral over the samples that
    /// remain would reward a design for losing the ones that went wrong.
    pub e_x_mean_integral: Option<f64>,
    /// Trapezoidal integral over t of the std of e_x, m s: with the integral
    /// of the mean, the two halves of a robust tracking objective. `None`
    /// where the series lost a sample.
    pub e_x_std_integral: Option<f64>,
    /// Samples lost by the final step.
    pub lost: u64,
    /// The first step at which the series had lost a sample (`None`: none lost).
    pub first_lost_step: Option<u64>,
    /// Parameter redraws over the whole run.
    pub redraws: u64,
    /// A study run until precise: what the series' last check found (its
    /// `samples` are the series' samples).
    pub precision: Option<SeriesPrecision>,
    /// The figures of every metric the study reports, in the plan's order.
    /// Empty only in a summary from before they were kept (a server's
    /// stored one), which is then written as it was.
    pub metrics: Vec<MetricFigures>,
    /// A study run until precise on a server, for a series that lost no
    /// sample: each sample's share in its robust tracking objective, so
    /// that a client can give two designs' difference its interval. Not
    /// written to `summary.json` (16 bytes per sample).
    pub influence: Option<Influence>,
}

/// One metric's figures of merit over a whole run of one series.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricFigures {
    /// The metric's name, as the plan (and `stats.csv`) names it.
    pub name: String,
    /// Its statistics at the final step; `None` if every sample was lost.
    pub last: Option<Summary>,
    /// The trapezoidal integral over t of each of its statistics (the
    /// metric's unit times s): `integral.std` is the integral of the std.
    /// `None` where the series lost a sample, as for the e_x integrals.
    pub integral: Option<Summary>,
}

impl SeriesSummary {
    /// The figures of the metric `name`, if the study reports it.
    pub fn metric(&self, name: &str) -> Option<&MetricFigures> {
        self.metrics.iter().find(|m| m.name == name)
    }

    /// Whether the summary's fields of `name` (`final_e_phi_*`, ...) are
    /// written: the metric is reported, or, in a summary from before the
    /// per-metric figures, by the rule of then (`e_phi` always, `e_q` when
    /// it has a value).
    fn writes(&self, name: &str, value: Option<f64>) -> bool {
        match self.metrics.is_empty() {
            false => self.metric(name).is_some(),
            true => name == E_PHI || value.is_some(),
        }
    }
}

impl Serialize for SeriesSummary {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut out = serializer.serialize_struct("SeriesSummary", 16)?;
        out.serialize_field("series", &self.series)?;
        out.serialize_field("samples", &self.samples)?;
        out.serialize_field("final_e_x_mean", &self.final_e_x_mean)?;
        out.serialize_field("final_e_x_std", &self.final_e_x_std)?;
        if self.writes(E_PHI, self.final_e_phi_mean) {
            out.serialize_field("final_e_phi_mean", &self.final_e_phi_mean)?;
            out.serialize_field("final_e_phi_std", &self.final_e_phi_std)?;
        }
        if self.writes(E_Q, self.final_e_q_mean) {
            out.serialize_field("final_e_q_mean", &self.final_e_q_mean)?;
            out.serialize_field("final_e_q_std", &self.final_e_q_std)?;
        }
        out.serialize_field("e_x_mean_integral", &self.e_x_mean_integral)?;
        out.serialize_field("e_x_std_integral", &self.e_x_std_integral)?;
        out.serialize_field("lost", &self.lost)?;
        if let Some(step) = self.first_lost_step {
            out.serialize_field("first_lost_step", &step)?;
        }
        out.serialize_field("redraws", &self.redraws)?;
        if !self.metrics.is_empty() {
            out.serialize_field("metrics", &ByName(&self.metrics))?;
        }
        if let Some(precision) = &self.precision {
            out.serialize_field("precision", &Explained::from(precision))?;
        }
        out.end()
    }
}

/// A series' precision as `summary.json` writes it: with the study's
/// `confidence` and, in words, why each check's `level` is above it.
#[derive(Serialize)]
struct Explained<'a> {
    #[serde(flatten)]
    found: &'a SeriesPrecision,
    confidence: f64,
    level_spent: String,
}

impl<'a> From<&'a SeriesPrecision> for Explained<'a> {
    fn from(found: &'a SeriesPrecision) -> Explained<'a> {
        Explained { found, confidence: found.confidence(), level_spent: found.level_spent() }
    }
}

/// The figures of each metric as a JSON object keyed by its name, in the
/// plan's order.
struct ByName<'a>(&'a [MetricFigures]);

impl Serialize for ByName<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for figures in self.0 {
            map.serialize_entry(&figures.name, figures)?;
        }
        map.end()
    }
}

/// `final_<statistic>` for each statistic, then `<statistic>_integral`:
/// the names of the series' own fields (`final_e_x_mean`,
/// `e_x_mean_integral`) with the metric's name taken out.
impl Serialize for MetricFigures {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(2 * Statistic::ALL.len()))?;
        for statistic in Statistic::ALL {
            let value = self.last.as_ref().map(|s| statistic.of(s));
            map.serialize_entry(&format!("final_{}", statistic.name()), &value)?;
        }
        for statistic in Statistic::ALL {
            let value = self.integral.as_ref().map(|s| statistic.of(s));
            map.serialize_entry(&format!("{}_integral", statistic.name()), &value)?;
        }
        map.end()
    }
}

/// Accumulates a [`RunSummary`] from windows, in step order.
#[derive(Clone, Debug)]
pub struct Tally {
    study: Study,
    seed: u64,
    steps: u64,
    samples: u64,
    calibration_draws: u64,
    /// The names of the metrics, in the order of every step's summaries.
    metrics: Vec<String>,
    series: Vec<SeriesSummary>,
    /// Per series and metric, the running integral of each statistic.
    integrals: Vec<Vec<[Trapezoid; 7]>>,
    /// Where `e_x`, `e_phi` and `e_q` are among the mechanism's metrics.
    e_x_at: Option<usize>,
    e_phi_at: Option<usize>,
    e_q_at: Option<usize>,
    clamped: u64,
    /// A study run until precise: what each series reached, with the samples it used.
    precise: Vec<(Series, SeriesPrecision)>,
}

/// A running trapezoidal integral over t of values seen in step order: the
/// one rule for every integral a summary reports.
#[derive(Clone, Copy, Debug, Default)]
pub struct Trapezoid {
    last: Option<(f64, f64)>,
    sum: f64,
}

impl Trapezoid {
    /// Adds the point `(t, y)` and returns the integral so far.
    pub fn add(&mut self, t: f64, y: f64) -> f64 {
        if let Some((t0, y0)) = self.last {
            self.sum += 0.5 * (t - t0) * (y0 + y);
        }
        self.last = Some((t, y));
        self.sum
    }
}

/// Adds each statistic of `at` at time `t` to its integral; the integrals so far.
fn integrate(trapezoids: &mut [Trapezoid; 7], t: f64, at: &Summary) -> Summary {
    let [mean, std, min, max, p05, p50, p95] = std::array::from_fn(|i| trapezoids[i].add(t, Statistic::ALL[i].of(at)));
    Summary { mean, std, min, max, p05, p50, p95 }
}

impl Tally {
    pub fn new(plan: &Plan) -> Tally {
        let calibration_draws = if plan.model.runs_random_matrix() && plan.random_matrix.needs_calibration() {
            plan.calibration.samples as u64
        } else {
            0
        };
        Tally {
            study: plan.study(),
            seed: plan.seed,
            steps: plan.task.steps as u64,
            samples: plan.samples as u64,
            calibration_draws,
            metrics: plan.metrics.clone(),
            series: Vec::new(),
            integrals: Vec::new(),
            e_x_at: plan.metrics.iter().position(|m| m == E_X),
            e_phi_at: plan.metrics.iter().position(|m| m == E_PHI),
            e_q_at: plan.metrics.iter().position(|m| m == E_Q),
            clamped: 0,
            precise: Vec::new(),
        }
    }

    /// Says, before the first window, what each series of a run until
    /// precise reached and so how many samples it used.
    pub fn precise(&mut self, reached: Vec<(Series, SeriesPrecision)>) {
        self.precise = reached;
    }

    pub fn add(&mut self, window: &Window) {
        for step in &window.steps {
            if self.series.is_empty() {
                self.series = step.series.iter().map(|s| self.empty(s.series)).collect();
                self.integrals = vec![vec![Default::default(); self.metrics.len()]; step.series.len()];
            }
            self.clamped += step.sigma.map_or(0, |s| u64::from(s.clamped));
            for ((sum, integrals), s) in self.series.iter_mut().zip(&mut self.integrals).zip(&step.series) {
                sum.lost = s.lost;
                if s.lost > 0 && sum.first_lost_step.is_none() {
                    sum.first_lost_step = Some(step.step);
                }
                sum.redraws += s.redraws;
                let summaries = s.stats.as_ref().map_or(&[][..], |st| st.metrics.as_slice());
                for ((figures, trapezoids), at) in sum.metrics.iter_mut().zip(integrals.iter_mut()).zip(0..) {
                    figures.last = summaries.get(at).copied();
                    figures.integral = match figures.last {
                        Some(last) if s.lost == 0 => Some(integrate(trapezoids, step.t, &last)),
                        _ => None,
                    };
                }
                sum.fill_in(self.e_x_at, self.e_phi_at, self.e_q_at);
            }
        }
    }

    fn empty(&self, series: Series) -> SeriesSummary {
        let figures = |name: &String| MetricFigures { name: name.clone(), last: None, integral: None };
        let precision = self.precise.iter().find(|(s, _)| *s == series).map(|(_, p)| p.clone());
        SeriesSummary {
            series,
            samples: match &precision {
                _ if series == Series::Nominal => 1,
                Some(p) => p.samples,
                None => self.samples,
            },
            precision,
            final_e_x_mean: None,
            final_e_x_std: None,
            final_e_phi_mean: None,
            final_e_phi_std: None,
            final_e_q_mean: None,
            final_e_q_std: None,
            e_x_mean_integral: None,
            e_x_std_integral: None,
            lost: 0,
            first_lost_step: None,
            redraws: 0,
            metrics: self.metrics.iter().map(figures).collect(),
            influence: None,
        }
    }

    pub fn finish(self, wall_seconds: f64) -> RunSummary {
        let evaluations = self.series.iter().map(|s| s.samples).sum::<u64>() + self.calibration_draws;
        let sample_steps = evaluations * (self.steps + 1);
        RunSummary {
            study: self.study,
            seed: self.seed,
            steps: self.steps,
            series: self.series,
            clamped: self.clamped,
            sample_steps,
            wall_seconds,
            sample_steps_per_second: if wall_seconds > 0.0 { sample_steps as f64 / wall_seconds } else { 0.0 },
        }
    }
}

impl SeriesSummary {
    /// The older fields, read from the figures of the metrics at `e_x`,
    /// `e_phi` and `e_q`: the same numbers by construction.
    fn fill_in(&mut self, e_x: Option<usize>, e_phi: Option<usize>, e_q: Option<usize>) {
        let figures = |at: Option<usize>| at.and_then(|i| self.metrics.get(i));
        let last = |at, statistic: Statistic| figures(at).and_then(|f| f.last.as_ref()).map(|s| statistic.of(s));
        let integral =
            |at, statistic: Statistic| figures(at).and_then(|f| f.integral.as_ref()).map(|s| statistic.of(s));
        (self.final_e_x_mean, self.final_e_x_std) = (last(e_x, Statistic::Mean), last(e_x, Statistic::Std));
        (self.final_e_phi_mean, self.final_e_phi_std) = (last(e_phi, Statistic::Mean), last(e_phi, Statistic::Std));
        (self.final_e_q_mean, self.final_e_q_std) = (last(e_q, Statistic::Mean), last(e_q, Statistic::Std));
        (self.e_x_mean_integral, self.e_x_std_integral) =
            (integral(e_x, Statistic::Mean), integral(e_x, Statistic::Std));
    }
}

#[cfg(test)]
mod tests {
    use serde_json::Value;

    use super::*;
    use crate::{Limits, Mechanism, Study, run_to_end};

    const PLANAR2R: &str = include_str!("../examples/robots/planar2r.urdf");

    fn plan(text: &str) -> Plan {
        crate::validate(&Study::from_toml(text).unwrap(), &Limits::default()).unwrap()
    }

    fn urdf(rest: &str) -> Plan {
        plan(&format!(
            "samples = 4\nseed = 2\n{rest}\n[mechanism]\nkind = \"urdf\"\nurdf_text = '''{PLANAR2R}'''\n\
             [task]\nq0 = [0.0, 1.2]\nq_end = [0.6, 0.8]\nt_end = 0.1\n[uncertainty]\nmodel = \"compare\"\n"
        ))
    }

    fn json(summary: &RunSummary) -> Value {
        serde_json::from_str(&crate::report::summary_json(summary)).unwrap()
    }

    /// The trapezoid of one statistic of metric `m` of series `i`, step by step.
    fn trapezoid(windows: &[Window], i: usize, m: usize, statistic: Statistic) -> f64 {
        let mut sum = Trapezoid::default();
        let mut last = 0.0;
        for step in windows.iter().flat_map(|w| &w.steps) {
            let stats = step.series[i].stats.as_ref().unwrap();
            last = sum.add(step.t, statistic.of(&stats.metrics[m]));
        }
        last
    }

    #[test]
    fn every_metric_has_its_final_statistics_and_their_integrals() {
        for plan in [plan("samples = 3\n[task]\nt_end = 0.1\n[uncertainty]\nmodel = \"compare\"\n"), urdf("")] {
            let (windows, summary) = run_to_end(&plan, &crate::thread_pool(2)).unwrap();
            let last_step = windows.last().unwrap().steps.last().unwrap();
            for (i, series) in summary.series.iter().enumerate() {
                let names: Vec<&str> = series.metrics.iter().map(|m| m.name.as_str()).collect();
                assert_eq!(names, plan.metrics, "every metric, in the plan's order");
                for (m, figures) in series.metrics.iter().enumerate() {
                    assert_eq!(figures.last.as_ref(), last_step.series[i].stats.as_ref().map(|s| &s.metrics[m]));
                    let integral = figures.integral.unwrap();
                    for statistic in Statistic::ALL {
                        assert_eq!(statistic.of(&integral), trapezoid(&windows, i, m, statistic), "{}", figures.name);
                    }
                }
                // The older fields are the figures' numbers, bit for bit.
                let e_x = series.metric(E_X).unwrap();
                assert_eq!(series.final_e_x_mean, Some(e_x.last.unwrap().mean));
                assert_eq!(series.final_e_x_std, Some(e_x.last.unwrap().std));
                assert_eq!(series.e_x_mean_integral, Some(e_x.integral.unwrap().mean));
                assert_eq!(series.e_x_std_integral, Some(e_x.integral.unwrap().std));
                let second = series.metric(E_PHI).or(series.metric(E_Q)).unwrap().last.unwrap();
                let (mean, std) = series
                    .final_e_phi_mean
                    .zip(series.final_e_phi_std)
                    .or(series.final_e_q_mean.zip(series.final_e_q_std))
                    .unwrap();
                assert_eq!((mean, std), (second.mean, second.std));
            }
        }
    }

    #[test]
    fn summary_json_keys_each_metric_by_name_and_writes_only_the_mechanism_s_own_fields() {
        let builtin = plan("samples = 2\n[task]\nt_end = 0.05\n");
        let serial = urdf("");
        for (plan, own, other) in [(&builtin, "e_phi", "e_q"), (&serial, "e_q", "e_phi")] {
            let (_, summary) = run_to_end(plan, &crate::thread_pool(1)).unwrap();
            // Written in the plan's order (serde_json's own map sorts them when read).
            let text = crate::report::summary_json(&summary);
            let at: Vec<usize> = plan.metrics.iter().map(|m| text.find(&format!("\"{m}\": {{")).unwrap()).collect();
            assert!(at.is_sorted(), "{:?}: {at:?}", plan.metrics);
            for s in json(&summary)["series"].as_array().unwrap() {
                let s = s.as_object().unwrap();
                assert!(s[&format!("final_{own}_mean")].is_number() && s[&format!("final_{own}_std")].is_number());
                assert!(!s.contains_key(&format!("final_{other}_mean")), "{other} is not {}'s", plan.mechanism.name());
                assert!(!s.contains_key(&format!("final_{other}_std")));
                let metrics = s["metrics"].as_object().unwrap();
                let mut names = plan.metrics.clone();
                names.sort();
                assert_eq!(metrics.keys().collect::<Vec<_>>(), names.iter().collect::<Vec<_>>());
                let e_x = metrics["e_x"].as_object().unwrap();
                assert_eq!(e_x.len(), 14);
                assert_eq!(e_x["final_mean"], s["final_e_x_mean"]);
                assert_eq!(e_x["mean_integral"], s["e_x_mean_integral"]);
                assert_eq!(e_x["std_integral"], s["e_x_std_integral"]);
                assert!(e_x["p95_integral"].is_number() && e_x["final_max"].is_number());
            }
        }
    }

    #[test]
    fn a_study_that_selects_metrics_has_the_figures_and_fields_of_those_alone() {
        let plan = plan("metrics = [\"tau\", \"e_x\"]\nsamples = 2\n[task]\nt_end = 0.05\n");
        let (_, summary) = run_to_end(&plan, &crate::thread_pool(1)).unwrap();
        let series = json(&summary)["series"][0].as_object().unwrap().clone();
        let metrics: Vec<&String> = series["metrics"].as_object().unwrap().keys().collect();
        assert_eq!(metrics, ["e_x", "tau"]);
        assert!(series["final_e_x_mean"].is_number() && series["e_x_std_integral"].is_number());
        assert!(!series.contains_key("final_e_phi_mean") && !series.contains_key("final_e_q_mean"), "{series:?}");
        let objective = crate::design::Objective { metric: "e_phi".into(), ..Default::default() };
        let refused = objective.check(&plan).unwrap_err();
        assert!(refused.message.ends_with("one of: e_x, tau"), "{refused}");
    }

    #[test]
    fn a_lost_sample_leaves_no_integral_and_no_sample_left_no_final() {
        // The slider origin drawn with a 0.5 m std and no redraws: every
        // sample fails to close within the run (tests/it/engine.rs).
        let plan = plan(
            "samples = 40\nseed = 1\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"parametric\"\n\
             [uncertainty.parametric]\nmax_redraws = 0\n[uncertainty.parametric.std]\ngp = 0.5\n",
        );
        let (_, summary) = run_to_end(&plan, &crate::thread_pool(2)).unwrap();
        let par = summary.series.iter().find(|s| s.series == Series::Parametric).unwrap();
        assert_eq!(par.lost, 40);
        assert!(par.metrics.iter().all(|m| m.last.is_none() && m.integral.is_none()));
        let par = json(&summary)["series"][1].clone();
        // A metric the mechanism reports is written as null when it has no value.
        for key in ["final_e_x_mean", "final_e_phi_mean", "final_e_phi_std", "e_x_mean_integral"] {
            assert!(par[key].is_null() && par.as_object().unwrap().contains_key(key), "{key}");
        }
        assert!(par["metrics"]["e_phi"]["final_p95"].is_null() && par["metrics"]["e_phi"]["p95_integral"].is_null());
        let nominal = &summary.series[0];
        assert!(nominal.metrics.iter().all(|m| m.integral.is_some()), "the nominal sample is not lost");
    }

    #[test]
    fn a_summary_without_per_metric_figures_is_written_as_before() {
        let (_, mut summary) = run_to_end(&urdf(""), &crate::thread_pool(1)).unwrap();
        for s in &mut summary.series {
            s.metrics.clear();
        }
        let written = json(&summary);
        let s = written["series"][0].as_object().unwrap();
        assert!(s["final_e_phi_mean"].is_null(), "e_phi was always written");
        assert!(s["final_e_q_mean"].is_number() && !s.contains_key("metrics"));
    }
}
