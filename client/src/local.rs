//! Running a study in this process, on a pool of its own.
//!
//! This is the engine call the server makes too, so `run --local` is the
//! reference a server run is compared against byte for byte.

use std::sync::atomic::{AtomicBool, Ordering};

use rmuq::{Plan, RunError, RunOptions, RunSummary, Window};

use crate::error::{Error, Result};

/// Runs `plan` on `threads` workers (0: one per core), handing every window
/// to `on_window`. The first error from `on_window` stops the run and is returned.
///
/// `on_window` runs on a thread of its own, fed through a short queue: the
/// engine goes on with the next window while the last one is written, instead
/// of leaving its workers idle for every file write.
pub fn run(
    plan: &Plan,
    threads: usize,
    trace: usize,
    on_window: &mut (dyn FnMut(&Window) -> Result<()> + Send),
) -> Result<RunSummary> {
    let pool = rmuq::thread_pool(threads);
    let stop = AtomicBool::new(false);
    let (outcome, written) = std::thread::scope(|scope| {
        let (windows, queue) = std::sync::mpsc::sync_channel::<Window>(QUEUED_WINDOWS);
        let stop = &stop;
        let writer = scope.spawn(move || {
            for w in queue {
                if let Err(e) = on_window(&w) {
                    stop.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            }
            Ok(())
        });
        // A send fails only once the writer has failed; its error is reported below.
        let outcome = rmuq::run(plan, &pool, stop, &RunOptions { trace, ..RunOptions::default() }, &mut |w: Window| {
            let _ = windows.send(w);
        });
        drop(windows);
        (outcome, writer.join().expect("the window writer does not panic"))
    });
    written?;
    outcome.map_err(run_error)
}

/// The command line's error for a run that stopped: a cancel, or the
/// engine's failure with its cause (`the engine failed: ...`).
pub fn run_error(e: RunError) -> Error {
    match e {
        RunError::Cancelled(step) => Error::Cancelled(format!("the run stopped before step {step}")),
        failed @ RunError::Failed(_) => Error::Failure(failed.to_string()),
    }
}

/// Windows computed but not yet written: enough to ride out a slow write,
/// few enough that memory stays a few windows' worth.
const QUEUED_WINDOWS: usize = 4;
