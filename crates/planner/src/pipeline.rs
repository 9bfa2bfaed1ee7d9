//! The pipeline, stage by stage: model -> automata -> product -> prune -> solve -> evaluate and certify ->
//! simulate. [`Pipeline::run`] chains them into a [`Plan`]; each stage is also callable on its own.

use std::time::Instant;

use lcmdp::{Lcmdp, Policy};
use lp_solver::{LpProblem, LpSettings, LpSolution, LpStatus, WarmStart};
use product::{Product, ProductMode, SpecAutomaton};
use prune::Pruned;
use rayon::prelude::*;
use sim::{Evaluation, SimConfig, SimResult};
use terrain::{Cell, Grid, LabelRaster, Layout, Rect, Region, Regions, RiskModel, WorldConfig};

use crate::attempts::{Attempt, Certified, Outcome};
use crate::experiment::{GoalConfig, ModelSource, PlaceConfig, PruneMode};
use crate::task::sure_out_of_reach;
use crate::{Certificate, Error, Experiment, Observer, Silent, Stage, Task};

/// Seconds spent in each stage (0 for stages that did not run); `timings` in report.json.
#[derive(Debug, Default, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Timings {
    /// Reading or building the model.
    pub model: f64,
    /// Building the DFAs.
    pub automata: f64,
    /// Building the product.
    pub product: f64,
    /// Pruning.
    pub prune: f64,
    /// Assembling and solving the LP.
    pub solve: f64,
    /// Exact evaluation of the policy and its certificate.
    pub evaluation: f64,
    /// Monte Carlo simulation.
    pub simulation: f64,
}

impl Timings {
    /// The seconds of one stage.
    pub fn get(&self, stage: Stage) -> f64 {
        let mut t = *self;
        *t.slot(stage)
    }

    fn add(&mut self, stage: Stage, seconds: f64) {
        *self.slot(stage) += seconds;
    }

    fn slot(&mut self, stage: Stage) -> &mut f64 {
        match stage {
            Stage::Model => &mut self.model,
            Stage::Automata => &mut self.automata,
            Stage::Product => &mut self.product,
            Stage::Prune => &mut self.prune,
            Stage::Solve => &mut self.solve,
            Stage::Evaluate => &mut self.evaluation,
            Stage::Simulate => &mut self.simulation,
        }
    }
}

/// The model stage's output: the model and, for a terrain world, its grid layout.
#[derive(Debug, Clone)]
pub struct Model {
    /// The model.
    pub model: Lcmdp,
    /// For terrain worlds: the maps between cells and states, the terrain, the risk map.
    pub layout: Option<Layout>,
    /// Where the model came from, for messages: the DRN file, the map, or `<model>`.
    pub file: String,
}

/// What rounding a counter's costs up can cost (issue 25): the optimum of the true (real-valued) chance bounds
/// lies between the optimum with costs rounded down and the returned policy's objective (costs rounded up).
#[derive(Debug, Clone, PartialEq)]
pub struct Rounding {
    /// The relaxation's solve status.
    pub status: LpStatus,
    /// The objective of the relaxation's policy, evaluated exactly (`None` unless it solved).
    pub rounded_down_objective: Option<f64>,
    /// The relaxation's certified bound on its optimum: lower when minimising, upper when maximising.
    pub bound: Option<f64>,
    /// How much better the true optimum can be than the returned policy: `objective - bound` when minimising,
    /// `bound - objective` when maximising, at least 0.
    pub gap: Option<f64>,
}

/// Everything a run produced: the typed answer of [`Pipeline::run`] (and [`crate::plan`]).
#[derive(Debug)]
pub struct Plan {
    /// The problem that was planned, resolved against the model (with the specs' DFAs).
    pub task: Task,
    /// The model and its layout.
    pub model: Model,
    /// The product of the model with the DFAs.
    pub product: Product,
    /// What pruning kept.
    pub pruned: Pruned,
    /// The solver's answer (status, values, duals, policy on the product, diagnosis).
    pub solution: LpSolution,
    /// The exact evaluation of the policy (when the solver gave one).
    pub evaluation: Option<Evaluation>,
    /// What proves the answer right (with the evaluation).
    pub certificate: Option<Certificate>,
    /// Every solve tried, in order ([`Pipeline::solve_certified`]); the answer above is the first certified one,
    /// or the best.
    pub attempts: Vec<Attempt>,
    /// The Monte Carlo simulation on the original model (with a policy and `simulation.trajectories > 0`).
    pub simulation: Option<SimResult>,
    /// Per bounded cost (every expectation bound, by cost name, then every chance bound, by its name): its tail
    /// under the returned policy ([`crate::tail::tail`]); empty without an optimal policy.
    pub tails: Vec<(String, crate::tail::TailReport)>,
    /// What rounding the counters' costs up can cost: the certified bound of the same task with the costs
    /// rounded down ([`Task::rounded_down`]); `None` when no counter rounds or the plan is not certified.
    pub rounding: Option<Rounding>,
    /// Seconds per stage.
    pub timings: Timings,
}

impl Plan {
    /// The optimal policy on the product, when the solve was optimal.
    pub fn policy(&self) -> Option<&Policy> {
        self.solution.policy.as_ref().filter(|_| self.solution.status == LpStatus::Optimal)
    }

    /// Whether the solver proved optimality (see [`Plan::outcome`] for whether the answer is certified).
    pub fn is_optimal(&self) -> bool {
        self.solution.status == LpStatus::Optimal
    }

    /// How the plan ended: certified, uncertified, infeasible, unbounded or not solved.
    pub fn outcome(&self) -> Outcome {
        Outcome::of(&self.solution, self.certificate.as_ref())
    }

    /// The LP that was solved (for exporting it as MPS).
    pub fn lp_problem(&self) -> LpProblem<'_> {
        self.task.problem(&self.product, Some(&self.pruned.keep_choice))
    }
}

/// Plans `exp` silently: every stage, in order.
///
/// # Errors
/// Bad input ([`Error::is_input`]) or an internal failure. An infeasible problem is not an error.
pub fn plan(exp: &Experiment) -> Result<Plan, Error> {
    Pipeline::new().run(exp)
}

/// The stages of planning, with their timings and an observer. Each stage takes what it works on: the
/// experiment only to load the model and resolve the [`Task`], the task and the earlier stages' outputs after
/// that.
pub struct Pipeline<'a> {
    observer: &'a dyn Observer,
    /// Seconds per stage so far.
    pub timings: Timings,
}

impl std::fmt::Debug for Pipeline<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pipeline").field("timings", &self.timings).finish_non_exhaustive()
    }
}

impl Default for Pipeline<'_> {
    fn default() -> Self {
        Pipeline::new()
    }
}

impl<'a> Pipeline<'a> {
    /// A silent pipeline.
    pub fn new() -> Self {
        Pipeline { observer: &Silent, timings: Timings::default() }
    }

    /// A pipeline that tells `observer` about each stage.
    pub fn observed(observer: &'a dyn Observer) -> Self {
        Pipeline { observer, timings: Timings::default() }
    }

    fn stage<T>(&mut self, stage: Stage, what: &str, f: impl FnOnce() -> T) -> T {
        self.observer.started(stage, what);
        let t = Instant::now();
        let out = f();
        let seconds = t.elapsed().as_secs_f64();
        self.timings.add(stage, seconds);
        self.observer.finished(stage, seconds);
        out
    }

    /// Runs every stage on `exp`: model, task (automata), product and pruning (as `prune.mode` says), solve;
    /// then, when the solve is optimal, the exact evaluation with its certificate, and the simulation.
    ///
    /// # Errors
    /// See [`plan`].
    pub fn run(mut self, exp: &Experiment) -> Result<Plan, Error> {
        let model = self.model(exp)?;
        let task = self.resolve(exp, &model)?;
        let product = self.product(&model, &task, product_mode(task.prune_mode()))?;
        let pruned = self.prune(&product, &task, task.prune_mode());
        // The plans of a mixture are not evaluated here: the solver's values of them come from their occupation
        // measures (`LpSolution::plan_values`), and the report checks their mixture against this evaluation.
        let Certified { solution, evaluation, certificate, attempts, .. } =
            self.solve_certified(&task, &product, &pruned, None)?;
        let mut simulation = None;
        if let Some(policy) = solution.policy.as_ref().filter(|_| solution.status == LpStatus::Optimal)
            && task.simulation().trajectories > 0
        {
            simulation = Some(self.simulate(&task, &model, &product, policy)?);
        }
        let mut tails = Vec::new();
        if let Some(policy) = solution.policy.as_ref().filter(|_| solution.status == LpStatus::Optimal) {
            let totals = |k: lcmdp::CostId| simulation.as_ref().map(|s: &SimResult| s.totals[k.as_usize()].as_slice());
            let names = model.model.cost_names();
            let wanted: Vec<(String, lcmdp::CostId, f64)> = task
                .bounds()
                .iter()
                .map(|b| (b.name.clone(), b.bound.cost, b.bound.max))
                .chain(task.chance().iter().map(|c| {
                    let counter = &task.counters()[c.counter];
                    (c.name.clone(), counter.cost, counter.budget)
                }))
                .collect();
            tails = self.stage(Stage::Evaluate, "the tails of the bounded costs", || {
                wanted
                    .par_iter()
                    .map(|(name, cost, bound)| {
                        let t =
                            crate::tail::tail(&product, policy, *cost, &names[cost.as_usize()], *bound, totals(*cost));
                        (name.clone(), t)
                    })
                    .collect::<Vec<_>>()
            });
            // A chance bound's exceedance is its counter's complement, which the exact evaluation has already
            // (where the counter is exact: a rounded-up counter's complement only bounds it from above).
            let nb = task.bounds().len();
            for (i, c) in task.chance().iter().enumerate() {
                let exact = task.counters()[c.counter].rounded_choices == 0;
                if let (Some(e), Some((_, t)), true) = (&evaluation, tails.get_mut(nb + i), exact)
                    && t.exceeds.is_none()
                {
                    t.exceeds = Some((1.0 - e.reach_probabilities[task.chance_target(i)]).max(0.0));
                }
            }
        }
        let rounding = match (task.rounded_down(), &certificate) {
            (Some(down), Some(c)) if c.certified => Some(self.rounding(&model, &down, c.objective)?),
            _ => None,
        };
        Ok(Plan {
            task,
            model,
            product,
            pruned,
            solution,
            evaluation,
            certificate,
            attempts,
            simulation,
            tails,
            rounding,
            timings: self.timings,
        })
    }

    /// Solves `down` (the task with its counters' costs rounded down) for [`Plan::rounding`]; `objective` is the
    /// returned policy's exact objective.
    fn rounding(&mut self, model: &Model, down: &Task, objective: f64) -> Result<Rounding, Error> {
        let product = self.product(model, down, product_mode(down.prune_mode()))?;
        let pruned = self.prune(&product, down, down.prune_mode());
        let c = self.solve_certified(down, &product, &pruned, None)?;
        let minimize = down.sense() == lp_solver::Sense::Minimize;
        let status = c.solution.status;
        // The relaxation's certified bound on its optimum (none when it is infeasible: then so is the true
        // problem, which the returned policy contradicts, so that cannot happen here).
        let bound = c.certificate.as_ref().and_then(|cert| if minimize { cert.lower_bound } else { cert.upper_bound });
        let gap = bound.map(|b| if minimize { objective - b } else { b - objective }.max(0.0));
        Ok(Rounding { status, rounded_down_objective: c.certificate.map(|cert| cert.objective), bound, gap })
    }

    /// The model stage: checks the experiment ([`Experiment::check`]), reads the DRN file, builds the terrain
    /// world, or takes the given model; refuses a DRN or given model in which no policy reaches a goal surely.
    ///
    /// # Errors
    /// A value out of range; a malformed model, map or raster; a model that is not absorbing.
    pub fn model(&mut self, exp: &Experiment) -> Result<Model, Error> {
        exp.check()?;
        self.stage(Stage::Model, "reading the model", || {
            let (model, layout, file) = load_model(exp)?;
            // A terrain world is a connected grid whose moves all succeed or slip to a neighbour, so every policy
            // reaches the goal almost surely; a DRN file or a model built in code is checked.
            if layout.is_none() {
                check_absorbing(&model, &file)?;
            }
            Ok(Model { model, layout, file })
        })
    }

    /// The automata stage: [`Experiment::resolve`], which builds the DFA of every spec over the model's
    /// alphabet and resolves the costs.
    ///
    /// # Errors
    /// As [`Experiment::resolve`].
    pub fn resolve(&mut self, exp: &Experiment, model: &Model) -> Result<Task, Error> {
        self.stage(Stage::Automata, "building the automata", || exp.resolve(model))
    }

    /// The product stage.
    ///
    /// # Errors
    /// [`Error::Product`] when the product exceeds a size limit.
    pub fn product(&mut self, m: &Model, task: &Task, mode: ProductMode) -> Result<Product, Error> {
        let sizes: Vec<String> = task
            .automata()
            .map(|d| d.num_states().to_string())
            .chain(task.counters().iter().map(|c| format!("{} budget values", c.budget_units + 2)))
            .collect();
        let what = format!("building the product ({} x {} states)", m.model.num_states(), sizes.join(" x "));
        self.stage(Stage::Product, &what, || {
            let specs: Vec<SpecAutomaton> = task
                .specs()
                .iter()
                .map(|s| {
                    SpecAutomaton::new(s.dfa(), &m.model).map(|a| match s.within() {
                        Some(i) => a.within(i),
                        None => a,
                    })
                })
                .collect::<Result<_, _>>()
                .map_err(|e| Error::Internal { stage: Stage::Product, message: e.to_string() })?;
            let counters: Vec<_> = task.counters().iter().map(|c| c.counter()).collect();
            Ok(Product::build_with_counters(&m.model, &specs, &counters, mode)?)
        })
    }

    /// The pruning stage, with `mode` (the task's is [`Task::prune_mode`]), then the task's sure specs: only
    /// what a policy that meets them surely can use is kept ([`sure_pruning`]).
    pub fn prune(&mut self, product: &Product, task: &Task, mode: PruneMode) -> Pruned {
        let sure = task.sure();
        self.stage(Stage::Prune, "pruning", || sure_pruning(product, prune_base(product, mode), &sure))
    }

    /// The solve stage: the task's LP over the kept choices of `pruned`, warm started from and leaving its work
    /// in `warm` when given ([`lp_solver::solve_warm`]). A sure spec whose bound the LP still holds (no policy
    /// meets it surely: [`Task::problem`]) is proven infeasible without a solve.
    ///
    /// # Errors
    /// [`Error::Solver`] when the solver refuses the problem or the settings.
    pub fn solve(
        &mut self,
        task: &Task,
        product: &Product,
        pruned: &Pruned,
        settings: &LpSettings,
        warm: Option<&mut WarmStart>,
    ) -> Result<LpSolution, Error> {
        let problem = task.problem(product, Some(&pruned.keep_choice));
        if let Some(j) = sure_out_of_reach(&problem) {
            let mut d = lp_solver::Diagnosis::unreachable_surely(&problem, j);
            // The best achievable, as for a bound below 1: the largest probability the cost bounds allow.
            let mut only_costs = problem.clone();
            only_costs.reach.iter_mut().for_each(|r| r.min_probability = 0.0);
            let best = self.stage(Stage::Solve, "the largest probability of the sure spec", || {
                lp_solver::max_reach_probability(&only_costs, j, settings, &mut WarmStart::new())
            });
            if let Some(best) = best.ok().filter(|b| b.status == LpStatus::Optimal) {
                let p = best.probability.min(1.0);
                d.violations[0].best = p;
                d.max_reach_probability[j] = Some(p);
                let shown = if p > 0.999_999 {
                    format!("{p:.12} (below 1 by less than the solver's tolerance, but not 1)")
                } else {
                    format!("{p:.6}")
                };
                d.message.push_str(&format!("; the largest probability that the cost bounds allow is {shown}"));
            }
            return Ok(LpSolution::proven_infeasible(&problem, d));
        }
        self.solve_problem(task, &problem, settings, warm)
    }

    /// Solves an LP of the task as it is given (a trade-off's auxiliary LPs), with the task's file in messages.
    ///
    /// # Errors
    /// As [`Pipeline::solve`].
    pub fn solve_problem(
        &mut self,
        task: &Task,
        problem: &LpProblem<'_>,
        settings: &LpSettings,
        warm: Option<&mut WarmStart>,
    ) -> Result<LpSolution, Error> {
        let what = format!("solving (method {})", settings.method);
        let file = task.file_name();
        let observer = self.observer;
        let tell = |it: &lp_solver::Iteration| observer.solver_iteration(it);
        let solve =
            || lp_solver::solve_with(problem, settings, lp_solver::SolveOptions { warm, progress: Some(&tell) });
        self.stage(Stage::Solve, &what, solve).map_err(|source| match source {
            lp_solver::Error::DecompositionCannotMaximize => {
                Error::Field { file, field: "solver.method".into(), message: source.to_string() }
            }
            source => Error::Solver { file, source },
        })
    }

    /// The evaluation stage: the policy's exact values on the product.
    ///
    /// # Errors
    /// [`Error::Internal`] when the evaluation fails (an improper policy: a bug, since the solver's policies
    /// reach the goal).
    pub fn evaluate(&mut self, product: &Product, policy: &Policy) -> Result<Evaluation, Error> {
        Ok(self.evaluate_all(product, &[policy])?.remove(0))
    }

    /// The evaluation stage for several policies at once (the returned policy and the plans of its mixture), in
    /// order: [`Pipeline::evaluate`] of each, the policies spread over rayon's threads. Each evaluation is
    /// deterministic, so the results do not depend on the number of threads.
    ///
    /// # Errors
    /// As [`Pipeline::evaluate`], for the first policy (in order) that fails.
    pub fn evaluate_all(&mut self, product: &Product, policies: &[&Policy]) -> Result<Vec<Evaluation>, Error> {
        let what = match policies.len() {
            1 => "evaluating the policy".to_string(),
            n => format!("evaluating {n} policies (the returned one and its mixture's plans)"),
        };
        self.stage(Stage::Evaluate, &what, || {
            let accepting = product.targets();
            policies
                .par_iter()
                .map(|policy| {
                    sim::evaluate(product.model(), policy, &accepting).map_err(|e| Error::Internal {
                        stage: Stage::Evaluate,
                        message: format!("exact evaluation of the policy failed: {e}"),
                    })
                })
                .collect()
        })
    }

    /// The simulation stage: the task's `simulation.trajectories` trajectories on the original model.
    ///
    /// # Errors
    /// [`Error::Internal`] when the simulation fails.
    pub fn simulate(&mut self, task: &Task, m: &Model, product: &Product, policy: &Policy) -> Result<SimResult, Error> {
        let s = task.simulation();
        let config = SimConfig {
            trajectories: s.trajectories,
            seed: s.seed,
            max_steps: s.max_steps,
            keep_paths: s.keep_paths.max(if m.layout.is_some() { task.figures().trajectories } else { 0 }),
        };
        let what = format!("simulating {} trajectories", config.trajectories);
        self.stage(Stage::Simulate, &what, || {
            sim::simulate(&m.model, product, policy, &config)
                .map_err(|e| Error::Internal { stage: Stage::Simulate, message: format!("simulation failed: {e}") })
        })
    }
}

/// The product mode a pruning mode implies: the full product without pruning, the reachable one otherwise.
pub fn product_mode(prune: PruneMode) -> ProductMode {
    if prune == PruneMode::None { ProductMode::Full } else { ProductMode::Reachable }
}

/// The pruning of `product` with `mode` for the specs' acceptance, before any restriction for sure specs.
fn prune_base(product: &Product, mode: PruneMode) -> Pruned {
    let mode = match mode {
        PruneMode::Exact => prune::PruneMode::Exact,
        PruneMode::Paper => prune::PruneMode::Paper,
        PruneMode::None => prune::PruneMode::None,
    };
    let accepting: Vec<&[bool]> = (0..product.num_specs()).map(|j| product.accepting(j)).collect();
    prune::prune(product.model(), Some(&accepting), mode)
}

/// `pruned` restricted to what a policy that reaches every target in `sure` (indices into [`Product::targets`]:
/// a sure spec's accepting states, a sure chance bound's states within budget) with probability 1 can use
/// (Prob1E of their intersection); `pruned` itself when `sure` is empty, or when no
/// policy meets them surely (the LP then keeps their bounds and [`Pipeline::solve`] proves it infeasible).
/// The one place where a probability bound of 1 changes the pruning.
pub(crate) fn sure_pruning(product: &Product, pruned: Pruned, sure: &[usize]) -> Pruned {
    if sure.is_empty() {
        return pruned;
    }
    let pm = product.model();
    let targets = product.targets();
    let target: Vec<bool> = (0..pm.num_states()).map(|s| sure.iter().all(|&j| targets[j][s])).collect();
    let almost = prune::almost_sure(pm, &target);
    if !almost.keeps_initial(pm) {
        return pruned;
    }
    let mut out = pruned;
    out.intersect(pm, &almost);
    out
}

/// Checks that some policy of `model` reaches a goal state with probability 1 (the LP needs an absorbing
/// model: DESIGN.md section 1), naming a state from which no goal state is reachable otherwise
/// ([`prune::check_absorbing`]).
fn check_absorbing(model: &Lcmdp, file: &str) -> Result<(), Error> {
    prune::check_absorbing(model).map_err(|e| Error::NotAbsorbing { file: file.to_string(), message: e.to_string() })
}

/// The model of `exp`, the layout of a terrain world, and the name of the file the model came from.
fn load_model(exp: &Experiment) -> Result<(Lcmdp, Option<Layout>, String), Error> {
    match &exp.model {
        ModelSource::Given(model) => Ok(((**model).clone(), None, "<model>".to_string())),
        ModelSource::Drn { path, goal_label } => {
            let options = lcmdp::drn::DrnOptions { goal_label: goal_label.clone() };
            // Name the experiment file's field as well as the model file (whose error names its line).
            let model = lcmdp::drn::read_drn(path, &options).map_err(|e| {
                let inner = match &e {
                    lcmdp::Error::InFile { source, .. } => source.as_ref(),
                    e => e,
                };
                let field = match inner {
                    lcmdp::Error::NoGoalLabel { .. } => "model.goal_label",
                    _ => "model.drn",
                };
                Error::Field { file: exp.file_name(), field: field.into(), message: e.to_string() }
            })?;
            Ok((model, None, path.display().to_string()))
        }
        ModelSource::Terrain(t) => {
            let (model, layout) = build_terrain(exp, t)?;
            Ok((model, Some(layout), t.map.display().to_string()))
        }
    }
}

/// Builds the grid world of a `[terrain]` experiment.
fn build_terrain(exp: &Experiment, t: &crate::experiment::TerrainConfig) -> Result<(Lcmdp, Layout), Error> {
    let file = exp.file_name();
    let at = |field: &str| {
        let file = file.clone();
        let field = Some(field.to_string());
        move |source| Error::Terrain { file, field, source }
    };
    let mut grid = Grid::read(&t.map).map_err(Error::Map)?;
    if let Some(w) = t.window {
        grid = grid.window(w.row, w.col, w.rows, w.cols).map_err(at("terrain.window"))?;
    }
    if let Some(sz) = t.size {
        grid = grid.resample(sz.rows, sz.cols).map_err(at("terrain.size"))?;
    }
    let place_err = |field: &str, message: String| Error::Field { file: file.clone(), field: field.into(), message };
    let extent = || {
        let [w, e, s, n] = grid.extent();
        format!("the {} x {} grid spans x {w} to {e} and y {s} to {n}", grid.nrows(), grid.ncols())
    };
    let point = |field: &str, x: f64, y: f64| {
        grid.cell_at(x, y)
            .ok_or_else(|| place_err(field, format!("the point ({x}, {y}) is outside the map: {}", extent())))
    };
    let area = |field: &str, x: [f64; 2], y: [f64; 2]| {
        if !(x[0] <= x[1] && y[0] <= y[1]) {
            return Err(place_err(field, format!("x = {x:?}, y = {y:?}: expected [low, high] ranges")));
        }
        grid.cells_within(x, y)
            .ok_or_else(|| place_err(field, format!("x = {x:?}, y = {y:?} contains no cell centre: {}", extent())))
    };
    let rect = |r: &[usize; 2], c: &[usize; 2]| Rect::new(r[0]..r[1], c[0]..c[1]);
    let start = match t.start {
        PlaceConfig::Cell(c) => Cell::new(c.row, c.col),
        PlaceConfig::Point(p) => point("terrain.start", p.x, p.y)?,
    };
    let goal = match &t.goal {
        GoalConfig::Cell(c) => Rect::cell(Cell::new(c.row, c.col)),
        GoalConfig::Rect(r) => rect(&r.rows, &r.cols),
        GoalConfig::Point(p) => Rect::cell(point("terrain.goal", p.x, p.y)?),
        GoalConfig::Area(a) => area("terrain.goal", a.x, a.y)?,
    };
    let mut rects = Vec::with_capacity(t.region.len());
    for (k, r) in t.region.iter().enumerate() {
        let field = format!("terrain.region[{k}]");
        let rect = match (r.rows, r.cols, r.x, r.y) {
            (Some(rows), Some(cols), None, None) => rect(&rows, &cols),
            (None, None, Some(x), Some(y)) => area(&field, x, y)?,
            _ => {
                return Err(place_err(
                    &field,
                    "expected either `rows` and `cols` (cells) or `x` and `y` (map coordinates)".into(),
                ));
            }
        };
        rects.push(Region { letter: r.letter, rect });
    }
    let raster = match &t.label_raster {
        None => None,
        Some(p) => {
            let grid = Grid::read(p).map_err(Error::Map)?;
            let mut codes = Vec::new();
            for (k, &letter) in &t.label_codes {
                let code: i64 = k.parse().map_err(|_| Error::Field {
                    file: file.clone(),
                    field: "terrain.label_codes".into(),
                    message: format!("key '{k}' is not an integer code"),
                })?;
                codes.push((code, letter));
            }
            Some(LabelRaster { grid, codes })
        }
    };
    let polygons = match &t.regions_geojson {
        None => Vec::new(),
        Some(g) => terrain::geojson::read_regions(&g.path, &g.property).map_err(Error::Map)?,
    };
    let regions = Regions { default_letter: t.default_region, raster, polygons, rects };
    let risk = RiskModel { p_min: t.risk.p_min, gain: t.risk.gain, p_max: t.risk.p_max, risk_scale: t.risk.risk_scale };
    let config = WorldConfig { risk, regions, start, goal, cell_size_m: None };
    config.risk.validate().map_err(at("terrain.risk"))?;
    let world = terrain::build_world(&grid, &config).map_err(at("terrain"))?;
    Ok(world.into_parts())
}
