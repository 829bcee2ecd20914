//! Integration tests of the FMU: the instance's state machine through its
//! safe API, the description, and the packing program. FMPy, a real
//! importer, runs the packed FMU in `fmu/tests/test_fmpy.py`.

mod instance;
mod package;
mod spec;
