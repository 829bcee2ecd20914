//! Stepping a model with the [`Stepper`] API and recording the rows.
//!
//! Unlike [`launcher::core::simulate`], a run here is made of *stages*, each
//! with its own stepper, so that a run can end a given time after a phase
//! transition whose time is not known in advance: stage one runs until the
//! model enters the watched phase, stage two starts there and ends exactly
//! at the transition time plus the free time. The rows of all stages go into
//! one [`Record`] on one uniform output grid `t0 + k dt`; at every event
//! come the row just before the transition (old phase) and, if the
//! transition changed something, the row just after it, both at the event
//! time, as in `simulate`.

use launcher::core::{
    Dopri5, Dopri5Options, FiredEvent, Model, ModelInfo, Record, Rk4, SimError, State, Stats,
    StepOutcome, Stepper, StopReason,
};

/// Integration method and its settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Fixed-step RK4.
    Rk4 {
        /// Step [s].
        h: f64,
    },
    /// Adaptive Dormand-Prince 5(4).
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
}

/// An event that fired, with the outputs just before and after it.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRow<const N: usize> {
    /// What the runtime reports about it.
    pub fired: FiredEvent<N>,
    /// Outputs at the event in the old phase.
    pub outputs_before: Vec<f64>,
    /// State after the transition (rates of newly frozen coordinates zeroed).
    pub after: State<N>,
}

/// How a stage ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StageEnd {
    /// The stage's end time was reached.
    EndTime,
    /// The watched phase was entered at time `t` (transition applied).
    Entered {
        /// Time of the transition.
        t: f64,
    },
    /// A terminal event stopped the run.
    Terminal,
}

/// The rows of a run, filled stage after stage.
pub struct Recorder<const N: usize> {
    /// Rows, events (as the runtime reports them) and summed counters.
    pub record: Record<N>,
    /// The events with their outputs.
    pub events: Vec<EventRow<N>>,
    t0: f64,
    dt: f64,
    next: u64,
}

impl<const N: usize> Recorder<N> {
    /// An empty recorder with output rows at `t0 + k dt`.
    pub fn new(info: &'static ModelInfo, t0: f64, dt: f64) -> Self {
        Self {
            record: Record::new(info),
            events: Vec::new(),
            t0,
            dt,
            next: 0,
        }
    }

    fn last_time(&self) -> f64 {
        self.record
            .times
            .last()
            .copied()
            .unwrap_or(f64::NEG_INFINITY)
    }

    fn push<M: Model<N> + ?Sized>(&mut self, model: &M, t: f64, y: &State<N>) {
        let r = &mut self.record;
        r.times.push(t);
        r.q.push(y.q);
        r.qd.push(y.qd);
        r.phases.push(model.phase());
        let start = r.outputs.len();
        r.outputs.resize(start + r.n_outputs, 0.0);
        model.outputs(t, &y.q, &y.qd, &mut r.outputs[start..]);
    }

    /// Grid rows in `(last row, up_to]`, from the stepper's interpolant.
    fn grid_rows<S: Stepper<N>>(&mut self, st: &S, up_to: f64) {
        loop {
            let tg = self.t0 + self.next as f64 * self.dt;
            if tg > up_to {
                break;
            }
            self.next += 1;
            if tg <= self.last_time() {
                continue;
            }
            let y = st.interpolate(tg).unwrap_or(*st.state());
            self.push(st.model(), tg, &y);
        }
    }

    /// Adds the counters of a finished stage.
    fn add_stats(&mut self, s: Stats) {
        let t = &mut self.record.stats;
        t.steps += s.steps;
        t.rejected_steps += s.rejected_steps;
        t.rhs_evaluations += s.rhs_evaluations;
        t.event_evaluations += s.event_evaluations;
    }
}

/// Runs one stage from `(t0, y0)` to `t_end` (or until the model enters
/// `watch`, or a terminal event) with a fresh stepper on `model`; returns
/// how it ended, the time and the state there (after any transition).
pub fn stage<const N: usize, M: Model<N>>(
    model: &mut M,
    method: Method,
    t0: f64,
    y0: State<N>,
    t_end: f64,
    watch: Option<usize>,
    rec: &mut Recorder<N>,
) -> Result<(StageEnd, f64, State<N>), SimError<N>> {
    match method {
        Method::Rk4 { h } => {
            let mut st = Rk4::new(&mut *model, t0, y0, t_end, h)?;
            let end = drive(&mut st, watch, rec);
            rec.add_stats(st.stats());
            Ok((end?, st.t(), *st.state()))
        }
        Method::Dopri5 { rtol, atol } => {
            let opts = Dopri5Options::with_tolerances(rtol, atol);
            let mut st = Dopri5::new(&mut *model, t0, y0, t_end, opts)?;
            let end = drive(&mut st, watch, rec);
            rec.add_stats(st.stats());
            match end {
                // The automatic initial step can be far too small for a state
                // at rest whose coordinates are rounding noise around zero;
                // retry once with Hairer's fallback step.
                Err(SimError::StepSizeUnderflow { t, .. }) if t == t0 && st.stats().steps == 0 => {
                    let opts = Dopri5Options {
                        h_init: Some(FALLBACK_H_INIT.min(t_end - t0)),
                        ..opts
                    };
                    drop(st);
                    let mut st = Dopri5::new(&mut *model, t0, y0, t_end, opts)?;
                    let end = drive(&mut st, watch, rec);
                    rec.add_stats(st.stats());
                    Ok((end?, st.t(), *st.state()))
                }
                end => Ok((end?, st.t(), *st.state())),
            }
        }
    }
}

/// Initial step of DOPRI5 when the automatic choice underflows [s].
const FALLBACK_H_INIT: f64 = 1e-6;

/// Most accepted steps in one stage.
const MAX_STEPS: usize = 20_000_000;

fn drive<const N: usize, S: Stepper<N>>(
    st: &mut S,
    watch: Option<usize>,
    rec: &mut Recorder<N>,
) -> Result<StageEnd, SimError<N>> {
    if rec.record.is_empty() {
        let (t, y) = (st.t(), *st.state());
        rec.push(st.model(), t, &y);
        rec.next = 1;
    }
    loop {
        let steps = st.stats().steps;
        if steps >= MAX_STEPS && !st.is_done() {
            return Err(SimError::TooManySteps { t: st.t(), steps });
        }
        match st.step()? {
            StepOutcome::Step => rec.grid_rows(st, st.t()),
            StepOutcome::Finished => {
                let t = st.t();
                rec.grid_rows(st, t);
                if t > rec.last_time() + 1e-9 * rec.dt {
                    let y = *st.state();
                    rec.push(st.model(), t, &y);
                }
                rec.record.stop = StopReason::EndTime;
                return Ok(StageEnd::EndTime);
            }
            StepOutcome::Event { index, t, terminal } => {
                rec.grid_rows(st, t);
                let before = *st.state();
                if rec.last_time() != t {
                    rec.push(st.model(), t, &before);
                }
                let info = st.model().info();
                let phase_before = st.model().phase();
                let mut outputs_before = vec![0.0; info.outputs.len()];
                st.model()
                    .outputs(t, &before.q, &before.qd, &mut outputs_before);
                let first = rec.events.len();
                for &i in st.fired_events() {
                    let ev = &info.events[i];
                    let fired = FiredEvent {
                        index: i,
                        name: ev.name,
                        t,
                        q: before.q,
                        qd: before.qd,
                        phase_before,
                        phase_after: phase_before,
                        terminal: ev.terminal,
                    };
                    rec.events.push(EventRow {
                        fired,
                        outputs_before: outputs_before.clone(),
                        after: before,
                    });
                }
                if terminal {
                    rec.record.stop = StopReason::TerminalEvent(index);
                    rec.record
                        .events
                        .extend(rec.events[first..].iter().map(|e| e.fired));
                    return Ok(StageEnd::Terminal);
                }
                st.apply_pending_event()?;
                let after = *st.state();
                let phase_after = st.model().phase();
                for e in &mut rec.events[first..] {
                    e.fired.phase_after = phase_after;
                    e.after = after;
                }
                rec.record
                    .events
                    .extend(rec.events[first..].iter().map(|e| e.fired));
                if phase_after != phase_before || after != before {
                    rec.push(st.model(), t, &after);
                }
                if watch.is_some_and(|p| p == phase_after && p != phase_before) {
                    return Ok(StageEnd::Entered { t });
                }
            }
        }
    }
}
