//! Small models whose answers are derived by hand (the derivation is in each test's comment).

use lcmdp::{CostId, Lcmdp, LcmdpBuilder, StateId};
use lp_solver::LpStatus;
use planner::PruneMode;

use planner::SpecForm;

use crate::common::{PAPER, close, experiment, plan};

const RISK: CostId = CostId::from_u32(0);
const LENGTH: CostId = CostId::from_u32(1);

/// A chain 0(A) -> 1(B) -> 2(D) -> 3(C, goal); risk 1, 2, 0.5; length 1 per step.
fn chain() -> Lcmdp {
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0, 1.0]);
    b.add_choice(StateId::new(1), "go", &[(StateId::new(2), 1.0)], &[2.0, 1.0]);
    b.add_choice(StateId::new(2), "go", &[(StateId::new(3), 1.0)], &[0.5, 1.0]);
    b.set_goal(StateId::new(3)).set_initial(&[(StateId::new(0), 1.0)]);
    for (s, l) in [(0, "A"), (1, "B"), (2, "D"), (3, "C")] {
        b.add_label(StateId::new(s), l);
    }
    b.build().unwrap()
}

/// The chain has one policy: risk 1 + 2 + 0.5 = 3.5, length 3, and the word A B D C is in (A+B+C)*D(D+C)*, so
/// the spec holds with probability 1. The product has 4 x 3 = 12 states in full, 4 reachable ones.
#[test]
fn chain_by_hand() {
    let m = chain();
    let r = plan(&m, PAPER, RISK, &[(LENGTH, 140.0)], 0.7, PruneMode::Exact);
    assert_eq!(r.task.specs()[0].dfa().num_states(), 3);
    assert_eq!(r.solution.status, LpStatus::Optimal);
    assert!(close(r.solution.objective, 3.5, 1e-7), "{}", r.solution.objective);
    assert!(close(r.solution.costs[1], 3.0, 1e-7));
    assert!(close(r.solution.reach_probabilities[0], 1.0, 1e-7));
    assert_eq!(r.product.full_size().states, 12);
    assert_eq!(r.product.model().num_states(), 4);
    // Slack constraints have zero prices.
    assert!(r.solution.bound_duals[0].abs() < 1e-6 && r.solution.reach_duals[0].abs() < 1e-6);
}

/// From 0 (A): `short` goes straight to goal 1 (labelled B) at risk 1, length 1: the word A B misses D, so the
/// spec fails. `long` goes to 2 (C) at risk 2, length 1, then to goal 3 (D) at risk 3, length 1: word A C D,
/// the spec holds. Minimising risk with Pr(spec) >= p forces the mixture pi(long) = p (any less violates the
/// spec, any more costs risk), so risk = (1 - p) * 1 + p * 5 = 1 + 4p and length = 1 + p. The spec's dual is the
/// slope d risk / d p = 4.
fn fork() -> Lcmdp {
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(StateId::new(0), "short", &[(StateId::new(1), 1.0)], &[1.0, 1.0]);
    b.add_choice(StateId::new(0), "long", &[(StateId::new(2), 1.0)], &[2.0, 1.0]);
    b.add_choice(StateId::new(2), "go", &[(StateId::new(3), 1.0)], &[3.0, 1.0]);
    b.set_goal(StateId::new(1)).set_goal(StateId::new(3)).set_initial(&[(StateId::new(0), 1.0)]);
    for (s, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "D")] {
        b.add_label(StateId::new(s), l);
    }
    b.build().unwrap()
}

#[test]
fn the_optimum_randomizes_with_the_closed_form_mixture() {
    let m = fork();
    for p in [0.25, 0.7, 0.9] {
        let r = plan(&m, PAPER, RISK, &[(LENGTH, 140.0)], p, PruneMode::Exact);
        assert_eq!(r.solution.status, LpStatus::Optimal);
        assert!(close(r.solution.objective, 1.0 + 4.0 * p, 1e-6), "p={p}: {}", r.solution.objective);
        assert!(close(r.solution.costs[1], 1.0 + p, 1e-6));
        assert!(close(r.solution.reach_probabilities[0], p, 1e-6));
        assert!(close(r.solution.reach_duals[0].abs(), 4.0, 1e-4), "dual {}", r.solution.reach_duals[0]);
        let policy = r.solution.policy.as_ref().unwrap();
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
    let r = plan(&m, PAPER, RISK, &[(LENGTH, 1.6)], 0.7, PruneMode::Exact);
    assert_eq!(r.solution.status, LpStatus::Infeasible);
    let d = r.solution.diagnosis.as_ref().expect("a diagnosis");
    let best = d.max_reach_probability[0].expect("the bounds alone are feasible");
    assert!(close(best, 0.6, 1e-6), "{best}");
    assert!(d.message.contains("0.6"), "{}", d.message);

    let r = plan(&m, PAPER, RISK, &[(LENGTH, 0.5)], 0.0, PruneMode::Exact);
    assert_eq!(r.solution.status, LpStatus::Infeasible);
    let msg = &r.solution.diagnosis.as_ref().unwrap().message;
    assert!(msg.contains("length"), "{msg}");
}

/// Pruning on the fork with the paper's spec: every reachable state can reach the goal, so exact pruning keeps
/// all 3 reachable LP variables; the full product has 3 DFA states x 3 choices = 9.
#[test]
fn pruning_sizes_of_the_fork() {
    let m = fork();
    let r = plan(&m, PAPER, RISK, &[], 0.5, PruneMode::Exact);
    assert_eq!(r.product.full_size().choices, 9);
    assert_eq!(r.pruned.stats.variables_after, 3);
    let none = plan(&m, PAPER, RISK, &[], 0.5, PruneMode::None);
    assert_eq!(none.pruned.stats.variables_after, 9);
    assert!(close(none.solution.objective, r.solution.objective, 1e-7));
}

/// Two specs on the fork: the paper's (only the long way A C D satisfies it) with Pr >= 0.7, and `.*B` (the
/// word ends in B: only the short way A B) with Pr >= q. With pi(long) = p both hold iff 0.7 <= p <= 1 - q,
/// and risk = 1 + 4p is smallest at p = 0.7. So for q = 0.2: optimal, risk 3.8, the second spec's probability
/// 0.3 (slack, dual 0); for q = 0.4: infeasible (0.7 > 1 - 0.4). Both the reachable product with exact
/// pruning and the full product without pruning must give these numbers.
#[test]
fn two_specs_on_the_fork() {
    let m = fork();
    for mode in [PruneMode::Exact, PruneMode::None] {
        let solve = |q: f64| {
            let specs =
                [("paper", SpecForm::Language(PAPER.into()), 0.7), ("ends_in_b", SpecForm::Regex(".*B".into()), q)];
            planner::plan(&experiment(&m, &specs, RISK, &[], mode)).unwrap()
        };
        let ok = solve(0.2);
        let lp = &ok.solution;
        assert_eq!(lp.status, LpStatus::Optimal);
        assert!(close(lp.objective, 3.8, 1e-6), "{}", lp.objective);
        assert!(close(lp.reach_probabilities[0], 0.7, 1e-6) && close(lp.reach_probabilities[1], 0.3, 1e-6));
        assert!(close(lp.reach_duals[0], 4.0, 1e-4) && lp.reach_duals[1].abs() < 1e-5, "{:?}", lp.reach_duals);
        let e = ok.evaluation.as_ref().unwrap();
        assert!(close(e.reach_probabilities[1], 0.3, 1e-6));
        let bad = solve(0.4);
        assert_eq!(bad.solution.status, LpStatus::Infeasible);
    }
}
