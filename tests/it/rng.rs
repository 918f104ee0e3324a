//! Random streams (docs/model.md section 6): each (seed, model, sample, step)
//! has its own counter-based stream, so nothing depends on threads or study
//! size. The statistical checks use bounds of five standard errors for their
//! sample sizes, so a sound generator fails one with odds below 10^-6.

use rand::Rng;
use rmuq::lanes::LANES;
use rmuq::rng::{self, Purpose, key, stream};

fn first_words(seed: u64, purpose: Purpose, index: u64, step: u64) -> [u64; 4] {
    let mut rng = stream(&key(seed, purpose), index, step);
    std::array::from_fn(|_| rng.next_u64())
}

/// Uniform on [0, 1) from the top 53 bits of a word.
fn unit(word: u64) -> f64 {
    (word >> 11) as f64 / (1u64 << 53) as f64
}

/// Pearson correlation of the pairs.
fn correlation(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    let (mx, my) = pairs.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in pairs {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    sxy / (sxx * syy).sqrt()
}

#[test]
fn streams_are_reproducible() {
    assert_eq!(first_words(7, Purpose::Parametric, 3, 11), first_words(7, Purpose::Parametric, 3, 11));
}

#[test]
fn seed_model_sample_and_step_each_give_a_new_stream() {
    let base = first_words(7, Purpose::Parametric, 3, 11);
    let others = [
        first_words(8, Purpose::Parametric, 3, 11),
        first_words(7, Purpose::RandomMatrix, 3, 11),
        first_words(7, Purpose::Calibration, 3, 11),
        first_words(7, Purpose::Parametric, 4, 11),
        first_words(7, Purpose::Parametric, 3, 12),
    ];
    for other in others {
        for (a, b) in base.iter().zip(&other) {
            assert_ne!(a, b, "streams share a word");
        }
    }
    assert_ne!(key(0, Purpose::Parametric), key(0, Purpose::RandomMatrix));
}

#[test]
fn words_of_one_stream_never_repeat_within_many_redraws() {
    // A thousand redraws of twenty normals stay far below this.
    let mut rng = stream(&key(1, Purpose::Parametric), 0, 5);
    let mut words: Vec<u64> = (0..100_000).map(|_| rng.next_u64()).collect();
    words.sort_unstable();
    words.dedup();
    assert_eq!(words.len(), 100_000);
}

#[test]
fn every_bit_is_a_fair_coin() {
    let n = 1usize << 16;
    let k = key(3, Purpose::RandomMatrix);
    let mut ones = [0u32; 64];
    // One word from each of many (sample, step) streams, as the engine draws them.
    for i in 0..n as u64 {
        let word = stream(&k, i % 256, i / 256).next_u64();
        for (bit, count) in ones.iter_mut().enumerate() {
            *count += ((word >> bit) & 1) as u32;
        }
    }
    let bound = 5.0 * (0.25 * n as f64).sqrt();
    for (bit, &count) in ones.iter().enumerate() {
        let off = (f64::from(count) - n as f64 / 2.0).abs();
        assert!(off < bound, "bit {bit} is set {count} times in {n} words (bound {bound:.0} from n/2)");
    }
}

#[test]
fn the_top_byte_is_uniform() {
    let n = 1usize << 16;
    let k = key(4, Purpose::Calibration);
    let mut bins = [0u32; 256];
    for i in 0..n as u64 {
        bins[(stream(&k, i, 0).next_u64() >> 56) as usize] += 1;
    }
    let expected = n as f64 / 256.0;
    let chi2: f64 = bins.iter().map(|&b| (f64::from(b) - expected).powi(2) / expected).sum();
    // Chi-squared with 255 degrees of freedom: mean 255, standard deviation sqrt(510).
    let bound = 255.0 + 5.0 * 510f64.sqrt();
    assert!(chi2 < bound, "chi2 = {chi2:.1}, bound {bound:.1}");
}

#[test]
fn neighbouring_samples_steps_and_words_are_uncorrelated() {
    let n = 20_000u64;
    let k = key(5, Purpose::RandomMatrix);
    let first = |j: u64, s: u64| unit(stream(&k, j, s).next_u64());
    let samples: Vec<(f64, f64)> = (0..n).map(|j| (first(j, 9), first(j + 1, 9))).collect();
    let steps: Vec<(f64, f64)> = (0..n).map(|s| (first(9, s), first(9, s + 1))).collect();
    let words: Vec<(f64, f64)> = (0..n)
        .map(|j| {
            let mut rng = stream(&k, j, 0);
            (unit(rng.next_u64()), unit(rng.next_u64()))
        })
        .collect();
    let bound = 5.0 / (n as f64).sqrt();
    for (what, pairs) in [("samples", samples), ("steps", steps), ("words", words)] {
        let r = correlation(&pairs);
        assert!(r.abs() < bound, "neighbouring {what}: r = {r:.4}, bound {bound:.4}");
    }
}

#[test]
fn u32_draws_are_the_high_halves_of_the_words() {
    let k = key(6, Purpose::Parametric);
    let (mut a, mut b) = (stream(&k, 2, 3), stream(&k, 2, 3));
    for _ in 0..8 {
        assert_eq!(a.next_u32(), (b.next_u64() >> 32) as u32);
    }
    let mut bytes = [0u8; 12];
    stream(&k, 2, 3).fill_bytes(&mut bytes);
    let mut words = stream(&k, 2, 3);
    let (w0, w1) = (words.next_u64().to_le_bytes(), words.next_u64().to_le_bytes());
    assert_eq!(bytes[..8], w0);
    assert_eq!(bytes[8..], w1[..4]);
}

#[test]
fn lanes_in_lockstep_draw_each_lanes_own_stream() {
    let key = rng::key(5, Purpose::RandomMatrix);
    let index = [0, 17, 2, 99];
    let mut streams = rng::streams(&key, index, 3);
    let mut alone = index.map(|i| rng::stream(&key, i, 3));
    for round in 0..200u64 {
        // All lanes, some lanes, and one lane on its own, in turn.
        let draw: [bool; LANES] = std::array::from_fn(|l| (round >> l) & 1 == 1 || round % 3 == 0);
        let words = if round % 3 == 0 { streams.words() } else { streams.words_where(draw) };
        for l in (0..LANES).filter(|&l| draw[l]) {
            assert_eq!(words[l], alone[l].next_u64(), "round {round}, lane {l}");
        }
        let l = (round % LANES as u64) as usize;
        assert_eq!(streams.lane(l).next_u64(), alone[l].next_u64(), "round {round}, lane {l} alone");
    }
}
