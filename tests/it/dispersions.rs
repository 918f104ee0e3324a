//! The random-matrix model's dispersions in a run: the calibrated values,
//! the tables, the ensembles' mean, and dispersions too small to matter.

use nalgebra::{Matrix4, Vector4};
use rand_distr::{Distribution, StandardNormal};
use rmuq::Series;
use rmuq::mechanism::{Dynamics, Mechanism, PLANAR_METRICS as METRICS, Prrr3};
use rmuq::rng::{self, Purpose};

use super::engine::{plan, run};

#[test]
fn calibrated_dispersions_stay_within_sigma_max_and_clamps_are_counted() {
    let text = |sigma_max: f64| {
        format!(
            "samples = 5\nseed = 21\n[task]\nt_end = 1.0\n[uncertainty]\nmodel = \"random_matrix\"\n\
             [uncertainty.calibration]\nsamples = 40\nsigma_max = {sigma_max}\n"
        )
    };
    for sigma_max in [0.9, 0.2, 0.01] {
        let out = run(&plan(&text(sigma_max)));
        let sigmas = out.sigmas();
        assert_eq!(sigmas.len(), 201);
        let mut clamps = 0;
        for s in &sigmas {
            let values = [s.sigma_m, s.sigma_c, s.sigma_e];
            assert!(values.iter().all(|x| (0.0..=sigma_max).contains(x)), "{s:?} outside [0, {sigma_max}]");
            // A raw estimate never lands exactly on sigma_max: the clamped ones are those equal to it.
            assert_eq!(s.clamped as usize, values.iter().filter(|x| **x == sigma_max).count(), "{s:?}");
            clamps += u64::from(s.clamped);
        }
        assert_eq!(out.summary.clamped, clamps);
        // At rest C~ = 0: its mean is zero and its dispersion is defined as 0.
        assert_eq!(sigmas[0].sigma_c, 0.0);
        if sigma_max == 0.01 {
            // The parameter STDs spread M~ and E~ by a few per cent: every step clamps both.
            assert!(sigmas.iter().all(|s| s.sigma_m == 0.01 && s.sigma_e == 0.01), "{:?}", sigmas[100]);
            assert!(clamps >= 2 * 201, "{clamps} clamps");
        }
        if sigma_max == 0.9 {
            assert!(sigmas.iter().all(|s| s.sigma_m > 0.0 && s.sigma_m < 0.2 && s.sigma_e > 0.0 && s.sigma_e < 0.2));
        }
    }
}

#[test]
fn dispersion_is_normalized_by_the_mean_and_zero_for_a_zero_mean() {
    use rmuq::engine::dispersion;
    let i = Matrix4::<f64>::identity();
    // Mean 2I; squared deviations ||I||² = 4 each; ||2I||² = 16: sigma² = 1/4.
    let pair = [i, i * 3.0];
    assert!((dispersion(pair.iter()) - 0.5).abs() < 1e-15);
    assert_eq!(dispersion([i, i, i].iter()), 0.0);
    assert_eq!(dispersion([i, -i].iter()), 0.0, "a zero mean gives 0, not NaN");
    assert_eq!(dispersion(std::iter::empty::<&Matrix4<f64>>()), 0.0);
}

/// Normalized dispersion of matrices about their sample mean (docs/model.md section 5).
fn dispersion(matrices: &[Matrix4<f64>]) -> (f64, f64) {
    let n = matrices.len() as f64;
    let mean = matrices.iter().fold(Matrix4::zeros(), |a, m| a + m) / n;
    let xs: Vec<f64> = matrices.iter().map(|m| (m - mean).norm_squared() / mean.norm_squared()).collect();
    let mean_x = xs.iter().sum::<f64>() / n;
    let sd_x = (xs.iter().map(|x| (x - mean_x).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (mean_x, sd_x)
}

#[test]
fn calibration_estimates_the_parametric_dispersion() {
    // An independent estimate at z0 (step 0, at rest): 20000 truncated
    // Gaussian draws of the 20 parameters with the paper's STDs.
    let nominal = Prrr3::new().nominal_values();
    let stds = Prrr3::new().std_values();
    let z0 = Vector4::new(0.3, 0.3, 0.0, 0.05);
    let mut rng = rng::stream(&rng::key(99, Purpose::Parametric), 0, 0);
    let (mut m, mut e) = (Vec::new(), Vec::new());
    while m.len() < 20_000 {
        let values: Vec<f64> = nominal
            .iter()
            .zip(&stds)
            .map(|(x, s)| {
                let normal: f64 = StandardNormal.sample(&mut rng);
                x + s * normal
            })
            .collect();
        if let Some(r) = Prrr3::new().reduced(&Prrr3::new().params(&values), &z0, &Vector4::zeros()) {
            m.push(r.m);
            e.push(r.e);
        }
    }
    let draws = 4000;
    let out = run(&plan(&format!(
        "samples = 1\n[task]\nt_end = 0.005\n[uncertainty]\nmodel = \"random_matrix\"\n\
         [uncertainty.calibration]\nsamples = {draws}\n"
    )));
    let got = out.sigmas()[0];
    for (what, mine, engine) in [("M~", dispersion(&m), got.sigma_m), ("E~", dispersion(&e), got.sigma_e)] {
        // sigma² is a mean of X = ||A - mean||² / ||mean||²: the engine's
        // estimate over `draws` draws has standard error sd(X)/sqrt(draws),
        // ours over 20000 draws; 5 of the combined errors. (Centering on
        // the sample mean biases by a factor 1 - 1/draws, far below that.)
        let (x, sd) = mine;
        let tol = 5.0 * sd * (1.0 / draws as f64 + 1.0 / 20_000.0).sqrt();
        assert!((engine * engine - x).abs() < tol, "{what}: sigma² {} vs {x} (tol {tol})", engine * engine);
        assert!(x > 5.0 * tol, "{what}: the test resolves the dispersion to 20 % ({x} vs {tol})");
    }
}

#[test]
fn random_matrix_plants_have_the_ensembles_mean() {
    // One step from rest towards a step reference: z_1 - z_0 = dt² M⁻¹ E tau,
    // linear in the perturbed E = (P L) A_E U and in M⁻¹ = L⁻ᵀ A_M⁻¹ L⁻¹. So
    // the mean displacement is the nominal one times E[A] (germ on E) or
    // E[A⁻¹] (germ on M): 1/sqrt(1 - sigma²) for both in the optimal
    // ensemble; 1 and p / (p - n - 1) in the mean-matched one.
    let sigma: f64 = 0.5;
    let optimal = 1.0 / (1.0 - sigma * sigma).sqrt();
    let p = 5.0 / (sigma * sigma);
    let samples = 4000;
    for (ensemble, germ, factor) in [
        ("optimal", "sigma_m", optimal),
        ("optimal", "sigma_e", optimal),
        ("mean_matched", "sigma_m", p / (p - 5.0)),
        ("mean_matched", "sigma_e", 1.0),
    ] {
        let text = format!(
            "samples = {samples}\nseed = 31\n[task]\nt_end = 0.005\ntrajectory = \"step\"\n[uncertainty]\n\
             model = \"random_matrix\"\n[uncertainty.random_matrix]\nensemble = \"{ensemble}\"\n\
             sigma_m = 0\nsigma_c = 0\nsigma_e = 0\n{germ} = {sigma}\n"
        )
        .replace(&format!("{germ} = 0\n"), "");
        let out = run(&plan(&text));
        let start = out.series(Series::Nominal)[0].stats.clone().expect("running").metrics;
        let nominal = out.series(Series::Nominal)[1].stats.clone().expect("running").metrics;
        let step = out.series(Series::RandomMatrix)[1];
        assert_eq!(step.n, samples);
        let perturbed = step.stats.clone().expect("running").metrics;
        // x_E, y_E, phi_E, delta: the sample mean is within 5 standard errors.
        for m in 2..6 {
            let want = factor * (nominal[m].mean - start[m].mean);
            let got = perturbed[m].mean - start[m].mean;
            let se = perturbed[m].std / (samples as f64).sqrt();
            let what = format!("{ensemble} {germ}: {}", METRICS[m]);
            assert!((got - want).abs() < 5.0 * se, "{what}: mean step {got:e}, want {want:e} (se {se:e})");
            // x_E and y_E carry the reference step; phi_E and delta move only by coupling.
            if factor != 1.0 && m < 4 {
                assert!((factor - 1.0) * (want / factor).abs() > 5.0 * se, "{what}: the test resolves the factor");
            }
        }
    }
}

#[test]
fn table_schedules_interpolate_and_hold() {
    let out = run(&plan(
        "samples = 3\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"random_matrix\"\n\
         [uncertainty.random_matrix]\nsigma_m = [[0.1, 0.1], [0.3, 0.3]]\nsigma_c = 0.25\nsigma_e = [[0.2, 0.05]]\n",
    ));
    assert!(!out.schedule_csv().is_empty(), "the dispersions are reported even when not calibrated");
    for (s, sigma) in out.steps().zip(out.sigmas()) {
        let want = if s.t <= 0.1 {
            0.1
        } else if s.t >= 0.3 {
            0.3
        } else {
            0.1 + (s.t - 0.1)
        };
        assert!((sigma.sigma_m - want).abs() < 1e-12, "t = {}: {} vs {want}", s.t, sigma.sigma_m);
        assert_eq!((sigma.sigma_c, sigma.sigma_e, sigma.clamped), (0.25, 0.05, 0));
    }
    assert_eq!(out.summary.clamped, 0);
}

/// A dispersion below machine epsilon is a zero dispersion (src/wishart.rs):
/// before, `sigma = 1e-200` made every germ NaN and lost every sample. The
/// constant, the table and the calibrated (clamped to `sigma_max`) paths all
/// give the statistics of `sigma = 0`, bit for bit, with no sample lost.
#[test]
fn negligible_dispersions_are_zero_for_constants_tables_and_calibrated_values() {
    let task = "samples = 6\nseed = 4\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"random_matrix\"\n";
    let zero = run(&plan(&format!("{task}[uncertainty.random_matrix]\nsigma_m = 0\nsigma_c = 0\nsigma_e = 0\n")));
    let reference = zero.series(Series::RandomMatrix);
    let tiny = [
        "[uncertainty.random_matrix]\nsigma_m = 1e-200\nsigma_c = 1e-300\nsigma_e = 2e-16\n".to_string(),
        "[uncertainty.random_matrix]\nsigma_m = [[0, 1e-200], [1, 1e-100]]\nsigma_c = 0\nsigma_e = [[0, 1e-80]]\n"
            .to_string(),
        "[uncertainty.calibration]\nsamples = 10\nsigma_max = 1e-200\n".to_string(),
    ];
    for extra in tiny {
        let out = run(&plan(&format!("{task}{extra}")));
        for (got, want) in out.series(Series::RandomMatrix).iter().zip(&reference) {
            assert_eq!(got.lost, 0, "{extra}: no sample lost");
            let (g, w) = (got.stats.as_ref().expect("running"), want.stats.as_ref().expect("running"));
            for m in 0..METRICS.len() {
                assert_eq!(g.metrics[m].mean.to_bits(), w.metrics[m].mean.to_bits(), "{extra}");
                assert_eq!(g.metrics[m].max.to_bits(), w.metrics[m].max.to_bits(), "{extra}");
            }
        }
    }
    // Just above the boundary a germ is sampled, and finite.
    let out = run(&plan(&format!("{task}[uncertainty.random_matrix]\nsigma_m = 1e-15\nsigma_c = 0\nsigma_e = 0\n")));
    assert!(out.series(Series::RandomMatrix).iter().all(|s| s.lost == 0));
}
