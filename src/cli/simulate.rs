//! `launcher simulate`: checks the input, runs the library's launch with
//! the CSV streamed into a temporary folder as the rows are made, writes
//! the summary and the plots, moves the folder into place and prints the
//! table.

use anyhow::{bail, Result};
use launcher::core::Model;

use super::args::{Method as MethodArg, SimulateArgs};
use super::outdir::{self, Staging};
use super::output::{self, CsvRows};
use super::params::{check_assignments, read_params_file, register_spec, Starts};
use super::scenario::{self, EndRule, Method, Scenario};
use super::{plot, table};

/// Default step of RK4 [s].
const RK4_STEP: f64 = 1e-5;
/// Default tolerances of DOPRI5.
const RTOL: f64 = 1e-9;
const ATOL: f64 = 1e-12;
/// Default free time after the last phase transition [s].
const FREE_TIME: f64 = 1.0;
/// Rough size of one CSV field (a shortest-round-trip `f64` and a comma),
/// for the size estimate in the message of a refused run [bytes].
const BYTES_PER_FIELD: f64 = 20.0;

/// Runs `simulate`; returns the text to print.
pub fn simulate(args: &SimulateArgs) -> Result<String> {
    with_chosen_model!(&args.model, args.spec.as_deref(), |m| simulate_model(
        m, args
    ))
}

/// Derives the spec file `path` in-process, its spec kept for the checks
/// of parameter values.
pub fn load_spec(path: &std::path::Path) -> Result<launcher::spec_model::DynModel> {
    let spec = codegen::spec::load(path)?;
    let lowered = codegen::lower::lower(&spec, &path.display().to_string())?;
    let compiled = launcher::spec_model::Compiled::new(lowered);
    let model = launcher::spec_model::DynModel::new(std::sync::Arc::new(compiled));
    register_spec(model.info(), spec);
    Ok(model)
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

/// Runs `simulate` on `model` (any model: a generated one, or one made at
/// run time from a spec); returns the text to print.
pub fn simulate_model<const N: usize, M: Model<N>>(
    mut model: M,
    args: &SimulateArgs,
) -> Result<String> {
    let info = model.info();
    // Every check of the input comes before anything runs or is written.
    let method = method(args)?;
    let mut settings = Vec::new();
    if let Some(path) = &args.params {
        settings.extend(read_params_file(path, info)?);
    }
    settings.extend(check_assignments(&args.set, info)?);
    let starts = Starts::new(&args.initial, &args.initial_rate, info)?;
    let end = match args.t_end {
        Some(t) => EndRule::At(t),
        None => EndRule::FreeTime {
            free: args.free_time.unwrap_or(FREE_TIME),
            max_time: args.max_time,
        },
    };
    let sc = Scenario {
        settings,
        method,
        output_dt: args.output_dt,
        end,
        starts,
    };
    let rows = sc.max_grid_rows(info);
    if rows > args.max_rows as f64 {
        let columns = output::columns(info).len() as f64;
        let gb = rows * columns * BYTES_PER_FIELD / 1e9;
        bail!(
            "the run would write up to {rows:.3e} rows to timeseries.csv (up to {:.4} s every \
             --output-dt {} s; about {gb:.3} GB), more than --max-rows {}; choose a larger \
             --output-dt or a shorter run, or raise --max-rows",
            sc.t_bound(info),
            args.output_dt,
            args.max_rows
        );
    }
    outdir::check(&args.out, args.force)?;

    outdir::interrupts()?;
    let mut staging = Staging::new(&args.out, args.force)?;
    let mut csv = CsvRows::<N>::create(
        &staging.path("timeseries.csv"),
        info,
        usize::try_from(args.max_rows).unwrap_or(usize::MAX),
    )?;
    let run = scenario::run(&mut model, &sc, &mut csv);
    let csv_time = csv.busy();
    let rows = csv.finish();
    let mut run = run?;
    rows?;
    // The launch's own time: without formatting and writing the CSV.
    run.wall = run.wall.saturating_sub(csv_time);
    outdir::check_interrupt()?;
    output::write_json(&run, method, args.output_dt, &staging.path("summary.json"))?;
    let mut plots = Vec::new();
    if !args.no_plots {
        for fig in plot::figures(&run) {
            outdir::check_interrupt()?;
            plot::draw(&run, &fig, &staging.path(&fig.file))?;
            plots.push(fig.file);
        }
    }
    outdir::check_interrupt()?;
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
        run.outcome.rows,
        if plots.is_empty() {
            String::new()
        } else {
            format!(", {}", plots.join(", "))
        }
    ));
    Ok(text)
}
