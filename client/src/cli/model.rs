//! `rmuq model`: what rmuq makes of a URDF file, as one JSON object.
//!
//! A user who brings their own robot needs to see the matrices the
//! simulation will use before running a study on them: the joint names in
//! chain order, M, C, g, B and the tip position at one state, and what the
//! file became: the damping and effort limits of each joint, the joints off
//! the chain locked and where, which links each moving body merges, and the
//! mass that moves. Everything is computed by the core's serial-robot
//! module, so this is exactly the model a study would run.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, Vector3};
use serde_json::json;

use super::ModelArgs;
use crate::error::{Error, Result};
use rmuq::serial::{Chain, Robot};

pub fn model(args: &ModelArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.urdf).map_err(|e| Error::io(&args.urdf, "read", e))?;
    let origin = args.urdf.display();
    // The core asks for a study's fields; here the links are chosen by flags.
    let invalid =
        |e: rmuq::serial::SerialError| Error::Invalid(format!("{origin}: {}", e.naming("--base-link", "--tip-link")));
    let locked = locked_positions(&args.locked)?;
    let mut chain = Chain::from_urdf_locking(&text, args.base_link.as_deref(), args.tip_link.as_deref(), &locked)
        .map_err(|e| match e {
            rmuq::serial::SerialError::Locked { joint, reason } => {
                Error::Invalid(format!("--locked {joint}: {reason}"))
            }
            e => invalid(e),
        })?;
    let gravity = match args.gravity.as_slice() {
        [x, y, z] if [x, y, z].iter().all(|v| v.is_finite()) => Vector3::new(*x, *y, *z),
        other => {
            return Err(Error::Invalid(format!(
                "--gravity: takes three finite values X,Y,Z (m/s^2), got {}",
                other.len()
            )));
        }
    };
    let n = chain.dof();
    let zeros = vec![0.0; n];
    let q = args.q.as_deref().unwrap_or(&zeros);
    let qd = args.qd.as_deref().unwrap_or(&zeros);
    for (flag, values) in [("--q", q), ("--qd", qd)] {
        if values.len() != n {
            return Err(Error::Invalid(format!(
                "{flag}: has {} values; the chain from '{}' to '{}' has {n} joints ({})",
                values.len(),
                chain.base_link,
                chain.tip_link,
                chain.joint_names().join(", ")
            )));
        }
    }
    if let Some(damping) = &args.damping {
        if damping.len() != n {
            return Err(Error::Invalid(format!("--damping: has {} values; the chain has {n} joints", damping.len())));
        }
        if let Some(d) = damping.iter().find(|d| !(**d >= 0.0 && d.is_finite())) {
            return Err(Error::Invalid(format!("--damping: each value must be a finite number >= 0 (got {d})")));
        }
        for (joint, &d) in chain.joints.iter_mut().zip(damping) {
            joint.damping = d;
        }
    }
    let robot = Robot::new(&chain, gravity).map_err(invalid)?;
    let e = robot.evaluate(q, qd).map_err(|e| Error::Invalid(format!("--{e}")))?;
    let out = json!({
        "joints": chain.joint_names(),
        "M": rows(&e.m),
        "C": rows(&e.c),
        "g": e.g.as_slice(),
        "B": rows(&e.b),
        "tip_position": e.tip_position.as_slice(),
        "damping": chain.joints.iter().map(|j| j.damping).collect::<Vec<_>>(),
        "effort_limits": chain.joints.iter().map(|j| j.effort).collect::<Vec<_>>(),
        "friction": friction_note(&chain),
        "locked": chain.locked.iter().map(|j| json!({
            "joint": j.name,
            "position": j.position,
            "mimics": j.mimics,
            "link": j.link,
            "merged_into": j.body.as_deref().unwrap_or(&chain.base_link),
        })).collect::<Vec<_>>(),
        "bodies": chain.bodies.iter().zip(&chain.joints).map(|(b, j)| json!({
            "joint": j.name,
            "link": b.link,
            "merges": b.merged,
            "mass": b.mass,
        })).collect::<Vec<_>>(),
        "moving_mass": chain.moving_mass(),
        "metrics": metric_names(chain.dof()),
    });
    println!("{out}");
    Ok(())
}

/// `--locked JOINT=VALUE` flags as the chain takes them.
fn locked_positions(flags: &[String]) -> Result<BTreeMap<String, f64>> {
    let mut locked = BTreeMap::new();
    for flag in flags {
        let parsed = flag.split_once('=').and_then(|(joint, value)| Some((joint.trim(), value.trim().parse().ok()?)));
        let Some((joint, value)) = parsed.filter(|(joint, _)| !joint.is_empty()) else {
            return Err(Error::Invalid(format!(
                "--locked: takes JOINT=VALUE, a joint name and a number (got {flag:?})"
            )));
        };
        if locked.insert(joint.to_string(), value).is_some() {
            return Err(Error::Invalid(format!("--locked: joint '{joint}' is given twice")));
        }
    }
    Ok(locked)
}

/// What the model does with the file's friction: nothing, and it says so.
fn friction_note(chain: &Chain) -> String {
    let with: Vec<String> =
        chain.joints.iter().filter(|j| j.friction != 0.0).map(|j| format!("{} ({} N m)", j.name, j.friction)).collect();
    if with.is_empty() {
        "none in the file; the model has no Coulomb friction".into()
    } else {
        format!("ignored: the model has no Coulomb friction; the file gives it for {}", with.join(", "))
    }
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// The names a study of this robot may list in `metrics` (docs/study.md).
fn metric_names(joints: usize) -> Vec<String> {
    let mut names = rmuq::mechanism::urdf::state_metrics(joints);
    names.extend(rmuq::mechanism::TORQUE_METRICS.map(String::from));
    names
}
