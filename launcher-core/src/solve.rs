//! Dense linear solves `A x = b` on fixed-size arrays (pure linear algebra:
//! the model-dependent accelerations are in [`crate::ode`]).
//!
//! The mass matrix of a mechanical system is symmetric positive definite, so
//! the first choice is a Cholesky decomposition in its square-root-free form
//! `A = L D L^T` (`L` unit lower triangular, `D` diagonal), written out for
//! `[[f64; N]; N]`: it reads only the lower triangle, takes one division per
//! row (the reciprocal of `d_i`, so that everything else multiplies) and no
//! square root, and its loops have constant trip counts that the compiler
//! unrolls for small `N`. When it fails (the matrix is not positive
//! definite, or so badly conditioned that `min d_i / max d_i < N eps`, the
//! squared ratio of the Cholesky factor's extreme diagonal entries) the
//! solver falls back to an LU decomposition with partial pivoting.
//!
//! Both are written out here rather than taken from nalgebra: nalgebra's
//! `LU` needs the bound `Const<N>: DimMin<Const<N>>`, which holds for every
//! concrete `N` but cannot be proved for a generic `const N`, so it would
//! leak into the signature of every generic function of the runtime, and
//! its generic fixed-size `Cholesky` is slower on the launcher's 5 x 5
//! system than the code here. Both work on copies of `[[f64; N]; N]` in
//! place.
//!
//! Nothing here allocates: both decompositions work on values of fixed size.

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
#[inline]
fn cholesky_rcond_limit(n: usize) -> f64 {
    (n.max(1) as f64) * f64::EPSILON
}

/// Solves `a x = b` with Cholesky, falling back to LU with partial pivoting.
///
/// Returns the solution and the method that produced it, or `None` if both
/// decompositions fail or the solution is not finite. Only the lower
/// triangle of `a` is read by the Cholesky attempt (the matrix is assumed
/// symmetric); the LU fallback reads all of it. Never allocates.
pub fn solve_linear<const N: usize>(
    a: &[[f64; N]; N],
    b: &[f64; N],
) -> Option<([f64; N], SolveMethod)> {
    if let Some(x) = solve_cholesky(a, b) {
        return Some((x, SolveMethod::Cholesky));
    }
    solve_lu(a, b).map(|x| (x, SolveMethod::Lu))
}

/// Solves `a x = b` with an `L D L^T` (square-root-free Cholesky)
/// decomposition, reading only the lower triangle of `a`.
///
/// `L` is unit lower triangular and `D = diag(d)`; the Cholesky factor is
/// `L sqrt(D)`, so `d_i` is the square of its `i`-th diagonal entry.
/// Returns `None` if `a` is not numerically positive definite: some `d_i`
/// is not positive (or is NaN), or `min d_i / max d_i < N eps`, the
/// criterion `(min L_ii / max L_ii)^2 < N eps` on the Cholesky factor's
/// diagonal. Also `None` if the solution is not finite. Never allocates.
pub fn solve_cholesky<const N: usize>(a: &[[f64; N]; N], b: &[f64; N]) -> Option<[f64; N]> {
    if N == 0 {
        return Some([0.0; N]);
    }
    // In place on a copy of `a`: the strictly lower part of row `i` first
    // holds `w_j = L_ij d_j`, then `L_ij = w_j / d_j`; the rows above `i`
    // are final when row `i` is built. The upper triangle is never read.
    let mut m = *a;
    // Reciprocals `1 / d_i`, so that the rest multiplies.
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
            return None;
        }
        dmin = dmin.min(d);
        dmax = dmax.max(d);
        rd[i] = 1.0 / d;
    }
    // NaN when `d` holds infinities: rejected too.
    let ratio = dmin / dmax;
    if ratio.is_nan() || ratio < cholesky_rcond_limit(N) {
        return None;
    }
    // L y = b, D z = y, L^T x = z, all in `x`.
    let mut x = *b;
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
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Solves `a x = b` by Gaussian elimination with partial pivoting.
///
/// A pivot whose magnitude is at most `N eps max|a_ij|` counts as zero and
/// the matrix as singular (`None`); so does a non-finite solution.
pub fn solve_lu<const N: usize>(a: &[[f64; N]; N], b: &[f64; N]) -> Option<[f64; N]> {
    let mut m = *a;
    let mut x = *b;
    let mut scale = 0.0_f64;
    for row in m.iter() {
        for v in row.iter() {
            if !v.is_finite() {
                return None;
            }
            scale = scale.max(v.abs());
        }
    }
    if N > 0 && (scale.is_nan() || scale <= 0.0) {
        return None;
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
            return None;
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
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residual<const N: usize>(a: &[[f64; N]; N], x: &[f64; N], b: &[f64; N]) -> f64 {
        (0..N)
            .map(|i| ((0..N).map(|j| a[i][j] * x[j]).sum::<f64>() - b[i]).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn cholesky_solves_spd() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let b = [1.0, -2.0, 0.5];
        let (x, m) = solve_linear(&a, &b).unwrap();
        assert_eq!(m, SolveMethod::Cholesky);
        assert!(residual(&a, &x, &b) < 1e-14);
    }

    #[test]
    fn lu_takes_over_for_indefinite() {
        let a = [[0.0, 2.0], [2.0, 1.0]];
        let b = [2.0, 3.0];
        let (x, m) = solve_linear(&a, &b).unwrap();
        assert_eq!(m, SolveMethod::Lu);
        assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn singular_is_rejected() {
        let a = [[1.0, 1.0], [1.0, 1.0]];
        assert!(solve_linear(&a, &[1.0, 2.0]).is_none());
        let z = [[0.0; 3]; 3];
        assert!(solve_linear(&z, &[1.0, 2.0, 3.0]).is_none());
        let nan = [[f64::NAN, 0.0], [0.0, 1.0]];
        assert!(solve_linear(&nan, &[1.0, 2.0]).is_none());
    }

    #[test]
    fn lu_matches_cholesky() {
        let a = [[5.0, 2.0, 1.0], [2.0, 6.0, 2.0], [1.0, 2.0, 7.0]];
        let b = [1.0, 2.0, 3.0];
        let x1 = solve_cholesky(&a, &b).unwrap();
        let x2 = solve_lu(&a, &b).unwrap();
        for i in 0..3 {
            assert!((x1[i] - x2[i]).abs() < 1e-14);
        }
    }
}
