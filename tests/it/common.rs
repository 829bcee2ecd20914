//! Helpers shared by the integration tests of the generated models: a
//! seeded generator, tolerance checks and finite differences.
//!
//! Every test binary includes this module and uses a different part of it.
#![allow(dead_code)]

use launcher::core::Model;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt as _, SeedableRng as _};

/// A small seeded generator (xoshiro256++ from `rand`): reproducible.
#[derive(Debug, Clone)]
pub struct Rng(Xoshiro256PlusPlus);

impl Rng {
    /// A generator seeded with `seed` (any value).
    pub fn new(seed: u64) -> Self {
        Rng(Xoshiro256PlusPlus::seed_from_u64(seed))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.random()
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        self.0.random()
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in the range `r`.
    pub fn in_range(&mut self, r: (f64, f64)) -> f64 {
        self.uniform(r.0, r.1)
    }

    /// A random sign.
    pub fn sign(&mut self) -> f64 {
        if self.next_u64() & 1 == 0 {
            1.0
        } else {
            -1.0
        }
    }
}

/// Relative tolerance for quantities that are the same formula evaluated two
/// ways (a few ulp of the magnitude of the terms, with margin).
pub const TIGHT: f64 = 1e-12;

/// Whether `|a - b| <= tol * max(1, |a|, |b|, scale)`.
pub fn close(a: f64, b: f64, tol: f64, scale: f64) -> bool {
    let m = 1f64.max(a.abs()).max(b.abs()).max(scale.abs());
    (a - b).abs() <= tol * m
}

/// Panics with context unless `close(got, want, tol, scale)`.
#[track_caller]
pub fn assert_close(what: &str, got: f64, want: f64, tol: f64, scale: f64) {
    assert!(
        got.is_finite() && want.is_finite() && close(got, want, tol, scale),
        "{what}: got {got:e}, want {want:e} (difference {:e}, tolerance {tol:e} x max(1, |a|, |b|, scale = {scale:e}))",
        (got - want).abs()
    );
}

/// `assert_close` on every entry of two vectors.
#[track_caller]
pub fn assert_vec_close(what: &str, got: &[f64], want: &[f64], tol: f64, scale: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_close(&format!("{what}[{i}]"), *g, *w, tol, scale);
    }
}

/// `assert_close` on every entry of two square matrices.
#[track_caller]
pub fn assert_mat_close<const N: usize>(
    what: &str,
    got: &[[f64; N]; N],
    want: &[[f64; N]; N],
    tol: f64,
    scale: f64,
) {
    for i in 0..N {
        for j in 0..N {
            assert_close(
                &format!("{what}[{i}][{j}]"),
                got[i][j],
                want[i][j],
                tol,
                scale,
            );
        }
    }
}

/// Central difference of `f` at `x` in direction `k` with one Richardson
/// step: `(4 D(h/2) - D(h)) / 3`, truncation error `O(h^4)`.
pub fn richardson<const N: usize, const M: usize>(
    f: &impl Fn(&[f64; N]) -> [f64; M],
    x: &[f64; N],
    k: usize,
    h: f64,
) -> [f64; M] {
    let d = |h: f64| {
        let mut xp = *x;
        let mut xm = *x;
        xp[k] += h;
        xm[k] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        let mut out = [0.0; M];
        for i in 0..M {
            out[i] = (fp[i] - fm[i]) / (2.0 * h);
        }
        out
    };
    let (d1, d2) = (d(h), d(h / 2.0));
    let mut out = [0.0; M];
    for i in 0..M {
        out[i] = (4.0 * d2[i] - d1[i]) / 3.0;
    }
    out
}

/// Jacobian `j[i][k] = df_i/dx_k` by [`richardson`] differences, the step of
/// each coordinate `h * max(1, |x_k|)`.
pub fn fd_jacobian<const N: usize>(
    f: &impl Fn(&[f64; N]) -> [f64; N],
    x: &[f64; N],
    h: f64,
) -> [[f64; N]; N] {
    let mut j = [[0.0; N]; N];
    for k in 0..N {
        let col = richardson(f, x, k, h * x[k].abs().max(1.0));
        for i in 0..N {
            j[i][k] = col[i];
        }
    }
    j
}

/// A random state inside the coordinate and rate ranges of the model's INFO.
pub fn random_state<const N: usize, M: Model<N>>(model: &M, rng: &mut Rng) -> ([f64; N], [f64; N]) {
    let info = model.info();
    assert_eq!(info.coordinates.len(), N);
    let mut q = [0.0; N];
    let mut qd = [0.0; N];
    for (i, c) in info.coordinates.iter().enumerate() {
        q[i] = rng.in_range(c.range);
        qd[i] = rng.in_range(c.rate_range);
    }
    (q, qd)
}

/// Every generated function of `model` at one state, in plain arrays.
#[derive(Debug, Clone)]
pub struct Evaluated<const N: usize> {
    pub a: [[f64; N]; N],
    pub s: [f64; N],
    pub grad: [f64; N],
    pub hess: [[f64; N]; N],
    pub jq: [[f64; N]; N],
    pub jqd: [[f64; N]; N],
    pub t: f64,
    pub v: f64,
    pub r: f64,
    pub q_forces: [f64; N],
}

/// Evaluates every generated function of `model`; also checks that the
/// combined `mass_matrix_rhs` agrees with `mass_matrix` and `rhs`.
pub fn evaluate<const N: usize, M: Model<N>>(
    model: &M,
    t: f64,
    q: &[f64; N],
    qd: &[f64; N],
) -> Evaluated<N> {
    let mut a = [[f64::NAN; N]; N];
    let mut s = [f64::NAN; N];
    model.mass_matrix(t, q, &mut a);
    model.rhs(t, q, qd, &mut s);
    let mut a2 = [[f64::NAN; N]; N];
    let mut s2 = [f64::NAN; N];
    model.mass_matrix_rhs(t, q, qd, &mut a2, &mut s2);
    let scale = s.iter().fold(0f64, |m, x| m.max(x.abs()));
    assert_mat_close("mass_matrix_rhs (A) vs mass_matrix", &a2, &a, TIGHT, 0.0);
    assert_vec_close("mass_matrix_rhs (S) vs rhs", &s2, &s, TIGHT, scale);
    let mut grad = [f64::NAN; N];
    model.potential_gradient(t, q, &mut grad);
    let mut hess = [[f64::NAN; N]; N];
    model.potential_hessian(t, q, &mut hess);
    let mut jq = [[f64::NAN; N]; N];
    model.rhs_jacobian_q(t, q, qd, &mut jq);
    let mut jqd = [[f64::NAN; N]; N];
    model.rhs_jacobian_qd(t, q, qd, &mut jqd);
    let mut q_forces = [f64::NAN; N];
    model.generalized_forces(t, q, qd, &mut q_forces);
    Evaluated {
        a,
        s,
        grad,
        hess,
        jq,
        jqd,
        t: model.kinetic_energy(t, q, qd),
        v: model.potential_energy(t, q),
        r: model.dissipation(t, q, qd),
        q_forces,
    }
}

/// Largest absolute entry.
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0f64, |m, x| m.max(x.abs()))
}
