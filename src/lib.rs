//! rmuq: Monte Carlo uncertainty studies of robot dynamics, with random
//! system matrices (Sovizi, Alamdari, Das and Krovi) beside the classic
//! random physical parameters.
//!
//! This crate is the numeric core: no network, no files, no global thread
//! pool. A study goes through four stages, each in its own module:
//!
//! 1. [`study`]: the study file as written (TOML, or the server's protobuf);
//!    [`parse`] reads its text with every bad key named at once.
//! 2. [`validate`]: the single place where study rules live; it yields a
//!    [`Plan`] with every default filled in, or every refusal at once. It
//!    stands above the engine, whose nominal closed loop it runs where an
//!    integrator needs its stability judged.
//! 3. [`plan`]: the resolved study, all the engine reads; it imports
//!    neither the checker nor the engine.
//! 4. [`engine`]: the lockstep Monte Carlo run on a rayon pool the caller
//!    owns, handing out [`Window`]s of per-step statistics.
//!
//! The imports run one way: the plan takes from the study, the engine from
//! the plan, and the checker from all three, so nothing below it reaches
//! back up to the rules.
//!
//! The science is in [`mechanism`] (equations of motion), [`serial`]
//! (serial robots read from URDF), [`control`] (reference and PD law; the
//! integrators are [`engine::integrator`]), [`wishart`] and [`factor`] (the
//! random-matrix model), [`stats`] and [`statistic`] (what is reported) and
//! [`precision`] (the precision target of a run until precise). [`summary`]
//! and [`report`] turn windows into `summary.json` and the output files.
//! [`design`] runs batches of design points (one base study, a few fields
//! changed per design) with common random numbers, for optimisation loops.

// Range checks are written `!(x > 0.0)` on purpose: NaN must fail them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod control;
pub mod design;
pub mod engine;
pub mod exact;
pub mod factor;
pub mod lanes;
pub mod mechanism;
pub mod normal;
pub mod parse;
pub mod plan;
pub mod precision;
pub mod report;
pub mod rng;
pub mod sensitivity;
pub mod serial;
pub mod statistic;
pub mod stats;
pub mod study;
pub mod summary;
pub mod validate;
pub mod wishart;

pub use design::{Design, Evaluation, evaluate};
pub use engine::{RunError, RunOptions, run};
pub use lanes::Simd;
pub use mechanism::{AnyMechanism, Mechanism};
pub use plan::Plan;
pub use statistic::Statistic;
pub use stats::{Series, Window};
pub use study::Study;
pub use summary::RunSummary;
pub use validate::{FieldError, InvalidStudy, Limits, validate};

/// Runs `plan` to the end on `pool` and keeps every window: the one call for
/// a caller that wants all the numbers at once (memory then grows with the
/// steps, which streaming through [`run`] avoids).
pub fn run_to_end(plan: &Plan, pool: &rayon::ThreadPool) -> Result<(Vec<Window>, RunSummary), RunError> {
    let mut windows = Vec::new();
    let never = std::sync::atomic::AtomicBool::new(false);
    let summary = run(plan, pool, &never, &RunOptions::default(), &mut |w| windows.push(w))?;
    Ok((windows, summary))
}

/// A rayon pool with `threads` workers (0: one per core), for callers that
/// do not already own one.
pub fn thread_pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("rmuq-worker-{i}"))
        .build()
        .expect("the thread pool starts")
}
