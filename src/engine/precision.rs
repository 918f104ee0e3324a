//! A study run until precise (docs/model.md, "Run until precise"): the
//! pilot, then more samples at each check point of the grid, then the
//! statistics of every series over the samples it used.
//!
//! The pilot runs like a whole study of `samples` samples (its windows can
//! be shown as they come), and every later stage runs samples `[n_i,
//! n_{i+1})` of the series still short of their target, as a part of the
//! study does ([`super::part`]): a sample's randomness is keyed by its
//! index, the random-matrix samples are given the dispersions the pilot's
//! nominal sample computed, and every value is kept in sample order. A
//! check reads exactly the samples `[0, n_i)` of a series, so the decision,
//! and the sample count it ends at, is the same on any number of threads.
//! The final windows reduce each series' kept values with the reduction a
//! whole run uses ([`super::reduce`]), so a series that stopped at `n`
//! reports, bit for bit, what a study of `n` samples reports.
//!
//! The price is memory: a series' metrics are kept at every step until the
//! run knows how many samples it takes (validation bounds it); the
//! condition number, which is only summed and ranged, is folded in as it
//! comes.

use std::ops::Range;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use rayon::ThreadPool;
use rayon::prelude::*;

use super::reduce::{Column, series_step};
use super::{Engine, Event, RunError, RunOptions, SeriesRun};
use crate::mechanism::{Batched, Visit};
use crate::plan::Plan;
use crate::precision::{self, Assessed, Checked, Influence, Precision, SeriesPrecision};
use crate::stats::{E_X, RunningExtent, Series, SeriesStep, SigmaStep, StepStats, Summary, TracePoint, Window};
use crate::summary::{RunSummary, Tally};

/// What a run until precise reports as it goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Update {
    /// A window of the pilot's statistics, over the samples `[0, samples)`:
    /// a preview, which the final windows replace.
    Pilot(Window),
    /// What a check point found, for every uncertain series (a series that
    /// stopped at an earlier check keeps what that check found).
    Check(Vec<(Series, SeriesPrecision)>),
    /// Every interval of each series' last check, once every series has
    /// stopped: the confidence band of each chosen statistic over the range.
    Intervals(Vec<(Series, Vec<Assessed>)>),
    /// A window of the final statistics: each series over the samples it used.
    Final(Window),
    /// Each series' samples' shares in its robust tracking objective (when
    /// asked for, and only for a series that lost no sample), before the
    /// final windows.
    Influence(Vec<(Series, Influence)>),
}

/// What a run until precise reports beyond its checks and final windows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Wants {
    /// The pilot's windows (reducing them costs a reduction of the pilot's samples).
    pub pilot: bool,
    /// The samples' influence on the objective (see [`Update::Influence`]).
    pub influence: bool,
}

/// Runs `plan`, which has a precision target, handing its updates to
/// `sink`, with what `wants` asks for beyond the checks and final windows.
pub fn run_precise(
    plan: &Plan,
    pool: &ThreadPool,
    cancel: &AtomicBool,
    options: &RunOptions,
    wants: Wants,
    sink: &mut dyn FnMut(Update),
) -> Result<RunSummary, RunError> {
    let started = Instant::now();
    let tally = super::guarded(|| plan.mechanism.visit(Precise { plan, pool, cancel, options, wants, sink }))?;
    Ok(tally.finish(started.elapsed().as_secs_f64()))
}

struct Precise<'a> {
    plan: &'a Plan,
    pool: &'a ThreadPool,
    cancel: &'a AtomicBool,
    options: &'a RunOptions,
    wants: Wants,
    sink: &'a mut dyn FnMut(Update),
}

/// One uncertain series' kept values and where it stands.
struct Held {
    series: Series,
    /// Samples run so far: `[0, samples)`.
    samples: usize,
    steps: Vec<HeldStep>,
    /// What its last check found; `None` before the first.
    found: Option<SeriesPrecision>,
    /// Whether it takes more samples.
    going: bool,
    /// Every interval its last check found.
    intervals: Vec<Assessed>,
}

/// One step of a held series.
#[derive(Default)]
struct HeldStep {
    running: u64,
    redraws: u64,
    /// Per metric, the running samples' values in sample order.
    metrics: Vec<Vec<f64>>,
    /// cond(E~), folded in as it comes.
    cond: RunningExtent,
}

/// The steps a final window starts from: the step, its time, the nominal
/// series and the dispersions, all from the pilot.
struct Frame {
    steps: Vec<StepStats>,
    sigmas: Vec<SigmaStep>,
    traces: Vec<TracePoint>,
}

impl Visit for Precise<'_> {
    type Output = Result<Tally, RunError>;

    fn visit<M: Batched<N>, const N: usize>(self, mechanism: &M) -> Result<Tally, RunError> {
        let plan = self.plan;
        let precision = plan.precision.as_ref().expect("a run until precise has a precision target");
        let engine = Engine::new(plan, mechanism, self.options);
        let total = plan.total_steps() as usize;
        let metrics = plan.metrics.len();
        let mut held: Vec<Held> = plan
            .model
            .uncertain_series()
            .map(|series| Held {
                series,
                samples: 0,
                steps: (0..total)
                    .map(|_| HeldStep { metrics: vec![Vec::new(); metrics], ..Default::default() })
                    .collect(),
                found: None,
                going: true,
                intervals: Vec::new(),
            })
            .collect();
        let frame = engine.pilot(self.pool, self.cancel, self.options, self.wants.pilot, &mut held, self.sink)?;
        let mut traces = frame.traces;
        let grid = precision.grid(plan.samples);
        let level = precision.level(grid.len());
        for (i, &n) in grid.iter().enumerate() {
            for h in held.iter_mut().filter(|h| h.going) {
                let (found, checked) = check(plan, precision, h, level, i, grid.len());
                h.going = !found.reached && !found.budget_stopped;
                h.found = Some(found);
                h.intervals = checked.assessed;
            }
            let found = held.iter().map(|h| (h.series, h.found.clone().expect("every series is checked"))).collect();
            (self.sink)(Update::Check(found));
            let Some(&next) = grid.get(i + 1).filter(|_| held.iter().any(|h| h.going)) else { break };
            engine.stage(self.pool, self.cancel, self.options, &mut held, n..next, &frame.sigmas, &mut traces)?;
        }
        (self.sink)(Update::Intervals(held.iter_mut().map(|h| (h.series, std::mem::take(&mut h.intervals))).collect()));
        if self.wants.influence {
            (self.sink)(Update::Influence(influences(plan, &held)));
        }
        let mut tally = Tally::new(plan);
        tally.precise(held.iter().map(|h| (h.series, h.found.clone().expect("every series is checked"))).collect());
        traces.sort_by_key(|t| (t.step, t.series, t.sample));
        let mut steps = frame.steps.into_iter();
        let mut traces = traces.into_iter().peekable();
        let mut start = 0;
        while start < total {
            let end = (start + plan.window_steps).min(total);
            let window_steps: Vec<StepStats> = steps.by_ref().take(end - start).collect();
            let reduced = final_steps(self.pool, &mut held, start..end);
            let steps = window_steps
                .into_iter()
                .zip(reduced)
                .map(|(mut step, series)| {
                    step.series.extend(series);
                    step
                })
                .collect();
            let mut window_traces = Vec::new();
            while let Some(t) = traces.next_if(|t| (t.step as usize) < end) {
                window_traces.push(t);
            }
            let window = Window { total_steps: total as u64, steps, traces: window_traces };
            tally.add(&window);
            (self.sink)(Update::Final(window));
            start = end;
        }
        Ok(tally)
    }
}

/// What `held` has reached at check `i` of `checks`, at confidence `level`.
fn check(
    plan: &Plan,
    precision: &Precision,
    held: &Held,
    level: f64,
    i: usize,
    checks: usize,
) -> (SeriesPrecision, Checked) {
    let indices: Vec<usize> = precision
        .metrics
        .iter()
        .map(|m| plan.metrics.iter().position(|p| p == m).expect("validated metric names"))
        .collect();
    let range = precision.steps.start as usize..precision.steps.end as usize;
    // Each step's intervals in parallel, then the one rule over them in step order.
    let per_step: Vec<Checked> = held.steps[range.clone()]
        .par_iter()
        .zip(range)
        .map(|(step, k)| {
            let columns: Vec<&[f64]> = indices.iter().map(|&m| step.metrics[m].as_slice()).collect();
            precision::check(precision, level, std::iter::once((k as u64, columns)))
        })
        .collect();
    let checked = Checked {
        reached: per_step.iter().all(|c| c.reached),
        assessed: per_step.into_iter().flat_map(|c| c.assessed).collect(),
    };
    let worst = checked.worst();
    let found = SeriesPrecision {
        samples: held.samples as u64,
        reached: checked.reached,
        budget_stopped: !checked.reached && held.samples >= precision.max_samples,
        check: i as u64 + 1,
        checks: checks as u64,
        level,
        worst_step: worst.step,
        worst_t: worst.step as f64 * plan.task.dt,
        metric: precision.metrics[worst.metric].clone(),
        statistic: worst.statistic,
        estimate: worst.estimate,
        half_width: worst.half_width(),
        target: worst.target,
    };
    (found, checked)
}

/// The influence of each held series' samples on its objective, for the
/// series that lost no sample.
fn influences(plan: &Plan, held: &[Held]) -> Vec<(Series, Influence)> {
    let Some(e_x) = plan.metrics.iter().position(|m| m == E_X) else { return Vec::new() };
    held.iter()
        .filter(|h| h.steps.iter().all(|s| s.running == h.samples as u64))
        .map(|h| {
            let columns: Vec<&[f64]> = h.steps.iter().map(|s| s.metrics[e_x].as_slice()).collect();
            (h.series, Influence::of(&columns, plan.task.dt))
        })
        .collect()
}

/// The final statistics of every held series over `steps`, step by step;
/// their kept values are handed over (the memory goes as the windows do).
fn final_steps(pool: &ThreadPool, held: &mut [Held], steps: Range<usize>) -> Vec<Vec<SeriesStep>> {
    let per_series: Vec<Vec<SeriesStep>> = held
        .iter_mut()
        .map(|h| {
            let (series, samples) = (h.series, h.samples as u64);
            pool.install(|| {
                h.steps[steps.clone()]
                    .par_iter_mut()
                    .map(|step| {
                        let mut columns: Vec<Column> = step
                            .metrics
                            .iter_mut()
                            .map(|values| Column::Metric(Summary::of(&mut std::mem::take(values))))
                            .collect();
                        columns.push(Column::Diagnostic(step.cond.extent()));
                        series_step(series, samples, step.running, step.redraws, &columns)
                    })
                    .collect()
            })
        })
        .collect();
    (0..steps.len()).map(|s| per_series.iter().map(|p| p[s].clone()).collect()).collect()
}

impl<M: Batched<N>, const N: usize> Engine<'_, M, N> {
    /// The pilot: the nominal sample and samples `[0, samples)` of every
    /// uncertain series, run like a whole study; their values are kept in
    /// `held`, and with `previews` each window goes to `sink`.
    fn pilot(
        &self,
        pool: &ThreadPool,
        cancel: &AtomicBool,
        options: &RunOptions,
        previews: bool,
        held: &mut [Held],
        sink: &mut dyn FnMut(Update),
    ) -> Result<Frame, RunError> {
        let mut runs = vec![self.series_run(Series::Nominal, 0..1)];
        for h in held.iter_mut() {
            runs.push(self.series_run(h.series, 0..self.plan.samples));
            h.samples = self.plan.samples;
            reserve(h, self.plan.samples);
        }
        let total = self.plan.total_steps();
        let untraced = RunOptions { trace: 0, ..options.clone() };
        let mut frame = Frame { steps: Vec::new(), sigmas: Vec::new(), traces: Vec::new() };
        let empty = || Window { total_steps: total, steps: Vec::new(), traces: Vec::new() };
        let mut window = empty();
        self.windows(pool, cancel, &mut runs, None, &mut |event| match event {
            Event::Chunk { runs, steps, sigmas } => {
                frame.sigmas.extend(sigmas.iter().flatten().copied());
                // The nominal series alone, unless the pilot's windows are wanted.
                let reduced = if previews { runs } else { &runs[..1] };
                let from = window.steps.len();
                self.reduce_chunk(pool, reduced, steps.clone(), sigmas, &untraced, &mut window);
                frame.steps.extend(
                    window.steps[from..].iter().map(|s| StepStats { series: s.series[..1].to_vec(), ..s.clone() }),
                );
                for (s, k) in steps.clone().enumerate() {
                    self.trace(runs, s, k, options, &mut frame.traces);
                }
                record(pool, &runs[1..], held, steps);
            }
            Event::WindowEnd => {
                let done = std::mem::replace(&mut window, empty());
                if previews {
                    sink(Update::Pilot(done));
                }
            }
        })?;
        Ok(frame)
    }

    /// Samples `samples` of every held series still going, kept in `held`.
    #[allow(clippy::too_many_arguments)]
    fn stage(
        &self,
        pool: &ThreadPool,
        cancel: &AtomicBool,
        options: &RunOptions,
        held: &mut [Held],
        samples: Range<usize>,
        sigmas: &[SigmaStep],
        traces: &mut Vec<TracePoint>,
    ) -> Result<(), RunError> {
        let mut runs = Vec::new();
        for h in held.iter_mut().filter(|h| h.going) {
            debug_assert_eq!(h.samples, samples.start, "a stage continues where the series stands");
            runs.push(self.series_run(h.series, samples.clone()));
            h.samples = samples.end;
            reserve(h, samples.len());
        }
        let given = self.plan.model.runs_random_matrix().then_some(sigmas);
        self.windows(pool, cancel, &mut runs, given, &mut |event| {
            if let Event::Chunk { runs, steps, .. } = event {
                for (s, k) in steps.clone().enumerate() {
                    self.trace(runs, s, k, options, traces);
                }
                record(pool, runs, held, steps);
            }
        })
    }
}

/// Room for `more` samples' values at every step of `held`, so that the
/// kept values grow without copies.
fn reserve(held: &mut Held, more: usize) {
    for step in &mut held.steps {
        for values in &mut step.metrics {
            values.reserve_exact(more);
        }
    }
}

/// Appends the values `runs` recorded over `steps` to their held series, in sample order.
fn record<P, const N: usize>(pool: &ThreadPool, runs: &[SeriesRun<P, N>], held: &mut [Held], steps: Range<u64>) {
    let range = steps.start as usize..steps.end as usize;
    for run in runs {
        let h = held.iter_mut().find(|h| h.series == run.series).expect("every run is of a held series");
        let buffer = &run.buffer;
        let metrics = h.steps[0].metrics.len();
        pool.install(|| {
            h.steps[range.clone()].par_iter_mut().enumerate().for_each(|(s, step)| {
                step.running += buffer.running(s);
                step.redraws += buffer.redraws(s);
                for (v, values) in step.metrics.iter_mut().enumerate() {
                    buffer.extend_column(s, v, values);
                }
                let mut cond = Vec::new();
                buffer.extend_column(s, metrics, &mut cond);
                step.cond.add(&cond);
            });
        });
    }
}
