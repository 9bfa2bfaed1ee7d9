//! The seeded generator of random absorbing labeled models.

use std::ops::RangeInclusive;

use lcmdp::{Lcmdp, LcmdpBuilder, StateId};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// One named cost of the generated choices.
#[derive(Clone, Debug, PartialEq)]
pub struct CostSpec {
    /// The cost's name.
    pub name: String,
    /// Values are drawn uniformly from this range (a one-point range gives a constant cost).
    pub range: RangeInclusive<f64>,
    /// Probability that a choice's value is exactly 0 instead.
    pub zero: f64,
    /// When positive, values are rounded to the nearest multiple of `step` (then kept inside `range`).
    pub step: f64,
}

impl CostSpec {
    /// A cost `name` uniform in `range`, never forced to 0, not rounded.
    pub fn new(name: &str, range: RangeInclusive<f64>) -> Self {
        CostSpec { name: name.to_string(), range, zero: 0.0, step: 0.0 }
    }

    /// The same cost, exactly 0 with probability `p`.
    pub fn with_zero(self, p: f64) -> Self {
        CostSpec { zero: p, ..self }
    }

    /// The same cost, rounded to multiples of `step`.
    pub fn with_step(self, step: f64) -> Self {
        CostSpec { step, ..self }
    }

    fn draw(&self, rng: &mut Pcg64Mcg) -> f64 {
        if self.zero > 0.0 && rng.random_bool(self.zero) {
            return 0.0;
        }
        let v = uniform(rng, &self.range);
        if self.step > 0.0 {
            ((v / self.step).round() * self.step).clamp(*self.range.start(), *self.range.end())
        } else {
            v
        }
    }
}

/// Where the goal states are.
#[derive(Clone, Debug, PartialEq)]
pub enum Goals {
    /// Every state is a goal with this probability, independently; there is always at least one goal and at
    /// least one transient state.
    Random(f64),
    /// The last `k` states are the goals, `k` drawn from the range (at least 1, at most `n - 1`).
    Last(RangeInclusive<usize>),
}

/// How the states are labelled.
#[derive(Clone, Debug, PartialEq)]
pub enum LabelMode {
    /// No labels.
    None,
    /// One region letter `A`..`D` per state, goals included; states 0..4 carry a random permutation of the four
    /// letters, so every letter occurs (a spec over ABCD always parses). Needs at least 4 states.
    Regions,
    /// Each state gets 0..=`max` labels drawn (with repetition) from `names`.
    Pool {
        /// The label names to draw from.
        names: Vec<String>,
        /// The most labels a state gets.
        max: usize,
    },
}

/// How the initial distribution is drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct Initial {
    /// Number of distinct initial states, drawn from this range (and capped by the states available). The
    /// first one is always a transient state that is not a trap; the others are any states but traps.
    pub states: RangeInclusive<usize>,
    /// Whether initial states after the first may be goal states.
    pub on_goals: bool,
    /// Uniform probabilities `1 / k` (what a DRN `init` label expresses); otherwise random weights.
    pub uniform: bool,
}

/// What [`random_model`] varies. [`ModelOptions::default`] is a small model with 4..=9 states, about 30%
/// goals, 1..=3 choices of 1..=4 random successors, costs `risk` in [0, 3] and `length` in [0.5, 1.5],
/// region letters, and one or two initial states with random weights.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelOptions {
    /// Number of states, drawn uniformly from this range.
    pub states: RangeInclusive<usize>,
    /// Where the goals are.
    pub goals: Goals,
    /// Probability that a transient state is a trap: its only choice (action `loop`) stays put, so no goal is
    /// reachable from it. Initial states are never traps.
    pub traps: f64,
    /// Number of choices of every other transient state.
    pub choices: RangeInclusive<usize>,
    /// Number of random successors of a choice (at least 1; repeated targets are merged by the builder).
    pub successors: RangeInclusive<usize>,
    /// Weight of a random successor before normalisation.
    pub weights: RangeInclusive<f64>,
    /// Probability that a random successor's weight is exactly 0 (the transition stays in the model with
    /// probability 0). A choice whose random weights are all 0 keeps a positive probability somewhere.
    pub zero_probability: f64,
    /// When positive, a random successor of `s` is, with probability [`ModelOptions::local_share`], one of
    /// the next `local_window` states `s, s + 1, ..` (modulo the number of states): long, overlapping
    /// breadth-first layers. Otherwise successors are uniform over all states.
    pub local_window: usize,
    /// See [`ModelOptions::local_window`].
    pub local_share: f64,
    /// The FIRST choice of every transient state that is not a trap also moves to a random goal, with a
    /// probability drawn from this range (its other successors share the rest). So a goal is reachable in
    /// one step from every such state, and a policy that gives every first choice a positive weight is proper
    /// (when there are no traps). Must lie in (0, 1].
    pub goal_share: RangeInclusive<f64>,
    /// The costs, in this order (may be empty).
    pub costs: Vec<CostSpec>,
    /// The labelling.
    pub labels: LabelMode,
    /// Action names drawn at random for the choices; empty: the `i`-th choice of a state is `a<i>`.
    pub actions: Vec<String>,
    /// The initial distribution.
    pub initial: Initial,
}

impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions {
            states: 4..=9,
            goals: Goals::Random(0.3),
            traps: 0.0,
            choices: 1..=3,
            successors: 1..=4,
            weights: 0.05..=1.0,
            zero_probability: 0.0,
            local_window: 0,
            local_share: 0.0,
            goal_share: 1.0 / 3.0..=0.9,
            costs: vec![CostSpec::new("risk", 0.0..=3.0), CostSpec::new("length", 0.5..=1.5)],
            labels: LabelMode::Regions,
            actions: Vec::new(),
            initial: Initial { states: 1..=2, on_goals: true, uniform: false },
        }
    }
}

/// A uniform draw from `range`, which may be a single point.
fn uniform(rng: &mut Pcg64Mcg, range: &RangeInclusive<f64>) -> f64 {
    let (lo, hi) = (*range.start(), *range.end());
    if lo >= hi { lo } else { rng.random_range(lo..=hi) }
}

/// `k` distinct elements of `pool` in random order (a partial Fisher-Yates shuffle).
fn pick_distinct(rng: &mut Pcg64Mcg, mut pool: Vec<usize>, k: usize) -> Vec<usize> {
    let k = k.min(pool.len());
    for i in 0..k {
        let j = rng.random_range(i..pool.len());
        pool.swap(i, j);
    }
    pool.truncate(k);
    pool
}

/// A random absorbing labeled model drawn from `seed` as `options` say; the same seed and options give the
/// same model on every platform.
///
/// The model is always valid ([`LcmdpBuilder::build`] checks it): every transient state that is not a trap
/// reaches a goal in one step through its first choice (see [`ModelOptions::goal_share`]), the initial states
/// are no traps, and every choice's probabilities are normalised to sum to 1.
///
/// # Panics
/// On inconsistent options: fewer than 2 states, `successors` or `choices` starting at 0, a `goal_share`
/// outside (0, 1], [`LabelMode::Regions`] with fewer than 4 states, or an empty label pool with `max > 0`.
pub fn random_model(seed: u64, options: &ModelOptions) -> Lcmdp {
    let o = options;
    assert!(*o.states.start() >= 2, "a model needs a goal and a transient state");
    assert!(*o.choices.start() >= 1 && *o.successors.start() >= 1, "choices and successors start at 1");
    assert!(*o.goal_share.start() > 0.0 && *o.goal_share.end() <= 1.0, "goal_share must lie in (0, 1]");
    assert!(*o.initial.states.start() >= 1, "at least one initial state");
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let n = rng.random_range(o.states.clone());

    let mut goal = vec![false; n];
    match &o.goals {
        Goals::Random(p) => {
            goal.iter_mut().for_each(|g| *g = rng.random_bool(*p));
            let g = rng.random_range(0..n);
            if !goal.iter().any(|&x| x) {
                goal[g] = true;
            }
            if goal.iter().all(|&x| x) {
                goal[(g + 1) % n] = false;
            }
        }
        Goals::Last(k) => {
            let k = rng.random_range(k.clone()).clamp(1, n - 1);
            goal[n - k..].iter_mut().for_each(|g| *g = true);
        }
    }
    let mut trap: Vec<bool> = (0..n).map(|s| !goal[s] && o.traps > 0.0 && rng.random_bool(o.traps)).collect();
    if (0..n).all(|s| goal[s] || trap[s]) {
        let s = (0..n).find(|&s| trap[s]).expect("some state is transient");
        trap[s] = false;
    }
    let goals: Vec<usize> = (0..n).filter(|&s| goal[s]).collect();

    let names: Vec<&str> = o.costs.iter().map(|c| c.name.as_str()).collect();
    let mut b = LcmdpBuilder::new(n, &names);
    let mut succ: Vec<(StateId, f64)> = Vec::new();
    let mut costs = vec![0.0; o.costs.len()];
    for s in 0..n {
        let sid = StateId::new(s);
        if goal[s] {
            b.set_goal(sid);
            continue;
        }
        if trap[s] {
            costs.iter_mut().zip(&o.costs).for_each(|(v, c)| *v = c.draw(&mut rng));
            b.add_choice(sid, "loop", &[(sid, 1.0)], &costs);
            continue;
        }
        for a in 0..rng.random_range(o.choices.clone()) {
            succ.clear();
            for _ in 0..rng.random_range(o.successors.clone()) {
                let t = if o.local_window > 0 && rng.random_bool(o.local_share) {
                    (s + rng.random_range(0..o.local_window)) % n
                } else {
                    rng.random_range(0..n)
                };
                let w = if o.zero_probability > 0.0 && rng.random_bool(o.zero_probability) {
                    0.0
                } else {
                    uniform(&mut rng, &o.weights)
                };
                succ.push((StateId::new(t), w));
            }
            let total: f64 = succ.iter().map(|&(_, w)| w).sum();
            if a == 0 {
                // The goal-ward transition of the first choice: share g, the random successors share 1 - g.
                let g = if total > 0.0 { uniform(&mut rng, &o.goal_share) } else { 1.0 };
                let scale = if total > 0.0 { (1.0 - g) / total } else { 0.0 };
                succ.iter_mut().for_each(|(_, w)| *w *= scale);
                succ.push((StateId::new(goals[rng.random_range(0..goals.len())]), g));
            } else {
                if total <= 0.0 {
                    succ[0].1 = 1.0;
                }
                let total: f64 = succ.iter().map(|&(_, w)| w).sum();
                succ.iter_mut().for_each(|(_, w)| *w /= total);
            }
            costs.iter_mut().zip(&o.costs).for_each(|(v, c)| *v = c.draw(&mut rng));
            let action = if o.actions.is_empty() {
                format!("a{a}")
            } else {
                o.actions[rng.random_range(0..o.actions.len())].clone()
            };
            b.add_choice(sid, &action, &succ, &costs);
        }
    }

    match &o.labels {
        LabelMode::None => {}
        LabelMode::Regions => {
            assert!(n >= 4, "region labels need at least 4 states");
            let letters = ["A", "B", "C", "D"];
            let perm = pick_distinct(&mut rng, (0..4).collect(), 4);
            for s in 0..n {
                let l = if s < 4 { letters[perm[s]] } else { letters[rng.random_range(0..4)] };
                b.add_label(StateId::new(s), l);
            }
        }
        LabelMode::Pool { names, max } => {
            assert!(*max == 0 || !names.is_empty(), "an empty label pool");
            for s in 0..n {
                for _ in 0..rng.random_range(0..=*max) {
                    b.add_label(StateId::new(s), &names[rng.random_range(0..names.len())]);
                }
            }
        }
    }

    let start: Vec<usize> = (0..n).filter(|&s| !goal[s] && !trap[s]).collect();
    let first = start[rng.random_range(0..start.len())];
    let others: Vec<usize> = (0..n).filter(|&s| s != first && !trap[s] && (o.initial.on_goals || !goal[s])).collect();
    let k = rng.random_range(o.initial.states.clone());
    let mut init = vec![first];
    init.extend(pick_distinct(&mut rng, others, k - 1));
    let weights: Vec<f64> = if o.initial.uniform {
        vec![1.0 / init.len() as f64; init.len()]
    } else {
        let w: Vec<f64> = init.iter().map(|_| rng.random_range(0.1..1.0)).collect();
        let total: f64 = w.iter().sum();
        w.iter().map(|x| x / total).collect()
    };
    let initial: Vec<(StateId, f64)> = init.iter().zip(weights).map(|(&s, w)| (StateId::new(s), w)).collect();
    b.set_initial(&initial);
    b.build().expect("random models are valid by construction")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every option set used in the workspace's tests gives valid models with the promised shape.
    #[test]
    fn models_are_valid_and_shaped_as_asked() {
        let traps = ModelOptions {
            states: 30..=60,
            goals: Goals::Random(0.05),
            traps: 0.1,
            zero_probability: 0.2,
            local_window: 5,
            local_share: 0.8,
            labels: LabelMode::None,
            initial: Initial { states: 1..=3, on_goals: false, uniform: true },
            ..ModelOptions::default()
        };
        let last = ModelOptions { goals: Goals::Last(2..=2), labels: LabelMode::None, ..ModelOptions::default() };
        for seed in 0..300 {
            for o in [&ModelOptions::default(), &traps, &last] {
                let m = random_model(seed, o);
                assert!(o.states.contains(&m.num_states()));
                let can = m.can_reach_goal();
                for (s, &reaches) in can.iter().enumerate() {
                    // Traps are the only states without a way to a goal.
                    let trap = || m.action_name(lcmdp::ChoiceId::new(m.choice_range(StateId::new(s)).start)) == "loop";
                    assert!(reaches || trap(), "seed {seed}: state {s} cannot reach a goal");
                }
                assert!(m.initial().iter().all(|&(s, _)| can[s.as_usize()]));
            }
            let m = random_model(seed, &last);
            let n = m.num_states();
            assert!(m.is_goal(StateId::new(n - 1)) && m.is_goal(StateId::new(n - 2)) && !m.is_goal(StateId::new(0)));
            let m = random_model(seed, &ModelOptions::default());
            let mut letters = m.labels().region_letters().unwrap();
            letters.sort_unstable();
            assert_eq!(letters, b"ABCD");
        }
    }
}
