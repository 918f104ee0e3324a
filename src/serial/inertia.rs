//! The mass properties of the chain's moving bodies: each link's inertial
//! read and checked, and the links of a body merged by the parallel-axis
//! theorem.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::SerialError;
use super::spatial::{Placement, skew};

/// One moving rigid body: the child link of an actuated joint with every link
/// fixed to it, in the child link's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// The link moved by the joint; the body's frame is this link's frame.
    pub link: String,
    /// Links merged into it through fixed and locked joints, in the order
    /// they were met.
    pub merged: Vec<String>,
    /// Mass (kg), > 0.
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body-frame axes (kg m²).
    pub inertia: Matrix3<f64>,
}

/// A body being assembled: mass, first moment and inertia about the body origin.
pub(super) struct Accumulator {
    pub(super) link: String,
    pub(super) merged: Vec<String>,
    mass: f64,
    moment: Vector3<f64>,
    inertia_origin: Matrix3<f64>,
}

impl Accumulator {
    pub(super) fn new(link: &str) -> Accumulator {
        Accumulator {
            link: link.into(),
            merged: Vec::new(),
            mass: 0.0,
            moment: Vector3::zeros(),
            inertia_origin: Matrix3::zeros(),
        }
    }

    /// Adds `link`, whose frame sits at `frame` in the body frame.
    pub(super) fn add(&mut self, link: &urdf_rs::Link, frame: &Placement) -> Result<(), SerialError> {
        let (mass, com, inertia) = link_inertial(link)?;
        if mass == 0.0 {
            return Ok(());
        }
        let at = frame.then(&Placement { position: com, rotation: Matrix3::identity() });
        let c = at.position;
        let rotated = frame.rotation * inertia * frame.rotation.transpose();
        // Parallel-axis theorem: about the body origin.
        self.inertia_origin += rotated - skew(&c) * skew(&c) * mass;
        self.moment += c * mass;
        self.mass += mass;
        Ok(())
    }

    pub(super) fn finish(self) -> Result<Body, SerialError> {
        if !(self.mass > 0.0) {
            let with = if self.merged.is_empty() {
                String::new()
            } else {
                format!(" (with the links merged into it: {})", self.merged.join(", "))
            };
            return Err(SerialError::Link {
                link: self.link,
                reason: format!("mass{with} is {} kg; a moving body needs a mass > 0", self.mass),
            });
        }
        let com = self.moment / self.mass;
        let inertia = self.inertia_origin + skew(&com) * skew(&com) * self.mass;
        let inertia = (inertia + inertia.transpose()) * 0.5;
        // Each link may be a point mass; the body a joint moves may not.
        if let Some(reason) = unphysical_inertia(&inertia) {
            let with = if self.merged.is_empty() {
                String::new()
            } else {
                format!(" (with the links merged into it: {})", self.merged.join(", "))
            };
            return Err(SerialError::Link { link: self.link, reason: format!("as a moving body{with}: {reason}") });
        }
        Ok(Body { link: self.link, merged: self.merged, mass: self.mass, com, inertia })
    }
}

/// A link's mass, centre of mass (link frame) and inertia about it (link-frame axes).
fn link_inertial(link: &urdf_rs::Link) -> Result<(f64, Vector3<f64>, Matrix3<f64>), SerialError> {
    let inertial = &link.inertial;
    let mass = inertial.mass.value;
    let i = &inertial.inertia;
    let tensor = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    let err = |reason: String| SerialError::Link { link: link.name.clone(), reason };
    if !mass.is_finite() || mass < 0.0 {
        return Err(err(format!("mass {mass} kg must be finite and >= 0")));
    }
    if mass == 0.0 {
        if tensor.iter().any(|&x| x != 0.0) {
            return Err(err("has an inertia but mass 0 kg".into()));
        }
        return Ok((0.0, Vector3::zeros(), Matrix3::zeros()));
    }
    // A link may be a point mass (a sensor, a tool point): its inertia
    // need only be semi-definite, the moving body it joins is checked whole.
    if let Some(reason) = inertia_refusal(&tensor, Definite::Semi) {
        return Err(err(reason));
    }
    let frame = Placement::of(&inertial.origin);
    let inertia = frame.rotation * tensor * frame.rotation.transpose();
    Ok((mass, frame.position, inertia))
}

/// Why a rotational inertia about the centre of mass (kg m²) is not that of
/// a rigid body that a joint can move, or `None`: it must be symmetric
/// positive definite and its principal moments must satisfy the triangle
/// inequality `I1 + I2 ≥ I3`.
pub fn unphysical_inertia(inertia: &Matrix3<f64>) -> Option<String> {
    inertia_refusal(inertia, Definite::Positive)
}

/// Why a link's own rotational inertia is not physical, or `None`: as
/// [`unphysical_inertia`], but semi-definite, so that a point mass (all
/// moments 0) or a thin rod (one moment 0) is accepted.
pub fn unphysical_link_inertia(inertia: &Matrix3<f64>) -> Option<String> {
    inertia_refusal(inertia, Definite::Semi)
}

#[derive(Clone, Copy, PartialEq)]
enum Definite {
    Positive,
    Semi,
}

fn inertia_refusal(inertia: &Matrix3<f64>, definite: Definite) -> Option<String> {
    if inertia.iter().any(|x| !x.is_finite()) {
        return Some("inertia is not finite".into());
    }
    let scale = inertia.trace().abs().max(f64::MIN_POSITIVE);
    if (inertia - inertia.transpose()).amax() > 1e-12 * scale {
        return Some("inertia is not symmetric".into());
    }
    let mut moments: Vec<f64> = SymmetricEigen::new(*inertia).eigenvalues.iter().copied().collect();
    moments.sort_by(f64::total_cmp);
    let moments_text = format!("{:.6e}, {:.6e}, {:.6e} kg m^2", moments[0], moments[1], moments[2]);
    match definite {
        Definite::Positive if !(moments[0] > 0.0) => {
            return Some(format!("inertia is not positive definite (principal moments {moments_text})"));
        }
        // Rounding leaves a zero moment a little either side of 0.
        Definite::Semi if !(moments[0] >= -1e-12 * scale) => {
            return Some(format!("inertia is not positive semi-definite (principal moments {moments_text})"));
        }
        _ => {}
    }
    // Equality is a physical limit (a flat plate, a rod), kept within rounding.
    let slack = if definite == Definite::Semi { 1e-12 * scale } else { 0.0 };
    if moments[0] + moments[1] < moments[2] * (1.0 - 1e-9) - slack {
        return Some(format!(
            "inertia fails the triangle inequality (principal moments {:.6e} + {:.6e} < {:.6e} kg m^2)",
            moments[0], moments[1], moments[2]
        ));
    }
    None
}
