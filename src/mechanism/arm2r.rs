//! A horizontal planar two-link serial arm (docs/model.md section 7).
//!
//! It exists so that the engine is never tied to one robot: no constraints,
//! `R = I`, `E~ = I`, and the mass and Christoffel blocks of one limb of the
//! parallel manipulator with a fixed base.

use nalgebra::{Matrix2, Vector2};

use super::{Domain, Mechanism, ParamDef, Pose, Reduced, ReducedBatch, chain_blocks};
use crate::factor::Square;
use crate::lanes::{LANES, Lanes, Real};

/// The planar 2R arm.
#[derive(Clone, Copy, Debug, Default)]
pub struct Arm2r;

const L: usize = 0;
const M: usize = 2;
const A: usize = 4;
const K_LINK: usize = 6;
const COUNT: usize = 7;

const TABLE: &[ParamDef] = &[
    ParamDef {
        name: "l",
        nominal: &[0.5, 0.5],
        std: &[0.01; 2],
        unit: "m",
        doc: "link lengths L_1, L_2",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "m",
        nominal: &[1.0, 1.0],
        std: &[0.05; 2],
        unit: "kg",
        doc: "link masses m_1, m_2",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "a",
        nominal: &[0.25, 0.25],
        std: &[0.01; 2],
        unit: "m",
        doc: "centres of mass a_1, a_2 from each link's joint",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "k_link",
        nominal: &[1.0 / 12.0],
        std: &[0.0],
        unit: "1",
        doc: "link inertia factor: I = k_link m L^2 (assumption: slender rod, 1/12)",
        domain: Domain::Positive,
    },
];

impl Mechanism<2> for Arm2r {
    type Params = [f64; COUNT];
    /// Nothing to prepare: the arm has no parameter angles.
    type Prepared = [f64; COUNT];

    const NAME: &'static str = "arm2r";
    const COORDINATES: [&'static str; 2] = ["theta_1 (rad)", "theta_2 (rad)"];
    const TABLE: &'static [ParamDef] = TABLE;
    // Assumption: a reach from a bent pose to a more extended one, away from theta_2 = 0.
    const Z0: [f64; 2] = [0.0, 1.2];
    const Z_END: [f64; 2] = [0.6, 0.8];

    fn params(values: &[f64]) -> [f64; COUNT] {
        values.try_into().expect("arm2r takes 7 parameter values")
    }

    fn closes(_p: &[f64; COUNT], z: &Vector2<f64>) -> bool {
        z.iter().all(|x| x.is_finite())
    }

    fn prepare(p: &[f64; COUNT], _base: Option<&[f64; COUNT]>) -> [f64; COUNT] {
        *p
    }

    fn reduced_with(p: &[f64; COUNT], z: &Vector2<f64>, zd: &Vector2<f64>) -> Option<Reduced<2>> {
        let k = p[K_LINK];
        let i1 = k * p[M] * p[L] * p[L];
        let i2 = k * p[M + 1] * p[L + 1] * p[L + 1];
        let (m, c) = chain_blocks(p[L], p[M], p[M + 1], p[A], p[A + 1], i1, i2, (z[1].cos(), z[1].sin()), zd[0], zd[1]);
        let block = |b: [[f64; 2]; 2]| Matrix2::new(b[0][0], b[0][1], b[1][0], b[1][1]);
        Some(Reduced { m: block(m), c: block(c), e: Matrix2::identity() })
    }

    /// The arm is too small to gain from SIMD lanes: a batch is its samples one by one.
    type Batch = [[f64; COUNT]; LANES];

    fn batch(sets: [&[f64; COUNT]; LANES]) -> Self::Batch {
        sets.map(|s| *s)
    }

    fn set_lane_param(batch: &mut Self::Batch, lane: usize, index: usize, value: f64) {
        batch[lane][index] = value;
    }

    fn prepare_lane(_batch: &mut Self::Batch, _lane: usize, _base: &[f64; COUNT]) {}

    fn reduced_batch(p: &Self::Batch, z: &[Lanes; 2], zd: &[Lanes; 2]) -> ReducedBatch<2> {
        let lane = |v: &[Lanes; 2], j: usize| Vector2::new(v[0].0[j], v[1].0[j]);
        ReducedBatch::of(&std::array::from_fn(|j| Self::reduced_with(&p[j], &lane(z, j), &lane(zd, j))))
    }

    fn input_matrix_batch(p: &Self::Batch, z: &[Lanes; 2]) -> (Square<Lanes, 2>, [bool; LANES]) {
        let zero = [Lanes::zero(); 2];
        let batch = Self::reduced_batch(p, z, &zero);
        (batch.e, batch.closes)
    }

    /// Tool-tip position and orientation from the given (nominal) link lengths.
    fn pose(p: &[f64; COUNT], z: &Vector2<f64>) -> Pose {
        let (s1, c1) = z[0].sin_cos();
        let (s12, c12) = (z[0] + z[1]).sin_cos();
        Pose { x: p[L] * c1 + p[L + 1] * c12, y: p[L] * s1 + p[L + 1] * s12, phi: z[0] + z[1], delta: 0.0 }
    }
}
