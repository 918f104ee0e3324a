//! The closed loop of docs/model.md section 4: the quintic reference, the PD law
//! on the nominal model, and the semi-implicit Euler step.

use nalgebra::{Matrix4, Vector2, Vector4};
use rmuq::control::{pd_torque, reference};
use rmuq::engine::integrator::semi_implicit_euler;
use rmuq::factor::{Lu, norm1};
use rmuq::mechanism::{Dynamics, Mechanism, Prrr3};
use rmuq::plan::Task;
use rmuq::{Limits, Study, validate};

fn task(text: &str) -> Task {
    validate(&Study::from_toml(text).expect("parses"), &Limits::default()).expect("valid").task
}

fn ends(task: &Task) -> (Vector4<f64>, Vector4<f64>) {
    (Vector4::from_column_slice(&task.z0), Vector4::from_column_slice(&task.z_end))
}

#[test]
fn quintic_goes_rest_to_rest_in_the_duration_and_holds() {
    let task = task("");
    let (z0, z_end) = ends(&task);
    let (z, zd) = reference(&task, &z0, &z_end, 0.0);
    assert_eq!((z, zd), (z0, Vector4::zeros()));
    let (z, zd) = reference(&task, &z0, &z_end, 3.0);
    assert_eq!((z, zd), (z_end, Vector4::zeros()));
    for t in [3.5, 6.0, 100.0] {
        assert_eq!(reference(&task, &z0, &z_end, t), (z_end, Vector4::zeros()), "held at t = {t}");
    }
    // Just before T the quintic has (nearly) arrived, with (nearly) zero rate.
    let (z, zd) = reference(&task, &z0, &z_end, 3.0 - 1e-6);
    assert!((z - z_end).abs().max() < 1e-15 && zd.abs().max() < 1e-10);
}

#[test]
fn quintic_follows_its_polynomial() {
    let task = task("");
    let (z0, z_end) = ends(&task);
    // 10 s³ - 15 s⁴ + 6 s⁵ at s = 1/4, 1/2, 3/4 (exact in binary).
    for (t, shape) in [(0.75, 0.103515625), (1.5, 0.5), (2.25, 0.896484375)] {
        let (z, _) = reference(&task, &z0, &z_end, t);
        let want = z0 + (z_end - z0) * shape;
        assert!((z - want).abs().max() < 1e-16, "t = {t}: {z} vs {want}");
    }
    // Peak rate at s = 1/2: 30/16 (z_end - z0) / T.
    let (_, zd) = reference(&task, &z0, &z_end, 1.5);
    assert!((zd - (z_end - z0) * (1.875 / 3.0)).abs().max() < 1e-16);
    // The rate is the derivative of the position.
    let h = 1e-6;
    for t in [0.1, 0.9, 1.7, 2.6] {
        let (plus, _) = reference(&task, &z0, &z_end, t + h);
        let (minus, _) = reference(&task, &z0, &z_end, t - h);
        let (_, zd) = reference(&task, &z0, &z_end, t);
        assert!(((plus - minus) / (2.0 * h) - zd).abs().max() < 1e-9, "t = {t}");
    }
}

#[test]
fn quintic_duration_is_a_setting() {
    let task = task("[task]\nduration = 1.0");
    let (z0, z_end) = ends(&task);
    let (z, _) = reference(&task, &z0, &z_end, 0.5);
    assert!((z - (z0 + z_end) * 0.5).abs().max() < 1e-16);
    assert_eq!(reference(&task, &z0, &z_end, 1.0).0, z_end);
}

#[test]
fn step_reference_is_the_target_from_the_start() {
    let task = task("[task]\ntrajectory = \"step\"");
    let (z0, z_end) = ends(&task);
    for t in [0.0, 0.5, 6.0] {
        assert_eq!(reference(&task, &z0, &z_end, t), (z_end, Vector4::zeros()));
    }
}

#[test]
fn pd_law_inverts_the_nominal_input_matrix() {
    let p = Prrr3::new().params(&Prrr3::new().nominal_values());
    let (z, zd) = (Vector4::new(0.3, 0.3, 0.0, 0.05), Vector4::new(0.1, -0.2, 0.3, 0.05));
    let e = Prrr3::new().reduced(&p, &z, &zd).expect("closes").e;
    let (kp, kd) = (Vector4::new(15.0, 16.0, 17.0, 18.0), Vector4::new(5.0, 4.0, 3.0, 2.0));
    let (err, err_rate) = (Vector4::new(0.1, 0.1, -0.02, 0.0), Vector4::new(-0.01, 0.03, 0.0, 0.2));
    let (tau, cond) = pd_torque(&Lu::new(&e), &e, &kp, &kd, &err, &err_rate).expect("E~ is regular");
    let demand = kd.component_mul(&err_rate) + kp.component_mul(&err);
    assert!((e * tau - demand).abs().max() < 1e-13, "E~ tau = Kd edot + Kp e: {}", e * tau - demand);
    let inverse = e.try_inverse().expect("regular");
    assert!((cond - norm1(&e) * norm1(&inverse)).abs() < 1e-10 * cond, "1-norm condition number {cond}");
    assert!(cond >= 1.0);
    // A singular nominal E~ has no PD torque.
    let singular = Matrix4::from_diagonal(&Vector4::new(1.0, 1.0, 0.0, 1.0));
    assert!(pd_torque(&Lu::new(&singular), &singular, &kp, &kd, &err, &err_rate).is_none());
}

#[test]
fn semi_implicit_euler_updates_the_rate_first() {
    let (mut z, mut zd) = ([1.0, 2.0], [0.5, -0.5]);
    semi_implicit_euler(&mut z, &mut zd, &[10.0, 20.0], 0.1);
    // zd = zd + dt zdd = (1.5, 1.5); z = z + dt zd(new) = (1.15, 2.15).
    assert_eq!(zd, [1.5, 1.5]);
    let z = Vector2::from(z);
    assert!((z - Vector2::new(1.15, 2.15)).abs().max() < 1e-15, "{z}");
}
