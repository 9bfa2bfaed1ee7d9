//! The controller: a loaded policy file checked against its model, stepping a robot through it.

use std::collections::HashMap;
use std::path::Path;

use lcmdp::{ChoiceId, Lcmdp, Policy, StateId};
use product::Product;
use rand::Rng;

use super::file::{PlansFile, PolicyFile, fingerprint, in_file};
use crate::{Error, Stage};

/// Runs a [`PlansFile`]: draws one deterministic plan at the start, then follows it.
#[derive(Debug, Clone)]
pub struct MixtureController {
    pub(super) plans: Vec<Controller>,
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
    pub(super) file: PolicyFile,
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
            let range = model.choice_range(sid);
            for a in &r.actions {
                let c = match a.choice {
                    Some(k) => {
                        let Some(c) = range.clone().nth(k as usize).map(ChoiceId::new) else {
                            return bad(at, format!("state {} has no choice {k} ({} choices)", r.state, range.len()));
                        };
                        if model.action_name(c) != a.action {
                            return bad(
                                at,
                                format!(
                                    "choice {k} of state {} is action '{}', not '{}'",
                                    r.state,
                                    model.action_name(c),
                                    a.action
                                ),
                            );
                        }
                        c
                    }
                    None => {
                        let mut named = range.clone().map(ChoiceId::new).filter(|&c| model.action_name(c) == a.action);
                        let Some(c) = named.next() else {
                            return bad(at, format!("state {} has no action '{}'", r.state, a.action));
                        };
                        if named.next().is_some() {
                            return bad(
                                at,
                                format!(
                                    "state {} has several choices named '{}', and the rule does not say which (a \
                                     version 1 file names actions only: plan again to write version {}, which \
                                     numbers them)",
                                    r.state,
                                    a.action,
                                    super::POLICY_VERSION
                                ),
                            );
                        }
                        c
                    }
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
    pub fn product_policy(&self, product: &Product, task: &crate::Task) -> Result<Policy, Error> {
        let automata: Vec<&automaton::Dfa> = task.automata().collect();
        let bad = |field: &str, message: String| Error::Field { file: "<policy>".into(), field: field.into(), message };
        if automata.len() != self.file.specs.len() {
            return Err(bad(
                "specs",
                format!("{} specs, the experiment has {}", self.file.specs.len(), automata.len()),
            ));
        }
        for (j, (s, d)) in self.file.specs.iter().zip(&automata).enumerate() {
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
