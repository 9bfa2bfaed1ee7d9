//! The command line behind the `lcmdp` binary: reads the command, calls the planner library (`planner`), writes
//! the files and talks to the terminal. The pipeline itself lives in `crates/planner`; nothing here chains its
//! stages.

#![deny(missing_docs)]

pub mod output;
pub mod policy_figures;
pub mod progress;
pub mod run;
pub mod scaling;
pub mod sweep;
pub mod tradeoff;

/// Prints `text` on stdout; a closed or full stdout ends the output quietly instead of panicking (the report
/// and the figures are written before anything is printed).
pub fn print_stdout(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|_| out.flush());
}
