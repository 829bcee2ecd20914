//! Errors carry the numbers: where, when, what.

use crate::support::{BlowUp, Oscillator, VanishingMass};
use launcher_core::{
    simulate, Dopri5, Dopri5Options, Integrator, Model, OutputGrid, Quantity, Rk4, SimError,
    SimOptions, State,
};

fn dopri(h_max: f64) -> Integrator {
    Integrator::Dopri5 {
        rtol: 1e-8,
        atol: 1e-10,
        h_init: None,
        h_max,
    }
}

#[test]
fn nan_in_the_model_names_time_and_coordinate() {
    for (integrator, h) in [(Integrator::Rk4 { h: 0.01 }, 0.01), (dopri(0.01), 0.01)] {
        let mut osc = Oscillator::new(1.0, 4.0, 0.0);
        osc.nan_after = Some(0.5);
        let err = simulate(
            &mut Model::new(osc),
            0.0,
            &[1.0],
            &[0.0],
            &SimOptions::new(integrator, 2.0),
        )
        .unwrap_err();
        match &err {
            &SimError::NonFinite {
                t,
                index,
                ref name,
                quantity,
                ref q,
                ..
            } => {
                assert!(t > 0.5 && t <= 0.5 + h + 1e-12, "{integrator:?}: t = {t}");
                assert_eq!(
                    (index, name.as_str(), quantity),
                    (0, "x", Quantity::RightHandSide)
                );
                assert!(q[0].is_finite());
            }
            other => panic!("expected NonFinite, got {other:?}"),
        }
        let msg = err.to_string();
        assert!(
            msg.contains("`x`") && msg.contains("right-hand side"),
            "{msg}"
        );
    }
}

#[test]
fn nan_in_the_initial_state_is_reported() {
    let mut osc = Model::new(Oscillator::new(1.0, 4.0, 0.0));
    let err = simulate(
        &mut osc,
        0.25,
        &[1.0],
        &[f64::NAN],
        &SimOptions::new(dopri(1.0), 1.0),
    )
    .unwrap_err();
    assert!(matches!(
        err,
        SimError::NonFinite {
            t: 0.25,
            index: 0,
            quantity: Quantity::Rate,
            ..
        }
    ));
}

#[test]
fn singular_mass_matrix_carries_time_and_state() {
    for integrator in [Integrator::Rk4 { h: 0.01 }, dopri(0.01)] {
        let mut m = Model::new(VanishingMass { t_singular: 0.5 });
        let err = simulate(
            &mut m,
            0.0,
            &[1.0, 0.0],
            &[0.0, 0.0],
            &SimOptions::new(integrator, 1.0),
        )
        .unwrap_err();
        match err {
            SimError::SingularMassMatrix { t, q, qd } => {
                assert!((0.5..=0.51 + 1e-12).contains(&t), "{integrator:?}: t = {t}");
                // a'' = -a: a = cos t near the failure; b'' = 1: b' = t.
                assert!((q[0] - t.cos()).abs() < 0.01, "{q:?}");
                assert!((qd[1] - t).abs() < 0.011, "{qd:?}");
            }
            other => panic!("expected SingularMassMatrix, got {other:?}"),
        }
    }
}

#[test]
fn end_before_start_is_rejected_with_both_times() {
    let mut osc = Model::new(Oscillator::new(1.0, 1.0, 0.0));
    let err = simulate(
        &mut osc,
        2.0,
        &[1.0],
        &[0.0],
        &SimOptions::new(dopri(1.0), 1.0),
    )
    .unwrap_err();
    assert_eq!(
        err,
        SimError::EndBeforeStart {
            t0: 2.0,
            t_end: 1.0
        }
    );
    let y0 = State::new(&[1.0], &[0.0]);
    let err = Rk4::new(&mut osc, 0.0, &y0, f64::NAN, 0.1).unwrap_err();
    assert!(matches!(err, SimError::EndBeforeStart { .. }));
    // t_end == t0 is an empty run, not an error.
    let rec = simulate(
        &mut osc,
        1.0,
        &[1.0],
        &[0.0],
        &SimOptions::new(dopri(1.0), 1.0),
    )
    .unwrap();
    assert_eq!(rec.times, vec![1.0]);
}

#[test]
fn invalid_options_are_rejected() {
    let mut osc = Model::new(Oscillator::new(1.0, 1.0, 0.0));
    let y0 = State::new(&[1.0], &[0.0]);
    for (rtol, atol) in [
        (-1e-6, 1e-9),
        (0.0, 0.0),
        (f64::NAN, 1e-9),
        (1e-6, f64::INFINITY),
    ] {
        let err = Dopri5::new(
            &mut osc,
            0.0,
            &y0,
            1.0,
            Dopri5Options::with_tolerances(rtol, atol),
        )
        .unwrap_err();
        match err {
            SimError::InvalidTolerance { rtol: r, atol: a } => {
                assert!(r.to_bits() == rtol.to_bits() && a.to_bits() == atol.to_bits())
            }
            other => panic!("expected InvalidTolerance, got {other:?}"),
        }
    }
    for h in [0.0, -0.1, f64::NAN] {
        let err = Rk4::new(&mut osc, 0.0, &y0, 1.0, h).unwrap_err();
        assert!(
            matches!(err, SimError::InvalidStepSize { name: "h", .. }),
            "{err:?}"
        );
    }
    let err = Dopri5::new(
        &mut osc,
        0.0,
        &y0,
        1.0,
        Dopri5Options {
            h_max: 0.0,
            ..Dopri5Options::default()
        },
    )
    .unwrap_err();
    assert!(matches!(
        err,
        SimError::InvalidStepSize { name: "h_max", .. }
    ));
    let mut m = osc.clone();
    let opts = SimOptions::new(dopri(1.0), 1.0).with_output(OutputGrid::Uniform { dt: 0.0 });
    let err = simulate(&mut m, 0.0, &[1.0], &[0.0], &opts).unwrap_err();
    assert!(matches!(err, SimError::InvalidOption { name: "dt", .. }));
}

#[test]
fn blow_up_ends_in_step_size_underflow_before_the_singularity() {
    // x = 1 / (1 - t)^2 is infinite at t = 1; the steps shrink with 1 - t
    // until they are below the resolution of t.
    // (With the divergence check off: see the next test.)
    let mut m = Model::new(BlowUp);
    let mut opts = SimOptions::new(dopri(f64::INFINITY), 2.0);
    opts.divergence = f64::INFINITY;
    let err = simulate(&mut m, 0.0, &[1.0], &[2.0], &opts).unwrap_err();
    match err {
        SimError::StepSizeUnderflow { t, h } => {
            assert!(t < 1.0 && t > 0.99, "t = {t}");
            assert!(h > 0.0 && h < 1e-12, "h = {h}");
        }
        other => panic!("expected underflow, got {other:?}"),
    }
}

#[test]
fn blow_up_is_reported_as_divergence_on_the_first_state_past_the_bound() {
    // The rate 2 / (1 - t)^3 passes 1e4 (ten thousand half-widths of its
    // sampling range +-1) at 1 - t = (2e-4)^(1/3), t = 0.9415: the first
    // accepted state beyond ends the run, on the exact solution.
    let mut m = Model::new(BlowUp);
    let opts = SimOptions::new(dopri(f64::INFINITY), 2.0);
    let err = simulate(&mut m, 0.0, &[1.0], &[2.0], &opts).unwrap_err();
    match err {
        SimError::Diverged {
            t,
            index,
            name,
            quantity,
            value,
            range,
            q,
            qd,
        } => {
            let t_cross = 1.0 - 2e-4f64.cbrt();
            assert!(t >= t_cross && t < t_cross + 0.01, "t = {t}");
            assert_eq!(
                (index, name.as_str(), quantity, range),
                (0, "x", Quantity::Rate, (-1.0, 1.0))
            );
            assert_eq!(value, qd[0]);
            assert!(value > 1e4);
            let x = 1.0 / (1.0 - t).powi(2);
            assert!((q[0] - x).abs() < 1e-6 * x, "{} vs {x}", q[0]);
        }
        other => panic!("expected divergence, got {other:?}"),
    }
}

#[test]
fn too_many_steps() {
    let mut osc = Model::new(Oscillator::new(1.0, 1.0, 0.0));
    let mut opts = SimOptions::new(Integrator::Rk4 { h: 0.01 }, 10.0);
    opts.max_steps = 50;
    let err = simulate(&mut osc, 0.0, &[1.0], &[0.0], &opts).unwrap_err();
    match err {
        SimError::TooManySteps { t, steps } => {
            assert_eq!(steps, 50);
            assert!((t - 0.5).abs() < 1e-12, "t = {t}");
        }
        other => panic!("expected TooManySteps, got {other:?}"),
    }
}
