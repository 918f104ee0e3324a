//! The lockstep Monte Carlo engine.
//!
//! All series of a study advance together, window by window: the nominal
//! sample first (it is the calibration's reference state), then the
//! calibration draws for those steps, then every sample of the uncertain
//! series on the caller's rayon pool. Each sample owns only its state; its
//! randomness comes from [`crate::rng`] by (seed, model, sample, step), and
//! statistics are reduced in sample order. Together these make the output
//! bit-identical for any number of threads, and memory proportional to the
//! number of samples, not to samples x steps.
//!
//! One concern per file: this one orchestrates windows and chunks;
//! [`step`] is the closed loop of a batch, advanced by one of the
//! [`integrator`]s; [`draw`] draws robots and germs and builds the plants;
//! [`calibration`] computes the dispersions; [`buffer`] holds the recorded
//! values and owns their index layout. The engine is generic over a
//! [`Batched<N>`] mechanism, reached once per run through
//! [`crate::mechanism::AnyMechanism::visit`].

mod buffer;
mod calibration;
mod closed_loop;
mod draw;
pub mod integrator;
mod options;
mod part;
mod reduce;
mod stability;
mod stages;
mod step;

use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::SVector;
use rayon::ThreadPool;
use rayon::prelude::*;

use crate::control::{NominalInput, reference, reference_acceleration};
use crate::factor::Lu;
use crate::lanes::{LANES, Lanes, Real, Simd};
use crate::mechanism::{Batched, Domain, MAX_METRICS, TORQUE_METRICS, Targets, Visit};
use crate::plan::{Controller, Plan};
use crate::rng::{self, Purpose};
use crate::stats::{Series, SigmaStep, StepStats, TracePoint, Window};
use crate::summary::{RunSummary, Tally};
use buffer::SampleBuffer;
use closed_loop::closed_loop;
use draw::Perturbed;
use reduce::{Column, series_step};
use step::{Germs, Law};

pub use calibration::{dispersion, dispersions, gravity_dispersion};
pub use integrator::refusal as integrator_refusal;
pub(crate) use options::guarded;
pub use options::{Fault, RunError, RunOptions, panic_message};
pub use part::{
    MergeError, Part, PartError, PartStep, PartWindow, SeriesRecord, merge, parts, precise_parts, run_part,
};
pub use stability::explicit_step_refusal;
pub use stages::{Stage, Stages, Update, Wants, run_precise};

/// Samples per parallel task. Fixed, so that nothing depends on the pool
/// size; small enough that a few hundred samples still split evenly over
/// the threads (a block is tens of microseconds per step, far above the cost
/// of a task).
const BLOCK: usize = 16;
/// Most values recorded per sample and step: the metrics, then cond(E~).
const MAX_VALUES: usize = MAX_METRICS + 1;

/// What the `track_*` and `dev_*` metrics of one step compare a state with
/// (with the task's final pose, the three [`Targets`]): the reference at
/// the step's time, and the nominal sample at the step.
struct StepTargets<T> {
    reference: T,
    nominal: T,
}
/// Upper bound on the per-window sample buffer, bytes; larger studies are
/// advanced in shorter chunks inside a window.
const BUFFER_BYTES: usize = 64 << 20;

/// Runs `plan` on `pool`, handing each window of statistics to `sink` as soon
/// as it is done. `cancel` is checked between windows.
pub fn run(
    plan: &Plan,
    pool: &ThreadPool,
    cancel: &AtomicBool,
    options: &RunOptions,
    sink: &mut dyn FnMut(Window),
) -> Result<RunSummary, RunError> {
    if plan.precision.is_some() {
        // The final windows only: the pilot's would be replaced by them.
        return run_precise(plan, pool, cancel, options, Wants::default(), &mut |update| {
            if let Update::Final(window) = update {
                sink(window);
            }
        });
    }
    let started = Instant::now();
    let mut tally = Tally::new(plan);
    let mut forward = |w: Window| {
        tally.add(&w);
        sink(w);
    };
    guarded(|| plan.mechanism.visit(Runner { plan, pool, cancel, options, sink: &mut forward }))?;
    Ok(tally.finish(started.elapsed().as_secs_f64()))
}

/// A run, waiting for its mechanism's fixed-size model.
struct Runner<'a> {
    plan: &'a Plan,
    pool: &'a ThreadPool,
    cancel: &'a AtomicBool,
    options: &'a RunOptions,
    sink: &'a mut dyn FnMut(Window),
}

impl Visit for Runner<'_> {
    type Output = Result<(), RunError>;

    fn visit<M: Batched<N>, const N: usize>(self, mechanism: &M) -> Result<(), RunError> {
        Engine::new(self.plan, mechanism, self.options).run(self.pool, self.cancel, self.options, self.sink)
    }
}

/// What [`Engine::windows`] reports as it goes.
enum Event<'r, P, const N: usize> {
    /// The buffers of `runs` hold `steps`, run with `sigmas`.
    Chunk { runs: &'r [SeriesRun<P, N>], steps: Range<u64>, sigmas: Option<Vec<SigmaStep>> },
    /// A window is complete.
    WindowEnd,
}

/// One sample's state.
#[derive(Clone, Copy, Debug)]
struct State<const N: usize> {
    z: SVector<f64, N>,
    zd: SVector<f64, N>,
    alive: bool,
}

/// Where a running sample may be (docs/model.md, "lost samples"): a
/// sample that leaves these bounds has diverged and is lost, so that no
/// statistic is ever taken over an infinite or meaningless state.
#[derive(Clone, Debug)]
struct Bounds<const N: usize> {
    /// `|zd_i| <= max_rate`.
    max_rate: f64,
    /// `z_i` within `[lower_i, upper_i]` (infinite where unbounded).
    lower: [f64; N],
    upper: [f64; N],
}

impl<const N: usize> Bounds<N> {
    /// Whether `state` still runs; a non-finite state, or one out of bounds, loses it.
    #[inline]
    fn admit(&self, state: &mut State<N>) -> bool {
        let rates = state.zd.iter().all(|x| x.abs() <= self.max_rate);
        let poses = (0..N).all(|i| state.z[i] >= self.lower[i] && state.z[i] <= self.upper[i]);
        // NaN fails both comparisons; an infinite value fails the rate's or the pose's.
        state.alive &= rates && poses;
        state.alive
    }
}

/// What a batch records at a step: per lane, the values (the first
/// `values` of the record) and redraws, or `None` for a lane without a
/// running sample.
type Records = [Option<([f64; MAX_VALUES], u32)>; LANES];

/// One series' samples and the values they recorded in the current chunk.
struct SeriesRun<P, const N: usize> {
    series: Series,
    /// The nominal series only: its last state in bounds, which the
    /// `dev_*` metrics measure from (a lost nominal sample leaves them its
    /// last pose rather than a state out of bounds).
    anchor: SVector<f64, N>,
    /// The study's index of `states[0]`: a part of a study holds samples
    /// `first..first + states.len()`, and a sample's randomness is keyed by
    /// this index, never by its place in the part.
    first: usize,
    states: Vec<State<N>>,
    /// Parameters drawn once per sample, prepared, with the redraws they
    /// took (parametric, `once_per_sample` only).
    params: Vec<(P, u32)>,
    buffer: SampleBuffer,
}

struct Engine<'a, M: Batched<N>, const N: usize> {
    plan: &'a Plan,
    mechanism: &'a M,
    simd: Simd,
    fault: Option<Fault>,
    bounds: Bounds<N>,
    nominal: M::Params,
    prepared: M::Prepared,
    /// The nominal robot in every lane.
    nominal_batch: M::Batch,
    /// The nominal `E~` and what the law needs of it, where it is the same at every state.
    constant_input: Option<NominalInput<N, Lanes>>,
    /// Whether that constant `E~` is diagonal (see `step::Law::diagonal_input`).
    diagonal_input: bool,
    perturbed: Vec<Perturbed>,
    z0: SVector<f64, N>,
    z_end: SVector<f64, N>,
    kp: [f64; N],
    kd: [f64; N],
    /// The commanded torques' saturation, where the task sets one.
    torque_limit: Option<[f64; N]>,
    target: M::Target,
    /// The metrics the mechanism writes for a state ([`crate::mechanism::Mechanism::state_metrics`]);
    /// the two torque metrics follow them.
    state_metrics: usize,
    /// Where each of the plan's metrics is among the mechanism's, in order.
    selected: Vec<usize>,
    /// Values recorded per sample and step: the plan's metrics, then cond(E~).
    values: usize,
    parametric_key: rng::Key,
    random_matrix_key: rng::Key,
    calibration_key: rng::Key,
}

impl<'a, M: Batched<N>, const N: usize> Engine<'a, M, N> {
    fn new(plan: &'a Plan, mechanism: &'a M, options: &RunOptions) -> Self {
        let nominal = mechanism.params(&plan.nominal);
        let mut perturbed = Vec::new();
        let mut index = 0;
        for def in mechanism.table() {
            for _ in 0..def.len() {
                let std = plan.parametric.std[index];
                if std > 0.0 {
                    let positive = def.domain == Domain::Positive;
                    perturbed.push(Perturbed { index, nominal: plan.nominal[index], std, positive });
                }
                index += 1;
            }
        }
        let vector = |v: &[f64]| SVector::<f64, N>::from_column_slice(v);
        let z_end = vector(&plan.task.z_end);
        let prepared = mechanism.prepare(&nominal, None);
        let all = mechanism.metric_names();
        assert!(all.len() <= MAX_METRICS, "validation caps the metrics at {MAX_METRICS}");
        let selected: Vec<usize> = plan
            .metrics
            .iter()
            .map(|m| all.iter().position(|a| a == m).expect("validation admits the mechanism's metrics only"))
            .collect();
        let nominal_batch = mechanism.batch([&prepared; LANES]);
        let z0 = vector(&plan.task.z0);
        let constant_input = mechanism.input_is_constant().then(|| {
            let (e, _) = mechanism.input_matrix_batch(&nominal_batch, &lanes_of(&[z0; LANES]));
            NominalInput::of(Lu::of(&e), &e)
        });
        let (lower, upper) = mechanism.coordinate_bounds();
        let bounds = Bounds {
            max_rate: plan.task.max_rate,
            lower: lower.try_into().expect("one bound per coordinate"),
            upper: upper.try_into().expect("one bound per coordinate"),
        };
        Engine {
            plan,
            mechanism,
            simd: options.simd,
            fault: options.fault,
            bounds,
            target: mechanism.target(&nominal, &z_end),
            nominal,
            nominal_batch,
            diagonal_input: constant_input.as_ref().is_some_and(|input| input.lu.is_diagonal()),
            constant_input,
            prepared,
            perturbed,
            z0,
            z_end,
            kp: plan.task.kp.as_slice().try_into().expect("validated gains have N elements"),
            kd: plan.task.kd.as_slice().try_into().expect("validated gains have N elements"),
            torque_limit: plan
                .task
                .torque_limit
                .as_ref()
                .map(|limit| limit.as_slice().try_into().expect("validated torque limits have N elements")),
            state_metrics: mechanism.state_metrics().len(),
            values: selected.len() + 1,
            selected,
            parametric_key: rng::key(plan.seed, Purpose::Parametric),
            random_matrix_key: rng::key(plan.seed, Purpose::RandomMatrix),
            calibration_key: rng::key(plan.seed, Purpose::Calibration),
        }
    }

    /// The whole study: every series, reduced window by window.
    fn run(
        &self,
        pool: &ThreadPool,
        cancel: &AtomicBool,
        options: &RunOptions,
        sink: &mut dyn FnMut(Window),
    ) -> Result<(), RunError> {
        let mut runs = vec![self.series_run(Series::Nominal, 0..1)];
        runs.extend(self.plan.model.uncertain_series().map(|series| self.series_run(series, 0..self.plan.samples)));
        let total = self.plan.total_steps();
        let mut window = Window { total_steps: total, steps: Vec::new(), traces: Vec::new() };
        self.windows(pool, cancel, &mut runs, None, &mut |event| match event {
            Event::Chunk { runs, steps, sigmas } => self.reduce_chunk(pool, runs, steps, sigmas, options, &mut window),
            Event::WindowEnd => sink(std::mem::replace(
                &mut window,
                Window { total_steps: total, steps: Vec::new(), traces: Vec::new() },
            )),
        })
    }

    /// Advances `runs` window by window, in chunks that bound the buffer,
    /// telling `event` of each chunk and each window's end. `given` holds
    /// the dispersions of every step for a part that runs random-matrix
    /// samples without the nominal series; otherwise they are computed
    /// beside the parametric series.
    fn windows(
        &self,
        pool: &ThreadPool,
        cancel: &AtomicBool,
        runs: &mut [SeriesRun<M::Prepared, N>],
        given: Option<&[SigmaStep]>,
        event: &mut dyn FnMut(Event<'_, M::Prepared, N>),
    ) -> Result<(), RunError> {
        let total = self.plan.total_steps();
        let per_step_bytes: usize = runs.iter().map(|r| r.states.len() * (self.values * 8 + 4)).sum();
        let chunk = (BUFFER_BYTES / per_step_bytes.max(1)).clamp(1, self.plan.window_steps) as u64;
        self.draw_once_per_sample(pool, runs);
        // A part without the nominal series still measures its `dev_*`
        // metrics from the nominal sample: it runs its own, unreported (one
        // sample beside many, and the same bits as the nominal part's).
        let mut shadow =
            (!runs.iter().any(|r| r.series == Series::Nominal)).then(|| self.series_run(Series::Nominal, 0..1));
        let mut window_start = 0;
        while window_start < total {
            if cancel.load(Ordering::Relaxed) {
                return Err(RunError::Cancelled(window_start));
            }
            let window_end = (window_start + self.plan.window_steps as u64).min(total);
            let mut chunk_start = window_start;
            while chunk_start < window_end {
                let steps = chunk_start..(chunk_start + chunk).min(window_end);
                let sigmas = given.map(|all| all[steps.start as usize..steps.end as usize].to_vec());
                let sigmas = self.advance_chunk(pool, runs, shadow.as_mut(), steps.clone(), sigmas);
                event(Event::Chunk { runs, steps: steps.clone(), sigmas });
                chunk_start = steps.end;
            }
            event(Event::WindowEnd);
            window_start = window_end;
        }
        Ok(())
    }

    fn series_run(&self, series: Series, samples: Range<usize>) -> SeriesRun<M::Prepared, N> {
        let start = State { z: self.z0, zd: SVector::zeros(), alive: true };
        SeriesRun {
            series,
            anchor: self.z0,
            first: samples.start,
            states: vec![start; samples.len()],
            params: Vec::new(),
            buffer: SampleBuffer::new(samples.len(), self.values),
        }
    }

    /// Advances every series in `runs` over `steps`, filling their buffers;
    /// returns the dispersions of those steps when the random-matrix series
    /// runs (`sigmas` when given, else computed at the nominal states).
    /// `shadow` is the unreported nominal sample of a part without the
    /// nominal series.
    fn advance_chunk(
        &self,
        pool: &ThreadPool,
        runs: &mut [SeriesRun<M::Prepared, N>],
        shadow: Option<&mut SeriesRun<M::Prepared, N>>,
        steps: Range<u64>,
        sigmas: Option<Vec<SigmaStep>>,
    ) -> Option<Vec<SigmaStep>> {
        let (mut nominal, mut parametric, mut random_matrix) = (None, None, None);
        for run in runs.iter_mut() {
            match run.series {
                Series::Nominal => nominal = Some(run),
                Series::Parametric => parametric = Some(run),
                Series::RandomMatrix => random_matrix = Some(run),
            }
        }
        // A part of random-matrix samples is given its dispersions; the
        // nominal series (a whole run, or the nominal part) computes them.
        let calibrates = sigmas.is_none() && self.plan.model.runs_random_matrix() && nominal.is_some();
        let (nominal_states, targets) =
            self.advance_nominal(nominal.or(shadow).expect("a run or part has a nominal sample"), steps.clone());
        // The parametric series needs no dispersion: it runs beside the
        // calibration, in one parallel pass with one barrier.
        let (computed, ()) = pool.install(|| {
            rayon::join(
                || calibrates.then(|| self.sigmas(pool, &nominal_states, steps.clone())),
                || {
                    if let Some(run) = parametric {
                        self.advance_series(pool, run, steps.clone(), &[], &targets);
                    }
                },
            )
        });
        let sigmas = sigmas.or(computed);
        if let Some(run) = random_matrix {
            let germs: Vec<Germs<N>> = sigmas
                .as_deref()
                .expect("random-matrix samples have their dispersions")
                .iter()
                .map(|s| self.germs(s))
                .collect();
            self.advance_series(pool, run, steps, &germs, &targets);
        }
        sigmas
    }

    /// Reduces the buffers of `runs` over `steps` into statistics appended to `window`.
    fn reduce_chunk(
        &self,
        pool: &ThreadPool,
        runs: &[SeriesRun<M::Prepared, N>],
        steps: Range<u64>,
        sigmas: Option<Vec<SigmaStep>>,
        options: &RunOptions,
        window: &mut Window,
    ) {
        let len = (steps.end - steps.start) as usize;
        let values = self.values;
        let metrics = values - 1;
        let tasks: Vec<(usize, usize, usize)> =
            (0..len).flat_map(|s| (0..runs.len()).flat_map(move |r| (0..values).map(move |v| (s, r, v)))).collect();
        let columns: Vec<Column> = pool.install(|| {
            tasks.par_iter().map(|&(s, r, v)| Column::of(&mut runs[r].buffer.column(s, v), v < metrics)).collect()
        });
        let mut columns = columns.chunks(values);
        for (s, k) in steps.clone().enumerate() {
            let series = runs
                .iter()
                .map(|run| {
                    let columns = columns.next().expect("one column set per series and step");
                    let buffer = &run.buffer;
                    series_step(run.series, buffer.samples() as u64, buffer.running(s), buffer.redraws(s), columns)
                })
                .collect();
            let sigma = sigmas.as_ref().map(|v| v[s]);
            window.steps.push(StepStats { step: k, t: k as f64 * self.plan.task.dt, series, sigma });
            self.trace(runs, s, k, options, &mut window.traces);
        }
    }

    /// The traced samples' values at chunk step `s` (study step `k`): the
    /// study's first `options.trace` samples of each series, wherever they are held.
    fn trace(
        &self,
        runs: &[SeriesRun<M::Prepared, N>],
        s: usize,
        k: u64,
        options: &RunOptions,
        traces: &mut Vec<TracePoint>,
    ) {
        for run in runs {
            for j in run.first..options.trace.min(run.first + run.states.len()) {
                let values = run.buffer.trace(s, j - run.first);
                traces.push(TracePoint { series: run.series, sample: j as u64, step: k, values });
            }
        }
    }

    /// The nominal sample over `steps`; returns its state at the start of
    /// each step, and what every series' metrics compare with at each step.
    fn advance_nominal(
        &self,
        run: &mut SeriesRun<M::Prepared, N>,
        steps: Range<u64>,
    ) -> (Vec<State<N>>, Vec<StepTargets<M::Target>>) {
        let len = (steps.end - steps.start) as usize;
        run.buffer.start_chunk(len);
        let mut seen = Vec::with_capacity(len);
        let mut targets = Vec::with_capacity(len);
        for (s, k) in steps.enumerate() {
            let state = run.states[0];
            if self.bounds.admit(&mut state.clone()) {
                run.anchor = state.z;
            }
            seen.push(state);
            let (z_ref, _) = reference(&self.plan.task, &self.z0, &self.z_end, k as f64 * self.plan.task.dt);
            let step = StepTargets {
                reference: self.mechanism.target(&self.nominal, &z_ref),
                nominal: self.mechanism.target(&self.nominal, &run.anchor),
            };
            let [recorded, ..] = self.advance_group(Series::Nominal, 0, k, &mut run.states[..1], &[], None, &step);
            run.buffer.whole().record(s, 0, recorded.as_ref());
            targets.push(step);
        }
        (seen, targets)
    }

    /// Every sample of an uncertain series over `steps`, in parallel blocks.
    /// A block advances step by step, its samples [`LANES`] at a time.
    fn advance_series(
        &self,
        pool: &ThreadPool,
        run: &mut SeriesRun<M::Prepared, N>,
        steps: Range<u64>,
        germs: &[Germs<N>],
        targets: &[StepTargets<M::Target>],
    ) {
        let len = (steps.end - steps.start) as usize;
        run.buffer.start_chunk(len);
        let (series, run_first) = (run.series, run.first);
        let params = &run.params;
        let states = &mut run.states;
        let buffer = &mut run.buffer;
        pool.install(|| {
            states.par_chunks_mut(BLOCK).zip(buffer.blocks()).enumerate().for_each(|(b, (states, mut block))| {
                for (s, k) in steps.clone().enumerate() {
                    if b == 0 && self.fault.is_some_and(|f| f.panic_at_step == k) {
                        panic!("{} at step {k}", Fault::MESSAGE);
                    }
                    for (g, group) in states.chunks_mut(LANES).enumerate() {
                        let local = b * BLOCK + g * LANES;
                        let first = run_first + local;
                        let once = params.get(local..).unwrap_or_default();
                        let records = self.advance_group(series, first, k, group, once, germs.get(s), &targets[s]);
                        for (l, recorded) in records.iter().enumerate().take(group.len()) {
                            block.record(s, g * LANES + l, recorded.as_ref());
                        }
                    }
                }
            });
        });
    }

    /// Records up to [`LANES`] samples of `series` at step `k` (sample
    /// `first` in lane 0) and advances them to `k + 1`, all lanes at once.
    /// `once` holds the robots drawn once per sample, from sample `first` on;
    /// `targets` what the metrics compare with at step `k`.
    ///
    /// The whole step is one wide region: the batches of matrices that pass
    /// from one stage to the next (kilobytes at seven joints) then stay where
    /// they are, instead of being copied out of and into each stage's call.
    #[allow(clippy::too_many_arguments)]
    fn advance_group(
        &self,
        series: Series,
        first: usize,
        k: u64,
        group: &mut [State<N>],
        once: &[(M::Prepared, u32)],
        germs: Option<&Germs<N>>,
        targets: &StepTargets<M::Target>,
    ) -> Records {
        // The kernels below are `#[inline(always)]` into this region, except
        // the parametric draws, which dispatch on their own.
        self.simd.run_for::<N, _>(
            #[inline(always)]
            || {
                let live: [bool; LANES] =
                    std::array::from_fn(|l| group.get_mut(l).is_some_and(|s| self.bounds.admit(s)));
                // Lanes without a running sample compute at the start, and are thrown away.
                let z_each: [SVector<f64, N>; LANES] =
                    std::array::from_fn(|l| if live[l] { group[l].z } else { self.z0 });
                let zd_each: [SVector<f64, N>; LANES] =
                    std::array::from_fn(|l| if live[l] { group[l].zd } else { SVector::zeros() });
                let (z, zd) = (lanes_of(&z_each), lanes_of(&zd_each));
                let plants = self.plants(series, first, k, (&z_each, &zd_each), (&z, &zd), live, once);
                let factors = germs.filter(|_| series == Series::RandomMatrix).map(|g| self.germ_factors(g, first, k));
                let dt = self.plan.task.dt;
                let t_law = integrator::law_time(self.plan.task.integrator, k, dt);
                let (z_ref, zd_ref) = reference(&self.plan.task, &self.z0, &self.z_end, t_law);
                let error = std::array::from_fn(|i| Lanes::splat(z_ref[i]) - z[i]);
                let error_rate = std::array::from_fn(|i| Lanes::splat(zd_ref[i]) - zd[i]);
                let zdd_ref = match self.plan.task.controller {
                    Controller::ComputedTorque => {
                        reference_acceleration(&self.plan.task, &self.z0, &self.z_end, t_law).into()
                    }
                    _ => [0.0; N],
                };
                let law = Law {
                    controller: self.plan.task.controller,
                    kp: &self.kp,
                    kd: &self.kd,
                    torque_limit: self.torque_limit.as_ref(),
                    zdd_ref,
                    constant_input: self.constant_input.as_ref(),
                    diagonal_input: self.diagonal_input,
                    integrator: self.plan.task.integrator,
                };
                let stepped = closed_loop(&plants, factors.as_ref(), (z, zd), (error, error_rate), &law, dt);
                let integrate = k < self.plan.task.steps as u64;
                let all = self.metric_values(&z, &stepped.tau, targets);
                std::array::from_fn(|l| {
                    let state = group.get_mut(l).filter(|_| live[l])?;
                    if !(plants.e_closes[l] && plants.plant.closes[l] && stepped.regular[l]) {
                        state.alive = false;
                        return None;
                    }
                    // A state in bounds can still overflow a metric (a squared error, a torque):
                    // every metric is judged, reported or not, so that a selection changes no number.
                    if !all[l][..self.state_metrics + TORQUE_METRICS.len()].iter().all(|x| x.is_finite()) {
                        state.alive = false;
                        return None;
                    }
                    let mut values = [0.0; MAX_VALUES];
                    for (value, &m) in values.iter_mut().zip(&self.selected) {
                        *value = all[l][m];
                    }
                    values[self.selected.len()] = stepped.cond.0[l];
                    if integrate {
                        state.z = lane(&stepped.z, l);
                        state.zd = lane(&stepped.zd, l);
                    }
                    Some((values, plants.redraws[l]))
                })
            },
        )
    }

    /// Every metric of the mechanism for each lane at the states `z` (its
    /// state metrics, then [`TORQUE_METRICS`] of the commanded `tau`);
    /// those of lanes that end here are dropped. Inlined into
    /// [`Engine::advance_group`]'s wide region.
    #[inline(always)]
    fn metric_values(
        &self,
        z: &[Lanes; N],
        tau: &[Lanes; N],
        targets: &StepTargets<M::Target>,
    ) -> [[f64; MAX_METRICS]; LANES] {
        let mut all = [[0.0; MAX_METRICS]; LANES];
        let targets = Targets { end: &self.target, reference: &targets.reference, nominal: &targets.nominal };
        let out = all.each_mut().map(|v| &mut v[..self.state_metrics]);
        self.mechanism.metrics_batch(&self.nominal, &targets, z, out);
        for (l, values) in all.iter_mut().enumerate() {
            let (mut sum, mut largest) = (0.0, 0.0_f64);
            for t in tau {
                let x = t.0[l];
                sum += x * x;
                largest = largest.max(x.abs());
            }
            values[self.state_metrics] = sum.sqrt();
            values[self.state_metrics + 1] = largest;
        }
        all
    }
}

/// The lanes of a batch of vectors.
fn lanes_of<const N: usize>(v: &[SVector<f64, N>; LANES]) -> [Lanes; N] {
    std::array::from_fn(|i| Lanes(std::array::from_fn(|l| v[l][i])))
}

/// Lane `l` of a batch of vectors.
fn lane<const N: usize>(v: &[Lanes; N], l: usize) -> SVector<f64, N> {
    SVector::from_fn(|i, _| v[i].0[l])
}
