//! URDF robots through the engine (docs/model.md, "Serial robots (URDF)"):
//! the URDF form of the built-in arm runs as the arm does, the laws and the
//! gravity term act as their equations say, calibration measures the four
//! dispersions, and a URDF study is as deterministic as a built-in one.

use rmuq::mechanism::{Mechanism, PLANAR_METRICS};
use rmuq::plan::Controller;
use rmuq::report::{write_schedule, write_stats};
use rmuq::rng::{self, Purpose};
use rmuq::serial::{Chain, Dispersions, Robot};
use rmuq::stats::{SigmaStep, StepStats, TracePoint};
use rmuq::{Limits, Plan, RunOptions, Series, Simd, Study, Window};

const PLANAR2R: &str = include_str!("../../examples/robots/planar2r.urdf");
const PANDA: &str = include_str!("../../examples/robots/panda.urdf");
const PANDA_TASK: &str = "q0 = [0, -0.3, 0, -2.2, 0, 2.0, 0.8]\nq_end = [0.6, 0.2, -0.4, -1.6, 0.3, 1.9, 0.4]\n";
/// Gains for the Panda's very different joints: its wrist is light (the
/// smallest eigenvalue of M is about 0.005 kg m²), and the integrator's
/// explicit damping needs every eigenvalue of dt M^-1 Kd below 2 (these
/// give at most 0.96 along the task).
const PANDA_GAINS: &str = "kp = [50, 50, 30, 15, 3, 3, 1]\nkd = [6, 6, 3, 1.5, 0.3, 0.3, 0.1]\n";

fn plan(text: &str) -> Plan {
    let study = Study::from_toml(text).unwrap_or_else(|e| panic!("parses: {e}\n{text}"));
    rmuq::validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("valid: {e}"))
}

/// A study of the URDF `urdf` with the TOML `rest` after its mechanism
/// section (the top-level keys of `rest`, before its first table, first).
fn urdf_study(urdf: &str, mechanism: &str, rest: &str) -> String {
    let (top, tables) = rest.find('[').map_or((rest, ""), |i| rest.split_at(i));
    format!("{top}\n[mechanism]\nkind = \"urdf\"\nurdf_text = '''{urdf}'''\n{mechanism}\n{tables}")
}

struct Run {
    windows: Vec<Window>,
    plan: Plan,
}

fn run(plan: Plan, threads: usize, trace: usize) -> Run {
    let pool = rmuq::thread_pool(threads);
    let mut windows = Vec::new();
    let options = RunOptions { trace, simd: Simd::from_env(), fault: None };
    rmuq::run(&plan, &pool, &Default::default(), &options, &mut |w| windows.push(w)).expect("not cancelled");
    Run { windows, plan }
}

impl Run {
    fn steps(&self) -> impl Iterator<Item = &StepStats> {
        self.windows.iter().flat_map(|w| &w.steps)
    }

    fn trace(&self, series: Series, j: u64) -> Vec<Option<Vec<f64>>> {
        let points: Vec<&TracePoint> =
            self.windows.iter().flat_map(|w| &w.traces).filter(|p| p.series == series && p.sample == j).collect();
        points.iter().map(|p| p.values.clone()).collect()
    }

    fn sigmas(&self) -> Vec<SigmaStep> {
        self.steps().map(|s| s.sigma.expect("the random-matrix series runs")).collect()
    }

    fn files(&self) -> (Vec<u8>, Vec<u8>) {
        let (mut stats, mut schedule) = (Vec::new(), Vec::new());
        for w in &self.windows {
            write_stats(&mut stats, &self.plan.metrics, w).unwrap();
            write_schedule(&mut schedule, w).unwrap();
        }
        (stats, schedule)
    }
}

/// The built-in arm and its URDF form, gravity off and the paper's law, run
/// the same nominal and random-matrix samples (the same germs from the same
/// streams) to rounding. What differs: M and C come from different
/// algorithms (closed form against the composite rigid body and Echeandia-
/// Wensing passes), so they agree to about 1e-16 relative, and the closed
/// loop carries that rounding along; the metrics are the arm's planar ones
/// against the URDF robot's e_q, e_x, q_1, q_2; and the parametric model is
/// not compared, since the two tables perturb different parameters (lengths
/// against masses, centres of mass, inertias and joint origins).
#[test]
fn the_urdf_arm_runs_as_the_built_in_arm() {
    let common = "samples = 24\nseed = 5\n";
    let rest = "[uncertainty]\nmodel = \"random_matrix\"\n[uncertainty.random_matrix]\n\
                sigma_m = 0.3\nsigma_c = 0.4\nsigma_e = 0.2\n";
    // The same integrator as the built-in (a URDF robot's default is the implicit step).
    let task = "[task]\nq0 = [0.0, 1.2]\nq_end = [0.6, 0.8]\nt_end = 4\nintegrator = \"semi_implicit_euler\"\n";
    let arm = run(plan(&format!("{common}[mechanism]\nkind = \"arm2r\"\n{task}{rest}")), 2, 24);
    let gravity_off = "gravity = [0, 0, 0]";
    let urdf = run(
        plan(&format!(
            "{common}{}",
            urdf_study(PLANAR2R, gravity_off, &format!("{task}controller = \"pd\"\n{rest}sigma_g = 0\n"))
        )),
        2,
        24,
    );
    assert_eq!(urdf.plan.task.controller, Controller::Pd);
    assert_eq!(urdf.plan.metrics[..4], ["e_q", "e_x", "q_1", "q_2"]);
    let (arm_e_x, arm_phi) = (0, PLANAR_METRICS.iter().position(|m| *m == "phi_e").unwrap());
    let mut compared = 0;
    for series in [Series::Nominal, Series::RandomMatrix] {
        let samples = if series == Series::Nominal { 1 } else { 24 };
        for j in 0..samples {
            let (a, u) = (arm.trace(series, j), urdf.trace(series, j));
            assert_eq!(a.len(), 801);
            assert_eq!(a.len(), u.len());
            for (k, (a, u)) in a.iter().zip(&u).enumerate() {
                let (Some(a), Some(u)) = (a, u) else {
                    assert_eq!(a.is_some(), u.is_some(), "{series:?} sample {j} is lost in both or neither, step {k}");
                    continue;
                };
                let e_x = (a[arm_e_x] - u[1]).abs();
                let phi = (a[arm_phi] - (u[2] + u[3])).abs();
                assert!(e_x <= 1e-9 && phi <= 1e-9, "{series:?} sample {j} step {k}: e_x {e_x:e}, phi {phi:e}");
                compared += 1;
            }
        }
    }
    assert!(compared > 20 * 801, "most samples run the whole task ({compared} sample-steps compared)");
}

#[test]
fn pd_gravity_holds_a_pendulum_that_pd_lets_sag() {
    // The Panda at rest at q0 with the reference held there: without the
    // gravity term, PD must sag until Kp e balances g; with it, nothing moves.
    let hold = "[task]\nq0 = [0, -0.3, 0, -2.2, 0, 2.0, 0.8]\nq_end = [0, -0.3, 0, -2.2, 0, 2.0, 0.8]\n\
                t_end = 1\n";
    let error = |controller: &str| {
        let r = run(plan(&urdf_study(PANDA, "", &format!("{hold}{PANDA_GAINS}controller = \"{controller}\"\n"))), 1, 0);
        let last = r.steps().last().unwrap().series[0].stats.clone().unwrap();
        last.metrics[0].mean
    };
    let (pd, pd_gravity, computed) = (error("pd"), error("pd_gravity"), error("computed_torque"));
    assert!(pd > 1e-2, "PD alone sags under gravity (e_q = {pd})");
    assert!(pd_gravity < 1e-9 && computed < 1e-9, "the nominal gravity term holds it: {pd_gravity:e}, {computed:e}");
}

#[test]
fn computed_torque_tracks_the_quintic_far_closer_than_pd_with_gravity() {
    // With the nominal model, computed torque makes the error obey
    // edd + Kd ed + Kp e = 0 from e = 0: what is left is the integrator's
    // O(dt) lag behind the reference, far below what PD with gravity leaves.
    // (The paper's semi-implicit step: the implicit one damps the error
    // dynamics by O(dt) too, which would measure the step, not the law.)
    let task = format!("[task]\n{PANDA_TASK}{PANDA_GAINS}t_end = 3\nintegrator = \"semi_implicit_euler\"\n");
    let (q0, q_end) = ([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8], [0.6, 0.2, -0.4, -1.6, 0.3, 1.9, 0.4]);
    let worst = |controller: &str| {
        let r = run(plan(&urdf_study(PANDA, "", &format!("{task}controller = \"{controller}\"\n"))), 1, 1);
        let trace = r.trace(Series::Nominal, 0);
        assert_eq!(trace.len(), 601);
        let mut worst = 0.0f64;
        for (k, values) in trace.iter().enumerate() {
            let values = values.as_ref().expect("the nominal robot runs the whole task");
            let s = k as f64 * 0.005 / 3.0;
            let shape = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            for i in 0..7 {
                let reference = q0[i] + (q_end[i] - q0[i]) * shape;
                worst = worst.max((values[2 + i] - reference).abs());
            }
        }
        worst
    };
    let (ct, pdg) = (worst("computed_torque"), worst("pd_gravity"));
    assert!(ct < 0.05 * pdg, "computed torque {ct} rad against PD with gravity {pdg} rad");
}

/// Calibration at the first step (the robot at rest at q0, so C~ = 0) of the
/// Panda, against an independent estimate from the chain's own parameter
/// table, drawn with other streams: the two dispersions of g agree within
/// 5 standard errors of both estimates (the standard error of the mean of
/// the per-draw squared deviations, from the independent draws).
#[test]
fn calibration_measures_the_four_dispersions() {
    let draws = 2000;
    let text = urdf_study(
        PANDA,
        "",
        &format!(
            "samples = 2\n[task]\n{PANDA_TASK}t_end = 0.01\n[uncertainty]\nmodel = \"random_matrix\"\n\
             [uncertainty.calibration]\nsamples = {draws}\nsigma_max = 0.99\n"
        ),
    );
    let r = run(plan(&text), 2, 0);
    let sigma = r.sigmas()[0];
    let sigma_g = sigma.sigma_g.expect("a URDF robot has a gravity dispersion");
    assert_eq!(sigma.sigma_c, 0.0, "at rest C~ = 0, and the dispersion of a zero mean is 0");
    assert_eq!(sigma.sigma_e, 0.0, "B = I is not a random parameter");
    assert!(sigma.sigma_m > 0.0 && sigma_g > 0.0);
    // The independent estimate.
    let chain = Chain::from_urdf(PANDA, None, None).unwrap();
    let table = chain.parameters(&Dispersions::default()).unwrap();
    let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
    let mut rng = rng::stream(&rng::key(991, Purpose::Calibration), 0, 0);
    let normal = rmuq::normal::Normal::new();
    let mut gs: Vec<Vec<f64>> = Vec::new();
    while gs.len() < 4 * draws {
        let values: Vec<f64> = table.iter().map(|p| p.nominal + p.std * normal.draw(&mut rng)).collect();
        let Ok(drawn) = chain.with_values(&values) else { continue };
        let robot = Robot::new(&drawn, nalgebra::Vector3::new(0.0, 0.0, -9.81)).unwrap();
        gs.push(robot.evaluate(&q0, &[0.0; 7]).unwrap().g.iter().copied().collect());
    }
    let n = gs.len() as f64;
    let mean: Vec<f64> = (0..7).map(|i| gs.iter().map(|g| g[i]).sum::<f64>() / n).collect();
    let scale: f64 = mean.iter().map(|x| x * x).sum();
    let d: Vec<f64> =
        gs.iter().map(|g| g.iter().zip(&mean).map(|(x, m)| (x - m) * (x - m)).sum::<f64>() / scale).collect();
    let want = d.iter().sum::<f64>() / n;
    let sd = (d.iter().map(|x| (x - want) * (x - want)).sum::<f64>() / (n - 1.0)).sqrt();
    // Standard errors of sigma^2 from the engine's draws and from these.
    let se = sd * (1.0 / draws as f64 + 1.0 / n).sqrt();
    let got = sigma_g * sigma_g;
    assert!((got - want).abs() <= 5.0 * se, "sigma_g^2 = {got} against {want} (5 se = {})", 5.0 * se);
}

#[test]
fn the_schedule_carries_sigma_g_and_its_germ_moves_the_random_matrix_series() {
    let text = |sigma_g: &str| {
        urdf_study(
            PANDA,
            "",
            &format!(
                "samples = 16\n[task]\n{PANDA_TASK}t_end = 0.5\n{PANDA_GAINS}[uncertainty]\n\
                 model = \"random_matrix\"\n[uncertainty.random_matrix]\nsigma_m = 0.1\nsigma_c = 0.1\n\
                 sigma_e = 0.1\nsigma_g = {sigma_g}\n"
            ),
        )
    };
    let (none, some) = (run(plan(&text("0")), 2, 0), run(plan(&text("0.3")), 2, 0));
    assert!(none.sigmas().iter().all(|s| s.sigma_g == Some(0.0)));
    assert!(some.sigmas().iter().all(|s| s.sigma_g == Some(0.3)));
    let (a, b) = (none.files(), some.files());
    assert!(String::from_utf8(b.1.clone()).unwrap().lines().all(|l| l.split(',').count() == 7));
    // The M, C, E germs come first from each stream, so only the gravity germ differs.
    assert_ne!(a.0, b.0, "the gravity germ changes the random-matrix series");
    let nominal = |f: &[u8]| {
        String::from_utf8(f.to_vec())
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("nominal"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(nominal(&a.0), nominal(&b.0), "and leaves the nominal series alone");
}

#[test]
fn a_urdf_study_gives_the_same_bytes_on_any_number_of_threads() {
    let text = urdf_study(
        PANDA,
        "",
        &format!(
            "samples = 21\nseed = 3\nwindow_steps = 7\n[task]\n{PANDA_TASK}t_end = 0.15\n{PANDA_GAINS}\
             [uncertainty]\nmodel = \"compare\"\n[uncertainty.calibration]\nsamples = 9\n"
        ),
    );
    let one = run(plan(&text), 1, 0).files();
    let three = run(plan(&text), 3, 0).files();
    assert!(one.0.len() > 1000 && !one.1.is_empty());
    assert!(one == three, "stats.csv or schedule.csv depends on the thread count");
}

#[test]
fn a_urdf_plan_gives_back_a_study_that_validates_to_itself() {
    let text = urdf_study(
        PLANAR2R,
        "gravity = [0, -9.81, 0]\ngear = [2, 1]\n",
        "[task]\nq0 = [0, 1.2]\nq_end = [0.6, 0.8]\n[uncertainty.parametric.dispersion]\nmass = 0.1\n\"com.link2\" = 0.01\n",
    );
    let first = plan(&text);
    let again = rmuq::validate(&Study::from_toml(&first.study().to_toml()).unwrap(), &Limits::default()).unwrap();
    assert_eq!(first, again);
    assert_eq!(first.mechanism.coordinates(), ["shoulder (rad)", "elbow (rad)"]);
}

/// The refused field of `text`'s refusals that contains every `parts`.
fn refused(text: &str, field: &str, parts: &[&str]) {
    let study = Study::from_toml(text).unwrap_or_else(|e| panic!("parses: {e}"));
    let errors = rmuq::validate(&study, &Limits::default()).expect_err("refused").0;
    assert!(
        errors.iter().any(|e| e.field == field && parts.iter().all(|p| e.message.contains(p))),
        "no refusal of {field} with {parts:?}: {errors:?}"
    );
}

#[test]
fn each_urdf_field_is_refused_by_name() {
    let task = "[task]\nq0 = [0, 1.2]\nq_end = [0.6, 0.8]\n";
    let arm = |mechanism: &str, rest: &str| urdf_study(PLANAR2R, mechanism, &format!("{task}{rest}"));
    refused("[mechanism]\nkind = \"urdf\"\n", "mechanism.urdf", &["needs its file"]);
    let big = format!("<robot name=\"r\">{}</robot>", " ".repeat(rmuq::plan::bounds::MAX_URDF_BYTES));
    refused(&urdf_study(&big, "", ""), "mechanism.urdf", &["bytes; at most 131072"]);
    refused(&urdf_study("<robot", "", ""), "mechanism.urdf", &["cannot read the URDF"]);
    let bad_mass = PLANAR2R.replacen("<mass value=\"1\"/>", "<mass value=\"-1\"/>", 1);
    refused(&urdf_study(&bad_mass, "", task), "mechanism.urdf", &["link1"]);
    refused(&arm("base_link = \"nowhere\"", ""), "mechanism.base_link", &["nowhere"]);
    refused(&arm("tip_link = \"nowhere\"", ""), "mechanism.tip_link", &["nowhere"]);
    let branched = PLANAR2R.replace(
        "<link name=\"tool\"/>",
        "<link name=\"tool\"/><joint name=\"cam\" type=\"fixed\"><parent link=\"link1\"/><child link=\"camera\"/></joint><link name=\"camera\"/>",
    );
    refused(&urdf_study(&branched, "", task), "mechanism.tip_link", &["choose one with mechanism.tip_link"]);
    refused(&arm("gravity = [0, 9.81]", ""), "mechanism.gravity", &["must have 3 values"]);
    refused(&arm("gear = [1, 2, 3]", ""), "mechanism.gear", &["must have 2 values"]);
    refused(&arm("gear = [1, 0]", ""), "mechanism.gear[1]", &["> 0"]);
    refused(&arm("[mechanism.parameters]\n\"mass.link1\" = -1", ""), "mechanism.parameters.mass.link1", &["> 0"]);
    refused(&arm("[mechanism.parameters]\n\"inertia.link1\" = 0", ""), "mechanism.parameters.inertia.link1", &["> 0"]);
    refused(
        &urdf_study(PLANAR2R, "", "[task]\nq_end = [0.6, 0.8]\n"),
        "task.q0",
        &["required", "shoulder (rad), elbow (rad)"],
    );
    refused(
        &urdf_study(PLANAR2R, "", "[task]\nq0 = [0, 1, 2]\nq_end = [0.6, 0.8]\n"),
        "task.q0",
        &["must have 2 values"],
    );
    refused(&arm("", "kp = [1, 2, 3]\n"), "task.kp", &["must have 2 values"]);
    refused(&arm("", "controller = \"lqr\"\n"), "task.controller", &["allowed: pd, pd_gravity, computed_torque"]);
    let limited =
        urdf_study(PANDA, "", "[task]\nq0 = [0, -0.3, 0, -2.2, 0, 2.0, 0.8]\nq_end = [0, 0, 0, 0, 0, 0, 0]\n");
    refused(&limited, "task.q_end", &["panda_joint4", "outside its limits"]);
    refused(
        &arm("", "[uncertainty.parametric.dispersion]\nmasss = 0.1\n"),
        "uncertainty.parametric.dispersion.masss",
        &["unknown"],
    );
    refused(
        &arm("", "[uncertainty.parametric.dispersion]\nmass = -0.1\n"),
        "uncertainty.parametric.dispersion.mass",
        &[">= 0"],
    );
    refused(
        &arm("", "[uncertainty.parametric.dispersion]\n\"mass.nolink\" = 0.1\n"),
        "uncertainty.parametric.dispersion.mass.nolink",
        &["names no body"],
    );
    refused(
        &arm("", "[uncertainty.random_matrix]\nsigma_g = 1.5\n"),
        "uncertainty.random_matrix.sigma_g",
        &["0 <= sigma < 1"],
    );
    // The built-ins: no gravity, the paper's law, no URDF fields.
    refused(
        "[mechanism]\nkind = \"arm2r\"\n[uncertainty.random_matrix]\nsigma_g = 0.1\n",
        "uncertainty.random_matrix.sigma_g",
        &["has no gravity", "only 0"],
    );
    refused("[task]\ncontroller = \"pd_gravity\"\n", "task.controller", &["prrr3", "allowed: pd"]);
    refused(
        "[mechanism]\nkind = \"arm2r\"\ngravity = [0, 0, -9.81]\n",
        "mechanism.gravity",
        &["only to mechanism.kind = \"urdf\""],
    );
    refused("[uncertainty.parametric.dispersion]\nmass = 0.1\n", "uncertainty.parametric.dispersion", &["only to"]);
    // And what they accept, unchanged.
    let built_in = plan("[mechanism]\nkind = \"arm2r\"\n[uncertainty.random_matrix]\nsigma_g = 0\n");
    assert_eq!(built_in.random_matrix.sigma_g, None);
    assert_eq!(built_in.task.controller, Controller::Pd);
}

/// A number given once, broadcast to every joint, is refused once under the
/// field the study wrote (`task.kp`), not once per joint (`task.kp[0]` ...
/// `task.kp[6]`); a list's values are still refused one by one.
#[test]
fn a_number_given_once_is_refused_once_under_its_field() {
    let panda = |task: &str, mechanism: &str| urdf_study(PANDA, mechanism, &format!("[task]\n{PANDA_TASK}{task}"));
    let cases = [
        (panda("kp = -1\n", ""), "task.kp"),
        (panda("kd = -1\n", ""), "task.kd"),
        (panda("kp = nan\n", ""), "task.kp"),
        (panda("torque_limit = -1\n", ""), "task.torque_limit"),
        (panda("", "damping = -1"), "mechanism.damping"),
        (panda("", "gear = 0"), "mechanism.gear"),
        ("[mechanism.parameters]\nl1 = -1".to_string(), "mechanism.parameters.l1"),
        ("[uncertainty.parametric.std]\nl1 = -1".to_string(), "uncertainty.parametric.std.l1"),
    ];
    for (text, field) in cases {
        let study = Study::from_toml(&text).unwrap_or_else(|e| panic!("parses: {e}"));
        let errors = rmuq::validate(&study, &Limits::default()).expect_err("refused").0;
        let fields: Vec<&str> = errors.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(fields, [field], "{errors:?}");
    }
    let listed = urdf_study(PANDA, "", &format!("[task]\n{PANDA_TASK}kp = [1, -1, 1, 1, 1, -1, 1]\n"));
    let errors = rmuq::validate(&Study::from_toml(&listed).unwrap(), &Limits::default()).expect_err("refused").0;
    let fields: Vec<&str> = errors.iter().map(|e| e.field.as_str()).collect();
    assert_eq!(fields, ["task.kp[1]", "task.kp[5]"], "{errors:?}");
}
