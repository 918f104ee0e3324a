//! The time integrators of the closed loop, one file each behind
//! [`Integrate`] (docs/model.md section 4 and "The linear implicit step").
//!
//! A new integrator is a file here with its `Integrate` impl, a variant of
//! [`crate::plan::Integrator`] (its name in a study), and its line in
//! [`with_integrator!`]: the step, the time its law reads the reference at,
//! and the check before a run all dispatch from that one list.

mod linear_implicit;
mod semi_implicit;

pub use semi_implicit::semi_implicit_euler;

use super::step::{Law, Pair, PlantMaps, Plants};
use crate::control::NominalInput;
use crate::lanes::{LANES, Lanes};
use crate::plan::{Integrator, Plan};

/// One way to advance a batch of plants over a step.
pub(super) trait Integrate {
    /// The time at which the law of step `k` reads the reference.
    fn law_time(k: u64, dt: f64) -> f64;

    /// The step of a batch: the coordinates and rates at its end, the
    /// torques the law commanded over it, and whether each lane's step
    /// exists (a regular system, where the integrator solves one).
    fn step<const N: usize>(
        plants: &Plants<N>,
        plant: &PlantMaps<N>,
        input: &NominalInput<N, Lanes>,
        law: &Law<N>,
        state: Pair<N>,
        errors: Pair<N>,
        dt: f64,
    ) -> Stepped<N>;

    /// Why this integrator cannot run `plan` at its `dt` (`None`: it can,
    /// or it needs no check).
    fn refusal(_plan: &Plan) -> Option<String> {
        None
    }
}

/// What an integrator's step gives a batch (see [`Integrate::step`]).
pub(super) struct Stepped<const N: usize> {
    pub(super) z: [Lanes; N],
    pub(super) zd: [Lanes; N],
    pub(super) tau: [Lanes; N],
    pub(super) solved: [bool; LANES],
}

/// Runs `$body` with `$I` the type of integrator `$which`: the one list of
/// the integrators.
macro_rules! with_integrator {
    ($which:expr, $I:ident => $body:expr) => {
        match $which {
            Integrator::SemiImplicitEuler => {
                type $I = semi_implicit::SemiImplicitEuler;
                $body
            }
            Integrator::LinearImplicitEuler => {
                type $I = linear_implicit::LinearImplicitEuler;
                $body
            }
        }
    };
}

/// [`Integrate::law_time`] of `which`.
#[inline(always)]
pub(super) fn law_time(which: Integrator, k: u64, dt: f64) -> f64 {
    with_integrator!(which, I => I::law_time(k, dt))
}

/// [`Integrate::step`] of `which`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn step<const N: usize>(
    which: Integrator,
    plants: &Plants<N>,
    plant: &PlantMaps<N>,
    input: &NominalInput<N, Lanes>,
    law: &Law<N>,
    state: Pair<N>,
    errors: Pair<N>,
    dt: f64,
) -> Stepped<N> {
    with_integrator!(which, I => I::step(plants, plant, input, law, state, errors, dt))
}

/// Why `plan`'s integrator cannot run it at its `dt`, checked before any
/// work starts; `None` where it can.
pub fn refusal(plan: &Plan) -> Option<String> {
    with_integrator!(plan.task.integrator, I => I::refusal(plan))
}
