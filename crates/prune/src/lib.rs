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
//! Graph searches run through petgraph's visitor traits ([`petgraph::visit::Bfs`]) on views of the model's own
//! CSR arrays ([`ForwardView`], [`ReverseView`]): no copy into a pointer-based graph.
//!
//! # Example
//! ```
//! use lcmdp::{LcmdpBuilder, StateId};
//! use prune::{prune, PruneMode};
//!
//! // 0 -> goal 1 via `go`; 0 -> 2 via `trap`, and 2 can only loop: choice `trap` and state 2 are pruned;
//! // state 3 is unreachable.
//! let mut b = LcmdpBuilder::new(4, &["risk"]);
//! b.add_choice(StateId(0), "go", &[(StateId(1), 1.0)], &[1.0]);
//! b.add_choice(StateId(0), "trap", &[(StateId(2), 1.0)], &[0.0]);
//! b.add_choice(StateId(2), "loop", &[(StateId(2), 1.0)], &[0.0]);
//! b.add_choice(StateId(3), "go", &[(StateId(1), 1.0)], &[0.0]);
//! b.set_goal(StateId(1)).set_initial(&[(StateId(0), 1.0)]);
//! let model = b.build()?;
//! let p = prune(&model, None, PruneMode::Exact);
//! assert_eq!(p.keep_state, vec![true, true, false, false]);
//! assert_eq!(p.keep_choice, vec![true, false, false, false]);
//! assert_eq!((p.stats.variables_before, p.stats.variables_after), (4, 1));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use lcmdp::{ChoiceId, Lcmdp, StateId};
use petgraph::visit::{Bfs, GraphBase, IntoNeighbors, VisitMap, Visitable};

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
        Box::new(model.choice_range(StateId(s)).filter(move |&c| keep[c]).flat_map(move |c| {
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
    /// choice that moves to `t` with positive probability. O(states + transitions).
    pub fn new(model: &Lcmdp, keep_choice: &[bool]) -> Self {
        let n = model.num_states();
        let mut ptr = vec![0u32; n + 1];
        let each = |f: &mut dyn FnMut(u32, u32)| {
            for s in 0..n {
                for c in model.choice_range(StateId::new(s)) {
                    if keep_choice[c] {
                        let (ts, ps) = model.successors(ChoiceId::new(c));
                        for (&t, &p) in ts.iter().zip(ps) {
                            if p > 0.0 {
                                f(s as u32, t);
                            }
                        }
                    }
                }
            }
        };
        each(&mut |_, t| ptr[t as usize + 1] += 1);
        for i in 0..n {
            ptr[i + 1] += ptr[i];
        }
        let mut fill = ptr.clone();
        let mut src = vec![0u32; ptr[n] as usize];
        each(&mut |s, t| {
            src[fill[t as usize] as usize] = s;
            fill[t as usize] += 1;
        });
        ReverseView { ptr, src }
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

/// Breadth-first search from several start nodes; returns the visited set.
fn bfs_from<G>(graph: G, starts: impl IntoIterator<Item = u32>) -> Vec<bool>
where
    G: IntoNeighbors<NodeId = u32> + Visitable<NodeId = u32, Map = Marks>,
{
    let mut bfs = Bfs { stack: Default::default(), discovered: graph.visit_map() };
    for s in starts {
        if bfs.discovered.visit(s) {
            bfs.stack.push_back(s);
        }
    }
    while bfs.next(graph).is_some() {}
    bfs.discovered.0
}

/// States reachable from the initial support through kept choices.
fn forward(model: &Lcmdp, keep_choice: &[bool]) -> Vec<bool> {
    bfs_from(&ForwardView::new(model, keep_choice), model.initial().iter().map(|(s, _)| s.0))
}

/// States from which a state of `targets` is reachable through kept choices.
fn backward(model: &Lcmdp, keep_choice: &[bool], targets: impl Fn(usize) -> bool) -> Vec<bool> {
    let rev = ReverseView::new(model, keep_choice);
    bfs_from(&rev, (0..model.num_states()).filter(|&s| targets(s)).map(|s| s as u32))
}

/// Prunes `model` with the given rule. `accepting` (one mask per specification, over the model's states) is
/// used only by [`PruneMode::Paper`]; `None` means no specification (every goal state counts as accepting).
///
/// # Complexity
/// O(rounds * (states + transitions)) time, O(states + transitions) extra memory (one reversed graph).
pub fn prune(model: &Lcmdp, accepting: Option<&[&[bool]]>, mode: PruneMode) -> Pruned {
    let n = model.num_states();
    let m = model.num_choices();
    let mut keep_choice = vec![true; m];
    let mut rounds = 0;
    let keep_state = match mode {
        PruneMode::None => vec![true; n],
        PruneMode::Exact => loop {
            rounds += 1;
            let reach = forward(model, &keep_choice);
            let live = backward(model, &keep_choice, |s| model.is_goal(StateId::new(s)));
            let keep: Vec<bool> = (0..n).map(|s| reach[s] && live[s]).collect();
            let mut changed = false;
            for s in 0..n {
                for c in model.choice_range(StateId::new(s)) {
                    if !keep_choice[c] {
                        continue;
                    }
                    let (ts, ps) = model.successors(ChoiceId::new(c));
                    let ok = keep[s] && ts.iter().zip(ps).all(|(&t, &p)| p == 0.0 || keep[t as usize]);
                    if !ok {
                        keep_choice[c] = false;
                        changed = true;
                    }
                }
            }
            if !changed {
                break keep;
            }
        },
        PruneMode::Paper => {
            let reach = forward(model, &keep_choice);
            let live = backward(model, &keep_choice, |s| model.is_goal(StateId::new(s)));
            let to_acc = backward(model, &keep_choice, |s| {
                model.is_goal(StateId::new(s)) && accepting.is_none_or(|acc| acc.iter().any(|a| a[s]))
            });
            // Accepting states absorb, so "reached from an accepting state" holds only for themselves, and they
            // already "reach" themselves: the third condition is `to_acc`.
            let keep: Vec<bool> = (0..n).map(|s| reach[s] && live[s] && to_acc[s]).collect();
            for (s, &k) in keep.iter().enumerate() {
                for c in model.choice_range(StateId::new(s)) {
                    keep_choice[c] = k;
                }
            }
            keep
        }
    };
    if mode == PruneMode::None {
        keep_choice.iter_mut().for_each(|k| *k = true);
    }
    let stats = PruneStats {
        states_before: n,
        variables_before: m,
        states_after: keep_state.iter().filter(|&&k| k).count(),
        transient_after: (0..n).filter(|&s| keep_state[s] && !model.is_goal(StateId::new(s))).count(),
        variables_after: keep_choice.iter().filter(|&&k| k).count(),
        rounds,
    };
    Pruned { keep_state, keep_choice, stats }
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
        b.add_choice(StateId(0), "a", &[(StateId(1), 0.5), (StateId(2), 0.5)], &[1.0]);
        b.add_choice(StateId(0), "b", &[(StateId(3), 1.0)], &[5.0]);
        b.add_choice(StateId(1), "go", &[(StateId(3), 1.0)], &[1.0]);
        b.add_choice(StateId(2), "loop", &[(StateId(2), 1.0)], &[0.0]);
        b.add_choice(StateId(4), "go", &[(StateId(3), 1.0)], &[0.0]);
        b.set_goal(StateId(3)).set_initial(&[(StateId(0), 1.0)]);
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
        b.add_choice(StateId(0), "good", &[(StateId(1), 1.0)], &[1.0]);
        b.add_choice(StateId(0), "bad", &[(StateId(2), 1.0)], &[1.0]);
        b.set_goal(StateId(1)).set_goal(StateId(2)).set_initial(&[(StateId(0), 1.0)]);
        let m = b.build().unwrap();
        let acc = vec![false, true, false];
        let p = prune(&m, Some(&[&acc]), PruneMode::Paper);
        assert_eq!(p.keep_state, vec![true, true, false]);
        // Exact keeps both choices: the non-accepting goal is still a legal place to end.
        let e = prune(&m, Some(&[&acc]), PruneMode::Exact);
        assert_eq!(e.keep_choice, vec![true, true]);
    }
}
