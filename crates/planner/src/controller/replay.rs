//! Replay: a policy or plans file evaluated exactly on the experiment's product and run step by step, with no solve.

use std::path::Path;

use lcmdp::{Lcmdp, StateId};
use rand::Rng;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::file::{CounterMachine, SpecMachine};
use super::run::{Controller, Loaded, MixtureController, load};
use crate::Error;

/// What a replay measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplayReport {
    /// The policy file's model hash.
    pub model_hash: String,
    /// Rules in the file (of all plans, for a plans file).
    pub rules: u64,
    /// The controller evaluated exactly on the product of the experiment's model with the file's DFAs.
    pub evaluation: crate::report::EvaluationReport,
    /// Per chance bound of the experiment (by name): its counter and the exact probability that its cost stays
    /// within its budget; absent without chance bounds.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub chance: std::collections::BTreeMap<String, ReplayChance>,
    /// The controller run step by step on the model (its own seeded loop, not `sim`); `null` with no
    /// trajectories.
    pub simulation: Option<ReplaySimulation>,
}

/// A chance bound as replayed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplayChance {
    /// The name of the file's budget counter that counts its cost (the key of [`ReplaySimulation::within`]).
    pub counter: String,
    /// The exact probability that the cost's total at the goal is within the budget.
    pub exact: f64,
}

/// The controller's own simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplaySimulation {
    /// Trajectories run.
    pub trajectories: u64,
    /// The seed.
    pub seed: u64,
    /// Trajectories stopped at the step cap.
    pub truncated: u64,
    /// Trajectories that reached a state with no rule before a goal.
    pub off_policy: u64,
    /// Per cost name: mean total with its 95% interval.
    pub costs: std::collections::BTreeMap<String, crate::report::MeanReport>,
    /// Per spec name: how often it held.
    pub specs: std::collections::BTreeMap<String, crate::report::SatisfactionReport>,
    /// Per budget counter of the file (by its name, `length<=150`): how often the trajectory reached a goal
    /// within the budget; absent without counters.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub within: std::collections::BTreeMap<String, crate::report::SatisfactionReport>,
}

/// Runs `trajectories` trajectories of `controller` on `model`, each with its own generator
/// ([`sim::trajectory_rng`] of `seed` and its index; one thread, so the result is the same everywhere).
pub fn simulate(
    model: &Lcmdp,
    controller: &Controller,
    trajectories: usize,
    seed: u64,
    max_steps: usize,
) -> ReplaySimulation {
    let memory = (controller.specs(), controller.counters());
    simulate_with(model, memory, &|_| controller, trajectories, seed, max_steps)
}

/// Like [`simulate`], with a mixture of plans: each trajectory first draws its plan.
pub fn simulate_mixture(
    model: &Lcmdp,
    mixture: &MixtureController,
    trajectories: usize,
    seed: u64,
    max_steps: usize,
) -> ReplaySimulation {
    let memory = (mixture.specs(), mixture.counters());
    simulate_with(model, memory, &|rng| mixture.draw(rng), trajectories, seed, max_steps)
}

type Pick<'c> = dyn Fn(&mut rand_pcg::Pcg64Mcg) -> &'c Controller + 'c;

fn simulate_with<'c>(
    model: &Lcmdp,
    (specs, counters): (&[SpecMachine], &[CounterMachine]),
    pick: &Pick<'c>,
    trajectories: usize,
    seed: u64,
    max_steps: usize,
) -> ReplaySimulation {
    let nk = model.cost_names().len();
    let nspec = specs.len();
    let mut totals: Vec<Vec<f64>> = vec![Vec::with_capacity(trajectories.min(1 << 20)); nk];
    let mut satisfied = vec![0usize; nspec];
    let mut within = vec![0usize; counters.len()];
    let (mut truncated, mut off_policy) = (0u64, 0u64);
    for t in 0..trajectories {
        let mut rng = sim::trajectory_rng(seed, t as u64);
        let controller = pick(&mut rng);
        let draw = |rng: &mut rand_pcg::Pcg64Mcg, items: &mut dyn Iterator<Item = (usize, f64)>| -> usize {
            let u: f64 = rng.random();
            let mut acc = 0.0;
            let mut last = 0;
            for (i, p) in items {
                acc += p;
                last = i;
                if u < acc {
                    return i;
                }
            }
            last
        };
        let init = model.initial();
        let mut state = init[draw(&mut rng, &mut init.iter().map(|&(_, p)| p).enumerate())].0;
        let mut memory = controller.start(state);
        let mut cost = vec![0.0; nk];
        let mut steps = 0;
        loop {
            if model.is_goal(state) {
                for (j, k) in satisfied.iter_mut().enumerate() {
                    *k += usize::from(controller.accepting(&memory, j));
                }
                for (i, k) in within.iter_mut().enumerate() {
                    *k += usize::from(controller.within(&memory, i));
                }
                break;
            }
            if steps >= max_steps {
                truncated += 1;
                break;
            }
            let Some(action) = controller.act(state, &memory, &mut rng) else {
                off_policy += 1;
                break;
            };
            for (k, c) in cost.iter_mut().enumerate() {
                *c += model.cost(action.choice, lcmdp::CostId::new(k));
            }
            let (ts, ps) = model.successors(action.choice);
            let k = draw(&mut rng, &mut ps.iter().copied().enumerate());
            state = StateId::new(ts[k] as usize);
            controller.observe(action.choice, state, &mut memory);
            steps += 1;
        }
        for (v, c) in totals.iter_mut().zip(cost) {
            v.push(c);
        }
    }
    let n = trajectories.max(1);
    let two = trajectories >= 2;
    let costs = model
        .cost_names()
        .iter()
        .zip(&totals)
        .map(|(name, v)| {
            let s = sim::Summary::from_samples(v);
            let mean = crate::report::MeanReport {
                mean: s.mean,
                std_dev: two.then_some(s.std_dev),
                ci95: two.then_some(s.ci95),
            };
            (name.clone(), mean)
        })
        .collect();
    let share = |k: usize| {
        let p = sim::Proportion::wilson(k, n);
        crate::report::SatisfactionReport { satisfied: k as u64, probability: p.p, ci95: p.ci95 }
    };
    let specs = specs.iter().zip(&satisfied).map(|(s, &k)| (s.name.clone(), share(k))).collect();
    let within = counters.iter().zip(&within).map(|(c, &k)| (c.name.clone(), share(k))).collect();
    ReplaySimulation { trajectories: trajectories as u64, seed, truncated, off_policy, costs, specs, within }
}

/// Replays the policy file `policy` on the experiment's model without solving anything: builds the model,
/// loads and checks the controller against it ([`load`]), builds the DFAs and the reachable product (checking
/// that the DFAs are the file's), evaluates the controller exactly, and runs `trajectories` trajectories of it
/// step by step (`exp.simulation.seed`, `max_steps`). The spec names of the report are the experiment's.
///
/// # Errors
/// Bad input of the experiment; a policy file that is malformed or does not fit it, or whose policy is
/// improper (it never reaches a goal from some state it reaches), naming the file and the field; a failed
/// evaluation ([`Error::Internal`]).
pub fn replay(exp: &crate::Experiment, policy: &Path, trajectories: usize) -> Result<ReplayReport, Error> {
    if trajectories > crate::experiment::MAX_TRAJECTORIES {
        return Err(Error::Field {
            file: exp.file_name(),
            field: "trajectories".into(),
            message: format!("{trajectories} is more than the limit of {}", crate::experiment::MAX_TRAJECTORIES),
        });
    }
    let mut p = crate::Pipeline::new();
    let m = p.model(exp)?;
    // The controller first: its rules are compact once checked, before the product takes its memory.
    let loaded = load(policy, &m.model)?;
    let task = p.resolve(exp, &m)?;
    let product = p.product(&m, &task, product::ProductMode::Reachable)?;
    let names: Vec<&str> = task.specs().iter().map(|s| s.name()).collect();
    let (seed, max_steps) = (exp.simulation.seed, exp.simulation.max_steps);
    let (evaluation, mut simulation, hash, rules) = match &loaded {
        Loaded::Policy(controller) => {
            let e = controller.evaluate(&product, &task)?;
            let sim = (trajectories > 0).then(|| simulate(&m.model, controller, trajectories, seed, max_steps));
            (e, sim, controller.model().hash.clone(), controller.num_rules() as u64)
        }
        Loaded::Plans(mixture) => {
            // The mixture's exact values: the weighted sum of each plan's.
            let mut total: Option<sim::Evaluation> = None;
            for (w, c) in mixture.plans() {
                let e = c.evaluate(&product, &task)?;
                match &mut total {
                    None => {
                        let mut first = e;
                        first.costs.iter_mut().for_each(|v| *v *= w);
                        first.reach_probabilities.iter_mut().for_each(|v| *v *= w);
                        first.absorption_probability *= w;
                        total = Some(first);
                    }
                    Some(t) => {
                        t.costs.iter_mut().zip(&e.costs).for_each(|(a, b)| *a += w * b);
                        t.reach_probabilities.iter_mut().zip(&e.reach_probabilities).for_each(|(a, b)| *a += w * b);
                        t.absorption_probability += w * e.absorption_probability;
                        let bounds = t.error_bounds.costs.iter_mut().zip(&e.error_bounds.costs);
                        bounds.for_each(|(a, b)| *a = a.max(*b));
                    }
                }
            }
            let e = total.ok_or_else(|| Error::Field {
                file: policy.display().to_string(),
                field: "plans".into(),
                message: "no plan".into(),
            })?;
            let sim = (trajectories > 0).then(|| simulate_mixture(&m.model, mixture, trajectories, seed, max_steps));
            let rules = mixture.plans().map(|(_, c)| c.num_rules() as u64).sum();
            (e, sim, mixture.plans[0].model().hash.clone(), rules)
        }
    };
    // The simulation's specs under the experiment's names (the DFAs are the experiment's, checked above).
    if let Some(s) = &mut simulation {
        let by_file = std::mem::take(&mut s.specs);
        let file_names: Vec<String> = match &loaded {
            Loaded::Policy(c) => c.specs().iter().map(|s| s.name.clone()).collect(),
            Loaded::Plans(m) => m.specs().iter().map(|s| s.name.clone()).collect(),
        };
        let mut by_file = by_file;
        for (ours, theirs) in names.iter().zip(&file_names) {
            if let Some(v) = by_file.remove(theirs) {
                s.specs.insert((*ours).to_string(), v);
            }
        }
    }
    let chance = task
        .chance()
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let counter = super::file::counter_name(&task.counters()[c.counter]);
            (c.name.clone(), ReplayChance { counter, exact: evaluation.reach_probabilities[task.chance_target(i)] })
        })
        .collect();
    Ok(ReplayReport {
        model_hash: hash,
        rules,
        chance,
        evaluation: crate::report::EvaluationReport::new(&evaluation, m.model.cost_names(), &names),
        simulation,
    })
}
