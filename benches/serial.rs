//! The serial-robot dynamics benchmark: `cargo bench -p rmuq --bench serial`.
//!
//! Prints the time of one evaluation of M(q), C(q, q̇) and g(q) together
//! (`SerialRobot::dynamics`) for the two-link arm and the 7-joint Panda in
//! examples/robots/: the median over several runs of a loop over distinct
//! states, so that nothing is hoisted out of the loop.

use std::hint::black_box;
use std::time::Instant;

use nalgebra::{SVector, Vector3};
use rmuq::serial::{Chain, SerialRobot};

const RUNS: usize = 9;
const CALLS: usize = 200_000;

fn robot<const N: usize>(text: &str) -> SerialRobot<N> {
    let chain = Chain::from_urdf(text, None, None).expect("example robot is valid");
    SerialRobot::new(&chain, Vector3::new(0.0, 0.0, -9.81)).expect("joint count")
}

/// Median nanoseconds per `dynamics` call.
fn time<const N: usize>(robot: &SerialRobot<N>) -> f64 {
    let states: Vec<(SVector<f64, N>, SVector<f64, N>)> = (0..64)
        .map(|k| {
            let x = k as f64 * 0.01;
            (SVector::from_fn(|i, _| 0.3 + x + 0.1 * i as f64), SVector::from_fn(|i, _| 0.5 - x * i as f64))
        })
        .collect();
    let mut runs: Vec<f64> = (0..RUNS)
        .map(|_| {
            let started = Instant::now();
            for k in 0..CALLS {
                let (q, qd) = &states[k % states.len()];
                black_box(robot.dynamics(black_box(q), black_box(qd)));
            }
            started.elapsed().as_secs_f64() * 1e9 / CALLS as f64
        })
        .collect();
    runs.sort_by(f64::total_cmp);
    runs[RUNS / 2]
}

fn main() {
    let arm = robot::<2>(include_str!("../examples/robots/planar2r.urdf"));
    let panda = robot::<7>(include_str!("../examples/robots/panda.urdf"));
    println!("| robot | joints | ns per (M, C, g) |");
    println!("|---|---|---|");
    println!("| planar2r | 2 | {:.0} |", time(&arm));
    println!("| panda | 7 | {:.0} |", time(&panda));
}
