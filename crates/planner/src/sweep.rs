//! The pruning sweep (`lcmdp sweep`): one terrain experiment rescaled to several grid sizes; at each size the
//! LP over the full product (no pruning, the paper's "NP") and over the exactly pruned reachable product
//! ("WP"), both solved with clarabel. The front end writes the table and the plots.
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
//! Each size runs the stages model -> automata -> product -> prune -> solve of [`crate::Pipeline`] with the
//! base's specs, objective and bounds, rescaled with [`crate::rescale`]. No evaluation or simulation: the table
//! measures the LP.

use std::path::{Path, PathBuf};
use std::time::Instant;

use lp_solver::{LpSettings, LpStatus};
use product::{Product, ProductMode};
use serde::Deserialize;

use crate::experiment::{MAX_EXPERIMENT_BYTES, PruneMode, read_text};
use crate::{Error, Experiment, Pipeline, rescale};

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
/// [`Error::Read`], [`Error::Syntax`] or [`Error::Field`] (naming `sweep.<key>`).
pub fn load(path: &Path) -> Result<SweepConfig, Error> {
    let file = path.display().to_string();
    let text = read_text(path, MAX_EXPERIMENT_BYTES)?;
    let parsed: SweepFile = toml::from_str(&text).map_err(|e| Error::Syntax {
        file: file.clone(),
        line: e.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1),
        message: e.message().trim().replace('\n', " "),
    })?;
    let c = parsed.sweep;
    let field = |k: &str, m: String| Err(Error::Field { file: file.clone(), field: format!("sweep.{k}"), message: m });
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
    /// DFA state tuples: the product of the specs' DFA sizes.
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

/// Runs the sweep described by `cfg`, whose file is `path` (the base is resolved against its folder). Calls
/// `progress` with a line per finished step (pass `|_| {}` for silence). The base may use any spec form and
/// several specs.
///
/// # Errors
/// Any error of loading, rescaling or planning the base at some size, with the size in the message of
/// [`Error::Field`] where it matters.
pub fn run_sweep(path: &Path, cfg: &SweepConfig, mut progress: impl FnMut(&str)) -> Result<Vec<SizeResult>, Error> {
    let base = path.parent().unwrap_or(Path::new(".")).join(&cfg.base);
    let file = path.display().to_string();
    let field = |field: String| {
        let file = file.clone();
        move |e: Error| {
            if e.is_input() { Error::Field { file, field, message: e.to_string() } } else { e }
        }
    };
    let loaded = Experiment::load(&base).map_err(field("sweep.base".into()))?;
    // Every size is checked before the first is run.
    let mut scaled = Vec::with_capacity(cfg.sizes.len());
    for (i, &[rows, cols]) in cfg.sizes.iter().enumerate() {
        let mut exp = loaded.clone();
        rescale(&mut exp, rows, cols, cfg.scale_bounds).map_err(field(format!("sweep.sizes[{i}]")))?;
        scaled.push(exp);
    }
    let mut out = Vec::with_capacity(cfg.sizes.len());
    for (&[rows, cols], exp) in cfg.sizes.iter().zip(scaled) {
        let mut p = Pipeline::new();
        let model = p.model(&exp)?;
        let task = p.resolve(&exp, &model)?;
        let settings = LpSettings {
            method: lp_solver::Method::Lp,
            time_limit: cfg.solve_time_limit,
            ..task.solver().lp_settings()
        };
        let solve = |p: &mut Pipeline<'_>, product: &Product, pruned: &prune::Pruned| -> Result<Solved, Error> {
            let t = Instant::now();
            let lp = p.solve(&task, product, pruned, &settings, None)?;
            Ok(Solved {
                status: lp.status,
                objective: lp.objective,
                lp_seconds: t.elapsed().as_secs_f64(),
                solve_seconds: lp.solve_seconds,
                iterations: lp.stats.iterations(),
                variables: lp.num_variables,
            })
        };

        let t = Instant::now();
        let product = p.product(&model, &task, ProductMode::Reachable)?;
        let pruned = p.prune(&product, &task, PruneMode::Exact);
        let product_prune_seconds = t.elapsed().as_secs_f64();
        let paper_variables = p.prune(&product, &task, PruneMode::Paper).stats.variables_after;
        let full = product.full_size();
        let wp_variables = pruned.stats.variables_after;
        progress(&format!(
            "{rows} x {cols}: {} states, {} NP variables, {} WP variables ({product_prune_seconds:.2} s product + prune)",
            model.model.num_states(),
            full.choices,
            wp_variables
        ));
        let wp = if wp_variables as u64 > cfg.pruned_max_variables {
            Solve::Skipped { limit: cfg.pruned_max_variables }
        } else {
            let s = solve(&mut p, &product, &pruned)?;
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
            let product = p.product(&model, &task, ProductMode::Full)?;
            // No pruning: every choice kept, restricted only for the task's sure specs (as `lcmdp run` does
            // with `prune.mode = "none"`).
            let all = p.prune(&product, &task, PruneMode::None);
            let seconds = t.elapsed().as_secs_f64();
            let s = solve(&mut p, &product, &all)?;
            progress(&format!(
                "{rows} x {cols}: NP LP {} in {:.2} s, objective {:.6}",
                s.status, s.lp_seconds, s.objective
            ));
            (Solve::Done(s), Some(seconds))
        };
        out.push(SizeResult {
            rows,
            cols,
            states: model.model.num_states(),
            choices: model.model.num_choices(),
            dfa_states: task.automata().map(|d| d.num_states()).product(),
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

/// The CSV name of a status (as in report.json).
pub fn status_key(s: LpStatus) -> &'static str {
    s.as_str()
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
