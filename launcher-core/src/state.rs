//! The state of the first-order system: coordinates and their rates.
//!
//! Lagrange's equations `A(q) q'' = S(q, q', t)` are integrated as the
//! first-order system `y' = f(t, y)` with `y = (q, q')`. A [`State`] is two
//! `[f64; N]` arrays, so it lives on the stack. This module depends on
//! nothing else in the crate.

/// State of the first-order system: coordinates and their rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<const N: usize> {
    /// Generalized coordinates `q`.
    pub q: [f64; N],
    /// Rates `q'`.
    pub qd: [f64; N],
}

impl<const N: usize> Default for State<N> {
    fn default() -> Self {
        Self::zeros()
    }
}

impl<const N: usize> State<N> {
    /// A state from coordinates and rates.
    pub const fn new(q: [f64; N], qd: [f64; N]) -> Self {
        Self { q, qd }
    }

    /// The zero state.
    pub const fn zeros() -> Self {
        Self {
            q: [0.0; N],
            qd: [0.0; N],
        }
    }

    /// `self += a x`.
    pub fn axpy(&mut self, a: f64, x: &State<N>) {
        for i in 0..N {
            self.q[i] += a * x.q[i];
            self.qd[i] += a * x.qd[i];
        }
    }

    /// `self + a x`.
    pub fn plus(&self, a: f64, x: &State<N>) -> State<N> {
        let mut out = *self;
        out.axpy(a, x);
        out
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qd.iter()).all(|v| v.is_finite())
    }

    /// Component `i` of the flattened state `(q, qd)`, `0 <= i < 2N`.
    pub fn get(&self, i: usize) -> f64 {
        if i < N {
            self.q[i]
        } else {
            self.qd[i - N]
        }
    }
}
