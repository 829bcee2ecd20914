//! The record of a run: rows of time, state, outputs and phase, the events
//! that fired, work counters, and summaries (extremes and when they occur).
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

use crate::model::ModelInfo;
use crate::stepper::Stats;

/// An event that fired during the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiredEvent<const N: usize> {
    /// Index in `info().events`.
    pub index: usize,
    /// Name of the event.
    pub name: &'static str,
    /// Time of the event.
    pub t: f64,
    /// Coordinates at the event.
    pub q: [f64; N],
    /// Rates at the event, before the transition.
    pub qd: [f64; N],
    /// Phase before the event.
    pub phase_before: usize,
    /// Phase after the transition (equal to `phase_before` for a terminal
    /// event, whose transition is not applied).
    pub phase_after: usize,
    /// Whether the event is terminal.
    pub terminal: bool,
}

/// Why the run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The end time was reached.
    EndTime,
    /// A terminal event fired (index in `info().events`).
    TerminalEvent(usize),
}

/// Largest and smallest value of a series and when they occur (the first
/// time, if repeated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    /// Largest value.
    pub max: f64,
    /// Time of the largest value.
    pub t_max: f64,
    /// Smallest value.
    pub min: f64,
    /// Time of the smallest value.
    pub t_min: f64,
}

impl Extremes {
    /// Extremes of `(t, value)` pairs; `None` for an empty series. NaNs are
    /// skipped.
    pub fn of<I: IntoIterator<Item = (f64, f64)>>(series: I) -> Option<Self> {
        let mut out: Option<Self> = None;
        for (t, v) in series {
            if v.is_nan() {
                continue;
            }
            match &mut out {
                None => {
                    out = Some(Self {
                        max: v,
                        t_max: t,
                        min: v,
                        t_min: t,
                    })
                }
                Some(e) => {
                    if v > e.max {
                        e.max = v;
                        e.t_max = t;
                    }
                    if v < e.min {
                        e.min = v;
                        e.t_min = t;
                    }
                }
            }
        }
        out
    }

    /// Peak absolute value and its time: `(|value|, t)`.
    pub fn peak_abs(&self) -> (f64, f64) {
        if self.max.abs() >= self.min.abs() {
            (self.max.abs(), self.t_max)
        } else {
            (self.min.abs(), self.t_min)
        }
    }
}

/// Extremes of every recorded series; `None` entries for series that are
/// all NaN.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Per coordinate (displacement if a reference was given).
    pub coordinates: Vec<Option<Extremes>>,
    /// Per rate.
    pub rates: Vec<Option<Extremes>>,
    /// Per output.
    pub outputs: Vec<Option<Extremes>>,
}

/// Everything recorded by [`crate::simulate()`].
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
    /// over the recorded rows.
    pub fn summary(&self, q_ref: Option<&[f64; N]>) -> Summary {
        let times = &self.times;
        let coordinates = (0..N)
            .map(|i| {
                let r = q_ref.map_or(0.0, |q| q[i]);
                Extremes::of(times.iter().zip(&self.q).map(|(&t, q)| (t, q[i] - r)))
            })
            .collect();
        let rates = (0..N)
            .map(|i| Extremes::of(times.iter().zip(&self.qd).map(|(&t, qd)| (t, qd[i]))))
            .collect();
        let outputs = (0..self.n_outputs)
            .map(|j| Extremes::of(times.iter().copied().zip(self.output_series(j))))
            .collect();
        Summary {
            coordinates,
            rates,
            outputs,
        }
    }

    /// Row index of the first row at or after time `t`.
    pub fn row_at(&self, t: f64) -> Option<usize> {
        self.times.iter().position(|&s| s >= t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extremes_and_peak() {
        let e = Extremes::of([(0.0, 1.0), (1.0, -3.0), (2.0, 2.0), (3.0, f64::NAN)]).unwrap();
        assert_eq!((e.max, e.t_max, e.min, e.t_min), (2.0, 2.0, -3.0, 1.0));
        assert_eq!(e.peak_abs(), (3.0, 1.0));
        assert!(Extremes::of(std::iter::empty()).is_none());
    }
}
