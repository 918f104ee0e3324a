//! The precision target of a study run until precise: the confidence
//! intervals of its statistics and the rule that stops adding samples
//! (docs/model.md, "Run until precise"); the engine's stages run it.
//!
//! A study with a `[precision]` table runs its `samples` as a pilot, then
//! adds samples until, at every step of the target's time range, each chosen
//! statistic's confidence interval is at most the target wide, or the
//! budget is spent. Three facts shape this module:
//!
//! - **The intervals must hold for the samples rmuq draws**, which are not
//!   normal: the mean's is the normal interval with the sample standard
//!   deviation (the central limit theorem), the quantiles' are
//!   distribution-free order-statistic intervals (exact for any continuous
//!   law, conservative otherwise), and the standard deviation's is Bonett's
//!   kurtosis-adjusted log interval, which does not assume normal samples.
//! - **Looking at the intervals while adding samples spends confidence.**
//!   The decision is taken only on a grid of check points fixed by the
//!   study before anything runs ([`Precision::grid`]), and each check's
//!   intervals are at level `1 - (1 - confidence) / checks` (Bonferroni), so
//!   whichever check stops the run, the interval it reports holds the truth
//!   with at least the promised probability.
//! - **The decision must be the same on any number of threads and
//!   servers**: every function here reads the values of samples `[0, n)`
//!   in sample order and nothing else.
//!
//! The intervals are pointwise: each step's interval covers that step's
//! statistic at the promised level (a band over all steps at once would cost
//! `(z(α/2m) / z(α/2))²` times the samples for `m` steps).

use std::ops::Range;

use serde::Serialize;

use crate::statistic::Statistic;
use crate::stats::{Summary, quantiles};

/// What a check estimates at one step, by the functions of a [`crate::stats::Summary`]
/// (so with its bits): the quantiles only where one is asked for, since
/// their selection is most of a summary's cost.
struct Estimates {
    mean: f64,
    std: f64,
    /// NaN unless a quantile is asked for.
    quantiles: [f64; 3],
}

impl Estimates {
    /// The estimate of `statistic`, as `stats.csv` reports it.
    fn of(&self, statistic: Statistic) -> f64 {
        match statistic {
            Statistic::Mean => self.mean,
            Statistic::Std => self.std,
            Statistic::P05 => self.quantiles[0],
            Statistic::P50 => self.quantiles[1],
            Statistic::P95 => self.quantiles[2],
            Statistic::Min | Statistic::Max => {
                unreachable!("validation admits only the statistics with an interval ({})", statistic.name())
            }
        }
    }
}

/// A study's precision target, resolved ([`crate::plan`] checks it).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Precision {
    /// The metrics whose statistics must be precise, by name.
    pub metrics: Vec<String>,
    pub statistics: Vec<Statistic>,
    /// Half-width to reach, in the metric's unit (> 0: the floor of a relative target).
    pub absolute: f64,
    /// Half-width to reach relative to `|estimate|`; the larger bound counts.
    pub relative: Option<f64>,
    /// Probability that a final interval holds the truth, whichever check stopped the run.
    pub confidence: f64,
    /// The time range whose steps must reach the target, s.
    pub t: [f64; 2],
    /// Those steps.
    pub steps: Range<u64>,
    /// Samples added at a time: every check point is a whole number of blocks past the pilot.
    pub block: usize,
    /// The budget per series.
    pub max_samples: usize,
}

impl Precision {
    /// The check points, from the pilot's `pilot` samples to the budget:
    /// each adds at least half the samples so far, in whole blocks, so that
    /// there are few checks (each costs confidence) and a run overshoots
    /// the samples it needs by at most about half.
    pub fn grid(&self, pilot: usize) -> Vec<usize> {
        let mut grid = vec![pilot.min(self.max_samples)];
        while let Some(&n) = grid.last().filter(|&&n| n < self.max_samples) {
            let blocks = (n / 2).div_ceil(self.block).max(1);
            grid.push((n + blocks * self.block).min(self.max_samples));
        }
        grid
    }

    /// The samples each stage adds: the pilot `[0, grid[0])`, then
    /// `[grid[i-1], grid[i])` up to each later check point of [`Self::grid`].
    pub fn stages(&self, pilot: usize) -> Vec<Range<usize>> {
        let grid = self.grid(pilot);
        let starts = std::iter::once(0).chain(grid.iter().copied());
        starts.zip(grid.iter().copied()).map(|(start, end)| start..end).collect()
    }

    /// The confidence of each check's intervals: the error the study allows,
    /// split evenly over the `checks` check points.
    pub fn level(&self, checks: usize) -> f64 {
        1.0 - (1.0 - self.confidence) / checks.max(1) as f64
    }

    /// The half-width a statistic estimated at `estimate` must reach.
    pub fn target(&self, estimate: f64) -> f64 {
        self.relative.map_or(self.absolute, |r| self.absolute.max(r * estimate.abs()))
    }
}

/// One statistic of one metric at one step, at one check.
#[derive(Clone, Debug, PartialEq)]
pub struct Assessed {
    pub step: u64,
    /// Index into [`Precision::metrics`].
    pub metric: usize,
    pub statistic: Statistic,
    /// `None` where no sample is running.
    pub estimate: Option<f64>,
    /// The confidence interval `[lower, upper]`; `None` where it is not
    /// bounded yet (too few samples for its level, or none running).
    pub interval: Option<[f64; 2]>,
    pub target: f64,
}

impl Assessed {
    /// Half the interval's length: what the target bounds.
    pub fn half_width(&self) -> Option<f64> {
        self.interval.map(|[lo, hi]| 0.5 * (hi - lo))
    }

    /// Half-width over target; infinite for an unbounded interval.
    pub fn ratio(&self) -> f64 {
        self.half_width().map_or(f64::INFINITY, |h| h / self.target)
    }

    pub fn reached(&self) -> bool {
        self.half_width().is_some_and(|h| h <= self.target)
    }
}

/// What one check found over every step of the target's range.
#[derive(Clone, Debug, PartialEq)]
pub struct Checked {
    /// Every statistic of every target metric at every step, in step order.
    pub assessed: Vec<Assessed>,
    /// All of them within their targets.
    pub reached: bool,
}

impl Checked {
    /// Where the check is furthest from its target (the first of the largest ratios).
    pub fn worst(&self) -> &Assessed {
        let first = &self.assessed[0];
        self.assessed.iter().fold(first, |w, a| if a.ratio() > w.ratio() { a } else { w })
    }
}

/// The check of one series at confidence `level`: `steps` yields, for each
/// step of the target's range in order, the running samples' values of
/// each target metric in sample order (`columns[i]` for `precision.metrics[i]`).
/// The one decision rule, whatever holds the values.
pub fn check<'a>(precision: &Precision, level: f64, steps: impl Iterator<Item = (u64, Vec<&'a [f64]>)>) -> Checked {
    let assessed: Vec<Assessed> = steps.flat_map(|(k, columns)| assess_step(precision, level, k, &columns)).collect();
    assert!(!assessed.is_empty(), "validation keeps a step in the target's range");
    let reached = assessed.iter().all(Assessed::reached);
    Checked { assessed, reached }
}

/// Every chosen statistic of every target metric at `step` (see [`check`]).
pub fn assess_step(precision: &Precision, level: f64, step: u64, columns: &[&[f64]]) -> Vec<Assessed> {
    let z = normal_quantile(1.0 - (1.0 - level) / 2.0);
    let mut out = Vec::with_capacity(columns.len() * precision.statistics.len());
    let ordered = precision.statistics.iter().any(|s| s.probability().is_some());
    for (metric, values) in columns.iter().enumerate() {
        let mut sorted = if ordered { values.to_vec() } else { Vec::new() };
        let estimates = Summary::moments(values).map(|(extent, std)| Estimates {
            mean: extent.mean,
            std,
            quantiles: if ordered { quantiles(&mut sorted, [0.05, 0.50, 0.95]) } else { [f64::NAN; 3] },
        });
        for &statistic in &precision.statistics {
            let estimate = estimates.as_ref().map(|e| e.of(statistic));
            let interval = estimates.as_ref().and_then(|e| interval(values, &mut sorted, e, statistic, z, level));
            let target = precision.target(estimate.unwrap_or(0.0));
            out.push(Assessed { step, metric, statistic, estimate, interval, target });
        }
    }
    out
}

/// The interval of `statistic` from `values` in sample order (`sorted`:
/// the same values in any order, reordered here).
fn interval(
    values: &[f64],
    sorted: &mut [f64],
    s: &Estimates,
    statistic: Statistic,
    z: f64,
    level: f64,
) -> Option<[f64; 2]> {
    let n = values.len();
    if let Some(p) = statistic.probability() {
        let (l, u) = order_ranks(n, p, 1.0 - level)?;
        return Some([nth(sorted, l - 1), nth(sorted, u - 1)]);
    }
    match statistic {
        Statistic::Mean if n >= 2 => {
            let h = z * s.std / (n as f64).sqrt();
            Some([s.mean - h, s.mean + h])
        }
        Statistic::Std => std_interval(values, s.mean, s.std, z).map(|(lo, hi)| [lo, hi]),
        _ => None,
    }
}

/// The `k`-th smallest (0-based) of `values`, by selection.
fn nth(values: &mut [f64], k: usize) -> f64 {
    *values.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Bonett's interval for the standard deviation: on the log scale of the
/// variance, with the sample kurtosis in the standard error (so heavy
/// tails widen it) and a small-sample factor `c = n / (n - z)`. `None`
/// below 4 samples, where it is not defined.
pub fn std_interval(values: &[f64], mean: f64, std: f64, z: f64) -> Option<(f64, f64)> {
    let n = values.len() as f64;
    if values.len() < 4 || n <= z + 1.0 {
        return None;
    }
    let (mut m2, mut m4) = (0.0, 0.0);
    for &x in values {
        let d = (x - mean) * (x - mean);
        m2 += d;
        m4 += d * d;
    }
    if m2 == 0.0 {
        // Every sample alike (every sample starts at the same pose): no spread to estimate.
        return Some((0.0, 0.0));
    }
    let kurtosis = n * m4 / (m2 * m2);
    let c = n / (n - z);
    let se = c * ((kurtosis - (n - 3.0) / n).max(0.0) / (n - 1.0)).sqrt();
    let variance = c * std * std;
    Some(((variance * (-z * se).exp()).sqrt(), (variance * (z * se).exp()).sqrt()))
}

/// The 1-based ranks `(l, u)` of the order statistics that bound the
/// `p`-quantile of `n` samples with error at most `alpha`: `l` the largest
/// with `P(B < l) <= alpha/2`, `u` the smallest with `P(B >= u) <= alpha/2`,
/// for `B ~ Binomial(n, p)`. `None` when `n` is too small for either.
pub fn order_ranks(n: usize, p: f64, alpha: f64) -> Option<(usize, usize)> {
    if n == 0 {
        return None;
    }
    let half = alpha / 2.0;
    let pmf = binomial_window(n, p);
    // Below the window's start the probability is negligible (under 1e-30).
    let mut below = 0.0;
    let mut l = (pmf.lo >= 1).then_some(pmf.lo);
    for (k, prob) in pmf.iter() {
        // P(B < k + 1) = below + prob: rank k + 1 is allowed while that stays within half.
        below += prob;
        if below <= half {
            l = Some(k + 1);
        } else {
            break;
        }
    }
    let mut above = 0.0;
    let hi = pmf.lo + pmf.probs.len() - 1;
    let mut u = (hi < n).then_some(hi + 1);
    for (k, prob) in pmf.iter().rev() {
        // P(B >= k) = above + prob.
        above += prob;
        if above <= half {
            u = Some(k);
        } else {
            break;
        }
    }
    match (l, u) {
        (Some(l), Some(u)) if l >= 1 && u <= n && l <= u => Some((l, u)),
        _ => None,
    }
}

/// The binomial probabilities `(k, P(B = k))` over the window of `k`
/// where they are not negligible, computed from the mode by ratios.
fn binomial_window(n: usize, p: f64) -> Windowed {
    let mean = n as f64 * p;
    let spread = 14.0 * (mean * (1.0 - p)).sqrt() + 30.0;
    let lo = (mean - spread).floor().max(0.0) as usize;
    let hi = ((mean + spread).ceil() as usize).min(n);
    let mode = ((n as f64 + 1.0) * p).floor().min(n as f64) as usize;
    let ln_mode = ln_choose(n, mode) + mode as f64 * p.ln() + (n - mode) as f64 * (1.0 - p).ln();
    let mut probs = vec![0.0; hi - lo + 1];
    let ratio = p / (1.0 - p);
    let mut ln = ln_mode;
    for k in mode..=hi {
        probs[k - lo] = ln.exp();
        ln += ((n - k) as f64 / (k + 1) as f64 * ratio).ln();
    }
    let mut ln = ln_mode;
    for k in (lo..mode).rev() {
        ln -= ((n - k) as f64 / (k + 1) as f64 * ratio).ln();
        probs[k - lo] = ln.exp();
    }
    Windowed { lo, probs }
}

struct Windowed {
    lo: usize,
    probs: Vec<f64>,
}

impl Windowed {
    fn iter(&self) -> impl DoubleEndedIterator<Item = (usize, f64)> + '_ {
        self.probs.iter().enumerate().map(|(i, &p)| (self.lo + i, p))
    }
}

/// `ln C(n, k)`.
fn ln_choose(n: usize, k: usize) -> f64 {
    ln_gamma(n as f64 + 1.0) - ln_gamma(k as f64 + 1.0) - ln_gamma((n - k) as f64 + 1.0)
}

/// `ln Γ(x)` for `x > 0`: Stirling's series from 10 on (error below 1e-15),
/// the recurrence `Γ(x) = Γ(x + 1) / x` below.
pub fn ln_gamma(x: f64) -> f64 {
    let mut shift = 0.0;
    let mut x = x;
    while x < 10.0 {
        shift -= x.ln();
        x += 1.0;
    }
    let inv = 1.0 / x;
    let inv2 = inv * inv;
    let series = inv * (1.0 / 12.0 - inv2 * (1.0 / 360.0 - inv2 * (1.0 / 1260.0 - inv2 / 1680.0)));
    shift + (x - 0.5) * x.ln() - x + 0.5 * (2.0 * std::f64::consts::PI).ln() + series
}

/// The standard normal quantile `Φ⁻¹(p)` for `0 < p < 1`: Acklam's rational
/// approximation (relative error below 1.2e-9), far finer than any
/// interval needs.
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] =
        [-5.447609879822406e1, 1.615858368580409e2, -1.556989798598866e2, 6.680131188771972e1, -1.328068155288572e1];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    const LOW: f64 = 0.02425;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// What a series' last check found: reported at every check while a study
/// runs, and in `summary.json` at its end.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SeriesPrecision {
    /// Samples the check read (at the end: the samples the series used).
    pub samples: u64,
    /// Every chosen statistic at every step of the range within its target.
    pub reached: bool,
    /// The budget (`max_samples`) stopped the series before it reached the target.
    pub budget_stopped: bool,
    /// Check points taken so far, of `checks` in the grid.
    pub check: u64,
    pub checks: u64,
    /// The confidence of each check's intervals (the study's, spent over the checks).
    pub level: f64,
    /// Where the series is furthest from its target: the step, its time,
    /// the metric and statistic, its estimate (`None`: no sample running),
    /// the half-width (`None`: the interval is not bounded yet) and the target there.
    pub worst_step: u64,
    pub worst_t: f64,
    pub metric: String,
    pub statistic: Statistic,
    pub estimate: Option<f64>,
    pub half_width: Option<f64>,
    pub target: f64,
}

impl SeriesPrecision {
    /// The study's confidence that [`Self::level`] spends over the
    /// `checks` check points ([`Precision::level`] read backwards), to the
    /// twelfth decimal: a study gives it to a few digits.
    pub fn confidence(&self) -> f64 {
        let spent = 1.0 - (1.0 - self.level) * self.checks.max(1) as f64;
        (spent * 1e12).round() / 1e12
    }

    /// Why the level is not the study's confidence, in words: `each
    /// check's intervals at level 0.9944: the confidence 0.95 spent over 9
    /// checks`.
    pub fn level_spent(&self) -> String {
        let level = format!("{:.4}", self.level);
        format!(
            "each check's intervals at level {}: the confidence {} spent over {} checks",
            level.trim_end_matches('0').trim_end_matches('.'),
            self.confidence(),
            self.checks
        )
    }
}

/// Each sample's share in a series' robust tracking objective, `integral
/// of mean e_x + weight * integral of std e_x` (docs/model.md, "The
/// difference of two designs"): to first order the objective's error is the
/// mean of `mean[j] + weight * std[j]` over the samples `j`. Kept for a
/// design run until precise, so that two designs' difference has an interval.
#[derive(Clone, Debug, PartialEq)]
pub struct Influence {
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
}

impl Influence {
    /// The influence of the samples whose values at each step are
    /// `columns[k]` (every sample running at every step, in sample order),
    /// at steps `dt` apart, trapezoidal weights over them.
    pub fn of(columns: &[&[f64]], dt: f64) -> Influence {
        let n = columns.first().map_or(0, |c| c.len());
        let (mut mean, mut std) = (vec![0.0; n], vec![0.0; n]);
        let last = columns.len().saturating_sub(1);
        for (k, values) in columns.iter().enumerate() {
            let weight = if k == 0 || k == last { 0.5 * dt } else { dt };
            let m = values.iter().sum::<f64>() / n as f64;
            let var = values.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n.max(2) - 1) as f64;
            let s = var.sqrt();
            for (j, x) in values.iter().enumerate() {
                mean[j] += weight * (x - m);
                // The std's influence, (d² - s²) / 2s; a step without spread has none.
                if s > 0.0 {
                    std[j] += weight * ((x - m) * (x - m) - var) / (2.0 * s);
                }
            }
        }
        Influence { mean, std }
    }

    fn at(&self, weight: f64) -> Vec<f64> {
        self.mean.iter().zip(&self.std).map(|(m, s)| m + weight * s).collect()
    }
}

/// The difference of two designs' objectives with its confidence interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Difference {
    /// Objective of the first design minus that of the second.
    pub estimate: f64,
    pub half_width: f64,
    pub confidence: f64,
    /// Samples the two designs share (the first `min(n_a, n_b)`: common random numbers).
    pub common_samples: u64,
}

/// The interval of `objective_a - objective_b` from the designs' influences
/// at `weight`. The designs ran on the same seed, so their first
/// `min(n_a, n_b)` samples share their random numbers: the difference's
/// variance is `v_a / n_a + v_b / n_b - 2 c m / (n_a n_b)`, with `c` the
/// covariance over the `m` shared samples; that covariance is what common
/// random numbers buy. `None` below 2 shared samples.
pub fn difference(a: (&Influence, f64), b: (&Influence, f64), weight: f64, confidence: f64) -> Option<Difference> {
    let (pa, pb) = (a.0.at(weight), b.0.at(weight));
    let (na, nb) = (pa.len(), pb.len());
    let m = na.min(nb);
    if m < 2 {
        return None;
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let var = |v: &[f64]| {
        let c = mean(v);
        v.iter().map(|x| (x - c) * (x - c)).sum::<f64>() / (v.len() - 1) as f64
    };
    let (ca, cb) = (mean(&pa[..m]), mean(&pb[..m]));
    let cov = pa[..m].iter().zip(&pb[..m]).map(|(x, y)| (x - ca) * (y - cb)).sum::<f64>() / (m - 1) as f64;
    let (na, nb) = (na as f64, nb as f64);
    let variance = (var(&pa) / na + var(&pb) / nb - 2.0 * cov * m as f64 / (na * nb)).max(0.0);
    let z = normal_quantile(1.0 - (1.0 - confidence) / 2.0);
    Some(Difference { estimate: a.1 - b.1, half_width: z * variance.sqrt(), confidence, common_samples: m as u64 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checks_level_says_it_is_the_confidence_spent_over_the_checks() {
        let precision = Precision {
            metrics: vec!["e_x".into()],
            statistics: vec![Statistic::Mean],
            absolute: 1e-5,
            relative: None,
            confidence: 0.95,
            t: [0.0, 1.0],
            steps: 0..10,
            block: 10,
            max_samples: 1000,
        };
        let found = SeriesPrecision {
            samples: 30,
            reached: false,
            budget_stopped: false,
            check: 1,
            checks: 9,
            level: precision.level(9),
            worst_step: 0,
            worst_t: 0.0,
            metric: "e_x".into(),
            statistic: Statistic::Mean,
            estimate: None,
            half_width: None,
            target: 1e-5,
        };
        assert_eq!(found.confidence(), 0.95);
        assert_eq!(
            found.level_spent(),
            "each check's intervals at level 0.9944: the confidence 0.95 spent over 9 checks"
        );
    }

    #[test]
    fn the_normal_quantile_matches_its_tables() {
        for (p, z) in [(0.975, 1.959963984540054), (0.995, 2.5758293035489), (0.9995, 3.2905267314919), (0.5, 0.0)] {
            assert!((normal_quantile(p) - z).abs() < 1e-8, "{p}: {}", normal_quantile(p));
            assert!((normal_quantile(1.0 - p) + z).abs() < 1e-8);
        }
        assert!((normal_quantile(1e-6) + 4.753424308822899).abs() < 1e-7);
    }

    #[test]
    fn ln_gamma_matches_factorials() {
        let mut factorial = 1.0f64;
        for n in 1..30 {
            factorial *= n as f64;
            assert!((ln_gamma(n as f64 + 1.0) - factorial.ln()).abs() < 1e-12, "{n}");
        }
        // The series' first omitted term, 1/(1188 x^9), is below 6e-13 from x = 10.5 on.
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
    }

    #[test]
    fn order_ranks_spend_at_most_alpha_and_no_less_than_they_must() {
        // Exact binomial tails by summing every term, for a small n.
        let tail = |n: usize, p: f64, below: usize| -> f64 {
            (0..below)
                .map(|k| ln_choose(n, k) + k as f64 * p.ln() + (n - k) as f64 * (1.0 - p).ln())
                .map(f64::exp)
                .sum()
        };
        for (n, p, alpha) in [(100, 0.05, 0.05), (200, 0.5, 0.01), (1000, 0.95, 0.001), (60, 0.5, 0.05)] {
            let (l, u) = order_ranks(n, p, alpha).unwrap();
            assert!(tail(n, p, l) <= alpha / 2.0 && tail(n, p, l + 1) > alpha / 2.0, "{n} {p}: l = {l}");
            let upper = |u: usize| 1.0 - tail(n, p, u);
            assert!(upper(u) <= alpha / 2.0 + 1e-12 && upper(u - 1) > alpha / 2.0, "{n} {p}: u = {u}");
        }
        // Too few samples to bound the 5 % quantile from below at 99 %.
        assert_eq!(order_ranks(50, 0.05, 0.01), None);
    }

    #[test]
    fn the_grid_grows_by_half_in_whole_blocks_up_to_the_budget() {
        let p = Precision {
            metrics: vec!["e_x".into()],
            statistics: vec![Statistic::Mean],
            absolute: 1e-3,
            relative: None,
            confidence: 0.95,
            t: [0.0, 1.0],
            steps: 0..10,
            block: 100,
            max_samples: 2000,
        };
        assert_eq!(p.grid(100), [100, 200, 300, 500, 800, 1200, 1800, 2000]);
        assert_eq!(p.grid(2000), [2000]);
        assert_eq!(p.stages(100)[..3], [0..100, 100..200, 200..300]);
        assert_eq!(p.stages(100).last(), Some(&(1800..2000)));
        assert!((p.level(8) - (1.0 - 0.05 / 8.0)).abs() < 1e-15);
    }
}
