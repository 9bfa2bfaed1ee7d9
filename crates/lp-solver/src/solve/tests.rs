//! Tests of the LP on tiny models with answers derived by hand, and a brute-force property test.

use lcmdp::{ChoiceId, CostId, Lcmdp, LcmdpBuilder, StateId};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

use crate::{
    Constraint, CostBound, DiagnosisKind, Error, LpProblem, LpSettings, LpSolution, LpStatus, Method, MethodStats,
    ReachBound, Sense, solve,
};

fn risk_id() -> CostId {
    CostId::new(0)
}

fn length_id() -> CostId {
    CostId::new(1)
}

pub(crate) use testkit::close;

#[track_caller]
fn assert_close(a: f64, b: f64, tol: f64) {
    assert!(close(a, b, tol), "{a} != {b} (tol {tol})");
}

fn run(p: &LpProblem<'_>) -> LpSolution {
    solve(p, &LpSettings::default()).unwrap()
}

/// pi(c | state of c) under the solution's policy.
fn prob_of(sol: &LpSolution, s: usize, c: usize) -> f64 {
    sol.policy.as_ref().unwrap().entries(StateId::new(s)).find(|&(x, _)| x == ChoiceId::new(c)).map_or(0.0, |(_, p)| p)
}

/// s0 --a--> s1 (risk 0.2, length 1); s1 --b--> s1 w.p. 1/2, goal s2 w.p. 1/2 (risk 0.3, length 2).
pub(crate) fn chain() -> Lcmdp {
    let mut b = LcmdpBuilder::new(3, &["risk", "length"]);
    b.add_choice(StateId::new(0), "a", &[(StateId::new(1), 1.0)], &[0.2, 1.0]);
    b.add_choice(StateId::new(1), "b", &[(StateId::new(1), 0.5), (StateId::new(2), 0.5)], &[0.3, 2.0]);
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
    b.build().unwrap()
}

#[test]
fn chain_costs_are_exact() {
    let m = chain();
    let sol = run(&LpProblem::new(&m, risk_id()));
    assert_eq!(sol.status, LpStatus::Optimal);
    // s0 is visited once; s1 is left with probability 1/2 per step, so it is visited 1 / (1/2) = 2 times
    // (the self-loop's -1/2 merges with the diagonal +1 in the flow row: rho_b - rho_b/2 = rho_a = 1).
    assert_close(sol.occupation[0], 1.0, 1e-7);
    assert_close(sol.occupation[1], 2.0, 1e-7);
    // risk = 1 * 0.2 + 2 * 0.3 = 0.8; length = 1 * 1 + 2 * 2 = 5.
    assert_close(sol.objective, 0.8, 1e-7);
    assert_close(sol.costs[0], 0.8, 1e-7);
    assert_close(sol.costs[1], 5.0, 1e-7);
    assert_eq!((sol.num_variables, sol.num_constraints), (2, 2));
    assert_eq!(sol.fallback_states, 0);
    assert!(sol.diagnosis.is_none());
    assert_eq!(prob_of(&sol, 0, 0), 1.0);
    assert_eq!(prob_of(&sol, 1, 1), 1.0);
}

/// From s0: `safe` (choice 0) reaches the goal s1 at risk 0, length 4; `fast` (choice 1) costs risk 1 and
/// length 1 and reaches the goal w.p. 1/2, else stays in s0.
pub(crate) fn two_way() -> Lcmdp {
    let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
    b.add_choice(StateId::new(0), "safe", &[(StateId::new(1), 1.0)], &[0.0, 4.0]);
    b.add_choice(StateId::new(0), "fast", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[1.0, 1.0]);
    b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
    b.build().unwrap()
}

pub(crate) fn min_risk_with_length(m: &Lcmdp, max: f64) -> LpProblem<'_> {
    let mut p = LpProblem::new(m, risk_id());
    p.bounds.push(CostBound { cost: length_id(), max });
    p
}

#[test]
fn optimum_randomizes_and_dual_is_the_slope() {
    // Flow in s0: rho_s + rho_f - rho_f / 2 = 1, so rho_s = 1 - rho_f / 2. Length = 4 rho_s + rho_f = 4 - rho_f,
    // risk = rho_f. Minimising risk under length <= B gives rho_f = 4 - B for B in [2, 4]: at B = 3, rho_f = 1,
    // rho_s = 1/2, risk 1, pi(safe) = (1/2) / (3/2) = 1/3. Deterministic policies: safe has length 4 > 3
    // (infeasible), fast has risk 2: neither is optimal. risk(B) = 4 - B, so the price of length is 1.
    let m = two_way();
    let sol = run(&min_risk_with_length(&m, 3.0));
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_close(sol.occupation[0], 0.5, 1e-7);
    assert_close(sol.occupation[1], 1.0, 1e-7);
    assert_close(sol.objective, 1.0, 1e-7);
    assert_close(sol.costs[1], 3.0, 1e-7);
    assert_close(prob_of(&sol, 0, 0), 1.0 / 3.0, 1e-7);
    assert_close(prob_of(&sol, 0, 1), 2.0 / 3.0, 1e-7);
    assert_eq!(sol.policy.as_ref().unwrap().num_randomized(), 1);
    assert_close(sol.bound_duals[0], 1.0, 1e-6);
}

#[test]
fn bound_dual_matches_finite_difference() {
    // The price must equal -(risk(B + eps) - risk(B)) / eps (here 1, from risk(B) = 4 - B), for several B.
    let m = two_way();
    for b in [2.5, 3.0, 3.7] {
        let eps = 1e-3;
        let lo = run(&min_risk_with_length(&m, b));
        let hi = run(&min_risk_with_length(&m, b + eps));
        let slope = (lo.objective - hi.objective) / eps;
        assert_close(slope, 1.0, 1e-5);
        assert_close(lo.bound_duals[0], slope, 1e-5);
    }
    // A slack bound (B = 5 > 4, the length of `safe`) has price 0: safe alone gives risk 0.
    let slack = run(&min_risk_with_length(&m, 5.0));
    assert_close(slack.objective, 0.0, 1e-7);
    assert!(slack.bound_duals[0].abs() < 1e-6, "{}", slack.bound_duals[0]);
}

#[test]
fn long_chain_scales() {
    // n states in a row; `step` moves on w.p. 1/2 and stays w.p. 1/2 (length 1), so each state is visited
    // 1 / (1/2) = 2 times and the expected length is 2n. `skip` (length 3) jumps two states ahead w.p. 1:
    // 1.5 per state passed, cheaper than `step`'s 2, so the optimum skips wherever it can: from state 0 with n
    // even, n/2 skips, length 3n/2.
    let n = 20_000;
    let mut b = LcmdpBuilder::new(n + 1, &["risk", "length"]);
    for s in 0..n {
        b.add_choice(StateId::new(s), "step", &[(StateId::new(s), 0.5), (StateId::new(s + 1), 0.5)], &[0.0, 1.0]);
        b.add_choice(StateId::new(s), "skip", &[(StateId::new((s + 2).min(n)), 1.0)], &[1.0, 3.0]);
    }
    b.set_goal(StateId::new(n)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let sol = run(&LpProblem::new(&m, length_id()));
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_eq!((sol.num_variables, sol.num_constraints), (2 * n, n));
    assert_close(sol.objective, 1.5 * n as f64, 1e-6);
    // The odd states are never visited: the LP's policy skips from even state to even state (the interior
    // point's residue on `step` is below ENTRY_THRESHOLD of the state's occupation and is dropped), so the
    // odd states are unreachable under it and take the fallback.
    assert_eq!(sol.fallback_states, n / 2);
    // With the risk (one per skip) bounded by n/4, half the distance is walked: n/4 skips cover n/2 states
    // at 1.5 each, the other n/2 states cost 2 each: length 3n/4 + n = 7n/4; each unit of risk budget saves
    // one skip's advantage, 2 * 2 - 3 = 1 unit of length.
    let mut p = LpProblem::new(&m, length_id());
    p.bounds.push(CostBound { cost: risk_id(), max: n as f64 / 4.0 });
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_close(sol.objective, 1.75 * n as f64, 1e-6);
    assert_close(sol.bound_duals[0], 1.0, 1e-5);
}

#[test]
fn maximize_with_a_bound_has_a_positive_price() {
    // s0: `go` -> goal (length 1, risk 0); `wander` -> s0 or goal w.p. 1/2 each (length 1, risk 1).
    // Flow: rho_g + rho_w / 2 = 1; length = rho_g + rho_w = 1 + rho_w / 2; risk = rho_w <= B.
    // max length = 1 + B / 2 (for B <= 2): at B = 1, length 1.5, and the price is d length / dB = 1/2.
    let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[0.0, 1.0]);
    b.add_choice(StateId::new(0), "wander", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[1.0, 1.0]);
    b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let mut p = LpProblem::new(&m, length_id());
    p.sense = Sense::Maximize;
    p.bounds.push(CostBound { cost: risk_id(), max: 1.0 });
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_close(sol.objective, 1.5, 1e-7);
    assert_close(sol.costs[0], 1.0, 1e-7);
    assert_close(sol.bound_duals[0], 0.5, 1e-6);
    p.bounds[0].max = 1.001;
    let hi = run(&p);
    assert_close((hi.objective - sol.objective) / 0.001, 0.5, 1e-5);
}

/// The same maximisation is certified by an upper bound (the `upper` module: the dual checked for feasibility):
/// by hand 1.5 at the price 1/2, where v(0) = 1 - 1/2 + v(0)/2 (wander) and v(0) >= 1 (go) give v(0) = 1 and the
/// bound 1 + 1/2 * 1 = 1.5.
#[test]
fn a_maximisation_gets_a_certified_upper_bound() {
    let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[0.0, 1.0]);
    b.add_choice(StateId::new(0), "wander", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[1.0, 1.0]);
    b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let mut p = LpProblem::new(&m, length_id());
    p.sense = Sense::Maximize;
    p.bounds.push(CostBound { cost: risk_id(), max: 1.0 });
    let sol = run(&p);
    assert!(sol.upper_bound >= 1.5 - 1e-12 && sol.upper_bound - 1.5 < 1e-6, "{}", sol.upper_bound);
    assert!(sol.lower_bound.is_nan());
}

/// A budget far above what any policy spends is slack: `max = 1e12` on the length of `two_way` (at most 4) gave
/// clarabel a problem it reported unbounded. Solved first without it, the answer meets it: risk 0 (always
/// safe), price 0, for both methods and any huge budget.
#[test]
fn a_budget_far_above_any_cost_is_slack() {
    let m = two_way();
    for max in [1e12, 1e15, 1e300] {
        for method in [Method::Lp, Method::Decomposition] {
            let settings = LpSettings { method, ..LpSettings::default() };
            let sol = solve(&min_risk_with_length(&m, max), &settings).unwrap();
            assert_eq!(sol.status, LpStatus::Optimal, "{max} {method:?}");
            assert_close(sol.objective, 0.0, 1e-7);
            assert_eq!(sol.bound_duals, vec![0.0]);
            assert_eq!(sol.num_constraints, 2);
        }
    }
    // A huge budget that binds is kept: from s0, `loop` returns to s0 at risk 1 and length 1, `stop` ends.
    // Maximising length under risk <= 1e7 is the whole problem (without the bound it is unbounded): the answer
    // is 1e7 (loop 1e7 times on average), never the smaller problem's.
    let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
    b.add_choice(StateId::new(0), "loop", &[(StateId::new(0), 1.0)], &[1.0, 1.0]);
    b.add_choice(StateId::new(0), "stop", &[(StateId::new(1), 1.0)], &[0.0, 0.0]);
    b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let mut p = LpProblem::new(&m, length_id());
    p.sense = Sense::Maximize;
    p.bounds.push(CostBound { cost: risk_id(), max: 1e7 });
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_close(sol.objective / 1e7, 1.0, 1e-6);
    assert_close(sol.bound_duals[0], 1.0, 1e-6);
}

#[test]
fn infeasible_bound_names_the_bound_and_its_minimum() {
    // The shortest expected length is `fast` forever: 1 / (1/2) = 2 steps, so length <= 1.5 cannot hold.
    let m = two_way();
    let sol = run(&min_risk_with_length(&m, 1.5));
    assert_eq!(sol.status, LpStatus::Infeasible);
    assert!(sol.objective.is_nan() && sol.policy.is_none());
    let d = sol.diagnosis.unwrap();
    assert_eq!(d.message, "bound on 'length' cannot be met: the minimum expected length is 2 > 1.5");
    assert!(d.flow_feasible);
    assert_eq!(d.cost_bounds_feasible, Some(false));
    assert_eq!(d.min_costs.len(), 1);
    assert_eq!(d.min_costs[0].0, length_id());
    assert_close(d.min_costs[0].1, 2.0, 1e-6);
}

#[test]
fn two_bounds_feasible_alone_but_not_together() {
    // Risk <= 0.5 needs rho_f <= 0.5, i.e. length = 4 - rho_f >= 3.5; length <= 3 needs rho_f >= 1. Each is
    // feasible alone (min risk 0, min length 2).
    let m = two_way();
    let mut p = LpProblem::new(&m, risk_id());
    p.bounds.push(CostBound { cost: length_id(), max: 3.0 });
    p.bounds.push(CostBound { cost: risk_id(), max: 0.5 });
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Infeasible);
    let d = sol.diagnosis.unwrap();
    assert_eq!(d.message, "the bounds on 'length', 'risk' can each be met alone but not together");
    assert_close(d.min_costs[0].1, 2.0, 1e-6);
    assert_close(d.min_costs[1].1, 0.0, 1e-6);
}

/// From s0: `a` (choice 0) ends in target g1 (state 1) w.p. 0.6, in g2 (state 2) w.p. 0.4, length 1; `b`
/// (choice 1) ends in g1 w.p. 0.9, in g2 w.p. 0.1, length 3.
pub(crate) fn two_goals() -> (Lcmdp, Vec<bool>) {
    let mut b = LcmdpBuilder::new(3, &["risk", "length"]);
    b.add_choice(StateId::new(0), "a", &[(StateId::new(1), 0.6), (StateId::new(2), 0.4)], &[0.0, 1.0]);
    b.add_choice(StateId::new(0), "b", &[(StateId::new(1), 0.9), (StateId::new(2), 0.1)], &[0.0, 3.0]);
    b.set_goal(StateId::new(1)).set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
    // The flag on transient state 0 must be ignored: only absorbing states count.
    (b.build().unwrap(), vec![true, true, false])
}

pub(crate) fn reach_problem<'a>(m: &'a Lcmdp, target: &'a [bool], length: f64, p_l: f64) -> LpProblem<'a> {
    let mut p = LpProblem::new(m, length_id());
    p.bounds.push(CostBound { cost: length_id(), max: length });
    p.reach.push(ReachBound { name: "acc".into(), target, min_probability: p_l });
    p
}

#[test]
fn reach_bound_is_met_at_least_cost_with_its_price() {
    // With q = pi(b): reach = 0.6 + 0.3 q, length = 1 + 2 q. Reach >= 0.7 needs q >= 1/3: length 5/3.
    // d length / d P_l = 2 / 0.3 = 20/3 (the reach price); the length bound (10) is slack: price 0.
    let (m, target) = two_goals();
    let sol = run(&reach_problem(&m, &target, 10.0, 0.7));
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_close(sol.objective, 5.0 / 3.0, 1e-7);
    assert_close(sol.reach_probabilities[0], 0.7, 1e-7);
    assert_close(prob_of(&sol, 0, 1), 1.0 / 3.0, 1e-6);
    assert_close(sol.reach_duals[0], 20.0 / 3.0, 1e-5);
    assert!(sol.bound_duals[0].abs() < 1e-6);
    let hi = run(&reach_problem(&m, &target, 10.0, 0.701));
    assert_close((hi.objective - sol.objective) / 0.001, 20.0 / 3.0, 1e-5);
}

#[test]
fn infeasible_reach_bound_reports_the_largest_probability() {
    // Length <= 2 allows q <= 1/2, so the largest reach probability is 0.6 + 0.3 / 2 = 0.75 < 0.8.
    let (m, target) = two_goals();
    let sol = run(&reach_problem(&m, &target, 2.0, 0.8));
    assert_eq!(sol.status, LpStatus::Infeasible);
    let d = sol.diagnosis.unwrap();
    assert_eq!(
        d.message,
        "reach bound 'acc' cannot be met: the largest probability that the cost bounds allow is 0.75 < 0.8"
    );
    assert_eq!(d.cost_bounds_feasible, Some(true));
    assert_close(d.max_reach_probability[0].unwrap(), 0.75, 1e-6);
    // The length bound alone is fine: min length 1 (always `a`).
    assert_close(d.min_costs[0].1, 1.0, 1e-6);
}

#[test]
fn infeasible_cost_bounds_under_a_reach_bound() {
    // Length <= 0.5 is below the minimum length 1, so the max-reach LP is infeasible too.
    let (m, target) = two_goals();
    let sol = run(&reach_problem(&m, &target, 0.5, 0.7));
    assert_eq!(sol.status, LpStatus::Infeasible);
    let d = sol.diagnosis.unwrap();
    assert_eq!(d.message, "bound on 'length' cannot be met: the minimum expected length is 1 > 0.5");
    assert_eq!(d.cost_bounds_feasible, Some(false));
    assert_eq!(d.max_reach_probability, vec![None]);
}

#[test]
fn infeasibility_is_typed_with_the_violated_constraints_for_both_methods() {
    let m = two_way();
    let (g, target) = two_goals();
    for method in [Method::Lp, Method::Decomposition] {
        let settings = LpSettings { method, ..LpSettings::default() };
        // The crate example: the minimum expected length 2 exceeds the budget 1.5.
        let sol = solve(&min_risk_with_length(&m, 1.5), &settings).unwrap();
        assert_eq!((sol.status, sol.method()), (LpStatus::Infeasible, method));
        let d = sol.diagnosis.unwrap();
        assert_eq!(d.kind, DiagnosisKind::Infeasible);
        assert_eq!(d.violations.len(), 1, "{method}: {:?}", d.violations);
        let v = d.violations[0];
        assert_eq!(v.constraint, Constraint::Bound(0));
        assert!((v.required - 1.5).abs() < 1e-6 && (v.best - 2.0).abs() < 1e-6, "{method}: {v:?}");
        // Length <= 2 allows reach 0.75 at most, below the required 0.8; the length bound alone is fine.
        let sol = solve(&reach_problem(&g, &target, 2.0, 0.8), &settings).unwrap();
        assert_eq!(sol.status, LpStatus::Infeasible);
        let d = sol.diagnosis.unwrap();
        assert_eq!(d.kind, DiagnosisKind::Infeasible);
        assert_eq!(d.violations.len(), 1, "{method}: {:?}", d.violations);
        let v = d.violations[0];
        assert_eq!(v.constraint, Constraint::Reach(0));
        assert!((v.required - 0.8).abs() < 1e-9 && (v.best - 0.75).abs() < 1e-6, "{method}: {v:?}");
        // Only the combination is infeasible: no single constraint to blame.
        let mut both = LpProblem::new(&m, risk_id());
        both.bounds.push(CostBound { cost: length_id(), max: 3.0 });
        both.bounds.push(CostBound { cost: risk_id(), max: 0.5 });
        let d = solve(&both, &settings).unwrap().diagnosis.unwrap();
        assert_eq!((d.kind, d.violations.len()), (DiagnosisKind::Infeasible, 0));
    }
}

#[test]
fn maximize_with_a_free_cycle_is_unbounded() {
    // s0 --loop--> s1 --back--> s0 with length 1 each; s0 --go--> goal. rho(loop) = rho(back) = t satisfies
    // every flow row for any t >= 0, so the length t + t + 1 has no maximum.
    let mut b = LcmdpBuilder::new(3, &["risk", "length"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(2), 1.0)], &[0.0, 1.0]);
    b.add_choice(StateId::new(0), "loop", &[(StateId::new(1), 1.0)], &[0.0, 1.0]);
    b.add_choice(StateId::new(1), "back", &[(StateId::new(0), 1.0)], &[0.0, 1.0]);
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let mut p = LpProblem::new(&m, length_id());
    p.sense = Sense::Maximize;
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Unbounded);
    assert_eq!(sol.objective, f64::INFINITY);
    assert!(sol.policy.is_none());
    let d = sol.diagnosis.unwrap();
    assert!(d.message.starts_with("maximising 'length' is unbounded"), "{}", d.message);
    assert_eq!((d.kind, d.violations.len()), (DiagnosisKind::Unbounded, 0));
    // Minimising the same cost is fine: `go` at once, length 1.
    p.sense = Sense::Minimize;
    assert_close(run(&p).objective, 1.0, 1e-7);
}

#[test]
fn initial_goal_state_gives_an_lp_without_variables() {
    // One state, a goal, initial: nothing to decide; every expected cost is 0 and the target has mass 1.
    let mut b = LcmdpBuilder::new(1, &["risk", "length"]);
    b.set_goal(StateId::new(0)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let target = [true];
    let mut p = reach_problem(&m, &target, 0.0, 1.0);
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_eq!((sol.num_variables, sol.num_constraints, sol.stats.iterations()), (0, 2, 0));
    assert_eq!((sol.objective, sol.costs.clone(), sol.reach_probabilities.clone()), (0.0, vec![0.0, 0.0], vec![1.0]));
    assert_eq!(sol.policy.unwrap().num_states(), 1);
    // A negative budget cannot be met even by doing nothing.
    p.bounds[0].max = -1.0;
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Infeasible);
    assert_eq!(
        sol.diagnosis.unwrap().message,
        "bound on 'length' cannot be met: the minimum expected length is 0 > -1"
    );
}

#[test]
fn unvisited_state_gets_the_fallback() {
    // Initial state 0 is a goal; transient state 1 (never visited) has `stay` (choice 0, a loop w.p. 0.9) and
    // `leave` (choice 1, to the goal w.p. 0.5). The fallback picks the choice most likely to get one hop
    // closer: `leave` (0.5 > 0.1).
    let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
    b.add_choice(StateId::new(1), "stay", &[(StateId::new(1), 0.9), (StateId::new(0), 0.1)], &[0.0, 1.0]);
    b.add_choice(StateId::new(1), "leave", &[(StateId::new(1), 0.5), (StateId::new(0), 0.5)], &[0.0, 1.0]);
    b.set_goal(StateId::new(0)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let sol = run(&LpProblem::new(&m, length_id()));
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_eq!(sol.num_variables, 2);
    assert_close(sol.objective, 0.0, 1e-7);
    assert_eq!(sol.fallback_states, 1);
    assert_eq!(prob_of(&sol, 1, 1), 1.0);
}

#[test]
fn keep_choice_restricts_the_lp() {
    let m = two_way();
    // Only `fast`: rho_f = 2 (two expected steps), risk 2, length 2 <= 3.
    let fast_only = [false, true];
    let mut p = min_risk_with_length(&m, 3.0);
    p.keep_choice = Some(&fast_only);
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_eq!(sol.num_variables, 1);
    assert_close(sol.objective, 2.0, 1e-7);
    assert_close(sol.costs[1], 2.0, 1e-7);
    assert_eq!(sol.occupation[0], 0.0);
    // Only `safe`: length 4 > 3.
    let safe_only = [true, false];
    p.keep_choice = Some(&safe_only);
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Infeasible);
    assert_eq!(sol.diagnosis.unwrap().message, "bound on 'length' cannot be met: the minimum expected length is 4 > 3");
}

#[test]
fn transitions_into_states_outside_the_lp_are_ignored() {
    // s0: `a` (choice 0) -> s1 or goal w.p. 1/2 each, length 1; `c` (choice 1) -> goal, length 5.
    // s1: `b` (choice 2) -> goal, length 1, but it is not kept, so s1 is not in the LP and `a`'s move into s1
    // is ignored: the LP sees rho_a + rho_c = 1 and length rho_a + 5 rho_c, minimum 1 with `a`
    // (the true expected length of `a` then `b` would be 1.5).
    let mut b = LcmdpBuilder::new(3, &["risk", "length"]);
    b.add_choice(StateId::new(0), "a", &[(StateId::new(1), 0.5), (StateId::new(2), 0.5)], &[0.0, 1.0]);
    b.add_choice(StateId::new(0), "c", &[(StateId::new(2), 1.0)], &[0.0, 5.0]);
    b.add_choice(StateId::new(1), "b", &[(StateId::new(2), 1.0)], &[0.0, 1.0]);
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let keep = [true, true, false];
    let mut p = LpProblem::new(&m, length_id());
    p.keep_choice = Some(&keep);
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_eq!((sol.num_variables, sol.num_constraints), (2, 1));
    assert_close(sol.objective, 1.0, 1e-7);
    // s1 is not in the LP: its action is the fallback (its only choice).
    assert_eq!(sol.fallback_states, 1);
    assert_eq!(prob_of(&sol, 1, 2), 1.0);
}

#[test]
fn kept_choices_that_never_leave_make_the_flow_infeasible() {
    // s0 keeps only `loop` (back to s0 w.p. 1): its flow row reads 0 = 1.
    let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[0.0, 1.0]);
    b.add_choice(StateId::new(0), "loop", &[(StateId::new(0), 1.0)], &[0.0, 1.0]);
    b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let keep = [false, true];
    let mut p = LpProblem::new(&m, length_id());
    p.keep_choice = Some(&keep);
    let sol = run(&p);
    assert_eq!(sol.status, LpStatus::Infeasible);
    let d = sol.diagnosis.unwrap();
    assert!(!d.flow_feasible);
    assert!(d.message.starts_with("no occupation measure satisfies the flow constraints"), "{}", d.message);
    assert_eq!(d.kind, DiagnosisKind::Infeasible);
    assert_eq!(d.violations.iter().map(|v| v.constraint).collect::<Vec<_>>(), vec![Constraint::Flow]);
}

#[test]
fn malformed_problems_are_errors() {
    let (m, target) = two_goals();
    let s = LpSettings::default();
    let msg = |p: &LpProblem<'_>| solve(p, &s).unwrap_err().to_string();

    let p = LpProblem::new(&m, CostId::new(2));
    assert_eq!(msg(&p), "objective: cost id 2 is not a cost of the model (it has 2 costs)");

    let mut p = LpProblem::new(&m, risk_id());
    p.bounds.push(CostBound { cost: CostId::new(7), max: 1.0 });
    assert_eq!(msg(&p), "bound 0: cost id 7 is not a cost of the model (it has 2 costs)");
    p.bounds[0] = CostBound { cost: length_id(), max: f64::NAN };
    assert_eq!(msg(&p), "bound 0 on cost 'length': maximum is NaN, expected a finite number");

    let p = reach_problem(&m, &target, 3.0, 1.5);
    assert_eq!(msg(&p), "reach bound 0 ('acc'): min_probability is 1.5, expected a number in [0, 1]");
    let short = [true];
    let p = reach_problem(&m, &short, 3.0, 0.5);
    assert_eq!(msg(&p), "reach bound 0 ('acc') target: mask has 1 entries, expected 3");

    let keep = [true];
    let mut p = LpProblem::new(&m, risk_id());
    p.keep_choice = Some(&keep);
    assert_eq!(msg(&p), "keep_choice: mask has 1 entries, expected 2");

    let p = LpProblem::new(&m, risk_id());
    let bad = [
        LpSettings { tol: 0.0, ..LpSettings::default() },
        LpSettings { max_iter: 0, ..LpSettings::default() },
        LpSettings { time_limit: f64::NAN, ..LpSettings::default() },
        LpSettings { zero_occupation: -1.0, ..LpSettings::default() },
    ];
    for st in bad {
        assert!(matches!(solve(&p, &st), Err(Error::Settings { .. })), "{st:?}");
    }
    let st = LpSettings { tol: 0.0, ..LpSettings::default() };
    assert_eq!(solve(&p, &st).unwrap_err().to_string(), "settings: tol is 0, expected a number in (0, 1)");
    let st = LpSettings { max_sweeps: 0, method: Method::Decomposition, ..LpSettings::default() };
    let e = solve(&p, &st).unwrap_err();
    assert!(matches!(e, Error::Settings { field: "max_sweeps", .. }), "{e}");
    assert_eq!(e.to_string(), "settings: max_sweeps is 0, expected at least 1");
}

#[test]
fn every_clarabel_status_is_mapped() {
    use clarabel::solver::SolverStatus as S;
    let table = [
        (S::Solved, LpStatus::Optimal),
        (S::AlmostSolved, LpStatus::AlmostOptimal),
        (S::PrimalInfeasible, LpStatus::Infeasible),
        (S::AlmostPrimalInfeasible, LpStatus::AlmostInfeasible),
        (S::DualInfeasible, LpStatus::Unbounded),
        (S::AlmostDualInfeasible, LpStatus::AlmostUnbounded),
        (S::MaxIterations, LpStatus::MaxIterations),
        (S::MaxTime, LpStatus::MaxTime),
        (S::NumericalError, LpStatus::NumericalError),
        (S::InsufficientProgress, LpStatus::InsufficientProgress),
        (S::Unsolved, LpStatus::Interrupted),
        (S::CallbackTerminated, LpStatus::Interrupted),
    ];
    for (c, l) in table {
        assert_eq!(LpStatus::from_clarabel(c), l);
    }
    assert!(LpStatus::AlmostOptimal.is_optimal() && LpStatus::AlmostInfeasible.is_infeasible());
    assert!(LpStatus::AlmostUnbounded.is_unbounded() && !LpStatus::MaxTime.is_optimal());
}

#[test]
fn iteration_and_time_limits_are_statuses() {
    let m = two_way();
    let p = min_risk_with_length(&m, 3.0);
    let sol = solve(&p, &LpSettings { max_iter: 1, ..LpSettings::default() }).unwrap();
    assert_eq!(sol.status, LpStatus::MaxIterations);
    assert!(sol.policy.is_none());
    let d = sol.diagnosis.unwrap();
    assert!(d.message.contains("raise solver.max_iter"), "{}", d.message);
    assert_eq!((d.kind, d.violations.len()), (DiagnosisKind::NotSolved, 0));
    assert_eq!(sol.stats, MethodStats::Lp { iterations: 1, bound_sweeps: 0 });
    // The last iterate's numbers are still reported (not certified).
    assert!(sol.objective.is_finite());
    let sol = solve(&p, &LpSettings { time_limit: 0.0, ..LpSettings::default() }).unwrap();
    assert_eq!(sol.status, LpStatus::MaxTime);
}

// ---- Brute force: every deterministic policy of tiny random models --------------------------------------

/// Solves `a x = b` (n x n, row-major) by Gaussian elimination with partial pivoting; `None` if singular.
fn gauss(mut a: Vec<f64>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for col in 0..n {
        let piv = (col..n).max_by(|&i, &j| a[i * n + col].abs().total_cmp(&a[j * n + col].abs()))?;
        if a[piv * n + col].abs() < 1e-12 {
            return None;
        }
        for k in 0..n {
            a.swap(col * n + k, piv * n + k);
        }
        b.swap(col, piv);
        for r in col + 1..n {
            let f = a[r * n + col] / a[col * n + col];
            for k in col..n {
                a[r * n + k] -= f * a[col * n + k];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r * n + k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r * n + r];
    }
    Some(x)
}

/// Exact evaluation of a stationary policy given as `(choice, probability)` lists per state: the expected
/// costs and the probability of ending in `target`, or `None` if some state reachable from the initial states
/// does not reach a goal (an improper policy). Solves `(I - P) v = c` on the reachable transient states.
pub(crate) fn evaluate(m: &Lcmdp, pi: &[Vec<(usize, f64)>], target: &[bool]) -> Option<(Vec<f64>, f64)> {
    let n = m.num_states();
    // Reachable transient states under pi.
    let mut reach = vec![false; n];
    let mut stack: Vec<usize> = m.initial().iter().map(|(s, _)| s.as_usize()).collect();
    while let Some(s) = stack.pop() {
        if std::mem::replace(&mut reach[s], true) || m.is_goal(StateId::new(s)) {
            continue;
        }
        for &(c, _) in &pi[s] {
            let (ts, ps) = m.successors(ChoiceId::new(c));
            stack.extend(ts.iter().zip(ps).filter(|&(_, &p)| p > 0.0).map(|(&t, _)| t as usize));
        }
    }
    let states: Vec<usize> = (0..n).filter(|&s| reach[s] && !m.is_goal(StateId::new(s))).collect();
    let pos = |s: usize| states.iter().position(|&x| x == s);
    let k = states.len();
    let nc = m.cost_names().len();
    let mut a = vec![0.0; k * k];
    let mut rhs = vec![vec![0.0; k]; nc + 1];
    for (i, &s) in states.iter().enumerate() {
        a[i * k + i] += 1.0;
        for &(c, w) in &pi[s] {
            let (ts, ps) = m.successors(ChoiceId::new(c));
            for (&t, &p) in ts.iter().zip(ps) {
                if let Some(j) = pos(t as usize) {
                    a[i * k + j] -= w * p;
                } else if target[t as usize] {
                    rhs[nc][i] += w * p;
                }
            }
            for (j, r) in rhs.iter_mut().take(nc).enumerate() {
                r[i] += w * m.cost(ChoiceId::new(c), CostId::new(j));
            }
        }
    }
    let mut out = Vec::new();
    for r in rhs {
        let v = gauss(a.clone(), r)?;
        if v.iter().any(|x| !x.is_finite() || x.abs() > 1e9) {
            return None;
        }
        // The random models start in transient states only, so no initial mass sits on a goal.
        let total: f64 = m.initial().iter().map(|&(s, p)| p * pos(s.as_usize()).map_or(0.0, |i| v[i])).sum();
        out.push(total);
    }
    let reach_p = out.pop().unwrap();
    Some((out, reach_p))
}

/// A tiny random model from the shared generator: `nt` = 1..=4 transient states (0..nt), goals `nt` (the target)
/// and `nt + 1`; 1..=3 choices per state with 1..=3 random successors (weights in [0, 1]); the first choice of
/// every state also moves to a goal with probability >= 0.1, so every state can reach a goal; objective cost
/// `c0` in [0.1, 2] (positive), `c1` in [0, 2]; one or two initial states, all transient.
pub(crate) fn random_model(seed: u64) -> Lcmdp {
    let options = testkit::ModelOptions {
        states: 3..=6,
        goals: testkit::Goals::Last(2..=2),
        choices: 1..=3,
        successors: 1..=3,
        weights: 0.0..=1.0,
        goal_share: 0.1..=0.9,
        costs: vec![testkit::CostSpec::new("c0", 0.1..=2.0), testkit::CostSpec::new("c1", 0.0..=2.0)],
        labels: testkit::LabelMode::None,
        initial: testkit::Initial { states: 1..=2, on_goals: false, uniform: false },
        ..testkit::ModelOptions::default()
    };
    testkit::random_model(seed, &options)
}

/// Every deterministic policy over the kept choices, with its exact evaluation (improper ones skipped).
pub(crate) fn all_deterministic(m: &Lcmdp, keep: &[bool], target: &[bool]) -> Vec<(Vec<usize>, Vec<f64>, f64)> {
    let n = m.num_states();
    let options: Vec<Vec<usize>> =
        (0..n).map(|s| m.choice_range(StateId::new(s)).filter(|&c| keep[c]).collect()).collect();
    let mut out = Vec::new();
    let mut idx = vec![0usize; n];
    loop {
        let pick: Vec<usize> = (0..n).map(|s| options[s].get(idx[s]).copied().unwrap_or(usize::MAX)).collect();
        let pi: Vec<Vec<(usize, f64)>> =
            pick.iter().map(|&c| if c == usize::MAX { vec![] } else { vec![(c, 1.0)] }).collect();
        if let Some((costs, r)) = evaluate(m, &pi, target) {
            out.push((pick, costs, r));
        }
        // Next combination (odometer).
        let mut s = 0;
        loop {
            if s == n {
                return out;
            }
            idx[s] += 1;
            if idx[s] < options[s].len().max(1) {
                break;
            }
            idx[s] = 0;
            s += 1;
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 18), ..ProptestConfig::default() })]

    #[test]
    fn lp_matches_brute_force_over_deterministic_policies(
        seed in any::<u64>(),
        keep_bits in proptest::collection::vec(proptest::bool::weighted(0.85), 12),
        reference in 0usize..64,
    ) {
        lp_against_brute_force(seed, &keep_bits, reference)?;
    }
}

/// The checks of [`lp_matches_brute_force_over_deterministic_policies`] on one case.
fn lp_against_brute_force(seed: u64, keep_bits: &[bool], reference: usize) -> Result<(), TestCaseError> {
    {
        let m = random_model(seed);
        let nt = m.num_states() - 2;
        // Keep a random subset of choices, at least one per state (so no state leaves the LP).
        let mut keep: Vec<bool> = (0..m.num_choices()).map(|i| keep_bits[i]).collect();
        for s in 0..nt {
            let r = m.choice_range(StateId::new(s));
            if !r.clone().any(|i| keep[i]) {
                keep[r.start] = true;
            }
        }
        let target: Vec<bool> = (0..nt + 2).map(|s| s == nt).collect();
        let det = all_deterministic(&m, &keep, &target);
        let settings = LpSettings::default();

        // 1. Without bounds the LP optimum is the best proper deterministic policy (SSP with positive costs).
        let mut p = LpProblem::new(&m, CostId::new(0));
        p.keep_choice = Some(&keep);
        let sol = solve(&p, &settings).unwrap();
        if det.is_empty() {
            prop_assert!(sol.status.is_infeasible(), "no proper policy but status {:?}", sol.status);
            return Ok(());
        }
        let best = det.iter().map(|d| d.1[0]).fold(f64::INFINITY, f64::min);
        prop_assert!(sol.is_optimal(), "status {:?}", sol.status);
        prop_assert!(close(sol.objective, best, 1e-6), "lp {} vs best deterministic {}", sol.objective, best);
        // Chains that take thousands of steps are ill-conditioned for the interior point: on seed
        // 3899037068159970657 (one proper policy, 12,867 expected length) clarabel reported "optimal" at a
        // value 1% below its policy's exact one. The planner's certificate catches that; this test's 1e-5
        // comparisons are for well-conditioned models.
        let visits: f64 = sol.occupation.iter().sum();
        prop_assume!(visits <= 1e3, "{} expected visits", visits);

        // 2. With bounds that a reference policy meets (with slack 0.01), the LP is feasible and no worse than
        //    any feasible deterministic policy.
        let (_, rc, rr) = &det[reference % det.len()];
        let budget = rc[1] + 0.01;
        let p_l = (rr - 0.01).max(0.0);
        p.bounds.push(CostBound { cost: CostId::new(1), max: budget });
        p.reach.push(ReachBound { name: "t".into(), target: &target, min_probability: p_l });
        let sol = solve(&p, &settings).unwrap();
        prop_assert!(sol.is_optimal(), "status {:?} {:?}", sol.status, sol.diagnosis);
        let visits: f64 = sol.occupation.iter().sum();
        prop_assume!(visits <= 1e3, "{} expected visits", visits);
        for (pick, dc, dr) in &det {
            if dc[1] <= budget && *dr >= p_l {
                prop_assert!(
                    sol.objective <= dc[0] + 1e-6 * dc[0].max(1.0),
                    "lp {} > deterministic {:?} with cost {}",
                    sol.objective,
                    pick,
                    dc[0]
                );
            }
        }
        prop_assert!(sol.costs[1] <= budget + 1e-6 && sol.reach_probabilities[0] >= p_l - 1e-6);

        // 3. The extracted policy, evaluated exactly, has the LP's costs and reach probability.
        let policy = sol.policy.as_ref().unwrap();
        let pi: Vec<Vec<(usize, f64)>> = (0..m.num_states())
            .map(|s| policy.entries(StateId::new(s)).map(|(c, q)| (c.as_usize(), q)).collect())
            .collect();
        let (ec, er) = evaluate(&m, &pi, &target).expect("the LP's policy is proper");
        for (k, (&e, &l)) in ec.iter().zip(&sol.costs).enumerate() {
            prop_assert!(close(e, l, 1e-5), "cost {k}: policy {e} vs lp {l}");
        }
        prop_assert!(
            close(er, sol.reach_probabilities[0], 1e-5),
            "reach: policy {er} vs lp {}",
            sol.reach_probabilities[0]
        );

        // 4. The duals are subgradients of the optimal value V: V is convex in the budget B and in P_l, so
        //    (V(B) - V(B + e)) / e <= price <= (V(B - e) - V(B)) / e, and likewise for P_l. B - e and P_l - e
        //    stay feasible (the reference policy has slack 0.01); P_l + e may not, then that side is skipped.
        //    e = 0.01, not smaller: clarabel's values carry errors up to ~1e-6 relative near degenerate points
        //    (a value 1.2e-4 below the certified optimum at P_l - 0.001 in the regression case below), which a
        //    secant over a short step turns into a wrong slope; the secants bracket the subgradient for any e.
        let e = 1e-2;
        let value = |db: f64, dp: f64| {
            let mut q = p.clone();
            q.bounds[0].max += db;
            q.reach[0].min_probability = (q.reach[0].min_probability + dp).clamp(0.0, 1.0);
            let s = solve(&q, &settings).unwrap();
            s.is_optimal().then_some(s.objective)
        };
        let v = sol.objective;
        // The bound's price is good to about 1e-4 of the value per unit of budget: a model whose one proper
        // policy has value 65,379 at length 12,867 (seed 3899037068159970657) gets a price of 2e-4 on a slack
        // bound.
        // Each value is clarabel's, good to about 1e-9 relative: a secant over e carries 2e-9 |V| / e of noise.
        let noise = 4e-9 * v.abs().max(1.0) / e;
        let tol = 1e-4 * (sol.bound_duals[0].max(1.0) + v.abs() / budget.abs().max(1.0)) + noise;
        let (lo, hi) = ((v - value(e, 0.0).unwrap()) / e, (value(-e, 0.0).unwrap() - v) / e);
        prop_assert!(
            lo - tol <= sol.bound_duals[0] && sol.bound_duals[0] <= hi + tol,
            "bound price {} outside [{lo}, {hi}]",
            sol.bound_duals[0]
        );
        if p_l >= e {
            // (2e-4 on the same model's slack reach bound.)
            let tol = 1e-4 * sol.reach_duals[0].max(1.0) + 1e-8 * v.abs() + noise;
            let lo = (v - value(0.0, -e).unwrap()) / e;
            prop_assert!(lo - tol <= sol.reach_duals[0], "reach price {} below {lo}", sol.reach_duals[0]);
            if let Some(up) = value(0.0, e) {
                let hi = (up - v) / e;
                prop_assert!(sol.reach_duals[0] <= hi + tol, "reach price {} above {hi}", sol.reach_duals[0]);
            }
        }
    }
    Ok(())
}

/// A case proptest found with a step of 0.001 (a reach price 4e-4 below the left secant, which was off: the LP's
/// value at P_l - 0.001 was 1.2e-4 below the decomposition's certified optimum, 160.768079).
#[test]
fn lp_brute_force_regression_reach_price() {
    let keep = [true, true, false, true, true, false, false, false, false, false, false, false];
    lp_against_brute_force(10270501095971815091, &keep, 21).unwrap();
}

/// A long horizon: a fair random walk on states 0..N, reflecting at 0 (it stays there w.p. 1/2), goal at N,
/// length 1 a step: from state i the expected length is `E_i = N(N+1) - i(i+1)` (it solves `E_i = 1 + (E_{i-1} +
/// E_{i+1}) / 2`, `E_0 = 1 + (E_0 + E_1) / 2`, `E_N = 0`), 10,100 steps from 0 at N = 100. At state 0, where the
/// walk starts, `fly` reaches the goal in one step at risk 1. With risk <= 1/2 the two deterministic policies
/// (fly at once: length 1, risk 1; never: length N(N+1), risk 0) mix half and half: length (1 + N(N+1)) / 2,
/// and the bound's price is the slope N(N+1) - 1. Gauss-Seidel needs tens of thousands of sweeps for this
/// (about the horizon); both methods must answer it exactly and certified, the decomposition in a few hundred
/// sweeps (policy iteration with exact evaluations, `ssp::exact`; with `EXACT_MAX_SLOTS = 0` there it takes 178,374).
#[test]
fn a_long_random_walk_is_solved_exactly() {
    const N: usize = 100;
    let mut b = LcmdpBuilder::new(N + 1, &["risk", "length"]);
    for i in 0..N {
        let down = StateId::new(i.saturating_sub(1));
        b.add_choice(StateId::new(i), "step", &[(down, 0.5), (StateId::new(i + 1), 0.5)], &[0.0, 1.0]);
        if i == 0 {
            b.add_choice(StateId::new(i), "fly", &[(StateId::new(N), 1.0)], &[1.0, 1.0]);
        }
    }
    b.set_goal(StateId::new(N)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let mut p = LpProblem::new(&m, length_id());
    p.bounds.push(CostBound { cost: risk_id(), max: 0.5 });
    let horizon = (N * (N + 1)) as f64;
    for method in [Method::Lp, Method::Decomposition] {
        let sol = solve(&p, &LpSettings { method, ..LpSettings::default() }).unwrap();
        assert_eq!(sol.status, LpStatus::Optimal, "{method}");
        assert_close(sol.objective, (1.0 + horizon) / 2.0, 1e-7);
        assert_close(sol.costs[0], 0.5, 1e-7);
        assert_close(sol.bound_duals[0], horizon - 1.0, 1e-5);
        // The certified bound is below the true optimum (to rounding) and close to it.
        let exact = (1.0 + horizon) / 2.0;
        let below = (exact - sol.lower_bound) / exact;
        assert!((-1e-12..=1e-7).contains(&below), "{method}: bound {} against {exact}", sol.lower_bound);
        if let MethodStats::Decomposition { sweeps, .. } = sol.stats {
            assert!(sweeps < 5_000, "{sweeps} sweeps");
        }
    }
}
