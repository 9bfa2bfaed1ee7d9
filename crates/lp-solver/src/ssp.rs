//! The problem's MDP as a stochastic shortest-path (SSP) problem: a compact copy of the kept choices in sweep
//! order, and the kernels the decomposition runs on it (Gauss-Seidel value iteration, proper greedy policies,
//! occupation measures of deterministic policies, the certified Lagrangian value).
//!
//! # Slots
//! Values live in one array of `n + goals + 1` slots: the `n` transient states of the solve (numbered in
//! breadth-first order of their hop distance to a terminal, closest first), one slot per goal state of the
//! model, and one *sink* slot for the mass that a kept choice sends to a transient state outside the LP (the
//! LP ignores that mass: it leaves without cost and without reaching a target, see [`crate::LpProblem`]).
// Slot-indexed loops over several parallel arrays read better with the index.
#![allow(clippy::needless_range_loop)]

use std::borrow::Cow;
use std::ops::Range;

use lcmdp::{ChoiceId, CostId, Lcmdp, StateId};
use prune::{Csr, Reverse};

use crate::index::{LpIndex, NONE};

/// Pricing costs at most this fraction of the largest are zero for the choice of method (a master price of
/// 1e-16 would otherwise pass for a cost and wreck the certificate's `kappa`).
pub(crate) const ZERO_COST: f64 = 1e-12;

/// From this many transient slots on, value iteration sweeps the two halves of the slots on two threads at
/// once (rayon), each half reading the other's values from the start of the sweep (Gauss-Seidel within a half,
/// Jacobi between them). The split depends only on the size, so the results do not depend on the number of
/// threads. On the 300 x 300 terrain the whole solve took 12.0 s this way against 14.8 s with one block.
pub(crate) const PARALLEL_SLOTS: usize = 100_000;

/// Sweeps of the greedy policy alone after each Bellman sweep of value iteration (modified policy iteration).
/// On the 300 x 300 terrain, in one run: 0 (plain value iteration) 45.4 s and 4,583 sweeps, 16: 25.1 s and
/// 6,614 sweeps, 32: 20.3 s and 9,615 sweeps for the whole solve.
const POLICY_SWEEPS: usize = 16;

/// Unknown `t` during a pass over one block of unknowns: from `own` (the block's values, the first of them
/// unknown `offset`) if `t` is in the block, else from `prev` (the values at the start of the sweep).
#[inline]
fn block_read(own: &[f64], offset: usize, prev: &[f64], t: usize) -> f64 {
    if t.wrapping_sub(offset) < own.len() { own[t - offset] } else { prev[t] }
}

/// A deterministic policy's system `x = rhs + P x` in Gauss-Seidel form (rows in slot order, self-loops solved
/// out): row `i` reads `x[col[e]]` with weight `val[e]` for `e` in `ptr[i]..ptr[i + 1]`.
struct PolicySystem {
    ptr: Vec<u32>,
    col: Vec<u32>,
    val: Vec<f64>,
    rhs: Vec<f64>,
}

impl PolicySystem {
    /// `k` Gauss-Seidel sweeps in place, in increasing slot order. From [`PARALLEL_SLOTS`] slots on, the two
    /// halves are swept at once on two threads, each reading the other's values from the start of the sweep
    /// (as [`Ssp::value_iteration`] does).
    fn sweeps(&self, x: &mut [f64], k: usize) {
        let n = self.rhs.len();
        if n < PARALLEL_SLOTS {
            for _ in 0..k {
                self.sweep_block(0..n, x, &[]);
            }
            return;
        }
        let mid = n / 2;
        let mut prev = x.to_vec();
        for _ in 0..k {
            prev.copy_from_slice(x);
            let (lo, hi) = x.split_at_mut(mid);
            let prev = &prev;
            rayon::join(|| self.sweep_block(0..mid, lo, prev), || self.sweep_block(mid..n, hi, prev));
        }
    }

    /// One Gauss-Seidel pass over the rows `range`, updating `own` (the unknowns `range`) in place and reading
    /// every other unknown from `prev`.
    fn sweep_block(&self, range: Range<usize>, own: &mut [f64], prev: &[f64]) {
        let offset = range.start;
        for i in range {
            let mut acc = self.rhs[i];
            for e in self.ptr[i] as usize..self.ptr[i + 1] as usize {
                let t = self.col[e] as usize;
                let x = block_read(own, offset, prev, t);
                acc += self.val[e] * x;
            }
            own[i - offset] = acc;
        }
    }
}

/// A deterministic policy's occupation equations `x_i = stay_i (beta_i + sum_k prob_k x_{from_k})` for `k` in
/// `ptr[i]..ptr[i + 1]` (incoming transitions, self-loops solved out), with the unknowns in the order of their
/// sweep (see [`Ssp::occupation`]).
struct Inflow<'a> {
    ptr: Vec<u32>,
    from: Vec<u32>,
    prob: Vec<f64>,
    stay: Vec<f64>,
    beta: Cow<'a, [f64]>,
}

impl Inflow<'_> {
    /// One Gauss-Seidel pass over the unknowns `range` in decreasing order, updating `own` (the unknowns
    /// `range`) in place and reading every other unknown from `prev`. Returns the largest change and the largest
    /// value (at least 1); a change that is not finite means the policy is not proper.
    fn sweep_block(&self, range: Range<usize>, own: &mut [f64], prev: &[f64]) -> (f64, f64) {
        let (mut change, mut scale) = (0.0f64, 1.0f64);
        let offset = range.start;
        for i in range.rev() {
            let mut inflow = self.beta[i];
            for k in self.ptr[i] as usize..self.ptr[i + 1] as usize {
                let t = self.from[k] as usize;
                let x = block_read(own, offset, prev, t);
                inflow += self.prob[k] * x;
            }
            let xi = inflow * self.stay[i];
            if !xi.is_finite() {
                return (f64::INFINITY, scale);
            }
            change = change.max((xi - own[i - offset]).abs());
            scale = scale.max(xi);
            own[i - offset] = xi;
        }
        (change, scale)
    }
}

/// Self-loop probabilities at least this close to 1 make a choice a pure self-loop (never proper).
const PURE_LOOP: f64 = 1.0 - 1e-12;

/// The kept part of the model, restricted to the states from which a terminal slot can be reached.
///
/// # Invariants
/// - every choice's transitions lead to transient slots (`< n`), goal slots or the sink; self-loops are not in
///   the lists but in `self_p`;
/// - from every transient state some choice sequence reaches a terminal slot with positive probability;
/// - state `i`'s choices have at least one successor slot `< i` or terminal (the breadth-first numbering).
pub(crate) struct Ssp {
    /// Transient states of the solve.
    pub(crate) n: usize,
    /// Model state of each transient slot.
    pub(crate) state: Vec<u32>,
    /// Slot of each model state (transient slots only; others `NONE`).
    slot_of_state: Vec<u32>,

    /// Choice range of each transient slot: `ch_ptr[i]..ch_ptr[i + 1]`.
    pub(crate) ch_ptr: Vec<u32>,
    /// Model choice of each local choice.
    pub(crate) ch_model: Vec<u32>,
    /// Transition range of each local choice.
    tr_ptr: Vec<u32>,
    /// Successor slot of each transition.
    tr_to: Vec<u32>,
    /// Probability of each transition.
    tr_p: Vec<f64>,
    /// Self-loop probability of each local choice.
    self_p: Vec<f64>,
    /// The transposed graph of the transient slots: the local choices with a transition into each, and the
    /// slot of every local choice.
    rev: Reverse,
    /// Model state of each goal slot.
    pub(crate) goals: Vec<u32>,
    /// Number of costs, and the costs of each local choice (`nk` per choice).
    pub(crate) nk: usize,
    costs: Vec<f64>,
    /// Initial mass per transient slot and per goal slot.
    beta: Vec<f64>,
    beta_goal: Vec<f64>,
    /// Initial mass on transient states in the LP from which no terminal can be reached (the LP is then
    /// infeasible).
    pub(crate) stuck_initial: f64,
}

/// What an occupation measure says about a deterministic policy.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Values {
    /// `E[sum C_k]` for every cost of the model.
    pub(crate) costs: Vec<f64>,
    /// Probability of absorption in each goal slot.
    pub(crate) goal_mass: Vec<f64>,
}

impl Ssp {
    /// The SSP of the LP's kept choices (`index`).
    pub(crate) fn new(model: &Lcmdp, index: &LpIndex) -> Ssp {
        let ns = model.num_states();
        let in_lp = |s: usize| index.state_row[s] != NONE;
        let mut allowed: Vec<bool> = (0..model.num_choices()).map(|c| index.choice_var[c] != NONE).collect();
        // Fixpoint: `alive` = in-LP states that can reach a terminal (goal, or a state outside the LP) through
        // allowed choices; choices that risk a non-alive in-LP state are disallowed.
        let reverse = Reverse::new(Csr::of(model));
        let (order, alive) = loop {
            let (order, reached) = prune::backward_order(&reverse, |s| !in_lp(s), |c| allowed[c]);
            let alive: Vec<bool> = (0..ns).map(|s| in_lp(s) && reached[s]).collect();
            let mut changed = false;
            for s in (0..ns).filter(|&s| in_lp(s)) {
                for c in model.choice_range(StateId::new(s)) {
                    if !allowed[c] {
                        continue;
                    }
                    let (ts, ps) = model.successors(ChoiceId::new(c));
                    let bad = !alive[s]
                        || ts.iter().zip(ps).any(|(&t, &p)| p > 0.0 && in_lp(t as usize) && !alive[t as usize]);
                    if bad {
                        allowed[c] = false;
                        changed = true;
                    }
                }
            }
            if !changed {
                break (order, alive);
            }
        };
        let n = order.len();
        let goals: Vec<u32> = (0..ns as u32).filter(|&s| model.is_goal(StateId::new(s as usize))).collect();
        let sink = (n + goals.len()) as u32;
        let mut slot = vec![sink; ns];
        for (i, &s) in order.iter().enumerate() {
            slot[s as usize] = i as u32;
        }
        for (g, &s) in goals.iter().enumerate() {
            slot[s as usize] = (n + g) as u32;
        }
        let nk = model.cost_names().len();
        let mut slot_of_state = vec![NONE; ns];
        for (i, &st) in order.iter().enumerate() {
            slot_of_state[st as usize] = i as u32;
        }
        let mut ssp = Ssp {
            n,
            state: order,
            slot_of_state,

            ch_ptr: Vec::with_capacity(n + 1),
            ch_model: Vec::new(),
            tr_ptr: vec![0],
            tr_to: Vec::new(),
            tr_p: Vec::new(),
            self_p: Vec::new(),
            rev: Reverse::default(),
            goals,
            nk,
            costs: Vec::new(),
            beta: vec![0.0; n],
            beta_goal: Vec::new(),
            stuck_initial: 0.0,
        };
        ssp.ch_ptr.push(0);
        for i in 0..n {
            let s = ssp.state[i] as usize;
            for c in model.choice_range(StateId::new(s)).filter(|&c| allowed[c]) {
                let (ts, ps) = model.successors(ChoiceId::new(c));
                let mut self_p = 0.0;
                for (&t, &p) in ts.iter().zip(ps) {
                    if p == 0.0 {
                        continue;
                    }
                    if t as usize == s {
                        self_p += p;
                    } else {
                        ssp.tr_to.push(slot[t as usize]);
                        ssp.tr_p.push(p);
                    }
                }
                ssp.tr_ptr.push(ssp.tr_to.len() as u32);
                ssp.self_p.push(self_p);
                ssp.ch_model.push(c as u32);
                ssp.costs.extend((0..nk).map(|k| model.cost(ChoiceId::new(c), CostId::new(k))));
            }
            ssp.ch_ptr.push(ssp.ch_model.len() as u32);
        }
        ssp.beta_goal = vec![0.0; ssp.goals.len()];
        for &(s, p) in model.initial() {
            let s = s.as_usize();
            let k = slot[s] as usize;
            if model.is_goal(StateId::new(s)) {
                ssp.beta_goal[k - n] += p;
            } else if k < n {
                ssp.beta[k] += p;
            } else if in_lp(s) && !alive[s] {
                ssp.stuck_initial += p;
            }
        }
        ssp.rev = Reverse::new(ssp.graph());
        ssp
    }

    /// Number of value slots (`n + goals + 1`).
    pub(crate) fn slots(&self) -> usize {
        self.n + self.goals.len() + 1
    }

    /// Number of local choices.
    pub(crate) fn num_choices(&self) -> usize {
        self.ch_model.len()
    }

    /// `sum_k weights[k] * C_k` for every local choice (the pricing cost).
    pub(crate) fn combined_cost(&self, weights: &[f64]) -> Vec<f64> {
        self.costs.chunks_exact(self.nk.max(1)).map(|c| c.iter().zip(weights).map(|(a, w)| a * w).sum()).collect()
    }

    /// Cost `k` of local choice `c`.
    pub(crate) fn cost(&self, c: usize, k: usize) -> f64 {
        self.costs[c * self.nk + k]
    }

    /// `Q(c) = cc[c] + sum P v`, self-loop included (the plain Bellman term).
    #[inline]
    fn q_plain(&self, cc: &[f64], v: &[f64], c: usize, vi: f64) -> f64 {
        let mut q = cc[c] + self.self_p[c] * vi;
        for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
            q += self.tr_p[e] * v[self.tr_to[e] as usize];
        }
        q
    }

    /// `Q(c)` with the self-loop solved out: `(cc[c] + sum_{t != s} P v(t)) / (1 - P(s|c))`; infinite for a pure
    /// self-loop.
    #[inline]
    fn q_solved(&self, cc: &[f64], v: &[f64], c: usize) -> f64 {
        let sp = self.self_p[c];
        if sp >= PURE_LOOP {
            return f64::INFINITY;
        }
        let mut q = cc[c];
        for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
            q += self.tr_p[e] * v[self.tr_to[e] as usize];
        }
        q / (1.0 - sp)
    }

    /// Gauss-Seidel value iteration for `v = min_c (cc + P v)` on the transient slots (terminal slots of `v` are
    /// fixed by the caller), in slot order and backward in turn. Stops when a sweep changes no value by more than
    /// `tol * max(1, max |v|)`; returns the number of sweeps, or `None` if `max_sweeps` passed first.
    ///
    /// Started below the fixed point (for example at `min terminal` with `cc >= 0`) every sweep stays below it
    /// and `v <= T v` holds throughout: each iterate is then feasible for the dual LP. With zero-cost choices,
    /// pass their end components (`mecs`): each is updated as one state (its best exit), which is what makes the
    /// iteration from below climb to the optimum over proper policies instead of stalling in a cycle.
    ///
    /// With every cost positive each Bellman sweep is followed by [`POLICY_SWEEPS`] sweeps of its greedy policy
    /// alone (modified policy iteration, always in slot order); the count returned includes them.
    pub(crate) fn value_iteration(
        &self,
        cc: &[f64],
        v: &mut [f64],
        tol: f64,
        max_sweeps: usize,
        mecs: Option<&Mecs>,
    ) -> Option<usize> {
        if let Some(m) = mecs {
            return self.value_iteration_mecs(cc, v, tol, max_sweeps, m);
        }
        let n = self.n;
        // Large problems sweep two halves of the slots at once (see [`PARALLEL_SLOTS`]).
        let mid = if n >= PARALLEL_SLOTS { n / 2 } else { n };
        let mut prev = if mid < n { v.to_vec() } else { Vec::new() };
        let mut pick = vec![NONE; n];
        let (mut smallest, mut stalled) = (f64::INFINITY, 0);
        let mut sweeps = 0;
        // Policy sweeps only with every cost positive: started below the fixed point (zero-cost choices, see
        // above) they could overshoot it, and the caller then relies on the iterate being dual feasible.
        let policy_sweeps = if Self::positive_costs(cc) { POLICY_SWEEPS } else { 0 };
        let mut bellman = 0usize;
        while sweeps < max_sweeps {
            sweeps += 1;
            // Every other Bellman sweep runs backward: a better route that the slot order does not follow then
            // spreads along it in one sweep too, not one state per sweep. On the paper terrain in one run:
            // 300 x 300 5,306 -> 4,355 sweeps, 100 x 100 2,415 -> 1,874 (policy sweeps backward too: 5,501).
            let backward = bellman % 2 == 1;
            bellman += 1;
            let (change, scale) = if mid < n {
                prev.copy_from_slice(v);
                let (lo, hi) = v.split_at_mut(mid);
                let (plo, phi) = pick.split_at_mut(mid);
                let prev = &prev;
                let (a, b) = rayon::join(
                    || self.vi_block(cc, 0..mid, lo, plo, prev, backward),
                    || self.vi_block(cc, mid..n, hi, phi, prev, backward),
                );
                (a.0.max(b.0), a.1.max(b.1))
            } else {
                self.vi_block(cc, 0..n, v, &mut pick, &[], backward)
            };
            if change <= tol * scale {
                return Some(sweeps);
            }
            // At the rounding floor the change stops shrinking: that is as converged as doubles get.
            if change < smallest {
                smallest = change;
                stalled = 0;
            } else {
                stalled += 1;
                if stalled >= 8 && change <= 1e-12 * scale {
                    return Some(sweeps);
                }
            }
            if policy_sweeps == 0 || sweeps >= max_sweeps || pick.contains(&NONE) {
                continue;
            }
            // Modified policy iteration: sweeps of the greedy policy of this sweep alone, stored compactly in
            // sweep order (about a quarter of a Bellman sweep's reads each), then the Bellman operator again.
            // Only the Bellman sweep decides convergence, so the stopping test (and what the certificate reads)
            // is unchanged.
            let sys = self.policy_system(cc, v, &pick);
            let k = policy_sweeps.min(max_sweeps - sweeps);
            let mut x = v[..n].to_vec();
            sys.sweeps(&mut x, k);
            sweeps += k;
            if x.iter().all(|v| v.is_finite()) {
                v[..n].copy_from_slice(&x);
            }
        }
        None
    }

    /// The system `v = c_pi + P_pi v` of the deterministic policy `pick` on the transient slots, self-loops
    /// solved out and terminal slots (read from `v`) moved into the right-hand side.
    fn policy_system(&self, cc: &[f64], v: &[f64], pick: &[u32]) -> PolicySystem {
        let n = self.n;
        let mut ptr = Vec::with_capacity(n + 1);
        ptr.push(0u32);
        let mut col = Vec::with_capacity(4 * n);
        let mut val = Vec::with_capacity(4 * n);
        let mut rhs = Vec::with_capacity(n);
        for i in 0..n {
            let c = pick[i] as usize;
            let d = 1.0 / (1.0 - self.self_p[c]);
            let mut b = cc[c];
            for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
                let t = self.tr_to[e] as usize;
                if t < n {
                    col.push(t as u32);
                    val.push(self.tr_p[e] * d);
                } else {
                    b += self.tr_p[e] * v[t];
                }
            }
            rhs.push(b * d);
            ptr.push(col.len() as u32);
        }
        PolicySystem { ptr, col, val, rhs }
    }

    /// One Gauss-Seidel pass of value iteration over the transient slots `range` (in decreasing order if
    /// `backward`), updating `own` (the values of those slots) in place and reading every other slot from `prev`
    /// (the values at the start of the sweep). Returns the largest change and the largest magnitude (at least 1).
    fn vi_block(
        &self,
        cc: &[f64],
        range: Range<usize>,
        own: &mut [f64],
        pick: &mut [u32],
        prev: &[f64],
        backward: bool,
    ) -> (f64, f64) {
        let offset = range.start;
        let (mut change, mut scale) = (0.0f64, 1.0f64);
        let mut row = |i: usize| {
            let mut best = f64::INFINITY;
            let mut bc = NONE;
            for c in self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize {
                let sp = self.self_p[c];
                if sp >= PURE_LOOP {
                    continue;
                }
                let mut q = cc[c];
                for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
                    let t = self.tr_to[e] as usize;
                    let x = block_read(own, offset, prev, t);
                    q += self.tr_p[e] * x;
                }
                let q = q / (1.0 - sp);
                if q < best {
                    best = q;
                    bc = c as u32;
                }
            }
            pick[i - offset] = bc;
            let slot = &mut own[i - offset];
            change = change.max((best - *slot).abs());
            scale = scale.max(best.abs());
            *slot = best;
        };
        if backward {
            range.rev().for_each(&mut row);
        } else {
            range.for_each(&mut row);
        }
        (change, scale)
    }

    /// [`Ssp::value_iteration`] with zero-cost end components, each updated as one state (full sweeps).
    fn value_iteration_mecs(&self, cc: &[f64], v: &mut [f64], tol: f64, max_sweeps: usize, m: &Mecs) -> Option<usize> {
        let (mut smallest, mut stalled) = (f64::INFINITY, 0);
        let mut seen = vec![0usize; m.first.len()];
        for sweep in 1..=max_sweeps {
            let mut change = 0.0f64;
            let mut scale = 1.0f64;
            for i in 0..self.n {
                let best = if m.class[i] != NONE {
                    let k = m.class[i] as usize;
                    if seen[k] == sweep {
                        continue;
                    }
                    seen[k] = sweep;
                    let best = m.best_exit(self, cc, v, k);
                    for &j in m.members(k) {
                        change = change.max((best - v[j as usize]).abs());
                        v[j as usize] = best;
                    }
                    scale = scale.max(best.abs());
                    continue;
                } else {
                    let mut best = f64::INFINITY;
                    for c in self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize {
                        let q = self.q_solved(cc, v, c);
                        if q < best {
                            best = q;
                        }
                    }
                    best
                };
                change = change.max((best - v[i]).abs());
                scale = scale.max(best.abs());
                v[i] = best;
            }
            if change <= tol * scale {
                return Some(sweep);
            }
            // At the rounding floor the change stops shrinking: that is as converged as doubles get.
            if change < smallest {
                smallest = change;
                stalled = 0;
            } else {
                stalled += 1;
                if stalled >= 8 && change <= 1e-12 * scale {
                    return Some(sweep);
                }
            }
        }
        None
    }

    /// A policy in local choices (one per slot) as model choices per model state (`u32::MAX` elsewhere).
    pub(crate) fn to_model(&self, pick: &[u32]) -> Vec<u32> {
        let mut out = vec![u32::MAX; self.slot_of_state.len()];
        for (i, &c) in pick.iter().enumerate() {
            out[self.state[i] as usize] = self.ch_model[c as usize];
        }
        out
    }

    /// The inverse of [`Ssp::to_model`].
    pub(crate) fn to_local(&self, pick: &[u32]) -> Vec<u32> {
        (0..self.n)
            .map(|i| {
                let mc = pick[self.state[i] as usize];
                let range = self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize;
                range.clone().find(|&c| self.ch_model[c] == mc).unwrap_or(range.start) as u32
            })
            .collect()
    }

    /// A Dijkstra-like estimate of the values for the costs `cc` (terminal values 0) and the transient slots in
    /// its order, closest first: a slot is settled at the smallest key over its choices, where a choice's key
    /// is `(cc + sum p D) / sum p` over its transitions into terminals and settled slots (the unsettled part of
    /// its row is taken to behave like the settled part). On a grid with slips this follows the optimal routes
    /// much more closely than the hop distance of [`Ssp::new`]: value iteration in this order spreads an
    /// improvement along a route in one sweep. Every slot has a choice with a transition to an earlier slot or
    /// a terminal, as in the hop order. Returns the order and the estimate `D` of every slot (in the current
    /// numbering; infinite for a slot never settled). `O(transitions log transitions)`; ties by slot.
    ///
    /// The estimate is no bound: mass that slips back to unsettled slots costs more than it assumes.
    pub(crate) fn estimate(&self, cc: &[f64]) -> (Vec<u32>, Vec<f64>) {
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;
        /// A key ordered by `total_cmp`.
        #[derive(PartialEq)]
        struct Key(f64);
        impl Eq for Key {}
        impl PartialOrd for Key {
            fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for Key {
            fn cmp(&self, o: &Self) -> std::cmp::Ordering {
                self.0.total_cmp(&o.0)
            }
        }
        let n = self.n;
        let nc = self.num_choices();
        let mut mass = vec![0.0f64; nc];
        let mut acc = vec![0.0f64; nc];
        let mut best = vec![f64::INFINITY; n];
        let mut settled = vec![false; n];
        let mut stamp = vec![NONE; nc];
        let mut heap: BinaryHeap<Reverse<(Key, u32)>> = BinaryHeap::new();
        let key = |c: usize, mass: &[f64], acc: &[f64]| (cc[c] + acc[c]) / mass[c];
        for c in 0..nc {
            for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
                if self.tr_to[e] as usize >= n {
                    mass[c] += self.tr_p[e];
                }
            }
            if mass[c] > 0.0 && self.self_p[c] < PURE_LOOP {
                let i = self.rev.node(c) as usize;
                let k = key(c, &mass, &acc);
                if k < best[i] {
                    best[i] = k;
                    heap.push(Reverse((Key(k), i as u32)));
                }
            }
        }
        let mut order = Vec::with_capacity(n);
        while let Some(Reverse((Key(d), s))) = heap.pop() {
            let s = s as usize;
            if settled[s] || d > best[s] {
                continue;
            }
            settled[s] = true;
            order.push(s as u32);
            for &c in self.rev.incoming(s) {
                let c = c as usize;
                let i = self.rev.node(c) as usize;
                if settled[i] || stamp[c] == s as u32 {
                    continue;
                }
                stamp[c] = s as u32;
                for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
                    if self.tr_to[e] as usize == s {
                        mass[c] += self.tr_p[e];
                        acc[c] += self.tr_p[e] * d;
                    }
                }
                if self.self_p[c] < PURE_LOOP {
                    let k = key(c, &mass, &acc);
                    if k < best[i] {
                        best[i] = k;
                        heap.push(Reverse((Key(k), i as u32)));
                    }
                }
            }
        }
        // Every transient slot reaches a terminal, so every slot is settled; keep any other in slot order.
        order.extend((0..n as u32).filter(|&i| !settled[i as usize]));
        (order, best)
    }

    /// The transient slots sorted by increasing `v` (ties by slot, so the order is deterministic): the direction
    /// in which a policy that is greedy for `v` flows, and hence a good Gauss-Seidel order (see [`Ssp::permuted`]).
    pub(crate) fn value_order(&self, v: &[f64]) -> Vec<u32> {
        let mut keyed: Vec<(f64, u32)> = (0..self.n as u32).map(|i| (v[i as usize], i)).collect();
        keyed.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        keyed.into_iter().map(|(_, i)| i).collect()
    }

    /// The same SSP with its transient slots renumbered: new slot `k` is old slot `order[k]` (terminal slots keep
    /// their numbers). Value iteration sweeps slots in increasing order and reads them sequentially, so storing
    /// the states in the order of increasing value (the way the optimal policy flows) makes every sweep carry
    /// information much farther at the same memory speed. Returns the SSP and the new number of every old local
    /// choice.
    pub(crate) fn permuted(&self, order: &[u32]) -> (Ssp, Vec<u32>) {
        let n = self.n;
        let mut new_of = vec![0u32; n];
        for (k, &i) in order.iter().enumerate() {
            new_of[i as usize] = k as u32;
        }
        let map = |t: u32| if (t as usize) < n { new_of[t as usize] } else { t };
        let mut choice_map = vec![0u32; self.num_choices()];
        let mut out = Ssp {
            n,
            state: order.iter().map(|&i| self.state[i as usize]).collect(),
            slot_of_state: {
                let mut m = vec![NONE; self.slot_of_state.len()];
                for (k, &i) in order.iter().enumerate() {
                    m[self.state[i as usize] as usize] = k as u32;
                }
                m
            },

            ch_ptr: Vec::with_capacity(n + 1),
            ch_model: Vec::with_capacity(self.num_choices()),
            tr_ptr: Vec::with_capacity(self.tr_ptr.len()),
            tr_to: Vec::with_capacity(self.tr_to.len()),
            tr_p: Vec::with_capacity(self.tr_p.len()),
            self_p: Vec::with_capacity(self.num_choices()),
            rev: Reverse::default(),
            goals: self.goals.clone(),
            nk: self.nk,
            costs: Vec::with_capacity(self.costs.len()),
            beta: order.iter().map(|&i| self.beta[i as usize]).collect(),
            beta_goal: self.beta_goal.clone(),
            stuck_initial: self.stuck_initial,
        };
        out.ch_ptr.push(0);
        out.tr_ptr.push(0);
        for &i in order {
            let i = i as usize;
            for c in self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize {
                choice_map[c] = out.ch_model.len() as u32;
                out.ch_model.push(self.ch_model[c]);
                out.self_p.push(self.self_p[c]);
                out.costs.extend_from_slice(&self.costs[c * self.nk..(c + 1) * self.nk]);
                for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
                    out.tr_to.push(map(self.tr_to[e]));
                    out.tr_p.push(self.tr_p[e]);
                }
                out.tr_ptr.push(out.tr_to.len() as u32);
            }
            out.ch_ptr.push(out.ch_model.len() as u32);
        }
        out.rev = Reverse::new(out.graph());
        (out, choice_map)
    }

    /// The graph of the transient slots: their local choices and the transitions among them (transitions into
    /// terminal slots are not edges).
    fn graph(&self) -> Csr<'_> {
        Csr::new(&self.ch_ptr, &self.tr_ptr, &self.tr_to, None)
    }

    /// The end components of the sub-MDP of zero-cost choices with at least two states (maximal), or `None`
    /// if there is none. Found by the classic refinement: strongly connected components of the zero-cost
    /// choices that stay among transient states, minus the choices that leave their component, until stable.
    pub(crate) fn zero_cost_mecs(&self, cc: &[f64]) -> Option<Mecs> {
        let n = self.n;
        let zero = Self::zero_threshold(cc);
        let mut inside: Vec<bool> = (0..self.num_choices())
            .map(|c| {
                cc[c] <= zero
                    && self.self_p[c] < PURE_LOOP
                    && (self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize).all(|e| (self.tr_to[e] as usize) < n)
            })
            .collect();
        if !inside.iter().any(|&x| x) {
            return None;
        }
        // States with no inside choice cannot be in an end component, nor can any choice that may enter one:
        // peel them off by a worklist (linear), and recompute components only when a choice left its component.
        let mut count = vec![0u32; n];
        for c in 0..self.num_choices() {
            if inside[c] {
                count[self.rev.node(c) as usize] += 1;
            }
        }
        let mut queue: Vec<u32> = (0..n as u32).filter(|&i| count[i as usize] == 0).collect();
        loop {
            let mut head = 0;
            while head < queue.len() {
                let t = queue[head] as usize;
                head += 1;
                for &c in self.rev.incoming(t) {
                    let c = c as usize;
                    if inside[c] {
                        inside[c] = false;
                        let i = self.rev.node(c) as usize;
                        count[i] -= 1;
                        if count[i] == 0 {
                            queue.push(i as u32);
                        }
                    }
                }
            }
            queue.clear();
            let comp = prune::scc(self.graph(), |c| inside[c]);
            let mut changed = false;
            for c in 0..self.num_choices() {
                if !inside[c] {
                    continue;
                }
                let i = self.rev.node(c) as usize;
                let leaves = (self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize)
                    .any(|e| comp[self.tr_to[e] as usize] != comp[i]);
                if leaves {
                    inside[c] = false;
                    changed = true;
                    count[i] -= 1;
                    if count[i] == 0 {
                        queue.push(i as u32);
                    }
                }
            }
            if changed {
                continue;
            }
            // Components of at least two states whose states all keep an inside choice.
            let mut size = vec![0u32; n];
            let mut has = vec![false; n];
            for c in 0..self.num_choices() {
                if inside[c] {
                    has[self.rev.node(c) as usize] = true;
                }
            }
            for i in 0..n {
                if has[i] {
                    size[comp[i] as usize] += 1;
                }
            }
            let mut id = vec![NONE; n];
            let mut class = vec![NONE; n];
            let mut count = 0u32;
            for i in 0..n {
                let k = comp[i] as usize;
                if has[i] && size[k] >= 2 {
                    if id[k] == NONE {
                        id[k] = count;
                        count += 1;
                    }
                    class[i] = id[k];
                }
            }
            if count == 0 {
                return None;
            }
            let mut ptr = vec![0u32; count as usize + 1];
            for &k in &class {
                if k != NONE {
                    ptr[k as usize + 1] += 1;
                }
            }
            for k in 0..count as usize {
                ptr[k + 1] += ptr[k];
            }
            let mut fill = ptr.clone();
            let mut list = vec![0u32; ptr[count as usize] as usize];
            let mut first = vec![NONE; count as usize];
            for (i, &k) in class.iter().enumerate() {
                if k != NONE {
                    list[fill[k as usize] as usize] = i as u32;
                    fill[k as usize] += 1;
                    if first[k as usize] == NONE {
                        first[k as usize] = i as u32;
                    }
                }
            }
            return Some(Mecs { class, ptr, list, first });
        }
    }

    /// `max_i (v(i) - (T v)(i))^+`: by how much `v` fails the dual constraints `v(i) <= cc(c) + sum P v`.
    pub(crate) fn dual_violation(&self, cc: &[f64], v: &[f64]) -> f64 {
        let mut worst = 0.0f64;
        for i in 0..self.n {
            let mut best = f64::INFINITY;
            for c in self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize {
                best = best.min(self.q_plain(cc, v, c, v[i]));
            }
            worst = worst.max(v[i] - best);
        }
        worst
    }

    /// The smallest pricing cost of any choice (`kappa` of the certificate).
    pub(crate) fn min_cost(cc: &[f64]) -> f64 {
        cc.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Pricing costs at or below this are treated as zero (a relative [`ZERO_COST`] of the largest one).
    pub(crate) fn zero_threshold(cc: &[f64]) -> f64 {
        ZERO_COST * cc.iter().copied().fold(0.0f64, f64::max)
    }

    /// Whether every choice costs something (more than [`Ssp::zero_threshold`]).
    pub(crate) fn positive_costs(cc: &[f64]) -> bool {
        Self::min_cost(cc) > Self::zero_threshold(cc)
    }

    /// A proper deterministic policy that is greedy for `v` (one local choice per transient slot).
    ///
    /// With every pricing cost positive the greedy choice is proper whenever `v` is close to the fixed point
    /// (an improper policy has infinite cost). With zero-cost choices ties can hide cycles and very slow
    /// policies: among the choices whose `Q` is within `tie` of the best, take the one with the fewest expected
    /// steps to a terminal (a second, lexicographic shortest-path problem with unit costs on those choices).
    /// States that are still not proper (value iteration stopped early) get a choice toward the proper ones
    /// (an attractor computed backward from the terminals), so the result is always proper.
    pub(crate) fn greedy_proper(&self, cc: &[f64], v: &[f64], tie: f64, max_sweeps: usize) -> Vec<u32> {
        let n = self.n;
        let mut best = vec![f64::INFINITY; n];
        let mut pick = vec![NONE; n];
        for i in 0..n {
            for c in self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize {
                let q = self.q_solved(cc, v, c);
                if q < best[i] {
                    best[i] = q;
                    pick[i] = c as u32;
                }
            }
        }
        let near: Vec<bool> = (0..self.num_choices())
            .map(|c| {
                let i = self.rev.node(c) as usize;
                self.q_solved(cc, v, c) <= best[i] + tie * best[i].abs().max(1.0)
            })
            .collect();
        if !Self::positive_costs(cc) {
            // Expected steps to a terminal over the near-optimal choices, by value iteration from below.
            let unit: Vec<f64> = near.iter().map(|&x| if x { 1.0 } else { f64::INFINITY }).collect();
            let mut t = vec![0.0; self.slots()];
            for _ in 0..max_sweeps {
                let mut change = 0.0f64;
                let mut scale = 1.0f64;
                for i in 0..n {
                    let mut b = f64::INFINITY;
                    for c in self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize {
                        b = b.min(self.q_solved(&unit, &t, c));
                    }
                    if b.is_finite() {
                        change = change.max(b - t[i]);
                        scale = scale.max(b);
                        t[i] = b;
                    }
                }
                if change <= 1e-9 * scale {
                    break;
                }
            }
            for i in 0..n {
                let mut b = f64::INFINITY;
                for c in self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize {
                    let q = self.q_solved(&unit, &t, c);
                    if q < b {
                        b = q;
                        pick[i] = c as u32;
                    }
                }
            }
        }
        let proper = self.proper_states(&pick);
        if proper.iter().all(|&p| p) {
            return pick;
        }
        for i in 0..n {
            if !proper[i] {
                pick[i] = NONE;
            }
        }
        // Backward from the proper states and the terminals: a newly reached state takes, among its near-optimal
        // choices (else among all), the one most likely to move into the assigned set.
        let into_assigned = |c: usize, pick: &[u32]| -> f64 {
            (self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize)
                .filter(|&e| {
                    let t = self.tr_to[e] as usize;
                    t >= n || pick[t] != NONE
                })
                .map(|e| self.tr_p[e])
                .sum()
        };
        let mut queue: Vec<u32> = (0..n as u32).filter(|&i| pick[i as usize] != NONE).collect();
        for i in 0..n {
            if pick[i] == NONE
                && (self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize).any(|c| {
                    (self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize).any(|e| self.tr_to[e] as usize >= n)
                })
            {
                queue.push(i as u32);
                pick[i] = NONE - 1; // placeholder: assigned below
            }
        }
        for &i in &queue {
            let i = i as usize;
            if pick[i] == NONE - 1 {
                pick[i] = NONE;
                pick[i] = self.attract(i, &pick, &near, &into_assigned);
            }
        }
        let mut head = 0;
        while head < queue.len() {
            let t = queue[head] as usize;
            head += 1;
            for &c in self.rev.incoming(t) {
                let i = self.rev.node(c as usize) as usize;
                if pick[i] == NONE {
                    pick[i] = self.attract(i, &pick, &near, &into_assigned);
                    queue.push(i as u32);
                }
            }
        }
        pick
    }

    /// The choice of state `i` most likely to move into the assigned set, near-optimal ones first.
    fn attract(&self, i: usize, pick: &[u32], near: &[bool], into: &dyn Fn(usize, &[u32]) -> f64) -> u32 {
        let range = self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize;
        let score = |c: usize| (into(c, pick) > 0.0, near[c], into(c, pick));
        range
            .max_by(|&a, &b| {
                let (x, y) = (score(a), score(b));
                (x.0, x.1).cmp(&(y.0, y.1)).then(x.2.total_cmp(&y.2))
            })
            .expect("a transient slot has a choice") as u32
    }

    /// Which transient slots reach a terminal with positive probability under the deterministic policy `pick`
    /// (a backward search over the policy's transitions, from the slots whose choice can move to a terminal).
    pub(crate) fn proper_states(&self, pick: &[u32]) -> Vec<bool> {
        let n = self.n;
        let exits = |i: usize| {
            let c = pick[i] as usize;
            pick[i] != NONE
                && (self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize).any(|e| self.tr_to[e] as usize >= n)
        };
        prune::backward_reach(&self.rev, exits, |c| pick[self.rev.node(c) as usize] == c as u32)
    }

    /// The expected visits `x` of every transient slot under the deterministic policy `pick`, by Gauss-Seidel on
    /// `x = beta + P_pi^T x`, started from `start` (the occupation of another policy, or a coarser one of this
    /// policy) or from 0. Stops when a sweep changes no value by more than `tol * max(1, max x)`; `None` if
    /// `max_sweeps` passed first (an improper policy never converges). `x` and `start` are in slot order.
    ///
    /// The sweep runs through the slots in decreasing position in `order` (the slots by increasing value of a
    /// value vector that `pick` is greedy for, [`Ssp::value_order`]: the policy flows from high values to low,
    /// and the sweep then follows it), or in decreasing slot order without one (slots are numbered by
    /// increasing value of the first seed's values, so this follows the flow of policies like it). The system
    /// is stored in the sweep's order, so the sweep reads it in sequence either way.
    pub(crate) fn occupation(
        &self,
        pick: &[u32],
        tol: f64,
        max_sweeps: usize,
        start: Option<&[f64]>,
        order: Option<&[u32]>,
    ) -> Option<(Vec<f64>, usize)> {
        let n = self.n;
        // Row `k` of the system is slot `slot(k)`, slot `i` is row `row_of(i)` (the identity without an order).
        let slot = |k: usize| order.map_or(k, |o| o[k] as usize);
        let row: Option<Vec<u32>> = order.map(|o| {
            let mut row = vec![0u32; n];
            o.iter().enumerate().for_each(|(k, &i)| row[i as usize] = k as u32);
            row
        });
        let row_of = |i: usize| row.as_ref().map_or(i, |r| r[i] as usize);
        // Incoming transitions of P_pi, CSR over rows.
        let mut ptr = vec![0u32; n + 1];
        for &c in pick {
            for e in self.tr_ptr[c as usize] as usize..self.tr_ptr[c as usize + 1] as usize {
                let t = self.tr_to[e] as usize;
                if t < n {
                    ptr[row_of(t) + 1] += 1;
                }
            }
        }
        for k in 0..n {
            ptr[k + 1] += ptr[k];
        }
        let mut fill = ptr.clone();
        let mut from = vec![0u32; ptr[n] as usize];
        let mut prob = vec![0.0f64; ptr[n] as usize];
        for k in 0..n {
            let c = pick[slot(k)] as usize;
            for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
                let t = self.tr_to[e] as usize;
                if t < n {
                    let r = row_of(t);
                    from[fill[r] as usize] = k as u32;
                    prob[fill[r] as usize] = self.tr_p[e];
                    fill[r] += 1;
                }
            }
        }
        drop(fill);
        // The self-loops solved out: x_i = (beta_i + inflow) * stay_i.
        let mut stay = Vec::with_capacity(n);
        for k in 0..n {
            let sp = self.self_p[pick[slot(k)] as usize];
            if sp >= PURE_LOOP {
                return None;
            }
            stay.push(1.0 / (1.0 - sp));
        }
        /// A slot-ordered vector in row order.
        fn in_rows<'v>(v: &'v [f64], order: Option<&[u32]>) -> Cow<'v, [f64]> {
            match order {
                Some(o) => Cow::Owned(o.iter().map(|&i| v[i as usize]).collect()),
                None => Cow::Borrowed(v),
            }
        }
        let sys = Inflow { ptr, from, prob, stay, beta: in_rows(&self.beta, order) };
        let mut x = start.map_or_else(|| vec![0.0f64; n], |s| in_rows(s, order).into_owned());
        // Large problems sweep two halves at once (see [`PARALLEL_SLOTS`]), each reading the other's values
        // from the start of the sweep.
        let mid = if n >= PARALLEL_SLOTS { n / 2 } else { 0 };
        let mut prev = if mid > 0 { vec![0.0f64; n] } else { Vec::new() };
        for sweep in 1..=max_sweeps {
            // Decreasing order: the flow runs that way. (An earlier sweep in the policy's own flow order over a
            // system stored in slot order read memory at random: on the 300 x 300 terrain it made the whole solve
            // 3.5x slower; this system is stored in its sweep's order. GMRES on this sweep, restarted every 20 or
            // 60 vectors, needed more sweeps than the sweep alone at 300 x 300.)
            let (change, scale) = if mid > 0 {
                prev.copy_from_slice(&x);
                let (lo, hi) = x.split_at_mut(mid);
                let prev = &prev;
                let (a, b) = rayon::join(|| sys.sweep_block(0..mid, lo, prev), || sys.sweep_block(mid..n, hi, prev));
                (a.0.max(b.0), a.1.max(b.1))
            } else {
                sys.sweep_block(0..n, &mut x, &[])
            };
            if !change.is_finite() {
                return None;
            }
            if change <= tol * scale {
                // Back to slot order.
                if let Some(o) = order {
                    let mut out = vec![0.0; n];
                    o.iter().zip(&x).for_each(|(&i, &v)| out[i as usize] = v);
                    x = out;
                }
                return Some((x, sweep));
            }
        }
        None
    }

    /// Every cost and the absorption probability of every goal slot, from the occupation `x` of `pick`.
    pub(crate) fn values(&self, pick: &[u32], x: &[f64]) -> Values {
        let n = self.n;
        let mut costs = vec![0.0; self.nk];
        let mut goal_mass = self.beta_goal.clone();
        for (i, &c) in pick.iter().enumerate() {
            let c = c as usize;
            for (k, total) in costs.iter_mut().enumerate() {
                *total += x[i] * self.cost(c, k);
            }
            for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
                let t = self.tr_to[e] as usize;
                if t >= n && t < n + self.goals.len() {
                    goal_mass[t - n] += x[i] * self.tr_p[e];
                }
            }
        }
        Values { costs, goal_mass }
    }

    /// `sum beta v` over transient and goal slots (the sink's value is 0).
    pub(crate) fn initial_value(&self, v: &[f64]) -> f64 {
        let n = self.n;
        let transient: f64 = self.beta.iter().zip(&v[..n]).map(|(b, x)| b * x).sum();
        let goal: f64 = self.beta_goal.iter().zip(&v[n..n + self.goals.len()]).map(|(b, x)| b * x).sum();
        transient + goal
    }

    /// A value vector that satisfies the dual constraints `w(i) <= cc(c) + sum P w` exactly (up to rounding), made
    /// from the approximate fixed point `v`, and `sum beta w`; `None` when no such vector follows from `v`.
    ///
    /// With `eps = dual_violation(v)`, `kappa = min cc > 0` and `M >= -min terminal` (so that `u = v + M` is
    /// non-negative on the terminal slots), `w = alpha (v + M) - M` with `alpha = kappa / (kappa + eps)` is
    /// feasible: `(T w)(i) >= alpha (T u)(i) + (1 - alpha) kappa - M >= alpha (u(i) - eps) + (1 - alpha) kappa - M
    /// = w(i)`, because `cc >= kappa` and the terminal values are unchanged. With `eps = 0` it is `v` itself.
    pub(crate) fn dual_feasible_value(&self, cc: &[f64], v: &[f64]) -> Option<f64> {
        let eps = self.dual_violation(cc, v);
        if eps == 0.0 {
            return Some(self.initial_value(v));
        }
        let kappa = Self::min_cost(cc);
        if !Self::positive_costs(cc) {
            return None;
        }
        let n = self.n;
        let m = v[n..].iter().fold(0.0f64, |a, &t| a.max(-t));
        let alpha = kappa / (kappa + eps);
        let mut w = v.to_vec();
        for x in &mut w[..n] {
            *x = alpha * (*x + m) - m;
        }
        Some(self.initial_value(&w))
    }
}

/// Zero-cost end components of an [`Ssp`] (at least two states each), as classes of transient slots.
pub(crate) struct Mecs {
    /// Component of each transient slot, or [`NONE`].
    class: Vec<u32>,
    /// Members of each component (CSR), in slot order.
    ptr: Vec<u32>,
    list: Vec<u32>,
    /// The first member of each component in sweep order.
    first: Vec<u32>,
}

impl Mecs {
    /// Whether transient slot `i` is in a component.
    #[cfg(test)]
    pub(crate) fn contains(&self, i: usize) -> bool {
        self.class[i] != NONE
    }

    fn members(&self, k: usize) -> &[u32] {
        &self.list[self.ptr[k] as usize..self.ptr[k + 1] as usize]
    }

    /// The value of component `k` as one state: the best choice of any member that can leave it, with the mass
    /// that stays inside solved out (`(cc + sum_out P v) / (1 - P(inside))`).
    fn best_exit(&self, ssp: &Ssp, cc: &[f64], v: &[f64], k: usize) -> f64 {
        let mut best = f64::INFINITY;
        for &i in self.members(k) {
            let i = i as usize;
            for c in ssp.ch_ptr[i] as usize..ssp.ch_ptr[i + 1] as usize {
                let mut stay = ssp.self_p[c];
                let mut q = cc[c];
                for e in ssp.tr_ptr[c] as usize..ssp.tr_ptr[c + 1] as usize {
                    let t = ssp.tr_to[e] as usize;
                    if t < ssp.n && self.class[t] == k as u32 {
                        stay += ssp.tr_p[e];
                    } else {
                        q += ssp.tr_p[e] * v[t];
                    }
                }
                if stay < PURE_LOOP {
                    best = best.min(q / (1.0 - stay));
                }
            }
        }
        best
    }
}
