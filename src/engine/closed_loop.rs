//! One step of the closed loop for a batch: the law's input matrix, the
//! plant's linear maps, and the task's integrator, which advances them.

use super::integrator;
use super::step::{GermFactors, Law, Pair, PlantMaps, Plants};
use crate::control::NominalInput;
use crate::factor::Lu;
use crate::lanes::{LANES, Lanes, Real};

/// What one step of the closed loop gives a batch.
pub(super) struct Stepped<const N: usize> {
    /// The coordinates and rates at the step's end.
    pub(super) z: [Lanes; N],
    pub(super) zd: [Lanes; N],
    /// The torques the law commanded over the step (within the task's limits).
    pub(super) tau: [Lanes; N],
    /// cond(E~) of the nominal input matrix.
    pub(super) cond: Lanes,
    /// Whether each lane's step exists (regular `E~`, positive definite
    /// `M~`, and for the implicit step a regular system).
    pub(super) regular: [bool; LANES],
}

/// One step of the closed loop for a batch: the law on the nominal model,
/// the plant's load, and the task's integrator.
#[inline(always)]
pub(super) fn closed_loop<const N: usize>(
    plants: &Plants<N>,
    factors: Option<&GermFactors<N>>,
    (z, zd): Pair<N>,
    (error, error_rate): Pair<N>,
    law: &Law<N>,
    dt: f64,
) -> Stepped<N> {
    // The controller knows only the nominal robot.
    let at_state;
    let input = match law.constant_input {
        Some(input) => input,
        None => {
            at_state = NominalInput::of(Lu::of(&plants.e), &plants.e);
            &at_state
        }
    };
    let plant = PlantMaps::of(&plants.plant, &input.lu, factors);
    let (cond, regular) = (input.cond, input.regular);
    let stepped = integrator::step(law.integrator, plants, &plant, input, law, (z, zd), (error, error_rate), dt);
    let regular = Lanes::and(Lanes::and(regular, plant.positive), stepped.solved);
    Stepped { z: stepped.z, zd: stepped.zd, tau: stepped.tau, cond, regular }
}
