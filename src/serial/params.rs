//! The random-variable model's parameter table of a URDF robot.
//!
//! The paper's parametric model draws a robot's physical parameters around
//! their nominal values. For a URDF robot the table is built at run time from
//! the chain, eight values per joint: for each body (after fixed-joint
//! merging) its mass, centre of mass (x, y, z) and one scale of its whole
//! rotational inertia about the centre of mass; for each actuated joint the
//! position of its origin (x, y, z). Mass and inertia get *relative*
//! dispersions (a heavier link is known to the same few per cent), centre of
//! mass and origins *absolute* ones (machining and measurement tolerances in
//! metres).
//!
//! The inertia is scaled as a whole rather than moment by moment because
//! independent moments are not a rigid body: a slender link has two equal
//! large moments and one near zero, so perturbing each by 5 % breaks the
//! triangle inequality I1 + I2 ≥ I3 in about half the draws. A positive
//! multiple of a physical inertia is physical, and the shape of a link's
//! mass distribution is usually better known than its density.
//!
//! *Assumptions* (documented defaults, overridable per link or joint): 5 %
//! on mass and on the inertia scale, 5 mm on the centre of mass, 1 mm on
//! joint origins.

use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::SerialError;
use super::chain::Chain;
use super::inertia::unphysical_inertia;

/// What one entry of the table perturbs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamKind {
    /// The body's mass (kg); relative dispersion.
    Mass,
    /// One coordinate (0 = x, 1 = y, 2 = z) of the body's centre of mass (m); absolute.
    Com(usize),
    /// The factor on the body's whole rotational inertia (1, nominal 1); relative.
    Inertia,
    /// One coordinate of the joint origin (m); absolute.
    Origin(usize),
}

/// Values per actuated joint in a parameter set: the body's mass, centre of
/// mass (3) and inertia scale, then the joint's origin (3).
pub const VALUES_PER_JOINT: usize = 8;

/// Values per body, at the front of a parameter set (bodies first, then origins).
pub const BODY_VALUES: usize = 5;

/// One random parameter: its name (`mass.<link>`, `com.<link>.x`,
/// `inertia.<link>`, `origin.<joint>.x`), nominal value and standard
/// deviation of its zero-mean Gaussian perturbation, in `unit`.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    pub kind: ParamKind,
    /// Index of the body (mass, com, inertia) or joint (origin).
    pub index: usize,
    pub nominal: f64,
    pub std: f64,
    pub unit: &'static str,
}

/// Dispersions of the random-variable model of a URDF robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Dispersions {
    /// Relative standard deviation of every body's mass (1; default 0.05).
    pub mass: f64,
    /// Relative standard deviation of every body's inertia scale (1; default 0.05).
    pub inertia: f64,
    /// Standard deviation of every centre-of-mass coordinate (m; default 0.005).
    pub com: f64,
    /// Standard deviation of every joint-origin coordinate (m; default 0.001).
    pub origin: f64,
    /// Per-link or per-joint values replacing the above: keys `mass.<link>`,
    /// `inertia.<link>` (relative), `com.<link>` (m) and `origin.<joint>` (m),
    /// where `<link>` is the link that names a body (its moving link).
    pub overrides: BTreeMap<String, f64>,
}

impl Default for Dispersions {
    fn default() -> Dispersions {
        Dispersions { mass: 0.05, inertia: 0.05, com: 0.005, origin: 0.001, overrides: BTreeMap::new() }
    }
}

/// A drawn parameter set that is not a physical robot, naming the body.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{what}: {reason}")]
pub struct Unphysical {
    pub what: String,
    pub reason: String,
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl Chain {
    /// The parameter table under `dispersions`; an override naming no link
    /// or joint of the chain, or a dispersion that is negative or not
    /// finite, is refused by name.
    pub fn parameters(&self, dispersions: &Dispersions) -> Result<Vec<Param>, SerialError> {
        let mut used = 0;
        let mut pick = |group: &str, name: &str, default: f64| -> Result<f64, SerialError> {
            let key = format!("{group}.{name}");
            let value = match dispersions.overrides.get(&key) {
                Some(&v) => {
                    used += 1;
                    v
                }
                None => default,
            };
            if !(value >= 0.0) || !value.is_finite() {
                return Err(SerialError::Value {
                    field: key,
                    reason: format!("dispersion {value} must be finite and >= 0"),
                });
            }
            Ok(value)
        };
        let mut table = Vec::with_capacity(VALUES_PER_JOINT * self.dof());
        for (i, body) in self.bodies.iter().enumerate() {
            let link = &body.link;
            let mass = pick("mass", link, dispersions.mass)?;
            table.push(Param {
                name: format!("mass.{link}"),
                kind: ParamKind::Mass,
                index: i,
                nominal: body.mass,
                std: mass * body.mass,
                unit: "kg",
            });
            let com = pick("com", link, dispersions.com)?;
            for (a, axis) in AXES.iter().enumerate() {
                table.push(Param {
                    name: format!("com.{link}.{axis}"),
                    kind: ParamKind::Com(a),
                    index: i,
                    nominal: body.com[a],
                    std: com,
                    unit: "m",
                });
            }
            let inertia = pick("inertia", link, dispersions.inertia)?;
            table.push(Param {
                name: format!("inertia.{link}"),
                kind: ParamKind::Inertia,
                index: i,
                nominal: 1.0,
                std: inertia,
                unit: "1",
            });
        }
        for (i, joint) in self.joints.iter().enumerate() {
            let origin = pick("origin", &joint.name, dispersions.origin)?;
            for (a, axis) in AXES.iter().enumerate() {
                let name = format!("origin.{}.{axis}", joint.name);
                table.push(Param {
                    name,
                    kind: ParamKind::Origin(a),
                    index: i,
                    nominal: joint.origin.position[a],
                    std: origin,
                    unit: "m",
                });
            }
        }
        if used != dispersions.overrides.len() {
            let known: Vec<String> = self
                .bodies
                .iter()
                .flat_map(|b| ["mass", "com", "inertia"].map(|g| format!("{g}.{}", b.link)))
                .chain(self.joints.iter().map(|j| format!("origin.{}", j.name)))
                .collect();
            let unknown: Vec<&String> = dispersions.overrides.keys().filter(|k| !known.contains(k)).collect();
            return Err(SerialError::Value {
                field: unknown.iter().map(|k| k.as_str()).collect::<Vec<_>>().join(", "),
                reason: format!("names no body or joint of the chain; the names are {}", known.join(", ")),
            });
        }
        Ok(table)
    }

    /// The chain with the parameter values `values` (in the order of
    /// [`Chain::parameters`], [`VALUES_PER_JOINT`] per joint; the inertia
    /// scale multiplies this chain's inertia), or why they
    /// are not a physical robot: a mass or an inertia scale ≤ 0 (the engine
    /// redraws such a set and counts it).
    pub fn with_values(&self, values: &[f64]) -> Result<Chain, Unphysical> {
        let n = self.dof();
        let len = VALUES_PER_JOINT * n;
        assert_eq!(values.len(), len, "a parameter set of {n} joints has {len} values");
        let mut chain = self.clone();
        for (i, body) in chain.bodies.iter_mut().enumerate() {
            let v = &values[BODY_VALUES * i..BODY_VALUES * (i + 1)];
            if !(v[0] > 0.0) || !v[0].is_finite() {
                return Err(Unphysical {
                    what: format!("mass.{}", body.link),
                    reason: format!("drawn mass {} kg is not > 0", v[0]),
                });
            }
            body.mass = v[0];
            body.com = Vector3::new(v[1], v[2], v[3]);
            if !(v[4] > 0.0) || !v[4].is_finite() {
                return Err(Unphysical {
                    what: format!("inertia.{}", body.link),
                    reason: format!("drawn inertia scale {} is not > 0", v[4]),
                });
            }
            body.inertia *= v[4];
            if let Some(reason) = unphysical_inertia(&body.inertia) {
                return Err(Unphysical { what: format!("inertia.{}", body.link), reason: format!("drawn {reason}") });
            }
        }
        for (i, joint) in chain.joints.iter_mut().enumerate() {
            let v = &values[BODY_VALUES * n + 3 * i..BODY_VALUES * n + 3 * (i + 1)];
            joint.origin.position = Vector3::new(v[0], v[1], v[2]);
        }
        Ok(chain)
    }

    /// The nominal values, in table order.
    pub fn nominal_values(&self) -> Vec<f64> {
        self.parameters(&Dispersions::default())
            .expect("the default dispersions are valid")
            .iter()
            .map(|p| p.nominal)
            .collect()
    }
}
