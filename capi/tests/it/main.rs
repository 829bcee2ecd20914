//! Integration tests of the C interface: the header against the exported
//! functions, and a C program compiled with the system's C compiler against
//! the same computations in Rust.

mod c_program;
mod header;
