//! The linear implicit Euler step (docs/model.md, "The linear implicit
//! step"): the rate terms (`C~` with any damping, and the PD law's `Kd`)
//! taken at the new rates and the law's `Kp` at the new coordinates,
//! linearized, so one linear solve per step holds stiff, light, damped
//! joints at any step.

use super::semi_implicit::semi_implicit_euler;
use super::{Integrate, Stepped};
use crate::control::NominalInput;
use crate::engine::step::{Law, Pair, PlantMaps, Plants};
use crate::factor::{Lu, Square, mul_rows};
use crate::lanes::{Lanes, Real};

/// The implicit step, for serial robots' stiff joints.
pub(in crate::engine) struct LinearImplicitEuler;

impl Integrate for LinearImplicitEuler {
    /// The implicit step's gains act at the end of the step: it tracks the
    /// reference there, instead of lagging it by a step.
    #[inline(always)]
    fn law_time(k: u64, dt: f64) -> f64 {
        (k + 1) as f64 * dt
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
        // The law's Kp acts on the coordinates the step reaches (z + dt zd + dt^2 zdd): its
        // explicit part sees the error after dt zd, its implicit part is in the system matrix.
        let ahead: [Lanes; N] = std::array::from_fn(|i| error[i] - zd[i] * dt);
        let tau = input.torques(&law.demand(plants, &ahead, &error_rate, &zd));
        // A saturated torque no longer depends on the step's end: its gains leave the system.
        let active = law.unsaturated(&tau);
        let gain_matrix = law.gain_matrix(plants);
        let system = implicit_system(plant, input, gain_matrix, active.as_ref(), law, dt);
        let saturated = law.saturated(tau);
        let (zdd, solved) = Lu::of(&system).solve_rows(&plant.force(&saturated, &zd));
        let commanded = implicit_torques(input, gain_matrix, active.as_ref(), law, dt, &saturated, &zdd);
        // The coordinates follow from the accelerations as in the explicit step.
        let (mut z, mut zd) = (z, zd);
        semi_implicit_euler(&mut z, &mut zd, &zdd, dt);
        Stepped { z, zd, tau: commanded, solved }
    }
}

/// The torques the implicit step commanded: the law at the step's end,
/// `tau - D E~^-1 W diag(dt (Kd + dt Kp)) zdd`, which is what the system
/// matrix's law columns add to the explicit part `tau` (the saturated
/// torques, whose `D` entry is 0, stay as they are).
#[inline(always)]
fn implicit_torques<const N: usize>(
    input: &NominalInput<N, Lanes>,
    w: Option<&Square<Lanes, N>>,
    active: Option<&[Lanes; N]>,
    law: &Law<N>,
    dt: f64,
    tau: &[Lanes; N],
    zdd: &[Lanes; N],
) -> [Lanes; N] {
    let scaled: [Lanes; N] = std::array::from_fn(|j| zdd[j] * (dt * (law.kd[j] + dt * law.kp[j])));
    let demand = match w {
        None => scaled,
        Some(w) => mul_rows(w, &scaled),
    };
    let mut back = input.torques(&demand);
    if let Some(active) = active {
        for (x, a) in back.iter_mut().zip(active) {
            *x = *x * *a;
        }
    }
    std::array::from_fn(|i| tau[i] - back[i])
}

/// The matrix of the linear implicit step (docs/model.md, "The linear
/// implicit step"), `S = M + dt C + dt E D E_nom^-1 W diag(Kd + dt Kp)`,
/// built column by column from the plant's linear maps, so that the
/// random-matrix plant is used in its factored form as the explicit step
/// uses it. `D` is diagonal, `active`: 1 for a torque below its limit, 0
/// for one held at it (the identity without limits).
#[inline(always)]
fn implicit_system<const N: usize>(
    plant: &PlantMaps<N>,
    input: &NominalInput<N, Lanes>,
    w: Option<&Square<Lanes, N>>,
    active: Option<&[Lanes; N]>,
    law: &Law<N>,
    dt: f64,
) -> Square<Lanes, N> {
    let mut system = [[Lanes::zero(); N]; N];
    for j in 0..N {
        let gain = dt * (law.kd[j] + dt * law.kp[j]);
        // E~^-1 W e_j: for the PD laws (W = I) a column of the inverse the law already has.
        let through = match w {
            None => input.inverse_column(j),
            Some(w) => input.torques(&std::array::from_fn(|i| w[i][j])),
        };
        let mut torques = through.map(|x| x * gain);
        if let Some(active) = active {
            for (x, a) in torques.iter_mut().zip(active) {
                *x = *x * *a;
            }
        }
        // With a diagonal E~ and W = I, the torques of a unit demand on j act on j alone.
        let law_column = match (w, law.diagonal_input) {
            (None, true) => plant.e_times_diagonal(&torques, j),
            _ => plant.e_times(&torques),
        };
        let (inertia, rates) = (plant.mass_column(j), plant.c_column(j));
        for i in 0..N {
            system[i][j] = inertia[i] + rates[i] * dt + law_column[i];
        }
    }
    system
}
