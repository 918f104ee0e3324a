//! Drawing robots and germs: the parametric model's truncated-Gaussian
//! robots (docs/model.md section 5), written straight into their lanes, and
//! the random-matrix germs of a batch, each sample from its own stream, and
//! the plants of a batch that the closed loop steps.

use std::ops::RangeInclusive;

use nalgebra::SVector;
use rand::Rng;
use rayon::ThreadPool;
use rayon::prelude::*;

use super::step::{GermFactors, Germs, Plants};
use super::{Engine, SeriesRun};
use crate::lanes::{LANES, Lanes};
use crate::mechanism::{Batched, Reduced, ReducedBatch};
use crate::normal::Normal;
use crate::plan::{Controller, Resample};
use crate::rng;
use crate::stats::{Series, SigmaStep};
use crate::wishart::{Germ, GermFactor, GravityGerm};

/// A parameter that the parametric model perturbs.
#[derive(Clone, Copy)]
pub(super) struct Perturbed {
    pub(super) index: usize,
    pub(super) nominal: f64,
    pub(super) std: f64,
    pub(super) positive: bool,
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

impl<M: Batched<N>, const N: usize> Engine<'_, M, N> {
    /// In `once_per_sample` mode each parametric sample draws its robot before step 0.
    pub(super) fn draw_once_per_sample(&self, pool: &ThreadPool, runs: &mut [SeriesRun<M::Prepared, N>]) {
        if self.plan.parametric.resample != Resample::OncePerSample {
            return;
        }
        let Some(run) = runs.iter_mut().find(|r| r.series == Series::Parametric) else { return };
        let drawn: Vec<Option<(M::Prepared, u32)>> = pool.install(|| {
            (0..run.states.len())
                .into_par_iter()
                .map(|j| {
                    let sample = (run.first + j) as u64;
                    let drawn = self.draw_params(&mut rng::stream(&self.parametric_key, sample, 0), &self.z0);
                    drawn.map(|(p, redraws)| (self.mechanism.prepare(&p, Some(&self.prepared)), redraws))
                })
                .collect()
        });
        for (state, d) in run.states.iter_mut().zip(&drawn) {
            state.alive &= d.is_some();
        }
        run.params = drawn.into_iter().map(|d| d.unwrap_or_else(|| (self.prepared.clone(), 0))).collect();
    }

    /// The germ factors of a random-matrix batch at step `k`, `None` for an
    /// identity germ. Each sample draws `A_M`, `A_C`, `A_E` and then the
    /// gravity germ from its own stream (so a robot without gravity draws
    /// exactly what it drew before there was one); the lanes draw in
    /// lockstep (a lane without a sample draws a germ that nobody uses).
    /// Inlined into [`Engine::advance_group`]'s wide region.
    ///
    /// Germs held once per sample are drawn from the sample's stream of
    /// step 0 at every step: with the constant dispersions validation
    /// demands of them, the same germ, bit for bit, and nothing to store.
    #[inline(always)]
    pub(super) fn germ_factors(&self, germs: &Germs<N>, first: usize, k: u64) -> GermFactors<N> {
        let step = if self.plan.random_matrix.resample == Resample::OncePerSample { 0 } else { k };
        let mut streams = rng::streams(&self.random_matrix_key, std::array::from_fn(|l| (first + l) as u64), step);
        let all = [&germs.m, &germs.c, &germs.e];
        let mut drawn = all.map(|germ| (!germ.is_identity()).then(GermFactor::unit_lanes));
        draw_germs(all, &mut streams, &mut drawn);
        let gravity = germs.g.filter(|g| !g.is_identity()).map(|g| g.draw_lanes(&mut streams));
        GermFactors { matrices: drawn, gravity }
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
                    self.mechanism.set_lane_param(batch, l, q.index, x);
                }
            }
        }
        admissible
    }

    /// One draw of the perturbed parameters; `None` if a positive one came out non-positive.
    fn perturb<R: Rng>(&self, rng: &mut R) -> Option<M::Params> {
        let (mut p, normal) = (self.nominal.clone(), Normal::new());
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
            .find_map(|attempt| self.perturb(rng).filter(|p| self.mechanism.closes(p, z)).map(|p| (p, attempt as u32)))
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
                .and_then(|p| self.mechanism.reduced_with(&self.mechanism.prepare(&p, Some(&self.prepared)), z, zd))
                .map(|plant| (plant, attempt))
        })
    }

    /// [`Engine::draw_plant`] for the streams `index` at step `k`, with the
    /// first draw of every lane in one batch; a lane that is not `live` does
    /// not close.
    pub(super) fn draw_plants(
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
        let mut batch = self.nominal_batch.clone();
        let m = self.mechanism;
        let admissible = self.simd.run_for::<N, _>(
            #[inline(always)]
            || self.perturb_lanes(&mut streams, live, &mut batch),
        );
        for l in (0..LANES).filter(|&l| live[l]) {
            m.prepare_lane(&mut batch, l, &self.prepared);
        }
        let mut plants = self.simd.run_for::<N, _>(
            #[inline(always)]
            || m.reduced_batch(&batch, z, zd),
        );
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

    pub(super) fn germs(&self, sigma: &SigmaStep) -> Germs<N> {
        let ensemble = self.plan.random_matrix.ensemble;
        Germs {
            m: Germ::new(ensemble, sigma.sigma_m),
            c: Germ::new(ensemble, sigma.sigma_c),
            e: Germ::new(ensemble, sigma.sigma_e),
            g: sigma.sigma_g.map(GravityGerm::new),
        }
    }
}

/// Draws the germs `all` of a batch, in order, into `drawn`.
#[inline(always)]
fn draw_germs<const N: usize>(
    all: [&Germ<N>; 3],
    streams: &mut rng::Streams,
    drawn: &mut [Option<GermFactor<N, Lanes>>; 3],
) {
    for (germ, batch) in all.iter().zip(drawn) {
        if let Some(batch) = batch {
            germ.draw_lanes(streams, batch);
        }
    }
}

impl<M: Batched<N>, const N: usize> Engine<'_, M, N> {
    /// The plants of a batch of `series` at step `k`, at the states given
    /// both sample by sample and as lanes. Inlined into
    /// [`Engine::advance_group`]'s wide region.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn plants(
        &self,
        series: Series,
        first: usize,
        k: u64,
        each: (&[SVector<f64, N>; LANES], &[SVector<f64, N>; LANES]),
        (z, zd): (&[Lanes; N], &[Lanes; N]),
        live: [bool; LANES],
        once: &[(M::Prepared, u32)],
    ) -> Plants<N> {
        let m = self.mechanism;
        if series != Series::Parametric {
            let plant = m.reduced_batch(&self.nominal_batch, z, zd);
            return Plants { e: plant.e, e_closes: plant.closes, plant, redraws: [0; LANES], control: None };
        }
        // A law beyond PD needs the whole nominal model at the state, not only `E~`.
        let (e, e_closes, control) = if self.plan.task.controller == Controller::Pd {
            let (e, e_closes) = m.input_matrix_batch(&self.nominal_batch, z);
            (e, e_closes, None)
        } else {
            let nominal = m.reduced_batch(&self.nominal_batch, z, zd);
            (nominal.e, nominal.closes, Some(nominal))
        };
        let (plant, redraws) = if once.is_empty() {
            let index = std::array::from_fn(|l| (first + l) as u64);
            self.draw_plants(&self.parametric_key, index, k, each, (z, zd), live)
        } else {
            let sets = std::array::from_fn(|l| once.get(l).map_or(&self.prepared, |(p, _)| p));
            // A robot drawn once reports its redraws at step 0, when it was drawn.
            let redraws = std::array::from_fn(|l| if k == 0 { once.get(l).map_or(0, |o| o.1) } else { 0 });
            let batch = m.batch(sets);
            (m.reduced_batch(&batch, z, zd), redraws)
        };
        Plants { e, e_closes, plant, redraws, control }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::RunOptions;
    use crate::lanes::{Real, Simd};
    use crate::mechanism::{AnyMechanism, Visit};
    use crate::plan::Plan;
    use crate::study::Study;
    use crate::validate::{Limits, validate};

    const SIGMA: f64 = 0.3;
    const SAMPLES: usize = 20_000;

    /// Each random-matrix sample's `A_M` at steps 0 and 7, of a study that
    /// holds germs once per sample (`A = s T Tᵀ`, as the plant uses it).
    struct HeldGerms<'a>(&'a Plan);

    impl Visit for HeldGerms<'_> {
        type Output = Vec<(Vec<f64>, Vec<f64>)>;

        fn visit<M: Batched<N>, const N: usize>(self, mechanism: &M) -> Self::Output {
            let options = RunOptions { trace: 0, simd: Simd::Scalar, fault: None };
            let engine = super::super::Engine::new(self.0, mechanism, &options);
            let sigma = SigmaStep { sigma_m: SIGMA, sigma_c: 0.0, sigma_e: 0.0, sigma_g: None, clamped: 0 };
            let germs = engine.germs(&sigma);
            // A's columns, `A e_j`, as the plant applies it.
            let matrix = |f: &GermFactor<N, Lanes>, l: usize| -> Vec<f64> {
                let mut a = vec![0.0; N * N];
                for j in 0..N {
                    let unit = std::array::from_fn(|i| Lanes::splat(if i == j { 1.0 } else { 0.0 }));
                    for (i, x) in f.apply(&unit).iter().enumerate() {
                        a[i * N + j] = x.0[l];
                    }
                }
                a
            };
            (0..SAMPLES)
                .step_by(LANES)
                .flat_map(|first| {
                    let at = |k| engine.germ_factors(&germs, first, k).matrices[0].expect("sigma_m > 0");
                    let (start, later) = (at(0), at(7));
                    (0..LANES).map(move |l| (matrix(&start, l), matrix(&later, l)))
                })
                .collect()
        }
    }

    /// Held germs are the same germ at every step, and across samples they
    /// follow the optimal Wishart law: E[A] = I / sqrt(1 - sigma²) and
    /// normalized dispersion sigma², each within 5 standard errors of the
    /// sample mean (a false alarm has probability 6e-7 per check, by the
    /// central limit theorem; the standard errors come from the same draws).
    #[test]
    fn a_germ_held_once_per_sample_is_one_wishart_draw_for_the_whole_run() {
        let text = format!(
            "[uncertainty]\nmodel = \"random_matrix\"\n[uncertainty.random_matrix]\nresample = \"once_per_sample\"\n\
             sigma_m = {SIGMA}\nsigma_c = 0.0\nsigma_e = 0.0\n"
        );
        let plan = validate(&Study::from_toml(&text).unwrap(), &Limits::default()).unwrap();
        assert!(matches!(plan.mechanism, AnyMechanism::Prrr3(_)));
        let germs = plan.mechanism.visit(HeldGerms(&plan));
        let n = (germs[0].0.len() as f64).sqrt() as usize;
        for (start, later) in &germs {
            assert_eq!(start, later, "held for the whole run");
        }
        let check = |xs: Vec<f64>, want: f64, what: &str| {
            let count = xs.len() as f64;
            let mean = xs.iter().sum::<f64>() / count;
            let se = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (count - 1.0) / count).sqrt();
            assert!((mean - want).abs() <= 5.0 * se, "{what}: {mean} vs {want} (se {se:e})");
        };
        // The optimal ensemble balances A and its inverse: E[A] = I / sqrt(1 - sigma²).
        let diagonal = 1.0 / (1.0 - SIGMA * SIGMA).sqrt();
        let mean = |e: usize| if e.is_multiple_of(n + 1) { diagonal } else { 0.0 };
        for e in 0..n * n {
            check(germs.iter().map(|(a, _)| a[e]).collect(), mean(e), &format!("E[A]_{}{}", e / n, e % n));
        }
        // E ||A - E A||² / ||E A||² = sigma².
        let scale = n as f64 * diagonal * diagonal;
        let spread =
            germs.iter().map(|(a, _)| (0..n * n).map(|e| (a[e] - mean(e)).powi(2)).sum::<f64>() / scale).collect();
        check(spread, SIGMA * SIGMA, "dispersion");
    }

    #[test]
    fn held_germs_need_constant_dispersions() {
        let text = "[uncertainty]\nmodel = \"random_matrix\"\n[uncertainty.random_matrix]\nresample = \"once_per_sample\"\n\
                    sigma_m = 0.2\nsigma_c = [[0.0, 0.1], [1.0, 0.2]]\n";
        let refused = validate(&Study::from_toml(text).unwrap(), &Limits::default()).unwrap_err().0;
        let fields: Vec<&str> = refused.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(fields, ["uncertainty.random_matrix.sigma_c", "uncertainty.random_matrix.sigma_e"]);
        assert!(refused[0].message.contains("a table") && refused[1].message.contains("calibrated"), "{refused:?}");
    }
}
