//! The `[task]` table: poses, time grid, reference, gains, control law,
//! integrator and torque limits.

use super::Limits;
use super::checker::{Checker, quoted};
use crate::mechanism::urdf::URDF;
use crate::mechanism::{AnyMechanism, Mechanism};
use crate::plan::{Controller, Integrator, Task, Trajectory, defaults};
use crate::study::{Numbers, TaskSpec, TorqueLimit};

/// The task on `kind` (`None`: the mechanism was refused, and only what
/// holds for every mechanism is judged), with `robot`'s nominal parameters
/// when its poses can be judged.
pub(super) fn check_task(
    ck: &mut Checker,
    spec: &TaskSpec,
    spec_kind: Option<&str>,
    kind: Option<&AnyMechanism>,
    robot: Option<&[f64]>,
    limits: &Limits,
) -> Option<Task> {
    let errors_before = ck.refusals();
    // The study's own word, whether or not its robot was accepted.
    let serial = spec_kind == Some(URDF);
    let pose = |ck: &mut Checker, field: &str, given: &Option<Vec<f64>>, default: fn(&AnyMechanism) -> Vec<f64>| {
        let kind = kind?;
        let n = kind.dof();
        if serial && given.is_none() {
            let joints = kind.coordinates().join(", ");
            ck.refuse(field, format!("required for a URDF robot: {n} joint positions, in order {joints}"));
            return None;
        }
        let v = given.clone().unwrap_or_else(|| default(kind));
        let v = ck.vector(field, &Numbers::List(v), n)?;
        if let Some(reason) = robot.and_then(|nominal| kind.pose_refusal(nominal, &v)) {
            ck.refuse(field, reason);
        }
        Some(v)
    };
    // A URDF robot's coordinates are its joints: the study calls them q.
    let (z0_field, z_end_field) = if serial { ("task.q0", "task.q_end") } else { ("task.z0", "task.z_end") };
    let z0 = pose(ck, z0_field, &spec.z0, |k| k.default_z0());
    let z_end = pose(ck, z_end_field, &spec.z_end, |k| k.default_z_end());
    let dt = spec.dt.unwrap_or(defaults::DT);
    let t_end = spec.t_end.unwrap_or(defaults::T_END);
    let mut steps = 0;
    if ck.finite("task.dt", dt) && ck.finite("task.t_end", t_end) {
        if !(dt > 0.0) {
            ck.refuse("task.dt", format!("must be > 0 s (got {dt})"));
        } else if t_end < dt {
            ck.refuse("task.t_end", format!("must be at least task.dt = {dt} s (got {t_end})"));
        } else {
            let k = (t_end / dt + 1e-9).floor();
            if k > limits.max_steps as f64 {
                ck.refuse(
                    "task.t_end",
                    format!("t_end / dt gives {k} steps; at most {} are allowed", limits.max_steps),
                );
            } else {
                steps = k as usize;
            }
        }
    }
    let trajectory = match spec.trajectory.as_deref().unwrap_or("quintic") {
        "quintic" => {
            let duration = spec.duration.unwrap_or(defaults::DURATION);
            if ck.finite("task.duration", duration) && !(duration > 0.0) {
                ck.refuse("task.duration", format!("must be > 0 s (got {duration})"));
            }
            Trajectory::Quintic { duration }
        }
        "step" => Trajectory::Step,
        other => {
            ck.refuse("task.trajectory", format!("unknown value {}; allowed: quintic, step", quoted(other)));
            Trajectory::Step
        }
    };
    let gains = |ck: &mut Checker, field: &str, given: &Option<Numbers>, default: f64| {
        let n = kind?.dof();
        let given = given.clone().unwrap_or(Numbers::Scalar(default));
        let v = ck.vector(field, &given, n)?;
        ck.each(field, &given, &v, |g| (g < 0.0).then(|| format!("must be >= 0 (got {g})")));
        Some(v)
    };
    let kp = gains(ck, "task.kp", &spec.kp, defaults::KP);
    let kd = gains(ck, "task.kd", &spec.kd, defaults::KD);
    let default = if serial { Controller::PdGravity } else { Controller::Pd };
    let controller =
        ck.choice("task.controller", spec.controller.as_deref(), default, &Controller::ALL, Controller::name);
    if let Some(kind) = kind.filter(|_| !serial)
        && controller != Controller::Pd
    {
        let message = format!(
            "the {} is a horizontal built-in mechanism and runs the paper's law only; allowed: {}",
            kind.name(),
            Controller::Pd.name()
        );
        ck.refuse("task.controller", message);
    }
    // Serial robots' light, damped joints are stiff: the implicit step holds them at the default dt.
    let default = if serial { Integrator::LinearImplicitEuler } else { Integrator::SemiImplicitEuler };
    let integrator =
        ck.choice("task.integrator", spec.integrator.as_deref(), default, &Integrator::ALL, Integrator::name);
    let max_rate = spec.max_rate.unwrap_or(defaults::MAX_RATE);
    if ck.finite("task.max_rate", max_rate) && !(max_rate > 0.0) {
        ck.refuse("task.max_rate", format!("must be > 0 (rad/s or m/s; got {max_rate})"));
    }
    let torque_limit = spec.torque_limit.as_ref().zip(kind).map(|(given, kind)| check_torque_limit(ck, given, kind));
    if ck.refusals() > errors_before {
        return None;
    }
    Some(Task {
        z0: z0?,
        z_end: z_end?,
        t_end,
        dt,
        steps,
        trajectory,
        kp: kp?,
        kd: kd?,
        controller,
        integrator,
        max_rate,
        torque_limit: torque_limit.flatten(),
    })
}

/// The per-coordinate torque limits `given` names, or `None` with its refusals.
fn check_torque_limit(ck: &mut Checker, given: &TorqueLimit, kind: &AnyMechanism) -> Option<Vec<f64>> {
    const FIELD: &str = "task.torque_limit";
    let values = match given {
        TorqueLimit::Named(name) if name == URDF => {
            let AnyMechanism::Urdf(robot) = kind else {
                let message =
                    format!("\"{URDF}\" applies only to mechanism.kind = \"{URDF}\"; give the limits as numbers");
                ck.refuse(FIELD, message);
                return None;
            };
            let joints = &robot.description().chain.joints;
            let missing: Vec<&str> = joints.iter().filter(|j| j.effort.is_none()).map(|j| j.name.as_str()).collect();
            if !missing.is_empty() {
                let message = format!(
                    "\"{URDF}\": the file gives no effort limit for joint(s) {}; give the limits as numbers",
                    missing.join(", ")
                );
                ck.refuse(FIELD, message);
                return None;
            }
            // The file limits the joint's torque B τ; the law commands τ.
            joints.iter().map(|j| j.effort.unwrap_or(f64::INFINITY) / j.gear).collect()
        }
        TorqueLimit::Named(other) => {
            let message =
                format!("unknown value {}; allowed: \"{URDF}\", a number or one per coordinate", quoted(other));
            ck.refuse(FIELD, message);
            return None;
        }
        TorqueLimit::Values(numbers) => ck.vector(FIELD, numbers, kind.dof())?,
    };
    // Limits read from the file are the joints' own, one each.
    let given = match given {
        TorqueLimit::Values(numbers) => numbers.clone(),
        TorqueLimit::Named(_) => Numbers::List(values.clone()),
    };
    let wrong = |limit: f64| (!(limit > 0.0)).then(|| format!("must be > 0 (N m or N; got {limit})"));
    ck.each(FIELD, &given, &values, wrong).then_some(values)
}
