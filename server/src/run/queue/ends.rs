//! The ends of runs: what the queue does when a runner reports that its
//! study stopped, and how a study that never ran is ended.

use std::sync::Arc;

use rmuq_proto::error;
use rmuq_proto::v1;
use tonic::Status;
use tracing::warn;

use super::{Queue, Running};
use crate::live::Event;
use crate::record::{self, now};
use crate::run::runner::Ended;
use crate::status::{not_found, shutting_down};
use crate::store::{Fence, Nanos, Outcome, StoreError, StudyId};

impl Queue {
    pub(super) async fn finished(&mut self, id: StudyId, ended: Ended) {
        let Some(run) = self.running.remove(&id) else { return };
        self.claim_soon();
        if self.is_shared() && !matches!(ended, Ended::Final) {
            self.finished_elsewhere(run, ended).await;
        } else {
            self.finished_here(run, ended).await;
        }
        if self.stopping && self.running.is_empty() {
            for tx in self.stopped.drain(..) {
                let _ = tx.send(());
            }
        }
    }

    /// A run that ended with its study still this server's to keep: final,
    /// requeued for the next start, or held for a failing store.
    pub(super) async fn finished_here(&mut self, run: Running, ended: Ended) {
        let id = run.entry.id;
        match ended {
            // With one server a run is fenced only if its study's row went
            // away under it (removed from the database by hand): nothing
            // more to run, as for a final state.
            Ended::Final | Ended::Lost => {
                self.failing.remove(&id);
                self.live.remove(&id);
                if !run.waiters.is_empty() {
                    let store = self.shared.store.clone();
                    let row = self.stored(store.get(id).await).await;
                    for waiter in run.waiters {
                        let _ = waiter.send(row.clone().and_then(|row| row.ok_or_else(|| not_found(id))));
                    }
                }
            }
            // It keeps its broadcast for the next start.
            Ended::Requeued => {
                for waiter in run.waiters {
                    let _ = waiter.send(Err(shutting_down()));
                }
            }
            Ended::StoreFailed(e, fence) => self.hold(run, e, fence).await,
        }
    }

    /// On a shared store, a run that stopped without a final state: the
    /// study is the database's again (requeued, taken over, or waiting for
    /// the store), so it loses its broadcast here; watchers follow it from
    /// the store, and cancels wait for whoever runs it next.
    pub(super) async fn finished_elsewhere(&mut self, run: Running, ended: Ended) {
        let id = run.entry.id;
        self.live.remove(&id);
        if let Ended::StoreFailed(e, fence) = ended {
            warn!(study = id, error = %e, "the store failed during the run: the study goes back once it heals");
            self.store_failing().await;
            self.released.push((id, fence));
        }
        for waiter in run.waiters {
            if self.stopping {
                let _ = waiter.send(Err(shutting_down()));
            } else {
                self.cancel_elsewhere(id, waiter).await;
            }
        }
    }

    /// Stores the final state of a study that is not running, takes it out
    /// of the queue and tells its watchers.
    pub(super) async fn end_unstarted(
        &mut self,
        id: StudyId,
        fence: Fence,
        outcome: Outcome,
        status: &Status,
    ) -> Result<(), StoreError> {
        let state = outcome.state();
        let time: Nanos = now();
        self.shared.store.finish(id, fence, outcome, time).await?;
        self.scheduler.remove(id);
        self.held.retain(|e| e.id != id);
        self.failing.remove(&id);
        if let Some(events) = self.live.remove(&id) {
            events.send(Event::State(v1::StateChange { state: state as i32, time: Some(record::timestamp(time)) }));
            events.send(Event::Error(Arc::new(error::to_rpc(status))));
        }
        Ok(())
    }
}
