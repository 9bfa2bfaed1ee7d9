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
//! length is 2 > 1.5"), not errors; [`Error`] is for malformed problems.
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
//! Core types: [`LpProblem`], [`LpSettings`], [`Method`], [`LpSolution`], [`LpStatus`], [`Diagnosis`],
//! [`LpExportInfo`].
//!
//! # Example
//! From state 0, `safe` reaches the goal at risk 0 and length 4; `fast` costs risk 1 and length 1, and reaches
//! the goal only half of the time (otherwise it stays). With a length budget of 3 the optimum randomizes:
//! `rho(fast) = 4 - B = 1`, `rho(safe) = 1 - rho(fast) / 2 = 1/2`, so risk 1 and `pi(safe | 0) = 1/3`.
//! ```
//! use lcmdp::{CostId, LcmdpBuilder, StateId};
//! use lp_solver::{CostBound, LpProblem, LpSettings, LpStatus, Method, solve};
//!
//! let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
//! b.add_choice(StateId(0), "safe", &[(StateId(1), 1.0)], &[0.0, 4.0]);
//! b.add_choice(StateId(0), "fast", &[(StateId(0), 0.5), (StateId(1), 0.5)], &[1.0, 1.0]);
//! b.set_goal(StateId(1)).set_initial(&[(StateId(0), 1.0)]);
//! let model = b.build()?;
//!
//! let mut problem = LpProblem::new(&model, CostId(0));
//! problem.bounds.push(CostBound { cost: CostId(1), max: 3.0 });
//! let sol = solve(&problem, &LpSettings::default())?;
//! assert_eq!(sol.status, LpStatus::Optimal);
//! assert!((sol.objective - 1.0).abs() < 1e-6);
//! assert!((sol.costs[1] - 3.0).abs() < 1e-6);
//! // One more unit of length budget saves one unit of risk.
//! assert!((sol.bound_duals[0] - 1.0).abs() < 1e-6);
//! let policy = sol.policy.as_ref().unwrap();
//! let (choices, probs) = policy.distribution(StateId(0));
//! assert_eq!(choices.len(), 2);
//! assert!((probs[0] - 1.0 / 3.0).abs() < 1e-6);
//!
//! // A budget below the shortest expected length (2 steps) is infeasible, with a diagnosis.
//! problem.bounds[0].max = 1.5;
//! let sol = solve(&problem, &LpSettings::default())?;
//! assert_eq!(sol.status, LpStatus::Infeasible);
//! let why = sol.diagnosis.unwrap().message;
//! assert_eq!(why, "bound on 'length' cannot be met: the minimum expected length is 2 > 1.5");
//!
//! // Column generation finds the same optimum, certified: its lower bound is the optimum.
//! problem.bounds[0].max = 3.0;
//! let settings = LpSettings { method: Method::Decomposition, ..LpSettings::default() };
//! let sol = solve(&problem, &settings)?;
//! assert_eq!((sol.status, sol.method), (LpStatus::Optimal, Method::Decomposition));
//! assert!((sol.objective - 1.0).abs() < 1e-9 && (sol.lower_bound - 1.0).abs() < 1e-7);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod decomp;
mod error;
mod lp;
mod mps;
mod problem;
mod solve;

pub use error::Error;
pub use mps::{LpExportInfo, write_mps};
pub use problem::{
    AUTO_DECOMPOSITION_VARIABLES, CostBound, Diagnosis, ENTRY_THRESHOLD, LpProblem, LpSettings, LpSolution, LpStatus,
    Method, ReachBound, Sense,
};
pub use solve::solve;
