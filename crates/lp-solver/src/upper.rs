//! The certified upper bound of a maximisation: the dual side of the LP, checked for feasibility.
//!
//! For the LP `max sum rho C_obj` under the flow rows, the cost bounds `sum rho C_b <= B_b` and the reach bounds
//! `sum rho P(acc_j) + beta(acc_j) >= P_j`, weak duality says: for prices `lambda, mu >= 0` and any value vector
//! `v` over the LP's states with
//!
//! `v(x) >= C_obj(x,a) - sum_b lambda_b C_b(x,a) + sum_j mu_j P(acc_j | x,a) + sum_y P(y | x,a) v(y)`
//!
//! for every LP variable `(x, a)` (the sum over the LP's states `y`; mass sent elsewhere counts 0, as in the LP),
//! every feasible occupation measure has objective at most
//!
//! `sum_x beta(x) v(x) + sum_b lambda_b B_b + sum_j mu_j (beta(acc_j) - P_j)`.
//!
//! [`upper_bound`] starts from the interior point's dual values of the flow rows (an approximate fixed point
//! of those inequalities) and raises them by Gauss-Seidel sweeps `v(x) <- max(v(x), max_a [...])` until a whole
//! sweep changes nothing: then every inequality held against the final values, so `v` is dual feasible (up to
//! the rounding of the check itself, as the lower bound of a minimisation is). Where the sweeps do not settle
//! (a cycle whose reward is positive at the interior point's prices, however slightly), the cost prices are
//! raised by a relative 1e-9 and the sweeps tried once more; failing that there is no bound.

use lcmdp::{ChoiceId, Lcmdp, StateId};

use crate::LpProblem;
use crate::index::{LpIndex, NONE, initial_target_mass, target_probability};

/// Sweeps of one attempt at a dual-feasible value vector, at most.
pub(crate) const MAX_UPPER_SWEEPS: usize = 20_000;

/// Sweeps that lower a dual-feasible vector towards the fixed point, at most.
const TIGHTEN_SWEEPS: usize = 200;

/// One LP variable as the bound's sweeps read it: its reward at the prices, and its successors among the LP's
/// states (their flow rows) with their probabilities.
struct Column {
    reward: f64,
    succ: std::ops::Range<usize>,
}

/// The certified upper bound on a maximisation's optimum at the prices `lambda` (cost bounds) and `mu` (reach
/// bounds), negative prices taken as 0, from the flow rows' dual values `start` (one per row of `index`; NaN
/// entries start at 0). Returns the bound (`+inf` when no dual-feasible vector was found) and the sweeps
/// spent.
pub(crate) fn upper_bound(
    problem: &LpProblem<'_>,
    index: &LpIndex,
    lambda: &[f64],
    mu: &[f64],
    start: &[f64],
    max_sweeps: usize,
) -> (f64, usize) {
    let lambda: Vec<f64> = lambda.iter().map(|l| l.max(0.0)).collect();
    let mu: Vec<f64> = mu.iter().map(|m| m.max(0.0)).collect();
    let max_sweeps = max_sweeps.min(MAX_UPPER_SWEEPS);
    let (bound, sweeps) = attempt(problem, index, &lambda, &mu, start, max_sweeps);
    if bound.is_finite() {
        return (bound, sweeps);
    }
    // A cycle with a slightly positive reward at these prices (the interior point's prices are accurate to its
    // tolerance): make every bounded cost a little dearer. The bound grows by `sum 1e-7 lambda B`, well inside the
    // certificate's tolerance.
    let raised: Vec<f64> = lambda.iter().map(|l| l * (1.0 + 1e-7) + 1e-12).collect();
    let (bound, more) = attempt(problem, index, &raised, &mu, start, max_sweeps);
    (bound, sweeps + more)
}

fn attempt(
    problem: &LpProblem<'_>,
    index: &LpIndex,
    lambda: &[f64],
    mu: &[f64],
    start: &[f64],
    max_sweeps: usize,
) -> (f64, usize) {
    let model = problem.model;
    let nf = index.num_rows;
    let (columns, row_cols, succ) = columns(model, index, problem, lambda, mu);
    let mut v: Vec<f64> = (0..nf).map(|r| start.get(r).copied().filter(|x| x.is_finite()).unwrap_or(0.0)).collect();
    let mut sweeps = 0;
    let mut settled = false;
    // The largest raise of the last sweeps: a cycle with positive reward raises its values by the same amount
    // every two sweeps, a converging iteration by less and less.
    let (mut last_grow, mut steady) = (f64::INFINITY, 0usize);
    while sweeps < max_sweeps {
        sweeps += 1;
        let mut changed = false;
        let mut grow = 0.0f64;
        // Alternate the direction: values flow towards the initial states in one and away in the other.
        let forward = sweeps % 2 == 1;
        for k in 0..nf {
            let x = if forward { k } else { nf - 1 - k };
            let mut best = f64::NEG_INFINITY;
            for col in &columns[row_cols[x].clone()] {
                let q = col.reward + succ[col.succ.clone()].iter().map(|&(y, p)| p * v[y as usize]).sum::<f64>();
                best = best.max(q);
            }
            if best > v[x] {
                grow = grow.max(best - v[x]);
                v[x] = best;
                changed = true;
            }
        }
        if !changed {
            settled = true;
            break;
        }
        steady = if grow >= 0.9999 * last_grow { steady + 1 } else { 0 };
        last_grow = grow;
        if steady >= 100 {
            break;
        }
        if v.iter().any(|x| !x.is_finite()) {
            break;
        }
    }
    if !settled {
        return (f64::INFINITY, sweeps);
    }
    // `v` is dual feasible; where it started above the fixed point it is loose. Sweeps `v(x) <- (T v)(x)` lower
    // it towards the fixed point and keep it feasible: `T` is monotone, and so is its floating-point evaluation
    // (rounded sums and products of non-negative probabilities with values), so a value set to `(T v)(x)` stays
    // at least `(T v)(x)` when other values fall.
    let q = |v: &[f64], x: usize| {
        let mut best = f64::NEG_INFINITY;
        for col in &columns[row_cols[x].clone()] {
            best = best.max(col.reward + succ[col.succ.clone()].iter().map(|&(y, p)| p * v[y as usize]).sum::<f64>());
        }
        best
    };
    for _ in 0..TIGHTEN_SWEEPS {
        sweeps += 1;
        let mut shrink = 0.0f64;
        let mut scale = 1.0f64;
        for x in 0..nf {
            let best = q(&v, x);
            scale = scale.max(best.abs());
            if best < v[x] {
                shrink = shrink.max(v[x] - best);
                v[x] = best;
            }
        }
        if shrink <= 1e-15 * scale {
            break;
        }
    }
    // The check, once more, against the final values.
    sweeps += 1;
    if (0..nf).any(|x| q(&v, x) > v[x]) {
        return (f64::INFINITY, sweeps);
    }
    let mut bound = 0.0;
    for &(s, p) in model.initial() {
        let r = index.state_row[s.as_usize()];
        if r != NONE {
            bound += p * v[r as usize];
        }
    }
    for (b, l) in problem.bounds.iter().zip(lambda) {
        bound += l * b.max;
    }
    for (r, m) in problem.reach.iter().zip(mu) {
        bound += m * (initial_target_mass(model, r.target) - r.min_probability);
    }
    (bound, sweeps)
}

/// The columns of the LP at the prices, grouped by flow row: `(columns, row -> its columns, successor lists)`.
#[allow(clippy::type_complexity)]
fn columns(
    model: &Lcmdp,
    index: &LpIndex,
    problem: &LpProblem<'_>,
    lambda: &[f64],
    mu: &[f64],
) -> (Vec<Column>, Vec<std::ops::Range<usize>>, Vec<(u32, f64)>) {
    let mut columns = Vec::with_capacity(index.num_vars());
    let mut row_cols = Vec::with_capacity(index.num_rows);
    let mut succ: Vec<(u32, f64)> = Vec::new();
    for s in 0..model.num_states() {
        if index.state_row[s] == NONE {
            continue;
        }
        let first = columns.len();
        for c in model.choice_range(StateId::new(s)) {
            if index.choice_var[c] == NONE {
                continue;
            }
            let cid = ChoiceId::new(c);
            let mut reward = model.cost(cid, problem.objective);
            for (b, l) in problem.bounds.iter().zip(lambda) {
                reward -= l * model.cost(cid, b.cost);
            }
            for (r, m) in problem.reach.iter().zip(mu) {
                reward += m * target_probability(model, c, r.target);
            }
            let from = succ.len();
            let (ts, ps) = model.successors(cid);
            for (&t, &p) in ts.iter().zip(ps) {
                let row = index.state_row[t as usize];
                if row != NONE && p > 0.0 {
                    succ.push((row, p));
                }
            }
            columns.push(Column { reward, succ: from..succ.len() });
        }
        row_cols.push(first..columns.len());
    }
    (columns, row_cols, succ)
}

#[cfg(test)]
mod tests {
    use lcmdp::{CostId, LcmdpBuilder, StateId};

    use super::*;
    use crate::{CostBound, LpProblem, ReachBound, Sense};

    /// The fork of the planner's example, maximising risk: short (risk 1) or long (2, then 3 through C). Without
    /// bounds the optimum is 5 (always long); a dual-feasible v is v(2) = 3, v(0) = max(1, 2 + 3) = 5, so the
    /// bound is exactly 5 from any start below it (3 upward sweeps, one that finds nothing to lower, the check).
    #[test]
    fn the_bound_of_the_fork_by_hand() {
        let s = StateId::new;
        let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
        b.add_choice(s(0), "short", &[(s(1), 1.0)], &[1.0, 1.0]);
        b.add_choice(s(0), "long", &[(s(2), 1.0)], &[2.0, 1.0]);
        b.add_choice(s(2), "go", &[(s(3), 1.0)], &[3.0, 1.0]);
        b.set_goal(s(1)).set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
        let model = b.build().unwrap();
        let mut problem = LpProblem::new(&model, CostId::new(0));
        problem.sense = Sense::Maximize;
        let index = LpIndex::new(&model, None);
        let (ub, sweeps) = upper_bound(&problem, &index, &[], &[], &[0.0, 0.0], 100);
        assert_eq!(ub, 5.0);
        assert!(sweeps <= 5, "{sweeps}");
        // With the length bound 1.5 the optimum mixes half and half: risk 3. At the price lambda = 4 on length
        // (the reduced costs of short and long agree: 1 - 4 = 2 - 4 + (3 - 4)), v(2) = -1, v(0) = -3 and the
        // bound is -3 + 4 * 1.5 = 3, the optimum.
        problem.bounds.push(CostBound { cost: CostId::new(1), max: 1.5 });
        let (ub, _) = upper_bound(&problem, &index, &[4.0], &[], &[0.0, 0.0], 100);
        assert!((ub - 3.0).abs() < 1e-12, "{ub}");
        // Any other price still bounds the optimum from above (weak duality): lambda = 1 gives
        // v(2) = 2, v(0) = max(0, 1 + 2) = 3, bound 3 + 1.5 = 4.5 >= 3.
        let (ub, _) = upper_bound(&problem, &index, &[1.0], &[], &[0.0, 0.0], 100);
        assert!((ub - 4.5).abs() < 1e-12, "{ub}");
        // A reach bound: P(reach 3) >= 0.7 priced at mu = 2 adds 2 * P(3 | go) to go's reward and
        // mu * (0 - 0.7) to the bound.
        let target = [false, false, false, true];
        problem.bounds.clear();
        problem.reach.push(ReachBound { name: "t".into(), target: &target, min_probability: 0.7 });
        let (ub, _) = upper_bound(&problem, &index, &[], &[2.0], &[0.0, 0.0], 100);
        assert!((ub - (7.0 - 1.4)).abs() < 1e-12, "{ub}");
    }

    /// A cycle whose reward is positive at the prices has no dual-feasible vector: no bound. From state 0,
    /// `loop` returns to 0 at risk 1 and length 1, `stop` ends. Unbounded without a length bound; with length <=
    /// 2 the optimum is 2 (loop twice on average), lambda = 1 makes the loop's reward 0 and the bound 0 + 2 = 2.
    #[test]
    fn a_positive_cycle_gives_no_bound_and_a_priced_one_does() {
        let s = StateId::new;
        let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
        b.add_choice(s(0), "loop", &[(s(0), 1.0)], &[1.0, 1.0]);
        b.add_choice(s(0), "stop", &[(s(1), 1.0)], &[0.0, 0.0]);
        b.set_goal(s(1)).set_initial(&[(s(0), 1.0)]);
        let model = b.build().unwrap();
        let mut problem = LpProblem::new(&model, CostId::new(0));
        problem.sense = Sense::Maximize;
        let index = LpIndex::new(&model, None);
        let (ub, _) = upper_bound(&problem, &index, &[], &[], &[0.0], 50);
        assert_eq!(ub, f64::INFINITY);
        problem.bounds.push(CostBound { cost: CostId::new(1), max: 2.0 });
        let (ub, _) = upper_bound(&problem, &index, &[1.0], &[], &[0.0], 50);
        assert!((ub - 2.0).abs() < 1e-6, "{ub}");
    }
}
