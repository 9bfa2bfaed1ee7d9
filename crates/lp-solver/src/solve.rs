//! The public entry point: validation, the main solve, policy extraction and the diagnosis of failures.

use lcmdp::{ChoiceId, CostId, Lcmdp, Policy, StateId};

use crate::lp::{self, LpIndex, NONE, Objective, RawReach, RawSolution};
use crate::{
    AUTO_DECOMPOSITION_VARIABLES, Diagnosis, Error, LpProblem, LpSettings, LpSolution, LpStatus, Method, Sense,
};

/// Solves the occupation-measure LP of `problem` (see [`LpProblem`] for which variables exist) with the
/// method of [`LpSettings::method`]: clarabel on the whole LP (described below), or column generation (see
/// [`Method::Decomposition`]; same answer fields, the policy a mixture of deterministic ones, unvisited states
/// take the heaviest column's choice). Both set [`LpSolution::lower_bound`] when minimising.
///
/// On an optimal outcome the solution carries every cost of the model, the reach probabilities, the duals of
/// the bounds, the occupation measure and the extracted policy: `pi(a|x) = rho(x,a) / sum_b rho(x,b)` on
/// visited states (see [`LpSettings::zero_occupation`]), [`Policy::toward_goal`] (restricted to the kept
/// choices) everywhere else. Infeasible, unbounded and stalled solves are statuses with a [`Diagnosis`]; an
/// infeasible one is explained by up to `1 + #bounds + #reach` auxiliary solves.
///
/// # Errors
/// A malformed problem or setting (unknown cost id, NaN or infinite bound, probability outside `[0, 1]`, mask
/// of the wrong length; a maximisation with [`Method::Decomposition`]), never an infeasible one.
///
/// # Complexity
/// LP: assembly is one pass over the kept choices' transitions; the solve is clarabel's interior-point method
/// with its sparse LDL factorisation of the KKT system. Decomposition: a few dozen to a few thousand
/// Gauss-Seidel sweeps over the kept transitions (docs/benchmarks.md), memory linear in the transitions.
pub fn solve(problem: &LpProblem<'_>, settings: &LpSettings) -> Result<LpSolution, Error> {
    validate(problem, settings)?;
    let model = problem.model;
    let index = LpIndex::new(model, problem.keep_choice);
    let method = match settings.method {
        Method::Auto if problem.sense == Sense::Minimize && index.num_vars() > AUTO_DECOMPOSITION_VARIABLES => {
            Method::Decomposition
        }
        Method::Auto => Method::Lp,
        m => m,
    };
    if method == Method::Decomposition {
        drop(index);
        return crate::decomp::solve(problem, settings);
    }
    let reach: Vec<RawReach<'_>> =
        problem.reach.iter().map(|r| RawReach { target: r.target, min: r.min_probability }).collect();
    let sign = match problem.sense {
        Sense::Minimize => 1.0,
        Sense::Maximize => -1.0,
    };
    let raw =
        lp::solve_raw(model, &index, Objective::Cost(problem.objective, sign), &problem.bounds, &reach, settings)?;
    let nk = model.cost_names().len();
    let (nb, nr) = (problem.bounds.len(), problem.reach.len());
    let mut sol = LpSolution {
        status: raw.status,
        objective: f64::NAN,
        costs: vec![f64::NAN; nk],
        reach_probabilities: vec![f64::NAN; nr],
        bound_duals: vec![f64::NAN; nb],
        reach_duals: vec![f64::NAN; nr],
        occupation: vec![0.0; model.num_choices()],
        policy: None,
        fallback_states: 0,
        num_variables: index.num_vars(),
        num_constraints: index.num_rows + nb + nr,
        iterations: raw.iterations,
        solve_seconds: raw.seconds,
        diagnosis: None,
        lower_bound: f64::NAN,
        method: Method::Lp,
        columns: 0,
        sweeps: 0,
    };
    let has_iterate = matches!(
        raw.status,
        LpStatus::Optimal
            | LpStatus::AlmostOptimal
            | LpStatus::MaxIterations
            | LpStatus::MaxTime
            | LpStatus::InsufficientProgress
            | LpStatus::NumericalError
    );
    if has_iterate {
        for (&c, &x) in index.var_choice.iter().zip(&raw.x) {
            sol.occupation[c as usize] = x;
        }
        sol.costs = (0..nk).map(|k| expected_cost(model, &index, &raw.x, CostId::new(k))).collect();
        sol.objective = sol.costs[problem.objective.as_usize()];
        sol.reach_probabilities =
            problem.reach.iter().map(|r| reach_probability(model, &index, &raw.x, r.target)).collect();
        sol.bound_duals = raw.bound_prices.iter().map(|&z| z.max(0.0)).collect();
        sol.reach_duals = raw.reach_prices.iter().map(|&z| z.max(0.0)).collect();
    }
    if raw.status.is_optimal() {
        let (policy, fallback) = extract_policy(model, &index, problem.keep_choice, &raw.x, settings.zero_occupation)?;
        sol.policy = Some(policy);
        sol.fallback_states = fallback;
        if problem.sense == Sense::Minimize {
            let (lb, sweeps) =
                crate::decomp::lagrangian_bound(problem, &index, &sol.bound_duals, &sol.reach_duals, settings);
            sol.lower_bound = lb;
            sol.sweeps = sweeps;
        }
    }
    sol.diagnosis = match raw.status {
        LpStatus::Optimal => None,
        s if s.is_infeasible() => Some(diagnose_infeasible(problem, &index, settings)?),
        s if s.is_unbounded() => {
            sol.objective = -sign * f64::INFINITY;
            let name = &model.cost_names()[problem.objective.as_usize()];
            Some(Diagnosis {
                message: format!(
                    "{} '{name}' is unbounded: a cycle with positive '{name}' can be repeated without end while \
                     meeting every bound",
                    if sign > 0.0 { "minimising" } else { "maximising" }
                ),
                flow_feasible: true,
                cost_bounds_feasible: None,
                max_reach_probability: vec![None; nr],
                min_costs: Vec::new(),
            })
        }
        s => Some(Diagnosis {
            message: stall_message(s, &raw),
            flow_feasible: true,
            cost_bounds_feasible: None,
            max_reach_probability: vec![None; nr],
            min_costs: Vec::new(),
        }),
    };
    Ok(sol)
}

/// The message for a solve that stopped without an answer (or with a reduced-accuracy one).
fn stall_message(status: LpStatus, raw: &RawSolution) -> String {
    match status {
        LpStatus::AlmostOptimal => {
            format!("solved only to clarabel's reduced accuracy after {} iterations: check the numbers", raw.iterations)
        }
        _ => format!(
            "clarabel stopped without an answer ({status}) after {} iterations; raise max_iter or time_limit, or \
             loosen tol",
            raw.iterations
        ),
    }
}

/// Checks the problem's ids, masks and numbers, and the settings.
fn validate(problem: &LpProblem<'_>, settings: &LpSettings) -> Result<(), Error> {
    validate_problem(problem)?;
    if !(settings.tol > 0.0 && settings.tol < 1.0) {
        return Err(Error::Settings(format!("tol is {}, expected a number in (0, 1)", settings.tol)));
    }
    if settings.max_iter == 0 {
        return Err(Error::Settings("max_iter is 0, expected at least 1".into()));
    }
    if settings.time_limit.is_nan() || settings.time_limit < 0.0 {
        return Err(Error::Settings(format!("time_limit is {}, expected a number >= 0", settings.time_limit)));
    }
    if !(settings.gap_tolerance > 0.0 && settings.gap_tolerance < 1.0) {
        return Err(Error::Settings(format!(
            "gap_tolerance is {}, expected a number in (0, 1)",
            settings.gap_tolerance
        )));
    }
    if settings.max_sweeps == 0 {
        return Err(Error::Settings("max_sweeps is 0, expected at least 1".into()));
    }
    if !(0.0..1.0).contains(&settings.zero_occupation) {
        return Err(Error::Settings(format!(
            "zero_occupation is {}, expected a number in [0, 1)",
            settings.zero_occupation
        )));
    }
    Ok(())
}

/// Checks the problem's ids, masks and numbers (shared by [`solve`] and [`crate::write_mps`]).
pub(crate) fn validate_problem(problem: &LpProblem<'_>) -> Result<(), Error> {
    let model = problem.model;
    let nk = model.cost_names().len();
    let check_cost = |what: String, k: CostId| {
        if k.as_usize() >= nk { Err(Error::UnknownCost { what, cost: k.0, num_costs: nk }) } else { Ok(()) }
    };
    check_cost("objective".into(), problem.objective)?;
    for (i, b) in problem.bounds.iter().enumerate() {
        check_cost(format!("bound {i}"), b.cost)?;
        if !b.max.is_finite() {
            let cost = model.cost_names()[b.cost.as_usize()].clone();
            return Err(Error::BadBound { index: i, cost, value: b.max });
        }
    }
    for (j, r) in problem.reach.iter().enumerate() {
        if r.target.len() != model.num_states() {
            return Err(Error::MaskLength {
                what: format!("reach bound {j} ('{}') target", r.name),
                len: r.target.len(),
                expected: model.num_states(),
            });
        }
        if !(0.0..=1.0).contains(&r.min_probability) {
            return Err(Error::BadProbability { index: j, name: r.name.clone(), value: r.min_probability });
        }
    }
    if let Some(k) = problem.keep_choice
        && k.len() != model.num_choices()
    {
        return Err(Error::MaskLength { what: "keep_choice".into(), len: k.len(), expected: model.num_choices() });
    }
    Ok(())
}

/// `sum rho C_k` over the LP's variables.
fn expected_cost(model: &Lcmdp, index: &LpIndex, x: &[f64], k: CostId) -> f64 {
    index.var_choice.iter().zip(x).map(|(&c, &r)| r * model.cost(ChoiceId(c), k)).sum()
}

/// `sum rho P(target) + beta(target)`.
fn reach_probability(model: &Lcmdp, index: &LpIndex, x: &[f64], target: &[bool]) -> f64 {
    let flow: f64 =
        index.var_choice.iter().zip(x).map(|(&c, &r)| r * lp::target_probability(model, c as usize, target)).sum();
    flow + lp::initial_target_mass(model, target)
}

/// The policy of an optimal occupation measure, and the number of transient states that use the fallback.
fn extract_policy(
    model: &Lcmdp,
    index: &LpIndex,
    keep: Option<&[bool]>,
    x: &[f64],
    zero_occupation: f64,
) -> Result<(Policy, usize), Error> {
    let n = model.num_states();
    let mut occ = vec![0.0f64; n];
    for (s, o) in occ.iter_mut().enumerate() {
        if index.state_row[s] == NONE {
            continue;
        }
        *o = model
            .choice_range(StateId::new(s))
            .filter(|&c| index.choice_var[c] != NONE)
            .map(|c| x[index.choice_var[c] as usize].max(0.0))
            .sum();
    }
    // Occupations are expected visit counts, and the interior point's noise on them grows with the size of
    // the problem: scale by the expected number of decisions (the total occupation), never below one.
    let threshold = zero_occupation * occ.iter().sum::<f64>().max(1.0);
    let fallback = Policy::toward_goal(model, keep);
    let mut lists: Vec<Vec<(ChoiceId, f64)>> = vec![Vec::new(); n];
    for (s, list) in lists.iter_mut().enumerate() {
        if model.is_goal(StateId::new(s)) || index.state_row[s] == NONE || occ[s] <= threshold {
            continue;
        }
        let vars = model.choice_range(StateId::new(s)).filter(|&c| index.choice_var[c] != NONE);
        let rho = |c: usize| x[index.choice_var[c] as usize];
        let entry = crate::problem::ENTRY_THRESHOLD * occ[s];
        list.extend(vars.clone().filter(|&c| rho(c) > entry).map(|c| (ChoiceId::new(c), rho(c))));
        if list.is_empty() {
            // Spread thinly over many choices: keep the largest one.
            let best = vars.max_by(|&a, &b| rho(a).total_cmp(&rho(b))).expect("a state in the LP has a var");
            list.push((ChoiceId::new(best), 1.0));
        }
    }
    // The LP's choices are used on every state the LP's policy reaches from the initial states; the states it
    // never reaches (their occupation is interior-point residue, whatever its size) take the fallback, so
    // that a robot pushed off the planned states still heads for the goal.
    let mut reached = vec![false; n];
    let mut stack: Vec<usize> = model.initial().iter().map(|(s, _)| s.as_usize()).collect();
    for &s in &stack {
        reached[s] = true;
    }
    while let Some(s) = stack.pop() {
        for &(c, _) in &lists[s] {
            let (ts, ps) = model.successors(c);
            for (&t, &p) in ts.iter().zip(ps) {
                if p > 0.0 && !reached[t as usize] {
                    reached[t as usize] = true;
                    stack.push(t as usize);
                }
            }
        }
    }
    let mut fallback_states = 0;
    for (s, list) in lists.iter_mut().enumerate() {
        let sid = StateId::new(s);
        if model.is_goal(sid) || (reached[s] && !list.is_empty()) {
            continue;
        }
        list.clear();
        list.extend(fallback.entries(sid));
        fallback_states += 1;
    }
    Ok((Policy::from_lists(model, &lists)?, fallback_states))
}

/// Tolerance for "the bound is violated" comparisons in the diagnosis.
pub(crate) fn slack(v: f64) -> f64 {
    1e-7 * v.abs().max(1.0)
}

/// A number for messages: up to 6 decimals, trailing zeros trimmed.
pub(crate) fn num(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// The diagnosis when not even the flow constraints can be met.
pub(crate) const FLOW_INFEASIBLE: &str = "no occupation measure satisfies the flow constraints even without bounds: \
                                          from the initial states the kept choices never reach a goal state";

/// The diagnosis line of a cost bound below its cost's minimum.
pub(crate) fn min_cost_line(name: &str, min: f64, max: f64) -> String {
    format!("bound on '{name}' cannot be met: the minimum expected {name} is {} > {}", num(min), num(max))
}

/// The diagnosis line of a reach bound above the largest probability the cost bounds allow.
pub(crate) fn max_reach_line(name: &str, p: f64, min: f64) -> String {
    format!(
        "reach bound '{name}' cannot be met: the largest probability that the cost bounds allow is {} < {}",
        num(p),
        num(min)
    )
}

/// The diagnosis line when every bound can be met alone (`cost_bounds_feasible`: whether the cost bounds
/// can be met together).
pub(crate) fn together_line(problem: &LpProblem<'_>, cost_bounds_feasible: Option<bool>) -> String {
    let names = problem.model.cost_names();
    if cost_bounds_feasible == Some(false) && problem.bounds.len() > 1 {
        let list: Vec<String> = problem.bounds.iter().map(|b| format!("'{}'", names[b.cost.as_usize()])).collect();
        format!("the bounds on {} can each be met alone but not together", list.join(", "))
    } else if cost_bounds_feasible == Some(false) {
        "the cost bounds cannot be met".to_string()
    } else {
        "every bound can be met alone, but not all of them together".to_string()
    }
}

/// Explains an infeasible LP by auxiliary solves: the flow alone, each cost's minimum, each reach probability's
/// maximum under the cost bounds.
fn diagnose_infeasible(problem: &LpProblem<'_>, index: &LpIndex, settings: &LpSettings) -> Result<Diagnosis, Error> {
    let model = problem.model;
    let names = model.cost_names();
    let nr = problem.reach.len();
    let mut lines = Vec::new();
    let mut min_costs = Vec::new();
    let mut flow_feasible = true;
    if problem.bounds.is_empty() {
        flow_feasible = lp::solve_raw(model, index, Objective::Zero, &[], &[], settings)?.status.is_optimal();
    }
    for b in &problem.bounds {
        let raw = lp::solve_raw(model, index, Objective::Cost(b.cost, 1.0), &[], &[], settings)?;
        if raw.status.is_infeasible() {
            flow_feasible = false;
            break;
        }
        let v = expected_cost(model, index, &raw.x, b.cost);
        min_costs.push((b.cost, v));
        if v > b.max + slack(b.max) {
            let name = &names[b.cost.as_usize()];
            lines.push(min_cost_line(name, v, b.max));
        }
    }
    if !flow_feasible {
        return Ok(Diagnosis {
            message: FLOW_INFEASIBLE.into(),
            flow_feasible,
            cost_bounds_feasible: None,
            max_reach_probability: vec![None; nr],
            min_costs,
        });
    }
    let mut max_reach = vec![None; nr];
    let mut cost_bounds_feasible = Some(nr > 0);
    for (j, r) in problem.reach.iter().enumerate() {
        let raw = lp::solve_raw(model, index, Objective::Reach(r.target), &problem.bounds, &[], settings)?;
        if raw.status.is_infeasible() {
            cost_bounds_feasible = Some(false);
            break;
        }
        let p = reach_probability(model, index, &raw.x, r.target).clamp(0.0, 1.0);
        max_reach[j] = Some(p);
        if p < r.min_probability - slack(1.0) {
            lines.push(max_reach_line(&r.name, p, r.min_probability));
        }
    }
    if lines.is_empty() {
        lines.push(together_line(problem, cost_bounds_feasible));
    }
    Ok(Diagnosis {
        message: lines.join("\n"),
        flow_feasible,
        cost_bounds_feasible,
        max_reach_probability: max_reach,
        min_costs,
    })
}

#[cfg(test)]
pub(crate) mod tests;
