//! The pick-freeze estimators of the Sobol indices on laws whose indices
//! are known in closed form: the Ishigami function (interactions, a group
//! with no first-order effect) and an additive one (the indices sum to 1).

use std::f64::consts::PI;

use rmuq::normal::{normal, open_unit};
use rmuq::rng::{self, Purpose};
use rmuq::sensitivity::{Indices, PickFreeze, Undefined, indices};

/// The Ishigami function's constants (a = 7, b = 0.1), inputs uniform on (-π, π).
const A: f64 = 7.0;
const B: f64 = 0.1;

fn ishigami(x: [f64; 3]) -> f64 {
    x[0].sin() + A * x[1].sin().powi(2) + B * x[2].powi(4) * x[0].sin()
}

/// (S_i, ST_i) of the Ishigami function: V_1 = (1 + bπ⁴/5)²/2, V_2 = a²/8,
/// V_13 = 8 b² π⁸ / 225, V_3 = V_23 = V_12 = 0.
fn ishigami_truth() -> [(f64, f64); 3] {
    let v1 = 0.5 * (1.0 + B * PI.powi(4) / 5.0).powi(2);
    let v2 = A * A / 8.0;
    let v13 = 8.0 * B * B * PI.powi(8) / 225.0;
    let v = v1 + v2 + v13;
    [(v1 / v, (v1 + v13) / v), (v2 / v, v2 / v), (0.0, v13 / v)]
}

/// N base samples of three single-input groups: f(A), f(B) and each f(A^(i)).
fn pick_freeze(n: usize, seed: u64, f: impl Fn([f64; 3]) -> f64, draw: impl Fn(&mut rng::Stream) -> f64) -> Indices {
    let key = rng::key(seed, Purpose::Parametric);
    let (mut a, mut b, mut mixed) = (Vec::new(), Vec::new(), vec![Vec::new(); 3]);
    for j in 0..n as u64 {
        let mut stream = rng::stream(&key, j, 0);
        let xa = [draw(&mut stream), draw(&mut stream), draw(&mut stream)];
        let xb = [draw(&mut stream), draw(&mut stream), draw(&mut stream)];
        a.push(f(xa));
        b.push(f(xb));
        for (i, m) in mixed.iter_mut().enumerate() {
            let mut x = xa;
            x[i] = xb[i];
            m.push(f(x));
        }
    }
    let mixed: Vec<&[f64]> = mixed.iter().map(Vec::as_slice).collect();
    indices(&PickFreeze { a: &a, b: &b, mixed: &mixed }, 0.95).unwrap()
}

fn uniform_pi(stream: &mut rng::Stream) -> f64 {
    PI * (2.0 * open_unit(stream) - 1.0)
}

#[test]
fn the_ishigami_indices_lie_within_their_intervals() {
    let got = pick_freeze(20_000, 1, ishigami, uniform_pi);
    for (i, (g, (s, st))) in got.groups.iter().zip(ishigami_truth()).enumerate() {
        assert!(g.first.lo <= s && s <= g.first.hi, "S_{}: {s} outside {:?}", i + 1, g.first);
        assert!(g.total.lo <= st && st <= g.total.hi, "ST_{}: {st} outside {:?}", i + 1, g.total);
        // First ≤ total within the intervals.
        assert!(g.first.lo <= g.total.hi, "group {}: {g:?}", i + 1);
    }
    let v = A * A / 8.0 + B * PI.powi(4) / 5.0 + B * B * PI.powi(8) / 18.0 + 0.5;
    // The variance's own sampling error: sd(Y)/√N with Y of about 2V spread at most.
    assert!((got.variance - v).abs() < 4.0 * 2.0 * v / (20_000f64).sqrt(), "V = {} against {v}", got.variance);
}

#[test]
fn an_additive_law_s_indices_are_its_weights_and_sum_to_one() {
    let c = [1.0, 2.0, 3.0];
    let total: f64 = c.iter().map(|c| c * c).sum();
    let got = pick_freeze(20_000, 2, |x| 10.0 + c[0] * x[0] + c[1] * x[1] + c[2] * x[2], normal);
    let mut sum = (0.0, 0.0);
    for (i, g) in got.groups.iter().enumerate() {
        let truth = c[i] * c[i] / total;
        assert!(g.first.lo <= truth && truth <= g.first.hi, "S_{}: {truth} outside {:?}", i + 1, g.first);
        assert!(g.total.lo <= truth && truth <= g.total.hi, "ST_{}: {truth} outside {:?}", i + 1, g.total);
        sum = (sum.0 + g.first.value, sum.1 + g.total.value);
    }
    // Each estimate's half-width bounds its error; the sums' error is at most theirs added.
    let slack: f64 = got.groups.iter().map(|g| g.first.hi - g.first.value).sum();
    assert!((sum.0 - 1.0).abs() < slack, "first-order indices sum to {}", sum.0);
    let slack: f64 = got.groups.iter().map(|g| g.total.hi - g.total.value).sum();
    assert!((sum.1 - 1.0).abs() < slack, "total indices sum to {}", sum.1);
}

/// Over 1,000 seeds the 95 % intervals cover the truth at least as often as
/// a 95 % coverage would make likely: the pass mark is the count below
/// which Binomial(1000, 0.95) falls with probability under 0.001.
#[test]
fn the_intervals_cover_the_ishigami_indices_at_their_confidence() {
    const SEEDS: u64 = 1000;
    let pass = binomial_lower_bound(SEEDS, 0.95, 1e-3);
    let truth = ishigami_truth();
    let mut covered = [[0u64; 2]; 3];
    for seed in 0..SEEDS {
        let got = pick_freeze(500, 10_000 + seed, ishigami, uniform_pi);
        for (i, (s, st)) in truth.iter().enumerate() {
            let g = got.groups[i];
            covered[i][0] += (g.first.lo <= *s && *s <= g.first.hi) as u64;
            covered[i][1] += (g.total.lo <= *st && *st <= g.total.hi) as u64;
        }
    }
    for (i, [first, total]) in covered.iter().enumerate() {
        assert!(
            *first >= pass && *total >= pass,
            "group {}: S covered {first}, ST {total} of {SEEDS} (pass {pass})",
            i + 1
        );
    }
}

/// The largest k with P(Binomial(n, p) < k) < alpha.
fn binomial_lower_bound(n: u64, p: f64, alpha: f64) -> u64 {
    let ln_choose = |k: u64| ln_factorial(n) - ln_factorial(k) - ln_factorial(n - k);
    let mut below = 0.0;
    for k in 0..=n {
        let pk = (ln_choose(k) + k as f64 * p.ln() + (n - k) as f64 * (1.0 - p).ln()).exp();
        if below + pk >= alpha {
            return k;
        }
        below += pk;
    }
    n
}

fn ln_factorial(k: u64) -> f64 {
    (1..=k).map(|i| (i as f64).ln()).sum()
}

#[test]
fn a_step_without_variance_has_no_indices_rather_than_a_division_by_zero() {
    let same = [0.05; 8];
    let mixed: [&[f64]; 2] = [&[0.05; 8], &[0.07; 8]];
    let sample = PickFreeze { a: &same, b: &same, mixed: &mixed };
    assert_eq!(indices(&sample, 0.95), Err(Undefined::NoVariance));
    let one: [&[f64]; 1] = [&[1.0]];
    assert_eq!(indices(&PickFreeze { a: &[1.0], b: &[2.0], mixed: &one }, 0.95), Err(Undefined::TooFewSamples));
}

#[test]
fn centring_keeps_the_indices_of_a_law_with_a_large_mean() {
    // The metrics' means are hundreds to thousands of times their spread.
    let plain = pick_freeze(4000, 3, ishigami, uniform_pi);
    let shifted = pick_freeze(4000, 3, |x| 1.0e4 + ishigami(x), uniform_pi);
    for (p, s) in plain.groups.iter().zip(&shifted.groups) {
        let width = p.first.hi - p.first.lo;
        assert!((p.first.value - s.first.value).abs() < 1e-3 * width, "{p:?} against {s:?}");
        assert!((p.total.value - s.total.value).abs() < 1e-3 * width, "{p:?} against {s:?}");
    }
}
