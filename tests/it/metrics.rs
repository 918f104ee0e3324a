//! The metrics that show the uncertainty (docs/model.md section 6):
//! `dev_*` measures from the nominal sample, `track_*` from the reference
//! trajectory, `tau` and `tau_max` are the commanded torques; a study's
//! `metrics` list picks among them without changing a number.
//!
//! The checks are independent computations: the reference and the tip of a
//! planar two-link arm written out by hand, and the PD law evaluated on the
//! traced joint angles.

use rmuq::stats::{StepStats, TracePoint};
use rmuq::{Limits, Plan, RunOptions, Series, Simd, Study, Window};

/// A planar two-link arm as a vendor writes one: a base plate, a sensor
/// on the upper arm, viscous damping, effort limits, a tool flange. The
/// links are 0.4 m and 0.3 m, the tool 0.05 m beyond the elbow link, the
/// shoulder 0.1 m above the base plate; the joints turn about z, so gravity
/// loads no joint.
const ARM: &str = r#"<?xml version="1.0"?>
<robot name="bench_arm">
  <link name="base_plate">
    <inertial><mass value="2.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="base_plate"/><child link="upper_arm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="40" velocity="3"/>
    <dynamics damping="0.05" friction="0.0"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.016" iyz="0" izz="0.016"/>
    </inertial>
  </link>
  <joint name="imu_mount" type="fixed">
    <parent link="upper_arm"/><child link="imu"/><origin xyz="0.1 0 0.02" rpy="0 0 0"/>
  </joint>
  <link name="imu">
    <inertial><mass value="0.05"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="elbow_yaw" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="20" velocity="3"/>
    <dynamics damping="0.03"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="0.8"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="flange" type="fixed">
    <parent link="forearm"/><child link="tool0"/><origin xyz="0.35 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
"#;
const L1: f64 = 0.4;
/// The elbow link and the tool together.
const L2: f64 = 0.35;
const Q0: [f64; 2] = [0.2, 1.0];
const Q_END: [f64; 2] = [0.9, 0.5];
/// The default quintic's duration, s.
const DURATION: f64 = 3.0;
const KP: [f64; 2] = [15.0, 12.0];
const KD: [f64; 2] = [5.0, 4.0];
const GEAR: [f64; 2] = [2.0, 1.5];

/// A study of the arm with `top` (top-level keys), extra `task` keys and `rest` (tables).
fn arm_study(top: &str, task: &str, rest: &str) -> Plan {
    let text = format!(
        "{top}\n[mechanism]\nkind = \"urdf\"\ntip_link = \"tool0\"\ngear = {GEAR:?}\nurdf_text = '''{ARM}'''\n\
         [task]\nq0 = {Q0:?}\nq_end = {Q_END:?}\nt_end = 4\nkp = {KP:?}\nkd = {KD:?}\ncontroller = \"pd\"\n{task}\n{rest}"
    );
    plan(&text)
}

fn plan(text: &str) -> Plan {
    let study = Study::from_toml(text).unwrap_or_else(|e| panic!("parses: {e}\n{text}"));
    rmuq::validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("valid: {e}"))
}

fn run(plan: &Plan, threads: usize, trace: usize) -> Vec<Window> {
    let pool = rmuq::thread_pool(threads);
    let mut windows = Vec::new();
    let options = RunOptions { trace, simd: Simd::from_env(), fault: None };
    rmuq::run(plan, &pool, &Default::default(), &options, &mut |w| windows.push(w)).expect("not cancelled");
    windows
}

fn steps(windows: &[Window]) -> impl Iterator<Item = &StepStats> {
    windows.iter().flat_map(|w| &w.steps)
}

/// The traced values of the nominal sample, by step, as metric name to value.
fn nominal_trace(plan: &Plan, windows: &[Window]) -> Vec<Vec<(String, f64)>> {
    let points: Vec<&TracePoint> =
        windows.iter().flat_map(|w| &w.traces).filter(|p| p.series == Series::Nominal).collect();
    points
        .iter()
        .map(|p| {
            let values = p.values.as_ref().expect("the nominal sample runs the whole task");
            plan.metrics.iter().cloned().zip(values.iter().copied()).collect()
        })
        .collect()
}

fn value(step: &[(String, f64)], name: &str) -> f64 {
    step.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("{name} is reported")).1
}

/// The quintic reference at `t`, coordinates and rates, written out.
fn reference(t: f64) -> ([f64; 2], [f64; 2]) {
    if t >= DURATION {
        return (Q_END, [0.0; 2]);
    }
    let s = t / DURATION;
    let shape = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    let rate = s * s * (30.0 - 60.0 * s + 30.0 * s * s) / DURATION;
    (std::array::from_fn(|i| Q0[i] + (Q_END[i] - Q0[i]) * shape), std::array::from_fn(|i| (Q_END[i] - Q0[i]) * rate))
}

/// The tool's position in the plane of the arm (its height is the same at every pose).
fn tip(q: [f64; 2]) -> [f64; 2] {
    [L1 * q[0].cos() + L2 * (q[0] + q[1]).cos(), L1 * q[0].sin() + L2 * (q[0] + q[1]).sin()]
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[test]
fn the_arm_reports_its_metrics_in_order() {
    let plan = arm_study("", "", "");
    let names = ["e_q", "e_x", "q_1", "q_2", "track_q", "track_x", "dev_q", "dev_x", "tau", "tau_max"];
    assert_eq!(plan.metrics, names);
}

#[test]
fn the_nominal_series_deviates_from_itself_by_exactly_zero() {
    let urdf = arm_study(
        "samples = 24\nseed = 3",
        "",
        "[uncertainty]\nmodel = \"compare\"\n[uncertainty.calibration]\nsamples = 24",
    );
    let paper = plan(
        "samples = 24\nseed = 3\n[task]\nt_end = 1\n[uncertainty]\nmodel = \"compare\"\n\
         [uncertainty.calibration]\nsamples = 24",
    );
    for (plan, devs) in [(&urdf, ["dev_q", "dev_x"]), (&paper, ["dev_x", "dev_phi"])] {
        let windows = run(plan, 2, 0);
        let at: Vec<usize> = devs.iter().map(|d| plan.metrics.iter().position(|m| m == d).unwrap()).collect();
        let mut spread = [0.0_f64; 2];
        for step in steps(&windows) {
            for series in &step.series {
                let stats = series.stats.as_ref().expect("no series loses every sample");
                for (i, &m) in at.iter().enumerate() {
                    let s = &stats.metrics[m];
                    if series.series == Series::Nominal {
                        assert_eq!((s.mean.to_bits(), s.max.to_bits()), (0, 0), "{} at step {}", devs[i], step.step);
                    } else {
                        assert!(s.min >= 0.0);
                        spread[i] = spread[i].max(s.max);
                    }
                }
            }
        }
        assert!(spread.iter().all(|&s| s > 1e-6), "the uncertain series deviate ({spread:?})");
    }
}

#[test]
fn track_errors_are_the_distances_to_the_reference_at_each_step() {
    let plan = arm_study("", "", "");
    let trace = nominal_trace(&plan, &run(&plan, 1, 1));
    assert_eq!(trace.len(), plan.task.steps + 1);
    for (k, step) in trace.iter().enumerate() {
        let q = [value(step, "q_1"), value(step, "q_2")];
        let (q_ref, _) = reference(k as f64 * plan.task.dt);
        let track_q = distance(q, q_ref);
        let track_x = distance(tip(q), tip(q_ref));
        assert!((value(step, "track_q") - track_q).abs() <= 1e-14, "track_q at step {k}");
        assert!((value(step, "track_x") - track_x).abs() <= 1e-14, "track_x at step {k}");
        // And e_* still measure from the final pose.
        assert!((value(step, "e_x") - distance(tip(q), tip(Q_END))).abs() <= 1e-14, "e_x at step {k}");
    }
    // The arm lags the moving reference, then settles on it.
    let lag = trace.iter().map(|s| value(s, "track_q")).fold(0.0, f64::max);
    assert!(lag > 1e-3, "a PD law lags a moving reference ({lag:e})");
    assert!(value(trace.last().unwrap(), "track_q") < lag / 10.0);
}

#[test]
fn the_built_in_robots_track_the_reference_of_their_coordinates() {
    // The 3-(P)RRR's coordinates are its platform's pose: track_x and
    // track_phi are the distance and the turn from the reference pose.
    let plan = plan("[task]\nt_end = 2\n");
    let (z0, z_end) = (&plan.task.z0, &plan.task.z_end);
    let trace = nominal_trace(&plan, &run(&plan, 1, 1));
    for (k, step) in trace.iter().enumerate() {
        let t = k as f64 * plan.task.dt;
        let s = (t / DURATION).min(1.0);
        let shape = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let r: Vec<f64> = (0..4).map(|i| z0[i] + (z_end[i] - z0[i]) * shape).collect();
        let (x, y, phi) = (value(step, "x_e"), value(step, "y_e"), value(step, "phi_e"));
        assert!((value(step, "track_x") - distance([x, y], [r[0], r[1]])).abs() <= 1e-15, "track_x at step {k}");
        assert!((value(step, "track_phi") - (phi - r[2]).abs()).abs() <= 1e-15, "track_phi at step {k}");
    }
}

/// The joint rates the semi-implicit Euler step gives, from the traced
/// angles: `q_{k+1} = q_k + dt qd_{k+1}`, so `qd_k = (q_k - q_{k-1}) / dt`.
fn rates(q: &[[f64; 2]], dt: f64) -> Vec<[f64; 2]> {
    (0..q.len())
        .map(|k| if k == 0 { [0.0; 2] } else { std::array::from_fn(|i| (q[k][i] - q[k - 1][i]) / dt) })
        .collect()
}

/// The PD law's commanded torques at `(q, qd)` against the reference at
/// `t`: `E~ tau = Kp e + Kd ė` with `E~ = diag(gear)`, each clamped to `limit`.
fn pd_torques(q: [f64; 2], qd: [f64; 2], t: f64, limit: Option<[f64; 2]>) -> [f64; 2] {
    let (q_ref, qd_ref) = reference(t);
    std::array::from_fn(|i| {
        let tau = (KP[i] * (q_ref[i] - q[i]) + KD[i] * (qd_ref[i] - qd[i])) / GEAR[i];
        limit.map_or(tau, |l| tau.clamp(-l[i], l[i]))
    })
}

/// Checks the traced `tau` and `tau_max` of `plan` against `expected(k, q, qd)`.
fn check_torques(plan: &Plan, expected: impl Fn(usize, &[[f64; 2]], &[[f64; 2]]) -> Option<[f64; 2]>) -> f64 {
    let trace = nominal_trace(plan, &run(plan, 1, 1));
    let q: Vec<[f64; 2]> = trace.iter().map(|s| [value(s, "q_1"), value(s, "q_2")]).collect();
    let qd = rates(&q, plan.task.dt);
    let mut largest = 0.0_f64;
    for (k, step) in trace.iter().enumerate() {
        let Some(tau) = expected(k, &q, &qd) else { continue };
        let norm = (tau[0] * tau[0] + tau[1] * tau[1]).sqrt();
        let max = tau[0].abs().max(tau[1].abs());
        // The rates are differences of angles near 1 over dt: their rounding, times Kd, bounds the error.
        let tolerance = 1e-11 * (1.0 + norm);
        assert!((value(step, "tau") - norm).abs() <= tolerance, "tau at step {k}: {} vs {norm}", value(step, "tau"));
        assert!((value(step, "tau_max") - max).abs() <= tolerance, "tau_max at step {k}");
        largest = largest.max(max);
    }
    largest
}

#[test]
fn tau_is_the_torque_the_explicit_step_commands() {
    let plan = arm_study("", "integrator = \"semi_implicit_euler\"\ndt = 0.002", "");
    let dt = plan.task.dt;
    let largest = check_torques(&plan, |k, q, qd| Some(pd_torques(q[k], qd[k], k as f64 * dt, None)));
    assert!(largest > 0.01, "the law works ({largest})");
}

#[test]
fn tau_is_the_torque_the_implicit_step_commands_at_the_steps_end() {
    // The implicit step's gains act at the end of the step (docs/model.md):
    // its torque over step k is the law at (q_{k+1}, qd_{k+1}, t_{k+1}).
    let plan = arm_study("", "integrator = \"linear_implicit_euler\"", "");
    let dt = plan.task.dt;
    let largest = check_torques(&plan, |k, q, qd| {
        (k + 1 < q.len()).then(|| pd_torques(q[k + 1], qd[k + 1], (k + 1) as f64 * dt, None))
    });
    assert!(largest > 0.01, "the law works ({largest})");
}

#[test]
fn tau_is_held_at_the_torque_limit() {
    let limit = [1.5, 1.0];
    for integrator in ["semi_implicit_euler", "linear_implicit_euler"] {
        let task =
            format!("integrator = \"{integrator}\"\ndt = 0.002\ntorque_limit = {limit:?}\ntrajectory = \"step\"");
        let plan = arm_study("", &task, "");
        let trace = nominal_trace(&plan, &run(&plan, 1, 1));
        let held = trace.iter().filter(|s| value(s, "tau_max") == limit[0]).count();
        assert!(held > 0, "{integrator}: a step reference saturates the shoulder");
        assert!(trace.iter().all(|s| value(s, "tau_max") <= limit[0]), "{integrator}: no torque beyond its limit");
    }
    // With the explicit step the held torques are the law's, clamped.
    let plan =
        arm_study("", &format!("integrator = \"semi_implicit_euler\"\ndt = 0.002\ntorque_limit = {limit:?}"), "");
    let dt = plan.task.dt;
    check_torques(&plan, |k, q, qd| Some(pd_torques(q[k], qd[k], k as f64 * dt, Some(limit))));
}

#[test]
fn a_selection_reports_its_metrics_with_the_bits_of_the_full_run() {
    let study = |top: &str| {
        plan(&format!(
            "{top}\nsamples = 40\nseed = 8\n[task]\nt_end = 1\n[uncertainty]\nmodel = \"compare\"\n\
             [uncertainty.calibration]\nsamples = 40"
        ))
    };
    let all = study("");
    let some = study("metrics = [\"tau\", \"dev_x\", \"e_x\"]");
    assert_eq!(some.metrics, ["e_x", "dev_x", "tau"], "in the mechanism's order");
    let (a, b) = (run(&all, 2, 0), run(&some, 1, 0));
    let at: Vec<usize> = some.metrics.iter().map(|m| all.metrics.iter().position(|a| a == m).unwrap()).collect();
    let mut compared = 0;
    for (x, y) in steps(&a).zip(steps(&b)) {
        assert_eq!(x.sigma, y.sigma);
        for (s, t) in x.series.iter().zip(&y.series) {
            assert_eq!((s.n, s.lost, s.redraws), (t.n, t.lost, t.redraws));
            let (Some(s), Some(t)) = (&s.stats, &t.stats) else { continue };
            assert_eq!(t.metrics.len(), 3);
            for (i, &m) in at.iter().enumerate() {
                assert_eq!(format!("{:?}", s.metrics[m]), format!("{:?}", t.metrics[i]));
                compared += 1;
            }
            assert_eq!((s.cond_mean.to_bits(), s.cond_max.to_bits()), (t.cond_mean.to_bits(), t.cond_max.to_bits()));
        }
    }
    assert_eq!(compared, 201 * 3 * 3);
}

#[test]
fn a_selection_names_the_mechanisms_metrics_once() {
    let refusal = |metrics: &str| {
        let study = Study::from_toml(&format!("metrics = {metrics}\n")).unwrap();
        rmuq::validate(&study, &Limits::default()).unwrap_err().to_string()
    };
    let unknown = refusal("[\"e_x\", \"e_q\"]");
    assert!(unknown.contains("metrics[1]") && unknown.contains("unknown metric \"e_q\""), "{unknown}");
    assert!(unknown.contains("allowed: e_x, e_phi, x_e") && unknown.contains("tau_max"), "{unknown}");
    let twice = refusal("[\"tau\", \"tau\"]");
    assert!(twice.contains("metrics[1]") && twice.contains("a second time"), "{twice}");
    let none = refusal("[]");
    assert!(none.contains("metrics:") && none.contains("between 1 and 12 metrics (got 0)"), "{none}");
}
