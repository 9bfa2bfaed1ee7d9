//! Exact solves of a deterministic policy's linear systems by one sparse LU (faer), for SSPs of at most
//! [`EXACT_MAX_SLOTS`] transient slots where iteration is slow: policy iteration for the pricing values, and
//! occupation measures.
//!
//! Gauss-Seidel needs on the order of the expected number of steps to a terminal in sweeps: a few hundred on
//! the paper's grids, but thousands on long-horizon models such as PRISM's coin consensus protocol (3,134
//! expected steps at K = 16). Policy iteration whose evaluations are sparse LU solves takes a few dozen
//! iterations whatever the horizon. The iterative solves therefore switch to these on small enough SSPs when
//! their own rate of convergence predicts a long run ([`Horizon`]); the switch depends on the iterates and the
//! size alone, so the results do not depend on the machine or the number of threads (the LU runs
//! sequentially).

use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::Lu;
use faer::sparse::{SparseColMat, Triplet};

use super::{PURE_LOOP, Ssp};

/// The largest number of transient slots solved by sparse LU (the exact evaluation's threshold as well,
/// `sim::EvalSettings::lu_max_states`). Above it the fill-in of a grid's factorisation costs more than the
/// sweeps it saves.
pub(crate) const EXACT_MAX_SLOTS: usize = 20_000;

/// How often (in sweeps) an iterative solve on an SSP of at most [`EXACT_MAX_SLOTS`] slots predicts how many
/// more sweeps it needs, from the rate at which its largest change fell over the last window of this many.
pub(crate) const EXACT_WINDOW: usize = 128;

/// A solve predicted to need more than this many further sweeps switches to the exact one. A sparse LU of a
/// grid of 10,000 slots costs a few hundred sweeps (switching after 128 sweeps doubled the 71 x 72 grid's
/// solve, docs/benchmarks.md), while a long-horizon model's prediction runs to tens of thousands.
pub(crate) const EXACT_PREDICTED_SWEEPS: f64 = 2_000.0;

/// The switch from an iterative solve to the exact one: every [`EXACT_WINDOW`] sweeps, the largest change's
/// rate of decrease over the window predicts the sweeps still needed to reach `target` (a fraction of the
/// values' magnitude); more than [`EXACT_PREDICTED_SWEEPS`] (or a change that did not fall) means a long
/// horizon. It reads the iterates only, so the choice does not depend on the machine.
pub(crate) struct Horizon {
    /// Whether the solve may still switch: the SSP is small enough, and it has not said so yet (it says so once).
    small: bool,
    /// The sweep count and largest change at the start of the current window.
    mark: Option<(usize, f64)>,
    target: f64,
}

impl Horizon {
    /// The switch of a solve on `ssp` that stops at changes of `tol` times the values' magnitude (at least
    /// 1e-13 for the prediction: below that the rounding floor ends the solve).
    pub(crate) fn new(ssp: &Ssp, tol: f64) -> Horizon {
        Horizon { small: ssp.n <= EXACT_MAX_SLOTS, mark: None, target: tol.max(1e-13) }
    }

    /// After `sweeps` sweeps whose last one changed values by at most `change` (values up to `scale`): whether
    /// to switch to the exact solve now. `true` at most once per solve (a failed exact solve is not retried).
    pub(crate) fn long(&mut self, sweeps: usize, change: f64, scale: f64) -> bool {
        if !self.small {
            return false;
        }
        let Some((start, before)) = self.mark else {
            self.mark = Some((sweeps, change));
            return false;
        };
        if sweeps < start + EXACT_WINDOW {
            return false;
        }
        self.mark = Some((sweeps, change));
        if change <= 0.0 {
            return false;
        }
        // A change that did not fall (or is not a number) will not converge soon.
        if change.partial_cmp(&before) != Some(std::cmp::Ordering::Less) {
            return self.switch(true);
        }
        let rate = (change / before).powf(1.0 / (sweeps - start) as f64);
        let needed = (self.target * scale / change).ln() / rate.ln();
        self.switch(needed > EXACT_PREDICTED_SWEEPS)
    }

    /// `long`, remembered: after a `true` the solve does not switch again.
    fn switch(&mut self, long: bool) -> bool {
        self.small &= !long;
        long
    }
}

/// The most policy-iteration steps: each changes the policy where it improves by more than the rounding
/// noise, so it ends in a few dozen; past this the caller goes back to value iteration.
const MAX_POLICY_STEPS: usize = 200;

/// A policy improves at a slot only where its best `Q` is below the current choice's by more than this fraction
/// of the value (at least 1): rounding cannot then make policy iteration cycle.
const IMPROVEMENT: f64 = 1e-12;

impl Ssp {
    /// The sparse LU of `I - P_pi` over the transient slots for the deterministic policy `pick` (local choices;
    /// self-loops on the diagonal), or `None` when the policy has a pure self-loop or the factorisation fails (a
    /// policy that is not proper is singular).
    fn policy_lu(&self, pick: &[u32]) -> Option<Lu<u32, f64>> {
        let n = self.n;
        let mut entries = Vec::with_capacity(5 * n);
        for (i, &c) in pick.iter().enumerate() {
            let c = c as usize;
            let sp = self.self_p[c];
            if sp >= PURE_LOOP {
                return None;
            }
            entries.push(Triplet::new(i as u32, i as u32, 1.0 - sp));
            for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
                let t = self.tr_to[e] as usize;
                if t < n {
                    entries.push(Triplet::new(i as u32, t as u32, -self.tr_p[e]));
                }
            }
        }
        let a = SparseColMat::<u32, f64>::try_new_from_triplets(n, n, &entries).ok()?;
        let _seq = lcmdp::SequentialFaer::new();
        a.sp_lu().ok()
    }

    /// The values of the proper policy `pick` at the pricing costs `cc`, the terminal slots read from `v`:
    /// `(I - P_pi) x = c_pi + P_pi^terminal v`; `None` if the LU fails or a value is not finite.
    fn policy_values(&self, cc: &[f64], v: &[f64], pick: &[u32]) -> Option<Vec<f64>> {
        let n = self.n;
        let lu = self.policy_lu(pick)?;
        let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| {
            let c = pick[i] as usize;
            let mut b = cc[c];
            for e in self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize {
                let t = self.tr_to[e] as usize;
                if t >= n {
                    b += self.tr_p[e] * v[t];
                }
            }
            b
        });
        let _seq = lcmdp::SequentialFaer::new();
        lu.solve_in_place(rhs.as_mut());
        let x: Vec<f64> = (0..n).map(|i| rhs[(i, 0)]).collect();
        x.iter().all(|x| x.is_finite()).then_some(x)
    }

    /// Policy iteration for `v = min_c (cc + P v)` with every pricing cost positive, from the greedy proper
    /// policy of `v` (the terminal slots of `v` are fixed), each policy evaluated exactly by sparse LU. Leaves
    /// the last policy's values in `v` and returns the number of steps once no slot improves by more than the
    /// rounding noise; `None` (with `v` unchanged) if an evaluation fails or [`MAX_POLICY_STEPS`] pass first.
    ///
    /// With positive costs, the greedy policy of a proper policy's values is proper (an improper one has infinite
    /// cost), so every evaluation is of a proper policy and the values fall monotonically to the fixed point.
    pub(crate) fn policy_iteration(&self, cc: &[f64], v: &mut [f64], max_sweeps: usize) -> Option<usize> {
        let n = self.n;
        let mut pick = self.greedy_proper(cc, v, 1e-9, max_sweeps);
        let mut w = v.to_vec();
        for step in 1..=MAX_POLICY_STEPS {
            let x = self.policy_values(cc, &w, &pick)?;
            w[..n].copy_from_slice(&x);
            let mut changed = false;
            for (i, p) in pick.iter_mut().enumerate() {
                let current = self.q_solved(cc, &w, *p as usize);
                let (mut best, mut choice) = (current, *p);
                for c in self.ch_ptr[i]..self.ch_ptr[i + 1] {
                    let q = self.q_solved(cc, &w, c as usize);
                    if q < best {
                        (best, choice) = (q, c);
                    }
                }
                if best < current - IMPROVEMENT * current.abs().max(1.0) {
                    *p = choice;
                    changed = true;
                }
            }
            if !changed {
                v.copy_from_slice(&w);
                return Some(step);
            }
        }
        None
    }

    /// The occupation measure of the proper policy `pick` (local choices, slot order): `(I - P_pi)^T x = beta`
    /// by sparse LU; `None` if the LU fails or a value is not finite. Tiny negative values of rounding are
    /// clamped to 0.
    pub(crate) fn occupation_exact(&self, pick: &[u32]) -> Option<Vec<f64>> {
        let n = self.n;
        let lu = self.policy_lu(pick)?;
        let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| self.beta[i]);
        let _seq = lcmdp::SequentialFaer::new();
        lu.solve_transpose_in_place(rhs.as_mut());
        let x: Vec<f64> = (0..n).map(|i| rhs[(i, 0)].max(0.0)).collect();
        x.iter().all(|x| x.is_finite()).then_some(x)
    }
}
