//! Exact parametric curves of the decomposition: the optimal value as a function of one coupling row's
//! right-hand side, piece by piece from the bases of the master LP (see [`crate::parametric_curve`]).
//!
//! With the columns fixed, the master's value is piecewise linear in the right-hand side `t`, and a basis is
//! optimal on an interval of `t` (its ranging) with constant duals. The Lagrangian bound at those duals is
//! linear in `t` with the same slope, so one pricing solve certifies the basis' whole interval: the gap between
//! the master's value and the bound is the same at every `t` of it. When the pricing solve finds a better
//! column instead, it joins the master and the master is re-solved at the piece's start. A piece ends where the
//! basis stops being feasible; a dual simplex pivot there gives the next piece's basis.

use std::time::Instant;

use super::master::Simplex;
use super::{Ctx, Goal, PHASE1_FEASIBLE, Session, seed, unit};
use crate::index::LpIndex;
use crate::validate::validate;
use crate::{Error, LpProblem, LpSettings, LpStatus, Sense, WarmStart};

/// Which right-hand side a [`crate::parametric_curve`] varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CurveRow {
    /// `bounds[i].max`.
    Bound(usize),
    /// `reach[j].min_probability`.
    Reach(usize),
}

/// One linear piece of a [`ParametricCurve`]: the value is `value_from + slope (t - from)` on `[from, to]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CurvePiece {
    /// Where the piece starts.
    pub from: f64,
    /// Where it ends.
    pub to: f64,
    /// The master's value at `from`: the value of a mixture of the piece's columns.
    pub value_from: f64,
    /// The master's value at `to`.
    pub value_to: f64,
    /// `dV/dt` on the piece: the varied row's dual in the piece's basis (`-price` for a cost budget, `+price`
    /// for a probability), exact for the master; the chord when kinks were merged into the piece.
    pub slope: f64,
    /// The certified gap: the true optimum lies in `[value - gap, value]` everywhere on the piece (`+inf` when
    /// the piece is not certified); for a piece with merged kinks it includes their depth below the chord.
    pub gap: f64,
    /// A bound on `|V'(x) - slope|` at the piece's midpoint: `2 (gap + e) / (to - from)`, `e` the columns'
    /// evaluation allowance ([`EVALUATION_ALLOWANCE`] of `max(1, |V|) + |slope| max(1, |t|)`); `+inf` when the
    /// piece is not certified or has no width.
    /// (`V` is convex and lies in the band `[line - gap, line + e]`, so its derivative at `x` lies within
    /// `(gap + e) / (x - from)` below and `(gap + e) / (to - x)` above the slope.)
    pub slope_error: f64,
    /// Kinks of the master's value inside the piece, merged into it: their slopes differed by at most the slope
    /// tolerance, or by no more than the neighbours' bands can tell apart (see [`ParametricCurve::kinks`]).
    pub merged: u32,
}

/// A certified lower line of a [`ParametricCurve`]: `V(x) >= value + slope (x - at)` for every `x`. It is the
/// Lagrangian bound of one pricing solve at a vertex's prices (non-negative), which holds at every right-hand
/// side, not only on the vertex's piece: where the walk cannot certify its vertices (a probability curve's
/// steep end), these lines still bound the curve from below.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowerLine {
    /// Where the pricing solve was (the line's value is the bound there).
    pub at: f64,
    /// The certified lower bound at `at`.
    pub value: f64,
    /// Its slope in the varied right-hand side: `-(price + regularisation)` for a cost budget, `+price` for
    /// a probability.
    pub slope: f64,
}

/// What [`crate::parametric_curve`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct ParametricCurve {
    /// The status of the first solve, at `from`: the curve exists when it is `Optimal`.
    pub status: LpStatus,
    /// The pieces, contiguous, from `from` to [`ParametricCurve::reached`].
    pub pieces: Vec<CurvePiece>,
    /// Where the pieces end: `to`, or where the walk stopped (a failed pivot, the pricing limit).
    pub reached: f64,
    /// Two neighbouring slopes within `slope_tolerance * max(1, |s|)` of each other are one piece.
    pub slope_tolerance: f64,
    /// One entry per breakpoint (between pieces `i` and `i + 1`): an interval `[lo, hi]` around it in which the
    /// true `V` certainly has a kink, or `None` when a neighbour is not certified (or the right one is the flat
    /// part of a budget curve whose kink the bands cannot prove). Neighbours whose slopes differ by no more
    /// than `band_l / w_l + band_r / w_r` (`band` = gap + evaluation allowance, `w` = width) could both lie on
    /// one line of `V`, and are merged; every other breakpoint is a real kink of `V` within its interval.
    pub kinks: Vec<Option<[f64; 2]>>,
    /// The lower lines of the pricing solves whose vertices were not certified (see [`LowerLine`]).
    pub lower_lines: Vec<LowerLine>,
    /// Pricing solves of the walk (after the first solve at `from`).
    pub pricing_solves: u32,
    /// Column-generation iterations of the first solve.
    pub first_iterations: u32,
    /// Simplex pivots of the master, in all.
    pub pivots: usize,
    /// Columns held at the end.
    pub columns: usize,
    /// Gauss-Seidel sweeps, in all.
    pub sweeps: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Neighbouring pieces whose slopes agree to this (relative) are merged.
pub(crate) const SLOPE_TOLERANCE: f64 = 1e-8;

/// The columns' evaluation allowance, relative: their costs and probabilities come from occupation measures
/// solved to 1e-11 (or by sparse LU), so the master's value, exact for its columns, may lie this much of
/// `max(1, |V|)` above the mixture's true value, and its row this much of `max(1, |t|)` off `t` (times the
/// slope, in value). An allowance, not a rigorous bound.
pub const EVALUATION_ALLOWANCE: f64 = 1e-11;

/// The most pricing solves of one piece before the walk gives up on it.
const MAX_PRICING_PER_PIECE: u32 = 200;

/// The exact optimal value of `problem` as a function of one right-hand side `t` (a cost budget or a reach
/// probability, [`CurveRow`]) on `[from, to]`, by the decomposition: one column generation at `from`, then a walk
/// over the bases of its master LP (an exact dense simplex), each piece certified by one pricing solve at its
/// basis' duals (more when the pricing finds better columns, which then join the master). The pieces are the
/// master's bases: a breakpoint is where the basis changes, a slope is the varied row's dual in the basis (so
/// neighbouring pieces meet at their common end by construction), and where the row is slack the slope is 0.
/// Neighbouring slopes that agree within [`ParametricCurve::slope_tolerance`] are merged, and counted.
///
/// Every piece is certified to the settings' `gap_tolerance`: the true optimum lies within [`CurvePiece::gap`]
/// below the piece's line. `from` must be feasible (else the status says why and there are no pieces); the walk
/// stops early (at [`ParametricCurve::reached`]) when the rows cannot be met beyond a point, or a pivot fails.
/// `warm` as for [`crate::solve_warm`]. Minimisation only.
///
/// # Errors
/// As [`crate::solve`]; a row out of range or a bad interval is [`Error::Settings`] with the field `curve`.
///
/// # Example
/// The crate example (`safe`: risk 0, length 4; `fast`: risk 2, length 2 in expectation): risk `4 - B` for a length
/// budget `B` in `[2, 4]`, 0 beyond.
/// ```
/// use lcmdp::{CostId, LcmdpBuilder, StateId};
/// use lp_solver::{CostBound, CurveRow, LpProblem, LpSettings, WarmStart, parametric_curve};
///
/// let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
/// b.add_choice(StateId::new(0), "safe", &[(StateId::new(1), 1.0)], &[0.0, 4.0]);
/// b.add_choice(StateId::new(0), "fast", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[1.0, 1.0]);
/// b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
/// let model = b.build()?;
/// let mut problem = LpProblem::new(&model, CostId::new(0));
/// problem.bounds.push(CostBound { cost: CostId::new(1), max: 3.0 });
/// let c = parametric_curve(&problem, &LpSettings::default(), CurveRow::Bound(0), 2.5, 6.0, &mut WarmStart::new())?;
/// assert_eq!(c.pieces.len(), 2);
/// assert!((c.pieces[0].slope + 1.0).abs() < 1e-12 && (c.pieces[0].to - 4.0).abs() < 1e-12);
/// assert!((c.pieces[0].value_from - 1.5).abs() < 1e-12);
/// assert_eq!((c.pieces[1].slope, c.pieces[1].value_to), (0.0, 0.0));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn parametric_curve(
    problem: &LpProblem<'_>,
    settings: &LpSettings,
    row: CurveRow,
    from: f64,
    to: f64,
    warm: &mut WarmStart,
) -> Result<ParametricCurve, Error> {
    let start = Instant::now();
    if problem.sense == Sense::Maximize {
        return Err(Error::DecompositionCannotMaximize);
    }
    let nb = problem.bounds.len();
    let (k, valid) = match row {
        CurveRow::Bound(i) => (i, i < nb),
        CurveRow::Reach(j) => (nb + j, j < problem.reach.len()),
    };
    let bad = |value: String, expected: &'static str| Error::Settings { field: "curve", value, expected };
    if !valid {
        return Err(bad(format!("{row:?}"), "a bound or reach bound of the problem"));
    }
    if !(from.is_finite() && to.is_finite() && from <= to) {
        return Err(bad(format!("[{from}, {to}]"), "a finite interval with from <= to"));
    }
    let mut problem = problem.clone();
    set_row(&mut problem, row, from);
    validate(&problem, settings)?;
    let index = LpIndex::new(problem.model, problem.keep_choice);
    let (mut session, slot) = Session::open(&problem, settings, &index, start, Some(warm.decomposition()));
    let out = walk(&mut session, k, from, to);
    session.close(slot);
    let mut out = out?;
    out.seconds = start.elapsed().as_secs_f64();
    Ok(out)
}

/// Whether [`parametric_curve`] is the method that `settings` gives `problem`: it minimises, and the method is
/// [`crate::Method::Decomposition`], or [`crate::Method::Auto`] on more than
/// [`crate::AUTO_DECOMPOSITION_VARIABLES`] LP variables (as [`crate::solve`] picks).
pub fn curve_by_decomposition(problem: &LpProblem<'_>, settings: &LpSettings) -> bool {
    problem.sense == Sense::Minimize
        && match settings.method {
            crate::Method::Decomposition => true,
            crate::Method::Auto => {
                LpIndex::new(problem.model, problem.keep_choice).num_vars() > crate::AUTO_DECOMPOSITION_VARIABLES
            }
            _ => false,
        }
}

fn set_row(problem: &mut LpProblem<'_>, row: CurveRow, t: f64) {
    match row {
        CurveRow::Bound(i) => problem.bounds[i].max = t,
        CurveRow::Reach(j) => problem.reach[j].min_probability = t,
    }
}

/// The first solve at `from` (phases 1 and 2 of the column generation), then the walk over the master's bases.
fn walk(session: &mut Session<'_>, k: usize, from: f64, to: f64) -> Result<ParametricCurve, Error> {
    let Session { ctx, columns, seeds, .. } = session;
    let problem = ctx.problem;
    let nk = problem.model.cost_names().len();
    let (nb, nr) = (problem.bounds.len(), problem.reach.len());
    let mut out = ParametricCurve {
        status: LpStatus::Infeasible,
        pieces: Vec::new(),
        reached: from,
        slope_tolerance: SLOPE_TOLERANCE,
        kinks: Vec::new(),
        lower_lines: Vec::new(),
        pricing_solves: 0,
        first_iterations: 0,
        pivots: 0,
        columns: 0,
        sweeps: 0,
        seconds: 0.0,
    };
    if ctx.pricer.ssp.stuck_initial > 0.0 {
        return Ok(out);
    }
    let goal = Goal { obj_cost: unit(nk, problem.objective.as_usize()), obj_reach: vec![0.0; nr], with_reach: true };
    let bound_costs: Vec<lcmdp::CostId> = problem.bounds.iter().map(|b| b.cost).collect();
    if !seeds.as_ref().is_some_and(|s| s.objective == problem.objective && s.bounds == bound_costs) {
        *seeds = Some(seed(ctx, columns, &goal)?);
    }
    let p1 = ctx.generate(columns, &goal, true)?;
    out.first_iterations = p1.iterations;
    if !p1.converged || p1.total > PHASE1_FEASIBLE {
        out.status = if p1.lower_bound > PHASE1_FEASIBLE || p1.converged {
            LpStatus::Infeasible
        } else {
            LpStatus::InsufficientProgress
        };
        out.sweeps = ctx.pricer.sweeps;
        return Ok(out);
    }
    let p2 = ctx.generate(columns, &goal, false)?;
    out.first_iterations += p2.iterations;
    // A phase 2 that stalls (the interior-point master on near-collinear columns) leaves its columns to the
    // walk, whose exact master prices on at `from` until the first piece is certified.
    out.status = LpStatus::Optimal;
    columns.iter_mut().for_each(|c| c.occupation = None);

    let gap_tol = ctx.settings.gap_tolerance;
    let scale = columns.iter().map(|c| Ctx::objective_of(&goal, c).abs()).fold(1.0, f64::max);
    let mut penalty = 1e3 * scale;
    let obj: Vec<f64> = columns.iter().map(|c| Ctx::objective_of(&goal, c)).collect();
    let rows = ctx.rows(columns, &goal, penalty);
    let mut simplex = Simplex::new(&obj, &rows);
    let slope_sign = if k < nb { -1.0 } else { 1.0 };
    let mut t = from;
    let mut raw: Vec<CurvePiece> = Vec::new();
    if !simplex.primal() {
        out.sweeps = ctx.pricer.sweeps;
        return Ok(out);
    }
    let mut tries = 0u32;
    let mut vi_tol = 1e-9;
    let mut tight = false;
    'pieces: loop {
        if !simplex.face_right(k) {
            break;
        }
        // A violated row (or one about to be): no mixture of the columns meets the rows beyond here (the steep
        // end of a probability curve), or the penalty is below the row's true price. The pricing at the vertex's
        // prices (the penalty's, on the violated row) looks for a column that meets it further first; when it
        // finds none, the penalty rises.
        let violating = simplex.violating(k);
        if violating && penalty > 1e12 * scale {
            break;
        }
        let ms = simplex.vertex();
        let (step, _) = simplex.ray(k);
        let end = (t + step).min(to);
        // The Lagrangian at the vertex's prices, at `t`.
        let mut cost_w = goal.obj_cost.clone();
        let mut reach_w = goal.obj_reach.clone();
        let mut constant = 0.0;
        for (b, bound) in problem.bounds.iter().enumerate() {
            cost_w[bound.cost.as_usize()] += ms.price[b];
            let rhs = if b == k { t } else { bound.max };
            constant -= ms.price[b] * rhs;
        }
        for (j, r) in problem.reach.iter().enumerate() {
            reach_w[j] += ms.price[nb + j];
            let rhs = if nb + j == k { t } else { r.min_probability };
            constant += ms.price[nb + j] * rhs;
        }
        let before: Vec<f64> = problem.bounds.iter().map(|b| cost_w[b.cost.as_usize()]).collect();
        let _ = ctx.regularize(&mut cost_w, &reach_w, if tight { 0.0 } else { 1e-7 });
        for (b, bound) in problem.bounds.iter().enumerate() {
            let eta = cost_w[bound.cost.as_usize()] - before[b];
            let rhs = if b == k { t } else { bound.max };
            constant -= eta * rhs;
        }
        let priced = ctx.price(&cost_w, &reach_w, vi_tol, true);
        out.pricing_solves += 1;
        tries += 1;
        let lb = priced.certified + constant;
        let gap = ms.objective - lb;
        // Two-sided: a bound above the vertex's value by more than the tolerance means the vertex is not
        // feasible by that much (its columns' probabilities are known to 1e-11, which a price of 1e10 per unit
        // of probability turns into 0.1 of value, at the steep end of a probability curve): not certified, and
        // no column can help.
        let tol_abs = gap_tol * ms.objective.abs().max(1.0);
        let certified = gap.abs() <= tol_abs;
        // The bound is linear in the varied right-hand side at these prices, and holds at every one of them.
        if !certified && lb.is_finite() && ms.price.iter().all(|&p| p >= 0.0) {
            let slope = if k < nb {
                let eta = cost_w[problem.bounds[k].cost.as_usize()] - before[k];
                -(ms.price[k] + eta)
            } else {
                ms.price[k]
            };
            out.lower_lines.push(LowerLine { at: t, value: lb, slope });
        }
        let known = Ctx::known(columns, &priced.pick) || gap < -tol_abs;
        if !certified && !known && tries < MAX_PRICING_PER_PIECE {
            vi_tol = (gap / ms.objective.abs().max(1.0) * 1e-3).clamp(1e-13, 1e-6);
            let Some(mut c) = ctx.column(priced.pick, Some(&priced.values)) else {
                return Err(Error::NotConverged { policy: "a pricing policy", max_sweeps: ctx.settings.max_sweeps });
            };
            c.occupation = None;
            let a: Vec<f64> = ctx.rows(std::slice::from_ref(&c), &goal, penalty).iter().map(|r| r.a[0]).collect();
            simplex.push_column(Ctx::objective_of(&goal, &c), &a);
            columns.push(c);
            if !simplex.primal() {
                break 'pieces;
            }
            continue;
        }
        if violating {
            penalty *= 100.0;
            for (r, c) in ctx.rows(&[], &goal, penalty).iter().enumerate() {
                simplex.set_slack_cost(r, c.slack_cost);
            }
            if !simplex.primal() {
                break;
            }
            continue;
        }
        if !certified && !tight {
            tight = true;
            vi_tol = 1e-16;
            continue;
        }
        let slope = slope_sign * ms.price[k] + 0.0; // (+ 0.0: a slack row's -0 dual is 0)
        raw.push(CurvePiece {
            from: t,
            to: end,
            value_from: ms.objective,
            value_to: ms.objective + slope * (end - t),
            slope,
            gap: if certified { gap.max(0.0) } else { f64::INFINITY },
            slope_error: f64::INFINITY,
            merged: 0,
        });
        out.reached = end;
        if end >= to || !simplex.advance(k, end) {
            break;
        }
        t = end;
        tries = 0;
        tight = false;
        vi_tol = 1e-9;
    }
    // The pieces above were certified with the columns of their time; a later column can lower the master's
    // value on an earlier piece (within its gap). One more walk over the final master, without pricing, gives
    // the curve of the final columns, whose neighbours agree by construction; each of its pieces keeps the
    // largest gap certified on its interval (the final master is below the first walk's, the bounds stay).
    let obj: Vec<f64> = columns.iter().map(|c| Ctx::objective_of(&goal, c)).collect();
    let mut last = Simplex::new(&obj, &ctx.rows(columns, &goal, penalty));
    let reached = out.reached;
    if !p2.converged && raw.first().is_none_or(|p| !p.gap.is_finite()) {
        out.status = LpStatus::InsufficientProgress;
        out.reached = from;
        out.pivots = simplex.pivots;
        out.sweeps = ctx.pricer.sweeps;
        return Ok(out);
    }
    let pieces = if last.primal() { master_walk(&mut last, k, slope_sign, from, reached, &raw) } else { Vec::new() };
    out.reached = pieces.last().map_or(from, |p| p.to);
    out.pieces = merge(pieces, SLOPE_TOLERANCE);
    out.kinks = out.pieces.windows(2).map(|w| kink(&w[0], &w[1])).collect();
    out.pivots = simplex.pivots + last.pivots;
    out.columns = simplex.num_columns();
    out.sweeps = ctx.pricer.sweeps;
    Ok(out)
}

/// The master's pieces on `[from, to]` from its optimal basis at `from`, with the gaps of `certified` (the
/// largest on each piece's interval; `+inf` where none covers it).
fn master_walk(
    s: &mut Simplex,
    k: usize,
    slope_sign: f64,
    from: f64,
    to: f64,
    certified: &[CurvePiece],
) -> Vec<CurvePiece> {
    let mut out = Vec::new();
    let mut t = from;
    while t < to {
        if !s.face_right(k) || s.violating(k) {
            break;
        }
        let ms = s.vertex();
        let end = (t + s.ray(k).0).min(to);
        let slope = slope_sign * ms.price[k] + 0.0; // (+ 0.0: a slack row's -0 dual is 0)
        let gap =
            certified.iter().filter(|c| c.from < end && c.to > t).map(|c| c.gap).fold(f64::NEG_INFINITY, f64::max);
        // The inherited gaps hold only where this walk is at or below the first one (it is, when both are
        // optimal): checked at both ends, since both are linear on the piece's intersection with each first piece.
        let value_to = ms.objective + slope * (end - t);
        let above = |x: f64, v: f64| {
            certified.iter().filter(|c| c.from <= x && x <= c.to).any(|c| {
                let first = c.value_from + c.slope * (x - c.from);
                v > first + 1e-9 * first.abs().max(1.0)
            })
        };
        let inner = certified.iter().flat_map(|c| [c.from, c.to]).filter(|&x| x > t && x < end);
        let below = !above(t, ms.objective)
            && !above(end, value_to)
            && inner.clone().all(|x| !above(x, ms.objective + slope * (x - t)));
        out.push(CurvePiece {
            from: t,
            to: end,
            value_from: ms.objective,
            value_to,
            slope,
            gap: if gap.is_finite() && below { gap } else { f64::INFINITY },
            slope_error: f64::INFINITY,
            merged: 0,
        });
        if end >= to || !s.advance(k, end) {
            break;
        }
        t = end;
    }
    out
}

/// `gap + e` of a piece: the width of the band `[line - gap, line + e]` that holds `V` on it, `e` the
/// columns' evaluation allowance in value and, through the slope, in the varied row (a mixture the master
/// puts at `t` may sit [`EVALUATION_ALLOWANCE`] of the row away from it).
fn band(p: &CurvePiece) -> f64 {
    let value = p.value_from.abs().max(p.value_to.abs()).max(1.0);
    let row = p.from.abs().max(p.to.abs()).max(1.0);
    p.gap + EVALUATION_ALLOWANCE * (value + p.slope.abs() * row)
}

/// Whether the bands of two certified neighbours of positive width cannot tell their slopes apart: a line
/// within `a`'s band on `a` and within `b`'s on `b` exists when `|s_b - s_a| <= band_a / w_a + band_b / w_b`.
fn indistinct(a: &CurvePiece, b: &CurvePiece) -> bool {
    let (wa, wb) = (a.to - a.from, b.to - b.from);
    a.gap.is_finite()
        && b.gap.is_finite()
        && wa > 0.0
        && wb > 0.0
        && (b.slope - a.slope).abs() <= band(a) / wa + band(b) / wb
}

/// Where the true `V` has a kink around the breakpoint between the certified neighbours `a` and `b`:
/// convexity and the bands give `V'(t - r1) <= s_a + band_a / r1` and `V'(t + r2) >= s_b - band_b / r2`, so
/// `V'` rises inside `(t - r1, t + r2)` when `band_a / r1 + band_b / r2 < s_b - s_a` (with `r1 <= w_a`, `r2 <=
/// w_b`). The symmetric `r = (band_a + band_b) / (s_b - s_a)` when it fits in both pieces, else the narrow
/// side's whole width and the other side's smallest `r`. `None` when a piece is not certified or the
/// slopes are indistinct.
fn kink(a: &CurvePiece, b: &CurvePiece) -> Option<[f64; 2]> {
    if !(a.gap.is_finite() && b.gap.is_finite()) || indistinct(a, b) {
        return None;
    }
    let (wa, wb) = (a.to - a.from, b.to - b.from);
    let (ga, gb) = (band(a), band(b));
    let d = (b.slope - a.slope).abs();
    let t = a.to;
    let r = (ga + gb) / d;
    let (r1, r2) = if r <= wa && r <= wb {
        (r, r)
    } else if wa < r {
        (wa, (gb / (d - ga / wa)).min(wb))
    } else {
        ((ga / (d - gb / wb)).min(wa), wb)
    };
    Some([(t - r1).max(a.from), (t + r2).min(b.to)])
}

/// Merges neighbouring pieces whose slopes agree within `tol * max(1, |s|)`, pieces of zero width, and
/// certified neighbours whose bands cannot tell their slopes apart ([`indistinct`]; never into the flat part
/// of a budget curve, slope exactly 0, which the slack solve places) into one piece each: the chord's slope,
/// the largest gap plus the depth of the merged kinks below the chord, and a count of the kinks merged. A
/// merge widens its piece's band by the depth, so the passes repeat until no neighbours merge.
pub(crate) fn merge(raw: Vec<CurvePiece>, tol: f64) -> Vec<CurvePiece> {
    /// A merged piece, its members' largest gap and its inner vertices (the master's values at the merged
    /// breakpoints).
    struct Group {
        piece: CurvePiece,
        own_gap: f64,
        inner: Vec<(f64, f64)>,
    }
    let mut groups: Vec<Group> = raw
        .into_iter()
        .map(|mut p| {
            p.slope_error = slope_error(&p);
            Group { own_gap: p.gap, piece: p, inner: Vec::new() }
        })
        .collect();
    loop {
        let before = groups.len();
        let mut out: Vec<Group> = Vec::with_capacity(before);
        for g in groups {
            if let Some(last) = out.last_mut() {
                let (a, p) = (&last.piece, &g.piece);
                let same = (p.slope - a.slope).abs() <= tol * p.slope.abs().max(a.slope.abs()).max(1.0);
                let blurred = indistinct(a, p) && p.slope != 0.0 && a.slope != 0.0;
                if same || p.to <= p.from || blurred {
                    let a = &mut last.piece;
                    last.inner.push((a.to, a.value_to));
                    last.inner.extend(g.inner);
                    a.to = g.piece.to;
                    a.value_to = g.piece.value_to;
                    last.own_gap = last.own_gap.max(g.own_gap);
                    a.merged += u32::from(g.piece.to > g.piece.from) + g.piece.merged;
                    if a.to > a.from {
                        a.slope = (a.value_to - a.value_from) / (a.to - a.from);
                    }
                    let chord = |x: f64| a.value_from + a.slope * (x - a.from);
                    let depth = last.inner.iter().map(|&(x, v)| chord(x) - v).fold(0.0, f64::max);
                    a.gap = last.own_gap + depth;
                    a.slope_error = slope_error(a);
                    continue;
                }
            }
            out.push(g);
        }
        groups = out;
        if groups.len() == before {
            return groups.into_iter().map(|g| g.piece).collect();
        }
    }
}

/// [`CurvePiece::slope_error`] of `p`.
fn slope_error(p: &CurvePiece) -> f64 {
    let w = p.to - p.from;
    if p.gap.is_finite() && w > 0.0 { 2.0 * band(p) / w } else { f64::INFINITY }
}

#[cfg(test)]
mod tests {
    use lcmdp::{CostId, Lcmdp, LcmdpBuilder, StateId};
    use proptest::prelude::*;

    use super::super::master::{Row, Simplex, solve_master};
    use super::*;
    use crate::solve::tests::{all_deterministic, min_risk_with_length, random_model};
    use crate::{CostBound, Method, solve};

    /// One state whose choices go straight to the goal, choice `i` at length `l[i]` and risk `r[i]`: a mixture's
    /// (length, risk) is a convex combination of the choices', so the least risk under `length <= B` is the
    /// lower convex hull of the points `(l[i], r[i])` at `B`, and its breakpoints are the hull's vertices.
    fn direct(points: &[(f64, f64)]) -> Lcmdp {
        let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
        for (i, &(l, r)) in points.iter().enumerate() {
            b.add_choice(StateId::new(0), &format!("c{i}"), &[(StateId::new(1), 1.0)], &[r, l]);
        }
        b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
        b.build().unwrap()
    }

    fn exact() -> LpSettings {
        LpSettings { method: Method::Decomposition, gap_tolerance: 1e-11, ..LpSettings::default() }
    }

    #[test]
    fn hand_derived_curve_with_close_breakpoints_and_near_slopes() {
        // Hull vertices at lengths 1, 2, 2 + 1e-6, 3, 4, 5, 6 with slopes -5, -3, -1, -1 + 1e-6, -0.5,
        // -0.5 + 2.5e-9 between them, built up from risk 20 at length 1; a dominated choice (2.5, 20) on top.
        // The curve on [1.5, 7]: [1.5, 2] of slope -5, [2, 2 + 1e-6] of slope -3 (breakpoints 1e-6 apart),
        // [2 + 1e-6, 3] of slope -1, [3, 4] of slope -1 + 1e-6 (1e-6 relative from its neighbour, a real kink: the
        // vertex at 3 lies 5e-7 below the chord of its neighbours, far above the 2e-10 gap), then [4, 6] with the
        // kink at 5 merged (slopes 5e-9 relative apart, below the 1e-8 slope tolerance, though its 1.25e-9 depth
        // is above the gap, so the walk finds it: one merge counted), then flat from 6 on (the budget is slack:
        // the least risk of all, r(6)). The tolerance sees a kink by its depth below the chord: the narrow piece's
        // two vertices lie about 1e-6 (2 slope units times 1e-6 of width, halved) below theirs.
        let xs = [1.0, 2.0, 2.0 + 1e-6, 3.0, 4.0, 5.0, 6.0];
        let slopes = [-5.0, -3.0, -1.0, -1.0 + 1e-6, -0.5, -0.5 + 2.5e-9];
        let mut pts = vec![(xs[0], 20.0)];
        for i in 0..slopes.len() {
            let (x, r) = pts[i];
            pts.push((xs[i + 1], r + slopes[i] * (xs[i + 1] - x)));
        }
        let rs: Vec<f64> = pts.iter().map(|p| p.1).collect();
        pts.push((2.5, 20.0));
        let m = direct(&pts);
        let p = min_risk_with_length(&m, 1.5);
        let c = parametric_curve(&p, &exact(), CurveRow::Bound(0), 1.5, 7.0, &mut WarmStart::new()).unwrap();
        assert_eq!(c.status, LpStatus::Optimal);
        let got: Vec<(f64, f64, u32)> = c.pieces.iter().map(|q| (q.to, q.slope, q.merged)).collect();
        assert_eq!(c.pieces.len(), 6, "{got:?}");
        let want_to = [2.0, 2.0 + 1e-6, 3.0, 4.0, 6.0, 7.0];
        let want_slope = [-5.0, -3.0, -1.0, -1.0 + 1e-6, (rs[6] - rs[4]) / 2.0, 0.0];
        let want_merged = [0, 0, 0, 0, 1, 0];
        for (i, q) in c.pieces.iter().enumerate() {
            assert!((q.to - want_to[i]).abs() <= 1e-12, "piece {i}: {got:?}");
            // The narrow piece's slope is a difference of risks 3e-6 apart over 1e-6: 1e-9 of round-off.
            assert!((q.slope - want_slope[i]).abs() <= 1e-8, "piece {i}: {got:?}");
            assert_eq!(q.merged, want_merged[i], "piece {i}: {got:?}");
            // The merged piece's gap is its kink's depth below the chord, 1.25e-9.
            let depth = if i == 4 { 1.25e-9 } else { 0.0 };
            assert!((q.gap - depth).abs() <= 1e-11 * 20.0, "piece {i} gap {}", q.gap);
            // Neighbours meet: each piece starts where and at the value the last one ended.
            if i > 0 {
                assert_eq!(q.from, c.pieces[i - 1].to);
                assert!((q.value_from - c.pieces[i - 1].value_to).abs() <= 1e-12);
            }
        }
        assert!((c.pieces[0].value_from - 17.5).abs() <= 1e-12);
        // The slack part is exactly flat at the least risk of all.
        assert_eq!(c.pieces[5].slope, 0.0);
        assert!((c.pieces[5].value_from - rs[6]).abs() <= 1e-12 && c.pieces[5].value_to == c.pieces[5].value_from);
        assert_eq!(c.reached, 7.0);
    }

    #[test]
    fn breakpoints_a_billionth_apart_on_near_collinear_columns() {
        // Hull vertices at lengths 2, 2 + 1e-9, 2 + 2e-9 and 3 with slopes -4, -3, -2 between them (risk 10 at
        // length 1, slope -5 up to 2): the bases of neighbouring vertices are 1e-9 apart in length, so `B^-1`
        // has entries of 1e9, and in plain f64 their basic values carry 1e-7 of round-off. The pieces, by hand:
        // [1.5, 2] slope -5, [2, 2 + 1e-9] slope -4, [2 + 1e-9, 2 + 2e-9] slope -3, [2 + 2e-9, 3] slope -2, then
        // flat at the least risk.
        let xs = [1.0, 2.0, 2.0 + 1e-9, 2.0 + 2e-9, 3.0];
        let slopes = [-5.0, -4.0, -3.0, -2.0];
        let mut pts = vec![(xs[0], 10.0)];
        for i in 0..slopes.len() {
            let (x, r) = pts[i];
            pts.push((xs[i + 1], r + slopes[i] * (xs[i + 1] - x)));
        }
        let least = pts[4].1;
        let m = direct(&pts);
        let p = min_risk_with_length(&m, 1.5);
        let c = parametric_curve(&p, &exact(), CurveRow::Bound(0), 1.5, 4.0, &mut WarmStart::new()).unwrap();
        let got: Vec<(f64, f64)> = c.pieces.iter().map(|q| (q.to, q.slope)).collect();
        assert_eq!(c.pieces.len(), 5, "{got:?} {:?} {}", c.status, c.reached);
        // The slopes of the 1e-9 pieces are risk differences of 4e-9 over 1e-9: 1e-7 of f64 round-off in the
        // data (the points' risks are rounded to 1e-15 of 10), not the simplex's.
        for (i, (to, slope)) in
            [(2.0, -5.0), (2.0 + 1e-9, -4.0), (2.0 + 2e-9, -3.0), (3.0, -2.0), (4.0, 0.0)].into_iter().enumerate()
        {
            assert!((c.pieces[i].to - to).abs() <= 1e-15, "piece {i}: {got:?}");
            assert!((c.pieces[i].slope - slope).abs() <= 1e-5, "piece {i}: {got:?}");
            assert!(c.pieces[i].gap.is_finite(), "piece {i}: {:?}", c.pieces[i]);
        }
        assert!((c.pieces[4].value_from - least).abs() <= 1e-12);
    }

    #[test]
    fn double_double_keeps_what_f64_drops() {
        use super::super::master::dd_check;
        // (1 + 1e-20) - 1 = 1e-20, and 1/3 * 3 = 1 to 1e-30: both lost in f64.
        let (small, third) = dd_check();
        assert!((small - 1e-20).abs() <= 1e-35, "{small}");
        assert!(third.abs() <= 1e-30, "{third}");
    }

    #[test]
    fn a_reach_row_curve_rises_with_the_probability() {
        // `two_goals` (solve::tests): with q = pi(b), reach = 0.6 + 0.3 q and length = 1 + 2 q, so the least
        // length for reach >= p is 1 for p <= 0.6 and 1 + 2 (p - 0.6) / 0.3 up to p = 0.9, the largest.
        let (m, target) = crate::solve::tests::two_goals();
        let p = crate::solve::tests::reach_problem(&m, &target, 10.0, 0.0);
        let c = parametric_curve(&p, &exact(), CurveRow::Reach(0), 0.0, 0.9, &mut WarmStart::new()).unwrap();
        assert_eq!(c.status, LpStatus::Optimal);
        assert_eq!(c.pieces.len(), 2, "{:?}", c.pieces);
        assert!((c.pieces[0].to - 0.6).abs() <= 1e-12 && c.pieces[0].slope == 0.0);
        assert!((c.pieces[1].slope - 20.0 / 3.0).abs() <= 1e-9);
        assert!((c.pieces[1].value_to - 3.0).abs() <= 1e-9 && (c.reached - 0.9).abs() <= 1e-15);
    }

    #[test]
    fn the_simplex_finds_the_interior_points_optimum() {
        // Random masters (three rows, one of them `>=`), against clarabel's solve of the same master.
        let mut next = uniform(0x2545_f491_4f6c_dd1du64);
        for _ in 0..50 {
            let m = 3 + (next() * 20.0) as usize;
            let obj: Vec<f64> = (0..m).map(|_| 10.0 * next()).collect();
            let rows: Vec<Row> = (0..3)
                .map(|k| Row {
                    a: (0..m).map(|_| 5.0 * next()).collect(),
                    rhs: if k == 2 { 1.0 + 2.0 * next() } else { 2.0 + 2.0 * next() },
                    ge: k == 2,
                    slack_cost: 1e3,
                })
                .collect();
            let ipm = solve_master(&obj, &rows).unwrap().unwrap();
            let mut s = Simplex::new(&obj, &rows);
            assert!(s.primal());
            let v = s.vertex();
            let total = |ms: &MasterSolutionRef<'_>| {
                ms.objective + rows.iter().zip(ms.slack).map(|(r, s)| r.slack_cost * s).sum::<f64>()
            };
            let (a, b) = (
                total(&MasterSolutionRef { objective: v.objective, slack: &v.slack }),
                total(&MasterSolutionRef { objective: ipm.objective, slack: &ipm.slack }),
            );
            assert!((a - b).abs() <= 1e-7 * b.abs().max(1.0), "{a} vs {b}");
            // A vertex: at most 1 + r weights positive, summing to 1.
            assert!(v.w.iter().filter(|&&w| w > 0.0).count() <= 4);
            assert!((v.w.iter().sum::<f64>() - 1.0).abs() <= 1e-12);
        }
    }

    struct MasterSolutionRef<'a> {
        objective: f64,
        slack: &'a [f64],
    }

    /// The lower convex hull of `(x, y)` points: its vertices by increasing `x`.
    fn lower_hull(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let mut h: Vec<(f64, f64)> = Vec::new();
        for p in pts {
            while h.len() >= 2 {
                let (a, b) = (h[h.len() - 2], h[h.len() - 1]);
                if (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0) <= 0.0 {
                    h.pop();
                } else {
                    break;
                }
            }
            if h.last().is_some_and(|l| l.0 == p.0) {
                continue;
            }
            h.push(p);
        }
        h
    }

    /// The least risk under `length <= x` by brute force: the lower hull of every deterministic policy's
    /// (length, risk), made non-increasing (beyond the least-risk policy's length the budget is slack).
    fn brute(m: &Lcmdp) -> Vec<(f64, f64)> {
        let keep = vec![true; m.num_choices()];
        let target = vec![false; m.num_states()];
        let pts: Vec<(f64, f64)> = all_deterministic(m, &keep, &target).iter().map(|(_, c, _)| (c[1], c[0])).collect();
        let mut h = lower_hull(pts);
        let best = h.iter().enumerate().min_by(|a, b| a.1.1.total_cmp(&b.1.1)).map(|(i, _)| i).unwrap();
        h.truncate(best + 1);
        h
    }

    fn value(h: &[(f64, f64)], x: f64) -> f64 {
        let k = h.partition_point(|p| p.0 < x).clamp(1, h.len().max(2) - 1);
        if h.len() == 1 || x >= h[h.len() - 1].0 {
            return h[h.len() - 1].1;
        }
        let ((x0, y0), (x1, y1)) = (h[k - 1], h[k]);
        y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    }

    /// A seeded xorshift generator of uniform numbers in `[0, 1)`.
    fn uniform(mut rng: u64) -> impl FnMut() -> f64 {
        move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A piece `[from, to]` from `value_from` at `slope`, certified to `gap`.
    fn piece(from: f64, to: f64, value_from: f64, slope: f64, gap: f64) -> CurvePiece {
        let value_to = value_from + slope * (to - from);
        CurvePiece { from, to, value_from, value_to, slope, gap, slope_error: f64::INFINITY, merged: 0 }
    }

    #[test]
    fn neighbours_the_gaps_cannot_tell_apart_are_merged_with_their_depth() {
        // By hand, gaps 1e-3 (the evaluation allowance adds about 1e-9 here): [0, 1] at slope -2 and [1, 2] at
        // -1.999 differ by 1e-3, less than 1e-3 / 1 + 1e-3 / 1, so one line may lie in both bands: merged, chord
        // slope -1.9995, the vertex at 1 lying 5e-4 below the chord, so the gap is 1.5e-3. [2, 3] at slope -1
        // is a real kink away (0.9995 against 7.5e-4 + 1e-3). The narrow [3, 3.001] at -0.5 (its band over its
        // width: 1) is absorbed by [2, 3]: chord slope -1.0005 / 1.001, depth 1 - 1.0005 / 1.001 = 4.995e-4 at
        // 3, gap 1.4995e-3. The derivative rises within r = (1.5e-3 + 1.4995e-3) / (1.9995 - 1.0005 / 1.001) =
        // 2.9995e-3 of 2.
        let raw = vec![
            piece(0.0, 1.0, 100.0, -2.0, 1e-3),
            piece(1.0, 2.0, 98.0, -1.999, 1e-3),
            piece(2.0, 3.0, 96.001, -1.0, 1e-3),
            piece(3.0, 3.001, 95.001, -0.5, 1e-3),
        ];
        let out = merge(raw, SLOPE_TOLERANCE);
        assert_eq!(out.len(), 2, "{out:#?}");
        let (a, b) = (&out[0], &out[1]);
        assert_eq!((a.from, a.to, a.merged, b.from, b.to, b.merged), (0.0, 2.0, 1, 2.0, 3.001, 1));
        assert!((a.slope + 1.9995).abs() < 1e-12 && (a.gap - 1.5e-3).abs() < 1e-8, "{a:?}");
        assert!((a.slope_error - 1.5e-3).abs() < 1e-8, "{a:?}");
        assert!((b.slope + 1.0005 / 1.001).abs() < 1e-12, "{b:?}");
        assert!((b.gap - (1e-3 + 1.0 - 1.0005 / 1.001)).abs() < 1e-8, "{b:?}");
        let k = kink(a, b).unwrap();
        let r = (1.5e-3 + b.gap) / (b.slope - a.slope);
        assert!((k[0] - (2.0 - r)).abs() < 1e-8 && (k[1] - (2.0 + r)).abs() < 1e-8, "{k:?} vs r {r}");
        assert!((r - 2.9995e-3).abs() < 1e-8, "{r}");
    }

    #[test]
    fn the_flat_part_is_not_merged_and_its_kink_is_not_claimed() {
        // Slope -1e-4 on [0, 1], then the budget slack on [1, 2] (slope exactly 0): the gaps (1e-3 over widths
        // of 1) cannot tell them apart, but the flat part stays flat; no kink is claimed between them.
        let out = merge(vec![piece(0.0, 1.0, 10.0, -1e-4, 1e-3), piece(1.0, 2.0, 10.0 - 1e-4, 0.0, 1e-3)], 1e-8);
        assert_eq!(out.len(), 2);
        assert_eq!(out[1].slope, 0.0);
        assert_eq!(kink(&out[0], &out[1]), None);
        // A narrow left neighbour: the interval takes its whole width and solves the right side,
        // r2 = band_b / (d - band_a / w_a) = 1e-3 / (1 - 0.5) = 2e-3.
        let (a, b) = (piece(0.0, 1e-3, 5.0, -1.0, 5e-4), piece(1e-3, 1.0, 5.0 - 1e-3, 0.0, 1e-3));
        let k = kink(&a, &b).unwrap();
        assert!((k[0] - 0.0).abs() < 1e-12 && (k[1] - (1e-3 + 2e-3)).abs() < 1e-8, "{k:?}");
    }

    #[test]
    fn merged_curves_keep_the_bands_and_leave_no_blurred_neighbours() {
        // Random convex curves of 60 pieces, widths 1e-4 to 1 and gaps 1e-6 to 1e-2: after the merge no two
        // neighbours (the flat part aside) are indistinct, the pieces stay contiguous, every raw vertex lies in
        // its merged piece's band (below the chord, above it less the gap), and the counts add up.
        let mut next = uniform(0x9e37_79b9_7f4a_7c15u64);
        for _ in 0..200 {
            let (mut x, mut v, mut s) = (0.0, 50.0, -5.0 - 5.0 * next());
            let mut raw = Vec::new();
            for _ in 0..60 {
                let w = 10f64.powf(-4.0 * next());
                let gap = 10f64.powf(-2.0 - 4.0 * next());
                let p = piece(x, x + w, v, s, gap);
                (x, v) = (p.to, p.value_to);
                s += 10f64.powf(-6.0 * next());
                raw.push(p);
            }
            let out = merge(raw.clone(), SLOPE_TOLERANCE);
            assert_eq!(out.iter().map(|p| 1 + p.merged as usize).sum::<usize>(), raw.len());
            for w in out.windows(2) {
                assert_eq!(w[0].to, w[1].from);
                assert!(!indistinct(&w[0], &w[1]), "{:?} {:?}", w[0], w[1]);
                assert!(kink(&w[0], &w[1]).is_some_and(|k| k[0] < w[0].to && w[0].to < k[1]));
            }
            for q in &raw {
                let m = out.iter().find(|m| m.from <= q.from && q.to <= m.to).unwrap();
                for (x, val) in [(q.from, q.value_from), (q.to, q.value_to)] {
                    let chord = m.value_from + m.slope * (x - m.from);
                    assert!(val <= chord + 1e-9 && val - q.gap >= chord - m.gap - 1e-9, "{q:?} in {m:?}");
                }
            }
        }
    }

    #[test]
    fn the_lower_lines_of_uncertified_vertices_bound_the_curve_everywhere() {
        // A gap tolerance below what the pricing reaches (1e-300) leaves every vertex uncertified, so the walk
        // records a lower line at each of its pricing solves whose gap is not exactly 0. Each must lie below the
        // brute-force curve at every budget, not only on its own piece (weak duality at fixed prices).
        let settings = LpSettings { gap_tolerance: 1e-300, ..exact() };
        let mut checked = 0;
        for seed in 0..400u64 {
            let m = random_model(seed);
            let h = brute(&m);
            if h.len() < 3 {
                continue;
            }
            let (lo, hi) = (h[0].0, h[h.len() - 1].0);
            let (from, to) = (lo + 0.1 * (hi - lo), hi + 0.2 * (hi - lo));
            let p = min_risk_with_length(&m, from);
            let c = parametric_curve(&p, &settings, CurveRow::Bound(0), from, to, &mut WarmStart::new()).unwrap();
            if c.status != LpStatus::Optimal {
                continue;
            }
            let scale = h[0].1.abs().max(1.0);
            for l in &c.lower_lines {
                for k in 0..=20 {
                    let x = lo + (hi - lo) * (k as f64 / 10.0 - 0.5);
                    if x < lo {
                        continue;
                    }
                    let line = l.value + l.slope * (x - l.at);
                    assert!(
                        line <= value(&h, x) + 1e-9 * scale,
                        "seed {seed}: {l:?} at {x}: {line} > {}",
                        value(&h, x)
                    );
                }
                checked += 1;
            }
        }
        assert!(checked >= 20, "{checked} lines checked");
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 40, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 17), ..ProptestConfig::default() })]
        #[test]
        fn random_curves_agree_with_brute_force_and_with_the_lp(seed in 0u64..10_000) {
            let m = random_model(seed);
            let h = brute(&m);
            prop_assume!(h.len() >= 2);
            let (lo, hi) = (h[0].0, h[h.len() - 1].0);
            let (from, to) = (lo + 0.1 * (hi - lo), hi + 0.5 * (hi - lo) + 0.1);
            let settings = LpSettings { gap_tolerance: 1e-9, ..exact() };
            let p = min_risk_with_length(&m, from);
            let c = parametric_curve(&p, &settings, CurveRow::Bound(0), from, to, &mut WarmStart::new()).unwrap();
            prop_assert_eq!(c.status, LpStatus::Optimal);
            prop_assert_eq!(c.reached, to);
            let scale = h[0].1.abs().max(1.0);
            // The brute-force hull's vertices inside (from, to) whose slopes differ by more than the tolerance.
            let slope = |i: usize| (h[i + 1].1 - h[i].1) / (h[i + 1].0 - h[i].0);
            let kinks: Vec<f64> = (1..h.len())
                .filter(|&i| h[i].0 > from + 1e-9 && h[i].0 < to)
                .filter(|&i| {
                    let right = if i + 1 < h.len() { slope(i) } else { 0.0 };
                    (right - slope(i - 1)).abs() > 1e-6 * slope(i - 1).abs().max(1.0)
                })
                .map(|i| h[i].0)
                .collect();
            let bps: Vec<f64> = c.pieces[..c.pieces.len() - 1].iter().map(|q| q.to).collect();
            prop_assert_eq!(bps.len(), kinks.len(), "{:?} vs {:?}", bps, kinks);
            for (b, k) in bps.iter().zip(&kinks) {
                prop_assert!((b - k).abs() <= 1e-7 * k.abs().max(1.0), "{:?} vs {:?}", bps, kinks);
            }
            let lp = LpSettings { method: Method::Lp, ..LpSettings::default() };
            for (i, q) in c.pieces.iter().enumerate() {
                if i > 0 {
                    prop_assert_eq!(q.from, c.pieces[i - 1].to);
                    prop_assert!((q.value_from - c.pieces[i - 1].value_to).abs() <= 1e-12 * scale);
                }
                // Three interior points on the piece's line: brute force, and clarabel's value and dual.
                for f in [0.25, 0.5, 0.75] {
                    let x = q.from + f * (q.to - q.from);
                    let line = q.value_from + q.slope * (x - q.from);
                    prop_assert!((line - value(&h, x)).abs() <= 1e-8 * scale, "piece {} at {}: {} vs {}", i, x, line, value(&h, x));
                    let sol = solve(&min_risk_with_length(&m, x), &lp).unwrap();
                    prop_assert!((sol.objective - line).abs() <= 1e-6 * scale);
                    if q.to - q.from > 1e-3 {
                        prop_assert!((-sol.bound_duals[0] - q.slope).abs() <= 1e-5 * q.slope.abs().max(1.0),
                            "piece {} at {}: dual {} vs slope {}", i, x, sol.bound_duals[0], q.slope);
                    }
                }
            }
            let _ = CostId::new(0);
            let _ = CostBound { cost: CostId::new(1), max: 0.0 };
        }
    }
}
