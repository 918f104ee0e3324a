//! The server's measured rate: how many sample-steps (samples × reported
//! steps, the unit of the per-owner work limit) a study's run gets through
//! per second, over the studies that succeeded last.
//!
//! A user who submits a study wants to know whether it takes a minute or a
//! night before it ties up the queue. The rate is measured rather than
//! guessed from the core count: it depends on the robot, the model, the
//! other studies sharing the pool and the machine, and the studies just run
//! are the best sample of all four. It is the total work of the last few
//! runs over their total wall time, so a tiny study whose start-up cost
//! dominates its time counts for little. A server starts from the studies
//! its database holds, so a restart does not forget what it measured.

use std::collections::VecDeque;
use std::sync::Mutex;

use prost::Message;
use rmuq_proto::v1::{self, State};

use crate::record;
use crate::store::{ListQuery, Store, StoreError, StudyRow};

/// Runs the rate is measured over.
pub const RUNS: usize = 16;

/// The rate, from the last [`RUNS`] successful runs.
#[derive(Debug, Default)]
pub struct Throughput {
    /// `(sample-steps, wall seconds)` of each run, oldest first.
    runs: Mutex<VecDeque<(u64, f64)>>,
}

impl Throughput {
    /// The rate of the studies that succeeded last in `store`.
    pub async fn measured(store: &dyn Store) -> Result<Throughput, StoreError> {
        let query = ListQuery { before: None, limit: RUNS as u32, state: Some(State::Succeeded), owner: None };
        let throughput = Throughput::default();
        // Newest first from the store; the window keeps the newest.
        for row in store.list(query).await?.iter().rev() {
            if let Some(seconds) = wall_seconds(row) {
                throughput.record(record::sample_steps(row), seconds);
            }
        }
        Ok(throughput)
    }

    /// Counts a run of `sample_steps` that took `seconds`. A run without a
    /// measurable time (none, or not a number) teaches nothing and is left out.
    pub fn record(&self, sample_steps: u64, seconds: f64) {
        if !(seconds.is_finite() && seconds > 0.0) || sample_steps == 0 {
            return;
        }
        let mut runs = self.runs.lock().unwrap_or_else(|e| e.into_inner());
        if runs.len() == RUNS {
            runs.pop_front();
        }
        runs.push_back((sample_steps, seconds));
    }

    /// Sample-steps per second of run; `None` before any run was measured.
    pub fn rate(&self) -> Option<f64> {
        let runs = self.runs.lock().unwrap_or_else(|e| e.into_inner());
        let (work, seconds) = runs.iter().fold((0.0, 0.0), |(w, s), &(work, secs)| (w + work as f64, s + secs));
        (seconds > 0.0).then(|| work / seconds)
    }

    /// The time a run of `sample_steps` is expected to take, s, at [`Throughput::rate`].
    pub fn estimate(&self, sample_steps: u64) -> Option<f64> {
        self.rate().map(|rate| sample_steps as f64 / rate)
    }
}

/// The wall time of a succeeded study's run, from its stored summary.
fn wall_seconds(row: &StudyRow) -> Option<f64> {
    let summary = v1::Summary::decode(row.summary.as_deref()?).ok()?;
    Some(summary.wall_seconds)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_is_the_work_of_the_last_runs_over_their_time() {
        let throughput = Throughput::default();
        assert_eq!((throughput.rate(), throughput.estimate(100)), (None, None), "nothing measured yet");
        throughput.record(1_000, 2.0);
        throughput.record(3_000, 2.0);
        assert_eq!(throughput.rate(), Some(1_000.0));
        assert_eq!(throughput.estimate(5_000), Some(5.0));
        // Unmeasurable runs are left out.
        for (work, seconds) in [(10, 0.0), (10, -1.0), (10, f64::NAN), (10, f64::INFINITY), (0, 1.0)] {
            throughput.record(work, seconds);
        }
        assert_eq!(throughput.rate(), Some(1_000.0));
        // Only the last RUNS count.
        for _ in 0..RUNS {
            throughput.record(10, 1.0);
        }
        assert_eq!(throughput.rate(), Some(10.0));
    }
}
