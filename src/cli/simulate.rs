//! `launcher simulate`: checks the input, runs the scenario, writes the
//! output folder all at once and prints the table.

use anyhow::{bail, Context, Result};
use launcher::core::Model;

use super::args::{Method as MethodArg, SimulateArgs};
use super::driver::Method;
use super::outdir::{self, Staging};
use super::params::{check_assignments, read_params_file};
use super::scenario::{self, End, Scenario};
use super::{find_spec, output, plot, table};

/// Default step of RK4 [s].
const RK4_STEP: f64 = 1e-5;
/// Default tolerances of DOPRI5.
const RTOL: f64 = 1e-9;
const ATOL: f64 = 1e-12;
/// Default free time after the last phase transition [s].
const FREE_TIME: f64 = 1.0;

/// Runs `simulate`; returns the text to print.
pub fn simulate(args: &SimulateArgs) -> Result<String> {
    let (_, label, source) = find_spec(&args.model)?;
    let spec = codegen::spec::parse(source, label)?;
    let q_guess: Vec<f64> = spec.coordinates.iter().map(|c| c.initial).collect();
    let qd0: Vec<f64> = spec.coordinates.iter().map(|c| c.rate_initial).collect();
    launcher::with_model!(args.model.as_str(), |m| simulate_model(
        m, args, q_guess, qd0
    ))
    .with_context(|| format!("model `{}` is not compiled into this program", args.model))?
}

/// The integration method from the options.
fn method(args: &SimulateArgs) -> Result<Method> {
    Ok(match args.integrator {
        MethodArg::Rk4 => {
            if args.rtol.is_some() || args.atol.is_some() {
                bail!("--rtol and --atol apply to --integrator dopri5; rk4 takes --step");
            }
            Method::Rk4 {
                h: args.step.unwrap_or(RK4_STEP),
            }
        }
        MethodArg::Dopri5 => {
            if args.step.is_some() {
                bail!(
                    "--step is the fixed step of --integrator rk4; dopri5 adapts its steps \
                     (use --rtol and --atol)"
                );
            }
            Method::Dopri5 {
                rtol: args.rtol.unwrap_or(RTOL),
                atol: args.atol.unwrap_or(ATOL),
            }
        }
    })
}

fn simulate_model<const N: usize, M: Model<N>>(
    mut model: M,
    args: &SimulateArgs,
    q_guess: Vec<f64>,
    qd0: Vec<f64>,
) -> Result<String> {
    let info = model.info();
    // Every check of the input comes before anything runs or is written.
    let method = method(args)?;
    let mut settings = Vec::new();
    if let Some(path) = &args.params {
        settings.extend(read_params_file(path, info)?);
    }
    settings.extend(check_assignments(&args.set, info)?);
    let end = match args.t_end {
        Some(t) => End::At(t),
        None => End::FreeTime {
            free: args.free_time.unwrap_or(FREE_TIME),
            max_time: args.max_time,
        },
    };
    outdir::check(&args.out)?;

    let sc = Scenario {
        settings,
        q_guess,
        qd0,
        method,
        output_dt: args.output_dt,
        end,
    };
    let run = scenario::run(&mut model, &sc)?;

    let staging = Staging::new(&args.out)?;
    output::write_csv(&run, &staging.path("timeseries.csv"))?;
    output::write_json(&run, method, args.output_dt, &staging.path("summary.json"))?;
    let mut plots = Vec::new();
    if !args.no_plots {
        for fig in plot::figures(&run) {
            plot::draw(&run, &fig, &staging.path(&fig.file))?;
            plots.push(fig.file);
        }
    }
    let dest = staging.dest().display().to_string();
    staging.commit()?;

    // Warnings go to stderr, also with --quiet (and into summary.json).
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
    if args.quiet {
        return Ok(String::new());
    }
    let mut text = table::table(&run, method);
    text.push_str(&format!(
        "\nwrote {dest}/: timeseries.csv ({} rows), summary.json{}\n",
        run.rec.record.len(),
        if plots.is_empty() {
            String::new()
        } else {
            format!(", {}", plots.join(", "))
        }
    ));
    Ok(text)
}
