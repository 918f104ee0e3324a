//! The run path: how a study queued on this server comes to run, runs on
//! the engine, and ends.
//!
//! From the bottom up, each file importing only those above it in this list:
//! - [`engine`]: the engine bridge, the core's engine on a thread of its
//!   own with its windows sent back over a channel;
//! - [`split`]: whether a study runs split over the servers of a shared
//!   store, and the list of its parts;
//! - [`merge`]: the merge of a split study's parts, which stands in for the
//!   engine of a study run whole;
//! - [`part`]: the part worker, which runs the parts of split studies;
//! - [`runner`]: one study's run, from its start to how it ends;
//! - [`queue`]: the one task that owns which studies wait and which run,
//!   starting a runner for each.
//!
//! What they all read, the server's store, pool, limits and flags, is
//! [`Shared`], here.

pub mod engine;
pub mod merge;
pub mod part;
pub mod queue;
pub mod runner;
pub mod split;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use crate::lease::Cluster;
use crate::limits::Limits;
use crate::metrics::Metrics;
use crate::store::Store;
use crate::throughput::Throughput;

/// What the queue and the runners share.
pub struct Shared {
    pub store: Arc<dyn Store>,
    /// The engine's workers, shared by every running study.
    pub pool: Arc<rayon::ThreadPool>,
    pub limits: Limits,
    /// Set once a shutdown began: a cancelled engine then means "requeue".
    pub stopping: AtomicBool,
    /// Set when the store is shared with other servers: studies are then
    /// claimed from it with leases.
    pub cluster: Option<Cluster>,
    pub metrics: Arc<Metrics>,
    /// Sample-steps per second of the runs that succeeded last.
    pub throughput: Arc<Throughput>,
}
