//! One step of the closed loop for a batch of samples (docs/model.md
//! section 4): the PD law on the nominal `E~`, the plant's load (nominal,
//! drawn, or perturbed by factored germs), and the integrator.

use crate::control::{pd_law, semi_implicit_euler};
use crate::factor::{Lu, Square, cholesky_rows, cholesky_solve_rows, mul_rows};
use crate::lanes::{LANES, Lanes, Real};
use crate::mechanism::ReducedBatch;
use crate::wishart::{Germ, GermFactor};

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
}

/// The germ samplers of one step.
pub(super) struct Germs<const N: usize> {
    pub(super) m: Germ<N>,
    pub(super) c: Germ<N>,
    pub(super) e: Germ<N>,
}

/// The coordinates and rates of a batch, and their errors from the reference.
pub(super) type Pair<const N: usize> = ([Lanes; N], [Lanes; N]);

/// One step of the closed loop for a batch: the PD law on the nominal `E~`,
/// the plant's load, and the integrator. Returns the next coordinates and
/// rates, cond(E~), and whether each lane's step exists (regular `E~`,
/// positive definite `M~`).
#[inline(always)]
pub(super) fn closed_loop<const N: usize>(
    plants: &Plants<N>,
    factors: Option<&GermFactors<N>>,
    (z, zd): Pair<N>,
    (error, error_rate): Pair<N>,
    (kp, kd): (&[f64; N], &[f64; N]),
    dt: f64,
) -> ([Lanes; N], [Lanes; N], Lanes, [bool; LANES]) {
    // The controller knows only the nominal robot.
    let e_lu = Lu::of(&plants.e);
    let (tau, cond, regular) = pd_law(&e_lu, &plants.e, kp, kd, &error, &error_rate);
    let (mass, force, positive) = match factors {
        Some(factors) => random_load(&plants.plant, &e_lu, factors, &tau, &zd),
        None => plant_load(&plants.plant, &tau, &zd),
    };
    let zdd = cholesky_solve_rows(&mass, &force);
    let (mut z_next, mut zd_next) = (z, zd);
    semi_implicit_euler(&mut z_next, &mut zd_next, &zdd, dt);
    (z_next, zd_next, cond, Lanes::and(regular, positive))
}

/// The germ factors of `A_M`, `A_C`, `A_E` for a batch; `None` for an identity germ.
pub(super) type GermFactors<const N: usize> = [Option<GermFactor<N, Lanes>>; 3];

/// What the integrator needs of a batch of plants, `M~ zdd = force`: the
/// Cholesky factor of `M~`, the force `E~ tau - C~ zd`, and whether `M~` is
/// positive definite.
type Load<const N: usize> = (Square<Lanes, N>, [Lanes; N], [bool; LANES]);

/// The load of plants used as they are.
#[inline(always)]
fn plant_load<const N: usize>(plant: &ReducedBatch<N>, tau: &[Lanes; N], zd: &[Lanes; N]) -> Load<N> {
    let (mass, positive) = cholesky_rows(&plant.m);
    let (e_tau, c_zd) = (mul_rows(&plant.e, tau), mul_rows(&plant.c, zd));
    (mass, std::array::from_fn(|i| e_tau[i] - c_zd[i]), positive)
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
    [a_m, a_c, a_e]: &GermFactors<N>,
    tau: &[Lanes; N],
    zd: &[Lanes; N],
) -> Load<N> {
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
    (mass, std::array::from_fn(|i| e_tau[i] - c_zd[i]), positive)
}
