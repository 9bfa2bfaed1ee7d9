//! Pruning of a (product) model before the occupation-measure LP (DESIGN.md section 4).
//!
//! Pruning returns *masks* over the model's states and choices rather than a copied model: the LP is
//! assembled straight from the original CSR arrays and the masks. Three modes ([`PruneMode`]):
//!
//! - [`PruneMode::Exact`] keeps exactly what a feasible occupation measure can use, so the LP's optimum and
//!   feasibility are unchanged. Repeated to a fixpoint: (1) drop states not reachable from the support of the
//!   initial distribution through kept choices; (2) drop transient states from which no goal state is
//!   reachable through kept choices, and every choice that reaches a dropped state with positive probability.
//!   A feasible occupation measure puts zero mass on such choices (the LP's variables are finite, so all mass
//!   must be absorbed), hence nothing it uses is removed.
//! - [`PruneMode::Paper`] is the rule as the paper states it: a state is kept iff it is reachable from an
//!   initial state, can reach a goal state, and can reach or be reached from an accepting state; every choice
//!   of a kept state is kept. Transitions into dropped states are then ignored by the LP (mass sent there is
//!   lost), so this rule can change the optimum; [`PruneStats`] reports both sizes so the difference is
//!   measurable.
//! - [`PruneMode::None`] keeps everything.
//!
//! The searches run in parallel with rayon on the model's own CSR arrays and one transposed copy of its
//! transition graph (built once per call, in parallel): forward and backward reachability by rounds of
//! budgeted breadth-first tasks over a shared atomic visited set, and the choice-mask updates as a parallel
//! sweep over choices. Only reachable *sets* are computed, so the masks and stats are identical whatever the
//! number of threads (run inside a `rayon::ThreadPool::install` to choose it). [`ForwardView`] and
//! [`ReverseView`] expose the same graphs to petgraph's visitor traits (e.g. [`petgraph::visit::Bfs`]).
//!
//! # Example
//! ```
//! use lcmdp::{LcmdpBuilder, StateId};
//! use prune::{prune, PruneMode};
//!
//! // 0 -> goal 1 via `go`; 0 -> 2 via `trap`, and 2 can only loop: choice `trap` and state 2 are pruned;
//! // state 3 is unreachable.
//! let mut b = LcmdpBuilder::new(4, &["risk"]);
//! b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
//! b.add_choice(StateId::new(0), "trap", &[(StateId::new(2), 1.0)], &[0.0]);
//! b.add_choice(StateId::new(2), "loop", &[(StateId::new(2), 1.0)], &[0.0]);
//! b.add_choice(StateId::new(3), "go", &[(StateId::new(1), 1.0)], &[0.0]);
//! b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
//! let model = b.build()?;
//! let p = prune(&model, None, PruneMode::Exact);
//! assert_eq!(p.keep_state, vec![true, true, false, false]);
//! assert_eq!(p.keep_choice, vec![true, false, false, false]);
//! assert_eq!((p.stats.variables_before, p.stats.variables_after), (4, 1));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

use lcmdp::{ChoiceId, Lcmdp, StateId};
use std::collections::VecDeque;
use std::ops::Range;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::atomic::{AtomicBool, AtomicU32};

use petgraph::visit::{GraphBase, IntoNeighbors, VisitMap, Visitable};
use rayon::prelude::*;

/// Which pruning rule to apply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PruneMode {
    /// The exact rule: the LP optimum is unchanged.
    Exact,
    /// The paper's stated rule (may change the optimum; see the crate docs).
    Paper,
    /// No pruning.
    None,
}

/// Sizes before and after pruning.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct PruneStats {
    /// States of the model handed in.
    pub states_before: usize,
    /// LP variables before pruning: choices of transient states.
    pub variables_before: usize,
    /// Kept states (transient and absorbing).
    pub states_after: usize,
    /// Kept transient states (flow rows of the LP).
    pub transient_after: usize,
    /// LP variables after pruning: kept choices.
    pub variables_after: usize,
    /// Fixpoint rounds of the exact rule (0 for the other modes).
    pub rounds: usize,
}

/// The result of pruning: what to keep, and how much that is.
#[derive(Clone, Debug, PartialEq)]
pub struct Pruned {
    /// Whether each state is kept.
    pub keep_state: Vec<bool>,
    /// Whether each choice is kept (an LP variable).
    pub keep_choice: Vec<bool>,
    /// Sizes before and after.
    pub stats: PruneStats,
}

/// A visit map over `u32` node ids backed by a `Vec<bool>` (petgraph's default needs `fixedbitset`).
#[derive(Clone, Debug)]
pub struct Marks(pub Vec<bool>);

impl VisitMap<u32> for Marks {
    fn visit(&mut self, a: u32) -> bool {
        !std::mem::replace(&mut self.0[a as usize], true)
    }
    fn is_visited(&self, a: &u32) -> bool {
        self.0[*a as usize]
    }
    fn unvisit(&mut self, a: u32) -> bool {
        std::mem::replace(&mut self.0[a as usize], false)
    }
}

/// The state graph of a model restricted to kept choices, as a petgraph view of the model's CSR arrays:
/// `s -> t` iff some kept choice of `s` moves to `t` with positive probability.
#[derive(Clone, Copy, Debug)]
pub struct ForwardView<'a> {
    model: &'a Lcmdp,
    keep_choice: &'a [bool],
}

impl<'a> ForwardView<'a> {
    /// A view of `model` through the choice mask `keep_choice`.
    pub fn new(model: &'a Lcmdp, keep_choice: &'a [bool]) -> Self {
        ForwardView { model, keep_choice }
    }
}

impl GraphBase for ForwardView<'_> {
    type NodeId = u32;
    type EdgeId = (u32, u32);
}

impl<'a> IntoNeighbors for &ForwardView<'a> {
    type Neighbors = Box<dyn Iterator<Item = u32> + 'a>;
    fn neighbors(self, s: u32) -> Self::Neighbors {
        let model = self.model;
        let keep = self.keep_choice;
        Box::new(model.choice_range(StateId::from_u32(s)).filter(move |&c| keep[c]).flat_map(move |c| {
            let (ts, ps) = model.successors(ChoiceId::new(c));
            ts.iter().zip(ps).filter(|&(_, &p)| p > 0.0).map(|(&t, _)| t)
        }))
    }
}

impl Visitable for ForwardView<'_> {
    type Map = Marks;
    fn visit_map(&self) -> Marks {
        Marks(vec![false; self.model.num_states()])
    }
    fn reset_map(&self, map: &mut Marks) {
        map.0.clear();
        map.0.resize(self.model.num_states(), false);
    }
}

/// A reversed state graph in CSR form (`ptr`, `src`): the neighbours of `t` are its predecessors.
#[derive(Clone, Debug)]
pub struct ReverseView {
    ptr: Vec<u32>,
    src: Vec<u32>,
}

impl ReverseView {
    /// The predecessor graph of `model` through the choice mask: `t`'s neighbours are the states with a kept
    /// choice that moves to `t` with positive probability, in increasing order (one entry per such
    /// transition). O(states + transitions), built in parallel; the result does not depend on the number of
    /// threads.
    pub fn new(model: &Lcmdp, keep_choice: &[bool]) -> Self {
        let (ptr, src) = transpose(model, |c| keep_choice[c], |s, _| s);
        ReverseView { ptr, src: src.into_par_iter().map(AtomicU32::into_inner).collect() }
    }
}

impl GraphBase for ReverseView {
    type NodeId = u32;
    type EdgeId = (u32, u32);
}

impl<'a> IntoNeighbors for &'a ReverseView {
    type Neighbors = std::iter::Copied<std::slice::Iter<'a, u32>>;
    fn neighbors(self, t: u32) -> Self::Neighbors {
        self.src[self.ptr[t as usize] as usize..self.ptr[t as usize + 1] as usize].iter().copied()
    }
}

impl Visitable for ReverseView {
    type Map = Marks;
    fn visit_map(&self) -> Marks {
        Marks(vec![false; self.ptr.len() - 1])
    }
    fn reset_map(&self, map: &mut Marks) {
        map.0.clear();
        map.0.resize(self.ptr.len() - 1, false);
    }
}

/// The transposed transition graph of `model`: for every state `t`, one entry `entry(s, c)` per transition of
/// a choice `c` of state `s` with `keep(c)` that moves to `t` with positive probability, ordered by `c`.
/// Returns the `n + 1` offsets and the entries.
///
/// The states are cut into one block per thread; each block counts its transitions per target in a private
/// histogram, the histograms are turned into per-block write offsets (block order within each target), and
/// each block writes its entries at its own offsets. The entries of a target thus appear in choice order
/// whatever the number of threads. The entries are atomics only so that blocks can write disjoint, interleaved
/// positions in safe code (relaxed stores and loads are plain moves).
fn transpose(
    model: &Lcmdp,
    keep: impl Fn(usize) -> bool + Sync,
    entry: impl Fn(u32, u32) -> u32 + Sync,
) -> (Vec<u32>, Vec<AtomicU32>) {
    let n = model.num_states();
    let blocks = rayon::current_num_threads().clamp(1, n.max(1));
    let block = n.div_ceil(blocks).max(1);
    // Per block, per target: the number of entries, later the block's next write position.
    let mut cursor: Vec<Vec<u32>> = (0..blocks)
        .into_par_iter()
        .map(|b| {
            let mut count = vec![0u32; n];
            for_each_edge(model, b * block..((b + 1) * block).min(n), &keep, |_, _, t| count[t as usize] += 1);
            count
        })
        .collect();
    let mut ptr = vec![0u32; n + 1];
    for t in 0..n {
        ptr[t + 1] = ptr[t] + cursor.iter().map(|c| c[t]).sum::<u32>();
    }
    let mut next = ptr[..n].to_vec();
    for c in &mut cursor {
        c.par_iter_mut().zip(next.par_iter_mut()).for_each(|(c, next)| {
            let count = *c;
            *c = *next;
            *next += count;
        });
    }
    let entries: Vec<AtomicU32> = (0..ptr[n]).into_par_iter().map(|_| AtomicU32::new(0)).collect();
    cursor.par_iter_mut().enumerate().for_each(|(b, cur)| {
        for_each_edge(model, b * block..((b + 1) * block).min(n), &keep, |s, c, t| {
            entries[cur[t as usize] as usize].store(entry(s, c), Relaxed);
            cur[t as usize] += 1;
        })
    });
    (ptr, entries)
}

/// Calls `f(s, c, t)` for every transition `s -c-> t` with positive probability of a state in `states` and a
/// choice with `keep(c)`.
#[inline]
fn for_each_edge(model: &Lcmdp, states: Range<usize>, keep: impl Fn(usize) -> bool, mut f: impl FnMut(u32, u32, u32)) {
    for s in states {
        for c in model.choice_range(StateId::new(s)) {
            if keep(c) {
                let (ts, ps) = model.successors(ChoiceId::new(c));
                for (&t, &p) in ts.iter().zip(ps) {
                    if p > 0.0 {
                        f(s as u32, c as u32, t);
                    }
                }
            }
        }
    }
}

/// A directed graph over `u32` nodes for [`reach`]: calls `f` on every successor of `s`.
trait Successors: Sync {
    fn for_each(&self, s: u32, f: impl FnMut(u32));
}

/// The state graph through kept choices, forwards.
struct Forward<'a> {
    model: &'a Lcmdp,
    keep_choice: &'a [bool],
}

impl Successors for Forward<'_> {
    #[inline]
    fn for_each(&self, s: u32, mut f: impl FnMut(u32)) {
        for c in self.model.choice_range(StateId::from_u32(s)) {
            if self.keep_choice[c] {
                let (ts, ps) = self.model.successors(ChoiceId::new(c));
                for (&t, &p) in ts.iter().zip(ps) {
                    if p > 0.0 {
                        f(t);
                    }
                }
            }
        }
    }
}

/// The state graph through kept choices, backwards: the predecessors of `t` are the states of the kept
/// choices among `t`'s incoming choices (`rev`, from [`transpose`] with `entry = c`).
struct Backward<'a> {
    ptr: &'a [u32],
    rev: &'a [AtomicU32],
    choice_state: &'a [u32],
    keep_choice: &'a [bool],
}

impl Successors for Backward<'_> {
    #[inline]
    fn for_each(&self, t: u32, mut f: impl FnMut(u32)) {
        for e in &self.rev[self.ptr[t as usize] as usize..self.ptr[t as usize + 1] as usize] {
            let c = e.load(Relaxed) as usize;
            if self.keep_choice[c] {
                f(self.choice_state[c]);
            }
        }
    }
}

/// Node expansions of one task of [`reach`] per round (small in tests, to exercise many rounds).
const BUDGET: usize = if cfg!(test) { 8 } else { 1 << 16 };

/// The nodes of `graph` (with `n` nodes) reachable from `starts`, in parallel.
///
/// Rounds of parallel tasks: each task takes a slice of the pending nodes and runs a depth-first search from
/// them, marking nodes with an atomic swap (so each node is expanded once), for at most `BUDGET` expansions;
/// what is left on its stack becomes pending for the next round. The reachable set does not depend on the
/// order of the search, hence not on the number of threads. With one thread this is a plain depth-first
/// search.
fn reach(graph: &impl Successors, n: usize, starts: impl IntoIterator<Item = u32>) -> Vec<bool> {
    let marks: Vec<AtomicBool> = (0..n).into_par_iter().map(|_| AtomicBool::new(false)).collect();
    let mut pending: Vec<u32> = starts.into_iter().filter(|&s| !marks[s as usize].swap(true, Relaxed)).collect();
    let threads = rayon::current_num_threads();
    let budget = if threads == 1 { usize::MAX } else { BUDGET };
    while !pending.is_empty() {
        let piece = pending.len().div_ceil(threads).max(1);
        let rest: Vec<Vec<u32>> = pending
            .par_chunks(piece)
            .map(|part| {
                let mut queue: VecDeque<u32> = part.iter().copied().collect();
                let mut left = budget;
                while left > 0 {
                    let Some(s) = queue.pop_front() else { break };
                    left -= 1;
                    graph.for_each(s, |t| {
                        let m = &marks[t as usize];
                        if !m.load(Relaxed) && !m.swap(true, Relaxed) {
                            queue.push_back(t);
                        }
                    });
                }
                Vec::from(queue)
            })
            .collect();
        pending = rest.concat();
    }
    marks.into_par_iter().map(AtomicBool::into_inner).collect()
}

/// The graphs pruning searches: the model and its transposed transition graph over all positive-probability
/// transitions (built once; a search filters it by the current choice mask).
struct Graphs<'a> {
    model: &'a Lcmdp,
    ptr: Vec<u32>,
    rev: Vec<AtomicU32>,
    choice_state: Vec<u32>,
}

impl<'a> Graphs<'a> {
    fn new(model: &'a Lcmdp) -> Self {
        let (ptr, rev) = transpose(model, |_| true, |_, c| c);
        Graphs { model, ptr, rev, choice_state: choice_states(model) }
    }

    /// States reachable from the initial support through kept choices.
    fn forward(&self, keep_choice: &[bool]) -> Vec<bool> {
        let g = Forward { model: self.model, keep_choice };
        reach(&g, self.model.num_states(), self.model.initial().iter().map(|(s, _)| s.as_u32()))
    }

    /// States from which a state of `targets` is reachable through kept choices.
    fn backward(&self, keep_choice: &[bool], targets: impl Fn(usize) -> bool + Sync) -> Vec<bool> {
        let g = Backward { ptr: &self.ptr, rev: &self.rev, choice_state: &self.choice_state, keep_choice };
        let n = self.model.num_states();
        let starts: Vec<u32> = (0..n as u32).into_par_iter().filter(|&s| targets(s as usize)).collect();
        reach(&g, n, starts)
    }
}

/// The state of every choice.
fn choice_states(model: &Lcmdp) -> Vec<u32> {
    const BLOCK: usize = 1 << 14;
    let n = model.num_states();
    let groups = model.row_groups();
    let mut out = vec![0u32; model.num_choices()];
    let mut pieces = Vec::with_capacity(n.div_ceil(BLOCK));
    let mut rest = out.as_mut_slice();
    for b in 0..n.div_ceil(BLOCK) {
        let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
        let (piece, tail) = std::mem::take(&mut rest).split_at_mut((groups[hi] - groups[lo]) as usize);
        pieces.push((lo..hi, piece));
        rest = tail;
    }
    pieces.into_par_iter().for_each(|(states, piece)| {
        let base = groups[states.start] as usize;
        for s in states {
            piece[groups[s] as usize - base..groups[s + 1] as usize - base].fill(s as u32);
        }
    });
    out
}

/// Prunes `model` with the given rule. `accepting` (one mask per specification, over the model's states) is
/// used only by [`PruneMode::Paper`]; `None` means no specification (every goal state counts as accepting).
///
/// # Complexity
/// O(rounds * (states + transitions)) work, spread over the rayon threads; O(states + transitions) extra memory
/// (one reversed graph, plus one count per state and thread while it is built).
pub fn prune(model: &Lcmdp, accepting: Option<&[&[bool]]>, mode: PruneMode) -> Pruned {
    let n = model.num_states();
    let m = model.num_choices();
    let mut keep_choice = vec![true; m];
    let mut rounds = 0;
    let keep_state = match mode {
        PruneMode::None => vec![true; n],
        PruneMode::Exact => {
            let (keep, r) = exact(model, &Graphs::new(model), &mut keep_choice, |s| model.is_goal(StateId::new(s)));
            rounds = r;
            keep
        }
        PruneMode::Paper => {
            let graphs = Graphs::new(model);
            let reach = graphs.forward(&keep_choice);
            let live = graphs.backward(&keep_choice, |s| model.is_goal(StateId::new(s)));
            let to_acc = graphs.backward(&keep_choice, |s| {
                model.is_goal(StateId::new(s)) && accepting.is_none_or(|acc| acc.iter().any(|a| a[s]))
            });
            // Accepting states absorb, so "reached from an accepting state" holds only for themselves, and they
            // already "reach" themselves: the third condition is `to_acc`.
            let keep: Vec<bool> = (0..n).into_par_iter().map(|s| reach[s] && live[s] && to_acc[s]).collect();
            let choice_state = &graphs.choice_state;
            keep_choice.par_iter_mut().enumerate().for_each(|(c, kc)| *kc = keep[choice_state[c] as usize]);
            keep
        }
    };
    if mode == PruneMode::None {
        keep_choice.iter_mut().for_each(|k| *k = true);
    }
    Pruned { stats: stats(model, &keep_state, &keep_choice, rounds), keep_state, keep_choice }
}

/// The states and choices a policy can use if it is to reach `target` (a mask over the model's states; only
/// its goal states count) with probability 1 from the initial states: the exact rule of [`PruneMode::Exact`]
/// with `target` in place of the goal states (PRISM's and Storm's `Prob1E`, restricted to what the initial
/// states reach). A policy reaches `target` almost surely iff it uses only kept choices, so a bound
/// `Pr(target) >= 1` is met by every occupation measure over the kept choices; no policy meets it when
/// [`Pruned::keeps_initial`] is false.
///
/// # Example
/// ```
/// use lcmdp::{LcmdpBuilder, StateId};
///
/// // From 0, `safe` reaches goal 1 surely; `risky` reaches goal 1 or goal 2 with probability 1/2 each.
/// let s = StateId::new;
/// let mut b = LcmdpBuilder::new(3, &["risk"]);
/// b.add_choice(s(0), "safe", &[(s(1), 1.0)], &[2.0]);
/// b.add_choice(s(0), "risky", &[(s(1), 0.5), (s(2), 0.5)], &[1.0]);
/// b.set_goal(s(1)).set_goal(s(2)).set_initial(&[(s(0), 1.0)]);
/// let model = b.build()?;
/// let sure = prune::almost_sure(&model, &[false, true, false]);
/// assert_eq!(sure.keep_choice[..2], [true, false]);
/// assert!(sure.keeps_initial(&model));
/// assert!(!prune::almost_sure(&model, &[false, false, true]).keeps_initial(&model));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn almost_sure(model: &Lcmdp, target: &[bool]) -> Pruned {
    let mut keep_choice = vec![true; model.num_choices()];
    let (keep_state, rounds) =
        exact(model, &Graphs::new(model), &mut keep_choice, |s| target[s] && model.is_goal(StateId::new(s)));
    Pruned { stats: stats(model, &keep_state, &keep_choice, rounds), keep_state, keep_choice }
}

impl Pruned {
    /// Keeps only what both `self` and `other` (a pruning of the same `model`) keep, and recounts the sizes.
    pub fn intersect(&mut self, model: &Lcmdp, other: &Pruned) {
        self.keep_state.iter_mut().zip(&other.keep_state).for_each(|(a, &b)| *a &= b);
        self.keep_choice.iter_mut().zip(&other.keep_choice).for_each(|(a, &b)| *a &= b);
        self.stats = PruneStats {
            rounds: self.stats.rounds + other.stats.rounds,
            ..stats(model, &self.keep_state, &self.keep_choice, 0)
        };
    }

    /// Whether every state of the initial distribution's support is kept (with [`almost_sure`]: whether some
    /// policy reaches the target with probability 1).
    pub fn keeps_initial(&self, model: &Lcmdp) -> bool {
        model.initial().iter().all(|(s, _)| self.keep_state[s.as_usize()])
    }
}

/// The exact rule's fixpoint with `is_target` as the goal: repeatedly drop states not reachable from the
/// initial support or that cannot reach a target, and every choice that can move to a dropped state. Returns
/// the kept states and the number of rounds; `keep_choice` is updated in place.
fn exact(
    model: &Lcmdp,
    graphs: &Graphs<'_>,
    keep_choice: &mut [bool],
    is_target: impl Fn(usize) -> bool + Sync,
) -> (Vec<bool>, usize) {
    let choice_state = &graphs.choice_state;
    let mut rounds = 0;
    loop {
        rounds += 1;
        let reach = graphs.forward(keep_choice);
        let live = graphs.backward(keep_choice, &is_target);
        let keep: Vec<bool> = reach.par_iter().zip(&live).map(|(&r, &l)| r && l).collect();
        let changed = keep_choice
            .par_iter_mut()
            .enumerate()
            .map(|(c, kc)| {
                if !*kc {
                    return false;
                }
                let (ts, ps) = model.successors(ChoiceId::new(c));
                let ok =
                    keep[choice_state[c] as usize] && ts.iter().zip(ps).all(|(&t, &p)| p == 0.0 || keep[t as usize]);
                *kc = ok;
                !ok
            })
            .reduce(|| false, |a, b| a || b);
        if !changed {
            return (keep, rounds);
        }
    }
}

/// The sizes of a pruning result.
fn stats(model: &Lcmdp, keep_state: &[bool], keep_choice: &[bool], rounds: usize) -> PruneStats {
    let n = model.num_states();
    PruneStats {
        states_before: n,
        variables_before: model.num_choices(),
        states_after: keep_state.par_iter().filter(|&&k| k).count(),
        transient_after: (0..n).into_par_iter().filter(|&s| keep_state[s] && !model.is_goal(StateId::new(s))).count(),
        variables_after: keep_choice.par_iter().filter(|&&k| k).count(),
        rounds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lcmdp::LcmdpBuilder;

    /// 0 --a--> {1: 0.5, 2: 0.5}, 0 --b--> 3 (goal); 1 -> 3; 2 -> 2 (trap loop). State 4 unreachable -> 3.
    /// By hand: 2 cannot reach the goal, so choice `a` (which reaches 2) is dropped; then 1 is unreachable.
    /// Exact pruning keeps {0, 3} and the single choice `b`. Rounds: 1 drops `a`, `loop` and 4's `go`; 2 finds
    /// state 1 unreachable and drops its `go`; 3 changes nothing.
    #[test]
    fn exact_fixpoint_by_hand() {
        let mut b = LcmdpBuilder::new(5, &["c"]);
        b.add_choice(StateId::new(0), "a", &[(StateId::new(1), 0.5), (StateId::new(2), 0.5)], &[1.0]);
        b.add_choice(StateId::new(0), "b", &[(StateId::new(3), 1.0)], &[5.0]);
        b.add_choice(StateId::new(1), "go", &[(StateId::new(3), 1.0)], &[1.0]);
        b.add_choice(StateId::new(2), "loop", &[(StateId::new(2), 1.0)], &[0.0]);
        b.add_choice(StateId::new(4), "go", &[(StateId::new(3), 1.0)], &[0.0]);
        b.set_goal(StateId::new(3)).set_initial(&[(StateId::new(0), 1.0)]);
        let m = b.build().unwrap();
        let p = prune(&m, None, PruneMode::Exact);
        assert_eq!(p.keep_state, vec![true, false, false, true, false]);
        assert_eq!(p.keep_choice, vec![false, true, false, false, false]);
        assert_eq!(p.stats.rounds, 3);
        assert_eq!(p.stats.transient_after, 1);
        // The paper's rule keeps state 1 (reachable, reaches the goal, which accepts) and all of 0's choices.
        let paper = prune(&m, None, PruneMode::Paper);
        assert_eq!(paper.keep_state, vec![true, true, false, true, false]);
        assert_eq!(paper.keep_choice, vec![true, true, true, false, false]);
        let none = prune(&m, None, PruneMode::None);
        assert_eq!(none.stats.variables_after, 5);
    }

    /// The paper's rule also drops states that cannot reach an accepting goal state.
    #[test]
    fn paper_rule_uses_acceptance() {
        let mut b = LcmdpBuilder::new(3, &["c"]);
        b.add_choice(StateId::new(0), "good", &[(StateId::new(1), 1.0)], &[1.0]);
        b.add_choice(StateId::new(0), "bad", &[(StateId::new(2), 1.0)], &[1.0]);
        b.set_goal(StateId::new(1)).set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
        let m = b.build().unwrap();
        let acc = vec![false, true, false];
        let p = prune(&m, Some(&[&acc]), PruneMode::Paper);
        assert_eq!(p.keep_state, vec![true, true, false]);
        // Exact keeps both choices: the non-accepting goal is still a legal place to end.
        let e = prune(&m, Some(&[&acc]), PruneMode::Exact);
        assert_eq!(e.keep_choice, vec![true, true]);
    }

    /// A random model of `n` states from the shared generator: 1-3 choices per transient state, 1-3 successors
    /// each (mostly among the next 30 states), one probability in eight zero, ~3% goals, and ~2.5% trap states
    /// that only loop, so that exact pruning needs several rounds (a choice that can fall into a trap goes, then
    /// states left without choices, then the choices into those, ...).
    fn random_model(seed: u64, n: usize) -> Lcmdp {
        let options = testkit::ModelOptions {
            states: n..=n,
            goals: testkit::Goals::Random(0.03),
            traps: 0.025,
            choices: 1..=3,
            successors: 1..=3,
            weights: 1.0..=1.0,
            zero_probability: 0.125,
            local_window: 30,
            local_share: 0.8,
            goal_share: 0.05..=0.3,
            costs: vec![testkit::CostSpec::new("c", 1.0..=1.0)],
            labels: testkit::LabelMode::None,
            actions: vec!["go".into()],
            initial: testkit::Initial { states: 2..=2, on_goals: false, uniform: true },
        };
        testkit::random_model(seed, &options)
    }

    /// The exact rule written out plainly (queue-based forward search, backward fixpoint by repeated sweeps
    /// over all choices), as an independent reference.
    fn exact_reference(m: &Lcmdp) -> (Vec<bool>, Vec<bool>, usize) {
        let n = m.num_states();
        let mut keep_choice = vec![true; m.num_choices()];
        let mut rounds = 0;
        loop {
            rounds += 1;
            let mut reach = vec![false; n];
            let mut queue: VecDeque<usize> = VecDeque::new();
            for &(s, _) in m.initial() {
                if !std::mem::replace(&mut reach[s.as_usize()], true) {
                    queue.push_back(s.as_usize());
                }
            }
            while let Some(s) = queue.pop_front() {
                for c in m.choice_range(StateId::new(s)).filter(|&c| keep_choice[c]) {
                    let (ts, ps) = m.successors(ChoiceId::new(c));
                    for (&t, &p) in ts.iter().zip(ps) {
                        if p > 0.0 && !std::mem::replace(&mut reach[t as usize], true) {
                            queue.push_back(t as usize);
                        }
                    }
                }
            }
            let mut live: Vec<bool> = m.goal_mask().to_vec();
            let mut grew = true;
            while grew {
                grew = false;
                for s in 0..n {
                    let reaches = m.choice_range(StateId::new(s)).filter(|&c| keep_choice[c]).any(|c| {
                        let (ts, ps) = m.successors(ChoiceId::new(c));
                        ts.iter().zip(ps).any(|(&t, &p)| p > 0.0 && live[t as usize])
                    });
                    if !live[s] && reaches {
                        live[s] = true;
                        grew = true;
                    }
                }
            }
            let keep: Vec<bool> = (0..n).map(|s| reach[s] && live[s]).collect();
            let mut changed = false;
            for s in 0..n {
                for c in m.choice_range(StateId::new(s)) {
                    let (ts, ps) = m.successors(ChoiceId::new(c));
                    if keep_choice[c] && !(keep[s] && ts.iter().zip(ps).all(|(&t, &p)| p == 0.0 || keep[t as usize])) {
                        keep_choice[c] = false;
                        changed = true;
                    }
                }
            }
            if !changed {
                return (keep, keep_choice, rounds);
            }
        }
    }

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
    }

    /// Exact pruning agrees with the plain reference, and every mode gives identical masks and stats on 1, 2
    /// and 3 threads.
    #[test]
    fn parallel_pruning_matches_the_reference_on_any_thread_count() {
        let mut multi_round = 0;
        for seed in 1..=8 {
            let m = random_model(seed, 3000);
            let (keep, keep_choice, rounds) = exact_reference(&m);
            let acc: Vec<bool> = (0..m.num_states()).map(|s| m.is_goal(StateId::new(s)) && s % 2 == 0).collect();
            let runs: Vec<[Pruned; 3]> = [1, 2, 3]
                .into_iter()
                .map(|t| {
                    pool(t).install(|| {
                        [PruneMode::Exact, PruneMode::Paper, PruneMode::None].map(|mode| prune(&m, Some(&[&acc]), mode))
                    })
                })
                .collect();
            assert_eq!(runs[0][0].keep_state, keep, "seed {seed}");
            assert_eq!(runs[0][0].keep_choice, keep_choice, "seed {seed}");
            assert_eq!(runs[0][0].stats.rounds, rounds, "seed {seed}");
            assert!(keep.iter().any(|&k| k) && keep.iter().any(|&k| !k), "seed {seed}: a non-trivial pruning");
            multi_round += usize::from(rounds > 2);
            assert_eq!(runs[0], runs[1], "seed {seed}: 1 vs 2 threads");
            assert_eq!(runs[0], runs[2], "seed {seed}: 1 vs 3 threads");
        }
        assert!(multi_round > 0, "some model needs more than two rounds");
    }

    /// The reversed view lists, for every state, its predecessors through kept choices in increasing order
    /// with one entry per transition (checked against a direct scan), whatever the number of threads.
    #[test]
    fn reverse_view_matches_a_direct_scan() {
        let m = random_model(99, 2000);
        let keep: Vec<bool> = (0..m.num_choices()).map(|c| c % 3 != 0).collect();
        let mut expected: Vec<Vec<u32>> = vec![Vec::new(); m.num_states()];
        for s in 0..m.num_states() {
            for c in m.choice_range(StateId::new(s)).filter(|&c| keep[c]) {
                let (ts, ps) = m.successors(ChoiceId::new(c));
                for (&t, &p) in ts.iter().zip(ps) {
                    if p > 0.0 {
                        expected[t as usize].push(s as u32);
                    }
                }
            }
        }
        for threads in [1, 2, 3] {
            let rev = pool(threads).install(|| ReverseView::new(&m, &keep));
            for (t, e) in expected.iter().enumerate() {
                assert_eq!(&(&rev).neighbors(t as u32).collect::<Vec<_>>(), e, "state {t}, {threads} threads");
            }
        }
    }

    /// `almost_sure` against the textbook `Prob1E` (Baier & Katoen, Algorithm 46), written independently:
    /// `U` = all states; repeat { `R` = the states that reach `target` through choices whose successors all lie
    /// in `U` (backward search); `U = R` } until `U` is stable. The initial states are kept exactly when they
    /// lie in `U`; every kept choice stays in `U`.
    #[test]
    fn almost_sure_matches_textbook_prob1e() {
        let mut sure_some = 0;
        for seed in 0..60 {
            let m = random_model(seed, 40 + seed as usize % 50);
            let n = m.num_states();
            // Target: every other goal state.
            let target: Vec<bool> = (0..n).map(|s| m.is_goal(StateId::new(s)) && s % 2 == 0).collect();
            let mut u = vec![true; n];
            loop {
                let mut r: Vec<bool> = target.clone();
                let mut changed = true;
                while changed {
                    changed = false;
                    for s in 0..n {
                        if r[s] || !u[s] || m.is_goal(StateId::new(s)) {
                            continue;
                        }
                        let ok = m.choice_range(StateId::new(s)).any(|c| {
                            let (ts, ps) = m.successors(ChoiceId::new(c));
                            let stays = ts.iter().zip(ps).all(|(&t, &p)| p == 0.0 || u[t as usize]);
                            stays && ts.iter().zip(ps).any(|(&t, &p)| p > 0.0 && r[t as usize])
                        });
                        if ok {
                            r[s] = true;
                            changed = true;
                        }
                    }
                }
                if r == u {
                    break;
                }
                u = r;
            }
            let sure = almost_sure(&m, &target);
            let expected = m.initial().iter().all(|(s, _)| u[s.as_usize()]);
            assert_eq!(sure.keeps_initial(&m), expected, "seed {seed}");
            sure_some += usize::from(expected);
            for (s, (&kept, &inside)) in sure.keep_state.iter().zip(&u).enumerate() {
                assert!(!kept || inside, "seed {seed}: state {s} kept outside Prob1E");
            }
        }
        // Both outcomes occur among the seeds (the test would be vacuous otherwise).
        assert!(sure_some > 0 && sure_some < 60, "{sure_some} of 60 seeds reach the target surely");
    }
}
