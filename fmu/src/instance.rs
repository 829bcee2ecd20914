//! One FMU instance: the FMI 3.0 state machine over a [`DynModel`], in safe
//! Rust. `ffi.rs` turns the C calls into calls of these methods.
//!
//! # Model Exchange
//!
//! The continuous states are `x = (q, q')`, their derivatives `(q', q'')`
//! with `q''` from `A q'' = S`. The event indicators are the model's event
//! functions. In Event Mode, [`Instance::update_discrete_states`] applies
//! what the runtime's stepper applies after an event: every event watched
//! in the current phase whose function crossed zero in its direction since
//! the last event update switches the phase to its target, and the rates
//! of the coordinates frozen in the new phase are set to zero. A crossing
//! needs a value strictly on the old side at the last update, so the same
//! zero does not fire twice (as in `launcher_core::events`). A terminal
//! event ends the run.
//!
//! # Co-Simulation
//!
//! [`Instance::do_step`] integrates with the runtime's Dormand-Prince 5(4)
//! and its event location, the same integrator as `launcher simulate`.
//!
//! # The end of the launch
//!
//! With `launch.stop_after_free_time` (default true), the FMU asks the
//! importer to end the run `launch.free_time` after the model enters its
//! last phase (`terminateSimulation`), as the launch scenario of
//! `launcher simulate` does; in Model Exchange through a time event.

use launcher_core::events::{crossed, is_watched};
use launcher_embed::launch::final_phase;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use launcher::spec_model::{self, Compiled};
use launcher_embed::{builtin, spec, AdvanceOptions, AdvanceStop, DynModel};

use crate::vars::{nominal, Kind, Layout, DEFAULT_FREE_TIME};

/// FMI status codes (`fmi3Status`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Status {
    /// `fmi3OK`.
    Ok = 0,
    /// `fmi3Warning`.
    Warning = 1,
    /// `fmi3Discard`.
    Discard = 2,
    /// `fmi3Error`.
    Error = 3,
    /// `fmi3Fatal`.
    Fatal = 4,
}

/// A failed call: its status and the message for the log.
#[derive(Debug, Clone, PartialEq)]
pub struct Fail {
    /// Status returned to the importer.
    pub status: Status,
    /// What went wrong.
    pub message: String,
}

/// Result of an instance method.
pub type Res<T> = Result<T, Fail>;

fn fail<T>(message: impl Into<String>) -> Res<T> {
    Err(Fail {
        status: Status::Error,
        message: message.into(),
    })
}

/// Which interface the instance was created for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    /// Model Exchange.
    ModelExchange,
    /// Co-Simulation.
    CoSimulation,
}

/// The FMI state of an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// After instantiation or reset.
    Instantiated,
    /// Initialization Mode.
    Initialization,
    /// Event Mode (Model Exchange).
    Event,
    /// Continuous-Time Mode (Model Exchange).
    ContinuousTime,
    /// Step Mode (Co-Simulation).
    Step,
    /// After `fmi3Terminate`.
    Terminated,
}

/// What `fmi3UpdateDiscreteStates` reports.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DiscreteUpdate {
    /// Another update is needed at this instant.
    pub discrete_states_need_update: bool,
    /// The FMU asks to end the run.
    pub terminate_simulation: bool,
    /// The nominals of the states changed.
    pub nominals_changed: bool,
    /// The values of the states changed (a transition).
    pub values_changed: bool,
    /// The time of the next time event, if any.
    pub next_event_time: Option<f64>,
    /// Names of the events that fired, for the log.
    pub fired: Vec<&'static str>,
}

/// What `fmi3DoStep` reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    /// The FMU asks to end the run.
    pub terminate_simulation: bool,
    /// The step ended before the communication point.
    pub early_return: bool,
    /// Time reached.
    pub last_successful_time: f64,
}

/// The instantiation token of a model: its name and a hash of everything
/// the description says about it, so that a `modelDescription.xml` written
/// for another version of the model is refused.
pub fn instantiation_token(model: &dyn DynModel) -> String {
    let text = format!("{}:{:?}", env!("CARGO_PKG_VERSION"), model.info());
    format!(
        "{{launcher-fmu/{}/{:016x}}}",
        model.info().name,
        fnv1a(&text)
    )
}

/// The instantiation token of a model derived from the spec `text`: its
/// name and a hash of the description and of the spec text (the equations
/// are in the text, not in the description).
pub fn spec_instantiation_token(model: &dyn DynModel, text: &str) -> String {
    let all = format!("{}:{:?}:{text}", env!("CARGO_PKG_VERSION"), model.info());
    format!(
        "{{launcher-fmu/spec/{}/{:016x}}}",
        model.info().name,
        fnv1a(&all)
    )
}

/// FNV-1a, 64 bits: stable across builds and platforms.
fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Where a spec FMU keeps its spec: `resources/<model>.toml` (the file
/// stem is the model's name, as for the file it was packed from).
pub fn spec_resource(model: &str) -> String {
    format!("{model}.toml")
}

/// The derivations of the spec FMUs instantiated in this process, by
/// token: an instance after the first, and every reset, reuse it.
fn derived() -> &'static Mutex<HashMap<String, Arc<Compiled>>> {
    static DERIVED: OnceLock<Mutex<HashMap<String, Arc<Compiled>>>> = OnceLock::new();
    DERIVED.get_or_init(Default::default)
}

/// A fresh model for `token`: a built-in model, or the spec in the FMU's
/// `resources` folder, derived in-process (once per process).
fn model_for(token: &str, resources: Option<&Path>) -> Res<Box<dyn DynModel>> {
    let Some(rest) = token.strip_prefix("{launcher-fmu/") else {
        return fail(format!(
            "instantiation token `{token}` was not written by launcher-fmu"
        ));
    };
    let Some(rest) = rest.strip_prefix("spec/") else {
        let model_name = rest.split('/').next().unwrap_or_default();
        let model = builtin(model_name).map_err(to_fail)?;
        let expected = instantiation_token(&*model);
        if token != expected {
            return fail(format!(
                "instantiation token `{token}` does not match this binary's model \
                 `{model_name}` ({expected}): the modelDescription.xml was written for \
                 another version of the model"
            ));
        }
        return Ok(model);
    };
    let fresh = |c: &Arc<Compiled>| spec::model(spec_model::DynModel::new(c.clone()));
    if let Some(c) = derived()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get(token)
    {
        return fresh(c).map_err(to_fail);
    }
    let model_name = rest.split('/').next().unwrap_or_default();
    let Some(dir) = resources else {
        return fail(format!(
            "the model `{model_name}` is derived from its spec in the FMU's resources folder, \
             and the importer gave no resource path"
        ));
    };
    let path = dir.join(spec_resource(model_name));
    let text = std::fs::read_to_string(&path).map_err(|e| Fail {
        status: Status::Error,
        message: format!("cannot read the spec {}: {e}", path.display()),
    })?;
    let label = format!("resources/{}", spec_resource(model_name));
    let loaded = spec_model::from_source(&text, &label).map_err(|e| Fail {
        status: Status::Error,
        message: e.to_string(),
    })?;
    let compiled = loaded.compiled().clone();
    let model = spec::model(loaded).map_err(to_fail)?;
    let expected = spec_instantiation_token(&*model, &text);
    if token != expected {
        return fail(format!(
            "instantiation token `{token}` does not match the spec {} ({expected}): the \
             modelDescription.xml was written for another spec",
            path.display()
        ));
    }
    derived()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(token.to_string(), compiled);
    Ok(model)
}

/// Default relative tolerance of co-simulation without an importer's
/// tolerance (as `launcher simulate`).
const RTOL: f64 = 1e-9;
/// Default absolute tolerance (as `launcher simulate`).
const ATOL: f64 = 1e-12;
/// Absolute tolerance per relative tolerance when the importer gives one.
const ATOL_PER_RTOL: f64 = 1e-3;

/// One instance.
pub struct Instance {
    /// The instance name given by the importer.
    pub name: String,
    /// The interface it was created for.
    pub interface: Interface,
    /// Whether Co-Simulation may return early.
    pub early_return_allowed: bool,
    mode: Mode,
    model: Box<dyn DynModel>,
    layout: Layout,
    final_phase: Option<usize>,
    time: f64,
    q_start: Vec<f64>,
    qd_start: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    from_rest: bool,
    free_time: f64,
    stop_after_free_time: bool,
    /// `(q'', valid)`, outputs, event values: evaluated when asked for.
    qdd: Vec<f64>,
    qdd_valid: bool,
    out: Vec<f64>,
    out_valid: bool,
    ev: Vec<f64>,
    ev_valid: bool,
    /// Event values at the last event update: the old side of a crossing.
    z_ref: Vec<f64>,
    /// When the FMU ends the run.
    t_stop: Option<f64>,
    /// The importer's relative tolerance.
    tolerance: Option<f64>,
    /// The step Co-Simulation's integrator tries next.
    h_hint: Option<f64>,
    /// Initialization Mode: the initial state needs computing.
    init_pending: bool,
    /// The instantiation token (for a reset).
    token: String,
    /// The FMU's resources folder, if the importer gave it.
    resources: Option<PathBuf>,
}

impl Instance {
    /// A new instance of the built-in model named in `token`, which must be
    /// the token of that model's description.
    pub fn new(name: &str, token: &str, interface: Interface) -> Res<Self> {
        Self::with_resources(name, token, interface, None)
    }

    /// A new instance of the model of `token`: a built-in model, or (for
    /// the token of a spec FMU) the spec in `resources` (the FMU's
    /// resources folder), derived in-process.
    pub fn with_resources(
        name: &str,
        token: &str,
        interface: Interface,
        resources: Option<&Path>,
    ) -> Res<Self> {
        let model = model_for(token, resources)?;
        let info = model.info();
        let layout = Layout::new(info);
        let n = model.n();
        let (mut q0, mut qd0) = (vec![0.0; n], vec![0.0; n]);
        model.initial_state(&mut q0, &mut qd0).map_err(to_fail)?;
        Ok(Self {
            name: name.to_string(),
            interface,
            early_return_allowed: false,
            mode: Mode::Instantiated,
            final_phase: final_phase(info),
            layout,
            time: 0.0,
            q: q0.clone(),
            qd: qd0.clone(),
            q_start: q0,
            qd_start: qd0,
            from_rest: true,
            free_time: DEFAULT_FREE_TIME,
            stop_after_free_time: true,
            qdd: vec![0.0; n],
            qdd_valid: false,
            out: vec![0.0; model.n_outputs()],
            out_valid: false,
            ev: vec![0.0; model.n_events()],
            ev_valid: false,
            z_ref: vec![0.0; model.n_events()],
            t_stop: None,
            tolerance: None,
            h_hint: None,
            init_pending: false,
            model,
            token: token.to_string(),
            resources: resources.map(Path::to_path_buf),
        })
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The model.
    pub fn model(&self) -> &dyn DynModel {
        &*self.model
    }

    fn require(&self, allowed: &[Mode], call: &str) -> Res<()> {
        if allowed.contains(&self.mode) {
            Ok(())
        } else {
            fail(format!("{call} is not allowed in mode {:?}", self.mode))
        }
    }

    fn invalidate(&mut self) {
        self.qdd_valid = false;
        self.out_valid = false;
        self.ev_valid = false;
    }

    fn kind(&self, vr: u32) -> Res<Kind> {
        self.layout
            .kind(vr)
            .map_or_else(|| fail(format!("unknown value reference {vr}")), Ok)
    }

    fn name(&self, kind: Kind) -> String {
        self.layout.name(kind)
    }

    /// In Initialization Mode, the state the run starts in, computed from
    /// the start values before anything is read.
    fn settle(&mut self) -> Res<()> {
        if self.mode == Mode::Initialization && self.init_pending {
            self.initial_state()?;
        }
        Ok(())
    }

    /// The initial state: phase 0, the equilibrium (or the start values),
    /// the start rates with those frozen in phase 0 set to zero.
    fn initial_state(&mut self) -> Res<()> {
        self.init_pending = false;
        self.model.set_phase(0).map_err(to_fail)?;
        self.q.copy_from_slice(&self.q_start);
        if self.from_rest {
            let guess = self.q_start.clone();
            self.model
                .equilibrium(self.time, &guess, &mut self.q)
                .map_err(to_fail)?;
        }
        self.qd.copy_from_slice(&self.qd_start);
        self.zero_frozen_rates();
        self.invalidate();
        Ok(())
    }

    fn zero_frozen_rates(&mut self) {
        let info = self.model.info();
        if let Some(p) = info.phases.get(self.model.phase()) {
            for &i in p.frozen {
                if let Some(r) = self.qd.get_mut(i) {
                    *r = 0.0;
                }
            }
        }
    }

    fn accelerations(&mut self) -> Res<&[f64]> {
        if !self.qdd_valid {
            self.model
                .accelerations(self.time, &self.q, &self.qd, &mut self.qdd)
                .map_err(|e| Fail {
                    status: Status::Error,
                    message: format!("at t = {}: {e}", self.time),
                })?;
            self.qdd_valid = true;
        }
        Ok(&self.qdd)
    }

    fn outputs(&mut self) -> Res<&[f64]> {
        if !self.out_valid {
            self.model
                .outputs(self.time, &self.q, &self.qd, &mut self.out)
                .map_err(to_fail)?;
            self.out_valid = true;
        }
        Ok(&self.out)
    }

    fn event_values(&mut self) -> Res<&[f64]> {
        if !self.ev_valid {
            self.model
                .events(self.time, &self.q, &self.qd, &mut self.ev)
                .map_err(to_fail)?;
            self.ev_valid = true;
        }
        Ok(&self.ev)
    }

    fn check_counts(n_vr: usize, n_values: usize) -> Res<()> {
        if n_vr == n_values {
            Ok(())
        } else {
            fail(format!(
                "{n_vr} value references but {n_values} values (every variable is a scalar)"
            ))
        }
    }

    /// `fmi3GetFloat64`.
    pub fn get_float64(&mut self, vrs: &[u32], values: &mut [f64]) -> Res<()> {
        Self::check_counts(vrs.len(), values.len())?;
        self.settle()?;
        for (vr, v) in vrs.iter().zip(values.iter_mut()) {
            *v = match self.kind(*vr)? {
                Kind::Time => self.time,
                Kind::Param(i) => {
                    let name = self.layout.info.params[i].name;
                    self.model.param(name).unwrap_or(f64::NAN)
                }
                Kind::FreeTime => self.free_time,
                Kind::Q(i) => self.q[i],
                Kind::Qd(i) => self.qd[i],
                Kind::Qdd(i) => self.accelerations()?[i],
                Kind::Output(j) => self.outputs()?[j],
                Kind::Event(k) => self.event_values()?[k],
                k => return fail(format!("{} is not a Float64 variable", self.name(k))),
            };
        }
        Ok(())
    }

    /// `fmi3SetFloat64`: parameters and start values, before the end of
    /// initialization.
    pub fn set_float64(&mut self, vrs: &[u32], values: &[f64]) -> Res<()> {
        Self::check_counts(vrs.len(), values.len())?;
        for (vr, &v) in vrs.iter().zip(values) {
            let kind = self.kind(*vr)?;
            let name = self.name(kind);
            if !matches!(
                kind,
                Kind::Param(_) | Kind::FreeTime | Kind::Q(_) | Kind::Qd(_)
            ) {
                return fail(format!("{name} cannot be set (it is computed)"));
            }
            if !matches!(self.mode, Mode::Instantiated | Mode::Initialization) {
                return fail(format!(
                    "{name} can be set only before fmi3ExitInitializationMode (mode {:?})",
                    self.mode
                ));
            }
            if !v.is_finite() {
                return fail(format!("{name} = {v}: expected a finite number"));
            }
            match kind {
                Kind::Param(i) => {
                    let p = self.layout.info.params[i].name;
                    self.model.set_param(p, v).map_err(to_fail)?;
                }
                Kind::FreeTime => {
                    if v < 0.0 {
                        return fail(format!("{name} = {v}: expected a time >= 0"));
                    }
                    self.free_time = v;
                }
                Kind::Q(i) => {
                    self.q_start[i] = v;
                    self.q[i] = v;
                }
                Kind::Qd(i) => {
                    self.qd_start[i] = v;
                    self.qd[i] = v;
                }
                _ => unreachable!("checked above"),
            }
            self.init_pending = true;
            self.invalidate();
        }
        Ok(())
    }

    /// `fmi3GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Res<()> {
        Self::check_counts(vrs.len(), values.len())?;
        for (vr, v) in vrs.iter().zip(values.iter_mut()) {
            *v = match self.kind(*vr)? {
                Kind::FromRest => self.from_rest,
                Kind::StopAfterFreeTime => self.stop_after_free_time,
                k => return fail(format!("{} is not a Boolean variable", self.name(k))),
            };
        }
        Ok(())
    }

    /// `fmi3SetBoolean`.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Res<()> {
        Self::check_counts(vrs.len(), values.len())?;
        for (vr, &v) in vrs.iter().zip(values) {
            let kind = self.kind(*vr)?;
            if !matches!(kind, Kind::FromRest | Kind::StopAfterFreeTime) {
                return fail(format!("{} is not a Boolean variable", self.name(kind)));
            }
            self.require(
                &[Mode::Instantiated, Mode::Initialization],
                &format!("setting {}", self.name(kind)),
            )?;
            match kind {
                Kind::FromRest => self.from_rest = v,
                _ => self.stop_after_free_time = v,
            }
            self.init_pending = true;
        }
        Ok(())
    }

    /// `fmi3GetInt64` (the enumeration `phase`).
    pub fn get_int64(&mut self, vrs: &[u32], values: &mut [i64]) -> Res<()> {
        Self::check_counts(vrs.len(), values.len())?;
        self.settle()?;
        for (vr, v) in vrs.iter().zip(values.iter_mut()) {
            *v = match self.kind(*vr)? {
                Kind::Phase => self.model.phase() as i64,
                k => {
                    return fail(format!(
                        "{} is not an Int64 or Enumeration variable",
                        self.name(k)
                    ))
                }
            };
        }
        Ok(())
    }

    /// `fmi3EnterInitializationMode`.
    pub fn enter_initialization_mode(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        _stop_time: Option<f64>,
    ) -> Res<()> {
        self.require(&[Mode::Instantiated], "fmi3EnterInitializationMode")?;
        if !start_time.is_finite() {
            return fail(format!("start time {start_time} is not finite"));
        }
        if let Some(t) = tolerance {
            if !(t.is_finite() && t > 0.0) {
                return fail(format!("tolerance {t}: expected a finite number > 0"));
            }
        }
        self.tolerance = tolerance;
        self.time = start_time;
        self.mode = Mode::Initialization;
        self.init_pending = true;
        self.invalidate();
        Ok(())
    }

    /// `fmi3ExitInitializationMode`: computes the initial state and enters
    /// Event Mode (Model Exchange) or Step Mode (Co-Simulation).
    pub fn exit_initialization_mode(&mut self) -> Res<()> {
        self.require(&[Mode::Initialization], "fmi3ExitInitializationMode")?;
        self.initial_state()?;
        self.z_ref = self.event_values()?.to_vec();
        self.t_stop = match self.final_phase {
            None if self.stop_after_free_time => Some(self.time + self.free_time),
            _ => None,
        };
        self.h_hint = None;
        self.mode = match self.interface {
            Interface::ModelExchange => Mode::Event,
            Interface::CoSimulation => Mode::Step,
        };
        Ok(())
    }

    /// `fmi3EnterEventMode`.
    pub fn enter_event_mode(&mut self) -> Res<()> {
        self.require(&[Mode::ContinuousTime, Mode::Event], "fmi3EnterEventMode")?;
        self.mode = Mode::Event;
        Ok(())
    }

    /// `fmi3EnterContinuousTimeMode`.
    pub fn enter_continuous_time_mode(&mut self) -> Res<()> {
        self.require(&[Mode::Event], "fmi3EnterContinuousTimeMode")?;
        self.mode = Mode::ContinuousTime;
        Ok(())
    }

    /// `fmi3EnterStepMode` (only after Event Mode, which this FMU does not
    /// offer in Co-Simulation).
    pub fn enter_step_mode(&mut self) -> Res<()> {
        self.require(&[Mode::Step], "fmi3EnterStepMode")
    }

    /// `fmi3Terminate`.
    pub fn terminate(&mut self) -> Res<()> {
        self.require(
            &[
                Mode::Event,
                Mode::ContinuousTime,
                Mode::Step,
                Mode::Initialization,
            ],
            "fmi3Terminate",
        )?;
        self.mode = Mode::Terminated;
        Ok(())
    }

    /// `fmi3Reset`: back to the state after instantiation (start values and
    /// parameters to their defaults).
    pub fn reset(&mut self) -> Res<()> {
        let fresh = Self::with_resources(
            &self.name,
            &self.token,
            self.interface,
            self.resources.as_deref(),
        )?;
        let early = self.early_return_allowed;
        *self = fresh;
        self.early_return_allowed = early;
        Ok(())
    }

    /// `fmi3SetTime`.
    pub fn set_time(&mut self, t: f64) -> Res<()> {
        self.require(&[Mode::Event, Mode::ContinuousTime], "fmi3SetTime")?;
        if !t.is_finite() {
            return fail(format!("time {t} is not finite"));
        }
        self.time = t;
        self.invalidate();
        Ok(())
    }

    fn check_states(&self, len: usize) -> Res<()> {
        let nx = 2 * self.model.n();
        if len == nx {
            Ok(())
        } else {
            fail(format!("{len} continuous states given, the model has {nx}"))
        }
    }

    /// Number of continuous states.
    pub fn n_states(&self) -> usize {
        2 * self.model.n()
    }

    /// Number of event indicators.
    pub fn n_event_indicators(&self) -> usize {
        self.model.n_events()
    }

    /// `fmi3SetContinuousStates`.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Res<()> {
        self.require(
            &[Mode::Event, Mode::ContinuousTime],
            "fmi3SetContinuousStates",
        )?;
        self.check_states(x.len())?;
        let n = self.model.n();
        self.q.copy_from_slice(&x[..n]);
        self.qd.copy_from_slice(&x[n..]);
        self.invalidate();
        Ok(())
    }

    /// `fmi3GetContinuousStates`.
    pub fn get_continuous_states(&mut self, x: &mut [f64]) -> Res<()> {
        self.check_states(x.len())?;
        self.settle()?;
        let n = self.model.n();
        x[..n].copy_from_slice(&self.q);
        x[n..].copy_from_slice(&self.qd);
        Ok(())
    }

    /// `fmi3GetContinuousStateDerivatives`: `(q', q'')`.
    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> Res<()> {
        self.check_states(dx.len())?;
        self.settle()?;
        let n = self.model.n();
        dx[..n].copy_from_slice(&self.qd);
        let qdd = self.accelerations()?;
        dx[n..].copy_from_slice(qdd);
        Ok(())
    }

    /// `fmi3GetEventIndicators`.
    pub fn get_event_indicators(&mut self, z: &mut [f64]) -> Res<()> {
        if z.len() != self.model.n_events() {
            return fail(format!(
                "{} event indicators asked for, the model has {}",
                z.len(),
                self.model.n_events()
            ));
        }
        self.settle()?;
        let ev = self.event_values()?;
        z.copy_from_slice(ev);
        Ok(())
    }

    /// `fmi3GetNominalsOfContinuousStates`: the scale of each coordinate and
    /// rate (its sampling range in the spec).
    pub fn get_nominals(&self, x: &mut [f64]) -> Res<()> {
        self.check_states(x.len())?;
        let c = self.layout.info.coordinates;
        let n = c.len();
        for i in 0..n {
            x[i] = nominal(c[i].range);
            x[n + i] = nominal(c[i].rate_range);
        }
        Ok(())
    }

    fn stop_reached(&self) -> bool {
        self.t_stop
            .is_some_and(|ts| self.time >= ts - 4.0 * f64::EPSILON * ts.abs().max(1.0))
    }

    /// `fmi3UpdateDiscreteStates`.
    pub fn update_discrete_states(&mut self) -> Res<DiscreteUpdate> {
        self.require(&[Mode::Event], "fmi3UpdateDiscreteStates")?;
        let info = self.model.info();
        let z = self.event_values()?.to_vec();
        let phase = self.model.phase();
        let fired: Vec<usize> = info
            .events
            .iter()
            .enumerate()
            .filter(|(k, e)| is_watched(e, phase) && crossed(e.direction, self.z_ref[*k], z[*k]))
            .map(|(k, _)| k)
            .collect();
        let mut up = DiscreteUpdate {
            fired: fired.iter().map(|&k| info.events[k].name).collect(),
            ..DiscreteUpdate::default()
        };
        if fired.iter().any(|&k| info.events[k].terminal) {
            up.terminate_simulation = true;
            return Ok(up);
        }
        if !fired.is_empty() {
            for &k in &fired {
                let e = &info.events[k];
                if is_watched(e, self.model.phase()) {
                    if let Some(p) = e.to_phase {
                        self.model.set_phase(p).map_err(to_fail)?;
                    }
                }
            }
            self.zero_frozen_rates();
            self.invalidate();
            up.values_changed = true;
            let now = self.model.phase();
            if now != phase
                && Some(now) == self.final_phase
                && self.stop_after_free_time
                && self.t_stop.is_none()
            {
                self.t_stop = Some(self.time + self.free_time);
            }
        }
        // The reference for the next crossing: the values now, in the new
        // phase.
        self.z_ref = self.event_values()?.to_vec();
        if self.stop_reached() {
            up.terminate_simulation = true;
        } else {
            up.next_event_time = self.t_stop;
        }
        Ok(up)
    }

    /// `fmi3CompletedIntegratorStep`: nothing to do (the event indicators
    /// carry every event).
    pub fn completed_integrator_step(&mut self) -> Res<(bool, bool)> {
        self.require(&[Mode::ContinuousTime], "fmi3CompletedIntegratorStep")?;
        Ok((false, false))
    }

    /// `fmi3DoStep`: integrates from the communication point `t` over `h`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Res<StepResult> {
        self.require(&[Mode::Step], "fmi3DoStep")?;
        if !(h.is_finite() && h >= 0.0) {
            return fail(format!(
                "communication step {h}: expected a finite number >= 0"
            ));
        }
        let slack = 1e-9 * t.abs().max(1.0);
        if (t - self.time).abs() > slack {
            return fail(format!(
                "communication point {t} is not the FMU's time {}",
                self.time
            ));
        }
        let target = self.time + h;
        let mut end = self.t_stop.map_or(target, |ts| ts.min(target));
        let (rtol, atol) = self
            .tolerance
            .map_or((RTOL, ATOL), |r| (r, r * ATOL_PER_RTOL));
        let mut terminal = false;
        while self.time < end {
            let opts = AdvanceOptions {
                rtol,
                atol,
                h_init: self.h_hint,
            };
            let a = self
                .model
                .advance(self.time, &mut self.q, &mut self.qd, end, &opts)
                .map_err(|e| Fail {
                    status: Status::Error,
                    message: format!("at t = {}: {e}", self.time),
                })?;
            self.time = a.t;
            self.h_hint = a.h_next;
            match a.stop {
                AdvanceStop::EndTime => break,
                AdvanceStop::PhaseChange { to, .. } => {
                    if Some(to) == self.final_phase
                        && self.stop_after_free_time
                        && self.t_stop.is_none()
                    {
                        let ts = self.time + self.free_time;
                        self.t_stop = Some(ts);
                        end = end.min(ts);
                    }
                }
                AdvanceStop::Terminal { .. } => {
                    terminal = true;
                    break;
                }
            }
        }
        if (self.time - end).abs() <= slack && !terminal {
            // Land exactly on the communication point.
            self.time = end;
        }
        self.invalidate();
        let terminate = terminal || self.stop_reached();
        Ok(StepResult {
            terminate_simulation: terminate,
            early_return: terminate && self.time < target && self.early_return_allowed,
            last_successful_time: self.time,
        })
    }
}

fn to_fail(e: launcher_embed::Error) -> Fail {
    Fail {
        status: Status::Error,
        message: e.to_string(),
    }
}
