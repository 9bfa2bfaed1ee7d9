//! Random valid models for the DRN tests, from the shared generator [`testkit::random_model`] (shared by the
//! test binaries that `mod common;` this file).

use lcmdp::Lcmdp;
use testkit::{CostSpec, Goals, Initial, LabelMode, ModelOptions};

/// Label names drawn for random models: region letters, a quoted one, and the two reserved DRN labels.
pub(crate) const LABEL_POOL: [&str; 7] = ["A", "B", "C", "my label", "init", "goal", "x_1"];
/// Action names drawn for random models (single tokens, so they survive a round trip unchanged).
pub(crate) const ACTION_POOL: [&str; 5] = ["up", "down", "0", "1", "__NOLABEL__"];
/// Cost names drawn for random models.
pub(crate) const COST_POOL: [&str; 3] = ["length", "risk", "energy"];

/// A random valid model: 2..30 states (about 20% goals), 1..=4 choices of 1..=4 successors with weights in
/// [0.01, 10], 0..=3 costs (the number drawn from the seed) in [0, 10] and half of them exactly 0, 0..=3
/// labels per state from [`LABEL_POOL`], actions from [`ACTION_POOL`], and 1..=8 initial states (goals too)
/// with the uniform probabilities a DRN `init` label expresses.
pub(crate) fn model(seed: u64) -> Lcmdp {
    let k = (seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 62) as usize;
    let options = ModelOptions {
        states: 2..=29,
        goals: Goals::Random(0.2),
        choices: 1..=4,
        successors: 1..=4,
        weights: 0.01..=10.0,
        goal_share: 0.05..=0.5,
        costs: COST_POOL[..k].iter().map(|&name| CostSpec::new(name, 0.0..=10.0).with_zero(0.5)).collect(),
        labels: LabelMode::Pool { names: LABEL_POOL.map(String::from).to_vec(), max: 3 },
        actions: ACTION_POOL.map(String::from).to_vec(),
        initial: Initial { states: 1..=8, on_goals: true, uniform: true },
        ..ModelOptions::default()
    };
    testkit::random_model(seed, &options)
}
