//! The controller: a loaded policy file checked against its model, stepping a robot through it.

use std::path::Path;

use lcmdp::{ChoiceId, Lcmdp, Policy, StateId};
use product::Product;
use rand::Rng;

use super::file::{
    CounterMachine, Document, Header, ModelFingerprint, PlansFile, PolicyFile, RuleTable, SpecMachine, choice_message,
    fingerprint, read_document,
};
use crate::{Error, Stage};

/// The name errors give a file checked in memory ([`Controller::new`], [`MixtureController::new`]): the file it
/// is written as.
const POLICY_NAME: &str = "policy.json";
const PLANS_NAME: &str = "plans.json";

/// Runs a [`PlansFile`]: draws one deterministic plan at the start, then follows it.
#[derive(Debug, Clone)]
pub struct MixtureController {
    pub(super) plans: Vec<Controller>,
    cumulative: Vec<f64>,
}

impl MixtureController {
    /// Checks every plan of `file` against `model` (errors name the file `plans.json`).
    ///
    /// # Errors
    /// As [`Controller::new`], naming `plans[i]`; weights that are not a distribution.
    pub fn new(file: &PlansFile, model: &Lcmdp) -> Result<MixtureController, Error> {
        let header = Header {
            version: file.version,
            model: file.model.clone(),
            alphabet: file.alphabet.clone(),
            specs: file.specs.clone(),
            counters: file.counters.clone(),
        };
        let source = PLANS_NAME;
        let plans = file.plans.iter().map(|p| Ok((p.weight, RuleTable::of(&p.rules)?)));
        let plans: Result<Vec<(f64, RuleTable)>, String> = plans.collect();
        let plans = plans.map_err(|message| Error::Field { file: source.into(), field: "plans".into(), message })?;
        MixtureController::build(source, &header, plans, model)
    }

    /// Reads the plans file at `path` and checks it against `model`; errors name the file.
    ///
    /// # Errors
    /// As [`read_file`](super::read_file) and [`MixtureController::new`]; a policy file is an error here.
    pub fn load(path: &Path, model: &Lcmdp) -> Result<MixtureController, Error> {
        match load(path, model)? {
            Loaded::Plans(m) => Ok(m),
            Loaded::Policy(_) => Err(Error::Syntax {
                file: path.display().to_string(),
                line: None,
                message: format!("a policy file, expected a plans file (\"format\": \"{}\")", super::PLANS_FORMAT),
            }),
        }
    }

    fn build(
        source: &str,
        header: &Header,
        plans: Vec<(f64, RuleTable)>,
        model: &Lcmdp,
    ) -> Result<MixtureController, Error> {
        let bad = |field: String, message: String| Err(Error::Field { file: source.into(), field, message });
        let mut controllers = Vec::with_capacity(plans.len());
        let mut cumulative = Vec::with_capacity(plans.len());
        let mut total = 0.0;
        for (i, (weight, table)) in plans.into_iter().enumerate() {
            if !(weight.is_finite() && weight >= 0.0) {
                return bad(format!("plans[{i}].weight"), format!("{weight} is not a probability"));
            }
            controllers.push(Controller::build(source, &format!("plans[{i}]."), header.clone(), table, model)?);
            total += weight;
            cumulative.push(total);
        }
        if controllers.is_empty() {
            return bad("plans".into(), "no plan".into());
        }
        if (total - 1.0).abs() > 1e-6 {
            return bad("plans".into(), format!("the weights sum to {total}, not 1"));
        }
        Ok(MixtureController { plans: controllers, cumulative })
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

    /// The specs and their DFAs (the memory), as the file has them (every plan has the same).
    pub fn specs(&self) -> &[SpecMachine] {
        self.plans[0].specs() // `build` refuses an empty mixture
    }

    /// The budget counters of the memory, as the file has them (every plan has the same).
    pub fn counters(&self) -> &[CounterMachine] {
        self.plans[0].counters()
    }
}

/// A policy or a plans file read and checked against a model ([`load`]).
#[derive(Debug, Clone)]
pub enum Loaded {
    /// policy.json.
    Policy(Box<Controller>),
    /// plans.json.
    Plans(MixtureController),
}

/// Reads the policy or plans file at `path` (telling them apart by their `format`) and checks it against
/// `model`. The rules are kept as they are read, one compact table, with no copy of the file's text and no
/// `String` per action: the memory taken is a fraction of the file's size (README, "The policy").
///
/// # Errors
/// As [`read_file`](super::read_file), [`Controller::new`] and [`MixtureController::new`]; every error names
/// the file and the field.
pub fn load(path: &Path, model: &Lcmdp) -> Result<Loaded, Error> {
    let source = path.display().to_string();
    match read_document(path)? {
        Document::Policy(header, table) => {
            Controller::build(&source, "", header, table, model).map(|c| Loaded::Policy(Box::new(c)))
        }
        Document::Plans(header, plans) => MixtureController::build(&source, &header, plans, model).map(Loaded::Plans),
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

/// The controller's memory: one DFA state per spec, then one value per budget counter.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Memory(Vec<u32>);

impl Memory {
    /// A memory of these entries: one DFA state per spec, then one value per budget counter.
    pub fn from_states(states: Vec<u32>) -> Self {
        Memory(states)
    }

    /// The entries: the DFA states, one per spec, then the counters' values.
    pub fn states(&self) -> &[u32] {
        &self.0
    }
}

/// One action of a rule as the controller draws it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pick {
    choice: ChoiceId,
    /// Its name, an index into `Controller::names`.
    name: u32,
    /// The rule's probabilities summed up to this action.
    cumulative: f64,
}

/// A loaded policy, checked against its model and ready to step. It keeps the specs, an index from (state,
/// memory) to rule and each rule's choices (about 30 bytes a rule), not the file.
#[derive(Debug, Clone)]
pub struct Controller {
    /// The file, as errors name it.
    source: String,
    /// Where its rules are in the file: empty, or `plans[i].` for a plan of a plans file.
    prefix: String,
    model: ModelFingerprint,
    specs: Vec<SpecMachine>,
    /// The budget counters (checked against the model: see [`check_counters`]).
    counters: Vec<CounterMachine>,
    /// The alphabet symbol of every model state.
    symbol: Vec<u32>,
    /// Per spec its number of DFA states, then per counter its number of values (the mixed radix of memory
    /// codes).
    radix: Vec<u64>,
    /// Memory codes: the product of `radix`.
    code_space: u64,
    /// (state * code_space + memory code, rule), sorted.
    index: Vec<(u64, u32)>,
    /// Per rule: where its picks end in `picks`.
    pick_end: Vec<u32>,
    picks: Vec<Pick>,
    /// The distinct action names.
    names: Vec<String>,
}

impl Controller {
    /// Reads the policy file at `path` and checks it against `model`; errors name the file.
    ///
    /// # Errors
    /// As [`read_file`](super::read_file) and [`Controller::new`]; a plans file is an error here.
    pub fn load(path: &Path, model: &Lcmdp) -> Result<Controller, Error> {
        match load(path, model)? {
            Loaded::Policy(c) => Ok(*c),
            Loaded::Plans(_) => Err(Error::Syntax {
                file: path.display().to_string(),
                line: None,
                message: format!("a plans file, expected a policy file (\"format\": \"{}\")", super::POLICY_FORMAT),
            }),
        }
    }

    /// Checks `file` against `model` (size and hash, the alphabet, the DFA tables, then every rule) and indexes
    /// it. Errors name the file `policy.json` (the file it is written as; [`Controller::load`] names the file
    /// read).
    ///
    /// # Errors
    /// [`Error::Field`] naming the part of the file that does not fit: `model.hash` for another model,
    /// `alphabet`, `specs[j]`, `counters[i]` (units, fewest units to a goal or budget that are not the
    /// model's, or counters in a file older than version 3), a rule's state (not a state of the model, or a
    /// goal state), memory, action or probabilities, a second rule for one (state, memory), an action without
    /// its `choice` in a version 2 file.
    pub fn new(file: PolicyFile, model: &Lcmdp) -> Result<Controller, Error> {
        let PolicyFile { version, model: fp, alphabet, specs, counters, rules, .. } = file;
        let header = Header { version, model: fp, alphabet, specs, counters };
        let mut table = RuleTable::default();
        // Rule by rule, each dropped once in the table.
        for r in rules {
            table.push(&r).map_err(|message| Error::Field {
                file: POLICY_NAME.into(),
                field: "rules".into(),
                message,
            })?;
        }
        Controller::build(POLICY_NAME, "", header, table, model)
    }

    /// The checks of [`Controller::new`] on a file read as `source` whose rules are at `prefix` (`plans[i].`).
    pub(super) fn build(
        source: &str,
        prefix: &str,
        header: Header,
        table: RuleTable,
        model: &Lcmdp,
    ) -> Result<Controller, Error> {
        let bad = |field: String, message: String| Err(Error::Field { file: source.into(), field, message });
        let here = fingerprint(model);
        let fp = &header.model;
        if (fp.states, fp.choices, fp.transitions) != (here.states, here.choices, here.transitions) {
            return bad(
                "model".into(),
                format!(
                    "the policy is for a model of {} states, {} choices and {} transitions, this one has {}, {} and {}",
                    fp.states, fp.choices, fp.transitions, here.states, here.choices, here.transitions
                ),
            );
        }
        if fp.hash != here.hash {
            return bad(
                "model.hash".into(),
                format!("the policy is for another model ({}; this one is {})", fp.hash, here.hash),
            );
        }
        let labels = model.labels();
        let nsym = labels.symbols().len();
        if header.alphabet.len() != nsym {
            return bad("alphabet".into(), format!("{} symbols, the model has {nsym}", header.alphabet.len()));
        }
        for (y, (set, ours)) in header.alphabet.iter().zip(labels.symbols()).enumerate() {
            let ours: Vec<&str> = ours.iter().map(|p| labels.props()[p.as_usize()].as_str()).collect();
            if set.len() != ours.len() || set.iter().zip(&ours).any(|(a, b)| a != b) {
                return bad(format!("alphabet[{y}]"), format!("{set:?} is not the model's symbol {y}, {ours:?}"));
            }
        }
        let mut radix = Vec::with_capacity(header.specs.len());
        let mut code_space: u64 = 1;
        for (j, s) in header.specs.iter().enumerate() {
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
            if let Some(i) = s.within.filter(|&i| i as usize >= header.counters.len()) {
                return bad(
                    format!("specs[{j}].within"),
                    format!("counter {i}, but the file has {} counters", header.counters.len()),
                );
            }
            code_space = match code_space.checked_mul(nq as u64) {
                Some(c) if c.checked_mul(here.states.max(1)).is_some() => c,
                _ => return bad("specs".into(), "too many DFA states in all".into()),
            };
            radix.push(nq as u64);
        }
        let uses_counters = !header.counters.is_empty() || header.specs.iter().any(|s| s.within.is_some());
        if uses_counters && header.version < 3 {
            return bad(
                "counters".into(),
                format!("budget counters in a version {} file (version 3 adds them)", header.version),
            );
        }
        check_counters(&header.counters, model).map_err(|(field, message)| Error::Field {
            file: source.into(),
            field,
            message,
        })?;
        for c in &header.counters {
            code_space = match code_space.checked_mul(u64::from(c.budget) + 2) {
                Some(v) if v.checked_mul(here.states.max(1)).is_some() => v,
                _ => return bad("counters".into(), "too many memory values in all".into()),
            };
            radix.push(u64::from(c.budget) + 2);
        }
        let version = header.version;
        let mut table = table;
        let names = table.take_names();
        let mut index = Vec::with_capacity(table.len());
        let mut pick_end = Vec::with_capacity(table.len());
        let mut picks = Vec::with_capacity(table.len());
        for i in 0..table.len() {
            let at = || format!("{prefix}rules[{i}]");
            let state = table.state[i];
            let memory = table.memory(i);
            if state >= here.states {
                return bad(at(), format!("state {state} is not a state of the model"));
            }
            let sid = StateId::new(state as usize);
            if model.is_goal(sid) {
                return bad(at(), format!("state {state} is a goal state, which has no rule (a run ends there)"));
            }
            if memory.len() != radix.len() || memory.iter().zip(&radix).any(|(&q, &n)| u64::from(q) >= n) {
                let what = if header.counters.is_empty() {
                    "a tuple of DFA states"
                } else {
                    "a tuple of DFA states then counter values"
                };
                return bad(at(), format!("memory {memory:?} is not {what}"));
            }
            let range = model.choice_range(sid);
            let first = picks.len();
            let mut total = 0.0;
            for (k, a) in table.actions(i).iter().enumerate() {
                let name = &names[a.name as usize];
                if a.choice.is_some() != (version >= 2) {
                    return bad(format!("{}.actions[{k}]", at()), choice_message(version).into());
                }
                let c = match a.choice {
                    Some(k) => {
                        let Some(c) = range.clone().nth(k as usize).map(ChoiceId::new) else {
                            return bad(at(), format!("state {state} has no choice {k} ({} choices)", range.len()));
                        };
                        if model.action_name(c) != name {
                            return bad(
                                at(),
                                format!(
                                    "choice {k} of state {state} is action '{}', not '{name}'",
                                    model.action_name(c)
                                ),
                            );
                        }
                        c
                    }
                    None => {
                        let mut named = range.clone().map(ChoiceId::new).filter(|&c| model.action_name(c) == name);
                        let Some(c) = named.next() else {
                            return bad(at(), format!("state {state} has no action '{name}'"));
                        };
                        if named.next().is_some() {
                            return bad(
                                at(),
                                format!(
                                    "state {state} has several choices named '{name}', and the rule does not say \
                                     which (a version 1 file names actions only: plan again to write version {}, \
                                     which numbers them)",
                                    super::POLICY_VERSION
                                ),
                            );
                        }
                        c
                    }
                };
                if picks[first..].iter().any(|p: &Pick| p.choice == c) {
                    let local = c.as_usize() - range.start;
                    return bad(
                        format!("{}.actions[{k}]", at()),
                        format!("a second entry for choice {local} ('{name}')"),
                    );
                }
                if !(a.probability.is_finite() && a.probability >= 0.0) {
                    return bad(at(), format!("{} is not a probability", a.probability));
                }
                total += a.probability;
                picks.push(Pick { choice: c, name: a.name, cumulative: total });
            }
            if picks.len() == first || (total - 1.0).abs() > 1e-6 {
                return bad(at(), format!("the action probabilities sum to {total}, not 1"));
            }
            index.push((state * code_space + code(memory, &radix), i as u32));
            pick_end.push(u32::try_from(picks.len()).map_err(|_| Error::Field {
                file: source.into(),
                field: format!("{prefix}rules"),
                message: "more actions in all than the reader counts".into(),
            })?);
        }
        // A second rule for one (state, memory): the later one in the file is named.
        index.sort_unstable();
        if let Some(w) = index.windows(2).find(|w| w[0].0 == w[1].0) {
            let i = w[1].1 as usize;
            return bad(
                format!("{prefix}rules[{i}]"),
                format!("a second rule for state {} with memory {:?}", table.state[i], table.memory(i)),
            );
        }
        let symbol = (0..model.num_states()).map(|s| labels.symbol(StateId::new(s)).as_u32()).collect();
        Ok(Controller {
            source: source.to_string(),
            prefix: prefix.to_string(),
            model: header.model,
            specs: header.specs,
            counters: header.counters,
            symbol,
            radix,
            code_space,
            index,
            pick_end,
            picks,
            names,
        })
    }

    /// The file it was read from, as its errors name it (`policy.json` for a file checked in memory).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The model the file says it is for.
    pub fn model(&self) -> &ModelFingerprint {
        &self.model
    }

    /// The specs and their DFAs, as the file has them.
    pub fn specs(&self) -> &[SpecMachine] {
        &self.specs
    }

    /// The budget counters of the memory, after the DFA states, as the file has them.
    pub fn counters(&self) -> &[CounterMachine] {
        &self.counters
    }

    /// Rules.
    pub fn num_rules(&self) -> usize {
        self.pick_end.len()
    }

    /// The memory at the start, in model state `initial`: each DFA's initial state advanced by its label, then
    /// each counter's start value (0, or over when no goal is reachable within its budget).
    pub fn start(&self, initial: StateId) -> Memory {
        let y = self.symbol[initial.as_usize()] as usize;
        let dfas = self.specs.iter().map(|s| s.next[s.initial as usize][y]);
        Memory(dfas.chain(self.counters.iter().map(|c| c.start(initial))).collect())
    }

    /// Advances the memory after the action `taken` (the choice [`Controller::act`] drew) led to `next`: the
    /// DFAs read `next`'s label, the counters add the choice's units.
    pub fn observe(&self, taken: ChoiceId, next: StateId, memory: &mut Memory) {
        let y = self.symbol[next.as_usize()] as usize;
        let (dfas, counters) = memory.0.split_at_mut(self.specs.len());
        for (q, s) in dfas.iter_mut().zip(&self.specs) {
            *q = s.next[*q as usize][y];
        }
        for (v, c) in counters.iter_mut().zip(&self.counters) {
            *v = c.step(*v, taken, next);
        }
    }

    /// The rule for `state` with `memory` (one DFA state per spec): its index in the file, or `None` (a goal
    /// state, or a state the plan never reaches with this memory).
    fn rule_of(&self, state: StateId, memory: &[u32]) -> Option<usize> {
        if memory.len() != self.radix.len() || memory.iter().zip(&self.radix).any(|(&q, &n)| u64::from(q) >= n) {
            return None;
        }
        let key = (state.as_usize() as u64).checked_mul(self.code_space)? + code(memory, &self.radix);
        let at = self.index.partition_point(|&(k, _)| k < key);
        self.index.get(at).filter(|&&(k, _)| k == key).map(|&(_, i)| i as usize)
    }

    /// The rule for `state` with `memory`: its index in the file, or `None` (a goal state, or a state the plan
    /// never reaches with this memory).
    pub fn rule(&self, state: StateId, memory: &Memory) -> Option<usize> {
        self.rule_of(state, &memory.0)
    }

    /// Rule `i`'s picks.
    fn picks(&self, i: usize) -> &[Pick] {
        let start = if i == 0 { 0 } else { self.pick_end[i - 1] as usize };
        &self.picks[start..self.pick_end[i] as usize]
    }

    /// Draws the action to take in `state` with `memory`; `None` where there is no rule (see [`Self::rule`]).
    pub fn act<R: Rng + ?Sized>(&self, state: StateId, memory: &Memory, rng: &mut R) -> Option<Action<'_>> {
        let list = self.picks(self.rule(state, memory)?);
        let u: f64 = rng.random::<f64>() * list.last().map_or(1.0, |l| l.cumulative);
        let k = list.iter().position(|p| u < p.cumulative).unwrap_or(list.len() - 1);
        Some(Action { name: &self.names[list[k].name as usize], choice: list[k].choice })
    }

    /// Whether spec `j` accepts with this memory (read it at a goal state: the spec holds on the trajectory);
    /// a spec read within a counter also needs that counter not over.
    pub fn accepting(&self, memory: &Memory, j: usize) -> bool {
        self.specs[j].accepting[memory.0[j] as usize]
            && self.specs[j].within.is_none_or(|i| self.within(memory, i as usize))
    }

    /// Whether counter `i` is within its budget with this memory (read it at a goal state: the cost's total
    /// stayed within the budget).
    pub fn within(&self, memory: &Memory, i: usize) -> bool {
        memory.0[self.specs.len() + i] <= self.counters[i].budget
    }

    fn field(&self, field: &str, message: String) -> Error {
        Error::Field { file: self.source.clone(), field: format!("{}{field}", self.prefix), message }
    }

    /// The controller as a stationary policy on `product` (built from the same model and the same DFAs): what
    /// exact evaluation needs. Product states without a rule (goal states) get none.
    ///
    /// # Errors
    /// [`Error::Field`] naming the file: a reachable non-goal product state has no rule (`rules`), or the
    /// product's DFAs are not the file's (`specs[j]`).
    pub fn product_policy(&self, product: &Product, task: &crate::Task) -> Result<Policy, Error> {
        let automata: Vec<&automaton::Dfa> = task.automata().collect();
        if automata.len() != self.specs.len() {
            return Err(
                self.field("specs", format!("{} specs, the experiment has {}", self.specs.len(), automata.len()))
            );
        }
        for (j, (s, d)) in self.specs.iter().zip(&automata).enumerate() {
            let same = d.num_states() == s.accepting.len()
                && d.num_letters() == s.next.first().map_or(0, Vec::len)
                && d.initial().as_u32() == s.initial
                && d.accepting() == s.accepting.as_slice()
                && s.next.iter().enumerate().all(|(q, row)| {
                    row.iter()
                        .enumerate()
                        .all(|(y, &t)| d.next(automaton::DfaState::new(q), automaton::Letter::new(y)).as_u32() == t)
                });
            if !same {
                return Err(self.field(
                    &format!("specs[{j}]"),
                    format!(
                        "the DFA of '{}' is not the experiment's spec {j}: plan and replay with the same specs",
                        s.name
                    ),
                ));
            }
        }
        if product.num_counters() != self.counters.len() {
            return Err(self.field(
                "counters",
                format!("{} budget counters, the experiment has {}", self.counters.len(), product.num_counters()),
            ));
        }
        for (i, c) in self.counters.iter().enumerate() {
            if c.budget != product.counter_budget(i) || c.units.as_slice() != product.counter_units(i) {
                return Err(self.field(
                    &format!("counters[{i}]"),
                    format!(
                        "the counter '{}' is not the experiment's counter {i}: plan and replay with the same chance \
                         bounds",
                        c.name
                    ),
                ));
            }
        }
        let pm = product.model();
        let mut lists: Vec<Vec<(ChoiceId, f64)>> = vec![Vec::new(); pm.num_states()];
        for (x, list) in lists.iter_mut().enumerate() {
            let xid = StateId::new(x);
            if pm.is_goal(xid) {
                continue;
            }
            let memory = product.memory(xid);
            let s = product.origin(xid);
            let Some(i) = self.rule_of(s, memory) else {
                return Err(self.field("rules", format!("no rule for state {} with memory {memory:?}", s.as_usize())));
            };
            let mut prev = 0.0;
            for p in self.picks(i) {
                let pc = pm.choice_range(xid).map(ChoiceId::new).find(|&pc| product.model_choice(xid, pc) == p.choice);
                let pc = pc.ok_or_else(|| {
                    self.field(&format!("rules[{i}]"), "a choice the product does not have".to_string())
                })?;
                list.push((pc, p.cumulative - prev));
                prev = p.cumulative;
            }
        }
        Policy::from_lists(pm, &lists)
            .map_err(|e| Error::Internal { stage: Stage::Evaluate, message: format!("the controller's policy: {e}") })
    }

    /// The controller evaluated exactly on `product` ([`Controller::product_policy`], then [`sim::evaluate`]).
    ///
    /// # Errors
    /// As [`Controller::product_policy`]; [`Error::Field`] naming the file's rule when the policy is improper
    /// (from some state it reaches, it never reaches a goal): bad input, not a failure of the evaluation;
    /// [`Error::Internal`] when the evaluation fails numerically.
    pub fn evaluate(&self, product: &Product, task: &crate::Task) -> Result<sim::Evaluation, Error> {
        let policy = self.product_policy(product, task)?;
        sim::evaluate(product.model(), &policy, &product.targets()).map_err(|e| match e {
            sim::Error::Improper { state } => {
                let x = StateId::new(state as usize);
                let s = product.origin(x);
                let memory = product.memory(x).to_vec();
                let rule = self.rule_of(s, &memory).map_or("rules".to_string(), |i| format!("rules[{i}]"));
                self.field(
                    &rule,
                    format!(
                        "the policy never reaches a goal from state {} with memory {memory:?}, which it reaches: a \
                         policy must reach a goal with probability 1",
                        s.as_usize()
                    ),
                )
            }
            e => Error::Internal {
                stage: Stage::Evaluate,
                message: format!("exact evaluation of the policy failed: {e}"),
            },
        })
    }
}

/// The mixed-radix code of a memory tuple.
fn code(memory: &[u32], radix: &[u64]) -> u64 {
    memory.iter().zip(radix).fold(0u64, |acc, (&q, &n)| acc * n + u64::from(q))
}

/// Checks a file's budget counters against `model`: one unit count per choice, each at most `budget + 1`, a
/// budget of at most [`crate::experiment::MAX_BUDGET_UNITS`] units, and the fewest units to a goal that the
/// model gives (recomputed here). The error is the field and the message.
fn check_counters(counters: &[CounterMachine], model: &Lcmdp) -> Result<(), (String, String)> {
    for (i, c) in counters.iter().enumerate() {
        let field = |f: &str| format!("counters[{i}]{f}");
        if f64::from(c.budget) > crate::experiment::MAX_BUDGET_UNITS {
            let message = format!("{} units, more than the limit of {}", c.budget, crate::experiment::MAX_BUDGET_UNITS);
            return Err((field(".budget"), message));
        }
        if c.units.len() != model.num_choices() {
            let message = format!("{} entries, expected one per model choice ({})", c.units.len(), model.num_choices());
            return Err((field(".units"), message));
        }
        if let Some(k) = c.units.iter().position(|&u| u > c.over()) {
            let message = format!("entry {k} is {}, more than budget + 1 ({})", c.units[k], c.over());
            return Err((field(".units"), message));
        }
        if c.to_goal.len() != model.num_states() {
            let message = format!("{} entries, expected one per model state ({})", c.to_goal.len(), model.num_states());
            return Err((field(".to_goal"), message));
        }
        let ours = product::min_units_to_goal(model, &c.units);
        if let Some(s) = (0..ours.len()).find(|&s| ours[s] != c.to_goal[s]) {
            let message = format!(
                "entry {s} is {}, but the fewest units to a goal from state {s} are {} in this model",
                c.to_goal[s], ours[s]
            );
            return Err((field(".to_goal"), message));
        }
    }
    Ok(())
}
