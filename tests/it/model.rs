//! docs/model.md sections 1 to 3 and 7: the test vector, the closed forms of the
//! matrices, and the invariants any implementation must pass.
//!
//! The closed forms are checked against independent constructions written
//! here from the model's definitions: the mass matrix from the bodies'
//! kinetic energy, the Coriolis matrix from Christoffel symbols of that mass
//! matrix, and the reduced matrices as `Rᵀ M R` etc. with the full 10x10
//! matrices. Finite differences use central quotients with step `H`: their
//! truncation error is O(H²) ≈ 1e-10 times a third derivative of order one,
//! their rounding error about 1e-16 / H ≈ 1e-11, so 1e-7 leaves a wide
//! margin without hiding any real mistake (which shows at the 1e-2 level).

use std::f64::consts::PI;

use nalgebra::{Matrix2, Matrix4, SMatrix, SVector, Vector2, Vector4};
use rmuq::factor::{cholesky, spd_solve};
use rmuq::mechanism::{Arm2r, Dynamics, Mechanism, ParamDef, Prrr3, Targets};

type Q = SVector<f64, 10>;
type M10 = SMatrix<f64, 10, 10>;

/// Central-difference step.
const H: f64 = 1e-5;
/// Tolerance of a finite-difference comparison (see the module docs).
const FD_TOL: f64 = 1e-7;

fn nominal() -> [f64; 38] {
    Prrr3::new().params(&Prrr3::new().nominal_values())
}

/// Offset of the first element of parameter group `name` in a flat table.
fn offset(table: &[ParamDef], name: &str) -> usize {
    let mut at = 0;
    for def in table {
        if def.name == name {
            return at;
        }
        at += def.len();
    }
    panic!("no parameter {name}");
}

fn get(p: &[f64], name: &str, i: usize) -> f64 {
    p[offset(Prrr3::new().table(), name) + i]
}

/// Parameters away from the symmetric nominal set, so that a limb index
/// or a parameter mixed up between limbs shows up.
fn generic() -> [f64; 38] {
    let mut p = nominal();
    let mut set = |name: &str, values: &[f64]| {
        let at = offset(Prrr3::new().table(), name);
        p[at..at + values.len()].copy_from_slice(values);
    };
    set("l1", &[0.49, 0.5, 0.512]);
    set("l2", &[0.61, 0.595, 0.6]);
    set("m1", &[0.1, 0.12, 0.09]);
    set("m2", &[0.11, 0.1, 0.095]);
    set("a1", &[0.21, 0.19, 0.2]);
    set("a2", &[0.3, 0.31, 0.29]);
    set("r", &[0.107, 0.11, 0.104]);
    set("m_p", &[1.45]);
    set("m_delta", &[0.9]);
    set("alpha", &[0.07]);
    set("g2", &[0.01, -0.005]);
    set("g3", &[0.69, 0.008]);
    set("gp", &[0.352, 0.695]);
    p
}

fn test_state() -> (Vector4<f64>, Vector4<f64>) {
    (Vector4::new(0.3, 0.3, 0.0, 0.05), Vector4::new(0.1, -0.2, 0.3, 0.05))
}

/// Poses along and around the paper's task (all of them close).
fn poses() -> Vec<(Vector4<f64>, Vector4<f64>)> {
    vec![
        test_state(),
        (Vector4::new(0.35, 0.35, 0.0, 0.05), Vector4::new(0.05, 0.05, 0.0, 0.0)),
        (Vector4::new(0.4, 0.4, 0.0, 0.05), Vector4::new(-0.2, 0.1, -0.4, 0.1)),
        (Vector4::new(0.33, 0.37, 0.1, 0.0), Vector4::new(0.3, 0.2, 0.5, -0.2)),
        (Vector4::new(0.38, 0.32, -0.08, 0.1), Vector4::new(-0.1, -0.3, 0.2, 0.15)),
    ]
}

fn parameter_sets() -> [(&'static str, [f64; 38]); 2] {
    [("nominal", nominal()), ("generic", generic())]
}

fn assert_close<const R: usize, const C: usize>(
    got: &SMatrix<f64, R, C>,
    want: &SMatrix<f64, R, C>,
    tol: f64,
    what: &str,
) {
    let diff = (got - want).abs().max();
    assert!(diff <= tol, "{what}: max difference {diff:e} > {tol:e}\n got {got}\nwant {want}");
}

/// `a` wrapped to (-pi, pi]: joint angles come out of atan2 and may jump by 2 pi.
fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w == -PI { PI } else { w }
}

/// The full coordinates q = [delta, theta_1, psi_1, ..., theta_3, psi_3, x_E, y_E, phi_E].
fn full_q(p: &[f64; 38], z: &Vector4<f64>) -> Q {
    let d = Prrr3::dependent(p, z).expect("the pose closes");
    let mut q = Q::zeros();
    q[0] = z[3];
    for (k, x) in d.iter().enumerate() {
        q[1 + k] = *x;
    }
    q[7] = z[0];
    q[8] = z[1];
    q[9] = z[2];
    q
}

fn u(a: f64) -> Vector2<f64> {
    Vector2::new(a.cos(), a.sin())
}

fn n(a: f64) -> Vector2<f64> {
    Vector2::new(-a.sin(), a.cos())
}

/// `M(q)` of docs/model.md section 3, transcribed entry by entry.
fn mass10(p: &[f64], q: &Q) -> M10 {
    let mut m = M10::zeros();
    let k = get(p, "k_link", 0);
    for i in 0..3 {
        let (l1, l2) = (get(p, "l1", i), get(p, "l2", i));
        let (m1, m2) = (get(p, "m1", i), get(p, "m2", i));
        let (a1, a2) = (get(p, "a1", i), get(p, "a2", i));
        let (i1, i2) = (k * m1 * l1 * l1, k * m2 * l2 * l2);
        let (t, s) = (1 + 2 * i, 2 + 2 * i);
        let c = q[s].cos();
        m[(t, t)] = i1 + m1 * a1 * a1 + i2 + m2 * (l1 * l1 + a2 * a2 + 2.0 * l1 * a2 * c);
        m[(t, s)] = i2 + m2 * (a2 * a2 + l1 * a2 * c);
        m[(s, t)] = m[(t, s)];
        m[(s, s)] = i2 + m2 * a2 * a2;
    }
    let alpha = get(p, "alpha", 0);
    let big_a1 = get(p, "m1", 0) * get(p, "a1", 0) + get(p, "m2", 0) * get(p, "l1", 0);
    let big_a2 = get(p, "m2", 0) * get(p, "a2", 0);
    m[(0, 0)] = get(p, "m_delta", 0) + get(p, "m1", 0) + get(p, "m2", 0);
    m[(0, 1)] = big_a1 * (alpha - q[1]).sin() + big_a2 * (alpha - q[1] - q[2]).sin();
    m[(1, 0)] = m[(0, 1)];
    m[(0, 2)] = big_a2 * (alpha - q[1] - q[2]).sin();
    m[(2, 0)] = m[(0, 2)];
    let mp = get(p, "m_p", 0);
    m[(7, 7)] = mp;
    m[(8, 8)] = mp;
    m[(9, 9)] = get(p, "k_platform", 0) * mp * get(p, "r", 0).powi(2);
    m
}

/// `M(q)` from first principles: the kinetic energy of every body,
/// `T = sum ½ m |v_c|² + ½ I w²`, with `v_c = J_c qd` and `w = J_w qd`.
fn mass10_from_bodies(p: &[f64], q: &Q) -> M10 {
    let mut m = M10::zeros();
    let k = get(p, "k_link", 0);
    let mut body = |mass: f64, inertia: f64, jc: SMatrix<f64, 2, 10>, jw: SMatrix<f64, 1, 10>| {
        m += mass * jc.transpose() * jc + inertia * jw.transpose() * jw;
    };
    let alpha = get(p, "alpha", 0);
    for i in 0..3 {
        let (l1, l2) = (get(p, "l1", i), get(p, "l2", i));
        let (m1, m2) = (get(p, "m1", i), get(p, "m2", i));
        let (a1, a2) = (get(p, "a1", i), get(p, "a2", i));
        let (t, s) = (1 + 2 * i, 2 + 2 * i);
        let (theta, psi) = (q[t], q[s]);
        // The base of limb 1 slides with delta along u(alpha).
        let mut base = SMatrix::<f64, 2, 10>::zeros();
        if i == 0 {
            base.set_column(0, &u(alpha));
        }
        let mut jc1 = base;
        jc1.set_column(t, &(a1 * n(theta)));
        let mut jw1 = SMatrix::<f64, 1, 10>::zeros();
        jw1[t] = 1.0;
        body(m1, k * m1 * l1 * l1, jc1, jw1);
        let mut jc2 = base;
        jc2.set_column(t, &(l1 * n(theta) + a2 * n(theta + psi)));
        jc2.set_column(s, &(a2 * n(theta + psi)));
        let mut jw2 = jw1;
        jw2[s] = 1.0;
        body(m2, k * m2 * l2 * l2, jc2, jw2);
    }
    let mut slider = SMatrix::<f64, 2, 10>::zeros();
    slider.set_column(0, &u(alpha));
    body(get(p, "m_delta", 0), 0.0, slider, SMatrix::zeros());
    let mp = get(p, "m_p", 0);
    let mut jc = SMatrix::<f64, 2, 10>::zeros();
    jc[(0, 7)] = 1.0;
    jc[(1, 8)] = 1.0;
    let mut jw = SMatrix::<f64, 1, 10>::zeros();
    jw[9] = 1.0;
    body(mp, get(p, "k_platform", 0) * mp * get(p, "r", 0).powi(2), jc, jw);
    m
}

/// `C(q, qd)` of docs/model.md section 3, transcribed entry by entry.
fn coriolis10(p: &[f64], q: &Q, qd: &Q) -> M10 {
    let mut c = M10::zeros();
    for i in 0..3 {
        let (t, s) = (1 + 2 * i, 2 + 2 * i);
        let h = get(p, "m2", i) * get(p, "l1", i) * get(p, "a2", i) * q[s].sin();
        c[(t, t)] = -h * qd[s];
        c[(t, s)] = -h * (qd[t] + qd[s]);
        c[(s, t)] = h * qd[t];
    }
    let alpha = get(p, "alpha", 0);
    let big_a1 = get(p, "m1", 0) * get(p, "a1", 0) + get(p, "m2", 0) * get(p, "l1", 0);
    let big_a2 = get(p, "m2", 0) * get(p, "a2", 0);
    let g1 = -big_a1 * (alpha - q[1]).cos() - big_a2 * (alpha - q[1] - q[2]).cos();
    let g2 = -big_a2 * (alpha - q[1] - q[2]).cos();
    c[(0, 1)] = g1 * qd[1] + g2 * qd[2];
    c[(0, 2)] = g2 * (qd[1] + qd[2]);
    c
}

/// `C_kj = sum_i ½ (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i`, with the
/// partial derivatives of `mass` taken by central differences.
fn christoffel<const D: usize>(
    mass: impl Fn(&SVector<f64, D>) -> SMatrix<f64, D, D>,
    q: &SVector<f64, D>,
    qd: &SVector<f64, D>,
) -> SMatrix<f64, D, D> {
    let dm: Vec<SMatrix<f64, D, D>> = (0..D)
        .map(|i| {
            let mut e = SVector::<f64, D>::zeros();
            e[i] = H;
            (mass(&(q + e)) - mass(&(q - e))) / (2.0 * H)
        })
        .collect();
    SMatrix::from_fn(|k, j| (0..D).map(|i| 0.5 * (dm[i][(k, j)] + dm[j][(k, i)] - dm[k][(i, j)]) * qd[i]).sum())
}

#[test]
fn test_vector_joint_angles() {
    let (z, _) = test_state();
    let q = Prrr3::dependent(&nominal(), &z).expect("the test pose closes");
    let want = [-3.5162172879, 2.6000573837, -0.7187186667, 2.5750277980, 3.9213708992, -2.4309936527];
    for (g, w) in q.iter().zip(want) {
        assert!((g - w).abs() < 1e-9, "q_D = {q:?}, want {want:?}");
    }
}

#[test]
fn test_vector_reduced_matrices() {
    let (z, zd) = test_state();
    let r = Prrr3::new().reduced(&nominal(), &z, &zd).expect("the test pose closes");
    #[rustfmt::skip]
    let m = Matrix4::new(
        1.6684057004, -0.1604243066, -0.0036557856, -0.0882904480,
        -0.1604243066, 2.1843432092, 0.0042780470, 0.1644513674,
        -0.0036557856, 0.0042780470, 0.0142811702, 0.0094470779,
        -0.0882904480, 0.1644513674, 0.0094470779, 1.2771922107);
    #[rustfmt::skip]
    let c = Matrix4::new(
        -0.0336592998, 0.0542654718, 0.0006789621, 0.0049627848,
        0.1525321075, 0.0266794775, 0.0012574487, -0.0238662437,
        -0.0147911103, -0.0099384086, -0.0000143669, -0.0005310180,
        0.0790880073, -0.1909296773, -0.0137413057, -0.0790880073);
    #[rustfmt::skip]
    let e = Matrix4::new(
        2.3624726766, -1.0494884011, -0.2463097206, 0.0,
        -3.0779550576, 3.5753736783, -3.0562213632, 0.0,
        -0.2527845764, -0.3874586238, -0.2963814614, 0.0,
        -2.3624726766, 0.0, 0.0, 1.0);
    // The printed values carry ten decimals: 1e-9 is their rounding plus margin.
    assert_close(&r.m, &m, 1e-9, "M~");
    assert_close(&r.c, &c, 1e-9, "C~");
    assert_close(&r.e, &e, 1e-9, "E~");
}

#[test]
fn loop_closure_residual_vanishes() {
    for (label, p) in parameter_sets() {
        for (z, _) in poses() {
            assert!(Prrr3::new().closes(&p, &z), "{label}: {z} should close");
            let q = Prrr3::dependent(&p, &z).expect("closes");
            for i in 0..3 {
                let f = Prrr3::closure_residual(&p, i, &z, q[2 * i], q[2 * i + 1]);
                assert!(f.norm() < 1e-12, "{label}: limb {i} at {z}: residual {f}");
            }
        }
    }
}

#[test]
fn closure_residual_detects_wrong_angles() {
    // The residual is a real check: a perturbed joint angle leaves the loop open.
    let p = nominal();
    let (z, _) = test_state();
    let q = Prrr3::dependent(&p, &z).expect("closes");
    let f = Prrr3::closure_residual(&p, 1, &z, q[2] + 1e-3, q[3]);
    assert!(f.norm() > 1e-4, "residual {f}");
}

#[test]
fn working_mode_follows_the_elbow_signs() {
    let p = nominal();
    for (z, _) in poses() {
        let q = Prrr3::dependent(&p, &z).expect("closes");
        let signs = [q[1].signum(), q[3].signum(), q[5].signum()];
        assert_eq!(signs, [1.0, 1.0, -1.0], "psi at {z}: {q:?}");
    }
    // Flipping a sign selects the other branch: same |psi|, opposite sign.
    let mut flipped = p;
    flipped[offset(Prrr3::new().table(), "elbow") + 2] = 1.0;
    let (z, _) = test_state();
    let a = Prrr3::dependent(&p, &z).expect("closes");
    let b = Prrr3::dependent(&flipped, &z).expect("closes");
    assert!((a[5] + b[5]).abs() < 1e-12 && b[5] > 0.0, "{a:?} vs {b:?}");
}

#[test]
fn unreachable_poses_do_not_close() {
    let p = nominal();
    // Far outside every limb's reach.
    let far = Vector4::new(2.0, 2.0, 0.0, 0.05);
    assert!(!Prrr3::new().closes(&p, &far));
    assert!(Prrr3::dependent(&p, &far).is_none());
    assert!(Prrr3::new().reduced(&p, &far, &Vector4::zeros()).is_none());
    // Limb 2 fully stretched: |d| = L_21 + L_22 exactly, a fold (|cos psi| = 1).
    let reach = get(&p, "l1", 1) + get(&p, "l2", 1);
    let dir = Vector2::new(1.0, 1.0).normalize();
    let pivot = dir * reach;
    let centre = pivot - get(&p, "r", 1) * u(get(&p, "beta", 1));
    let fold = Vector4::new(centre.x, centre.y, 0.0, 0.05);
    assert!(!Prrr3::new().closes(&p, &fold), "a fold is not feasible");
    // The margin: |cos psi| < 1 - 1e-3 closes, anything nearer the fold does not.
    let (l1, l2) = (get(&p, "l1", 1), get(&p, "l2", 1));
    let at = |cos_psi: f64| {
        let d = (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * cos_psi).sqrt();
        let c = dir * d - get(&p, "r", 1) * u(get(&p, "beta", 1));
        Vector4::new(c.x, c.y, 0.0, 0.05)
    };
    assert!(Prrr3::new().closes(&p, &at(1.0 - 1.1e-3)));
    assert!(!Prrr3::new().closes(&p, &at(1.0 - 0.9e-3)));
    assert!(!Prrr3::new().closes(&p, &at(1.0 - 1e-6)));
    // The same at the other fold, the limb folded back on itself (|d| = L_22 - L_21);
    // limbs 1 and 3 close there.
    assert!(Prrr3::new().closes(&p, &at(-1.0 + 1.1e-3)));
    assert!(!Prrr3::new().closes(&p, &at(-1.0 + 0.9e-3)));
}

#[test]
fn parameter_tables_are_the_papers() {
    // docs/model.md section 1, Table I: (name, nominal, STD).
    let beta = [90f64, 210.0, 330.0].map(f64::to_radians);
    let want: [(&str, &[f64], &[f64]); 17] = [
        ("l1", &[0.5; 3], &[0.01; 3]),
        ("l2", &[0.6; 3], &[0.01; 3]),
        ("m1", &[0.1; 3], &[0.0; 3]),
        ("m2", &[0.1; 3], &[0.0; 3]),
        ("a1", &[0.2; 3], &[0.01; 3]),
        ("a2", &[0.3; 3], &[0.01; 3]),
        ("r", &[0.107; 3], &[0.0; 3]),
        ("beta", &beta, &[0.0; 3]),
        ("elbow", &[1.0, 1.0, -1.0], &[0.0; 3]),
        ("m_p", &[1.5], &[0.05]),
        ("m_delta", &[1.0], &[0.0]),
        ("alpha", &[0.0], &[0.1]),
        ("g2", &[0.0, 0.0], &[0.01; 2]),
        ("g3", &[0.7, 0.0], &[0.01; 2]),
        ("gp", &[0.35, 0.7], &[0.01; 2]),
        ("k_link", &[1.0 / 12.0], &[0.0]),
        ("k_platform", &[0.5], &[0.0]),
    ];
    assert_eq!(Prrr3::new().table().len(), want.len());
    for (def, (name, nominal, std)) in Prrr3::new().table().iter().zip(want) {
        assert_eq!(def.name, name);
        assert_eq!(def.std, std, "{name} STD");
        for (g, w) in def.nominal.iter().zip(nominal) {
            assert!((g - w).abs() < 1e-15, "{name}: {:?} vs {nominal:?}", def.nominal);
        }
        assert_eq!(def.len(), nominal.len());
    }
    // Twenty random parameters.
    assert_eq!(Prrr3::new().std_values().iter().filter(|s| **s > 0.0).count(), 20);
    // docs/model.md section 7.
    let arm: [(&str, &[f64], &[f64]); 4] = [
        ("l", &[0.5, 0.5], &[0.01; 2]),
        ("m", &[1.0, 1.0], &[0.05; 2]),
        ("a", &[0.25, 0.25], &[0.01; 2]),
        ("k_link", &[1.0 / 12.0], &[0.0]),
    ];
    for (def, (name, nominal, std)) in Arm2r::new().table().iter().zip(arm) {
        assert_eq!((def.name.as_str(), def.nominal.as_slice(), def.std.as_slice()), (name, nominal, std));
    }
    assert_eq!(Arm2r::new().table().len(), 4);
}

#[test]
fn velocity_map_matches_finite_differences_of_the_joint_angles() {
    for (label, p) in parameter_sets() {
        for (z, zd) in poses() {
            let (r, _) = Prrr3::velocity_map(&p, &z, &zd).expect("closes");
            let plus = full_q(&p, &(z + zd * H));
            let minus = full_q(&p, &(z - zd * H));
            let fd = (plus - minus).map(wrap) / (2.0 * H);
            assert_close(&(r * zd), &fd, FD_TOL, &format!("{label}: R zd at {z}"));
        }
    }
}

#[test]
fn velocity_map_derivative_matches_finite_differences() {
    for (label, p) in parameter_sets() {
        for (z, zd) in poses() {
            let (_, r_dot) = Prrr3::velocity_map(&p, &z, &zd).expect("closes");
            let (r_plus, _) = Prrr3::velocity_map(&p, &(z + zd * H), &zd).expect("closes");
            let (r_minus, _) = Prrr3::velocity_map(&p, &(z - zd * H), &zd).expect("closes");
            let fd = (r_plus - r_minus) / (2.0 * H);
            assert_close(&r_dot, &fd, FD_TOL, &format!("{label}: Rdot at {z}"));
        }
    }
}

#[test]
fn mass_matrix_closed_form_is_the_kinetic_energy_of_the_bodies() {
    for (label, p) in parameter_sets() {
        for (z, _) in poses() {
            let q = full_q(&p, &z);
            assert_close(&mass10(&p, &q), &mass10_from_bodies(&p, &q), 1e-14, &format!("{label}: M at {z}"));
        }
    }
}

#[test]
fn coriolis_closed_form_is_the_christoffel_matrix() {
    for (label, p) in parameter_sets() {
        for (z, zd) in poses() {
            let q = full_q(&p, &z);
            let (r, _) = Prrr3::velocity_map(&p, &z, &zd).expect("closes");
            let qd = r * zd;
            let want = christoffel(|q| mass10(&p, q), &q, &qd);
            assert_close(&coriolis10(&p, &q, &qd), &want, FD_TOL, &format!("{label}: C at {z}"));
        }
    }
}

#[test]
fn reduced_matrices_are_the_projections_of_the_full_ones() {
    // B places tau_theta_i on theta_i and F_delta on delta.
    let mut b = SMatrix::<f64, 10, 4>::zeros();
    b[(1, 0)] = 1.0;
    b[(3, 1)] = 1.0;
    b[(5, 2)] = 1.0;
    b[(0, 3)] = 1.0;
    for (label, p) in parameter_sets() {
        for (z, zd) in poses() {
            let q = full_q(&p, &z);
            let (r, r_dot) = Prrr3::velocity_map(&p, &z, &zd).expect("closes");
            let m = mass10(&p, &q);
            let c = coriolis10(&p, &q, &(r * zd));
            let got = Prrr3::new().reduced(&p, &z, &zd).expect("closes");
            let what = |name: &str| format!("{label}: {name} at {z}");
            assert_close(&got.m, &(r.transpose() * m * r), 1e-12, &what("M~ = RᵀMR"));
            assert_close(&got.c, &(r.transpose() * m * r_dot + r.transpose() * c * r), 1e-12, &what("C~"));
            assert_close(&got.e, &(r.transpose() * b), 1e-12, &what("E~ = RᵀB"));
            assert!(cholesky(&got.m).is_some(), "{}", what("M~ positive definite"));
            // Symmetric up to rounding (the product is not formed symmetrically).
            assert_close(&got.m, &got.m.transpose(), 1e-15, &what("M~ symmetric"));
        }
    }
}

#[test]
fn input_matrix_alone_is_the_reduced_one() {
    for (label, p) in parameter_sets() {
        for (z, zd) in poses() {
            let e = Prrr3::new().input_matrix(&p, &z).expect("closes");
            let want = Prrr3::new().reduced(&p, &z, &zd).expect("closes").e;
            assert_close(&e, &want, 1e-15, &format!("{label}: E~ at {z}"));
        }
    }
    assert!(Prrr3::new().input_matrix(&nominal(), &Vector4::new(2.0, 2.0, 0.0, 0.05)).is_none());
    let (z, zd) = arm_states()[0];
    assert_eq!(
        Arm2r::new().input_matrix(&arm(), &z),
        Some(Arm2r::new().reduced(&arm(), &z, &zd).expect("no constraints").e)
    );
}

#[test]
fn reduced_mass_rate_minus_twice_coriolis_is_skew() {
    for (label, p) in parameter_sets() {
        for (z, zd) in poses() {
            let m_at = |z: &Vector4<f64>| Prrr3::new().reduced(&p, z, &zd).expect("closes").m;
            let m_dot = (m_at(&(z + zd * H)) - m_at(&(z - zd * H))) / (2.0 * H);
            let c = Prrr3::new().reduced(&p, &z, &zd).expect("closes").c;
            let n = m_dot - 2.0 * c;
            // Not trivially zero: the skew part is of order |C~|.
            assert!(n.abs().max() > 1e-3, "{label}: Mdot - 2C vanishes at {z}");
            assert_close(&(n + n.transpose()), &Matrix4::zeros(), FD_TOL, &format!("{label}: (Mdot - 2C) sym at {z}"));
        }
    }
}

/// Relative drift of `½ zdᵀ M~ zd` over `steps` RK4 steps of `M~ zdd = -C~ zd`.
fn energy_drift<const D: usize>(
    reduced: impl Fn(&SVector<f64, D>, &SVector<f64, D>) -> (SMatrix<f64, D, D>, SMatrix<f64, D, D>),
    z0: SVector<f64, D>,
    zd0: SVector<f64, D>,
    dt: f64,
    steps: usize,
) -> f64 {
    let energy = |z: &SVector<f64, D>, zd: &SVector<f64, D>| 0.5 * zd.dot(&(reduced(z, zd).0 * zd));
    let accel = |z: &SVector<f64, D>, zd: &SVector<f64, D>| {
        let (m, c) = reduced(z, zd);
        spd_solve(&m, &(-(c * zd))).expect("M~ is positive definite")
    };
    let (mut z, mut zd) = (z0, zd0);
    let start = energy(&z, &zd);
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        let (k1z, k1v) = (zd, accel(&z, &zd));
        let (k2z, k2v) = {
            let (zz, vv) = (z + k1z * (dt / 2.0), zd + k1v * (dt / 2.0));
            (vv, accel(&zz, &vv))
        };
        let (k3z, k3v) = {
            let (zz, vv) = (z + k2z * (dt / 2.0), zd + k2v * (dt / 2.0));
            (vv, accel(&zz, &vv))
        };
        let (k4z, k4v) = {
            let (zz, vv) = (z + k3z * dt, zd + k3v * dt);
            (vv, accel(&zz, &vv))
        };
        z += (k1z + k2z * 2.0 + k3z * 2.0 + k4z) * (dt / 6.0);
        zd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
        worst = worst.max((energy(&z, &zd) - start).abs() / start);
    }
    worst
}

/// RK4's global error is O(dt⁴): energy drift is integrator error only if it
/// falls about 16-fold when dt halves. A model error (a symmetric part in
/// `Mdot - 2C`) would give a drift that does not shrink with dt at all: on
/// the 3-(P)RRR, scaling `C~` by 0.99 drifts by 3e-4 at every dt, against
/// 1e-10 (dt = 0.02 s), 8e-12 (0.01 s) and 3e-15 (0.001 s) for the model.
fn assert_energy_conserved<const D: usize>(
    what: &str,
    reduced: impl Fn(&SVector<f64, D>, &SVector<f64, D>) -> (SMatrix<f64, D, D>, SMatrix<f64, D, D>) + Copy,
    z0: SVector<f64, D>,
    zd0: SVector<f64, D>,
    span: f64,
) {
    let coarse_dt = span / 25.0;
    let coarse = energy_drift(reduced, z0, zd0, coarse_dt, 25);
    let fine = energy_drift(reduced, z0, zd0, coarse_dt / 2.0, 50);
    assert!(coarse / fine > 10.0, "{what}: drift {coarse:e} at dt, {fine:e} at dt/2: not fourth order");
    let small = energy_drift(reduced, z0, zd0, span / 500.0, 500);
    // 20⁴ = 1.6e5 times smaller than the coarse drift, with rounding on top.
    assert!(small < coarse / 1e4 + 1e-13, "{what}: drift {small:e} with a small dt (coarse {coarse:e})");
    assert!(small < 1e-8, "{what}: relative energy drift {small:e} with a small dt");
}

#[test]
fn kinetic_energy_is_conserved_without_input() {
    for (label, p) in parameter_sets() {
        let (z, zd) = test_state();
        let reduced = |z: &Vector4<f64>, zd: &Vector4<f64>| {
            let r = Prrr3::new().reduced(&p, z, zd).expect("the free motion stays feasible");
            (r.m, r.c)
        };
        assert_energy_conserved(label, reduced, z, zd, 0.5);
    }
}

// The planar 2R arm (docs/model.md section 7).

fn arm() -> [f64; 7] {
    Arm2r::new().params(&Arm2r::new().nominal_values())
}

fn arm_get(p: &[f64], name: &str, i: usize) -> f64 {
    p[offset(Arm2r::new().table(), name) + i]
}

/// The arm's mass matrix from the kinetic energy of its two links (fixed base).
fn arm_mass_from_bodies(p: &[f64], z: &Vector2<f64>) -> Matrix2<f64> {
    let k = arm_get(p, "k_link", 0);
    let (l1, l2) = (arm_get(p, "l", 0), arm_get(p, "l", 1));
    let (m1, m2) = (arm_get(p, "m", 0), arm_get(p, "m", 1));
    let (a1, a2) = (arm_get(p, "a", 0), arm_get(p, "a", 1));
    let jc1 = Matrix2::from_columns(&[a1 * n(z[0]), Vector2::zeros()]);
    let jc2 = Matrix2::from_columns(&[l1 * n(z[0]) + a2 * n(z[0] + z[1]), a2 * n(z[0] + z[1])]);
    let (w1, w2) = (nalgebra::RowVector2::new(1.0, 0.0), nalgebra::RowVector2::new(1.0, 1.0));
    m1 * jc1.transpose() * jc1
        + k * m1 * l1 * l1 * w1.transpose() * w1
        + m2 * jc2.transpose() * jc2
        + k * m2 * l2 * l2 * w2.transpose() * w2
}

fn arm_states() -> Vec<(Vector2<f64>, Vector2<f64>)> {
    vec![
        (Vector2::new(0.0, 1.2), Vector2::new(0.4, -0.3)),
        (Vector2::new(0.6, 0.8), Vector2::new(-1.0, 2.0)),
        (Vector2::new(-1.0, 0.0), Vector2::new(0.5, 0.5)),
        (Vector2::new(2.0, PI), Vector2::new(0.0, 1.0)),
        (Vector2::new(0.3, -2.5), Vector2::new(1.5, 0.2)),
    ]
}

#[test]
fn arm_mass_matrix_is_symmetric_positive_definite() {
    let p = arm();
    for (z, zd) in arm_states() {
        let r = Arm2r::new().reduced(&p, &z, &zd).expect("the arm has no constraints");
        assert_close(&r.m, &r.m.transpose(), 0.0, "M symmetric");
        assert!(cholesky(&r.m).is_some(), "M not positive definite at {z}: {}", r.m);
        assert!(r.m.symmetric_eigen().eigenvalues.min() > 0.0);
        assert_close(&r.m, &arm_mass_from_bodies(&p, &z), 1e-14, "M from the bodies");
        assert_eq!(r.e, Matrix2::identity(), "E~ = I");
    }
}

#[test]
fn arm_coriolis_is_christoffel_and_mass_rate_minus_twice_coriolis_is_skew() {
    let p = arm();
    for (z, zd) in arm_states() {
        let at = |z: &Vector2<f64>| Arm2r::new().reduced(&p, z, &zd).expect("no constraints").m;
        let c = Arm2r::new().reduced(&p, &z, &zd).expect("no constraints").c;
        assert_close(&c, &christoffel(at, &z, &zd), FD_TOL, "C Christoffel");
        let m_dot = (at(&(z + zd * H)) - at(&(z - zd * H))) / (2.0 * H);
        let n = m_dot - 2.0 * c;
        assert_close(&(n + n.transpose()), &Matrix2::zeros(), FD_TOL, &format!("(Mdot - 2C) sym at {z}"));
    }
}

#[test]
fn arm_kinetic_energy_is_conserved_without_input() {
    let p = arm();
    let reduced = |z: &Vector2<f64>, zd: &Vector2<f64>| {
        let r = Arm2r::new().reduced(&p, z, zd).expect("no constraints");
        (r.m, r.c)
    };
    assert_energy_conserved("arm2r", reduced, Vector2::new(0.0, 1.2), Vector2::new(1.0, -2.0), 2.0);
}

#[test]
fn arm_pose_is_the_tool_tip() {
    let (arm, p) = (Arm2r::new(), arm());
    let tip = arm.target(&p, &Vector2::new(0.0, 0.0));
    assert!((tip.x - 1.0).abs() < 1e-15 && tip.y.abs() < 1e-15 && tip.phi == 0.0);
    let tip = arm.target(&p, &Vector2::new(PI / 2.0, -PI / 2.0));
    assert!((tip.x - 0.5).abs() < 1e-15 && (tip.y - 0.5).abs() < 1e-15 && tip.phi == 0.0);
    // The metrics at the folded pose, against the stretched one.
    // The metrics at the folded pose, against the stretched one (the final
    // pose), the arm folded the other way (the reference) and itself (the nominal sample).
    let stretched = arm.target(&p, &Vector2::new(0.0, 0.0));
    let other_fold = arm.target(&p, &Vector2::new(0.0, PI / 2.0));
    let folded = arm.target(&p, &Vector2::new(PI / 2.0, -PI / 2.0));
    let targets = Targets { end: &stretched, reference: &other_fold, nominal: &folded };
    let mut m = [f64::NAN; 10];
    arm.metrics(&p, &targets, &Vector2::new(PI / 2.0, -PI / 2.0), &mut m);
    assert_eq!(
        arm.metric_names(),
        ["e_x", "e_phi", "x_e", "y_e", "phi_e", "delta", "track_x", "track_phi", "dev_x", "dev_phi", "tau", "tau_max"]
    );
    // The other fold puts the tip at (0.5, 0.5) too, turned a quarter turn further.
    assert!(m[6].abs() < 1e-15 && m[7] == PI / 2.0, "track_x, track_phi = {}, {}", m[6], m[7]);
    assert_eq!((m[8], m[9]), (0.0, 0.0), "the state is its own nominal sample");
    assert!((m[0] - 0.5f64.sqrt()).abs() < 1e-15, "e_x = |(0.5, 0.5) - (1, 0)|: {}", m[0]);
    assert_eq!(m[1], 0.0);
    assert!((m[2] - 0.5).abs() < 1e-15 && (m[3] - 0.5).abs() < 1e-15);
    assert_eq!((m[4], m[5]), (0.0, 0.0), "phi and a delta the arm does not have");
}
