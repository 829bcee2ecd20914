//! Linearization about a state at rest and natural frequencies.
//!
//! About `(q, q' = 0)` the equations of motion linearize to
//! `A dq'' + C dq' + K dq = 0` with `A = A(q)`, `K = -dS/dq` and
//! `C = -dS/dq'`, both taken from the model's Jacobians at `q' = 0`.
//! The undamped natural frequencies solve the generalized symmetric
//! eigenproblem `K x = w^2 A x` over the coordinates that are free in the
//! model's current phase: with the Cholesky factor `A = L L^T` it becomes
//! the ordinary symmetric problem `(L^-1 K L^-T) y = w^2 y`, `x = L^-T y`,
//! solved with nalgebra's `SymmetricEigen`.
//!
//! `K` is symmetrised (`(K + K^T)/2`) first: it is symmetric for
//! conservative forces at rest, and a non-symmetric part (follower forces)
//! has no place in this real symmetric analysis.
//!
//! This is analysis, not integration: it allocates (dynamic matrices of the
//! size of the free coordinates).

use nalgebra::{linalg::Cholesky, DMatrix, SymmetricEigen};

use crate::model::Model;

/// The matrices of the linearized equations at a state at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// Time of the linearization.
    pub t: f64,
    /// Coordinates of the linearization (rates zero).
    pub q: Vec<f64>,
    /// Mass matrix `A(q)`.
    pub mass: DMatrix<f64>,
    /// Stiffness matrix `K = -dS/dq` at `q' = 0`.
    pub stiffness: DMatrix<f64>,
    /// Damping matrix `C = -dS/dq'` at `q' = 0`.
    pub damping: DMatrix<f64>,
    /// Coordinates frozen in the phase of the linearization, excluded from
    /// the modal analysis.
    pub frozen: Vec<usize>,
}

/// Undamped modes of a [`Linearization`], sorted by increasing `w^2`.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// Eigenvalues `w^2` in (rad/s)^2; negative ones mean an unstable
    /// (diverging) shape.
    pub eigenvalues: Vec<f64>,
    /// Natural frequencies `sqrt(w^2) / (2 pi)` in Hz; for a negative `w^2`
    /// the value is `-sqrt(-w^2) / (2 pi)`, negative to flag the divergence.
    pub frequencies_hz: Vec<f64>,
    /// Mode shapes in all `n` coordinates (zero in the frozen ones),
    /// normalized to unit modal mass `x^T A x = 1`.
    pub shapes: Vec<Vec<f64>>,
}

/// Why the modal analysis failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearizeError {
    /// The mass matrix restricted to the free coordinates is not positive
    /// definite.
    #[error("mass matrix (free coordinates) is not positive definite")]
    MassNotPositiveDefinite,
    /// A NaN or infinity in the mass or stiffness matrix.
    #[error("non-finite entry in the mass or stiffness matrix")]
    NonFinite,
}

/// Mass, stiffness and damping matrices of `model` at `(t, q, q' = 0)` in
/// the model's current phase.
pub fn linearize(model: &mut Model, t: f64, q: &[f64]) -> Linearization {
    let n = model.dim();
    let zero = vec![0.0; n];
    let mut buf = vec![0.0; n * n];
    let matrix = |buf: &[f64], sign: f64| DMatrix::from_fn(n, n, |r, c| sign * buf[r * n + c]);
    model.mass_matrix(t, q, &mut buf);
    let mass = matrix(&buf, 1.0);
    model.rhs_jacobian_q(t, q, &zero, &mut buf);
    let stiffness = matrix(&buf, -1.0);
    model.rhs_jacobian_qd(t, q, &zero, &mut buf);
    let damping = matrix(&buf, -1.0);
    Linearization {
        t,
        q: q.to_vec(),
        mass,
        stiffness,
        damping,
        frozen: model.frozen().iter().copied().filter(|&i| i < n).collect(),
    }
}

impl Linearization {
    /// Number of coordinates.
    pub fn dim(&self) -> usize {
        self.q.len()
    }

    /// Indices of the free coordinates, increasing.
    pub fn free(&self) -> Vec<usize> {
        (0..self.dim())
            .filter(|i| !self.frozen.contains(i))
            .collect()
    }

    /// Solves `K x = w^2 A x` over the free coordinates.
    pub fn modes(&self) -> Result<Modes, LinearizeError> {
        let free = self.free();
        let m = free.len();
        let a = DMatrix::from_fn(m, m, |r, c| self.mass[(free[r], free[c])]);
        let k = DMatrix::from_fn(m, m, |r, c| {
            0.5 * (self.stiffness[(free[r], free[c])] + self.stiffness[(free[c], free[r])])
        });
        if a.iter().chain(k.iter()).any(|v| !v.is_finite()) {
            return Err(LinearizeError::NonFinite);
        }
        let l = Cholesky::new(a)
            .ok_or(LinearizeError::MassNotPositiveDefinite)?
            .unpack();
        // X = L^-1 K, then C = L^-1 X^T = L^-1 K L^-T (K symmetric).
        let x = l
            .solve_lower_triangular(&k)
            .ok_or(LinearizeError::MassNotPositiveDefinite)?;
        let c = l
            .solve_lower_triangular(&x.transpose())
            .ok_or(LinearizeError::MassNotPositiveDefinite)?;
        let c = (&c + c.transpose()) * 0.5;
        let eig = SymmetricEigen::new(c);
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        let lt = l.transpose();
        let mut eigenvalues = Vec::with_capacity(m);
        let mut frequencies_hz = Vec::with_capacity(m);
        let mut shapes = Vec::with_capacity(m);
        for &i in &order {
            let w2 = eig.eigenvalues[i];
            eigenvalues.push(w2);
            let f = w2.abs().sqrt() / (2.0 * std::f64::consts::PI);
            frequencies_hz.push(if w2 < 0.0 { -f } else { f });
            let y = eig.eigenvectors.column(i).into_owned();
            let xs = lt
                .solve_upper_triangular(&y)
                .ok_or(LinearizeError::MassNotPositiveDefinite)?;
            let mut shape = vec![0.0; self.dim()];
            for (r, &coord) in free.iter().enumerate() {
                shape[coord] = xs[r];
            }
            shapes.push(shape);
        }
        Ok(Modes {
            eigenvalues,
            frequencies_hz,
            shapes,
        })
    }
}

/// Natural frequencies in Hz, sorted increasing, of `model` linearized at
/// `(t, q, q' = 0)`, over the coordinates free in the current phase.
pub fn natural_frequencies(
    model: &mut Model,
    t: f64,
    q: &[f64],
) -> Result<Vec<f64>, LinearizeError> {
    Ok(linearize(model, t, q).modes()?.frequencies_hz)
}
