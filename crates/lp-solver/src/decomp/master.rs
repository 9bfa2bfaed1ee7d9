//! The master LP of the decomposition: mix the columns (deterministic policies, known by their expected costs
//! and reach probabilities) under the few coupling rows, with an elastic slack per row. Solved with clarabel.
// Slot-indexed loops over several parallel arrays read better with the index.
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT, ZeroConeT,
};

use crate::Error;

/// One coupling row: `sum_i w_i a_i <= rhs` or (`ge`) `>= rhs`, relaxed by a slack that costs `slack_cost` per
/// unit.
pub(crate) struct Row {
    /// The row's value for every column.
    pub(crate) a: Vec<f64>,
    /// The right-hand side.
    pub(crate) rhs: f64,
    /// `>=` (a reach bound) rather than `<=` (a cost bound).
    pub(crate) ge: bool,
    /// Objective cost per unit of slack.
    pub(crate) slack_cost: f64,
}

/// The master's answer.
pub(crate) struct MasterSolution {
    /// Column weights (non-negative, summing to 1).
    pub(crate) w: Vec<f64>,
    /// Slack of every row (its violation).
    pub(crate) slack: Vec<f64>,
    /// Price of every row, `>= 0`: the Lagrange multiplier of the bound.
    pub(crate) price: Vec<f64>,
    /// `sum w obj` (slack costs excluded).
    pub(crate) objective: f64,
}

/// Solves `min sum w obj + sum slack_cost slack` over the columns; `None` if clarabel does not solve it (it is
/// always feasible and bounded, so that means a numerical failure).
pub(crate) fn solve_master(obj: &[f64], rows: &[Row]) -> Result<Option<MasterSolution>, Error> {
    let m = obj.len();
    let r = rows.len();
    let nv = m + r;
    // Rows: convexity (zero cone), the coupling rows, then -I x <= 0.
    let nrows = 1 + r + nv;
    let scale: Vec<f64> = rows
        .iter()
        .map(|row| row.a.iter().fold(row.rhs.abs(), |s, &a| s.max(a.abs())).max(1e-300).recip().min(1.0))
        .collect();
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for i in 0..m {
        rowval.push(0);
        nzval.push(1.0);
        for (k, row) in rows.iter().enumerate() {
            let a = if row.ge { -row.a[i] } else { row.a[i] } * scale[k];
            if a != 0.0 {
                rowval.push(1 + k);
                nzval.push(a);
            }
        }
        rowval.push(1 + r + i);
        nzval.push(-1.0);
        colptr.push(rowval.len());
    }
    for k in 0..r {
        rowval.push(1 + k);
        nzval.push(-scale[k]);
        rowval.push(1 + r + m + k);
        nzval.push(-1.0);
        colptr.push(rowval.len());
    }
    let obj_scale = obj.iter().fold(1.0f64, |s, &o| s.max(o.abs()));
    let mut q: Vec<f64> = obj.iter().map(|o| o / obj_scale).collect();
    q.extend(rows.iter().map(|row| row.slack_cost / obj_scale));
    let mut b = vec![0.0; nrows];
    b[0] = 1.0;
    for (k, row) in rows.iter().enumerate() {
        b[1 + k] = if row.ge { -row.rhs } else { row.rhs } * scale[k];
    }
    let a = CscMatrix::new(nrows, nv, colptr, rowval, nzval);
    let p = CscMatrix::<f64>::zeros((nv, nv));
    let cones: [SupportedConeT<f64>; 2] = [ZeroConeT(1), NonnegativeConeT(r + nv)];
    let settings = DefaultSettings::<f64> {
        verbose: false,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        max_iter: 500,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| Error::Clarabel { lp: "master lp", message: e.to_string().to_lowercase() })?;
    solver.solve();
    let sol = &solver.solution;
    if !matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return Ok(None);
    }
    let mut w: Vec<f64> = sol.x[..m].iter().map(|&x| x.max(0.0)).collect();
    let total: f64 = w.iter().sum();
    if total > 0.0 {
        w.iter_mut().for_each(|x| *x /= total);
    }
    let slack = sol.x[m..].iter().map(|&x| x.max(0.0)).collect();
    // Interior-point residue on inactive rows (1e-16 and the like) is a zero price.
    let price = (0..r)
        .map(|k| sol.z[1 + k] * scale[k] * obj_scale)
        .map(|p| if p > 1e-12 * obj_scale { p } else { 0.0 })
        .collect();
    let objective = w.iter().zip(obj).map(|(w, o)| w * o).sum();
    Ok(Some(MasterSolution { w, slack, price, objective }))
}

/// Reduced costs above `-OPT_TOL` (the master scaled to entries and costs of size 1) count as non-negative.
const OPT_TOL: f64 = 1e-12;

/// The looser [`OPT_TOL`] of a second try when the simplex cycled: round-off on near-collinear columns (the steep
/// bases next to a feasibility boundary) can make reduced costs of `-1e-11` flip back and forth. A vertex optimal
/// to it is within `1e-10` of the objective's scale of the optimum; the pricing's certificate covers the rest.
const LOOSE_OPT_TOL: f64 = 1e-10;

/// Basic values above `-FEAS_TOL` (scaled) count as non-negative; pivots smaller than it are not taken.
const FEAS_TOL: f64 = 1e-12;

/// The most entering columns that [`Simplex::leave`] tries when a pivot leaves the basis singular.
const MAX_SINGULAR_TRIES: usize = 8;

/// The most pivots of one [`Simplex::primal`] or [`Simplex::advance`] call.
const MAX_PIVOTS: usize = 10_000;

/// The master LP solved exactly by a dense revised simplex, for vertices with their basis and the ranging of one
/// row's right-hand side.
///
/// Equality form, scaled as [`solve_master`] scales: rows are the convexity row, then each coupling row as
/// `sum_i a_i w_i - e_k + u_k = rhs` (a `>=` row negated first); variables are, per coupling row, its elastic
/// slack `e_k` (cost `slack_cost`) and its inequality slack `u_k` (cost 0), then the columns in order (so that
/// pushing a column keeps every variable's number). The basis has `1 + r` variables; `B^-1` is recomputed by
/// Gauss-Jordan after every pivot (it is at most a few rows).
#[derive(Debug, Clone)]
pub(crate) struct Simplex {
    r: usize,
    /// Per variable, its `1 + r` scaled entries.
    cols: Vec<Vec<f64>>,
    /// Per variable, its scaled cost.
    cost: Vec<f64>,
    /// Scaled right-hand sides.
    b: Vec<f64>,
    /// Per coupling row: the scaled row is `sign * scale` times the original one.
    row_scale: Vec<f64>,
    /// Per coupling row: `1` for `<=`, `-1` for `>=`.
    sign: Vec<f64>,
    obj_scale: f64,
    /// The basic variable of every row position.
    basis: Vec<usize>,
    /// `B^-1`, row-major.
    binv: Vec<Dd>,
    /// Pivots so far.
    pub(crate) pivots: usize,
}

/// The first variable of column `i` (the elastic and inequality slacks come first).
fn first_column(r: usize) -> usize {
    2 * r
}

impl Simplex {
    /// The master of `obj` (per column) and `rows`, at its starting basis: column 0 (there must be one) and per
    /// row the inequality slack where column 0 meets the row, the elastic slack where it does not.
    pub(crate) fn new(obj: &[f64], rows: &[Row]) -> Simplex {
        let r = rows.len();
        let scale: Vec<f64> = rows
            .iter()
            .map(|row| row.a.iter().fold(row.rhs.abs(), |s, &a| s.max(a.abs())).max(1e-300).recip().min(1.0))
            .collect();
        let sign: Vec<f64> = rows.iter().map(|row| if row.ge { -1.0 } else { 1.0 }).collect();
        let row_scale: Vec<f64> = (0..r).map(|k| sign[k] * scale[k]).collect();
        let obj_scale = obj.iter().fold(1.0f64, |s, &o| s.max(o.abs()));
        let mut s = Simplex {
            r,
            cols: Vec::new(),
            cost: Vec::new(),
            b: std::iter::once(1.0).chain((0..r).map(|k| row_scale[k] * rows[k].rhs)).collect(),
            row_scale,
            sign,
            obj_scale,
            basis: Vec::new(),
            binv: Vec::new(),
            pivots: 0,
        };
        for (k, row) in rows.iter().enumerate() {
            for unit in [-1.0, 1.0] {
                let mut col = vec![0.0; 1 + r];
                col[1 + k] = unit;
                s.cols.push(col);
                s.cost.push(if unit < 0.0 { row.slack_cost / scale[k] / obj_scale } else { 0.0 });
            }
        }
        for (i, &o) in obj.iter().enumerate() {
            let a: Vec<f64> = rows.iter().map(|row| row.a[i]).collect();
            s.push_column(o, &a);
        }
        s.reset_basis();
        s
    }

    /// Columns (policies) held.
    pub(crate) fn num_columns(&self) -> usize {
        self.cols.len() - first_column(self.r)
    }

    /// Adds a column with objective `obj` and row values `a` (original units); it starts nonbasic.
    pub(crate) fn push_column(&mut self, obj: f64, a: &[f64]) {
        let mut col = vec![1.0];
        col.extend((0..self.r).map(|k| self.row_scale[k] * a[k]));
        self.cols.push(col);
        self.cost.push(obj / self.obj_scale);
    }

    /// Sets coupling row `k`'s right-hand side (original units). The basis is kept; it may become infeasible.
    pub(crate) fn set_rhs(&mut self, k: usize, rhs: f64) {
        self.b[1 + k] = self.row_scale[k] * rhs;
    }

    /// Sets coupling row `k`'s slack cost (per unit of the original row's violation).
    pub(crate) fn set_slack_cost(&mut self, k: usize, cost: f64) {
        self.cost[2 * k] = cost / self.row_scale[k].abs() / self.obj_scale;
    }

    /// Back to the starting basis of [`Simplex::new`] at the current right-hand sides.
    fn reset_basis(&mut self) {
        let c0 = first_column(self.r);
        self.basis = vec![c0];
        for k in 0..self.r {
            let meets = self.cols[c0][1 + k] <= self.b[1 + k];
            self.basis.push(2 * k + usize::from(meets));
        }
        self.refactor().expect("the starting basis is triangular with unit pivots");
    }

    /// Recomputes `B^-1` in double-double arithmetic; `None` when the basis is singular.
    fn refactor(&mut self) -> Option<()> {
        let p = 1 + self.r;
        // [B | I] -> [I | B^-1] by Gauss-Jordan with partial pivoting.
        let w = 2 * p;
        let mut m = vec![Dd::ZERO; p * w];
        for (pos, &j) in self.basis.iter().enumerate() {
            for i in 0..p {
                m[i * w + pos] = Dd::from(self.cols[j][i]);
            }
        }
        for i in 0..p {
            m[i * w + p + i] = Dd::from(1.0);
        }
        for c in 0..p {
            let piv = (c..p).max_by(|&x, &y| m[x * w + c].hi.abs().total_cmp(&m[y * w + c].hi.abs()))?;
            if m[piv * w + c].hi.abs() < 1e-14 {
                return None;
            }
            for k in 0..w {
                m.swap(c * w + k, piv * w + k);
            }
            let d = m[c * w + c];
            for k in 0..w {
                m[c * w + k] = m[c * w + k] / d;
            }
            for i in 0..p {
                if i != c {
                    let f = m[i * w + c];
                    if f.hi != 0.0 {
                        for k in 0..w {
                            m[i * w + k] = m[i * w + k] - f * m[c * w + k];
                        }
                    }
                }
            }
        }
        self.binv = (0..p).flat_map(|i| m[i * w + p..i * w + w].to_vec()).collect();
        Some(())
    }

    /// `B^-1 v`.
    fn solve_b(&self, v: &[f64]) -> Vec<f64> {
        let p = 1 + self.r;
        (0..p).map(|i| Dd::dot(&self.binv[i * p..(i + 1) * p], v).to_f64()).collect()
    }

    /// The basic values `B^-1 b`.
    fn xb(&self) -> Vec<f64> {
        self.solve_b(&self.b)
    }

    /// Entry `(i, k)` of `B^-1`, rounded.
    fn binv_at(&self, i: usize, k: usize) -> f64 {
        self.binv[i * (1 + self.r) + k].to_f64()
    }

    /// The scaled duals `y = c_B B^-1` (one per row), in double-double.
    fn y(&self) -> Vec<Dd> {
        let p = 1 + self.r;
        (0..p).map(|k| (0..p).fold(Dd::ZERO, |s, i| s + self.binv[i * p + k] * self.cost[self.basis[i]])).collect()
    }

    fn reduced(&self, y: &[Dd], j: usize) -> f64 {
        (Dd::from(self.cost[j]) - Dd::dot(y, &self.cols[j])).to_f64()
    }

    /// Primal simplex from the current basis (which must be primal feasible; if it is not, from the starting
    /// basis) to an optimal vertex: Dantzig's rule, Bland's after 50 pivots without progress. `false` when the
    /// pivot limit or a singular basis stopped it.
    pub(crate) fn primal(&mut self) -> bool {
        // A basis that round-off left slightly infeasible (a steep basis at a breakpoint) would make the ratio
        // test take negative steps and cycle: start such a one, or a run that cycles anyway, from the starting
        // basis, which is exactly feasible.
        if self.xb().iter().any(|&x| x < -FEAS_TOL) {
            self.reset_basis();
        }
        if self.primal_from_here(MAX_PIVOTS / 10, OPT_TOL) {
            return true;
        }
        self.reset_basis();
        self.primal_from_here(MAX_PIVOTS, LOOSE_OPT_TOL)
    }

    fn primal_from_here(&mut self, max_pivots: usize, opt_tol: f64) -> bool {
        let mut stalled = 0;
        for _ in 0..max_pivots {
            let y = self.y();
            let nonbasic = (0..self.cols.len()).filter(|j| !self.basis.contains(j));
            let entering = if stalled > 50 {
                nonbasic.map(|j| (j, self.reduced(&y, j))).find(|&(_, d)| d < -opt_tol)
            } else {
                nonbasic
                    .map(|j| (j, self.reduced(&y, j)))
                    .filter(|&(_, d)| d < -opt_tol)
                    .min_by(|a, b| a.1.total_cmp(&b.1))
            };
            let Some((j, _)) = entering else { return true };
            let d = self.solve_b(&self.cols[j]);
            let x = self.xb();
            let leaving = (0..d.len())
                .filter(|&i| d[i] > FEAS_TOL)
                .map(|i| (i, x[i].max(0.0) / d[i]))
                .min_by(|a, b| a.1.total_cmp(&b.1).then(self.basis[a.0].cmp(&self.basis[b.0])));
            // Unbounded cannot happen (every slack costs something, the weights are bounded): stop.
            let Some((i, t)) = leaving else { return false };
            stalled = if t <= FEAS_TOL { stalled + 1 } else { 0 };
            self.basis[i] = j;
            self.pivots += 1;
            if self.refactor().is_none() {
                return false;
            }
        }
        false
    }

    /// How far row `k`'s right-hand side (original units) can rise with the basis staying feasible, and the
    /// basis position that then leaves (`None`: it can rise without end).
    pub(crate) fn ray(&self, k: usize) -> (f64, Option<usize>) {
        let x = self.xb();
        let p = 1 + self.r;
        let rs = self.row_scale[k];
        let here = (self.b[1 + k] / rs).abs().max(1.0);
        let mut best = (f64::INFINITY, None);
        for i in 0..p {
            let d = self.binv_at(i, 1 + k) * rs;
            if d < -FEAS_TOL * rs.abs() {
                // A step within round-off of the right-hand side (a basic value that is 0 up to the round-off of
                // a steep basis) is degenerate: 0.
                let t = x[i] / -d;
                let t = if t <= 1e-12 * here { 0.0 } else { t };
                if t < best.0 || (t == best.0 && best.1.is_some_and(|l: usize| self.basis[i] < self.basis[l])) {
                    best = (t, Some(i));
                }
            }
        }
        best
    }

    /// The dual simplex pivot that lets basis position `i` leave (its value about to turn negative as row
    /// `k`'s right-hand side rises): the entering variable keeps every reduced cost non-negative. `false` when
    /// none can enter (no vertex beyond: the rows cannot be met, not even with slack).
    ///
    /// An entering column whose pivot leaves the basis singular to working precision (near-collinear columns at
    /// the steep end of a probability curve, a pivot of 1e-13) is passed over for the next in the ratio test's
    /// order: its reduced cost then turns negative by at most its ratio's difference times that pivot, within
    /// round-off, and the piece's pricing solve certifies the vertex either way.
    pub(crate) fn leave(&mut self, i: usize) -> bool {
        let p = 1 + self.r;
        let y = self.y();
        let row = &self.binv[i * p..(i + 1) * p];
        let mut entering: Vec<(usize, f64)> = (0..self.cols.len())
            .filter(|j| !self.basis.contains(j))
            .filter_map(|j| {
                let alpha = Dd::dot(row, &self.cols[j]).to_f64();
                (alpha < -FEAS_TOL).then(|| (j, self.reduced(&y, j).max(0.0) / -alpha))
            })
            .collect();
        entering.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        let old = self.basis[i];
        for &(j, _) in entering.iter().take(MAX_SINGULAR_TRIES) {
            self.basis[i] = j;
            if self.refactor().is_some() {
                self.pivots += 1;
                return true;
            }
        }
        self.basis[i] = old;
        // The old basis was regular: its factor comes back.
        let _ = self.refactor();
        false
    }

    /// Moves row `k`'s right-hand side to `rhs`, keeping the basis optimal: for a rise, a dual simplex pivot at
    /// every breakpoint passed (a fall re-solves with the primal simplex). `false` when a pivot failed.
    pub(crate) fn advance(&mut self, k: usize, rhs: f64) -> bool {
        let now = self.b[1 + k] / self.row_scale[k];
        if rhs < now {
            self.set_rhs(k, rhs);
            return self.primal();
        }
        let mut at = now;
        for _ in 0..MAX_PIVOTS {
            let (step, leaving) = self.ray(k);
            if at + step >= rhs || leaving.is_none() {
                self.set_rhs(k, rhs);
                return true;
            }
            at += step;
            self.set_rhs(k, at);
            if !self.leave(leaving.expect("checked")) {
                return false;
            }
        }
        false
    }

    /// Makes the basis optimal on the right of the current right-hand side of row `k` (a vertex at a breakpoint
    /// may be the left piece's): dual pivots while the basis cannot move right at all. `false` when a pivot
    /// failed.
    pub(crate) fn face_right(&mut self, k: usize) -> bool {
        for _ in 0..MAX_PIVOTS {
            let (step, leaving) = self.ray(k);
            match leaving {
                Some(i) if step == 0.0 => {
                    if !self.leave(i) {
                        return false;
                    }
                }
                _ => return true,
            }
        }
        false
    }

    /// Whether an elastic slack is positive, or is basic and grows as row `k`'s right-hand side rises: the
    /// vertex violates a row, or will just right of here.
    pub(crate) fn violating(&self, k: usize) -> bool {
        let x = self.xb();
        let rs = self.row_scale[k];
        self.basis.iter().enumerate().any(|(i, &j)| {
            j < first_column(self.r) && j % 2 == 0 && (x[i] > FEAS_TOL || self.binv_at(i, 1 + k) * rs > FEAS_TOL)
        })
    }

    /// The current vertex: weights, slacks, prices (original units) and objective (slack costs excluded).
    pub(crate) fn vertex(&self) -> MasterSolution {
        let x = self.xb();
        let c0 = first_column(self.r);
        let mut w = vec![0.0; self.num_columns()];
        let mut slack = vec![0.0; self.r];
        for (pos, &j) in self.basis.iter().enumerate() {
            if j >= c0 {
                w[j - c0] = x[pos].max(0.0);
            } else if j % 2 == 0 {
                slack[j / 2] = x[pos].max(0.0) / self.row_scale[j / 2].abs();
            }
        }
        let y = self.y();
        let price = (0..self.r)
            .map(|k| (-self.obj_scale * self.row_scale[k] * self.sign[k] * y[1 + k].to_f64()).max(0.0))
            .collect();
        // The basis' own objective `c_B x_B`, basic values unclamped: linear in the right-hand side along the
        // piece even where round-off of the right-hand side's position leaves a basic value at -1e-8 (a basis of
        // near-collinear columns, `B^-1` of 1e9, moves its values by 1e-5 per 1e-14 of `t`).
        let objective = self
            .basis
            .iter()
            .zip(&x)
            .filter(|&(&j, _)| j >= c0)
            .fold(Dd::ZERO, |s, (&j, &x)| s + Dd::from(self.cost[j]) * x)
            .to_f64()
            * self.obj_scale;
        MasterSolution { w, slack, price, objective }
    }
}

/// A double-double number `hi + lo` (`|lo| <= ulp(hi) / 2`): about 106 bits, so that the simplex's bases of
/// near-collinear columns (a `B^-1` with entries of 1e7 next to a feasibility boundary) keep their basic values
/// and reduced costs to 1e-25 instead of 1e-10. The columns' data stay `f64`: they are the problem solved.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };

    fn two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        let bb = s - a;
        Dd { hi: s, lo: (a - (s - bb)) + (b - bb) }
    }

    fn quick(hi: f64, lo: f64) -> Dd {
        let s = hi + lo;
        Dd { hi: s, lo: lo - (s - hi) }
    }

    fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    /// `sum a_i b_i`.
    fn dot(a: &[Dd], b: &[f64]) -> Dd {
        a.iter().zip(b).fold(Dd::ZERO, |s, (&a, &b)| s + a * b)
    }
}

impl From<f64> for Dd {
    fn from(hi: f64) -> Dd {
        Dd { hi, lo: 0.0 }
    }
}

impl std::ops::Add for Dd {
    type Output = Dd;
    fn add(self, o: Dd) -> Dd {
        let s = Dd::two_sum(self.hi, o.hi);
        Dd::quick(s.hi, s.lo + self.lo + o.lo)
    }
}

impl std::ops::Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd { hi: -self.hi, lo: -self.lo }
    }
}

impl std::ops::Sub for Dd {
    type Output = Dd;
    fn sub(self, o: Dd) -> Dd {
        self + -o
    }
}

impl std::ops::Mul for Dd {
    type Output = Dd;
    fn mul(self, o: Dd) -> Dd {
        let p = self.hi * o.hi;
        let e = self.hi.mul_add(o.hi, -p);
        Dd::quick(p, e + self.hi * o.lo + self.lo * o.hi)
    }
}

impl std::ops::Mul<f64> for Dd {
    type Output = Dd;
    fn mul(self, o: f64) -> Dd {
        self * Dd::from(o)
    }
}

impl std::ops::Div for Dd {
    type Output = Dd;
    fn div(self, o: Dd) -> Dd {
        let q1 = self.hi / o.hi;
        let r = self - o * q1;
        let q2 = r.hi / o.hi;
        let r = r - o * q2;
        let q3 = r.hi / o.hi;
        Dd::quick(q1, q2) + Dd::from(q3)
    }
}

/// `(1 + 1e-20) - 1` and `(1 / 3) * 3 - 1`, in double-double: for the tests.
#[cfg(test)]
pub(crate) fn dd_check() -> (f64, f64) {
    let one = Dd::from(1.0);
    let small = ((one + Dd::from(1e-20)) - one).to_f64();
    let third = one / Dd::from(3.0) * 3.0;
    (small, (third - one).to_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pivot_that_leaves_the_basis_singular_is_passed_over() {
        // One `<=` row (rhs 0.5, unscaled: every entry is at most 1) and four columns at row values
        // 0.5, 0.5 + 1e-4, 0.5 - 1e-15 and 0.4, costs 1, 1, 1, 2. From the basis {c1, c2} (B^-1 of 1e4), letting c2
        // leave: by hand, c2's row of B^-1 is 1e4 (-0.5, 1), so the entering candidates' pivots are -1e-11 (c3),
        // -1e3 (c4) and -1e4 (the row's elastic slack), and the duals (1, 0) give reduced costs 0, 1 and 1e3
        // (scaled by the costs' largest, 2): the ratio test's order is c3 (0), c4 (1e-3), the slack (0.05). c3 makes
        // {c1, c3} singular to working precision (its second pivot is -1e-15, below 1e-14), so c4 enters.
        let rows = [Row { a: vec![0.5, 0.5 + 1e-4, 0.5 - 1e-15, 0.4], rhs: 0.5, ge: false, slack_cost: 1e3 }];
        let mut s = Simplex::new(&[1.0, 1.0, 1.0, 2.0], &rows);
        let c0 = first_column(1);
        s.basis = vec![c0, c0 + 1];
        s.refactor().unwrap();
        assert!(s.leave(1));
        assert_eq!(s.basis, vec![c0, c0 + 3]);
        // The factor is the new basis': B^-1 B = I.
        for (pos, &j) in s.basis.iter().enumerate() {
            let e = s.solve_b(&s.cols[j]);
            for (i, v) in e.iter().enumerate() {
                assert!((v - f64::from(u8::from(i == pos))).abs() <= 1e-12, "{e:?}");
            }
        }
    }
}
