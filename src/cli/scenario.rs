//! The launch scenario, for any model: parameters, static equilibrium in the
//! first phase, natural frequencies there, then a run from rest with events
//! that ends a given time after the model enters its last phase (or at a
//! given absolute time).

use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use launcher::core::{
    equilibrium, natural_frequencies, Equilibrium, EquilibriumError, EquilibriumOptions, Model,
    ModelInfo, State,
};

use super::driver::{stage, EventRow, Method, Recorder, StageEnd};
use super::params::Setting;

/// When the run ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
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
    /// Initial guess of the coordinates (the spec's `initial`).
    pub q_guess: Vec<f64>,
    /// Initial rates (the spec's `rate_initial`).
    pub qd0: Vec<f64>,
    /// Integration method.
    pub method: Method,
    /// Interval of the output rows [s].
    pub output_dt: f64,
    /// When to stop.
    pub end: End,
}

/// The result of a scenario.
pub struct Run<const N: usize> {
    /// The model's description.
    pub info: &'static ModelInfo,
    /// Every parameter's value in the run (in spec order).
    pub params: Vec<(&'static str, f64)>,
    /// The static equilibrium (start of the run).
    pub rest: Equilibrium<N>,
    /// Outputs at rest (`q = rest`, rates zero, t = 0, first phase).
    pub rest_outputs: Vec<f64>,
    /// Initial rates.
    pub qd0: [f64; N],
    /// Natural frequencies at rest [Hz], or why they could not be found.
    pub frequencies_hz: std::result::Result<Vec<f64>, String>,
    /// Rows and events.
    pub rec: Recorder<N>,
    /// The last phase, if the model has events that lead to it.
    pub final_phase: Option<usize>,
    /// Time at which the last phase was entered, if it was.
    pub t_transition: Option<f64>,
    /// End time of the run.
    pub t_end: f64,
    /// How the end was chosen, in words.
    pub end_rule: String,
    /// Warnings for the user (the last phase never entered, ...).
    pub warnings: Vec<String>,
    /// Wall time of the integration.
    pub wall: Duration,
}

impl<const N: usize> Run<N> {
    /// The event that entered the last phase (for the launcher: `exit`).
    pub fn transition_event(&self) -> Option<&EventRow<N>> {
        let p = self.final_phase?;
        self.rec
            .events
            .iter()
            .find(|e| e.fired.phase_after == p && e.fired.phase_before != p)
    }
}

/// The last phase, if some event leads into it and the run does not start
/// there.
pub fn final_phase(info: &ModelInfo) -> Option<usize> {
    let last = info.phases.len().checked_sub(1)?;
    (last > 0 && info.events.iter().any(|e| e.to_phase == Some(last))).then_some(last)
}

/// Runs the scenario on `model` (left in the phase the run ended in).
pub fn run<const N: usize, M: Model<N>>(model: &mut M, sc: &Scenario) -> Result<Run<N>> {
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
    let q_guess = to_array::<N>(&sc.q_guess, "initial coordinates")?;
    let qd0 = to_array::<N>(&sc.qd0, "initial rates")?;
    model.set_phase(0);
    // As tight as rounding allows (a rest state that is slightly off shows
    // up as a spurious oscillation): Newton's method until it cannot improve,
    // accepted if it meets the runtime's default tolerance.
    let default = EquilibriumOptions::default();
    let tight = EquilibriumOptions {
        tol: 0.0,
        rtol: 0.0,
        ..default
    };
    let rest = match equilibrium(&*model, 0.0, &q_guess, &tight) {
        Ok(e) => Ok(e),
        Err(EquilibriumError::NotConverged {
            iterations,
            residual,
            q,
        }) if residual <= default.tol => Ok(Equilibrium {
            q,
            iterations,
            residual,
        }),
        Err(_) => equilibrium(&*model, 0.0, &q_guess, &default),
    }
    .map_err(|e| {
        anyhow!(
            "cannot find the static equilibrium of `{}` in phase `{}`: {e}",
            info.name,
            info.phases.first().map_or("main", |p| p.name)
        )
    })?;
    let mut rest_outputs = vec![0.0; info.outputs.len()];
    model.outputs(0.0, &rest.q, &[0.0; N], &mut rest_outputs);
    let frequencies_hz = natural_frequencies(&*model, 0.0, &rest.q).map_err(|e| e.to_string());

    let final_phase = final_phase(info);
    let y0 = State::new(rest.q, qd0);
    let mut rec = Recorder::new(info, 0.0, sc.output_dt);
    let mut warnings = Vec::new();
    let mut t_transition = None;
    let started = Instant::now();
    let (t_end, end_rule) = match (sc.end, final_phase) {
        (End::At(t_end), _) => {
            let (_, t, _) = stage(model, sc.method, 0.0, y0, t_end, None, &mut rec)
                .map_err(|e| anyhow!("integration failed: {e}"))?;
            t_transition = final_entry(&rec, final_phase);
            (t, format!("--t-end {t_end} s"))
        }
        (End::FreeTime { free, max_time }, Some(p)) => {
            let phase = info.phases[p].name;
            let (how, t, y) = stage(model, sc.method, 0.0, y0, max_time, Some(p), &mut rec)
                .map_err(|e| anyhow!("integration failed: {e}"))?;
            match how {
                StageEnd::Entered { t: tx } => {
                    t_transition = Some(tx);
                    let (_, t, _) = stage(model, sc.method, tx, y, tx + free, None, &mut rec)
                        .map_err(|e| anyhow!("integration failed: {e}"))?;
                    (t, format!("{free} s after entering phase `{phase}`"))
                }
                StageEnd::EndTime => {
                    warnings.push(format!(
                        "the model did not enter its last phase `{phase}` within --max-time \
                         {max_time} s; the run stops there"
                    ));
                    (
                        t,
                        format!("--max-time {max_time} s (phase `{phase}` never entered)"),
                    )
                }
                StageEnd::Terminal => (t, "terminal event".to_string()),
            }
        }
        (End::FreeTime { free, .. }, None) => {
            let (_, t, _) = stage(model, sc.method, 0.0, y0, free, None, &mut rec)
                .map_err(|e| anyhow!("integration failed: {e}"))?;
            (
                t,
                format!("{free} s from the start (no phase changes to wait for)"),
            )
        }
    };
    let wall = started.elapsed();
    if let launcher::core::StopReason::TerminalEvent(i) = rec.record.stop {
        warnings.push(format!(
            "the terminal event `{}` stopped the run at t = {t_end} s",
            info.events[i].name
        ));
    }
    Ok(Run {
        info,
        params,
        rest,
        rest_outputs,
        qd0,
        frequencies_hz,
        rec,
        final_phase,
        t_transition,
        t_end,
        end_rule,
        warnings,
        wall,
    })
}

/// Time at which the recorded run entered `phase`, if it did.
fn final_entry<const N: usize>(rec: &Recorder<N>, phase: Option<usize>) -> Option<f64> {
    let p = phase?;
    rec.events
        .iter()
        .find(|e| e.fired.phase_after == p && e.fired.phase_before != p)
        .map(|e| e.fired.t)
}

fn to_array<const N: usize>(v: &[f64], what: &str) -> Result<[f64; N]> {
    v.try_into().map_err(|_| {
        anyhow!(
            "the spec gives {} {what}, the model has {N} coordinates",
            v.len()
        )
    })
}
