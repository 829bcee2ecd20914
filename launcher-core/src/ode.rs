//! The first-order system, the errors of integration and the stepper API.
//!
//! Lagrange's equations `A(q) q'' = S(q, q', t)` are integrated as the
//! first-order system `y' = f(t, y)` with `y = (q, q')` and
//! `f = (q', A^-1 S)`. The state is a [`State`]: two `[f64; N]` arrays, so it
//! lives on the stack.
//!
//! Steppers ([`crate::Rk4`], [`crate::Dopri5`]) implement [`Stepper`]: each
//! call of [`Stepper::step`] takes one accepted step (locating and handling
//! events), never allocates, and says why it stopped ([`StepOutcome`]).
//!
//! # Events and transitions
//!
//! When an event fires inside a step, the step is truncated at the event
//! time: [`Stepper::t`] and [`Stepper::state`] are the time of the event and
//! the state there *before* the transition, the model is still in the old
//! phase, and [`Stepper::interpolate`] covers the truncated step. The
//! transition (phase switch, zeroing of the rates of the coordinates frozen
//! in the new phase, re-evaluation of the derivative, FSAL restart) is
//! *pending*: it is applied by [`Stepper::apply_pending_event`], or at the
//! start of the next [`Stepper::step`]. This lets a driver record the
//! pre-event state and outputs in the old phase, then the post-event state.

use crate::model::{frozen_coordinates, Model};
use crate::solve::accelerations;

/// State of the first-order system: coordinates and their rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<const N: usize> {
    /// Generalized coordinates `q`.
    pub q: [f64; N],
    /// Rates `q'`.
    pub qd: [f64; N],
}

impl<const N: usize> Default for State<N> {
    fn default() -> Self {
        Self::zeros()
    }
}

impl<const N: usize> State<N> {
    /// A state from coordinates and rates.
    pub const fn new(q: [f64; N], qd: [f64; N]) -> Self {
        Self { q, qd }
    }

    /// The zero state.
    pub const fn zeros() -> Self {
        Self {
            q: [0.0; N],
            qd: [0.0; N],
        }
    }

    /// `self += a x`.
    pub fn axpy(&mut self, a: f64, x: &State<N>) {
        for i in 0..N {
            self.q[i] += a * x.q[i];
            self.qd[i] += a * x.qd[i];
        }
    }

    /// `self + a x`.
    pub fn plus(&self, a: f64, x: &State<N>) -> State<N> {
        let mut out = *self;
        out.axpy(a, x);
        out
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qd.iter()).all(|v| v.is_finite())
    }

    /// Component `i` of the flattened state `(q, qd)`, `0 <= i < 2N`.
    pub fn get(&self, i: usize) -> f64 {
        if i < N {
            self.q[i]
        } else {
            self.qd[i - N]
        }
    }
}

/// What was found non-finite by [`SimError::NonFinite`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// A coordinate of the state.
    Position,
    /// A rate of the state.
    Rate,
    /// A row of the mass matrix returned by the model.
    MassMatrix,
    /// An entry of the right-hand side `S` returned by the model.
    RightHandSide,
}

impl std::fmt::Display for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Quantity::Position => "position",
            Quantity::Rate => "rate",
            Quantity::MassMatrix => "mass-matrix row",
            Quantity::RightHandSide => "right-hand side",
        })
    }
}

/// Everything that can stop an integration.
///
/// The variants carry the numbers needed to reproduce the failure; the state
/// arrays are `[f64; N]`, so building an error never allocates.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError<const N: usize> {
    /// A NaN or infinity in the state or in what the model returned.
    #[error("non-finite {quantity} of coordinate `{name}` (index {index}) at t = {t}; q = {q:?}, qd = {qd:?}")]
    NonFinite {
        /// Time of the evaluation.
        t: f64,
        /// Index of the coordinate (row of `A`, entry of `S`, of `q` or `qd`).
        index: usize,
        /// Name of that coordinate.
        name: &'static str,
        /// Which quantity was not finite.
        quantity: Quantity,
        /// Coordinates at the evaluation.
        q: [f64; N],
        /// Rates at the evaluation.
        qd: [f64; N],
    },
    /// The adaptive step size fell below what the time resolution allows.
    #[error("step size underflow at t = {t}: h = {h:e}")]
    StepSizeUnderflow {
        /// Time at the start of the failed step.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// Neither Cholesky nor LU could solve `A q'' = S`.
    #[error("singular mass matrix at t = {t}; q = {q:?}, qd = {qd:?}")]
    SingularMassMatrix {
        /// Time of the evaluation.
        t: f64,
        /// Coordinates at the evaluation.
        q: [f64; N],
        /// Rates at the evaluation.
        qd: [f64; N],
    },
    /// The end time is before the start time, or one of them is not finite.
    #[error("end time {t_end} is before start time {t0} (or not finite)")]
    EndBeforeStart {
        /// Start time.
        t0: f64,
        /// End time.
        t_end: f64,
    },
    /// Tolerances must be finite, non-negative and not both zero.
    #[error("invalid tolerances rtol = {rtol}, atol = {atol} (need finite, >= 0, not both 0)")]
    InvalidTolerance {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// A step size (fixed, initial or maximum) that is not finite and positive.
    #[error("invalid step size {name} = {h} (need finite and > 0)")]
    InvalidStepSize {
        /// Which option (`"h"`, `"h_init"`, `"h_max"`).
        name: &'static str,
        /// The value given.
        h: f64,
    },
    /// Any other option out of its range.
    #[error("invalid option {name} = {value}: {expected}")]
    InvalidOption {
        /// Which option.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The run took more steps than allowed.
    #[error("too many steps ({steps}) before reaching the end, at t = {t}")]
    TooManySteps {
        /// Time reached.
        t: f64,
        /// Steps taken.
        steps: usize,
    },
}

/// Interpolation asked outside the last step.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("cannot interpolate at t = {t}: the last step covers [{start}, {end}]")]
pub struct OutOfRange {
    /// Requested time.
    pub t: f64,
    /// Start of the interval covered.
    pub start: f64,
    /// End of the interval covered.
    pub end: f64,
}

/// Work counters of a stepper.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps (a step truncated at an event counts as one).
    pub steps: usize,
    /// Rejected step attempts (adaptive methods only): by the error
    /// estimate, or because an evaluation in a trial stage failed.
    pub rejected_steps: usize,
    /// Evaluations of `A` and `S` (each one solve for `q''`).
    pub rhs_evaluations: usize,
    /// Evaluations of the event functions (all of them at once counts one).
    pub event_evaluations: usize,
}

/// Why [`Stepper::step`] returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepOutcome {
    /// An ordinary accepted step; the end time is not reached yet.
    Step,
    /// An event fired: the step was truncated at time `t`. `index` is the
    /// event located first; [`Stepper::fired_events`] lists every event that
    /// fired at `t`. If `terminal`, the stepper is done; otherwise the
    /// transition is pending (see the module docs).
    Event {
        /// Index (in `info().events`) of the event.
        index: usize,
        /// Time of the event.
        t: f64,
        /// Whether one of the events that fired is terminal.
        terminal: bool,
    },
    /// The end time is reached (by this step or an earlier one). Further
    /// calls keep returning `Finished` without moving.
    Finished,
}

/// A one-step integrator for a [`Model`] with events and dense output.
pub trait Stepper<const N: usize> {
    /// The model type integrated.
    type Model: Model<N>;

    /// Takes one accepted step (applying a pending transition first).
    /// Never allocates.
    fn step(&mut self) -> Result<StepOutcome, SimError<N>>;
    /// Current time.
    fn t(&self) -> f64;
    /// End time of the run.
    fn t_end(&self) -> f64;
    /// Current state.
    fn state(&self) -> &State<N>;
    /// Interval `(start, end)` covered by the last step (`end == t()`;
    /// empty right after construction or after a transition).
    fn last_step(&self) -> (f64, f64);
    /// State at time `t` inside the last step, from the method's
    /// interpolant. Never allocates.
    fn interpolate(&self, t: f64) -> Result<State<N>, OutOfRange>;
    /// Work counters.
    fn stats(&self) -> Stats;
    /// Events that fired in the last [`StepOutcome::Event`], first the one
    /// located first, then the others in index order.
    fn fired_events(&self) -> &[usize];
    /// Whether an event transition waits to be applied.
    fn has_pending_event(&self) -> bool;
    /// Applies the pending transition, if any: for each fired event in
    /// [`Stepper::fired_events`] order that is still watched, switches to its
    /// `to_phase`; then zeroes the rates of the coordinates frozen in the
    /// resulting phase and restarts the method at the current time.
    fn apply_pending_event(&mut self) -> Result<(), SimError<N>>;
    /// Whether the run is over (end time reached or terminal event).
    fn is_done(&self) -> bool;
    /// The model.
    fn model(&self) -> &Self::Model;
}

/// Derivative `f(t, y) = (q', q'')` of the first-order system.
pub fn derivative<const N: usize, M: Model<N> + ?Sized>(
    model: &M,
    t: f64,
    y: &State<N>,
) -> Result<State<N>, SimError<N>> {
    let qdd = accelerations(model, t, y)?;
    Ok(State { q: y.qd, qd: qdd })
}

/// Sets to zero the rates of the coordinates frozen in the model's current
/// phase.
pub fn zero_frozen_rates<const N: usize, M: Model<N> + ?Sized>(model: &M, y: &mut State<N>) {
    for &i in frozen_coordinates(model) {
        if i < N {
            y.qd[i] = 0.0;
        }
    }
}

/// Checks that `t0` and `t_end` are finite and `t_end >= t0`.
pub fn check_times<const N: usize>(t0: f64, t_end: f64) -> Result<(), SimError<N>> {
    if t0.is_finite() && t_end.is_finite() && t_end >= t0 {
        Ok(())
    } else {
        Err(SimError::EndBeforeStart { t0, t_end })
    }
}

/// State shared by the steppers: time, state, derivative, events.
#[derive(Debug)]
pub(crate) struct Core<M, const N: usize> {
    pub model: M,
    pub t: f64,
    pub y: State<N>,
    /// Derivative at `(t, y)`; stale while a transition is pending.
    pub dy: State<N>,
    /// Start of the last step.
    pub t_prev: f64,
    /// Whether the method's interpolant covers `[t_prev, t]`.
    pub interp_valid: bool,
    pub t_end: f64,
    pub stats: Stats,
    pub events: crate::events::EventLocator,
    pub pending: bool,
    pub done: bool,
}

impl<M: Model<N>, const N: usize> Core<M, N> {
    /// Validates the times, zeroes the rates frozen in the initial phase,
    /// evaluates the initial derivative and event functions.
    pub fn new(model: M, t0: f64, y0: State<N>, t_end: f64) -> Result<Self, SimError<N>> {
        check_times(t0, t_end)?;
        let mut y = y0;
        zero_frozen_rates(&model, &mut y);
        let dy = derivative(&model, t0, &y)?;
        let mut events = crate::events::EventLocator::new(model.info().events.len());
        events.reset(&model, t0, &y);
        Ok(Self {
            model,
            t: t0,
            y,
            dy,
            t_prev: t0,
            interp_valid: false,
            t_end,
            stats: Stats {
                rhs_evaluations: 1,
                ..Stats::default()
            },
            events,
            pending: false,
            done: t_end <= t0,
        })
    }

    /// Evaluates the derivative, counting it.
    pub fn eval(&mut self, t: f64, y: &State<N>) -> Result<State<N>, SimError<N>> {
        self.stats.rhs_evaluations += 1;
        derivative(&self.model, t, y)
    }

    /// Start of every `step()`: returns `Some(outcome)` if there is nothing
    /// to integrate, after applying a pending transition.
    pub fn begin_step(&mut self) -> Result<Option<StepOutcome>, SimError<N>> {
        if self.done {
            return Ok(Some(StepOutcome::Finished));
        }
        if self.pending {
            self.apply_pending()?;
        }
        // Less than a few ulps left (after an event just before the end):
        // nothing that a step could resolve.
        let ulps = 4.0 * f64::EPSILON * self.t.abs().max(self.t_end.abs());
        if self.t_end - self.t <= ulps {
            self.done = true;
            return Ok(Some(StepOutcome::Finished));
        }
        Ok(None)
    }

    /// Applies the pending transition and restarts at the current time.
    pub fn apply_pending(&mut self) -> Result<(), SimError<N>> {
        if !self.pending {
            return Ok(());
        }
        self.pending = false;
        let info = self.model.info();
        for k in 0..self.events.fired().len() {
            let i = self.events.fired()[k];
            let ev = &info.events[i];
            if crate::events::is_watched(ev, self.model.phase()) {
                if let Some(p) = ev.to_phase {
                    self.model.set_phase(p);
                }
            }
        }
        zero_frozen_rates(&self.model, &mut self.y);
        let y = self.y;
        self.dy = self.eval(self.t, &y)?;
        self.events.reset(&self.model, self.t, &self.y);
        self.t_prev = self.t;
        self.interp_valid = false;
        Ok(())
    }

    /// End of every accepted step `[t, t_new]`: looks for events with the
    /// method's interpolant `interp`, truncates the step at the earliest one,
    /// or moves to `(t_new, y_new, dy_new)`.
    pub fn finish_step<F: Fn(f64) -> State<N>>(
        &mut self,
        t_new: f64,
        y_new: State<N>,
        dy_new: State<N>,
        interp: F,
    ) -> StepOutcome {
        self.stats.steps += 1;
        let t_old = self.t;
        self.t_prev = t_old;
        self.interp_valid = true;
        if let Some(hit) = self
            .events
            .check(&self.model, t_old, t_new, &y_new, &interp)
        {
            self.t = hit.t;
            self.y = hit.state;
            let terminal = self
                .events
                .fired()
                .iter()
                .any(|&i| self.model.info().events[i].terminal);
            if terminal {
                self.done = true;
            } else {
                self.pending = true;
            }
            return StepOutcome::Event {
                index: hit.index,
                t: hit.t,
                terminal,
            };
        }
        self.t = t_new;
        self.y = y_new;
        self.dy = dy_new;
        if self.t >= self.t_end {
            self.done = true;
            StepOutcome::Finished
        } else {
            StepOutcome::Step
        }
    }

    /// Checks that `t` lies in the interval of the last step.
    pub fn check_range(&self, t: f64) -> Result<bool, OutOfRange> {
        let (a, b) = (self.t_prev, self.t);
        let slack = 4.0 * f64::EPSILON * a.abs().max(b.abs());
        if !self.interp_valid || b <= a {
            if (t - b).abs() <= slack {
                return Ok(false);
            }
            return Err(OutOfRange {
                t,
                start: b,
                end: b,
            });
        }
        if t == b {
            // The step's end: the state itself, not the interpolant's
            // rounding of it.
            return Ok(false);
        }
        if t >= a - slack && t <= b + slack {
            Ok(true)
        } else {
            Err(OutOfRange {
                t,
                start: a,
                end: b,
            })
        }
    }

    /// Counters, with the event evaluations of the locator.
    pub fn stats(&self) -> Stats {
        Stats {
            event_evaluations: self.events.evaluations(),
            ..self.stats
        }
    }
}
