//! The paper's 3-(P)RRR kinematically redundant planar parallel manipulator.
//!
//! Everything follows docs/model.md sections 1 to 3. The reduced matrices are
//! assembled block by block (limb 1 with the slider, limbs 2 and 3, the
//! platform) instead of forming the 10x10 `M`, `C` and `R`: the blocks are
//! tiny and fixed-size, so this is both the clearest and the fastest way.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Matrix4, SMatrix, Vector2, Vector4};

use super::{Domain, Mechanism, ParamDef, Pose, Reduced, ReducedBatch, chain_blocks, u};
use crate::lanes::{LANES, Lanes, Real, V2, has_avx2};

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
struct Limb<T: Real> {
    cos_psi: T,
    sin_psi: T,
    /// `u(theta_i)` and `u(theta_i + psi_i)`.
    u_t: V2<T>,
    u_tp: V2<T>,
    /// `u(phi_E + beta_i)`.
    u_pivot: V2<T>,
    /// Columns of `d f_i / d(theta_i, psi_i)`.
    j_theta: V2<T>,
    j_psi: V2<T>,
    /// The `phi_E` and `delta` columns of `d f_i / d z` (the `x_E`, `y_E` ones are `-I`).
    fz_phi: V2<T>,
    fz_delta: V2<T>,
    /// Whether the loop closes (away from the fold).
    closes: T::Mask,
}

/// Two rows of `R` (or `Rdot`), for `theta_i` and `psi_i`, over z.
type Rows<T> = [[T; 4]; 2];

/// A limb's velocity map: `Phi_qD^-1` of its block, the columns of `S`, and its rows of `R`.
struct LimbMap<T: Real> {
    inv: [[T; 2]; 2],
    s: [[T; 2]; 4],
    r: Rows<T>,
    /// Whether `Phi_qD` is invertible.
    regular: T::Mask,
}

/// Sines and cosines shared by the three limbs at one state.
struct Angles<T> {
    u_alpha: V2<T>,
    u_pivot: [V2<T>; 3],
}

impl<T: Real> Angles<T> {
    /// `u(phi_E + beta_i)` by turning `u(phi_E)`: one sine and cosine per state.
    #[inline(always)]
    fn new(prepared: &PreparedOf<T>, z: &[T; 4]) -> Angles<T> {
        let (sin_phi, cos_phi) = z[2].sin_cos();
        let turn = |b: &V2<T>| V2::new(cos_phi * b.x - sin_phi * b.y, sin_phi * b.x + cos_phi * b.y);
        Angles { u_alpha: prepared.u_alpha, u_pivot: prepared.u_beta.each_ref().map(turn) }
    }
}

impl Angles<f64> {
    /// For a parameter set used once.
    fn of(p: &[f64; COUNT], z: &Vector4<f64>) -> Angles<f64> {
        Angles::new(&<Prrr3 as Mechanism<4>>::prepare(p, None), &arr(z))
    }
}

/// A 3-(P)RRR parameter set with the unit vectors of its fixed angles
/// (`alpha`, `beta_i`), which would otherwise cost four sines and cosines
/// at every state: of one robot (`T = f64`), or of one robot per lane of a
/// batch (`T = Lanes`).
#[derive(Clone, Copy, Debug)]
pub struct PreparedOf<T> {
    p: [T; COUNT],
    u_alpha: V2<T>,
    u_beta: [V2<T>; 3],
}

/// One prepared robot.
pub type Prepared = PreparedOf<f64>;

impl PreparedOf<Lanes> {
    /// The robots of a batch, side by side.
    fn batch(sets: [&Prepared; LANES]) -> PreparedOf<Lanes> {
        let v2 = |f: fn(&Prepared) -> &V2<f64>| {
            V2::new(Lanes(std::array::from_fn(|l| f(sets[l]).x)), Lanes(std::array::from_fn(|l| f(sets[l]).y)))
        };
        PreparedOf {
            p: std::array::from_fn(|k| Lanes(std::array::from_fn(|l| sets[l].p[k]))),
            u_alpha: v2(|s| &s.u_alpha),
            u_beta: [v2(|s| &s.u_beta[0]), v2(|s| &s.u_beta[1]), v2(|s| &s.u_beta[2])],
        }
    }
}

/// `u(angle)`, taken from `base` when it was prepared for the same angle.
fn unit(angle: f64, base: Option<(f64, V2<f64>)>) -> V2<f64> {
    match base {
        Some((a, v)) if a.to_bits() == angle.to_bits() => v,
        _ => {
            let (s, c) = angle.sin_cos();
            V2::new(c, s)
        }
    }
}

/// The unit vectors of the fixed angles, `u(alpha)` and `u(beta_i)`, of the
/// parameters `p` (by flat index): what [`Prrr3::prepare`] derives, for a
/// whole set or for one lane of a batch.
fn angle_units(p: impl Fn(usize) -> f64, base: Option<&Prepared>) -> (V2<f64>, [V2<f64>; 3]) {
    let alpha = unit(p(ALPHA), base.map(|b| (b.p[ALPHA], b.u_alpha)));
    let beta = std::array::from_fn(|i| unit(p(BETA + i), base.map(|b| (b.p[BETA + i], b.u_beta[i]))));
    (alpha, beta)
}

#[inline(always)]
fn dot4<T: Real>(a: &[T; 4], b: &[T; 4]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

/// Adds one block's share to `M~ += Rbᵀ Mb Rb` and `C~ += Rbᵀ (Mb Rbdot + Cb Rb)`.
/// Only the first `W` columns of `Rb` and `Rbdot` may be non-zero (limbs 2 and
/// 3 do not move with the slider), and only the upper triangle of the
/// symmetric `M~` is accumulated. Plain arrays: these tiny products are the
/// hot loop of every study.
#[inline(always)]
fn accumulate<T: Real, const K: usize, const W: usize>(
    m: &mut [[T; 4]; 4],
    c: &mut [[T; 4]; 4],
    rb: &[[T; 4]; K],
    rb_dot: &[[T; 4]; K],
    mb: &[[T; K]; K],
    cb: &[[T; K]; K],
) {
    for a in 0..K {
        let mut x = [T::zero(); W];
        let mut y = [T::zero(); W];
        for b in 0..K {
            for col in 0..W {
                x[col] += mb[a][b] * rb[b][col];
                y[col] += mb[a][b] * rb_dot[b][col] + cb[a][b] * rb[b][col];
            }
        }
        for row in 0..W {
            for col in row..W {
                m[row][col] += rb[a][row] * x[col];
            }
            for col in 0..W {
                c[row][col] += rb[a][row] * y[col];
            }
        }
    }
}

/// The reduced matrices as plain arrays (`M~` upper triangle only), with
/// whether every loop closes.
struct ReducedOf<T: Real> {
    m: [[T; 4]; 4],
    c: [[T; 4]; 4],
    e: [[T; 4]; 4],
    closes: T::Mask,
}

impl Prrr3 {
    /// Vector from base joint `G_i` to pivot `P_i` (docs/model.md section 2).
    #[inline(always)]
    fn reach<T: Real>(p: &[T; COUNT], i: usize, z: &[T; 4], angles: &Angles<T>) -> V2<T> {
        let base = match i {
            0 => V2::new(p[GP], p[GP + 1]) + angles.u_alpha.scale(z[3]),
            1 => V2::new(p[G2], p[G2 + 1]),
            _ => V2::new(p[G3], p[G3 + 1]),
        };
        V2::new(z[0], z[1]) + angles.u_pivot[i].scale(p[R + i]) - base
    }

    /// Cosine of the elbow angle of limb `i` (closure needs `|c| < 1 - margin`).
    #[inline(always)]
    fn elbow_cos<T: Real>(p: &[T; COUNT], i: usize, d: &V2<T>) -> T {
        let (l1, l2) = (p[L1 + i], p[L2 + i]);
        (d.norm_squared() - l1 * l1 - l2 * l2) / (l1 * l2 * 2.0)
    }

    /// Closed-form inverse kinematics and Jacobian blocks of limb `i`.
    #[inline(always)]
    fn limb<T: Real>(p: &[T; COUNT], i: usize, z: &[T; 4], angles: &Angles<T>) -> Limb<T> {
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
    fn limb_map<T: Real>(limb: &Limb<T>) -> LimbMap<T> {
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
    fn limb_rate_map<T: Real>(p: &[T; COUNT], i: usize, zd: &[T; 4], limb: &Limb<T>, map: &LimbMap<T>) -> Rows<T> {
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

    #[inline(always)]
    fn link_inertias<T: Real>(p: &[T; COUNT], i: usize) -> (T, T) {
        let k = p[K_LINK];
        (k * p[M1 + i] * (p[L1 + i] * p[L1 + i]), k * p[M2 + i] * (p[L2 + i] * p[L2 + i]))
    }

    /// Limb 1's block over `(delta, theta_1, psi_1)`: the chain block plus the slider's
    /// row and column (docs/model.md section 3), as `(M_1, C_1)`.
    #[inline(always)]
    fn slider_blocks<T: Real>(
        p: &[T; COUNT],
        limb: &Limb<T>,
        u_alpha: &V2<T>,
        rates: (T, T),
        (mass, coriolis): ([[T; 2]; 2], [[T; 2]; 2]),
    ) -> ([[T; 3]; 3], [[T; 3]; 3]) {
        let (m1, m2) = (p[M1], p[M2]);
        let a_1 = m1 * p[A1] + m2 * p[L1];
        let a_2 = m2 * p[A2];
        // sin and cos of (alpha - theta_1) and (alpha - theta_1 - psi_1), by angle differences.
        let (ca, sa) = (u_alpha.x, u_alpha.y);
        let (s1, c1) = (sa * limb.u_t.x - ca * limb.u_t.y, ca * limb.u_t.x + sa * limb.u_t.y);
        let (s2, c2) = (sa * limb.u_tp.x - ca * limb.u_tp.y, ca * limb.u_tp.x + sa * limb.u_tp.y);
        let m_dt = a_1 * s1 + a_2 * s2;
        let m_dp = a_2 * s2;
        let g1 = -(a_1 * c1) - a_2 * c2;
        let g2 = -(a_2 * c2);
        let (theta_dot, psi_dot) = rates;
        let zero = T::zero();
        let mb = [[p[MDELTA] + m1 + m2, m_dt, m_dp], [m_dt, mass[0][0], mass[0][1]], [m_dp, mass[1][0], mass[1][1]]];
        let cb = [
            [zero, g1 * theta_dot + g2 * psi_dot, g2 * (theta_dot + psi_dot)],
            [zero, coriolis[0][0], coriolis[0][1]],
            [zero, coriolis[1][0], coriolis[1][1]],
        ];
        (mb, cb)
    }

    /// `M~`, `C~` and `E~` at `(z, zd)`: the model itself, for one robot or a batch.
    #[inline(always)]
    fn reduced_of<T: Real>(prepared: &PreparedOf<T>, z: &[T; 4], zd: &[T; 4]) -> ReducedOf<T> {
        let p = &prepared.p;
        let angles = Angles::new(prepared, z);
        let mut m = [[T::zero(); 4]; 4];
        let mut c = [[T::zero(); 4]; 4];
        let mut e = [[T::zero(); 4]; 4];
        let mut closes = T::all();
        for i in 0..3 {
            let limb = Self::limb(p, i, z, &angles);
            let map = Self::limb_map(&limb);
            closes = T::and(closes, T::and(limb.closes, map.regular));
            let (ri, ri_dot) = (map.r, Self::limb_rate_map(p, i, zd, &limb, &map));
            let rates = (dot4(&ri[0], zd), dot4(&ri[1], zd));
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
                rates.0,
                rates.1,
            );
            // E~ = Rᵀ B: the theta_i row of R is column i of E~.
            for (row, x) in ri[0].iter().enumerate() {
                e[row][i] = *x;
            }
            if i > 0 {
                accumulate::<T, 2, 3>(&mut m, &mut c, &ri, &ri_dot, &chain.0, &chain.1);
                continue;
            }
            // Limb 1 rides on the slider: its block spans (delta, theta_1, psi_1),
            // whose R rows are e_4ᵀ and the limb's, and whose Rdot row for delta is zero.
            let (mb, cb) = Self::slider_blocks(p, &limb, &angles.u_alpha, rates, chain);
            let (zero, one) = (T::zero(), T::splat(1.0));
            let rb = [[zero, zero, zero, one], ri[0], ri[1]];
            let rb_dot = [[zero; 4], ri_dot[0], ri_dot[1]];
            accumulate::<T, 3, 4>(&mut m, &mut c, &rb, &rb_dot, &mb, &cb);
        }
        // The platform's rows of R are the identity on (x_E, y_E, phi_E), and its Rdot is zero.
        let i_p = p[K_PLATFORM] * p[MP] * p[R] * p[R];
        m[0][0] += p[MP];
        m[1][1] += p[MP];
        m[2][2] += i_p;
        e[3][3] = T::splat(1.0);
        ReducedOf { m, c, e, closes }
    }

    /// `E~` alone at `z`, with whether every loop closes.
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    fn input_matrix_of<T: Real>(prepared: &PreparedOf<T>, z: &[T; 4]) -> ([[T; 4]; 4], T::Mask) {
        let p = &prepared.p;
        let angles = Angles::new(prepared, z);
        let mut e = [[T::zero(); 4]; 4];
        let mut closes = T::all();
        for i in 0..3 {
            let limb = Self::limb(p, i, z, &angles);
            let map = Self::limb_map(&limb);
            closes = T::and(closes, T::and(limb.closes, map.regular));
            for (row, x) in map.r[0].iter().enumerate() {
                e[row][i] = *x;
            }
        }
        e[3][3] = T::splat(1.0);
        (e, closes)
    }
}

fn arr(v: &Vector4<f64>) -> [f64; 4] {
    [v[0], v[1], v[2], v[3]]
}

fn matrix(a: &[[f64; 4]; 4], symmetric: bool) -> Matrix4<f64> {
    Matrix4::from_fn(|row, col| if symmetric && row > col { a[col][row] } else { a[row][col] })
}

/// The batched model, compiled for whatever vector width the build targets.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn reduced_lanes(p: &PreparedOf<Lanes>, z: &[Lanes; 4], zd: &[Lanes; 4]) -> ReducedBatch<4> {
    let r = Prrr3::reduced_of(p, z, zd);
    let mut m = r.m;
    for row in 0..4 {
        for col in 0..row {
            m[row][col] = m[col][row];
        }
    }
    ReducedBatch { m, c: r.c, e: r.e, closes: r.closes }
}

/// The same code with 256-bit vectors (same operations, same bits).
#[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2"))]
fn reduced_lanes_avx2(p: &PreparedOf<Lanes>, z: &[Lanes; 4], zd: &[Lanes; 4]) -> ReducedBatch<4> {
    reduced_lanes(p, z, zd)
}

#[inline(always)]
fn input_matrix_lanes(p: &PreparedOf<Lanes>, z: &[Lanes; 4]) -> ([[Lanes; 4]; 4], [bool; LANES]) {
    Prrr3::input_matrix_of(p, z)
}

#[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2"))]
fn input_matrix_lanes_avx2(p: &PreparedOf<Lanes>, z: &[Lanes; 4]) -> ([[Lanes; 4]; 4], [bool; LANES]) {
    input_matrix_lanes(p, z)
}

impl Mechanism<4> for Prrr3 {
    type Params = [f64; COUNT];
    type Prepared = Prepared;
    type Batch = PreparedOf<Lanes>;

    const NAME: &'static str = "prrr3";
    const COORDINATES: [&'static str; 4] = ["x_E (m)", "y_E (m)", "phi_E (rad)", "delta (m)"];
    const TABLE: &'static [ParamDef] = TABLE;
    const Z0: [f64; 4] = [0.3, 0.3, 0.0, 0.05];
    const Z_END: [f64; 4] = [0.4, 0.4, 0.0, 0.05];

    fn params(values: &[f64]) -> [f64; COUNT] {
        values.try_into().expect("prrr3 takes 38 parameter values")
    }

    fn closes(p: &[f64; COUNT], z: &Vector4<f64>) -> bool {
        let angles = Angles::of(p, z);
        (0..3).all(|i| Self::elbow_cos(p, i, &Self::reach(p, i, &arr(z), &angles)).abs() < 1.0 - FOLD_MARGIN)
    }

    fn prepare(p: &[f64; COUNT], base: Option<&Prepared>) -> Prepared {
        let (u_alpha, u_beta) = angle_units(|i| p[i], base);
        Prepared { p: *p, u_alpha, u_beta }
    }

    fn reduced_with(prepared: &Prepared, z: &Vector4<f64>, zd: &Vector4<f64>) -> Option<Reduced<4>> {
        let r = Self::reduced_of(prepared, &arr(z), &arr(zd));
        r.closes.then(|| Reduced { m: matrix(&r.m, true), c: matrix(&r.c, false), e: matrix(&r.e, false) })
    }

    fn input_matrix_with(prepared: &Prepared, z: &Vector4<f64>) -> Option<Matrix4<f64>> {
        let (e, closes) = Self::input_matrix_of(prepared, &arr(z));
        closes.then(|| matrix(&e, false))
    }

    fn batch(sets: [&Prepared; LANES]) -> PreparedOf<Lanes> {
        PreparedOf::batch(sets)
    }

    fn set_lane_param(batch: &mut PreparedOf<Lanes>, lane: usize, index: usize, value: f64) {
        batch.p[index].0[lane] = value;
    }

    fn prepare_lane(batch: &mut PreparedOf<Lanes>, lane: usize, base: &Prepared) {
        let (alpha, beta) = angle_units(|i| batch.p[i].0[lane], Some(base));
        for (slot, v) in
            std::iter::once(&mut batch.u_alpha).chain(&mut batch.u_beta).zip(std::iter::once(alpha).chain(beta))
        {
            slot.x.0[lane] = v.x;
            slot.y.0[lane] = v.y;
        }
    }

    fn reduced_batch(p: &PreparedOf<Lanes>, z: &[Lanes; 4], zd: &[Lanes; 4]) -> ReducedBatch<4> {
        if has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { reduced_lanes_avx2(p, z, zd) }
        } else {
            reduced_lanes(p, z, zd)
        }
    }

    fn input_matrix_batch(p: &PreparedOf<Lanes>, z: &[Lanes; 4]) -> ([[Lanes; 4]; 4], [bool; LANES]) {
        if has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { input_matrix_lanes_avx2(p, z) }
        } else {
            input_matrix_lanes(p, z)
        }
    }

    fn pose(_p: &[f64; COUNT], z: &Vector4<f64>) -> Pose {
        Pose { x: z[0], y: z[1], phi: z[2], delta: z[3] }
    }
}
