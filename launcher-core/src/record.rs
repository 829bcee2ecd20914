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
//! equilibrium, are derived on demand: [`Record::displacements`] and
//! [`Record::summary`] with `Some(q_ref)`.
//!
//! At an event there are up to two rows with the same time: the state just
//! before the transition, in the old phase, then the state after it (rates
//! of newly frozen coordinates zeroed), in the new phase. The second row is
//! left out when the transition changed nothing.

use std::ops::ControlFlow;

use crate::model::ModelInfo;
use crate::observe::{EventRow, FiredEvent, Observer, Outcome, Row, RowKind, StopReason};
use crate::stepper::Stats;
use crate::summary::Summary;

/// Everything a run made, row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct Record<const N: usize> {
    /// Static description of the model that ran.
    pub info: &'static ModelInfo,
    /// Time of each row.
    pub times: Vec<f64>,
    /// Coordinates of each row (raw, not displacements).
    pub q: Vec<[f64; N]>,
    /// Rates of each row.
    pub qd: Vec<[f64; N]>,
    /// Outputs, `n_outputs` per row, row after row.
    pub outputs: Vec<f64>,
    /// Number of outputs per row (`info.outputs.len()`).
    pub n_outputs: usize,
    /// Phase of each row.
    pub phases: Vec<usize>,
    /// Events that fired, in order.
    pub events: Vec<FiredEvent<N>>,
    /// Work counters of the stepper.
    pub stats: Stats,
    /// Why the run stopped.
    pub stop: StopReason,
}

impl<const N: usize> Record<N> {
    /// An empty record for a model described by `info`.
    pub fn new(info: &'static ModelInfo) -> Self {
        Self {
            info,
            times: Vec::new(),
            q: Vec::new(),
            qd: Vec::new(),
            outputs: Vec::new(),
            n_outputs: info.outputs.len(),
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

    /// Outputs of row `row`.
    pub fn output_row(&self, row: usize) -> &[f64] {
        &self.outputs[row * self.n_outputs..(row + 1) * self.n_outputs]
    }

    /// Output `j` of every row.
    pub fn output_series(&self, j: usize) -> impl Iterator<Item = f64> + '_ {
        (0..self.len()).map(move |r| self.outputs[r * self.n_outputs + j])
    }

    /// Coordinates minus `q_ref`, row by row.
    pub fn displacements(&self, q_ref: &[f64; N]) -> Vec<[f64; N]> {
        self.q
            .iter()
            .map(|q| std::array::from_fn(|i| q[i] - q_ref[i]))
            .collect()
    }

    /// Time and coordinates of the last row.
    pub fn last(&self) -> Option<(f64, &[f64; N], &[f64; N])> {
        let n = self.len();
        (n > 0).then(|| (self.times[n - 1], &self.q[n - 1], &self.qd[n - 1]))
    }

    /// Extremes of each coordinate (minus `q_ref` if given), rate and output
    /// over the recorded rows, and the events (without their outputs).
    pub fn summary(&self, q_ref: Option<&[f64; N]>) -> Summary<N> {
        let mut s = Summary::with_reference(q_ref.copied().unwrap_or([0.0; N]), Vec::new());
        for k in 0..self.len() {
            let _ = s.row(&Row {
                t: self.times[k],
                q: &self.q[k],
                qd: &self.qd[k],
                phase: self.phases[k],
                outputs: self.output_row(k),
                kind: RowKind::Grid,
            });
        }
        for e in &self.events {
            let _ = s.event(&EventRow {
                event: e,
                outputs_before: &[],
                outputs_after: &[],
            });
        }
        s
    }

    /// Row index of the first row at or after time `t`.
    pub fn row_at(&self, t: f64) -> Option<usize> {
        self.times.iter().position(|&s| s >= t)
    }
}

impl<const N: usize> Observer<N> for Record<N> {
    fn row(&mut self, row: &Row<'_, N>) -> ControlFlow<()> {
        self.times.push(row.t);
        self.q.push(*row.q);
        self.qd.push(*row.qd);
        self.phases.push(row.phase);
        if row.outputs.len() == self.n_outputs {
            self.outputs.extend_from_slice(row.outputs);
        } else {
            self.outputs
                .resize(self.outputs.len() + self.n_outputs, f64::NAN);
        }
        ControlFlow::Continue(())
    }

    fn event(&mut self, event: &EventRow<'_, N>) -> ControlFlow<()> {
        self.events.push(*event.event);
        ControlFlow::Continue(())
    }

    fn end(&mut self, outcome: &Outcome<N>) {
        self.stats = outcome.stats;
        self.stop = outcome.stop;
    }
}
