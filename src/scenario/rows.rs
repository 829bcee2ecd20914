//! The rows of a run in memory, flattened, for the doors that hand the
//! whole series out (the C interface, the Python module): a sink for
//! [`super::run`] with a bound on the rows, so that a run that would need
//! more memory than its caller allows is refused up front
//! ([`super::Scenario::check_rows`]) or stopped, never an abort.

use std::ops::ControlFlow;

use launcher_core::{ModelInfo, Observer, Row};

/// Every row of a run: time, phase, coordinates, rates and outputs, each
/// flattened row after row.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rows {
    /// Number of coordinates.
    pub n: usize,
    /// Number of outputs.
    pub n_outputs: usize,
    /// Time of each row.
    pub times: Vec<f64>,
    /// Coordinates (raw), `n` per row.
    pub q: Vec<f64>,
    /// Rates, `n` per row.
    pub qd: Vec<f64>,
    /// Outputs, `n_outputs` per row.
    pub outputs: Vec<f64>,
    /// Phase of each row.
    pub phases: Vec<usize>,
    /// The most rows kept; one more stops the run ([`Rows::overflowed`]).
    pub max_rows: usize,
    /// Whether the run made more rows than `max_rows` (and was stopped).
    pub overflowed: bool,
}

impl Rows {
    /// An empty record of the rows of a model described by `info`, at most
    /// `max_rows` of them. Nothing is allocated until the rows come.
    pub fn new(info: &ModelInfo, max_rows: usize) -> Rows {
        Rows {
            n: info.dim(),
            n_outputs: info.outputs.len(),
            max_rows,
            ..Rows::default()
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    fn column(v: &[f64], width: usize, i: usize) -> impl Iterator<Item = f64> + '_ {
        v.iter().skip(i).step_by(width.max(1)).copied()
    }

    /// Coordinate `i` of every row (raw).
    pub fn coordinate(&self, i: usize) -> impl Iterator<Item = f64> + '_ {
        Self::column(&self.q, self.n, i)
    }

    /// Rate `i` of every row.
    pub fn rate(&self, i: usize) -> impl Iterator<Item = f64> + '_ {
        Self::column(&self.qd, self.n, i)
    }

    /// Output `j` of every row.
    pub fn output(&self, j: usize) -> impl Iterator<Item = f64> + '_ {
        Self::column(&self.outputs, self.n_outputs, j)
    }

    /// The series called `name` in a model described by `info`: a
    /// coordinate (raw), `der(NAME)` for a rate, or an output; `None` for a
    /// name that is none of these.
    pub fn series(&self, info: &ModelInfo, name: &str) -> Option<Vec<f64>> {
        if let Some(i) = info.coordinate_index(name) {
            return Some(self.coordinate(i).collect());
        }
        let rate = name.strip_prefix("der(").and_then(|s| s.strip_suffix(')'));
        if let Some(i) = rate.and_then(|c| info.coordinate_index(c)) {
            return Some(self.rate(i).collect());
        }
        let j = info.output_index(name)?;
        Some(self.output(j).collect())
    }
}

impl Observer for Rows {
    fn row(&mut self, row: &Row<'_>) -> ControlFlow<()> {
        if self.times.len() >= self.max_rows {
            self.overflowed = true;
            return ControlFlow::Break(());
        }
        self.times.push(row.t);
        self.q.extend_from_slice(row.q);
        self.qd.extend_from_slice(row.qd);
        self.phases.push(row.phase);
        if row.outputs.len() == self.n_outputs {
            self.outputs.extend_from_slice(row.outputs);
        } else {
            self.outputs
                .resize(self.outputs.len() + self.n_outputs, f64::NAN);
        }
        ControlFlow::Continue(())
    }
}
