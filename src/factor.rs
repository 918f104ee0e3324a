//! Small dense factorizations used by the random-matrix model.
//!
//! The model perturbs *factors* of the nominal matrices (docs/model.md section 5),
//! so it needs the factors themselves, in a form that never fails on the
//! matrices it meets: `C~` is exactly zero at rest and may be singular, and
//! the germ product must then reproduce that same singular matrix. The LU
//! here therefore skips elimination on a zero pivot column instead of
//! dividing by zero, which general-purpose decompositions do not promise.

use nalgebra::{SMatrix, SVector};

/// `A = P L U`: `perm[r]` is the row of `A` that row `r` of `L U` lands on,
/// `L` unit lower triangular, `U` upper triangular.
#[derive(Clone, Copy, Debug)]
pub struct Lu<const N: usize> {
    pub l: SMatrix<f64, N, N>,
    pub u: SMatrix<f64, N, N>,
    pub perm: [usize; N],
}

impl<const N: usize> Lu<N> {
    /// LU with partial pivoting (largest magnitude in the column).
    // Elimination reads as the textbook's index loops.
    #[allow(clippy::needless_range_loop)]
    pub fn new(a: &SMatrix<f64, N, N>) -> Lu<N> {
        // Row-major working copy: eliminations then run along contiguous rows.
        let mut w: [[f64; N]; N] = std::array::from_fn(|r| std::array::from_fn(|c| a[(r, c)]));
        let mut perm: [usize; N] = std::array::from_fn(|r| r);
        for k in 0..N {
            let mut pivot_row = k;
            for i in k + 1..N {
                if w[i][k].abs() > w[pivot_row][k].abs() {
                    pivot_row = i;
                }
            }
            // Rows of L below the diagonal travel with their rows of U.
            w.swap(k, pivot_row);
            perm.swap(k, pivot_row);
            let pivot = w[k][k];
            if pivot == 0.0 {
                // The whole remaining column is zero: nothing to eliminate.
                continue;
            }
            for i in k + 1..N {
                let f = w[i][k] / pivot;
                w[i][k] = f;
                for j in k + 1..N {
                    w[i][j] -= f * w[k][j];
                }
            }
        }
        let l = SMatrix::from_fn(|r, c| match r.cmp(&c) {
            std::cmp::Ordering::Greater => w[r][c],
            std::cmp::Ordering::Equal => 1.0,
            std::cmp::Ordering::Less => 0.0,
        });
        let u = SMatrix::from_fn(|r, c| if r <= c { w[r][c] } else { 0.0 });
        Lu { l, u, perm }
    }

    /// `P L`: the rows of `L` placed back where they came from.
    pub fn pl(&self) -> SMatrix<f64, N, N> {
        let mut pl = SMatrix::<f64, N, N>::zeros();
        for r in 0..N {
            pl.set_row(self.perm[r], &self.l.row(r));
        }
        pl
    }

    /// `(P L) v`, without forming `P L`.
    pub fn pl_mul(&self, v: &SVector<f64, N>) -> SVector<f64, N> {
        let mut out = SVector::<f64, N>::zeros();
        for r in 0..N {
            let mut x = v[r];
            for j in 0..r {
                x += self.l[(r, j)] * v[j];
            }
            out[self.perm[r]] = x;
        }
        out
    }

    /// `U v`.
    pub fn u_mul(&self, v: &SVector<f64, N>) -> SVector<f64, N> {
        let mut out = SVector::<f64, N>::zeros();
        for r in 0..N {
            let mut x = 0.0;
            for j in r..N {
                x += self.u[(r, j)] * v[j];
            }
            out[r] = x;
        }
        out
    }

    /// Solves `A x = b`; `None` when `A` is singular.
    pub fn solve(&self, b: &SVector<f64, N>) -> Option<SVector<f64, N>> {
        let mut y = SVector::<f64, N>::zeros();
        for r in 0..N {
            let mut s = b[self.perm[r]];
            for j in 0..r {
                s -= self.l[(r, j)] * y[j];
            }
            y[r] = s;
        }
        for r in (0..N).rev() {
            let mut s = y[r];
            for j in r + 1..N {
                s -= self.u[(r, j)] * y[j];
            }
            let d = self.u[(r, r)];
            if d == 0.0 {
                return None;
            }
            y[r] = s / d;
        }
        Some(y)
    }

    /// `A^-1`, column by column; `None` when `A` is singular.
    pub fn inverse(&self) -> Option<SMatrix<f64, N, N>> {
        let mut inv = SMatrix::<f64, N, N>::zeros();
        for k in 0..N {
            let mut unit = SVector::<f64, N>::zeros();
            unit[k] = 1.0;
            let col = self.solve(&unit)?;
            inv.set_column(k, &col);
        }
        Some(inv)
    }
}

/// Lower-triangular Cholesky factor `L` with `A = L Lᵀ`; `None` unless `A`
/// is (numerically) symmetric positive definite.
pub fn cholesky<const N: usize>(a: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    let mut l = SMatrix::<f64, N, N>::zeros();
    for j in 0..N {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > 0.0) {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..N {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / d;
        }
    }
    Some(l)
}

/// Solves `L Lᵀ x = b` given the Cholesky factor `L`.
pub fn cholesky_solve<const N: usize>(l: &SMatrix<f64, N, N>, b: &SVector<f64, N>) -> SVector<f64, N> {
    let mut y = *b;
    for i in 0..N {
        for k in 0..i {
            y[i] -= l[(i, k)] * y[k];
        }
        y[i] /= l[(i, i)];
    }
    for i in (0..N).rev() {
        for k in i + 1..N {
            y[i] -= l[(k, i)] * y[k];
        }
        y[i] /= l[(i, i)];
    }
    y
}

/// Solves the symmetric positive definite system `A x = b`.
pub fn spd_solve<const N: usize>(a: &SMatrix<f64, N, N>, b: &SVector<f64, N>) -> Option<SVector<f64, N>> {
    cholesky(a).map(|l| cholesky_solve(&l, b))
}

/// The 1-norm (largest column sum of magnitudes).
pub fn norm1<const N: usize>(a: &SMatrix<f64, N, N>) -> f64 {
    a.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}
