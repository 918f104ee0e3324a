//! docs/model.md section 1: the working mode s = (+1, +1, -1) is the
//! best-conditioned of the eight along the paper's task, with a largest
//! cond(E~) of about 27.

use nalgebra::Vector4;
use rmuq::mechanism::{Dynamics, Mechanism, Prrr3};

/// The largest 2-norm condition number of E~ along the task's quintic path
/// (E~ depends on the pose only), or `None` if a limb cannot close somewhere.
fn worst_condition(elbow: [f64; 3]) -> Option<f64> {
    let mut values = Prrr3::new().nominal_values();
    let offset: usize = Prrr3::new().table().iter().take_while(|d| d.name != "elbow").map(|d| d.len()).sum();
    values[offset..offset + 3].copy_from_slice(&elbow);
    let p = Prrr3::new().params(&values);
    let (z0, z_end) = (Vector4::from_vec(Prrr3::new().default_z0()), Vector4::from_vec(Prrr3::new().default_z_end()));
    let mut worst: f64 = 0.0;
    for k in 0..=600 {
        let s = k as f64 / 600.0;
        let z = z0 + (z_end - z0) * (s * s * s * (10.0 - 15.0 * s + 6.0 * s * s));
        let e = Prrr3::new().input_matrix(&p, &z)?;
        let sv = e.singular_values();
        worst = worst.max(sv.max() / sv.min());
    }
    Some(worst)
}

#[test]
fn the_default_working_mode_is_the_best_conditioned_with_cond_about_27() {
    let default = worst_condition([1.0, 1.0, -1.0]).expect("the default mode closes along the task");
    assert!((default - 27.0).abs() < 1.0, "max cond(E~) = {default}, the model says about 27");
    for mode in 0..8 {
        let elbow = [0, 1, 2].map(|i| if mode >> i & 1 == 1 { -1.0 } else { 1.0 });
        if let Some(worst) = worst_condition(elbow) {
            assert!(worst >= default - 1e-9, "mode {elbow:?} has max cond {worst} < {default}");
        }
    }
}
