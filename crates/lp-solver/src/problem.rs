//! The problem statement, the settings, and how a solve ended.

use lcmdp::{CostId, Lcmdp};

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
    /// variables, [`Method::Lp`] otherwise. The decomposition then runs on a budget of Gauss-Seidel sweeps
    /// that depends on the number of LP variables alone (`10 * variables^0.8`, at least 10,000): a solve that
    /// spends it without an answer (a long-horizon model, such as a random walk thousands of steps long) or
    /// whose value iteration does not converge within it is solved by the LP instead.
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
pub const AUTO_DECOMPOSITION_VARIABLES: usize = 1_000;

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

/// How a solve ended. The LP method reports clarabel's outcome (one arm per outcome of its solver status); the
/// decomposition maps its own outcomes onto the same arms.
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

    /// Its name in reports and tables: `optimal`, `almost_optimal`, `infeasible`, `almost_infeasible`,
    /// `unbounded`, `almost_unbounded`, `max_iterations`, `max_time`, `numerical_error`,
    /// `insufficient_progress`, `interrupted`.
    pub fn as_str(self) -> &'static str {
        match self {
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
