//! Checking a policy: exact evaluation by a sparse LU solve or by Gauss-Seidel sweeps with a rigorous error
//! bound, and seeded parallel Monte Carlo simulation (DESIGN.md section 6).
//!
//! Two independent ways to compute what a stationary randomized policy ([`lcmdp::Policy`]) achieves:
//!
//! - [`evaluate`] solves the induced absorbing Markov chain: the expected occupation `y` of the transient
//!   states reachable under the policy solves `(I - P_pi)^T y = beta`, and every expected cost and reach
//!   probability is a weighted sum over `y`. The result is an [`Evaluation`], with rigorous a-posteriori
//!   [`ErrorBounds`] on every number. [`evaluate_with`] takes [`EvalSettings`]: the [`EvalMethod`] (faer's
//!   sparse LU, Gauss-Seidel sweeps that stop once the bound is below a relative tolerance, or `Auto`: the LU
//!   for systems of up to 200 000 unknowns, the sweeps above, where the LU's time and memory grow
//!   superlinearly). It works on any model; in the planner, on the product. An improper policy (one that can
//!   get stuck away from the goal) is an [`Error::Improper`] naming a state, found by a graph search first.
//! - [`simulate`] runs trajectories on the ORIGINAL model with each spec's DFA run as a monitor on the label
//!   word, looking the product state up only to query the policy, so it checks the product construction end
//!   to end. It is configured by a [`SimConfig`] and returns a [`SimResult`] with means and 95% intervals
//!   ([`Summary`], [`Proportion`] with the Wilson interval). Each trajectory has its own seeded generator and
//!   statistics are merged in a fixed order, so a seed gives bitwise the same result on any number of threads.
//!
//! [`within`] tells whether a value lies in an interval, for reports that compare the three numbers (LP,
//! exact, simulated). All errors are one [`Error`] type.
//!
//! # Example
//! The paper's DFA on `A -> {D, B} -> goal C`: from `A` the robot reaches `D` with probability 0.3 and `B` with
//! 0.7; both step into the goal `C`. The word `A D C` satisfies `(A+B+C)*D(D+C)*`, `A B C` (no `D`) does not.
//! ```
//! use automaton::Dfa;
//! use lcmdp::{LcmdpBuilder, Policy, StateId};
//! use product::{Product, ProductMode, SpecAutomaton};
//! use sim::{EvalMethod, EvalSettings, SimConfig, evaluate, evaluate_with, simulate, within};
//!
//! let mut b = LcmdpBuilder::new(4, &["length"]);
//! b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 0.3), (StateId::new(2), 0.7)], &[1.0]);
//! b.add_choice(StateId::new(1), "go", &[(StateId::new(3), 1.0)], &[1.0]);
//! b.add_choice(StateId::new(2), "go", &[(StateId::new(3), 1.0)], &[1.0]);
//! b.set_goal(StateId::new(3)).set_initial(&[(StateId::new(0), 1.0)]);
//! for (s, l) in [(0, "A"), (1, "D"), (2, "B"), (3, "C")] { b.add_label(StateId::new(s), l); }
//! let model = b.build()?;
//!
//! let dfa = Dfa::from_language("(A+B+C)*D(D+C)*", &model.labels().region_letters()?)?;
//! let product = Product::build(&model, &[SpecAutomaton::new(&dfa, &model)?], ProductMode::Reachable)?;
//! let pm = product.model();
//! let policy = Policy::toward_goal(pm, None); // one choice per state: the only one
//!
//! let exact = evaluate(pm, &policy, &[product.accepting(0)])?;
//! assert!((exact.costs[0] - 2.0).abs() < 1e-12); // two steps, length 1 each
//! assert!((exact.reach_probabilities[0] - 0.3).abs() < 1e-12);
//! // The same by sweeps, certified: the distance to the exact value is within the reported bound.
//! let swept = evaluate_with(pm, &policy, &[product.accepting(0)], &EvalSettings {
//!     method: EvalMethod::Iterative,
//!     ..EvalSettings::default()
//! })?;
//! assert!((swept.reach_probabilities[0] - 0.3).abs() <= swept.error_bounds.reach_probabilities[0].max(1e-15));
//! assert!(swept.error_bounds.costs[0] <= 1e-10 * 2.0);
//!
//! let run = simulate(&model, &product, &policy, &SimConfig { trajectories: 500, seed: 7, ..Default::default() })?;
//! assert_eq!(run.costs[0].mean, 2.0); // every trajectory takes two steps
//! assert!(within(exact.reach_probabilities[0], run.satisfaction[0].ci95)); // 0.3 in the 95% interval
//! assert_eq!((run.goal_reached, run.truncated, run.off_policy), (500, 0, 0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

mod error;
mod eval;
mod simulate;
mod stats;

pub use error::{Error, ProductMismatch};
pub use eval::{ErrorBounds, EvalMethod, EvalSettings, Evaluation, evaluate, evaluate_with};
pub use simulate::{MAX_TOTALS, SimConfig, SimResult, simulate, trajectory_rng};
pub use stats::{Proportion, Summary, Z95, within};

#[cfg(test)]
mod tests;
