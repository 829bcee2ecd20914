//! Natural frequencies against closed forms.

use std::f64::consts::PI;

use crate::support::{CartPendulum, Chain2, Oscillator, SpringPendulum};
use launcher_core::{linearize, natural_frequencies, Model};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn mass_spring_frequency() {
    let (m, k) = (2.0, 50.0);
    let f = natural_frequencies(&mut Model::new(Oscillator::new(m, k, 0.3)), 0.0, &[0.0]).unwrap();
    assert_eq!(f.len(), 1);
    assert!(close(f[0], (k / m).sqrt() / (2.0 * PI)), "{f:?}");
}

fn chain_closed_form(m1: f64, m2: f64, k1: f64, k2: f64) -> [f64; 2] {
    // det(K - w^2 M) = 0 for K = [[k1+k2, -k2], [-k2, k2]], M = diag(m1, m2).
    let b = (k1 + k2) / m1 + k2 / m2;
    let c = k1 * k2 / (m1 * m2);
    let d = (b * b - 4.0 * c).sqrt();
    [
        ((b - d) / 2.0).sqrt() / (2.0 * PI),
        ((b + d) / 2.0).sqrt() / (2.0 * PI),
    ]
}

#[test]
fn two_mass_chain_frequencies_and_modes() {
    let (m1, m2, k1, k2) = (1.0, 2.0, 100.0, 50.0);
    let mut chain = Model::new(Chain2::new(m1, m2, k1, k2));
    let lin = linearize(&mut chain, 0.0, &[0.0, 0.0]);
    let modes = lin.modes().unwrap();
    let exact = chain_closed_form(m1, m2, k1, k2);
    assert!(
        close(modes.frequencies_hz[0], exact[0]),
        "{:?}",
        modes.frequencies_hz
    );
    assert!(
        close(modes.frequencies_hz[1], exact[1]),
        "{:?}",
        modes.frequencies_hz
    );
    // Shapes: unit modal mass, mass-orthogonal, and K x = w^2 A x.
    for (i, x) in modes.shapes.iter().enumerate() {
        let w2 = modes.eigenvalues[i];
        let mass = m1 * x[0] * x[0] + m2 * x[1] * x[1];
        assert!((mass - 1.0).abs() < 1e-12);
        for r in 0..2 {
            let kx = lin.stiffness[(r, 0)] * x[0] + lin.stiffness[(r, 1)] * x[1];
            let ax = lin.mass[(r, 0)] * x[0] + lin.mass[(r, 1)] * x[1];
            assert!((kx - w2 * ax).abs() < 1e-10);
        }
    }
    let (a, b) = (&modes.shapes[0], &modes.shapes[1]);
    assert!((m1 * a[0] * b[0] + m2 * a[1] * b[1]).abs() < 1e-12);
}

#[test]
fn frozen_coordinates_are_excluded() {
    let (m1, m2, k1, k2) = (1.0, 2.0, 100.0, 50.0);
    let mut chain = Model::new(Chain2::new(m1, m2, k1, k2));
    chain.set_phase(1); // x1 held
    let lin = linearize(&mut chain, 0.0, &[0.0, 0.0]);
    assert_eq!(lin.frozen, vec![0]);
    let modes = lin.modes().unwrap();
    assert_eq!(modes.frequencies_hz.len(), 1);
    assert!(close(
        modes.frequencies_hz[0],
        (k2 / m2).sqrt() / (2.0 * PI)
    ));
    assert_eq!(modes.shapes[0][0], 0.0);
}

#[test]
fn spring_pendulum_at_rest_has_spring_and_pendulum_modes() {
    let (m, k, l0, g) = (2.0, 50.0, 1.0, 9.81);
    let mut sp = SpringPendulum::model(m, k, l0, g, 0.0);
    let r_eq = l0 + m * g / k;
    let f = natural_frequencies(&mut sp, 0.0, &[r_eq, 0.0]).unwrap();
    let pendulum = (g / r_eq).sqrt() / (2.0 * PI);
    let spring = (k / m).sqrt() / (2.0 * PI);
    assert!(close(f[0], pendulum), "{f:?}");
    assert!(close(f[1], spring), "{f:?}");
}

#[test]
fn cart_pendulum_with_coupled_mass_matrix() {
    let cp = CartPendulum::new();
    let (mc, m, l, k, g) = (cp.mc, cp.m, cp.l, cp.k, cp.g);
    let f = natural_frequencies(&mut Model::new(cp), 0.0, &[0.0, 0.0]).unwrap();
    // det(K - w^2 A) = 0 with A = [[mc+m, m l], [m l, m l^2]],
    // K = diag(k, m g l): a w^4 + b w^2 + c = 0.
    let a = mc * m * l * l;
    let b = -(k * m * l * l + m * g * l * (mc + m));
    let c = k * m * g * l;
    let d = (b * b - 4.0 * a * c).sqrt();
    let w2 = [(-b - d) / (2.0 * a), (-b + d) / (2.0 * a)];
    for i in 0..2 {
        assert!(close(f[i], w2[i].sqrt() / (2.0 * PI)), "{f:?} vs {w2:?}");
    }
}

#[test]
fn inverted_pendulum_is_flagged_unstable() {
    let mut cp = CartPendulum::model();
    let modes = linearize(&mut cp, 0.0, &[0.0, PI]).modes().unwrap();
    assert!(modes.eigenvalues[0] < 0.0);
    assert!(modes.frequencies_hz[0] < 0.0);
    assert!(modes.frequencies_hz[1] > 0.0);
}
