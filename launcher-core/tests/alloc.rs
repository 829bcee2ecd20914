//! `step()` of both steppers, with events firing and phases switching,
//! allocates nothing after construction; the driver allocates a fixed
//! number of buffers per run, whatever its length, with the bounded
//! observers (summary, traces) or none.
//!
//! A counting global allocator (stats_alloc: atomic counters around the
//! system allocator) is installed for this test binary; it runs without the
//! libtest harness so that no other thread allocates while it counts.

#[path = "it/support.rs"]
mod support;

use std::alloc::System;

use launcher_core::{
    run, solve_linear, Dopri5, Dopri5Options, Integrator, Model, Observer, OutputGrid, Rk4,
    SimOptions, SolveMethod, State, StepOutcome, Stepper, Summary, Traces,
};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use support::{Block, Oscillator, SpringPendulum, OSC_TERMINAL_INFO};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Steps `st` to the end; returns (allocations, steps, events).
fn count_steps<S: Stepper>(st: &mut S, explicit_apply: bool) -> (usize, usize, usize) {
    // The caller's buffer for the interpolant, made before counting.
    let mut y = State::zeros(st.state().dim());
    let region = Region::new(GLOBAL);
    let mut steps = 0;
    let mut events = 0;
    loop {
        match st.step() {
            Ok(StepOutcome::Step) => steps += 1,
            Ok(StepOutcome::Event { terminal, .. }) => {
                steps += 1;
                events += 1;
                if terminal {
                    break;
                }
                if explicit_apply {
                    st.apply_pending_event().expect("transition failed");
                }
                // Interpolation is part of stepping too.
                let (a, b) = st.last_step();
                let _ = st.interpolate(0.5 * (a + b), &mut y);
            }
            Ok(StepOutcome::StopTime | StepOutcome::Terminated) => break,
            Err(_) => panic!("step failed"),
        }
    }
    let change = region.change();
    (change.allocations + change.reallocations, steps, events)
}

fn sanity_check_the_counter() {
    let region = Region::new(GLOBAL);
    let v: Vec<u64> = std::hint::black_box(vec![1, 2, 3]);
    drop(v);
    assert!(
        region.change().allocations >= 1,
        "the counter does not count"
    );
}

fn rk4_with_events(explicit_apply: bool) {
    let mut block = Block::model();
    let y0 = State::new(&[0.0, 0.7], &[0.2, 0.0]);
    let mut st = Rk4::new(&mut block, 0.0, &y0, 20.0, 1e-3).unwrap();
    let (allocs, steps, events) = count_steps(&mut st, explicit_apply);
    assert_eq!(allocs, 0, "RK4 allocated over {steps} steps");
    assert!(
        steps >= 20_000 && events > 10,
        "{steps} steps, {events} events"
    );
    assert_eq!(st.model().phase(), 1);
}

fn dopri5_with_events(explicit_apply: bool) {
    let mut block = Block::model();
    let y0 = State::new(&[0.0, 0.7], &[0.2, 0.0]);
    let opts = Dopri5Options::with_tolerances(1e-10, 1e-12);
    let mut st = Dopri5::new(&mut block, 0.0, &y0, 50.0, opts).unwrap();
    let (allocs, steps, events) = count_steps(&mut st, explicit_apply);
    assert_eq!(allocs, 0, "DOPRI5 allocated over {steps} steps");
    assert!(
        steps > 1000 && events > 30,
        "{steps} steps, {events} events"
    );
    assert!(st.stats().rejected_steps > 0, "rejections were exercised");
    assert_eq!(st.model().phase(), 1);
}

fn dopri5_terminal_and_coupled() {
    // A terminal event, and a 2-DOF model with a configuration-dependent
    // mass matrix and no events.
    let mut osc = Model::new(Oscillator::new(1.0, 4.0, 0.0).with_info(&OSC_TERMINAL_INFO));
    let mut st = Dopri5::new(
        &mut osc,
        0.0,
        &State::new(&[1.0], &[0.0]),
        10.0,
        Dopri5Options::with_tolerances(1e-12, 1e-14),
    )
    .unwrap();
    let (allocs, _, events) = count_steps(&mut st, false);
    assert_eq!((allocs, events), (0, 1));
    let mut sp = SpringPendulum::model(2.0, 50.0, 1.0, 9.81, 0.0);
    let mut st = Dopri5::new(
        &mut sp,
        0.0,
        &State::new(&[1.3, 1.0], &[0.0, 0.5]),
        20.0,
        Dopri5Options::with_tolerances(1e-10, 1e-12),
    )
    .unwrap();
    let (allocs, steps, _) = count_steps(&mut st, false);
    assert_eq!(allocs, 0);
    assert!(steps > 1000);
}

fn both_decompositions() {
    // Cholesky, the LU fallback (indefinite), and a singular matrix.
    // Row by row; the solution and the workspace are the caller's, made
    // before counting.
    let spd = [4.0, 1.0, 0.0, 1.0, 3.0, 1.0, 0.0, 1.0, 2.0];
    let indefinite = [0.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, -1.0];
    let singular = [1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let b = [1.0, 2.0, 3.0];
    let mut x = vec![0.0; 3];
    let mut work = vec![0.0; 3 * 3 + 3];
    let region = Region::new(GLOBAL);
    let r1 = std::hint::black_box(solve_linear(3, &spd, &b, &mut x, &mut work));
    let r2 = std::hint::black_box(solve_linear(3, &indefinite, &b, &mut x, &mut work));
    let r3 = std::hint::black_box(solve_linear(3, &singular, &b, &mut x, &mut work));
    let change = region.change();
    assert_eq!(r1, Some(SolveMethod::Cholesky));
    assert_eq!(r2, Some(SolveMethod::Lu));
    assert!(r3.is_none());
    assert_eq!(change.allocations + change.reallocations, 0);
}

/// Allocations of one `run` to `t_end` into `observer`.
fn run_allocations<O: Observer>(
    model: &mut Model,
    y0: &State,
    integrator: Integrator,
    t_end: f64,
    mut observer: O,
) -> (usize, usize) {
    let opts = SimOptions::new(integrator, t_end).with_output(OutputGrid::Uniform { dt: 1e-3 });
    let region = Region::new(GLOBAL);
    let out = run(model, 0.0, y0, &opts, &mut observer).expect("run");
    let change = region.change();
    drop(std::hint::black_box(observer));
    (change.allocations + change.reallocations, out.rows)
}

fn driver_allocations_do_not_grow_with_the_run() {
    for integrator in [
        Integrator::Rk4 { h: 1e-3 },
        Integrator::dopri5(1e-10, 1e-12),
    ] {
        // Events firing over and over (`y_down` every oscillation), a
        // phase switch, no observer.
        let y0 = State::new(&[0.0, 0.7], &[0.2, 0.0]);
        let (short, rows_short) = run_allocations(&mut Block::model(), &y0, integrator, 20.0, ());
        let (long, rows_long) = run_allocations(&mut Block::model(), &y0, integrator, 200.0, ());
        assert!(rows_long > 9 * rows_short);
        assert_eq!(short, long, "{integrator:?}: {short} vs {long} allocations");
        // Buffers made once per run: the reference; the driver's states
        // around events, zero rates and divergence bounds (6); the
        // stepper's state, derivative and event locator (8); the method's
        // stages and dense output (RK4 10, DOPRI5 14); the outcome's
        // state. 26 and 30 now.
        assert!(short <= 32, "{integrator:?}: {short} allocations per run");
        // A summary and traces of a coupled model.
        let y0 = State::new(&[1.3, 1.0], &[0.0, 0.5]);
        let sp = || SpringPendulum::model(2.0, 50.0, 1.0, 9.81, 0.0);
        let obs = || (Summary::new(), Traces::new(256));
        let (short, rows_short) = run_allocations(&mut sp(), &y0, integrator, 20.0, obs());
        let (long, rows_long) = run_allocations(&mut sp(), &y0, integrator, 200.0, obs());
        assert!(rows_long > 9 * rows_short);
        assert_eq!(short, long, "{integrator:?}: {short} vs {long} allocations");
    }
}

fn main() {
    let tests: [(&str, fn()); 8] = [
        ("both_decompositions", both_decompositions),
        ("sanity_check_the_counter", sanity_check_the_counter),
        ("rk4_with_events_applied_by_step", || rk4_with_events(false)),
        ("rk4_with_events_applied_explicitly", || {
            rk4_with_events(true)
        }),
        ("dopri5_with_events_applied_by_step", || {
            dopri5_with_events(false)
        }),
        ("dopri5_with_events_applied_explicitly", || {
            dopri5_with_events(true)
        }),
        ("dopri5_terminal_and_coupled", dopri5_terminal_and_coupled),
        (
            "driver_allocations_do_not_grow_with_the_run",
            driver_allocations_do_not_grow_with_the_run,
        ),
    ];
    for (name, test) in tests {
        test();
        println!("test {name} ... ok");
    }
    println!("alloc: {} passed, 0 failed", tests.len());
}
