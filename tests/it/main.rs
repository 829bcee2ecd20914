//! Integration tests of the program and the generated models.
//!
//! One test binary per crate: every module below was a test file of its own.

mod beam;
mod bin;
mod burst;
mod cli;
mod cli_spec;
mod common;
mod compare;
mod contact;
mod groups;
mod launcher_terms;
mod library;
mod miss;
mod modes;
mod paper;
mod pieces;
mod plots;
mod report;
mod shard;
mod spec_model;
mod start_and_spec;
mod studies_say;
mod study;
mod tape_bit_exact;
mod tape_vs_interpreter;
mod textbook;
mod tipoff;
mod units_on_input;
mod verify;
