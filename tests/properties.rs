//! Differential property tests on random models: pruned vs unpruned LP, LP vs exact evaluation, exact
//! evaluation vs simulation. Each case is built from a seed, and a failure prints the seed and the model.

use lcmdp::{CostId, Lcmdp};
use lp_solver::LpStatus;
use planner::PruneMode;
use proptest::prelude::*;
use testkit::{CostSpec, Goals, Initial, ModelOptions};

use planner::SpecForm;

use crate::common::{PAPER, absorbing, close, experiment, plan};

/// A random absorbing model from the shared generator: 4..=10 states, the last one or two are goals, a
/// transient state may be a trap (it only loops, so it cannot reach a goal and everything leading to it must be
/// pruned). Labels are random region letters (each of A-D occurs); costs are a random risk (to 0.01) and length 1.
pub(crate) fn random_model(seed: u64) -> Lcmdp {
    let options = ModelOptions {
        states: 4..=10,
        goals: Goals::Last(1..=2),
        traps: 0.1,
        choices: 1..=3,
        successors: 1..=3,
        weights: 0.1..=1.0,
        goal_share: 0.1..=0.6,
        costs: vec![CostSpec::new("risk", 0.0..=5.0).with_step(0.01), CostSpec::new("length", 1.0..=1.0)],
        initial: Initial { states: 1..=1, on_goals: false, uniform: true },
        ..ModelOptions::default()
    };
    testkit::random_model(seed, &options)
}

fn describe(seed: u64, m: &Lcmdp) -> String {
    lcmdp::drn::to_drn_string(m) + &format!("\n(seed {seed})")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 1), ..ProptestConfig::default() })]

    /// Exact pruning never changes the optimum: the pruned LP on the reachable product and the unpruned LP on
    /// the full product agree on status and objective; and the LP's prediction equals the exact evaluation of
    /// the extracted policy (1e-6 relative).
    #[test]
    fn exact_pruning_and_evaluation_agree(seed in any::<u64>(), p_l in 0.0..0.5f64, slack in 0.0..3.0f64) {
        let m = random_model(seed);
        // A length bound somewhere between tight and loose (the minimum expected length is >= 1): about a third of
        // the cases are optimal, the rest infeasible (often the spec cannot reach P_l; both outcomes are compared).
        let bound = 1.0 + slack * 10.0;
        if !absorbing(&m) {
            // A trap every policy may fall into: refused before solving, whatever the pruning.
            for mode in [PruneMode::Exact, PruneMode::None, PruneMode::Paper] {
                let specs = [("spec", SpecForm::Language(PAPER.into()), p_l)];
                let e = planner::plan(&experiment(&m, &specs, CostId::new(0), &[], mode)).unwrap_err();
                prop_assert!(matches!(e, planner::Error::NotAbsorbing { .. }), "{e}\n{}", describe(seed, &m));
            }
            return Ok(());
        }
        let pruned = plan(&m, PAPER, CostId::new(0), &[(CostId::new(1), bound)], p_l, PruneMode::Exact);
        let full = plan(&m, PAPER, CostId::new(0), &[(CostId::new(1), bound)], p_l, PruneMode::None);
        prop_assert_eq!(pruned.solution.status, full.solution.status, "{}", describe(seed, &m));
        if pruned.solution.status == LpStatus::Optimal {
            prop_assert!(close(pruned.solution.objective, full.solution.objective, 1e-6),
                "pruned {} vs unpruned {}\n{}", pruned.solution.objective, full.solution.objective, describe(seed, &m));
            let e = pruned.evaluation.as_ref().unwrap();
            prop_assert!(close(e.costs[0], pruned.solution.costs[0], 1e-6),
                "objective: exact {} vs lp {}\n{}", e.costs[0], pruned.solution.costs[0], describe(seed, &m));
            // The length is the LP's unless a cycle of zero risk carries a circulation in the LP's optimum (any
            // amount costs the objective nothing; seed 15217661074574074939: LP 3.8319, policy 1.2868, bound
            // 5.1): the policy drops it, so its length is below the LP's and within the bound.
            let (el, ll) = (e.costs[1], pruned.solution.costs[1]);
            prop_assert!(close(el, ll, 1e-6) || (el < ll && el <= bound * (1.0 + 1e-6)),
                "length: exact {el} vs lp {ll} (bound {bound})\n{}", describe(seed, &m));
            prop_assert!(close(e.reach_probabilities[0], pruned.solution.reach_probabilities[0], 1e-6),
                "spec: exact {} vs lp {}\n{}", e.reach_probabilities[0], pruned.solution.reach_probabilities[0], describe(seed, &m));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 2), ..ProptestConfig::default() })]

    /// The simulation on the original model (DFA as monitor) lands near the exact evaluation on the product:
    /// within 4.5 standard errors, not 1.96, so that 16 random cases x 3 quantities stay far from flaky (a
    /// 4.5-sigma miss has probability about 7e-6 per check), while a wrong product construction still shows.
    #[test]
    fn simulation_matches_exact_evaluation(seed in any::<u64>()) {
        let m = random_model(seed);
        prop_assume!(absorbing(&m));
        let specs = [("spec", SpecForm::Language(PAPER.into()), 0.3)];
        let mut exp = experiment(&m, &specs, CostId::new(0), &[], PruneMode::Exact);
        (exp.simulation.trajectories, exp.simulation.seed, exp.simulation.max_steps) = (4000, seed, 100_000);
        exp.simulation.keep_paths = 0;
        let r = planner::plan(&exp).unwrap();
        prop_assume!(r.solution.status == LpStatus::Optimal);
        let (e, s) = (r.evaluation.as_ref().unwrap(), r.simulation.as_ref().unwrap());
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
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 3), ..ProptestConfig::default() })]

    /// With two specs (the paper's, and "B occurs somewhere") on the iterated product, exact pruning on the
    /// reachable product and no pruning on the full product give the same status and optimum, and the LP's
    /// per-spec probabilities equal the exact evaluation of its policy.
    #[test]
    fn two_specs_pruned_equals_unpruned(seed in any::<u64>(), p1 in 0.0..1.0f64, p2 in 0.0..1.0f64) {
        let m = random_model(seed);
        prop_assume!(absorbing(&m));
        let specs = [("paper", SpecForm::Language(PAPER.into()), p1), ("b", SpecForm::Regex(".*B.*".into()), p2)];
        let mut results = Vec::new();
        for mode in [PruneMode::Exact, PruneMode::None] {
            let r = planner::plan(&experiment(&m, &specs, CostId::new(0), &[], mode)).unwrap();
            let lp = &r.solution;
            if let Some(e) = &r.evaluation {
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

/// Found by `exact_pruning_and_evaluation_agree` (CI): on the unpruned product clarabel diverged to its iteration
/// limit on an infeasible problem (the spec's bound 0.183519 is above the largest probability, 0.183352, that the
/// length bound allows), while the pruned LP proved it infeasible. Both must now say infeasible, the unpruned one
/// through the diagnosis's one-constraint LPs, with the same largest probability.
#[test]
fn exact_pruning_regression_diverging_interior_point() {
    let m = random_model(14350869751341342659);
    let bound = 1.0 + 2.9109934947043055 * 10.0;
    let mut best = Vec::new();
    for mode in [PruneMode::Exact, PruneMode::None] {
        let r = plan(&m, PAPER, CostId::new(0), &[(CostId::new(1), bound)], 0.18351892975122572, mode);
        assert_eq!(r.solution.status, LpStatus::Infeasible, "{mode:?}");
        let d = r.solution.diagnosis.as_ref().unwrap();
        assert_eq!(d.violations.len(), 1, "{mode:?}: {}", d.message);
        best.push(d.violations[0].best);
    }
    assert!(best[0] < 0.18351892975122572 && close(best[0], best[1], 1e-6), "{best:?}");
}

/// Seed 95339484815574050 of `two_specs_pruned_equals_unpruned` (found in a release run): unpruned, the LP's
/// interior point left 2.6e-9 of occupation on a sink with no way to a goal (product state 5, a self-loop), and
/// a residue choice of a reached state led there, so the extracted policy was improper and its evaluation failed.
/// The policy extraction now drops such choices; both modes give the same optimum, 3.4545657 (the pruned LP's).
#[test]
fn two_specs_regression_residue_into_a_sink() {
    let m = random_model(95339484815574050);
    assert!(absorbing(&m));
    let specs = [("paper", SpecForm::Language(PAPER.into()), 0.0), ("b", SpecForm::Regex(".*B.*".into()), 0.0)];
    let mut objectives = Vec::new();
    for mode in [PruneMode::Exact, PruneMode::None] {
        let r = planner::plan(&experiment(&m, &specs, CostId::new(0), &[], mode)).unwrap();
        assert_eq!(r.solution.status, LpStatus::Optimal, "{mode:?}");
        let e = r.evaluation.as_ref().expect("an optimal plan is evaluated");
        assert!(
            close(e.costs[0], r.solution.objective, 1e-6),
            "{mode:?}: exact {} vs lp {}",
            e.costs[0],
            r.solution.objective
        );
        objectives.push(r.solution.objective);
    }
    assert!(close(objectives[0], objectives[1], 1e-6) && close(objectives[0], 3.4545657, 1e-6), "{objectives:?}");
}
