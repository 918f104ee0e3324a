//! Admission: whether a created study, or an evaluation's batch of them,
//! may join the queue under its owner's limits, and its queuing.

use rmuq_proto::error::{self, reason};
use tonic::{Code, Status};
use tracing::info;

use super::Queue;
use crate::live;
use crate::record;
use crate::scheduler::Entry;
use crate::status::shutting_down;
use crate::store::{NewStudy, StudyRow};

impl Queue {
    /// The number and the samples × steps of `owner`'s waiting studies:
    /// the database's on a shared store, else this queue's (held ones too).
    pub(super) async fn queued_of(&mut self, owner: &str) -> Result<(usize, u64), Status> {
        let shared = self.shared.clone();
        if let Some(claims) = shared.store.claims() {
            return self.stored(claims.queued_by(owner).await).await;
        }
        let count = self.scheduler.queued_by(owner) + self.held.iter().filter(|e| e.owner == owner).count();
        Ok((count, self.scheduler.queued_sample_steps_by(owner)))
    }

    pub(super) async fn create(&mut self, new: NewStudy) -> Result<StudyRow, Status> {
        if self.stopping {
            return Err(shutting_down());
        }
        let store = self.shared.store.clone();
        let earlier = match new.request_id.is_empty() {
            true => None,
            false => self.stored(store.by_request_id(&new.owner, &new.request_id).await).await?,
        };
        if let Some(row) = earlier {
            if row.priority == new.priority && row.spec == new.spec {
                return Ok(row);
            }
            return Err(error::status(
                Code::AlreadyExists,
                reason::REQUEST_ID_REUSED,
                format!(
                    "request_id {:?} was already used for {} with a different request",
                    new.request_id,
                    record::name(row.id)
                ),
            ));
        }
        let limit = self.shared.limits.max_queued_per_owner;
        let (count, queued) = self.queued_of(&new.owner).await?;
        if count >= limit {
            return Err(error::status(
                Code::ResourceExhausted,
                reason::QUEUE_FULL,
                format!("owner {:?} already has {limit} queued studies (the limit); wait for some to start", new.owner),
            ));
        }
        let work = self.shared.limits.max_queued_sample_steps_per_owner;
        let sample_steps = new.sample_steps;
        if sample_steps > work {
            // Waiting would not help: say what to change instead.
            return Err(error::status(
                Code::ResourceExhausted,
                reason::OWNER_LIMIT,
                format!(
                    "this study is {sample_steps} sample-steps (samples × reported steps), more than \
                     max_queued_sample_steps_per_owner = {work} lets one owner queue; use fewer samples or steps"
                ),
            ));
        }
        if queued.saturating_add(sample_steps) > work {
            return Err(error::status(
                Code::ResourceExhausted,
                reason::OWNER_LIMIT,
                format!(
                    "owner {:?} has {queued} sample-steps queued and this study adds {sample_steps}, over \
                     max_queued_sample_steps_per_owner = {work}; wait for some to start",
                    new.owner
                ),
            ));
        }
        let row = self.stored(store.insert(new).await).await?;
        info!(study = row.id, owner = %row.owner, priority = row.priority, "queued");
        if self.is_shared() {
            self.claim_soon();
        } else {
            self.live.insert(row.id, live::channel());
            self.scheduler.push(Entry { id: row.id, owner: row.owner.clone(), priority: row.priority, sample_steps });
        }
        Ok(row)
    }

    /// A batch is admitted only if the owner's limits take all of it (those
    /// already created under their request id count as done), so a refusal
    /// queues nothing. A store failure part way leaves the earlier studies
    /// queued; a repeat with the same request id returns them and creates
    /// the rest.
    pub(super) async fn create_batch(&mut self, batch: Vec<NewStudy>) -> Result<Vec<StudyRow>, Status> {
        let Some(first) = batch.first() else { return Ok(Vec::new()) };
        let owner = first.owner.clone();
        let store = self.shared.store.clone();
        let (mut count, mut work) = (0usize, 0u64);
        for new in &batch {
            let earlier = match new.request_id.is_empty() {
                true => None,
                false => self.stored(store.by_request_id(&new.owner, &new.request_id).await).await?,
            };
            if earlier.is_none() {
                count += 1;
                work = work.saturating_add(new.sample_steps);
            }
        }
        let limit = self.shared.limits.max_queued_per_owner;
        let (queued, queued_work) = self.queued_of(&owner).await?;
        if queued + count > limit {
            return Err(error::status(
                Code::ResourceExhausted,
                reason::QUEUE_FULL,
                format!(
                    "owner {owner:?} has {queued} queued studies and this evaluation adds {count}, over the limit of \
                     {limit} (max_queued_per_owner); wait for some to start"
                ),
            ));
        }
        let most = self.shared.limits.max_queued_sample_steps_per_owner;
        if queued_work.saturating_add(work) > most {
            return Err(error::status(
                Code::ResourceExhausted,
                reason::OWNER_LIMIT,
                format!(
                    "owner {owner:?} has {queued_work} sample-steps queued and this evaluation adds {work}, over \
                     max_queued_sample_steps_per_owner = {most}; wait for some to start"
                ),
            ));
        }
        let mut rows = Vec::with_capacity(batch.len());
        for new in batch {
            rows.push(self.create(new).await?);
        }
        Ok(rows)
    }
}
