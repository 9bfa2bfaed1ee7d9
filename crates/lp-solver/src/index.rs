//! Which states and choices are in the occupation-measure LP, and what a column of it holds: the structure that
//! the clarabel method, the MPS export and the decomposition's SSP all read.

use lcmdp::{ChoiceId, Lcmdp, StateId};

use crate::CostBound;

/// Marks "not in the LP" in the index arrays.
pub(crate) const NONE: u32 = u32::MAX;

/// Which states and choices are in the LP.
///
/// # Invariants
/// - `state_row[s]` is the flow row of `s` (increasing in `s`) or [`NONE`] for goal states and transient states
///   without a kept choice;
/// - `var_choice` lists the kept choices of states in the LP in increasing order, `choice_var` is its inverse
///   (or [`NONE`]).
#[derive(Clone, Debug)]
pub(crate) struct LpIndex {
    pub(crate) state_row: Vec<u32>,
    pub(crate) choice_var: Vec<u32>,
    pub(crate) var_choice: Vec<u32>,
    pub(crate) num_rows: usize,
}

impl LpIndex {
    /// The index for `model` with the choices `keep` (all if `None`); lengths were checked by the caller.
    pub(crate) fn new(model: &Lcmdp, keep: Option<&[bool]>) -> Self {
        let n = model.num_states();
        let mut state_row = vec![NONE; n];
        let mut choice_var = vec![NONE; model.num_choices()];
        let mut var_choice = Vec::new();
        let mut num_rows = 0usize;
        for (s, row) in state_row.iter_mut().enumerate() {
            let sid = StateId::new(s);
            if model.is_goal(sid) {
                continue;
            }
            let mut any = false;
            for c in model.choice_range(sid) {
                if keep.is_none_or(|k| k[c]) {
                    choice_var[c] = var_choice.len() as u32;
                    var_choice.push(c as u32);
                    any = true;
                }
            }
            if any {
                *row = num_rows as u32;
                num_rows += 1;
            }
        }
        LpIndex { state_row, choice_var, var_choice, num_rows }
    }

    /// Number of LP variables.
    pub(crate) fn num_vars(&self) -> usize {
        self.var_choice.len()
    }
}

/// A reach constraint with its goal-and-target mask.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RawReach<'a> {
    pub(crate) target: &'a [bool],
    pub(crate) min: f64,
}

/// `P(target | c)`: the probability that choice `c` moves into a goal state flagged in `target`.
#[inline]
pub(crate) fn target_probability(model: &Lcmdp, c: usize, target: &[bool]) -> f64 {
    let (ts, ps) = model.successors(ChoiceId::new(c));
    ts.iter()
        .zip(ps)
        .filter(|&(&t, _)| target[t as usize] && model.is_goal(StateId::new(t as usize)))
        .map(|(_, &p)| p)
        .sum()
}

/// `beta(target)`: the initial mass on goal states flagged in `target`.
pub(crate) fn initial_target_mass(model: &Lcmdp, target: &[bool]) -> f64 {
    model.initial().iter().filter(|(s, _)| target[s.as_usize()] && model.is_goal(*s)).map(|&(_, p)| p).sum()
}

/// The unscaled constraint entries `(row, value)` of the column of choice `c` (a choice of a state in the LP,
/// kept), in increasing row order, zeros left out, the `-I` block excluded; `out` is cleared first.
///
/// Rows are numbered as in the module doc: flow rows `0..num_rows`, then one row per cost bound (entry
/// `C_i(c)`, not scaled), then one per reach bound (entry `-P(target | c)`). This is the one place that says
/// what a column of the LP holds: the clarabel assembly (`lp`) and the MPS export both read it.
pub(crate) fn column_entries(
    model: &Lcmdp,
    index: &LpIndex,
    c: usize,
    bounds: &[CostBound],
    reach: &[RawReach<'_>],
    out: &mut Vec<(usize, f64)>,
) {
    out.clear();
    let (nf, nb) = (index.num_rows, bounds.len());
    let cid = ChoiceId::new(c);
    let xr = index.state_row[model.state_of(cid).as_usize()];
    debug_assert_ne!(xr, NONE);
    let mut push = |r: usize, v: f64| {
        if v != 0.0 {
            out.push((r, v));
        }
    };
    let (ts, ps) = model.successors(cid);
    // Flow rows: +1 on the diagonal, -P(y|c) for successors y in the LP (rows sorted: state_row is increasing
    // in the state id and successors are sorted); a self-loop's -P merges into the diagonal.
    let mut diag_done = false;
    for (&t, &p) in ts.iter().zip(ps) {
        let tr = index.state_row[t as usize];
        if tr == NONE || p == 0.0 {
            continue;
        }
        if !diag_done && tr >= xr {
            diag_done = true;
            if tr == xr {
                push(xr as usize, 1.0 - p);
                continue;
            }
            push(xr as usize, 1.0);
        }
        push(tr as usize, -p);
    }
    if !diag_done {
        push(xr as usize, 1.0);
    }
    for (i, b) in bounds.iter().enumerate() {
        push(nf + i, model.cost(cid, b.cost));
    }
    for (j, r) in reach.iter().enumerate() {
        push(nf + nb + j, -target_probability(model, c, r.target));
    }
}
