//! Exact evaluation of a stationary randomized policy: the occupation measure of the induced absorbing Markov
//! chain, by one sparse LU solve.

use std::time::Instant;

use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use lcmdp::{Lcmdp, Policy, StateId};

use crate::Error;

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
                    choice: c.0,
                    start: range.start as u32,
                    end: range.end as u32,
                });
            }
            if model.successors(c).0.is_empty() {
                return Err(Error::EmptyRow { state: s as u32, choice: c.0 });
            }
        }
    }
    Ok(())
}

/// Evaluates `policy` on `model` exactly.
///
/// The policy induces an absorbing Markov chain. With `T` the transient states reachable under the policy from
/// the support of the initial distribution `beta` and `P_pi(x, x') = sum_a pi(a|x) P(x'|x,a)` restricted to
/// `T`, the expected occupation `y` solves `(I - P_pi)^T y = beta|_T` (one sparse LU factorisation, faer).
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
/// backward search before factorising, so the system solved is always nonsingular in exact arithmetic);
/// [`Error::Factorization`] / [`Error::Singular`] if the LU fails numerically.
///
/// # Complexity
/// Linear in the transitions used by the policy, plus the sparse LU (fill-in dependent; grid-like products
/// of millions of states factorise in seconds).
pub fn evaluate(model: &Lcmdp, policy: &Policy, targets: &[&[bool]]) -> Result<Evaluation, Error> {
    let start = Instant::now();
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

    // 1. Forward search from the initial support along the policy's transitions.
    let goal = model.goal_mask();
    let mut reached = vec![false; n];
    let mut stack: Vec<u32> = Vec::new();
    for &(s, p) in model.initial() {
        if p > 0.0 && !std::mem::replace(&mut reached[s.as_usize()], true) {
            stack.push(s.0);
        }
    }
    while let Some(s) = stack.pop() {
        if goal[s as usize] {
            continue;
        }
        for (c, _) in policy.entries(StateId(s)) {
            let (ts, ps) = model.successors(c);
            for (&t, &p) in ts.iter().zip(ps) {
                if p > 0.0 && !std::mem::replace(&mut reached[t as usize], true) {
                    stack.push(t);
                }
            }
        }
    }

    // Local numbering of the reachable transient states, in state order.
    let mut local = vec![u32::MAX; n];
    let mut states: Vec<u32> = Vec::new();
    for s in 0..n {
        if reached[s] && !goal[s] {
            local[s] = states.len() as u32;
            states.push(s as u32);
        }
    }
    let m = states.len();

    // 2. The columns of A = (I - P_pi)^T: column i holds -P_pi(i -> t) at row local[t], plus 1 on the diagonal.
    //    Alongside, the one-step quantities that the occupation is weighted with.
    let num_costs = model.cost_names().len();
    let costs = model.costs();
    let mut col_ptr: Vec<u32> = Vec::with_capacity(m + 1);
    col_ptr.push(0);
    let mut row_idx: Vec<u32> = Vec::new();
    let mut values: Vec<f64> = Vec::new();
    let mut step_cost = vec![0.0; m * num_costs];
    let mut step_reach = vec![0.0; m * targets.len()];
    let mut step_absorb = vec![0.0; m];
    // Reverse edges among transient states (for the backward search), and "has an edge into a goal".
    let mut rev_count = vec![0u32; m + 1];
    let mut exits = vec![false; m];
    let mut scratch: Vec<(u32, f64)> = Vec::new();
    for (i, &s) in states.iter().enumerate() {
        scratch.clear();
        scratch.push((i as u32, 1.0));
        for (c, pa) in policy.entries(StateId(s)) {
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
                            step_reach[i * targets.len() + j] += w;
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
                if r != i as u32 {
                    rev_count[r as usize + 1] += 1;
                }
                last = r;
            }
        }
        col_ptr.push(row_idx.len() as u32);
    }

    // 3. Backward search on the induced graph: which reachable transient states can reach a goal.
    for i in 0..m {
        rev_count[i + 1] += rev_count[i];
    }
    let mut fill = rev_count.clone();
    let mut rev = vec![0u32; rev_count[m] as usize];
    for i in 0..m {
        for &r in &row_idx[col_ptr[i] as usize..col_ptr[i + 1] as usize] {
            if r != i as u32 {
                rev[fill[r as usize] as usize] = i as u32;
                fill[r as usize] += 1;
            }
        }
    }
    let mut good = exits.clone();
    let mut stack: Vec<u32> = (0..m as u32).filter(|&i| good[i as usize]).collect();
    while let Some(t) = stack.pop() {
        for &i in &rev[rev_count[t as usize] as usize..rev_count[t as usize + 1] as usize] {
            if !std::mem::replace(&mut good[i as usize], true) {
                stack.push(i);
            }
        }
    }
    if let Some(i) = good.iter().position(|&g| !g) {
        return Err(Error::Improper { state: states[i] });
    }

    // 4. Solve A y = beta|_T.
    let mut beta = vec![0.0; m];
    let mut beta_reach = vec![0.0; targets.len()];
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
            beta[local[s.as_usize()] as usize] += p;
        }
    }
    let mut y = vec![0.0; m];
    let mut residual = 0.0;
    if m > 0 {
        let symbolic = SymbolicSparseColMat::new_checked(m, m, col_ptr, None, row_idx);
        let a = SparseColMat::<u32, f64>::new(symbolic, values);
        let lu = a.sp_lu().map_err(|e| Error::Factorization { size: m, reason: format!("{e:?}") })?;
        let mut rhs = Mat::<f64>::from_fn(m, 1, |i, _| beta[i]);
        lu.solve_in_place(rhs.as_mut());
        for (i, yi) in y.iter_mut().enumerate() {
            let v = rhs[(i, 0)];
            if !v.is_finite() {
                return Err(Error::Singular { state: states[i], value: v, size: m });
            }
            // Occupations are non-negative; clamp rounding noise below zero.
            *yi = v.max(0.0);
        }
        // Residual of A y - beta, column by column.
        let mut r: Vec<f64> = beta.iter().map(|&b| -b).collect();
        let (cp, ri, vals) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
        for (i, &yi) in y.iter().enumerate() {
            for e in cp[i] as usize..cp[i + 1] as usize {
                r[ri[e] as usize] += vals[e] * yi;
            }
        }
        residual = r.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
    }

    // 5. Weight the one-step quantities with the occupation.
    let mut out_costs = vec![0.0; num_costs];
    let mut reach = beta_reach;
    let mut absorb = beta_goal;
    let mut occupation = vec![0.0; n];
    for (i, &yi) in y.iter().enumerate() {
        occupation[states[i] as usize] = yi;
        for k in 0..num_costs {
            out_costs[k] += yi * step_cost[i * num_costs + k];
        }
        for (j, r) in reach.iter_mut().enumerate() {
            *r += yi * step_reach[i * targets.len() + j];
        }
        absorb += yi * step_absorb[i];
    }
    // Goal states: the probability of being absorbed there (initial mass plus inflow).
    for &(s, p) in model.initial() {
        if goal[s.as_usize()] {
            occupation[s.as_usize()] += p;
        }
    }
    for (i, &s) in states.iter().enumerate() {
        if y[i] == 0.0 {
            continue;
        }
        for (c, pa) in policy.entries(StateId(s)) {
            let (ts, ps) = model.successors(c);
            for (&t, &p) in ts.iter().zip(ps) {
                if goal[t as usize] {
                    occupation[t as usize] += y[i] * pa * p;
                }
            }
        }
    }
    Ok(Evaluation {
        costs: out_costs,
        reach_probabilities: reach,
        absorption_probability: absorb,
        state_occupation: occupation,
        system_size: m,
        residual,
        seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::{dense_evaluate, random_model, random_policy};
    use lcmdp::{ChoiceId, LcmdpBuilder};
    use proptest::prelude::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + b.abs())
    }

    #[test]
    fn chain_costs_add_up() {
        // 0 -> 1 -> 2 (goal), one action each: by hand, length 1 + 1 = 2, risk 0.5 + 0.25 = 0.75, every state
        // visited exactly once.
        let mut b = LcmdpBuilder::new(3, &["length", "risk"]);
        b.add_choice(StateId(0), "go", &[(StateId(1), 1.0)], &[1.0, 0.5]);
        b.add_choice(StateId(1), "go", &[(StateId(2), 1.0)], &[1.0, 0.25]);
        b.set_goal(StateId(2)).set_initial(&[(StateId(0), 1.0)]);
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
        b.add_choice(StateId(0), "retry", &[(StateId(0), 0.5), (StateId(1), 0.5)], &[1.0]);
        b.set_goal(StateId(1)).set_initial(&[(StateId(0), 1.0)]);
        let m = b.build().unwrap();
        let e = evaluate(&m, &Policy::toward_goal(&m, None), &[]).unwrap();
        assert!(close(e.costs[0], 2.0) && close(e.state_occupation[0], 2.0), "{e:?}");
        assert!(close(e.state_occupation[1], 1.0));
        assert!(e.residual < 1e-12);
    }

    /// `safe` goes to goal 1 at risk 1; `fast` reaches goal 2 with probability 1/2 at risk 0, else stays.
    fn safe_or_fast() -> Lcmdp {
        let mut b = LcmdpBuilder::new(3, &["risk", "length"]);
        b.add_choice(StateId(0), "safe", &[(StateId(1), 1.0)], &[1.0, 1.0]);
        b.add_choice(StateId(0), "fast", &[(StateId(0), 0.5), (StateId(2), 0.5)], &[0.0, 1.0]);
        b.set_goal(StateId(1)).set_goal(StateId(2)).set_initial(&[(StateId(0), 1.0)]);
        b.build().unwrap()
    }

    #[test]
    fn randomized_policy_closed_form() {
        // pi(safe) = q = 1/2. Per step the robot stays with probability (1-q)/2 = 1/4, so state 0 is occupied
        // y = 1 / (1 - 1/4) = 4/3 times: length 4/3, risk y q = 2/3, Pr(goal 1) = y q = 2/3,
        // Pr(goal 2) = y (1-q)/2 = 1/3.
        let m = safe_or_fast();
        let pi = Policy::from_lists(&m, &[vec![(ChoiceId(0), 0.5), (ChoiceId(1), 0.5)], vec![], vec![]]).unwrap();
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
        parts.initial = vec![(StateId(0), 0.75), (StateId(1), 0.25)];
        let m = Lcmdp::from_parts(parts).unwrap();
        let pi = Policy::deterministic(&m, &[Some(ChoiceId(0)), None, None]).unwrap();
        let e = evaluate(&m, &pi, &[&[false, true, false]]).unwrap();
        assert!(close(e.reach_probabilities[0], 1.0) && close(e.costs[0], 0.75), "{e:?}");
        assert!(close(e.state_occupation[1], 1.0));
    }

    /// 0 -> {1, goal}; state 1 can `loop` forever or `exit` to the goal; state 2 (unreachable) only loops
    /// back to itself or exits.
    fn looping() -> Lcmdp {
        let mut b = LcmdpBuilder::new(4, &["length"]);
        b.add_choice(StateId(0), "go", &[(StateId(1), 0.5), (StateId(3), 0.5)], &[1.0]);
        b.add_choice(StateId(1), "loop", &[(StateId(1), 1.0)], &[1.0]);
        b.add_choice(StateId(1), "exit", &[(StateId(3), 1.0)], &[1.0]);
        b.add_choice(StateId(2), "loop", &[(StateId(2), 1.0)], &[1.0]);
        b.add_choice(StateId(2), "exit", &[(StateId(3), 1.0)], &[1.0]);
        b.set_goal(StateId(3)).set_initial(&[(StateId(0), 1.0)]);
        b.build().unwrap()
    }

    #[test]
    fn improper_policy_names_the_stuck_state() {
        let m = looping();
        // Looping in state 1 (reachable): improper, and state 1 is the one named.
        let pi = Policy::deterministic(&m, &[Some(ChoiceId(0)), Some(ChoiceId(1)), Some(ChoiceId(4)), None]).unwrap();
        let err = evaluate(&m, &pi, &[]).unwrap_err();
        assert_eq!(err, Error::Improper { state: 1 });
        assert_eq!(err.to_string(), "the policy never reaches a goal from state 1 (reachable under the policy)");
        // Looping in state 2, which the policy never reaches, is fine: by hand, steps 1 + 1/2 = 1.5.
        let pi = Policy::deterministic(&m, &[Some(ChoiceId(0)), Some(ChoiceId(2)), Some(ChoiceId(3)), None]).unwrap();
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
        b.add_choice(StateId(0), "a", &[(StateId(3), 1.0)], &[1.0]);
        b.add_choice(StateId(0), "b", &[(StateId(3), 1.0)], &[1.0]);
        b.add_choice(StateId(0), "c", &[(StateId(3), 1.0)], &[1.0]);
        b.add_choice(StateId(1), "a", &[(StateId(3), 1.0)], &[1.0]);
        b.add_choice(StateId(2), "a", &[(StateId(3), 1.0)], &[1.0]);
        b.set_goal(StateId(3)).set_initial(&[(StateId(0), 1.0)]);
        let wide = b.build().unwrap();
        let foreign = Policy::deterministic(&wide, &[Some(ChoiceId(2)), Some(ChoiceId(3)), Some(ChoiceId(4)), None]);
        let err = evaluate(&m, &foreign.unwrap(), &[]).unwrap_err();
        assert_eq!(err, Error::ForeignChoice { state: 0, choice: 2, start: 0, end: 1 });
        assert!(err.to_string().contains("choices of state 0 are 0..1"), "{err}");
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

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
}
