//! Torque limits (`task.torque_limit`, docs/model.md §8 and §9): a
//! pendulum whose law asks for more than its actuator gives follows, step
//! for step, the same loop written out here by hand, with the clamp and
//! (for the implicit step) the saturated joint's gains taken out of the
//! system; a limit no torque reaches changes no byte; and the file's
//! effort limits are what `"urdf"` applies.

use rmuq::report::write_stats;
use rmuq::{Limits, Plan, RunOptions, Series, Simd, Study, Window};

const G: f64 = 9.81;
/// The pendulum: a body of `MASS` kg whose centre of mass is `ARM` m from a
/// joint about y, with `INERTIA` kg m² about its centre of mass.
const MASS: f64 = 2.0;
const ARM: f64 = 0.4;
const INERTIA: f64 = 0.01;
/// The gravity torque at the horizontal is m g l = 7.85 N m; the limit is
/// below it, so that the law's torque is held at the limit for the first
/// part of the swing (the hand loop below counts the steps that are).
const LIMIT: f64 = 6.0;
const KP: f64 = 40.0;
const KD: f64 = 4.0;
const DT: f64 = 0.005;
const STEPS: usize = 400;
const Q0: f64 = -1.2;
const Q_END: f64 = 0.3;

fn pendulum(effort: f64) -> String {
    format!(
        r#"<robot name="pendulum">
  <link name="base"/>
  <joint name="swing" type="revolute">
    <parent link="base"/><child link="bob"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="{effort}" velocity="5"/>
  </joint>
  <link name="bob"><inertial><origin xyz="{ARM} 0 0" rpy="0 0 0"/><mass value="{MASS}"/>
    <inertia ixx="{INERTIA}" ixy="0" ixz="0" iyy="{INERTIA}" iyz="0" izz="{INERTIA}"/></inertial></link>
</robot>"#
    )
}

/// A nominal study of the pendulum: the PD law to a step reference, so that
/// the hand loop needs no trajectory.
fn study(effort: f64, integrator: &str, limit: &str) -> Plan {
    let text = format!(
        "[mechanism]\nkind = \"urdf\"\nurdf_text = '''{}'''\n\
         [task]\nq0 = [{Q0}]\nq_end = [{Q_END}]\ntrajectory = \"step\"\ncontroller = \"pd\"\n\
         kp = {KP}\nkd = {KD}\ndt = {DT}\nt_end = {}\nintegrator = \"{integrator}\"\n{limit}",
        pendulum(effort),
        STEPS as f64 * DT
    );
    let study = Study::from_toml(&text).unwrap_or_else(|e| panic!("parses: {e}"));
    rmuq::validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("valid: {e}"))
}

fn windows(plan: &Plan) -> Vec<Window> {
    let mut windows = Vec::new();
    let options = RunOptions { trace: 1, simd: Simd::from_env(), fault: None };
    rmuq::run(plan, &rmuq::thread_pool(1), &Default::default(), &options, &mut |w| windows.push(w)).expect("runs");
    windows
}

/// The nominal joint angle at every step (metric `q_1`).
fn angles(plan: &Plan) -> Vec<f64> {
    let points = windows(plan).into_iter().flat_map(|w| w.traces).filter(|p| p.series == Series::Nominal);
    points.map(|p| p.values.expect("the nominal pendulum runs the whole task")[2]).collect()
}

/// The loop of docs/model.md written for one joint: M = I + m l², g(q) =
/// −m g l cos q (the centre of mass at (l cos q, 0, −l sin q)), C = 0, the
/// PD torque clamped at `limit`. Returns the angles and how many steps the
/// torque was held at the limit.
fn by_hand(implicit: bool, limit: f64) -> (Vec<f64>, usize) {
    let m = INERTIA + MASS * ARM * ARM;
    let (mut q, mut qd, mut held) = (Q0, 0.0, 0);
    let mut angles = vec![q];
    for _ in 0..STEPS {
        let gravity = -MASS * G * ARM * q.cos();
        // The implicit step's law acts at the step's end: its Kp sees q + dt qd.
        let tau = if implicit { KD * -qd + KP * (Q_END - q - DT * qd) } else { KD * -qd + KP * (Q_END - q) };
        let active = tau.abs() < limit;
        held += usize::from(!active);
        // The implicit step's gains sit in its system matrix, unless the torque is held.
        let system = if implicit && active { m + DT * (KD + DT * KP) } else { m };
        let qdd = (tau.clamp(-limit, limit) - gravity) / system;
        qd += DT * qdd;
        q += DT * qd;
        angles.push(q);
    }
    (angles, held)
}

fn assert_follows(engine: &[f64], hand: &[f64], what: &str) {
    assert_eq!(engine.len(), hand.len(), "{what}: steps");
    for (k, (e, h)) in engine.iter().zip(hand).enumerate() {
        // Two orders of the same arithmetic (the engine's M from the composite
        // inertia, g from Newton–Euler at rest) over 400 steps of a stable loop.
        assert!((e - h).abs() <= 1e-9, "{what}, step {k}: engine {e}, by hand {h}");
    }
}

#[test]
fn a_saturated_pendulum_follows_the_clamped_loop_written_by_hand() {
    for (integrator, implicit) in [("semi_implicit_euler", false), ("linear_implicit_euler", true)] {
        let (hand, held) = by_hand(implicit, LIMIT);
        assert!(held > 10 && held < STEPS - 10, "{integrator}: the limit is met for part of the run ({held} steps)");
        let limited = angles(&study(50.0, integrator, &format!("torque_limit = {LIMIT}\n")));
        assert_follows(&limited, &hand, integrator);
        // Without the limit the loop is another one: the test sees the clamp.
        let (free, _) = by_hand(implicit, f64::INFINITY);
        let unlimited = angles(&study(50.0, integrator, ""));
        assert_follows(&unlimited, &free, integrator);
        let gap = limited.iter().zip(&unlimited).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(gap > 1e-2, "{integrator}: the limit changes the swing (by {gap} rad at most)");
    }
}

#[test]
fn urdf_limits_are_the_files_efforts_divided_by_the_gears() {
    let plan = study(LIMIT, "linear_implicit_euler", "torque_limit = \"urdf\"\n");
    assert_eq!(plan.task.torque_limit, Some(vec![LIMIT]));
    assert_follows(&angles(&plan), &by_hand(true, LIMIT).0, "the file's effort");
    let geared = {
        let text = format!(
            "[mechanism]\nkind = \"urdf\"\nurdf_text = '''{}'''\ngear = 4\n\
             [task]\nq0 = [{Q0}]\nq_end = [{Q_END}]\ntorque_limit = \"urdf\"\n",
            pendulum(LIMIT)
        );
        rmuq::validate(&Study::from_toml(&text).unwrap(), &Limits::default()).unwrap()
    };
    assert_eq!(geared.task.torque_limit, Some(vec![LIMIT / 4.0]), "the file limits B tau; the law commands tau");
}

#[test]
fn a_limit_that_no_torque_reaches_changes_no_byte() {
    let bytes = |limit: &str| {
        let plan = study(50.0, "linear_implicit_euler", limit);
        let mut out = Vec::new();
        for w in windows(&plan) {
            write_stats(&mut out, &plan.metrics, &w).unwrap();
        }
        out
    };
    assert_eq!(bytes("torque_limit = 1e9\n"), bytes(""));
}

#[test]
fn torque_limits_are_refused_by_field() {
    let refusal = |limit: &str, effort: f64| {
        let text = format!(
            "[mechanism]\nkind = \"urdf\"\nurdf_text = '''{}'''\n[task]\nq0 = [0]\nq_end = [0.3]\n{limit}",
            pendulum(effort)
        );
        let errors = rmuq::validate(&Study::from_toml(&text).unwrap(), &Limits::default()).expect_err("refused").0;
        errors.iter().map(|e| format!("{}: {}", e.field, e.message)).collect::<Vec<_>>().join("\n")
    };
    assert!(
        refusal("torque_limit = \"urdf\"\n", 0.0)
            .contains("task.torque_limit: \"urdf\": the file gives no effort limit for joint(s) swing")
    );
    assert!(refusal("torque_limit = \"effort\"\n", 5.0).contains("task.torque_limit: unknown value \"effort\""));
    assert!(refusal("torque_limit = [1, 2]\n", 5.0).contains("task.torque_limit: must have 1 values"));
    assert!(refusal("torque_limit = -1\n", 5.0).contains("task.torque_limit: must be > 0"));
    let builtin = Study::from_toml("[task]\ntorque_limit = \"urdf\"\n").unwrap();
    let errors = rmuq::validate(&builtin, &Limits::default()).expect_err("refused").0;
    assert!(
        errors.iter().any(|e| e.field == "task.torque_limit" && e.message.contains("applies only to")),
        "{errors:?}"
    );
}
