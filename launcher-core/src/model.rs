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
    /// Where a run starts this coordinate (held there while the others
    /// settle into equilibrium, see [`crate::launch()`]), or `None` to start
    /// it at the static equilibrium.
    pub start: Option<f64>,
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
///
/// # What a model must give, and what it may leave to the defaults
///
/// Required: [`info`](Model::info), the mass matrix, the right-hand side, the
/// potential energy and its gradient, the Rayleigh function and the
/// generalized forces: the definition of the mechanics, which nothing else
/// can stand in for (a zero dissipation or force would be a silent claim
/// that the model has no dampers or no forces).
///
/// Provided, each derived from the required functions and overridden by
/// generated code (which shares subexpressions across them and writes exact
/// derivatives):
///
/// * [`mass_matrix_rhs`](Model::mass_matrix_rhs): `mass_matrix` then `rhs`.
/// * [`kinetic_energy`](Model::kinetic_energy): `T = q'^T A(q) q' / 2`,
///   exact when `T` is a quadratic form in the rates (no moving supports,
///   no time-dependent constraints); a model whose `T` has terms linear in
///   or free of the rates must give its own.
/// * [`potential_hessian`](Model::potential_hessian),
///   [`rhs_jacobian_q`](Model::rhs_jacobian_q),
///   [`rhs_jacobian_qd`](Model::rhs_jacobian_qd): central differences of
///   `potential_gradient` and `rhs`, with steps `eps^(1/3) max(|x|, w)`
///   (`w` the half-width of the coordinate's sampling range), so about
///   `eps^(2/3)` (`4e-11`) relative accuracy; the frozen coordinates' rows
///   and columns as the contract says. Write them out where exact
///   derivatives matter.
/// * [`param`](Model::param), [`set_param`](Model::set_param): a model
///   without runtime parameters (none to read, every name rejected).
/// * [`phase`](Model::phase), [`set_phase`](Model::set_phase): a model with
///   one phase. A model that lists several phases in its info must
///   implement both.
/// * [`outputs`](Model::outputs), [`events`](Model::events): none (correct
///   for a model whose info lists none).
/// * [`initial_state`](Model::initial_state): zeros.
pub trait Model<const N: usize> {
    /// Static description of the model.
    fn info(&self) -> &'static ModelInfo;

    /// Current value of the parameter `name`. Default: a model without
    /// runtime parameters (`None` for every name).
    fn param(&self, name: &str) -> Option<f64> {
        let _ = name;
        None
    }
    /// Sets the parameter `name`; unknown names are rejected. Default: a
    /// model without runtime parameters (every name rejected).
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter> {
        let _ = value;
        Err(UnknownParameter {
            name: name.to_string(),
            known: self
                .info()
                .params
                .iter()
                .map(|p| p.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
    }

    /// Index of the current phase in `info().phases`. Default: 0 (a model
    /// with one phase).
    fn phase(&self) -> usize {
        0
    }
    /// Switches to phase `phase` (an index in `info().phases`). Default:
    /// nothing to switch (a model with one phase).
    fn set_phase(&mut self, phase: usize) {
        let _ = phase;
    }
    /// Whether event `event` (an index in `info().events`) is watched now.
    /// Default: its `from_phase` is the current phase, or it has none. A
    /// model whose phases form groups (see [`crate::groups`]) watches an
    /// event while its `from_phase` is the current phase of its group.
    fn watches(&self, event: usize) -> bool {
        self.info()
            .events
            .get(event)
            .is_some_and(|e| e.from_phase.is_none_or(|p| p == self.phase()))
    }
    /// Applies the transition of event `event`, which has just fired.
    /// Default: if it is watched and has a `to_phase`,
    /// [`set_phase`](Model::set_phase) to it. A model with groups of phases
    /// moves the event's group only.
    fn fire(&mut self, event: usize) {
        if self.watches(event) {
            if let Some(p) = self.info().events.get(event).and_then(|e| e.to_phase) {
                self.set_phase(p);
            }
        }
    }
    /// The coordinates frozen now, ascending. Default: those of the current
    /// phase in `info().phases` (none if the index is out of range). A model
    /// with groups of phases: those frozen by any group's current phase.
    fn frozen(&self) -> &[usize] {
        self.info()
            .phases
            .get(self.phase())
            .map_or(&[][..], |p| p.frozen)
    }

    /// Mass matrix `A(q)` (symmetric).
    fn mass_matrix(&self, t: f64, q: &[f64; N], a: &mut [[f64; N]; N]);
    /// Right-hand side `S(q, q', t)` of `A q'' = S`.
    fn rhs(&self, t: f64, q: &[f64; N], qd: &[f64; N], s: &mut [f64; N]);
    /// Mass matrix and right-hand side in one pass (shares subexpressions).
    /// Default: [`Model::mass_matrix`], then [`Model::rhs`].
    fn mass_matrix_rhs(
        &self,
        t: f64,
        q: &[f64; N],
        qd: &[f64; N],
        a: &mut [[f64; N]; N],
        s: &mut [f64; N],
    ) {
        self.mass_matrix(t, q, a);
        self.rhs(t, q, qd, s);
    }
    /// Gradient of the potential energy, `dV/dq` (zero in frozen coordinates).
    fn potential_gradient(&self, t: f64, q: &[f64; N], g: &mut [f64; N]);
    /// Hessian of the potential energy, `d2V/dq2` (identity rows and columns
    /// in frozen coordinates). Default: central differences of
    /// [`Model::potential_gradient`], symmetrised.
    fn potential_hessian(&self, t: f64, q: &[f64; N], h: &mut [[f64; N]; N]) {
        let coords = self.info().coordinates;
        let mut x = *q;
        let (mut gp, mut gm) = ([0.0; N], [0.0; N]);
        for k in 0..N {
            let d = difference_step(q[k], coords.get(k).map(|c| c.range));
            x[k] = q[k] + d;
            self.potential_gradient(t, &x, &mut gp);
            x[k] = q[k] - d;
            self.potential_gradient(t, &x, &mut gm);
            x[k] = q[k];
            for i in 0..N {
                h[i][k] = (gp[i] - gm[i]) / (2.0 * d);
            }
        }
        for i in 0..N {
            for k in 0..i {
                let v = 0.5 * (h[i][k] + h[k][i]);
                h[i][k] = v;
                h[k][i] = v;
            }
        }
        for &f in frozen_coordinates(self) {
            if f < N {
                for k in 0..N {
                    h[f][k] = 0.0;
                    h[k][f] = 0.0;
                }
                h[f][f] = 1.0;
            }
        }
    }
    /// Jacobian of `S` with respect to `q`: `j[i][k] = dS_i/dq_k`. Rows and
    /// columns of the coordinates frozen in the current phase are zero (they
    /// do not move, so their columns never enter a linearisation). Default:
    /// central differences of [`Model::rhs`].
    fn rhs_jacobian_q(&self, t: f64, q: &[f64; N], qd: &[f64; N], j: &mut [[f64; N]; N]) {
        let coords = self.info().coordinates;
        let mut x = *q;
        let (mut sp, mut sm) = ([0.0; N], [0.0; N]);
        for k in 0..N {
            let d = difference_step(q[k], coords.get(k).map(|c| c.range));
            x[k] = q[k] + d;
            self.rhs(t, &x, qd, &mut sp);
            x[k] = q[k] - d;
            self.rhs(t, &x, qd, &mut sm);
            x[k] = q[k];
            for i in 0..N {
                j[i][k] = (sp[i] - sm[i]) / (2.0 * d);
            }
        }
        zero_frozen_rows_and_columns(frozen_coordinates(self), j);
    }
    /// Jacobian of `S` with respect to `q'`: `j[i][k] = dS_i/dq'_k`; zero
    /// rows and columns for frozen coordinates, as for `rhs_jacobian_q`.
    /// Default: central differences of [`Model::rhs`].
    fn rhs_jacobian_qd(&self, t: f64, q: &[f64; N], qd: &[f64; N], j: &mut [[f64; N]; N]) {
        let coords = self.info().coordinates;
        let mut x = *qd;
        let (mut sp, mut sm) = ([0.0; N], [0.0; N]);
        for k in 0..N {
            let d = difference_step(qd[k], coords.get(k).map(|c| c.rate_range));
            x[k] = qd[k] + d;
            self.rhs(t, q, &x, &mut sp);
            x[k] = qd[k] - d;
            self.rhs(t, q, &x, &mut sm);
            x[k] = qd[k];
            for i in 0..N {
                j[i][k] = (sp[i] - sm[i]) / (2.0 * d);
            }
        }
        zero_frozen_rows_and_columns(frozen_coordinates(self), j);
    }
    /// Kinetic energy `T`. Default: `q'^T A(q) q' / 2` (exact for a `T`
    /// quadratic in the rates).
    fn kinetic_energy(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64 {
        let mut a = [[0.0; N]; N];
        self.mass_matrix(t, q, &mut a);
        let mut sum = 0.0;
        for i in 0..N {
            let mut row = 0.0;
            for k in 0..N {
                row += a[i][k] * qd[k];
            }
            sum += qd[i] * row;
        }
        0.5 * sum
    }
    /// Potential energy `V`.
    fn potential_energy(&self, t: f64, q: &[f64; N]) -> f64;
    /// Rayleigh dissipation function `R` (power dissipated is `q'.dR/dq'`,
    /// which is `2 R` for a quadratic `R`).
    fn dissipation(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64;
    /// Generalized forces `Q` (non-conservative, non-dissipative).
    fn generalized_forces(&self, t: f64, q: &[f64; N], qd: &[f64; N], f: &mut [f64; N]);
    /// Named outputs; `out.len()` must be `info().outputs.len()`. Default:
    /// none (writes nothing).
    fn outputs(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]) {
        let _ = (t, q, qd, out);
    }
    /// The spec's initial guess of the coordinates and its initial rates
    /// (zero unless the spec says otherwise).
    fn initial_state(&self) -> ([f64; N], [f64; N]) {
        ([0.0; N], [0.0; N])
    }
    /// Event functions; `out.len()` must be `info().events.len()`. Default:
    /// none (writes nothing).
    fn events(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]) {
        let _ = (t, q, qd, out);
    }
}

/// Step of a central difference at `x` for a coordinate (or rate) sampled
/// in `range`: `eps^(1/3) max(|x|, half-width)`, rounded so that `x + d` is
/// exactly `x` plus the step.
fn difference_step(x: f64, range: Option<(f64, f64)>) -> f64 {
    let w = range.map_or(1.0, |(a, b)| 0.5 * (b - a).abs());
    let scale = if w.is_finite() && w > 0.0 { w } else { 1.0 };
    let d = f64::EPSILON.cbrt() * x.abs().max(scale);
    let d = (x + d) - x;
    if d > 0.0 {
        d
    } else {
        f64::EPSILON.cbrt()
    }
}

/// Zero rows and columns of `j` for the coordinates in `frozen`.
fn zero_frozen_rows_and_columns<const N: usize>(frozen: &[usize], j: &mut [[f64; N]; N]) {
    for &f in frozen {
        if f < N {
            for k in 0..N {
                j[f][k] = 0.0;
                j[k][f] = 0.0;
            }
        }
    }
}

/// A mutable reference to a model is a model: the runtime's steppers own
/// their model, so a caller that wants the model back (in the phase the run
/// ended in) passes `&mut model`. Every function is forwarded, the provided
/// ones included, so the model's own versions are the ones that run.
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
    fn watches(&self, event: usize) -> bool {
        (**self).watches(event)
    }
    fn fire(&mut self, event: usize) {
        (**self).fire(event)
    }
    fn frozen(&self) -> &[usize] {
        (**self).frozen()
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
    fn initial_state(&self) -> ([f64; N], [f64; N]) {
        (**self).initial_state()
    }
    fn events(&self, t: f64, q: &[f64; N], qd: &[f64; N], out: &mut [f64]) {
        (**self).events(t, q, qd, out)
    }
}

/// Indices of the coordinates frozen now ([`Model::frozen`]: those of the
/// current phase, empty if the phase index is out of range or the model
/// declares no phases).
pub fn frozen_coordinates<const N: usize, M: Model<N> + ?Sized>(model: &M) -> &[usize] {
    model.frozen()
}
