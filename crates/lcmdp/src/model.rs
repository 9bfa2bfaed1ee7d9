//! The model type, its labels, and its checked constructor.

use std::ops::Range;

use ::ids::IdRange;
use faer::sparse::{SparseRowMat, SparseRowMatRef, SymbolicSparseRowMat};
use faer::{Mat, MatRef};

use crate::{ActionId, ChoiceId, CostId, Error, InitialError, PropId, ShapeError, StateId, SymbolId};

/// Tolerance on the sum of a choice's probabilities (and of the initial distribution).
pub const ROW_SUM_TOLERANCE: f64 = 1e-9;

/// The labelling of a model: atomic propositions, the label alphabet built from them, and a symbol per state.
///
/// A *symbol* is one distinct set of propositions that occurs on some state. Specifications are read over
/// symbols, so the alphabet is as small as the number of distinct label sets (a handful, even on large maps).
///
/// # Invariants
/// - every proposition set in `symbols` is sorted, duplicate-free and distinct from every other set;
/// - every entry of `state_symbol` indexes `symbols`.
#[derive(Clone, Debug, PartialEq)]
pub struct Labels {
    props: Vec<String>,
    symbols: Vec<Vec<PropId>>,
    state_symbol: Vec<SymbolId>,
}

impl Labels {
    /// Labels from one list of proposition names per state (names are interned in first-seen order).
    pub fn from_state_props<S: AsRef<str>>(per_state: &[Vec<S>]) -> Self {
        let mut props: Vec<String> = Vec::new();
        let mut prop_index = std::collections::HashMap::<String, PropId>::new();
        let mut symbols: Vec<Vec<PropId>> = Vec::new();
        let mut symbol_index = std::collections::HashMap::<Vec<PropId>, SymbolId>::new();
        let mut state_symbol = Vec::with_capacity(per_state.len());
        for names in per_state {
            let mut set: Vec<PropId> = names
                .iter()
                .map(|n| {
                    let n = n.as_ref();
                    *prop_index.entry(n.to_string()).or_insert_with(|| {
                        props.push(n.to_string());
                        PropId::new(props.len() - 1)
                    })
                })
                .collect();
            set.sort_unstable();
            set.dedup();
            let id = *symbol_index.entry(set.clone()).or_insert_with(|| {
                symbols.push(set);
                SymbolId::new(symbols.len() - 1)
            });
            state_symbol.push(id);
        }
        Labels { props, symbols, state_symbol }
    }

    /// Labels from already interned parts.
    ///
    /// # Errors
    /// [`Error::Shape`] if a symbol names an unknown proposition, two symbols are equal, or a state's symbol is
    /// out of range.
    pub fn from_parts(
        props: Vec<String>,
        mut symbols: Vec<Vec<PropId>>,
        state_symbol: Vec<SymbolId>,
    ) -> Result<Self, Error> {
        for set in &mut symbols {
            set.sort_unstable();
            set.dedup();
            if let Some(p) = set.iter().find(|p| p.as_usize() >= props.len()) {
                return Err(ShapeError::UnknownProp { prop: *p, num_props: props.len() }.into());
            }
        }
        let mut seen = std::collections::HashSet::new();
        if !symbols.iter().all(|s| seen.insert(s.clone())) {
            return Err(ShapeError::DuplicateSymbol.into());
        }
        if let Some((s, sym)) = state_symbol.iter().enumerate().find(|(_, y)| y.as_usize() >= symbols.len()) {
            return Err(
                ShapeError::UnknownSymbol { state: StateId::new(s), symbol: *sym, num_symbols: symbols.len() }.into()
            );
        }
        Ok(Labels { props, symbols, state_symbol })
    }

    /// Proposition names, indexed by [`PropId`].
    pub fn props(&self) -> &[String] {
        &self.props
    }

    /// The id of the proposition called `name`, if any state carries it.
    pub fn prop(&self, name: &str) -> Option<PropId> {
        self.props.iter().position(|p| p == name).map(PropId::new)
    }

    /// The symbols (distinct proposition sets), indexed by [`SymbolId`].
    pub fn symbols(&self) -> &[Vec<PropId>] {
        &self.symbols
    }

    /// The symbol of every state, indexed by [`StateId`].
    pub fn state_symbols(&self) -> &[SymbolId] {
        &self.state_symbol
    }

    /// The symbol of state `s`.
    #[inline]
    pub fn symbol(&self, s: StateId) -> SymbolId {
        self.state_symbol[s.as_usize()]
    }

    /// Whether state `s` carries proposition `p`.
    pub fn has_prop(&self, s: StateId, p: PropId) -> bool {
        self.symbols[self.symbol(s).as_usize()].binary_search(&p).is_ok()
    }

    /// The proposition names of state `s`.
    pub fn state_props(&self, s: StateId) -> impl Iterator<Item = &str> {
        self.symbols[self.symbol(s).as_usize()].iter().map(|p| self.props[p.as_usize()].as_str())
    }

    /// The *region letter* of each symbol, for the regex forms of a spec: the symbol's one proposition whose
    /// name is a single ASCII letter (`init`, `goal` and longer names are not letters).
    ///
    /// # Errors
    /// A message naming the first state whose symbol has no letter or several.
    pub fn region_letters(&self) -> Result<Vec<u8>, String> {
        let mut letters = Vec::with_capacity(self.symbols.len());
        for (y, set) in self.symbols.iter().enumerate() {
            let found: Vec<u8> = set
                .iter()
                .map(|p| self.props[p.as_usize()].as_bytes())
                .filter(|n| n.len() == 1 && n[0].is_ascii_alphabetic())
                .map(|n| n[0])
                .collect();
            if found.len() != 1 {
                let state = self.state_symbol.iter().position(|s| s.as_usize() == y).unwrap_or(0);
                let names: Vec<&str> = self.state_props(StateId::new(state)).collect();
                return Err(if found.is_empty() {
                    format!(
                        "state {state} has no region letter (its labels: {names:?}); every state needs exactly one single-letter label"
                    )
                } else {
                    format!(
                        "state {state} has several region letters (its labels: {names:?}); every state needs exactly one single-letter label"
                    )
                });
            }
            letters.push(found[0]);
        }
        Ok(letters)
    }
}

/// The raw arrays of a model, for constructing it without the builder (the product construction does this).
///
/// All arrays are flat: choices are grouped by state (`row_groups[s]..row_groups[s + 1]` are the choices of
/// state `s`), and the transition matrix is CSR with one row per choice.
#[derive(Clone, Debug, Default)]
pub struct LcmdpParts {
    /// `num_states + 1` offsets into the choices; goal states have an empty group.
    pub row_groups: Vec<u32>,
    /// `num_choices + 1` offsets into `col_idx` / `values`.
    pub row_ptr: Vec<u32>,
    /// Successor state of each transition, sorted and unique within a row.
    pub col_idx: Vec<u32>,
    /// Probability of each transition.
    pub values: Vec<f64>,
    /// The action of every choice.
    pub choice_action: Vec<ActionId>,
    /// Action names, indexed by [`ActionId`].
    pub action_names: Vec<String>,
    /// Costs, column-major: `costs[k * num_choices + c]` is cost `k` of choice `c`.
    pub costs: Vec<f64>,
    /// Cost names, indexed by [`CostId`].
    pub cost_names: Vec<String>,
    /// The labelling.
    pub labels: Option<Labels>,
    /// Initial distribution: (state, probability) pairs, states distinct.
    pub initial: Vec<(StateId, f64)>,
    /// Whether each state is an absorbing goal state.
    pub goal: Vec<bool>,
}

/// An absorbing labeled constrained MDP.
///
/// # Invariants (checked by [`Lcmdp::from_parts`] and the builder)
/// - every choice's probabilities are finite, non-negative, sum to 1 within [`ROW_SUM_TOLERANCE`], and point to
///   states of the model;
/// - every cost is finite and non-negative;
/// - goal states have no choice (they absorb); every other state has at least one;
/// - the initial distribution has positive mass on distinct states and sums to 1;
/// - some goal state is reachable from every initial state.
#[derive(Clone, Debug)]
pub struct Lcmdp {
    row_groups: Vec<u32>,
    transitions: SparseRowMat<u32, f64>,
    choice_action: Vec<ActionId>,
    action_names: Vec<String>,
    costs: Mat<f64>,
    cost_names: Vec<String>,
    labels: Labels,
    initial: Vec<(StateId, f64)>,
    goal: Vec<bool>,
}

impl Lcmdp {
    /// Builds a model from raw arrays, checking every invariant of the type.
    ///
    /// # Errors
    /// The first violated invariant, naming the state, choice or cost.
    pub fn from_parts(parts: LcmdpParts) -> Result<Self, Error> {
        let model = Self::from_parts_unvalidated(parts)?;
        model.validate()?;
        Ok(model)
    }

    /// Like [`Lcmdp::from_parts`] but checks only that the arrays fit together, not the probabilistic
    /// invariants. For constructions (the product) whose inputs were already validated.
    ///
    /// # Errors
    /// [`Error::Shape`] if array lengths or offsets are inconsistent.
    pub fn from_parts_unvalidated(parts: LcmdpParts) -> Result<Self, Error> {
        let LcmdpParts {
            row_groups,
            row_ptr,
            col_idx,
            values,
            choice_action,
            action_names,
            costs,
            cost_names,
            labels,
            initial,
            goal,
        } = parts;
        let shape = |e: ShapeError| Err(Error::Shape(e));
        let length =
            |what: &'static str, expected: usize, found: usize| shape(ShapeError::Length { what, expected, found });
        if row_groups.is_empty() || row_groups[0] != 0 || row_groups.windows(2).any(|w| w[0] > w[1]) {
            return shape(ShapeError::RowGroups);
        }
        let n = row_groups.len() - 1;
        let m = *row_groups.last().unwrap() as usize;
        if row_ptr.len() != m + 1 {
            return length("row_ptr", m + 1, row_ptr.len());
        }
        if choice_action.len() != m {
            return length("choice_action", m, choice_action.len());
        }
        if let Some(a) = choice_action.iter().find(|a| a.as_usize() >= action_names.len()) {
            return shape(ShapeError::ActionOutOfRange { action: *a, num_actions: action_names.len() });
        }
        if costs.len() != m * cost_names.len() {
            return length("costs", m * cost_names.len(), costs.len());
        }
        if goal.len() != n {
            return length("goal", n, goal.len());
        }
        let labels = labels.unwrap_or_else(|| Labels {
            props: vec![],
            symbols: vec![vec![]],
            state_symbol: vec![SymbolId::new(0); n],
        });
        if labels.state_symbol.len() != n {
            return shape(ShapeError::LabelledStates { expected: n, found: labels.state_symbol.len() });
        }
        if values.len() != col_idx.len() {
            return shape(ShapeError::ValuesLength { values: values.len(), col_idx: col_idx.len() });
        }
        if row_ptr[0] != 0 || row_ptr.windows(2).any(|w| w[0] > w[1]) || row_ptr[m] as usize != col_idx.len() {
            return shape(ShapeError::RowPtr);
        }
        for c in 0..m {
            let row = &col_idx[row_ptr[c] as usize..row_ptr[c + 1] as usize];
            if row.windows(2).any(|w| w[0] >= w[1]) {
                return shape(ShapeError::UnsortedRow { choice: ChoiceId::new(c) });
            }
            if let Some(&t) = row.last().filter(|&&t| t as usize >= n) {
                return shape(ShapeError::ChoiceTargetOutside { choice: ChoiceId::new(c), target: t, num_states: n });
            }
        }
        let symbolic = SymbolicSparseRowMat::new_checked(m, n, row_ptr, None, col_idx);
        let transitions = SparseRowMat::new(symbolic, values);
        let k = cost_names.len();
        let costs = Mat::from_fn(m, k, |c, j| costs[j * m + c]);
        Ok(Lcmdp { row_groups, transitions, choice_action, action_names, costs, cost_names, labels, initial, goal })
    }

    /// Checks every invariant listed on the type.
    ///
    /// # Errors
    /// The first violated invariant.
    pub fn validate(&self) -> Result<(), Error> {
        let n = self.num_states();
        for s in 0..n {
            let range = self.choice_range(StateId::new(s));
            if self.goal[s] && !range.is_empty() {
                return Err(Error::GoalWithChoices(s as u32));
            }
            if !self.goal[s] && range.is_empty() {
                return Err(Error::Deadlock(s as u32));
            }
            for c in range {
                let (cols, vals) = self.successors(ChoiceId::new(c));
                let mut sum = 0.0;
                for (&t, &p) in cols.iter().zip(vals) {
                    if !p.is_finite() || p < 0.0 {
                        return Err(Error::BadTransition {
                            state: s as u32,
                            choice: c as u32,
                            what: format!("probability {p} to state {t} is not a finite number >= 0"),
                        });
                    }
                    sum += p;
                }
                if (sum - 1.0).abs() > ROW_SUM_TOLERANCE {
                    return Err(Error::RowSum {
                        state: s as u32,
                        choice: c as u32,
                        action: self.action_name(ChoiceId::new(c)).to_string(),
                        sum,
                    });
                }
                for (k, name) in self.cost_names.iter().enumerate() {
                    let v = self.costs[(c, k)];
                    if !v.is_finite() || v < 0.0 {
                        return Err(Error::BadCost { cost: name.clone(), state: s as u32, choice: c as u32, value: v });
                    }
                }
            }
        }
        if self.initial.is_empty() {
            return Err(InitialError::Empty.into());
        }
        let mut total = 0.0;
        let mut seen = vec![false; n];
        for &(s, p) in &self.initial {
            if s.as_usize() >= n {
                return Err(InitialError::Outside { state: s, num_states: n }.into());
            }
            if !(p.is_finite() && p > 0.0) {
                return Err(InitialError::Probability { state: s, prob: p }.into());
            }
            if std::mem::replace(&mut seen[s.as_usize()], true) {
                return Err(InitialError::Duplicate { state: s }.into());
            }
            total += p;
        }
        if (total - 1.0).abs() > ROW_SUM_TOLERANCE {
            return Err(InitialError::Sum { sum: total }.into());
        }
        if !self.goal.iter().any(|&g| g) {
            return Err(Error::NoGoal);
        }
        let can_reach = self.can_reach_goal();
        if let Some(&(s, _)) = self.initial.iter().find(|(s, _)| !can_reach[s.as_usize()]) {
            return Err(Error::GoalUnreachable(s.as_u32()));
        }
        Ok(())
    }

    /// For every state, whether some goal state is reachable from it with positive probability (a backward
    /// breadth-first search over the transition graph; O(states + transitions)).
    pub fn can_reach_goal(&self) -> Vec<bool> {
        let n = self.num_states();
        // Reverse adjacency at state level, as CSR.
        let (ptr, src) = self.reverse_state_graph();
        let mut mark = self.goal.clone();
        let mut stack: Vec<u32> = (0..n as u32).filter(|&s| mark[s as usize]).collect();
        while let Some(t) = stack.pop() {
            for &s in &src[ptr[t as usize] as usize..ptr[t as usize + 1] as usize] {
                if !mark[s as usize] {
                    mark[s as usize] = true;
                    stack.push(s);
                }
            }
        }
        mark
    }

    /// The predecessor graph at state level, as CSR: for each state `t`, the states with some choice that
    /// moves to `t` with positive probability (with repeats, one per such transition).
    pub fn reverse_state_graph(&self) -> (Vec<u32>, Vec<u32>) {
        self.reverse_graph(|s, _| s.as_u32())
    }

    /// The predecessor graph at choice level, as CSR: for each state `t`, the choices that move to `t` with
    /// positive probability (with repeats, one per such transition).
    pub fn reverse_choice_graph(&self) -> (Vec<u32>, Vec<u32>) {
        self.reverse_graph(|_, c| c.as_u32())
    }

    /// The reversed transitions as CSR, each entry `label(s, c)` of the choice `c` of state `s` it comes from.
    fn reverse_graph(&self, label: impl Fn(StateId, ChoiceId) -> u32) -> (Vec<u32>, Vec<u32>) {
        let n = self.num_states();
        let cols = self.transitions.symbolic().col_idx();
        let vals = self.transitions.val();
        let mut ptr = vec![0u32; n + 1];
        for (&t, &p) in cols.iter().zip(vals) {
            if p > 0.0 {
                ptr[t as usize + 1] += 1;
            }
        }
        for i in 0..n {
            ptr[i + 1] += ptr[i];
        }
        let mut fill = ptr.clone();
        let mut src = vec![0u32; ptr[n] as usize];
        for s in self.states() {
            for c in self.choices(s) {
                let (ts, ps) = self.successors(c);
                for (&t, &p) in ts.iter().zip(ps) {
                    if p > 0.0 {
                        src[fill[t as usize] as usize] = label(s, c);
                        fill[t as usize] += 1;
                    }
                }
            }
        }
        (ptr, src)
    }

    /// Number of states.
    #[inline]
    pub fn num_states(&self) -> usize {
        self.row_groups.len() - 1
    }

    /// Number of choices (rows of the transition matrix).
    #[inline]
    pub fn num_choices(&self) -> usize {
        self.choice_action.len()
    }

    /// Number of stored transitions (non-zeros of the transition matrix).
    #[inline]
    pub fn num_transitions(&self) -> usize {
        self.transitions.val().len()
    }

    /// The choices of state `s`, as a range of choice indices.
    #[inline]
    pub fn choice_range(&self, s: StateId) -> Range<usize> {
        self.row_groups[s.as_usize()] as usize..self.row_groups[s.as_usize() + 1] as usize
    }

    /// Every state, in increasing order.
    #[inline]
    pub fn states(&self) -> IdRange<StateId> {
        StateId::range(self.num_states())
    }

    /// The choices of state `s`, as ids (the ids of [`Lcmdp::choice_range`]).
    #[inline]
    pub fn choices(&self, s: StateId) -> IdRange<ChoiceId> {
        ::ids::range(self.choice_range(s))
    }

    /// The row-group offsets: choices of state `s` are `row_groups()[s]..row_groups()[s + 1]`.
    #[inline]
    pub fn row_groups(&self) -> &[u32] {
        &self.row_groups
    }

    /// The state that owns choice `c` (binary search over the row groups; O(log states)).
    pub fn state_of(&self, c: ChoiceId) -> StateId {
        StateId::new(self.row_groups.partition_point(|&g| g as usize <= c.as_usize()) - 1)
    }

    /// Successor states and their probabilities for choice `c`.
    #[inline]
    pub fn successors(&self, c: ChoiceId) -> (&[u32], &[f64]) {
        let ptr = self.transitions.symbolic().row_ptr();
        let (a, b) = (ptr[c.as_usize()] as usize, ptr[c.as_usize() + 1] as usize);
        (&self.transitions.symbolic().col_idx()[a..b], &self.transitions.val()[a..b])
    }

    /// The transition matrix: one row per choice, one column per state.
    #[inline]
    pub fn transitions(&self) -> SparseRowMatRef<'_, u32, f64> {
        self.transitions.as_ref()
    }

    /// The cost matrix: one row per choice, one column per named cost.
    #[inline]
    pub fn costs(&self) -> MatRef<'_, f64> {
        self.costs.as_ref()
    }

    /// Cost `k` of choice `c`.
    #[inline]
    pub fn cost(&self, c: ChoiceId, k: CostId) -> f64 {
        self.costs[(c.as_usize(), k.as_usize())]
    }

    /// The names of the costs, indexed by [`CostId`].
    pub fn cost_names(&self) -> &[String] {
        &self.cost_names
    }

    /// The id of the cost called `name`.
    pub fn cost_id(&self, name: &str) -> Option<CostId> {
        self.cost_names.iter().position(|n| n == name).map(CostId::new)
    }

    /// The action of choice `c`.
    #[inline]
    pub fn action(&self, c: ChoiceId) -> ActionId {
        self.choice_action[c.as_usize()]
    }

    /// The action ids of all choices.
    pub fn choice_actions(&self) -> &[ActionId] {
        &self.choice_action
    }

    /// The name of the action of choice `c`.
    pub fn action_name(&self, c: ChoiceId) -> &str {
        &self.action_names[self.action(c).as_usize()]
    }

    /// All action names, indexed by [`ActionId`].
    pub fn action_names(&self) -> &[String] {
        &self.action_names
    }

    /// The labelling.
    pub fn labels(&self) -> &Labels {
        &self.labels
    }

    /// The initial distribution: (state, probability) pairs.
    pub fn initial(&self) -> &[(StateId, f64)] {
        &self.initial
    }

    /// Whether `s` is an absorbing goal state.
    #[inline]
    pub fn is_goal(&self, s: StateId) -> bool {
        self.goal[s.as_usize()]
    }

    /// The goal flag of every state.
    pub fn goal_mask(&self) -> &[bool] {
        &self.goal
    }

    /// Takes the model apart into its raw arrays (the inverse of [`Lcmdp::from_parts`]).
    pub fn into_parts(self) -> LcmdpParts {
        let m = self.num_choices();
        let k = self.cost_names.len();
        let mut costs = Vec::with_capacity(m * k);
        for j in 0..k {
            costs.extend((0..m).map(|c| self.costs[(c, j)]));
        }
        let (symbolic, values) = self.transitions.into_parts();
        let (_, _, row_ptr, _, col_idx) = symbolic.into_parts();
        LcmdpParts {
            row_groups: self.row_groups,
            row_ptr,
            col_idx,
            values,
            choice_action: self.choice_action,
            action_names: self.action_names,
            costs,
            cost_names: self.cost_names,
            labels: Some(self.labels),
            initial: self.initial,
            goal: self.goal,
        }
    }
}

/// Builds a model state by state: add the choices of state 0, then of state 1, and so on.
///
/// Duplicate successors within a choice are merged (probabilities added) and sorted, so callers may list a
/// target once for success and again among the failure outcomes. Choices added to goal states are dropped:
/// goal states absorb.
///
/// ```
/// use lcmdp::{LcmdpBuilder, StateId};
/// let mut b = LcmdpBuilder::new(2, &["length"]);
/// b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
/// b.set_goal(StateId::new(1));
/// b.set_initial(&[(StateId::new(0), 1.0)]);
/// let m = b.build()?;
/// assert_eq!((m.num_states(), m.num_choices()), (2, 1));
/// # Ok::<(), lcmdp::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct LcmdpBuilder {
    num_states: usize,
    parts: LcmdpParts,
    choice_state: Vec<u32>,
    costs_row_major: Vec<f64>,
    action_index: std::collections::HashMap<String, ActionId>,
    state_props: Option<Vec<Vec<String>>>,
    labels: Option<Labels>,
    scratch: Vec<(u32, f64)>,
}

impl LcmdpBuilder {
    /// A builder for `num_states` states and the named costs (in this order).
    pub fn new<S: AsRef<str>>(num_states: usize, cost_names: &[S]) -> Self {
        let parts = LcmdpParts {
            row_ptr: vec![0],
            cost_names: cost_names.iter().map(|s| s.as_ref().to_string()).collect(),
            goal: vec![false; num_states],
            ..Default::default()
        };
        LcmdpBuilder {
            num_states,
            parts,
            choice_state: Vec::new(),
            costs_row_major: Vec::new(),
            action_index: Default::default(),
            state_props: None,
            labels: None,
            scratch: Vec::new(),
        }
    }

    /// Adds a choice of state `s` with the given successors and one cost per named cost.
    ///
    /// # Panics
    /// If `s` is smaller than the state of the previous choice (choices must be added in state order), or
    /// `costs` does not have one entry per named cost. Both are programming errors, not input errors.
    pub fn add_choice(&mut self, s: StateId, action: &str, successors: &[(StateId, f64)], costs: &[f64]) -> &mut Self {
        assert!(self.choice_state.last().is_none_or(|&p| p <= s.as_u32()), "choices must be added in state order");
        assert_eq!(costs.len(), self.parts.cost_names.len(), "one cost per named cost");
        let next = self.action_index.len();
        let a = *self.action_index.entry(action.to_string()).or_insert_with(|| {
            self.parts.action_names.push(action.to_string());
            ActionId::new(next)
        });
        self.scratch.clear();
        self.scratch.extend(successors.iter().map(|&(t, p)| (t.as_u32(), p)));
        self.scratch.sort_unstable_by_key(|&(t, _)| t);
        let mut last: Option<u32> = None;
        for &(t, p) in &self.scratch {
            if last == Some(t) {
                *self.parts.values.last_mut().unwrap() += p;
            } else {
                self.parts.col_idx.push(t);
                self.parts.values.push(p);
                last = Some(t);
            }
        }
        self.parts.row_ptr.push(u32::try_from(self.parts.col_idx.len()).expect("too many transitions for u32"));
        self.parts.choice_action.push(a);
        self.choice_state.push(s.as_u32());
        self.costs_row_major.extend_from_slice(costs);
        self
    }

    /// Marks `s` as an absorbing goal state.
    pub fn set_goal(&mut self, s: StateId) -> &mut Self {
        self.parts.goal[s.as_usize()] = true;
        self
    }

    /// Sets the initial distribution.
    pub fn set_initial(&mut self, initial: &[(StateId, f64)]) -> &mut Self {
        self.parts.initial = initial.to_vec();
        self
    }

    /// Adds proposition `name` to the label set of state `s`.
    pub fn add_label(&mut self, s: StateId, name: &str) -> &mut Self {
        let n = self.num_states;
        let props = self.state_props.get_or_insert_with(|| vec![Vec::new(); n]);
        props[s.as_usize()].push(name.to_string());
        self
    }

    /// Sets the whole labelling at once (replaces labels added with [`LcmdpBuilder::add_label`]).
    pub fn set_labels(&mut self, labels: Labels) -> &mut Self {
        self.labels = Some(labels);
        self.state_props = None;
        self
    }

    /// Finishes the model and checks its invariants.
    ///
    /// # Errors
    /// The first violated invariant of [`Lcmdp`], or [`Error::Shape`] if a successor is outside the model.
    pub fn build(self) -> Result<Lcmdp, Error> {
        let model = self.build_unvalidated()?;
        model.validate()?;
        Ok(model)
    }

    /// Finishes the model, checking only that the arrays fit together (see [`Lcmdp::from_parts_unvalidated`]).
    ///
    /// # Errors
    /// [`Error::Shape`] if a successor or choice is outside the model.
    pub fn build_unvalidated(mut self) -> Result<Lcmdp, Error> {
        let n = self.num_states;
        if let Some(&t) = self.parts.col_idx.iter().find(|&&t| t as usize >= n) {
            return Err(ShapeError::TargetOutside { target: t, num_states: n }.into());
        }
        if let Some(&s) = self.choice_state.last().filter(|&&s| s as usize >= n) {
            return Err(ShapeError::ChoiceStateOutside { state: s, num_states: n }.into());
        }
        // Drop the choices of goal states (they absorb), then group the rest by state.
        let goal = &self.parts.goal;
        let keep: Vec<bool> = self.choice_state.iter().map(|&s| !goal[s as usize]).collect();
        let k = self.parts.cost_names.len();
        let mut row_ptr = vec![0u32];
        let mut col_idx = Vec::with_capacity(self.parts.col_idx.len());
        let mut values = Vec::with_capacity(self.parts.values.len());
        let mut choice_action = Vec::new();
        let mut cost_rows = Vec::new();
        let mut row_groups = vec![0u32; n + 1];
        for (c, &s) in self.choice_state.iter().enumerate() {
            if !keep[c] {
                continue;
            }
            let (a, b) = (self.parts.row_ptr[c] as usize, self.parts.row_ptr[c + 1] as usize);
            col_idx.extend_from_slice(&self.parts.col_idx[a..b]);
            values.extend_from_slice(&self.parts.values[a..b]);
            row_ptr.push(col_idx.len() as u32);
            choice_action.push(self.parts.choice_action[c]);
            cost_rows.extend_from_slice(&self.costs_row_major[c * k..(c + 1) * k]);
            row_groups[s as usize + 1] += 1;
        }
        for i in 0..n {
            row_groups[i + 1] += row_groups[i];
        }
        let m = choice_action.len();
        let mut costs = vec![0.0; m * k];
        for c in 0..m {
            for j in 0..k {
                costs[j * m + c] = cost_rows[c * k + j];
            }
        }
        let labels = match (self.labels.take(), self.state_props.take()) {
            (Some(l), _) => Some(l),
            (None, Some(p)) => Some(Labels::from_state_props(&p)),
            (None, None) => Some(Labels::from_state_props(&vec![Vec::<String>::new(); n])),
        };
        let parts = LcmdpParts {
            row_groups,
            row_ptr,
            col_idx,
            values,
            choice_action,
            action_names: std::mem::take(&mut self.parts.action_names),
            costs,
            cost_names: std::mem::take(&mut self.parts.cost_names),
            labels,
            initial: std::mem::take(&mut self.parts.initial),
            goal: std::mem::take(&mut self.parts.goal),
        };
        Lcmdp::from_parts_unvalidated(parts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two states, one choice from state 0 to the goal 1 with the given cost.
    fn parts(cost: f64) -> LcmdpParts {
        LcmdpParts {
            row_groups: vec![0, 1, 1],
            row_ptr: vec![0, 1],
            col_idx: vec![1],
            values: vec![1.0],
            choice_action: vec![ActionId::new(0)],
            action_names: vec!["go".into()],
            costs: vec![cost],
            cost_names: vec!["risk".into()],
            labels: None,
            initial: vec![(StateId::new(0), 1.0)],
            goal: vec![false, true],
        }
    }

    #[test]
    fn non_finite_costs_are_rejected_naming_state_choice_and_cost() {
        for (v, text) in [(f64::INFINITY, "inf"), (f64::NEG_INFINITY, "-inf"), (f64::NAN, "NaN")] {
            let err = Lcmdp::from_parts(parts(v)).unwrap_err().to_string();
            assert_eq!(err, format!("cost 'risk' of choice 0 of state 0 is {text}, expected a finite number >= 0"));
            // The unvalidated constructor accepts the arrays; validate() then rejects the cost.
            let m = Lcmdp::from_parts_unvalidated(parts(v)).unwrap();
            assert!(matches!(m.validate(), Err(Error::BadCost { state: 0, choice: 0, .. })));
        }
        assert!(Lcmdp::from_parts(parts(f64::MAX)).is_ok());
        assert!(Lcmdp::from_parts(parts(0.0)).is_ok());
    }
}
