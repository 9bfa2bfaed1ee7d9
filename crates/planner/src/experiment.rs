//! The experiment: what to plan on, for which tasks, under which bounds, with which settings. Read from a TOML
//! file ([`Experiment::load`]) or built in code ([`Experiment::new`]).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use lcmdp::Lcmdp;
use serde::Deserialize;

use crate::Error;
use crate::parameter::{Names, Parameter, Slot};
use crate::study::{Study, StudyFlags, TradeoffSettings};

/// The most simulated trajectories of one run (each keeps a few numbers; 10^8 take about 10 GB of totals
/// and hours).
pub const MAX_TRAJECTORIES: usize = 100_000_000;

/// The largest grid a terrain experiment may ask for (`terrain.size`, `terrain.window`, `--size`): 25 million
/// cells, a product of about 75 million states with the paper's spec, which needs most of a 24 GB machine.
pub const MAX_GRID_CELLS: usize = 25_000_000;

/// The largest budget of a chance bound or a spec's `within`, in units of its resolution (`budget /
/// resolution`): each unit is one more value of the counter in the product's memory, so the product can grow
/// by up to this factor (checked before anything is built).
pub const MAX_BUDGET_UNITS: f64 = 1_048_576.0;

/// The largest experiment file read (bytes): experiment files are a few kilobytes.
pub const MAX_EXPERIMENT_BYTES: u64 = 1 << 20;

/// A whole experiment.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// The file it was read from (`None` for one built in code). Relative paths inside it were resolved against
    /// its folder; error messages name it.
    pub file: Option<PathBuf>,
    /// [`content_hash`] of the file's text (`None` for an experiment not read from a file): what ties a report
    /// to the very file it planned (`lcmdp collect` checks it).
    pub file_hash: Option<String>,
    /// The model.
    pub model: ModelSource,
    /// The task specifications, each with its own probability bound; names are distinct.
    pub specs: Vec<Spec>,
    /// The cost to optimise.
    pub objective: Objective,
    /// Upper bounds on expected costs, at most one per cost.
    pub bounds: Vec<Bound>,
    /// Chance bounds: `P(total cost <= budget) >= min_probability`; names are distinct (and distinct from the
    /// specs').
    pub chance: Vec<Chance>,
    /// Pruning.
    pub prune: PruneMode,
    /// Solver settings.
    pub solver: SolverSettings,
    /// Monte Carlo simulation.
    pub simulation: SimulationSettings,
    /// Pictures (terrain worlds only; drawn by the front end).
    pub figures: FigureSettings,
    /// What `lcmdp tradeoff` varies by default (`[tradeoff]`; `None` without the table).
    pub tradeoff: Option<TradeoffSettings>,
}

/// Where the model comes from.
#[derive(Debug, Clone)]
pub enum ModelSource {
    /// An explicit model in Storm's DRN format.
    Drn {
        /// The file (resolved against the experiment file's folder).
        path: PathBuf,
        /// The label that marks goal states.
        goal_label: String,
    },
    /// A grid world over an ESRI ASCII elevation map.
    Terrain(Box<TerrainConfig>),
    /// A model built in code (for example with [`lcmdp::LcmdpBuilder`]).
    Given(Arc<Lcmdp>),
}

/// A task: a regular property of the label word, and the probability it must hold with.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// Its name in reports.
    pub name: String,
    /// The formula.
    pub form: SpecForm,
    /// It must hold with at least this probability, in `[0, 1]`.
    pub min_probability: f64,
    /// The spec must hold with the total of a cost within a budget (`within = { cost, budget }`): `P(spec
    /// accepted and cost <= budget) >= min_probability`.
    pub within: Option<Within>,
}

/// A budget on the total of one cost, up to the goal: a spec's `within = { cost = "length", budget = 150 }`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Within {
    /// The cost's name.
    pub cost: String,
    /// The budget: the total may be at most this (finite, `>= 0`).
    pub budget: f64,
    /// The unit the cost is counted in (`None`: 1, and the cost must take integer values). Step costs that
    /// are not multiples of it are rounded up to one (conservative: the guarantee holds for the true costs).
    #[serde(default)]
    pub resolution: Option<f64>,
}

/// `[[chance]]`: `P(total cost <= budget) >= min_probability`, the total taken up to the goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Chance {
    /// Its name in reports (default `<cost><=<budget>`, such as `length<=150`).
    pub name: String,
    /// The cost, its budget and resolution.
    pub budget: Within,
    /// The probability the total must stay within the budget with, in `[0, 1]` (1: surely, decided on the
    /// product's graph as for a sure spec).
    pub min_probability: f64,
}

/// The three ways to write a spec.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SpecForm {
    /// Standard regex syntax over region letters: `(A|B|C)*D(D|C)*`.
    Regex(String),
    /// The paper's formal-language syntax over region letters, `+` is union: `(A+B+C)*D(D+C)*`.
    Language(String),
    /// LTL on the finite word (LTLf) over label names: `(A | B | C) U (D & G (D | C))`.
    Ltl(String),
}

impl SpecForm {
    /// The formula's text.
    pub fn text(&self) -> &str {
        match self {
            SpecForm::Regex(t) | SpecForm::Language(t) | SpecForm::Ltl(t) => t,
        }
    }

    /// The syntax's name as in the experiment file: `regex`, `language` or `ltl`.
    pub fn syntax(&self) -> &'static str {
        match self {
            SpecForm::Regex(_) => "regex",
            SpecForm::Language(_) => "language",
            SpecForm::Ltl(_) => "ltl",
        }
    }
}

impl Spec {
    /// A spec named `name`.
    pub fn new(name: &str, form: SpecForm, min_probability: f64) -> Self {
        Spec { name: name.to_string(), form, min_probability, within: None }
    }

    /// This spec, to hold with the total of `cost` at most `budget` (counted in units of 1: the cost must take
    /// integer values).
    pub fn within(mut self, cost: &str, budget: f64) -> Self {
        self.within = Some(Within { cost: cost.to_string(), budget, resolution: None });
        self
    }
}

/// The objective: minimise or maximise the expected total of one cost.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Objective {
    /// Minimise this cost (the usual case: risk, length).
    Minimize(String),
    /// Maximise it (unbounded if a positive-cost cycle can repeat).
    Maximize(String),
}

impl Objective {
    /// The cost's name.
    pub fn cost(&self) -> &str {
        match self {
            Objective::Minimize(c) | Objective::Maximize(c) => c,
        }
    }

    /// Minimise or maximise.
    pub fn sense(&self) -> lp_solver::Sense {
        match self {
            Objective::Minimize(_) => lp_solver::Sense::Minimize,
            Objective::Maximize(_) => lp_solver::Sense::Maximize,
        }
    }
}

/// `[[bound]]`: `E[sum cost] <= max`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bound {
    /// The cost's name (a reward model of the DRN file; `risk` or `length` in a terrain world).
    pub cost: String,
    /// The bound (finite).
    pub max: f64,
}

/// `[prune] mode`.
#[derive(Debug, Deserialize, serde::Serialize, schemars::JsonSchema, Default, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PruneMode {
    /// Exact pruning of the reachable product (the optimum is unchanged).
    #[default]
    Exact,
    /// The paper's rule on the reachable product (can change the optimum).
    Paper,
    /// No pruning: the LP over the full product.
    None,
}

impl PruneMode {
    /// Its name in the file and the report.
    pub fn name(self) -> &'static str {
        match self {
            PruneMode::Exact => "exact",
            PruneMode::Paper => "paper",
            PruneMode::None => "none",
        }
    }
}

/// `solver.method`.
#[derive(Debug, Deserialize, serde::Serialize, schemars::JsonSchema, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The LP (clarabel), the exact reference.
    Lp,
    /// Column generation priced by value iteration (minimisation only).
    Decomposition,
    /// The decomposition when minimising an LP of more than 5,000 variables, the LP otherwise.
    #[default]
    Auto,
}

impl Method {
    /// Its name: `lp`, `decomposition` or `auto`.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Lp => "lp",
            Method::Decomposition => "decomposition",
            Method::Auto => "auto",
        }
    }

    /// `lp`, `decomposition` or `auto`.
    pub fn parse(s: &str) -> Option<Method> {
        match s {
            "lp" => Some(Method::Lp),
            "decomposition" => Some(Method::Decomposition),
            "auto" => Some(Method::Auto),
            _ => None,
        }
    }
}

/// `[solver]`.
#[derive(Debug, Deserialize, Clone, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// The algorithm.
    pub method: Method,
    /// Interior-point tolerance (gap and feasibility) of the LP, in (0, 1).
    pub tolerance: f64,
    /// Interior-point iterations (LP) or column-generation iterations (decomposition), >= 1.
    pub max_iter: u32,
    /// Decomposition: stop at this relative gap to the certified lower bound, in (0, 1).
    pub gap_tolerance: f64,
    /// Decomposition: the most Gauss-Seidel sweeps of one value iteration or occupation solve, >= 1.
    pub max_sweeps: usize,
    /// The certificate flags a relative gap or bound violation above this, in (0, 1).
    pub certificate_tolerance: f64,
    /// Print the solver's log.
    pub verbose: bool,
}

impl Default for SolverSettings {
    fn default() -> Self {
        let lp = lp_solver::LpSettings::default();
        SolverSettings {
            method: Method::Auto,
            tolerance: lp.tol,
            max_iter: lp.max_iter,
            gap_tolerance: lp.gap_tolerance,
            max_sweeps: lp.max_sweeps,
            certificate_tolerance: 1e-6,
            verbose: false,
        }
    }
}

impl SolverSettings {
    /// The solver crate's settings.
    pub fn lp_settings(&self) -> lp_solver::LpSettings {
        lp_solver::LpSettings {
            tol: self.tolerance,
            max_iter: self.max_iter,
            verbose: self.verbose,
            method: match self.method {
                Method::Lp => lp_solver::Method::Lp,
                Method::Decomposition => lp_solver::Method::Decomposition,
                Method::Auto => lp_solver::Method::Auto,
            },
            gap_tolerance: self.gap_tolerance,
            max_sweeps: self.max_sweeps,
            ..lp_solver::LpSettings::default()
        }
    }
}

/// `[simulation]`.
#[derive(Debug, Deserialize, Clone, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSettings {
    /// Number of trajectories (0 skips the simulation).
    pub trajectories: usize,
    /// Seed of the whole run (each trajectory derives its own from it).
    pub seed: u64,
    /// Step cap per trajectory, >= 1.
    pub max_steps: usize,
    /// How many trajectories to keep in the report.
    pub keep_paths: usize,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        SimulationSettings { trajectories: 1000, seed: 1, max_steps: 1_000_000, keep_paths: 5 }
    }
}

/// `[figures]`.
#[derive(Debug, Deserialize, Clone, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FigureSettings {
    /// Draw the terrain, risk, region and trajectory pictures (terrain worlds only).
    pub enabled: bool,
    /// Trajectories drawn in the trajectory picture.
    pub trajectories: usize,
}

impl Default for FigureSettings {
    fn default() -> Self {
        FigureSettings { enabled: true, trajectories: 5 }
    }
}

/// `[terrain]`: a grid world over an elevation map, GeoTIFF or ESRI ASCII grid (see `terrain::build_world`).
///
/// Places (`start`, `goal`, regions) are either cells of the FINAL grid, after `window` and `size` (row 0
/// north, column 0 west; ranges half-open: `rows = [10, 20]` is rows 10 to 19), or in the map's coordinates
/// (`x` easting or longitude, `y` northing or latitude): a point is the cell that contains it, a range
/// `x = [x0, x1], y = [y0, y1]` the cells whose centres it contains (bounds included).
#[derive(Debug, Deserialize, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TerrainConfig {
    /// The elevation map (a GeoTIFF or an `.asc`, told apart by its first bytes); relative to the experiment
    /// file in the file, resolved on load.
    pub map: PathBuf,
    /// A window of the map, in the map's cells, before resampling (default: the whole map).
    pub window: Option<WindowConfig>,
    /// Resample the (windowed) map to this many rows and columns (block mean to shrink, bilinear to grow).
    pub size: Option<SizeConfig>,
    /// The start: a cell or a point.
    pub start: PlaceConfig,
    /// The goal: a cell, a rectangle of cells, a point or a range of map coordinates.
    pub goal: GoalConfig,
    /// The letter of cells in no region.
    #[serde(default = "default_region")]
    pub default_region: char,
    /// A raster of integer region codes (GeoTIFF or `.asc`, same size as the final grid); resolved on load.
    pub label_raster: Option<PathBuf>,
    /// The letter of each raster code, e.g. `{ 1 = "B", 2 = "C" }`.
    #[serde(default)]
    pub label_codes: std::collections::BTreeMap<String, char>,
    /// Region polygons from a GeoJSON file, in the map's coordinates: each labels the cells whose centres it
    /// contains (above the raster, below the rectangles; a later polygon wins where they overlap).
    pub regions_geojson: Option<GeoJsonRegions>,
    /// Region rectangles; a later one wins where they overlap.
    #[serde(default)]
    pub region: Vec<RegionConfig>,
    /// The risk model.
    #[serde(default)]
    pub risk: RiskConfig,
}

/// `terrain.regions_geojson = { path = "regions.geojson", property = "letter" }`.
#[derive(Debug, Deserialize, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GeoJsonRegions {
    /// The GeoJSON file (a FeatureCollection of Polygon and MultiPolygon features); relative to the experiment
    /// file in the file, resolved on load.
    pub path: PathBuf,
    /// The feature property that holds each polygon's region letter (default `letter`).
    #[serde(default = "default_letter_property")]
    pub property: String,
}

fn default_letter_property() -> String {
    "letter".into()
}

fn default_region() -> char {
    'A'
}

/// A window of the map.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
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
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct SizeConfig {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
}

/// A cell.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct CellConfig {
    /// Row (0 = north).
    pub row: usize,
    /// Column (0 = west).
    pub col: usize,
}

/// A point in the map's coordinates (the map's CRS: easting and northing, or longitude and latitude).
#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointConfig {
    /// Easting (or longitude).
    pub x: f64,
    /// Northing (or latitude).
    pub y: f64,
}

/// A place: a cell `{ row, col }` or a point `{ x, y }` in map coordinates (the cell that contains it).
#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(try_from = "PlaceTable")]
pub enum PlaceConfig {
    /// A cell of the final grid.
    Cell(CellConfig),
    /// A point in the map's coordinates.
    Point(PointConfig),
}

/// A range of map coordinates, `x = [x0, x1], y = [y0, y1]`: the cells whose centres it contains (bounds
/// included).
#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AreaConfig {
    /// `[west, east]` (eastings or longitudes).
    pub x: [f64; 2],
    /// `[south, north]` (northings or latitudes).
    pub y: [f64; 2],
}

/// The goal: a cell `{ row, col }`, a rectangle `{ rows = [a, b], cols = [c, d] }`, a point `{ x, y }` or a
/// range of map coordinates `{ x = [x0, x1], y = [y0, y1] }`.
#[derive(Debug, Deserialize, Clone, PartialEq)]
#[serde(try_from = "PlaceTable")]
pub enum GoalConfig {
    /// One cell.
    Cell(CellConfig),
    /// A rectangle.
    Rect(RectConfig),
    /// The cell that contains a point in map coordinates.
    Point(PointConfig),
    /// The cells whose centres a range of map coordinates contains.
    Area(AreaConfig),
}

/// A coordinate as written: one number, or a `[low, high]` range.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(untagged)]
enum Coordinate {
    One(f64),
    Range([f64; 2]),
}

/// The table of a place as written (`start`, `goal`): which keys it has decides what it is.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlaceTable {
    row: Option<usize>,
    col: Option<usize>,
    rows: Option<[usize; 2]>,
    cols: Option<[usize; 2]>,
    x: Option<Coordinate>,
    y: Option<Coordinate>,
}

const GOAL_SHAPES: &str = "expected { row, col } (a cell), { rows = [a, b], cols = [c, d] } (a rectangle of cells), \
                           { x, y } (a point in map coordinates) or { x = [x0, x1], y = [y0, y1] } (a range of them)";

impl TryFrom<PlaceTable> for GoalConfig {
    type Error = String;
    fn try_from(t: PlaceTable) -> Result<Self, String> {
        use Coordinate::{One, Range};
        match t {
            PlaceTable { row: Some(row), col: Some(col), rows: None, cols: None, x: None, y: None } => {
                Ok(GoalConfig::Cell(CellConfig { row, col }))
            }
            PlaceTable { row: None, col: None, rows: Some(rows), cols: Some(cols), x: None, y: None } => {
                Ok(GoalConfig::Rect(RectConfig { rows, cols }))
            }
            PlaceTable { row: None, col: None, rows: None, cols: None, x: Some(One(x)), y: Some(One(y)) } => {
                Ok(GoalConfig::Point(PointConfig { x, y }))
            }
            PlaceTable { row: None, col: None, rows: None, cols: None, x: Some(Range(x)), y: Some(Range(y)) } => {
                Ok(GoalConfig::Area(AreaConfig { x, y }))
            }
            _ => Err(GOAL_SHAPES.into()),
        }
    }
}

impl TryFrom<PlaceTable> for PlaceConfig {
    type Error = String;
    fn try_from(t: PlaceTable) -> Result<Self, String> {
        let shapes = "expected { row, col } (a cell) or { x, y } (a point in map coordinates)";
        match GoalConfig::try_from(t) {
            Ok(GoalConfig::Cell(c)) => Ok(PlaceConfig::Cell(c)),
            Ok(GoalConfig::Point(p)) => Ok(PlaceConfig::Point(p)),
            _ => Err(shapes.into()),
        }
    }
}

/// A rectangle of cells, half-open ranges.
#[derive(Debug, Deserialize, Clone, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct RectConfig {
    /// `[first row, last row + 1]`.
    pub rows: [usize; 2],
    /// `[first column, last column + 1]`.
    pub cols: [usize; 2],
}

/// A labelled rectangle: of cells (`rows` and `cols`) or of map coordinates (`x` and `y`, the cells whose
/// centres it contains).
#[derive(Debug, Deserialize, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RegionConfig {
    /// The region letter.
    pub letter: char,
    /// `[first row, last row + 1]`.
    pub rows: Option<[usize; 2]>,
    /// `[first column, last column + 1]`.
    pub cols: Option<[usize; 2]>,
    /// `[west, east]` in map coordinates.
    pub x: Option<[f64; 2]>,
    /// `[south, north]` in map coordinates.
    pub y: Option<[f64; 2]>,
}

/// `[terrain.risk]`: p_fail = min(p_max, p_min + gain * |elevation difference| / cell length), risk cost =
/// risk_scale * p_fail.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RiskConfig {
    /// Failure probability on flat ground.
    pub p_min: f64,
    /// Added failure probability per unit of slope.
    pub gain: f64,
    /// Largest failure probability.
    pub p_max: f64,
    /// Risk cost per unit of failure probability.
    pub risk_scale: f64,
}

impl Default for RiskConfig {
    fn default() -> Self {
        let d = terrain::RiskModel::default();
        RiskConfig { p_min: d.p_min, gain: d.gain, p_max: d.p_max, risk_scale: d.risk_scale }
    }
}

// ---- the file's shape --------------------------------------------------------------------------------------

/// The TOML file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentFile {
    model: Option<DrnTable>,
    terrain: Option<TerrainConfig>,
    spec: OneOrMany<SpecTable>,
    objective: ObjectiveTable,
    #[serde(default)]
    bound: Vec<Bound>,
    #[serde(default)]
    chance: Vec<ChanceTable>,
    #[serde(default)]
    prune: PruneTable,
    #[serde(default)]
    solver: SolverSettings,
    #[serde(default)]
    simulation: SimulationSettings,
    #[serde(default)]
    figures: FigureSettings,
    tradeoff: Option<TradeoffSettings>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DrnTable {
    drn: PathBuf,
    #[serde(default = "default_goal_label")]
    goal_label: String,
}

fn default_goal_label() -> String {
    "goal".into()
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecTable {
    regex: Option<String>,
    language: Option<String>,
    ltl: Option<String>,
    min_probability: f64,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    within: Option<Within>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ChanceTable {
    cost: String,
    budget: f64,
    min_probability: f64,
    #[serde(default)]
    resolution: Option<f64>,
    #[serde(default)]
    name: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectiveTable {
    minimize: Option<String>,
    maximize: Option<String>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct PruneTable {
    #[serde(default)]
    mode: PruneMode,
}

/// `[spec]` (one table) or `[[spec]]` (an array of tables).
#[derive(Debug)]
struct OneOrMany<T>(Vec<T>);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for OneOrMany<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for V<T> {
            type Value = OneOrMany<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a [spec] table or [[spec]] tables")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
                Ok(OneOrMany(vec![T::deserialize(serde::de::value::MapAccessDeserializer::new(map))?]))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
                let many = Vec::<T>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq))?;
                if many.is_empty() {
                    return Err(serde::de::Error::custom("expected at least one [[spec]] table"));
                }
                Ok(OneOrMany(many))
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

impl ExperimentFile {
    /// The experiment of these tables: relative paths resolved against the folder of `path` (the file they
    /// were read from, `None` for tables from elsewhere), the model from the tables or `given`, checked.
    fn into_experiment(self, path: Option<&Path>, given: Option<ModelSource>) -> Result<Experiment, Error> {
        let raw = self;
        let file = path.map_or_else(|| "<experiment>".to_string(), |p| p.display().to_string());
        let field =
            |f: &str, m: &str| Error::Field { file: file.clone(), field: f.to_string(), message: m.to_string() };
        let base = path.and_then(Path::parent).unwrap_or(Path::new(""));
        let model = match (raw.model, raw.terrain, given) {
            (Some(_), _, Some(_)) | (_, Some(_), Some(_)) => {
                return Err(field("model", "the model is given apart: give no `[model]` or `[terrain]` table"));
            }
            (None, None, Some(given)) => given,
            (Some(_), Some(_), None) => {
                return Err(field("model", "give either `[model]` (a DRN file) or `[terrain]`, not both"));
            }
            (None, None, None) => {
                return Err(field("model", "expected a `[model]` table (drn = \"FILE\") or a `[terrain]` table"));
            }
            (Some(m), None, None) => ModelSource::Drn { path: base.join(m.drn), goal_label: m.goal_label },
            (None, Some(mut t), None) => {
                t.map = base.join(&t.map);
                t.label_raster = t.label_raster.map(|r| base.join(r));
                if let Some(g) = &mut t.regions_geojson {
                    g.path = base.join(&g.path);
                }
                ModelSource::Terrain(Box::new(t))
            }
        };
        let many = raw.spec.0.len() > 1;
        let mut specs = Vec::with_capacity(raw.spec.0.len());
        for (i, s) in raw.spec.0.into_iter().enumerate() {
            let at = if many { format!("spec[{i}]") } else { "spec".to_string() };
            let form = match (s.regex, s.language, s.ltl) {
                (Some(r), None, None) => SpecForm::Regex(r),
                (None, Some(l), None) => SpecForm::Language(l),
                (None, None, Some(l)) => SpecForm::Ltl(l),
                (None, None, None) => {
                    return Err(field(&at, "expected `regex = \"...\"`, `language = \"...\"` or `ltl = \"...\"`"));
                }
                _ => return Err(field(&at, "give only one of `regex`, `language` and `ltl`")),
            };
            let name = s
                .name
                .filter(|n| !n.is_empty())
                .unwrap_or_else(|| if many { format!("spec{}", i + 1) } else { "spec".to_string() });
            specs.push(Spec { name, form, min_probability: s.min_probability, within: s.within });
        }
        let objective = match (raw.objective.minimize, raw.objective.maximize) {
            (Some(_), Some(_)) => return Err(field("objective", "give either `minimize` or `maximize`, not both")),
            (None, None) => return Err(field("objective", "expected `minimize = \"COST\"` or `maximize = \"COST\"`")),
            (Some(c), None) => Objective::Minimize(c),
            (None, Some(c)) => Objective::Maximize(c),
        };
        let chance = raw
            .chance
            .into_iter()
            .map(|c| Chance {
                name: c.name.filter(|n| !n.is_empty()).unwrap_or_else(|| format!("{}<={}", c.cost, c.budget)),
                budget: Within { cost: c.cost, budget: c.budget, resolution: c.resolution },
                min_probability: c.min_probability,
            })
            .collect();
        let exp = Experiment {
            file: path.map(Path::to_path_buf),
            file_hash: None,
            model,
            specs,
            objective,
            bounds: raw.bound,
            chance,
            prune: raw.prune.mode,
            solver: raw.solver,
            simulation: raw.simulation,
            figures: raw.figures,
            tradeoff: raw.tradeoff,
        };
        exp.check()?;
        Ok(exp)
    }
}

/// An experiment with its model, read from any serde format (TOML, JSON, a Python dict): the tables of the
/// experiment file, paths taken as written (relative to the working folder), checked as
/// [`Experiment::load`] checks a file.
impl<'de> Deserialize<'de> for Experiment {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Experiment, D::Error> {
        let raw = ExperimentFile::deserialize(d)?;
        raw.into_experiment(None, None).map_err(serde::de::Error::custom)
    }
}

/// Checks a budget (`at` its field, such as `chance[0]`): a finite budget `>= 0`, a finite resolution `> 0`, at
/// most [`MAX_BUDGET_UNITS`] units. The error is the field and the message.
fn check_budget(w: &Within, at: &str) -> Result<(), (String, String)> {
    if !(w.budget.is_finite() && w.budget >= 0.0) {
        return Err((format!("{at}.budget"), format!("{} is not a finite number >= 0", w.budget)));
    }
    let r = w.resolution.unwrap_or(1.0);
    if !(r.is_finite() && r > 0.0) {
        return Err((format!("{at}.resolution"), format!("{r} is not a finite number > 0")));
    }
    let units = (w.budget / r).floor();
    if units.is_nan() || units > MAX_BUDGET_UNITS {
        return Err((
            format!("{at}.budget"),
            format!(
                "{} is {units} units of {r}, more than the limit of {MAX_BUDGET_UNITS} (each unit is a value of the \
                 budget counter in the product's memory); give a coarser `resolution`",
                w.budget
            ),
        ));
    }
    Ok(())
}

/// A stable 64-bit FNV-1a hash of `bytes`, written as `fnv1a64:` and 16 hex digits.
pub fn content_hash(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3);
    }
    format!("fnv1a64:{h:016x}")
}

/// Reads a text file of at most `limit` bytes, refusing what is not a regular file (a device, a fifo, a
/// folder) before reading it.
///
/// # Errors
/// [`Error::Read`] naming the file.
pub fn read_text(path: &Path, limit: u64) -> Result<String, Error> {
    let err = |source| Error::Read { file: path.display().to_string(), source };
    let bytes = lcmdp::files::read_bounded(path, limit).map_err(err)?;
    String::from_utf8(bytes).map_err(|_| err(std::io::Error::new(std::io::ErrorKind::InvalidData, "not valid UTF-8")))
}

impl Experiment {
    /// An experiment over `model` with `objective`, no spec and no bound yet, default settings.
    pub fn new(model: ModelSource, objective: Objective) -> Self {
        Experiment {
            file: None,
            file_hash: None,
            model,
            specs: Vec::new(),
            objective,
            bounds: Vec::new(),
            chance: Vec::new(),
            prune: PruneMode::default(),
            solver: SolverSettings::default(),
            simulation: SimulationSettings::default(),
            figures: FigureSettings::default(),
            tradeoff: None,
        }
    }

    /// Adds a spec.
    pub fn with_spec(mut self, spec: Spec) -> Self {
        self.specs.push(spec);
        self
    }

    /// Adds a bound `E[cost] <= max`.
    pub fn with_bound(mut self, cost: &str, max: f64) -> Self {
        self.bounds.push(Bound { cost: cost.to_string(), max });
        self
    }

    /// Adds a chance bound `P(total cost <= budget) >= min_probability`, named `<cost><=<budget>`, the cost
    /// counted in units of 1 (it must take integer values).
    pub fn with_chance(mut self, cost: &str, budget: f64, min_probability: f64) -> Self {
        self.chance.push(Chance {
            name: format!("{cost}<={budget}"),
            budget: Within { cost: cost.to_string(), budget, resolution: None },
            min_probability,
        });
        self
    }

    /// The file name for messages: the experiment file, or `<experiment>` for one built in code.
    pub fn file_name(&self) -> String {
        self.file.as_ref().map_or_else(|| "<experiment>".to_string(), |f| f.display().to_string())
    }

    /// Reads and checks an experiment file. Errors are one line naming the file and the line or field.
    ///
    /// # Errors
    /// [`Error::Read`], [`Error::Syntax`] or [`Error::Field`].
    pub fn load(path: &Path) -> Result<Experiment, Error> {
        let text = read_text(path, MAX_EXPERIMENT_BYTES)?;
        Experiment::from_toml(&text, path)
    }

    /// Parses and checks experiment text that was read from `path` (relative paths in it are resolved
    /// against the folder of `path`).
    ///
    /// # Errors
    /// [`Error::Syntax`] or [`Error::Field`].
    pub fn from_toml(text: &str, path: &Path) -> Result<Experiment, Error> {
        let raw: ExperimentFile = toml::from_str(text).map_err(|e| Error::Syntax {
            file: path.display().to_string(),
            line: e.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1),
            message: e.message().trim().replace('\n', " "),
        })?;
        let mut exp = raw.into_experiment(Some(path), None)?;
        exp.file_hash = Some(content_hash(text.as_bytes()));
        Ok(exp)
    }

    /// The tables of an experiment without its model (no `[model]`, no `[terrain]`), read from any serde
    /// format (a Python dict, JSON, TOML), over `model` given apart. Paths in the tables are taken as written.
    ///
    /// # Errors
    /// The format's error; the planner's checks' messages ([`Experiment::check`]) as its custom errors.
    pub fn deserialize_with_model<'de, D: serde::Deserializer<'de>>(
        d: D,
        model: ModelSource,
    ) -> Result<Experiment, D::Error> {
        let raw = ExperimentFile::deserialize(d)?;
        raw.into_experiment(None, Some(model)).map_err(serde::de::Error::custom)
    }

    /// Checks the values an experiment built in code or read from a file must satisfy: at least one spec,
    /// distinct spec names, probabilities in `[0, 1]`, finite bounds, at most one bound per cost, solver and
    /// simulation settings in range.
    ///
    /// # Errors
    /// [`Error::Field`] naming the field.
    pub fn check(&self) -> Result<(), Error> {
        let field = |f: &str, m: String| Err(Error::Field { file: self.file_name(), field: f.to_string(), message: m });
        if self.specs.is_empty() {
            return field("spec", "expected at least one spec".into());
        }
        let many = self.specs.len() > 1;
        let mut names = std::collections::HashSet::new();
        for (i, spec) in self.specs.iter().enumerate() {
            let at = if many { format!("spec[{i}]") } else { "spec".to_string() };
            if !(0.0..=1.0).contains(&spec.min_probability) {
                return field(
                    &format!("{at}.min_probability"),
                    format!("{} is not a probability in [0, 1]", spec.min_probability),
                );
            }
            if spec.name.is_empty() {
                return field(&format!("{at}.name"), "expected a non-empty name".into());
            }
            if !names.insert(spec.name.as_str()) {
                return field(
                    &format!("{at}.name"),
                    format!("'{}' names two specs; names must be distinct", spec.name),
                );
            }
            if let Some(w) = &spec.within {
                check_budget(w, &format!("{at}.within")).or_else(|(f, m)| field(&f, m))?;
            }
        }
        for (i, c) in self.chance.iter().enumerate() {
            let at = format!("chance[{i}]");
            if !(0.0..=1.0).contains(&c.min_probability) {
                return field(
                    &format!("{at}.min_probability"),
                    format!("{} is not a probability in [0, 1]", c.min_probability),
                );
            }
            check_budget(&c.budget, &at).or_else(|(f, m)| field(&f, m))?;
            if c.name.is_empty() {
                return field(&format!("{at}.name"), "expected a non-empty name".into());
            }
            if !names.insert(c.name.as_str()) {
                return field(
                    &format!("{at}.name"),
                    format!("'{}' names two specs or chance bounds; names must be distinct", c.name),
                );
            }
        }
        for (i, b) in self.bounds.iter().enumerate() {
            if !b.max.is_finite() {
                return field(&format!("bound[{i}].max"), format!("{} is not a finite number", b.max));
            }
            if let Some(j) = self.bounds[..i].iter().position(|o| o.cost == b.cost) {
                return field(
                    &format!("bound[{i}].cost"),
                    format!("'{}' is already bounded by bound[{j}]; give one bound per cost (the tighter one)", b.cost),
                );
            }
        }
        let s = &self.solver;
        for (name, v) in [
            ("solver.tolerance", s.tolerance),
            ("solver.gap_tolerance", s.gap_tolerance),
            ("solver.certificate_tolerance", s.certificate_tolerance),
        ] {
            if !(v > 0.0 && v < 1.0) {
                return field(name, format!("{v} is not in (0, 1)"));
            }
        }
        if s.max_iter == 0 {
            return field("solver.max_iter", "expected a number >= 1".into());
        }
        if s.max_sweeps == 0 {
            return field("solver.max_sweeps", "expected a number >= 1".into());
        }
        if self.simulation.trajectories > MAX_TRAJECTORIES {
            return field(
                "simulation.trajectories",
                format!("{} is more than the limit of {MAX_TRAJECTORIES}", self.simulation.trajectories),
            );
        }
        if let ModelSource::Terrain(t) = &self.model {
            for (name, size) in [
                ("terrain.size", t.size.map(|s| (s.rows, s.cols))),
                ("terrain.window", t.window.map(|w| (w.rows, w.cols))),
            ] {
                if let Some((r, c)) = size
                    && r.checked_mul(c).is_none_or(|n| n > MAX_GRID_CELLS)
                {
                    return field(name, format!("{r} x {c} cells is more than the limit of {MAX_GRID_CELLS} cells"));
                }
            }
        }
        if self.simulation.max_steps == 0 {
            return field("simulation.max_steps", "expected a number >= 1".into());
        }
        if self.tradeoff.is_some() {
            self.study(&StudyFlags::default())?;
        }
        Ok(())
    }

    /// The names a [`Parameter`] of this experiment resolves against (its bounded costs and its specs), given
    /// to `f`.
    pub fn with_names<T>(&self, f: impl FnOnce(Names<'_>) -> T) -> T {
        let bounds: Vec<&str> = self.bounds.iter().map(|b| b.cost.as_str()).collect();
        let specs: Vec<&str> = self.specs.iter().map(|s| s.name.as_str()).collect();
        let chance: Vec<&str> = self.chance.iter().map(|c| c.name.as_str()).collect();
        f(Names { bounds: &bounds, specs: &specs, chance: &chance })
    }

    /// Which bound or spec of this experiment `p` is.
    ///
    /// # Errors
    /// A one-line message naming what there is instead.
    pub fn slot(&self, p: &Parameter) -> Result<Slot, String> {
        self.with_names(|names| p.resolve(names))
    }

    /// The experiment's value of a right-hand side (`slot` from [`Experiment::slot`]).
    ///
    /// # Panics
    /// If `slot` is not one of this experiment's.
    pub fn value(&self, slot: Slot) -> f64 {
        match slot {
            Slot::Bound(i) => self.bounds[i].max,
            Slot::Spec(j) => self.specs[j].min_probability,
            Slot::Chance(k) => self.chance[k].min_probability,
            Slot::ChanceBudget(k) => self.chance[k].budget.budget,
        }
    }

    /// Moves a right-hand side of the experiment as written (`slot` from [`Experiment::slot`]); a
    /// [`crate::Task`] moves its own with [`crate::Task::set`].
    ///
    /// # Panics
    /// If `slot` is not one of this experiment's.
    pub fn set_value(&mut self, slot: Slot, x: f64) {
        match slot {
            Slot::Bound(i) => self.bounds[i].max = x,
            Slot::Spec(j) => self.specs[j].min_probability = x,
            Slot::Chance(k) => self.chance[k].min_probability = x,
            Slot::ChanceBudget(k) => self.chance[k].budget.budget = x,
        }
    }

    /// The trade-off study: the `[tradeoff]` table with `flags` over it, checked ([`Study::new`]).
    ///
    /// # Errors
    /// [`Error::Field`] naming the flag or the table's field.
    pub fn study(&self, flags: &StudyFlags) -> Result<Study, Error> {
        let file = self.file_name();
        self.with_names(|names| Study::new(self.tradeoff.as_ref(), flags, names, &file))
    }
}
