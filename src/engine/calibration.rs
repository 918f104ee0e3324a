//! The dispersion schedules of a chunk of steps (docs/model.md section 5):
//! a constant, a table, or calibrated from parametric draws at the nominal
//! state, clamped to `sigma_max`.

use std::ops::Range;

use nalgebra::SMatrix;
use rayon::ThreadPool;
use rayon::prelude::*;

use super::{Engine, State, lanes_of};
use crate::factor::Square;
use crate::lanes::{LANES, Lanes, Real};
use crate::mechanism::{Batched, ReducedBatch};
use crate::plan::Schedule;
use crate::stats::SigmaStep;

impl<M: Batched<N>, const N: usize> Engine<'_, M, N> {
    /// The dispersions of every step in `steps`, calibrating where asked.
    pub(super) fn sigmas(&self, pool: &ThreadPool, nominal_states: &[State<N>], steps: Range<u64>) -> Vec<SigmaStep> {
        let rm = &self.plan.random_matrix;
        let calibrated = rm.needs_calibration().then(|| self.calibrate(pool, nominal_states, steps.clone()));
        steps
            .enumerate()
            .map(|(s, k)| {
                let t = k as f64 * self.plan.task.dt;
                let mut clamped = 0;
                let mut pick = |schedule: &Schedule, which: usize| match schedule.at(t) {
                    Some(sigma) => sigma,
                    None => {
                        let raw = calibrated.as_ref().expect("calibrated schedules are calibrated")[s][which];
                        // A nominal sample that was lost, or draws that
                        // diverged, leave no dispersion to estimate (NaN):
                        // clamped and counted like one too large.
                        if !(raw <= self.plan.calibration.sigma_max) {
                            clamped += 1;
                            self.plan.calibration.sigma_max
                        } else {
                            raw
                        }
                    }
                };
                let sigma_m = pick(&rm.sigma_m, 0);
                let sigma_c = pick(&rm.sigma_c, 1);
                let sigma_e = pick(&rm.sigma_e, 2);
                let sigma_g = rm.sigma_g.as_ref().map(|g| pick(g, 3));
                SigmaStep { sigma_m, sigma_c, sigma_e, sigma_g, clamped }
            })
            .collect()
    }

    /// Raw (unclamped) calibrated dispersions of M~, C~, E~ and g at each
    /// step's nominal state (g's only where the mechanism has gravity).
    fn calibrate(&self, pool: &ThreadPool, nominal_states: &[State<N>], steps: Range<u64>) -> Vec<[f64; 4]> {
        let gravity = self.plan.random_matrix.sigma_g.is_some();
        let draws = self.plan.calibration.samples;
        let groups = draws.div_ceil(LANES);
        let first = steps.start;
        // One task per step, each reusing its thread's buffer of draws: a
        // chunk's draws all at once would be megabytes allocated and
        // page-faulted afresh at every chunk.
        pool.install(|| {
            nominal_states
                .par_iter()
                .enumerate()
                .map_init(Vec::new, |plants: &mut Vec<ReducedBatch<N>>, (s, state)| {
                    let each = ([state.z; LANES], [state.zd; LANES]);
                    let lanes = (lanes_of(&each.0), lanes_of(&each.1));
                    let key = &self.calibration_key;
                    plants.clear();
                    plants.extend((0..groups).map(|g| {
                        let live = std::array::from_fn(|l| state.alive && g * LANES + l < draws);
                        let index = std::array::from_fn(|l| (g * LANES + l) as u64);
                        self.draw_plants(key, index, first + s as u64, (&each.0, &each.1), (&lanes.0, &lanes.1), live).0
                    }));
                    if !state.alive {
                        return [f64::NAN; 4];
                    }
                    let [m, c, e] = dispersions(plants);
                    [m, c, e, if gravity { gravity_dispersion(plants) } else { 0.0 }]
                })
                .collect()
        })
    }
}

/// Normalized dispersion `sqrt(mean ||A_j - mean||^2_F / ||mean||^2_F)` (0 for a zero mean).
pub fn dispersion<'m, const N: usize>(matrices: impl Iterator<Item = &'m SMatrix<f64, N, N>> + Clone) -> f64 {
    let count = matrices.clone().count();
    if count == 0 {
        return 0.0;
    }
    let mean = matrices.clone().fold(SMatrix::<f64, N, N>::zeros(), |acc, a| acc + a) / count as f64;
    let scale = mean.norm_squared();
    if scale == 0.0 {
        return 0.0;
    }
    let spread = matrices.map(|a| (a - mean).norm_squared()).sum::<f64>() / count as f64;
    (spread / scale).sqrt()
}

/// [`dispersion`] of `M~`, `C~` and `E~` over the lanes of `batches` whose
/// loops close, summed lane-wise where the batches hold them (no matrix is
/// copied out of its lanes). The order of every sum is fixed by the batches
/// alone, so the result does not depend on the threads either.
pub fn dispersions<const N: usize>(batches: &[ReducedBatch<N>]) -> [f64; 3] {
    let count = batches.iter().flat_map(|b| b.closes).filter(|&c| c).count();
    if count == 0 {
        return [0.0; 3];
    }
    fn part<const N: usize>(b: &ReducedBatch<N>, which: usize) -> &Square<Lanes, N> {
        match which {
            0 => &b.m,
            1 => &b.c,
            _ => &b.e,
        }
    }
    // A lane that does not close holds garbage (perhaps NaN): its bits are
    // masked to +0, never scaled by 0.
    let masks: Vec<[u64; LANES]> = batches.iter().map(|b| b.closes.map(|c| if c { u64::MAX } else { 0 })).collect();
    let closing =
        |mask: &[u64; LANES], x: Lanes| Lanes(std::array::from_fn(|l| f64::from_bits(x.0[l].to_bits() & mask[l])));
    let total = |x: Lanes| x.0.iter().sum::<f64>();
    std::array::from_fn(|which| {
        let mut sum = [[Lanes::zero(); N]; N];
        for (b, mask) in batches.iter().zip(&masks) {
            let a = part(b, which);
            for (row, a_row) in sum.iter_mut().zip(a) {
                for (s, &x) in row.iter_mut().zip(a_row) {
                    *s += closing(mask, x);
                }
            }
        }
        let mean = sum.map(|row| row.map(|s| total(s) / count as f64));
        let scale: f64 = mean.iter().flatten().map(|x| x * x).sum();
        if scale == 0.0 {
            return 0.0;
        }
        let mut spread = Lanes::zero();
        for (b, mask) in batches.iter().zip(&masks) {
            let a = part(b, which);
            for (a_row, mean_row) in a.iter().zip(&mean) {
                for (&x, &m) in a_row.iter().zip(mean_row) {
                    let d = closing(mask, x - Lanes::splat(m));
                    spread += d * d;
                }
            }
        }
        (total(spread) / count as f64 / scale).sqrt()
    })
}

/// [`dispersion`] of the gravity torques `g` over the lanes of `batches`
/// whose loops close, with the sums in the same fixed order as
/// [`dispersions`]: `sqrt(mean |g_j - mean|^2 / |mean|^2)` (0 for a zero mean).
pub fn gravity_dispersion<const N: usize>(batches: &[ReducedBatch<N>]) -> f64 {
    let count = batches.iter().flat_map(|b| b.closes).filter(|&c| c).count();
    if count == 0 {
        return 0.0;
    }
    let closing =
        |b: &ReducedBatch<N>, x: Lanes| Lanes(std::array::from_fn(|l| if b.closes[l] { x.0[l] } else { 0.0 }));
    let total = |x: Lanes| x.0.iter().sum::<f64>();
    let mut sum = [Lanes::zero(); N];
    for b in batches {
        for (s, &x) in sum.iter_mut().zip(&b.g) {
            *s += closing(b, x);
        }
    }
    let mean = sum.map(|s| total(s) / count as f64);
    let scale: f64 = mean.iter().map(|x| x * x).sum();
    if scale == 0.0 {
        return 0.0;
    }
    let mut spread = Lanes::zero();
    for b in batches {
        for (&x, &m) in b.g.iter().zip(&mean) {
            let d = closing(b, x - Lanes::splat(m));
            spread += d * d;
        }
    }
    (total(spread) / count as f64 / scale).sqrt()
}
