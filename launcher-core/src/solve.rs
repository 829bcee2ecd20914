//! Dense linear solves `A x = b` (pure linear algebra: the model-dependent
//! accelerations are in [`crate::model::accelerations_from`]).
//!
//! Matrices are `n * n` slices, row by row; every function works in a
//! caller-provided workspace of `n * n + n` values and never allocates.
//!
//! The mass matrix of a mechanical system is symmetric positive definite, so
//! the first choice is a Cholesky decomposition in its square-root-free form
//! `A = L D L^T` (`L` unit lower triangular, `D` diagonal): it reads only
//! the lower triangle, takes one division per row (the reciprocal of `d_i`,
//! so that everything else multiplies) and no square root. When it fails
//! (the matrix is not positive definite, or so badly conditioned that
//! `min d_i / max d_i < n eps`, the squared ratio of the Cholesky factor's
//! extreme diagonal entries) the solver falls back to an LU decomposition
//! with partial pivoting.
//!
//! A model whose size is known only at run time calls [`solve_linear`]
//! ([`solve_linear_inline`] is the same, always inlined); generated code,
//! which keeps fixed-size arrays inside, calls [`solve_linear_fixed`], the
//! same algorithm on arrays of a constant size, so that its loops unroll.
//! All of them perform the same operations in the same order, so they agree
//! bit for bit (tested on random matrices of every size up to 12).

/// Which decomposition solved the system.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveMethod {
    /// Cholesky, as `A = L D L^T` (the matrix was positive definite).
    Cholesky,
    /// LU with partial pivoting (Cholesky failed).
    Lu,
}

/// Smallest acceptable ratio `(min L_ii / max L_ii)^2` of a Cholesky factor
/// (`min d_i / max d_i` of `L D L^T`), an estimate of the reciprocal
/// condition number; below it the matrix is treated as numerically singular
/// for Cholesky and LU is tried.
#[inline(always)]
fn cholesky_rcond_limit(n: usize) -> f64 {
    (n.max(1) as f64) * f64::EPSILON
}

/// Solves `a x = b` with Cholesky, falling back to LU with partial pivoting
/// (`work`: `n * n + n` values).
///
/// Returns the method that produced the solution, or `None` if both
/// decompositions fail or the solution is not finite (`x` is then
/// undefined). Only the lower triangle of `a` is read by the Cholesky
/// attempt (the matrix is assumed symmetric); the LU fallback reads all of
/// it. Never allocates.
pub fn solve_linear(
    n: usize,
    a: &[f64],
    b: &[f64],
    x: &mut [f64],
    work: &mut [f64],
) -> Option<SolveMethod> {
    solve_linear_inline(n, a, b, x, work)
}

/// [`solve_linear`], always inlined (see the module docs).
#[inline(always)]
pub fn solve_linear_inline(
    n: usize,
    a: &[f64],
    b: &[f64],
    x: &mut [f64],
    work: &mut [f64],
) -> Option<SolveMethod> {
    if cholesky_inline(n, a, b, x, work) {
        return Some(SolveMethod::Cholesky);
    }
    lu_inline(n, a, b, x, work).then_some(SolveMethod::Lu)
}

/// Solves `a x = b` with an `L D L^T` (square-root-free Cholesky)
/// decomposition, reading only the lower triangle of `a` (`work`:
/// `n * n + n` values); returns whether it succeeded.
///
/// `L` is unit lower triangular and `D = diag(d)`; the Cholesky factor is
/// `L sqrt(D)`, so `d_i` is the square of its `i`-th diagonal entry. Fails
/// if `a` is not numerically positive definite: some `d_i` is not positive
/// (or is NaN), or `min d_i / max d_i < n eps`, the criterion
/// `(min L_ii / max L_ii)^2 < n eps` on the Cholesky factor's diagonal.
/// Also fails if the solution is not finite. Never allocates.
pub fn solve_cholesky(n: usize, a: &[f64], b: &[f64], x: &mut [f64], work: &mut [f64]) -> bool {
    cholesky_inline(n, a, b, x, work)
}

#[inline(always)]
fn cholesky_inline(n: usize, a: &[f64], b: &[f64], x: &mut [f64], work: &mut [f64]) -> bool {
    if n == 0 {
        return true;
    }
    let (m, rd) = work[..n * n + n].split_at_mut(n * n);
    let (a, b, x) = (&a[..n * n], &b[..n], &mut x[..n]);
    // In place on a copy of `a`: the strictly lower part of row `i` first
    // holds `w_j = L_ij d_j`, then `L_ij = w_j / d_j`; the rows above `i`
    // are final when row `i` is built. The upper triangle is never read.
    m.copy_from_slice(a);
    // Reciprocals `1 / d_i` in `rd`, so that the rest multiplies.
    let mut dmin = f64::INFINITY;
    let mut dmax = 0.0_f64;
    for i in 0..n {
        for j in 0..i {
            let mut w = m[i * n + j];
            for k in 0..j {
                w -= m[i * n + k] * m[j * n + k];
            }
            m[i * n + j] = w;
        }
        let mut d = m[i * n + i];
        for j in 0..i {
            let w = m[i * n + j];
            let lij = w * rd[j];
            d -= w * lij;
            m[i * n + j] = lij;
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        dmin = dmin.min(d);
        dmax = dmax.max(d);
        rd[i] = 1.0 / d;
    }
    // NaN when `d` holds infinities: rejected too.
    let ratio = dmin / dmax;
    if ratio.is_nan() || ratio < cholesky_rcond_limit(n) {
        return false;
    }
    // L y = b, D z = y, L^T x = z, all in `x`.
    x.copy_from_slice(b);
    for i in 0..n {
        let mut s = x[i];
        for j in 0..i {
            s -= m[i * n + j] * x[j];
        }
        x[i] = s;
    }
    for i in 0..n {
        x[i] *= rd[i];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for j in i + 1..n {
            s -= m[j * n + i] * x[j];
        }
        x[i] = s;
    }
    x.iter().all(|v| v.is_finite())
}

/// Solves `a x = b` by Gaussian elimination with partial pivoting (`work`:
/// at least `n * n` values); returns whether it succeeded.
///
/// A pivot whose magnitude is at most `n eps max|a_ij|` counts as zero and
/// the matrix as singular; so does a non-finite solution.
pub fn solve_lu(n: usize, a: &[f64], b: &[f64], x: &mut [f64], work: &mut [f64]) -> bool {
    lu_inline(n, a, b, x, work)
}

#[inline(always)]
fn lu_inline(n: usize, a: &[f64], b: &[f64], x: &mut [f64], work: &mut [f64]) -> bool {
    let m = &mut work[..n * n];
    let (a, b, x) = (&a[..n * n], &b[..n], &mut x[..n]);
    m.copy_from_slice(a);
    x.copy_from_slice(b);
    let mut scale = 0.0_f64;
    for v in m.iter() {
        if !v.is_finite() {
            return false;
        }
        scale = scale.max(v.abs());
    }
    if n > 0 && (scale.is_nan() || scale <= 0.0) {
        return false;
    }
    let tiny = (n as f64) * f64::EPSILON * scale;
    for k in 0..n {
        let mut p = k;
        for i in k + 1..n {
            if m[i * n + k].abs() > m[p * n + k].abs() {
                p = i;
            }
        }
        let pivot_abs = m[p * n + k].abs();
        if pivot_abs.is_nan() || pivot_abs <= tiny {
            return false;
        }
        if p != k {
            for j in 0..n {
                m.swap(p * n + j, k * n + j);
            }
            x.swap(p, k);
        }
        let pivot = m[k * n + k];
        for i in k + 1..n {
            let f = m[i * n + k] / pivot;
            if f != 0.0 {
                for j in k..n {
                    m[i * n + j] -= f * m[k * n + j];
                }
                x[i] -= f * x[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut s = x[k];
        for j in k + 1..n {
            s -= m[k * n + j] * x[j];
        }
        x[k] = s / m[k * n + k];
    }
    x.iter().all(|v| v.is_finite())
}

/// [`solve_linear`] on arrays of a size known at compile time, for the
/// generated code of a model: the same operations in the same order (so
/// the same bits), with the loops over constant bounds.
#[inline]
pub fn solve_linear_fixed<const N: usize>(
    a: &[[f64; N]; N],
    b: &[f64; N],
    x: &mut [f64; N],
) -> Option<SolveMethod> {
    if cholesky_fixed(a, b, x) {
        return Some(SolveMethod::Cholesky);
    }
    lu_fixed(a, b, x).then_some(SolveMethod::Lu)
}

fn cholesky_fixed<const N: usize>(a: &[[f64; N]; N], b: &[f64; N], x: &mut [f64; N]) -> bool {
    if N == 0 {
        return true;
    }
    let mut m = *a;
    let mut rd = [0.0; N];
    let mut dmin = f64::INFINITY;
    let mut dmax = 0.0_f64;
    for i in 0..N {
        for j in 0..i {
            let mut w = m[i][j];
            for k in 0..j {
                w -= m[i][k] * m[j][k];
            }
            m[i][j] = w;
        }
        let mut d = m[i][i];
        for j in 0..i {
            let w = m[i][j];
            let lij = w * rd[j];
            d -= w * lij;
            m[i][j] = lij;
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        dmin = dmin.min(d);
        dmax = dmax.max(d);
        rd[i] = 1.0 / d;
    }
    let ratio = dmin / dmax;
    if ratio.is_nan() || ratio < cholesky_rcond_limit(N) {
        return false;
    }
    *x = *b;
    for i in 0..N {
        let mut s = x[i];
        for j in 0..i {
            s -= m[i][j] * x[j];
        }
        x[i] = s;
    }
    for i in 0..N {
        x[i] *= rd[i];
    }
    for i in (0..N).rev() {
        let mut s = x[i];
        for j in i + 1..N {
            s -= m[j][i] * x[j];
        }
        x[i] = s;
    }
    x.iter().all(|v| v.is_finite())
}

fn lu_fixed<const N: usize>(a: &[[f64; N]; N], b: &[f64; N], x: &mut [f64; N]) -> bool {
    let mut m = *a;
    *x = *b;
    let mut scale = 0.0_f64;
    for v in m.as_flattened() {
        if !v.is_finite() {
            return false;
        }
        scale = scale.max(v.abs());
    }
    if N > 0 && (scale.is_nan() || scale <= 0.0) {
        return false;
    }
    let tiny = (N as f64) * f64::EPSILON * scale;
    for k in 0..N {
        let mut p = k;
        for i in k + 1..N {
            if m[i][k].abs() > m[p][k].abs() {
                p = i;
            }
        }
        let pivot_abs = m[p][k].abs();
        if pivot_abs.is_nan() || pivot_abs <= tiny {
            return false;
        }
        if p != k {
            m.swap(p, k);
            x.swap(p, k);
        }
        let pivot = m[k][k];
        for i in k + 1..N {
            let f = m[i][k] / pivot;
            if f != 0.0 {
                for j in k..N {
                    m[i][j] -= f * m[k][j];
                }
                x[i] -= f * x[k];
            }
        }
    }
    for k in (0..N).rev() {
        let mut s = x[k];
        for j in k + 1..N {
            s -= m[k][j] * x[j];
        }
        x[k] = s / m[k][k];
    }
    x.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residual(n: usize, a: &[f64], x: &[f64], b: &[f64]) -> f64 {
        (0..n)
            .map(|i| ((0..n).map(|j| a[i * n + j] * x[j]).sum::<f64>() - b[i]).abs())
            .fold(0.0, f64::max)
    }

    fn solve(n: usize, a: &[f64], b: &[f64]) -> Option<(Vec<f64>, SolveMethod)> {
        let mut x = vec![0.0; n];
        let mut w = vec![0.0; n * n + n];
        solve_linear(n, a, b, &mut x, &mut w).map(|m| (x, m))
    }

    #[test]
    fn cholesky_solves_spd() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let b = [1.0, -2.0, 0.5];
        let (x, m) = solve(3, &a, &b).unwrap();
        assert_eq!(m, SolveMethod::Cholesky);
        assert!(residual(3, &a, &x, &b) < 1e-14);
    }

    #[test]
    fn lu_takes_over_for_indefinite() {
        let a = [0.0, 2.0, 2.0, 1.0];
        let b = [2.0, 3.0];
        let (x, m) = solve(2, &a, &b).unwrap();
        assert_eq!(m, SolveMethod::Lu);
        assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn singular_is_rejected() {
        assert!(solve(2, &[1.0, 1.0, 1.0, 1.0], &[1.0, 2.0]).is_none());
        assert!(solve(3, &[0.0; 9], &[1.0, 2.0, 3.0]).is_none());
        assert!(solve(2, &[f64::NAN, 0.0, 0.0, 1.0], &[1.0, 2.0]).is_none());
    }

    #[test]
    fn lu_matches_cholesky() {
        let a = [5.0, 2.0, 1.0, 2.0, 6.0, 2.0, 1.0, 2.0, 7.0];
        let b = [1.0, 2.0, 3.0];
        let (mut x1, mut x2, mut w) = ([0.0; 3], [0.0; 3], [0.0; 12]);
        assert!(solve_cholesky(3, &a, &b, &mut x1, &mut w));
        assert!(solve_lu(3, &a, &b, &mut x2, &mut w));
        for i in 0..3 {
            assert!((x1[i] - x2[i]).abs() < 1e-14);
        }
    }

    /// The fixed-size solve against the one on slices, bit for bit, for
    /// one size `N`: random symmetric positive definite matrices (Cholesky),
    /// indefinite ones (LU), and singular ones (refused by both).
    fn fixed_equals_slices<const N: usize>(seed: u64) {
        let mut state = seed;
        let mut rnd = move || {
            // xorshift64*: deterministic, in (-1, 1).
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        for case in 0..200 {
            let mut a = [[0.0; N]; N];
            for i in 0..N {
                for j in 0..N {
                    a[i][j] = rnd();
                }
            }
            match case % 3 {
                // A A^T + N I: positive definite.
                0 => {
                    let g = a;
                    for i in 0..N {
                        for j in 0..N {
                            a[i][j] = (0..N).map(|k| g[i][k] * g[j][k]).sum::<f64>()
                                + if i == j { N as f64 } else { 0.0 };
                        }
                    }
                }
                // Symmetric, indefinite in general.
                1 => {
                    for i in 0..N {
                        for j in 0..i {
                            a[i][j] = a[j][i];
                        }
                    }
                }
                // Two equal rows: singular.
                _ if N > 1 => a[N - 1] = a[0],
                _ => a[0][0] = 0.0,
            }
            let mut b = [0.0; N];
            b.iter_mut().for_each(|v| *v = rnd());
            let mut x_fixed = [0.0; N];
            let m_fixed = solve_linear_fixed(&a, &b, &mut x_fixed);
            let (mut x_slice, mut work) = (vec![0.0; N], vec![0.0; N * N + N]);
            let m_slice = solve_linear(N, a.as_flattened(), &b, &mut x_slice, &mut work);
            assert_eq!(m_fixed, m_slice, "N = {N}, case {case}");
            if m_fixed.is_some() {
                let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&x_fixed), bits(&x_slice), "N = {N}, case {case}");
            }
        }
    }

    #[test]
    fn fixed_size_solve_equals_the_solve_on_slices_bit_for_bit() {
        fixed_equals_slices::<1>(1);
        fixed_equals_slices::<2>(2);
        fixed_equals_slices::<3>(3);
        fixed_equals_slices::<4>(4);
        fixed_equals_slices::<5>(5);
        fixed_equals_slices::<6>(6);
        fixed_equals_slices::<7>(7);
        fixed_equals_slices::<8>(8);
        fixed_equals_slices::<12>(12);
    }
}
