//! The driver: integrate a model from an initial state to an end time and
//! record the run.
//!
//! [`simulate`] builds a stepper ([`Rk4`] or [`Dopri5`]) on `&mut model`,
//! steps it to the end time or a terminal event, and fills a [`Record`]:
//!
//! * the initial row at `t0` (rates frozen in the initial phase zeroed);
//! * rows on the output grid: after every accepted step
//!   ([`OutputGrid::EveryStep`]), or at `t0 + k dt` from the method's
//!   interpolant ([`OutputGrid::Uniform`]), plus a final row at the end
//!   time if it is not on the grid;
//! * at every event, whatever the grid: the row just before the transition
//!   (old phase) and, if the transition changed the phase or the state, the
//!   row just after it, both at the event time;
//! * the events fired, the stepper's counters and why the run stopped.
//!
//! The model is left in the phase the run ended in; set it back with
//! [`Model::set_phase`] before another run if needed. Raw coordinates are
//! recorded; see [`Record::displacements`] and [`Record::summary`] for
//! displacements from a reference such as the static equilibrium.
//!
//! The steppers never allocate while stepping; the driver's pushes into the
//! record's vectors do (amortised).

use crate::dopri5::{Dopri5, Dopri5Options};
use crate::error::SimError;
use crate::events::DEFAULT_EVENT_TOLERANCE;
use crate::model::Model;
use crate::ode::check_times;
use crate::record::{FiredEvent, Record, StopReason};
use crate::rk4::Rk4;
use crate::state::State;
use crate::stepper::{StepOutcome, Stepper};

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Classical fixed-step RK4 with step `h`.
    Rk4 {
        /// Step size.
        h: f64,
    },
    /// Adaptive Dormand-Prince 5(4) with the default controller settings of
    /// [`Dopri5Options`].
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Initial step; `None` for the automatic choice.
        h_init: Option<f64>,
        /// Maximum step (`f64::INFINITY` for none).
        h_max: f64,
    },
}

/// Which rows to record besides the initial, final and event rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutputGrid {
    /// A row after every accepted step.
    EveryStep,
    /// Rows at `t0 + k dt`, interpolated.
    Uniform {
        /// Interval of the grid (positive).
        dt: f64,
    },
}

/// Options of [`simulate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Integration method.
    pub integrator: Integrator,
    /// End time.
    pub t_end: f64,
    /// Output grid.
    pub output: OutputGrid,
    /// Whether events are located (default true). Without them phases never
    /// change and terminal events do not stop the run.
    pub events: bool,
    /// Width of the final bracket of event times (default `1e-12` s).
    pub event_tolerance: f64,
    /// Maximum accepted steps before [`SimError::TooManySteps`]
    /// (default 10 million).
    pub max_steps: usize,
}

impl SimOptions {
    /// Options with `integrator` and `t_end`, a row every step, events on.
    pub fn new(integrator: Integrator, t_end: f64) -> Self {
        Self {
            integrator,
            t_end,
            output: OutputGrid::EveryStep,
            events: true,
            event_tolerance: DEFAULT_EVENT_TOLERANCE,
            max_steps: 10_000_000,
        }
    }

    /// The same options with the output grid `output`.
    pub fn with_output(self, output: OutputGrid) -> Self {
        Self { output, ..self }
    }
}

/// Integrates `model` from `(t0, q0, qd0)` to `options.t_end` and records
/// the run (see the module docs).
///
/// Errors: every [`SimError`]: bad times, tolerances, step sizes or output
/// interval before anything runs; non-finite values, a singular mass
/// matrix, step-size underflow or too many steps while running.
pub fn simulate<const N: usize, M: Model<N> + ?Sized>(
    model: &mut M,
    t0: f64,
    q0: [f64; N],
    qd0: [f64; N],
    options: &SimOptions,
) -> Result<Record<N>, SimError<N>> {
    check_times::<N>(t0, options.t_end)?;
    if let OutputGrid::Uniform { dt } = options.output {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::InvalidOption {
                name: "dt",
                value: dt,
                expected: "finite and > 0",
            });
        }
    }
    if options.event_tolerance.is_nan() || options.event_tolerance <= 0.0 {
        return Err(SimError::InvalidOption {
            name: "event_tolerance",
            value: options.event_tolerance,
            expected: "> 0",
        });
    }
    let y0 = State::new(q0, qd0);
    let info = model.info();
    let mut record = Record::new(info);
    match options.integrator {
        Integrator::Rk4 { h } => {
            let mut st = Rk4::new(&mut *model, t0, y0, options.t_end, h)?;
            st.set_events_enabled(options.events);
            st.set_event_tolerance(options.event_tolerance);
            drive(&mut st, options, &mut record)?;
        }
        Integrator::Dopri5 {
            rtol,
            atol,
            h_init,
            h_max,
        } => {
            let opts = Dopri5Options {
                rtol,
                atol,
                h_init,
                h_max,
                ..Dopri5Options::default()
            };
            let mut st = Dopri5::new(&mut *model, t0, y0, options.t_end, opts)?;
            st.set_events_enabled(options.events);
            st.set_event_tolerance(options.event_tolerance);
            drive(&mut st, options, &mut record)?;
        }
    }
    Ok(record)
}

/// Appends the row `(t, y)` with the model's outputs in its current phase.
fn push_row<const N: usize, M: Model<N> + ?Sized>(
    record: &mut Record<N>,
    model: &M,
    t: f64,
    y: &State<N>,
) {
    record.times.push(t);
    record.q.push(y.q);
    record.qd.push(y.qd);
    record.phases.push(model.phase());
    let start = record.outputs.len();
    record.outputs.resize(start + record.n_outputs, 0.0);
    model.outputs(t, &y.q, &y.qd, &mut record.outputs[start..]);
}

/// Rows of the uniform grid `t0 + k dt`.
struct Grid {
    t0: f64,
    dt: f64,
    next: u64,
}

impl Grid {
    fn time(&self) -> f64 {
        self.t0 + self.next as f64 * self.dt
    }
}

/// Records the grid rows in `(last recorded, up_to]` of the last step.
fn record_interval<const N: usize, S: Stepper<N>>(
    st: &S,
    grid: &mut Option<Grid>,
    record: &mut Record<N>,
    up_to: f64,
) {
    let last = record.times.last().copied().unwrap_or(f64::NEG_INFINITY);
    match grid {
        None => {
            if up_to > last {
                push_row(record, st.model(), up_to, st.state());
            }
        }
        Some(g) => loop {
            let tg = g.time();
            if tg > up_to {
                break;
            }
            g.next += 1;
            if tg <= *record.times.last().unwrap_or(&f64::NEG_INFINITY) {
                continue;
            }
            // Grid points are inside the last step by construction.
            let y = st.interpolate(tg).unwrap_or(*st.state());
            push_row(record, st.model(), tg, &y);
        },
    }
}

fn drive<const N: usize, S: Stepper<N>>(
    st: &mut S,
    options: &SimOptions,
    record: &mut Record<N>,
) -> Result<(), SimError<N>> {
    let t0 = st.t();
    push_row(record, st.model(), t0, st.state());
    let mut grid = match options.output {
        OutputGrid::EveryStep => None,
        OutputGrid::Uniform { dt } => Some(Grid { t0, dt, next: 1 }),
    };
    loop {
        let steps = st.stats().steps;
        if steps >= options.max_steps && !st.is_done() {
            record.stats = st.stats();
            return Err(SimError::TooManySteps { t: st.t(), steps });
        }
        match st.step()? {
            StepOutcome::Step => record_interval(st, &mut grid, record, st.t()),
            StepOutcome::Finished => {
                record_interval(st, &mut grid, record, st.t());
                let last = *record.times.last().unwrap_or(&f64::NEG_INFINITY);
                let t = st.t();
                let dt = match options.output {
                    OutputGrid::Uniform { dt } => dt,
                    OutputGrid::EveryStep => 0.0,
                };
                if t > last + 1e-9 * dt {
                    push_row(record, st.model(), t, st.state());
                }
                record.stop = StopReason::EndTime;
                break;
            }
            StepOutcome::Event { index, t, terminal } => {
                if let Some(g) = &grid {
                    if g.time() <= t {
                        record_interval(st, &mut grid, record, t);
                    }
                }
                if record.times.last() != Some(&t) {
                    push_row(record, st.model(), t, st.state());
                }
                let phase_before = st.model().phase();
                let y_before = *st.state();
                let first = record.events.len();
                for &i in st.fired_events() {
                    let ev = &record.info.events[i];
                    record.events.push(FiredEvent {
                        index: i,
                        name: ev.name,
                        t,
                        q: y_before.q,
                        qd: y_before.qd,
                        phase_before,
                        phase_after: phase_before,
                        terminal: ev.terminal,
                    });
                }
                if terminal {
                    record.stop = StopReason::TerminalEvent(index);
                    break;
                }
                st.apply_pending_event()?;
                let phase_after = st.model().phase();
                for e in &mut record.events[first..] {
                    e.phase_after = phase_after;
                }
                if phase_after != phase_before || *st.state() != y_before {
                    push_row(record, st.model(), t, st.state());
                }
            }
        }
    }
    record.stats = st.stats();
    Ok(())
}
