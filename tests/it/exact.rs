//! Exact sums of doubles: checked against integer arithmetic (values that
//! are integers times a power of two, whose sums i128 holds exactly), in
//! any order and split into any two parts.

use rmuq::exact::ExactSum;
use rmuq::rng::{self, Purpose};

/// Random words for the trials, from the project's own streams.
struct Words(rng::Stream);
impl Words {
    fn new(seed: u64) -> Words {
        Words(rng::stream(&rng::key(seed, Purpose::Parametric), 0, 0))
    }
    fn next(&mut self) -> u64 {
        self.0.word()
    }
}

fn sum_of(v: &[f64]) -> ExactSum {
    let mut s = ExactSum::new();
    v.iter().for_each(|&x| s.add(x));
    s
}

#[test]
fn a_sum_is_exact_through_cancellation_overflow_and_subnormals() {
    assert_eq!(sum_of(&[1e308, 1.0, -1e308]).value(), 1.0);
    assert_eq!(sum_of(&[1e308, 1e308, -1e308]).value(), 1e308);
    // The doubles nearest 0.1, 0.2 and 0.3 add up to 2^-55 exactly; in floating point, to 2^-54.
    assert_eq!(sum_of(&[0.1, 0.2, -0.3]).value(), 2f64.powi(-55));
    assert_eq!(sum_of(&[f64::MIN_POSITIVE / 4.0, f64::MIN_POSITIVE / 4.0]).value(), f64::MIN_POSITIVE / 2.0);
    assert_eq!(sum_of(&[5e-324, -5e-324]).value(), 0.0);
    assert_eq!(sum_of(&[-2.5]).value(), -2.5);
    assert_eq!(sum_of(&[f64::MAX, f64::MAX]).value(), f64::INFINITY);
}

#[test]
fn sums_and_means_are_the_exact_ones_rounded_once_in_any_order_and_split() {
    let mut r = Words::new(7);
    for trial in 0..2000 {
        let n = 1 + (r.next() % 500) as usize;
        let shift = (r.next() % 1500) as i32 - 1000;
        let m: Vec<i64> = (0..n).map(|_| (r.next() >> 14) as i64 - (1 << 49)).collect();
        let scale = 2f64.powi(shift);
        let v: Vec<f64> = m.iter().map(|&m| m as f64 * scale).collect();
        let total: i128 = m.iter().map(|&m| m as i128).sum();
        let s = sum_of(&v);
        let want = total as f64 * scale;
        if want.is_finite() && want.abs() > 1e-300 {
            assert_eq!(s.value(), want, "trial {trial}");
        }
        // Mean: one IEEE division of exact numbers when the total fits 53 bits.
        if total.unsigned_abs() < 1 << 53 && (want / n as f64).abs() > 1e-300 && want.is_finite() {
            assert_eq!(s.quotient(n as u64), (total as f64 / n as f64) * scale, "trial {trial}");
        }
        // Any order, any split: the same bits.
        let mut shuffled = v.clone();
        for i in (1..n).rev() {
            shuffled.swap(i, (r.next() % (i as u64 + 1)) as usize);
        }
        let cut = (r.next() as usize) % (n + 1);
        let mut merged = sum_of(&shuffled[..cut]);
        merged.merge(&sum_of(&shuffled[cut..]));
        assert_eq!(merged.value().to_bits(), s.value().to_bits());
        assert_eq!(merged.quotient(n as u64).to_bits(), s.quotient(n as u64).to_bits());
    }
}

#[test]
fn the_variance_is_the_exact_one_rounded_once() {
    let mut r = Words::new(11);
    for trial in 0..2000 {
        let n = 2 + (r.next() % 1000) as i128;
        let m: Vec<i128> = (0..n).map(|_| (r.next() >> 48) as i128 - (1 << 15)).collect();
        let offset = (r.next() >> 40) as i128; // a mean far from zero
        let m: Vec<i128> = m.iter().map(|x| x + offset).collect();
        let scale = 2f64.powi(-60);
        let v: Vec<f64> = m.iter().map(|&m| m as f64 * scale).collect();
        let (mut s, mut q) = (ExactSum::new(), ExactSum::new());
        for &x in &v {
            s.add(x);
            q.add_square(x);
        }
        let sum: i128 = m.iter().sum();
        let sq: i128 = m.iter().map(|x| x * x).sum();
        let num = n * sq - sum * sum;
        let den = n * (n - 1);
        let got = s.variance(&q, n as u64);
        if num < (1 << 53) {
            let want = (num as f64 / den as f64) * scale * scale;
            assert_eq!(got, want, "trial {trial}: n {n}");
        } else {
            let want = (num as f64 / den as f64) * scale * scale;
            assert!((got - want).abs() <= 2e-16 * want, "trial {trial}");
        }
    }
}

#[test]
fn equal_values_have_no_variance_and_their_own_mean() {
    let (mut s, mut q) = (ExactSum::new(), ExactSum::new());
    for _ in 0..1000 {
        s.add(0.1);
        q.add_square(0.1);
    }
    assert_eq!(s.variance(&q, 1000), 0.0);
    assert_eq!(s.quotient(1000), 0.1);
}
