//! Runtime for generated Lagrangian models.
//!
//! `launcher-core` knows nothing of rockets: it runs any type that implements
//! [`Model`], the trait the code generator emits for every spec.
//!
//! * [`solve`]: `A q'' = S` for the accelerations (Cholesky, LU fallback).
//! * [`ode`]: the state `y = (q, q')`, errors, the [`Stepper`] API.
//! * [`rk4`], [`dopri5`]: fixed-step RK4 and adaptive Dormand-Prince 5(4)
//!   with dense output; steps never allocate.
//! * [`events`]: location of event-function crossings and phase transitions.
//! * [`simulate`](mod@simulate), [`record`]: the driver and what it records.
//! * [`equilibrium`](mod@equilibrium): static equilibrium by Newton's method.
//! * [`linearize`](mod@linearize): mass and stiffness at rest, natural
//!   frequencies.

#![warn(missing_docs)]

pub mod dopri5;
pub mod equilibrium;
pub mod events;
pub mod linearize;
pub mod model;
pub mod ode;
pub mod record;
pub mod rk4;
pub mod simulate;
pub mod solve;

pub use dopri5::{Dopri5, Dopri5Options};
pub use equilibrium::{equilibrium, Equilibrium, EquilibriumError, EquilibriumOptions};
pub use events::EventLocator;
pub use linearize::{linearize, natural_frequencies, LinearizeError, Linearization, Modes};
pub use model::*;
pub use ode::{
    derivative, OutOfRange, Quantity, SimError, State, Stats, StepOutcome, Stepper,
};
pub use record::{Extremes, FiredEvent, Record, StopReason, Summary};
pub use rk4::Rk4;
pub use simulate::{simulate, Integrator, OutputGrid, SimOptions};
pub use solve::{solve_linear, SolveMethod};
