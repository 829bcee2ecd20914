//! The stepper's stop time and the driver: ends after a phase is entered,
//! the retried first step, notices, observers that stop the run, and the
//! bounded observers against the full record.

use std::ops::ControlFlow;
use std::sync::{Arc, LazyLock};

use crate::support::{coord, Ball, Block, Oscillator, SpringPendulum, OSC_TERMINAL_INFO};
use launcher_core::{
    equilibrium, launch, rest_state, run, run_with_reference, simulate, CoordInfo, Dopri5,
    Dopri5Options, End, Equations, EquilibriumOptions, EventRow, Integrator, LaunchOptions, Model,
    ModelInfo, Notice, Observer, OutputGrid, Record, Rk4, Row, RowKind, SimError, SimOptions,
    Start, State, StepOutcome, Stepper, StopReason, Summary, Traces,
};

fn dopri(rtol: f64) -> Integrator {
    Integrator::dopri5(rtol, rtol * 1e-2)
}

/// Steps to the stop time; returns the outcome that ended it.
fn to_stop<S: Stepper + ?Sized>(st: &mut S) -> StepOutcome {
    loop {
        match st.step().unwrap() {
            StepOutcome::Step => {}
            StepOutcome::Event {
                terminal: false, ..
            } => {}
            other => return other,
        }
    }
}

#[test]
fn the_stop_time_is_reached_exactly_and_can_be_moved() {
    let osc = Oscillator::new(1.0, 4.0, 0.0);
    let y0 = State::new(&[1.0], &[0.0]);
    let opts = Dopri5Options::with_tolerances(1e-11, 1e-13);
    let (mut m1, mut m2) = (Model::new(osc.clone()), Model::new(osc.clone()));
    let mut dp = Dopri5::new(&mut m1, 0.0, &y0, 1.0, opts).unwrap();
    let mut rk = Rk4::new(&mut m2, 0.0, &y0, 1.0, 1e-3).unwrap();
    for st in [&mut dp as &mut dyn Stepper, &mut rk] {
        assert_eq!(to_stop(st), StepOutcome::StopTime);
        assert_eq!(st.t(), 1.0);
        assert!(st.is_done() && !st.is_terminated());
        // At the stop time, it stays there.
        let steps = st.stats().steps;
        assert_eq!(st.step().unwrap(), StepOutcome::StopTime);
        assert_eq!((st.t(), st.stats().steps), (1.0, steps));
        // Not before the current time, not NaN.
        assert!(matches!(
            st.set_stop_time(0.5),
            Err(SimError::InvalidStopTime { t, stop }) if t == 1.0 && stop == 0.5
        ));
        assert!(st.set_stop_time(f64::NAN).is_err());
        // Moved later, it goes on and lands on the new stop exactly.
        st.set_stop_time(2.5).unwrap();
        assert!(!st.is_done());
        assert_eq!(to_stop(st), StepOutcome::StopTime);
        assert_eq!(st.t(), 2.5);
        let (x, v) = osc.exact(1.0, 0.0, 2.5);
        let y = st.state();
        assert!(
            (y.q()[0] - x).abs() < 1e-9 && (y.qd()[0] - v).abs() < 1e-9,
            "{y:?}"
        );
    }
}

#[test]
fn a_terminal_event_ends_the_stepper_for_good() {
    let mut osc = Model::new(Oscillator::new(1.0, 4.0, 0.0).with_info(&OSC_TERMINAL_INFO));
    let mut st = Rk4::new(&mut osc, 0.0, &State::new(&[1.0], &[0.0]), 10.0, 1e-3).unwrap();
    let t = loop {
        if let StepOutcome::Event { t, terminal, .. } = st.step().unwrap() {
            assert!(terminal);
            break t;
        }
    };
    assert!((t - std::f64::consts::FRAC_PI_4).abs() < 1e-10);
    assert!(st.is_done() && st.is_terminated());
    assert_eq!(st.step().unwrap(), StepOutcome::Terminated);
    // Moving the stop time does not revive it.
    st.set_stop_time(20.0).unwrap();
    assert_eq!(st.step().unwrap(), StepOutcome::Terminated);
    assert_eq!(st.t(), t);
}

fn after_phase(after: f64, max_wait: f64) -> End {
    End::AfterPhase {
        phase: 1,
        after,
        max_wait,
    }
}

#[test]
fn a_run_ends_a_given_time_after_entering_a_phase() {
    // Released at 0.3, the ball falls for 0.2 s more: 0.196 m, from 10 m.
    for integrator in [Integrator::Rk4 { h: 1e-3 }, dopri(1e-10)] {
        let mut ball = Ball::model(0.3);
        let opts = SimOptions::new(integrator, 0.0)
            .with_end(after_phase(0.2, 60.0))
            .with_output(OutputGrid::Uniform { dt: 0.01 });
        let mut rec = Record::new(ball.shared_info().clone());
        let y0 = State::new(&[10.0], &[0.0]);
        let out = run(&mut ball, 0.0, &y0, &opts, &mut rec).unwrap();
        assert_eq!(out.stop, StopReason::EndTime);
        let entered = out.entered.expect("the falling phase was entered");
        assert!((entered - 0.3).abs() < 1e-12, "{entered}");
        assert_eq!(out.t, entered + 0.2);
        assert_eq!(*rec.times.last().unwrap(), out.t);
        let fall = 0.5 * 9.81 * 0.2f64.powi(2);
        assert!(
            (out.state.q()[0] - (10.0 - fall)).abs() < 1e-9,
            "{:?}",
            out.state
        );
        assert_eq!(out.phase, 1);
        assert_eq!((out.rows, out.events), (rec.len(), 1));
        // Grid rows on the one grid t0 + k dt across the transition (the
        // release is at a grid point: the rows before and after it).
        let mut on_grid: Vec<f64> = rec
            .times
            .iter()
            .copied()
            .filter(|t| ((*t / 0.01).round() * 0.01 - *t).abs() < 1e-12)
            .collect();
        on_grid.dedup();
        assert_eq!(on_grid.len(), 51, "{:?}", rec.times);
    }
}

#[test]
fn the_wait_for_a_phase_is_bounded() {
    let mut ball = Ball::model(0.3);
    let opts = SimOptions::new(dopri(1e-10), 0.0).with_end(after_phase(0.2, 0.25));
    let y0 = State::new(&[10.0], &[0.0]);
    let out = run(&mut ball, 0.0, &y0, &opts, &mut ()).unwrap();
    assert_eq!(
        (out.stop, out.t, out.entered),
        (StopReason::WaitExpired, 0.25, None)
    );
    assert_eq!(ball.phase(), 0);
    // A run that starts in the watched phase ends `after` from its start.
    let mut ball = Ball::model(0.3);
    ball.set_phase(1);
    let out = run(&mut ball, 1.0, &y0, &opts, &mut ()).unwrap();
    assert_eq!(
        (out.stop, out.t, out.entered),
        (StopReason::EndTime, 1.2, Some(1.0))
    );
}

#[test]
fn moving_the_stop_time_at_a_transition_is_a_fresh_start_there() {
    // What the driver does at the transition (the same stepper, the stop
    // time moved) against stopping there and starting a new stepper from
    // the state after the transition: the same steps, bit for bit.
    let opts = Dopri5Options::with_tolerances(1e-9, 1e-12);
    let y0 = State::new(&[0.0, 0.7], &[0.2, 0.0]);
    let mut block = Block::model();
    let sim = SimOptions::new(dopri(1e-9), 0.0)
        .with_end(after_phase(1.5, 60.0))
        .with_output(OutputGrid::EveryStep);
    let sim = SimOptions {
        integrator: Integrator::Dopri5 {
            rtol: opts.rtol,
            atol: opts.atol,
            h_init: None,
            h_max: f64::INFINITY,
        },
        ..sim
    };
    let driven = simulate(&mut block, 0.0, y0.q(), y0.qd(), &sim).unwrap();
    let stop = driven.find_event("stop").unwrap();

    let mut block = Block::model();
    let mut st = Dopri5::new(&mut block, 0.0, &y0, 60.0, opts).unwrap();
    let mut times = vec![0.0];
    loop {
        match st.step().unwrap() {
            StepOutcome::Event { t, .. } => {
                times.push(t);
                st.apply_pending_event().unwrap();
                if st.model().phase() == 1 {
                    break;
                }
            }
            StepOutcome::Step => times.push(st.t()),
            other => panic!("{other:?}"),
        }
    }
    let (t1, y1) = (st.t(), st.state().clone());
    drop(st);
    let mut st = Dopri5::new(&mut block, t1, &y1, t1 + 1.5, opts).unwrap();
    loop {
        let outcome = st.step().unwrap();
        times.push(st.t());
        match outcome {
            StepOutcome::StopTime => break,
            StepOutcome::Step
            | StepOutcome::Event {
                terminal: false, ..
            } => {}
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(t1, stop.t);
    assert_eq!(*driven.times.last().unwrap(), t1 + 1.5);
    let (_, q, qd) = driven.last().unwrap();
    assert_eq!((q, qd), (st.state().q(), st.state().qd()));
    // The same steps: one row per step (two at the transition, before and
    // after it).
    let mut steps = driven.times.clone();
    steps.dedup();
    assert_eq!(steps, times);
}

// A model whose automatic first step underflows: at rest at rounding noise
// (x = 1e-16) under a large constant force, HINIT's `0.01 |y| / |f|` is
// 1e-24 s.
static PUSHED_INFO: LazyLock<Arc<ModelInfo>> = LazyLock::new(|| {
    Arc::new(ModelInfo {
        description: "a large constant force on a mass at rounding noise".into(),
        coordinates: vec![CoordInfo {
            range: (-1.0, 1.0),
            rate_range: (-1e4, 1e4),
            start: None,
            ..coord("x")
        }],
        ..ModelInfo::new("pushed")
    })
});

#[derive(Clone)]
struct Pushed;

impl Equations for Pushed {
    fn info(&self) -> &Arc<ModelInfo> {
        &PUSHED_INFO
    }
    fn mass_matrix(&mut self, _t: f64, _q: &[f64], a: &mut [f64]) {
        a[0] = 1.0;
    }
    fn rhs(&mut self, _t: f64, _q: &[f64], _qd: &[f64], s: &mut [f64]) {
        s[0] = -1e6;
    }
    fn potential_gradient(&mut self, _t: f64, _q: &[f64], g: &mut [f64]) {
        g[0] = 1e6;
    }
    fn potential_energy(&mut self, _t: f64, q: &[f64]) -> f64 {
        1e6 * q[0]
    }
    fn dissipation(&mut self, _t: f64, _q: &[f64], _qd: &[f64]) -> f64 {
        0.0
    }
    fn generalized_forces(&mut self, _t: f64, _q: &[f64], _qd: &[f64], f: &mut [f64]) {
        f[0] = 0.0;
    }
}

#[test]
fn an_underflowing_first_step_is_retried_with_the_fallback_step() {
    let y0 = State::new(&[1e-16], &[0.0]);
    // The stepper alone underflows at once.
    let opts = Dopri5Options::with_tolerances(1e-9, 1e-12);
    let mut pushed = Model::new(Pushed);
    let mut st = Dopri5::new(&mut pushed, 0.0, &y0, 1e-3, opts).unwrap();
    assert!(st.next_step_size() < 1e-20, "{}", st.next_step_size());
    assert!(matches!(
        st.step(),
        Err(SimError::StepSizeUnderflow { t, .. }) if t == 0.0
    ));
    // The driver retries once with 1e-6, without repeating the first row.
    let sim = SimOptions::new(Integrator::dopri5(1e-9, 1e-12), 1e-3)
        .with_output(OutputGrid::Uniform { dt: 1e-4 });
    let rec = simulate(&mut Model::new(Pushed), 0.0, y0.q(), y0.qd(), &sim).unwrap();
    assert_eq!(rec.times.iter().filter(|&&t| t == 0.0).count(), 1);
    assert_eq!(rec.len(), 11);
    for (k, &t) in rec.times.iter().enumerate() {
        let x = 1e-16 - 0.5e6 * t * t;
        assert!(
            (rec.q_row(k)[0] - x).abs() < 1e-9 * (1.0 + x.abs()),
            "t {t}"
        );
    }
    // The counters include the failed attempt (its initial derivative and
    // HINIT's probe), then the retry's initial derivative and six per step.
    let s = rec.stats;
    assert_eq!(s.rhs_evaluations, 2 + 1 + 6 * (s.steps + s.rejected_steps));
}

/// Collects the notices.
#[derive(Default)]
struct Notices(Vec<Notice>);

impl Observer for Notices {
    fn needs_outputs(&self) -> bool {
        false
    }
    fn row(&mut self, _row: &Row<'_>) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
    fn notice(&mut self, notice: &Notice) {
        self.0.push(*notice);
    }
}

#[test]
fn an_event_already_past_its_threshold_gets_a_notice() {
    let y0 = State::new(&[10.0], &[0.0]);
    let opts = SimOptions::new(dopri(1e-10), 1.0);
    // Released "at -1 s": `t - t_release` is 1 at the start, a rising
    // event that can never rise through zero.
    let mut ball = Ball::model(-1.0);
    let mut n = Notices::default();
    let out = run(&mut ball, 0.0, &y0, &opts, &mut n).unwrap();
    assert_eq!(out.events, 0);
    assert_eq!(
        n.0,
        [Notice::EventPastThreshold {
            event: 0,
            t: 0.0,
            value: 1.0,
            phase: 0
        }]
    );
    let text = n.0[0].describe(ball.info());
    assert!(
        text.contains("event `release` is already past its threshold at t = 0 s in phase `held`"),
        "{text}"
    );
    // Exactly at the threshold at the start: the same.
    let mut n = Notices::default();
    run(&mut Ball::model(0.0), 0.0, &y0, &opts, &mut n).unwrap();
    assert!(matches!(n.0[..], [Notice::EventPastThreshold { value, .. }] if value == 0.0));
    // Entering a phase whose event is past its threshold: the ball held
    // below the ground, released at 0.3 into `falling`, where `ground`
    // (falling through y = 0) is watched.
    let mut n = Notices::default();
    run(
        &mut Ball::model(0.3),
        0.0,
        &State::new(&[-1.0], &[0.0]),
        &opts,
        &mut n,
    )
    .unwrap();
    match n.0[..] {
        [Notice::EventPastThreshold {
            event: 1,
            t,
            value,
            phase: 1,
        }] => assert!((t - 0.3).abs() < 1e-12 && value == -1.0, "{t} {value}"),
        ref other => panic!("{other:?}"),
    }
    // A ball released in the air gets none.
    let mut n = Notices::default();
    run(&mut Ball::model(0.3), 0.0, &y0, &opts, &mut n).unwrap();
    assert!(n.0.is_empty(), "{:?}", n.0);
}

/// Stops the run at the first event, keeping it.
#[derive(Default)]
struct UntilFirstEvent {
    rows: usize,
    event: Option<(f64, Vec<f64>, Vec<f64>)>,
}

impl Observer for UntilFirstEvent {
    fn row(&mut self, _row: &Row<'_>) -> ControlFlow<()> {
        self.rows += 1;
        ControlFlow::Continue(())
    }
    fn event(&mut self, e: &EventRow<'_>) -> ControlFlow<()> {
        self.event = Some((
            e.event.t,
            e.outputs_before.to_vec(),
            e.outputs_after.to_vec(),
        ));
        ControlFlow::Break(())
    }
}

#[test]
fn an_observer_can_stop_the_run_at_an_event() {
    let mut ball = Ball::model(0.3);
    let mut obs = UntilFirstEvent::default();
    let opts = SimOptions::new(dopri(1e-10), 5.0).with_output(OutputGrid::Uniform { dt: 0.01 });
    let y0 = State::new(&[10.0], &[0.0]);
    let out = run(&mut ball, 0.0, &y0, &opts, &mut obs).unwrap();
    assert_eq!(out.stop, StopReason::Observer);
    let (t, before, after) = obs.event.unwrap();
    assert_eq!(out.t, t);
    assert!((t - 0.3).abs() < 1e-12);
    // The output `height` at the release, before and after it.
    assert_eq!((before, after), (vec![10.0], vec![10.0]));
    // Grid rows to 0.3, where the release falls exactly (so the grid row
    // there is the row before it); the row after it is not made once the
    // observer has stopped the run.
    assert_eq!(obs.rows, 31);
    assert_eq!(out.rows, obs.rows);
}

#[test]
fn events_only_gives_the_start_the_events_and_the_end() {
    let mut block = Block::model();
    let opts = SimOptions::new(dopri(1e-10), 3.0).with_output(OutputGrid::EventsOnly);
    let rec = simulate(&mut block, 0.0, &[0.0, 0.7], &[0.2, 0.0], &opts).unwrap();
    let kinds = rec.events.len();
    assert!(kinds >= 3, "{:?}", rec.events);
    // The start, one row per event (`y_down` changes nothing, `stop`
    // changes the phase: two rows), the end.
    assert_eq!(rec.len(), 1 + kinds + 1 + 1, "{:?}", rec.times);
    assert_eq!((rec.times[0], *rec.times.last().unwrap()), (0.0, 3.0));
}

/// Records the kinds of the rows.
#[derive(Default)]
struct Kinds(Vec<RowKind>, usize);

impl Observer for Kinds {
    fn needs_outputs(&self) -> bool {
        false
    }
    fn begin(&mut self, start: &Start<'_>) {
        assert_eq!(start.t0, 0.0);
        self.1 += 1;
    }
    fn row(&mut self, row: &Row<'_>) -> ControlFlow<()> {
        self.0.push(row.kind);
        ControlFlow::Continue(())
    }
}

#[test]
fn bounded_observers_agree_with_the_full_record() {
    let opts = SimOptions::new(dopri(1e-10), 20.0).with_output(OutputGrid::Uniform { dt: 1e-3 });
    let y0 = State::new(&[0.0, 0.7], &[0.2, 0.0]);
    let mut block = Block::model();
    let mut all = (
        Record::new(block.shared_info().clone()),
        Summary::new(),
        Traces::new(64),
        Kinds::default(),
    );
    let out = run(&mut block, 0.0, &y0, &opts, &mut all).unwrap();
    let (rec, summary, traces, kinds) = all;
    assert_eq!(kinds.1, 1);
    assert_eq!(kinds.0.len(), rec.len());
    assert_eq!(kinds.0[0], RowKind::Start);
    assert_eq!(*kinds.0.last().unwrap(), RowKind::Grid);
    assert!(kinds.0.contains(&RowKind::BeforeEvent) && kinds.0.contains(&RowKind::AfterEvent));
    assert_eq!((out.rows, summary.rows), (rec.len(), rec.len()));
    // The summary from the rows as they came equals the one of the record.
    let again = rec.summary(Some(y0.q()));
    assert_eq!(summary.coordinates, again.coordinates);
    assert_eq!(summary.rates, again.rates);
    assert_eq!(summary.outputs, again.outputs);
    // Outputs from the reference: `x + y` minus its value at the start.
    let ref_out = y0.q()[0] + y0.q()[1];
    assert_eq!(summary.reference_outputs, [ref_out]);
    let (o, o_ref) = (
        summary.outputs[0].unwrap(),
        summary.outputs_from_reference[0].unwrap(),
    );
    assert!((o.max - ref_out - o_ref.max).abs() < 1e-15);
    assert_eq!(summary.events.len(), rec.events.len());
    let stop = summary.find_event("stop").unwrap();
    assert_eq!(stop.event, *rec.find_event("stop").unwrap());
    assert_eq!(
        stop.event.qd_after[0], 0.0,
        "the block's rate after it stops"
    );
    assert_eq!(summary.entering(1).unwrap().event.name, "stop");
    // Traces: 20,000 rows into 64 buckets per coordinate, extremes kept.
    for i in 0..2 {
        let env = &traces.coordinates[i];
        assert_eq!(env.len(), rec.len());
        assert!(env.points().count() <= 4 * 64);
        let ((t_lo, lo), (t_hi, hi)) = env.extremes().unwrap();
        let e = rec.summary(None).coordinates[i].unwrap();
        assert_eq!((lo, t_lo, hi, t_hi), (e.min, e.t_min, e.max, e.t_max));
    }
    assert_eq!(traces.span, Some((0.0, 20.0)));
}

#[test]
fn a_launch_starts_from_rest_and_measures_from_there() {
    // The spring pendulum pushed sideways rests at an angle; released with
    // a radial rate it oscillates about that rest state.
    let mut sp = SpringPendulum::model(2.0, 50.0, 1.0, 9.81, 7.0);
    let mut opts = LaunchOptions::new(
        SimOptions::new(dopri(1e-10), 2.0).with_output(OutputGrid::Uniform { dt: 1e-3 }),
    );
    opts.guess = Some(vec![1.0, 0.0]);
    opts.rates = Some(vec![0.1, 0.0]);
    let mut summary = Summary::new();
    let l = launch(&mut sp, &opts, &mut summary).unwrap();
    let mut g = [0.0; 2];
    sp.potential_gradient(0.0, &l.rest.q, &mut g);
    assert!(g.iter().all(|v| v.abs() < 1e-12), "{g:?}");
    assert!((l.rest.q[1] - (7.0f64 / (2.0 * 9.81)).atan()).abs() < 1e-12);
    assert_eq!(summary.reference, l.rest.q);
    assert_eq!(l.rates, [0.1, 0.0]);
    // The same as finding the rest state and running from it by hand.
    let mut sp2 = SpringPendulum::model(2.0, 50.0, 1.0, 9.81, 7.0);
    let rest = rest_state(&mut sp2, 0.0, &[1.0, 0.0], &EquilibriumOptions::default()).unwrap();
    assert_eq!(rest, l.rest);
    let plain = equilibrium(&mut sp2, 0.0, &[1.0, 0.0], &EquilibriumOptions::default()).unwrap();
    assert!(rest.residual <= plain.residual);
    let mut by_hand = Summary::new();
    let out = run_with_reference(
        &mut sp2,
        0.0,
        &State::new(&rest.q, &[0.1, 0.0]),
        &rest.q,
        &opts.sim,
        &mut by_hand,
    )
    .unwrap();
    assert_eq!(out, l.outcome);
    assert_eq!(by_hand, summary);
    // The radial displacement from rest swings about zero.
    let r = summary.coordinates[0].unwrap();
    assert!(r.max > 0.0 && r.min < 0.0, "{r:?}");
    // A phase the model does not have.
    opts.phase = 5;
    assert!(launch(&mut sp, &opts, &mut ()).is_err());
}
