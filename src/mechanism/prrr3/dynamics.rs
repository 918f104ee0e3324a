//! The 3-(P)RRR's dynamics (docs/model.md section 3): the reduced matrices
//! assembled block by block (limb 1 with the slider, limbs 2 and 3, the
//! platform) instead of forming the 10x10 `M`, `C` and `R`.

use super::Prrr3;
use super::batch::PreparedOf;
use super::kinematics::{Angles, Limb, dot4};
use super::params::*;
use crate::lanes::{Real, V2};
use crate::mechanism::chain_blocks;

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
pub(super) struct ReducedOf<T: Real> {
    pub(super) m: [[T; 4]; 4],
    pub(super) c: [[T; 4]; 4],
    pub(super) e: [[T; 4]; 4],
    pub(super) closes: T::Mask,
}

impl Prrr3 {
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
    pub(super) fn reduced_of<T: Real>(prepared: &PreparedOf<T>, z: &[T; 4], zd: &[T; 4]) -> ReducedOf<T> {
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
    pub(super) fn input_matrix_of<T: Real>(prepared: &PreparedOf<T>, z: &[T; 4]) -> ([[T; 4]; 4], T::Mask) {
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
