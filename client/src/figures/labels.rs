//! What a metric is and how an axis names it, for the results at hand.
//!
//! The table itself is the core's ([`rmuq::mechanism::labels`]), which the
//! dashboard's charts read too, so that a figure and a chart label an axis
//! alike; here it is read with what the results tell of their study (the
//! mechanism, and a URDF robot's coordinates).

use crate::results::About;

pub use rmuq::mechanism::labels::Kind;

/// How a figure names a metric: in the paper's notation, with the joint's
/// name for a `q_i` of a URDF robot.
pub fn quantity(metric: &str, about: &About) -> String {
    rmuq::mechanism::labels::quantity(metric, &about.coordinates)
}

/// The unit of a metric, `None` where the name does not tell it.
pub fn unit(metric: &str, about: &About) -> Option<String> {
    rmuq::mechanism::labels::unit(metric, &about.mechanism, &about.coordinates)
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
