//! Wishart germs (docs/model.md section 5): the ensembles' parameters, and the
//! moments of Bartlett draws for both ensembles at sigma in {0.1, 0.3, 0.6}.
//!
//! Every moment is checked as the sample mean of a scalar statistic X over
//! `DRAWS` independent draws. By the central limit theorem that mean is
//! within 5 standard errors `5 sd(X) / sqrt(DRAWS)` of E[X] with probability
//! 1 - 6e-7; `sd(X)` is estimated from the same draws (finite here: every
//! moment of a Wishart matrix exists, and A⁻¹ has a variance because
//! p > n + 3 at every sigma tested). The seeds are fixed, so the outcome is
//! deterministic; a wrong degree of freedom or scale moves some mean by far
//! more than 5 standard errors (one unit of p moves E[A]_jj by s, about 38
//! standard errors at sigma = 0.6 and more at smaller sigma).
//!
//! Both ensembles have p = (n + 1) / sigma² and differ only in the scale s,
//! so each is checked on its own streams.

use nalgebra::Matrix4;
use rand::Rng;
use rmuq::rng::{self, Purpose};
use rmuq::wishart::{Ensemble, Germ};

const N: usize = 4;
const DRAWS: usize = 40_000;
const SIGMAS: [f64; 3] = [0.1, 0.3, 0.6];

/// Sample mean and its standard error.
fn mean_and_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Asserts that the sample mean of `xs` is within 5 standard errors of `want`.
fn assert_mean(xs: &[f64], want: f64, what: &str) {
    let (mean, se) = mean_and_se(xs);
    assert!(se > 0.0 || mean == want, "{what}: no spread");
    assert!(
        (mean - want).abs() <= 5.0 * se,
        "{what}: mean {mean} vs {want}, |diff| = {:e} > 5 se = {:e}",
        (mean - want).abs(),
        5.0 * se
    );
}

fn draws(ensemble: Ensemble, sigma: f64, stream: u64) -> Vec<Matrix4<f64>> {
    let germ = Germ::<N>::new(ensemble, sigma);
    let mut rng = rng::stream(&rng::key(2024, Purpose::RandomMatrix), stream, 0);
    (0..DRAWS).map(|_| germ.draw(&mut rng)).collect()
}

fn entry(samples: &[Matrix4<f64>], j: usize, k: usize) -> Vec<f64> {
    samples.iter().map(|a| a[(j, k)]).collect()
}

fn identity(j: usize, k: usize) -> f64 {
    if j == k { 1.0 } else { 0.0 }
}

#[test]
fn optimal_parameters_follow_the_dispersion() {
    let n1 = N as f64 + 1.0;
    for sigma in SIGMAS {
        let (p, s) = Ensemble::Optimal.parameters(N, sigma);
        let gamma = n1 * (1.0 / (sigma * sigma) - 1.0);
        assert!((p - (n1 + gamma)).abs() < 1e-12, "p = n + 1 + gamma");
        assert!((s - 1.0 / (gamma * p).sqrt()).abs() < 1e-15, "Sigma = I / sqrt(gamma p)");
        // The normalized dispersion of W_n(p, s I) is (n + 1) / p.
        assert!((n1 / p - sigma * sigma).abs() < 1e-12);
    }
    assert_eq!(Ensemble::Optimal.sigma_limit(N), 1.0);
}

#[test]
fn mean_matched_parameters_follow_the_dispersion() {
    let n1 = N as f64 + 1.0;
    for sigma in SIGMAS {
        let (p, s) = Ensemble::MeanMatched.parameters(N, sigma);
        assert!((p - n1 / (sigma * sigma)).abs() < 1e-12, "p = (n + 1) / sigma²");
        assert!((p * s - 1.0).abs() < 1e-15, "Sigma = I / p, so E[A] = I");
    }
    // Valid while p > n - 1, i.e. sigma < sqrt((n + 1) / (n - 1)).
    let limit = Ensemble::MeanMatched.sigma_limit(N);
    assert!((limit - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
    let (p, _) = Ensemble::MeanMatched.parameters(N, limit);
    assert!((p - (N as f64 - 1.0)).abs() < 1e-12);
}

#[test]
fn zero_dispersion_is_exactly_the_identity_and_draws_nothing() {
    for ensemble in Ensemble::ALL {
        let germ = Germ::<N>::new(ensemble, 0.0);
        assert!(germ.is_identity());
        let mut used = rng::stream(&rng::key(1, Purpose::RandomMatrix), 0, 0);
        let mut fresh = rng::stream(&rng::key(1, Purpose::RandomMatrix), 0, 0);
        for _ in 0..10 {
            assert_eq!(germ.draw(&mut used), Matrix4::identity());
        }
        assert_eq!(used.next_u64(), fresh.next_u64(), "the identity germ must not consume randomness");
    }
    assert_eq!(
        Germ::<N>::identity().draw(&mut rng::stream(&rng::key(0, Purpose::RandomMatrix), 0, 0)),
        Matrix4::identity()
    );
    assert!(!Germ::<N>::new(Ensemble::Optimal, 0.1).is_identity());
}

#[test]
fn draws_are_symmetric_positive_definite() {
    for (i, ensemble) in Ensemble::ALL.into_iter().enumerate() {
        for a in draws(ensemble, 0.6, 10 + i as u64).iter().take(1000) {
            assert!((a - a.transpose()).abs().max() < 1e-12);
            assert!(rmuq::factor::cholesky(a).is_some(), "{a}");
        }
    }
}

/// E[A] = p s I, E||A - E A||²_F / ||E A||²_F = sigma², E[A⁻¹] = I / (s (p - n - 1)).
fn check_moments(ensemble: Ensemble, streams: u64) {
    for (i, sigma) in SIGMAS.into_iter().enumerate() {
        let (p, s) = ensemble.parameters(N, sigma);
        let label = format!("{} sigma = {sigma}", ensemble.name());
        let samples = draws(ensemble, sigma, streams + i as u64);
        let mean = p * s;
        for j in 0..N {
            for k in 0..N {
                assert_mean(&entry(&samples, j, k), mean * identity(j, k), &format!("{label}: E[A]_{j}{k}"));
            }
        }
        let scale = mean * mean * N as f64;
        let spread: Vec<f64> =
            samples.iter().map(|a| (a - Matrix4::identity() * mean).norm_squared() / scale).collect();
        assert_mean(&spread, sigma * sigma, &format!("{label}: normalized dispersion"));
        // The inverse's mean exists for p > n + 1 (and its variance for p > n + 3).
        assert!(p > N as f64 + 3.0, "{label}: p = {p}");
        let inverses: Vec<Matrix4<f64>> = samples.iter().map(|a| a.try_inverse().expect("SPD")).collect();
        let inverse_mean = 1.0 / (s * (p - N as f64 - 1.0));
        for j in 0..N {
            for k in 0..N {
                let want = inverse_mean * identity(j, k);
                assert_mean(&entry(&inverses, j, k), want, &format!("{label}: E[A⁻¹]_{j}{k}"));
            }
        }
    }
}

#[test]
fn optimal_moments() {
    check_moments(Ensemble::Optimal, 0);
}

#[test]
fn mean_matched_moments() {
    check_moments(Ensemble::MeanMatched, 3);
}

#[test]
fn optimal_ensemble_balances_the_germ_and_its_inverse() {
    // Adhikari's choice: E[A] and E[A⁻¹] are the same multiple of I.
    for sigma in SIGMAS {
        let (p, s) = Ensemble::Optimal.parameters(N, sigma);
        let inverse_mean = 1.0 / (s * (p - N as f64 - 1.0));
        assert!((p * s - inverse_mean).abs() < 1e-12, "sigma = {sigma}: {} vs {inverse_mean}", p * s);
    }
}

#[test]
fn bartlett_handles_real_degrees_of_freedom_near_the_limit() {
    // Mean-matched sigma = 1.25 gives p = 3.2, just above n - 1 = 3: not an
    // integer, and A⁻¹ has no mean, but E[A] = I still holds.
    let sigma = 1.25;
    let (p, _) = Ensemble::MeanMatched.parameters(N, sigma);
    assert!(p > N as f64 - 1.0 && p.fract() != 0.0);
    let samples = draws(Ensemble::MeanMatched, sigma, 99);
    for j in 0..N {
        for k in 0..N {
            assert_mean(&entry(&samples, j, k), identity(j, k), &format!("E[A]_{j}{k} at p = {p}"));
        }
    }
    let spread: Vec<f64> = samples.iter().map(|a| (a - Matrix4::identity()).norm_squared() / N as f64).collect();
    assert_mean(&spread, sigma * sigma, "normalized dispersion at p = 3.2");
}

#[test]
fn a_dispersion_at_or_below_machine_epsilon_is_the_identity_and_above_it_is_finite() {
    use rmuq::wishart::NEGLIGIBLE_SIGMA;
    for ensemble in Ensemble::ALL {
        for sigma in [1e-300, 1e-200, 1e-77, 1e-20, NEGLIGIBLE_SIGMA] {
            assert!(Germ::<N>::new(ensemble, sigma).is_identity(), "{ensemble:?} at {sigma:e}");
        }
        // Above the boundary the parameters are finite and the draws close to I.
        let sigma = 2.0 * NEGLIGIBLE_SIGMA;
        let (p, s) = ensemble.parameters(N, sigma);
        assert!(p.is_finite() && s.is_finite() && s > 0.0, "{ensemble:?}: p = {p}, s = {s}");
        let germ = Germ::<N>::new(ensemble, sigma);
        let mut rng = rng::stream(&rng::key(3, Purpose::RandomMatrix), 0, 0);
        for _ in 0..100 {
            let a = germ.draw(&mut rng);
            assert!((a - Matrix4::identity()).amax() < 1e-12, "{ensemble:?}: {a}");
        }
    }
}
