//! `rmuq model`: what rmuq makes of a URDF file, as one JSON object.
//!
//! A user who brings their own robot needs to see the matrices the
//! simulation will use before running a study on them: the joint names in
//! chain order, M, C, g, B and the tip position at one state. Everything is
//! computed by the core's serial-robot module, so this is exactly the model
//! a study would run.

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
    let chain = Chain::from_urdf(&text, args.base_link.as_deref(), args.tip_link.as_deref()).map_err(invalid)?;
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
    let robot = Robot::new(&chain, gravity).map_err(invalid)?;
    let e = robot.evaluate(q, qd).map_err(|e| Error::Invalid(format!("--{e}")))?;
    let out = json!({
        "joints": chain.joint_names(),
        "M": rows(&e.m),
        "C": rows(&e.c),
        "g": e.g.as_slice(),
        "B": rows(&e.b),
        "tip_position": e.tip_position.as_slice(),
    });
    println!("{out}");
    Ok(())
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}
