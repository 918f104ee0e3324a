//! Random streams addressed by (seed, model, sample, step).
//!
//! Every draw a sample makes at a step comes from a counter-based stream: the
//! `i`-th word of stream (sample `j`, step `k`) is a fixed function of the
//! key, `j`, `k` and `i`, with no state carried from one step to the next.
//! Nothing about a sample's randomness depends on which thread runs it, on
//! how samples are blocked, or on how many samples the study has; a sample
//! can be replayed alone, and no generator state is stored between steps.
//!
//! # Construction
//!
//! With the key `(k0, k1)` derived from the seed and the model,
//!
//! ```text
//! a = mix(k0 ^ j * A)        (one value per sample)
//! b = mix(k1 ^ k * B)        (one value per step)
//! word i = mix(a ^ (b + (i + 1) * G))
//! ```
//!
//! where `mix` is the SplitMix64 finaliser (a bijection of 64-bit words with
//! full avalanche) and `A`, `B`, `G` are odd constants. Because `mix` and the
//! odd multiplications are bijections, `a` differs between any two samples and
//! `b` between any two steps. For one sample, `b + (i + 1) G` is a Weyl
//! sequence, so two steps share a run of words only if their `b` differ by a
//! small multiple of `G` (chance about 2^-57 per pair of steps of one sample);
//! across samples, words coincide only as often as independent random 64-bit
//! words do. A sample-step draws some tens of words, so this costs a few
//! instructions per word, against a few hundred for a cipher block.

use rand::TryRng;
use std::convert::Infallible;

use crate::lanes::LANES;

/// Which part of a study is drawing (each gets independent streams).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    Parametric = 1,
    RandomMatrix = 2,
    Calibration = 3,
}

/// The key of one (seed, purpose): two words of key material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Key([u64; 2]);

/// Odd multipliers that spread sample and step numbers before mixing.
const SAMPLE_SPREAD: u64 = 0xD1B5_4A32_D192_ED03;
const STEP_SPREAD: u64 = 0xAEF1_7502_108E_F2D9;
/// The Weyl increment between the words of one stream (2^64 / golden ratio).
const WORD_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 finaliser: a bijection with full avalanche.
#[inline(always)]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The key for (seed, purpose).
pub fn key(seed: u64, purpose: Purpose) -> Key {
    let mut state = seed ^ (purpose as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93);
    Key(std::array::from_fn(|_| {
        state = state.wrapping_add(WORD_GAMMA);
        mix(state)
    }))
}

/// The words drawn by one index (sample or calibration draw) at one step.
#[derive(Clone, Debug)]
pub struct Stream {
    sample: u64,
    counter: u64,
}

/// The stream of `index` (sample or calibration draw) at `step`.
#[inline(always)]
pub fn stream(key: &Key, index: u64, step: u64) -> Stream {
    let [k0, k1] = key.0;
    Stream { sample: mix(k0 ^ index.wrapping_mul(SAMPLE_SPREAD)), counter: mix(k1 ^ step.wrapping_mul(STEP_SPREAD)) }
}

impl Stream {
    /// The next 64-bit word.
    #[inline(always)]
    pub fn word(&mut self) -> u64 {
        self.counter = self.counter.wrapping_add(WORD_GAMMA);
        word_at(self.sample, self.counter)
    }
}

/// The word of a stream at a counter value.
#[inline(always)]
fn word_at(sample: u64, counter: u64) -> u64 {
    mix(sample ^ counter)
}

/// A generator of a type with a `word()` method: 64-bit draws are its
/// words, 32-bit draws their high halves (the best-mixed bits), bytes its
/// words in little-endian order, the last one cut short.
macro_rules! word_generator {
    ($t:ty) => {
        impl TryRng for $t {
            type Error = Infallible;

            #[inline]
            fn try_next_u32(&mut self) -> Result<u32, Infallible> {
                Ok((self.word() >> 32) as u32)
            }

            #[inline]
            fn try_next_u64(&mut self) -> Result<u64, Infallible> {
                Ok(self.word())
            }

            fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
                for chunk in dst.chunks_mut(8) {
                    let bytes = self.word().to_le_bytes();
                    chunk.copy_from_slice(&bytes[..chunk.len()]);
                }
                Ok(())
            }
        }
    };
}

word_generator!(Stream);

/// The streams of [`LANES`] indices at one step, side by side, for draws
/// made in lockstep by a batch: lane `l` yields exactly the words of
/// `stream(key, index[l], step)`, in the same order, however the lanes are
/// drawn (all together with [`Streams::words`], some with
/// [`Streams::words_where`], one alone through [`Streams::lane`]).
#[derive(Clone, Debug)]
pub struct Streams {
    sample: [u64; LANES],
    counter: [u64; LANES],
}

/// The streams of `index` (one per lane) at `step`.
#[inline(always)]
pub fn streams(key: &Key, index: [u64; LANES], step: u64) -> Streams {
    let lanes = index.map(|i| stream(key, i, step));
    Streams { sample: lanes.each_ref().map(|s| s.sample), counter: lanes.map(|s| s.counter) }
}

impl Streams {
    /// The next word of every lane.
    #[inline(always)]
    pub fn words(&mut self) -> [u64; LANES] {
        self.words_where([true; LANES])
    }

    /// The next word of the lanes in `draw`; the other lanes' streams do not
    /// move, and their entries are words they will draw again later.
    #[inline(always)]
    pub fn words_where(&mut self, draw: [bool; LANES]) -> [u64; LANES] {
        for (c, d) in self.counter.iter_mut().zip(draw) {
            *c = c.wrapping_add(if d { WORD_GAMMA } else { 0 });
        }
        std::array::from_fn(|l| word_at(self.sample[l], self.counter[l]))
    }

    /// Lane `l` alone, as a generator: for the rare draws that leave the
    /// lockstep (a rejection, a tail).
    pub fn lane(&mut self, l: usize) -> LaneStream<'_> {
        LaneStream { streams: self, l }
    }
}

/// One lane of [`Streams`], drawing from it in place.
pub struct LaneStream<'a> {
    streams: &'a mut Streams,
    l: usize,
}

word_generator!(LaneStream<'_>);

impl LaneStream<'_> {
    /// The lane's next word, as its own [`Stream`] would draw it.
    #[inline]
    fn word(&mut self) -> u64 {
        let (s, l) = (&mut *self.streams, self.l);
        let mut one = Stream { sample: s.sample[l], counter: s.counter[l] };
        let word = one.word();
        s.counter[l] = one.counter;
        word
    }
}
