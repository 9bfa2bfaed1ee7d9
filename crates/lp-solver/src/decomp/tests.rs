//! The decomposition against hand-derived answers and against the clarabel LP (the exact reference) on random
//! models, with one and two reach bounds, feasible and infeasible.

use lcmdp::{CostId, Lcmdp, LcmdpBuilder, StateId};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

use crate::solve::tests::{
    all_deterministic, chain, close, evaluate, min_risk_with_length, random_model, reach_problem, two_goals, two_way,
};
use crate::{CostBound, Error, LpProblem, LpSettings, LpSolution, LpStatus, Method, ReachBound, Sense, solve};

fn risk_id() -> CostId {
    CostId::new(0)
}

fn length_id() -> CostId {
    CostId::new(1)
}

fn settings(method: Method) -> LpSettings {
    LpSettings { method, ..LpSettings::default() }
}

fn cg(p: &LpProblem<'_>) -> LpSolution {
    solve(p, &settings(Method::Decomposition)).unwrap()
}

#[track_caller]
fn assert_close(a: f64, b: f64, tol: f64) {
    assert!(close(a, b, tol), "{a} != {b} (tol {tol})");
}

/// The policy as `(choice, probability)` lists, for the brute-force evaluator.
fn lists(sol: &LpSolution, n: usize) -> Vec<Vec<(usize, f64)>> {
    let policy = sol.policy.as_ref().expect("a policy");
    (0..n).map(|s| policy.entries(StateId::new(s)).map(|(c, q)| (c.as_usize(), q)).collect()).collect()
}

#[test]
fn chain_is_exact_and_certified() {
    // By hand: risk 0.2 + 0.3 * 2 visits = 0.8, length 1 + 2 * 2 = 5; no choice, so the bound is the value.
    let m = chain();
    let sol = cg(&LpProblem::new(&m, risk_id()));
    assert_eq!((sol.status, sol.method()), (LpStatus::Optimal, Method::Decomposition));
    assert_close(sol.objective, 0.8, 1e-12);
    assert_close(sol.costs[1], 5.0, 1e-12);
    assert_close(sol.lower_bound, 0.8, 1e-9);
    assert!(sol.lower_bound <= sol.objective + 1e-12);
}

#[test]
fn mixing_two_policies_meets_the_budget_exactly() {
    // The crate example: safe (risk 0, length 4) and fast (risk 1, length 2 in expectation). With length <= 3
    // the optimum mixes them half and half as policies; as a stationary policy pi(safe) = 1/3 (the fast
    // policy's occupation of state 0 is 2, the safe one's is 1: 0.5 * 1 / (0.5 * 1 + 0.5 * 2)). Risk 1, dual 1.
    let m = two_way();
    let sol = cg(&min_risk_with_length(&m, 3.0));
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_close(sol.objective, 1.0, 1e-9);
    assert_close(sol.costs[1], 3.0, 1e-9);
    assert_close(sol.bound_duals[0], 1.0, 1e-6);
    assert!(sol.lower_bound <= sol.objective + 1e-9 && sol.lower_bound >= sol.objective - 1e-8);
    let pi = lists(&sol, 2);
    let safe = pi[0].iter().find(|(c, _)| *c == 0).map_or(0.0, |x| x.1);
    assert_close(safe, 1.0 / 3.0, 1e-9);
    let (costs, _) = evaluate(&m, &pi, &[false, true]).unwrap();
    assert_close(costs[0], 1.0, 1e-9);
    assert_close(costs[1], 3.0, 1e-9);
}

#[test]
fn reach_price_matches_the_hand_slope() {
    // As in the LP test: length 5/3 at P_l = 0.7, reach price 20/3, the length bound slack.
    let (m, target) = two_goals();
    let sol = cg(&reach_problem(&m, &target, 10.0, 0.7));
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_close(sol.objective, 5.0 / 3.0, 1e-9);
    assert_close(sol.reach_probabilities[0], 0.7, 1e-9);
    assert_close(sol.reach_duals[0], 20.0 / 3.0, 1e-6);
    assert!(sol.bound_duals[0].abs() < 1e-6);
}

#[test]
fn infeasible_problems_get_the_lps_diagnosis() {
    let m = two_way();
    let (g, target) = two_goals();
    let mut both = LpProblem::new(&m, risk_id());
    both.bounds.push(CostBound { cost: length_id(), max: 3.0 });
    both.bounds.push(CostBound { cost: risk_id(), max: 0.5 });
    let cases = [
        (min_risk_with_length(&m, 1.5), "bound on 'length' cannot be met: the minimum expected length is 2 > 1.5"),
        (both, "the bounds on 'length', 'risk' can each be met alone but not together"),
        (
            reach_problem(&g, &target, 2.0, 0.8),
            "reach bound 'acc' cannot be met: the largest probability that the cost bounds allow is 0.75 < 0.8",
        ),
        (
            reach_problem(&g, &target, 0.5, 0.7),
            "bound on 'length' cannot be met: the minimum expected length is 1 > 0.5",
        ),
    ];
    for (p, message) in &cases {
        let lp = solve(p, &LpSettings::default()).unwrap();
        let dc = cg(p);
        assert_eq!(lp.status, LpStatus::Infeasible);
        assert_eq!(dc.status, LpStatus::Infeasible);
        let (a, b) = (lp.diagnosis.unwrap(), dc.diagnosis.unwrap());
        assert_eq!(a.message, *message);
        assert_eq!(b.message, *message);
        assert_eq!(a.cost_bounds_feasible, b.cost_bounds_feasible);
        for (x, y) in a.min_costs.iter().zip(&b.min_costs) {
            assert_eq!(x.0, y.0);
            assert_close(x.1, y.1, 1e-6);
        }
        for (x, y) in a.max_reach_probability.iter().zip(&b.max_reach_probability) {
            assert_eq!(x.is_some(), y.is_some());
            if let (Some(x), Some(y)) = (x, y) {
                assert_close(*x, *y, 1e-6);
            }
        }
    }
}

#[test]
fn no_way_to_the_goal_is_a_flow_infeasibility() {
    // 0 -> 1 -> 0 forever: the kept choices never reach the goal 2.
    let mut b = LcmdpBuilder::new(3, &["risk", "length"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0, 1.0]);
    b.add_choice(StateId::new(0), "exit", &[(StateId::new(2), 1.0)], &[1.0, 1.0]);
    b.add_choice(StateId::new(1), "back", &[(StateId::new(0), 1.0)], &[1.0, 1.0]);
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let keep = [true, false, true];
    let mut p = LpProblem::new(&m, risk_id());
    p.keep_choice = Some(&keep);
    let sol = cg(&p);
    assert_eq!(sol.status, LpStatus::Infeasible);
    assert!(!sol.diagnosis.unwrap().flow_feasible);
    assert!(solve(&p, &LpSettings::default()).unwrap().status.is_infeasible());
}

#[test]
fn maximising_is_left_to_the_lp() {
    // The unbounded case of the LP tests: a free cycle of positive length. The decomposition refuses to
    // maximise with a clear error; `auto` hands the problem to the LP, which reports it unbounded.
    let mut b = LcmdpBuilder::new(3, &["risk", "length"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(2), 1.0)], &[0.0, 1.0]);
    b.add_choice(StateId::new(0), "loop", &[(StateId::new(1), 1.0)], &[0.0, 1.0]);
    b.add_choice(StateId::new(1), "back", &[(StateId::new(0), 1.0)], &[0.0, 1.0]);
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let mut p = LpProblem::new(&m, length_id());
    p.sense = Sense::Maximize;
    let err = solve(&p, &settings(Method::Decomposition)).unwrap_err();
    assert!(matches!(err, Error::DecompositionCannotMaximize));
    assert!(err.to_string().contains("minimises only"), "{err}");
    let auto = solve(&p, &settings(Method::Auto)).unwrap();
    assert_eq!((auto.status, auto.method()), (LpStatus::Unbounded, Method::Lp));
    // Minimising it works: `go` at once, length 1, and zero-cost-free cycles are no trap.
    p.sense = Sense::Minimize;
    assert_close(cg(&p).objective, 1.0, 1e-12);
}

#[test]
fn zero_cost_cycles_do_not_trap_the_pricing_policy() {
    // 0 <-> 1 at zero cost, 1 -> goal at zero cost: every policy that eventually leaves is optimal (value 0),
    // and the greedy pick must be the proper one (leave from 1), not the cycle.
    let mut b = LcmdpBuilder::new(3, &["risk", "length"]);
    b.add_choice(StateId::new(0), "to1", &[(StateId::new(1), 1.0)], &[0.0, 0.0]);
    b.add_choice(StateId::new(1), "to0", &[(StateId::new(0), 1.0)], &[0.0, 0.0]);
    b.add_choice(StateId::new(1), "exit", &[(StateId::new(2), 1.0)], &[0.0, 0.0]);
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let sol = cg(&LpProblem::new(&m, risk_id()));
    assert_eq!(sol.status, LpStatus::Optimal);
    let pi = lists(&sol, 3);
    assert_eq!(pi[1], vec![(2, 1.0)]);
    assert!(evaluate(&m, &pi, &[false, false, true]).is_some());
}

#[test]
fn the_lp_answer_is_certified_too() {
    let m = two_way();
    let lp = solve(&min_risk_with_length(&m, 3.0), &LpSettings::default()).unwrap();
    assert_eq!(lp.method(), Method::Lp);
    // The Lagrangian at the LP's dual (1): min over policies of risk + (length - 3) = 1 (both policies tie).
    assert_close(lp.lower_bound, 1.0, 1e-6);
    assert!(lp.lower_bound <= 1.0 + 1e-9);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 14), ..ProptestConfig::default() })]

    /// The decomposition and the LP agree on status and objective; the decomposition's policy, evaluated
    /// exactly, has the reported numbers and meets the bounds; both certified lower bounds are below the LP's
    /// optimum and within the gap of it. Bounds come from a reference deterministic policy, loosened or
    /// tightened (`tight`) so that some cases are infeasible; `two` adds a second reach bound on the other goal.
    #[test]
    fn decomposition_matches_the_lp(
        seed in any::<u64>(),
        reference in 0usize..64,
        slack in -0.2f64..0.3,
        two in any::<bool>(),
    ) {
        matches_the_lp(&random_model(seed), reference, slack, two)?;
    }
}

/// The checks of [`decomposition_matches_the_lp`] on one model whose last two states are the goals (the
/// target, then the other goal).
fn matches_the_lp(m: &Lcmdp, reference: usize, slack: f64, two: bool) -> Result<(), TestCaseError> {
    let nt = m.num_states() - 2;
    let keep = vec![true; m.num_choices()];
    let target: Vec<bool> = (0..nt + 2).map(|s| s == nt).collect();
    let other: Vec<bool> = (0..nt + 2).map(|s| s == nt + 1).collect();
    let det = all_deterministic(m, &keep, &target);
    prop_assume!(!det.is_empty());
    let (_, rc, rr) = &det[reference % det.len()];
    let mut p = LpProblem::new(m, CostId::new(0));
    p.bounds.push(CostBound { cost: CostId::new(1), max: rc[1] + slack });
    p.reach.push(ReachBound { name: "t".into(), target: &target, min_probability: (rr - slack).clamp(0.0, 1.0) });
    if two {
        p.reach.push(ReachBound {
            name: "u".into(),
            target: &other,
            min_probability: ((1.0 - rr) * 0.5).clamp(0.0, 1.0),
        });
    }
    let lp = solve(&p, &LpSettings::default()).unwrap();
    let dc = solve(&p, &settings(Method::Decomposition)).unwrap();
    prop_assert!(lp.status.is_optimal() || lp.status.is_infeasible(), "lp {:?}", lp.status);
    prop_assert_eq!(
        lp.status.is_infeasible(),
        dc.status.is_infeasible(),
        "lp {:?} vs decomposition {:?} {:?}",
        lp.status,
        dc.status,
        dc.diagnosis
    );
    if lp.status.is_infeasible() {
        return Ok(());
    }
    prop_assert!(dc.status.is_optimal(), "{:?}", dc.diagnosis);
    prop_assert!(close(dc.objective, lp.objective, 1e-6), "decomposition {} vs lp {}", dc.objective, lp.objective);
    let scale = lp.objective.abs().max(1.0);
    prop_assert!(
        dc.lower_bound <= lp.objective + 1e-7 * scale,
        "bound {} above the optimum {}",
        dc.lower_bound,
        lp.objective
    );
    // Optimal: within gap_tolerance (1e-7); almost optimal: within 100 times that.
    prop_assert!(dc.objective - dc.lower_bound <= 1e-5 * scale, "gap {} - {}", dc.objective, dc.lower_bound);
    if dc.status == LpStatus::Optimal {
        prop_assert!(dc.objective - dc.lower_bound <= 1e-7 * scale, "gap {} - {}", dc.objective, dc.lower_bound);
    }
    prop_assert!(
        lp.lower_bound <= lp.objective + 1e-7 * scale && lp.lower_bound >= lp.objective - 1e-5 * scale,
        "lp bound {} vs lp {}",
        lp.lower_bound,
        lp.objective
    );
    // The mixture's stationary policy, evaluated exactly by elimination.
    let pi = lists(&dc, m.num_states());
    let (ec, er) = evaluate(m, &pi, &target).expect("proper");
    for (k, (&e, &d)) in ec.iter().zip(&dc.costs).enumerate() {
        prop_assert!(close(e, d, 1e-8), "cost {}: evaluated {} vs reported {}", k, e, d);
    }
    prop_assert!(close(er, dc.reach_probabilities[0], 1e-8));
    prop_assert!(ec[1] <= p.bounds[0].max + 1e-8 * p.bounds[0].max.abs().max(1.0));
    prop_assert!(er >= p.reach[0].min_probability - 1e-8);
    if two {
        let (_, eu) = evaluate(m, &pi, &other).expect("proper");
        prop_assert!(eu >= p.reach[1].min_probability - 1e-8, "second spec {} < {}", eu, p.reach[1].min_probability);
    }
    Ok(())
}

/// A model from the parameters that the former proptest strategy of [`decomposition_matches_the_lp`]
/// drew, given sparsely: `nt` transient states with `acts[s]` choices, goals `nt` and `nt + 1`; `w` lists the
/// (index, weight) pairs of successor weights that were switched on (choice `k`'s weight to state `t` is entry
/// `(k * (nt + 2) + t) % 72`), `c` the non-zero (index, value) pairs of the 24 cost draws. The first choice of
/// every state also moves to goal `nt` with weight 0.2; a choice without successors moves to goal `nt + 1`.
/// Only for the recorded cases of [`recorded_failures_of_the_decomposition`]: new cases come from the shared
/// generator.
fn recorded_model(nt: usize, acts: [usize; 4], w: &[(usize, f64)], c: &[(usize, f64)], split: bool) -> Lcmdp {
    let n = nt + 2;
    let mut cost = [0.0; 24];
    c.iter().for_each(|&(i, v)| cost[i] = v);
    let mut b = LcmdpBuilder::new(n, &["c0", "c1"]);
    let mut k = 0;
    for (s, &na) in acts.iter().enumerate().take(nt) {
        for a in 0..na {
            let mut succ: Vec<(StateId, f64)> = (0..n)
                .filter_map(|t| w.iter().find(|&&(i, _)| i == (k * n + t) % 72).map(|&(_, x)| (StateId::new(t), x)))
                .collect();
            if a == 0 {
                succ.push((StateId::new(nt), 0.2));
            }
            if succ.iter().map(|x| x.1).sum::<f64>() <= 0.0 {
                succ.push((StateId::new(nt + 1), 1.0));
            }
            let total: f64 = succ.iter().map(|x| x.1).sum();
            succ.iter_mut().for_each(|x| x.1 /= total);
            let ci = 2 * k % 24;
            b.add_choice(StateId::new(s), &format!("a{a}"), &succ, &[0.1 + 1.9 * cost[ci], 2.0 * cost[ci + 1]]);
            k += 1;
        }
    }
    b.set_goal(StateId::new(nt)).set_goal(StateId::new(nt + 1));
    if split && nt > 1 {
        b.set_initial(&[(StateId::new(0), 0.5), (StateId::new(nt - 1), 0.5)]);
    } else {
        b.set_initial(&[(StateId::new(0), 1.0)]);
    }
    b.build().unwrap()
}

/// The failures that proptest once recorded for [`decomposition_matches_the_lp`] (shrunk inputs, formerly in
/// proptest-regressions/decomp/tests.txt), kept as explicit cases: ties between deterministic policies, zero
/// costs, infeasible bounds just below a reference policy's numbers, and a second reach bound.
#[test]
fn recorded_failures_of_the_decomposition() {
    type Case<'a> = (usize, [usize; 4], &'a [(usize, f64)], &'a [(usize, f64)], bool, usize, f64, bool);
    let cases: [Case; 7] = [
        (3, [2, 2, 2, 1], &[(7, 0.03914202703366053), (25, 0.9128988288627135)], &[], false, 0, 0.0, true),
        (
            2,
            [3, 3, 1, 1],
            &[
                (3, 0.5873715925511886),
                (5, 0.4944404810769653),
                (15, 0.6031213977295644),
                (17, 0.689176330238781),
                (20, 0.10895089625657742),
            ],
            &[(7, 0.2483247223543789)],
            true,
            5,
            -0.05107661180513163,
            false,
        ),
        (
            4,
            [1, 1, 1, 2],
            &[
                (5, 0.7995345987990853),
                (8, 0.6438855714406502),
                (15, 0.6008942606992844),
                (16, 0.751105316134964),
                (19, 0.2998039446507236),
                (22, 0.13006511240694915),
                (26, 0.6698033614729239),
            ],
            &[
                (1, 0.8036772901546576),
                (2, 0.7485692524967945),
                (3, 0.33228945247320246),
                (5, 0.7714889906477542),
                (6, 0.5848781222519921),
                (7, 0.3561060360029699),
                (9, 0.049971674810748226),
            ],
            true,
            1,
            0.0,
            false,
        ),
        (
            3,
            [3, 1, 3, 1],
            &[
                (1, 0.2900438973932586),
                (7, 0.7029597441095806),
                (11, 0.08108414023833865),
                (16, 0.5483259780957082),
                (17, 0.8110476779880409),
                (18, 0.7007756788499865),
                (19, 0.21973719766148123),
                (20, 0.7348364038542134),
                (21, 0.6544371713550285),
                (22, 0.5300150861285967),
                (26, 0.7711835813483564),
                (27, 0.2800690263827208),
                (30, 0.4568710762716228),
                (31, 0.5980262925398979),
                (32, 0.8817225456609308),
            ],
            &[
                (1, 0.915466797021851),
                (3, 0.7093798122136913),
                (5, 0.574544802201742),
                (7, 0.15829223419835386),
                (9, 0.7732747638958549),
                (11, 0.21612292438757916),
                (13, 0.5420914430324572),
            ],
            false,
            52,
            -0.11677786559777723,
            false,
        ),
        (
            3,
            [1, 3, 1, 1],
            &[(1, 0.21719798194795525), (10, 0.05617940923143911), (11, 0.7606504848279452), (18, 0.31107338012636354)],
            &[
                (1, 0.9853619824395696),
                (2, 0.7581810177542037),
                (3, 0.5690739778681552),
                (5, 0.4832825388749489),
                (7, 0.44909722803377705),
                (9, 0.9247370821916366),
            ],
            true,
            43,
            0.0,
            false,
        ),
        (
            4,
            [3, 3, 2, 1],
            &[
                (3, 0.5662818140961285),
                (6, 0.8539918846811335),
                (7, 0.4992642747609376),
                (15, 0.30083434366155704),
                (23, 0.5522799469581046),
                (27, 0.9243621198959243),
                (49, 0.9307316668813591),
            ],
            &[(3, 0.800929565778572), (8, 0.7764342556336157), (17, 0.233177078712748)],
            false,
            13,
            0.0,
            false,
        ),
        (
            1,
            [2, 1, 1, 1],
            &[],
            &[(0, 0.9574028373223736), (1, 0.9785372396017558), (3, 0.5443075270715304)],
            false,
            1,
            -2.2941306613612825e-5,
            false,
        ),
    ];
    for (i, &(nt, acts, w, c, split, reference, slack, two)) in cases.iter().enumerate() {
        let m = recorded_model(nt, acts, w, c, split);
        if let Err(e) = matches_the_lp(&m, reference, slack, two) {
            panic!("recorded case {i}: {e}");
        }
    }
}

#[test]
fn zero_cost_end_components_are_found() {
    // 0 <-> 1 at zero cost (an end component); 1 -> goal 3 and 2 -> goal 3 at zero cost; 2 -> 0 costs 1.
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(StateId::new(0), "to1", &[(StateId::new(1), 1.0)], &[0.0, 0.0]);
    b.add_choice(StateId::new(1), "to0", &[(StateId::new(0), 1.0)], &[0.0, 0.0]);
    b.add_choice(StateId::new(1), "exit", &[(StateId::new(3), 1.0)], &[0.0, 0.0]);
    b.add_choice(StateId::new(2), "in", &[(StateId::new(0), 1.0)], &[1.0, 0.0]);
    b.add_choice(StateId::new(2), "out", &[(StateId::new(3), 0.5), (StateId::new(2), 0.5)], &[0.0, 0.0]);
    b.set_goal(StateId::new(3)).set_initial(&[(StateId::new(2), 1.0)]);
    let m = b.build().unwrap();
    let index = crate::index::LpIndex::new(&m, None);
    let ssp = crate::ssp::Ssp::new(&m, &index);
    let cc = ssp.combined_cost(&[1.0, 0.0]);
    let mecs = ssp.zero_cost_mecs(&cc).expect("the 0 <-> 1 cycle");
    let class: Vec<bool> = (0..ssp.n).map(|i| mecs.contains(i)).collect();
    let states: Vec<u32> = (0..ssp.n).filter(|&i| class[i]).map(|i| ssp.state[i]).collect();
    let mut states = states;
    states.sort();
    assert_eq!(states, vec![0, 1]);
}

#[test]
fn a_long_chain_is_solved_by_halves_identically_on_one_and_two_threads() {
    // N = 120,000 transient states (above PARALLEL_SLOTS, so value iteration sweeps two halves at once) and
    // the goal N. From state i > 0, `walk` goes to i - 1 (risk 0, length 1); from 0 it reaches the goal. `fly`
    // goes to the goal from anywhere (risk 1, length 1). The start is N - 1. A deterministic policy either
    // walks to the end (risk 0, length N) or flies at some point (risk 1, length >= 1), so with length <= B the
    // optimum mixes "walk all" with "fly at once": w N + (1 - w) = B, risk 1 - w = (N - B) / (N - 1), and the
    // price of the budget is 1 / (N - 1). `back` (to i + 1, risk 0, length 1) only adds length, so it changes
    // nothing of that, but it makes the chain one cycle: the SSP is not in block mode, and the halves run.
    const N: usize = 120_000;
    let b_max = 60_000.0;
    let m = walk_or_fly(N, true);
    let index = crate::index::LpIndex::new(&m, None);
    assert!(!crate::ssp::Ssp::new(&m, &index).block_mode());
    let p = min_risk_with_length(&m, b_max);
    let solve_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| cg(&p))
    };
    let (one, two) = (solve_on(1), solve_on(2));
    let n = N as f64;
    assert_eq!(two.status, LpStatus::Optimal);
    assert_close(two.objective, (n - b_max) / (n - 1.0), 1e-9);
    assert_close(two.costs[1], b_max, 1e-9);
    assert_close(two.bound_duals[0], 1.0 / (n - 1.0), 1e-6);
    assert!(two.lower_bound <= two.objective + 1e-12 && two.objective - two.lower_bound <= 1e-7);
    assert_eq!(one.objective.to_bits(), two.objective.to_bits());
    assert_eq!(one.lower_bound.to_bits(), two.lower_bound.to_bits());
    assert_eq!(one.occupation, two.occupation);
}

/// The chain of [`a_long_chain_is_solved_by_halves_identically_on_one_and_two_threads`] with `n` transient
/// states, with its `back` moves or without (then acyclic).
fn walk_or_fly(n: usize, back: bool) -> Lcmdp {
    let mut b = LcmdpBuilder::new(n + 1, &["risk", "length"]);
    for i in 0..n {
        let next = if i == 0 { n } else { i - 1 };
        b.add_choice(StateId::new(i), "walk", &[(StateId::new(next), 1.0)], &[0.0, 1.0]);
        b.add_choice(StateId::new(i), "fly", &[(StateId::new(n), 1.0)], &[1.0, 1.0]);
        if back && i + 1 < n {
            b.add_choice(StateId::new(i), "back", &[(StateId::new(i + 1), 1.0)], &[0.0, 1.0]);
        }
    }
    b.set_goal(StateId::new(n)).set_initial(&[(StateId::new(n - 1), 1.0)]);
    b.build().unwrap()
}

#[test]
fn an_acyclic_chain_is_solved_in_block_mode() {
    // The chain without `back`: no state lies on a cycle, so the SSP is in block mode, and the answer is the
    // hand-derived one of the test above, risk (N - B) / (N - 1) at length B, price 1 / (N - 1).
    const N: usize = 3_000;
    let b_max = 1_000.0;
    let m = walk_or_fly(N, false);
    let index = crate::index::LpIndex::new(&m, None);
    assert!(crate::ssp::Ssp::new(&m, &index).block_mode());
    let sol = cg(&min_risk_with_length(&m, b_max));
    let n = N as f64;
    assert_eq!(sol.status, LpStatus::Optimal);
    assert_close(sol.objective, (n - b_max) / (n - 1.0), 1e-9);
    assert_close(sol.costs[1], b_max, 1e-9);
    assert_close(sol.bound_duals[0], 1.0 / (n - 1.0), 1e-6);
    assert!(sol.lower_bound <= sol.objective + 1e-12 && sol.objective - sol.lower_bound <= 1e-7);
}

/// Deterministic policies with their costs and reach probability, as `all_deterministic` gives them.
type Plans = Vec<(Vec<usize>, Vec<f64>, f64)>;

/// Random model `seed` (its last two states the goals), the first goal as the target, and every proper
/// deterministic policy over all choices.
fn with_policies(seed: u64) -> (Lcmdp, Vec<bool>, Plans) {
    let m = random_model(seed);
    let nt = m.num_states() - 2;
    let keep = vec![true; m.num_choices()];
    let target: Vec<bool> = (0..nt + 2).map(|s| s == nt).collect();
    let det = all_deterministic(&m, &keep, &target);
    (m, target, det)
}

/// The largest probability of reaching `target` with expected `c1 <= budget`, by brute force: with one bound the
/// best mixture of deterministic policies mixes at most two, so try every pair at the best feasible weight.
fn brute_max_reach(det: &Plans, budget: f64) -> Option<f64> {
    let mut best: Option<f64> = None;
    for (_, ca, pa) in det {
        for (_, cb, pb) in det {
            let (a, b) = (ca[1], cb[1]);
            // The largest weight w on `a` with w a + (1 - w) b <= budget.
            let w = if a <= budget && b <= budget {
                if pa >= pb { 1.0 } else { 0.0 }
            } else if a <= budget {
                (budget - b) / (a - b)
            } else if b <= budget {
                0.0
            } else {
                continue;
            };
            let w = w.clamp(0.0, 1.0);
            let p = w * pa + (1.0 - w) * pb;
            best = Some(best.map_or(p, |q: f64| q.max(p)));
        }
    }
    best
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 15), ..ProptestConfig::default() })]

    /// A warm-started sequence of solves (budgets up and down, then a reach bound, then another objective)
    /// gives the cold solves' status and objective, each certified.
    #[test]
    fn warm_solves_match_cold_ones(seed in any::<u64>(), reference in 0usize..64) {
        let (m, target, det) = with_policies(seed);
        prop_assume!(!det.is_empty());
        let (_, rc, rr) = &det[reference % det.len()];
        let settings = settings(Method::Decomposition);
        let mut warm = crate::WarmStart::new();
        let steps: [(f64, f64, usize); 6] =
            [(0.0, 0.0, 0), (0.3, 0.0, 0), (-0.1, 0.0, 0), (0.1, 0.5, 0), (0.2, 0.9, 0), (0.1, 0.5, 1)];
        for (slack, reach, objective) in steps {
            let mut p = LpProblem::new(&m, CostId::new(objective));
            p.bounds.push(CostBound { cost: CostId::new(1 - objective), max: rc[1 - objective] + slack });
            if reach > 0.0 {
                p.reach.push(ReachBound { name: "t".into(), target: &target, min_probability: rr * reach });
            }
            let cold = cg(&p);
            let hot = crate::solve_warm(&p, &settings, &mut warm).unwrap();
            prop_assert_eq!(cold.status, hot.status, "slack {} reach {}", slack, reach);
            if cold.status == LpStatus::Optimal {
                prop_assert!(close(cold.objective, hot.objective, 1e-6), "{} vs {}", cold.objective, hot.objective);
                prop_assert!(hot.lower_bound <= hot.objective + 1e-9 * hot.objective.abs().max(1.0));
                prop_assert!(close(hot.lower_bound, hot.objective, 1e-6));
            }
        }
        prop_assert!(warm.columns() >= 1);
    }

    /// [`crate::max_reach_probability`] by both methods against brute force over mixtures of two deterministic
    /// policies; the decomposition's certified upper bound holds.
    #[test]
    fn max_reach_matches_brute_force(seed in any::<u64>(), reference in 0usize..64, slack in -0.2f64..0.3) {
        let (m, target, det) = with_policies(seed);
        prop_assume!(!det.is_empty());
        let budget = det[reference % det.len()].1[1] + slack;
        let mut p = LpProblem::new(&m, CostId::new(0));
        p.bounds.push(CostBound { cost: CostId::new(1), max: budget });
        p.reach.push(ReachBound { name: "t".into(), target: &target, min_probability: 0.7 });
        let brute = brute_max_reach(&det, budget);
        let mut warm = crate::WarmStart::new();
        for method in [Method::Lp, Method::Decomposition] {
            let r = crate::max_reach_probability(&p, 0, &settings(method), &mut warm).unwrap();
            match brute {
                None => prop_assert!(r.status.is_infeasible(), "{:?}: {:?}", method, r),
                // The LP always answers; the decomposition's certificate can stop short (below), but what it
                // reports is still true: its probability is achieved and its upper bound holds.
                Some(b) if method == Method::Lp || r.status.is_optimal() => {
                    prop_assert!(r.status.is_optimal(), "{:?}: {:?}", method, r);
                    prop_assert!((r.probability - b).abs() < 1e-6, "{:?}: {} vs brute {}", method, r.probability, b);
                    if method == Method::Decomposition {
                        let tol = if r.status == LpStatus::Optimal { 1e-6 } else { 1e-5 };
                        prop_assert!(r.upper_bound >= b - 1e-9 && r.upper_bound - b < tol, "{:?}", r);
                    }
                }
                Some(b) => {
                    prop_assert!(r.probability.is_nan() || r.probability <= b + 1e-9, "{:?} vs brute {}", r, b);
                    prop_assert!(r.upper_bound.is_nan() || r.upper_bound >= b - 1e-9, "{:?} vs brute {}", r, b);
                }
            }
        }
    }
}

/// How often the decomposition certifies the largest probability, on 300 random models and budgets (seeded; all
/// 300 when this was written). The property test above has found rare models where it does not (seed
/// 12897572550629708956: a master price of ~1e-9 on a slack bound makes every pricing cost positive but tiny,
/// and the certificate, which divides by the smallest cost, stays loose); those end "insufficient progress",
/// and `lcmdp tradeoff` falls back to a bisection for them.
#[test]
fn max_reach_is_mostly_certified() {
    let (mut certified, mut tried) = (0, 0);
    for seed in 0..300u64 {
        let (m, target, det) = with_policies(seed);
        if det.is_empty() {
            continue;
        }
        let budget = det[seed as usize % det.len()].1[1] + 0.05 * (seed % 5) as f64;
        let mut p = LpProblem::new(&m, CostId::new(0));
        p.bounds.push(CostBound { cost: CostId::new(1), max: budget });
        p.reach.push(ReachBound { name: "t".into(), target: &target, min_probability: 0.7 });
        let r = crate::max_reach_probability(&p, 0, &settings(Method::Decomposition), &mut crate::WarmStart::new())
            .unwrap();
        tried += 1;
        certified += r.status.is_optimal() as usize;
    }
    assert!(tried >= 200 && certified * 100 >= 97 * tried, "{certified} of {tried} certified");
}

/// The progress callback hears every iteration, phase 1 before phase 2, and the last one's certified gap is
/// within the tolerance (the crate example: risk 1 at length budget 3); the solve's profile adds up.
#[test]
fn progress_hears_every_iteration() {
    let m = two_way();
    let p = min_risk_with_length(&m, 3.0);
    let heard = std::cell::RefCell::new(Vec::new());
    let tell = |it: &crate::Iteration| heard.borrow_mut().push(*it);
    let options = crate::SolveOptions { warm: None, progress: Some(&tell) };
    let sol = crate::solve_with(&p, &settings(Method::Decomposition), options).unwrap();
    assert_eq!(sol.status, LpStatus::Optimal);
    let heard = heard.into_inner();
    assert!(!heard.is_empty());
    assert!(heard.windows(2).all(|w| w[0].phase <= w[1].phase && w[0].sweeps <= w[1].sweeps), "{heard:?}");
    let last = heard.last().unwrap();
    assert_eq!(last.phase, 2);
    assert!(last.gap <= 1e-7 && (last.objective - 1.0).abs() < 1e-9, "{last:?}");
    // The profile accounts for every sweep: seeds, then iterations (the sweeps heard by the last one), then the
    // mixture, within the solve's time.
    let crate::MethodStats::Decomposition { sweeps, profile: p, .. } = sol.stats else { panic!("{:?}", sol.stats) };
    assert_eq!(p.seeds.sweeps + p.pricing.sweeps + p.columns.sweeps + p.mixture.sweeps, sweeps, "{p:?}");
    assert_eq!(sweeps - p.mixture.sweeps, last.sweeps, "{p:?}");
    assert!(p.seeds.sweeps > 0 && p.pricing.sweeps > 0 && p.columns.sweeps > 0 && p.mixture.sweeps > 0, "{p:?}");
    let time = p.seeds.time + p.pricing.time + p.columns.time + p.mixture.time;
    assert!(time.as_secs_f64() <= sol.solve_seconds, "{p:?} in {} s", sol.solve_seconds);
}

/// Random model `seed` (its last two states the goals) and the first goal as a target.
fn with_first_goal(seed: u64) -> (Lcmdp, Vec<bool>) {
    let m = random_model(seed);
    let nt = m.num_states() - 2;
    let target = (0..nt + 2).map(|s| s == nt).collect();
    (m, target)
}

/// Minimise risk with a reach bound of 0 on `target` (the bound only gives the pricing its reach weight).
fn risk_reaching<'a>(m: &'a Lcmdp, target: &'a [bool]) -> LpProblem<'a> {
    let mut p = LpProblem::new(m, CostId::new(0));
    p.reach.push(ReachBound { name: "t".into(), target, min_probability: 0.0 });
    p
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 16), ..ProptestConfig::default() })]

    /// `pricing::warm_start` raises the values of one pricing solve above the fixed point of another (random
    /// positive weights and reach rewards, up or down): its documented bound, checked against the second solve
    /// run cold to the rounding floor.
    #[test]
    fn warm_starts_are_above_the_new_fixed_point(
        seed in any::<u64>(),
        w1 in (0.1..5.0f64, 0.0..5.0f64, 0.0..20.0f64),
        w2 in (0.1..5.0f64, 0.0..5.0f64, 0.0..20.0f64),
    ) {
        let (m, target) = with_first_goal(seed);
        let p = risk_reaching(&m, &target);
        let index = crate::index::LpIndex::new(&m, None);
        let solve = |w: (f64, f64, f64)| {
            let mut pricer = crate::pricing::Pricer::new(&p, &index, 1_000_000);
            pricer.price(&[w.0, w.1], &[w.2], 1e-15);
            pricer
        };
        let (first, second) = (solve(w1), solve(w2));
        let (ssp, old) = (&first.ssp, first.warm.as_ref().expect("positive costs keep the values"));
        let new = &second.warm.as_ref().unwrap().v;
        let mut v = vec![0.0; ssp.slots()];
        first.set_terminal(&[w2.2], &mut v);
        crate::pricing::warm_start(ssp, old, &ssp.combined_cost(&[w2.0, w2.1]), &mut v, f64::INFINITY);
        for i in 0..ssp.n {
            let scale = new[i].abs().max(1.0);
            prop_assert!(v[i] >= new[i] - 1e-9 * scale, "slot {i}: start {} below the fixed point {} ({w1:?} -> {w2:?})", v[i], new[i]);
        }
    }

    /// The estimate order of the first seed is a numbering of the transient slots, and a pricing solve after
    /// renumbering gives the same certified value (up to its tolerance) as one in the hop order, also when
    /// started from twice the estimate; an occupation measure started from another policy's, or swept in the
    /// order of the values its policy is greedy for, converges to the one started from 0 in slot order.
    #[test]
    fn renumbering_and_warm_occupations_change_no_answer(
        seed in any::<u64>(),
        w in (0.1..5.0f64, 0.0..5.0f64, 0.0..20.0f64),
    ) {
        let (m, target) = with_first_goal(seed);
        let p = risk_reaching(&m, &target);
        let index = crate::index::LpIndex::new(&m, None);
        let mut hop = crate::pricing::Pricer::new(&p, &index, 1_000_000);
        let mut est = crate::pricing::Pricer::new(&p, &index, 1_000_000);
        let ssp = &est.ssp;
        let cc = ssp.combined_cost(&[w.0, w.1]);
        let (order, estimate) = ssp.estimate(&cc);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        prop_assert_eq!(sorted, (0..ssp.n as u32).collect::<Vec<_>>());
        prop_assert!(estimate.iter().all(|d| d.is_finite()), "every slot is settled");
        est.renumber(&order);
        let (a, b) = (hop.price(&[w.0, w.1], &[w.2], 1e-15), est.price(&[w.0, w.1], &[w.2], 1e-15));
        let scale = a.certified.abs().max(1.0);
        prop_assert!((a.certified - b.certified).abs() <= 1e-9 * scale, "{} vs {}", a.certified, b.certified);
        // Started from twice the estimate (as the first seed is), the same value.
        if crate::ssp::Ssp::positive_costs(&cc) {
            est.warm = None;
            est.start_from(&[w.0, w.1], order.iter().map(|&i| 2.0 * estimate[i as usize]).collect());
            let c = est.price(&[w.0, w.1], &[w.2], 1e-15);
            prop_assert!((a.certified - c.certified).abs() <= 1e-9 * scale, "{} vs {}", a.certified, c.certified);
        }
        // The hop order's policy and the renumbered one's occupations, each started from the other's.
        let ssp = &est.ssp;
        let (pa, pb) = (ssp.to_local(&a.pick), ssp.to_local(&b.pick));
        let (xa, _) = ssp.occupation(&pa, 1e-14, 1_000_000, None, None).expect("a proper policy");
        let (xb, _) = ssp.occupation(&pb, 1e-14, 1_000_000, None, None).expect("a proper policy");
        let (ya, _) = ssp.occupation(&pa, 1e-14, 1_000_000, Some(&xb), None).expect("a proper policy");
        // And in the order of the values of b's solve (which b's policy is greedy for), started from a's.
        let order = if b.values.is_empty() { None } else { Some(ssp.value_order(&b.values)) };
        let (zb, _) = ssp.occupation(&pb, 1e-14, 1_000_000, Some(&xa), order.as_deref()).expect("a proper policy");
        for i in 0..ssp.n {
            prop_assert!((xa[i] - ya[i]).abs() <= 1e-10 * xa[i].abs().max(1.0), "slot {}: {} vs {}", i, xa[i], ya[i]);
            prop_assert!((xb[i] - zb[i]).abs() <= 1e-10 * xb[i].abs().max(1.0), "slot {}: {} vs {}", i, xb[i], zb[i]);
        }
    }
}
