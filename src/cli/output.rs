//! The files of a run: `timeseries.csv`, written row by row as the run
//! makes the rows ([`CsvRows`], an observer: nothing of the series stays in
//! memory), and `summary.json`.

use std::fmt::Write as _;
use std::fs::File;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};
use launcher::core::{ModelInfo, Observer, Row, Start, StopReason};
use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};

use super::outdir;
use super::results::{exit, peaks, rate_unit, Exit, Peaks};
use super::scenario::{Method, Run};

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
pub fn columns(info: &ModelInfo) -> Vec<Column> {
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

/// Writes the rows of a run to a CSV file as they come: `t`, the phase's
/// name, per coordinate its displacement from rest and its rate, then the
/// outputs. Numbers are the shortest text that reads back as the same
/// `f64` (`{:?}`). At most `max_rows` rows: one more stops the run with an
/// error (the run's length was checked up front; this guards against event
/// rows beyond the estimate).
pub struct CsvRows<const N: usize> {
    writer: csv::Writer<File>,
    path: PathBuf,
    info: &'static ModelInfo,
    rest: [f64; N],
    field: String,
    rows: usize,
    max_rows: usize,
    error: Option<anyhow::Error>,
    busy: Duration,
}

impl<const N: usize> CsvRows<N> {
    /// Creates `path` and writes the header of a model described by `info`.
    pub fn create(path: &Path, info: &'static ModelInfo, max_rows: usize) -> Result<Self> {
        let cannot = || format!("cannot create `{}`", path.display());
        let mut writer = csv::Writer::from_path(path).with_context(cannot)?;
        writer
            .write_record(columns(info).iter().map(|c| &c.name))
            .with_context(cannot)?;
        Ok(Self {
            writer,
            path: path.to_path_buf(),
            info,
            rest: [0.0; N],
            field: String::new(),
            rows: 0,
            max_rows,
            error: None,
            busy: Duration::ZERO,
        })
    }

    /// Time spent formatting and writing the rows so far.
    pub fn busy(&self) -> Duration {
        self.busy
    }

    /// Flushes the file; the first error of the run, if there was one (a
    /// failed write, too many rows, an interrupt).
    pub fn finish(mut self) -> Result<usize> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.writer
            .flush()
            .with_context(|| format!("cannot write `{}`", self.path.display()))?;
        Ok(self.rows)
    }

    fn write_row(&mut self, row: &Row<'_, N>) -> Result<()> {
        let w = &mut self.writer;
        let f = &mut self.field;
        let mut num = |w: &mut csv::Writer<File>, v: f64| {
            f.clear();
            let _ = write!(f, "{v:?}");
            w.write_field(f.as_bytes())
        };
        num(w, row.t)?;
        let phase = self.info.phases.get(row.phase).map_or("?", |p| p.name);
        w.write_field(phase)?;
        for i in 0..N {
            num(w, row.q[i] - self.rest[i])?;
            num(w, row.qd[i])?;
        }
        for &v in row.outputs {
            num(w, v)?;
        }
        w.write_record(None::<&[u8]>)?;
        Ok(())
    }
}

impl<const N: usize> Observer<N> for CsvRows<N> {
    fn begin(&mut self, start: &Start<'_, N>) {
        self.rest = *start.reference;
    }

    fn row(&mut self, row: &Row<'_, N>) -> ControlFlow<()> {
        if self.rows >= self.max_rows {
            self.error = Some(anyhow!(
                "the run made more than --max-rows {} rows (event rows beyond the grid); \
                 nothing written",
                self.max_rows
            ));
            return ControlFlow::Break(());
        }
        let started = Instant::now();
        let written = self.write_row(row);
        self.busy += started.elapsed();
        if let Err(e) = written {
            self.error = Some(anyhow!("cannot write `{}`: {e}", self.path.display()));
            return ControlFlow::Break(());
        }
        self.rows += 1;
        self.step(row.t)
    }

    fn step(&mut self, _t: f64) -> ControlFlow<()> {
        match outdir::check_interrupt() {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                self.error = Some(e);
                ControlFlow::Break(())
            }
        }
    }

    fn end(&mut self, outcome: &launcher::core::Outcome<N>) {
        if outcome.stop == StopReason::Observer && self.error.is_none() {
            self.error = Some(anyhow!("the run was stopped"));
        }
    }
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

/// Where the run started: the rest state unless coordinates were held at
/// start values (`--initial`, a spec's `start`).
#[derive(Debug, Serialize)]
struct StartState {
    q: Named,
    qd: Named,
}

#[derive(Debug, Serialize)]
struct Summary {
    model: &'static str,
    description: &'static str,
    parameters: Vec<Param>,
    rest: Rest,
    start: StartState,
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
    let out = &run.outcome;
    let rest_outputs = &run.summary.reference_outputs;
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
        .summary
        .events
        .iter()
        .map(|e| {
            let f = &e.event;
            let from_rest: Vec<f64> = (0..N).map(|i| f.q[i] - run.rest.q[i]).collect();
            Event {
                name: f.name,
                t: f.t,
                phase_before: phase(f.phase_before),
                phase_after: phase(f.phase_after),
                q: Named::of(coords(), &f.q),
                q_from_rest: Named::of(coords(), &from_rest),
                qd: Named::of(coords(), &f.qd),
                qd_after: Named::of(coords(), &f.qd_after),
                outputs: Named::of(outputs(), &e.outputs_before),
            }
        })
        .collect();
    let (method_name, rtol, atol, step) = match method {
        Method::Rk4 { h } => ("rk4", None, None, Some(h)),
        Method::Dopri5 { rtol, atol } => ("dopri5", Some(rtol), Some(atol), None),
    };
    let stop = match out.stop {
        StopReason::EndTime => "end time".to_string(),
        StopReason::TerminalEvent(i) => format!("terminal event `{}`", info.events[i].name),
        StopReason::WaitExpired => "longest wait for the last phase (--max-time)".to_string(),
        StopReason::Observer => "stopped".to_string(),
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
            outputs: Named::of(outputs(), rest_outputs),
            newton_iterations: run.rest.iterations,
            residual: run.rest.residual,
            initial_rates: Named::of(coords(), &run.qd0),
        },
        start: StartState {
            q: Named::of(coords(), &run.start),
            qd: Named::of(coords(), &run.qd0),
        },
        natural_frequencies_hz: freqs,
        natural_frequencies_error: freq_err,
        run: RunInfo {
            t0: 0.0,
            t_end: out.t,
            end_rule: run.end_rule.clone(),
            final_phase: run.final_phase.map(phase),
            t_transition: run.t_transition,
            stop,
            rows: out.rows,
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
                steps: out.stats.steps,
                rejected_steps: out.stats.rejected_steps,
                rhs_evaluations: out.stats.rhs_evaluations,
                event_evaluations: out.stats.event_evaluations,
                wall_time_s: run.wall.as_secs_f64(),
            },
        },
        columns: columns(info),
    };
    let text = serde_json::to_string_pretty(&summary)?;
    std::fs::write(path, text + "\n").with_context(|| format!("cannot write `{}`", path.display()))
}
