//! One study on many servers: the parts of a split study, and their merge.
//!
//! On a database that several servers share, a study with more samples
//! than its `shard_samples` is split ([`rmuq::engine::parts`]): the nominal
//! part (the nominal sample and the calibration), then each uncertain
//! series in shards of `shard_samples` samples. The split depends on the
//! study alone, never on how many servers there are.
//!
//! Two kinds of work come of it, and any server does both:
//!
//! - **Parts.** A [`Worker`] on every server claims parts with a free slot
//!   ([`crate::store::shards`]), runs each on the server's pool and stores
//!   its windows unreduced, fenced by the part's attempt, renewing the
//!   part's lease as it goes. A server that dies or loses the network stops
//!   renewing; once the lease has run out another server reruns the part
//!   from step 0, and the windows it recomputes are the ones already stored.
//!   A part whose engine fails fails its study, with the cause.
//! - **The merge.** The server that claimed the study itself (its runner,
//!   [`crate::runner`]) does not run the engine: [`merge`] waits for window
//!   `w` of every part, merges them with [`rmuq::engine::merge`] (the same
//!   reduction as a whole run, so the same bytes as one server on one
//!   thread) and hands the window to the runner, which stores and streams
//!   it as it would its own engine's. A holder taken over reruns the merge
//!   from window 0 and its windows are checked against the stored ones.
//!
//! A random-matrix part needs the dispersions of every step, which the
//! nominal part computes once: it is claimed once the nominal part is done.
//!
//! A study run until precise learns its sample count as it runs, so it is
//! split stage by stage ([`rmuq::engine::precise_parts`]): the pilot's
//! parts first, then, after each check, the next stage's shards of the
//! series still short of their target. A part's index in that list
//! depends on the study alone, so any server that claims it knows what it
//! runs, and a holder taken over finds the stages already split and
//! reaches the same decisions.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use prost::Message;
use rmuq::engine::{self, Part, PartWindow, Stages, Update};
use rmuq::stats::{Series, SigmaStep};
use rmuq::summary::Tally;
use rmuq::{Plan, RunError, RunOptions};
use rmuq_proto::convert::part_window_from_pb;
use rmuq_proto::error;
use rmuq_proto::v1::{self, State};
use tokio::sync::{Semaphore, mpsc};
use tokio::time::Instant;
use tracing::{Instrument, info, info_span, warn};

use crate::Shared;
use crate::queue::CLAIM_POLL;
use crate::record::now;
use crate::runner::{FromEngine, engine_failed};
use crate::store::shards::PartClaim;
use crate::store::{Fence, Outcome, StoreError, StudyId};

/// How often the merge asks whether every part has stored its next window,
/// and a part's task looks for a shutdown.
const POLL: Duration = Duration::from_millis(100);

/// Whether a study claimed from the store runs split over the servers.
pub fn splits(shared: &Shared, plan: &Plan) -> bool {
    // A study run until precise is split stage by stage when its budget is.
    let samples = plan.precision.as_ref().map_or(plan.samples, |p| p.max_samples);
    shared.cluster.is_some() && shared.store.shards().is_some() && samples > plan.shard_samples
}

/// The parts of `plan`, each with its stage (0 for a study of a fixed
/// sample count): the list a part's index points into.
fn split_of(plan: &Plan) -> Vec<(usize, Part)> {
    match plan.precision {
        Some(_) => engine::precise_parts(plan, plan.shard_samples),
        None => engine::parts(plan, plan.shard_samples).into_iter().map(|p| (0, p)).collect(),
    }
}

/// Parts `indices` of `parts` as the store records them: each with whether
/// it waits for the nominal part's dispersions.
fn rows(parts: &[(usize, Part)], indices: &[u32]) -> Vec<(u32, bool)> {
    let needs = |p: &Part| matches!(p, Part::Samples { series: Series::RandomMatrix, .. });
    indices.iter().map(|&i| (i, needs(&parts[i as usize].1))).collect()
}

/// Splits study `id` and merges its parts' windows in order, sending them
/// (then the run's summary) to the runner like an engine thread would.
/// Store failures are retried until `cancel` is set: the runner's lease
/// keeper sets it once the study's lease is gone.
pub(crate) fn merge(
    shared: Arc<Shared>,
    id: StudyId,
    plan: Plan,
    cancel: Arc<AtomicBool>,
) -> mpsc::Receiver<FromEngine> {
    let (tx, rx) = mpsc::channel(2);
    let span = tracing::Span::current();
    tokio::spawn(
        async move {
            let done = match plan.precision {
                Some(_) => merge_precise(&shared, id, plan, &cancel, &tx).await,
                None => merge_windows(&shared, id, &plan, &cancel, &tx).await,
            };
            let _ = tx.send(FromEngine::Done(Box::new(done))).await;
        }
        .instrument(span),
    );
    rx
}

type EngineResult = Result<Result<rmuq::RunSummary, RunError>, String>;

async fn merge_windows(
    shared: &Shared,
    id: StudyId,
    plan: &Plan,
    cancel: &AtomicBool,
    tx: &mpsc::Sender<FromEngine>,
) -> EngineResult {
    let shards = shared.store.shards().expect("a split study is on a store with shards");
    let started = Instant::now();
    let parts = split_of(plan);
    let all: Vec<u32> = (0..parts.len() as u32).collect();
    let split = rows(&parts, &all);
    if retry(cancel, || shards.split(id, &split)).await.is_none() {
        return Ok(Err(RunError::Cancelled(0)));
    }
    info!(parts = parts.len(), shard_samples = plan.shard_samples, "split over the servers");
    let mut tally = Tally::new(plan);
    for index in 0..window_count(plan) {
        let Some(windows) = part_windows(shards, id, index, &parts, &all, cancel).await? else {
            return Ok(Err(RunError::Cancelled(first_step(plan, index))));
        };
        let whole = plan.clone();
        let window = tokio::task::spawn_blocking(move || engine::merge(&whole, &windows))
            .await
            .map_err(|e| format!("the merge of window {index} stopped: {e}"))?
            .map_err(|e| format!("the parts do not merge: {e}"))?;
        tally.add(&window);
        if tx.send(FromEngine::Window(window, now())).await.is_err() {
            return Ok(Err(RunError::Cancelled(first_step(plan, index))));
        }
    }
    Ok(Ok(tally.finish(started.elapsed().as_secs_f64())))
}

/// A study run until precise, stage by stage ([`rmuq::engine::Stages`]):
/// each stage's parts join the split once the check before it has found
/// which series go on; the merge reads every window of the stage's parts
/// (the pilot's shown as a preview as it comes), checks, and once every
/// series has stopped sends the final windows. The decisions read the same
/// samples in the same order as a run in one process, so they, the sample
/// counts and the bytes are the same.
async fn merge_precise(
    shared: &Shared,
    id: StudyId,
    plan: Plan,
    cancel: &AtomicBool,
    tx: &mpsc::Sender<FromEngine>,
) -> EngineResult {
    let shards = shared.store.shards().expect("a split study is on a store with shards");
    let started = Instant::now();
    let parts = split_of(&plan);
    let mut stages = Stages::new(&plan);
    while let Some(stage) = stages.open() {
        let chosen = stage.part_indices(&parts);
        let split = rows(&parts, &chosen);
        if retry(cancel, || shards.split(id, &split)).await.is_none() {
            return Ok(Err(RunError::Cancelled(0)));
        }
        info!(stage = stage.index, samples = ?stage.samples, parts = chosen.len(), "a stage split over the servers");
        for index in 0..window_count(&plan) {
            let Some(windows) = part_windows(shards, id, index, &parts, &chosen, cancel).await? else {
                return Ok(Err(RunError::Cancelled(first_step(&plan, index))));
            };
            let pilot = stage.index == 0;
            let (back, preview) = blocking(stages, move |s| {
                if pilot { s.pilot_parts(&windows).map(Some) } else { s.stage_parts(&windows).map(|()| None) }
            })
            .await?;
            stages = back;
            let preview = preview.map_err(|e| format!("the parts do not merge: {e}"))?;
            if let Some(window) = preview
                && tx.send(FromEngine::Pilot(window)).await.is_err()
            {
                return Ok(Err(RunError::Cancelled(first_step(&plan, index))));
            }
        }
        let pool = shared.pool.clone();
        let (back, found) = blocking(stages, move |s| s.check(&pool)).await?;
        stages = back;
        if tx.send(FromEngine::Check(found)).await.is_err() {
            return Ok(Err(RunError::Cancelled(0)));
        }
    }
    let (pool, tx) = (shared.pool.clone(), tx.clone());
    let tally = tokio::task::spawn_blocking(move || {
        stages.finish(&pool, true, &mut |update| match update {
            Update::Final(window) => {
                let _ = tx.blocking_send(FromEngine::Window(window, now()));
            }
            Update::Influence(influence) => {
                let _ = tx.blocking_send(FromEngine::Influence(influence));
            }
            _ => {}
        })
    })
    .await
    .map_err(|e| format!("the final windows stopped: {e}"))?;
    Ok(Ok(tally.finish(started.elapsed().as_secs_f64())))
}

/// Runs `f` on `stages` on a blocking thread (its work is the pool's, never
/// the runtime's), and hands `stages` back.
async fn blocking<T: Send + 'static>(
    mut stages: Stages,
    f: impl FnOnce(&mut Stages) -> T + Send + 'static,
) -> Result<(Stages, T), String> {
    tokio::task::spawn_blocking(move || {
        let out = f(&mut stages);
        (stages, out)
    })
    .await
    .map_err(|e| format!("the merge stopped: {e}"))
}

/// The number of windows of `plan`.
fn window_count(plan: &Plan) -> u32 {
    plan.total_steps().div_ceil(plan.window_steps as u64) as u32
}

fn first_step(plan: &Plan, index: u32) -> u64 {
    u64::from(index) * plan.window_steps as u64
}

/// Window `index` of parts `indices` of study `id`, decoded, in part
/// order, once every one of them has stored it; `None` once `cancel` is set.
async fn part_windows(
    shards: &dyn crate::store::shards::Shards,
    id: StudyId,
    index: u32,
    parts: &[(usize, Part)],
    indices: &[u32],
    cancel: &AtomicBool,
) -> Result<Option<Vec<PartWindow>>, String> {
    loop {
        match retry(cancel, || shards.part_windows_stored(id, index, indices)).await {
            Some(n) if n as usize >= indices.len() => break,
            Some(_) => tokio::time::sleep(POLL).await,
            None => return Ok(None),
        }
    }
    let Some(rows) = retry(cancel, || shards.part_windows(id, index, indices)).await else { return Ok(None) };
    let parts: Vec<Part> = indices.iter().map(|&i| parts[i as usize].1.clone()).collect();
    let indices = indices.to_vec();
    tokio::task::spawn_blocking(move || decoded(&parts, &indices, rows))
        .await
        .map_err(|e| format!("the decoding of window {index} stopped: {e}"))?
        .map(Some)
}

/// The stored windows `rows` of parts `indices` (which are `parts`), in part order.
fn decoded(parts: &[Part], indices: &[u32], rows: Vec<(u32, Vec<u8>)>) -> Result<Vec<PartWindow>, String> {
    if rows.iter().map(|(part, _)| *part).ne(indices.iter().copied()) {
        let held: Vec<u32> = rows.iter().map(|(part, _)| *part).collect();
        return Err(format!("the stored parts are {held:?}, not the study's {indices:?}"));
    }
    rows.into_iter()
        .zip(parts)
        .map(|((i, body), part)| {
            let pb = v1::PartWindow::decode(body.as_slice()).map_err(|e| format!("part {i} does not decode: {e}"))?;
            part_window_from_pb(pb, part.clone()).map_err(|e| format!("part {i}: {e}"))
        })
        .collect()
}

/// Calls `call` until it answers, waiting [`POLL`] after each store
/// failure (the merge's calls are reads, and a split that is already
/// there); `None` once `cancel` is set.
async fn retry<T, F>(cancel: &AtomicBool, mut call: impl FnMut() -> F) -> Option<T>
where
    F: std::future::Future<Output = Result<T, StoreError>>,
{
    loop {
        if cancel.load(Ordering::Relaxed) {
            return None;
        }
        match call().await {
            Ok(x) => return Some(x),
            Err(e) => warn!(error = %e, "the store failed; retrying"),
        }
        tokio::time::sleep(POLL).await;
    }
}

/// The parts this server runs: at most `slots` at once.
#[derive(Debug)]
pub struct Worker {
    slots: Arc<Semaphore>,
    max: u32,
}

impl Worker {
    /// Starts claiming parts, on a store that several servers share.
    pub fn start(shared: Arc<Shared>, slots: usize) -> Option<Arc<Worker>> {
        shared.store.shards()?;
        shared.cluster.as_ref()?;
        let max = slots.max(1) as u32;
        let worker = Arc::new(Worker { slots: Arc::new(Semaphore::new(max as usize)), max });
        tokio::spawn(claim_parts(shared, worker.slots.clone()).instrument(info_span!("parts")));
        Some(worker)
    }

    /// Returns once every part this server ran has stopped and is given back
    /// (call it after the server's `stopping` flag is set).
    pub async fn stopped(&self) {
        let _ = self.slots.acquire_many(self.max).await;
    }
}

async fn claim_parts(shared: Arc<Shared>, slots: Arc<Semaphore>) {
    let cluster = shared.cluster.clone().expect("a worker runs on a shared store");
    let shards = shared.store.shards().expect("a worker runs on a store with shards");
    loop {
        let Ok(slot) = slots.clone().acquire_owned().await else { return };
        if shared.stopping.load(Ordering::Relaxed) {
            return;
        }
        match shared.metrics.timed("claim_part", shards.claim_part(&cluster.server, cluster.lease)).await {
            Ok(Some(claim)) => {
                let span = info_span!("part", study = claim.study, part = claim.part, attempt = claim.attempt);
                let shared = shared.clone();
                tokio::spawn(
                    async move {
                        shared.metrics.shard_started();
                        run_part(&shared, claim).await;
                        shared.metrics.shard_stopped();
                        drop(slot);
                    }
                    .instrument(span),
                );
                continue;
            }
            Ok(None) => {}
            Err(e) => warn!(error = %e, "cannot claim a part: the store failed"),
        }
        drop(slot);
        tokio::time::sleep(CLAIM_POLL).await;
    }
}

/// What a part's engine thread sends back.
enum FromPart {
    Window(PartWindow),
    Done(Result<Result<(), engine::PartError>, String>),
}

/// Runs one claimed part to its end, its loss, or the server's shutdown.
async fn run_part(shared: &Arc<Shared>, claim: PartClaim) {
    let shards = shared.store.shards().expect("a part runs on a store with shards");
    let (id, part_index, attempt) = (claim.study, claim.part, claim.attempt);
    let (plan, part, sigmas) = match prepare(shared, &claim) {
        Ok(prepared) => prepared,
        Err(message) => {
            // The study's holder validates it too, and fails it with the reason.
            warn!(%message, "cannot run the part");
            let _ = shards.release_part(id, part_index, attempt).await;
            return;
        }
    };
    info!(?part, "running a part");
    let cancel = Arc::new(AtomicBool::new(false));
    let mut from_engine = start(shared, plan.clone(), part.clone(), sigmas, cancel.clone());
    let lease = shared.cluster.as_ref().expect("a part runs on a shared store").lease;
    let mut renew_at = Instant::now() + lease / 3;
    let mut renewed = Instant::now();
    let mut index = 0;
    let mut dispersions: Vec<SigmaStep> = Vec::new();
    let samples = match &part {
        Part::Nominal => 1,
        Part::Samples { samples, .. } => samples.len() as u64,
    };
    let ended = loop {
        let message = tokio::select! {
            m = from_engine.recv() => Some(m),
            () = tokio::time::sleep(POLL) => None,
        };
        if shared.stopping.load(Ordering::Relaxed) {
            cancel.store(true, Ordering::Relaxed);
        }
        if Instant::now() >= renew_at {
            match shared.metrics.timed("renew", shards.renew_part(id, part_index, attempt, lease)).await {
                Ok(()) => {
                    shared.metrics.renewed();
                    renewed = Instant::now();
                }
                Err(StoreError::Fenced(_)) => break Ended::Lost,
                Err(e) if renewed.elapsed() >= lease => {
                    warn!(error = %e, "no renewal for a whole lease: stopping the part");
                    break Ended::Lost;
                }
                Err(e) => warn!(error = %e, "cannot renew the part's lease"),
            }
            renew_at = Instant::now() + lease / 3;
        }
        let Some(message) = message else { continue };
        match message {
            Some(FromPart::Window(window)) => {
                dispersions.extend(window.steps.iter().filter_map(|s| s.sigma));
                let steps = window.steps.len() as u64;
                let body = v1::PartWindow::from(&window).encode_to_vec();
                let stored = shards.put_part_window(id, part_index, attempt, index, body);
                match shared.metrics.timed("put_part_window", stored).await {
                    Ok(()) => shared.metrics.computed(samples * steps),
                    Err(StoreError::Fenced(_)) => break Ended::Lost,
                    Err(e) => break Ended::StoreFailed(e),
                }
                index += 1;
            }
            Some(FromPart::Done(Ok(Ok(())))) => break Ended::Done,
            Some(FromPart::Done(Ok(Err(engine::PartError::Run(RunError::Cancelled(_)))))) => break Ended::Stopped,
            Some(FromPart::Done(Ok(Err(engine::PartError::Run(failed))))) => break Ended::Failed(failed),
            Some(FromPart::Done(Ok(Err(e)))) => break Ended::Failed(RunError::Failed(e.to_string())),
            Some(FromPart::Done(Err(panic))) => break Ended::Failed(RunError::Failed(panic)),
            None => break Ended::Failed(RunError::Failed("the part's engine thread ended without a result".into())),
        }
    };
    // Whatever ended the part, its engine thread ends before the slot is freed.
    cancel.store(true, Ordering::Relaxed);
    while from_engine.recv().await.is_some() {}
    match ended {
        Ended::Done => {
            let sigmas = (part == Part::Nominal && plan.model.runs_random_matrix()).then(|| {
                v1::PartSigmas { steps: dispersions.iter().map(v1::SigmaStep::from).collect() }.encode_to_vec()
            });
            match shards.finish_part(id, part_index, attempt, sigmas).await {
                Ok(()) => info!("part done"),
                Err(e) => warn!(error = %e, "the part's end was not stored; its lease runs out and it reruns"),
            }
        }
        Ended::Stopped => match shards.release_part(id, part_index, attempt).await {
            Ok(()) => info!("part given back for the shutdown"),
            Err(e) => warn!(error = %e, "the part was not given back; its lease runs out first"),
        },
        Ended::Lost => warn!("part stopped: another run holds it now, or its study has ended"),
        Ended::StoreFailed(e) => warn!(error = %e, "part stopped: the store failed; its lease runs out and it reruns"),
        Ended::Failed(failed) => {
            tracing::error!(error = %failed, "part failed");
            fail_study(shared, id, &failed).await;
        }
    }
}

/// Fails the study of a part whose engine failed. The failure is the
/// study's: the engine is deterministic, so every rerun of the part fails
/// the same way, and the study's holder, which only merges, would wait for
/// the part's windows forever. The write is the holder's own (its attempt
/// fences it): the holder's next renewal is refused, so it stops without
/// another write, and every watcher reads the failure from the store.
async fn fail_study(shared: &Shared, id: StudyId, failed: &RunError) {
    let store = &shared.store;
    let row = match store.get(id).await {
        Ok(Some(row)) if row.state == State::Running => row,
        Ok(_) => return,
        Err(e) => {
            warn!(error = %e, "cannot fail the study: the store failed; the part's lease runs out and it reruns");
            return;
        }
    };
    let status = error::to_rpc(&engine_failed(failed)).encode_to_vec();
    match store.finish(id, Fence::Attempt(row.attempts), Outcome::Failed(status), now()).await {
        Ok(()) => info!("the study failed with its part"),
        Err(e) => warn!(error = %e, "the study's failure was not stored; the part's lease runs out and it reruns"),
    }
}

/// How a part's run ended.
enum Ended {
    Done,
    /// Cancelled for the server's shutdown.
    Stopped,
    Lost,
    StoreFailed(StoreError),
    Failed(RunError),
}

/// The claimed part's plan, part and dispersions.
fn prepare(shared: &Shared, claim: &PartClaim) -> Result<(Plan, Part, Vec<SigmaStep>), String> {
    let spec =
        v1::Study::decode(claim.spec.as_slice()).map_err(|e| format!("the stored study does not decode: {e}"))?;
    let plan = rmuq::validate(&rmuq::Study::from(spec), &shared.limits.study()).map_err(|e| e.to_string())?;
    let part = split_of(&plan)
        .into_iter()
        .nth(claim.part as usize)
        .map(|(_, part)| part)
        .ok_or_else(|| format!("the study has no part {}", claim.part))?;
    let sigmas = match &claim.sigmas {
        Some(body) => v1::PartSigmas::decode(body.as_slice())
            .map_err(|e| format!("the nominal part's dispersions do not decode: {e}"))?
            .steps
            .into_iter()
            .map(SigmaStep::from)
            .collect(),
        None => Vec::new(),
    };
    Ok((plan, part, sigmas))
}

/// Runs `part` on a thread of its own; its windows and result come back on the channel.
fn start(
    shared: &Shared,
    plan: Plan,
    part: Part,
    sigmas: Vec<SigmaStep>,
    cancel: Arc<AtomicBool>,
) -> mpsc::Receiver<FromPart> {
    let (tx, rx) = mpsc::channel(2);
    let pool = shared.pool.clone();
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
