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

use std::ops::{Range, RangeInclusive};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::{SMatrix, SVector};
use rand::Rng;
use rayon::ThreadPool;
use rayon::prelude::*;

use crate::control::{pd_law, reference, semi_implicit_euler};
use crate::factor::{Lu, Square, cholesky_rows, cholesky_solve_rows, mul_rows};
use crate::lanes::{LANES, Lanes, Real, has_avx2};
use crate::mechanism::{Arm2r, Domain, Mechanism, MechanismKind, Pose, Prrr3, Reduced, ReducedBatch};
use crate::normal::Normal;
use crate::plan::{Plan, Resample, Schedule};
use crate::rng::{self, Purpose};
use crate::stats::{
    Extent, METRICS, Series, SeriesStep, SigmaStep, StepStats, StepSummary, Summary, TracePoint, Window,
};
use crate::summary::{RunSummary, Tally};
use crate::wishart::{Germ, GermFactor};

/// Samples per parallel task. Fixed, so that nothing depends on the pool
/// size; small enough that a few hundred samples still split evenly over
/// the threads (a block is tens of microseconds per step, far above the cost
/// of a task).
const BLOCK: usize = 16;
/// Values recorded per sample and step: the metrics, then cond(E~).
const VALUES: usize = METRICS.len() + 1;
/// Upper bound on the per-window sample buffer, bytes; larger studies are
/// advanced in shorter chunks inside a window.
const BUFFER_BYTES: usize = 64 << 20;

/// Knobs that change what is reported, never a number.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Report the per-step metrics of the first `trace` samples of each series.
    pub trace: usize,
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum RunError {
    #[error("cancelled before step {0}")]
    Cancelled(u64),
}

/// Runs `plan` on `pool`, handing each window of statistics to `sink` as soon
/// as it is done. `cancel` is checked between windows.
pub fn run(
    plan: &Plan,
    pool: &ThreadPool,
    cancel: &AtomicBool,
    options: &RunOptions,
    sink: &mut dyn FnMut(Window),
) -> Result<RunSummary, RunError> {
    let started = Instant::now();
    let mut tally = Tally::new(plan);
    let mut forward = |w: Window| {
        tally.add(&w);
        sink(w);
    };
    match plan.mechanism {
        MechanismKind::Prrr3 => Engine::<Prrr3, 4>::new(plan).run(pool, cancel, options, &mut forward)?,
        MechanismKind::Arm2r => Engine::<Arm2r, 2>::new(plan).run(pool, cancel, options, &mut forward)?,
    }
    Ok(tally.finish(started.elapsed().as_secs_f64()))
}

/// One sample's state.
#[derive(Clone, Copy, Debug)]
struct State<const N: usize> {
    z: SVector<f64, N>,
    zd: SVector<f64, N>,
    alive: bool,
}

/// Whether a sample still runs; a non-finite state loses it.
fn ready<const N: usize>(state: &mut State<N>) -> bool {
    state.alive &= state.z.iter().chain(state.zd.iter()).all(|x| x.is_finite());
    state.alive
}

/// The plants of a batch at one step, with what the controller needs.
struct Plants<const N: usize> {
    /// The nominal `E~` of each lane, all the controller knows, and whether it exists.
    e: Square<Lanes, N>,
    e_closes: [bool; LANES],
    /// What each lane integrates: the nominal robot (nominal and random-matrix
    /// series, whose germs perturb it later) or a drawn one.
    plant: ReducedBatch<N>,
    /// Truncation redraws of each lane's drawn robot.
    redraws: [u32; LANES],
}

/// What a batch records at a step: per lane, the values and redraws, or
/// `None` for a lane without a running sample.
type Records = [Option<([f64; VALUES], u32)>; LANES];

/// The germ samplers of one step.
struct Germs<const N: usize> {
    m: Germ<N>,
    c: Germ<N>,
    e: Germ<N>,
}

/// One series' samples and the values they recorded in the current chunk.
struct SeriesRun<P, const N: usize> {
    series: Series,
    states: Vec<State<N>>,
    /// Parameters drawn once per sample, prepared, with the redraws they
    /// took (parametric, `once_per_sample` only).
    params: Vec<(P, u32)>,
    /// Per block: `[step][value][sample in block]`, NaN for a lost sample.
    values: Vec<f64>,
    /// Per block: `[step][sample in block]`.
    redraws: Vec<u32>,
}

/// A parameter that the parametric model perturbs.
#[derive(Clone, Copy)]
struct Perturbed {
    index: usize,
    nominal: f64,
    std: f64,
    positive: bool,
}

impl Perturbed {
    /// The drawn value for the standard normal `z`, and whether it is
    /// admissible (a positive parameter must stay positive): the one place
    /// that says how a robot is drawn.
    #[inline(always)]
    fn value(&self, z: f64) -> (f64, bool) {
        let x = self.nominal + self.std * z;
        (x, !self.positive || x > 0.0)
    }
}

struct Engine<'a, M: Mechanism<N>, const N: usize> {
    plan: &'a Plan,
    nominal: M::Params,
    prepared: M::Prepared,
    /// The nominal robot in every lane.
    nominal_batch: M::Batch,
    perturbed: Vec<Perturbed>,
    z0: SVector<f64, N>,
    z_end: SVector<f64, N>,
    kp: [f64; N],
    kd: [f64; N],
    target: Pose,
    parametric_key: rng::Key,
    random_matrix_key: rng::Key,
    calibration_key: rng::Key,
}

impl<'a, M: Mechanism<N>, const N: usize> Engine<'a, M, N> {
    fn new(plan: &'a Plan) -> Self {
        let nominal = M::params(&plan.nominal);
        let mut perturbed = Vec::new();
        let mut index = 0;
        for def in M::TABLE {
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
        let prepared = M::prepare(&nominal, None);
        Engine {
            plan,
            nominal,
            prepared,
            nominal_batch: M::batch([&prepared; LANES]),
            perturbed,
            z0: vector(&plan.task.z0),
            z_end,
            kp: plan.task.kp.as_slice().try_into().expect("validated gains have N elements"),
            kd: plan.task.kd.as_slice().try_into().expect("validated gains have N elements"),
            target: M::pose(&nominal, &z_end),
            parametric_key: rng::key(plan.seed, Purpose::Parametric),
            random_matrix_key: rng::key(plan.seed, Purpose::RandomMatrix),
            calibration_key: rng::key(plan.seed, Purpose::Calibration),
        }
    }

    fn run(
        &self,
        pool: &ThreadPool,
        cancel: &AtomicBool,
        options: &RunOptions,
        sink: &mut dyn FnMut(Window),
    ) -> Result<(), RunError> {
        let total = self.plan.task.steps as u64 + 1;
        let mut runs = vec![self.series_run(Series::Nominal, 1)];
        if self.plan.model.runs_parametric() {
            runs.push(self.series_run(Series::Parametric, self.plan.samples));
        }
        if self.plan.model.runs_random_matrix() {
            runs.push(self.series_run(Series::RandomMatrix, self.plan.samples));
        }
        let per_step_bytes: usize = runs.iter().map(|r| r.states.len() * (VALUES * 8 + 4)).sum();
        let chunk = (BUFFER_BYTES / per_step_bytes.max(1)).clamp(1, self.plan.window_steps) as u64;
        self.draw_once_per_sample(pool, &mut runs);
        let mut window_start = 0;
        while window_start < total {
            if cancel.load(Ordering::Relaxed) {
                return Err(RunError::Cancelled(window_start));
            }
            let window_end = (window_start + self.plan.window_steps as u64).min(total);
            let mut window = Window { total_steps: total, steps: Vec::new(), traces: Vec::new() };
            let mut chunk_start = window_start;
            while chunk_start < window_end {
                let steps = chunk_start..(chunk_start + chunk).min(window_end);
                self.advance_chunk(pool, &mut runs, steps.clone(), options, &mut window);
                chunk_start = steps.end;
            }
            sink(window);
            window_start = window_end;
        }
        Ok(())
    }

    fn series_run(&self, series: Series, samples: usize) -> SeriesRun<M::Prepared, N> {
        let start = State { z: self.z0, zd: SVector::zeros(), alive: true };
        SeriesRun { series, states: vec![start; samples], params: Vec::new(), values: Vec::new(), redraws: Vec::new() }
    }

    /// In `once_per_sample` mode each parametric sample draws its robot before step 0.
    fn draw_once_per_sample(&self, pool: &ThreadPool, runs: &mut [SeriesRun<M::Prepared, N>]) {
        if self.plan.parametric.resample != Resample::OncePerSample {
            return;
        }
        let Some(run) = runs.iter_mut().find(|r| r.series == Series::Parametric) else { return };
        let drawn: Vec<Option<(M::Prepared, u32)>> = pool.install(|| {
            (0..run.states.len())
                .into_par_iter()
                .map(|j| {
                    let drawn = self.draw_params(&mut rng::stream(&self.parametric_key, j as u64, 0), &self.z0);
                    drawn.map(|(p, redraws)| (M::prepare(&p, Some(&self.prepared)), redraws))
                })
                .collect()
        });
        for (state, d) in run.states.iter_mut().zip(&drawn) {
            state.alive &= d.is_some();
        }
        run.params = drawn.into_iter().map(|d| d.unwrap_or((self.prepared, 0))).collect();
    }

    /// Advances every series over `steps` and appends their statistics to `window`.
    fn advance_chunk(
        &self,
        pool: &ThreadPool,
        runs: &mut [SeriesRun<M::Prepared, N>],
        steps: Range<u64>,
        options: &RunOptions,
        window: &mut Window,
    ) {
        let (nominal, uncertain) = runs.split_first_mut().expect("the nominal series always runs");
        let nominal_states = self.advance_nominal(nominal, steps.clone());
        let (mut parametric, mut random_matrix) = (None, None);
        for run in uncertain.iter_mut() {
            match run.series {
                Series::Parametric => parametric = Some(run),
                _ => random_matrix = Some(run),
            }
        }
        // The parametric series needs no dispersion: it runs beside the
        // calibration, in one parallel pass with one barrier.
        let (sigmas, ()) = pool.install(|| {
            rayon::join(
                || self.plan.model.runs_random_matrix().then(|| self.sigmas(pool, &nominal_states, steps.clone())),
                || {
                    if let Some(run) = parametric {
                        self.advance_series(pool, run, steps.clone(), &[]);
                    }
                },
            )
        });
        let germs: Vec<Germs<N>> = match &sigmas {
            Some(sigmas) => sigmas.iter().map(|s| self.germs(s)).collect(),
            None => Vec::new(),
        };
        if let Some(run) = random_matrix {
            self.advance_series(pool, run, steps.clone(), &germs);
        }
        let len = (steps.end - steps.start) as usize;
        let tasks: Vec<(usize, usize, usize)> =
            (0..len).flat_map(|s| (0..runs.len()).flat_map(move |r| (0..VALUES).map(move |v| (s, r, v)))).collect();
        let columns: Vec<Column> = pool.install(|| {
            tasks
                .par_iter()
                .map(|&(s, r, v)| {
                    let mut values = column(&runs[r], len, s, v);
                    if v < METRICS.len() {
                        Column::Metric(Summary::of(&mut values))
                    } else {
                        Column::Diagnostic(Extent::of(&values))
                    }
                })
                .collect()
        });
        let mut columns = columns.chunks(VALUES);
        for (s, k) in steps.clone().enumerate() {
            let series = runs
                .iter()
                .map(|run| series_step(run, len, s, columns.next().expect("one column set per series and step")))
                .collect();
            let sigma = sigmas.as_ref().map(|v| v[s]);
            window.steps.push(StepStats { step: k, t: k as f64 * self.plan.task.dt, series, sigma });
            for run in runs.iter() {
                for j in 0..options.trace.min(run.states.len()) {
                    window.traces.push(TracePoint {
                        series: run.series,
                        sample: j as u64,
                        step: k,
                        values: trace_values(run, len, s, j),
                    });
                }
            }
        }
    }

    /// The nominal sample over `steps`; returns its state at the start of each step.
    fn advance_nominal(&self, run: &mut SeriesRun<M::Prepared, N>, steps: Range<u64>) -> Vec<State<N>> {
        let len = (steps.end - steps.start) as usize;
        run.values.resize(len * VALUES, f64::NAN);
        run.redraws.resize(len, 0);
        let mut seen = Vec::with_capacity(len);
        for (s, k) in steps.enumerate() {
            seen.push(run.states[0]);
            let [recorded, ..] = self.advance_group(Series::Nominal, 0, k, &mut run.states[..1], &[], None);
            record(&mut run.values, &mut run.redraws, len, 1, s, 0, recorded);
        }
        seen
    }

    /// Every sample of an uncertain series over `steps`, in parallel blocks.
    /// A block advances step by step, its samples [`LANES`] at a time.
    fn advance_series(
        &self,
        pool: &ThreadPool,
        run: &mut SeriesRun<M::Prepared, N>,
        steps: Range<u64>,
        germs: &[Germs<N>],
    ) {
        let len = (steps.end - steps.start) as usize;
        let samples = run.states.len();
        run.values.resize(samples * len * VALUES, f64::NAN);
        run.redraws.resize(samples * len, 0);
        let series = run.series;
        let params = &run.params;
        pool.install(|| {
            run.states
                .par_chunks_mut(BLOCK)
                .zip(run.values.par_chunks_mut(BLOCK * len * VALUES))
                .zip(run.redraws.par_chunks_mut(BLOCK * len))
                .enumerate()
                .for_each(|(b, ((states, values), redraws))| {
                    let width = states.len();
                    for (s, k) in steps.clone().enumerate() {
                        for (g, group) in states.chunks_mut(LANES).enumerate() {
                            let first = b * BLOCK + g * LANES;
                            let once = params.get(first..).unwrap_or_default();
                            let records = self.advance_group(series, first, k, group, once, germs.get(s));
                            for (l, recorded) in records.into_iter().enumerate().take(group.len()) {
                                record(values, redraws, len, width, s, g * LANES + l, recorded);
                            }
                        }
                    }
                });
        });
    }

    /// Records up to [`LANES`] samples of `series` at step `k` (sample
    /// `first` in lane 0) and advances them to `k + 1`, all lanes at once.
    /// `once` holds the robots drawn once per sample, from sample `first` on.
    fn advance_group(
        &self,
        series: Series,
        first: usize,
        k: u64,
        group: &mut [State<N>],
        once: &[(M::Prepared, u32)],
        germs: Option<&Germs<N>>,
    ) -> Records {
        let live: [bool; LANES] = std::array::from_fn(|l| group.get_mut(l).is_some_and(ready));
        // Lanes without a running sample compute at the start, and are thrown away.
        let z_each: [SVector<f64, N>; LANES] = std::array::from_fn(|l| if live[l] { group[l].z } else { self.z0 });
        let zd_each: [SVector<f64, N>; LANES] =
            std::array::from_fn(|l| if live[l] { group[l].zd } else { SVector::zeros() });
        let (z, zd) = (lanes_of(&z_each), lanes_of(&zd_each));
        let plants = self.plants(series, first, k, (&z_each, &zd_each), (&z, &zd), live, once);
        let factors = germs.filter(|_| series == Series::RandomMatrix).map(|g| self.germ_factors(g, first, k));
        let dt = self.plan.task.dt;
        let (z_ref, zd_ref) = reference(&self.plan.task, &self.z0, &self.z_end, k as f64 * dt);
        let error = std::array::from_fn(|i| Lanes::splat(z_ref[i]) - z[i]);
        let error_rate = std::array::from_fn(|i| Lanes::splat(zd_ref[i]) - zd[i]);
        let gains = (&self.kp, &self.kd);
        let step = if has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { closed_loop_avx2(&plants, factors.as_ref(), (z, zd), (error, error_rate), gains, dt) }
        } else {
            closed_loop(&plants, factors.as_ref(), (z, zd), (error, error_rate), gains, dt)
        };
        let (z_next, zd_next, cond, regular) = step;
        let integrate = k < self.plan.task.steps as u64;
        std::array::from_fn(|l| {
            let state = group.get_mut(l).filter(|_| live[l])?;
            if !(plants.e_closes[l] && plants.plant.closes[l] && regular[l]) {
                state.alive = false;
                return None;
            }
            let mut values = [0.0; VALUES];
            values[..METRICS.len()].copy_from_slice(&self.metrics(&z_each[l]));
            values[METRICS.len()] = cond.0[l];
            if integrate {
                state.z = lane(&z_next, l);
                state.zd = lane(&zd_next, l);
            }
            Some((values, plants.redraws[l]))
        })
    }

    /// The plants of a batch of `series` at step `k`, at the states given
    /// both sample by sample and as lanes.
    #[allow(clippy::too_many_arguments)]
    fn plants(
        &self,
        series: Series,
        first: usize,
        k: u64,
        each: (&[SVector<f64, N>; LANES], &[SVector<f64, N>; LANES]),
        (z, zd): (&[Lanes; N], &[Lanes; N]),
        live: [bool; LANES],
        once: &[(M::Prepared, u32)],
    ) -> Plants<N> {
        if series != Series::Parametric {
            let plant = M::reduced_batch(&self.nominal_batch, z, zd);
            return Plants { e: plant.e, e_closes: plant.closes, plant, redraws: [0; LANES] };
        }
        let (e, e_closes) = M::input_matrix_batch(&self.nominal_batch, z);
        let (plant, redraws) = if once.is_empty() {
            let index = std::array::from_fn(|l| (first + l) as u64);
            self.draw_plants(&self.parametric_key, index, k, each, (z, zd), live)
        } else {
            let sets = std::array::from_fn(|l| once.get(l).map_or(&self.prepared, |(p, _)| p));
            // A robot drawn once reports its redraws at step 0, when it was drawn.
            let redraws = std::array::from_fn(|l| if k == 0 { once.get(l).map_or(0, |o| o.1) } else { 0 });
            (M::reduced_batch(&M::batch(sets), z, zd), redraws)
        };
        Plants { e, e_closes, plant, redraws }
    }

    /// The germ factors of a random-matrix batch at step `k`, `None` for an
    /// identity germ. Each sample draws `A_M`, `A_C`, `A_E` from its own
    /// stream; the lanes draw in lockstep (a lane without a sample draws a
    /// germ that nobody uses).
    fn germ_factors(&self, germs: &Germs<N>, first: usize, k: u64) -> GermFactors<N> {
        let mut streams = rng::streams(&self.random_matrix_key, std::array::from_fn(|l| (first + l) as u64), k);
        let all = [&germs.m, &germs.c, &germs.e];
        let mut drawn: GermFactors<N> = all.map(|germ| (!germ.is_identity()).then(GermFactor::unit_lanes));
        if has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { draw_germs_avx2(all, &mut streams, &mut drawn) }
        } else {
            draw_germs(all, &mut streams, &mut drawn)
        }
        drawn
    }

    /// The reported metrics at `z`, in [`METRICS`] order.
    fn metrics(&self, z: &SVector<f64, N>) -> [f64; 6] {
        let pose = M::pose(&self.nominal, z);
        let (dx, dy) = (pose.x - self.target.x, pose.y - self.target.y);
        // Errors are far from overflow: the plain root, not the slower `hypot`.
        let e_x = (dx * dx + dy * dy).sqrt();
        let e_phi = (pose.phi - self.target.phi).abs();
        [e_x, e_phi, pose.x, pose.y, pose.phi, pose.delta]
    }

    /// [`Engine::perturb`] in every lane of `streams` at once (the normals
    /// drawn in lockstep), written into the `live` lanes of `batch`; whether
    /// each lane's draw is admissible.
    #[inline(always)]
    fn perturb_lanes(&self, streams: &mut rng::Streams, live: [bool; LANES], batch: &mut M::Batch) -> [bool; LANES] {
        let normal = Normal::new();
        let mut admissible = [true; LANES];
        for q in &self.perturbed {
            let z = normal.draw_lanes(streams);
            for l in 0..LANES {
                let (x, ok) = q.value(z[l]);
                admissible[l] &= ok;
                if live[l] {
                    M::set_lane_param(batch, l, q.index, x);
                }
            }
        }
        admissible
    }

    /// The same code with 256-bit vectors (same operations, same bits).
    #[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2"))]
    fn perturb_lanes_avx2(
        &self,
        streams: &mut rng::Streams,
        live: [bool; LANES],
        batch: &mut M::Batch,
    ) -> [bool; LANES] {
        self.perturb_lanes(streams, live, batch)
    }

    /// One draw of the perturbed parameters; `None` if a positive one came out non-positive.
    fn perturb<R: Rng>(&self, rng: &mut R) -> Option<M::Params> {
        let (mut p, normal) = (self.nominal, Normal::new());
        let mut admissible = true;
        for q in &self.perturbed {
            let (x, ok) = q.value(normal.draw(rng));
            admissible &= ok;
            p.as_mut()[q.index] = x;
        }
        admissible.then_some(p)
    }

    /// A truncated-Gaussian robot for `once_per_sample`: redrawn until every
    /// loop closes at `z`.
    fn draw_params<R: Rng>(&self, rng: &mut R, z: &SVector<f64, N>) -> Option<(M::Params, u32)> {
        (0..=self.plan.parametric.max_redraws)
            .find_map(|attempt| self.perturb(rng).filter(|p| M::closes(p, z)).map(|p| (p, attempt as u32)))
    }

    /// The plant of a truncated-Gaussian draw at `(z, zd)`: redrawn until every
    /// loop closes (the reduced matrices exist exactly when it does), trying
    /// the draws numbered `attempts`.
    fn draw_plant<R: Rng>(
        &self,
        rng: &mut R,
        z: &SVector<f64, N>,
        zd: &SVector<f64, N>,
        attempts: RangeInclusive<u32>,
    ) -> Option<(Reduced<N>, u32)> {
        attempts.into_iter().find_map(|attempt| {
            self.perturb(rng)
                .and_then(|p| M::reduced_with(&M::prepare(&p, Some(&self.prepared)), z, zd))
                .map(|plant| (plant, attempt))
        })
    }

    /// [`Engine::draw_plant`] for the streams `index` at step `k`, with the
    /// first draw of every lane in one batch; a lane that is not `live` does
    /// not close.
    fn draw_plants(
        &self,
        key: &rng::Key,
        index: [u64; LANES],
        k: u64,
        (z_each, zd_each): (&[SVector<f64, N>; LANES], &[SVector<f64, N>; LANES]),
        (z, zd): (&[Lanes; N], &[Lanes; N]),
        live: [bool; LANES],
    ) -> (ReducedBatch<N>, [u32; LANES]) {
        let mut streams = rng::streams(key, index, k);
        // Each lane's first draw goes straight into the nominal batch; a lane
        // that is not admissible holds garbage until it is redrawn below.
        let mut batch = self.nominal_batch;
        let admissible = if has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { self.perturb_lanes_avx2(&mut streams, live, &mut batch) }
        } else {
            self.perturb_lanes(&mut streams, live, &mut batch)
        };
        for l in (0..LANES).filter(|&l| live[l]) {
            M::prepare_lane(&mut batch, l, &self.prepared);
        }
        let mut plants = M::reduced_batch(&batch, z, zd);
        let mut redraws = [0; LANES];
        for l in 0..LANES {
            if !live[l] {
                plants.closes[l] = false;
            } else if !admissible[l] || !plants.closes[l] {
                let max = self.plan.parametric.max_redraws as u32;
                let redrawn = self.draw_plant(&mut streams.lane(l), &z_each[l], &zd_each[l], 1..=max);
                plants.set(l, redrawn.as_ref().map(|(plant, _)| plant));
                redraws[l] = redrawn.map_or(0, |(_, n)| n);
            }
        }
        (plants, redraws)
    }

    /// The dispersions of every step in `steps`, calibrating where asked.
    fn sigmas(&self, pool: &ThreadPool, nominal_states: &[State<N>], steps: Range<u64>) -> Vec<SigmaStep> {
        let rm = &self.plan.random_matrix;
        let calibrated = rm.needs_calibration().then(|| self.calibrate(pool, nominal_states, steps.clone()));
        steps
            .enumerate()
            .map(|(s, k)| {
                let t = k as f64 * self.plan.task.dt;
                let mut clamped = 0;
                let mut pick = |schedule: &Schedule, which: usize| match schedule.at(t) {
                    Some(sigma) => sigma,
                    None => {
                        let raw = calibrated.as_ref().expect("calibrated schedules are calibrated")[s][which];
                        if raw > self.plan.calibration.sigma_max {
                            clamped += 1;
                            self.plan.calibration.sigma_max
                        } else {
                            raw
                        }
                    }
                };
                let sigma_m = pick(&rm.sigma_m, 0);
                let sigma_c = pick(&rm.sigma_c, 1);
                let sigma_e = pick(&rm.sigma_e, 2);
                SigmaStep { sigma_m, sigma_c, sigma_e, clamped }
            })
            .collect()
    }

    /// Raw (unclamped) calibrated dispersions of M~, C~, E~ at each step's nominal state.
    fn calibrate(&self, pool: &ThreadPool, nominal_states: &[State<N>], steps: Range<u64>) -> Vec<[f64; 3]> {
        let draws = self.plan.calibration.samples;
        let groups = draws.div_ceil(LANES);
        let first = steps.start;
        // One task per step, each reusing its thread's buffer of draws: a
        // chunk's draws all at once would be megabytes allocated and
        // page-faulted afresh at every chunk.
        pool.install(|| {
            nominal_states
                .par_iter()
                .enumerate()
                .map_init(Vec::new, |plants: &mut Vec<ReducedBatch<N>>, (s, state)| {
                    let each = ([state.z; LANES], [state.zd; LANES]);
                    let lanes = (lanes_of(&each.0), lanes_of(&each.1));
                    let key = &self.calibration_key;
                    plants.clear();
                    plants.extend((0..groups).map(|g| {
                        let live = std::array::from_fn(|l| state.alive && g * LANES + l < draws);
                        let index = std::array::from_fn(|l| (g * LANES + l) as u64);
                        self.draw_plants(key, index, first + s as u64, (&each.0, &each.1), (&lanes.0, &lanes.1), live).0
                    }));
                    dispersions(plants)
                })
                .collect()
        })
    }

    fn germs(&self, sigma: &SigmaStep) -> Germs<N> {
        let ensemble = self.plan.random_matrix.ensemble;
        Germs {
            m: Germ::new(ensemble, sigma.sigma_m),
            c: Germ::new(ensemble, sigma.sigma_c),
            e: Germ::new(ensemble, sigma.sigma_e),
        }
    }
}

/// The coordinates and rates of a batch, and their errors from the reference.
type Pair<const N: usize> = ([Lanes; N], [Lanes; N]);

/// One step of the closed loop for a batch: the PD law on the nominal `E~`,
/// the plant's load, and the integrator. Returns the next coordinates and
/// rates, cond(E~), and whether each lane's step exists (regular `E~`,
/// positive definite `M~`).
#[inline(always)]
fn closed_loop<const N: usize>(
    plants: &Plants<N>,
    factors: Option<&GermFactors<N>>,
    (z, zd): Pair<N>,
    (error, error_rate): Pair<N>,
    (kp, kd): (&[f64; N], &[f64; N]),
    dt: f64,
) -> ([Lanes; N], [Lanes; N], Lanes, [bool; LANES]) {
    // The controller knows only the nominal robot.
    let e_lu = Lu::of(&plants.e);
    let (tau, cond, regular) = pd_law(&e_lu, &plants.e, kp, kd, &error, &error_rate);
    let (mass, force, positive) = match factors {
        Some(factors) => random_load(&plants.plant, &e_lu, factors, &tau, &zd),
        None => plant_load(&plants.plant, &tau, &zd),
    };
    let zdd = cholesky_solve_rows(&mass, &force);
    let (mut z_next, mut zd_next) = (z, zd);
    semi_implicit_euler(&mut z_next, &mut zd_next, &zdd, dt);
    (z_next, zd_next, cond, Lanes::and(regular, positive))
}

/// The same code with 256-bit vectors (same operations, same bits).
#[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2"))]
fn closed_loop_avx2<const N: usize>(
    plants: &Plants<N>,
    factors: Option<&GermFactors<N>>,
    state: Pair<N>,
    errors: Pair<N>,
    gains: (&[f64; N], &[f64; N]),
    dt: f64,
) -> ([Lanes; N], [Lanes; N], Lanes, [bool; LANES]) {
    closed_loop(plants, factors, state, errors, gains, dt)
}

/// Draws the germs `all` of a batch, in order, into `drawn`.
#[inline(always)]
fn draw_germs<const N: usize>(all: [&Germ<N>; 3], streams: &mut rng::Streams, drawn: &mut GermFactors<N>) {
    for (germ, batch) in all.iter().zip(drawn) {
        if let Some(batch) = batch {
            germ.draw_lanes(streams, batch);
        }
    }
}

/// The same code with 256-bit vectors (same operations, same bits).
#[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2"))]
fn draw_germs_avx2<const N: usize>(all: [&Germ<N>; 3], streams: &mut rng::Streams, drawn: &mut GermFactors<N>) {
    draw_germs(all, streams, drawn)
}

/// The germ factors of `A_M`, `A_C`, `A_E` for a batch; `None` for an identity germ.
type GermFactors<const N: usize> = [Option<GermFactor<N, Lanes>>; 3];

/// What the integrator needs of a batch of plants, `M~ zdd = force`: the
/// Cholesky factor of `M~`, the force `E~ tau - C~ zd`, and whether `M~` is
/// positive definite.
type Load<const N: usize> = (Square<Lanes, N>, [Lanes; N], [bool; LANES]);

/// The load of plants used as they are.
#[inline(always)]
fn plant_load<const N: usize>(plant: &ReducedBatch<N>, tau: &[Lanes; N], zd: &[Lanes; N]) -> Load<N> {
    let (mass, positive) = cholesky_rows(&plant.m);
    let (e_tau, c_zd) = (mul_rows(&plant.e, tau), mul_rows(&plant.c, zd));
    (mass, std::array::from_fn(|i| e_tau[i] - c_zd[i]), positive)
}

/// The random-matrix plant (docs/model.md Eq. 15, 16), `M = L A_M Lᵀ`,
/// `C = (P L) A_C U`, `E = (P L) A_E U`, as the integrator uses it. The
/// germs stay factored (`A = s T Tᵀ`): `C zd` and `E tau` are products of
/// triangular factors with vectors, and the Cholesky factor of `M` is
/// `sqrt(s) L T`, so no perturbed matrix is ever formed or factorized again.
/// An identity germ leaves its matrix exactly nominal.
#[inline(always)]
fn random_load<const N: usize>(
    nominal: &ReducedBatch<N>,
    e_lu: &Lu<N, Lanes>,
    [a_m, a_c, a_e]: &GermFactors<N>,
    tau: &[Lanes; N],
    zd: &[Lanes; N],
) -> Load<N> {
    let (l, positive) = cholesky_rows(&nominal.m);
    let (mass, positive) = match a_m {
        None => (l, positive),
        Some(a) => {
            let (factor, diagonal) = a.congruence_cholesky(&l);
            (factor, Lanes::and(positive, diagonal))
        }
    };
    let c_zd = match a_c {
        None => mul_rows(&nominal.c, zd),
        Some(a) => {
            let lu = Lu::of(&nominal.c);
            lu.pl_times(&a.apply(&lu.u_times(zd)))
        }
    };
    let e_tau = match a_e {
        None => mul_rows(&nominal.e, tau),
        Some(a) => e_lu.pl_times(&a.apply(&e_lu.u_times(tau))),
    };
    (mass, std::array::from_fn(|i| e_tau[i] - c_zd[i]), positive)
}

/// The lanes of a batch of vectors.
fn lanes_of<const N: usize>(v: &[SVector<f64, N>; LANES]) -> [Lanes; N] {
    std::array::from_fn(|i| Lanes(std::array::from_fn(|l| v[l][i])))
}

/// Lane `l` of a batch of vectors.
fn lane<const N: usize>(v: &[Lanes; N], l: usize) -> SVector<f64, N> {
    SVector::from_fn(|i, _| v[i].0[l])
}

/// Normalized dispersion `sqrt(mean ||A_j - mean||^2_F / ||mean||^2_F)` (0 for a zero mean).
pub fn dispersion<'m, const N: usize>(matrices: impl Iterator<Item = &'m SMatrix<f64, N, N>> + Clone) -> f64 {
    let count = matrices.clone().count();
    if count == 0 {
        return 0.0;
    }
    let mean = matrices.clone().fold(SMatrix::<f64, N, N>::zeros(), |acc, a| acc + a) / count as f64;
    let scale = mean.norm_squared();
    if scale == 0.0 {
        return 0.0;
    }
    let spread = matrices.map(|a| (a - mean).norm_squared()).sum::<f64>() / count as f64;
    (spread / scale).sqrt()
}

/// [`dispersion`] of `M~`, `C~` and `E~` over the lanes of `batches` whose
/// loops close, summed lane-wise where the batches hold them (no matrix is
/// copied out of its lanes). The order of every sum is fixed by the batches
/// alone, so the result does not depend on the threads either.
pub fn dispersions<const N: usize>(batches: &[ReducedBatch<N>]) -> [f64; 3] {
    let count = batches.iter().flat_map(|b| b.closes).filter(|&c| c).count();
    if count == 0 {
        return [0.0; 3];
    }
    fn part<const N: usize>(b: &ReducedBatch<N>, which: usize) -> &Square<Lanes, N> {
        match which {
            0 => &b.m,
            1 => &b.c,
            _ => &b.e,
        }
    }
    // A lane that does not close holds garbage (perhaps NaN): its bits are
    // masked to +0, never scaled by 0.
    let masks: Vec<[u64; LANES]> = batches.iter().map(|b| b.closes.map(|c| if c { u64::MAX } else { 0 })).collect();
    let closing =
        |mask: &[u64; LANES], x: Lanes| Lanes(std::array::from_fn(|l| f64::from_bits(x.0[l].to_bits() & mask[l])));
    let total = |x: Lanes| x.0.iter().sum::<f64>();
    std::array::from_fn(|which| {
        let mut sum = [[Lanes::zero(); N]; N];
        for (b, mask) in batches.iter().zip(&masks) {
            let a = part(b, which);
            for (row, a_row) in sum.iter_mut().zip(a) {
                for (s, &x) in row.iter_mut().zip(a_row) {
                    *s += closing(mask, x);
                }
            }
        }
        let mean = sum.map(|row| row.map(|s| total(s) / count as f64));
        let scale: f64 = mean.iter().flatten().map(|x| x * x).sum();
        if scale == 0.0 {
            return 0.0;
        }
        let mut spread = Lanes::zero();
        for (b, mask) in batches.iter().zip(&masks) {
            let a = part(b, which);
            for (a_row, mean_row) in a.iter().zip(&mean) {
                for (&x, &m) in a_row.iter().zip(mean_row) {
                    let d = closing(mask, x - Lanes::splat(m));
                    spread += d * d;
                }
            }
        }
        (total(spread) / count as f64 / scale).sqrt()
    })
}

/// The statistics of one recorded value at one step: a metric's full
/// summary, or the mean and range of the condition number.
#[derive(Clone, Copy)]
enum Column {
    Metric(Option<Summary>),
    Diagnostic(Option<Extent>),
}

/// Writes one sample's record at chunk step `s` into its block's buffers.
fn record(
    values: &mut [f64],
    redraws: &mut [u32],
    len: usize,
    width: usize,
    s: usize,
    jj: usize,
    recorded: Option<([f64; VALUES], u32)>,
) {
    debug_assert!(values.len() == len * VALUES * width);
    for v in 0..VALUES {
        values[(s * VALUES + v) * width + jj] = recorded.map_or(f64::NAN, |(x, _)| x[v]);
    }
    redraws[s * width + jj] = recorded.map_or(0, |(_, r)| r);
}

/// Where sample `j`'s block starts in a series' buffers, and the block's width.
fn block_of(samples: usize, j: usize) -> (usize, usize, usize) {
    let b = j / BLOCK;
    (b, j % BLOCK, (samples - b * BLOCK).min(BLOCK))
}

/// The running samples' values of value `v` at chunk step `s`, in sample order.
fn column<P, const N: usize>(run: &SeriesRun<P, N>, len: usize, s: usize, v: usize) -> Vec<f64> {
    let samples = run.states.len();
    let mut out = Vec::with_capacity(samples);
    for b in 0..samples.div_ceil(BLOCK) {
        let width = (samples - b * BLOCK).min(BLOCK);
        let base = b * BLOCK * len * VALUES + (s * VALUES + v) * width;
        out.extend(run.values[base..base + width].iter().copied().filter(|x| !x.is_nan()));
    }
    out
}

fn trace_values<P, const N: usize>(run: &SeriesRun<P, N>, len: usize, s: usize, j: usize) -> Option<[f64; 6]> {
    let samples = run.states.len();
    let (b, jj, width) = block_of(samples, j);
    let base = b * BLOCK * len * VALUES;
    let first = run.values[base + s * VALUES * width + jj];
    (!first.is_nan()).then(|| std::array::from_fn(|v| run.values[base + (s * VALUES + v) * width + jj]))
}

/// Assembles one series' statistics at chunk step `s` from its column summaries.
fn series_step<P, const N: usize>(run: &SeriesRun<P, N>, len: usize, s: usize, columns: &[Column]) -> SeriesStep {
    let samples = run.states.len();
    let n = column_count(run, len, s);
    let mut redraws = 0u64;
    for b in 0..samples.div_ceil(BLOCK) {
        let width = (samples - b * BLOCK).min(BLOCK);
        let base = b * BLOCK * len + s * width;
        redraws += run.redraws[base..base + width].iter().map(|&r| u64::from(r)).sum::<u64>();
    }
    let metrics = columns[..METRICS.len()].iter().map(|c| match c {
        Column::Metric(summary) => *summary,
        Column::Diagnostic(_) => unreachable!("metrics come first"),
    });
    let stats = metrics.collect::<Option<Vec<Summary>>>().map(|m| {
        let Column::Diagnostic(Some(cond)) = columns[METRICS.len()] else {
            unreachable!("cond is present whenever metrics are")
        };
        StepSummary { metrics: m.try_into().expect("six metrics"), cond_mean: cond.mean, cond_max: cond.max }
    });
    SeriesStep { series: run.series, n: n as u64, lost: (samples - n) as u64, redraws, stats }
}

fn column_count<P, const N: usize>(run: &SeriesRun<P, N>, len: usize, s: usize) -> usize {
    let samples = run.states.len();
    (0..samples.div_ceil(BLOCK))
        .map(|b| {
            let width = (samples - b * BLOCK).min(BLOCK);
            let base = b * BLOCK * len * VALUES + s * VALUES * width;
            run.values[base..base + width].iter().filter(|x| !x.is_nan()).count()
        })
        .sum()
}
