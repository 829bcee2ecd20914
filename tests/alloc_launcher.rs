//! Stepping the generated launcher model, and the same spec loaded at run
//! time onto its tapes (`launcher::spec_model`), through a whole launch
//! (held, on the ramp, free oscillations: two events, two phase switches)
//! allocates nothing, with either integrator, from the first step on (no
//! warm-up is needed: the steppers make their buffers when they are made);
//! so does the burst of `model-spec/launcher_burst.toml`, built in and
//! loaded from its spec (eight events of four groups of phases). A spec is
//! stepped on every engine: the default (tiered) once its background
//! thread has compiled every function, native code compiled before the
//! run, the interpreter, and a tiered model whose functions switch from
//! the interpreter to quick native code and then to optimized native code
//! one by one between its steps. A whole
//! launch through the library's driver into a summary allocates a fixed
//! number of buffers, whatever its length.
//!
//! A counting global allocator (stats_alloc) is installed for this test
//! binary, which runs without the libtest harness so that no other thread
//! allocates while it counts: a spec model's background compilation is
//! joined before anything is counted (it allocates, on its own thread).
//! It prints the closing line `alloc_launcher: N passed, 0 failed` and
//! panics on a failure.

use std::alloc::System;
use std::path::Path;

use std::sync::Arc;

use launcher::core::{
    launch, rest_state, Dopri5, Dopri5Options, End, EquilibriumOptions, Integrator, LaunchOptions,
    Model, OutputGrid, Rk4, SimOptions, State, StepOutcome, Stepper, Summary,
};
use launcher::spec_model::{Compiled, Engine, SpecEquations};
use launcher_jit::Tier;
use stats_alloc::{Region, Stats, StatsAlloc, INSTRUMENTED_SYSTEM};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// The models stepped: the built-in launcher, and specs loaded at run time.
#[derive(Debug, Clone, Copy)]
enum Kind {
    BuiltIn(&'static str),
    /// A spec on the default engine (tiered), once its background thread
    /// has compiled every function.
    Spec(&'static str),
    /// A spec on native code compiled before the run.
    Jit(&'static str),
    /// A spec on the interpreter.
    Interp(&'static str),
}

fn spec_path(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("model-spec")
        .join(format!("{name}.toml"))
}

impl Kind {
    fn model(self) -> Model {
        match self {
            Kind::BuiltIn(name) => {
                let m = launcher::models::open(name).expect("a built-in model");
                assert!(launcher::spec_model::compiled(&m).is_none());
                m
            }
            Kind::Spec(name) => {
                let m =
                    launcher::spec_model::load(&spec_path(name)).unwrap_or_else(|e| panic!("{e}"));
                let c = launcher::spec_model::compiled(&m).expect("a spec");
                assert_eq!(c.engine(), Engine::Tiered);
                // The thread allocates: it is over before anything is
                // counted, and it compiled every function.
                c.join_background();
                assert!(every_function_ready(c), "{name}: {:?}", c.note());
                m
            }
            Kind::Jit(name) => {
                let m = launcher::spec_model::load_with(&spec_path(name), Engine::Native)
                    .unwrap_or_else(|e| panic!("{e}"));
                assert!(launcher::spec_model::compiled(&m)
                    .expect("a spec")
                    .is_native());
                m
            }
            Kind::Interp(name) => {
                let m = launcher::spec_model::load_with(&spec_path(name), Engine::Interpreter)
                    .unwrap_or_else(|e| panic!("{e}"));
                assert!(!launcher::spec_model::compiled(&m)
                    .expect("a spec")
                    .is_native());
                m
            }
        }
    }
}

/// Whether the native code of every function of every set is ready, by
/// looking only (compiling nothing).
fn every_function_ready(c: &Compiled) -> bool {
    (c.background_order().into_iter()).all(|(s, f)| matches!(c.ready(s, f), Some(Some(_))))
}

/// The model at rest in its first phase.
fn at_rest(kind: Kind) -> (Model, State) {
    let mut m = kind.model();
    let (q0, qd0) = m.initial_state();
    let rest = rest_state(&mut m, 0.0, &q0, &EquilibriumOptions::default()).expect("equilibrium");
    (m, State::new(&rest.q, &qd0))
}

/// What was counted while stepping.
struct Counted {
    /// Allocations and reallocations over every step.
    allocations: usize,
    /// Steps.
    steps: usize,
    /// Events fired.
    events: usize,
}

/// Steps to the end, evaluating the outputs and the dense output between
/// steps as a driver does; counts the allocations from the first step.
fn count<S: Stepper>(st: &mut S) -> Counted {
    count_between(st, |_| {})
}

/// [`count`], calling `between` (not counted) after each step with the
/// number of steps so far.
fn count_between<S: Stepper>(st: &mut S, mut between: impl FnMut(usize)) -> Counted {
    // The caller's buffers, made before counting.
    let n = st.state().dim();
    let mut y = State::zeros(n);
    let mut outputs = vec![0.0; st.model().n_outputs()];
    let (mut steps, mut events, mut allocations) = (0, 0, 0);
    loop {
        let before = GLOBAL.stats();
        match st.step() {
            Ok(StepOutcome::Step) => steps += 1,
            Ok(StepOutcome::Event { .. }) => {
                steps += 1;
                events += 1;
            }
            Ok(StepOutcome::StopTime | StepOutcome::Terminated) => break,
            Err(e) => panic!("step failed: {e}"),
        }
        // Dense output and the outputs are part of what a driver uses
        // between steps.
        let (a, b) = st.last_step();
        let t = 0.5 * (a + b);
        st.interpolate(t, &mut y).expect("inside the step");
        let (q, qd) = y.split();
        st.model_mut().outputs(t, q, qd, &mut outputs);
        allocations += since(before);
        between(steps);
    }
    Counted {
        allocations,
        steps,
        events,
    }
}

/// Phases and events of a run of `kind` to the end.
fn expected(kind: Kind) -> (&'static str, usize) {
    match kind {
        Kind::BuiltIn("launcher")
        | Kind::Spec("launcher")
        | Kind::Jit("launcher")
        | Kind::Interp("launcher") => ("free", 2),
        Kind::BuiltIn("launcher_burst")
        | Kind::Spec("launcher_burst")
        | Kind::Jit("launcher_burst")
        | Kind::Interp("launcher_burst") => ("free_4", 8),
        other => panic!("no expectation for {other:?}"),
    }
}

fn dopri5_steps_allocate_nothing(kind: Kind, t_end: f64) {
    let (mut m, y) = at_rest(kind);
    let mut st = Dopri5::new(
        &mut m,
        0.0,
        &y,
        t_end,
        Dopri5Options::with_tolerances(1e-9, 1e-12),
    )
    .expect("stepper");
    let c = count(&mut st);
    drop(st);
    let (phase, events) = expected(kind);
    assert_eq!(
        m.info().phase_name(m.phase()),
        phase,
        "{kind:?}: the run ends in the last phase"
    );
    assert_eq!(c.events, events, "{kind:?}: every event fires");
    assert!(c.steps > 100, "{kind:?}: a real run ({} steps)", c.steps);
    assert_eq!(
        c.allocations, 0,
        "{kind:?}: {} allocations in {} Dopri5 steps",
        c.allocations, c.steps
    );
    println!(
        "{kind:?}: Dopri5, {} steps, {} events, no allocation",
        c.steps, c.events
    );
}

fn rk4_steps_allocate_nothing(kind: Kind, t_end: f64, h: f64) {
    let (mut m, y) = at_rest(kind);
    let mut st = Rk4::new(&mut m, 0.0, &y, t_end, h).expect("stepper");
    let c = count(&mut st);
    drop(st);
    let (phase, events) = expected(kind);
    assert_eq!(
        m.info().phase_name(m.phase()),
        phase,
        "{kind:?}: the run ends in the last phase"
    );
    assert_eq!(c.events, events, "{kind:?}: every event fires");
    assert_eq!(
        c.allocations, 0,
        "{kind:?}: {} allocations in {} RK4 steps",
        c.allocations, c.steps
    );
    println!(
        "{kind:?}: RK4, {} steps, {} events, no allocation",
        c.steps, c.events
    );
}

/// Allocations and reallocations from `before` to now.
fn since(before: Stats) -> usize {
    let now = GLOBAL.stats();
    (now.allocations - before.allocations) + (now.reallocations - before.reallocations)
}

/// A tiered model of the launcher spec whose functions switch to native
/// code one by one between its Dopri5 steps (compiled on this thread, as
/// the background thread compiles them, none started in the background):
/// every function to quick code in the background thread's order, then
/// every function to optimized code in the same order. The steps, counted
/// one by one, allocate nothing before, during and after the switches,
/// some run with every function on quick code, and the run takes every
/// event on the way.
fn dopri5_steps_switching_to_native_code_allocate_nothing() {
    let spec = codegen::spec::load(&spec_path("launcher")).unwrap_or_else(|e| panic!("{e}"));
    let lowered =
        codegen::lower::lower(&spec, "model-spec/launcher.toml").unwrap_or_else(|e| panic!("{e}"));
    let c = Arc::new(Compiled::with_engine(lowered, Engine::Tiered));
    // Not `Compiled::model`, which would start the background thread.
    let mut m = Model::new(SpecEquations::new(c.clone()));
    let (q0, qd0) = m.initial_state();
    let rest = rest_state(&mut m, 0.0, &q0, &EquilibriumOptions::default()).expect("equilibrium");
    let y = State::new(&rest.q, &qd0);
    let order = c.background_order();
    let n = order.len();
    assert!(order.iter().all(|&(s, f)| c.tier(s, f).is_none()));
    let mut switches = Tier::ALL
        .into_iter()
        .flat_map(|tier| order.iter().map(move |&(s, f)| (tier, s, f)));
    let mut st = Dopri5::new(
        &mut m,
        0.0,
        &y,
        1.2,
        Dopri5Options::with_tolerances(1e-9, 1e-12),
    )
    .expect("stepper");
    let (mut switched_at, mut k) = (None, 0);
    // Between two steps, not counted: the next function's native code of
    // the next tier.
    let Counted {
        allocations,
        steps,
        events,
    } = count_between(&mut st, |steps| {
        let made = match switches.next() {
            Some((Tier::Quick, s, f)) => c.quick(s, f),
            Some((Tier::Optimized, s, f)) => c.native(s, f),
            None => {
                switched_at.get_or_insert(steps);
                return;
            }
        };
        assert!(made.is_some(), "switch {k}: {:?}", c.note());
        k += 1;
        // After the quick pass, every function runs on quick code.
        if k == n {
            assert!(order
                .iter()
                .all(|&(s, f)| c.tier(s, f) == Some(Tier::Quick)));
        }
    });
    drop(st);
    assert!(every_function_ready(&c));
    assert!(order
        .iter()
        .all(|&(s, f)| c.tier(s, f) == Some(Tier::Optimized)));
    let switched_at = switched_at.expect("every function switched during the run");
    assert_eq!(switched_at, 2 * n + 1, "one switch after each step");
    // The first step ran on the interpreter alone, step n + 1 on quick
    // code alone, the last ones on optimized code alone.
    assert!(
        steps > switched_at,
        "{steps} steps, the last switch after {switched_at}"
    );
    assert_eq!(m.info().phase_name(m.phase()), "free");
    assert_eq!(events, 2, "every event fires");
    assert_eq!(
        allocations, 0,
        "{allocations} allocations in {steps} Dopri5 steps switching to native code"
    );
    println!(
        "tiered launcher spec: Dopri5, {steps} steps, every function on quick code after {n}, \
         optimized after {switched_at}, {events} events, no allocation"
    );
}

/// Allocations of one launch that ends `free` seconds after `exit`, into a
/// summary of every coordinate, rate and output; and its rows.
fn launch_allocations(kind: Kind, integrator: Integrator, free: f64) -> (usize, usize) {
    let mut m = kind.model();
    let sim = SimOptions::new(integrator, 0.0)
        .with_end(End::AfterPhase {
            phase: m.info().final_phase().expect("a last phase"),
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
    for kind in [
        Kind::BuiltIn("launcher"),
        Kind::Spec("launcher"),
        Kind::Jit("launcher"),
    ] {
        for integrator in [Integrator::dopri5(1e-9, 1e-12), Integrator::Rk4 { h: 1e-4 }] {
            let (short, rows_short) = launch_allocations(kind, integrator, 1.0);
            let (long, rows_long) = launch_allocations(kind, integrator, 10.0);
            assert!(
                rows_long > 8 * rows_short,
                "{rows_short} and {rows_long} rows"
            );
            assert_eq!(
                short, long,
                "{kind:?}, {integrator:?}: {short} vs {long} allocations"
            );
            // Buffers made once per launch, each a vector of the model's
            // size: the rest state (15: the options' copies, the
            // equilibrium search's workspaces); the driver's, the
            // stepper's and the method's buffers (as launcher-core's own
            // allocation test counts them); the summary's extremes and the
            // two events' snapshots; the physics check at the start and
            // at rest (`launcher_core::physics::check_state`: its matrices
            // and their eigen-decompositions) and the ranges the
            // equilibrium search keeps to. 108 now with Dopri5 (67 before
            // those two, 24 when the buffers were arrays of a size fixed
            // at compile time).
            assert!(
                short <= 112,
                "{kind:?}, {integrator:?}: {short} allocations per launch"
            );
            println!("{kind:?}, {integrator:?}: {short} allocations per launch");
        }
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
    const LAUNCHER: Kind = Kind::Spec("launcher");
    const BURST: Kind = Kind::Spec("launcher_burst");
    let tests: [(&str, &dyn Fn()); 14] = [
        ("the_counter_counts", &the_counter_counts),
        (
            "dopri5_steps_of_the_built_in_launcher_allocate_nothing",
            &|| dopri5_steps_allocate_nothing(Kind::BuiltIn("launcher"), 1.2),
        ),
        (
            "rk4_steps_of_the_built_in_launcher_allocate_nothing",
            &|| rk4_steps_allocate_nothing(Kind::BuiltIn("launcher"), 0.3, 1e-4),
        ),
        (
            "dopri5_steps_of_the_built_in_burst_allocate_nothing",
            &|| dopri5_steps_allocate_nothing(Kind::BuiltIn("launcher_burst"), 2.7),
        ),
        (
            "dopri5_steps_of_the_spec_launcher_allocate_nothing",
            &|| dopri5_steps_allocate_nothing(LAUNCHER, 1.2),
        ),
        ("rk4_steps_of_the_spec_launcher_allocate_nothing", &|| {
            rk4_steps_allocate_nothing(LAUNCHER, 0.3, 1e-4)
        }),
        ("dopri5_steps_of_the_spec_burst_allocate_nothing", &|| {
            dopri5_steps_allocate_nothing(BURST, 2.7)
        }),
        ("rk4_steps_of_the_spec_burst_allocate_nothing", &|| {
            rk4_steps_allocate_nothing(BURST, 2.7, 2e-4)
        }),
        (
            "dopri5_steps_of_the_spec_launcher_compiled_before_the_run_allocate_nothing",
            &|| dopri5_steps_allocate_nothing(Kind::Jit("launcher"), 1.2),
        ),
        (
            "rk4_steps_of_the_spec_burst_compiled_before_the_run_allocate_nothing",
            &|| rk4_steps_allocate_nothing(Kind::Jit("launcher_burst"), 2.7, 2e-4),
        ),
        (
            "dopri5_steps_of_the_spec_launcher_switching_to_native_code_allocate_nothing",
            &dopri5_steps_switching_to_native_code_allocate_nothing,
        ),
        (
            "dopri5_steps_of_the_spec_launcher_on_the_interpreter_allocate_nothing",
            &|| dopri5_steps_allocate_nothing(Kind::Interp("launcher"), 1.2),
        ),
        (
            "dopri5_steps_of_the_spec_burst_on_the_interpreter_allocate_nothing",
            &|| dopri5_steps_allocate_nothing(Kind::Interp("launcher_burst"), 2.7),
        ),
        (
            "a_launch_allocates_the_same_whatever_its_length",
            &a_launch_allocates_the_same_whatever_its_length,
        ),
    ];
    for (name, f) in tests {
        f();
        println!("test {name} ... ok");
    }
    println!("alloc_launcher: {} passed, 0 failed", tests.len());
}
