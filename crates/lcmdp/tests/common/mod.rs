//! Random valid models for the DRN tests (shared by the test binaries that `mod common;` this file).

#![allow(dead_code)]

use lcmdp::{Lcmdp, LcmdpBuilder, StateId};
use proptest::prelude::*;

/// Label names drawn for random models: region letters, a quoted one, and the two reserved DRN labels.
pub const LABEL_POOL: [&str; 7] = ["A", "B", "C", "my label", "init", "goal", "x_1"];
/// Action names drawn for random models (single tokens, so they survive a round trip unchanged).
pub const ACTION_POOL: [&str; 5] = ["up", "down", "0", "1", "__NOLABEL__"];
/// Cost names drawn for random models.
pub const COST_POOL: [&str; 3] = ["length", "risk", "energy"];

/// One random choice: action index into [`ACTION_POOL`], successors as (target, weight), costs.
pub type ChoiceSpec = (usize, Vec<(usize, f64)>, Vec<f64>);

/// The raw ingredients of a random model, drawn by proptest and turned into an [`Lcmdp`] by [`build`].
#[derive(Clone, Debug)]
pub struct Spec {
    /// Number of states.
    pub n: usize,
    /// Number of costs.
    pub k: usize,
    /// Goal flag per state (the last state is always a goal).
    pub goal: Vec<bool>,
    /// Per state, per choice: (action index, successors (target, weight), costs).
    pub choices: Vec<Vec<ChoiceSpec>>,
    /// Label indices per state.
    pub labels: Vec<Vec<usize>>,
    /// Initial-state flags (at least one).
    pub initial: Vec<bool>,
}

/// A strategy for random specs: 2..30 states, 1..4 choices, 1..4 successors, 0..3 costs, random labels.
pub fn spec() -> impl Strategy<Value = Spec> {
    (2usize..30, 0usize..=3).prop_flat_map(|(n, k)| {
        let choice = (
            0..ACTION_POOL.len(),
            prop::collection::vec((0..n, 0.01f64..10.0), 1..=4),
            prop::collection::vec(prop_oneof![Just(0.0), 0.0f64..10.0], k),
        );
        (
            Just(n),
            Just(k),
            prop::collection::vec(prop::bool::weighted(0.2), n),
            prop::collection::vec(prop::collection::vec(choice, 1..=4), n),
            prop::collection::vec(prop::collection::vec(0..LABEL_POOL.len(), 0..=3), n),
            prop::collection::vec(prop::bool::weighted(0.3), n),
        )
            .prop_map(|(n, k, mut goal, choices, labels, mut initial)| {
                goal[n - 1] = true;
                if !initial.iter().any(|&b| b) {
                    initial[0] = true;
                }
                Spec { n, k, goal, choices, labels, initial }
            })
    })
}

/// Builds the model of a spec. Every transient state's first choice also moves to the next state, so the last
/// state (a goal) is reachable from everywhere; weights are normalised into probabilities.
pub fn build(spec: &Spec) -> Lcmdp {
    let mut b = LcmdpBuilder::new(spec.n, &COST_POOL[..spec.k]);
    for s in 0..spec.n {
        for (i, (a, succ, costs)) in spec.choices[s].iter().enumerate() {
            let mut succ: Vec<(StateId, f64)> = succ.iter().map(|&(t, w)| (StateId::new(t), w)).collect();
            if i == 0 && s + 1 < spec.n {
                succ.push((StateId::new(s + 1), 1.0));
            }
            let total: f64 = succ.iter().map(|&(_, w)| w).sum();
            for e in &mut succ {
                e.1 /= total;
            }
            b.add_choice(StateId::new(s), ACTION_POOL[*a], &succ, costs);
        }
        if spec.goal[s] {
            b.set_goal(StateId::new(s));
        }
        for &l in &spec.labels[s] {
            b.add_label(StateId::new(s), LABEL_POOL[l]);
        }
    }
    let init: Vec<usize> = (0..spec.n).filter(|&s| spec.initial[s]).collect();
    let p = 1.0 / init.len() as f64;
    b.set_initial(&init.iter().map(|&s| (StateId::new(s), p)).collect::<Vec<_>>());
    b.build().expect("random specs are valid by construction")
}
