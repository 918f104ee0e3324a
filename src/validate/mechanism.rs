//! The `[mechanism]` table: a built-in robot or a URDF one, with its
//! nominal parameters.

use std::collections::BTreeMap;

use super::Checker;
use super::checker::{cut, quoted};
use crate::mechanism::urdf::{self, DISPERSIONS, URDF, Urdf, UrdfSpec};
use crate::mechanism::{AnyMechanism, Domain, MAX_METRICS, Mechanism};
use crate::plan::{bounds, groups};
use crate::serial::{DEFAULT_GRAVITY, SerialError};
use crate::study::{MechanismSpec, Numbers, ParametricSpec};

/// Resolves a parameter table: `values` (flat defaults) with `overrides` by name.
pub(super) fn apply_overrides(
    ck: &mut Checker,
    section: &str,
    kind: &dyn Mechanism,
    overrides: &std::collections::BTreeMap<String, Numbers>,
    values: &mut [f64],
) {
    for (name, given) in overrides {
        let field = format!("{section}.{}", cut(name));
        let Some((def, range)) = groups(kind).find(|(d, _)| &d.name == name) else {
            let allowed: Vec<&str> = kind.table().iter().map(|d| d.name.as_str()).collect();
            ck.refuse(field, format!("unknown parameter of {}; allowed: {}", kind.name(), allowed.join(", ")));
            continue;
        };
        if let Some(v) = ck.vector(&field, given, def.len()) {
            values[range].copy_from_slice(&v);
        }
    }
}

/// The mechanism asked for with its nominal parameters, or `None` with its
/// refusals (a refused mechanism has no sizes to judge the rest by).
pub(super) fn check_mechanism(
    ck: &mut Checker,
    spec: &MechanismSpec,
    parametric: &ParametricSpec,
) -> Option<(AnyMechanism, Vec<f64>)> {
    let name = spec.kind.as_deref().unwrap_or("prrr3");
    let serial = name == URDF;
    if !serial {
        let given = [
            ("mechanism.urdf", spec.urdf.is_some() || spec.urdf_text.is_some()),
            ("mechanism.base_link", spec.base_link.is_some()),
            ("mechanism.tip_link", spec.tip_link.is_some()),
            ("mechanism.gravity", spec.gravity.is_some()),
            ("mechanism.gear", spec.gear.is_some()),
            ("mechanism.damping", spec.damping.is_some()),
            ("mechanism.locked", !spec.locked.is_empty()),
            ("uncertainty.parametric.dispersion", !parametric.dispersion.is_empty()),
        ];
        for (field, _) in given.iter().filter(|(_, given)| *given) {
            ck.refuse(*field, format!("applies only to mechanism.kind = \"{URDF}\" (got {})", quoted(name)));
        }
    }
    let kind = if serial {
        check_urdf(ck, spec, &parametric.dispersion).map(AnyMechanism::Urdf)?
    } else {
        let Some(kind) = AnyMechanism::builtin(name) else {
            ck.refuse(
                "mechanism.kind",
                format!("unknown value {}; allowed: {}, {URDF}", quoted(name), AnyMechanism::BUILTIN.join(", ")),
            );
            return None;
        };
        kind
    };
    let metrics = kind.metric_names().len();
    if metrics > MAX_METRICS {
        ck.refuse("mechanism.kind", format!("reports {metrics} metrics; at most {MAX_METRICS} are allowed"));
    }
    if !(1..=crate::mechanism::MAX_COORDINATES).contains(&kind.dof()) {
        ck.refuse(
            "mechanism.kind",
            format!("has {} coordinates; between 1 and {} are allowed", kind.dof(), crate::mechanism::MAX_COORDINATES),
        );
    }
    let mut nominal = kind.nominal_values();
    apply_overrides(ck, "mechanism.parameters", &kind, &spec.parameters, &mut nominal);
    for (def, range) in groups(&kind) {
        let field = format!("mechanism.parameters.{}", def.name);
        let values = &nominal[range];
        // A number given once is judged once, where it was taken (a refused one was not).
        let given = match spec.parameters.get(&def.name) {
            Some(Numbers::Scalar(x)) if x.is_finite() => Numbers::Scalar(*x),
            _ => Numbers::List(values.to_vec()),
        };
        ck.each(&field, &given, values, |x| match def.domain {
            Domain::Positive if !(x > 0.0) => Some(format!("must be > 0 {} (got {x})", def.unit)),
            Domain::Sign if x != 1.0 && x != -1.0 => Some(format!("must be +1 or -1 (got {x})")),
            _ => None,
        });
    }
    if let AnyMechanism::Urdf(robot) = &kind
        && !ck.errors.iter().any(|e| e.field.starts_with("mechanism.parameters"))
        && let Some(reason) = robot.unphysical(&nominal)
    {
        ck.refuse("mechanism.parameters", format!("the nominal robot is not physical: {reason}"));
    }
    Some((kind, nominal))
}

/// The URDF robot of `spec`, or `None` with its refusals.
fn check_urdf(ck: &mut Checker, spec: &MechanismSpec, dispersion: &BTreeMap<String, f64>) -> Option<Urdf> {
    let Some(text) = &spec.urdf_text else {
        ck.refuse(
            "mechanism.urdf",
            "a URDF robot needs its file: give mechanism.urdf, the path of a URDF file relative to the study \
             file (whoever reads the study sends the file's text as mechanism.urdf_text)",
        );
        return None;
    };
    if text.len() > bounds::MAX_URDF_BYTES {
        let message = format!("the URDF text has {} bytes; at most {} are allowed", text.len(), bounds::MAX_URDF_BYTES);
        ck.refuse("mechanism.urdf", message);
        return None;
    }
    let errors_before = ck.refusals();
    let gravity = spec.gravity.clone().unwrap_or(DEFAULT_GRAVITY.to_vec());
    let gravity = ck.vector("mechanism.gravity", &Numbers::List(gravity), 3);
    for (key, &value) in dispersion {
        let field = format!("uncertainty.parametric.dispersion.{}", cut(key));
        if !key.contains('.') && !DISPERSIONS.contains(&key.as_str()) {
            let message = format!(
                "unknown dispersion; allowed: {}, or one of them .<link> (.<joint> for origin)",
                DISPERSIONS.join(", ")
            );
            ck.refuse(field, message);
        } else if !(value >= 0.0) || !value.is_finite() {
            ck.refuse(field, format!("must be a finite number >= 0 (got {value})"));
        }
    }
    let (base, tip) = (spec.base_link.as_deref(), spec.tip_link.as_deref());
    let chain = match crate::serial::Chain::from_urdf_locking(text, base, tip, &spec.locked) {
        Ok(chain) => chain,
        Err(e) => {
            refuse_serial(ck, &e);
            return None;
        }
    };
    let gear = match &spec.gear {
        None => None,
        Some(given) => {
            let gear = ck.vector("mechanism.gear", given, chain.dof());
            if let Some(gear) = &gear {
                ck.each("mechanism.gear", given, gear, |g| (!(g > 0.0)).then(|| format!("must be > 0 (got {g})")));
            }
            gear
        }
    };
    let damping = match &spec.damping {
        None => None,
        Some(given) => {
            let damping = ck.vector("mechanism.damping", given, chain.dof());
            if let Some(damping) = &damping {
                // `vector` has refused what is not finite.
                let wrong = |d: f64| {
                    (!(d >= 0.0)).then(|| format!("must be a finite number >= 0 (N m s/rad or N s/m; got {d})"))
                };
                ck.each("mechanism.damping", given, damping, wrong);
            }
            damping
        }
    };
    if ck.refusals() > errors_before {
        return None;
    }
    let spec = UrdfSpec {
        text: text.clone(),
        path: spec.urdf.clone(),
        // Resolved, so that the plan's own study gives back the same plan.
        base_link: Some(chain.base_link.clone()),
        tip_link: Some(chain.tip_link.clone()),
        gravity: nalgebra::Vector3::from_column_slice(&gravity?),
        gear: Some(gear.unwrap_or_else(|| chain.joints.iter().map(|j| j.gear).collect())),
        damping: Some(damping.unwrap_or_else(|| chain.joints.iter().map(|j| j.damping).collect())),
        // Every locked joint's position, chosen or not, so that the plan's study says them all
        // (a mimic joint's follows from its leader's).
        locked: chain.locked.iter().filter(|j| j.mimics.is_none()).map(|j| (j.name.clone(), j.position)).collect(),
        dispersions: urdf::dispersions(dispersion),
    };
    Urdf::new(spec).map_err(|e| refuse_serial(ck, &e)).ok()
}

/// A refused URDF robot, under the field it concerns.
fn refuse_serial(ck: &mut Checker, e: &SerialError) {
    let message = e.naming("mechanism.base_link", "mechanism.tip_link");
    let field = match e {
        SerialError::Value { field, reason } => {
            ck.refuse(format!("uncertainty.parametric.dispersion.{}", cut(field)), reason.clone());
            return;
        }
        SerialError::Locked { joint, reason } => {
            ck.refuse(format!("mechanism.locked.{}", cut(joint)), reason.clone());
            return;
        }
        SerialError::Structure(m)
            if m.starts_with("unknown base link") || m.contains("with base_link") || m.starts_with("no link hangs") =>
        {
            "mechanism.base_link"
        }
        SerialError::Structure(m) if m.contains("tip link") || m.contains("tip_link") => "mechanism.tip_link",
        _ => "mechanism.urdf",
    };
    ck.refuse(field, message);
}
