//! The values one series records over a chunk of steps, and the one place
//! that knows where each value lives.
//!
//! Samples are stored by parallel block ([`BLOCK`] samples), so that each
//! block's task writes one contiguous slice; inside a block the layout is
//! `[step][value][sample in block]`, so that one value at one step (a
//! column, what a statistic reads) is contiguous too. A lost sample records
//! NaN, which the columns leave out.

use rayon::prelude::*;

use super::{BLOCK, MAX_VALUES};

/// The recorded values and redraws of one series' samples over a chunk.
pub(super) struct SampleBuffer {
    samples: usize,
    /// Values per sample and step: the metrics, then cond(E~).
    values_per: usize,
    /// Steps in the current chunk.
    len: usize,
    values: Vec<f64>,
    redraws: Vec<u32>,
}

/// One block's part of a [`SampleBuffer`], written by the task that advances it.
pub(super) struct Block<'a> {
    values_per: usize,
    width: usize,
    values: &'a mut [f64],
    redraws: &'a mut [u32],
}

impl Block<'_> {
    /// Writes the record of the block's sample `jj` at chunk step `s`
    /// (`None`: not running).
    #[inline]
    pub(super) fn record(&mut self, s: usize, jj: usize, recorded: Option<&([f64; MAX_VALUES], u32)>) {
        for v in 0..self.values_per {
            self.values[(s * self.values_per + v) * self.width + jj] = recorded.map_or(f64::NAN, |(x, _)| x[v]);
        }
        self.redraws[s * self.width + jj] = recorded.map_or(0, |(_, r)| *r);
    }
}

impl SampleBuffer {
    pub(super) fn new(samples: usize, values_per: usize) -> SampleBuffer {
        SampleBuffer { samples, values_per, len: 0, values: Vec::new(), redraws: Vec::new() }
    }

    /// Lays the buffer out for a chunk of `len` steps.
    pub(super) fn start_chunk(&mut self, len: usize) {
        self.len = len;
        self.values.resize(self.samples * len * self.values_per, f64::NAN);
        self.redraws.resize(self.samples * len, 0);
    }

    /// The blocks, in sample order, for a parallel pass.
    pub(super) fn blocks(&mut self) -> impl IndexedParallelIterator<Item = Block<'_>> {
        let (len, values_per) = (self.len, self.values_per);
        self.values
            .par_chunks_mut(BLOCK * len * values_per)
            .zip(self.redraws.par_chunks_mut(BLOCK * len))
            .map(move |(values, redraws)| Block { values_per, width: redraws.len() / len, values, redraws })
    }

    /// The whole buffer as one block (a series of at most [`BLOCK`] samples).
    pub(super) fn whole(&mut self) -> Block<'_> {
        debug_assert!(self.samples <= BLOCK);
        Block { values_per: self.values_per, width: self.samples, values: &mut self.values, redraws: &mut self.redraws }
    }

    /// Each block's first value index and width.
    fn block_bases(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.samples.div_ceil(BLOCK)).map(|b| (b, (self.samples - b * BLOCK).min(BLOCK)))
    }

    /// The running samples' values of value `v` at chunk step `s`, in sample order.
    pub(super) fn column(&self, s: usize, v: usize) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.samples);
        for (b, width) in self.block_bases() {
            let base = b * BLOCK * self.len * self.values_per + (s * self.values_per + v) * width;
            out.extend(self.values[base..base + width].iter().copied().filter(|x| !x.is_nan()));
        }
        out
    }

    /// Appends the running samples' values of value `v` at chunk step `s`
    /// to `out`, in sample order: [`SampleBuffer::column`] without its own vector.
    pub(super) fn extend_column(&self, s: usize, v: usize, out: &mut Vec<f64>) {
        for (b, width) in self.block_bases() {
            let base = b * BLOCK * self.len * self.values_per + (s * self.values_per + v) * width;
            out.extend(self.values[base..base + width].iter().copied().filter(|x| !x.is_nan()));
        }
    }

    /// The metrics of sample `j` at chunk step `s`, `None` once it is lost.
    pub(super) fn trace(&self, s: usize, j: usize) -> Option<Vec<f64>> {
        let (b, jj) = (j / BLOCK, j % BLOCK);
        let width = (self.samples - b * BLOCK).min(BLOCK);
        let base = b * BLOCK * self.len * self.values_per;
        let at = |v: usize| self.values[base + (s * self.values_per + v) * width + jj];
        (!at(0).is_nan()).then(|| (0..self.values_per - 1).map(at).collect())
    }

    /// Samples the buffer holds.
    pub(super) fn samples(&self) -> usize {
        self.samples
    }

    /// Running samples at chunk step `s`.
    pub(super) fn running(&self, s: usize) -> u64 {
        self.block_bases()
            .map(|(b, width)| {
                let base = b * BLOCK * self.len * self.values_per + s * self.values_per * width;
                self.values[base..base + width].iter().filter(|x| !x.is_nan()).count() as u64
            })
            .sum()
    }

    /// Redraws at chunk step `s`, over all samples.
    pub(super) fn redraws(&self, s: usize) -> u64 {
        self.block_bases()
            .map(|(b, width)| {
                let base = b * BLOCK * self.len + s * width;
                self.redraws[base..base + width].iter().map(|&r| u64::from(r)).sum::<u64>()
            })
            .sum()
    }
}
