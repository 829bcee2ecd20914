//! A summary of a run in bounded memory: the extremes of every coordinate
//! (from the reference), rate and output (raw and from their value at the
//! reference), when they occur, and the events with the outputs around
//! them. What a study that runs thousands of launches keeps of each.
//!
//! [`Summary`] is an [`Observer`]: it updates its extremes row by row and
//! keeps no rows, so its size does not grow with the length of the run
//! (the events are kept up to [`Summary::DEFAULT_MAX_EVENTS`], the rest
//! counted).

use std::ops::ControlFlow;

use crate::observe::{Event, EventRow, Observer, Row, Start};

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
            Self::update(&mut out, t, v);
        }
        out
    }

    /// Takes the value `v` at `t` into `e` (NaNs are skipped; a tie keeps
    /// the earlier time).
    #[inline]
    pub fn update(e: &mut Option<Self>, t: f64, v: f64) {
        if v.is_nan() {
            return;
        }
        match e {
            None => {
                *e = Some(Self {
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

    /// Peak absolute value and its time: `(|value|, t)`.
    pub fn peak_abs(&self) -> (f64, f64) {
        if self.max.abs() >= self.min.abs() {
            (self.max.abs(), self.t_max)
        } else {
            (self.min.abs(), self.t_min)
        }
    }
}

/// An event kept by a [`Summary`], with the outputs around it.
#[derive(Debug, Clone, PartialEq)]
pub struct EventSnapshot {
    /// The event.
    pub event: Event,
    /// Outputs just before the transition (empty without outputs).
    pub outputs_before: Vec<f64>,
    /// Outputs just after the transition (empty without outputs).
    pub outputs_after: Vec<f64>,
}

/// Extremes of every series and the events of a run, in bounded memory.
///
/// As an observer it takes its reference (the coordinates subtracted from
/// every row, and the outputs there) from [`Start`]; built by
/// [`crate::Record::summary`] it takes the one given there.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Coordinates subtracted from every row's coordinates (empty: none).
    pub reference: Vec<f64>,
    /// Outputs at the reference (rates zero, start time, initial phase);
    /// empty when not known.
    pub reference_outputs: Vec<f64>,
    /// Per coordinate, minus the reference (sized by the first row).
    pub coordinates: Vec<Option<Extremes>>,
    /// Per rate.
    pub rates: Vec<Option<Extremes>>,
    /// Per output, as computed (empty without outputs).
    pub outputs: Vec<Option<Extremes>>,
    /// Per output, minus its value at the reference (empty when the
    /// reference outputs are not known).
    pub outputs_from_reference: Vec<Option<Extremes>>,
    /// The events, in order, up to `max_events` of them.
    pub events: Vec<EventSnapshot>,
    /// Events that fired beyond `max_events` (counted, not kept).
    pub events_dropped: usize,
    /// Rows seen.
    pub rows: usize,
    /// Time of the first and of the last row.
    pub span: Option<(f64, f64)>,
    with_outputs: bool,
    max_events: usize,
}

impl Default for Summary {
    fn default() -> Self {
        Self::new()
    }
}

impl Summary {
    /// Events kept by default; a model whose events fire every oscillation
    /// keeps the first ones and counts the others.
    pub const DEFAULT_MAX_EVENTS: usize = 1000;

    /// A summary of coordinates, rates and outputs.
    pub fn new() -> Self {
        Self {
            reference: Vec::new(),
            reference_outputs: Vec::new(),
            coordinates: Vec::new(),
            rates: Vec::new(),
            outputs: Vec::new(),
            outputs_from_reference: Vec::new(),
            events: Vec::new(),
            events_dropped: 0,
            rows: 0,
            span: None,
            with_outputs: true,
            max_events: Self::DEFAULT_MAX_EVENTS,
        }
    }

    /// A summary of coordinates and rates, and the events with their
    /// outputs: the driver evaluates no outputs on the rows for it (what a
    /// study of peak displacements and exit quantities needs).
    pub fn without_outputs() -> Self {
        Self {
            with_outputs: false,
            ..Self::new()
        }
    }

    /// The same summary keeping at most `max` events.
    pub fn with_max_events(self, max: usize) -> Self {
        Self {
            max_events: max,
            ..self
        }
    }

    /// A summary with the given reference, for rows fed by hand.
    pub fn with_reference(reference: Vec<f64>, reference_outputs: Vec<f64>) -> Self {
        let mut s = Self::new();
        s.set_reference(reference, reference_outputs);
        s
    }

    fn set_reference(&mut self, reference: Vec<f64>, reference_outputs: Vec<f64>) {
        self.reference = reference;
        self.reference_outputs = reference_outputs;
    }

    /// The first kept event called `name`.
    pub fn find_event(&self, name: &str) -> Option<&EventSnapshot> {
        self.events.iter().find(|e| e.event.name == name)
    }

    /// The first kept event that entered phase `phase` from another one.
    pub fn entering(&self, phase: usize) -> Option<&EventSnapshot> {
        self.events
            .iter()
            .find(|e| e.event.phase_after == phase && e.event.phase_before != phase)
    }
}

impl Observer for Summary {
    fn needs_outputs(&self) -> bool {
        self.with_outputs
    }

    fn needs_event_outputs(&self) -> bool {
        true
    }

    fn begin(&mut self, start: &Start<'_>) {
        self.set_reference(start.reference.to_vec(), start.reference_outputs.to_vec());
    }

    fn row(&mut self, row: &Row<'_>) -> ControlFlow<()> {
        let t = row.t;
        let n = row.q.len();
        if self.coordinates.len() != n {
            self.coordinates = vec![None; n];
            self.rates = vec![None; n];
        }
        if self.reference.len() != n {
            self.reference = vec![0.0; n];
        }
        for i in 0..n {
            Extremes::update(&mut self.coordinates[i], t, row.q[i] - self.reference[i]);
            Extremes::update(&mut self.rates[i], t, row.qd[i]);
        }
        let n = row.outputs.len();
        if n > 0 {
            if self.outputs.len() != n {
                self.outputs = vec![None; n];
            }
            for (e, &v) in self.outputs.iter_mut().zip(row.outputs) {
                Extremes::update(e, t, v);
            }
            if self.reference_outputs.len() == n {
                if self.outputs_from_reference.len() != n {
                    self.outputs_from_reference = vec![None; n];
                }
                for ((e, &v), &r) in self
                    .outputs_from_reference
                    .iter_mut()
                    .zip(row.outputs)
                    .zip(&self.reference_outputs)
                {
                    Extremes::update(e, t, v - r);
                }
            }
        }
        self.rows += 1;
        self.span = Some(self.span.map_or((t, t), |(a, _)| (a, t)));
        ControlFlow::Continue(())
    }

    fn event(&mut self, e: &EventRow<'_>) -> ControlFlow<()> {
        if self.events.len() < self.max_events {
            self.events.push(EventSnapshot {
                event: e.event.to_owned(),
                outputs_before: e.outputs_before.to_vec(),
                outputs_after: e.outputs_after.to_vec(),
            });
        } else {
            self.events_dropped += 1;
        }
        ControlFlow::Continue(())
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
        // A tie keeps the first time.
        let e = Extremes::of([(0.0, 1.0), (1.0, 1.0)]).unwrap();
        assert_eq!((e.t_max, e.t_min), (0.0, 0.0));
    }
}
