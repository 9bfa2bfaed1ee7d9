//! Differential property tests on random models: pruned vs unpruned LP, LP vs exact evaluation, exact
//! evaluation vs simulation. Each case is built from a seed, and a failure prints the seed and the model.

use lcmdp::{CostId, Lcmdp, LcmdpBuilder, StateId};
use lp_solver::LpStatus;
use proptest::prelude::*;
use prune::PruneMode;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::common::{close, paper_dfa, plan};

/// A random absorbing model: states 0..n-1, the last one or two are goals, state n-3 may be a trap (it only
/// loops, so it cannot reach a goal and everything leading to it must be pruned). Labels are random region
/// letters; costs are a random risk and length 1.
pub fn random_model(seed: u64) -> Lcmdp {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let n = rng.random_range(4..11usize);
    let goals = rng.random_range(1..3usize);
    let trap = if rng.random_bool(0.5) { Some(n - goals - 1) } else { None };
    let mut b = LcmdpBuilder::new(n, &["risk", "length"]);
    for s in 0..n - goals {
        if Some(s) == trap {
            b.add_choice(StateId::new(s), "loop", &[(StateId::new(s), 1.0)], &[0.0, 1.0]);
            continue;
        }
        let choices = rng.random_range(1..4);
        for a in 0..choices {
            let k = rng.random_range(1..4);
            let mut succ: Vec<(StateId, f64)> =
                (0..k).map(|_| (StateId::new(rng.random_range(0..n)), rng.random_range(0.1..1.0))).collect();
            if a == 0 {
                // Keeps a goal reachable from every non-trap state.
                succ.push((StateId::new(n - 1 - rng.random_range(0..goals)), rng.random_range(0.1..1.0)));
            }
            let total: f64 = succ.iter().map(|p| p.1).sum();
            succ.iter_mut().for_each(|p| p.1 /= total);
            let risk = (rng.random_range(0.0..5.0f64) * 100.0).round() / 100.0;
            b.add_choice(StateId::new(s), &format!("a{a}"), &succ, &[risk, 1.0]);
        }
    }
    for s in n - goals..n {
        b.set_goal(StateId::new(s));
    }
    // Every letter of the paper's spec occurs (a spec naming an absent letter is an input error): states
    // 0..4 get a random permutation of A, B, C, D, the rest random letters.
    let mut letters = ["A", "B", "C", "D"];
    for i in (1..4).rev() {
        letters.swap(i, rng.random_range(0..=i));
    }
    for s in 0..n {
        let letter = letters.get(s).copied().unwrap_or_else(|| ["A", "B", "C", "D"][rng.random_range(0..4)]);
        b.add_label(StateId::new(s), letter);
    }
    b.set_initial(&[(StateId(0), 1.0)]);
    b.build().unwrap()
}

fn describe(seed: u64, m: &Lcmdp) -> String {
    lcmdp::drn::to_drn_string(m) + &format!("\n(seed {seed})")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    /// Exact pruning never changes the optimum: the pruned LP on the reachable product and the unpruned LP on
    /// the full product agree on status and objective; and the LP's prediction equals the exact evaluation of
    /// the extracted policy (1e-6 relative).
    #[test]
    fn exact_pruning_and_evaluation_agree(seed in any::<u64>(), p_l in 0.0..0.5f64, slack in 0.0..3.0f64) {
        let m = random_model(seed);
        let dfa = paper_dfa(&m);
        // A length bound somewhere between tight and loose (the minimum expected length is >= 1): about a third of
        // the cases are optimal, the rest infeasible (often the spec cannot reach P_l; both outcomes are compared).
        let bound = 1.0 + slack * 10.0;
        let pruned = plan(&m, &dfa, CostId(0), &[(CostId(1), bound)], p_l, PruneMode::Exact);
        let full = plan(&m, &dfa, CostId(0), &[(CostId(1), bound)], p_l, PruneMode::None);
        prop_assert_eq!(pruned.lp.status, full.lp.status, "{}", describe(seed, &m));
        if pruned.lp.status == LpStatus::Optimal {
            prop_assert!(close(pruned.lp.objective, full.lp.objective, 1e-6),
                "pruned {} vs unpruned {}\n{}", pruned.lp.objective, full.lp.objective, describe(seed, &m));
            let policy = pruned.lp.policy.as_ref().unwrap();
            let e = sim::evaluate(pruned.product.model(), policy, &[pruned.product.accepting(0)]).unwrap();
            for k in 0..2 {
                prop_assert!(close(e.costs[k], pruned.lp.costs[k], 1e-6),
                    "cost {k}: exact {} vs lp {}\n{}", e.costs[k], pruned.lp.costs[k], describe(seed, &m));
            }
            prop_assert!(close(e.reach_probabilities[0], pruned.lp.reach_probabilities[0], 1e-6),
                "spec: exact {} vs lp {}\n{}", e.reach_probabilities[0], pruned.lp.reach_probabilities[0], describe(seed, &m));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, failure_persistence: None, ..ProptestConfig::default() })]

    /// The simulation on the original model (DFA as monitor) lands near the exact evaluation on the product:
    /// within 4.5 standard errors, not 1.96, so that 16 random cases x 3 quantities stay far from flaky (a
    /// 4.5-sigma miss has probability about 7e-6 per check), while a wrong product construction still shows.
    #[test]
    fn simulation_matches_exact_evaluation(seed in any::<u64>()) {
        let m = random_model(seed);
        let dfa = paper_dfa(&m);
        let r = plan(&m, &dfa, CostId(0), &[], 0.3, PruneMode::Exact);
        prop_assume!(r.lp.status == LpStatus::Optimal);
        let policy = r.lp.policy.as_ref().unwrap();
        let e = sim::evaluate(r.product.model(), policy, &[r.product.accepting(0)]).unwrap();
        let config = sim::SimConfig { trajectories: 4000, seed, max_steps: 100_000, keep_paths: 0 };
        let s = sim::simulate(&m, &r.product, policy, &config).unwrap();
        prop_assert_eq!(s.truncated, 0);
        let n = s.trajectories as f64;
        for k in 0..2 {
            let se = s.costs[k].std_dev / n.sqrt();
            prop_assert!((s.costs[k].mean - e.costs[k]).abs() <= 4.5 * se + 1e-9,
                "cost {k}: simulated {} (se {se}) vs exact {}\n{}", s.costs[k].mean, e.costs[k], describe(seed, &m));
        }
        let p = e.reach_probabilities[0].clamp(0.0, 1.0);
        let se = (p * (1.0 - p) / n).sqrt();
        prop_assert!((s.satisfaction[0].p - p).abs() <= 4.5 * se + 1e-9,
            "spec: simulated {} vs exact {p}\n{}", s.satisfaction[0].p, describe(seed, &m));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// With two specs (the paper's, and "B occurs somewhere") on the iterated product, exact pruning on the
    /// reachable product and no pruning on the full product give the same status and optimum, and the LP's
    /// per-spec probabilities equal the exact evaluation of its policy.
    #[test]
    fn two_specs_pruned_equals_unpruned(seed in any::<u64>(), p1 in 0.0..1.0f64, p2 in 0.0..1.0f64) {
        use lp_solver::{LpProblem, LpSettings, ReachBound, Sense};
        use product::{Product, ProductMode, SpecAutomaton};
        let m = random_model(seed);
        let d1 = paper_dfa(&m);
        let d2 = automaton::Dfa::from_regex(".*B.*", &m.labels().region_letters().unwrap()).unwrap();
        let specs = [SpecAutomaton::new(&d1, &m).unwrap(), SpecAutomaton::new(&d2, &m).unwrap()];
        let mut results = Vec::new();
        for (mode, pm) in [(ProductMode::Reachable, PruneMode::Exact), (ProductMode::Full, PruneMode::None)] {
            let product = Product::build(&m, &specs, mode).unwrap();
            let (a1, a2) = (product.accepting(0).to_vec(), product.accepting(1).to_vec());
            let pruned = prune::prune(product.model(), Some(&[&a1, &a2]), pm);
            let problem = LpProblem {
                model: product.model(),
                keep_choice: Some(&pruned.keep_choice),
                objective: CostId(0),
                sense: Sense::Minimize,
                bounds: vec![],
                reach: vec![
                    ReachBound { name: "paper".into(), target: &a1, min_probability: p1 },
                    ReachBound { name: "b".into(), target: &a2, min_probability: p2 },
                ],
            };
            let lp = lp_solver::solve(&problem, &LpSettings::default()).unwrap();
            if lp.status == LpStatus::Optimal {
                let e = sim::evaluate(product.model(), lp.policy.as_ref().unwrap(), &[&a1, &a2]).unwrap();
                for j in 0..2 {
                    prop_assert!(close(e.reach_probabilities[j], lp.reach_probabilities[j], 1e-6),
                        "spec {j}: exact {} vs lp {}\n{}", e.reach_probabilities[j], lp.reach_probabilities[j], describe(seed, &m));
                }
            }
            results.push((lp.status, lp.objective));
        }
        prop_assert_eq!(results[0].0, results[1].0, "{}", describe(seed, &m));
        if results[0].0 == LpStatus::Optimal {
            prop_assert!(close(results[0].1, results[1].1, 1e-6), "{:?}\n{}", results, describe(seed, &m));
        }
    }
}
