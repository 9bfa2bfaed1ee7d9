//! The plan as a robot runs it: a finite-memory controller over the ORIGINAL model, written to and read from
//! `policy.json` (format `lcmdp-policy`, version 1; [`PolicyFile`]) and `policy.csv`.
//!
//! The controller's memory is the tuple of DFA states, one per spec. It starts at each DFA's initial state
//! advanced by the label of the initial model state ([`Controller::start`]); after each move it advances
//! every DFA by the label of the state just entered ([`Controller::observe`]); in a model state with a memory
//! it draws one of the state's named actions from the plan's distribution ([`Controller::act`]). The file
//! holds the DFAs' tables over the model's label alphabet and one rule per reachable non-goal (state, memory)
//! of the product; rules whose state the optimal occupation measure never reaches carry the documented
//! fallback action (the one most likely to move one hop closer to a goal) and `fallback: true`.
//!
//! A file is tied to its model by the model's size and a content hash ([`model_hash`]): loading it against
//! another model is an error.
//!
//! # A robot loop
//! ```
//! # use std::sync::Arc;
//! # use lcmdp::{LcmdpBuilder, StateId};
//! # use planner::{Experiment, ModelSource, Objective, Spec, SpecForm};
//! use planner::controller::{Controller, PolicyFile};
//! use rand::{Rng, SeedableRng};
//! # let s = StateId::new;
//! # let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
//! # b.add_choice(s(0), "short", &[(s(1), 1.0)], &[1.0, 1.0]);
//! # b.add_choice(s(0), "long", &[(s(2), 1.0)], &[2.0, 1.0]);
//! # b.add_choice(s(2), "go", &[(s(3), 1.0)], &[3.0, 1.0]);
//! # b.set_goal(s(1)).set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
//! # for (x, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "D")] { b.add_label(s(x), l); }
//! # let model = b.build()?;
//! # let exp = Experiment::new(ModelSource::Given(Arc::new(model.clone())), Objective::Minimize("risk".into()))
//! #     .with_spec(Spec::new("task", SpecForm::Language("(A+B+C)*D(D+C)*".into()), 0.7));
//! # let plan = planner::plan(&exp)?;
//! // The fork of the crate example: the plan takes `long` with probability 0.7.
//! let file: PolicyFile = plan.policy_file()?;
//! let controller = Controller::new(file, &model)?; // or Controller::load(path, &model)
//! let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
//! let (mut long, runs) = (0, 1000);
//! for _ in 0..runs {
//!     let mut state = StateId::new(0);
//!     let mut memory = controller.start(state);
//!     while let Some(action) = controller.act(state, &memory, &mut rng) {
//!         long += (action.name == "long") as usize;
//!         // The robot executes the action; here the model says where it lands.
//!         let (next, probs) = model.successors(action.choice);
//!         let u: f64 = rng.random();
//!         let mut acc = 0.0;
//!         let k = probs.iter().position(|p| { acc += p; u < acc }).unwrap_or(probs.len() - 1);
//!         state = StateId::new(next[k] as usize);
//!         controller.observe(state, &mut memory);
//!     }
//!     // At a goal: did the task hold?
//!     let _ = controller.accepting(&memory, 0);
//! }
//! assert!((long as f64 / runs as f64 - 0.7).abs() < 0.05);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::HashMap;
use std::path::Path;

use lcmdp::{ChoiceId, Lcmdp, Policy, StateId};
use product::Product;
use rand::Rng;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::{Error, Plan, Stage};

/// The `format` of a policy file.
pub const POLICY_FORMAT: &str = "lcmdp-policy";
/// The `version` of the policy file's layout.
pub const POLICY_VERSION: u32 = 1;
/// The largest policy file read (bytes): about 10 million rules.
pub const MAX_POLICY_BYTES: u64 = 4 << 30;

/// policy.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PolicyFile {
    /// Always `lcmdp-policy`.
    pub format: String,
    /// The layout's version: [`POLICY_VERSION`].
    pub version: u32,
    /// The model the policy was computed on.
    pub model: ModelFingerprint,
    /// The model's label alphabet: the distinct sets of propositions states carry, by symbol index.
    pub alphabet: Vec<Vec<String>>,
    /// The specs, with their DFAs over the alphabet; the memory is one DFA state per spec, in this order.
    pub specs: Vec<SpecMachine>,
    /// One rule per reachable non-goal (state, memory) of the product.
    pub rules: Vec<Rule>,
}

/// What ties a policy to its model.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelFingerprint {
    /// States.
    pub states: u64,
    /// Choices.
    pub choices: u64,
    /// Transitions.
    pub transitions: u64,
    /// [`model_hash`] of the model: `fnv1a64:` and 16 hex digits.
    pub hash: String,
}

/// A spec and its DFA over the model's label alphabet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpecMachine {
    /// The spec's name.
    pub name: String,
    /// `regex`, `language` or `ltl`.
    pub syntax: String,
    /// The formula.
    pub text: String,
    /// Its probability bound.
    pub min_probability: f64,
    /// The DFA's initial state (before the initial model state's label is read).
    pub initial: u32,
    /// Per DFA state: whether it accepts.
    pub accepting: Vec<bool>,
    /// `next[q][y]`: the DFA state after reading symbol `y` of the alphabet in state `q`.
    pub next: Vec<Vec<u32>>,
}

/// What to do in one model state with one memory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Rule {
    /// The model state.
    pub state: u64,
    /// The memory: one DFA state per spec.
    pub memory: Vec<u32>,
    /// The distribution over the state's named actions.
    pub actions: Vec<ActionProbability>,
    /// Whether the state took the fallback action (the optimal occupation never reaches it).
    pub fallback: bool,
}

/// One action with its probability.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ActionProbability {
    /// The action's name in the model.
    pub action: String,
    /// Its probability.
    pub probability: f64,
}

/// A stable 64-bit FNV-1a hash of everything that defines a model: states, choices with their action names,
/// successors, probabilities and costs, cost names, labels, initial distribution, goal states. Written as
/// `fnv1a64:` and 16 hex digits.
pub fn model_hash(model: &Lcmdp) -> String {
    struct Fnv(u64);
    impl Fnv {
        fn bytes(&mut self, b: &[u8]) {
            for &x in b {
                self.0 = (self.0 ^ u64::from(x)).wrapping_mul(0x0000_0100_0000_01B3);
            }
        }
        fn u64(&mut self, v: u64) {
            self.bytes(&v.to_le_bytes());
        }
        fn str(&mut self, s: &str) {
            self.u64(s.len() as u64);
            self.bytes(s.as_bytes());
        }
    }
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    let n = model.num_states();
    let costs = model.cost_names();
    h.u64(n as u64);
    h.u64(costs.len() as u64);
    for c in costs {
        h.str(c);
    }
    let labels = model.labels();
    for s in 0..n {
        let sid = StateId::new(s);
        h.u64(u64::from(model.is_goal(sid)));
        let set = &labels.symbols()[labels.symbol(sid).as_usize()];
        h.u64(set.len() as u64);
        for p in set {
            h.str(&labels.props()[p.as_usize()]);
        }
        let range = model.choice_range(sid);
        h.u64(range.len() as u64);
        for c in range {
            let cid = ChoiceId::new(c);
            h.str(model.action_name(cid));
            let (ts, ps) = model.successors(cid);
            h.u64(ts.len() as u64);
            for (&t, &p) in ts.iter().zip(ps) {
                h.u64(u64::from(t));
                h.u64(p.to_bits());
            }
            for k in 0..costs.len() {
                h.u64(model.cost(cid, lcmdp::CostId::new(k)).to_bits());
            }
        }
    }
    for &(s, p) in model.initial() {
        h.u64(s.as_usize() as u64);
        h.u64(p.to_bits());
    }
    format!("fnv1a64:{:016x}", h.0)
}

fn fingerprint(model: &Lcmdp) -> ModelFingerprint {
    ModelFingerprint {
        states: model.num_states() as u64,
        choices: model.num_choices() as u64,
        transitions: model.num_transitions() as u64,
        hash: model_hash(model),
    }
}

/// The DFA tables of a product's specs over the model's symbols (DFA letter `y` is model symbol `y`, as the
/// planner builds them).
fn machines(plan: &Plan) -> Vec<SpecMachine> {
    let nsym = plan.model.model.labels().symbols().len();
    plan.experiment
        .specs
        .iter()
        .zip(&plan.automata)
        .map(|(s, d)| SpecMachine {
            name: s.name.clone(),
            syntax: s.form.syntax().into(),
            text: s.form.text().into(),
            min_probability: s.min_probability,
            initial: d.initial().as_u32(),
            accepting: d.accepting().to_vec(),
            next: (0..d.num_states())
                .map(|q| {
                    (0..nsym).map(|y| d.next(automaton::DfaState::new(q), automaton::Letter::new(y)).as_u32()).collect()
                })
                .collect(),
        })
        .collect()
}

impl Plan {
    /// The optimal policy as a controller over the original model (see the module docs).
    ///
    /// # Errors
    /// [`Error::Internal`] when the plan has no optimal policy.
    pub fn policy_file(&self) -> Result<PolicyFile, Error> {
        let policy = self
            .policy()
            .ok_or_else(|| Error::Internal { stage: Stage::Solve, message: "the plan has no optimal policy".into() })?;
        let (model, alphabet, specs) = self.header();
        Ok(PolicyFile {
            format: POLICY_FORMAT.into(),
            version: POLICY_VERSION,
            model,
            alphabet,
            specs,
            rules: self.rules(policy),
        })
    }
}

impl Plan {
    /// What policy and plans files share: the model's fingerprint, its label alphabet, the specs' DFAs.
    fn header(&self) -> (ModelFingerprint, Vec<Vec<String>>, Vec<SpecMachine>) {
        let model = &self.model.model;
        let labels = model.labels();
        let alphabet = labels
            .symbols()
            .iter()
            .map(|set| set.iter().map(|p| labels.props()[p.as_usize()].clone()).collect())
            .collect();
        (fingerprint(model), alphabet, machines(self))
    }

    /// One rule per non-goal product state that has an action under `policy`.
    fn rules(&self, policy: &Policy) -> Vec<Rule> {
        let pm = self.product.model();
        let fallback = &self.solution.fallback;
        let mut rules = Vec::new();
        for x in 0..pm.num_states() {
            let xid = StateId::new(x);
            if pm.is_goal(xid) {
                continue;
            }
            let (choices, probs) = policy.distribution(xid);
            if choices.is_empty() {
                continue;
            }
            rules.push(Rule {
                state: self.product.origin(xid).as_usize() as u64,
                memory: (0..self.product.num_specs()).map(|j| self.product.dfa_state(xid, j).as_u32()).collect(),
                actions: choices
                    .iter()
                    .zip(probs)
                    .map(|(&c, &p)| ActionProbability { action: pm.action_name(c).to_string(), probability: p })
                    .collect(),
                fallback: fallback.get(x).copied().unwrap_or(false),
            });
        }
        rules
    }

    /// The decomposition's answer as deterministic plans with their weights (`None` for the LP method, whose
    /// answer is not such a mixture, and without an optimal policy).
    pub fn plans_file(&self) -> Option<PlansFile> {
        if self.policy().is_none() || self.solution.plans.is_empty() {
            return None;
        }
        let plans =
            self.solution.plans.iter().map(|(w, p)| WeightedPlan { weight: *w, rules: self.rules(p) }).collect();
        let (model, alphabet, specs) = self.header();
        Some(PlansFile { format: PLANS_FORMAT.into(), version: POLICY_VERSION, model, alphabet, specs, plans })
    }
}

/// The `format` of a plans file.
pub const PLANS_FORMAT: &str = "lcmdp-plans";

/// plans.json: the optimal policy as a mixture of deterministic plans. Executing "draw plan `i` at the start
/// with probability `weight`, then follow it" has the same expected costs and spec probabilities as the
/// randomized policy of policy.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlansFile {
    /// Always `lcmdp-plans`.
    pub format: String,
    /// The layout's version: [`POLICY_VERSION`].
    pub version: u32,
    /// The model the plans were computed on.
    pub model: ModelFingerprint,
    /// The model's label alphabet.
    pub alphabet: Vec<Vec<String>>,
    /// The specs and their DFAs (the memory).
    pub specs: Vec<SpecMachine>,
    /// The plans.
    pub plans: Vec<WeightedPlan>,
}

/// One deterministic plan and its weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WeightedPlan {
    /// The probability of drawing it at the start.
    pub weight: f64,
    /// Its rules: one action of probability 1 per (state, memory).
    pub rules: Vec<Rule>,
}

impl PlansFile {
    /// Plan `i` as a policy file of its own.
    pub fn plan(&self, i: usize) -> Option<PolicyFile> {
        Some(PolicyFile {
            format: POLICY_FORMAT.into(),
            version: self.version,
            model: self.model.clone(),
            alphabet: self.alphabet.clone(),
            specs: self.specs.clone(),
            rules: self.plans.get(i)?.rules.clone(),
        })
    }
}

/// Runs a [`PlansFile`]: draws one deterministic plan at the start, then follows it.
#[derive(Debug, Clone)]
pub struct MixtureController {
    plans: Vec<Controller>,
    cumulative: Vec<f64>,
}

impl MixtureController {
    /// Checks every plan of `file` against `model`.
    ///
    /// # Errors
    /// As [`Controller::new`], naming `plans[i]`; weights that are not a distribution.
    pub fn new(file: &PlansFile, model: &Lcmdp) -> Result<MixtureController, Error> {
        let mut plans = Vec::with_capacity(file.plans.len());
        let mut cumulative = Vec::with_capacity(file.plans.len());
        let mut total = 0.0;
        for (i, p) in file.plans.iter().enumerate() {
            let c = Controller::new(file.plan(i).unwrap_or_else(|| unreachable!()), model).map_err(|e| match e {
                Error::Field { file, field, message } => {
                    Error::Field { file, field: format!("plans[{i}].{field}"), message }
                }
                other => other,
            })?;
            if !(p.weight.is_finite() && p.weight >= 0.0) {
                return Err(Error::Field {
                    file: "<plans>".into(),
                    field: format!("plans[{i}].weight"),
                    message: format!("{} is not a probability", p.weight),
                });
            }
            total += p.weight;
            plans.push(c);
            cumulative.push(total);
        }
        if plans.is_empty() || (total - 1.0).abs() > 1e-6 {
            return Err(Error::Field {
                file: "<plans>".into(),
                field: "plans".into(),
                message: format!("the weights sum to {total}, not 1"),
            });
        }
        Ok(MixtureController { plans, cumulative })
    }

    /// Draws the plan to follow in this run.
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> &Controller {
        let total = self.cumulative.last().copied().unwrap_or(1.0);
        let u: f64 = rng.random::<f64>() * total;
        let k = self.cumulative.iter().position(|&c| u < c).unwrap_or(self.plans.len() - 1);
        &self.plans[k]
    }

    /// The plans, in the file's order, with their weights.
    pub fn plans(&self) -> impl Iterator<Item = (f64, &Controller)> {
        let mut prev = 0.0;
        self.cumulative.iter().zip(&self.plans).map(move |(&c, p)| {
            let w = c - prev;
            prev = c;
            (w, p)
        })
    }
}

impl PolicyFile {
    /// The flat table: `state,memory,action,probability,fallback`, one line per action of a rule; the memory is
    /// the DFA states joined by `;`.
    pub fn to_csv(&self) -> String {
        use std::fmt::Write;
        let mut out = String::from("state,memory,action,probability,fallback\n");
        for r in &self.rules {
            let memory: Vec<String> = r.memory.iter().map(|q| q.to_string()).collect();
            for a in &r.actions {
                let _ = writeln!(out, "{},{},{},{},{}", r.state, memory.join(";"), a.action, a.probability, r.fallback);
            }
        }
        out
    }

    /// Reads a policy file.
    ///
    /// # Errors
    /// See [`read_file`]; a plans file is an error here.
    pub fn read(path: &Path) -> Result<PolicyFile, Error> {
        match read_file(path)? {
            Written::Policy(f) => Ok(f),
            Written::Plans(_) => Err(Error::Syntax {
                file: path.display().to_string(),
                line: None,
                message: format!("a plans file, expected a policy file (\"format\": \"{POLICY_FORMAT}\")"),
            }),
        }
    }
}

/// A policy file or a plans file, as [`read_file`] found it.
#[derive(Debug, Clone, PartialEq)]
pub enum Written {
    /// `lcmdp-policy`.
    Policy(PolicyFile),
    /// `lcmdp-plans`.
    Plans(PlansFile),
}

/// Reads a policy or a plans file, telling them apart by their `format`.
///
/// # Errors
/// [`Error::Read`] or [`Error::Syntax`]: not JSON, another format or version (said so before any missing key),
/// a missing or malformed key.
pub fn read_file(path: &Path) -> Result<Written, Error> {
    let file = path.display().to_string();
    let text = crate::experiment::read_text(path, MAX_POLICY_BYTES)?;
    let syntax = |line: Option<usize>, message: String| Error::Syntax { file: file.clone(), line, message };
    #[derive(Deserialize)]
    struct Header {
        format: Option<String>,
        version: Option<u32>,
    }
    let header: Header = serde_json::from_str(&text).map_err(|e| syntax(Some(e.line()), e.to_string()))?;
    let kind = match header.format.as_deref() {
        Some(POLICY_FORMAT) => "policy",
        Some(PLANS_FORMAT) => "plans",
        _ => {
            return Err(syntax(
                None,
                format!("not a policy file: expected \"format\": \"{POLICY_FORMAT}\" or \"{PLANS_FORMAT}\""),
            ));
        }
    };
    if header.version != Some(POLICY_VERSION) {
        return Err(syntax(
            None,
            format!(
                "{kind} file version {} is not supported; this planner reads version {POLICY_VERSION}",
                header.version.map_or("(none)".into(), |v| v.to_string())
            ),
        ));
    }
    let parsed = if kind == "policy" {
        serde_json::from_str(&text).map(Written::Policy)
    } else {
        serde_json::from_str(&text).map(Written::Plans)
    };
    parsed.map_err(|e| syntax(Some(e.line()), e.to_string()))
}

/// Errors of checking a file against a model name the file.
fn in_file(path: &Path) -> impl Fn(Error) -> Error + '_ {
    move |e| match e {
        Error::Field { field, message, .. } => Error::Field { file: path.display().to_string(), field, message },
        other => other,
    }
}

/// One drawn action: its name and the model choice it is in the current state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Action<'a> {
    /// The action's name.
    pub name: &'a str,
    /// The choice of the model it selects.
    pub choice: ChoiceId,
}

/// The controller's memory: one DFA state per spec.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Memory(Vec<u32>);

impl Memory {
    /// A memory of these DFA states, one per spec.
    pub fn from_states(states: Vec<u32>) -> Self {
        Memory(states)
    }

    /// The DFA states, one per spec.
    pub fn states(&self) -> &[u32] {
        &self.0
    }
}

/// A loaded policy, checked against its model and ready to step.
#[derive(Debug, Clone)]
pub struct Controller {
    file: PolicyFile,
    /// The alphabet symbol of every model state.
    symbol: Vec<u32>,
    /// (state, memory code) -> rule.
    index: HashMap<(u64, u64), usize>,
    /// Per rule: its choices and cumulative probabilities.
    picks: Vec<Vec<(ChoiceId, f64)>>,
    radix: Vec<u64>,
}

impl Controller {
    /// Reads `path` and checks it against `model`.
    ///
    /// # Errors
    /// See [`PolicyFile::read`] and [`Controller::new`]; errors name the file.
    pub fn load(path: &Path, model: &Lcmdp) -> Result<Controller, Error> {
        Controller::new(PolicyFile::read(path)?, model).map_err(in_file(path))
    }

    /// Checks `file` against `model` (size and hash, then every table and rule) and indexes it.
    ///
    /// # Errors
    /// [`Error::Field`] naming the part of the file that does not fit: `model.hash` for another model, a rule's
    /// state, memory or action that the model or the DFAs do not have.
    pub fn new(file: PolicyFile, model: &Lcmdp) -> Result<Controller, Error> {
        let bad = |field: String, message: String| Err(Error::Field { file: "<policy>".into(), field, message });
        let here = fingerprint(model);
        if (file.model.states, file.model.choices, file.model.transitions)
            != (here.states, here.choices, here.transitions)
        {
            return bad(
                "model".into(),
                format!(
                    "the policy is for a model of {} states, {} choices and {} transitions, this one has {}, {} and {}",
                    file.model.states,
                    file.model.choices,
                    file.model.transitions,
                    here.states,
                    here.choices,
                    here.transitions
                ),
            );
        }
        if file.model.hash != here.hash {
            return bad(
                "model.hash".into(),
                format!("the policy is for another model ({}; this one is {})", file.model.hash, here.hash),
            );
        }
        let labels = model.labels();
        let nsym = labels.symbols().len();
        if file.alphabet.len() != nsym {
            return bad("alphabet".into(), format!("{} symbols, the model has {nsym}", file.alphabet.len()));
        }
        let mut radix = Vec::with_capacity(file.specs.len());
        let mut code_space: u64 = 1;
        for (j, s) in file.specs.iter().enumerate() {
            let nq = s.accepting.len();
            let ok = nq > 0
                && (s.initial as usize) < nq
                && s.next.len() == nq
                && s.next.iter().all(|row| row.len() == nsym && row.iter().all(|&q| (q as usize) < nq));
            if !ok {
                return bad(
                    format!("specs[{j}]"),
                    format!("the DFA of '{}' is not a complete table over {nsym} symbols", s.name),
                );
            }
            code_space = match code_space.checked_mul(nq as u64) {
                Some(c) => c,
                None => return bad("specs".into(), "too many DFA states in all".into()),
            };
            radix.push(nq as u64);
        }
        let mut index = HashMap::with_capacity(file.rules.len());
        let mut picks = Vec::with_capacity(file.rules.len());
        for (i, r) in file.rules.iter().enumerate() {
            let at = format!("rules[{i}]");
            if r.state >= here.states {
                return bad(at, format!("state {} is not a state of the model", r.state));
            }
            if r.memory.len() != radix.len() || r.memory.iter().zip(&radix).any(|(&q, &n)| u64::from(q) >= n) {
                return bad(at, format!("memory {:?} is not a tuple of DFA states", r.memory));
            }
            let sid = StateId::new(r.state as usize);
            let mut list = Vec::with_capacity(r.actions.len());
            let mut total = 0.0;
            for a in &r.actions {
                let Some(c) = model.choice_range(sid).map(ChoiceId::new).find(|&c| model.action_name(c) == a.action)
                else {
                    return bad(at, format!("state {} has no action '{}'", r.state, a.action));
                };
                if !(a.probability.is_finite() && a.probability >= 0.0) {
                    return bad(at, format!("{} is not a probability", a.probability));
                }
                total += a.probability;
                list.push((c, total));
            }
            if list.is_empty() || (total - 1.0).abs() > 1e-6 {
                return bad(at, format!("the action probabilities sum to {total}, not 1"));
            }
            if index.insert((r.state, code(&r.memory, &radix)), i).is_some() {
                return bad(at, format!("a second rule for state {} with memory {:?}", r.state, r.memory));
            }
            picks.push(list);
        }
        let symbol = (0..model.num_states()).map(|s| labels.symbol(StateId::new(s)).as_u32()).collect();
        Ok(Controller { file, symbol, index, picks, radix })
    }

    /// The file it was loaded from.
    pub fn file(&self) -> &PolicyFile {
        &self.file
    }

    /// The memory at the start, in model state `initial`: each DFA's initial state advanced by its label.
    pub fn start(&self, initial: StateId) -> Memory {
        let y = self.symbol[initial.as_usize()] as usize;
        Memory(self.file.specs.iter().map(|s| s.next[s.initial as usize][y]).collect())
    }

    /// Advances the memory by the label of the state just entered.
    pub fn observe(&self, next: StateId, memory: &mut Memory) {
        let y = self.symbol[next.as_usize()] as usize;
        for (q, s) in memory.0.iter_mut().zip(&self.file.specs) {
            *q = s.next[*q as usize][y];
        }
    }

    /// The rule for `state` with `memory`: its index in the file, or `None` (a goal state, or a state the plan
    /// never reaches with this memory).
    pub fn rule(&self, state: StateId, memory: &Memory) -> Option<usize> {
        self.index.get(&(state.as_usize() as u64, code(&memory.0, &self.radix))).copied()
    }

    /// Draws the action to take in `state` with `memory`; `None` where there is no rule (see [`Self::rule`]).
    pub fn act<R: Rng + ?Sized>(&self, state: StateId, memory: &Memory, rng: &mut R) -> Option<Action<'_>> {
        let i = self.rule(state, memory)?;
        let list = &self.picks[i];
        let u: f64 = rng.random::<f64>() * list.last().map_or(1.0, |l| l.1);
        let k = list.iter().position(|&(_, acc)| u < acc).unwrap_or(list.len() - 1);
        Some(Action { name: &self.file.rules[i].actions[k].action, choice: list[k].0 })
    }

    /// Whether spec `j` accepts with this memory (read it at a goal state: the spec holds on the trajectory).
    pub fn accepting(&self, memory: &Memory, j: usize) -> bool {
        self.file.specs[j].accepting[memory.0[j] as usize]
    }

    /// The controller as a stationary policy on `product` (built from the same model and the same DFAs): what
    /// exact evaluation needs. Product states without a rule (goal states) get none.
    ///
    /// # Errors
    /// [`Error::Field`] when a reachable non-goal product state has no rule, or the product's DFAs are not the
    /// file's.
    pub fn product_policy(&self, product: &Product, automata: &[automaton::Dfa]) -> Result<Policy, Error> {
        let bad = |field: &str, message: String| Error::Field { file: "<policy>".into(), field: field.into(), message };
        if automata.len() != self.file.specs.len() {
            return Err(bad(
                "specs",
                format!("{} specs, the experiment has {}", self.file.specs.len(), automata.len()),
            ));
        }
        for (j, (s, d)) in self.file.specs.iter().zip(automata).enumerate() {
            let same = d.num_states() == s.accepting.len()
                && d.initial().as_u32() == s.initial
                && d.accepting() == s.accepting.as_slice()
                && s.next.iter().enumerate().all(|(q, row)| {
                    row.iter()
                        .enumerate()
                        .all(|(y, &t)| d.next(automaton::DfaState::new(q), automaton::Letter::new(y)).as_u32() == t)
                });
            if !same {
                return Err(bad(
                    &format!("specs[{j}]"),
                    format!(
                        "the DFA of '{}' is not the experiment's spec {j}: plan and replay with the same specs",
                        s.name
                    ),
                ));
            }
        }
        let pm = product.model();
        let mut lists: Vec<Vec<(ChoiceId, f64)>> = vec![Vec::new(); pm.num_states()];
        let mut memory = vec![0u32; product.num_specs()];
        for (x, list) in lists.iter_mut().enumerate() {
            let xid = StateId::new(x);
            if pm.is_goal(xid) {
                continue;
            }
            for (j, q) in memory.iter_mut().enumerate() {
                *q = product.dfa_state(xid, j).as_u32();
            }
            let s = product.origin(xid);
            let Some(&i) = self.index.get(&(s.as_usize() as u64, code(&memory, &self.radix))) else {
                return Err(bad("rules", format!("no rule for state {} with memory {memory:?}", s.as_usize())));
            };
            let mut prev = 0.0;
            for &(c, acc) in &self.picks[i] {
                let pc = pm.choice_range(xid).map(ChoiceId::new).find(|&pc| product.model_choice(xid, pc) == c);
                let pc = pc.ok_or_else(|| bad("rules", format!("rule {i}: a choice the product does not have")))?;
                list.push((pc, acc - prev));
                prev = acc;
            }
        }
        Policy::from_lists(pm, &lists)
            .map_err(|e| Error::Internal { stage: Stage::Evaluate, message: format!("the controller's policy: {e}") })
    }
}

/// The mixed-radix code of a memory tuple.
fn code(memory: &[u32], radix: &[u64]) -> u64 {
    memory.iter().zip(radix).fold(0u64, |acc, (&q, &n)| acc * n + u64::from(q))
}

/// What a replay measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplayReport {
    /// The policy file's model hash.
    pub model_hash: String,
    /// Rules in the file (of all plans, for a plans file).
    pub rules: u64,
    /// The controller evaluated exactly on the product of the experiment's model with the file's DFAs.
    pub evaluation: crate::report::EvaluationReport,
    /// The controller run step by step on the model (its own seeded loop, not `sim`); `null` with no
    /// trajectories.
    pub simulation: Option<ReplaySimulation>,
}

/// The controller's own simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplaySimulation {
    /// Trajectories run.
    pub trajectories: u64,
    /// The seed.
    pub seed: u64,
    /// Trajectories stopped at the step cap.
    pub truncated: u64,
    /// Trajectories that reached a state with no rule before a goal.
    pub off_policy: u64,
    /// Per cost name: mean total with its 95% interval.
    pub costs: std::collections::BTreeMap<String, crate::report::MeanReport>,
    /// Per spec name: how often it held.
    pub specs: std::collections::BTreeMap<String, crate::report::SatisfactionReport>,
}

/// Runs `trajectories` trajectories of `controller` on `model`, each with its own generator
/// ([`sim::trajectory_rng`] of `seed` and its index; one thread, so the result is the same everywhere).
pub fn simulate(
    model: &Lcmdp,
    controller: &Controller,
    trajectories: usize,
    seed: u64,
    max_steps: usize,
) -> ReplaySimulation {
    simulate_with(model, &controller.file.specs, &|_| controller, trajectories, seed, max_steps)
}

/// Like [`simulate`], with a mixture of plans: each trajectory first draws its plan.
pub fn simulate_mixture(
    model: &Lcmdp,
    mixture: &MixtureController,
    trajectories: usize,
    seed: u64,
    max_steps: usize,
) -> ReplaySimulation {
    let specs = &mixture.plans[0].file.specs; // every plan has the file's specs; `new` refuses an empty mixture
    simulate_with(model, specs, &|rng| mixture.draw(rng), trajectories, seed, max_steps)
}

type Pick<'c> = dyn Fn(&mut rand_pcg::Pcg64Mcg) -> &'c Controller + 'c;

fn simulate_with<'c>(
    model: &Lcmdp,
    specs: &[SpecMachine],
    pick: &Pick<'c>,
    trajectories: usize,
    seed: u64,
    max_steps: usize,
) -> ReplaySimulation {
    let nk = model.cost_names().len();
    let nspec = specs.len();
    let mut totals: Vec<Vec<f64>> = vec![Vec::with_capacity(trajectories.min(1 << 20)); nk];
    let mut satisfied = vec![0usize; nspec];
    let (mut truncated, mut off_policy) = (0u64, 0u64);
    for t in 0..trajectories {
        let mut rng = sim::trajectory_rng(seed, t as u64);
        let controller = pick(&mut rng);
        let draw = |rng: &mut rand_pcg::Pcg64Mcg, items: &mut dyn Iterator<Item = (usize, f64)>| -> usize {
            let u: f64 = rng.random();
            let mut acc = 0.0;
            let mut last = 0;
            for (i, p) in items {
                acc += p;
                last = i;
                if u < acc {
                    return i;
                }
            }
            last
        };
        let init = model.initial();
        let mut state = init[draw(&mut rng, &mut init.iter().map(|&(_, p)| p).enumerate())].0;
        let mut memory = controller.start(state);
        let mut cost = vec![0.0; nk];
        let mut steps = 0;
        loop {
            if model.is_goal(state) {
                for (j, k) in satisfied.iter_mut().enumerate() {
                    *k += usize::from(controller.accepting(&memory, j));
                }
                break;
            }
            if steps >= max_steps {
                truncated += 1;
                break;
            }
            let Some(action) = controller.act(state, &memory, &mut rng) else {
                off_policy += 1;
                break;
            };
            for (k, c) in cost.iter_mut().enumerate() {
                *c += model.cost(action.choice, lcmdp::CostId::new(k));
            }
            let (ts, ps) = model.successors(action.choice);
            let k = draw(&mut rng, &mut ps.iter().copied().enumerate());
            state = StateId::new(ts[k] as usize);
            controller.observe(state, &mut memory);
            steps += 1;
        }
        for (v, c) in totals.iter_mut().zip(cost) {
            v.push(c);
        }
    }
    let n = trajectories.max(1);
    let two = trajectories >= 2;
    let costs = model
        .cost_names()
        .iter()
        .zip(&totals)
        .map(|(name, v)| {
            let s = sim::Summary::from_samples(v);
            let mean = crate::report::MeanReport {
                mean: s.mean,
                std_dev: two.then_some(s.std_dev),
                ci95: two.then_some(s.ci95),
            };
            (name.clone(), mean)
        })
        .collect();
    let specs = specs
        .iter()
        .zip(&satisfied)
        .map(|(s, &k)| {
            let p = sim::Proportion::wilson(k, n);
            (s.name.clone(), crate::report::SatisfactionReport { satisfied: k as u64, probability: p.p, ci95: p.ci95 })
        })
        .collect();
    ReplaySimulation { trajectories: trajectories as u64, seed, truncated, off_policy, costs, specs }
}

/// Replays the policy file `policy` on the experiment's model without solving anything: builds the model,
/// loads and checks the controller against it, builds the DFAs and the reachable product (checking that the
/// DFAs are the file's), evaluates the controller exactly, and runs `trajectories` trajectories of it step by
/// step (`exp.simulation.seed`, `max_steps`).
///
/// # Errors
/// Bad input of the experiment, a policy file that is malformed or does not fit it, or a failed evaluation.
pub fn replay(exp: &crate::Experiment, policy: &Path, trajectories: usize) -> Result<ReplayReport, Error> {
    if trajectories > crate::experiment::MAX_TRAJECTORIES {
        return Err(Error::Field {
            file: exp.file_name(),
            field: "trajectories".into(),
            message: format!("{trajectories} is more than the limit of {}", crate::experiment::MAX_TRAJECTORIES),
        });
    }
    let mut p = crate::Pipeline::new(exp);
    let m = p.model()?;
    let written = read_file(policy)?;
    let automata = p.automata(&m)?;
    let product = p.product(&m, &automata, product::ProductMode::Reachable)?;
    let names: Vec<&String> = exp.specs.iter().map(|s| &s.name).collect();
    let (evaluation, simulation, hash, rules) = match written {
        Written::Policy(file) => {
            let controller = Controller::new(file, &m.model).map_err(in_file(policy))?;
            let e = p.evaluate(&product, &controller.product_policy(&product, &automata)?)?;
            let sim = (trajectories > 0)
                .then(|| simulate(&m.model, &controller, trajectories, exp.simulation.seed, exp.simulation.max_steps));
            let rules = controller.file.rules.len() as u64;
            (e, sim, controller.file.model.hash.clone(), rules)
        }
        Written::Plans(file) => {
            let mixture = MixtureController::new(&file, &m.model).map_err(in_file(policy))?;
            // The mixture's exact values: the weighted sum of each plan's.
            let mut total: Option<sim::Evaluation> = None;
            for (w, c) in mixture.plans() {
                let e = p.evaluate(&product, &c.product_policy(&product, &automata)?)?;
                match &mut total {
                    None => {
                        let mut first = e;
                        first.costs.iter_mut().for_each(|v| *v *= w);
                        first.reach_probabilities.iter_mut().for_each(|v| *v *= w);
                        first.absorption_probability *= w;
                        total = Some(first);
                    }
                    Some(t) => {
                        t.costs.iter_mut().zip(&e.costs).for_each(|(a, b)| *a += w * b);
                        t.reach_probabilities.iter_mut().zip(&e.reach_probabilities).for_each(|(a, b)| *a += w * b);
                        t.absorption_probability += w * e.absorption_probability;
                        let bounds = t.error_bounds.costs.iter_mut().zip(&e.error_bounds.costs);
                        bounds.for_each(|(a, b)| *a = a.max(*b));
                    }
                }
            }
            let e = total.ok_or_else(|| Error::Field {
                file: policy.display().to_string(),
                field: "plans".into(),
                message: "no plan".into(),
            })?;
            let sim = (trajectories > 0).then(|| {
                simulate_mixture(&m.model, &mixture, trajectories, exp.simulation.seed, exp.simulation.max_steps)
            });
            let rules = file.plans.iter().map(|p| p.rules.len() as u64).sum();
            (e, sim, file.model.hash.clone(), rules)
        }
    };
    Ok(ReplayReport {
        model_hash: hash,
        rules,
        evaluation: crate::report::EvaluationReport::new(&evaluation, m.model.cost_names(), &names),
        simulation,
    })
}
