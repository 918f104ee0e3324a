//! What a metric is and how an axis names it, from the metric's name: one
//! table for every front end (the command line's figures, the dashboard's
//! charts), beside the mechanisms that name the metrics.
//!
//! `stats.csv` and the server's columns carry only metric names, so
//! everything a reader needs on an axis (what the quantity measures, its
//! unit, which joint a `q_i` is) is derived from the name here, with the
//! mechanism's name and coordinates (`shoulder (rad)`) for a URDF robot's
//! joints. A metric this table does not know keeps its own name and no
//! unit rather than a guessed one.

/// What a metric measures, which decides the figures it belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `e_...`: the distance to the task's final target.
    Target,
    /// `track_...`: the error against the reference trajectory at that step.
    Tracking,
    /// `dev_...`: the deviation from the nominal sample at that step.
    Deviation,
    /// `tau`, `tau_max`: the commanded torques.
    Effort,
    /// Anything else: the mechanism's response (coordinates, joint angles).
    Response,
}

impl Kind {
    pub fn of(metric: &str) -> Kind {
        if metric.starts_with("e_") {
            Kind::Target
        } else if metric.starts_with("track_") {
            Kind::Tracking
        } else if metric.starts_with("dev_") {
            Kind::Deviation
        } else if metric == "tau" || metric.starts_with("tau_") {
            Kind::Effort
        } else {
            Kind::Response
        }
    }

    /// The words a figure's title uses for metrics of this kind.
    pub fn describe(self) -> &'static str {
        match self {
            Kind::Target => "distance to the final target",
            Kind::Tracking => "error against the reference trajectory",
            Kind::Deviation => "deviation from the nominal sample",
            Kind::Effort => "commanded torque",
            Kind::Response => "response",
        }
    }
}

/// The metrics that show the spread of the uncertain series, in the order
/// a figure draws them: the deviations from the nominal sample, then the
/// tracking errors (a distance to the final target hides a spread of
/// 1e-4 m under its own decrease of 0.1 m). Empty where there are none.
pub fn spread(available: &[String]) -> Vec<String> {
    let of = |kind: Kind| available.iter().filter(move |m| Kind::of(m) == kind).cloned();
    of(Kind::Deviation).chain(of(Kind::Tracking)).collect()
}

/// How a figure names a metric: in the paper's notation, with the joint's
/// name for a `q_i` of a URDF robot (`coordinates` as
/// [`super::Mechanism::coordinates`] gives them).
pub fn quantity(metric: &str, coordinates: &[String]) -> String {
    let greek = |base: &str| match base {
        "phi" => "φ".to_string(),
        other => other.to_string(),
    };
    if let Some(i) = joint_index(metric)
        && let Some((joint, _)) = coordinates.get(i).and_then(|c| split_unit(c))
    {
        return format!("{metric} ({joint})");
    }
    match metric {
        "x_e" => "x_E".into(),
        "y_e" => "y_E".into(),
        "phi_e" => "φ_E".into(),
        "delta" => "δ".into(),
        "tau" => "τ".into(),
        "tau_max" => "τ_max".into(),
        _ => match metric.split_once('_') {
            Some((prefix @ ("e" | "track" | "dev"), base)) => format!("{prefix}_{}", greek(base)),
            _ => metric.to_string(),
        },
    }
}

/// The unit of a metric of mechanism `mechanism` (its name: `prrr3`,
/// `arm2r`, `urdf`; empty when unknown), `None` where the name does not tell it.
pub fn unit(metric: &str, mechanism: &str, coordinates: &[String]) -> Option<String> {
    if let Some(i) = joint_index(metric) {
        // A URDF robot's joint: its own unit; a revolute joint without the study at hand.
        let own = coordinates.get(i).and_then(|c| split_unit(c)).map(|(_, u)| u.to_string());
        return Some(own.unwrap_or_else(|| "rad".into()));
    }
    let unit = match metric {
        "x_e" | "y_e" | "delta" => "m",
        "phi_e" => "rad",
        "tau" | "tau_max" => return Some(torque_unit(mechanism, coordinates).into()),
        _ => match metric.split_once('_') {
            Some(("e" | "track" | "dev", "x")) => "m",
            Some(("e" | "track" | "dev", "phi" | "q")) => "rad",
            _ => return None,
        },
    };
    Some(unit.into())
}

/// An axis label: `dev_x [m]`, or the quantity alone without a unit.
pub fn axis(metric: &str, mechanism: &str, coordinates: &[String]) -> String {
    let quantity = quantity(metric, coordinates);
    match unit(metric, mechanism, coordinates) {
        Some(unit) => format!("{quantity} [{unit}]"),
        None => quantity,
    }
}

/// The unit of a torque norm: N m for revolute actuators, N for prismatic
/// ones, both where a mechanism has both (the 3-(P)RRR: three revolute
/// joints and the prismatic δ, docs/model.md section 1).
fn torque_unit(mechanism: &str, coordinates: &[String]) -> &'static str {
    match mechanism {
        "arm2r" => "N m",
        "urdf" => {
            let units: Vec<&str> = coordinates.iter().filter_map(|c| split_unit(c)).map(|(_, u)| u).collect();
            if units.iter().all(|u| *u == "rad") {
                "N m"
            } else if units.iter().all(|u| *u == "m") {
                "N"
            } else {
                "N m or N"
            }
        }
        _ => "N m or N",
    }
}

/// `Some(i)` for the joint metric `q_{i+1}`.
fn joint_index(metric: &str) -> Option<usize> {
    let n: usize = metric.strip_prefix("q_")?.parse().ok()?;
    n.checked_sub(1)
}

/// `("shoulder", "rad")` from a coordinate `shoulder (rad)`.
fn split_unit(coordinate: &str) -> Option<(&str, &str)> {
    let (name, rest) = coordinate.rsplit_once(" (")?;
    Some((name, rest.strip_suffix(')')?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Mechanism;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn every_metric_the_engine_reports_has_its_unit() {
        for (metric, expected) in [
            ("e_x", "m"),
            ("e_phi", "rad"),
            ("x_e", "m"),
            ("y_e", "m"),
            ("phi_e", "rad"),
            ("delta", "m"),
            ("track_x", "m"),
            ("track_phi", "rad"),
            ("dev_x", "m"),
            ("dev_phi", "rad"),
            ("tau", "N m or N"),
            ("tau_max", "N m or N"),
        ] {
            assert_eq!(unit(metric, "prrr3", &[]).as_deref(), Some(expected), "{metric}");
        }
        let arm = names(&["shoulder (rad)", "slide (m)"]);
        for (metric, expected) in
            [("e_q", "rad"), ("track_q", "rad"), ("dev_q", "rad"), ("q_1", "rad"), ("q_2", "m"), ("tau", "N m or N")]
        {
            assert_eq!(unit(metric, "urdf", &arm).as_deref(), Some(expected), "{metric}");
        }
        assert_eq!(unit("tau", "urdf", &names(&["a (rad)", "b (rad)"])).as_deref(), Some("N m"));
        assert_eq!(unit("tau_max", "arm2r", &[]).as_deref(), Some("N m"));
        assert_eq!(unit("cond", "urdf", &arm), None, "an unknown metric gets no guessed unit");
        for builtin in ["prrr3", "arm2r"] {
            let mechanism = crate::AnyMechanism::builtin(builtin).unwrap();
            let coordinates = mechanism.coordinates();
            for metric in mechanism.metric_names() {
                assert!(unit(&metric, builtin, &coordinates).is_some(), "{builtin} {metric} has a unit");
            }
        }
    }

    #[test]
    fn a_joint_is_named_after_the_robot_and_an_axis_carries_the_unit() {
        let arm = names(&["shoulder_pan_joint (rad)", "elbow (rad)"]);
        assert_eq!(quantity("q_1", &arm), "q_1 (shoulder_pan_joint)");
        assert_eq!(quantity("q_2", &arm), "q_2 (elbow)");
        assert_eq!(quantity("q_3", &arm), "q_3", "no such joint: the metric's own name");
        assert_eq!(quantity("q_1", &[]), "q_1");
        assert_eq!(quantity("e_phi", &arm), "e_φ");
        assert_eq!(quantity("dev_phi", &arm), "dev_φ");
        assert_eq!(quantity("phi_e", &arm), "φ_E");
        assert_eq!(quantity("tau_max", &arm), "τ_max");
        assert_eq!(axis("dev_x", "prrr3", &[]), "dev_x [m]");
        assert_eq!(axis("q_1", "urdf", &arm), "q_1 (shoulder_pan_joint) [rad]");
        assert_eq!(axis("cond", "urdf", &arm), "cond");
    }

    #[test]
    fn kinds_follow_the_prefix_and_the_spread_is_deviations_then_tracking() {
        assert_eq!(Kind::of("e_x"), Kind::Target);
        assert_eq!(Kind::of("track_phi"), Kind::Tracking);
        assert_eq!(Kind::of("dev_q"), Kind::Deviation);
        assert_eq!(Kind::of("tau_max"), Kind::Effort);
        assert_eq!(Kind::of("delta"), Kind::Response);
        assert_eq!(Kind::of("q_3"), Kind::Response);
        let engine = names(&["e_x", "e_phi", "x_e", "track_x", "track_phi", "dev_x", "dev_phi", "tau", "tau_max"]);
        assert_eq!(spread(&engine), names(&["dev_x", "dev_phi", "track_x", "track_phi"]));
        assert!(spread(&names(&["e_x", "e_phi"])).is_empty());
    }
}
