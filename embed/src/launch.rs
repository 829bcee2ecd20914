//! The launch scenario for any model, and the integration stages it is
//! made of.
//!
//! The scenario is the one `launcher simulate` runs: the parameters as set,
//! the static equilibrium in the first phase (from the spec's initial
//! guess), the natural frequencies there, then a run from rest (the spec's
//! initial rates) with Dormand-Prince 5(4) and events that ends
//! `free_time` after the model enters its last phase, or `free_time` after
//! the start for a model whose events never lead to a last phase. Rows are
//! recorded on the grid `k * output_dt` from the method's interpolant, plus
//! the rows just before and after every event.
//!
//! [`run`] is a launch of the library's one driver
//! ([`launcher_core::launch()`]) with an observer that keeps the rows as
//! flat arrays; [`advance`] steps a `Dopri5` stepper to its stop time for
//! co-simulation. The C interface, the Python module and the FMU reach the
//! integrator only through these two.

use std::ops::ControlFlow;

use launcher_core::{
    natural_frequencies, Dopri5, Dopri5Options, End, EventRow, Extremes, Integrator, LaunchError,
    LaunchOptions as LaunchOptions_, Model, ModelInfo, Observer, OutputGrid, Row, SimError,
    SimOptions, State, Stats, StepOutcome, Stepper, StopReason,
};

use crate::{AdvanceOptions, AdvanceStop, Error};

/// Options of the launch scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaunchOptions {
    /// Relative tolerance of Dormand-Prince 5(4) (default `1e-9`, as
    /// `launcher simulate`).
    pub rtol: f64,
    /// Absolute tolerance (default `1e-12`).
    pub atol: f64,
    /// Interval of the output rows \[s\] (default `1e-3`).
    pub output_dt: f64,
    /// Time run after the model enters its last phase \[s\]; for a model
    /// without phase changes, the length of the run (default 1).
    pub free_time: f64,
    /// Longest time to wait for the last phase \[s\] (default 60).
    pub max_time: f64,
}

impl Default for LaunchOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-9,
            atol: 1e-12,
            output_dt: 1e-3,
            free_time: 1.0,
            max_time: 60.0,
        }
    }
}

impl LaunchOptions {
    /// Checks every option against its range.
    pub fn validate(&self) -> Result<(), Error> {
        let positive = |what, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(Error::Invalid {
                    what,
                    value,
                    expected: "a finite number > 0",
                })
            }
        };
        positive("rtol", self.rtol)?;
        positive("atol", self.atol)?;
        positive("output_dt", self.output_dt)?;
        positive("max_time", self.max_time)?;
        if !(self.free_time.is_finite() && self.free_time >= 0.0) {
            return Err(Error::Invalid {
                what: "free_time",
                value: self.free_time,
                expected: "a finite number >= 0",
            });
        }
        Ok(())
    }
}

/// An event that fired during a launch.
#[derive(Debug, Clone, PartialEq)]
pub struct LaunchEvent {
    /// Index in `info.events`.
    pub index: usize,
    /// Name of the event.
    pub name: &'static str,
    /// Time \[s\].
    pub t: f64,
    /// Phase before.
    pub phase_before: usize,
    /// Phase after (equal to `phase_before` for a terminal event).
    pub phase_after: usize,
    /// Outputs just before the transition, in the old phase.
    pub outputs_before: Vec<f64>,
}

/// Extremes of one recorded series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// The value subtracted (the value at rest, or 0).
    pub rest: f64,
    /// Largest absolute value.
    pub peak_abs: f64,
    /// Its time \[s\].
    pub t_peak: f64,
    /// Smallest value.
    pub min: f64,
    /// Its time \[s\].
    pub t_min: f64,
    /// Largest value.
    pub max: f64,
    /// Its time \[s\].
    pub t_max: f64,
}

impl Peak {
    fn of<I: IntoIterator<Item = (f64, f64)>>(rest: f64, series: I) -> Self {
        let e = Extremes::of(series.into_iter().map(|(t, v)| (t, v - rest))).unwrap_or(Extremes {
            max: f64::NAN,
            t_max: f64::NAN,
            min: f64::NAN,
            t_min: f64::NAN,
        });
        let (peak_abs, t_peak) = e.peak_abs();
        Self {
            rest,
            peak_abs,
            t_peak,
            min: e.min,
            t_min: e.t_min,
            max: e.max,
            t_max: e.t_max,
        }
    }
}

/// Peaks of every series of a launch, in `info` order.
#[derive(Debug, Clone, PartialEq)]
pub struct Peaks {
    /// Coordinates, measured from rest.
    pub coordinates_from_rest: Vec<Peak>,
    /// Rates.
    pub rates: Vec<Peak>,
    /// Outputs as computed.
    pub outputs: Vec<Peak>,
    /// Outputs minus their value at rest (the dynamic change).
    pub outputs_from_rest: Vec<Peak>,
}

/// Everything a launch produced. Series are row-major: row `r` of `q` is
/// `q[r * n .. (r + 1) * n]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Launch {
    /// The model's description.
    pub info: &'static ModelInfo,
    /// Every parameter's value in the run, in spec order.
    pub params: Vec<(&'static str, f64)>,
    /// The static equilibrium the run starts from.
    pub rest: Vec<f64>,
    /// Residual of the equilibrium (max-norm of `dV/dq`).
    pub rest_residual: f64,
    /// Outputs at rest (t = 0, rates zero, first phase).
    pub rest_outputs: Vec<f64>,
    /// Natural frequencies at rest \[Hz\], or why they could not be found.
    pub frequencies_hz: Result<Vec<f64>, String>,
    /// Time of each row \[s\].
    pub times: Vec<f64>,
    /// Coordinates of each row (raw, not displacements).
    pub q: Vec<f64>,
    /// Rates of each row.
    pub qd: Vec<f64>,
    /// Outputs of each row.
    pub outputs: Vec<f64>,
    /// Phase of each row.
    pub phases: Vec<usize>,
    /// The events that fired, in order.
    pub events: Vec<LaunchEvent>,
    /// The model's last phase, if some event leads into it.
    pub final_phase: Option<usize>,
    /// End time of the run \[s\].
    pub t_end: f64,
    /// How the end was chosen, in words.
    pub end_rule: String,
    /// Warnings (the last phase never entered, a terminal event).
    pub warnings: Vec<String>,
    /// Work counters summed over the stages.
    pub stats: Stats,
}

impl Launch {
    /// Number of coordinates.
    pub fn n(&self) -> usize {
        self.info.coordinates.len()
    }
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.times.len()
    }
    /// The event that entered the last phase (for the launcher: `exit`).
    pub fn transition_event(&self) -> Option<&LaunchEvent> {
        let p = self.final_phase?;
        self.events
            .iter()
            .find(|e| e.phase_after == p && e.phase_before != p)
    }
    /// Column `j` of a row-major series with `width` columns.
    fn column<'a>(v: &'a [f64], width: usize, j: usize) -> impl Iterator<Item = f64> + 'a {
        v.chunks_exact(width.max(1)).map(move |row| row[j])
    }
    /// Coordinate `i` of every row.
    pub fn coordinate(&self, i: usize) -> impl Iterator<Item = f64> + '_ {
        Self::column(&self.q, self.n(), i)
    }
    /// Rate `i` of every row.
    pub fn rate(&self, i: usize) -> impl Iterator<Item = f64> + '_ {
        Self::column(&self.qd, self.n(), i)
    }
    /// Output `j` of every row.
    pub fn output(&self, j: usize) -> impl Iterator<Item = f64> + '_ {
        Self::column(&self.outputs, self.info.outputs.len(), j)
    }
    /// The series called `name`: a coordinate (raw), `der(NAME)` for a
    /// rate, or an output.
    pub fn series(&self, name: &str) -> Result<Vec<f64>, Error> {
        let info = self.info;
        if let Some(i) = info.coordinate_index(name) {
            return Ok(self.coordinate(i).collect());
        }
        if let Some(i) = name
            .strip_prefix("der(")
            .and_then(|s| s.strip_suffix(')'))
            .and_then(|c| info.coordinate_index(c))
        {
            return Ok(self.rate(i).collect());
        }
        if let Some(j) = info.output_index(name) {
            return Ok(self.output(j).collect());
        }
        let names = |v: Vec<&str>| v.join(", ");
        Err(Error::UnknownSeries {
            name: name.to_string(),
            coordinates: names(info.coordinates.iter().map(|c| c.name).collect()),
            outputs: names(info.outputs.iter().map(|o| o.name).collect()),
        })
    }
    /// Peaks of every coordinate (from rest), rate and output (raw and from
    /// rest).
    pub fn peaks(&self) -> Peaks {
        let t = &self.times;
        let n_out = self.info.outputs.len();
        Peaks {
            coordinates_from_rest: (0..self.n())
                .map(|i| Peak::of(self.rest[i], t.iter().copied().zip(self.coordinate(i))))
                .collect(),
            rates: (0..self.n())
                .map(|i| Peak::of(0.0, t.iter().copied().zip(self.rate(i))))
                .collect(),
            outputs: (0..n_out)
                .map(|j| Peak::of(0.0, t.iter().copied().zip(self.output(j))))
                .collect(),
            outputs_from_rest: (0..n_out)
                .map(|j| Peak::of(self.rest_outputs[j], t.iter().copied().zip(self.output(j))))
                .collect(),
        }
    }
}

/// The last phase, if some event leads into it and the run does not start
/// there (the launch scenario ends a given time after entering it).
pub use launcher_core::final_phase;

/// Runs the launch scenario on `model` (see the module docs) with the
/// library's driver ([`launcher_core::launch()`]); the model is left in the
/// phase the run ended in.
pub fn run<const N: usize, M: Model<N>>(
    model: &mut M,
    options: &LaunchOptions,
) -> Result<Launch, Error> {
    options.validate()?;
    let info = model.info();
    let params = info
        .params
        .iter()
        .map(|p| (p.name, model.param(p.name).unwrap_or(f64::NAN)))
        .collect();
    let final_phase = final_phase(info);
    let free = options.free_time;
    let end = match final_phase {
        Some(phase) => End::AfterPhase {
            phase,
            after: free,
            max_wait: options.max_time,
        },
        None => End::At(free),
    };
    let sim = SimOptions::new(Integrator::dopri5(options.rtol, options.atol), 0.0)
        .with_end(end)
        .with_output(OutputGrid::Uniform {
            dt: options.output_dt,
        });
    let mut rec = Recorder::new(info);
    let launched =
        launcher_core::launch(model, &LaunchOptions_::new(sim), &mut rec).map_err(|e| match e {
            LaunchError::Equilibrium { .. } => Error::Numeric(e.to_string()),
            LaunchError::Run { source, .. } => {
                Error::Numeric(format!("integration failed: {source}"))
            }
            e => Error::Numeric(e.to_string()),
        })?;
    let rest = launched.rest;
    let outcome = launched.outcome;
    // Natural frequencies at rest, in the first phase (where the rest state
    // is); the model goes back to the phase the run ended in.
    let end_phase = model.phase();
    model.set_phase(0);
    let mut rest_outputs = vec![0.0; info.outputs.len()];
    model.outputs(0.0, &rest.q, &[0.0; N], &mut rest_outputs);
    let frequencies_hz = natural_frequencies(&*model, 0.0, &rest.q).map_err(|e| e.to_string());
    model.set_phase(end_phase);

    let mut warnings = Vec::new();
    let end_rule = match (final_phase, outcome.stop) {
        (_, StopReason::TerminalEvent(i)) => {
            warnings.push(format!(
                "the terminal event `{}` stopped the run at t = {} s",
                info.events[i].name, outcome.t
            ));
            "terminal event".to_string()
        }
        (Some(p), StopReason::WaitExpired) => {
            let phase = info.phases[p].name;
            let max_time = options.max_time;
            warnings.push(format!(
                "the model did not enter its last phase `{phase}` within {max_time} s; \
                 the run stops there"
            ));
            format!("{max_time} s (phase `{phase}` never entered)")
        }
        (Some(p), _) => format!("{free} s after entering phase `{}`", info.phases[p].name),
        (None, _) => format!("{free} s from the start (no phase changes to wait for)"),
    };
    Ok(Launch {
        info,
        params,
        rest: rest.q.to_vec(),
        rest_residual: rest.residual,
        rest_outputs,
        frequencies_hz,
        times: rec.times,
        q: rec.q,
        qd: rec.qd,
        outputs: rec.outputs,
        phases: rec.phases,
        events: rec.events,
        final_phase,
        t_end: outcome.t,
        end_rule,
        warnings,
        stats: outcome.stats,
    })
}

/// One co-simulation stretch: from `(t0, y0)` towards `t_end`, stopping at a
/// phase change or a terminal event (see [`crate::DynModel::advance`]).
pub fn advance<const N: usize, M: Model<N>>(
    model: &mut M,
    t0: f64,
    y0: State<N>,
    t_end: f64,
    options: &AdvanceOptions,
) -> Result<(crate::Advance, State<N>), Error> {
    let numeric = |e: SimError<N>| Error::Numeric(e.to_string());
    let opts = Dopri5Options {
        h_init: options
            .h_init
            .map(|h| h.min(t_end - t0))
            .filter(|h| *h > 0.0),
        ..Dopri5Options::with_tolerances(options.rtol, options.atol)
    };
    let mut st = Dopri5::new(&mut *model, t0, y0, t_end, opts).map_err(numeric)?;
    let end = drive(&mut st, MAX_STEPS).map_err(numeric)?;
    let (t, y) = (st.t(), *st.state());
    let (stop, h_next) = match end {
        StageEnd::EndTime => (AdvanceStop::EndTime, Some(st.next_step_size())),
        StageEnd::Entered { event, from, .. } => (
            AdvanceStop::PhaseChange {
                event,
                from,
                to: st.model().phase(),
            },
            None,
        ),
        StageEnd::Terminal { event } => (AdvanceStop::Terminal { event }, None),
    };
    Ok((crate::Advance { t, stop, h_next }, y))
}

/// Most accepted steps in one co-simulation stretch (the library driver's cap).
const MAX_STEPS: usize = 10_000_000;

/// How a co-simulation stretch ended.
#[derive(Debug, Clone, Copy, PartialEq)]
enum StageEnd {
    /// The stop time was reached.
    EndTime,
    /// A phase change happened (transition applied).
    Entered { event: usize, from: usize },
    /// A terminal event fired.
    Terminal { event: usize },
}

/// Steps `st` to its stop time, a phase change or a terminal event.
fn drive<const N: usize, S: Stepper<N>>(
    st: &mut S,
    max_steps: usize,
) -> Result<StageEnd, SimError<N>> {
    loop {
        let steps = st.stats().steps;
        if steps >= max_steps && !st.is_done() {
            return Err(SimError::TooManySteps { t: st.t(), steps });
        }
        match st.step()? {
            StepOutcome::Step => {}
            StepOutcome::StopTime => return Ok(StageEnd::EndTime),
            StepOutcome::Terminated => {
                let event = st.fired_events().first().copied().unwrap_or(0);
                return Ok(StageEnd::Terminal { event });
            }
            StepOutcome::Event {
                index, terminal, ..
            } => {
                if terminal {
                    return Ok(StageEnd::Terminal { event: index });
                }
                let from = st.model().phase();
                st.apply_pending_event()?;
                if st.model().phase() != from {
                    return Ok(StageEnd::Entered { event: index, from });
                }
            }
        }
    }
}

/// The rows and events of a launch, flattened row-major.
struct Recorder {
    n_outputs: usize,
    times: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    outputs: Vec<f64>,
    phases: Vec<usize>,
    events: Vec<LaunchEvent>,
}

impl Recorder {
    fn new(info: &ModelInfo) -> Self {
        Self {
            n_outputs: info.outputs.len(),
            times: Vec::new(),
            q: Vec::new(),
            qd: Vec::new(),
            outputs: Vec::new(),
            phases: Vec::new(),
            events: Vec::new(),
        }
    }
}

impl<const N: usize> Observer<N> for Recorder {
    fn row(&mut self, row: &Row<'_, N>) -> ControlFlow<()> {
        self.times.push(row.t);
        self.q.extend_from_slice(row.q);
        self.qd.extend_from_slice(row.qd);
        self.phases.push(row.phase);
        debug_assert_eq!(row.outputs.len(), self.n_outputs);
        self.outputs.extend_from_slice(row.outputs);
        ControlFlow::Continue(())
    }
    fn event(&mut self, e: &EventRow<'_, N>) -> ControlFlow<()> {
        let ev = e.event;
        self.events.push(LaunchEvent {
            index: ev.index,
            name: ev.name,
            t: ev.t,
            phase_before: ev.phase_before,
            phase_after: ev.phase_after,
            outputs_before: e.outputs_before.to_vec(),
        });
        ControlFlow::Continue(())
    }
}
