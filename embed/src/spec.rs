//! A spec read at run time as a [`DynModel`]: derived in-process by
//! [`launcher::spec_model`] and evaluated on its tapes, bit for bit what the
//! generated code of the same spec computes.
//!
//! The spec model ([`launcher::spec_model::DynModel`]) already takes slices;
//! what it lacks for the forms other tools take is a fixed `N` for the
//! generic runtime (the launch, the stages of a step) and [`Sync`] (its
//! register files sit behind a `RefCell`). [`model`] gives it both: the
//! model as a `Model<N>` for its own `N` ([`launcher::with_spec_model!`]),
//! behind a lock ([`Locked`]), inside [`Typed`] like every built-in model.
//! The lock is taken once per evaluation and never contended (an instance
//! is used by one thread at a time), so it costs a few nanoseconds.

use std::sync::{Mutex, MutexGuard};

use launcher::spec_model::{self, MAX_N};
use launcher_core::{Model, ModelInfo, UnknownParameter};

use crate::{DynModel, Error, Typed};

/// The loaded spec `model` as a [`DynModel`], in the phase and with the
/// parameters it has. Fails for a model of more than
/// [`launcher::spec_model::MAX_N`] coordinates.
pub fn model(model: spec_model::DynModel) -> Result<Box<dyn DynModel>, Error> {
    let n = model.dim();
    launcher::with_spec_model!(model, |m| {
        Box::new(Typed::new(Locked::new(m))) as Box<dyn DynModel>
    })
    .ok_or_else(|| {
        Error::Spec(format!(
            "the model has {n} coordinates, at most {MAX_N} run"
        ))
    })
}

/// The spec `text` derived in-process as a [`DynModel`] with its default
/// parameters, in its first phase; `label` names the text in errors (and
/// its file stem is the model's name unless the spec sets `[model] name`).
/// A spec error is [`Error::Spec`] with every error of the text, each as
/// `label:line:col: message`.
pub fn from_source(text: &str, label: &str) -> Result<Box<dyn DynModel>, Error> {
    let m = spec_model::from_source(text, label).map_err(|e| Error::Spec(e.to_string()))?;
    model(m)
}

/// A `Model<N>` that is [`Sync`] because every call through `&self` takes
/// a lock: for a model with interior mutability (the register files of a
/// spec model), shared between threads but used by one at a time.
#[derive(Debug)]
pub struct Locked<M>(Mutex<M>);

impl<M> Locked<M> {
    /// Wraps `model`.
    pub fn new(model: M) -> Self {
        Self(Mutex::new(model))
    }

    /// The model (a poisoned lock is taken over: the models keep no state
    /// between calls that a panic could leave half-written).
    fn lock(&self) -> MutexGuard<'_, M> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The model, mutably, without locking.
    fn get_mut(&mut self) -> &mut M {
        self.0.get_mut().unwrap_or_else(|e| e.into_inner())
    }
}

impl<M: Model<N>, const N: usize> Model<N> for Locked<M> {
    fn info(&self) -> &'static ModelInfo {
        self.lock().info()
    }
    fn param(&self, name: &str) -> Option<f64> {
        self.lock().param(name)
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter> {
        self.get_mut().set_param(name, value)
    }
    fn phase(&self) -> usize {
        self.lock().phase()
    }
    fn set_phase(&mut self, phase: usize) {
        self.get_mut().set_phase(phase)
    }
    fn initial_state(&self) -> ([f64; N], [f64; N]) {
        self.lock().initial_state()
    }
    fn mass_matrix(&self, t: f64, q: &[f64; N], a: &mut [[f64; N]; N]) {
        self.lock().mass_matrix(t, q, a)
    }
    fn rhs(&self, t: f64, q: &[f64; N], qd: &[f64; N], s: &mut [f64; N]) {
        self.lock().rhs(t, q, qd, s)
    }
    fn mass_matrix_rhs(
        &self,
        t: f64,
        q: &[f64; N],
        qd: &[f64; N],
        a: &mut [[f64; N]; N],
        s: &mut [f64; N],
    ) {
        self.lock().mass_matrix_rhs(t, q, qd, a, s)
    }
    fn potential_gradient(&self, t: f64, q: &[f64; N], g: &mut [f64; N]) {
        self.lock().potential_gradient(t, q, g)
    }
    fn potential_hessian(&self, t: f64, q: &[f64; N], h: &mut [[f64; N]; N]) {
        self.lock().potential_hessian(t, q, h)
    }
    fn rhs_jacobian_q(&self, t: f64, q: &[f64; N], qd: &[f64; N], j: &mut [[f64; N]; N]) {
        self.lock().rhs_jacobian_q(t, q, qd, j)
    }
    fn rhs_jacobian_qd(&self, t: f64, q: &[f64; N], qd: &[f64; N], j: &mut [[f64; N]; N]) {
        self.lock().rhs_jacobian_qd(t, q, qd, j)
    }
    fn kinetic_energy(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64 {
        self.lock().kinetic_energy(t, q, qd)
    }
    fn potential_energy(&self, t: f64, q: &[f64; N]) -> f64 {
        self.lock().potential_energy(t, q)
    }
    fn dissipation(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64 {
        self.lock().dissipation(t, q, qd)
    }
    fn generalized_forces(&self, t: f64, q: &[f64; N], qd: &[f64; N], f: &mut [f64; N]) {
        self.lock().generalized_forces(t, q, qd, f)
    }
    fn outputs(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]) {
        self.lock().outputs(t, q, qd, out)
    }
    fn events(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]) {
        self.lock().events(t, q, qd, out)
    }
}
