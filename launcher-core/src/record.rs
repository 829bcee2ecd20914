//! The full record of a run: every row of time, state, outputs and phase,
//! the events that fired, work counters and why the run stopped.
//!
//! [`Record`] is the [`Observer`] that keeps everything in memory (its size
//! grows with the run; a summary or a plot needs far less: see
//! [`crate::Summary`] and [`crate::Traces`]). [`crate::simulate()`] runs a
//! model into one.
//!
//! The record keeps the **raw** coordinates `q` (outputs are computed from
//! them). Displacements from a reference state, e.g. the static
//! equilibrium, are derived on demand: [`Record::displacement`] and
//! [`Record::summary`] with `Some(q_ref)`.
//!
//! At an event there are up to two rows with the same time: the state just
//! before the transition, in the old phase, then the state after it (rates
//! of newly frozen coordinates zeroed), in the new phase. The second row is
//! left out when the transition changed nothing.

use std::ops::ControlFlow;
use std::sync::Arc;

use crate::info::ModelInfo;
use crate::observe::{Event, EventRow, Observer, Outcome, Row, RowKind, StopReason};
use crate::stepper::Stats;
use crate::summary::Summary;

/// Everything a run made, row by row (the coordinates, rates and outputs
/// of all rows flattened, row after row).
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Description of the model that ran.
    pub info: Arc<ModelInfo>,
    /// Number of coordinates.
    pub n: usize,
    /// Time of each row.
    pub times: Vec<f64>,
    /// Coordinates, `n` per row (raw, not displacements).
    pub q: Vec<f64>,
    /// Rates, `n` per row.
    pub qd: Vec<f64>,
    /// Outputs, `n_outputs` per row.
    pub outputs: Vec<f64>,
    /// Number of outputs per row (`info.outputs.len()`).
    pub n_outputs: usize,
    /// Phase of each row.
    pub phases: Vec<usize>,
    /// Events that fired, in order.
    pub events: Vec<Event>,
    /// Work counters of the stepper.
    pub stats: Stats,
    /// Why the run stopped.
    pub stop: StopReason,
}

impl Record {
    /// An empty record for a model described by `info`.
    pub fn new(info: Arc<ModelInfo>) -> Self {
        Self {
            n: info.dim(),
            n_outputs: info.outputs.len(),
            info,
            times: Vec::new(),
            q: Vec::new(),
            qd: Vec::new(),
            outputs: Vec::new(),
            phases: Vec::new(),
            events: Vec::new(),
            stats: Stats::default(),
            stop: StopReason::EndTime,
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

    /// Coordinates of row `row`.
    pub fn q_row(&self, row: usize) -> &[f64] {
        &self.q[row * self.n..(row + 1) * self.n]
    }

    /// Rates of row `row`.
    pub fn qd_row(&self, row: usize) -> &[f64] {
        &self.qd[row * self.n..(row + 1) * self.n]
    }

    /// Outputs of row `row`.
    pub fn output_row(&self, row: usize) -> &[f64] {
        &self.outputs[row * self.n_outputs..(row + 1) * self.n_outputs]
    }

    /// Coordinate `i` of every row.
    pub fn coordinate(&self, i: usize) -> impl Iterator<Item = f64> + '_ {
        (0..self.len()).map(move |r| self.q[r * self.n + i])
    }

    /// Rate `i` of every row.
    pub fn rate(&self, i: usize) -> impl Iterator<Item = f64> + '_ {
        (0..self.len()).map(move |r| self.qd[r * self.n + i])
    }

    /// Output `j` of every row.
    pub fn output_series(&self, j: usize) -> impl Iterator<Item = f64> + '_ {
        (0..self.len()).map(move |r| self.outputs[r * self.n_outputs + j])
    }

    /// Coordinate `i` minus `q_ref[i]`, row by row.
    pub fn displacement(&self, i: usize, q_ref: &[f64]) -> Vec<f64> {
        self.coordinate(i).map(|v| v - q_ref[i]).collect()
    }

    /// Time, coordinates and rates of the last row.
    pub fn last(&self) -> Option<(f64, &[f64], &[f64])> {
        let n = self.len();
        (n > 0).then(|| (self.times[n - 1], self.q_row(n - 1), self.qd_row(n - 1)))
    }

    /// Extremes of each coordinate (minus `q_ref` if given), rate and output
    /// over the recorded rows, and the events (without their outputs).
    pub fn summary(&self, q_ref: Option<&[f64]>) -> Summary {
        let reference = q_ref.map_or_else(|| vec![0.0; self.n], <[f64]>::to_vec);
        let mut s = Summary::with_reference(reference, Vec::new());
        for k in 0..self.len() {
            let _ = s.row(&Row {
                t: self.times[k],
                q: self.q_row(k),
                qd: self.qd_row(k),
                phase: self.phases[k],
                outputs: self.output_row(k),
                kind: RowKind::Grid,
            });
        }
        for e in &self.events {
            s.events.push(crate::summary::EventSnapshot {
                event: e.clone(),
                outputs_before: Vec::new(),
                outputs_after: Vec::new(),
            });
        }
        s
    }

    /// Row index of the first row at or after time `t`.
    pub fn row_at(&self, t: f64) -> Option<usize> {
        self.times.iter().position(|&s| s >= t)
    }

    /// The first event called `name`.
    pub fn find_event(&self, name: &str) -> Option<&Event> {
        self.events.iter().find(|e| e.name == name)
    }
}

impl Observer for Record {
    fn row(&mut self, row: &Row<'_>) -> ControlFlow<()> {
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

    fn event(&mut self, event: &EventRow<'_>) -> ControlFlow<()> {
        self.events.push(event.event.to_owned());
        ControlFlow::Continue(())
    }

    fn end(&mut self, outcome: &Outcome) {
        self.stats = outcome.stats;
        self.stop = outcome.stop;
    }
}
