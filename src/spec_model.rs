//! Any spec, run without a rebuild: a model derived in-process from a spec
//! file and evaluated on its tapes, through the same
//! [`launcher_core::Model`] trait as the generated models.
//!
//! [`load`] reads, validates and lowers a spec (errors name the file, line
//! and column) and compiles the tape of every generated function into a
//! [`Program`]; the result, a [`DynModel`], knows its number of
//! coordinates at run time. `launcher_core` works on fixed-size arrays,
//! `Model<N>` for a constant `N`, so a [`DynModel`] becomes a
//! [`SpecModel<N>`] for its own `N`: [`with_spec_model!`](crate::with_spec_model) does this for
//! every `N` from 1 to [`MAX_N`], running its body with the right one (the
//! body's value must have one type for every `N`).
//!
//! ```no_run
//! use launcher::core::{simulate, Integrator, Model, SimOptions};
//!
//! let model = launcher::spec_model::load("model-spec/pendulum.toml".as_ref())?;
//! let opts = SimOptions::new(Integrator::Rk4 { h: 1e-3 }, 1.0);
//! let rows = launcher::with_spec_model!(model, |m| {
//!     let (q, qd) = m.initial_state();
//!     let record = simulate(&mut m, 0.0, q, qd, &opts);
//!     record.map(|r| r.len()).map_err(|e| e.to_string())
//! });
//! # Ok::<(), codegen::spec::SpecError>(())
//! ```
//!
//! # Bit for bit the generated model
//!
//! The tapes are those the code generator writes as Rust, and the
//! interpreter performs the same IEEE operations in the same order
//! ([`codegen::tape`]), so a [`SpecModel`] of a shipped spec computes what
//! the compiled model computes, to the last bit, and a launch on it gives
//! the same record (`tests/it/spec_model.rs`).
//!
//! # The bound on `N`, and what it costs
//!
//! [`with_spec_model!`](crate::with_spec_model) compiles its body once per `N` up to [`MAX_N`]
//! (24): every generic function the body calls (the integrators, events,
//! the equilibrium) is instantiated 24 times. That costs build time, about
//! 1.4 s of release build per size for a body that finds the equilibrium
//! and runs `simulate` (`examples/spec_run.rs`: 3.3 s with one size, 11 s
//! with 8, 37 s with 24, 48 s with 32, measured on the 2-core machine of
//! BENCHMARKS.md under a load of about 5); the library itself instantiates
//! nothing, only the callers of the macro pay, and a caller can list the
//! sizes it needs (`with_spec_model!(model, [5 21], |m| ...)`). 24 covers
//! the models of this project with room (the launcher has 5 coordinates,
//! the 20-link chain on a cart 21). A model with fixed sizes was chosen
//! over a dynamic-size one because the runtime's steppers, solve and
//! records work on `[f64; N]` arrays (no allocation in the step loop); a
//! larger spec loads and verifies (the slice interface of [`DynModel`]
//! has no bound) but is not run by the macro, which returns `None`.
//!
//! # Leaked descriptions
//!
//! [`launcher_core::ModelInfo`] holds `&'static str`s, so the names,
//! units and descriptions of a loaded spec are leaked, once per distinct
//! description: loading the same spec again reuses them. A program that
//! loads a handful of specs leaks a few kilobytes.
//!
//! # Evaluation
//!
//! Each function of each phase has its own register file, allocated when
//! the model is made and refilled when a parameter changes; an evaluation
//! writes the state into it and runs the program, allocating nothing. The
//! register files sit behind a [`RefCell`] (the trait evaluates through
//! `&self`): a model is [`Send`] but not [`Sync`], one per thread.

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

use codegen::emit::{EventDirection, Function, GenModel, ModelTapes};
use codegen::lower::Lowered;
use codegen::spec::SpecError;
use codegen::tape::{Dims, Program};
use launcher_core::{
    CoordInfo, Direction, EventInfo, GroupState, Model, ModelInfo, OutputInfo, ParamInfo,
    PhaseGroups, PhaseInfo, UnknownParameter,
};

/// The largest number of coordinates [`with_spec_model!`](crate::with_spec_model) runs.
pub const MAX_N: usize = 24;

/// What a loaded spec is, shared by every model made from it: its
/// derivation, its description and the compiled tapes.
#[derive(Debug)]
pub struct Compiled {
    lowered: Lowered,
    info: &'static ModelInfo,
    dims: Dims,
    tapes: ModelTapes,
    precompute: Program,
    /// Per phase, the program of every [`Function`] (by its index).
    programs: Vec<Vec<Program>>,
    /// The groups of the phases, for a spec whose phases form groups.
    groups: Option<&'static PhaseGroups>,
    initial_q: Vec<f64>,
    initial_qd: Vec<f64>,
}

impl Compiled {
    /// Compiles the tapes of a lowered spec.
    pub fn new(lowered: Lowered) -> Compiled {
        let tapes = codegen::emit::tapes(&lowered.cas, &lowered.model);
        let gm = &lowered.model;
        let dims = Dims {
            params: gm.params.len(),
            pre: tapes.n_pre(),
            coords: gm.coords.len(),
        };
        let precompute = Program::new(
            &tapes.precompute,
            Dims {
                pre: 0,
                coords: 0,
                ..dims
            },
        );
        let programs = (tapes.phases.iter())
            .map(|ph| ph.iter().map(|t| Program::new(t, dims)).collect())
            .collect();
        let gm = &lowered.model;
        Compiled {
            info: info_of(gm),
            groups: gm.groups.as_ref().map(|g| {
                &*Box::leak(Box::new(PhaseGroups {
                    group: Box::leak(g.group.clone().into_boxed_slice()),
                    switch: leak_slice(
                        (g.switch.iter())
                            .map(|n| &*Box::leak(n.clone().into_boxed_str()))
                            .collect(),
                    ),
                }))
            }),
            dims,
            tapes,
            precompute,
            programs,
            initial_q: gm.coords.iter().map(|c| c.initial).collect(),
            initial_qd: gm.coords.iter().map(|c| c.rate_initial).collect(),
            lowered,
        }
    }

    /// The derivation the model was compiled from.
    pub fn lowered(&self) -> &Lowered {
        &self.lowered
    }

    /// The static description.
    pub fn info(&self) -> &'static ModelInfo {
        self.info
    }

    /// Number of coordinates.
    pub fn dim(&self) -> usize {
        self.dims.coords
    }

    /// The tapes the programs were compiled from.
    pub fn tapes(&self) -> &ModelTapes {
        &self.tapes
    }

    /// The program of `f` in `phase`.
    pub fn program(&self, phase: usize, f: Function) -> &Program {
        &self.programs[phase][f.index()]
    }
}

/// Reads a spec file, validates and lowers it, and compiles its tapes: a
/// model ready to run, in its first phase with the default parameters.
/// Errors are those of [`codegen::spec::load`] and
/// [`codegen::lower::lower`]: `file:line:col: message`.
pub fn load(path: &Path) -> Result<DynModel, SpecError> {
    let spec = codegen::spec::load(path)?;
    let lowered = codegen::lower::lower(&spec, &path.display().to_string())?;
    Ok(DynModel::new(Arc::new(Compiled::new(lowered))))
}

/// Like [`load`], for spec text already read; `label` names it in errors.
pub fn from_source(text: &str, label: &str) -> Result<DynModel, SpecError> {
    let spec = codegen::spec::parse(text, label)?;
    let lowered = codegen::lower::lower(&spec, label)?;
    Ok(DynModel::new(Arc::new(Compiled::new(lowered))))
}

/// A model of a loaded spec, its number of coordinates known at run time:
/// parameters, the values precomputed from them, the phase, and the
/// register files of the programs. The functions take and fill slices
/// (`q` and `qd` of length [`DynModel::dim`], matrices row by row).
#[derive(Debug)]
pub struct DynModel {
    compiled: Arc<Compiled>,
    params: Vec<f64>,
    pre: Vec<f64>,
    phase: usize,
    /// The phase whose programs run (0 for a spec with groups, whose one set
    /// of equations reads the switches).
    equations: usize,
    /// The current phase of every group, for a spec with groups.
    groups: Option<Box<GroupState>>,
    regs: RefCell<Box<Files>>,
}

/// The register files of a [`DynModel`].
#[derive(Debug)]
struct Files {
    /// Per phase, the file of every program (by [`Function`] index).
    programs: Vec<Vec<Vec<f64>>>,
    /// The file of the precomputation (made once: a parameter set runs it
    /// again).
    precompute: Vec<f64>,
}

impl Files {
    /// A register file for every program of `compiled`, its constants in
    /// place.
    fn new(compiled: &Compiled) -> Files {
        Files {
            programs: (compiled.programs.iter())
                .map(|ph| ph.iter().map(Program::registers).collect())
                .collect(),
            precompute: compiled.precompute.registers(),
        }
    }
}

/// A copy has register files of its own, made afresh rather than copied:
/// a register file holds 65,536 entries when its registers fit 16-bit
/// indices (512 KiB, of which a program uses a few pages), so copying the
/// 39 files of the launcher would write 20 MB, while a zeroed allocation
/// fresh from the system is mapped only where it is used. What a file
/// holds between evaluations (constants, parameters, precomputed values)
/// is loaded again.
impl Clone for DynModel {
    fn clone(&self) -> Self {
        let mut m = DynModel {
            compiled: self.compiled.clone(),
            params: self.params.clone(),
            pre: self.pre.clone(),
            phase: self.phase,
            equations: self.equations,
            groups: self.groups.clone(),
            regs: RefCell::new(Box::new(Files::new(&self.compiled))),
        };
        m.load_files();
        m
    }

    /// Becomes a copy of `source` in the register files it has (a model of
    /// the same compiled spec): the parameters, precomputed values, phase
    /// and groups copied, the files loaded again, nothing allocated. A
    /// study that launches many copies of one model makes each job's copy
    /// this way.
    fn clone_from(&mut self, source: &Self) {
        if !Arc::ptr_eq(&self.compiled, &source.compiled) {
            *self = source.clone();
            return;
        }
        self.params.clone_from(&source.params);
        self.pre.clone_from(&source.pre);
        self.phase = source.phase;
        self.equations = source.equations;
        self.groups.clone_from(&source.groups);
        self.load_files();
    }
}

impl DynModel {
    /// The model of `compiled` with the default parameters, in its first
    /// phase.
    pub fn new(compiled: Arc<Compiled>) -> DynModel {
        let params = compiled.lowered.model.params.iter();
        let params: Vec<f64> = params.map(|p| p.default).collect();
        let regs = Box::new(Files::new(&compiled));
        let mut m = DynModel {
            pre: vec![0.0; compiled.dims.pre],
            compiled,
            params,
            phase: 0,
            equations: 0,
            groups: None,
            regs: RefCell::new(regs),
        };
        if let Some(g) = m.compiled.groups {
            let state = GroupState::new(m.compiled.info, g);
            m.phase = state.phase(g);
            m.groups = Some(Box::new(state));
        }
        m.refresh();
        m
    }

    /// Recomputes the precomputed values and reloads every register file
    /// (after writing the switches of a spec with groups from their state).
    fn refresh(&mut self) {
        if let (Some(g), Some(state)) = (self.compiled.groups, &self.groups) {
            let params = &self.compiled.info.params;
            for (name, value) in state.switches(g) {
                if let Some(k) = params.iter().position(|p| p.name == name) {
                    self.params[k] = value;
                }
            }
        }
        let c = &self.compiled;
        let files = self.regs.get_mut();
        c.precompute
            .load_params(&mut files.precompute, &self.params, &[]);
        c.precompute.run(&mut files.precompute, &mut self.pre);
        self.load_files();
    }

    /// Loads the parameters and precomputed values into every program's
    /// register file.
    fn load_files(&mut self) {
        let files = self.regs.get_mut();
        for (ph, files) in self.compiled.programs.iter().zip(files.programs.iter_mut()) {
            for (p, r) in ph.iter().zip(files.iter_mut()) {
                p.load_params(r, &self.params, &self.pre);
            }
        }
    }

    /// What the model was compiled from, shared.
    pub fn compiled(&self) -> &Arc<Compiled> {
        &self.compiled
    }

    /// Number of coordinates.
    pub fn dim(&self) -> usize {
        self.compiled.dims.coords
    }

    /// The static description.
    pub fn info(&self) -> &'static ModelInfo {
        self.compiled.info
    }

    /// The parameter values, in spec order.
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// The precomputed values of the current parameters.
    pub fn pre(&self) -> &[f64] {
        &self.pre
    }

    /// Current value of the parameter `name`.
    pub fn param(&self, name: &str) -> Option<f64> {
        let k = self.info().params.iter().position(|p| p.name == name)?;
        Some(self.params[k])
    }

    /// Sets the parameter `name`; unknown names are rejected.
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter> {
        let info = self.info();
        let Some(k) = info.params.iter().position(|p| p.name == name) else {
            let known: Vec<&str> = info.params.iter().map(|p| p.name).collect();
            return Err(UnknownParameter {
                name: name.to_string(),
                known: known.join(", "),
            });
        };
        self.params[k] = value;
        self.refresh();
        Ok(())
    }

    /// Index of the current phase.
    pub fn phase(&self) -> usize {
        self.phase
    }

    /// Index of the set of equations in use: the current phase's, or, for
    /// a model whose phases form groups, the one set they share.
    pub fn equation_set(&self) -> usize {
        self.equations
    }

    /// Switches to phase `phase` (out-of-range values are clamped to the
    /// last phase).
    pub fn set_phase(&mut self, phase: usize) {
        match (self.compiled.groups, &mut self.groups) {
            // Every group back to its first phase, then `phase`'s group to it.
            (Some(g), Some(state)) => {
                state.reset(self.compiled.info, g, phase);
                self.phase = state.phase(g);
                self.refresh();
            }
            _ => {
                self.phase = phase.min(self.compiled.programs.len() - 1);
                self.equations = self.phase;
            }
        }
    }

    /// Whether event `event` is watched now (see [`Model::watches`]).
    pub fn watches(&self, event: usize) -> bool {
        match &self.groups {
            Some(state) => state.watches(self.compiled.info, event),
            None => (self.info().events.get(event))
                .is_some_and(|e| e.from_phase.is_none_or(|p| p == self.phase)),
        }
    }

    /// Applies the transition of event `event` (see [`Model::fire`]).
    pub fn fire(&mut self, event: usize) {
        match (self.compiled.groups, &mut self.groups) {
            (Some(g), Some(state)) => {
                if state.fire(self.compiled.info, g, event).is_some() {
                    self.phase = state.phase(g);
                    self.refresh();
                }
            }
            _ => {
                if self.watches(event) {
                    if let Some(p) = self.info().events.get(event).and_then(|e| e.to_phase) {
                        self.set_phase(p);
                    }
                }
            }
        }
    }

    /// The coordinates frozen now (see [`Model::frozen`]).
    pub fn frozen(&self) -> &[usize] {
        match &self.groups {
            Some(state) => state.frozen(),
            None => (self.info().phases.get(self.phase)).map_or(&[][..], |p| p.frozen),
        }
    }

    /// The spec's initial coordinates and rates.
    pub fn initial_state(&self) -> (&[f64], &[f64]) {
        (&self.compiled.initial_q, &self.compiled.initial_qd)
    }

    /// Evaluates `f` in the current phase at `(t, q, qd)`; `out` receives
    /// its outputs in order (matrices row by row; `A` then `S` for
    /// [`Function::MassMatrixRhs`]). Allocates nothing.
    pub fn eval(&self, f: Function, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) {
        self.with(f, t, q, qd, |p, r| p.read(r, 0, out));
    }

    /// Evaluates `f` and hands the program and its computed registers to
    /// `read`.
    #[inline]
    fn with<R>(
        &self,
        f: Function,
        t: f64,
        q: &[f64],
        qd: &[f64],
        read: impl FnOnce(&Program, &[f64]) -> R,
    ) -> R {
        let p = self.compiled.program(self.equations, f);
        let mut files = self.regs.borrow_mut();
        let r = &mut files.programs[self.equations][f.index()];
        p.load_time(r, t);
        p.load_q(r, q);
        if f.reads_rates() {
            p.load_qd(r, qd);
        }
        p.compute(r);
        read(p, r)
    }

    /// The model as a `Model<N>`, if it has `N` coordinates (else the model
    /// back).
    pub fn sized<const N: usize>(self) -> Result<SpecModel<N>, DynModel> {
        if self.dim() == N {
            Ok(SpecModel(self))
        } else {
            Err(self)
        }
    }
}

/// A [`DynModel`] with `N` coordinates: a [`launcher_core::Model<N>`].
#[derive(Debug)]
pub struct SpecModel<const N: usize>(DynModel);

impl<const N: usize> Clone for SpecModel<N> {
    fn clone(&self) -> Self {
        SpecModel(self.0.clone())
    }
    fn clone_from(&mut self, source: &Self) {
        self.0.clone_from(&source.0);
    }
}

impl<const N: usize> SpecModel<N> {
    /// The model with its size at run time.
    pub fn into_dyn(self) -> DynModel {
        self.0
    }

    /// The model with its size at run time.
    pub fn as_dyn(&self) -> &DynModel {
        &self.0
    }
}

impl<const N: usize> Model<N> for SpecModel<N> {
    fn info(&self) -> &'static ModelInfo {
        self.0.info()
    }
    fn param(&self, name: &str) -> Option<f64> {
        self.0.param(name)
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter> {
        self.0.set_param(name, value)
    }
    fn initial_state(&self) -> ([f64; N], [f64; N]) {
        let (q, qd) = self.0.initial_state();
        (
            std::array::from_fn(|i| q[i]),
            std::array::from_fn(|i| qd[i]),
        )
    }
    fn phase(&self) -> usize {
        self.0.phase()
    }
    fn set_phase(&mut self, phase: usize) {
        self.0.set_phase(phase)
    }
    fn watches(&self, event: usize) -> bool {
        self.0.watches(event)
    }
    fn fire(&mut self, event: usize) {
        self.0.fire(event)
    }
    fn frozen(&self) -> &[usize] {
        self.0.frozen()
    }
    fn mass_matrix(&self, t: f64, q: &[f64; N], a: &mut [[f64; N]; N]) {
        let f = Function::MassMatrix;
        self.0
            .with(f, t, q, &[], |p, r| p.read(r, 0, a.as_flattened_mut()));
    }
    fn rhs(&self, t: f64, q: &[f64; N], qd: &[f64; N], s: &mut [f64; N]) {
        self.0.eval(Function::Rhs, t, q, qd, s);
    }
    fn mass_matrix_rhs(
        &self,
        t: f64,
        q: &[f64; N],
        qd: &[f64; N],
        a: &mut [[f64; N]; N],
        s: &mut [f64; N],
    ) {
        self.0.with(Function::MassMatrixRhs, t, q, qd, |p, r| {
            p.read(r, 0, a.as_flattened_mut());
            p.read(r, N * N, s);
        });
    }
    fn potential_gradient(&self, t: f64, q: &[f64; N], g: &mut [f64; N]) {
        self.0.eval(Function::PotentialGradient, t, q, &[], g);
    }
    fn potential_hessian(&self, t: f64, q: &[f64; N], h: &mut [[f64; N]; N]) {
        let f = Function::PotentialHessian;
        self.0.eval(f, t, q, &[], h.as_flattened_mut());
    }
    fn rhs_jacobian_q(&self, t: f64, q: &[f64; N], qd: &[f64; N], j: &mut [[f64; N]; N]) {
        let f = Function::RhsJacobianQ;
        self.0.eval(f, t, q, qd, j.as_flattened_mut());
    }
    fn rhs_jacobian_qd(&self, t: f64, q: &[f64; N], qd: &[f64; N], j: &mut [[f64; N]; N]) {
        let f = Function::RhsJacobianQd;
        self.0.eval(f, t, q, qd, j.as_flattened_mut());
    }
    fn kinetic_energy(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64 {
        (self.0).with(Function::KineticEnergy, t, q, qd, |p, r| p.output(r, 0))
    }
    fn potential_energy(&self, t: f64, q: &[f64; N]) -> f64 {
        (self.0).with(Function::PotentialEnergy, t, q, &[], |p, r| p.output(r, 0))
    }
    fn dissipation(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64 {
        (self.0).with(Function::Dissipation, t, q, qd, |p, r| p.output(r, 0))
    }
    fn generalized_forces(&self, t: f64, q: &[f64; N], qd: &[f64; N], f: &mut [f64; N]) {
        self.0.eval(Function::GeneralizedForces, t, q, qd, f);
    }
    fn outputs(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]) {
        let k = out.len().min(self.0.info().outputs.len());
        self.0.eval(Function::Outputs, t, q, qd, &mut out[..k]);
    }
    fn events(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]) {
        let k = out.len().min(self.0.info().events.len());
        self.0.eval(Function::Events, t, q, qd, &mut out[..k]);
    }
}

/// Runs `$body` with `$m` bound to the [`SpecModel<N>`] of the
/// [`DynModel`] `$model` for its own `N` (the body is compiled once per
/// `N` from 1 to [`MAX_N`], so it may call generic code over `Model<N>`);
/// evaluates to `Some` of the body's value, or `None` for a model of more
/// than [`MAX_N`] coordinates.
///
/// `with_spec_model!(model, [1 2 3 5 21], |m| body)` compiles the body for
/// the sizes listed only (see the [module documentation](self) for what
/// each size costs in build time).
#[macro_export]
macro_rules! with_spec_model {
    ($model:expr, [$($n:literal)*], |$m:ident| $body:expr) => {{
        let model: $crate::spec_model::DynModel = $model;
        $crate::with_spec_model!(@sizes model, $m, $body, $($n)*)
    }};
    ($model:expr, |$m:ident| $body:expr) => {{
        let model: $crate::spec_model::DynModel = $model;
        $crate::with_spec_model!(@sizes model, $m, $body,
            1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24)
    }};
    (@sizes $model:ident, $m:ident, $body:expr, $($n:literal)*) => {
        match $model.dim() {
            $(
                $n => match $model.sized::<$n>() {
                    #[allow(unused_mut)]
                    Ok(mut $m) => Some($body),
                    Err(_) => None,
                },
            )*
            _ => None,
        }
    };
}

/// `v`, leaked.
fn leak_slice<T>(v: Vec<T>) -> &'static [T] {
    Box::leak(v.into_boxed_slice())
}

/// The static description of a model, its strings leaked once per
/// distinct description (see the [module documentation](self)).
fn info_of(gm: &GenModel) -> &'static ModelInfo {
    static INFOS: OnceLock<Mutex<HashMap<String, &'static ModelInfo>>> = OnceLock::new();
    // Everything the description holds, as the key.
    let key = format!(
        "{:?}",
        (
            &gm.name,
            &gm.description,
            &gm.params,
            &gm.coords,
            &gm.outputs,
            &gm.events,
            gm.phases
                .iter()
                .map(|p| (&p.name, &p.description, &p.frozen))
                .collect::<Vec<_>>(),
            gm.groups.as_ref().map(|g| {
                let phases: Vec<_> = (g.phases.iter())
                    .map(|p| (&p.name, &p.description, &p.frozen))
                    .collect();
                (phases, &g.group, &g.switch)
            })
        )
    );
    let mut infos = INFOS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    if let Some(info) = infos.get(&key) {
        return info;
    }
    let s = |v: &str| -> &'static str { Box::leak(v.to_string().into_boxed_str()) };
    let info: &'static ModelInfo = Box::leak(Box::new(ModelInfo {
        name: s(&gm.name),
        description: s(&gm.description),
        params: leak_slice(
            gm.params
                .iter()
                .map(|p| ParamInfo {
                    name: s(&p.name),
                    default: p.default,
                    unit: s(&p.unit),
                    description: s(&p.description),
                })
                .collect(),
        ),
        coordinates: leak_slice(
            gm.coords
                .iter()
                .map(|c| CoordInfo {
                    name: s(&c.name),
                    unit: s(&c.unit),
                    description: s(&c.description),
                    range: c.range,
                    rate_range: c.rate_range,
                    start: c.start,
                })
                .collect(),
        ),
        outputs: leak_slice(
            gm.outputs
                .iter()
                .map(|o| OutputInfo {
                    name: s(&o.name),
                    unit: s(&o.unit),
                    description: s(&o.description),
                })
                .collect(),
        ),
        events: leak_slice(
            gm.events
                .iter()
                .map(|e| EventInfo {
                    name: s(&e.name),
                    description: s(&e.description),
                    direction: match e.direction {
                        EventDirection::Rising => Direction::Rising,
                        EventDirection::Falling => Direction::Falling,
                        EventDirection::Either => Direction::Either,
                    },
                    from_phase: e.from,
                    to_phase: e.to,
                    terminal: e.terminal,
                })
                .collect(),
        ),
        phases: leak_slice(match &gm.groups {
            Some(g) => (g.phases.iter())
                .map(|p| PhaseInfo {
                    name: s(&p.name),
                    description: s(&p.description),
                    frozen: Box::leak(p.frozen.clone().into_boxed_slice()),
                })
                .collect(),
            None => (gm.phases.iter())
                .map(|p| PhaseInfo {
                    name: s(&p.name),
                    description: s(&p.description),
                    frozen: Box::leak(p.frozen.clone().into_boxed_slice()),
                })
                .collect(),
        }),
    }));
    infos.insert(key, info);
    info
}
