//! The one error type of every command, and the exit status it maps to (README, "Exit status"): 0 certified
//! optimal, 1 infeasible, unbounded or not solved (the results are still written), 2 bad input, 3 an internal
//! failure (a bug), 4 an output that cannot be written, 5 an answer whose certificate fails (the results are
//! written, and say so). Every error is printed as one line `error: ...` by `main`.

use std::process::ExitCode;

/// Why a command failed.
#[derive(Debug, thiserror::Error)]
pub(crate) enum Error {
    /// Bad input (exit 2): the experiment, model, spec, configuration or command line is malformed; the message
    /// names the file and line or field, or the flag.
    #[error("{0}")]
    Input(String),
    /// The planner failed: bad input (exit 2) or an internal failure (exit 3), as [`planner::Error::is_input`]
    /// says.
    #[error(transparent)]
    Planner(#[from] planner::Error),
    /// Something failed that should not (exit 3): a bug.
    #[error("{0}")]
    Internal(String),
    /// An output cannot be written (exit 4): a full disk, a folder made read-only during the run.
    #[error("{file}: cannot write: {message}")]
    Write {
        /// The file.
        file: String,
        /// What failed.
        message: String,
    },
}

impl Error {
    /// Writing `file` failed with `e`.
    pub(crate) fn write(file: &std::path::Path, e: &dyn std::fmt::Display) -> Error {
        Error::Write { file: file.display().to_string(), message: e.to_string() }
    }

    /// The exit code: 2 bad input, 3 an internal failure, 4 an output that cannot be written.
    pub(crate) fn exit_code(&self) -> u8 {
        match self {
            Error::Input(_) => 2,
            Error::Planner(e) if e.is_input() => 2,
            Error::Planner(_) | Error::Internal(_) => 3,
            Error::Write { .. } => 4,
        }
    }
}

/// How a command that ran to its end finished.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Exit 0: optimal; every solve, point or size as expected.
    Success,
    /// Exit 1: the results are written, but not every answer is the certified optimum: a run that is infeasible,
    /// unbounded or not solved (its report has the diagnosis), trade-off solves that failed, sweep objectives that
    /// disagree, collected points without a report. The warnings are on stderr.
    NotOptimal,
    /// Exit 5: the solver returned a policy, but its certificate fails (the report says `"outcome":
    /// "uncertified"` and why): not an answer to rely on.
    Uncertified,
}

impl Outcome {
    /// The outcome of a plan's [`planner::Outcome`].
    pub fn of(o: planner::Outcome) -> Outcome {
        match o {
            planner::Outcome::Certified => Outcome::Success,
            planner::Outcome::Uncertified => Outcome::Uncertified,
            _ => Outcome::NotOptimal,
        }
    }

    /// The worse of two outcomes (uncertified is worse than not optimal: it is an answer that looks like one).
    pub fn worst(self, other: Outcome) -> Outcome {
        let rank = |o: Outcome| match o {
            Outcome::Success => 0,
            Outcome::NotOptimal => 1,
            Outcome::Uncertified => 2,
        };
        if rank(other) > rank(self) { other } else { self }
    }

    /// [`Outcome::Success`] if `ok`, else [`Outcome::NotOptimal`].
    pub fn from_ok(ok: bool) -> Outcome {
        if ok { Outcome::Success } else { Outcome::NotOptimal }
    }
}

impl From<Outcome> for ExitCode {
    fn from(o: Outcome) -> ExitCode {
        match o {
            Outcome::Success => ExitCode::SUCCESS,
            Outcome::NotOptimal => ExitCode::from(1),
            Outcome::Uncertified => ExitCode::from(5),
        }
    }
}

/// A command-line error of clap as one line (without `error: `), as every other bad input: the flag, the value
/// and what was expected, then clap's tips and which `--help` to read, in parentheses. clap's usage block and
/// its "For more information, try '--help'" are left out.
pub(crate) fn usage_message(e: &clap::Error) -> String {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    let text = |kind| match e.get(kind) {
        Some(ContextValue::String(s)) => Some(s.clone()),
        _ => None,
    };
    // `--method <METHOD>` -> `--method`; a positional `<EXPERIMENT>` stays as it is.
    let flag = |arg: &str| {
        if arg.starts_with('-') { arg.split(' ').next().unwrap_or("").to_string() } else { arg.to_string() }
    };
    let expected = match e.get(ContextKind::ValidValue) {
        Some(ContextValue::Strings(v)) => match v.split_last() {
            Some((last, [])) => Some(last.clone()),
            Some((last, rest)) => Some(format!("{} or {last}", rest.join(", "))),
            None => None,
        },
        _ => None,
    };
    let rendered = e.render().to_string();
    let mut notes: Vec<String> =
        rendered.lines().filter_map(|l| l.trim().strip_prefix("tip: ")).map(|t| format!("tip: {t}")).collect();
    let message = match (e.kind(), text(ContextKind::InvalidArg), text(ContextKind::InvalidValue)) {
        (ErrorKind::InvalidValue, Some(arg), Some(value)) if value.is_empty() => {
            let expected = expected.map(|x| format!("; expected {x}")).unwrap_or_default();
            format!("{}: a value is required{expected}", flag(&arg))
        }
        (ErrorKind::InvalidValue, Some(arg), Some(value)) => match expected {
            // `--method <METHOD>` names the thing: `'simplex' is not a method; expected lp, decomposition or auto`.
            Some(x) => {
                let what = arg.split_once(" <").map_or("value", |(_, n)| n.trim_end_matches('>')).to_lowercase();
                format!("{}: '{value}' is not a {what}; expected {x}", flag(&arg))
            }
            None => format!("{}: '{value}' is not valid", flag(&arg)),
        },
        (ErrorKind::ValueValidation, Some(arg), Some(value)) => {
            // The value parser's message; it names the value itself, or the value is put before it.
            let reason = std::error::Error::source(e).map(|s| s.to_string()).unwrap_or_default();
            if reason.contains(&format!("'{value}'")) {
                format!("{}: {reason}", flag(&arg))
            } else {
                format!("{}: '{value}': {reason}", flag(&arg))
            }
        }
        _ => {
            // clap's own first paragraph, its lines joined, and where to read the usage: `lcmdp run --help` (the
            // command's words of clap's `Usage:` line).
            let first = rendered.split("\n\n").next().unwrap_or("");
            let first = first.strip_prefix("error: ").unwrap_or(first);
            let usage = rendered
                .lines()
                .find_map(|l| l.strip_prefix("Usage: "))
                .map(|u| u.split(' ').take_while(|w| !w.starts_with(['[', '<', '-'])).collect::<Vec<_>>().join(" "));
            if let Some(command) = usage.filter(|c| !c.is_empty()) {
                notes.push(format!("see '{command} --help'"));
            }
            first.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
        }
    };
    if notes.is_empty() { message } else { format!("{message} ({})", notes.join("; ")) }
}
