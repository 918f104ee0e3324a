//! What a store shared by several servers adds for one study split over
//! them: its parts (docs/server.md, "One study across servers").
//!
//! The server that claimed a study whose samples exceed its `shard_samples`
//! does not run it: it *splits* it into the parts of
//! [`rmuq::engine::parts`] and merges their windows as they arrive. Every
//! server (that one too) claims parts with a free slot, under a lease it
//! renews and an attempt that fences its writes, exactly as studies are
//! claimed ([`super::claims`]). A part's windows are stored unreduced until
//! the study ends; the study's final write removes its parts, so a part
//! still running anywhere is fenced at its next write.

use std::time::Duration;

use super::{Fence, StoreFuture, StudyId};

/// A part claimed to run.
#[derive(Clone, Debug)]
pub struct PartClaim {
    pub study: StudyId,
    /// The index in the study's split.
    pub part: u32,
    /// The run's fence.
    pub attempt: u32,
    /// The study, an encoded `rmuq.v1.Study`.
    pub spec: Vec<u8>,
    /// A random-matrix part's dispersions (`rmuq.v1.PartSigmas`), from part 0.
    pub sigmas: Option<Vec<u8>>,
}

/// The parts of the studies that servers split between them.
pub trait Parts: Send + Sync {
    /// Records `parts` of study `id`, each an index in the study's split
    /// (part 0 is the nominal part) and whether it waits for part 0's
    /// dispersions. Parts recorded before (by a holder that has since gone,
    /// or an earlier stage of a study run until precise) stay as they are.
    fn split<'a>(&'a self, id: StudyId, parts: &'a [(u32, bool)]) -> StoreFuture<'a, ()>;
    /// Claims the next part to run, of an unfinished study (the highest
    /// priority, then the oldest, then the lowest index): one nobody holds,
    /// or whose holder's lease has run out; `None` when there is none.
    fn claim_part<'a>(&'a self, server: &'a str, lease: Duration) -> StoreFuture<'a, Option<PartClaim>>;
    /// Extends the lease of a part's run; [`super::StoreError::Fenced`] once
    /// that run no longer holds it (taken over, or its study has ended).
    fn renew_part(&self, id: StudyId, part: u32, attempt: u32, lease: Duration) -> StoreFuture<'_, ()>;
    /// Stores window `index` of a part's run, fenced like a renewal. A
    /// window an earlier run of the part stored stays as it is: a part is
    /// deterministic, so the two are the same.
    fn put_part_window(&self, id: StudyId, part: u32, attempt: u32, index: u32, body: Vec<u8>) -> StoreFuture<'_, ()>;
    /// Marks a part's run done, with part 0's dispersions; fenced.
    fn finish_part(&self, id: StudyId, part: u32, attempt: u32, sigmas: Option<Vec<u8>>) -> StoreFuture<'_, ()>;
    /// Gives a part back to be claimed at once (its server stops); fenced.
    fn release_part(&self, id: StudyId, part: u32, attempt: u32) -> StoreFuture<'_, ()>;
    /// How many of `parts` of study `id` have stored window `index`.
    fn part_windows_stored<'a>(&'a self, id: StudyId, index: u32, parts: &'a [u32]) -> StoreFuture<'a, u32>;
    /// Records the last check point of study `id`, run until precise (an
    /// encoded `rmuq.v1.PrecisionCheck`), fenced by its run: the other
    /// servers' watchers read it ([`Parts::last_check`]).
    fn put_check(&self, id: StudyId, fence: Fence, body: Vec<u8>) -> StoreFuture<'_, ()>;
    /// The last check point its holder recorded for study `id`, if any.
    fn last_check(&self, id: StudyId) -> StoreFuture<'_, Option<Vec<u8>>>;
    /// Window `index` of each of `parts` of study `id` that has stored it, in part order.
    fn part_windows<'a>(&'a self, id: StudyId, index: u32, parts: &'a [u32]) -> StoreFuture<'a, Vec<(u32, Vec<u8>)>>;
}
