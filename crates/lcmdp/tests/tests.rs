//! The integration tests of the `lcmdp` crate, one test binary: each file is a module.

mod common;
mod drn;
mod drn_hardening;
mod drn_storm_dump;
mod validation;
