//! The wide (AVX2) and the scalar builds of the batched code give the same
//! bytes: each study here runs both ways, through `RunOptions::simd`, and
//! every window, trace and summary number must agree bit for bit.

use std::sync::atomic::AtomicBool;

use rmuq::report::{write_schedule, write_stats, write_traces};
use rmuq::{Limits, Plan, RunOptions, Simd, Study, Window};

fn plan(text: &str) -> Plan {
    rmuq::validate(&Study::from_toml(text).expect("parses"), &Limits::default()).expect("valid")
}

/// `stats.csv`, `schedule.csv` and `paths.csv` bytes of a run with `simd`.
fn files(plan: &Plan, simd: Simd) -> (Vec<u8>, Vec<u8>, Vec<u8>, Vec<Window>) {
    let pool = rmuq::thread_pool(2);
    let mut windows = Vec::new();
    let options = RunOptions { trace: 3, simd, fault: None };
    rmuq::run(plan, &pool, &AtomicBool::new(false), &options, &mut |w| windows.push(w)).expect("not cancelled");
    let (mut stats, mut schedule, mut paths) = (Vec::new(), Vec::new(), Vec::new());
    for w in &windows {
        write_stats(&mut stats, &plan.metrics, w).expect("writes to a Vec");
        write_schedule(&mut schedule, w).expect("writes to a Vec");
        write_traces(&mut paths, plan.metrics.len(), &w.traces).expect("writes to a Vec");
    }
    (stats, schedule, paths, windows)
}

fn assert_same_both_ways(text: &str) {
    #[cfg(target_arch = "x86_64")]
    assert!(Simd::Auto.wide(), "this CPU has no AVX2, so there is no wide build to compare the scalar one with");
    assert!(!Simd::Scalar.wide());
    let plan = plan(text);
    let wide = files(&plan, Simd::Auto);
    let scalar = files(&plan, Simd::Scalar);
    assert!(wide.0.len() > 1000, "the study reports something");
    assert!(wide.0 == scalar.0, "stats.csv differs between the wide and the scalar build");
    assert!(wide.1 == scalar.1, "schedule.csv differs between the wide and the scalar build");
    assert!(wide.2 == scalar.2, "paths.csv differs between the wide and the scalar build");
    assert_eq!(wide.3, scalar.3);
}

#[test]
fn the_paper_robot_gives_the_same_bytes_wide_and_scalar() {
    // Every hot path: drawn robots (each step and once per sample), calibration, germs, the closed loop.
    assert_same_both_ways(
        "samples = 10\nseed = 5\n[task]\nt_end = 0.3\n[uncertainty]\nmodel = \"compare\"\n\
         [uncertainty.calibration]\nsamples = 12\n",
    );
    assert_same_both_ways(
        "samples = 9\nseed = 6\n[task]\nt_end = 0.2\n[uncertainty]\nmodel = \"parametric\"\n\
         [uncertainty.parametric]\nresample = \"once_per_sample\"\n",
    );
}

#[test]
fn the_arm_gives_the_same_bytes_wide_and_scalar() {
    assert_same_both_ways(
        "samples = 7\nseed = 2\n[mechanism]\nkind = \"arm2r\"\n[task]\nt_end = 0.3\n[uncertainty]\n\
         model = \"compare\"\n[uncertainty.calibration]\nsamples = 8\n",
    );
}

#[test]
fn a_urdf_robot_gives_the_same_bytes_wide_and_scalar() {
    // Gravity, the gravity germ and its calibration, and both laws that
    // need the nominal model beside a drawn plant.
    let urdf = include_str!("../../examples/robots/panda.urdf");
    for controller in ["pd_gravity", "computed_torque"] {
        assert_same_both_ways(&format!(
            "samples = 7\nseed = 2\n[mechanism]\nkind = \"urdf\"\nurdf_text = '''{urdf}'''\n[task]\nt_end = 0.1\n\
             q0 = [0, -0.3, 0, -2.2, 0, 2.0, 0.8]\nq_end = [0.6, 0.2, -0.4, -1.6, 0.3, 1.9, 0.4]\n\
             controller = \"{controller}\"\nkp = [50, 50, 30, 15, 3, 3, 1]\nkd = [6, 6, 3, 1.5, 0.3, 0.3, 0.1]\n[uncertainty]\nmodel = \"compare\"\n\
             [uncertainty.calibration]\nsamples = 8\n",
        ));
    }
}
