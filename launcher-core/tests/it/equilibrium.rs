//! Static equilibrium by Newton's method against closed forms.

use crate::support::{Block, CartPendulum, SpringPendulum};
use launcher_core::{
    equilibrium, simulate, EquilibriumError, EquilibriumOptions, Integrator, Model, SimOptions,
};

fn gradient_max_norm<M: Model<2>>(m: &M, q: &[f64; 2]) -> f64 {
    let mut g = [0.0; 2];
    m.potential_gradient(0.0, q, &mut g);
    g.iter().fold(0.0, |a, v| a.max(v.abs()))
}

#[test]
fn spring_pendulum_with_side_force_hangs_at_the_closed_form() {
    let (m, k, l0, g, fx) = (2.0, 50.0, 1.0, 9.81, 7.0);
    let sp = SpringPendulum::new(m, k, l0, g, fx);
    let eq = equilibrium(&sp, 0.0, &[l0, 0.0], &EquilibriumOptions::default()).unwrap();
    // tan(theta) = fx / (m g), k (r - l0) = |(fx, m g)|.
    let theta = fx.atan2(m * g);
    let r = l0 + fx.hypot(m * g) / k;
    assert!((eq.q[0] - r).abs() < 1e-10, "{:?} vs {r}", eq.q);
    assert!((eq.q[1] - theta).abs() < 1e-10, "{:?} vs {theta}", eq.q);
    assert!(eq.residual < 1e-9);
    assert_eq!(eq.residual, gradient_max_norm(&sp, &eq.q));
    assert!(
        eq.iterations >= 2 && eq.iterations < 20,
        "{}",
        eq.iterations
    );
}

#[test]
fn frozen_coordinates_stay_at_the_guess() {
    let (m, k, l0, g, fx) = (2.0, 50.0, 1.0, 9.81, 7.0);
    let mut sp = SpringPendulum::new(m, k, l0, g, fx);
    sp.set_phase(1); // theta frozen
    let theta = 0.4;
    let eq = equilibrium(&sp, 0.0, &[0.9, theta], &EquilibriumOptions::default()).unwrap();
    assert_eq!(eq.q[1], theta);
    // dV/dr = k (r - l0) - m g cos(theta) - fx sin(theta) = 0.
    let r = l0 + (m * g * theta.cos() + fx * theta.sin()) / k;
    assert!((eq.q[0] - r).abs() < 1e-12);
    assert!(eq.residual < 1e-9);
}

#[test]
fn far_guess_needs_the_line_search_and_still_converges() {
    let sp = SpringPendulum::new(2.0, 50.0, 1.0, 9.81, 0.0);
    // Newton from theta = 1.4 overshoots past -pi/2 without damping.
    let eq = equilibrium(&sp, 0.0, &[1.5, 1.4], &EquilibriumOptions::default()).unwrap();
    assert!(eq.q[1].abs() < 1e-10, "{:?}", eq.q);
    assert!((eq.q[0] - (1.0 + 2.0 * 9.81 / 50.0)).abs() < 1e-10);
    let cp = CartPendulum::new();
    let eq = equilibrium(&cp, 0.0, &[0.3, 0.5], &EquilibriumOptions::default()).unwrap();
    assert!(eq.q[0].abs() < 1e-10 && eq.q[1].abs() < 1e-10, "{:?}", eq.q);
    assert!(eq.residual < 1e-9);
}

#[test]
fn the_equilibrium_is_a_rest_state_of_the_dynamics() {
    let mut sp = SpringPendulum::new(2.0, 50.0, 1.0, 9.81, 7.0);
    let eq = equilibrium(&sp, 0.0, &[1.0, 0.0], &EquilibriumOptions::default()).unwrap();
    let opts = SimOptions::new(Integrator::Rk4 { h: 1e-3 }, 2.0);
    let rec = simulate(&mut sp, 0.0, eq.q, [0.0; 2], &opts).unwrap();
    let s = rec.summary(Some(&eq.q));
    for c in &s.coordinates {
        let (peak, _) = c.unwrap().peak_abs();
        assert!(peak < 1e-9, "drift {peak:e}");
    }
}

#[test]
fn unstable_equilibria_only_on_request() {
    let sp = SpringPendulum::new(2.0, 50.0, 1.0, 9.81, 0.0);
    let guess = [0.7, 3.0];
    // Looking for a minimum: from near the top it still swings down.
    let eq = equilibrium(&sp, 0.0, &guess, &EquilibriumOptions::default()).unwrap();
    let theta = eq.q[1].rem_euclid(2.0 * std::f64::consts::PI);
    assert!(
        theta.min(2.0 * std::f64::consts::PI - theta) < 1e-10,
        "{:?}",
        eq.q
    );
    // Any stationary point: the inverted position, r = l0 - m g / k.
    let opts = EquilibriumOptions {
        allow_unstable: true,
        ..EquilibriumOptions::default()
    };
    let eq = equilibrium(&sp, 0.0, &guess, &opts).unwrap();
    assert!((eq.q[1] - std::f64::consts::PI).abs() < 1e-10, "{:?}", eq.q);
    assert!((eq.q[0] - (1.0 - 2.0 * 9.81 / 50.0)).abs() < 1e-10);
    assert!(eq.residual < 1e-9);
}

#[test]
fn no_stiffness_means_a_singular_hessian_for_plain_newton() {
    // The sliding block has no potential in x: no isolated equilibrium.
    let block = Block::new();
    let plain = EquilibriumOptions {
        allow_unstable: true,
        ..EquilibriumOptions::default()
    };
    match equilibrium(&block, 0.0, &[0.0, 0.3], &plain) {
        Err(EquilibriumError::SingularHessian { residual, .. }) => {
            assert!((residual - 25.0 * 0.3).abs() < 1e-12)
        }
        other => panic!("expected a singular Hessian, got {other:?}"),
    }
    // The minimizer shifts the Hessian: x has no force and stays put.
    let eq = equilibrium(&block, 0.0, &[0.5, 0.3], &EquilibriumOptions::default()).unwrap();
    assert_eq!(eq.q[0], 0.5);
    assert!(eq.q[1].abs() < 1e-10);
    // Once x is frozen plain Newton finds the oscillator's equilibrium too.
    let mut block = Block::new();
    block.set_phase(1);
    let eq = equilibrium(&block, 0.0, &[0.5, 0.3], &plain).unwrap();
    assert_eq!(eq.q, [0.5, 0.0]);
}

#[test]
fn iteration_limit_reports_the_residual() {
    let sp = SpringPendulum::new(2.0, 50.0, 1.0, 9.81, 7.0);
    let opts = EquilibriumOptions {
        max_iterations: 1,
        ..EquilibriumOptions::default()
    };
    match equilibrium(&sp, 0.0, &[1.0, 0.0], &opts) {
        Err(EquilibriumError::NotConverged {
            iterations,
            residual,
            q,
        }) => {
            assert_eq!(iterations, 1);
            assert!(residual > 1e-9);
            assert_eq!(residual, gradient_max_norm(&sp, &q));
        }
        other => panic!("expected no convergence, got {other:?}"),
    }
    let bad = EquilibriumOptions {
        tol: -1.0,
        ..EquilibriumOptions::default()
    };
    assert!(matches!(
        equilibrium(&sp, 0.0, &[1.0, 0.0], &bad),
        Err(EquilibriumError::InvalidTolerance { .. })
    ));
}
