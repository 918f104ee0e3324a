//! Robots shaped like vendors' descriptions (tests/it/robots): a 7-joint arm
//! with a point-mass force-torque sensor and mimic fingers, a torso lift
//! under a 7-joint arm with a head on the torso, and a humanoid whose chain
//! from the pelvis to one hand has 12 joints, with a second arm, a head and
//! legs beside it. The joints off the chain are locked (docs/model.md 8);
//! the locked models are checked against the same robots merged by hand
//! (each `*_merged.urdf`), closed forms, Lagrange's and Newton's equations,
//! and the refusals by name; and a 9-joint study runs end to end.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector, Vector3};
use rmuq::mechanism::AnyMechanism;
use rmuq::serial::{Chain, Evaluation, MAX_JOINTS, Robot, SerialError};
use rmuq::{Limits, Plan, RunOptions, RunSummary, Study, Window};

const GRIPPER_ARM7: &str = include_str!("robots/gripper_arm7.urdf");
const GRIPPER_ARM7_MERGED: &str = include_str!("robots/gripper_arm7_merged.urdf");
const TORSO_ARM8: &str = include_str!("robots/torso_arm8.urdf");
const TORSO_ARM8_MERGED: &str = include_str!("robots/torso_arm8_merged.urdf");
const HUMANOID_ARM12: &str = include_str!("robots/humanoid_arm12.urdf");
const HUMANOID_ARM12_MERGED: &str = include_str!("robots/humanoid_arm12_merged.urdf");
const PANDA: &str = include_str!("../../examples/robots/panda.urdf");
const ARM7_DAMPED: &str = include_str!("robots/arm7_damped.urdf");

/// The positions the `*_merged.urdf` files hold their joints at (their
/// header comments list them); a mimic joint follows its leader.
const GRIPPER_LOCKED: &[(&str, f64)] = &[("finger_joint1", 0.03)];
const TORSO_LOCKED: &[(&str, f64)] = &[
    ("l_wheel_joint", 1.3),
    ("r_wheel_joint", -0.7),
    ("head_pan_joint", 0.35),
    ("head_tilt_joint", 0.4),
    ("finger_joint1", 0.02),
];
/// The humanoid's legs, which hang from the pelvis.
const HUMANOID_LEGS_LOCKED: &[(&str, f64)] = &[
    ("left_hip_yaw_joint", 0.1),
    ("left_hip_roll_joint", 0.05),
    ("left_hip_pitch_joint", -0.4),
    ("left_knee_joint", 0.8),
    ("left_ankle_pitch_joint", -0.4),
    ("left_ankle_roll_joint", -0.05),
    ("right_hip_yaw_joint", -0.1),
    ("right_hip_roll_joint", -0.05),
    ("right_hip_pitch_joint", -0.4),
    ("right_knee_joint", 0.8),
    ("right_ankle_pitch_joint", -0.4),
    ("right_ankle_roll_joint", 0.05),
];
/// The humanoid's joints off the chain above the torso: head, right arm, fingers.
const HUMANOID_UPPER_LOCKED: &[(&str, f64)] = &[
    ("neck_yaw_joint", 0.2),
    ("neck_pitch_joint", 0.3),
    ("right_clavicle_yaw_joint", 0.1),
    ("right_clavicle_roll_joint", -0.15),
    ("right_shoulder_pitch_joint", 0.3),
    ("right_shoulder_roll_joint", -0.2),
    ("right_shoulder_yaw_joint", 0.4),
    ("right_elbow_joint", -1.0),
    ("right_wrist_yaw_joint", 0.25),
    ("right_wrist_pitch_joint", -0.3),
    ("right_wrist_roll_joint", 0.2),
    ("right_index_joint", 0.6),
    ("left_thumb_joint", 0.5),
];

fn gravity() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -9.81)
}

fn positions(lists: &[&[(&str, f64)]]) -> BTreeMap<String, f64> {
    lists.iter().flat_map(|l| l.iter()).map(|&(name, x)| (name.to_string(), x)).collect()
}

fn chain(text: &str, base: Option<&str>, tip: &str, locked: &BTreeMap<String, f64>) -> Chain {
    Chain::from_urdf_locking(text, base, Some(tip), locked).unwrap_or_else(|e| panic!("{tip}: {e}"))
}

fn robot(chain: &Chain) -> Robot {
    Robot::new(chain, gravity()).unwrap_or_else(|e| panic!("{e}"))
}

fn refusal(text: &str, base: Option<&str>, tip: &str, locked: &[(&str, f64)]) -> SerialError {
    match Chain::from_urdf_locking(text, base, Some(tip), &positions(&[locked])) {
        Ok(c) => panic!("accepted, with {} joints", c.dof()),
        Err(e) => e,
    }
}

/// `text` with the first `from` after the start of link `link` replaced by `to`.
fn edit_link(text: &str, link: &str, from: &str, to: &str) -> String {
    let start = text.find(&format!("<link name=\"{link}\"")).expect("the link is in the file");
    let at = start + text[start..].find(from).expect("the text is in the link");
    format!("{}{to}{}", &text[..at], &text[at + from.len()..])
}

/// Every link's mass as the file writes it, read from the text alone (0 for
/// a link without one).
fn file_masses(text: &str) -> Vec<(String, f64)> {
    text.split("<link name=\"")
        .skip(1)
        .map(|rest| {
            let name = &rest[..rest.find('"').unwrap()];
            let own = &rest[..rest.find("<joint").unwrap_or(rest.len())];
            let mass = own.split("<mass value=\"").nth(1).map_or(0.0, |m| m[..m.find('"').unwrap()].parse().unwrap());
            (name.to_string(), mass)
        })
        .collect()
}

/// Uniform numbers from a 64-bit linear congruential generator (L'Ecuyer's
/// multiplier), deterministic so that a failure names its state.
struct States(u64);

impl States {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_mul(2862933555777941757).wrapping_add(3037000493);
        lo + (hi - lo) * (self.0 >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    fn vector(&mut self, n: usize, half_width: f64) -> DVector<f64> {
        DVector::from_fn(n, |_, _| self.uniform(-half_width, half_width))
    }
}

fn evaluate(robot: &Robot, q: &DVector<f64>, qd: &DVector<f64>) -> Evaluation {
    robot.evaluate(q.as_slice(), qd.as_slice()).unwrap_or_else(|e| panic!("{e}"))
}

fn mass_matrix(robot: &Robot, q: &DVector<f64>) -> DMatrix<f64> {
    evaluate(robot, q, &DVector::zeros(q.len())).m
}

/// `got` equals `want` to `rel` of the largest entry of `want`.
fn assert_near(what: &str, got: &[f64], want: &[f64], rel: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    let scale = want.iter().fold(0.0f64, |s, x| s.max(x.abs())).max(f64::MIN_POSITIVE);
    let worst = got.iter().zip(want).fold(0.0f64, |s, (a, b)| s.max((a - b).abs()));
    assert!(worst <= rel * scale, "{what}: off by {worst:e} of {scale:e}\n got {got:?}\nwant {want:?}");
}

fn assert_same_dynamics(what: &str, a: &Robot, b: &Robot, seed: u64) {
    assert_eq!(a.dof(), b.dof(), "{what}: joint count");
    let mut states = States(seed);
    for _ in 0..8 {
        let (q, qd) = (states.vector(a.dof(), 2.0), states.vector(a.dof(), 1.5));
        let (x, y) = (evaluate(a, &q, &qd), evaluate(b, &q, &qd));
        let at = format!("{what} at q = {:?}, qd = {:?}", q.as_slice(), qd.as_slice());
        assert_near(&format!("M of {at}"), x.m.as_slice(), y.m.as_slice(), 1e-12);
        assert_near(&format!("C of {at}"), x.c.as_slice(), y.c.as_slice(), 1e-12);
        assert_near(&format!("g of {at}"), x.g.as_slice(), y.g.as_slice(), 1e-12);
        assert_near(&format!("B of {at}"), x.b.as_slice(), y.b.as_slice(), 1e-12);
        assert_near(&format!("D of {at}"), x.damping.as_slice(), y.damping.as_slice(), 1e-12);
        assert_near(&format!("tip of {at}"), x.tip_position.as_slice(), y.tip_position.as_slice(), 1e-12);
    }
}

// ---------------------------------------------------------------------------
// Locking against merging by hand.

#[test]
fn each_locked_robot_equals_the_same_robot_merged_by_hand() {
    let none = BTreeMap::new();
    let humanoid = positions(&[HUMANOID_LEGS_LOCKED, HUMANOID_UPPER_LOCKED]);
    // With the torso as base, the legs and the waist are above it and cannot be chosen.
    let humanoid_upper = positions(&[HUMANOID_UPPER_LOCKED]);
    let cases = [
        ("gripper_arm7 to its flange", GRIPPER_ARM7, GRIPPER_ARM7_MERGED, None, "flange", positions(&[GRIPPER_LOCKED])),
        (
            "gripper_arm7 to its tool point",
            GRIPPER_ARM7,
            GRIPPER_ARM7_MERGED,
            None,
            "tcp",
            positions(&[GRIPPER_LOCKED]),
        ),
        ("torso_arm8", TORSO_ARM8, TORSO_ARM8_MERGED, None, "tcp", positions(&[TORSO_LOCKED])),
        ("humanoid_arm12", HUMANOID_ARM12, HUMANOID_ARM12_MERGED, None, "left_hand", humanoid),
        (
            "humanoid_arm12 from its torso",
            HUMANOID_ARM12,
            HUMANOID_ARM12_MERGED,
            Some("torso"),
            "left_palm",
            humanoid_upper,
        ),
    ];
    for (k, (what, text, merged, base, tip, locked)) in cases.into_iter().enumerate() {
        let (a, b) = (chain(text, base, tip, &locked), chain(merged, base, tip, &none));
        assert!(b.locked.is_empty(), "{what}: the merged file has no moving joint off the chain");
        assert!(!a.locked.is_empty(), "{what}");
        for j in a.locked.iter().filter(|j| j.mimics.is_none()) {
            assert_eq!(Some(&j.position), locked.get(&j.name), "{what}: {} is held where it was put", j.name);
        }
        assert_eq!(a.joint_names(), b.joint_names(), "{what}");
        let merged_links = |c: &Chain| c.bodies.iter().map(|b| b.merged.clone()).collect::<Vec<_>>();
        assert_eq!(merged_links(&a), merged_links(&b), "{what}: the same links merge into the same bodies");
        assert_same_dynamics(what, &robot(&a), &robot(&b), 100 + k as u64);
        // The merged files hold the joints away from their defaults, so that a
        // locked joint's motion left out of its frame would show.
        let default = robot(&chain(text, base, tip, &none));
        let (q, qd) = (DVector::from_element(a.dof(), 0.3), DVector::from_element(a.dof(), 0.2));
        let (x, y) = (evaluate(&default, &q, &qd), evaluate(&robot(&b), &q, &qd));
        assert!((x.m - y.m).amax() > 1e-6 || (x.g - y.g).amax() > 1e-6, "{what}: the locked positions matter");
    }
}

#[test]
fn the_flange_and_the_tool_point_as_tips_differ_only_by_the_tool_offset() {
    let locked = positions(&[GRIPPER_LOCKED]);
    let at = |tip: &str| chain(GRIPPER_ARM7, None, tip, &locked);
    let (flange, tcp, camera) = (at("flange"), at("tcp"), at("camera_link"));
    // The tool point in the flange frame: the sensor (0.033 m thick, turned
    // 45 degrees about z) and the hand (turned back, 0.1034 m to the tool point).
    let tool = Vector3::new(0.0, 0.0, 0.033 + 0.1034);
    // The camera in the flange frame: 0.05 m along x, 0.03 m along z of the hand.
    let lens = Vector3::new(0.05, 0.0, 0.033 + 0.03);
    for (c, offset) in [(&tcp, tool), (&camera, lens)] {
        let want = flange.tip.position + flange.tip.rotation * offset;
        assert_near(&format!("{} in link7", c.tip_link), c.tip.position.as_slice(), want.as_slice(), 1e-14);
    }
    let (f, t, c) = (robot(&flange), robot(&tcp), robot(&camera));
    let mut states = States(7);
    for _ in 0..8 {
        let (q, qd) = (states.vector(7, 2.5), states.vector(7, 1.5));
        let (x, y, z) = (evaluate(&f, &q, &qd), evaluate(&t, &q, &qd), evaluate(&c, &q, &qd));
        assert_near("M", y.m.as_slice(), x.m.as_slice(), 1e-12);
        assert_near("C", y.c.as_slice(), x.c.as_slice(), 1e-12);
        assert_near("g", y.g.as_slice(), x.g.as_slice(), 1e-12);
        // The flange frame turns the two offsets rigidly: lengths and angle kept.
        let (to_tool, to_lens) = (y.tip_position - x.tip_position, z.tip_position - x.tip_position);
        assert!((to_tool.norm() - tool.norm()).abs() < 1e-14, "{to_tool} at {q}");
        assert!((to_lens.norm() - lens.norm()).abs() < 1e-14, "{to_lens} at {q}");
        assert!((to_tool.dot(&to_lens) - tool.dot(&lens)).abs() < 1e-14, "{to_tool}, {to_lens} at {q}");
    }
}

#[test]
fn every_moving_links_mass_counts_fingers_and_sensor_included() {
    type Moves = fn(&str) -> bool;
    let cases: [(&str, Option<&str>, &str, Moves); 5] = [
        (GRIPPER_ARM7, None, "flange", |l| l != "base_link"),
        (GRIPPER_ARM7, None, "tcp", |l| l != "base_link"),
        (TORSO_ARM8, None, "tcp", |l| !["base_link", "l_wheel_link", "r_wheel_link", "laser_link"].contains(&l)),
        (HUMANOID_ARM12, None, "left_hand", |l| {
            l != "pelvis" && !["_hip_", "_knee_", "_ankle_"].iter().any(|p| l.contains(p))
        }),
        // From the torso only the left arm moves.
        (HUMANOID_ARM12, Some("torso"), "left_hand", |l| {
            l.starts_with("left_") && !["_hip_", "_knee_", "_ankle_"].iter().any(|p| l.contains(p))
        }),
    ];
    for (text, base, tip, moves) in cases {
        let c = chain(text, base, tip, &BTreeMap::new());
        let masses = file_masses(text);
        let want: f64 = masses.iter().filter(|(l, _)| moves(l)).map(|(_, m)| m).sum();
        let got = c.moving_mass();
        assert!((got - want).abs() <= 1e-12 * want, "{} to {tip}: moving mass {got} against {want}", c.robot);
        // Every massive link that moves is some body's.
        for (link, _) in masses.iter().filter(|(l, m)| moves(l) && *m > 0.0) {
            let found = c.bodies.iter().any(|b| &b.link == link || b.merged.contains(link));
            assert!(found, "{} to {tip}: {link} is in no body", c.robot);
        }
    }
    let arm = chain(GRIPPER_ARM7, None, "flange", &BTreeMap::new());
    let hand = &arm.bodies[6].merged;
    for link in ["flange", "ft_sensor", "hand", "finger_left", "finger_right", "tcp", "camera_link"] {
        assert!(hand.contains(&link.to_string()), "{link} merges into link7: {hand:?}");
    }
}

// ---------------------------------------------------------------------------
// A point mass on a fixed joint.

/// A double pendulum hanging in the x-z plane (joint axes along -y, so that
/// a positive angle swings the links from -z towards +x), with a point mass
/// `sensor` on a fixed joint at the end of the second link, turned by an
/// arbitrary rpy that a point mass must not feel.
fn pendulum_with_sensor(l: [f64; 2], m: [f64; 2], a: [f64; 2], i: [f64; 2], sensor: f64) -> String {
    let rod = |name: &str, m: f64, a: f64, i: f64| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0 0 {}"/><mass value="{m}"/>
               <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{}"/></inertial></link>"#,
            -a,
            i / 40.0
        )
    };
    let hinge = |name: &str, parent: &str, child: &str, z: f64| {
        format!(
            r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
               <origin xyz="0 0 {z}"/><axis xyz="0 -1 0"/>
               <limit lower="-3.5" upper="3.5" effort="40" velocity="6"/></joint>"#
        )
    };
    format!(
        r#"<robot name="pendulum"><link name="base"/>{}{}{}{}
           <joint name="sensor_mount" type="fixed"><parent link="lower"/><child link="sensor"/>
             <origin xyz="0 0 {}" rpy="0.4 -0.3 1.1"/></joint>
           <link name="sensor"><inertial><mass value="{sensor}"/>
             <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link></robot>"#,
        hinge("shoulder", "base", "upper", 0.0),
        rod("upper", m[0], a[0], i[0]),
        hinge("elbow", "upper", "lower", -l[0]),
        rod("lower", m[1], a[1], i[1]),
        -l[1]
    )
}

#[test]
fn a_point_mass_sensor_merges_into_the_body_it_hangs_from() {
    let (l, m, a, i, s) = ([0.5, 0.4], [2.0, 1.2], [0.22, 0.17], [0.04, 0.018], 0.3);
    let c = chain(&pendulum_with_sensor(l, m, a, i, s), None, "sensor", &BTreeMap::new());
    assert_eq!(c.bodies[1].merged, ["sensor"]);
    assert!((c.bodies[1].mass - (m[1] + s)).abs() < 1e-15);
    let r = robot(&c);
    // The second body about the elbow: mass, first moment along the link, and
    // second moment about the joint axis, the point mass adding s l2 and s l2^2.
    let (mu, h, j2) = (m[1] + s, m[1] * a[1] + s * l[1], i[1] + m[1] * a[1] * a[1] + s * l[1] * l[1]);
    let j1 = i[0] + m[0] * a[0] * a[0];
    let mut states = States(11);
    for _ in 0..20 {
        let (q, qd) = (states.vector(2, 3.0), states.vector(2, 2.0));
        let e = evaluate(&r, &q, &qd);
        let (c2, s2, q12) = (q[1].cos(), q[1].sin(), q[0] + q[1]);
        let m11 = j1 + mu * l[0] * l[0] + j2 + 2.0 * h * l[0] * c2;
        let m12 = j2 + h * l[0] * c2;
        let mass = DMatrix::from_row_slice(2, 2, &[m11, m12, m12, j2]);
        let k = h * l[0] * s2;
        let coriolis = DMatrix::from_row_slice(2, 2, &[-k * qd[1], -k * (qd[0] + qd[1]), k * qd[0], 0.0]);
        // V = -9.81 ((m1 a1 + mu l1) cos q1 + h cos(q1 + q2)).
        let weight = [9.81 * ((m[0] * a[0] + mu * l[0]) * q[0].sin() + h * q12.sin()), 9.81 * h * q12.sin()];
        let tip = [l[0] * q[0].sin() + l[1] * q12.sin(), 0.0, -l[0] * q[0].cos() - l[1] * q12.cos()];
        assert_near("M", e.m.as_slice(), mass.as_slice(), 1e-12);
        assert_near("C", e.c.as_slice(), coriolis.as_slice(), 1e-12);
        assert_near("g", e.g.as_slice(), &weight, 1e-12);
        assert_near("tip", e.tip_position.as_slice(), &tip, 1e-12);
    }
}

#[test]
fn a_point_mass_alone_is_no_body_a_joint_can_move() {
    let text = r#"<robot name="bob"><link name="base"/>
        <joint name="swing" type="continuous"><parent link="base"/><child link="bob"/><axis xyz="0 1 0"/></joint>
        <link name="bob"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/>
          <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link></robot>"#;
    let e = refusal(text, None, "bob", &[]).to_string();
    assert!(e.starts_with("link 'bob': as a moving body: inertia is not positive definite"), "{e}");
}

// ---------------------------------------------------------------------------
// Long chains: Lagrange's and Newton's equations.

#[test]
fn chains_of_8_9_and_12_joints_obey_lagrange_and_newton_euler() {
    let none = BTreeMap::new();
    let cases = [
        (8, chain(TORSO_ARM8, None, "tcp", &none)),
        (9, chain(HUMANOID_ARM12, Some("torso"), "left_hand", &none)),
        (12, chain(HUMANOID_ARM12, None, "left_hand", &none)),
    ];
    let h = 1e-5;
    let mut states = States(13);
    for (n, c) in cases {
        assert_eq!(c.dof(), n, "{}", c.robot);
        let r = robot(&c);
        for _ in 0..6 {
            let (q, qd, qdd) = (states.vector(n, 2.0), states.vector(n, 1.5), states.vector(n, 4.0));
            let at = format!("{n} joints at q = {:?}, qd = {:?}", q.as_slice(), qd.as_slice());
            let e = evaluate(&r, &q, &qd);
            assert_eq!(e.m, e.m.transpose(), "{at}: M symmetric");
            let lowest = e.m.clone().symmetric_eigenvalues().min();
            assert!(lowest > 0.0, "{at}: smallest eigenvalue of M {lowest}");
            let tau = r.inverse_dynamics(q.as_slice(), qd.as_slice(), qdd.as_slice()).unwrap();
            let lagrange = &e.m * &qdd + &e.c * &qd + &e.g;
            assert_near(&format!("Newton-Euler, {at}"), tau.as_slice(), lagrange.as_slice(), 1e-9);
            // With T = qd' M(q) qd / 2, Lagrange's equations give the
            // velocity terms C qd = Mdot qd - dT/dq; Mdot by central
            // differences along qd, dT/dq along each coordinate. Both err by
            // O(h^2) and by rounding eps |M| / h.
            let m_dot = (mass_matrix(&r, &(&q + &qd * h)) - mass_matrix(&r, &(&q - &qd * h))) / (2.0 * h);
            let energy = |q: &DVector<f64>| 0.5 * qd.dot(&(mass_matrix(&r, q) * &qd));
            let dt_dq = DVector::from_fn(n, |k, _| {
                let mut step = DVector::zeros(n);
                step[k] = h;
                (energy(&(&q + &step)) - energy(&(&q - &step))) / (2.0 * h)
            });
            let tolerance = 1e-6 * e.m.amax() * qd.amax() * qd.amax().max(1.0);
            let velocity = &e.c * &qd;
            let want = &m_dot * &qd - &dt_dq;
            assert!((&velocity - &want).amax() < tolerance, "{at}: C qd {velocity} against {want}");
            let n_matrix = &m_dot - &e.c * 2.0;
            let asymmetry = (&n_matrix + n_matrix.transpose()).amax();
            assert!(asymmetry < tolerance, "{at}: Mdot - 2C is not skew ({asymmetry:e})");
        }
    }
}

// ---------------------------------------------------------------------------
// What the chain reports.

#[test]
fn locked_joints_report_positions_leaders_and_bodies() {
    let none = BTreeMap::new();
    let humanoid = chain(HUMANOID_ARM12, None, "left_hand", &none);
    let find = |c: &Chain, name: &str| c.locked.iter().find(|j| j.name == name).cloned().expect(name);
    // 12 leg joints, 2 of the neck, 9 of the right arm, its 2 fingers, the left thumb.
    assert_eq!(humanoid.locked.len(), 26);
    let knee = find(&humanoid, "left_knee_joint");
    assert_eq!((knee.position, knee.link.as_str(), knee.body), (0.1, "left_knee_link", None), "0 clamped up to 0.1");
    let elbow = find(&humanoid, "right_elbow_joint");
    assert_eq!((elbow.position, elbow.body.as_deref()), (-0.1, Some("torso")), "0 clamped down to -0.1");
    assert_eq!(find(&humanoid, "neck_pitch_joint").body.as_deref(), Some("torso"));
    assert_eq!(find(&humanoid, "left_thumb_joint").body.as_deref(), Some("left_hand"));
    let distal = find(&humanoid, "right_index_distal_joint");
    assert_eq!((distal.mimics.as_deref(), distal.position), (Some("right_index_joint"), 0.1), "0.8 * 0 + 0.1");
    let bent = chain(HUMANOID_ARM12, None, "left_hand", &positions(&[&[("right_index_joint", 0.6)]]));
    assert_eq!(find(&bent, "right_index_distal_joint").position, 0.8 * 0.6 + 0.1);
    assert!(
        humanoid
            .locked
            .iter()
            .filter(|j| j.body.is_none())
            .all(|j| j.link.starts_with("left_") || j.link.starts_with("right_"))
    );
    assert_eq!(humanoid.locked.iter().filter(|j| j.body.is_none()).count(), 12, "the legs hang from the pelvis");
    // From the torso: the legs are above the base and not reported; what
    // hangs from the torso never moves.
    let upper = chain(HUMANOID_ARM12, Some("torso"), "left_hand", &none);
    assert_eq!(upper.locked.len(), 14);
    assert!(upper.locked.iter().all(|j| !j.name.contains("hip") && !j.name.contains("knee")));
    assert_eq!(find(&upper, "neck_yaw_joint").body, None);
    assert_eq!(find(&upper, "right_wrist_roll_joint").body, None);
    assert_eq!(find(&upper, "left_thumb_joint").body.as_deref(), Some("left_hand"));

    let mobile = chain(TORSO_ARM8, None, "tcp", &positions(&[&[("finger_joint1", 0.025)]]));
    let names: Vec<&str> = mobile.locked.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        ["l_wheel_joint", "r_wheel_joint", "head_pan_joint", "head_tilt_joint", "finger_joint1", "finger_joint2"]
    );
    let wheel = find(&mobile, "l_wheel_joint");
    assert_eq!((wheel.position, wheel.body), (0.0, None), "a continuous joint is held at 0");
    assert_eq!(find(&mobile, "head_tilt_joint").body.as_deref(), Some("torso_lift_link"));
    let right = find(&mobile, "finger_joint2");
    assert_eq!(
        (right.position, right.mimics.as_deref(), right.body.as_deref()),
        (0.025, Some("finger_joint1"), Some("wrist_roll_link"))
    );
}

#[test]
fn the_files_effort_limits_damping_and_friction_are_read() {
    let arm = chain(GRIPPER_ARM7, None, "tcp", &BTreeMap::new());
    let joint1 = &arm.joints[0];
    assert_eq!((joint1.effort, joint1.damping, joint1.friction, joint1.gear), (Some(87.0), 0.5, 0.4, 1.0));
    assert_eq!(joint1.limits, Some((-2.9, 2.9)));
    let mobile = chain(TORSO_ARM8, None, "tcp", &BTreeMap::new());
    let lift = &mobile.joints[0];
    assert!(lift.kind.is_prismatic());
    assert_eq!((lift.effort, lift.damping, lift.friction, lift.limits), (Some(450.0), 100.0, 20.0, Some((0.0, 0.386))));
    assert_eq!(mobile.joints[3].limits, None, "upperarm_roll_joint is continuous");
}

// ---------------------------------------------------------------------------
// Refusals.

#[test]
fn unphysical_links_and_loops_are_refused_by_name() {
    let negative = edit_link(GRIPPER_ARM7, "finger_left", "<mass value=\"0.015\"/>", "<mass value=\"-0.015\"/>");
    assert_eq!(
        refusal(&negative, None, "tcp", &[]).to_string(),
        "link 'finger_left': mass -0.015 kg must be finite and >= 0"
    );
    // 0.0045 + 0.0017 < 0.0099 kg m^2.
    let flat = edit_link(TORSO_ARM8, "head_tilt_link", "izz=\"0.0047\"", "izz=\"0.0099\"");
    let e = refusal(&flat, None, "tcp", &[]).to_string();
    assert!(e.starts_with("link 'head_tilt_link': inertia fails the triangle inequality"), "{e}");
    let brace = "<joint name=\"cable_guide\" type=\"fixed\"><parent link=\"hand\"/>\
                 <child link=\"head_tilt_link\"/></joint>\n</robot>";
    let looped = TORSO_ARM8.replace("</robot>", brace);
    let e = refusal(&looped, None, "tcp", &[]).to_string();
    assert_eq!(
        e,
        "link 'head_tilt_link' has two parents (joints 'head_tilt_joint' and 'cable_guide'): a closed loop, \
         which a serial chain cannot have"
    );
}

#[test]
fn mimic_joints_tied_to_the_chain_are_refused_by_name() {
    // The right finger's own joint is a mimic joint: it cannot be independent.
    let e = refusal(TORSO_ARM8, None, "finger_right", &[]).to_string();
    assert!(e.starts_with("joint 'finger_joint2': mimics 'finger_joint1' but moves on the chain: "), "{e}");
    // To the left finger, the right one would follow a joint of the chain.
    let e = refusal(TORSO_ARM8, None, "finger_left", &[]).to_string();
    assert!(e.starts_with("joint 'finger_joint2': mimics 'finger_joint1', which moves on the chain: "), "{e}");
}

#[test]
fn locked_positions_are_refused_by_name() {
    let e = refusal(TORSO_ARM8, None, "tcp", &[("head_tilt_joint", 2.0)]);
    let SerialError::Locked { joint, .. } = &e else { panic!("{e:?}") };
    assert_eq!(joint, "head_tilt_joint");
    assert_eq!(
        e.to_string(),
        "locked joint 'head_tilt_joint': must be within the joint's limits [-0.76, 1.45] (got 2)"
    );
    let e = refusal(TORSO_ARM8, None, "tcp", &[("neck_joint", 0.1)]).to_string();
    assert!(e.starts_with("locked joint 'neck_joint': the file has no such joint; "), "{e}");
    assert!(e.contains("head_pan_joint") && e.contains("finger_joint1"), "lists what can be locked: {e}");
    let e = refusal(TORSO_ARM8, None, "tcp", &[("finger_joint2", 0.01)]).to_string();
    assert!(e.starts_with("locked joint 'finger_joint2': mimics 'finger_joint1'"), "{e}");
    let e = refusal(TORSO_ARM8, None, "tcp", &[("elbow_flex_joint", 0.5)]).to_string();
    assert!(e.starts_with("locked joint 'elbow_flex_joint': moves on the chain"), "{e}");
    let e = refusal(HUMANOID_ARM12, Some("torso"), "left_hand", &[("left_knee_joint", 0.5)]).to_string();
    assert!(e.starts_with("locked joint 'left_knee_joint': does not hang below base link 'torso'"), "{e}");
}

#[test]
fn thirteen_joints_are_refused_with_the_count() {
    assert_eq!(MAX_JOINTS, 12);
    let e = refusal(HUMANOID_ARM12, None, "left_thumb", &[]);
    assert!(matches!(&e, SerialError::TooManyJoints { count: 13, .. }), "{e:?}");
    let e = e.to_string();
    assert!(
        e.starts_with("the chain from 'pelvis' to 'left_thumb' has 13 actuated joints; at most 12 are supported"),
        "{e}"
    );
}

/// `text` without its elements that start with `open` and end with `close`.
fn without(text: &str, open: &str, close: &str) -> String {
    let mut rest = text;
    let mut kept = String::new();
    while let Some(start) = rest.find(open) {
        kept.push_str(&rest[..start]);
        let end = start + rest[start..].find(close).expect("the element closes");
        rest = &rest[end + close.len()..];
    }
    kept + rest
}

#[test]
fn meshes_materials_transmissions_and_gazebo_tags_change_nothing() {
    for text in [GRIPPER_ARM7, TORSO_ARM8, HUMANOID_ARM12] {
        let mut bare = text.to_string();
        for (open, close) in [
            ("<visual>", "</visual>"),
            ("<collision>", "</collision>"),
            ("<material name=", "</material>"),
            ("<transmission", "</transmission>"),
            ("<gazebo", "</gazebo>"),
        ] {
            assert!(bare.contains(open), "the file has {open}");
            bare = without(&bare, open, close);
        }
        assert!(bare.len() < text.len() / 2, "{bare}");
        let tip = if text == HUMANOID_ARM12 { "left_palm" } else { "tcp" };
        let none = BTreeMap::new();
        assert_eq!(chain(&bare, None, tip, &none), chain(text, None, tip, &none));
    }
}

// ---------------------------------------------------------------------------
// Nothing to lock.

/// Every bit of M, C, g and the tip of two robots at a few states.
fn assert_same_bits(what: &str, a: &Robot, b: &Robot) {
    let bits = |e: &Evaluation| -> Vec<u64> {
        let values = e.m.iter().chain(e.c.iter()).chain(e.g.iter()).chain(e.tip_position.iter());
        values.map(|x| x.to_bits()).collect()
    };
    let mut states = States(17);
    for _ in 0..10 {
        let (q, qd) = (states.vector(a.dof(), 2.5), states.vector(a.dof(), 2.0));
        assert_eq!(bits(&evaluate(a, &q, &qd)), bits(&evaluate(b, &q, &qd)), "{what} at {q}, {qd}");
    }
}

#[test]
fn with_nothing_to_lock_the_chain_and_its_bits_are_unchanged() {
    for (name, text) in [("panda", PANDA), ("arm7_damped", ARM7_DAMPED)] {
        let plain = Chain::from_urdf(text, None, None).unwrap();
        let locking = Chain::from_urdf_locking(text, None, None, &BTreeMap::new()).unwrap();
        assert!(plain.locked.is_empty(), "{name} has no branch");
        assert_eq!(plain, locking, "{name}");
        assert_same_bits(name, &robot(&plain), &robot(&locking));
    }
    // Choosing the default positions is choosing nothing.
    let defaults = positions(&[&[("finger_joint1", 0.0), ("head_pan_joint", 0.0), ("l_wheel_joint", 0.0)]]);
    let chosen = chain(TORSO_ARM8, None, "tcp", &defaults);
    let plain = chain(TORSO_ARM8, None, "tcp", &BTreeMap::new());
    assert_eq!(chosen, plain);
    assert_same_bits("torso_arm8", &robot(&chosen), &robot(&plain));
}

// ---------------------------------------------------------------------------
// A 9-joint study.

/// The humanoid's left arm from the torso (9 joints), its head and right
/// arm held where `locked` puts them. Sized so that the three runs below
/// take about a second together: the cost is (1 + 2 x samples + calibration
/// draws) robot evaluations per step, here 49 at each of 201 steps of 5 ms
/// per run (0.4 s for all three on one thread of this project's machines),
/// enough samples that a lost one or a changed torque shows in the
/// statistics; the quintic spans the whole second, so the arm moves
/// throughout.
fn humanoid_study(extra_task: &str) -> String {
    format!(
        "samples = 16\nseed = 21\n[mechanism]\nkind = \"urdf\"\nurdf_text = '''{HUMANOID_ARM12}'''\n\
         base_link = \"torso\"\ntip_link = \"left_palm\"\n\
         locked = {{ neck_pitch_joint = 0.3, right_elbow_joint = -1.0 }}\n\
         [task]\nq0 = [0, 0, -0.2, 0.3, 0, -0.8, 0, 0, 0]\nq_end = [0.1, 0.1, -0.6, 0.5, 0.2, -1.2, 0.3, -0.2, 0.1]\n\
         t_end = 1\nduration = 1\nkp = [60, 60, 40, 40, 20, 20, 5, 5, 5]\nkd = [6, 6, 4, 4, 2, 2, 0.5, 0.5, 0.5]\n\
         {extra_task}[uncertainty]\nmodel = \"compare\"\n[uncertainty.calibration]\nsamples = 16\n"
    )
}

fn plan(text: &str) -> Plan {
    let study = Study::from_toml(text).unwrap_or_else(|e| panic!("parses: {e}"));
    rmuq::validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("valid: {e}"))
}

fn run(plan: &Plan) -> (RunSummary, Vec<Window>) {
    let mut windows = Vec::new();
    let pool = rmuq::thread_pool(1);
    let summary = rmuq::run(plan, &pool, &Default::default(), &RunOptions::default(), &mut |w| windows.push(w));
    (summary.expect("not cancelled"), windows)
}

#[test]
fn a_9_joint_compare_study_runs_end_to_end_with_and_without_torque_limits() {
    let free = plan(&humanoid_study(""));
    let AnyMechanism::Urdf(robot) = &free.mechanism else { panic!("a URDF robot") };
    let chain = &robot.description().chain;
    assert_eq!(chain.dof(), 9);
    assert_eq!(free.study().mechanism.locked.get("neck_pitch_joint"), Some(&0.3));
    assert_eq!(free.study().mechanism.locked.get("right_elbow_joint"), Some(&-1.0));
    let (summary, windows) = run(&free);
    assert_eq!(summary.steps, 200);
    assert_eq!(windows.iter().map(|w| w.steps.len()).sum::<usize>(), 201, "statistics at k = 0 ..= 200");
    assert_eq!(summary.series.len(), 3, "nominal, parametric and random matrix");
    for s in &summary.series {
        assert_eq!((s.lost, s.first_lost_step), (0, None), "{:?} loses no sample", s.series);
    }
    let last = windows.last().unwrap().steps.last().unwrap();
    assert!(last.series.iter().all(|s| s.lost == 0 && s.stats.is_some()));

    // The file's effort limits are far above what the law asks on this task.
    let urdf = plan(&humanoid_study("torque_limit = \"urdf\"\n"));
    let efforts: Vec<f64> = chain.joints.iter().map(|j| j.effort.unwrap()).collect();
    assert_eq!(urdf.task.torque_limit.as_ref(), Some(&efforts));
    assert_eq!(efforts, [60.0, 60.0, 80.0, 80.0, 50.0, 50.0, 20.0, 20.0, 20.0]);
    assert_eq!(run(&urdf).1, windows, "limits the torques never reach change nothing");
    // Limits below the gravity torques of the shoulder change the response.
    let tight = plan(&humanoid_study("torque_limit = 1.5\n"));
    assert_eq!(tight.task.torque_limit.as_deref(), Some(&[1.5; 9][..]));
    assert_ne!(run(&tight).1, windows, "saturated torques move the arm differently");
}

#[test]
fn a_study_may_override_the_files_damping() {
    let file = plan(&humanoid_study(""));
    let given = plan(&humanoid_study("").replacen("base_link = ", "damping = 0.05\nbase_link = ", 1));
    let damping = |p: &Plan| match &p.mechanism {
        AnyMechanism::Urdf(r) => r.description().chain.joints.iter().map(|j| j.damping).collect::<Vec<_>>(),
        _ => panic!("a URDF robot"),
    };
    assert_eq!(damping(&file), [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.1, 0.1, 0.1]);
    assert_eq!(damping(&given), [0.05; 9]);
}
