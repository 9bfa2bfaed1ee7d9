//! The pricing problem: the unconstrained stochastic shortest-path problem `min E[sum_k w_k C_k] - sum_j u_j P_j`
//! on the problem's SSP, solved by Gauss-Seidel value iteration with a certified value, and the certified
//! Lagrangian lower bound on the optimum that it gives at any prices ([`lagrangian_bound`], which both methods
//! report). The decomposition's column generation prices its columns here.

use crate::index::LpIndex;
use crate::ssp::Ssp;
use crate::{LpProblem, LpSettings};

/// The SSP of a problem with its reach targets, and the state of the pricing solves (warm start, work done).
pub(crate) struct Pricer {
    pub(crate) ssp: Ssp,
    /// Per reach bound, per goal slot: is it a target.
    pub(crate) acc: Vec<Vec<bool>>,
    /// Values of the last pricing solve (warm start), if its costs were all positive.
    pub(crate) warm: Option<Vec<f64>>,
    /// Sweeps spent in value iteration (and, by the decomposition, in occupation measures).
    pub(crate) sweeps: usize,
    /// The most sweeps of one value iteration.
    pub(crate) max_sweeps: usize,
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
        Pricer { ssp, acc, warm: None, sweeps: 0, max_sweeps }
    }

    /// Solves the unconstrained SSP `min E[sum_k cost_w[k] C_k] - sum_j reach_w[j] P_j`.
    pub(crate) fn price(&mut self, cost_w: &[f64], reach_w: &[f64], tol: f64) -> Priced {
        let n = self.ssp.n;
        let cc = self.ssp.combined_cost(cost_w);
        let mut v = vec![0.0; self.ssp.slots()];
        let warm = self.warm.take();
        for g in 0..self.ssp.goals.len() {
            v[n + g] = -(0..self.acc.len()).map(|j| if self.acc[j][g] { reach_w[j] } else { 0.0 }).sum::<f64>();
        }
        let low = v[n..].iter().copied().fold(0.0f64, f64::min);
        let high = v[n..].iter().copied().fold(0.0f64, f64::max);
        // With every choice costing something the SSP has one fixed point: start from the last solve's values,
        // or far above (value iteration from above converges geometrically, while from below it climbs through
        // cycles by about `kappa` per sweep); the certificate does not need the iterate to be feasible. With
        // zero-cost choices start below the fixed point, where value iteration climbs monotonically and every
        // iterate is dual feasible.
        let monotone = !Ssp::positive_costs(&cc);
        match (&warm, monotone) {
            (Some(w), false) => v[..n].copy_from_slice(&w[..n]),
            (None, false) => {
                let max_cost = cc.iter().copied().fold(0.0f64, f64::max);
                let top = high + max_cost * 10.0 * (n as f64).max(1.0);
                v[..n].iter_mut().for_each(|x| *x = top);
            }
            _ => v[..n].iter_mut().for_each(|x| *x = low),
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
        self.warm = (!monotone).then_some(v);
        Priced { pick: ssp.to_model(&pick), certified, values: self.warm.clone().unwrap_or_default() }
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
