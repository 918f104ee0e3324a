//! M(q), C(q, q̇) and g(q) of a serial chain, written once over any
//! [`Real`]: on `f64` for one robot, on [`Lanes`] for a batch of robots that
//! share the chain's structure (joint types, axes, frame rotations) and
//! differ in what the random-variable model draws (masses, centres of mass,
//! inertias, joint origins). Every lane of a batch gets exactly the bits the
//! `f64` call gives its robot alone (see [`crate::lanes`]).
//!
//! The algorithm is the one [`super::SerialRobot`] documents (composite
//! inertias and their Coriolis factors in base-frame spatial coordinates,
//! Echeandia and Wensing's O(N²) Christoffel matrix), written on arrays of
//! numbers rather than nalgebra matrices, and with the structure of the
//! factors used: a body's Coriolis factor
//! `B(I, v) = ½ (v ×* I − I v × + (I v) ×̄)` has a zero top-right block, a
//! bottom-left block `−(f ×)` with `f` the linear momentum, and a top-left
//! block that is a symmetric matrix minus a cross-product matrix. Twelve
//! numbers per body instead of thirty-six, and no 6 × 6 product.

use std::ops::Mul;

use super::angle;
use crate::lanes::{LANES, Lanes, Real};

/// A 3-vector.
pub type V3<R> = [R; 3];
/// A 3 × 3 matrix, by rows.
pub type M3<R> = [[R; 3]; 3];
/// A symmetric 3 × 3 matrix: `xx, yy, zz, xy, xz, yz`.
pub type Sym3<R> = [R; 6];

/// What every robot of a chain shares: the joints' types, axes and frame
/// rotations, and gravity. Precomputed so that a revolute joint's rotation
/// costs no matrix product of its own.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Structure<const N: usize> {
    /// `A_i`: joint `i`'s frame rotation in the frame of the body before it.
    rotation: [M3<f64>; N],
    /// `A_i [a_i]×` and `A_i [a_i]×²`: the body's rotation after a revolute
    /// joint moved by `q` is `A_i + sin q A_i[a_i]× + (1 − cos q) A_i[a_i]×²` (Rodrigues).
    rotation_skew: [M3<f64>; N],
    rotation_skew2: [M3<f64>; N],
    /// `A_i a_i`: the joint's unit axis in the frame of the body before it.
    axis: [V3<f64>; N],
    prismatic: [bool; N],
    /// `−gravity` (m/s², base frame): the linear part of the base's
    /// fictitious acceleration, which gives g(q) as Newton–Euler at rest.
    lift: V3<f64>,
}

impl<const N: usize> Structure<N> {
    /// The structure of joints with frame rotations `rotation`, unit axes
    /// `axis` (joint frame), types `prismatic`, under `gravity` (m/s²).
    pub fn new(rotation: [M3<f64>; N], axis: [V3<f64>; N], prismatic: [bool; N], gravity: V3<f64>) -> Structure<N> {
        let skew_of = |i: usize| mul(&rotation[i], &skew(&axis[i]));
        let rotation_skew = std::array::from_fn(skew_of);
        let rotation_skew2 = std::array::from_fn(|i| mul(&skew_of(i), &skew(&axis[i])));
        Structure {
            rotation,
            rotation_skew,
            rotation_skew2,
            axis: std::array::from_fn(|i| mul_vec(&rotation[i], &axis[i])),
            prismatic,
            lift: gravity.map(|x| -x),
        }
    }
}

/// What the random-variable model draws, per body: one robot on `f64`, one
/// per lane on [`Lanes`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bodies<R, const N: usize> {
    /// Joint `i`'s origin in the frame of the body before it (m).
    pub origin: [V3<R>; N],
    /// Body `i`'s mass (kg).
    pub mass: [R; N],
    /// Its centre of mass in its own frame (m).
    pub com: [V3<R>; N],
    /// Its rotational inertia about the centre of mass, own frame (kg m²).
    pub inertia: [Sym3<R>; N],
}

impl<const N: usize> Bodies<Lanes, N> {
    /// The bodies of `LANES` robots side by side, lane `j` robot `j`.
    pub fn gather(robots: [&Bodies<f64, N>; LANES]) -> Bodies<Lanes, N> {
        let lanes = |f: &dyn Fn(&Bodies<f64, N>) -> f64| Lanes(robots.map(f));
        Bodies {
            origin: std::array::from_fn(|i| std::array::from_fn(|k| lanes(&|b| b.origin[i][k]))),
            mass: std::array::from_fn(|i| lanes(&|b| b.mass[i])),
            com: std::array::from_fn(|i| std::array::from_fn(|k| lanes(&|b| b.com[i][k]))),
            inertia: std::array::from_fn(|i| std::array::from_fn(|k| lanes(&|b| b.inertia[i][k]))),
        }
    }

    /// Puts `robot` in lane `j`.
    pub fn set_lane(&mut self, j: usize, robot: &Bodies<f64, N>) {
        for i in 0..N {
            for k in 0..3 {
                self.origin[i][k].0[j] = robot.origin[i][k];
                self.com[i][k].0[j] = robot.com[i][k];
            }
            for k in 0..6 {
                self.inertia[i][k].0[j] = robot.inertia[i][k];
            }
            self.mass[i].0[j] = robot.mass[i];
        }
    }
}

/// M(q) (symmetric), C(q, q̇) (Christoffel) and g(q), by rows.
#[derive(Clone, Copy, Debug)]
pub struct Matrices<R, const N: usize> {
    pub m: [[R; N]; N],
    pub c: [[R; N]; N],
    pub g: [R; N],
}

/// A rigid body's spatial inertia about the base origin: mass, first
/// moment `h = m c` and rotational inertia `ibar` about the origin.
#[derive(Clone, Copy)]
struct Inertia<R> {
    mass: R,
    h: V3<R>,
    ibar: Sym3<R>,
}

impl<R: Real> Inertia<R> {
    fn zero() -> Self {
        Inertia { mass: R::zero(), h: [R::zero(); 3], ibar: [R::zero(); 6] }
    }

    #[inline(always)]
    fn add(&mut self, other: &Self) {
        self.mass += other.mass;
        self.h = add(&self.h, &other.h);
        for k in 0..6 {
            self.ibar[k] += other.ibar[k];
        }
    }

    /// `I (ω, v)`: the momentum `(ibar ω + h × v, m v − h × ω)`.
    #[inline(always)]
    fn apply(&self, w: &V3<R>, v: &V3<R>) -> (V3<R>, V3<R>) {
        let n = add(&sym_mul(&self.ibar, w), &cross(&self.h, v));
        let f = sub(&scale(v, self.mass), &cross(&self.h, w));
        (n, f)
    }
}

/// A body's Coriolis factor `B(I, v)` by its nonzero blocks: top-left
/// `sym − [n]×`, bottom-left `−[f]×` (top-right and bottom-right are zero).
/// Composites are sums, as for inertias.
#[derive(Clone, Copy)]
struct Factor<R> {
    sym: Sym3<R>,
    n: V3<R>,
    f: V3<R>,
}

impl<R: Real> Factor<R> {
    fn zero() -> Self {
        Factor { sym: [R::zero(); 6], n: [R::zero(); 3], f: [R::zero(); 3] }
    }

    /// The factor of `inertia` moving with `(w, u)`. With `(n, f) = I v`,
    /// `½ (v ×* I − I v × + (I v) ×̄)` has top-left
    /// `½ ([ω]× ibar − ibar [ω]× − u hᵀ − h uᵀ + 2 (u · h) 1 − [n]×)`,
    /// top-right `½ ([ω × h + m u]× − [f]×) = 0` (as `f = m u + ω × h`)
    /// and bottom-left `½ (−[ω × h + m u]× − [f]×) = −[f]×`.
    #[inline(always)]
    fn of(inertia: &Inertia<R>, w: &V3<R>, u: &V3<R>) -> Self {
        let (n, f) = inertia.apply(w, u);
        let ibar = full(&inertia.ibar);
        // Columns of [ω]× ibar: ω × (column c of ibar), ibar symmetric.
        let wa = [cross(w, &ibar[0]), cross(w, &ibar[1]), cross(w, &ibar[2])];
        let uh = dot(u, &inertia.h);
        let h = &inertia.h;
        let half = 0.5;
        let diagonal = |r: usize| wa[r][r] - u[r] * h[r] + uh;
        let off = |r: usize, c: usize| (wa[c][r] + wa[r][c] - u[r] * h[c] - u[c] * h[r]) * half;
        Factor {
            sym: [diagonal(0), diagonal(1), diagonal(2), off(0, 1), off(0, 2), off(1, 2)],
            n: scale(&n, R::splat(half)),
            f,
        }
    }

    #[inline(always)]
    fn add(&mut self, other: &Self) {
        for k in 0..6 {
            self.sym[k] += other.sym[k];
        }
        self.n = add(&self.n, &other.n);
        self.f = add(&self.f, &other.f);
    }
}

/// A body's frame in the base frame.
#[derive(Clone, Copy, Debug)]
pub struct Frame<R> {
    pub position: V3<R>,
    pub rotation: M3<R>,
}

impl<R: Real> Frame<R> {
    pub fn base() -> Frame<R> {
        Frame { position: [R::zero(); 3], rotation: identity() }
    }

    /// The base-frame position of `p`, given in this frame.
    #[inline(always)]
    pub fn point(&self, p: &V3<R>) -> V3<R> {
        add(&self.position, &mul_vec(&self.rotation, p))
    }
}

/// Joint `i` at origin `origin` in the frame `parent` of the body before
/// it, moved by `q`: the joint's origin and unit axis in the base frame,
/// and the frame of the body after it. The one forward-kinematics step of
/// the dynamics, the tip and the centre of mass.
#[inline(always)]
pub fn joint_step<R: Real, const N: usize>(
    structure: &Structure<N>,
    i: usize,
    parent: &Frame<R>,
    origin: &V3<R>,
    q: R,
) -> (V3<R>, V3<R>, Frame<R>) {
    let joint = parent.point(origin);
    let axis = mul_vec(&parent.rotation, &structure.axis[i]);
    let body = if structure.prismatic[i] {
        Frame { position: add(&joint, &scale(&axis, q)), rotation: mul(&parent.rotation, &structure.rotation[i]) }
    } else {
        let (sin, cos) = angle::sin_cos(q);
        let versine = R::splat(1.0) - cos;
        let (a, k, k2) = (&structure.rotation[i], &structure.rotation_skew[i], &structure.rotation_skew2[i]);
        let mut turn = [[R::zero(); 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                turn[r][c] = R::splat(a[r][c]) + sin * k[r][c] + versine * k2[r][c];
            }
        }
        Frame { position: joint, rotation: mul(&parent.rotation, &turn) }
    };
    (joint, axis, body)
}

/// M, C and g of the robot `bodies` of chain `structure` at `(q, q̇)`.
/// Inlined into its caller, so that [`crate::lanes::Simd::run`] compiles
/// it wide.
#[inline(always)]
pub fn dynamics<R: Real, const N: usize>(
    structure: &Structure<N>,
    bodies: &Bodies<R, N>,
    q: &[R; N],
    qd: &[R; N],
) -> Matrices<R, N> {
    let zero = R::zero();
    // Forward: each joint's motion subspace s = (sw, sv), its rate
    // ṡ = v × s, and each body's inertia and Coriolis factor, in the base frame.
    let mut sw = [[zero; 3]; N];
    let mut sv = [[zero; 3]; N];
    let mut sdw = [[zero; 3]; N];
    let mut sdv = [[zero; 3]; N];
    let mut inertia = [Inertia::zero(); N];
    let mut factor = [Factor::zero(); N];
    let mut frame = Frame::base();
    let (mut w, mut u) = ([zero; 3], [zero; 3]);
    for i in 0..N {
        let (joint, axis, body) = joint_step(structure, i, &frame, &bodies.origin[i], q[i]);
        if structure.prismatic[i] {
            sv[i] = axis;
        } else {
            sw[i] = axis;
            sv[i] = cross(&joint, &axis);
        }
        frame = body;
        w = add(&w, &scale(&sw[i], qd[i]));
        u = add(&u, &scale(&sv[i], qd[i]));
        sdw[i] = cross(&w, &sw[i]);
        sdv[i] = add(&cross(&w, &sv[i]), &cross(&u, &sw[i]));
        let com = frame.point(&bodies.com[i]);
        inertia[i] = about_origin(bodies.mass[i], &com, &congruence(&frame.rotation, &bodies.inertia[i]));
        factor[i] = Factor::of(&inertia[i], &w, &u);
    }
    // Backward: composites, then row and column i of M and C.
    let mut m = [[zero; N]; N];
    let mut c = [[zero; N]; N];
    let mut g = [zero; N];
    let mut composite = Inertia::zero();
    let mut composite_factor = Factor::zero();
    for i in (0..N).rev() {
        composite.add(&inertia[i]);
        composite_factor.add(&factor[i]);
        let (fw, fv) = composite.apply(&sw[i], &sv[i]);
        let b = &composite_factor;
        let sym_s = sym_mul(&b.sym, &sw[i]);
        let n_s = cross(&b.n, &sw[i]);
        // Bᵀ s_i (its linear part is zero) and I ṡ_i + B s_i.
        let bt = add(&add(&sym_s, &n_s), &cross(&b.f, &sv[i]));
        let (iw, iv) = composite.apply(&sdw[i], &sdv[i]);
        let upper_w = add(&iw, &sub(&sym_s, &n_s));
        let upper_v = sub(&iv, &cross(&b.f, &sw[i]));
        for j in 0..=i {
            let mij = dot(&fw, &sw[j]) + dot(&fv, &sv[j]);
            m[i][j] = mij;
            m[j][i] = mij;
            c[i][j] = dot(&fw, &sdw[j]) + dot(&fv, &sdv[j]) + dot(&bt, &sw[j]);
        }
        for k in 0..i {
            c[k][i] = dot(&sw[k], &upper_w) + dot(&sv[k], &upper_v);
        }
        g[i] = dot(&fv, &structure.lift);
    }
    Matrices { m, c, g }
}

/// A body of `mass` with centre of mass `com` and rotational inertia
/// `rotated` about it, both in the base frame, about the base origin
/// (parallel axes: `ibar = I_c − m [c]×[c]× = I_c + (c · h) 1 − c hᵀ`).
#[inline(always)]
fn about_origin<R: Real>(mass: R, com: &V3<R>, rotated: &Sym3<R>) -> Inertia<R> {
    let h = scale(com, mass);
    let ch = dot(com, &h);
    let ibar = [
        rotated[0] + ch - com[0] * h[0],
        rotated[1] + ch - com[1] * h[1],
        rotated[2] + ch - com[2] * h[2],
        rotated[3] - com[0] * h[1],
        rotated[4] - com[0] * h[2],
        rotated[5] - com[1] * h[2],
    ];
    Inertia { mass, h, ibar }
}

/// `R S Rᵀ` of a symmetric `S`.
#[inline(always)]
fn congruence<R: Real>(rotation: &M3<R>, s: &Sym3<R>) -> Sym3<R> {
    let rs = mul(rotation, &full(s));
    let entry = |r: usize, c: usize| dot(&rs[r], &rotation[c]);
    [entry(0, 0), entry(1, 1), entry(2, 2), entry(0, 1), entry(0, 2), entry(1, 2)]
}

#[inline(always)]
fn full<R: Real>(s: &Sym3<R>) -> M3<R> {
    [[s[0], s[3], s[4]], [s[3], s[1], s[5]], [s[4], s[5], s[2]]]
}

#[inline(always)]
fn sym_mul<R: Real>(s: &Sym3<R>, x: &V3<R>) -> V3<R> {
    [
        s[0] * x[0] + s[3] * x[1] + s[4] * x[2],
        s[3] * x[0] + s[1] * x[1] + s[5] * x[2],
        s[4] * x[0] + s[5] * x[1] + s[2] * x[2],
    ]
}

fn identity<R: Real>() -> M3<R> {
    let (o, l) = (R::zero(), R::splat(1.0));
    [[l, o, o], [o, l, o], [o, o, l]]
}

fn skew(a: &V3<f64>) -> M3<f64> {
    [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
}

#[inline(always)]
fn add<R: Real>(a: &V3<R>, b: &V3<R>) -> V3<R> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
fn sub<R: Real>(a: &V3<R>, b: &V3<R>) -> V3<R> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn scale<R: Real>(a: &V3<R>, s: R) -> V3<R> {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// `a · b`; here and below, the right-hand side is either numbers of the
/// batch or shared `f64`s (the structure's).
#[inline(always)]
fn dot<R: Real + Mul<B, Output = R>, B: Copy>(a: &V3<R>, b: &V3<B>) -> R {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross<R: Real>(a: &V3<R>, b: &V3<R>) -> V3<R> {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

// Written out rather than with `std::array::from_fn`, which the compiler
// does not always inline: a call out of the kernel would leave its wide build.

#[inline(always)]
fn mul_vec<R: Real + Mul<B, Output = R>, B: Copy>(m: &M3<R>, v: &V3<B>) -> V3<R> {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}

#[inline(always)]
fn mul<R: Real + Mul<B, Output = R>, B: Copy>(a: &M3<R>, b: &M3<B>) -> M3<R> {
    let mut out = [[R::zero(); 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

    use super::*;
    use crate::serial::spatial::{
        Motion, coriolis_factor, cross_force, cross_force_matrix, cross_motion_matrix, spatial_inertia,
    };

    const MASS: f64 = 2.0;
    const COM: [f64; 3] = [0.3, -0.1, 0.2];
    /// xx, yy, zz, xy, xz, yz, about the centre of mass.
    const INERTIA: Sym3<f64> = [0.03, 0.025, 0.01, 0.001, -0.002, 0.003];

    fn body() -> Inertia<f64> {
        about_origin(MASS, &COM, &INERTIA)
    }

    fn matrix3(m: &M3<f64>) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| m[r][c])
    }

    fn blocks(
        top_left: Matrix3<f64>,
        top_right: Matrix3<f64>,
        bottom_left: Matrix3<f64>,
        bottom_right: Matrix3<f64>,
    ) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&top_left);
        x.fixed_view_mut::<3, 3>(0, 3).copy_from(&top_right);
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&bottom_left);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&bottom_right);
        x
    }

    /// `[[ibar, h×], [h×ᵀ, m 1]]`.
    fn inertia_matrix(i: &Inertia<f64>) -> Matrix6<f64> {
        let h = matrix3(&skew(&i.h));
        blocks(matrix3(&full(&i.ibar)), h, h.transpose(), Matrix3::identity() * i.mass)
    }

    /// `[[sym − n×, 0], [−f×, 0]]`.
    fn factor_matrix(b: &Factor<f64>) -> Matrix6<f64> {
        let top_left = matrix3(&full(&b.sym)) - matrix3(&skew(&b.n));
        blocks(top_left, Matrix3::zeros(), -matrix3(&skew(&b.f)), Matrix3::zeros())
    }

    fn angular(x: &Motion) -> V3<f64> {
        [x[0], x[1], x[2]]
    }

    fn linear(x: &Motion) -> V3<f64> {
        [x[3], x[4], x[5]]
    }

    /// The ten-number inertia about the origin (parallel axes) is the 6 × 6 one.
    #[test]
    fn the_ten_number_inertia_is_the_six_by_six_one() {
        let i = body();
        let full_matrix = spatial_inertia(MASS, &Vector3::from(COM), &matrix3(&full(&INERTIA)));
        assert!((inertia_matrix(&i) - full_matrix).amax() < 1e-15);
        let x = Motion::new(0.3, -1.0, 0.7, 0.2, 0.5, -0.4);
        let (n, f) = i.apply(&angular(&x), &linear(&x));
        assert!((Vector6::new(n[0], n[1], n[2], f[0], f[1], f[2]) - full_matrix * x).amax() < 1e-15);
    }

    /// The blocks of [`Factor`] are the 6 × 6 formula's, the two zero
    /// blocks included, with the properties the Christoffel matrix needs.
    #[test]
    fn the_block_coriolis_factor_is_the_six_by_six_formula() {
        let i = body();
        let v = Motion::new(0.3, -1.0, 0.7, 0.2, 0.5, -0.4);
        let b = factor_matrix(&Factor::of(&i, &angular(&v), &linear(&v)));
        let inertia = inertia_matrix(&i);
        assert!((b - coriolis_factor(&inertia, &v)).amax() < 1e-14);
        // B v is the bias force v ×* I v.
        assert!((b * v - cross_force(&v, &(inertia * v))).amax() < 1e-14);
        // B + Bᵀ = v ×* I − I v ×.
        let rate = cross_force_matrix(&v) * inertia - inertia * cross_motion_matrix(&v);
        assert!((b + b.transpose() - rate).amax() < 1e-14);
    }
}
