//! What a running study tells its watchers as it happens.
//!
//! Each unfinished study has one broadcast channel. Its runner sends every
//! event only after the store has it, and never waits for a receiver: a
//! watcher that falls behind is told it lagged and catches up from the store
//! (see [`crate::follow`]), so a slow or vanished client never slows a study.
//! Payloads are behind `Arc` because every receiver gets its own clone.

use std::sync::Arc;

use rmuq_proto::v1;

use crate::store::Nanos;
use tonic_types::pb::Status as RpcStatus;

/// Events kept for a slow receiver before it lags and falls back to the store.
pub const CAPACITY: usize = 64;

#[derive(Clone, Debug)]
pub enum Event {
    /// A stored window, and when the engine finished it.
    Window(Arc<v1::Window>, Nanos),
    /// Steps recomputed by a rerun that were already stored.
    Progress(v1::Progress),
    /// A stored state change.
    State(v1::StateChange),
    /// The last event of a SUCCEEDED study.
    Summary(Arc<v1::Summary>),
    /// The last event of a FAILED or CANCELLED study.
    Error(Arc<RpcStatus>),
    /// A study run until precise: a window of its pilot, never stored (a preview).
    Pilot(Arc<v1::Window>),
    /// A study run until precise: what a check point found, never stored.
    Check(Arc<v1::PrecisionCheck>),
}

pub type Sender = tokio::sync::broadcast::Sender<Event>;
pub type Receiver = tokio::sync::broadcast::Receiver<Event>;

pub fn channel() -> Sender {
    tokio::sync::broadcast::channel(CAPACITY).0
}
