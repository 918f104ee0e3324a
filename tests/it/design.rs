//! Batches of designs (`rmuq::design`): each design's result is its own
//! single run, bit for bit, on any number of threads; its summary's figures
//! are the trapezoids of its statistics; cancellation stops the whole batch.

use std::sync::atomic::AtomicBool;

use rmuq::design::{self, Design};
use rmuq::stats::{E_PHI, E_X};
use rmuq::{Evaluation, Limits, RunError, Series, Study, Window};
use serde_json::json;

const BASE: &str = r#"
samples = 6
seed = 41
window_steps = 9
[task]
t_end = 0.2
[uncertainty]
model = "compare"
[uncertainty.random_matrix]
sigma_m = 0.2
sigma_c = 0.3
sigma_e = 0.1
"#;

fn designs() -> Vec<Design> {
    vec![
        Design::new([("task.kp", json!([20, 20, 20, 20])), ("task.kd", json!([4, 4, 4, 4]))]),
        Design::default(),
        Design::new([("mechanism.parameters.l1", json!(0.52)), ("uncertainty.random_matrix.sigma_c", json!(0.1))]),
        Design::new([("task.kp", json!(8)), ("samples", json!(3))]),
    ]
}

fn single(study: &Study, threads: usize) -> (Vec<Window>, rmuq::RunSummary) {
    let plan = rmuq::validate(study, &Limits::default()).unwrap();
    rmuq::run_to_end(&plan, &rmuq::thread_pool(threads)).unwrap()
}

/// Everything but the wall-clock figures, which no two runs share.
fn numbers(mut summary: rmuq::RunSummary) -> rmuq::RunSummary {
    summary.wall_seconds = 0.0;
    summary.sample_steps_per_second = 0.0;
    summary
}

/// A batch's evaluations, every design having run.
fn evaluations(batch: Result<Vec<design::Outcome>, RunError>) -> Vec<Evaluation> {
    batch.expect("not cancelled").into_iter().map(|o| o.expect("every design runs")).collect()
}

#[test]
fn each_design_equals_its_own_run_bit_for_bit_on_any_threads() {
    let base = Study::from_toml(BASE).unwrap();
    let designs = designs();
    let plans = design::prepare(&base, &designs, &Limits::default()).unwrap();
    for threads in [1, 2, 3] {
        let batch = evaluations(rmuq::evaluate(&plans, &rmuq::thread_pool(threads), &AtomicBool::new(false), true));
        assert_eq!(batch.len(), designs.len());
        for (k, (evaluation, design)) in batch.into_iter().zip(&designs).enumerate() {
            let (windows, summary) = single(&design.apply(&base).unwrap(), 1);
            // Window equality is bitwise on every f64 except NaN, which no statistic is.
            assert_eq!(evaluation.windows.as_ref().unwrap(), &windows, "design {k} on {threads} threads");
            assert_eq!(numbers(evaluation.summary), numbers(summary), "design {k}");
        }
    }
}

#[test]
fn designs_change_the_numbers_they_override_and_share_the_random_streams() {
    let base = Study::from_toml(BASE).unwrap();
    let plans = design::prepare(&base, &designs(), &Limits::default()).unwrap();
    let batch = evaluations(rmuq::evaluate(&plans, &rmuq::thread_pool(2), &AtomicBool::new(false), false));
    assert!(batch.iter().all(|e| e.windows.is_none()), "windows only when asked for");
    let rm = |k: usize| batch[k].summary.series.iter().find(|s| s.series == Series::RandomMatrix).unwrap().clone();
    assert_ne!(rm(0).e_x_mean_integral, rm(1).e_x_mean_integral, "other gains, other errors");
    assert_eq!(batch[3].summary.series[1].samples, 3);
    // Design 1 changes nothing: its summary is the base run's.
    let (_, summary) = single(&base, 1);
    assert_eq!(numbers(batch[1].summary.clone()), numbers(summary));
}

#[test]
fn the_figures_are_the_trapezoids_and_finals_of_the_statistics() {
    let base = Study::from_toml(BASE).unwrap();
    let plans = design::prepare(&base, &designs()[..1], &Limits::default()).unwrap();
    let batch = evaluations(rmuq::evaluate(&plans, &rmuq::thread_pool(2), &AtomicBool::new(false), true));
    let steps: Vec<_> = batch[0].windows.as_ref().unwrap().iter().flat_map(|w| w.steps.clone()).collect();
    let e_x = plans[0].metrics.iter().position(|m| m == E_X).expect("the mechanism reports e_x");
    let e_phi = plans[0].metrics.iter().position(|m| m == E_PHI).expect("the mechanism reports e_phi");
    for (i, fig) in batch[0].summary.series.iter().enumerate() {
        let points: Vec<(f64, [f64; 2])> = steps
            .iter()
            .filter_map(|s| s.series[i].stats.as_ref().map(|st| (s.t, [st.metrics[e_x].mean, st.metrics[e_x].std])))
            .collect();
        let trapezoid = |j: usize| -> f64 {
            points.windows(2).fold(0.0, |acc, w| acc + 0.5 * (w[1].0 - w[0].0) * (w[0].1[j] + w[1].1[j]))
        };
        assert_eq!(fig.e_x_mean_integral, Some(trapezoid(0)), "{:?}", fig.series);
        assert_eq!(fig.e_x_std_integral, Some(trapezoid(1)), "{:?}", fig.series);
        let last = &steps.last().unwrap().series[i].stats.as_ref().unwrap().metrics;
        assert_eq!(fig.final_e_x_mean, Some(last[e_x].mean));
        assert_eq!(fig.final_e_phi_std, Some(last[e_phi].std));
        assert_eq!(fig.lost, 0);
    }
    assert!(batch[0].summary.series[2].e_x_std_integral > Some(0.0), "the random-matrix samples spread");
}

#[test]
fn a_cancelled_batch_stops() {
    let base = Study::from_toml(BASE).unwrap();
    let plans = design::prepare(&base, &designs(), &Limits::default()).unwrap();
    let cancelled = rmuq::evaluate(&plans, &rmuq::thread_pool(2), &AtomicBool::new(true), false);
    assert!(matches!(cancelled, Err(RunError::Cancelled(_))), "{cancelled:?}");
}
