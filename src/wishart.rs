//! Wishart germs for the random-matrix model (docs/model.md section 5).
//!
//! A germ `A ~ W_n(p, s I)` multiplies a factor of a nominal matrix. Two
//! ensembles set `(p, s)` from the dispersion `sigma`: Adhikari's optimal
//! one (the default) and Soize's mean-matched one. Sampling uses Bartlett's
//! decomposition, which works for any real `p > n - 1`: the degrees of
//! freedom that come out of a dispersion are rarely integers.
//!
//! A dispersion at or below [`NEGLIGIBLE_SIGMA`] is taken as zero (the germ
//! is the identity, exactly). The germ's deviation from `I` has a root mean
//! square entry of `sigma / 2` (n = 4: `E|A - I|_F^2 = sigma^2 |I|_F^2`
//! spread over 16 entries), so below machine epsilon it is smaller than the
//! rounding of the nominal matrices it multiplies: there is nothing left to
//! sample. Sampling it anyway is not only wasted, it breaks: the optimal
//! ensemble's `gamma = (n+1)(1/sigma^2 - 1)` and `gamma p` overflow (for
//! n = 4, `gamma p = inf` once `sigma < 6e-77`, and `1/sigma^2 = inf` once
//! `sigma < 1.5e-154`), which makes every germ NaN and loses every sample.

use nalgebra::SMatrix;
use rand::Rng;

use crate::factor::Square;
use crate::lanes::{LANES, Lanes, Real};
use crate::normal::{Normal, open_unit, open_unit_of};
use crate::rng::Streams;

/// How `(p, s)` follow from the dispersion `sigma`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Ensemble {
    /// `gamma = (n+1)(1/sigma^2 - 1)`, `p = n + 1 + gamma`, `s = 1/sqrt(gamma p)`; `0 <= sigma < 1`.
    Optimal,
    /// `p = (n+1)/sigma^2`, `s = 1/p` (so `E[A] = I`); valid while `p > n - 1`.
    MeanMatched,
}

impl Ensemble {
    pub const ALL: [Ensemble; 2] = [Ensemble::Optimal, Ensemble::MeanMatched];

    pub fn name(self) -> &'static str {
        match self {
            Ensemble::Optimal => "optimal",
            Ensemble::MeanMatched => "mean_matched",
        }
    }

    pub fn from_name(name: &str) -> Option<Ensemble> {
        Self::ALL.into_iter().find(|e| e.name() == name)
    }

    /// The exclusive upper bound on `sigma` for `n x n` germs.
    pub fn sigma_limit(self, n: usize) -> f64 {
        match self {
            Ensemble::Optimal => 1.0,
            Ensemble::MeanMatched => ((n as f64 + 1.0) / (n as f64 - 1.0)).sqrt(),
        }
    }

    /// `(p, s)` for dispersion `sigma > 0`.
    pub fn parameters(self, n: usize, sigma: f64) -> (f64, f64) {
        let n1 = n as f64 + 1.0;
        match self {
            Ensemble::Optimal => {
                let gamma = n1 * (1.0 / (sigma * sigma) - 1.0);
                let p = n1 + gamma;
                (p, 1.0 / (gamma * p).sqrt())
            }
            Ensemble::MeanMatched => {
                let p = n1 / (sigma * sigma);
                (p, 1.0 / p)
            }
        }
    }
}

/// The largest dispersion that is taken as zero: machine epsilon (see the module docs).
pub const NEGLIGIBLE_SIGMA: f64 = f64::EPSILON;

/// A sampler of `A ~ W_N(p, s I)`, set up once for a dispersion and reused
/// by every sample at that step.
#[derive(Clone, Debug)]
pub struct Germ<const N: usize> {
    /// `None` when `sigma = 0`: the germ is the identity, exactly.
    bartlett: Option<Bartlett<N>>,
}

#[derive(Clone, Debug)]
struct Bartlett<const N: usize> {
    scale: f64,
    /// `chi2(p - j)`, j = 0 .. N-1.
    chi2: [ChiSquared; N],
}

impl<const N: usize> Germ<N> {
    /// The identity germ (`sigma = 0`).
    pub fn identity() -> Germ<N> {
        Germ { bartlett: None }
    }

    /// The germ for dispersion `sigma`, which must lie in `[0, ensemble.sigma_limit(N))`;
    /// the identity for `sigma <= NEGLIGIBLE_SIGMA`.
    pub fn new(ensemble: Ensemble, sigma: f64) -> Germ<N> {
        if sigma <= NEGLIGIBLE_SIGMA {
            return Germ::identity();
        }
        let (p, scale) = ensemble.parameters(N, sigma);
        assert!(p > N as f64 - 1.0, "validated dispersion gives p > n - 1");
        let chi2 = std::array::from_fn(|j| ChiSquared::new(p - j as f64));
        Germ { bartlett: Some(Bartlett { scale, chi2 }) }
    }

    /// True for the `sigma = 0` germ.
    pub fn is_identity(&self) -> bool {
        self.bartlett.is_none()
    }

    /// One germ; the identity (without touching `rng`) when `sigma = 0`.
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> SMatrix<f64, N, N> {
        self.draw_factor(rng).map_or_else(SMatrix::identity, |f| f.matrix())
    }

    /// One germ as its Bartlett factor; `None` (without touching `rng`) when
    /// `sigma = 0`. The same draw as [`Germ::draw`] from the same stream.
    pub fn draw_factor<R: Rng + ?Sized>(&self, rng: &mut R) -> Option<GermFactor<N>> {
        self.bartlett.as_ref().map(|b| {
            let mut t = [[0.0; N]; N];
            b.draw(rng, |j, k, x| t[j][k] = x);
            GermFactor { t, scale: b.scale }
        })
    }

    /// A germ in every lane of a batch of factors (which keeps its identity
    /// lanes when `sigma = 0`): lane `l` gets the germ that
    /// [`Germ::draw_factor`] draws from lane `l`'s stream, drawn for all
    /// lanes at once.
    #[inline(always)]
    pub fn draw_lanes(&self, streams: &mut Streams, batch: &mut GermFactor<N, Lanes>) {
        if let Some(b) = &self.bartlett {
            b.draw_lanes(streams, |j, k, x| batch.t[j][k] = Lanes(x));
            batch.scale = Lanes::splat(b.scale);
        }
    }
}

/// The gravity germ of a URDF robot (docs/model.md, "Gravity
/// uncertainty"): `G = diag(a_1 .. a_N)` with independent
/// `a_i ~ chi2(p) / p`, `p = 2 / sigma^2`, so that every `a_i > 0`,
/// `E[a_i] = 1` and `Var[a_i] = sigma^2`, hence
/// `E|G - I|_F^2 / |I|_F^2 = sigma^2`: the dispersion of the other germs.
/// Diagonal, it scales each joint's gravity torque and never moves one
/// joint's load onto another. (It is the 1 x 1 mean-matched Wishart germ,
/// one per joint; its only limit is `sigma > 0`.)
#[derive(Clone, Copy, Debug)]
pub struct GravityGerm {
    /// `chi2(p)` and `1 / p`; `None` when `sigma = 0` (every `a_i = 1`).
    chi2: Option<(ChiSquared, f64)>,
}

impl GravityGerm {
    /// The germ for dispersion `sigma >= 0`; exactly the identity for
    /// `sigma <= NEGLIGIBLE_SIGMA`.
    pub fn new(sigma: f64) -> GravityGerm {
        if sigma <= NEGLIGIBLE_SIGMA {
            return GravityGerm { chi2: None };
        }
        let p = 2.0 / (sigma * sigma);
        GravityGerm { chi2: Some((ChiSquared::new(p), 1.0 / p)) }
    }

    /// True for the `sigma = 0` germ.
    pub fn is_identity(&self) -> bool {
        self.chi2.is_none()
    }

    /// One germ's diagonal; all ones (without touching `rng`) when `sigma = 0`.
    pub fn draw<const N: usize, R: Rng + ?Sized>(&self, rng: &mut R) -> [f64; N] {
        match &self.chi2 {
            None => [1.0; N],
            Some((chi2, inverse)) => std::array::from_fn(|_| chi2.sample(Normal::new(), rng) * inverse),
        }
    }

    /// A germ in every lane: lane `l` gets the diagonal that
    /// [`GravityGerm::draw`] draws from lane `l`'s stream.
    #[inline(always)]
    pub fn draw_lanes<const N: usize>(&self, streams: &mut Streams) -> [Lanes; N] {
        match &self.chi2 {
            None => [Lanes::splat(1.0); N],
            Some((chi2, inverse)) => {
                std::array::from_fn(|_| Lanes(chi2.sample_lanes(Normal::new(), streams)) * Lanes::splat(*inverse))
            }
        }
    }
}

/// A drawn germ `A = scale T Tᵀ`, kept in factored form: the plant only ever
/// needs `A v` and the Cholesky factor of `L A Lᵀ`, and both come cheaper
/// from `T` than from `A`. Drawn for one sample; [`GermFactor::batch`] puts
/// the germs of a batch side by side.
#[derive(Clone, Copy, Debug)]
pub struct GermFactor<const N: usize, T = f64> {
    /// Lower triangular, positive diagonal; row-major.
    t: Square<T, N>,
    scale: T,
}

// The triangular products read as their index formulas.
#[allow(clippy::needless_range_loop)]
impl<const N: usize> GermFactor<N> {
    /// `A = I`, for a batch lane without a sample.
    pub fn unit() -> GermFactor<N> {
        GermFactor { t: std::array::from_fn(|i| std::array::from_fn(|j| if i == j { 1.0 } else { 0.0 })), scale: 1.0 }
    }

    /// `A = s T Tᵀ`; `(T Tᵀ)_ij` sums over `k <= min(i, j)`, and `A` is symmetric.
    pub fn matrix(&self) -> SMatrix<f64, N, N> {
        let t = &self.t;
        let mut a = SMatrix::<f64, N, N>::zeros();
        for i in 0..N {
            for j in 0..=i {
                let mut x = 0.0;
                for k in 0..=j {
                    x += t[i][k] * t[j][k];
                }
                a[(i, j)] = x * self.scale;
                a[(j, i)] = x * self.scale;
            }
        }
        a
    }

    /// `A = I` in every lane.
    pub fn unit_lanes() -> GermFactor<N, Lanes> {
        let unit = GermFactor::<N>::unit();
        GermFactor { t: unit.t.map(|row| row.map(Lanes::splat)), scale: Lanes::splat(1.0) }
    }

    /// The germs of a batch, lane `j` from `factors[j]`.
    pub fn batch(factors: &[GermFactor<N>; LANES]) -> GermFactor<N, Lanes> {
        GermFactor {
            t: std::array::from_fn(|i| std::array::from_fn(|j| Lanes(std::array::from_fn(|l| factors[l].t[i][j])))),
            scale: Lanes(std::array::from_fn(|l| factors[l].scale)),
        }
    }
}

// The triangular products read as their index formulas.
#[allow(clippy::needless_range_loop)]
impl<const N: usize, T: Real> GermFactor<N, T> {
    /// `A v = s T (Tᵀ v)`.
    #[inline(always)]
    pub fn apply(&self, v: &[T; N]) -> [T; N] {
        self.apply_to_upper(v, N - 1)
    }

    /// `A v` for a `v` that is zero below row `j` (a column of an upper
    /// triangular matrix; `j = N - 1` for any `v`): the sums of `T (Tᵀ v)`
    /// in index order, without their terms that are products with those zeros.
    #[inline(always)]
    pub fn apply_to_upper(&self, v: &[T; N], j: usize) -> [T; N] {
        let t = &self.t;
        let mut w = [T::zero(); N];
        for k in 0..=j {
            for i in k..=j {
                w[k] += t[i][k] * v[i];
            }
        }
        std::array::from_fn(|i| {
            let mut x = T::zero();
            for k in 0..=i.min(j) {
                x += t[i][k] * w[k];
            }
            x * self.scale
        })
    }

    /// The Cholesky factor of `L A Lᵀ` for lower triangular `l`: `sqrt(s) L T`,
    /// since `L A Lᵀ = (sqrt(s) L T)(sqrt(s) L T)ᵀ` and the product of lower
    /// triangular factors is lower triangular; with whether its diagonal is
    /// positive (so that it is the factor of a positive definite matrix).
    #[inline(always)]
    pub fn congruence_cholesky(&self, l: &Square<T, N>) -> (Square<T, N>, T::Mask) {
        let root = self.scale.sqrt();
        let mut out = [[T::zero(); N]; N];
        let mut positive = T::all();
        for i in 0..N {
            for j in 0..=i {
                let mut x = T::zero();
                for k in j..=i {
                    x += l[i][k] * self.t[k][j];
                }
                out[i][j] = x * root;
            }
            positive = T::and(positive, out[i][i].positive());
        }
        (out, positive)
    }
}

impl<const N: usize> Bartlett<N> {
    /// [`Bartlett::draw`] in every lane of `streams`, in the same order.
    #[inline(always)]
    fn draw_lanes(&self, streams: &mut Streams, mut put: impl FnMut(usize, usize, [f64; LANES])) {
        let normal = Normal::new();
        for j in 0..N {
            put(j, j, self.chi2[j].sample_lanes(normal, streams).map(f64::sqrt));
            for k in 0..j {
                put(j, k, normal.draw_lanes(streams));
            }
        }
    }

    /// The lower triangle of `T`, `T_jj = sqrt(chi2)`, `T_jk ~ N(0, 1)`,
    /// each element handed to `put` as `(j, k, T_jk)` in drawing order.
    #[inline(always)]
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R, mut put: impl FnMut(usize, usize, f64)) {
        let normal = Normal::new();
        for j in 0..N {
            put(j, j, self.chi2[j].sample(normal, rng).sqrt());
            for k in 0..j {
                put(j, k, normal.draw(rng));
            }
        }
    }
}

/// `chi2(k) = 2 Gamma(k / 2)` for real `k > 0`, by Marsaglia and Tsang's
/// squeeze method ("A simple method for generating gamma variables", 2000):
/// exact, and about one normal and one uniform per draw, the logarithm only
/// on the rare draws the squeeze does not accept. Shapes below one (the
/// mean-matched ensemble near its limit) use `Gamma(a) = Gamma(a + 1) U^(1/a)`.
/// Twelve of these per random-matrix sample-step make it worth its own code.
#[derive(Clone, Copy, Debug)]
struct ChiSquared {
    d: f64,
    c: f64,
    /// `1 / a` when the shape `a` is below one.
    boost: Option<f64>,
}

impl ChiSquared {
    fn new(k: f64) -> ChiSquared {
        let a = k / 2.0;
        let (shape, boost) = if a < 1.0 { (a + 1.0, Some(1.0 / a)) } else { (a, None) };
        let d = shape - 1.0 / 3.0;
        ChiSquared { d, c: 1.0 / (9.0 * d).sqrt(), boost }
    }

    #[inline(always)]
    fn sample<R: Rng + ?Sized>(&self, normal: Normal, rng: &mut R) -> f64 {
        let gamma = self.gamma(normal, rng);
        2.0 * self.boosted(gamma, rng)
    }

    /// `Gamma(shape)` by the squeeze method.
    #[inline(always)]
    fn gamma<R: Rng + ?Sized>(&self, normal: Normal, rng: &mut R) -> f64 {
        loop {
            let x = normal.draw(rng);
            let v = 1.0 + self.c * x;
            if v <= 0.0 {
                continue;
            }
            let v = v * v * v;
            if self.accepts(x, v, open_unit(rng)) {
                break self.d * v;
            }
        }
    }

    /// Whether `u` accepts the candidate `d v` drawn from `x`: the squeeze first.
    #[inline(always)]
    fn accepts(&self, x: f64, v: f64, u: f64) -> bool {
        squeezes(x, u) || u.ln() < 0.5 * (x * x) + self.d * (1.0 - v + v.ln())
    }

    /// `Gamma(a) = Gamma(a + 1) U^(1/a)` for a shape `a` below one.
    #[inline(always)]
    fn boosted<R: Rng + ?Sized>(&self, gamma: f64, rng: &mut R) -> f64 {
        match self.boost {
            Some(inverse_shape) => gamma * open_unit(rng).powf(inverse_shape),
            None => gamma,
        }
    }

    /// [`ChiSquared::sample`] in every lane of `streams`: the lanes draw
    /// their first candidate together (a lane whose `v` is not positive
    /// takes no uniform, as alone), and a lane the squeeze does not accept
    /// goes on alone.
    #[inline(always)]
    fn sample_lanes(&self, normal: Normal, streams: &mut Streams) -> [f64; LANES] {
        let x = normal.draw_lanes(streams);
        let v = x.map(|x| 1.0 + self.c * x);
        let positive = v.map(|v| v > 0.0);
        let u = streams.words_where(positive).map(open_unit_of);
        let v = v.map(|v| v * v * v);
        let squeezed: [bool; LANES] = std::array::from_fn(|l| positive[l] && squeezes(x[l], u[l]));
        let mut gamma = v.map(|v| self.d * v);
        if !squeezed.iter().all(|&s| s) || self.boost.is_some() {
            self.finish_lanes(normal, streams, (&x, &v, &u), (positive, squeezed), &mut gamma);
        }
        gamma.map(|g| 2.0 * g)
    }

    /// The lanes of [`ChiSquared::sample_lanes`] that the squeeze left
    /// undecided, and the boost of small shapes, lane by lane.
    #[cold]
    fn finish_lanes(
        &self,
        normal: Normal,
        streams: &mut Streams,
        (x, v, u): (&[f64; LANES], &[f64; LANES], &[f64; LANES]),
        (positive, squeezed): ([bool; LANES], [bool; LANES]),
        gamma: &mut [f64; LANES],
    ) {
        for l in 0..LANES {
            let mut lane = streams.lane(l);
            let accepted = squeezed[l] || (positive[l] && self.accepts(x[l], v[l], u[l]));
            if !accepted {
                gamma[l] = self.gamma(normal, &mut lane);
            }
            gamma[l] = self.boosted(gamma[l], &mut lane);
        }
    }
}

/// Marsaglia and Tsang's squeeze: it accepts most candidates without a logarithm.
#[inline(always)]
fn squeezes(x: f64, u: f64) -> bool {
    let x2 = x * x;
    u < 1.0 - 0.0331 * x2 * x2
}
