//! Small dense factorizations used by the controller and the random-matrix model.
//!
//! The model perturbs *factors* of the nominal matrices (docs/model.md section 5),
//! so it needs the factors themselves, in a form that never fails on the
//! matrices it meets: `C~` is exactly zero at rest and may be singular, and
//! the germ product must then reproduce that same singular matrix. The LU
//! here therefore skips elimination on a zero pivot column instead of
//! dividing by zero, which general-purpose decompositions do not promise.
//!
//! Everything is written once over [`Real`] on row-major arrays, so that the
//! engine factors a whole batch of samples at a time ([`crate::lanes`]):
//! pivoting exchanges rows by selection, lane by lane, instead of by branch.
//! The `nalgebra` functions at the end are the same code for one matrix.

// The factorizations read as their textbook index loops.
#![allow(clippy::needless_range_loop)]

use nalgebra::{SMatrix, SVector};

use crate::lanes::Real;

/// A square matrix as rows, of one sample (`T = f64`) or of a batch.
pub type Square<T, const N: usize> = [[T; N]; N];

/// `A = P L U` with partial pivoting, `L` unit lower triangular, `U` upper
/// triangular, packed into one array.
#[derive(Clone, Copy, Debug)]
pub struct Lu<const N: usize, T: Real = f64> {
    /// `L` strictly below the diagonal, `U` on and above it.
    w: Square<T, N>,
    /// `swaps[k][i]` (`i > k`): whether elimination step `k` exchanged rows `k` and `i`.
    swaps: [[T::Mask; N]; N],
}

impl<const N: usize> Lu<N, crate::lanes::Lanes> {
    /// Whether these are the factors of a diagonal matrix in every lane: no
    /// exchange, `L = I` and `U` diagonal, all exactly. Then `P L` is the
    /// identity and `U` scales each coordinate, which the implicit step's
    /// columns use to skip products with zeros.
    pub fn is_diagonal(&self) -> bool {
        let exchanged = self.swaps.iter().flatten().any(|lanes| lanes.iter().any(|&swap| swap));
        let off_diagonal = (0..N).flat_map(|r| (0..N).filter(move |&c| c != r).map(move |c| (r, c)));
        !exchanged && off_diagonal.into_iter().all(|(r, c)| self.w[r][c].0.iter().all(|&x| x == 0.0))
    }
}

/// Exchanges `v[i]` and `v[k]` where `mask` holds.
#[inline(always)]
fn swap_where<T: Real>(mask: T::Mask, v: &mut [T], k: usize, i: usize) {
    let (a, b) = (v[k], v[i]);
    v[k] = T::select(mask, b, a);
    v[i] = T::select(mask, a, b);
}

impl<const N: usize, T: Real> Lu<N, T> {
    /// The factorization of `a`. At each step the largest magnitude of the
    /// column moves up to the pivot row (the first one on ties), by one
    /// exchange per row below it.
    #[inline(always)]
    pub fn of(a: &Square<T, N>) -> Lu<N, T> {
        let mut w = *a;
        let mut swaps = [[T::none(); N]; N];
        for k in 0..N {
            for i in k + 1..N {
                let larger = w[i][k].abs().gt(w[k][k].abs());
                swaps[k][i] = larger;
                // Rows of L below the diagonal travel with their rows of U.
                for j in 0..N {
                    let (top, row) = (w[k][j], w[i][j]);
                    w[k][j] = T::select(larger, row, top);
                    w[i][j] = T::select(larger, top, row);
                }
            }
            let pivot = w[k][k];
            // A zero pivot leaves a zero column below it: nothing to eliminate.
            let regular = pivot.nonzero();
            for i in k + 1..N {
                let f = T::select(regular, w[i][k] / pivot, T::zero());
                w[i][k] = f;
                for j in k + 1..N {
                    w[i][j] = w[i][j] - f * w[k][j];
                }
            }
        }
        Lu { w, swaps }
    }

    /// `Pᵀ b`: `b` in the row order of `L U`.
    #[inline(always)]
    fn permute(&self, mut b: [T; N]) -> [T; N] {
        for k in 0..N {
            for i in k + 1..N {
                swap_where::<T>(self.swaps[k][i], &mut b, k, i);
            }
        }
        b
    }

    /// `P v`: `v` back in the row order of `A`.
    #[inline(always)]
    fn unpermute(&self, mut v: [T; N]) -> [T; N] {
        for k in (0..N).rev() {
            for i in (k + 1..N).rev() {
                swap_where::<T>(self.swaps[k][i], &mut v, k, i);
            }
        }
        v
    }

    /// `(P L) v`, without forming `P L`.
    #[inline(always)]
    pub fn pl_times(&self, v: &[T; N]) -> [T; N] {
        let x = std::array::from_fn(|r| {
            let mut x = v[r];
            for j in 0..r {
                x += self.w[r][j] * v[j];
            }
            x
        });
        self.unpermute(x)
    }

    /// `U v`.
    #[inline(always)]
    pub fn u_times(&self, v: &[T; N]) -> [T; N] {
        std::array::from_fn(|r| {
            let mut x = T::zero();
            for j in r..N {
                x += self.w[r][j] * v[j];
            }
            x
        })
    }

    /// `U e_j`, read off the factors: the entries of `u_times` of a unit
    /// vector (its other terms are products with zeros), without the products.
    #[inline(always)]
    pub fn u_column(&self, j: usize) -> [T; N] {
        std::array::from_fn(|r| if r <= j { self.w[r][j] } else { T::zero() })
    }

    /// `U v` for a `v` that is zero but at `j`, when `U` is diagonal: the
    /// one product the full sum of [`Self::u_times`] adds to zeros.
    #[inline(always)]
    pub fn diagonal_u_times(&self, v: &[T; N], j: usize) -> [T; N] {
        std::array::from_fn(|r| if r == j { self.w[j][j] * v[j] } else { T::zero() })
    }

    /// Solves `A x = b`, with whether `A` is regular (where it is not, `x` is garbage).
    #[inline(always)]
    pub fn solve_rows(&self, b: &[T; N]) -> ([T; N], T::Mask) {
        let mut y = self.permute(*b);
        for r in 0..N {
            for j in 0..r {
                y[r] = y[r] - self.w[r][j] * y[j];
            }
        }
        let mut regular = T::all();
        for r in (0..N).rev() {
            for j in r + 1..N {
                y[r] = y[r] - self.w[r][j] * y[j];
            }
            regular = T::and(regular, self.w[r][r].nonzero());
            y[r] = y[r] / self.w[r][r];
        }
        (y, regular)
    }

    /// `A^-1`, column by column, with whether `A` is regular.
    #[inline(always)]
    pub fn inverse_rows(&self) -> (Square<T, N>, T::Mask) {
        let mut inv = [[T::zero(); N]; N];
        let mut regular = T::all();
        for k in 0..N {
            let unit = std::array::from_fn(|r| T::splat(if r == k { 1.0 } else { 0.0 }));
            let (col, ok) = self.solve_rows(&unit);
            regular = T::and(regular, ok);
            for r in 0..N {
                inv[r][k] = col[r];
            }
        }
        (inv, regular)
    }
}

/// Lower-triangular Cholesky factor `L` with `A = L Lᵀ`, with whether `A` is
/// (numerically) symmetric positive definite. Reads the lower triangle.
#[inline(always)]
pub fn cholesky_rows<T: Real, const N: usize>(a: &Square<T, N>) -> (Square<T, N>, T::Mask) {
    let mut l = [[T::zero(); N]; N];
    let mut positive = T::all();
    for j in 0..N {
        let mut d = a[j][j];
        for k in 0..j {
            d = d - l[j][k] * l[j][k];
        }
        positive = T::and(positive, d.positive());
        let d = d.sqrt();
        l[j][j] = d;
        for i in j + 1..N {
            let mut s = a[i][j];
            for k in 0..j {
                s = s - l[i][k] * l[j][k];
            }
            l[i][j] = s / d;
        }
    }
    (l, positive)
}

/// Solves `L Lᵀ x = b` given the Cholesky factor `L`.
#[inline(always)]
pub fn cholesky_solve_rows<T: Real, const N: usize>(l: &Square<T, N>, b: &[T; N]) -> [T; N] {
    let mut y = *b;
    for i in 0..N {
        for k in 0..i {
            y[i] = y[i] - l[i][k] * y[k];
        }
        y[i] = y[i] / l[i][i];
    }
    for i in (0..N).rev() {
        for k in i + 1..N {
            y[i] = y[i] - l[k][i] * y[k];
        }
        y[i] = y[i] / l[i][i];
    }
    y
}

/// `A v`.
#[inline(always)]
pub fn mul_rows<T: Real, const N: usize>(a: &Square<T, N>, v: &[T; N]) -> [T; N] {
    std::array::from_fn(|r| {
        let mut x = T::zero();
        for c in 0..N {
            x += a[r][c] * v[c];
        }
        x
    })
}

/// The 1-norm (largest column sum of magnitudes).
#[inline(always)]
pub fn norm1_rows<T: Real, const N: usize>(a: &Square<T, N>) -> T {
    let mut norm = T::zero();
    for c in 0..N {
        let mut sum = T::zero();
        for row in a {
            sum += row[c].abs();
        }
        norm = norm.max(sum);
    }
    norm
}

/// The rows of `a`.
pub fn rows<const N: usize>(a: &SMatrix<f64, N, N>) -> Square<f64, N> {
    std::array::from_fn(|r| std::array::from_fn(|c| a[(r, c)]))
}

/// The matrix with rows `a`.
pub fn matrix<const N: usize>(a: &Square<f64, N>) -> SMatrix<f64, N, N> {
    SMatrix::from_fn(|r, c| a[r][c])
}

fn vector<const N: usize>(v: &[f64; N]) -> SVector<f64, N> {
    SVector::from_column_slice(v)
}

/// One matrix at a time, as `nalgebra` types.
impl<const N: usize> Lu<N> {
    pub fn new(a: &SMatrix<f64, N, N>) -> Lu<N> {
        Lu::of(&rows(a))
    }

    /// `L`, unit lower triangular.
    pub fn l(&self) -> SMatrix<f64, N, N> {
        SMatrix::from_fn(|r, c| match r.cmp(&c) {
            std::cmp::Ordering::Greater => self.w[r][c],
            std::cmp::Ordering::Equal => 1.0,
            std::cmp::Ordering::Less => 0.0,
        })
    }

    /// `U`, upper triangular.
    pub fn u(&self) -> SMatrix<f64, N, N> {
        SMatrix::from_fn(|r, c| if r <= c { self.w[r][c] } else { 0.0 })
    }

    /// `perm[r]` is the row of `A` that row `r` of `L U` lands on.
    pub fn perm(&self) -> [usize; N] {
        let mut perm: [usize; N] = std::array::from_fn(|r| r);
        for k in 0..N {
            for i in k + 1..N {
                if self.swaps[k][i] {
                    perm.swap(k, i);
                }
            }
        }
        perm
    }

    /// `P L`: the rows of `L` placed back where they came from.
    pub fn pl(&self) -> SMatrix<f64, N, N> {
        let (l, perm) = (self.l(), self.perm());
        SMatrix::from_fn(|r, c| l[(perm.iter().position(|&p| p == r).expect("a permutation"), c)])
    }

    /// Solves `A x = b`; `None` when `A` is singular.
    pub fn solve(&self, b: &SVector<f64, N>) -> Option<SVector<f64, N>> {
        let (x, regular) = self.solve_rows(&std::array::from_fn(|r| b[r]));
        regular.then(|| vector(&x))
    }

    /// `A^-1`; `None` when `A` is singular.
    pub fn inverse(&self) -> Option<SMatrix<f64, N, N>> {
        let (inv, regular) = self.inverse_rows();
        regular.then(|| matrix(&inv))
    }
}

/// Lower-triangular Cholesky factor `L` with `A = L Lᵀ`; `None` unless `A`
/// is (numerically) symmetric positive definite.
pub fn cholesky<const N: usize>(a: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    let (l, positive) = cholesky_rows(&rows(a));
    positive.then(|| matrix(&l))
}

/// Solves `L Lᵀ x = b` given the Cholesky factor `L`.
pub fn cholesky_solve<const N: usize>(l: &SMatrix<f64, N, N>, b: &SVector<f64, N>) -> SVector<f64, N> {
    vector(&cholesky_solve_rows(&rows(l), &std::array::from_fn(|r| b[r])))
}

/// Solves the symmetric positive definite system `A x = b`.
pub fn spd_solve<const N: usize>(a: &SMatrix<f64, N, N>, b: &SVector<f64, N>) -> Option<SVector<f64, N>> {
    cholesky(a).map(|l| cholesky_solve(&l, b))
}

/// The 1-norm (largest column sum of magnitudes).
pub fn norm1<const N: usize>(a: &SMatrix<f64, N, N>) -> f64 {
    norm1_rows(&rows(a))
}
