//! Whether the semi-implicit Euler step can hold a study's closed loop at
//! its `dt`, checked before any work starts (docs/model.md, "Stability of
//! the explicit step").
//!
//! A light joint under a stiff PD law or heavy damping makes the explicit
//! step diverge within milliseconds; every sample is then lost and the run
//! says nothing useful. Along the nominal trajectory the step is linearized
//! with its matrices frozen, `M zdd = -(C + W Kd) zd - W Kp z` (the law's
//! gains reach the plant through `W`: the identity for the PD laws, the
//! nominal `M~` for computed torque; the pose dependence of `M~`, `E~` and
//! `g` is left out), and the semi-implicit step's amplification matrix
//!
//! ```text
//! [ I - h² P    h (I - h Q) ]      P = M⁻¹ W Kp,  Q = M⁻¹ (C + W Kd),  h = dt
//! [   - h P       I - h Q   ]
//! ```
//!
//! must have spectral radius at most 1 at every analysed step.

use nalgebra::{DMatrix, SMatrix};

use super::{Engine, RunOptions};
use crate::lanes::Simd;
use crate::mechanism::{Batched, Visit};
use crate::plan::{Controller, Plan};
use crate::stats::Series;

/// Most states along the nominal trajectory that are analysed (evenly
/// spaced), so that a study of a million steps is checked in milliseconds.
const ANALYSED_STATES: usize = 400;
/// A spectral radius above `1 + GROWTH` counts as growth: the undamped
/// step has radius 1 up to rounding.
const GROWTH: f64 = 1e-6;

/// Why the semi-implicit step cannot hold `plan` at its `dt`, naming the
/// time, the joint and the largest stable step; `None` where it holds.
pub fn explicit_step_refusal(plan: &Plan) -> Option<String> {
    plan.mechanism.visit(Check { plan })
}

struct Check<'a> {
    plan: &'a Plan,
}

/// The worst analysed state: its time, the radius there, and its matrices.
struct Worst<const N: usize> {
    t: f64,
    radius: f64,
    stiffness: SMatrix<f64, N, N>,
    damping: SMatrix<f64, N, N>,
}

impl Visit for Check<'_> {
    type Output = Option<String>;

    fn visit<M: Batched<N>, const N: usize>(self, mechanism: &M) -> Option<String> {
        let plan = self.plan;
        let options = RunOptions { trace: 0, simd: Simd::from_env(), fault: None };
        let engine = Engine::new(plan, mechanism, &options);
        let mut run = engine.series_run(Series::Nominal, 0..1);
        let every = (plan.task.steps / ANALYSED_STATES).max(1);
        let mut worst: Option<Worst<N>> = None;
        for k in 0..=plan.task.steps as u64 {
            let state = run.states[0];
            if !state.alive {
                break;
            }
            if (k as usize).is_multiple_of(every)
                && let Some((stiffness, damping)) = engine.linearized(&state.z, &state.zd)
            {
                let radius = spectral_radius(&amplification(&stiffness, &damping, plan.task.dt));
                if worst.as_ref().is_none_or(|w| radius > w.radius) {
                    worst = Some(Worst { t: k as f64 * plan.task.dt, radius, stiffness, damping });
                }
            }
            engine.advance_nominal(&mut run, k..k + 1);
        }
        let worst = worst.filter(|w| w.radius > 1.0 + GROWTH)?;
        let joint = fastest_joint(&worst.stiffness, &worst.damping);
        let coordinates = mechanism.coordinates();
        Some(format!(
            "the semi-implicit Euler step cannot hold this closed loop at dt = {} s: along the nominal trajectory \
             at t = {:.3} s it grows errors {:.3}-fold per step, fastest at {}; the largest stable dt there is about \
             {:.3e} s (give a smaller task.dt, or task.integrator = \"linear_implicit_euler\")",
            plan.task.dt,
            worst.t,
            worst.radius,
            coordinates.get(joint).map_or("a coordinate", String::as_str),
            largest_stable_dt(&worst.stiffness, &worst.damping, plan.task.dt),
        ))
    }
}

impl<M: Batched<N>, const N: usize> Engine<'_, M, N> {
    /// `P = M⁻¹ W Kp` and `Q = M⁻¹ (C + W Kd)` of the nominal robot at
    /// `(z, zd)`; `None` where its loops do not close or `M~` is singular.
    fn linearized(
        &self,
        z: &nalgebra::SVector<f64, N>,
        zd: &nalgebra::SVector<f64, N>,
    ) -> Option<(SMatrix<f64, N, N>, SMatrix<f64, N, N>)> {
        let reduced = self.mechanism.reduced_with(&self.prepared, z, zd)?;
        let inverse = reduced.m.try_inverse()?;
        let w = match self.plan.task.controller {
            Controller::ComputedTorque => reduced.m,
            Controller::Pd | Controller::PdGravity => SMatrix::identity(),
        };
        let kp = SMatrix::<f64, N, N>::from_diagonal(&nalgebra::SVector::from_column_slice(&self.kp));
        let kd = SMatrix::<f64, N, N>::from_diagonal(&nalgebra::SVector::from_column_slice(&self.kd));
        let (stiffness, damping) = (inverse * w * kp, inverse * (reduced.c + w * kd));
        (stiffness.iter().chain(damping.iter()).all(|x| x.is_finite())).then_some((stiffness, damping))
    }
}

/// The semi-implicit step's amplification matrix for `zdd = -P z - Q zd`.
fn amplification<const N: usize>(p: &SMatrix<f64, N, N>, q: &SMatrix<f64, N, N>, h: f64) -> DMatrix<f64> {
    let identity = SMatrix::<f64, N, N>::identity();
    let rate = identity - q * h;
    let mut a = DMatrix::zeros(2 * N, 2 * N);
    a.view_mut((0, 0), (N, N)).copy_from(&(identity - p * (h * h)));
    a.view_mut((0, N), (N, N)).copy_from(&(rate * h));
    a.view_mut((N, 0), (N, N)).copy_from(&(-p * h));
    a.view_mut((N, N), (N, N)).copy_from(&rate);
    a
}

/// The largest magnitude of the eigenvalues of `a` (infinite where they
/// cannot be computed, which counts as not stable).
fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    nalgebra::linalg::Schur::try_new(a.clone(), 1e-12, 10_000)
        .map_or(f64::INFINITY, |schur| schur.complex_eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max))
}

/// The largest `h <= dt` at which the frozen step does not grow errors, by bisection.
fn largest_stable_dt<const N: usize>(p: &SMatrix<f64, N, N>, q: &SMatrix<f64, N, N>, dt: f64) -> f64 {
    let (mut stable, mut unstable) = (0.0, dt);
    for _ in 0..40 {
        let h = 0.5 * (stable + unstable);
        if spectral_radius(&amplification(p, q, h)) <= 1.0 + GROWTH {
            stable = h;
        } else {
            unstable = h;
        }
    }
    stable
}

/// The coordinate whose own (diagonal) loop needs the smallest step: for
/// `zdd = -k z - c zd` the step holds while `h c < 2` and `h² k + 2 h c < 4`.
fn fastest_joint<const N: usize>(p: &SMatrix<f64, N, N>, q: &SMatrix<f64, N, N>) -> usize {
    let limit = |i: usize| {
        let (k, c) = (p[(i, i)].max(0.0), q[(i, i)].max(0.0));
        let by_damping = if c > 0.0 { 2.0 / c } else { f64::INFINITY };
        let by_both = if k > 0.0 { (-c + (c * c + 4.0 * k).sqrt()) / k } else { by_damping };
        by_damping.min(by_both)
    };
    (0..N).min_by(|&a, &b| limit(a).total_cmp(&limit(b))).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One coordinate, `zdd = -k z - c zd`: the radius crosses 1 where the
    /// scalar conditions say.
    #[test]
    fn a_scalar_loop_is_stable_exactly_where_the_jury_conditions_hold() {
        let (k, c) = (400.0, 10.0);
        let (p, q) = (SMatrix::<f64, 1, 1>::new(k), SMatrix::<f64, 1, 1>::new(c));
        // h c < 2 gives 0.2; h² k + 2 h c < 4 gives (-c + sqrt(c² + 4k)) / k = 0.0780776...
        let bound = (-c + (c * c + 4.0 * k).sqrt()) / k;
        assert!(spectral_radius(&amplification(&p, &q, bound * 0.99)) < 1.0);
        assert!(spectral_radius(&amplification(&p, &q, bound * 1.01)) > 1.0);
        let found = largest_stable_dt(&p, &q, 1.0);
        assert!((found - bound).abs() < 1e-6 * bound, "{found} vs {bound}");
    }

    #[test]
    fn the_fastest_joint_is_the_lightest_stiffest_one() {
        let p = SMatrix::<f64, 3, 3>::from_diagonal(&nalgebra::Vector3::new(10.0, 1e6, 100.0));
        let q = SMatrix::<f64, 3, 3>::from_diagonal(&nalgebra::Vector3::new(1.0, 10.0, 1e3));
        // Joint 1: k = 1e6 needs h < ~2e-3; joint 2: c = 1e3 needs h < 2e-3 by damping but less with k:
        // (-1e3 + sqrt(1e6 + 400)) / 100 = 1.9996e-3, against joint 1's (-10 + sqrt(100 + 4e6)) / 1e6 = 1.99e-3.
        assert_eq!(fastest_joint(&p, &q), 1);
    }
}
