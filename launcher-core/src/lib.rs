//! Runtime for generated Lagrangian models.
//!
//! `launcher-core` knows nothing of rockets: it runs any type that implements
//! [`Model`], the trait the code generator emits for every spec.
//!
//! * [`state`]: the state `y = (q, q')`; [`error`]: what can stop a run.
//! * [`solve`]: dense linear solves (`L D L^T` Cholesky, LU fallback).
//! * [`ode`]: the first-order system, `q'' = A^-1 S`.
//! * [`stepper`]: the [`Stepper`] API shared by the integrators.
//! * [`rk4`], [`dopri5`]: fixed-step RK4 and adaptive Dormand-Prince 5(4)
//!   with dense output; steps never allocate.
//! * [`events`]: location of event-function crossings and phase transitions.
//! * [`simulate`](mod@simulate): the driver ([`run`]: end at a time or a
//!   time after a phase is entered, output grid, event rows, divergence);
//!   [`launch`](mod@launch): static equilibrium, then a run from rest.
//! * [`observe`]: what the driver hands out (rows, events, notices, the
//!   outcome) to an [`Observer`] the caller chooses: [`record`] keeps
//!   everything, [`summary`] the extremes and events in bounded memory,
//!   [`trace`] bounded series for plots.
//! * [`equilibrium`](mod@equilibrium): static equilibrium by Newton's method.
//! * [`linearize`](mod@linearize): mass and stiffness at rest, natural
//!   frequencies.
//! * [`modes`]: damped modes from the quadratic eigenvalue problem:
//!   frequencies, damping ratios, shapes, rigid-body modes.
//!
//! # Example
//!
//! A mass on a spring under gravity, `m x'' = -k x - m g`, written the way
//! the code generator writes models; then its rest position, its natural
//! frequency and a run from rest with a release velocity.
//!
//! ```
//! use launcher_core::*;
//!
//! struct Hanging { m: f64, k: f64, g: f64 }
//!
//! static INFO: ModelInfo = ModelInfo {
//!     name: "hanging",
//!     description: "mass on a spring",
//!     params: &[],
//!     coordinates: &[CoordInfo {
//!         name: "x", unit: "m", description: "height",
//!         range: (-1.0, 1.0), rate_range: (-1.0, 1.0), start: None,
//!     }],
//!     outputs: &[OutputInfo { name: "spring_force", unit: "N", description: "" }],
//!     events: &[EventInfo {
//!         name: "top", description: "rate crosses zero downwards",
//!         direction: Direction::Falling, from_phase: None, to_phase: None,
//!         terminal: true,
//!     }],
//!     phases: &[PhaseInfo { name: "main", description: "", frozen: &[] }],
//! };
//!
//! // What defines the model; the Jacobians, the kinetic energy and the
//! // combined `mass_matrix_rhs` come from the trait's defaults.
//! impl Model<1> for Hanging {
//!     fn info(&self) -> &'static ModelInfo { &INFO }
//!     fn mass_matrix(&self, _: f64, _: &[f64; 1], a: &mut [[f64; 1]; 1]) { a[0][0] = self.m }
//!     fn rhs(&self, _: f64, q: &[f64; 1], _: &[f64; 1], s: &mut [f64; 1]) {
//!         s[0] = -self.k * q[0] - self.m * self.g
//!     }
//!     fn potential_gradient(&self, _: f64, q: &[f64; 1], g: &mut [f64; 1]) {
//!         g[0] = self.k * q[0] + self.m * self.g
//!     }
//!     fn potential_hessian(&self, _: f64, _: &[f64; 1], h: &mut [[f64; 1]; 1]) { h[0][0] = self.k }
//!     fn potential_energy(&self, _: f64, q: &[f64; 1]) -> f64 {
//!         0.5 * self.k * q[0] * q[0] + self.m * self.g * q[0]
//!     }
//!     fn dissipation(&self, _: f64, _: &[f64; 1], _: &[f64; 1]) -> f64 { 0.0 }
//!     fn generalized_forces(&self, _: f64, _: &[f64; 1], _: &[f64; 1], f: &mut [f64; 1]) { f[0] = 0.0 }
//!     fn outputs(&self, _: f64, q: &[f64; 1], _: &[f64; 1], out: &mut [f64]) { out[0] = -self.k * q[0] }
//!     fn events(&self, _: f64, _: &[f64; 1], qd: &[f64; 1], out: &mut [f64]) { out[0] = qd[0] }
//! }
//!
//! let mut model = Hanging { m: 2.0, k: 800.0, g: 9.81 };
//!
//! // Static equilibrium: x = -m g / k.
//! let rest = equilibrium(&model, 0.0, &[0.0], &EquilibriumOptions::default()).unwrap();
//! assert!((rest.q[0] + 2.0 * 9.81 / 800.0).abs() < 1e-12);
//!
//! // Natural frequency: sqrt(k / m) / (2 pi) = 20 / (2 pi) Hz.
//! let f = natural_frequencies(&model, 0.0, &rest.q).unwrap();
//! assert!((f[0] - 20.0 / (2.0 * std::f64::consts::PI)).abs() < 1e-12);
//!
//! // Thrown up from rest at 1 m/s: it stops at the top after a quarter
//! // period, pi / (2 w) = pi / 40 s (the terminal event `top`).
//! let options = SimOptions::new(Integrator::dopri5(1e-10, 1e-12), 1.0)
//!     .with_output(OutputGrid::Uniform { dt: 1e-3 });
//! let record = simulate(&mut model, 0.0, rest.q, [1.0], &options).unwrap();
//! assert_eq!(record.stop, StopReason::TerminalEvent(0));
//! assert!((record.events[0].t - std::f64::consts::PI / 40.0).abs() < 1e-10);
//! // Peak displacement from rest: amplitude v0 / w = 0.05 m.
//! let summary = record.summary(Some(&rest.q));
//! assert!((summary.coordinates[0].unwrap().max - 0.05).abs() < 1e-9);
//!
//! // The same as a launch: the rest state found, the run from there, and
//! // only the summary kept (no rows in memory).
//! let mut launch_options = LaunchOptions::new(options);
//! launch_options.rates = Some([1.0]);
//! let mut peaks = Summary::without_outputs();
//! let l = launch(&mut model, &launch_options, &mut peaks).unwrap();
//! assert_eq!(l.rest.q, rest.q);
//! assert_eq!(l.outcome.stop, StopReason::TerminalEvent(0));
//! assert_eq!(peaks.coordinates, summary.coordinates);
//! assert_eq!(peaks.events[0].event.t, record.events[0].t);
//! ```

#![warn(missing_docs)]

pub mod dopri5;
pub mod equilibrium;
pub mod error;
pub mod events;
pub mod groups;
pub mod launch;
pub mod linearize;
pub mod model;
pub mod modes;
pub mod observe;
pub mod ode;
pub mod record;
pub mod rk4;
pub mod simulate;
pub mod solve;
pub mod state;
pub mod stepper;
pub mod summary;
pub mod trace;

pub use dopri5::{Dopri5, Dopri5Options};
pub use equilibrium::{
    equilibrium, equilibrium_holding, Equilibrium, EquilibriumError, EquilibriumOptions,
};
pub use error::{OutOfRange, Quantity, SimError};
pub use events::EventLocator;
pub use groups::{GroupState, PhaseGroups};
pub use launch::{
    final_phase, launch, rest_state, rest_state_holding, Launch, LaunchError, LaunchOptions,
};
pub use linearize::{linearize, natural_frequencies, Linearization, LinearizeError, Modes};
pub use model::*;
pub use modes::{damped_modes, DampedMode, DampedModes, ModeKind, ModesError};
pub use observe::{
    EventRow, FiredEvent, Notice, Observer, Outcome, Row, RowKind, Start, StopReason,
};
pub use ode::{accelerations, derivative};
pub use record::Record;
pub use rk4::Rk4;
pub use simulate::{
    run, run_with_reference, simulate, End, Integrator, OutputGrid, SimOptions, FALLBACK_H_INIT,
};
pub use solve::{solve_linear, SolveMethod};
pub use state::State;
pub use stepper::{Stats, StepOutcome, Stepper};
pub use summary::{EventSnapshot, Extremes, Summary};
pub use trace::{Envelope, Traces};
