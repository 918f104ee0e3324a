//! A horizontal planar two-link serial arm (docs/model.md section 7).
//!
//! It exists so that the engine is never tied to one robot: no constraints,
//! `R = I`, `E~ = I`, and the mass and Christoffel blocks of one limb of the
//! parallel manipulator with a fixed base.

use nalgebra::{Matrix2, Vector2};

use super::{Domain, Dynamics, Mechanism, PLANAR_METRICS, ParamDef, Pose, Reduced, Targets, chain_blocks};

/// The planar 2R arm, with its parameter table. It has no lane code of its
/// own: the engine runs it through [`super::Lanewise`], the path any robot
/// without one takes.
#[derive(Clone, Debug, PartialEq)]
pub struct Arm2r {
    table: Vec<ParamDef>,
}

const L: usize = 0;
const M: usize = 2;
const A: usize = 4;
const K_LINK: usize = 6;
const COUNT: usize = 7;

impl Arm2r {
    pub fn new() -> Arm2r {
        let table = vec![
            ParamDef::new("l", &[0.5, 0.5], 0.01, "m", Domain::Positive, "link lengths L_1, L_2"),
            ParamDef::new("m", &[1.0, 1.0], 0.05, "kg", Domain::Positive, "link masses m_1, m_2"),
            ParamDef::new(
                "a",
                &[0.25, 0.25],
                0.01,
                "m",
                Domain::Positive,
                "centres of mass a_1, a_2 from each link's joint",
            ),
            ParamDef::new(
                "k_link",
                &[1.0 / 12.0],
                0.0,
                "1",
                Domain::Positive,
                "link inertia factor: I = k_link m L^2 (assumption: slender rod, 1/12)",
            ),
        ];
        Arm2r { table }
    }
}

impl Default for Arm2r {
    fn default() -> Arm2r {
        Arm2r::new()
    }
}

impl Mechanism for Arm2r {
    fn name(&self) -> &str {
        "arm2r"
    }

    fn coordinates(&self) -> Vec<String> {
        vec!["theta_1 (rad)".into(), "theta_2 (rad)".into()]
    }

    fn table(&self) -> &[ParamDef] {
        &self.table
    }

    // Assumption: a reach from a bent pose to a more extended one, away from theta_2 = 0.
    fn default_z0(&self) -> Vec<f64> {
        vec![0.0, 1.2]
    }

    fn default_z_end(&self) -> Vec<f64> {
        vec![0.6, 0.8]
    }

    fn closes_at(&self, p: &[f64], z: &[f64]) -> bool {
        self.closes(&self.params(p), &Vector2::from_column_slice(z))
    }

    fn state_metrics(&self) -> Vec<String> {
        PLANAR_METRICS.map(String::from).to_vec()
    }
}

impl Dynamics<2> for Arm2r {
    type Params = [f64; COUNT];
    /// Nothing to prepare: the arm has no parameter angles.
    type Prepared = [f64; COUNT];
    type Target = Pose;

    fn params(&self, values: &[f64]) -> [f64; COUNT] {
        values.try_into().expect("arm2r takes 7 parameter values")
    }

    fn closes(&self, _p: &[f64; COUNT], z: &Vector2<f64>) -> bool {
        z.iter().all(|x| x.is_finite())
    }

    fn prepare(&self, p: &[f64; COUNT], _base: Option<&[f64; COUNT]>) -> [f64; COUNT] {
        *p
    }

    fn reduced_with(&self, p: &[f64; COUNT], z: &Vector2<f64>, zd: &Vector2<f64>) -> Option<Reduced<2>> {
        let k = p[K_LINK];
        let i1 = k * p[M] * p[L] * p[L];
        let i2 = k * p[M + 1] * p[L + 1] * p[L + 1];
        let (m, c) = chain_blocks(p[L], p[M], p[M + 1], p[A], p[A + 1], i1, i2, (z[1].cos(), z[1].sin()), zd[0], zd[1]);
        let block = |b: [[f64; 2]; 2]| Matrix2::new(b[0][0], b[0][1], b[1][0], b[1][1]);
        Some(Reduced { m: block(m), c: block(c), e: Matrix2::identity(), g: Vector2::zeros() })
    }

    fn target(&self, p: &[f64; COUNT], z_end: &Vector2<f64>) -> Pose {
        pose(p, z_end)
    }

    fn metrics(&self, p: &[f64; COUNT], targets: &Targets<Pose>, z: &Vector2<f64>, out: &mut [f64]) {
        pose(p, z).metrics(targets, out)
    }
}

/// Tool-tip position and orientation from the given (nominal) link lengths.
fn pose(p: &[f64; COUNT], z: &Vector2<f64>) -> Pose {
    let (s1, c1) = z[0].sin_cos();
    let (s12, c12) = (z[0] + z[1]).sin_cos();
    Pose { x: p[L] * c1 + p[L + 1] * c12, y: p[L] * s1 + p[L + 1] * s12, phi: z[0] + z[1], delta: 0.0 }
}
