//! Chance constraints (issue 25): `P(total cost <= budget) >= p` and specs within a budget, through the budget
//! counter in the product's memory. Curves derived by hand on the detour and fork models, and brute force on
//! random models with integer costs against a counter product enumerated here, independently of the planner,
//! and solved as an LP.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use lcmdp::{CostId, Lcmdp, LcmdpBuilder, StateId};
use lp_solver::{LpProblem, LpSettings, LpStatus, ReachBound, Sense};
use planner::{Experiment, Method, ModelSource, Objective, Outcome, Spec, SpecForm};
use testkit::{CostSpec, Goals, Initial, ModelOptions};

use crate::common::close;

fn config(name: &str) -> Experiment {
    let mut exp = Experiment::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)).unwrap();
    exp.tradeoff = None; // it varies the length bound that these tests replace
    exp
}

/// configs/detour.toml (task >= 0.7) without its expected-length bound, with `P(length <= budget) >= q`.
fn detour(budget: f64, q: f64) -> Experiment {
    let mut exp = config("detour.toml");
    exp.bounds.clear();
    exp.with_chance("length", budget, q)
}

/// The value, the chance bound's dual and the exact probabilities (task, chance) of a certified plan.
fn solve(exp: &Experiment) -> (f64, f64, f64, f64) {
    let plan = planner::plan(exp).unwrap();
    assert_eq!(plan.outcome(), Outcome::Certified, "{:?}", plan.solution.diagnosis);
    let e = plan.evaluation.as_ref().unwrap();
    let k = plan.task.specs().len();
    let dual = if plan.task.chance().is_empty() { 0.0 } else { plan.solution.reach_duals[k] };
    let chance =
        if plan.task.chance().is_empty() { f64::NAN } else { e.reach_probabilities[plan.task.chance_target(0)] };
    (plan.certificate.as_ref().unwrap().objective, dual, e.reach_probabilities[0], chance)
}

/// By hand (configs/detour.toml's header): the plans short (risk 1, length 1, task no), long (5, 2, yes) and
/// safe (1.5, 4, yes), mixed with weights s, l, f. Risk = s + 5l + 1.5f = 1.5 - 0.5s + 3.5l (with f = 1 - s -
/// l); the task asks l + f >= 0.7, so s <= 0.3. With budget 2 (or 3) the chance bound asks s + l >= q: slack
/// up to q = 0.3 (s = 0.3, f = 0.7: risk 1.35, dual 0), then binding, l = q - 0.3: V(q) = 1.35 + 3.5 (q - 0.3),
/// dual 3.5, up to q = 1 (risk 3.8). With budget 4 every plan is within: V = 1.35 for every q. With budget 1
/// only short is: feasible up to q = 0.3 only.
#[test]
fn detour_chance_curve_by_hand() {
    for (budget, q, value, dual) in [
        (2.0, 0.0, 1.35, 0.0),
        (2.0, 0.2, 1.35, 0.0),
        (2.0, 0.5, 1.35 + 3.5 * 0.2, 3.5),
        (2.0, 0.9, 1.35 + 3.5 * 0.6, 3.5),
        (3.0, 0.9, 1.35 + 3.5 * 0.6, 3.5),
        (4.0, 0.9, 1.35, 0.0),
        (1.0, 0.25, 1.35, 0.0),
    ] {
        let (v, d, task, chance) = solve(&detour(budget, q));
        assert!(close(v, value, 1e-7), "budget {budget}, q {q}: value {v}, by hand {value}");
        assert!((d - dual).abs() < 1e-5, "budget {budget}, q {q}: dual {d}, by hand {dual}");
        assert!(task >= 0.7 - 1e-7 && chance >= q - 1e-7, "budget {budget}, q {q}: {task} {chance}");
    }
    // Budget 1, q > 0.3: short alone is within, and the task leaves it at most 0.3.
    let plan = planner::plan(&detour(1.0, 0.5)).unwrap();
    assert_eq!(plan.solution.status, LpStatus::Infeasible);
    // Budget 0.5 below every step: nothing is within, the counter's initial value is over.
    let plan = planner::plan(&detour(0.0, 0.1)).unwrap();
    assert_eq!(plan.solution.status, LpStatus::Infeasible);
}

/// A spec within a budget, by hand on the detour: "task and length <= 2" holds on long only, so Pr >= 0.7 asks
/// l >= 0.7: s = 0.3, l = 0.7, risk 3.8 (the spec's dual: dV/dp = 3.5 + 0.5 = 4, moving from s to l). Within 4,
/// long and safe qualify: 1.35, as without a budget. On the fork (configs/fork.toml) the task holds on the long
/// way only, of length 2: within 1 it is infeasible, within 2 it is the fork's 3.8.
#[test]
fn specs_within_a_budget_by_hand() {
    let within = |file: &str, budget: f64| {
        let mut exp = config(file);
        exp.bounds.clear();
        let s = exp.specs.remove(0);
        exp.with_spec(Spec { within: None, ..s }.within("length", budget))
    };
    let (v, _, task, _) = solve(&within("detour.toml", 2.0));
    assert!(close(v, 3.8, 1e-7) && task >= 0.7 - 1e-7, "{v} {task}");
    let (v, _, _, _) = solve(&within("detour.toml", 4.0));
    assert!(close(v, 1.35, 1e-7), "{v}");
    let (v, _, _, _) = solve(&within("fork.toml", 2.0));
    assert!(close(v, 3.8, 1e-7), "{v}");
    assert_eq!(planner::plan(&within("fork.toml", 1.0)).unwrap().solution.status, LpStatus::Infeasible);
    // The fork with P(length <= 1) >= q beside the task: short (length 1) has weight 0.3 at most.
    let mut exp = config("fork.toml");
    exp.bounds.clear();
    let (v, d, _, chance) = solve(&exp.clone().with_chance("length", 1.0, 0.25));
    assert!(close(v, 3.8, 1e-7) && d.abs() < 1e-5 && chance >= 0.25, "{v} {d} {chance}");
    assert_eq!(planner::plan(&exp.with_chance("length", 1.0, 0.35)).unwrap().solution.status, LpStatus::Infeasible);
}

/// A random absorbing model (no traps) with a random risk and an integer cost `len` in 0..=3 (zero a fifth of
/// the time), labels A-D.
fn random_model(seed: u64) -> Lcmdp {
    let options = ModelOptions {
        states: 4..=9,
        goals: Goals::Last(1..=2),
        traps: 0.0,
        choices: 1..=3,
        successors: 1..=3,
        weights: 0.1..=1.0,
        goal_share: 0.1..=0.6,
        costs: vec![
            CostSpec::new("risk", 0.0..=5.0).with_step(0.01),
            CostSpec::new("len", 0.0..=3.0).with_step(1.0).with_zero(0.2),
        ],
        initial: Initial { states: 1..=1, on_goals: false, uniform: true },
        ..ModelOptions::default()
    };
    testkit::random_model(seed, &options)
}

/// A choice of the brute-force product: its action, successors (index, probability) and costs.
type BruteChoice = (String, Vec<(usize, f64)>, Vec<f64>);

/// The counter product enumerated plainly: states (s, seen C, spent) with spent in 0..=budget or budget + 1
/// (over), no merging of the states that cannot make it; from the initial state, breadth-first. Returns the
/// product, its goal states where C was seen, and its goal states within the budget.
fn brute_product(m: &Lcmdp, len: CostId, budget: u32) -> (Lcmdp, Vec<bool>, Vec<bool>) {
    let labels = m.labels();
    let is_c =
        |s: StateId| labels.symbols()[labels.symbol(s).as_usize()].iter().any(|p| labels.props()[p.as_usize()] == "C");
    let mut id: HashMap<(usize, bool, u32), usize> = HashMap::new();
    let mut states: Vec<(usize, bool, u32)> = Vec::new();
    let s0 = m.initial()[0].0;
    let start = (s0.as_usize(), is_c(s0), 0);
    id.insert(start, 0);
    states.push(start);
    let mut rows: Vec<Vec<BruteChoice>> = Vec::new();
    let mut i = 0;
    while i < states.len() {
        let (s, c, v) = states[i];
        let sid = StateId::new(s);
        let mut choices = Vec::new();
        if !m.is_goal(sid) {
            for ch in m.choices(sid) {
                let u = m.cost(ch, len).round() as u32;
                let v2 = (v + u).min(budget + 1);
                let (ts, ps) = m.successors(ch);
                let mut succ = Vec::new();
                for (&t, &p) in ts.iter().zip(ps) {
                    let key = (t as usize, c || is_c(StateId::from_u32(t)), v2);
                    let n = states.len();
                    let j = *id.entry(key).or_insert(n);
                    if j == n {
                        states.push(key);
                    }
                    succ.push((j, p));
                }
                let costs = (0..m.cost_names().len()).map(|k| m.cost(ch, CostId::new(k))).collect();
                choices.push((m.action_name(ch).to_string(), succ, costs));
            }
        }
        rows.push(choices);
        i += 1;
    }
    let names: Vec<&str> = m.cost_names().iter().map(String::as_str).collect();
    let mut b = LcmdpBuilder::new(states.len(), &names);
    for (x, choices) in rows.iter().enumerate() {
        for (a, succ, costs) in choices {
            let succ: Vec<(StateId, f64)> = succ.iter().map(|&(t, p)| (StateId::new(t), p)).collect();
            b.add_choice(StateId::new(x), a, &succ, costs);
        }
        if m.is_goal(StateId::new(states[x].0)) {
            b.set_goal(StateId::new(x));
        }
    }
    b.set_initial(&[(StateId::new(0), 1.0)]);
    let goal = |x: usize| m.is_goal(StateId::new(states[x].0));
    let seen_c = (0..states.len()).map(|x| goal(x) && states[x].1).collect();
    let within = (0..states.len()).map(|x| goal(x) && states[x].2 <= budget).collect();
    (b.build().unwrap(), seen_c, within)
}

/// Brute force on 120 seeded random models: the planner (reachable counter product, merged out-of-budget
/// states, exact pruning, LP) against the LP over the plain counter product above, both minimising risk with
/// "visits C" at probability >= p and `P(len <= budget) >= q`: the same status and, when optimal, the same
/// value (1e-6), and the planner's answer certified with its exact chance probability >= q.
#[test]
fn chance_bounds_agree_with_a_brute_force_counter_product() {
    let mut optimal = 0;
    let mut binding = 0;
    for seed in 0..120u64 {
        let m = random_model(seed);
        if !m.labels().props().iter().any(|p| p == "C") {
            continue;
        }
        let budget = (seed % 7) as u32;
        let q = (seed * 37 % 20) as f64 / 20.0 * 0.95;
        let p = (seed * 11 % 5) as f64 / 10.0;
        let len = m.cost_id("len").unwrap();
        let mut exp = Experiment::new(ModelSource::Given(Arc::new(m.clone())), Objective::Minimize("risk".into()))
            .with_spec(Spec::new("c", SpecForm::Regex(".*C.*".into()), p))
            .with_chance("len", f64::from(budget), q);
        exp.solver.method = Method::Lp;
        exp.simulation.trajectories = 0;
        let plan = planner::plan(&exp).unwrap();
        let (bm, seen_c, within) = brute_product(&m, len, budget);
        let problem = LpProblem {
            model: &bm,
            keep_choice: None,
            objective: m.cost_id("risk").unwrap(),
            sense: Sense::Minimize,
            bounds: Vec::new(),
            reach: vec![
                ReachBound { name: "c".into(), target: &seen_c, min_probability: p },
                ReachBound { name: "chance".into(), target: &within, min_probability: q },
            ],
        };
        let brute = lp_solver::solve(&problem, &LpSettings::default()).unwrap();
        let ctx = format!(
            "seed {seed}, budget {budget}, q {q}, p {p}: planner {:?} {}, brute {:?} {}",
            plan.solution.status, plan.solution.objective, brute.status, brute.objective
        );
        let feasible = |s: LpStatus| s == LpStatus::Optimal;
        assert_eq!(feasible(plan.solution.status), feasible(brute.status), "{ctx}");
        if feasible(brute.status) {
            optimal += 1;
            assert_eq!(plan.outcome(), Outcome::Certified, "{ctx}");
            let v = plan.certificate.as_ref().unwrap().objective;
            assert!(close(v, brute.objective, 1e-6), "{ctx}");
            let e = plan.evaluation.as_ref().unwrap();
            assert!(e.reach_probabilities[plan.task.chance_target(0)] >= q - 1e-6, "{ctx}");
            binding += usize::from(plan.solution.reach_duals[1] > 1e-6);
        }
    }
    // The test must exercise both: answers, and chance bounds that bind.
    assert!(optimal >= 30 && binding >= 5, "optimal {optimal}, binding {binding}");
}

/// The product's growth with the budget on the paper's terrain (README, "Chance constraints"): the sizes of
/// the counter product of configs/paper_chance.toml at budgets 100 to 200 (and at 100 x 100 cells, budgets
/// scaled by the start-goal distance), with the build and pruning times. A measurement, printed; run with
/// `cargo test --release --test tests chance_product_sizes -- --ignored --nocapture`.
#[test]
#[ignore = "a measurement (about a minute), not a check"]
fn chance_product_sizes() {
    use std::time::Instant;
    for (size, budgets) in [((50, 51), vec![100.0, 125.0, 150.0, 175.0, 200.0]), ((100, 100), vec![150.0, 200.0])] {
        for budget in budgets {
            let mut exp = config("paper_chance.toml");
            let ratio = planner::rescale(&mut exp, size.0, size.1, true).unwrap();
            exp.chance[0].budget.budget = budget * ratio;
            let mut p = planner::Pipeline::new();
            let model = p.model(&exp).unwrap();
            let task = p.resolve(&exp, &model).unwrap();
            let t = Instant::now();
            let product = p.product(&model, &task, product::ProductMode::Reachable).unwrap();
            let built = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let pruned = p.prune(&product, &task, planner::PruneMode::Exact);
            let prune_s = t.elapsed().as_secs_f64();
            println!(
                "{} x {}: budget {:.1} ({} units): product {} states, {} choices, {} transitions ({:.2} s); {} LP variables after pruning ({:.2} s); model {} states",
                size.0,
                size.1,
                budget * ratio,
                task.counters()[0].budget_units,
                product.model().num_states(),
                product.model().num_choices(),
                product.model().num_transitions(),
                built,
                pruned.stats.variables_after,
                prune_s,
                model.model.num_states()
            );
        }
    }
}

/// The fraction of configs/paper.toml's runs (expected length <= 140) over the chance budget 150 of
/// configs/paper_chance.toml, exactly and simulated (docs/results.md). A measurement, printed; run with
/// `cargo test --release --test tests paper_length_over_150 -- --ignored --nocapture`.
#[test]
#[ignore = "a measurement, not a check"]
fn paper_length_over_150() {
    let plan = planner::plan(&config("paper.toml")).unwrap();
    let length = plan.model.model.cost_id("length").unwrap();
    let totals = plan.simulation.as_ref().map(|s| s.totals[length.as_usize()].as_slice());
    for bound in [140.0, 150.0] {
        let t = planner::tail::tail(&plan.product, plan.policy().unwrap(), length, "length", bound, totals);
        println!("paper.toml: P(length > {bound}) exactly {:?}, simulated {:?}", t.exceeds, t.simulated_exceeds);
    }
}
