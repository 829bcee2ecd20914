//! Adaptive Dormand-Prince 5(4) with dense output, after Hairer, Nørsett
//! and Wanner, *Solving Ordinary Differential Equations I*, and their code
//! `DOPRI5`.
//!
//! * Seven stages, first same as last (FSAL): the derivative at the end of
//!   an accepted step is the first stage of the next, so a step costs six
//!   evaluations of `A` and `S`.
//! * Error control on the embedded 4th-order solution: the error of a step
//!   is the root mean square over the `2N` components of
//!   `err_i / (atol + rtol max(|y_i|, |y_new_i|))`, and the step is accepted
//!   when it is at most 1.
//! * Step-size controller with Hairer's stabilisation (`beta`, a PI
//!   controller): `h_new = h / clamp(err^(0.2 - 0.75 beta) / err_old^beta / safety, 1/fac_max, 1/fac_min)`;
//!   after a rejection the step may not grow in the next attempt.
//! * Initial step as in Hairer's `HINIT` when none is given.
//! * Dense output: the standard 4th-order continuous extension
//!   (`CONTD5`), valid anywhere inside the last step.
//! * Step-size underflow when `0.1 |h| <= eps max(|t|, |t_stop|)`.
//! * A stop time that no step passes: the step that would pass it is
//!   shortened to land on it; it can be moved later
//!   ([`Stepper::set_stop_time`]) and the steps go on with the controller's
//!   proposal.
//! * After an event transition the method restarts as on a new initial
//!   value problem: the controller's history is dropped and the next step is
//!   chosen afresh by `HINIT`, from the state and the derivative in the new
//!   phase (but not below a hundred times the step-size underflow limit),
//!   at the first `step()` after the transition, so for the stop time in
//!   force then (a driver that moves the stop time at a transition gets the
//!   same restart as a fresh stepper started there).
//!   The step size proposed before the event belongs to the step that
//!   the event truncated (which may be much longer than the part of it that
//!   was kept, and was sized for the old phase's dynamics); reusing it would
//!   throw the first step of the new phase far out, up to the end time.
//! * An evaluation that meets a NaN or an infinity, or a singular mass
//!   matrix, in a trial stage (stages 2 to 7 of an attempt, the last one
//!   being the candidate new state) is a rejected step: the step is divided
//!   by 4 and retried, and may not grow in the next accepted step. Too large
//!   a trial step can throw its stages out of the region where the model is
//!   defined even though the solution never goes there. The run ends with
//!   that evaluation error (carrying the failing stage's time and state)
//!   only when the retries make the step size underflow, that is when the
//!   solution itself reaches the failure; evaluations at an accepted state
//!   (the initial state, the state after a transition) that fail end the run
//!   at once. `HINIT`'s probe evaluation is retried closer in the same way.

use crate::error::{OutOfRange, SimError};
use crate::model::Model;
use crate::state::State;
use crate::stepper::{Core, Stats, StepOutcome, Stepper};

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Options of [`Dopri5`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5Options {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Initial step; `None` for Hairer's automatic choice. Only the first
    /// step of the run: after an event transition the step is always chosen
    /// automatically, in the new phase.
    pub h_init: Option<f64>,
    /// Maximum step (`f64::INFINITY` for none).
    pub h_max: f64,
    /// Safety factor of the controller, in `(0, 1)`; default 0.9.
    pub safety: f64,
    /// Smallest factor by which a step may shrink, in `(0, 1]`; default 0.2.
    pub fac_min: f64,
    /// Largest factor by which a step may grow, `>= 1`; default 10.
    pub fac_max: f64,
    /// Stabilisation exponent of the PI controller, in `[0, 0.2]`; default
    /// 0.04 (0 gives the classical controller).
    pub beta: f64,
}

impl Default for Dopri5Options {
    fn default() -> Self {
        Self {
            rtol: 1e-8,
            atol: 1e-10,
            h_init: None,
            h_max: f64::INFINITY,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
            beta: 0.04,
        }
    }
}

impl Dopri5Options {
    /// Default options with the given tolerances.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            ..Self::default()
        }
    }

    /// Checks every option against its range.
    pub fn validate<const N: usize>(&self) -> Result<(), SimError<N>> {
        let (rtol, atol) = (self.rtol, self.atol);
        if !(rtol.is_finite() && atol.is_finite() && rtol >= 0.0 && atol >= 0.0)
            || (rtol == 0.0 && atol == 0.0)
        {
            return Err(SimError::InvalidTolerance { rtol, atol });
        }
        if let Some(h) = self.h_init {
            if !(h.is_finite() && h > 0.0) {
                return Err(SimError::InvalidStepSize { name: "h_init", h });
            }
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
            return Err(SimError::InvalidStepSize {
                name: "h_max",
                h: self.h_max,
            });
        }
        let bad = |name, value, expected| SimError::InvalidOption {
            name,
            value,
            expected,
        };
        if !(self.safety > 0.0 && self.safety < 1.0) {
            return Err(bad("safety", self.safety, "in (0, 1)"));
        }
        if !(self.fac_min > 0.0 && self.fac_min <= 1.0) {
            return Err(bad("fac_min", self.fac_min, "in (0, 1]"));
        }
        if !(self.fac_max >= 1.0 && self.fac_max.is_finite()) {
            return Err(bad("fac_max", self.fac_max, "finite and >= 1"));
        }
        if !(0.0..=0.2).contains(&self.beta) {
            return Err(bad("beta", self.beta, "in [0, 0.2]"));
        }
        Ok(())
    }
}

/// Coefficients of the continuous extension on one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dense5<const N: usize> {
    /// Start of the step.
    pub t0: f64,
    /// Length of the step.
    pub h: f64,
    /// `rcont1..rcont5` of Hairer's code.
    pub r: [State<N>; 5],
}

impl<const N: usize> Dense5<N> {
    /// Value at `t` (meaningful inside `[t0, t0 + h]`).
    pub fn eval(&self, t: f64) -> State<N> {
        if self.h == 0.0 {
            return self.r[0];
        }
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        let [r1, r2, r3, r4, r5] = &self.r;
        let mut out = State::zeros();
        for i in 0..N {
            out.q[i] = r1.q[i] + th * (r2.q[i] + th1 * (r3.q[i] + th * (r4.q[i] + th1 * r5.q[i])));
            out.qd[i] =
                r1.qd[i] + th * (r2.qd[i] + th1 * (r3.qd[i] + th * (r4.qd[i] + th1 * r5.qd[i])));
        }
        out
    }
}

/// Adaptive Dormand-Prince 5(4) stepper owning its model (pass `&mut model`
/// to keep the model).
#[derive(Debug)]
pub struct Dopri5<M, const N: usize> {
    core: Core<M, N>,
    opts: Dopri5Options,
    /// Step to try next.
    h: f64,
    /// Error of the last accepted step (for the PI controller).
    err_old: f64,
    /// Whether the last attempt was rejected.
    rejected: bool,
    /// Whether the next step chooses its size afresh (after a transition).
    restart: bool,
    dense: Dense5<N>,
}

impl<M: Model<N>, const N: usize> Dopri5<M, N> {
    /// A stepper from `(t0, y0)` with the stop time `t_stop`, events enabled.
    ///
    /// The rates of the coordinates frozen in the model's current phase are
    /// set to zero. Evaluates the derivative and event functions at `t0`,
    /// and, without `h_init`, one more derivative for the initial step (the
    /// same two evaluations are made after every event transition, the
    /// second one at the next step).
    /// Errors: [`SimError::EndBeforeStart`], [`SimError::InvalidTolerance`],
    /// [`SimError::InvalidStepSize`], [`SimError::InvalidOption`], or an
    /// evaluation error.
    pub fn new(
        model: M,
        t0: f64,
        y0: State<N>,
        t_stop: f64,
        opts: Dopri5Options,
    ) -> Result<Self, SimError<N>> {
        opts.validate::<N>()?;
        let core = Core::new(model, t0, y0, t_stop)?;
        let dense = Dense5 {
            t0,
            h: 0.0,
            r: [
                core.y,
                State::zeros(),
                State::zeros(),
                State::zeros(),
                State::zeros(),
            ],
        };
        let mut s = Self {
            core,
            opts,
            h: 0.0,
            err_old: 1e-4,
            rejected: false,
            restart: false,
            dense,
        };
        s.h = match opts.h_init {
            Some(h) => h.min(opts.h_max),
            None if s.core.at_stop() => {
                // Nothing to integrate yet: the first step after the stop
                // time is moved chooses its size.
                s.restart = true;
                opts.h_max.min(1.0)
            }
            None => s.initial_step()?,
        };
        Ok(s)
    }

    /// Hairer's `HINIT`: a step whose explicit-Euler error estimate matches
    /// the tolerance, at most 100 times the first guess and at most `h_max`.
    fn initial_step(&mut self) -> Result<f64, SimError<N>> {
        let c = &mut self.core;
        let (t, y, f0) = (c.t, c.y, c.dy);
        let (rtol, atol) = (self.opts.rtol, self.opts.atol);
        let span = c.stop - t;
        let hmax = self.opts.h_max.min(span);
        let mut dnf = 0.0;
        let mut dny = 0.0;
        for i in 0..2 * N {
            let sk = atol + rtol * y.get(i).abs();
            dnf += (f0.get(i) / sk).powi(2);
            dny += (y.get(i) / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(hmax);
        // The explicit-Euler probe is a trial state too: if the model is not
        // defined there, probe closer (a quarter of the way each time).
        let h_min_scale = t.abs().max(c.stop.abs());
        let f1 = loop {
            match c.eval(t + h, &y.plus(h, &f0)) {
                Ok(f1) => break f1,
                Err(e) => {
                    h *= 0.25;
                    if 0.1 * h <= f64::EPSILON * h_min_scale {
                        return Err(e);
                    }
                }
            }
        };
        let mut der2 = 0.0;
        for i in 0..2 * N {
            let sk = atol + rtol * y.get(i).abs();
            der2 += ((f1.get(i) - f0.get(i)) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        let der12 = der2.max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(0.2)
        };
        Ok((100.0 * h).min(h1).min(hmax))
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

    /// The step size that the next step will try (after a transition, the
    /// next step chooses it afresh).
    pub fn next_step_size(&self) -> f64 {
        self.h
    }

    /// The options.
    pub fn options(&self) -> &Dopri5Options {
        &self.opts
    }

    /// Gives the model back.
    pub fn into_model(self) -> M {
        self.core.model
    }

    /// Applies the pending transition, if any, and restarts the method at
    /// the event: the controller's history is dropped and the next step is
    /// chosen afresh (`HINIT`, at that step) from the state and derivative
    /// in the new phase.
    fn transition(&mut self) -> Result<(), SimError<N>> {
        if !self.core.pending {
            return Ok(());
        }
        self.core.apply_pending()?;
        self.err_old = 1e-4;
        self.rejected = false;
        self.restart = true;
        Ok(())
    }

    /// The restart step after a transition, for the current stop time.
    fn restart_step(&mut self) -> Result<(), SimError<N>> {
        self.restart = false;
        let c = &self.core;
        let scale = c.t.abs().max(c.stop.abs());
        let span = c.stop - c.t;
        // HINIT's `0.01 |y| / |f|` can fall below the resolution of `t` for
        // a state of rounding noise (a coordinate at rest at zero) with a
        // large derivative; start a hundred times above the underflow limit
        // instead, the controller grows from there.
        let floor = (1e3 * f64::EPSILON * scale).min(span);
        self.h = self.initial_step()?.max(floor);
        Ok(())
    }

    /// Stages 2 to 7 of the attempt `[t, t + h]` from `(y, k1)`, ending at
    /// `t_new` (`t + h`, or the stop time exactly). Returns the
    /// stages `k2..k7` and the candidate state, or the first evaluation
    /// error.
    fn attempt(
        c: &mut Core<M, N>,
        t: f64,
        h: f64,
        t_new: f64,
        y: &State<N>,
        k1: &State<N>,
    ) -> Result<([State<N>; 6], State<N>), SimError<N>> {
        let mut ys = *y;
        ys.axpy(h * A21, k1);
        let k2 = c.eval(t + C2 * h, &ys)?;
        let mut ys = *y;
        ys.axpy(h * A31, k1);
        ys.axpy(h * A32, &k2);
        let k3 = c.eval(t + C3 * h, &ys)?;
        let mut ys = *y;
        ys.axpy(h * A41, k1);
        ys.axpy(h * A42, &k2);
        ys.axpy(h * A43, &k3);
        let k4 = c.eval(t + C4 * h, &ys)?;
        let mut ys = *y;
        ys.axpy(h * A51, k1);
        ys.axpy(h * A52, &k2);
        ys.axpy(h * A53, &k3);
        ys.axpy(h * A54, &k4);
        let k5 = c.eval(t + C5 * h, &ys)?;
        let mut ys = *y;
        ys.axpy(h * A61, k1);
        ys.axpy(h * A62, &k2);
        ys.axpy(h * A63, &k3);
        ys.axpy(h * A64, &k4);
        ys.axpy(h * A65, &k5);
        let k6 = c.eval(t + h, &ys)?;
        let mut y_new = *y;
        y_new.axpy(h * A71, k1);
        y_new.axpy(h * A73, &k3);
        y_new.axpy(h * A74, &k4);
        y_new.axpy(h * A75, &k5);
        y_new.axpy(h * A76, &k6);
        let k7 = c.eval(t_new, &y_new)?;
        Ok(([k2, k3, k4, k5, k6, k7], y_new))
    }
}

impl<M: Model<N>, const N: usize> Stepper<N> for Dopri5<M, N> {
    type Model = M;

    fn step(&mut self) -> Result<StepOutcome, SimError<N>> {
        if self.core.pending {
            self.transition()?;
        }
        if let Some(outcome) = self.core.begin_step()? {
            return Ok(outcome);
        }
        if self.restart {
            self.restart_step()?;
        }
        let o = self.opts;
        let expo1 = 0.2 - o.beta * 0.75;
        let c = &mut self.core;
        let t = c.t;
        let y = c.y;
        let k1 = c.dy;
        let h_min_scale = t.abs().max(c.stop.abs());
        // The evaluation error of the last failed attempt of this step.
        let mut failure: Option<SimError<N>> = None;
        loop {
            let mut h = self.h.min(o.h_max);
            if 0.1 * h.abs() <= f64::EPSILON * h_min_scale || h.is_nan() || h <= 0.0 {
                // Retrying smaller no longer helps: if the attempts failed in
                // an evaluation, the solution itself has reached the failure,
                // and that error says where.
                return Err(failure.unwrap_or(SimError::StepSizeUnderflow { t, h }));
            }
            let mut t_new = t + h;
            if t + 1.01 * h >= c.stop {
                h = c.stop - t;
                t_new = c.stop;
            }
            let ([_, k3, k4, k5, k6, k7], y_new) = match Self::attempt(c, t, h, t_new, &y, &k1) {
                Ok(stages) => stages,
                Err(e) => {
                    // A trial stage outside the model's domain: too long a
                    // step, not a failure of the solution.
                    c.stats.rejected_steps += 1;
                    self.rejected = true;
                    self.h = 0.25 * h;
                    failure = Some(e);
                    continue;
                }
            };
            let mut sum = 0.0;
            for i in 0..2 * N {
                let e = h
                    * (E1 * k1.get(i)
                        + E3 * k3.get(i)
                        + E4 * k4.get(i)
                        + E5 * k5.get(i)
                        + E6 * k6.get(i)
                        + E7 * k7.get(i));
                let sk = o.atol + o.rtol * y.get(i).abs().max(y_new.get(i).abs());
                sum += (e / sk).powi(2);
            }
            let err = if N == 0 {
                0.0
            } else {
                (sum / (2 * N) as f64).sqrt()
            };
            let err = if err.is_nan() { f64::INFINITY } else { err };
            let fac11 = err.powf(expo1);
            if err <= 1.0 {
                let fac = (fac11 / self.err_old.powf(o.beta) / o.safety)
                    .clamp(1.0 / o.fac_max, 1.0 / o.fac_min);
                let mut h_next = h / fac;
                if self.rejected {
                    h_next = h_next.min(h);
                }
                self.err_old = err.max(1e-4);
                self.rejected = false;
                self.h = h_next;
                let ydiff = State {
                    q: std::array::from_fn(|i| y_new.q[i] - y.q[i]),
                    qd: std::array::from_fn(|i| y_new.qd[i] - y.qd[i]),
                };
                let mut bspl = State::zeros();
                bspl.axpy(h, &k1);
                bspl.axpy(-1.0, &ydiff);
                let mut r4 = ydiff.plus(-h, &k7);
                r4.axpy(-1.0, &bspl);
                let mut r5 = State::zeros();
                r5.axpy(h * D1, &k1);
                r5.axpy(h * D3, &k3);
                r5.axpy(h * D4, &k4);
                r5.axpy(h * D5, &k5);
                r5.axpy(h * D6, &k6);
                r5.axpy(h * D7, &k7);
                self.dense = Dense5 {
                    t0: t,
                    h,
                    r: [y, ydiff, bspl, r4, r5],
                };
                let dense = &self.dense;
                return Ok(self.core.finish_step(t_new, y_new, k7, |s| dense.eval(s)));
            }
            c.stats.rejected_steps += 1;
            self.rejected = true;
            self.h = h / (fac11 / o.safety).min(1.0 / o.fac_min);
        }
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
        // The dynamics may jump at a transition, and the step size in hand
        // was proposed for the step that the event truncated: restart.
        self.transition()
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
