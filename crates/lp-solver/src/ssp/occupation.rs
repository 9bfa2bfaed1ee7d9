//! Occupation measures of deterministic policies (Gauss-Seidel on `x = beta + P_pi^T x` in the sweep's own
//! order), and a plan's costs and goal masses from its occupation.

use std::borrow::Cow;
use std::ops::Range;

use super::exact::Horizon;
use super::{PARALLEL_SLOTS, PURE_LOOP, Ssp, block_read};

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
    /// One Gauss-Seidel pass over the unknowns `range` in decreasing order, in place in `x` (all unknowns).
    /// Returns the largest change and the largest value (at least 1), as [`Inflow::sweep_block`].
    fn sweep_rows(&self, range: Range<usize>, x: &mut [f64]) -> (f64, f64) {
        let (mut change, mut scale) = (0.0f64, 1.0f64);
        for i in range.rev() {
            let mut inflow = self.beta[i];
            for k in self.ptr[i] as usize..self.ptr[i + 1] as usize {
                inflow += self.prob[k] * x[self.from[k] as usize];
            }
            let xi = inflow * self.stay[i];
            if !xi.is_finite() {
                return (f64::INFINITY, scale);
            }
            change = change.max((xi - x[i]).abs());
            scale = scale.max(xi);
            x[i] = xi;
        }
        (change, scale)
    }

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

/// What an occupation measure says about a deterministic policy.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Values {
    /// `E[sum C_k]` for every cost of the model.
    pub(crate) costs: Vec<f64>,
    /// Probability of absorption in each goal slot.
    pub(crate) goal_mass: Vec<f64>,
}

impl Ssp {
    /// The expected visits `x` of every transient slot under the deterministic policy `pick`, by Gauss-Seidel on
    /// `x = beta + P_pi^T x`, started from `start` (the occupation of another policy, or a coarser one of this
    /// policy) or from 0. Stops when a sweep changes no value by more than `tol * max(1, max x)`; `None` if
    /// `max_sweeps` passed first (an improper policy never converges). `x` and `start` are in slot order.
    ///
    /// The sweep runs through the slots in decreasing position in `order` (the slots by increasing value of a
    /// value vector that `pick` is greedy for, [`Ssp::value_order`]: the policy flows from high values to low,
    /// and the sweep then follows it), or in decreasing slot order without one (slots are numbered by
    /// increasing value of the first seed's values, so this follows the flow of policies like it). The system
    /// is stored in the sweep's order, so the sweep reads it in sequence either way. In block mode, with an
    /// order that keeps the components in theirs, the components are solved one after the other (below).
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
        // Back to slot order.
        let to_slots = |x: Vec<f64>| match order {
            Some(o) => {
                let mut out = vec![0.0; n];
                o.iter().zip(&x).for_each(|(&i, &v)| out[i as usize] = v);
                out
            }
            None => x,
        };
        // Block mode, with the rows in component order (as [`Ssp::value_order`] gives them): the components
        // from the last (the sources of the flow) to the first, each solved from its predecessors' final
        // values: one pass for a component of one slot (exact), sweeps until converged for a cyclic one (see
        // [`Ssp::value_iteration`]). The sweeps returned are slot updates divided by `n`, rounded up.
        let rank = |k: usize| self.block.get(slot(k)).copied();
        if self.block_mode() && (1..n).all(|k| rank(k - 1) <= rank(k)) {
            let mut ptr = vec![0usize];
            ptr.extend((1..n).filter(|&k| rank(k) != rank(k - 1)));
            ptr.push(n);
            let (mut updates, mut scale) = (0usize, 1.0f64);
            for b in (0..ptr.len() - 1).rev() {
                let range = ptr[b]..ptr[b + 1];
                let mut sweeps = 0;
                loop {
                    if sweeps >= max_sweeps {
                        return None;
                    }
                    sweeps += 1;
                    updates += range.len();
                    let (change, s) = sys.sweep_rows(range.clone(), &mut x);
                    if !change.is_finite() {
                        return None;
                    }
                    scale = scale.max(s);
                    if range.len() == 1 || change <= tol * scale {
                        break;
                    }
                }
            }
            return Some((to_slots(x), updates.div_ceil(n.max(1))));
        }
        // Large problems sweep two halves at once (see [`PARALLEL_SLOTS`]), each reading the other's values
        // from the start of the sweep.
        let mid = if n >= PARALLEL_SLOTS { n / 2 } else { 0 };
        let mut prev = if mid > 0 { vec![0.0f64; n] } else { Vec::new() };
        let mut horizon = Horizon::new(self, tol);
        for sweep in 1..=max_sweeps {
            // Decreasing order: the flow runs that way. The system is stored in the sweep's order, so that the
            // sweep reads memory in sequence.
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
                return Some((to_slots(x), sweep));
            }
            // A long horizon on a small SSP: one sparse LU (see `exact`).
            if horizon.long(sweep, change, scale) {
                if let Some(x) = self.occupation_exact(pick) {
                    return Some((x, sweep));
                }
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
}
