//! A spec run without a rebuild, timed from process start: derive it
//! in-process (`launcher::spec_model::load`: parse, Lagrange's equations,
//! tapes, programs), find the static equilibrium in its first phase, and
//! integrate it (Dopri5, rtol 1e-9, atol 1e-12, output rows every 1 ms)
//! through its events to `--t-end`, on the tape interpreter. No rustc is
//! involved: any spec file works, whatever its size.
//!
//! ```text
//! cargo run --release --example spec_run -- model-spec/launcher.toml --t-end 1.115
//! cargo run --release --example scaling -- --frames ground --print-spec 20 > target/chain20.toml
//! cargo run --release --example spec_run -- target/chain20.toml --t-end 2
//! ```
//!
//! Prints the time of each stage since the start of `main` and a line of
//! results (steps, rows, events, the final state's energy).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, Result};
use clap::Parser;
use launcher::core::{
    equilibrium, simulate, EquilibriumOptions, Integrator, OutputGrid, SimOptions,
};

#[derive(Debug, Parser)]
#[command(about = "Derive a spec in-process and run it on its tapes, timed")]
struct Args {
    /// The spec file.
    spec: PathBuf,
    /// End time of the run [s].
    #[arg(long, default_value_t = 1.0)]
    t_end: f64,
    /// Start from the spec's initial state instead of the static
    /// equilibrium.
    #[arg(long)]
    no_equilibrium: bool,
}

fn main() -> Result<()> {
    let start = Instant::now();
    let ms = |t: Instant| t.duration_since(start).as_secs_f64() * 1e3;
    let args = Args::parse();
    let mut m = launcher::spec_model::load(&args.spec).map_err(|e| anyhow!("{e}"))?;
    let loaded = Instant::now();
    let n = m.dim();
    let name = m.name().to_string();
    let nodes = launcher::spec_model::compiled(&m)
        .expect("a model on tapes")
        .lowered()
        .cas
        .len();
    let (q0, qd0) = m.initial_state();
    m.set_phase(0);
    let q = if args.no_equilibrium {
        q0
    } else {
        equilibrium(&mut m, 0.0, &q0, &EquilibriumOptions::default())
            .map_err(|e| anyhow!("equilibrium: {e}"))?
            .q
    };
    let rest = Instant::now();
    let integrator = Integrator::Dopri5 {
        rtol: 1e-9,
        atol: 1e-12,
        h_init: None,
        h_max: f64::INFINITY,
    };
    let opts =
        SimOptions::new(integrator, args.t_end).with_output(OutputGrid::Uniform { dt: 1e-3 });
    let r = simulate(&mut m, 0.0, &q, &qd0, &opts).map_err(|e| anyhow!("{e}"))?;
    let done = Instant::now();
    let (t_last, q_last, qd_last) = r.last().expect("a record has its first row");
    let energy = m.kinetic_energy(t_last, q_last, qd_last) + m.potential_energy(t_last, q_last);
    let events: Vec<String> = (r.events.iter())
        .map(|e| format!("{} at {:.6} s", e.name, e.t))
        .collect();
    println!("{name}: {n} coordinates, {nodes} CAS nodes");
    println!(
        "load         {:8.2} ms   (parse, derive, tapes, programs)",
        ms(loaded)
    );
    println!("equilibrium  {:8.2} ms", ms(rest));
    println!(
        "run          {:8.2} ms   ({} steps, {} rejected, {} rows; events: {}; final T + V = {energy:.9e})",
        ms(done),
        r.stats.steps,
        r.stats.rejected_steps,
        r.len(),
        if events.is_empty() {
            "none".to_string()
        } else {
            events.join(", ")
        },
    );
    Ok(())
}
