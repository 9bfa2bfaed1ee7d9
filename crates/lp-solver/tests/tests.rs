//! The integration tests of the `lp-solver` crate, one test binary: each file is a module.

mod boundary;
mod mixture;
