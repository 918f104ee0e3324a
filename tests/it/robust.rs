//! Samples that diverge are lost, loudly and cleanly (docs/model.md section
//! 9, "Lost samples"): out of the statistics, never written as inf or NaN,
//! counted from the step they were lost, and no integral over the rest; a
//! calibration with no nominal state left clamps its dispersions instead of
//! failing; a panic inside the engine comes back as an error.

use rmuq::engine::Fault;
use rmuq::report::write_stats;
use rmuq::{Limits, Plan, RunError, RunOptions, Series, Simd, Study, Window};

fn plan(text: &str) -> Plan {
    let study = Study::from_toml(text).unwrap_or_else(|e| panic!("parses: {e}\n{text}"));
    rmuq::validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("valid: {e}"))
}

fn run(plan: &Plan, fault: Option<Fault>) -> Result<(Vec<Window>, rmuq::RunSummary), RunError> {
    let mut windows = Vec::new();
    let options = RunOptions { trace: 0, simd: Simd::from_env(), fault };
    let summary = rmuq::run(plan, &rmuq::thread_pool(2), &Default::default(), &options, &mut |w| windows.push(w))?;
    Ok((windows, summary))
}

/// The paper's robot just inside the explicit step's limit for its nominal
/// loop (about 5.7 ms), with a mass germ so wide that the samples drawn
/// lighter than nominal cross the limit and diverge.
const DIVERGING: &str = "samples = 64\nseed = 2\n[task]\ndt = 0.0056\nt_end = 0.5\n\
    [uncertainty]\nmodel = \"random_matrix\"\n[uncertainty.random_matrix]\nsigma_m = 0.6\nsigma_c = 0.0\nsigma_e = 0.0\n";

#[test]
fn a_diverging_series_loses_samples_and_reports_no_infinity() {
    let plan = plan(DIVERGING);
    let (windows, summary) = run(&plan, None).expect("runs");
    let rm = summary.series.iter().find(|s| s.series == Series::RandomMatrix).unwrap();
    assert!(rm.lost > 0 && rm.lost < 64, "some, not all, samples diverge: {} lost", rm.lost);
    let first = rm.first_lost_step.expect("the step of the first loss");
    assert_eq!(rm.e_x_mean_integral, None, "no integral over the samples that remain");
    assert_eq!(rm.e_x_std_integral, None);
    let nominal = &summary.series[0];
    assert_eq!((nominal.lost, nominal.first_lost_step), (0, None));
    assert!(nominal.e_x_mean_integral.is_some());
    // The loss is counted from its step on, and every number reported is finite.
    for step in windows.iter().flat_map(|w| &w.steps) {
        let s = step.series.iter().find(|s| s.series == Series::RandomMatrix).unwrap();
        assert_eq!(s.lost > 0, step.step >= first, "step {}", step.step);
        assert_eq!(s.n + s.lost, 64);
        for m in &s.stats.as_ref().expect("samples still run").metrics {
            let all = [m.mean, m.std, m.min, m.max, m.p05, m.p50, m.p95];
            assert!(all.iter().all(|x| x.is_finite()), "step {}: {m:?}", step.step);
        }
    }
    let mut csv = Vec::new();
    for window in &windows {
        write_stats(&mut csv, &plan.metrics, window).unwrap();
    }
    let csv = String::from_utf8(csv).unwrap();
    assert!(!csv.contains("inf") && !csv.contains("NaN"), "stats.csv holds only finite numbers");
}

#[test]
fn a_lost_nominal_sample_clamps_the_calibrated_dispersions() {
    // The quintic's rate peaks at 1.875 * 0.1 m / 3 s = 0.0625 m/s: the nominal sample passes a
    // bound of 0.03 m/s a little after t = 0.8 s and is lost there.
    let plan = plan(
        "samples = 8\n[task]\nt_end = 1.5\nmax_rate = 0.03\n[uncertainty]\nmodel = \"compare\"\n\
         [uncertainty.calibration]\nsamples = 8\nsigma_max = 0.7\n",
    );
    let (windows, summary) = run(&plan, None).expect("a lost nominal sample is no failure");
    let nominal = &summary.series[0];
    assert_eq!(nominal.lost, 1);
    let lost_at = nominal.first_lost_step.expect("lost");
    assert!((150..200).contains(&lost_at), "lost at step {lost_at}");
    for step in windows.iter().flat_map(|w| &w.steps) {
        let sigma = step.sigma.expect("the random-matrix series runs");
        if step.step > lost_at {
            assert_eq!((sigma.sigma_m, sigma.sigma_c, sigma.sigma_e), (0.7, 0.7, 0.7), "step {}", step.step);
            assert_eq!(sigma.clamped, 3);
        } else if step.step > 0 && step.step + 1 < lost_at {
            assert!(sigma.sigma_m < 0.7, "calibrated while the nominal sample runs: {sigma:?}");
        }
    }
    assert!(summary.clamped >= 3 * (plan.task.steps as u64 - lost_at));
}

#[test]
fn a_bound_on_the_rates_must_be_positive() {
    let study = Study::from_toml("[task]\nmax_rate = 0\n").unwrap();
    let refused = rmuq::validate(&study, &Limits::default()).unwrap_err().0;
    assert_eq!(refused[0].field, "task.max_rate");
    assert!(refused[0].message.contains("must be > 0"), "{refused:?}");
}

#[test]
fn a_panic_inside_a_worker_is_an_error_with_its_message() {
    let plan = plan(DIVERGING);
    let started = std::time::Instant::now();
    let error = run(&plan, Some(Fault { panic_at_step: 3 })).unwrap_err();
    let RunError::Failed(message) = &error else { panic!("{error:?}") };
    assert!(message.contains(Fault::MESSAGE) && message.contains("step 3"), "{message}");
    assert!(started.elapsed().as_secs() < 10, "promptly");
}
