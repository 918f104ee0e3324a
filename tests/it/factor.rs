//! The factorizations of the random-matrix model (docs/model.md section 5):
//! Cholesky of `M~`, pivoted LU of `C~` and `E~`, including the zero and
//! singular `C~` met at rest, where the germ product must give back the
//! very same singular matrix.

use nalgebra::{Matrix4, SMatrix, Vector4};
use rand_distr::{Distribution, StandardNormal};
use rmuq::factor::{Lu, cholesky, cholesky_solve, norm1, spd_solve};
use rmuq::mechanism::{Dynamics, Mechanism, Prrr3};
use rmuq::rng::{self, Purpose};
use rmuq::wishart::{Ensemble, Germ};

/// Deterministic Gaussian test matrices.
fn gaussian(index: u64) -> Matrix4<f64> {
    let mut rng = rng::stream(&rng::key(7, Purpose::Calibration), index, 0);
    Matrix4::from_fn(|_, _| StandardNormal.sample(&mut rng))
}

/// The reduced matrices at the paper's test state (docs/model.md section 3).
fn paper_matrices() -> rmuq::mechanism::Reduced<4> {
    let p = Prrr3::new().params(&Prrr3::new().nominal_values());
    Prrr3::new().reduced(&p, &Vector4::new(0.3, 0.3, 0.0, 0.05), &Vector4::new(0.1, -0.2, 0.3, 0.05)).expect("closes")
}

fn assert_close<const N: usize>(got: &SMatrix<f64, N, N>, want: &SMatrix<f64, N, N>, tol: f64, what: &str) {
    let diff = (got - want).abs().max();
    assert!(diff <= tol, "{what}: max difference {diff:e} > {tol:e}\n got {got}\nwant {want}");
}

fn assert_lower_unit(l: &Matrix4<f64>) {
    for i in 0..4 {
        assert_eq!(l[(i, i)], 1.0, "L has a unit diagonal: {l}");
        for j in i + 1..4 {
            assert_eq!(l[(i, j)], 0.0, "L is lower triangular: {l}");
        }
    }
}

fn assert_upper(u: &Matrix4<f64>) {
    for i in 0..4 {
        for j in 0..i {
            assert_eq!(u[(i, j)], 0.0, "U is upper triangular: {u}");
        }
    }
}

/// `P L U = A`, with the factors of the right shape and `|L_ij| <= 1` (partial pivoting).
fn assert_lu_reconstructs(a: &Matrix4<f64>, what: &str) -> Lu<4> {
    let lu = Lu::new(a);
    assert_lower_unit(&lu.l());
    assert_upper(&lu.u());
    assert!(lu.l().abs().max() <= 1.0, "{what}: pivoting keeps |L| <= 1: {}", lu.l());
    let mut perm = lu.perm();
    perm.sort();
    assert_eq!(perm, [0, 1, 2, 3], "{what}: perm is a permutation");
    let scale = a.abs().max().max(f64::MIN_POSITIVE);
    assert_close(&(lu.pl() * lu.u()), a, 1e-14 * scale, &format!("{what}: P L U"));
    lu
}

#[test]
fn cholesky_reconstructs_spd_matrices() {
    let m = paper_matrices().m;
    let l = cholesky(&m).expect("M~ is SPD");
    assert_close(&(l * l.transpose()), &m, 1e-15, "M~ = L Lᵀ");
    for i in 0..20 {
        let g = gaussian(i);
        let a = g * g.transpose() + Matrix4::identity() * 0.1;
        let l = cholesky(&a).expect("SPD");
        for r in 0..4 {
            assert!(l[(r, r)] > 0.0);
            for c in r + 1..4 {
                assert_eq!(l[(r, c)], 0.0, "L is lower triangular");
            }
        }
        assert_close(&(l * l.transpose()), &a, 1e-13 * a.abs().max(), "A = L Lᵀ");
    }
}

#[test]
fn cholesky_refuses_what_is_not_positive_definite() {
    assert!(cholesky(&Matrix4::<f64>::zeros()).is_none());
    assert!(cholesky(&Matrix4::from_diagonal(&Vector4::new(1.0, 2.0, -1.0, 3.0))).is_none());
    // Positive diagonal, indefinite: eigenvalues 3 and -1 in the leading block.
    let mut a = Matrix4::identity();
    a[(0, 1)] = 2.0;
    a[(1, 0)] = 2.0;
    assert!(cholesky(&a).is_none());
    let mut nan = Matrix4::identity();
    nan[(2, 2)] = f64::NAN;
    assert!(cholesky(&nan).is_none());
}

#[test]
fn spd_solves_are_correct() {
    let m = paper_matrices().m;
    let b = Vector4::new(1.0, -2.0, 0.5, 3.0);
    let x = spd_solve(&m, &b).expect("SPD");
    assert!((m * x - b).abs().max() < 1e-13, "residual {}", m * x - b);
    let l = cholesky(&m).expect("SPD");
    assert_eq!(cholesky_solve(&l, &b), x);
    assert!(spd_solve(&-m, &b).is_none());
}

#[test]
fn lu_reconstructs_general_matrices() {
    let r = paper_matrices();
    assert_lu_reconstructs(&r.c, "C~");
    assert_lu_reconstructs(&r.e, "E~");
    for i in 0..50 {
        assert_lu_reconstructs(&gaussian(100 + i), "Gaussian");
    }
}

#[test]
fn lu_of_the_zero_matrix_is_exact() {
    let zero = Matrix4::<f64>::zeros();
    let lu = assert_lu_reconstructs(&zero, "zero");
    assert_eq!(lu.l(), Matrix4::identity());
    assert_eq!(lu.u(), zero);
    assert_eq!(lu.pl() * lu.u(), zero, "exactly zero, no NaN");
    assert!(lu.solve(&Vector4::repeat(1.0)).is_none());
    assert!(lu.inverse().is_none());
}

/// Rank-deficient matrices, including one whose second column vanishes
/// after the first elimination while later columns do not.
fn singular_matrices() -> Vec<(&'static str, Matrix4<f64>)> {
    #[rustfmt::skip]
    let dependent_columns = Matrix4::new(
        1.0, 2.0, 3.0, -1.0,
        2.0, 4.0, 7.0, 0.5,
        3.0, 6.0, 1.0, 2.0,
        -1.0, -2.0, 0.0, 4.0);
    #[rustfmt::skip]
    let rank_one = Matrix4::new(
        1.0, -2.0, 0.5, 3.0,
        2.0, -4.0, 1.0, 6.0,
        -1.0, 2.0, -0.5, -3.0,
        0.0, 0.0, 0.0, 0.0);
    #[rustfmt::skip]
    let zero_first_column = Matrix4::new(
        0.0, 1.0, 2.0, 3.0,
        0.0, 4.0, 5.0, 6.0,
        0.0, 7.0, 8.0, 10.0,
        0.0, 1.0, 1.0, 1.0);
    // C~ is linear in the rates: exactly zero at rest.
    let p = Prrr3::new().params(&Prrr3::new().nominal_values());
    let at_rest = Prrr3::new().reduced(&p, &Vector4::new(0.3, 0.3, 0.0, 0.05), &Vector4::zeros()).expect("closes").c;
    assert_eq!(at_rest, Matrix4::zeros());
    vec![
        ("dependent columns", dependent_columns),
        ("rank one", rank_one),
        ("zero first column", zero_first_column),
        ("C~ at rest", at_rest),
    ]
}

#[test]
fn lu_of_singular_matrices_reconstructs_and_refuses_to_solve() {
    for (what, a) in singular_matrices() {
        let lu = assert_lu_reconstructs(&a, what);
        assert!(lu.pl().iter().chain(lu.u().iter()).all(|x| x.is_finite()), "{what}: finite factors");
        assert!(lu.inverse().is_none(), "{what} has no inverse");
    }
}

#[test]
fn identity_germ_gives_back_the_same_singular_matrix() {
    let germ = Germ::<4>::identity();
    let mut rng = rng::stream(&rng::key(3, Purpose::RandomMatrix), 0, 0);
    for (what, a) in singular_matrices() {
        let lu = Lu::new(&a);
        let sample = lu.pl() * germ.draw(&mut rng) * lu.u();
        assert_close(&sample, &a, 1e-14 * a.abs().max().max(f64::MIN_POSITIVE), what);
    }
    // Zero stays exactly zero under any germ.
    let zero = Lu::new(&Matrix4::zeros());
    let a = Germ::<4>::new(Ensemble::Optimal, 0.5).draw(&mut rng);
    assert_eq!(zero.pl() * a * zero.u(), Matrix4::zeros());
}

#[test]
fn lu_solve_and_inverse_are_correct() {
    for i in 0..20 {
        let a = gaussian(200 + i);
        let lu = Lu::new(&a);
        let b = gaussian(300 + i).column(0).into_owned();
        let x = lu.solve(&b).expect("a Gaussian matrix is regular");
        let cond = norm1(&a) * norm1(&lu.inverse().expect("regular"));
        assert!((a * x - b).abs().max() < 1e-14 * cond * a.abs().max(), "residual {}", a * x - b);
        let inv = lu.inverse().expect("regular");
        assert_close(&(inv * a), &Matrix4::identity(), 1e-14 * cond, "A⁻¹ A = I");
    }
    let e = paper_matrices().e;
    let inv = Lu::new(&e).inverse().expect("E~ is regular at the test state");
    assert_close(&(e * inv), &Matrix4::identity(), 1e-13, "E~ E~⁻¹");
}

#[test]
fn lu_pivots_on_the_largest_magnitude() {
    #[rustfmt::skip]
    let a = Matrix4::new(
        1e-12, 1.0, 0.0, 0.0,
        1.0, 1.0, 0.0, 0.0,
        0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 1.0);
    let lu = Lu::new(&a);
    assert_eq!(lu.perm()[0], 1, "row 1 pivots first");
    let x = lu.solve(&Vector4::new(1.0, 2.0, 3.0, 4.0)).expect("regular");
    // Exact solution: x1 = (1 - 2e-12) / (1 - 1e-12) ≈ 1, x0 = 2 - x1.
    assert!((x[0] - 1.0).abs() < 1e-11 && (x[1] - 1.0).abs() < 1e-11, "{x}");
}

#[test]
fn norm1_is_the_largest_column_sum() {
    #[rustfmt::skip]
    let a = Matrix4::new(
        1.0, -2.0, 0.0, 0.0,
        -3.0, 1.0, 0.0, 0.5,
        0.0, 4.0, 0.0, 0.5,
        0.0, 0.0, 0.0, -0.5);
    assert_eq!(norm1(&a), 7.0);
}
