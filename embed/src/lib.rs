//! What the forms other tools take share, and the library does not hold:
//! the C interface (`launcher-capi`), the Python module (`launcher-py`)
//! and the FMI 3.0 FMU (`launcher-fmu`).
//!
//! Each of them works on the library's one [`Model`] and runs the one
//! launch scenario, [`launcher::scenario`]; nothing here wraps a model or
//! integrates. What is here:
//!
//! * opening a model: a built-in one by name ([`builtin`]), a spec derived
//!   in-process from its text or its file ([`from_source`], [`load`]), or
//!   either from one string ([`open`]), with errors that list what exists;
//!   and, before a door frees one, [`finish_background`];
//! * [`eval`]: the model's evaluations with every length checked first, so
//!   that a caller's buffer of the wrong size is an [`Error`], never a
//!   panic;
//! * [`launch`]: the scenario with its rows kept in memory, bounded: a run
//!   whose output grid would need more rows than the caller allows is
//!   refused before anything runs ([`launcher::scenario::Scenario::check_rows`]);
//! * [`Error`] and its [`ErrorKind`], which each door turns into its own
//!   form (a status code, a Python exception, an FMI status).
//!
//! ```
//! use launcher::scenario::{report, Scenario};
//!
//! let mut m = launcher_embed::open("launcher").unwrap();
//! m.set_param("b_cil", 2e5).unwrap();
//! let e = launcher_embed::Error::from(m.set_param("m_r", -66.0).unwrap_err());
//! assert!(e.to_string().contains("must be positive"), "{e}");
//! assert_eq!(e.kind(), launcher_embed::ErrorKind::Invalid);
//!
//! let l = launcher_embed::launch(&mut m, &Scenario::default(), 100_000).unwrap();
//! let r = report::report(&l.run); // what `launcher simulate` writes as summary.json
//! assert_eq!(r.exit.unwrap().event, "exit");
//! assert_eq!(l.rows.len(), r.run.rows);
//! ```

#![warn(missing_docs)]

pub mod eval;

use std::path::Path;

use launcher::core::{Model, ModelInfo, ParamError};
use launcher::scenario::rows::Rows;
use launcher::scenario::{self, Run, Scenario, ScenarioError};

/// Everything that can go wrong when a door opens, evaluates or launches a
/// model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// No built-in model of that name.
    #[error("unknown model `{name}` (known models: {known}; or give the path of a spec file)")]
    UnknownModel {
        /// The name asked for.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A parameter that the model does not have, or a value it refuses
    /// (the declared bound and the spec's file:line named).
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The model has no phase of that name.
    #[error("unknown phase `{name}` of model `{model}` (the model has: {known})")]
    UnknownPhase {
        /// The name asked for.
        name: String,
        /// The model's name.
        model: String,
        /// The model's phases, comma-separated.
        known: String,
    },
    /// The run has no series (coordinate, rate or output) of that name.
    #[error(
        "unknown series `{name}` (coordinates: {coordinates}; rates: der(NAME) of a \
         coordinate; outputs: {outputs})"
    )]
    UnknownSeries {
        /// The name asked for.
        name: String,
        /// The coordinate names, comma-separated.
        coordinates: String,
        /// The output names, comma-separated.
        outputs: String,
    },
    /// A buffer of the wrong length.
    #[error("`{what}` has {got} values, expected {expected}")]
    Length {
        /// Which argument.
        what: &'static str,
        /// Length needed.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A value outside what is accepted.
    #[error("invalid {what} = {value}: expected {expected}")]
    Invalid {
        /// Which argument or option.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: String,
    },
    /// A spec that could not be read or derived: every error of the text,
    /// each as `file:line:col: message`.
    #[error("{0}")]
    Spec(String),
    /// The launch scenario refused its options or failed.
    #[error(transparent)]
    Scenario(ScenarioError),
    /// The run made more rows than allowed (the grid's and two at each
    /// event) and was stopped.
    #[error(
        "the run made more than the {max_rows} rows allowed (the output grid's and two at \
         each event) and was stopped at t = {t} s; allow more rows or choose a larger output \
         interval"
    )]
    TooManyRows {
        /// The rows allowed.
        max_rows: usize,
        /// Where the run was stopped \[s\].
        t: f64,
    },
    /// Evaluating the model or finding its equilibrium failed (a NaN, a
    /// singular mass matrix, no convergence).
    #[error("{0}")]
    Numeric(String),
    /// The memory that `what` needs could not be had (the process's limit,
    /// or the machine's): refused, where a plain allocation would abort
    /// the host.
    #[error("out of memory: {what}: {bytes} bytes more could not be had; {advice}")]
    OutOfMemory {
        /// What needed the memory.
        what: String,
        /// Bytes asked for.
        bytes: usize,
        /// What to do about it.
        advice: &'static str,
    },
}

/// What kind of error an [`Error`] is, for a door that reports kinds
/// (C status codes, Python exception classes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// No model, parameter, phase or series of that name.
    UnknownName,
    /// A buffer of the wrong length.
    Length,
    /// A value out of range (a parameter's bound, an option), a spec that
    /// does not derive.
    Invalid,
    /// The equilibrium, an evaluation or the integration failed.
    Numeric,
    /// Memory could not be had.
    Memory,
}

impl From<ScenarioError> for Error {
    fn from(e: ScenarioError) -> Self {
        match e {
            ScenarioError::Param(p) => Error::Param(p),
            e => Error::Scenario(e),
        }
    }
}

impl Error {
    /// The kind of the error.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::UnknownModel { .. }
            | Error::UnknownPhase { .. }
            | Error::UnknownSeries { .. }
            | Error::Param(ParamError::Unknown { .. }) => ErrorKind::UnknownName,
            Error::Length { .. } => ErrorKind::Length,
            Error::Param(_)
            | Error::Invalid { .. }
            | Error::Spec(_)
            | Error::TooManyRows { .. } => ErrorKind::Invalid,
            Error::Scenario(s) => match s {
                ScenarioError::Param(ParamError::Unknown { .. }) => ErrorKind::UnknownName,
                ScenarioError::Launch(_) => ErrorKind::Numeric,
                _ => ErrorKind::Invalid,
            },
            Error::Numeric(_) => ErrorKind::Numeric,
            Error::OutOfMemory { .. } => ErrorKind::Memory,
        }
    }
}

/// Names of the built-in models (generated from `model-spec/`).
pub fn builtin_names() -> &'static [&'static str] {
    &launcher::models::NAMES
}

/// A fresh built-in model called `name`, with its default parameters, in
/// its first phase.
pub fn builtin(name: &str) -> Result<Model, Error> {
    launcher::models::open(name).ok_or_else(|| Error::UnknownModel {
        name: name.to_string(),
        known: builtin_names().join(", "),
    })
}

/// The model of the spec `text`, derived in-process and evaluated on its
/// tapes (bit for bit what the generated code of the same spec computes),
/// with its default parameters, in its first phase. `label` names the text
/// in errors and in the messages of refused parameter values, and its file
/// stem is the model's name unless the spec sets `[model] name`.
/// A text longer than [`MAX_SPEC_BYTES`] is refused before it is read
/// (its derivation's memory grows with it).
pub fn from_source(text: &str, label: &str) -> Result<Model, Error> {
    check_spec_size(text.len() as u64, label)?;
    launcher::spec_model::from_source(text, label).map_err(|e| Error::Spec(e.to_string()))
}

/// The model of the spec file at `path` (see [`from_source`]).
pub fn load(path: &Path) -> Result<Model, Error> {
    if let Ok(m) = std::fs::metadata(path) {
        check_spec_size(m.len(), &path.display().to_string())?;
    }
    launcher::spec_model::load(path).map_err(|e| Error::Spec(e.to_string()))
}

/// Waits until no thread works on behalf of `model`: the native code of a
/// spec model is compiled by a background thread
/// ([`launcher::spec_model::Compiled::join_background`]), which runs the
/// library's code. A door whose library the host may unload once its
/// models are freed (the C interface, the FMU) calls this before freeing
/// one, so that no thread of the library runs after the last free. Returns
/// at once for a built-in model, on another engine, or once the
/// compilation has ended.
pub fn finish_background(model: &Model) {
    if let Some(c) = launcher::spec_model::compiled(model) {
        c.join_background();
    }
}

/// Most bytes of a spec a door derives: the shipped specs have 18 KB at
/// most, and a derivation takes memory in proportion to its text, so that
/// a caller's text of any length cannot take the host's memory.
pub const MAX_SPEC_BYTES: u64 = 64 << 20;

fn check_spec_size(bytes: u64, label: &str) -> Result<(), Error> {
    if bytes > MAX_SPEC_BYTES {
        return Err(Error::Spec(format!(
            "{label}: the spec has {bytes} bytes, more than the {MAX_SPEC_BYTES} a spec may have"
        )));
    }
    Ok(())
}

/// Whether `name` is meant as the path of a spec file rather than the name
/// of a built-in model: it ends in `.toml` or holds a path separator.
pub fn is_spec_path(name: &str) -> bool {
    name.ends_with(".toml") || name.contains('/') || name.contains(std::path::MAIN_SEPARATOR)
}

/// The built-in model `name`, or the model of the spec file `name` if it
/// is a path ([`is_spec_path`]).
pub fn open(name: &str) -> Result<Model, Error> {
    if is_spec_path(name) {
        load(Path::new(name))
    } else {
        builtin(name)
    }
}

/// A launch with its rows: the scenario's run (summary, peaks, events,
/// everything the report holds) and every row it made.
#[derive(Debug, Clone)]
pub struct Launch {
    /// What the scenario keeps of the run ([`launcher::scenario::report`]
    /// makes the document of `summary.json` from it).
    pub run: Run,
    /// Every row, flattened.
    pub rows: Rows,
}

/// Most rows a door keeps of a launch unless its caller says otherwise:
/// for the launcher (31 numbers a row) about 250 MB.
pub const DEFAULT_MAX_ROWS: usize = 1_000_000;

/// Runs the launch scenario `sc` on `model` ([`scenario::run`]), keeping
/// every row in memory, at most `max_rows` of them: a run whose output grid
/// alone would make more is refused before anything runs
/// ([`Scenario::check_rows`]); one whose event rows take it over the bound
/// is stopped there ([`Error::TooManyRows`]); one the process has no
/// memory for is stopped where the memory ran out ([`Error::OutOfMemory`],
/// never an abort). The model is left in the phase the run ended in.
pub fn launch(model: &mut Model, sc: &Scenario, max_rows: usize) -> Result<Launch, Error> {
    sc.validate()?;
    sc.check_rows(model.info(), max_rows)?;
    let mut rows = Rows::new(model.shared_info().clone(), max_rows);
    let run = scenario::run(model, sc, &mut rows)?;
    let t = rows.times.last().copied().unwrap_or(0.0);
    if rows.out_of_memory {
        let (len, bytes, row) = (rows.len(), rows.bytes(), rows.row_bytes());
        // The rows go first: the message needs a little memory.
        drop(rows);
        return Err(Error::OutOfMemory {
            what: format!("the run was stopped at t = {t} s after {len} rows ({bytes} bytes)"),
            bytes: bytes.max(row),
            advice: "allow fewer rows (max_rows) or choose a larger output interval",
        });
    }
    if rows.overflowed {
        return Err(Error::TooManyRows { max_rows, t });
    }
    Ok(Launch { run, rows })
}

/// The series `name` of `rows` of a model described by `info`: a
/// coordinate (raw), `der(NAME)` for a rate, or an output.
/// Its memory is asked for first ([`Error::OutOfMemory`] when there is
/// none).
pub fn series(rows: &Rows, info: &ModelInfo, name: &str) -> Result<Vec<f64>, Error> {
    let series = rows.try_series(name).ok_or_else(|| {
        let list = |v: Vec<&str>| v.join(", ");
        Error::UnknownSeries {
            name: name.to_string(),
            coordinates: list(info.coordinates.iter().map(|c| c.name.as_str()).collect()),
            outputs: list(info.outputs.iter().map(|o| o.name.as_str()).collect()),
        }
    })?;
    series.map_err(|_| {
        out_of_memory(
            format!("the series `{name}` of {} rows", rows.len()),
            rows.len(),
        )
    })
}

/// The error of `len` values of `what` that memory could not be had for.
pub fn out_of_memory(what: String, len: usize) -> Error {
    Error::OutOfMemory {
        what,
        bytes: len.saturating_mul(std::mem::size_of::<f64>()),
        advice: "free memory or run with fewer rows",
    }
}
