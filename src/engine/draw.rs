//! Drawing robots and germs: the parametric model's truncated-Gaussian
//! robots (docs/model.md section 5), written straight into their lanes, and
//! the random-matrix germs of a batch, each sample from its own stream.

use std::ops::RangeInclusive;

use nalgebra::SVector;
use rand::Rng;
use rayon::ThreadPool;
use rayon::prelude::*;

use super::step::{GermFactors, Germs};
use super::{Engine, SeriesRun};
use crate::lanes::{LANES, Lanes};
use crate::mechanism::{Batched, Reduced, ReducedBatch};
use crate::normal::Normal;
use crate::plan::Resample;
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
    #[inline(always)]
    pub(super) fn germ_factors(&self, germs: &Germs<N>, first: usize, k: u64) -> GermFactors<N> {
        let mut streams = rng::streams(&self.random_matrix_key, std::array::from_fn(|l| (first + l) as u64), k);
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
        let admissible = self.simd.run(
            #[inline(always)]
            || self.perturb_lanes(&mut streams, live, &mut batch),
        );
        for l in (0..LANES).filter(|&l| live[l]) {
            m.prepare_lane(&mut batch, l, &self.prepared);
        }
        let mut plants = self.simd.run(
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
