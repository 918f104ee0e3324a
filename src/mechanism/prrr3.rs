//! The paper's 3-(P)RRR kinematically redundant planar parallel manipulator.
//!
//! Everything follows MODEL.md sections 1 to 3. The reduced matrices are
//! assembled block by block (limb 1 with the slider, limbs 2 and 3, the
//! platform) instead of forming the 10x10 `M`, `C` and `R`: the blocks are
//! tiny and fixed-size, so this is both the clearest and the fastest way.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Matrix2, Matrix2x4, Matrix3, Matrix3x4, Matrix4, SMatrix, Vector2, Vector4};

use super::{Domain, Mechanism, ParamDef, Pose, Reduced, chain_blocks, u};

/// Limb closure fails within this margin of `|cos psi| = 1` (fold singularity).
pub const FOLD_MARGIN: f64 = 1e-3;

/// The 3-(P)RRR manipulator (zero-sized: all data lives in the parameters).
#[derive(Clone, Copy, Debug, Default)]
pub struct Prrr3;

// Offsets of the parameter groups in the flat array (TABLE order).
const L1: usize = 0;
const L2: usize = 3;
const M1: usize = 6;
const M2: usize = 9;
const A1: usize = 12;
const A2: usize = 15;
const R: usize = 18;
const BETA: usize = 21;
const ELBOW: usize = 24;
const MP: usize = 27;
const MDELTA: usize = 28;
const ALPHA: usize = 29;
const G2: usize = 30;
const G3: usize = 32;
const GP: usize = 34;
const K_LINK: usize = 36;
const K_PLATFORM: usize = 37;
const COUNT: usize = 38;

const TABLE: &[ParamDef] = &[
    ParamDef {
        name: "l1",
        nominal: &[0.5; 3],
        std: &[0.01; 3],
        unit: "m",
        doc: "length L_i1 of each limb's first link",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "l2",
        nominal: &[0.6; 3],
        std: &[0.01; 3],
        unit: "m",
        doc: "length L_i2 of each limb's second link",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "m1",
        nominal: &[0.1; 3],
        std: &[0.0; 3],
        unit: "kg",
        doc: "mass m_i1 of each first link",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "m2",
        nominal: &[0.1; 3],
        std: &[0.0; 3],
        unit: "kg",
        doc: "mass m_i2 of each second link",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "a1",
        nominal: &[0.2; 3],
        std: &[0.01; 3],
        unit: "m",
        doc: "centre of mass X_Ci1 of each first link, from its base joint",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "a2",
        nominal: &[0.3; 3],
        std: &[0.01; 3],
        unit: "m",
        doc: "centre of mass X_Ci2 of each second link, from the elbow",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "r",
        nominal: &[0.107; 3],
        std: &[0.0; 3],
        unit: "m",
        doc: "distance r_i from the platform centre to pivot P_i",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "beta",
        nominal: &[FRAC_PI_2, 7.0 * PI / 6.0, 11.0 * PI / 6.0],
        std: &[0.0; 3],
        unit: "rad",
        doc: "angle beta_i of pivot P_i on the platform (90, 210, 330 degrees)",
        domain: Domain::Any,
    },
    ParamDef {
        name: "elbow",
        nominal: &[1.0, 1.0, -1.0],
        std: &[0.0; 3],
        unit: "1",
        doc: "working mode: sign s_i of each elbow angle (assumption: +1, +1, -1)",
        domain: Domain::Sign,
    },
    ParamDef { name: "m_p", nominal: &[1.5], std: &[0.05], unit: "kg", doc: "platform mass", domain: Domain::Positive },
    ParamDef {
        name: "m_delta",
        nominal: &[1.0],
        std: &[0.0],
        unit: "kg",
        doc: "slider mass",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "alpha",
        nominal: &[0.0],
        std: &[0.1],
        unit: "rad",
        doc: "direction of the prismatic actuator",
        domain: Domain::Any,
    },
    ParamDef {
        name: "g2",
        nominal: &[0.0, 0.0],
        std: &[0.01; 2],
        unit: "m",
        doc: "base joint G_2 = (X_G2, Y_G2)",
        domain: Domain::Any,
    },
    ParamDef {
        name: "g3",
        nominal: &[0.7, 0.0],
        std: &[0.01; 2],
        unit: "m",
        doc: "base joint G_3 = (X_G3, Y_G3)",
        domain: Domain::Any,
    },
    ParamDef {
        name: "gp",
        nominal: &[0.35, 0.7],
        std: &[0.01; 2],
        unit: "m",
        doc: "origin (X_Gp, Y_Gp) of the prismatic actuator",
        domain: Domain::Any,
    },
    ParamDef {
        name: "k_link",
        nominal: &[1.0 / 12.0],
        std: &[0.0],
        unit: "1",
        doc: "link inertia factor: I = k_link m L^2 (assumption: slender rod, 1/12)",
        domain: Domain::Positive,
    },
    ParamDef {
        name: "k_platform",
        nominal: &[0.5],
        std: &[0.0],
        unit: "1",
        doc: "platform inertia factor: I_p = k_platform m_p r_1^2 (assumption: disk, 1/2)",
        domain: Domain::Positive,
    },
];

/// Kinematics of one limb at a state. Angles travel as unit vectors: the
/// closed-form inverse kinematics gives `cos psi` directly, and the rest
/// follows by rotations, so the hot path needs no `acos` or `atan2`.
struct Limb {
    cos_psi: f64,
    sin_psi: f64,
    /// `u(theta_i)` and `u(theta_i + psi_i)`.
    u_t: Vector2<f64>,
    u_tp: Vector2<f64>,
    /// `u(phi_E + beta_i)`.
    u_pivot: Vector2<f64>,
    /// `d f_i / d(theta_i, psi_i)`.
    j: Matrix2<f64>,
    /// `d f_i / d z`.
    fz: Matrix2x4<f64>,
}

/// Sines and cosines shared by the three limbs at one state.
struct Angles {
    u_alpha: Vector2<f64>,
    u_pivot: [Vector2<f64>; 3],
}

impl Angles {
    fn new(p: &[f64; COUNT], z: &Vector4<f64>) -> Angles {
        Angles { u_alpha: u(p[ALPHA]), u_pivot: std::array::from_fn(|i| u(z[2] + p[BETA + i])) }
    }
}

/// `a` turned by +90 degrees: `n(x) = perp(u(x))`.
#[inline]
fn perp(a: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-a.y, a.x)
}

impl Prrr3 {
    /// Vector from base joint `G_i` to pivot `P_i` (MODEL.md section 2).
    fn reach(p: &[f64; COUNT], i: usize, z: &Vector4<f64>, angles: &Angles) -> Vector2<f64> {
        let base = match i {
            0 => Vector2::new(p[GP], p[GP + 1]) + z[3] * angles.u_alpha,
            1 => Vector2::new(p[G2], p[G2 + 1]),
            _ => Vector2::new(p[G3], p[G3 + 1]),
        };
        Vector2::new(z[0], z[1]) + p[R + i] * angles.u_pivot[i] - base
    }

    /// Cosine of the elbow angle of limb `i` (closure needs `|c| < 1 - margin`).
    fn elbow_cos(p: &[f64; COUNT], i: usize, d: &Vector2<f64>) -> f64 {
        let (l1, l2) = (p[L1 + i], p[L2 + i]);
        (d.norm_squared() - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    }

    /// Closed-form inverse kinematics and Jacobian blocks of limb `i`.
    fn limb(p: &[f64; COUNT], i: usize, z: &Vector4<f64>, angles: &Angles) -> Option<Limb> {
        let d = Self::reach(p, i, z, angles);
        let c = Self::elbow_cos(p, i, &d);
        // Written so that NaN also fails.
        if !(c.abs() < 1.0 - FOLD_MARGIN) {
            return None;
        }
        let (l1, l2) = (p[L1 + i], p[L2 + i]);
        let s = p[ELBOW + i] * (1.0 - c * c).sqrt();
        // theta = atan2(d) - atan2(l2 s, l1 + l2 c); both vectors have length |d|.
        let w = Vector2::new(l1 + l2 * c, l2 * s);
        let d2 = d.norm_squared();
        let u_t = Vector2::new(d.x * w.x + d.y * w.y, d.y * w.x - d.x * w.y) / d2;
        let u_tp = Vector2::new(u_t.x * c - u_t.y * s, u_t.y * c + u_t.x * s);
        let n_tp = perp(u_tp);
        let j = Matrix2::from_columns(&[l1 * perp(u_t) + l2 * n_tp, l2 * n_tp]);
        let slider = if i == 0 { angles.u_alpha } else { Vector2::zeros() };
        let fz = Matrix2x4::from_columns(&[
            Vector2::new(-1.0, 0.0),
            Vector2::new(0.0, -1.0),
            -p[R + i] * perp(angles.u_pivot[i]),
            slider,
        ]);
        Some(Limb { cos_psi: c, sin_psi: s, u_t, u_tp, u_pivot: angles.u_pivot[i], j, fz })
    }

    /// The joint angles q_D = (theta_1, psi_1, ..., theta_3, psi_3) at `z`,
    /// by the formulas of MODEL.md section 2 (angles are not wrapped).
    pub fn dependent(p: &[f64; COUNT], z: &Vector4<f64>) -> Option<[f64; 6]> {
        let angles = Angles::new(p, z);
        let mut q = [0.0; 6];
        for i in 0..3 {
            let d = Self::reach(p, i, z, &angles);
            let c = Self::elbow_cos(p, i, &d);
            if !(c.abs() < 1.0 - FOLD_MARGIN) {
                return None;
            }
            let (l1, l2) = (p[L1 + i], p[L2 + i]);
            let psi = p[ELBOW + i] * c.acos();
            q[2 * i] = d.y.atan2(d.x) - (l2 * psi.sin()).atan2(l1 + l2 * c);
            q[2 * i + 1] = psi;
        }
        Some(q)
    }

    /// Loop-closure residual `f_i` of limb `i` at joint angles `(theta, psi)`.
    pub fn closure_residual(p: &[f64; COUNT], i: usize, z: &Vector4<f64>, theta: f64, psi: f64) -> Vector2<f64> {
        let angles = Angles::new(p, z);
        p[L1 + i] * u(theta) + p[L2 + i] * u(theta + psi) - Self::reach(p, i, z, &angles)
    }

    /// The velocity map rows of limb `i`: `(theta_dot, psi_dot) = R_i zd`, and their
    /// time derivative `Rdot_i`, returned as `(R_i, Rdot_i)`.
    fn limb_velocity(
        p: &[f64; COUNT],
        i: usize,
        zd: &Vector4<f64>,
        limb: &Limb,
    ) -> Option<(Matrix2x4<f64>, Matrix2x4<f64>)> {
        let j_inv = limb.j.try_inverse()?;
        let s = j_inv * limb.fz;
        let rates = -(s * zd);
        let (theta_dot, psi_dot) = (rates[0], rates[1]);
        let (l1, l2) = (p[L1 + i], p[L2 + i]);
        let j_dot = Matrix2::from_columns(&[
            -l1 * limb.u_t * theta_dot - l2 * limb.u_tp * (theta_dot + psi_dot),
            -l2 * limb.u_tp * (theta_dot + psi_dot),
        ]);
        let mut fz_dot = Matrix2x4::zeros();
        fz_dot.set_column(2, &(p[R + i] * limb.u_pivot * zd[2]));
        let s_dot = j_inv * (fz_dot - j_dot * s);
        Some((-s, -s_dot))
    }

    /// Velocity maps `R` (10x4) and `Rdot`, in q order
    /// `[delta, theta_1, psi_1, theta_2, psi_2, theta_3, psi_3, x_E, y_E, phi_E]`.
    pub fn velocity_map(
        p: &[f64; COUNT],
        z: &Vector4<f64>,
        zd: &Vector4<f64>,
    ) -> Option<(SMatrix<f64, 10, 4>, SMatrix<f64, 10, 4>)> {
        let angles = Angles::new(p, z);
        let mut r = SMatrix::<f64, 10, 4>::zeros();
        let mut r_dot = SMatrix::<f64, 10, 4>::zeros();
        r[(0, 3)] = 1.0;
        for k in 0..3 {
            r[(7 + k, k)] = 1.0;
        }
        for i in 0..3 {
            let limb = Self::limb(p, i, z, &angles)?;
            let (ri, ri_dot) = Self::limb_velocity(p, i, zd, &limb)?;
            r.fixed_view_mut::<2, 4>(1 + 2 * i, 0).copy_from(&ri);
            r_dot.fixed_view_mut::<2, 4>(1 + 2 * i, 0).copy_from(&ri_dot);
        }
        Some((r, r_dot))
    }

    fn link_inertias(p: &[f64; COUNT], i: usize) -> (f64, f64) {
        let k = p[K_LINK];
        (k * p[M1 + i] * p[L1 + i].powi(2), k * p[M2 + i] * p[L2 + i].powi(2))
    }

    /// Adds `Rbᵀ Mb Rb` to `M~` and `Rbᵀ (Mb Rbdot + Cb Rb)` to `C~` for one block.
    fn accumulate<const K: usize>(
        out: &mut Reduced<4>,
        rb: &SMatrix<f64, K, 4>,
        rb_dot: &SMatrix<f64, K, 4>,
        mb: &SMatrix<f64, K, K>,
        cb: &SMatrix<f64, K, K>,
    ) {
        let rb_t = rb.transpose();
        out.m += rb_t * (mb * rb);
        out.c += rb_t * (mb * rb_dot + cb * rb);
    }

    /// Limb 1's block over `(delta, theta_1, psi_1)`: the chain block plus the slider's
    /// row and column (MODEL.md section 3), as `(M_1, C_1)`.
    fn slider_blocks(
        p: &[f64; COUNT],
        limb: &Limb,
        u_alpha: &Vector2<f64>,
        rates: &nalgebra::Vector2<f64>,
        chain: (Matrix2<f64>, Matrix2<f64>),
    ) -> (Matrix3<f64>, Matrix3<f64>) {
        let (m1, m2) = (p[M1], p[M2]);
        let a_1 = m1 * p[A1] + m2 * p[L1];
        let a_2 = m2 * p[A2];
        // sin and cos of (alpha - theta_1) and (alpha - theta_1 - psi_1), by angle differences.
        let (ca, sa) = (u_alpha.x, u_alpha.y);
        let (s1, c1) = (sa * limb.u_t.x - ca * limb.u_t.y, ca * limb.u_t.x + sa * limb.u_t.y);
        let (s2, c2) = (sa * limb.u_tp.x - ca * limb.u_tp.y, ca * limb.u_tp.x + sa * limb.u_tp.y);
        let m_dt = a_1 * s1 + a_2 * s2;
        let m_dp = a_2 * s2;
        let mut mb = Matrix3::zeros();
        mb[(0, 0)] = p[MDELTA] + m1 + m2;
        mb[(0, 1)] = m_dt;
        mb[(1, 0)] = m_dt;
        mb[(0, 2)] = m_dp;
        mb[(2, 0)] = m_dp;
        mb.fixed_view_mut::<2, 2>(1, 1).copy_from(&chain.0);
        let g1 = -a_1 * c1 - a_2 * c2;
        let g2 = -a_2 * c2;
        let mut cb = Matrix3::zeros();
        cb[(0, 1)] = g1 * rates[0] + g2 * rates[1];
        cb[(0, 2)] = g2 * (rates[0] + rates[1]);
        cb.fixed_view_mut::<2, 2>(1, 1).copy_from(&chain.1);
        (mb, cb)
    }
}

impl Mechanism<4> for Prrr3 {
    type Params = [f64; COUNT];

    const NAME: &'static str = "prrr3";
    const COORDINATES: [&'static str; 4] = ["x_E (m)", "y_E (m)", "phi_E (rad)", "delta (m)"];
    const TABLE: &'static [ParamDef] = TABLE;
    const Z0: [f64; 4] = [0.3, 0.3, 0.0, 0.05];
    const Z_END: [f64; 4] = [0.4, 0.4, 0.0, 0.05];

    fn params(values: &[f64]) -> [f64; COUNT] {
        values.try_into().expect("prrr3 takes 38 parameter values")
    }

    fn closes(p: &[f64; COUNT], z: &Vector4<f64>) -> bool {
        let angles = Angles::new(p, z);
        (0..3).all(|i| Self::elbow_cos(p, i, &Self::reach(p, i, z, &angles)).abs() < 1.0 - FOLD_MARGIN)
    }

    fn reduced(p: &[f64; COUNT], z: &Vector4<f64>, zd: &Vector4<f64>) -> Option<Reduced<4>> {
        let angles = Angles::new(p, z);
        let mut out = Reduced { m: Matrix4::zeros(), c: Matrix4::zeros(), e: Matrix4::zeros() };
        for i in 0..3 {
            let limb = Self::limb(p, i, z, &angles)?;
            let (ri, ri_dot) = Self::limb_velocity(p, i, zd, &limb)?;
            let rates = ri * zd;
            let (i1, i2) = Self::link_inertias(p, i);
            let chain = chain_blocks(
                p[L1 + i],
                p[M1 + i],
                p[M2 + i],
                p[A1 + i],
                p[A2 + i],
                i1,
                i2,
                (limb.cos_psi, limb.sin_psi),
                rates[0],
                rates[1],
            );
            // E~ = Rᵀ B: the theta_i row of R is column i of E~.
            out.e.set_column(i, &ri.row(0).transpose());
            if i > 0 {
                Self::accumulate(&mut out, &ri, &ri_dot, &chain.0, &chain.1);
                continue;
            }
            // Limb 1 rides on the slider: its block spans (delta, theta_1, psi_1).
            let (mb, cb) = Self::slider_blocks(p, &limb, &angles.u_alpha, &rates, chain);
            let mut rb = Matrix3x4::zeros();
            rb[(0, 3)] = 1.0;
            rb.fixed_view_mut::<2, 4>(1, 0).copy_from(&ri);
            let mut rb_dot = Matrix3x4::zeros();
            rb_dot.fixed_view_mut::<2, 4>(1, 0).copy_from(&ri_dot);
            Self::accumulate(&mut out, &rb, &rb_dot, &mb, &cb);
        }
        // The platform's rows of R are the identity on (x_E, y_E, phi_E), and its Rdot is zero.
        let i_p = p[K_PLATFORM] * p[MP] * p[R] * p[R];
        out.m[(0, 0)] += p[MP];
        out.m[(1, 1)] += p[MP];
        out.m[(2, 2)] += i_p;
        out.e[(3, 3)] = 1.0;
        Some(out)
    }

    fn pose(_p: &[f64; COUNT], z: &Vector4<f64>) -> Pose {
        Pose { x: z[0], y: z[1], phi: z[2], delta: z[3] }
    }
}
