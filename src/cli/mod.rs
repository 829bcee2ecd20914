//! The modules of the `launcher` program.

pub mod args;
pub mod compare;
pub mod embedded;
pub mod info;
pub mod merge;
pub mod modes;
pub mod outdir;
pub mod output;
pub mod params;
pub mod plot;
pub mod report;
pub mod say;
pub mod shortest;
pub mod simulate;
pub mod study;
pub mod table;
pub mod toml_file;

use std::path::Path;

use anyhow::{bail, Context, Result};
use launcher::core::Model;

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

/// The model a command names: the spec file `spec` derived in-process if
/// it is given (its errors as `file:line:col: message`; a note on stderr
/// if some function runs on the interpreter although native code was
/// asked for, as far as that is known when the spec is loaded: a machine
/// without native code, or with `LAUNCHER_TAPE=jit` a function of a
/// launch that did not compile), else the built-in model `name` (an
/// unknown name gets the closest known one and the list).
pub fn open_model(name: &str, spec: Option<&Path>) -> Result<Model> {
    if let Some(path) = spec {
        let (model, notes) = launcher::spec_model::load_with_notes(path)?;
        for n in notes {
            eprintln!("{n}");
        }
        if let Some(note) = launcher::spec_model::compiled(&model).and_then(|c| c.note()) {
            eprintln!("note: {note}");
        }
        return Ok(model);
    }
    find_spec(name)?;
    launcher::models::open(name)
        .with_context(|| format!("model `{name}` is not compiled into this program"))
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
        Some(Command::Merge(a)) => merge::merge(&a),
        Some(Command::Report(a)) => report::report(&a),
    }
}
