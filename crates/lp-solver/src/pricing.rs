//! The pricing problem: the unconstrained stochastic shortest-path problem `min E[sum_k w_k C_k] - sum_j u_j P_j`
//! on the problem's SSP, solved by Gauss-Seidel value iteration with a certified value, and the certified
//! Lagrangian lower bound on the optimum that it gives at any prices ([`lagrangian_bound`], which both methods
//! report). The decomposition's column generation prices its columns here.

use crate::index::LpIndex;
use crate::ssp::Ssp;
use crate::{LpProblem, LpSettings, PlanValues};

/// The SSP of a problem with its reach targets, and the state of the pricing solves (warm start, work done).
pub(crate) struct Pricer {
    pub(crate) ssp: Ssp,
    /// Per reach bound, per goal slot: is it a target.
    pub(crate) acc: Vec<Vec<bool>>,
    /// The last pricing solve (warm start), if its costs were all positive.
    pub(crate) warm: Option<WarmValues>,
    /// Sweeps spent in value iteration (and, by the decomposition, in occupation measures).
    pub(crate) sweeps: usize,
    /// The most sweeps of one value iteration.
    pub(crate) max_sweeps: usize,
    /// The occupation measure of the last column (the next column's starting point).
    pub(crate) last_occupation: Option<Vec<f64>>,
}

/// The values of a pricing solve with every cost positive, and what they were computed for.
pub(crate) struct WarmValues {
    /// Every slot's value.
    pub(crate) v: Vec<f64>,
    /// The cost weights of that solve.
    cost_w: Vec<f64>,
    /// The smallest terminal value of that solve (at most 0).
    low: f64,
}

impl WarmValues {
    /// Follows [`Ssp::permuted`] with `order`: new transient slot `k` takes the value of old slot `order[k]`.
    pub(crate) fn renumber(&mut self, order: &[u32]) {
        let moved: Vec<f64> = order.iter().map(|&i| self.v[i as usize]).collect();
        self.v[..moved.len()].copy_from_slice(&moved);
    }
}

/// One pricing solve: the greedy proper policy and the certified value of the Lagrangian's inner minimum.
pub(crate) struct Priced {
    /// The greedy policy, as model choices per model state (`u32::MAX` outside the solve).
    pub(crate) pick: Vec<u32>,
    /// The values of the solve (all slots; empty when the costs had zeros).
    pub(crate) values: Vec<f64>,
    /// `sum beta w` for a value vector `w` feasible for the dual constraints (a certified lower bound on
    /// `min_pi E[pricing cost]`), `-inf` when none was found.
    pub(crate) certified: f64,
}

impl Pricer {
    /// The pricer of `problem` on its LP `index`.
    pub(crate) fn new(problem: &LpProblem<'_>, index: &LpIndex, max_sweeps: usize) -> Pricer {
        let ssp = Ssp::new(problem.model, index);
        let acc = problem.reach.iter().map(|r| ssp.goals.iter().map(|&g| r.target[g as usize]).collect()).collect();
        Pricer { ssp, acc, warm: None, sweeps: 0, max_sweeps, last_occupation: None }
    }

    /// Renumbers the transient slots (see [`Ssp::permuted`]: new slot `k` is old slot `order[k]`), with the
    /// warm-start values and the last occupation measure.
    ///
    /// In block mode the order is first sorted by component ([`Ssp::block_sorted`]), so the SSP stays in it.
    pub(crate) fn renumber(&mut self, order: &[u32]) {
        let order = &self.ssp.block_sorted(order)[..];
        let (ssp, _) = self.ssp.permuted(order);
        self.ssp = ssp;
        if let Some(w) = self.warm.as_mut() {
            w.renumber(order);
        }
        if let Some(x) = self.last_occupation.as_mut() {
            *x = order.iter().map(|&i| x[i as usize]).collect();
        }
    }

    /// Makes the next solve, at the cost weights `cost_w` and zero terminal values, start from the transient
    /// values `v` (capped at the cold start's top) instead of a warm or cold start: a guess of an upper bound on
    /// its fixed point. A start below the fixed point somewhere makes the solve slower, not wrong.
    pub(crate) fn start_from(&mut self, cost_w: &[f64], mut v: Vec<f64>) {
        v.resize(self.ssp.slots(), 0.0);
        self.warm = Some(WarmValues { v, cost_w: cost_w.to_vec(), low: 0.0 });
    }

    /// The expected costs and reach probabilities of the deterministic policy `pick` (local choices) from its
    /// occupation measure `x`.
    pub(crate) fn plan_values(&self, pick: &[u32], x: &[f64]) -> PlanValues {
        let values = self.ssp.values(pick, x);
        let reach_probabilities = self
            .acc
            .iter()
            .map(|a| a.iter().zip(&values.goal_mass).filter(|(t, _)| **t).map(|(_, m)| m).sum())
            .collect();
        PlanValues { costs: values.costs, reach_probabilities }
    }

    /// Sets the goal slots of `v` to their terminal values at the reach weights: minus the weights of the reach
    /// targets each goal is in.
    pub(crate) fn set_terminal(&self, reach_w: &[f64], v: &mut [f64]) {
        let n = self.ssp.n;
        for g in 0..self.ssp.goals.len() {
            v[n + g] = -(0..self.acc.len()).map(|j| if self.acc[j][g] { reach_w[j] } else { 0.0 }).sum::<f64>();
        }
    }

    /// Solves the unconstrained SSP `min E[sum_k cost_w[k] C_k] - sum_j reach_w[j] P_j`.
    pub(crate) fn price(&mut self, cost_w: &[f64], reach_w: &[f64], tol: f64) -> Priced {
        let n = self.ssp.n;
        let cc = self.ssp.combined_cost(cost_w);
        let mut v = vec![0.0; self.ssp.slots()];
        let warm = self.warm.take();
        self.set_terminal(reach_w, &mut v);
        let low = v[n..].iter().copied().fold(0.0f64, f64::min);
        let high = v[n..].iter().copied().fold(0.0f64, f64::max);
        // With every choice costing something the SSP has one fixed point: start above it, from the last solve's
        // values raised by what the new costs and terminal values can add (see [`warm_start`]), or far above
        // (value iteration from above converges geometrically, while from below it climbs through cycles by
        // about `kappa` per sweep); the certificate does not need the iterate to be feasible. With zero-cost
        // choices start below the fixed point, where value iteration climbs monotonically and every iterate is
        // dual feasible.
        let monotone = !Ssp::positive_costs(&cc);
        if monotone {
            v[..n].iter_mut().for_each(|x| *x = low);
        } else {
            let max_cost = cc.iter().copied().fold(0.0f64, f64::max);

            let top = high + max_cost * 10.0 * (n as f64).max(1.0);
            match &warm {
                Some(w) => warm_start(&self.ssp, w, &cc, &mut v, top),
                None => v[..n].iter_mut().for_each(|x| *x = top),
            }
        }
        let max_sweeps = self.max_sweeps;
        // Zero-cost end components would stall the iteration from below: collapse them.
        let ssp = &self.ssp;
        let mecs = if monotone { ssp.zero_cost_mecs(&cc) } else { None };
        let done = ssp.value_iteration(&cc, &mut v, tol, max_sweeps, mecs.as_ref());
        self.sweeps += done.unwrap_or(max_sweeps);
        let ssp = &self.ssp;
        let pick = ssp.greedy_proper(&cc, &v, 1e-9, max_sweeps);
        let certified = match ssp.dual_feasible_value(&cc, &v) {
            Some(x) => x,
            // Zero-cost choices: the monotone iterate is dual feasible in exact arithmetic.
            None if monotone => ssp.initial_value(&v),
            None => f64::NEG_INFINITY,
        };
        let values = if monotone { Vec::new() } else { v.clone() };
        self.warm = (!monotone).then(|| WarmValues { v, cost_w: cost_w.to_vec(), low });
        Priced { pick: ssp.to_model(&pick), certified, values }
    }
}

/// Sets the transient slots of `v` (whose terminal slots hold the new terminal values) to the values `w` of an
/// earlier solve raised to about an upper bound on the new fixed point, capped at `top`.
///
/// For the earlier solve's optimal policy, its new expected cost is at most `r` times its old one, with `r` the
/// largest ratio of new to old pricing cost over the choices (both positive), and its old expected cost is at
/// most `w - low_old` (its terminal value is at least the smallest old one). Its new terminal part exceeds the old
/// one by at most the largest increase `up` of a terminal value (it is absorbed with probability at most 1).
/// Hence `w + (r - 1)^+ (w - low_old) + up` bounds the new optimum from above where `w` is the old fixed point.
/// Started from the last values unraised, a solve whose prices fell climbs from below, which takes more sweeps
/// (docs/benchmarks.md); and only a start from above lets the seeds and phase 2 be warm-started too.
pub(crate) fn warm_start(ssp: &Ssp, w: &WarmValues, cc: &[f64], v: &mut [f64], top: f64) {
    let n = ssp.n;
    let old = ssp.combined_cost(&w.cost_w);
    let r = cc.iter().zip(&old).map(|(a, b)| a / b).fold(1.0f64, f64::max);
    let up = (n..n + ssp.goals.len()).map(|g| v[g] - w.v[g]).fold(0.0f64, f64::max);
    for (x, &old) in v[..n].iter_mut().zip(&w.v) {
        *x = (old + (r - 1.0) * (old - w.low) + up).min(top);
    }
}

/// The certified Lagrangian lower bound of `problem` at the prices `lambda` (cost bounds) and `mu` (reach
/// bounds): `min_pi E[C_obj + sum lambda (C - B)] - sum mu (P - P_l)` from a dual-feasible value vector, with
/// negative prices taken as 0. For answers that come from another solver (the LP). Returns the bound (NaN if
/// the flow constraints are infeasible) and the sweeps spent.
pub(crate) fn lagrangian_bound(
    problem: &LpProblem<'_>,
    index: &LpIndex,
    lambda: &[f64],
    mu: &[f64],
    settings: &LpSettings,
) -> (f64, usize) {
    let mut pricer = Pricer::new(problem, index, settings.max_sweeps);
    if pricer.ssp.stuck_initial > 0.0 {
        return (f64::NAN, 0);
    }
    let mut cost_w = vec![0.0; problem.model.cost_names().len()];
    cost_w[problem.objective.as_usize()] = 1.0;
    let mut constant = 0.0;
    for (b, &l) in problem.bounds.iter().zip(lambda) {
        cost_w[b.cost.as_usize()] += l.max(0.0);
        constant -= l.max(0.0) * b.max;
    }
    for (r, &m) in problem.reach.iter().zip(mu) {
        constant += m.max(0.0) * r.min_probability;
    }
    let reach_w: Vec<f64> = mu.iter().map(|m| m.max(0.0)).collect();
    let priced = pricer.price(&cost_w, &reach_w, 1e-16);
    (priced.certified + constant, pricer.sweeps)
}
