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
    brute_product_with(m, len, budget, &|v| v.round() as u32)
}

/// [`brute_product`] with the units of a cost value given by `units`.
fn brute_product_with(
    m: &Lcmdp,
    len: CostId,
    budget: u32,
    units: &dyn Fn(f64) -> u32,
) -> (Lcmdp, Vec<bool>, Vec<bool>) {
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
                let u = units(m.cost(ch, len)).min(budget + 1);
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

/// The policy of a chance run is written, read back and run (issue 25, "The policy"): on seeded random models
/// with a chance bound and a spec read within a second budget, the policy file (version 3) carries both
/// counters; loaded from disk, the controller evaluates on the product to the plan's own evaluation (costs, the
/// spec, both targets, 1e-9); and run step by step, at every goal it says "within" exactly when the cost summed
/// along the trajectory by this test is within the budget (the counter's merging of out-of-budget values into
/// *over* must never change that), and the spec holds exactly when C was seen and the total is within its
/// budget. The plans file of a decomposition run is checked the same way (its mixture's exact value).
#[test]
fn chance_policies_are_written_loaded_and_run() {
    use planner::controller::{Controller, MixtureController};
    use rand::{Rng, SeedableRng};
    let (mut checked, mut mixtures) = (0, 0);
    for seed in 0..60u64 {
        let m = random_model(seed);
        if !m.labels().props().iter().any(|p| p == "C") {
            continue;
        }
        let budget = 1 + (seed % 5) as u32;
        let len = m.cost_id("len").unwrap();
        let spec = Spec::new("c", SpecForm::Regex(".*C.*".into()), 0.1).within("len", f64::from(budget + 2));
        let mut exp = Experiment::new(ModelSource::Given(Arc::new(m.clone())), Objective::Minimize("risk".into()))
            .with_spec(spec)
            .with_chance("len", f64::from(budget), 0.2);
        exp.solver.method = if seed % 2 == 0 { Method::Lp } else { Method::Decomposition };
        exp.simulation.trajectories = 0;
        let plan = planner::plan(&exp).unwrap();
        if plan.outcome() != Outcome::Certified {
            continue;
        }
        let ctx = format!("seed {seed}, budget {budget}");
        let file = plan.policy_file().unwrap();
        assert_eq!(file.version, 3, "{ctx}");
        assert_eq!(file.counters.len(), 2, "{ctx}: the chance bound's counter and the spec's");
        let chance_counter = plan.task.chance()[0].counter;
        let spec_counter = 1 - chance_counter;
        assert_eq!(file.specs[0].within, Some(spec_counter as u32), "{ctx}");
        let path = std::env::temp_dir().join(format!("lcmdp-chance-policy-{}-{seed}.json", std::process::id()));
        std::fs::write(&path, serde_json::to_string(&file).unwrap()).unwrap();
        let loaded = Controller::load(&path, &m).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(loaded.counters(), file.counters.as_slice(), "{ctx}");
        let ours = plan.evaluation.as_ref().unwrap();
        let theirs = loaded.evaluate(&plan.product, &plan.task).unwrap();
        for (a, b) in
            ours.costs.iter().zip(&theirs.costs).chain(ours.reach_probabilities.iter().zip(&theirs.reach_probabilities))
        {
            assert!((a - b).abs() < 1e-9, "{ctx}: plan {ours:?}, controller {theirs:?}");
        }
        // Step by step, with the totals summed here.
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
        let is_c = |s: StateId| {
            m.labels().symbols()[m.labels().symbol(s).as_usize()]
                .iter()
                .any(|p| m.labels().props()[p.as_usize()] == "C")
        };
        for _ in 0..300 {
            let mut state = m.initial()[0].0;
            let mut memory = loaded.start(state);
            let (mut total, mut seen) = (0.0, is_c(state));
            while let Some(a) = loaded.act(state, &memory, &mut rng) {
                total += m.cost(a.choice, len);
                let (ts, ps) = m.successors(a.choice);
                let u: f64 = rng.random();
                let mut acc = 0.0;
                let k = ps
                    .iter()
                    .position(|p| {
                        acc += p;
                        u < acc
                    })
                    .unwrap_or(ps.len() - 1);
                state = StateId::from_u32(ts[k]);
                seen |= is_c(state);
                loaded.observe(a.choice, state, &mut memory);
            }
            assert!(m.is_goal(state), "{ctx}: the controller stopped off a goal");
            let (chance, spec) = (loaded.within(&memory, chance_counter), loaded.within(&memory, spec_counter));
            assert_eq!(chance, total <= f64::from(budget), "{ctx}: total {total}, memory {memory:?}");
            assert_eq!(spec, total <= f64::from(budget + 2), "{ctx}: total {total}, memory {memory:?}");
            assert_eq!(loaded.accepting(&memory, 0), seen && total <= f64::from(budget + 2), "{ctx}");
        }
        if let Some(plans) = plan.plans_file() {
            assert_eq!(plans.version, 3, "{ctx}");
            let mix = MixtureController::new(&plans, &m).unwrap();
            let mut value = [0.0; 3];
            for (w, c) in mix.plans() {
                let e = c.evaluate(&plan.product, &plan.task).unwrap();
                value[0] += w * e.costs[m.cost_id("risk").unwrap().as_usize()];
                value[1] += w * e.reach_probabilities[0];
                value[2] += w * e.reach_probabilities[plan.task.chance_target(0)];
            }
            let chance = ours.reach_probabilities[plan.task.chance_target(0)];
            let want = [ours.costs[m.cost_id("risk").unwrap().as_usize()], ours.reach_probabilities[0], chance];
            for (a, b) in value.iter().zip(want) {
                assert!((a - b).abs() < 1e-7, "{ctx}: mixture {value:?}, policy {want:?}");
            }
            mixtures += 1;
        }
        // A counter that is not the model's is refused, naming it.
        let mut bad = file.clone();
        bad.counters[0].to_goal[0] = bad.counters[0].to_goal[0].wrapping_add(1);
        let e = Controller::new(bad, &m).unwrap_err().to_string();
        assert!(e.contains("counters[0].to_goal") && e.contains("entry 0"), "{ctx}: {e}");
        let mut old = file.clone();
        old.version = 2;
        let e = Controller::new(old, &m).unwrap_err().to_string();
        assert!(e.contains("counters") && e.contains("version 3 adds them"), "{ctx}: {e}");
        checked += 1;
    }
    assert!(checked >= 10 && mixtures >= 3, "checked {checked}, mixtures {mixtures}");
}

/// `lcmdp run` on a chance experiment writes the policy (version 3, with its counter), `lcmdp replay` reads it
/// back and prints the chance bound's exact probability, and `--export-induced` labels the goal states within
/// the budget `within_<name>`: on configs/detour.toml with `P(length <= 2) >= 0.5` in place of its length
/// bound the optimum is by hand (see `detour_chance_curve_by_hand`) risk 1.35 + 3.5 * 0.2 = 2.05 with the
/// bound binding at 0.5 (short and long, the ways of length at most 2, get weights 0.3 and 0.2); in the
/// induced chain only goal states carry the label.
#[test]
fn chance_runs_write_their_policy_and_replay_it() {
    use std::process::Command;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("lcmdp-chance-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let detour = std::fs::read_to_string(root.join("configs/detour.toml")).unwrap();
    let drn = root.join("configs/models/detour.drn");
    let toml = detour.replace("models/detour.drn", &drn.display().to_string()).replace(
        "[[bound]]\ncost = \"length\"\nmax = 1.9",
        "[[chance]]\ncost = \"length\"\nbudget = 2\nmin_probability = 0.5",
    );
    let toml = toml.split("[tradeoff]").next().unwrap().to_string();
    assert!(toml.contains("[[chance]]"), "the detour's length bound is where this test expects it");
    let exp = dir.join("detour_chance.toml");
    std::fs::write(&exp, toml).unwrap();
    let out = dir.join("run");
    let bin = env!("CARGO_BIN_EXE_lcmdp");
    let o = Command::new(bin).arg("run").arg(&exp).arg("--out").arg(&out).arg("--export-induced").output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("policy: ") && stdout.contains("policy.json"), "{stdout}");
    let policy: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("policy.json")).unwrap()).unwrap();
    assert_eq!(policy["version"], 3);
    assert_eq!(policy["counters"][0]["name"], "length<=2");
    let o = Command::new(bin).arg("replay").arg(&exp).arg(out.join("policy.json")).output().unwrap();
    let replay = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{replay}{}", String::from_utf8_lossy(&o.stderr));
    assert!(replay.contains("exact P(length<=2) 0.500000"), "{replay}");
    assert!(replay.contains("risk: exact 2.050000"), "{replay}");
    // The induced chain: the goal states within the budget carry the label, the others do not.
    let drn = std::fs::read_to_string(out.join("induced.drn")).unwrap();
    let states: Vec<&str> = drn.lines().filter(|l| l.starts_with("state ")).collect();
    let within = states.iter().filter(|l| l.contains(" within_length_le_2")).count();
    assert!(within >= 1 && states.iter().all(|l| !l.contains("within_") || l.ends_with(" goal")), "{drn}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Rounding (issue 25): a chance bound on the real-valued risk with `resolution = 0.5` counts each step's risk
/// rounded up (the guarantee holds); the report's rounding bound is the optimum with the risks rounded down.
/// On seeded random models: that relaxation's value equals the LP over a plain counter product enumerated here
/// with `floor(risk / 0.5)` units (1e-6), the sandwich holds (bound <= objective), and a resolution that makes
/// every risk exact (0.01, the models' step) reports no rounding.
#[test]
fn the_rounding_gap_is_the_rounded_down_optimum() {
    let (mut checked, mut positive) = (0, 0);
    for seed in 0..80u64 {
        let m = random_model(seed);
        let risk = m.cost_id("risk").unwrap();
        let budget = 2.0 + (seed % 5) as f64;
        let q = 0.3 + (seed % 4) as f64 * 0.15;
        let build = |resolution: f64| {
            let mut exp = Experiment::new(ModelSource::Given(Arc::new(m.clone())), Objective::Minimize("len".into()))
                .with_spec(Spec::new("any", SpecForm::Regex(".*".into()), 0.0))
                .with_chance("risk", budget, q);
            exp.chance[0].budget.resolution = Some(resolution);
            exp.solver.method = Method::Lp;
            exp.simulation.trajectories = 0;
            exp
        };
        let plan = planner::plan(&build(0.5)).unwrap();
        let Some(r) = &plan.rounding else {
            assert!(plan.certificate.is_none_or(|c| !c.certified) || plan.task.counters()[0].rounded_choices == 0);
            continue;
        };
        let ctx = format!("seed {seed}, budget {budget}, q {q}: {r:?}");
        let (bm, _, within) = brute_product_with(&m, risk, (budget / 0.5) as u32, &|v| (v / 0.5 + 1e-9).floor() as u32);
        let problem = LpProblem {
            model: &bm,
            keep_choice: None,
            objective: m.cost_id("len").unwrap(),
            sense: Sense::Minimize,
            bounds: Vec::new(),
            reach: vec![ReachBound { name: "chance".into(), target: &within, min_probability: q }],
        };
        let brute = lp_solver::solve(&problem, &LpSettings::default()).unwrap();
        assert_eq!(brute.status, LpStatus::Optimal, "{ctx}");
        let objective = plan.certificate.as_ref().unwrap().objective;
        assert!(close(r.rounded_down_objective.unwrap(), brute.objective, 1e-6), "{ctx}: brute {}", brute.objective);
        let bound = r.bound.unwrap();
        assert!(bound <= objective + 1e-7 && bound <= brute.objective + 1e-6, "{ctx}: objective {objective}");
        assert!((r.gap.unwrap() - (objective - bound).max(0.0)).abs() < 1e-12, "{ctx}");
        positive += usize::from(r.gap.unwrap() > 1e-4);
        checked += 1;
        assert!(planner::plan(&build(0.01)).unwrap().rounding.is_none(), "{ctx}: 0.01 is exact");
    }
    assert!(checked >= 20 && positive >= 3, "checked {checked}, with a positive gap {positive}");
}

/// The trade-off curves of a chance bound, by hand on the detour (see [`detour_chance_curve_by_hand`] for the
/// plans). Its probability at budget 2: V(q) = 1.35 up to q = 0.3, then 1.35 + 3.5 (q - 0.3) up to q = 1 (3.8, a
/// sure chance bound: the safe way goes over budget and is pruned, short and long stay): one breakpoint at 0.3
/// with slopes 0 and 3.5. Its budget at q = 0.9: below 2 nothing but short (which the task caps at 0.3) is
/// within, infeasible; on [2, 4) short and long are: s + l >= 0.9 leaves f <= 0.1, so f = 0.1, l = 0.6, s =
/// 0.3, risk 0.3 + 3 + 0.15 = 3.45; from 4 on every plan is: 1.35. A staircase with one jump, of -2.1 at 4.
#[test]
fn chance_tradeoffs_by_hand() {
    use planner::tradeoff::{self, Parameter};
    let exp = detour(2.0, 0.9);
    let name = exp.chance[0].name.clone();
    let q = Parameter::parse(&format!("chance.{name}.min_probability")).unwrap();
    let c = tradeoff::curve(&exp, &q, 0.0, 1.0, &planner::Silent, &mut |_| {}).unwrap();
    assert!(!c.steps && c.breakpoints.len() == 1, "{c:#?}");
    let b = &c.breakpoints[0];
    assert!(close(b.x, 0.3, 1e-6) && b.left_slope.abs() < 1e-6 && close(b.right_slope, 3.5, 1e-6), "{b:?}");
    for (x, v) in [(0.0, 1.35), (0.3, 1.35), (0.5, 2.05), (0.9, 3.45), (1.0, 3.8)] {
        let got = c.value_at(x).unwrap();
        assert!(close(got, v, 1e-6), "V({x}) = {got}, by hand {v}");
    }
    assert!(c.warnings.is_empty() && c.unsolved.is_empty(), "{:?}", c.warnings);

    let budget = Parameter::parse(&format!("chance.{name}.budget")).unwrap();
    let c = tradeoff::curve(&exp, &budget, 0.0, 6.0, &planner::Silent, &mut |_| {}).unwrap();
    assert!(c.steps, "{c:#?}");
    assert_eq!(c.infeasible.len(), 1, "{:?}", c.infeasible);
    assert!(c.infeasible[0] == [0.0, 2.0] && c.boundary.as_ref().is_some_and(|b| b.at == 2.0), "{c:#?}");
    assert_eq!(c.breakpoints.len(), 1, "{:?}", c.breakpoints);
    let b = &c.breakpoints[0];
    assert!(b.x == 4.0 && close(b.value, 1.35, 1e-7) && close(b.jump.unwrap(), -2.1, 1e-7), "{b:?}");
    for (x, v) in [(2.0, Some(3.45)), (3.99, Some(3.45)), (4.0, Some(1.35)), (6.0, Some(1.35)), (1.5, None)] {
        let got = c.value_at(x);
        assert_eq!(got.is_some(), v.is_some(), "V({x}) = {got:?}, by hand {v:?}");
        if let (Some(g), Some(v)) = (got, v) {
            assert!(close(g, v, 1e-7), "V({x}) = {g}, by hand {v}");
        }
    }
    // Bisection over the units 0..=6: the ends, 3, then 1 and 2 (the boundary), 4 and 5 are one value with 6
    // only when 4 is solved: at most 7 solves, fewer than one per unit when the ends of a stretch agree.
    assert!(c.stats.solves <= 7, "{}", c.stats.solves);
    assert!(close(c.base_value.unwrap(), 3.45, 1e-7));
}

/// A chance bound at probability 1 is decided on the graph, as a sure spec: by hand on the detour (above), at
/// budget 2 short and long are within and the task's 0.7 goes to long: risk 0.3 + 3.5 = 3.8; at budget 4 every
/// plan is within (1.35); at budget 1 only short is, and the task cannot be met: infeasible, with a diagnosis.
#[test]
fn sure_chance_bounds_by_hand() {
    let (v, _, task, chance) = solve(&detour(2.0, 1.0));
    assert!(close(v, 3.8, 1e-7) && task >= 0.7 - 1e-7 && chance >= 1.0 - 1e-9, "{v} {task} {chance}");
    let (v, _, _, chance) = solve(&detour(4.0, 1.0));
    assert!(close(v, 1.35, 1e-7) && chance >= 1.0 - 1e-9, "{v} {chance}");
    let plan = planner::plan(&detour(1.0, 1.0)).unwrap();
    assert_eq!(plan.solution.status, LpStatus::Infeasible);
    assert!(plan.solution.diagnosis.is_some());
}

/// The staircase of a chance bound's budget against a plan at every budget on its own, on seeded random models
/// with integer costs: the bisection may skip budgets only where the value cannot change (it is monotone in the
/// budget), so the two must agree at every unit.
#[test]
fn budget_staircases_agree_with_a_plan_per_budget() {
    use planner::tradeoff::{self, Parameter};
    let mut jumps = 0;
    let mut checked = 0;
    for seed in 0..24u64 {
        let m = random_model(seed);
        if !m.labels().props().iter().any(|p| p == "C") {
            continue;
        }
        let q = 0.3 + (seed % 5) as f64 / 10.0;
        let mut exp = Experiment::new(ModelSource::Given(Arc::new(m)), Objective::Minimize("risk".into()))
            .with_spec(Spec::new("c", SpecForm::Regex(".*C.*".into()), 0.2))
            .with_chance("len", 3.0, q);
        exp.solver.method = Method::Lp;
        exp.simulation.trajectories = 0;
        let name = exp.chance[0].name.clone();
        let p = Parameter::parse(&format!("chance.{name}.budget")).unwrap();
        let c = tradeoff::curve(&exp, &p, 0.0, 8.0, &planner::Silent, &mut |_| {}).unwrap();
        assert!(c.warnings.is_empty(), "seed {seed}: {:?}", c.warnings);
        jumps += c.breakpoints.len();
        for u in 0..=8 {
            let mut e = exp.clone();
            e.set_value(planner::Slot::ChanceBudget(0), f64::from(u));
            let plan = planner::plan(&e).unwrap();
            let at = c.value_at(f64::from(u));
            let ctx = format!(
                "seed {seed}, budget {u}: staircase {at:?}, plan {:?} {}",
                plan.solution.status, plan.solution.objective
            );
            match plan.solution.status {
                LpStatus::Optimal => {
                    assert_eq!(plan.outcome(), Outcome::Certified, "{ctx}");
                    assert!(close(at.expect(&ctx), plan.solution.objective, 1e-6), "{ctx}");
                    checked += 1;
                }
                LpStatus::Infeasible => assert!(at.is_none(), "{ctx}"),
                other => panic!("{ctx}: {other}"),
            }
        }
    }
    // The test must see staircases that move, and many budgets with answers.
    assert!(jumps >= 5 && checked >= 60, "jumps {jumps}, checked {checked}");
}
