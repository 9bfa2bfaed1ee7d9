//! Export of the LP that [`crate::solve`] solves, in free MPS, for checking it with another solver (HiGHS).
//!
//! The file holds the same rows and the same variables as the solve, **unscaled** (in the model's units; the
//! solve scales the cost-bound rows and the objective internally) and without the `-I x <= 0` block, which is
//! MPS's default lower bound of 0 on every column (so there is no `BOUNDS` section).

use std::io::Write;

use lcmdp::ChoiceId;

use crate::index::{LpIndex, NONE, RawReach, column_entries, initial_target_mass};
use crate::{Error, LpProblem, Sense};

/// What [`write_mps`] wrote: sizes, and the constants that are not in the file's rows.
#[derive(Clone, Debug, PartialEq)]
pub struct LpExportInfo {
    /// Constraint rows (the objective row `obj` not counted): flow, then cost bound, then reach rows. Equals
    /// [`crate::LpSolution::num_constraints`].
    pub num_rows: usize,
    /// Flow rows (`E`), one per transient state in the LP.
    pub num_flow_rows: usize,
    /// Columns, one per LP variable. Equals [`crate::LpSolution::num_variables`].
    pub num_columns: usize,
    /// Non-zero entries of the constraint rows (objective entries not counted).
    pub num_nonzeros: usize,
    /// The constant term of the objective: always `0` (the objective is `sum rho C_0` with no constant), so the
    /// optimum of the file is the solve's [`crate::LpSolution::objective`] as it is.
    pub objective_offset: f64,
    /// Per reach bound: the constant `beta(target)` (initial mass already on target goal states) that was moved
    /// to the right-hand side. The file's row reads `sum rho P(target|x,a) >= P_l - beta(target)`, so the reach
    /// probability of a solution is the row's activity plus this number.
    pub reach_initial_mass: Vec<f64>,
}

/// Writes the LP of `problem` as free MPS to `w`, streaming it (wrap a file in a `BufWriter`).
///
/// # Layout
/// - `NAME lcmdp_lp`; for [`Sense::Maximize`] an `OBJSENSE` section with `MAX` (the objective is not negated);
/// - `ROWS`: `N obj`; `E flow_<s>` for every transient state `s` in the LP (state id, increasing); `L bound_<cost>`
///   per [`crate::CostBound`]; `G reach_<name>` per [`crate::ReachBound`]. Names are sanitised (every character
///   other than an ASCII letter, digit or `_` becomes `_`) and made unique by appending `_<index of the bound>`;
/// - `COLUMNS`: `x_<s>_<c>` for every kept choice `c` (the model's [`ChoiceId`], not a position within the
///   state) of a state `s` in the LP, in choice order, one entry per line, zeros left out (a column with no
///   entry at all gets an explicit `obj 0` so that it is still declared). Flow entries are `1 - P(s|c)` on the
///   row of `s` and `-P(y|c)` on the row of every other successor `y` in the LP; bound entries `C_i(c)`; reach
///   entries `P(target|c)`;
/// - `RHS` (name `rhs`, zeros left out): `beta(s)` on flow rows, `B_i` on bound rows, `P_l - beta(target)` on
///   reach rows (see [`LpExportInfo::reach_initial_mass`]);
/// - no `BOUNDS`: every variable is `>= 0`, MPS's default; then `ENDATA`.
///
/// Numbers are written so that they read back to the same `f64` (shortest round-trip form, in exponent form
/// outside `[1e-4, 1e16)`). Every name is free of spaces, so the file is also valid fixed-field-free MPS as
/// HiGHS, CPLEX and GLPK read it (not strict fixed-column MPS: names can be longer than 8 characters).
///
/// # Errors
/// The same malformed problems as [`crate::solve`] (unknown cost id, non-finite bound, probability outside
/// `[0, 1]`, mask of the wrong length), checked before anything is written; [`Error::Write`] if `w` fails.
///
/// # Complexity
/// One pass over the kept choices' transitions; memory `O(#states + #bounds + #reach)` besides `w`'s buffer.
pub fn write_mps(problem: &LpProblem<'_>, w: &mut impl Write) -> Result<LpExportInfo, Error> {
    crate::validate::validate_problem(problem)?;
    write_mps_unchecked(problem, w).map_err(Error::Write)
}

/// [`write_mps`] after validation: only `io` errors remain.
fn write_mps_unchecked(problem: &LpProblem<'_>, w: &mut impl Write) -> std::io::Result<LpExportInfo> {
    let model = problem.model;
    let index = LpIndex::new(model, problem.keep_choice);
    let reach: Vec<RawReach<'_>> =
        problem.reach.iter().map(|r| RawReach { target: r.target, min: r.min_probability }).collect();
    let (nf, nb) = (index.num_rows, problem.bounds.len());

    // Row names: flow rows are named from their state on the fly (`row_state`), the few bound and reach rows
    // once here.
    let mut row_state = vec![NONE; nf];
    for (s, &r) in index.state_row.iter().enumerate() {
        if r != NONE {
            row_state[r as usize] = s as u32;
        }
    }
    let mut used = std::collections::HashSet::new();
    let mut side_names: Vec<String> = Vec::with_capacity(nb + reach.len());
    for (i, b) in problem.bounds.iter().enumerate() {
        side_names.push(unique_name(&mut used, "bound_", &model.cost_names()[b.cost.as_usize()], i));
    }
    for (j, r) in problem.reach.iter().enumerate() {
        side_names.push(unique_name(&mut used, "reach_", &r.name, j));
    }
    let row_name = |w: &mut dyn Write, r: usize| -> std::io::Result<()> {
        if r < nf { write!(w, "flow_{}", row_state[r]) } else { w.write_all(side_names[r - nf].as_bytes()) }
    };

    writeln!(w, "NAME lcmdp_lp")?;
    if problem.sense == Sense::Maximize {
        writeln!(w, "OBJSENSE\n    MAX")?;
    }
    writeln!(w, "ROWS\n N  obj")?;
    for &s in &row_state {
        writeln!(w, " E  flow_{s}")?;
    }
    for (r, name) in side_names.iter().enumerate() {
        writeln!(w, " {}  {name}", if r < nb { 'L' } else { 'G' })?;
    }

    writeln!(w, "COLUMNS")?;
    let mut column: Vec<(usize, f64)> = Vec::new();
    let mut nnz = 0usize;
    for &c in &index.var_choice {
        let cid = ChoiceId::new(c as usize);
        let s = model.state_of(cid).as_usize();
        column_entries(model, &index, c as usize, &problem.bounds, &reach, &mut column);
        nnz += column.len();
        let obj = model.cost(cid, problem.objective);
        if obj != 0.0 || column.is_empty() {
            write!(w, "    x_{s}_{c}  obj  ")?;
            write_num(w, obj)?;
            writeln!(w)?;
        }
        for &(r, v) in &column {
            // The solve keeps reach rows as `-sum rho P <= beta - P_l`; the file states them as `>=` rows.
            let v = if r >= nf + nb { -v } else { v };
            write!(w, "    x_{s}_{c}  ")?;
            row_name(w, r)?;
            w.write_all(b"  ")?;
            write_num(w, v)?;
            writeln!(w)?;
        }
    }

    writeln!(w, "RHS")?;
    // Flow right-hand sides in row order; a state listed twice in the initial distribution keeps its last mass,
    // as in the solve's assembly.
    let mut init: Vec<(u32, f64)> = model
        .initial()
        .iter()
        .filter_map(|&(s, p)| {
            let r = index.state_row[s.as_usize()];
            (r != NONE).then_some((r, p))
        })
        .collect();
    init.sort_by_key(|&(r, _)| r);
    for (i, &(r, p)) in init.iter().enumerate() {
        if init.get(i + 1).is_some_and(|&(r2, _)| r2 == r) || p == 0.0 {
            continue;
        }
        write!(w, "    rhs  flow_{}  ", row_state[r as usize])?;
        write_num(w, p)?;
        writeln!(w)?;
    }
    // `+ 0.0` turns the `-0.0` of an empty sum into `0.0`.
    let reach_initial_mass: Vec<f64> = reach.iter().map(|r| initial_target_mass(model, r.target) + 0.0).collect();
    let side_rhs =
        problem.bounds.iter().map(|b| b.max).chain(reach.iter().zip(&reach_initial_mass).map(|(r, &m)| r.min - m));
    for (name, v) in side_names.iter().zip(side_rhs) {
        if v != 0.0 {
            write!(w, "    rhs  {name}  ")?;
            write_num(w, v)?;
            writeln!(w)?;
        }
    }
    writeln!(w, "ENDATA")?;
    Ok(LpExportInfo {
        num_rows: nf + nb + reach.len(),
        num_flow_rows: nf,
        num_columns: index.num_vars(),
        num_nonzeros: nnz,
        objective_offset: 0.0,
        reach_initial_mass,
    })
}

/// `prefix` + `name` sanitised, made unique among `used` by appending `_<i>` (and more if that is taken too).
fn unique_name(used: &mut std::collections::HashSet<String>, prefix: &str, name: &str, i: usize) -> String {
    let clean: String = name.chars().map(|ch| if ch.is_ascii_alphanumeric() || ch == '_' { ch } else { '_' }).collect();
    let mut candidate = format!("{prefix}{clean}");
    while used.contains(&candidate) {
        candidate = format!("{candidate}_{i}");
    }
    used.insert(candidate.clone());
    candidate
}

/// Writes `v` in a form that parses back to the same `f64`: Rust's shortest round-trip digits, plain in
/// `[1e-4, 1e16)` and in exponent form outside (so that `1e-300` does not take 300 characters).
fn write_num(w: &mut (impl Write + ?Sized), v: f64) -> std::io::Result<()> {
    let a = v.abs();
    if v == 0.0 {
        w.write_all(b"0")
    } else if (1e-4..1e16).contains(&a) {
        write!(w, "{v}")
    } else {
        write!(w, "{v:e}")
    }
}

#[cfg(test)]
mod tests;
