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
//! The crate also holds the workspace's graph functions over a model's CSR arrays (or any arrays of that
//! shape, [`Csr`]), each through a choice filter: [`forward_reach`], [`backward_reach`] and [`backward_order`]
//! (on the transposed graph, [`Reverse`], built once), and [`scc`] (strongly connected components); and the
//! planner's check that a model is absorbing, [`check_absorbing`], with its witness ([`Error`]).
//!
//! The searches run in parallel with rayon on the model's own CSR arrays and one transposed copy of its
//! transition graph (built once per call, in parallel): forward and backward reachability by rounds of
//! budgeted breadth-first tasks over a shared atomic visited set, and the choice-mask updates as a parallel
//! sweep over choices. Only reachable *sets* are computed in parallel ([`backward_order`], which returns a
//! breadth-first order, is sequential), so the masks and stats are identical whatever the number of threads
//! (run inside a `rayon::ThreadPool::install` to choose it). [`ForwardView`] and [`ReverseView`] expose the
//! same graphs to petgraph's visitor traits (e.g. [`petgraph::visit::Bfs`]).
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

mod error;
mod graph;

use lcmdp::{ChoiceId, Lcmdp, StateId};
use rayon::prelude::*;

pub use error::Error;
pub use graph::{Csr, ForwardView, Marks, Reverse, ReverseView, backward_order, backward_reach, forward_reach, scc};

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
            let reverse = Reverse::new(Csr::of(model));
            let (keep, r) = exact(model, &reverse, &mut keep_choice, |s| model.is_goal(StateId::new(s)));
            rounds = r;
            keep
        }
        PruneMode::Paper => {
            // Every choice is kept while the states are decided.
            let reverse = Reverse::new(Csr::of(model));
            let reach = forward_reach(Csr::of(model), initial_states(model), |_| true);
            let live = backward_reach(&reverse, |s| model.is_goal(StateId::new(s)), |_| true);
            let to_acc = backward_reach(
                &reverse,
                |s| model.is_goal(StateId::new(s)) && accepting.is_none_or(|acc| acc.iter().any(|a| a[s])),
                |_| true,
            );
            // Accepting states absorb, so "reached from an accepting state" holds only for themselves, and they
            // already "reach" themselves: the third condition is `to_acc`.
            let keep: Vec<bool> = (0..n).into_par_iter().map(|s| reach[s] && live[s] && to_acc[s]).collect();
            let choice_state = reverse.choice_nodes();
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
    let reverse = Reverse::new(Csr::of(model));
    let (keep_state, rounds) =
        exact(model, &reverse, &mut keep_choice, |s| target[s] && model.is_goal(StateId::new(s)));
    Pruned { stats: stats(model, &keep_state, &keep_choice, rounds), keep_state, keep_choice }
}

/// Checks that some policy reaches a goal state with probability 1 from every initial state (the absorbing
/// models of DESIGN.md: [`almost_sure`] of the goal states keeps every initial state).
///
/// # Errors
/// [`Error::NotAbsorbing`] otherwise, with the witness: the states reachable from an initial state (through any
/// choice) from which no goal state is reachable (through any choice), in increasing order, and the labels of
/// the first. Some such state exists whenever the check fails: otherwise the policy that picks uniformly at
/// random would reach a goal almost surely.
///
/// # Example
/// ```
/// use lcmdp::{LcmdpBuilder, StateId};
///
/// // From 0, `go` reaches goal 1; `trap` reaches 2, which only loops. A policy that never takes `trap` is fine.
/// let s = StateId::new;
/// let mut b = LcmdpBuilder::new(3, &["risk"]);
/// b.add_choice(s(0), "go", &[(s(1), 1.0)], &[1.0]).add_choice(s(0), "trap", &[(s(2), 1.0)], &[0.0]);
/// b.add_choice(s(2), "loop", &[(s(2), 1.0)], &[0.0]);
/// b.set_goal(s(1)).set_initial(&[(s(0), 1.0)]);
/// assert!(prune::check_absorbing(&b.build()?).is_ok());
///
/// // With `go` reaching the goal only half of the time (else state 2), every policy can get stuck.
/// let mut b = LcmdpBuilder::new(3, &["risk"]);
/// b.add_choice(s(0), "go", &[(s(1), 0.5), (s(2), 0.5)], &[1.0]);
/// b.add_choice(s(2), "loop", &[(s(2), 1.0)], &[0.0]);
/// b.set_goal(s(1)).set_initial(&[(s(0), 1.0)]).add_label(s(2), "pit");
/// let err = prune::check_absorbing(&b.build()?).unwrap_err();
/// assert!(matches!(&err, prune::Error::NotAbsorbing { stuck, .. } if stuck == &[s(2)]));
/// assert!(err.to_string().contains("no goal state is reachable (e.g. state 2, labels pit); make such states goals"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn check_absorbing(model: &Lcmdp) -> Result<(), Error> {
    if almost_sure(model, model.goal_mask()).keeps_initial(model) {
        return Ok(());
    }
    let graph = Csr::of(model);
    let reached = forward_reach(graph, initial_states(model), |_| true);
    let live = backward_reach(&Reverse::new(graph), |s| model.is_goal(StateId::new(s)), |_| true);
    let stuck: Vec<StateId> = model.states().filter(|&s| reached[s] && !live[s]).collect();
    let labels = stuck.first().map_or_else(Vec::new, |&s| model.labels().state_props(s).map(String::from).collect());
    Err(Error::NotAbsorbing { stuck, labels })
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
    reverse: &Reverse,
    keep_choice: &mut [bool],
    is_target: impl Fn(usize) -> bool + Sync,
) -> (Vec<bool>, usize) {
    let choice_state = reverse.choice_nodes();
    let mut rounds = 0;
    loop {
        rounds += 1;
        let reach = forward_reach(Csr::of(model), initial_states(model), |c| keep_choice[c]);
        let live = backward_reach(reverse, &is_target, |c| keep_choice[c]);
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

/// The support of the initial distribution.
fn initial_states(model: &Lcmdp) -> impl Iterator<Item = u32> + '_ {
    model.initial().iter().map(|(s, _)| s.as_u32())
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
mod tests;
