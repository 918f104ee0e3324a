//! The gravity germ of URDF robots (docs/model.md, "Gravity uncertainty"):
//! `G = diag(a_1 .. a_N)`, `a_i ~ chi2(p) / p`, `p = 2 / sigma^2`.
//!
//! As in tests/wishart.rs, every moment is the sample mean of a scalar
//! statistic over `DRAWS` independent draws, checked to within 5 standard
//! errors estimated from the same draws (probability 1 - 6e-7 under the
//! central limit theorem; every moment of a gamma variable exists). The
//! checks are sharp enough to catch a wrong parameter: the standard error
//! of the mean of (a - 1)^2 is about 0.7 % of sigma^2 (its sd is close to
//! sqrt(2) sigma^2, over sqrt(40,000) draws), while one degree of freedom
//! too few or too many at sigma = 0.3 (p = 22.2) moves Var[a] = 2/p by
//! 4.5 %; and a wrong scale moves E[a] itself.

use rand::Rng;
use rmuq::lanes::LANES;
use rmuq::rng::{self, Purpose};
use rmuq::wishart::GravityGerm;

const N: usize = 7;
const DRAWS: usize = 40_000;
const SIGMAS: [f64; 3] = [0.05, 0.3, 0.8];

fn mean_and_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

fn assert_mean(xs: &[f64], want: f64, what: &str) {
    let (mean, se) = mean_and_se(xs);
    assert!(se > 0.0, "{what}: no spread");
    assert!(
        (mean - want).abs() <= 5.0 * se,
        "{what}: mean {mean} vs {want}, |diff| {:e} > 5 se {:e}",
        (mean - want).abs(),
        5.0 * se
    );
}

fn draws(sigma: f64, stream: u64) -> Vec<[f64; N]> {
    let germ = GravityGerm::new(sigma);
    let mut rng = rng::stream(&rng::key(77, Purpose::RandomMatrix), stream, 0);
    (0..DRAWS).map(|_| germ.draw::<N, _>(&mut rng)).collect()
}

#[test]
fn the_germ_has_mean_one_and_the_study_dispersion() {
    for (i, sigma) in SIGMAS.into_iter().enumerate() {
        let samples = draws(sigma, i as u64);
        for j in 0..N {
            let a: Vec<f64> = samples.iter().map(|d| d[j]).collect();
            assert!(a.iter().all(|&x| x > 0.0 && x.is_finite()), "sigma {sigma}: every factor is positive");
            assert_mean(&a, 1.0, &format!("sigma {sigma}: E[a_{j}]"));
            let squares: Vec<f64> = a.iter().map(|x| (x - 1.0) * (x - 1.0)).collect();
            assert_mean(&squares, sigma * sigma, &format!("sigma {sigma}: Var[a_{j}]"));
        }
        // The normalized dispersion E|G - I|_F^2 / |I|_F^2, as calibration measures it.
        let dispersion: Vec<f64> =
            samples.iter().map(|d| d.iter().map(|x| (x - 1.0) * (x - 1.0)).sum::<f64>() / N as f64).collect();
        assert_mean(&dispersion, sigma * sigma, &format!("sigma {sigma}: dispersion"));
        // Independent factors: the covariance of two joints' factors is zero.
        let products: Vec<f64> = samples.iter().map(|d| (d[0] - 1.0) * (d[N - 1] - 1.0)).collect();
        assert_mean(&products, 0.0, &format!("sigma {sigma}: Cov[a_0, a_{}]", N - 1));
    }
}

#[test]
fn zero_dispersion_is_exactly_one_and_draws_nothing() {
    let germ = GravityGerm::new(0.0);
    assert!(germ.is_identity());
    let mut used = rng::stream(&rng::key(5, Purpose::RandomMatrix), 0, 0);
    let mut fresh = rng::stream(&rng::key(5, Purpose::RandomMatrix), 0, 0);
    assert_eq!(germ.draw::<N, _>(&mut used), [1.0; N]);
    assert_eq!(used.next_u64(), fresh.next_u64(), "no draw was taken");
    assert!(GravityGerm::new(f64::EPSILON).is_identity(), "machine epsilon counts as zero, as for the Wishart germs");
    assert!(!GravityGerm::new(1e-6).is_identity());
}

#[test]
fn a_batch_draws_what_each_lane_draws_alone() {
    let key = rng::key(9, Purpose::RandomMatrix);
    let index: [u64; LANES] = std::array::from_fn(|l| 3 + l as u64);
    for sigma in SIGMAS {
        let germ = GravityGerm::new(sigma);
        let mut streams = rng::streams(&key, index, 4);
        let lanes = germ.draw_lanes::<N>(&mut streams);
        for (l, &j) in index.iter().enumerate() {
            let alone = germ.draw::<N, _>(&mut rng::stream(&key, j, 4));
            let batch: [f64; N] = std::array::from_fn(|i| lanes[i].0[l]);
            assert_eq!(batch.map(f64::to_bits), alone.map(f64::to_bits), "sigma {sigma}, lane {l}");
        }
    }
}
