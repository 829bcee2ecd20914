//! The launcher model used as a library, as another crate would: set
//! parameters by name, run the launch (rest state, thrust, exit, 1 s of free
//! oscillation; Dopri5, rtol 1e-9, atol 1e-12, as `launcher simulate`) and
//! read its summary.
//!
//! ```text
//! cargo run --release --example launch
//! cargo run --release --example launch -- b_cil=2e5 m_r=60
//! ```
//!
//! Prints the exit time, the rocket's speeds at the exit, the peaks of the
//! coordinates from rest and the initial disturbances of the rocket; the
//! numbers are those of `launcher simulate --set ...` (its summary.json),
//! printed to the last digit.

use std::process::ExitCode;

use launcher::core::{
    final_phase, launch, End, Integrator, LaunchOptions, OutputGrid, SimOptions, Summary,
};
use launcher::models::launcher as lm;

/// `NAME=VALUE` arguments, parsed.
fn settings(args: &[String]) -> Result<Vec<(String, f64)>, String> {
    args.iter()
        .map(|a| {
            let (name, value) = a
                .split_once('=')
                .ok_or_else(|| format!("argument `{a}`: expected NAME=VALUE"))?;
            let v: f64 = value
                .trim()
                .parse()
                .map_err(|_| format!("argument `{a}`: `{value}` is not a number"))?;
            if !v.is_finite() {
                return Err(format!("argument `{a}`: the value must be finite"));
            }
            Ok((name.trim().to_string(), v))
        })
        .collect()
}

fn run(args: &[String]) -> Result<(), String> {
    let mut m = lm::model();
    for (name, value) in settings(args)? {
        m.set_param(&name, value).map_err(|e| e.to_string())?;
    }
    let info = m.shared_info().clone();
    let free = final_phase(&info).ok_or("the model has no phase after the exit")?;
    let sim = SimOptions::new(Integrator::dopri5(1e-9, 1e-12), 0.0)
        .with_end(End::AfterPhase {
            phase: free,
            after: 1.0,
            max_wait: 60.0,
        })
        .with_output(OutputGrid::Uniform { dt: 1e-3 });
    let mut summary = Summary::new();
    let run = launch(&mut m, &LaunchOptions::new(sim), &mut summary).map_err(|e| e.to_string())?;

    let output = |name: &str| info.output_index(name);
    println!("rest (phase `{}`):", info.phases[0].name);
    for (c, q) in info.coordinates.iter().zip(&run.rest.q) {
        println!("  {:<22} {q} {}", c.name, c.unit);
    }
    let exit = summary
        .find_event("exit")
        .ok_or("the rocket did not leave the ramp")?;
    println!("exit at t = {} s", exit.event.t);
    for name in ["rocket_speed", "rocket_speed_on_ramp"] {
        if let Some(k) = output(name) {
            println!("  {:<22} {} m/s", name, exit.outputs_before[k]);
        }
    }
    println!("end at t = {} s", run.outcome.t);
    println!("peaks from rest (|value|, at t):");
    for (c, e) in info.coordinates.iter().zip(&summary.coordinates) {
        if let Some(e) = e {
            let (peak, t) = e.peak_abs();
            println!("  {:<22} {peak} {} at {t} s", c.name, c.unit);
        }
    }
    println!("initial disturbances of the rocket at the exit:");
    // (output, counted from its value at rest)
    for (name, from_rest) in [
        ("rocket_pitch", true),
        ("rocket_pitch_rate", false),
        ("pitch_rate", false),
    ] {
        if let Some(k) = output(name) {
            let v = exit.outputs_before[k];
            let v = if from_rest {
                v - summary.reference_outputs[k]
            } else {
                v
            };
            println!("  {:<22} {v} {}", name, info.outputs[k].unit);
        }
    }
    let stats = &run.outcome.stats;
    println!(
        "{} steps ({} rejected), {} rows",
        stats.steps, stats.rejected_steps, summary.rows
    );
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
