//! From a model spec to generated Rust: the spec language, a small CAS,
//! Lagrangian mechanics, common subexpression elimination and emission.

#![warn(missing_docs)]

pub mod cas;
pub mod emit;
pub mod lower;
pub mod mechanics;
pub mod report;
pub mod spec;
pub mod tape;
