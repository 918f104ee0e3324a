//! Recovery from a failing store: studies held until it heals, the probes
//! that find out when it does, and the end of those held too long.

use prost::Message;
use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use tokio::time::Instant;
use tonic::{Code, Status};
use tracing::{info, warn};

use super::{Queue, Running};
use crate::live::Event;
use crate::record::{self, now};
use crate::retry::Failing;
use crate::status::{store_failed, store_unavailable};
use crate::store::{Fence, Outcome, StoreError, StudyId};

impl Queue {
    /// Holds a study whose run failed on the store until the store heals.
    pub(super) async fn hold(&mut self, run: Running, e: StoreError, fence: Fence) {
        let id = run.entry.id;
        let error = e.to_string();
        warn!(study = id, error = %error, "the store failed during the run: the study waits for it");
        self.store_failing().await;
        let failing =
            self.failing.entry(id).or_insert_with(|| Failing { since: Instant::now(), error: String::new(), fence });
        failing.error = error;
        failing.fence = fence;
        for waiter in run.waiters {
            let _ = waiter.send(Err(store_unavailable(&failing.error)));
        }
        if self.stopping {
            // Stored as RUNNING, it is requeued at the next start.
            return;
        }
        // An update in place, which a full disk usually still takes; if not,
        // the next start stores it (a restart requeues RUNNING studies too).
        if let Err(e) = self.shared.store.requeue(id, fence).await {
            warn!(study = id, error = %e, "could not store the held study as queued");
        }
        if let Some(events) = self.live.get(&id) {
            events.send(Event::State(v1::StateChange {
                state: State::Queued as i32,
                time: Some(record::timestamp(now())),
            }));
        }
        self.held.push(run.entry);
    }

    /// `result`, with a store error also marking the store as failing.
    pub(super) async fn stored<T>(&mut self, result: Result<T, StoreError>) -> Result<T, Status> {
        match result {
            Ok(value) => Ok(value),
            Err(e) => Err(self.refused(e).await),
        }
    }

    /// The refusal a store error causes; the store is marked as failing.
    pub(super) async fn refused(&mut self, e: StoreError) -> Status {
        self.store_failing().await;
        store_failed(e)
    }

    /// Stops starting studies, reports NOT_SERVING and schedules a probe.
    pub(super) async fn store_failing(&mut self) {
        if self.store_ok {
            warn!("the store is failing: no study starts until it takes writes again");
            self.store_ok = false;
            self.health.set(false).await;
        }
        if self.probe_at.is_none() {
            self.probe_at = Some(Instant::now() + self.backoff.wait());
        }
    }

    /// Fails the studies held past the retry period, then asks the store
    /// whether it takes writes; if it does, the held studies go back in the
    /// queue, else the next probe waits longer.
    pub(super) async fn probe(&mut self) {
        self.probe_at = None;
        self.give_up_expired().await;
        match self.shared.store.probe().await {
            Ok(()) => {
                info!(held = self.held.len(), "the store takes writes again: held studies go back in the queue");
                self.store_ok = true;
                self.backoff.reset();
                if !self.stopping {
                    self.health.set(true).await;
                }
                for entry in self.held.drain(..) {
                    self.scheduler.push(entry);
                }
                self.give_back_released().await;
                self.claim_soon();
            }
            Err(e) => {
                warn!(error = %e, held = self.held.len(), "the store still fails");
                self.probe_at = Some(Instant::now() + self.backoff.wait());
            }
        }
    }

    pub(super) async fn give_up_expired(&mut self) {
        let now = Instant::now();
        let expired: Vec<StudyId> = self
            .held
            .iter()
            .filter(|e| self.failing.get(&e.id).is_some_and(|f| f.expired(now, self.retry_for)))
            .map(|e| e.id)
            .collect();
        for id in expired {
            let message = format!(
                "the study store failed for longer than the retry period ({} s): {}",
                self.retry_for.as_secs_f64(),
                self.failing[&id].error
            );
            let status = error::status(Code::Internal, reason::STORE_FAILED, message);
            let (fence, outcome) = (self.failing[&id].fence, Outcome::Failed(error::to_rpc(&status).encode_to_vec()));
            match self.end_unstarted(id, fence, outcome, &status).await {
                Ok(()) => warn!(study = id, "failed: the store did not heal within the retry period"),
                // Still held: the next probe tries again.
                Err(e) => self.failing.get_mut(&id).into_iter().for_each(|f| f.error = e.to_string()),
            }
        }
    }

    /// On a shared store that healed: the studies whose runs failed on it
    /// go back to the queue now rather than when their leases run out. One
    /// that another server has taken over meanwhile is fenced: nothing to do.
    pub(super) async fn give_back_released(&mut self) {
        for (id, fence) in std::mem::take(&mut self.released) {
            match self.shared.store.requeue(id, fence).await {
                Ok(()) => info!(study = id, "back in the queue after the store healed"),
                Err(StoreError::Fenced(_)) => {}
                Err(e) => warn!(study = id, error = %e, "could not requeue; its lease runs out instead"),
            }
        }
    }
}
