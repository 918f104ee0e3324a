//! The control side of the closed loop (docs/model.md section 4): the
//! reference the robot tracks and the PD law on the nominal model; the
//! integrators that advance it are the engine's (`engine::integrator`).
//!
//! The law is written over [`Real`], for one sample or
//! a batch; [`pd_torque`] is the same law for one `nalgebra` matrix.

use nalgebra::SVector;

use crate::factor::{Lu, Square, mul_rows, norm1_rows, rows};
use crate::lanes::Real;
use crate::plan::{Task, Trajectory};

/// Desired coordinates and rates at time `t`.
pub fn reference<const N: usize>(
    task: &Task,
    z0: &SVector<f64, N>,
    z_end: &SVector<f64, N>,
    t: f64,
) -> (SVector<f64, N>, SVector<f64, N>) {
    match task.trajectory {
        Trajectory::Step => (*z_end, SVector::zeros()),
        Trajectory::Quintic { duration } => {
            if t >= duration {
                return (*z_end, SVector::zeros());
            }
            let s = t / duration;
            let (s2, s3) = (s * s, s * s * s);
            let shape = s3 * (10.0 - 15.0 * s + 6.0 * s2);
            let rate = s2 * (30.0 - 60.0 * s + 30.0 * s2) / duration;
            let delta = z_end - z0;
            (z0 + delta * shape, delta * rate)
        }
    }
}

/// The desired accelerations at time `t` (the quintic's second derivative;
/// zero once it is held, and for a step): what computed torque feeds forward.
pub fn reference_acceleration<const N: usize>(
    task: &Task,
    z0: &SVector<f64, N>,
    z_end: &SVector<f64, N>,
    t: f64,
) -> SVector<f64, N> {
    match task.trajectory {
        Trajectory::Quintic { duration } if t < duration => {
            let s = t / duration;
            (z_end - z0) * (s * (60.0 - 180.0 * s + 120.0 * s * s) / (duration * duration))
        }
        _ => SVector::zeros(),
    }
}

/// The PD demand `Kd edot + Kp e`, before the input matrix.
#[inline(always)]
pub fn pd_demand<T: Real, const N: usize>(kp: &[f64; N], kd: &[f64; N], error: &[T; N], error_rate: &[T; N]) -> [T; N] {
    std::array::from_fn(|i| error_rate[i] * kd[i] + error[i] * kp[i])
}

/// What every control law needs of the nominal input matrix `E~`: its
/// factors, its inverse, its 1-norm condition number (a by-product of the
/// inverse) and whether it is regular. Worked out at every step, or once
/// per run where `E~` does not depend on the state (a serial robot's `B`).
#[derive(Clone, Copy, Debug)]
pub struct NominalInput<const N: usize, T: Real = f64> {
    pub lu: Lu<N, T>,
    inverse: Square<T, N>,
    pub cond: T,
    pub regular: T::Mask,
}

impl<const N: usize, T: Real> NominalInput<N, T> {
    /// The input matrix `e`, with its factors `e_lu`.
    #[inline(always)]
    pub fn of(e_lu: Lu<N, T>, e: &Square<T, N>) -> NominalInput<N, T> {
        let (inverse, regular) = e_lu.inverse_rows();
        NominalInput { lu: e_lu, inverse, cond: norm1_rows(e) * norm1_rows(&inverse), regular }
    }

    /// Column `j` of `E~^-1`: the torques of a unit demand on coordinate `j`.
    #[inline(always)]
    pub fn inverse_column(&self, j: usize) -> [T; N] {
        std::array::from_fn(|i| self.inverse[i][j])
    }

    /// The torques `E~^-1 demand` on the nominal model: every control law ends here.
    #[inline(always)]
    pub fn torques(&self, demand: &[T; N]) -> [T; N] {
        mul_rows(&self.inverse, demand)
    }
}

/// The torques `E~^-1 demand` on the nominal model and cond(E~), with
/// whether the nominal `E~` is regular (see [`NominalInput`]).
#[inline(always)]
pub fn through_input<T: Real, const N: usize>(
    e_lu: &Lu<N, T>,
    e: &Square<T, N>,
    demand: &[T; N],
) -> ([T; N], T, T::Mask) {
    let input = NominalInput::of(*e_lu, e);
    (input.torques(demand), input.cond, input.regular)
}

/// The PD law on the nominal model, `tau = E~^-1 (Kd edot + Kp e)`, with
/// cond(E~) and whether `E~` is regular (see [`through_input`]).
#[inline(always)]
pub fn pd_law<T: Real, const N: usize>(
    e_lu: &Lu<N, T>,
    e: &Square<T, N>,
    kp: &[f64; N],
    kd: &[f64; N],
    error: &[T; N],
    error_rate: &[T; N],
) -> ([T; N], T, T::Mask) {
    through_input(e_lu, e, &pd_demand(kp, kd, error, error_rate))
}

/// [`pd_law`] for one sample; `None` when the nominal `E~` is singular.
pub fn pd_torque<const N: usize>(
    e_nominal: &Lu<N>,
    e_matrix: &nalgebra::SMatrix<f64, N, N>,
    kp: &SVector<f64, N>,
    kd: &SVector<f64, N>,
    error: &SVector<f64, N>,
    error_rate: &SVector<f64, N>,
) -> Option<(SVector<f64, N>, f64)> {
    let array = |v: &SVector<f64, N>| std::array::from_fn(|i| v[i]);
    let (tau, cond, regular) =
        pd_law(e_nominal, &rows(e_matrix), &array(kp), &array(kd), &array(error), &array(error_rate));
    regular.then(|| (SVector::from_column_slice(&tau), cond))
}
