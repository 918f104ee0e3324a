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
#[inline]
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
#[inline]
pub fn stream(key: &Key, index: u64, step: u64) -> Stream {
    let [k0, k1] = key.0;
    Stream { sample: mix(k0 ^ index.wrapping_mul(SAMPLE_SPREAD)), counter: mix(k1 ^ step.wrapping_mul(STEP_SPREAD)) }
}

impl Stream {
    /// The next 64-bit word.
    #[inline]
    pub fn word(&mut self) -> u64 {
        self.counter = self.counter.wrapping_add(WORD_GAMMA);
        mix(self.sample ^ self.counter)
    }
}

impl TryRng for Stream {
    type Error = Infallible;

    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        // The high half: the best-mixed bits of the word.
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
