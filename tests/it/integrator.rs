//! The two integrators (docs/model.md section 9): the linear implicit step
//! against backward Euler worked independently, its order against a
//! fine-step reference, the energy of an undamped pendulum, a light damped
//! wrist that only the implicit step holds, and the explicit step's
//! stability check before any work.

use rmuq::{Limits, Plan, Series, Study};

/// A vendor-shaped three-joint arm whose last joint is a light, damped
/// wrist (about 1e-4 kg m² about its axis, 2 N m s of damping: D/M = 2e4
/// 1/s, far beyond what the explicit step holds at dt = 5 ms).
const WRIST_ARM: &str = r#"<?xml version="1.0"?>
<robot name="wrist_arm">
  <link name="base_link">
    <visual><geometry><mesh filename="package://wrist_arm/meshes/base.dae"/></geometry></visual>
  </link>
  <joint name="shoulder_pan" type="revolute">
    <parent link="base_link"/><child link="upper_arm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="80" velocity="2.0"/>
    <dynamics damping="0.5" friction="0.1"/>
  </joint>
  <link name="upper_arm">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="2.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="40" velocity="2.5"/>
    <dynamics damping="0.3"/>
  </joint>
  <link name="forearm">
    <inertial><origin xyz="0.12 0 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/></inertial>
  </link>
  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/><child link="wrist"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="5" velocity="4.0"/>
    <dynamics damping="2.0" friction="0.05"/>
  </joint>
  <link name="wrist">
    <inertial><origin xyz="0.02 0 0" rpy="0 0 0"/><mass value="0.2"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1.5e-4" iyz="0" izz="1.5e-4"/></inertial>
  </link>
  <joint name="tool0_joint" type="fixed">
    <parent link="wrist"/><child link="tool0"/><origin xyz="0.05 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
"#;

/// One horizontal joint (about z, gravity along it: no gravity torque) of
/// inertia 0.05 kg m² about its axis and damping 0.4 N m s.
const ONE_JOINT: &str = r#"<robot name="one_joint">
  <link name="base"/>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="disc"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <dynamics damping="0.4"/>
  </joint>
  <link name="disc">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial>
  </link>
</robot>
"#;

/// A double pendulum swinging in the vertical x-z plane (axes along y),
/// each link a point-like mass m at a from its joint, of length L.
const M: f64 = 1.0;
const A: f64 = 0.2;
const L: f64 = 0.4;
const I_COM: f64 = 0.002;
const G: f64 = 9.81;

fn double_pendulum() -> String {
    let link = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0 0 {}" rpy="0 0 0"/><mass value="{M}"/>
            <inertia ixx="{I_COM}" ixy="0" ixz="0" iyy="{I_COM}" iyz="0" izz="{I_COM}"/></inertial></link>"#,
            -A
        )
    };
    format!(
        r#"<robot name="double_pendulum"><link name="world"/>
        <joint name="hip" type="continuous"><parent link="world"/><child link="upper"/>
          <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/></joint>
        {}
        <joint name="knee" type="continuous"><parent link="upper"/><child link="lower"/>
          <origin xyz="0 0 {}" rpy="0 0 0"/><axis xyz="0 1 0"/></joint>
        {}</robot>"#,
        link("upper"),
        -L,
        link("lower")
    )
}

fn study(urdf: &str, top: &str, task: &str) -> Study {
    full_study(top, urdf, "", task, "")
}

/// A URDF study: top-level keys, the robot and more of its section, the
/// task, and the tables after it.
fn full_study(top: &str, urdf: &str, mechanism: &str, task: &str, tables: &str) -> Study {
    let text = format!(
        "{top}\n[mechanism]\nkind = \"urdf\"\nurdf_text = '''{urdf}'''\n{mechanism}\n[task]\n{task}\n{tables}\n"
    );
    Study::from_toml(&text).unwrap_or_else(|e| panic!("parses: {e}\n{text}"))
}

const COMPARE: &str = "[uncertainty]\nmodel = \"compare\"\n[uncertainty.calibration]\nsamples = 8";

fn plan(study: &Study) -> Plan {
    rmuq::validate(study, &Limits::default()).unwrap_or_else(|e| panic!("valid: {e}"))
}

/// The nominal joint positions at every step (metrics `q_1 ..`).
fn nominal_joints(plan: &Plan) -> Vec<Vec<f64>> {
    let (windows, _) = rmuq::run_to_end(plan, &rmuq::thread_pool(1)).expect("runs");
    let first = plan.metrics.iter().position(|m| m == "q_1").expect("a URDF robot reports q_1");
    windows
        .iter()
        .flat_map(|w| &w.steps)
        .map(|step| {
            let nominal = step.series.iter().find(|s| s.series == Series::Nominal).expect("the nominal series");
            let stats = nominal.stats.as_ref().expect("the nominal sample is not lost");
            stats.metrics[first..].iter().map(|m| m.mean).collect()
        })
        .collect()
}

#[test]
fn the_implicit_step_is_backward_euler_on_a_linear_joint() {
    // Stiff and light against the step: explicit Euler would need dt < 2 I / (c + kd) = 8.3 ms
    // and dt² kp < 4 I - 2 dt (c + kd) I; dt = 20 ms holds neither.
    let (inertia, damping, kp, kd, dt) = (0.05, 0.4, 400.0, 8.0, 0.02);
    let task = format!(
        "q0 = [0.0]\nq_end = [1.0]\ntrajectory = \"step\"\nkp = {kp}\nkd = {kd}\ndt = {dt}\nt_end = 1.0\n\
         integrator = \"linear_implicit_euler\"\ncontroller = \"pd\""
    );
    let joints = nominal_joints(&plan(&study(ONE_JOINT, "", &task)));
    // Backward Euler of I qdd = -(c + kd) qd + kp (1 - q), solved by hand for the new rate.
    let (mut q, mut qd) = (0.0f64, 0.0f64);
    for (k, got) in joints.iter().enumerate() {
        assert!((got[0] - q).abs() <= 1e-12 * (1.0 + q.abs()), "step {k}: {} vs {q}", got[0]);
        let rate = (inertia * qd + dt * kp * (1.0 - q)) / (inertia + dt * (damping + kd) + dt * dt * kp);
        (qd, q) = (rate, q + dt * rate);
    }
    // A-stable: at a step far past the explicit bound the joint settles on its target.
    assert!((joints.last().unwrap()[0] - 1.0).abs() < 1e-3, "{:?}", joints.last());
}

#[test]
fn the_implicit_step_converges_at_first_order() {
    let urdf = double_pendulum();
    let at = |dt: f64| {
        let task = format!(
            "q0 = [0.6, -0.4]\nq_end = [0.2, 0.3]\nduration = 0.5\nkp = [30, 10]\nkd = [2, 0.5]\ndt = {dt}\n\
             t_end = 0.5\nintegrator = \"linear_implicit_euler\""
        );
        nominal_joints(&plan(&study(&urdf, "", &task))).last().cloned().unwrap()
    };
    // The reference: 64 times finer than the finest step compared.
    let reference = at(0.004 / 256.0);
    let error = |dt: f64| at(dt).iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let errors: Vec<f64> = [0.004, 0.002, 0.001].map(error).to_vec();
    for pair in errors.windows(2) {
        // First order: halving dt halves the error (the reference's own error, 1/64 of the
        // finest one's, moves the ratio by under 2 %).
        let ratio = pair[0] / pair[1];
        assert!((1.8..2.2).contains(&ratio), "errors {errors:?}: ratio {ratio}");
    }
}

/// The double pendulum's energy at joint positions `q` and rates `qd`
/// (angles from the downward vertical), worked out by hand.
fn pendulum_energy(q: &[f64], qd: &[f64]) -> f64 {
    let (c2, (w1, w2)) = (q[1].cos(), (qd[0], qd[1]));
    let i = I_COM;
    let m11 = 2.0 * i + M * A * A + M * (L * L + A * A + 2.0 * L * A * c2);
    let m12 = i + M * (A * A + L * A * c2);
    let m22 = i + M * A * A;
    let kinetic = 0.5 * (m11 * w1 * w1 + 2.0 * m12 * w1 * w2 + m22 * w2 * w2);
    let potential = -M * G * A * q[0].cos() - M * G * (L * q[0].cos() + A * (q[0] + q[1]).cos());
    kinetic + potential
}

/// The largest energy change over 2 s of the undamped, unactuated pendulum.
fn energy_drift(dt: f64) -> f64 {
    let task = format!(
        "q0 = [0.8, -0.5]\nq_end = [0.8, -0.5]\nkp = 0\nkd = 0\ncontroller = \"pd\"\ndt = {dt}\nt_end = 2.0\n\
         integrator = \"linear_implicit_euler\""
    );
    let q = nominal_joints(&plan(&study(&double_pendulum(), "", &task)));
    // The step moves q by dt times the new rate, so the rates are exact differences.
    let energies: Vec<f64> = q
        .windows(2)
        .map(|w| {
            let rate: Vec<f64> = w[1].iter().zip(&w[0]).map(|(b, a)| (b - a) / dt).collect();
            pendulum_energy(&w[1], &rate)
        })
        .collect();
    let start = pendulum_energy(&q[0], &[0.0, 0.0]);
    energies.iter().map(|e| (e - start).abs()).fold(0.0, f64::max)
}

#[test]
fn an_undamped_pendulum_keeps_its_energy_within_the_steps_first_order_error() {
    let swing = M * G * (L + 2.0 * A); // the scale of the energies exchanged
    let (coarse, fine) = (energy_drift(0.002), energy_drift(0.001));
    // Without gains or damping the step is symplectic Euler but for the frozen Coriolis
    // matrix: the energy error is of order dt and bounded, never a drift that grows.
    assert!(coarse < 0.02 * swing, "energy moved by {coarse} J of {swing} J at dt = 2 ms");
    let ratio = coarse / fine;
    assert!((1.5..2.6).contains(&ratio), "first order: {coarse} J at 2 ms, {fine} J at 1 ms");
}

const WRIST_TASK: &str =
    "q0 = [0.0, 0.5, 0.0]\nq_end = [0.4, 0.9, 0.5]\nduration = 0.5\nkp = [40, 20, 20]\nkd = [4, 2, 0.05]\n";

#[test]
fn a_light_damped_wrist_runs_at_the_default_step_with_the_implicit_integrator() {
    let task = format!("{WRIST_TASK}t_end = 1.5");
    let plan = plan(&full_study("samples = 8\nseed = 3", WRIST_ARM, "", &task, COMPARE));
    assert_eq!(plan.task.integrator, rmuq::plan::Integrator::LinearImplicitEuler, "the URDF default");
    assert_eq!(plan.task.dt, 0.005, "the default step");
    let (windows, summary) = rmuq::run_to_end(&plan, &rmuq::thread_pool(2)).expect("runs");
    for series in &summary.series {
        assert_eq!(series.lost, 0, "{:?} lost samples", series.series);
    }
    let last = windows.last().unwrap().steps.last().unwrap();
    let nominal = last.series[0].stats.as_ref().unwrap();
    let e_q = plan.metrics.iter().position(|m| m == "e_q").unwrap();
    assert!(nominal.metrics[e_q].mean < 0.05, "the wrist reaches its target: e_q = {}", nominal.metrics[e_q].mean);
}

#[test]
fn the_explicit_step_is_refused_naming_dt_the_joint_and_a_stable_step() {
    let text = format!("{WRIST_TASK}t_end = 1.0\nintegrator = \"semi_implicit_euler\"");
    let refused = rmuq::validate(&study(WRIST_ARM, "", &text), &Limits::default()).unwrap_err().0;
    assert_eq!(refused.len(), 1, "{refused:?}");
    assert_eq!(refused[0].field, "task.dt");
    let message = &refused[0].message;
    assert!(message.contains("wrist_roll"), "{message}");
    // The wrist's own loop needs dt < 2 I / (D + kd), about 2e-4 / 2.05 = 1e-4 s.
    let stable: f64 = message
        .split("largest stable dt there is about ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("names a stable dt: {message}"));
    assert!(stable > 2e-5 && stable < 3e-4, "{message}");
    // At that step the explicit study is accepted.
    let text = format!("{WRIST_TASK}t_end = 0.01\ndt = {}\nintegrator = \"semi_implicit_euler\"", stable * 0.9);
    plan(&study(WRIST_ARM, "", &text));
}

#[test]
fn the_paper_study_is_refused_at_twice_its_step() {
    let paper: Study = Study::from_toml(include_str!("../../examples/paper.toml")).unwrap();
    plan(&paper);
    let mut doubled = paper.clone();
    doubled.task.dt = Some(0.01);
    let refused = rmuq::validate(&doubled, &Limits::default()).unwrap_err().0;
    assert_eq!(refused[0].field, "task.dt", "{refused:?}");
    assert!(refused[0].message.contains("phi_E"), "the platform's rotation is the light coordinate: {refused:?}");
}

#[test]
fn every_example_passes_the_stability_check() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let mut study = Study::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
            if let Some(urdf) = &study.mechanism.urdf {
                study.mechanism.urdf_text = Some(std::fs::read_to_string(dir.join(urdf)).unwrap());
            }
            // Every example under the explicit step too: the URDF ones keep their bytes under that name.
            study.task.integrator = Some("semi_implicit_euler".into());
            if let Err(e) = rmuq::validate(&study, &Limits::default()) {
                panic!("{}: {e}", path.display());
            }
        }
    }
}

const ARM7: &str = include_str!("robots/arm7_damped.urdf");
const ARM6: &str = include_str!("robots/arm6.urdf");

#[test]
fn a_damped_seven_joint_arm_runs_at_the_default_step_with_nothing_lost() {
    let task = "q0 = [0, 0.2, 0, 0.8, 0, 0.6, 0]\nq_end = [0.5, 0.4, -0.3, 1.0, 0.2, 0.4, 0.6]\n\
                kp = [60, 60, 40, 30, 10, 10, 4]\nkd = [6, 6, 4, 3, 1, 1, 0.4]\nt_end = 1.5";
    let top = "samples = 8\nseed = 9";
    let plan = plan(&full_study(top, ARM7, "", task, COMPARE));
    assert_eq!((plan.task.dt, plan.task.integrator), (0.005, rmuq::plan::Integrator::LinearImplicitEuler));
    let (_, summary) = rmuq::run_to_end(&plan, &rmuq::thread_pool(2)).expect("runs");
    for series in &summary.series {
        assert_eq!(series.lost, 0, "{:?} lost samples", series.series);
        assert!(series.e_x_mean_integral.is_some_and(f64::is_finite));
    }
    let explicit = format!("{task}\nintegrator = \"semi_implicit_euler\"");
    let refused = rmuq::validate(&full_study(top, ARM7, "", &explicit, COMPARE), &Limits::default()).unwrap_err().0;
    assert_eq!(refused[0].field, "task.dt", "{refused:?}");
    assert!(refused[0].message.contains("joint7"), "the damped wrist: {}", refused[0].message);
}

#[test]
fn a_six_joint_arm_with_naive_gains_completes_and_reports_what_it_lost() {
    let task = "q0 = [0, -1.2, 1.4, -1.8, -1.57, 0]\nq_end = [0.6, -1.0, 1.1, -1.6, -1.3, 0.5]\nkp = 100\nkd = 10\n\
                t_end = 1.0";
    let text = |task: &str| full_study("samples = 16\nseed = 4", ARM6, "tip_link = \"tool0\"", task, COMPARE);
    let plan = plan(&text(task));
    let (windows, summary) = rmuq::run_to_end(&plan, &rmuq::thread_pool(2)).expect("no panic, no failure");
    for step in windows.iter().flat_map(|w| &w.steps) {
        for s in &step.series {
            let samples = if s.series == Series::Nominal { 1 } else { 16 };
            assert_eq!(s.n + s.lost, samples);
            for m in s.stats.iter().flat_map(|st| &st.metrics) {
                assert!([m.mean, m.std, m.min, m.max].iter().all(|x| x.is_finite()), "step {}", step.step);
            }
        }
    }
    for series in &summary.series {
        assert_eq!(series.lost > 0, series.first_lost_step.is_some(), "{series:?}");
        assert_eq!(series.lost > 0, series.e_x_mean_integral.is_none(), "{series:?}");
    }
    // The explicit step cannot hold the light last wrist under these gains: refused before any work.
    let explicit = format!("{task}\nintegrator = \"semi_implicit_euler\"");
    let refused = rmuq::validate(&text(&explicit), &Limits::default()).unwrap_err().0;
    assert_eq!(refused[0].field, "task.dt", "{refused:?}");
}
