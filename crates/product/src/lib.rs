//! The product of a labeled CMDP with one or more DFAs (DESIGN.md section 3).
//!
//! A product state is `(s, q_1, ..., q_k)`: a model state and the state of every specification's DFA after
//! reading the label word so far. The initial product state of `s_0` is `(s_0, delta_j(q_init_j, L(s_0)))`
//! with mass `beta(s_0)`; a choice `(s, a)` moves to `(s', delta_j(q_j, L(s')))` with probability
//! `P(s'|s,a)` and the same costs. Product states over goal states absorb; such a state is *accepting* for
//! spec `j` iff `q_j` is an accepting DFA state. The product is again an [`lcmdp::Lcmdp`], so pruning, the LP
//! and evaluation work on it unchanged.
//!
//! Two constructions ([`ProductMode`]): the *full* product with `|S| * |Q_1| * ... * |Q_k|` states (the
//! paper's "no pruning" size) and the *reachable* one, explored breadth-first from the initial states (the
//! fast path). Both build their transition rows in parallel with rayon; results do not depend on the number
//! of threads (states are numbered in a fixed order).
//!
//! # Example
//! A 3-state DFA like the paper's (`A*DD*`: no D yet, D seen, dead) on a 3-state chain `A -> D -> goal(D)`.
//! ```
//! use automaton::Dfa;
//! use lcmdp::{LcmdpBuilder, StateId};
//! use product::{Product, ProductMode, SpecAutomaton};
//!
//! let mut b = LcmdpBuilder::new(3, &["length"]);
//! b.add_choice(StateId(0), "go", &[(StateId(1), 1.0)], &[1.0]);
//! b.add_choice(StateId(1), "go", &[(StateId(2), 1.0)], &[1.0]);
//! b.set_goal(StateId(2)).set_initial(&[(StateId(0), 1.0)]);
//! for (s, l) in [(0, "A"), (1, "D"), (2, "D")] { b.add_label(StateId(s), l); }
//! let model = b.build()?;
//!
//! let letters = model.labels().region_letters()?;
//! let dfa = Dfa::from_language("A*DD*", &letters)?;
//! let spec = SpecAutomaton::new(&dfa, &model)?;
//! let full = Product::build(&model, &[spec.clone()], ProductMode::Full)?;
//! let reach = Product::build(&model, &[spec], ProductMode::Reachable)?;
//! assert_eq!(full.model().num_states(), 3 * 3);
//! assert_eq!(reach.model().num_states(), 3); // (s0,q0) -> (s1,q1) -> (s2,q1)
//! assert_eq!(reach.accepting(0), &[false, false, true]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::HashMap;

use automaton::{Dfa, DfaState, Letter};
use lcmdp::{ChoiceId, Lcmdp, LcmdpParts, StateId, SymbolId};
use rayon::prelude::*;

/// What can go wrong when building a product.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The letter map of a spec does not cover the model's symbols.
    #[error("spec {spec}: the letter map has {got} entries, expected one per model symbol ({expected})")]
    LetterMap {
        /// Index of the spec.
        spec: usize,
        /// Entries given.
        got: usize,
        /// Symbols of the model.
        expected: usize,
    },
    /// A letter is outside the DFA's alphabet.
    #[error("spec {spec}: symbol {symbol} maps to letter {letter}, but the dfa has {letters} letters")]
    Letter {
        /// Index of the spec.
        spec: usize,
        /// The model symbol.
        symbol: usize,
        /// The letter.
        letter: u32,
        /// Letters of the DFA.
        letters: usize,
    },
    /// The product would have more than 2^32 - 1 states or choices.
    #[error("the product has {0} {1}, more than a u32 id can hold")]
    TooLarge(u64, &'static str),
    /// The model's region letters could not be read.
    #[error("{0}")]
    Labels(String),
    /// The product arrays were inconsistent (a bug).
    #[error(transparent)]
    Model(#[from] lcmdp::Error),
}

/// A specification's DFA together with the letter each model symbol reads as.
#[derive(Clone, Debug)]
pub struct SpecAutomaton<'a> {
    dfa: &'a Dfa,
    letter_of_symbol: Vec<Letter>,
}

impl<'a> SpecAutomaton<'a> {
    /// A DFA built over the model's symbols in order: symbol `y` reads as `Letter(y)` (the DFA was built from
    /// `model.labels().region_letters()` or an equivalent one-letter-per-symbol alphabet).
    ///
    /// # Errors
    /// [`Error::LetterMap`] if the DFA's alphabet does not have one letter per model symbol.
    pub fn new(dfa: &'a Dfa, model: &Lcmdp) -> Result<Self, Error> {
        let n = model.labels().symbols().len();
        if dfa.num_letters() != n {
            return Err(Error::LetterMap { spec: 0, got: dfa.num_letters(), expected: n });
        }
        Ok(SpecAutomaton { dfa, letter_of_symbol: (0..n as u32).map(Letter).collect() })
    }

    /// A DFA with an explicit letter for every model symbol.
    pub fn with_letters(dfa: &'a Dfa, letter_of_symbol: Vec<Letter>) -> Self {
        SpecAutomaton { dfa, letter_of_symbol }
    }

    /// The DFA.
    pub fn dfa(&self) -> &Dfa {
        self.dfa
    }
}

/// Which product to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProductMode {
    /// Every `(s, q)` pair: `|S| * |Q|` states (the paper's "no pruning" size).
    Full,
    /// Only the states reachable from the initial states.
    Reachable,
}

/// Sizes of the full product, computed without building it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FullSize {
    /// `|S| * |Q_1| * ... * |Q_k|`.
    pub states: u64,
    /// Choices of the full product: choices of the model times the number of DFA state tuples.
    pub choices: u64,
}

/// How product states are found from `(s, q_1..q_k)`.
#[derive(Clone, Debug)]
enum Index {
    /// The full product: id = code.
    Identity,
    /// A dense table code -> id (`u32::MAX` = absent).
    Dense(Vec<u32>),
    /// A hash map code -> id, for products whose full size would not fit a dense table.
    Sparse(HashMap<u64, u32>),
}

/// Largest full product for which the reachable construction keeps a dense code -> id table (4 bytes each).
const DENSE_INDEX_LIMIT: u64 = 1 << 27;

/// A product model with the map back to (model state, DFA states) and the accepting sets.
#[derive(Clone, Debug)]
pub struct Product {
    model: Lcmdp,
    /// Model state of every product state.
    origin: Vec<StateId>,
    /// DFA states, flat: `dfa_states[x * k + j]`.
    dfa_states: Vec<u32>,
    /// Per spec, per product state: absorbing and accepting.
    accepting: Vec<Vec<bool>>,
    /// Per spec: `next[j][q * num_symbols + y]`, the DFA step on model symbol `y`.
    next: Vec<Vec<u32>>,
    /// Per spec: the DFA's initial state.
    dfa_initial: Vec<u32>,
    /// Per spec: number of DFA states (the mixed radix of codes).
    radix: Vec<u32>,
    num_symbols: usize,
    model_row_groups: Vec<u32>,
    index: Index,
    full: FullSize,
}

impl Product {
    /// Builds the product of `model` with the DFAs of `specs`.
    ///
    /// # Errors
    /// A letter map that does not fit, or a product too large for u32 ids.
    pub fn build(model: &Lcmdp, specs: &[SpecAutomaton<'_>], mode: ProductMode) -> Result<Self, Error> {
        let num_symbols = model.labels().symbols().len();
        let mut next = Vec::with_capacity(specs.len());
        for (j, spec) in specs.iter().enumerate() {
            if spec.letter_of_symbol.len() != num_symbols {
                return Err(Error::LetterMap { spec: j, got: spec.letter_of_symbol.len(), expected: num_symbols });
            }
            let dfa = spec.dfa;
            if let Some((y, l)) =
                spec.letter_of_symbol.iter().enumerate().find(|(_, l)| l.0 as usize >= dfa.num_letters())
            {
                return Err(Error::Letter { spec: j, symbol: y, letter: l.0, letters: dfa.num_letters() });
            }
            let mut table = vec![0u32; dfa.num_states() * num_symbols];
            for q in 0..dfa.num_states() {
                for (y, &l) in spec.letter_of_symbol.iter().enumerate() {
                    table[q * num_symbols + y] = dfa.next(DfaState(q as u32), l).0;
                }
            }
            next.push(table);
        }
        let radix: Vec<u32> = specs.iter().map(|s| s.dfa.num_states() as u32).collect();
        let tuples: u64 = radix.iter().map(|&r| r as u64).product();
        let full =
            FullSize { states: model.num_states() as u64 * tuples, choices: model.num_choices() as u64 * tuples };
        let dfa_initial: Vec<u32> = specs.iter().map(|s| s.dfa.initial().0).collect();
        let accepting_q: Vec<Vec<bool>> = specs
            .iter()
            .map(|s| (0..s.dfa.num_states()).map(|q| s.dfa.is_accepting(DfaState(q as u32))).collect())
            .collect();
        let mut p = Product {
            // Placeholder until the rows are built at the end (avoids copying the input model).
            model: Lcmdp::from_parts_unvalidated(LcmdpParts {
                row_groups: vec![0],
                row_ptr: vec![0],
                ..Default::default()
            })?,
            origin: Vec::new(),
            dfa_states: Vec::new(),
            accepting: Vec::new(),
            next,
            dfa_initial,
            radix,
            num_symbols,
            model_row_groups: model.row_groups().to_vec(),
            index: Index::Identity,
            full,
        };
        match mode {
            ProductMode::Full => {
                if full.states > u32::MAX as u64 - 1 {
                    return Err(Error::TooLarge(full.states, "states"));
                }
                if full.choices > u32::MAX as u64 - 1 {
                    return Err(Error::TooLarge(full.choices, "choices"));
                }
                let k = specs.len();
                p.origin = (0..full.states).map(|x| StateId((x / tuples) as u32)).collect();
                p.dfa_states = vec![0u32; full.states as usize * k];
                let mut tuple = vec![0u32; k];
                for x in 0..full.states as usize {
                    p.decode_tuple((x as u64) % tuples, &mut tuple);
                    p.dfa_states[x * k..(x + 1) * k].copy_from_slice(&tuple);
                }
                p.index = Index::Identity;
            }
            ProductMode::Reachable => p.explore(model)?,
        }
        p.accepting = (0..specs.len())
            .map(|j| {
                (0..p.origin.len())
                    .map(|x| model.is_goal(p.origin[x]) && accepting_q[j][p.dfa_states[x * specs.len() + j] as usize])
                    .collect()
            })
            .collect();
        p.model = p.build_model(model)?;
        Ok(p)
    }

    /// The code of `(s, tuple)`: `s * prod(radix) + mixed-radix(tuple)`.
    #[inline]
    fn code(&self, s: u32, tuple: &[u32]) -> u64 {
        let mut c = s as u64;
        for (j, &q) in tuple.iter().enumerate() {
            c = c * self.radix[j] as u64 + q as u64;
        }
        c
    }

    fn decode_tuple(&self, mut t: u64, out: &mut [u32]) {
        for j in (0..out.len()).rev() {
            out[j] = (t % self.radix[j] as u64) as u32;
            t /= self.radix[j] as u64;
        }
    }

    /// DFA states after reading the first symbol from the initial DFA states.
    fn start_tuple(&self, y: SymbolId, out: &mut [u32]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.next[j][self.dfa_initial[j] as usize * self.num_symbols + y.as_usize()];
        }
    }

    /// Breadth-first exploration from the initial states; fills origin, dfa_states and the index.
    fn explore(&mut self, model: &Lcmdp) -> Result<(), Error> {
        let k = self.radix.len();
        let dense = self.full.states <= DENSE_INDEX_LIMIT;
        let tuples: u64 = self.radix.iter().map(|&r| r as u64).product();
        let mut dense_index = if dense { vec![u32::MAX; self.full.states as usize] } else { Vec::new() };
        let mut sparse_index: HashMap<u64, u32> = HashMap::new();
        let mut origin: Vec<StateId> = Vec::new();
        let mut dfa_states: Vec<u32> = Vec::new();
        let mut insert = |code: u64, s: u32, tuple: &[u32], origin: &mut Vec<StateId>, dfa_states: &mut Vec<u32>| {
            let slot =
                if dense { &mut dense_index[code as usize] } else { sparse_index.entry(code).or_insert(u32::MAX) };
            if *slot == u32::MAX {
                *slot = origin.len() as u32;
                origin.push(StateId(s));
                dfa_states.extend_from_slice(tuple);
            }
        };
        let mut tuple = vec![0u32; k];
        for &(s, _) in model.initial() {
            self.start_tuple(model.labels().symbol(s), &mut tuple);
            insert(self.code(s.0, &tuple), s.0, &tuple, &mut origin, &mut dfa_states);
        }
        let mut layer = 0..origin.len();
        while !layer.is_empty() {
            // Successor codes of the whole layer, in parallel and in a fixed order.
            let this = &*self;
            let origin_ref = &origin;
            let dfa_ref = &dfa_states;
            // Successor codes of the whole layer, in parallel over chunks of states, in a fixed order (the
            // chunks are concatenated in order, so the numbering does not depend on the thread count).
            let layer_states: Vec<usize> = layer.clone().collect();
            let succ: Vec<Vec<u64>> = layer_states
                .par_chunks(1024)
                .map(|chunk| {
                    let mut out = Vec::new();
                    let mut q2 = vec![0u32; k];
                    for &x in chunk {
                        let s = origin_ref[x];
                        if model.is_goal(s) {
                            continue;
                        }
                        let qs = &dfa_ref[x * k..(x + 1) * k];
                        for c in model.choice_range(s) {
                            let (ts, _) = model.successors(ChoiceId::new(c));
                            for &t in ts {
                                let y = model.labels().symbol(StateId(t)).as_usize();
                                for j in 0..k {
                                    q2[j] = this.next[j][qs[j] as usize * this.num_symbols + y];
                                }
                                out.push(this.code(t, &q2));
                            }
                        }
                    }
                    out
                })
                .collect();
            let start = origin.len();
            for list in succ {
                for code in list {
                    let t = (code / tuples) as u32;
                    self.decode_tuple(code % tuples, &mut tuple);
                    insert(code, t, &tuple, &mut origin, &mut dfa_states);
                }
            }
            if origin.len() as u64 > u32::MAX as u64 - 1 {
                return Err(Error::TooLarge(origin.len() as u64, "states"));
            }
            layer = start..origin.len();
        }
        self.origin = origin;
        self.dfa_states = dfa_states;
        self.index = if dense { Index::Dense(dense_index) } else { Index::Sparse(sparse_index) };
        Ok(())
    }

    /// The product state id of a code, if it exists.
    #[inline]
    fn id_of_code(&self, code: u64) -> Option<u32> {
        match &self.index {
            Index::Identity => (code < self.full.states).then_some(code as u32),
            Index::Dense(v) => v.get(code as usize).copied().filter(|&i| i != u32::MAX),
            Index::Sparse(m) => m.get(&code).copied(),
        }
    }

    /// Builds the product's transition rows (in parallel, in chunks of states) and wraps them as an Lcmdp.
    fn build_model(&self, model: &Lcmdp) -> Result<Lcmdp, Error> {
        let n = self.origin.len();
        let k = self.radix.len();
        let num_costs = model.cost_names().len();
        const CHUNK: usize = 4096;
        struct Chunk {
            groups: Vec<u32>,
            row_len: Vec<u32>,
            col_idx: Vec<u32>,
            values: Vec<f64>,
            model_choice: Vec<u32>,
        }
        let chunks: Vec<Chunk> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|ci| {
                let mut ch = Chunk {
                    groups: Vec::new(),
                    row_len: Vec::new(),
                    col_idx: Vec::new(),
                    values: Vec::new(),
                    model_choice: Vec::new(),
                };
                let mut q2 = vec![0u32; k];
                let mut row: Vec<(u32, f64)> = Vec::new();
                for x in ci * CHUNK..((ci + 1) * CHUNK).min(n) {
                    let s = self.origin[x];
                    if model.is_goal(s) {
                        ch.groups.push(0);
                        continue;
                    }
                    let qs = &self.dfa_states[x * k..(x + 1) * k];
                    let range = model.choice_range(s);
                    ch.groups.push(range.len() as u32);
                    for c in range {
                        let (ts, ps) = model.successors(ChoiceId::new(c));
                        row.clear();
                        for (&t, &p) in ts.iter().zip(ps) {
                            let y = model.labels().symbol(StateId(t)).as_usize();
                            for j in 0..k {
                                q2[j] = self.next[j][qs[j] as usize * self.num_symbols + y];
                            }
                            let id = self.id_of_code(self.code(t, &q2)).expect("successor of an explored state");
                            row.push((id, p));
                        }
                        row.sort_unstable_by_key(|&(t, _)| t);
                        ch.row_len.push(row.len() as u32);
                        ch.col_idx.extend(row.iter().map(|&(t, _)| t));
                        ch.values.extend(row.iter().map(|&(_, p)| p));
                        ch.model_choice.push(c as u32);
                    }
                }
                ch
            })
            .collect();
        let num_choices: usize = chunks.iter().map(|c| c.row_len.len()).sum();
        if num_choices as u64 > u32::MAX as u64 - 1 {
            return Err(Error::TooLarge(num_choices as u64, "choices"));
        }
        let nnz: usize = chunks.iter().map(|c| c.col_idx.len()).sum();
        if nnz as u64 > u32::MAX as u64 {
            return Err(Error::TooLarge(nnz as u64, "transitions"));
        }
        let mut row_groups = Vec::with_capacity(n + 1);
        row_groups.push(0u32);
        let mut row_ptr = Vec::with_capacity(num_choices + 1);
        row_ptr.push(0u32);
        let mut col_idx = Vec::with_capacity(nnz);
        let mut values = Vec::with_capacity(nnz);
        let mut model_choice = Vec::with_capacity(num_choices);
        for ch in chunks {
            for g in ch.groups {
                row_groups.push(row_groups.last().unwrap() + g);
            }
            for l in ch.row_len {
                row_ptr.push(row_ptr.last().unwrap() + l);
            }
            col_idx.extend_from_slice(&ch.col_idx);
            values.extend_from_slice(&ch.values);
            model_choice.extend_from_slice(&ch.model_choice);
        }
        let mut costs = Vec::with_capacity(num_choices * num_costs);
        let mc = model.costs();
        for kk in 0..num_costs {
            costs.extend(model_choice.iter().map(|&c| mc[(c as usize, kk)]));
        }
        let choice_action = model_choice.iter().map(|&c| model.action(ChoiceId(c))).collect();
        let state_symbol: Vec<SymbolId> = self.origin.iter().map(|&s| model.labels().symbol(s)).collect();
        let labels = lcmdp::Labels::from_parts(
            model.labels().props().to_vec(),
            model.labels().symbols().to_vec(),
            state_symbol,
        )?;
        let mut tuple = vec![0u32; k];
        let initial = model
            .initial()
            .iter()
            .map(|&(s, p)| {
                self.start_tuple(model.labels().symbol(s), &mut tuple);
                (StateId(self.id_of_code(self.code(s.0, &tuple)).expect("initial state explored")), p)
            })
            .collect();
        let goal = self.origin.iter().map(|&s| model.is_goal(s)).collect();
        Ok(Lcmdp::from_parts_unvalidated(LcmdpParts {
            row_groups,
            row_ptr,
            col_idx,
            values,
            choice_action,
            action_names: model.action_names().to_vec(),
            costs,
            cost_names: model.cost_names().to_vec(),
            labels: Some(labels),
            initial,
            goal,
        })?)
    }

    /// The product as a model.
    pub fn model(&self) -> &Lcmdp {
        &self.model
    }

    /// Number of specifications (DFAs) in the product.
    pub fn num_specs(&self) -> usize {
        self.radix.len()
    }

    /// The model state of product state `x`.
    #[inline]
    pub fn origin(&self, x: StateId) -> StateId {
        self.origin[x.as_usize()]
    }

    /// The state of DFA `j` in product state `x`.
    #[inline]
    pub fn dfa_state(&self, x: StateId, j: usize) -> DfaState {
        DfaState(self.dfa_states[x.as_usize() * self.radix.len() + j])
    }

    /// For spec `j`, which product states are absorbing and accepting.
    pub fn accepting(&self, j: usize) -> &[bool] {
        &self.accepting[j]
    }

    /// The sizes of the full product (`|S| * prod |Q_j|` states), whatever was built.
    pub fn full_size(&self) -> FullSize {
        self.full
    }

    /// The product state `(s, qs)`, if it exists in this product.
    pub fn lookup(&self, s: StateId, qs: &[DfaState]) -> Option<StateId> {
        let tuple: Vec<u32> = qs.iter().map(|q| q.0).collect();
        self.id_of_code(self.code(s.0, &tuple)).map(StateId)
    }

    /// The product state for model state `s` and the DFA states in `qs` (raw `u32`s, one per spec): the
    /// allocation-free form of [`Product::lookup`] for simulation loops.
    #[inline]
    pub fn lookup_raw(&self, s: StateId, qs: &[u32]) -> Option<StateId> {
        self.id_of_code(self.code(s.0, qs)).map(StateId)
    }

    /// Sets `qs` to the DFA states after reading the first symbol `y` (the label of the initial state).
    #[inline]
    pub fn start_dfa_states(&self, y: SymbolId, qs: &mut [u32]) {
        self.start_tuple(y, qs)
    }

    /// Advances the DFA states `qs` by reading model symbol `y`.
    #[inline]
    pub fn advance(&self, qs: &mut [u32], y: SymbolId) {
        for (j, q) in qs.iter_mut().enumerate() {
            *q = self.next[j][*q as usize * self.num_symbols + y.as_usize()];
        }
    }

    /// The model choice that product choice `c` of product state `x` copies (same action, same
    /// probabilities over model states, same costs).
    #[inline]
    pub fn model_choice(&self, x: StateId, c: ChoiceId) -> ChoiceId {
        let s = self.origin(x).as_usize();
        let offset = c.as_usize() - self.model.row_groups()[x.as_usize()] as usize;
        ChoiceId(self.model_row_groups[s] + offset as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lcmdp::LcmdpBuilder;

    /// A 2x2 "grid": 0 -> {1, 2} -> 3 (goal). Labels A, D, C, D.
    fn diamond() -> Lcmdp {
        let mut b = LcmdpBuilder::new(4, &["risk"]);
        b.add_choice(StateId(0), "split", &[(StateId(1), 0.5), (StateId(2), 0.5)], &[1.0]);
        b.add_choice(StateId(1), "go", &[(StateId(3), 1.0)], &[2.0]);
        b.add_choice(StateId(2), "go", &[(StateId(3), 1.0)], &[3.0]);
        b.set_goal(StateId(3)).set_initial(&[(StateId(0), 1.0)]);
        for (s, l) in [(0, "A"), (1, "D"), (2, "B"), (3, "D")] {
            b.add_label(StateId(s), l);
        }
        b.build().unwrap()
    }

    #[test]
    fn reachable_product_of_the_diamond() {
        let m = diamond();
        let letters = m.labels().region_letters().unwrap();
        let dfa = Dfa::from_language("(A+B)*D(D)*", &letters).unwrap();
        let spec = SpecAutomaton::new(&dfa, &m).unwrap();
        let p = Product::build(&m, std::slice::from_ref(&spec), ProductMode::Reachable).unwrap();
        // By hand: (0,q0) -> (1,q1) [D], (2,q0) [B]; (1,q1) -> (3,q1) accepting; (2,q0) -> (3,q1) accepting.
        // (3,q1) is reached twice but is one state: 4 states in all.
        assert_eq!(p.model().num_states(), 4);
        assert_eq!(p.accepting(0).iter().filter(|&&a| a).count(), 1);
        let full = Product::build(&m, &[spec], ProductMode::Full).unwrap();
        assert_eq!(full.model().num_states(), 12);
        assert_eq!(full.model().num_choices(), 9); // 3 model choices x 3 DFA states
        // Product choices copy model choices.
        for x in 0..p.model().num_states() {
            let x = StateId::new(x);
            for c in p.model().choice_range(x) {
                let mc = p.model_choice(x, ChoiceId::new(c));
                assert_eq!(p.model().cost(ChoiceId::new(c), lcmdp::CostId(0)), m.cost(mc, lcmdp::CostId(0)));
            }
        }
    }

    #[test]
    fn two_specs_iterate_the_product() {
        let m = diamond();
        let letters = m.labels().region_letters().unwrap();
        let d1 = Dfa::from_language("(A+B)*D(D)*", &letters).unwrap();
        let d2 = Dfa::from_regex(".*B.*", &letters).unwrap();
        let specs = [SpecAutomaton::new(&d1, &m).unwrap(), SpecAutomaton::new(&d2, &m).unwrap()];
        let p = Product::build(&m, &specs, ProductMode::Reachable).unwrap();
        // Words: A D D (spec 1 yes, spec 2 no) and A B D (spec 1 yes, spec 2 yes): the goal is reached in two
        // distinct product states, one accepting for both specs.
        assert_eq!(p.model().num_states(), 5);
        assert_eq!(p.accepting(0).iter().filter(|&&a| a).count(), 2);
        assert_eq!(p.accepting(1).iter().filter(|&&a| a).count(), 1);
        assert_eq!(p.full_size().states, 4 * (d1.num_states() * d2.num_states()) as u64);
    }
}
