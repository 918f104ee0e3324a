//! What one server accepts, so that a shared machine stays usable.
//!
//! Study sizes go to [`rmuq::validate`] (the one place study rules live), so
//! an oversized study is refused like any other invalid field, by name. The
//! others are the server's own: a cap on queued studies per owner keeps one
//! runaway loop from filling the database, a cap on watch streams bounds the
//! memory and tasks the server spends on clients, and the message cap bounds
//! what one request can make the server allocate.
//!
//! The per-owner limits keep one user from taking a shared server: how many
//! of their studies run at once (the rest wait, without holding up other
//! owners), how much work they may have queued (samples times steps, the
//! engine's unit of cost), and how high a priority they may ask for (raised
//! priorities are for admins, who are exempt).

use serde::Deserialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Largest request or response message, bytes.
    pub max_message_bytes: usize,
    /// Largest `samples` (and calibration `samples`) per study.
    pub max_samples: u64,
    /// Largest number of time steps per study.
    pub max_steps: u64,
    /// Queued (not yet running) studies per owner.
    pub max_queued_per_owner: usize,
    /// Open WatchStudy streams, all clients together.
    pub max_watchers: usize,
    /// Studies of one owner running at once (0: only `max_running` bounds them).
    pub max_running_per_owner: usize,
    /// Samples × reported steps of one owner's queued studies, summed.
    pub max_queued_sample_steps_per_owner: u64,
    /// Highest `priority` a non-admin may ask for.
    pub max_priority: i32,
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            max_message_bytes: 4 << 20,
            max_samples: 100_000,
            max_steps: 1_000_000,
            max_queued_per_owner: 1_000,
            max_watchers: 1_024,
            max_running_per_owner: 0,
            max_queued_sample_steps_per_owner: 1_000_000_000_000,
            max_priority: 0,
        }
    }
}

impl Limits {
    /// The limits validation enforces.
    pub fn study(&self) -> rmuq::Limits {
        rmuq::Limits { max_samples: self.max_samples, max_steps: self.max_steps }
    }
}
