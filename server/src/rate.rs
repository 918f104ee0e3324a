//! The per-owner request rate limit: one token bucket per owner.
//!
//! A loop that polls `GetStudy` as fast as it can should slow itself down,
//! not every other user's calls. Each owner's bucket holds up to `burst`
//! requests and refills at `rate` per second; a request finding it empty is
//! refused with RESOURCE_EXHAUSTED naming the rate, and costs the server one
//! map lookup. The map forgets full buckets now and then, so owners who
//! stopped calling take no memory.

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Instant;

use rmuq_proto::error::{self, reason};
use tonic::{Code, Status};

pub struct RateLimit {
    /// Requests per second (0: no limit).
    rate: f64,
    burst: f64,
    buckets: Mutex<HashMap<String, Bucket>>,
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
        RateLimit { rate, burst, buckets: Mutex::new(HashMap::new()) }
    }

    /// Takes one request from `owner`'s bucket, or refuses it.
    pub fn admit(&self, owner: &str) -> Result<(), Status> {
        self.admit_at(owner, Instant::now())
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
            return Err(error::status(
                Code::ResourceExhausted,
                reason::RATE_LIMITED,
                format!(
                    "{owner:?} sends more than {} requests per second (requests_per_second_per_owner, burst {}); \
                     slow down and retry",
                    self.rate, self.burst
                ),
            ));
        }
        bucket.tokens -= 1.0;
        Ok(())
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
