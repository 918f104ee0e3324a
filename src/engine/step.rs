//! One step of the closed loop for a batch of samples (docs/model.md
//! section 4): the control law on the nominal model, the plant's load
//! (nominal, drawn, or perturbed by factored germs), and the integrator.

use crate::control::{NominalInput, pd_demand, semi_implicit_euler};
use crate::factor::{Lu, Square, cholesky_rows, cholesky_solve_rows, mul_rows};
use crate::lanes::{LANES, Lanes, Real};
use crate::mechanism::ReducedBatch;
use crate::plan::Controller;
use crate::wishart::{Germ, GermFactor, GravityGerm};

/// The plants of a batch at one step, with what the controller needs.
pub(super) struct Plants<const N: usize> {
    /// The nominal `E~` of each lane, all the controller knows, and whether it exists.
    pub(super) e: Square<Lanes, N>,
    pub(super) e_closes: [bool; LANES],
    /// What each lane integrates: the nominal robot (nominal and random-matrix
    /// series, whose germs perturb it later) or a drawn one.
    pub(super) plant: ReducedBatch<N>,
    /// Truncation redraws of each lane's drawn robot.
    pub(super) redraws: [u32; LANES],
    /// The nominal model at each lane's state where the plant is a drawn
    /// robot and the law needs more than `E~` (elsewhere the plant is nominal).
    pub(super) control: Option<ReducedBatch<N>>,
}

impl<const N: usize> Plants<N> {
    /// The nominal `M~`, `C~` and `g` at each lane's state, for the law.
    fn nominal(&self) -> &ReducedBatch<N> {
        self.control.as_ref().unwrap_or(&self.plant)
    }
}

/// The germ samplers of one step.
pub(super) struct Germs<const N: usize> {
    pub(super) m: Germ<N>,
    pub(super) c: Germ<N>,
    pub(super) e: Germ<N>,
    /// `None` for a mechanism without gravity.
    pub(super) g: Option<GravityGerm>,
}

/// The control law of a step: which one, its gains, and the reference's
/// acceleration (computed torque feeds it forward).
pub(super) struct Law<'a, const N: usize> {
    pub(super) controller: Controller,
    pub(super) kp: &'a [f64; N],
    pub(super) kd: &'a [f64; N],
    pub(super) zdd_ref: [f64; N],
    /// The nominal `E~` worked out once, where it does not depend on the state.
    pub(super) constant_input: Option<&'a NominalInput<N, Lanes>>,
}

/// The coordinates and rates of a batch, and their errors from the reference.
pub(super) type Pair<const N: usize> = ([Lanes; N], [Lanes; N]);

/// One step of the closed loop for a batch: the law on the nominal model,
/// the plant's load, and the integrator. Returns the next coordinates and
/// rates, cond(E~), and whether each lane's step exists (regular `E~`,
/// positive definite `M~`).
#[inline(always)]
pub(super) fn closed_loop<const N: usize>(
    plants: &Plants<N>,
    factors: Option<&GermFactors<N>>,
    (z, zd): Pair<N>,
    (error, error_rate): Pair<N>,
    law: &Law<N>,
    dt: f64,
) -> ([Lanes; N], [Lanes; N], Lanes, [bool; LANES]) {
    // The controller knows only the nominal robot.
    let at_state;
    let input = match law.constant_input {
        Some(input) => input,
        None => {
            at_state = NominalInput::of(Lu::of(&plants.e), &plants.e);
            &at_state
        }
    };
    let pd = pd_demand(law.kp, law.kd, &error, &error_rate);
    let demand = match law.controller {
        Controller::Pd => pd,
        Controller::PdGravity => {
            let g = &plants.nominal().g;
            std::array::from_fn(|i| pd[i] + g[i])
        }
        Controller::ComputedTorque => {
            let nominal = plants.nominal();
            let acceleration = std::array::from_fn(|i| pd[i] + Lanes::splat(law.zdd_ref[i]));
            let (inertial, rates) = (mul_rows(&nominal.m, &acceleration), mul_rows(&nominal.c, &zd));
            std::array::from_fn(|i| inertial[i] + rates[i] + nominal.g[i])
        }
    };
    let tau = input.torques(&demand);
    let (cond, regular) = (input.cond, input.regular);
    let (mass, force, positive) = match factors {
        Some(factors) => random_load(&plants.plant, &input.lu, factors, &tau, &zd),
        None => plant_load(&plants.plant, &tau, &zd),
    };
    let zdd = cholesky_solve_rows(&mass, &force);
    let (mut z_next, mut zd_next) = (z, zd);
    semi_implicit_euler(&mut z_next, &mut zd_next, &zdd, dt);
    (z_next, zd_next, cond, Lanes::and(regular, positive))
}

/// The germ factors of a batch: `A_M`, `A_C`, `A_E`, then the gravity
/// germ's diagonal; `None` for an identity germ.
pub(super) struct GermFactors<const N: usize> {
    pub(super) matrices: [Option<GermFactor<N, Lanes>>; 3],
    pub(super) gravity: Option<[Lanes; N]>,
}

/// What the integrator needs of a batch of plants, `M~ zdd = force`: the
/// Cholesky factor of `M~`, the force `E~ tau - C~ zd - g`, and whether
/// `M~` is positive definite.
type Load<const N: usize> = (Square<Lanes, N>, [Lanes; N], [bool; LANES]);

/// The load of plants used as they are. (A built-in's `g` is an exact
/// zero: subtracting it changes no bit of its force.)
#[inline(always)]
fn plant_load<const N: usize>(plant: &ReducedBatch<N>, tau: &[Lanes; N], zd: &[Lanes; N]) -> Load<N> {
    let (mass, positive) = cholesky_rows(&plant.m);
    let (e_tau, c_zd) = (mul_rows(&plant.e, tau), mul_rows(&plant.c, zd));
    (mass, std::array::from_fn(|i| e_tau[i] - c_zd[i] - plant.g[i]), positive)
}

/// The random-matrix plant (docs/model.md Eq. 15, 16), `M = L A_M Lᵀ`,
/// `C = (P L) A_C U`, `E = (P L) A_E U`, as the integrator uses it. The
/// germs stay factored (`A = s T Tᵀ`): `C zd` and `E tau` are products of
/// triangular factors with vectors, and the Cholesky factor of `M` is
/// `sqrt(s) L T`, so no perturbed matrix is ever formed or factorized again.
/// An identity germ leaves its matrix exactly nominal.
#[inline(always)]
fn random_load<const N: usize>(
    nominal: &ReducedBatch<N>,
    e_lu: &Lu<N, Lanes>,
    factors: &GermFactors<N>,
    tau: &[Lanes; N],
    zd: &[Lanes; N],
) -> Load<N> {
    let [a_m, a_c, a_e] = &factors.matrices;
    let (l, positive) = cholesky_rows(&nominal.m);
    let (mass, positive) = match a_m {
        None => (l, positive),
        Some(a) => {
            let (factor, diagonal) = a.congruence_cholesky(&l);
            (factor, Lanes::and(positive, diagonal))
        }
    };
    let c_zd = match a_c {
        None => mul_rows(&nominal.c, zd),
        Some(a) => {
            let lu = Lu::of(&nominal.c);
            lu.pl_times(&a.apply(&lu.u_times(zd)))
        }
    };
    let e_tau = match a_e {
        None => mul_rows(&nominal.e, tau),
        Some(a) => e_lu.pl_times(&a.apply(&e_lu.u_times(tau))),
    };
    let g: [Lanes; N] = match &factors.gravity {
        None => nominal.g,
        Some(a) => std::array::from_fn(|i| a[i] * nominal.g[i]),
    };
    (mass, std::array::from_fn(|i| e_tau[i] - c_zd[i] - g[i]), positive)
}
