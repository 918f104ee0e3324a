//! The ziggurat normal sampler against the standard normal distribution.
//! Every bound is five standard errors for the number of draws, so a
//! correct sampler fails one with odds below 10^-6.

use rmuq::normal::normal;
use rmuq::rng::{self, Purpose};

const DRAWS: usize = 1_000_000;

fn draws() -> Vec<f64> {
    let key = rng::key(21, Purpose::RandomMatrix);
    // Twenty draws per stream, as a parametric sample-step takes them.
    (0..DRAWS / 20)
        .flat_map(|j| {
            let mut s = rng::stream(&key, j as u64, 3);
            (0..20).map(move |_| normal(&mut s))
        })
        .collect()
}

/// The standard normal distribution function, from the complementary error
/// function by its continued-fraction-free Chebyshev fit (Numerical
/// Recipes' `erfcc`, fractional error below 1.2e-7 everywhere).
fn phi(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98 + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let erfc = t * poly.exp();
    if x >= 0.0 { 1.0 - 0.5 * erfc } else { 0.5 * erfc }
}

#[test]
fn moments_are_those_of_the_standard_normal() {
    let x = draws();
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let m4 = x.iter().map(|v| v.powi(4)).sum::<f64>() / n;
    let m3 = x.iter().map(|v| v.powi(3)).sum::<f64>() / n;
    // Standard errors: mean 1/sqrt(n); variance sqrt(2/n); third moment
    // sqrt(15/n); fourth moment sqrt((105 - 9)/n).
    assert!(mean.abs() < 5.0 / n.sqrt(), "mean {mean}");
    assert!((var - 1.0).abs() < 5.0 * (2.0 / n).sqrt(), "variance {var}");
    assert!(m3.abs() < 5.0 * (15.0 / n).sqrt(), "third moment {m3}");
    assert!((m4 - 3.0).abs() < 5.0 * (96.0 / n).sqrt(), "fourth moment {m4}");
}

#[test]
fn the_distribution_function_matches_everywhere_including_the_tails() {
    let mut x = draws();
    x.sort_by(f64::total_cmp);
    let n = x.len() as f64;
    // Kolmogorov-Smirnov: P(sqrt(n) D > 1.95) = 0.001; 2.2 leaves room for the
    // 1.2e-7 error of phi.
    let d = x
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let f = phi(v);
            (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max);
    assert!(d * n.sqrt() < 2.2, "KS statistic sqrt(n) D = {}", d * n.sqrt());
    // The tail beyond the base layer (3.654) and a far tail are sampled exactly:
    // binomial counts within five standard deviations.
    for cut in [2.0, 3.0, 3.654_152_885_361_009, 4.0, 4.5] {
        let p = 2.0 * (1.0 - phi(cut));
        let count = x.iter().filter(|v| v.abs() > cut).count() as f64;
        let sd = (n * p * (1.0 - p)).sqrt();
        assert!((count - n * p).abs() < 5.0 * sd + 1.0, "P(|x| > {cut}): {count} of {n}, expected {}", n * p);
    }
}

#[test]
fn draws_are_reproducible_and_symmetric() {
    let key = rng::key(22, Purpose::Parametric);
    let a: Vec<f64> = (0..100).map(|j| normal(&mut rng::stream(&key, j, 0))).collect();
    let b: Vec<f64> = (0..100).map(|j| normal(&mut rng::stream(&key, j, 0))).collect();
    assert_eq!(a, b);
    let x = draws();
    let positive = x.iter().filter(|v| **v > 0.0).count() as f64;
    let n = x.len() as f64;
    assert!((positive - n / 2.0).abs() < 5.0 * (n / 4.0).sqrt(), "{positive} positive of {n}");
}
