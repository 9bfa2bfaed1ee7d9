//! `lcmdp run`: one experiment through the planner library, then the files (report, policy, exports, figures)
//! and the summary on the terminal.

use std::path::PathBuf;

use lp_solver::LpStatus;
use planner::Plan;

use super::{Method, Overrides, default_out_dir, load};
use crate::error::{Error, Outcome};
use crate::output::{Output, print_stdout};
use crate::progress::Progress;

/// The flags of `lcmdp run`.
#[derive(Debug, clap::Args)]
pub(crate) struct RunArgs {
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
    /// Override `solver.method`.
    #[arg(long, value_enum)]
    method: Option<Method>,
    /// Do not draw the figures.
    #[arg(long)]
    no_figures: bool,
    /// Do not write policy.json, policy.csv and plans.json (at 1000 x 1000 cells they take hundreds of MB).
    #[arg(long)]
    no_policy: bool,
}

/// `--size ROWS,COLS`.
pub(crate) fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("'{s}': expected ROWS,COLS, two positive integers such as 100,100");
    let (r, c) = s.split_once(',').ok_or_else(bad)?;
    let r: usize = r.trim().parse().map_err(|_| bad())?;
    let c: usize = c.trim().parse().map_err(|_| bad())?;
    if r == 0 || c == 0 {
        return Err(bad());
    }
    Ok((r, c))
}

/// `lcmdp run`: plans, writes `DIR/report.json` (and the policy, the exports and the figures), prints the
/// summary unless `--quiet`. [`Outcome::NotOptimal`] when the solve is not optimal (the report is written),
/// [`Outcome::Uncertified`] when the answer's certificate fails (the report and the policy are written and say so).
///
/// # Errors
/// Bad input, a planner failure, or an output that cannot be written.
pub(crate) fn run(args: RunArgs) -> Result<Outcome, Error> {
    let overrides = Overrides { size: args.size, method: args.method, no_figures: args.no_figures };
    let exp = load(&args.experiment, overrides)?;
    let dir = args.out.clone().unwrap_or_else(|| default_out_dir(&args.experiment));
    // The output folder is made, found writable and locked before the work starts, not after a long solve.
    let output = Output::begin(&dir)?;
    for f in super::input_files(&args.experiment, &exp) {
        output.protect(&f);
    }
    let progress = Progress::new(!args.quiet);
    let plan = planner::Pipeline::observed(&progress).run(&exp)?;
    drop(progress);
    let json =
        |name: &str, value: &dyn erased::Json| -> Result<(), Error> { output.write_with(name, |w| value.write(w)) };
    let policy_files = !args.no_policy && plan.is_optimal();
    json("report.json", &plan.report())?;
    if policy_files {
        let policy = plan.policy_file()?;
        json("policy.json", &policy)?;
        output.write("policy.csv", policy.to_csv().as_bytes())?;
        if let Some(plans) = plan.plans_file() {
            json("plans.json", &plans)?;
        }
    }
    if args.export_product {
        let product = plan.product_for_export()?;
        output.write_with("product.drn", |w| lcmdp::drn::write_drn(&product, w))?;
    }
    if args.export_lp {
        output.write_with("lp.mps", |w| {
            lp_solver::write_mps(&plan.lp_problem(), w).map(|_| ()).map_err(std::io::Error::other)
        })?;
    }
    if args.export_model {
        output.write_with("model.drn", |w| lcmdp::drn::write_drn(&plan.model.model, w))?;
    }
    if args.export_induced && plan.is_optimal() {
        let chain = plan.induced_chain()?;
        output.write_with("induced.drn", |w| lcmdp::drn::write_drn_dtmc(&chain, w))?;
    }
    let figures = crate::draw::run_figures(&plan, output.stage())?;
    output.commit()?;
    if !args.quiet {
        let mut text = summary(&plan);
        if !figures.is_empty() {
            let names: Vec<String> =
                figures.iter().filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned())).collect();
            text.push_str(&format!("figures: {} in {}\n", names.join(", "), dir.display()));
        }
        if policy_files {
            let plans = if plan.solution.plans.is_empty() { "" } else { ", plans.json" };
            text.push_str(&format!("policy: {} (and policy.csv{plans})\n", dir.join("policy.json").display()));
        }
        text.push_str(&format!("report: {}\n", dir.join("report.json").display()));
        print_stdout(&text);
    }
    Ok(Outcome::of(plan.outcome()))
}

/// Serialising any of the output types through one closure.
mod erased {
    /// A value written as JSON.
    pub(super) trait Json {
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

/// A short summary a person can read.
fn summary(plan: &Plan) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let model = &plan.model.model;
    let names = model.cost_names();
    let task = &plan.task;
    let specs = task.specs();
    let lp = &plan.solution;
    let stats = plan.pruned.stats;
    let full = plan.product.full_size();
    let dfa_sizes: Vec<String> = task.automata().map(|d| d.num_states().to_string()).collect();
    let counters: String = task
        .counters()
        .iter()
        .map(|c| {
            let unit = if c.resolution == 1.0 { String::new() } else { format!(" in units of {}", c.resolution) };
            format!(", {} <= {}{unit} ({} values)", c.cost_name, c.budget, c.budget_units + 2)
        })
        .collect();
    let counters = if counters.is_empty() { counters } else { format!("; budget counters: {}", &counters[2..]) };
    let _ = writeln!(
        out,
        "model: {} states, {} choices; dfa: {} states{counters}; product: {} states built ({} in the full product)",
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
        task.prune_mode().name()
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
    // An infeasible or unsolved answer has no objective to print.
    let objective = if lp.objective.is_finite() { format!("objective {:.6}; ", lp.objective) } else { String::new() };
    let _ = writeln!(out, "solver: {} ({objective}{how}, {:.3} s)", lp.status.as_str(), lp.solve_seconds);
    if let Some(profile) = profile {
        let _ = writeln!(out, "{profile}");
    }
    if plan.attempts.len() > 1 {
        let tried: Vec<String> = plan
            .attempts
            .iter()
            .map(|a| {
                let gap = a.gap.map(|g| format!(", gap {g:.1e}")).unwrap_or_default();
                let kept = if a.kept { ", kept" } else { "" };
                format!("{} at tolerance {:.0e}: {}{gap}{kept}", a.method, a.tolerance, a.outcome.as_str())
            })
            .collect();
        let _ = writeln!(out, "attempts: {}", tried.join("; "));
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
        let _ = write!(out, "  {:>10}: lp {:.4}", spec.name(), lp.reach_probabilities[j]);
        if let Some(e) = eval {
            let _ = write!(out, ", exact {:.4}", e.reach_probabilities[j]);
        }
        if let Some(s) = sim {
            let p = &s.satisfaction[j];
            let _ = write!(out, ", simulated {:.4} [{:.4}, {:.4}]", p.p, p.ci95[0], p.ci95[1]);
        }
        let within = spec.within().map(|i| &task.counters()[i]);
        let within = within.map(|c| format!(" with {} <= {}", c.cost_name, c.budget)).unwrap_or_default();
        let _ = writeln!(out, "{within} (required >= {})", spec.min_probability());
    }
    for (i, c) in task.chance().iter().enumerate() {
        let t = task.chance_target(i);
        let _ = write!(out, "  {:>10}: lp {:.4}", c.name, lp.reach_probabilities[specs.len() + i]);
        if let Some(e) = eval {
            let _ = write!(out, ", exact {:.4}", e.reach_probabilities[t]);
        }
        if let Some(s) = sim {
            let p = &s.satisfaction[t];
            let _ = write!(out, ", simulated {:.4} [{:.4}, {:.4}]", p.p, p.ci95[0], p.ci95[1]);
        }
        let counter = &task.counters()[c.counter];
        let rounded = if counter.rounded_choices > 0 {
            format!(", {} step costs rounded up to multiples of {}", counter.rounded_choices, counter.resolution)
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            " (P({} <= {}) required >= {}{rounded})",
            counter.cost_name, counter.budget, c.min_probability
        );
    }
    if let Some(e) = eval {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0);
        let k = specs.len();
        let chance_agree = (0..task.chance().len())
            .all(|i| close(lp.reach_probabilities[k + i], e.reach_probabilities[task.chance_target(i)]));
        let agree = lp.costs.iter().zip(&e.costs).all(|(&a, &b)| close(a, b))
            && lp.reach_probabilities[..k].iter().zip(&e.reach_probabilities).all(|(&a, &b)| close(a, b))
            && chance_agree;
        if !agree {
            let _ = writeln!(
                out,
                "  warning: the exact evaluation of the policy differs from the LP's prediction{}",
                if task.prune_mode() == planner::PruneMode::Paper {
                    " (the paper's pruning rule ignores mass sent to pruned states: use mode = \"exact\")"
                } else {
                    ""
                }
            );
        }
    }
    if let Some(c) = &plan.certificate {
        let verdict = if c.certified { "" } else { ": NOT CERTIFIED (exit 5)" };
        match (c.lower_bound, c.upper_bound, c.gap) {
            (Some(b), _, Some(gap)) | (_, Some(b), Some(gap)) => {
                let which = if c.lower_bound.is_some() { "lower" } else { "upper" };
                let _ = writeln!(
                    out,
                    "  certificate: {which} bound {b:.6}, gap {gap:.2e}, worst bound violation {:.2e} (tolerance {:.0e}){verdict}",
                    c.worst_violation(),
                    c.tolerance
                );
            }
            _ => {
                let _ = writeln!(
                    out,
                    "  certificate: no bound on the optimum was found; worst bound violation {:.2e} (tolerance {:.0e}){verdict}",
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
    for (b, d) in task.bounds().iter().zip(&lp.bound_duals) {
        let _ = writeln!(out, "  dual of {} <= {}: {:.6}", b.name, b.bound.max, d);
    }
    for (spec, d) in specs.iter().zip(&lp.reach_duals) {
        let note =
            if spec.is_sure() { " (a bound of 1 is enforced on the product's graph, not in the LP)" } else { "" };
        let _ = writeln!(out, "  dual of {} >= {}: {:.6}{note}", spec.name(), spec.min_probability(), d);
    }
    for (c, d) in task.chance().iter().zip(&lp.reach_duals[specs.len()..]) {
        let _ = writeln!(out, "  dual of {} >= {}: {:.6}", c.name, c.min_probability, d);
    }
    for (name, t) in &plan.tails {
        let exact = t.exceeds.map(|p| format!("exactly {p:.4}")).unwrap_or_else(|| "exactly: not computed".into());
        let sim_p = t
            .simulated_exceeds
            .as_ref()
            .map(|f| format!(", simulated {:.4} [{:.4}, {:.4}]", f.fraction, f.ci95[0], f.ci95[1]))
            .unwrap_or_default();
        let q: Vec<String> = t
            .quantiles
            .iter()
            .map(|(l, v)| match v {
                Some(v) => format!("q{l} {v}"),
                None => match t.simulated_quantiles.get(l) {
                    Some(v) => format!("q{l} {v} (simulated)"),
                    None => format!("q{l} > {}", 2.0 * t.bound),
                },
            })
            .collect();
        let _ = writeln!(out, "  tail of {name}: P({} > {}) {exact}{sim_p}; {}", t.cost, t.bound, q.join(", "));
    }
    if let Some(r) = &plan.rounding {
        let rounded: usize = plan.task.counters().iter().map(|c| c.rounded_choices).sum();
        let text = match (r.bound, r.gap) {
            (Some(b), Some(g)) => {
                format!("the optimum with them rounded down is bounded by {b:.6}: the rounding costs at most {g:.3e}")
            }
            _ => format!("the relaxation with them rounded down gave no bound ({})", r.status.as_str()),
        };
        let _ = writeln!(out, "  rounding: costs rounded up to the resolution on {rounded} choices; {text}");
    }
    if let Some(s) = sim {
        let parts: Vec<String> = names.iter().zip(&s.costs).map(|(n, c)| format!("mean {n} {:.1}", c.mean)).collect();
        let sat: Vec<String> = specs.iter().zip(&s.satisfied).map(|(sp, k)| format!("{} {k}", sp.name())).collect();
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
