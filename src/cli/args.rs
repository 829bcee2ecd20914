//! The command line: subcommands, options and the checks of single values.
//!
//! Values that can be checked on their own (numbers, `NAME=VALUE`) are
//! checked here by clap value parsers, so a bad value is a usage error
//! (exit code 2) that names the option. Checks that need the model (known
//! parameter names) happen when the command runs.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Launch dynamics of a rocket launcher on a vehicle (and the other models
/// in `model-spec/`): simulate, list the derived equations, the models and
/// their parameters, verify a model. Without a subcommand, runs `simulate`.
#[derive(Debug, Parser)]
#[command(name = "launcher", version, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// What to do (default: `simulate`).
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Options of `simulate`, for the run without a subcommand.
    #[command(flatten)]
    pub simulate: SimulateArgs,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Launch from rest: static equilibrium, integration with events, CSV,
    /// JSON and SVG plots, and a table of the results.
    Simulate(SimulateArgs),
    /// Print the derived equations (T, V, R, Q, A, S of every phase).
    Equations(EquationsArgs),
    /// List the models with their coordinates, phases, events and outputs.
    Models(ModelsArgs),
    /// List the parameters of a model with defaults, units and descriptions.
    Params(ParamsArgs),
    /// Check a model against its own derivation at random states: A
    /// symmetric and positive definite, generated code equal to the CAS
    /// interpreter, Jacobians equal to differences, the energy balance, and
    /// non-negative dissipation. Exits non-zero when a check fails.
    Verify(VerifyArgs),
}

/// Options of `verify`.
#[derive(Debug, Clone, Args)]
pub struct VerifyArgs {
    /// Built-in model to verify (default: every built-in model).
    #[arg(long, conflicts_with = "spec")]
    pub model: Option<String>,
    /// A spec file to verify on the model derived from it in-process (no
    /// generated code: every check but the generated code against its
    /// tapes).
    #[arg(long, value_name = "FILE.toml")]
    pub spec: Option<PathBuf>,
    /// Random states per phase.
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..))]
    pub samples: u64,
    /// Seed of the random states.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also sample the parameters that declare a `range` in the spec.
    #[arg(long)]
    pub sample_params: bool,
}

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Classical RK4 with a fixed step (`--step`, default 1e-5 s).
    Rk4,
    /// Adaptive Dormand-Prince 5(4) with dense output (`--rtol`, `--atol`).
    Dopri5,
}

/// Options of `simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// Model to run (see `launcher models`).
    #[arg(long, default_value = "launcher")]
    pub model: String,
    /// Set a parameter, `NAME=VALUE` (repeatable; applied after --params,
    /// later ones win).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set: Vec<Assignment>,
    /// TOML file of parameters: a flat table `name = number`.
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Stop at this absolute time [s] (instead of --free-time).
    #[arg(long, value_name = "SECONDS", conflicts_with = "free_time",
          allow_hyphen_values = true, value_parser = positive)]
    pub t_end: Option<f64>,
    /// Time [s] to run on after the model enters its last phase (for the
    /// launcher: free oscillation after the rocket has left the ramp); for
    /// models without phase changes, the run length. Default 1.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true,
          value_parser = non_negative)]
    pub free_time: Option<f64>,
    /// Longest time [s] to wait for the last phase before giving up on it.
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0,
          allow_hyphen_values = true, value_parser = positive)]
    pub max_time: f64,
    /// Integration method.
    #[arg(long, value_enum, default_value_t = Method::Dopri5)]
    pub integrator: Method,
    /// Fixed step of rk4 [s] (default 1e-5).
    #[arg(long, value_name = "H", allow_hyphen_values = true, value_parser = positive)]
    pub step: Option<f64>,
    /// Relative tolerance of dopri5 (default 1e-9).
    #[arg(long, value_name = "R", allow_hyphen_values = true, value_parser = positive)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of dopri5 (default 1e-12).
    #[arg(long, value_name = "A", allow_hyphen_values = true, value_parser = positive)]
    pub atol: Option<f64>,
    /// Interval of the output rows [s] (dense output; event rows come on top).
    #[arg(long, value_name = "DT", default_value_t = 1e-3,
          allow_hyphen_values = true, value_parser = positive)]
    pub output_dt: f64,
    /// Output folder (replaced as a whole when the run succeeds).
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Do not write the SVG plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Do not print the table of results.
    #[arg(long)]
    pub quiet: bool,
}

/// Options of `equations`.
#[derive(Debug, Clone, Args)]
pub struct EquationsArgs {
    /// Embedded model (see `launcher models`); default `launcher`.
    #[arg(long, conflicts_with = "spec")]
    pub model: Option<String>,
    /// A spec file to derive instead of an embedded model.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Infix)]
    pub format: Format,
    /// Print every expression in full instead of sharing subexpressions.
    #[arg(long)]
    pub no_cse: bool,
    /// Also print the operation counts of every generated function.
    #[arg(long)]
    pub stats: bool,
}

/// Format of `equations`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// `name = expression`, one per line, SymPy-parseable.
    Infix,
    /// LaTeX lines.
    Latex,
}

/// Options of `params`.
#[derive(Debug, Clone, Args)]
pub struct ParamsArgs {
    /// Model whose parameters to list.
    #[arg(long, default_value = "launcher", conflicts_with = "spec")]
    pub model: String,
    /// A spec file whose parameters to list (derived in-process).
    #[arg(long, value_name = "FILE.toml")]
    pub spec: Option<PathBuf>,
}

/// Options of `models`.
#[derive(Debug, Clone, Args)]
pub struct ModelsArgs {
    /// A spec file to describe instead of the built-in models (derived
    /// in-process).
    #[arg(long, value_name = "FILE.toml")]
    pub spec: Option<PathBuf>,
}

/// A `--set NAME=VALUE` with a finite value.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// Parameter name, as written.
    pub name: String,
    /// The value.
    pub value: f64,
}

/// Parses `NAME=VALUE` with a finite number as the value.
pub fn parse_assignment(s: &str) -> Result<Assignment, String> {
    let Some((name, value)) = s.split_once('=') else {
        return Err(format!("expected NAME=VALUE, found `{s}` (no `=`)"));
    };
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("expected NAME=VALUE, found `{s}` (no name)"));
    }
    let value = parse_finite(value.trim()).map_err(|e| format!("parameter `{name}`: {e}"))?;
    Ok(Assignment {
        name: name.to_string(),
        value,
    })
}

/// A finite number, or a message saying why `s` is not one.
pub fn parse_finite(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("`{s}` is not a finite number")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// A finite number `> 0`.
fn positive(s: &str) -> Result<f64, String> {
    let v = parse_finite(s.trim())?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be > 0, got {v}"))
    }
}

/// A finite number `>= 0`.
fn non_negative(s: &str) -> Result<f64, String> {
    let v = parse_finite(s.trim())?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("must be >= 0, got {v}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments() {
        let a = parse_assignment("c_11=2e6").unwrap();
        assert_eq!((a.name.as_str(), a.value), ("c_11", 2e6));
        assert!(parse_assignment("c_11").unwrap_err().contains("no `=`"));
        assert!(parse_assignment("c_11=abc")
            .unwrap_err()
            .contains("not a number"));
        assert!(parse_assignment("c_11=inf").unwrap_err().contains("finite"));
        assert!(parse_assignment("=1").unwrap_err().contains("no name"));
        assert!(positive("0").is_err());
        assert!(non_negative("-1").is_err());
        assert_eq!(non_negative("0").unwrap(), 0.0);
    }

    #[test]
    fn cli_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
