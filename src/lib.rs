//! Launch dynamics of a rocket launcher on a vehicle.
//!
//! The models in [`models`] are generated at build time from the specs in
//! `model-spec/` by the `codegen` crate; the runtime that integrates them is
//! `launcher-core`, re-exported as [`core`]. [`spec_model`] runs any spec
//! without a rebuild: derived in-process and evaluated on its tapes, bit for
//! bit what the generated code of the same spec computes.

pub use launcher_core as core;

/// The generated models, one module per spec in `model-spec/`.
#[allow(
    clippy::all,
    clippy::pedantic,
    non_snake_case,
    unused_variables,
    unused_parens,
    missing_docs
)]
#[macro_use]
pub mod models {
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}

pub mod spec_model;
pub mod verify;
