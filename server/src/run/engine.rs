//! The engine bridge: the core's synchronous engine on a thread of its own,
//! its windows and result sent back to the async side over a channel.
//!
//! The engine is CPU-bound, so it never runs on the tokio runtime: each run
//! (a whole study, or one part of a split study) gets a named thread, which
//! hands the heavy work to the server's rayon pool. The channel is small and
//! bounded, so the engine may wait for the database (a window is stored
//! before anyone sees it) but never for a watcher; once nobody receives, the
//! thread cancels itself rather than compute on.

use std::panic::AssertUnwindSafe;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use rmuq::engine::{self, Part, PartWindow, Update, Wants};
use rmuq::stats::SigmaStep;
use rmuq::{Plan, RunError, RunOptions, RunSummary, Window};
use rmuq_proto::error::{self, reason};
use tokio::sync::mpsc;
use tonic::Code;
use tracing::warn;

use crate::record::now;
use crate::store::{Nanos, StudyId};

/// What the engine thread (or the merge of a split study) sends back.
pub(crate) enum FromEngine {
    /// A window, and when the engine finished it.
    Window(Window, Nanos),
    /// A study run until precise: a window of its pilot (a preview, never stored).
    Pilot(Window),
    /// A study run until precise: what a check point found (never stored).
    Check(Vec<(rmuq::Series, rmuq::precision::SeriesPrecision)>),
    /// A study run until precise: its samples' influence on the objective,
    /// kept in its summary.
    Influence(Vec<(rmuq::Series, rmuq::precision::Influence)>),
    Done(Box<Result<Result<RunSummary, RunError>, String>>),
}

/// What a part's engine thread sends back.
pub(crate) enum FromPart {
    Window(PartWindow),
    Done(Result<Result<(), engine::PartError>, String>),
}

/// A study's failure inside the engine, with its cause: `the engine
/// failed: ...`, the words of every front end.
pub(crate) fn engine_failed(failed: &RunError) -> tonic::Status {
    error::status(Code::Internal, reason::ENGINE_FAILED, failed.to_string())
}

/// The refusal of a stored spec that is not an `rmuq.v1.Study`.
pub fn undecodable(e: &prost::DecodeError) -> tonic::Status {
    let message = format!("the stored study does not decode ({e}): the database is damaged or from another program");
    error::status(Code::Internal, reason::ENGINE_FAILED, message)
}

pub(crate) type Body = Box<dyn FnOnce() + Send + 'static>;

/// Starts a named thread; a parameter of [`start`] so that a test can make
/// it fail as the operating system may (no memory, a thread limit).
pub(crate) fn spawn_thread(name: String, body: Body) -> std::io::Result<()> {
    std::thread::Builder::new().name(name).spawn(body).map(drop)
}

/// Runs the engine on `plan` of study `id` on its own thread; its windows
/// and result come back on the channel.
pub(crate) fn start(
    id: StudyId,
    plan: Plan,
    pool: Arc<rayon::ThreadPool>,
    cancel: Arc<AtomicBool>,
    spawn: impl FnOnce(String, Body) -> std::io::Result<()>,
) -> std::io::Result<mpsc::Receiver<FromEngine>> {
    let (tx, rx) = mpsc::channel(2);
    let span = tracing::Span::current();
    let body = move || {
        let _span = span.enter();
        // The engine returns its own panics as `RunError::Failed`; one
        // outside it must still end the thread with a result, never silence.
        let result =
            std::panic::catch_unwind(AssertUnwindSafe(|| {
                let send = |message: FromEngine| {
                    if tx.blocking_send(message).is_err() {
                        // Nobody is recording: computing on is wasted work.
                        cancel.store(true, Ordering::Relaxed);
                    }
                };
                if plan.precision.is_none() {
                    return rmuq::run(&plan, &pool, &cancel, &RunOptions::default(), &mut |w| {
                        send(FromEngine::Window(w, now()))
                    });
                }
                // A run until precise stores its final windows only; its
                // pilot and checks are shown live, its influence kept in its summary.
                let wants = Wants { pilot: true, influence: true };
                rmuq::engine::run_precise(&plan, &pool, &cancel, &RunOptions::default(), wants, &mut |update| {
                    match update {
                        Update::Pilot(w) => send(FromEngine::Pilot(w)),
                        Update::Check(check) => send(FromEngine::Check(check)),
                        Update::Influence(influence) => send(FromEngine::Influence(influence)),
                        Update::Intervals(_) => {}
                        Update::Final(w) => send(FromEngine::Window(w, now())),
                    }
                })
            }));
        let _ = tx.blocking_send(FromEngine::Done(Box::new(result.map_err(|p| rmuq::engine::panic_message(&*p)))));
    };
    spawn(format!("rmuq-study-{id}"), Box::new(body))?;
    Ok(rx)
}

/// Runs `part` of `plan` on a thread of its own; its windows and result come back on the channel.
pub(crate) fn start_part(
    plan: Plan,
    part: Part,
    sigmas: Vec<SigmaStep>,
    pool: Arc<rayon::ThreadPool>,
    cancel: Arc<AtomicBool>,
) -> mpsc::Receiver<FromPart> {
    let (tx, rx) = mpsc::channel(2);
    let span = tracing::Span::current();
    let body = move || {
        let _span = span.enter();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            engine::run_part(
                &plan,
                &part,
                &sigmas,
                &pool,
                &cancel,
                &RunOptions { trace: 0, ..Default::default() },
                &mut |w| {
                    if tx.blocking_send(FromPart::Window(w)).is_err() {
                        cancel.store(true, Ordering::Relaxed);
                    }
                },
            )
        }));
        let _ = tx.blocking_send(FromPart::Done(result.map_err(|p| engine::panic_message(&*p))));
    };
    if let Err(e) = std::thread::Builder::new().name("rmuq-part".into()).spawn(body) {
        warn!(error = %e, "cannot start a part's engine thread");
    }
    rx
}
