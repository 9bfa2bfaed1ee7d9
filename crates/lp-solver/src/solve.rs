//! The public entry point: validation and the choice of method. The methods are `lp` (clarabel) and `decomp`
//! (column generation); neither knows the other.

use crate::index::LpIndex;
use crate::validate::validate;
use crate::{AUTO_DECOMPOSITION_VARIABLES, Error, LpProblem, LpSettings, LpSolution, Method, Sense};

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
    validate(problem, settings)?;
    let index = LpIndex::new(problem.model, problem.keep_choice);
    let method = match settings.method {
        Method::Auto if problem.sense == Sense::Minimize && index.num_vars() > AUTO_DECOMPOSITION_VARIABLES => {
            Method::Decomposition
        }
        Method::Auto => Method::Lp,
        m => m,
    };
    match method {
        Method::Decomposition => crate::decomp::solve(problem, settings, index),
        _ => crate::lp::solve(problem, settings, index),
    }
}

#[cfg(test)]
pub(crate) mod tests;
