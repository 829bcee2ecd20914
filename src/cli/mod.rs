//! The modules of the `launcher` program.

/// Runs `$body` with `$m` bound to the model a command names: the spec file
/// `$spec` derived in-process if it is `Some`, else the built-in model
/// `$name`; evaluates to the body's value, with an error for an unknown
/// model or a spec of more coordinates than an in-process model has.
///
/// The body is compiled once per built-in model and once per size of an
/// in-process model (`launcher::with_spec_model!`).
macro_rules! with_chosen_model {
    ($name:expr, $spec:expr, |$m:ident| $body:expr) => {{
        let spec: Option<&std::path::Path> = $spec;
        let name: &str = $name;
        match spec {
            Some(path) => {
                let model = $crate::cli::simulate::load_spec(path)?;
                let n = model.dim();
                anyhow::Context::with_context(launcher::with_spec_model!(model, |$m| $body), || {
                    format!(
                        "{}: the model has {n} coordinates; a spec runs in-process with at most {}",
                        path.display(),
                        launcher::spec_model::MAX_N
                    )
                })?
            }
            None => {
                $crate::cli::find_spec(name)?;
                anyhow::Context::with_context(launcher::with_model!(name, |$m| $body), || {
                    format!("model `{name}` is not compiled into this program")
                })?
            }
        }
    }};
}

pub mod args;
pub mod compare;
pub mod info;
pub mod modes;
pub mod outdir;
pub mod output;
pub mod params;
pub mod plot;
pub mod results;
pub mod scenario;
pub mod simulate;
pub mod study;
pub mod table;

use anyhow::{bail, Result};

/// The embedded spec of the model `name`: (name, path, source); an error
/// naming the known models otherwise.
pub fn find_spec(name: &str) -> Result<(&'static str, &'static str, &'static str)> {
    if let Some(s) = launcher::models::SPECS.iter().find(|s| s.0 == name) {
        return Ok(*s);
    }
    let names = launcher::models::NAMES;
    bail!(
        "unknown model `{name}`{}; known models: {}",
        params::did_you_mean(name, &names),
        names.join(", ")
    )
}

/// Runs a parsed command line; returns the text to print on stdout.
pub fn run(cli: args::Cli) -> Result<String> {
    use args::Command;
    match cli.command {
        None => simulate::simulate(&cli.simulate),
        Some(Command::Simulate(a)) => simulate::simulate(&a),
        Some(Command::Equations(a)) => info::equations(&a),
        Some(Command::Models(a)) => info::models(&a),
        Some(Command::Params(a)) => info::params(&a),
        Some(Command::Verify(a)) => info::verify(&a),
        Some(Command::Modes(a)) => modes::modes(&a),
        Some(Command::Compare(a)) => compare::compare(&a),
        Some(Command::Sweep(a)) => study::sweep::sweep(&a),
        Some(Command::Sensitivity(a)) => study::sensitivity::sensitivity(&a),
        Some(Command::Dispersion(a)) => study::dispersion::dispersion(&a),
    }
}
