//! `lcmdp replay EXP.toml POLICY.json`: a policy written by `lcmdp run`, checked against the experiment's model,
//! evaluated exactly and simulated step by step as a controller, without solving.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{Overrides, input_files, load};
use crate::error::{Error, Outcome};
use crate::output::{COMPLETE, print_stdout, same_file, write_atomic};

/// The flags of `lcmdp replay`.
#[derive(Debug, clap::Args)]
pub(crate) struct ReplayArgs {
    /// The experiment file (TOML) whose model and specs the policy was planned on.
    experiment: PathBuf,
    /// The policy file.
    policy: PathBuf,
    /// Rescale a terrain experiment to ROWS,COLS cells first, as `lcmdp run --size` does (to replay the policy of
    /// such a run).
    #[arg(long, value_name = "ROWS,COLS", value_parser = super::run::parse_size)]
    size: Option<(usize, usize)>,
    /// Trajectories to simulate (default: the experiment's `simulation.trajectories`).
    #[arg(long)]
    trajectories: Option<usize>,
    /// Also write the numbers as JSON to this file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long)]
    quiet: bool,
}

/// `lcmdp replay`: loads the policy (through the planner's bounded reader), checks it against the experiment's
/// model, evaluates it exactly and runs the trajectories of the controller; prints the numbers and, with
/// `--out`, writes them as JSON.
///
/// # Errors
/// Bad input (a policy of another model, a truncated or foreign file, an improper policy, a policy file that an
/// earlier run left in a run's folder, too many trajectories, an `--out` that is one of the inputs), a planner
/// failure, or an output that cannot be written.
pub(crate) fn run(args: ReplayArgs) -> Result<Outcome, Error> {
    let exp = load(&args.experiment, Overrides { size: args.size, ..Overrides::default() })?;
    if let Some(out) = &args.out {
        let mut inputs = input_files(&args.experiment, &exp);
        inputs.push(args.policy.clone());
        if let Some(input) = inputs.iter().find(|i| same_file(out, i)) {
            return Err(Error::Input(format!(
                "{}: --out: the same file as {}, an input of this replay: write the numbers to another file",
                out.display(),
                input.display()
            )));
        }
    }
    check_listed(&args.policy)?;
    let n = args.trajectories.unwrap_or(exp.simulation.trajectories);
    if n > planner::experiment::MAX_TRAJECTORIES {
        return Err(Error::Input(format!(
            "--trajectories: {n} is more than the limit of {}",
            planner::experiment::MAX_TRAJECTORIES
        )));
    }
    let r = planner::controller::replay(&exp, &args.policy, n)?;
    if let Some(file) = &args.out {
        let text = serde_json::to_string_pretty(&r).map_err(|e| Error::write(file, &e))?;
        write_atomic(file, text.as_bytes())?;
    }
    if !args.quiet {
        let mut text = format!("policy: {} rules, model {}\n", r.rules, r.model_hash);
        for (name, v) in &r.evaluation.costs {
            let _ = write!(text, "  {name:>10}: exact {v:.6}");
            if let Some(m) = r.simulation.as_ref().and_then(|s| s.costs.get(name)) {
                let _ = write!(text, ", simulated {:.4}", m.mean);
                if let Some(ci) = m.ci95 {
                    let _ = write!(text, " [{:.4}, {:.4}]", ci[0], ci[1]);
                }
            }
            text.push('\n');
        }
        for (name, v) in &r.evaluation.specs {
            let _ = write!(text, "  {name:>10}: exact {:.6}", v.probability.unwrap_or(f64::NAN));
            if let Some(p) = r.simulation.as_ref().and_then(|s| s.specs.get(name)) {
                let _ = write!(text, ", simulated {:.4} [{:.4}, {:.4}]", p.probability, p.ci95[0], p.ci95[1]);
            }
            text.push('\n');
        }
        for (name, c) in &r.chance {
            let _ = write!(text, "  {name:>10}: exact P({}) {:.6}", c.counter, c.exact);
            if let Some(p) = r.simulation.as_ref().and_then(|s| s.within.get(&c.counter)) {
                let _ = write!(text, ", simulated {:.4} [{:.4}, {:.4}]", p.probability, p.ci95[0], p.ci95[1]);
            }
            text.push('\n');
        }
        if let Some(s) = &r.simulation {
            let _ = writeln!(
                text,
                "{} trajectories (seed {}): {} truncated, {} off the policy",
                s.trajectories, s.seed, s.truncated, s.off_policy
            );
        }
        print_stdout(&text);
    }
    Ok(Outcome::Success)
}

/// A policy file in a run's folder must be one of that run's files: when the folder has a `COMPLETE`, it must
/// list the file (a file it does not list was left by an earlier run, by a version of `lcmdp` that did not
/// remove it).
///
/// # Errors
/// [`Error::Input`] naming the file and the folder's `COMPLETE`.
fn check_listed(policy: &Path) -> Result<(), Error> {
    let dir = policy.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let complete = dir.join(COMPLETE);
    if !complete.is_file() {
        return Ok(());
    }
    let Some(name) = policy.file_name().map(|n| n.to_string_lossy().into_owned()) else { return Ok(()) };
    let list = super::read_text(&complete, 16 << 20)
        .map_err(|e| Error::Input(format!("{}: cannot read: {e}", complete.display())))?;
    if list.lines().any(|l| l.trim() == name) {
        return Ok(());
    }
    Err(Error::Input(format!(
        "{}: not a file of the run in {}: its {COMPLETE} does not list it (an earlier run's file, left beside a \
         later run's report)",
        policy.display(),
        dir.display()
    )))
}
