//! The launch scenario, for any model: parameters, then the library's
//! launch from rest (static equilibrium in the first phase, a run that ends
//! a given time after the model enters its last phase, or at a given
//! absolute time), natural frequencies at rest, and what the program makes
//! of the outcome (the end rule in words, warnings, and a diagnosis of a
//! diverging run).

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use launcher::core::modes::is_rigid_body;
use launcher::core::{
    launch, linearize, natural_frequencies, End, Equilibrium, Integrator, LaunchError, Model,
    ModelInfo, Notice, Observer, Outcome, OutputGrid, Row, SimError, SimOptions, StopReason,
    Summary, Traces,
};

use super::params::{Setting, Starts};
use super::table::num;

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

impl Method {
    fn integrator(self) -> Integrator {
        match self {
            Method::Rk4 { h } => Integrator::Rk4 { h },
            Method::Dopri5 { rtol, atol } => Integrator::dopri5(rtol, atol),
        }
    }
}

/// When the run ends, as the options say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EndRule {
    /// At this absolute time.
    At(f64),
    /// This long after the model enters its last phase (or after the start
    /// for a model whose events never change to that phase).
    FreeTime {
        /// Time after the transition [s].
        free: f64,
        /// Longest time to wait for the transition [s].
        max_time: f64,
    },
}

/// Everything the scenario needs besides the model.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Parameter values, applied in order.
    pub settings: Vec<Setting>,
    /// Integration method.
    pub method: Method,
    /// Interval of the output rows [s].
    pub output_dt: f64,
    /// When to stop.
    pub end: EndRule,
    /// Where the run starts (`--initial`, `--initial-rate`; later ones
    /// win).
    pub starts: Starts,
}

impl Scenario {
    /// The library's end of the run for a model described by `info`.
    pub fn end(&self, info: &ModelInfo) -> End {
        match (self.end, final_phase(info)) {
            (EndRule::At(t), _) => End::At(t),
            (EndRule::FreeTime { free, max_time }, Some(phase)) => End::AfterPhase {
                phase,
                after: free,
                max_wait: max_time,
            },
            (EndRule::FreeTime { free, .. }, None) => End::At(free),
        }
    }

    /// The latest time the run can end (a terminal event aside).
    pub fn t_bound(&self, info: &ModelInfo) -> f64 {
        match self.end(info) {
            End::At(t) => t,
            End::AfterPhase {
                after, max_wait, ..
            } => max_wait + after,
        }
    }

    /// Upper bound of the rows of the run: the grid to [`Scenario::t_bound`]
    /// and the last row (event rows come on top).
    pub fn max_grid_rows(&self, info: &ModelInfo) -> f64 {
        (self.t_bound(info) / self.output_dt).floor() + 2.0
    }
}

/// What the program keeps of a run: bounded whatever its length (the rows
/// themselves go to the caller's sink as they are made).
pub struct Run<const N: usize> {
    /// The model's description.
    pub info: &'static ModelInfo,
    /// Every parameter's value in the run (in spec order).
    pub params: Vec<(&'static str, f64)>,
    /// The static equilibrium (the reference of displacements; the start
    /// of the run unless coordinates were held at start values).
    pub rest: Equilibrium<N>,
    /// Where the run started.
    pub start: [f64; N],
    /// Initial rates.
    pub qd0: [f64; N],
    /// Natural frequencies at rest [Hz], or why they could not be found.
    pub frequencies_hz: std::result::Result<Vec<f64>, String>,
    /// How the run ended.
    pub outcome: Outcome<N>,
    /// Extremes from rest, the events with their outputs.
    pub summary: Summary<N>,
    /// The coordinates, decimated for the plots (extremes kept).
    pub traces: Traces<N>,
    /// The last phase, if the model has events that lead to it.
    pub final_phase: Option<usize>,
    /// Time at which the last phase was entered, if it was.
    pub t_transition: Option<f64>,
    /// How the end was chosen, in words.
    pub end_rule: String,
    /// Warnings for the user (the last phase never entered, ...).
    pub warnings: Vec<String>,
    /// Wall time of the launch (equilibrium, integration, summary and
    /// traces; the caller takes out the time its sink spent on the rows).
    pub wall: Duration,
}

pub use launcher::core::final_phase;

/// The natural frequencies in Hz of the model's current phase at its static
/// equilibrium (sorted; exactly 0 for a rigid-body mode, negative for a
/// statically unstable shape).
fn frequencies_at_rest<const N: usize, M: Model<N> + ?Sized>(
    model: &M,
    rest: &[f64; N],
) -> std::result::Result<Vec<f64>, String> {
    let modes = linearize(model, 0.0, rest)
        .modes()
        .map_err(|e| e.to_string())?;
    let w2_max = modes
        .eigenvalues
        .iter()
        .fold(0.0_f64, |m, w| m.max(w.abs()));
    Ok(modes
        .eigenvalues
        .iter()
        .zip(&modes.frequencies_hz)
        .map(|(&w2, &f)| if is_rigid_body(w2, w2_max) { 0.0 } else { f })
        .collect())
}

/// Runs the scenario on `model`, handing the rows also to `sink` (the CSV
/// writer), and keeps the summary and the plot traces (the model is left
/// in the phase the run ended in).
pub fn run<const N: usize, M: Model<N>, O: Observer<N>>(
    model: &mut M,
    sc: &Scenario,
    sink: &mut O,
) -> Result<Run<N>> {
    let info = model.info();
    for s in &sc.settings {
        model
            .set_param(&s.name, s.value)
            .map_err(|e| anyhow!("{e}"))?;
    }
    let params = info
        .params
        .iter()
        .map(|p| (p.name, model.param(p.name).unwrap_or(f64::NAN)))
        .collect();
    let sim = SimOptions::new(sc.method.integrator(), 0.0)
        .with_end(sc.end(info))
        .with_output(OutputGrid::Uniform { dt: sc.output_dt });
    let options = sc.starts.options(&*model, sim);
    let started = Instant::now();
    let mut summary = Summary::new();
    let mut traces = Traces::default();
    let mut notices = Notices::default();
    // Through `dyn`: one instantiation of the driver per model for every command.
    let mut observers = (sink, &mut summary, &mut traces, &mut notices);
    let observer: &mut dyn Observer<N> = &mut observers;
    let result = launch(model, &options, observer);
    let wall = started.elapsed();
    let launched = match result {
        Ok(l) => l,
        Err(LaunchError::Run { rest, source }) => {
            model.set_phase(0);
            let f = natural_frequencies(&*model, 0.0, &rest.q).ok();
            return Err(anyhow!(
                "integration failed: {source}{}",
                diagnosis(&source, sc.method, f.as_deref())
            ));
        }
        Err(e) => return Err(anyhow!("{e}")),
    };
    let outcome = launched.outcome;
    let final_phase = final_phase(info);
    // Natural frequencies at rest, in the first phase (where the rest state
    // is); the model goes back to the phase the run ended in.
    let end_phase = model.phase();
    model.set_phase(0);
    let frequencies_hz = frequencies_at_rest(&*model, &launched.rest.q);
    model.set_phase(end_phase);

    let phase_name = |p: usize| info.phases.get(p).map_or("?", |p| p.name);
    let mut warnings: Vec<String> = notices.0.iter().map(|n| n.describe(info)).collect();
    if notices.1 > 0 {
        warnings.push(format!(
            "{} more events were past their threshold when their phase was entered",
            notices.1
        ));
    }
    if let (Method::Rk4 { h }, Ok(f)) = (sc.method, &frequencies_hz) {
        let f_max = f.iter().copied().fold(f64::NAN, f64::max);
        if let Some(w) = rk4_unstable(h, f_max) {
            warnings.push(format!(
                "{w}; the results of this run are not to be trusted"
            ));
        }
    }
    let end_rule = match (sc.end, final_phase, outcome.stop) {
        (_, _, StopReason::TerminalEvent(i)) => {
            warnings.push(format!(
                "the terminal event `{}` stopped the run at t = {} s",
                info.events[i].name, outcome.t
            ));
            "terminal event".to_string()
        }
        (EndRule::At(t), _, _) => format!("--t-end {t} s"),
        (EndRule::FreeTime { max_time, .. }, Some(p), StopReason::WaitExpired) => {
            let phase = phase_name(p);
            warnings.push(format!(
                "the model did not enter its last phase `{phase}` within --max-time \
                 {max_time} s; the run stops there"
            ));
            format!("--max-time {max_time} s (phase `{phase}` never entered)")
        }
        (EndRule::FreeTime { free, .. }, Some(p), _) => {
            format!("{free} s after entering phase `{}`", phase_name(p))
        }
        (EndRule::FreeTime { free, .. }, None, _) => {
            format!("{free} s from the start (no phase changes to wait for)")
        }
    };
    let t_transition = final_phase.and_then(|p| summary.entering(p).map(|e| e.event.t));
    if summary.events_dropped > 0 {
        warnings.push(format!(
            "{} more events fired after the first {} (counted, not listed)",
            summary.events_dropped,
            summary.events.len()
        ));
    }
    Ok(Run {
        info,
        params,
        rest: launched.rest,
        start: launched.start,
        qd0: launched.rates,
        frequencies_hz,
        outcome,
        summary,
        traces,
        final_phase,
        t_transition,
        end_rule,
        warnings,
        wall,
    })
}

/// Collects the driver's notices: the first [`MAX_NOTICES`], the others
/// counted (a model whose phases alternate could make one per transition).
#[derive(Default)]
struct Notices(Vec<Notice>, usize);

/// Notices kept for the warnings.
const MAX_NOTICES: usize = 20;

impl<const N: usize> Observer<N> for Notices {
    fn needs_outputs(&self) -> bool {
        false
    }
    fn row(&mut self, _row: &Row<'_, N>) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
    fn notice(&mut self, notice: &Notice) {
        if self.0.len() < MAX_NOTICES {
            self.0.push(*notice);
        } else {
            self.1 += 1;
        }
    }
}

/// RK4 is stable on an undamped oscillator for `w h <= 2 sqrt(2)`.
const RK4_STABILITY: f64 = 2.0 * std::f64::consts::SQRT_2;

/// The largest of 1, 2, 5 times a power of ten at most `x`.
fn round_down_125(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v <= x)
        .unwrap_or(p)
}

/// Why an RK4 step `h` is too long for a model whose fastest natural
/// frequency is `f_max` [Hz], if it is: beyond the stability limit of RK4
/// on that mode.
pub fn rk4_unstable(h: f64, f_max: f64) -> Option<String> {
    if !(f_max > 0.0 && f_max.is_finite()) {
        return None;
    }
    let period = 1.0 / f_max;
    let limit = RK4_STABILITY / (2.0 * std::f64::consts::PI * f_max);
    (h > limit).then(|| {
        format!(
            "RK4 with --step {h} s is unstable for this model: its fastest natural frequency at \
             rest is {} Hz (period {} s), and RK4 stays stable only for steps below \
             2 sqrt(2) / (2 pi f) = {} s (--step is {:.3} times that); --step {} (about a \
             twentieth of that period) would do, or --integrator dopri5, which chooses its steps",
            num(f_max),
            num(period),
            num(limit),
            h / limit,
            round_down_125(period / 20.0)
        )
    })
}

/// What a failed run says about its cause, from the fastest natural
/// frequency at rest (`frequencies_hz`, if known): an RK4 step beyond the
/// method's stability limit, or a diverging solution under an adaptive
/// step.
pub fn diagnosis<const N: usize>(
    error: &SimError<N>,
    method: Method,
    frequencies_hz: Option<&[f64]>,
) -> String {
    let diverged = matches!(error, SimError::Diverged { .. });
    let evaluation = matches!(
        error,
        SimError::SingularMassMatrix { .. }
            | SimError::NonFinite { .. }
            | SimError::StepSizeUnderflow { .. }
    );
    if !(diverged || evaluation) {
        return String::new();
    }
    let f_max = frequencies_hz
        .unwrap_or(&[])
        .iter()
        .copied()
        .filter(|f| f.is_finite())
        .fold(f64::NAN, f64::max);
    match method {
        Method::Rk4 { h } if rk4_unstable(h, f_max).is_some() => {
            format!("\n{}", rk4_unstable(h, f_max).unwrap_or_default())
        }
        Method::Dopri5 { .. } if diverged => {
            let f = if f_max > 0.0 {
                format!(
                    " (its fastest natural frequency at rest is {} Hz)",
                    num(f_max)
                )
            } else {
                String::new()
            };
            format!(
                "\nthe solution itself grows without bound under an adaptive step{f}: look at \
                 the model's parameters (a negative mass, stiffness or damping?)"
            )
        }
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_round_down_to_one_two_five() {
        assert_eq!(round_down_125(0.02156), 0.02);
        assert_eq!(round_down_125(0.0499), 0.02);
        assert_eq!(round_down_125(0.05), 0.05);
        assert_eq!(round_down_125(0.0099), 0.005);
        assert_eq!(round_down_125(3.0), 2.0);
    }

    #[test]
    fn an_rk4_step_beyond_the_stability_limit_is_named() {
        let e = SimError::<1>::SingularMassMatrix {
            t: 1.95,
            q: [0.0],
            qd: [0.0],
        };
        let f = [1.3454, 2.3188];
        let d = diagnosis(&e, Method::Rk4 { h: 1.0 }, Some(&f));
        assert!(
            d.contains("fastest natural frequency at rest is 2.3188 Hz"),
            "{d}"
        );
        assert!(d.contains("below 2 sqrt(2) / (2 pi f) = 0.19413 s"), "{d}");
        assert!(d.contains("--step 0.02 "), "{d}");
        // A stable step gets no such claim.
        assert_eq!(diagnosis(&e, Method::Rk4 { h: 1e-3 }, Some(&f)), "");
        assert_eq!(diagnosis(&e, Method::Rk4 { h: 1.0 }, None), "");
    }
}
