//! Damped modes against hand derivations: a two-mass chain with
//! proportional damping (closed-form frequencies, damping ratios and
//! shapes), a non-proportional case against the characteristic quartic,
//! rigid-body, overdamped and divergent modes, frozen coordinates.

use std::f64::consts::TAU;

use launcher_core::modes::{is_rigid_body, undamped_frequency_hz, Complex};
use launcher_core::{damped_modes, DampedModes, Linearization, ModeKind};
use nalgebra::DMatrix;

/// The matrix of the rows `m`.
fn matrix<const N: usize>(m: &[[f64; N]; N]) -> DMatrix<f64> {
    DMatrix::from_fn(N, N, |r, c| m[r][c])
}

fn lin<const N: usize>(
    mass: [[f64; N]; N],
    damping: [[f64; N]; N],
    stiffness: [[f64; N]; N],
    frozen: Vec<usize>,
) -> Linearization {
    Linearization {
        t: 0.0,
        q: vec![0.0; N],
        mass: matrix(&mass),
        stiffness: matrix(&stiffness),
        damping: matrix(&damping),
        frozen,
    }
}

#[track_caller]
fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol * want.abs().max(1.0),
        "{what}: got {got:e}, want {want:e}"
    );
}

/// `(s^2 A + s C + K) x` for a complex `s` and shape, in the rows of the
/// free coordinates (a frozen row is the force that holds its coordinate).
fn apply(l: &Linearization, s: Complex<f64>, x: &[Complex<f64>]) -> Vec<Complex<f64>> {
    let n = l.dim();
    (0..n)
        .map(|r| {
            if l.frozen.contains(&r) {
                return Complex::new(0.0, 0.0);
            }
            (0..n)
                .map(|k| {
                    (s * s * l.mass[(r, k)] + s * l.damping[(r, k)] + l.stiffness[(r, k)]) * x[k]
                })
                .sum()
        })
        .collect()
}

/// Every mode satisfies its equation to rounding, independently of the
/// residual the analysis reports.
fn check_residuals(l: &Linearization, modes: &DampedModes) {
    let n = l.dim();
    for (i, m) in modes.modes.iter().enumerate() {
        let r = apply(l, m.eigenvalue, &m.shape);
        let size: f64 = m.shape.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let scale = (m.eigenvalue.norm().powi(2) + m.eigenvalue.norm() + 1.0) * 1e3 * size;
        for z in r {
            assert!(z.norm() <= 1e-11 * scale, "mode {i}: residual {z} ({m:?})");
        }
        assert!(
            m.residual < 1e-13,
            "mode {i}: reported residual {}",
            m.residual
        );
        // Unit modal mass and kinetic-energy shares that add up to one.
        let mass: f64 = (0..n)
            .map(|r| {
                (0..n)
                    .map(|k| (m.shape[r].conj() * l.mass[(r, k)] * m.shape[k]).re)
                    .sum::<f64>()
            })
            .sum();
        close("modal mass", mass, 1.0, 1e-12);
        close("share sum", m.kinetic_share.iter().sum(), 1.0, 1e-12);
        assert!(m.shape[m.dominant].im == 0.0 && m.shape[m.dominant].re > 0.0);
    }
}

#[test]
fn proportionally_damped_chain_matches_the_closed_form() {
    // Ground -k1- m1 -k2- m2, with Rayleigh damping C = alpha M + beta K:
    // the undamped shapes decouple C, and each mode has
    // zeta = alpha / (2 w) + beta w / 2 (hand derivation below).
    let (m1, m2, k1, k2) = (1.0, 2.0, 100.0, 50.0);
    let (alpha, beta) = (0.5, 0.002);
    let mass = [[m1, 0.0], [0.0, m2]];
    let stiffness = [[k1 + k2, -k2], [-k2, k2]];
    let damping: [[f64; 2]; 2] = std::array::from_fn(|r| {
        std::array::from_fn(|c| alpha * mass[r][c] + beta * stiffness[r][c])
    });
    let l = lin(mass, damping, stiffness, vec![]);
    let modes = damped_modes(&l).unwrap();
    assert_eq!(modes.modes.len(), 2);
    check_residuals(&l, &modes);

    // det(K - w^2 M) = 0: w^4 - b w^2 + c = 0.
    let b = (k1 + k2) / m1 + k2 / m2;
    let cc = k1 * k2 / (m1 * m2);
    let d = (b * b - 4.0 * cc).sqrt();
    for (i, w2) in [(b - d) / 2.0, (b + d) / 2.0].into_iter().enumerate() {
        let w = w2.sqrt();
        let zeta = alpha / (2.0 * w) + beta * w / 2.0;
        let mode = &modes.modes[i];
        assert_eq!(mode.kind, ModeKind::Oscillatory);
        close(
            "natural frequency",
            mode.natural_frequency_hz().unwrap(),
            w / TAU,
            1e-13,
        );
        close("damping ratio", mode.damping_ratio().unwrap(), zeta, 1e-12);
        close(
            "damped frequency",
            mode.damped_frequency_hz().unwrap(),
            w * (1.0 - zeta * zeta).sqrt() / TAU,
            1e-13,
        );
        // Shape: x2 / x1 = (k1 + k2 - w^2 m1) / k2, real (proportional
        // damping), unit modal mass m1 x1^2 + m2 x2^2 = 1.
        let ratio = (k1 + k2 - w2 * m1) / k2;
        let x1 = 1.0 / (m1 + m2 * ratio * ratio).sqrt();
        let x2 = ratio * x1;
        let (dom, other, want_dom, want_other) = if m1 * x1 * x1 >= m2 * x2 * x2 {
            (0, 1, x1, x2)
        } else {
            (1, 0, x2, x1)
        };
        assert_eq!(mode.dominant, dom, "mode {i}");
        // The dominant component is made real and positive.
        let sign = want_dom.signum();
        close(
            "dominant component",
            mode.shape[dom].re,
            want_dom.abs(),
            1e-12,
        );
        close(
            "other component",
            mode.shape[other].re,
            sign * want_other,
            1e-12,
        );
        assert!(mode.shape[other].im.abs() < 1e-12);
        // Kinetic-energy shares: m_i x_i^2 (diagonal mass matrix).
        close("share 1", mode.kinetic_share[0], m1 * x1 * x1, 1e-12);
        close("share 2", mode.kinetic_share[1], m2 * x2 * x2, 1e-12);
        // Strain-energy shares: K_ii x_i^2 / sum_j K_jj x_j^2.
        let strain = mode.strain_share.as_ref().unwrap();
        let (s1, s2) = ((k1 + k2) * x1 * x1, k2 * x2 * x2);
        close("strain share", strain[0], s1 / (s1 + s2), 1e-12);
    }
    // The undamped problem beside it: the same frequencies.
    assert_eq!(modes.undamped_rigid, 0);
    close(
        "undamped",
        modes.undamped.frequencies_hz[1],
        ((b + d) / 2.0).sqrt() / TAU,
        1e-13,
    );
}

#[test]
fn non_proportional_damping_roots_of_the_characteristic_quartic() {
    // A coupled mass matrix and damping that is not a combination of A and
    // K: the shapes are complex. The eigenvalues are the roots of
    // det(s^2 A + s C + K) = p4 s^4 + p3 s^3 + p2 s^2 + p1 s + p0, expanded
    // by hand for 2 x 2 matrices; check them with Vieta's formulas.
    let a = [[3.0, 0.4], [0.4, 1.5]];
    let cm = [[2.0, -0.3], [-0.3, 0.1]];
    let k = [[400.0, -120.0], [-120.0, 90.0]];
    let l = lin(a, cm, k, vec![]);
    let modes = damped_modes(&l).unwrap();
    check_residuals(&l, &modes);
    assert!(modes.modes.iter().all(|m| m.kind == ModeKind::Oscillatory));
    let p4 = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let p3 = a[0][0] * cm[1][1] + cm[0][0] * a[1][1] - a[0][1] * cm[1][0] - cm[0][1] * a[1][0];
    let p2 = a[0][0] * k[1][1] + cm[0][0] * cm[1][1] + k[0][0] * a[1][1]
        - a[0][1] * k[1][0]
        - cm[0][1] * cm[1][0]
        - k[0][1] * a[1][0];
    let p1 = cm[0][0] * k[1][1] + k[0][0] * cm[1][1] - cm[0][1] * k[1][0] - k[0][1] * cm[1][0];
    let p0 = k[0][0] * k[1][1] - k[0][1] * k[1][0];
    let roots: Vec<Complex<f64>> = modes
        .modes
        .iter()
        .flat_map(|m| [m.eigenvalue, m.eigenvalue.conj()])
        .collect();
    assert_eq!(roots.len(), 4);
    let sum: Complex<f64> = roots.iter().sum();
    let product: Complex<f64> = roots.iter().product();
    close("sum of roots", sum.re, -p3 / p4, 1e-12);
    close("product of roots", product.re, p0 / p4, 1e-12);
    let pairs: Complex<f64> = (0..4)
        .flat_map(|i| (i + 1..4).map(move |j| (i, j)))
        .map(|(i, j)| roots[i] * roots[j])
        .sum();
    close("sum of pair products", pairs.re, p2 / p4, 1e-12);
    let triples: Complex<f64> = (0..4)
        .map(|skip| {
            roots
                .iter()
                .enumerate()
                .filter(|&(i, _)| i != skip)
                .map(|(_, r)| *r)
                .product::<Complex<f64>>()
        })
        .sum();
    close("sum of triple products", triples.re, -p1 / p4, 1e-12);
    // Damping ratios from the roots, complex shapes, and kinetic-energy
    // shares from the diagonal of the (coupled) mass matrix.
    for m in &modes.modes {
        let e: Vec<f64> = (0..2).map(|i| a[i][i] * m.shape[i].norm_sqr()).collect();
        close("share", m.kinetic_share[0], e[0] / (e[0] + e[1]), 1e-12);
        assert!(m.kinetic_share[m.dominant] >= m.kinetic_share[1 - m.dominant]);
        let zeta = m.damping_ratio().unwrap();
        assert!(zeta > 0.0 && zeta < 1.0, "{zeta}");
        let other = 1 - m.dominant;
        assert!(m.shape[other].im.abs() > 1e-6, "complex shape expected");
    }
}

#[test]
fn free_free_chain_has_a_rigid_body_mode() {
    // m1 -k, c- m2, nothing to the ground: translation of both masses
    // together has no stiffness; the relative motion has the reduced mass
    // mu = m1 m2 / (m1 + m2): w = sqrt(k / mu), zeta = c / (2 sqrt(k mu)).
    let (m1, m2, k, c) = (2.0, 3.0, 600.0, 4.0);
    let mu = m1 * m2 / (m1 + m2);
    for c in [c, 0.0] {
        let l = lin(
            [[m1, 0.0], [0.0, m2]],
            [[c, -c], [-c, c]],
            [[k, -k], [-k, k]],
            vec![],
        );
        let modes = damped_modes(&l).unwrap();
        check_residuals(&l, &modes);
        assert_eq!(modes.modes.len(), 2, "{modes:?}");
        let rigid = &modes.modes[0];
        assert_eq!(rigid.kind, ModeKind::RigidBody);
        assert_eq!(rigid.natural_frequency_hz(), Some(0.0));
        assert_eq!(rigid.eigenvalue, Complex::new(0.0, 0.0));
        assert_eq!(rigid.damping_ratio(), None);
        assert!(rigid.strain_share.is_none());
        // Both masses move alike: x = (1, 1) / sqrt(m1 + m2).
        let x = 1.0 / (m1 + m2).sqrt();
        close("rigid x1", rigid.shape[0].re, x, 1e-12);
        close("rigid x2", rigid.shape[1].re, x, 1e-12);
        assert_eq!(rigid.dominant, 1, "the heavier mass carries more energy");
        let osc = &modes.modes[1];
        assert_eq!(osc.kind, ModeKind::Oscillatory);
        let w = (k / mu).sqrt();
        close("w", osc.natural_frequency_hz().unwrap(), w / TAU, 1e-13);
        close(
            "zeta",
            osc.damping_ratio().unwrap(),
            c / (2.0 * (k * mu).sqrt()),
            1e-12,
        );
        assert_eq!(modes.undamped_rigid, 1);
        // The undamped frequency of the zero eigenvalue is exactly 0.
        let w2_max = modes.undamped.eigenvalues[1];
        assert_eq!(
            undamped_frequency_hz(modes.undamped.eigenvalues[0], w2_max),
            Some(0.0)
        );
    }
}

#[test]
fn a_damped_free_mass_is_rigid_and_overdamped() {
    // m x'' + c x' = 0: s = 0 (rigid body) and s = -c / m (the velocity
    // decays without oscillation).
    let (m, c) = (4.0, 10.0);
    let l = lin([[m]], [[c]], [[0.0]], vec![]);
    let modes = damped_modes(&l).unwrap();
    check_residuals(&l, &modes);
    let kinds: Vec<ModeKind> = modes.modes.iter().map(|m| m.kind).collect();
    assert_eq!(kinds, [ModeKind::RigidBody, ModeKind::Overdamped]);
    close("decay rate", modes.modes[1].decay_rate(), c / m, 1e-13);
    assert_eq!(modes.modes[1].natural_frequency_hz(), None);
}

#[test]
fn an_unstable_rest_state_diverges() {
    // m x'' - k x = 0 (an inverted pendulum, linearized): s = +- sqrt(k/m).
    let (m, k) = (2.0, 8.0);
    let l = lin([[m]], [[0.0]], [[-k]], vec![]);
    let modes = damped_modes(&l).unwrap();
    check_residuals(&l, &modes);
    let kinds: Vec<ModeKind> = modes.modes.iter().map(|m| m.kind).collect();
    assert_eq!(kinds.len(), 2);
    assert!(kinds.contains(&ModeKind::Divergent) && kinds.contains(&ModeKind::Overdamped));
    for mode in &modes.modes {
        close("|s|", mode.eigenvalue.norm(), (k / m).sqrt(), 1e-13);
    }
    assert_eq!(undamped_frequency_hz(-k / m, k / m), None);
    assert!(!is_rigid_body(-k / m, k / m));
}

#[test]
fn frozen_coordinates_stay_out() {
    // Three masses in a chain, the middle one held: the outer ones
    // oscillate on their own springs to the held mass and the ground.
    let (m, k) = (1.0, 100.0);
    let stiffness = [[2.0 * k, -k, 0.0], [-k, 2.0 * k, -k], [0.0, -k, k]];
    let l = lin(
        [[m, 0.0, 0.0], [0.0, m, 0.0], [0.0, 0.0, 2.0 * m]],
        [[0.0; 3]; 3],
        stiffness,
        vec![1],
    );
    let modes = damped_modes(&l).unwrap();
    check_residuals(&l, &modes);
    assert_eq!(modes.free, vec![0, 2]);
    assert_eq!(modes.modes.len(), 2);
    for mode in &modes.modes {
        assert_eq!(mode.shape[1], Complex::new(0.0, 0.0));
        assert_eq!(mode.kinetic_share[1], 0.0);
        assert!(mode.damping_ratio().unwrap().abs() < 1e-15);
    }
    // x3 on k alone with mass 2m; x1 between two springs 2k with mass m.
    close(
        "slow",
        modes.modes[0].natural_frequency_hz().unwrap(),
        (k / (2.0 * m)).sqrt() / TAU,
        1e-13,
    );
    assert_eq!(modes.modes[0].dominant, 2);
    close(
        "fast",
        modes.modes[1].natural_frequency_hz().unwrap(),
        (2.0 * k / m).sqrt() / TAU,
        1e-13,
    );
    assert_eq!(modes.modes[1].dominant, 0);
}
