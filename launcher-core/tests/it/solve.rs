//! The linear solver: `L D L^T` (Cholesky) against random symmetric
//! positive definite matrices and against LU, and the cases that must fall
//! back to LU or fail.

use launcher_core::solve::{self, SolveMethod};
use proptest::prelude::*;

// The solvers work on `n * n` slices, row by row, in a caller's workspace
// of `n * n + n` values. These wrappers give them a matrix of rows and
// return the solution, so that the tests read as equations; the workspace
// is filled with NaN first, so that a solver that read it before writing
// it would fail them.

/// `a` row by row.
fn flat<const N: usize>(a: &[[f64; N]; N]) -> Vec<f64> {
    a.iter().flatten().copied().collect()
}

/// A workspace of `n * n + n` values, every one NaN.
fn workspace(n: usize) -> Vec<f64> {
    vec![f64::NAN; n * n + n]
}

/// [`solve::solve_cholesky`]: the solution, or `None` if it failed.
fn solve_cholesky<const N: usize>(a: &[[f64; N]; N], b: &[f64; N]) -> Option<[f64; N]> {
    let mut x = [f64::NAN; N];
    solve::solve_cholesky(N, &flat(a), b, &mut x, &mut workspace(N)).then_some(x)
}

/// [`solve::solve_lu`]: the solution, or `None` if it failed.
fn solve_lu<const N: usize>(a: &[[f64; N]; N], b: &[f64; N]) -> Option<[f64; N]> {
    let mut x = [f64::NAN; N];
    solve::solve_lu(N, &flat(a), b, &mut x, &mut workspace(N)).then_some(x)
}

/// [`solve::solve_linear`]: the solution and the method, or `None`.
fn solve_linear<const N: usize>(
    a: &[[f64; N]; N],
    b: &[f64; N],
) -> Option<([f64; N], SolveMethod)> {
    let mut x = [f64::NAN; N];
    solve::solve_linear(N, &flat(a), b, &mut x, &mut workspace(N)).map(|m| (x, m))
}

fn inf_norm<const N: usize>(x: &[f64; N]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

fn mat_inf_norm<const N: usize>(a: &[[f64; N]; N]) -> f64 {
    a.iter()
        .map(|row| row.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `||a x - b|| / (||a|| ||x|| + ||b||)` in the max norm: the normwise
/// backward error of `x`.
fn rel_residual<const N: usize>(a: &[[f64; N]; N], x: &[f64; N], b: &[f64; N]) -> f64 {
    let r: [f64; N] = std::array::from_fn(|i| (0..N).map(|j| a[i][j] * x[j]).sum::<f64>() - b[i]);
    let scale = mat_inf_norm(a) * inf_norm(x) + inf_norm(b);
    if scale == 0.0 {
        0.0
    } else {
        inf_norm(&r) / scale
    }
}

/// `D (M M^T + shift I) D` with `M` the leading `N x N` block of `m` (row
/// major) and `D = diag(10^e_i)`: symmetric positive definite, with
/// `cond(M M^T + shift I) <= (N^2 + shift) / shift`.
fn spd<const N: usize>(m: &[f64], shift: f64, e: &[f64]) -> [[f64; N]; N] {
    let mm = |i: usize, k: usize| m[i * N + k];
    let d: [f64; N] = std::array::from_fn(|i| 10f64.powf(e[i]));
    std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            let mut s = (0..N).map(|k| mm(i, k) * mm(j, k)).sum::<f64>();
            if i == j {
                s += shift;
            }
            d[i] * s * d[j]
        })
    })
}

fn check_spd<const N: usize>(
    m: &[f64],
    shift: f64,
    e: &[f64],
    b: &[f64],
) -> Result<(), TestCaseError> {
    let a = spd::<N>(m, shift, e);
    let b: [f64; N] = std::array::from_fn(|i| b[i]);
    let x = solve_cholesky(&a, &b);
    prop_assert!(x.is_some(), "Cholesky rejected an SPD matrix: {a:?}");
    let x = x.unwrap();
    let r = rel_residual(&a, &x, &b);
    prop_assert!(r < 1e-13, "N = {N}: relative residual {r:e}");
    let (xl, method) = solve_linear(&a, &b).unwrap();
    prop_assert_eq!(method, SolveMethod::Cholesky);
    prop_assert_eq!(xl, x);
    Ok(())
}

fn check_against_lu<const N: usize>(m: &[f64], shift: f64, b: &[f64]) -> Result<(), TestCaseError> {
    let a = spd::<N>(m, shift, &[0.0; 8]);
    let b: [f64; N] = std::array::from_fn(|i| b[i]);
    let x = solve_cholesky(&a, &b).unwrap();
    let y = solve_lu(&a, &b).unwrap();
    // cond(a) <= (64 + shift) / shift < 6500, so the two agree to about
    // cond * N eps.
    let diff: [f64; N] = std::array::from_fn(|i| x[i] - y[i]);
    let rel = inf_norm(&diff) / inf_norm(&y).max(f64::MIN_POSITIVE);
    prop_assert!(rel < 1e-9, "N = {N}: Cholesky and LU differ by {rel:e}");
    Ok(())
}

macro_rules! for_sizes_1_to_8 {
    ($f:ident, $($arg:expr),*) => {{
        $f::<1>($($arg),*)?;
        $f::<2>($($arg),*)?;
        $f::<3>($($arg),*)?;
        $f::<4>($($arg),*)?;
        $f::<5>($($arg),*)?;
        $f::<6>($($arg),*)?;
        $f::<7>($($arg),*)?;
        $f::<8>($($arg),*)?;
    }};
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_spd_small_residual(
        m in prop::collection::vec(-1.0f64..1.0, 64),
        shift in 0.01f64..1.0,
        b in prop::collection::vec(-10.0f64..10.0, 8),
    ) {
        for_sizes_1_to_8!(check_spd, &m, shift, &[0.0; 8], &b);
    }

    #[test]
    fn random_badly_scaled_spd_small_residual(
        m in prop::collection::vec(-1.0f64..1.0, 64),
        shift in 0.01f64..1.0,
        e in prop::collection::vec(-2.0f64..2.0, 8),
        b in prop::collection::vec(-10.0f64..10.0, 8),
    ) {
        for_sizes_1_to_8!(check_spd, &m, shift, &e, &b);
    }

    #[test]
    fn random_spd_agrees_with_lu(
        m in prop::collection::vec(-1.0f64..1.0, 64),
        shift in 0.01f64..1.0,
        b in prop::collection::vec(-10.0f64..10.0, 8),
    ) {
        for_sizes_1_to_8!(check_against_lu, &m, shift, &b);
    }

    /// Making one diagonal entry of an SPD matrix negative leaves a
    /// symmetric matrix that is not positive definite.
    #[test]
    fn random_indefinite_is_rejected_by_cholesky(
        m in prop::collection::vec(-1.0f64..1.0, 16),
        shift in 0.01f64..1.0,
        k in 0usize..4,
        b in prop::collection::vec(-10.0f64..10.0, 4),
    ) {
        let mut a = spd::<4>(&m, shift, &[0.0; 4]);
        a[k][k] = -a[k][k];
        let b: [f64; 4] = std::array::from_fn(|i| b[i]);
        prop_assert!(solve_cholesky(&a, &b).is_none());
        if let Some((x, method)) = solve_linear(&a, &b) {
            prop_assert_eq!(method, SolveMethod::Lu);
            prop_assert_eq!(Some(x), solve_lu(&a, &b));
        }
    }
}

#[test]
fn indefinite_falls_back_to_lu() {
    // Eigenvalues 3, -1, 1: positive diagonal, yet indefinite.
    let a = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let b = [3.0, 3.0, 2.0];
    assert!(solve_cholesky(&a, &b).is_none());
    let (x, method) = solve_linear(&a, &b).unwrap();
    assert_eq!(method, SolveMethod::Lu);
    for (xi, want) in x.iter().zip([1.0, 1.0, 2.0]) {
        assert!((xi - want).abs() < 1e-15, "{x:?}");
    }
    // Zero leading entry: the first pivot of Cholesky vanishes.
    let a = [[0.0, 1.0], [1.0, 0.0]];
    assert!(solve_cholesky(&a, &[1.0, 2.0]).is_none());
    let (x, method) = solve_linear(&a, &[1.0, 2.0]).unwrap();
    assert_eq!(method, SolveMethod::Lu);
    assert_eq!(x, [2.0, 1.0]);
    // Negative definite.
    let a = [[-2.0, 0.5], [0.5, -1.0]];
    let b = [1.0, 1.0];
    assert!(solve_cholesky(&a, &b).is_none());
    let (x, method) = solve_linear(&a, &b).unwrap();
    assert_eq!(method, SolveMethod::Lu);
    assert!(rel_residual(&a, &x, &b) < 1e-15);
}

#[test]
fn singular_is_rejected_by_both() {
    // Rank 1 and rank 2 with exact arithmetic: the last `d` is exactly 0.
    let a = [[1.0, 2.0], [2.0, 4.0]];
    let b = [1.0, 1.0];
    assert!(solve_cholesky(&a, &b).is_none());
    assert!(solve_lu(&a, &b).is_none());
    assert!(solve_linear(&a, &b).is_none());
    // v v^T + w w^T, v = (1, 2, 3), w = (0, 1, 1).
    let a = [[1.0, 2.0, 3.0], [2.0, 5.0, 7.0], [3.0, 7.0, 10.0]];
    let b = [1.0, 2.0, 3.0];
    assert!(solve_cholesky(&a, &b).is_none());
    assert!(solve_lu(&a, &b).is_none());
    assert!(solve_linear(&a, &b).is_none());
    let z = [[0.0; 4]; 4];
    assert!(solve_cholesky(&z, &[1.0; 4]).is_none());
    assert!(solve_lu(&z, &[1.0; 4]).is_none());
}

/// `Q diag(lambda) Q^T` with the Householder reflection `Q = I - 2 v v^T / v^T v`.
fn rotated<const N: usize>(lambda: [f64; N]) -> [[f64; N]; N] {
    let v: [f64; N] = std::array::from_fn(|i| (i + 1) as f64);
    let vv: f64 = v.iter().map(|x| x * x).sum();
    let q: [[f64; N]; N] = std::array::from_fn(|i| {
        std::array::from_fn(|j| f64::from(u8::from(i == j)) - 2.0 * v[i] * v[j] / vv)
    });
    std::array::from_fn(|i| {
        std::array::from_fn(|j| (0..N).map(|k| q[i][k] * lambda[k] * q[j][k]).sum())
    })
}

#[test]
fn nearly_singular_spd_is_rejected_by_cholesky() {
    // Condition 1e17, the entries exactly representable (a rotated
    // spectrum would not do: rounding the entries to f64 perturbs the
    // smallest eigenvalue by about eps, far more than 1e-17).
    let a = [[1.0, 0.0], [0.0, 1e-17]];
    assert!(solve_cholesky(&a, &[1.0, 1.0]).is_none());
    let a = [[1e-17, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 1.0]];
    assert!(solve_cholesky(&a, &[1.0, 1.0, 1.0]).is_none());
    // Not diagonal: det = 316199525 - 17782^2 = 1 and trace ~ 3.162e8, so
    // the eigenvalues are ~3.162e8 and ~3.162e-9 (condition ~1e17).
    let a = [[316_199_525.0, 17_782.0], [17_782.0, 1.0]];
    assert!(solve_cholesky(&a, &[1.0, 1.0]).is_none());
    // The same block inside a well-conditioned 5 x 5 system.
    let mut a = [[0.0; 5]; 5];
    a[0] = [4.0, 1.0, 0.5, 0.0, 0.0];
    a[1] = [1.0, 3.0, 0.2, 0.0, 0.0];
    a[2] = [0.5, 0.2, 2.0, 0.0, 0.0];
    a[3][3] = 316_199_525.0;
    a[3][4] = 17_782.0;
    a[4][3] = 17_782.0;
    a[4][4] = 1.0;
    assert!(solve_cholesky(&a, &[1.0; 5]).is_none());
}

#[test]
fn moderately_ill_conditioned_spd_is_accepted() {
    // Condition 1e10 is well within `1 / (N eps)`.
    let a = [[1.0, 0.0], [0.0, 1e-10]];
    assert_eq!(solve_cholesky(&a, &[1.0, 1.0]), Some([1.0, 1e10]));
    let a = rotated([1.0, 0.5, 0.3, 0.2, 1e-10]);
    let b = [1.0, -1.0, 2.0, 0.5, 0.0];
    let x = solve_cholesky(&a, &b).unwrap();
    assert!(rel_residual(&a, &x, &b) < 1e-15);
}

#[test]
fn empty_system() {
    let a: [[f64; 0]; 0] = [];
    let b: [f64; 0] = [];
    assert_eq!(solve_cholesky(&a, &b), Some([]));
    assert_eq!(solve_lu(&a, &b), Some([]));
    assert_eq!(solve_linear(&a, &b), Some(([], SolveMethod::Cholesky)));
}

#[test]
fn one_by_one() {
    assert_eq!(solve_cholesky(&[[4.0]], &[2.0]), Some([0.5]));
    assert!(solve_cholesky(&[[0.0]], &[2.0]).is_none());
    assert!(solve_cholesky(&[[-4.0]], &[2.0]).is_none());
    assert_eq!(
        solve_linear(&[[-4.0]], &[2.0]),
        Some(([-0.5], SolveMethod::Lu))
    );
}

#[test]
fn upper_triangle_is_not_read() {
    let sym = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
    let mut lower = sym;
    lower[0][1] = f64::NAN;
    lower[0][2] = 1e300;
    lower[1][2] = f64::INFINITY;
    let b = [1.0, -2.0, 0.5];
    let x = solve_cholesky(&sym, &b).unwrap();
    assert_eq!(solve_cholesky(&lower, &b), Some(x));
    assert!(rel_residual(&sym, &x, &b) < 1e-16);
}

#[test]
fn non_finite_gives_none() {
    let a = [[2.0, 0.0], [0.0, 1.0]];
    assert!(solve_cholesky(&a, &[f64::INFINITY, 0.0]).is_none());
    assert!(solve_cholesky(&a, &[0.0, f64::NAN]).is_none());
    assert!(solve_linear(&a, &[f64::NAN, 0.0]).is_none());
    // The solution overflows.
    assert!(solve_cholesky(&[[1e-300]], &[1e300]).is_none());
    // Non-finite entries of the lower triangle.
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let a = [[bad, 0.0], [0.0, 1.0]];
        assert!(solve_cholesky(&a, &[1.0, 1.0]).is_none(), "{bad}");
        let a = [[1.0, 0.0], [bad, 1.0]];
        assert!(solve_cholesky(&a, &[1.0, 1.0]).is_none(), "{bad}");
        let a = [[f64::INFINITY, 0.0], [0.0, f64::INFINITY]];
        assert!(solve_cholesky(&a, &[1.0, 1.0]).is_none());
    }
}
