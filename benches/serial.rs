//! The serial-robot benchmark: `cargo bench -p rmuq --bench serial [-- quick]`.
//!
//! Prints markdown tables for BENCHMARKS.md: the time of one evaluation of
//! M(q), C(q, q̇) and g(q) together (`SerialRobot::dynamics`) for the
//! two-link arm and the 7-joint Panda of examples/robots/; the random-matrix
//! series' sample-steps per second per core for both (on 1 and 2 threads,
//! with the parallel efficiency at 10³ samples); and the wall time of the
//! Panda's compare study of 500 samples × 1,201 steps on 2 threads; and the
//! time of the germ draws alone in one Panda random-matrix sample-step. Every
//! figure is the median of several runs; `quick` shrinks every size so that
//! CI can run it as a smoke test, `series` runs the random-matrix series'
//! tables alone (what a profile of the hot loop wants), and `chains` the
//! random-matrix rate of chains of 7, 9 and 12 joints alone.

use std::hint::black_box;
use std::time::Instant;

use nalgebra::{SVector, Vector3};
use rmuq::Simd;
use rmuq::lanes::LANES;
use rmuq::rng;
use rmuq::serial::{Chain, SerialRobot};
use rmuq::study::Sigma;
use rmuq::wishart::{Ensemble, Germ, GermFactor, GravityGerm};
use rmuq::{Plan, Study};

mod timing;
use timing::{median, median_wall, wall};

const PLANAR2R_URDF: &str = include_str!("../examples/robots/planar2r.urdf");
const PANDA_URDF: &str = include_str!("../examples/robots/panda.urdf");
const PLANAR2R: &str = include_str!("../examples/planar2r.toml");
const PANDA: &str = include_str!("../examples/panda.toml");
/// A humanoid (written for rmuq's tests): its left arm from the torso is a
/// 9-joint chain, from the pelvis a 12-joint one.
const HUMANOID_URDF: &str = include_str!("../tests/it/robots/humanoid_arm12.urdf");

/// How much of everything to run.
struct Sizes {
    runs: usize,
    calls: usize,
    samples: u64,
    compare_samples: u64,
}

fn robot<const N: usize>(text: &str) -> SerialRobot<N> {
    let chain = Chain::from_urdf(text, None, None).expect("example robot is valid");
    SerialRobot::new(&chain, Vector3::new(0.0, 0.0, -9.81)).expect("joint count")
}

/// Median nanoseconds per `dynamics` call.
fn dynamics_ns<const N: usize>(robot: &SerialRobot<N>, sizes: &Sizes) -> f64 {
    let states: Vec<(SVector<f64, N>, SVector<f64, N>)> = (0..64)
        .map(|k| {
            let x = k as f64 * 0.01;
            (SVector::from_fn(|i, _| 0.3 + x + 0.1 * i as f64), SVector::from_fn(|i, _| 0.5 - x * i as f64))
        })
        .collect();
    let runs = (0..sizes.runs)
        .map(|_| {
            let started = Instant::now();
            for k in 0..sizes.calls {
                let (q, qd) = &states[k % states.len()];
                black_box(robot.dynamics(black_box(q), black_box(qd)));
            }
            started.elapsed().as_secs_f64() * 1e9 / sizes.calls as f64
        })
        .collect();
    median(runs)
}

/// Median nanoseconds per sample of the germs one random-matrix step of the
/// Panda draws (Wishart germs of M, C and E, 7 × 7, and the gravity germ's
/// diagonal), drawn four samples at a time as the engine draws them: the
/// part of a random-matrix sample-step that no change of the robot's code
/// can remove.
fn germ_draws_ns(sizes: &Sizes) -> f64 {
    let key = rng::key(7, rng::Purpose::RandomMatrix);
    let germs = [0.1, 0.2, 0.05].map(|sigma| Germ::<7>::new(Ensemble::Optimal, sigma));
    let gravity = GravityGerm::new(0.05);
    let mut batch = GermFactor::<7>::unit_lanes();
    let runs = (0..sizes.runs)
        .map(|_| {
            let started = Instant::now();
            for k in 0..sizes.calls {
                let mut streams = rng::streams(&key, [0, 1, 2, 3], k as u64);
                Simd::Auto.run(
                    #[inline(always)]
                    || {
                        for germ in &germs {
                            germ.draw_lanes(&mut streams, &mut batch);
                            black_box(&batch);
                        }
                        black_box(gravity.draw_lanes::<7>(&mut streams));
                    },
                );
            }
            started.elapsed().as_secs_f64() * 1e9 / (sizes.calls * LANES) as f64
        })
        .collect();
    median(runs)
}

/// An example study with its robot's text inline (as the CLI sends it), of
/// `model` with `samples` samples; `constant` replaces the calibrated
/// dispersions by the constants a random-matrix rate is measured with.
fn example(toml: &str, urdf: &str, model: &str, samples: u64, constant: bool) -> Plan {
    example_with(toml, urdf, model, samples, constant, None)
}

/// [`example`] with the integrator `integrator` (`None`: the study's own).
fn example_with(toml: &str, urdf: &str, model: &str, samples: u64, constant: bool, integrator: Option<&str>) -> Plan {
    let mut study = Study::from_toml(toml).expect("example study parses");
    if let Some(integrator) = integrator {
        study.task.integrator = Some(integrator.to_string());
    }
    study.mechanism.urdf_text = Some(urdf.to_string());
    study.samples = Some(samples);
    study.uncertainty.model = Some(model.to_string());
    study.uncertainty.calibration.samples = Some(samples);
    if constant {
        let rm = &mut study.uncertainty.random_matrix;
        (rm.sigma_m, rm.sigma_c, rm.sigma_e, rm.sigma_g) = (
            Some(Sigma::Constant(0.1)),
            Some(Sigma::Constant(0.2)),
            Some(Sigma::Constant(0.05)),
            Some(Sigma::Constant(0.05)),
        );
    }
    rmuq::validate(&study, &Default::default()).expect("benchmark study is valid")
}

/// A study of the humanoid's left arm from `base` (its other limbs locked),
/// the task and gains of the arm's last nine joints after `waist` ones.
fn humanoid(base: &str, waist: usize) -> String {
    let list = |head: &[f64], arm: [f64; 9]| {
        let values: Vec<String> = head.iter().chain(&arm).map(|x| x.to_string()).collect();
        format!("[{}]", values.join(", "))
    };
    let waist_zeros = vec![0.0; waist];
    format!(
        "[mechanism]\nkind = \"urdf\"\nbase_link = \"{base}\"\ntip_link = \"left_palm\"\n\
         [task]\nq0 = {}\nq_end = {}\nkp = {}\nkd = {}\n",
        list(&waist_zeros, [0.0, 0.0, -0.2, 0.3, 0.0, -0.8, 0.0, 0.0, 0.0]),
        list(&vec![0.1; waist], [0.1, 0.1, -0.6, 0.5, 0.2, -1.2, 0.3, -0.2, 0.1]),
        list(&vec![80.0; waist], [60.0, 60.0, 40.0, 40.0, 20.0, 20.0, 5.0, 5.0, 5.0]),
        list(&vec![8.0; waist], [6.0, 6.0, 4.0, 4.0, 2.0, 2.0, 0.5, 0.5, 0.5]),
    )
}

/// The random-matrix rate of chains of 7, 9 and 12 joints on one thread,
/// with the default (implicit) integrator, runs alternated.
fn long_chains(sizes: &Sizes) {
    let chains = [
        ("panda", 7, PANDA.to_string(), PANDA_URDF),
        ("humanoid arm from the torso", 9, humanoid("torso", 0), HUMANOID_URDF),
        ("humanoid arm from the pelvis", 12, humanoid("pelvis", 3), HUMANOID_URDF),
    ];
    let plans = chains.each_ref().map(|(_, _, toml, urdf)| example(toml, urdf, "random_matrix", sizes.samples, true));
    for plan in &plans {
        wall(plan, 1); // warm-up
    }
    let mut walls = [Vec::new(), Vec::new(), Vec::new()];
    for _ in 0..sizes.runs {
        for (plan, walls) in plans.iter().zip(&mut walls) {
            walls.push(wall(plan, 1));
        }
    }
    println!(
        "| random_matrix series, 1 thread | joints | samples x steps | sample-steps/s | time per sample-step / the 7-joint one |"
    );
    println!("|---|---|---|---|---|");
    let per_step = |plan: &Plan, walls: &[f64]| median(walls.to_vec()) / (plan.samples * (plan.task.steps + 1)) as f64;
    let seven = per_step(&plans[0], &walls[0]);
    for ((name, joints, _, _), (plan, walls)) in chains.iter().zip(plans.iter().zip(&walls)) {
        let cost = per_step(plan, walls);
        println!(
            "| {name} | {joints} | {} x {} | {:.3e} | {:.2} |",
            plan.samples,
            plan.task.steps + 1,
            1.0 / cost,
            cost / seven
        );
    }
    println!();
}

/// The Panda's random-matrix series on one thread under each integrator,
/// their runs alternated so that a drift of the machine's speed reaches both.
fn integrators(sizes: &Sizes) {
    let names = ["semi_implicit_euler", "linear_implicit_euler"];
    let plans = names.map(|name| example_with(PANDA, PANDA_URDF, "random_matrix", sizes.samples, true, Some(name)));
    for plan in &plans {
        wall(plan, 1); // warm-up
    }
    let mut walls = [Vec::new(), Vec::new()];
    for _ in 0..sizes.runs {
        for (plan, walls) in plans.iter().zip(&mut walls) {
            walls.push(wall(plan, 1));
        }
    }
    let work = (plans[0].samples * (plans[0].task.steps + 1)) as f64;
    let [explicit, implicit] = walls.map(median);
    println!(
        "| panda random_matrix series, 1 thread | {} (sample-steps/s) | {} (sample-steps/s) | implicit / explicit time |",
        names[0], names[1]
    );
    println!("|---|---|---|---|");
    println!(
        "| {} x {} | {:.3e} | {:.3e} | {:.2} |\n",
        plans[0].samples,
        plans[0].task.steps + 1,
        work / explicit,
        work / implicit,
        implicit / explicit
    );
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let series_only = std::env::args().any(|a| a == "series");
    let chains_only = std::env::args().any(|a| a == "chains");
    let sizes = if quick {
        Sizes { runs: 1, calls: 1_000, samples: 10, compare_samples: 5 }
    } else {
        Sizes { runs: 5, calls: 200_000, samples: 1_000, compare_samples: 500 }
    };
    println!("load at the start: {}\n", timing::load());
    if chains_only {
        long_chains(&sizes);
        return;
    }

    if !series_only {
        println!("| robot | joints | ns per (M, C, g) |");
        println!("|---|---|---|");
        println!("| planar2r | 2 | {:.0} |", dynamics_ns(&robot::<2>(PLANAR2R_URDF), &sizes));
        println!("| panda | 7 | {:.0} |\n", dynamics_ns(&robot::<7>(PANDA_URDF), &sizes));
    }
    let germs = germ_draws_ns(&sizes);
    println!("| panda germs of one random-matrix sample-step | ns | the rate they alone allow (sample-steps/s) |");
    println!("|---|---|---|");
    println!("| M, C, E (7 x 7 Wishart) and g (diagonal) | {germs:.0} | {:.3e} |\n", 1e9 / germs);

    println!(
        "| random_matrix series | samples x steps | 1 thread (sample-steps/s) | 2 threads (sample-steps/s) | parallel efficiency |"
    );
    println!("|---|---|---|---|---|");
    for (name, toml, urdf) in [("planar2r", PLANAR2R, PLANAR2R_URDF), ("panda", PANDA, PANDA_URDF)] {
        let plan = example(toml, urdf, "random_matrix", sizes.samples, true);
        let work = (plan.samples * (plan.task.steps + 1)) as f64;
        let one = median_wall(&plan, 1, sizes.runs);
        let two = median_wall(&plan, 2, sizes.runs);
        let efficiency = one / (2.0 * two);
        println!(
            "| {name} | {} x {} | {:.3e} | {:.3e} | {:.0} % |",
            plan.samples,
            plan.task.steps + 1,
            work / one,
            work / two,
            efficiency * 100.0
        );
    }
    println!();
    integrators(&sizes);
    if series_only {
        return;
    }
    long_chains(&sizes);

    let plan = example(PANDA, PANDA_URDF, "compare", sizes.compare_samples, false);
    println!("| panda compare study | 1 thread (s) | 2 threads (s) |");
    println!("|---|---|---|");
    let one = median_wall(&plan, 1, sizes.runs.min(3));
    let two = median_wall(&plan, 2, sizes.runs.min(3));
    println!(
        "| samples {}, calibration {}, {} steps | {one:.3} | {two:.3} |",
        plan.samples,
        plan.calibration.samples,
        plan.task.steps + 1
    );
}
