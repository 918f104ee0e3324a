//! Random streams addressed by (seed, model, sample, step).
//!
//! Every draw a sample makes at a step comes from a ChaCha8 stream whose key
//! is derived from the study seed and the model, whose stream number is the
//! sample index and whose position is the step. Nothing about a sample's
//! randomness depends on which thread runs it, on how samples are blocked,
//! or on how many samples the study has; a sample can be replayed alone, and
//! no generator state needs to be stored between steps.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Which part of a study is drawing (each gets independent streams).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    Parametric = 1,
    RandomMatrix = 2,
    Calibration = 3,
}

/// Words reserved for one step of one stream (2^24 32-bit words, far more
/// than any step draws, even with many truncation redraws).
const STEP_WORDS_LOG2: u32 = 24;

/// SplitMix64: expands the seed into key material.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 256-bit key for (seed, purpose).
pub fn key(seed: u64, purpose: Purpose) -> [u8; 32] {
    let mut state = seed ^ (purpose as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93);
    let mut key = [0u8; 32];
    for chunk in key.chunks_exact_mut(8) {
        chunk.copy_from_slice(&splitmix(&mut state).to_le_bytes());
    }
    key
}

/// The generator for `index` (sample or calibration draw) at `step`.
pub fn stream(key: &[u8; 32], index: u64, step: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::from_seed(*key);
    rng.set_stream(index);
    rng.set_word_pos(u128::from(step) << STEP_WORDS_LOG2);
    rng
}
