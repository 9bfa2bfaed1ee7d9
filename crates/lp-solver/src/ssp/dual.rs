//! The certified dual value: by how much a value vector fails the dual constraints, and a dual-feasible vector
//! made from it, whose initial value is a certified lower bound.

use super::Ssp;

impl Ssp {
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
