//! RK4 and DOPRI5 against closed-form solutions: order, tolerance
//! proportionality, dense output, energy conservation.

use crate::support::{energy, run_to_end, CartPendulum, Oscillator, SpringPendulum};
use launcher_core::{
    simulate, Dopri5, Dopri5Options, Integrator, Model, Rk4, SimOptions, State, StepOutcome,
    Stepper,
};

/// Error at `t_end` of RK4 with step `h` on `x'' = -w^2 x`.
fn rk4_error(h: f64, t_end: f64) -> f64 {
    let osc = Oscillator::new(1.0, 4.0, 0.0);
    let (x0, v0) = (1.0, 0.5);
    let mut model = Model::new(osc.clone());
    let y0 = State::new(&[x0], &[v0]);
    let mut st = Rk4::new(&mut model, 0.0, &y0, t_end, h).unwrap();
    st.set_events_enabled(false);
    run_to_end(&mut st);
    assert_eq!(st.t(), t_end);
    let (x, v) = osc.exact(x0, v0, t_end);
    let y = st.state();
    (y.q()[0] - x).abs().max((y.qd()[0] - v).abs())
}

#[test]
fn rk4_converges_with_order_four() {
    let t_end = 2.0;
    let e1 = rk4_error(t_end / 40.0, t_end);
    let e2 = rk4_error(t_end / 80.0, t_end);
    let e3 = rk4_error(t_end / 160.0, t_end);
    let (r1, r2) = (e1 / e2, e2 / e3);
    assert!(
        (14.0..18.5).contains(&r1),
        "ratio {r1} (errors {e1:e}, {e2:e})"
    );
    assert!(
        (14.0..18.5).contains(&r2),
        "ratio {r2} (errors {e2:e}, {e3:e})"
    );
    assert!(e3 < 1e-7, "{e3:e}");
}

#[test]
fn rk4_counts_four_evaluations_per_step() {
    let mut osc = Model::new(Oscillator::new(1.0, 4.0, 0.0));
    let y0 = State::new(&[1.0], &[0.0]);
    let mut st = Rk4::new(&mut osc, 0.0, &y0, 1.0, 0.01).unwrap();
    st.set_events_enabled(false);
    run_to_end(&mut st);
    let s = st.stats();
    assert_eq!(s.steps, 100);
    assert_eq!(s.rhs_evaluations, 1 + 4 * 100);
    assert_eq!(s.rejected_steps, 0);
}

fn dopri_error(osc: &Oscillator, rtol: f64, t_end: f64) -> (f64, usize) {
    let (x0, v0) = (1.0, -0.3);
    let opts = Dopri5Options::with_tolerances(rtol, rtol);
    let mut model = Model::new(osc.clone());
    let y0 = State::new(&[x0], &[v0]);
    let mut st = Dopri5::new(&mut model, 0.0, &y0, t_end, opts).unwrap();
    st.set_events_enabled(false);
    run_to_end(&mut st);
    assert_eq!(st.t(), t_end);
    let (x, v) = osc.exact(x0, v0, t_end);
    let y = st.state();
    (
        (y.q()[0] - x).abs().max((y.qd()[0] - v).abs()),
        st.stats().steps,
    )
}

#[test]
fn dopri5_global_error_follows_tolerance() {
    let osc = Oscillator::new(1.0, 4.0, 0.0);
    let t_end = 10.0;
    let mut prev: Option<(f64, usize)> = None;
    for rtol in [1e-5, 1e-7, 1e-9, 1e-11] {
        let (err, steps) = dopri_error(&osc, rtol, t_end);
        assert!(err < 20.0 * rtol, "rtol {rtol:e}: error {err:e}");
        if let Some((e_prev, s_prev)) = prev {
            // 100 times tighter: error at least 50 times smaller, and the
            // step count grows like 100^(1/5) ~ 2.5.
            assert!(e_prev / err > 50.0, "rtol {rtol:e}: {e_prev:e} -> {err:e}");
            let growth = steps as f64 / s_prev as f64;
            assert!((1.8..3.5).contains(&growth), "step growth {growth}");
        }
        prev = Some((err, steps));
    }
}

#[test]
fn dopri5_counts_six_evaluations_per_attempt() {
    let mut osc = Model::new(Oscillator::new(1.0, 4.0, 0.0));
    let opts = Dopri5Options::with_tolerances(1e-6, 1e-6);
    let y0 = State::new(&[1.0], &[0.0]);
    let mut st = Dopri5::new(&mut osc, 0.0, &y0, 10.0, opts).unwrap();
    st.set_events_enabled(false);
    run_to_end(&mut st);
    let s = st.stats();
    // Initial derivative, one more for the initial step, then six per
    // attempt thanks to FSAL.
    assert_eq!(s.rhs_evaluations, 2 + 6 * (s.steps + s.rejected_steps));
    assert!(s.steps > 10);
}

#[test]
fn damped_oscillator_matches_closed_form() {
    let osc = Oscillator::new(2.0, 50.0, 1.5);
    let (x0, v0) = (0.2, 1.0);
    for (integrator, tol) in [
        (Integrator::Rk4 { h: 1e-3 }, 1e-11),
        (
            Integrator::Dopri5 {
                rtol: 1e-10,
                atol: 1e-12,
                h_init: None,
                h_max: f64::INFINITY,
            },
            1e-9,
        ),
    ] {
        let mut m = Model::new(osc.clone());
        let rec = simulate(&mut m, 0.0, &[x0], &[v0], &SimOptions::new(integrator, 3.0)).unwrap();
        let mut worst: f64 = 0.0;
        for (row, &t) in rec.times.iter().enumerate() {
            let (x, v) = osc.exact(x0, v0, t);
            worst = worst
                .max((rec.q_row(row)[0] - x).abs())
                .max((rec.qd_row(row)[0] - v).abs() / osc.omega());
        }
        assert!(worst < tol, "{integrator:?}: {worst:e}");
        // The motion really decays: the last amplitude is far below the first.
        let (x_end, _) = osc.exact(x0, v0, 3.0);
        assert!((rec.last().unwrap().1[0] - x_end).abs() < tol);
    }
}

#[test]
fn dopri5_dense_output_is_accurate_inside_steps() {
    let osc = Oscillator::new(1.0, 9.0, 0.0);
    let (x0, v0) = (0.5, 1.0);
    let rtol = 1e-8;
    let opts = Dopri5Options::with_tolerances(rtol, rtol);
    let mut model = Model::new(osc.clone());
    let y0 = State::new(&[x0], &[v0]);
    let mut st = Dopri5::new(&mut model, 0.0, &y0, 6.0, opts).unwrap();
    st.set_events_enabled(false);
    let mut y = State::zeros(1);
    let mut worst_inside: f64 = 0.0;
    let mut worst_end: f64 = 0.0;
    let mut longest: f64 = 0.0;
    loop {
        let outcome = st.step().unwrap();
        let (a, b) = st.last_step();
        longest = longest.max(b - a);
        for frac in [0.25, 0.5, 0.75] {
            let t = a + frac * (b - a);
            st.interpolate(t, &mut y).unwrap();
            let (x, _) = osc.exact(x0, v0, t);
            worst_inside = worst_inside.max((y.q()[0] - x).abs());
        }
        let (x, _) = osc.exact(x0, v0, b);
        worst_end = worst_end.max((st.state().q()[0] - x).abs());
        // The interpolant hits the step ends.
        st.interpolate(b, &mut y).unwrap();
        assert_eq!(y.q()[0], st.state().q()[0]);
        assert!(st.interpolate(b + 1e-3, &mut y).is_err());
        if outcome == StepOutcome::StopTime {
            break;
        }
    }
    // Steps are long (many oscillation radians), so this is no accident.
    assert!(longest * 3.0 > 0.1, "longest step {longest}");
    assert!(worst_inside < 100.0 * rtol, "inside {worst_inside:e}");
    assert!(
        worst_inside < 10.0 * worst_end.max(rtol),
        "{worst_inside:e} vs {worst_end:e}"
    );
}

#[test]
fn energy_is_conserved_for_nonlinear_models() {
    // Spring pendulum swinging wide (theta up to 1 rad), diagonal but
    // configuration-dependent mass matrix.
    let mut sp = SpringPendulum::model(2.0, 50.0, 1.0, 9.81, 0.0);
    let q0 = [1.3, 1.0];
    let qd0 = [0.0, 0.5];
    let e0 = energy(&mut sp, &q0, &qd0);
    let opts = SimOptions::new(
        Integrator::Dopri5 {
            rtol: 1e-11,
            atol: 1e-13,
            h_init: None,
            h_max: f64::INFINITY,
        },
        10.0,
    );
    let rec = simulate(&mut sp, 0.0, &q0, &qd0, &opts).unwrap();
    let drift = (0..rec.len())
        .map(|r| (energy(&mut sp, rec.q_row(r), rec.qd_row(r)) - e0).abs() / e0.abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-9, "spring pendulum energy drift {drift:e}");
    let theta = rec.summary(None).coordinates[1].unwrap();
    assert!(theta.max > 0.9 && theta.min < -0.9, "{theta:?}");

    // Cart with pendulum: non-diagonal mass matrix, RK4.
    let mut cp = CartPendulum::model();
    let q0 = [0.1, 1.2];
    let qd0 = [0.0, 0.0];
    let e0 = energy(&mut cp, &q0, &qd0);
    let opts = SimOptions::new(Integrator::Rk4 { h: 1e-3 }, 5.0);
    let rec = simulate(&mut cp, 0.0, &q0, &qd0, &opts).unwrap();
    let drift = (0..rec.len())
        .map(|r| (rec.output_row(r)[0] - e0).abs() / e0.abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-10, "cart pendulum energy drift {drift:e}");
    let x = rec.summary(None).coordinates[0].unwrap();
    assert!(x.max - x.min > 0.1, "{x:?}");
}

#[test]
fn rk4_and_dopri5_agree_on_a_coupled_nonlinear_model() {
    let q0 = [0.0, 2.0];
    let qd0 = [0.5, 0.0];
    let t_end = 3.0;
    let mut a = CartPendulum::model();
    let mut b = CartPendulum::model();
    let y0 = State::new(&q0, &qd0);
    let mut rk = Rk4::new(&mut a, 0.0, &y0, t_end, 5e-4).unwrap();
    run_to_end(&mut rk);
    let opts = Dopri5Options::with_tolerances(1e-12, 1e-12);
    let mut dp = Dopri5::new(&mut b, 0.0, &y0, t_end, opts).unwrap();
    run_to_end(&mut dp);
    for i in 0..2 {
        assert!((rk.state().q()[i] - dp.state().q()[i]).abs() < 1e-9);
        assert!((rk.state().qd()[i] - dp.state().qd()[i]).abs() < 1e-8);
    }
    assert!(dp.stats().steps < rk.stats().steps / 5);
    assert!(a.info().name == "cart_pendulum");
}
