//! Exports for other tools: the product with its accepting states labelled, and the Markov chain the optimal
//! policy induces on it, for Storm.

use std::collections::HashMap;

use lcmdp::{ActionId, Labels, Lcmdp, LcmdpParts, PropId, StateId, SymbolId};

use crate::{Error, Plan, Stage};

fn internal(stage: Stage) -> impl Fn(lcmdp::Error) -> Error {
    move |e| Error::Internal { stage, message: e.to_string() }
}

impl Plan {
    /// The product model with one extra proposition per spec, `accepting_<name>`, on the states accepting for
    /// that spec, and one per chance bound, [`within_label`], on the goal states within its budget: what
    /// `--export-product` writes as DRN, so that Storm can check the LP on the very same product.
    pub fn product_for_export(&self) -> Result<Lcmdp, Error> {
        let model = self.product.model();
        let labels = self.export_labels(0..model.num_states() as u32)?;
        let mut parts = model.clone().into_parts();
        parts.labels = Some(labels);
        Lcmdp::from_parts_unvalidated(parts).map_err(internal(Stage::Product))
    }

    /// The Markov chain that the optimal policy induces on the product: what `--export-induced` writes as a
    /// DTMC, so that Storm can evaluate the policy independently of [`sim::evaluate`].
    ///
    /// Only the product states reachable from the initial states under the policy are kept, renumbered in
    /// breadth-first order from the initial states (an unreachable state would not change any value). Every
    /// kept transient state `x` has exactly one choice (action `policy`) with the transition probabilities
    /// `sum_c pi(c|x) P(y|c)` and, for every cost `k` of the model, the cost `sum_c pi(c|x) C_k(c)`; goal
    /// states stay goal states. Labels are the product's plus `accepting_<spec name>` on each spec's accepting
    /// states and `within_<chance bound>` (as in [`Plan::product_for_export`]); the initial distribution is the
    /// product's. When the policy reaches no accepting state of some spec (or no state within a chance bound's
    /// budget), one more goal state, unreachable, carries that label, so that every label exists in the chain
    /// (Storm refuses a formula over a label no state has).
    ///
    /// # Errors
    /// [`Error::Internal`] when the plan has no optimal policy, or the chain fails the model's invariants (a
    /// bug).
    pub fn induced_chain(&self) -> Result<Lcmdp, Error> {
        let stage = Stage::Evaluate;
        let Some(policy) = self.policy() else {
            return Err(Error::Internal {
                stage,
                message: "the induced Markov chain needs an optimal policy, and the solve gave none".into(),
            });
        };
        let pm = self.product.model();
        let n = pm.num_states();

        // The states reachable under the policy, in breadth-first order: `order` is both the queue and the map
        // from new ids to product states; `new_id` maps back (u32::MAX: not reachable).
        const NONE: u32 = u32::MAX;
        let mut new_id = vec![NONE; n];
        let mut order: Vec<u32> = Vec::new();
        for &(s, _) in pm.initial() {
            if new_id[s.as_usize()] == NONE {
                new_id[s.as_usize()] = order.len() as u32;
                order.push(s.as_u32());
            }
        }
        let mut head = 0;
        while head < order.len() {
            let x = StateId::from_u32(order[head]);
            head += 1;
            if pm.is_goal(x) {
                continue;
            }
            for (c, p) in policy.entries(x) {
                if p <= 0.0 {
                    continue;
                }
                let (targets, probs) = pm.successors(c);
                for (&t, &q) in targets.iter().zip(probs) {
                    if q > 0.0 && new_id[t as usize] == NONE {
                        new_id[t as usize] = order.len() as u32;
                        order.push(t);
                    }
                }
            }
        }

        // The rows: one choice per transient state, mixed from the policy's choices through a dense
        // accumulator indexed by new ids (`touched` lists the entries to read back and clear).
        let kept = order.len();
        let goal: Vec<bool> = order.iter().map(|&x| pm.is_goal(StateId::from_u32(x))).collect();
        let m = goal.iter().filter(|&&g| !g).count();
        let k = pm.cost_names().len();
        let mut row_groups = Vec::with_capacity(kept + 1);
        row_groups.push(0u32);
        let mut row_ptr = Vec::with_capacity(m + 1);
        row_ptr.push(0u32);
        let mut col_idx: Vec<u32> = Vec::new();
        let mut values: Vec<f64> = Vec::new();
        let mut costs = vec![0.0; k * m];
        let mut acc = vec![0.0f64; kept];
        let mut touched: Vec<u32> = Vec::new();
        let mut row = 0usize;
        for (&x, &is_goal) in order.iter().zip(&goal) {
            if !is_goal {
                let x = StateId::from_u32(x);
                for (c, p) in policy.entries(x) {
                    let (targets, probs) = pm.successors(c);
                    for (&t, &q) in targets.iter().zip(probs) {
                        let y = new_id[t as usize];
                        if q > 0.0 && p > 0.0 {
                            if acc[y as usize] == 0.0 {
                                touched.push(y);
                            }
                            acc[y as usize] += p * q;
                        }
                    }
                    for j in 0..k {
                        costs[j * m + row] += p * pm.cost(c, lcmdp::CostId::new(j));
                    }
                }
                touched.sort_unstable();
                touched.dedup(); // a product that underflowed to 0 may have listed a target twice
                for &y in &touched {
                    col_idx.push(y);
                    values.push(std::mem::take(&mut acc[y as usize]));
                }
                touched.clear();
                let nnz = u32::try_from(col_idx.len()).map_err(|_| Error::Internal {
                    stage,
                    message: "the induced chain has too many transitions for u32 indices".into(),
                })?;
                row_ptr.push(nnz);
                row += 1;
            }
            row_groups.push(row as u32);
        }
        let initial = pm.initial().iter().map(|&(s, p)| (StateId::from_u32(new_id[s.as_usize()]), p)).collect();
        // A spec whose accepting states the policy never reaches would have no `accepting_<name>` label in the
        // chain, and Storm refuses a formula over an unknown label: one more goal state, unreachable, carries the
        // labels of those specs (it changes no value).
        let targets = self.export_targets();
        let unreached: Vec<usize> =
            (0..targets.len()).filter(|&j| !order.iter().any(|&x| targets[j].1[x as usize])).collect();
        let mut goal = goal;
        let mut labels = self.export_labels(order.iter().copied())?;
        if !unreached.is_empty() {
            goal.push(true);
            row_groups.push(row as u32);
            labels = self.declare_accepting(labels, order.len(), &unreached)?;
        }
        let parts = LcmdpParts {
            row_groups,
            row_ptr,
            col_idx,
            values,
            choice_action: vec![ActionId::new(0); m],
            action_names: vec!["policy".to_string()],
            costs,
            cost_names: pm.cost_names().to_vec(),
            labels: Some(labels),
            initial,
            goal,
        };
        Lcmdp::from_parts(parts).map_err(internal(stage))
    }

    /// The labels an export adds, with their states: `accepting_<name>` for every spec, then
    /// [`within_label`] for every chance bound (absorbing and within its budget).
    fn export_targets(&self) -> Vec<(String, &[bool])> {
        let specs = self.task.specs().iter().enumerate().map(|(j, s)| (format!("accepting_{}", s.name()), j));
        let specs = specs.map(|(name, j)| (name, self.product.accepting(j)));
        let chance = self.task.chance().iter().map(|c| (within_label(&c.name), self.product.within(c.counter)));
        specs.chain(chance).collect()
    }

    /// `labels` of `states` states with one more state (the last), which carries the added labels
    /// ([`Plan::export_targets`]) `unreached`.
    fn declare_accepting(&self, labels: Labels, states: usize, unreached: &[usize]) -> Result<Labels, Error> {
        let props = labels.props().to_vec();
        let first_acc = props.len() - self.export_targets().len();
        let mut symbols = labels.symbols().to_vec();
        let mut state_symbol: Vec<SymbolId> = (0..states).map(|s| labels.symbol(StateId::new(s))).collect();
        symbols.push(unreached.iter().map(|&j| PropId::new(first_acc + j)).collect());
        state_symbol.push(SymbolId::new(symbols.len() - 1));
        Labels::from_parts(props, symbols, state_symbol).map_err(internal(Stage::Product))
    }

    /// The labels of the product states `states` (in that order, as states 0, 1, ... of an exported model):
    /// each state's product labels plus `accepting_<name>` for every spec that accepts there and
    /// `within_<name>` for every chance bound within its budget there ([`Plan::export_targets`]). Symbols are
    /// interned by (product symbol, added labels) with one reused key buffer, so no allocation is made per
    /// state.
    fn export_labels(&self, states: impl Iterator<Item = u32>) -> Result<Labels, Error> {
        let labels = self.product.model().labels();
        let targets = self.export_targets();
        let num_specs = targets.len();
        let mut props = labels.props().to_vec();
        let first_acc = props.len();
        props.extend(targets.iter().map(|(name, _)| name.clone()));
        let accepting: Vec<&[bool]> = targets.iter().map(|&(_, mask)| mask).collect();
        let mut symbols: Vec<Vec<PropId>> = Vec::new();
        let mut index: HashMap<Vec<u32>, SymbolId> = HashMap::new();
        let mut key: Vec<u32> = Vec::with_capacity(num_specs + 1);
        let mut state_symbol = Vec::with_capacity(states.size_hint().0);
        for x in states {
            let y = labels.symbol(StateId::from_u32(x));
            key.clear();
            key.push(y.as_u32());
            key.extend((0..num_specs).filter(|&j| accepting[j][x as usize]).map(|j| j as u32));
            let sym = match index.get(key.as_slice()) {
                Some(&sym) => sym,
                None => {
                    let mut set = labels.symbols()[y.as_usize()].clone();
                    set.extend(key[1..].iter().map(|&j| PropId::new(first_acc + j as usize)));
                    let sym = SymbolId::new(symbols.len());
                    symbols.push(set);
                    index.insert(key.clone(), sym);
                    sym
                }
            };
            state_symbol.push(sym);
        }
        Labels::from_parts(props, symbols, state_symbol).map_err(internal(Stage::Product))
    }
}

/// The label of a chance bound's goal states within its budget: `within_<name>` with the name made an
/// identifier, as Storm's property parser needs (`<=` becomes `_le_`, any other character that is not a letter,
/// a digit or `_` becomes `_`): `within_length_le_150` for the bound `length<=150`.
pub fn within_label(name: &str) -> String {
    let name = name.replace("<=", "_le_");
    let name: String = name.chars().map(|ch| if ch.is_ascii_alphanumeric() || ch == '_' { ch } else { '_' }).collect();
    format!("within_{name}")
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use lcmdp::{Policy, StateId};

    use crate::{Experiment, ModelSource, Objective, Spec, SpecForm};

    /// The fork of the crate example: Pr(task) = pi(long | 0) = 0.7 at the optimum, risk 0.3 * 1 + 0.7 * 5.
    fn fork_plan() -> crate::Plan {
        let exp =
            Experiment::new(ModelSource::Given(Arc::new(crate::tests::fork())), Objective::Minimize("risk".into()))
                .with_spec(Spec::new("task", SpecForm::Language("(A+B+C)*D(D+C)*".into()), 0.7))
                .with_bound("length", 140.0);
        crate::plan(&exp).unwrap()
    }

    #[test]
    fn induced_chain_of_the_fork() {
        let plan = fork_plan();
        let chain = plan.induced_chain().unwrap();
        for x in 0..chain.num_states() {
            let x = StateId::new(x);
            assert_eq!(chain.choice_range(x).len(), usize::from(!chain.is_goal(x)), "state {x:?}");
        }
        // Every product state of the fork is reachable under the mixing policy: 0, its two successors, 3.
        assert_eq!(chain.num_states(), plan.product.model().num_states());
        let acc = chain.labels().prop("accepting_task").unwrap();
        let mask: Vec<bool> = (0..chain.num_states()).map(|x| chain.labels().has_prop(StateId::new(x), acc)).collect();
        let e = sim::evaluate(&chain, &Policy::toward_goal(&chain, None), &[&mask]).unwrap();
        assert!((e.reach_probabilities[0] - 0.7).abs() < 1e-6, "{:?}", e.reach_probabilities);
        let risk = chain.cost_id("risk").unwrap().as_usize();
        assert!((e.costs[risk] - 3.8).abs() < 1e-6, "{:?}", e.costs);
        // The same numbers as the evaluation of the policy on the product.
        let ours = plan.evaluation.as_ref().unwrap();
        assert!((e.costs[risk] - ours.costs[risk]).abs() < 1e-12);
        assert!((e.reach_probabilities[0] - ours.reach_probabilities[0]).abs() < 1e-12);

        // It writes as a DTMC, and reads back with the accepting label.
        let mut out = Vec::new();
        lcmdp::drn::write_drn_dtmc(&chain, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let back = lcmdp::drn::parse_drn(&text, "induced.drn", &lcmdp::drn::DrnOptions::default()).unwrap();
        assert_eq!(back.num_choices(), chain.num_choices());
        assert!(back.labels().prop("accepting_task").is_some());
    }

    /// At probability 0 the optimal policy takes `short` (risk 1) and never reaches D: no reachable state of the
    /// chain accepts, and one more unreachable goal state declares `accepting_task`, so that Storm can still be
    /// asked `P=? [F "accepting_task"]` (answer 0).
    #[test]
    fn induced_chain_declares_an_accepting_label_no_state_reaches() {
        let exp =
            Experiment::new(ModelSource::Given(Arc::new(crate::tests::fork())), Objective::Minimize("risk".into()))
                .with_spec(Spec::new("task", SpecForm::Language("(A+B+C)*D(D+C)*".into()), 0.0));
        let plan = crate::plan(&exp).unwrap();
        let chain = plan.induced_chain().unwrap();
        // Reached: 0 and goal 1; then the declaring state.
        assert_eq!(chain.num_states(), 3);
        let last = StateId::new(2);
        assert!(chain.is_goal(last) && chain.initial().iter().all(|&(s, _)| s != last));
        let acc = chain.labels().prop("accepting_task").unwrap();
        assert!((0..2).all(|x| !chain.labels().has_prop(StateId::new(x), acc)) && chain.labels().has_prop(last, acc));
        let mut out = Vec::new();
        lcmdp::drn::write_drn_dtmc(&chain, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("accepting_task"), "{text}");
        let back = lcmdp::drn::parse_drn(&text, "induced.drn", &lcmdp::drn::DrnOptions::default()).unwrap();
        let acc = back.labels().prop("accepting_task").unwrap();
        let mask: Vec<bool> = (0..back.num_states()).map(|x| back.labels().has_prop(StateId::new(x), acc)).collect();
        let e = sim::evaluate(&back, &Policy::toward_goal(&back, None), &[&mask]).unwrap();
        assert_eq!(e.reach_probabilities[0], 0.0);
        assert!((e.costs[0] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn product_for_export_labels_the_accepting_states() {
        let plan = fork_plan();
        let p = plan.product_for_export().unwrap();
        let acc = p.labels().prop("accepting_task").unwrap();
        for x in 0..p.num_states() {
            let x = StateId::new(x);
            assert_eq!(p.labels().has_prop(x, acc), plan.product.accepting(0)[x.as_usize()]);
            let old: Vec<&str> = plan.product.model().labels().state_props(x).collect();
            let new: Vec<&str> = p.labels().state_props(x).filter(|l| *l != "accepting_task").collect();
            assert_eq!(old, new);
        }
    }
}
