//! Serial robots from URDF: each equation against an independent derivation
//! (the built-in arm2r, closed forms worked by hand, Lagrange's equations by
//! finite differences, energy), and every refusal with its message.

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};
use rmuq::mechanism::{Arm2r, Dynamics, Mechanism};
use rmuq::serial::{Chain, Dispersions, Robot, SerialRobot, unphysical_inertia};

pub(crate) const PLANAR2R: &str = include_str!("../../examples/robots/planar2r.urdf");
const PANDA: &str = include_str!("../../examples/robots/panda.urdf");
const G: f64 = 9.81;

pub(crate) fn chain(text: &str) -> Chain {
    Chain::from_urdf(text, None, None).unwrap_or_else(|e| panic!("{e}"))
}

fn robot<const N: usize>(text: &str) -> SerialRobot<N> {
    SerialRobot::new(&chain(text), Vector3::new(0.0, 0.0, -G)).expect("joint count")
}

pub(crate) fn refusal(text: &str) -> String {
    refusal_between(text, None, None)
}

pub(crate) fn refusal_between(text: &str, base: Option<&str>, tip: Option<&str>) -> String {
    match Chain::from_urdf(text, base, tip) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// A deterministic stream of uniform numbers in [lo, hi) (a 64-bit LCG).
struct Uniform(u64);

impl Uniform {
    fn next(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }

    fn vector<const N: usize>(&mut self, lo: f64, hi: f64) -> SVector<f64, N> {
        SVector::from_fn(|_, _| self.next(lo, hi))
    }
}

// ---------------------------------------------------------------------------
// URDF building blocks for the hand-derived robots.

pub(crate) fn link(name: &str, mass: f64, com: [f64; 3], inertia: [f64; 6], rpy: [f64; 3]) -> String {
    let [ixx, ixy, ixz, iyy, iyz, izz] = inertia;
    format!(
        r#"<link name="{name}"><inertial><origin xyz="{} {} {}" rpy="{} {} {}"/><mass value="{mass}"/>
        <inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial></link>"#,
        com[0], com[1], com[2], rpy[0], rpy[1], rpy[2]
    )
}

pub(crate) fn joint(
    name: &str,
    kind: &str,
    parent: &str,
    child: &str,
    xyz: [f64; 3],
    rpy: [f64; 3],
    axis: [f64; 3],
) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
        <origin xyz="{} {} {}" rpy="{} {} {}"/><axis xyz="{} {} {}"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>"#,
        xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2], axis[0], axis[1], axis[2]
    )
}

pub(crate) fn robot_text(parts: &[String]) -> String {
    format!("<robot name=\"test\"><link name=\"base\"/>{}</robot>", parts.concat())
}

pub(crate) const Z: [f64; 3] = [0.0; 3];

/// A double pendulum in the vertical x-z plane: joint axes along −y so that
/// a positive angle raises the link from +x towards +z.
fn double_pendulum(l1: f64, m: [f64; 2], a: [f64; 2], iyy: [f64; 2]) -> String {
    robot_text(&[
        joint("j1", "revolute", "base", "l1", Z, Z, [0.0, -1.0, 0.0]),
        link("l1", m[0], [a[0], 0.0, 0.0], [0.001, 0.0, 0.0, iyy[0], 0.0, iyy[0]], Z),
        joint("j2", "revolute", "l1", "l2", [l1, 0.0, 0.0], Z, [0.0, -1.0, 0.0]),
        link("l2", m[1], [a[1], 0.0, 0.0], [0.001, 0.0, 0.0, iyy[1], 0.0, iyy[1]], Z),
    ])
}

/// A spatial three-joint arm with tilted axes, offsets and full inertias,
/// for the identities that hold for any robot.
fn spatial3() -> String {
    robot_text(&[
        joint("j1", "revolute", "base", "a", [0.0, 0.0, 0.3], Z, [0.0, 0.0, 1.0]),
        link("a", 2.0, [0.02, 0.01, 0.1], [0.03, 0.001, -0.002, 0.025, 0.003, 0.01], [0.1, 0.2, 0.3]),
        joint("j2", "revolute", "a", "b", [0.05, 0.0, 0.2], [1.2, 0.0, 0.3], [0.0, 0.6, 0.8]),
        link("b", 1.5, [0.2, -0.02, 0.01], [0.004, 0.0005, 0.0, 0.03, -0.001, 0.031], Z),
        joint("j3", "prismatic", "b", "c", [0.4, 0.0, 0.0], [0.0, -0.4, 0.2], [1.0, 0.2, -0.1]),
        link("c", 0.8, [0.05, 0.03, -0.02], [0.002, 0.0, 0.0001, 0.003, 0.0, 0.0025], [0.3, 0.0, -0.5]),
    ])
}

// ---------------------------------------------------------------------------
// The equations.

#[test]
fn the_planar_arm_as_urdf_reproduces_the_built_in_arm2r() {
    let serial = robot::<2>(PLANAR2R);
    let arm = Arm2r::new();
    let p = arm.params(&arm.nominal_values());
    let mut u = Uniform(1);
    for _ in 0..50 {
        let q = u.vector::<2>(-3.0, 3.0);
        let qd = u.vector::<2>(-2.0, 2.0);
        let built_in = arm.reduced_with(&p, &q, &qd).expect("the arm has no loop to close");
        let d = serial.dynamics(&q, &qd);
        assert!((d.m - built_in.m).amax() < 1e-12, "M at {q}: {} vs {}", d.m, built_in.m);
        assert!((d.c - built_in.c).amax() < 1e-12, "C at {q}, {qd}: {} vs {}", d.c, built_in.c);
        // Gravity along the joint axes does no work.
        assert!(d.g.amax() < 1e-12, "g = {}", d.g);
        let tip = serial.tip_position(&q);
        // The pose the arm's metrics compare with is its tool tip at `q`.
        let pose = arm.target(&p, &q);
        assert!((tip - Vector3::new(pose.x, pose.y, 0.0)).amax() < 1e-12, "tip {tip} vs {pose:?}");
    }
}

#[test]
fn a_vertical_double_pendulum_matches_its_hand_derived_m_c_g() {
    let (l1, m, a, iyy) = (0.7, [1.3, 0.9], [0.3, 0.45], [0.05, 0.03]);
    let serial = robot::<2>(&double_pendulum(l1, m, a, iyy));
    let mut u = Uniform(2);
    for _ in 0..50 {
        let q = u.vector::<2>(-3.0, 3.0);
        let qd = u.vector::<2>(-2.0, 2.0);
        let (c2, s2) = (q[1].cos(), q[1].sin());
        // Kinetic energy of two links in a plane, each about its centre of mass.
        let m11 = iyy[0] + m[0] * a[0] * a[0] + iyy[1] + m[1] * (l1 * l1 + a[1] * a[1] + 2.0 * l1 * a[1] * c2);
        let m12 = iyy[1] + m[1] * (a[1] * a[1] + l1 * a[1] * c2);
        let m22 = iyy[1] + m[1] * a[1] * a[1];
        let h = m[1] * l1 * a[1] * s2;
        let mass = SMatrix::<f64, 2, 2>::new(m11, m12, m12, m22);
        let coriolis = SMatrix::<f64, 2, 2>::new(-h * qd[1], -h * (qd[0] + qd[1]), h * qd[0], 0.0);
        // V = g (m1 a1 sin q1 + m2 (l1 sin q1 + a2 sin(q1 + q2))).
        let (c1, c12) = (q[0].cos(), (q[0] + q[1]).cos());
        let gravity =
            SVector::<f64, 2>::new(G * (m[0] * a[0] * c1 + m[1] * (l1 * c1 + a[1] * c12)), G * m[1] * a[1] * c12);
        let d = serial.dynamics(&q, &qd);
        assert!((d.m - mass).amax() < 1e-12, "M {} vs {}", d.m, mass);
        assert!((d.c - coriolis).amax() < 1e-12, "C {} vs {}", d.c, coriolis);
        assert!((d.g - gravity).amax() < 1e-12, "g {} vs {}", d.g, gravity);
    }
}

#[test]
fn a_cart_pendulum_with_a_prismatic_joint_matches_its_hand_derived_m_c_g() {
    let (cart, m, a, iyy) = (2.0, 0.7, 0.4, 0.02);
    let text = robot_text(&[
        joint("slide", "prismatic", "base", "cart", Z, Z, [1.0, 0.0, 0.0]),
        link("cart", cart, [0.1, 0.05, -0.02], [0.01, 0.0, 0.0, 0.02, 0.0, 0.015], Z),
        joint("swing", "continuous", "cart", "pole", [0.0, 0.1, 0.0], Z, [0.0, -1.0, 0.0]),
        link("pole", m, [a, 0.0, 0.0], [0.001, 0.0, 0.0, iyy, 0.0, iyy], Z),
    ]);
    let serial = robot::<2>(&text);
    let mut u = Uniform(3);
    for _ in 0..50 {
        let q = u.vector::<2>(-3.0, 3.0);
        let qd = u.vector::<2>(-2.0, 2.0);
        let (c, s) = (q[1].cos(), q[1].sin());
        // Pole centre at (x + a cos θ, ·, a sin θ).
        let mass = SMatrix::<f64, 2, 2>::new(cart + m, -m * a * s, -m * a * s, m * a * a + iyy);
        let coriolis = SMatrix::<f64, 2, 2>::new(0.0, -m * a * c * qd[1], 0.0, 0.0);
        let gravity = SVector::<f64, 2>::new(0.0, m * G * a * c);
        let d = serial.dynamics(&q, &qd);
        assert!((d.m - mass).amax() < 1e-12, "M {} vs {}", d.m, mass);
        assert!((d.c - coriolis).amax() < 1e-12, "C {} vs {}", d.c, coriolis);
        assert!((d.g - gravity).amax() < 1e-12, "g {} vs {}", d.g, gravity);
        let tip = serial.tip_position(&q);
        assert!((tip - Vector3::new(q[0], 0.1, 0.0)).amax() < 1e-12, "tip {tip}");
    }
}

/// M(q) from a robot at a runtime-sized state.
fn mass_at(robot: &Robot, q: &DVector<f64>) -> DMatrix<f64> {
    robot.evaluate(q.as_slice(), &vec![0.0; q.len()]).unwrap().m
}

fn robots() -> Vec<(&'static str, Robot)> {
    let g = Vector3::new(0.0, 0.0, -G);
    vec![("spatial3", Robot::new(&chain(&spatial3()), g).unwrap()), ("panda", Robot::new(&chain(PANDA), g).unwrap())]
}

#[test]
fn the_mass_matrix_is_symmetric_positive_definite() {
    let mut u = Uniform(4);
    for (name, robot) in robots() {
        for _ in 0..100 {
            let q: Vec<f64> = (0..robot.dof()).map(|_| u.next(-3.0, 3.0)).collect();
            let m = mass_at(&robot, &DVector::from_vec(q.clone()));
            assert_eq!(m, m.transpose(), "{name} at {q:?}");
            let lowest = m.symmetric_eigenvalues().min();
            assert!(lowest > 0.0, "{name} at {q:?}: smallest eigenvalue {lowest}");
        }
    }
}

/// C by its definition, C_ij = Σ_k ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k,
/// with the derivatives of M by central differences.
fn christoffel(robot: &Robot, q: &DVector<f64>, qd: &DVector<f64>, h: f64) -> DMatrix<f64> {
    let n = q.len();
    let dm: Vec<DMatrix<f64>> = (0..n)
        .map(|k| {
            let mut plus = q.clone();
            let mut minus = q.clone();
            plus[k] += h;
            minus[k] -= h;
            (mass_at(robot, &plus) - mass_at(robot, &minus)) / (2.0 * h)
        })
        .collect();
    DMatrix::from_fn(n, n, |i, j| (0..n).map(|k| 0.5 * (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * qd[k]).sum())
}

#[test]
fn c_is_the_christoffel_matrix_and_m_dot_minus_2c_is_skew() {
    let mut u = Uniform(5);
    let h = 1e-5;
    for (name, robot) in robots() {
        let n = robot.dof();
        for _ in 0..20 {
            let q = DVector::from_fn(n, |_, _| u.next(-2.0, 2.0));
            let qd = DVector::from_fn(n, |_, _| u.next(-1.5, 1.5));
            let e = robot.evaluate(q.as_slice(), qd.as_slice()).unwrap();
            // Central differences err by O(h²) M''' |q̇| plus rounding ε |M| / h.
            let scale = e.m.amax() * qd.amax();
            let tolerance = 1e-6 * scale;
            let reference = christoffel(&robot, &q, &qd, h);
            assert!((&e.c - &reference).amax() < tolerance, "{name}: C\n{}\nvs\n{reference}", e.c);
            let m_dot = (mass_at(&robot, &(&q + &qd * h)) - mass_at(&robot, &(&q - &qd * h))) / (2.0 * h);
            let n_matrix = &m_dot - &e.c * 2.0;
            let asymmetry = (&n_matrix + n_matrix.transpose()).amax();
            assert!(asymmetry < tolerance, "{name}: Ṁ − 2C + (Ṁ − 2C)ᵀ = {asymmetry}");
        }
    }
}

#[test]
fn newton_euler_equals_m_qdd_plus_c_qd_plus_g() {
    let mut u = Uniform(6);
    for (name, robot) in robots() {
        let n = robot.dof();
        for _ in 0..50 {
            let q = DVector::from_fn(n, |_, _| u.next(-2.5, 2.5));
            let qd = DVector::from_fn(n, |_, _| u.next(-2.0, 2.0));
            let qdd = DVector::from_fn(n, |_, _| u.next(-5.0, 5.0));
            let e = robot.evaluate(q.as_slice(), qd.as_slice()).unwrap();
            let tau = robot.inverse_dynamics(q.as_slice(), qd.as_slice(), qdd.as_slice()).unwrap();
            let lagrange = &e.m * &qdd + &e.c * &qd + &e.g;
            let scale = lagrange.amax().max(1.0);
            assert!((&tau - &lagrange).amax() < 1e-12 * scale, "{name}: RNEA {tau} vs {lagrange}");
            // At rest Newton–Euler is gravity alone.
            let zero = vec![0.0; n];
            let rest = robot.inverse_dynamics(q.as_slice(), &zero, &zero).unwrap();
            assert!((&rest - &e.g).amax() < 1e-12 * scale, "{name}: g");
        }
    }
}

/// q̈ with no torque and no damping.
fn free_acceleration<const N: usize>(r: &SerialRobot<N>, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SVector<f64, N> {
    let d = r.dynamics(q, qd);
    d.m.cholesky().expect("M is positive definite").solve(&(-(d.c * qd) - d.g))
}

fn rk4<const N: usize>(r: &SerialRobot<N>, q: &mut SVector<f64, N>, qd: &mut SVector<f64, N>, dt: f64) {
    let f = |q: &SVector<f64, N>, v: &SVector<f64, N>| (*v, free_acceleration(r, q, v));
    let (k1q, k1v) = f(q, qd);
    let (k2q, k2v) = f(&(*q + k1q * (dt / 2.0)), &(*qd + k1v * (dt / 2.0)));
    let (k3q, k3v) = f(&(*q + k2q * (dt / 2.0)), &(*qd + k2v * (dt / 2.0)));
    let (k4q, k4v) = f(&(*q + k3q * dt), &(*qd + k3v * dt));
    *q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0);
    *qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
}

/// Kinetic plus potential energy, the potential from the whole robot's centre of mass.
fn energy<const N: usize>(r: &SerialRobot<N>, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> f64 {
    let m = r.dynamics(q, qd).m;
    0.5 * (qd.transpose() * m * qd)[0] - r.total_mass() * r.gravity().dot(&r.center_of_mass(q))
}

/// Largest energy change over `seconds`, relative to the initial kinetic energy.
fn energy_drift<const N: usize>(r: &SerialRobot<N>, dt: f64, seconds: f64) -> f64 {
    let mut q = SVector::<f64, N>::from_fn(|i, _| 0.3 + 0.2 * i as f64);
    let mut qd = SVector::<f64, N>::from_fn(|i, _| 1.0 - 0.4 * i as f64);
    let kinetic = 0.5 * (qd.transpose() * r.dynamics(&q, &qd).m * qd)[0];
    let start = energy(r, &q, &qd);
    let mut worst: f64 = 0.0;
    for _ in 0..(seconds / dt).round() as usize {
        rk4(r, &mut q, &mut qd, dt);
        worst = worst.max((energy(r, &q, &qd) - start).abs());
    }
    worst / kinetic
}

#[test]
fn energy_is_conserved_to_the_integrators_order_without_torque() {
    let spatial = robot::<3>(&spatial3());
    let panda = robot::<7>(PANDA);
    for (name, coarse, fine) in [
        ("spatial3", energy_drift(&spatial, 1e-3, 1.0), energy_drift(&spatial, 5e-4, 1.0)),
        ("panda", energy_drift(&panda, 1e-3, 1.0), energy_drift(&panda, 5e-4, 1.0)),
    ] {
        println!("{name}: relative energy drift {coarse:.3e} at dt = 1 ms, {fine:.3e} at 0.5 ms");
        assert!(fine < 1e-5, "{name}: relative energy drift {fine}");
        // RK4's global error is O(dt⁴): halving the step divides it by about
        // 2⁴ = 16; a wrong C or g leaves a drift that does not shrink.
        let ratio = coarse / fine;
        assert!(ratio > 10.0 && ratio < 25.0, "{name}: drift {coarse} at dt, {fine} at dt/2 (ratio {ratio})");
    }
}

#[test]
fn a_fixed_joint_is_merged_into_its_parent_body() {
    // Body 2 written as two links joined by a rotated, offset fixed joint.
    let merged = robot_text(&[
        joint("j1", "revolute", "base", "l1", [0.0, 0.0, 0.1], Z, [0.0, 0.0, 1.0]),
        link("l1", 1.0, [0.1, 0.0, 0.0], [0.01, 0.0, 0.0, 0.02, 0.0, 0.02], Z),
        joint("j2", "revolute", "l1", "l2", [0.3, 0.0, 0.0], [0.4, 0.0, 0.0], [0.0, 1.0, 0.0]),
        link("l2", 1.0, [0.1, 0.0, 0.0], [0.01, 0.0, 0.0, 0.02, 0.0, 0.02], Z),
        joint("weld", "fixed", "l2", "l2b", [0.3, 0.0, 0.0], [0.0, 0.0, std::f64::consts::FRAC_PI_2], Z),
        link("l2b", 2.0, [0.1, 0.0, 0.0], [0.01, 0.0, 0.0, 0.03, 0.0, 0.03], Z),
    ]);
    // The same body by hand: l2b's centre at (0.3, 0.1, 0) in l2's frame and
    // its inertia diag(0.01, 0.03, 0.03) turned a quarter about z.
    let mass = 3.0;
    let com = Vector3::new(1.0 * 0.1 + 2.0 * 0.3, 2.0 * 0.1, 0.0) / mass;
    let parallel = |m: f64, c: Vector3<f64>| {
        let d = c - com;
        (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
    };
    let inertia = Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.02))
        + parallel(1.0, Vector3::new(0.1, 0.0, 0.0))
        + Matrix3::from_diagonal(&Vector3::new(0.03, 0.01, 0.03))
        + parallel(2.0, Vector3::new(0.3, 0.1, 0.0));
    let i = inertia;
    let single = robot_text(&[
        joint("j1", "revolute", "base", "l1", [0.0, 0.0, 0.1], Z, [0.0, 0.0, 1.0]),
        link("l1", 1.0, [0.1, 0.0, 0.0], [0.01, 0.0, 0.0, 0.02, 0.0, 0.02], Z),
        joint("j2", "revolute", "l1", "l2", [0.3, 0.0, 0.0], [0.4, 0.0, 0.0], [0.0, 1.0, 0.0]),
        link("l2", mass, com.into(), [i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)]], Z),
    ]);
    let merged_chain = chain(&merged);
    assert_eq!(merged_chain.bodies[1].merged, vec!["l2b".to_string()]);
    let (a, b) = (robot::<2>(&merged), robot::<2>(&single));
    let mut u = Uniform(7);
    for _ in 0..20 {
        let q = u.vector::<2>(-3.0, 3.0);
        let qd = u.vector::<2>(-2.0, 2.0);
        let (da, db) = (a.dynamics(&q, &qd), b.dynamics(&q, &qd));
        assert!((da.m - db.m).amax() < 1e-12 && (da.c - db.c).amax() < 1e-12 && (da.g - db.g).amax() < 1e-12);
    }
    // The tip of the merged robot is the welded link's frame.
    let tip = a.tip_position(&SVector::<f64, 2>::zeros());
    assert!((tip - Vector3::new(0.6, 0.0, 0.1)).amax() < 1e-12, "{tip}");
}

#[test]
fn gear_scales_b_and_damping_comes_from_the_urdf() {
    let text = PLANAR2R.replace(
        "<axis xyz=\"0 0 1\"/>\n  </joint>\n  <link name=\"link2\">",
        "<axis xyz=\"0 0 1\"/>\n    <dynamics damping=\"0.3\"/>\n  </joint>\n  <link name=\"link2\">",
    );
    let mut c = chain(&text);
    assert_eq!(c.joints[1].damping, 0.3);
    c.joints[0].gear = 50.0;
    let r = SerialRobot::<2>::new(&c, Vector3::zeros()).unwrap();
    assert_eq!(r.input_matrix(), SMatrix::<f64, 2, 2>::new(50.0, 0.0, 0.0, 1.0));
    assert_eq!(r.damping(), SMatrix::<f64, 2, 2>::new(0.0, 0.0, 0.0, 0.3));
}

#[test]
fn feasibility_is_within_the_joint_limits() {
    let panda = robot::<7>(PANDA);
    let inside = SVector::<f64, 7>::from([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]);
    assert!(panda.feasible(&inside));
    let mut outside = inside;
    outside[3] = 0.0; // joint 4 stops at −0.0698 rad
    assert!(!panda.feasible(&outside));
    assert!(!panda.feasible(&SVector::from_element(f64::NAN)));
    // Continuous joints have no limit.
    let arm = robot::<2>(PLANAR2R);
    assert!(arm.feasible(&SVector::<f64, 2>::new(100.0, -100.0)));
}

// ---------------------------------------------------------------------------
// The parameter table.

#[test]
fn the_parameter_table_has_eight_values_per_joint_with_the_documented_defaults() {
    let c = chain(PLANAR2R);
    let table = c.parameters(&Dispersions::default()).unwrap();
    let names: Vec<&str> = table.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "mass.link1",
            "com.link1.x",
            "com.link1.y",
            "com.link1.z",
            "inertia.link1",
            "mass.link2",
            "com.link2.x",
            "com.link2.y",
            "com.link2.z",
            "inertia.link2",
            "origin.shoulder.x",
            "origin.shoulder.y",
            "origin.shoulder.z",
            "origin.elbow.x",
            "origin.elbow.y",
            "origin.elbow.z",
        ]
    );
    assert_eq!((table[0].nominal, table[0].std), (1.0, 0.05));
    assert_eq!((table[1].nominal, table[1].std), (0.25, 0.005));
    assert_eq!((table[4].nominal, table[4].std, table[4].unit), (1.0, 0.05, "1"));
    assert_eq!((table[13].nominal, table[13].std), (0.5, 0.001));
    // The nominal values give back the same robot.
    assert_eq!(c.with_values(&c.nominal_values()).unwrap(), c);
}

#[test]
fn per_link_overrides_replace_the_defaults_and_unknown_names_are_refused() {
    let c = chain(PLANAR2R);
    let mut d = Dispersions::default();
    d.overrides.insert("mass.link2".into(), 0.2);
    d.overrides.insert("origin.elbow".into(), 0.0);
    let table = c.parameters(&d).unwrap();
    assert_eq!(table[5].std, 0.2);
    assert_eq!(table[0].std, 0.05);
    assert_eq!(table[13].std, 0.0);
    d.overrides.insert("mass.link9".into(), 0.1);
    let e = c.parameters(&d).unwrap_err().to_string();
    assert!(e.starts_with("mass.link9: names no body or joint"), "{e}");
    assert!(e.contains("mass.link1") && e.contains("origin.shoulder"), "{e}");
    let mut d = Dispersions::default();
    d.overrides.insert("com.link1".into(), -1.0);
    assert_eq!(c.parameters(&d).unwrap_err().to_string(), "com.link1: dispersion -1 must be finite and >= 0");
}

#[test]
fn drawn_values_that_are_not_physical_are_detected() {
    let c = chain(PLANAR2R);
    let nominal = c.nominal_values();
    let mut v = nominal.clone();
    v[5] = -0.1;
    let e = c.with_values(&v).unwrap_err();
    assert_eq!(e.what, "mass.link2");
    let mut v = nominal.clone();
    v[4] = -0.01;
    let e = c.with_values(&v).unwrap_err();
    assert_eq!(e.what, "inertia.link1");
    assert!(e.reason.contains("inertia scale -0.01 is not > 0"), "{e}");
}

#[test]
fn an_inertia_scale_keeps_a_slender_link_physical() {
    // A slender rod's moments (0, I, I) sit on the triangle inequality's
    // edge; scaling the whole tensor, however far, keeps it a rigid body,
    // where perturbing one moment by a few per cent would not.
    let c = chain(PLANAR2R);
    let mut v = c.nominal_values();
    for scale in [1e-3, 0.9, 1.1, 1e3] {
        v[4] = scale;
        let drawn = c.with_values(&v).unwrap();
        assert_eq!(drawn.bodies[0].inertia, c.bodies[0].inertia * scale);
        assert!(unphysical_inertia(&drawn.bodies[0].inertia).is_none());
    }
    // The hot path's check (no eigen-decomposition) takes and refuses the
    // same draws as the chain's full one, down to a scale that underflows.
    let arm = robot::<2>(PLANAR2R);
    for scale in [1e-320, 1e-300, 1e-3, 1.0, 1e3, 1e300, 0.0, -1.0, f64::NAN, f64::INFINITY] {
        v[4] = scale;
        let drawn = c.with_values(&v);
        assert_eq!(arm.with_values(&v).is_some(), drawn.is_ok(), "scale {scale}");
        if let Ok(drawn) = drawn {
            assert_eq!(arm.with_values(&v), SerialRobot::new(&drawn, arm.gravity()), "scale {scale}");
        }
    }
    let mut bent = c.bodies[0].inertia;
    bent[(2, 2)] *= 1.05;
    assert!(unphysical_inertia(&bent).unwrap().contains("triangle inequality"));
}

// ---------------------------------------------------------------------------
// The example robot.

#[test]
fn the_panda_is_accepted_with_seven_joints_and_its_flange_as_tip() {
    let c = chain(PANDA);
    assert_eq!(c.dof(), 7);
    assert_eq!((c.base_link.as_str(), c.tip_link.as_str()), ("panda_link0", "panda_link8"));
    assert_eq!(c.bodies[6].merged, vec!["panda_link8".to_string()]);
    // At q = 0 the arm stands up: flange at (a4 - a5 + a7, 0, d1 + d3 + d5 - d_flange).
    let tip = robot::<7>(PANDA).tip_position(&SVector::zeros());
    assert!((tip - Vector3::new(0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107)).amax() < 1e-12, "{tip}");
}

/// The Panda task for the study of this robot: q0 to q_end, inside the joint
/// limits and away from singularities along the straight joint-space path.
pub const PANDA_Q0: [f64; 7] = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
pub const PANDA_Q_END: [f64; 7] = [0.6, 0.2, -0.4, -1.6, 0.3, 1.9, 0.4];

/// Smallest singular value of the tip's position Jacobian (m/rad), by
/// central differences: near zero at a kinematic singularity of the arm.
fn reach<const N: usize>(r: &SerialRobot<N>, q: &SVector<f64, N>) -> f64 {
    let h = 1e-6;
    let columns: Vec<Vector3<f64>> = (0..N)
        .map(|k| {
            let mut step = SVector::<f64, N>::zeros();
            step[k] = h;
            (r.tip_position(&(q + step)) - r.tip_position(&(q - step))) / (2.0 * h)
        })
        .collect();
    nalgebra::Matrix3xX::from_columns(&columns).singular_values().min()
}

#[test]
fn the_panda_task_stays_inside_the_limits_and_away_from_singularities() {
    let panda = robot::<7>(PANDA);
    let (q0, q1) = (SVector::<f64, 7>::from(PANDA_Q0), SVector::<f64, 7>::from(PANDA_Q_END));
    let (mut worst_cond, mut worst_reach): (f64, f64) = (0.0, f64::INFINITY);
    for k in 0..=100 {
        let s = k as f64 / 100.0;
        let q = q0 + (q1 - q0) * s;
        // Every joint keeps 0.1 rad from its limits.
        for (i, (lo, hi)) in panda.limits().iter().enumerate() {
            assert!(q[i] > lo + 0.1 && q[i] < hi - 0.1, "joint {} at {} near its limits", i + 1, q[i]);
        }
        let eig = panda.dynamics(&q, &SVector::zeros()).m.symmetric_eigenvalues();
        worst_cond = worst_cond.max(eig.max() / eig.min());
        worst_reach = worst_reach.min(reach(&panda, &q));
    }
    println!(
        "panda task: max cond(M) = {worst_cond:.1}, min singular value of the tip Jacobian = {worst_reach:.3} m/rad"
    );
    // M's conditioning is set by the light wrist against the heavy shoulder
    // (inertias two to three orders of magnitude apart), not by a singularity.
    assert!(worst_cond < 1000.0, "cond(M) reaches {worst_cond}");
    assert!(worst_reach > 0.1, "the tip Jacobian nearly loses rank: {worst_reach}");
}
