//! One study split into parts that can run apart (on other threads, other
//! processes, other machines) and be merged into the windows a whole run
//! gives, bit for bit.
//!
//! Two facts make this possible. A sample's randomness is keyed by its index
//! in the study, so samples `a..b` compute the same values wherever they
//! run. And every statistic is reduced from a column of the running
//! samples' values in sample order ([`super::reduce`]), so a merge that
//! concatenates the parts' columns in sample order and reduces them with
//! the same functions gives the same bits as a whole run, on any number of
//! parts and threads. The price is that a part hands over its raw values,
//! not partial sums: a part of `n` samples records `n × (metrics + 1)`
//! doubles per step (docs/server.md, "One study across servers", has the
//! costs).
//!
//! The dispersions of the random-matrix series are computed once, by the
//! [`Part::Nominal`] part (the nominal sample and the calibration draws made
//! at its state), and handed to every random-matrix part: a calibration
//! draw is as costly as a sample, so no part repeats them.

use std::ops::Range;
use std::sync::atomic::AtomicBool;

use rayon::ThreadPool;

use super::reduce::{Column, series_step};
use super::{Engine, Event, RunError, RunOptions, SeriesRun};
use crate::mechanism::{Batched, Visit};
use crate::plan::Plan;
use crate::stats::{Series, SigmaStep, StepStats, TracePoint, Window};

/// A piece of a study that runs on its own.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Part {
    /// The nominal sample and, when the random-matrix series runs, the
    /// dispersions of every step (calibrated where the study asks).
    Nominal,
    /// Samples `samples` (study indices) of an uncertain series.
    Samples { series: Series, samples: Range<usize> },
}

/// The parts of `plan` with at most `shard_samples` samples each: the
/// nominal part, then each uncertain series' samples in order. The split
/// depends on the study alone, never on where the parts run.
pub fn parts(plan: &Plan, shard_samples: usize) -> Vec<Part> {
    assert!(shard_samples > 0, "validation keeps shard_samples positive");
    let mut parts = vec![Part::Nominal];
    for series in plan.model.uncertain_series() {
        parts.extend(shards(0..plan.samples, shard_samples).map(|samples| Part::Samples { series, samples }));
    }
    parts
}

/// The parts of `plan`, which has a precision target, each with its stage
/// (0 for the pilot, then one per later check point of the grid,
/// [`crate::precision::Precision::grid`]): the nominal part, then for each
/// stage every uncertain series' samples of that stage in shards of at
/// most `shard_samples`. A run creates a stage's parts only for the series
/// still short of their target ([`super::Stage::part_indices`]), so not
/// every part runs; the list, and so a part's index, depends on the study
/// alone.
pub fn precise_parts(plan: &Plan, shard_samples: usize) -> Vec<(usize, Part)> {
    assert!(shard_samples > 0, "validation keeps shard_samples positive");
    let precision = plan.precision.as_ref().expect("a run until precise has a precision target");
    let mut parts = vec![(0, Part::Nominal)];
    for (stage, samples) in precision.stages(plan.samples).into_iter().enumerate() {
        for series in plan.model.uncertain_series() {
            parts.extend(
                shards(samples.clone(), shard_samples).map(|samples| (stage, Part::Samples { series, samples })),
            );
        }
    }
    parts
}

/// `samples` in consecutive shards of at most `size`.
fn shards(samples: Range<usize>, size: usize) -> impl Iterator<Item = Range<usize>> {
    let end = samples.end;
    samples.step_by(size).map(move |a| a..(a + size).min(end))
}

/// Whether `held`, in order, covers `whole` exactly, each range starting
/// where the one before ended.
pub(super) fn tiles(held: &[Range<usize>], whole: &Range<usize>) -> bool {
    held.first().is_some_and(|r| r.start == whole.start)
        && held.windows(2).all(|p| p[0].end == p[1].start)
        && held.last().is_some_and(|r| r.end == whole.end)
}

/// What one series of a part recorded at one step, unreduced.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesRecord {
    pub series: Series,
    /// Samples of the series that the part holds.
    pub samples: u64,
    /// Of them, still running at this step.
    pub running: u64,
    /// Parameter redraws made at this step by the part's samples.
    pub redraws: u64,
    /// Per recorded value (the plan's metrics, then cond(E~)), the running
    /// samples' values in sample order.
    pub columns: Vec<Vec<f64>>,
}

/// One step of a part.
#[derive(Clone, Debug, PartialEq)]
pub struct PartStep {
    pub step: u64,
    /// One record per series the part holds.
    pub records: Vec<SeriesRecord>,
    /// The step's dispersions, from the nominal part of a study whose
    /// random-matrix series runs.
    pub sigma: Option<SigmaStep>,
}

/// One window of a part: the same steps as the whole run's window.
#[derive(Clone, Debug, PartialEq)]
pub struct PartWindow {
    /// The part that computed it.
    pub part: Part,
    pub steps: Vec<PartStep>,
    /// The traced samples among the part's (see [`RunOptions::trace`]).
    pub traces: Vec<TracePoint>,
}

/// Why a part stopped or did not start.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum PartError {
    #[error(transparent)]
    Run(#[from] RunError),
    #[error("a random-matrix part needs the dispersions of all {steps} steps; {given} were given")]
    Dispersions { given: u64, steps: u64 },
}

/// Runs `part` of `plan`, handing each window to `sink`. A random-matrix
/// part needs `sigmas`, the dispersions of every step, as the nominal
/// part reported them; other parts ignore it.
pub fn run_part(
    plan: &Plan,
    part: &Part,
    sigmas: &[SigmaStep],
    pool: &ThreadPool,
    cancel: &AtomicBool,
    options: &RunOptions,
    sink: &mut dyn FnMut(PartWindow),
) -> Result<(), PartError> {
    let steps = plan.total_steps();
    let given = match part {
        Part::Samples { series: Series::RandomMatrix, .. } if sigmas.len() as u64 != steps => {
            return Err(PartError::Dispersions { given: sigmas.len() as u64, steps });
        }
        Part::Samples { series: Series::RandomMatrix, .. } => Some(sigmas),
        _ => None,
    };
    Ok(super::guarded(|| plan.mechanism.visit(PartRunner { plan, part, given, pool, cancel, options, sink }))?)
}

struct PartRunner<'a> {
    plan: &'a Plan,
    part: &'a Part,
    given: Option<&'a [SigmaStep]>,
    pool: &'a ThreadPool,
    cancel: &'a AtomicBool,
    options: &'a RunOptions,
    sink: &'a mut dyn FnMut(PartWindow),
}

impl Visit for PartRunner<'_> {
    type Output = Result<(), RunError>;

    fn visit<M: Batched<N>, const N: usize>(self, mechanism: &M) -> Result<(), RunError> {
        let engine = Engine::new(self.plan, mechanism, self.options);
        let mut runs = vec![match self.part {
            Part::Nominal => engine.series_run(Series::Nominal, 0..1),
            Part::Samples { series, samples } => engine.series_run(*series, samples.clone()),
        }];
        let empty = || PartWindow { part: self.part.clone(), steps: Vec::new(), traces: Vec::new() };
        let mut window = empty();
        engine.windows(self.pool, self.cancel, &mut runs, self.given, &mut |event| match event {
            Event::Chunk { runs, steps, sigmas } => engine.record_chunk(runs, steps, sigmas, self.options, &mut window),
            Event::WindowEnd => (self.sink)(std::mem::replace(&mut window, empty())),
        })
    }
}

impl<M: Batched<N>, const N: usize> Engine<'_, M, N> {
    /// Copies the buffers of `runs` over `steps` into `window`, unreduced.
    fn record_chunk(
        &self,
        runs: &[SeriesRun<M::Prepared, N>],
        steps: Range<u64>,
        sigmas: Option<Vec<SigmaStep>>,
        options: &RunOptions,
        window: &mut PartWindow,
    ) {
        // Only the nominal part reports the dispersions: a random-matrix part
        // was given them.
        let reports_sigma = runs.iter().any(|r| r.series == Series::Nominal);
        for (s, k) in steps.enumerate() {
            let records = runs
                .iter()
                .map(|run| {
                    let buffer = &run.buffer;
                    SeriesRecord {
                        series: run.series,
                        samples: buffer.samples() as u64,
                        running: buffer.running(s),
                        redraws: buffer.redraws(s),
                        columns: (0..self.values).map(|v| buffer.column(s, v)).collect(),
                    }
                })
                .collect();
            let sigma = sigmas.as_ref().filter(|_| reports_sigma).map(|v| v[s]);
            window.steps.push(PartStep { step: k, records, sigma });
            self.trace(runs, s, k, options, &mut window.traces);
        }
    }
}

/// Why parts do not merge into a window.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum MergeError {
    #[error("the first part is {found:?}, not the nominal part")]
    NoNominal { found: Option<Part> },
    #[error("the {series} samples held by the parts are {held:?}, not 0..{samples} in order")]
    Samples { series: &'static str, held: Vec<Range<usize>>, samples: usize },
    #[error("{part:?} has steps {found:?} where the nominal part has {expected:?}")]
    Steps { part: Part, found: Vec<u64>, expected: Vec<u64> },
    #[error("{part:?} is not a part of this study beside the others")]
    Stray { part: Part },
    #[error("{part:?} records {found} values per sample where the plan records {expected}")]
    Values { part: Part, found: usize, expected: usize },
}

/// The window a whole run of `plan` gives, from the same window of every
/// part in [`parts`] order: the nominal part first, then each uncertain
/// series' parts in sample order, together holding each sample once.
pub fn merge(plan: &Plan, windows: &[PartWindow]) -> Result<Window, MergeError> {
    let present = check_parts(plan, windows)?;
    let steps = (0..windows[0].steps.len()).map(|i| merge_step(plan, windows, &present, i)).collect();
    let mut traces: Vec<TracePoint> = windows.iter().flat_map(|w| w.traces.iter().cloned()).collect();
    // A whole run lists a step's traces by series, then sample.
    traces.sort_by_key(|t| (t.step, t.series, t.sample));
    Ok(Window { total_steps: plan.total_steps(), steps, traces })
}

/// The series of `plan`, once `windows` are checked to be one window of
/// its parts, in order.
fn check_parts(plan: &Plan, windows: &[PartWindow]) -> Result<Vec<Series>, MergeError> {
    let Some(nominal) = windows.first().filter(|w| w.part == Part::Nominal) else {
        return Err(MergeError::NoNominal { found: windows.first().map(|w| w.part.clone()) });
    };
    let mut present = vec![Series::Nominal];
    let mut held_parts = 1;
    for (series, runs) in
        [(Series::Parametric, plan.model.runs_parametric()), (Series::RandomMatrix, plan.model.runs_random_matrix())]
    {
        let held: Vec<Range<usize>> = windows
            .iter()
            .filter_map(|w| match &w.part {
                Part::Samples { series: s, samples } if *s == series => Some(samples.clone()),
                _ => None,
            })
            .collect();
        let tiled = tiles(&held, &(0..plan.samples));
        if runs != tiled || (!runs && !held.is_empty()) {
            return Err(MergeError::Samples { series: series.name(), held, samples: plan.samples });
        }
        if runs {
            present.push(series);
        }
        held_parts += held.len();
    }
    if let Some(extra) = windows.get(1..).into_iter().flatten().find(|w| w.part == Part::Nominal) {
        return Err(MergeError::Stray { part: extra.part.clone() });
    }
    if held_parts != windows.len() {
        // A part of nominal samples: only the nominal part holds the nominal series.
        let stray = windows.iter().find(|w| matches!(w.part, Part::Samples { series: Series::Nominal, .. }));
        return Err(MergeError::Stray {
            part: stray.expect("only a nominal-series part is left uncounted").part.clone(),
        });
    }
    let expected: Vec<u64> = nominal.steps.iter().map(|s| s.step).collect();
    let values = plan.metrics.len() + 1;
    for w in windows {
        let found: Vec<u64> = w.steps.iter().map(|s| s.step).collect();
        if found != expected {
            return Err(MergeError::Steps { part: w.part.clone(), found, expected });
        }
        if let Some(r) = w.steps.iter().flat_map(|s| &s.records).find(|r| r.columns.len() != values) {
            return Err(MergeError::Values { part: w.part.clone(), found: r.columns.len(), expected: values });
        }
    }
    Ok(present)
}

/// Step `i` of the window, each series from its parts' records in part order.
fn merge_step(plan: &Plan, windows: &[PartWindow], present: &[Series], i: usize) -> StepStats {
    let values = plan.metrics.len() + 1;
    let metrics = values - 1;
    let nominal = &windows[0].steps[i];
    let series = present
        .iter()
        .map(|&series| {
            let records: Vec<&SeriesRecord> =
                windows.iter().flat_map(|w| w.steps[i].records.iter()).filter(|r| r.series == series).collect();
            let columns: Vec<Column> = (0..values)
                .map(|v| {
                    let mut column: Vec<f64> = records.iter().flat_map(|r| r.columns[v].iter().copied()).collect();
                    Column::of(&mut column, v < metrics)
                })
                .collect();
            let sum = |f: fn(&SeriesRecord) -> u64| records.iter().map(|r| f(r)).sum::<u64>();
            series_step(series, sum(|r| r.samples), sum(|r| r.running), sum(|r| r.redraws), &columns)
        })
        .collect();
    StepStats { step: nominal.step, t: nominal.step as f64 * plan.task.dt, series, sigma: nominal.sigma }
}
