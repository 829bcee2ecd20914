//! The model as emission sees it: names, units, ranges and the derived
//! equations of every phase, as CAS nodes. Lowering makes it
//! ([`crate::lower`]); emission, the tapes and the verifier read it.

use crate::cas::Id;

/// Metadata of a parameter, for emission.
#[derive(Debug, Clone)]
pub struct ParamMeta {
    /// Identifier.
    pub name: String,
    /// Default value.
    pub default: f64,
    /// Unit.
    pub unit: String,
    /// Description.
    pub description: String,
}

/// Metadata of a coordinate.
#[derive(Debug, Clone)]
pub struct CoordMeta {
    /// Identifier.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Description.
    pub description: String,
    /// Sampling range.
    pub range: (f64, f64),
    /// Sampling range of the rate.
    pub rate_range: (f64, f64),
    /// Where the equilibrium search starts: the start value if the spec
    /// gives one, else the guess.
    pub initial: f64,
    /// The spec's start value: a run starts the coordinate there, held
    /// while the others settle (`None`: at the static equilibrium).
    pub start: Option<f64>,
    /// Initial rate.
    pub rate_initial: f64,
}

/// Metadata of an output.
#[derive(Debug, Clone)]
pub struct OutputMeta {
    /// Identifier.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Description.
    pub description: String,
}

/// Crossing direction of an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventDirection {
    /// Negative to positive.
    Rising,
    /// Positive to negative.
    Falling,
    /// Either.
    Either,
}

/// Metadata of an event.
#[derive(Debug, Clone)]
pub struct EventMeta {
    /// Identifier.
    pub name: String,
    /// Description.
    pub description: String,
    /// Crossing direction.
    pub direction: EventDirection,
    /// Phase watched in.
    pub from: Option<usize>,
    /// Phase entered.
    pub to: Option<usize>,
    /// Whether the run stops.
    pub terminal: bool,
}

/// One phase's equations.
#[derive(Debug, Clone)]
pub struct PhaseGen {
    /// Identifier.
    pub name: String,
    /// Description.
    pub description: String,
    /// Frozen coordinates.
    pub frozen: Vec<usize>,
    /// The derived equations.
    pub eq: crate::mechanics::Equations,
    /// Output expressions.
    pub outputs: Vec<Id>,
    /// Event expressions.
    pub events: Vec<Id>,
}

/// A model ready for emission.
#[derive(Debug, Clone)]
pub struct GenModel {
    /// Identifier (module name).
    pub name: String,
    /// Description.
    pub description: String,
    /// Where the spec came from, for the header.
    pub source: String,
    /// Parameters.
    pub params: Vec<ParamMeta>,
    /// Coordinates.
    pub coords: Vec<CoordMeta>,
    /// Outputs.
    pub outputs: Vec<OutputMeta>,
    /// Events.
    pub events: Vec<EventMeta>,
    /// Phases (at least one): their equations. A model with groups has one
    /// set of equations for all its phases, written with their switches.
    pub phases: Vec<PhaseGen>,
    /// The phases of a spec whose phases form groups; `None` otherwise.
    pub groups: Option<GroupsMeta>,
}

/// A phase as the runtime lists it.
#[derive(Debug, Clone)]
pub struct PhaseMeta {
    /// Identifier.
    pub name: String,
    /// Description.
    pub description: String,
    /// Frozen coordinates.
    pub frozen: Vec<usize>,
}

/// The phases of a model whose phases form groups (one phase machine per
/// group; see `launcher_core::groups`).
#[derive(Debug, Clone)]
pub struct GroupsMeta {
    /// Every phase, in spec order.
    pub phases: Vec<PhaseMeta>,
    /// Per phase: its group.
    pub group: Vec<usize>,
    /// Per phase: its switch parameter.
    pub switch: Vec<String>,
}
