//! Exact, order-independent sums of doubles, from which a mean and a
//! variance are rounded once (docs/model.md, section 6).
//!
//! A split study must give the statistics of the whole run bit for bit,
//! whatever samples each part held. Floating-point sums depend on their
//! order; integer sums do not. Every finite double is an integer multiple
//! of 2^-1074, and the largest is below 2^1024, so a fixed-point integer of
//! 2,098 bits (plus headroom for carries) holds any sum exactly. It is kept
//! in 67 signed 64-bit words of 32 bits each (a "small superaccumulator",
//! after Neal): adding a double touches at most three words and never
//! carries, so the upper 32 bits of each word absorb over 2^30 additions
//! before the words are normalised. Two accumulators merge by adding their
//! words. Only the final division (the mean, the variance) rounds, once.

/// Words of 32 bits of the fixed-point sum: bit 0 of word 0 is 2^-1074.
const WORDS: usize = 67;
/// Additions between normalisations: each changes a word by less than 2^32,
/// so a word stays within ±2^62 plus one carry.
const BETWEEN_NORMALISATIONS: u32 = 1 << 30;
/// The weight of bit 0: the smallest subnormal's exponent.
const BOTTOM: i32 = -1074;

/// The exact sum of the doubles added to it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExactSum {
    words: [i64; WORDS],
    since_normalised: u32,
    /// A NaN or an infinity was added: the sum is not a number.
    not_finite: bool,
}

impl Default for ExactSum {
    fn default() -> Self {
        ExactSum { words: [0; WORDS], since_normalised: 0, not_finite: false }
    }
}

impl ExactSum {
    pub fn new() -> ExactSum {
        ExactSum::default()
    }

    /// Adds `x` exactly.
    pub fn add(&mut self, x: f64) {
        if x == 0.0 {
            return;
        }
        if !x.is_finite() {
            self.not_finite = true;
            return;
        }
        let bits = x.to_bits();
        let field = ((bits >> 52) & 0x7ff) as u32;
        let fraction = bits & ((1 << 52) - 1);
        // x = mantissa · 2^(BOTTOM + position).
        let (mantissa, position) = match field {
            0 => (fraction, 0),
            _ => (fraction | 1 << 52, field - 1),
        };
        let word = (position / 32) as usize;
        let shifted = (mantissa as u128) << (position % 32);
        let sign = if x < 0.0 { -1 } else { 1 };
        for k in 0..3 {
            let piece = ((shifted >> (32 * k)) & 0xffff_ffff) as i64;
            if piece != 0 {
                self.words[word + k] += sign * piece;
            }
        }
        self.since_normalised += 1;
        if self.since_normalised == BETWEEN_NORMALISATIONS {
            self.normalise();
        }
    }

    /// Adds `x²` exactly as computed: the rounded square and its rounding
    /// error (an FMA gives both), so that the sum of squares depends on the
    /// values alone.
    pub fn add_square(&mut self, x: f64) {
        let square = x * x;
        self.add(square);
        self.add(x.mul_add(x, -square));
    }

    /// Adds another accumulator's sum: the result is the same whatever the
    /// order of additions and merges.
    pub fn merge(&mut self, other: &ExactSum) {
        self.normalise();
        let mut other = other.clone();
        other.normalise();
        for (w, o) in self.words.iter_mut().zip(other.words) {
            *w += o;
        }
        self.not_finite |= other.not_finite;
        self.normalise();
    }

    /// Each word but the top one in [0, 2^32); the top one holds the sign.
    fn normalise(&mut self) {
        for k in 0..WORDS - 1 {
            let carry = self.words[k] >> 32;
            self.words[k] -= carry << 32;
            self.words[k + 1] += carry;
        }
        self.since_normalised = 0;
    }

    /// The sum's sign and magnitude, in 32-bit limbs from the bottom.
    fn magnitude(&self) -> (bool, Vec<u32>) {
        let mut me = self.clone();
        me.normalise();
        let negative = me.words[WORDS - 1] < 0;
        if negative {
            for w in me.words.iter_mut() {
                *w = -*w;
            }
            me.normalise();
        }
        (negative, me.words.iter().map(|&w| w as u32).collect())
    }

    /// The sum, rounded once to the nearest double (ties to even).
    pub fn value(&self) -> f64 {
        self.quotient(1)
    }

    /// The sum divided by `n`, rounded once: the mean of `n` values.
    pub fn quotient(&self, n: u64) -> f64 {
        if self.not_finite {
            return f64::NAN;
        }
        let (negative, limbs) = self.magnitude();
        let (q, inexact) = divide(&limbs, n as u128);
        round(negative, &q, inexact, BOTTOM)
    }

    /// The variance with divisor n − 1 of `n` values whose sum is `self`
    /// and whose sum of squares (by [`add_square`]) is `squares`:
    /// (n Q − S²) / (n (n − 1)), computed exactly and rounded once.
    ///
    /// [`add_square`]: ExactSum::add_square
    pub fn variance(&self, squares: &ExactSum, n: u64) -> f64 {
        if self.not_finite || squares.not_finite {
            return f64::NAN;
        }
        if n < 2 {
            return 0.0;
        }
        let (_, s) = self.magnitude();
        let (q_negative, q) = squares.magnitude();
        debug_assert!(!q_negative, "a sum of squares is not negative");
        // n Q in units of 2^-2148 (S² is): Q shifted up by 1,074 bits.
        let mut nq = multiply(&q, &[n as u32, (n >> 32) as u32]);
        nq = shift_up(&nq, (-BOTTOM) as usize);
        let s2 = multiply(&s, &s);
        let (negative, numerator) = subtract(&nq, &s2);
        if negative {
            // Only the rounding of the squares can make n Q fall short of S²
            // by a hair: the values are then all but equal.
            return 0.0;
        }
        let (v, inexact) = divide(&numerator, n as u128 * (n as u128 - 1));
        round(false, &v, inexact, 2 * BOTTOM)
    }
}

/// Long division of a magnitude by `d` (< 2^96): the quotient and whether a remainder is left.
fn divide(limbs: &[u32], d: u128) -> (Vec<u32>, bool) {
    let mut q = vec![0u32; limbs.len()];
    let mut rem: u128 = 0;
    for k in (0..limbs.len()).rev() {
        let cur = (rem << 32) | limbs[k] as u128;
        q[k] = (cur / d) as u32;
        rem = cur % d;
    }
    (q, rem != 0)
}

fn multiply(a: &[u32], b: &[u32]) -> Vec<u32> {
    let mut out = vec![0u64; a.len() + b.len() + 1];
    for (i, &x) in a.iter().enumerate() {
        if x == 0 {
            continue;
        }
        let mut carry = 0u64;
        for (j, &y) in b.iter().enumerate() {
            let t = out[i + j] + x as u64 * y as u64 + carry;
            out[i + j] = t & 0xffff_ffff;
            carry = t >> 32;
        }
        let mut k = i + b.len();
        while carry != 0 {
            let t = out[k] + carry;
            out[k] = t & 0xffff_ffff;
            carry = t >> 32;
            k += 1;
        }
    }
    out.into_iter().map(|w| w as u32).collect()
}

fn shift_up(a: &[u32], bits: usize) -> Vec<u32> {
    let (words, bits) = (bits / 32, bits % 32);
    let mut out = vec![0u32; a.len() + words + 1];
    for (i, &x) in a.iter().enumerate() {
        let wide = (x as u64) << bits;
        out[i + words] |= wide as u32;
        out[i + words + 1] |= (wide >> 32) as u32;
    }
    out
}

/// |a − b| and whether b > a.
fn subtract(a: &[u32], b: &[u32]) -> (bool, Vec<u32>) {
    let len = a.len().max(b.len());
    let get = |v: &[u32], k: usize| v.get(k).copied().unwrap_or(0) as i64;
    let (mut out, mut borrow) = (vec![0u32; len], 0i64);
    for (k, o) in out.iter_mut().enumerate() {
        let mut t = get(a, k) - get(b, k) - borrow;
        borrow = (t < 0) as i64;
        if t < 0 {
            t += 1 << 32;
        }
        *o = t as u32;
    }
    if borrow == 0 {
        return (false, out);
    }
    let (_, back) = subtract(b, a);
    (true, back)
}

/// The double nearest (ties to even) to ±(limbs + a sticky fraction) · 2^bottom.
fn round(negative: bool, limbs: &[u32], sticky: bool, bottom: i32) -> f64 {
    let Some(top) = limbs.iter().rposition(|&w| w != 0) else {
        // Only a remainder below the last bit: nearer zero than any double here.
        return if negative { -0.0 } else { 0.0 };
    };
    let width = 32 * top + 32 - limbs[top].leading_zeros() as usize;
    let bit = |i: usize| (limbs[i / 32] >> (i % 32)) & 1 == 1;
    // The exponent of the value's leading bit, and so how many bits a double keeps.
    let lead = bottom + width as i32 - 1;
    let keep_from = if lead >= -1022 { lead - 52 } else { -1074 };
    let dropped = (keep_from - bottom).max(0) as usize;
    let mut mantissa: u64 = 0;
    for i in (dropped..width).rev() {
        mantissa = mantissa << 1 | bit(i) as u64;
    }
    let half = dropped > 0 && bit(dropped - 1);
    let below = sticky || (0..dropped.saturating_sub(1)).any(bit);
    if half && (below || mantissa & 1 == 1) {
        mantissa += 1;
    }
    let exponent = bottom + dropped as i32;
    let magnitude = mantissa as f64 * 2f64.powi(exponent.max(-1022)) * 2f64.powi((exponent + 1022).min(0));
    if negative { -magnitude } else { magnitude }
}
