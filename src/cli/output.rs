//! The rows of `simulate` as `timeseries.csv`, written row by row as the
//! run makes them ([`CsvRows`], an observer: nothing of the series stays in
//! memory). The columns and `summary.json` are the library's
//! ([`launcher::scenario::report`]).

use std::fs::File;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};
use launcher::core::{ModelInfo, Observer, Outcome, Row, Start, StopReason};
use launcher::scenario::report::columns;

use super::outdir;

/// Writes the rows of a run to a CSV file as they come: `t`, the phase's
/// name, per coordinate its displacement from rest and its rate, then the
/// outputs. Numbers are the shortest text that reads back as the same
/// `f64`, as `{:?}` writes it ([`super::shortest`]). At most `max_rows` rows: one more stops the run with an
/// error (the run's length was checked up front; this guards against event
/// rows beyond the estimate).
pub struct CsvRows {
    writer: csv::Writer<File>,
    path: PathBuf,
    info: Arc<ModelInfo>,
    rest: Vec<f64>,
    number: super::shortest::Buffer,
    rows: usize,
    max_rows: usize,
    error: Option<anyhow::Error>,
    busy: Duration,
}

impl CsvRows {
    /// Creates `path` and writes the header of a model described by `info`.
    pub fn create(path: &Path, info: Arc<ModelInfo>, max_rows: usize) -> Result<Self> {
        let cannot = || format!("cannot create `{}`", path.display());
        let mut writer = csv::Writer::from_path(path).with_context(cannot)?;
        writer
            .write_record(columns(&info).iter().map(|c| c.header()))
            .with_context(cannot)?;
        Ok(Self {
            writer,
            path: path.to_path_buf(),
            rest: vec![0.0; info.dim()],
            info,
            number: super::shortest::Buffer::new(),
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

    fn write_row(&mut self, row: &Row<'_>) -> Result<()> {
        let w = &mut self.writer;
        let f = &mut self.number;
        let mut num = |w: &mut csv::Writer<File>, v: f64| w.write_field(f.format(v));
        num(w, row.t)?;
        w.write_field(self.info.phase_name(row.phase))?;
        for ((q, rest), qd) in row.q.iter().zip(&self.rest).zip(row.qd) {
            num(w, q - rest)?;
            num(w, *qd)?;
        }
        for &v in row.outputs {
            num(w, v)?;
        }
        w.write_record(None::<&[u8]>)?;
        Ok(())
    }
}

impl Observer for CsvRows {
    fn begin(&mut self, start: &Start<'_>) {
        self.rest.clear();
        self.rest.extend_from_slice(start.reference);
    }

    fn row(&mut self, row: &Row<'_>) -> ControlFlow<()> {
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

    fn end(&mut self, outcome: &Outcome) {
        if outcome.stop == StopReason::Observer && self.error.is_none() {
            self.error = Some(anyhow!("the run was stopped"));
        }
    }
}

/// Writes `summary.json` of `run` (the library's report) to `path`.
pub fn write_json(run: &launcher::scenario::Run, path: &Path) -> Result<()> {
    std::fs::write(path, launcher::scenario::report::to_json(run))
        .with_context(|| format!("cannot write `{}`", path.display()))
}
