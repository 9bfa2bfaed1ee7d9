//! `lcmdp`: plan on a labeled constrained MDP from a TOML experiment file.
//!
//! The command line only: each command (`src/cmd/`) reads its flags, calls the planner library (`planner`),
//! writes its files through [`output`] and talks to the terminal. The pipeline itself lives in
//! `crates/planner`; nothing here chains its stages. Every command ends here, in one exit path: an
//! [`error::Outcome`] (exit 0, 1 or 5) or an [`error::Error`] printed as one line `error: ...` (exit 2, 3 or
//! 4; a stdout that could not be written is exit 4 too, once the command's files are written).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;
mod draw;
mod error;
mod output;
mod progress;

use error::Error;

#[derive(Parser)]
#[command(name = "lcmdp", version, about = "Risk-aware planning with temporal-logic tasks on labeled constrained MDPs")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one experiment and write DIR/report.json.
    Run(cmd::run::RunArgs),
    /// Rescale one terrain experiment to several grid sizes and write the pruning table (Markdown, CSV) and
    /// log-log plots of LP time against LP variables, with and without pruning.
    Sweep(cmd::sweep::SweepArgs),
    /// Replay a policy written by `lcmdp run` (DIR/policy.json) on an experiment's model without solving: check
    /// it against the model, evaluate it exactly, and simulate the controller step by step.
    Replay(cmd::replay::ReplayArgs),
    /// Print the JSON Schema of report.json (what docs/report.schema.json holds).
    Schema,
    /// The exact trade-off curve of the optimal value against one bound (`--vary bound.<cost>` or
    /// `--vary spec.<name>.min_probability`) over [--from, --to], from the LP's duals: every breakpoint with
    /// its slopes, the feasibility boundary; with `--vary2` one exact curve per value of a second parameter (a
    /// heat map). Writes DIR/tradeoff.csv, tradeoff.json and tradeoff.png/.svg; `--emit-jobs` writes job
    /// files for GNU parallel or a Slurm array instead.
    Tradeoff(cmd::tradeoff::TradeoffArgs),
    /// Merge the report.json files of the runs emitted by `lcmdp tradeoff --emit-jobs DIR` into tradeoff.csv
    /// and the figure (in DIR/collected, or --out).
    Collect(cmd::collect::CollectArgs),
    /// Run one terrain experiment end to end at several grid sizes with each solver method (each run in its
    /// own process) and write the phase timings, peak memory and certificate table and a log-log plot of solve
    /// time against LP variables.
    Scaling(cmd::scaling::ScalingArgs),
}

fn main() -> ExitCode {
    output::check_stdout();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // `--help` and `--version`: on stdout, exit 0. `lcmdp` alone: its help on stderr, exit 2 (clap's own).
        Err(e) if !e.use_stderr() || e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
        }
        Err(e) => return fail(&Error::Input(error::usage_message(&e))),
    };
    let result = match cli.command {
        Command::Run(args) => cmd::run::run(args),
        Command::Sweep(args) => cmd::sweep::run(args),
        Command::Replay(args) => cmd::replay::run(args),
        Command::Schema => cmd::schema::run(),
        Command::Tradeoff(args) => cmd::tradeoff::run(args),
        Command::Collect(args) => cmd::collect::run(args),
        Command::Scaling(args) => cmd::scaling::run(args),
    };
    // A stdout that could not take the summary fails the command (exit 4), after its files are written.
    match result.and_then(|outcome| output::stdout_error().map_or(Ok(outcome), Err)) {
        Ok(outcome) => outcome.into(),
        Err(e) => fail(&e),
    }
}

/// The one way a command fails: one line `error: ...` on stderr and the error's exit code.
fn fail(e: &Error) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(e.exit_code())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-line message of the command line `args` (after `lcmdp`).
    fn message(args: &[&str]) -> String {
        let e = Cli::try_parse_from(std::iter::once("lcmdp").chain(args.iter().copied())).err().expect("an error");
        assert!(e.use_stderr(), "{args:?} is not a usage error");
        error::usage_message(&e)
    }

    #[test]
    fn clap_errors_are_one_line_naming_the_flag() {
        let cases: [(&[&str], &str); 8] = [
            (
                &["run", "x", "--method", "simplex"],
                "--method: 'simplex' is not a method; expected lp, decomposition or auto",
            ),
            (&["run", "x", "--method"], "--method: a value is required; expected lp, decomposition or auto"),
            (
                &["run", "x", "--size", "0,5"],
                "--size: '0,5': expected ROWS,COLS, two positive integers such as 100,100",
            ),
            (&["tradeoff", "x", "--steps", "many"], "--steps: 'many': invalid digit found in string"),
            (
                &["tradeoff", "x", "--vary", "length"],
                "--vary: 'length': expected bound.<cost>, spec.<name>.min_probability, chance.<name>.min_probability \
                 or chance.<name>.budget",
            ),
            (&["run"], "the following required arguments were not provided: <EXPERIMENT> (see 'lcmdp run --help')"),
            (
                &["run", "x", "--foo"],
                "unexpected argument '--foo' found (tip: to pass '--foo' as a value, use '-- --foo'; see 'lcmdp run --help')",
            ),
            (
                &["plan"],
                "unrecognized subcommand 'plan' (tip: a similar subcommand exists: 'replay'; see 'lcmdp --help')",
            ),
        ];
        for (args, expected) in cases {
            assert_eq!(message(args), expected, "{args:?}");
        }
        // --help and --version are not errors: clap prints them on stdout.
        for flag in ["--help", "--version"] {
            assert!(!Cli::try_parse_from(["lcmdp", flag]).err().expect("a display").use_stderr(), "{flag}");
        }
    }
}
