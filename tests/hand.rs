//! Small models whose answers are derived by hand (the derivation is in each test's comment).

use lcmdp::{CostId, Lcmdp, LcmdpBuilder, StateId};
use lp_solver::LpStatus;
use prune::PruneMode;

use crate::common::{close, paper_dfa, plan};

const RISK: CostId = CostId(0);
const LENGTH: CostId = CostId(1);

/// A chain 0(A) -> 1(B) -> 2(D) -> 3(C, goal); risk 1, 2, 0.5; length 1 per step.
fn chain() -> Lcmdp {
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(StateId(0), "go", &[(StateId(1), 1.0)], &[1.0, 1.0]);
    b.add_choice(StateId(1), "go", &[(StateId(2), 1.0)], &[2.0, 1.0]);
    b.add_choice(StateId(2), "go", &[(StateId(3), 1.0)], &[0.5, 1.0]);
    b.set_goal(StateId(3)).set_initial(&[(StateId(0), 1.0)]);
    for (s, l) in [(0, "A"), (1, "B"), (2, "D"), (3, "C")] {
        b.add_label(StateId(s), l);
    }
    b.build().unwrap()
}

/// The chain has one policy: risk 1 + 2 + 0.5 = 3.5, length 3, and the word A B D C is in (A+B+C)*D(D+C)*, so
/// the spec holds with probability 1. The product has 4 x 3 = 12 states in full, 4 reachable ones.
#[test]
fn chain_by_hand() {
    let m = chain();
    let dfa = paper_dfa(&m);
    assert_eq!(dfa.num_states(), 3);
    let r = plan(&m, &dfa, RISK, &[(LENGTH, 140.0)], 0.7, PruneMode::Exact);
    assert_eq!(r.lp.status, LpStatus::Optimal);
    assert!(close(r.lp.objective, 3.5, 1e-7), "{}", r.lp.objective);
    assert!(close(r.lp.costs[1], 3.0, 1e-7));
    assert!(close(r.lp.reach_probabilities[0], 1.0, 1e-7));
    assert_eq!(r.product.full_size().states, 12);
    assert_eq!(r.product.model().num_states(), 4);
    // Slack constraints have zero prices.
    assert!(r.lp.bound_duals[0].abs() < 1e-6 && r.lp.reach_duals[0].abs() < 1e-6);
}

/// From 0 (A): `short` goes straight to goal 1 (labelled B) at risk 1, length 1: the word A B misses D, so the
/// spec fails. `long` goes to 2 (C) at risk 2, length 1, then to goal 3 (D) at risk 3, length 1: word A C D,
/// the spec holds. Minimising risk with Pr(spec) >= p forces the mixture pi(long) = p (any less violates the
/// spec, any more costs risk), so risk = (1 - p) * 1 + p * 5 = 1 + 4p and length = 1 + p. The spec's dual is the
/// slope d risk / d p = 4.
fn fork() -> Lcmdp {
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(StateId(0), "short", &[(StateId(1), 1.0)], &[1.0, 1.0]);
    b.add_choice(StateId(0), "long", &[(StateId(2), 1.0)], &[2.0, 1.0]);
    b.add_choice(StateId(2), "go", &[(StateId(3), 1.0)], &[3.0, 1.0]);
    b.set_goal(StateId(1)).set_goal(StateId(3)).set_initial(&[(StateId(0), 1.0)]);
    for (s, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "D")] {
        b.add_label(StateId(s), l);
    }
    b.build().unwrap()
}

#[test]
fn the_optimum_randomizes_with_the_closed_form_mixture() {
    let m = fork();
    let dfa = paper_dfa(&m);
    for p in [0.25, 0.7, 0.9] {
        let r = plan(&m, &dfa, RISK, &[(LENGTH, 140.0)], p, PruneMode::Exact);
        assert_eq!(r.lp.status, LpStatus::Optimal);
        assert!(close(r.lp.objective, 1.0 + 4.0 * p, 1e-6), "p={p}: {}", r.lp.objective);
        assert!(close(r.lp.costs[1], 1.0 + p, 1e-6));
        assert!(close(r.lp.reach_probabilities[0], p, 1e-6));
        assert!(close(r.lp.reach_duals[0].abs(), 4.0, 1e-4), "dual {}", r.lp.reach_duals[0]);
        let policy = r.lp.policy.as_ref().unwrap();
        let x0 = r.product.model().initial()[0].0;
        let probs: Vec<(String, f64)> =
            policy.entries(x0).map(|(c, q)| (r.product.model().action_name(c).to_string(), q)).collect();
        let long = probs.iter().find(|(a, _)| a == "long").map(|&(_, q)| q).unwrap_or(0.0);
        assert!(close(long, p, 1e-6), "pi(long) = {long}, expected {p}: {probs:?}");
        assert_eq!(policy.num_randomized(), 1);
        // The exact evaluation of the extracted policy agrees with the LP.
        let e = sim::evaluate(r.product.model(), policy, &[r.product.accepting(0)]).unwrap();
        assert!(close(e.costs[0], 1.0 + 4.0 * p, 1e-6) && close(e.reach_probabilities[0], p, 1e-6));
    }
}

/// On the fork, length = 1 + p <= 1.6 allows p <= 0.6: asking for 0.7 is infeasible, and the diagnosis gives
/// the largest probability the bound allows, 0.6. A bound length <= 0.5 is infeasible for every policy (every
/// path has length >= 1).
#[test]
fn infeasible_bounds_are_diagnosed() {
    let m = fork();
    let dfa = paper_dfa(&m);
    let r = plan(&m, &dfa, RISK, &[(LENGTH, 1.6)], 0.7, PruneMode::Exact);
    assert_eq!(r.lp.status, LpStatus::Infeasible);
    let d = r.lp.diagnosis.as_ref().expect("a diagnosis");
    let best = d.max_reach_probability[0].expect("the bounds alone are feasible");
    assert!(close(best, 0.6, 1e-6), "{best}");
    assert!(d.message.contains("0.6"), "{}", d.message);

    let r = plan(&m, &dfa, RISK, &[(LENGTH, 0.5)], 0.0, PruneMode::Exact);
    assert_eq!(r.lp.status, LpStatus::Infeasible);
    let msg = &r.lp.diagnosis.as_ref().unwrap().message;
    assert!(msg.contains("length"), "{msg}");
}

/// Pruning on the fork with the paper's spec: every reachable state can reach the goal, so exact pruning keeps
/// all 3 reachable LP variables; the full product has 3 DFA states x 3 choices = 9.
#[test]
fn pruning_sizes_of_the_fork() {
    let m = fork();
    let dfa = paper_dfa(&m);
    let r = plan(&m, &dfa, RISK, &[], 0.5, PruneMode::Exact);
    assert_eq!(r.product.full_size().choices, 9);
    assert_eq!(r.pruned.stats.variables_after, 3);
    let none = plan(&m, &dfa, RISK, &[], 0.5, PruneMode::None);
    assert_eq!(none.pruned.stats.variables_after, 9);
    assert!(close(none.lp.objective, r.lp.objective, 1e-7));
}

/// Two specs on the fork: the paper's (only the long way A C D satisfies it) with Pr >= 0.7, and `.*B` (the
/// word ends in B: only the short way A B) with Pr >= q. With pi(long) = p both hold iff 0.7 <= p <= 1 - q,
/// and risk = 1 + 4p is smallest at p = 0.7. So for q = 0.2: optimal, risk 3.8, the second spec's probability
/// 0.3 (slack, dual 0); for q = 0.4: infeasible (0.7 > 1 - 0.4). Both the reachable product with exact
/// pruning and the full product without pruning must give these numbers.
#[test]
fn two_specs_on_the_fork() {
    use lp_solver::{LpProblem, LpSettings, ReachBound, Sense};
    use product::{Product, ProductMode, SpecAutomaton};
    let m = fork();
    let letters = m.labels().region_letters().unwrap();
    let d1 = paper_dfa(&m);
    let d2 = automaton::Dfa::from_regex(".*B", &letters).unwrap();
    let specs = [SpecAutomaton::new(&d1, &m).unwrap(), SpecAutomaton::new(&d2, &m).unwrap()];
    for (mode, pm) in [(ProductMode::Reachable, PruneMode::Exact), (ProductMode::Full, PruneMode::None)] {
        let product = Product::build(&m, &specs, mode).unwrap();
        let (a1, a2) = (product.accepting(0).to_vec(), product.accepting(1).to_vec());
        let pruned = prune::prune(product.model(), Some(&[&a1, &a2]), pm);
        let solve = |q: f64| {
            let problem = LpProblem {
                model: product.model(),
                keep_choice: Some(&pruned.keep_choice),
                objective: RISK,
                sense: Sense::Minimize,
                bounds: vec![],
                reach: vec![
                    ReachBound { name: "paper".into(), target: &a1, min_probability: 0.7 },
                    ReachBound { name: "ends_in_b".into(), target: &a2, min_probability: q },
                ],
            };
            lp_solver::solve(&problem, &LpSettings::default()).unwrap()
        };
        let ok = solve(0.2);
        assert_eq!(ok.status, LpStatus::Optimal);
        assert!(close(ok.objective, 3.8, 1e-6), "{}", ok.objective);
        assert!(close(ok.reach_probabilities[0], 0.7, 1e-6) && close(ok.reach_probabilities[1], 0.3, 1e-6));
        assert!(close(ok.reach_duals[0], 4.0, 1e-4) && ok.reach_duals[1].abs() < 1e-5, "{:?}", ok.reach_duals);
        let e = sim::evaluate(product.model(), ok.policy.as_ref().unwrap(), &[&a1, &a2]).unwrap();
        assert!(close(e.reach_probabilities[1], 0.3, 1e-6));
        let bad = solve(0.4);
        assert_eq!(bad.status, LpStatus::Infeasible);
    }
}
