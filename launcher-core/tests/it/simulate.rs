//! The driver and its record: rows, grid, counters, summaries.

use std::f64::consts::PI;

use crate::support::{Block, CartPendulum, Oscillator};
use launcher_core::{
    simulate, Equations, Extremes, Integrator, Model, OutputGrid, SimOptions, StopReason,
};

fn dopri(rtol: f64) -> Integrator {
    Integrator::Dopri5 {
        rtol,
        atol: rtol * 1e-2,
        h_init: None,
        h_max: f64::INFINITY,
    }
}

#[test]
fn every_step_records_one_row_per_step() {
    let mut cp = CartPendulum::model();
    let rec = simulate(
        &mut cp,
        0.0,
        &[0.1, 0.5],
        &[0.0, 0.0],
        &SimOptions::new(dopri(1e-9), 2.0),
    )
    .unwrap();
    assert_eq!(rec.len(), rec.stats.steps + 1);
    assert_eq!(rec.times[0], 0.0);
    assert_eq!(*rec.times.last().unwrap(), 2.0);
    assert!(rec.times.windows(2).all(|w| w[0] < w[1]));
    assert!(rec.phases.iter().all(|&p| p == 0));
    assert_eq!((rec.n, rec.n_outputs), (2, 1));
    assert_eq!(rec.outputs.len(), rec.len());
    assert_eq!(rec.q.len(), 2 * rec.len());
    assert_eq!(rec.qd.len(), 2 * rec.len());
    let s = rec.stats;
    assert_eq!(s.rhs_evaluations, 2 + 6 * (s.steps + s.rejected_steps));
    assert_eq!(rec.stop, StopReason::EndTime);
}

#[test]
fn uniform_grid_is_interpolated_accurately() {
    let osc = Oscillator::new(1.0, 4.0, 0.0);
    let (x0, v0) = (1.0, 0.5);
    let dt = 0.01;
    let t_end = 3.005; // not on the grid: a last row is added at t_end
    let opts = SimOptions::new(dopri(1e-9), t_end).with_output(OutputGrid::Uniform { dt });
    let rec = simulate(&mut Model::new(osc.clone()), 0.0, &[x0], &[v0], &opts).unwrap();
    // Rows: the grid 0, dt, ..., 3.00, the events (x crosses down), and t_end.
    let n_events = rec.events.len();
    assert!(n_events >= 1);
    assert_eq!(rec.len(), 301 + n_events + 1);
    assert!(
        2 * rec.stats.steps < 301,
        "{} steps: grid rows come from the dense output",
        rec.stats.steps
    );
    let mut grid_rows = 0;
    for (r, &t) in rec.times.iter().enumerate() {
        let (x, v) = osc.exact(x0, v0, t);
        assert!((rec.q_row(r)[0] - x).abs() < 5e-8, "x at {t}");
        assert!((rec.qd_row(r)[0] - v).abs() < 1e-7, "v at {t}");
        assert!((rec.output_row(r)[0] + 4.0 * rec.q_row(r)[0]).abs() < 1e-15);
        let k = (t / dt).round();
        if (t - k * dt).abs() < 1e-12 {
            grid_rows += 1;
        }
    }
    assert_eq!(grid_rows, 301);
    assert_eq!(*rec.times.last().unwrap(), t_end);
    // Event rows are in time order among the grid rows.
    assert!(rec.times.windows(2).all(|w| w[0] <= w[1]));
}

#[test]
fn summaries_find_peaks_and_their_times() {
    let w = 2.0;
    let h = PI / w / 100.0;
    let mut osc = Model::new(Oscillator::new(1.0, w * w, 0.0));
    // Without events, so that the steps stay on the grid k h.
    let mut opts = SimOptions::new(Integrator::Rk4 { h }, 1.5 * PI / w);
    opts.events = false;
    let rec = simulate(&mut osc, 0.0, &[1.0], &[0.0], &opts).unwrap();
    let s = rec.summary(None);
    let x = s.coordinates[0].unwrap();
    assert_eq!((x.max, x.t_max), (1.0, 0.0));
    assert!((x.min + 1.0).abs() < 1e-9);
    assert!((x.t_min - PI / w).abs() < 1e-9, "{}", x.t_min);
    let v = s.rates[0].unwrap();
    // v = -w sin(w t): minimum -w at t = pi / (2 w).
    assert!((v.min + w).abs() < 1e-9 && (v.t_min - PI / (2.0 * w)).abs() < 1e-9);
    let force = s.outputs[0].unwrap();
    assert!((force.max - w * w).abs() < 1e-8 && (force.t_max - PI / w).abs() < 1e-9);
    // -k x is -4 exactly at t = 0 and a hair under +4 at pi / w.
    assert_eq!((force.min, force.t_min), (-w * w, 0.0));
    assert!(force.max < w * w);
    assert_eq!(force.peak_abs(), (w * w, 0.0));
    let energy = s.outputs[1].unwrap();
    assert!(energy.max - energy.min < 2e-8, "{energy:?}");
    // Relative to a reference state.
    let rel = rec.summary(Some(&[0.25]));
    let xr: Extremes = rel.coordinates[0].unwrap();
    assert!((xr.max - 0.75).abs() < 1e-15 && (xr.min + 1.25).abs() < 1e-9);
    let d = rec.displacement(0, &[0.25]);
    assert_eq!(d.len(), rec.len());
    assert!((d[0] - 0.75).abs() < 1e-15);
}

#[test]
fn fired_events_record_the_state_before_the_transition() {
    let mut block = Block::model();
    let rec = simulate(
        &mut block,
        0.0,
        &[0.0, 0.7],
        &[0.2, 0.0],
        &SimOptions::new(dopri(1e-10), 3.0),
    )
    .unwrap();
    let stop = rec.find_event("stop").unwrap();
    assert_eq!(stop.index, 0);
    assert_eq!((stop.phase_before, stop.phase_after), (0, 1));
    // v(t) = v0 + a t at the stop, before being zeroed.
    let v = 0.2 + 1.5 * stop.t;
    assert!((stop.qd[0] - v).abs() < 1e-9);
    assert!(!stop.terminal);
    // Events watched in every phase keep their phase.
    for e in rec.events.iter().filter(|e| e.name == "y_down") {
        assert_eq!(e.phase_before, e.phase_after);
    }
    // The model is left in the phase the run ended in.
    assert_eq!(block.phase(), 1);
    let (t, q, qd) = rec.last().unwrap();
    assert_eq!(t, 3.0);
    assert_eq!(qd[0], 0.0);
    assert!((q[0] - 1.0).abs() < 1e-10);
    assert_eq!(rec.row_at(stop.t).map(|r| rec.phases[r]), Some(0));
}

#[test]
fn equations_behind_a_trait_object() {
    let equations: Box<dyn Equations> = Box::new(Oscillator::new(1.0, 1.0, 0.0));
    let mut model = Model::from_box(equations);
    let options = SimOptions::new(dopri(1e-10), PI);
    let rec = simulate(&mut model, 0.0, &[1.0], &[0.0], &options).unwrap();
    let (_, q, _) = rec.last().unwrap();
    assert!((q[0] + 1.0).abs() < 1e-8);
}
