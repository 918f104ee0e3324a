//! Variance-based (Sobol) sensitivity indices of one output over groups of
//! inputs, from pick-freeze samples (docs/model.md, section 11).
//!
//! A study that asks which uncertainty matters runs, per base sample j, the
//! closed loop on two independent input sets A_j and B_j and, per group i,
//! on the mixed set A_j^(i) that takes group i's inputs from B_j and the
//! rest from A_j. At one step this module turns those outputs into the
//! first-order index S_i (the share of the variance that group i explains
//! alone) and the total index ST_i (its share with all its interactions),
//! each with an asymptotic interval. Every sum runs in sample order, so
//! the indices are a function of the samples alone, whatever the threads.
//!
//! The estimators: Saltelli et al. (2010) for the first-order variance,
//! V_i = mean_j f(B_j) (f(A_j^(i)) - f(A_j)), and Jansen (1999) for the
//! total, VT_i = mean_j (f(A_j) - f(A_j^(i)))^2 / 2, both over the total
//! variance V = mean_j (f(A_j)^2 + f(B_j)^2) / 2. Outputs are centred on the
//! mean of all A and B values first: the metrics of a study have a mean
//! hundreds of times their spread, and the uncentred product then carries
//! that mean's noise into V_i. Centring changes no expectation (the Jansen
//! term is shift-invariant, and the mean of f(A^(i)) - f(A) is zero). Each
//! index is a ratio of two sample means, x̄/ȳ, and its interval is the delta
//! method's: x̄/ȳ ± z sd(x - (x̄/ȳ) y) / (ȳ √N).
//!
//! This is the estimator alone, a function of numbers; the study field that
//! runs the mixed samples through the engine builds on it.

use crate::precision::normal_quantile;

/// The outputs of one step's pick-freeze samples, each in base-sample order.
#[derive(Clone, Copy, Debug)]
pub struct PickFreeze<'a> {
    /// f(A_j), j = 0 .. N.
    pub a: &'a [f64],
    /// f(B_j).
    pub b: &'a [f64],
    /// Per group i, f(A_j^(i)): A_j with group i's inputs taken from B_j.
    pub mixed: &'a [&'a [f64]],
}

/// An estimate with its interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
}

/// One group's indices at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroupIndices {
    /// First-order index S_i: the variance group i explains alone, over V.
    pub first: Estimate,
    /// Total index ST_i: group i's variance with all its interactions, over V.
    pub total: Estimate,
}

/// The indices of every group at one step.
#[derive(Clone, Debug, PartialEq)]
pub struct Indices {
    /// The output's variance V (centred, over the A and B samples).
    pub variance: f64,
    pub groups: Vec<GroupIndices>,
}

/// Why a step has no indices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Undefined {
    /// Fewer than two base samples: no interval can be told.
    TooFewSamples,
    /// Every A and B output is the same number (at t = 0 every sample
    /// stands on the reference): no variance to share out.
    NoVariance,
}

/// The indices of every group, with intervals at `confidence` (0 < c < 1).
///
/// Panics when the slices' lengths differ: the caller lays them out.
pub fn indices(sample: &PickFreeze<'_>, confidence: f64) -> Result<Indices, Undefined> {
    let n = sample.a.len();
    assert_eq!(sample.b.len(), n, "f(A) and f(B) hold one value per base sample");
    assert!(sample.mixed.iter().all(|m| m.len() == n), "each group's f(A^(i)) holds one value per base sample");
    if n < 2 {
        return Err(Undefined::TooFewSamples);
    }
    let first = sample.a[0];
    if sample.a.iter().chain(sample.b).all(|&v| v == first) {
        return Err(Undefined::NoVariance);
    }
    let centre = (sample.a.iter().sum::<f64>() + sample.b.iter().sum::<f64>()) / (2 * n) as f64;
    let a: Vec<f64> = sample.a.iter().map(|v| v - centre).collect();
    let b: Vec<f64> = sample.b.iter().map(|v| v - centre).collect();
    let y: Vec<f64> = a.iter().zip(&b).map(|(a, b)| 0.5 * (a * a + b * b)).collect();
    let z = normal_quantile(0.5 + 0.5 * confidence);
    let groups = sample
        .mixed
        .iter()
        .map(|mixed| {
            let m: Vec<f64> = mixed.iter().map(|v| v - centre).collect();
            let saltelli: Vec<f64> = (0..n).map(|j| b[j] * (m[j] - a[j])).collect();
            let jansen: Vec<f64> = (0..n).map(|j| 0.5 * (a[j] - m[j]) * (a[j] - m[j])).collect();
            GroupIndices { first: ratio(&saltelli, &y, z), total: ratio(&jansen, &y, z) }
        })
        .collect();
    Ok(Indices { variance: mean(&y), groups })
}

/// x̄/ȳ with the delta method's interval.
fn ratio(x: &[f64], y: &[f64], z: f64) -> Estimate {
    let n = x.len() as f64;
    let (x_mean, y_mean) = (mean(x), mean(y));
    let value = x_mean / y_mean;
    let residuals: Vec<f64> = x.iter().zip(y).map(|(x, y)| x - value * y).collect();
    let r_mean = mean(&residuals);
    let r_var = residuals.iter().map(|r| (r - r_mean) * (r - r_mean)).sum::<f64>() / (n - 1.0);
    let half = z * (r_var / n).sqrt() / y_mean;
    Estimate { value, lo: value - half, hi: value + half }
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}
