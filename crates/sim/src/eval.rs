//! Exact evaluation of a stationary randomized policy: the occupation measure of the induced absorbing Markov
//! chain, by one sparse LU solve or by Gauss-Seidel sweeps, both with a rigorous a-posteriori error bound.
//!
//! # The error bound
//! Let `T` be the reachable transient states, `P` the policy's transition matrix among them, `N = (I - P)^-1`
//! (the fundamental matrix, `N >= 0` entrywise) and `beta` the initial distribution on `T`. The occupation `y*`
//! solves `(I - P)^T y = beta`, the expected steps `t* = N 1` solve `(I - P) t = 1`. For ANY approximations `y`
//! and `t` (from the LU or from sweeps):
//!
//! 1. *Steps.* With `rho = 1 + P t - t` and `eps = max_s max(rho_s, 0)`: if `eps < 1` then `t > 0`, `P t <= t -
//!    (1 - eps) < t`, so the spectral radius of `P` is below 1 (Collatz-Wielandt), `N` exists, and
//!    `t* - t = N rho <= eps N 1 = eps t*`, hence pointwise `t*(s) <= t_ub(s) := t(s) / (1 - eps)`.
//! 2. *Functionals.* With `r = beta + P^T y - y`, `y* - y = N^T r`, so for a one-step quantity `f >= 0`
//!    (a cost, or the one-step probability of entering a target set) and its value function `V_f = N f`,
//!    `|f.y* - f.y| = |V_f . r| <= sum_s |r_s| V_f(s)`. Costs: `V_c <= max(c) t*`, so the bound is
//!    `max(c) S` with `S := sum_s |r_s| t_ub(s)`. Target and absorption probabilities: with `e` the largest
//!    deviation of a row sum of the chain from 1 (0 up to rounding), `V_G <= N (1 - P 1 + e) = 1 + e t*`, so the
//!    bound is `R1 + e S` with `R1 := sum_s |r_s|`. Expected steps (`f = 1`): `S`. Occupation of a state `x`
//!    (`f` the unit vector, `V_f(s) = N(s, x) <= t*(s)`): `S`, for every state at once; a goal state's
//!    absorption probability is a target-type functional, bounded by `R1 + e S`.
//! 3. *Rounding.* Every residual component is computed in floating point with an added bound
//!    `gamma_k (|beta_s| + sum |terms|)` (Higham's `gamma_k = k u / (1 - k u)` for `k` operations), so `|r_s|` and
//!    `rho_s` are over-estimated, never under-estimated; the final weighted sums use pairwise summation and add
//!    their own `gamma` term. What the bound does not cover is the rounding of the chain's coefficients
//!    themselves (each `pi(a|x) P(x'|x,a)` is one rounded product, relative error `u`): the bound is exact for the
//!    chain as assembled.

use std::time::Instant;

use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use lcmdp::{Lcmdp, Policy, StateId};

use crate::Error;

/// How [`evaluate_with`] solves the occupation system.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalMethod {
    /// One sparse LU factorisation (faer) of `(I - P_pi)^T`: exact up to rounding, fill-in dependent cost.
    Lu,
    /// Gauss-Seidel sweeps on the occupation (and on the expected steps, for the bound) until the rigorous
    /// error bound is below the tolerance: memory linear in the transitions.
    Iterative,
    /// [`EvalMethod::Lu`] up to [`EvalSettings::lu_max_states`] unknowns, [`EvalMethod::Iterative`] above.
    Auto,
}

/// Settings of [`evaluate_with`].
#[derive(Clone, Debug, PartialEq)]
pub struct EvalSettings {
    /// The solver. Default [`EvalMethod::Auto`].
    pub method: EvalMethod,
    /// Relative tolerance of the iterative method: it stops once every error bound (each cost, each reach
    /// probability, the absorption probability and the expected steps) is at most `tol * max(1, |value|)`, and
    /// the bound on every state occupation is at most `tol * max(1, expected steps)` (relative to the total
    /// mass of the occupation measure). Default 1e-10. Not used by the LU.
    pub tol: f64,
    /// Sweep limit of the iterative method (for each of its two systems); reaching it is
    /// [`Error::NotConverged`]. Default 100 000.
    pub max_sweeps: usize,
    /// [`EvalMethod::Auto`] uses the LU up to this many unknowns (reachable transient states), the iterative
    /// method above. Default 20 000. The LU's time and memory grow like `n^1.5` on terrain grids, the sweeps'
    /// about linearly, and on the paper's product the sweeps were faster from 71 x 72 cells on
    /// (docs/benchmarks.md). The LU stays the choice for small systems: its cost does not depend on how the
    /// chain flows, while the number of sweeps grows with the steps spent moving against the sweep order.
    pub lu_max_states: usize,
}

impl Default for EvalSettings {
    fn default() -> Self {
        EvalSettings { method: EvalMethod::Auto, tol: 1e-10, max_sweeps: 100_000, lu_max_states: 20_000 }
    }
}

/// Rigorous absolute error bounds of an [`Evaluation`] (see the module documentation for the derivation).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ErrorBounds {
    /// Per cost: `|costs[k] - exact| <= costs[k]`.
    pub costs: Vec<f64>,
    /// Per target mask: bound on the error of `reach_probabilities[j]`.
    pub reach_probabilities: Vec<f64>,
    /// Bound on the error of `absorption_probability`.
    pub absorption_probability: f64,
    /// Bound on the error of the expected number of steps (the sum of the transient occupations).
    pub expected_steps: f64,
    /// Bound on the error of every entry of `state_occupation` (transient and goal states alike).
    pub occupation: f64,
    /// `eps` of the bound: the largest positive residual of the expected-steps estimate (`< 1` for the bounds
    /// to be finite; they are `inf` otherwise).
    pub steps_residual: f64,
}

/// The exact outcome of running a policy from the model's initial distribution until absorption.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// `E[sum_t C_k(x_t, a_t)]` for every cost `k` of the model, in the model's cost order.
    pub costs: Vec<f64>,
    /// For every target mask, the probability that the trajectory is absorbed in a state of the mask.
    pub reach_probabilities: Vec<f64>,
    /// The probability of being absorbed in some goal state: 1 up to rounding for a proper policy.
    pub absorption_probability: f64,
    /// Expected number of visits of every state (indexed by state id): for a transient state its expected total
    /// occupation; for a goal state, visited at most once, the probability of being absorbed there; 0 for
    /// states the policy never reaches. The sum over transient states is the expected number of steps.
    pub state_occupation: Vec<f64>,
    /// Number of unknowns of the linear system (transient states reachable under the policy).
    pub system_size: usize,
    /// Max-norm of the residual `(I - P_pi)^T y - beta` of the solve: a check on its accuracy.
    pub residual: f64,
    /// Rigorous a-posteriori bounds on the error of every number above (for both methods).
    pub error_bounds: ErrorBounds,
    /// The method used ([`EvalMethod::Lu`] or [`EvalMethod::Iterative`], never `Auto`).
    pub method: EvalMethod,
    /// Gauss-Seidel sweeps of the iterative method (occupation and expected-steps systems added up; 0 for LU).
    pub sweeps: usize,
    /// Wall time of the whole evaluation.
    pub seconds: f64,
}

impl Evaluation {
    /// The expected number of steps to absorption (sum of the transient occupations).
    pub fn expected_steps(&self, model: &Lcmdp) -> f64 {
        self.state_occupation.iter().enumerate().filter(|&(s, _)| !model.is_goal(StateId::new(s))).map(|(_, y)| y).sum()
    }
}

/// Checks that `policy` fits `model`: one entry list per state, a non-empty distribution over the state's own
/// choices for every transient state, nothing for goal states, and no empty model row among the choices used.
pub(crate) fn check_policy(model: &Lcmdp, policy: &Policy) -> Result<(), Error> {
    if policy.num_states() != model.num_states() {
        return Err(Error::PolicyStates { policy: policy.num_states(), model: model.num_states() });
    }
    for s in 0..model.num_states() {
        let sid = StateId::new(s);
        let range = model.choice_range(sid);
        let (choices, _) = policy.distribution(sid);
        if choices.is_empty() && !model.is_goal(sid) {
            return Err(Error::NoAction { state: s as u32 });
        }
        for &c in choices {
            if !range.contains(&c.as_usize()) {
                return Err(Error::ForeignChoice {
                    state: s as u32,
                    choice: c.as_u32(),
                    start: range.start as u32,
                    end: range.end as u32,
                });
            }
            if model.successors(c).0.is_empty() {
                return Err(Error::EmptyRow { state: s as u32, choice: c.as_u32() });
            }
        }
    }
    Ok(())
}

/// Evaluates `policy` on `model` exactly, with the default [`EvalSettings`] (LU up to 200 000 unknowns,
/// Gauss-Seidel to a relative error bound of 1e-10 above).
///
/// The policy induces an absorbing Markov chain. With `T` the transient states reachable under the policy from
/// the support of the initial distribution `beta` and `P_pi(x, x') = sum_a pi(a|x) P(x'|x,a)` restricted to
/// `T`, the expected occupation `y` solves `(I - P_pi)^T y = beta|_T`.
/// Then `E[sum C_k] = sum_x y(x) sum_a pi(a|x) C_k(x,a)` and, for a target set `G'` of goal states,
/// `Pr(absorbed in G') = beta(G') + sum_x y(x) sum_a pi(a|x) P(G'|x,a)`.
///
/// # Arguments
/// - `model`: any model; in the planner, the product;
/// - `policy`: a stationary randomized policy on `model`;
/// - `targets`: masks over the states of `model` (typically the accepting masks of the product), each marking
///   goal states only.
///
/// # Errors
/// [`Error::PolicyStates`], [`Error::NoAction`], [`Error::ForeignChoice`], [`Error::EmptyRow`] if the policy
/// does not fit the model; [`Error::TargetLength`] / [`Error::TargetNotAbsorbing`] for a bad mask;
/// [`Error::Improper`] if some state reachable under the policy cannot reach a goal under it (found by a
/// backward search before solving, so the system solved is always nonsingular in exact arithmetic);
/// [`Error::Factorization`] / [`Error::Singular`] if the LU fails numerically; [`Error::NotConverged`] if the
/// sweeps do not reach the tolerance.
///
/// # Complexity
/// Linear in the transitions used by the policy, plus the solve (see [`evaluate_with`]).
pub fn evaluate(model: &Lcmdp, policy: &Policy, targets: &[&[bool]]) -> Result<Evaluation, Error> {
    evaluate_with(model, policy, targets, &EvalSettings::default())
}

/// Evaluates `policy` on `model` as [`evaluate`] does, with the solver chosen by `settings`.
///
/// The LU factorises `(I - P_pi)^T` once, solves it for the occupation and its transpose for the expected
/// steps (which the error bound needs). The iterative method runs Gauss-Seidel sweeps on the expected steps
/// `t = 1 + P t` in order of increasing hop distance to a goal under the policy (so a sweep carries values
/// back from the goal) and, in lockstep (in parallel on two threads), on the occupation `y = beta + P^T y` in
/// the reverse order (so a sweep carries the probability mass forward along the flow); states are renumbered
/// in that order so the sweeps stream through memory. Every few sweeps it computes the rigorous bound (module
/// documentation) and stops as soon as every bound is below `tol * max(1, |value|)`. Both methods report the
/// bound in [`Evaluation::error_bounds`]. The iterates and the checks depend only on the sweep count, so the
/// result does not depend on the number of threads.
///
/// # Errors
/// As [`evaluate`]; [`Error::Settings`] for a tolerance that is not a positive number or zero sweeps;
/// [`Error::NotConverged`] (with the bound reached) when the sweeps hit `max_sweeps`, or earlier when the
/// bound stops shrinking (8 checks in a row without a 10% gain: its rounding floor is above `tol`).
///
/// # Complexity
/// Iterative: `O(transitions)` memory and `O(transitions)` per sweep; the number of sweeps grows with the
/// expected number of steps spent moving against the sweep order (slips back). LU: fill-in dependent
/// (about `n^1.5` for grids).
pub fn evaluate_with(
    model: &Lcmdp,
    policy: &Policy,
    targets: &[&[bool]],
    settings: &EvalSettings,
) -> Result<Evaluation, Error> {
    let start = Instant::now();
    if !(settings.tol.is_finite() && settings.tol > 0.0) {
        return Err(Error::Settings { field: "tol", value: settings.tol.to_string(), expected: "a finite number > 0" });
    }
    if settings.max_sweeps == 0 {
        return Err(Error::Settings { field: "max_sweeps", value: "0".into(), expected: "at least 1" });
    }
    let n = model.num_states();
    check_policy(model, policy)?;
    for (j, mask) in targets.iter().enumerate() {
        if mask.len() != n {
            return Err(Error::TargetLength { target: j, got: mask.len(), expected: n });
        }
        if let Some(s) = mask.iter().enumerate().position(|(s, &m)| m && !model.is_goal(StateId::new(s))) {
            return Err(Error::TargetNotAbsorbing { target: j, state: s as u32 });
        }
    }
    let chain = Chain::build(model, policy, targets)?;
    let m = chain.states.len();
    let method = match settings.method {
        EvalMethod::Auto if m <= settings.lu_max_states => EvalMethod::Lu,
        EvalMethod::Auto => EvalMethod::Iterative,
        other => other,
    };
    let (y, t, sweeps) = match method {
        EvalMethod::Lu => {
            let (y, t) = chain.solve_lu()?;
            (y, t, 0)
        }
        _ => chain.solve_iterative(settings)?,
    };
    let (bounds, residual) = chain.bounds(&y, &t);
    let mut e = chain.assemble(model, policy, &y);
    e.error_bounds = bounds;
    e.residual = residual;
    e.method = method;
    e.sweeps = sweeps;
    e.seconds = start.elapsed().as_secs_f64();
    Ok(e)
}

/// The rows of `A` (CSC `col_ptr`, `row_idx`, `values`) without the diagonal, as predecessor lists: for every
/// state `t`, the states `s` with `P(s, t) > 0` and those probabilities (in increasing `s`).
fn predecessors(col_ptr: &[u32], row_idx: &[u32], values: &[f64]) -> (Vec<u32>, Vec<u32>, Vec<f64>) {
    let m = col_ptr.len() - 1;
    let mut in_ptr = vec![0u32; m + 1];
    for i in 0..m {
        for &r in &row_idx[col_ptr[i] as usize..col_ptr[i + 1] as usize] {
            if r as usize != i {
                in_ptr[r as usize + 1] += 1;
            }
        }
    }
    for i in 0..m {
        in_ptr[i + 1] += in_ptr[i];
    }
    let mut fill = in_ptr.clone();
    let mut in_src = vec![0u32; in_ptr[m] as usize];
    let mut in_w = vec![0.0; in_ptr[m] as usize];
    for i in 0..m {
        for e in col_ptr[i] as usize..col_ptr[i + 1] as usize {
            let r = row_idx[e] as usize;
            if r != i {
                in_src[fill[r] as usize] = i as u32;
                in_w[fill[r] as usize] = -values[e];
                fill[r] += 1;
            }
        }
    }
    (in_ptr, in_src, in_w)
}

/// Higham's `gamma_k = k u / (1 - k u)`: the relative rounding bound of `k` floating-point operations.
fn gamma(k: usize) -> f64 {
    let ku = k as f64 * (f64::EPSILON / 2.0);
    ku / (1.0 - ku)
}

/// The expected-steps sweeps stop at this `eps`: it only loosens the bound by the factor `1 / (1 - eps)`.
const STEPS_EPS: f64 = 1e-6;

/// Consecutive bound checks without a 10% improvement after which the sweeps give up (the bound's rounding
/// floor is above the tolerance).
const STALL_CHECKS: usize = 8;

/// Leaves of the pairwise summation.
const PAIRWISE_BLOCK: usize = 32;

/// `sum_{i in lo..hi} f(i)` by pairwise summation (deterministic; rounding error at most
/// `gamma(PAIRWISE_BLOCK + log2(n)) * sum |f(i)|`).
fn pairwise(lo: usize, hi: usize, f: &impl Fn(usize) -> f64) -> f64 {
    if hi - lo <= PAIRWISE_BLOCK {
        (lo..hi).map(f).sum()
    } else {
        let mid = lo + (hi - lo) / 2;
        pairwise(lo, mid, f) + pairwise(mid, hi, f)
    }
}

/// The operations count for [`gamma`] of a pairwise sum of `n` products.
fn pairwise_ops(n: usize) -> usize {
    PAIRWISE_BLOCK + 2 + (usize::BITS - n.leading_zeros()) as usize
}

/// The chain induced by a policy on the reachable transient states, with everything both solvers and the
/// bound need. Local index `i` stands for model state `states[i]`; local states are numbered by increasing hop
/// distance to a goal under the policy (breadth-first), the order of the sweeps.
struct Chain {
    states: Vec<u32>,
    /// `A = (I - P)^T` in CSC: column `i` holds `1 - P(i, i)` at row `i` and `-P(i, t)` at row `t`, sorted.
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    values: Vec<f64>,
    /// `A(i, i)`.
    diag: Vec<f64>,
    /// Rows of `A` without the diagonal: the predecessors `in_src` of `t` with `in_w = P(s, t) > 0`.
    in_ptr: Vec<u32>,
    in_src: Vec<u32>,
    in_w: Vec<f64>,
    beta: Vec<f64>,
    beta_reach: Vec<f64>,
    beta_goal: f64,
    num_costs: usize,
    num_targets: usize,
    step_cost: Vec<f64>,
    step_reach: Vec<f64>,
    step_absorb: Vec<f64>,
}

impl Chain {
    /// Builds the chain: forward search from the initial support, the matrix, the one-step quantities, and the
    /// backward (breadth-first) search that finds improper states and the sweep order.
    fn build(model: &Lcmdp, policy: &Policy, targets: &[&[bool]]) -> Result<Chain, Error> {
        let n = model.num_states();
        // 1. Forward search from the initial support along the policy's transitions.
        let goal = model.goal_mask();
        let mut reached = vec![false; n];
        let mut stack: Vec<u32> = Vec::new();
        for &(s, p) in model.initial() {
            if p > 0.0 && !std::mem::replace(&mut reached[s.as_usize()], true) {
                stack.push(s.as_u32());
            }
        }
        while let Some(s) = stack.pop() {
            if goal[s as usize] {
                continue;
            }
            for (c, _) in policy.entries(StateId::from_u32(s)) {
                let (ts, ps) = model.successors(c);
                for (&t, &p) in ts.iter().zip(ps) {
                    if p > 0.0 && !std::mem::replace(&mut reached[t as usize], true) {
                        stack.push(t);
                    }
                }
            }
        }
        drop(stack);

        // Local numbering of the reachable transient states, in state order.
        let mut local = vec![u32::MAX; n];
        let mut states: Vec<u32> = Vec::new();
        for s in 0..n {
            if reached[s] && !goal[s] {
                local[s] = states.len() as u32;
                states.push(s as u32);
            }
        }
        drop(reached);
        let m = states.len();

        // 2. The columns of A = (I - P_pi)^T, and the one-step quantities the occupation is weighted with.
        let num_costs = model.cost_names().len();
        let num_targets = targets.len();
        let costs = model.costs();
        let mut col_ptr: Vec<u32> = Vec::with_capacity(m + 1);
        col_ptr.push(0);
        let mut row_idx: Vec<u32> = Vec::new();
        let mut values: Vec<f64> = Vec::new();
        let mut step_cost = vec![0.0; m * num_costs];
        let mut step_reach = vec![0.0; m * num_targets];
        let mut step_absorb = vec![0.0; m];
        let mut exits = vec![false; m];
        let mut scratch: Vec<(u32, f64)> = Vec::new();
        for (i, &s) in states.iter().enumerate() {
            scratch.clear();
            scratch.push((i as u32, 1.0));
            for (c, pa) in policy.entries(StateId::from_u32(s)) {
                for k in 0..num_costs {
                    step_cost[i * num_costs + k] += pa * costs[(c.as_usize(), k)];
                }
                let (ts, ps) = model.successors(c);
                for (&t, &p) in ts.iter().zip(ps) {
                    if p <= 0.0 {
                        continue;
                    }
                    let w = pa * p;
                    if goal[t as usize] {
                        exits[i] = true;
                        step_absorb[i] += w;
                        for (j, mask) in targets.iter().enumerate() {
                            if mask[t as usize] {
                                step_reach[i * num_targets + j] += w;
                            }
                        }
                    } else {
                        scratch.push((local[t as usize], -w));
                    }
                }
            }
            scratch.sort_unstable_by_key(|&(r, _)| r);
            let mut last = u32::MAX;
            for &(r, v) in &scratch {
                if r == last {
                    *values.last_mut().expect("a previous entry exists") += v;
                } else {
                    row_idx.push(r);
                    values.push(v);
                    last = r;
                }
            }
            col_ptr.push(row_idx.len() as u32);
        }
        drop(local);

        // 3. The backward breadth-first search on the predecessor lists: which reachable transient states can
        //    reach a goal, and in which order.
        let (in_ptr, in_src, _) = predecessors(&col_ptr, &row_idx, &values);
        let mut good = exits;
        let mut order: Vec<u32> = (0..m as u32).filter(|&i| good[i as usize]).collect();
        let mut head = 0;
        while head < order.len() {
            let t = order[head] as usize;
            head += 1;
            for &i in &in_src[in_ptr[t] as usize..in_ptr[t + 1] as usize] {
                if !std::mem::replace(&mut good[i as usize], true) {
                    order.push(i);
                }
            }
        }
        if let Some(i) = good.iter().position(|&g| !g) {
            return Err(Error::Improper { state: states[i] });
        }

        // 4. The initial distribution.
        let mut beta = vec![0.0; m];
        let mut beta_reach = vec![0.0; num_targets];
        let mut beta_goal = 0.0;
        for &(s, p) in model.initial() {
            if goal[s.as_usize()] {
                beta_goal += p;
                for (j, mask) in targets.iter().enumerate() {
                    if mask[s.as_usize()] {
                        beta_reach[j] += p;
                    }
                }
            } else {
                let i = states.binary_search(&s.as_u32()).expect("initial transient states are reached");
                beta[i] += p;
            }
        }
        drop((in_ptr, in_src, good));

        // 5. Renumber the states in breadth-first order, so that the sweeps run through memory in order and a
        //    state's neighbours (in adjacent layers) are close by.
        let mut inv = vec![0u32; m];
        for (new, &old) in order.iter().enumerate() {
            inv[old as usize] = new as u32;
        }
        let mut new_ptr: Vec<u32> = Vec::with_capacity(m + 1);
        new_ptr.push(0);
        let mut new_rows: Vec<u32> = Vec::with_capacity(row_idx.len());
        let mut new_values: Vec<f64> = Vec::with_capacity(values.len());
        for &old in &order {
            let (a, b) = (col_ptr[old as usize] as usize, col_ptr[old as usize + 1] as usize);
            scratch.clear();
            scratch.extend((a..b).map(|e| (inv[row_idx[e] as usize], values[e])));
            scratch.sort_unstable_by_key(|&(r, _)| r);
            new_rows.extend(scratch.iter().map(|&(r, _)| r));
            new_values.extend(scratch.iter().map(|&(_, v)| v));
            new_ptr.push(new_rows.len() as u32);
        }
        drop((col_ptr, row_idx, values, inv));
        let (col_ptr, row_idx, values) = (new_ptr, new_rows, new_values);
        let permute = |v: &[f64], width: usize| -> Vec<f64> {
            let mut out = Vec::with_capacity(v.len());
            for &old in &order {
                out.extend_from_slice(&v[old as usize * width..(old as usize + 1) * width]);
            }
            out
        };
        let (beta, step_absorb) = (permute(&beta, 1), permute(&step_absorb, 1));
        let (step_cost, step_reach) = (permute(&step_cost, num_costs), permute(&step_reach, num_targets));
        let states: Vec<u32> = order.iter().map(|&old| states[old as usize]).collect();
        drop(order);
        let mut diag = vec![1.0; m];
        for (i, d) in diag.iter_mut().enumerate() {
            for e in col_ptr[i] as usize..col_ptr[i + 1] as usize {
                if row_idx[e] as usize == i {
                    *d = values[e];
                }
            }
        }
        let (in_ptr, in_src, in_w) = predecessors(&col_ptr, &row_idx, &values);
        Ok(Chain {
            states,
            col_ptr,
            row_idx,
            values,
            diag,
            in_ptr,
            in_src,
            in_w,
            beta,
            beta_reach,
            beta_goal,
            num_costs,
            num_targets,
            step_cost,
            step_reach,
            step_absorb,
        })
    }

    /// The occupation `y` (of `A y = beta`) and the expected steps `t` (of `A^T t = 1`) by one sparse LU,
    /// computed sequentially (the same numbers on any number of threads).
    fn solve_lu(&self) -> Result<(Vec<f64>, Vec<f64>), Error> {
        let m = self.states.len();
        if m == 0 {
            return Ok((vec![], vec![]));
        }
        let symbolic = SymbolicSparseColMat::new_checked(m, m, self.col_ptr.clone(), None, self.row_idx.clone());
        let a = SparseColMat::<u32, f64>::new(symbolic, self.values.clone());
        // faer's sparse LU and its solves run with faer's global parallelism, and their rounding depends on the
        // number of threads: run them sequentially so that the numbers do not (the setting is restored after).
        let _seq = lcmdp::SequentialFaer::new();
        let lu = a.sp_lu().map_err(|e| Error::Factorization { size: m, reason: format!("{e:?}") })?;
        drop(a);
        let mut rhs = Mat::<f64>::from_fn(m, 1, |i, _| self.beta[i]);
        lu.solve_in_place(rhs.as_mut());
        let mut y = vec![0.0; m];
        for (i, yi) in y.iter_mut().enumerate() {
            let v = rhs[(i, 0)];
            if !v.is_finite() {
                return Err(Error::Singular { state: self.states[i], value: v, size: m });
            }
            // Occupations are non-negative; clamp rounding noise below zero.
            *yi = v.max(0.0);
        }
        let mut ones = Mat::<f64>::from_fn(m, 1, |_, _| 1.0);
        lu.solve_transpose_in_place(ones.as_mut());
        // A non-finite step estimate only makes the bound infinite.
        let t = (0..m).map(|i| ones[(i, 0)]).collect();
        Ok((y, t))
    }

    /// One Gauss-Seidel sweep of `t = 1 + P t` in `order`.
    fn sweep_steps(&self, t: &mut [f64]) {
        for s in 0..t.len() {
            let mut acc = 1.0;
            for e in self.col_ptr[s] as usize..self.col_ptr[s + 1] as usize {
                let r = self.row_idx[e] as usize;
                if r != s {
                    acc -= self.values[e] * t[r];
                }
            }
            t[s] = acc / self.diag[s];
        }
    }

    /// One Gauss-Seidel sweep of `y = beta + P^T y` in reverse `order`.
    fn sweep_occupation(&self, y: &mut [f64]) {
        for x in (0..y.len()).rev() {
            let mut acc = self.beta[x];
            for e in self.in_ptr[x] as usize..self.in_ptr[x + 1] as usize {
                acc += self.in_w[e] * y[self.in_src[e] as usize];
            }
            y[x] = acc / self.diag[x];
        }
    }

    /// `eps` of the bound for a steps estimate `t`: `max_s max(0, 1 + (P t)_s - t_s + rounding)`.
    fn steps_residual(&self, t: &[f64]) -> f64 {
        let mut eps = 0.0f64;
        for s in 0..t.len() {
            // The bound needs t > 0 (then P t < t certifies that N exists and is >= 0).
            if t[s].is_nan() || t[s] <= 0.0 {
                return f64::INFINITY;
            }
            let (a, b) = (self.col_ptr[s] as usize, self.col_ptr[s + 1] as usize);
            let mut acc = 1.0;
            let mut mag = 1.0;
            for e in a..b {
                let v = self.values[e] * t[self.row_idx[e] as usize];
                acc -= v;
                mag += v.abs();
            }
            // acc = 1 + sum_t P(s,t) t_t - (1 - P(s,s)) t_s: a dot product of b - a + 1 terms.
            let rho = acc + gamma(b - a + 1) * mag;
            if rho.is_nan() {
                return f64::INFINITY;
            }
            eps = eps.max(rho);
        }
        eps
    }

    /// Sweeps until the bound is below `settings.tol` relative; returns `(y, t, sweeps)`.
    ///
    /// The two systems are swept in lockstep, one sweep of each per round (in parallel when rayon has two
    /// threads: they touch disjoint vectors, so the iterates, and the checks made after fixed rounds, are the
    /// same on any number of threads). The steps system stops once its `eps` is at most [`STEPS_EPS`]; any
    /// `eps < 1` already gives a valid bound.
    fn solve_iterative(&self, settings: &EvalSettings) -> Result<(Vec<f64>, Vec<f64>, usize), Error> {
        let m = self.states.len();
        if m == 0 {
            return Ok((vec![], vec![], 0));
        }
        let row_defect = self.row_defect();
        let (mut t, mut y) = (vec![0.0; m], vec![0.0; m]);
        let (mut eps, mut steps_done) = (f64::INFINITY, false);
        let (mut rounds, mut steps_sweeps, mut next_check) = (0, 0, 1);
        let (mut best, mut stalls) = (f64::INFINITY, 0);
        loop {
            if steps_done {
                self.sweep_occupation(&mut y);
            } else {
                rayon::join(|| self.sweep_steps(&mut t), || self.sweep_occupation(&mut y));
                steps_sweeps += 1;
            }
            rounds += 1;
            if rounds < next_check {
                continue;
            }
            if !steps_done {
                eps = self.steps_residual(&t);
                steps_done = eps <= STEPS_EPS;
            }
            let worst = if eps < 1.0 {
                self.relative_bound(&self.bounds_given(&y, &t, eps, row_defect).0, &y)
            } else {
                f64::INFINITY
            };
            if worst <= settings.tol {
                break;
            }
            // The bound has a floor (the rounding of the residual): once it stops shrinking, more sweeps
            // cannot reach the tolerance.
            if steps_done {
                stalls = if worst >= 0.9 * best { stalls + 1 } else { 0 };
                best = best.min(worst);
            }
            if rounds >= settings.max_sweeps || stalls >= STALL_CHECKS {
                let (system, bound, tol) =
                    if eps < 1.0 { ("occupation", worst, settings.tol) } else { ("expected-steps", eps, 1.0) };
                return Err(Error::NotConverged { system, size: m, sweeps: rounds, bound, tol });
            }
            next_check = (rounds + (rounds / 8).clamp(1, 64)).min(settings.max_sweeps);
        }
        Ok((y, t, rounds + steps_sweeps))
    }

    /// The largest of the bounds relative to `max(1, |value|)`, with the values computed from `y`.
    fn relative_bound(&self, b: &ErrorBounds, y: &[f64]) -> f64 {
        let m = y.len();
        let rel = |bound: f64, v: f64| bound / v.abs().max(1.0);
        let steps = pairwise(0, m, &|i| y[i]);
        let absorb = self.beta_goal + pairwise(0, m, &|i| y[i] * self.step_absorb[i]);
        let mut worst =
            rel(b.expected_steps, steps).max(rel(b.occupation, steps)).max(rel(b.absorption_probability, absorb));
        for k in 0..self.num_costs {
            let v = pairwise(0, m, &|i| y[i] * self.step_cost[i * self.num_costs + k]);
            worst = worst.max(rel(b.costs[k], v));
        }
        for j in 0..self.num_targets {
            let v = self.beta_reach[j] + pairwise(0, m, &|i| y[i] * self.step_reach[i * self.num_targets + j]);
            worst = worst.max(rel(b.reach_probabilities[j], v));
        }
        if worst.is_nan() { f64::INFINITY } else { worst }
    }

    /// The rigorous error bounds of the results computed from the occupation `y`, given a steps estimate `t`
    /// (module documentation), and the max-norm of the plain residual `A y - beta`.
    fn bounds(&self, y: &[f64], t: &[f64]) -> (ErrorBounds, f64) {
        self.bounds_given(y, t, self.steps_residual(t), self.row_defect())
    }

    /// The largest deviation of a row sum of the chain (exits included) from 1, over-estimated.
    fn row_defect(&self) -> f64 {
        let mut row_defect = 0.0f64;
        for s in 0..self.states.len() {
            let (a, b) = (self.col_ptr[s] as usize, self.col_ptr[s + 1] as usize);
            // Row sum of the chain: exits + sum_t P(s,t) (off-diagonal) + P(s,s) = exits + 1 - sum of column.
            let mut col = 0.0;
            let mut mag = self.step_absorb[s].abs() + 1.0;
            for e in a..b {
                col += self.values[e];
                mag += self.values[e].abs();
            }
            let defect = (self.step_absorb[s] - col).abs() + gamma(b - a + 3) * mag;
            row_defect = row_defect.max(defect);
        }
        row_defect
    }

    /// [`Chain::bounds`] with `eps` ([`Chain::steps_residual`] of `t`) and [`Chain::row_defect`] given.
    fn bounds_given(&self, y: &[f64], t: &[f64], eps: f64, row_defect: f64) -> (ErrorBounds, f64) {
        let m = y.len();
        // |r_x| over-estimated, row by row; and the largest deviation of a chain row sum from 1.
        let mut r_abs = vec![0.0; m];
        let mut plain = 0.0f64;
        for x in 0..m {
            let (a, b) = (self.in_ptr[x] as usize, self.in_ptr[x + 1] as usize);
            let mut acc = self.beta[x];
            let mut mag = self.beta[x].abs();
            for e in a..b {
                let v = self.in_w[e] * y[self.in_src[e] as usize];
                acc += v;
                mag += v.abs();
            }
            let d = self.diag[x] * y[x];
            acc -= d;
            mag += d.abs();
            plain = plain.max(acc.abs());
            // A dot product of b - a + 2 terms: error <= gamma(terms) * sum |terms| (Higham, eq. 3.5).
            r_abs[x] = acc.abs() + gamma(b - a + 2) * mag;
        }
        let inf = f64::INFINITY;
        let (s_sum, r1) = if eps < 1.0 {
            let scale = (1.0 + gamma(3)) / (1.0 - eps);
            let g = 1.0 + gamma(pairwise_ops(m));
            let s_sum = g * scale * pairwise(0, m, &|i| r_abs[i] * t[i].max(0.0));
            (s_sum, g * pairwise(0, m, &|i| r_abs[i]))
        } else {
            (inf, inf)
        };
        let s_sum = if s_sum.is_nan() { inf } else { s_sum };
        let round = gamma(pairwise_ops(m) + 2);
        let prob_bound = |sum_abs: f64| r1 + row_defect * s_sum + round * sum_abs;
        let costs = (0..self.num_costs)
            .map(|k| {
                let f = |i: usize| self.step_cost[i * self.num_costs + k];
                let fmax = (0..m).map(f).fold(0.0f64, f64::max);
                let sum_abs = pairwise(0, m, &|i| (y[i] * f(i)).abs());
                fmax * s_sum + round * sum_abs
            })
            .collect();
        let reach_probabilities = (0..self.num_targets)
            .map(|j| {
                let sum_abs =
                    self.beta_reach[j] + pairwise(0, m, &|i| (y[i] * self.step_reach[i * self.num_targets + j]).abs());
                prob_bound(sum_abs)
            })
            .collect();
        let absorb_abs = self.beta_goal + pairwise(0, m, &|i| (y[i] * self.step_absorb[i]).abs());
        let absorption_probability = prob_bound(absorb_abs);
        let steps_abs = pairwise(0, m, &|i| y[i].abs());
        let expected_steps = s_sum + round * steps_abs;
        // A transient occupation is y itself (error <= S); a goal state's is a target-type sum.
        let occupation = s_sum.max(prob_bound(absorb_abs));
        let bounds = ErrorBounds {
            costs,
            reach_probabilities,
            absorption_probability,
            expected_steps,
            occupation,
            steps_residual: eps,
        };
        (bounds, plain)
    }

    /// The evaluation from the occupation `y` (bounds, method and timings are filled in by the caller).
    fn assemble(&self, model: &Lcmdp, policy: &Policy, y: &[f64]) -> Evaluation {
        let m = y.len();
        let n = model.num_states();
        let goal = model.goal_mask();
        let out_costs =
            (0..self.num_costs).map(|k| pairwise(0, m, &|i| y[i] * self.step_cost[i * self.num_costs + k])).collect();
        let reach = (0..self.num_targets)
            .map(|j| self.beta_reach[j] + pairwise(0, m, &|i| y[i] * self.step_reach[i * self.num_targets + j]))
            .collect();
        let absorb = self.beta_goal + pairwise(0, m, &|i| y[i] * self.step_absorb[i]);
        let mut occupation = vec![0.0; n];
        for (i, &yi) in y.iter().enumerate() {
            occupation[self.states[i] as usize] = yi;
        }
        // Goal states: the probability of being absorbed there (initial mass plus inflow).
        for &(s, p) in model.initial() {
            if goal[s.as_usize()] {
                occupation[s.as_usize()] += p;
            }
        }
        for (i, &s) in self.states.iter().enumerate() {
            if y[i] == 0.0 {
                continue;
            }
            for (c, pa) in policy.entries(StateId::from_u32(s)) {
                let (ts, ps) = model.successors(c);
                for (&t, &p) in ts.iter().zip(ps) {
                    if goal[t as usize] {
                        occupation[t as usize] += y[i] * pa * p;
                    }
                }
            }
        }
        Evaluation {
            costs: out_costs,
            reach_probabilities: reach,
            absorption_probability: absorb,
            state_occupation: occupation,
            system_size: m,
            residual: 0.0,
            error_bounds: ErrorBounds::default(),
            method: EvalMethod::Lu,
            sweeps: 0,
            seconds: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::{dense_evaluate, random_model, random_policy};
    use lcmdp::{ChoiceId, LcmdpBuilder};
    use proptest::prelude::*;

    fn close(a: f64, b: f64) -> bool {
        testkit::close(a, b, 1e-12)
    }

    #[test]
    fn chain_costs_add_up() {
        // 0 -> 1 -> 2 (goal), one action each: by hand, length 1 + 1 = 2, risk 0.5 + 0.25 = 0.75, every state
        // visited exactly once.
        let mut b = LcmdpBuilder::new(3, &["length", "risk"]);
        b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0, 0.5]);
        b.add_choice(StateId::new(1), "go", &[(StateId::new(2), 1.0)], &[1.0, 0.25]);
        b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
        let m = b.build().unwrap();
        let pi = Policy::toward_goal(&m, None);
        let goal = m.goal_mask().to_vec();
        let e = evaluate(&m, &pi, &[&goal]).unwrap();
        assert!(close(e.costs[0], 2.0) && close(e.costs[1], 0.75), "{e:?}");
        assert!(close(e.reach_probabilities[0], 1.0) && close(e.absorption_probability, 1.0));
        assert_eq!(e.state_occupation, vec![1.0, 1.0, 1.0]);
        assert_eq!(e.system_size, 2);
        assert!(close(e.expected_steps(&m), 2.0));
    }

    #[test]
    fn geometric_retries_take_two_steps() {
        // Stay with probability 1/2, else reach the goal: the number of steps is geometric with mean
        // 1 / (1/2) = 2, and state 0 is occupied 2 times in expectation.
        let mut b = LcmdpBuilder::new(2, &["length"]);
        b.add_choice(StateId::new(0), "retry", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[1.0]);
        b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
        let m = b.build().unwrap();
        let e = evaluate(&m, &Policy::toward_goal(&m, None), &[]).unwrap();
        assert!(close(e.costs[0], 2.0) && close(e.state_occupation[0], 2.0), "{e:?}");
        assert!(close(e.state_occupation[1], 1.0));
        assert!(e.residual < 1e-12);
    }

    /// `safe` goes to goal 1 at risk 1; `fast` reaches goal 2 with probability 1/2 at risk 0, else stays.
    fn safe_or_fast() -> Lcmdp {
        let mut b = LcmdpBuilder::new(3, &["risk", "length"]);
        b.add_choice(StateId::new(0), "safe", &[(StateId::new(1), 1.0)], &[1.0, 1.0]);
        b.add_choice(StateId::new(0), "fast", &[(StateId::new(0), 0.5), (StateId::new(2), 0.5)], &[0.0, 1.0]);
        b.set_goal(StateId::new(1)).set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
        b.build().unwrap()
    }

    #[test]
    fn randomized_policy_closed_form() {
        // pi(safe) = q = 1/2. Per step the robot stays with probability (1-q)/2 = 1/4, so state 0 is occupied
        // y = 1 / (1 - 1/4) = 4/3 times: length 4/3, risk y q = 2/3, Pr(goal 1) = y q = 2/3,
        // Pr(goal 2) = y (1-q)/2 = 1/3.
        let m = safe_or_fast();
        let pi =
            Policy::from_lists(&m, &[vec![(ChoiceId::new(0), 0.5), (ChoiceId::new(1), 0.5)], vec![], vec![]]).unwrap();
        let (g1, g2) = ([false, true, false], [false, false, true]);
        let e = evaluate(&m, &pi, &[&g1, &g2]).unwrap();
        assert!(close(e.costs[0], 2.0 / 3.0) && close(e.costs[1], 4.0 / 3.0), "{e:?}");
        assert!(close(e.reach_probabilities[0], 2.0 / 3.0) && close(e.reach_probabilities[1], 1.0 / 3.0));
        assert!(close(e.absorption_probability, 1.0));
        assert!(close(e.state_occupation[1], 2.0 / 3.0) && close(e.state_occupation[2], 1.0 / 3.0));
    }

    #[test]
    fn initial_mass_on_a_goal_counts_as_reached() {
        // beta = 1/4 on goal 1 and 3/4 on state 0 with the deterministic `safe`: Pr(goal 1) = 1/4 + 3/4 = 1,
        // risk 3/4 (only the transient start pays).
        let mut parts = safe_or_fast().into_parts();
        parts.initial = vec![(StateId::new(0), 0.75), (StateId::new(1), 0.25)];
        let m = Lcmdp::from_parts(parts).unwrap();
        let pi = Policy::deterministic(&m, &[Some(ChoiceId::new(0)), None, None]).unwrap();
        let e = evaluate(&m, &pi, &[&[false, true, false]]).unwrap();
        assert!(close(e.reach_probabilities[0], 1.0) && close(e.costs[0], 0.75), "{e:?}");
        assert!(close(e.state_occupation[1], 1.0));
    }

    /// 0 -> {1, goal}; state 1 can `loop` forever or `exit` to the goal; state 2 (unreachable) only loops
    /// back to itself or exits.
    fn looping() -> Lcmdp {
        let mut b = LcmdpBuilder::new(4, &["length"]);
        b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 0.5), (StateId::new(3), 0.5)], &[1.0]);
        b.add_choice(StateId::new(1), "loop", &[(StateId::new(1), 1.0)], &[1.0]);
        b.add_choice(StateId::new(1), "exit", &[(StateId::new(3), 1.0)], &[1.0]);
        b.add_choice(StateId::new(2), "loop", &[(StateId::new(2), 1.0)], &[1.0]);
        b.add_choice(StateId::new(2), "exit", &[(StateId::new(3), 1.0)], &[1.0]);
        b.set_goal(StateId::new(3)).set_initial(&[(StateId::new(0), 1.0)]);
        b.build().unwrap()
    }

    #[test]
    fn improper_policy_names_the_stuck_state() {
        let m = looping();
        // Looping in state 1 (reachable): improper, and state 1 is the one named.
        let pi =
            Policy::deterministic(&m, &[Some(ChoiceId::new(0)), Some(ChoiceId::new(1)), Some(ChoiceId::new(4)), None])
                .unwrap();
        let err = evaluate(&m, &pi, &[]).unwrap_err();
        assert_eq!(err, Error::Improper { state: 1 });
        assert_eq!(err.to_string(), "the policy never reaches a goal from state 1 (reachable under the policy)");
        // Looping in state 2, which the policy never reaches, is fine: by hand, steps 1 + 1/2 = 1.5.
        let pi =
            Policy::deterministic(&m, &[Some(ChoiceId::new(0)), Some(ChoiceId::new(2)), Some(ChoiceId::new(3)), None])
                .unwrap();
        let e = evaluate(&m, &pi, &[]).unwrap();
        assert!(close(e.costs[0], 1.5) && e.system_size == 2 && e.state_occupation[2] == 0.0, "{e:?}");
    }

    #[test]
    fn bad_inputs_are_errors() {
        let m = looping();
        let pi = Policy::toward_goal(&m, None);
        assert_eq!(
            evaluate(&m, &pi, &[&[false, true]]).unwrap_err(),
            Error::TargetLength { target: 0, got: 2, expected: 4 }
        );
        assert_eq!(
            evaluate(&m, &pi, &[&[false, false, false, true], &[false, true, false, true]]).unwrap_err(),
            Error::TargetNotAbsorbing { target: 1, state: 1 }
        );
        // A policy of another model: wrong size, and (same size) choices that belong to other states.
        let other = safe_or_fast();
        let err = evaluate(&m, &Policy::toward_goal(&other, None), &[]).unwrap_err();
        assert_eq!(err, Error::PolicyStates { policy: 3, model: 4 });
        let mut b = LcmdpBuilder::new(4, &["length"]);
        b.add_choice(StateId::new(0), "a", &[(StateId::new(3), 1.0)], &[1.0]);
        b.add_choice(StateId::new(0), "b", &[(StateId::new(3), 1.0)], &[1.0]);
        b.add_choice(StateId::new(0), "c", &[(StateId::new(3), 1.0)], &[1.0]);
        b.add_choice(StateId::new(1), "a", &[(StateId::new(3), 1.0)], &[1.0]);
        b.add_choice(StateId::new(2), "a", &[(StateId::new(3), 1.0)], &[1.0]);
        b.set_goal(StateId::new(3)).set_initial(&[(StateId::new(0), 1.0)]);
        let wide = b.build().unwrap();
        let foreign = Policy::deterministic(
            &wide,
            &[Some(ChoiceId::new(2)), Some(ChoiceId::new(3)), Some(ChoiceId::new(4)), None],
        );
        let err = evaluate(&m, &foreign.unwrap(), &[]).unwrap_err();
        assert_eq!(err, Error::ForeignChoice { state: 0, choice: 2, start: 0, end: 1 });
        assert!(err.to_string().contains("choices of state 0 are 0..1"), "{err}");
    }

    fn with(method: EvalMethod) -> EvalSettings {
        EvalSettings { method, ..EvalSettings::default() }
    }

    /// Evaluates with the LU and with the sweeps, asserts that the two agree to 1e-9 (relative to
    /// max(1, |value|)) and that each lies within the other's bound plus its own, and returns the iterative one.
    fn both(m: &Lcmdp, pi: &Policy, targets: &[&[bool]]) -> Evaluation {
        let lu = evaluate_with(m, pi, targets, &with(EvalMethod::Lu)).unwrap();
        let it = evaluate_with(m, pi, targets, &with(EvalMethod::Iterative)).unwrap();
        assert_eq!((lu.method, it.method), (EvalMethod::Lu, EvalMethod::Iterative));
        let agree = |a: f64, b: f64, ba: f64, bb: f64, what: &str| {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{what}: lu {a} vs iterative {b}");
            assert!((a - b).abs() <= ba + bb, "{what}: lu {a} vs iterative {b} beyond the bounds {ba:e} + {bb:e}");
        };
        for k in 0..lu.costs.len() {
            agree(lu.costs[k], it.costs[k], lu.error_bounds.costs[k], it.error_bounds.costs[k], "cost");
        }
        for j in 0..lu.reach_probabilities.len() {
            let (a, b) = (&lu.error_bounds.reach_probabilities, &it.error_bounds.reach_probabilities);
            agree(lu.reach_probabilities[j], it.reach_probabilities[j], a[j], b[j], "reach");
        }
        for (a, b) in lu.state_occupation.iter().zip(&it.state_occupation) {
            agree(*a, *b, lu.error_bounds.occupation, it.error_bounds.occupation, "occupation");
        }
        it
    }

    #[test]
    fn iterative_matches_the_hand_checked_models() {
        // The numbers of the tests above (by hand there), now from the sweeps as well.
        let mut b = LcmdpBuilder::new(3, &["length", "risk"]);
        b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0, 0.5]);
        b.add_choice(StateId::new(1), "go", &[(StateId::new(2), 1.0)], &[1.0, 0.25]);
        b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
        let m = b.build().unwrap();
        let goal = m.goal_mask().to_vec();
        let e = both(&m, &Policy::toward_goal(&m, None), &[&goal]);
        // A chain is solved exactly by one sweep in flow order: length 2, risk 0.75.
        assert!(close(e.costs[0], 2.0) && close(e.costs[1], 0.75) && close(e.reach_probabilities[0], 1.0), "{e:?}");
        assert_eq!(e.state_occupation, vec![1.0, 1.0, 1.0]);

        // pi(safe) = 1/2 on safe_or_fast: length 4/3, risk 2/3, Pr(goal 1) = 2/3, Pr(goal 2) = 1/3.
        let m = safe_or_fast();
        let pi =
            Policy::from_lists(&m, &[vec![(ChoiceId::new(0), 0.5), (ChoiceId::new(1), 0.5)], vec![], vec![]]).unwrap();
        let (g1, g2) = ([false, true, false], [false, false, true]);
        let e = both(&m, &pi, &[&g1, &g2]);
        assert!((e.costs[0] - 2.0 / 3.0).abs() < 1e-10 && (e.costs[1] - 4.0 / 3.0).abs() < 1e-10, "{e:?}");
        assert!((e.reach_probabilities[0] - 2.0 / 3.0).abs() < 1e-10);
        assert!((e.reach_probabilities[1] - 1.0 / 3.0).abs() < 1e-10);
        assert!(e.sweeps > 1 && e.error_bounds.costs[1] <= 1e-10 * 4.0 / 3.0, "{e:?}");

        // Initial mass 1/4 on goal 1: Pr(goal 1) = 1, risk 3/4.
        let mut parts = safe_or_fast().into_parts();
        parts.initial = vec![(StateId::new(0), 0.75), (StateId::new(1), 0.25)];
        let m = Lcmdp::from_parts(parts).unwrap();
        let pi = Policy::deterministic(&m, &[Some(ChoiceId::new(0)), None, None]).unwrap();
        let e = both(&m, &pi, &[&[false, true, false]]);
        assert!(close(e.reach_probabilities[0], 1.0) && close(e.costs[0], 0.75), "{e:?}");

        // Geometric retries: 2 steps, state 0 occupied twice.
        let mut b = LcmdpBuilder::new(2, &["length"]);
        b.add_choice(StateId::new(0), "retry", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[1.0]);
        b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
        let m = b.build().unwrap();
        let e = both(&m, &Policy::toward_goal(&m, None), &[]);
        assert!(close(e.costs[0], 2.0) && close(e.state_occupation[0], 2.0), "{e:?}");
    }

    #[test]
    fn iterative_reports_improper_policies() {
        let m = looping();
        let pi =
            Policy::deterministic(&m, &[Some(ChoiceId::new(0)), Some(ChoiceId::new(1)), Some(ChoiceId::new(4)), None])
                .unwrap();
        for method in [EvalMethod::Lu, EvalMethod::Iterative, EvalMethod::Auto] {
            assert_eq!(evaluate_with(&m, &pi, &[], &with(method)).unwrap_err(), Error::Improper { state: 1 });
        }
    }

    #[test]
    fn auto_uses_the_lu_up_to_the_threshold() {
        let m = safe_or_fast();
        let pi = Policy::toward_goal(&m, None);
        assert_eq!(evaluate(&m, &pi, &[]).unwrap().method, EvalMethod::Lu);
        let small = EvalSettings { lu_max_states: 0, ..EvalSettings::default() };
        let e = evaluate_with(&m, &pi, &[], &small).unwrap();
        assert_eq!((e.method, e.system_size), (EvalMethod::Iterative, 1));
        assert!(e.sweeps >= 2, "{e:?}");
    }

    #[test]
    fn sweep_limit_and_bad_settings_are_errors() {
        // Two states that bounce between each other (1/2) or end (1/2): y0 = 1 + y1 / 2, y1 = y0 / 2, i.e.
        // y = (4/3, 2/3). One Gauss-Seidel sweep cannot resolve the cycle, so a limit of one sweep is an error
        // whose message says how far the bound got; with enough sweeps the values are the closed form.
        let mut b = LcmdpBuilder::new(3, &["length"]);
        b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 0.5), (StateId::new(2), 0.5)], &[1.0]);
        b.add_choice(StateId::new(1), "go", &[(StateId::new(0), 0.5), (StateId::new(2), 0.5)], &[1.0]);
        b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
        let m = b.build().unwrap();
        let pi = Policy::toward_goal(&m, None);
        let one = EvalSettings { method: EvalMethod::Iterative, max_sweeps: 1, ..EvalSettings::default() };
        let err = evaluate_with(&m, &pi, &[], &one).unwrap_err();
        assert!(matches!(err, Error::NotConverged { sweeps: 1, size: 2, .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains("did not converge within 1 sweeps") && msg.contains("bound reached"), "{msg}");
        let e = evaluate_with(&m, &pi, &[], &with(EvalMethod::Iterative)).unwrap();
        assert!((e.state_occupation[0] - 4.0 / 3.0).abs() < 1e-10 && (e.costs[0] - 2.0).abs() < 2e-10, "{e:?}");
        for (tol, sweeps) in [(0.0, 10), (f64::NAN, 10), (1e-10, 0)] {
            let bad = EvalSettings { tol, max_sweeps: sweeps, ..EvalSettings::default() };
            assert!(matches!(evaluate_with(&m, &pi, &[], &bad), Err(Error::Settings { .. })), "{tol} {sweeps}");
        }
    }

    #[test]
    fn terrain_product_iterative_agrees_with_lu_and_ignores_threads() {
        // A 24 x 24 terrain with three chained layers (1728 states), evaluated both ways.
        let (m, acc) = testkit::layered_terrain(24, 3);
        let pi = Policy::toward_goal(&m, None);
        let e = both(&m, &pi, &[&acc]);
        assert!((e.absorption_probability - 1.0).abs() < 1e-9 && e.error_bounds.steps_residual <= 1e-6);
        // Every path crosses both bands (columns 12 and 6) on its way to the goal column 0, so it ends in the
        // last layer's goal. Transient states reached: layer 0 right of its band (columns 13..23, 11 x 24),
        // layer 1 from its entry column 12 back to the right of its band (columns 7..23, 17 x 24), and all of
        // layer 2 but its goal (24 x 24 - 1): 264 + 408 + 575 = 1247.
        assert_eq!(e.system_size, 11 * 24 + 17 * 24 + (24 * 24 - 1));
        // Bitwise the same on one and on two threads.
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| evaluate_with(&m, &pi, &[&acc], &with(EvalMethod::Iterative)).unwrap())
        };
        let (mut one, mut two) = (run(1), run(2));
        one.seconds = 0.0;
        two.seconds = 0.0;
        assert_eq!(one, two);
    }

    /// The sparse LU gives the same bits on one and two threads (faer's LU is run sequentially; with faer's
    /// default parallelism, 89,599 states here, the costs differ in the last digits).
    #[test]
    fn lu_ignores_threads() {
        let (m, acc) = testkit::layered_terrain(200, 3);
        let pi = Policy::toward_goal(&m, None);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut e = pool.install(|| evaluate_with(&m, &pi, &[&acc], &with(EvalMethod::Lu)).unwrap());
            e.seconds = 0.0;
            e
        };
        let (one, two) = (run(1), run(2));
        assert!(
            one == two,
            "1 vs 2 threads: costs {:?} vs {:?}, bounds {:?} vs {:?}",
            one.costs,
            two.costs,
            one.error_bounds,
            two.error_bounds
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 9), ..ProptestConfig::default() })]

        /// The sparse LU evaluation agrees with a dense Gaussian elimination written in the test, on random
        /// models and random policies; improper policies are reported with a state that really is stuck.
        #[test]
        fn lu_agrees_with_dense_gaussian_elimination(seed in any::<u64>()) {
            let m = random_model(seed, 7);
            let pi = random_policy(&m, seed ^ 0x5151);
            let targets: Vec<Vec<bool>> = (0..2)
                .map(|j| (0..m.num_states()).map(|s| m.is_goal(StateId::new(s)) && (s + j) % 2 == 0).collect())
                .collect();
            let masks: Vec<&[bool]> = targets.iter().map(|t| t.as_slice()).collect();
            let got = evaluate(&m, &pi, &masks);
            match dense_evaluate(&m, &pi, &masks) {
                Ok(want) => {
                    let got = got.unwrap_or_else(|e| panic!("{e} on {m:?} with {pi:?}"));
                    for (a, b) in got.costs.iter().zip(&want.costs) {
                        prop_assert!((a - b).abs() <= 1e-8 * (1.0 + b.abs()), "costs {:?} vs {:?} on {:?}", got.costs, want.costs, m);
                    }
                    for (a, b) in got.reach_probabilities.iter().zip(&want.reach_probabilities) {
                        prop_assert!((a - b).abs() <= 1e-8, "reach {:?} vs {:?}", got.reach_probabilities, want.reach_probabilities);
                    }
                    for (a, b) in got.state_occupation.iter().zip(&want.state_occupation) {
                        prop_assert!((a - b).abs() <= 1e-8 * (1.0 + b.abs()), "occupation {:?} vs {:?}", got.state_occupation, want.state_occupation);
                    }
                    prop_assert!((got.absorption_probability - 1.0).abs() < 1e-8);
                }
                Err(stuck) => match got {
                    Err(Error::Improper { state }) => prop_assert!(stuck.contains(&state), "{state} not in {stuck:?}"),
                    other => prop_assert!(false, "expected improper (stuck {:?}), got {:?}", stuck, other),
                },
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 10), ..ProptestConfig::default() })]

        /// The sweeps agree with the LU to 1e-9 on random models and random policies, and both methods'
        /// bounds cover their distance to an independent dense elimination, also when the sweeps stop early at
        /// a loose tolerance (where the bound is what says how far off they are).
        #[test]
        fn iterative_agrees_with_lu_within_its_bound(seed in any::<u64>(), loose in 1e-6f64..1e-2) {
            let m = random_model(seed, 9);
            let pi = random_policy(&m, seed ^ 0xA5A5);
            let targets: Vec<Vec<bool>> = (0..2)
                .map(|j| (0..m.num_states()).map(|s| m.is_goal(StateId::new(s)) && (s + j) % 2 == 0).collect())
                .collect();
            let masks: Vec<&[bool]> = targets.iter().map(|t| t.as_slice()).collect();
            let Ok(want) = dense_evaluate(&m, &pi, &masks) else {
                let got = evaluate_with(&m, &pi, &masks, &with(EvalMethod::Iterative));
                prop_assert!(matches!(got, Err(Error::Improper { .. })), "{:?}", got);
                return Ok(());
            };
            let lu = evaluate_with(&m, &pi, &masks, &with(EvalMethod::Lu)).unwrap();
            let it = evaluate_with(&m, &pi, &masks, &with(EvalMethod::Iterative)).unwrap();
            let early = EvalSettings { method: EvalMethod::Iterative, tol: loose, ..EvalSettings::default() };
            let rough = evaluate_with(&m, &pi, &masks, &early).unwrap();
            for (k, w) in want.costs.iter().enumerate() {
                prop_assert!((lu.costs[k] - it.costs[k]).abs() <= 1e-9 * w.abs().max(1.0), "{:?} vs {:?}", lu.costs, it.costs);
                for e in [&lu, &it, &rough] {
                    // 1e-12 slack: the dense reference has rounding of its own.
                    prop_assert!((e.costs[k] - w).abs() <= e.error_bounds.costs[k] + 1e-12 * w.abs().max(1.0),
                        "{:?} cost {}: {} vs dense {}, bound {:e}", e.method, k, e.costs[k], w, e.error_bounds.costs[k]);
                }
                prop_assert!(rough.error_bounds.costs[k] <= loose * rough.costs[k].abs().max(1.0));
            }
            for (j, w) in want.reach_probabilities.iter().enumerate() {
                prop_assert!((lu.reach_probabilities[j] - it.reach_probabilities[j]).abs() <= 1e-9);
                for e in [&lu, &it, &rough] {
                    prop_assert!((e.reach_probabilities[j] - w).abs() <= e.error_bounds.reach_probabilities[j] + 1e-12,
                        "{:?} reach {}: {} vs dense {}", e.method, j, e.reach_probabilities[j], w);
                }
            }
            for (s, w) in want.state_occupation.iter().enumerate() {
                prop_assert!((lu.state_occupation[s] - it.state_occupation[s]).abs() <= 1e-9 * w.abs().max(1.0));
                for e in [&lu, &it, &rough] {
                    prop_assert!((e.state_occupation[s] - w).abs() <= e.error_bounds.occupation + 1e-12 * w.abs().max(1.0),
                        "{:?} occupation {}: {} vs dense {}", e.method, s, e.state_occupation[s], w);
                }
            }
            let steps: f64 = (0..m.num_states()).filter(|&s| !m.is_goal(StateId::new(s))).map(|s| want.state_occupation[s]).sum();
            for e in [&lu, &it, &rough] {
                prop_assert!((e.expected_steps(&m) - steps).abs() <= e.error_bounds.expected_steps + 1e-12 * steps.max(1.0));
                prop_assert!((e.absorption_probability - 1.0).abs() <= e.error_bounds.absorption_probability + 1e-12);
            }
        }
    }
}
