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
//! its database holds, so a restart does not forget what it measured. A
//! study run until precise counts the work of the samples it used, not of
//! its pilot alone: its time is that of every check's samples.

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
            if let Some(summary) = row.summary.as_deref().and_then(|s| v1::Summary::decode(s).ok()) {
                let precise = summary.series.iter().filter(|s| s.precision.is_some()).map(|s| s.samples);
                throughput.record(work_done(row, precise), summary.wall_seconds);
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

/// The work a succeeded study's run did, in the rate's unit: its
/// [`record::sample_steps`], but for a study run until precise the work of
/// the samples its series used (`precise`, one count per series, averaged
/// over them): a pilot's work over the whole run's time would make the
/// rate too slow by every sample the checks added.
pub fn work_done(row: &StudyRow, precise: impl Iterator<Item = u64>) -> u64 {
    let (sum, series) = precise.fold((0u64, 0u64), |(sum, n), samples| (sum.saturating_add(samples), n + 1));
    match series {
        0 => record::sample_steps(row),
        n => record::work(sum.div_ceil(n), row.total_steps),
    }
}

/// [`work_done`] of a run that ended with `summary`.
pub fn work_of_run(row: &StudyRow, summary: &rmuq::RunSummary) -> u64 {
    work_done(row, summary.series.iter().filter_map(|s| s.precision.as_ref().map(|p| p.samples)))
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

    #[test]
    fn a_run_until_precise_counts_the_samples_its_series_used() {
        let spec = v1::Study::from(rmuq::Study { samples: Some(20), ..Default::default() });
        let row = StudyRow {
            id: 1,
            owner: "ann".into(),
            state: State::Succeeded,
            priority: 0,
            request_id: String::new(),
            spec: spec.encode_to_vec(),
            create_time: 0,
            start_time: None,
            end_time: None,
            steps_done: 11,
            total_steps: 11,
            attempts: 1,
            error: None,
            summary: None,
        };
        assert_eq!(work_done(&row, std::iter::empty()), 20 * 11, "a plain study: its samples");
        assert_eq!(work_done(&row, [80, 410].into_iter()), 245 * 11, "the mean of the samples its series used");
    }
}
