//! Linear systems of deterministic policies (`x = rhs + M x`, Gauss-Seidel form) and their accelerated solves.
// Row-indexed loops over several parallel arrays read better with the index.
#![allow(clippy::needless_range_loop)]

/// A deterministic policy's system `x = rhs + M x` in Gauss-Seidel form (rows in sweep order, self-loops solved
/// out): row `i` reads `x[col[e]]` with weight `val[e]` for `e` in `ptr[i]..ptr[i + 1]`.
pub(crate) struct PolicySystem {
    pub(crate) ptr: Vec<u32>,
    pub(crate) col: Vec<u32>,
    pub(crate) val: Vec<f64>,
    pub(crate) rhs: Vec<f64>,
}

impl PolicySystem {
    /// Number of rows.
    pub(crate) fn len(&self) -> usize {
        self.rhs.len()
    }

    #[inline]
    fn row(&self, i: usize, x: &[f64]) -> f64 {
        let mut acc = 0.0;
        for e in self.ptr[i] as usize..self.ptr[i + 1] as usize {
            acc += self.val[e] * x[self.col[e] as usize];
        }
        acc
    }

    /// One Gauss-Seidel sweep in place, in increasing row order.
    pub(crate) fn sweep(&self, x: &mut [f64]) {
        for i in 0..self.len() {
            x[i] = self.rhs[i] + self.row(i, x);
        }
    }

    /// [`PolicySystem::sweep`], returning the largest change and the largest magnitude (at least 1).
    pub(crate) fn sweep_change(&self, x: &mut [f64]) -> (f64, f64) {
        let (mut change, mut scale) = (0.0f64, 1.0f64);
        for i in 0..self.len() {
            let xi = self.rhs[i] + self.row(i, x);
            change = change.max((xi - x[i]).abs());
            scale = scale.max(xi.abs());
            x[i] = xi;
        }
        (change, scale)
    }

    /// `out = z - H z`, where `H` is the Gauss-Seidel sweep's linear part (the sweep with a zero right-hand side):
    /// the operator of the preconditioned system `(I - H) x = g` whose fixed point is the solution. Returns
    /// `w . out`.
    fn apply(&self, z: &[f64], out: &mut [f64], w: &[f64]) -> f64 {
        out.copy_from_slice(z);
        for i in 0..self.len() {
            out[i] = self.row(i, out);
        }
        let mut d = 0.0;
        for i in 0..self.len() {
            out[i] = z[i] - out[i];
            d += w[i] * out[i];
        }
        d
    }

    /// BiCGSTAB (van der Vorst 1992) on the Gauss-Seidel-preconditioned system `(I - H) x = g`, from `x`, for
    /// at most `max_iter` iterations (two sweeps each) or until the preconditioned residual (the change a
    /// Gauss-Seidel sweep would make) is at most `tol * max(1, max |x|)`. Returns the sweeps spent and whether
    /// that residual test passed (the caller decides convergence by a true sweep afterwards). On breakdown or a
    /// non-finite iterate `x` is left at the last good iterate.
    pub(crate) fn bicgstab(&self, x: &mut [f64], tol: f64, max_iter: usize) -> (usize, bool) {
        let n = self.len();
        // r = g - (I - H) x = sweep(x) - x.
        let mut r = x.to_vec();
        self.sweep(&mut r);
        for i in 0..n {
            r[i] -= x[i];
        }
        let mut sweeps = 1;
        let rhat = r.clone();
        let mut rho_new = dot(&rhat, &r);
        let (mut rho, mut alpha, mut omega) = (1.0f64, 1.0f64, 1.0f64);
        let mut v = vec![0.0; n];
        let mut p = vec![0.0; n];
        let mut s = vec![0.0; n];
        let mut t = vec![0.0; n];
        let mut xn = x.to_vec();
        for _ in 0..max_iter {
            if rho_new == 0.0 || !rho_new.is_finite() {
                break;
            }
            let beta = (rho_new / rho) * (alpha / omega);
            rho = rho_new;
            for i in 0..n {
                p[i] = r[i] + beta * (p[i] - omega * v[i]);
            }
            let d = self.apply(&p, &mut v, &rhat);
            if d == 0.0 || !d.is_finite() {
                break;
            }
            alpha = rho / d;
            for i in 0..n {
                s[i] = r[i] - alpha * v[i];
            }
            self.apply(&s, &mut t, &rhat);
            sweeps += 2;
            let (mut tt, mut ts) = (0.0, 0.0);
            for i in 0..n {
                tt += t[i] * t[i];
                ts += t[i] * s[i];
            }
            omega = if tt > 0.0 { ts / tt } else { 0.0 };
            let (mut res, mut scale) = (0.0f64, 1.0f64);
            rho_new = 0.0;
            for i in 0..n {
                xn[i] += alpha * p[i] + omega * s[i];
                r[i] = s[i] - omega * t[i];
                rho_new += rhat[i] * r[i];
                res = res.max(r[i].abs());
                scale = scale.max(xn[i].abs());
            }
            if !(res.is_finite() && scale.is_finite()) {
                break;
            }
            x.copy_from_slice(&xn);
            if res <= tol * scale {
                return (sweeps, true);
            }
            if omega == 0.0 {
                break;
            }
        }
        (sweeps, false)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
