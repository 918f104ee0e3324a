//! What a store shared by several servers adds: the queue itself.
//!
//! With one server per database the queue lives in that server's memory
//! ([`crate::scheduler`]) and the store only keeps it. Several servers on
//! one PostgreSQL cannot each keep their own: a study created on one must
//! be run by whichever has a free slot, exactly once at a time, in the same
//! order and under the same per-owner limits as on one server. So the
//! database becomes the queue. A server *claims* the next study in one
//! transaction (the same order as the scheduler: priority, then the owner
//! served least recently, then age), which makes it RUNNING under a
//! **lease** that the holder renews and increments its attempt number, the
//! [`super::Fence`] of every write of that run. A server that dies or loses
//! the network stops renewing; once the lease has expired another server
//! claims the study, reruns it from step 0 (the stored windows are checked
//! byte for byte, as after a restart) and the old holder's late writes are
//! refused. Lease times are the database's clock, never a server's, so
//! servers whose clocks disagree still agree on who holds what.

use std::time::Duration;

use super::{Nanos, StoreFuture, StudyId, StudyRow};

/// What a server asks for when it has a free slot.
#[derive(Clone, Debug)]
pub struct ClaimRequest {
    /// The claiming server's name, kept with the study while it holds it.
    pub server: String,
    /// How long the claim lasts unless renewed.
    pub lease: Duration,
    /// Studies of one owner running at once on all servers together (0: no limit).
    pub max_running_per_owner: usize,
    /// The start time recorded with the study.
    pub time: Nanos,
}

/// A study claimed to run.
#[derive(Clone, Debug)]
pub struct Claimed {
    /// RUNNING, with `attempts` the new attempt (the run's fence).
    pub row: StudyRow,
    /// It was running under a lease that had run out: its holder is gone.
    pub taken_over: bool,
}

/// A renewal's answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Renewal {
    /// Someone asked (on any server) to cancel the study.
    pub cancel_requested: bool,
}

/// The queue of a store shared by several servers.
pub trait Claims: Send + Sync {
    /// Claims the next study to run: a QUEUED one, or a RUNNING one whose
    /// lease has expired (its holder is gone), skipping owners at their
    /// running limit; `None` when nothing is waiting.
    fn claim<'a>(&'a self, request: &'a ClaimRequest) -> StoreFuture<'a, Option<Claimed>>;
    /// Extends the lease of the run of `attempt`; [`super::StoreError::Fenced`]
    /// once that run no longer holds the study.
    fn renew(&self, id: StudyId, attempt: u32, lease: Duration) -> StoreFuture<'_, Renewal>;
    /// Asks the holder of a RUNNING study to cancel it (it learns at its
    /// next renewal, or its successor at the first); false if the study is
    /// not running.
    fn request_cancel(&self, id: StudyId) -> StoreFuture<'_, bool>;
    /// Puts the RUNNING studies held under the name `server` back in the
    /// queue, whatever their leases: what a server restarted under the
    /// same name held before it stopped. Returns their ids.
    fn release_held_by<'a>(&'a self, server: &'a str) -> StoreFuture<'a, Vec<StudyId>>;
    /// The number and the summed samples × steps of `owner`'s QUEUED studies.
    fn queued_by<'a>(&'a self, owner: &'a str) -> StoreFuture<'a, (usize, u64)>;
}
