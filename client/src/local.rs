//! Running a study in this process, on a pool of its own.
//!
//! This is the engine call the server makes too, so `run --local` is the
//! reference a server run is compared against byte for byte.

use std::sync::atomic::{AtomicBool, Ordering};

use rmuq::engine::{Update, Wants};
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
    run_updates(plan, threads, trace, &mut |update| match update {
        Update::Final(w) => on_window(&w),
        Update::Pilot(_) | Update::Check(_) | Update::Intervals(_) | Update::Influence(_) => Ok(()),
    })
}

/// [`run`] with everything a study run until precise tells as it goes:
/// its pilot's windows, its checks and its final windows (a study of a
/// fixed sample count sends its windows as final ones).
pub fn run_updates(
    plan: &Plan,
    threads: usize,
    trace: usize,
    on_update: &mut (dyn FnMut(Update) -> Result<()> + Send),
) -> Result<RunSummary> {
    let pool = rmuq::thread_pool(threads);
    let stop = AtomicBool::new(false);
    let (outcome, written) = std::thread::scope(|scope| {
        let (updates, queue) = std::sync::mpsc::sync_channel::<Update>(QUEUED_WINDOWS);
        let stop = &stop;
        let writer = scope.spawn(move || {
            for u in queue {
                if let Err(e) = on_update(u) {
                    stop.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            }
            Ok(())
        });
        // A send fails only once the writer has failed; its error is reported below.
        let options = RunOptions { trace, ..RunOptions::default() };
        let outcome = if plan.precision.is_some() {
            rmuq::engine::run_precise(plan, &pool, stop, &options, Wants { pilot: true, influence: false }, &mut |u| {
                let _ = updates.send(u);
            })
        } else {
            rmuq::run(plan, &pool, stop, &options, &mut |w: Window| {
                let _ = updates.send(Update::Final(w));
            })
        };
        drop(updates);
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
