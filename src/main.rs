//! `lcmdp`: plan on a labeled constrained MDP from a TOML experiment file.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use lcmdp_planner::{run, scaling, sweep, tradeoff};

#[derive(Parser)]
#[command(name = "lcmdp", version, about = "Risk-aware planning with temporal-logic tasks on labeled constrained MDPs")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one experiment and write DIR/report.json.
    Run {
        /// The experiment file (TOML).
        experiment: PathBuf,
        /// Output folder (default: beside the experiment file, named after it).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
        /// Also write DIR/product.drn: the product model in Storm's DRN format, accepting states labelled
        /// `accepting_<spec>`, for checking the LP with an independent model checker.
        #[arg(long)]
        export_product: bool,
        /// Also write DIR/model.drn: the model itself (for terrain runs, the grid world) in DRN format.
        #[arg(long)]
        export_model: bool,
        /// Also write DIR/induced.drn: the Markov chain the optimal policy induces on the product, a DTMC in
        /// DRN format with the accepting labels and the costs (`scripts/storm_check_policy.py DIR` checks it).
        #[arg(long)]
        export_induced: bool,
        /// Also write DIR/lp.mps: the LP that was solved, in free MPS format (for checking with another solver).
        #[arg(long)]
        export_lp: bool,
        /// Rescale a terrain experiment to ROWS,COLS cells first (start, goal, regions and cost bounds move with
        /// the grid, as in `lcmdp sweep`).
        #[arg(long, value_name = "ROWS,COLS", value_parser = parse_size)]
        size: Option<(usize, usize)>,
        /// Override `solver.method`: lp, decomposition or auto.
        #[arg(long)]
        method: Option<String>,
        /// Do not draw the figures.
        #[arg(long)]
        no_figures: bool,
        /// Do not write policy.json, policy.csv and plans.json (at 1000 x 1000 cells they take hundreds of MB).
        #[arg(long)]
        no_policy: bool,
    },
    /// Rescale one terrain experiment to several grid sizes and write the pruning table (Markdown, CSV) and
    /// log-log plots of LP time against LP variables, with and without pruning.
    Sweep {
        /// The sweep file (TOML, a `[sweep]` table).
        config: PathBuf,
        /// Output folder (default: beside the sweep file, named after it).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
    },
    /// Replay a policy written by `lcmdp run` (DIR/policy.json) on an experiment's model without solving: check
    /// it against the model, evaluate it exactly, and simulate the controller step by step.
    Replay {
        /// The experiment file (TOML) whose model and specs the policy was planned on.
        experiment: PathBuf,
        /// The policy file.
        policy: PathBuf,
        /// Trajectories to simulate (default: the experiment's `simulation.trajectories`).
        #[arg(long)]
        trajectories: Option<usize>,
        /// Also write the numbers as JSON to this file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
    },
    /// Print the JSON Schema of report.json (what docs/report.schema.json holds).
    Schema,
    /// The exact trade-off curve of the optimal value against one bound (`--vary bound.<cost>` or
    /// `--vary spec.<name>.min_probability`) over [--from, --to], from the LP's duals: every breakpoint with
    /// its slopes, the feasibility boundary; with `--vary2` one exact curve per value of a second parameter (a
    /// heat map). Writes DIR/tradeoff.csv, tradeoff.json and tradeoff.png/.svg; `--emit-jobs` writes job
    /// files for GNU parallel or a Slurm array instead.
    Tradeoff {
        /// The experiment file (TOML).
        experiment: PathBuf,
        /// The parameter: bound.<cost> or spec.<name>.min_probability (default: the file's [tradeoff] table).
        #[arg(long)]
        vary: Option<String>,
        /// The interval's start.
        #[arg(long, allow_negative_numbers = true)]
        from: Option<f64>,
        /// The interval's end.
        #[arg(long, allow_negative_numbers = true)]
        to: Option<f64>,
        /// A second parameter: one exact curve of --vary per value of it.
        #[arg(long)]
        vary2: Option<String>,
        /// The second parameter's start.
        #[arg(long, allow_negative_numbers = true)]
        from2: Option<f64>,
        /// The second parameter's end.
        #[arg(long, allow_negative_numbers = true)]
        to2: Option<f64>,
        /// Values of the second parameter, evenly spaced [default: 11].
        #[arg(long)]
        steps2: Option<usize>,
        /// Grid points of --vary for --emit-jobs and for the heat map's columns [default: 41].
        #[arg(long)]
        steps: Option<usize>,
        /// Output folder (default: beside the experiment file, `<name>_tradeoff`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
        /// Override `solver.method`: lp, decomposition or auto.
        #[arg(long)]
        method: Option<String>,
        /// Also write the optimal policy at each vertex of the curve (policy-<k>.json, as policy.json).
        #[arg(long)]
        policies: bool,
        /// Solve every point from scratch instead of from the earlier solves' work (to measure the warm starts).
        #[arg(long)]
        cold: bool,
        /// Do not solve: write one experiment file per grid point, jobs.txt, slurm.sh and jobs.json into DIR.
        #[arg(long, value_name = "DIR")]
        emit_jobs: Option<PathBuf>,
    },
    /// Merge the report.json files of the runs emitted by `lcmdp tradeoff --emit-jobs DIR` into tradeoff.csv
    /// and the figure (in DIR/collected, or --out).
    Collect {
        /// The jobs folder (with jobs.json).
        dir: PathBuf,
        /// Output folder (default: DIR/collected).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
    },
    /// Run one terrain experiment end to end at several grid sizes with each solver method (each run in its
    /// own process) and write the phase timings, peak memory and certificate table and a log-log plot of solve
    /// time against LP variables.
    Scaling {
        /// The scaling file (TOML, a `[scaling]` table).
        config: PathBuf,
        /// Output folder (default: beside the scaling file, named after it).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            experiment,
            out,
            quiet,
            export_product,
            export_model,
            export_induced,
            export_lp,
            size,
            method,
            no_figures,
            no_policy,
        } => {
            let overrides = run::Overrides { size, method, no_figures };
            let exports = run::Exports {
                product: export_product,
                model: export_model,
                induced: export_induced,
                lp: export_lp,
                policy: !no_policy,
            };
            run::cli(experiment, out, quiet, exports, overrides)
        }
        Command::Sweep { config, out, quiet } => sweep::cli(config, out, quiet),
        Command::Scaling { config, out, quiet } => scaling::cli(config, out, quiet),
        Command::Replay { experiment, policy, trajectories, out, quiet } => {
            run::replay_cli(experiment, policy, trajectories, out, quiet)
        }
        Command::Tradeoff {
            experiment,
            vary,
            from,
            to,
            vary2,
            from2,
            to2,
            steps2,
            steps,
            out,
            quiet,
            method,
            policies,
            cold,
            emit_jobs,
        } => tradeoff::cli(tradeoff::Args {
            experiment,
            vary,
            from,
            to,
            vary2,
            from2,
            to2,
            steps2,
            steps,
            out,
            quiet,
            method,
            policies,
            cold,
            emit_jobs,
        }),
        Command::Collect { dir, out, quiet } => tradeoff::collect_cli(dir, out, quiet),
        Command::Schema => {
            let text = serde_json::to_string_pretty(&planner::report::schema()).unwrap_or_default();
            lcmdp_planner::print_stdout(&format!("{text}\n"));
            ExitCode::SUCCESS
        }
    }
}

/// `--size ROWS,COLS`.
fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("'{s}': expected ROWS,COLS, two positive integers such as 100,100");
    let (r, c) = s.split_once(',').ok_or_else(bad)?;
    let r: usize = r.trim().parse().map_err(|_| bad())?;
    let c: usize = c.trim().parse().map_err(|_| bad())?;
    if r == 0 || c == 0 {
        return Err(bad());
    }
    Ok((r, c))
}
