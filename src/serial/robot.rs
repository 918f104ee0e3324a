//! The dynamics of a serial chain with N actuated joints, N a const generic.
//!
//! One state evaluation ([`SerialRobot::dynamics`]) walks the chain once in
//! base-frame spatial coordinates: forward kinematics gives every joint's
//! motion subspace `S_i` and every body's velocity `v_i`; a backward pass
//! sums the bodies' spatial inertias into composite inertias `I^C_i` and
//! their Coriolis factors `B_i` into `B^C_i`. From these alone:
//!
//! - `M_ij = S_iᵀ I^C_i S_j` for `j ≤ i` (composite rigid body algorithm);
//! - the Christoffel Coriolis matrix, `C_ij = S_iᵀ (I^C_i Ṡ_j + B^C_i S_j)`
//!   for `j ≤ i` and `S_iᵀ (I^C_j Ṡ_j + B^C_j S_j)` for `i < j`, with
//!   `Ṡ_j = v_j × S_j` (Echeandia and Wensing's O(N²) algorithm): exact,
//!   with no derivative of M taken numerically;
//! - `g_i = S_iᵀ I^C_i a_g` with `a_g = (0, −gravity)`, which is recursive
//!   Newton–Euler at rest (every body then has the base's fictitious
//!   upward acceleration).
//!
//! The pass is written once, over any number type, in `kernel.rs`: on
//! `f64` here, on four lanes at once for the engine's batches, with the
//! same bits in each lane.
//!
//! The full recursive Newton–Euler algorithm [`SerialRobot::inverse_dynamics`]
//! is written separately in body frames with Plücker transforms, so that
//! `τ = M q̈ + C q̇ + g` checks one algorithm against another.

use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, Vector3};

use super::chain::Chain;
use super::kernel::{self, Bodies, Frame, M3, Structure, V3};
use super::params::{BODY_VALUES, VALUES_PER_JOINT};
use super::spatial::Placement;
use super::spatial::{Force, Motion, Plucker, axis_rotation, cross_force, cross_motion, spatial_inertia};
use crate::lanes::Real;

/// Default gravity (m/s²) in the base frame: −9.81 along z.
pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// Mass matrix, Christoffel Coriolis matrix and gravity torques at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics<const N: usize> {
    /// M(q) (kg m², kg).
    pub m: SMatrix<f64, N, N>,
    /// C(q, q̇), with `Ṁ − 2C` skew-symmetric.
    pub c: SMatrix<f64, N, N>,
    /// g(q) (N m, N): the torques that hold the robot still.
    pub g: SVector<f64, N>,
}

/// A serial robot of N actuated joints, laid out for the hot loop: arrays of
/// fixed-size values, no allocation per evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SerialRobot<const N: usize> {
    origin_position: [Vector3<f64>; N],
    origin_rotation: [Matrix3<f64>; N],
    axis: [Vector3<f64>; N],
    prismatic: [bool; N],
    mass: [f64; N],
    com: [Vector3<f64>; N],
    inertia: [Matrix3<f64>; N],
    /// Body-frame spatial inertias, for the Newton–Euler pass.
    body_inertia: [Matrix6<f64>; N],
    damping: [f64; N],
    gear: [f64; N],
    limits: [(f64, f64); N],
    tip: Placement,
    gravity: Vector3<f64>,
    /// What `dynamics` needs of the joints, derived from the fields above.
    structure: Structure<N>,
}

impl<const N: usize> SerialRobot<N> {
    /// The robot of `chain` under `gravity` (m/s², base frame). `None` when
    /// the chain does not have N joints.
    pub fn new(chain: &Chain, gravity: Vector3<f64>) -> Option<SerialRobot<N>> {
        if chain.dof() != N {
            return None;
        }
        let j = &chain.joints;
        let b = &chain.bodies;
        Some(SerialRobot {
            origin_position: std::array::from_fn(|i| j[i].origin.position),
            origin_rotation: std::array::from_fn(|i| j[i].origin.rotation),
            axis: std::array::from_fn(|i| j[i].axis),
            prismatic: std::array::from_fn(|i| j[i].kind.is_prismatic()),
            mass: std::array::from_fn(|i| b[i].mass),
            com: std::array::from_fn(|i| b[i].com),
            inertia: std::array::from_fn(|i| b[i].inertia),
            body_inertia: std::array::from_fn(|i| spatial_inertia(b[i].mass, &b[i].com, &b[i].inertia)),
            damping: std::array::from_fn(|i| j[i].damping),
            gear: std::array::from_fn(|i| j[i].gear),
            limits: std::array::from_fn(|i| j[i].limits.unwrap_or((f64::NEG_INFINITY, f64::INFINITY))),
            tip: chain.tip,
            gravity,
            structure: Structure::new(
                std::array::from_fn(|i| m3(&j[i].origin.rotation)),
                std::array::from_fn(|i| v3(&j[i].axis)),
                std::array::from_fn(|i| j[i].kind.is_prismatic()),
                v3(&gravity),
            ),
        })
    }

    /// What the random-variable model draws of this robot, as the dynamics kernel takes it.
    pub(crate) fn bodies(&self) -> Bodies<f64, N> {
        Bodies {
            origin: self.origin_position.map(|p| v3(&p)),
            mass: self.mass,
            com: self.com.map(|c| v3(&c)),
            inertia: self.inertia.map(|i| [i[(0, 0)], i[(1, 1)], i[(2, 2)], i[(0, 1)], i[(0, 2)], i[(1, 2)]]),
        }
    }

    /// The joints' shared structure, as the dynamics kernel takes it.
    pub(crate) fn structure(&self) -> &Structure<N> {
        &self.structure
    }

    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// The robot with the random-variable parameters `values` (the order of
    /// [`Chain::parameters`]: per body mass, com x y z, inertia scale; then
    /// per joint origin x y z; the inertia scale multiplies this robot's
    /// inertia, so `self` is the nominal robot), or `None` when they are not
    /// a physical robot (a mass or an inertia scale ≤ 0). The same robot, bit for bit, as
    /// `SerialRobot::new(&chain.with_values(values)?, gravity)`, without
    /// cloning the chain's names: the parametric model builds one per draw.
    pub fn with_values(&self, values: &[f64]) -> Option<SerialRobot<N>> {
        assert_eq!(
            values.len(),
            VALUES_PER_JOINT * N,
            "a parameter set of {N} joints has {} values",
            VALUES_PER_JOINT * N
        );
        let mut robot = *self;
        for i in 0..N {
            let v = &values[BODY_VALUES * i..BODY_VALUES * (i + 1)];
            if !(v[0] > 0.0) || !v[0].is_finite() || !(v[4] > 0.0) || !v[4].is_finite() {
                return None;
            }
            robot.mass[i] = v[0];
            robot.com[i] = Vector3::new(v[1], v[2], v[3]);
            // A positive multiple of a rigid body's inertia (the chain's,
            // checked when it was read) keeps its triangle inequality: only
            // overflow, or underflow to a singular tensor, can spoil it, so
            // this per-draw check is a 3 × 3 Cholesky, not the full
            // eigen-decomposition of `unphysical_inertia`.
            robot.inertia[i] = self.inertia[i] * v[4];
            if robot.inertia[i].iter().any(|x| !x.is_finite()) || robot.inertia[i].cholesky().is_none() {
                return None;
            }
            robot.body_inertia[i] = spatial_inertia(robot.mass[i], &robot.com[i], &robot.inertia[i]);
        }
        for i in 0..N {
            let v = &values[BODY_VALUES * N + 3 * i..BODY_VALUES * N + 3 * (i + 1)];
            robot.origin_position[i] = Vector3::new(v[0], v[1], v[2]);
        }
        Some(robot)
    }

    /// M(q), C(q, q̇) and g(q) in one pass (the kernel in `serial/kernel.rs`).
    pub fn dynamics(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> Dynamics<N> {
        let d = kernel::dynamics(&self.structure, &self.bodies(), &(*q).into(), &(*qd).into());
        Dynamics { m: SMatrix::from_fn(|r, c| d.m[r][c]), c: SMatrix::from_fn(|r, c| d.c[r][c]), g: SVector::from(d.g) }
    }

    pub fn mass_matrix(&self, q: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        self.dynamics(q, &SVector::zeros()).m
    }

    pub fn coriolis(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        self.dynamics(q, qd).c
    }

    pub fn gravity_torques(&self, q: &SVector<f64, N>) -> SVector<f64, N> {
        self.dynamics(q, &SVector::zeros()).g
    }

    /// τ(q, q̇, q̈) = M q̈ + C q̇ + g by recursive Newton–Euler in body frames
    /// (joint damping not included: it is [`Self::damping`] `q̇`).
    pub fn inverse_dynamics(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        qdd: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let mut x = [Plucker::identity(); N];
        let mut s = [Motion::zeros(); N];
        let mut f = [Force::zeros(); N];
        let mut v = Motion::zeros();
        let mut a = Motion::new(0.0, 0.0, 0.0, -self.gravity.x, -self.gravity.y, -self.gravity.z);
        for i in 0..N {
            let tree = Plucker::from_pose(self.origin_position[i], self.origin_rotation[i]);
            let axis = self.axis[i];
            let (joint, subspace) = if self.prismatic[i] {
                (
                    Plucker { rotation: Matrix3::identity(), origin: axis * q[i] },
                    Motion::new(0.0, 0.0, 0.0, axis.x, axis.y, axis.z),
                )
            } else {
                (
                    Plucker::from_pose(Vector3::zeros(), axis_rotation(&axis, q[i])),
                    Motion::new(axis.x, axis.y, axis.z, 0.0, 0.0, 0.0),
                )
            };
            x[i] = joint.after(&tree);
            s[i] = subspace;
            v = x[i].motion(&v) + subspace * qd[i];
            a = x[i].motion(&a) + subspace * qdd[i] + cross_motion(&v, &subspace) * qd[i];
            let iv = self.body_inertia[i] * v;
            f[i] = self.body_inertia[i] * a + cross_force(&v, &iv);
        }
        let mut tau = SVector::<f64, N>::zeros();
        for i in (0..N).rev() {
            tau[i] = s[i].dot(&f[i]);
            if i > 0 {
                let back = x[i].force_back(&f[i]);
                f[i - 1] += back;
            }
        }
        tau
    }

    /// The input matrix B = diag(gear) (identity unless a gear is set).
    pub fn input_matrix(&self) -> SMatrix<f64, N, N> {
        SMatrix::from_diagonal(&SVector::from(self.gear))
    }

    /// Viscous joint damping D = diag(damping): the plant's friction torque is `D q̇`.
    pub fn damping(&self) -> SMatrix<f64, N, N> {
        SMatrix::from_diagonal(&SVector::from(self.damping))
    }

    /// The diagonal of [`Self::damping`] (N m s/rad, N s/m).
    pub(crate) fn damping_values(&self) -> &[f64; N] {
        &self.damping
    }

    /// The tip link's origin in the base frame (m).
    pub fn tip_position(&self, q: &SVector<f64, N>) -> Vector3<f64> {
        Vector3::from(self.tip_at(&std::array::from_fn(|i| q[i])))
    }

    /// [`Self::tip_position`] of one state (`R = f64`) or of a batch of
    /// states side by side (`R = Lanes`, each lane with the bits of the
    /// one-state call): the metric `e_x` of a whole batch in one pass.
    #[inline(always)]
    pub(crate) fn tip_at<R: Real>(&self, q: &[R; N]) -> V3<R> {
        let frame = self.frames(q).last().copied().unwrap_or_else(Frame::base);
        frame.point(&v3(&self.tip.position).map(R::splat))
    }

    /// Mass of the moving bodies (kg).
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Centre of mass of the moving bodies in the base frame (m): with
    /// [`Self::total_mass`], the potential energy `−m gravity · com`.
    pub fn center_of_mass(&self, q: &SVector<f64, N>) -> Vector3<f64> {
        let frames = self.frames(&std::array::from_fn(|i| q[i]));
        let moment: Vector3<f64> =
            (0..N).map(|i| Vector3::from(frames[i].point(&v3(&self.com[i]))) * self.mass[i]).sum();
        moment / self.total_mass()
    }

    /// Every body's frame in the base frame at `q`.
    #[inline(always)]
    fn frames<R: Real>(&self, q: &[R; N]) -> [Frame<R>; N] {
        let mut frames = [Frame::base(); N];
        let mut parent = Frame::base();
        for (i, frame) in frames.iter_mut().enumerate() {
            let origin = v3(&self.origin_position[i]).map(R::splat);
            parent = kernel::joint_step(&self.structure, i, &parent, &origin, q[i]).2;
            *frame = parent;
        }
        frames
    }

    /// Position limits per joint (lower, upper); infinite where unlimited.
    pub fn limits(&self) -> [(f64, f64); N] {
        self.limits
    }

    /// Whether `q` is a state the robot can be in: finite and within every
    /// joint's position limits.
    pub fn feasible(&self, q: &SVector<f64, N>) -> bool {
        q.iter().zip(&self.limits).all(|(&x, &(lo, hi))| x.is_finite() && x >= lo && x <= hi)
    }
}

fn v3(v: &Vector3<f64>) -> V3<f64> {
    [v.x, v.y, v.z]
}

fn m3(m: &Matrix3<f64>) -> M3<f64> {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}
