//! Per-step statistics (docs/model.md section 6): type-7 quantiles, the summary
//! of one metric, and the degenerate cases a study meets (one sample left,
//! none left).

use rmuq::Mechanism;
use rmuq::mechanism::{AnyMechanism, PLANAR_METRICS, TORQUE_METRICS};
use rmuq::stats::{Series, Summary, quantile};

fn q7(values: &[f64], q: f64) -> f64 {
    quantile(&mut values.to_vec(), q)
}

#[test]
fn quantile_type_7_matches_hand_computed_values() {
    // Sorted: 0, 3, 7, 10; h = (n - 1) q; x_floor(h) + frac(h) (x_ceil - x_floor).
    let data = [10.0, 0.0, 3.0, 7.0];
    assert_eq!(q7(&data, 0.0), 0.0);
    assert!((q7(&data, 0.05) - 0.45).abs() < 1e-15, "h = 0.15: 0 + 0.15 * 3");
    assert_eq!(q7(&data, 0.5), 5.0, "h = 1.5: 3 + 0.5 * 4");
    assert!((q7(&data, 0.95) - 9.55).abs() < 1e-14, "h = 2.85: 7 + 0.85 * 3");
    assert_eq!(q7(&data, 1.0), 10.0);
    // Odd count: the median is the middle value exactly.
    let odd = [5.0, 1.0, 4.0, 2.0, 3.0];
    assert_eq!(q7(&odd, 0.5), 3.0);
    assert!((q7(&odd, 0.05) - 1.2).abs() < 1e-15, "h = 0.2");
    assert!((q7(&odd, 0.95) - 4.8).abs() < 1e-15, "h = 3.8");
    assert_eq!(q7(&odd, 0.25), 2.0, "h = 1 exactly");
}

#[test]
fn quantile_handles_ties_and_negative_values() {
    let data = [2.0, -1.0, 2.0, 2.0, -1.0, 8.0];
    // Sorted: -1, -1, 2, 2, 2, 8.
    assert_eq!(q7(&data, 0.5), 2.0, "h = 2.5 between two 2s");
    assert!((q7(&data, 0.3) - 0.5).abs() < 1e-15, "h = 1.5: -1 + 0.5 * 3");
    assert!((q7(&data, 0.95) - 6.5).abs() < 1e-14, "h = 4.75: 2 + 0.75 * 6");
}

#[test]
fn summary_of_known_data() {
    let mut data = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
    let s = Summary::of(&mut data).expect("non-empty");
    assert_eq!(s.mean, 5.0);
    // Squared deviations sum to 32; the sample std divides by n - 1 = 7.
    assert!((s.std - (32.0f64 / 7.0).sqrt()).abs() < 1e-15, "std {}", s.std);
    assert_eq!((s.min, s.max), (2.0, 9.0));
    assert!((s.p05 - 2.7).abs() < 1e-15, "h = 0.35: 2 + 0.35 * 2, got {}", s.p05);
    assert_eq!(s.p50, 4.5, "h = 3.5");
    assert!((s.p95 - 8.3).abs() < 1e-14, "h = 6.65: 7 + 0.65 * 2, got {}", s.p95);
}

#[test]
fn summary_of_a_single_sample_has_zero_spread() {
    let s = Summary::of(&mut [0.25]).expect("non-empty");
    assert_eq!(s, Summary { mean: 0.25, std: 0.0, min: 0.25, max: 0.25, p05: 0.25, p50: 0.25, p95: 0.25 });
}

#[test]
fn summary_of_no_sample_is_none() {
    assert_eq!(Summary::of(&mut []), None);
}

#[test]
fn summary_does_not_depend_on_the_order_of_the_samples() {
    let data: Vec<f64> = (0..101).map(|i| ((i * 37) % 101) as f64 * 0.01).collect();
    let mut sorted = data.clone();
    sorted.sort_by(f64::total_cmp);
    let a = Summary::of(&mut data.clone()).expect("non-empty");
    let b = Summary::of(&mut sorted).expect("non-empty");
    assert_eq!((a.min, a.max, a.p05, a.p50, a.p95), (b.min, b.max, b.p05, b.p50, b.p95));
    // 0 .. 1 in steps of 0.01: quantiles land on grid points.
    assert!((a.p05 - 0.05).abs() < 1e-15 && (a.p50 - 0.5).abs() < 1e-15 && (a.p95 - 0.95).abs() < 1e-15);
}

#[test]
fn series_and_metric_names_are_those_of_the_output_files() {
    let names: Vec<&str> = Series::ALL.iter().map(|s| s.name()).collect();
    assert_eq!(names, ["nominal", "parametric", "random_matrix"]);
    for s in Series::ALL {
        assert_eq!(Series::from_name(s.name()), Some(s));
    }
    assert_eq!(Series::from_name("rm"), None);
    assert_eq!(
        PLANAR_METRICS,
        ["e_x", "e_phi", "x_e", "y_e", "phi_e", "delta", "track_x", "track_phi", "dev_x", "dev_phi"]
    );
    assert_eq!(TORQUE_METRICS, ["tau", "tau_max"]);
    let planar: Vec<&str> = PLANAR_METRICS.iter().chain(&TORQUE_METRICS).copied().collect();
    for mechanism in AnyMechanism::builtins() {
        assert_eq!(mechanism.state_metrics(), PLANAR_METRICS, "{}", mechanism.name());
        assert_eq!(mechanism.metric_names(), planar, "{}", mechanism.name());
    }
    assert_eq!(rmuq::report::STATS_HEADER, "series,step,t,metric,mean,std,min,max,p05,p50,p95,n");
    assert_eq!(rmuq::report::SCHEDULE_HEADER, "step,t,sigma_m,sigma_c,sigma_e,clamped");
}
