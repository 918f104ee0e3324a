//! Per-step statistics over the samples of a series (docs/model.md section 6).
//!
//! The engine hands these out window by window. Every number here is a
//! function of the multiset of sample values at one step, computed in
//! sample order, so it does not depend on how the samples were spread over
//! threads.

use serde::Serialize;

/// The series a study reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Series {
    Nominal,
    Parametric,
    RandomMatrix,
}

impl Series {
    pub const ALL: [Series; 3] = [Series::Nominal, Series::Parametric, Series::RandomMatrix];

    pub fn name(self) -> &'static str {
        match self {
            Series::Nominal => "nominal",
            Series::Parametric => "parametric",
            Series::RandomMatrix => "random_matrix",
        }
    }

    pub fn from_name(name: &str) -> Option<Series> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// The metric whose mean the run summary integrates over time (every
/// mechanism reports a position error of this name; docs/study.md).
pub const E_X: &str = "e_x";
/// The orientation error, summarized where a mechanism reports it.
pub const E_PHI: &str = "e_phi";
/// The joint-error metric of a URDF robot (`|q - q_end|`), which stands
/// where the built-ins report `e_phi` in the summary.
pub const E_Q: &str = "e_q";

/// Summary of one metric over the running samples at one step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub mean: f64,
    /// Sample standard deviation (divisor n - 1; 0 for a single sample).
    pub std: f64,
    pub min: f64,
    pub max: f64,
    /// Quantiles by linear interpolation between order statistics (type 7).
    pub p05: f64,
    pub p50: f64,
    pub p95: f64,
}

impl Summary {
    /// Summarizes `values` (reordered in place); `None` when empty.
    pub fn of(values: &mut [f64]) -> Option<Summary> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let (Extent { mean, min, max }, std) = Summary::moments(values)?;
        let [p05, p50, p95] = quantiles(values, [0.05, 0.50, 0.95]);
        Some(Summary { mean, std, min, max, p05, p50, p95 })
    }

    /// The extent and the standard deviation alone, as [`Summary::of`]
    /// computes them (without the quantiles' selection); `None` when empty.
    pub fn moments(values: &[f64]) -> Option<(Extent, f64)> {
        let n = values.len();
        let extent = Extent::of(values)?;
        let mean = extent.mean;
        let std = if n > 1 {
            (values.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Some((extent, std))
    }
}

/// Mean and range of a diagnostic, for which no quantiles are reported
/// (so none are computed: selection is most of the cost of a [`Summary`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extent {
    pub mean: f64,
    pub min: f64,
    pub max: f64,
}

impl Extent {
    /// In one pass, summing in sample order; `None` when empty.
    pub fn of(values: &[f64]) -> Option<Extent> {
        let mut running = RunningExtent::default();
        running.add(values);
        running.extent()
    }
}

/// An [`Extent`] taken over values that arrive in pieces, in sample order:
/// the same additions in the same order as one pass over them all, so the
/// same bits (a study that adds samples block by block keeps its
/// diagnostics this way instead of holding their values).
#[derive(Clone, Copy, Debug)]
pub struct RunningExtent {
    sum: f64,
    min: f64,
    max: f64,
    len: usize,
}

impl Default for RunningExtent {
    fn default() -> RunningExtent {
        RunningExtent { sum: 0.0, min: f64::INFINITY, max: f64::NEG_INFINITY, len: 0 }
    }
}

impl RunningExtent {
    /// Adds the next values, in sample order.
    pub fn add(&mut self, values: &[f64]) {
        for &x in values {
            self.sum += x;
            self.min = self.min.min(x);
            self.max = self.max.max(x);
        }
        self.len += values.len();
    }

    /// The extent of every value added; `None` when none was.
    pub fn extent(&self) -> Option<Extent> {
        (self.len > 0).then(|| Extent { mean: self.sum / self.len as f64, min: self.min, max: self.max })
    }
}

/// Several quantiles (type 7) of non-empty `values`, for increasing `qs`.
/// Each selection only searches to the right of the previous one, since
/// everything left of it is already smaller. Selection compares integer
/// keys in `f64::total_cmp` order (the values are keyed in place and
/// restored): one integer comparison instead of a float ordering per step
/// of the partition, which is most of the cost of the per-step statistics.
pub fn quantiles<const Q: usize>(values: &mut [f64], qs: [f64; Q]) -> [f64; Q] {
    let key = |x: &f64| x.to_bits() as i64;
    for x in values.iter_mut() {
        *x = f64::from_bits(order_key(*x) as u64);
    }
    let mut from = 0;
    let out = qs.map(|q| {
        let h = (values.len() - 1) as f64 * q;
        let lo = h.floor() as usize;
        let (_, x_lo, upper) = values[from..].select_nth_unstable_by_key(lo - from, key);
        let x_lo = from_key(key(x_lo));
        let frac = h - lo as f64;
        from = lo;
        match upper.iter().map(key).min() {
            Some(next) if frac != 0.0 => x_lo + frac * (from_key(next) - x_lo),
            _ => x_lo,
        }
    });
    for x in values.iter_mut() {
        *x = from_key(key(x));
    }
    out
}

/// An integer ordered as `f64::total_cmp` orders `x`: negative values have
/// their magnitude bits flipped. The map is its own inverse.
fn order_key(x: f64) -> i64 {
    let bits = x.to_bits() as i64;
    bits ^ (((bits >> 63) as u64) >> 1) as i64
}

fn from_key(key: i64) -> f64 {
    f64::from_bits((key ^ (((key >> 63) as u64) >> 1) as i64) as u64)
}

/// The `q` quantile of non-empty `values` (type 7), by selection.
pub fn quantile(values: &mut [f64], q: f64) -> f64 {
    quantiles(values, [q])[0]
}

/// The statistics of one series at one step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SeriesStep {
    pub series: Series,
    /// Samples still running at this step.
    pub n: u64,
    /// Samples lost so far (stopped at an unclosable or non-finite state).
    pub lost: u64,
    /// Parameter redraws made at this step (truncated Gaussian), over all samples.
    pub redraws: u64,
    /// `None` when no sample is running.
    pub stats: Option<StepSummary>,
}

/// Metric summaries and controller diagnostics of the running samples.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepSummary {
    /// One summary per metric of the study's mechanism, in the order of
    /// [`crate::Plan::metrics`].
    pub metrics: Vec<Summary>,
    /// Mean over samples of the 1-norm condition number of the nominal `E~`.
    pub cond_mean: f64,
    pub cond_max: f64,
}

/// The dispersions the random-matrix series used at one step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SigmaStep {
    pub sigma_m: f64,
    pub sigma_c: f64,
    pub sigma_e: f64,
    /// The gravity germ's dispersion; `None` for a mechanism without gravity.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_g: Option<f64>,
    /// How many of the dispersions were clamped to `sigma_max` (calibrated only).
    pub clamped: u32,
}

/// Everything reported at one step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepStats {
    pub step: u64,
    /// `step * dt`, s.
    pub t: f64,
    /// One entry per series the study runs, in [`Series`] order.
    pub series: Vec<SeriesStep>,
    /// Present when the random-matrix series runs.
    pub sigma: Option<SigmaStep>,
}

/// A contiguous run of steps, handed out as soon as it is computed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Window {
    /// Steps in the whole study (K + 1), for progress.
    pub total_steps: u64,
    pub steps: Vec<StepStats>,
    /// Per-sample values of the traced samples (see `RunOptions::trace`).
    #[serde(skip)]
    pub traces: Vec<TracePoint>,
}

impl Window {
    /// First step of the window.
    pub fn first_step(&self) -> u64 {
        self.steps.first().map_or(0, |s| s.step)
    }

    /// One past the last step of the window.
    pub fn end_step(&self) -> u64 {
        self.steps.last().map_or(0, |s| s.step + 1)
    }
}

/// The metrics of one traced sample at one step.
#[derive(Clone, Debug, PartialEq)]
pub struct TracePoint {
    pub series: Series,
    pub sample: u64,
    pub step: u64,
    /// In [`crate::Plan::metrics`] order; `None` once the sample is lost.
    pub values: Option<Vec<f64>>,
}
