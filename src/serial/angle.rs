//! The sine and cosine of a joint angle, written over [`Real`].
//!
//! A revolute joint's rotation needs `sin q` and `cos q` at every step. The C
//! library computes them one number at a time, so a batch of four robots
//! paid four library calls per joint, twice per step (the dynamics and the
//! tip): about a tenth of a 7-joint random-matrix step. Written once over
//! [`Real`], the same few dozen operations run on all lanes at once, and a
//! lane gets the bits that one robot's `f64` call gets, as everywhere in the
//! kernel.
//!
//! The method is the textbook one. `q = n π/2 + r` with `n` the nearest
//! integer to `q 2/π` and `|r| <= π/4`; `r` is formed in three steps
//! (Cody and Waite) from a split of `π/2` whose first two parts carry 33 bits
//! each, so that `n` times either is exact while `|n| < 2^20`. On
//! `|r| <= π/4` the Taylor series of `sin` to `r^17` and of `cos` to `r^18`
//! leave out less than `1e-19`; what remains is the rounding of the sums,
//! about one unit in the last place (the tests bound it against the
//! library). `n mod 4` then picks the signs and whether sine and cosine
//! swap. Beyond [`REDUCED`] radians the split is no longer exact, and the
//! library's value is used there instead, lane by lane.

use crate::lanes::Real;

/// `π/2 = P1 + P2 + P3`: `P1` and `P2` are 33-bit truncations, `P3` the rest rounded.
const P1: f64 = 1.570_796_326_734_125_6;
const P2: f64 = 6.077_100_506_303_966e-11;
const P3: f64 = 2.022_266_248_795_950_6e-21;
/// `2/π`.
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// The angles (rad) below which `n P1` and `n P2` are exact: `|n| < 2^20`.
pub const REDUCED: f64 = 1.0e6;
/// Adding and subtracting `1.5 · 2^52` rounds a number below `2^51` to the
/// nearest integer (ties to even), in any IEEE double arithmetic.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// `(-1)^k / (2k + 1)!` and `(-1)^k / (2k)!`, k = 1 .. 9.
const SIN: [f64; 8] = [
    -1.666_666_666_666_666_6e-1,
    8.333_333_333_333_333e-3,
    -1.984_126_984_126_984e-4,
    2.755_731_922_398_589_3e-6,
    -2.505_210_838_544_172e-8,
    1.605_904_383_682_161_3e-10,
    -7.647_163_731_819_816e-13,
    2.811_457_254_345_520_6e-15,
];
const COS: [f64; 9] = [
    -0.5,
    4.166_666_666_666_666_4e-2,
    -1.388_888_888_888_889e-3,
    2.480_158_730_158_73e-5,
    -2.755_731_922_398_589e-7,
    2.087_675_698_786_81e-9,
    -1.147_074_559_772_972_5e-11,
    4.779_477_332_387_385e-14,
    -1.561_920_696_858_622_5e-16,
];

/// The nearest integer to `x` (`|x| < 2^51`).
#[inline(always)]
fn nearest<R: Real>(x: R) -> R {
    (x + R::splat(ROUNDER)) - R::splat(ROUNDER)
}

/// `k mod m` for an integer `k` and `m` of 2 or 4, exactly: `m` times the
/// nearest integer to `(k − (m − 1)/2)/m` is the multiple of `m` at or below `k`.
#[inline(always)]
fn modulo<R: Real>(k: R, m: f64) -> R {
    k - nearest((k - R::splat((m - 1.0) / 2.0)) * (1.0 / m)) * m
}

/// Horner's rule in `x` over `coefficients`, the first one the lowest power.
#[inline(always)]
fn horner<R: Real>(x: R, coefficients: &[f64]) -> R {
    let mut sum = R::zero();
    for &c in coefficients.iter().rev() {
        sum = sum * x + R::splat(c);
    }
    sum
}

/// `(sin q, cos q)`.
#[inline(always)]
pub fn sin_cos<R: Real>(q: R) -> (R, R) {
    let n = nearest(q * TWO_OVER_PI);
    let r = ((q - n * P1) - n * P2) - n * P3;
    let r2 = r * r;
    let sin_r = r + r * r2 * horner(r2, &SIN);
    let cos_r = R::splat(1.0) + r2 * horner(r2, &COS);
    // q = n π/2 + r: quadrant n mod 4 of (sin, cos) is (s, c), (c, −s), (−s, −c), (−c, s).
    let quadrant = modulo(n, 4.0);
    let odd = modulo(quadrant, 2.0).gt(R::splat(0.5));
    let (s, c) = (R::select(odd, cos_r, sin_r), R::select(odd, sin_r, cos_r));
    let sin = R::select(quadrant.gt(R::splat(1.5)), -s, s);
    let cos = R::select(modulo(quadrant + R::splat(1.0), 4.0).gt(R::splat(1.5)), -c, c);
    let inside = q.abs_below(REDUCED);
    if R::every(inside) {
        return (sin, cos);
    }
    let (library_sin, library_cos) = q.sin_cos();
    (R::select(inside, sin, library_sin), R::select(inside, cos, library_cos))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::Lanes;

    /// Units in the last place between `x` and the library's `reference`,
    /// counted against the larger of the two magnitudes and 2^-53 (near a
    /// zero of sin or cos, an absolute error of one rounding of `r`).
    fn ulps(x: f64, reference: f64) -> f64 {
        (x - reference).abs() / (f64::EPSILON * reference.abs().max(x.abs()).max(f64::EPSILON / 2.0))
    }

    fn worst_on(angles: impl Iterator<Item = f64>) -> f64 {
        angles
            .map(|q| {
                let ((s, c), (ls, lc)) = (sin_cos(q), q.sin_cos());
                ulps(s, ls).max(ulps(c, lc))
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn agrees_with_the_library_to_a_few_units_in_the_last_place() {
        // A dense sweep over the angles joints reach, the quadrant edges and
        // their neighbours, and sparse angles out to the reduction's limit.
        let sweep = (-200_000..=200_000).map(|i| i as f64 * 1.0e-4 * std::f64::consts::PI);
        let edges = (-64..=64).flat_map(|k| {
            let edge = k as f64 * std::f64::consts::FRAC_PI_4;
            [edge, edge.next_up(), edge.next_down()]
        });
        let far = (1..2000).map(|i| i as f64 * 499.75);
        let tiny = [0.0, -0.0, 1e-300, -1e-300, 1e-8, f64::MIN_POSITIVE];
        let worst = worst_on(sweep.chain(edges).chain(far).chain(tiny));
        assert!(worst <= 2.0, "worst error {worst} ulp");
    }

    #[test]
    fn small_angles_keep_their_sign_and_size() {
        for q in [1e-300, 1e-20, 1e-10, -1e-10] {
            let (s, c) = sin_cos(q);
            assert_eq!(s, q, "sin q = q to the last bit for tiny q");
            assert_eq!(c, 1.0);
        }
    }

    #[test]
    fn beyond_the_reduction_the_library_answers_and_a_lane_keeps_its_bits() {
        let q = [0.3, 2.0e6, -7.5, f64::NAN];
        let (s, c) = sin_cos(Lanes(q));
        for (l, &one) in q.iter().enumerate() {
            let (ls, lc) = sin_cos(one);
            assert_eq!((s.0[l].to_bits(), c.0[l].to_bits()), (ls.to_bits(), lc.to_bits()), "lane {l}");
        }
        assert_eq!(sin_cos(2.0e6), 2.0e6_f64.sin_cos());
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
    }
}
