//! Cancel: a study stopped before it starts, while it runs here, or while
//! it runs on another server that shares the store.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use prost::Message;
use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::State;
use tokio::time::Instant;
use tonic::{Code, Status};
use tracing::info;

use super::{Queue, Reply};
use crate::record;
use crate::status::{not_found, store_failed, store_unavailable};
use crate::store::{Fence, Outcome, Store, StoreError, StudyId, StudyRow};

impl Queue {
    pub(super) async fn cancel(&mut self, id: StudyId, reply: Reply<StudyRow>) {
        if let Some(run) = self.running.get_mut(&id) {
            // The engine stops at the end of the current window; the runner
            // stores the state and `finished` answers.
            info!(study = id, "cancelling the running study");
            run.cancel.store(true, Ordering::Relaxed);
            run.waiters.push(reply);
            return;
        }
        if self.is_shared() {
            return self.cancel_elsewhere(id, reply).await;
        }
        let _ = reply.send(self.cancel_queued(id).await);
    }

    pub(super) async fn cancel_queued(&mut self, id: StudyId) -> Result<StudyRow, Status> {
        let store = self.shared.store.clone();
        let row = self.stored(store.get(id).await).await?.ok_or_else(|| not_found(id))?;
        let held = self.failing.get(&id).map(|f| f.fence).filter(|_| self.held.iter().any(|e| e.id == id));
        let fence = match held {
            Some(fence) => fence,
            None if self.scheduler.contains(id) => Fence::Queued,
            None => return Err(finished(&row)),
        };
        if row.is_final() {
            return Err(finished(&row));
        }
        // Out of the queue only once the store says so: a failed cancel leaves it waiting.
        let ended = self.end_cancelled(id, fence).await;
        self.stored(ended).await?;
        self.stored(store.get(id).await).await?.ok_or_else(|| not_found(id))
    }

    /// Stores a study that has not started as cancelled.
    pub(super) async fn end_cancelled(&mut self, id: StudyId, fence: Fence) -> Result<(), StoreError> {
        self.end_unstarted(id, fence, cancelled_unstarted(), &cancel_status()).await?;
        info!(study = id, "cancelled while queued");
        Ok(())
    }

    /// On a shared store, the cancel of a study this server does not run:
    /// a queued one ends here; a running one is asked, through the database,
    /// of whichever server holds it (or will claim it, if its holder died),
    /// and the answer waits until that server has stored it cancelled.
    pub(super) async fn cancel_elsewhere(&mut self, id: StudyId, reply: Reply<StudyRow>) {
        let store = self.shared.store.clone();
        let Some(claims) = store.claims() else { return };
        // A claim or an end on another server may move the study between
        // reading it and writing; each move is final or forward, so a few
        // rounds settle it.
        for _ in 0..3 {
            let row = match self.stored(store.get(id).await).await {
                Ok(Some(row)) => row,
                Ok(None) => return drop(reply.send(Err(not_found(id)))),
                Err(refused) => return drop(reply.send(Err(refused))),
            };
            if row.is_final() {
                return drop(reply.send(Err(finished(&row))));
            }
            if row.state == State::Queued {
                match self.end_cancelled(id, Fence::Queued).await {
                    Ok(()) => {
                        let row = self.stored(store.get(id).await).await;
                        return drop(reply.send(row.and_then(|row| row.ok_or_else(|| not_found(id)))));
                    }
                    Err(StoreError::Fenced(_)) => continue,
                    Err(e) => return drop(reply.send(Err(self.refused(e).await))),
                }
            }
            match self.stored(claims.request_cancel(id).await).await {
                Ok(true) => {
                    info!(study = id, "asked the server that runs the study to cancel it");
                    let bound = self.shared.cluster.as_ref().map_or(Duration::ZERO, |c| c.lease * 2) + CANCEL_WAIT;
                    tokio::spawn(await_final(store.clone(), id, bound, reply));
                    return;
                }
                Ok(false) => continue,
                Err(refused) => return drop(reply.send(Err(refused))),
            }
        }
        let _ = reply.send(Err(store_unavailable("the study kept changing state; try the cancel again")));
    }
}

/// How often a cancel of a study held by another server reads it again,
/// until its holder has stored it cancelled.
const CANCEL_POLL: Duration = Duration::from_millis(100);
/// How long a cancel waits for another server to store the study
/// cancelled, beyond two leases (the holder renews within one; a dead
/// holder's study is claimed after one, and stops at its first window).
const CANCEL_WAIT: Duration = Duration::from_secs(30);

fn cancel_status() -> Status {
    error::status(Code::Cancelled, reason::CANCELLED, "cancelled before it started")
}

fn cancelled_unstarted() -> Outcome {
    Outcome::Cancelled(error::to_rpc(&cancel_status()).encode_to_vec())
}

/// The refusal to cancel a study that has ended.
fn finished(row: &StudyRow) -> Status {
    error::status(
        Code::FailedPrecondition,
        reason::STUDY_FINISHED,
        format!("{} has already finished ({})", record::name(row.id), row.state.as_str_name()),
    )
}

/// Answers a cancel once the study's holder on another server has stored
/// its final state (or after `bound`: the cancel stays recorded for it).
async fn await_final(store: Arc<dyn Store>, id: StudyId, bound: Duration, reply: Reply<StudyRow>) {
    let deadline = Instant::now() + bound;
    loop {
        match store.get(id).await {
            Ok(Some(row)) if row.is_final() => return drop(reply.send(Ok(row))),
            Ok(Some(_)) => {}
            Ok(None) => return drop(reply.send(Err(not_found(id)))),
            Err(e) => return drop(reply.send(Err(store_failed(e)))),
        }
        if Instant::now() >= deadline {
            let message = format!(
                "{} is still running on another server after {} s; the cancel is recorded and it stops at its \
                 holder's next renewal",
                record::name(id),
                bound.as_secs()
            );
            return drop(reply.send(Err(Status::deadline_exceeded(message))));
        }
        tokio::time::sleep(CANCEL_POLL).await;
    }
}
