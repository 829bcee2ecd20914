//! The rows of a run in memory, flattened, for the doors that hand the
//! whole series out (the C interface, the Python module): a sink for
//! [`super::run`] with a bound on the rows, so that a run that would need
//! more memory than its caller allows is refused up front
//! ([`super::Scenario::check_rows`]) or stopped, never an abort.

use std::ops::{ControlFlow, Deref};
use std::sync::Arc;

use launcher_core::{EventRow, ModelInfo, Observer, Outcome, Record, Row};

/// Every row of a run (the runtime's [`Record`]: time, phase, coordinates,
/// rates and outputs, each flattened row after row), at most `max_rows` of
/// them. It reads as the [`Record`] it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Rows {
    record: Record,
    /// The most rows kept; one more stops the run ([`Rows::overflowed`]).
    pub max_rows: usize,
    /// Whether the run made more rows than `max_rows` (and was stopped).
    pub overflowed: bool,
}

impl Rows {
    /// An empty record of the rows of a model described by `info`, at most
    /// `max_rows` of them. Nothing is allocated until the rows come.
    pub fn new(info: Arc<ModelInfo>, max_rows: usize) -> Rows {
        Rows {
            record: Record::new(info),
            max_rows,
            overflowed: false,
        }
    }

    /// The rows.
    pub fn record(&self) -> &Record {
        &self.record
    }

    /// The series called `name`: a coordinate (raw), `der(NAME)` for a
    /// rate, or an output; `None` for a name that is none of these.
    pub fn series(&self, name: &str) -> Option<Vec<f64>> {
        let r = &self.record;
        if let Some(i) = r.info.coordinate_index(name) {
            return Some(r.coordinate(i).collect());
        }
        let rate = name.strip_prefix("der(").and_then(|s| s.strip_suffix(')'));
        if let Some(i) = rate.and_then(|c| r.info.coordinate_index(c)) {
            return Some(r.rate(i).collect());
        }
        let j = r.info.output_index(name)?;
        Some(r.output_series(j).collect())
    }
}

impl Deref for Rows {
    type Target = Record;
    fn deref(&self) -> &Record {
        &self.record
    }
}

impl Observer for Rows {
    fn row(&mut self, row: &Row<'_>) -> ControlFlow<()> {
        if self.record.len() >= self.max_rows {
            self.overflowed = true;
            return ControlFlow::Break(());
        }
        self.record.row(row)
    }

    fn event(&mut self, event: &EventRow<'_>) -> ControlFlow<()> {
        self.record.event(event)
    }

    fn end(&mut self, outcome: &Outcome) {
        self.record.end(outcome);
    }
}
