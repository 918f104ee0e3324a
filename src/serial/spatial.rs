//! Spatial (6-D) algebra after Featherstone, on nalgebra fixed-size types.
//!
//! Motion vectors are `(ω, v)` and force vectors `(n, f)`: angular part
//! first, then linear, both about the origin of the frame they are written
//! in. Keeping the whole serial-robot dynamics in this one notation is what
//! lets the mass matrix, the Christoffel Coriolis matrix and gravity share
//! their composite inertias instead of three separate derivations.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// A spatial motion vector `(ω, v)` (rad/s, m/s) or acceleration.
pub type Motion = Vector6<f64>;
/// A spatial force vector `(n, f)` (N m, N).
pub type Force = Vector6<f64>;

/// The cross-product matrix `[a]×`, with `[a]× b = a × b`.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

fn angular(m: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(m[0], m[1], m[2])
}

fn linear(m: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(m[3], m[4], m[5])
}

fn join(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// `v ×` on motion vectors: the rate of change of a motion vector rigidly
/// attached to a body moving with `v`.
pub fn cross_motion(v: &Motion, m: &Motion) -> Motion {
    let (w, u) = (angular(v), linear(v));
    let (mw, mu) = (angular(m), linear(m));
    join(&w.cross(&mw), &(w.cross(&mu) + u.cross(&mw)))
}

/// `v ×*` on force vectors (the dual of [`cross_motion`]).
pub fn cross_force(v: &Motion, f: &Force) -> Force {
    let (w, u) = (angular(v), linear(v));
    let (n, fl) = (angular(f), linear(f));
    join(&(w.cross(&n) + u.cross(&fl)), &w.cross(&fl))
}

/// The 6 x 6 matrix of `v ×` (motion cross product).
pub fn cross_motion_matrix(v: &Motion) -> Matrix6<f64> {
    let (w, u) = (skew(&angular(v)), skew(&linear(v)));
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&u);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
    x
}

/// The 6 x 6 matrix of `v ×*` (force cross product), `−(v ×)ᵀ`.
pub fn cross_force_matrix(v: &Motion) -> Matrix6<f64> {
    let (w, u) = (skew(&angular(v)), skew(&linear(v)));
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
    x.fixed_view_mut::<3, 3>(0, 3).copy_from(&u);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
    x
}

/// The 6 x 6 matrix `f ×̄` with `(f ×̄) m = m ×* f`: the force cross product
/// seen as a linear map of the motion argument.
pub fn cross_bar_matrix(f: &Force) -> Matrix6<f64> {
    let (n, fl) = (skew(&angular(f)), skew(&linear(f)));
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-n));
    x.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-fl));
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-fl));
    x
}

/// The spatial inertia (6 x 6, about the frame's origin) of a body of mass
/// `mass` (kg) with centre of mass `com` (m) and rotational inertia `inertia`
/// about the centre of mass (kg m²), all in that frame.
pub fn spatial_inertia(mass: f64, com: &Vector3<f64>, inertia: &Matrix3<f64>) -> Matrix6<f64> {
    let c = skew(com);
    let mc = c * mass;
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&(inertia + mc * c.transpose()));
    x.fixed_view_mut::<3, 3>(0, 3).copy_from(&mc);
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&mc.transpose());
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Matrix3::identity() * mass));
    x
}

/// The body's share of the Christoffel-consistent Coriolis factorization,
/// written with 6 x 6 products: `B(I, v) = ½ (v ×* I − I v × + (I v) ×̄)`
/// (Echeandia and Wensing, 2021). The dynamics kernel (`kernel.rs`) keeps
/// the same matrix by its nonzero 3 x 3 blocks; this form is the reference
/// they are tested against.
pub fn coriolis_factor(inertia: &Matrix6<f64>, v: &Motion) -> Matrix6<f64> {
    let iv = inertia * v;
    (cross_force_matrix(v) * inertia - inertia * cross_motion_matrix(v) + cross_bar_matrix(&iv)) * 0.5
}

/// A Plücker transform `ᴮX_A` from frame A to frame B: `rotation` takes A
/// coordinates to B coordinates and `origin` is B's origin in A (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plucker {
    pub rotation: Matrix3<f64>,
    pub origin: Vector3<f64>,
}

impl Plucker {
    pub fn identity() -> Plucker {
        Plucker { rotation: Matrix3::identity(), origin: Vector3::zeros() }
    }

    /// The transform into a child frame whose pose in this frame is
    /// (`position`, `orientation`), the orientation taking child to parent
    /// coordinates (as a URDF `<origin>` is written).
    pub fn from_pose(position: Vector3<f64>, orientation: Matrix3<f64>) -> Plucker {
        Plucker { rotation: orientation.transpose(), origin: position }
    }

    /// `self · first`: first `first` (A to B), then `self` (B to C).
    pub fn after(&self, first: &Plucker) -> Plucker {
        Plucker {
            rotation: self.rotation * first.rotation,
            origin: first.origin + first.rotation.transpose() * self.origin,
        }
    }

    /// A motion vector of A in B coordinates.
    pub fn motion(&self, m: &Motion) -> Motion {
        let w = angular(m);
        let v = linear(m) - self.origin.cross(&w);
        join(&(self.rotation * w), &(self.rotation * v))
    }

    /// A force vector of B back in A coordinates (`Xᵀ f`).
    pub fn force_back(&self, f: &Force) -> Force {
        let fl = self.rotation.transpose() * linear(f);
        let n = self.rotation.transpose() * angular(f) + self.origin.cross(&fl);
        join(&n, &fl)
    }
}

/// The rotation by `angle` (rad) about the unit `axis` (Rodrigues).
pub fn axis_rotation(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let k = skew(axis);
    let (s, c) = angle.sin_cos();
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// The URDF `rpy` orientation: `Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rpy_rotation(rpy: &Vector3<f64>) -> Matrix3<f64> {
    *nalgebra::Rotation3::from_euler_angles(rpy.x, rpy.y, rpy.z).matrix()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_products_match_their_matrices_and_are_dual() {
        let v = Motion::new(0.3, -1.0, 0.7, 0.2, 0.5, -0.4);
        let m = Motion::new(-0.6, 0.1, 0.9, 1.1, -0.3, 0.2);
        assert!((cross_motion(&v, &m) - cross_motion_matrix(&v) * m).amax() < 1e-15);
        assert!((cross_force(&v, &m) - cross_force_matrix(&v) * m).amax() < 1e-15);
        assert!((cross_force_matrix(&v) + cross_motion_matrix(&v).transpose()).amax() == 0.0);
        assert!((cross_bar_matrix(&m) * v - cross_force(&v, &m)).amax() < 1e-15);
    }

    #[test]
    fn plucker_transforms_compose_and_keep_power() {
        let a = Plucker::from_pose(Vector3::new(0.1, 0.2, 0.3), rpy_rotation(&Vector3::new(0.4, -0.2, 1.0)));
        let b = Plucker::from_pose(Vector3::new(-0.5, 0.0, 0.2), axis_rotation(&Vector3::new(0.0, 0.6, 0.8), 0.7));
        let m = Motion::new(0.3, -1.0, 0.7, 0.2, 0.5, -0.4);
        let f = Force::new(-0.6, 0.1, 0.9, 1.1, -0.3, 0.2);
        let ab = b.after(&a);
        assert!((ab.motion(&m) - b.motion(&a.motion(&m))).amax() < 1e-15);
        // Power is frame-independent: (X m) · f_B = m · (Xᵀ f_B).
        assert!((ab.motion(&m).dot(&f) - m.dot(&ab.force_back(&f))).abs() < 1e-15);
    }
}

/// A rigid placement of a child frame in its parent: position (m) and the
/// rotation taking child coordinates to parent coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub position: Vector3<f64>,
    pub rotation: Matrix3<f64>,
}

impl Placement {
    pub fn identity() -> Placement {
        Placement { position: Vector3::zeros(), rotation: Matrix3::identity() }
    }

    pub(super) fn of(pose: &urdf_rs::Pose) -> Placement {
        Placement { position: Vector3::from(pose.xyz.0), rotation: rpy_rotation(&Vector3::from(pose.rpy.0)) }
    }

    /// `self` followed by `child` (the child's placement given in `self`'s frame).
    pub fn then(&self, child: &Placement) -> Placement {
        Placement { position: self.position + self.rotation * child.position, rotation: self.rotation * child.rotation }
    }
}
