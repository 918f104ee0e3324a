//! The runner: one study's run, from its start to how it ends ([`Ended`]).
//!
//! The engine runs on a thread of its own ([`super::engine`]), or, for a
//! study split over several servers, the merge of its parts stands in for
//! it ([`super::merge`]). Its windows come back to this task, which stores
//! each one and only then broadcasts it: the engine may wait for the
//! database (a window must be stored before anyone sees it), but never for
//! a watcher.
//!
//! A rerun after a restart recomputes the study from step 0. The engine is
//! deterministic, so the windows already stored come out identical; they are
//! compared with the stored bytes instead of being stored or sent again, and
//! a mismatch fails the study rather than show a watcher two versions of a
//! step.
//!
//! On a store shared by several servers the queue hands the runner a study
//! it has claimed; a [`crate::lease`] keeper renews the claim while it runs,
//! every write is fenced by the run's attempt, and a run that loses its
//! claim stops without another write ([`Ended::Lost`]).
//!
//! When the store fails, the runner stops the engine, waits until its
//! thread has ended (so that a held study never occupies a core beside the
//! next one) and reports [`Ended::StoreFailed`]; the queue holds the study
//! and reruns it once the store heals.

use std::future::Future;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use prost::Message;
use rmuq::{RunError, RunSummary, Window};
use rmuq_proto::convert;
use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use tokio::sync::mpsc;
use tonic::Code;
use tracing::{Instrument, error, info, info_span, warn};

use super::Shared;
use super::engine::{self, FromEngine, engine_failed, undecodable};
use super::{merge, split};
use crate::lease::{self, Signals};
use crate::live::{self, Event};
use crate::record::{self, now};
use crate::store::{Fence, Nanos, Outcome, StoreError, StoredWindow, StudyId, StudyRow};

/// A study the queue has started.
pub struct Run {
    pub id: StudyId,
    pub shared: Arc<Shared>,
    /// The study as claimed from a shared store (RUNNING, its attempt
    /// counted); `None`: the runner starts it.
    pub claimed: Option<StudyRow>,
    /// Set by a cancel or a shutdown; the engine checks it between windows.
    pub cancel: Arc<AtomicBool>,
    /// Set once the claim on the study is lost: nothing more is written.
    pub lost: Arc<AtomicBool>,
    pub events: live::Sender,
}

/// How a run stopped, as its runner reports it.
#[derive(Debug)]
pub enum Ended {
    /// In a final state, stored.
    Final,
    /// Stopped for a shutdown and stored as QUEUED, to rerun at the next start.
    Requeued,
    /// The store failed: the study is held and retried (see [`crate::retry`]);
    /// the fence is the run's, for the writes that put it back.
    StoreFailed(StoreError, Fence),
    /// The run lost its claim (another server holds the study now); it wrote nothing more.
    Lost,
}

/// Runs the study on a task of its own; `done` is told how the run ended.
pub fn spawn<F>(run: Run, done: impl FnOnce(Ended) -> F + Send + 'static)
where
    F: Future<Output = ()> + Send,
{
    let span = info_span!("study", study = run.id);
    tokio::spawn(
        async move {
            run.shared.metrics.study_started();
            // Until the run has started the study, the study is queued.
            let mut fence = Fence::Queued;
            let ended = match drive(&run, &mut fence, engine::spawn_thread).await {
                Ok(ended) => ended,
                Err(StoreError::Fenced(_)) => lost(&run),
                Err(e) => {
                    error!(error = %e, "study stopped: the store failed");
                    Ended::StoreFailed(e, fence)
                }
            };
            run.shared.metrics.study_stopped();
            done(ended).await;
        }
        .instrument(span),
    );
}

fn lost(run: &Run) -> Ended {
    run.shared.metrics.lost_claim();
    warn!("study stopped: another run holds it now; nothing more is written");
    Ended::Lost
}

/// Runs the study; `fence` becomes the run's own as soon as it holds the study.
async fn drive(
    run: &Run,
    fence: &mut Fence,
    spawn: impl FnOnce(String, engine::Body) -> std::io::Result<()>,
) -> Result<Ended, StoreError> {
    let store = &run.shared.store;
    let row = match &run.claimed {
        Some(row) => row.clone(),
        None => store.start(run.id, now()).await?,
    };
    *fence = Fence::Attempt(row.attempts);
    let fence = *fence;
    let _keeper = run.shared.cluster.as_ref().map(|cluster| {
        let signals = Signals { cancel: run.cancel.clone(), lost: run.lost.clone() };
        let (store, metrics) = (run.shared.store.clone(), run.shared.metrics.clone());
        lease::keep(store, metrics, run.id, row.attempts, cluster.lease, signals)
    });
    send_state(run, State::Running, row.start_time.unwrap_or_else(now));
    info!(attempt = row.attempts, steps_stored = row.steps_done, "running");
    let study = match v1::Study::decode(row.spec.as_slice()) {
        Ok(spec) => rmuq::Study::from(spec),
        // Never a default study in its place: that would succeed with results of another study.
        Err(e) => return fail(run, fence, undecodable(&e)).await,
    };
    let plan = match rmuq::validate(&study, &run.shared.limits.study()) {
        Ok(plan) => plan,
        // Stored under other limits (the server was restarted with smaller ones).
        Err(invalid) => return fail(run, fence, error::invalid_study(&invalid)).await,
    };
    // Counted as the per-owner work limit counts them; a split study's
    // parts count their own, wherever they run.
    let split = split::splits(&run.shared, &plan);
    let samples = if split { 0 } else { (plan.samples as u64).max(1) };
    let mut from_engine = if split {
        merge::merge(run.shared.clone(), run.id, plan, run.cancel.clone())
    } else {
        match engine::start(run.id, plan, run.shared.pool.clone(), run.cancel.clone(), spawn) {
            Ok(rx) => rx,
            Err(e) => {
                let message = format!("cannot start the study's engine thread: {e}");
                return fail(run, fence, error::status(Code::Internal, reason::ENGINE_FAILED, message)).await;
            }
        }
    };
    let ended = follow(run, &row, fence, samples, &mut from_engine).await;
    // Whatever ended the run, the engine thread ends before the slot is freed.
    run.cancel.store(true, Ordering::Relaxed);
    while from_engine.recv().await.is_some() {}
    ended
}

/// Records the engine's windows (of `samples` samples) and its result,
/// every write under the run's `fence`.
async fn follow(
    run: &Run,
    row: &StudyRow,
    fence: Fence,
    samples: u64,
    from_engine: &mut mpsc::Receiver<FromEngine>,
) -> Result<Ended, StoreError> {
    let store = &run.shared.store;
    let mut influence = Vec::new();
    while let Some(message) = from_engine.recv().await {
        if run.lost.load(Ordering::SeqCst) {
            return Ok(lost(run));
        }
        let done = match message {
            FromEngine::Window(window, computed) => {
                if !record_window(run, fence, &window, computed, row, samples).await? {
                    run.cancel.store(true, Ordering::Relaxed);
                    let message =
                        format!("the rerun's window at step {} differs from the stored one", window.first_step());
                    return fail(run, fence, error::status(Code::Internal, reason::ENGINE_FAILED, message)).await;
                }
                continue;
            }
            FromEngine::Pilot(window) => {
                run.events.send(Event::Pilot(Arc::new(v1::Window::from(&window))));
                continue;
            }
            FromEngine::Check(check) => {
                let pb = convert::precision_check_to_pb(&check);
                // Another server's watchers follow the study through the store.
                if let (Some(_), Some(parts)) = (&run.shared.cluster, store.parts()) {
                    parts.put_check(run.id, fence, pb.encode_to_vec()).await?;
                }
                run.events.send(Event::Check(Arc::new(pb)));
                continue;
            }
            FromEngine::Influence(found) => {
                influence = found;
                continue;
            }
            FromEngine::Done(done) => *done,
        };
        match done {
            Ok(Ok(mut summary)) => {
                attach(&mut summary, std::mem::take(&mut influence));
                run.shared.throughput.record(crate::throughput::work_of_run(row, &summary), summary.wall_seconds);
                return succeed(run, fence, &summary).await;
            }
            Ok(Err(RunError::Cancelled(step))) if run.shared.stopping.load(Ordering::Relaxed) => {
                store.requeue(run.id, fence).await?;
                info!(step, "stopped for shutdown; it reruns at the next start");
                return Ok(Ended::Requeued);
            }
            Ok(Err(RunError::Cancelled(step))) => {
                let status = error::status(Code::Cancelled, reason::CANCELLED, format!("cancelled at step {step}"));
                return finish(run, fence, Outcome::Cancelled(error::to_rpc(&status).encode_to_vec()), status).await;
            }
            // Deterministic, as the engine is: a rerun would fail the same way, so the study fails for good.
            Ok(Err(failed @ RunError::Failed(_))) => return fail(run, fence, engine_failed(&failed)).await,
            Err(panic) => return fail(run, fence, engine_failed(&RunError::Failed(panic))).await,
        }
    }
    fail(run, fence, tonic::Status::internal("the engine thread ended without a result")).await
}

/// Keeps each series' samples' influence in its summary: a client that
/// ran designs through `CreateEvaluation` gives their difference its
/// interval from them, as an in-process evaluation does.
fn attach(summary: &mut RunSummary, influence: Vec<(rmuq::Series, rmuq::precision::Influence)>) {
    for (series, found) in influence {
        if let Some(s) = summary.series.iter_mut().find(|s| s.series == series) {
            s.influence = Some(found);
        }
    }
}

/// Stores and broadcasts a new window, or checks a recomputed one against
/// the store (`row` as the run found it). False if a recomputed window differs.
async fn record_window(
    run: &Run,
    fence: Fence,
    window: &Window,
    computed: Nanos,
    row: &StudyRow,
    samples: u64,
) -> Result<bool, StoreError> {
    let (stored, total) = (row.steps_done, row.total_steps);
    let pb = v1::Window::from(window);
    let body = pb.encode_to_vec();
    let (first, end) = (window.first_step(), window.end_step());
    let store = &run.shared.store;
    if first < stored {
        let same = store.window_at(run.id, first).await?.is_some_and(|w| w.end_step == end && w.body == body);
        if same {
            run.events.send(Event::Progress(v1::Progress { steps_done: end, total_steps: total }));
        } else {
            warn!(first, end, "a recomputed window differs from the stored one");
        }
        return Ok(same);
    }
    let metrics = &run.shared.metrics;
    let window = StoredWindow { first_step: first, end_step: end, body };
    metrics.timed("put_window", store.put_window(run.id, fence, window)).await?;
    metrics.computed(samples.saturating_mul(end - first));
    run.events.send(Event::Window(Arc::new(pb), computed));
    Ok(true)
}

async fn succeed(run: &Run, fence: Fence, summary: &RunSummary) -> Result<Ended, StoreError> {
    let pb = v1::Summary::from(summary);
    let time = now();
    run.shared.store.finish(run.id, fence, Outcome::Succeeded(pb.encode_to_vec()), time).await?;
    info!(wall_seconds = summary.wall_seconds, sample_steps = summary.sample_steps, "succeeded");
    send_state(run, State::Succeeded, time);
    run.events.send(Event::Summary(Arc::new(pb)));
    Ok(Ended::Final)
}

async fn fail(run: &Run, fence: Fence, status: tonic::Status) -> Result<Ended, StoreError> {
    let rpc = error::to_rpc(&status);
    finish(run, fence, Outcome::Failed(rpc.encode_to_vec()), status).await
}

async fn finish(run: &Run, fence: Fence, outcome: Outcome, status: tonic::Status) -> Result<Ended, StoreError> {
    let state = outcome.state();
    let time = now();
    run.shared.store.finish(run.id, fence, outcome, time).await?;
    info!(state = state.as_str_name(), reason = status.message(), "finished");
    send_state(run, state, time);
    run.events.send(Event::Error(Arc::new(error::to_rpc(&status))));
    Ok(Ended::Final)
}

fn send_state(run: &Run, state: State, time: Nanos) {
    run.events.send(Event::State(v1::StateChange { state: state as i32, time: Some(record::timestamp(time)) }));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::sqlite::SqliteStore;
    use crate::store::{NewStudy, Store};

    const STUDY: &str = "name = \"tiny\"\nsamples = 2\nwindow_steps = 5\n[task]\nt_end = 0.05\n";

    #[tokio::test]
    async fn a_study_whose_thread_cannot_start_fails_and_ends_its_run() {
        let dir = tempfile::tempdir().unwrap();
        let store: Arc<dyn Store> = Arc::new(SqliteStore::open(&dir.path().join("rmuq.db")).await.unwrap());
        let spec = v1::Study::from(&rmuq::Study::from_toml(STUDY).unwrap()).encode_to_vec();
        let new = NewStudy {
            owner: "ann".into(),
            priority: 0,
            request_id: "r".into(),
            spec,
            total_steps: 6,
            sample_steps: 12,
            create_time: 1,
        };
        let row = store.insert(new).await.unwrap();
        let shared = Shared {
            store: store.clone(),
            pool: Arc::new(rmuq::thread_pool(1)),
            limits: crate::limits::Limits::default(),
            stopping: AtomicBool::new(false),
            cluster: None,
            metrics: Default::default(),
            throughput: Default::default(),
        };
        let run = Run {
            id: row.id,
            shared: Arc::new(shared),
            claimed: None,
            cancel: Arc::new(AtomicBool::new(false)),
            lost: Arc::new(AtomicBool::new(false)),
            events: live::channel(),
        };
        let no_threads = |_: String, _: engine::Body| Err(std::io::Error::other("thread limit reached"));
        // Final, not held: the queue frees the slot and runs the next study.
        let mut fence = Fence::Queued;
        assert!(matches!(drive(&run, &mut fence, no_threads).await, Ok(Ended::Final)));
        assert_eq!(fence, Fence::Attempt(1));
        let failed = store.get(row.id).await.unwrap().unwrap();
        assert_eq!(failed.state, State::Failed);
        let body = failed.error.expect("the failure is stored");
        let status = tonic_types::pb::Status::decode(body.as_slice()).unwrap();
        assert!(status.message.contains("cannot start the study's engine thread: thread limit reached"));
    }
}
