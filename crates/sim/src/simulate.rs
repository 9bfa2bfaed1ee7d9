//! Seeded, parallel Monte Carlo simulation on the original model with the DFAs run as monitors.

use std::time::Instant;

use lcmdp::{ChoiceId, Lcmdp, Policy, StateId, SymbolId};
use product::Product;
use rand::Rng;
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::Error;
use crate::eval::check_policy;
use crate::stats::{Moments, Proportion, Summary};

/// Settings of a simulation run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SimConfig {
    /// Number of trajectories (at least 1). Default 1000, the paper's count.
    pub trajectories: usize,
    /// Master seed; trajectory `i` uses a generator seeded from `(seed, i)`, so results do not depend on the
    /// number of threads. Default 0.
    pub seed: u64,
    /// Step cap: a trajectory still running after this many steps is stopped and counted as truncated.
    /// Default 1_000_000.
    pub max_steps: usize,
    /// Keep the state sequence of the first `keep_paths` trajectories (for pictures). Default 0.
    pub keep_paths: usize,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig { trajectories: 1000, seed: 0, max_steps: 1_000_000, keep_paths: 0 }
    }
}

/// The outcome of a simulation run.
///
/// Every trajectory ends in exactly one way: in a goal state (`goal_reached`), at the step cap (`truncated`) or
/// by leaving the product (`off_policy`: the pair (model state, DFA states) has no product state, so the policy
/// has no action there). The cost and step summaries are over ALL trajectories, each with what it had
/// accumulated when it stopped; they are unbiased estimates of the exact values only when `truncated` and
/// `off_policy` are both 0.
#[derive(Clone, Debug)]
pub struct SimResult {
    /// Trajectories simulated.
    pub trajectories: usize,
    /// Trajectories that ended in a goal state.
    pub goal_reached: usize,
    /// Per spec: trajectories that ended in a goal state with that spec's DFA accepting the label word.
    pub satisfied: Vec<usize>,
    /// Trajectories stopped at the step cap.
    pub truncated: usize,
    /// Trajectories that reached a (model state, DFA states) pair absent from the product.
    pub off_policy: usize,
    /// Per cost of the original model (in its order): the total cost of a trajectory.
    pub costs: Vec<Summary>,
    /// Number of steps of a trajectory.
    pub steps: Summary,
    /// Per spec: `satisfied / trajectories` with its Wilson interval.
    pub satisfaction: Vec<Proportion>,
    /// State sequences `s_0 .. s_T` (original-model states) of the first `keep_paths` trajectories.
    pub paths: Vec<Vec<StateId>>,
    /// Steps simulated in all.
    pub total_steps: u64,
    /// Wall time of the run.
    pub seconds: f64,
    /// `total_steps / seconds`.
    pub steps_per_second: f64,
}

/// Trajectories per block. Blocks are the unit of parallel work; the statistics of a block are accumulated in
/// trajectory order and blocks are merged in block order, so the floating-point results are bitwise the same
/// whatever the number of threads.
const BLOCK: usize = 256;

/// SplitMix64's finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mixer.
#[inline]
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of trajectory `index` under master seed `seed`: 128 bits of state from two SplitMix64 outputs
/// of `seed ^ index * golden`.
fn trajectory_rng(seed: u64, index: u64) -> Pcg64Mcg {
    let base = seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let hi = splitmix64(base);
    let lo = splitmix64(hi ^ 0xD1B5_4A32_D192_ED03);
    Pcg64Mcg::new(((hi as u128) << 64) | lo as u128)
}

/// Samples an index from a small probability row: one uniform draw and a linear scan of the cumulative sums.
/// Rows of length one need no draw. If rounding leaves the draw above the total, the last positive entry wins.
#[inline]
fn sample_row(probs: &[f64], rng: &mut Pcg64Mcg) -> usize {
    if probs.len() == 1 {
        return 0;
    }
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (i, &p) in probs.iter().enumerate() {
        acc += p;
        if u < acc {
            return i;
        }
    }
    probs.iter().rposition(|&p| p > 0.0).unwrap_or(probs.len() - 1)
}

/// How a trajectory ended.
#[derive(Clone, Copy, PartialEq, Eq)]
enum End {
    /// In a goal state; the product state reached there.
    Goal(StateId),
    Truncated,
    OffPolicy,
}

/// Everything the step loop reads, prepared once.
struct Sim<'a> {
    model: &'a Lcmdp,
    product: &'a Product,
    policy: &'a Policy,
    symbol: &'a [SymbolId],
    goal: &'a [bool],
    /// Costs row-major: `costs[c * num_costs + k]`.
    costs: Vec<f64>,
    num_costs: usize,
    initial_states: Vec<StateId>,
    initial_probs: Vec<f64>,
    max_steps: usize,
}

impl Sim<'_> {
    /// Runs one trajectory; `qs` (one entry per spec) and `cost` (one per cost) are caller-owned buffers.
    #[inline]
    fn run(
        &self,
        rng: &mut Pcg64Mcg,
        qs: &mut [u32],
        cost: &mut [f64],
        mut path: Option<&mut Vec<StateId>>,
    ) -> (End, usize) {
        cost.iter_mut().for_each(|c| *c = 0.0);
        let mut s = self.initial_states[sample_row(&self.initial_probs, rng)];
        self.product.start_dfa_states(self.symbol[s.as_usize()], qs);
        if let Some(p) = path.as_deref_mut() {
            p.push(s);
        }
        let mut steps = 0usize;
        loop {
            let Some(x) = self.product.lookup_raw(s, qs) else {
                return (End::OffPolicy, steps);
            };
            if self.goal[s.as_usize()] {
                return (End::Goal(x), steps);
            }
            if steps >= self.max_steps {
                return (End::Truncated, steps);
            }
            let (choices, probs) = self.policy.distribution(x);
            let c = choices[sample_row(probs, rng)];
            let mc: ChoiceId = self.product.model_choice(x, c);
            let row = &self.costs[mc.as_usize() * self.num_costs..(mc.as_usize() + 1) * self.num_costs];
            for (acc, &v) in cost.iter_mut().zip(row) {
                *acc += v;
            }
            let (ts, ps) = self.model.successors(mc);
            s = StateId(ts[sample_row(ps, rng)]);
            self.product.advance(qs, self.symbol[s.as_usize()]);
            steps += 1;
            if let Some(p) = path.as_deref_mut() {
                p.push(s);
            }
        }
    }
}

/// The statistics of one block of trajectories.
struct Block {
    costs: Vec<Moments>,
    steps: Moments,
    goal_reached: usize,
    satisfied: Vec<usize>,
    truncated: usize,
    off_policy: usize,
    total_steps: u64,
    paths: Vec<Vec<StateId>>,
}

/// Checks that `product` was built from `model` and that `policy` is a policy on the product.
fn check_inputs(model: &Lcmdp, product: &Product, policy: &Policy) -> Result<(), Error> {
    let pm = product.model();
    check_policy(pm, policy)?;
    if pm.labels().symbols().len() != model.labels().symbols().len() {
        return Err(Error::ProductMismatch(format!(
            "the product reads {} label symbols, the model has {}",
            pm.labels().symbols().len(),
            model.labels().symbols().len()
        )));
    }
    let n = model.num_states();
    for x in 0..pm.num_states() {
        let xid = StateId::new(x);
        let s = product.origin(xid);
        if s.as_usize() >= n {
            return Err(Error::ProductMismatch(format!(
                "product state {x} stands for model state {s}, but the model has {n} states"
            )));
        }
        if pm.is_goal(xid) != model.is_goal(s) {
            return Err(Error::ProductMismatch(format!(
                "product state {x} and model state {s} disagree on being a goal state"
            )));
        }
        let (a, b) = (pm.choice_range(xid).len(), model.choice_range(s).len());
        if a != b {
            return Err(Error::ProductMismatch(format!(
                "product state {x} has {a} choices, but its model state {s} has {b}"
            )));
        }
    }
    for s in 0..n {
        for c in model.choice_range(StateId::new(s)) {
            if model.successors(ChoiceId::new(c)).0.is_empty() {
                return Err(Error::EmptyRow { state: s as u32, choice: c as u32 });
            }
        }
    }
    Ok(())
}

/// Simulates `config.trajectories` trajectories of `policy` (a policy on `product.model()`) on the ORIGINAL
/// `model`, with every spec's DFA run as a monitor on the label word.
///
/// A trajectory starts at `s_0 ~ beta` (the model's initial distribution) with DFA states
/// `delta(q_init, L(s_0))`. While `s` is not a goal state, it looks up the product state `x = (s, qs)`,
/// samples a product choice `c ~ pi(.|x)`, maps it to the model choice it copies, samples `s'` from the
/// model's row of that choice, pays that choice's costs (of the original model) and advances the DFAs by
/// `L(s')`. It satisfies spec `j` iff it ends in a goal state whose product state is accepting for `j`, i.e.
/// iff DFA `j` accepts the whole label word `L(s_0) .. L(s_T)`. This checks the product construction end to
/// end against [`crate::evaluate`] on the product.
///
/// Trajectories run in parallel (rayon) in fixed blocks; trajectory `i` draws from its own generator
/// (Pcg64Mcg seeded from SplitMix64 of `seed ^ i * golden`), so a seed gives the same result whatever the
/// number of threads. The step loop does not allocate (except to record a kept path).
///
/// # Errors
/// [`Error::Config`] for zero trajectories; [`Error::ProductMismatch`] if `product` was not built from
/// `model`; the policy errors of [`crate::evaluate`] if `policy` does not fit `product.model()`.
pub fn simulate(model: &Lcmdp, product: &Product, policy: &Policy, config: &SimConfig) -> Result<SimResult, Error> {
    let start = Instant::now();
    if config.trajectories == 0 {
        return Err(Error::Config("trajectories is 0, expected at least 1".into()));
    }
    check_inputs(model, product, policy)?;
    let num_costs = model.cost_names().len();
    let mc = model.costs();
    let mut costs = vec![0.0; model.num_choices() * num_costs];
    for c in 0..model.num_choices() {
        for k in 0..num_costs {
            costs[c * num_costs + k] = mc[(c, k)];
        }
    }
    let sim = Sim {
        model,
        product,
        policy,
        symbol: model.labels().state_symbols(),
        goal: model.goal_mask(),
        costs,
        num_costs,
        initial_states: model.initial().iter().map(|&(s, _)| s).collect(),
        initial_probs: model.initial().iter().map(|&(_, p)| p).collect(),
        max_steps: config.max_steps,
    };
    if sim.initial_states.is_empty() {
        return Err(Error::ProductMismatch("the model has no initial state".into()));
    }
    let k = product.num_specs();
    let n_traj = config.trajectories;
    let blocks: Vec<Block> = (0..n_traj.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut block = Block {
                costs: vec![Moments::default(); num_costs],
                steps: Moments::default(),
                goal_reached: 0,
                satisfied: vec![0; k],
                truncated: 0,
                off_policy: 0,
                total_steps: 0,
                paths: Vec::new(),
            };
            let mut qs = vec![0u32; k];
            let mut cost = vec![0.0; num_costs];
            for i in b * BLOCK..((b + 1) * BLOCK).min(n_traj) {
                let mut rng = trajectory_rng(config.seed, i as u64);
                let mut path = (i < config.keep_paths).then(Vec::new);
                let (end, steps) = sim.run(&mut rng, &mut qs, &mut cost, path.as_mut());
                match end {
                    End::Goal(x) => {
                        block.goal_reached += 1;
                        for (j, sat) in block.satisfied.iter_mut().enumerate() {
                            *sat += usize::from(product.accepting(j)[x.as_usize()]);
                        }
                    }
                    End::Truncated => block.truncated += 1,
                    End::OffPolicy => block.off_policy += 1,
                }
                for (m, &c) in block.costs.iter_mut().zip(&cost) {
                    m.push(c);
                }
                block.steps.push(steps as f64);
                block.total_steps += steps as u64;
                if let Some(p) = path {
                    block.paths.push(p);
                }
            }
            block
        })
        .collect();

    let mut cost_m = vec![Moments::default(); num_costs];
    let mut steps_m = Moments::default();
    let (mut goal_reached, mut truncated, mut off_policy, mut total_steps) = (0, 0, 0, 0u64);
    let mut satisfied = vec![0usize; k];
    let mut paths = Vec::new();
    for block in blocks {
        for (a, b) in cost_m.iter_mut().zip(&block.costs) {
            a.merge(b);
        }
        steps_m.merge(&block.steps);
        goal_reached += block.goal_reached;
        truncated += block.truncated;
        off_policy += block.off_policy;
        total_steps += block.total_steps;
        for (a, b) in satisfied.iter_mut().zip(&block.satisfied) {
            *a += b;
        }
        paths.extend(block.paths);
    }
    let seconds = start.elapsed().as_secs_f64();
    Ok(SimResult {
        trajectories: n_traj,
        goal_reached,
        satisfaction: satisfied.iter().map(|&s| Proportion::wilson(s, n_traj)).collect(),
        satisfied,
        truncated,
        off_policy,
        costs: cost_m.iter().map(Moments::summary).collect(),
        steps: steps_m.summary(),
        paths,
        total_steps,
        seconds,
        steps_per_second: if seconds > 0.0 { total_steps as f64 / seconds } else { f64::INFINITY },
    })
}
