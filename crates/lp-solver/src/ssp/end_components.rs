//! The zero-cost end components of the SSP: where value iteration from below would stall in a cycle of free
//! choices, each component is updated as one state (its best exit).

use super::{PURE_LOOP, Ssp};
use crate::index::NONE;

impl Ssp {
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
}

/// Zero-cost end components of an [`Ssp`] (at least two states each), as classes of transient slots.
pub(crate) struct Mecs {
    /// Component of each transient slot, or [`NONE`].
    pub(super) class: Vec<u32>,
    /// Members of each component (CSR), in slot order.
    ptr: Vec<u32>,
    list: Vec<u32>,
    /// The first member of each component in sweep order.
    pub(super) first: Vec<u32>,
}

impl Mecs {
    /// Whether transient slot `i` is in a component.
    #[cfg(test)]
    pub(crate) fn contains(&self, i: usize) -> bool {
        self.class[i] != NONE
    }

    /// The members of component `k`, in slot order.
    pub(super) fn members(&self, k: usize) -> &[u32] {
        &self.list[self.ptr[k] as usize..self.ptr[k + 1] as usize]
    }

    /// The value of component `k` as one state: the best choice of any member that can leave it, with the mass
    /// that stays inside solved out (`(cc + sum_out P v) / (1 - P(inside))`).
    pub(super) fn best_exit(&self, ssp: &Ssp, cc: &[f64], v: &[f64], k: usize) -> f64 {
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
