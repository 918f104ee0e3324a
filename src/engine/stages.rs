//! The stages of a study run until precise (docs/model.md, "Run until
//! precise"): the pilot, then more samples at each check point of the grid,
//! then the statistics of every series over the samples it used.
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
//! Who computes the samples is the caller's business: [`Stages`] holds a
//! run until precise, stage by stage, and is fed either by this process's
//! engine ([`run_precise`]) or by the windows of the parts a study split
//! over servers ran ([`super::precise_parts`]). Both give the same checks
//! and the same bytes.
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

use super::part::{MergeError, Part, PartWindow, tiles};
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
    let tally = super::guarded(|| plan.mechanism.visit(InProcess { plan, pool, cancel, options, wants, sink }))?;
    Ok(tally.finish(started.elapsed().as_secs_f64()))
}

struct InProcess<'a> {
    plan: &'a Plan,
    pool: &'a ThreadPool,
    cancel: &'a AtomicBool,
    options: &'a RunOptions,
    wants: Wants,
    sink: &'a mut dyn FnMut(Update),
}

impl Visit for InProcess<'_> {
    type Output = Result<Tally, RunError>;

    fn visit<M: Batched<N>, const N: usize>(self, mechanism: &M) -> Result<Tally, RunError> {
        let engine = Engine::new(self.plan, mechanism, self.options);
        let mut stages = Stages::new(self.plan);
        let pilot = stages.open().expect("a run until precise starts with its pilot");
        engine.pilot(self.pool, self.cancel, self.options, self.wants.pilot, &mut stages, pilot.samples, self.sink)?;
        loop {
            (self.sink)(Update::Check(stages.check(self.pool)));
            let Some(stage) = stages.open() else { break };
            engine.stage(self.pool, self.cancel, self.options, &mut stages, stage.samples)?;
        }
        Ok(stages.finish(self.pool, self.wants.influence, self.sink))
    }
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
    /// Steps of the open stage recorded so far (a merge of parts fills a
    /// stage window by window).
    filled: usize,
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

/// One stage of a run until precise: the samples it adds to each series
/// still short of its target.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stage {
    /// 0 for the pilot, then one per later check point.
    pub index: usize,
    pub samples: Range<usize>,
    /// The series that run it, in the study's order.
    pub series: Vec<Series>,
}

impl Stage {
    /// The indices in `parts` (as [`super::precise_parts`] lists them) of
    /// the parts that run this stage: the nominal part with the pilot, and
    /// the stage's shards of each series that runs it.
    pub fn part_indices(&self, parts: &[(usize, Part)]) -> Vec<u32> {
        let runs = |part: &Part| match part {
            Part::Nominal => self.index == 0,
            Part::Samples { series, .. } => self.series.contains(series),
        };
        parts
            .iter()
            .enumerate()
            .filter(|(_, (stage, part))| (*stage == self.index || *part == Part::Nominal) && runs(part))
            .map(|(i, _)| i as u32)
            .collect()
    }
}

/// A run until precise, stage by stage, whoever computes its samples: the
/// values every uncertain series has run so far (at every step, in sample
/// order), its checks, and its final windows. A stage is opened
/// ([`Stages::open`]), its samples recorded, then checked
/// ([`Stages::check`]), until no series takes more; [`Stages::finish`]
/// gives the final windows.
pub struct Stages {
    plan: Plan,
    precision: Precision,
    /// The samples each stage adds ([`Precision::stages`]).
    stages: Vec<Range<usize>>,
    level: f64,
    held: Vec<Held>,
    /// Checks made so far; the stage open is the one of check `checks`.
    checks: usize,
    /// The steps a final window starts from (the step, its time, the
    /// nominal series and the dispersions), from the pilot.
    steps: Vec<StepStats>,
    /// The dispersions of every step, from the pilot's nominal sample.
    sigmas: Vec<SigmaStep>,
    traces: Vec<TracePoint>,
}

impl Stages {
    /// A run of `plan`, which has a precision target, before its pilot.
    pub fn new(plan: &Plan) -> Stages {
        let precision = plan.precision.clone().expect("a run until precise has a precision target");
        let stages = precision.stages(plan.samples);
        let level = precision.level(stages.len());
        let total = plan.total_steps() as usize;
        let metrics = plan.metrics.len();
        let held = plan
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
                filled: 0,
            })
            .collect();
        Stages {
            plan: plan.clone(),
            precision,
            stages,
            level,
            held,
            checks: 0,
            steps: Vec::new(),
            sigmas: Vec::new(),
            traces: Vec::new(),
        }
    }

    /// Opens the next stage: the pilot first, then, after each check, the
    /// samples up to the next check point of the series still going;
    /// `None` once every series has stopped (or the budget is spent).
    pub fn open(&mut self) -> Option<Stage> {
        let index = self.checks;
        let samples = self.stages.get(index)?.clone();
        let mut series = Vec::new();
        for h in self.held.iter_mut().filter(|h| h.going) {
            debug_assert_eq!(h.samples, samples.start, "a stage continues where the series stands");
            h.samples = samples.end;
            h.filled = 0;
            if index == 0 {
                reserve(h, self.precision.max_samples);
            }
            series.push(h.series);
        }
        (!series.is_empty()).then_some(Stage { index, samples, series })
    }

    /// Checks every series still going over the samples it holds, and stops
    /// those that reached the target (or the budget); what each series'
    /// last check found.
    pub fn check(&mut self, pool: &ThreadPool) -> Vec<(Series, SeriesPrecision)> {
        let (i, checks) = (self.checks, self.stages.len());
        for h in self.held.iter_mut().filter(|h| h.going) {
            let (found, checked) = pool.install(|| check(&self.plan, &self.precision, h, self.level, i, checks));
            h.going = !found.reached && !found.budget_stopped && i + 1 < checks;
            h.found = Some(found);
            h.intervals = checked.assessed;
        }
        self.checks += 1;
        self.found()
    }

    fn found(&self) -> Vec<(Series, SeriesPrecision)> {
        self.held.iter().map(|h| (h.series, h.found.clone().expect("every series is checked"))).collect()
    }

    /// Records one window of the pilot's parts (the nominal part first,
    /// then each series' shards in sample order, as [`super::merge`] takes
    /// them); the pilot's window over its samples, a preview of the study.
    pub fn pilot_parts(&mut self, windows: &[PartWindow]) -> Result<Window, MergeError> {
        let preview = super::merge(&self.plan, windows)?;
        let nominal = &windows[0];
        self.sigmas.extend(nominal.steps.iter().filter_map(|s| s.sigma));
        self.steps.extend(preview.steps.iter().map(|s| StepStats { series: s.series[..1].to_vec(), ..s.clone() }));
        self.traces.extend(windows.iter().flat_map(|w| w.traces.iter().cloned()));
        self.record_parts(&windows[1..])?;
        Ok(preview)
    }

    /// Records one window of a later stage's parts: each series' shards of
    /// the stage in sample order, the steps of the stage's next window.
    pub fn stage_parts(&mut self, windows: &[PartWindow]) -> Result<(), MergeError> {
        self.traces.extend(windows.iter().flat_map(|w| w.traces.iter().cloned()));
        self.record_parts(windows)
    }

    fn record_parts(&mut self, windows: &[PartWindow]) -> Result<(), MergeError> {
        let stage = self.stages[self.checks].clone();
        let values = self.plan.metrics.len() + 1;
        let going = |series: Series| self.held.iter().any(|h| h.going && h.series == series);
        if let Some(stray) = windows.iter().find(|w| shard(&w.part).is_none_or(|(series, _)| !going(series))) {
            return Err(MergeError::Stray { part: stray.part.clone() });
        }
        for h in self.held.iter_mut().filter(|h| h.going) {
            let mine: Vec<&PartWindow> =
                windows.iter().filter(|w| shard(&w.part).is_some_and(|(s, _)| s == h.series)).collect();
            let held: Vec<Range<usize>> = mine.iter().filter_map(|w| shard(&w.part)).map(|(_, r)| r).collect();
            if !tiles(&held, &stage) {
                return Err(MergeError::Samples { series: h.series.name(), held, samples: stage.end });
            }
            let end = (h.filled + mine[0].steps.len()).min(h.steps.len());
            let expected: Vec<u64> = (h.filled as u64..end as u64).collect();
            for w in &mine {
                let found: Vec<u64> = w.steps.iter().map(|s| s.step).collect();
                if found != expected {
                    return Err(MergeError::Steps { part: w.part.clone(), found, expected });
                }
                if let Some(r) = w.steps.iter().flat_map(|s| &s.records).find(|r| r.columns.len() != values) {
                    return Err(MergeError::Values { part: w.part.clone(), found: r.columns.len(), expected: values });
                }
            }
            for (s, step) in h.steps[h.filled..end].iter_mut().enumerate() {
                for record in mine.iter().flat_map(|w| &w.steps[s].records).filter(|r| r.series == h.series) {
                    step.running += record.running;
                    step.redraws += record.redraws;
                    for (kept, column) in step.metrics.iter_mut().zip(&record.columns) {
                        kept.extend_from_slice(column);
                    }
                    step.cond.add(&record.columns[values - 1]);
                }
            }
            h.filled = end;
        }
        Ok(())
    }

    /// The last updates of the run, once every series has stopped: each
    /// series' intervals, its samples' influence (with `influence`), and
    /// the final windows; the tally of the whole run.
    pub fn finish(mut self, pool: &ThreadPool, influence: bool, sink: &mut dyn FnMut(Update)) -> Tally {
        let plan = &self.plan;
        sink(Update::Intervals(self.held.iter_mut().map(|h| (h.series, std::mem::take(&mut h.intervals))).collect()));
        if influence {
            sink(Update::Influence(influences(plan, &self.held)));
        }
        let mut tally = Tally::new(plan);
        tally.precise(self.found());
        let total = plan.total_steps() as usize;
        let mut traces = std::mem::take(&mut self.traces);
        traces.sort_by_key(|t| (t.step, t.series, t.sample));
        let mut steps = std::mem::take(&mut self.steps).into_iter();
        let mut traces = traces.into_iter().peekable();
        let mut start = 0;
        while start < total {
            let end = (start + plan.window_steps).min(total);
            let window_steps: Vec<StepStats> = steps.by_ref().take(end - start).collect();
            let reduced = final_steps(pool, &mut self.held, start..end);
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
            sink(Update::Final(window));
            start = end;
        }
        tally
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
    /// The pilot: the nominal sample and samples `pilot` of every uncertain
    /// series, run like a whole study; their values are kept in `stages`,
    /// and with `previews` each window goes to `sink`.
    #[allow(clippy::too_many_arguments)]
    fn pilot(
        &self,
        pool: &ThreadPool,
        cancel: &AtomicBool,
        options: &RunOptions,
        previews: bool,
        stages: &mut Stages,
        pilot: Range<usize>,
        sink: &mut dyn FnMut(Update),
    ) -> Result<(), RunError> {
        let mut runs = vec![self.series_run(Series::Nominal, 0..1)];
        runs.extend(stages.held.iter().map(|h| self.series_run(h.series, pilot.clone())));
        let total = self.plan.total_steps();
        let untraced = RunOptions { trace: 0, ..options.clone() };
        let empty = || Window { total_steps: total, steps: Vec::new(), traces: Vec::new() };
        let mut window = empty();
        self.windows(pool, cancel, &mut runs, None, &mut |event| match event {
            Event::Chunk { runs, steps, sigmas } => {
                stages.sigmas.extend(sigmas.iter().flatten().copied());
                // The nominal series alone, unless the pilot's windows are wanted.
                let reduced = if previews { runs } else { &runs[..1] };
                let from = window.steps.len();
                self.reduce_chunk(pool, reduced, steps.clone(), sigmas, &untraced, &mut window);
                stages.steps.extend(
                    window.steps[from..].iter().map(|s| StepStats { series: s.series[..1].to_vec(), ..s.clone() }),
                );
                for (s, k) in steps.clone().enumerate() {
                    self.trace(runs, s, k, options, &mut stages.traces);
                }
                record(pool, &runs[1..], &mut stages.held, steps);
            }
            Event::WindowEnd => {
                let done = std::mem::replace(&mut window, empty());
                if previews {
                    sink(Update::Pilot(done));
                }
            }
        })
    }

    /// Samples `samples` of every held series still going, kept in `stages`.
    fn stage(
        &self,
        pool: &ThreadPool,
        cancel: &AtomicBool,
        options: &RunOptions,
        stages: &mut Stages,
        samples: Range<usize>,
    ) -> Result<(), RunError> {
        let mut runs: Vec<_> =
            stages.held.iter().filter(|h| h.going).map(|h| self.series_run(h.series, samples.clone())).collect();
        let given = self.plan.model.runs_random_matrix().then_some(stages.sigmas.as_slice());
        let (held, traces) = (&mut stages.held, &mut stages.traces);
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

/// The series and samples of a shard; `None` for the nominal part.
fn shard(part: &Part) -> Option<(Series, Range<usize>)> {
    match part {
        Part::Nominal => None,
        Part::Samples { series, samples } => Some((*series, samples.clone())),
    }
}

/// Room for `more` samples' values at every step of `held`, so that the
/// kept values grow without copies. The pilot reserves the whole budget:
/// growing stage by stage copied every value kept so far at each stage,
/// onto freshly faulted pages, which made the checks cost a tenth of the
/// run (BENCHMARKS.md). The room is address space until a value is
/// written there (the operating system gives pages on first touch), and
/// validation bounds it by the same cap as the values themselves.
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
