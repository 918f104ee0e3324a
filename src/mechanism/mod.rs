//! Mechanisms: the robots whose equations of motion the engine integrates.
//!
//! The engine only ever sees a mechanism through [`Mechanism`]: a flat table
//! of named physical parameters (so the study file can override any of them
//! and the parametric model can perturb any of them without knowing what
//! they mean), and the reduced matrices `M~`, `C~`, `E~` at a state. Adding a
//! robot means one new file here and one arm in [`MechanismKind`]; the
//! engine, the models and the statistics do not change.

mod arm2r;
mod prrr3;

pub use arm2r::Arm2r;
pub use prrr3::Prrr3;

use nalgebra::{SMatrix, SVector};

use crate::factor::Square;
use crate::lanes::{LANES, Lanes, Real};

/// One named group of physical parameters (`l1`, three elements, one per limb).
#[derive(Clone, Copy, Debug)]
pub struct ParamDef {
    /// Name used in study files (`[mechanism.parameters]`, `[uncertainty.parametric.std]`).
    pub name: &'static str,
    /// Nominal values, one per element of the group.
    pub nominal: &'static [f64],
    /// Default standard deviation of the zero-mean Gaussian perturbation.
    pub std: &'static [f64],
    /// Unit of the values, for documentation and error messages.
    pub unit: &'static str,
    /// What the parameter means.
    pub doc: &'static str,
    /// Allowed nominal values: `Positive`, `Sign` (exactly +1 or -1) or `Any`.
    pub domain: Domain,
}

/// The values a nominal parameter may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Domain {
    Any,
    Positive,
    Sign,
}

impl ParamDef {
    pub fn len(&self) -> usize {
        self.nominal.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nominal.is_empty()
    }
}

/// The reduced equations of motion at one state: `M~ zdd + C~ zd = E~ tau`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reduced<const N: usize> {
    pub m: SMatrix<f64, N, N>,
    pub c: SMatrix<f64, N, N>,
    pub e: SMatrix<f64, N, N>,
}

/// The reduced matrices of a batch of samples, as rows of [`Lanes`]: lane
/// `j` belongs to sample `j`, and `closes[j]` says whether its loops close
/// (where they do not, its lane is garbage).
#[derive(Clone, Copy, Debug)]
pub struct ReducedBatch<const N: usize> {
    pub m: Square<Lanes, N>,
    pub c: Square<Lanes, N>,
    pub e: Square<Lanes, N>,
    pub closes: [bool; LANES],
}

impl<const N: usize> ReducedBatch<N> {
    /// The batch of `LANES` one-sample results.
    pub fn of(lanes: &[Option<Reduced<N>>; LANES]) -> ReducedBatch<N> {
        let mut batch = ReducedBatch {
            m: [[Lanes::zero(); N]; N],
            c: [[Lanes::zero(); N]; N],
            e: [[Lanes::zero(); N]; N],
            closes: [false; LANES],
        };
        for (j, r) in lanes.iter().enumerate() {
            batch.set(j, r.as_ref());
        }
        batch
    }

    /// Lane `j`, if its loops close.
    pub fn get(&self, j: usize) -> Option<Reduced<N>> {
        let lane = |a: &Square<Lanes, N>| SMatrix::from_fn(|r, c| a[r][c].0[j]);
        self.closes[j].then(|| Reduced { m: lane(&self.m), c: lane(&self.c), e: lane(&self.e) })
    }

    /// Puts `r` in lane `j`; `None` marks the lane as not closing.
    pub fn set(&mut self, j: usize, r: Option<&Reduced<N>>) {
        self.closes[j] = r.is_some();
        if let Some(r) = r {
            for row in 0..N {
                for col in 0..N {
                    self.m[row][col].0[j] = r.m[(row, col)];
                    self.c[row][col].0[j] = r.c[(row, col)];
                    self.e[row][col].0[j] = r.e[(row, col)];
                }
            }
        }
    }
}

/// Task-space outputs that the statistics report for every sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// End-effector (platform centre or tool tip) x, m.
    pub x: f64,
    /// End-effector y, m.
    pub y: f64,
    /// End-effector orientation, rad.
    pub phi: f64,
    /// Prismatic actuator position, m (0 for mechanisms without one).
    pub delta: f64,
}

/// A robot with `N` independent coordinates and `N` actuators.
///
/// Parameters travel as a flat array laid out group after group in
/// [`Mechanism::TABLE`] order; implementations index it with named offsets.
pub trait Mechanism<const N: usize>: Send + Sync + 'static {
    /// The flat parameter array (`[f64; P]`).
    type Params: Copy + Send + Sync + AsRef<[f64]> + AsMut<[f64]>;

    /// Name in study files.
    const NAME: &'static str;
    /// Names of the independent coordinates z, with units.
    const COORDINATES: [&'static str; N];
    /// The parameter groups, in flat-array order.
    const TABLE: &'static [ParamDef];
    /// Default initial and final coordinates of the task.
    const Z0: [f64; N];
    const Z_END: [f64; N];

    /// Builds the flat array from `values` (of the table's total length).
    fn params(values: &[f64]) -> Self::Params;

    /// Whether every kinematic loop closes at `z` with parameters `p`
    /// (away from folds, see docs/model.md section 2).
    fn closes(p: &Self::Params, z: &SVector<f64, N>) -> bool;

    /// A parameter set made ready for [`Mechanism::reduced_with`]: whatever
    /// depends on the parameters alone (for the 3-(P)RRR, the sines and
    /// cosines of its angles), worked out once per set instead of at every
    /// state. Every sample-step evaluates the model at least once, so this
    /// is paid for many times over.
    type Prepared: Copy + Send + Sync;

    /// Prepares `p`, reusing the work done for `base` (typically the nominal
    /// set, of which `p` is a perturbation) wherever `p` agrees with it. The
    /// result is the same, bit for bit, with or without `base`.
    fn prepare(p: &Self::Params, base: Option<&Self::Prepared>) -> Self::Prepared;

    /// The reduced matrices at `(z, zd)`, or `None` where the loops cannot close.
    fn reduced_with(p: &Self::Prepared, z: &SVector<f64, N>, zd: &SVector<f64, N>) -> Option<Reduced<N>>;

    /// `E~` alone (what the controller needs), or `None` where the loops cannot close.
    /// It does not depend on the rates.
    fn input_matrix_with(p: &Self::Prepared, z: &SVector<f64, N>) -> Option<SMatrix<f64, N, N>> {
        Self::reduced_with(p, z, &SVector::zeros()).map(|r| r.e)
    }

    /// [`LANES`] prepared sets side by side, for the batched model: each
    /// sample of a batch may be its own robot.
    type Batch: Copy + Send + Sync;

    fn batch(sets: [&Self::Prepared; LANES]) -> Self::Batch;

    /// Sets parameter `index` (flat-array order) of lane `lane`'s robot in a
    /// batch. The lane's derived values are stale until
    /// [`Mechanism::prepare_lane`]: a perturbed robot is written straight
    /// into its lane, without a parameter set of its own to copy and transpose.
    fn set_lane_param(batch: &mut Self::Batch, lane: usize, index: usize, value: f64);

    /// Re-derives lane `lane` of a batch after [`Mechanism::set_lane_param`],
    /// reusing `base`'s work where the lane agrees with it: the lane then
    /// holds the bits that [`Mechanism::prepare`] and [`Mechanism::batch`] give.
    fn prepare_lane(batch: &mut Self::Batch, lane: usize, base: &Self::Prepared);

    /// [`Mechanism::reduced_with`] for [`LANES`] samples at once, lane `j`
    /// with robot `j` of `p` at `(z[j], zd[j])`. Each lane gets exactly the
    /// bits the one-sample call gives it; only the speed differs.
    fn reduced_batch(p: &Self::Batch, z: &[Lanes; N], zd: &[Lanes; N]) -> ReducedBatch<N>;

    /// [`Mechanism::input_matrix_with`] for [`LANES`] samples at once, with
    /// whether each lane's loops close.
    fn input_matrix_batch(p: &Self::Batch, z: &[Lanes; N]) -> (Square<Lanes, N>, [bool; LANES]);

    /// [`Mechanism::reduced_with`] for a parameter set used once.
    fn reduced(p: &Self::Params, z: &SVector<f64, N>, zd: &SVector<f64, N>) -> Option<Reduced<N>> {
        Self::reduced_with(&Self::prepare(p, None), z, zd)
    }

    /// [`Mechanism::input_matrix_with`] for a parameter set used once.
    fn input_matrix(p: &Self::Params, z: &SVector<f64, N>) -> Option<SMatrix<f64, N, N>> {
        Self::input_matrix_with(&Self::prepare(p, None), z)
    }

    /// Task-space outputs at `z`, computed with the (nominal) parameters `p`.
    fn pose(p: &Self::Params, z: &SVector<f64, N>) -> Pose;

    /// Nominal values of the table, flattened.
    fn nominal_values() -> Vec<f64> {
        Self::TABLE.iter().flat_map(|d| d.nominal.iter().copied()).collect()
    }

    /// Default standard deviations of the table, flattened.
    fn std_values() -> Vec<f64> {
        Self::TABLE.iter().flat_map(|d| d.std.iter().copied()).collect()
    }
}

/// The mechanisms a study can name; the single place that maps a name to a type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MechanismKind {
    Prrr3,
    Arm2r,
}

impl MechanismKind {
    pub const ALL: [MechanismKind; 2] = [MechanismKind::Prrr3, MechanismKind::Arm2r];

    pub fn name(self) -> &'static str {
        match self {
            MechanismKind::Prrr3 => Prrr3::NAME,
            MechanismKind::Arm2r => Arm2r::NAME,
        }
    }

    pub fn from_name(name: &str) -> Option<MechanismKind> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The parameter table of this mechanism.
    pub fn table(self) -> &'static [ParamDef] {
        match self {
            MechanismKind::Prrr3 => Prrr3::TABLE,
            MechanismKind::Arm2r => Arm2r::TABLE,
        }
    }

    /// Number of independent coordinates.
    pub fn dof(self) -> usize {
        match self {
            MechanismKind::Prrr3 => 4,
            MechanismKind::Arm2r => 2,
        }
    }

    pub fn default_z0(self) -> Vec<f64> {
        match self {
            MechanismKind::Prrr3 => Prrr3::Z0.to_vec(),
            MechanismKind::Arm2r => Arm2r::Z0.to_vec(),
        }
    }

    pub fn default_z_end(self) -> Vec<f64> {
        match self {
            MechanismKind::Prrr3 => Prrr3::Z_END.to_vec(),
            MechanismKind::Arm2r => Arm2r::Z_END.to_vec(),
        }
    }

    /// Whether the loops close at `z` with the flat parameter values `p`.
    pub fn closes(self, p: &[f64], z: &[f64]) -> bool {
        match self {
            MechanismKind::Prrr3 => Prrr3::closes(&Prrr3::params(p), &SVector::<f64, 4>::from_column_slice(z)),
            MechanismKind::Arm2r => Arm2r::closes(&Arm2r::params(p), &SVector::<f64, 2>::from_column_slice(z)),
        }
    }
}

/// Unit vector at angle `a`.
#[inline]
pub(crate) fn u(a: f64) -> nalgebra::Vector2<f64> {
    let (s, c) = a.sin_cos();
    nalgebra::Vector2::new(c, s)
}

/// Inertia block and Christoffel block of one two-link chain (docs/model.md section 3),
/// for the elbow angle's `(cos psi, sin psi)` and joint rates `(theta_dot, psi_dot)`.
/// `i1`, `i2` are the links' inertias about their centres of mass.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn chain_blocks<T: Real>(
    l1: T,
    m1: T,
    m2: T,
    a1: T,
    a2: T,
    i1: T,
    i2: T,
    (c, s): (T, T),
    theta_dot: T,
    psi_dot: T,
) -> ([[T; 2]; 2], [[T; 2]; 2]) {
    let m_tt = i1 + m1 * a1 * a1 + i2 + m2 * (l1 * l1 + a2 * a2 + l1 * a2 * c * 2.0);
    let m_tp = i2 + m2 * (a2 * a2 + l1 * a2 * c);
    let m_pp = i2 + m2 * a2 * a2;
    let h = m2 * l1 * a2 * s;
    let mass = [[m_tt, m_tp], [m_tp, m_pp]];
    let coriolis = [[-(h * psi_dot), -(h * (theta_dot + psi_dot))], [h * theta_dot, T::zero()]];
    (mass, coriolis)
}
