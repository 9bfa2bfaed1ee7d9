//! Slot orders: the Dijkstra-like estimate of the values and its order, the order of a value vector, and the
//! SSP renumbered in a given order.

use super::{PURE_LOOP, Ssp};
use crate::index::NONE;

impl Ssp {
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
    ///
    /// In block mode the slots are sorted by component first (see [`Ssp::block_sorted`]), by value within each.
    pub(crate) fn value_order(&self, v: &[f64]) -> Vec<u32> {
        let mut keyed: Vec<(f64, u32)> = (0..self.n as u32).map(|i| (v[i as usize], i)).collect();
        keyed.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        self.block_sorted(&keyed.into_iter().map(|(_, i)| i).collect::<Vec<_>>())
    }

    /// The same SSP with its transient slots renumbered: new slot `k` is old slot `order[k]` (terminal slots keep
    /// their numbers). Value iteration sweeps slots in increasing order and reads them sequentially, so storing
    /// the states in the order of increasing value (the way the optimal policy flows) makes every sweep carry
    /// information much farther at the same memory speed. Returns the SSP and the new number of every old local
    /// choice. In block mode pass an order from [`Ssp::block_sorted`] (any other leaves block mode).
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
            rev: prune::Reverse::default(),
            goals: self.goals.clone(),
            nk: self.nk,
            costs: Vec::with_capacity(self.costs.len()),
            beta: order.iter().map(|&i| self.beta[i as usize]).collect(),
            beta_goal: self.beta_goal.clone(),
            stuck_initial: self.stuck_initial,
            block: if self.block.is_empty() {
                Vec::new()
            } else {
                order.iter().map(|&i| self.block[i as usize]).collect()
            },
            blocks: Vec::new(),
        };
        // Block mode survives an order that keeps the components contiguous and in their order (as
        // [`Ssp::block_sorted`] makes it); any other order leaves it.
        if out.block.windows(2).all(|w| w[0] <= w[1]) {
            if !out.block.is_empty() {
                out.blocks.push(0);
                for k in 1..n {
                    if out.block[k] != out.block[k - 1] {
                        out.blocks.push(k as u32);
                    }
                }
                out.blocks.push(n as u32);
            }
        } else {
            out.block.clear();
        }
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
        out.rev = prune::Reverse::new(out.graph());
        (out, choice_map)
    }
}
