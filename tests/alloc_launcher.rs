//! Stepping the generated launcher model through a whole launch (held,
//! on the ramp, free oscillations: two events, two phase switches)
//! allocates nothing, with either integrator; a whole launch through the
//! library's driver into a summary allocates a fixed number of buffers,
//! whatever its length.
//!
//! A counting global allocator (stats_alloc) is installed for this test
//! binary, which runs without the libtest harness so that no other thread
//! allocates while it counts. It prints the closing line
//! `alloc_launcher: N passed, 0 failed` and panics on a failure.

use std::alloc::System;

use launcher::core::{
    equilibrium, launch, Dopri5, Dopri5Options, End, EquilibriumOptions, Integrator, LaunchOptions,
    Model, OutputGrid, Rk4, SimOptions, State, StepOutcome, Stepper, Summary,
};
use launcher::models::launcher as lm;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// The launcher at rest in its first phase.
fn at_rest() -> (lm::Model, State<5>) {
    let m = lm::Model::new();
    let rest =
        equilibrium(&m, 0.0, &lm::INITIAL_Q, &EquilibriumOptions::default()).expect("equilibrium");
    let y = State {
        q: rest.q,
        qd: [0.0; 5],
    };
    (m, y)
}

/// Steps to the end; returns (allocations, steps, events, final phase).
fn count<S: Stepper<5>>(st: &mut S) -> (usize, usize, usize) {
    let region = Region::new(GLOBAL);
    let (mut steps, mut events) = (0, 0);
    loop {
        match st.step() {
            Ok(StepOutcome::Step) => steps += 1,
            Ok(StepOutcome::Event { .. }) => {
                steps += 1;
                events += 1;
            }
            Ok(StepOutcome::StopTime | StepOutcome::Terminated) => break,
            Err(e) => panic!("step failed: {e}"),
        }
        // Dense output is part of what a driver uses between steps.
        let (a, b) = st.last_step();
        let _ = st.interpolate(0.5 * (a + b));
    }
    let c = region.change();
    (c.allocations + c.reallocations, steps, events)
}

fn dopri5_launch_allocates_nothing() {
    let (mut m, y) = at_rest();
    let mut st = Dopri5::new(
        &mut m,
        0.0,
        y,
        1.2,
        Dopri5Options::with_tolerances(1e-9, 1e-12),
    )
    .expect("stepper");
    let (allocs, steps, events) = count(&mut st);
    drop(st);
    assert_eq!(m.phase(), 2, "the run ends in the free phase");
    assert_eq!(events, 2, "release and exit fire");
    assert!(steps > 100, "a real run ({steps} steps)");
    assert_eq!(allocs, 0, "{allocs} allocations in {steps} Dopri5 steps");
}

fn rk4_launch_allocates_nothing() {
    let (mut m, y) = at_rest();
    let mut st = Rk4::new(&mut m, 0.0, y, 0.3, 1e-4).expect("stepper");
    let (allocs, steps, events) = count(&mut st);
    drop(st);
    assert_eq!(m.phase(), 2, "the run ends in the free phase");
    assert_eq!(events, 2, "release and exit fire");
    assert_eq!(allocs, 0, "{allocs} allocations in {steps} RK4 steps");
}

/// Allocations of one launch that ends `free` seconds after `exit`, into a
/// summary of every coordinate, rate and output; and its rows.
fn launch_allocations(integrator: Integrator, free: f64) -> (usize, usize) {
    let mut m = lm::Model::new();
    let sim = SimOptions::new(integrator, 0.0)
        .with_end(End::AfterPhase {
            phase: 2,
            after: free,
            max_wait: 60.0,
        })
        .with_output(OutputGrid::Uniform { dt: 1e-3 });
    let options = LaunchOptions::new(sim);
    let region = Region::new(GLOBAL);
    let mut summary = Summary::new();
    let l = launch(&mut m, &options, &mut summary).expect("launch");
    let c = region.change();
    drop(std::hint::black_box(summary));
    (c.allocations + c.reallocations, l.outcome.rows)
}

fn a_launch_allocates_the_same_whatever_its_length() {
    for integrator in [Integrator::dopri5(1e-9, 1e-12), Integrator::Rk4 { h: 1e-4 }] {
        let (short, rows_short) = launch_allocations(integrator, 1.0);
        let (long, rows_long) = launch_allocations(integrator, 10.0);
        assert!(
            rows_long > 8 * rows_short,
            "{rows_short} and {rows_long} rows"
        );
        assert_eq!(short, long, "{integrator:?}: {short} vs {long} allocations");
        // The driver's buffers, the summary's, and the two events' outputs.
        assert!(
            short <= 24,
            "{integrator:?}: {short} allocations per launch"
        );
        println!("{integrator:?}: {short} allocations per launch");
    }
}

fn the_counter_counts() {
    let region = Region::new(GLOBAL);
    let v: Vec<u64> = std::hint::black_box(vec![1, 2, 3]);
    drop(v);
    assert!(
        region.change().allocations >= 1,
        "the counter does not count"
    );
}

fn main() {
    let tests: [(&str, fn()); 4] = [
        ("the_counter_counts", the_counter_counts),
        (
            "dopri5_launch_allocates_nothing",
            dopri5_launch_allocates_nothing,
        ),
        ("rk4_launch_allocates_nothing", rk4_launch_allocates_nothing),
        (
            "a_launch_allocates_the_same_whatever_its_length",
            a_launch_allocates_the_same_whatever_its_length,
        ),
    ];
    for (name, f) in tests {
        f();
        println!("test {name} ... ok");
    }
    println!("alloc_launcher: {} passed, 0 failed", tests.len());
}
