//! The paper's semi-implicit Euler step: rates from the accelerations, then
//! coordinates from the new rates, the matrices of step k held over the step.

use super::{Integrate, Stepped};
use crate::control::NominalInput;
use crate::engine::stability::explicit_step_refusal;
use crate::engine::step::{Law, Pair, PlantMaps, Plants};
use crate::factor::cholesky_solve_rows;
use crate::lanes::{Lanes, Real};
use crate::plan::Plan;

/// One semi-implicit Euler step: rates first, then coordinates with the new rates.
#[inline(always)]
pub fn semi_implicit_euler<T: Real, const N: usize>(z: &mut [T; N], zd: &mut [T; N], zdd: &[T; N], dt: f64) {
    for i in 0..N {
        zd[i] += zdd[i] * dt;
        z[i] += zd[i] * dt;
    }
}

/// The explicit step of the paper.
pub(in crate::engine) struct SemiImplicitEuler;

impl Integrate for SemiImplicitEuler {
    #[inline(always)]
    fn law_time(k: u64, dt: f64) -> f64 {
        k as f64 * dt
    }

    #[inline(always)]
    fn step<const N: usize>(
        plants: &Plants<N>,
        plant: &PlantMaps<N>,
        input: &NominalInput<N, Lanes>,
        law: &Law<N>,
        (z, zd): Pair<N>,
        (error, error_rate): Pair<N>,
        dt: f64,
    ) -> Stepped<N> {
        let tau = law.saturated(input.torques(&law.demand(plants, &error, &error_rate, &zd)));
        let zdd = cholesky_solve_rows(&plant.mass, &plant.force(&tau, &zd));
        let (mut z, mut zd) = (z, zd);
        semi_implicit_euler(&mut z, &mut zd, &zdd, dt);
        Stepped { z, zd, tau, solved: Lanes::all() }
    }

    /// The explicit step diverges on stiff, light, damped joints: judged
    /// on the nominal closed loop.
    fn refusal(plan: &Plan) -> Option<String> {
        explicit_step_refusal(plan)
    }
}
