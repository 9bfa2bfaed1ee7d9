//! Cross-crate integration tests, one binary (see each module).

mod common;

mod bad_inputs;
mod chance;
mod cli;
mod collect_properties;
mod geo;
mod hand;
mod policy_readers;
mod properties;
mod sweep;
mod tradeoff;
mod trust;
