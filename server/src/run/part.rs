//! The part worker: on every server of a shared store, claims the parts of
//! split studies while it has a free slot, runs each, and stores its windows.
//!
//! A [`Worker`] claims parts ([`crate::store::parts`]), runs each on the
//! server's pool and stores its windows unreduced, fenced by the part's
//! attempt, renewing the part's lease as it goes. A server that dies or
//! loses the network stops renewing; once the lease has run out another
//! server reruns the part from step 0, and the windows it recomputes are
//! the ones already stored. A part whose engine fails fails its study, with
//! the cause.
//!
//! A random-matrix part needs the dispersions of every step, which the
//! nominal part computes once: it is claimed once the nominal part is done.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use prost::Message;
use rmuq::engine::{self, Part};
use rmuq::stats::SigmaStep;
use rmuq::{Plan, RunError};
use rmuq_proto::error;
use rmuq_proto::v1::{self, State};
use tokio::sync::Semaphore;
use tokio::time::Instant;
use tracing::{Instrument, info, info_span, warn};

use super::Shared;
use super::engine::{FromPart, engine_failed, start_part};
use super::split::{POLL, split_of};
use crate::lease::CLAIM_POLL;
use crate::record::now;
use crate::store::parts::PartClaim;
use crate::store::{Fence, Outcome, StoreError, StudyId};

/// The parts this server runs: at most `slots` at once.
#[derive(Debug)]
pub struct Worker {
    slots: Arc<Semaphore>,
    max: u32,
}

impl Worker {
    /// Starts claiming parts, on a store that several servers share.
    pub fn start(shared: Arc<Shared>, slots: usize) -> Option<Arc<Worker>> {
        shared.store.parts()?;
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
    let store = shared.store.parts().expect("a worker runs on a store with parts");
    loop {
        let Ok(slot) = slots.clone().acquire_owned().await else { return };
        if shared.stopping.load(Ordering::Relaxed) {
            return;
        }
        match shared.metrics.timed("claim_part", store.claim_part(&cluster.server, cluster.lease)).await {
            Ok(Some(claim)) => {
                let span = info_span!("part", study = claim.study, part = claim.part, attempt = claim.attempt);
                let shared = shared.clone();
                tokio::spawn(
                    async move {
                        shared.metrics.part_started();
                        run_part(&shared, claim).await;
                        shared.metrics.part_stopped();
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

/// Runs one claimed part to its end, its loss, or the server's shutdown.
async fn run_part(shared: &Arc<Shared>, claim: PartClaim) {
    let store = shared.store.parts().expect("a part runs on a store with parts");
    let (id, part_index, attempt) = (claim.study, claim.part, claim.attempt);
    let (plan, part, sigmas) = match prepare(shared, &claim) {
        Ok(prepared) => prepared,
        Err(message) => {
            // The study's holder validates it too, and fails it with the reason.
            warn!(%message, "cannot run the part");
            let _ = store.release_part(id, part_index, attempt).await;
            return;
        }
    };
    info!(?part, "running a part");
    let cancel = Arc::new(AtomicBool::new(false));
    let mut from_engine = start_part(plan.clone(), part.clone(), sigmas, shared.pool.clone(), cancel.clone());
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
            match shared.metrics.timed("renew", store.renew_part(id, part_index, attempt, lease)).await {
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
                let stored = store.put_part_window(id, part_index, attempt, index, body);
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
            match store.finish_part(id, part_index, attempt, sigmas).await {
                Ok(()) => info!("part done"),
                Err(e) => warn!(error = %e, "the part's end was not stored; its lease runs out and it reruns"),
            }
        }
        Ended::Stopped => match store.release_part(id, part_index, attempt).await {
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
