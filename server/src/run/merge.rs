//! The merge of a split study: the server that claimed the study reads
//! window `w` of every part as the parts store it and merges them, standing
//! in for the engine of a study run whole.
//!
//! The runner ([`super::runner`]) of a split study does not run the engine:
//! [`merge`] waits for window `w` of every part, merges them with
//! [`rmuq::engine::merge`] (the same reduction as a whole run, so the same
//! bytes as one server on one thread) and hands the window to the runner,
//! which stores and streams it as it would its own engine's. A holder taken
//! over reruns the merge from window 0 and its windows are checked against
//! the stored ones. The parts themselves run wherever a part worker
//! ([`super::part`]) claims them.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use prost::Message;
use rmuq::engine::{self, Part, PartWindow, Stages, Update};
use rmuq::summary::Tally;
use rmuq::{Plan, RunError};
use rmuq_proto::convert::part_window_from_pb;
use rmuq_proto::v1;
use tokio::sync::mpsc;
use tokio::time::Instant;
use tracing::{Instrument, info, warn};

use super::Shared;
use super::engine::FromEngine;
use super::split::{POLL, rows, split_of};
use crate::record::now;
use crate::store::{StoreError, StudyId};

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
    let store = shared.store.parts().expect("a split study is on a store with parts");
    let started = Instant::now();
    let parts = split_of(plan);
    let all: Vec<u32> = (0..parts.len() as u32).collect();
    let split = rows(&parts, &all);
    if retry(cancel, || store.split(id, &split)).await.is_none() {
        return Ok(Err(RunError::Cancelled(0)));
    }
    info!(parts = parts.len(), shard_samples = plan.shard_samples, "split over the servers");
    let mut tally = Tally::new(plan);
    for index in 0..window_count(plan) {
        let Some(windows) = part_windows(store, id, index, &parts, &all, cancel).await? else {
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
    let store = shared.store.parts().expect("a split study is on a store with parts");
    let started = Instant::now();
    let parts = split_of(&plan);
    let mut stages = Stages::new(&plan);
    while let Some(stage) = stages.open() {
        let chosen = stage.part_indices(&parts);
        let split = rows(&parts, &chosen);
        if retry(cancel, || store.split(id, &split)).await.is_none() {
            return Ok(Err(RunError::Cancelled(0)));
        }
        info!(stage = stage.index, samples = ?stage.samples, parts = chosen.len(), "a stage split over the servers");
        for index in 0..window_count(&plan) {
            let Some(windows) = part_windows(store, id, index, &parts, &chosen, cancel).await? else {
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
    store: &dyn crate::store::parts::Parts,
    id: StudyId,
    index: u32,
    parts: &[(usize, Part)],
    indices: &[u32],
    cancel: &AtomicBool,
) -> Result<Option<Vec<PartWindow>>, String> {
    loop {
        match retry(cancel, || store.part_windows_stored(id, index, indices)).await {
            Some(n) if n as usize >= indices.len() => break,
            Some(_) => tokio::time::sleep(POLL).await,
            None => return Ok(None),
        }
    }
    let Some(rows) = retry(cancel, || store.part_windows(id, index, indices)).await else { return Ok(None) };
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
