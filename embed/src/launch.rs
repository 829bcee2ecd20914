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
//! [`run`] is the single place where the scenario is written against the
//! runtime's stepper API (`launcher_core::{Dopri5, Stepper}`); the C
//! interface, the Python module and the FMU's co-simulation reach the
//! integrator only through it and [`advance`].

use launcher_core::{
    natural_frequencies, Dopri5, Dopri5Options, Extremes, Model, ModelInfo, SimError, State, Stats,
    StepOutcome, Stepper,
};

use crate::{rest, AdvanceOptions, AdvanceStop, Error};

/// Options of the launch scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaunchOptions {
    /// Relative tolerance of Dormand-Prince 5(4) (default `1e-9`, as
    /// `launcher simulate`).
    pub rtol: f64,
    /// Absolute tolerance (default `1e-12`).
    pub atol: f64,
    /// Interval of the output rows [s] (default `1e-3`).
    pub output_dt: f64,
    /// Time run after the model enters its last phase [s]; for a model
    /// without phase changes, the length of the run (default 1).
    pub free_time: f64,
    /// Longest time to wait for the last phase [s] (default 60).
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
    /// Time [s].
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
    /// Its time [s].
    pub t_peak: f64,
    /// Smallest value.
    pub min: f64,
    /// Its time [s].
    pub t_min: f64,
    /// Largest value.
    pub max: f64,
    /// Its time [s].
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
    /// Natural frequencies at rest [Hz], or why they could not be found.
    pub frequencies_hz: Result<Vec<f64>, String>,
    /// Time of each row [s].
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
    /// End time of the run [s].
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
/// there.
pub fn final_phase(info: &ModelInfo) -> Option<usize> {
    let last = info.phases.len().checked_sub(1)?;
    (last > 0 && info.events.iter().any(|e| e.to_phase == Some(last))).then_some(last)
}

/// Runs the launch scenario on `model` (see the module docs); the model is
/// left in the phase the run ended in.
pub fn run<const N: usize, M: Model<N>>(
    model: &mut M,
    options: &LaunchOptions,
) -> Result<Launch, Error> {
    options.validate()?;
    let numeric = |e: SimError<N>| Error::Numeric(format!("integration failed: {e}"));
    let info = model.info();
    let params = info
        .params
        .iter()
        .map(|p| (p.name, model.param(p.name).unwrap_or(f64::NAN)))
        .collect();
    model.set_phase(0);
    let (q_guess, qd0) = model.initial_state();
    let rest = rest(&*model, 0.0, &q_guess)?;
    let mut rest_outputs = vec![0.0; info.outputs.len()];
    model.outputs(0.0, &rest.q, &[0.0; N], &mut rest_outputs);
    let frequencies_hz = natural_frequencies(&*model, 0.0, &rest.q).map_err(|e| e.to_string());

    let final_phase = final_phase(info);
    let mut rec = Recorder::new(info, options.output_dt);
    let y0 = State::new(rest.q, qd0);
    let mut warnings = Vec::new();
    let free = options.free_time;
    let (t_end, end_rule) = match final_phase {
        Some(p) => {
            let phase = info.phases[p].name;
            let max_time = options.max_time;
            let (how, t, y) = stage(model, options, 0.0, y0, max_time, Watch::Phase(p), &mut rec)
                .map_err(numeric)?;
            match how {
                StageEnd::Entered { t: tx, .. } => {
                    let (_, t, _) = stage(model, options, tx, y, tx + free, Watch::None, &mut rec)
                        .map_err(numeric)?;
                    (t, format!("{free} s after entering phase `{phase}`"))
                }
                StageEnd::EndTime => {
                    warnings.push(format!(
                        "the model did not enter its last phase `{phase}` within {max_time} s; \
                         the run stops there"
                    ));
                    (t, format!("{max_time} s (phase `{phase}` never entered)"))
                }
                StageEnd::Terminal { .. } => (t, "terminal event".to_string()),
            }
        }
        None => {
            let (_, t, _) =
                stage(model, options, 0.0, y0, free, Watch::None, &mut rec).map_err(numeric)?;
            (
                t,
                format!("{free} s from the start (no phase changes to wait for)"),
            )
        }
    };
    if let Some(e) = rec.events.last().filter(|e| info.events[e.index].terminal) {
        warnings.push(format!(
            "the terminal event `{}` stopped the run at t = {t_end} s",
            e.name
        ));
    }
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
        t_end,
        end_rule,
        warnings,
        stats: rec.stats,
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
    let end = drive(&mut st, Watch::AnyChange, &mut NoRows).map_err(numeric)?;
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

/// What a stage waits for besides its end time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Watch {
    /// Nothing.
    None,
    /// The model entering this phase.
    Phase(usize),
    /// Any change of phase.
    AnyChange,
}

/// How a stage ended.
#[derive(Debug, Clone, Copy, PartialEq)]
enum StageEnd {
    EndTime,
    /// The watched phase change happened at `t` (transition applied).
    Entered {
        t: f64,
        event: usize,
        from: usize,
    },
    Terminal {
        event: usize,
    },
}

/// Initial step of Dopri5 when the automatic choice underflows [s].
const FALLBACK_H_INIT: f64 = 1e-6;

/// Most accepted steps in one stage.
const MAX_STEPS: usize = 20_000_000;

/// Runs one stage with a fresh stepper on `model`; returns how it ended,
/// the time and the state there (after any transition).
fn stage<const N: usize, M: Model<N>, R: Rows<N>>(
    model: &mut M,
    options: &LaunchOptions,
    t0: f64,
    y0: State<N>,
    t_end: f64,
    watch: Watch,
    rec: &mut R,
) -> Result<(StageEnd, f64, State<N>), SimError<N>> {
    let opts = Dopri5Options::with_tolerances(options.rtol, options.atol);
    let mut st = Dopri5::new(&mut *model, t0, y0, t_end, opts)?;
    let end = drive(&mut st, watch, rec);
    rec.add_stats(st.stats());
    match end {
        // The automatic initial step can be far too small for a state at
        // rest whose coordinates are rounding noise around zero; retry once
        // with Hairer's fallback step.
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

/// Where the rows of a stage go.
trait Rows<const N: usize> {
    /// The start of a stage.
    fn start<S: Stepper<N>>(&mut self, _st: &S) {}
    /// Rows of the last step up to `up_to`, from the stepper.
    fn interval<S: Stepper<N>>(&mut self, _st: &S, _up_to: f64) {}
    /// A row at `(t, y)` in the model's current phase (skipped if the last
    /// row is at `t` already and `force` is false).
    fn row<M: Model<N> + ?Sized>(&mut self, _model: &M, _t: f64, _y: &State<N>, _force: bool) {}
    /// An event that fired.
    fn event(&mut self, _event: LaunchEvent) {}
    /// Adds the counters of a finished stage.
    fn add_stats(&mut self, _stats: Stats) {}
}

/// Rows nowhere (co-simulation).
struct NoRows;
impl<const N: usize> Rows<N> for NoRows {}

/// The rows of a launch on one grid `k * dt` across its stages.
struct Recorder {
    dt: f64,
    next: u64,
    n_outputs: usize,
    times: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    outputs: Vec<f64>,
    phases: Vec<usize>,
    events: Vec<LaunchEvent>,
    stats: Stats,
}

impl Recorder {
    fn new(info: &ModelInfo, dt: f64) -> Self {
        Self {
            dt,
            next: 0,
            n_outputs: info.outputs.len(),
            times: Vec::new(),
            q: Vec::new(),
            qd: Vec::new(),
            outputs: Vec::new(),
            phases: Vec::new(),
            events: Vec::new(),
            stats: Stats::default(),
        }
    }
    fn last_time(&self) -> f64 {
        self.times.last().copied().unwrap_or(f64::NEG_INFINITY)
    }
}

impl<const N: usize> Rows<N> for Recorder {
    fn start<S: Stepper<N>>(&mut self, st: &S) {
        if self.times.is_empty() {
            // The first row, at the start of the first stage (rates frozen
            // in the first phase already zeroed by the stepper).
            let y = *st.state();
            self.row(st.model(), st.t(), &y, true);
            self.next = 1;
        }
    }
    fn interval<S: Stepper<N>>(&mut self, st: &S, up_to: f64) {
        loop {
            let tg = self.next as f64 * self.dt;
            if tg > up_to {
                break;
            }
            self.next += 1;
            if tg <= self.last_time() {
                continue;
            }
            let y = st.interpolate(tg).unwrap_or(*st.state());
            self.row(st.model(), tg, &y, true);
        }
    }
    fn row<M: Model<N> + ?Sized>(&mut self, model: &M, t: f64, y: &State<N>, force: bool) {
        if !force && self.last_time() == t {
            return;
        }
        self.times.push(t);
        self.q.extend_from_slice(&y.q);
        self.qd.extend_from_slice(&y.qd);
        self.phases.push(model.phase());
        let start = self.outputs.len();
        self.outputs.resize(start + self.n_outputs, 0.0);
        model.outputs(t, &y.q, &y.qd, &mut self.outputs[start..]);
    }
    fn event(&mut self, event: LaunchEvent) {
        self.events.push(event);
    }
    fn add_stats(&mut self, s: Stats) {
        let t = &mut self.stats;
        t.steps += s.steps;
        t.rejected_steps += s.rejected_steps;
        t.rhs_evaluations += s.rhs_evaluations;
        t.event_evaluations += s.event_evaluations;
    }
}

fn drive<const N: usize, S: Stepper<N>, R: Rows<N>>(
    st: &mut S,
    watch: Watch,
    rec: &mut R,
) -> Result<StageEnd, SimError<N>> {
    rec.start(st);
    loop {
        let steps = st.stats().steps;
        if steps >= MAX_STEPS && !st.is_done() {
            return Err(SimError::TooManySteps { t: st.t(), steps });
        }
        match st.step()? {
            StepOutcome::Step => rec.interval(st, st.t()),
            StepOutcome::Finished => {
                let t = st.t();
                rec.interval(st, t);
                let y = *st.state();
                rec.row(st.model(), t, &y, false);
                return Ok(StageEnd::EndTime);
            }
            StepOutcome::Event { index, t, terminal } => {
                rec.interval(st, t);
                let before = *st.state();
                rec.row(st.model(), t, &before, false);
                let info = st.model().info();
                let phase_before = st.model().phase();
                let mut outputs_before = vec![0.0; info.outputs.len()];
                st.model()
                    .outputs(t, &before.q, &before.qd, &mut outputs_before);
                let fired: Vec<usize> = st.fired_events().to_vec();
                if !terminal {
                    st.apply_pending_event()?;
                }
                let phase_after = st.model().phase();
                for &i in &fired {
                    rec.event(LaunchEvent {
                        index: i,
                        name: info.events[i].name,
                        t,
                        phase_before,
                        phase_after,
                        outputs_before: outputs_before.clone(),
                    });
                }
                if terminal {
                    return Ok(StageEnd::Terminal { event: index });
                }
                let after = *st.state();
                if phase_after != phase_before || after != before {
                    rec.row(st.model(), t, &after, true);
                }
                let entered = match watch {
                    Watch::None => false,
                    Watch::Phase(p) => p == phase_after && p != phase_before,
                    Watch::AnyChange => phase_after != phase_before,
                };
                if entered {
                    return Ok(StageEnd::Entered {
                        t,
                        event: index,
                        from: phase_before,
                    });
                }
            }
        }
    }
}
