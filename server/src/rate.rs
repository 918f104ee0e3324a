//! The per-owner request rate limit: one token bucket per owner.
//!
//! A loop that polls `GetStudy` as fast as it can should slow itself down,
//! not every other user's calls. Each owner's bucket holds up to `burst`
//! requests and refills at `rate` per second; a request finding it empty is
//! refused with RESOURCE_EXHAUSTED naming the rate, and costs the server one
//! map lookup. The refusal carries a `google.rpc.RetryInfo` detail, the time
//! until the bucket holds a request again, so that a client waits that long
//! rather than guess. The map forgets full buckets now and then, so owners
//! who stopped calling take no memory.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rmuq_proto::error::{DOMAIN, reason};
use tonic::{Code, Status};
use tonic_types::{ErrorDetails, StatusExt};

use crate::metrics::Metrics;

pub struct RateLimit {
    /// Requests per second (0: no limit).
    rate: f64,
    burst: f64,
    buckets: Mutex<HashMap<String, Bucket>>,
    /// Where admitted and refused requests are counted (`/metrics`).
    metrics: Option<Arc<Metrics>>,
}

#[derive(Clone, Copy)]
struct Bucket {
    tokens: f64,
    at: Instant,
}

/// Buckets kept before the full ones are swept out.
const SWEEP_AT: usize = 4_096;

impl RateLimit {
    pub fn new(rate: f64, burst: f64) -> RateLimit {
        RateLimit { rate, burst, buckets: Mutex::new(HashMap::new()), metrics: None }
    }

    /// The same limit, counting its admitted and refused requests in `metrics`.
    pub fn counted(self, metrics: Arc<Metrics>) -> RateLimit {
        RateLimit { metrics: Some(metrics), ..self }
    }

    /// Takes one request from `owner`'s bucket, or refuses it.
    pub fn admit(&self, owner: &str) -> Result<(), Status> {
        let admitted = self.admit_at(owner, Instant::now());
        if let Some(metrics) = &self.metrics {
            metrics.request(admitted.is_ok());
        }
        admitted
    }

    fn admit_at(&self, owner: &str, now: Instant) -> Result<(), Status> {
        if self.rate <= 0.0 {
            return Ok(());
        }
        let mut buckets = self.buckets.lock().unwrap_or_else(|e| e.into_inner());
        if buckets.len() >= SWEEP_AT {
            let (rate, burst) = (self.rate, self.burst);
            buckets.retain(|_, b| b.tokens + now.duration_since(b.at).as_secs_f64() * rate < burst);
        }
        let bucket = buckets.entry(owner.to_owned()).or_insert(Bucket { tokens: self.burst, at: now });
        bucket.tokens = (bucket.tokens + now.duration_since(bucket.at).as_secs_f64() * self.rate).min(self.burst);
        bucket.at = now;
        if bucket.tokens < 1.0 {
            let refill = Duration::from_secs_f64((1.0 - bucket.tokens) / self.rate);
            return Err(self.refusal(owner, refill));
        }
        bucket.tokens -= 1.0;
        Ok(())
    }

    /// RESOURCE_EXHAUSTED (`RATE_LIMITED`) naming the limit, with the time
    /// until `owner`'s bucket holds a request again as its `RetryInfo`.
    fn refusal(&self, owner: &str, refill: Duration) -> Status {
        let mut details = ErrorDetails::with_error_info(reason::RATE_LIMITED, DOMAIN, HashMap::new());
        details.set_retry_info(Some(refill));
        let message = format!(
            "{owner:?} sends more than {} requests per second (requests_per_second_per_owner, burst {}); \
             slow down and retry in {:.3} s",
            self.rate,
            self.burst,
            refill.as_secs_f64()
        );
        Status::with_error_details(Code::ResourceExhausted, message, details)
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    #[test]
    fn a_burst_then_the_rate_per_owner() {
        let limit = RateLimit::new(10.0, 3.0);
        let t0 = Instant::now();
        for _ in 0..3 {
            limit.admit_at("ann", t0).unwrap();
        }
        let refused = limit.admit_at("ann", t0).unwrap_err();
        assert_eq!(refused.code(), Code::ResourceExhausted);
        assert!(refused.message().contains("requests_per_second_per_owner"), "{}", refused.message());
        assert_eq!(rmuq_proto::error::reason_of(&refused).as_deref(), Some(reason::RATE_LIMITED));
        // The bucket is empty: one request frees in a tenth of a second.
        let retry = refused.get_details_retry_info().and_then(|r| r.retry_delay);
        assert_eq!(retry, Some(Duration::from_millis(100)), "{}", refused.message());
        limit.admit_at("bob", t0).expect("another owner has a bucket of their own");
        // 10 per second: one more after a tenth of a second, not two.
        let later = t0 + Duration::from_millis(100);
        limit.admit_at("ann", later).unwrap();
        assert!(limit.admit_at("ann", later).is_err());
        // The bucket never holds more than the burst.
        let much_later = t0 + Duration::from_secs(60);
        for _ in 0..3 {
            limit.admit_at("ann", much_later).unwrap();
        }
        assert!(limit.admit_at("ann", much_later).is_err());
    }

    #[test]
    fn no_rate_is_no_limit() {
        let limit = RateLimit::new(0.0, 0.0);
        for _ in 0..10_000 {
            limit.admit("ann").unwrap();
        }
    }
}
