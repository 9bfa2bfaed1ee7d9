//! The policy file format: policy.json (`lcmdp-policy`), plans.json (`lcmdp-plans`) and policy.csv, written
//! from a [`Plan`] and read back with their format and version checked.

use std::path::Path;

use lcmdp::{ChoiceId, Lcmdp, Policy, StateId};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::{Error, Plan, Stage};

/// The `format` of a policy file.
pub const POLICY_FORMAT: &str = "lcmdp-policy";
/// The `version` of the policy file's layout that this planner writes. Version 2 numbers each action's choice
/// within its state ([`ActionProbability::choice`]): a DRN model may give two choices of one state the same
/// name. Version 1 files (names only) are still read where the names are unambiguous.
pub const POLICY_VERSION: u32 = 2;

/// The versions of the policy file's layout this planner reads.
pub const READ_VERSIONS: [u32; 2] = [1, 2];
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
    /// The choice it is: its index among the state's choices, from 0, in the model's order (version 2; absent
    /// in version 1 files, which name actions only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub choice: Option<u32>,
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
        let model = &self.model.model;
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
                    .map(|(&c, &p)| {
                        let origin = self.product.origin(xid);
                        let mc = self.product.model_choice(xid, c).as_usize();
                        let local = mc - model.choice_range(origin).start;
                        ActionProbability {
                            action: pm.action_name(c).to_string(),
                            choice: Some(local as u32),
                            probability: p,
                        }
                    })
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
    /// The flat table: `state,memory,action,choice,probability,fallback`, one line per action of a rule; the
    /// memory is the DFA states joined by `;`, `choice` the action's index among the state's choices (empty for a
    /// version 1 file). Fields that hold a comma, a quote or a line break are quoted (RFC 4180).
    pub fn to_csv(&self) -> String {
        let mut out = Vec::new();
        // Writing to a Vec cannot fail, and the fields are UTF-8.
        let _ = self.write_csv(&mut out);
        String::from_utf8(out).unwrap_or_default()
    }

    /// Writes [`PolicyFile::to_csv`]'s table to `w`, one record at a time.
    ///
    /// # Errors
    /// The errors of `w`.
    pub fn write_csv(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        let mut csv = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(w);
        csv.write_record(["state", "memory", "action", "choice", "probability", "fallback"])?;
        let mut memory = String::new();
        for r in &self.rules {
            memory.clear();
            for (i, q) in r.memory.iter().enumerate() {
                if i > 0 {
                    memory.push(';');
                }
                memory.push_str(&q.to_string());
            }
            let (state, fallback) = (r.state.to_string(), r.fallback.to_string());
            for a in &r.actions {
                let choice = a.choice.map_or_else(String::new, |c| c.to_string());
                let probability = a.probability.to_string();
                csv.write_record([&state, &memory, &a.action, &choice, &probability, &fallback])?;
            }
        }
        csv.flush()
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
    let read_err = |source: std::io::Error| Error::Read { file: file.clone(), source };
    let syntax = |line: Option<usize>, message: String| Error::Syntax { file: file.clone(), line, message };
    let json_err = |e: serde_json::Error| {
        if e.is_io() { read_err(std::io::Error::other(e.to_string())) } else { syntax(Some(e.line()), e.to_string()) }
    };
    // Two streaming passes over the file, no copy of its text in memory: the header (every other key skipped),
    // then the whole file as the format and version it says.
    let open =
        || lcmdp::files::open_bounded(path, MAX_POLICY_BYTES).map(|f| std::io::BufReader::with_capacity(1 << 16, f));
    #[derive(Deserialize)]
    struct Header {
        format: Option<String>,
        version: Option<u32>,
    }
    let header: Header = serde_json::from_reader(open().map_err(read_err)?).map_err(json_err)?;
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
    let version = match header.version {
        Some(v) if READ_VERSIONS.contains(&v) => v,
        v => {
            return Err(syntax(
                None,
                format!(
                    "{kind} file version {} is not supported; this planner reads versions 1 and {POLICY_VERSION}",
                    v.map_or("(none)".into(), |v| v.to_string())
                ),
            ));
        }
    };
    let reader = open().map_err(read_err)?;
    let parsed = if kind == "policy" {
        serde_json::from_reader(reader).map(Written::Policy)
    } else {
        serde_json::from_reader(reader).map(Written::Plans)
    };
    let written = parsed.map_err(json_err)?;
    // Version 2 numbers every action's choice; version 1 names them only.
    let rules: Vec<(String, &[Rule])> = match &written {
        Written::Policy(p) => vec![(String::new(), &p.rules[..])],
        Written::Plans(p) => p.plans.iter().enumerate().map(|(i, w)| (format!("plans[{i}]."), &w.rules[..])).collect(),
    };
    for (prefix, rules) in rules {
        for (i, r) in rules.iter().enumerate() {
            if let Some(k) = r.actions.iter().position(|a| a.choice.is_some() != (version >= 2)) {
                let message = if version >= 2 {
                    "missing `choice` (version 2 numbers every action's choice)".to_string()
                } else {
                    "`choice` in a version 1 file (it has names only; version 2 numbers choices)".to_string()
                };
                return Err(Error::Field { file, field: format!("{prefix}rules[{i}].actions[{k}]"), message });
            }
        }
    }
    Ok(written)
}

/// Errors of checking a file against a model name the file.
pub(super) fn in_file(path: &Path) -> impl Fn(Error) -> Error + '_ {
    move |e| match e {
        Error::Field { field, message, .. } => Error::Field { file: path.display().to_string(), field, message },
        other => other,
    }
}
