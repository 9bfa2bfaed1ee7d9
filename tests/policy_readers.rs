//! Property tests of the policy.json and plans.json readers: arbitrary bytes, truncated files and mutated
//! documents fed to both readers (`read_file` with `Controller::new` / `MixtureController::new`, and the
//! streaming `controller::load`). No input panics; the two readers accept the same documents; an error names
//! the file (never `<policy>` or `<plans>`); and a document that is accepted means what it says: every rule of
//! the document is the controller's rule for its (state, memory), with the document's choices and
//! probabilities, and every reachable (state, memory) has one. A mutated probability that still sums to 1 is
//! another policy, and accepted; a rule dropped, moved or duplicated, a choice renumbered, a DFA, alphabet or
//! fingerprint changed are refused or read as written.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::LazyLock;

use lcmdp::{ChoiceId, Lcmdp, StateId};
use planner::controller::{Controller, Loaded, MixtureController, Written};
use planner::{Method, Plan, PruneMode, SpecForm};
use proptest::prelude::*;
use serde_json::Value;

use crate::common::{PAPER, absorbing, experiment};
use crate::properties::random_model;

/// A planned model with its policy and plans files as JSON values.
struct Fixture {
    model: Lcmdp,
    plan: Plan,
    policy: Value,
    plans: Value,
}

/// A few random models (from the shared generator), each planned by the decomposition with the paper's spec at
/// probability 0 (always feasible), so that each has a policy file and a plans file.
static FIXTURES: LazyLock<Vec<Fixture>> = LazyLock::new(|| {
    let mut out = Vec::new();
    for seed in 1..200u64 {
        let model = random_model(seed);
        if !absorbing(&model) {
            continue;
        }
        let specs = [("task", SpecForm::Language(PAPER.into()), 0.0)];
        let mut exp = experiment(&model, &specs, lcmdp::CostId::new(0), &[], PruneMode::Exact);
        exp.solver.method = Method::Decomposition;
        let Ok(plan) = planner::plan(&exp) else { continue };
        let (Ok(policy), Some(plans)) = (plan.policy_file(), plan.plans_file()) else { continue };
        let policy = serde_json::to_value(&policy).unwrap();
        let plans = serde_json::to_value(&plans).unwrap();
        out.push(Fixture { model, plan, policy, plans });
        if out.len() == 4 {
            break;
        }
    }
    assert_eq!(out.len(), 4, "four planned fixtures");
    out
});

/// A scratch file of this test process.
fn scratch(tag: &str) -> PathBuf {
    let id = std::thread::current().id();
    std::env::temp_dir().join(format!("lcmdp-readers-{}-{tag}-{id:?}.json", std::process::id()).replace(['(', ')'], ""))
}

/// What the readers made of a file: the streaming reader's result, and `read_file` + `new`'s.
struct Read {
    load: Result<Loaded, planner::Error>,
    parsed: Result<Loaded, planner::Error>,
}

fn read_both(path: &Path, model: &Lcmdp) -> Read {
    let load = planner::controller::load(path, model);
    let parsed = planner::controller::read_file(path).and_then(|w| match w {
        Written::Policy(f) => Controller::new(f, model).map(|c| Loaded::Policy(Box::new(c))),
        Written::Plans(f) => MixtureController::new(&f, model).map(Loaded::Plans),
    });
    Read { load, parsed }
}

/// The document read literally: per (state, memory), the model choices with positive probability and their
/// probabilities, normalised (what the planner's policy does with them), in the order of the document.
type Rules = HashMap<(u64, Vec<u32>), Vec<(usize, f64)>>;

fn literal_rules(rules: &Value, version: u64, model: &Lcmdp) -> Rules {
    let mut out = Rules::new();
    for r in rules.as_array().expect("rules") {
        let state = r["state"].as_u64().expect("state");
        let memory: Vec<u32> = r["memory"].as_array().unwrap().iter().map(|q| q.as_u64().unwrap() as u32).collect();
        let range = model.choice_range(StateId::new(state as usize));
        let mut actions = Vec::new();
        for a in r["actions"].as_array().unwrap() {
            let c = if version >= 2 {
                range.start + a["choice"].as_u64().unwrap() as usize
            } else {
                range.clone().find(|&c| model.action_name(ChoiceId::new(c)) == a["action"].as_str().unwrap()).unwrap()
            };
            actions.push((c, a["probability"].as_f64().unwrap()));
        }
        let total: f64 = actions.iter().map(|a| a.1).sum();
        actions.retain(|a| a.1 > 0.0);
        actions.iter_mut().for_each(|a| a.1 /= total);
        assert!(out.insert((state, memory), actions).is_none(), "a second rule was accepted");
    }
    out
}

/// The controller's policy on the plan's product, checked against the document's rules read literally:
/// every reachable non-goal (state, memory) has the document's rule for it, with its choices and probabilities;
/// every rule of the document is the controller's rule for its (state, memory).
fn check_meaning(f: &Fixture, c: &Controller, rules: &Value, version: u64) -> Result<(), TestCaseError> {
    let literal = literal_rules(rules, version, &f.model);
    let policy = match c.product_policy(&f.plan.product, &f.plan.task) {
        Ok(p) => p,
        // A document may be accepted by the reader and still not fit the experiment (a rule missing for a
        // reachable state, other DFAs): that is a refusal too, naming the file.
        Err(e) => {
            prop_assert!(e.to_string().starts_with(c.source()), "{e}");
            return Ok(());
        }
    };
    let pm = f.plan.product.model();
    for x in 0..pm.num_states() {
        let xid = StateId::new(x);
        if pm.is_goal(xid) {
            continue;
        }
        let s = f.plan.product.origin(xid).as_usize() as u64;
        let m: Vec<u32> = (0..f.plan.product.num_specs()).map(|j| f.plan.product.dfa_state(xid, j).as_u32()).collect();
        let want = literal.get(&(s, m.clone()));
        prop_assert!(want.is_some(), "no rule for ({s}, {m:?}) in the document, but the controller has one");
        let (choices, probs) = policy.distribution(xid);
        let got: Vec<(usize, f64)> =
            choices.iter().zip(probs).map(|(&pc, &p)| (f.plan.product.model_choice(xid, pc).as_usize(), p)).collect();
        let want = want.unwrap();
        prop_assert_eq!(got.len(), want.len(), "({}, {:?}): {:?} against {:?}", s, m, got, want);
        for ((gc, gp), (wc, wp)) in got.iter().zip(want) {
            prop_assert!(gc == wc && (gp - wp).abs() <= 1e-12 * wp.max(1.0), "({s}, {m:?}): {got:?} against {want:?}");
        }
    }
    // Every rule of the document is the controller's rule for its (state, memory), at its index.
    for (i, r) in rules.as_array().unwrap().iter().enumerate() {
        let state = StateId::new(r["state"].as_u64().unwrap() as usize);
        let memory: Vec<u32> = r["memory"].as_array().unwrap().iter().map(|q| q.as_u64().unwrap() as u32).collect();
        prop_assert_eq!(c.rule(state, &planner::controller::Memory::from_states(memory)), Some(i));
    }
    Ok(())
}

/// Both readers agree, errors name the file, and what is accepted means what the document says.
fn check_document(f: &Fixture, bytes: &[u8], tag: &str) -> Result<(), TestCaseError> {
    let path = scratch(tag);
    std::fs::write(&path, bytes).unwrap();
    let read = read_both(&path, &f.model);
    let _ = std::fs::remove_file(&path);
    let file = path.display().to_string();
    prop_assert_eq!(
        read.load.is_ok(),
        read.parsed.is_ok(),
        "the readers disagree: {:?} / {:?}",
        read.load.as_ref().err().map(|e| e.to_string()),
        read.parsed.as_ref().err().map(|e| e.to_string())
    );
    for (what, r) in [("load", &read.load), ("read_file + new", &read.parsed)] {
        if let Err(e) = r {
            let msg = e.to_string();
            prop_assert!(!msg.contains("<policy>") && !msg.contains("<plans>"), "{what}: {msg}");
            prop_assert!(e.is_input(), "{what}: not bad input: {msg}");
            if what == "load" {
                prop_assert!(msg.starts_with(&file), "{what}: the file is not named: {msg}");
            }
        }
    }
    let (Ok(loaded), Ok(parsed)) = (read.load, read.parsed) else { return Ok(()) };
    let doc: Value = serde_json::from_slice(bytes).expect("an accepted document is JSON");
    let version = doc["version"].as_u64().unwrap();
    match (&loaded, &parsed) {
        (Loaded::Policy(a), Loaded::Policy(b)) => {
            check_meaning(f, a, &doc["rules"], version)?;
            check_meaning(f, b, &doc["rules"], version)?;
        }
        (Loaded::Plans(a), Loaded::Plans(b)) => {
            let plans = doc["plans"].as_array().unwrap();
            for m in [a, b] {
                prop_assert_eq!(m.plans().count(), plans.len());
                for ((w, c), p) in m.plans().zip(plans) {
                    let want = p["weight"].as_f64().unwrap();
                    prop_assert!((w - want).abs() <= 1e-12, "weight {w} against {want}");
                    check_meaning(f, c, &p["rules"], version)?;
                }
            }
        }
        _ => prop_assert!(false, "the readers read different formats"),
    }
    Ok(())
}

/// One mutation of a JSON document: `op < 128` changes the `at`-th node (depth first, modulo their number) by
/// its kind; `op >= 128` changes the `at`-th rule (of any plan) as a policy: its state, memory, a choice (with
/// the model's name for it, or not), its probabilities (kept summing to 1, or not), its place.
#[derive(Debug, Clone)]
struct Mutation {
    at: usize,
    op: u8,
    arg: u32,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    (any::<usize>(), any::<u8>(), any::<u32>()).prop_map(|(at, op, arg)| Mutation { at, op, arg })
}

/// The JSON pointers of every node of `v`, depth first.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    out.push(at.clone());
    match v {
        Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| pointers(x, format!("{at}/{i}"), out)),
        Value::Object(o) => {
            o.iter().for_each(|(k, x)| pointers(x, format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")), out))
        }
        _ => {}
    }
}

/// Applies `m` to `doc`, a policy or plans file of `model`.
fn mutate(doc: &mut Value, m: &Mutation, model: &Lcmdp) {
    if m.op >= 128 {
        mutate_rule(doc, m, model);
        return;
    }
    let mut all = Vec::new();
    pointers(doc, String::new(), &mut all);
    let ptr = &all[m.at % all.len()];
    let node = doc.pointer_mut(ptr).unwrap();
    let (k, arg) = (m.op, m.arg as usize);
    match node {
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(0.0);
            *node = match k % 12 {
                0 => Value::from(0),
                1 => Value::from(1),
                2 => Value::from(-1),
                3 => serde_json::json!(x + 1.0),
                4 => serde_json::json!(x - 1.0),
                5 => serde_json::json!(0.5),
                6 => serde_json::json!(1e300),
                7 => Value::from(u64::MAX),
                8 => Value::from(u32::MAX),
                9 => serde_json::json!(x * (1.0 + 1e-9)),
                10 => Value::from("1"),
                _ => n.as_u64().map_or(serde_json::json!(x / 2.0), |u| Value::from(u + 2)),
            };
        }
        Value::String(s) => {
            *s = match k % 6 {
                0 => String::new(),
                1 => "x".into(),
                2 => format!("{s}{s}"),
                3 => "lcmdp-plans".into(),
                4 => "lcmdp-policy".into(),
                _ => s.to_uppercase(),
            };
        }
        Value::Bool(b) => *b = !*b,
        Value::Array(a) if !a.is_empty() => {
            let i = arg % a.len();
            match k % 6 {
                0 => {
                    a.remove(i);
                }
                1 => {
                    let x = a[i].clone();
                    a.push(x);
                }
                2 => {
                    let last = a.len() - 1;
                    a.swap(i, last);
                }
                3 => a.push(Value::Null),
                4 => a.truncate(i),
                _ => a.clear(),
            }
        }
        Value::Object(o) if !o.is_empty() => {
            let keys: Vec<String> = o.keys().cloned().collect();
            let key = &keys[arg % keys.len()];
            match k % 3 {
                0 => {
                    o.remove(key);
                }
                1 => {
                    o.insert(format!("{key}_"), Value::from(1));
                }
                _ => {
                    o.insert(key.clone(), Value::Null);
                }
            }
        }
        _ => *node = Value::Null,
    }
}

/// The `at`-th rule of the document's rules (of all plans, in order), changed as a policy.
fn mutate_rule(doc: &mut Value, m: &Mutation, model: &Lcmdp) {
    let mut lists: Vec<&mut Vec<Value>> = Vec::new();
    if doc.get("plans").is_some_and(Value::is_array) {
        let plans = doc["plans"].as_array_mut().unwrap();
        for p in plans {
            if let Some(r) = p.get_mut("rules").and_then(Value::as_array_mut) {
                lists.push(r);
            }
        }
    } else if let Some(r) = doc.get_mut("rules").and_then(Value::as_array_mut) {
        lists.push(r);
    }
    let total: usize = lists.iter().map(|l| l.len()).sum();
    if total == 0 {
        return;
    }
    let mut i = m.at % total;
    let list = lists.into_iter().find(|l| {
        i < l.len() || {
            i -= l.len();
            false
        }
    });
    let Some(list) = list else { return };
    let arg = m.arg as usize;
    let n = model.num_states();
    match m.op % 8 {
        // Another state (any), or the state of another rule.
        0 => list[i]["state"] = Value::from((arg % n) as u64),
        // Another memory value for one spec (small values: most are DFA states).
        1 => {
            if let Some(q) = list[i]["memory"].as_array_mut().and_then(|a| a.first_mut()) {
                *q = Value::from((arg % 4) as u64);
            }
        }
        // Another choice of the state, with the model's name for it (a well-formed, different policy).
        2 | 3 => {
            let s = list[i]["state"].as_u64().unwrap_or(0) as usize;
            let range = model.choice_range(StateId::new(s.min(n - 1)));
            let Some(actions) = list[i]["actions"].as_array_mut() else { return };
            if actions.is_empty() || range.is_empty() {
                return;
            }
            let k = arg % actions.len();
            let c = (arg / 7) % range.len();
            actions[k]["choice"] = Value::from(c as u64);
            if m.op % 8 == 2 {
                actions[k]["action"] = Value::from(model.action_name(ChoiceId::new(range.start + c)));
            }
        }
        // The probabilities rotated among the actions (still summing to 1), or one of them scaled.
        4 | 5 => {
            let Some(actions) = list[i]["actions"].as_array_mut() else { return };
            if actions.is_empty() {
                return;
            }
            if m.op % 8 == 4 {
                let p: Vec<Value> = actions.iter().map(|a| a["probability"].clone()).collect();
                for (k, a) in actions.iter_mut().enumerate() {
                    a["probability"] = p[(k + 1) % p.len()].clone();
                }
            } else {
                let k = arg % actions.len();
                let p = actions[k]["probability"].as_f64().unwrap_or(0.0);
                actions[k]["probability"] = serde_json::json!(p * (1.0 + (arg % 3) as f64 * 1e-7));
            }
        }
        // The rule moved to another place in its list, or repeated.
        6 => {
            let r = list.remove(i);
            let j = arg % (list.len() + 1);
            list.insert(j, r);
        }
        _ => {
            let r = list[i].clone();
            list.push(r);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 384, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 4), ..ProptestConfig::default() })]

    /// Mutated policy and plans files: one to three mutations of a planned file.
    #[test]
    fn mutated_policy_files_are_refused_or_read_as_written(
        which in 0..4usize,
        plans in any::<bool>(),
        mutations in proptest::collection::vec(mutation(), 1..=3),
    ) {
        let f = &FIXTURES[which];
        let mut doc = if plans { f.plans.clone() } else { f.policy.clone() };
        for m in &mutations {
            mutate(&mut doc, m, &f.model);
        }
        check_document(f, &serde_json::to_vec(&doc).unwrap(), "mutated")?;
    }

    /// Arbitrary bytes, and planned files cut at any byte or with a byte changed.
    #[test]
    fn arbitrary_and_damaged_bytes_never_panic(
        which in 0..4usize,
        plans in any::<bool>(),
        bytes in proptest::collection::vec(any::<u8>(), 0..64),
        cut in any::<usize>(),
        flip in any::<(usize, u8)>(),
    ) {
        let f = &FIXTURES[which];
        check_document(f, &bytes, "bytes")?;
        let text = serde_json::to_vec(if plans { &f.plans } else { &f.policy }).unwrap();
        check_document(f, &text[..cut % (text.len() + 1)], "cut")?;
        let mut changed = text.clone();
        let i = flip.0 % changed.len();
        changed[i] = flip.1;
        check_document(f, &changed, "flipped")?;
    }
}

/// The planned files themselves are accepted by both readers and mean what they say.
#[test]
fn planned_files_are_read_as_written() {
    for f in FIXTURES.iter() {
        for doc in [&f.policy, &f.plans] {
            let bytes = serde_json::to_vec(doc).unwrap();
            let path = scratch("planned");
            std::fs::write(&path, &bytes).unwrap();
            let read = read_both(&path, &f.model);
            let _ = std::fs::remove_file(&path);
            assert!(read.load.is_ok() && read.parsed.is_ok(), "{:?}", read.load.err());
            check_document(f, &bytes, "planned").unwrap();
        }
    }
}
