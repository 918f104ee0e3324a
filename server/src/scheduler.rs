//! Which queued study runs next.
//!
//! Order: higher priority first; among equal priorities the owners take
//! turns (the owner served least recently goes first), so one user's batch
//! of two hundred studies does not starve another user's single study; and
//! within an owner, the oldest study first. An owner at their running limit
//! is passed over, so their next study waits without holding up anyone
//! else's. This is pure bookkeeping with no
//! I/O, owned by the queue task, so it is tested on its own.

use std::collections::HashMap;

use crate::store::StudyId;

/// A queued study, as far as ordering is concerned.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// Ids grow with creation time, so the id is also the age.
    pub id: StudyId,
    pub owner: String,
    pub priority: i32,
    /// Samples × reported steps: what the per-owner work limit counts.
    pub sample_steps: u64,
}

#[derive(Debug, Default)]
pub struct Scheduler {
    queued: Vec<Entry>,
    /// The turn at which each owner last had a study started (absent: never).
    served: HashMap<String, u64>,
    turn: u64,
}

impl Scheduler {
    pub fn push(&mut self, entry: Entry) {
        self.queued.push(entry);
    }

    /// Takes `id` out of the queue; false if it was not queued.
    pub fn remove(&mut self, id: StudyId) -> bool {
        let before = self.queued.len();
        self.queued.retain(|e| e.id != id);
        self.queued.len() != before
    }

    pub fn contains(&self, id: StudyId) -> bool {
        self.queued.iter().any(|e| e.id == id)
    }

    /// Studies `owner` has waiting.
    pub fn queued_by(&self, owner: &str) -> usize {
        self.queued.iter().filter(|e| e.owner == owner).count()
    }

    /// Samples × steps of the studies `owner` has waiting.
    pub fn queued_sample_steps_by(&self, owner: &str) -> u64 {
        self.queued.iter().filter(|e| e.owner == owner).map(|e| e.sample_steps).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.queued.is_empty()
    }

    /// The next study to start among the owners `may_start` allows, taken
    /// out of the queue.
    pub fn pop(&mut self, may_start: impl Fn(&str) -> bool) -> Option<Entry> {
        let top = self.queued.iter().filter(|e| may_start(&e.owner)).map(|e| e.priority).max()?;
        let last_served = |owner: &str| self.served.get(owner).copied().unwrap_or(0);
        let index = self
            .queued
            .iter()
            .enumerate()
            .filter(|(_, e)| e.priority == top && may_start(&e.owner))
            .min_by_key(|(_, e)| (last_served(&e.owner), e.id))
            .map(|(i, _)| i)?;
        let entry = self.queued.remove(index);
        self.turn += 1;
        self.served.insert(entry.owner.clone(), self.turn);
        Some(entry)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn queue(entries: &[(StudyId, &str, i32)]) -> Scheduler {
        let mut s = Scheduler::default();
        for &(id, owner, priority) in entries {
            s.push(Entry { id, owner: owner.into(), priority, sample_steps: 10 });
        }
        s
    }

    fn order(s: &mut Scheduler) -> Vec<StudyId> {
        std::iter::from_fn(|| s.pop(|_| true).map(|e| e.id)).collect()
    }

    #[test]
    fn owners_take_turns_oldest_first() {
        let mut s = queue(&[(1, "ann", 0), (2, "ann", 0), (3, "ann", 0), (4, "bob", 0), (5, "cy", 0), (6, "bob", 0)]);
        assert_eq!(order(&mut s), vec![1, 4, 5, 2, 6, 3]);
    }

    #[test]
    fn a_late_single_study_runs_before_a_batch_continues() {
        let mut s = queue(&[(1, "ann", 0), (2, "ann", 0), (3, "ann", 0)]);
        assert_eq!(s.pop(|_| true).unwrap().id, 1);
        s.push(Entry { id: 4, owner: "bob".into(), priority: 0, sample_steps: 10 });
        assert_eq!(order(&mut s), vec![4, 2, 3]);
    }

    #[test]
    fn priority_comes_before_fair_share_and_age() {
        let mut s = queue(&[(1, "ann", 0), (2, "bob", 0), (3, "ann", 5), (4, "ann", 5), (5, "bob", -1)]);
        // ann's urgent studies first; then bob, who has waited without a turn.
        assert_eq!(order(&mut s), vec![3, 4, 2, 1, 5]);
    }

    #[test]
    fn removal_and_counts() {
        let mut s = queue(&[(1, "ann", 0), (2, "ann", 0), (3, "bob", 0)]);
        assert_eq!((s.queued_by("ann"), s.queued_by("bob"), s.queued_by("cy")), (2, 1, 0));
        assert_eq!((s.queued_sample_steps_by("ann"), s.queued_sample_steps_by("cy")), (20, 0));
        assert!(s.remove(1) && !s.remove(1) && !s.contains(1) && s.contains(2));
        assert_eq!(order(&mut s), vec![2, 3]);
        assert!(s.is_empty() && s.pop(|_| true).is_none());
    }

    #[test]
    fn an_owner_at_their_running_limit_is_passed_over_not_waited_for() {
        let mut s = queue(&[(1, "ann", 5), (2, "ann", 5), (3, "bob", 0)]);
        // ann may not start more: bob's lower priority study goes first.
        assert_eq!(s.pop(|owner| owner != "ann").unwrap().id, 3);
        assert!(s.pop(|owner| owner != "ann").is_none(), "ann's studies wait");
        assert_eq!(order(&mut s), vec![1, 2]);
    }
}
