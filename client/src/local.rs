//! Running a study in this process, on a pool of its own.
//!
//! This is the engine call the server makes too, so `run --local` is the
//! reference a server run is compared against byte for byte.

use std::sync::atomic::{AtomicBool, Ordering};

use rmuq::{Plan, RunError, RunOptions, RunSummary, Window};

use crate::error::{Error, Result};

/// Runs `plan` on `threads` workers (0: one per core), handing every window
/// to `on_window`. The first error from `on_window` stops the run and is returned.
pub fn run(
    plan: &Plan,
    threads: usize,
    trace: usize,
    on_window: &mut dyn FnMut(&Window) -> Result<()>,
) -> Result<RunSummary> {
    let pool = rmuq::thread_pool(threads);
    let stop = AtomicBool::new(false);
    let mut failed = None;
    let outcome = rmuq::run(plan, &pool, &stop, &RunOptions { trace }, &mut |w: Window| {
        if failed.is_none()
            && let Err(e) = on_window(&w)
        {
            failed = Some(e);
            stop.store(true, Ordering::Relaxed);
        }
    });
    if let Some(e) = failed {
        return Err(e);
    }
    outcome.map_err(|RunError::Cancelled(step)| Error::Cancelled(format!("the run stopped before step {step}")))
}
