//! The contract between generated code and the runtime.
//!
//! A model is a set of straight-line functions of the generalized
//! coordinates `q`, their rates `qd` and the time `t`, for a fixed number
//! `N` of coordinates known at compile time. The equations of motion are
//!
//! ```text
//! A(q) q'' = S(q, q', t)
//! ```
//!
//! with the sign convention of the paper's eq. 22: `S` is the right-hand
//! side, `S = Q - dR/dq' - dV/dq + dT/dq - (d/dt dT/dq')|_{q''=0}`.
//!
//! A model may have several *phases* (the rocket on the ramp, the launcher
//! after the rocket has left it). In a phase some coordinates can be
//! *frozen*: their row and column of `A` are those of the identity and their
//! entry of `S` is zero, so their acceleration is zero. The runtime switches
//! phases when an event fires and sets the rates of the coordinates frozen in
//! the new phase to zero.
//!
//! Every function writes into a caller-provided buffer and never allocates.

/// Static description of a parameter of a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamInfo {
    /// Identifier, as written in the spec.
    pub name: &'static str,
    /// Default value.
    pub default: f64,
    /// Unit, free text (`"kg"`, `"N/m"`).
    pub unit: &'static str,
    /// One-line description.
    pub description: &'static str,
}

/// Static description of a generalized coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoordInfo {
    /// Identifier, as written in the spec.
    pub name: &'static str,
    /// Unit, free text.
    pub unit: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Range of values used when a verifier samples random states.
    pub range: (f64, f64),
    /// Range of rates used when a verifier samples random states.
    pub rate_range: (f64, f64),
}

/// Static description of a named output (observable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputInfo {
    /// Identifier, as written in the spec.
    pub name: &'static str,
    /// Unit, free text.
    pub unit: &'static str,
    /// One-line description.
    pub description: &'static str,
}

/// Direction in which an event function must cross zero to fire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// From negative to positive.
    Rising,
    /// From positive to negative.
    Falling,
    /// Either way.
    Either,
}

/// Static description of an event: a scalar function `g(t, q, qd)` whose
/// zero crossing changes the phase of the model or stops the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventInfo {
    /// Identifier, as written in the spec.
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Crossing direction that fires the event.
    pub direction: Direction,
    /// Phase in which the event is watched; `None` means every phase.
    pub from_phase: Option<usize>,
    /// Phase entered when the event fires; `None` means the phase stays.
    pub to_phase: Option<usize>,
    /// Whether the run stops when the event fires.
    pub terminal: bool,
}

/// Static description of a phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseInfo {
    /// Identifier, as written in the spec.
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Indices of the coordinates frozen in this phase.
    pub frozen: &'static [usize],
}

/// Everything static about a model: names, units, ranges, phases, events.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelInfo {
    /// Model identifier (the spec's file stem).
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Parameters, in spec order.
    pub params: &'static [ParamInfo],
    /// Generalized coordinates, in spec order.
    pub coordinates: &'static [CoordInfo],
    /// Named outputs, in spec order.
    pub outputs: &'static [OutputInfo],
    /// Events, in spec order.
    pub events: &'static [EventInfo],
    /// Phases, in spec order; a model without phases in its spec has one
    /// phase named `"main"` with nothing frozen.
    pub phases: &'static [PhaseInfo],
}

impl ModelInfo {
    /// Index of the coordinate called `name`.
    pub fn coordinate_index(&self, name: &str) -> Option<usize> {
        self.coordinates.iter().position(|c| c.name == name)
    }
    /// Index of the output called `name`.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|c| c.name == name)
    }
    /// Index of the phase called `name`.
    pub fn phase_index(&self, name: &str) -> Option<usize> {
        self.phases.iter().position(|c| c.name == name)
    }
    /// Index of the event called `name`.
    pub fn event_index(&self, name: &str) -> Option<usize> {
        self.events.iter().position(|c| c.name == name)
    }
}

/// A parameter name that the model does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown parameter `{name}` (the model has: {known})")]
pub struct UnknownParameter {
    /// The name that was asked for.
    pub name: String,
    /// The model's parameter names, comma-separated.
    pub known: String,
}

/// A model with `N` generalized coordinates, as emitted by the code
/// generator. All functions are pure in `(self, t, q, qd)` and allocation-free.
///
/// The current phase is part of the model's state (`phase`/`set_phase`); every
/// evaluation uses the equations of the current phase.
pub trait Model<const N: usize> {
    /// Static description of the model.
    fn info(&self) -> &'static ModelInfo;

    /// Current value of the parameter `name`.
    fn param(&self, name: &str) -> Option<f64>;
    /// Sets the parameter `name`; unknown names are rejected.
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter>;

    /// Index of the current phase in `info().phases`.
    fn phase(&self) -> usize;
    /// Switches to phase `phase` (an index in `info().phases`).
    fn set_phase(&mut self, phase: usize);

    /// Mass matrix `A(q)` (symmetric).
    fn mass_matrix(&self, t: f64, q: &[f64; N], a: &mut [[f64; N]; N]);
    /// Right-hand side `S(q, q', t)` of `A q'' = S`.
    fn rhs(&self, t: f64, q: &[f64; N], qd: &[f64; N], s: &mut [f64; N]);
    /// Mass matrix and right-hand side in one pass (shares subexpressions).
    fn mass_matrix_rhs(
        &self,
        t: f64,
        q: &[f64; N],
        qd: &[f64; N],
        a: &mut [[f64; N]; N],
        s: &mut [f64; N],
    );
    /// Gradient of the potential energy, `dV/dq` (zero in frozen coordinates).
    fn potential_gradient(&self, t: f64, q: &[f64; N], g: &mut [f64; N]);
    /// Hessian of the potential energy, `d2V/dq2` (identity rows and columns
    /// in frozen coordinates).
    fn potential_hessian(&self, t: f64, q: &[f64; N], h: &mut [[f64; N]; N]);
    /// Jacobian of `S` with respect to `q`: `j[i][k] = dS_i/dq_k`. Rows and
    /// columns of the coordinates frozen in the current phase are zero (they
    /// do not move, so their columns never enter a linearisation).
    fn rhs_jacobian_q(&self, t: f64, q: &[f64; N], qd: &[f64; N], j: &mut [[f64; N]; N]);
    /// Jacobian of `S` with respect to `q'`: `j[i][k] = dS_i/dq'_k`; zero
    /// rows and columns for frozen coordinates, as for `rhs_jacobian_q`.
    fn rhs_jacobian_qd(&self, t: f64, q: &[f64; N], qd: &[f64; N], j: &mut [[f64; N]; N]);
    /// Kinetic energy `T`.
    fn kinetic_energy(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64;
    /// Potential energy `V`.
    fn potential_energy(&self, t: f64, q: &[f64; N]) -> f64;
    /// Rayleigh dissipation function `R` (power dissipated is `q'.dR/dq'`,
    /// which is `2 R` for a quadratic `R`).
    fn dissipation(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64;
    /// Generalized forces `Q` (non-conservative, non-dissipative).
    fn generalized_forces(&self, t: f64, q: &[f64; N], qd: &[f64; N], f: &mut [f64; N]);
    /// Named outputs; `out.len()` must be `info().outputs.len()`.
    fn outputs(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]);
    /// The spec's initial guess of the coordinates and its initial rates
    /// (zero unless the spec says otherwise).
    fn initial_state(&self) -> ([f64; N], [f64; N]) {
        ([0.0; N], [0.0; N])
    }
    /// Event functions; `out.len()` must be `info().events.len()`.
    fn events(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]);
}

/// A mutable reference to a model is a model: the runtime's steppers own
/// their model, so a caller that wants the model back (in the phase the run
/// ended in) passes `&mut model`.
impl<const N: usize, M: Model<N> + ?Sized> Model<N> for &mut M {
    fn info(&self) -> &'static ModelInfo {
        (**self).info()
    }
    fn param(&self, name: &str) -> Option<f64> {
        (**self).param(name)
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter> {
        (**self).set_param(name, value)
    }
    fn phase(&self) -> usize {
        (**self).phase()
    }
    fn set_phase(&mut self, phase: usize) {
        (**self).set_phase(phase)
    }
    fn mass_matrix(&self, t: f64, q: &[f64; N], a: &mut [[f64; N]; N]) {
        (**self).mass_matrix(t, q, a)
    }
    fn rhs(&self, t: f64, q: &[f64; N], qd: &[f64; N], s: &mut [f64; N]) {
        (**self).rhs(t, q, qd, s)
    }
    fn mass_matrix_rhs(
        &self,
        t: f64,
        q: &[f64; N],
        qd: &[f64; N],
        a: &mut [[f64; N]; N],
        s: &mut [f64; N],
    ) {
        (**self).mass_matrix_rhs(t, q, qd, a, s)
    }
    fn potential_gradient(&self, t: f64, q: &[f64; N], g: &mut [f64; N]) {
        (**self).potential_gradient(t, q, g)
    }
    fn potential_hessian(&self, t: f64, q: &[f64; N], h: &mut [[f64; N]; N]) {
        (**self).potential_hessian(t, q, h)
    }
    fn rhs_jacobian_q(&self, t: f64, q: &[f64; N], qd: &[f64; N], j: &mut [[f64; N]; N]) {
        (**self).rhs_jacobian_q(t, q, qd, j)
    }
    fn rhs_jacobian_qd(&self, t: f64, q: &[f64; N], qd: &[f64; N], j: &mut [[f64; N]; N]) {
        (**self).rhs_jacobian_qd(t, q, qd, j)
    }
    fn kinetic_energy(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64 {
        (**self).kinetic_energy(t, q, qd)
    }
    fn potential_energy(&self, t: f64, q: &[f64; N]) -> f64 {
        (**self).potential_energy(t, q)
    }
    fn dissipation(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64 {
        (**self).dissipation(t, q, qd)
    }
    fn generalized_forces(&self, t: f64, q: &[f64; N], qd: &[f64; N], f: &mut [f64; N]) {
        (**self).generalized_forces(t, q, qd, f)
    }
    fn outputs(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]) {
        (**self).outputs(t, q, qd, out)
    }
    fn events(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]) {
        (**self).events(t, q, qd, out)
    }
}

/// Indices of the coordinates frozen in the model's current phase (empty if
/// the phase index is out of range or the model declares no phases).
pub fn frozen_coordinates<const N: usize, M: Model<N> + ?Sized>(model: &M) -> &'static [usize] {
    model
        .info()
        .phases
        .get(model.phase())
        .map_or(&[][..], |p| p.frozen)
}
