//! The policy file format: policy.json (`lcmdp-policy`), plans.json (`lcmdp-plans`) and policy.csv, written
//! from a [`Plan`] and read back with their format and version checked.

use std::collections::HashMap;
use std::path::Path;

use lcmdp::{ChoiceId, Lcmdp, Policy, StateId};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::{Error, Plan, Stage};

/// The `format` of a policy file.
pub const POLICY_FORMAT: &str = "lcmdp-policy";
/// The newest `version` of the policy file's layout, which this planner writes for a policy whose memory holds
/// budget counters ([`PolicyFile::counters`], [`SpecMachine::within`]); a policy without them is written as
/// version 2, which readers of version 2 read unchanged. Version 2 numbers each action's choice within its
/// state ([`ActionProbability::choice`]): a DRN model may give two choices of one state the same name. Version
/// 1 files (names only) are still read where the names are unambiguous.
pub const POLICY_VERSION: u32 = 3;

/// The version written for a policy without budget counters.
pub(super) const VERSION_WITHOUT_COUNTERS: u32 = 2;

/// The versions of the policy file's layout this planner reads.
pub(super) const READ_VERSIONS: [u32; 3] = [1, 2, 3];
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
    /// The specs, with their DFAs over the alphabet; the memory is one DFA state per spec, in this order, then
    /// one value per budget counter.
    pub specs: Vec<SpecMachine>,
    /// The budget counters of the memory, after the DFA states (version 3; none in earlier versions).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub counters: Vec<CounterMachine>,
    /// One rule per reachable non-goal (state, memory) of the product.
    pub rules: Vec<Rule>,
}

/// A budget counter of the memory (version 3): the units of one cost spent so far, `0..=budget`, or
/// `budget + 1` (*over*) once no goal can be reached within the budget. It starts at 0 in model state `s`, or
/// over when `to_goal[s] > budget`. After choice `c` into state `t` a value `v` becomes over when it was over
/// or when `v + units[c] + to_goal[t] > budget`, else `v + units[c]`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CounterMachine {
    /// The counter's name: the cost and its budget, `length<=150`.
    pub name: String,
    /// The model's cost it counts.
    pub cost: String,
    /// The budget, in units.
    pub budget: u32,
    /// Per model choice, in the model's choice order: its cost in units (at most `budget + 1`).
    pub units: Vec<u32>,
    /// Per model state: the fewest units a path of positive probability spends to reach a goal (4294967295
    /// where none is reachable).
    pub to_goal: Vec<u32>,
}

impl CounterMachine {
    /// The value meaning *over*: `budget + 1`.
    pub fn over(&self) -> u32 {
        self.budget.saturating_add(1)
    }

    /// The value at the start, in model state `s`.
    pub fn start(&self, s: StateId) -> u32 {
        if self.to_goal[s.as_usize()] > self.budget { self.over() } else { 0 }
    }

    /// The value after `c` into `t` from `v`.
    pub fn step(&self, v: u32, c: ChoiceId, t: StateId) -> u32 {
        if v >= self.over() {
            return self.over();
        }
        let n = u64::from(v) + u64::from(self.units[c.as_usize()]);
        if n + u64::from(self.to_goal[t.as_usize()]) > u64::from(self.budget) { self.over() } else { n as u32 }
    }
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
    /// The budget counter ([`PolicyFile::counters`]) the spec is read within (version 3): at a goal it holds
    /// when the DFA accepts and that counter is not over.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub within: Option<u32>,
}

/// What to do in one model state with one memory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Rule {
    /// The model state.
    pub state: u64,
    /// The memory: one DFA state per spec, then one value per budget counter.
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

/// The version a file with these counters is written as: 3 with counters, else 2.
fn version_for(counters: &[CounterMachine]) -> u32 {
    if counters.is_empty() { VERSION_WITHOUT_COUNTERS } else { POLICY_VERSION }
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
            within: s.within().map(|i| i as u32),
        })
        .collect()
}

/// The budget counters of a plan's product, as the file holds them.
fn counter_machines(plan: &Plan) -> Vec<CounterMachine> {
    let model = &plan.model.model;
    plan.task
        .counters()
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let units = plan.product.counter_units(i).to_vec();
            CounterMachine {
                name: counter_name(c),
                cost: c.cost_name.clone(),
                budget: plan.product.counter_budget(i),
                to_goal: product::min_units_to_goal(model, &units),
                units,
            }
        })
        .collect()
}

/// A counter's name: `cost<=budget`.
pub(crate) fn counter_name(c: &crate::task::TaskCounter) -> String {
    format!("{}<={}", c.cost_name, c.budget)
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
        let (model, alphabet, specs, counters) = self.header();
        Ok(PolicyFile {
            format: POLICY_FORMAT.into(),
            version: version_for(&counters),
            model,
            alphabet,
            specs,
            counters,
            rules: self.rules(policy),
        })
    }
}

impl Plan {
    /// What policy and plans files share: the model's fingerprint, its label alphabet, the specs' DFAs, the
    /// budget counters.
    fn header(&self) -> (ModelFingerprint, Vec<Vec<String>>, Vec<SpecMachine>, Vec<CounterMachine>) {
        let model = &self.model.model;
        let labels = model.labels();
        let alphabet = labels
            .symbols()
            .iter()
            .map(|set| set.iter().map(|p| labels.props()[p.as_usize()].clone()).collect())
            .collect();
        (fingerprint(model), alphabet, machines(self), counter_machines(self))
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
                memory: self.product.memory(xid).to_vec(),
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
        let (model, alphabet, specs, counters) = self.header();
        let version = version_for(&counters);
        Some(PlansFile { format: PLANS_FORMAT.into(), version, model, alphabet, specs, counters, plans })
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
    /// The budget counters of the memory, after the DFA states (version 3).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub counters: Vec<CounterMachine>,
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
            counters: self.counters.clone(),
            rules: self.plans.get(i)?.rules.clone(),
        })
    }
}

impl PolicyFile {
    /// The flat table: `state,memory,action,choice,probability,fallback`, one line per action of a rule; the
    /// memory is the DFA states (then the counters' values) joined by `;`, `choice` the action's index among
    /// the state's choices (empty for a version 1 file). Fields that hold a comma, a quote or a line break are quoted (RFC 4180).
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

/// Which of the two formats a file says it is, and its version (the first pass of both readers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Policy,
    Plans,
}

/// What the errors of reading `path` look like: an I/O error, a syntax error at a line.
struct Reader<'a> {
    path: &'a Path,
    file: String,
}

impl<'a> Reader<'a> {
    fn new(path: &'a Path) -> Self {
        Reader { path, file: path.display().to_string() }
    }

    fn read_err(&self, source: std::io::Error) -> Error {
        Error::Read { file: self.file.clone(), source }
    }

    fn syntax(&self, line: Option<usize>, message: String) -> Error {
        Error::Syntax { file: self.file.clone(), line, message }
    }

    fn json_err(&self, e: serde_json::Error) -> Error {
        if e.is_io() {
            self.read_err(std::io::Error::other(e.to_string()))
        } else {
            self.syntax(Some(e.line()), e.to_string())
        }
    }

    /// A fresh buffered reader over the file, through the bounded reader (regular files of at most
    /// [`MAX_POLICY_BYTES`]).
    fn open(&self) -> Result<impl std::io::Read, Error> {
        lcmdp::files::open_bounded(self.path, MAX_POLICY_BYTES)
            .map(|f| std::io::BufReader::with_capacity(1 << 16, f))
            .map_err(|e| self.read_err(e))
    }

    /// The first pass: the format and version, every other key skipped; said before any missing key.
    fn kind(&self) -> Result<(Kind, u32), Error> {
        #[derive(Deserialize)]
        struct Header {
            format: Option<String>,
            version: Option<u32>,
        }
        let header: Header = serde_json::from_reader(self.open()?).map_err(|e| self.json_err(e))?;
        let (kind, name) = match header.format.as_deref() {
            Some(POLICY_FORMAT) => (Kind::Policy, "policy"),
            Some(PLANS_FORMAT) => (Kind::Plans, "plans"),
            _ => {
                return Err(self.syntax(
                    None,
                    format!("not a policy file: expected \"format\": \"{POLICY_FORMAT}\" or \"{PLANS_FORMAT}\""),
                ));
            }
        };
        match header.version {
            Some(v) if READ_VERSIONS.contains(&v) => Ok((kind, v)),
            v => Err(self.syntax(
                None,
                format!(
                    "{name} file version {} is not supported; this planner reads versions 1 to {POLICY_VERSION}",
                    v.map_or("(none)".into(), |v| v.to_string())
                ),
            )),
        }
    }
}

/// What is wrong with an action that breaks its version's rule about `choice`.
pub(super) fn choice_message(version: u32) -> &'static str {
    if version >= 2 {
        "missing `choice` (version 2 numbers every action's choice)"
    } else {
        "`choice` in a version 1 file (it has names only; version 2 numbers choices)"
    }
}

/// Version 2 numbers every action's choice, version 1 names actions only: the first action that breaks its
/// version's rule, as an error naming `PREFIXrules[i].actions[k]`.
fn check_choices<'r>(
    file: &str,
    version: u32,
    prefix: &str,
    rules: impl Iterator<Item = (usize, &'r [ActionProbability])>,
) -> Result<(), Error> {
    for (i, actions) in rules {
        if let Some(k) = actions.iter().position(|a| a.choice.is_some() != (version >= 2)) {
            let field = format!("{prefix}rules[{i}].actions[{k}]");
            return Err(Error::Field { file: file.into(), field, message: choice_message(version).into() });
        }
    }
    Ok(())
}

/// Reads a policy or a plans file, telling them apart by their `format`.
///
/// # Errors
/// [`Error::Read`] or [`Error::Syntax`]: not JSON, another format or version (said so before any missing key),
/// a missing or malformed key; [`Error::Field`] naming `rules[i].actions[k]` for an action without its
/// `choice` in a version 2 file, or with one in a version 1 file.
pub fn read_file(path: &Path) -> Result<Written, Error> {
    // Two streaming passes over the file, no copy of its text in memory: the header (every other key skipped),
    // then the whole file as the format and version it says.
    let r = Reader::new(path);
    let (kind, version) = r.kind()?;
    let reader = r.open()?;
    let written = match kind {
        Kind::Policy => serde_json::from_reader(reader).map(Written::Policy),
        Kind::Plans => serde_json::from_reader(reader).map(Written::Plans),
    }
    .map_err(|e| r.json_err(e))?;
    match &written {
        Written::Policy(p) => {
            check_choices(&r.file, version, "", p.rules.iter().map(|r| &r.actions[..]).enumerate())?;
        }
        Written::Plans(p) => {
            for (i, w) in p.plans.iter().enumerate() {
                let prefix = format!("plans[{i}].");
                check_choices(&r.file, version, &prefix, w.rules.iter().map(|r| &r.actions[..]).enumerate())?;
            }
        }
    }
    Ok(written)
}

/// What a policy or plans file says besides its rules: the model it is for, its alphabet and its specs.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Header {
    /// The layout's version (1 to 3).
    pub(super) version: u32,
    /// The model's fingerprint.
    pub(super) model: ModelFingerprint,
    /// The label alphabet.
    pub(super) alphabet: Vec<Vec<String>>,
    /// The specs and their DFAs.
    pub(super) specs: Vec<SpecMachine>,
    /// The budget counters.
    pub(super) counters: Vec<CounterMachine>,
}

/// One action of a [`RuleTable`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct TableAction {
    /// Its name: an index into [`RuleTable::names`].
    pub(super) name: u32,
    /// Its choice among the state's (version 2).
    pub(super) choice: Option<u32>,
    /// Its probability.
    pub(super) probability: f64,
}

/// The rules of a file, flat: what the controller is built from, without a `String` per action (each
/// distinct action name is kept once) or a `Vec` per rule. Filled one rule at a time, as the file is read.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct RuleTable {
    /// Per rule: the model state.
    pub(super) state: Vec<u64>,
    /// Per rule: where its memory ends in `memory` (it starts where the previous rule's ends).
    memory_end: Vec<u32>,
    memory: Vec<u32>,
    /// Per rule: where its actions end in `actions`.
    action_end: Vec<u32>,
    actions: Vec<TableAction>,
    /// The distinct action names with their indices, in order of first use (each name kept once).
    name_ids: HashMap<String, u32>,
}

impl RuleTable {
    /// Rules.
    pub(super) fn len(&self) -> usize {
        self.state.len()
    }

    /// Rule `i`'s memory.
    pub(super) fn memory(&self, i: usize) -> &[u32] {
        let start = if i == 0 { 0 } else { self.memory_end[i - 1] as usize };
        &self.memory[start..self.memory_end[i] as usize]
    }

    /// Rule `i`'s actions.
    pub(super) fn actions(&self, i: usize) -> &[TableAction] {
        let start = if i == 0 { 0 } else { self.action_end[i - 1] as usize };
        &self.actions[start..self.action_end[i] as usize]
    }

    /// Appends `rule`.
    ///
    /// # Errors
    /// More memory entries or actions in all than a `u32` counts (a file far above [`MAX_POLICY_BYTES`]).
    pub(super) fn push(&mut self, rule: &Rule) -> Result<(), String> {
        self.memory.extend_from_slice(&rule.memory);
        for a in &rule.actions {
            self.push_action(a)?;
        }
        self.end_rule(rule.state)
    }

    /// Appends an action to the rule being read (its name kept once).
    fn push_action(&mut self, a: &ActionProbability) -> Result<(), String> {
        let name = match self.name_ids.get(&a.action) {
            Some(&id) => id,
            None => {
                let id = u32::try_from(self.name_ids.len()).map_err(|_| too_many())?;
                self.name_ids.insert(a.action.clone(), id);
                id
            }
        };
        self.actions.push(TableAction { name, choice: a.choice, probability: a.probability });
        Ok(())
    }

    /// Ends the rule being read (its memory and actions are the entries pushed since the last rule).
    fn end_rule(&mut self, state: u64) -> Result<(), String> {
        self.memory_end.push(u32::try_from(self.memory.len()).map_err(|_| too_many())?);
        self.action_end.push(u32::try_from(self.actions.len()).map_err(|_| too_many())?);
        self.state.push(state);
        Ok(())
    }

    /// The distinct action names, by the index [`TableAction::name`] gives them (moved out of the table).
    pub(super) fn take_names(&mut self) -> Vec<String> {
        let mut names = vec![String::new(); self.name_ids.len()];
        for (name, id) in std::mem::take(&mut self.name_ids) {
            names[id as usize] = name;
        }
        names
    }

    /// The table of `rules`.
    pub(super) fn of(rules: &[Rule]) -> Result<RuleTable, String> {
        let mut t = RuleTable::default();
        for r in rules {
            t.push(r)?;
        }
        Ok(t)
    }
}

fn too_many() -> String {
    "more memory entries or actions in all than the reader counts".to_string()
}

/// The rules read one at a time into the table, each rule's memory and actions straight into its flat arrays:
/// no `Vec<Rule>` of the whole file, nor a `Vec` of one rule's memory or actions, is ever built. The keys,
/// types and errors are those of [`Rule`]'s derived reader (a property test compares the two readers).
impl<'de> Deserialize<'de> for RuleTable {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{SeqAccess, Visitor};
        struct Rules;
        impl<'de> Visitor<'de> for Rules {
            type Value = RuleTable;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a sequence")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<RuleTable, A::Error> {
                let mut t = RuleTable::default();
                while seq.next_element_seed(RuleSeed(&mut t))?.is_some() {}
                Ok(t)
            }
        }
        d.deserialize_seq(Rules)
    }
}

/// One rule, appended to the table.
struct RuleSeed<'t>(&'t mut RuleTable);

/// The fields of [`Rule`].
#[derive(Deserialize)]
#[serde(field_identifier, rename_all = "lowercase")]
enum RuleField {
    State,
    Memory,
    Actions,
    Fallback,
}

const RULE_FIELDS: &[&str] = &["state", "memory", "actions", "fallback"];

impl<'de> serde::de::DeserializeSeed<'de> for RuleSeed<'_> {
    type Value = ();
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_struct("Rule", RULE_FIELDS, self)
    }
}

impl<'de> serde::de::Visitor<'de> for RuleSeed<'_> {
    type Value = ();

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("struct Rule")
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        use serde::de::Error as _;
        let t = self.0;
        let missing = |i: usize| A::Error::invalid_length(i, &"struct Rule with 4 elements");
        let state: u64 = seq.next_element()?.ok_or_else(|| missing(0))?;
        seq.next_element_seed(MemorySeed(&mut t.memory))?.ok_or_else(|| missing(1))?;
        seq.next_element_seed(ActionsSeed(t))?.ok_or_else(|| missing(2))?;
        let _fallback: bool = seq.next_element()?.ok_or_else(|| missing(3))?;
        t.end_rule(state).map_err(A::Error::custom)
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        use serde::de::Error as _;
        let t = self.0;
        let (mut state, mut memory, mut actions, mut fallback) = (None, false, false, None::<bool>);
        while let Some(key) = map.next_key::<RuleField>()? {
            match key {
                RuleField::State if state.is_some() => return Err(A::Error::duplicate_field("state")),
                RuleField::State => state = Some(map.next_value::<u64>()?),
                RuleField::Memory if memory => return Err(A::Error::duplicate_field("memory")),
                RuleField::Memory => {
                    map.next_value_seed(MemorySeed(&mut t.memory))?;
                    memory = true;
                }
                RuleField::Actions if actions => return Err(A::Error::duplicate_field("actions")),
                RuleField::Actions => {
                    map.next_value_seed(ActionsSeed(t))?;
                    actions = true;
                }
                RuleField::Fallback if fallback.is_some() => return Err(A::Error::duplicate_field("fallback")),
                RuleField::Fallback => fallback = Some(map.next_value()?),
            }
        }
        let state = state.ok_or_else(|| A::Error::missing_field("state"))?;
        if !memory {
            return Err(A::Error::missing_field("memory"));
        }
        if !actions {
            return Err(A::Error::missing_field("actions"));
        }
        fallback.ok_or_else(|| A::Error::missing_field("fallback"))?;
        t.end_rule(state).map_err(A::Error::custom)
    }
}

/// A rule's memory, appended to the flat memory array.
struct MemorySeed<'t>(&'t mut Vec<u32>);

impl<'de> serde::de::DeserializeSeed<'de> for MemorySeed<'_> {
    type Value = ();
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> serde::de::Visitor<'de> for MemorySeed<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a sequence")
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        while let Some(q) = seq.next_element::<u32>()? {
            self.0.push(q);
        }
        Ok(())
    }
}

/// A rule's actions, each read as [`ActionProbability`] and appended to the flat action array.
struct ActionsSeed<'t>(&'t mut RuleTable);

impl<'de> serde::de::DeserializeSeed<'de> for ActionsSeed<'_> {
    type Value = ();
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> serde::de::Visitor<'de> for ActionsSeed<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a sequence")
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        use serde::de::Error as _;
        while let Some(a) = seq.next_element::<ActionProbability>()? {
            self.0.push_action(&a).map_err(A::Error::custom)?;
        }
        Ok(())
    }
}

/// A policy or a plans file with its rules in [`RuleTable`]s: what [`super::load`] builds controllers from.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Document {
    /// `lcmdp-policy`.
    Policy(Header, RuleTable),
    /// `lcmdp-plans`: the plans with their weights.
    Plans(Header, Vec<(f64, RuleTable)>),
}

/// Reads a policy or plans file as [`read_file`] does (the same keys and types; the controller checks the
/// rest), keeping its rules in
/// [`RuleTable`]s as they are read: the memory it takes is a fraction of the file's size (README, "The policy").
///
/// # Errors
/// As [`read_file`].
pub(super) fn read_document(path: &Path) -> Result<Document, Error> {
    // The same keys as `PolicyFile` and `PlansFile` (a test checks that both readers agree).
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct PolicyDoc {
        #[allow(dead_code)]
        format: String,
        version: u32,
        model: ModelFingerprint,
        alphabet: Vec<Vec<String>>,
        specs: Vec<SpecMachine>,
        #[serde(default)]
        counters: Vec<CounterMachine>,
        rules: RuleTable,
    }
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct PlansDoc {
        #[allow(dead_code)]
        format: String,
        version: u32,
        model: ModelFingerprint,
        alphabet: Vec<Vec<String>>,
        specs: Vec<SpecMachine>,
        #[serde(default)]
        counters: Vec<CounterMachine>,
        plans: Vec<PlanDoc>,
    }
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct PlanDoc {
        weight: f64,
        rules: RuleTable,
    }
    let r = Reader::new(path);
    let (kind, version) = r.kind()?;
    let reader = r.open()?;
    let changed =
        |v: u32| (v != version).then(|| r.syntax(None, format!("version {v}, but version {version} when first read")));
    match kind {
        Kind::Policy => {
            let d: PolicyDoc = serde_json::from_reader(reader).map_err(|e| r.json_err(e))?;
            changed(d.version).map_or(Ok(()), Err)?;
            let header = Header {
                version: d.version,
                model: d.model,
                alphabet: d.alphabet,
                specs: d.specs,
                counters: d.counters,
            };
            Ok(Document::Policy(header, d.rules))
        }
        Kind::Plans => {
            let d: PlansDoc = serde_json::from_reader(reader).map_err(|e| r.json_err(e))?;
            changed(d.version).map_or(Ok(()), Err)?;
            let header = Header {
                version: d.version,
                model: d.model,
                alphabet: d.alphabet,
                specs: d.specs,
                counters: d.counters,
            };
            Ok(Document::Plans(header, d.plans.into_iter().map(|p| (p.weight, p.rules)).collect()))
        }
    }
}
