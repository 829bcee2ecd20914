//! The files of a run: `timeseries.csv` and `summary.json`.

use std::path::Path;

use anyhow::{Context, Result};
use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};

use super::driver::Method;
use super::results::{exit, peaks, rate_unit, Exit, Peaks};
use super::scenario::Run;

/// Name, unit and meaning of one CSV column.
#[derive(Debug, Clone, Serialize)]
pub struct Column {
    /// Header name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// What the column holds.
    pub description: String,
}

/// The CSV columns of a run of a model with `info`: `t`, `phase`, then per
/// coordinate `<q>_from_rest` and `<q>_dot`, then every output by name.
pub fn columns(info: &launcher::core::ModelInfo) -> Vec<Column> {
    let col = |name: String, unit: &str, description: String| Column {
        name,
        unit: unit.to_string(),
        description,
    };
    let mut out = vec![
        col("t".into(), "s", "time".into()),
        col("phase".into(), "", "phase of the model in this row".into()),
    ];
    for c in info.coordinates {
        out.push(col(
            format!("{}_from_rest", c.name),
            c.unit,
            format!("{} minus its value at rest", c.description),
        ));
        out.push(col(
            format!("{}_dot", c.name),
            &rate_unit(c.unit),
            format!("rate of {}", c.name),
        ));
    }
    for o in info.outputs {
        out.push(col(
            o.name.to_string(),
            o.unit,
            format!("{} (as computed, not from rest)", o.description),
        ));
    }
    out
}

/// The shortest text that reads back as `v`, in scientific notation when
/// very small or large (`3.17e-17`, not 33 characters of zeros).
fn number(v: f64) -> String {
    format!("{v:?}")
}

/// Writes the rows of `run` to the CSV file `path`.
pub fn write_csv<const N: usize>(run: &Run<N>, path: &Path) -> Result<()> {
    let r = &run.rec.record;
    let info = run.info;
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create `{}`", path.display()))?;
    let header: Vec<String> = columns(info).into_iter().map(|c| c.name).collect();
    w.write_record(&header)?;
    let mut row: Vec<String> = Vec::with_capacity(header.len());
    for k in 0..r.len() {
        row.clear();
        row.push(number(r.times[k]));
        row.push(
            info.phases
                .get(r.phases[k])
                .map_or("?", |p| p.name)
                .to_string(),
        );
        for i in 0..N {
            row.push(number(r.q[k][i] - run.rest.q[i]));
            row.push(number(r.qd[k][i]));
        }
        row.extend(r.output_row(k).iter().map(|&v| number(v)));
        w.write_record(&row)?;
    }
    w.flush()
        .with_context(|| format!("cannot write `{}`", path.display()))?;
    Ok(())
}

/// Values keyed by name, serialized as a JSON object in the given order.
#[derive(Debug, Clone)]
pub struct Named(pub Vec<(String, f64)>);

impl Named {
    fn of(names: impl IntoIterator<Item = &'static str>, values: &[f64]) -> Self {
        Self(
            names
                .into_iter()
                .zip(values)
                .map(|(n, &v)| (n.to_string(), v))
                .collect(),
        )
    }
}

impl Serialize for Named {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// A parameter as used in the run.
#[derive(Debug, Serialize)]
struct Param {
    name: &'static str,
    value: f64,
    default: f64,
    unit: &'static str,
    description: &'static str,
}

#[derive(Debug, Serialize)]
struct Rest {
    t: f64,
    phase: &'static str,
    q: Named,
    outputs: Named,
    newton_iterations: usize,
    residual: f64,
    initial_rates: Named,
}

#[derive(Debug, Serialize)]
struct Event {
    name: &'static str,
    t: f64,
    phase_before: &'static str,
    phase_after: &'static str,
    q: Named,
    q_from_rest: Named,
    qd: Named,
    qd_after: Named,
    outputs: Named,
}

#[derive(Debug, Serialize)]
struct IntegratorStats {
    steps: usize,
    rejected_steps: usize,
    rhs_evaluations: usize,
    event_evaluations: usize,
    wall_time_s: f64,
}

#[derive(Debug, Serialize)]
struct Integrator {
    method: &'static str,
    rtol: Option<f64>,
    atol: Option<f64>,
    step: Option<f64>,
    output_dt: f64,
    stats: IntegratorStats,
}

#[derive(Debug, Serialize)]
struct RunInfo {
    t0: f64,
    t_end: f64,
    end_rule: String,
    final_phase: Option<&'static str>,
    t_transition: Option<f64>,
    stop: String,
    rows: usize,
    warnings: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Summary {
    model: &'static str,
    description: &'static str,
    parameters: Vec<Param>,
    rest: Rest,
    natural_frequencies_hz: Option<Vec<f64>>,
    natural_frequencies_error: Option<String>,
    run: RunInfo,
    events: Vec<Event>,
    exit: Option<Exit>,
    peaks: Peaks,
    integrator: Integrator,
    columns: Vec<Column>,
}

/// Writes the summary of `run` (integrated with `method`) to `path`.
pub fn write_json<const N: usize>(
    run: &Run<N>,
    method: Method,
    output_dt: f64,
    path: &Path,
) -> Result<()> {
    let info = run.info;
    let r = &run.rec.record;
    let coords = || info.coordinates.iter().map(|c| c.name);
    let outputs = || info.outputs.iter().map(|o| o.name);
    let phase = |p: usize| info.phases.get(p).map_or("?", |p| p.name);
    let parameters = info
        .params
        .iter()
        .zip(&run.params)
        .map(|(p, &(_, value))| Param {
            name: p.name,
            value,
            default: p.default,
            unit: p.unit,
            description: p.description,
        })
        .collect();
    let events = run
        .rec
        .events
        .iter()
        .map(|e| {
            let f = &e.fired;
            let from_rest: Vec<f64> = (0..N).map(|i| f.q[i] - run.rest.q[i]).collect();
            Event {
                name: f.name,
                t: f.t,
                phase_before: phase(f.phase_before),
                phase_after: phase(f.phase_after),
                q: Named::of(coords(), &f.q),
                q_from_rest: Named::of(coords(), &from_rest),
                qd: Named::of(coords(), &f.qd),
                qd_after: Named::of(coords(), &e.after.qd),
                outputs: Named::of(outputs(), &e.outputs_before),
            }
        })
        .collect();
    let (method_name, rtol, atol, step) = match method {
        Method::Rk4 { h } => ("rk4", None, None, Some(h)),
        Method::Dopri5 { rtol, atol } => ("dopri5", Some(rtol), Some(atol), None),
    };
    let stop = match r.stop {
        launcher::core::StopReason::EndTime => "end time".to_string(),
        launcher::core::StopReason::TerminalEvent(i) => {
            format!("terminal event `{}`", info.events[i].name)
        }
    };
    let (freqs, freq_err) = match &run.frequencies_hz {
        Ok(f) => (Some(f.clone()), None),
        Err(e) => (None, Some(e.clone())),
    };
    let summary = Summary {
        model: info.name,
        description: info.description,
        parameters,
        rest: Rest {
            t: 0.0,
            phase: phase(0),
            q: Named::of(coords(), &run.rest.q),
            outputs: Named::of(outputs(), &run.rest_outputs),
            newton_iterations: run.rest.iterations,
            residual: run.rest.residual,
            initial_rates: Named::of(coords(), &run.qd0),
        },
        natural_frequencies_hz: freqs,
        natural_frequencies_error: freq_err,
        run: RunInfo {
            t0: 0.0,
            t_end: run.t_end,
            end_rule: run.end_rule.clone(),
            final_phase: run.final_phase.map(phase),
            t_transition: run.t_transition,
            stop,
            rows: r.len(),
            warnings: run.warnings.clone(),
        },
        events,
        exit: exit(run),
        peaks: peaks(run),
        integrator: Integrator {
            method: method_name,
            rtol,
            atol,
            step,
            output_dt,
            stats: IntegratorStats {
                steps: r.stats.steps,
                rejected_steps: r.stats.rejected_steps,
                rhs_evaluations: r.stats.rhs_evaluations,
                event_evaluations: r.stats.event_evaluations,
                wall_time_s: run.wall.as_secs_f64(),
            },
        },
        columns: columns(info),
    };
    let text = serde_json::to_string_pretty(&summary)?;
    std::fs::write(path, text + "\n").with_context(|| format!("cannot write `{}`", path.display()))
}
