//! Event location against closed forms, phase transitions, terminal events.

use std::f64::consts::PI;

use crate::support::{Ball, Block, Oscillator, OSC_TERMINAL_INFO, OSC_TWO_INFO};
use launcher_core::{
    simulate, Dopri5, Dopri5Options, Integrator, Model, OutputGrid, Rk4, SimOptions, State,
    StepOutcome, Stepper, StopReason,
};

fn dopri(rtol: f64) -> Integrator {
    Integrator::Dopri5 {
        rtol,
        atol: rtol * 1e-2,
        h_init: None,
        h_max: f64::INFINITY,
    }
}

fn integrators() -> [Integrator; 2] {
    [Integrator::Rk4 { h: 1e-3 }, dopri(1e-12)]
}

#[test]
fn oscillator_zero_crossings_at_closed_form_times() {
    // x = cos(2 t): downward zeros at pi/4 + k pi.
    for integrator in integrators() {
        let mut osc = Model::new(Oscillator::new(1.0, 4.0, 0.0));
        let rec = simulate(
            &mut osc,
            0.0,
            &[1.0],
            &[0.0],
            &SimOptions::new(integrator, 8.0),
        )
        .unwrap();
        let times: Vec<f64> = rec.events.iter().map(|e| e.t).collect();
        assert_eq!(times.len(), 3, "{integrator:?}: {times:?}");
        for (k, t) in times.iter().enumerate() {
            let exact = PI / 4.0 + k as f64 * PI;
            assert!((t - exact).abs() < 1e-10, "{integrator:?}: {t} vs {exact}");
        }
        for e in &rec.events {
            assert_eq!(e.name, "down");
            assert!(e.q[0].abs() < 1e-10);
            assert!((e.qd[0] + 2.0).abs() < 1e-9, "rate at the zero is -w");
        }
        assert_eq!(rec.stop, StopReason::EndTime);
        assert_eq!(*rec.times.last().unwrap(), 8.0);
    }
}

#[test]
fn terminal_event_stops_the_run() {
    for integrator in integrators() {
        let osc = Oscillator::new(1.0, 9.0, 0.0).with_info(&OSC_TERMINAL_INFO);
        // x = 0.5 cos(3 t) + sin(3 t) / 3 = R cos(3 t - phi) with
        // phi = atan2(1/3, 0.5): first downward zero at (phi + pi/2) / 3.
        let (x0, v0) = (0.5, 1.0);
        let rec = simulate(
            &mut Model::new(osc.clone()),
            0.0,
            &[x0],
            &[v0],
            &SimOptions::new(integrator, 10.0),
        )
        .unwrap();
        let w = 3.0;
        let exact = ((v0 / w).atan2(x0) + PI / 2.0) / w;
        // Check the closed form itself.
        assert!(osc.exact(x0, v0, exact).0.abs() < 1e-14);
        assert_eq!(rec.stop, StopReason::TerminalEvent(0));
        assert_eq!(rec.events.len(), 1);
        assert!(rec.events[0].terminal);
        let t_last = *rec.times.last().unwrap();
        assert!(
            (t_last - exact).abs() < 1e-10,
            "{integrator:?}: {t_last} vs {exact}"
        );
        assert_eq!(t_last, rec.events[0].t);
        assert!(rec.last().unwrap().1[0].abs() < 1e-10);
    }
}

#[test]
fn ball_is_held_released_and_hits_the_ground() {
    let y0 = 2.0;
    let t_release = 0.3;
    for integrator in integrators() {
        let g = Ball::new(t_release).g;
        let mut ball = Ball::model(t_release);
        // A non-zero initial rate: frozen in the "held" phase, so zeroed.
        let rec = simulate(
            &mut ball,
            0.0,
            &[y0],
            &[1.5],
            &SimOptions::new(integrator, 5.0),
        )
        .unwrap();
        assert_eq!(rec.qd_row(0)[0], 0.0);
        assert_eq!(rec.events.len(), 2, "{integrator:?}");
        let (release, ground) = (&rec.events[0], &rec.events[1]);
        assert_eq!(
            (release.name.as_str(), ground.name.as_str()),
            ("release", "ground")
        );
        assert!((release.t - t_release).abs() < 1e-12, "{}", release.t);
        assert_eq!((release.phase_before, release.phase_after), (0, 1));
        let t_ground = t_release + (2.0 * y0 / g).sqrt();
        assert!(
            (ground.t - t_ground).abs() < 1e-10,
            "{integrator:?}: {} vs {t_ground}",
            ground.t
        );
        assert!((ground.qd[0] + g * (t_ground - t_release)).abs() < 1e-9);
        assert_eq!(rec.stop, StopReason::TerminalEvent(1));
        assert_eq!(ball.phase(), 1, "the model is left in the last phase");
        for (row, &t) in rec.times.iter().enumerate() {
            if t < release.t {
                assert_eq!(rec.q_row(row)[0], y0, "held still at t = {t}");
                assert_eq!(rec.phases[row], 0);
            } else if rec.phases[row] == 1 {
                let dt = t - t_release;
                assert!((rec.q_row(row)[0] - (y0 - 0.5 * g * dt * dt)).abs() < 1e-9);
            }
        }
    }
}

/// Time at which the block (x0 = 0, v0, acceleration f/m) reaches l.
fn block_stop_time(b: &Block, v0: f64) -> f64 {
    let a = b.f / b.m;
    (-v0 + (v0 * v0 + 2.0 * a * b.l).sqrt()) / a
}

#[test]
fn phase_switch_freezes_the_block_and_the_run_continues() {
    let v0 = 0.2;
    let y0 = 0.7;
    for integrator in integrators() {
        let block = Block::new();
        let w = block.w;
        let t_stop = block_stop_time(&block, v0);
        let t_end = 4.0;
        let opts = SimOptions::new(integrator, t_end).with_output(OutputGrid::Uniform { dt: 0.05 });
        // q = (x, y), qd = (x', y').
        let mut model = Model::new(block.clone());
        let rec = simulate(&mut model, 0.0, &[0.0, y0], &[v0, 0.0], &opts).unwrap();
        let stops: Vec<_> = rec.events.iter().filter(|e| e.name == "stop").collect();
        assert_eq!(stops.len(), 1);
        let stop = stops[0];
        assert!(
            (stop.t - t_stop).abs() < 1e-10,
            "{integrator:?}: {} vs {t_stop}",
            stop.t
        );
        assert!(stop.qd[0] > 1.0, "the block arrives moving");
        assert_eq!((stop.phase_before, stop.phase_after), (0, 1));
        // Two rows at the event: before (moving) and after (rate zeroed).
        let rows: Vec<usize> = (0..rec.len()).filter(|&r| rec.times[r] == stop.t).collect();
        assert_eq!(rows.len(), 2);
        assert_eq!(rec.phases[rows[0]], 0);
        assert_eq!(rec.phases[rows[1]], 1);
        assert!(rec.qd_row(rows[0])[0] > 1.0);
        assert_eq!(rec.qd_row(rows[1])[0], 0.0);
        let x_stop = rec.q_row(rows[1])[0];
        assert!((x_stop - 1.0).abs() < 1e-10);
        // Afterwards the block does not move and the oscillator goes on.
        let mut after = 0;
        for r in rows[1]..rec.len() {
            assert_eq!(rec.q_row(r)[0], x_stop);
            assert_eq!(rec.qd_row(r)[0], 0.0);
            assert_eq!(rec.phases[r], 1);
            let t = rec.times[r];
            assert!(
                (rec.q_row(r)[1] - y0 * (w * t).cos()).abs() < 1e-8,
                "y at {t}"
            );
            after += 1;
        }
        assert!(after > 40);
        assert_eq!(*rec.times.last().unwrap(), t_end);
        // Before the stop the block follows the closed form.
        for r in 0..rows[0] {
            let t = rec.times[r];
            let x = v0 * t + 0.5 * block.f / block.m * t * t;
            assert!((rec.q_row(r)[0] - x).abs() < 1e-9);
        }
    }
}

#[test]
fn events_watched_in_every_phase_fire_once_per_crossing() {
    // y = y0 cos(w t) crosses zero downwards at (pi/2 + 2 pi k) / w, across
    // the phase change of the block.
    let (v0, y0) = (0.2, 0.7);
    for integrator in integrators() {
        let w = Block::new().w;
        let mut block = Block::model();
        let t_end = 6.0;
        let rec = simulate(
            &mut block,
            0.0,
            &[0.0, y0],
            &[v0, 0.0],
            &SimOptions::new(integrator, t_end),
        )
        .unwrap();
        let downs: Vec<f64> = rec
            .events
            .iter()
            .filter(|e| e.name == "y_down")
            .map(|e| e.t)
            .collect();
        let exact: Vec<f64> = (0..)
            .map(|k| (PI / 2.0 + 2.0 * PI * k as f64) / w)
            .take_while(|&t| t < t_end)
            .collect();
        assert_eq!(downs.len(), exact.len(), "{integrator:?}: {downs:?}");
        for (t, e) in downs.iter().zip(&exact) {
            assert!((t - e).abs() < 1e-10, "{integrator:?}: {t} vs {e}");
        }
        // A non-transition event adds one row, not two.
        for t in &downs {
            assert_eq!(rec.times.iter().filter(|&&s| s == *t).count(), 1);
        }
    }
}

#[test]
fn stepper_leaves_the_transition_pending_until_applied() {
    let (v0, y0) = (0.2, 0.7);
    let t_stop = block_stop_time(&Block::new(), v0);
    let mut block = Block::model();
    let opts = Dopri5Options::with_tolerances(1e-10, 1e-12);
    let y_start = State::new(&[0.0, y0], &[v0, 0.0]);
    let mut st = Dopri5::new(&mut block, 0.0, &y_start, 5.0, opts).unwrap();
    let mut y = State::zeros(2);
    loop {
        match st.step().unwrap() {
            StepOutcome::Event {
                index: 0,
                t,
                terminal,
            } => {
                assert!(!terminal);
                assert!((t - t_stop).abs() < 1e-10);
                assert_eq!(st.t(), t);
                assert!(st.has_pending_event());
                assert_eq!(st.fired_events(), &[0]);
                assert_eq!(st.model().phase(), 0, "still in the old phase");
                assert!(st.state().qd()[0] > 1.0);
                // The interpolant still covers the truncated step.
                let (a, b) = st.last_step();
                assert!(a < b && b == t);
                assert!(st.interpolate(0.5 * (a + b), &mut y).is_ok());
                st.apply_pending_event().unwrap();
                assert!(!st.has_pending_event());
                assert_eq!(st.model().phase(), 1);
                assert_eq!(st.state().qd()[0], 0.0);
                assert_eq!(st.t(), t);
                break;
            }
            StepOutcome::StopTime => panic!("no stop event"),
            _ => {}
        }
    }
    let x_stop = st.state().q()[0];
    while st.step().unwrap() != StepOutcome::StopTime {}
    assert_eq!(st.state().q()[0], x_stop);
    assert!(st.is_done());
    assert_eq!(st.step().unwrap(), StepOutcome::StopTime);
}

#[test]
fn rk4_stepper_applies_a_pending_transition_on_the_next_step() {
    let (v0, y0) = (0.2, 0.7);
    let t_stop = block_stop_time(&Block::new(), v0);
    let mut block = Block::model();
    let y_start = State::new(&[0.0, y0], &[v0, 0.0]);
    let mut st = Rk4::new(&mut block, 0.0, &y_start, 2.0, 1e-3).unwrap();
    let mut seen = false;
    while let Ok(outcome) = st.step() {
        match outcome {
            StepOutcome::Event { index: 0, t, .. } => {
                assert!((t - t_stop).abs() < 1e-10);
                seen = true;
            }
            StepOutcome::StopTime => break,
            _ => {}
        }
    }
    assert!(seen);
    assert_eq!(st.model().phase(), 1);
    assert_eq!(st.state().qd()[0], 0.0);
    assert_eq!(st.t(), 2.0);
}

#[test]
fn events_can_be_turned_off() {
    let mut osc = Model::new(Oscillator::new(1.0, 4.0, 0.0).with_info(&OSC_TERMINAL_INFO));
    let mut opts = SimOptions::new(dopri(1e-9), 5.0);
    opts.events = false;
    let rec = simulate(&mut osc, 0.0, &[1.0], &[0.0], &opts).unwrap();
    assert!(rec.events.is_empty());
    assert_eq!(rec.stop, StopReason::EndTime);
    assert_eq!(*rec.times.last().unwrap(), 5.0);
    // At most the evaluation at the start, before the option took effect.
    assert!(rec.stats.event_evaluations <= 1);
}

#[test]
fn event_just_before_the_end_and_exactly_at_the_start() {
    // Starting exactly on the zero does not fire; the zero at pi/4 with
    // t_end = pi/4 exactly fires at (or within 1e-12 of) the end.
    let mut osc = Model::new(Oscillator::new(1.0, 4.0, 0.0));
    let rec = simulate(
        &mut osc,
        0.0,
        &[0.0],
        &[-2.0],
        &SimOptions::new(dopri(1e-12), PI / 4.0),
    )
    .unwrap();
    assert!(rec.events.is_empty(), "{:?}", rec.events);
    let t_end = PI / 4.0;
    let mut osc = Model::new(Oscillator::new(1.0, 4.0, 0.0));
    let rec = simulate(
        &mut osc,
        0.0,
        &[1.0],
        &[0.0],
        &SimOptions::new(dopri(1e-12), t_end),
    )
    .unwrap();
    assert!(rec.events.len() <= 1);
    assert_eq!(rec.stop, StopReason::EndTime);
    let t_last = *rec.times.last().unwrap();
    assert!((t_last - t_end).abs() < 1e-12);
    let mut times = rec.times.clone();
    times.dedup();
    assert!(times.windows(2).all(|w| w[0] < w[1]));
}

#[test]
fn simultaneous_events_fire_together() {
    for integrator in integrators() {
        let mut osc = Model::new(Oscillator::new(1.0, 4.0, 0.0).with_info(&OSC_TWO_INFO));
        let rec = simulate(
            &mut osc,
            0.0,
            &[1.0],
            &[0.0],
            &SimOptions::new(integrator, 5.0),
        )
        .unwrap();
        assert_eq!(rec.events.len(), 2, "{integrator:?}: {:?}", rec.events);
        assert_eq!(rec.events[0].t, rec.events[1].t);
        assert!((rec.events[0].t - PI / 4.0).abs() < 1e-10);
        let mut names: Vec<&str> = rec.events.iter().map(|e| e.name.as_str()).collect();
        names.sort();
        assert_eq!(names, ["down", "zero"]);
        assert!(matches!(rec.stop, StopReason::TerminalEvent(_)));
        assert_eq!(*rec.times.last().unwrap(), rec.events[0].t);
    }
}
