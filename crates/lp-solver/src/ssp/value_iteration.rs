//! Gauss-Seidel value iteration on the SSP: Bellman sweeps in slot order and backward in turn, two halves of
//! the slots at once on large problems, the greedy policy's own sweeps in between (modified policy iteration),
//! zero-cost end components updated as one state; one stopping rule ([`Convergence`]).

use std::ops::Range;

use super::exact::Horizon;
use super::{Mecs, PARALLEL_SLOTS, PURE_LOOP, Ssp, block_read};
use crate::index::NONE;

/// Sweeps of the greedy policy alone after each Bellman sweep of value iteration (modified policy iteration):
/// more sweeps in all, but each reads about a quarter of what a Bellman sweep reads (the counts tried are in
/// docs/benchmarks.md).
const POLICY_SWEEPS: usize = 16;

/// The stopping rule of value iteration (both forms), one per solve: a sweep that changed no value by more than
/// `tol` times the largest magnitude (at least 1) ends it; so does a change at the rounding floor that stopped
/// shrinking (8 sweeps without a new smallest change, and at most 1e-12 of the largest magnitude): that is as
/// converged as doubles get.
struct Convergence {
    tol: f64,
    smallest: f64,
    stalled: usize,
}

impl Convergence {
    fn new(tol: f64) -> Self {
        Convergence { tol, smallest: f64::INFINITY, stalled: 0 }
    }

    /// Whether the sweep whose largest change was `change`, with values up to `scale`, ends the iteration.
    fn done(&mut self, change: f64, scale: f64) -> bool {
        if change <= self.tol * scale {
            return true;
        }
        if change < self.smallest {
            self.smallest = change;
            self.stalled = 0;
            false
        } else {
            self.stalled += 1;
            self.stalled >= 8 && change <= 1e-12 * scale
        }
    }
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

impl Ssp {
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
    ///
    /// In block mode the components are solved one after the other instead ([`Ssp::value_iteration_blocks`]).
    pub(crate) fn value_iteration(
        &self,
        cc: &[f64],
        v: &mut [f64],
        tol: f64,
        max_sweeps: usize,
        mecs: Option<&Mecs>,
    ) -> Option<usize> {
        if self.block_mode() {
            return self.value_iteration_blocks(cc, v, tol, max_sweeps, mecs);
        }
        if let Some(m) = mecs {
            return self.value_iteration_mecs(cc, v, tol, max_sweeps, m);
        }
        let n = self.n;
        // Large problems sweep two halves of the slots at once (see [`PARALLEL_SLOTS`]).
        let mid = if n >= PARALLEL_SLOTS { n / 2 } else { n };
        let mut prev = if mid < n { v.to_vec() } else { Vec::new() };
        let mut pick = vec![NONE; n];
        let mut stop = Convergence::new(tol);
        let mut sweeps = 0;
        // Policy sweeps only with every cost positive: started below the fixed point (zero-cost choices, see
        // above) they could overshoot it, and the caller then relies on the iterate being dual feasible.
        let policy_sweeps = if Self::positive_costs(cc) { POLICY_SWEEPS } else { 0 };
        let mut bellman = 0usize;
        let mut horizon = Horizon::new(self, tol);
        while sweeps < max_sweeps {
            sweeps += 1;
            // Every other Bellman sweep runs backward: a better route that the slot order does not follow then
            // spreads along it in one sweep too, not one state per sweep.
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
            if stop.done(change, scale) {
                return Some(sweeps);
            }
            // A long horizon on a small SSP: policy iteration with exact evaluations finishes in a few dozen
            // steps whatever the horizon (each step counted as one sweep).
            if policy_sweeps > 0 && horizon.long(sweeps, change, scale) {
                if let Some(steps) = self.policy_iteration(cc, v, max_sweeps) {
                    return Some(sweeps + steps);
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

    /// [`Ssp::value_iteration`] in block mode (see the module doc of `ssp`): the components in their order
    /// (successors first), each from its successors' final values. A component of one slot takes one update,
    /// which is exact (its self-loop is solved out and every successor is final); a cyclic one is swept forward
    /// and backward in turn until a sweep changes none of its values by more than `tol` times the largest
    /// magnitude so far (at least 1), or the same rounding-floor rule as [`Ssp::value_iteration`] ends it;
    /// `None` if one takes more than `max_sweeps` sweeps. Zero-cost end components (`mecs`, each inside one
    /// component) are updated as one state, as in [`Ssp::value_iteration_mecs`]. Started below the fixed
    /// point, the iterate stays below it and `v <= T v` holds at the end, as there.
    ///
    /// Returns the work in sweeps of the whole SSP (slot updates divided by `n`, rounded up).
    fn value_iteration_blocks(
        &self,
        cc: &[f64],
        v: &mut [f64],
        tol: f64,
        max_sweeps: usize,
        mecs: Option<&Mecs>,
    ) -> Option<usize> {
        let mut updates = 0usize;
        let mut scale = 1.0f64;
        // The sweep stamp of each end component: updated once per sweep of its block.
        let mut seen = mecs.map(|m| vec![usize::MAX; m.first.len()]).unwrap_or_default();
        let mut stamp = 0usize;
        let row = |i: usize, v: &[f64]| {
            let mut best = f64::INFINITY;
            for c in self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize {
                best = best.min(self.q_solved(cc, v, c));
            }
            best
        };
        for b in 0..self.blocks.len() - 1 {
            let range = self.blocks[b] as usize..self.blocks[b + 1] as usize;
            if range.len() == 1 {
                let i = range.start;
                v[i] = row(i, v);
                scale = scale.max(v[i].abs());
                updates += 1;
                continue;
            }
            let mut stop = Convergence::new(tol);
            let mut sweeps = 0usize;
            loop {
                if sweeps >= max_sweeps {
                    return None;
                }
                sweeps += 1;
                stamp += 1;
                let mut change = 0.0f64;
                let mut block_scale = scale;
                let mut update = |i: usize, v: &mut [f64]| {
                    let best = match mecs.map(|m| m.class[i]).filter(|&k| k != NONE) {
                        Some(k) => {
                            let m = mecs.expect("a class");
                            let k = k as usize;
                            if seen[k] == stamp {
                                return;
                            }
                            seen[k] = stamp;
                            let best = m.best_exit(self, cc, v, k);
                            for &j in m.members(k) {
                                change = change.max((best - v[j as usize]).abs());
                                v[j as usize] = best;
                            }
                            block_scale = block_scale.max(best.abs());
                            return;
                        }
                        None => row(i, v),
                    };
                    change = change.max((best - v[i]).abs());
                    block_scale = block_scale.max(best.abs());
                    v[i] = best;
                };
                if sweeps % 2 == 0 {
                    range.clone().rev().for_each(|i| update(i, v));
                } else {
                    range.clone().for_each(|i| update(i, v));
                }
                updates += range.len();
                if stop.done(change, block_scale) {
                    scale = block_scale;
                    break;
                }
            }
        }
        Some(updates.div_ceil(self.n.max(1)))
    }

    /// [`Ssp::value_iteration`] with zero-cost end components, each updated as one state (full sweeps).
    fn value_iteration_mecs(&self, cc: &[f64], v: &mut [f64], tol: f64, max_sweeps: usize, m: &Mecs) -> Option<usize> {
        let mut stop = Convergence::new(tol);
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
            if stop.done(change, scale) {
                return Some(sweep);
            }
        }
        None
    }
}
