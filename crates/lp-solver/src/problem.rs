//! The problem statement, the settings, and the answer.

use lcmdp::{CostId, Lcmdp, Policy};

/// Whether the objective cost is minimised or maximised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Sense {
    /// Minimise the expected objective cost (the usual case: risk, length).
    #[default]
    Minimize,
    /// Maximise it (e.g. collected reward). Unbounded when a positive-cost cycle can be repeated freely.
    Maximize,
}

/// `E[sum C_cost] <= max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostBound {
    /// The bounded cost.
    pub cost: CostId,
    /// Its largest allowed expected total (finite; a negative value is simply infeasible).
    pub max: f64,
}

/// `Pr(reach an absorbing state with target[s]) >= min_probability`.
///
/// Only the entries of goal (absorbing) states are read; entries of transient states are ignored, so a
/// per-state "accepting" flag of a product can be handed in as it is.
#[derive(Clone, Debug, PartialEq)]
pub struct ReachBound<'a> {
    /// A name for messages (e.g. the spec).
    pub name: String,
    /// One flag per state of the model.
    pub target: &'a [bool],
    /// The lower bound on the probability, in `[0, 1]`.
    pub min_probability: f64,
}

/// The occupation-measure LP of an absorbing constrained MDP.
///
/// # Which variables exist
/// An LP variable `rho(x, a)` exists for every kept choice of every transient state; a transient state is *in
/// the LP* iff it has at least one kept choice, and then it has a flow constraint. Transient states with no
/// kept choice are not in the LP: a kept choice's transition into such a state is **ignored** (that
/// probability mass leaves the LP without cost and without reaching a target), and initial mass on such a
/// state is likewise lost. Exact pruning never keeps such a choice, so the LP is then exact; the paper's looser
/// pruning rule may keep one, and the LP then under-counts what happens after the transition.
#[derive(Clone, Debug)]
pub struct LpProblem<'a> {
    /// The model (for the planner: the product of the model with the DFA).
    pub model: &'a Lcmdp,
    /// Choices that may carry occupation (`None` = all), one flag per choice of the model.
    pub keep_choice: Option<&'a [bool]>,
    /// The cost in the objective.
    pub objective: CostId,
    /// Minimise or maximise it.
    pub sense: Sense,
    /// Upper bounds on expected total costs.
    pub bounds: Vec<CostBound>,
    /// Lower bounds on reach probabilities.
    pub reach: Vec<ReachBound<'a>>,
}

impl<'a> LpProblem<'a> {
    /// Minimise `objective` on `model` with every choice kept and no bound.
    pub fn new(model: &'a Lcmdp, objective: CostId) -> Self {
        LpProblem { model, keep_choice: None, objective, sense: Sense::Minimize, bounds: Vec::new(), reach: Vec::new() }
    }
}

/// Which algorithm [`crate::solve`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// The occupation-measure LP, solved by clarabel's interior-point method: the exact reference.
    #[default]
    Lp,
    /// Dantzig-Wolfe column generation: a master LP over deterministic policies (one row per bound) priced
    /// by value iteration on the product. Minimisation only.
    Decomposition,
    /// [`Method::Decomposition`] when minimising with more than [`AUTO_DECOMPOSITION_VARIABLES`] LP
    /// variables, [`Method::Lp`] otherwise.
    Auto,
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Method::Lp => "lp",
            Method::Decomposition => "decomposition",
            Method::Auto => "auto",
        })
    }
}

/// Above this many LP variables, [`Method::Auto`] picks the decomposition (when minimising).
pub const AUTO_DECOMPOSITION_VARIABLES: usize = 5_000;

/// Solver settings. `LpSettings::default()` is what the planner uses.
#[derive(Clone, Debug, PartialEq)]
pub struct LpSettings {
    /// Clarabel's `tol_gap_abs`, `tol_gap_rel` and `tol_feas` (default `1e-9`; `tol_infeas_*` stay at clarabel's
    /// defaults). Must be in `(0, 1)`.
    pub tol: f64,
    /// Iteration limit of the interior-point method (default 200, clarabel's default). At least 1.
    pub max_iter: u32,
    /// Wall-clock limit in seconds for one clarabel solve (default: none, `f64::INFINITY`). Must be `>= 0`.
    pub time_limit: f64,
    /// Let clarabel print its iteration log (default `false`).
    pub verbose: bool,
    /// Relative threshold for "unvisited" (default `1e-12`). Let `occ(x) = sum_a rho(x, a)` be the expected
    /// number of visits of `x` (negative interior-point noise clipped to 0) and
    /// `t = zero_occupation * max(1, sum_x occ(x))`, a fraction of the expected number of decisions. A state
    /// with `occ(x) <= t`, or one that the LP's policy never reaches from the initial states, takes the
    /// fallback action. Within a state, every entry `rho(x, a) <= ENTRY_THRESHOLD * occ(x)` is dropped before
    /// normalising (relative to the state's own occupation, so that rarely visited states keep the LP's
    /// choice: replacing it by the fallback on states visited 1e-6 times already moves the objective by
    /// ~1e-5 relative on the paper's terrain, while with these thresholds the LP and the exact evaluation
    /// agree to ~1e-8 there). Must be in `[0, 1)`.
    pub zero_occupation: f64,
    /// The algorithm (default [`Method::Lp`]).
    pub method: Method,
    /// Decomposition: stop when `(objective - certified lower bound) / max(1, |objective|)` is at most this
    /// (default `1e-7`). Must be in `(0, 1)`.
    pub gap_tolerance: f64,
    /// Decomposition: the most Gauss-Seidel sweeps of one value iteration or occupation solve (default
    /// 100,000). At least 1.
    pub max_sweeps: usize,
}

/// Within a visited state, choices whose occupation is at most this fraction of the state's occupation are
/// dropped from the policy (interior-point residue on non-optimal actions).
pub const ENTRY_THRESHOLD: f64 = 1e-6;

impl Default for LpSettings {
    fn default() -> Self {
        LpSettings {
            tol: 1e-9,
            max_iter: 200,
            time_limit: f64::INFINITY,
            verbose: false,
            zero_occupation: 1e-12,
            method: Method::Lp,
            gap_tolerance: 1e-7,
            max_sweeps: 100_000,
        }
    }
}

/// How a solve ended: one arm per outcome of clarabel's `SolverStatus` (see [`LpStatus::from_clarabel`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LpStatus {
    /// Solved to the requested tolerance.
    Optimal,
    /// Solved to clarabel's reduced tolerance (`reduced_tol_*`): usable, but check the numbers.
    AlmostOptimal,
    /// The constraints cannot all be met (clarabel: primal infeasible).
    Infeasible,
    /// Infeasible to clarabel's reduced tolerance.
    AlmostInfeasible,
    /// The objective is unbounded (clarabel: dual infeasible; only possible with [`Sense::Maximize`], since
    /// costs are non-negative).
    Unbounded,
    /// Unbounded to clarabel's reduced tolerance.
    AlmostUnbounded,
    /// The iteration limit was reached first.
    MaxIterations,
    /// The time limit was reached first.
    MaxTime,
    /// The interior-point method failed numerically.
    NumericalError,
    /// The interior-point method stopped making progress.
    InsufficientProgress,
    /// Clarabel did not finish (unsolved, or stopped by a callback; neither happens in normal use).
    Interrupted,
}

impl LpStatus {
    /// The status for a clarabel outcome. The LP is always handed to clarabel as a minimisation, so
    /// `DualInfeasible` means unbounded.
    pub fn from_clarabel(status: clarabel::solver::SolverStatus) -> Self {
        use clarabel::solver::SolverStatus as S;
        match status {
            S::Solved => LpStatus::Optimal,
            S::AlmostSolved => LpStatus::AlmostOptimal,
            S::PrimalInfeasible => LpStatus::Infeasible,
            S::AlmostPrimalInfeasible => LpStatus::AlmostInfeasible,
            S::DualInfeasible => LpStatus::Unbounded,
            S::AlmostDualInfeasible => LpStatus::AlmostUnbounded,
            S::MaxIterations => LpStatus::MaxIterations,
            S::MaxTime => LpStatus::MaxTime,
            S::NumericalError => LpStatus::NumericalError,
            S::InsufficientProgress => LpStatus::InsufficientProgress,
            S::Unsolved | S::CallbackTerminated => LpStatus::Interrupted,
        }
    }

    /// `Optimal` or `AlmostOptimal`: the solution's numbers and policy are available.
    pub fn is_optimal(self) -> bool {
        matches!(self, LpStatus::Optimal | LpStatus::AlmostOptimal)
    }

    /// `Infeasible` or `AlmostInfeasible`.
    pub fn is_infeasible(self) -> bool {
        matches!(self, LpStatus::Infeasible | LpStatus::AlmostInfeasible)
    }

    /// `Unbounded` or `AlmostUnbounded`.
    pub fn is_unbounded(self) -> bool {
        matches!(self, LpStatus::Unbounded | LpStatus::AlmostUnbounded)
    }
}

impl std::fmt::Display for LpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            LpStatus::Optimal => "optimal",
            LpStatus::AlmostOptimal => "almost optimal (reduced accuracy)",
            LpStatus::Infeasible => "infeasible",
            LpStatus::AlmostInfeasible => "infeasible (reduced accuracy)",
            LpStatus::Unbounded => "unbounded",
            LpStatus::AlmostUnbounded => "unbounded (reduced accuracy)",
            LpStatus::MaxIterations => "iteration limit reached",
            LpStatus::MaxTime => "time limit reached",
            LpStatus::NumericalError => "numerical error",
            LpStatus::InsufficientProgress => "insufficient progress",
            LpStatus::Interrupted => "interrupted",
        };
        f.write_str(s)
    }
}

/// The answer of [`crate::solve`].
///
/// For an optimal status every number is the solver's (the LP's, or the decomposition's mixture); for `MaxIterations`, `MaxTime`, `InsufficientProgress` and
/// `NumericalError` the numbers come from clarabel's last iterate (not certified) and there is no policy; for
/// infeasible and unbounded outcomes the numbers are NaN (the objective is `+-inf` when unbounded) and the
/// occupation is zero.
#[derive(Clone, Debug)]
pub struct LpSolution {
    /// How the solve ended.
    pub status: LpStatus,
    /// `E[sum C_objective]` under the occupation measure.
    pub objective: f64,
    /// `E[sum C_k]` for every cost `k` of the model, from the raw occupation measure.
    pub costs: Vec<f64>,
    /// One per [`ReachBound`]: `sum rho P(target) + beta(target)`.
    pub reach_probabilities: Vec<f64>,
    /// One per [`CostBound`], `>= 0`: the price of the bound, i.e. how much the objective improves (decreases
    /// when minimising, increases when maximising) per unit of extra budget `max`.
    pub bound_duals: Vec<f64>,
    /// One per [`ReachBound`], `>= 0`: how much the objective worsens per unit increase of `min_probability`.
    pub reach_duals: Vec<f64>,
    /// `rho` per choice of the model (0 for choices not in the LP).
    pub occupation: Vec<f64>,
    /// The stationary randomized policy (for optimal statuses).
    pub policy: Option<Policy>,
    /// Transient states whose action came from the fallback ([`Policy::toward_goal`]): unvisited states and
    /// states not in the LP.
    pub fallback_states: usize,
    /// LP variables (kept choices of states in the LP).
    pub num_variables: usize,
    /// LP constraints other than `rho >= 0`: flow, cost bound and reach rows.
    pub num_constraints: usize,
    /// Interior-point iterations of the main solve; for the decomposition, master LP solves (column-generation
    /// iterations, both phases).
    pub iterations: u32,
    /// Wall-clock seconds of the main solve (as clarabel measures it).
    pub solve_seconds: f64,
    /// Why the outcome is not optimal (`None` when it is).
    pub diagnosis: Option<Diagnosis>,
    /// A certified lower bound on the optimum (minimisation; NaN when none was computed): the Lagrangian dual
    /// function at the solution's prices (`bound_duals` = lambda, `reach_duals` = mu),
    /// `min_pi E[C_obj + sum lambda (C - B)] - sum mu (P - P_l)`, evaluated at a value vector that satisfies the
    /// dual constraints exactly (up to floating-point rounding). With an exact evaluation of the policy it bounds the optimality gap.
    pub lower_bound: f64,
    /// The algorithm that produced the answer ([`Method::Lp`] or [`Method::Decomposition`]).
    pub method: Method,
    /// Decomposition: columns (deterministic policies) generated; 0 for the LP.
    pub columns: usize,
    /// Decomposition: Gauss-Seidel sweeps over the product in all (value iteration and occupation measures);
    /// for the LP, the sweeps of the lower bound's value iteration.
    pub sweeps: usize,
}

impl LpSolution {
    /// Whether the status is `Optimal` or `AlmostOptimal`.
    pub fn is_optimal(&self) -> bool {
        self.status.is_optimal()
    }
}

/// Why a solve did not end optimally, in words and numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnosis {
    /// One or two lines a person can read, e.g. `bound on 'length' cannot be met: the minimum expected length
    /// is 152.3 > 140`.
    pub message: String,
    /// Whether the flow constraints alone (no bound at all) are feasible. They are for every valid model with
    /// all choices kept; a `keep_choice` mask under which no goal can be reached makes them infeasible. Only
    /// checked for infeasible outcomes (`true` otherwise).
    pub flow_feasible: bool,
    /// Whether the cost bounds alone (no reach bound) are feasible (`None` if not determined).
    pub cost_bounds_feasible: Option<bool>,
    /// Per [`ReachBound`]: the largest probability the cost bounds allow (`None` if not computed, or if the
    /// cost bounds alone are infeasible). Computed for infeasible outcomes with reach bounds.
    pub max_reach_probability: Vec<Option<f64>>,
    /// Per [`CostBound`]: its cost and the smallest expected value of that cost with no other constraint.
    /// Computed for infeasible outcomes.
    pub min_costs: Vec<(CostId, f64)>,
}
