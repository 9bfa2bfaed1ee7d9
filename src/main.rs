//! `lcmdp`: plan on a labeled constrained MDP from a TOML experiment file.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use lcmdp_planner::{config, run, scaling, sweep};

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
        Command::Run { experiment, out, quiet, export_product, export_model, export_lp, size, method, no_figures } => {
            let overrides = Overrides { size, method, no_figures };
            let exports = Exports { product: export_product, model: export_model, lp: export_lp };
            run_one(experiment, out, quiet, exports, overrides)
        }
        Command::Sweep { config, out, quiet } => sweep::cli(config, out, quiet),
        Command::Scaling { config, out, quiet } => scaling::cli(config, out, quiet),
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

/// Command-line changes to the experiment.
struct Overrides {
    size: Option<(usize, usize)>,
    method: Option<String>,
    no_figures: bool,
}

/// Which extra files `lcmdp run` writes.
struct Exports {
    product: bool,
    model: bool,
    lp: bool,
}

fn run_one(path: PathBuf, out: Option<PathBuf>, quiet: bool, exports: Exports, overrides: Overrides) -> ExitCode {
    let mut exp = match config::load(&path) {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some((rows, cols)) = overrides.size
        && let Err(e) = sweep::rescale(&mut exp, rows, cols, true, &path.display().to_string())
    {
        eprintln!("error: --size: {e}");
        return ExitCode::from(2);
    }
    if let Some(m) = &overrides.method {
        exp.solver.method = match m.as_str() {
            "lp" => config::MethodConfig::Lp,
            "decomposition" => config::MethodConfig::Decomposition,
            "auto" => config::MethodConfig::Auto,
            other => {
                eprintln!("error: --method: '{other}' is not a method; expected lp, decomposition or auto");
                return ExitCode::from(2);
            }
        };
    }
    if overrides.no_figures {
        exp.figures.enabled = false;
    }
    let progress = !quiet && std::io::stderr().is_terminal();
    let outcome = match run::run_with_progress(&path, exp, progress) {
        Ok(o) => o,
        Err(run::RunError::Input(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
        Err(run::RunError::Internal(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(3);
        }
    };
    let dir = out.unwrap_or_else(|| path.with_extension(""));
    let report = run::report(&outcome);
    let write = std::fs::create_dir_all(&dir)
        .and_then(|_| std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(&report).unwrap()));
    if let Err(e) = write {
        eprintln!("error: {}: cannot write report.json: {e}", dir.display());
        return ExitCode::from(3);
    }
    let write_drn = |name: &str, model: &lcmdp::Lcmdp| -> Result<(), String> {
        let file = dir.join(name);
        let mut w = std::io::BufWriter::new(std::fs::File::create(&file).map_err(|e| e.to_string())?);
        lcmdp::drn::write_drn(model, &mut w).map_err(|e| format!("{}: {e}", file.display()))
    };
    if exports.product {
        if let Err(e) =
            run::product_for_export(&outcome).map_err(|e| e.to_string()).and_then(|m| write_drn("product.drn", &m))
        {
            eprintln!("error: {}: cannot write product.drn: {e}", dir.display());
            return ExitCode::from(3);
        }
    }
    if exports.lp {
        let written = std::fs::File::create(dir.join("lp.mps")).map_err(|e| e.to_string()).and_then(|f| {
            let mut w = std::io::BufWriter::new(f);
            lp_solver::write_mps(&outcome.lp_problem(), &mut w).map(|_| ()).map_err(|e| e.to_string())
        });
        if let Err(e) = written {
            eprintln!("error: {}: cannot write lp.mps: {e}", dir.display());
            return ExitCode::from(3);
        }
    }
    if exports.model {
        if let Err(e) = write_drn("model.drn", &outcome.model) {
            eprintln!("error: {}: cannot write model.drn: {e}", dir.display());
            return ExitCode::from(3);
        }
    }
    let figures = match run::figures(&outcome, &dir) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(3);
        }
    };
    if !quiet {
        print!("{}", run::summary(&outcome));
        if !figures.is_empty() {
            let names: Vec<String> =
                figures.iter().filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned())).collect();
            println!("figures: {} in {}", names.join(", "), dir.display());
        }
        println!("report: {}", dir.join("report.json").display());
    }
    if outcome.lp.status == lp_solver::LpStatus::Optimal { ExitCode::SUCCESS } else { ExitCode::from(1) }
}
