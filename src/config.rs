//! The experiment file: TOML, every table with `deny_unknown_fields` so that a misspelt key is an error.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// A whole experiment file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// An explicit model (DRN file); exactly one of `[model]` and `[terrain]`.
    pub model: Option<ModelConfig>,
    /// A grid world over a terrain map; exactly one of `[model]` and `[terrain]`.
    pub terrain: Option<TerrainConfig>,
    /// The task specifications: one `[spec]` table or several `[[spec]]` tables.
    pub spec: SpecList,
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
    /// Pictures (terrain runs only).
    #[serde(default)]
    pub figures: FiguresConfig,
}

/// `[terrain]`: a grid world over an ESRI ASCII elevation map (see `terrain::build_world`).
///
/// Coordinates (`start`, `goal`, regions) are cells of the FINAL grid: after `window` and `size`, row 0 north,
/// column 0 west. Ranges are half-open: `rows = [10, 20]` is rows 10 to 19.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerrainConfig {
    /// The elevation map (`.asc`), relative to the experiment file.
    pub map: PathBuf,
    /// A window of the map, in the map's cells, before resampling (default: the whole map).
    pub window: Option<WindowConfig>,
    /// Resample the (windowed) map to this many rows and columns (block mean to shrink, bilinear to grow).
    pub size: Option<SizeConfig>,
    /// The start cell.
    pub start: CellConfig,
    /// The goal: one cell or a rectangle.
    pub goal: GoalConfig,
    /// The letter of cells in no region.
    #[serde(default = "default_region")]
    pub default_region: char,
    /// A raster of integer region codes (`.asc`, same size as the final grid), relative to the experiment file.
    pub label_raster: Option<PathBuf>,
    /// The letter of each raster code, e.g. `{ 1 = "B", 2 = "C" }`.
    #[serde(default)]
    pub label_codes: std::collections::BTreeMap<String, char>,
    /// Region rectangles; a later one wins where they overlap.
    #[serde(default)]
    pub region: Vec<RegionConfig>,
    /// The risk model.
    #[serde(default)]
    pub risk: RiskConfig,
}

fn default_region() -> char {
    'A'
}

/// A window of the map.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct WindowConfig {
    /// First row.
    pub row: usize,
    /// First column.
    pub col: usize,
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
}

/// A grid size.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct SizeConfig {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
}

/// A cell.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct CellConfig {
    /// Row (0 = north).
    pub row: usize,
    /// Column (0 = west).
    pub col: usize,
}

/// The goal: a cell `{ row, col }` or a rectangle `{ rows = [a, b], cols = [c, d] }`.
#[derive(Debug, Deserialize, Clone)]
#[serde(untagged)]
pub enum GoalConfig {
    /// One cell.
    Cell(CellConfig),
    /// A rectangle.
    Rect(RectConfig),
}

/// A rectangle of cells, half-open ranges.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct RectConfig {
    /// `[first row, last row + 1]`.
    pub rows: [usize; 2],
    /// `[first column, last column + 1]`.
    pub cols: [usize; 2],
}

/// A labelled rectangle.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct RegionConfig {
    /// The region letter.
    pub letter: char,
    /// `[first row, last row + 1]`.
    pub rows: [usize; 2],
    /// `[first column, last column + 1]`.
    pub cols: [usize; 2],
}

/// `[terrain.risk]`: p_fail = min(p_max, p_min + gain * |elevation difference| / cell length), risk cost =
/// risk_scale * p_fail.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct RiskConfig {
    /// Failure probability on flat ground.
    #[serde(default = "d_p_min")]
    pub p_min: f64,
    /// Added failure probability per unit of slope.
    #[serde(default = "d_gain")]
    pub gain: f64,
    /// Largest failure probability.
    #[serde(default = "d_p_max")]
    pub p_max: f64,
    /// Risk cost per unit of failure probability.
    #[serde(default = "d_scale")]
    pub risk_scale: f64,
}

fn d_p_min() -> f64 {
    terrain::RiskModel::default().p_min
}
fn d_gain() -> f64 {
    terrain::RiskModel::default().gain
}
fn d_p_max() -> f64 {
    terrain::RiskModel::default().p_max
}
fn d_scale() -> f64 {
    terrain::RiskModel::default().risk_scale
}

impl Default for RiskConfig {
    fn default() -> Self {
        RiskConfig { p_min: d_p_min(), gain: d_gain(), p_max: d_p_max(), risk_scale: d_scale() }
    }
}

/// `[figures]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiguresConfig {
    /// Draw the terrain, risk, region and trajectory pictures (terrain runs only).
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Trajectories drawn in the trajectory picture.
    #[serde(default = "default_drawn")]
    pub trajectories: usize,
}

fn yes() -> bool {
    true
}
fn default_drawn() -> usize {
    5
}

impl Default for FiguresConfig {
    fn default() -> Self {
        FiguresConfig { enabled: true, trajectories: default_drawn() }
    }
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

/// The specifications of an experiment: `[spec]` (one) or `[[spec]]` (several, each with its own bound).
///
/// Dereferences to the first specification, the one single-spec code paths use.
#[derive(Debug, Clone)]
pub struct SpecList(pub Vec<SpecConfig>);

impl std::ops::Deref for SpecList {
    type Target = SpecConfig;
    fn deref(&self) -> &SpecConfig {
        &self.0[0]
    }
}

impl std::ops::DerefMut for SpecList {
    fn deref_mut(&mut self) -> &mut SpecConfig {
        &mut self.0[0]
    }
}

impl<'de> Deserialize<'de> for SpecList {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = SpecList;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a [spec] table or [[spec]] tables")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<SpecList, A::Error> {
                let one = SpecConfig::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(SpecList(vec![one]))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<SpecList, A::Error> {
                let many = Vec::<SpecConfig>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq))?;
                if many.is_empty() {
                    return Err(serde::de::Error::custom("expected at least one [[spec]] table"));
                }
                Ok(SpecList(many))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[spec]` / `[[spec]]`: exactly one of `regex`, `language` and `ltl`, and the probability bound.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct SpecConfig {
    /// Standard regex syntax over region letters: `(A|B|C)*D(D|C)*`.
    pub regex: Option<String>,
    /// The paper's formal-language syntax over region letters, `+` is union: `(A+B+C)*D(D+C)*`.
    pub language: Option<String>,
    /// LTL on the finite word (LTLf) over label names: `(A | B | C) U (D & G (D | C))`.
    pub ltl: Option<String>,
    /// The spec must hold with at least this probability.
    pub min_probability: f64,
    /// A name for reports (default `spec`, or `spec1`, `spec2`, ... with several specs).
    #[serde(default)]
    pub name: String,
}

impl SpecConfig {
    /// The spec's text and its syntax name (`regex`, `language` or `ltl`).
    pub fn text(&self) -> (&str, &'static str) {
        match (&self.regex, &self.language, &self.ltl) {
            (Some(r), _, _) => (r, "regex"),
            (_, Some(l), _) => (l, "language"),
            (_, _, Some(l)) => (l, "ltl"),
            _ => ("", "none"),
        }
    }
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
    /// `"lp"` (clarabel on the whole LP, the exact reference), `"decomposition"` (column generation priced by
    /// value iteration) or `"auto"` (the default: the decomposition when minimising an LP of more than
    /// 5,000 variables, the LP otherwise).
    #[serde(default)]
    pub method: MethodConfig,
    /// Interior-point tolerance (gap and feasibility) of the LP.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Iteration limit: interior-point iterations (LP) or column-generation iterations (decomposition).
    #[serde(default = "default_max_iter")]
    pub max_iter: u32,
    /// Decomposition: stop when the relative gap to the certified lower bound is at most this.
    #[serde(default = "default_gap_tolerance")]
    pub gap_tolerance: f64,
    /// Decomposition: the most Gauss-Seidel sweeps of one value iteration or occupation solve.
    #[serde(default = "default_max_sweeps")]
    pub max_sweeps: usize,
    /// The certificate's tolerance: the report flags an answer whose relative optimality gap (exact evaluation
    /// of the policy against the certified lower bound) or relative bound violation exceeds it.
    #[serde(default = "default_certificate_tolerance")]
    pub certificate_tolerance: f64,
    /// Print the solver's log.
    #[serde(default)]
    pub verbose: bool,
}

/// `solver.method`.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum MethodConfig {
    /// The LP (clarabel).
    Lp,
    /// Column generation.
    Decomposition,
    /// Chosen by size and sense.
    #[default]
    Auto,
}

fn default_tolerance() -> f64 {
    1e-9
}
fn default_max_iter() -> u32 {
    200
}
fn default_gap_tolerance() -> f64 {
    1e-7
}
fn default_max_sweeps() -> usize {
    100_000
}
fn default_certificate_tolerance() -> f64 {
    1e-6
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            method: MethodConfig::default(),
            tolerance: default_tolerance(),
            max_iter: default_max_iter(),
            gap_tolerance: default_gap_tolerance(),
            max_sweeps: default_max_sweeps(),
            certificate_tolerance: default_certificate_tolerance(),
            verbose: false,
        }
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
    match (&exp.model, &exp.terrain) {
        (Some(_), Some(_)) => return field("model", "give either `[model]` (a DRN file) or `[terrain]`, not both"),
        (None, None) => return field("model", "expected a `[model]` table (drn = \"FILE\") or a `[terrain]` table"),
        _ => {}
    }
    let many = exp.spec.0.len() > 1;
    let mut exp = exp;
    let mut names = std::collections::HashSet::new();
    for (i, spec) in exp.spec.0.iter_mut().enumerate() {
        let at = if many { format!("spec[{i}]") } else { "spec".to_string() };
        let forms = [&spec.regex, &spec.language, &spec.ltl].iter().filter(|f| f.is_some()).count();
        if forms > 1 {
            return field(&at, "give only one of `regex`, `language` and `ltl`");
        }
        if forms == 0 {
            return field(&at, "expected `regex = \"...\"`, `language = \"...\"` or `ltl = \"...\"`");
        }
        if !(0.0..=1.0).contains(&spec.min_probability) {
            return field(
                &format!("{at}.min_probability"),
                &format!("{} is not a probability in [0, 1]", spec.min_probability),
            );
        }
        if spec.name.is_empty() {
            spec.name = if many { format!("spec{}", i + 1) } else { "spec".into() };
        }
        if !names.insert(spec.name.clone()) {
            return field(&format!("{at}.name"), &format!("'{}' names two specs; names must be distinct", spec.name));
        }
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
    for (name, v) in [
        ("solver.gap_tolerance", exp.solver.gap_tolerance),
        ("solver.certificate_tolerance", exp.solver.certificate_tolerance),
    ] {
        if !(v > 0.0 && v < 1.0) {
            return field(name, &format!("{v} is not in (0, 1)"));
        }
    }
    if exp.solver.max_sweeps == 0 {
        return field("solver.max_sweeps", "expected a number >= 1");
    }
    if exp.simulation.max_steps == 0 {
        return field("simulation.max_steps", "expected a number >= 1");
    }
    Ok(exp)
}
