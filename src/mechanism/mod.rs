//! Mechanisms: the robots whose equations of motion the engine integrates.
//!
//! A mechanism is an *instance*, not a type with tables in constants: a robot
//! read from a file at run time builds its parameter table, its coordinates
//! and its metric names as data, exactly as the built-ins do. The contract
//! has three layers, so that a new robot writes only what it must:
//!
//! - [`Mechanism`] (object-safe, `&self`): what validation, the study file and
//!   the output writers need — name, coordinates (hence the number of them),
//!   the parameter table, the default task, whether a pose is reachable, and
//!   the names of the reported metrics.
//! - [`Dynamics<N>`]: the scalar model at a fixed number `N` of independent
//!   coordinates — reduced matrices `M~`, `C~`, `E~` of one robot at one
//!   state, and the metrics it reports there.
//! - [`Batched<N>`]: the same for [`LANES`] robots at once, for speed.
//!   [`Lanewise`] implements it for any [`Dynamics<N>`] by looping over the
//!   lanes, so a new robot needs only the scalar methods; the 3-(P)RRR and
//!   the URDF robots have lane code of their own.
//!
//! A plan carries an [`AnyMechanism`]: the one enum of instances, and the one
//! place where a runtime coordinate count meets fixed-size code
//! ([`AnyMechanism::visit`] calls a generic visitor with a concrete
//! `Batched<N>`). A robot whose `N` is data (a serial chain of 1 to
//! [`MAX_COORDINATES`] joints) matches on it there, once, and hands the
//! engine its fixed-size view.

mod arm2r;
pub mod labels;
mod prrr3;
pub mod urdf;

pub use arm2r::Arm2r;
pub use prrr3::Prrr3;
pub use urdf::{Serial, Urdf};

use std::fmt;

use nalgebra::{SMatrix, SVector};

use crate::factor::Square;
use crate::lanes::{LANES, Lanes, Real};

/// The most independent coordinates a mechanism may have: the fixed-size code
/// is compiled for `N = 1 ..= 12` (a torso and a 7-joint arm, a humanoid's
/// arm from the pelvis), and each `N` is a separate build of the engine.
pub const MAX_COORDINATES: usize = crate::serial::MAX_JOINTS;

/// The most metrics a mechanism may report per sample and step (a 12-joint
/// serial robot reports `e_q`, `e_x`, `q_1 ..= q_12`, `track_q`, `track_x`,
/// `dev_q`, `dev_x`, `tau` and `tau_max`); the engine keeps one sample's
/// values in a fixed-size record of this many plus one.
pub const MAX_METRICS: usize = 20;

/// The metrics of the commanded torques, which every mechanism reports
/// after its own: the Euclidean norm of `tau` (N m, or N for a prismatic
/// actuator; summed in coordinate order) and the largest `|tau_i|`. The
/// engine writes them, from the torques the law commanded over the step.
pub const TORQUE_METRICS: [&str; 2] = ["tau", "tau_max"];

/// What a state's metrics compare it with at one step: the task's final
/// pose (`e_*`), the reference trajectory at the step's time (`track_*`)
/// and the nominal sample at the same step (`dev_*`, docs/model.md
/// section 6). Each is a [`Dynamics::target`] of the nominal robot.
#[derive(Clone, Copy, Debug)]
pub struct Targets<'a, T> {
    pub end: &'a T,
    pub reference: &'a T,
    pub nominal: &'a T,
}

/// One named group of physical parameters (`l1`, three elements, one per limb).
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDef {
    /// Name used in study files (`[mechanism.parameters]`, `[uncertainty.parametric.std]`).
    pub name: String,
    /// Nominal values, one per element of the group.
    pub nominal: Vec<f64>,
    /// Default standard deviation of the zero-mean Gaussian perturbation, in `unit`.
    pub std: Vec<f64>,
    /// Unit of the values, for documentation and error messages.
    pub unit: String,
    /// What the parameter means.
    pub doc: String,
    /// Allowed nominal values: `Positive`, `Sign` (exactly +1 or -1) or `Any`.
    pub domain: Domain,
}

/// The values a nominal parameter may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Domain {
    Any,
    /// Strictly positive; the parametric model redraws a draw that is not.
    Positive,
    Sign,
}

impl ParamDef {
    /// A group of `nominal.len()` values, all with default deviation `std`.
    pub fn new(name: &str, nominal: &[f64], std: f64, unit: &str, domain: Domain, doc: &str) -> ParamDef {
        ParamDef {
            name: name.into(),
            nominal: nominal.to_vec(),
            std: vec![std; nominal.len()],
            unit: unit.into(),
            doc: doc.into(),
            domain,
        }
    }

    pub fn len(&self) -> usize {
        self.nominal.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nominal.is_empty()
    }
}

/// The reduced equations of motion at one state: `M~ zdd + C~ zd + g = E~ tau`.
///
/// `C~` is everything proportional to the rates (a serial robot's viscous
/// joint damping `D` included: its `C~` is `C + D`), and `g` the torques
/// that depend on the pose alone. The built-ins are horizontal and have no
/// gravity: their `g` is zero, and subtracting an exact zero leaves every
/// force bit for bit as it was.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reduced<const N: usize> {
    pub m: SMatrix<f64, N, N>,
    pub c: SMatrix<f64, N, N>,
    pub e: SMatrix<f64, N, N>,
    pub g: SVector<f64, N>,
}

/// The reduced matrices of a batch of samples, as rows of [`Lanes`]: lane
/// `j` belongs to sample `j`, and `closes[j]` says whether its loops close
/// (where they do not, its lane is garbage).
#[derive(Clone, Copy, Debug)]
pub struct ReducedBatch<const N: usize> {
    pub m: Square<Lanes, N>,
    pub c: Square<Lanes, N>,
    pub e: Square<Lanes, N>,
    pub g: [Lanes; N],
    pub closes: [bool; LANES],
}

impl<const N: usize> ReducedBatch<N> {
    /// The batch of `LANES` one-sample results.
    pub fn of(lanes: &[Option<Reduced<N>>; LANES]) -> ReducedBatch<N> {
        let mut batch = ReducedBatch {
            m: [[Lanes::zero(); N]; N],
            c: [[Lanes::zero(); N]; N],
            e: [[Lanes::zero(); N]; N],
            g: [Lanes::zero(); N],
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
        self.closes[j].then(|| Reduced {
            m: lane(&self.m),
            c: lane(&self.c),
            e: lane(&self.e),
            g: SVector::from_fn(|r, _| self.g[r].0[j]),
        })
    }

    /// Puts `r` in lane `j`; `None` marks the lane as not closing.
    pub fn set(&mut self, j: usize, r: Option<&Reduced<N>>) {
        self.closes[j] = r.is_some();
        if let Some(r) = r {
            for row in 0..N {
                self.g[row].0[j] = r.g[row];
                for col in 0..N {
                    self.m[row][col].0[j] = r.m[(row, col)];
                    self.c[row][col].0[j] = r.c[(row, col)];
                    self.e[row][col].0[j] = r.e[(row, col)];
                }
            }
        }
    }
}

/// What validation, the study file and the output writers know of a robot:
/// everything that does not depend on a fixed number of coordinates.
///
/// Parameters travel as a flat array of `f64`, laid out group after group in
/// [`Mechanism::table`] order.
pub trait Mechanism: Send + Sync + fmt::Debug {
    /// Name in study files (`mechanism.kind`).
    fn name(&self) -> &str;
    /// Names of the independent coordinates z, with units; their number is
    /// the mechanism's number of coordinates and of actuators.
    fn coordinates(&self) -> Vec<String>;
    /// The parameter groups, in flat-array order.
    fn table(&self) -> &[ParamDef];
    /// Default initial and final coordinates of the task.
    fn default_z0(&self) -> Vec<f64>;
    fn default_z_end(&self) -> Vec<f64>;
    /// Whether the robot with flat parameter values `p` can be at `z`
    /// (every loop closes away from its folds; joint limits, for a robot that
    /// has them). Validation refuses a task pose for which it is false.
    fn closes_at(&self, p: &[f64], z: &[f64]) -> bool;
    /// Names of the metrics that [`Dynamics::metrics`] writes for a state,
    /// in its order: the errors to the final pose, the robot's own
    /// outputs, then the `track_*` and `dev_*` errors.
    fn state_metrics(&self) -> Vec<String>;

    /// Names of every metric the mechanism reports per sample and step,
    /// the order of [`crate::stats::StepSummary::metrics`] for a study
    /// that selects none: [`Mechanism::state_metrics`], then
    /// [`TORQUE_METRICS`]. A metric named `e_x` (and `e_phi`, where there
    /// is one) feeds the run summary.
    fn metric_names(&self) -> Vec<String> {
        let mut names = self.state_metrics();
        names.extend(TORQUE_METRICS.map(String::from));
        names
    }

    /// Whether the robot's equations have a gravity term `g` (the built-ins
    /// are horizontal: they have none, and refuse a gravity dispersion).
    fn has_gravity(&self) -> bool {
        false
    }

    /// Why the robot with flat parameters `p` cannot be at `z`, or `None`
    /// where [`Mechanism::closes_at`] holds: what validation says of a task pose.
    fn pose_refusal(&self, p: &[f64], z: &[f64]) -> Option<String> {
        (!self.closes_at(p, z))
            .then(|| format!("the {} cannot reach this pose: a limb cannot close (or is at a fold)", self.name()))
    }

    /// Where a running sample's coordinates may be before the sample counts
    /// as diverged and is lost (lower and upper bound per coordinate). The
    /// default is unbounded: the rate bound `task.max_rate` and finiteness
    /// catch a diverging built-in.
    fn coordinate_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![f64::NEG_INFINITY; self.dof()], vec![f64::INFINITY; self.dof()])
    }

    /// Number of independent coordinates (and of actuators).
    fn dof(&self) -> usize {
        self.coordinates().len()
    }

    /// Nominal values of the table, flattened.
    fn nominal_values(&self) -> Vec<f64> {
        self.table().iter().flat_map(|d| d.nominal.iter().copied()).collect()
    }

    /// Default standard deviations of the table, flattened.
    fn std_values(&self) -> Vec<f64> {
        self.table().iter().flat_map(|d| d.std.iter().copied()).collect()
    }
}

/// The scalar model of a robot with `N` independent coordinates and `N`
/// actuators: one robot at one state.
pub trait Dynamics<const N: usize>: Mechanism + Clone + 'static {
    /// A flat parameter array ([`Mechanism::table`] order), as the model
    /// indexes it: `[f64; P]` for a built-in, a `Vec<f64>` for a robot
    /// whose table is data.
    type Params: Clone + Send + Sync + AsRef<[f64]> + AsMut<[f64]>;

    /// A parameter set made ready for [`Dynamics::reduced_with`]: whatever
    /// depends on the parameters alone (for the 3-(P)RRR, the sines and
    /// cosines of its angles), worked out once per set instead of at every
    /// state. Every sample-step evaluates the model at least once, so this
    /// is paid for many times over.
    type Prepared: Clone + Send + Sync;

    /// What the metrics compare a state with (the pose at the task's end).
    type Target: Clone + Send + Sync;

    /// Builds the flat array from `values` (of the table's total length).
    fn params(&self, values: &[f64]) -> Self::Params;

    /// Whether every kinematic loop closes at `z` with parameters `p`
    /// (away from folds, see docs/model.md section 2).
    fn closes(&self, p: &Self::Params, z: &SVector<f64, N>) -> bool;

    /// Prepares `p`, reusing the work done for `base` (typically the nominal
    /// set, of which `p` is a perturbation) wherever `p` agrees with it. The
    /// result is the same, bit for bit, with or without `base`.
    fn prepare(&self, p: &Self::Params, base: Option<&Self::Prepared>) -> Self::Prepared;

    /// The reduced matrices at `(z, zd)`, or `None` where the loops cannot close.
    fn reduced_with(&self, p: &Self::Prepared, z: &SVector<f64, N>, zd: &SVector<f64, N>) -> Option<Reduced<N>>;

    /// `E~` alone (what the controller needs), or `None` where the loops cannot close.
    /// It does not depend on the rates.
    fn input_matrix_with(&self, p: &Self::Prepared, z: &SVector<f64, N>) -> Option<SMatrix<f64, N, N>> {
        self.reduced_with(p, z, &SVector::zeros()).map(|r| r.e)
    }

    /// Whether `E~` is the same at every state and for every drawn robot
    /// (a serial robot's gears): the engine then works out what the law
    /// needs of it once per run instead of at every step, with the same bits.
    fn input_is_constant(&self) -> bool {
        false
    }

    /// The target of the metrics for the (nominal) parameters `p` and the
    /// task's final coordinates `z_end`, worked out once per run.
    fn target(&self, p: &Self::Params, z_end: &SVector<f64, N>) -> Self::Target;

    /// The state's metrics at `z` against `targets` (computed with the
    /// nominal parameters `p`), written into `out` in
    /// [`Mechanism::state_metrics`] order.
    fn metrics(&self, p: &Self::Params, targets: &Targets<Self::Target>, z: &SVector<f64, N>, out: &mut [f64]);

    /// [`Dynamics::reduced_with`] for a parameter set used once.
    fn reduced(&self, p: &Self::Params, z: &SVector<f64, N>, zd: &SVector<f64, N>) -> Option<Reduced<N>> {
        self.reduced_with(&self.prepare(p, None), z, zd)
    }

    /// [`Dynamics::input_matrix_with`] for a parameter set used once.
    fn input_matrix(&self, p: &Self::Params, z: &SVector<f64, N>) -> Option<SMatrix<f64, N, N>> {
        self.input_matrix_with(&self.prepare(p, None), z)
    }
}

/// The model for [`LANES`] robots at once, lane `j` with robot `j`: what the
/// engine calls. Each lane gets exactly the bits the scalar call gives it;
/// only the speed differs. [`Lanewise`] is the version that loops.
pub trait Batched<const N: usize>: Dynamics<N> {
    /// [`LANES`] prepared sets side by side: each sample of a batch may be its own robot.
    type Batch: Clone + Send + Sync;

    fn batch(&self, sets: [&Self::Prepared; LANES]) -> Self::Batch;

    /// Sets parameter `index` (flat-array order) of lane `lane`'s robot in a
    /// batch. The lane's derived values are stale until
    /// [`Batched::prepare_lane`]: a perturbed robot is written straight
    /// into its lane, without a parameter set of its own to copy and transpose.
    fn set_lane_param(&self, batch: &mut Self::Batch, lane: usize, index: usize, value: f64);

    /// Re-derives lane `lane` of a batch after [`Batched::set_lane_param`],
    /// reusing `base`'s work where the lane agrees with it: the lane then
    /// holds the bits that [`Dynamics::prepare`] and [`Batched::batch`] give.
    fn prepare_lane(&self, batch: &mut Self::Batch, lane: usize, base: &Self::Prepared);

    /// [`Dynamics::reduced_with`] for every lane, at `(z[j], zd[j])`.
    fn reduced_batch(&self, p: &Self::Batch, z: &[Lanes; N], zd: &[Lanes; N]) -> ReducedBatch<N>;

    /// [`Dynamics::input_matrix_with`] for every lane, with whether each lane's loops close.
    fn input_matrix_batch(&self, p: &Self::Batch, z: &[Lanes; N]) -> (Square<Lanes, N>, [bool; LANES]);

    /// [`Dynamics::metrics`] at every lane's state, lane `j` (at `z[j]`)
    /// into `out[j]`, with the bits of the one-state call. This default
    /// calls it lane after lane.
    fn metrics_batch(
        &self,
        p: &Self::Params,
        targets: &Targets<Self::Target>,
        z: &[Lanes; N],
        out: [&mut [f64]; LANES],
    ) {
        for (l, out) in out.into_iter().enumerate() {
            self.metrics(p, targets, &SVector::from_fn(|i, _| z[i].0[l]), out);
        }
    }
}

/// Any [`Dynamics`] as a [`Batched`] one, lane after lane: the batched
/// extension a robot gets without writing lane code of its own.
#[derive(Clone, Debug, PartialEq)]
pub struct Lanewise<M>(pub M);

/// One lane of a [`Lanewise`] batch: the robot's parameters and their prepared form.
#[derive(Clone, Debug)]
pub struct Lane<P, Q> {
    params: P,
    prepared: Q,
}

impl<M: Mechanism> Mechanism for Lanewise<M> {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn coordinates(&self) -> Vec<String> {
        self.0.coordinates()
    }
    fn table(&self) -> &[ParamDef] {
        self.0.table()
    }
    fn default_z0(&self) -> Vec<f64> {
        self.0.default_z0()
    }
    fn default_z_end(&self) -> Vec<f64> {
        self.0.default_z_end()
    }
    fn closes_at(&self, p: &[f64], z: &[f64]) -> bool {
        self.0.closes_at(p, z)
    }
    fn state_metrics(&self) -> Vec<String> {
        self.0.state_metrics()
    }
    fn has_gravity(&self) -> bool {
        self.0.has_gravity()
    }
    fn pose_refusal(&self, p: &[f64], z: &[f64]) -> Option<String> {
        self.0.pose_refusal(p, z)
    }
}

impl<M: Dynamics<N>, const N: usize> Dynamics<N> for Lanewise<M> {
    type Params = M::Params;
    /// The parameters travel with their prepared form, so that a lane can be
    /// re-prepared after [`Batched::set_lane_param`].
    type Prepared = Lane<M::Params, M::Prepared>;
    type Target = M::Target;

    fn params(&self, values: &[f64]) -> M::Params {
        self.0.params(values)
    }
    fn closes(&self, p: &M::Params, z: &SVector<f64, N>) -> bool {
        self.0.closes(p, z)
    }
    fn prepare(&self, p: &M::Params, base: Option<&Self::Prepared>) -> Self::Prepared {
        Lane { params: p.clone(), prepared: self.0.prepare(p, base.map(|b| &b.prepared)) }
    }
    fn reduced_with(&self, p: &Self::Prepared, z: &SVector<f64, N>, zd: &SVector<f64, N>) -> Option<Reduced<N>> {
        self.0.reduced_with(&p.prepared, z, zd)
    }
    fn input_matrix_with(&self, p: &Self::Prepared, z: &SVector<f64, N>) -> Option<SMatrix<f64, N, N>> {
        self.0.input_matrix_with(&p.prepared, z)
    }
    fn target(&self, p: &M::Params, z_end: &SVector<f64, N>) -> M::Target {
        self.0.target(p, z_end)
    }
    fn input_is_constant(&self) -> bool {
        self.0.input_is_constant()
    }
    fn metrics(&self, p: &M::Params, targets: &Targets<M::Target>, z: &SVector<f64, N>, out: &mut [f64]) {
        self.0.metrics(p, targets, z, out)
    }
}

impl<M: Dynamics<N>, const N: usize> Batched<N> for Lanewise<M> {
    type Batch = [Self::Prepared; LANES];

    fn batch(&self, sets: [&Self::Prepared; LANES]) -> Self::Batch {
        sets.map(|s| s.clone())
    }

    fn set_lane_param(&self, batch: &mut Self::Batch, lane: usize, index: usize, value: f64) {
        batch[lane].params.as_mut()[index] = value;
    }

    fn prepare_lane(&self, batch: &mut Self::Batch, lane: usize, base: &Self::Prepared) {
        let lane = &mut batch[lane];
        lane.prepared = self.0.prepare(&lane.params, Some(&base.prepared));
    }

    fn reduced_batch(&self, p: &Self::Batch, z: &[Lanes; N], zd: &[Lanes; N]) -> ReducedBatch<N> {
        ReducedBatch::of(&std::array::from_fn(|j| self.reduced_with(&p[j], &lane_of(z, j), &lane_of(zd, j))))
    }

    fn input_matrix_batch(&self, p: &Self::Batch, z: &[Lanes; N]) -> (Square<Lanes, N>, [bool; LANES]) {
        let mut e = [[Lanes::zero(); N]; N];
        let mut closes = [false; LANES];
        for (j, set) in p.iter().enumerate() {
            if let Some(m) = self.input_matrix_with(set, &lane_of(z, j)) {
                closes[j] = true;
                for (r, row) in e.iter_mut().enumerate() {
                    for (c, x) in row.iter_mut().enumerate() {
                        x.0[j] = m[(r, c)];
                    }
                }
            }
        }
        (e, closes)
    }
}

/// Lane `j` of a batch of vectors.
fn lane_of<const N: usize>(v: &[Lanes; N], j: usize) -> SVector<f64, N> {
    SVector::from_fn(|i, _| v[i].0[j])
}

/// Code that runs on one mechanism at its fixed number of coordinates: the
/// engine, and anything else that needs the model at full speed.
pub trait Visit {
    type Output;
    fn visit<M: Batched<N>, const N: usize>(self, mechanism: &M) -> Self::Output;
}

/// The mechanism a plan carries: an instance, with its data.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyMechanism {
    Prrr3(Prrr3),
    Arm2r(Lanewise<Arm2r>),
    /// A serial robot read from URDF (`mechanism.kind = "urdf"`).
    Urdf(Urdf),
}

impl AnyMechanism {
    /// Names of the built-in mechanisms, as a study names them.
    pub const BUILTIN: [&'static str; 2] = ["prrr3", "arm2r"];

    /// The built-in mechanism called `name`, with its nominal table: the
    /// single place that maps a name to an instance.
    pub fn builtin(name: &str) -> Option<AnyMechanism> {
        match name {
            "prrr3" => Some(AnyMechanism::Prrr3(Prrr3::new())),
            "arm2r" => Some(AnyMechanism::Arm2r(Lanewise(Arm2r::new()))),
            _ => None,
        }
    }

    /// Every built-in mechanism.
    pub fn builtins() -> impl Iterator<Item = AnyMechanism> {
        Self::BUILTIN.into_iter().map(|n| Self::builtin(n).expect("a built-in name"))
    }

    /// The mechanism as the object-safe description.
    pub fn describe(&self) -> &dyn Mechanism {
        match self {
            AnyMechanism::Prrr3(m) => m,
            AnyMechanism::Arm2r(m) => m,
            AnyMechanism::Urdf(m) => m.describe(),
        }
    }

    /// Runs `v` on the fixed-size model: the one dispatch from a runtime
    /// mechanism to compiled code.
    pub fn visit<V: Visit>(&self, v: V) -> V::Output {
        match self {
            AnyMechanism::Prrr3(m) => v.visit::<Prrr3, 4>(m),
            AnyMechanism::Arm2r(m) => v.visit::<Lanewise<Arm2r>, 2>(m),
            AnyMechanism::Urdf(u) => urdf::with_serial!(u, m, N => v.visit::<Serial<N>, N>(m.as_ref())),
        }
    }
}

impl Mechanism for AnyMechanism {
    fn name(&self) -> &str {
        self.describe().name()
    }
    fn coordinates(&self) -> Vec<String> {
        self.describe().coordinates()
    }
    fn table(&self) -> &[ParamDef] {
        self.describe().table()
    }
    fn default_z0(&self) -> Vec<f64> {
        self.describe().default_z0()
    }
    fn default_z_end(&self) -> Vec<f64> {
        self.describe().default_z_end()
    }
    fn closes_at(&self, p: &[f64], z: &[f64]) -> bool {
        self.describe().closes_at(p, z)
    }
    fn state_metrics(&self) -> Vec<String> {
        self.describe().state_metrics()
    }
    fn has_gravity(&self) -> bool {
        self.describe().has_gravity()
    }
    fn pose_refusal(&self, p: &[f64], z: &[f64]) -> Option<String> {
        self.describe().pose_refusal(p, z)
    }
}

/// A plan is serialized with its mechanism's name (the table is in the study).
impl serde::Serialize for AnyMechanism {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// Task-space outputs of the planar built-ins, from which they report
/// [`PLANAR_METRICS`].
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

/// The state metrics of the planar built-ins, in this order: position
/// error to the final pose (m), orientation error to it (rad), x_E (m),
/// y_E (m), phi_E (rad), delta (m); the same two errors to the reference
/// at the step (`track_*`) and to the nominal sample at the step (`dev_*`).
pub const PLANAR_METRICS: [&str; 10] =
    ["e_x", "e_phi", "x_e", "y_e", "phi_e", "delta", "track_x", "track_phi", "dev_x", "dev_phi"];

impl Pose {
    /// [`PLANAR_METRICS`] at this pose, against `targets`.
    #[inline]
    pub fn metrics(&self, targets: &Targets<Pose>, out: &mut [f64]) {
        let (e_x, e_phi) = self.errors(targets.end);
        let (track_x, track_phi) = self.errors(targets.reference);
        let (dev_x, dev_phi) = self.errors(targets.nominal);
        out[..10]
            .copy_from_slice(&[e_x, e_phi, self.x, self.y, self.phi, self.delta, track_x, track_phi, dev_x, dev_phi]);
    }

    /// The distance of the end effectors (m) and the difference of the orientations (rad).
    #[inline]
    fn errors(&self, target: &Pose) -> (f64, f64) {
        let (dx, dy) = (self.x - target.x, self.y - target.y);
        // Errors are far from overflow: the plain root, not the slower `hypot`.
        ((dx * dx + dy * dy).sqrt(), (self.phi - target.phi).abs())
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
