//! The occupation-measure linear program of an absorbing constrained MDP (Altman 1999), solved with clarabel.
//!
//! Given any [`lcmdp::Lcmdp`] (for the planner: the product of the model with the DFA of the task), an
//! objective cost, upper bounds on other expected costs ([`CostBound`]) and lower bounds on the probability
//! of ending in flagged absorbing states ([`ReachBound`]: acceptance comes in as a mask, this crate knows
//! nothing of automata), [`solve`] builds the LP over occupation measures `rho(x, a)`:
//!
//! - flow, for every transient state `y` in the LP: `sum_a rho(y,a) - sum_{x,a} rho(x,a) P(y|x,a) = beta(y)`;
//! - objective `min` (or `max`) `sum rho C_0`; bounds `sum rho C_i <= B_i`;
//! - reach: `sum rho(x,a) P(target|x,a) + beta(target) >= P_l`;
//!
//! assembles it straight into clarabel's CSC arrays (a column is one choice: one row of the transition matrix)
//! and returns an [`LpSolution`]: an [`LpStatus`], the expected value of every cost, the reach probabilities,
//! the prices of the bounds (duals), the occupation measure and the stationary randomized [`lcmdp::Policy`]
//! `pi(a|x) = rho(x,a) / sum_b rho(x,b)`, with a documented fallback on unvisited states. Infeasible and
//! unbounded problems are statuses with a [`Diagnosis`] ("bound on 'length' cannot be met: the minimum expected
//! length is 2 > 1.5", with its [`DiagnosisKind`] and the [`Violation`]s in numbers), not errors; [`Error`] is
//! for malformed problems.
//!
//! With [`LpSettings::method`] = [`Method::Decomposition`] the same problem is solved by Dantzig-Wolfe column
//! generation instead: a tiny master LP mixes deterministic policies under the bound rows, each new policy comes
//! from value iteration on the model (an unconstrained shortest-path problem at the master's prices), and the
//! mixture becomes a stationary policy through the policies' occupation measures. Both methods fill
//! [`LpSolution::lower_bound`], a certified lower bound on the optimum (the Lagrangian at the solution's
//! prices); with an exact evaluation of the policy it bounds the optimality gap.
//!
//! [`write_mps`] writes exactly the LP that [`solve`] solves (unscaled) as free MPS, with an [`LpExportInfo`],
//! so that another solver can check it (`scripts/check_lp_with_highs.py` runs HiGHS on it).
//!
//! Core types: [`LpProblem`], [`LpSettings`], [`Method`], [`LpSolution`] (with its [`MethodStats`]),
//! [`LpStatus`], [`Diagnosis`], [`LpExportInfo`].
//!
//! # Example
//! From state 0, `safe` reaches the goal at risk 0 and length 4; `fast` costs risk 1 and length 1, and reaches
//! the goal only half of the time (otherwise it stays). With a length budget of 3 the optimum randomizes:
//! `rho(fast) = 4 - B = 1`, `rho(safe) = 1 - rho(fast) / 2 = 1/2`, so risk 1 and `pi(safe | 0) = 1/3`.
//! ```
//! use lcmdp::{CostId, LcmdpBuilder, StateId};
//! use lp_solver::{Constraint, CostBound, DiagnosisKind, LpProblem, LpSettings, LpStatus, Method, solve};
//!
//! let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
//! b.add_choice(StateId::new(0), "safe", &[(StateId::new(1), 1.0)], &[0.0, 4.0]);
//! b.add_choice(StateId::new(0), "fast", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[1.0, 1.0]);
//! b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
//! let model = b.build()?;
//!
//! let mut problem = LpProblem::new(&model, CostId::new(0));
//! problem.bounds.push(CostBound { cost: CostId::new(1), max: 3.0 });
//! let sol = solve(&problem, &LpSettings::default())?;
//! assert_eq!(sol.status, LpStatus::Optimal);
//! assert!((sol.objective - 1.0).abs() < 1e-6);
//! assert!((sol.costs[1] - 3.0).abs() < 1e-6);
//! // One more unit of length budget saves one unit of risk.
//! assert!((sol.bound_duals[0] - 1.0).abs() < 1e-6);
//! let policy = sol.policy.as_ref().unwrap();
//! let (choices, probs) = policy.distribution(StateId::new(0));
//! assert_eq!(choices.len(), 2);
//! assert!((probs[0] - 1.0 / 3.0).abs() < 1e-6);
//!
//! // A budget below the shortest expected length (2 steps) is infeasible, with a diagnosis.
//! problem.bounds[0].max = 1.5;
//! let sol = solve(&problem, &LpSettings::default())?;
//! assert_eq!(sol.status, LpStatus::Infeasible);
//! let why = sol.diagnosis.unwrap();
//! assert_eq!(why.message, "bound on 'length' cannot be met: the minimum expected length is 2 > 1.5");
//! assert_eq!((why.kind, why.violations[0].constraint), (DiagnosisKind::Infeasible, Constraint::Bound(0)));
//! assert!((why.violations[0].best - 2.0).abs() < 1e-6);
//!
//! // Column generation finds the same optimum, certified: its lower bound is the optimum.
//! problem.bounds[0].max = 3.0;
//! let settings = LpSettings { method: Method::Decomposition, ..LpSettings::default() };
//! let sol = solve(&problem, &settings)?;
//! assert_eq!((sol.status, sol.method()), (LpStatus::Optimal, Method::Decomposition));
//! assert!((sol.objective - 1.0).abs() < 1e-9 && (sol.lower_bound - 1.0).abs() < 1e-7);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

// Modules, each depending only on those above it: the two methods (`lp`, `decomp`) share the problem's
// structure (`index`, `ssp`), the pricing problem and its Lagrangian bound (`pricing`), the diagnosis and the
// one constructor of the answer (`solution`), and never import each other; `solve` chooses between them.
mod decomp;
mod diagnosis;
mod error;
mod index;
mod lp;
mod mps;
mod pricing;
mod problem;
mod solution;
mod solve;
mod ssp;
mod upper;
mod validate;

pub use decomp::parametric::{
    CurvePiece, CurveRow, EVALUATION_ALLOWANCE, LowerLine, ParametricCurve, curve_by_decomposition, parametric_curve,
};
pub use diagnosis::{Constraint, Diagnosis, DiagnosisKind, Violation};
pub use error::Error;
pub use mps::{LpExportInfo, write_mps};
pub use problem::{
    AUTO_DECOMPOSITION_VARIABLES, CostBound, ENTRY_THRESHOLD, LpProblem, LpSettings, LpStatus, Method, ReachBound,
    Sense,
};
pub use solution::{LpSolution, MethodStats, PlanValues, Profile, Work};
pub use solve::{Iteration, ReachMax, SolveOptions, WarmStart, max_reach_probability, solve, solve_warm, solve_with};
