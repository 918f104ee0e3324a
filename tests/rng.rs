//! Random streams (docs/model.md section 6): each (seed, model, sample, step)
//! has its own stream, so nothing depends on threads or study size.

use rand::Rng;
use rmuq::rng::{Purpose, key, stream};

fn first_words(seed: u64, purpose: Purpose, index: u64, step: u64) -> [u64; 4] {
    let mut rng = stream(&key(seed, purpose), index, step);
    std::array::from_fn(|_| rng.next_u64())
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
        assert_ne!(base, other);
    }
    assert_ne!(key(0, Purpose::Parametric), key(0, Purpose::RandomMatrix));
}

#[test]
fn a_step_has_room_for_many_redraws_before_the_next_step() {
    let k = key(1, Purpose::Parametric);
    let mut rng = stream(&k, 0, 5);
    let next = stream(&k, 0, 6).get_word_pos();
    // A thousand redraws of twenty normals take far fewer than 2^24 words.
    for _ in 0..20_000 * 4 {
        rng.next_u64();
    }
    assert!(rng.get_word_pos() < next, "step 5 runs into step 6");
    assert_eq!(rng.get_stream(), 0);
}
