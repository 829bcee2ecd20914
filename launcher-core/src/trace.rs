//! Series for plots in bounded memory, whatever the length of the run.
//!
//! An [`Envelope`] keeps a series of `(t, v)` points in at most `capacity`
//! buckets of consecutive points; each bucket keeps its first, last,
//! smallest and largest point (the "M4" reduction of a line chart), so a
//! line drawn through the kept points in time order has every peak and
//! every valley of the full series, and at most one bucket per pixel
//! column loses nothing visible. While the series is shorter than the
//! capacity, every point is kept as it came. When the buckets are full,
//! neighbouring buckets merge pairwise and the width of a bucket doubles.
//!
//! [`Traces`] is an [`Observer`] with an envelope per coordinate.

use std::ops::ControlFlow;

use crate::observe::{Observer, Row};

/// One bucket: first, last, smallest and largest point, and the count.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bucket {
    first: (f64, f64),
    last: (f64, f64),
    min: (f64, f64),
    max: (f64, f64),
    n: usize,
}

impl Bucket {
    fn new(p: (f64, f64)) -> Self {
        Self {
            first: p,
            last: p,
            min: p,
            max: p,
            n: 1,
        }
    }

    fn push(&mut self, p: (f64, f64)) {
        self.last = p;
        if p.1 < self.min.1 {
            self.min = p;
        }
        if p.1 > self.max.1 {
            self.max = p;
        }
        self.n += 1;
    }

    /// `self` followed by `b`.
    fn merge(&mut self, b: &Bucket) {
        self.last = b.last;
        if b.min.1 < self.min.1 {
            self.min = b.min;
        }
        if b.max.1 > self.max.1 {
            self.max = b.max;
        }
        self.n += b.n;
    }
}

/// A decimated series that keeps its extremes (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    capacity: usize,
    width: usize,
    buckets: Vec<Bucket>,
    len: usize,
}

impl Envelope {
    /// Buckets kept by default: 2,048 (at most 8,192 points), a few per
    /// pixel column of a plot.
    pub const DEFAULT_CAPACITY: usize = 2048;

    /// An empty envelope of at most `capacity` buckets (at least 2; an odd
    /// capacity is rounded down to even).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(2) & !1;
        Self {
            capacity,
            width: 1,
            buckets: Vec::with_capacity(capacity),
            len: 0,
        }
    }

    /// Adds the point `(t, v)`; points come in time order. Non-finite
    /// values are skipped (a plot cannot draw them).
    pub fn push(&mut self, t: f64, v: f64) {
        if !v.is_finite() {
            return;
        }
        self.len += 1;
        if let Some(b) = self.buckets.last_mut() {
            if b.n < self.width {
                b.push((t, v));
                return;
            }
        }
        if self.buckets.len() == self.capacity {
            // Every bucket is full (the capacity is even): after the merge
            // the last one is full again, so the point starts a new one.
            self.halve();
        }
        self.buckets.push(Bucket::new((t, v)));
    }

    /// Merges neighbouring buckets pairwise; the width doubles.
    fn halve(&mut self) {
        let n = self.buckets.len() / 2;
        for k in 0..n {
            let mut b = self.buckets[2 * k];
            b.merge(&self.buckets[2 * k + 1]);
            self.buckets[k] = b;
        }
        self.buckets.truncate(n);
        self.width *= 2;
    }

    /// Points pushed (finite values only).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no point was pushed.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Consecutive points per bucket now (1 while nothing is merged).
    pub fn width(&self) -> usize {
        self.width
    }

    /// The kept points in time order: each bucket's first, extremes and
    /// last point, each once.
    pub fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.buckets.iter().flat_map(|b| {
            let mut mid = [b.min, b.max];
            if mid[1].0 < mid[0].0 {
                mid.swap(0, 1);
            }
            let all = [b.first, mid[0], mid[1], b.last];
            let mut out = [(0.0, 0.0); 4];
            let mut n = 0;
            for p in all {
                if n == 0 || out[n - 1] != p {
                    out[n] = p;
                    n += 1;
                }
            }
            out.into_iter().take(n)
        })
    }

    /// Smallest and largest value with their times, over every point
    /// pushed: `((t_min, min), (t_max, max))`.
    pub fn extremes(&self) -> Option<((f64, f64), (f64, f64))> {
        let mut it = self.buckets.iter();
        let first = it.next()?;
        let (mut lo, mut hi) = (first.min, first.max);
        for b in it {
            if b.min.1 < lo.1 {
                lo = b.min;
            }
            if b.max.1 > hi.1 {
                hi = b.max;
            }
        }
        Some((lo, hi))
    }
}

/// An [`Envelope`] of every coordinate of a run, and the time span of its
/// rows: what the plots of a run need, in bounded memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Traces {
    /// Per coordinate, the raw values.
    pub coordinates: Vec<Envelope>,
    /// Time of the first and last row.
    pub span: Option<(f64, f64)>,
    capacity: usize,
}

impl Traces {
    /// Envelopes of `capacity` buckets per coordinate (made for the
    /// coordinates of the first row).
    pub fn new(capacity: usize) -> Self {
        Self {
            coordinates: Vec::new(),
            span: None,
            capacity,
        }
    }
}

impl Default for Traces {
    fn default() -> Self {
        Self::new(Envelope::DEFAULT_CAPACITY)
    }
}

impl Observer for Traces {
    fn needs_outputs(&self) -> bool {
        false
    }
    fn row(&mut self, row: &Row<'_>) -> ControlFlow<()> {
        if self.coordinates.len() != row.q.len() {
            let c = self.capacity;
            self.coordinates = (0..row.q.len()).map(|_| Envelope::new(c)).collect();
        }
        for (e, &v) in self.coordinates.iter_mut().zip(row.q) {
            e.push(row.t, v);
        }
        self.span = Some(self.span.map_or((row.t, row.t), |(a, _)| (a, row.t)));
        ControlFlow::Continue(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_series_are_kept_whole() {
        let mut e = Envelope::new(8);
        let pts: Vec<(f64, f64)> = (0..8).map(|k| (k as f64, (k as f64).sin())).collect();
        for &(t, v) in &pts {
            e.push(t, v);
        }
        assert_eq!(e.points().collect::<Vec<_>>(), pts);
        assert_eq!(e.width(), 1);
    }

    #[test]
    fn long_series_keep_their_extremes_in_bounded_memory() {
        let mut e = Envelope::new(16);
        let n = 100_000;
        let f = |k: usize| {
            let t = k as f64 * 1e-3;
            ((t * 7.0).sin() * (1.0 + t), t)
        };
        let (mut lo, mut hi) = ((0.0, f64::INFINITY), (0.0, f64::NEG_INFINITY));
        for k in 0..n {
            let (v, t) = f(k);
            e.push(t, v);
            if v < lo.1 {
                lo = (t, v);
            }
            if v > hi.1 {
                hi = (t, v);
            }
        }
        assert_eq!(e.len(), n);
        let pts: Vec<_> = e.points().collect();
        assert!(pts.len() <= 4 * 16, "{} points", pts.len());
        assert!(pts.windows(2).all(|w| w[0].0 < w[1].0), "time order");
        assert_eq!(e.extremes(), Some((lo, hi)));
        assert!(pts.contains(&lo) && pts.contains(&hi));
        // The first and the last point of the series are kept.
        assert_eq!(pts[0], (0.0, 0.0));
        assert_eq!(*pts.last().unwrap(), (f(n - 1).1, f(n - 1).0));
    }
}
