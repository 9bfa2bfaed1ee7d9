//! The planner on the fork of the crate example, built in code: numbers derived by hand in the crate docs
//! (risk 1 + 4 pi(long), length 1 + pi(long), Pr(task) = pi(long)).

use std::sync::Arc;

use lcmdp::{LcmdpBuilder, StateId};

use crate::{Error, Experiment, ModelSource, Objective, Spec, SpecForm};

/// The fork of the crate example (shared by the crate's unit tests).
pub(crate) fn fork() -> lcmdp::Lcmdp {
    let s = StateId::new;
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(s(0), "short", &[(s(1), 1.0)], &[1.0, 1.0]);
    b.add_choice(s(0), "long", &[(s(2), 1.0)], &[2.0, 1.0]);
    b.add_choice(s(2), "go", &[(s(3), 1.0)], &[3.0, 1.0]);
    b.set_goal(s(1)).set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
    for (x, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "D")] {
        b.add_label(s(x), l);
    }
    b.build().unwrap()
}

fn experiment(objective: Objective) -> Experiment {
    let mut e = Experiment::new(ModelSource::Given(Arc::new(fork())), objective).with_spec(Spec::new(
        "task",
        SpecForm::Language("(A+B+C)*D(D+C)*".into()),
        0.7,
    ));
    e.simulation.trajectories = 200;
    e
}

/// Validates a report against the schema generated from the types.
fn validate(report: &crate::Report) -> serde_json::Value {
    let value = serde_json::to_value(report).unwrap();
    let schema = crate::report::schema();
    let errors = testkit::schema::validate(&schema, &value);
    assert!(errors.is_empty(), "{errors:?}");
    // And it reads back as the same report.
    let back: crate::Report = serde_json::from_value(value.clone()).unwrap();
    assert_eq!(&back, report);
    value
}

#[test]
fn a_spec_named_like_a_cost_keeps_its_own_dual() {
    // A spec named `length` beside a binding bound on `length`: with length <= 1.8 and Pr >= 0.7, pi(long) is
    // in [0.7, 0.8]; risk 1 + 4p is smallest at p = 0.7, so the bound is slack (dual 0) and the spec's dual is 4.
    // With length <= 1.7 both bind at p = 0.7; the LP's duals are then not unique, so only their sum along
    // the active direction is pinned: here we check the slack case, where each is unique.
    let mut exp = experiment(Objective::Minimize("risk".into())).with_bound("length", 1.8);
    exp.specs[0].name = "length".into();
    let plan = crate::plan(&exp).unwrap();
    let r = plan.report();
    validate(&r);
    assert!((r.lp.objective.unwrap() - 3.8).abs() < 1e-6);
    assert!(r.lp.duals.bounds["length"].unwrap().abs() < 1e-6);
    assert!((r.lp.duals.specs["length"].unwrap() - 4.0).abs() < 1e-4);
    assert!((r.lp.costs["length"].unwrap() - 1.7).abs() < 1e-6);
    assert!((r.lp.specs["length"].probability.unwrap() - 0.7).abs() < 1e-6);
}

#[test]
fn two_bounds_on_one_cost_are_rejected() {
    let exp = experiment(Objective::Minimize("risk".into())).with_bound("length", 3.0).with_bound("length", 2.0);
    let err = crate::plan(&exp).unwrap_err();
    assert!(matches!(err, Error::Field { .. }) && err.is_input());
    assert_eq!(
        err.to_string(),
        "<experiment>: bound[1].cost: 'length' is already bounded by bound[0]; give one bound per cost (the tighter one)"
    );
}

#[test]
fn an_infeasible_plan_has_a_typed_diagnosis() {
    // length <= 1.6 allows pi(long) <= 0.6 < 0.7: the spec's best achievable probability is 0.6.
    let exp = experiment(Objective::Minimize("risk".into())).with_bound("length", 1.6);
    let plan = crate::plan(&exp).unwrap();
    assert!(!plan.is_optimal());
    assert!(plan.evaluation.is_none() && plan.certificate.is_none() && plan.simulation.is_none());
    let r = plan.report();
    let v = validate(&r);
    assert_eq!(r.lp.status, crate::report::Status::Infeasible);
    assert!(v["lp"]["objective"].is_null() && v["evaluation"].is_null());
    let d = r.lp.diagnosis.as_ref().unwrap();
    assert_eq!(d.kind.as_str(), "infeasible");
    assert_eq!(d.violations.len(), 1, "{d:?}");
    assert_eq!((d.violations[0].constraint.as_str(), d.violations[0].name.as_deref()), ("spec", Some("task")));
    assert_eq!(d.violations[0].required, Some(0.7));
    assert!((d.violations[0].best.unwrap() - 0.6).abs() < 1e-6, "{d:?}");
    assert!((d.max_spec_probabilities["task"].unwrap() - 0.6).abs() < 1e-6);
    // The minimum expected length is 1 (always short).
    assert!((d.min_costs["length"] - 1.0).abs() < 1e-6);
    assert!(d.message.contains("0.6"), "{}", d.message);
}

#[test]
fn maximisation_is_certified_by_an_upper_bound() {
    // Maximise risk with Pr >= 0.7: always long, risk 5, Pr 1. The certificate is the LP's dual checked for
    // feasibility: an upper bound of 5 (by hand: v(2) = 3, v(0) = max(1, 2 + 3)), gap 0 up to the interior
    // point's accuracy.
    let exp = experiment(Objective::Maximize("risk".into()));
    let plan = crate::plan(&exp).unwrap();
    let r = plan.report();
    let v = validate(&r);
    assert!((r.lp.objective.unwrap() - 5.0).abs() < 1e-6);
    assert_eq!(r.experiment.objective.sense.as_str(), "maximize");
    let c = r.certificate.as_ref().unwrap();
    assert!(c.lower_bound.is_none() && v["certificate"]["lower_bound"].is_null());
    let ub = c.upper_bound.unwrap();
    assert!(ub >= 5.0 - 1e-12 && ub - 5.0 < 1e-6, "{ub}");
    assert!(c.gap.unwrap().abs() < 1e-6 && c.certified, "{c:?}");
    assert_eq!(r.outcome, crate::Outcome::Certified);
    assert_eq!(r.simulation.as_ref().unwrap().specs["task"].satisfied, 200, "every run takes the long way");
    // Maximise risk with length <= 1.5 and the task at >= 0.3: pi(long) = 0.5, risk 3 (the lp-solver's `upper`
    // tests by hand).
    let mut exp = experiment(Objective::Maximize("risk".into())).with_bound("length", 1.5);
    exp.specs[0].min_probability = 0.3;
    let plan = crate::plan(&exp).unwrap();
    let c = plan.certificate.as_ref().unwrap();
    assert!((plan.solution.objective - 3.0).abs() < 1e-6 && c.certified, "{c:?}");
    assert!((c.upper_bound.unwrap() - 3.0).abs() < 1e-6);
}

#[test]
fn stages_run_one_by_one_give_the_plan() {
    // The staged API: the same numbers as `plan`, with a product of 4 x 3 states, 3 reachable variables.
    let exp = experiment(Objective::Minimize("risk".into()));
    let mut p = crate::Pipeline::new();
    let m = p.model(&exp).unwrap();
    let task = p.resolve(&exp, &m).unwrap();
    assert_eq!(task.specs()[0].dfa().num_states(), 3);
    let product = p.product(&m, &task, crate::product_mode(task.prune_mode())).unwrap();
    assert_eq!(product.full_size().choices, 9);
    let pruned = p.prune(&product, &task, crate::PruneMode::Exact);
    assert_eq!(pruned.stats.variables_after, 3);
    let lp = p.solve(&task, &product, &pruned, &task.solver().lp_settings(), None).unwrap();
    assert!((lp.objective - 3.8).abs() < 1e-6);
    let e = p.evaluate(&product, lp.policy.as_ref().unwrap()).unwrap();
    assert!((e.costs[0] - 3.8).abs() < 1e-9);
    assert!(p.timings.solve > 0.0);
}

#[test]
fn experiment_file_errors_name_the_field() {
    let path = std::path::Path::new("exp.toml");
    let base =
        "[model]\ndrn = \"m.drn\"\n[spec]\nregex = \"A*\"\nmin_probability = 0.5\n[objective]\nminimize = \"risk\"\n";
    let err = |text: &str| Experiment::from_toml(text, path).unwrap_err().to_string();
    assert_eq!(err(&format!("{base}[solver]\nmax_iter = 0\n")), "exp.toml: solver.max_iter: expected a number >= 1");
    assert!(err(&base.replace("regex", "regx")).starts_with("exp.toml:4: unknown field `regx`"));
    let spec = "[spec]\nregex = \"A*\"\nmin_probability = 0.5\n";
    assert_eq!(
        err(&base.replace(spec, &format!("{spec}language = \"A\"\n"))),
        "exp.toml: spec: give only one of `regex`, `language` and `ltl`"
    );
    let ok = Experiment::from_toml(base, path).unwrap();
    assert_eq!(ok.specs[0].form, SpecForm::Regex("A*".into()));
    assert_eq!(ok.objective, Objective::Minimize("risk".into()));
    match &ok.model {
        ModelSource::Drn { path, goal_label } => {
            assert_eq!((path.as_path(), goal_label.as_str()), (std::path::Path::new("m.drn"), "goal"))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_controller_is_the_plan_on_the_model() {
    // The fork's plan as a controller: memory starts at the DFA state after reading A; in state 0 it takes
    // long with probability 0.7 (the crate example), state 2 (C) has one action; the goals have no rule.
    let exp = experiment(Objective::Minimize("risk".into()));
    let plan = crate::plan(&exp).unwrap();
    let model = fork();
    let file = plan.policy_file().unwrap();
    assert_eq!((file.format.as_str(), file.version), ("lcmdp-policy", 2));
    assert_eq!(file.rules.len(), 2, "{:?}", file.rules);
    assert_eq!(file.model.hash, crate::controller::model_hash(&model));
    let c = crate::controller::Controller::new(file.clone(), &model).unwrap();
    let s = StateId::new;
    let mut m = c.start(s(0));
    assert!(c.rule(s(0), &m).is_some());
    let mut rng = <rand_pcg::Pcg64Mcg as rand::SeedableRng>::seed_from_u64(1);
    let long = (0..4000).filter(|_| c.act(s(0), &m, &mut rng).unwrap().name == "long").count();
    // 4000 draws of a 0.7 coin: 2800 +- 4.5 sd (sd = 29).
    assert!((long as f64 - 2800.0).abs() < 4.5 * 29.0, "{long}");
    c.observe(lcmdp::ChoiceId::new(1), s(2), &mut m);
    let go = c.act(s(2), &m, &mut rng).unwrap();
    assert_eq!(go.name, "go");
    c.observe(go.choice, s(3), &mut m);
    assert!(c.act(s(3), &m, &mut rng).is_none() && c.accepting(&m, 0), "goal D after A C: the task holds");
    // The CSV has one line per action of a rule: 0 long, 0 short, 2 go.
    assert_eq!(file.to_csv().lines().count(), 1 + 3);

    // Another model (one cost changed) is refused by its hash.
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(s(0), "short", &[(s(1), 1.0)], &[1.0, 1.0]);
    b.add_choice(s(0), "long", &[(s(2), 1.0)], &[2.0, 1.0]);
    b.add_choice(s(2), "go", &[(s(3), 1.0)], &[3.5, 1.0]);
    b.set_goal(s(1)).set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
    for (x, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "D")] {
        b.add_label(s(x), l);
    }
    let other = b.build().unwrap();
    let err = crate::controller::Controller::new(file.clone(), &other).unwrap_err().to_string();
    assert!(err.contains("model.hash") && err.contains("another model"), "{err}");
    // A rule naming an action the state does not have.
    let mut bad = file.clone();
    bad.rules[0].actions[0].action = "fly".into();
    let err = crate::controller::Controller::new(bad.clone(), &model).unwrap_err().to_string();
    assert!(err.contains("rules[0]") && err.contains("is action 'short', not 'fly'"), "{err}");
    // Named only (as version 1 files are), the name is looked up.
    bad.version = 1;
    bad.rules[0].actions.iter_mut().for_each(|a| a.choice = None);
    let err = crate::controller::Controller::new(bad, &model).unwrap_err().to_string();
    assert!(err.contains("rules[0]") && err.contains("no action 'fly'"), "{err}");
    // A choice number the state does not have.
    let mut bad = file;
    bad.rules[0].actions[0].choice = Some(7);
    let err = crate::controller::Controller::new(bad, &model).unwrap_err().to_string();
    assert!(err.contains("rules[0]") && err.contains("no choice 7 (2 choices)"), "{err}");
}

/// `min_probability = 1`: only `long` meets the task surely, so by hand risk 5, length 2, Pr 1; the bound is
/// enforced by the almost-sure restriction (`short` is pruned), so both methods solve it and its dual is 0 (up to the
/// interior point's tolerance).
#[test]
fn probability_one_is_solved_on_the_almost_sure_part() {
    for method in [crate::Method::Lp, crate::Method::Decomposition] {
        let mut exp = experiment(Objective::Minimize("risk".into()));
        exp.specs[0].min_probability = 1.0;
        exp.solver.method = method;
        let plan = crate::plan(&exp).unwrap();
        assert!(plan.is_optimal(), "{method:?}: {:?}", plan.solution.diagnosis);
        assert!((plan.solution.objective - 5.0).abs() < 1e-6, "{method:?}: {}", plan.solution.objective);
        assert_eq!(plan.pruned.stats.variables_after, 2, "{method:?}: long and go");
        assert!(plan.solution.reach_duals[0].abs() < 1e-6, "{method:?}: {}", plan.solution.reach_duals[0]);
        let e = plan.evaluation.as_ref().unwrap();
        assert!((e.reach_probabilities[0] - 1.0).abs() < 1e-12 && (e.costs[1] - 2.0).abs() < 1e-12);
        assert!(plan.certificate.as_ref().unwrap().certified);
    }
}

/// `min_probability = 1` out of reach by a hair: `long` now slips to goal B (where the task fails) with
/// probability 1e-12, so the largest probability is 1 - 1e-12, below 1 by less than any solver tolerance. The
/// graph analysis proves it infeasible before solving.
#[test]
fn probability_one_out_of_reach_by_a_hair_is_infeasible() {
    let s = StateId::new;
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(s(0), "short", &[(s(1), 1.0)], &[1.0, 1.0]);
    b.add_choice(s(0), "long", &[(s(2), 1.0 - 1e-12), (s(1), 1e-12)], &[2.0, 1.0]);
    b.add_choice(s(2), "go", &[(s(3), 1.0)], &[3.0, 1.0]);
    b.set_goal(s(1)).set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
    for (x, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "D")] {
        b.add_label(s(x), l);
    }
    let exp = Experiment::new(ModelSource::Given(Arc::new(b.build().unwrap())), Objective::Minimize("risk".into()))
        .with_spec(Spec::new("task", SpecForm::Language("(A+B+C)*D(D+C)*".into()), 1.0));
    let plan = crate::plan(&exp).unwrap();
    assert_eq!(plan.solution.status, lp_solver::LpStatus::Infeasible);
    let r = plan.report();
    validate(&r);
    let d = r.lp.diagnosis.as_ref().unwrap();
    assert_eq!((d.kind.as_str(), d.violations[0].name.as_deref()), ("infeasible", Some("task")));
    assert!(d.message.contains("probability 1"), "{}", d.message);
    // The best achievable is reported as for a bound below 1: the largest probability, 1 - 1e-12 by hand (to
    // the solver's tolerance).
    let best = d.violations[0].best.unwrap();
    assert!((best - 1.0).abs() < 1e-6, "{best}");
    assert_eq!(d.max_spec_probabilities["task"], Some(best));
    assert!(d.message.contains("the largest probability that the cost bounds allow is"), "{}", d.message);
    // A sure spec that no policy meets by far: the fork with `long` slipping to B with probability 0.4 gives
    // the largest probability 0.6 (always long).
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(s(0), "short", &[(s(1), 1.0)], &[1.0, 1.0]);
    b.add_choice(s(0), "long", &[(s(2), 0.6), (s(1), 0.4)], &[2.0, 1.0]);
    b.add_choice(s(2), "go", &[(s(3), 1.0)], &[3.0, 1.0]);
    b.set_goal(s(1)).set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
    for (x, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "D")] {
        b.add_label(s(x), l);
    }
    let exp = Experiment::new(ModelSource::Given(Arc::new(b.build().unwrap())), Objective::Minimize("risk".into()))
        .with_spec(Spec::new("task", SpecForm::Language("(A+B+C)*D(D+C)*".into()), 1.0));
    let r = crate::plan(&exp).unwrap().report();
    let d = r.lp.diagnosis.as_ref().unwrap();
    assert!((d.violations[0].best.unwrap() - 0.6).abs() < 1e-6, "{d:?}");
    assert!(d.message.ends_with("the largest probability that the cost bounds allow is 0.600000"), "{}", d.message);
}

/// A model in which every policy reaches, with probability 0.1, a non-goal state that only loops: the LP has
/// no feasible point (no policy is absorbing); the model stage refuses it and names the state.
#[test]
fn an_unavoidable_trap_is_refused_naming_the_state() {
    let s = StateId::new;
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(s(0), "short", &[(s(1), 0.9), (s(3), 0.1)], &[1.0, 1.0]);
    b.add_choice(s(0), "long", &[(s(2), 0.9), (s(3), 0.1)], &[2.0, 1.0]);
    b.add_choice(s(2), "go", &[(s(1), 1.0)], &[3.0, 1.0]);
    b.add_choice(s(3), "stay", &[(s(3), 1.0)], &[0.0, 0.0]);
    b.set_goal(s(1)).set_initial(&[(s(0), 1.0)]);
    for (x, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "A")] {
        b.add_label(s(x), l);
    }
    let exp = Experiment::new(ModelSource::Given(Arc::new(b.build().unwrap())), Objective::Minimize("risk".into()))
        .with_spec(Spec::new("any", SpecForm::Language("(A+B+C)*".into()), 0.0));
    for mode in [crate::PruneMode::Exact, crate::PruneMode::Paper, crate::PruneMode::None] {
        let mut exp = exp.clone();
        exp.prune = mode;
        let e = crate::plan(&exp).unwrap_err();
        assert!(matches!(e, Error::NotAbsorbing { .. }) && e.is_input(), "{mode:?}: {e}");
        assert!(e.to_string().contains("e.g. state 3"), "{e}");
    }
}

/// The experiment is a serde DTO: the tables of configs/fork.toml given as JSON (another serde format) read as
/// the same experiment, and without the model table over a model given apart plan as the file does (risk 3.8,
/// by hand in the crate docs).
#[test]
fn an_experiment_deserialises_from_any_serde_format() {
    let file = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/fork.toml"));
    let from_toml = Experiment::load(file).unwrap();
    let text = std::fs::read_to_string(file).unwrap();
    let mut value: serde_json::Value = serde_json::to_value(toml::from_str::<toml::Value>(&text).unwrap()).unwrap();
    // Paths in tables that were not read from a file are taken as written.
    let drn = file.parent().unwrap().join("models/fork.drn");
    value["model"]["drn"] = serde_json::Value::String(drn.display().to_string());
    let from_json: Experiment = serde_json::from_value(value.clone()).unwrap();
    assert_eq!((from_json.file.as_ref(), from_toml.file.as_deref()), (None, Some(file)));
    assert_eq!(from_json.specs, from_toml.specs);
    assert_eq!((&from_json.objective, &from_json.bounds), (&from_toml.objective, &from_toml.bounds));
    assert_eq!((&from_json.solver, &from_json.simulation), (&from_toml.solver, &from_toml.simulation));
    assert!((crate::plan(&from_json).unwrap().solution.objective - 3.8).abs() < 1e-6);
    // The checks hold whatever the format, with the planner's messages.
    let mut bad = value.clone();
    bad["spec"]["min_probability"] = serde_json::json!(1.5);
    let e = serde_json::from_value::<Experiment>(bad).unwrap_err().to_string();
    assert!(e.starts_with("<experiment>: spec.min_probability: 1.5 is not a probability in [0, 1]"), "{e}");
    // The model given apart: a table of the model is refused, and the experiment plans on the given one.
    let given = || ModelSource::Given(Arc::new(fork()));
    let e = Experiment::deserialize_with_model(&value, given()).unwrap_err().to_string();
    assert!(e.contains("model: the model is given apart"), "{e}");
    value.as_object_mut().unwrap().remove("model");
    let exp = Experiment::deserialize_with_model(&value, given()).unwrap();
    assert!(matches!(exp.model, ModelSource::Given(_)));
    assert!((crate::plan(&exp).unwrap().solution.objective - 3.8).abs() < 1e-6);
}

/// The task: costs resolved to ids, one DFA per spec, and `set` moving one right-hand side within its domain.
#[test]
fn a_task_resolves_once_and_moves_its_right_hand_sides() {
    use crate::{Parameter, Slot};
    let exp = experiment(Objective::Minimize("risk".into())).with_bound("length", 1.8);
    let mut p = crate::Pipeline::new();
    let m = p.model(&exp).unwrap();
    let mut task = exp.resolve(&m).unwrap();
    assert_eq!((task.objective().as_usize(), task.bounds()[0].bound.cost.as_usize()), (0, 1));
    assert_eq!(task.specs()[0].dfa().num_states(), 3);
    let bound = Parameter::parse("bound.length").unwrap();
    let spec = Parameter::parse("spec.task.min_probability").unwrap();
    assert_eq!((task.slot(&bound), task.slot(&spec)), (Ok(Slot::Bound(0)), Ok(Slot::Spec(0))));
    task.set(&bound, 1.75).unwrap();
    task.set(&spec, 1.0).unwrap();
    assert_eq!((task.value(Slot::Bound(0)), task.sure()), (1.75, vec![0]));
    let e = task.set(&spec, 1.5).unwrap_err().to_string();
    assert_eq!(e, "<experiment>: spec.task.min_probability: 1.5 is outside [0, 1]");
    let e = task.set(&Parameter::parse("bound.fuel").unwrap(), 1.0).unwrap_err().to_string();
    assert_eq!(e, "<experiment>: bound.fuel: no bound on cost 'fuel' (bounded: length)");
    assert!(task.set(&bound, f64::NAN).is_err());
    // At probability 1 only `long` meets the task, whose length 2 is over the moved budget: infeasible, found
    // by the probability-1 rule (the pruning keeps long and go, the LP holds the budget).
    let product = p.product(&m, &task, crate::product_mode(task.prune_mode())).unwrap();
    let pruned = p.prune(&product, &task, task.prune_mode());
    assert_eq!(pruned.stats.variables_after, 2);
    let lp = p.solve(&task, &product, &pruned, &task.solver().lp_settings(), None).unwrap();
    assert!(lp.status.is_infeasible(), "{:?}", lp.status);
    // A cost the model does not have is refused when the task is resolved, naming the field.
    let e = experiment(Objective::Minimize("fuel".into())).resolve(&m).unwrap_err().to_string();
    assert!(e.starts_with("<experiment>: objective: no cost named 'fuel' in <model>"), "{e}");
}

/// Two choices of one state with the same name, as Storm's DRN writes unlabelled choices: the fork with both
/// of state 0's choices named `go`. The policy file numbers them, so the controller takes `long` (choice 1)
/// with probability 0.7 as planned; named only (a version 1 file), the rule is refused as ambiguous.
#[test]
fn choices_that_share_a_name_are_told_apart() {
    let s = StateId::new;
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(s(0), "go", &[(s(1), 1.0)], &[1.0, 1.0]);
    b.add_choice(s(0), "go", &[(s(2), 1.0)], &[2.0, 1.0]);
    b.add_choice(s(2), "go", &[(s(3), 1.0)], &[3.0, 1.0]);
    b.set_goal(s(1)).set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
    for (x, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "D")] {
        b.add_label(s(x), l);
    }
    let model = b.build().unwrap();
    let exp = Experiment::new(ModelSource::Given(Arc::new(model.clone())), Objective::Minimize("risk".into()))
        .with_spec(Spec::new("task", SpecForm::Language("(A+B+C)*D(D+C)*".into()), 0.7));
    let plan = crate::plan(&exp).unwrap();
    let file = plan.policy_file().unwrap();
    let rule = file.rules.iter().find(|r| r.state == 0).unwrap();
    let mut by_choice: Vec<(Option<u32>, f64)> = rule.actions.iter().map(|a| (a.choice, a.probability)).collect();
    by_choice.sort_by_key(|a| a.0);
    assert_eq!(by_choice.len(), 2);
    assert!(by_choice[0].0 == Some(0) && (by_choice[0].1 - 0.3).abs() < 1e-6, "{by_choice:?}");
    assert!(by_choice[1].0 == Some(1) && (by_choice[1].1 - 0.7).abs() < 1e-6, "{by_choice:?}");
    let c = crate::controller::Controller::new(file.clone(), &model).unwrap();
    let mut rng = <rand_pcg::Pcg64Mcg as rand::SeedableRng>::seed_from_u64(3);
    let m = c.start(s(0));
    let second = (0..4000).filter(|_| c.act(s(0), &m, &mut rng).unwrap().choice.as_usize() == 1).count();
    assert!((second as f64 - 2800.0).abs() < 4.5 * 29.0, "{second}");
    // The CSV says which choice each line is.
    assert!(file.to_csv().lines().any(|l| l.starts_with("0,") && l.contains(",go,1,")), "{}", file.to_csv());
    let mut v1 = file;
    v1.version = 1;
    v1.rules.iter_mut().flat_map(|r| r.actions.iter_mut()).for_each(|a| a.choice = None);
    let err = crate::controller::Controller::new(v1, &model).unwrap_err().to_string();
    assert!(err.contains("several choices named 'go'"), "{err}");
}

/// policy.csv quotes what needs quoting: an action named `a,"b"` is one field.
#[test]
fn policy_csv_quotes_names_with_commas_and_quotes() {
    let s = StateId::new;
    let mut b = LcmdpBuilder::new(2, &["risk"]);
    b.add_choice(s(0), "a,\"b\"", &[(s(1), 1.0)], &[1.0]);
    b.set_goal(s(1)).set_initial(&[(s(0), 1.0)]);
    b.add_label(s(0), "A").add_label(s(1), "B");
    let model = b.build().unwrap();
    let exp = Experiment::new(ModelSource::Given(Arc::new(model)), Objective::Minimize("risk".into()))
        .with_spec(Spec::new("task", SpecForm::Regex("AB".into()), 1.0));
    let csv = crate::plan(&exp).unwrap().policy_file().unwrap().to_csv();
    assert_eq!(csv, "state,memory,action,choice,probability,fallback\n0,1,\"a,\"\"b\"\"\",0,1,false\n", "{csv}");
}
