//! Greedy proper policies from a value vector, and which slots a deterministic policy makes proper.

use super::{PURE_LOOP, Ssp};
use crate::index::NONE;

impl Ssp {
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
            // In block mode one component after the other, successors first (see [`Ssp::value_iteration`]): a
            // component of one slot is exact in one update.
            //
            // Only over the slots where some policy of near-optimal choices reaches a terminal almost surely (the
            // greatest fixed point below), and only over the choices that stay among them: elsewhere (the values
            // `v` are a little off the fixed point, and the near-optimal choices there only cycle) the expected
            // steps are infinite, and value iteration from below would climb by a step per sweep until
            // `max_sweeps`. Those slots keep the infinite value and get their choice from the attractor below.
            let mut ok: Vec<bool> = near.iter().zip(&self.self_p).map(|(&x, &sp)| x && sp < PURE_LOOP).collect();
            let mut alive = vec![true; n];
            loop {
                for c in 0..self.num_choices() {
                    if ok[c] {
                        let range = self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize;
                        ok[c] = range.clone().all(|e| self.tr_to[e] as usize >= n || alive[self.tr_to[e] as usize]);
                    }
                }
                let exits = |i: usize| {
                    (self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize).any(|c| {
                        ok[c]
                            && (self.tr_ptr[c] as usize..self.tr_ptr[c + 1] as usize)
                                .any(|e| self.tr_to[e] as usize >= n)
                    })
                };
                let reached = prune::backward_reach(&self.rev, exits, |c| ok[c]);
                if reached == alive {
                    break;
                }
                alive = reached;
            }
            let unit: Vec<f64> = ok.iter().map(|&x| if x { 1.0 } else { f64::INFINITY }).collect();
            let mut t: Vec<f64> =
                (0..self.slots()).map(|i| if i < n && !alive[i] { f64::INFINITY } else { 0.0 }).collect();
            let whole = [0, n as u32];
            let blocks: &[u32] = if self.block_mode() { &self.blocks } else { &whole };
            let mut scale = 1.0f64;
            for b in 0..blocks.len() - 1 {
                let range = blocks[b] as usize..blocks[b + 1] as usize;
                let sweeps = if range.len() == 1 { 1 } else { max_sweeps };
                for _ in 0..sweeps {
                    let mut change = 0.0f64;
                    for i in range.clone() {
                        let mut b = f64::INFINITY;
                        for c in self.ch_ptr[i] as usize..self.ch_ptr[i + 1] as usize {
                            b = b.min(self.q_solved(&unit, &t, c));
                        }
                        if b.is_finite() && alive[i] {
                            change = change.max(b - t[i]);
                            scale = scale.max(b);
                            t[i] = b;
                        }
                    }
                    if change <= 1e-9 * scale {
                        break;
                    }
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
}
