//! What proves an answer right: the solver's certified lower bound against the exact evaluation of the
//! returned policy.

use lp_solver::{LpSolution, Sense};
use sim::Evaluation;

use crate::Task;

/// The certificate of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Certificate {
    /// The solver's certified lower bound on the optimum of a minimisation (`None` when maximising, or when the
    /// solver found none).
    pub lower_bound: Option<f64>,
    /// The solver's certified upper bound on the optimum of a maximisation (`None` when minimising, or when the
    /// solver found none).
    pub upper_bound: Option<f64>,
    /// The objective of the returned policy, evaluated exactly.
    pub objective: f64,
    /// A rigorous bound on the error of that evaluation (see `sim::Evaluation::error_bounds`); the gap and the
    /// violations include it.
    pub evaluation_error: f64,
    /// How far from optimal the policy can be, relative to `max(1, |objective|)`: `objective + evaluation_error -
    /// lower_bound` when minimising, `upper_bound - (objective - evaluation_error)` when maximising (`None`
    /// without a bound).
    pub gap: Option<f64>,
    /// Per cost bound: `max(0, E[C] + error - max) / max(1, |max|)` under the exact evaluation.
    pub bound_violations: Vec<f64>,
    /// Per spec: `max(0, min_probability - (Pr - error))` under the exact evaluation.
    pub spec_violations: Vec<f64>,
    /// Per chance bound: `max(0, min_probability - (Pr(within budget) - error))` under the exact evaluation.
    pub chance_violations: Vec<f64>,
    /// The tolerance the numbers are checked against (`solver.certificate_tolerance`).
    pub tolerance: f64,
    /// Whether there is a gap, within `[-tolerance, tolerance]`, and every violation is within the tolerance.
    pub certified: bool,
}

impl Certificate {
    /// The certificate of `solution` given the exact evaluation `e` of its policy.
    pub fn new(solution: &LpSolution, e: &Evaluation, task: &Task) -> Self {
        let k = task.objective().as_usize();
        let value = e.costs[k];
        let err = &e.error_bounds;
        let evaluation_error = err.costs[k];
        let lower_bound =
            (task.sense() == Sense::Minimize && solution.lower_bound.is_finite()).then_some(solution.lower_bound);
        let upper_bound =
            (task.sense() == Sense::Maximize && solution.upper_bound.is_finite()).then_some(solution.upper_bound);
        let scale = value.abs().max(1.0);
        let gap = match (lower_bound, upper_bound) {
            (Some(lb), _) => Some((value + evaluation_error - lb) / scale),
            (_, Some(ub)) => Some((ub - (value - evaluation_error)) / scale),
            (None, None) => None,
        };
        let bound_violations = task
            .bounds()
            .iter()
            .map(|b| {
                let (k, max) = (b.bound.cost.as_usize(), b.bound.max);
                (e.costs[k] + err.costs[k] - max).max(0.0) / max.abs().max(1.0)
            })
            .collect::<Vec<f64>>();
        let spec_violations = task
            .specs()
            .iter()
            .zip(e.reach_probabilities.iter().zip(&err.reach_probabilities))
            .map(|(s, (&p, &ep))| (s.min_probability() - (p - ep)).max(0.0))
            .collect::<Vec<f64>>();
        let chance_violations = (0..task.chance().len())
            .map(|i| {
                let t = task.chance_target(i);
                (task.chance()[i].min_probability - (e.reach_probabilities[t] - err.reach_probabilities[t])).max(0.0)
            })
            .collect::<Vec<f64>>();
        let tolerance = task.solver().certificate_tolerance;
        // A gap below -tolerance means a policy better than the certified bound: one that breaks a constraint
        // (the violations say by how much) or a bound that is not one. Neither is certified.
        let certified = gap.is_some_and(|g| g <= tolerance && g >= -tolerance)
            && bound_violations.iter().chain(&spec_violations).chain(&chance_violations).all(|&v| v <= tolerance);
        Certificate {
            lower_bound,
            upper_bound,
            objective: value,
            evaluation_error,
            gap,
            bound_violations,
            spec_violations,
            chance_violations,
            tolerance,
            certified,
        }
    }

    /// The largest bound or spec violation.
    pub fn worst_violation(&self) -> f64 {
        self.bound_violations
            .iter()
            .chain(&self.spec_violations)
            .chain(&self.chance_violations)
            .copied()
            .fold(0.0, f64::max)
    }
}
