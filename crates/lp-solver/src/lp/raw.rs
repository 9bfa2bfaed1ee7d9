//! Assembly of the occupation-measure LP straight into clarabel's CSC arrays, and one raw clarabel solve.
//!
//! Clarabel's form is `min q'x s.t. Ax + s = b, s in K` with
//! `K = Zero(#flow) x Nonneg(#bounds + #reach + #vars)`. Row blocks of `A`, top to bottom:
//! 1. flow rows, one per state in the LP (in state order): `sum_a rho(y,a) - sum rho(x,a) P(y|x,a) = beta(y)`;
//! 2. cost bound rows, each scaled by `1 / max_c C_i(c)` so that its entries are at most 1;
//! 3. reach rows `-sum rho P(target|x,a) <= beta(target) - P_l`;
//! 4. `-I x <= 0`.
//!
//! A column of `A` is one kept choice, i.e. one CSR row of the transition matrix, so the matrix is filled in a
//! single pass over the choices, with the `+1` of the flow diagonal merged into a self-loop's `-P`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SupportedConeT, ZeroConeT};
use lcmdp::{ChoiceId, CostId, Lcmdp, StateId};

use crate::index::{LpIndex, NONE, RawReach, column_entries, initial_target_mass, target_probability};
use crate::{CostBound, Error, LpSettings, LpStatus};

/// What the raw LP minimises.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Objective<'a> {
    /// `sign * sum rho C_k` (`sign` is `1` to minimise, `-1` to maximise).
    Cost(CostId, f64),
    /// `-sum rho P(target)`: maximise the probability of absorbing in a target goal state.
    Reach(&'a [bool]),
    /// Zero: a pure feasibility problem.
    Zero,
}

/// The outcome of one raw solve.
#[derive(Clone, Debug)]
pub(crate) struct RawSolution {
    pub(crate) status: LpStatus,
    /// `rho` per LP variable (a certificate, not a solution, for infeasible/unbounded statuses).
    pub(crate) x: Vec<f64>,
    /// Price per cost bound, in objective units per unit of budget.
    pub(crate) bound_prices: Vec<f64>,
    /// Price per reach bound, in objective units per unit of probability.
    pub(crate) reach_prices: Vec<f64>,
    /// The dual value of each flow row, in objective units (for a maximisation, an approximate value vector of
    /// the dual constraints: see `crate::upper`).
    pub(crate) flow_duals: Vec<f64>,
    pub(crate) iterations: u32,
    pub(crate) seconds: f64,
}

/// The largest absolute value of `f` over the LP's choices, or 1 if it is zero (a scale factor's inverse).
fn column_scale(index: &LpIndex, f: impl Fn(usize) -> f64) -> f64 {
    let m = index.var_choice.iter().map(|&c| f(c as usize).abs()).fold(0.0, f64::max);
    if m > 0.0 && m.is_finite() { m } else { 1.0 }
}

/// Builds and solves the LP. Bounds and masks were validated by the caller.
pub(crate) fn solve_raw(
    model: &Lcmdp,
    index: &LpIndex,
    objective: Objective<'_>,
    bounds: &[CostBound],
    reach: &[RawReach<'_>],
    settings: &LpSettings,
) -> Result<RawSolution, Error> {
    let nv = index.num_vars();
    let (nf, nb, nr) = (index.num_rows, bounds.len(), reach.len());
    let beta_target: Vec<f64> = reach.iter().map(|r| initial_target_mass(model, r.target)).collect();
    if nv == 0 {
        // No variable: every constraint is a comparison of constants.
        let feasible =
            bounds.iter().all(|b| b.max >= 0.0) && reach.iter().zip(&beta_target).all(|(r, &bt)| bt >= r.min);
        return Ok(RawSolution {
            status: if feasible { LpStatus::Optimal } else { LpStatus::Infeasible },
            x: Vec::new(),
            bound_prices: vec![0.0; nb],
            reach_prices: vec![0.0; nr],
            flow_duals: vec![0.0; nf],
            iterations: 0,
            seconds: 0.0,
        });
    }
    let m = nf + nb + nr + nv;

    // Row scales of the bounds (entries at most 1) and the objective's scale.
    let bound_scale: Vec<f64> =
        bounds.iter().map(|b| 1.0 / column_scale(index, |c| model.cost(ChoiceId::new(c), b.cost))).collect();
    let obj_scale = match objective {
        Objective::Cost(k, _) => 1.0 / column_scale(index, |c| model.cost(ChoiceId::new(c), k)),
        Objective::Reach(_) | Objective::Zero => 1.0,
    };

    let mut colptr: Vec<usize> = Vec::with_capacity(nv + 1);
    // Each column holds at most its transitions, the diagonal, one entry per bound and reach row, and the -1.
    let nnz_max = model.num_transitions() + (2 + nb + nr) * nv;
    let mut rowval: Vec<usize> = Vec::with_capacity(nnz_max);
    let mut nzval: Vec<f64> = Vec::with_capacity(nnz_max);
    let mut q: Vec<f64> = Vec::with_capacity(nv);
    colptr.push(0);
    let mut column: Vec<(usize, f64)> = Vec::new();
    let push = |rowval: &mut Vec<usize>, nzval: &mut Vec<f64>, r: usize, v: f64| {
        if v != 0.0 {
            rowval.push(r);
            nzval.push(v);
        }
    };
    for s in 0..model.num_states() {
        let xr = index.state_row[s];
        if xr == NONE {
            continue;
        }
        for c in model.choice_range(StateId::new(s)) {
            let var = index.choice_var[c];
            if var == NONE {
                continue;
            }
            let cid = ChoiceId::new(c);
            column_entries(model, index, c, bounds, reach, &mut column);
            for &(r, v) in &column {
                let v = if r >= nf && r < nf + nb { v * bound_scale[r - nf] } else { v };
                push(&mut rowval, &mut nzval, r, v);
            }
            push(&mut rowval, &mut nzval, nf + nb + nr + var as usize, -1.0);
            colptr.push(rowval.len());
            q.push(match objective {
                Objective::Cost(k, sign) => sign * model.cost(cid, k) * obj_scale,
                Objective::Reach(target) => -target_probability(model, c, target),
                Objective::Zero => 0.0,
            });
        }
    }
    debug_assert_eq!(q.len(), nv);

    let mut b = vec![0.0; m];
    for &(s, p) in model.initial() {
        let r = index.state_row[s.as_usize()];
        if r != NONE {
            b[r as usize] = p;
        }
    }
    for (i, bound) in bounds.iter().enumerate() {
        b[nf + i] = bound.max * bound_scale[i];
    }
    for (j, r) in reach.iter().enumerate() {
        b[nf + nb + j] = beta_target[j] - r.min;
    }

    let a = CscMatrix::new(m, nv, colptr, rowval, nzval);
    let p = CscMatrix::<f64>::zeros((nv, nv));
    let cones: [SupportedConeT<f64>; 2] = [ZeroConeT(nf), NonnegativeConeT(nb + nr + nv)];
    let clarabel_settings = DefaultSettings::<f64> {
        max_iter: settings.max_iter,
        time_limit: settings.time_limit,
        verbose: settings.verbose,
        tol_gap_abs: settings.tol,
        tol_gap_rel: settings.tol,
        tol_feas: settings.tol,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, clarabel_settings)
        .map_err(|e| Error::Clarabel { lp: "lp", message: e.to_string().to_lowercase() })?;
    solver.solve();
    let sol = solver.solution;
    let z = &sol.z;
    Ok(RawSolution {
        status: LpStatus::from_clarabel(sol.status),
        bound_prices: (0..nb).map(|i| z[nf + i] * bound_scale[i] / obj_scale).collect(),
        reach_prices: (0..nr).map(|j| z[nf + nb + j] / obj_scale).collect(),
        flow_duals: (0..nf).map(|r| z[r] / obj_scale).collect(),
        x: sol.x,
        iterations: sol.iterations,
        seconds: sol.solve_time,
    })
}

impl LpStatus {
    /// The status for a clarabel outcome. The LP is always handed to clarabel as a minimisation, so
    /// `DualInfeasible` means unbounded.
    pub(crate) fn from_clarabel(status: clarabel::solver::SolverStatus) -> Self {
        use clarabel::solver::SolverStatus as S;
        match status {
            S::Solved => LpStatus::Optimal,
            S::AlmostSolved => LpStatus::AlmostOptimal,
            S::PrimalInfeasible => LpStatus::Infeasible,
            S::AlmostPrimalInfeasible => LpStatus::AlmostInfeasible,
            S::DualInfeasible => LpStatus::Unbounded,
            S::AlmostDualInfeasible => LpStatus::AlmostUnbounded,
            S::MaxIterations => LpStatus::MaxIterations,
            S::MaxTime => LpStatus::MaxTime,
            S::NumericalError => LpStatus::NumericalError,
            S::InsufficientProgress => LpStatus::InsufficientProgress,
            S::Unsolved | S::CallbackTerminated => LpStatus::Interrupted,
        }
    }
}
