//! What one server accepts, so that a shared machine stays usable.
//!
//! Study sizes go to [`rmuq::validate`] (the one place study rules live), so
//! an oversized study is refused like any other invalid field, by name. The
//! others are the server's own: a cap on queued studies per owner keeps one
//! runaway loop from filling the database, a cap on watch streams bounds the
//! memory and tasks the server spends on clients, and the message cap bounds
//! what one request can make the server allocate. The encoded study is
//! bounded too, at most a quarter of a message: a finished record carries it
//! twice (the study and its summary's copy), and a listing page of records
//! is cut by bytes so that one page always fits in a message.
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
    /// Most shards one uncertain series of a study is split into on a
    /// database that several servers share (`samples / shard_samples`,
    /// rounded up): each shard is a row to claim and a set of rows of
    /// values per window.
    pub max_shards: u64,
    /// Queued (not yet running) studies per owner.
    pub max_queued_per_owner: usize,
    /// Open WatchStudy streams, all clients together.
    pub max_watchers: usize,
    /// Largest encoded `rmuq.v1.Study`, bytes (and never above a quarter of
    /// `max_message_bytes`).
    pub max_study_bytes: usize,
    /// Studies of one owner running at once (0: only `max_running` bounds them).
    pub max_running_per_owner: usize,
    /// Samples × reported steps of one owner's queued studies, summed.
    pub max_queued_sample_steps_per_owner: u64,
    /// Highest `priority` a non-admin may ask for.
    pub max_priority: i32,
}

/// The smallest `max_message_bytes` a server takes: room for the largest
/// step of statistics and a record of an ordinary study.
pub const MIN_MESSAGE_BYTES: usize = 64 << 10;

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            max_message_bytes: 4 << 20,
            max_samples: 100_000,
            max_steps: 1_000_000,
            max_shards: 1_000,
            max_queued_per_owner: 1_000,
            max_watchers: 1_024,
            max_study_bytes: 256 << 10,
            max_running_per_owner: 0,
            max_queued_sample_steps_per_owner: 1_000_000_000_000,
            max_priority: 0,
        }
    }
}

impl Limits {
    /// The largest encoded study accepted: `max_study_bytes`, within a quarter of a message.
    pub fn study_bytes(&self) -> usize {
        self.max_study_bytes.min(self.max_message_bytes / 4)
    }

    /// Refuses settings a server cannot work with, naming the setting.
    pub fn check(&self) -> Result<(), String> {
        if self.max_message_bytes < MIN_MESSAGE_BYTES {
            return Err(format!(
                "max_message_bytes must be at least {MIN_MESSAGE_BYTES} (got {})",
                self.max_message_bytes
            ));
        }
        Ok(())
    }

    /// The limits validation enforces.
    pub fn study(&self) -> rmuq::Limits {
        rmuq::Limits { max_samples: self.max_samples, max_steps: self.max_steps, max_shards: self.max_shards }
    }
}
