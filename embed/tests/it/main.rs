//! Integration tests of the run-time-sized view of the models and of the
//! launch scenario.

mod dyn_model;
mod launch;
mod spec;
