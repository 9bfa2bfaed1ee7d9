//! The public entry point: validation and the choice of method. The methods are `lp` (clarabel) and `decomp`
//! (column generation); neither knows the other.

use crate::index::LpIndex;
use crate::validate::validate;
use crate::{
    AUTO_DECOMPOSITION_VARIABLES, Error, LpProblem, LpSettings, LpSolution, LpStatus, Method, MethodStats, Sense,
};

/// Solves the occupation-measure LP of `problem` (see [`LpProblem`] for which variables exist) with the
/// method of [`LpSettings::method`]: clarabel on the whole LP (described below), or column generation (see
/// [`Method::Decomposition`]; same answer fields, the policy a mixture of deterministic ones, unvisited states
/// take the heaviest column's choice). Both set [`LpSolution::lower_bound`] when minimising.
///
/// On an optimal outcome the solution carries every cost of the model, the reach probabilities, the duals of
/// the bounds, the occupation measure and the extracted policy: `pi(a|x) = rho(x,a) / sum_b rho(x,b)` on
/// visited states (see [`LpSettings::zero_occupation`]), [`lcmdp::Policy::toward_goal`] (restricted to the kept
/// choices) everywhere else. Infeasible, unbounded and stalled solves are statuses with a [`crate::Diagnosis`]; an
/// infeasible one is explained by up to `1 + #bounds + #reach` auxiliary solves.
///
/// # Errors
/// A malformed problem or setting (unknown cost id, NaN or infinite bound, probability outside `[0, 1]`, mask
/// of the wrong length, a setting out of range; [`Error::DecompositionCannotMaximize`]), never an infeasible
/// one; [`Error::NotConverged`] when the decomposition runs out of sweeps, [`Error::Clarabel`] if clarabel
/// rejects an assembled LP (a bug).
///
/// # Complexity
/// LP: assembly is one pass over the kept choices' transitions; the solve is clarabel's interior-point method
/// with its sparse LDL factorisation of the KKT system. Decomposition: a few dozen to a few thousand
/// Gauss-Seidel sweeps over the kept transitions (docs/benchmarks.md), memory linear in the transitions.
pub fn solve(problem: &LpProblem<'_>, settings: &LpSettings) -> Result<LpSolution, Error> {
    solve_with(problem, settings, SolveOptions::default())
}

/// [`solve`], reusing what earlier solves left in `warm` and leaving this one's there: for a sequence of solves
/// of the same model, kept choices and reach targets with other right-hand sides, objectives or bounds (a
/// trade-off curve, a parameter sweep).
///
/// The decomposition then skips its seed solves when the objective and the bounded costs are those of the last
/// seeding, starts from the columns (deterministic policies with their exact costs) of the earlier solves, and
/// reuses its renumbered shortest-path problem. Every pricing solve and the certified lower bound are computed
/// afresh, so the answer is as certified as a cold one; it can be a different optimal mixture when the optimum is
/// not unique. A problem that differs in its model, kept choices or targets (checked by a hash over them, one
/// pass over the transitions) starts cold and replaces the warm start. The LP method has no warm start
/// (clarabel's interior point starts from its own central point) and leaves `warm` as it is.
///
/// # Errors
/// As [`solve`].
///
/// # Example
/// ```
/// use lcmdp::{CostId, LcmdpBuilder, StateId};
/// use lp_solver::{CostBound, LpProblem, LpSettings, Method, WarmStart, solve_warm};
///
/// let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
/// b.add_choice(StateId::new(0), "safe", &[(StateId::new(1), 1.0)], &[0.0, 4.0]);
/// b.add_choice(StateId::new(0), "fast", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[1.0, 1.0]);
/// b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
/// let model = b.build()?;
/// let settings = LpSettings { method: Method::Decomposition, ..LpSettings::default() };
/// let mut warm = WarmStart::new();
/// // Risk 4 - B for a length budget B in [2, 4] (the crate example): one solve per budget.
/// for budget in [2.5, 3.0, 3.5] {
///     let mut problem = LpProblem::new(&model, CostId::new(0));
///     problem.bounds.push(CostBound { cost: CostId::new(1), max: budget });
///     let sol = solve_warm(&problem, &settings, &mut warm)?;
///     assert!((sol.objective - (4.0 - budget)).abs() < 1e-9);
/// }
/// assert_eq!(warm.columns(), 2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn solve_warm(problem: &LpProblem<'_>, settings: &LpSettings, warm: &mut WarmStart) -> Result<LpSolution, Error> {
    solve_with(problem, settings, SolveOptions { warm: Some(warm), ..SolveOptions::default() })
}

/// What [`solve_with`] takes besides the problem and the settings.
#[derive(Default)]
pub struct SolveOptions<'a> {
    /// Reuse and leave the work of other solves here (see [`solve_warm`]).
    pub warm: Option<&'a mut WarmStart>,
    /// Told after every column-generation iteration of the decomposition (the LP method does not call it).
    pub progress: Option<&'a dyn Fn(&Iteration)>,
}

impl std::fmt::Debug for SolveOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SolveOptions")
            .field("warm", &self.warm)
            .field("progress", &self.progress.map(|_| "Fn(&Iteration)"))
            .finish()
    }
}

/// One column-generation iteration, as [`SolveOptions::progress`] hears of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iteration {
    /// 1: finding a mixture that meets the bounds; 2: optimising.
    pub phase: u8,
    /// Master solves so far in this phase.
    pub iteration: u32,
    /// The master's objective (phase 1: the total relative violation).
    pub objective: f64,
    /// The best certified lower bound on it so far.
    pub lower_bound: f64,
    /// `(objective - lower_bound) / max(1, |objective|)`: the method stops when it is at most
    /// [`LpSettings::gap_tolerance`].
    pub gap: f64,
    /// Gauss-Seidel sweeps of the solve so far.
    pub sweeps: usize,
    /// Seconds since the solve started.
    pub seconds: f64,
}

/// [`solve`] with [`SolveOptions`]: a warm start and a progress callback.
///
/// # Errors
/// As [`solve`].
pub fn solve_with(
    problem: &LpProblem<'_>,
    settings: &LpSettings,
    options: SolveOptions<'_>,
) -> Result<LpSolution, Error> {
    validate(problem, settings)?;
    let mut options = options;
    let index = LpIndex::new(problem.model, problem.keep_choice);
    if let Some(solution) = slack_first(problem, settings, &index, &mut options)? {
        return Ok(solution);
    }
    match method(problem, settings, &index) {
        Method::Decomposition if settings.method == Method::Auto => {
            // `auto`'s decomposition runs on a budget of sweeps; past it (a long-horizon model, where every
            // value iteration takes about the expected number of steps in sweeps) the LP solves the problem.
            let budget = sweep_budget(index.num_vars());
            let warm = options.warm.map(|w| &mut w.inner);
            match crate::decomp::solve(problem, settings, index.clone(), warm, options.progress, Some(budget)) {
                Ok(s) if s.status.is_optimal() || !over_budget(&s, budget) => Ok(s),
                Ok(_) | Err(Error::NotConverged { .. }) => crate::lp::solve(problem, settings, index),
                Err(e) => Err(e),
            }
        }
        Method::Decomposition => {
            crate::decomp::solve(problem, settings, index, options.warm.map(|w| &mut w.inner), options.progress, None)
        }
        _ => crate::lp::solve(problem, settings, index),
    }
}

/// The sweeps that [`Method::Auto`]'s decomposition may spend on a problem with `variables` LP variables before
/// the LP takes over: `10 * variables^0.8`, at least 10,000. The LP's time grows about as `variables^1.8`
/// (docs/benchmarks.md) and a sweep's as `variables`, so this is about a tenth of the sweeps that the LP's time
/// would buy at 83,000 variables (25 s against about 0.17 ms a sweep), on every size; the paper's grids need
/// far fewer (about 1,000 at 50 x 51, 15,000 at 1000 x 1000, where the budget is over a million). It depends
/// on the size alone, so the method chosen does not depend on the machine.
pub(crate) fn sweep_budget(variables: usize) -> usize {
    ((10.0 * (variables as f64).powf(0.8)) as usize).max(10_000)
}

/// Whether the decomposition's answer `s` stopped on the sweep budget.
fn over_budget(s: &LpSolution, budget: usize) -> bool {
    matches!(s.stats, MethodStats::Decomposition { sweeps, .. } if sweeps > budget)
}

/// A cost bound whose budget is more than this many times the largest one-step cost of its cost (over the LP's
/// choices) is first left out: see [`slack_first`].
pub(crate) const SLACK_BUDGET_STEPS: f64 = 1e6;

/// Budgets far above what one step costs (`max > SLACK_BUDGET_STEPS * max_c C_b(c)`, any `max >= 0` for a
/// cost that no kept choice has) put numbers a million times apart into one LP, and the interior point can
/// then fail on a well-posed problem (seen: `max = 1e12` on a length reported unbounded). Such bounds are
/// usually slack. The problem is solved without them first; when that answer is optimal and meets every left-out
/// bound, it is the answer to the whole problem (its feasible set holds the whole problem's, and the answer
/// lies in the smaller one), with price 0 on the left-out bounds. Otherwise `None`: the caller solves the whole
/// problem. The certificate of the answer is the smaller problem's, which bounds the whole problem's optimum.
fn slack_first(
    problem: &LpProblem<'_>,
    settings: &LpSettings,
    index: &LpIndex,
    options: &mut SolveOptions<'_>,
) -> Result<Option<LpSolution>, Error> {
    let model = problem.model;
    let step = |k: lcmdp::CostId| {
        index.var_choice.iter().map(|&c| model.cost(lcmdp::ChoiceId::new(c as usize), k)).fold(0.0f64, f64::max)
    };
    let huge: Vec<usize> = (0..problem.bounds.len())
        .filter(|&i| {
            let b = &problem.bounds[i];
            b.max >= 0.0 && b.max > SLACK_BUDGET_STEPS * step(b.cost)
        })
        .collect();
    if huge.is_empty() {
        return Ok(None);
    }
    let mut smaller = problem.clone();
    smaller.bounds = (0..problem.bounds.len()).filter(|i| !huge.contains(i)).map(|i| problem.bounds[i]).collect();
    let inner = SolveOptions { warm: options.warm.as_deref_mut(), progress: options.progress };
    let mut solution = solve_with(&smaller, settings, inner)?;
    let meets = |i: usize| {
        let b = &problem.bounds[i];
        solution.costs[b.cost.as_usize()] <= b.max
    };
    if solution.status != LpStatus::Optimal || !huge.iter().all(|&i| meets(i)) {
        return Ok(None);
    }
    let mut duals = solution.bound_duals.iter().copied();
    solution.bound_duals =
        (0..problem.bounds.len()).map(|i| if huge.contains(&i) { 0.0 } else { duals.next().unwrap_or(0.0) }).collect();
    solution.num_constraints += huge.len();
    Ok(Some(solution))
}

/// The method [`LpSettings::method`] implies for `problem`.
fn method(problem: &LpProblem<'_>, settings: &LpSettings, index: &LpIndex) -> Method {
    match settings.method {
        Method::Auto if problem.sense == Sense::Minimize && index.num_vars() > AUTO_DECOMPOSITION_VARIABLES => {
            Method::Decomposition
        }
        Method::Auto => Method::Lp,
        m => m,
    }
}

/// What [`solve_warm`] and [`max_reach_probability`] carry from one solve to the next (opaque): the
/// decomposition's columns (at most 128, and at most 256 MB of policies; the most recently used stay), its
/// renumbered shortest-path problem and its seed solves' results.
#[derive(Default)]
pub struct WarmStart {
    inner: Option<crate::decomp::Warm>,
}

impl WarmStart {
    /// An empty warm start: the next solve starts cold.
    pub fn new() -> WarmStart {
        WarmStart::default()
    }

    /// The columns (deterministic policies) held.
    pub fn columns(&self) -> usize {
        self.inner.as_ref().map_or(0, |w| w.num_columns())
    }

    /// Forgets everything: the next solve starts cold.
    pub fn clear(&mut self) {
        self.inner = None;
    }

    /// The decomposition's part (for [`crate::parametric_curve`]).
    pub(crate) fn decomposition(&mut self) -> &mut Option<crate::decomp::Warm> {
        &mut self.inner
    }
}

impl std::fmt::Debug for WarmStart {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WarmStart").field("columns", &self.columns()).finish()
    }
}

/// The answer of [`max_reach_probability`].
#[derive(Clone, Debug, PartialEq)]
pub struct ReachMax {
    /// `Optimal` when the probability was found; `Infeasible` when the other constraints cannot be met; a
    /// not-solved status otherwise.
    pub status: LpStatus,
    /// The largest probability found, achieved by a policy that meets the other constraints (NaN unless
    /// optimal).
    pub probability: f64,
    /// The decomposition's certified upper bound on the largest probability (NaN for the LP method, whose
    /// answer is clarabel's to its tolerance, and unless optimal).
    pub upper_bound: f64,
    /// A policy that reaches [`ReachMax::probability`] within the bounds (the master's mixture, or the LP's
    /// occupation measure's policy), with the transient states that took the fallback; `None` unless optimal
    /// or almost optimal. Evaluate it exactly before relying on its numbers. (The decomposition's costs its
    /// mixture's occupation solves: on the paper's grids 1-3% of a solve's time, docs/benchmarks.md.)
    pub policy: Option<(lcmdp::Policy, Vec<bool>)>,
    /// What the method did.
    pub stats: MethodStats,
    /// Wall-clock seconds.
    pub solve_seconds: f64,
}

/// The largest probability of reaching reach bound `j`'s target that the cost bounds and the other reach
/// bounds of `problem` allow (bound `j`'s own `min_probability` and the objective are ignored): the feasibility
/// boundary of bound `j`. One LP, or one column generation (maximising a probability is well posed for it: the
/// pricing problem is a shortest path with terminal rewards), with the method of `settings` (`Auto` picks as
/// for minimisation); `warm` as for [`solve_warm`].
///
/// # Errors
/// As [`solve`]; `j` out of range is [`Error::Settings`] with the field `reach bound`.
///
/// # Example
/// ```
/// use lcmdp::{CostId, LcmdpBuilder, StateId};
/// use lp_solver::{CostBound, LpProblem, LpSettings, LpStatus, Method, ReachBound, WarmStart, max_reach_probability};
///
/// // From 0, `long` reaches the target (state 1) surely at length 2; `short` ends in state 2 at length 1.
/// let mut b = LcmdpBuilder::new(3, &["length"]);
/// b.add_choice(StateId::new(0), "long", &[(StateId::new(1), 1.0)], &[2.0]);
/// b.add_choice(StateId::new(0), "short", &[(StateId::new(2), 1.0)], &[1.0]);
/// b.set_goal(StateId::new(1)).set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
/// let model = b.build()?;
/// let target = [false, true, false];
/// let mut problem = LpProblem::new(&model, CostId::new(0));
/// problem.bounds.push(CostBound { cost: CostId::new(0), max: 1.5 });
/// problem.reach.push(ReachBound { name: "task".into(), target: &target, min_probability: 0.9 });
/// // Length 1 + p <= 1.5: at most half of the runs can take the long way, and the policy that reaches 0.5
/// // takes it half of the time.
/// for method in [Method::Lp, Method::Decomposition] {
///     let settings = LpSettings { method, ..LpSettings::default() };
///     let best = max_reach_probability(&problem, 0, &settings, &mut WarmStart::new())?;
///     assert_eq!(best.status, LpStatus::Optimal);
///     assert!((best.probability - 0.5).abs() < 1e-7, "{best:?}");
///     let (policy, _) = best.policy.as_ref().expect("a policy");
///     let long = policy.entries(StateId::new(0)).find(|e| e.0.as_usize() == 0).map_or(0.0, |e| e.1);
///     assert!((long - 0.5).abs() < 1e-6, "{policy:?}");
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn max_reach_probability(
    problem: &LpProblem<'_>,
    j: usize,
    settings: &LpSettings,
    warm: &mut WarmStart,
) -> Result<ReachMax, Error> {
    if j >= problem.reach.len() {
        return Err(Error::Settings {
            field: "reach bound",
            value: j.to_string(),
            expected: "the index of one of the problem's reach bounds",
        });
    }
    let mut problem = problem.clone();
    problem.reach[j].min_probability = 0.0;
    problem.sense = Sense::Minimize;
    validate(&problem, settings)?;
    let index = LpIndex::new(problem.model, problem.keep_choice);
    match method(&problem, settings, &index) {
        Method::Decomposition => crate::decomp::max_reach(&problem, settings, index, j, Some(&mut warm.inner)),
        _ => crate::lp::max_reach(&problem, settings, index, j),
    }
}

#[cfg(test)]
pub(crate) mod tests;
