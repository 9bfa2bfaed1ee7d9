//! `lcmdp run`: one experiment through the planner library, then the files (report, exports, figures) and the
//! summary on the terminal.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use lp_solver::LpStatus;
use planner::{Experiment, Plan};
use terrain::Cell;

use crate::progress::Progress;

/// Command-line changes to the experiment.
#[derive(Debug, Default, Clone)]
pub struct Overrides {
    /// `--size ROWS,COLS`: rescale a terrain experiment first.
    pub size: Option<(usize, usize)>,
    /// `--method`.
    pub method: Option<String>,
    /// `--no-figures`.
    pub no_figures: bool,
}

/// Which extra files `lcmdp run` writes.
#[derive(Debug, Clone, Copy)]
pub struct Exports {
    /// `--export-product`: DIR/product.drn.
    pub product: bool,
    /// `--export-model`: DIR/model.drn.
    pub model: bool,
    /// `--export-induced`: DIR/induced.drn (only when the solve is optimal).
    pub induced: bool,
    /// `--export-lp`: DIR/lp.mps.
    pub lp: bool,
    /// policy.json, policy.csv and plans.json (off with `--no-policy`).
    pub policy: bool,
}

/// Why a run failed: bad input (exit 2), a failure that is a bug (exit 3), or an output that cannot be
/// written (exit 4).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The experiment, model, spec or command line is malformed; the message names the file and line or field.
    #[error("{0}")]
    Input(String),
    /// The planner failed.
    #[error(transparent)]
    Planner(#[from] planner::Error),
    /// Writing an output failed.
    #[error("{file}: cannot write: {message}")]
    Write {
        /// The file.
        file: String,
        /// What failed.
        message: String,
    },
}

impl RunError {
    /// The exit code: 2 for bad input, 3 for an internal failure (a bug), 4 when an output cannot be written
    /// (disk full, permissions changed during the run).
    pub fn exit_code(&self) -> u8 {
        match self {
            RunError::Input(_) => 2,
            RunError::Planner(e) if e.is_input() => 2,
            RunError::Planner(_) => 3,
            RunError::Write { .. } => 4,
        }
    }
}

/// Loads the experiment at `path` and applies the command-line overrides.
///
/// # Errors
/// [`RunError::Input`] or a planner input error.
pub fn load(path: &Path, overrides: &Overrides) -> Result<Experiment, RunError> {
    let mut exp = Experiment::load(path)?;
    if let Some((rows, cols)) = overrides.size {
        planner::rescale(&mut exp, rows, cols, true).map_err(|e| RunError::Input(format!("--size: {e}")))?;
    }
    if let Some(m) = &overrides.method {
        exp.solver.method = planner::Method::parse(m).ok_or_else(|| {
            RunError::Input(format!("--method: '{m}' is not a method; expected lp, decomposition or auto"))
        })?;
    }
    if overrides.no_figures {
        exp.figures.enabled = false;
    }
    Ok(exp)
}

/// `lcmdp run`: plans, writes `DIR/report.json` (and the exports and figures), prints the summary unless
/// `quiet`. Exit 0 optimal, 1 not optimal (with a report), 2 bad input, 3 a failure.
pub fn cli(path: PathBuf, out: Option<PathBuf>, quiet: bool, exports: Exports, overrides: Overrides) -> ExitCode {
    match run(&path, out, quiet, exports, &overrides) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

fn run(
    path: &Path,
    out: Option<PathBuf>,
    quiet: bool,
    exports: Exports,
    overrides: &Overrides,
) -> Result<ExitCode, RunError> {
    let exp = load(path, overrides)?;
    let dir = out.unwrap_or_else(|| default_out_dir(path));
    // The output folder is made, found writable and locked before the work starts, not after a long solve.
    let output = crate::output::Output::begin(&dir)?;
    let progress = Progress::new(!quiet);
    let plan = planner::Pipeline::observed(&exp, &progress).run()?;
    drop(progress);
    let json =
        |name: &str, value: &dyn erased::Json| -> Result<(), RunError> { output.write_with(name, |w| value.write(w)) };
    json("report.json", &plan.report())?;
    if exports.policy && plan.is_optimal() {
        let policy = plan.policy_file()?;
        json("policy.json", &policy)?;
        output.write("policy.csv", policy.to_csv().as_bytes())?;
        if let Some(plans) = plan.plans_file() {
            json("plans.json", &plans)?;
        }
    }
    if exports.product {
        let product = plan.product_for_export()?;
        output.write_with("product.drn", |w| lcmdp::drn::write_drn(&product, w))?;
    }
    if exports.lp {
        output.write_with("lp.mps", |w| {
            lp_solver::write_mps(&plan.lp_problem(), w).map(|_| ()).map_err(std::io::Error::other)
        })?;
    }
    if exports.model {
        output.write_with("model.drn", |w| lcmdp::drn::write_drn(&plan.model.model, w))?;
    }
    if exports.induced && plan.is_optimal() {
        let chain = plan.induced_chain()?;
        output.write_with("induced.drn", |w| lcmdp::drn::write_drn_dtmc(&chain, w))?;
    }
    let figures = figures(&plan, output.stage())?;
    output.commit()?;
    if !quiet {
        let mut text = summary(&plan);
        if !figures.is_empty() {
            let names: Vec<String> =
                figures.iter().filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned())).collect();
            text.push_str(&format!("figures: {} in {}\n", names.join(", "), dir.display()));
        }
        if exports.policy && plan.is_optimal() {
            let plans = if plan.solution.plans.is_empty() { "" } else { ", plans.json" };
            text.push_str(&format!("policy: {} (and policy.csv{plans})\n", dir.join("policy.json").display()));
        }
        text.push_str(&format!("report: {}\n", dir.join("report.json").display()));
        crate::print_stdout(&text);
    }
    Ok(if plan.is_optimal() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// Serialising any of the output types through one closure.
mod erased {
    /// A value written as JSON.
    pub trait Json {
        /// Writes it (pretty for the report, compact for the large policy files).
        fn write(&self, w: &mut dyn std::io::Write) -> std::io::Result<()>;
    }

    impl Json for planner::Report {
        fn write(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
            serde_json::to_writer_pretty(w, self).map_err(std::io::Error::other)
        }
    }

    impl Json for planner::controller::PolicyFile {
        fn write(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
            serde_json::to_writer(w, self).map_err(std::io::Error::other)
        }
    }

    impl Json for planner::controller::PlansFile {
        fn write(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
            serde_json::to_writer(w, self).map_err(std::io::Error::other)
        }
    }
}

/// The default output folder of an experiment file: beside it, named after it without its extension (for a
/// file without one, its name with `_out` appended, so that the folder is never the file itself).
pub fn default_out_dir(path: &Path) -> PathBuf {
    let dir = path.with_extension("");
    if dir == path {
        let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_else(|| "lcmdp".into());
        name.push("_out");
        path.with_file_name(name)
    } else {
        dir
    }
}

/// Draws the figures of a terrain run into `dir`: terrain, risk map, regions, example trajectories. Returns
/// the files written.
///
/// # Errors
/// [`RunError::Write`] when a figure cannot be drawn or written.
pub fn figures(plan: &Plan, dir: &Path) -> Result<Vec<PathBuf>, RunError> {
    let Some(layout) = &plan.model.layout else { return Ok(Vec::new()) };
    if !plan.experiment.figures.enabled {
        return Ok(Vec::new());
    }
    let err = |e: figures::Error| RunError::Write { file: dir.display().to_string(), message: format!("figures: {e}") };
    let mut files = figures::plot_terrain(layout.elevation(), &dir.join("terrain")).map_err(err)?;
    files.extend(figures::plot_risk(layout, &dir.join("risk")).map_err(err)?);
    files.extend(figures::plot_regions(layout, &dir.join("regions")).map_err(err)?);
    if let Some(s) = &plan.simulation {
        let paths: Vec<Vec<Cell>> =
            s.paths.iter().take(plan.experiment.figures.trajectories).map(|p| layout.path_cells(p)).collect();
        files.extend(figures::plot_trajectories(layout, &paths, &dir.join("trajectories")).map_err(err)?);
    }
    files.extend(crate::policy_figures::policy_figures(plan, dir).map_err(err)?);
    Ok(files)
}

/// A short summary a person can read.
pub fn summary(plan: &Plan) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let model = &plan.model.model;
    let names = model.cost_names();
    let exp = &plan.experiment;
    let specs = &exp.specs;
    let lp = &plan.solution;
    let stats = plan.pruned.stats;
    let full = plan.product.full_size();
    let dfa_sizes: Vec<String> = plan.automata.iter().map(|d| d.num_states().to_string()).collect();
    let _ = writeln!(
        out,
        "model: {} states, {} choices; dfa: {} states; product: {} states built ({} in the full product)",
        model.num_states(),
        model.num_choices(),
        dfa_sizes.join(" x "),
        plan.product.model().num_states(),
        full.states
    );
    let _ = writeln!(
        out,
        "lp variables: {} unpruned -> {} after {} pruning",
        full.choices,
        stats.variables_after,
        exp.prune.name()
    );
    let part = |w: lp_solver::Work| format!("{} sweeps {:.3} s", w.sweeps, w.time.as_secs_f64());
    let (how, profile) = match lp.stats {
        lp_solver::MethodStats::Decomposition { iterations, columns, sweeps, profile: p } => (
            format!("decomposition, {iterations} iterations, {columns} columns"),
            Some(format!(
                "        {sweeps} sweeps: seeds {}, pricing {}, columns {}, mixture {}",
                part(p.seeds),
                part(p.pricing),
                part(p.columns),
                part(p.mixture)
            )),
        ),
        lp_solver::MethodStats::Lp { iterations, .. } => (format!("lp, {iterations} iterations"), None),
    };
    let _ = writeln!(
        out,
        "solver: {} (objective {:.6}; {how}, {:.3} s)",
        planner::report::status_name(lp.status),
        lp.objective,
        lp.solve_seconds
    );
    if let Some(profile) = profile {
        let _ = writeln!(out, "{profile}");
    }
    if let Some(d) = &lp.diagnosis {
        let _ = writeln!(out, "diagnosis: {}", d.message);
    }
    if lp.status != LpStatus::Optimal {
        return out;
    }
    let sim = plan.simulation.as_ref();
    let eval = plan.evaluation.as_ref();
    for (k, n) in names.iter().enumerate() {
        let _ = write!(out, "  {n:>10}: lp {:.4}", lp.costs[k]);
        if let Some(e) = eval {
            let _ = write!(out, ", exact {:.4}", e.costs[k]);
        }
        if let Some(s) = sim {
            let c = &s.costs[k];
            let _ = write!(out, ", simulated {:.4} [{:.4}, {:.4}]", c.mean, c.ci95[0], c.ci95[1]);
        }
        let _ = writeln!(out);
    }
    for (j, spec) in specs.iter().enumerate() {
        let _ = write!(out, "  {:>10}: lp {:.4}", spec.name, lp.reach_probabilities[j]);
        if let Some(e) = eval {
            let _ = write!(out, ", exact {:.4}", e.reach_probabilities[j]);
        }
        if let Some(s) = sim {
            let p = &s.satisfaction[j];
            let _ = write!(out, ", simulated {:.4} [{:.4}, {:.4}]", p.p, p.ci95[0], p.ci95[1]);
        }
        let _ = writeln!(out, " (required >= {})", spec.min_probability);
    }
    if let Some(e) = eval {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0);
        let agree = lp.costs.iter().zip(&e.costs).all(|(&a, &b)| close(a, b))
            && lp.reach_probabilities.iter().zip(&e.reach_probabilities).all(|(&a, &b)| close(a, b));
        if !agree {
            let _ = writeln!(
                out,
                "  warning: the exact evaluation of the policy differs from the LP's prediction{}",
                if exp.prune == planner::PruneMode::Paper {
                    " (the paper's pruning rule ignores mass sent to pruned states: use mode = \"exact\")"
                } else {
                    ""
                }
            );
        }
    }
    if let Some(c) = &plan.certificate {
        match (c.lower_bound, c.gap) {
            (Some(lb), Some(gap)) => {
                let _ = writeln!(
                    out,
                    "  certificate: lower bound {lb:.6}, gap {gap:.2e}, worst bound violation {:.2e} (tolerance {:.0e}){}",
                    c.worst_violation(),
                    c.tolerance,
                    if c.certified { "" } else { ": NOT CERTIFIED" }
                );
            }
            _ => {
                let _ = writeln!(
                    out,
                    "  certificate: no optimality bound when maximising; worst bound violation {:.2e} (tolerance {:.0e})",
                    c.worst_violation(),
                    c.tolerance
                );
            }
        }
    }
    if !lp.plans.is_empty() {
        let weights: Vec<String> = lp.plans.iter().map(|(w, _)| format!("{w:.4}")).collect();
        let _ = writeln!(out, "  mixture: {} deterministic plans, weights {}", lp.plans.len(), weights.join(", "));
    }
    for (b, d) in exp.bounds.iter().zip(&lp.bound_duals) {
        let _ = writeln!(out, "  dual of {} <= {}: {:.6}", b.cost, b.max, d);
    }
    for (spec, d) in specs.iter().zip(&lp.reach_duals) {
        let note = if spec.min_probability >= 1.0 {
            " (a bound of 1 is enforced on the product's graph, not in the LP)"
        } else {
            ""
        };
        let _ = writeln!(out, "  dual of {} >= {}: {:.6}{note}", spec.name, spec.min_probability, d);
    }
    if let Some(s) = sim {
        let parts: Vec<String> = names.iter().zip(&s.costs).map(|(n, c)| format!("mean {n} {:.1}", c.mean)).collect();
        let sat: Vec<String> = specs.iter().zip(&s.satisfied).map(|(sp, k)| format!("{} {k}", sp.name)).collect();
        let _ = writeln!(
            out,
            "{} trajectories: {}, spec satisfied {} times{}{}",
            s.trajectories,
            parts.join(", "),
            s.satisfied[0],
            if specs.len() > 1 { format!(" (by spec: {})", sat.join(", ")) } else { String::new() },
            if s.truncated > 0 { format!(" ({} truncated at the step cap)", s.truncated) } else { String::new() }
        );
    }
    out
}

/// `lcmdp replay EXP.toml POLICY.json`: loads the policy, checks it against the experiment's model, evaluates
/// it exactly and runs `trajectories` trajectories of the controller; prints the numbers and, with `out`,
/// writes them as JSON. Exit 0, 2 for bad input (a policy of another model, a truncated or foreign file), 3 for
/// a failure.
pub fn replay_cli(
    experiment: PathBuf,
    policy: PathBuf,
    trajectories: Option<usize>,
    out: Option<PathBuf>,
    quiet: bool,
) -> ExitCode {
    let run = || -> Result<(), RunError> {
        let exp = load(&experiment, &Overrides::default())?;
        let n = trajectories.unwrap_or(exp.simulation.trajectories);
        if n > planner::experiment::MAX_TRAJECTORIES {
            return Err(RunError::Input(format!(
                "--trajectories: {n} is more than the limit of {}",
                planner::experiment::MAX_TRAJECTORIES
            )));
        }
        let r = planner::controller::replay(&exp, &policy, n)?;
        if let Some(file) = &out {
            let text = serde_json::to_string_pretty(&r)
                .map_err(|e| RunError::Write { file: file.display().to_string(), message: e.to_string() })?;
            crate::output::write_atomic(file, text.as_bytes())?;
        }
        if !quiet {
            use std::fmt::Write;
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
            if let Some(s) = &r.simulation {
                let _ = writeln!(
                    text,
                    "{} trajectories (seed {}): {} truncated, {} off the policy",
                    s.trajectories, s.seed, s.truncated, s.off_policy
                );
            }
            crate::print_stdout(&text);
        }
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
