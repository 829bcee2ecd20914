//! The first-order system of a model: accelerations and derivative.
//!
//! Lagrange's equations `A(q) q'' = S(q, q', t)` are integrated as the
//! first-order system `y' = f(t, y)` with `y = (q, q')` and
//! `f = (q', A^-1 S)`: [`accelerations`] evaluates `A` and `S` and solves
//! for `q''` with [`crate::solve`], checking what the model returned;
//! [`derivative`] is `f`. Nothing here allocates.

use crate::error::{Quantity, SimError};
use crate::model::{frozen_coordinates, Model};
use crate::solve::solve_linear;
use crate::state::State;

/// Evaluates `A` and `S` of `model` at `(t, q, qd)` and solves for the
/// accelerations `q''`.
///
/// Errors: [`SimError::NonFinite`] if `q` or `qd` holds a NaN or an
/// infinity, or if `A` or `S` does and the solve fails on it (naming the
/// first offending coordinate; the upper triangle of `A`, which the
/// Cholesky solve does not read, is looked at only if it fails), and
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
    // A branch-free test on the way; the search for the offending entry
    // only when one is not finite.
    if !(all_finite(&y.q) & all_finite(&y.qd)) {
        if let Some(i) = y.q.iter().position(|v| !v.is_finite()) {
            return Err(non_finite(i, Quantity::Position));
        }
        if let Some(i) = y.qd.iter().position(|v| !v.is_finite()) {
            return Err(non_finite(i, Quantity::Rate));
        }
    }
    let mut a = [[0.0; N]; N];
    let mut s = [0.0; N];
    model.mass_matrix_rhs(t, &y.q, &y.qd, &mut a, &mut s);
    // The solver returns only a finite solution, which it cannot make from
    // a non-finite entry that it reads: what was not finite is looked for
    // only when it fails.
    if let Some((x, _)) = solve_linear(&a, &s) {
        return Ok(x);
    }
    if let Some(i) = a.iter().position(|row| row.iter().any(|v| !v.is_finite())) {
        return Err(non_finite(i, Quantity::MassMatrix));
    }
    if let Some(i) = s.iter().position(|v| !v.is_finite()) {
        return Err(non_finite(i, Quantity::RightHandSide));
    }
    Err(SimError::SingularMassMatrix {
        t,
        q: y.q,
        qd: y.qd,
    })
}

/// Whether every value is finite, without branches (the compiler turns it
/// into packed compares).
#[inline]
fn all_finite<const N: usize>(values: &[f64; N]) -> bool {
    let mut ok = true;
    for v in values {
        ok &= v.is_finite();
    }
    ok
}

/// Name of coordinate `index` of `model`, or `"?"` if the model's info does
/// not list it.
pub(crate) fn coordinate_name<const N: usize, M: Model<N> + ?Sized>(
    model: &M,
    index: usize,
) -> &'static str {
    model.info().coordinates.get(index).map_or("?", |c| c.name)
}

/// Derivative `f(t, y) = (q', q'')` of the first-order system.
pub fn derivative<const N: usize, M: Model<N> + ?Sized>(
    model: &M,
    t: f64,
    y: &State<N>,
) -> Result<State<N>, SimError<N>> {
    let qdd = accelerations(model, t, y)?;
    Ok(State { q: y.qd, qd: qdd })
}

/// Sets to zero the rates of the coordinates frozen in the model's current
/// phase.
pub fn zero_frozen_rates<const N: usize, M: Model<N> + ?Sized>(model: &M, y: &mut State<N>) {
    for &i in frozen_coordinates(model) {
        if i < N {
            y.qd[i] = 0.0;
        }
    }
}

/// Checks that `t0` and `t_end` are finite and `t_end >= t0`.
pub fn check_times<const N: usize>(t0: f64, t_end: f64) -> Result<(), SimError<N>> {
    if t0.is_finite() && t_end.is_finite() && t_end >= t0 {
        Ok(())
    } else {
        Err(SimError::EndBeforeStart { t0, t_end })
    }
}
