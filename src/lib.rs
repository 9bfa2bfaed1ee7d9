//! The experiment runner behind the `lcmdp` binary: reads a TOML experiment, runs the planning pipeline
//! (model -> DFA -> product -> pruning -> LP -> policy -> exact evaluation -> simulation) and writes the report.
//!
//! This is the only crate that knows TOML, files and terminals; the library crates under `crates/` know none
//! of them.

pub mod config;
pub mod progress;
pub mod run;
pub mod scaling;
pub mod sweep;
