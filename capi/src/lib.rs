//! C interface to the generated models and the launch scenario.
//!
//! Built as `liblauncher_capi.so` (cdylib) and `liblauncher_capi.a`
//! (staticlib); the header is `capi/include/launcher.h`. A model is an
//! opaque `launcher_model *` with `n` coordinates known at run time; every
//! function returns a status (`LAUNCHER_OK` or an error code) and, on
//! error, leaves a message for `launcher_last_error()` on the calling
//! thread. No panic crosses the boundary and every pointer argument is
//! checked for null.
//!
//! This file holds the types and the safe implementations; `ffi.rs` holds
//! the exported functions, the only place with `unsafe` (pointers to
//! references and slices).

#![warn(missing_docs)]

mod ffi;

use std::cell::RefCell;
use std::ffi::{c_char, c_int, CString};

use launcher_embed::{DynModel, Error, Launch, LaunchOptions};

/// Success.
pub const LAUNCHER_OK: c_int = 0;
/// A pointer argument was null.
pub const LAUNCHER_ERR_NULL: c_int = 1;
/// No model, parameter, phase or series of that name.
pub const LAUNCHER_ERR_UNKNOWN_NAME: c_int = 2;
/// An array of the wrong length, or an index out of range.
pub const LAUNCHER_ERR_LENGTH: c_int = 3;
/// A value out of range, or a string that is not UTF-8.
pub const LAUNCHER_ERR_INVALID: c_int = 4;
/// The equilibrium, an evaluation or the integration failed.
pub const LAUNCHER_ERR_NUMERIC: c_int = 5;
/// An internal error (a panic, caught at the boundary).
pub const LAUNCHER_ERR_INTERNAL: c_int = 6;

/// What `launcher_model_name_of` names.
pub const LAUNCHER_COORDINATE: c_int = 0;
/// Outputs.
pub const LAUNCHER_OUTPUT: c_int = 1;
/// Parameters.
pub const LAUNCHER_PARAMETER: c_int = 2;
/// Phases.
pub const LAUNCHER_PHASE: c_int = 3;
/// Events.
pub const LAUNCHER_EVENT: c_int = 4;

/// Sizes of a model.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LauncherSizes {
    /// Generalized coordinates `n`.
    pub n_coordinates: usize,
    /// Outputs.
    pub n_outputs: usize,
    /// Parameters.
    pub n_parameters: usize,
    /// Phases.
    pub n_phases: usize,
    /// Events.
    pub n_events: usize,
}

/// Options of `launcher_launch` (see `launcher_launch_options_default`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LauncherLaunchOptions {
    /// Relative tolerance of Dormand-Prince 5(4).
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Interval of the output rows \[s\].
    pub output_dt: f64,
    /// Time run after entering the last phase \[s\].
    pub free_time: f64,
    /// Longest wait for the last phase \[s\].
    pub max_time: f64,
}

impl From<LaunchOptions> for LauncherLaunchOptions {
    fn from(o: LaunchOptions) -> Self {
        Self {
            rtol: o.rtol,
            atol: o.atol,
            output_dt: o.output_dt,
            free_time: o.free_time,
            max_time: o.max_time,
        }
    }
}

impl From<LauncherLaunchOptions> for LaunchOptions {
    fn from(o: LauncherLaunchOptions) -> Self {
        Self {
            rtol: o.rtol,
            atol: o.atol,
            output_dt: o.output_dt,
            free_time: o.free_time,
            max_time: o.max_time,
        }
    }
}

/// The summary of a run.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LauncherSummary {
    /// End time \[s\].
    pub t_end: f64,
    /// Time the model entered its last phase \[s\] (NaN if it did not).
    pub t_transition: f64,
    /// Index of the event that entered it (`SIZE_MAX` if none).
    pub transition_event: usize,
    /// Rows recorded.
    pub n_rows: usize,
    /// Events that fired.
    pub n_events: usize,
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected_steps: usize,
    /// Evaluations of `A` and `S`.
    pub rhs_evaluations: usize,
}

/// Extremes of one series of a run.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LauncherPeak {
    /// The value subtracted (the value at rest, or 0).
    pub rest: f64,
    /// Largest absolute value.
    pub peak_abs: f64,
    /// Its time \[s\].
    pub t_peak: f64,
    /// Smallest value.
    pub min: f64,
    /// Its time \[s\].
    pub t_min: f64,
    /// Largest value.
    pub max: f64,
    /// Its time \[s\].
    pub t_max: f64,
}

/// An event that fired during a run.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LauncherEvent {
    /// Name (valid as long as the run).
    pub name: *const c_char,
    /// Index in the model's events.
    pub index: usize,
    /// Time \[s\].
    pub t: f64,
    /// Phase before.
    pub phase_before: usize,
    /// Phase after.
    pub phase_after: usize,
}

/// An instance of a model (`launcher_model` in C).
pub struct LauncherModel {
    inner: Box<dyn DynModel>,
    /// NUL-terminated names, per kind, for `launcher_model_name_of`.
    names: [Vec<CString>; 5],
}

/// The result of a launch (`launcher_run` in C).
pub struct LauncherRun {
    launch: Launch,
    event_names: Vec<CString>,
}

/// An error: its status code and message.
#[derive(Debug, Clone, PartialEq)]
pub struct CError {
    /// Status code.
    pub code: c_int,
    /// Message for `launcher_last_error`.
    pub message: String,
}

impl CError {
    fn new(code: c_int, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
}

impl From<Error> for CError {
    fn from(e: Error) -> Self {
        let code = match e {
            Error::UnknownModel { .. }
            | Error::UnknownParameter { .. }
            | Error::UnknownSeries { .. } => LAUNCHER_ERR_UNKNOWN_NAME,
            Error::Length { .. } => LAUNCHER_ERR_LENGTH,
            Error::Invalid { .. } | Error::Spec(_) => LAUNCHER_ERR_INVALID,
            Error::Equilibrium { .. } | Error::Numeric(_) => LAUNCHER_ERR_NUMERIC,
        };
        Self::new(code, e.to_string())
    }
}

/// Result of the safe implementations.
pub type CResult<T> = Result<T, CError>;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// Records `message` as the last error of this thread.
fn set_last_error(message: &str) {
    let c = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// The last error of this thread (empty if none); valid until the next
/// failing call on this thread.
fn last_error_ptr() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

fn c_names<'a>(names: impl Iterator<Item = &'a str>) -> Vec<CString> {
    names
        .map(|n| CString::new(n.replace('\0', " ")).unwrap_or_default())
        .collect()
}

/// Names of the built-in models, NUL-terminated.
fn model_names() -> &'static [CString] {
    static NAMES: std::sync::OnceLock<Vec<CString>> = std::sync::OnceLock::new();
    NAMES.get_or_init(|| c_names(launcher_embed::builtin_names().iter().copied()))
}

impl LauncherModel {
    fn new(name: &str) -> CResult<Self> {
        Ok(Self::of(launcher_embed::builtin(name)?))
    }

    /// The spec `text` derived in-process (`label` names it in errors).
    fn from_spec(text: &str, label: &str) -> CResult<Self> {
        Ok(Self::of(launcher_embed::spec::from_source(text, label)?))
    }

    fn of(inner: Box<dyn launcher_embed::DynModel>) -> Self {
        let info = inner.info();
        let names = [
            c_names(info.coordinates.iter().map(|c| c.name)),
            c_names(info.outputs.iter().map(|o| o.name)),
            c_names(info.params.iter().map(|p| p.name)),
            c_names(info.phases.iter().map(|p| p.name)),
            c_names(info.events.iter().map(|e| e.name)),
        ];
        Self { inner, names }
    }

    fn sizes(&self) -> LauncherSizes {
        let info = self.inner.info();
        LauncherSizes {
            n_coordinates: self.inner.n(),
            n_outputs: info.outputs.len(),
            n_parameters: info.params.len(),
            n_phases: info.phases.len(),
            n_events: info.events.len(),
        }
    }

    fn name_of(&self, kind: c_int, index: usize) -> CResult<*const c_char> {
        let list = usize::try_from(kind)
            .ok()
            .and_then(|k| self.names.get(k))
            .ok_or_else(|| CError::new(LAUNCHER_ERR_INVALID, format!("unknown kind {kind}")))?;
        list.get(index).map(|c| c.as_ptr()).ok_or_else(|| {
            CError::new(
                LAUNCHER_ERR_LENGTH,
                format!("index {index} out of range (there are {})", list.len()),
            )
        })
    }

    fn param(&self, name: &str) -> CResult<f64> {
        self.inner.param(name).ok_or_else(|| {
            let info = self.inner.info();
            Error::UnknownParameter {
                model: info.name,
                name: name.to_string(),
                known: info
                    .params
                    .iter()
                    .map(|p| p.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            }
            .into()
        })
    }

    fn check_n(&self, n: usize) -> CResult<()> {
        if n == self.inner.n() {
            Ok(())
        } else {
            Err(Error::Length {
                what: "n",
                expected: self.inner.n(),
                got: n,
            }
            .into())
        }
    }
}

impl LauncherRun {
    fn new(launch: Launch) -> Self {
        let event_names = c_names(launch.events.iter().map(|e| e.name));
        Self {
            launch,
            event_names,
        }
    }

    fn summary(&self) -> LauncherSummary {
        let l = &self.launch;
        let tr = l.transition_event();
        LauncherSummary {
            t_end: l.t_end,
            t_transition: tr.map_or(f64::NAN, |e| e.t),
            transition_event: tr.map_or(usize::MAX, |e| e.index),
            n_rows: l.rows(),
            n_events: l.events.len(),
            steps: l.stats.steps,
            rejected_steps: l.stats.rejected_steps,
            rhs_evaluations: l.stats.rhs_evaluations,
        }
    }

    fn event(&self, index: usize) -> CResult<LauncherEvent> {
        let e = self.launch.events.get(index).ok_or_else(|| {
            CError::new(
                LAUNCHER_ERR_LENGTH,
                format!(
                    "event {index} out of range ({} fired)",
                    self.launch.events.len()
                ),
            )
        })?;
        Ok(LauncherEvent {
            name: self.event_names[index].as_ptr(),
            index: e.index,
            t: e.t,
            phase_before: e.phase_before,
            phase_after: e.phase_after,
        })
    }

    /// Extremes of the series `name` (a coordinate, `der(NAME)`, or an
    /// output); with `from_rest`, coordinates and outputs are measured from
    /// their values at rest.
    fn peak(&self, name: &str, from_rest: bool) -> CResult<LauncherPeak> {
        let l = &self.launch;
        let info = l.info;
        let peaks = l.peaks();
        let p = if let Some(i) = info.coordinate_index(name) {
            if from_rest {
                peaks.coordinates_from_rest[i]
            } else {
                let mut p = peaks.coordinates_from_rest[i];
                // Undo the reference: extremes of the raw coordinate.
                let r = p.rest;
                p.min += r;
                p.max += r;
                p.rest = 0.0;
                if p.max.abs() >= p.min.abs() {
                    p.peak_abs = p.max.abs();
                    p.t_peak = p.t_max;
                } else {
                    p.peak_abs = p.min.abs();
                    p.t_peak = p.t_min;
                }
                p
            }
        } else if let Some(j) = info.output_index(name) {
            if from_rest {
                peaks.outputs_from_rest[j]
            } else {
                peaks.outputs[j]
            }
        } else if let Some(i) = name
            .strip_prefix("der(")
            .and_then(|s| s.strip_suffix(')'))
            .and_then(|c| info.coordinate_index(c))
        {
            peaks.rates[i]
        } else {
            return Err(l.series(name).err().map_or_else(
                || CError::new(LAUNCHER_ERR_UNKNOWN_NAME, name),
                CError::from,
            ));
        };
        Ok(LauncherPeak {
            rest: p.rest,
            peak_abs: p.peak_abs,
            t_peak: p.t_peak,
            min: p.min,
            t_min: p.t_min,
            max: p.max,
            t_max: p.t_max,
        })
    }
}

/// Copies `src` into `dst`, which must be as long.
fn copy_exact(what: &'static str, dst: &mut [f64], src: &[f64]) -> CResult<()> {
    if dst.len() != src.len() {
        return Err(Error::Length {
            what,
            expected: src.len(),
            got: dst.len(),
        }
        .into());
    }
    dst.copy_from_slice(src);
    Ok(())
}
