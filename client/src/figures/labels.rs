//! What a metric is and how an axis names it.
//!
//! `stats.csv` carries only metric names, so everything a reader needs on an
//! axis (what the quantity measures, its unit, which joint a `q_i` is) is
//! derived from the name here, with the study's coordinates for a URDF
//! robot's joints. A metric this table does not know keeps its own name and
//! no unit rather than a guessed one.

use crate::results::About;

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

/// How a figure names a metric: in the paper's notation, with the joint's
/// name for a `q_i` of a URDF robot.
pub fn quantity(metric: &str, about: &About) -> String {
    let greek = |base: &str| match base {
        "phi" => "φ".to_string(),
        other => other.to_string(),
    };
    if let Some(i) = joint_index(metric)
        && let Some((joint, _)) = about.coordinates.get(i).and_then(|c| split_unit(c))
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

/// The unit of a metric, `None` where the name does not tell it.
pub fn unit(metric: &str, about: &About) -> Option<String> {
    if let Some(i) = joint_index(metric) {
        // A URDF robot's joint: its own unit; a revolute joint without the study at hand.
        let own = about.coordinates.get(i).and_then(|c| split_unit(c)).map(|(_, u)| u.to_string());
        return Some(own.unwrap_or_else(|| "rad".into()));
    }
    let unit = match metric {
        "x_e" | "y_e" | "delta" => "m",
        "phi_e" => "rad",
        "tau" | "tau_max" => return Some(torque_unit(about).into()),
        _ => match metric.split_once('_') {
            Some(("e" | "track" | "dev", "x")) => "m",
            Some(("e" | "track" | "dev", "phi" | "q")) => "rad",
            _ => return None,
        },
    };
    Some(unit.into())
}

/// The unit of a torque norm: N m for revolute actuators, N for prismatic
/// ones, both where a mechanism has both (the 3-(P)RRR: three revolute
/// joints and the prismatic δ, docs/model.md section 1).
fn torque_unit(about: &About) -> &'static str {
    match about.mechanism.as_str() {
        "arm2r" => "N m",
        "urdf" => {
            let units: Vec<&str> = about.coordinates.iter().filter_map(|c| split_unit(c)).map(|(_, u)| u).collect();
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

    fn urdf(coordinates: &[&str]) -> About {
        About {
            name: "arm".into(),
            mechanism: "urdf".into(),
            coordinates: coordinates.iter().map(|c| c.to_string()).collect(),
        }
    }

    #[test]
    fn every_metric_the_engine_reports_has_its_unit() {
        let prrr3 = About { mechanism: "prrr3".into(), ..About::default() };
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
            assert_eq!(unit(metric, &prrr3).as_deref(), Some(expected), "{metric}");
        }
        let arm = urdf(&["shoulder (rad)", "slide (m)"]);
        for (metric, expected) in
            [("e_q", "rad"), ("track_q", "rad"), ("dev_q", "rad"), ("q_1", "rad"), ("q_2", "m"), ("tau", "N m or N")]
        {
            assert_eq!(unit(metric, &arm).as_deref(), Some(expected), "{metric}");
        }
        assert_eq!(unit("tau", &urdf(&["a (rad)", "b (rad)"])).as_deref(), Some("N m"));
        assert_eq!(unit("tau_max", &About { mechanism: "arm2r".into(), ..About::default() }).as_deref(), Some("N m"));
        assert_eq!(unit("cond", &arm), None, "an unknown metric gets no guessed unit");
    }

    #[test]
    fn a_joint_is_named_after_the_robot_where_the_study_is_known() {
        let arm = urdf(&["shoulder_pan_joint (rad)", "elbow (rad)"]);
        assert_eq!(quantity("q_1", &arm), "q_1 (shoulder_pan_joint)");
        assert_eq!(quantity("q_2", &arm), "q_2 (elbow)");
        assert_eq!(quantity("q_3", &arm), "q_3", "no such joint: the metric's own name");
        assert_eq!(quantity("q_1", &About::default()), "q_1");
        assert_eq!(quantity("e_phi", &arm), "e_φ");
        assert_eq!(quantity("dev_phi", &arm), "dev_φ");
        assert_eq!(quantity("phi_e", &arm), "φ_E");
        assert_eq!(quantity("tau_max", &arm), "τ_max");
    }

    #[test]
    fn kinds_follow_the_prefix() {
        assert_eq!(Kind::of("e_x"), Kind::Target);
        assert_eq!(Kind::of("track_phi"), Kind::Tracking);
        assert_eq!(Kind::of("dev_q"), Kind::Deviation);
        assert_eq!(Kind::of("tau_max"), Kind::Effort);
        assert_eq!(Kind::of("delta"), Kind::Response);
        assert_eq!(Kind::of("q_3"), Kind::Response);
    }
}
