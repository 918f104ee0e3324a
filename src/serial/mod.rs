//! Serial robots read from URDF: any open chain of up to [`MAX_JOINTS`]
//! revolute, continuous or prismatic joints (docs/model.md, "Serial robots
//! (URDF)").
//!
//! A URDF robot is data that arrives at run time, while the engine's hot code
//! wants fixed-size matrices. So the module has two halves: [`Chain`], the
//! validated description (names, joints, merged bodies) with its
//! random-variable [parameter table](params), and [`SerialRobot<N>`], the
//! dynamics for exactly N joints on nalgebra's fixed-size types. [`Robot`]
//! dispatches a runtime joint count 1..=12 to the matching `SerialRobot<N>`
//! for callers that hold a robot of unknown size (the command line, tests).

mod angle;
mod chain;
mod inertia;
pub(crate) mod kernel;
pub mod params;
mod robot;
pub mod spatial;

pub use chain::{Chain, Joint, JointKind, LockedJoint, MAX_JOINTS};
pub use inertia::{Body, unphysical_inertia, unphysical_link_inertia};
pub use params::{Dispersions, Param, ParamKind, Unphysical};
pub use robot::{DEFAULT_GRAVITY, Dynamics, SerialRobot};
pub use spatial::Placement;

use nalgebra::{DMatrix, DVector, SVector, Vector3};

/// Why a URDF robot is refused. Every message names the joint, link or
/// field concerned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SerialError {
    /// The text is not URDF (malformed XML, missing required elements).
    #[error("cannot read the URDF: {0}")]
    Parse(String),
    /// The link and joint graph is not a usable chain.
    #[error("{0}")]
    Structure(String),
    #[error("joint '{joint}': {reason}")]
    Joint { joint: String, reason: String },
    #[error("link '{link}': {reason}")]
    Link { link: String, reason: String },
    /// A chosen position of a joint off the chain (`mechanism.locked`).
    #[error("locked joint '{joint}': {reason}")]
    Locked { joint: String, reason: String },
    #[error(
        "the chain from '{base}' to '{tip}' has {count} actuated joints; at most {max} are supported \
         (the engine compiles fixed-size dynamics for each joint count 1..={max}, and the random-matrix \
         germs are n x n Wishart matrices): shorten the chain with base_link or with tip_link",
        max = MAX_JOINTS
    )]
    TooManyJoints { count: usize, base: String, tip: String },
    /// A value of a state or a setting, named by `field`.
    #[error("{field}: {reason}")]
    Value { field: String, reason: String },
}

impl SerialError {
    /// The message, with the chain's words for choosing the links
    /// (`base_link`, `tip_link`: a study's `mechanism` fields) replaced by
    /// the names a front end gives them (`mechanism.tip_link`, `--tip-link`).
    /// Only the phrases that ask for a choice are renamed, never a link's
    /// own name that happens to read the same.
    pub fn naming(&self, base_link: &str, tip_link: &str) -> String {
        self.to_string()
            .replace("with base_link", &format!("with {base_link}"))
            .replace("with tip_link", &format!("with {tip_link}"))
            .replace("(choose tip_link,", &format!("(choose {tip_link},"))
    }
}

/// A serial robot of any supported joint count (boxed: a 7-joint robot is
/// a few kilobytes of fixed-size arrays).
#[derive(Clone, Debug, PartialEq)]
pub enum Robot {
    J1(Box<SerialRobot<1>>),
    J2(Box<SerialRobot<2>>),
    J3(Box<SerialRobot<3>>),
    J4(Box<SerialRobot<4>>),
    J5(Box<SerialRobot<5>>),
    J6(Box<SerialRobot<6>>),
    J7(Box<SerialRobot<7>>),
    J8(Box<SerialRobot<8>>),
    J9(Box<SerialRobot<9>>),
    J10(Box<SerialRobot<10>>),
    J11(Box<SerialRobot<11>>),
    J12(Box<SerialRobot<12>>),
}

/// Runs `$body` with `$r` bound to the fixed-size robot and `N` its joint count.
macro_rules! with_robot {
    ($robot:expr, $r:ident, $n:ident => $body:expr) => {
        match $robot {
            Robot::J1($r) => {
                const $n: usize = 1;
                $body
            }
            Robot::J2($r) => {
                const $n: usize = 2;
                $body
            }
            Robot::J3($r) => {
                const $n: usize = 3;
                $body
            }
            Robot::J4($r) => {
                const $n: usize = 4;
                $body
            }
            Robot::J5($r) => {
                const $n: usize = 5;
                $body
            }
            Robot::J6($r) => {
                const $n: usize = 6;
                $body
            }
            Robot::J7($r) => {
                const $n: usize = 7;
                $body
            }
            Robot::J8($r) => {
                const $n: usize = 8;
                $body
            }
            Robot::J9($r) => {
                const $n: usize = 9;
                $body
            }
            Robot::J10($r) => {
                const $n: usize = 10;
                $body
            }
            Robot::J11($r) => {
                const $n: usize = 11;
                $body
            }
            Robot::J12($r) => {
                const $n: usize = 12;
                $body
            }
        }
    };
}

/// Everything [`Robot::evaluate`] computes at one state, as runtime-sized matrices.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    pub m: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub g: DVector<f64>,
    pub b: DMatrix<f64>,
    pub damping: DMatrix<f64>,
    pub tip_position: Vector3<f64>,
}

impl Robot {
    /// The robot of `chain` under `gravity` (m/s², base frame).
    pub fn new(chain: &Chain, gravity: Vector3<f64>) -> Result<Robot, SerialError> {
        let n = chain.dof();
        let robot = match n {
            1 => SerialRobot::new(chain, gravity).map(|r| Robot::J1(Box::new(r))),
            2 => SerialRobot::new(chain, gravity).map(|r| Robot::J2(Box::new(r))),
            3 => SerialRobot::new(chain, gravity).map(|r| Robot::J3(Box::new(r))),
            4 => SerialRobot::new(chain, gravity).map(|r| Robot::J4(Box::new(r))),
            5 => SerialRobot::new(chain, gravity).map(|r| Robot::J5(Box::new(r))),
            6 => SerialRobot::new(chain, gravity).map(|r| Robot::J6(Box::new(r))),
            7 => SerialRobot::new(chain, gravity).map(|r| Robot::J7(Box::new(r))),
            8 => SerialRobot::new(chain, gravity).map(|r| Robot::J8(Box::new(r))),
            9 => SerialRobot::new(chain, gravity).map(|r| Robot::J9(Box::new(r))),
            10 => SerialRobot::new(chain, gravity).map(|r| Robot::J10(Box::new(r))),
            11 => SerialRobot::new(chain, gravity).map(|r| Robot::J11(Box::new(r))),
            12 => SerialRobot::new(chain, gravity).map(|r| Robot::J12(Box::new(r))),
            _ => None,
        };
        robot.ok_or_else(|| SerialError::TooManyJoints {
            count: n,
            base: chain.base_link.clone(),
            tip: chain.tip_link.clone(),
        })
    }

    /// Number of actuated joints.
    pub fn dof(&self) -> usize {
        with_robot!(self, _r, N => N)
    }

    /// M, C, g, B, D and the tip position at (`q`, `qd`); `q` and `qd` must
    /// each have [`Self::dof`] values (refused by name otherwise).
    pub fn evaluate(&self, q: &[f64], qd: &[f64]) -> Result<Evaluation, SerialError> {
        with_robot!(self, r, N => {
            let q = state::<N>("q", q)?;
            let qd = state::<N>("qd", qd)?;
            let d = r.dynamics(&q, &qd);
            Ok(Evaluation {
                m: DMatrix::from_column_slice(N, N, d.m.as_slice()),
                c: DMatrix::from_column_slice(N, N, d.c.as_slice()),
                g: DVector::from_column_slice(d.g.as_slice()),
                b: DMatrix::from_column_slice(N, N, r.input_matrix().as_slice()),
                damping: DMatrix::from_column_slice(N, N, r.damping().as_slice()),
                tip_position: r.tip_position(&q),
            })
        })
    }

    /// τ = M q̈ + C q̇ + g by recursive Newton–Euler.
    pub fn inverse_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<DVector<f64>, SerialError> {
        with_robot!(self, r, N => {
            let tau = r.inverse_dynamics(&state::<N>("q", q)?, &state::<N>("qd", qd)?, &state::<N>("qdd", qdd)?);
            Ok(DVector::from_column_slice(tau.as_slice()))
        })
    }

    /// Whether `q` is within the joint limits (`false` for a wrong length).
    pub fn feasible(&self, q: &[f64]) -> bool {
        with_robot!(self, r, N => state::<N>("q", q).is_ok_and(|q| r.feasible(&q)))
    }
}

/// A state vector of exactly N values, refused by `field` name otherwise.
fn state<const N: usize>(field: &str, values: &[f64]) -> Result<SVector<f64, N>, SerialError> {
    if values.len() != N {
        return Err(SerialError::Value {
            field: field.into(),
            reason: format!("has {} values; the robot has {N} joints", values.len()),
        });
    }
    if let Some(x) = values.iter().find(|x| !x.is_finite()) {
        return Err(SerialError::Value { field: field.into(), reason: format!("value {x} is not finite") });
    }
    Ok(SVector::from_column_slice(values))
}
