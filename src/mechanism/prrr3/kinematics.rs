//! The 3-(P)RRR's kinematics (docs/model.md section 2): closed-form inverse
//! kinematics per limb, the constraint Jacobians, and the velocity maps `R`
//! and `Rdot`, for one robot (`f64`) or a batch (`Lanes`).

use nalgebra::{SMatrix, Vector2, Vector4};

use super::batch::{PreparedOf, prepare};
use super::params::*;
use super::{FOLD_MARGIN, Prrr3, arr};
use crate::lanes::{Real, V2};
use crate::mechanism::u;

/// The product of a row of a velocity map with the four rates, written
/// out: the kinematics' rates and the dynamics' blocks are made of it.
#[inline(always)]
pub(super) fn dot4<T: Real>(a: &[T; 4], b: &[T; 4]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

/// Kinematics of one limb at a state. Angles travel as unit vectors: the
/// closed-form inverse kinematics gives `cos psi` directly, and the rest
/// follows by rotations, so the hot path needs no `acos` or `atan2`.
pub(super) struct Limb<T: Real> {
    pub(super) cos_psi: T,
    pub(super) sin_psi: T,
    /// `u(theta_i)` and `u(theta_i + psi_i)`.
    pub(super) u_t: V2<T>,
    pub(super) u_tp: V2<T>,
    /// `u(phi_E + beta_i)`.
    pub(super) u_pivot: V2<T>,
    /// Columns of `d f_i / d(theta_i, psi_i)`.
    pub(super) j_theta: V2<T>,
    pub(super) j_psi: V2<T>,
    /// The `phi_E` and `delta` columns of `d f_i / d z` (the `x_E`, `y_E` ones are `-I`).
    pub(super) fz_phi: V2<T>,
    pub(super) fz_delta: V2<T>,
    /// Whether the loop closes (away from the fold).
    pub(super) closes: T::Mask,
}

/// Two rows of `R` (or `Rdot`), for `theta_i` and `psi_i`, over z.
pub(super) type Rows<T> = [[T; 4]; 2];

/// A limb's velocity map: `Phi_qD^-1` of its block, the columns of `S`, and its rows of `R`.
pub(super) struct LimbMap<T: Real> {
    pub(super) inv: [[T; 2]; 2],
    pub(super) s: [[T; 2]; 4],
    pub(super) r: Rows<T>,
    /// Whether `Phi_qD` is invertible.
    pub(super) regular: T::Mask,
}

/// Sines and cosines shared by the three limbs at one state.
pub(super) struct Angles<T> {
    pub(super) u_alpha: V2<T>,
    pub(super) u_pivot: [V2<T>; 3],
}

impl<T: Real> Angles<T> {
    /// `u(phi_E + beta_i)` by turning `u(phi_E)`: one sine and cosine per state.
    #[inline(always)]
    pub(super) fn new(prepared: &PreparedOf<T>, z: &[T; 4]) -> Angles<T> {
        let (sin_phi, cos_phi) = z[2].sin_cos();
        let turn = |b: &V2<T>| V2::new(cos_phi * b.x - sin_phi * b.y, sin_phi * b.x + cos_phi * b.y);
        Angles { u_alpha: prepared.u_alpha, u_pivot: prepared.u_beta.each_ref().map(turn) }
    }
}

impl Angles<f64> {
    /// For a parameter set used once.
    pub(super) fn of(p: &[f64; COUNT], z: &Vector4<f64>) -> Angles<f64> {
        Angles::new(&prepare(p, None), &arr(z))
    }
}

impl Prrr3 {
    /// Vector from base joint `G_i` to pivot `P_i` (docs/model.md section 2).
    #[inline(always)]
    pub(super) fn reach<T: Real>(p: &[T; COUNT], i: usize, z: &[T; 4], angles: &Angles<T>) -> V2<T> {
        let base = match i {
            0 => V2::new(p[GP], p[GP + 1]) + angles.u_alpha.scale(z[3]),
            1 => V2::new(p[G2], p[G2 + 1]),
            _ => V2::new(p[G3], p[G3 + 1]),
        };
        V2::new(z[0], z[1]) + angles.u_pivot[i].scale(p[R + i]) - base
    }

    /// Cosine of the elbow angle of limb `i` (closure needs `|c| < 1 - margin`).
    #[inline(always)]
    pub(super) fn elbow_cos<T: Real>(p: &[T; COUNT], i: usize, d: &V2<T>) -> T {
        let (l1, l2) = (p[L1 + i], p[L2 + i]);
        (d.norm_squared() - l1 * l1 - l2 * l2) / (l1 * l2 * 2.0)
    }

    /// Closed-form inverse kinematics and Jacobian blocks of limb `i`.
    #[inline(always)]
    pub(super) fn limb<T: Real>(p: &[T; COUNT], i: usize, z: &[T; 4], angles: &Angles<T>) -> Limb<T> {
        let d = Self::reach(p, i, z, angles);
        let c = Self::elbow_cos(p, i, &d);
        let (l1, l2) = (p[L1 + i], p[L2 + i]);
        let s = p[ELBOW + i] * (T::splat(1.0) - c * c).sqrt();
        // theta = atan2(d) - atan2(l2 s, l1 + l2 c); both vectors have length |d|.
        let w = V2::new(l1 + l2 * c, l2 * s);
        let d2 = d.norm_squared();
        let u_t = V2::new((d.x * w.x + d.y * w.y) / d2, (d.y * w.x - d.x * w.y) / d2);
        let u_tp = V2::new(u_t.x * c - u_t.y * s, u_t.y * c + u_t.x * s);
        let n_tp = u_tp.perp();
        Limb {
            cos_psi: c,
            sin_psi: s,
            u_t,
            u_tp,
            u_pivot: angles.u_pivot[i],
            j_theta: u_t.perp().scale(l1) + n_tp.scale(l2),
            j_psi: n_tp.scale(l2),
            fz_phi: angles.u_pivot[i].perp().scale(-p[R + i]),
            fz_delta: if i == 0 { angles.u_alpha } else { V2::zero() },
            // NaN fails too.
            closes: c.abs_below(1.0 - FOLD_MARGIN),
        }
    }

    /// The joint angles q_D = (theta_1, psi_1, ..., theta_3, psi_3) at `z`,
    /// by the formulas of docs/model.md section 2 (angles are not wrapped).
    pub fn dependent(p: &[f64; COUNT], z: &Vector4<f64>) -> Option<[f64; 6]> {
        let angles = Angles::of(p, z);
        let mut q = [0.0; 6];
        for i in 0..3 {
            let d = Self::reach(p, i, &arr(z), &angles);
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
        let angles = Angles::of(p, z);
        let d = Self::reach(p, i, &arr(z), &angles);
        p[L1 + i] * u(theta) + p[L2 + i] * u(theta + psi) - Vector2::new(d.x, d.y)
    }

    /// Limb `i`'s rows of `R`: with `S = Phi_qD^-1 Phi_z`, `R = -S`.
    #[inline(always)]
    pub(super) fn limb_map<T: Real>(limb: &Limb<T>) -> LimbMap<T> {
        let (jt, jp) = (limb.j_theta, limb.j_psi);
        let det = jt.x * jp.y - jp.x * jt.y;
        let inv = [[jp.y / det, -jp.x / det], [-jt.y / det, jt.x / det]];
        let solve = |v: V2<T>| [inv[0][0] * v.x + inv[0][1] * v.y, inv[1][0] * v.x + inv[1][1] * v.y];
        // Columns of S, one per coordinate of z.
        let s = [[-inv[0][0], -inv[1][0]], [-inv[0][1], -inv[1][1]], solve(limb.fz_phi), solve(limb.fz_delta)];
        let r = [s.map(|sc| -sc[0]), s.map(|sc| -sc[1])];
        LimbMap { inv, s, r, regular: det.nonzero() }
    }

    /// Limb `i`'s rows of `Rdot = -Phi_qD^-1 (Phi_z_dot - Phi_qD_dot S)`.
    #[inline(always)]
    pub(super) fn limb_rate_map<T: Real>(
        p: &[T; COUNT],
        i: usize,
        zd: &[T; 4],
        limb: &Limb<T>,
        map: &LimbMap<T>,
    ) -> Rows<T> {
        let inv = &map.inv;
        let (theta_dot, psi_dot) = (dot4(&map.r[0], zd), dot4(&map.r[1], zd));
        let (l1, l2) = (p[L1 + i], p[L2 + i]);
        let jd_t = -(limb.u_t.scale(l1 * theta_dot)) - limb.u_tp.scale(l2 * (theta_dot + psi_dot));
        let jd_p = -(limb.u_tp.scale(l2 * (theta_dot + psi_dot)));
        let mut r_dot = [[T::zero(); 4]; 2];
        for (col, sc) in map.s.iter().enumerate() {
            let mut w = -(jd_t.scale(sc[0]) + jd_p.scale(sc[1]));
            if col == 2 {
                w = w + limb.u_pivot.scale(p[R + i] * zd[2]);
            }
            r_dot[0][col] = -(inv[0][0] * w.x + inv[0][1] * w.y);
            r_dot[1][col] = -(inv[1][0] * w.x + inv[1][1] * w.y);
        }
        r_dot
    }

    /// Velocity maps `R` (10x4) and `Rdot`, in q order
    /// `[delta, theta_1, psi_1, theta_2, psi_2, theta_3, psi_3, x_E, y_E, phi_E]`.
    pub fn velocity_map(
        p: &[f64; COUNT],
        z: &Vector4<f64>,
        zd: &Vector4<f64>,
    ) -> Option<(SMatrix<f64, 10, 4>, SMatrix<f64, 10, 4>)> {
        let angles = Angles::of(p, z);
        let mut r = SMatrix::<f64, 10, 4>::zeros();
        let mut r_dot = SMatrix::<f64, 10, 4>::zeros();
        r[(0, 3)] = 1.0;
        for k in 0..3 {
            r[(7 + k, k)] = 1.0;
        }
        for i in 0..3 {
            let limb = Self::limb(p, i, &arr(z), &angles);
            let map = Self::limb_map(&limb);
            if !(limb.closes && map.regular) {
                return None;
            }
            let (ri, ri_dot) = (map.r, Self::limb_rate_map(p, i, &arr(zd), &limb, &map));
            for a in 0..2 {
                for col in 0..4 {
                    r[(1 + 2 * i + a, col)] = ri[a][col];
                    r_dot[(1 + 2 * i + a, col)] = ri_dot[a][col];
                }
            }
        }
        Some((r, r_dot))
    }
}
