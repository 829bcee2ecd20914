//! The state of the first-order system: coordinates and their rates.
//!
//! Lagrange's equations `A(q) q'' = S(q, q', t)` are integrated as the
//! first-order system `y' = f(t, y)` with `y = (q, q')`. A [`State`] holds
//! `y` as one buffer of `2 n` values, `q` first, allocated when it is made;
//! the steppers make theirs once and then work in place. This module
//! depends on nothing else in the crate.

/// State of the first-order system: `n` coordinates, then their `n` rates.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct State {
    y: Vec<f64>,
}

impl State {
    /// A state from coordinates and rates (of the same length).
    ///
    /// # Panics
    /// If `q` and `qd` differ in length.
    pub fn new(q: &[f64], qd: &[f64]) -> Self {
        assert_eq!(q.len(), qd.len(), "q and qd differ in length");
        let mut y = Vec::with_capacity(2 * q.len());
        y.extend_from_slice(q);
        y.extend_from_slice(qd);
        Self { y }
    }

    /// The zero state of `n` coordinates.
    pub fn zeros(n: usize) -> Self {
        Self {
            y: vec![0.0; 2 * n],
        }
    }

    /// Number of coordinates.
    #[inline]
    pub fn dim(&self) -> usize {
        self.y.len() / 2
    }

    /// The coordinates `q`.
    #[inline]
    pub fn q(&self) -> &[f64] {
        &self.y[..self.y.len() / 2]
    }

    /// The rates `q'`.
    #[inline]
    pub fn qd(&self) -> &[f64] {
        &self.y[self.y.len() / 2..]
    }

    /// The coordinates, mutably.
    #[inline]
    pub fn q_mut(&mut self) -> &mut [f64] {
        let n = self.y.len() / 2;
        &mut self.y[..n]
    }

    /// The rates, mutably.
    #[inline]
    pub fn qd_mut(&mut self) -> &mut [f64] {
        let n = self.y.len() / 2;
        &mut self.y[n..]
    }

    /// Both halves, the coordinates and the rates.
    #[inline]
    pub fn split(&self) -> (&[f64], &[f64]) {
        self.y.split_at(self.y.len() / 2)
    }

    /// Both halves, mutably.
    #[inline]
    pub fn split_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        let n = self.y.len() / 2;
        self.y.split_at_mut(n)
    }

    /// The flattened state `(q, qd)`.
    #[inline]
    pub fn as_slice(&self) -> &[f64] {
        &self.y
    }

    /// The flattened state, mutably.
    #[inline]
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.y
    }

    /// Becomes a copy of `other` (of the same dimension: no allocation).
    #[inline]
    pub fn copy_from(&mut self, other: &State) {
        self.y.copy_from_slice(&other.y);
    }

    /// `self += a x`.
    #[inline]
    pub fn axpy(&mut self, a: f64, x: &State) {
        for (s, &v) in self.y.iter_mut().zip(&x.y) {
            *s += a * v;
        }
    }

    /// `self = y + a_1 k_1 + ... + a_K k_K`, added left to right (so the
    /// same bits as a copy of `y` followed by one [`State::axpy`] per term),
    /// in one pass.
    #[inline]
    pub fn combine<const K: usize>(&mut self, y: &State, a: [f64; K], k: [&State; K]) {
        let n = self.y.len();
        let out = &mut self.y[..n];
        let y = &y.y[..n];
        let k = k.map(|k| &k.y[..n]);
        for i in 0..n {
            let mut v = y[i];
            for j in 0..K {
                v += a[j] * k[j][i];
            }
            out[i] = v;
        }
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.y.iter().all(|v| v.is_finite())
    }

    /// Component `i` of the flattened state `(q, qd)`, `0 <= i < 2n`.
    #[inline]
    pub fn get(&self, i: usize) -> f64 {
        self.y[i]
    }
}
