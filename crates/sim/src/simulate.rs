//! Seeded, parallel Monte Carlo simulation on the original model with the DFAs run as monitors.

use std::time::Instant;

use lcmdp::{ChoiceId, Lcmdp, Policy, StateId};
use product::Product;
use rand::Rng;
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::eval::check_policy;
use crate::stats::{Moments, Proportion, Summary};
use crate::{Error, ProductMismatch};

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
    /// Per spec, then per budget counter of the product ([`Product::targets`]): trajectories that ended in a
    /// goal state with that spec's DFA accepting the label word (and its budget counter within budget), or
    /// with that counter's cost within its budget.
    pub satisfied: Vec<usize>,
    /// Trajectories stopped at the step cap.
    pub truncated: usize,
    /// Trajectories that reached a (model state, DFA states) pair absent from the product.
    pub off_policy: usize,
    /// Per cost of the original model (in its order): the total cost of a trajectory.
    pub costs: Vec<Summary>,
    /// Number of steps of a trajectory.
    pub steps: Summary,
    /// Per entry of `satisfied`: `satisfied / trajectories` with its Wilson interval.
    pub satisfaction: Vec<Proportion>,
    /// State sequences `s_0 .. s_T` (original-model states) of the first `keep_paths` trajectories.
    pub paths: Vec<Vec<StateId>>,
    /// Per cost of the original model (in its order): the total cost of each trajectory, in trajectory order
    /// (`totals[k][i]` is what trajectory `i` had accumulated of cost `k` when it stopped), for the first
    /// `min(trajectories, MAX_TOTALS)` trajectories only, so that huge runs keep bounded memory
    /// ([`MAX_TOTALS`] = 100 000 trajectories, 800 kB per cost). The same whatever the number of threads.
    pub totals: Vec<Vec<f64>>,
    /// Steps simulated in all.
    pub total_steps: u64,
    /// Wall time of the run.
    pub seconds: f64,
    /// `total_steps / seconds`.
    pub steps_per_second: f64,
}

/// The per-trajectory totals of [`SimResult::totals`] are kept for the first this many trajectories.
pub const MAX_TOTALS: usize = 100_000;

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
/// of `seed ^ index * golden`. Every simulation of the planner seeds its trajectories this way (seeding
/// `Pcg64Mcg::seed_from_u64` with nearby seeds instead gives measurably correlated streams).
pub fn trajectory_rng(seed: u64, index: u64) -> Pcg64Mcg {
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
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
    goal: &'a [bool],
    /// Costs row-major: `costs[c * num_costs + k]`.
    costs: Vec<f64>,
    num_costs: usize,
    initial_states: Vec<StateId>,
    initial_probs: Vec<f64>,
    max_steps: usize,
    /// What `satisfied` counts: [`Product::targets`].
    targets: Vec<&'a [bool]>,
}

/// One trajectory in flight: its generator, model state, DFA states, accumulated costs and steps.
struct Lane {
    /// Index of the trajectory.
    traj: usize,
    rng: Pcg64Mcg,
    s: StateId,
    steps: usize,
    qs: Vec<u32>,
    cost: Vec<f64>,
    path: Option<Vec<StateId>>,
}

/// Trajectories a thread advances in turn, one step each: their steps are independent, so the processor
/// overlaps their memory accesses (a large product's step is bound by cache misses). Each has its own generator,
/// so the interleaving does not change any draw.
const LANES: usize = 16;

impl Sim<'_> {
    /// Starts trajectory `traj` in `lane`: draws `s_0` and reads its label.
    fn begin(&self, lane: &mut Lane, traj: usize, seed: u64, keep_paths: usize) {
        lane.traj = traj;
        lane.rng = trajectory_rng(seed, traj as u64);
        lane.cost.iter_mut().for_each(|c| *c = 0.0);
        lane.steps = 0;
        lane.s = self.initial_states[sample_row(&self.initial_probs, &mut lane.rng)];
        self.product.start_memory(lane.s, &mut lane.qs);
        lane.path = (traj < keep_paths).then(|| vec![lane.s]);
    }

    /// Ends the trajectory of `lane` if it is over (off the product, in a goal, at the cap), else takes one step.
    #[inline]
    fn step(&self, lane: &mut Lane) -> Option<End> {
        let s = lane.s;
        let Some(x) = self.product.lookup_raw(s, &lane.qs) else {
            return Some(End::OffPolicy);
        };
        if self.goal[s.as_usize()] {
            return Some(End::Goal(x));
        }
        if lane.steps >= self.max_steps {
            return Some(End::Truncated);
        }
        let (choices, probs) = self.policy.distribution(x);
        let c = choices[sample_row(probs, &mut lane.rng)];
        let mc: ChoiceId = self.product.model_choice(x, c);
        let row = &self.costs[mc.as_usize() * self.num_costs..(mc.as_usize() + 1) * self.num_costs];
        for (acc, &v) in lane.cost.iter_mut().zip(row) {
            *acc += v;
        }
        let (ts, ps) = self.model.successors(mc);
        let next = StateId::from_u32(ts[sample_row(ps, &mut lane.rng)]);
        self.product.step_memory(&mut lane.qs, mc, next);
        lane.s = next;
        lane.steps += 1;
        if let Some(p) = lane.path.as_mut() {
            p.push(next);
        }
        None
    }

    /// Runs trajectories `range` (up to [`LANES`] at a time, interleaved step by step) and returns their block
    /// statistics, accumulated in trajectory order.
    fn run_block(&self, range: std::ops::Range<usize>, config: &SimConfig, num_targets: usize) -> Block {
        let num_costs = self.num_costs;
        let len = range.len();
        let mut ends = vec![End::Truncated; len];
        let mut steps = vec![0usize; len];
        let mut costs = vec![0.0; len * num_costs];
        let mut paths: Vec<Option<Vec<StateId>>> = (0..len).map(|_| None).collect();
        let mut lanes: Vec<Lane> = Vec::with_capacity(LANES);
        let mut next = range.start;
        while lanes.len() < LANES && next < range.end {
            let mut lane = Lane {
                traj: next,
                rng: trajectory_rng(0, 0),
                s: StateId::new(0),
                steps: 0,
                qs: vec![0; self.product.memory_width()],
                cost: vec![0.0; num_costs],
                path: None,
            };
            self.begin(&mut lane, next, config.seed, config.keep_paths);
            lanes.push(lane);
            next += 1;
        }
        while !lanes.is_empty() {
            let mut li = 0;
            while li < lanes.len() {
                let lane = &mut lanes[li];
                let Some(end) = self.step(lane) else {
                    li += 1;
                    continue;
                };
                let slot = lane.traj - range.start;
                ends[slot] = end;
                steps[slot] = lane.steps;
                costs[slot * num_costs..(slot + 1) * num_costs].copy_from_slice(&lane.cost);
                paths[slot] = lane.path.take();
                if next < range.end {
                    self.begin(lane, next, config.seed, config.keep_paths);
                    next += 1;
                    li += 1;
                } else {
                    lanes.swap_remove(li);
                }
            }
        }
        let mut block = Block {
            costs: vec![Moments::default(); num_costs],
            steps: Moments::default(),
            goal_reached: 0,
            satisfied: vec![0; num_targets],
            truncated: 0,
            off_policy: 0,
            total_steps: 0,
            paths: Vec::new(),
            totals: vec![Vec::new(); num_costs],
        };
        let kept = MAX_TOTALS.saturating_sub(range.start).min(len);
        for slot in 0..len {
            match ends[slot] {
                End::Goal(x) => {
                    block.goal_reached += 1;
                    for (sat, target) in block.satisfied.iter_mut().zip(&self.targets) {
                        *sat += usize::from(target[x.as_usize()]);
                    }
                }
                End::Truncated => block.truncated += 1,
                End::OffPolicy => block.off_policy += 1,
            }
            for (m, &c) in block.costs.iter_mut().zip(&costs[slot * num_costs..(slot + 1) * num_costs]) {
                m.push(c);
            }
            block.steps.push(steps[slot] as f64);
            block.total_steps += steps[slot] as u64;
            if let Some(p) = paths[slot].take() {
                block.paths.push(p);
            }
            if slot < kept {
                for (t, &c) in block.totals.iter_mut().zip(&costs[slot * num_costs..(slot + 1) * num_costs]) {
                    t.push(c);
                }
            }
        }
        block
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
    /// Per cost: the totals of the block's first trajectories below [`MAX_TOTALS`], in trajectory order.
    totals: Vec<Vec<f64>>,
}

/// Checks that `product` was built from `model` and that `policy` is a policy on the product.
fn check_inputs(model: &Lcmdp, product: &Product, policy: &Policy) -> Result<(), Error> {
    let pm = product.model();
    check_policy(pm, policy)?;
    if pm.labels().symbols().len() != model.labels().symbols().len() {
        return Err(ProductMismatch::SymbolCount {
            product: pm.labels().symbols().len(),
            model: model.labels().symbols().len(),
        }
        .into());
    }
    let n = model.num_states();
    for xid in pm.states() {
        let s = product.origin(xid);
        if s.as_usize() >= n {
            return Err(ProductMismatch::OriginOutside { product_state: xid, model_state: s, num_states: n }.into());
        }
        if pm.is_goal(xid) != model.is_goal(s) {
            return Err(ProductMismatch::GoalDisagrees { product_state: xid, model_state: s }.into());
        }
        let (a, b) = (pm.choice_range(xid).len(), model.choice_range(s).len());
        if a != b {
            return Err(ProductMismatch::ChoiceCount {
                product_state: xid,
                model_state: s,
                product_choices: a,
                model_choices: b,
            }
            .into());
        }
    }
    for s in model.states() {
        for c in model.choices(s) {
            if model.successors(c).0.is_empty() {
                return Err(Error::EmptyRow { state: s.as_u32(), choice: c.as_u32() });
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
/// number of threads. Within a block a thread advances up to 16 trajectories in turn, one step each, so that
/// the cache misses of their independent steps overlap on large products; since every trajectory draws from its
/// own generator this changes no draw. The step loop does not allocate (except to record a kept path).
///
/// # Errors
/// [`Error::Config`] for zero trajectories; [`Error::ProductMismatch`] if `product` was not built from
/// `model`; the policy errors of [`crate::evaluate`] if `policy` does not fit `product.model()`.
pub fn simulate(model: &Lcmdp, product: &Product, policy: &Policy, config: &SimConfig) -> Result<SimResult, Error> {
    let start = Instant::now();
    if config.trajectories == 0 {
        return Err(Error::Config { field: "trajectories", value: "0".into(), expected: "at least 1" });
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
        goal: model.goal_mask(),
        costs,
        num_costs,
        initial_states: model.initial().iter().map(|&(s, _)| s).collect(),
        initial_probs: model.initial().iter().map(|&(_, p)| p).collect(),
        max_steps: config.max_steps,
        targets: product.targets(),
    };
    if sim.initial_states.is_empty() {
        return Err(ProductMismatch::NoInitial.into());
    }
    let k = sim.targets.len();
    let n_traj = config.trajectories;
    let blocks: Vec<Block> = (0..n_traj.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| sim.run_block(b * BLOCK..((b + 1) * BLOCK).min(n_traj), config, k))
        .collect();

    let mut cost_m = vec![Moments::default(); num_costs];
    let mut steps_m = Moments::default();
    let (mut goal_reached, mut truncated, mut off_policy, mut total_steps) = (0, 0, 0, 0u64);
    let mut satisfied = vec![0usize; k];
    let mut paths = Vec::new();
    let mut totals: Vec<Vec<f64>> = vec![Vec::with_capacity(n_traj.min(MAX_TOTALS)); num_costs];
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
        for (a, b) in totals.iter_mut().zip(block.totals) {
            a.extend(b);
        }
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
        totals,
        total_steps,
        seconds,
        steps_per_second: if seconds > 0.0 { total_steps as f64 / seconds } else { f64::INFINITY },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::{grid, paper_product};

    /// The simulator before interleaving: one trajectory at a time, start to end, written out plainly.
    /// Returns, per trajectory, (end, steps, costs, path).
    fn one_at_a_time(
        model: &Lcmdp,
        product: &Product,
        policy: &Policy,
        config: &SimConfig,
    ) -> Vec<(End, usize, Vec<f64>, Vec<StateId>)> {
        let symbol = model.labels().state_symbols();
        let initial_probs: Vec<f64> = model.initial().iter().map(|&(_, p)| p).collect();
        (0..config.trajectories)
            .map(|i| {
                let mut rng = trajectory_rng(config.seed, i as u64);
                let mut s = model.initial()[sample_row(&initial_probs, &mut rng)].0;
                let mut qs = vec![0u32; product.memory_width()];
                product.start_dfa_states(symbol[s.as_usize()], &mut qs);
                let mut cost = vec![0.0; model.cost_names().len()];
                let mut path = vec![s];
                let mut steps = 0;
                let end = loop {
                    let Some(x) = product.lookup_raw(s, &qs) else { break End::OffPolicy };
                    if model.is_goal(s) {
                        break End::Goal(x);
                    }
                    if steps >= config.max_steps {
                        break End::Truncated;
                    }
                    let (choices, probs) = policy.distribution(x);
                    let mc = product.model_choice(x, choices[sample_row(probs, &mut rng)]);
                    for (k, c) in cost.iter_mut().enumerate() {
                        *c += model.cost(mc, lcmdp::CostId::new(k));
                    }
                    let (ts, ps) = model.successors(mc);
                    s = StateId::from_u32(ts[sample_row(ps, &mut rng)]);
                    product.advance(&mut qs, symbol[s.as_usize()]);
                    path.push(s);
                    steps += 1;
                };
                (end, steps, cost, path)
            })
            .collect()
    }

    #[test]
    fn interleaved_lanes_draw_exactly_what_one_trajectory_at_a_time_draws() {
        // 600 trajectories (more than two blocks, lanes refilled many times, lengths varying) with a step cap
        // that truncates some: every statistic must be bitwise that of the plain sequential loop.
        let m = grid(9, 7);
        let (_, p) = paper_product(&m);
        let pi = crate::tests::random_policy(p.model(), 5);
        let cfg = SimConfig { trajectories: 600, seed: 21, max_steps: 60, keep_paths: 300 };
        let got = simulate(&m, &p, &pi, &cfg).unwrap();
        let want = one_at_a_time(&m, &p, &pi, &cfg);
        // Moments per block of BLOCK trajectories, merged in block order, as the simulator does.
        let mut cost_m = vec![Moments::default(); 2];
        let mut steps_m = Moments::default();
        let (mut block_cost, mut block_steps) = (cost_m.clone(), steps_m);
        let (mut goal, mut truncated, mut sat) = (0, 0, 0);
        for (i, (end, steps, cost, _)) in want.iter().enumerate() {
            if i % BLOCK == 0 && i > 0 {
                cost_m.iter_mut().zip(&block_cost).for_each(|(a, b)| a.merge(b));
                steps_m.merge(&block_steps);
                (block_cost, block_steps) = (vec![Moments::default(); 2], Moments::default());
            }
            match end {
                End::Goal(x) => {
                    goal += 1;
                    sat += usize::from(p.accepting(0)[x.as_usize()]);
                }
                End::Truncated => truncated += 1,
                End::OffPolicy => {}
            }
            block_cost.iter_mut().zip(cost).for_each(|(mo, &c)| mo.push(c));
            block_steps.push(*steps as f64);
        }
        cost_m.iter_mut().zip(&block_cost).for_each(|(a, b)| a.merge(b));
        steps_m.merge(&block_steps);
        assert!(truncated > 0 && goal > 0, "the cap should truncate some runs: {truncated} of 600");
        assert_eq!((got.goal_reached, got.truncated, got.satisfied[0]), (goal, truncated, sat));
        assert_eq!(got.total_steps, want.iter().map(|w| w.1 as u64).sum::<u64>());
        assert_eq!(got.costs, cost_m.iter().map(Moments::summary).collect::<Vec<_>>());
        assert_eq!(got.steps, steps_m.summary());
        let want_paths: Vec<Vec<StateId>> = want.iter().take(300).map(|w| w.3.clone()).collect();
        assert_eq!(got.paths, want_paths);
        // Per-trajectory totals, in trajectory order, bitwise.
        for k in 0..2 {
            let want_k: Vec<u64> = want.iter().map(|w| w.2[k].to_bits()).collect();
            assert_eq!(got.totals[k].iter().map(|t| t.to_bits()).collect::<Vec<_>>(), want_k, "cost {k}");
        }
    }

    #[test]
    fn totals_are_the_same_on_any_number_of_threads_and_capped() {
        let m = grid(8, 8);
        let (_, p) = paper_product(&m);
        let pi = crate::tests::random_policy(p.model(), 43);
        let cfg = SimConfig { trajectories: 1001, seed: 99, max_steps: 1000, keep_paths: 0 };
        let run = |threads: usize, cfg: &SimConfig| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| simulate(&m, &p, &pi, cfg).unwrap())
        };
        let bits = |r: &SimResult| -> Vec<Vec<u64>> {
            r.totals.iter().map(|t| t.iter().map(|v| v.to_bits()).collect()).collect()
        };
        let (one, three) = (run(1, &cfg), run(3, &cfg));
        assert_eq!(one.totals.len(), 2);
        assert!(one.totals.iter().all(|t| t.len() == 1001));
        assert_eq!(bits(&one), bits(&three));
        // Their mean is the summary's mean (up to the summation order).
        let mean = one.totals[0].iter().sum::<f64>() / 1001.0;
        assert!((mean - one.costs[0].mean).abs() <= 1e-9 * mean.abs().max(1.0), "{mean} vs {}", one.costs[0].mean);
        // Beyond the cap only the first MAX_TOTALS are kept, the same first ones.
        let big = SimConfig { trajectories: MAX_TOTALS + 300, max_steps: 3, ..cfg };
        let r = run(2, &big);
        assert!(r.totals.iter().all(|t| t.len() == MAX_TOTALS));
        let small = run(1, &SimConfig { trajectories: 1001, ..big });
        assert_eq!(
            bits(&small),
            r.totals.iter().map(|t| t[..1001].iter().map(|v| v.to_bits()).collect::<Vec<_>>()).collect::<Vec<_>>()
        );
    }
}
