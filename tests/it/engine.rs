//! The engine end to end (`rmuq::validate` then `rmuq::run`) on small
//! studies: the models agree where they must, the output is deterministic,
//! the paper's nominal response, the dispersion schedules, lost samples and
//! cancellation.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{Matrix4, Vector4};
use rand_distr::{Distribution, StandardNormal};
use rmuq::mechanism::{Dynamics, Mechanism, PLANAR_METRICS as METRICS, Prrr3, TORQUE_METRICS};
use rmuq::report::{STATS_HEADER, write_schedule, write_stats, write_traces};
use rmuq::rng::{self, Purpose};
use rmuq::stats::{SeriesStep, SigmaStep, StepStats, Summary, TracePoint};
use rmuq::{Limits, Plan, RunError, RunOptions, RunSummary, Series, Study, Window};

fn plan(text: &str) -> Plan {
    let study = Study::from_toml(text).unwrap_or_else(|e| panic!("parses: {e}\n{text}"));
    rmuq::validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("valid: {e}\n{text}"))
}

/// Index of `e_x` among the built-ins' metrics.
const E_X: usize = 0;

struct Outcome {
    summary: RunSummary,
    windows: Vec<Window>,
    /// The plan's metric names.
    metrics: Vec<String>,
}

impl Outcome {
    fn steps(&self) -> impl Iterator<Item = &StepStats> {
        self.windows.iter().flat_map(|w| &w.steps)
    }

    fn series(&self, series: Series) -> Vec<&SeriesStep> {
        self.steps().map(|s| s.series.iter().find(|x| x.series == series).expect("series runs")).collect()
    }

    fn sigmas(&self) -> Vec<SigmaStep> {
        self.steps().map(|s| s.sigma.expect("the random-matrix series runs")).collect()
    }

    /// Traced sample `j` of `series`, step by step.
    fn trace(&self, series: Series, j: u64) -> Vec<Option<Vec<f64>>> {
        let points: Vec<&TracePoint> =
            self.windows.iter().flat_map(|w| &w.traces).filter(|p| p.series == series && p.sample == j).collect();
        for (k, p) in points.iter().enumerate() {
            assert_eq!(p.step, k as u64, "trace points come in step order");
        }
        points.iter().map(|p| p.values.clone()).collect()
    }

    fn stats_csv(&self) -> Vec<u8> {
        let mut out = format!("{STATS_HEADER}\n").into_bytes();
        for w in &self.windows {
            write_stats(&mut out, &self.metrics, w).expect("writes to a Vec");
        }
        out
    }

    fn schedule_csv(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for w in &self.windows {
            write_schedule(&mut out, w).expect("writes to a Vec");
        }
        out
    }
}

fn run_traced(plan: &Plan, threads: usize, trace: usize) -> Outcome {
    let pool = rmuq::thread_pool(threads);
    let mut windows = Vec::new();
    let summary =
        rmuq::run(plan, &pool, &AtomicBool::new(false), &RunOptions { trace, ..Default::default() }, &mut |w| {
            windows.push(w)
        })
        .expect("not cancelled");
    Outcome { summary, windows, metrics: plan.metrics.clone() }
}

fn run(plan: &Plan) -> Outcome {
    run_traced(plan, 2, 0)
}

/// Every parameter of the 3-(P)RRR with a zero standard deviation.
fn zero_stds() -> String {
    let mut text = String::from("[uncertainty.parametric.std]\n");
    for def in Prrr3::new().table() {
        text += &format!("{} = 0\n", def.name);
    }
    text
}

fn bits(values: &[Option<Vec<f64>>]) -> Vec<Option<Vec<u64>>> {
    values.iter().map(|v| v.as_ref().map(|v| v.iter().map(|x| x.to_bits()).collect())).collect()
}

#[test]
fn zero_dispersion_zero_std_and_nominal_give_the_same_trajectory_bit_for_bit() {
    let task = "samples = 20\nseed = 3\n[task]\nt_end = 2.0\n";
    let nominal = run_traced(&plan(&format!("{task}[uncertainty]\nmodel = \"nominal\"\n")), 2, 1);
    let reference = bits(&nominal.trace(Series::Nominal, 0));
    assert_eq!(reference.len(), 401);
    assert!(reference.iter().all(Option::is_some), "the nominal sample runs to the end");
    for resample in ["every_step", "once_per_sample"] {
        let text = format!(
            "{task}[uncertainty]\nmodel = \"compare\"\n[uncertainty.parametric]\nresample = \"{resample}\"\n\
             [uncertainty.random_matrix]\nsigma_m = 0\nsigma_c = 0\nsigma_e = 0\n{}",
            zero_stds()
        );
        let compare = run_traced(&plan(&text), 2, 20);
        assert_eq!(bits(&compare.trace(Series::Nominal, 0)), reference, "nominal series of the compare study");
        for series in [Series::Parametric, Series::RandomMatrix] {
            for j in 0..20 {
                assert_eq!(bits(&compare.trace(series, j)), reference, "{resample}: {series:?} sample {j}");
            }
            // The statistics agree too: every sample sits on the nominal value.
            for (s, n) in compare.series(series).iter().zip(nominal.series(Series::Nominal)) {
                let (got, want) = (s.stats.as_ref().expect("running"), n.stats.as_ref().expect("running"));
                assert_eq!((s.n, s.lost, s.redraws), (20, 0, 0));
                for m in 0..METRICS.len() {
                    assert_eq!(got.metrics[m].min.to_bits(), want.metrics[m].mean.to_bits());
                    assert_eq!(got.metrics[m].max.to_bits(), want.metrics[m].mean.to_bits());
                    assert_eq!(got.metrics[m].p50.to_bits(), want.metrics[m].mean.to_bits());
                }
            }
        }
    }
}

#[test]
fn stats_are_byte_identical_on_one_two_and_three_threads() {
    // 130 samples make several of the engine's fixed-size blocks, so the
    // pools really split the work; windows of 37 steps do not divide 201.
    let text = "samples = 130\nseed = 5\nwindow_steps = 37\n[task]\nt_end = 1.0\n[uncertainty]\nmodel = \"compare\"\n\
                [uncertainty.calibration]\nsamples = 30\n";
    let plan = plan(text);
    let one = run_traced(&plan, 1, 3);
    assert!(one.summary.series.iter().all(|s| s.lost == 0));
    for threads in [2, 3] {
        let other = run_traced(&plan, threads, 3);
        assert!(one.stats_csv() == other.stats_csv(), "stats.csv differs on {threads} threads");
        assert!(one.schedule_csv() == other.schedule_csv(), "schedule.csv differs on {threads} threads");
        assert_eq!(one.windows, other.windows, "windows differ on {threads} threads");
        let mut traces = (Vec::new(), Vec::new());
        for w in &one.windows {
            write_traces(&mut traces.0, METRICS.len(), &w.traces).expect("writes to a Vec");
        }
        for w in &other.windows {
            write_traces(&mut traces.1, METRICS.len(), &w.traces).expect("writes to a Vec");
        }
        assert!(traces.0 == traces.1, "paths differ on {threads} threads");
        let (a, b) = (&one.summary, &other.summary);
        assert_eq!((&a.series, a.clamped, a.sample_steps), (&b.series, b.clamped, b.sample_steps));
    }
}

#[test]
fn window_size_never_changes_a_number() {
    let text = |w: u64| {
        format!(
            "samples = 70\nseed = 8\nwindow_steps = {w}\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"compare\"\n\
             [uncertainty.calibration]\nsamples = 20\n"
        )
    };
    let (a, b) = (run(&plan(&text(7))), run(&plan(&text(500))));
    assert_eq!(a.windows.len(), 15, "101 steps in windows of 7");
    assert_eq!(b.windows.len(), 1);
    assert!(a.stats_csv() == b.stats_csv());
    assert!(a.schedule_csv() == b.schedule_csv());
}

#[test]
fn the_first_samples_of_a_larger_study_follow_the_same_paths() {
    for resample in ["every_step", "once_per_sample"] {
        let text = |samples: u64| {
            format!(
                "samples = {samples}\nseed = 13\n[task]\nt_end = 1.5\n[uncertainty]\nmodel = \"compare\"\n\
                 [uncertainty.parametric]\nresample = \"{resample}\"\n[uncertainty.calibration]\nsamples = 25\n"
            )
        };
        let small = run_traced(&plan(&text(20)), 2, 20);
        let large = run_traced(&plan(&text(150)), 3, 20);
        for series in [Series::Parametric, Series::RandomMatrix] {
            for j in 0..20 {
                let path = bits(&small.trace(series, j));
                assert!(path.iter().all(Option::is_some), "{series:?} sample {j} runs to the end");
                assert_eq!(path, bits(&large.trace(series, j)), "{resample}: {series:?} sample {j}");
            }
        }
        // The calibration does not depend on the number of samples either.
        assert!(small.schedule_csv() == large.schedule_csv());
        // Another seed gives other paths.
        let reseeded = run_traced(&plan(&text(20).replace("seed = 13", "seed = 14")), 2, 2);
        assert_ne!(bits(&small.trace(Series::Parametric, 0)), bits(&reseeded.trace(Series::Parametric, 0)));
        assert_ne!(bits(&small.trace(Series::RandomMatrix, 0)), bits(&reseeded.trace(Series::RandomMatrix, 0)));
        // Different samples do differ: the paths are random.
        assert_ne!(bits(&small.trace(Series::Parametric, 0)), bits(&small.trace(Series::Parametric, 1)));
        assert_ne!(bits(&small.trace(Series::RandomMatrix, 0)), bits(&small.trace(Series::RandomMatrix, 1)));
    }
}

#[test]
fn a_series_does_not_depend_on_the_series_beside_it() {
    let head = "samples = 30\nseed = 17\n[task]\nt_end = 0.5\n[uncertainty.calibration]\nsamples = 20\n[uncertainty]\n";
    let compare = run_traced(&plan(&format!("{head}model = \"compare\"\n")), 2, 30);
    let alone = [
        (Series::Parametric, run_traced(&plan(&format!("{head}model = \"parametric\"\n")), 2, 30)),
        (Series::RandomMatrix, run_traced(&plan(&format!("{head}model = \"random_matrix\"\n")), 2, 30)),
    ];
    for (series, out) in &alone {
        assert_eq!(compare.series(*series), out.series(*series), "{series:?} statistics");
        for j in 0..30 {
            assert_eq!(bits(&compare.trace(*series, j)), bits(&out.trace(*series, j)), "{series:?} sample {j}");
        }
    }
    assert!(compare.schedule_csv() == alone[1].1.schedule_csv());
}

#[test]
fn the_papers_nominal_response() {
    let out = run(&plan(include_str!("../../examples/nominal.toml")));
    let nominal = out.series(Series::Nominal);
    let steps: Vec<&StepStats> = out.steps().collect();
    assert_eq!(steps.len(), 1201, "k = 0 ..= 1200");
    for (k, s) in steps.iter().enumerate() {
        assert_eq!(s.step, k as u64);
        assert_eq!(s.t, k as f64 * 0.005);
        assert!(s.sigma.is_none(), "no random-matrix series");
    }
    let e_x: Vec<f64> = nominal.iter().map(|s| s.stats.as_ref().expect("running").metrics[E_X].mean).collect();
    // |(0.3, 0.3) - (0.4, 0.4)| = 0.1 sqrt(2) = 0.1414...
    assert!((e_x[0] - 0.02f64.sqrt()).abs() < 1e-15, "e_x(0) = {}", e_x[0]);
    assert!((e_x[0] - 0.1414).abs() < 1e-4);
    assert!((steps[1200].t - 6.0).abs() < 1e-12);
    assert!(e_x[1200] < 1e-3, "e_x(6 s) = {}", e_x[1200]);
    // The quintic takes 3 s: half way the platform is near half way.
    assert!((e_x[300] - 0.5 * e_x[0]).abs() < 0.02, "e_x(1.5 s) = {}", e_x[300]);
    for s in &nominal {
        let st = s.stats.as_ref().expect("running");
        assert_eq!((s.n, s.lost, s.redraws), (1, 0, 0));
        assert_eq!(st.metrics[E_X].std, 0.0, "one sample");
        assert!(st.cond_mean >= 1.0 && st.cond_mean == st.cond_max);
        assert!(st.metrics.iter().all(|m| m.min == m.max && m.mean == m.min));
    }
    // summary.json's numbers are those of the windows.
    let summary = &out.summary.series[0];
    assert_eq!(summary.series, Series::Nominal);
    assert_eq!(summary.final_e_x_mean, Some(e_x[1200]));
    assert_eq!(summary.final_e_x_std, Some(0.0));
    let integral: f64 = e_x.windows(2).map(|w| 0.5 * 0.005 * (w[0] + w[1])).sum();
    let mean_integral = summary.e_x_mean_integral.expect("no sample lost");
    assert!((mean_integral - integral).abs() < 1e-12, "{mean_integral} vs {integral}");
    assert_eq!(summary.e_x_std_integral, Some(0.0), "one sample: no spread to integrate");
    assert_eq!(out.summary.steps, 1200);
    assert_eq!(out.summary.sample_steps, 1201);
}

#[test]
fn the_nominal_series_is_the_closed_loop_of_the_model() {
    // docs/model.md section 4, step by step: PD on the nominal E~ at the observed
    // state, M~ zdd = E~ tau - C~ zd, semi-implicit Euler, matrices of step k
    // held over the step.
    let plan = plan("[task]\nt_end = 6.0");
    let out = run_traced(&plan, 1, 1);
    let path = out.trace(Series::Nominal, 0);
    let p = Prrr3::new().params(&plan.nominal);
    let (z0, z_end) = (Vector4::from_column_slice(&plan.task.z0), Vector4::from_column_slice(&plan.task.z_end));
    let (kp, kd) = (Vector4::from_column_slice(&plan.task.kp), Vector4::from_column_slice(&plan.task.kd));
    let (mut z, mut zd) = (z0, Vector4::zeros());
    for (k, recorded) in path.iter().enumerate() {
        let v = recorded.as_ref().expect("the nominal sample runs to the end");
        let r = Prrr3::new().reduced(&p, &z, &zd).expect("closes");
        let (z_ref, zd_ref) = rmuq::control::reference(&plan.task, &z0, &z_end, k as f64 * plan.task.dt);
        let demand = kd.component_mul(&(zd_ref - zd)) + kp.component_mul(&(z_ref - z));
        let tau = r.e.try_inverse().expect("E~ is regular") * demand;
        // The platform's errors to the final pose, its pose, its errors to
        // the reference and to itself, and the commanded torques.
        let want = [
            (z[0] - 0.4).hypot(z[1] - 0.4),
            z[2].abs(),
            z[0],
            z[1],
            z[2],
            z[3],
            (z[0] - z_ref[0]).hypot(z[1] - z_ref[1]),
            (z[2] - z_ref[2]).abs(),
            0.0,
            0.0,
            tau.norm(),
            tau.amax(),
        ];
        assert_eq!(plan.metrics.len(), want.len());
        for m in 0..want.len() {
            let tolerance = 1e-12 * (1.0 + want[m].abs());
            assert!((v[m] - want[m]).abs() < tolerance, "step {k} {}: {} vs {}", plan.metrics[m], v[m], want[m]);
        }
        let zdd = r.m.cholesky().expect("M~ is SPD").solve(&(r.e * tau - r.c * zd));
        zd += zdd * plan.task.dt;
        z += zd * plan.task.dt;
    }
}

#[test]
fn the_arm_reaches_its_target_under_both_models() {
    let out = run(&plan(
        "samples = 20\nseed = 4\n[mechanism]\nkind = \"arm2r\"\n[uncertainty]\nmodel = \"compare\"\n\
         [uncertainty.calibration]\nsamples = 20\n",
    ));
    for series in Series::ALL {
        let last = out.series(series).last().copied().expect("steps");
        assert_eq!(last.lost, 0, "{series:?}");
        let e_x = last.stats.as_ref().expect("running").metrics[E_X];
        assert!(e_x.max < 1e-2, "{series:?}: final e_x up to {}", e_x.max);
    }
}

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

/// n + lost is the sample count, lost never falls, and stats.csv carries no NaN.
fn assert_lost_accounting(out: &Outcome, series: Series, samples: u64) {
    let steps = out.series(series);
    let mut lost = 0;
    for s in &steps {
        assert_eq!(s.n + s.lost, samples);
        assert!(s.lost >= lost, "lost samples do not come back");
        lost = s.lost;
        assert_eq!(s.stats.is_none(), s.n == 0);
    }
    let csv = String::from_utf8(out.stats_csv()).expect("UTF-8");
    assert!(!csv.to_lowercase().contains("nan") && !csv.contains("inf"), "stats.csv has non-finite numbers");
    let summary = out.summary.series.iter().find(|s| s.series == series).expect("series");
    assert_eq!(summary.lost, lost);
    assert_eq!(summary.final_e_x_mean.is_none(), steps.last().expect("steps").n == 0);
}

#[test]
fn samples_that_cannot_close_are_lost_without_nan_or_panic() {
    // The slider origin drawn with a 0.5 m STD and no redraws: limb 1 often
    // cannot close, and such a sample is stopped at that step. About one
    // draw in six fails at the start and one in six at each later step, so
    // some of the 40 samples fail at once, some run, and the chance that any
    // is still running at step 100 is below 10^-6.
    let samples = 40;
    let text = format!(
        "samples = {samples}\nseed = 1\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"parametric\"\n\
         [uncertainty.parametric]\nmax_redraws = 0\n[uncertainty.parametric.std]\ngp = 0.5\n"
    );
    let out = run_traced(&plan(&text), 2, samples as usize);
    assert_lost_accounting(&out, Series::Parametric, samples);
    let steps = out.series(Series::Parametric);
    assert!(steps[0].lost > 0 && steps[0].n > 0, "some samples fail at once, some run: {:?}", steps[0].lost);
    assert_eq!(steps.last().expect("steps").n, 0, "sooner or later every sample fails");
    assert_eq!(out.summary.series[1].redraws, 0, "no redraws allowed");
    // A lost sample's trace ends, and the CSV rows keep n with empty fields.
    for j in 0..samples {
        let path = out.trace(Series::Parametric, j);
        let first_lost = path.iter().position(Option::is_none).expect("every sample is lost");
        assert!(path[first_lost..].iter().all(Option::is_none), "sample {j} comes back");
    }
    let csv = String::from_utf8(out.stats_csv()).expect("UTF-8");
    assert!(csv.lines().any(|l| l.starts_with("parametric,100,0.5,e_x,,,,,,,,0")), "{}", &csv[csv.len() - 300..]);
    // The statistics are those of the samples still running, in sample order.
    let paths: Vec<Vec<Option<Vec<f64>>>> = (0..samples).map(|j| out.trace(Series::Parametric, j)).collect();
    for (k, step) in steps.iter().enumerate() {
        for m in 0..METRICS.len() {
            let mut running: Vec<f64> = paths.iter().filter_map(|p| p[k].as_ref().map(|v| v[m])).collect();
            assert_eq!(running.len() as u64, step.n);
            assert_eq!(Summary::of(&mut running), step.stats.as_ref().map(|s| s.metrics[m]), "step {k} {}", METRICS[m]);
        }
    }
}

#[test]
fn truncated_redraws_are_counted() {
    let samples = 30;
    let text = format!(
        "samples = {samples}\nseed = 2\n[task]\nt_end = 0.2\n[uncertainty]\nmodel = \"parametric\"\n\
         [uncertainty.parametric]\nmax_redraws = 1000\n[uncertainty.parametric.std]\ngp = 0.2\n"
    );
    let out = run(&plan(&text));
    assert_lost_accounting(&out, Series::Parametric, samples);
    let per_step: u64 = out.series(Series::Parametric).iter().map(|s| s.redraws).sum();
    assert!(per_step > 0, "redraws happen");
    assert_eq!(out.summary.series[1].redraws, per_step);
    assert_eq!(out.summary.series[1].lost, 0, "redraws keep every sample");
}

#[test]
fn random_matrix_samples_driven_out_of_reach_are_lost_without_nan_or_panic() {
    // sigma_M = 0.9 (p = 6.2 < n + 3: A⁻¹ has no variance) now and then
    // draws a nearly singular mass matrix; the kick sends the sample where
    // the nominal model cannot close a limb, and it is stopped there.
    let samples = 60;
    let text = format!(
        "samples = {samples}\nseed = 9\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"random_matrix\"\n\
         [uncertainty.random_matrix]\nsigma_m = 0.9\nsigma_c = 0\nsigma_e = 0\n"
    );
    let out = run(&plan(&text));
    assert_lost_accounting(&out, Series::RandomMatrix, samples);
    let steps = out.series(Series::RandomMatrix);
    assert_eq!(steps[0].lost, 0, "every sample starts feasible");
    let last = steps.last().copied().expect("steps");
    assert!(last.lost > 0 && last.lost < samples, "some samples are lost, some survive: {}", last.lost);
    let mut levels: Vec<u64> = steps.iter().map(|s| s.lost).collect();
    levels.dedup();
    assert!(levels.len() > 3, "samples are lost one after another: {levels:?}");
}

#[test]
fn cancellation_stops_between_windows() {
    let plan = plan("samples = 10\n[uncertainty]\nmodel = \"parametric\"\n");
    let pool = rmuq::thread_pool(2);
    let mut windows = 0;
    let cancelled = AtomicBool::new(true);
    let result = rmuq::run(&plan, &pool, &cancelled, &RunOptions::default(), &mut |_| windows += 1);
    assert_eq!(result, Err(RunError::Cancelled(0)));
    assert_eq!(windows, 0, "nothing is computed once cancelled");
    // Cancelled while the first window is handed out: the run stops right after it.
    let cancel = AtomicBool::new(false);
    let mut seen = Vec::new();
    let result = rmuq::run(&plan, &pool, &cancel, &RunOptions::default(), &mut |w| {
        seen.push(w.end_step());
        cancel.store(true, Ordering::Relaxed);
    });
    assert_eq!(result, Err(RunError::Cancelled(50)));
    assert_eq!(seen, [50]);
}

#[test]
fn windows_cover_every_step_once_in_order() {
    let out = run(&plan("samples = 4\nwindow_steps = 64\n[task]\nt_end = 1.0\n[uncertainty]\nmodel = \"compare\"\n"));
    let mut next = 0;
    for w in &out.windows {
        assert_eq!(w.total_steps, 201);
        assert_eq!(w.first_step(), next);
        assert!(w.steps.len() <= 64);
        next = w.end_step();
        for s in &w.steps {
            let order: Vec<Series> = s.series.iter().map(|x| x.series).collect();
            assert_eq!(order, Series::ALL, "series in a fixed order");
        }
    }
    assert_eq!(next, 201);
    assert_eq!(out.windows.len(), 4);
    // One row per step, series and metric.
    let csv = String::from_utf8(out.stats_csv()).expect("UTF-8");
    assert_eq!(csv.lines().count(), 1 + 201 * 3 * (METRICS.len() + TORQUE_METRICS.len()));
    assert_eq!(out.schedule_csv().iter().filter(|b| **b == b'\n').count(), 201);
    // Sample evaluations: 1 nominal + 2 x 4 samples + 500 calibration draws, at every step.
    assert_eq!(out.summary.sample_steps, (1 + 2 * 4 + 500) * 201);
}

#[test]
fn once_per_sample_redraws_are_counted() {
    // The first attempt of sample j's robot uses the same numbers whatever
    // max_redraws is: the samples lost at step 0 with no redraw allowed are
    // exactly those whose robot needs at least one redraw.
    let text = |max_redraws: u64| {
        format!(
            "samples = 30\nseed = 2\n[task]\nt_end = 0.2\n[uncertainty]\nmodel = \"parametric\"\n\
             [uncertainty.parametric]\nresample = \"once_per_sample\"\nmax_redraws = {max_redraws}\n\
             [uncertainty.parametric.std]\ngp = 0.2\n"
        )
    };
    let strict = run(&plan(&text(0)));
    let needing_redraws = strict.series(Series::Parametric)[0].lost;
    assert!(needing_redraws > 0, "the test needs samples whose first draw fails");
    let out = run(&plan(&text(1000)));
    let steps = out.series(Series::Parametric);
    assert_eq!(steps.last().copied().expect("steps").lost, 0, "redraws keep every sample");
    assert!(steps[0].redraws >= needing_redraws, "step 0 reports {} redraws", steps[0].redraws);
    assert!(steps[1..].iter().all(|s| s.redraws == 0), "a robot drawn once is not redrawn");
    assert_eq!(out.summary.series[1].redraws, steps[0].redraws);
}

#[test]
fn long_windows_split_into_chunks_change_no_path() {
    // A window holds at most 64 MiB of sample values; beyond that the engine
    // advances it in shorter chunks. With the engine's present layout (7
    // values and a redraw count, 60 bytes per sample and step) 4000 samples
    // fit 279 steps: one window of 301 steps is advanced as 279 + 22. The
    // first samples must not notice.
    let text = |samples: u64| {
        format!(
            "samples = {samples}\nseed = 6\nwindow_steps = 1000\n[task]\nt_end = 1.5\n[uncertainty]\n\
             model = \"random_matrix\"\n[uncertainty.random_matrix]\nsigma_m = 0.1\nsigma_c = 0.3\nsigma_e = 0.1\n"
        )
    };
    let large = run_traced(&plan(&text(4000)), 2, 3);
    assert_eq!(large.windows.len(), 1);
    assert_eq!(large.windows[0].steps.len(), 301);
    let small = run_traced(&plan(&text(3)), 2, 3);
    for j in 0..3 {
        assert_eq!(
            bits(&small.trace(Series::RandomMatrix, j)),
            bits(&large.trace(Series::RandomMatrix, j)),
            "sample {j}"
        );
    }
}

#[test]
fn the_summary_is_rebuilt_from_the_windows_alone() {
    let plan = plan(
        "samples = 12\nseed = 3\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"compare\"\n\
         [uncertainty.calibration]\nsamples = 10\nsigma_max = 0.05\n",
    );
    let out = run(&plan);
    let mut tally = rmuq::summary::Tally::new(&plan);
    for w in &out.windows {
        tally.add(w);
    }
    assert_eq!(tally.finish(out.summary.wall_seconds), out.summary);
    assert!(out.summary.clamped > 0);
    // summary.json holds what the issue lists.
    let json: serde_json::Value = serde_json::from_str(&rmuq::report::summary_json(&out.summary)).expect("JSON");
    for key in ["study", "seed", "series", "clamped", "wall_seconds", "sample_steps_per_second"] {
        assert!(json.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(json["seed"], 3);
    assert_eq!(json["study"]["uncertainty"]["calibration"]["sigma_max"], 0.05);
    assert_eq!(json["study"]["task"]["dt"], 0.005, "defaults are filled in");
    let series = json["series"].as_array().expect("an array");
    assert_eq!(series.len(), 3);
    for s in series {
        for key in [
            "final_e_x_mean",
            "final_e_x_std",
            "final_e_phi_mean",
            "final_e_phi_std",
            "e_x_mean_integral",
            "e_x_std_integral",
            "lost",
            "redraws",
        ] {
            assert!(s.get(key).is_some(), "summary.json series lacks {key}");
        }
    }
    assert_eq!(series[2]["series"], "random_matrix");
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
