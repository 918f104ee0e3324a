//! Timing shared by the benchmarks: wall time of one engine run, medians
//! after a warm-up, and the machine's load (wall figures mean little on a
//! machine that other work keeps busy, so every report says how busy it was).

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use rmuq::{Plan, RunOptions};

/// Wall seconds of one run on a pool of `threads` (the pool's start is not timed).
pub fn wall(plan: &Plan, threads: usize) -> f64 {
    let pool = rmuq::thread_pool(threads);
    let started = Instant::now();
    rmuq::run(plan, &pool, &AtomicBool::new(false), &RunOptions::default(), &mut |_| {}).expect("benchmark runs");
    started.elapsed().as_secs_f64()
}

pub fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Median wall seconds over `runs` runs (after one warm-up).
pub fn median_wall(plan: &Plan, threads: usize, runs: usize) -> f64 {
    wall(plan, threads);
    median((0..runs).map(|_| wall(plan, threads)).collect())
}

/// The 1, 5 and 15 minute load averages.
pub fn load() -> String {
    let text = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    text.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
}
