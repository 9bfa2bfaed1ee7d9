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
