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
//! fast path). Both run in parallel with rayon: the reachable exploration is level-synchronous (each
//! breadth-first layer is expanded in parallel chunks that claim new states in an atomic index; the claims
//! reproduce the sequential first-discovery order), and the transition rows are written in place, each chunk
//! of states filling its own slice of the final arrays. Results do not depend on the number of threads: the
//! states are numbered in breadth-first order of first discovery, whatever the thread count.
//!
//! # Example
//! A 3-state DFA like the paper's (`A*DD*`: no D yet, D seen, dead) on a 3-state chain `A -> D -> goal(D)`.
//! ```
//! use automaton::Dfa;
//! use lcmdp::{LcmdpBuilder, StateId};
//! use product::{Product, ProductMode, SpecAutomaton};
//!
//! let mut b = LcmdpBuilder::new(3, &["length"]);
//! b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
//! b.add_choice(StateId::new(1), "go", &[(StateId::new(2), 1.0)], &[1.0]);
//! b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
//! for (s, l) in [(0, "A"), (1, "D"), (2, "D")] { b.add_label(StateId::new(s), l); }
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
#![deny(missing_docs)]

use std::collections::HashMap;
use std::sync::atomic::AtomicU32;
use std::sync::atomic::Ordering::Relaxed;

use automaton::{Dfa, DfaState, Letter};
use lcmdp::{ChoiceId, Lcmdp, LcmdpParts, StateId, SymbolId};
use rayon::prelude::*;

/// What can go wrong when building a product.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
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
    /// The product is larger than [`MAX_SIZE`] (its states, counted once for the model state and once per
    /// spec's DFA state, its choices or its transitions), or its full state space is too large for the 64-bit
    /// codes of its states; found before the arrays it would take are allocated.
    #[error("{}", too_large_message(what, *size, *limit, *model_states, dfa_states, counter_values))]
    TooLarge {
        /// What is too large: `full product's choices`, `reachable product's transitions`, ...
        what: String,
        /// How large (`None`: beyond 2^64), or how large it was when the limit was passed.
        size: Option<u64>,
        /// The limit (`None`: what the 64-bit codes of the product's states count).
        limit: Option<u64>,
        /// States of the model.
        model_states: u64,
        /// States of each spec's DFA, in the specs' order.
        dfa_states: Vec<u32>,
        /// Values of each budget counter (its budget in units, plus 0 and *over*), in order.
        counter_values: Vec<u32>,
    },
    /// A budget counter's units do not cover the model's choices.
    #[error("budget counter {counter}: {got} units given, expected one per model choice ({expected})")]
    CounterMap {
        /// Index of the counter.
        counter: usize,
        /// Entries given.
        got: usize,
        /// Choices of the model.
        expected: usize,
    },
    /// A spec is read within a budget counter that is not given.
    #[error("spec {spec}: within budget counter {counter}, but {counters} counters are given")]
    Within {
        /// Index of the spec.
        spec: usize,
        /// The counter it names.
        counter: usize,
        /// Counters given.
        counters: usize,
    },
    /// The model's region letters could not be read.
    #[error("{0}")]
    Labels(String),
    /// The product arrays were inconsistent (a bug).
    #[error(transparent)]
    Model(#[from] lcmdp::Error),
}

/// The largest product built: at most 2^30 (about 1.07 billion) state entries (its states, each counted once
/// for the model state and once per spec's DFA state: the arrays it keeps per state), choices and transitions.
/// Its rows take 12 bytes a transition (a `u32` target and an `f64` probability), so the largest product's
/// rows alone take 12.9 GB, and the pruning, the solver and the evaluation take several times that. Raise it
/// for a larger machine (its ids are `u32`: at most 2^32 - 2).
pub const MAX_SIZE: u64 = 1 << 30;

/// The message of [`Error::TooLarge`].
fn too_large_message(
    what: &str,
    size: Option<u64>,
    limit: Option<u64>,
    model_states: u64,
    dfa_states: &[u32],
    counter_values: &[u32],
) -> String {
    let size = size.map_or("more than 2^64".to_string(), |n| n.to_string());
    let limit = limit
        .map_or("too many for the 64-bit codes of its states".to_string(), |l| format!("more than the limit of {l}"));
    let counters = if counter_values.is_empty() {
        String::new()
    } else {
        let v: Vec<String> = counter_values.iter().map(u32::to_string).collect();
        format!(" x the values of the budget counters ({})", v.join(", "))
    };
    format!(
        "the {what} would be {size}, {limit} ({model_states} model states x the DFA states of {}{counters})",
        describe_specs(dfa_states)
    )
}

/// The specs and their DFA sizes in a few words: `spec 0 (3 states)`, `specs 0 to 62 (2 states each)`, runs of
/// equal sizes joined.
fn describe_specs(dfa_states: &[u32]) -> String {
    if dfa_states.is_empty() {
        return "no spec".into();
    }
    let mut parts = Vec::new();
    let mut start = 0;
    for i in 1..=dfa_states.len() {
        if i == dfa_states.len() || dfa_states[i] != dfa_states[start] {
            let n = dfa_states[start];
            parts.push(match i - start {
                1 => format!("spec {start} ({n} states)"),
                _ => format!("specs {start} to {} ({n} states each)", i - 1),
            });
            start = i;
        }
    }
    parts.join(", ")
}

/// A specification's DFA together with the letter each model symbol reads as.
#[derive(Clone, Debug)]
pub struct SpecAutomaton<'a> {
    dfa: &'a Dfa,
    letter_of_symbol: Vec<Letter>,
    within: Option<usize>,
}

impl<'a> SpecAutomaton<'a> {
    /// A DFA built over the model's symbols in order: symbol `y` reads as `Letter::new(y)` (the DFA was built from
    /// `model.labels().region_letters()` or an equivalent one-letter-per-symbol alphabet).
    ///
    /// # Errors
    /// [`Error::LetterMap`] if the DFA's alphabet does not have one letter per model symbol.
    pub fn new(dfa: &'a Dfa, model: &Lcmdp) -> Result<Self, Error> {
        let n = model.labels().symbols().len();
        if dfa.num_letters() != n {
            return Err(Error::LetterMap { spec: 0, got: dfa.num_letters(), expected: n });
        }
        Ok(SpecAutomaton { dfa, letter_of_symbol: (0..n as u32).map(Letter::from_u32).collect(), within: None })
    }

    /// A DFA with an explicit letter for every model symbol.
    pub fn with_letters(dfa: &'a Dfa, letter_of_symbol: Vec<Letter>) -> Self {
        SpecAutomaton { dfa, letter_of_symbol, within: None }
    }

    /// The spec read within budget counter `counter` of [`Product::build_with_counters`]: a goal state accepts
    /// it only when the DFA accepts and the counter is not *over* its budget.
    pub fn within(mut self, counter: usize) -> Self {
        self.within = Some(counter);
        self
    }

    /// The DFA.
    pub fn dfa(&self) -> &Dfa {
        self.dfa
    }
}

/// A budget counter: a memory component that counts the units of one cost spent so far, `0..=budget`, or is
/// *over* (`budget + 1`) once the goal can no longer be reached within the budget. A choice `c` of model state
/// `s` taken with `v` units spent moves to successor `t` with `v + units[c]` units spent, or *over* when that
/// plus the fewest units from `t` to a goal ([`min_units_to_goal`]) exceeds the budget; over stays over. A
/// state that is out of budget is merged into *over* as soon as it is entered (the counter's pruning: every
/// continuation from it ends over budget, so what it spent no longer matters), exactly as a DFA's states from
/// which no accepting state is reachable are one dead state. The initial value is 0, or over when the initial
/// state cannot reach a goal within the budget.
#[derive(Clone, Debug)]
pub struct BudgetCounter {
    units: Vec<u32>,
    budget: u32,
}

impl BudgetCounter {
    /// A counter over `units` (one per model choice, in the model's choice order) with `budget` units.
    /// Units above `budget + 1` are read as `budget + 1` (any of them goes over at once).
    pub fn new(units: Vec<u32>, budget: u32) -> Self {
        let cap = budget.saturating_add(1);
        BudgetCounter { units: units.into_iter().map(|u| u.min(cap)).collect(), budget }
    }

    /// The budget, in units.
    pub fn budget(&self) -> u32 {
        self.budget
    }

    /// The value that means *over*: `budget + 1`.
    pub fn over(&self) -> u32 {
        self.budget + 1
    }
}

/// Per model state, the fewest `units` (one per model choice) a path of positive probability spends to reach a
/// goal state (0 at a goal; `u32::MAX` where no goal is reachable): Dijkstra's algorithm on the reversed graph.
pub fn min_units_to_goal(model: &Lcmdp, units: &[u32]) -> Vec<u32> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = model.num_states();
    let groups = model.row_groups();
    // The reversed graph: for every state, the choices that can enter it.
    let (count, into) = model.reverse_choice_graph();
    let mut owner = vec![0u32; model.num_choices()];
    for s in 0..n {
        for c in groups[s]..groups[s + 1] {
            owner[c as usize] = s as u32;
        }
    }
    let mut dist = vec![u64::MAX; n];
    let mut heap = BinaryHeap::new();
    for (s, d) in dist.iter_mut().enumerate() {
        if model.is_goal(StateId::new(s)) {
            *d = 0;
            heap.push(Reverse((0u64, s as u32)));
        }
    }
    while let Some(Reverse((d, t))) = heap.pop() {
        if d > dist[t as usize] {
            continue;
        }
        for &c in &into[count[t as usize] as usize..count[t as usize + 1] as usize] {
            let s = owner[c as usize] as usize;
            if model.is_goal(StateId::new(s)) {
                continue;
            }
            let cand = d + u64::from(units[c as usize]);
            if cand < dist[s] {
                dist[s] = cand;
                heap.push(Reverse((cand, s as u32)));
            }
        }
    }
    dist.into_iter().map(|d| d.min(u64::from(u32::MAX)) as u32).collect()
}

/// A budget counter as the product uses it: its units, its budget and the fewest units to a goal per state.
#[derive(Clone, Debug)]
struct CounterTable {
    units: Vec<u32>,
    budget: u32,
    to_goal: Vec<u32>,
}

impl CounterTable {
    /// The value after choice `c` from value `v` into state `t`.
    #[inline]
    fn step(&self, v: u32, c: u32, t: u32) -> u32 {
        let over = self.budget + 1;
        if v >= over {
            return over;
        }
        let n = u64::from(v) + u64::from(self.units[c as usize]);
        if n + u64::from(self.to_goal[t as usize]) > u64::from(self.budget) { over } else { n as u32 }
    }

    /// The initial value in state `s`.
    #[inline]
    fn start(&self, s: u32) -> u32 {
        if self.to_goal[s as usize] > self.budget { self.budget + 1 } else { 0 }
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

/// All successors of all choices of `s`, in choice order (the choices of a state are consecutive CSR rows).
#[inline]
fn successors_of_state(model: &Lcmdp, s: StateId) -> (&[u32], &[f64]) {
    let range = model.choice_range(s);
    let t = model.transitions();
    let ptr = t.symbolic().row_ptr();
    let (a, b) = (ptr[range.start] as usize, ptr[range.end] as usize);
    (&t.symbolic().col_idx()[a..b], &t.val()[a..b])
}

/// The `n + 1` exclusive prefix sums of `len(0), .., len(n - 1)`, computed in parallel blocks; `Err(total)` if
/// the total does not fit a u32.
fn offsets(n: usize, len: impl Fn(usize) -> u32 + Sync) -> Result<Vec<u32>, u64> {
    const BLOCK: usize = 1 << 14;
    let sums: Vec<u64> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| (b * BLOCK..((b + 1) * BLOCK).min(n)).map(|i| len(i) as u64).sum())
        .collect();
    let total: u64 = sums.iter().sum();
    if total > u32::MAX as u64 {
        return Err(total);
    }
    let mut bases = Vec::with_capacity(sums.len());
    let mut acc = 0u32;
    for &s in &sums {
        bases.push(acc);
        acc += s as u32;
    }
    let mut out = vec![0u32; n + 1];
    out[1..].par_chunks_mut(BLOCK).zip(bases).enumerate().for_each(|(b, (chunk, mut acc))| {
        for (j, o) in chunk.iter_mut().enumerate() {
            acc += len(b * BLOCK + j);
            *o = acc;
        }
    });
    Ok(out)
}

/// Cuts `v` into consecutive pieces `bounds[i]..bounds[i + 1]` (`bounds` increasing, from 0 to `v.len()`).
fn split_at_offsets<'a, T>(mut v: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (piece, rest) = std::mem::take(&mut v).split_at_mut(w[1] - w[0]);
        out.push(piece);
        v = rest;
    }
    out
}

/// Fewest states of a layer chunk in the parallel exploration (small in tests, to exercise many chunks).
const MIN_CHUNK: usize = if cfg!(test) { 2 } else { 64 };

/// Largest full product for which the reachable construction keeps a dense code -> id table (4 bytes each).
const DENSE_INDEX_LIMIT: u64 = 1 << 27;

/// A product model with the map back to (model state, DFA states) and the accepting sets.
#[derive(Clone, Debug)]
pub struct Product {
    model: Lcmdp,
    /// Model state of every product state.
    origin: Vec<StateId>,
    /// The memory, flat: `dfa_states[x * w + j]`, the `k` DFA states then the counters' values (`w` entries).
    dfa_states: Vec<u32>,
    /// Per spec, per product state: absorbing and accepting.
    accepting: Vec<Vec<bool>>,
    /// Number of specs (the first `k` memory entries).
    k: usize,
    /// The budget counters (the last memory entries).
    counters: Vec<CounterTable>,
    /// Per counter, per product state: absorbing and not over budget.
    within: Vec<Vec<bool>>,
    /// Per spec: `next[j][q * num_symbols + y]`, the DFA step on model symbol `y`.
    next: Vec<Vec<u32>>,
    /// Per spec: the DFA's initial state.
    dfa_initial: Vec<u32>,
    /// Per spec: number of DFA states (the mixed radix of codes).
    radix: Vec<u32>,
    num_symbols: usize,
    /// The symbol of every model state (for [`Product::step_memory`]).
    state_symbols: Vec<SymbolId>,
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
        Self::build_with(model, specs, &[], mode, false)
    }

    /// Builds the product of `model` with the DFAs of `specs` and the budget counters `counters`: the memory
    /// of a product state is the DFA states, then the counters' values ([`BudgetCounter`]).
    ///
    /// # Errors
    /// As [`Product::build`]; [`Error::CounterMap`] for a counter without one unit per model choice,
    /// [`Error::Within`] for a spec within a counter that is not given.
    pub fn build_with_counters(
        model: &Lcmdp,
        specs: &[SpecAutomaton<'_>],
        counters: &[BudgetCounter],
        mode: ProductMode,
    ) -> Result<Self, Error> {
        Self::build_with(model, specs, counters, mode, false)
    }

    /// [`Product::build`]; `force_sequential` numbers reachable states with the sequential reference
    /// exploration instead of the parallel one (the tests compare the two).
    fn build_with(
        model: &Lcmdp,
        specs: &[SpecAutomaton<'_>],
        counters: &[BudgetCounter],
        mode: ProductMode,
        force_sequential: bool,
    ) -> Result<Self, Error> {
        let num_symbols = model.labels().symbols().len();
        for (i, c) in counters.iter().enumerate() {
            if c.units.len() != model.num_choices() {
                return Err(Error::CounterMap { counter: i, got: c.units.len(), expected: model.num_choices() });
            }
        }
        if let Some((j, i)) =
            specs.iter().enumerate().find_map(|(j, s)| s.within.filter(|&i| i >= counters.len()).map(|i| (j, i)))
        {
            return Err(Error::Within { spec: j, counter: i, counters: counters.len() });
        }
        let counters: Vec<CounterTable> = counters
            .iter()
            .map(|c| CounterTable {
                units: c.units.clone(),
                budget: c.budget,
                to_goal: min_units_to_goal(model, &c.units),
            })
            .collect();
        let mut next = Vec::with_capacity(specs.len());
        for (j, spec) in specs.iter().enumerate() {
            if spec.letter_of_symbol.len() != num_symbols {
                return Err(Error::LetterMap { spec: j, got: spec.letter_of_symbol.len(), expected: num_symbols });
            }
            let dfa = spec.dfa;
            if let Some((y, l)) =
                spec.letter_of_symbol.iter().enumerate().find(|(_, l)| l.as_usize() >= dfa.num_letters())
            {
                return Err(Error::Letter { spec: j, symbol: y, letter: l.as_u32(), letters: dfa.num_letters() });
            }
            let mut table = vec![0u32; dfa.num_states() * num_symbols];
            for q in 0..dfa.num_states() {
                for (y, &l) in spec.letter_of_symbol.iter().enumerate() {
                    table[q * num_symbols + y] = dfa.next(DfaState::new(q), l).as_u32();
                }
            }
            next.push(table);
        }
        let radix: Vec<u32> =
            specs.iter().map(|s| s.dfa.num_states() as u32).chain(counters.iter().map(|c| c.budget + 2)).collect();
        let k = specs.len();
        // The full product's sizes, checked: its states' codes must fit 64 bits, whatever is built.
        let tuples = radix.iter().try_fold(1u64, |acc, &r| acc.checked_mul(r as u64));
        let times = |n: usize| tuples.and_then(|t| t.checked_mul(n as u64));
        let (Some(tuples), Some(states), Some(choices)) =
            (tuples, times(model.num_states()), times(model.num_choices()))
        else {
            return Err(Error::TooLarge {
                what: "full product's states".into(),
                size: None,
                limit: None,
                model_states: model.num_states() as u64,
                dfa_states: radix[..k].to_vec(),
                counter_values: radix[k..].to_vec(),
            });
        };
        let full = FullSize { states, choices };
        let dfa_initial: Vec<u32> = specs.iter().map(|s| s.dfa.initial().as_u32()).collect();
        let accepting_q: Vec<Vec<bool>> = specs
            .iter()
            .map(|s| (0..s.dfa.num_states()).map(|q| s.dfa.is_accepting(DfaState::new(q))).collect())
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
            k,
            counters,
            within: Vec::new(),
            next,
            dfa_initial,
            radix,
            num_symbols,
            state_symbols: model.labels().state_symbols().to_vec(),
            model_row_groups: model.row_groups().to_vec(),
            index: Index::Identity,
            full,
        };
        match mode {
            ProductMode::Full => {
                // Every size is known before anything is allocated.
                let w = p.radix.len() as u64;
                let entries = full.states.checked_mul(w + 1);
                if entries.is_none_or(|e| e > MAX_SIZE) {
                    let what = "full product's state entries (states x (1 + specs))";
                    return Err(p.too_large(model, what, entries, MAX_SIZE));
                }
                if full.choices > MAX_SIZE {
                    return Err(p.too_large(model, "full product's choices", Some(full.choices), MAX_SIZE));
                }
                let transitions = tuples.checked_mul(model.num_transitions() as u64);
                if transitions.is_none_or(|t| t > MAX_SIZE) {
                    return Err(p.too_large(model, "full product's transitions", transitions, MAX_SIZE));
                }
                let w = p.radix.len();
                p.origin = (0..full.states).into_par_iter().map(|x| StateId::from_u32((x / tuples) as u32)).collect();
                let mut dfa_states = vec![0u32; full.states as usize * w];
                if w > 0 {
                    dfa_states
                        .par_chunks_mut(w)
                        .enumerate()
                        .for_each(|(x, out)| p.decode_tuple(x as u64 % tuples, out));
                }
                p.dfa_states = dfa_states;
                p.index = Index::Identity;
            }
            ProductMode::Reachable => p.explore(model, force_sequential)?,
        }
        let w = p.radix.len();
        let within_counter = |x: usize, i: usize| p.dfa_states[x * w + k + i] <= p.counters[i].budget;
        p.accepting = (0..specs.len())
            .map(|j| {
                (0..p.origin.len())
                    .into_par_iter()
                    .map(|x| {
                        model.is_goal(p.origin[x])
                            && accepting_q[j][p.dfa_states[x * w + j] as usize]
                            && specs[j].within.is_none_or(|i| within_counter(x, i))
                    })
                    .collect()
            })
            .collect();
        p.within = (0..p.counters.len())
            .map(|i| {
                (0..p.origin.len())
                    .into_par_iter()
                    .map(|x| model.is_goal(p.origin[x]) && within_counter(x, i))
                    .collect()
            })
            .collect();
        p.model = p.build_model(model)?;
        Ok(p)
    }

    /// [`Error::TooLarge`] for this product of `model`.
    fn too_large(&self, model: &Lcmdp, what: &str, size: Option<u64>, limit: u64) -> Error {
        Error::TooLarge {
            what: what.to_string(),
            size,
            limit: Some(limit),
            model_states: model.num_states() as u64,
            dfa_states: self.radix[..self.k].to_vec(),
            counter_values: self.radix[self.k..].to_vec(),
        }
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

    /// The memory in initial state `s`: the DFA states after reading its symbol `y` from the initial DFA
    /// states, then the counters' initial values.
    fn start_tuple(&self, s: u32, y: SymbolId, out: &mut [u32]) {
        for (j, o) in out.iter_mut().enumerate().take(self.k) {
            *o = self.next[j][self.dfa_initial[j] as usize * self.num_symbols + y.as_usize()];
        }
        for (i, c) in self.counters.iter().enumerate() {
            out[self.k + i] = c.start(s);
        }
    }

    /// Breadth-first exploration from the initial states; fills origin, dfa_states and the index. States are
    /// numbered layer by layer in order of first discovery (layer order, then choice order, then successor
    /// order), whatever the number of threads.
    fn explore(&mut self, model: &Lcmdp, force_sequential: bool) -> Result<(), Error> {
        let dense = self.full.states <= DENSE_INDEX_LIMIT;
        if dense && !force_sequential { self.explore_dense(model) } else { self.explore_sequential(model, dense) }
    }

    /// The code of the successor `(t, delta(qs, L(t)), counters)` of a state with memory `qs` by model choice
    /// `mc` (`y` the symbol of `t`).
    #[inline]
    fn successor_code(&self, qs: &[u32], mc: u32, t: u32, y: usize) -> u64 {
        let mut c = t as u64;
        for (j, &q) in qs.iter().enumerate().take(self.k) {
            c = c * self.radix[j] as u64 + self.next[j][q as usize * self.num_symbols + y] as u64;
        }
        for (i, counter) in self.counters.iter().enumerate() {
            c = c * self.radix[self.k + i] as u64 + counter.step(qs[self.k + i], mc, t) as u64;
        }
        c
    }

    /// Level-synchronous parallel exploration with a dense atomic index (code -> id).
    ///
    /// Each layer is cut into chunks processed in parallel. An index entry holds a final id (`< CLAIM`), a
    /// claim `CLAIM + chunk` by the lowest chunk of the current layer that reached the code so far
    /// (`fetch_min`), or `u32::MAX` (unseen). A chunk lists the codes it claimed, in its own order of first
    /// occurrence; after the layer, a code is kept in the list of the chunk whose claim survived (the lowest
    /// chunk that reaches it), and lists are numbered in chunk order. This is exactly the sequential
    /// first-discovery order, so the numbering does not depend on the chunking or the number of threads.
    fn explore_dense(&mut self, model: &Lcmdp) -> Result<(), Error> {
        // Ids of a dense product are below DENSE_INDEX_LIMIT = CLAIM, so ids, claims and "unseen" are ordered.
        const CLAIM: u32 = DENSE_INDEX_LIMIT as u32;
        const UNSEEN: u32 = u32::MAX;
        let k = self.radix.len();
        let tuples: u64 = self.radix.iter().map(|&r| r as u64).product();
        let index: Vec<AtomicU32> = (0..self.full.states).into_par_iter().map(|_| AtomicU32::new(UNSEEN)).collect();
        let mut origin: Vec<StateId> = Vec::new();
        let mut dfa_states: Vec<u32> = Vec::new();
        let mut tuple = vec![0u32; k];
        for &(s, _) in model.initial() {
            self.start_tuple(s.as_u32(), model.labels().symbol(s), &mut tuple);
            let code = self.code(s.as_u32(), &tuple) as usize;
            if index[code].load(Relaxed) == UNSEEN {
                index[code].store(origin.len() as u32, Relaxed);
                origin.push(s);
                dfa_states.extend_from_slice(&tuple);
            }
        }
        let symbols = model.labels().state_symbols();
        let threads = rayon::current_num_threads();
        let mut layer = 0..origin.len();
        while !layer.is_empty() {
            // A few chunks per thread (none below 64 states, to keep the per-chunk overhead small).
            let chunk = if threads == 1 { layer.len() } else { layer.len().div_ceil(4 * threads).max(MIN_CHUNK) };
            let num_chunks = layer.len().div_ceil(chunk);
            if num_chunks as u64 >= (UNSEEN - CLAIM) as u64 {
                let limit = (UNSEEN - CLAIM) as u64;
                return Err(self.too_large(model, "product's states in one layer", Some(layer.len() as u64), limit));
            }
            let this = &*self;
            let (origin_ref, dfa_ref, index_ref) = (&origin, &dfa_states, &index);
            let start = layer.start;
            let mut lists: Vec<Vec<u64>> = (0..num_chunks)
                .into_par_iter()
                .map(|ci| {
                    let claim = CLAIM + ci as u32;
                    let mut out = Vec::new();
                    for x in start + ci * chunk..(start + (ci + 1) * chunk).min(layer.end) {
                        let s = origin_ref[x];
                        if model.is_goal(s) {
                            continue;
                        }
                        let qs = &dfa_ref[x * k..(x + 1) * k];
                        // All successors of all choices of `s`, in choice order.
                        let first = model.choice_range(s).start as u32;
                        let (ts, _) = successors_of_state(model, s);
                        let ptr = model.transitions().symbolic().row_ptr();
                        let base = ptr[first as usize];
                        let mut mc = first;
                        for (i, &t) in ts.iter().enumerate() {
                            while ptr[mc as usize + 1] - base <= i as u32 {
                                mc += 1;
                            }
                            let code = this.successor_code(qs, mc, t, symbols[t as usize].as_usize());
                            let slot = &index_ref[code as usize];
                            // Final ids and claims of this or a lower chunk are <= claim: nothing to do.
                            if slot.load(Relaxed) > claim && slot.fetch_min(claim, Relaxed) > claim {
                                out.push(code);
                            }
                        }
                    }
                    out
                })
                .collect();
            // Keep each code only in the list of the chunk whose claim survived.
            lists.par_iter_mut().enumerate().for_each(|(ci, list)| {
                let claim = CLAIM + ci as u32;
                list.retain(|&code| index_ref[code as usize].load(Relaxed) == claim);
            });
            let start = origin.len();
            let added: usize = lists.iter().map(Vec::len).sum();
            let entries = (start + added) as u64 * (k as u64 + 1);
            if entries > MAX_SIZE {
                let what = "reachable product's state entries (states x (1 + specs))";
                return Err(self.too_large(model, what, Some(entries), MAX_SIZE));
            }
            // Number the kept codes in chunk order, each chunk writing its own slice.
            let mut bounds = vec![0usize];
            bounds.extend(lists.iter().scan(0, |acc, l| {
                *acc += l.len();
                Some(*acc)
            }));
            origin.resize(start + added, StateId::new(0));
            dfa_states.resize((start + added) * k, 0);
            let dfa_bounds: Vec<usize> = bounds.iter().map(|&b| b * k).collect();
            let this = &*self;
            split_at_offsets(&mut origin[start..], &bounds)
                .into_par_iter()
                .zip(split_at_offsets(&mut dfa_states[start * k..], &dfa_bounds))
                .zip(&lists)
                .enumerate()
                .for_each(|(ci, ((orig, dfa), list))| {
                    for (i, &code) in list.iter().enumerate() {
                        index_ref[code as usize].store((start + bounds[ci] + i) as u32, Relaxed);
                        orig[i] = StateId::from_u32((code / tuples) as u32);
                        this.decode_tuple(code % tuples, &mut dfa[i * k..(i + 1) * k]);
                    }
                });
            layer = start..origin.len();
        }
        self.origin = origin;
        self.dfa_states = dfa_states;
        self.index = Index::Dense(index.into_par_iter().map(AtomicU32::into_inner).collect());
        Ok(())
    }

    /// Breadth-first exploration with a dense table or (products too large for one) a hash-map index:
    /// successor codes are generated in parallel, states are numbered sequentially in order of first
    /// discovery. The reference for [`Product::explore_dense`].
    fn explore_sequential(&mut self, model: &Lcmdp, dense: bool) -> Result<(), Error> {
        let k = self.radix.len();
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
                origin.push(StateId::from_u32(s));
                dfa_states.extend_from_slice(tuple);
            }
        };
        let mut tuple = vec![0u32; k];
        for &(s, _) in model.initial() {
            self.start_tuple(s.as_u32(), model.labels().symbol(s), &mut tuple);
            insert(self.code(s.as_u32(), &tuple), s.as_u32(), &tuple, &mut origin, &mut dfa_states);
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
                    for &x in chunk {
                        let s = origin_ref[x];
                        if model.is_goal(s) {
                            continue;
                        }
                        let qs = &dfa_ref[x * k..(x + 1) * k];
                        for c in model.choice_range(s) {
                            let (ts, _) = model.successors(ChoiceId::new(c));
                            for &t in ts {
                                let y = model.labels().symbol(StateId::from_u32(t)).as_usize();
                                out.push(this.successor_code(qs, c as u32, t, y));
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
            let entries = origin.len() as u64 * (k as u64 + 1);
            if entries > MAX_SIZE {
                let what = "reachable product's state entries (states x (1 + specs))";
                return Err(self.too_large(model, what, Some(entries), MAX_SIZE));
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

    /// Builds the product's transition rows and wraps them as an Lcmdp. The sizes are known up front (a
    /// product state has the choices of its model state, a product choice the row length of its model
    /// choice: `t -> (t, delta(q, L(t)))` is injective), so every array is allocated once and filled in
    /// parallel in chunks of states, each chunk writing its own slice.
    fn build_model(&self, model: &Lcmdp) -> Result<Lcmdp, Error> {
        const CHUNK: usize = 4096;
        let n = self.origin.len();
        let k = self.radix.len();
        let num_costs = model.cost_names().len();
        let model_groups = model.row_groups();
        let model_ptr = model.transitions().symbolic().row_ptr();
        // The choices and transitions, counted before anything is allocated.
        let (choices, transitions) = (0..n)
            .into_par_iter()
            .map(|x| {
                let s = self.origin[x].as_usize();
                if model.is_goal(self.origin[x]) {
                    return (0u64, 0u64);
                }
                let (a, b) = (model_groups[s] as usize, model_groups[s + 1] as usize);
                ((b - a) as u64, (model_ptr[b] - model_ptr[a]) as u64)
            })
            .reduce(|| (0, 0), |x, y| (x.0 + y.0, x.1 + y.1));
        if choices > MAX_SIZE {
            return Err(self.too_large(model, "reachable product's choices", Some(choices), MAX_SIZE));
        }
        if transitions > MAX_SIZE {
            return Err(self.too_large(model, "reachable product's transitions", Some(transitions), MAX_SIZE));
        }
        let too_large = |what| move |total| self.too_large(model, what, Some(total), MAX_SIZE);
        let row_groups = offsets(n, |x| {
            let s = self.origin[x];
            if model.is_goal(s) { 0 } else { model_groups[s.as_usize() + 1] - model_groups[s.as_usize()] }
        })
        .map_err(too_large("reachable product's choices"))?;
        let num_choices = row_groups[n] as usize;
        let state_bounds: Vec<usize> = (0..n.div_ceil(CHUNK)).map(|ci| ci * CHUNK).chain([n]).collect();
        let choice_bounds: Vec<usize> = state_bounds.iter().map(|&x| row_groups[x] as usize).collect();
        let mut model_choice = vec![0u32; num_choices];
        split_at_offsets(&mut model_choice, &choice_bounds).into_par_iter().enumerate().for_each(|(ci, out)| {
            let mut i = 0;
            for x in state_bounds[ci]..state_bounds[ci + 1] {
                let s = self.origin[x].as_usize();
                let len = (row_groups[x + 1] - row_groups[x]) as usize;
                for (o, slot) in out[i..i + len].iter_mut().enumerate() {
                    *slot = model_groups[s] + o as u32;
                }
                i += len;
            }
        });
        let row_ptr = offsets(num_choices, |c| {
            let mc = model_choice[c] as usize;
            model_ptr[mc + 1] - model_ptr[mc]
        })
        .map_err(too_large("reachable product's transitions"))?;
        let nnz = row_ptr[num_choices] as usize;
        let nnz_bounds: Vec<usize> = choice_bounds.iter().map(|&c| row_ptr[c] as usize).collect();
        let mut col_idx = vec![0u32; nnz];
        let mut values = vec![0.0f64; nnz];
        let symbols = model.labels().state_symbols();
        split_at_offsets(&mut col_idx, &nnz_bounds)
            .into_par_iter()
            .zip(split_at_offsets(&mut values, &nnz_bounds))
            .enumerate()
            .for_each(|(ci, (cols, vals))| {
                let mut row: Vec<(u32, f64)> = Vec::new();
                let mut i = 0;
                for x in state_bounds[ci]..state_bounds[ci + 1] {
                    let qs = &self.dfa_states[x * k..(x + 1) * k];
                    for c in row_groups[x]..row_groups[x + 1] {
                        let mc = model_choice[c as usize];
                        let (ts, ps) = model.successors(ChoiceId::from_u32(mc));
                        row.clear();
                        row.extend(ts.iter().zip(ps).map(|(&t, &p)| {
                            let code = self.successor_code(qs, mc, t, symbols[t as usize].as_usize());
                            (self.id_of_code(code).expect("successor of an explored state"), p)
                        }));
                        row.sort_unstable_by_key(|&(t, _)| t);
                        for (j, &(t, p)) in row.iter().enumerate() {
                            cols[i + j] = t;
                            vals[i + j] = p;
                        }
                        i += row.len();
                    }
                }
            });
        let mut costs = vec![0.0f64; num_choices * num_costs];
        let mc = model.costs();
        if num_choices > 0 {
            for (kk, column) in costs.chunks_mut(num_choices).enumerate() {
                column.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, out)| {
                    for (o, &c) in out.iter_mut().zip(&model_choice[ci * CHUNK..]) {
                        *o = mc[(c as usize, kk)];
                    }
                });
            }
        }
        let choice_action = model_choice.par_iter().map(|&c| model.action(ChoiceId::from_u32(c))).collect();
        let state_symbol: Vec<SymbolId> = self.origin.par_iter().map(|&s| model.labels().symbol(s)).collect();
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
                self.start_tuple(s.as_u32(), model.labels().symbol(s), &mut tuple);
                (StateId::from_u32(self.id_of_code(self.code(s.as_u32(), &tuple)).expect("initial state explored")), p)
            })
            .collect();
        let goal = self.origin.par_iter().map(|&s| model.is_goal(s)).collect();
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
        self.k
    }

    /// Number of budget counters in the product.
    pub fn num_counters(&self) -> usize {
        self.counters.len()
    }

    /// Entries of a product state's memory: its DFA states, then its counters' values.
    pub fn memory_width(&self) -> usize {
        self.radix.len()
    }

    /// The value of counter `i` in product state `x`: units spent, `0..=budget`, or `budget + 1` (*over*).
    #[inline]
    pub fn counter_value(&self, x: StateId, i: usize) -> u32 {
        self.dfa_states[x.as_usize() * self.radix.len() + self.k + i]
    }

    /// Counter `i`'s budget in units (its *over* value is one more).
    pub fn counter_budget(&self, i: usize) -> u32 {
        self.counters[i].budget
    }

    /// Counter `i`'s units per model choice.
    pub fn counter_units(&self, i: usize) -> &[u32] {
        &self.counters[i].units
    }

    /// For counter `i`, which product states are absorbing and within its budget.
    pub fn within(&self, i: usize) -> &[bool] {
        &self.within[i]
    }

    /// The absorbing states each reach probability of an evaluation counts: every spec's accepting states, then
    /// every counter's states within its budget.
    pub fn targets(&self) -> Vec<&[bool]> {
        self.accepting.iter().chain(&self.within).map(Vec::as_slice).collect()
    }

    /// The memory of product state `x`: its DFA states, then its counters' values.
    pub fn memory(&self, x: StateId) -> &[u32] {
        let w = self.radix.len();
        &self.dfa_states[x.as_usize() * w..(x.as_usize() + 1) * w]
    }

    /// Sets `mem` ([`Product::memory_width`] entries) to the memory in initial model state `s`: the DFA states
    /// after reading its label, the counters at 0 (or over, when `s` cannot reach a goal within the budget).
    #[inline]
    pub fn start_memory(&self, s: StateId, mem: &mut [u32]) {
        self.start_tuple(s.as_u32(), self.model_row_symbol(s), mem)
    }

    /// Advances `mem` ([`Product::memory_width`] entries) by model choice `mc` into model state `t`: the DFAs
    /// read `t`'s label, the counters add `mc`'s units.
    #[inline]
    pub fn step_memory(&self, mem: &mut [u32], mc: ChoiceId, t: StateId) {
        let y = self.state_symbols[t.as_usize()];
        for (i, c) in self.counters.iter().enumerate() {
            mem[self.k + i] = c.step(mem[self.k + i], mc.as_u32(), t.as_u32());
        }
        for (j, q) in mem.iter_mut().enumerate().take(self.k) {
            *q = self.next[j][*q as usize * self.num_symbols + y.as_usize()];
        }
    }

    #[inline]
    fn model_row_symbol(&self, s: StateId) -> SymbolId {
        self.state_symbols[s.as_usize()]
    }

    /// The model state of product state `x`.
    #[inline]
    pub fn origin(&self, x: StateId) -> StateId {
        self.origin[x.as_usize()]
    }

    /// The state of DFA `j` in product state `x`.
    #[inline]
    pub fn dfa_state(&self, x: StateId, j: usize) -> DfaState {
        DfaState::from_u32(self.dfa_states[x.as_usize() * self.radix.len() + j])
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
        let tuple: Vec<u32> = qs.iter().map(|q| q.as_u32()).collect();
        self.id_of_code(self.code(s.as_u32(), &tuple)).map(StateId::from_u32)
    }

    /// The product state for model state `s` and the DFA states in `qs` (raw `u32`s, one per spec): the
    /// allocation-free form of [`Product::lookup`] for simulation loops.
    #[inline]
    pub fn lookup_raw(&self, s: StateId, qs: &[u32]) -> Option<StateId> {
        self.id_of_code(self.code(s.as_u32(), qs)).map(StateId::from_u32)
    }

    /// Sets `qs` to the DFA states after reading the first symbol `y` (the label of the initial state).
    #[inline]
    pub fn start_dfa_states(&self, y: SymbolId, qs: &mut [u32]) {
        for (j, o) in qs.iter_mut().enumerate().take(self.k) {
            *o = self.next[j][self.dfa_initial[j] as usize * self.num_symbols + y.as_usize()];
        }
    }

    /// Advances the DFA states `qs` (the first [`Product::num_specs`] entries) by reading model symbol `y`;
    /// with budget counters use [`Product::step_memory`].
    #[inline]
    pub fn advance(&self, qs: &mut [u32], y: SymbolId) {
        for (j, q) in qs.iter_mut().enumerate().take(self.k) {
            *q = self.next[j][*q as usize * self.num_symbols + y.as_usize()];
        }
    }

    /// The model choice that product choice `c` of product state `x` copies (same action, same
    /// probabilities over model states, same costs).
    #[inline]
    pub fn model_choice(&self, x: StateId, c: ChoiceId) -> ChoiceId {
        let s = self.origin(x).as_usize();
        let offset = c.as_usize() - self.model.row_groups()[x.as_usize()] as usize;
        ChoiceId::from_u32(self.model_row_groups[s] + offset as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lcmdp::LcmdpBuilder;

    /// A 2x2 "grid": 0 -> {1, 2} -> 3 (goal). Labels A, D, C, D.
    fn diamond() -> Lcmdp {
        let mut b = LcmdpBuilder::new(4, &["risk"]);
        b.add_choice(StateId::new(0), "split", &[(StateId::new(1), 0.5), (StateId::new(2), 0.5)], &[1.0]);
        b.add_choice(StateId::new(1), "go", &[(StateId::new(3), 1.0)], &[2.0]);
        b.add_choice(StateId::new(2), "go", &[(StateId::new(3), 1.0)], &[3.0]);
        b.set_goal(StateId::new(3)).set_initial(&[(StateId::new(0), 1.0)]);
        for (s, l) in [(0, "A"), (1, "D"), (2, "B"), (3, "D")] {
            b.add_label(StateId::from_u32(s), l);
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
                assert_eq!(p.model().cost(ChoiceId::new(c), lcmdp::CostId::new(0)), m.cost(mc, lcmdp::CostId::new(0)));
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

    /// 63 two-state DFAs: the full product's size (4 x 2^63 states) does not fit 64 bits. Both constructions
    /// refuse it before allocating, naming the specs and the sizes (they overflowed and panicked before).
    #[test]
    fn a_product_beyond_64_bits_is_refused() {
        let m = diamond();
        let letters = m.labels().region_letters().unwrap();
        let d = Dfa::from_regex(".*B.*", &letters).unwrap();
        assert_eq!(d.num_states(), 2);
        let specs: Vec<SpecAutomaton> = (0..63).map(|_| SpecAutomaton::new(&d, &m).unwrap()).collect();
        for mode in [ProductMode::Full, ProductMode::Reachable] {
            let err = Product::build(&m, &specs, mode).unwrap_err();
            assert!(matches!(err, Error::TooLarge { size: None, .. }), "{err:?}");
            assert_eq!(
                err.to_string(),
                "the full product's states would be more than 2^64, too many for the 64-bit codes of its states \
                 (4 model states x the DFA states of specs 0 to 62 (2 states each))"
            );
        }
        // 61 of them fit 64-bit codes (4 x 2^61 = 2^63 states; 62 make 2^64): the reachable product is tiny (the
        // specs all read the same word), the full one is refused by its limit.
        let specs: Vec<SpecAutomaton> = (0..61).map(|_| SpecAutomaton::new(&d, &m).unwrap()).collect();
        let p = Product::build(&m, &specs, ProductMode::Reachable).unwrap();
        assert_eq!(p.model().num_states(), 5);
        let err = Product::build(&m, &specs, ProductMode::Full).unwrap_err().to_string();
        assert!(
            err.starts_with("the full product's state entries (states x (1 + specs)) would be more than 2^64, more than the limit of 1073741824"),
            "{err}"
        );
        assert!(err.ends_with("(4 model states x the DFA states of specs 0 to 60 (2 states each))"), "{err}");
        // 24 of them: 4 x 2^24 states with 25 entries each.
        let specs: Vec<SpecAutomaton> = (0..24).map(|_| SpecAutomaton::new(&d, &m).unwrap()).collect();
        let err = Product::build(&m, &specs, ProductMode::Full).unwrap_err().to_string();
        assert!(
            err.starts_with("the full product's state entries (states x (1 + specs)) would be 1677721600, "),
            "{err}"
        );
    }

    /// The limit on transitions holds before the rows are allocated.
    #[test]
    fn transitions_beyond_the_limit_are_refused() {
        // State 0 has 100 choices, each to the goals 1 to 10: 100 choices, 1000 transitions, 11 states.
        let mut b = LcmdpBuilder::new(11, &["risk"]);
        let targets: Vec<(StateId, f64)> = (1..11).map(|t| (StateId::new(t), 0.1)).collect();
        for a in 0..100 {
            b.add_choice(StateId::new(0), &format!("a{a}"), &targets, &[1.0]);
        }
        b.set_initial(&[(StateId::new(0), 1.0)]).add_label(StateId::new(0), "A");
        for t in 1..11 {
            b.set_goal(StateId::new(t)).add_label(StateId::new(t), "D");
        }
        let m = b.build().unwrap();
        let letters = m.labels().region_letters().unwrap();
        let d = Dfa::from_regex(".*D", &letters).unwrap();
        assert_eq!(d.num_states(), 2);
        // 2^21 tuples: 11 x 2^21 x 22 = 5.1e8 state entries and 2.1e8 choices are within the limit, 2.1e9
        // transitions are not.
        let specs: Vec<SpecAutomaton> = (0..21).map(|_| SpecAutomaton::new(&d, &m).unwrap()).collect();
        let err = Product::build(&m, &specs, ProductMode::Full).unwrap_err().to_string();
        assert_eq!(
            err,
            "the full product's transitions would be 2097152000, more than the limit of 1073741824 (11 model \
             states x the DFA states of specs 0 to 20 (2 states each))"
        );
        // The reachable product is small: 11 states, 100 choices, 1000 transitions.
        let p = Product::build(&m, &specs, ProductMode::Reachable).unwrap();
        assert_eq!((p.model().num_states(), p.model().num_transitions()), (11, 1000));
    }

    #[test]
    fn specs_are_described_in_runs() {
        assert_eq!(describe_specs(&[3]), "spec 0 (3 states)");
        assert_eq!(describe_specs(&[3, 2, 2, 4]), "spec 0 (3 states), specs 1 to 2 (2 states each), spec 3 (4 states)");
        assert_eq!(describe_specs(&[]), "no spec");
    }

    /// A random model of `n` states over letters A-D from the shared generator: 1-3 choices per transient
    /// state, 1-4 successors each (mostly among the next 40 states, so that breadth-first layers are wide but
    /// overlap), one probability in ten zero, ~4% goals, integer costs 0-6.
    fn random_model(seed: u64, n: usize) -> Lcmdp {
        let options = testkit::ModelOptions {
            states: n..=n,
            goals: testkit::Goals::Random(0.04),
            choices: 1..=3,
            successors: 1..=4,
            weights: 1.0..=5.0,
            zero_probability: 0.1,
            local_window: 40,
            local_share: 0.75,
            goal_share: 0.05..=0.3,
            costs: vec![testkit::CostSpec::new("c", 0.0..=6.0).with_step(1.0)],
            actions: ["n", "e", "s"].map(String::from).to_vec(),
            initial: testkit::Initial { states: 2..=2, on_goals: false, uniform: false },
            ..testkit::ModelOptions::default()
        };
        testkit::random_model(seed, &options)
    }

    /// Every array of a product, as text (`{:?}` of f64 round-trips, so equal text means equal bits).
    fn dump(p: &Product) -> String {
        let n = p.model().num_states();
        let origin: Vec<StateId> = (0..n).map(|x| p.origin(StateId::new(x))).collect();
        let dfa: Vec<u32> = (0..n)
            .flat_map(|x| (0..p.num_specs()).map(move |j| (x, j)))
            .map(|(x, j)| p.dfa_state(StateId::new(x), j).as_u32())
            .collect();
        let acc: Vec<&[bool]> = (0..p.num_specs()).map(|j| p.accepting(j)).collect();
        format!("{:?}\n{origin:?}\n{dfa:?}\n{acc:?}\n{:?}", p.model().clone().into_parts(), p.full_size())
    }

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
    }

    /// The parallel exploration numbers states exactly like the sequential reference (the original
    /// single-queue breadth-first numbering), with one or two specs, on one or two threads.
    #[test]
    fn parallel_exploration_matches_the_sequential_reference() {
        for seed in 1..=6 {
            let m = random_model(seed, 1500);
            let letters = m.labels().region_letters().unwrap();
            let d1 = Dfa::from_language("(A+B)*C(C+D)*", &letters).unwrap();
            let d2 = Dfa::from_regex(".*B.*", &letters).unwrap();
            let one = [SpecAutomaton::new(&d1, &m).unwrap()];
            let two = [SpecAutomaton::new(&d1, &m).unwrap(), SpecAutomaton::new(&d2, &m).unwrap()];
            for specs in [&one[..], &two[..]] {
                let reference = dump(&Product::build_with(&m, specs, &[], ProductMode::Reachable, true).unwrap());
                for threads in [1, 2, 3] {
                    let p = pool(threads).install(|| Product::build(&m, specs, ProductMode::Reachable).unwrap());
                    assert!(p.model().num_states() > 1000, "seed {seed}: a product worth splitting");
                    assert_eq!(dump(&p), reference, "seed {seed}, {} specs, {threads} threads", specs.len());
                    // The rows are a valid CSR over the explored states, and each copies its model choice.
                    for x in 0..p.model().num_states() {
                        let x = StateId::new(x);
                        for c in p.model().choice_range(x) {
                            let (ts, ps) = p.model().successors(ChoiceId::new(c));
                            let (mts, mps) = m.successors(p.model_choice(x, ChoiceId::new(c)));
                            let mut pairs: Vec<(u32, f64)> = ts
                                .iter()
                                .zip(ps)
                                .map(|(&t, &q)| (p.origin(StateId::from_u32(t)).as_u32(), q))
                                .collect();
                            pairs.sort_by_key(|&(t, _)| t);
                            let model_pairs: Vec<(u32, f64)> = mts.iter().copied().zip(mps.iter().copied()).collect();
                            assert_eq!(pairs, model_pairs);
                        }
                    }
                }
                let full =
                    [1, 2].map(|t| pool(t).install(|| dump(&Product::build(&m, specs, ProductMode::Full).unwrap())));
                assert_eq!(full[0], full[1]);
            }
        }
    }

    /// Product construction followed by pruning (every mode) gives identical results on 1 and 2 threads.
    #[test]
    fn product_and_pruning_do_not_depend_on_the_thread_count() {
        for seed in 10..14 {
            let m = random_model(seed, 4000);
            let letters = m.labels().region_letters().unwrap();
            let dfa = Dfa::from_language("(A+B+C)*D(D+C)*", &letters).unwrap();
            let specs = [SpecAutomaton::new(&dfa, &m).unwrap()];
            let run = |threads: usize| {
                pool(threads).install(|| {
                    let p = Product::build(&m, &specs, ProductMode::Reachable).unwrap();
                    let acc = p.accepting(0);
                    let pruned = [prune::PruneMode::Exact, prune::PruneMode::Paper, prune::PruneMode::None]
                        .map(|mode| prune::prune(p.model(), Some(&[acc]), mode));
                    (dump(&p), pruned)
                })
            };
            let (one, two) = (run(1), run(2));
            assert_eq!(one.0, two.0, "seed {seed}: product");
            assert_eq!(one.1, two.1, "seed {seed}: pruning");
        }
    }
}
