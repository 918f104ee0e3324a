//! How the queue lives through a failing store.
//!
//! A full disk, an I/O error or a database that stays busy is usually
//! temporary, and the person who frees the space expects the queue to go on
//! by itself. So a study whose run fails on the store is not lost and not
//! left RUNNING: it is held (its stored windows stay, and its rerun checks
//! them as after a restart), no new study starts, and the queue probes the
//! store with a growing delay. When a probe write succeeds, the held studies
//! go back in the queue in their old order. A study that has been held for
//! longer than the retry period (`--store-retry-for`, counted from its first
//! store failure) fails with the store's error instead, so that a store that
//! never heals does not keep studies waiting forever.

use std::time::Duration;

use tokio::time::Instant;

/// The first wait before probing a failing store.
pub const FIRST_DELAY: Duration = Duration::from_millis(250);
/// The longest wait between two probes.
pub const MAX_DELAY: Duration = Duration::from_secs(30);
/// How long a study is retried before it fails with the store's error.
pub const DEFAULT_RETRY_FOR: Duration = Duration::from_secs(10 * 60);

/// Waits between probes: doubling from [`FIRST_DELAY`] up to [`MAX_DELAY`].
#[derive(Debug)]
pub struct Backoff {
    next: Duration,
}

impl Default for Backoff {
    fn default() -> Backoff {
        Backoff { next: FIRST_DELAY }
    }
}

impl Backoff {
    /// The next wait; each call doubles the one after.
    pub fn wait(&mut self) -> Duration {
        let delay = self.next;
        self.next = (self.next * 2).min(MAX_DELAY);
        delay
    }

    pub fn reset(&mut self) {
        self.next = FIRST_DELAY;
    }
}

/// A study that failed on the store and has not ended since.
#[derive(Clone, Debug)]
pub struct Failing {
    /// Its first store failure.
    pub since: Instant,
    /// The last store error, which it fails with if the store never heals.
    pub error: String,
    /// The fence of its last run: what its later writes are made under.
    pub fence: crate::store::Fence,
}

impl Failing {
    /// Whether it has waited past the retry period.
    pub fn expired(&self, now: Instant, retry_for: Duration) -> bool {
        now.duration_since(self.since) >= retry_for
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_backoff_doubles_up_to_its_cap_and_resets() {
        let mut b = Backoff::default();
        let waits: Vec<Duration> = (0..10).map(|_| b.wait()).collect();
        assert_eq!(waits[0], FIRST_DELAY);
        assert_eq!(waits[1], FIRST_DELAY * 2);
        assert!(waits.windows(2).all(|w| w[1] >= w[0]));
        assert_eq!(*waits.last().unwrap(), MAX_DELAY);
        b.reset();
        assert_eq!(b.wait(), FIRST_DELAY);
    }

    #[test]
    fn a_held_study_expires_after_the_retry_period() {
        let since = Instant::now();
        let held = Failing { since, error: "full".into(), fence: crate::store::Fence::Queued };
        assert!(!held.expired(since + Duration::from_secs(59), Duration::from_secs(60)));
        assert!(held.expired(since + Duration::from_secs(60), Duration::from_secs(60)));
    }
}
