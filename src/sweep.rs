//! `lcmdp sweep`: the pruning table of the paper (issue 3). One terrain experiment is rescaled to several grid
//! sizes; at each size the LP is built over the full product (no pruning, the paper's "NP" column) and over the
//! exactly pruned reachable product ("WP"), and both are solved. The result is a table (Markdown and CSV) and
//! log-log plots of LP solve time against LP variables.
//!
//! The sweep file (see `configs/pruning.toml`) names a base experiment and the sizes:
//!
//! ```toml
//! [sweep]
//! base = "paper.toml"
//! sizes = [[12, 12], [50, 51], [300, 300]]
//! unpruned_max_variables = 200000
//! pruned_max_variables = 2000000
//! solve_time_limit = 600.0
//! scale_bounds = true
//! ```
//!
//! Each size is its own run of the pipeline (model -> DFA -> product -> prune -> LP) with the base
//! experiment's spec, objective and bounds; the start and goal cells are rescaled with [`rescale_cell`] (corner
//! cells stay corners: the start stays top right, the goal bottom left) and the rectangles with
//! [`terrain::Rect::rescale`] (edges scale with the grid; no rectangle becomes empty). No policy evaluation or
//! simulation is done: the table measures the LP.
//!
//! The pipeline is run here rather than through [`crate::run::run`] because a sweep needs two things that
//! `run` does not offer: a per-solve time limit, and the variable counts of an LP that is too large to solve
//! (run stops at nothing short of the simulation).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use automaton::Dfa;
use lcmdp::{CostId, Lcmdp};
use lp_solver::{CostBound, LpProblem, LpSettings, LpStatus, ReachBound, Sense};
use product::{Product, ProductMode, SpecAutomaton};
use prune::PruneMode;
use serde::Deserialize;
use terrain::{Cell, Rect};

use crate::config::{self, CellConfig, Experiment, GoalConfig, RectConfig, SizeConfig};
use crate::run;

/// What can go wrong in a sweep.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The sweep file or its base experiment is malformed; the message names the file and the key.
    #[error("{0}")]
    Config(String),
    /// The pipeline failed at one size (bad input that only shows at that size, or an LP error).
    #[error("{rows} x {cols} grid: {msg}")]
    Size {
        /// Rows of the grid.
        rows: usize,
        /// Columns of the grid.
        cols: usize,
        /// What failed.
        msg: String,
    },
    /// Writing an output file failed.
    #[error("{file}: cannot write: {source}")]
    Io {
        /// The file.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Drawing a plot failed.
    #[error(transparent)]
    Plot(#[from] terrain::Error),
}

/// The sweep file: one `[sweep]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The sweep.
    pub sweep: SweepConfig,
}

/// `[sweep]`: what to rescale, to which sizes, and where to stop solving.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// The base experiment (a terrain experiment), relative to the sweep file.
    pub base: PathBuf,
    /// Grid sizes `[rows, cols]`, in the order they are run.
    pub sizes: Vec<[usize; 2]>,
    /// Do not solve the no-pruning LP above this many variables (default 200,000).
    #[serde(default = "default_unpruned_max")]
    pub unpruned_max_variables: u64,
    /// Do not solve any LP above this many variables (default 2,000,000); sizes are still counted.
    #[serde(default = "default_pruned_max")]
    pub pruned_max_variables: u64,
    /// Wall-clock limit of one LP solve in seconds (default 600).
    #[serde(default = "default_time_limit")]
    pub solve_time_limit: f64,
    /// Multiply every `[[bound]]` of the base by (start-goal Manhattan distance at this size) / (the same at
    /// the base size), so that a length bound stays as loose relative to the shortest route (default false).
    #[serde(default)]
    pub scale_bounds: bool,
}

fn default_unpruned_max() -> u64 {
    200_000
}
fn default_pruned_max() -> u64 {
    2_000_000
}
fn default_time_limit() -> f64 {
    600.0
}

/// Reads and checks a sweep file. Errors name the file and the line or key.
///
/// # Errors
/// [`Error::Config`] if the file cannot be read or parsed, or a value is out of range.
pub fn load(path: &Path) -> Result<SweepConfig, Error> {
    let file = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| Error::Config(format!("{file}: cannot read: {e}")))?;
    let parsed: SweepFile = toml::from_str(&text).map_err(|e| {
        let msg = e.message().trim().replace('\n', " ");
        Error::Config(match e.span() {
            Some(span) => {
                let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                format!("{file}:{line}: {msg}")
            }
            None => format!("{file}: {msg}"),
        })
    })?;
    let c = parsed.sweep;
    let field = |k: &str, m: String| Err(Error::Config(format!("{file}: sweep.{k}: {m}")));
    if c.sizes.is_empty() {
        return field("sizes", "expected at least one [rows, cols] pair".into());
    }
    if let Some((i, s)) = c.sizes.iter().enumerate().find(|(_, s)| s[0] < 2 || s[1] < 2) {
        return field(&format!("sizes[{i}]"), format!("[{}, {}] is too small, expected at least 2 x 2", s[0], s[1]));
    }
    if c.solve_time_limit.is_nan() || c.solve_time_limit <= 0.0 {
        return field("solve_time_limit", format!("{} is not a number of seconds > 0", c.solve_time_limit));
    }
    Ok(c)
}

/// The cell of a `to` = (rows, cols) grid that corresponds to cell `c` of a `from` grid: indices scale
/// linearly from `0..=n-1` to `0..=m-1` (rounded), so that edge and corner cells stay on the same edge or
/// corner. ([`Cell::rescale`] maps cell centres instead, which moves a corner cell inwards when the grid grows:
/// the start would leave the top-right corner.)
pub fn rescale_cell(c: Cell, from: (usize, usize), to: (usize, usize)) -> Cell {
    let axis = |i: usize, a: usize, b: usize| {
        if a <= 1 || b <= 1 {
            return 0;
        }
        ((i.min(a - 1) as f64 * (b - 1) as f64 / (a - 1) as f64).round() as usize).min(b - 1)
    };
    Cell::new(axis(c.row, from.0, to.0), axis(c.col, from.1, to.1))
}

/// Rescales a terrain experiment to a `rows x cols` grid: sets `terrain.size`, moves the start and goal cells
/// with [`rescale_cell`] and the goal and region rectangles with [`Rect::rescale`]; with `scale_bounds`,
/// multiplies every cost bound by the ratio of the start-goal Manhattan distances (new / old). Returns that
/// ratio.
///
/// # Errors
/// [`Error::Config`] if `exp` is not a terrain experiment, has neither `size` nor `window` (so its grid size
/// is unknown), or uses a `label_raster` (a raster has a fixed size). `what` names the experiment.
pub fn rescale(exp: &mut Experiment, rows: usize, cols: usize, scale_bounds: bool, what: &str) -> Result<f64, Error> {
    let bad = |m: &str| Err(Error::Config(format!("{what}: {m}")));
    let Some(t) = exp.terrain.as_mut() else {
        return bad("terrain: a sweep rescales a `[terrain]` experiment, this one has a `[model]` table");
    };
    let from = match (t.size, t.window) {
        (Some(s), _) => (s.rows, s.cols),
        (None, Some(w)) => (w.rows, w.cols),
        (None, None) => return bad("terrain.size: expected the base grid size (`size = { rows, cols }`)"),
    };
    if from.0 == 0 || from.1 == 0 {
        return bad(&format!("terrain.size: {} x {} is empty", from.0, from.1));
    }
    if t.label_raster.is_some() {
        return bad("terrain.label_raster: a label raster has a fixed size and cannot be rescaled; use rectangles");
    }
    let to = (rows, cols);
    let cell = |c: CellConfig| {
        let r = rescale_cell(Cell::new(c.row, c.col), from, to);
        CellConfig { row: r.row, col: r.col }
    };
    let rect = |r: &[usize; 2], c: &[usize; 2]| Rect::new(r[0]..r[1], c[0]..c[1]).rescale(from, to);
    let centre = |g: &GoalConfig| match g {
        GoalConfig::Cell(c) => (c.row as f64, c.col as f64),
        GoalConfig::Rect(r) => ((r.rows[0] + r.rows[1]) as f64 / 2.0 - 0.5, (r.cols[0] + r.cols[1]) as f64 / 2.0 - 0.5),
    };
    let manhattan = |s: CellConfig, g: (f64, f64)| (s.row as f64 - g.0).abs() + (s.col as f64 - g.1).abs();
    let old_distance = manhattan(t.start, centre(&t.goal));
    t.size = Some(SizeConfig { rows, cols });
    t.start = cell(t.start);
    t.goal = match &t.goal {
        GoalConfig::Cell(c) => GoalConfig::Cell(cell(*c)),
        GoalConfig::Rect(r) => {
            let n = rect(&r.rows, &r.cols);
            GoalConfig::Rect(RectConfig { rows: [n.rows.start, n.rows.end], cols: [n.cols.start, n.cols.end] })
        }
    };
    for reg in &mut t.region {
        let n = rect(&reg.rows, &reg.cols);
        reg.rows = [n.rows.start, n.rows.end];
        reg.cols = [n.cols.start, n.cols.end];
    }
    let new_distance = manhattan(t.start, centre(&t.goal));
    let ratio = if old_distance > 0.0 { new_distance / old_distance } else { 1.0 };
    if scale_bounds {
        for b in &mut exp.bound {
            b.max *= ratio;
        }
    }
    Ok(ratio)
}

/// One LP of the table: solved (with any status) or not attempted.
#[derive(Debug, Clone, PartialEq)]
pub enum Solve {
    /// Not attempted: the LP has more variables than `limit`.
    Skipped {
        /// The limit that was exceeded.
        limit: u64,
    },
    /// Handed to the solver.
    Done(Solved),
}

/// A finished LP solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    /// How the solve ended (`MaxTime` when the time limit stopped it).
    pub status: LpStatus,
    /// The objective (NaN when infeasible).
    pub objective: f64,
    /// Assembling and solving the LP, seconds of wall time.
    pub lp_seconds: f64,
    /// The solver alone (`LpSolution::solve_seconds`).
    pub solve_seconds: f64,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Variables of the LP as assembled.
    pub variables: usize,
}

impl Solve {
    /// The finished solve, if there was one.
    pub fn done(&self) -> Option<&Solved> {
        match self {
            Solve::Done(s) => Some(s),
            Solve::Skipped { .. } => None,
        }
    }
}

/// One row of the table: one grid size.
#[derive(Debug, Clone, PartialEq)]
pub struct SizeResult {
    /// Rows of the grid.
    pub rows: usize,
    /// Columns of the grid.
    pub cols: usize,
    /// States of the model (usable cells).
    pub states: usize,
    /// Choices of the model.
    pub choices: usize,
    /// States of the spec's DFA.
    pub dfa_states: usize,
    /// LP variables with no pruning: choices of the full product `|S| x |Q|`.
    pub np_variables: u64,
    /// LP variables of the reachable product (before the exact pruning).
    pub reachable_variables: usize,
    /// LP variables with (exact) pruning.
    pub wp_variables: usize,
    /// LP variables under the paper's pruning rule (counted, not solved: the rule can change the optimum).
    pub paper_variables: usize,
    /// Building the reachable product plus pruning it, seconds.
    pub product_prune_seconds: f64,
    /// Building the full product, seconds (when the NP LP was solved).
    pub full_product_seconds: Option<f64>,
    /// The no-pruning LP.
    pub np: Solve,
    /// The pruned LP.
    pub wp: Solve,
}

/// Relative difference of two objectives above which a row is flagged.
pub const OBJECTIVE_TOLERANCE: f64 = 1e-6;

impl SizeResult {
    /// Whether the NP and WP answers agree: both optimal with objectives within [`OBJECTIVE_TOLERANCE`]
    /// (relative to `max(1, |a|, |b|)`), or both infeasible. `None` when one of them was not solved to an answer.
    pub fn objectives_agree(&self) -> Option<bool> {
        let (a, b) = (self.np.done()?, self.wp.done()?);
        let answer = |s: &Solved| s.status.is_optimal() || s.status.is_infeasible() || s.status.is_unbounded();
        if !answer(a) || !answer(b) {
            return None;
        }
        if a.status.is_optimal() && b.status.is_optimal() {
            let scale = 1f64.max(a.objective.abs()).max(b.objective.abs());
            return Some((a.objective - b.objective).abs() <= OBJECTIVE_TOLERANCE * scale);
        }
        Some(a.status.is_infeasible() == b.status.is_infeasible() && a.status.is_unbounded() == b.status.is_unbounded())
    }
}

/// What the pipeline needs at one size, shared by the NP and WP solves.
struct Instance {
    model: Lcmdp,
    dfa: Dfa,
    objective: CostId,
    sense: Sense,
    bounds: Vec<CostBound>,
    spec_name: String,
    min_probability: f64,
    tolerance: f64,
    max_iter: u32,
}

impl Instance {
    fn new(base: &Path, exp: &Experiment) -> Result<Instance, String> {
        let (model, _world, model_file) = run::load_model(base, exp).map_err(|e| e.to_string())?;
        let cost = |field: &str, name: &str| {
            model.cost_id(name).ok_or_else(|| format!("{}: {field}: no cost named '{name}'", base.display()))
        };
        let (objective, sense) = match (&exp.objective.minimize, &exp.objective.maximize) {
            (Some(n), _) => (cost("objective.minimize", n)?, Sense::Minimize),
            (_, Some(n)) => (cost("objective.maximize", n)?, Sense::Maximize),
            (None, None) => return Err(format!("{}: objective: expected `minimize` or `maximize`", base.display())),
        };
        let bounds = exp
            .bound
            .iter()
            .enumerate()
            .map(|(i, b)| Ok(CostBound { cost: cost(&format!("bound[{i}].cost"), &b.cost)?, max: b.max }))
            .collect::<Result<Vec<_>, String>>()?;
        if exp.spec.0.len() != 1 {
            return Err(format!(
                "{}: spec: a sweep measures one spec, the base has {}",
                base.display(),
                exp.spec.0.len()
            ));
        }
        let letters = model.labels().region_letters().map_err(|e| format!("{model_file}: {e}"))?;
        let dfa = match exp.spec.text() {
            (r, "regex") => Dfa::from_regex(r, &letters),
            (l, "language") => Dfa::from_language(l, &letters),
            (_, syntax) => {
                return Err(format!(
                    "{}: spec: a sweep takes a `regex` or `language` spec, not `{syntax}`",
                    base.display()
                ));
            }
        }
        .map_err(|e| format!("{}: spec: {e}", base.display()))?;
        Ok(Instance {
            model,
            dfa,
            objective,
            sense,
            bounds,
            spec_name: exp.spec.name.clone(),
            min_probability: exp.spec.min_probability,
            tolerance: exp.solver.tolerance,
            max_iter: exp.solver.max_iter,
        })
    }

    fn product(&self, mode: ProductMode) -> Result<Product, String> {
        let spec = SpecAutomaton::new(&self.dfa, &self.model).map_err(|e| e.to_string())?;
        Product::build(&self.model, &[spec], mode).map_err(|e| e.to_string())
    }

    /// Assembles and solves the LP over `product`, keeping the choices of `keep` (all if `None`).
    fn solve(&self, product: &Product, keep: Option<&[bool]>, time_limit: f64) -> Result<Solved, String> {
        let t = Instant::now();
        let problem = LpProblem {
            model: product.model(),
            keep_choice: keep,
            objective: self.objective,
            sense: self.sense,
            bounds: self.bounds.clone(),
            reach: vec![ReachBound {
                name: self.spec_name.clone(),
                target: product.accepting(0),
                min_probability: self.min_probability,
            }],
        };
        let settings = LpSettings { tol: self.tolerance, max_iter: self.max_iter, time_limit, ..LpSettings::default() };
        let lp = lp_solver::solve(&problem, &settings).map_err(|e| e.to_string())?;
        Ok(Solved {
            status: lp.status,
            objective: lp.objective,
            lp_seconds: t.elapsed().as_secs_f64(),
            solve_seconds: lp.solve_seconds,
            iterations: lp.iterations,
            variables: lp.num_variables,
        })
    }
}

/// Runs the sweep described by `cfg`, whose file is `path` (the base is resolved against its folder). Calls
/// `progress` with a line per finished step (pass `|_| {}` for silence).
///
/// # Errors
/// [`Error::Config`] if the base experiment cannot be loaded or rescaled, [`Error::Size`] if the pipeline
/// fails at some size.
pub fn run_sweep(path: &Path, cfg: &SweepConfig, mut progress: impl FnMut(&str)) -> Result<Vec<SizeResult>, Error> {
    let base = path.parent().unwrap_or(Path::new(".")).join(&cfg.base);
    let mut out = Vec::with_capacity(cfg.sizes.len());
    for &[rows, cols] in &cfg.sizes {
        let at = |msg: String| Error::Size { rows, cols, msg };
        let mut exp = config::load(&base).map_err(Error::Config)?;
        rescale(&mut exp, rows, cols, cfg.scale_bounds, &base.display().to_string())?;
        let inst = Instance::new(&base, &exp).map_err(at)?;

        let t = Instant::now();
        let product = inst.product(ProductMode::Reachable).map_err(at)?;
        let pruned = prune::prune(product.model(), Some(&[product.accepting(0)]), PruneMode::Exact);
        let product_prune_seconds = t.elapsed().as_secs_f64();
        let paper_variables =
            prune::prune(product.model(), Some(&[product.accepting(0)]), PruneMode::Paper).stats.variables_after;
        let full = product.full_size();
        let wp_variables = pruned.stats.variables_after;
        progress(&format!(
            "{rows} x {cols}: {} states, {} NP variables, {} WP variables ({product_prune_seconds:.2} s product + prune)",
            inst.model.num_states(),
            full.choices,
            wp_variables
        ));
        let wp = if wp_variables as u64 > cfg.pruned_max_variables {
            Solve::Skipped { limit: cfg.pruned_max_variables }
        } else {
            let s = inst.solve(&product, Some(&pruned.keep_choice), cfg.solve_time_limit).map_err(at)?;
            progress(&format!(
                "{rows} x {cols}: WP LP {} in {:.2} s, objective {:.6}",
                s.status, s.lp_seconds, s.objective
            ));
            Solve::Done(s)
        };
        let reachable_variables = pruned.stats.variables_before;
        drop((product, pruned));

        let np_limit = cfg.unpruned_max_variables.min(cfg.pruned_max_variables);
        let (np, full_product_seconds) = if full.choices > np_limit {
            (Solve::Skipped { limit: np_limit }, None)
        } else {
            let t = Instant::now();
            let product = inst.product(ProductMode::Full).map_err(at)?;
            let seconds = t.elapsed().as_secs_f64();
            let s = inst.solve(&product, None, cfg.solve_time_limit).map_err(at)?;
            progress(&format!(
                "{rows} x {cols}: NP LP {} in {:.2} s, objective {:.6}",
                s.status, s.lp_seconds, s.objective
            ));
            (Solve::Done(s), Some(seconds))
        };
        out.push(SizeResult {
            rows,
            cols,
            states: inst.model.num_states(),
            choices: inst.model.num_choices(),
            dfa_states: inst.dfa.num_states(),
            np_variables: full.choices,
            reachable_variables,
            wp_variables,
            paper_variables,
            product_prune_seconds,
            full_product_seconds,
            np,
            wp,
        });
    }
    Ok(out)
}

/// The CSV name of a status: one per [`LpStatus`] arm (`max_time` when the time limit stopped the solve).
pub fn status_key(s: LpStatus) -> &'static str {
    match s {
        LpStatus::Optimal => "optimal",
        LpStatus::AlmostOptimal => "almost_optimal",
        LpStatus::Infeasible => "infeasible",
        LpStatus::AlmostInfeasible => "almost_infeasible",
        LpStatus::Unbounded => "unbounded",
        LpStatus::AlmostUnbounded => "almost_unbounded",
        LpStatus::MaxIterations => "max_iterations",
        LpStatus::MaxTime => "max_time",
        LpStatus::NumericalError => "numerical_error",
        LpStatus::InsufficientProgress => "insufficient_progress",
        LpStatus::Interrupted => "interrupted",
    }
}

/// The CSV header of [`csv`].
pub const CSV_HEADER: &str = "rows,cols,model_states,model_choices,dfa_states,variables_np,variables_reachable,\
variables_wp,variables_paper_rule,status_np,status_wp,lp_seconds_np,lp_seconds_wp,solve_seconds_np,solve_seconds_wp,iterations_np,\
iterations_wp,objective_np,objective_wp,objectives_agree,product_prune_seconds_wp,full_product_seconds_np";

/// The table as CSV: [`CSV_HEADER`], then one line per size. A skipped LP has status `skipped` and empty
/// numbers; `objectives_agree` is `true`, `false` or empty (not both solved).
pub fn csv(rows: &[SizeResult]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    let status = |s: &Solve| match s {
        Solve::Skipped { .. } => "skipped".to_string(),
        Solve::Done(d) => status_key(d.status).to_string(),
    };
    let num = |s: &Solve, f: fn(&Solved) -> String| s.done().map(f).unwrap_or_default();
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.6},{}",
            r.rows,
            r.cols,
            r.states,
            r.choices,
            r.dfa_states,
            r.np_variables,
            r.reachable_variables,
            r.wp_variables,
            r.paper_variables,
            status(&r.np),
            status(&r.wp),
            num(&r.np, |d| format!("{:.6}", d.lp_seconds)),
            num(&r.wp, |d| format!("{:.6}", d.lp_seconds)),
            num(&r.np, |d| format!("{:.6}", d.solve_seconds)),
            num(&r.wp, |d| format!("{:.6}", d.solve_seconds)),
            num(&r.np, |d| d.iterations.to_string()),
            num(&r.wp, |d| d.iterations.to_string()),
            num(&r.np, |d| format!("{:.9}", d.objective)),
            num(&r.wp, |d| format!("{:.9}", d.objective)),
            r.objectives_agree().map(|a| a.to_string()).unwrap_or_default(),
            r.product_prune_seconds,
            r.full_product_seconds.map(|s| format!("{s:.6}")).unwrap_or_default(),
        );
    }
    out
}

/// Thousands separators: `1234567` -> `1,234,567`.
fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, ch) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

/// The cell of a solve time: seconds, or why there is none.
fn time_cell(s: &Solve, limit: f64) -> String {
    match s {
        Solve::Skipped { limit } => format!("not run (> {} variables)", grouped(*limit)),
        Solve::Done(d) if d.status == LpStatus::MaxTime => format!("time limit ({limit:.0} s)"),
        Solve::Done(d) if d.status == LpStatus::Optimal => format!("{:.2}", d.lp_seconds),
        // clarabel reports AlmostSolved when it stops (for example at the time limit) with an iterate that
        // meets its reduced tolerances.
        Solve::Done(d) if d.status == LpStatus::AlmostOptimal && d.solve_seconds >= limit => {
            format!("{:.2} (time limit, reduced accuracy)", d.lp_seconds)
        }
        Solve::Done(d) => format!("{:.2} ({})", d.lp_seconds, d.status),
    }
}

fn objective_cell(s: &Solve) -> String {
    match s.done() {
        Some(d) if d.status.is_optimal() => format!("{:.6}", d.objective),
        Some(d) => d.status.to_string(),
        None => "-".into(),
    }
}

/// The table as Markdown: one row per size, then notes on what was skipped and how the columns are measured.
pub fn markdown(rows: &[SizeResult], cfg: &SweepConfig) -> String {
    let mut out = String::new();
    out.push_str(
        "| grid | model states | LP variables NP | LP variables WP | WP / NP variables | paper's rule | LP time NP (s) \
         | LP time WP (s) | WP / NP time | objective NP | objective WP | agree | product + prune WP (s) |\n",
    );
    out.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|---:|\n");
    for r in rows {
        let ratio = match (r.np.done(), r.wp.done()) {
            (Some(a), Some(b)) if a.status.is_optimal() && b.status.is_optimal() && a.lp_seconds > 0.0 => {
                format!("{:.2}", b.lp_seconds / a.lp_seconds)
            }
            _ => "-".into(),
        };
        let agree = match r.objectives_agree() {
            Some(true) => "yes",
            Some(false) => "**NO**",
            None => "-",
        };
        let _ = writeln!(
            out,
            "| {} x {} | {} | {} | {} | {:.2} | {} | {} | {} | {} | {} | {} | {} | {:.2} |",
            r.rows,
            r.cols,
            grouped(r.states as u64),
            grouped(r.np_variables),
            grouped(r.wp_variables as u64),
            r.wp_variables as f64 / r.np_variables.max(1) as f64,
            grouped(r.paper_variables as u64),
            time_cell(&r.np, cfg.solve_time_limit),
            time_cell(&r.wp, cfg.solve_time_limit),
            ratio,
            objective_cell(&r.np),
            objective_cell(&r.wp),
            agree,
            r.product_prune_seconds,
        );
    }
    out.push('\n');
    let _ = writeln!(
        out,
        "NP: the LP over the full product |S| x |Q| (every choice of every product state). WP: the LP over the \
         reachable product after exact pruning (same optimum). Paper's rule: the variables the paper's pruning rule \
         keeps (counted only; that rule can change the optimum). LP time: assembling and solving the LP (wall \
         clock); the CSV also has the solver's own time. The no-pruning LP is not run above {} variables, no LP \
         above {} variables; each solve stops after {:.0} s. `agree`: the two objectives differ by at most {:e} \
         relative.",
        grouped(cfg.unpruned_max_variables),
        grouped(cfg.pruned_max_variables),
        cfg.solve_time_limit,
        OBJECTIVE_TOLERANCE
    );
    out
}

/// The paper's table (Feyzabadi & Carpin): LP variables without and with pruning, solve seconds without and
/// with pruning.
pub const PAPER_TABLE: [(u64, u64, f64, f64); 4] =
    [(1527, 887, 54.16, 10.9), (2035, 1322, 87.43, 21.18), (2960, 2015, 178.74, 41.73), (4182, 2935, 372.57, 83.21)];

/// Writes `STEM.md`, `STEM.csv`, `STEM.png`/`.svg` (LP time against LP variables, ours and the paper's) and
/// `STEM_variables.png`/`.svg` (LP variables against grid cells) into `dir`, creating it. Returns the files.
///
/// # Errors
/// [`Error::Io`] or [`Error::Plot`] if a file cannot be written.
pub fn write_outputs(rows: &[SizeResult], cfg: &SweepConfig, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, Error> {
    let io = |file: &Path| {
        let file = file.display().to_string();
        move |source| Error::Io { file, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let md = dir.join(format!("{stem}.md"));
    std::fs::write(&md, markdown(rows, cfg)).map_err(io(&md))?;
    let csv_file = dir.join(format!("{stem}.csv"));
    std::fs::write(&csv_file, csv(rows)).map_err(io(&csv_file))?;
    let mut files = vec![md, csv_file];

    let solved = |f: fn(&SizeResult) -> (&Solve, f64)| -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| {
                let (s, x) = f(r);
                s.done().filter(|d| d.status.is_optimal() && d.lp_seconds > 0.0).map(|d| (x, d.lp_seconds))
            })
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    };
    let np = solved(|r| (&r.np, r.np_variables as f64));
    let wp = solved(|r| (&r.wp, r.wp_variables as f64));
    let paper_np: Vec<(f64, f64)> = PAPER_TABLE.iter().map(|p| (p.0 as f64, p.2)).collect();
    let paper_wp: Vec<(f64, f64)> = PAPER_TABLE.iter().map(|p| (p.1 as f64, p.3)).collect();
    let series = [
        ("no pruning (NP)", np),
        ("exact pruning (WP)", wp),
        ("paper, no pruning (other machine)", paper_np),
        ("paper, with pruning (other machine)", paper_wp),
    ];
    files.extend(terrain::plot::plot_loglog(
        "LP solve time against LP size",
        "LP variables",
        "LP time (s)",
        &series,
        &dir.join(stem),
    )?);

    let mut by_cells: Vec<&SizeResult> = rows.iter().collect();
    by_cells.sort_by_key(|r| r.rows * r.cols);
    let np_vars = by_cells.iter().map(|r| ((r.rows * r.cols) as f64, r.np_variables as f64)).collect();
    let wp_vars = by_cells.iter().map(|r| ((r.rows * r.cols) as f64, r.wp_variables as f64)).collect();
    files.extend(terrain::plot::plot_loglog(
        "LP variables against grid size",
        "grid cells",
        "LP variables",
        &[("no pruning (NP)", np_vars), ("exact pruning (WP)", wp_vars)],
        &dir.join(format!("{stem}_variables")),
    )?);
    Ok(files)
}

/// The `lcmdp sweep CONFIG [--out DIR] [--quiet]` command: runs the sweep, writes the outputs into `DIR`
/// (default: beside the config file, named after it) and prints a line per step to stderr unless `quiet`.
/// Exit code 0 on success, 1 if some NP and WP objectives disagree, 2 for a bad config, 3 for a failure
/// while running or writing.
pub fn cli(config: PathBuf, out: Option<PathBuf>, quiet: bool) -> ExitCode {
    let cfg = match load(&config) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let rows = match run_sweep(&config, &cfg, |line| {
        if !quiet {
            eprintln!("sweep: {line}");
        }
    }) {
        Ok(r) => r,
        Err(e @ Error::Config(_)) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(3);
        }
    };
    let dir = out.unwrap_or_else(|| config.with_extension(""));
    let stem = config.file_stem().map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    let files = match write_outputs(&rows, &cfg, &dir, &stem) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(3);
        }
    };
    if !quiet {
        print!("{}", markdown(&rows, &cfg));
        let names: Vec<String> =
            files.iter().filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned())).collect();
        println!("written: {} in {}", names.join(", "), dir.display());
    }
    if rows.iter().any(|r| r.objectives_agree() == Some(false)) {
        eprintln!("warning: the NP and WP objectives differ by more than {OBJECTIVE_TOLERANCE:e} at some size");
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A terrain experiment shaped like configs/paper.toml (50 x 51 grid, start top right, goal bottom left).
    const BASE: &str = r#"
[terrain]
map = "maps/jacksboro_fault_dem.asc"
size = { rows = 50, cols = 51 }
start = { row = 0, col = 50 }
goal = { row = 49, col = 0 }
[[terrain.region]]
letter = "D"
rows = [5, 10]
cols = [16, 20]
[[terrain.region]]
letter = "B"
rows = [0, 1]
cols = [0, 1]
[spec]
language = "(A+B+C)*D(D+C)*"
min_probability = 0.7
[objective]
minimize = "risk"
[[bound]]
cost = "length"
max = 140.0
"#;

    fn base() -> Experiment {
        toml::from_str(BASE).unwrap()
    }

    #[test]
    fn cells_keep_their_corners() {
        // Index i of n cells goes to round(i * (m - 1) / (n - 1)): corners are fixed points of the map.
        let (from, down, up) = ((50, 51), (12, 12), (300, 300));
        assert_eq!(rescale_cell(Cell::new(0, 50), from, down), Cell::new(0, 11));
        assert_eq!(rescale_cell(Cell::new(49, 0), from, down), Cell::new(11, 0));
        assert_eq!(rescale_cell(Cell::new(0, 50), from, up), Cell::new(0, 299));
        assert_eq!(rescale_cell(Cell::new(49, 0), from, up), Cell::new(299, 0));
        // An interior cell: 25 * 299 / 49 = 152.55 -> 153, 25 * 299 / 50 = 149.5 -> 150 (round half away).
        assert_eq!(rescale_cell(Cell::new(25, 25), from, up), Cell::new(153, 150));
        // terrain's centre mapping would move the corner inwards when growing: (0.5 * 300 / 50) = row 3.
        assert_eq!(Cell::new(0, 50).rescale(from, up).row, 3);
        // Degenerate axes do not divide by zero.
        assert_eq!(rescale_cell(Cell::new(0, 0), (1, 1), (5, 5)), Cell::new(0, 0));
    }

    #[test]
    fn rescale_moves_start_goal_regions_and_bounds() {
        let mut exp = base();
        let ratio = rescale(&mut exp, 12, 12, true, "base").unwrap();
        let t = exp.terrain.as_ref().unwrap();
        assert_eq!((t.size.unwrap().rows, t.size.unwrap().cols), (12, 12));
        assert_eq!((t.start.row, t.start.col), (0, 11));
        match &t.goal {
            GoalConfig::Cell(c) => assert_eq!((c.row, c.col), (11, 0)),
            GoalConfig::Rect(_) => panic!("the goal stays a cell"),
        }
        // D rows [5, 10] -> [round(1.2), round(2.4)] = [1, 2]; cols [16, 20] -> [round(3.76), round(4.71)] = [4, 5].
        assert_eq!((t.region[0].rows, t.region[0].cols), ([1, 2], [4, 5]));
        // B [0, 1] x [0, 1] -> [0, round(0.24)] = [0, 0] would be empty: Rect::rescale keeps one cell.
        assert_eq!((t.region[1].rows, t.region[1].cols), ([0, 1], [0, 1]));
        // Manhattan start-goal distance 49 + 50 = 99 -> 11 + 11 = 22; the bound scales by 22 / 99.
        assert!((ratio - 22.0 / 99.0).abs() < 1e-12, "{ratio}");
        assert!((exp.bound[0].max - 140.0 * 22.0 / 99.0).abs() < 1e-9, "{}", exp.bound[0].max);

        let mut exp = base();
        rescale(&mut exp, 300, 300, false, "base").unwrap();
        assert_eq!(exp.bound[0].max, 140.0, "bounds stay without scale_bounds");
        let t = exp.terrain.as_ref().unwrap();
        assert_eq!((t.start.row, t.start.col), (0, 299));
    }

    #[test]
    fn rescale_rejects_what_it_cannot_scale() {
        let mut exp: Experiment = toml::from_str(&BASE.replace("size = { rows = 50, cols = 51 }\n", "")).unwrap();
        let err = rescale(&mut exp, 12, 12, false, "b.toml").unwrap_err().to_string();
        assert_eq!(err, "b.toml: terrain.size: expected the base grid size (`size = { rows, cols }`)");
        let mut exp: Experiment = toml::from_str(&BASE.replace(
            "[[terrain.region]]\nletter = \"D\"",
            "label_raster = \"r.asc\"\n[[terrain.region]]\nletter = \"D\"",
        ))
        .unwrap();
        let err = rescale(&mut exp, 12, 12, false, "b.toml").unwrap_err().to_string();
        assert!(err.starts_with("b.toml: terrain.label_raster: "), "{err}");
    }

    #[test]
    fn sweep_file_errors_name_the_key() {
        let dir = std::env::temp_dir().join(format!("lcmdp-sweep-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, text: &str| {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            p
        };
        let ok = write("ok.toml", "[sweep]\nbase = \"b.toml\"\nsizes = [[12, 12], [20, 21]]\n");
        let c = load(&ok).unwrap();
        assert_eq!(c.sizes, vec![[12, 12], [20, 21]]);
        // The documented defaults.
        assert_eq!((c.unpruned_max_variables, c.pruned_max_variables, c.solve_time_limit), (200_000, 2_000_000, 600.0));
        assert!(!c.scale_bounds);
        let typo = write("typo.toml", "[sweep]\nbase = \"b.toml\"\nsizes = [[12, 12]]\nsolve_time_limt = 5.0\n");
        let err = load(&typo).unwrap_err().to_string();
        assert!(err.contains("typo.toml:4: unknown field `solve_time_limt`"), "{err}");
        let small = write("small.toml", "[sweep]\nbase = \"b.toml\"\nsizes = [[12, 12], [1, 5]]\n");
        let err = load(&small).unwrap_err().to_string();
        assert!(err.ends_with("small.toml: sweep.sizes[1]: [1, 5] is too small, expected at least 2 x 2"), "{err}");
        let none = write("none.toml", "[sweep]\nbase = \"b.toml\"\nsizes = []\n");
        assert!(load(&none).unwrap_err().to_string().contains("sweep.sizes: expected at least one"));
        let limit = write("limit.toml", "[sweep]\nbase = \"b.toml\"\nsizes = [[3, 3]]\nsolve_time_limit = 0.0\n");
        assert!(load(&limit).unwrap_err().to_string().contains("sweep.solve_time_limit: 0 is not"));
        let _ = std::fs::remove_dir_all(dir);
    }

    fn solved(status: LpStatus, objective: f64, seconds: f64) -> Solve {
        Solve::Done(Solved {
            status,
            objective,
            lp_seconds: seconds,
            solve_seconds: seconds,
            iterations: 9,
            variables: 7,
        })
    }

    fn row(np: Solve, wp: Solve) -> SizeResult {
        SizeResult {
            rows: 12,
            cols: 12,
            states: 144,
            choices: 526,
            dfa_states: 3,
            np_variables: 1578,
            reachable_variables: 1200,
            wp_variables: 1111,
            paper_variables: 900,
            product_prune_seconds: 0.001,
            full_product_seconds: Some(0.002),
            np,
            wp,
        }
    }

    #[test]
    fn agreement_of_objectives() {
        let opt = |v| solved(LpStatus::Optimal, v, 1.0);
        // Relative to max(1, |a|, |b|): 1e-7 apart on 100 agrees, 1e-3 apart does not; tiny values use 1.
        assert_eq!(row(opt(100.0), opt(100.0 + 1e-5)).objectives_agree(), Some(true));
        assert_eq!(row(opt(100.0), opt(100.1)).objectives_agree(), Some(false));
        assert_eq!(row(opt(0.0), opt(5e-7)).objectives_agree(), Some(true));
        let inf = solved(LpStatus::Infeasible, f64::NAN, 1.0);
        assert_eq!(row(inf.clone(), inf.clone()).objectives_agree(), Some(true));
        assert_eq!(row(inf, opt(1.0)).objectives_agree(), Some(false));
        assert_eq!(row(Solve::Skipped { limit: 10 }, opt(1.0)).objectives_agree(), None);
        assert_eq!(row(solved(LpStatus::MaxTime, 3.0, 600.0), opt(1.0)).objectives_agree(), None);
    }

    #[test]
    fn csv_and_markdown_cells() {
        let cfg = SweepConfig {
            base: "b.toml".into(),
            sizes: vec![[12, 12]],
            unpruned_max_variables: 250_000,
            pruned_max_variables: 2_000_000,
            solve_time_limit: 600.0,
            scale_bounds: false,
        };
        let rows = [
            row(solved(LpStatus::Optimal, 51.5, 2.0), solved(LpStatus::Optimal, 51.5, 0.5)),
            row(Solve::Skipped { limit: 250_000 }, solved(LpStatus::MaxTime, 7.0, 601.0)),
        ];
        let text = csv(&rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        let header: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(header.len(), 22);
        for line in &lines[1..] {
            assert_eq!(line.split(',').count(), header.len(), "{line}");
        }
        let field = |line: &str, name: &str| {
            let k = header.iter().position(|h| *h == name).unwrap();
            line.split(',').nth(k).unwrap().to_string()
        };
        assert_eq!(field(lines[1], "objective_np"), "51.500000000");
        assert_eq!(field(lines[1], "objectives_agree"), "true");
        assert_eq!(field(lines[2], "status_np"), "skipped");
        assert_eq!(field(lines[2], "lp_seconds_np"), "");
        assert_eq!(field(lines[2], "status_wp"), "max_time");
        let md = markdown(&rows, &cfg);
        // WP / NP variables 1111 / 1578 = 0.70; times 0.5 / 2.0 = 0.25.
        assert!(
            md.contains(
                "| 12 x 12 | 144 | 1,578 | 1,111 | 0.70 | 900 | 2.00 | 0.50 | 0.25 | 51.500000 | 51.500000 | yes |"
            ),
            "{md}"
        );
        assert!(md.contains("| not run (> 250,000 variables) | time limit (600 s) | - |"), "{md}");
        // clarabel may stop at the time limit with a reduced-accuracy answer: the cell says both.
        let late = [row(Solve::Skipped { limit: 9 }, solved(LpStatus::AlmostOptimal, 7.0, 601.0))];
        assert!(markdown(&late, &cfg).contains("| 601.00 (time limit, reduced accuracy) |"));
        assert!(csv(&late).contains(",skipped,almost_optimal,"));
        assert_eq!(grouped(1_076_394), "1,076,394");
        assert_eq!(grouped(999), "999");
    }
}
