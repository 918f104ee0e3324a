//! What a running study tells its watchers as it happens.
//!
//! Each unfinished study has one broadcast channel. Its runner sends every
//! event only after the store has it, and never waits for a receiver: a
//! watcher that falls behind is told it lagged and catches up from the store
//! (see [`crate::follow`]), so a slow or vanished client never slows a study.
//! Payloads are behind `Arc` because every receiver gets its own clone.
//!
//! The check points of a study run until precise are not stored (on one
//! server), so the channel keeps those of the current run: a watcher that
//! subscribes after the first checks (a fast pilot ends before a client's
//! WatchStudy arrives) is sent them first, each once.

use std::sync::{Arc, Mutex, PoisonError};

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

pub type Receiver = tokio::sync::broadcast::Receiver<Event>;

/// One study's broadcast, with the check points its run has sent so far.
#[derive(Clone, Debug)]
pub struct Sender {
    events: tokio::sync::broadcast::Sender<Event>,
    checks: Arc<Mutex<Vec<Arc<v1::PrecisionCheck>>>>,
}

/// A watcher's receiver, and the check points sent before it subscribed.
#[derive(Debug)]
pub struct Subscription {
    pub events: Receiver,
    pub checks_so_far: Vec<Arc<v1::PrecisionCheck>>,
}

pub fn channel() -> Sender {
    Sender { events: tokio::sync::broadcast::channel(CAPACITY).0, checks: Arc::default() }
}

impl Sender {
    /// Sends `event` to every receiver there is (none is fine); a check point
    /// is also kept for the watchers still to come.
    pub fn send(&self, event: Event) {
        // The lock spans the keeping and the sending, as it spans a
        // subscription's copy and its subscribing: each check reaches a
        // watcher once, either in `checks_so_far` or on its receiver.
        let mut checks = self.checks.lock().unwrap_or_else(PoisonError::into_inner);
        if let Event::Check(check) = &event {
            checks.push(check.clone());
        }
        let _ = self.events.send(event);
    }

    /// Drops the check points kept so far: a new run of the study starts.
    pub fn forget_checks(&self) {
        self.checks.lock().unwrap_or_else(PoisonError::into_inner).clear();
    }

    pub fn subscribe(&self) -> Subscription {
        let checks = self.checks.lock().unwrap_or_else(PoisonError::into_inner);
        Subscription { events: self.events.subscribe(), checks_so_far: checks.clone() }
    }
}
