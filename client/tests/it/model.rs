//! `rmuq model`: the real binary on the example robots and on broken files.

use crate::common::*;

const ROBOTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/robots");

fn json(o: &std::process::Output) -> serde_json::Value {
    ok(o);
    serde_json::from_str(&stdout(o)).unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(o)))
}

fn matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()).collect()
}

#[test]
fn model_prints_the_matrices_of_the_planar_arm() {
    let urdf = format!("{ROBOTS}/planar2r.urdf");
    let o = run(&["model", &urdf, "--q", "0.3,-1.2", "--qd", "0.5,-0.25"]);
    let v = json(&o);
    assert_eq!(v["joints"], serde_json::json!(["shoulder", "elbow"]));
    // docs/model.md section 7 with L = 0.5, m = 1, a = 0.25, I = m L^2 / 12.
    let (c2, s2) = ((-1.2f64).cos(), (-1.2f64).sin());
    let i = 0.25 / 12.0;
    let m11 = 2.0 * i + 0.0625 + (0.25 + 0.0625 + 0.25 * c2);
    let m12 = i + 0.0625 + 0.125 * c2;
    let h = 0.125 * s2;
    let expected_m = [[m11, m12], [m12, i + 0.0625]];
    let expected_c = [[-h * -0.25, -h * 0.25], [h * 0.5, 0.0]];
    for (got, want) in [(matrix(&v["M"]), expected_m), (matrix(&v["C"]), expected_c)] {
        for r in 0..2 {
            for c in 0..2 {
                assert!((got[r][c] - want[r][c]).abs() < 1e-12, "{got:?} vs {want:?}");
            }
        }
    }
    assert_eq!(matrix(&v["B"]), vec![vec![1.0, 0.0], vec![0.0, 1.0]]);
    let g: Vec<f64> = v["g"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!(g.iter().all(|x| x.abs() < 1e-12), "{g:?}");
    let tip: Vec<f64> = v["tip_position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let want = [0.5 * 0.3f64.cos() + 0.5 * (-0.9f64).cos(), 0.5 * 0.3f64.sin() + 0.5 * (-0.9f64).sin(), 0.0];
    for k in 0..3 {
        assert!((tip[k] - want[k]).abs() < 1e-12, "{tip:?}");
    }
}

#[test]
fn model_defaults_to_rest_and_takes_gravity_and_links() {
    let urdf = format!("{ROBOTS}/panda.urdf");
    let v = json(&run(&["model", &urdf]));
    assert_eq!(v["joints"].as_array().unwrap().len(), 7);
    assert_eq!(matrix(&v["M"]).len(), 7);
    assert!(matrix(&v["C"]).iter().flatten().all(|&x| x == 0.0), "C at rest is zero");
    // Without gravity nothing needs holding.
    let v = json(&run(&["model", &urdf, "--gravity", "0,0,0"]));
    assert!(v["g"].as_array().unwrap().iter().all(|x| x.as_f64() == Some(0.0)));
    // A shorter chain, named by its links.
    let v = json(&run(&["model", &urdf, "--base-link", "panda_link2", "--tip-link", "panda_link4"]));
    assert_eq!(v["joints"], serde_json::json!(["panda_joint3", "panda_joint4"]));
}

/// Runs `rmuq model` on `text` written as a file and returns the error line.
fn refused(dir: &std::path::Path, text: &str, extra: &[&str], code: i32) -> String {
    let path = dir.join("robot.urdf");
    std::fs::write(&path, text).unwrap();
    let mut args = vec!["model", path.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(code), "stdout {}\nstderr {}", stdout(&o), stderr(&o));
    assert!(stdout(&o).is_empty(), "{}", stdout(&o));
    stderr(&o)
}

#[test]
fn model_refuses_bad_robots_with_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let arm = std::fs::read_to_string(format!("{ROBOTS}/planar2r.urdf")).unwrap();

    let missing = dir.path().join("nowhere.urdf");
    let o = run(&["model", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).starts_with(&format!("error: cannot read {}", missing.display())), "{}", stderr(&o));

    let e = refused(dir.path(), "<robot name=\"x\"><link name=\"a\">", &[], 2);
    assert!(e.contains("robot.urdf: cannot read the URDF: "), "{e}");

    let e = refused(dir.path(), &arm, &["--tip-link", "gripper"], 2);
    assert!(e.contains("unknown tip link 'gripper': the file's links are base, link1, link2, tool"), "{e}");

    let looped = arm.replace(
        "<link name=\"tool\"/>",
        "<link name=\"tool\"/><joint name=\"brace\" type=\"fixed\"><parent link=\"base\"/><child link=\"link2\"/></joint>",
    );
    let e = refused(dir.path(), &looped, &[], 2);
    assert!(e.contains("link 'link2' has two parents (joints 'elbow' and 'brace'): a closed loop"), "{e}");

    let massless = arm.replacen("<mass value=\"1\"/>", "<mass value=\"0\"/>", 1).replacen(
        "ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"0.020833333333333332\" iyz=\"0\" izz=\"0.020833333333333332\"",
        "ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"",
        1,
    );
    let e = refused(dir.path(), &massless, &[], 2);
    assert!(e.contains("link 'link1': mass is 0 kg; a moving body needs a mass > 0"), "{e}");

    // The tip is chosen with a flag here, not with a study's `tip_link`.
    let branched = arm.replace(
        "<link name=\"tool\"/>",
        "<link name=\"tool\"/><joint name=\"cam\" type=\"fixed\"><parent link=\"link1\"/><child link=\"camera\"/></joint><link name=\"camera\"/>",
    );
    let e = refused(dir.path(), &branched, &[], 2);
    assert!(e.contains("several leaves (camera, tool): choose one with --tip-link"), "{e}");
    let rooted = arm.replace("<link name=\"tool\"/>", "<link name=\"tool\"/><link name=\"stand\"/>");
    let e = refused(dir.path(), &rooted, &[], 2);
    assert!(e.contains("several root links (base, stand): choose one with --base-link"), "{e}");

    let e = refused(dir.path(), &arm, &["--q", "0.1,0.2,0.3"], 2);
    assert!(e.contains("--q: has 3 values; the chain from 'base' to 'tool' has 2 joints (shoulder, elbow)"), "{e}");
    let e = refused(dir.path(), &arm, &["--qd", "1"], 2);
    assert!(e.contains("--qd: has 1 values"), "{e}");
    let e = refused(dir.path(), &arm, &["--gravity", "0,-9.81"], 2);
    assert!(e.contains("--gravity: takes three finite values"), "{e}");
}

/// A 7-joint arm with a point-mass force sensor, a hand and two prismatic
/// fingers (one the other's mimic) below its flange, as vendors ship them.
const GRIPPER_ARM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/it/robots/gripper_arm7.urdf");

#[test]
fn model_shows_the_locked_fingers_the_merged_bodies_and_the_files_joint_data() {
    let flange = json(&run(&["model", GRIPPER_ARM, "--tip-link", "flange"]));
    let tcp = json(&run(&["model", GRIPPER_ARM, "--tip-link", "tcp"]));
    // The hand and its fingers count whichever tip is chosen.
    assert_eq!(flange["M"], tcp["M"]);
    assert_eq!(flange["g"], tcp["g"]);
    assert_ne!(flange["tip_position"], tcp["tip_position"]);
    let locked = tcp["locked"].as_array().unwrap();
    let names: Vec<&str> = locked.iter().map(|j| j["joint"].as_str().unwrap()).collect();
    assert_eq!(names, ["finger_joint1", "finger_joint2"]);
    assert_eq!(locked[1]["mimics"], "finger_joint1");
    assert!(locked.iter().all(|j| j["position"] == 0.0 && j["merged_into"] == "link7"), "{locked:?}");
    let last = &tcp["bodies"].as_array().unwrap()[6];
    assert_eq!(last["link"], "link7");
    for link in ["ft_sensor", "hand", "finger_left", "finger_right", "tcp"] {
        assert!(last["merges"].as_array().unwrap().iter().any(|l| l == link), "{link} in {last}");
    }
    // The file's masses, added up by hand: the base does not move.
    let moving = 3.2 + 3.1 + 2.6 + 2.5 + 1.9 + 1.4 + 0.55 + 0.3 + 0.73 + 0.015 + 0.015;
    assert!((tcp["moving_mass"].as_f64().unwrap() - moving).abs() < 1e-12, "{}", tcp["moving_mass"]);
    assert_eq!(tcp["damping"], serde_json::json!([0.5, 0.5, 0.4, 0.4, 0.2, 0.2, 0.1]));
    let metrics: Vec<&str> = tcp["metrics"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
    assert_eq!(metrics.len(), 2 + 7 + 6, "{metrics:?}");
    assert_eq!((metrics[0], metrics[8], metrics[9], metrics[14]), ("e_q", "q_7", "track_q", "tau_max"));
    assert_eq!(tcp["effort_limits"], serde_json::json!([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]));
    assert!(tcp["friction"].as_str().unwrap().starts_with("ignored"), "{}", tcp["friction"]);
}

#[test]
fn model_takes_locked_positions_and_damping_and_refuses_them_by_flag() {
    let open = json(&run(&["model", GRIPPER_ARM, "--tip-link", "tcp", "--locked", "finger_joint1=0.03"]));
    let locked = open["locked"].as_array().unwrap();
    assert_eq!((locked[0]["position"].as_f64(), locked[1]["position"].as_f64()), (Some(0.03), Some(0.03)));
    let closed = json(&run(&["model", GRIPPER_ARM, "--tip-link", "tcp"]));
    assert_ne!(open["M"], closed["M"], "the fingers' place moves the hand's inertia");
    let damped = json(&run(&["model", GRIPPER_ARM, "--tip-link", "tcp", "--damping", "1,1,1,1,1,1,2"]));
    assert_eq!(damped["damping"], serde_json::json!([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 2.0]));

    let dir = tempfile::tempdir().unwrap();
    let arm = std::fs::read_to_string(GRIPPER_ARM).unwrap();
    let e = refused(dir.path(), &arm, &["--tip-link", "tcp", "--locked", "finger_joint1=0.05"], 2);
    assert!(e.contains("--locked finger_joint1: must be within the joint's limits [0, 0.04] (got 0.05)"), "{e}");
    let e = refused(dir.path(), &arm, &["--tip-link", "tcp", "--locked", "finger_joint2=0.01"], 2);
    assert!(e.contains("--locked finger_joint2: mimics 'finger_joint1'"), "{e}");
    let e = refused(dir.path(), &arm, &["--tip-link", "tcp", "--locked", "finger_joint1"], 2);
    assert!(e.contains("--locked: takes JOINT=VALUE"), "{e}");
    let e = refused(dir.path(), &arm, &["--tip-link", "tcp", "--damping", "1,2"], 2);
    assert!(e.contains("--damping: has 2 values; the chain has 7 joints"), "{e}");
}
