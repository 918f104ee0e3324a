//! One step of the closed loop for a batch of samples (docs/model.md
//! section 4): the control law on the nominal model and the plant's load
//! (nominal, drawn, or perturbed by factored germs), which the step's
//! integrator ([`super::integrator`]) advances.

use crate::control::{NominalInput, pd_demand};
use crate::factor::{Lu, Square, cholesky_rows, mul_rows};
use crate::lanes::{LANES, Lanes, Real};
use crate::mechanism::ReducedBatch;
use crate::plan::{Controller, Integrator};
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
    /// The largest |τ_i| the actuators give, where the task limits them.
    pub(super) torque_limit: Option<&'a [f64; N]>,
    pub(super) zdd_ref: [f64; N],
    /// The nominal `E~` worked out once, where it does not depend on the state.
    pub(super) constant_input: Option<&'a NominalInput<N, Lanes>>,
    /// Whether that constant `E~` is diagonal (a URDF robot's gears): the
    /// plant's `E` then maps a coordinate's torque to that coordinate
    /// through its germ alone, and the implicit step's columns skip the
    /// products with zeros.
    pub(super) diagonal_input: bool,
    pub(super) integrator: Integrator,
}

/// The coordinates and rates of a batch, and their errors from the reference.
pub(super) type Pair<const N: usize> = ([Lanes; N], [Lanes; N]);

impl<const N: usize> Law<'_, N> {
    /// What the law asks of the nominal input matrix, `E~ tau`, for the
    /// errors `error` (of the coordinates) and `error_rate`.
    #[inline(always)]
    pub(super) fn demand(
        &self,
        plants: &Plants<N>,
        error: &[Lanes; N],
        error_rate: &[Lanes; N],
        zd: &[Lanes; N],
    ) -> [Lanes; N] {
        let pd = pd_demand(self.kp, self.kd, error, error_rate);
        match self.controller {
            Controller::Pd => pd,
            Controller::PdGravity => {
                let g = &plants.nominal().g;
                std::array::from_fn(|i| pd[i] + g[i])
            }
            Controller::ComputedTorque => {
                let nominal = plants.nominal();
                let acceleration = std::array::from_fn(|i| pd[i] + Lanes::splat(self.zdd_ref[i]));
                let (inertial, rates) = (mul_rows(&nominal.m, &acceleration), mul_rows(&nominal.c, zd));
                std::array::from_fn(|i| inertial[i] + rates[i] + nominal.g[i])
            }
        }
    }

    /// The torques `tau` within the task's limits (as the law asks, without limits).
    #[inline(always)]
    pub(super) fn saturated(&self, tau: [Lanes; N]) -> [Lanes; N] {
        let Some(limit) = self.torque_limit else { return tau };
        std::array::from_fn(|i| Lanes(tau[i].0.map(|x| x.clamp(-limit[i], limit[i]))))
    }

    /// A lane's 1 where a torque of `tau` is below its limit and 0 where it
    /// is held at it (`None`: no limits, every torque free).
    #[inline(always)]
    pub(super) fn unsaturated(&self, tau: &[Lanes; N]) -> Option<[Lanes; N]> {
        let limit = self.torque_limit?;
        Some(std::array::from_fn(|i| Lanes(tau[i].0.map(|x| if x.abs() < limit[i] { 1.0 } else { 0.0 }))))
    }

    /// The matrix `W` through which the PD gains reach the demand: the
    /// identity for the PD laws, the nominal `M~` for computed torque.
    #[inline(always)]
    pub(super) fn gain_matrix<'p>(&self, plants: &'p Plants<N>) -> Option<&'p Square<Lanes, N>> {
        (self.controller == Controller::ComputedTorque).then(|| &plants.nominal().m)
    }
}

/// The germ factors of a batch: `A_M`, `A_C`, `A_E`, then the gravity
/// germ's diagonal; `None` for an identity germ.
pub(super) struct GermFactors<const N: usize> {
    pub(super) matrices: [Option<GermFactor<N, Lanes>>; 3],
    pub(super) gravity: Option<[Lanes; N]>,
}

/// A batch of plants as the integrators use them, `M~ zdd = E~ tau - C~ zd - g`:
/// the nominal or drawn plant as it is, or the random-matrix plant
/// (docs/model.md Eq. 15, 16), `M = L A_M Lᵀ`, `C = (P L) A_C U`,
/// `E = (P L) A_E U`. The germs stay factored (`A = s T Tᵀ`): `C x` and
/// `E x` are products of triangular factors with vectors, and the Cholesky
/// factor of `M` is `sqrt(s) L T`, so no perturbed matrix is ever formed or
/// factorized again. An identity germ leaves its matrix exactly nominal.
pub(super) struct PlantMaps<'a, const N: usize> {
    plant: &'a ReducedBatch<N>,
    /// The Cholesky factor of the plant's `M`, and whether `M` is positive definite.
    pub(super) mass: Square<Lanes, N>,
    pub(super) positive: [bool; LANES],
    /// `C~`'s factors and its germ, where it has one.
    c: Option<(Lu<N, Lanes>, &'a GermFactor<N, Lanes>)>,
    /// The nominal `E~`'s factors and its germ, where it has one.
    e: Option<(&'a Lu<N, Lanes>, &'a GermFactor<N, Lanes>)>,
    /// The gravity torques, with their germ where there is one. (A
    /// built-in's `g` is an exact zero: subtracting it changes no bit of its force.)
    g: [Lanes; N],
}

impl<'a, const N: usize> PlantMaps<'a, N> {
    #[inline(always)]
    pub(super) fn of(plant: &'a ReducedBatch<N>, e_lu: &'a Lu<N, Lanes>, factors: Option<&'a GermFactors<N>>) -> Self {
        let (l, positive) = cholesky_rows(&plant.m);
        let [a_m, a_c, a_e] = factors.map_or([None, None, None], |f| f.matrices.each_ref().map(Option::as_ref));
        let (mass, positive) = match a_m {
            None => (l, positive),
            Some(a) => {
                let (factor, diagonal) = a.congruence_cholesky(&l);
                (factor, Lanes::and(positive, diagonal))
            }
        };
        let g = match factors.and_then(|f| f.gravity.as_ref()) {
            None => plant.g,
            Some(a) => std::array::from_fn(|i| a[i] * plant.g[i]),
        };
        PlantMaps { plant, mass, positive, c: a_c.map(|a| (Lu::of(&plant.c), a)), e: a_e.map(|a| (e_lu, a)), g }
    }

    /// `C v`.
    #[inline(always)]
    pub(super) fn c_times(&self, v: &[Lanes; N]) -> [Lanes; N] {
        match &self.c {
            None => mul_rows(&self.plant.c, v),
            Some((lu, a)) => perturbed(lu, a, v),
        }
    }

    /// `E v`.
    #[inline(always)]
    pub(super) fn e_times(&self, v: &[Lanes; N]) -> [Lanes; N] {
        match &self.e {
            None => mul_rows(&self.plant.e, v),
            Some((lu, a)) => perturbed(lu, a, v),
        }
    }

    /// `E v` for a `v` that is zero but at `j`, where the nominal `E~` is
    /// diagonal ([`Law::diagonal_input`]): the bits of [`Self::e_times`],
    /// whose other terms are products with zeros (`P L` is the identity).
    #[inline(always)]
    pub(super) fn e_times_diagonal(&self, v: &[Lanes; N], j: usize) -> [Lanes; N] {
        match &self.e {
            None => std::array::from_fn(|i| if i == j { self.plant.e[j][j] * v[j] } else { Lanes::zero() }),
            Some((lu, a)) => a.apply_to_upper(&lu.diagonal_u_times(v, j), j),
        }
    }

    /// Column `j` of `M`, from its Cholesky factor: `(L Lᵀ)_ij`.
    #[inline(always)]
    pub(super) fn mass_column(&self, j: usize) -> [Lanes; N] {
        let l = &self.mass;
        std::array::from_fn(|i| {
            let mut x = Lanes::zero();
            for (&a, &b) in l[i].iter().zip(&l[j]).take(i.min(j) + 1) {
                x += a * b;
            }
            x
        })
    }

    /// Column `j` of `C`: read off the plant, or `(P L) A_C (U e_j)` for a perturbed one,
    /// with the bits of `c_times` of the unit vector.
    #[inline(always)]
    pub(super) fn c_column(&self, j: usize) -> [Lanes; N] {
        match &self.c {
            None => std::array::from_fn(|i| self.plant.c[i][j]),
            // U e_j is zero below row j: the germ's products skip those zeros.
            Some((lu, a)) => lu.pl_times(&a.apply_to_upper(&lu.u_column(j), j)),
        }
    }

    /// The force `E tau - C zd - g` that accelerates the plant.
    #[inline(always)]
    pub(super) fn force(&self, tau: &[Lanes; N], zd: &[Lanes; N]) -> [Lanes; N] {
        let (e_tau, c_zd) = (self.e_times(tau), self.c_times(zd));
        std::array::from_fn(|i| e_tau[i] - c_zd[i] - self.g[i])
    }
}

/// `(P L) A (U v)`: a matrix perturbed by its germ between its LU factors (Eq. 16).
#[inline(always)]
fn perturbed<const N: usize>(lu: &Lu<N, Lanes>, a: &GermFactor<N, Lanes>, v: &[Lanes; N]) -> [Lanes; N] {
    lu.pl_times(&a.apply(&lu.u_times(v)))
}
