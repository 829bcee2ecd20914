//! Groups of phases: several phase machines in one model.
//!
//! A model whose phases form groups (a spec whose `[[phase]]` tables name a
//! `group`: one per rocket of a burst) is, at any time, in one phase of
//! every group. The rule of an event: it is watched while its `from_phase`
//! is the current phase of that phase's group (or always, without one);
//! when it fires, the group of its `to_phase` moves there and every other
//! group stays where it is. The coordinates frozen are those frozen by any
//! group's current phase, and the rates of the newly frozen ones are set to
//! zero by the stepper, as for a single machine.
//!
//! The equations are one set for every combination of the groups' phases:
//! each phase has a switch, a parameter that is 1 while the phase is current
//! and 0 otherwise, and the equations depend on the switches (the code
//! generator writes a phase's substitutions and frozen coordinates with
//! them). [`GroupState`] keeps the current phases; the model writes the
//! switches from it after every change.
//!
//! `Model::phase` of such a model is the phase of the group furthest behind
//! (the most phases still ahead of it in its group; of several such, the
//! last group): the model's own progress. It is the last phase listed
//! (when the spec lists the last group last) exactly when every group has
//! reached its last phase, so a run that ends a given time after the model
//! enters its last phase ends that time after the last group got there,
//! in whatever order the groups went.

use crate::model::ModelInfo;

/// Static description of the groups of a model's phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhaseGroups {
    /// Per phase (an index in `ModelInfo::phases`): its group. The first
    /// phase of a group, in this order, is where the group starts.
    pub group: &'static [usize],
    /// Per phase: the name of its switch parameter.
    pub switch: &'static [&'static str],
}

impl PhaseGroups {
    /// Number of groups.
    pub fn count(&self) -> usize {
        self.group.iter().map(|&g| g + 1).max().unwrap_or(0)
    }

    /// The first phase of every group, by group.
    pub fn initial(&self) -> Vec<usize> {
        let mut first = vec![usize::MAX; self.count()];
        for (p, &g) in self.group.iter().enumerate() {
            first[g] = first[g].min(p);
        }
        first
    }
}

/// The current phase of every group, and what follows from them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GroupState {
    /// Per group: its current phase.
    current: Vec<usize>,
    /// Coordinates frozen by the current phases, ascending.
    frozen: Vec<usize>,
}

impl GroupState {
    /// Every group in its first phase.
    pub fn new(info: &ModelInfo, groups: &PhaseGroups) -> Self {
        let mut s = Self {
            current: groups.initial(),
            frozen: Vec::new(),
        };
        s.update(info);
        s
    }

    /// Every group back in its first phase, then `phase`'s group in
    /// `phase` (what `Model::set_phase` does: `set_phase(0)` is the start).
    pub fn reset(&mut self, info: &ModelInfo, groups: &PhaseGroups, phase: usize) {
        self.current = groups.initial();
        self.enter(info, groups, phase);
    }

    /// Moves `phase`'s group to `phase` (nothing for an index out of range).
    pub fn enter(&mut self, info: &ModelInfo, groups: &PhaseGroups, phase: usize) {
        if let Some(&g) = groups.group.get(phase) {
            self.current[g] = phase;
            self.update(info);
        }
    }

    /// The phase of the group furthest behind (see the module docs): what
    /// `Model::phase` reports.
    pub fn phase(&self, groups: &PhaseGroups) -> usize {
        let ahead = |p: usize| {
            let g = groups.group[p];
            (p + 1..groups.group.len())
                .filter(|&q| groups.group[q] == g)
                .count()
        };
        let mut best = (0, 0);
        for &p in &self.current {
            let a = ahead(p);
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
        self.current.contains(&phase)
    }

    /// Whether event `event` is watched: its `from_phase` is current (or it
    /// has none).
    pub fn watches(&self, info: &ModelInfo, event: usize) -> bool {
        info.events
            .get(event)
            .is_some_and(|e| e.from_phase.is_none_or(|p| self.is_current(p)))
    }

    /// Applies event `event` if it is watched: its `to_phase`'s group moves
    /// there. Returns the phase entered.
    pub fn fire(&mut self, info: &ModelInfo, groups: &PhaseGroups, event: usize) -> Option<usize> {
        if !self.watches(info, event) {
            return None;
        }
        let to = info.events.get(event)?.to_phase?;
        self.enter(info, groups, to);
        Some(to)
    }

    /// Coordinates frozen by the current phases, ascending.
    pub fn frozen(&self) -> &[usize] {
        &self.frozen
    }

    /// The value of every phase's switch: `(name, 1.0)` for the current
    /// phases, `(name, 0.0)` for the others.
    pub fn switches<'a>(
        &'a self,
        groups: &'a PhaseGroups,
    ) -> impl Iterator<Item = (&'static str, f64)> + 'a {
        groups
            .switch
            .iter()
            .enumerate()
            .map(|(p, &name)| (name, if self.is_current(p) { 1.0 } else { 0.0 }))
    }

    fn update(&mut self, info: &ModelInfo) {
        self.frozen.clear();
        for &p in &self.current {
            if let Some(ph) = info.phases.get(p) {
                self.frozen.extend_from_slice(ph.frozen);
            }
        }
        self.frozen.sort_unstable();
        self.frozen.dedup();
    }
}
