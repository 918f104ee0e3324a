//! MODEL.md sections 2 and 3: the test vector and the invariants.

use nalgebra::{Matrix4, SMatrix, Vector4};
use rmuq::mechanism::{Mechanism, Prrr3};

fn nominal() -> [f64; 38] {
    Prrr3::params(&Prrr3::nominal_values())
}

fn test_state() -> (Vector4<f64>, Vector4<f64>) {
    (Vector4::new(0.3, 0.3, 0.0, 0.05), Vector4::new(0.1, -0.2, 0.3, 0.05))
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
    let r = Prrr3::reduced(&nominal(), &z, &zd).expect("the test pose closes");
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
