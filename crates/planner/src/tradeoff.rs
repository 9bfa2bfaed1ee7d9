//! Trade-off curves: the optimal value as an exact function of one bound's right-hand side, and grids of
//! such curves over a second parameter.
//!
//! For the occupation-measure LP, the optimal value `V(x)` as a function of one right-hand side `x` (a cost
//! budget `bound[i].max`, or a spec's `min_probability`) is convex and piecewise linear when minimising
//! (concave when maximising: the code works with `W = -V` then). The LP's duals are subgradients of `V`:
//!
//! - a budget: `bound_duals[i] = lambda >= 0` is the objective's improvement per unit of extra budget, so
//!   `dV/dx = -lambda` when minimising (`+lambda` when maximising);
//! - a probability bound: `reach_duals[j] = mu >= 0` is the objective's worsening per unit of required
//!   probability, so `dV/dx = +mu` when minimising (`-mu` when maximising).
//!
//! [`curve`] computes `V` exactly on an interval with the sandwich (Eisner–Severance) method: solve at both
//! ends; intersect the two tangent lines; solve there; if the solved value equals the lines' value within the
//! certificate tolerance the intersection is a breakpoint and `V` is those two lines on the interval, else
//! recurse on both halves. The number of solves is proportional to the number of breakpoints, not to a grid.
//! Where the interval runs into infeasibility, the feasibility boundary is computed (for a budget: the
//! smallest expected cost under the other constraints, an LP of its own; for a probability: the largest
//! probability the diagnosis finds, checked by a solve, with a bisection as the fallback) and the infeasible
//! part is reported.
//!
//! Model, automata, product and pruning are built once ([`Session`]); each point re-solves the LP with a
//! changed right-hand side. The solver itself starts cold each time (the lp-solver crate has no warm-start
//! API); [`CurveStats`] records the setup time that the reuse saves.
//!
//! # Example
//! The fork of the crate's example: risk `1 + 4p` for task probability `p` (the length budget is slack), a
//! straight line without breakpoints, found with the two end solves and at most one probe (at `p = 1` the
//! LP's dual is some subgradient `>= 4`, the feasible set ending there).
//! ```
//! use planner::{Experiment, tradeoff::{self, Parameter}};
//! let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/fork.toml");
//! let exp = Experiment::load(std::path::Path::new(file))?;
//! let p = Parameter::parse("spec.task.min_probability")?;
//! let c = tradeoff::curve(&exp, &p, 0.0, 1.0, &planner::Silent, &mut |_| {})?;
//! assert!(c.breakpoints.is_empty());
//! assert!((c.value_at(0.5).unwrap() - 3.0).abs() < 1e-6);
//! assert!(c.stats.solves <= 3, "{}", c.stats.solves);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::time::Instant;

use lcmdp::Policy;
use lp_solver::{LpSolution, LpStatus, Sense, WarmStart};
use product::Product;
use prune::Pruned;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sim::Evaluation;

pub use crate::parameter::{Parameter, Slot};
use crate::pipeline::sure_pruning;
use crate::study::{Study, StudyFlags};
use crate::{Certificate, Certified, Error, Experiment, Model, Observer, Pipeline, Task};

/// The version of tradeoff.json's layout.
pub const SCHEMA_VERSION: u32 = 1;

/// The most solves of one curve (a guard against a runaway recursion on inconsistent duals).
pub const MAX_SOLVES: usize = 400;

/// One solve of a curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CurvePoint {
    /// The parameter's value.
    pub x: f64,
    /// Why it was solved: `end` (an end of the interval), `probe` (a tangent intersection), `boundary` (the
    /// feasibility boundary), `bisection` (a feasibility search, the fallback) or `slack` (the solve without
    /// the varied budget, at the point where the budget goes slack: [`Curve::slack`]).
    pub role: String,
    /// The solver's status, as in report.json's `lp.status`.
    pub status: String,
    /// The optimal value; `null` when not optimal.
    pub value: Option<f64>,
    /// `dV/dx` from the dual (a subgradient: at a breakpoint it may be either side's slope); `null` when not
    /// optimal.
    pub slope: Option<f64>,
    /// The certificate's relative gap; `null` without one (maximisation, not optimal).
    pub gap: Option<f64>,
    /// Whether the certificate holds; `null` when not optimal.
    pub certified: Option<bool>,
    /// Seconds of this solve (LP, evaluation and certificate).
    pub seconds: f64,
}

impl CurvePoint {
    /// A solve at `x` the solver gave up on (status `solver_error`).
    fn failed(x: f64, role: &str) -> CurvePoint {
        CurvePoint {
            x,
            role: role.to_string(),
            status: "solver_error".into(),
            value: None,
            slope: None,
            gap: None,
            certified: None,
            seconds: 0.0,
        }
    }
}

/// A kink of the curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Breakpoint {
    /// Where.
    pub x: f64,
    /// `V(x)`, solved.
    pub value: f64,
    /// The slope of `V` left of `x`.
    pub left_slope: f64,
    /// The slope of `V` right of `x`.
    pub right_slope: f64,
    /// The certificate's relative gap of the solve at `x`; `null` when maximising.
    pub gap: Option<f64>,
    /// Whether that solve's certificate holds.
    pub certified: bool,
    /// On a staircase ([`Curve::steps`]): how much the value changes at `x`, `V(x) - V(x-)` (both slopes are
    /// 0); `null` on a piecewise-linear curve.
    #[serde(default)]
    pub jump: Option<f64>,
    /// On a `basis_walk` curve: an interval `[lo, hi]` around `x` in which the true `V` certainly has a kink
    /// (its derivative rises there), from the two pieces' certified bands; `null` when a neighbour is not
    /// certified, on the other methods' curves, and where the budget goes slack and the bands cannot prove the
    /// kink (the flat part is never merged).
    #[serde(default)]
    pub within: Option<[f64; 2]>,
}

/// Where the problem stops being feasible.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Boundary {
    /// The boundary: for a budget the smallest feasible `max` (the least expected cost under the other
    /// constraints), for a probability the largest feasible `min_probability`.
    pub at: f64,
    /// How it was found: `min_cost` (an LP minimising the bounded cost), `max_probability` (the diagnosis's
    /// largest probability) or `bisection`.
    pub method: String,
    /// Where the curve's feasible end was solved (`at`, or `at` moved into the feasible side by the tolerance
    /// when the solve exactly at the boundary is not optimal); `null` when the boundary is outside the interval.
    pub solved_at: Option<f64>,
}

/// Counters and timings of a curve.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CurveStats {
    /// LP solves (each point, plus the boundary's own LP).
    pub solves: u64,
    /// Breakpoints found.
    pub breakpoints: u64,
    /// Wall-clock seconds of the curve (without the setup).
    pub seconds: f64,
    /// Seconds of the solver alone, summed over the solves.
    pub solve_seconds: f64,
    /// Seconds of the model, automata, product and pruning stages, run once for the whole curve.
    pub setup_seconds: f64,
    /// What running each solve as a full pipeline would have cost in setup: `(solves - 1) * setup_seconds`.
    pub setup_seconds_saved: f64,
    /// Whether each solve started from the earlier solves' work ([`lp_solver::solve_warm`]).
    pub warm_starts: bool,
    /// Gauss-Seidel sweeps of the decomposition's solves in all (0 for the LP method).
    pub sweeps: u64,
    /// Pricing solves (shortest-path problems) of a `basis_walk` curve, its first column generation included;
    /// 0 for `sandwich`.
    #[serde(default)]
    pub pricing_solves: u64,
}

/// One linear piece of a curve from the decomposition's basis walk ([`Curve::pieces`]): `V` is
/// `value_from + slope (x - from)` on `[from, to]`, one basis of the master LP being optimal on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Piece {
    /// Where the piece starts (the previous piece's end).
    pub from: f64,
    /// Where it ends.
    pub to: f64,
    /// `V(from)`.
    pub value_from: f64,
    /// `V(to)`.
    pub value_to: f64,
    /// `dV/dx` on the piece's interior: the varied row's dual in the piece's basis.
    pub slope: f64,
    /// The certified gap (absolute): the optimum lies in `[V - gap, V]` on the whole piece (the depth of
    /// merged kinks below the chord included); `null` when the piece is not certified (it is then part of
    /// [`Curve::unsolved`]).
    pub gap: Option<f64>,
    /// A bound on `|dV/dx - slope|` at the piece's midpoint, `2 (gap + e) / width` (`e` the columns'
    /// evaluation allowance, [`lp_solver::EVALUATION_ALLOWANCE`] of `max(1, |V|) + |slope| max(1, |x|)`);
    /// `null` when not certified.
    #[serde(default)]
    pub slope_error: Option<f64>,
    /// Kinks inside the piece merged into it (the slope is then the chord's): their slopes differed by at most
    /// [`Curve::slope_tolerance`], or by no more than the neighbours' certified bands can tell apart.
    pub merged: u32,
}

/// A line `value + slope * (x - from)` on a [`Bracket`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Line {
    /// Its value at the bracket's `from`.
    pub value: f64,
    /// Its slope.
    pub slope: f64,
}

/// A certified statement on part of an [`Curve::unsolved`] interval: there `lower(x) <= V(x) <= upper(x)`.
///
/// On a probability curve's steep end, where the walk's vertices are not certified (a bound above the vertex
/// by more than the tolerance: the columns' evaluation error in probability, at a price of millions per unit):
/// - the lower line is the largest, on the bracket, of the last certified piece's line lowered by its gap (its
///   slope less `gap / width`: a lower bound on the true chord over that piece, and `V` is convex, so it lies
///   above that chord's extension) and the walk's Lagrangian bounds at its uncertified vertices
///   ([`lp_solver::LowerLine`], valid at every `x`);
/// - the upper line is a segment of the lower convex hull of the certified piece's end (its value plus the
///   columns' evaluation allowance, [`lp_solver::EVALUATION_ALLOWANCE`]) and the exact evaluations of two
///   policies (their probabilities less, and their costs plus, their error bounds): a solve's at the
///   interval's end and the largest probability's ([`lp_solver::ReachMax::policy`]). Mixtures of two
///   policies reach every point between them, so `V` lies below the chord; one bracket per segment, the last
///   one cut at the curve's end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Bracket {
    /// Where it starts: the end of the last certified piece, or of the bracket before.
    pub from: f64,
    /// Where it ends.
    pub to: f64,
    /// The line that `V` is above.
    pub lower: Line,
    /// The line that `V` is below.
    pub upper: Line,
}

/// The exact piecewise-linear curve `V(x)` on an interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Curve {
    /// What varies.
    pub parameter: Parameter,
    /// Its key (`bound.length`, `spec.task.min_probability`).
    pub key: String,
    /// The objective cost.
    pub objective: String,
    /// `minimize` or `maximize`.
    pub sense: String,
    /// The interval asked for.
    pub from: f64,
    /// The interval asked for.
    pub to: f64,
    /// The base experiment's value of the parameter.
    pub base: f64,
    /// `V(base)` when `base` lies in the feasible part of the interval (read off the curve).
    pub base_value: Option<f64>,
    /// The solved feasible part of the interval `[lo, hi]`; `null` when none of it is feasible. When the solves
    /// next to the feasibility boundary fail, it ends before [`Boundary::at`] (at [`Boundary::solved_at`]).
    pub feasible: Option<[f64; 2]>,
    /// Where the budget goes slack: the expected cost, plus its evaluation's error bound, of the optimal policy
    /// without the bound (a solve of its own, the point of role `slack`). From there on the curve is flat at
    /// that policy's value: no budget does better, and it meets every larger one. `null` for a probability, or
    /// when that solve is infeasible or not certified.
    #[serde(default)]
    pub slack: Option<f64>,
    /// Parts of the interval where the solves failed or were not certified (the solver's limits, not
    /// infeasibility): the curve is not known there, and [`Curve::value_at`] is `None`.
    pub unsolved: Vec<[f64; 2]>,
    /// The infeasible parts of the interval.
    pub infeasible: Vec<[f64; 2]>,
    /// The feasibility boundary, when one was needed (an end of the interval is infeasible).
    pub boundary: Option<Boundary>,
    /// The curve: `(x, V)` at the feasible part's ends, at every breakpoint and at the solved ends of the
    /// unsolved parts, by increasing `x`; `V` is the linear interpolation between them (outside the unsolved
    /// parts).
    pub vertices: Vec<[f64; 2]>,
    /// The kinks, by increasing `x`.
    pub breakpoints: Vec<Breakpoint>,
    /// Every solve, by increasing `x`.
    pub points: Vec<CurvePoint>,
    /// Two values agree when they differ by at most `tolerance * max(1, |V|)`: the certificate tolerance.
    pub tolerance: f64,
    /// Solves that ended neither optimal nor infeasible (the curve is then not exact near them).
    pub warnings: Vec<String>,
    /// Counters and timings.
    pub stats: CurveStats,
    /// A staircase rather than a piecewise-linear curve: `V` is constant from each vertex up to the next one and
    /// jumps there (a chance bound's budget, counted in whole units of its resolution: [`budget_steps`]).
    #[serde(default)]
    pub steps: bool,
    /// How the curve was computed: `basis_walk` (the decomposition's walk over its master's bases: every
    /// breakpoint a change of basis, every slope a basis' dual, [`Curve::pieces`]), `sandwich` (tangent
    /// intersections of solves, the fallback for the LP method, maximising tasks and surfaces) or `steps` (a
    /// chance bound's budget: [`budget_steps`]).
    #[serde(default = "sandwich")]
    pub method: String,
    /// The pieces of a `basis_walk` curve, contiguous, by increasing `x` (empty otherwise).
    #[serde(default)]
    pub pieces: Vec<Piece>,
    /// Neighbouring pieces of a `basis_walk` curve whose slopes agree within `slope_tolerance * max(1, |s|)` are
    /// one piece ([`Piece::merged`]); `null` otherwise.
    #[serde(default)]
    pub slope_tolerance: Option<f64>,
    /// Why a one-parameter curve that the basis walk would compute is a `sandwich` (the walk stopped short);
    /// `null` otherwise.
    #[serde(default)]
    pub fallback: Option<String>,
    /// Certified lines around `V` on parts of [`Curve::unsolved`] (a walked probability curve's steep end).
    #[serde(default)]
    pub brackets: Vec<Bracket>,
}

fn sandwich() -> String {
    "sandwich".into()
}

impl Curve {
    /// `V(x)` read off the curve (linear interpolation between the vertices, or the last vertex at or left of
    /// `x` on a staircase); `None` outside the feasible part.
    pub fn value_at(&self, x: f64) -> Option<f64> {
        let v = &self.vertices;
        let [lo, hi] = self.feasible?;
        if self.steps {
            if v.is_empty() || x < lo || x > hi || self.unsolved.iter().any(|u| x > u[0] && x < u[1]) {
                return None;
            }
            return v.iter().rev().find(|p| p[0] <= x).map(|p| p[1]);
        }
        if v.is_empty() || x < lo - 1e-12 * lo.abs().max(1.0) || x > hi + 1e-12 * hi.abs().max(1.0) {
            return None;
        }
        if self.unsolved.iter().any(|&[a, b]| x > a && x < b) {
            return None;
        }
        if v.len() == 1 {
            return Some(v[0][1]);
        }
        let k = v.partition_point(|p| p[0] < x).clamp(1, v.len() - 1);
        let ([x0, y0], [x1, y1]) = (v[k - 1], v[k]);
        if x1 <= x0 {
            return Some(y1);
        }
        Some(y0 + (y1 - y0) * (x - x0) / (x1 - x0))
    }
}

/// A second parameter: one curve of the first parameter per value of the second.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Surface {
    /// The second parameter (one row per value).
    pub parameter: Parameter,
    /// Its key.
    pub key: String,
    /// The base experiment's value of the second parameter.
    pub base: f64,
    /// The rows: the value of the second parameter and the exact curve of the first along it.
    pub rows: Vec<SurfaceRow>,
    /// Solves in all.
    pub solves: u64,
    /// Wall-clock seconds in all (with the one setup).
    pub seconds: f64,
}

/// One row of a [`Surface`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SurfaceRow {
    /// The second parameter's value.
    pub y: f64,
    /// The exact curve of the first parameter at it.
    pub curve: Curve,
}

/// tradeoff.json: a curve, or a surface (a curve per row).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TradeoffReport {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The planner's version.
    pub planner_version: String,
    /// The experiment file; `null` for one built in code.
    pub experiment: Option<String>,
    /// The one-parameter curve (`null` for a surface).
    pub curve: Option<Curve>,
    /// The two-parameter surface (`null` for a curve).
    pub surface: Option<Surface>,
}

impl TradeoffReport {
    /// The report of `curve` or `surface` on `exp`.
    pub fn new(exp: &Experiment, curve: Option<Curve>, surface: Option<Surface>) -> Self {
        TradeoffReport {
            schema_version: SCHEMA_VERSION,
            planner_version: env!("CARGO_PKG_VERSION").to_string(),
            experiment: exp.file.as_ref().map(|f| f.display().to_string()),
            curve,
            surface,
        }
    }
}

/// The JSON Schema of tradeoff.json.
pub fn schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(TradeoffReport)).unwrap_or_default()
}

/// The model, the product and its pruning, built once; the task's LP re-solved with changed right-hand sides,
/// each solve warm started from the earlier ones ([`lp_solver::solve_warm`]) unless [`Session::warm_starts`] is
/// off.
pub struct Session {
    /// The task as planned: every solve starts from it and moves the right-hand sides it is given.
    base: Task,
    /// The experiment of the task, without its `[tradeoff]` table: what the tasks without one bound are
    /// resolved from ([`Session::relaxed`]).
    experiment: Experiment,
    /// Per bound of the task, the task without that bound (resolved on first use).
    relaxed: Vec<Option<Task>>,
    model: Model,
    product: Product,
    /// The pruning for the specs' acceptance, before any restriction for sure specs.
    pruned: Pruned,
    /// Per set of sure specs (indices, increasing): the pruning for them ([`sure_pruning`]) and its warm start.
    /// The empty set is the unrestricted pruning.
    variants: Vec<(Vec<usize>, Pruned, WarmStart)>,
    /// Whether solves reuse the earlier solves' work (default `true`; `false` measures cold solves).
    pub warm_starts: bool,
    /// Seconds of the setup stages.
    pub setup_seconds: f64,
    /// LP solves so far.
    pub solves: u64,
    /// Solver seconds so far.
    pub solve_seconds: f64,
    /// The decomposition's Gauss-Seidel sweeps so far.
    pub sweeps: u64,
    /// The policy of the last largest-probability solve ([`Session::max_probability_bracket`]), when it gave one.
    max_policy: Option<Policy>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("solves", &self.solves)
            .field("warm_starts", &self.warm_starts)
            .finish_non_exhaustive()
    }
}

/// One solve's numbers.
struct Solved {
    status: LpStatus,
    solution: LpSolution,
    certificate: Option<Certificate>,
    evaluation: Option<Evaluation>,
    seconds: f64,
}

impl Session {
    /// Builds the model, the task, the product and the pruning of `exp`, telling `observer`; solves warm
    /// started when `warm_starts`.
    ///
    /// # Errors
    /// Bad input, as [`crate::plan`].
    pub fn new(exp: &Experiment, warm_starts: bool, observer: &dyn Observer) -> Result<Session, Error> {
        let t = Instant::now();
        let mut pipe = Pipeline::observed(observer);
        let model = pipe.model(exp)?;
        let task = pipe.resolve(exp, &model)?;
        let product = pipe.product(&model, &task, crate::product_mode(task.prune_mode()))?;
        // The task's own sure specs must not restrict the pruning of points that ask for less.
        let pruned = pipe.prune(&product, &task.without_sure(), task.prune_mode());
        let mut experiment = exp.clone();
        experiment.tradeoff = None;
        Ok(Session {
            relaxed: vec![None; task.bounds().len()],
            base: task,
            experiment,
            model,
            product,
            pruned,
            variants: Vec::new(),
            warm_starts,
            setup_seconds: t.elapsed().as_secs_f64(),
            solves: 0,
            solve_seconds: 0.0,
            sweeps: 0,
            max_policy: None,
        })
    }

    /// The task the session started from.
    pub fn task(&self) -> &Task {
        &self.base
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The base task with `assign` applied.
    fn assigned(&self, assign: &[(Slot, f64)]) -> Task {
        let mut task = self.base.clone();
        for &(slot, x) in assign {
            task.set_slot(slot, x);
        }
        task
    }

    /// The index in [`Session::variants`] for `task`'s sure specs, built on first use.
    fn variant(&mut self, task: &Task) -> usize {
        let sure = task.sure();
        match self.variants.iter().position(|(s, _, _)| *s == sure) {
            Some(k) => k,
            None => {
                let pruned = sure_pruning(&self.product, self.pruned.clone(), &sure);
                self.variants.push((sure, pruned, WarmStart::new()));
                self.variants.len() - 1
            }
        }
    }

    /// Runs `run` on the pruning and warm start of `task`'s variant (cleared first unless
    /// [`Session::warm_starts`]), counting the solve.
    fn run_lp<T>(
        &mut self,
        task: &Task,
        run: impl FnOnce(&mut Pipeline<'_>, &Product, &Pruned, &mut WarmStart) -> Result<T, Error>,
    ) -> Result<T, Error> {
        let k = self.variant(task);
        let Session { product, variants, warm_starts, .. } = self;
        let (_, pruned, warm) = &mut variants[k];
        if !*warm_starts {
            warm.clear();
        }
        let mut pipe = Pipeline::new();
        let t = Instant::now();
        let out = run(&mut pipe, product, pruned, warm);
        self.solves += 1;
        self.solve_seconds += t.elapsed().as_secs_f64();
        out
    }

    /// Solves the task with the right-hand sides of `assign` ([`Pipeline::solve`]: sure specs on the
    /// almost-sure part of the product, or proven infeasible), evaluates and certifies an optimal policy.
    fn solve(&mut self, assign: &[(Slot, f64)]) -> Result<Solved, Error> {
        let task = self.assigned(assign);
        self.solve_task(&task)
    }

    /// [`Pipeline::solve_certified`] of `task` on its variant.
    fn solve_task(&mut self, task: &Task) -> Result<Solved, Error> {
        let t = Instant::now();
        let certified =
            self.run_lp(task, |pipe, product, pruned, warm| pipe.solve_certified(task, product, pruned, Some(warm)))?;
        self.sweeps += sweeps_of(&certified.solution.stats);
        let Certified { solution, certificate, evaluation, .. } = certified;
        Ok(Solved { status: solution.status, solution, certificate, evaluation, seconds: t.elapsed().as_secs_f64() })
    }

    /// The base task without bound `i`, resolved from the experiment on first use.
    fn relaxed_task(&mut self, i: usize) -> Result<Task, Error> {
        if let Some(task) = &self.relaxed[i] {
            return Ok(task.clone());
        }
        let mut exp = self.experiment.clone();
        exp.bounds.remove(i);
        let task = Pipeline::new().resolve(&exp, &self.model)?;
        self.relaxed[i] = Some(task.clone());
        Ok(task)
    }

    /// Solves the task without bound `i`, with the other right-hand sides of `assign` (slots of the base task,
    /// none of them bound `i`). When its answer is certified, also returns where bound `i` goes slack: the
    /// expected cost of the bounded cost under the optimal policy without the bound, plus its evaluation's error
    /// bound (that policy meets every budget from there on, and no policy does better than it with any budget).
    fn solve_without(&mut self, i: usize, assign: &[(Slot, f64)]) -> Result<(Solved, Option<f64>), Error> {
        let mut task = self.relaxed_task(i)?;
        for &(slot, x) in assign {
            let slot = match slot {
                Slot::Bound(k) if k > i => Slot::Bound(k - 1),
                other => other,
            };
            task.set_slot(slot, x);
        }
        let cost = self.base.bounds()[i].bound.cost.as_usize();
        let solved = self.solve_task(&task)?;
        let certified = solved.status == LpStatus::Optimal && solved.certificate.as_ref().is_some_and(|c| c.certified);
        let at = solved
            .evaluation
            .as_ref()
            .filter(|_| certified)
            .map(|e| e.costs[cost] + e.error_bounds.costs[cost])
            .filter(|at| at.is_finite());
        Ok((solved, at))
    }

    /// The smallest expected value of bound `i`'s cost under the other constraints (of `assign`): an LP of its
    /// own. `None` when those constraints are infeasible or the solve fails.
    fn min_cost(&mut self, i: usize, assign: &[(Slot, f64)]) -> Result<Option<f64>, Error> {
        let task = self.assigned(assign);
        let settings = task.solver().lp_settings();
        let solution = self.run_lp(&task, |pipe, product, pruned, warm| {
            let mut problem = task.problem(product, Some(&pruned.keep_choice));
            problem.objective = problem.bounds[i].cost;
            problem.sense = Sense::Minimize;
            problem.bounds.remove(i);
            pipe.solve_problem(&task, &problem, &settings, Some(warm))
        })?;
        self.sweeps += sweeps_of(&solution.stats);
        Ok(Some(solution).filter(|s| s.status.is_optimal()).map(|s| s.objective))
    }

    /// The largest probability of the spec or chance bound `slot` under the other constraints (of `assign`):
    /// an LP of its own ([`lp_solver::max_reach_probability`]). `None` when those constraints are infeasible or
    /// the solve fails, or `slot` is a budget.
    fn max_probability(&mut self, slot: Slot, assign: &[(Slot, f64)]) -> Result<Option<f64>, Error> {
        Ok(self.max_probability_bracket(slot, assign)?.filter(|b| b.0 == b.1).map(|b| b.0))
    }

    /// As [`Session::max_probability`], with the bracket `[probability, upper bound]` of a solve that ended
    /// almost optimal (within 100 times the gap tolerance; `[p, p]` when optimal). The policy that reaches the
    /// probability is kept in [`Session::max_policy`].
    fn max_probability_bracket(&mut self, slot: Slot, assign: &[(Slot, f64)]) -> Result<Option<(f64, f64)>, Error> {
        let Some(j) = slot.reach_row(self.base.specs().len()) else { return Ok(None) };
        let mut task = self.assigned(assign);
        task.set_slot(slot, 0.0);
        let settings = task.solver().lp_settings();
        let file = task.file_name();
        let best = self.run_lp(&task, |_, product, pruned, warm| {
            let problem = task.problem(product, Some(&pruned.keep_choice));
            let small = pruned.keep_choice.iter().filter(|&&k| k).count() <= crate::LP_RETRY_MAX_VARIABLES;
            let lp = lp_solver::LpSettings { method: lp_solver::Method::Lp, ..settings.clone() };
            match lp_solver::max_reach_probability(&problem, j, &settings, warm) {
                // The decomposition's pricing can crawl where the probability, not a cost, is the objective (every
                // policy ties on cost): the LP then answers, up to the size where the LP is retried after a failed
                // decomposition; the boundary it gives is checked by a solve there. Beyond, the bisection. A
                // decomposition that stops short of optimal (almost optimal, its bound 1e-9 away) is retried too.
                Err(_) if settings.method != lp_solver::Method::Lp && small => {
                    lp_solver::max_reach_probability(&problem, j, &lp, &mut WarmStart::new())
                }
                Ok(b)
                    if settings.method != lp_solver::Method::Lp
                        && small
                        && !matches!(b.status, LpStatus::Optimal | LpStatus::Infeasible) =>
                {
                    match lp_solver::max_reach_probability(&problem, j, &lp, &mut WarmStart::new()) {
                        Ok(l) if l.status == LpStatus::Optimal => Ok(l),
                        _ => Ok(b),
                    }
                }
                other => other,
            }
            .map_err(|source| Error::Solver { file, source })
        })?;
        self.sweeps += sweeps_of(&best.stats);
        self.max_policy = best.policy.map(|(policy, _)| policy);
        Ok(match best.status {
            LpStatus::Optimal => Some((best.probability, best.probability)),
            LpStatus::AlmostOptimal if best.upper_bound.is_finite() => {
                Some((best.probability, best.upper_bound.max(best.probability)))
            }
            _ => None,
        })
    }

    /// The [`Bracket`]s of a walked probability curve's uncertified end `(a, b)`: the lower lines from the
    /// certified piece that ends at `a` and from the walk's `lines` (their upper envelope); the upper lines from
    /// feasible points, the exact evaluations of policies that reach past `a` (a solve's at `b`, or failing that
    /// at 90% and then 50% of the way from `a`, and the largest probability's, [`Session::max_policy`]): `V` is
    /// convex and mixtures of two policies reach every point between them, so `V` lies below the lower convex
    /// hull of those points and the certified piece's end. One bracket wherever both lines stay the same; empty
    /// when there is no such piece or no such policy.
    fn steep_end(
        &mut self,
        slot: Slot,
        pieces: &[Piece],
        lines: &[lp_solver::LowerLine],
        a: f64,
        b: f64,
    ) -> Result<Vec<Bracket>, Error> {
        let Some(p) = pieces.iter().rev().find(|p| p.to == a && p.to > p.from) else { return Ok(Vec::new()) };
        let Some(gap) = p.gap else { return Ok(Vec::new()) };
        // The lower lines, as `(value at a, slope)`: the certified piece's, lowered by its gap, and the walk's
        // Lagrangian bounds at its uncertified vertices.
        let mut lows = vec![(p.value_to - gap, p.slope - gap / (p.to - p.from))];
        lows.extend(lines.iter().map(|l| (l.value + l.slope * (a - l.at), l.slope)));
        let target = match slot {
            Slot::Spec(j) => j,
            Slot::Chance(k) => self.base.chance_target(k),
            _ => return Ok(Vec::new()),
        };
        let k = self.base.objective().as_usize();
        // `(probability less its error bound, cost plus its error bound)` of a policy's exact evaluation, when it
        // reaches past `a`.
        let corner = |e: &Evaluation| -> Option<(f64, f64)> {
            let reach = e.reach_probabilities[target] - e.error_bounds.reach_probabilities[target];
            let cost = e.costs[k] + e.error_bounds.costs[k];
            (reach > a && cost.is_finite()).then_some((reach, cost))
        };
        let point = |product: &Product, policy: &Policy| corner(&Pipeline::new().evaluate(product, policy).ok()?);
        let mut points = Vec::new();
        // The solve at `b` may stop short of optimal there (almost optimal: its policy is still a policy, and its
        // exact evaluation is what the line needs); failing that, nearer `a`.
        for f in [1.0, 0.9, 0.5] {
            let solved = self.solve(&[(slot, a + f * (b - a))])?;
            let found = match (solved.evaluation.as_ref(), solved.solution.policy.as_ref()) {
                (Some(e), _) => corner(e),
                (None, Some(policy)) => point(&self.product, policy),
                (None, None) => None,
            };
            if let Some(q) = found {
                points.push(q);
                break;
            }
        }
        if let Some(q) = self.max_policy.as_ref().and_then(|policy| point(&self.product, policy)) {
            points.push(q);
        }
        // The chords start at the certified piece's end, the master's mixture there, whose value may lie the
        // columns' evaluation allowance above the master's (in value, and through the slope in probability).
        let start = p.value_to
            + lp_solver::EVALUATION_ALLOWANCE * (p.value_to.abs().max(1.0) + p.slope.abs() * a.abs().max(1.0));
        let upper = chords((a, start), points, b);
        let Some(end) = upper.last().map(|s| s.1.0) else { return Ok(Vec::new()) };
        let lower = envelope(&lows, a, end);
        // One bracket wherever both the upper chord and the lower envelope's line stay the same.
        let mut cuts: Vec<f64> = upper.iter().map(|s| s.0.0).chain(lower.iter().map(|l| l.0)).chain([end]).collect();
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        Ok(cuts
            .windows(2)
            .filter(|w| w[1] > w[0])
            .filter_map(|w| {
                let (x0, mid) = (w[0], 0.5 * (w[0] + w[1]));
                let (u, v) = *upper.iter().find(|s| s.0.0 <= mid && mid <= s.1.0)?;
                let slope = (v.1 - u.1) / (v.0 - u.0);
                let (_, i) = *lower.iter().rev().find(|l| l.0 <= mid)?;
                let (value, low_slope) = lows[i];
                Some(Bracket {
                    from: x0,
                    to: w[1],
                    lower: Line { value: value + low_slope * (x0 - a), slope: low_slope },
                    upper: Line { value: u.1 + slope * (x0 - u.0), slope },
                })
            })
            .collect())
    }

    /// The objective's cost name.
    fn objective_name(&self) -> String {
        self.base.objective_name().to_string()
    }
}

/// Whether a solve's certificate holds, with a gap no more negative than `tol`.
fn certified_within(s: &Solved, tol: f64) -> bool {
    s.certificate.as_ref().is_some_and(|c| c.certified && c.gap.is_none_or(|g| g >= -tol))
}

/// A certificate's gap and worst violation, for messages.
fn gap_text(c: &Certificate) -> String {
    let gap = c.gap.map_or("no bound on the optimum".to_string(), |g| format!("gap {g:.1e}"));
    format!("{gap}, worst violation {:.1e}, tolerance {:.0e}", c.worst_violation(), c.tolerance)
}

/// The Gauss-Seidel sweeps of a solve (0 for the LP method).
fn sweeps_of(stats: &lp_solver::MethodStats) -> u64 {
    match *stats {
        lp_solver::MethodStats::Decomposition { sweeps, .. } => sweeps as u64,
        lp_solver::MethodStats::Lp { bound_sweeps, .. } => bound_sweeps as u64,
    }
}

/// A solved point of the recursion in the convex orientation: `w = sign * V`, `s = dW/dx`.
#[derive(Clone, Copy, Debug)]
struct Tangent {
    x: f64,
    w: f64,
    s: f64,
}

/// What the solve without the varied budget says.
enum Relaxed {
    /// The budget goes slack at this point (`s = 0`): the curve is flat to its right.
    Slack(Tangent),
    /// The other constraints cannot be met: no budget is feasible.
    Infeasible,
    /// Not known (not a budget, or the solve was not certified).
    Unknown,
}

/// The state of one curve's computation.
struct Builder<'s> {
    session: &'s mut Session,
    slot: Slot,
    fixed: Vec<(Slot, f64)>,
    sign: f64,
    tol: f64,
    points: Vec<CurvePoint>,
    breakpoints: Vec<Breakpoint>,
    /// Intervals between solved points where the probes failed, with the solved ends' values.
    unsolved: Vec<([f64; 2], [f64; 2])>,
    /// The session's solves before this curve (a surface's rows share the session).
    solves0: u64,
    warnings: Vec<String>,
    progress: &'s mut dyn FnMut(&CurvePoint),
}

impl Builder<'_> {
    fn tol_at(&self, w: f64) -> f64 {
        self.tol * w.abs().max(1.0)
    }

    /// Solves at `x`; returns the tangent when optimal.
    fn probe(&mut self, x: f64, role: &str) -> Result<(Option<Tangent>, LpStatus), Error> {
        let mut assign = self.fixed.clone();
        assign.push((self.slot, x));
        let s = match self.session.solve(&assign) {
            Ok(s) => s,
            Err(Error::Solver { source, .. }) => {
                // The solver gave up on this right-hand side (near the boundary the decomposition's pricing can
                // fail to converge): an unsolved point, not the end of the curve.
                self.warnings.push(format!("{} = {x}: the solver failed: {source}", self.key()));
                let point = CurvePoint::failed(x, role);
                (self.progress)(&point);
                self.points.push(point);
                return Ok((None, LpStatus::NumericalError));
            }
            Err(e) => return Err(e),
        };
        // A point of the curve must be optimal and certified, whatever the sense, with a gap that is no more
        // negative than the tolerance: a bound on the optimum beyond the policy's exact value means the policy
        // is (slightly) infeasible, as happens next to a boundary where the slope is huge, and its dual is no
        // slope of the curve.
        let sense_min = self.sign > 0.0;
        let optimal = s.status == LpStatus::Optimal && self.certified(&s);
        let slope = optimal.then(|| match self.slot {
            Slot::Bound(i) => {
                let d = s.solution.bound_duals[i];
                if sense_min { -d } else { d }
            }
            // At probability 1 the solve ran on the policies that meet the spec surely, without the bound (see
            // [`Session::solve`]), so it has no dual; the feasible set ends there and `V` rises without bound to
            // its right: the one-sided slope is infinite.
            Slot::Spec(_) | Slot::Chance(_) if x >= 1.0 => self.sign * f64::INFINITY,
            Slot::Spec(_) | Slot::Chance(_) => {
                let d = self.slot.reach_row(self.session.base.specs().len()).map_or(0.0, |j| s.solution.reach_duals[j]);
                if sense_min { d } else { -d }
            }
            // A staircase: flat between the budgets where it jumps ([`budget_steps`]).
            Slot::ChanceBudget(_) => 0.0,
        });
        let value = optimal.then_some(s.solution.objective);
        let point = CurvePoint {
            x,
            role: role.to_string(),
            status: s.status.as_str().to_string(),
            value,
            slope,
            gap: s.certificate.as_ref().and_then(|c| c.gap),
            certified: s.certificate.as_ref().map(|c| c.certified),
            seconds: s.seconds,
        };
        (self.progress)(&point);
        self.points.push(point);
        if !optimal && !s.status.is_infeasible() {
            let why = match (&s.certificate, s.status) {
                (Some(c), LpStatus::Optimal) => format!("optimal but not certified ({})", gap_text(c)),
                (Some(c), status) => format!("{status} ({})", gap_text(c)),
                (None, status) => status.to_string(),
            };
            self.warnings.push(format!("{} = {x}: the solve ended {why}", self.key()));
        }
        let t = match (value, slope) {
            (Some(v), Some(sl)) => Some(Tangent { x, w: self.sign * v, s: self.sign * sl }),
            _ => None,
        };
        Ok((t, s.status))
    }

    /// Whether a solve's certificate holds, with a gap no more negative than the tolerance.
    fn certified(&self, s: &Solved) -> bool {
        certified_within(s, self.tol)
    }

    /// Where bound `i` goes slack, from a solve without it ([`Session::solve_without`], recorded as a point of
    /// role `slack` at that budget): the curve is flat from there on, at that solve's value.
    fn slack(&mut self, i: usize) -> Result<Relaxed, Error> {
        let (s, at) = match self.session.solve_without(i, &self.fixed) {
            Ok(found) => found,
            // The solver gave up: no slack point, the curve is computed as if there were none.
            Err(Error::Solver { .. }) => return Ok(Relaxed::Unknown),
            Err(e) => return Err(e),
        };
        if s.status.is_infeasible() {
            return Ok(Relaxed::Infeasible);
        }
        let Some(at) = at.filter(|_| self.certified(&s)) else { return Ok(Relaxed::Unknown) };
        let value = s.solution.objective;
        let point = CurvePoint {
            x: at,
            role: "slack".into(),
            status: s.status.as_str().to_string(),
            value: Some(value),
            slope: Some(0.0),
            gap: s.certificate.as_ref().and_then(|c| c.gap),
            certified: s.certificate.as_ref().map(|c| c.certified),
            seconds: s.seconds,
        };
        (self.progress)(&point);
        self.points.push(point);
        Ok(Relaxed::Slack(Tangent { x: at, w: self.sign * value, s: 0.0 }))
    }

    fn key(&self) -> String {
        self.session.base.with_names(|n| Parameter::of(self.slot, n)).key()
    }

    /// The feasibility boundary by an LP of its own, with the varied budget at `x` (a probability's is not
    /// used): the least expected cost of a budget, the largest probability of a spec or chance bound, and the
    /// method's name. `None` when that LP is infeasible or its solver gives up (a warning: the bisection is
    /// the fallback).
    fn boundary_lp(&mut self, x: f64) -> Result<Option<(f64, &'static str)>, Error> {
        let found = match self.slot {
            Slot::Bound(i) => {
                let mut assign = self.fixed.clone();
                assign.push((self.slot, x));
                self.session.min_cost(i, &assign).map(|v| v.map(|v| (v, "min_cost")))
            }
            slot => self.session.max_probability(slot, &self.fixed).map(|v| v.map(|v| (v, "max_probability"))),
        };
        match found {
            Err(Error::Solver { source, .. }) => {
                self.warnings.push(format!(
                    "{}: the feasibility boundary's own LP failed ({source}); found by bisection instead",
                    self.key()
                ));
                Ok(None)
            }
            other => other,
        }
    }

    /// The sandwich recursion on `[a, c]` (iterative, depth first, left to right). `width` is the curve's
    /// interval: points closer than `1e-9` of it, or of their own size (on `[0, 1e9]` a kink at 3 is still
    /// found to 3e-9), are not told apart. `flat` is the slack point of a budget when `c` lies beyond it: `c` is
    /// then no solve but that point's flat tangent moved to the interval's end, and an interval beyond the slack
    /// point is split there, never solved.
    fn refine(&mut self, a: Tangent, c: Tangent, width: f64, flat: Option<Tangent>) -> Result<(), Error> {
        let xtol = |p: f64, q: f64| 1e-9 * width.min(p.abs().max(q.abs()).max(1.0));
        let mut stack = vec![(a, c)];
        while let Some((a, c)) = stack.pop() {
            if c.x - a.x <= xtol(a.x, c.x) {
                continue;
            }
            // a's tangent through c (or c's through a): V is that line on [a, c].
            let at_c = a.w + a.s * (c.x - a.x);
            let at_a = c.w - c.s * (c.x - a.x);
            if (at_c - c.w).abs() <= self.tol_at(c.w) || (at_a - a.w).abs() <= self.tol_at(a.w) {
                continue;
            }
            if (self.session.solves - self.solves0) as usize >= MAX_SOLVES {
                self.warnings
                    .push(format!("stopped after {MAX_SOLVES} solves: the curve is not exact on [{}, {}]", a.x, c.x));
                self.unsolved.push(([a.x, self.sign * a.w], [c.x, self.sign * c.w]));
                continue;
            }
            // The tangents' intersection: a.w + a.s (m - a.x) = c.w + c.s (m - c.x).
            let denom = c.s - a.s;
            let mut m = if denom > 0.0 { (a.w - c.w + c.s * c.x - a.s * a.x) / denom } else { f64::NAN };
            let mut intersection = m.is_finite() && m - a.x > xtol(a.x, m) && c.x - m > xtol(m, c.x);
            if !intersection {
                // Inconsistent duals (rounding): split in the middle.
                m = 0.5 * a.x + 0.5 * c.x;
            }
            if let Some(f) = flat.filter(|f| c.x > f.x && m >= f.x) {
                // Beyond the slack point the curve is known: split there.
                stack.push((f, c));
                stack.push((a, f));
                continue;
            }
            let line = (a.w + a.s * (m - a.x)).max(c.w + c.s * (m - c.x));
            let (mut t, _) = self.probe(m, "probe")?;
            let mid = 0.5 * a.x + 0.5 * c.x;
            if t.is_none()
                && intersection
                && (mid - m).abs() > xtol(mid, m)
                && flat.is_none_or(|f| c.x <= f.x || mid < f.x)
            {
                // The solver failed at the intersection: the middle may solve, and splits the interval as well.
                m = mid;
                t = self.probe(m, "probe")?.0;
                intersection = false;
            }
            let Some(t) = t else {
                // The curve is not known between a and c: say so rather than draw a line.
                self.warnings.push(format!(
                    "{}: the curve is not known on ({}, {}): the solves failed",
                    self.key(),
                    a.x,
                    c.x
                ));
                self.unsolved.push(([a.x, self.sign * a.w], [c.x, self.sign * c.w]));
                continue;
            };
            // Two-sided: with exact slopes the solved value is never below the tangents (V is convex); a value
            // below them by more than the tolerance means a slope is off (a dual of the solver's accuracy at a
            // steep, nearly degenerate point), and accepting it would draw the tangents above the curve.
            if intersection && (t.w - line).abs() <= self.tol_at(t.w) {
                let (gap, certified) = self.points.last().map_or((None, false), |p| (p.gap, p.certified == Some(true)));
                self.breakpoints.push(Breakpoint {
                    x: m,
                    value: self.sign * t.w,
                    left_slope: self.sign * a.s,
                    right_slope: self.sign * c.s,
                    gap,
                    certified,
                    jump: None,
                    within: None,
                });
                continue;
            }
            stack.push((t, c));
            stack.push((a, t));
        }
        Ok(())
    }
}

/// The exact curve of `parameter` on `[from, to]` for `exp`, with the other right-hand sides as in `exp`
/// (warm started unless the experiment's `[tradeoff]` table turns `warm_starts` off). `observer` hears the
/// setup stages; `progress` is told of each solve. A chance bound's budget gives a staircase
/// ([`Curve::steps`], [`budget_steps`]).
///
/// # Errors
/// Bad input: an unknown parameter, an interval outside the parameter's domain or empty; as [`crate::plan`].
pub fn curve(
    exp: &Experiment,
    parameter: &Parameter,
    from: f64,
    to: f64,
    observer: &dyn Observer,
    progress: &mut dyn FnMut(&CurvePoint),
) -> Result<Curve, Error> {
    let flags = StudyFlags { vary: Some(parameter.clone()), from: Some(from), to: Some(to), ..StudyFlags::default() };
    let study = exp.study(&flags)?;
    let first = &study.first;
    if let Slot::ChanceBudget(k) = first.slot {
        return budget_steps(exp, &first.parameter, k, &[], first.from, first.to, observer, progress);
    }
    let mut session = Session::new(exp, study.warm_starts, observer)?;
    one_curve(&mut session, &first.parameter, first.slot, first.from, first.to, progress)
}

/// A one-parameter curve on a built session: the basis walk ([`walk_curve`]) where it applies, else the
/// sandwich ([`curve_in`]).
fn one_curve(
    session: &mut Session,
    parameter: &Parameter,
    slot: Slot,
    from: f64,
    to: f64,
    progress: &mut dyn FnMut(&CurvePoint),
) -> Result<Curve, Error> {
    let why = match walk_curve(session, parameter, slot, from, to) {
        Ok(Ok(c)) => return Ok(c),
        Ok(Err(why)) => why,
        // The solver gave up inside the walk (its first solve, a pricing solve, the largest probability's LP):
        // the sandwich, whose solves fail one by one, instead.
        Err(Error::Solver { source, .. }) => Some(format!("the basis walk's solver failed: {source}")),
        Err(e) => return Err(e),
    };
    let mut c = curve_in(session, parameter, slot, &[], from, to, progress)?;
    c.fallback = why;
    Ok(c)
}

/// The exact curve of `parameter` on `[from, to]` by the decomposition's walk over its master's bases
/// ([`lp_solver::parametric_curve`]): a list of pieces, each certified to the solver's gap tolerance, with the
/// breakpoints where the master's basis changes and the slopes its duals. Model, product and pruning are built
/// once, as for [`curve`]. A budget whose `from` is infeasible starts at the feasibility boundary (the least
/// expected cost under the other constraints, an LP of its own); a probability's curve ends where the bounds
/// cannot be met ([`lp_solver::ParametricCurve::reached`]). Minimisation with the decomposition only; a
/// probability of 1 (a sure spec) is not part of the walk.
///
/// # Errors
/// As [`curve`]; a maximising task is [`lp_solver::Error::DecompositionCannotMaximize`].
pub fn exact_curve(
    exp: &Experiment,
    parameter: &Parameter,
    from: f64,
    to: f64,
    observer: &dyn Observer,
) -> Result<lp_solver::ParametricCurve, Error> {
    let flags = StudyFlags { vary: Some(parameter.clone()), from: Some(from), to: Some(to), ..StudyFlags::default() };
    let study = exp.study(&flags)?;
    let mut session = Session::new(exp, study.warm_starts, observer)?;
    let first = &study.first;
    let (slot, mut from, to) = (first.slot, first.from, first.to);
    let row = match slot {
        Slot::Bound(i) => lp_solver::CurveRow::Bound(i),
        Slot::Spec(_) | Slot::Chance(_) => {
            lp_solver::CurveRow::Reach(slot.reach_row(session.base.specs().len()).unwrap_or_default())
        }
        Slot::ChanceBudget(_) => {
            return Err(Error::Field {
                file: exp.file_name(),
                field: parameter.key(),
                message: "a chance bound's budget gives a staircase, not a piecewise-linear curve: use `curve`".into(),
            });
        }
    };
    if let Slot::Bound(i) = slot
        && let Some(min) = session.min_cost(i, &[])?
    {
        from = from.max(min);
    }
    let mut task = session.assigned(&[(slot, from)]);
    if slot.is_probability() {
        task.set_slot(slot, from.min(1.0 - 1e-12));
    }
    let settings = task.solver().lp_settings();
    let file = task.file_name();
    let to = to.max(from);
    session.run_lp(&task, |_, product, pruned, warm| {
        let problem = task.problem(product, Some(&pruned.keep_choice));
        lp_solver::parametric_curve(&problem, &settings, row, from, to, warm)
            .map_err(|source| Error::Solver { file, source })
    })
}

/// The curve of `slot` on `[from, to]` by the decomposition's basis walk ([`lp_solver::parametric_curve`]),
/// as a [`Curve`] of method `basis_walk`; `Err(None)` where the walk does not apply (a maximising task, the LP
/// method, a parameter it does not vary, a budget whose boundary is not solved) or its first solve is not
/// optimal, `Err(Some(why))` where it stops short: the sandwich is the fallback there. A budget below its
/// feasibility boundary (the least expected cost, an LP of its own) starts there; a
/// probability above the largest feasible one ([`lp_solver::max_reach_probability`]) ends there. Pieces the
/// walk does not certify are [`Curve::unsolved`], with a warning.
fn walk_curve(
    session: &mut Session,
    parameter: &Parameter,
    slot: Slot,
    from: f64,
    to: f64,
) -> Result<Result<Curve, Option<String>>, Error> {
    let t0 = Instant::now();
    let (solves0, sweeps0, solve_seconds0) = (session.solves, session.sweeps, session.solve_seconds);
    let row = match slot.reach_row(session.base.specs().len()) {
        _ if from >= 1.0 && slot.is_probability() => return Ok(Err(None)),
        Some(j) => lp_solver::CurveRow::Reach(j),
        None => match slot {
            Slot::Bound(i) => lp_solver::CurveRow::Bound(i),
            // A staircase ([`budget_steps`]), never walked.
            _ => return Ok(Err(None)),
        },
    };
    let task = session.assigned(&[]);
    let settings = task.solver().lp_settings();
    let k = session.variant(&task);
    if !lp_solver::curve_by_decomposition(
        &task.problem(&session.product, Some(&session.variants[k].1.keep_choice)),
        &settings,
    ) {
        return Ok(Err(None));
    }
    let key = parameter.key();
    let (mut lo, mut hi) = (from, to);
    let mut boundary = None;
    let mut infeasible = Vec::new();
    if let Slot::Bound(i) = slot {
        match session.min_cost(i, &[])? {
            Some(min) if min > to => return Ok(Err(None)),
            Some(min) if min > from => {
                lo = min;
                boundary = Some(Boundary { at: min, method: "min_cost".into(), solved_at: Some(min) });
                infeasible.push([from, min]);
            }
            Some(_) => {}
            None => return Ok(Err(None)),
        }
    }
    let task = session.assigned(&[(slot, lo)]);
    let file = task.file_name();
    let pc = session.run_lp(&task, |_, product, pruned, warm| {
        let problem = task.problem(product, Some(&pruned.keep_choice));
        lp_solver::parametric_curve(&problem, &settings, row, lo, hi, warm)
            .map_err(|source| Error::Solver { file, source })
    })?;
    if pc.status != LpStatus::Optimal || pc.pieces.is_empty() {
        return Ok(Err(None));
    }
    let mut pieces: Vec<Piece> = pc
        .pieces
        .iter()
        .map(|p| Piece {
            from: p.from,
            to: p.to,
            value_from: p.value_from,
            value_to: p.value_to,
            slope: p.slope,
            gap: Some(p.gap).filter(|g| g.is_finite()),
            slope_error: Some(p.slope_error).filter(|g| g.is_finite()),
            merged: p.merged,
        })
        .collect();
    // The certified kink of each breakpoint, by its position (pieces may be cut at the boundary below).
    let kinks: Vec<(f64, [f64; 2])> =
        pc.pieces.windows(2).zip(&pc.kinks).filter_map(|(w, k)| k.map(|k| (w[0].to, k))).collect();
    let mut warnings = Vec::new();
    let mut unsolved: Vec<[f64; 2]> = Vec::new();
    if slot.is_probability() {
        // Where the walk ends, or where its pieces stop being certified, the largest feasible probability
        // says whether the rest is infeasible.
        let uncertified_end = pieces.last().is_some_and(|p| p.gap.is_none());
        if pc.reached < to || uncertified_end {
            if let Some((lower, upper)) =
                session.max_probability_bracket(slot, &[])?.filter(|&(m, _)| m >= lo && m < to)
            {
                // A bracket (a solve that ended almost optimal) that holds the walk's end: the boundary is
                // there, to the bracket's width.
                let tol = 1e-9 * lower.abs().max(1.0);
                let inside =
                    upper > lower && !uncertified_end && pc.reached >= lower - tol && pc.reached <= upper + tol;
                let max = if inside { pc.reached } else { lower };
                pieces.retain(|p| p.from < max);
                if let Some(last) = pieces.last_mut().filter(|p| p.to > max) {
                    last.value_to = last.value_from + last.slope * (max - last.from);
                    last.to = max;
                }
                hi = max;
                infeasible.push([max, to]);
                boundary =
                    Some(Boundary { at: max, method: "max_probability".into(), solved_at: Some(pc.reached.min(max)) });
            }
        }
    }
    let reached = pieces.last().map_or(lo, |p| p.to);
    // The walk's end and the largest probability's solve agree to their own accuracy: the curve ends there.
    if hi < to && hi - reached <= 1e-9 * hi.abs().max(1.0) {
        hi = reached;
    }
    // A walk that ends within round-off of `to` (a probability curve's last pivot at `1 - 1e-16`) ends there.
    if hi == to
        && reached < hi
        && hi - reached <= 1e-12 * hi.abs().max(1.0)
        && let Some(last) = pieces.last_mut()
    {
        last.value_to += last.slope * (hi - last.to);
        last.to = hi;
    }
    let reached = pieces.last().map_or(lo, |p| p.to);
    if reached < hi {
        return Ok(Err(Some(format!(
            "the basis walk stopped at {key} = {reached}, short of {hi} (a failed pivot or no certified piece): the \
             sampled curve instead"
        ))));
    }
    for p in pieces.iter().filter(|p| p.gap.is_none()) {
        match unsolved.iter_mut().find(|u| u[1] == p.from) {
            Some(u) => u[1] = p.to,
            None => unsolved.push([p.from, p.to]),
        }
    }
    unsolved.sort_by(|a, b| a[0].total_cmp(&b[0]));
    for u in unsolved.iter().filter(|u| u[1] <= reached) {
        warnings.push(format!(
            "{key}: the basis walk did not certify ({}, {}) (its gap, two-sided, exceeds the tolerance): the curve is \
             not known there",
            u[0], u[1]
        ));
    }
    let brackets = match unsolved.last() {
        Some(&[a, b]) if slot.is_probability() && b == reached => {
            session.steep_end(slot, &pieces, &pc.lower_lines, a, b)?
        }
        _ => Vec::new(),
    };
    if let (Some(first), Some(last)) = (brackets.first(), brackets.last()) {
        let at_end = |l: &Line| l.value + l.slope * (last.to - last.from);
        warnings.push(format!(
            "{key}: on ({}, {}) the value lies between certified lines ({} brackets in tradeoff.json): between {} and \
             {} at {}, between {} and {} at {}",
            first.from,
            last.to,
            brackets.len(),
            first.lower.value,
            first.upper.value,
            first.from,
            at_end(&last.lower),
            at_end(&last.upper),
            last.to
        ));
    }
    let rel = |g: Option<f64>, v: f64| g.map(|g| g / v.abs().max(1.0));
    let mut vertices: Vec<[f64; 2]> = pieces.iter().map(|p| [p.from, p.value_from]).collect();
    if let Some(last) = pieces.last().filter(|p| p.to > p.from) {
        vertices.push([last.to, last.value_to]);
    }
    let breakpoints: Vec<Breakpoint> = pieces
        .windows(2)
        .map(|w| {
            let gap = match (w[0].gap, w[1].gap) {
                (Some(a), Some(b)) => Some(a.max(b)),
                _ => None,
            };
            Breakpoint {
                x: w[0].to,
                value: w[0].value_to,
                left_slope: w[0].slope,
                right_slope: w[1].slope,
                gap: rel(gap, w[0].value_to),
                certified: gap.is_some(),
                jump: None,
                within: kinks.iter().find(|k| k.0 == w[0].to).map(|k| k.1),
            }
        })
        .collect();
    let end_point = |x: f64, value: f64, slope: f64, gap: Option<f64>, role: &str| CurvePoint {
        x,
        role: role.into(),
        status: "optimal".into(),
        value: Some(value),
        slope: Some(slope),
        gap: rel(gap, value),
        certified: Some(gap.is_some()),
        seconds: 0.0,
    };
    let mut points = Vec::new();
    let infeasible_point = |x: f64| CurvePoint {
        x,
        role: "end".into(),
        status: LpStatus::Infeasible.as_str().into(),
        value: None,
        slope: None,
        gap: None,
        certified: None,
        seconds: 0.0,
    };
    if lo > from {
        points.push(infeasible_point(from));
    }
    if let (Some(first), Some(last)) = (pieces.first(), pieces.last()) {
        points.push(end_point(
            lo,
            first.value_from,
            first.slope,
            first.gap,
            if lo > from { "boundary" } else { "end" },
        ));
        let role = if hi < to { "boundary" } else { "end" };
        points.push(end_point(last.to, last.value_to, last.slope, last.gap, role));
    }
    if hi < to {
        points.push(infeasible_point(to));
    }
    let slack = match (slot, pieces.last()) {
        (Slot::Bound(_), Some(p)) if p.slope == 0.0 => Some(p.from),
        _ => None,
    };
    let solves = session.solves - solves0;
    let setup = session.setup_seconds;
    let mut curve = Curve {
        parameter: parameter.clone(),
        key,
        objective: session.objective_name(),
        sense: "minimize".into(),
        from,
        to,
        base: session.base.value(slot),
        base_value: None,
        feasible: Some([lo, reached]),
        slack,
        unsolved,
        infeasible,
        boundary,
        vertices,
        stats: CurveStats {
            solves,
            breakpoints: breakpoints.len() as u64,
            seconds: t0.elapsed().as_secs_f64(),
            solve_seconds: session.solve_seconds - solve_seconds0,
            setup_seconds: setup,
            setup_seconds_saved: solves.saturating_sub(1) as f64 * setup,
            warm_starts: true,
            sweeps: session.sweeps - sweeps0 + pc.sweeps as u64,
            pricing_solves: u64::from(pc.pricing_solves) + u64::from(pc.first_iterations),
        },
        breakpoints,
        points,
        tolerance: settings.gap_tolerance,
        warnings,
        steps: false,
        method: "basis_walk".into(),
        pieces,
        slope_tolerance: Some(pc.slope_tolerance),
        fallback: None,
        brackets,
    };
    curve.base_value = curve.value_at(curve.base);
    Ok(Ok(curve))
}

/// The segments, up to `b`, of the lower convex hull of `start` and the feasible `points` `(x, cost)` right of
/// it: the least upper bound on a convex `V` that these points bound from above (mixtures of two policies reach
/// every point of the chord between them). A segment that ends past `b` (a policy that reaches a little past
/// the curve's end) is cut at `b`, on its line.
fn chords(start: (f64, f64), mut points: Vec<(f64, f64)>, b: f64) -> Vec<((f64, f64), (f64, f64))> {
    points.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    let mut hull = vec![start];
    for q in points {
        if hull.last().is_some_and(|l| l.0 >= q.0) {
            continue;
        }
        while hull.len() >= 2 {
            let (u, v) = (hull[hull.len() - 2], hull[hull.len() - 1]);
            // `v` on or above the chord from `u` to `q`: not a vertex of the hull.
            if (v.1 - u.1) * (q.0 - u.0) >= (q.1 - u.1) * (v.0 - u.0) {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(q);
    }
    hull.windows(2)
        .filter(|w| w[0].0 < b)
        .map(|w| {
            let (u, v) = (w[0], w[1]);
            if v.0 <= b { (u, v) } else { (u, (b, u.1 + (v.1 - u.1) / (v.0 - u.0) * (b - u.0))) }
        })
        .collect()
}

/// The upper envelope on `[a, b]` of the lines `(value at a, slope)`: `(from, line)` pairs by increasing
/// `from`, the first at `a`, each line the largest from its `from` to the next one's.
fn envelope(lines: &[(f64, f64)], a: f64, b: f64) -> Vec<(f64, usize)> {
    let at = |i: usize, x: f64| lines[i].0 + lines[i].1 * (x - a);
    // A line below another at both ends is below it on the whole interval.
    let keep: Vec<usize> = (0..lines.len())
        .filter(|&i| {
            !(0..lines.len()).any(|j| {
                j != i
                    && at(j, a) >= at(i, a)
                    && at(j, b) >= at(i, b)
                    && (at(j, a) > at(i, a) || at(j, b) > at(i, b) || j < i)
            })
        })
        .collect();
    let mut xs = vec![a];
    for (n, &i) in keep.iter().enumerate() {
        for &j in &keep[n + 1..] {
            let ds = lines[i].1 - lines[j].1;
            if ds != 0.0 {
                let x = a + (lines[j].0 - lines[i].0) / ds;
                if x > a && x < b {
                    xs.push(x);
                }
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let mut out: Vec<(f64, usize)> = Vec::new();
    for (n, &x) in xs.iter().enumerate() {
        let next = xs.get(n + 1).copied().unwrap_or(b);
        let mid = 0.5 * (x + next);
        let Some(&best) = keep.iter().max_by(|&&i, &&j| at(i, mid).total_cmp(&at(j, mid))) else { break };
        if out.last().is_none_or(|l| l.1 != best) {
            out.push((x, best));
        }
    }
    out
}

/// What a study computes: its curve, or its surface (one curve per value of the second parameter).
#[derive(Debug, Clone, PartialEq)]
pub enum Computed {
    /// One parameter.
    Curve(Box<Curve>),
    /// Two parameters.
    Surface(Surface),
}

/// Computes `study` on `exp` (the product is built once).
///
/// # Errors
/// As [`curve`].
pub fn study(
    exp: &Experiment,
    study: &Study,
    observer: &dyn Observer,
    progress: &mut dyn FnMut(&CurvePoint),
) -> Result<Computed, Error> {
    let t0 = Instant::now();
    let first = &study.first;
    let Some((second, _)) = &study.second else {
        let c = if let Slot::ChanceBudget(k) = first.slot {
            budget_steps(exp, &first.parameter, k, &[], first.from, first.to, observer, progress)?
        } else {
            let mut session = Session::new(exp, study.warm_starts, observer)?;
            one_curve(&mut session, &first.parameter, first.slot, first.from, first.to, progress)?
        };
        return Ok(Computed::Curve(Box::new(c)));
    };
    let rows = surface_rows(exp, study.warm_starts, first, second.slot, &study.second_values(), observer, progress)?;
    Ok(Computed::Surface(Surface {
        parameter: second.parameter.clone(),
        key: second.parameter.key(),
        base: exp.value(second.slot),
        solves: rows.iter().map(|r| r.curve.stats.solves).sum(),
        rows,
        seconds: t0.elapsed().as_secs_f64(),
    }))
}

/// One curve along `first` per value of `second` in `ys`: on one session when neither is a chance bound's
/// budget (the product built once), else on the experiment with the second budget moved, per row.
fn surface_rows(
    exp: &Experiment,
    warm_starts: bool,
    first: &crate::study::Axis,
    second: Slot,
    ys: &[f64],
    observer: &dyn Observer,
    progress: &mut dyn FnMut(&CurvePoint),
) -> Result<Vec<SurfaceRow>, Error> {
    let mut rows = Vec::with_capacity(ys.len());
    let mut shared = None;
    for &y in ys {
        let (row_exp, fixed) = match second {
            Slot::ChanceBudget(_) => {
                let mut e = exp.clone();
                e.set_value(second, y);
                (std::borrow::Cow::Owned(e), Vec::new())
            }
            _ => (std::borrow::Cow::Borrowed(exp), vec![(second, y)]),
        };
        let curve = if let Slot::ChanceBudget(k) = first.slot {
            budget_steps(&row_exp, &first.parameter, k, &fixed, first.from, first.to, observer, progress)?
        } else if let Slot::ChanceBudget(_) = second {
            let mut session = Session::new(&row_exp, warm_starts, observer)?;
            curve_in(&mut session, &first.parameter, first.slot, &[], first.from, first.to, progress)?
        } else {
            if shared.is_none() {
                shared = Some(Session::new(exp, warm_starts, observer)?);
            }
            let Some(session) = shared.as_mut() else { unreachable!("built above") };
            curve_in(session, &first.parameter, first.slot, &fixed, first.from, first.to, progress)?
        };
        rows.push(SurfaceRow { y, curve });
    }
    Ok(rows)
}

/// What one solve of a staircase found.
#[derive(Clone, Copy, Debug, PartialEq)]
enum StepValue {
    /// Optimal and certified, with this value.
    Value(f64),
    /// Proven infeasible.
    Infeasible,
    /// Neither (the solver failed or did not certify).
    Unknown,
}

/// The curve of chance bound `k`'s budget on `[from, to]`: a staircase. The budget is counted in whole units
/// of the chance bound's resolution (`floor(budget / resolution)` of them, exactly as the product counts it),
/// so `V` is constant between consecutive multiples of the resolution, and monotone in the budget (a larger
/// budget admits every policy a smaller one does). The staircase is found by bisection over the units: where
/// the solves at two budgets agree within the certificate tolerance (or both are infeasible), `V` is that
/// value between them; else the budget in between is solved, down to neighbouring units, where `V` jumps.
/// A budget changes the product (its counter), so each solve builds model, product and pruning again (a
/// [`Session`] of its own); `fixed` right-hand sides are set on each. The solves count as cold.
///
/// # Errors
/// As [`curve`]; a budget of more units than [`crate::experiment::MAX_BUDGET_UNITS`] is the experiment's
/// error on that chance bound's budget.
#[allow(clippy::too_many_arguments)]
fn budget_steps(
    exp: &Experiment,
    parameter: &Parameter,
    k: usize,
    fixed: &[(Slot, f64)],
    from: f64,
    to: f64,
    observer: &dyn Observer,
    progress: &mut dyn FnMut(&CurvePoint),
) -> Result<Curve, Error> {
    let t0 = Instant::now();
    let slot = Slot::ChanceBudget(k);
    let resolution = exp.chance[k].budget.resolution.unwrap_or(1.0);
    let tol = exp.solver.certificate_tolerance;
    let sense_min = exp.objective.sense() == Sense::Minimize;
    // As the task counts a budget ([`crate::task`]'s `resolve_counter`): whole units, a budget a hair below a
    // multiple of the resolution counting as that multiple.
    let units = |x: f64| (x / resolution * (1.0 + 1e-12)).floor();
    // Budgets below 0 are no budgets: every total is at least 0 > budget, so they are infeasible.
    let lo_x = from.max(0.0);
    let mut infeasible = Vec::new();
    if from < lo_x {
        infeasible.push([from, lo_x]);
    }
    let mut warnings = Vec::new();
    let mut points: Vec<CurvePoint> = Vec::new();
    let (mut solves, mut solve_seconds, mut setup_seconds, mut sweeps) = (0u64, 0.0, 0.0, 0u64);
    // Per unit count solved: the budget it was solved at and what it found.
    let mut known: std::collections::BTreeMap<u64, (f64, StepValue)> = std::collections::BTreeMap::new();
    let mut solve = |u: u64, role: &str, known: &mut std::collections::BTreeMap<u64, (f64, StepValue)>| {
        let x = (u as f64 * resolution).max(lo_x);
        let mut e = exp.clone();
        e.set_value(slot, x);
        let first = known.is_empty();
        let silent = crate::Silent;
        let mut session = Session::new(&e, false, if first { observer } else { &silent })?;
        let found = match session.solve(fixed) {
            Ok(s) => Some(s),
            Err(Error::Solver { source, .. }) => {
                warnings.push(format!("{} = {x}: the solver failed: {source}", parameter.key()));
                None
            }
            Err(e) => return Err(e),
        };
        solves += session.solves;
        solve_seconds += session.solve_seconds;
        setup_seconds += session.setup_seconds;
        sweeps += session.sweeps;
        let certified = |s: &Solved| certified_within(s, tol);
        let (value, point) = match &found {
            Some(s) if s.status == LpStatus::Optimal && certified(s) => (StepValue::Value(s.solution.objective), s),
            Some(s) if s.status.is_infeasible() => (StepValue::Infeasible, s),
            Some(s) => {
                let why = match &s.certificate {
                    Some(c) => format!("{} ({})", s.status, gap_text(c)),
                    None => s.status.to_string(),
                };
                warnings.push(format!("{} = {x}: the solve ended {why}", parameter.key()));
                (StepValue::Unknown, s)
            }
            None => {
                let point = CurvePoint::failed(x, role);
                progress(&point);
                points.push(point);
                known.insert(u, (x, StepValue::Unknown));
                return Ok(());
            }
        };
        let optimal = matches!(value, StepValue::Value(_));
        let point = CurvePoint {
            x,
            role: role.to_string(),
            status: point.status.as_str().to_string(),
            value: optimal.then_some(point.solution.objective),
            slope: optimal.then_some(0.0),
            gap: point.certificate.as_ref().and_then(|c| c.gap),
            certified: point.certificate.as_ref().map(|c| c.certified),
            seconds: point.seconds,
        };
        progress(&point);
        points.push(point);
        known.insert(u, (x, value));
        Ok(())
    };
    let same = |a: StepValue, b: StepValue| match (a, b) {
        (StepValue::Value(v), StepValue::Value(w)) => (v - w).abs() <= tol * v.abs().max(w.abs()).max(1.0),
        (StepValue::Infeasible, StepValue::Infeasible) => true,
        _ => false,
    };
    if to >= lo_x {
        let (ua, uc) = (units(lo_x) as u64, units(to) as u64);
        solve(ua, "end", &mut known)?;
        if uc > ua {
            solve(uc, "end", &mut known)?;
        }
        let mut stack = vec![(ua, uc)];
        while let Some((a, c)) = stack.pop() {
            if c <= a + 1 || same(known[&a].1, known[&c].1) {
                continue;
            }
            let m = a + (c - a) / 2;
            solve(m, "probe", &mut known)?;
            stack.push((m, c));
            stack.push((a, m));
        }
    }
    // The steps: a vertex where the value starts (the first feasible budget) and at every jump; unsolved
    // between a failed solve and its neighbours.
    let solved: Vec<(u64, f64, StepValue)> = known.iter().map(|(&u, &(x, v))| (u, x, v)).collect();
    let mut vertices: Vec<[f64; 2]> = Vec::new();
    let mut breakpoints = Vec::new();
    let mut unsolved: Vec<[f64; 2]> = Vec::new();
    let mut boundary = None;
    let mut feasible_from = None;
    let mut last: Option<f64> = None;
    for (i, &(_, x, v)) in solved.iter().enumerate() {
        let next_x = solved.get(i + 1).map_or(to, |n| n.1);
        match v {
            StepValue::Infeasible => {
                if feasible_from.is_none() {
                    infeasible.push([x, if i + 1 < solved.len() { next_x } else { to }]);
                } else {
                    // A larger budget admits every policy of a smaller one: this is the solver's, not the model's.
                    warnings.push(format!(
                        "{} = {x}: infeasible, although a smaller budget was feasible (the solver's answer is \
                         not to be trusted here)",
                        parameter.key()
                    ));
                    unsolved.push([x, next_x]);
                    last = None;
                }
            }
            StepValue::Unknown => {
                let prev_x = if i > 0 { solved[i - 1].1 } else { x };
                unsolved.push([prev_x, next_x]);
                last = None;
            }
            StepValue::Value(w) => {
                if feasible_from.is_none() {
                    feasible_from = Some(x);
                    if i > 0 {
                        boundary = Some(Boundary { at: x, method: "steps".into(), solved_at: Some(x) });
                    }
                    vertices.push([x, w]);
                } else if let Some(prev) = last
                    && !same(StepValue::Value(prev), v)
                {
                    // Between neighbouring units the value jumps at the multiple of the resolution.
                    let (gap, certified) =
                        points.iter().find(|p| p.x == x).map_or((None, false), |p| (p.gap, p.certified == Some(true)));
                    breakpoints.push(Breakpoint {
                        x,
                        value: w,
                        left_slope: 0.0,
                        right_slope: 0.0,
                        gap,
                        certified,
                        jump: Some(w - prev),
                        within: None,
                    });
                    vertices.push([x, w]);
                } else if last.is_none() {
                    vertices.push([x, w]);
                }
                last = Some(w);
            }
        }
    }
    // Merge the infeasible ranges that touch (the solved infeasible budgets below the boundary).
    infeasible.sort_by(|p, q| p[0].total_cmp(&q[0]));
    let mut merged: Vec<[f64; 2]> = Vec::new();
    for r in infeasible {
        match merged.last_mut() {
            Some(m) if r[0] <= m[1] => m[1] = m[1].max(r[1]),
            _ => merged.push(r),
        }
    }
    if let Some(&[_, v]) = vertices.last()
        && last.is_some()
        && vertices.last().is_some_and(|p| p[0] < to)
    {
        vertices.push([to, v]);
    }
    points.sort_by(|p, q| p.x.total_cmp(&q.x));
    let feasible = feasible_from.map(|a| [a, to]);
    let mut curve = Curve {
        key: parameter.key(),
        parameter: parameter.clone(),
        objective: exp.objective.cost().to_string(),
        sense: if sense_min { "minimize" } else { "maximize" }.to_string(),
        from,
        to,
        base: exp.value(slot),
        base_value: None,
        feasible,
        slack: None,
        unsolved,
        infeasible: merged,
        boundary,
        vertices,
        stats: CurveStats {
            solves,
            breakpoints: breakpoints.len() as u64,
            seconds: t0.elapsed().as_secs_f64(),
            solve_seconds,
            setup_seconds,
            setup_seconds_saved: 0.0,
            warm_starts: false,
            sweeps,
            pricing_solves: 0,
        },
        breakpoints,
        points,
        tolerance: tol,
        warnings,
        steps: true,
        method: "steps".into(),
        pieces: Vec::new(),
        slope_tolerance: None,
        fallback: None,
        brackets: Vec::new(),
    };
    curve.base_value = curve.value_at(curve.base);
    Ok(curve)
}

/// The curve on a built session, with `fixed` right-hand sides set first.
fn curve_in(
    session: &mut Session,
    parameter: &Parameter,
    slot: Slot,
    fixed: &[(Slot, f64)],
    from: f64,
    to: f64,
    progress: &mut dyn FnMut(&CurvePoint),
) -> Result<Curve, Error> {
    let t0 = Instant::now();
    let solves0 = session.solves;
    let sweeps0 = session.sweeps;
    let solve_seconds0 = session.solve_seconds;
    let sign = if session.base.sense() == Sense::Minimize { 1.0 } else { -1.0 };
    let tol = session.base.solver().certificate_tolerance;
    let mut b = Builder {
        session,
        slot,
        fixed: fixed.to_vec(),
        sign,
        tol,
        points: Vec::new(),
        breakpoints: Vec::new(),
        unsolved: Vec::new(),
        solves0,
        warnings: Vec::new(),
        progress,
    };
    // A budget goes slack where the optimal policy without it meets it: from there on the curve is flat at that
    // policy's value (no budget does better, and that policy meets every larger one). The curve is solved up to
    // that point only, so an interval far beyond it (`--to 1e9`) costs no solve there and has no breakpoint
    // there.
    let relaxed = match slot {
        Slot::Bound(i) => b.slack(i)?,
        Slot::Spec(_) | Slot::Chance(_) | Slot::ChanceBudget(_) => Relaxed::Unknown,
    };
    let flat = match relaxed {
        Relaxed::Slack(t) if t.x < to => Some(t),
        _ => None,
    };
    let width = (to - from).min(f64::MAX);
    // Beyond the slack point the curve is the flat tangent there: the interval's end needs no solve.
    let end = flat.map(|t| Tangent { x: to, ..t });
    let mut boundary = None;
    let mut infeasible = Vec::new();
    let mut feasible = None;
    let ends = if matches!(relaxed, Relaxed::Infeasible) {
        // Without the budget the other constraints cannot be met: with it neither.
        infeasible.push([from, to]);
        None
    } else if let Some(t) = flat.filter(|t| t.x <= from) {
        // Slack on the whole interval: the flat tangent at both ends.
        Some((Tangent { x: from, ..t }, Tangent { x: to, ..t }))
    } else {
        let (ta, sa) = b.probe(from, "end")?;
        let (tc, sc) = match end {
            Some(t) => (Some(t), LpStatus::Optimal),
            None => b.probe(to, "end")?,
        };
        match (ta, tc) {
            (Some(a), Some(c)) => Some((a, c)),
            (None, None) if sa.is_infeasible() && sc.is_infeasible() => {
                // Monotone feasibility: the whole interval is on the infeasible side. Say where the boundary is.
                let at = b.boundary_lp(to)?;
                boundary = at.map(|(at, m)| Boundary { at, method: m.to_string(), solved_at: None });
                infeasible.push([from, to]);
                None
            }
            // One end feasible, the other infeasible, or not solved (the decomposition can stall at an infeasible
            // right-hand side): the boundary lies between them.
            (Some(_), None) | (None, Some(_)) => {
                let (good, bad_x) = match (ta, tc) {
                    (Some(a), _) => (a, to),
                    (_, Some(c)) => (c, from),
                    _ => unreachable!(),
                };
                // The feasible end of the curve; the boundary search starts from a solved point (the slack
                // point rather than the flat tangent moved to the interval's end).
                let far = good;
                let good = if end.is_some() && good.x == to { flat.unwrap_or(good) } else { good };
                let method = if let Slot::Bound(_) = slot { "min_cost" } else { "max_probability" };
                let at = b.boundary_lp(good.x)?.map(|(v, _)| v);
                let up = slot.feasible_above();
                // The boundary must lie between the infeasible end and the feasible one (a boundary solved just
                // beyond the feasible end, within the tolerance, is that end: the fork's budget goes slack where
                // it becomes feasible).
                let inside = |v: f64| if up { v > bad_x && v <= good.x } else { v < bad_x && v >= good.x };
                let slack = b.tol_at(good.x);
                let mut found = None;
                let known =
                    at.map(|v| if up && v > good.x && v <= good.x + slack { good.x } else { v }).filter(|&v| inside(v));
                if let Some(at) = known {
                    let nudge = b.tol_at(at) * if up { 1.0 } else { -1.0 };
                    for (x, role) in [(at, "boundary"), (at + nudge, "boundary")] {
                        if !inside(x) {
                            continue;
                        }
                        if let (Some(t), _) = b.probe(x, role)? {
                            found = Some((t, at, method));
                            break;
                        }
                    }
                }
                if found.is_none() {
                    // Bisection between the feasible end and the boundary when its solve gave it (that point is
                    // achieved by a policy: a failed solve between is the solver's, not infeasibility), else the
                    // infeasible end.
                    let (mut ok, mut no) = (good, known.unwrap_or(bad_x));
                    if matches!(slot, Slot::Bound(_)) {
                        // Costs are not negative: every negative budget is infeasible.
                        no = no.max(0.0);
                    }
                    for _ in 0..40 {
                        if (ok.x - no).abs() <= 1e-7 * width {
                            break;
                        }
                        let m = 0.5 * ok.x + 0.5 * no;
                        match b.probe(m, "bisection")? {
                            (Some(t), _) => ok = t,
                            (None, _) => no = m,
                        }
                    }
                    found = Some(match known {
                        Some(at) => {
                            b.warnings.push(format!(
                                "{}: feasible up to the boundary {at} ({method}), but solved only up to {}: the \
                                 solves between failed (see above)",
                                b.key(),
                                ok.x
                            ));
                            (ok, at, method)
                        }
                        None => (ok, ok.x, "bisection"),
                    });
                }
                let (t, at, method) = found.unwrap_or((good, good.x, "bisection"));
                boundary = Some(Boundary { at, method: method.to_string(), solved_at: Some(t.x) });
                if up {
                    infeasible.push([from, at]);
                    Some((t, far))
                } else {
                    infeasible.push([at, to]);
                    Some((far, t))
                }
            }
            (None, None) => {
                b.warnings.push(format!(
                    "{}: neither end of the interval was solved and certified ({sa} at {from}, {sc} at {to})",
                    b.key()
                ));
                None
            }
        }
    };
    if let Some((a, c)) = ends {
        feasible = Some([a.x, c.x]);
        b.refine(a, c, width, flat)?;
    }
    let Builder { mut points, mut breakpoints, warnings, session, unsolved: gaps, .. } = b;
    points.sort_by(|p, q| p.x.total_cmp(&q.x));
    breakpoints.sort_by(|p, q| p.x.total_cmp(&q.x));
    let mut vertices = Vec::new();
    let mut unsolved: Vec<[f64; 2]> = gaps.iter().map(|(a, c)| [a[0], c[0]]).collect();
    if let Some([lo, hi]) = feasible {
        // From the slack point on the value is known (the ends of the interval there are no solves).
        let value = |x: f64| match flat {
            Some(t) if x >= t.x => Some(sign * t.w),
            _ => points.iter().find(|p| p.x == x).and_then(|p| p.value),
        };
        if let Some(v) = value(lo) {
            vertices.push([lo, v]);
        }
        vertices.extend(breakpoints.iter().map(|bp| [bp.x, bp.value]));
        vertices.extend(gaps.iter().flat_map(|&(a, c)| [a, c]));
        // Every certified solve is a point of the curve. The recursion closes an interval as linear when one
        // end's tangent passes through the other, so two such neighbouring intervals can have different slopes:
        // their common point is a kink that no tangent intersection found (recorded below).
        vertices.extend(points.iter().filter(|p| p.x > lo && p.x < hi).filter_map(|p| p.value.map(|v| [p.x, v])));
        if let Some(v) = value(hi)
            && hi > lo
        {
            vertices.push([hi, v]);
        }
        vertices.sort_by(|p, q| p[0].total_cmp(&q[0]));
        vertices.dedup_by(|p, q| p[0] == q[0]);
        let known: Vec<f64> = breakpoints.iter().map(|b| b.x).collect();
        for w in vertices.windows(3) {
            let ([x0, v0], [x1, v1], [x2, v2]) = (w[0], w[1], w[2]);
            if known.contains(&x1) || unsolved.iter().any(|u| u[0] == x1 || u[1] == x1) {
                continue;
            }
            // A kink where the left piece's line misses the right neighbour. Extrapolated far beyond its own
            // length that line turns the values' rounding into false kinks; then (the flat part beyond a slack
            // point, a piece a million times longer) the right piece's line must miss the left neighbour too.
            let (left, right) = ((v1 - v0) / (x1 - x0), (v2 - v1) / (x2 - x1));
            let off_left = (v1 + left * (x2 - x1) - v2).abs();
            let off_right = (v1 - right * (x1 - x0) - v0).abs();
            let off = match flat {
                Some(_) if x2 == to => off_right,
                _ if x2 - x1 > 1e6 * (x1 - x0) => off_left.min(off_right),
                _ => off_left,
            };
            if off > tol * v2.abs().max(1.0) {
                let point = points.iter().find(|p| p.x == x1);
                breakpoints.push(Breakpoint {
                    x: x1,
                    value: v1,
                    left_slope: left,
                    right_slope: right,
                    gap: point.and_then(|p| p.gap),
                    certified: point.is_some_and(|p| p.certified == Some(true)),
                    jump: None,
                    within: None,
                });
            }
        }
        breakpoints.sort_by(|p, q| p.x.total_cmp(&q.x));
    }
    // Feasible, but not solved, next to the boundary.
    if let (Some(bd), Some([lo, hi])) = (&boundary, feasible) {
        let edge = if slot.feasible_above() { lo } else { hi };
        if (bd.at - edge).abs() > 1.5 * tol * bd.at.abs().max(1.0) {
            unsolved.push(if bd.at < edge { [bd.at, edge] } else { [edge, bd.at] });
        }
    }
    unsolved.sort_by(|p, q| p[0].total_cmp(&q[0]));
    let base = session.base.value(slot);
    let objective = session.objective_name();
    let setup = session.setup_seconds;
    let solves = session.solves - solves0;
    let mut curve = Curve {
        key: parameter.key(),
        parameter: parameter.clone(),
        objective,
        sense: if sign > 0.0 { "minimize" } else { "maximize" }.to_string(),
        from,
        to,
        base,
        base_value: None,
        feasible,
        slack: match relaxed {
            Relaxed::Slack(t) => Some(t.x),
            _ => None,
        },
        unsolved,
        infeasible,
        boundary,
        vertices,
        stats: CurveStats {
            solves,
            breakpoints: breakpoints.len() as u64,
            seconds: t0.elapsed().as_secs_f64(),
            solve_seconds: session.solve_seconds - solve_seconds0,
            setup_seconds: setup,
            setup_seconds_saved: solves.saturating_sub(1) as f64 * setup,
            warm_starts: session.warm_starts,
            sweeps: session.sweeps - sweeps0,
            pricing_solves: 0,
        },
        breakpoints,
        points,
        tolerance: tol,
        warnings,
        steps: false,
        method: sandwich(),
        pieces: Vec::new(),
        slope_tolerance: None,
        fallback: None,
        brackets: Vec::new(),
    };
    curve.base_value = curve.value_at(base);
    Ok(curve)
}

/// One exact curve of `first` on `[from, to]` per value of `second` in `ys` (the product is built once, unless
/// one of them is a chance bound's budget, which is the product's: then per row, or per solve).
///
/// # Errors
/// As [`curve`]; a second parameter equal to the first, or a value of `ys` outside its domain.
#[allow(clippy::too_many_arguments)]
pub fn surface(
    exp: &Experiment,
    first: &Parameter,
    from: f64,
    to: f64,
    second: &Parameter,
    ys: &[f64],
    observer: &dyn Observer,
    progress: &mut dyn FnMut(&CurvePoint),
) -> Result<Surface, Error> {
    let t0 = Instant::now();
    let flags = StudyFlags { vary: Some(first.clone()), from: Some(from), to: Some(to), ..StudyFlags::default() };
    let study = exp.study(&flags)?;
    let field = |message: String| Error::Field { file: exp.file_name(), field: "--vary2".into(), message };
    let slot2 = exp.slot(second).map_err(|m| field(format!("{}: {m}", second.key())))?;
    let first = &study.first;
    if slot2 == first.slot {
        return Err(field(format!("{}: the second parameter must differ from the first", second.key())));
    }
    let (lo, hi) = second.domain();
    if let Some(y) = ys.iter().find(|y| !(y.is_finite() && **y >= lo && **y <= hi)) {
        return Err(field(format!("{}: the value {y} is outside [{lo}, {hi}]", second.key())));
    }
    let rows = surface_rows(exp, study.warm_starts, first, slot2, ys, observer, progress)?;
    Ok(Surface {
        parameter: exp.with_names(|n| Parameter::of(slot2, n)),
        key: second.key(),
        base: exp.value(slot2),
        solves: rows.iter().map(|r| r.curve.stats.solves).sum(),
        rows,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Silent;

    fn detour() -> Experiment {
        let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/detour.toml");
        Experiment::load(std::path::Path::new(file)).unwrap()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-6 * a.abs().max(1.0)
    }

    /// The detour (configs/detour.toml), by hand. Deterministic plans as (risk, length, task): short (1, 1, 0),
    /// long (5, 2, 1), safe (1.5, 4, 1); the LP mixes them with weights (s, l, f) summing to 1.
    ///
    /// Risk against the length budget b at Pr(task) >= 0.7: the task needs l + f >= 0.7, and the length is
    /// s + 2l + 4f >= 1.7 (all of it on long), so b < 1.7 is infeasible. Short is the cheapest plan in risk
    /// and length, so s = 0.3 and l + f = 0.7 exactly; the length 1.7 + 2f <= b gives f = (b - 1.7) / 2 and
    /// the risk 0.3 + 5l + 1.5f = 3.8 - 3.5f = 3.8 - 1.75 (b - 1.7), until f = 0.7 at b = 3.1 (risk 1.35);
    /// then the budget is slack and the risk stays 1.35. One breakpoint: b = 3.1, slopes -1.75 and 0. The
    /// slope -1.75 is -lambda, from equal reduced costs of the three plans in the support: 1 + lambda =
    /// 5 + 2 lambda - mu = 1.5 + 4 lambda - mu gives lambda = 1.75, mu = 5.75.
    #[test]
    fn detour_length_curve_by_hand() {
        let exp = detour();
        let c = curve(&exp, &Parameter::parse("bound.length").unwrap(), 1.0, 5.0, &Silent, &mut |_| {}).unwrap();
        let b = c.boundary.as_ref().unwrap();
        assert!(close(b.at, 1.7), "{c:#?}");
        assert_eq!(b.method, "min_cost");
        assert_eq!(c.infeasible.len(), 1);
        assert!(close(c.infeasible[0][1], 1.7));
        assert_eq!(c.breakpoints.len(), 1, "{c:#?}");
        let bp = &c.breakpoints[0];
        assert!(close(bp.x, 3.1) && close(bp.value, 1.35), "{bp:?}");
        assert!(close(bp.left_slope, -1.75) && close(bp.right_slope, 0.0), "{bp:?}");
        assert!(bp.certified);
        assert!(close(c.value_at(1.7).unwrap(), 3.8) && close(c.value_at(5.0).unwrap(), 1.35));
        assert!(close(c.base_value.unwrap(), 3.45));
        assert!(c.value_at(1.5).is_none());
        // Ends, boundary LP, boundary solve, one probe: a handful of solves, not a grid.
        assert!(c.stats.solves <= 6, "{}", c.stats.solves);
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
    }

    /// Risk against the task probability p at length budget 1.9 (the file's). For small p the task is met on
    /// the safe way alone: s = 1 - p, f = p, length 1 + 3p <= 1.9 while p <= 0.3, risk 1 + 0.5p (slope mu =
    /// 0.5). Above 0.3 the length binds and all three plans mix: f = (0.9 - p) / 2, l = (3p - 0.9) / 2, risk
    /// 5.75p - 0.575 (slope mu = 5.75, as above), until f = 0 at p = 0.9 (risk 4.6, all on long and short,
    /// length 1.9); above 0.9 even the long way is too long: infeasible. One breakpoint p = 0.3 (value 1.15,
    /// slopes 0.5 and 5.75), boundary 0.9.
    #[test]
    fn detour_probability_curve_by_hand() {
        let exp = detour();
        let p = Parameter::parse("spec.task.min_probability").unwrap();
        let c = curve(&exp, &p, 0.0, 1.0, &Silent, &mut |_| {}).unwrap();
        let b = c.boundary.as_ref().unwrap();
        assert!(close(b.at, 0.9) && b.method == "max_probability", "{c:#?}");
        assert!(close(c.feasible.unwrap()[1], 0.9));
        assert_eq!(c.breakpoints.len(), 1, "{c:#?}");
        let bp = &c.breakpoints[0];
        assert!(close(bp.x, 0.3) && close(bp.value, 1.15), "{bp:?}");
        assert!(close(bp.left_slope, 0.5) && close(bp.right_slope, 5.75), "{bp:?}");
        assert!(close(c.value_at(0.0).unwrap(), 1.0));
        assert!(close(c.value_at(0.9).unwrap(), 4.6));
        assert!(close(c.value_at(0.7).unwrap(), 3.45));
        assert!(c.value_at(0.95).is_none());
    }

    /// The duals are the slopes: finite differences of solved values on the detour agree with the reported
    /// slope (away from the breakpoints), with the signs of the module doc.
    #[test]
    fn duals_are_slopes() {
        let exp = detour();
        let mut session = Session::new(&exp, true, &Silent).unwrap();
        for (slot, x, slope) in [(Slot::Bound(0), 2.5, -1.75), (Slot::Bound(0), 4.0, 0.0), (Slot::Spec(0), 0.6, 5.75)] {
            let h = 1e-3;
            let v = |s: &mut Session, x: f64| s.solve(&[(slot, x)]).unwrap().solution.objective;
            let fd = (v(&mut session, x + h) - v(&mut session, x - h)) / (2.0 * h);
            let sol = session.solve(&[(slot, x)]).unwrap().solution;
            let dual = match slot {
                Slot::Bound(i) => -sol.bound_duals[i],
                Slot::Spec(j) => sol.reach_duals[j],
                Slot::Chance(_) | Slot::ChanceBudget(_) => unreachable!("the detour has no chance bound"),
            };
            assert!((fd - slope).abs() < 1e-5 && (dual - slope).abs() < 1e-5, "{slot:?} {x}: fd {fd} dual {dual}");
        }
    }

    /// The fork with a leak: `long` reaches D (the task) with probability 0.9 and B otherwise. By hand: mixing
    /// short (risk 1, P 0) and long (risk 3, P 0.9) gives risk 1 + 2p / 0.9 up to p = 0.9, the largest
    /// probability (the length budget is slack); p = 1 is infeasible as a graph property (no policy meets the
    /// task surely), found without an LP.
    #[test]
    fn probability_curve_ends_at_the_largest_feasible() {
        let dir = std::env::temp_dir().join(format!("lcmdp-leaky-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let drn = "@type: MDP\n@parameters\n\n@reward_models\nrisk length\n@nr_states\n4\n@nr_choices\n5\n@model\n\
                   state 0 init A\n\taction short [1, 1]\n\t\t1 : 1\n\taction long [3, 2]\n\t\t3 : 0.9\n\t\t1 : 0.1\n\
                   state 1 goal B\n\taction stay [0, 0]\n\t\t1 : 1\nstate 2 C\n\taction go [0, 1]\n\t\t3 : 1\n\
                   state 3 goal D\n\taction stay [0, 0]\n\t\t3 : 1\n";
        std::fs::write(dir.join("leaky.drn"), drn).unwrap();
        let toml = "[model]\ndrn = \"leaky.drn\"\n[spec]\nlanguage = \"(A+B+C)*D(D+C)*\"\nmin_probability = 1.0\n\
                    name = \"task\"\n[objective]\nminimize = \"risk\"\n[[bound]]\ncost = \"length\"\nmax = 140.0\n";
        let path = dir.join("leaky.toml");
        let exp = Experiment::from_toml(toml, &path).unwrap();
        let p = Parameter::parse("spec.task").unwrap();
        for method in ["lp", "decomposition"] {
            let mut exp = exp.clone();
            exp.solver.method = if method == "lp" { crate::Method::Lp } else { crate::Method::Decomposition };
            let c = curve(&exp, &p, 0.0, 1.0, &Silent, &mut |_| {}).unwrap();
            let b = c.boundary.as_ref().unwrap();
            assert!(close(b.at, 0.9) && b.method == "max_probability", "{method}: {c:#?}");
            assert_eq!(c.infeasible.len(), 1);
            assert!(close(c.infeasible[0][0], 0.9) && c.infeasible[0][1] == 1.0);
            let end = c.points.iter().find(|q| q.x == 1.0).unwrap();
            assert_eq!(end.status, "infeasible");
            assert!(c.breakpoints.is_empty(), "{method}: {:?}", c.breakpoints);
            assert!(close(c.value_at(0.45).unwrap(), 2.0) && close(c.value_at(b.at).unwrap(), 3.0), "{method}");
            assert!(c.warnings.is_empty(), "{method}: {:?}", c.warnings);
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    /// The experiment's own `min_probability = 1` restricts only the solves at 1: on the fork, risk 1 + 4p for
    /// every p (the crate example), not the risk 5 of the sure policy.
    #[test]
    fn a_base_at_probability_one_does_not_restrict_the_curve() {
        let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/fork.toml");
        let mut exp = Experiment::load(std::path::Path::new(file)).unwrap();
        exp.specs[0].min_probability = 1.0;
        let c = curve(&exp, &Parameter::parse("spec.task").unwrap(), 0.0, 1.0, &Silent, &mut |_| {}).unwrap();
        assert!(close(c.value_at(0.0).unwrap(), 1.0) && close(c.value_at(0.5).unwrap(), 3.0), "{c:#?}");
        assert!(close(c.value_at(1.0).unwrap(), 5.0) && c.base_value.is_some_and(|v| close(v, 5.0)));
        assert!(c.boundary.is_none() && c.breakpoints.is_empty());
    }

    /// A budget far beyond the point where it goes slack (3.1 on the detour) is slack: the same one breakpoint
    /// and boundary as on [1, 5], the curve flat at 1.35 up to the end, no solve there and no false
    /// breakpoint (before, [1, 1e9] gave kinks at 2.63 and 3.56, [1, 1.7e308] one at 1.6e299, all certified).
    #[test]
    fn budgets_beyond_the_slack_point_are_slack() {
        let exp = detour();
        let p = Parameter::parse("bound.length").unwrap();
        for (from, to) in [(1.0, 5.0), (1.0, 1e9), (1.0, 1.7e308), (-1.7e308, 1.7e308), (0.0, f64::MAX)] {
            let c = curve(&exp, &p, from, to, &Silent, &mut |_| {}).unwrap();
            assert_eq!(c.breakpoints.len(), 1, "[{from}, {to}]: {c:#?}");
            let bp = &c.breakpoints[0];
            assert!(close(bp.x, 3.1) && close(bp.value, 1.35) && bp.certified, "[{from}, {to}]: {bp:?}");
            assert!(close(bp.left_slope, -1.75) && bp.right_slope.abs() < 1e-6, "[{from}, {to}]: {bp:?}");
            assert!(close(c.boundary.as_ref().unwrap().at, 1.7), "[{from}, {to}]");
            assert!(close(c.slack.unwrap(), 3.1), "[{from}, {to}]: {:?}", c.slack);
            assert_eq!(c.feasible.unwrap()[1], to);
            let (half, end) = (c.value_at((0.5 * to).max(4.0)), c.value_at(to));
            assert!(
                half.is_some_and(|v| close(v, 1.35)) && end.is_some_and(|v| close(v, 1.35)),
                "[{from}, {to}]: {half:?} {end:?}\n{c:#?}"
            );
            assert!(close(c.base_value.unwrap(), 3.45), "[{from}, {to}]");
            assert!(c.points.iter().all(|q| q.x <= 3.2), "[{from}, {to}]: a solve beyond the slack point");
            assert!(c.stats.solves <= 7, "[{from}, {to}]: {} solves", c.stats.solves);
            assert!(c.warnings.is_empty(), "[{from}, {to}]: {:?}", c.warnings);
        }
        // Slack on the whole interval: one solve (without the bound), flat.
        let c = curve(&exp, &p, 4.0, 1e300, &Silent, &mut |_| {}).unwrap();
        assert!(c.breakpoints.is_empty() && c.boundary.is_none() && c.infeasible.is_empty(), "{c:#?}");
        assert_eq!((c.stats.solves, c.feasible), (1, Some([4.0, 1e300])));
        assert!(close(c.value_at(4.0).unwrap(), 1.35) && close(c.value_at(1e299).unwrap(), 1.35));
    }

    /// Every value on a curve is certified, whatever the sense (a maximising curve's points count only with a
    /// certificate; uncertified solves leave the curve unknown there, with a warning).
    #[test]
    fn maximising_curves_hold_only_certified_values() {
        let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/fork.toml");
        let mut exp = Experiment::load(std::path::Path::new(file)).unwrap();
        exp.objective = crate::Objective::Maximize("risk".into());
        exp.solver.method = crate::Method::Lp;
        let p = Parameter::parse("bound.length").unwrap();
        let c = curve(&exp, &p, 0.0, 1e9, &Silent, &mut |_| {}).unwrap();
        assert!(c.points.iter().all(|q| q.value.is_none() || q.certified == Some(true)), "{c:#?}");
        assert!(c.breakpoints.iter().all(|b| b.certified), "{c:#?}");
        // By hand: infeasible below 1.7, 1 + 4 (b - 1) up to b = 2 (all on long), 5 from there on.
        for x in [1.8, 2.0, 3.0, 1e8] {
            if let Some(v) = c.value_at(x) {
                assert!(close(v, if x < 2.0 { 1.0 + 4.0 * (x - 1.0) } else { 5.0 }), "{x}: {v}\n{c:#?}");
            }
        }
        if c.points.iter().any(|q| q.certified != Some(true) && q.status == "optimal") {
            assert!(!c.warnings.is_empty(), "uncertified solves without a warning: {c:#?}");
        }
    }

    #[test]
    fn the_steep_ends_upper_lines_are_the_lower_hull_of_the_feasible_points() {
        // From (0, 0): (1, 1) lies below the chord to (2, 4) (which is 2 at 1), so both are vertices, with
        // slopes 1 and 3; (1.5, 4) lies above the chord from (1, 1) to (2, 4) (2.5 at 1.5) and is dropped; cut at
        // 1.8, the last chord ends there at 1 + 3 * 0.8 = 3.4.
        let c = chords((0.0, 0.0), vec![(2.0, 4.0), (1.5, 4.0), (1.0, 1.0)], 1.8);
        assert_eq!(c.len(), 2, "{c:?}");
        assert_eq!(c[0], ((0.0, 0.0), (1.0, 1.0)));
        assert_eq!(c[1].0, (1.0, 1.0));
        assert!((c[1].1.0 - 1.8).abs() < 1e-15 && (c[1].1.1 - 3.4).abs() < 1e-12, "{c:?}");
        // A point below the chord from the start to a nearer one: the nearer one is dropped. None left of the
        // start, none past `b` from a vertex past `b`.
        let c = chords((0.0, 0.0), vec![(1.0, 2.0), (2.0, 2.0), (-1.0, 0.0)], 3.0);
        assert_eq!(c, vec![((0.0, 0.0), (2.0, 2.0))]);
        assert!(chords((0.0, 0.0), vec![], 1.0).is_empty());
    }

    #[test]
    fn the_lower_envelope_takes_the_largest_line_piece_by_piece() {
        // On [0, 4], as (value at 0, slope): y = 0 (flat), y = -2 + x (above 0 from 2), y = -9 + 3 x (above
        // -2 + x from 3.5), y = -10 + x (below -2 + x everywhere: dropped), and a copy of the flat line.
        let lines = [(0.0, 0.0), (-2.0, 1.0), (-9.0, 3.0), (-10.0, 1.0), (0.0, 0.0)];
        let e = envelope(&lines, 0.0, 4.0);
        assert_eq!(e, vec![(0.0, 0), (2.0, 1), (3.5, 2)]);
        // One line: the whole interval.
        assert_eq!(envelope(&[(1.0, 5.0)], 2.0, 3.0), vec![(2.0, 0)]);
    }

    #[test]
    fn bad_parameters_name_what_exists() {
        let exp = detour();
        let e = curve(&exp, &Parameter::parse("bound.foo").unwrap(), 1.0, 2.0, &Silent, &mut |_| {}).unwrap_err();
        assert!(e.to_string().ends_with("--vary bound.foo: no bound on cost 'foo' (bounded: length)"), "{e}");
        let p = Parameter::parse("spec.task").unwrap();
        let e = curve(&exp, &p, 0.5, 1.5, &Silent, &mut |_| {}).unwrap_err();
        assert!(e.to_string().contains("expected values in [0, 1]"), "{e}");
    }
}
