//! The answer of [`crate::solve`], and the one place where both methods' outcomes become one.

use std::time::Duration;

use lcmdp::Policy;

use crate::index::LpIndex;
use crate::{Diagnosis, LpProblem, LpStatus, Method, Sense};

/// What the method that produced the answer did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodStats {
    /// clarabel's interior point on the whole LP.
    Lp {
        /// Interior-point iterations of the main solve.
        iterations: u32,
        /// Gauss-Seidel sweeps of the lower bound's value iteration (0 when no bound was computed).
        bound_sweeps: usize,
    },
    /// Column generation.
    Decomposition {
        /// Master LP solves (column-generation iterations, both phases).
        iterations: u32,
        /// Columns (deterministic policies) generated.
        columns: usize,
        /// Gauss-Seidel sweeps in all (value iteration and occupation measures).
        sweeps: usize,
        /// Where the sweeps and the time went.
        profile: Profile,
    },
}

/// The work of one part of a decomposition solve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Work {
    /// Gauss-Seidel sweeps over the product (value iteration counts its policy sweeps too).
    pub sweeps: usize,
    /// Wall time.
    pub time: Duration,
}

impl Work {
    /// Adds `sweeps` sweeps that took `time`.
    pub(crate) fn add(&mut self, sweeps: usize, time: Duration) {
        self.sweeps += sweeps;
        self.time += time;
    }
}

/// Where a decomposition solve spent its sweeps and its time. The rest of the solve time is the master LPs,
/// the SSP's construction and orders, and the mixture's policy. The sweeps do not depend on the machine or the
/// number of threads; the times do (two solves' [`MethodStats`] hence compare unequal).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Profile {
    /// The pricing solves of the initial columns (value iteration, the greedy policy and the certified value).
    pub seeds: Work,
    /// The pricing solves of the column-generation iterations (both phases).
    pub pricing: Work,
    /// The occupation measures of the new columns (their costs and probabilities).
    pub columns: Work,
    /// The occupation measures of the mixture's plans (its randomized policy and the plans' values).
    pub mixture: Work,
}

impl MethodStats {
    /// The method's iterations: interior-point iterations for the LP, master LP solves for the decomposition.
    pub fn iterations(&self) -> u32 {
        match *self {
            MethodStats::Lp { iterations, .. } | MethodStats::Decomposition { iterations, .. } => iterations,
        }
    }

    /// The method: [`Method::Lp`] or [`Method::Decomposition`], never [`Method::Auto`].
    pub fn method(&self) -> Method {
        match self {
            MethodStats::Lp { .. } => Method::Lp,
            MethodStats::Decomposition { .. } => Method::Decomposition,
        }
    }
}

/// The answer of [`crate::solve`].
///
/// For an optimal status every number is the solver's (the LP's, or the decomposition's mixture); for
/// `MaxIterations`, `MaxTime`, `InsufficientProgress` and `NumericalError` the numbers come from the last
/// iterate when the method has one (clarabel's; not certified) and there is no policy; for infeasible and
/// unbounded outcomes the numbers are NaN (the objective is `+-inf` when unbounded) and the occupation is zero.
#[derive(Clone, Debug)]
pub struct LpSolution {
    /// How the solve ended.
    pub status: LpStatus,
    /// `E[sum C_objective]` under the occupation measure.
    pub objective: f64,
    /// `E[sum C_k]` for every cost `k` of the model, from the raw occupation measure.
    pub costs: Vec<f64>,
    /// One per [`crate::ReachBound`]: `sum rho P(target) + beta(target)`.
    pub reach_probabilities: Vec<f64>,
    /// One per [`crate::CostBound`], `>= 0`: the price of the bound, i.e. how much the objective improves
    /// (decreases when minimising, increases when maximising) per unit of extra budget `max`.
    pub bound_duals: Vec<f64>,
    /// One per [`crate::ReachBound`], `>= 0`: how much the objective worsens per unit increase of
    /// `min_probability`.
    pub reach_duals: Vec<f64>,
    /// `rho` per choice of the model (0 for choices not in the LP).
    pub occupation: Vec<f64>,
    /// The stationary randomized policy (for optimal statuses).
    pub policy: Option<Policy>,
    /// The decomposition's answer as a mixture of deterministic plans `(weight, plan)`, weights summing to 1:
    /// drawing one plan at the start with its weight and following it has the same expected costs and reach
    /// probabilities as [`LpSolution::policy`]. Empty for the LP method (an interior point's solution is the
    /// centre of the optimal face, not a vertex, so it is not a small mixture of deterministic policies) and
    /// for non-optimal outcomes.
    pub plans: Vec<(f64, Policy)>,
    /// One per plan of [`LpSolution::plans`], in order: its expected costs and reach probabilities, from its
    /// occupation measure (Gauss-Seidel until no sweep changes a visit count by more than 1e-13 of the largest;
    /// an estimate without an error bound, where `sim::evaluate` of the plan gives one).
    pub plan_values: Vec<PlanValues>,
    /// Transient states whose action came from the fallback ([`Policy::toward_goal`]): unvisited states and
    /// states not in the LP.
    pub fallback_states: usize,
    /// Per state of the model: whether its action came from the fallback (empty without a policy).
    pub fallback: Vec<bool>,
    /// LP variables (kept choices of states in the LP).
    pub num_variables: usize,
    /// LP constraints other than `rho >= 0`: flow, cost bound and reach rows.
    pub num_constraints: usize,
    /// Wall-clock seconds of the main solve (for the LP as clarabel measures it).
    pub solve_seconds: f64,
    /// Why the outcome is not optimal (`None` when it is).
    pub diagnosis: Option<Diagnosis>,
    /// A certified lower bound on the optimum (minimisation; NaN when none was computed): the Lagrangian dual
    /// function at the solution's prices (`bound_duals` = lambda, `reach_duals` = mu),
    /// `min_pi E[C_obj + sum lambda (C - B)] - sum mu (P - P_l)`, evaluated at a value vector that satisfies the
    /// dual constraints exactly (up to floating-point rounding). With an exact evaluation of the policy it
    /// bounds the optimality gap.
    pub lower_bound: f64,
    /// A certified upper bound on the optimum (maximisation by the LP method; NaN when none was computed or
    /// found): the dual objective at the solution's prices and a value vector checked to satisfy the dual
    /// constraints (up to floating-point rounding; see the crate's `upper` module). With an exact evaluation of
    /// the policy it bounds the optimality gap of a maximisation.
    pub upper_bound: f64,
    /// What the method that produced the answer did (and which method it was: [`LpSolution::method`]).
    pub stats: MethodStats,
}

impl LpSolution {
    /// Whether the status is `Optimal` or `AlmostOptimal`.
    pub fn is_optimal(&self) -> bool {
        self.status.is_optimal()
    }

    /// The algorithm that produced the answer ([`Method::Lp`] or [`Method::Decomposition`], never
    /// [`Method::Auto`]).
    pub fn method(&self) -> Method {
        self.stats.method()
    }

    /// The answer "infeasible" to `problem` without solving, for a reason the caller has proved (for example
    /// by graph analysis: no policy reaches a target with probability 1): no numbers, no policy, and
    /// `diagnosis`.
    pub fn proven_infeasible(problem: &LpProblem<'_>, diagnosis: Diagnosis) -> LpSolution {
        let index = LpIndex::new(problem.model, problem.keep_choice);
        let mut outcome = Outcome::new(LpStatus::Infeasible, MethodStats::Lp { iterations: 0, bound_sweeps: 0 });
        outcome.diagnosis = Some(diagnosis);
        LpSolution::assemble(problem, &index, outcome)
    }

    /// The answer to `problem` (whose LP is `index`) from what a method found: the one place an `LpSolution` is
    /// built. Numbers the outcome does not have are NaN (the occupation zero); the objective is the objective
    /// cost's expected value, or `-inf` / `+inf` (by the sense) for an unbounded status.
    pub(crate) fn assemble(problem: &LpProblem<'_>, index: &LpIndex, outcome: Outcome) -> LpSolution {
        let model = problem.model;
        let nk = model.cost_names().len();
        let (nb, nr) = (problem.bounds.len(), problem.reach.len());
        let Outcome {
            status,
            estimate,
            occupation,
            policy,
            plans,
            plan_values,
            lower_bound,
            upper_bound,
            diagnosis,
            stats,
            solve_seconds,
        } = outcome;
        let estimate = estimate.unwrap_or_else(|| Estimate {
            costs: vec![f64::NAN; nk],
            reach_probabilities: vec![f64::NAN; nr],
            bound_duals: vec![f64::NAN; nb],
            reach_duals: vec![f64::NAN; nr],
        });
        debug_assert_eq!(
            (estimate.costs.len(), estimate.reach_probabilities.len(), estimate.bound_duals.len()),
            (nk, nr, nb)
        );
        let objective = if status.is_unbounded() {
            match problem.sense {
                Sense::Minimize => f64::NEG_INFINITY,
                Sense::Maximize => f64::INFINITY,
            }
        } else {
            estimate.costs[problem.objective.as_usize()]
        };
        let (policy, fallback) = policy.map_or((None, Vec::new()), |(p, f)| (Some(p), f));
        let fallback_states = fallback.iter().filter(|&&f| f).count();
        LpSolution {
            status,
            objective,
            costs: estimate.costs,
            reach_probabilities: estimate.reach_probabilities,
            bound_duals: estimate.bound_duals,
            reach_duals: estimate.reach_duals,
            occupation: occupation.unwrap_or_else(|| vec![0.0; model.num_choices()]),
            policy,
            plans,
            plan_values,
            fallback_states,
            fallback,
            num_variables: index.num_vars(),
            num_constraints: index.num_rows + nb + nr,
            solve_seconds,
            diagnosis,
            lower_bound,
            upper_bound,
            stats,
        }
    }
}

/// The expected costs and reach probabilities of one deterministic plan of a mixture.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanValues {
    /// `E[sum C_k]` for every cost of the model.
    pub costs: Vec<f64>,
    /// One per [`crate::ReachBound`].
    pub reach_probabilities: Vec<f64>,
}

/// A method's numbers for the answer (or for its last iterate).
pub(crate) struct Estimate {
    /// `E[sum C_k]` for every cost.
    pub(crate) costs: Vec<f64>,
    /// Per reach bound.
    pub(crate) reach_probabilities: Vec<f64>,
    /// Per cost bound, `>= 0`.
    pub(crate) bound_duals: Vec<f64>,
    /// Per reach bound, `>= 0`.
    pub(crate) reach_duals: Vec<f64>,
}

/// What a method found, before [`LpSolution::assemble`] makes it an answer.
pub(crate) struct Outcome {
    pub(crate) status: LpStatus,
    /// The numbers, if the method has any.
    pub(crate) estimate: Option<Estimate>,
    /// `rho` per choice of the model, if the method has it.
    pub(crate) occupation: Option<Vec<f64>>,
    /// The policy and which states took the fallback.
    pub(crate) policy: Option<(Policy, Vec<bool>)>,
    /// The decomposition's deterministic plans with their weights.
    pub(crate) plans: Vec<(f64, Policy)>,
    /// Their values.
    pub(crate) plan_values: Vec<PlanValues>,
    /// The certified lower bound (NaN if none).
    pub(crate) lower_bound: f64,
    /// The certified upper bound (NaN if none).
    pub(crate) upper_bound: f64,
    pub(crate) diagnosis: Option<Diagnosis>,
    pub(crate) stats: MethodStats,
    pub(crate) solve_seconds: f64,
}

impl Outcome {
    /// An outcome with `status` and nothing else yet.
    pub(crate) fn new(status: LpStatus, stats: MethodStats) -> Outcome {
        Outcome {
            status,
            estimate: None,
            occupation: None,
            policy: None,
            plans: Vec::new(),
            plan_values: Vec::new(),
            lower_bound: f64::NAN,
            upper_bound: f64::NAN,
            diagnosis: None,
            stats,
            solve_seconds: 0.0,
        }
    }
}
