//! The workspace's graph functions, over CSR arrays in the shape of a model's: one forward reachability
//! ([`forward_reach`]), one backward reachability ([`backward_reach`], and [`backward_order`] with the
//! breadth-first order), one strongly-connected-components function ([`scc`]), each restricted to the choices
//! a filter keeps, and the petgraph views [`ForwardView`] and [`ReverseView`].
//!
//! A graph is a [`Csr`]: a model's own arrays ([`Csr::of`]) or any arrays of the same shape (the
//! decomposition's compact SSP passes its own). Backward searches read a [`Reverse`], the transposed graph,
//! built once and filtered by each search.

use std::collections::VecDeque;
use std::ops::Range;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::atomic::{AtomicBool, AtomicU32};

use lcmdp::{ChoiceId, Lcmdp, StateId};
use petgraph::visit::{GraphBase, IntoNeighbors, VisitMap, Visitable};
use rayon::prelude::*;

/// A directed graph in the shape of a model's CSR arrays: node `s` has the choices `groups[s]..groups[s + 1]`,
/// choice `c` the transitions `rows[c]..rows[c + 1]`, and transition `e` leads to node `cols[e]`. A transition is
/// an edge iff its probability `probs[e]` is positive (every transition is one without `probs`) and it leads to
/// a node of the graph: a target at or past [`Csr::num_nodes`] (such as a terminal slot outside the SSP's
/// transient slots) is not a node, and searches ignore it.
///
/// # Example
/// ```
/// use prune::Csr;
///
/// // Node 0: choice 0 -> {1}, choice 1 -> {0, 2 (outside)}; node 1: choice 2 -> {0} with probability 0.
/// let (groups, rows, cols, probs) = ([0, 2, 3], [0, 1, 3, 4], [1, 0, 2, 0], [1.0, 0.5, 0.5, 0.0]);
/// let g = Csr::new(&groups, &rows, &cols, Some(&probs));
/// assert_eq!((g.num_nodes(), g.num_choices()), (2, 3));
/// let mut edges = Vec::new();
/// for c in 0..g.num_choices() {
///     g.for_each_target(c, |t| edges.push((c, t)));
/// }
/// assert_eq!(edges, [(0, 1), (1, 0)]);
/// ```
#[derive(Clone, Copy, Debug)]
pub struct Csr<'a> {
    groups: &'a [u32],
    rows: &'a [u32],
    cols: &'a [u32],
    probs: Option<&'a [f64]>,
}

impl<'a> Csr<'a> {
    /// The graph of the arrays `groups` (`nodes + 1` offsets into the choices), `rows` (`choices + 1` offsets
    /// into the transitions), `cols` (the target of every transition) and `probs` (its probability, if any).
    ///
    /// # Panics
    /// If the lengths do not fit together.
    pub fn new(groups: &'a [u32], rows: &'a [u32], cols: &'a [u32], probs: Option<&'a [f64]>) -> Self {
        let choices = *groups.last().expect("groups has nodes + 1 offsets") as usize;
        assert_eq!(rows.len(), choices + 1, "rows has choices + 1 offsets");
        assert!(rows[choices] as usize <= cols.len(), "rows point into cols");
        assert!(probs.is_none_or(|p| p.len() == cols.len()), "probs has one entry per transition");
        Csr { groups, rows, cols, probs }
    }

    /// The transition graph of `model`: its states, choices and positive-probability transitions.
    pub fn of(model: &'a Lcmdp) -> Self {
        let t = model.transitions();
        let s = t.symbolic();
        Csr::new(model.row_groups(), s.row_ptr(), s.col_idx(), Some(t.val()))
    }

    /// Number of nodes.
    #[inline]
    pub fn num_nodes(&self) -> usize {
        self.groups.len() - 1
    }

    /// Number of choices.
    #[inline]
    pub fn num_choices(&self) -> usize {
        self.rows.len() - 1
    }

    /// The choices of node `s`.
    #[inline]
    pub fn choices(&self, s: usize) -> Range<usize> {
        self.groups[s] as usize..self.groups[s + 1] as usize
    }

    /// Calls `f` on the target of every edge of choice `c`, in the order of its transitions.
    #[inline]
    pub fn for_each_target(&self, c: usize, mut f: impl FnMut(u32)) {
        let n = self.num_nodes() as u32;
        let range = self.rows[c] as usize..self.rows[c + 1] as usize;
        match self.probs {
            Some(p) => {
                for (&t, &p) in self.cols[range.clone()].iter().zip(&p[range]) {
                    if p > 0.0 && t < n {
                        f(t);
                    }
                }
            }
            None => self.cols[range].iter().filter(|&&t| t < n).for_each(|&t| f(t)),
        }
    }

    /// Calls `f(s, c, t)` for every edge `s -c-> t` of a node `s` in `nodes` and a choice with `keep(c)`.
    #[inline]
    fn for_each_edge(&self, nodes: Range<usize>, keep: impl Fn(usize) -> bool, mut f: impl FnMut(u32, u32, u32)) {
        for s in nodes {
            for c in self.choices(s) {
                if keep(c) {
                    self.for_each_target(c, |t| f(s as u32, c as u32, t));
                }
            }
        }
    }
}

/// The transposed graph of a [`Csr`]: for every node `t`, the choices with an edge into `t` (in increasing
/// order, one entry per edge), and the node of every choice. Built once, in parallel (the result does not
/// depend on the number of threads); each backward search filters it by its own choice filter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reverse {
    ptr: Vec<u32>,
    choice: Vec<u32>,
    node: Vec<u32>,
}

impl Default for Reverse {
    /// The transpose of the graph without nodes.
    fn default() -> Self {
        Reverse { ptr: vec![0], choice: Vec::new(), node: Vec::new() }
    }
}

impl Reverse {
    /// The transpose of `graph`. O(nodes + transitions), in parallel; O(nodes) extra memory per thread while
    /// it is built.
    pub fn new(graph: Csr<'_>) -> Self {
        let (ptr, choice) = transpose(graph, |_| true, |_, c| c);
        Reverse { ptr, choice: choice.into_par_iter().map(AtomicU32::into_inner).collect(), node: choice_nodes(graph) }
    }

    /// Number of nodes.
    #[inline]
    pub fn num_nodes(&self) -> usize {
        self.ptr.len() - 1
    }

    /// The choices with an edge into node `t`, in increasing order (a choice with several edges into `t`
    /// would appear once per edge; a model's rows have one transition per target).
    #[inline]
    pub fn incoming(&self, t: usize) -> &[u32] {
        &self.choice[self.ptr[t] as usize..self.ptr[t + 1] as usize]
    }

    /// The node of choice `c`.
    #[inline]
    pub fn node(&self, c: usize) -> u32 {
        self.node[c]
    }

    /// The node of every choice.
    #[inline]
    pub fn choice_nodes(&self) -> &[u32] {
        &self.node
    }
}

/// The nodes of `graph` reachable from `starts` through the choices with `keep(c)` (a choice filter: a mask
/// `|c| mask[c]`, a policy's choices, ...), `starts` included.
///
/// In parallel (see the crate docs); the result does not depend on the number of threads. O(nodes +
/// transitions).
///
/// # Example
/// ```
/// use lcmdp::{LcmdpBuilder, StateId};
///
/// // 0 -a-> 1 -> goal 3; 0 -b-> 2 -> goal 3.
/// let s = StateId::new;
/// let mut b = LcmdpBuilder::new(4, &["c"]);
/// b.add_choice(s(0), "a", &[(s(1), 1.0)], &[1.0]).add_choice(s(0), "b", &[(s(2), 1.0)], &[1.0]);
/// b.add_choice(s(1), "go", &[(s(3), 1.0)], &[1.0]).add_choice(s(2), "go", &[(s(3), 1.0)], &[1.0]);
/// b.set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
/// let model = b.build()?;
/// let graph = prune::Csr::of(&model);
/// assert_eq!(prune::forward_reach(graph, [0], |_| true), [true; 4]);
/// assert_eq!(prune::forward_reach(graph, [0], |c| c != 1), [true, true, false, true]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn forward_reach(
    graph: Csr<'_>,
    starts: impl IntoIterator<Item = u32>,
    keep: impl Fn(usize) -> bool + Sync,
) -> Vec<bool> {
    let g = Forward { graph, keep };
    reach(&g, graph.num_nodes(), starts, None)
}

/// The nodes from which a node with `target(t)` is reachable through the choices with `keep(c)`, targets
/// included.
///
/// In parallel (see the crate docs); the result does not depend on the number of threads. O(nodes + edges).
///
/// # Example
/// ```
/// use lcmdp::{LcmdpBuilder, StateId};
///
/// // 0 -a-> 1 -> goal 3; 0 -b-> 2, which only loops.
/// let s = StateId::new;
/// let mut b = LcmdpBuilder::new(4, &["c"]);
/// b.add_choice(s(0), "a", &[(s(1), 1.0)], &[1.0]).add_choice(s(0), "b", &[(s(2), 1.0)], &[1.0]);
/// b.add_choice(s(1), "go", &[(s(3), 1.0)], &[1.0]).add_choice(s(2), "loop", &[(s(2), 1.0)], &[1.0]);
/// b.set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
/// let model = b.build()?;
/// let reverse = prune::Reverse::new(prune::Csr::of(&model));
/// let goal = |t: usize| model.is_goal(StateId::new(t));
/// assert_eq!(prune::backward_reach(&reverse, goal, |_| true), [true, true, false, true]);
/// assert_eq!(prune::backward_reach(&reverse, goal, |c| c != 0), [false, true, false, true]);
/// // The same nodes, with the non-targets in breadth-first order (hop distance to a target).
/// assert_eq!(prune::backward_order(&reverse, goal, |_| true), (vec![1, 0], vec![true, true, false, true]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn backward_reach(
    reverse: &Reverse,
    target: impl Fn(usize) -> bool + Sync,
    keep: impl Fn(usize) -> bool + Sync,
) -> Vec<bool> {
    let n = reverse.num_nodes();
    let starts: Vec<u32> = (0..n as u32).into_par_iter().filter(|&t| target(t as usize)).collect();
    reach(&Backward { reverse, keep }, n, starts, None)
}

/// [`backward_reach`] as one breadth-first search, with the order: returns the nodes reached other than the
/// targets, in order of discovery (by hop distance to a target; from the targets in increasing order, each
/// node's predecessors in the order of their choices), and the reached mask (targets included).
///
/// Sequential, so that the order is the same on any number of threads. O(nodes + edges).
pub fn backward_order(
    reverse: &Reverse,
    target: impl Fn(usize) -> bool + Sync,
    keep: impl Fn(usize) -> bool + Sync,
) -> (Vec<u32>, Vec<bool>) {
    let n = reverse.num_nodes();
    let starts: Vec<u32> = (0..n as u32).filter(|&t| target(t as usize)).collect();
    let targets = starts.len();
    let mut order = Vec::new();
    let reached = reach(&Backward { reverse, keep }, n, starts, Some(&mut order));
    order.drain(..targets);
    (order, reached)
}

/// The strongly connected components of `graph` through the choices with `keep(c)`: a component id per node
/// (ids in the order the components complete, i.e. a reverse topological order). Two nodes share an id iff
/// each reaches the other through kept choices.
///
/// Tarjan's algorithm, iterative (an explicit call stack: no recursion, whatever the depth of the graph).
/// O(nodes + transitions).
///
/// # Example
/// ```
/// // 0 <-> 1 -> 2 (as a graph with one choice per node).
/// let (groups, rows, cols) = ([0, 1, 2, 3], [0, 1, 3, 3], [1, 0, 2]);
/// let comp = prune::scc(prune::Csr::new(&groups, &rows, &cols, None), |_| true);
/// assert!(comp[0] == comp[1] && comp[1] != comp[2]);
/// // Without node 1's choice, every node is its own component.
/// let comp = prune::scc(prune::Csr::new(&groups, &rows, &cols, None), |c| c != 1);
/// assert!(comp[0] != comp[1] && comp[1] != comp[2]);
/// ```
pub fn scc(graph: Csr<'_>, keep: impl Fn(usize) -> bool) -> Vec<u32> {
    const NONE: u32 = u32::MAX;
    let n = graph.num_nodes();
    let mut index = vec![NONE; n];
    let mut low = vec![0u32; n];
    let mut on_stack = vec![false; n];
    let mut comp = vec![NONE; n];
    let mut stack: Vec<u32> = Vec::new();
    // Call stack: (node, next choice, next transition within that choice).
    let mut calls: Vec<(u32, u32, u32)> = Vec::new();
    let mut next = 0u32;
    let mut ncomp = 0u32;
    for root in 0..n {
        if index[root] != NONE {
            continue;
        }
        calls.push((root as u32, graph.groups[root], 0));
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root as u32);
        on_stack[root] = true;
        while let Some(&mut (v, ref mut c, ref mut e)) = calls.last_mut() {
            let v = v as usize;
            let mut descend = None;
            while (*c as usize) < graph.groups[v + 1] as usize {
                let ch = *c as usize;
                if !keep(ch) {
                    *c += 1;
                    *e = 0;
                    continue;
                }
                let k = graph.rows[ch] as usize + *e as usize;
                if k >= graph.rows[ch + 1] as usize {
                    *c += 1;
                    *e = 0;
                    continue;
                }
                *e += 1;
                let w = graph.cols[k] as usize;
                if w >= n || graph.probs.is_some_and(|p| p[k] <= 0.0) {
                    continue;
                }
                if index[w] == NONE {
                    descend = Some(w);
                    break;
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
            }
            if let Some(w) = descend {
                index[w] = next;
                low[w] = next;
                next += 1;
                stack.push(w as u32);
                on_stack[w] = true;
                calls.push((w as u32, graph.groups[w], 0));
                continue;
            }
            // v is finished.
            calls.pop();
            if low[v] == index[v] {
                loop {
                    let w = stack.pop().expect("tarjan stack") as usize;
                    on_stack[w] = false;
                    comp[w] = ncomp;
                    if w == v {
                        break;
                    }
                }
                ncomp += 1;
            }
            if let Some(&(u, _, _)) = calls.last() {
                let u = u as usize;
                low[u] = low[u].min(low[v]);
            }
        }
    }
    comp
}

/// The transposed graph of `graph`: for every node `t`, one entry `entry(s, c)` per edge of a choice `c` of node
/// `s` with `keep(c)` into `t`, ordered by `c`. Returns the `n + 1` offsets and the entries.
///
/// The nodes are cut into one block per thread; each block counts its edges per target in a private
/// histogram, the histograms are turned into per-block write offsets (block order within each target), and
/// each block writes its entries at its own offsets. The entries of a target thus appear in choice order
/// whatever the number of threads. The entries are atomics only so that blocks can write disjoint, interleaved
/// positions in safe code (relaxed stores and loads are plain moves).
fn transpose(
    graph: Csr<'_>,
    keep: impl Fn(usize) -> bool + Sync,
    entry: impl Fn(u32, u32) -> u32 + Sync,
) -> (Vec<u32>, Vec<AtomicU32>) {
    let n = graph.num_nodes();
    let blocks = rayon::current_num_threads().clamp(1, n.max(1));
    let block = n.div_ceil(blocks).max(1);
    // Per block, per target: the number of entries, later the block's next write position.
    let mut cursor: Vec<Vec<u32>> = (0..blocks)
        .into_par_iter()
        .map(|b| {
            let mut count = vec![0u32; n];
            graph.for_each_edge(b * block..((b + 1) * block).min(n), &keep, |_, _, t| count[t as usize] += 1);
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
        graph.for_each_edge(b * block..((b + 1) * block).min(n), &keep, |s, c, t| {
            entries[cur[t as usize] as usize].store(entry(s, c), Relaxed);
            cur[t as usize] += 1;
        })
    });
    (ptr, entries)
}

/// The node of every choice of `graph`, in parallel.
fn choice_nodes(graph: Csr<'_>) -> Vec<u32> {
    const BLOCK: usize = 1 << 14;
    let n = graph.num_nodes();
    let groups = graph.groups;
    let mut out = vec![0u32; graph.num_choices()];
    let mut pieces = Vec::with_capacity(n.div_ceil(BLOCK));
    let mut rest = out.as_mut_slice();
    for b in 0..n.div_ceil(BLOCK) {
        let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
        let (piece, tail) = std::mem::take(&mut rest).split_at_mut((groups[hi] - groups[lo]) as usize);
        pieces.push((lo..hi, piece));
        rest = tail;
    }
    pieces.into_par_iter().for_each(|(nodes, piece)| {
        let base = groups[nodes.start] as usize;
        for s in nodes {
            piece[groups[s] as usize - base..groups[s + 1] as usize - base].fill(s as u32);
        }
    });
    out
}

/// A directed graph over `u32` nodes for [`reach`]: calls `f` on every successor of `s`.
trait Successors: Sync {
    fn for_each(&self, s: u32, f: impl FnMut(u32));
}

/// A graph through the choices its filter keeps, forwards.
struct Forward<'a, K> {
    graph: Csr<'a>,
    keep: K,
}

impl<K: Fn(usize) -> bool + Sync> Successors for Forward<'_, K> {
    #[inline]
    fn for_each(&self, s: u32, mut f: impl FnMut(u32)) {
        for c in self.graph.choices(s as usize) {
            if (self.keep)(c) {
                self.graph.for_each_target(c, &mut f);
            }
        }
    }
}

/// A graph through the choices its filter keeps, backwards: the predecessors of `t` are the nodes of the kept
/// choices among `t`'s incoming choices.
struct Backward<'a, K> {
    reverse: &'a Reverse,
    keep: K,
}

impl<K: Fn(usize) -> bool + Sync> Successors for Backward<'_, K> {
    #[inline]
    fn for_each(&self, t: u32, mut f: impl FnMut(u32)) {
        for &c in self.reverse.incoming(t as usize) {
            if (self.keep)(c as usize) {
                f(self.reverse.node(c as usize));
            }
        }
    }
}

/// Node expansions of one task of [`reach`] per round (small in tests, to exercise many rounds).
const BUDGET: usize = if cfg!(test) { 8 } else { 1 << 16 };

/// The nodes of `graph` (with `n` nodes) reachable from `starts`: the one search behind every reachability of
/// this module.
///
/// Rounds of parallel tasks: each task takes a slice of the pending nodes and runs a breadth-first search from
/// them, marking nodes with an atomic swap (so each node is expanded once), for at most `BUDGET` expansions;
/// what is left in its queue becomes pending for the next round. The reachable set does not depend on the
/// order of the search, hence not on the number of threads. With one thread, or with `order` (which then
/// receives every node reached, `starts` first, in the order of the search), this is one plain breadth-first
/// search.
fn reach(
    graph: &impl Successors,
    n: usize,
    starts: impl IntoIterator<Item = u32>,
    order: Option<&mut Vec<u32>>,
) -> Vec<bool> {
    let marks: Vec<AtomicBool> = (0..n).into_par_iter().map(|_| AtomicBool::new(false)).collect();
    let mut pending: Vec<u32> = starts.into_iter().filter(|&s| !marks[s as usize].swap(true, Relaxed)).collect();
    let threads = if order.is_some() { 1 } else { rayon::current_num_threads() };
    // One task: expands the nodes of `queue` (and those it reaches) for at most `budget` expansions, and leaves
    // the rest in `queue`.
    let task = |queue: &mut VecDeque<u32>, budget: usize, mut order: Option<&mut Vec<u32>>| {
        for _ in 0..budget {
            let Some(s) = queue.pop_front() else { break };
            if let Some(order) = order.as_deref_mut() {
                order.push(s);
            }
            graph.for_each(s, |t| {
                let m = &marks[t as usize];
                if !m.load(Relaxed) && !m.swap(true, Relaxed) {
                    queue.push_back(t);
                }
            });
        }
    };
    if threads == 1 {
        task(&mut VecDeque::from(pending), usize::MAX, order);
    } else {
        while !pending.is_empty() {
            let piece = pending.len().div_ceil(threads).max(1);
            let rest: Vec<Vec<u32>> = pending
                .par_chunks(piece)
                .map(|part| {
                    let mut queue: VecDeque<u32> = part.iter().copied().collect();
                    task(&mut queue, BUDGET, None);
                    Vec::from(queue)
                })
                .collect();
            pending = rest.concat();
        }
    }
    marks.into_par_iter().map(AtomicBool::into_inner).collect()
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
        Box::new(model.choices(StateId::from_u32(s)).filter(move |&c| keep[c]).flat_map(move |c: ChoiceId| {
            let (ts, ps) = model.successors(c);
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
        let (ptr, src) = transpose(Csr::of(model), |c| keep_choice[c], |s, _| s);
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
