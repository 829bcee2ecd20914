//! Classical fixed-step fourth-order Runge-Kutta, the paper's method.
//!
//! Each step uses the derivative at its start (kept from the previous
//! step), three new stages, and one more evaluation at the new state, which
//! is both the first stage of the next step and the end slope of the step's
//! interpolant: four evaluations of `A` and `S` per step. The interpolant is
//! the cubic Hermite polynomial through the end states and derivatives,
//! third-order accurate inside the step (local error `O(h^4)`), which is what
//! event location and output on a time grid use.
//!
//! A step that would pass the stop time is shortened to land on it exactly;
//! a step that would leave less than `1e-6 h` before it is stretched to it.
//! When the stop time is moved later, the steps of `h` go on from there.
//!
//! The step is the caller's and there is no error estimate to reject a step
//! with, so an evaluation that meets a NaN or an infinity, or a singular
//! mass matrix, in any stage ends the run at once with that error (carrying
//! the stage's time and state). Unlike [`crate::Dopri5`], which takes such a
//! trial stage as a rejected step and retries smaller, RK4 does not change
//! the step it was given: if a stage leaves the region where the model is
//! defined, the step is too large for the model.

use crate::error::{OutOfRange, SimError};
use crate::model::Model;
use crate::state::State;
use crate::stepper::{Core, Stats, StepOutcome, Stepper};

/// Cubic Hermite interpolant on one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hermite<const N: usize> {
    /// Start of the step.
    pub t0: f64,
    /// Length of the step.
    pub h: f64,
    /// State at the start.
    pub y0: State<N>,
    /// Derivative at the start.
    pub f0: State<N>,
    /// State at the end.
    pub y1: State<N>,
    /// Derivative at the end.
    pub f1: State<N>,
}

impl<const N: usize> Hermite<N> {
    /// Value at `t` (meaningful inside `[t0, t0 + h]`).
    pub fn eval(&self, t: f64) -> State<N> {
        if self.h == 0.0 {
            return self.y0;
        }
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        // Written as y0 + h01 (y1 - y0) + ... (h00 = 1 - h01) so that a
        // constant (a frozen coordinate) is reproduced exactly.
        let h01 = s * s * (3.0 - 2.0 * s);
        let h10 = s * s1 * s1 * self.h;
        let h11 = -s * s * s1 * self.h;
        let mut out = State::zeros();
        for i in 0..N {
            out.q[i] = self.y0.q[i]
                + h01 * (self.y1.q[i] - self.y0.q[i])
                + h10 * self.f0.q[i]
                + h11 * self.f1.q[i];
            out.qd[i] = self.y0.qd[i]
                + h01 * (self.y1.qd[i] - self.y0.qd[i])
                + h10 * self.f0.qd[i]
                + h11 * self.f1.qd[i];
        }
        out
    }
}

/// Fixed-step classical RK4 stepper owning its model (pass `&mut model`
/// to keep the model).
#[derive(Debug)]
pub struct Rk4<M, const N: usize> {
    core: Core<M, N>,
    h: f64,
    dense: Hermite<N>,
}

impl<M: Model<N>, const N: usize> Rk4<M, N> {
    /// A stepper from `(t0, y0)` with step `h` and the stop time `t_stop`,
    /// events enabled.
    ///
    /// The rates of the coordinates frozen in the model's current phase are
    /// set to zero. Evaluates the derivative and the event functions at
    /// `t0`. Errors: [`SimError::EndBeforeStart`],
    /// [`SimError::InvalidStepSize`], or an evaluation error at `t0`.
    pub fn new(model: M, t0: f64, y0: State<N>, t_stop: f64, h: f64) -> Result<Self, SimError<N>> {
        if !(h.is_finite() && h > 0.0) {
            return Err(SimError::InvalidStepSize { name: "h", h });
        }
        let core = Core::new(model, t0, y0, t_stop)?;
        let dense = Hermite {
            t0,
            h: 0.0,
            y0: core.y,
            f0: core.dy,
            y1: core.y,
            f1: core.dy,
        };
        Ok(Self { core, h, dense })
    }

    /// Turns event location on or off (on by default); turned on, the
    /// event functions are evaluated at the current state.
    pub fn set_events_enabled(&mut self, enabled: bool) {
        let was = self.core.events.enabled();
        self.core.events.set_enabled(enabled);
        if enabled && !was {
            self.core
                .events
                .reset(&self.core.model, self.core.t, &self.core.y);
        }
    }

    /// Sets the width of the final bracket of event times (default `1e-12`).
    pub fn set_event_tolerance(&mut self, tol: f64) {
        self.core.events.set_tolerance(tol);
    }

    /// The step size.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Gives the model back.
    pub fn into_model(self) -> M {
        self.core.model
    }
}

impl<M: Model<N>, const N: usize> Stepper<N> for Rk4<M, N> {
    type Model = M;

    fn step(&mut self) -> Result<StepOutcome, SimError<N>> {
        if let Some(outcome) = self.core.begin_step()? {
            return Ok(outcome);
        }
        let c = &mut self.core;
        let t = c.t;
        let mut h = self.h;
        let mut t_new = t + h;
        if t_new >= c.stop - 1e-6 * h {
            t_new = c.stop;
            h = t_new - t;
        }
        let y = c.y;
        let k1 = c.dy;
        let k2 = c.eval(t + 0.5 * h, &y.plus(0.5 * h, &k1))?;
        let k3 = c.eval(t + 0.5 * h, &y.plus(0.5 * h, &k2))?;
        let k4 = c.eval(t_new, &y.plus(h, &k3))?;
        let mut y_new = y;
        for i in 0..N {
            y_new.q[i] += h / 6.0 * (k1.q[i] + 2.0 * (k2.q[i] + k3.q[i]) + k4.q[i]);
            y_new.qd[i] += h / 6.0 * (k1.qd[i] + 2.0 * (k2.qd[i] + k3.qd[i]) + k4.qd[i]);
        }
        let f_new = c.eval(t_new, &y_new)?;
        self.dense = Hermite {
            t0: t,
            h,
            y0: y,
            f0: k1,
            y1: y_new,
            f1: f_new,
        };
        let dense = &self.dense;
        Ok(self
            .core
            .finish_step(t_new, y_new, f_new, |s| dense.eval(s)))
    }

    fn t(&self) -> f64 {
        self.core.t
    }

    fn stop_time(&self) -> f64 {
        self.core.stop
    }

    fn set_stop_time(&mut self, t_stop: f64) -> Result<(), SimError<N>> {
        self.core.set_stop(t_stop)
    }

    fn state(&self) -> &State<N> {
        &self.core.y
    }

    fn last_step(&self) -> (f64, f64) {
        (self.core.t_prev, self.core.t)
    }

    fn interpolate(&self, t: f64) -> Result<State<N>, OutOfRange> {
        if self.core.check_range(t)? {
            Ok(self.dense.eval(t))
        } else {
            Ok(self.core.y)
        }
    }

    fn stats(&self) -> Stats {
        self.core.stats()
    }

    fn fired_events(&self) -> &[usize] {
        self.core.events.fired()
    }

    fn event_values(&self) -> &[f64] {
        self.core.events.values()
    }

    fn has_pending_event(&self) -> bool {
        self.core.pending
    }

    fn apply_pending_event(&mut self) -> Result<(), SimError<N>> {
        self.core.apply_pending()
    }

    fn is_done(&self) -> bool {
        self.core.is_done()
    }

    fn is_terminated(&self) -> bool {
        self.core.terminated
    }

    fn model(&self) -> &M {
        &self.core.model
    }
}
