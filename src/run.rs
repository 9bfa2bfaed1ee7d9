//! One experiment, end to end: model -> DFA -> product -> prune -> LP -> policy -> evaluation -> simulation.

use std::path::{Path, PathBuf};
use std::time::Instant;

use automaton::Dfa;
use lcmdp::{CostId, Lcmdp};
use lp_solver::{CostBound, LpProblem, LpSettings, LpSolution, LpStatus, Method, ReachBound, Sense};
use product::{Product, ProductMode, SpecAutomaton};
use prune::{PruneMode, Pruned};
use serde_json::{Value, json};
use sim::{Evaluation, SimConfig, SimResult};

use terrain::{Cell, Grid, LabelRaster, Rect, Region, Regions, RiskModel, World, WorldConfig};

use crate::config::{Experiment, GoalConfig, MethodConfig, PruneModeConfig};

/// Why a run did not produce an answer: bad input (exit 2) or a failure inside the pipeline (exit 3).
#[derive(Debug)]
pub enum RunError {
    /// The experiment, model or spec is malformed; the message names the file and line or field.
    Input(String),
    /// Something failed that should not (a numerical failure in evaluation, an I/O error writing results).
    Internal(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Input(m) | RunError::Internal(m) => f.write_str(m),
        }
    }
}

/// Seconds spent in each phase.
#[derive(Debug, Default, Clone)]
pub struct Timings {
    /// Reading the model.
    pub model: f64,
    /// Building the DFA.
    pub dfa: f64,
    /// Building the product.
    pub product: f64,
    /// Pruning.
    pub prune: f64,
    /// Assembling and solving the LP.
    pub lp: f64,
    /// Exact evaluation of the policy.
    pub evaluation: f64,
    /// Monte Carlo simulation.
    pub simulation: f64,
}

/// Everything a run produced.
pub struct Outcome {
    /// The experiment as read.
    pub experiment: Experiment,
    /// The model.
    pub model: Lcmdp,
    /// The grid world the model was built from (terrain runs). Its `model` field is left empty: the model
    /// moved to [`Outcome::model`].
    pub world: Option<World>,
    /// The DFA of every spec, in the order of the experiment file.
    pub dfas: Vec<Dfa>,
    /// The product.
    pub product: Product,
    /// The pruning result.
    pub pruned: Pruned,
    /// The objective cost.
    pub objective: CostId,
    /// Minimise or maximise.
    pub sense: Sense,
    /// The cost bounds, resolved to cost ids.
    pub bounds: Vec<CostBound>,
    /// The LP's answer.
    pub lp: LpSolution,
    /// Exact evaluation of the policy (if the LP gave one).
    pub evaluation: Option<Evaluation>,
    /// Simulation (if the LP gave a policy and trajectories > 0).
    pub simulation: Option<SimResult>,
    /// The certificate of the answer (with the exact evaluation).
    pub certificate: Option<Certificate>,
    /// Phase timings.
    pub timings: Timings,
}

/// Runs the experiment `exp`, whose file is `path` (relative paths inside it are resolved against its folder),
/// silently.
pub fn run(path: &Path, exp: Experiment) -> Result<Outcome, RunError> {
    run_with_progress(path, exp, false)
}

/// Like [`run`], and with `progress` shows phases that take more than a second on stderr.
pub fn run_with_progress(path: &Path, exp: Experiment, progress: bool) -> Result<Outcome, RunError> {
    let phase = |label: String| crate::progress::Phase::start(progress, label);
    let mut timings = Timings::default();
    let input = |e: &dyn std::fmt::Display| RunError::Input(e.to_string());

    let t = Instant::now();
    let p = phase("reading the model".into());
    let (model, world, model_file) = load_model(path, &exp)?;
    drop(p);
    timings.model = t.elapsed().as_secs_f64();

    let objective_name = exp.objective.minimize.as_ref().or(exp.objective.maximize.as_ref()).expect("checked on load");
    let sense = if exp.objective.minimize.is_some() { Sense::Minimize } else { Sense::Maximize };
    let cost_id = |field: &str, name: &str| -> Result<CostId, RunError> {
        model.cost_id(name).ok_or_else(|| {
            RunError::Input(format!(
                "{}: {field}: no cost named '{name}' in {model_file} (its reward models: {})",
                path.display(),
                if model.cost_names().is_empty() { "none".to_string() } else { model.cost_names().join(", ") }
            ))
        })
    };
    let objective = cost_id("objective", objective_name)?;
    let bounds: Vec<CostBound> = exp
        .bound
        .iter()
        .enumerate()
        .map(|(i, b)| Ok(CostBound { cost: cost_id(&format!("bound[{i}].cost"), &b.cost)?, max: b.max }))
        .collect::<Result<_, RunError>>()?;

    let t = Instant::now();
    let dfas = build_dfas(path, &exp, &model, &model_file)?;
    timings.dfa = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let specs: Vec<SpecAutomaton> = dfas
        .iter()
        .map(|d| SpecAutomaton::new(d, &model))
        .collect::<Result<_, _>>()
        .map_err(|e| RunError::Internal(e.to_string()))?;
    let mode = if exp.prune.mode == PruneModeConfig::None { ProductMode::Full } else { ProductMode::Reachable };
    let sizes: Vec<String> = dfas.iter().map(|d| d.num_states().to_string()).collect();
    let p = phase(format!("building the product ({} x {} states)", model.num_states(), sizes.join(" x ")));
    let product = Product::build(&model, &specs, mode).map_err(|e| input(&e))?;
    drop(p);
    timings.product = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let accepting: Vec<&[bool]> = (0..dfas.len()).map(|j| product.accepting(j)).collect();
    let prune_mode = match exp.prune.mode {
        PruneModeConfig::Exact => PruneMode::Exact,
        PruneModeConfig::Paper => PruneMode::Paper,
        PruneModeConfig::None => PruneMode::None,
    };
    let p = phase("pruning".into());
    let pruned = prune::prune(product.model(), Some(&accepting), prune_mode);
    drop(p);
    timings.prune = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let problem = lp_problem(&product, &pruned, objective, sense, &bounds, &exp.spec.0);
    let settings = LpSettings {
        tol: exp.solver.tolerance,
        max_iter: exp.solver.max_iter,
        verbose: exp.solver.verbose,
        method: match exp.solver.method {
            MethodConfig::Lp => Method::Lp,
            MethodConfig::Decomposition => Method::Decomposition,
            MethodConfig::Auto => Method::Auto,
        },
        gap_tolerance: exp.solver.gap_tolerance,
        max_sweeps: exp.solver.max_sweeps,
        ..LpSettings::default()
    };
    let p = phase(format!("solving ({} LP variables, method {})", pruned.stats.variables_after, settings.method));
    let lp = lp_solver::solve(&problem, &settings).map_err(|e| input(&e))?;
    drop(p);
    timings.lp = t.elapsed().as_secs_f64();

    let (mut evaluation, mut simulation, mut certificate) = (None, None, None);
    if let Some(policy) = lp.policy.as_ref().filter(|_| lp.status == LpStatus::Optimal) {
        let t = Instant::now();
        let p = phase("evaluating the policy".into());
        let e = sim::evaluate(product.model(), policy, &accepting)
            .map_err(|e| RunError::Internal(format!("exact evaluation of the policy failed: {e}")))?;
        drop(p);
        timings.evaluation = t.elapsed().as_secs_f64();
        certificate = Some(Certificate::new(&lp, &e, objective, &bounds, &exp, sense));
        evaluation = Some(e);
        if exp.simulation.trajectories > 0 {
            let t = Instant::now();
            let config = SimConfig {
                trajectories: exp.simulation.trajectories,
                seed: exp.simulation.seed,
                max_steps: exp.simulation.max_steps,
                keep_paths: exp.simulation.keep_paths.max(if world.is_some() { exp.figures.trajectories } else { 0 }),
            };
            let p = phase(format!("simulating {} trajectories", config.trajectories));
            let s = sim::simulate(&model, &product, policy, &config)
                .map_err(|e| RunError::Internal(format!("simulation failed: {e}")))?;
            drop(p);
            timings.simulation = t.elapsed().as_secs_f64();
            simulation = Some(s);
        }
    }
    drop(accepting);
    Ok(Outcome {
        experiment: exp,
        model,
        world,
        dfas,
        product,
        pruned,
        objective,
        sense,
        bounds,
        lp,
        evaluation,
        simulation,
        certificate,
        timings,
    })
}

/// What proves an answer right: a certified lower bound from the dual side against the exact evaluation of
/// the returned policy.
#[derive(Debug, Clone)]
pub struct Certificate {
    /// The solver's certified lower bound on the optimum (see `lp_solver::LpSolution::lower_bound`).
    pub lower_bound: f64,
    /// The objective of the returned policy, evaluated exactly.
    pub objective: f64,
    /// A rigorous bound on the error of that evaluation (an iterative evaluation's a-posteriori bound, or the
    /// LU's residual-based one; see `sim::Evaluation::error_bounds`). The gap and the violations include it.
    pub evaluation_error: f64,
    /// `(objective - lower_bound) / max(1, |objective|)`: how far from optimal the policy can be.
    pub gap: f64,
    /// Per cost bound: `max(0, E[C] - max) / max(1, |max|)` under the exact evaluation.
    pub bound_violations: Vec<f64>,
    /// Per spec: `max(0, min_probability - Pr)` under the exact evaluation.
    pub spec_violations: Vec<f64>,
    /// The tolerance the numbers are checked against (`solver.certificate_tolerance`).
    pub tolerance: f64,
    /// Whether the gap and every violation are within the tolerance.
    pub certified: bool,
}

impl Certificate {
    fn new(
        lp: &LpSolution,
        e: &Evaluation,
        objective: CostId,
        bounds: &[CostBound],
        exp: &Experiment,
        sense: Sense,
    ) -> Self {
        let value = e.costs[objective.as_usize()];
        let err = &e.error_bounds;
        let evaluation_error = err.costs[objective.as_usize()];
        let gap = if sense == Sense::Minimize {
            (value + evaluation_error - lp.lower_bound) / value.abs().max(1.0)
        } else {
            f64::NAN
        };
        let bound_violations: Vec<f64> = bounds
            .iter()
            .map(|b| {
                let k = b.cost.as_usize();
                (e.costs[k] + err.costs[k] - b.max).max(0.0) / b.max.abs().max(1.0)
            })
            .collect();
        let spec_violations: Vec<f64> = exp
            .spec
            .0
            .iter()
            .zip(e.reach_probabilities.iter().zip(&err.reach_probabilities))
            .map(|(s, (&p, &ep))| (s.min_probability - (p - ep)).max(0.0))
            .collect();
        let tolerance = exp.solver.certificate_tolerance;
        let certified = gap <= tolerance && bound_violations.iter().chain(&spec_violations).all(|&v| v <= tolerance);
        Certificate {
            lower_bound: lp.lower_bound,
            objective: value,
            evaluation_error,
            gap,
            bound_violations,
            spec_violations,
            tolerance,
            certified,
        }
    }
}

/// The occupation-measure LP of a pruned product: objective, cost bounds, one probability bound per spec.
fn lp_problem<'a>(
    product: &'a Product,
    pruned: &'a Pruned,
    objective: CostId,
    sense: Sense,
    bounds: &[CostBound],
    specs: &[crate::config::SpecConfig],
) -> LpProblem<'a> {
    LpProblem {
        model: product.model(),
        keep_choice: Some(&pruned.keep_choice),
        objective,
        sense,
        bounds: bounds.to_vec(),
        reach: specs
            .iter()
            .enumerate()
            .map(|(j, s)| ReachBound {
                name: s.name.clone(),
                target: product.accepting(j),
                min_probability: s.min_probability,
            })
            .collect(),
    }
}

impl Outcome {
    /// The LP that was solved (for exporting it).
    pub fn lp_problem(&self) -> LpProblem<'_> {
        lp_problem(&self.product, &self.pruned, self.objective, self.sense, &self.bounds, &self.experiment.spec.0)
    }
}

/// The DFA of every spec of `exp`, over the model's symbols (symbol `y` is `Letter(y)`).
fn build_dfas(path: &Path, exp: &Experiment, model: &Lcmdp, model_file: &str) -> Result<Vec<Dfa>, RunError> {
    let many = exp.spec.0.len() > 1;
    let mut letters: Option<Vec<u8>> = None;
    let mut dfas = Vec::with_capacity(exp.spec.0.len());
    for (i, spec) in exp.spec.0.iter().enumerate() {
        let at = if many { format!("spec[{i}]") } else { "spec".into() };
        let err = |e: &dyn std::fmt::Display| RunError::Input(format!("{}: {at}: {e}", path.display()));
        let (text, syntax) = spec.text();
        let dfa = if syntax == "ltl" {
            let sets: Vec<Vec<String>> = model
                .labels()
                .symbols()
                .iter()
                .map(|set| set.iter().map(|p| model.labels().props()[p.as_usize()].clone()).collect())
                .collect();
            Dfa::from_ltl(text, &sets).map_err(|e| err(&e))?
        } else {
            if letters.is_none() {
                letters =
                    Some(model.labels().region_letters().map_err(|e| RunError::Input(format!("{model_file}: {e}")))?);
            }
            let letters = letters.as_deref().expect("just set");
            if syntax == "regex" { Dfa::from_regex(text, letters) } else { Dfa::from_language(text, letters) }
                .map_err(|e| err(&e))?
        };
        dfas.push(dfa);
    }
    Ok(dfas)
}

/// Loads the model of `exp`: a DRN file, or a grid world built over a terrain map. Returns the model, the
/// world (terrain runs; its `model` field is left empty, the model is the first value) and the name of the
/// file the model came from (for error messages).
pub fn load_model(path: &Path, exp: &Experiment) -> Result<(Lcmdp, Option<World>, String), RunError> {
    let base = path.parent().unwrap_or(Path::new("."));
    let input = |e: &dyn std::fmt::Display| RunError::Input(e.to_string());
    if let Some(m) = &exp.model {
        let drn_path: PathBuf = base.join(&m.drn);
        let options = lcmdp::drn::DrnOptions { goal_label: m.goal_label.clone() };
        let model = lcmdp::drn::read_drn(&drn_path, &options).map_err(|e| input(&e))?;
        return Ok((model, None, drn_path.display().to_string()));
    }
    let t = exp.terrain.as_ref().expect("checked on load");
    let file = path.display();
    let map_path = base.join(&t.map);
    let mut grid = Grid::read_asc(&map_path).map_err(|e| input(&e))?;
    if let Some(w) = t.window {
        grid = grid
            .window(w.row, w.col, w.rows, w.cols)
            .map_err(|e| RunError::Input(format!("{file}: terrain.window: {e}")))?;
    }
    if let Some(sz) = t.size {
        grid = grid.resample(sz.rows, sz.cols).map_err(|e| RunError::Input(format!("{file}: terrain.size: {e}")))?;
    }
    let rect = |r: &[usize; 2], c: &[usize; 2]| Rect::new(r[0]..r[1], c[0]..c[1]);
    let goal = match &t.goal {
        GoalConfig::Cell(c) => Rect::cell(Cell::new(c.row, c.col)),
        GoalConfig::Rect(r) => rect(&r.rows, &r.cols),
    };
    let raster = match &t.label_raster {
        None => None,
        Some(p) => {
            let grid = Grid::read_asc(&base.join(p)).map_err(|e| input(&e))?;
            let mut codes = Vec::new();
            for (k, &letter) in &t.label_codes {
                let code: i64 = k.parse().map_err(|_| {
                    RunError::Input(format!("{file}: terrain.label_codes: key '{k}' is not an integer code"))
                })?;
                codes.push((code, letter));
            }
            Some(LabelRaster { grid, codes })
        }
    };
    let regions = Regions {
        default_letter: t.default_region,
        raster,
        rects: t.region.iter().map(|r| Region { letter: r.letter, rect: rect(&r.rows, &r.cols) }).collect(),
    };
    let risk = RiskModel { p_min: t.risk.p_min, gain: t.risk.gain, p_max: t.risk.p_max, risk_scale: t.risk.risk_scale };
    let config = WorldConfig { risk, regions, start: Cell::new(t.start.row, t.start.col), goal, cell_size_m: None };
    let mut world =
        terrain::build_world(&grid, &config).map_err(|e| RunError::Input(format!("{file}: terrain: {e}")))?;
    // Move the model out rather than copy it (it is the largest thing a run holds); the world keeps its maps.
    let empty = lcmdp::LcmdpParts { row_groups: vec![0], row_ptr: vec![0], ..Default::default() };
    let empty = Lcmdp::from_parts_unvalidated(empty).map_err(|e| RunError::Internal(e.to_string()))?;
    let model = std::mem::replace(&mut world.model, empty);
    Ok((model, Some(world), map_path.display().to_string()))
}

/// Draws the figures of a terrain run into `dir`: terrain, risk map, regions, example trajectories. Returns
/// the files written.
pub fn figures(o: &Outcome, dir: &Path) -> Result<Vec<PathBuf>, RunError> {
    let Some(world) = &o.world else { return Ok(Vec::new()) };
    if !o.experiment.figures.enabled {
        return Ok(Vec::new());
    }
    let err = |e: terrain::Error| RunError::Internal(format!("{}: cannot draw figures: {e}", dir.display()));
    let mut files = terrain::plot::plot_terrain(&world.elevation, &dir.join("terrain")).map_err(err)?;
    files.extend(terrain::plot::plot_risk(world, &dir.join("risk")).map_err(err)?);
    files.extend(terrain::plot::plot_regions(world, &dir.join("regions")).map_err(err)?);
    if let Some(s) = &o.simulation {
        let paths: Vec<Vec<Cell>> =
            s.paths.iter().take(o.experiment.figures.trajectories).map(|p| world.path_cells(p)).collect();
        files.extend(terrain::plot::plot_trajectories(world, &paths, &dir.join("trajectories")).map_err(err)?);
    }
    Ok(files)
}

/// The peak resident memory of this process so far in MB (`VmHWM` of /proc/self/status; `None` where that
/// does not exist).
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The status string of the report.
pub fn status_name(s: LpStatus) -> &'static str {
    match s {
        LpStatus::Optimal => "optimal",
        LpStatus::Infeasible => "infeasible",
        LpStatus::Unbounded => "unbounded",
        LpStatus::AlmostOptimal => "almost_optimal",
        LpStatus::MaxIterations => "max_iterations",
        LpStatus::MaxTime => "max_time",
        LpStatus::AlmostInfeasible => "almost_infeasible",
        LpStatus::AlmostUnbounded => "almost_unbounded",
        LpStatus::InsufficientProgress => "insufficient_progress",
        LpStatus::Interrupted => "interrupted",
        LpStatus::NumericalError => "numerical_error",
    }
}

fn by_cost(names: &[String], values: &[f64]) -> Value {
    Value::Object(names.iter().zip(values).map(|(n, &v)| (n.clone(), json!(v))).collect())
}

/// The report as JSON (the keys are documented in the README). With several specs, the single-spec keys
/// (`lp.spec_probability`, `simulation.satisfied`, ...) describe the first one, and the `*_by_spec` /
/// `spec_probabilities` maps hold them all, keyed by name.
pub fn report(o: &Outcome) -> Value {
    let names = o.model.cost_names();
    let exp = &o.experiment;
    let specs = &exp.spec.0;
    let by_spec = |values: &[f64]| -> Value {
        Value::Object(specs.iter().zip(values).map(|(s, &v)| (s.name.clone(), json!(v))).collect())
    };
    let lp = &o.lp;
    let mut duals = serde_json::Map::new();
    for (b, d) in exp.bound.iter().zip(&lp.bound_duals) {
        duals.insert(b.cost.clone(), json!(d));
    }
    for (s, d) in specs.iter().zip(&lp.reach_duals) {
        duals.insert(s.name.clone(), json!(d));
    }
    let full = o.product.full_size();
    let stats = o.pruned.stats;
    let mut report = json!({
        "experiment": {
            "spec": specs[0].name,
            "spec_text": specs[0].text().0,
            "spec_syntax": specs[0].text().1,
            "min_probability": specs[0].min_probability,
            "specs": specs.iter().map(|s| json!({
                "name": s.name, "text": s.text().0, "syntax": s.text().1, "min_probability": s.min_probability,
            })).collect::<Vec<_>>(),
            "objective": exp.objective.minimize.as_ref().or(exp.objective.maximize.as_ref()),
            "sense": if exp.objective.minimize.is_some() { "minimize" } else { "maximize" },
            "bounds": exp.bound.iter().map(|b| json!({ "cost": b.cost, "max": b.max })).collect::<Vec<_>>(),
        },
        "lp": {
            "status": status_name(lp.status),
            "objective": lp.objective,
            "costs": by_cost(names, &lp.costs),
            "spec_probability": lp.reach_probabilities.first(),
            "spec_probabilities": by_spec(&lp.reach_probabilities),
            "duals": duals,
            "variables": lp.num_variables,
            "constraints": lp.num_constraints,
            "method": lp.method.to_string(),
            "iterations": lp.iterations,
            "columns": lp.columns,
            "sweeps": lp.sweeps,
            "lower_bound": lp.lower_bound,
            "solve_seconds": lp.solve_seconds,
            "randomized_states": lp.policy.as_ref().map(|p| p.num_randomized()),
            "fallback_states": lp.fallback_states,
            "diagnosis": lp.diagnosis.as_ref().map(|d| d.message.clone()),
        },
        "model": {
            "states": o.model.num_states(),
            "choices": o.model.num_choices(),
            "transitions": o.model.num_transitions(),
            "costs": names,
            "symbols": o.model.labels().symbols().len(),
        },
        "dfa": {
            "states": o.dfas[0].num_states(),
            "accepting": o.dfas[0].accepting().iter().filter(|&&a| a).count(),
            "has_dead_state": o.dfas[0].dead().is_some(),
        },
        "dfas": specs.iter().zip(&o.dfas).map(|(s, d)| json!({
            "spec": s.name,
            "syntactically_cosafe": (s.text().1 == "ltl")
                .then(|| automaton::ltl::Ltl::parse(s.text().0).ok().map(|f| f.is_syntactically_cosafe()))
                .flatten(),
            "states": d.num_states(),
            "accepting": d.accepting().iter().filter(|&&a| a).count(),
            "has_dead_state": d.dead().is_some(),
        })).collect::<Vec<_>>(),
        "product": {
            "states_full": full.states,
            "choices_full": full.choices,
            "states_built": o.product.model().num_states(),
            "choices_built": o.product.model().num_choices(),
            "states_pruned": stats.states_after,
        },
        "prune": {
            "mode": format!("{:?}", exp.prune.mode).to_lowercase(),
            "variables_unpruned": full.choices,
            "variables_reachable": if exp.prune.mode == PruneModeConfig::None { Value::Null } else { json!(stats.variables_before) },
            "variables_pruned": stats.variables_after,
            "states_pruned": stats.states_after,
            "transient_states_pruned": stats.transient_after,
            "rounds": stats.rounds,
        },
        "memory": { "peak_rss_mb": peak_rss_mb() },
        "timings": {
            "model": o.timings.model,
            "dfa": o.timings.dfa,
            "product": o.timings.product,
            "prune": o.timings.prune,
            "lp": o.timings.lp,
            "evaluation": o.timings.evaluation,
            "simulation": o.timings.simulation,
        },
    });
    if let Some(e) = &o.evaluation {
        report["evaluation"] = json!({
            "costs": by_cost(names, &e.costs),
            "spec_probability": e.reach_probabilities.first(),
            "spec_probabilities": by_spec(&e.reach_probabilities),
            "absorption_probability": e.absorption_probability,
        });
    }
    if let Some(c) = &o.certificate {
        report["certificate"] = json!({
            "lower_bound": c.lower_bound,
            "objective": c.objective,
            "evaluation_error": c.evaluation_error,
            "evaluation_method": o.evaluation.as_ref().map(|e| format!("{:?}", e.method).to_lowercase()),
            "gap": c.gap,
            "bound_violations": Value::Object(exp.bound.iter().zip(&c.bound_violations).map(|(b, &v)| (b.cost.clone(), json!(v))).collect()),
            "spec_violations": by_spec(&c.spec_violations),
            "tolerance": c.tolerance,
            "certified": c.certified,
        });
    }
    if let Some(s) = &o.simulation {
        let costs: serde_json::Map<String, Value> = names
            .iter()
            .zip(&s.costs)
            .map(|(n, c)| (n.clone(), json!({ "mean": c.mean, "std_dev": c.std_dev, "ci95": c.ci95 })))
            .collect();
        let satisfied: Vec<f64> = s.satisfied.iter().map(|&k| k as f64).collect();
        report["simulation"] = json!({
            "trajectories": s.trajectories,
            "seed": exp.simulation.seed,
            "satisfied": s.satisfied.first(),
            "satisfied_by_spec": by_spec(&satisfied),
            "satisfaction_ci95": s.satisfaction.first().map(|p| p.ci95),
            "satisfaction_ci95_by_spec": Value::Object(specs.iter().zip(&s.satisfaction).map(|(sp, p)| (sp.name.clone(), json!(p.ci95))).collect()),
            "truncated": s.truncated,
            "off_policy": s.off_policy,
            "costs": costs,
            "steps": { "mean": s.steps.mean, "ci95": s.steps.ci95 },
            "steps_per_second": s.steps_per_second,
            "paths": s.paths.iter().map(|p| p.iter().map(|x| x.0).collect::<Vec<_>>()).collect::<Vec<_>>(),
        });
    }
    report
}

/// A short summary a person can read.
pub fn summary(o: &Outcome) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let names = o.model.cost_names();
    let specs = &o.experiment.spec.0;
    let lp = &o.lp;
    let stats = o.pruned.stats;
    let full = o.product.full_size();
    let dfa_sizes: Vec<String> = o.dfas.iter().map(|d| d.num_states().to_string()).collect();
    let _ = writeln!(
        out,
        "model: {} states, {} choices; dfa: {} states; product: {} states built ({} in the full product)",
        o.model.num_states(),
        o.model.num_choices(),
        dfa_sizes.join(" x "),
        o.product.model().num_states(),
        full.states
    );
    let _ = writeln!(
        out,
        "lp variables: {} unpruned -> {} after {} pruning",
        full.choices,
        stats.variables_after,
        format!("{:?}", o.experiment.prune.mode).to_lowercase()
    );
    let how = match lp.method {
        Method::Decomposition => format!("decomposition, {} iterations, {} columns", lp.iterations, lp.columns),
        _ => format!("lp, {} iterations", lp.iterations),
    };
    let _ = writeln!(
        out,
        "solver: {} (objective {:.6}; {how}, {:.3} s)",
        status_name(lp.status),
        lp.objective,
        lp.solve_seconds
    );
    if let Some(d) = &lp.diagnosis {
        let _ = writeln!(out, "diagnosis: {}", d.message);
    }
    if lp.status != LpStatus::Optimal {
        return out;
    }
    let sim = o.simulation.as_ref();
    let eval = o.evaluation.as_ref();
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
                if o.experiment.prune.mode == PruneModeConfig::Paper {
                    " (the paper's pruning rule ignores mass sent to pruned states: use mode = \"exact\")"
                } else {
                    ""
                }
            );
        }
    }
    if let Some(c) = &o.certificate {
        let worst = c.bound_violations.iter().chain(&c.spec_violations).copied().fold(0.0, f64::max);
        let _ = writeln!(
            out,
            "  certificate: lower bound {:.6}, gap {:.2e}, worst bound violation {:.2e} (tolerance {:.0e}){}",
            c.lower_bound,
            c.gap,
            worst,
            c.tolerance,
            if c.certified { "" } else { ": NOT CERTIFIED" }
        );
    }
    for (b, d) in o.experiment.bound.iter().zip(&lp.bound_duals) {
        let _ = writeln!(out, "  dual of {} <= {}: {:.6}", b.cost, b.max, d);
    }
    for (spec, d) in specs.iter().zip(&lp.reach_duals) {
        let _ = writeln!(out, "  dual of {} >= {}: {:.6}", spec.name, spec.min_probability, d);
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

/// The product model with one extra proposition per spec, `accepting_<name>`, on the states accepting for
/// that spec: what `--export-product` writes as DRN, so that Storm can check the LP on the very same product.
pub fn product_for_export(o: &Outcome) -> Result<Lcmdp, RunError> {
    let model = o.product.model();
    let labels = model.labels();
    let specs = &o.experiment.spec.0;
    let mut props = labels.props().to_vec();
    let first_acc = props.len();
    props.extend(specs.iter().map(|s| format!("accepting_{}", s.name)));
    let mut per_state: Vec<Vec<lcmdp::PropId>> = Vec::with_capacity(model.num_states());
    for x in 0..model.num_states() {
        let mut set = labels.symbols()[labels.symbol(lcmdp::StateId::new(x)).as_usize()].clone();
        for j in 0..specs.len() {
            if o.product.accepting(j)[x] {
                set.push(lcmdp::PropId::new(first_acc + j));
            }
        }
        per_state.push(set);
    }
    // Intern the sets as symbols.
    let mut symbols: Vec<Vec<lcmdp::PropId>> = Vec::new();
    let mut index = std::collections::HashMap::new();
    let state_symbol = per_state
        .into_iter()
        .map(|set| {
            *index.entry(set.clone()).or_insert_with(|| {
                symbols.push(set);
                lcmdp::SymbolId::new(symbols.len() - 1)
            })
        })
        .collect();
    let labels =
        lcmdp::Labels::from_parts(props, symbols, state_symbol).map_err(|e| RunError::Internal(e.to_string()))?;
    let mut parts = model.clone().into_parts();
    parts.labels = Some(labels);
    Lcmdp::from_parts_unvalidated(parts).map_err(|e| RunError::Internal(e.to_string()))
}
