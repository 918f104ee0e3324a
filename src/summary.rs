//! The end-of-study summary (`summary.json`), built from the windows alone.
//!
//! Because it only reads windows, the same [`Tally`] serves the engine, the
//! server (which stores windows) and a client that watched a stream.

use serde::Serialize;

use crate::plan::Plan;
use crate::precision::SeriesPrecision;
use crate::stats::{E_PHI, E_Q, E_X, Series, Window};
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
#[derive(Clone, Debug, PartialEq, Serialize)]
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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_e_q_mean: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_lost_step: Option<u64>,
    /// Parameter redraws over the whole run.
    pub redraws: u64,
    /// A study run until precise: what the series' last check found (its
    /// `samples` are the series' samples).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub precision: Option<SeriesPrecision>,
}

/// Accumulates a [`RunSummary`] from windows, in step order.
#[derive(Clone, Debug)]
pub struct Tally {
    study: Study,
    seed: u64,
    steps: u64,
    samples: u64,
    calibration_draws: u64,
    series: Vec<SeriesSummary>,
    /// The integrals of the mean and of the std of e_x, per series.
    e_x: Vec<[Trapezoid; 2]>,
    /// Where `e_x` and `e_phi` are among the mechanism's metrics.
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
            series: Vec::new(),
            e_x: Vec::new(),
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
                self.e_x = vec![Default::default(); step.series.len()];
            }
            self.clamped += step.sigma.map_or(0, |s| u64::from(s.clamped));
            for ((sum, [mean, std]), s) in self.series.iter_mut().zip(&mut self.e_x).zip(&step.series) {
                sum.lost = s.lost;
                if s.lost > 0 && sum.first_lost_step.is_none() {
                    sum.first_lost_step = Some(step.step);
                }
                sum.redraws += s.redraws;
                let metrics = s.stats.as_ref().map(|st| st.metrics.as_slice());
                let metric = |i: Option<usize>| metrics.and_then(|m| m.get(i?));
                sum.final_e_x_mean = metric(self.e_x_at).map(|m| m.mean);
                sum.final_e_x_std = metric(self.e_x_at).map(|m| m.std);
                sum.final_e_phi_mean = metric(self.e_phi_at).map(|m| m.mean);
                sum.final_e_phi_std = metric(self.e_phi_at).map(|m| m.std);
                sum.final_e_q_mean = metric(self.e_q_at).map(|m| m.mean);
                sum.final_e_q_std = metric(self.e_q_at).map(|m| m.std);
                if let Some(e_x) = metric(self.e_x_at)
                    && s.lost == 0
                {
                    sum.e_x_mean_integral = Some(mean.add(step.t, e_x.mean));
                    sum.e_x_std_integral = Some(std.add(step.t, e_x.std));
                } else {
                    sum.e_x_mean_integral = None;
                    sum.e_x_std_integral = None;
                }
            }
        }
    }

    fn empty(&self, series: Series) -> SeriesSummary {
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
