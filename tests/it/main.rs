//! Integration tests of the program and the generated models.
//!
//! One test binary per crate: every module below was a test file of its own.

mod bin;
mod cli;
mod common;
mod compare;
mod generated_vs_interpreter;
mod launcher_terms;
mod modes;
mod paper;
mod pieces;
mod study;
mod textbook;
mod verify;
