//! A dispersion schedule of the random-matrix model, resolved: a constant,
//! a table interpolated in time, or left to the calibration pass.

use serde::Serialize;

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
