//! A serial robot read from URDF, as a mechanism the engine runs
//! (docs/model.md, "Serial robots (URDF)").
//!
//! [`crate::serial`] knows the physics of a chain; this file is the
//! contract's side of it. A URDF robot arrives as text at validation, so
//! everything the built-ins keep in code is data here: the parameter table
//! (eight random-variable parameters per joint), the coordinates (the joints),
//! the metrics (`e_q`, `e_x`, `q_1 ..= q_n`, `track_q`, `track_x`,
//! `dev_q`, `dev_x`) and the joint count, which
//! [`Urdf`] turns into one fixed-size [`Serial<N>`] per count: the only
//! place a runtime joint count meets the engine's compiled code.
//!
//! The plant of a URDF robot is `M q̈ + (C + D) q̇ + g = B τ`: the viscous
//! damping joins the Christoffel matrix in `C~` (both act on the rates,
//! and the random-matrix germ on `C~` then perturbs them together), `g`
//! is the gravity term that the built-ins do not have, and `E~ = B`.

use std::collections::BTreeMap;
use std::sync::Arc;

use nalgebra::{SMatrix, SVector, Vector3};

use super::{Batched, Domain, Dynamics, Mechanism, ParamDef, Reduced, ReducedBatch, Targets};
use crate::factor::Square;
use crate::lanes::{LANES, Lanes, Real};
use crate::serial::kernel::{self, Bodies, Matrices};
use crate::serial::params::VALUES_PER_JOINT;
use crate::serial::{Chain, Dispersions, JointKind, ParamKind, SerialError, SerialRobot};

/// Name of the URDF mechanism in study files (`mechanism.kind`).
pub const URDF: &str = "urdf";

/// The names of the study's dispersions of a URDF robot's random-variable
/// model (`uncertainty.parametric.dispersion`), each overridable per body or
/// joint as `<name>.<link>` (`<name>.<joint>` for `origin`).
pub const DISPERSIONS: [&str; 4] = ["mass", "inertia", "com", "origin"];

/// What a URDF study says of its robot, besides the nominal overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfSpec {
    /// The URDF document.
    pub text: String,
    /// The path the study file gave, relative to it (a label only).
    pub path: Option<String>,
    pub base_link: Option<String>,
    pub tip_link: Option<String>,
    /// Gravity in the base frame, m/s².
    pub gravity: Vector3<f64>,
    /// Per-joint scale of B, `None` for the URDF's own (1).
    pub gear: Option<Vec<f64>>,
    /// Per-joint viscous damping, `None` for the file's.
    pub damping: Option<Vec<f64>>,
    /// Positions of joints off the chain, by name; the others at their defaults.
    pub locked: BTreeMap<String, f64>,
    pub dispersions: Dispersions,
}

/// The description every joint count shares.
#[derive(Debug, PartialEq)]
pub struct Description {
    pub spec: UrdfSpec,
    /// The validated chain, gears and damping applied.
    pub chain: Chain,
    table: Vec<ParamDef>,
    coordinates: Vec<String>,
    metrics: Vec<String>,
}

/// A URDF robot with `N` joints: the description and the nominal robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Serial<const N: usize> {
    description: Arc<Description>,
    robot: SerialRobot<N>,
}

/// What the metrics compare a state with: the task's final joints and the
/// nominal robot's tip there, with the nominal robot that finds the tip.
#[derive(Clone, Debug)]
pub struct Target<const N: usize> {
    robot: SerialRobot<N>,
    q_end: SVector<f64, N>,
    tip: Vector3<f64>,
}

impl<const N: usize> Target<N> {
    /// The joint error and the tip's distance (`e_q`, `e_x`, or their
    /// `track_*` and `dev_*` counterparts) of the state `q` whose tip is
    /// `tip`, of one state or of a batch side by side: one formula for
    /// both, so that a lane's metrics are the one-state call's bits.
    #[inline(always)]
    fn errors<R: Real>(&self, q: &[R; N], tip: &[R; 3]) -> (R, R) {
        let e_q = norm(q.iter().zip(self.q_end.iter()).map(|(&q, &end)| q - R::splat(end)));
        let e_x = norm(tip.iter().zip(self.tip.iter()).map(|(&x, &target)| x - R::splat(target)));
        (e_q, e_x)
    }
}

/// The state metrics at `q` against `targets`, of one state or of a batch:
/// the tip is found once (its sines and cosines are most of the cost) and
/// measured from the three targets. The order of [`Mechanism::state_metrics`]
/// without the joints, which the callers copy themselves.
#[inline(always)]
fn serial_errors<R: Real, const N: usize>(targets: &Targets<Target<N>>, q: &[R; N]) -> [R; 6] {
    let tip = targets.end.robot.tip_at(q);
    let (e_q, e_x) = targets.end.errors(q, &tip);
    let (track_q, track_x) = targets.reference.errors(q, &tip);
    let (dev_q, dev_x) = targets.nominal.errors(q, &tip);
    [e_q, e_x, track_q, track_x, dev_q, dev_x]
}

/// The Euclidean norm, summed in order.
#[inline(always)]
fn norm<R: Real>(v: impl Iterator<Item = R>) -> R {
    let mut sum = R::zero();
    for x in v {
        sum += x * x;
    }
    sum.sqrt()
}

/// The state metrics of a serial robot of `joints` joints, in order (its
/// [`Mechanism::state_metrics`]; [`super::TORQUE_METRICS`] follow them).
pub fn state_metrics(joints: usize) -> Vec<String> {
    let errors = ["e_q", "e_x"].into_iter().map(String::from);
    let positions = (1..=joints).map(|i| format!("q_{i}"));
    let against = ["track_q", "track_x", "dev_q", "dev_x"].into_iter().map(String::from);
    errors.chain(positions).chain(against).collect()
}

/// A URDF robot of any supported joint count.
#[derive(Clone, Debug, PartialEq)]
pub enum Urdf {
    J1(Box<Serial<1>>),
    J2(Box<Serial<2>>),
    J3(Box<Serial<3>>),
    J4(Box<Serial<4>>),
    J5(Box<Serial<5>>),
    J6(Box<Serial<6>>),
    J7(Box<Serial<7>>),
    J8(Box<Serial<8>>),
    J9(Box<Serial<9>>),
    J10(Box<Serial<10>>),
    J11(Box<Serial<11>>),
    J12(Box<Serial<12>>),
}

/// Runs `$body` with `$m` bound to the fixed-size mechanism and `$n` its joint count.
macro_rules! with_serial {
    ($urdf:expr, $m:ident, $n:ident => $body:expr) => {
        match $urdf {
            Urdf::J1($m) => {
                const $n: usize = 1;
                $body
            }
            Urdf::J2($m) => {
                const $n: usize = 2;
                $body
            }
            Urdf::J3($m) => {
                const $n: usize = 3;
                $body
            }
            Urdf::J4($m) => {
                const $n: usize = 4;
                $body
            }
            Urdf::J5($m) => {
                const $n: usize = 5;
                $body
            }
            Urdf::J6($m) => {
                const $n: usize = 6;
                $body
            }
            Urdf::J7($m) => {
                const $n: usize = 7;
                $body
            }
            Urdf::J8($m) => {
                const $n: usize = 8;
                $body
            }
            Urdf::J9($m) => {
                const $n: usize = 9;
                $body
            }
            Urdf::J10($m) => {
                const $n: usize = 10;
                $body
            }
            Urdf::J11($m) => {
                const $n: usize = 11;
                $body
            }
            Urdf::J12($m) => {
                const $n: usize = 12;
                $body
            }
        }
    };
}
pub(crate) use with_serial;

impl Urdf {
    /// The robot `spec` describes, or why not.
    pub fn new(spec: UrdfSpec) -> Result<Urdf, SerialError> {
        let (base, tip) = (spec.base_link.as_deref(), spec.tip_link.as_deref());
        let mut chain = Chain::from_urdf_locking(&spec.text, base, tip, &spec.locked)?;
        if let Some(gear) = &spec.gear {
            for (joint, &g) in chain.joints.iter_mut().zip(gear) {
                joint.gear = g;
            }
        }
        if let Some(damping) = &spec.damping {
            for (joint, &d) in chain.joints.iter_mut().zip(damping) {
                joint.damping = d;
            }
        }
        let params = chain.parameters(&spec.dispersions)?;
        let table = params
            .iter()
            .map(|p| {
                let domain = match p.kind {
                    ParamKind::Mass | ParamKind::Inertia => Domain::Positive,
                    ParamKind::Com(_) | ParamKind::Origin(_) => Domain::Any,
                };
                let doc = match p.kind {
                    ParamKind::Mass => "body mass",
                    ParamKind::Com(_) => "centre of mass coordinate, body frame",
                    ParamKind::Inertia => {
                        "factor on the whole rotational inertia about the centre of mass (1: the file's)"
                    }
                    ParamKind::Origin(_) => "joint origin coordinate in the frame of the body before it",
                };
                ParamDef::new(&p.name, &[p.nominal], p.std, p.unit, domain, doc)
            })
            .collect();
        let coordinates = chain
            .joints
            .iter()
            .map(|j| format!("{} ({})", j.name, if j.kind == JointKind::Prismatic { "m" } else { "rad" }))
            .collect();
        let metrics = state_metrics(chain.dof());
        let gravity = spec.gravity;
        let description = Arc::new(Description { spec, chain, table, coordinates, metrics });
        let chain = &description.chain;
        let robot = crate::serial::Robot::new(chain, gravity)?;
        macro_rules! wrap {
            ($variant:ident, $r:expr) => {
                Urdf::$variant(Box::new(Serial { description: description.clone(), robot: *$r }))
            };
        }
        use crate::serial::Robot;
        Ok(match robot {
            Robot::J1(r) => wrap!(J1, r),
            Robot::J2(r) => wrap!(J2, r),
            Robot::J3(r) => wrap!(J3, r),
            Robot::J4(r) => wrap!(J4, r),
            Robot::J5(r) => wrap!(J5, r),
            Robot::J6(r) => wrap!(J6, r),
            Robot::J7(r) => wrap!(J7, r),
            Robot::J8(r) => wrap!(J8, r),
            Robot::J9(r) => wrap!(J9, r),
            Robot::J10(r) => wrap!(J10, r),
            Robot::J11(r) => wrap!(J11, r),
            Robot::J12(r) => wrap!(J12, r),
        })
    }

    /// The robot as the object-safe description.
    pub fn describe(&self) -> &dyn Mechanism {
        with_serial!(self, m, _N => m.as_ref())
    }

    /// What the study said of the robot.
    pub fn description(&self) -> &Description {
        with_serial!(self, m, _N => &m.description)
    }

    /// Why the nominal parameters `values` are not a physical robot, naming
    /// the body, or `None`.
    pub fn unphysical(&self, values: &[f64]) -> Option<String> {
        self.description().chain.with_values(values).err().map(|e| e.to_string())
    }
}

impl<const N: usize> Serial<N> {
    fn joint_limits(&self) -> [(f64, f64); N] {
        self.robot.limits()
    }
}

impl<const N: usize> Mechanism for Serial<N> {
    fn name(&self) -> &str {
        URDF
    }

    fn coordinates(&self) -> Vec<String> {
        self.description.coordinates.clone()
    }

    fn table(&self) -> &[ParamDef] {
        &self.description.table
    }

    /// None: a URDF study gives its own task (validation asks for it).
    fn default_z0(&self) -> Vec<f64> {
        Vec::new()
    }

    fn default_z_end(&self) -> Vec<f64> {
        Vec::new()
    }

    fn closes_at(&self, p: &[f64], z: &[f64]) -> bool {
        self.pose_refusal(p, z).is_none()
    }

    fn pose_refusal(&self, p: &[f64], z: &[f64]) -> Option<String> {
        if let Err(e) = self.description.chain.with_values(p) {
            return Some(format!("the nominal robot is not physical: {e}"));
        }
        let joints = &self.description.chain.joints;
        z.iter().zip(self.joint_limits()).zip(joints).find_map(|((&x, (lo, hi)), joint)| {
            (!(x >= lo && x <= hi))
                .then(|| format!("joint \"{}\" at {x} is outside its limits [{lo}, {hi}]", joint.name))
        })
    }

    fn state_metrics(&self) -> Vec<String> {
        self.description.metrics.clone()
    }

    fn has_gravity(&self) -> bool {
        true
    }

    /// A limited joint may overshoot its limits (nothing in the model
    /// enforces them), but a joint more than its range (at least 1 rad or
    /// 1 m) beyond either limit has diverged.
    fn coordinate_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let margin = |(lo, hi): (f64, f64)| if lo.is_finite() && hi.is_finite() { (hi - lo).max(1.0) } else { 0.0 };
        let limits = self.joint_limits();
        (limits.iter().map(|&l| l.0 - margin(l)).collect(), limits.iter().map(|&l| l.1 + margin(l)).collect())
    }
}

/// A draw of a URDF robot as the engine keeps it: its parameter values (so
/// that a batch lane can be perturbed in place) and the robot they make,
/// `None` when that is not physical (the engine redraws it and counts the
/// redraw).
#[derive(Clone, Debug)]
pub struct Drawn<const N: usize> {
    values: Vec<f64>,
    robot: Option<SerialRobot<N>>,
}

/// [`LANES`] draws side by side: each lane's draw, and their bodies in
/// lanes for the dynamics kernel (a lane that is not physical holds the
/// nominal robot's bodies, so that its garbage stays finite).
#[derive(Clone, Debug)]
pub struct DrawnBatch<const N: usize> {
    lanes: [Drawn<N>; LANES],
    bodies: Bodies<Lanes, N>,
}

impl<const N: usize> Serial<N> {
    fn bodies_of(&self, drawn: &Drawn<N>) -> Bodies<f64, N> {
        drawn.robot.as_ref().unwrap_or(&self.robot).bodies()
    }

    /// M, C + D and g of `bodies` at `(z, zd)`: the one computation behind
    /// [`Dynamics::reduced_with`] and [`Batched::reduced_batch`], so that a
    /// lane holds the scalar call's bits by construction.
    #[inline(always)]
    fn damped<R: Real>(&self, bodies: &Bodies<R, N>, z: &[R; N], zd: &[R; N]) -> Matrices<R, N> {
        let mut d = kernel::dynamics(self.robot.structure(), bodies, z, zd);
        for (i, damping) in self.robot.damping_values().iter().enumerate() {
            d.c[i][i] += R::splat(*damping);
        }
        d
    }
}

impl<const N: usize> Dynamics<N> for Serial<N> {
    type Params = Vec<f64>;
    type Prepared = Drawn<N>;
    type Target = Target<N>;

    fn params(&self, values: &[f64]) -> Vec<f64> {
        let len = VALUES_PER_JOINT * N;
        assert_eq!(values.len(), len, "a URDF robot of {N} joints takes {len} parameter values");
        values.to_vec()
    }

    /// A serial chain has no loops: a state exists wherever the robot is physical.
    fn closes(&self, p: &Vec<f64>, z: &SVector<f64, N>) -> bool {
        z.iter().all(|x| x.is_finite()) && self.robot.with_values(p).is_some()
    }

    fn prepare(&self, p: &Vec<f64>, _base: Option<&Drawn<N>>) -> Drawn<N> {
        Drawn { values: p.clone(), robot: self.robot.with_values(p) }
    }

    fn reduced_with(&self, p: &Drawn<N>, z: &SVector<f64, N>, zd: &SVector<f64, N>) -> Option<Reduced<N>> {
        let robot = p.robot.as_ref()?;
        let d = self.damped(&robot.bodies(), &(*z).into(), &(*zd).into());
        Some(Reduced {
            m: SMatrix::from_fn(|r, c| d.m[r][c]),
            c: SMatrix::from_fn(|r, c| d.c[r][c]),
            e: robot.input_matrix(),
            g: SVector::from(d.g),
        })
    }

    fn input_matrix_with(&self, p: &Drawn<N>, _z: &SVector<f64, N>) -> Option<SMatrix<f64, N, N>> {
        p.robot.as_ref().map(|r| r.input_matrix())
    }

    fn target(&self, p: &Vec<f64>, z_end: &SVector<f64, N>) -> Target<N> {
        let robot = self.robot.with_values(p).expect("validation refuses an unphysical nominal robot");
        Target { robot, q_end: *z_end, tip: robot.tip_position(z_end) }
    }

    /// `E~ = B`, the gears' diagonal: it depends on neither the state nor
    /// the drawn parameters.
    fn input_is_constant(&self) -> bool {
        true
    }

    /// `e_q = |q − q_end|` (rad and m mixed, as the joints are), `e_x = |tip − tip(q_end)|` (m),
    /// then `q`, then the same two errors to the reference (`track_*`) and to the nominal sample (`dev_*`).
    fn metrics(&self, _p: &Vec<f64>, targets: &Targets<Target<N>>, z: &SVector<f64, N>, out: &mut [f64]) {
        let [e_q, e_x, errors @ ..] = serial_errors(targets, &std::array::from_fn(|i| z[i]));
        out[0] = e_q;
        out[1] = e_x;
        out[2..2 + N].copy_from_slice(z.as_slice());
        out[2 + N..6 + N].copy_from_slice(&errors);
    }
}

/// The four lanes' dynamics side by side in one run of the kernel: the
/// bits of [`Dynamics::reduced_with`] in every lane, at a quarter of the
/// calls. The chain's structure (joint types, axes, rotations), its damping
/// and its gears are the same in every lane; the random-variable model draws
/// only what [`Bodies`] holds.
impl<const N: usize> Batched<N> for Serial<N> {
    type Batch = DrawnBatch<N>;

    fn batch(&self, sets: [&Drawn<N>; LANES]) -> DrawnBatch<N> {
        let bodies = sets.map(|d| self.bodies_of(d));
        DrawnBatch { lanes: sets.map(|d| d.clone()), bodies: Bodies::gather(std::array::from_fn(|j| &bodies[j])) }
    }

    /// [`Dynamics::metrics`] of four states in one forward pass (the tip's
    /// sines and cosines are most of a metric's cost).
    #[inline(always)]
    fn metrics_batch(&self, _p: &Vec<f64>, targets: &Targets<Target<N>>, z: &[Lanes; N], out: [&mut [f64]; LANES]) {
        let [e_q, e_x, errors @ ..] = serial_errors(targets, z);
        for (l, out) in out.into_iter().enumerate() {
            out[0] = e_q.0[l];
            out[1] = e_x.0[l];
            for (value, q) in out[2..2 + N].iter_mut().zip(z) {
                *value = q.0[l];
            }
            for (value, e) in out[2 + N..6 + N].iter_mut().zip(&errors) {
                *value = e.0[l];
            }
        }
    }

    fn set_lane_param(&self, batch: &mut DrawnBatch<N>, lane: usize, index: usize, value: f64) {
        batch.lanes[lane].values[index] = value;
    }

    fn prepare_lane(&self, batch: &mut DrawnBatch<N>, lane: usize, _base: &Drawn<N>) {
        let drawn = &mut batch.lanes[lane];
        drawn.robot = self.robot.with_values(&drawn.values);
        let bodies = self.bodies_of(drawn);
        batch.bodies.set_lane(lane, &bodies);
    }

    #[inline(always)]
    fn reduced_batch(&self, p: &DrawnBatch<N>, z: &[Lanes; N], zd: &[Lanes; N]) -> ReducedBatch<N> {
        let d = self.damped(&p.bodies, z, zd);
        let (e, closes) = self.input_matrix_batch(p, z);
        ReducedBatch { m: d.m, c: d.c, e, g: d.g, closes }
    }

    #[inline(always)]
    fn input_matrix_batch(&self, p: &DrawnBatch<N>, _z: &[Lanes; N]) -> (Square<Lanes, N>, [bool; LANES]) {
        let gear = self.robot.input_matrix();
        let e = std::array::from_fn(|r| std::array::from_fn(|c| Lanes::splat(gear[(r, c)])));
        (e, p.lanes.each_ref().map(|d| d.robot.is_some()))
    }
}

/// The study's dispersions as the serial module takes them: the four
/// defaults by name, every other key an override.
pub fn dispersions(given: &BTreeMap<String, f64>) -> Dispersions {
    let mut d = Dispersions::default();
    for (key, &value) in given {
        match key.as_str() {
            "mass" => d.mass = value,
            "inertia" => d.inertia = value,
            "com" => d.com = value,
            "origin" => d.origin = value,
            _ => {
                d.overrides.insert(key.clone(), value);
            }
        }
    }
    d
}

/// The inverse of [`dispersions`], every default written out.
pub fn dispersion_map(d: &Dispersions) -> BTreeMap<String, f64> {
    let mut map = d.overrides.clone();
    for (key, value) in DISPERSIONS.iter().zip([d.mass, d.inertia, d.com, d.origin]) {
        map.insert((*key).into(), value);
    }
    map
}
