//! Validation (`rmuq::validate`): one test per rule. Each asserts the
//! refused field, in the study file's dotted form, and that the message
//! states what is allowed; and that nothing else was refused.

use rmuq::plan::{Model, Schedule, Trajectory};
use rmuq::{FieldError, InvalidStudy, Limits, Study, validate};

fn parse(text: &str) -> Study {
    Study::from_toml(text).unwrap_or_else(|e| panic!("parses: {e}\n{text}"))
}

fn refusals_with(text: &str, limits: &Limits) -> Vec<FieldError> {
    match validate(&parse(text), limits) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(InvalidStudy(errors)) => errors,
    }
}

fn refusals(text: &str) -> Vec<FieldError> {
    refusals_with(text, &Limits::default())
}

fn accepted(text: &str) -> rmuq::Plan {
    validate(&parse(text), &Limits::default()).unwrap_or_else(|e| panic!("refused: {e}\n{text}"))
}

/// The refusals are exactly those of `fields`, and the first one's message contains every `needle`.
fn assert_refused(errors: &[FieldError], fields: &[&str], needles: &[&str]) {
    let got: Vec<&str> = errors.iter().map(|e| e.field.as_str()).collect();
    assert_eq!(got, fields, "refused fields: {errors:#?}");
    for needle in needles {
        assert!(
            errors[0].message.contains(needle),
            "message of {} lacks {needle:?}: {}",
            errors[0].field,
            errors[0].message
        );
    }
}

fn refused(text: &str, field: &str, needles: &[&str]) {
    assert_refused(&refusals(text), &[field], needles);
}

#[test]
fn the_empty_study_takes_the_papers_defaults() {
    let plan = accepted("");
    assert_eq!(plan.samples, 100);
    assert_eq!(plan.task.steps, 1200, "t in [0, 6] s with dt = 0.005 s: k = 0 ..= 1200");
    assert_eq!(plan.task.z0, [0.3, 0.3, 0.0, 0.05]);
    assert_eq!(plan.task.z_end, [0.4, 0.4, 0.0, 0.05]);
    assert_eq!(plan.task.trajectory, Trajectory::Quintic { duration: 3.0 });
    assert_eq!((plan.task.kp.as_slice(), plan.task.kd.as_slice()), ([15.0; 4].as_slice(), [5.0; 4].as_slice()));
    assert_eq!(plan.model, Model::Nominal);
    assert_eq!(plan.random_matrix.sigma_m, Schedule::Calibrated);
    assert_eq!((plan.calibration.samples, plan.calibration.sigma_max), (500, 0.9));
    assert_eq!(plan.parametric.max_redraws, 1000);
}

#[test]
fn non_finite_numbers_are_refused() {
    let finite = ["must be a finite number"];
    refused("[task]\ndt = nan", "task.dt", &finite);
    refused("[task]\nt_end = inf", "task.t_end", &finite);
    refused("[task]\nduration = -inf", "task.duration", &finite);
    refused("[task]\nkp = [15, inf, 15, 15]", "task.kp[1]", &finite);
    refused("[task]\nkd = [5, 5, nan, 5]", "task.kd[2]", &finite);
    refused("[task]\nz0 = [0.3, nan, 0, 0.05]", "task.z0[1]", &finite);
    refused("[task]\nz_end = [0.4, 0.4, inf, 0.05]", "task.z_end[2]", &finite);
    refused("[uncertainty.random_matrix]\nsigma_m = nan", "uncertainty.random_matrix.sigma_m", &finite);
    refused(
        "[uncertainty.random_matrix]\nsigma_c = [[0, 0.1], [nan, 0.2]]",
        "uncertainty.random_matrix.sigma_c[1]",
        &finite,
    );
    refused(
        "[uncertainty.random_matrix]\nsigma_e = [[0, 0.1], [1, inf]]",
        "uncertainty.random_matrix.sigma_e[1]",
        &finite,
    );
    refused("[uncertainty.calibration]\nsigma_max = nan", "uncertainty.calibration.sigma_max", &finite);
    refused("[uncertainty.parametric.std]\nalpha = nan", "uncertainty.parametric.std.alpha", &finite);
    refused("[mechanism.parameters]\nm_p = nan", "mechanism.parameters.m_p", &finite);
    refused("[mechanism.parameters]\nl1 = [0.5, nan, 0.5]", "mechanism.parameters.l1[1]", &finite);
    refused("[mechanism.parameters]\nalpha = inf", "mechanism.parameters.alpha", &finite);
}

#[test]
fn time_step_must_be_positive() {
    refused("[task]\ndt = 0", "task.dt", &["must be > 0 s"]);
    refused("[task]\ndt = -0.005", "task.dt", &["must be > 0 s", "-0.005"]);
}

#[test]
fn time_span_must_cover_one_step() {
    refused("[task]\nt_end = 0.001", "task.t_end", &["at least task.dt = 0.005 s", "0.001"]);
    refused("[task]\nt_end = -1", "task.t_end", &["at least task.dt"]);
    assert_eq!(accepted("[task]\nt_end = 0.005").task.steps, 1);
}

#[test]
fn at_most_a_million_steps() {
    refused("[task]\nt_end = 1.5\ndt = 1e-6", "task.t_end", &["1500000 steps", "at most 1000000"]);
    assert_eq!(accepted("[task]\nt_end = 1.0\ndt = 1e-6").task.steps, 1_000_000);
    // A server may allow fewer.
    let limits = Limits { max_steps: 100, ..Limits::default() };
    assert_refused(&refusals_with("[task]\nt_end = 1.0", &limits), &["task.t_end"], &["200 steps", "at most 100"]);
}

#[test]
fn samples_must_be_within_the_limits() {
    refused("samples = 0", "samples", &["between 1 and 1000000", "got 0"]);
    refused("samples = 1000001", "samples", &["between 1 and 1000000"]);
    assert_eq!(accepted("samples = 1").samples, 1);
    let limits = Limits { max_samples: 1000, ..Limits::default() };
    assert_refused(&refusals_with("samples = 1001", &limits), &["samples"], &["between 1 and 1000", "got 1001"]);
    assert_refused(
        &refusals_with("[uncertainty.calibration]\nsamples = 5000", &limits),
        &["uncertainty.calibration.samples"],
        &["between 2 and 1000"],
    );
    refused("[uncertainty.calibration]\nsamples = 1", "uncertainty.calibration.samples", &["between 2 and"]);
}

#[test]
fn shards_hold_at_least_one_sample_and_stay_within_the_server_s_count() {
    refused("shard_samples = 0", "shard_samples", &["between 1 and 1000000000", "got 0"]);
    // The default holds under a server that allows fewer samples.
    let few = Limits { max_samples: 600, ..Limits::default() };
    assert_eq!(validate(&parse("samples = 10"), &few).unwrap().shard_samples, 1000);
    assert_eq!(accepted("samples = 10").shard_samples, 1000, "the default");
    assert_eq!(accepted("samples = 10\nshard_samples = 3").shard_samples, 3);
    let limits = Limits { max_shards: 4, ..Limits::default() };
    let refusals = refusals_with("samples = 100\nshard_samples = 20", &limits);
    assert_refused(
        &refusals,
        &["shard_samples"],
        &["100 samples into 5 shards", "max_shards", "between 25 and 1000000000"],
    );
    assert_eq!(validate(&parse("samples = 100\nshard_samples = 25"), &limits).unwrap().shard_samples, 25);
}

#[test]
fn sigma_must_lie_in_the_optimal_ensembles_range() {
    let range = ["0 <= sigma < 1.0000", "optimal"];
    refused("[uncertainty.random_matrix]\nsigma_m = 1.0", "uncertainty.random_matrix.sigma_m", &range);
    refused("[uncertainty.random_matrix]\nsigma_c = -0.1", "uncertainty.random_matrix.sigma_c", &range);
    refused("[uncertainty.random_matrix]\nsigma_e = 1.2", "uncertainty.random_matrix.sigma_e", &range);
    refused(
        "[uncertainty.random_matrix]\nsigma_c = [[0, 0.1], [1, 1.5]]",
        "uncertainty.random_matrix.sigma_c[1]",
        &range,
    );
    let plan = accepted("[uncertainty.random_matrix]\nsigma_m = 0\nsigma_c = 0.99\nsigma_e = [[0, 0.5]]");
    assert_eq!(plan.random_matrix.sigma_c, Schedule::Constant(0.99));
}

#[test]
fn sigma_must_lie_in_the_mean_matched_ensembles_range() {
    // p = (n + 1) / sigma² > n - 1 = 3 for n = 4: sigma < sqrt(5/3) = 1.2910.
    let range = ["0 <= sigma < 1.2910", "mean_matched"];
    let head = "[uncertainty.random_matrix]\nensemble = \"mean_matched\"\n";
    refused(&format!("{head}sigma_e = 1.3"), "uncertainty.random_matrix.sigma_e", &range);
    refused(&format!("{head}sigma_m = -0.01"), "uncertainty.random_matrix.sigma_m", &range);
    refused(&format!("{head}sigma_c = [[0, 1.29], [1, 1.3]]"), "uncertainty.random_matrix.sigma_c[1]", &range);
    accepted(&format!("{head}sigma_m = 1.2\nsigma_c = 1.29\nsigma_e = 0"));
    // The arm's germs are 2x2: sigma < sqrt(3).
    let arm = "[mechanism]\nkind = \"arm2r\"\n[uncertainty.random_matrix]\nensemble = \"mean_matched\"\n";
    accepted(&format!("{arm}sigma_m = 1.7"));
    refused(&format!("{arm}sigma_m = 1.74"), "uncertainty.random_matrix.sigma_m", &["0 <= sigma < 1.7321"]);
}

#[test]
fn sigma_max_must_lie_in_the_ensembles_range() {
    let field = "uncertainty.calibration.sigma_max";
    refused("[uncertainty.calibration]\nsigma_max = 1.0", field, &["0 < sigma_max < 1.0000", "optimal"]);
    refused("[uncertainty.calibration]\nsigma_max = 0", field, &["0 < sigma_max < 1.0000"]);
    let mm = "[uncertainty.random_matrix]\nensemble = \"mean_matched\"\n[uncertainty.calibration]\n";
    accepted(&format!("{mm}sigma_max = 1.2"));
    refused(&format!("{mm}sigma_max = 1.3"), field, &["0 < sigma_max < 1.2910", "mean_matched"]);
}

#[test]
fn sigma_tables_must_increase_strictly_in_t() {
    let head = "[uncertainty.random_matrix]\n";
    refused(
        &format!("{head}sigma_c = [[0, 0.1], [1, 0.2], [1, 0.3]]"),
        "uncertainty.random_matrix.sigma_c[2]",
        &["strictly increasing", "got 1 after 1"],
    );
    refused(
        &format!("{head}sigma_m = [[1, 0.1], [0.5, 0.2]]"),
        "uncertainty.random_matrix.sigma_m[1]",
        &["strictly increasing", "got 0.5 after 1"],
    );
    refused(&format!("{head}sigma_e = []"), "uncertainty.random_matrix.sigma_e", &["at least one [t, sigma] row"]);
    accepted(&format!("{head}sigma_e = [[-1, 0.1], [0, 0.2], [0.5, 0.2]]"));
}

#[test]
fn table_rows_must_be_pairs() {
    let err = Study::from_toml("[uncertainty.random_matrix]\nsigma_c = [[0, 0.1, 0.2]]").expect_err("a row of three");
    assert!(err.to_string().contains("[t, sigma]"), "{err}");
    let err = Study::from_toml("[uncertainty.random_matrix]\nsigma_c = \"calibrate\"").expect_err("a misspelling");
    assert!(err.to_string().contains("calibrated"), "{err}");
}

#[test]
fn gains_must_not_be_negative() {
    refused("[task]\nkp = [15, -1, 15, 15]", "task.kp[1]", &["must be >= 0", "-1"]);
    // A number given once is refused once, under the field the study wrote.
    refused("[task]\nkd = -5", "task.kd", &["must be >= 0", "-5"]);
    accepted("[task]\nkp = 0\nkd = [0, 1, 2, 3]");
}

#[test]
fn poses_must_let_every_limb_close() {
    let cannot = ["cannot reach this pose", "a limb cannot close"];
    refused("[task]\nz0 = [2, 2, 0, 0]", "task.z0", &cannot);
    refused("[task]\nz_end = [1.5, 0.3, 0, 0.05]", "task.z_end", &cannot);
    // The check uses the overridden nominal robot: short links reach neither default pose.
    let errors = refusals("[mechanism.parameters]\nl2 = 0.1");
    assert_refused(&errors, &["task.z0", "task.z_end"], &cannot);
    // Limb 2 (base at the origin, pivot at 210 degrees on the platform) fully
    // stretched towards (1, 1): a fold, refused like an open loop. Limbs 1
    // and 3 close there.
    let reach = (0.5 + 0.6) / 2f64.sqrt();
    let beta = 210f64.to_radians();
    let (x, y) = (reach - 0.107 * beta.cos(), reach - 0.107 * beta.sin());
    refused(&format!("[task]\nz_end = [{x}, {y}, 0, 0.05]"), "task.z_end", &cannot);
}

#[test]
fn durations_must_be_positive() {
    refused("[task]\nduration = 0", "task.duration", &["must be > 0 s"]);
    // A step reference has no duration.
    assert_eq!(accepted("[task]\ntrajectory = \"step\"").task.trajectory, Trajectory::Step);
}

#[test]
fn unknown_choices_are_refused_with_the_allowed_values() {
    refused("[mechanism]\nkind = \"scara\"", "mechanism.kind", &["\"scara\"", "allowed: prrr3, arm2r"]);
    refused(
        "[uncertainty]\nmodel = \"bayes\"",
        "uncertainty.model",
        &["allowed: nominal, parametric, random_matrix, compare"],
    );
    refused(
        "[uncertainty.random_matrix]\nensemble = \"goe\"",
        "uncertainty.random_matrix.ensemble",
        &["allowed: optimal, mean_matched"],
    );
    refused(
        "[uncertainty.parametric]\nresample = \"never\"",
        "uncertainty.parametric.resample",
        &["allowed: every_step, once_per_sample"],
    );
    refused("[task]\ntrajectory = \"cubic\"", "task.trajectory", &["allowed: quintic, step"]);
}

#[test]
fn unknown_fields_are_parse_errors_that_name_the_field() {
    for (text, name) in [
        ("sample = 10", "sample"),
        ("[task]\nspeed = 1", "speed"),
        ("[mechanism]\nname = \"prrr3\"", "name"),
        ("[uncertainty.random_matrix]\nsigma = 0.1", "sigma"),
        ("[uncertainty.calibration]\nsigma_min = 0.1", "sigma_min"),
        ("[uncertainty.parametric]\nredraws = 3", "redraws"),
        ("[controller]\nkp = 1", "controller"),
    ] {
        let err = Study::from_toml(text).expect_err(text);
        let message = err.to_string();
        assert!(message.contains(&format!("unknown field `{name}`")), "{text}: {message}");
    }
}

#[test]
fn unknown_parameter_names_are_refused_with_the_allowed_names() {
    refused(
        "[mechanism.parameters]\nl3 = 0.5",
        "mechanism.parameters.l3",
        &["unknown parameter of prrr3", "allowed: l1, l2, m1, m2, a1, a2, r, beta, elbow, m_p, m_delta, alpha"],
    );
    refused(
        "[uncertainty.parametric.std]\nmass = 0.1",
        "uncertainty.parametric.std.mass",
        &["unknown parameter of prrr3"],
    );
    // Names belong to one mechanism: the arm has `l`, not `l1`.
    refused(
        "[mechanism]\nkind = \"arm2r\"\n[mechanism.parameters]\nl1 = 0.5",
        "mechanism.parameters.l1",
        &["unknown parameter of arm2r", "allowed: l, m, a, k_link"],
    );
}

#[test]
fn vectors_must_have_the_right_length() {
    refused("[task]\nz0 = [0.3, 0.3, 0]", "task.z0", &["must have 4 values (got 3)"]);
    refused("[task]\nz_end = [0.4, 0.4, 0, 0.05, 0]", "task.z_end", &["must have 4 values (got 5)"]);
    refused("[task]\nkp = [15, 15]", "task.kp", &["must have 4 values (got 2)"]);
    refused("[task]\nkd = []", "task.kd", &["must have 4 values (got 0)"]);
    refused("[mechanism.parameters]\nl1 = [0.5, 0.5]", "mechanism.parameters.l1", &["must have 3 values (got 2)"]);
    refused(
        "[uncertainty.parametric.std]\ngp = [0.01]",
        "uncertainty.parametric.std.gp",
        &["must have 2 values (got 1)"],
    );
    // The arm has two coordinates.
    refused(
        "[mechanism]\nkind = \"arm2r\"\n[task]\nz0 = [0.3, 0.3, 0, 0.05]",
        "task.z0",
        &["must have 2 values (got 4)"],
    );
}

#[test]
fn parameters_must_stay_in_their_domain() {
    refused("[mechanism.parameters]\nm1 = [0.1, 0, 0.1]", "mechanism.parameters.m1[1]", &["must be > 0 kg"]);
    // Reachability is only judged on a valid robot: the zero link alone is refused.
    let errors = refusals("[mechanism.parameters]\nl1 = [0.5, 0, 0.5]");
    assert_refused(&errors, &["mechanism.parameters.l1[1]"], &["must be > 0 m"]);
    refused("[mechanism.parameters]\nm_p = -1", "mechanism.parameters.m_p", &["must be > 0 kg"]);
    refused("[mechanism.parameters]\nelbow = [1, 1, 0]", "mechanism.parameters.elbow[2]", &["must be +1 or -1"]);
    refused("[uncertainty.parametric.std]\nalpha = -0.1", "uncertainty.parametric.std.alpha", &["must be >= 0 rad"]);
    // Any-signed parameters take any finite value.
    accepted("[mechanism.parameters]\nalpha = -0.2\ng2 = [-0.01, 0.01]");
}

#[test]
fn counts_must_be_within_their_ranges() {
    refused("window_steps = 0", "window_steps", &["between 1 and 100000"]);
    refused(
        "[uncertainty.parametric]\nmax_redraws = 1000001",
        "uncertainty.parametric.max_redraws",
        &["between 0 and 1000000"],
    );
    assert_eq!(accepted("[uncertainty.parametric]\nmax_redraws = 0").parametric.max_redraws, 0);
    let err = Study::from_toml("samples = -1").expect_err("a negative count");
    assert!(err.to_string().contains("samples"), "{err}");
}

#[test]
fn every_refusal_is_reported_at_once() {
    let text = "samples = 0\n[task]\ndt = -1\nkp = [1, 2]\n[uncertainty.random_matrix]\nsigma_m = 2\n";
    let errors = refusals(text);
    let fields: Vec<&str> = errors.iter().map(|e| e.field.as_str()).collect();
    assert_eq!(fields, ["samples", "task.dt", "task.kp", "uncertainty.random_matrix.sigma_m"]);
    let shown = InvalidStudy(errors).to_string();
    assert!(shown.starts_with("invalid study: samples: must be between 1 and"), "{shown}");
    assert!(shown.contains("; task.dt: must be > 0 s"), "{shown}");
}

#[test]
fn a_name_has_at_most_200_characters() {
    accepted(&format!("name = \"{}\"", "é".repeat(200)));
    refused(&format!("name = \"{}\"", "x".repeat(201)), "name", &["at most 200 characters", "got 201"]);
    // The 2.5 MB name that once made every listing fail.
    refused(&format!("name = \"{}\"", "x".repeat(2_500_000)), "name", &["at most 200"]);
}

#[test]
fn a_window_is_bounded_by_its_encoded_bytes_for_its_model() {
    use rmuq::plan::{bounds, window_bytes};
    // The paper's six metrics, then all twelve of the 3-(P)RRR's: the bound
    // counts the metrics a study reports.
    let six = "metrics = [\"e_x\", \"e_phi\", \"x_e\", \"y_e\", \"phi_e\", \"delta\"]\n";
    let cases = [
        (six, [("compare", 2_983), ("random_matrix", 4_382), ("parametric", 4_549), ("nominal", 8_867)]),
        ("", [("compare", 1_628), ("random_matrix", 2_414), ("parametric", 2_464), ("nominal", 4_860)]),
    ];
    for (metrics, bounds) in cases {
        for (model, most) in bounds {
            let text = |steps: u64| format!("{metrics}window_steps = {steps}\n[uncertainty]\nmodel = \"{model}\"\n");
            let plan = accepted(&text(most));
            assert!(window_bytes(plan.model, plan.metrics.len(), false, most) <= bounds::MAX_WINDOW_BYTES);
            let message = format!("at most {most} steps for the {model} model");
            refused(&text(most + 1), "window_steps", &["bytes", &message]);
        }
    }
    // The old step bound still holds on its own.
    refused("window_steps = 100001\n[uncertainty]\nmodel = \"nominal\"", "window_steps", &["between 1 and 100000"]);
}

#[test]
fn a_dispersion_table_has_at_most_2000_rows() {
    let table = |rows: usize| {
        let rows: Vec<String> = (0..rows).map(|i| format!("[{i}, 0.1]")).collect();
        format!(
            "[uncertainty]\nmodel = \"random_matrix\"\n[uncertainty.random_matrix]\nsigma_m = [{}]\n",
            rows.join(", ")
        )
    };
    accepted(&table(2_000));
    refused(&table(2_001), "uncertainty.random_matrix.sigma_m", &["at most 2000 rows", "got 2001"]);
}

#[test]
fn refusals_are_listed_up_to_50_then_counted_and_quote_at_most_64_characters() {
    let names: Vec<String> = (0..120).map(|i| format!("p{i:03} = 1")).collect();
    let errors = refusals(&format!("[mechanism.parameters]\n{}\n", names.join("\n")));
    assert_eq!(errors.len(), 51, "{errors:#?}");
    assert!(errors[..50].iter().all(|e| e.field.starts_with("mechanism.parameters.p")));
    assert_eq!(errors[50].field, "study");
    assert!(errors[50].message.contains("70 more refusals"), "{}", errors[50].message);
    let long = "k".repeat(5_000);
    let errors = refusals(&format!("[mechanism]\nkind = \"{long}\"\n[mechanism.parameters]\n{long} = 1\n"));
    assert!(errors.iter().all(|e| e.field.chars().count() <= 100 && e.message.chars().count() <= 200), "{errors:#?}");
}

const PLANAR2R: &str = include_str!("../../examples/robots/planar2r.urdf");

/// A study of the URDF form of the arm, with `rest` after its mechanism section.
fn planar2r(rest: &str) -> String {
    format!("[mechanism]\nkind = \"urdf\"\nurdf_text = '''{PLANAR2R}'''\n{rest}")
}

#[test]
fn a_refused_robot_is_not_judged_by_the_sizes_of_a_stand_in() {
    // Every value below is right for the two-joint arm and wrong for the
    // four-coordinate prrr3 (names, lengths, gravity, the mean-matched bound).
    let study = planar2r(
        "[task]\nq0 = [0, 1.2]\nq_end = [0.6, 0.8]\nkp = [20, 10]\ncontroller = \"computed_torque\"\n\
         [uncertainty.parametric.std]\n\"mass.link1\" = 0.1\n[uncertainty.parametric.dispersion]\nmasss = 0.1\n\
         [uncertainty.random_matrix]\nensemble = \"mean_matched\"\nsigma_m = 1.5\nsigma_g = 0.2\n\
         [uncertainty.calibration]\nsigma_max = 1.5\n",
    );
    assert_refused(&refusals(&study), &["uncertainty.parametric.dispersion.masss"], &["unknown dispersion"]);
}

#[test]
fn an_unknown_mechanism_is_not_judged_by_a_built_in_s_sizes() {
    let errors = refusals(
        "[mechanism]\nkind = \"scara\"\n[mechanism.parameters]\nl9 = [1, 2]\n[task]\nz0 = [0, 1]\nkd = [1, 2]\n\
         controller = \"pd_gravity\"\n[uncertainty.parametric.std]\nl9 = 1\n[uncertainty.random_matrix]\nsigma_g = 0.3\n",
    );
    assert_refused(&errors, &["mechanism.kind"], &["unknown value \"scara\""]);
}

#[test]
fn a_refused_robot_still_has_the_fields_of_any_robot_judged() {
    let study = planar2r(
        "[task]\nq0 = [0]\ndt = -1\ncontroller = \"lqr\"\n[uncertainty.parametric.dispersion]\nmasss = 0.1\n\
         [uncertainty.random_matrix]\nsigma_m = -0.5\n[uncertainty.calibration]\nsigma_max = 0\n",
    );
    let errors = refusals(&study);
    let fields: Vec<&str> = errors.iter().map(|e| e.field.as_str()).collect();
    assert_eq!(
        fields,
        [
            "uncertainty.parametric.dispersion.masss",
            "task.dt",
            "task.controller",
            "uncertainty.random_matrix.sigma_m",
            "uncertainty.calibration.sigma_max"
        ],
        "{errors:#?}"
    );
    assert!(errors[3].message.contains("must be >= 0 (got -0.5)"), "{}", errors[3].message);
    assert!(errors[4].message.contains("must be > 0 (got 0)"), "{}", errors[4].message);
}

#[test]
fn dotted_names_read_as_the_quoted_ones_in_every_map() {
    let task = "[task]\nq0 = [0, 1.2]\nq_end = [0.6, 0.8]\n";
    let dotted = planar2r(&format!(
        "[mechanism.parameters]\nmass.link1 = 1.1\ncom.link2.x = 0.26\n{task}\
         [uncertainty.parametric.std]\ninertia.link1 = 0.01\n[uncertainty.parametric.dispersion]\n\
         mass = 0.1\norigin.elbow = 0.002\n"
    ));
    let quoted = planar2r(&format!(
        "[mechanism.parameters]\n\"mass.link1\" = 1.1\n\"com.link2.x\" = 0.26\n{task}\
         [uncertainty.parametric.std]\n\"inertia.link1\" = 0.01\n[uncertainty.parametric.dispersion]\n\
         mass = 0.1\n\"origin.elbow\" = 0.002\n"
    ));
    assert_eq!(parse(&dotted), parse(&quoted));
    assert_eq!(parse(&dotted).to_toml(), parse(&quoted).to_toml());
    let plan = accepted(&dotted);
    assert_eq!(plan, accepted(&quoted));
    let study = plan.study();
    assert_eq!(study.uncertainty.parametric.dispersion["origin.elbow"], 0.002);
    // The study a plan gives back writes quoted keys, and reads back to itself.
    assert!(study.to_toml().contains("\"origin.elbow\" = 0.002"), "{}", study.to_toml());
    assert_eq!(parse(&study.to_toml()), study);
}

#[test]
fn a_name_given_both_dotted_and_quoted_is_refused() {
    let err = Study::from_toml("[uncertainty.parametric.dispersion]\n\"mass.link1\" = 0.1\nmass.link1 = 0.2\n")
        .expect_err("the same name twice");
    assert!(err.to_string().contains("`mass.link1` is given twice"), "{err}");
}
