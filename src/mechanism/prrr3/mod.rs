//! The paper's 3-(P)RRR kinematically redundant planar parallel manipulator.
//!
//! Everything follows docs/model.md sections 1 to 3, one concern per file:
//! [`params`] (the table and its offsets), [`kinematics`] (inverse
//! kinematics, Jacobians, velocity maps), [`dynamics`] (the reduced matrices
//! block by block) and [`batch`] (what is worked out once per parameter
//! set, one robot or a batch side by side). The model is written once,
//! generic over [`crate::lanes::Real`]; this file binds it to the
//! [`Mechanism`], [`Dynamics`] and [`Batched`] contract.

mod batch;
mod dynamics;
mod kinematics;
mod params;

use nalgebra::{Matrix4, Vector4};

pub use batch::{Prepared, PreparedOf};

use super::{Batched, Dynamics, Mechanism, PLANAR_METRICS, ParamDef, Pose, Reduced, ReducedBatch, Targets};
use crate::lanes::{LANES, Lanes};
use params::COUNT;

/// Limb closure fails within this margin of `|cos psi| = 1` (fold singularity).
pub const FOLD_MARGIN: f64 = 1e-3;

/// The 3-(P)RRR manipulator: its parameter table; the values of a robot
/// live in its flat parameter array.
#[derive(Clone, Debug, PartialEq)]
pub struct Prrr3 {
    table: Vec<ParamDef>,
}

impl Prrr3 {
    /// The paper's robot (Table I, with the documented assumptions).
    pub fn new() -> Prrr3 {
        Prrr3 { table: params::table() }
    }
}

impl Default for Prrr3 {
    fn default() -> Prrr3 {
        Prrr3::new()
    }
}

fn arr(v: &Vector4<f64>) -> [f64; 4] {
    [v[0], v[1], v[2], v[3]]
}

fn matrix(a: &[[f64; 4]; 4], symmetric: bool) -> Matrix4<f64> {
    Matrix4::from_fn(|row, col| if symmetric && row > col { a[col][row] } else { a[row][col] })
}

impl Mechanism for Prrr3 {
    fn name(&self) -> &str {
        "prrr3"
    }

    fn coordinates(&self) -> Vec<String> {
        ["x_E (m)", "y_E (m)", "phi_E (rad)", "delta (m)"].map(String::from).to_vec()
    }

    fn table(&self) -> &[ParamDef] {
        &self.table
    }

    fn default_z0(&self) -> Vec<f64> {
        vec![0.3, 0.3, 0.0, 0.05]
    }

    fn default_z_end(&self) -> Vec<f64> {
        vec![0.4, 0.4, 0.0, 0.05]
    }

    fn closes_at(&self, p: &[f64], z: &[f64]) -> bool {
        self.closes(&self.params(p), &Vector4::from_column_slice(z))
    }

    fn state_metrics(&self) -> Vec<String> {
        PLANAR_METRICS.map(String::from).to_vec()
    }
}

impl Dynamics<4> for Prrr3 {
    type Params = [f64; COUNT];
    type Prepared = Prepared;
    type Target = Pose;

    fn params(&self, values: &[f64]) -> [f64; COUNT] {
        values.try_into().expect("prrr3 takes 38 parameter values")
    }

    fn closes(&self, p: &[f64; COUNT], z: &Vector4<f64>) -> bool {
        let angles = kinematics::Angles::of(p, z);
        (0..3).all(|i| Self::elbow_cos(p, i, &Self::reach(p, i, &arr(z), &angles)).abs() < 1.0 - FOLD_MARGIN)
    }

    fn prepare(&self, p: &[f64; COUNT], base: Option<&Prepared>) -> Prepared {
        batch::prepare(p, base)
    }

    fn reduced_with(&self, prepared: &Prepared, z: &Vector4<f64>, zd: &Vector4<f64>) -> Option<Reduced<4>> {
        let r = Self::reduced_of(prepared, &arr(z), &arr(zd));
        r.closes.then(|| Reduced {
            m: matrix(&r.m, true),
            c: matrix(&r.c, false),
            e: matrix(&r.e, false),
            g: Vector4::zeros(),
        })
    }

    fn input_matrix_with(&self, prepared: &Prepared, z: &Vector4<f64>) -> Option<Matrix4<f64>> {
        let (e, closes) = Self::input_matrix_of(prepared, &arr(z));
        closes.then(|| matrix(&e, false))
    }

    fn target(&self, p: &[f64; COUNT], z_end: &Vector4<f64>) -> Pose {
        pose(p, z_end)
    }

    fn metrics(&self, p: &[f64; COUNT], targets: &Targets<Pose>, z: &Vector4<f64>, out: &mut [f64]) {
        pose(p, z).metrics(targets, out)
    }
}

/// The platform's pose is the independent coordinates themselves.
fn pose(_p: &[f64; COUNT], z: &Vector4<f64>) -> Pose {
    Pose { x: z[0], y: z[1], phi: z[2], delta: z[3] }
}

impl Batched<4> for Prrr3 {
    type Batch = PreparedOf<Lanes>;

    fn batch(&self, sets: [&Prepared; LANES]) -> PreparedOf<Lanes> {
        PreparedOf::batch(sets)
    }

    #[inline(always)]
    fn set_lane_param(&self, batch: &mut PreparedOf<Lanes>, lane: usize, index: usize, value: f64) {
        batch.p[index].0[lane] = value;
    }

    fn prepare_lane(&self, batch: &mut PreparedOf<Lanes>, lane: usize, base: &Prepared) {
        batch::prepare_lane(batch, lane, base)
    }

    /// Inlined into the caller, so that [`crate::lanes::Simd::run`] compiles it wide.
    #[inline(always)]
    fn reduced_batch(&self, p: &PreparedOf<Lanes>, z: &[Lanes; 4], zd: &[Lanes; 4]) -> ReducedBatch<4> {
        batch::reduced_lanes(p, z, zd)
    }

    #[inline(always)]
    fn input_matrix_batch(&self, p: &PreparedOf<Lanes>, z: &[Lanes; 4]) -> ([[Lanes; 4]; 4], [bool; LANES]) {
        batch::input_matrix_lanes(p, z)
    }
}
