//! The problem's MDP as a stochastic shortest-path (SSP) problem: a compact copy of the kept choices in sweep
//! order, and the kernels the decomposition runs on it (Gauss-Seidel value iteration, proper greedy policies,
//! occupation measures of deterministic policies, the certified Lagrangian value).
//!
//! This module holds the SSP itself ([`Ssp::new`], the Bellman terms, the maps between local and model
//! choices); each kernel is one submodule, an `impl Ssp` block of its own:
//! - `value_iteration`: Gauss-Seidel value iteration (the two-halves parallel sweep, the policy sweeps of
//!   modified policy iteration, the end components collapsed), with its one stopping rule;
//! - `end_components`: the zero-cost end components ([`Mecs`]), from prune's strongly connected components;
//! - `policy`: greedy proper policies and which slots a policy makes proper;
//! - `occupation`: occupation measures of deterministic policies and the plans' values from them;
//! - `dual`: the dual violation of a value vector and the certified (dual-feasible) value;
//! - `order`: the slot orders (the Dijkstra-like estimate, the value order) and renumbering;
//! - `exact`: policy iteration and occupation measures by sparse LU, for small SSPs with long horizons.
//!
//! # Blocks
//! When at least half of the transient slots lie on no cycle (their strongly connected component is the slot
//! alone: a model with much transient structure, such as a product with a budget counter, whose every step
//! lowers the counter, acyclic but for its "over" copy), the SSP is in *block mode*: its slots are kept sorted by component, successors
//! first (a reverse topological order), and value iteration solves one component after the other, each from
//! its successors' final values (topological value iteration). A component of one slot is then solved
//! exactly in one update; a cyclic one iterates on its own. Renumberings keep the components contiguous and
//! in that order. Otherwise (a grid, where a few components hold almost everything) the whole SSP is swept at
//! once, with the policy sweeps and the two halves in parallel that block mode does not have. The choice
//! depends on the graph alone.
//!
//! # Slots
//! Values live in one array of `n + goals + 1` slots: the `n` transient states of the solve (numbered in
//! breadth-first order of their hop distance to a terminal, closest first), one slot per goal state of the
//! model, and one *sink* slot for the mass that a kept choice sends to a transient state outside the LP (the
//! LP ignores that mass: it leaves without cost and without reaching a target, see [`crate::LpProblem`]).
// Slot-indexed loops over several parallel arrays read better with the index.
#![allow(clippy::needless_range_loop)]

mod dual;
mod end_components;
mod exact;
mod occupation;
mod order;
mod policy;
mod value_iteration;

use lcmdp::{ChoiceId, CostId, Lcmdp, StateId};
use prune::{Csr, Reverse};

use crate::index::{LpIndex, NONE};

pub(crate) use end_components::Mecs;

/// Pricing costs at most this fraction of the largest are zero for the choice of method (a master price of
/// 1e-16 would otherwise pass for a cost and wreck the certificate's `kappa`).
pub(crate) const ZERO_COST: f64 = 1e-12;

/// From this many transient slots on, value iteration sweeps the two halves of the slots on two threads at
/// once (rayon), each half reading the other's values from the start of the sweep (Gauss-Seidel within a half,
/// Jacobi between them). The split depends only on the size, so the results do not depend on the number of
/// threads.
pub(crate) const PARALLEL_SLOTS: usize = 100_000;

/// Unknown `t` during a pass over one block of unknowns: from `own` (the block's values, the first of them
/// unknown `offset`) if `t` is in the block, else from `prev` (the values at the start of the sweep).
#[inline]
fn block_read(own: &[f64], offset: usize, prev: &[f64], t: usize) -> f64 {
    if t.wrapping_sub(offset) < own.len() { own[t - offset] } else { prev[t] }
}

/// Self-loop probabilities at least this close to 1 make a choice a pure self-loop (never proper).
const PURE_LOOP: f64 = 1.0 - 1e-12;

/// The kept part of the model, restricted to the states from which a terminal slot can be reached.
///
/// # Invariants
/// - every choice's transitions lead to transient slots (`< n`), goal slots or the sink; self-loops are not in
///   the lists but in `self_p`;
/// - from every transient state some choice sequence reaches a terminal slot with positive probability;
/// - state `i`'s choices have at least one successor slot `< i` or terminal (the breadth-first numbering).
pub(crate) struct Ssp {
    /// Transient states of the solve.
    pub(crate) n: usize,
    /// Model state of each transient slot.
    pub(crate) state: Vec<u32>,
    /// Slot of each model state (transient slots only; others `NONE`).
    slot_of_state: Vec<u32>,

    /// Choice range of each transient slot: `ch_ptr[i]..ch_ptr[i + 1]`.
    pub(crate) ch_ptr: Vec<u32>,
    /// Model choice of each local choice.
    pub(crate) ch_model: Vec<u32>,
    /// Transition range of each local choice.
    tr_ptr: Vec<u32>,
    /// Successor slot of each transition.
    tr_to: Vec<u32>,
    /// Probability of each transition.
    tr_p: Vec<f64>,
    /// Self-loop probability of each local choice.
    self_p: Vec<f64>,
    /// The transposed graph of the transient slots: the local choices with a transition into each, and the
    /// slot of every local choice.
    rev: Reverse,
    /// Model state of each goal slot.
    pub(crate) goals: Vec<u32>,
    /// Number of costs, and the costs of each local choice (`nk` per choice).
    pub(crate) nk: usize,
    costs: Vec<f64>,
    /// Initial mass per transient slot and per goal slot.
    beta: Vec<f64>,
    beta_goal: Vec<f64>,
    /// Initial mass on transient states in the LP from which no terminal can be reached (the LP is then
    /// infeasible).
    pub(crate) stuck_initial: f64,
    /// Block mode (see the module doc): the topological rank of each transient slot's strongly connected
    /// component (successors first), and the `blocks + 1` slot offsets of the components, whose slots are
    /// contiguous and in rank order. Empty when the SSP is not in block mode.
    block: Vec<u32>,
    blocks: Vec<u32>,
}

impl Ssp {
    /// The SSP of the LP's kept choices (`index`).
    pub(crate) fn new(model: &Lcmdp, index: &LpIndex) -> Ssp {
        let ns = model.num_states();
        let in_lp = |s: usize| index.state_row[s] != NONE;
        let mut allowed: Vec<bool> = (0..model.num_choices()).map(|c| index.choice_var[c] != NONE).collect();
        // Fixpoint: `alive` = in-LP states that can reach a terminal (goal, or a state outside the LP) through
        // allowed choices; choices that risk a non-alive in-LP state are disallowed.
        let reverse = Reverse::new(Csr::of(model));
        let (order, alive) = loop {
            let (order, reached) = prune::backward_order(&reverse, |s| !in_lp(s), |c| allowed[c]);
            let alive: Vec<bool> = (0..ns).map(|s| in_lp(s) && reached[s]).collect();
            let mut changed = false;
            for s in (0..ns).filter(|&s| in_lp(s)) {
                for c in model.choice_range(StateId::new(s)) {
                    if !allowed[c] {
                        continue;
                    }
                    let (ts, ps) = model.successors(ChoiceId::new(c));
                    let bad = !alive[s]
                        || ts.iter().zip(ps).any(|(&t, &p)| p > 0.0 && in_lp(t as usize) && !alive[t as usize]);
                    if bad {
                        allowed[c] = false;
                        changed = true;
                    }
                }
            }
            if !changed {
                break (order, alive);
            }
        };
        let n = order.len();
        let goals: Vec<u32> = (0..ns as u32).filter(|&s| model.is_goal(StateId::new(s as usize))).collect();
        let sink = (n + goals.len()) as u32;
        let mut slot = vec![sink; ns];
        for (i, &s) in order.iter().enumerate() {
            slot[s as usize] = i as u32;
        }
        for (g, &s) in goals.iter().enumerate() {
            slot[s as usize] = (n + g) as u32;
        }
        let nk = model.cost_names().len();
        let mut slot_of_state = vec![NONE; ns];
        for (i, &st) in order.iter().enumerate() {
            slot_of_state[st as usize] = i as u32;
        }
        let mut ssp = Ssp {
            n,
            state: order,
            slot_of_state,

            ch_ptr: Vec::with_capacity(n + 1),
            ch_model: Vec::new(),
            tr_ptr: vec![0],
            tr_to: Vec::new(),
            tr_p: Vec::new(),
            self_p: Vec::new(),
            rev: Reverse::default(),
            goals,
            nk,
            costs: Vec::new(),
            beta: vec![0.0; n],
            beta_goal: Vec::new(),
            stuck_initial: 0.0,
            block: Vec::new(),
            blocks: Vec::new(),
        };
        ssp.ch_ptr.push(0);
        for i in 0..n {
            let s = ssp.state[i] as usize;
            for c in model.choice_range(StateId::new(s)).filter(|&c| allowed[c]) {
                let (ts, ps) = model.successors(ChoiceId::new(c));
                let mut self_p = 0.0;
                for (&t, &p) in ts.iter().zip(ps) {
                    if p == 0.0 {
                        continue;
                    }
                    if t as usize == s {
                        self_p += p;
                    } else {
                        ssp.tr_to.push(slot[t as usize]);
                        ssp.tr_p.push(p);
                    }
                }
                ssp.tr_ptr.push(ssp.tr_to.len() as u32);
                ssp.self_p.push(self_p);
                ssp.ch_model.push(c as u32);
                ssp.costs.extend((0..nk).map(|k| model.cost(ChoiceId::new(c), CostId::new(k))));
            }
            ssp.ch_ptr.push(ssp.ch_model.len() as u32);
        }
        ssp.beta_goal = vec![0.0; ssp.goals.len()];
        for &(s, p) in model.initial() {
            let s = s.as_usize();
            let k = slot[s] as usize;
            if model.is_goal(StateId::new(s)) {
                ssp.beta_goal[k - n] += p;
            } else if k < n {
                ssp.beta[k] += p;
            } else if in_lp(s) && !alive[s] {
                ssp.stuck_initial += p;
            }
        }
        ssp.rev = Reverse::new(ssp.graph());
        // Block mode when at least half of the slots lie on no cycle (components of one slot): sort the slots
        // by component.
        let comp = prune::scc(ssp.graph(), |_| true);
        let mut size = vec![0u32; n];
        comp.iter().for_each(|&k| size[k as usize] += 1);
        let acyclic = comp.iter().filter(|&&k| size[k as usize] == 1).count();
        if n >= 2 && 2 * acyclic >= n {
            // `prune::scc` numbers the components in the order they complete: a component's successors first.
            ssp.block = comp;
            let order = ssp.block_sorted(&(0..n as u32).collect::<Vec<_>>());
            ssp = ssp.permuted(&order).0;
        }
        ssp
    }

    /// Whether the SSP is in block mode (see the module doc).
    pub(crate) fn block_mode(&self) -> bool {
        !self.blocks.is_empty()
    }

    /// `order` (a renumbering of the transient slots, see [`Ssp::permuted`]) stably sorted by component in
    /// block mode, so that the components stay contiguous and in their order; `order` itself otherwise.
    pub(crate) fn block_sorted(&self, order: &[u32]) -> Vec<u32> {
        let mut out = order.to_vec();
        if !self.block.is_empty() {
            out.sort_by_key(|&i| self.block[i as usize]);
        }
        out
    }

    /// Number of value slots (`n + goals + 1`).
    pub(crate) fn slots(&self) -> usize {
        self.n + self.goals.len() + 1
    }

    /// Number of local choices.
    pub(crate) fn num_choices(&self) -> usize {
        self.ch_model.len()
    }

    /// `sum_k weights[k] * C_k` for every local choice (the pricing cost).
    pub(crate) fn combined_cost(&self, weights: &[f64]) -> Vec<f64> {
        self.costs.chunks_exact(self.nk.max(1)).map(|c| c.iter().zip(weights).map(|(a, w)| a * w).sum()).collect()
    }

    /// Cost `k` of local choice `c`.
    pub(crate) fn cost(&self, c: usize, k: usize) -> f64 {
        self.costs[c * self.nk + k]
    }

    /// `Q(c) = cc[c] + sum P v`, self-loop included (the plain Bellman term).
    #[inline]
    fn q_plain(&self, cc: &[f64], v: &[f64], c: usize, vi: f64) -> f64 {
        let mut q = cc[c] + self.self_p[c] * vi;
        for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
            q += self.tr_p[e] * v[self.tr_to[e] as usize];
        }
        q
    }

    /// `Q(c)` with the self-loop solved out: `(cc[c] + sum_{t != s} P v(t)) / (1 - P(s|c))`; infinite for a pure
    /// self-loop.
    #[inline]
    fn q_solved(&self, cc: &[f64], v: &[f64], c: usize) -> f64 {
        let sp = self.self_p[c];
        if sp >= PURE_LOOP {
            return f64::INFINITY;
        }
        let mut q = cc[c];
        for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
            q += self.tr_p[e] * v[self.tr_to[e] as usize];
        }
        q / (1.0 - sp)
    }

    /// A policy in local choices (one per slot) as model choices per model state (`u32::MAX` elsewhere).
    pub(crate) fn to_model(&self, pick: &[u32]) -> Vec<u32> {
        let mut out = vec![u32::MAX; self.slot_of_state.len()];
        for (i, &c) in pick.iter().enumerate() {
            out[self.state[i] as usize] = self.ch_model[c as usize];
        }
        out
    }

    /// The inverse of [`Ssp::to_model`].
    pub(crate) fn to_local(&self, pick: &[u32]) -> Vec<u32> {
        (0..self.n)
            .map(|i| {
                let mc = pick[self.state[i] as usize];
                let range = self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize;
                range.clone().find(|&c| self.ch_model[c] == mc).unwrap_or(range.start) as u32
            })
            .collect()
    }

    /// The graph of the transient slots: their local choices and the transitions among them (transitions into
    /// terminal slots are not edges).
    fn graph(&self) -> Csr<'_> {
        Csr::new(&self.ch_ptr, &self.tr_ptr, &self.tr_to, None)
    }

    /// The smallest pricing cost of any choice (`kappa` of the certificate).
    pub(crate) fn min_cost(cc: &[f64]) -> f64 {
        cc.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Pricing costs at or below this are treated as zero (a relative [`ZERO_COST`] of the largest one).
    pub(crate) fn zero_threshold(cc: &[f64]) -> f64 {
        ZERO_COST * cc.iter().copied().fold(0.0f64, f64::max)
    }

    /// Whether every choice costs something (more than [`Ssp::zero_threshold`]).
    pub(crate) fn positive_costs(cc: &[f64]) -> bool {
        Self::min_cost(cc) > Self::zero_threshold(cc)
    }
}
