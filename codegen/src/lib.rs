//! From a model spec to generated Rust: the spec language, a small CAS,
//! Lagrangian mechanics, common subexpression elimination into instruction
//! tapes, their Rust text, and their interpreter (bit for bit what the
//! generated code computes).

#![warn(missing_docs)]

pub mod cas;
pub mod emit;
pub mod lower;
pub mod mechanics;
pub mod report;
pub mod spec;
pub mod tape;
