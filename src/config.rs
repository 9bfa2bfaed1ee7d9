//! The experiment file: TOML, every table with `deny_unknown_fields` so that a misspelt key is an error.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// A whole experiment file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// Where the model comes from.
    pub model: ModelConfig,
    /// The task specification.
    pub spec: SpecConfig,
    /// The cost to optimise.
    pub objective: ObjectiveConfig,
    /// Upper bounds on expected costs.
    #[serde(default)]
    pub bound: Vec<BoundConfig>,
    /// Pruning.
    #[serde(default)]
    pub prune: PruneConfig,
    /// LP solver settings.
    #[serde(default)]
    pub solver: SolverConfig,
    /// Monte Carlo simulation.
    #[serde(default)]
    pub simulation: SimulationConfig,
}

/// `[model]`: an explicit model in Storm's DRN format.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Path of the DRN file, relative to the experiment file.
    pub drn: PathBuf,
    /// The label that marks goal states.
    #[serde(default = "default_goal_label")]
    pub goal_label: String,
}

fn default_goal_label() -> String {
    "goal".into()
}

/// `[spec]`: exactly one of `regex` and `language`, and the probability bound.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecConfig {
    /// Standard regex syntax: `(A|B|C)*D(D|C)*`.
    pub regex: Option<String>,
    /// The paper's formal-language syntax, `+` is union: `(A+B+C)*D(D+C)*`.
    pub language: Option<String>,
    /// The spec must hold with at least this probability.
    pub min_probability: f64,
    /// A name for reports (default `spec`).
    #[serde(default = "default_spec_name")]
    pub name: String,
}

fn default_spec_name() -> String {
    "spec".into()
}

/// `[objective]`: exactly one of `minimize` and `maximize`, naming a cost.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveConfig {
    /// Cost to minimise.
    pub minimize: Option<String>,
    /// Cost to maximise (rarely what a planner wants; unbounded if a positive-cost cycle can repeat).
    pub maximize: Option<String>,
}

/// `[[bound]]`: `E[sum cost] <= max`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundConfig {
    /// The cost's name (a reward model of the DRN file).
    pub cost: String,
    /// The bound.
    pub max: f64,
}

/// `[prune]`.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PruneConfig {
    /// `exact` (default), `paper` or `none`.
    #[serde(default)]
    pub mode: PruneModeConfig,
}

/// The pruning rule.
#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PruneModeConfig {
    /// Exact pruning on the reachable product.
    #[default]
    Exact,
    /// The paper's rule on the reachable product.
    Paper,
    /// No pruning: the LP over the full product.
    None,
}

/// `[solver]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    /// Interior-point tolerance (gap and feasibility).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Iteration limit.
    #[serde(default = "default_max_iter")]
    pub max_iter: u32,
    /// Print the solver's log.
    #[serde(default)]
    pub verbose: bool,
}

fn default_tolerance() -> f64 {
    1e-9
}
fn default_max_iter() -> u32 {
    200
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig { tolerance: default_tolerance(), max_iter: default_max_iter(), verbose: false }
    }
}

/// `[simulation]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationConfig {
    /// Number of trajectories (0 skips the simulation).
    #[serde(default = "default_trajectories")]
    pub trajectories: usize,
    /// Seed of the whole run (each trajectory derives its own from it).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Step cap per trajectory.
    #[serde(default = "default_max_steps")]
    pub max_steps: usize,
    /// How many trajectories to keep in the report.
    #[serde(default = "default_paths")]
    pub keep_paths: usize,
}

fn default_trajectories() -> usize {
    1000
}
fn default_seed() -> u64 {
    1
}
fn default_max_steps() -> usize {
    1_000_000
}
fn default_paths() -> usize {
    5
}

impl Default for SimulationConfig {
    fn default() -> Self {
        SimulationConfig {
            trajectories: default_trajectories(),
            seed: default_seed(),
            max_steps: default_max_steps(),
            keep_paths: default_paths(),
        }
    }
}

/// Reads and checks an experiment file. Errors are one line naming the file and the line or field.
pub fn load(path: &Path) -> Result<Experiment, String> {
    let file = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: cannot read: {e}"))?;
    let exp: Experiment = toml::from_str(&text).map_err(|e| {
        let msg = e.message().trim().replace('\n', " ");
        match e.span() {
            Some(span) => {
                let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                format!("{file}:{line}: {msg}")
            }
            None => format!("{file}: {msg}"),
        }
    })?;
    let field = |f: &str, m: &str| Err(format!("{file}: {f}: {m}"));
    match (&exp.spec.regex, &exp.spec.language) {
        (Some(_), Some(_)) => return field("spec", "give either `regex` or `language`, not both"),
        (None, None) => return field("spec", "expected `regex = \"...\"` or `language = \"...\"`"),
        _ => {}
    }
    if !(0.0..=1.0).contains(&exp.spec.min_probability) {
        return field("spec.min_probability", &format!("{} is not a probability in [0, 1]", exp.spec.min_probability));
    }
    match (&exp.objective.minimize, &exp.objective.maximize) {
        (Some(_), Some(_)) => return field("objective", "give either `minimize` or `maximize`, not both"),
        (None, None) => return field("objective", "expected `minimize = \"COST\"` or `maximize = \"COST\"`"),
        _ => {}
    }
    for (i, b) in exp.bound.iter().enumerate() {
        if !b.max.is_finite() {
            return field(&format!("bound[{i}].max"), &format!("{} is not a finite number", b.max));
        }
    }
    if !(exp.solver.tolerance > 0.0 && exp.solver.tolerance < 1.0) {
        return field("solver.tolerance", &format!("{} is not in (0, 1)", exp.solver.tolerance));
    }
    if exp.simulation.max_steps == 0 {
        return field("simulation.max_steps", "expected a number >= 1");
    }
    Ok(exp)
}
