//! The round trips of every conversion, through the messages and their wire bytes.

use prost::Message;
use rmuq::Mechanism;
use rmuq::stats::{SeriesStep, StepStats};
use rmuq::study::Numbers;
use rmuq::{Design, RunSummary, Series, Study, Window};

use super::*;
use crate::v1;

/// Round trip through the message *and* its wire bytes.
fn wire_study(s: &Study) -> Study {
    let bytes = v1::Study::from(s).encode_to_vec();
    Study::from(v1::Study::decode(bytes.as_slice()).unwrap())
}

fn wire_window(w: &Window) -> Window {
    let bytes = v1::Window::from(w).encode_to_vec();
    Window::try_from(v1::Window::decode(bytes.as_slice()).unwrap()).unwrap()
}

fn examples() -> Vec<Study> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples");
    let mut studies: Vec<Study> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let mut study = Study::from_toml(&std::fs::read_to_string(&p).unwrap()).unwrap();
            // As the study file readers do: the robot file, relative to the study.
            if let Some(urdf) = &study.mechanism.urdf {
                let file = p.parent().unwrap().join(urdf);
                study.mechanism.urdf_text = Some(std::fs::read_to_string(file).unwrap());
            }
            study
        })
        .collect();
    assert!(studies.len() >= 4, "the example studies are found");
    studies.sort_by(|a, b| a.name.cmp(&b.name));
    studies
}

#[test]
fn equal_studies_encode_to_equal_bytes() {
    for s in examples() {
        let full = rmuq::validate(&s, &rmuq::Limits::default()).unwrap().study();
        let a = v1::Study::from(&full).encode_to_vec();
        let b = v1::Study::from(&wire_study(&full)).encode_to_vec();
        assert_eq!(a, b);
    }
}

#[test]
fn empty_study_round_trips_and_sends_no_sections() {
    let pb = v1::Study::from(&Study::default());
    assert_eq!(pb, v1::Study::default());
    assert_eq!(wire_study(&Study::default()), Study::default());
}

#[test]
fn example_studies_round_trip() {
    for s in examples() {
        assert_eq!(wire_study(&s), s, "{:?}", s.name);
    }
}

#[test]
fn filled_in_studies_round_trip() {
    for s in examples() {
        let full = rmuq::validate(&s, &rmuq::Limits::default()).unwrap().study();
        assert_eq!(wire_study(&full), full);
    }
}

#[test]
fn every_field_and_edge_value_round_trips() {
    let toml = r#"
        name = ""
        samples = 18446744073709551615
        seed = 0
        window_steps = 1
        [mechanism]
        kind = "arm2r"
        parameters = { l = [0.5, 5e-324], m = -0.0 }
        [task]
        z0 = []
        z_end = [1.7976931348623157e308, -2.2250738585072014e-308]
        t_end = 0.1
        dt = 1e-300
        trajectory = "step"
        duration = 3
        kp = [15]
        kd = 5
        [uncertainty]
        model = "compare"
        [uncertainty.parametric]
        resample = "once_per_sample"
        max_redraws = 0
        std = { l = 0.01, a = [0.0, 0.25] }
        [uncertainty.random_matrix]
        ensemble = "mean_matched"
        sigma_m = 0.1
        sigma_c = [[0.0, 0.1], [3.0, 0.4]]
        sigma_e = "calibrated"
        [uncertainty.calibration]
        samples = 2
        sigma_max = 0.9
    "#;
    let s = Study::from_toml(toml).unwrap();
    let back = wire_study(&s);
    assert_eq!(back, s);
    // -0.0 == 0.0 for PartialEq: the sign bit must survive too.
    let m = &back.mechanism.parameters["m"];
    assert!(matches!(m, Numbers::Scalar(x) if x.to_bits() == (-0.0f64).to_bits()));
    // A scalar and a one-element list stay distinct (broadcast vs. exact length).
    assert_eq!(back.task.kp, Some(Numbers::List(vec![15.0])));
    assert_eq!(back.task.kd, Some(Numbers::Scalar(5.0)));
    assert_eq!(back.task.z0, Some(vec![]));
}

#[test]
fn the_serial_robots_fields_round_trip() {
    let toml = r#"
        [mechanism]
        kind = "urdf"
        urdf_text = "<robot/>"
        gear = [2, 3]
        damping = 0.5
        locked = { finger = 0.01, "head pan" = -1.5e-300 }
        [task]
        torque_limit = "urdf"
    "#;
    let s = Study::from_toml(toml).unwrap();
    assert_eq!(wire_study(&s), s);
    for limit in ["12.5", "[1, 2.5]"] {
        let s = Study::from_toml(&format!("[task]\ntorque_limit = {limit}")).unwrap();
        assert_eq!(wire_study(&s), s, "{limit}");
    }
}

#[test]
fn one_section_alone_round_trips() {
    for toml in ["[task]\ndt = 0.01", "[uncertainty.calibration]\nsigma_max = 0.5", "[mechanism]\nkind = \"prrr3\""] {
        let s = Study::from_toml(toml).unwrap();
        assert_eq!(wire_study(&s), s, "{toml}");
    }
}

#[test]
fn unset_oneofs_mean_not_given_or_are_refused_by_name() {
    let pb = v1::Study {
        task: Some(v1::Task { kp: Some(v1::Numbers { value: None }), ..Default::default() }),
        mechanism: Some(v1::Mechanism {
            kind: None,
            parameters: [("l1".to_string(), v1::Numbers { value: None })].into(),
            ..Default::default()
        }),
        uncertainty: Some(v1::Uncertainty {
            random_matrix: Some(v1::RandomMatrix { sigma_m: Some(v1::Sigma { schedule: None }), ..Default::default() }),
            ..Default::default()
        }),
        ..Default::default()
    };
    let s = Study::from(pb);
    assert_eq!(s.task.kp, None);
    assert_eq!(s.uncertainty.random_matrix.sigma_m, None);
    assert_eq!(s.mechanism.parameters["l1"], Numbers::List(vec![]));
    let refused = rmuq::validate(&s, &rmuq::Limits::default()).unwrap_err();
    assert!(refused.0.iter().any(|e| e.field == "mechanism.parameters.l1"), "{refused}");
}

/// Windows from a real engine run, so every shape the engine makes is covered.
fn engine_run(toml: &str) -> (Vec<Window>, RunSummary) {
    let plan = rmuq::validate(&Study::from_toml(toml).unwrap(), &rmuq::Limits::default()).unwrap();
    rmuq::run_to_end(&plan, &rmuq::thread_pool(1)).unwrap()
}

const COMPARE: &str = r#"
    samples = 6
    seed = 3
    window_steps = 7
    [task]
    t_end = 0.1
    [uncertainty]
    model = "compare"
    [uncertainty.calibration]
    samples = 4
"#;

#[test]
fn engine_windows_round_trip_bit_for_bit() {
    let (windows, _) = engine_run(COMPARE);
    let metrics = rmuq::mechanism::AnyMechanism::builtin("prrr3").unwrap().metric_names();
    assert!(windows.len() > 1);
    for w in &windows {
        let back = wire_window(w);
        assert_eq!(back, *w);
        // Bit-level: the CSV the client writes must be the engine's.
        let (mut a, mut b) = (Vec::new(), Vec::new());
        rmuq::report::write_stats(&mut a, &metrics, w).unwrap();
        rmuq::report::write_stats(&mut b, &metrics, &back).unwrap();
        assert_eq!(a, b);
        assert!(back.steps.iter().all(|s| s.sigma.is_some() && s.series.len() == 3));
    }
}

#[test]
fn window_without_running_samples_or_sigma_round_trips() {
    let w = Window {
        total_steps: 3,
        steps: vec![StepStats {
            step: 2,
            t: 0.01,
            series: vec![SeriesStep { series: Series::Parametric, n: 0, lost: 5, redraws: 0, stats: None }],
            sigma: None,
        }],
        traces: vec![],
    };
    assert_eq!(wire_window(&w), w);
    let empty = Window { total_steps: 0, steps: vec![], traces: vec![] };
    assert_eq!(wire_window(&empty), empty);
}

#[test]
fn malformed_windows_are_refused_with_the_field() {
    let (windows, _) = engine_run(COMPARE);
    let mut pb = v1::Window::from(&windows[0]);
    pb.steps[1].series[2].stats.as_mut().unwrap().metrics.pop();
    let err = Window::try_from(pb).unwrap_err();
    assert_eq!(err.field, "window.steps[1].series[2].stats.metrics");
    let mut pb = v1::Window::from(&windows[0]);
    pb.steps[0].series[1].stats.as_mut().unwrap().metrics.clear();
    assert_eq!(Window::try_from(pb).unwrap_err().field, "window.steps[0].series[1].stats.metrics");
    let mut pb = v1::Window::from(&windows[0]);
    pb.steps[0].series[0].series = 0;
    assert_eq!(Window::try_from(pb).unwrap_err().field, "window.steps[0].series[0].series");
}

#[test]
fn summaries_round_trip() {
    let (_, summary) = engine_run(COMPARE);
    let bytes = v1::Summary::from(&summary).encode_to_vec();
    let back = RunSummary::try_from(v1::Summary::decode(bytes.as_slice()).unwrap()).unwrap();
    assert_eq!(back, summary);
    assert_eq!(rmuq::report::summary_json(&back), rmuq::report::summary_json(&summary));
    let (_, nominal) = engine_run("[task]\nt_end = 0.02");
    let back = RunSummary::try_from(v1::Summary::from(&nominal)).unwrap();
    assert_eq!(back, nominal);
}

#[test]
fn field_errors_become_violations_and_back() {
    let invalid = rmuq::validate(
        &Study::from_toml("samples = 0\n[task]\ndt = -1\n[uncertainty]\nmodel = \"x\"").unwrap(),
        &rmuq::Limits::default(),
    )
    .unwrap_err();
    let bad = bad_request(&invalid);
    let fields: Vec<&str> = bad.field_violations.iter().map(|v| v.field.as_str()).collect();
    assert!(fields.contains(&"samples") && fields.contains(&"task.dt") && fields.contains(&"uncertainty.model"));
    assert_eq!(field_errors(&bad), invalid);
}

#[test]
fn designs_round_trip_through_json_text() {
    let design = Design::new([
        ("task.kp", serde_json::json!([20, 20.5, 20, 20])),
        ("task.trajectory", serde_json::json!("step")),
        ("uncertainty.random_matrix.sigma_c", serde_json::json!([[0.0, 0.1], [3.0, 0.4]])),
    ]);
    let pb = v1::Design::decode(v1::Design::from(&design).encode_to_vec().as_slice()).unwrap();
    assert_eq!(designs_from_pb(vec![pb.clone(), pb]).unwrap(), vec![design.clone(), design]);
    let bad = v1::Design { overrides: vec![v1::Override { field: "task.kd".into(), value: "four".into() }] };
    let refused = designs_from_pb(vec![v1::Design::default(), bad]).unwrap_err();
    assert_eq!(refused.0[0].field, "designs[1].task.kd");
}
