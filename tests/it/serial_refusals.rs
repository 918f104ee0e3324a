//! Serial robots from URDF that are refused: each refusal names what is
//! wrong (the joint, the link, the inertia), before any dynamics run.

use nalgebra::Vector3;
use rmuq::serial::{Chain, Robot, SerialError};

use super::serial::{PLANAR2R, Z, chain, joint, link, refusal, refusal_between, robot_text};

fn planar_with(from: &str, to: &str) -> String {
    assert!(PLANAR2R.contains(from), "{from}");
    PLANAR2R.replacen(from, to, 1)
}

#[test]
fn unsupported_joint_types_are_refused_by_name() {
    for kind in ["floating", "planar"] {
        let e = refusal(&planar_with("name=\"elbow\" type=\"continuous\"", &format!("name=\"elbow\" type=\"{kind}\"")));
        assert_eq!(
            e,
            format!("joint 'elbow': type {kind} is not supported (revolute, continuous, prismatic or fixed)")
        );
    }
}

#[test]
fn a_zero_axis_is_refused_by_name() {
    let text = planar_with("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>");
    assert_eq!(refusal(&text), "joint 'shoulder': axis (0, 0, 0) has no direction");
}

#[test]
fn non_positive_mass_is_refused_by_name() {
    let zero = planar_with(
        "<mass value=\"1\"/>\n      <inertia ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"0.020833333333333332\" iyz=\"0\" izz=\"0.020833333333333332\"/>",
        "<mass value=\"0\"/>\n      <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/>",
    );
    assert_eq!(refusal(&zero), "link 'link1': mass is 0 kg; a moving body needs a mass > 0");
    let negative = planar_with("<mass value=\"1\"/>", "<mass value=\"-2\"/>");
    assert_eq!(refusal(&negative), "link 'link1': mass -2 kg must be finite and >= 0");
    let inertia_only = planar_with("<mass value=\"1\"/>", "<mass value=\"0\"/>");
    assert_eq!(refusal(&inertia_only), "link 'link1': has an inertia but mass 0 kg");
}

#[test]
fn unphysical_inertia_is_refused_by_name() {
    let triangle = planar_with(
        "ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"0.020833333333333332\"",
        "ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"0.001\"",
    );
    let e = refusal(&triangle);
    assert!(e.starts_with("link 'link1': inertia fails the triangle inequality"), "{e}");
    let indefinite = planar_with("ixx=\"1e-4\"", "ixx=\"-1e-4\"");
    let e = refusal(&indefinite);
    assert!(e.starts_with("link 'link1': inertia is not positive semi-definite"), "{e}");
    // A link may be a point mass; the body a joint moves may not.
    let point = planar_with(
        "ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"0.020833333333333332\" iyz=\"0\" izz=\"0.020833333333333332\"",
        "ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"",
    );
    let e = refusal(&point);
    assert!(e.starts_with("link 'link1': as a moving body: inertia is not positive definite"), "{e}");
}

#[test]
fn unknown_links_are_refused_by_name() {
    let e = refusal_between(PLANAR2R, Some("plinth"), None);
    assert_eq!(e, "unknown base link 'plinth': the file's links are base, link1, link2, tool");
    let e = refusal_between(PLANAR2R, None, Some("gripper"));
    assert_eq!(e, "unknown tip link 'gripper': the file's links are base, link1, link2, tool");
    let e = refusal(&planar_with("<child link=\"link2\"/>", "<child link=\"link3\"/>"));
    assert_eq!(e, "joint 'elbow' names child link 'link3', which is not defined");
}

#[test]
fn closed_loops_are_refused() {
    // A second parent for link2.
    let two_parents = planar_with(
        "<link name=\"tool\"/>",
        "<link name=\"tool\"/>\n  <joint name=\"brace\" type=\"fixed\"><parent link=\"base\"/><child link=\"link2\"/></joint>",
    );
    assert_eq!(
        refusal(&two_parents),
        "link 'link2' has two parents (joints 'elbow' and 'brace'): a closed loop, which a serial chain cannot have"
    );
    // A cycle with one parent each: base no longer is base's root.
    let cycle = planar_with(
        "<link name=\"tool\"/>",
        "<link name=\"tool\"/>\n  <joint name=\"back\" type=\"fixed\"><parent link=\"tool\"/><child link=\"base\"/></joint>",
    );
    let e = refusal(&cycle);
    assert!(e.contains("form a closed loop"), "{e}");
}

#[test]
fn a_tip_not_below_the_base_is_refused() {
    let e = refusal_between(PLANAR2R, Some("link2"), Some("link1"));
    assert_eq!(e, "tip link 'link1' is not below base link 'link2'");
}

#[test]
fn several_leaves_need_a_tip_link() {
    let branched = planar_with(
        "<link name=\"tool\"/>",
        "<link name=\"tool\"/>\n  <joint name=\"cam\" type=\"fixed\"><parent link=\"link1\"/><child link=\"camera\"/></joint><link name=\"camera\"/>",
    );
    assert_eq!(refusal(&branched), "the tree below 'base' has several leaves (camera, tool): choose one with tip_link");
    // With the tip named, the camera is merged into link1.
    let c = Chain::from_urdf(&branched, None, Some("tool")).unwrap();
    assert_eq!(c.bodies[0].merged, vec!["camera".to_string()]);
}

#[test]
fn a_frame_fixed_to_the_base_is_not_a_tip() {
    // As vendors ship arms: a `base` frame fixed beside the chain, and the
    // tool frame at its end.
    let framed = planar_with(
        "<link name=\"tool\"/>",
        "<link name=\"tool\"/>\n  <joint name=\"frame\" type=\"fixed\"><parent link=\"base\"/>\
         <child link=\"base_frame\"/></joint><link name=\"base_frame\"/>",
    );
    let c = Chain::from_urdf(&framed, None, None).expect("the one leaf a joint moves is the tip");
    assert_eq!(c.tip_link, "tool");
    // A second moved leaf beside it is the user's choice again; the frame is not offered.
    let two = framed.replace(
        "<link name=\"base_frame\"/>",
        "<link name=\"base_frame\"/><joint name=\"cam\" type=\"fixed\"><parent link=\"link1\"/>\
         <child link=\"camera\"/></joint><link name=\"camera\"/>",
    );
    assert_eq!(refusal(&two), "the tree below 'base' has several leaves (camera, tool): choose one with tip_link");
    // The 6-joint arm shaped like a vendor's file: `base_link` carries a
    // fixed `base` frame beside the chain that ends in `flange` and `tool0`.
    let arm6 = Chain::from_urdf(include_str!("robots/arm6.urdf"), None, None).expect("its tip is found");
    assert_eq!((arm6.tip_link.as_str(), arm6.bodies.len()), ("tool0", 6));
}

#[test]
fn a_front_end_names_the_link_choices_its_own_way() {
    let flags = |text: &str, tip: Option<&str>| match Chain::from_urdf(text, None, tip) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.naming("--base-link", "--tip-link"),
    };
    // A leaf that happens to be called tip_link keeps its name.
    let branched = planar_with(
        "<link name=\"tool\"/>",
        "<link name=\"tool\"/>\n  <joint name=\"cam\" type=\"fixed\"><parent link=\"link1\"/><child link=\"tip_link\"/></joint><link name=\"tip_link\"/>",
    );
    assert_eq!(
        flags(&branched, None),
        "the tree below 'base' has several leaves (tip_link, tool): choose one with --tip-link"
    );
    let two_roots = planar_with("<link name=\"base\"/>", "<link name=\"base\"/><link name=\"stand\"/>");
    assert_eq!(flags(&two_roots, None), "the file has several root links (base, stand): choose one with --base-link");
    // A moving branch is locked; a mimic joint on the chain is refused, naming the flag.
    let mimic = planar_with(
        "<joint name=\"elbow\" type=\"continuous\">",
        "<joint name=\"elbow\" type=\"continuous\"><mimic joint=\"shoulder\"/>",
    );
    let e = flags(&mimic, Some("tool"));
    assert!(e.contains("mimics 'shoulder' but moves on the chain") && e.contains("with --tip-link"), "{e}");
    let e = flags(&robot_text(&long_chain(13)), None);
    assert!(e.ends_with("shorten the chain with --base-link or with --tip-link"), "{e}");
}

/// A chain of `joints` revolute joints, one small body on each.
fn long_chain(joints: usize) -> Vec<String> {
    let mut parts = Vec::new();
    let mut parent = "base".to_string();
    for i in 0..joints {
        let child = format!("l{i}");
        parts.push(joint(&format!("j{i}"), "revolute", &parent, &child, [0.0, 0.0, 0.1], Z, [0.0, 0.0, 1.0]));
        parts.push(link(&child, 1.0, [0.0, 0.0, 0.05], [0.01, 0.0, 0.0, 0.01, 0.0, 0.01], Z));
        parent = child;
    }
    parts
}

#[test]
fn more_than_twelve_joints_are_refused_with_the_reason() {
    assert_eq!(chain(&robot_text(&long_chain(12))).dof(), 12);
    let e = refusal(&robot_text(&long_chain(13)));
    assert_eq!(
        e,
        "the chain from 'base' to 'l12' has 13 actuated joints; at most 12 are supported (the engine compiles \
         fixed-size dynamics for each joint count 1..=12, and the random-matrix germs are n x n Wishart matrices): \
         shorten the chain with base_link or with tip_link"
    );
}

#[test]
fn malformed_xml_is_refused() {
    let e = refusal("<robot name=\"x\"><link name=\"a\"></robot>");
    assert!(e.starts_with("cannot read the URDF: "), "{e}");
}

#[test]
fn state_lengths_are_checked_by_name() {
    let r = Robot::new(&chain(PLANAR2R), Vector3::zeros()).unwrap();
    let e = r.evaluate(&[0.0; 3], &[0.0; 2]).unwrap_err();
    assert_eq!(e, SerialError::Value { field: "q".into(), reason: "has 3 values; the robot has 2 joints".into() });
    assert_eq!(r.evaluate(&[0.0; 2], &[0.0]).unwrap_err().to_string(), "qd: has 1 values; the robot has 2 joints");
}
