//! Damped modes of a linearization: natural frequencies, damping ratios
//! and mode shapes from the quadratic eigenvalue problem.
//!
//! About a state at rest the equations of motion linearize to
//! `A x'' + C x' + K x = 0` ([`crate::linearize()`]). A solution
//! `x(t) = Re(x e^(s t))` needs `(s^2 A + s C + K) x = 0` over the
//! coordinates free in the phase: `2 m` eigenvalues `s` for `m` free
//! coordinates, found here as the eigenvalues of the first-order companion
//! matrix
//!
//! ```text
//! B = [      0           I     ]     (s / g) [x; s x / g] = B [x; s x / g]
//!     [ -A^-1 K / g^2  -A^-1 C / g ]
//! ```
//!
//! with the time scale `g = sqrt(|K| / |A|)` (Frobenius norms) so that both
//! blocks are of order one, by nalgebra's real Schur decomposition. Each
//! eigenvalue's shape is the null vector of `Q(s) = s^2 A + s C + K` (the
//! right singular vector of its smallest singular value), and each pair
//! `(s, x)` is then refined by Newton's method on `Q(s) x = 0` with the
//! normalisation `w^H x = 1` (the bordered system
//! `[Q(s), Q'(s) x; w^H, 0] [dx; ds] = -[Q(s) x; w^H x - 1]`), which
//! converges quadratically from the Schur estimate. [`DampedMode::residual`]
//! reports `|Q(s) x| / ((|s|^2 |A| + |s| |C| + |K|) |x|)`.
//!
//! # What the numbers mean
//!
//! * An **oscillatory** mode is a complex pair `s = -zeta w_n +- i w_d`:
//!   natural frequency `w_n = |s|`, damping ratio `zeta = -Re(s) / |s|`,
//!   damped frequency `w_d = Im(s)` (the frequency a decaying oscillation
//!   shows in a signal). A negative damping ratio is a growing oscillation.
//! * A **non-oscillatory** eigenvalue is real: `s < 0` decays without
//!   oscillating (an overdamped motion), `s > 0` diverges (the rest state is
//!   statically unstable).
//! * A **rigid-body** mode is a shape without stiffness, `K x = 0`: it has
//!   frequency 0 and is reported as such, never as a rounding residue such
//!   as `-9.8e-9 Hz`. The coordinate space without stiffness is found from the
//!   undamped problem `K x = w^2 A x` ([`Linearization::modes`]): an
//!   eigenvalue `w^2` is zero when `|w^2| <= RIGID_BODY_TOL * max |w^2|` or
//!   `|w^2| <= RIGID_BODY_FLOOR`. Each rigid-body mode takes one zero
//!   eigenvalue of the companion matrix and, if it is undamped, also its
//!   partner in the Jordan block (`s^2 = 0`); a damped one leaves a real
//!   eigenvalue `-c/m` that is reported as non-oscillatory.
//!
//! Shapes are normalised to unit modal mass, `x^H A x = 1` (components whose
//! mass-weighted size `sqrt(A_ii) |x_i|` is below `1e-13` are rounding noise
//! and set to zero), and turned in the complex plane so that the component
//! of the dominant coordinate is real and positive; the other components'
//! phases say whether they move with it (0 deg), against it (180 deg) or out
//! of step (non-proportional damping).
//!
//! The **dominant coordinate** of a mode is the one with the largest share of
//! the mode's kinetic energy, counted per coordinate as the energy it would
//! have moving alone: `e_i = A_ii |x_i|^2 / sum_j A_jj |x_j|^2`. The shares
//! are never negative and add up to one; the mass-coupling terms
//! `A_ij x_i x_j` are left out because splitting them between coordinates
//! misleads: in the pendulum mode of a cart with a hanging pole the cart's
//! momentum balances the pole's, `(A x)_cart = 0`, and a split
//! `Re(conj(x_i) (A x)_i)` would give the moving cart no energy at all. The
//! shares of the strain energy, `K_ii |x_i|^2 / sum_j K_jj |x_j|^2` with
//! the stiffness matrix's diagonal, are reported beside them (not for
//! rigid-body modes, which store none).
//!
//! This is analysis, not integration: it allocates.

pub use nalgebra::Complex;
use nalgebra::{linalg::Cholesky, DMatrix, DVector, Schur, SVD};

use crate::linearize::{Linearization, LinearizeError, Modes};

/// Relative threshold on the undamped eigenvalues `w^2` below which a
/// shape counts as stiffness-free (a rigid-body mode): `1e-9` of the
/// largest `|w^2|`, i.e. a frequency below `3e-5` of the highest.
pub const RIGID_BODY_TOL: f64 = 1e-9;

/// Absolute threshold on `|w^2|` in `(rad/s)^2` for rigid-body modes:
/// `1e-12`, a period of more than 70 days.
pub const RIGID_BODY_FLOOR: f64 = 1e-12;

/// Mass-weighted size `sqrt(A_ii) |x_i|` below which a component of a
/// unit-modal-mass shape is set to zero as rounding noise.
const NOISE: f64 = 1e-13;

/// What kind of motion a mode is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeKind {
    /// No stiffness (`K x = 0`): frequency 0.
    RigidBody,
    /// A complex pair of eigenvalues: a damped (or, with `Re s > 0`,
    /// growing) oscillation.
    Oscillatory,
    /// A real negative eigenvalue: decay without oscillation.
    Overdamped,
    /// A real positive eigenvalue: the rest state is statically unstable.
    Divergent,
}

impl ModeKind {
    /// Words for tables: `rigid-body mode`, `oscillatory`, ...
    pub fn describe(self) -> &'static str {
        match self {
            ModeKind::RigidBody => "rigid-body mode",
            ModeKind::Oscillatory => "oscillatory",
            ModeKind::Overdamped => "non-oscillatory (decays)",
            ModeKind::Divergent => "non-oscillatory (diverges)",
        }
    }
}

/// One mode of the damped linearization.
#[derive(Debug, Clone, PartialEq)]
pub struct DampedMode {
    /// Kind of motion.
    pub kind: ModeKind,
    /// Eigenvalue `s` in 1/s; the one with `Im s > 0` of an oscillatory
    /// pair, exactly 0 for a rigid-body mode.
    pub eigenvalue: Complex<f64>,
    /// Shape over all `n` coordinates (zero in frozen ones), unit modal
    /// mass, the dominant coordinate's component real and positive.
    pub shape: Vec<Complex<f64>>,
    /// Shares of the modal kinetic energy per coordinate,
    /// `A_ii |x_i|^2 / sum_j A_jj |x_j|^2` (sum 1; zero in frozen ones).
    pub kinetic_share: Vec<f64>,
    /// Shares of the modal strain energy per coordinate,
    /// `K_ii |x_i|^2 / sum_j K_jj |x_j|^2` (sum 1); `None` for a rigid-body
    /// mode, or when that sum is not positive.
    pub strain_share: Option<Vec<f64>>,
    /// Index of the coordinate with the largest kinetic-energy share (the
    /// first of equal ones).
    pub dominant: usize,
    /// Relative residual of `(s^2 A + s C + K) x = 0`.
    pub residual: f64,
}

impl DampedMode {
    /// Natural frequency `|s| / (2 pi)` in Hz of an oscillatory mode, 0 for a
    /// rigid-body mode, `None` for a non-oscillatory one.
    pub fn natural_frequency_hz(&self) -> Option<f64> {
        match self.kind {
            ModeKind::RigidBody => Some(0.0),
            ModeKind::Oscillatory => Some(self.eigenvalue.norm() / std::f64::consts::TAU),
            ModeKind::Overdamped | ModeKind::Divergent => None,
        }
    }

    /// Damped frequency `Im(s) / (2 pi)` in Hz of an oscillatory mode.
    pub fn damped_frequency_hz(&self) -> Option<f64> {
        (self.kind == ModeKind::Oscillatory).then(|| self.eigenvalue.im / std::f64::consts::TAU)
    }

    /// Damping ratio `-Re(s) / |s|` of an oscillatory mode (negative for a
    /// growing oscillation).
    pub fn damping_ratio(&self) -> Option<f64> {
        (self.kind == ModeKind::Oscillatory).then(|| -self.eigenvalue.re / self.eigenvalue.norm())
    }

    /// Decay rate `-Re(s)` in 1/s: positive for a decaying motion, negative
    /// for a growing one, 0 for a rigid-body mode.
    pub fn decay_rate(&self) -> f64 {
        -self.eigenvalue.re
    }
}

/// All modes of a linearization, with the undamped problem beside them.
#[derive(Debug, Clone, PartialEq)]
pub struct DampedModes {
    /// Rigid-body modes first, then the others by increasing `|s|`.
    pub modes: Vec<DampedMode>,
    /// The undamped problem `K x = w^2 A x` ([`Linearization::modes`]).
    pub undamped: Modes,
    /// How many of `undamped`'s eigenvalues count as zero (rigid-body).
    pub undamped_rigid: usize,
    /// Indices of the free coordinates.
    pub free: Vec<usize>,
}

/// Why the damped modal analysis failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModesError {
    /// The matrices could not be analysed (mass matrix, non-finite entry).
    #[error(transparent)]
    Linearize(#[from] LinearizeError),
    /// The non-finite entry in the damping matrix.
    #[error("non-finite entry in the damping matrix")]
    NonFiniteDamping,
    /// The Schur iteration on the companion matrix did not converge.
    #[error("the eigenvalue iteration on the companion matrix did not converge")]
    NoConvergence,
}

/// Whether an undamped eigenvalue `w2` is zero next to the largest
/// magnitude `w2_max` (see [`RIGID_BODY_TOL`], [`RIGID_BODY_FLOOR`]).
pub fn is_rigid_body(w2: f64, w2_max: f64) -> bool {
    w2.abs() <= RIGID_BODY_TOL * w2_max.abs() || w2.abs() <= RIGID_BODY_FLOOR
}

/// The undamped natural frequency of `w2` in Hz: 0 for a rigid-body
/// eigenvalue (see [`is_rigid_body`]), `sqrt(w2) / (2 pi)` for a positive
/// one, `None` for a negative one (a statically unstable shape).
pub fn undamped_frequency_hz(w2: f64, w2_max: f64) -> Option<f64> {
    if is_rigid_body(w2, w2_max) {
        Some(0.0)
    } else if w2 > 0.0 {
        Some(w2.sqrt() / std::f64::consts::TAU)
    } else {
        None
    }
}

type CMat = DMatrix<Complex<f64>>;
type CVec = DVector<Complex<f64>>;

fn c(re: f64) -> Complex<f64> {
    Complex::new(re, 0.0)
}

/// `s^2 A + s C + K` in complex arithmetic.
fn q_matrix(a: &DMatrix<f64>, cm: &DMatrix<f64>, k: &DMatrix<f64>, s: Complex<f64>) -> CMat {
    let s2 = s * s;
    CMat::from_fn(a.nrows(), a.ncols(), |r, col| {
        s2 * a[(r, col)] + s * cm[(r, col)] + c(k[(r, col)])
    })
}

fn real_to_complex(m: &DMatrix<f64>) -> CMat {
    m.map(c)
}

fn fro(m: &DMatrix<f64>) -> f64 {
    m.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn cnorm(v: &CVec) -> f64 {
    v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt()
}

/// Relative residual of `Q(s) x = 0`.
fn residual(
    a: &DMatrix<f64>,
    cm: &DMatrix<f64>,
    k: &DMatrix<f64>,
    s: Complex<f64>,
    x: &CVec,
) -> f64 {
    let r = q_matrix(a, cm, k, s) * x;
    let n = s.norm();
    let scale = (n * n * fro(a) + n * fro(cm) + fro(k)) * cnorm(x);
    if scale > 0.0 {
        cnorm(&r) / scale
    } else {
        cnorm(&r)
    }
}

/// Null vector of `Q(s)`: the right singular vector of the smallest
/// singular value.
fn null_vector(q: CMat) -> CVec {
    let n = q.ncols();
    let svd = SVD::new(q, false, true);
    let v_t = svd.v_t.expect("V requested");
    // Sorted decreasing: the last row of V^H, conjugated.
    (0..n)
        .map(|j| v_t[(n - 1, j)].conj())
        .collect::<Vec<_>>()
        .into()
}

/// Newton's method on `Q(s) x = 0`, `w^H x = 1` from `(s, x)`; returns the
/// refined pair, or the start if Newton does not improve the residual or
/// wanders off (more than `1e-4 |s|`) to another eigenvalue.
fn refine(
    a: &DMatrix<f64>,
    cm: &DMatrix<f64>,
    k: &DMatrix<f64>,
    s0: Complex<f64>,
    x0: CVec,
) -> (Complex<f64>, CVec) {
    let m = x0.len();
    let w = x0.clone() / c(cnorm(&x0).powi(2));
    let (mut s, mut x) = (s0, x0.clone() / w.dotc(&x0));
    let mut best = (residual(a, cm, k, s, &x), s, x.clone());
    for _ in 0..8 {
        let q = q_matrix(a, cm, k, s);
        let dq = CMat::from_fn(m, m, |r, col| s * (2.0 * a[(r, col)]) + c(cm[(r, col)]));
        let qx = &q * &x;
        let dqx = &dq * &x;
        let mut big = CMat::zeros(m + 1, m + 1);
        big.view_mut((0, 0), (m, m)).copy_from(&q);
        for r in 0..m {
            big[(r, m)] = dqx[r];
            big[(m, r)] = w[r].conj();
        }
        let mut rhs = CVec::zeros(m + 1);
        for r in 0..m {
            rhs[r] = -qx[r];
        }
        rhs[m] = c(1.0) - w.dotc(&x);
        let Some(d) = big.lu().solve(&rhs) else {
            break;
        };
        let s_new = s + d[m];
        let x_new = &x + d.rows(0, m);
        if !(s_new.re.is_finite() && s_new.im.is_finite()) || (s_new - s0).norm() > 1e-4 * s0.norm()
        {
            break;
        }
        s = s_new;
        x = x_new;
        let r = residual(a, cm, k, s, &x);
        if r < best.0 {
            best = (r, s, x.clone());
        } else {
            break;
        }
    }
    (best.1, best.2)
}

impl Linearization {
    /// The damped modes of `A x'' + C x' + K x = 0` over the free
    /// coordinates (see the [module docs](crate::modes)).
    pub fn damped_modes(&self) -> Result<DampedModes, ModesError> {
        damped_modes(self)
    }
}

/// The damped modes of `lin` (see the [module docs](crate::modes)).
pub fn damped_modes(lin: &Linearization) -> Result<DampedModes, ModesError> {
    let undamped = lin.modes()?;
    let free = lin.free();
    let m = free.len();
    let a = DMatrix::from_fn(m, m, |r, col| lin.mass[(free[r], free[col])]);
    let k = DMatrix::from_fn(m, m, |r, col| lin.stiffness[(free[r], free[col])]);
    let cm = DMatrix::from_fn(m, m, |r, col| lin.damping[(free[r], free[col])]);
    let shapes: Vec<&[f64]> = undamped.shapes.iter().map(|x| &x[..]).collect();
    let (modes, undamped_rigid) = modes_of(
        lin.dim(),
        &free,
        [&a, &cm, &k],
        &undamped.eigenvalues,
        &shapes,
    )?;
    Ok(DampedModes {
        modes,
        undamped,
        undamped_rigid,
        free,
    })
}

/// The damped modes of `A x'' + C x' + K x = 0` with `[a, cm, k]` over the
/// `free` coordinates of `n`, given the undamped problem's eigenvalues and
/// shapes (over all `n`): the modes and how many undamped eigenvalues count
/// as rigid-body. Not generic over the size, so compiled once.
fn modes_of(
    n: usize,
    free: &[usize],
    [a, cm, k]: [&DMatrix<f64>; 3],
    undamped_eigenvalues: &[f64],
    undamped_shapes: &[&[f64]],
) -> Result<(Vec<DampedMode>, usize), ModesError> {
    let m = free.len();
    if cm.iter().any(|v| !v.is_finite()) {
        return Err(ModesError::NonFiniteDamping);
    }
    let w2_max = undamped_eigenvalues
        .iter()
        .fold(0f64, |x, w| x.max(w.abs()));
    // Zero eigenvalues follow the negative (unstable) ones in the sorted
    // list; take them wherever they are.
    let rigid_idx: Vec<usize> = (0..undamped_eigenvalues.len())
        .filter(|&i| is_rigid_body(undamped_eigenvalues[i], w2_max))
        .collect();

    let mut modes = Vec::new();
    let share = |x: &CVec, mat: &DMatrix<f64>| -> Option<Vec<f64>> {
        let parts: Vec<f64> = (0..m).map(|r| mat[(r, r)] * x[r].norm_sqr()).collect();
        let total: f64 = parts.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        let mut out = vec![0.0; n];
        for (r, &coord) in free.iter().enumerate() {
            out[coord] = parts[r] / total;
        }
        Some(out)
    };
    let finish = |kind: ModeKind, s: Complex<f64>, x: CVec, res: f64| -> DampedMode {
        // Unit modal mass, then the dominant coordinate's component real
        // and positive.
        let ax = real_to_complex(a) * &x;
        let mass = x.dotc(&ax).re;
        let mut x = if mass > 0.0 { x / c(mass.sqrt()) } else { x };
        // Components below rounding of a unit-modal-mass shape are noise
        // (the decoupled roll of a symmetric launcher gets 1e-139 m of
        // heave): exactly zero instead.
        for (r, z) in x.iter_mut().enumerate() {
            if z.norm() * a[(r, r)].abs().sqrt() <= NOISE {
                *z = c(0.0);
            }
        }
        let kinetic = share(&x, a).unwrap_or_else(|| vec![0.0; n]);
        // The first of equal largest shares.
        let dominant = free
            .iter()
            .copied()
            .fold(free.first().copied().unwrap_or(0), |d, i| {
                if kinetic[i] > kinetic[d] {
                    i
                } else {
                    d
                }
            });
        if let Some(r) = free.iter().position(|&i| i == dominant) {
            let z = x[r];
            if z.norm() > 0.0 {
                let turn = z.conj() / c(z.norm());
                x *= turn;
                x[r] = c(x[r].norm());
            }
        }
        let strain = if kind == ModeKind::RigidBody {
            None
        } else {
            share(&x, k)
        };
        let mut shape = vec![c(0.0); n];
        for (r, &coord) in free.iter().enumerate() {
            shape[coord] = x[r];
        }
        DampedMode {
            kind,
            eigenvalue: s,
            shape,
            kinetic_share: kinetic,
            strain_share: strain,
            dominant,
            residual: res,
        }
    };

    // Rigid-body modes: the A-orthonormal null vectors of K from the
    // undamped problem.
    for &i in &rigid_idx {
        let x: CVec = free
            .iter()
            .map(|&coord| c(undamped_shapes[i][coord]))
            .collect::<Vec<_>>()
            .into();
        let r = residual(a, cm, k, c(0.0), &x);
        modes.push(finish(ModeKind::RigidBody, c(0.0), x, r));
    }
    if m == 0 {
        return Ok((modes, rigid_idx.len()));
    }

    // The companion matrix on the time scale g.
    let (na, nk, nc) = (fro(a), fro(k), fro(cm));
    let g = if nk > 0.0 {
        (nk / na).sqrt()
    } else if nc > 0.0 {
        nc / na
    } else {
        1.0
    };
    let chol = Cholesky::new(a.clone()).ok_or(LinearizeError::MassNotPositiveDefinite)?;
    let ak = chol.solve(k) / (g * g);
    let ac = chol.solve(cm) / g;
    let mut b = DMatrix::zeros(2 * m, 2 * m);
    for r in 0..m {
        b[(r, m + r)] = 1.0;
        for col in 0..m {
            b[(m + r, col)] = -ak[(r, col)];
            b[(m + r, m + col)] = -ac[(r, col)];
        }
    }
    let schur = Schur::try_new(b, f64::EPSILON, 1000 * 2 * m).ok_or(ModesError::NoConvergence)?;
    let mut eig: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().map(|z| z * g).collect();
    eig.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
    // Take out the zero eigenvalues of the rigid-body modes: one per mode,
    // and the Jordan partner of an undamped one (also near zero).
    let mut dropped = 0;
    eig.retain(|z| {
        let zero =
            dropped < rigid_idx.len() || (dropped < 2 * rigid_idx.len() && z.norm() <= 1e-6 * g);
        if zero {
            dropped += 1;
        }
        !zero
    });

    for s0 in eig {
        let real = s0.im.abs() <= 1e-12 * s0.norm();
        if !real && s0.im < 0.0 {
            continue; // the conjugate of an oscillatory mode taken already
        }
        let s0 = if real { c(s0.re) } else { s0 };
        let x0 = null_vector(q_matrix(a, cm, k, s0));
        let (mut s, x) = refine(a, cm, k, s0, x0);
        if real {
            s.im = 0.0;
        }
        let kind = if real {
            if s.re > 0.0 {
                ModeKind::Divergent
            } else {
                ModeKind::Overdamped
            }
        } else {
            ModeKind::Oscillatory
        };
        let r = residual(a, cm, k, s, &x);
        modes.push(finish(kind, s, x, r));
    }
    modes.sort_by(|p, q| {
        (p.kind != ModeKind::RigidBody)
            .cmp(&(q.kind != ModeKind::RigidBody))
            .then(p.eigenvalue.norm().total_cmp(&q.eigenvalue.norm()))
    });
    Ok((modes, rigid_idx.len()))
}
