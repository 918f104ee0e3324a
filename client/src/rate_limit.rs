//! Waiting out a server's rate limit: a refused request is sent again later.
//!
//! A server refuses an owner's requests beyond its rate with
//! RESOURCE_EXHAUSTED / `RATE_LIMITED`; such a request was never admitted,
//! so sending it again is safe, and a script that starts many runs at once
//! should see them all through rather than fail most of them. Each client
//! waits a jittered exponential backoff (so that the refused callers spread
//! out instead of coming back together), never less than the `RetryInfo`
//! delay the server sends, and gives up once the next wait would pass its
//! budget ([`Options::rate_limit_wait`](crate::client::Options)). Whoever
//! listens is told of every wait, so that a user knows why nothing happens.

use std::fmt;
use std::hash::{BuildHasher, RandomState};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rmuq_proto::error::{self, reason};
use tonic::Code;

/// The first backoff; it doubles with each refusal in a row.
pub const FIRST_DELAY: Duration = Duration::from_millis(100);
/// The longest backoff between two attempts.
pub const MAX_DELAY: Duration = Duration::from_secs(5);
/// How long a request is retried by default before its refusal is returned.
pub const DEFAULT_WAIT: Duration = Duration::from_secs(60);

/// One wait before a rate-limited request is sent again.
#[derive(Clone, Debug, PartialEq)]
pub struct Wait {
    /// How long this wait is.
    pub delay: Duration,
    /// The delay the server asked for (its `RetryInfo`), if it sent one.
    pub server_delay: Option<Duration>,
    /// Waited so far for this request, and the most it may wait.
    pub waited: Duration,
    pub budget: Duration,
    /// Refusals of this request so far.
    pub refusals: u32,
}

impl fmt::Display for Wait {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "the server limits this owner's request rate (RATE_LIMITED): waiting {:.2} s before retrying \
             (refusal {}, waited {:.1} s of at most {:.0} s)",
            self.delay.as_secs_f64(),
            self.refusals,
            self.waited.as_secs_f64(),
            self.budget.as_secs_f64()
        )
    }
}

/// What hears of a wait.
type Tell = dyn Fn(&Wait) + Send + Sync;

/// Who is told of each wait (the CLI prints it on stderr); cloned with the options.
#[derive(Clone, Default)]
pub struct Notice(Option<Arc<Tell>>);

impl Notice {
    pub fn new(tell: impl Fn(&Wait) + Send + Sync + 'static) -> Notice {
        Notice(Some(Arc::new(tell)))
    }

    pub fn tell(&self, wait: &Wait) {
        if let Some(tell) = &self.0 {
            tell(wait);
        }
    }
}

impl fmt::Debug for Notice {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(if self.0.is_some() { "Notice(told)" } else { "Notice(silent)" })
    }
}

/// Whether `status` is the server's rate-limit refusal.
pub fn rate_limited(status: &tonic::Status) -> bool {
    status.code() == Code::ResourceExhausted && error::reason_of(status).as_deref() == Some(reason::RATE_LIMITED)
}

/// The backoff of one request, from its first refusal on.
#[derive(Debug)]
pub struct Backoff {
    budget: Duration,
    started: Option<Instant>,
    refusals: u32,
}

impl Backoff {
    /// A request that may wait up to `budget` in all (zero: never retried).
    pub fn new(budget: Duration) -> Backoff {
        Backoff { budget, started: None, refusals: 0 }
    }

    /// The wait before sending again a request refused with `status`; `None`
    /// when the refusal is not the rate limit's or the wait would pass the budget.
    pub fn next(&mut self, status: &tonic::Status) -> Option<Wait> {
        if !rate_limited(status) {
            return None;
        }
        let waited = self.started.get_or_insert_with(Instant::now).elapsed();
        let server_delay = error::retry_delay(status);
        let delay = delay(self.refusals, server_delay, jitter());
        if waited + delay > self.budget {
            return None;
        }
        self.refusals += 1;
        Some(Wait { delay, server_delay, waited, budget: self.budget, refusals: self.refusals })
    }
}

/// The wait after `refusals` refusals in a row: [`FIRST_DELAY`] doubled per
/// refusal up to [`MAX_DELAY`], scaled by `jitter` (in [0, 1)) into its
/// upper half, and never less than the server's delay.
fn delay(refusals: u32, server_delay: Option<Duration>, jitter: f64) -> Duration {
    let backoff = FIRST_DELAY.saturating_mul(1 << refusals.min(16)).min(MAX_DELAY);
    let jittered = backoff.mul_f64(0.5 + 0.5 * jitter.clamp(0.0, 1.0));
    jittered.max(server_delay.unwrap_or_default())
}

/// A number in [0, 1) that differs between calls and processes: std's
/// hasher keys are random per process and advance per instance.
fn jitter() -> f64 {
    let bits = RandomState::new().hash_one(Instant::now());
    (bits >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use tonic_types::{ErrorDetails, StatusExt};

    use super::*;

    fn refusal(retry: Option<Duration>) -> tonic::Status {
        let mut details = ErrorDetails::with_error_info(reason::RATE_LIMITED, error::DOMAIN, HashMap::new());
        if let Some(retry) = retry {
            details.set_retry_info(Some(retry));
        }
        tonic::Status::with_error_details(Code::ResourceExhausted, "slow down", details)
    }

    fn near(a: Duration, b: Duration) -> bool {
        a.abs_diff(b) < Duration::from_micros(1)
    }

    #[test]
    fn the_backoff_doubles_within_its_jitter_up_to_the_cap() {
        assert!(near(delay(0, None, 0.0), Duration::from_millis(50)));
        assert!(delay(0, None, 0.999) < Duration::from_millis(100));
        assert!(near(delay(3, None, 0.0), Duration::from_millis(400)));
        assert!(near(delay(30, None, 0.0), MAX_DELAY / 2));
        assert!(delay(30, None, 0.999) <= MAX_DELAY);
    }

    #[test]
    fn the_servers_delay_is_the_least_wait() {
        assert_eq!(delay(0, Some(Duration::from_secs(2)), 0.5), Duration::from_secs(2));
        let mut backoff = Backoff::new(DEFAULT_WAIT);
        let wait = backoff.next(&refusal(Some(Duration::from_millis(700)))).unwrap();
        assert_eq!(wait.delay, Duration::from_millis(700));
        assert_eq!(wait.server_delay, Some(Duration::from_millis(700)));
        assert_eq!(wait.refusals, 1);
    }

    #[test]
    fn only_the_rate_limit_is_waited_out_and_only_within_the_budget() {
        let mut backoff = Backoff::new(DEFAULT_WAIT);
        let full = error::status(Code::ResourceExhausted, reason::QUEUE_FULL, "too many queued");
        assert_eq!(backoff.next(&full), None);
        assert_eq!(backoff.next(&tonic::Status::resource_exhausted("no reason")), None);
        assert_eq!(Backoff::new(Duration::ZERO).next(&refusal(None)), None);
        let mut short = Backoff::new(Duration::from_secs(1));
        assert!(short.next(&refusal(None)).is_some());
        assert_eq!(short.next(&refusal(Some(Duration::from_secs(2)))), None, "a wait past the budget gives up");
    }

    #[test]
    fn the_jitter_spreads() {
        let draws: Vec<f64> = (0..64).map(|_| jitter()).collect();
        assert!(draws.iter().all(|j| (0.0..1.0).contains(j)));
        let mean = draws.iter().sum::<f64>() / 64.0;
        assert!((0.25..0.75).contains(&mean), "{draws:?}");
    }
}
