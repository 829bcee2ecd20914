//! One stretch of a co-simulation: integrate from a state towards an end
//! time with Dormand-Prince 5(4), applying the phase transitions of the
//! events on the way, and stop at the end time, at a terminal event, or
//! right after a transition that moved the phase machine (any group of a
//! model whose phases form groups), so that the caller, an FMU's `doStep`,
//! knows the event and its time.
//!
//! The stretch uses the model's own phase machine ([`Model::fire`]), the
//! same event location as every run ([`crate::events`]) and the driver's
//! step cap, so a co-simulation and `launcher simulate` integrate the same
//! way.

use crate::dopri5::{Dopri5, Dopri5Options};
use crate::error::SimError;
use crate::model::Model;
use crate::state::State;
use crate::stepper::{StepOutcome, Stepper};

/// Options of [`advance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdvanceOptions {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// First step to try (a previous [`Advance::h_next`]); `None` for the
    /// automatic choice.
    pub h_init: Option<f64>,
    /// Most accepted steps in the stretch.
    pub max_steps: usize,
}

impl AdvanceOptions {
    /// Options with the given tolerances, the automatic first step and the
    /// driver's step cap (10 million).
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            h_init: None,
            max_steps: 10_000_000,
        }
    }
}

/// Where [`advance`] stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Advance {
    /// Time reached.
    pub t: f64,
    /// Why it stopped there.
    pub stop: AdvanceStop,
    /// The step the integrator would try next (for the next call's
    /// `h_init`); `None` after a transition, where the step is chosen
    /// afresh.
    pub h_next: Option<f64>,
}

/// Why [`advance`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdvanceStop {
    /// The end time was reached.
    EndTime,
    /// An event's transition moved the phase machine (it is applied: the
    /// model is in phase `to`, the rates frozen there are zero). For a
    /// model whose phases form groups, `from` and `to` are
    /// [`Model::phase`], the phase of the group furthest behind, and are
    /// equal when another group moved.
    PhaseChange {
        /// Index of the event that fired first.
        event: usize,
        /// Phase before.
        from: usize,
        /// Phase after.
        to: usize,
    },
    /// A terminal event fired; its transition is not applied.
    Terminal {
        /// Index of the event.
        event: usize,
    },
}

/// One stretch from `(t0, y)` towards `t_end` (see the module docs); `y`
/// is updated to where it stopped.
pub fn advance(
    model: &mut Model,
    t0: f64,
    y: &mut State,
    t_end: f64,
    options: &AdvanceOptions,
) -> Result<Advance, SimError> {
    let opts = Dopri5Options {
        h_init: options
            .h_init
            .map(|h| h.min(t_end - t0))
            .filter(|h| *h > 0.0),
        ..Dopri5Options::with_tolerances(options.rtol, options.atol)
    };
    // The current phase of every group before a transition, to see whether
    // it moved any (made once per stretch).
    let mut before = Vec::with_capacity(model.phases().current().len());
    let mut st = Dopri5::new(model, t0, y, t_end, opts)?;
    let (stop, h_next) = loop {
        let steps = st.stats().steps;
        if steps >= options.max_steps && !st.is_done() {
            return Err(SimError::TooManySteps { t: st.t(), steps });
        }
        match st.step()? {
            StepOutcome::Step => {}
            StepOutcome::StopTime => break (AdvanceStop::EndTime, Some(st.next_step_size())),
            StepOutcome::Terminated => {
                let event = st.fired_events().first().copied().unwrap_or(0);
                break (AdvanceStop::Terminal { event }, None);
            }
            StepOutcome::Event {
                index, terminal, ..
            } => {
                if terminal {
                    break (AdvanceStop::Terminal { event: index }, None);
                }
                let from = st.model().phase();
                before.clear();
                before.extend_from_slice(st.model().phases().current());
                st.apply_pending_event()?;
                let to = st.model().phase();
                if to != from || st.model().phases().current() != before.as_slice() {
                    break (
                        AdvanceStop::PhaseChange {
                            event: index,
                            from,
                            to,
                        },
                        None,
                    );
                }
            }
        }
    };
    let t = st.t();
    y.copy_from(st.state());
    Ok(Advance { t, stop, h_next })
}
