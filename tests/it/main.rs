//! Integration tests of the program and the generated models.
//!
//! One test binary per crate: every module below was a test file of its own.

mod cli;
mod common;
mod generated_vs_interpreter;
mod launcher_terms;
mod paper;
mod pieces;
mod tape_bit_exact;
mod textbook;
mod verify;
