//! Shared by the benchmarks: the default launch of the launcher model.
//!
//! A default launch is what `launcher simulate` does with its defaults:
//! static equilibrium in the first phase (`held`) from `INITIAL_Q`, zero
//! rates, then a run with events through `release` (held -> ramp) and
//! `exit` (ramp -> free) that ends 1 s after `exit`, with output rows every
//! 1 ms. `simulate` takes an absolute end time, so the end time is found by
//! a pilot run of the same parameter set ([`exit_time`]) and the timed run
//! is one `simulate` call to `t_exit + 1 s`.

#![allow(dead_code)]

use launcher::core::{
    equilibrium, simulate, EquilibriumOptions, Integrator, Model, OutputGrid, Record, SimOptions,
};
use launcher::models::launcher as lm;

/// Number of coordinates of the launcher.
pub const N: usize = lm::N;
/// Free oscillation after the rocket has left the ramp [s].
pub const FREE_TIME: f64 = 1.0;
/// Interval of the output rows [s] (the CLI's default).
pub const OUTPUT_DT: f64 = 1e-3;
/// Index of the phase `ramp`.
pub const PHASE_RAMP: usize = 1;

/// The integrators of the benchmarks, with a short label.
pub fn integrators() -> Vec<(&'static str, Integrator)> {
    let dp = |rtol, atol| Integrator::Dopri5 {
        rtol,
        atol,
        h_init: None,
        h_max: f64::INFINITY,
    };
    vec![
        ("dopri5_rtol1e-9_atol1e-12", dp(1e-9, 1e-12)),
        ("dopri5_rtol1e-6_atol1e-9", dp(1e-6, 1e-9)),
        ("rk4_h1e-4", Integrator::Rk4 { h: 1e-4 }),
        ("rk4_h1e-5", Integrator::Rk4 { h: 1e-5 }),
    ]
}

/// The default integrator (`launcher simulate`'s defaults).
pub fn default_integrator() -> Integrator {
    integrators()[0].1
}

/// Static equilibrium of `m` in the phase `held` (the model is left there).
pub fn rest(m: &mut Model) -> Vec<f64> {
    m.set_phase(0);
    equilibrium(m, 0.0, &lm::INITIAL_Q, &EquilibriumOptions::default())
        .expect("equilibrium of the launcher")
        .q
}

/// One run from rest to `t_end` (equilibrium included).
pub fn launch_to(m: &mut Model, integrator: Integrator, t_end: f64) -> Record {
    let q0 = rest(m);
    let options =
        SimOptions::new(integrator, t_end).with_output(OutputGrid::Uniform { dt: OUTPUT_DT });
    simulate(m, 0.0, &q0, &[0.0; N], &options).expect("launch")
}

/// Time of the event `exit` in a record, if it fired.
pub fn exit_in(record: &Record) -> Option<f64> {
    record.find_event("exit").map(|e| e.t)
}

/// Time of `exit` for the current parameters of `m` (pilot run to 1 s).
pub fn exit_time(m: &mut Model, integrator: Integrator) -> f64 {
    let r = launch_to(m, integrator, 1.0);
    exit_in(&r).expect("the rocket leaves the ramp within 1 s")
}

/// The whole default launch: equilibrium, then `simulate` to `t_end`
/// (`exit_time + FREE_TIME`, from [`exit_time`]).
pub fn launch(m: &mut Model, integrator: Integrator, t_end: f64) -> Record {
    launch_to(m, integrator, t_end)
}

/// A realistic state in the phase `ramp`: the row of a default launch
/// nearest to the middle of the rocket's travel (time, q, q').
pub fn mid_ramp_state() -> (f64, [f64; N], [f64; N]) {
    let mut m = lm::model();
    let r = launch_to(&mut m, default_integrator(), 0.3);
    let rows: Vec<usize> = (0..r.len())
        .filter(|&i| r.phases[i] == PHASE_RAMP)
        .collect();
    let mid = rows[rows.len() / 2];
    let row = |v: &[f64]| v.try_into().expect("N coordinates");
    (r.times[mid], row(r.q_row(mid)), row(r.qd_row(mid)))
}
