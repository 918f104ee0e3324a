//! Wishart germs for the random-matrix model (docs/model.md section 5).
//!
//! A germ `A ~ W_n(p, s I)` multiplies a factor of a nominal matrix. Two
//! ensembles set `(p, s)` from the dispersion `sigma`: Adhikari's optimal
//! one (the default) and Soize's mean-matched one. Sampling uses Bartlett's
//! decomposition, which works for any real `p > n - 1`: the degrees of
//! freedom that come out of a dispersion are rarely integers.

use nalgebra::SMatrix;
use rand::Rng;
use rand_distr::{Distribution, Gamma, StandardNormal};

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
    /// `chi2(p - j)` as `Gamma((p - j)/2, 2)`, j = 0 .. N-1.
    chi2: [Gamma<f64>; N],
}

impl<const N: usize> Germ<N> {
    /// The identity germ (`sigma = 0`).
    pub fn identity() -> Germ<N> {
        Germ { bartlett: None }
    }

    /// The germ for dispersion `sigma`, which must lie in `[0, ensemble.sigma_limit(N))`.
    pub fn new(ensemble: Ensemble, sigma: f64) -> Germ<N> {
        if sigma == 0.0 {
            return Germ::identity();
        }
        let (p, scale) = ensemble.parameters(N, sigma);
        let chi2 = std::array::from_fn(|j| {
            Gamma::new((p - j as f64) / 2.0, 2.0).expect("validated dispersion gives p > n - 1")
        });
        Germ { bartlett: Some(Bartlett { scale, chi2 }) }
    }

    /// True for the `sigma = 0` germ.
    pub fn is_identity(&self) -> bool {
        self.bartlett.is_none()
    }

    /// One germ; the identity (without touching `rng`) when `sigma = 0`.
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> SMatrix<f64, N, N> {
        match &self.bartlett {
            None => SMatrix::identity(),
            Some(b) => b.draw(rng),
        }
    }
}

impl<const N: usize> Bartlett<N> {
    /// `A = s T Tᵀ` with `T` lower triangular, `T_jj = sqrt(chi2)`, `T_jk ~ N(0, 1)`.
    // The triangular product reads as its index formula.
    #[allow(clippy::needless_range_loop)]
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> SMatrix<f64, N, N> {
        let mut t = [[0.0; N]; N];
        for j in 0..N {
            t[j][j] = self.chi2[j].sample(rng).sqrt();
            for k in 0..j {
                t[j][k] = StandardNormal.sample(rng);
            }
        }
        // (T Tᵀ)_ij = sum over k <= min(i, j) of T_ik T_jk; symmetric.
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
}
