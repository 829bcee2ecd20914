//! Solving `A q'' = S` for the accelerations.
//!
//! The mass matrix of a mechanical system is symmetric positive definite, so
//! the first choice is nalgebra's fixed-size Cholesky decomposition
//! ([`nalgebra::linalg::Cholesky`] on an [`SMatrix`]), which lives on the stack.
//! When Cholesky fails (the matrix is not positive definite, or so badly
//! conditioned that the factor's diagonal spans more than `1/(N eps)` in
//! squared ratio) the solver falls back to an LU decomposition with partial
//! pivoting.
//!
//! The LU is written out here rather than taken from nalgebra: nalgebra's
//! `LU` needs the bound `Const<N>: DimMin<Const<N>>`, which holds for every
//! concrete `N` but cannot be proved for a generic `const N`, so it would
//! leak into the signature of every generic function of the runtime. The
//! hand-written one works on `[[f64; N]; N]` in place and is just as
//! allocation-free.
//!
//! Nothing here allocates: both decompositions work on values of fixed size.

use nalgebra::{linalg::Cholesky, SMatrix, SVector};

use crate::model::Model;
use crate::ode::{Quantity, SimError, State};

/// Which decomposition solved the system.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveMethod {
    /// Cholesky `A = L L^T` (the matrix was positive definite).
    Cholesky,
    /// LU with partial pivoting (Cholesky failed).
    Lu,
}

/// Smallest acceptable ratio `(min L_ii / max L_ii)^2` of a Cholesky factor,
/// an estimate of the reciprocal condition number; below it the matrix is
/// treated as numerically singular for Cholesky and LU is tried.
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

/// Solves `a x = b` with nalgebra's fixed-size Cholesky decomposition.
///
/// Returns `None` if `a` is not (numerically) positive definite or the
/// solution is not finite.
pub fn solve_cholesky<const N: usize>(a: &[[f64; N]; N], b: &[f64; N]) -> Option<[f64; N]> {
    if N == 0 {
        return Some([0.0; N]);
    }
    let m = SMatrix::<f64, N, N>::from_fn(|i, j| a[i][j]);
    let chol = Cholesky::new(m)?;
    let l = chol.l_dirty();
    let mut dmin = f64::INFINITY;
    let mut dmax = 0.0_f64;
    for i in 0..N {
        let d = l[(i, i)].abs();
        dmin = dmin.min(d);
        dmax = dmax.max(d);
    }
    if dmax.is_nan() || dmax <= 0.0 || (dmin / dmax).powi(2) < cholesky_rcond_limit(N) {
        return None;
    }
    let mut x = SVector::<f64, N>::from_fn(|i, _| b[i]);
    chol.solve_mut(&mut x);
    let out: [f64; N] = std::array::from_fn(|i| x[i]);
    out.iter().all(|v| v.is_finite()).then_some(out)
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

/// Evaluates `A` and `S` of `model` at `(t, q, qd)` and solves for the
/// accelerations `q''`.
///
/// Errors: [`SimError::NonFinite`] if `q`, `qd`, `A` or `S` holds a NaN or
/// an infinity (naming the first offending coordinate), and
/// [`SimError::SingularMassMatrix`] if both decompositions fail or the
/// accelerations come out non-finite. Never allocates.
pub fn accelerations<const N: usize, M: Model<N> + ?Sized>(
    model: &M,
    t: f64,
    y: &State<N>,
) -> Result<[f64; N], SimError<N>> {
    let non_finite = |index: usize, quantity: Quantity| SimError::NonFinite {
        t,
        index,
        name: coordinate_name(model, index),
        quantity,
        q: y.q,
        qd: y.qd,
    };
    if let Some(i) = y.q.iter().position(|v| !v.is_finite()) {
        return Err(non_finite(i, Quantity::Position));
    }
    if let Some(i) = y.qd.iter().position(|v| !v.is_finite()) {
        return Err(non_finite(i, Quantity::Rate));
    }
    let mut a = [[0.0; N]; N];
    let mut s = [0.0; N];
    model.mass_matrix_rhs(t, &y.q, &y.qd, &mut a, &mut s);
    if let Some(i) = a.iter().position(|row| row.iter().any(|v| !v.is_finite())) {
        return Err(non_finite(i, Quantity::MassMatrix));
    }
    if let Some(i) = s.iter().position(|v| !v.is_finite()) {
        return Err(non_finite(i, Quantity::RightHandSide));
    }
    match solve_linear(&a, &s) {
        Some((x, _)) => Ok(x),
        None => Err(SimError::SingularMassMatrix {
            t,
            q: y.q,
            qd: y.qd,
        }),
    }
}

/// Name of coordinate `index` of `model`, or `"?"` if the model's info does
/// not list it.
pub(crate) fn coordinate_name<const N: usize, M: Model<N> + ?Sized>(
    model: &M,
    index: usize,
) -> &'static str {
    model.info().coordinates.get(index).map_or("?", |c| c.name)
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
