//! What the 3-(P)RRR works out once per parameter set (the unit vectors of
//! its fixed angles), for one robot or for a batch of robots side by side,
//! and the batched model that runs on it.

use super::Prrr3;
use super::params::*;
use crate::lanes::{LANES, Lanes, Real, V2};
use crate::mechanism::ReducedBatch;

/// A 3-(P)RRR parameter set with the unit vectors of its fixed angles
/// (`alpha`, `beta_i`), which would otherwise cost four sines and cosines
/// at every state: of one robot (`T = f64`), or of one robot per lane of a
/// batch (`T = Lanes`).
#[derive(Clone, Copy, Debug)]
pub struct PreparedOf<T> {
    pub(super) p: [T; COUNT],
    pub(super) u_alpha: V2<T>,
    pub(super) u_beta: [V2<T>; 3],
}

/// One prepared robot.
pub type Prepared = PreparedOf<f64>;

impl PreparedOf<Lanes> {
    /// The robots of a batch, side by side.
    pub(super) fn batch(sets: [&Prepared; LANES]) -> PreparedOf<Lanes> {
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
/// parameters `p` (by flat index): what [`prepare`] derives, for a
/// whole set or for one lane of a batch.
fn angle_units(p: impl Fn(usize) -> f64, base: Option<&Prepared>) -> (V2<f64>, [V2<f64>; 3]) {
    let alpha = unit(p(ALPHA), base.map(|b| (b.p[ALPHA], b.u_alpha)));
    let beta = std::array::from_fn(|i| unit(p(BETA + i), base.map(|b| (b.p[BETA + i], b.u_beta[i]))));
    (alpha, beta)
}

/// The batched model: inlined into the caller, so it is compiled for
/// whatever vector width the caller is (see [`crate::lanes::Simd::run`]).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(super) fn reduced_lanes(p: &PreparedOf<Lanes>, z: &[Lanes; 4], zd: &[Lanes; 4]) -> ReducedBatch<4> {
    let r = Prrr3::reduced_of(p, z, zd);
    let mut m = r.m;
    for row in 0..4 {
        for col in 0..row {
            m[row][col] = m[col][row];
        }
    }
    ReducedBatch { m, c: r.c, e: r.e, g: [Lanes::zero(); 4], closes: r.closes }
}

#[inline(always)]
pub(super) fn input_matrix_lanes(p: &PreparedOf<Lanes>, z: &[Lanes; 4]) -> ([[Lanes; 4]; 4], [bool; LANES]) {
    Prrr3::input_matrix_of(p, z)
}

/// `p` prepared, reusing `base`'s unit vectors where the angles agree.
pub(super) fn prepare(p: &[f64; COUNT], base: Option<&Prepared>) -> Prepared {
    let (u_alpha, u_beta) = angle_units(|i| p[i], base);
    Prepared { p: *p, u_alpha, u_beta }
}

/// Re-derives lane `lane` of `batch` after its parameters were written.
pub(super) fn prepare_lane(batch: &mut PreparedOf<Lanes>, lane: usize, base: &Prepared) {
    let (alpha, beta) = angle_units(|i| batch.p[i].0[lane], Some(base));
    for (slot, v) in
        std::iter::once(&mut batch.u_alpha).chain(&mut batch.u_beta).zip(std::iter::once(alpha).chain(beta))
    {
        slot.x.0[lane] = v.x;
        slot.y.0[lane] = v.y;
    }
}
