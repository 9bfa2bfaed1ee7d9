//! The policy file format: policy.json (`lcmdp-policy`), plans.json (`lcmdp-plans`) and policy.csv, written
//! from a [`Plan`] and read back with their format and version checked.

use std::path::Path;

use lcmdp::{ChoiceId, Lcmdp, Policy, StateId};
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

pub(super) fn fingerprint(model: &Lcmdp) -> ModelFingerprint {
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
    plan.task
        .specs()
        .iter()
        .map(|s| (s, s.dfa()))
        .map(|(s, d)| SpecMachine {
            name: s.name().to_string(),
            syntax: s.form().syntax().into(),
            text: s.form().text().into(),
            min_probability: s.min_probability(),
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
pub(super) fn in_file(path: &Path) -> impl Fn(Error) -> Error + '_ {
    move |e| match e {
        Error::Field { field, message, .. } => Error::Field { file: path.display().to_string(), field, message },
        other => other,
    }
}
