//! The study file: the examples are valid and runnable, and a plan's study
//! (every default filled in, what `summary.json` records) round-trips
//! through TOML and JSON to the same plan.

use rmuq::Mechanism;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use rmuq::study::{Numbers, Sigma};
use rmuq::{Limits, Plan, RunOptions, Study, validate};

fn examples() -> Vec<(String, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut files: Vec<(String, String)> = std::fs::read_dir(&dir)
        .expect("examples/ exists")
        .map(|entry| entry.expect("readable").path())
        .filter(|path| path.extension().is_some_and(|e| e == "toml"))
        .map(|path| {
            let text = std::fs::read_to_string(&path).expect("readable");
            (path.file_name().expect("a file").to_string_lossy().into_owned(), text)
        })
        .collect();
    files.sort();
    files
}

/// An example's study, with the URDF file it names read in as the study
/// file readers do (relative to examples/).
fn read_example(text: &str) -> Result<Study, toml::de::Error> {
    let mut study = Study::from_toml(text)?;
    if let Some(path) = &study.mechanism.urdf {
        let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples").join(path);
        study.mechanism.urdf_text = Some(std::fs::read_to_string(&file).expect("the example's robot file"));
    }
    Ok(study)
}

fn plan_of(name: &str, text: &str) -> Plan {
    let study = read_example(text).unwrap_or_else(|e| panic!("{name} parses: {e}"));
    validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("{name} is valid: {e}"))
}

#[test]
fn every_example_parses_and_validates() {
    let files = examples();
    let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
    for wanted in ["arm2r.toml", "nominal.toml", "paper.toml", "rm-constant.toml"] {
        assert!(names.contains(&wanted), "examples/{wanted} exists: {names:?}");
    }
    for (name, text) in &files {
        plan_of(name, text);
    }
}

#[test]
fn the_paper_example_is_the_papers_experiment() {
    let plan = plan_of("paper.toml", include_str!("../../examples/paper.toml"));
    assert_eq!(plan.samples, 500);
    assert_eq!(plan.model, rmuq::plan::Model::Compare);
    assert_eq!(plan.task.z0, [0.3, 0.3, 0.0, 0.05]);
    assert_eq!(plan.task.z_end, [0.4, 0.4, 0.0, 0.05]);
    assert_eq!((plan.task.dt, plan.task.steps), (0.005, 1200));
    assert_eq!(plan.task.trajectory, rmuq::plan::Trajectory::Quintic { duration: 3.0 });
    assert_eq!((plan.task.kp.as_slice(), plan.task.kd.as_slice()), ([15.0; 4].as_slice(), [5.0; 4].as_slice()));
    assert_eq!(
        plan.nominal,
        rmuq::mechanism::Prrr3::new().table().iter().flat_map(|d| d.nominal.iter().copied()).collect::<Vec<_>>()
    );
    assert!(plan.random_matrix.needs_calibration());
}

#[test]
fn every_example_runs_when_shrunk() {
    // The same study with few samples and a short span: the example's task
    // and models run, and no sample is lost at the start.
    for (name, text) in examples() {
        let mut study = read_example(&text).expect("parses");
        study.samples = Some(4);
        study.task.t_end = Some(0.1);
        study.uncertainty.calibration.samples = Some(10);
        let plan = validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let pool = rmuq::thread_pool(2);
        let mut steps = 0;
        let summary =
            rmuq::run(&plan, &pool, &AtomicBool::new(false), &RunOptions::default(), &mut |w| steps += w.steps.len())
                .expect("runs");
        assert_eq!(steps, 21, "{name}");
        assert!(summary.series.iter().all(|s| s.lost == 0), "{name}: {:?}", summary.series);
    }
}

/// `plan.study()` through TOML text and back validates to the same plan.
fn assert_round_trip(name: &str, plan: &Plan) {
    let study = plan.study();
    assert_eq!(validate(&study, &Limits::default()).as_ref(), Ok(plan), "{name}: study() validates to the plan");
    let text = study.to_toml();
    let parsed = Study::from_toml(&text).unwrap_or_else(|e| panic!("{name}: the written study parses: {e}\n{text}"));
    assert_eq!(parsed, study, "{name}: TOML round trip\n{text}");
    assert_eq!(validate(&parsed, &Limits::default()).as_ref(), Ok(plan), "{name}: TOML round trip to the plan");
    // summary.json records the same study.
    let json = serde_json::to_string(&study).expect("serializes");
    let back: Study = serde_json::from_str(&json).expect("deserializes");
    assert_eq!(back, study, "{name}: JSON round trip");
}

#[test]
fn plan_study_round_trips_through_toml() {
    for (name, text) in examples() {
        assert_round_trip(&name, &plan_of(&name, &text));
    }
}

#[test]
fn round_trip_covers_every_kind_of_setting() {
    let text = r#"
        name = "every setting"
        samples = 33
        seed = 18446744073709551615
        window_steps = 7
        [mechanism.parameters]
        l1 = [0.49, 0.5, 0.51]
        alpha = 0.05
        elbow = [1, -1, -1]
        [task]
        z0 = [0.31, 0.3, 0.02, 0.04]
        trajectory = "step"
        t_end = 1.2345
        dt = 0.001
        kp = [10, 11, 12, 13]
        kd = 4.5
        [uncertainty]
        model = "compare"
        [uncertainty.parametric]
        resample = "once_per_sample"
        max_redraws = 0
        [uncertainty.parametric.std]
        m_p = 0.1
        gp = [0.0, 0.02]
        [uncertainty.random_matrix]
        ensemble = "mean_matched"
        sigma_m = [[0, 0.1], [0.5, 1.2], [1, 0]]
        sigma_c = 0.4
        sigma_e = "calibrated"
        [uncertainty.calibration]
        samples = 2
        sigma_max = 1.25
    "#;
    let plan = plan_of("every setting", text);
    assert_eq!(plan.seed, u64::MAX);
    assert_eq!(plan.task.trajectory, rmuq::plan::Trajectory::Step);
    let study = plan.study();
    assert_eq!(study.task.duration, None, "a step reference has no duration");
    assert_eq!(study.uncertainty.random_matrix.sigma_m, Some(Sigma::Table(vec![[0.0, 0.1], [0.5, 1.2], [1.0, 0.0]])));
    assert_eq!(study.mechanism.parameters["alpha"], Numbers::Scalar(0.05));
    assert_eq!(study.mechanism.parameters["elbow"], Numbers::List(vec![1.0, -1.0, -1.0]));
    assert_eq!(study.task.kd, Some(Numbers::List(vec![4.5; 4])));
    assert_round_trip("every setting", &plan);
    let arm = plan_of("arm", "[mechanism]\nkind = \"arm2r\"\n[mechanism.parameters]\nl = [0.4, 0.6]\n");
    assert_round_trip("arm", &arm);
}

#[test]
fn numbers_accept_integers_and_broadcast() {
    let study = Study::from_toml("[task]\nkp = 15\nkd = [1, 2.5, 3, 4]").expect("parses");
    assert_eq!(study.task.kp, Some(Numbers::Scalar(15.0)));
    assert_eq!(study.task.kd, Some(Numbers::List(vec![1.0, 2.5, 3.0, 4.0])));
    assert_eq!(Numbers::Scalar(2.0).expand(3), Some(vec![2.0; 3]));
    assert_eq!(Numbers::List(vec![1.0, 2.0]).expand(3), None);
    let study = Study::from_toml("[uncertainty.random_matrix]\nsigma_m = 0\nsigma_c = [[0, 1]]").expect("parses");
    assert_eq!(study.uncertainty.random_matrix.sigma_m, Some(Sigma::Constant(0.0)));
    assert_eq!(study.uncertainty.random_matrix.sigma_c, Some(Sigma::Table(vec![[0.0, 1.0]])));
}
