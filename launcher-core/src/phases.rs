//! The phase machine: which phase a model is in, which events it watches,
//! what an event does, which coordinates are frozen.
//!
//! There is one phase machine for every model, and every use of a model
//! goes through it (the integrators and the driver, the studies, the C
//! interface, the Python module, the FMU in both its Co-Simulation and its
//! Model Exchange form): it lives in [`crate::Model`], which evaluates the
//! equations of the phases it says.
//!
//! # Phases and groups
//!
//! A model's phases belong to groups ([`crate::PhaseInfo::group`]); a model
//! whose spec names no groups has one group holding every phase. At any
//! time the model is in one phase of every group, starting in the first
//! phase of each. The rule of an event: it is watched while its
//! `from_phase` is the current phase of that phase's group (or always,
//! without one); when it fires, the group of its `to_phase` moves there and
//! every other group stays where it is. The coordinates frozen are those
//! frozen by any group's current phase; the stepper sets the rates of the
//! newly frozen ones to zero.
//!
//! [`PhaseMachine::phase`] is the phase of the group furthest behind (the
//! most phases still ahead of it in its group; of several such, the last
//! group): the model's own progress. With one group it is simply the
//! current phase. It is the last phase listed (when the spec lists the last
//! group last) exactly when every group has reached its last phase, so a
//! run that ends a given time after the model enters its last phase ends
//! that time after the last group got there, in whatever order the groups
//! went.
//!
//! Nothing here allocates after [`PhaseMachine::new`].

use crate::info::ModelInfo;

/// The current phase of every group, and what follows from them (see the
/// module docs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PhaseMachine {
    /// Per group: its first phase.
    initial: Vec<usize>,
    /// Per group: its current phase.
    current: Vec<usize>,
    /// Per phase: its group.
    group: Vec<usize>,
    /// Per phase: the number of phases after it in its group.
    ahead: Vec<usize>,
    /// Coordinates frozen by the current phases, ascending.
    frozen: Vec<usize>,
}

impl PhaseMachine {
    /// Every group in its first phase.
    pub fn new(info: &ModelInfo) -> Self {
        let groups = info.group_count();
        let group: Vec<usize> = info.phases.iter().map(|p| p.group).collect();
        let mut initial = vec![usize::MAX; groups];
        for (p, &g) in group.iter().enumerate() {
            initial[g] = initial[g].min(p);
        }
        // A group with no phase (a gap in the numbering) stays at phase 0.
        for i in &mut initial {
            if *i == usize::MAX {
                *i = 0;
            }
        }
        let ahead = (0..group.len())
            .map(|p| {
                (p + 1..group.len())
                    .filter(|&q| group[q] == group[p])
                    .count()
            })
            .collect();
        let capacity = info.phases.iter().map(|p| p.frozen.len()).sum();
        let mut m = Self {
            current: initial.clone(),
            initial,
            group,
            ahead,
            frozen: Vec::with_capacity(capacity),
        };
        m.update(info);
        m
    }

    /// Every group back in its first phase, then `phase`'s group in
    /// `phase` (`reset(info, 0)` is the start of a run).
    pub fn reset(&mut self, info: &ModelInfo, phase: usize) {
        self.current.copy_from_slice(&self.initial);
        self.enter(info, phase);
    }

    /// Moves `phase`'s group to `phase` (nothing for an index out of range).
    pub fn enter(&mut self, info: &ModelInfo, phase: usize) {
        if let Some(&g) = self.group.get(phase) {
            self.current[g] = phase;
            self.update(info);
        }
    }

    /// The phase of the group furthest behind (see the module docs).
    pub fn phase(&self) -> usize {
        let mut best = (0, 0);
        for &p in &self.current {
            let a = self.ahead.get(p).copied().unwrap_or(0);
            if a >= best.0 {
                best = (a, p);
            }
        }
        best.1
    }

    /// Per group, its current phase.
    pub fn current(&self) -> &[usize] {
        &self.current
    }

    /// Whether `phase` is the current phase of its group.
    pub fn is_current(&self, phase: usize) -> bool {
        self.group
            .get(phase)
            .is_some_and(|&g| self.current[g] == phase)
    }

    /// Whether event `event` is watched: its `from_phase` is current (or it
    /// has none).
    pub fn watches(&self, info: &ModelInfo, event: usize) -> bool {
        info.events
            .get(event)
            .is_some_and(|e| e.from_phase.is_none_or(|p| self.is_current(p)))
    }

    /// Applies event `event` if it is watched and leads somewhere: its
    /// `to_phase`'s group moves there. Returns the phase entered.
    pub fn fire(&mut self, info: &ModelInfo, event: usize) -> Option<usize> {
        if !self.watches(info, event) {
            return None;
        }
        let to = info.events.get(event)?.to_phase?;
        self.enter(info, to);
        Some(to)
    }

    /// Coordinates frozen by the current phases, ascending.
    pub fn frozen(&self) -> &[usize] {
        &self.frozen
    }

    fn update(&mut self, info: &ModelInfo) {
        self.frozen.clear();
        for &p in &self.current {
            if let Some(ph) = info.phases.get(p) {
                self.frozen.extend_from_slice(&ph.frozen);
            }
        }
        self.frozen.sort_unstable();
        self.frozen.dedup();
    }
}
