//! Test helpers shared by the modules (random models and policies, a dense reference evaluation) and the
//! tests that tie evaluation and simulation together through a product.

use automaton::Dfa;
use lcmdp::{ChoiceId, Lcmdp, LcmdpBuilder, Policy, StateId};
use product::{Product, ProductMode, SpecAutomaton};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::{Error, SimConfig, SimResult, Summary, evaluate, simulate, within};

/// The paper's specification in its formal-language notation (`+` is union).
const PAPER_SPEC: &str = "(A+B+C)*D(D+C)*";

/// A random valid model from the shared generator ([`testkit::random_model`] with its default options): 4..=`max_states`
/// states, about 30% of them goals (anywhere in the numbering), 1..=3 choices per transient state with 1..=4
/// random successors, costs `risk` in [0, 3] and `length` in [0.5, 1.5], region letters A..D (each used at
/// least once, so every spec over ABCD parses), and one or two initial states (the first one transient, the
/// second anywhere). The FIRST choice of every transient state moves to a goal with probability at least 1/3,
/// so every state can reach a goal and a policy that always gives the first choice positive weight is proper.
pub(crate) fn random_model(seed: u64, max_states: usize) -> Lcmdp {
    testkit::random_model(seed, &testkit::ModelOptions { states: 4..=max_states.max(4), ..Default::default() })
}

/// A random stationary policy: every choice is used with probability 0.6 (with a random weight), at least
/// one per transient state. Such a policy may be improper (it can pick only choices that loop).
pub(crate) fn random_policy(m: &Lcmdp, seed: u64) -> Policy {
    random_policy_with(m, seed, false)
}

/// A random policy that always gives the first choice of a state a positive weight: proper on
/// [`random_model`]s and on their products (a product choice copies the model choice of the same offset).
pub(crate) fn random_proper_policy(m: &Lcmdp, seed: u64) -> Policy {
    random_policy_with(m, seed, true)
}

fn random_policy_with(m: &Lcmdp, seed: u64, keep_first: bool) -> Policy {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let lists: Vec<Vec<(ChoiceId, f64)>> = (0..m.num_states())
        .map(|s| {
            let range = m.choice_range(StateId::new(s));
            let mut list: Vec<(ChoiceId, f64)> = Vec::new();
            for c in range.clone() {
                if (keep_first && c == range.start) || rng.random_bool(0.6) {
                    list.push((ChoiceId::new(c), rng.random_range(0.1..1.0)));
                }
            }
            if list.is_empty() && !range.is_empty() {
                list.push((ChoiceId::new(rng.random_range(range)), 1.0));
            }
            list
        })
        .collect();
    Policy::from_lists(m, &lists).expect("random policies are valid")
}

/// The reference result of [`dense_evaluate`].
pub(crate) struct DenseEvaluation {
    pub costs: Vec<f64>,
    pub reach_probabilities: Vec<f64>,
    pub state_occupation: Vec<f64>,
}

/// An independent evaluation for small models: reachability by fixed-point sweeps over a dense matrix,
/// `(I - P)^T y = beta` by Gaussian elimination with partial pivoting, reach probabilities summed from the
/// goal states' inflow. `Err` lists the states reachable under the policy that cannot reach a goal.
pub(crate) fn dense_evaluate(m: &Lcmdp, pi: &Policy, targets: &[&[bool]]) -> Result<DenseEvaluation, Vec<u32>> {
    let n = m.num_states();
    let mut p = vec![vec![0.0; n]; n];
    let mut cost = vec![vec![0.0; m.cost_names().len()]; n];
    for (s, row) in p.iter_mut().enumerate() {
        for (c, w) in pi.entries(StateId::new(s)) {
            let (ts, ps) = m.successors(c);
            for (&t, &q) in ts.iter().zip(ps) {
                row[t as usize] += w * q;
            }
            for (k, ck) in cost[s].iter_mut().enumerate() {
                *ck += w * m.cost(c, lcmdp::CostId::new(k));
            }
        }
    }
    let goal = |s: usize| m.is_goal(StateId::new(s));
    let mut reach = vec![false; n];
    for &(s, _) in m.initial() {
        reach[s.as_usize()] = true;
    }
    let mut can = (0..n).map(goal).collect::<Vec<bool>>();
    loop {
        let mut changed = false;
        for s in 0..n {
            for t in 0..n {
                if p[s][t] > 0.0 {
                    if reach[s] && !reach[t] {
                        reach[t] = true;
                        changed = true;
                    }
                    if can[t] && !can[s] {
                        can[s] = true;
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
    let stuck: Vec<u32> = (0..n).filter(|&s| reach[s] && !goal(s) && !can[s]).map(|s| s as u32).collect();
    if !stuck.is_empty() {
        return Err(stuck);
    }
    let tr: Vec<usize> = (0..n).filter(|&s| reach[s] && !goal(s)).collect();
    let k = tr.len();
    // Augmented matrix [A | b], A[i][j] = delta_ij - P(tr[j] -> tr[i]).
    let mut a = vec![vec![0.0; k + 1]; k];
    for i in 0..k {
        for j in 0..k {
            a[i][j] = f64::from(u8::from(i == j)) - p[tr[j]][tr[i]];
        }
        a[i][k] = m.initial().iter().filter(|(s, _)| s.as_usize() == tr[i]).map(|&(_, w)| w).sum();
    }
    for col in 0..k {
        let piv = (col..k).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs())).unwrap();
        a.swap(col, piv);
        let pivot_row = a[col].clone();
        for (r, row) in a.iter_mut().enumerate() {
            if r != col {
                let f = row[col] / pivot_row[col];
                for (x, &pv) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                    *x -= f * pv;
                }
            }
        }
    }
    let mut occ = vec![0.0; n];
    for i in 0..k {
        occ[tr[i]] = a[i][k] / a[i][i];
    }
    for &(s, w) in m.initial() {
        if goal(s.as_usize()) {
            occ[s.as_usize()] += w;
        }
    }
    for &s in &tr {
        for t in (0..n).filter(|&t| goal(t)) {
            occ[t] += occ[s] * p[s][t];
        }
    }
    let costs = (0..m.cost_names().len()).map(|c| tr.iter().map(|&s| occ[s] * cost[s][c]).sum()).collect();
    let reach_probabilities = targets.iter().map(|mask| (0..n).filter(|&t| mask[t]).map(|t| occ[t]).sum()).collect();
    Ok(DenseEvaluation { costs, reach_probabilities, state_occupation: occ })
}

/// The paper's DFA over the model's region letters and the reachable product.
pub(crate) fn paper_product(m: &Lcmdp) -> (Dfa, Product) {
    let dfa = Dfa::from_language(PAPER_SPEC, &m.labels().region_letters().unwrap()).unwrap();
    let p = Product::build(m, &[SpecAutomaton::new(&dfa, m).unwrap()], ProductMode::Reachable).unwrap();
    (dfa, p)
}

/// `s0` (A) retries with probability 0.2, else moves to `s1` (D, 0.3) or `s2` (B, 0.5); `s1` ends in `s3`
/// (goal, C) or `s4` (goal, B) with 0.5 each; `s2` ends in `s3` (0.4) or `s5` (goal, D, 0.6).
fn paper_example() -> Lcmdp {
    let mut b = LcmdpBuilder::new(6, &["length"]);
    b.add_choice(
        StateId::new(0),
        "go",
        &[(StateId::new(0), 0.2), (StateId::new(1), 0.3), (StateId::new(2), 0.5)],
        &[1.0],
    );
    b.add_choice(StateId::new(1), "go", &[(StateId::new(3), 0.5), (StateId::new(4), 0.5)], &[1.0]);
    b.add_choice(StateId::new(2), "go", &[(StateId::new(3), 0.4), (StateId::new(5), 0.6)], &[1.0]);
    for g in [3, 4, 5] {
        b.set_goal(StateId::from_u32(g));
    }
    b.set_initial(&[(StateId::new(0), 1.0)]);
    for (s, l) in [(0, "A"), (1, "D"), (2, "B"), (3, "C"), (4, "B"), (5, "D")] {
        b.add_label(StateId::from_u32(s), l);
    }
    b.build().unwrap()
}

/// Whether `x` is within `z` standard errors of `want`, with a floor for (near-)deterministic quantities.
fn near(x: f64, want: f64, se: f64, z: f64) -> bool {
    (x - want).abs() <= z * se + 1e-9 * (1.0 + want.abs())
}

#[test]
fn paper_spec_satisfaction_matches_the_exact_reach_probability() {
    let m = paper_example();
    let (_, p) = paper_product(&m);
    // s3 is reached with the DFA in q1 (word A..A D C: accepted) and in q0 (A..A B C: no D yet), so the
    // product has two copies of it: 6 + 1 states.
    assert_eq!(p.model().num_states(), 7);
    let pi = Policy::toward_goal(p.model(), None);
    let exact = evaluate(p.model(), &pi, &[p.accepting(0)]).unwrap();
    // By hand: s0 leaves after a geometric number of tries with mean 1/0.8, to s1 w.p. 0.3/0.8 = 0.375 and to
    // s2 w.p. 0.625. Accepted words end A^k D C (0.375 * 0.5) or A^k B D (0.625 * 0.6): 0.5625 in all.
    // Steps: 1/0.8 + 1 = 2.25.
    assert!((exact.reach_probabilities[0] - 0.5625).abs() < 1e-12, "{exact:?}");
    assert!((exact.costs[0] - 2.25).abs() < 1e-12);
    for seed in [1, 2, 3] {
        let sim = simulate(&m, &p, &pi, &SimConfig { trajectories: 20_000, seed, ..Default::default() }).unwrap();
        assert_eq!((sim.goal_reached, sim.truncated, sim.off_policy), (20_000, 0, 0));
        // For these fixed seeds the 95% intervals cover the exact values (a deterministic check: a fixed seed
        // gives the same draws on every run and thread count).
        assert!(within(0.5625, sim.satisfaction[0].ci95), "seed {seed}: {:?}", sim.satisfaction);
        assert!(within(2.25, sim.costs[0].ci95), "seed {seed}: {:?}", sim.costs);
        assert!(within(2.25, sim.steps.ci95));
        // And the count itself is within 4.5 standard errors sqrt(p(1-p)/n) = 0.0035 of 0.5625.
        assert!(near(sim.satisfied[0] as f64 / 20_000.0, 0.5625, (0.5625f64 * 0.4375 / 20_000.0).sqrt(), 4.5));
    }
}

#[test]
fn the_monitor_reads_the_initial_and_the_goal_label() {
    // A one-step chain D -> goal(A): the word is "D A", rejected (A after D). If the simulator forgot the
    // initial label the word would be "A" (rejected too), so also check "D D" (accepted) and "A D" (accepted):
    // exactly the words whose letters are all read give these counts.
    for (l0, l1, accepted) in [("D", "A", false), ("D", "D", true), ("A", "D", true), ("A", "A", false)] {
        let mut b = LcmdpBuilder::new(6, &["length"]);
        b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
        b.add_choice(StateId::new(2), "go", &[(StateId::new(3), 1.0)], &[1.0]);
        b.add_choice(StateId::new(4), "go", &[(StateId::new(5), 1.0)], &[1.0]);
        b.set_goal(StateId::new(1))
            .set_goal(StateId::new(3))
            .set_goal(StateId::new(5))
            .set_initial(&[(StateId::new(0), 1.0)]);
        // States 2..5 (unreachable) only bring all four letters into the alphabet.
        for (s, l) in [(0, l0), (1, l1), (2, "A"), (3, "B"), (4, "C"), (5, "D")] {
            b.add_label(StateId::from_u32(s), l);
        }
        let m = b.build().unwrap();
        let (_, p) = paper_product(&m);
        let pi = Policy::toward_goal(p.model(), None);
        let sim = simulate(&m, &p, &pi, &SimConfig { trajectories: 10, ..Default::default() }).unwrap();
        assert_eq!(sim.satisfied[0], if accepted { 10 } else { 0 }, "word {l0}{l1}");
    }
}

proptest! {
    // A FIXED proptest seed: the cases, and with them the simulation seeds, are the same on every run, so the
    // statistical checks below are deterministic (never flaky). With 4000+ trajectories the means are close
    // to normal; we accept 4.5 standard errors, not 1.96: a two-sided 4.5-sigma miss has probability 7e-6, so
    // over 24 cases x 4 checks the chance that some honest comparison fails for a fresh seed is below 1e-3,
    // while a bug in the product, the monitor or the sampler shifts means by far more.
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: RngSeed::Fixed(0x5EED_CAFE),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn simulation_agrees_with_exact_evaluation_on_random_models(seed in any::<u64>()) {
        let m = random_model(seed, 9);
        let (_, p) = paper_product(&m);
        let pi = random_proper_policy(p.model(), seed.rotate_left(17));
        let exact = evaluate(p.model(), &pi, &[p.accepting(0)]).unwrap();
        let n = 4000;
        let sim = simulate(&m, &p, &pi, &SimConfig { trajectories: n, seed, ..Default::default() }).unwrap();
        prop_assert_eq!((sim.goal_reached, sim.truncated, sim.off_policy), (n, 0, 0));
        for (k, (s, want)) in sim.costs.iter().zip(&exact.costs).enumerate() {
            prop_assert!(near(s.mean, *want, s.std_error(), 4.5), "cost {}: {:?} vs exact {} on {:?}", k, s, want, m);
        }
        prop_assert!(near(sim.steps.mean, exact.expected_steps(p.model()), sim.steps.std_error(), 4.5));
        let want = exact.reach_probabilities[0];
        let se = (want * (1.0 - want) / n as f64).sqrt();
        prop_assert!(near(sim.satisfaction[0].p, want, se, 4.5), "satisfaction {:?} vs exact {} on {:?}", sim.satisfaction, want, m);
    }
}

/// Counts, statistics, paths and total steps of a result.
type Fingerprint = (usize, usize, Vec<usize>, usize, usize, Vec<Summary>, Summary, Vec<Vec<StateId>>, u64);

/// The fields of a result that must not depend on the thread count (everything but the timings).
fn fingerprint(r: &SimResult) -> Fingerprint {
    (
        r.trajectories,
        r.goal_reached,
        r.satisfied.clone(),
        r.truncated,
        r.off_policy,
        r.costs.clone(),
        r.steps,
        r.paths.clone(),
        r.total_steps,
    )
}

#[test]
fn same_seed_same_result_on_one_or_two_threads() {
    let m = grid(8, 8);
    let (_, p) = paper_product(&m);
    let pi = random_policy(p.model(), 43); // every policy is proper on a grid with slips
    let cfg = SimConfig { trajectories: 3001, seed: 99, max_steps: 1000, keep_paths: 3 };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| simulate(&m, &p, &pi, &cfg).unwrap())
    };
    let (one, two) = (run(1), run(2));
    // Bitwise equality, floats included: statistics are merged in a fixed block order.
    assert_eq!(fingerprint(&one), fingerprint(&two));
    assert_eq!(one.paths.len(), 3);
    // A different seed gives different draws.
    let other = simulate(&m, &p, &pi, &SimConfig { seed: 100, ..cfg }).unwrap();
    assert_ne!(fingerprint(&one), fingerprint(&other));
}

#[test]
fn kept_paths_follow_the_model() {
    let m = paper_example();
    let (_, p) = paper_product(&m);
    let pi = Policy::toward_goal(p.model(), None);
    let sim =
        simulate(&m, &p, &pi, &SimConfig { trajectories: 100, seed: 5, keep_paths: 10, ..Default::default() }).unwrap();
    assert_eq!(sim.paths.len(), 10);
    for path in &sim.paths {
        assert_eq!(path[0], StateId::new(0));
        assert!(m.is_goal(*path.last().unwrap()));
        for w in path.windows(2) {
            let (ts, _) = m.successors(ChoiceId::new(m.choice_range(w[0]).start));
            assert!(ts.contains(&w[1].as_u32()), "{path:?}");
        }
    }
}

#[test]
fn step_cap_truncates() {
    // Retry with probability 1/2: with a cap of one step, a trajectory is truncated iff its first step
    // retries, probability 1/2; 4000 runs give 2000 +- 4.5 * sqrt(4000 / 4) = 2000 +- 142.
    let mut b = LcmdpBuilder::new(3, &["length"]);
    b.add_choice(StateId::new(0), "retry", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[1.0]);
    b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
    b.add_choice(StateId::new(2), "go", &[(StateId::new(1), 1.0)], &[1.0]);
    for (s, l) in [(0, "A"), (1, "D"), (2, "B")] {
        b.add_label(StateId::from_u32(s), l);
    }
    let m = b.build().unwrap();
    let dfa = Dfa::from_regex("A*D", &m.labels().region_letters().unwrap()).unwrap();
    let p = Product::build(&m, &[SpecAutomaton::new(&dfa, &m).unwrap()], ProductMode::Reachable).unwrap();
    let pi = Policy::toward_goal(p.model(), None);
    let sim = simulate(&m, &p, &pi, &SimConfig { trajectories: 4000, seed: 3, max_steps: 1, keep_paths: 0 }).unwrap();
    assert!((sim.truncated as f64 - 2000.0).abs() <= 142.0, "{sim:?}");
    assert_eq!(sim.truncated + sim.goal_reached, 4000);
    assert_eq!(sim.satisfied[0], sim.goal_reached);
    assert_eq!(sim.total_steps, 4000); // every trajectory takes exactly one step
    let none = simulate(&m, &p, &pi, &SimConfig { trajectories: 10, seed: 3, max_steps: 0, keep_paths: 0 }).unwrap();
    assert_eq!((none.truncated, none.total_steps, none.steps.mean), (10, 0, 0.0));
}

#[test]
fn leaving_the_product_counts_as_off_policy() {
    // The product is built from s0 only: s0 (A) -> s1 (D) -> goal s2 (D); s3 (B) -> s1 is unreachable and has
    // no product state. Simulating a model that starts at s3 with probability 1/2 sends half the runs off.
    let build = |initial: &[(StateId, f64)]| {
        let mut b = LcmdpBuilder::new(5, &["length"]);
        b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
        b.add_choice(StateId::new(1), "go", &[(StateId::new(2), 1.0)], &[1.0]);
        b.add_choice(StateId::new(3), "go", &[(StateId::new(1), 1.0)], &[1.0]);
        b.add_choice(StateId::new(4), "go", &[(StateId::new(2), 1.0)], &[1.0]);
        b.set_goal(StateId::new(2)).set_initial(initial);
        // State 4 (C, unreachable) completes the alphabet.
        for (s, l) in [(0, "A"), (1, "D"), (2, "D"), (3, "B"), (4, "C")] {
            b.add_label(StateId::from_u32(s), l);
        }
        b.build().unwrap()
    };
    let planned = build(&[(StateId::new(0), 1.0)]);
    let (_, p) = paper_product(&planned);
    let pi = Policy::toward_goal(p.model(), None);
    let moved = build(&[(StateId::new(0), 0.5), (StateId::new(3), 0.5)]);
    let sim = simulate(&moved, &p, &pi, &SimConfig { trajectories: 4000, seed: 8, ..Default::default() }).unwrap();
    // Binomial(4000, 1/2): 2000 +- 4.5 * sqrt(1000) = 2000 +- 142.
    assert!((sim.off_policy as f64 - 2000.0).abs() <= 142.0, "{sim:?}");
    assert_eq!(sim.off_policy + sim.goal_reached, 4000);
    assert_eq!(sim.satisfied[0], sim.goal_reached); // A D D is accepted
}

#[test]
fn simulation_input_errors() {
    let m = paper_example();
    let (_, p) = paper_product(&m);
    let pi = Policy::toward_goal(p.model(), None);
    let cfg = SimConfig { trajectories: 0, ..Default::default() };
    let err = simulate(&m, &p, &pi, &cfg).unwrap_err();
    assert!(matches!(err, Error::Config { .. }) && err.to_string().contains("trajectories is 0"), "{err}");
    // A policy on the model instead of the product: sizes differ (6 vs 7 states).
    let err = simulate(&m, &p, &Policy::toward_goal(&m, None), &SimConfig::default()).unwrap_err();
    assert_eq!(err, Error::PolicyStates { policy: 6, model: 7 });
    // A product of another model (two label symbols instead of four).
    let mut b = LcmdpBuilder::new(2, &["length"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
    b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
    b.add_label(StateId::new(0), "A").add_label(StateId::new(1), "D");
    let other = b.build().unwrap();
    let err = simulate(&other, &p, &pi, &SimConfig::default()).unwrap_err();
    assert!(matches!(err, Error::ProductMismatch(_)), "{err}");
}

/// The quadrant-labelled slip grid of [`testkit::quadrant_grid`]: four moves that succeed with probability 0.9,
/// A top left, B top right, C bottom right, D bottom left, start top right, goal bottom left.
pub(crate) fn grid(w: usize, h: usize) -> Lcmdp {
    testkit::quadrant_grid(w, h)
}

#[test]
fn grid_simulation_agrees_with_exact_evaluation() {
    let m = grid(12, 10);
    let (_, p) = paper_product(&m);
    let pi = Policy::toward_goal(p.model(), None);
    let exact = evaluate(p.model(), &pi, &[p.accepting(0)]).unwrap();
    assert!((exact.absorption_probability - 1.0).abs() < 1e-9 && exact.residual < 1e-9, "{exact:?}");
    let sim = simulate(&m, &p, &pi, &SimConfig { trajectories: 4000, seed: 11, ..Default::default() }).unwrap();
    assert_eq!(sim.off_policy + sim.truncated, 0);
    // 4.5 standard errors, as in the property test.
    assert!(near(sim.costs[1].mean, exact.costs[1], sim.costs[1].std_error(), 4.5), "{sim:?} vs {exact:?}");
    let want = exact.reach_probabilities[0];
    assert!(near(sim.satisfaction[0].p, want, (want * (1.0 - want) / 4000.0).sqrt(), 4.5));
}
