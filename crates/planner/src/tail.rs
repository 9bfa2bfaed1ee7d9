//! The tail of a bounded cost under a policy (issue 25): the probability that its total exceeds its bound and
//! a few quantiles, exactly from the distribution of the total on a budget counter over the product where the
//! cost is integer-valued and that counter product is small enough, else from the simulation's totals.

use std::collections::BTreeMap;

use lcmdp::{ChoiceId, CostId, Policy, StateId};
use product::{BudgetCounter, Product, ProductMode};

/// The quantile levels a tail reports.
pub const LEVELS: [f64; 4] = [0.5, 0.9, 0.95, 0.99];

/// The largest counter product (states) built for an exact tail; above it the tail comes from the simulation.
pub const MAX_TAIL_STATES: u64 = 4_000_000;

/// The exact distribution of the total of `cost` under `policy` (a policy on `product.model()`), up to
/// `budget` units: entry `v` is the probability that the total is exactly `v`, for `v` in `0..=budget` (the
/// rest of the mass is above the budget). `None` when the cost is not integer-valued on some choice, or the
/// counter product would have more than [`MAX_TAIL_STATES`] states (estimated before it is built, from the
/// product's states times the budget's values) or fails to build or evaluate.
pub fn exact_distribution(product: &Product, policy: &Policy, cost: CostId, budget: u32) -> Option<Vec<f64>> {
    let pm = product.model();
    if (pm.num_states() as u64).saturating_mul(u64::from(budget) + 2) > MAX_TAIL_STATES {
        return None;
    }
    let mut units = Vec::with_capacity(pm.num_choices());
    for c in 0..pm.num_choices() {
        let v = pm.cost(ChoiceId::new(c), cost);
        let r = v.round();
        if (v - r).abs() > 1e-9 * r.abs().max(1.0) || r < 0.0 {
            return None;
        }
        units.push(if r > f64::from(budget) + 1.0 { budget + 1 } else { r as u32 });
    }
    let cp =
        Product::build_with_counters(pm, &[], &[BudgetCounter::new(units, budget)], ProductMode::Reachable).ok()?;
    let cm = cp.model();
    // The same choice distribution in every counter value of a product state.
    let lists: Vec<Vec<(ChoiceId, f64)>> = (0..cm.num_states())
        .map(|y| {
            let y = StateId::new(y);
            if cm.is_goal(y) {
                return Vec::new();
            }
            let x = cp.origin(y);
            let (x0, y0) = (pm.choice_range(x).start, cm.choice_range(y).start);
            policy.entries(x).map(|(c, p)| (ChoiceId::new(y0 + (c.as_usize() - x0)), p)).collect()
        })
        .collect();
    let lifted = Policy::from_lists(cm, &lists).ok()?;
    let e = sim::evaluate(cm, &lifted, &[]).ok()?;
    let mut dist = vec![0.0; budget as usize + 1];
    for y in 0..cm.num_states() {
        let yid = StateId::new(y);
        let v = cp.counter_value(yid, 0);
        if cm.is_goal(yid) && v <= budget {
            dist[v as usize] += e.state_occupation[y];
        }
    }
    Some(dist)
}

/// The tail of one bounded cost (report.json's `tails.<name>`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TailReport {
    /// The cost.
    pub cost: String,
    /// The bound: an expectation bound's `max` or a chance bound's budget.
    pub bound: f64,
    /// The exact probability, under the returned policy, that the total exceeds the bound; `null` where it was
    /// not computed (a cost that is not integer-valued, or a counter product above `MAX_TAIL_STATES` states). For
    /// a chance bound whose counter is exact it is the complement of the bound's exact probability, whatever
    /// the size.
    pub exceeds: Option<f64>,
    /// Per level (`0.5`, `0.9`, `0.95`, `0.99`): the exact quantile of the total; `null` above twice the bound
    /// (the counter's range) or where the exact distribution was not computed.
    pub quantiles: BTreeMap<String, Option<f64>>,
    /// The fraction of simulated runs whose total exceeds the bound, with Wilson's 95% interval; `null` without
    /// a simulation.
    pub simulated_exceeds: Option<SimulatedFraction>,
    /// Per level: the simulated runs' quantile of the total; absent without a simulation.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub simulated_quantiles: BTreeMap<String, f64>,
}

/// A fraction of the simulated runs.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulatedFraction {
    /// The fraction.
    pub fraction: f64,
    /// Wilson's 95% interval.
    pub ci95: [f64; 2],
}

/// The tail of `cost` (named `name` in the model) against `bound` under `policy`: exact on a counter up to
/// twice the bound where [`exact_distribution`] applies, and from the simulation's `totals` (of that cost)
/// when given.
pub fn tail(
    product: &Product,
    policy: &Policy,
    cost: CostId,
    name: &str,
    bound: f64,
    totals: Option<&[f64]>,
) -> TailReport {
    let range = (2.0 * bound.max(0.0)).floor();
    let dist = if bound.is_finite() && bound >= 0.0 && range <= 1e6 {
        exact_distribution(product, policy, cost, range as u32)
    } else {
        None
    };
    let key = |l: f64| format!("{l}");
    let exceeds = dist.as_ref().map(|d| {
        let within: f64 = d[..=(bound.max(0.0).floor() as usize).min(d.len() - 1)].iter().sum();
        (1.0 - within).max(0.0)
    });
    let quantiles = LEVELS.iter().map(|&l| (key(l), dist.as_ref().and_then(|d| quantile(d, l)))).collect();
    let (simulated_exceeds, simulated_quantiles) = match totals {
        Some(t) if !t.is_empty() => {
            let over = t.iter().filter(|&&x| x > bound + 1e-9 * bound.abs().max(1.0)).count();
            let p = sim::Proportion::wilson(over, t.len());
            let mut sorted = t.to_vec();
            sorted.sort_by(f64::total_cmp);
            let q = LEVELS.iter().filter_map(|&l| sample_quantile(&sorted, l).map(|v| (key(l), v))).collect();
            (Some(SimulatedFraction { fraction: p.p, ci95: p.ci95 }), q)
        }
        _ => (None, BTreeMap::new()),
    };
    TailReport { cost: name.to_string(), bound, exceeds, quantiles, simulated_exceeds, simulated_quantiles }
}

/// The smallest `v` with `P(total <= v) >= level` from an exact distribution up to its budget (`None` when the
/// quantile lies above it).
pub fn quantile(dist: &[f64], level: f64) -> Option<f64> {
    let mut acc = 0.0;
    for (v, &p) in dist.iter().enumerate() {
        acc += p;
        if acc >= level - 1e-12 {
            return Some(v as f64);
        }
    }
    None
}

/// The empirical quantile (the smallest total with at least `level` of the totals at or below it).
pub fn sample_quantile(sorted: &[f64], level: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((level * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    Some(sorted[i])
}
