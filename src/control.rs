//! The closed loop of docs/model.md section 4: reference, PD law, integrator.

use nalgebra::SVector;

use crate::factor::{Lu, norm1};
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

/// The PD law on the nominal model, `tau = E~^-1 (Kd edot + Kp e)`, and the
/// 1-norm condition number of the nominal `E~` (a by-product of its inverse).
/// `None` when the nominal `E~` is singular.
pub fn pd_torque<const N: usize>(
    e_nominal: &Lu<N>,
    e_matrix: &nalgebra::SMatrix<f64, N, N>,
    kp: &SVector<f64, N>,
    kd: &SVector<f64, N>,
    error: &SVector<f64, N>,
    error_rate: &SVector<f64, N>,
) -> Option<(SVector<f64, N>, f64)> {
    let inverse = e_nominal.inverse()?;
    let demand = kd.component_mul(error_rate) + kp.component_mul(error);
    Some((inverse * demand, norm1(e_matrix) * norm1(&inverse)))
}

/// One semi-implicit Euler step: rates first, then coordinates with the new rates.
#[inline]
pub fn semi_implicit_euler<const N: usize>(
    z: &mut SVector<f64, N>,
    zd: &mut SVector<f64, N>,
    zdd: &SVector<f64, N>,
    dt: f64,
) {
    *zd += zdd * dt;
    *z += *zd * dt;
}
