//! A study's statistics as the dashboard's charts read them: one metric,
//! every series, in columns (one array per statistic), at plot resolution.
//!
//! A chart of 10^4 steps has more points than pixels, and the compare
//! study's full windows hold about 1.4 kB a step, so the page asks for one
//! metric and the server folds consecutive steps into buckets of `every`
//! steps (the bucket holding step `s` is `s / every`, so buckets line up
//! however the windows fall). A bucket keeps what a band must not lose: the
//! lowest of its lower statistics (`min`, `p05`, and `n`, the samples still
//! running), the highest of its upper ones (`max`, `p95`, `lost`, the most
//! dispersions clamped); the central ones (`mean`, `std`, `p50`, the
//! dispersions) are those of its first step, values that really occurred.
//! With `every = 1` the columns are the stored statistics themselves.
//!
//! The same fold serves the first load (every stored window) and the live
//! stream (each new window), so a page that appends live buckets sees what
//! a reload would show.

use rmuq::stats::{StepStats, Summary};
use serde::Serialize;

/// Points a chart is drawn with unless the page asks otherwise.
pub const DEFAULT_POINTS: u64 = 2_000;
/// The range a page may ask for.
pub const POINTS: std::ops::RangeInclusive<u64> = 100..=20_000;

/// Steps per bucket for a study of `total_steps` drawn with `points` points.
pub fn every_for(total_steps: u64, points: u64) -> u64 {
    total_steps.div_ceil(points.max(1)).max(1)
}

/// The columns of one metric, from bucket number `bucket` on.
#[derive(Clone, Debug, Serialize)]
pub struct Columns {
    pub metric: String,
    pub every: u64,
    /// The bucket of the first entry (its step divided by `every`).
    pub bucket: u64,
    /// The first step of each bucket, and its time (s).
    pub step: Vec<u64>,
    pub t: Vec<f64>,
    pub series: Vec<SeriesColumns>,
    /// The dispersions the random-matrix series used (absent without one).
    pub sigma: Option<SigmaColumns>,
    /// One past the last step folded in.
    pub next_step: u64,
    #[serde(skip)]
    index: usize,
}

/// One series' statistics of the metric; `null` where no sample ran.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SeriesColumns {
    pub name: &'static str,
    pub mean: Vec<Option<f64>>,
    pub std: Vec<Option<f64>>,
    pub p50: Vec<Option<f64>>,
    pub min: Vec<Option<f64>>,
    pub max: Vec<Option<f64>>,
    pub p05: Vec<Option<f64>>,
    pub p95: Vec<Option<f64>>,
    /// Samples still running, and samples lost so far.
    pub n: Vec<u64>,
    pub lost: Vec<u64>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct SigmaColumns {
    pub sigma_m: Vec<f64>,
    pub sigma_c: Vec<f64>,
    pub sigma_e: Vec<f64>,
    pub sigma_g: Vec<Option<f64>>,
    pub clamped: Vec<u32>,
}

fn lower(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

fn upper(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    }
}

impl SeriesColumns {
    fn start(&mut self, s: Option<&Summary>, n: u64, lost: u64) {
        self.mean.push(s.map(|s| s.mean));
        self.std.push(s.map(|s| s.std));
        self.p50.push(s.map(|s| s.p50));
        self.min.push(s.map(|s| s.min));
        self.max.push(s.map(|s| s.max));
        self.p05.push(s.map(|s| s.p05));
        self.p95.push(s.map(|s| s.p95));
        self.n.push(n);
        self.lost.push(lost);
    }

    fn widen(&mut self, s: Option<&Summary>, n: u64, lost: u64) {
        let last = self.n.len() - 1;
        let fold = |column: &mut Vec<Option<f64>>, x: Option<f64>, f: fn(Option<f64>, Option<f64>) -> Option<f64>| {
            column[last] = f(column[last], x);
        };
        fold(&mut self.min, s.map(|s| s.min), lower);
        fold(&mut self.p05, s.map(|s| s.p05), lower);
        fold(&mut self.max, s.map(|s| s.max), upper);
        fold(&mut self.p95, s.map(|s| s.p95), upper);
        self.n[last] = self.n[last].min(n);
        self.lost[last] = self.lost[last].max(lost);
    }

    /// Drops the first `k` entries.
    fn drop_first(&mut self, k: usize) {
        for column in
            [&mut self.mean, &mut self.std, &mut self.p50, &mut self.min, &mut self.max, &mut self.p05, &mut self.p95]
        {
            column.drain(..k);
        }
        self.n.drain(..k);
        self.lost.drain(..k);
    }
}

impl Columns {
    /// Empty columns of metric `index` (named `metric`), `every` steps a bucket.
    pub fn new(metric: &str, index: usize, every: u64) -> Columns {
        Columns {
            metric: metric.to_owned(),
            every: every.max(1),
            bucket: 0,
            step: Vec::new(),
            t: Vec::new(),
            series: Vec::new(),
            sigma: None,
            next_step: 0,
            index,
        }
    }

    /// Folds in one step; steps come in order.
    pub fn push(&mut self, step: &StepStats) {
        let bucket = step.step / self.every;
        if self.step.is_empty() {
            self.bucket = bucket;
        }
        let same = !self.step.is_empty() && bucket == self.bucket + self.step.len() as u64 - 1;
        if !same {
            self.step.push(step.step);
            self.t.push(step.t);
        }
        for (k, s) in step.series.iter().enumerate() {
            if self.series.len() <= k {
                self.series.push(SeriesColumns { name: s.series.name(), ..SeriesColumns::default() });
            }
            let summary = s.stats.as_ref().and_then(|stats| stats.metrics.get(self.index));
            let columns = &mut self.series[k];
            // A series that joined late (never: every step carries the study's series) starts here.
            if same && columns.n.len() == self.step.len() {
                columns.widen(summary, s.n, s.lost);
            } else {
                columns.start(summary, s.n, s.lost);
            }
        }
        if let Some(g) = &step.sigma {
            let sigma = self.sigma.get_or_insert_with(SigmaColumns::default);
            if same && sigma.clamped.len() == self.step.len() {
                let last = sigma.clamped.len() - 1;
                sigma.clamped[last] = sigma.clamped[last].max(g.clamped);
            } else {
                sigma.sigma_m.push(g.sigma_m);
                sigma.sigma_c.push(g.sigma_c);
                sigma.sigma_e.push(g.sigma_e);
                sigma.sigma_g.push(g.sigma_g);
                sigma.clamped.push(g.clamped);
            }
        }
        self.next_step = step.step + 1;
    }

    /// Forgets every bucket but the last (which later steps may still
    /// widen): what a live stream keeps between windows.
    pub fn keep_last(&mut self) {
        let k = self.step.len().saturating_sub(1);
        if k == 0 {
            return;
        }
        self.bucket += k as u64;
        self.step.drain(..k);
        self.t.drain(..k);
        for s in &mut self.series {
            s.drop_first(k);
        }
        if let Some(sigma) = &mut self.sigma {
            sigma.sigma_m.drain(..k);
            sigma.sigma_c.drain(..k);
            sigma.sigma_e.drain(..k);
            sigma.sigma_g.drain(..k);
            sigma.clamped.drain(..k);
        }
    }

    pub fn is_empty(&self) -> bool {
        self.step.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use rmuq::stats::{Series, SeriesStep, SigmaStep, StepSummary};

    use super::*;

    fn summary(x: f64) -> Summary {
        Summary { mean: x, std: x / 10.0, min: x - 1.0, max: x + 1.0, p05: x - 0.5, p50: x, p95: x + 0.5 }
    }

    fn step(k: u64, x: f64, n: u64) -> StepStats {
        let series = |series, x: f64| SeriesStep {
            series,
            n,
            lost: 4 - n,
            redraws: 0,
            stats: (n > 0).then(|| StepSummary {
                metrics: vec![summary(0.0), summary(x)],
                cond_mean: 1.0,
                cond_max: 1.0,
            }),
        };
        StepStats {
            step: k,
            t: k as f64 * 0.01,
            series: vec![series(Series::Nominal, 0.0), series(Series::Parametric, x)],
            sigma: Some(SigmaStep { sigma_m: x, sigma_c: 0.1, sigma_e: 0.2, sigma_g: None, clamped: k as u32 % 3 }),
        }
    }

    #[test]
    fn every_one_keeps_each_step_as_stored() {
        let mut c = Columns::new("b", 1, 1);
        for k in 0..5 {
            c.push(&step(k, k as f64, 4));
        }
        assert_eq!(c.step, vec![0, 1, 2, 3, 4]);
        assert_eq!(c.series[1].name, "parametric");
        assert_eq!(c.series[1].mean, (0..5).map(|k| Some(k as f64)).collect::<Vec<_>>());
        assert_eq!(c.series[1].max[3], Some(4.0));
        assert_eq!(c.next_step, 5);
    }

    #[test]
    fn a_bucket_keeps_its_first_centre_and_the_envelope_of_its_bounds() {
        let mut c = Columns::new("b", 1, 3);
        let xs = [1.0, 5.0, -2.0, 0.0, 3.0];
        let ns = [4, 3, 4, 2, 0];
        for (k, (x, n)) in xs.iter().zip(ns).enumerate() {
            c.push(&step(k as u64, *x, n));
        }
        assert_eq!((c.bucket, c.step.clone()), (0, vec![0, 3]));
        let p = &c.series[1];
        assert_eq!(p.mean, vec![Some(1.0), Some(0.0)]);
        assert_eq!(p.min, vec![Some(-3.0), Some(-1.0)]);
        assert_eq!(p.max, vec![Some(6.0), Some(1.0)]);
        assert_eq!(p.p95, vec![Some(5.5), Some(0.5)], "a step without samples widens nothing");
        assert_eq!((p.n.clone(), p.lost.clone()), (vec![3, 0], vec![1, 4]));
        let sigma = c.sigma.as_ref().unwrap();
        assert_eq!((sigma.sigma_m.clone(), sigma.clamped.clone()), (vec![1.0, 0.0], vec![2, 1]));
    }

    #[test]
    fn live_buckets_fold_as_a_reload_would() {
        let steps: Vec<StepStats> = (0..23).map(|k| step(k, (k as f64 * 0.7).sin(), 4 - (k / 8))).collect();
        let mut whole = Columns::new("b", 1, 4);
        steps.iter().for_each(|s| whole.push(s));
        // Windows of 5 steps, each sent then cut down to its last bucket.
        let mut live = Columns::new("b", 1, 4);
        let mut seen: Vec<Option<f64>> = Vec::new();
        for window in steps.chunks(5) {
            window.iter().for_each(|s| live.push(s));
            seen.truncate(live.bucket as usize);
            seen.extend(&live.series[1].max);
            live.keep_last();
            assert_eq!(live.step.len(), 1);
        }
        assert_eq!(seen, whole.series[1].max);
        assert_eq!(every_for(10_001, 2_000), 6);
        assert_eq!(every_for(61, 2_000), 1);
    }
}
