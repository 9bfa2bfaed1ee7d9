//! The LP method: the whole occupation-measure LP solved by clarabel's interior-point method ([`raw`]), the
//! policy of its occupation measure, and the diagnosis of its failures by auxiliary LP solves.

mod raw;

use lcmdp::{ChoiceId, CostId, Lcmdp, Policy, StateId};
use prune::{Csr, Reverse};

use crate::index::{LpIndex, NONE, RawReach, initial_target_mass, target_probability};
use crate::pricing::lagrangian_bound;
use crate::solution::{Estimate, Outcome};
use crate::upper::upper_bound;
use crate::{Diagnosis, Error, LpProblem, LpSettings, LpSolution, LpStatus, MethodStats, Sense};
use raw::{Objective, RawSolution, solve_raw};

/// Solves `problem` (whose LP is `index`) with clarabel (see [`crate::solve`]).
pub(crate) fn solve(problem: &LpProblem<'_>, settings: &LpSettings, index: LpIndex) -> Result<LpSolution, Error> {
    let model = problem.model;
    let reach: Vec<RawReach<'_>> =
        problem.reach.iter().map(|r| RawReach { target: r.target, min: r.min_probability }).collect();
    let sign = match problem.sense {
        Sense::Minimize => 1.0,
        Sense::Maximize => -1.0,
    };
    let mut raw =
        solve_raw(model, &index, Objective::Cost(problem.objective, sign), &problem.bounds, &reach, settings)?;
    // Near the boundary of feasibility the interior point can fail on an infeasible problem, numerically (seen: a
    // bound 2e-5 below the smallest expected cost) or by diverging until the iteration limit (seen: a reach bound
    // 1.7e-4 above the largest probability, on an unpruned product). The diagnosis's auxiliary LPs (one constraint
    // at a time) are well posed; when one of them proves a single bound or spec unmeetable, that is the answer.
    let mut proven = None;
    if matches!(raw.status, LpStatus::NumericalError | LpStatus::InsufficientProgress | LpStatus::MaxIterations) {
        let d = diagnose_infeasible(problem, &index, settings)?;
        if !d.violations.is_empty() {
            raw.status = LpStatus::Infeasible;
            proven = Some(d);
        }
    }
    let nk = model.cost_names().len();
    let nr = problem.reach.len();
    let has_iterate = matches!(
        raw.status,
        LpStatus::Optimal
            | LpStatus::AlmostOptimal
            | LpStatus::MaxIterations
            | LpStatus::MaxTime
            | LpStatus::InsufficientProgress
            | LpStatus::NumericalError
    );
    let mut out = Outcome::new(raw.status, MethodStats::Lp { iterations: raw.iterations, bound_sweeps: 0 });
    out.solve_seconds = raw.seconds;
    if has_iterate {
        let mut occupation = vec![0.0; model.num_choices()];
        for (&c, &x) in index.var_choice.iter().zip(&raw.x) {
            occupation[c as usize] = x;
        }
        out.occupation = Some(occupation);
        out.estimate = Some(Estimate {
            costs: (0..nk).map(|k| expected_cost(model, &index, &raw.x, CostId::new(k))).collect(),
            reach_probabilities: problem
                .reach
                .iter()
                .map(|r| reach_probability(model, &index, &raw.x, r.target))
                .collect(),
            bound_duals: raw.bound_prices.iter().map(|&z| z.max(0.0)).collect(),
            reach_duals: raw.reach_prices.iter().map(|&z| z.max(0.0)).collect(),
        });
    }
    if raw.status.is_optimal() {
        out.policy = Some(extract_policy(model, &index, problem.keep_choice, &raw.x, settings.zero_occupation)?);
        if problem.sense == Sense::Minimize
            && let Some(e) = &out.estimate
        {
            let (lb, sweeps) = lagrangian_bound(problem, &index, &e.bound_duals, &e.reach_duals, settings);
            out.lower_bound = lb;
            out.stats = MethodStats::Lp { iterations: raw.iterations, bound_sweeps: sweeps };
        }
        if problem.sense == Sense::Maximize
            && let Some(e) = &out.estimate
        {
            let (ub, sweeps) =
                upper_bound(problem, &index, &e.bound_duals, &e.reach_duals, &raw.flow_duals, settings.max_sweeps);
            out.upper_bound = if ub.is_finite() { ub } else { f64::NAN };
            out.stats = MethodStats::Lp { iterations: raw.iterations, bound_sweeps: sweeps };
        }
    }
    out.diagnosis = match raw.status {
        _ if proven.is_some() => proven,
        LpStatus::Optimal => None,
        s if s.is_infeasible() => Some(diagnose_infeasible(problem, &index, settings)?),
        s if s.is_unbounded() => Some(Diagnosis::unbounded(problem)),
        s => Some(Diagnosis::not_solved(stall_message(s, &raw), nr)),
    };
    Ok(LpSolution::assemble(problem, &index, out))
}

/// The largest probability of reach bound `j` under the cost bounds and the other reach bounds (see
/// [`crate::max_reach_probability`]): one clarabel solve.
pub(crate) fn max_reach(
    problem: &LpProblem<'_>,
    settings: &LpSettings,
    index: LpIndex,
    j: usize,
) -> Result<crate::ReachMax, Error> {
    let model = problem.model;
    let target = problem.reach[j].target;
    let others: Vec<RawReach<'_>> = problem
        .reach
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != j)
        .map(|(_, r)| RawReach { target: r.target, min: r.min_probability })
        .collect();
    let mut raw = solve_raw(model, &index, Objective::Reach(target), &problem.bounds, &others, settings)?;
    // As in `solve`: an interior point that failed near the boundary of feasibility is settled by the diagnosis's
    // one-constraint LPs when one of them proves a cost bound or another reach bound unmeetable (seen: a budget
    // 3.8e-5 below the smallest expected cost).
    if matches!(raw.status, LpStatus::NumericalError | LpStatus::InsufficientProgress | LpStatus::MaxIterations) {
        let d = diagnose_infeasible(problem, &index, settings)?;
        if d.violations.iter().any(|v| v.constraint != crate::Constraint::Reach(j)) {
            raw.status = LpStatus::Infeasible;
        }
    }
    let probability = if raw.status.is_optimal() {
        reach_probability(model, &index, &raw.x, target).clamp(0.0, 1.0)
    } else {
        f64::NAN
    };
    let policy = if raw.status.is_optimal() {
        Some(extract_policy(model, &index, problem.keep_choice, &raw.x, settings.zero_occupation)?)
    } else {
        None
    };
    Ok(crate::ReachMax {
        status: raw.status,
        probability,
        upper_bound: f64::NAN,
        policy,
        stats: MethodStats::Lp { iterations: raw.iterations, bound_sweeps: 0 },
        solve_seconds: raw.seconds,
    })
}

/// The message for a solve that stopped without an answer (or with a reduced-accuracy one).
fn stall_message(status: LpStatus, raw: &RawSolution) -> String {
    let advice = match status {
        LpStatus::AlmostOptimal => {
            return format!(
                "solved only to clarabel's reduced accuracy after {} iterations: check the numbers",
                raw.iterations
            );
        }
        LpStatus::MaxIterations => "; raise solver.max_iter or loosen solver.tolerance",
        _ => "; loosen solver.tolerance",
    };
    format!("clarabel stopped without an answer ({status}) after {} iterations{advice}", raw.iterations)
}

/// `sum rho C_k` over the LP's variables.
fn expected_cost(model: &Lcmdp, index: &LpIndex, x: &[f64], k: CostId) -> f64 {
    index.var_choice.iter().zip(x).map(|(&c, &r)| r * model.cost(ChoiceId::new(c as usize), k)).sum()
}

/// `sum rho P(target) + beta(target)`.
fn reach_probability(model: &Lcmdp, index: &LpIndex, x: &[f64], target: &[bool]) -> f64 {
    let flow: f64 =
        index.var_choice.iter().zip(x).map(|(&c, &r)| r * target_probability(model, c as usize, target)).sum();
    flow + initial_target_mass(model, target)
}

/// The policy of an optimal occupation measure, and which transient states use the fallback.
fn extract_policy(
    model: &Lcmdp,
    index: &LpIndex,
    keep: Option<&[bool]>,
    x: &[f64],
    zero_occupation: f64,
) -> Result<(Policy, Vec<bool>), Error> {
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
    //
    // Every state the policy reaches must keep a way to a goal, or the policy is improper. The interior point's
    // residue can break that in two ways, repaired here in turn until it holds:
    // - a zero-cost cycle carries any circulation at the same objective: where it dwarfs the flow through,
    //   the entry threshold drops the exits, so a stuck state takes every choice of positive occupation (whose
    //   occupation measure is the LP's, circulation included);
    // - at a state of tiny occupation a residue choice can lead into states with no way to a goal (a sink the
    //   exact LP gives no flow): such a choice is dropped where the state has another one.
    // What is still stuck takes the fallback.
    let reverse = Reverse::new(Csr::of(model));
    let mut reached = reached_under(model, &lists);
    let mut widened = vec![false; n];
    for _ in 0..n {
        let good = reaches_goal(model, &reverse, &lists, &reached);
        let mut changed = false;
        for s in 0..n {
            if !reached[s] || lists[s].is_empty() {
                continue;
            }
            let ok = |c: ChoiceId| {
                let (ts, ps) = model.successors(c);
                ts.iter().zip(ps).all(|(&t, &p)| p <= 0.0 || good[t as usize])
            };
            if good[s] {
                if lists[s].iter().any(|&(c, _)| !ok(c)) && lists[s].iter().any(|&(c, _)| ok(c)) {
                    lists[s].retain(|&(c, _)| ok(c));
                    changed = true;
                }
            } else if !widened[s] {
                widened[s] = true;
                let all: Vec<(ChoiceId, f64)> = model
                    .choice_range(StateId::new(s))
                    .filter(|&c| index.choice_var[c] != NONE)
                    .map(|c| (ChoiceId::new(c), x[index.choice_var[c] as usize]))
                    .filter(|&(_, r)| r > 0.0)
                    .collect();
                if all.len() > lists[s].len() {
                    lists[s] = all;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
        reached = reached_under(model, &lists);
    }
    let good = reaches_goal(model, &reverse, &lists, &reached);
    for s in (0..n).filter(|&s| reached[s] && !good[s]) {
        lists[s].clear();
    }
    let mut fallback_mask = vec![false; n];
    for (s, list) in lists.iter_mut().enumerate() {
        let sid = StateId::new(s);
        if model.is_goal(sid) || (reached[s] && !list.is_empty()) {
            continue;
        }
        list.clear();
        list.extend(fallback.entries(sid));
        fallback_mask[s] = true;
    }
    Ok((Policy::from_lists(model, &lists)?, fallback_mask))
}

/// The choices of `lists` (of the states where `from` holds), as a mask over the model's choices.
fn listed(model: &Lcmdp, lists: &[Vec<(ChoiceId, f64)>], from: impl Fn(usize) -> bool) -> Vec<bool> {
    let mut mask = vec![false; model.num_choices()];
    for (_, list) in lists.iter().enumerate().filter(|&(s, _)| from(s)) {
        list.iter().for_each(|&(c, _)| mask[c] = true);
    }
    mask
}

/// The states reached from the initial states through the choices of `lists`.
fn reached_under(model: &Lcmdp, lists: &[Vec<(ChoiceId, f64)>]) -> Vec<bool> {
    let used = listed(model, lists, |_| true);
    prune::forward_reach(Csr::of(model), model.initial().iter().map(|(s, _)| s.as_u32()), |c| used[c])
}

/// Which states reach a goal state through the choices of `lists` of `reached` states (goal states do), on the
/// model's transposed graph `reverse`.
fn reaches_goal(model: &Lcmdp, reverse: &Reverse, lists: &[Vec<(ChoiceId, f64)>], reached: &[bool]) -> Vec<bool> {
    let used = listed(model, lists, |s| reached[s]);
    prune::backward_reach(reverse, |s| model.is_goal(StateId::new(s)), |c| used[c])
}

/// Explains an infeasible LP by auxiliary solves: the flow alone, each cost's minimum, each reach probability's
/// maximum under the cost bounds.
fn diagnose_infeasible(problem: &LpProblem<'_>, index: &LpIndex, settings: &LpSettings) -> Result<Diagnosis, Error> {
    let model = problem.model;
    let nr = problem.reach.len();
    let mut min_costs = Vec::new();
    let mut flow_feasible = true;
    // Only what an auxiliary solve proves goes into the diagnosis: an infeasibility certificate, or an optimum.
    // A solve that stopped (iteration or time limit, numerical trouble) proves nothing and leaves its entry out.
    if problem.bounds.is_empty() {
        flow_feasible = !solve_raw(model, index, Objective::Zero, &[], &[], settings)?.status.is_infeasible();
    }
    for b in &problem.bounds {
        let raw = solve_raw(model, index, Objective::Cost(b.cost, 1.0), &[], &[], settings)?;
        if raw.status.is_infeasible() {
            flow_feasible = false;
            break;
        }
        if !raw.status.is_optimal() {
            // `min_costs` is a prefix of the bounds (see `Diagnosis::infeasible`).
            break;
        }
        min_costs.push((b.cost, expected_cost(model, index, &raw.x, b.cost)));
    }
    if !flow_feasible {
        return Ok(Diagnosis::flow_infeasible(nr, min_costs));
    }
    let mut max_reach = vec![None; nr];
    let mut cost_bounds_feasible = Some(nr > 0);
    for (j, r) in problem.reach.iter().enumerate() {
        let raw = solve_raw(model, index, Objective::Reach(r.target), &problem.bounds, &[], settings)?;
        if raw.status.is_infeasible() {
            cost_bounds_feasible = Some(false);
            break;
        }
        if !raw.status.is_optimal() {
            cost_bounds_feasible = None;
            continue;
        }
        max_reach[j] = Some(reach_probability(model, index, &raw.x, r.target).clamp(0.0, 1.0));
    }
    Ok(Diagnosis::infeasible(problem, min_costs, max_reach, cost_bounds_feasible))
}
