//! Dantzig-Wolfe column generation for the occupation-measure LP: the few coupling rows (one per cost bound,
//! one per reach bound) go to a tiny master LP over deterministic policies; the flow equations never become an
//! LP. The pricing step is an unconstrained stochastic shortest-path problem on the product, with the pricing
//! cost `C_obj + sum_b lambda_b C_b` and the terminal reward `sum_j mu_j [accepting_j]`, solved by Gauss-Seidel
//! value iteration warm-started between iterations. Every pricing solve also yields a certified lower bound
//! (the Lagrangian dual function at the master's prices, evaluated at a value vector that satisfies the dual
//! constraints exactly); the method stops when the master's objective is within `gap_tolerance` of it. The
//! mixture of the final columns becomes a stationary randomized policy through the columns' occupation
//! measures.
//!
//! Infeasibility is decided by a phase 1 over the same columns (minimise the total relative violation): a
//! positive certified lower bound on it proves the bounds infeasible.
// Slot-indexed loops over several parallel arrays read better with the index.
#![allow(clippy::needless_range_loop)]

mod master;
pub(crate) mod parametric;
#[cfg(test)]
mod tests;

use std::time::Instant;

use lcmdp::{ChoiceId, Lcmdp, Policy, StateId};
use rayon::prelude::*;

use crate::index::LpIndex;
use crate::pricing::{Priced, Pricer};
use crate::solution::{Estimate, Outcome};
use crate::ssp::Ssp;
use crate::{Diagnosis, Error, LpProblem, LpSettings, LpSolution, LpStatus, MethodStats, PlanValues, Profile, Sense};
use master::{MasterSolution, Row, solve_master};

/// Weights above this fraction of the largest are kept in the final mixture; the rest are interior-point
/// residue of the master LP.
const MIN_WEIGHT: f64 = 1e-9;

/// Phase 1 calls a mixture feasible when its total relative violation is at most this.
const PHASE1_FEASIBLE: f64 = 1e-9;

/// Columns kept in a warm start at most (the most recently used ones; see [`Warm`]).
const WARM_COLUMNS: usize = 128;

/// Bytes of column policies kept in a warm start at most (a column is 4 bytes per model state: 8 MB at
/// 1000 x 1000 cells).
const WARM_BYTES: usize = 256 << 20;

/// A column: a deterministic proper policy and what it achieves.
struct Column {
    /// The model choice of every model state in the solve (`u32::MAX` elsewhere): independent of the slot
    /// numbering, which changes when the states are renumbered.
    pick: Vec<u32>,
    /// A hash of `pick`, to find duplicates quickly.
    hash: u64,
    /// `E[sum C_k]` for every cost.
    costs: Vec<f64>,
    /// Probability of each reach target.
    reach: Vec<f64>,
    /// The warm start's clock when the column was last created or carried weight in a master solution.
    used: u64,
    /// The occupation measure (slot order, to 1e-11) while the column carries weight in the master: the start
    /// of its occupation to 1e-13 for the mixture. Dropped when the column has no weight in a master solution,
    /// so only the master's support and the newest column hold one (at 1000 x 1000 cells 17 MB each).
    occupation: Option<Vec<f64>>,
}

/// What a decomposition solve leaves for the next solve on the same model, kept choices and reach targets
/// (see [`crate::WarmStart`]): the pricer (its SSP already renumbered in value order), the columns, and the
/// seeds' results.
pub(crate) struct Warm {
    /// [`fingerprint`] of the problem's model, kept choices and targets.
    key: u64,
    pricer: Pricer,
    columns: Vec<Column>,
    seeds: Option<Seeds>,
    /// Solves so far (for the columns' recency).
    clock: u64,
}

impl Warm {
    /// Columns held.
    pub(crate) fn num_columns(&self) -> usize {
        self.columns.len()
    }
}

/// The seed solves' results for one objective and set of bounded costs.
#[derive(Clone)]
struct Seeds {
    objective: lcmdp::CostId,
    bounds: Vec<lcmdp::CostId>,
}

/// FNV-1a over 64-bit words.
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn word(&mut self, x: u64) {
        self.0 = (self.0 ^ x).wrapping_mul(0x0000_0100_0000_01b3);
    }
}

fn pick_hash(pick: &[u32]) -> u64 {
    let mut h = Fnv::new();
    pick.iter().for_each(|&c| h.word(c as u64));
    h.0
}

/// A hash of everything a column's numbers depend on: the model's transitions, costs, goals and initial
/// distribution, the kept choices and the reach targets. One pass over the transitions.
fn fingerprint(problem: &LpProblem<'_>) -> u64 {
    let model = problem.model;
    let mut h = Fnv::new();
    h.word(model.num_states() as u64);
    h.word(model.num_choices() as u64);
    h.word(model.cost_names().len() as u64);
    for &g in model.row_groups() {
        h.word(g as u64);
    }
    for c in 0..model.num_choices() {
        let (ts, ps) = model.successors(ChoiceId::new(c));
        for (&t, &p) in ts.iter().zip(ps) {
            h.word(t as u64);
            h.word(p.to_bits());
        }
        for k in 0..model.cost_names().len() {
            h.word(model.cost(ChoiceId::new(c), lcmdp::CostId::new(k)).to_bits());
        }
        h.word(problem.keep_choice.is_none_or(|keep| keep[c]) as u64);
    }
    for (s, &g) in model.goal_mask().iter().enumerate() {
        h.word(((s as u64) << 1) | g as u64);
    }
    for &(s, p) in model.initial() {
        h.word(s.as_usize() as u64);
        h.word(p.to_bits());
    }
    for r in &problem.reach {
        h.word(u64::MAX);
        for (s, _) in r.target.iter().enumerate().filter(|&(s, &t)| t && model.is_goal(StateId::new(s))) {
            h.word(s as u64);
        }
    }
    h.0
}

/// The problem in slot form, with the pricing state (the warm-start values).
struct Ctx<'a> {
    problem: &'a LpProblem<'a>,
    /// The SSP, the reach targets, the warm start and the sweeps spent (value iteration and occupation
    /// measures).
    pricer: Pricer,
    settings: &'a LpSettings,
    start: Instant,
    /// A bounded cost that every choice pays (`(bound index, smallest cost)`): adding a little of it to a
    /// pricing cost that is zero somewhere keeps the pricing problem well posed (see [`Ctx::regularize`]).
    reg: Option<(usize, f64)>,
    /// Without such a bounded cost, the smallest objective cost of any choice, if positive: phase 1 then adds a
    /// little of the objective to its pricing costs where they are zero somewhere (see [`Ctx::generate`]).
    obj_reg: Option<f64>,
    /// The warm start's clock (this solve's number), for the columns' recency.
    clock: u64,
    /// Told after every iteration.
    progress: Option<&'a dyn Fn(&crate::Iteration)>,
    /// Where this solve's sweeps and time went.
    profile: Profile,
    /// The most sweeps column generation may spend in all (`auto`'s budget, see [`crate::solve`]): past it,
    /// it stops before the next master solve.
    sweep_budget: Option<usize>,
}

/// A constrained problem in weight form: minimise `sum_k obj_cost[k] E[C_k] - sum_j obj_reach[j] P_j` under the
/// problem's cost bounds and (if `with_reach`) its reach bounds.
#[derive(Clone)]
struct Goal {
    obj_cost: Vec<f64>,
    obj_reach: Vec<f64>,
    with_reach: bool,
}

/// How a column-generation run ended.
struct CgOutcome {
    /// The last master solution (None if the master failed).
    master: Option<MasterSolution>,
    /// The best certified lower bound on the (phase's) objective.
    lower_bound: f64,
    /// Master objective including slack costs.
    total: f64,
    iterations: u32,
    converged: bool,
    /// The multipliers (one per master row) at which [`CgOutcome::lower_bound`] was certified: the master's
    /// prices of that iteration, the regularizing bound's shifted by its `eta`. They are the duals to report:
    /// with the bound within the gap of the value they are subgradients of the optimal value up to that gap
    /// (the last master's prices need not be, when the best bound came from an earlier iteration).
    certified_price: Option<Vec<f64>>,
}

impl<'a> Ctx<'a> {
    fn nk(&self) -> usize {
        self.pricer.ssp.nk
    }

    fn nr(&self) -> usize {
        self.problem.reach.len()
    }

    /// If the pricing cost `cost_w` is zero on some choice, adds `eta` to the weight of the regularizing bounded
    /// cost (a strictly positive one) and returns `eta * B` to subtract from the Lagrangian's constant, or 0.
    ///
    /// With zero-cost choices the SSP has many optimal policies, some of them proper but arbitrarily slow, and
    /// value iteration crawls; a small price per step breaks those ties toward short policies. It is a valid
    /// multiplier change (the bound's multiplier becomes `lambda + eta >= 0`), so the certified lower bound
    /// stays valid: it is the Lagrangian at the shifted multipliers.
    fn regularize(&self, cost_w: &mut [f64], reach_w: &[f64], relative: f64) -> f64 {
        let Some((b, min_cost)) = self.reg.filter(|_| relative > 0.0) else { return 0.0 };
        let cc = self.pricer.ssp.combined_cost(cost_w);
        if Ssp::positive_costs(&cc) {
            return 0.0;
        }
        let scale = reach_w.iter().map(|w| w.abs()).sum::<f64>().max(1.0);
        let eta = relative * scale / min_cost;
        let bound = &self.problem.bounds[b];
        cost_w[bound.cost.as_usize()] += eta;
        eta * bound.max
    }

    /// Solves the pricing problem at the weights (see [`Pricer::price`]); its work counts for the seeds or, in
    /// a column-generation iteration (`iteration`), for the pricing.
    fn price(&mut self, cost_w: &[f64], reach_w: &[f64], tol: f64, iteration: bool) -> Priced {
        let (start, sweeps) = (Instant::now(), self.pricer.sweeps);
        let priced = self.pricer.price(cost_w, reach_w, tol);
        let work = if iteration { &mut self.profile.pricing } else { &mut self.profile.seeds };
        work.add(self.pricer.sweeps - sweeps, start.elapsed());
        priced
    }

    /// Evaluates a deterministic proper policy (model choices per model state) through its occupation measure
    /// (only the states it reaches from the initial distribution matter, which is what makes this converge
    /// faster than the value side). `values` (slot order), if given, are values the policy is greedy for: the
    /// sweep then follows the policy's own flow.
    fn column(&mut self, pick: Vec<u32>, values: Option<&[f64]>) -> Option<Column> {
        let timer = Instant::now();
        let local = self.pricer.ssp.to_local(&pick);
        // In the order of the pricing solve's values (the policy is greedy for them: the sweep follows its flow),
        // not in the first seed's.
        let order = values.filter(|v| !v.is_empty()).map(|v| self.pricer.ssp.value_order(v));
        // Started from the last column's occupation (the policies share most of their routes).
        let start = self.pricer.last_occupation.take();
        let (x, sweeps) =
            self.pricer.ssp.occupation(&local, 1e-11, self.pricer.max_sweeps, start.as_deref(), order.as_deref())?;
        self.pricer.sweeps += sweeps;
        self.profile.columns.add(sweeps, timer.elapsed());
        let values = self.pricer.plan_values(&local, &x);
        let occupation = Some(x.clone());
        self.pricer.last_occupation = Some(x);
        Some(Column {
            occupation,
            hash: pick_hash(&pick),
            pick,
            costs: values.costs,
            reach: values.reach_probabilities,
            used: self.clock,
        })
    }

    /// Whether `columns` already hold the policy `pick`.
    fn known(columns: &[Column], pick: &[u32]) -> bool {
        let hash = pick_hash(pick);
        columns.iter().any(|c| c.hash == hash && c.pick == pick)
    }

    /// The master's rows for `goal` with slack costs `penalty` (per unit of relative violation).
    fn rows(&self, columns: &[Column], goal: &Goal, penalty: f64) -> Vec<Row> {
        let mut rows = Vec::new();
        for b in &self.problem.bounds {
            let k = b.cost.as_usize();
            rows.push(Row {
                a: columns.iter().map(|c| c.costs[k]).collect(),
                rhs: b.max,
                ge: false,
                slack_cost: penalty / b.max.abs().max(1.0),
            });
        }
        if goal.with_reach {
            for (j, r) in self.problem.reach.iter().enumerate() {
                rows.push(Row {
                    a: columns.iter().map(|c| c.reach[j]).collect(),
                    rhs: r.min_probability,
                    ge: true,
                    slack_cost: penalty,
                });
            }
        }
        rows
    }

    fn objective_of(goal: &Goal, c: &Column) -> f64 {
        let cost: f64 = goal.obj_cost.iter().zip(&c.costs).map(|(w, v)| w * v).sum();
        let reach: f64 = goal.obj_reach.iter().zip(&c.reach).map(|(w, v)| w * v).sum();
        cost - reach
    }

    /// Column generation on `goal` (phase 1 if `phase1`: the objective is the slack alone). Adds columns.
    fn generate(&mut self, columns: &mut Vec<Column>, goal: &Goal, phase1: bool) -> Result<CgOutcome, Error> {
        let nb = self.problem.bounds.len();
        let gap_tol = self.settings.gap_tolerance;
        let mut penalty = if phase1 {
            1.0
        } else {
            let scale = columns.iter().map(|c| Self::objective_of(goal, c).abs()).fold(1.0, f64::max);
            1e3 * scale
        };
        let mut best_lb = f64::NEG_INFINITY;
        let mut vi_tol = 1e-6;
        // Divides the pricing tolerance after every iteration whose certified bound did not improve (below).
        let mut shrink = 1.0f64;
        let mut tightened = false;
        // Phase 1 without a regularizing bound (a problem whose only constraints are specs and chance bounds):
        // its pricing costs are all zero, and the pricing problem (a largest probability, zero-cost ties
        // everywhere) crawls. A little of the objective cost (`eta`, relative 1e-7 as in [`Ctx::regularize`])
        // makes every pricing cost positive. That is not a multiplier shift, so such a pricing solve certifies
        // no lower bound on the violation: it only proposes columns, and phase 1 stops through the master
        // (a feasible mixture). When such a solve proposes no new column, the regularization is dropped and
        // the pricing goes on exact, which certifies (infeasibility too).
        let mut obj_reg = if phase1 { self.obj_reg } else { None };
        let mut out = CgOutcome {
            master: None,
            lower_bound: best_lb,
            total: f64::INFINITY,
            iterations: 0,
            converged: false,
            certified_price: None,
        };
        let limit = self.settings.max_iter.max(1);
        while out.iterations < limit {
            if self.start.elapsed().as_secs_f64() > self.settings.time_limit
                || self.sweep_budget.is_some_and(|b| self.pricer.sweeps > b)
            {
                break;
            }
            out.iterations += 1;
            let obj: Vec<f64> =
                columns.iter().map(|c| if phase1 { 0.0 } else { Self::objective_of(goal, c) }).collect();
            let rows = self.rows(columns, goal, penalty);
            let Some(mut ms) = solve_master(&obj, &rows)? else { break };
            let total = ms.objective + rows.iter().zip(&ms.slack).map(|(r, s)| r.slack_cost * s).sum::<f64>();
            // A price whose whole effect on the Lagrangian is below 1e-10 of the objective is the interior
            // point's residue on a slack row: as a pricing cost it is positive but tiny, which leaves the
            // certificate's `kappa` (the smallest pricing cost) tiny and the bound loose. Any prices give a valid
            // bound; these give the same one without the residue.
            for (p, r) in ms.price.iter_mut().zip(&rows) {
                if *p * r.rhs.abs().max(1.0) <= 1e-10 * total.abs().max(1.0) {
                    *p = 0.0;
                }
            }
            let wmax = ms.w.iter().copied().fold(0.0, f64::max);
            for (c, &w) in columns.iter_mut().zip(&ms.w) {
                if w > MIN_WEIGHT * wmax {
                    c.used = self.clock;
                } else {
                    c.occupation = None;
                }
            }
            // Pricing weights: the objective plus the master's prices.
            let mut cost_w = if phase1 { vec![0.0; self.nk()] } else { goal.obj_cost.clone() };
            let mut reach_w = if phase1 { vec![0.0; self.nr()] } else { goal.obj_reach.clone() };
            let mut constant = 0.0;
            for (b, bound) in self.problem.bounds.iter().enumerate() {
                cost_w[bound.cost.as_usize()] += ms.price[b];
                constant -= ms.price[b] * bound.max;
            }
            if goal.with_reach {
                for (j, r) in self.problem.reach.iter().enumerate() {
                    reach_w[j] += ms.price[nb + j];
                    constant += ms.price[nb + j] * r.min_probability;
                }
            }
            out.master = Some(ms);
            out.total = total;
            if phase1 && total <= PHASE1_FEASIBLE {
                out.converged = true;
                out.lower_bound = 0.0;
                break;
            }
            // The regularization shifts a bound's multiplier, which costs the bound `eta (B - E[C])`: more than
            // the gap tolerance when the bound is slack (a probability maximised under a loose budget). The
            // final, tightened pricing of phase 2 runs without it (value iteration from below, exact).
            let relative = if tightened && !phase1 { 0.0 } else { 1e-7 };
            let mut price = out.master.as_ref().map(|m| m.price.clone()).unwrap_or_default();
            let before: Vec<f64> = self.problem.bounds.iter().map(|b| cost_w[b.cost.as_usize()]).collect();
            constant -= self.regularize(&mut cost_w, &reach_w, relative);
            for (b, bound) in self.problem.bounds.iter().enumerate() {
                price[b] += cost_w[bound.cost.as_usize()] - before[b];
            }
            let mut certifies = true;
            if let Some(min_cost) = obj_reg
                && !Ssp::positive_costs(&self.pricer.ssp.combined_cost(&cost_w))
            {
                let scale = reach_w.iter().map(|w| w.abs()).sum::<f64>().max(1.0);
                cost_w[self.problem.objective.as_usize()] += 1e-7 * scale / min_cost;
                certifies = false;
            }
            let priced = self.price(&cost_w, &reach_w, vi_tol, true);
            let lb = if certifies { priced.certified + constant } else { f64::NEG_INFINITY };
            if lb > best_lb {
                out.certified_price = Some(price);
            } else if certifies {
                // The certificate's looseness is about the pricing tolerance times the expected number of steps
                // (`Ssp::dual_feasible_value`); with `vi_tol` proportional to the gap alone, on long paths
                // (2,800 steps at 1000 x 1000 cells) the gap then holds itself up: every pricing policy is new,
                // none improves the master, and the bound stays where it is. A bound that did not improve asks for
                // a finer pricing solve.
                shrink *= 1e-2;
            }
            best_lb = best_lb.max(lb);
            out.lower_bound = best_lb;
            let rel = (total - best_lb) / total.abs().max(1.0);
            if let Some(tell) = self.progress {
                tell(&crate::Iteration {
                    phase: if phase1 { 1 } else { 2 },
                    iteration: out.iterations,
                    objective: total,
                    lower_bound: best_lb,
                    gap: rel,
                    sweeps: self.pricer.sweeps,
                    seconds: self.start.elapsed().as_secs_f64(),
                });
            }
            if phase1 && best_lb > PHASE1_FEASIBLE {
                // Certified: every mixture violates the bounds.
                break;
            }
            if rel <= gap_tol {
                let ms = out.master.as_ref().expect("set above");
                let violated = rows.iter().zip(&ms.slack).any(|(r, &s)| s > 1e-10 * r.rhs.abs().max(1.0));
                if phase1 || !violated {
                    out.converged = true;
                    break;
                }
                // The penalty is too small for the bounds' true prices: raise it and go on.
                penalty *= 100.0;
                continue;
            }
            if Self::known(columns, &priced.pick) {
                if !certifies {
                    // The regularized pricing found nothing new: go on with the exact one.
                    obj_reg = None;
                    continue;
                }
                // No new column at this accuracy: solve the pricing problem to the finest tolerance once.
                if !tightened {
                    tightened = true;
                    vi_tol = 1e-16;
                    continue;
                }
                break;
            }
            if !tightened {
                vi_tol = (rel * 1e-3 * shrink).clamp(1e-13, 1e-6);
            }
            match self.column(priced.pick, Some(&priced.values)) {
                Some(c) => columns.push(c),
                None => {
                    return Err(Error::NotConverged {
                        policy: "a pricing policy",
                        max_sweeps: self.settings.max_sweeps,
                    });
                }
            }
        }
        Ok(out)
    }
}

/// Solves `problem` (whose LP is `index`) by column generation (see the module doc). Minimisation only. With
/// `sweep_budget`, column generation stops once it has spent that many sweeps (and no value iteration takes
/// more), with a not-solved status.
///
/// With `warm`, a [`Warm`] left there by an earlier solve of a problem with the same [`fingerprint`] is
/// reused (its pricer, columns and seeds; see [`crate::WarmStart`]), and this solve's is left there.
pub(crate) fn solve(
    problem: &LpProblem<'_>,
    settings: &LpSettings,
    index: LpIndex,
    warm: Option<&mut Option<Warm>>,
    progress: Option<&dyn Fn(&crate::Iteration)>,
    sweep_budget: Option<usize>,
) -> Result<LpSolution, Error> {
    let start = Instant::now();
    if problem.sense == Sense::Maximize {
        return Err(Error::DecompositionCannotMaximize);
    }
    let (mut session, warm) = Session::open(problem, settings, &index, start, warm);
    session.ctx.progress = progress;
    if let Some(b) = sweep_budget {
        session.ctx.sweep_budget = Some(b);
        session.ctx.pricer.max_sweeps = session.ctx.pricer.max_sweeps.min(b.max(1));
    }
    let out = generate_columns(&mut session);
    // A failed solve (a pricing policy that did not converge) still leaves its columns for the next one.
    session.close(warm);
    let mut out = out?;
    out.solve_seconds = start.elapsed().as_secs_f64();
    Ok(LpSolution::assemble(problem, &index, out))
}

/// One solve's context with its columns and seeds (from a warm start or fresh).
struct Session<'a> {
    ctx: Ctx<'a>,
    columns: Vec<Column>,
    seeds: Option<Seeds>,
    /// The problem's [`fingerprint`] (0 without a warm start).
    key: u64,
}

impl<'a> Session<'a> {
    /// The context of a solve of `problem`: the warm start's pricer, columns and seeds when its fingerprint is
    /// the problem's, fresh ones otherwise.
    fn open<'w>(
        problem: &'a LpProblem<'a>,
        settings: &'a LpSettings,
        index: &LpIndex,
        start: Instant,
        mut warm: Option<&'w mut Option<Warm>>,
    ) -> (Session<'a>, Option<&'w mut Option<Warm>>) {
        let key = if warm.is_some() { fingerprint(problem) } else { 0 };
        let reused = warm.as_ref().and_then(|w| w.as_ref()).is_some_and(|w| w.key == key);
        let taken = if reused { warm.as_mut().and_then(|w| w.take()) } else { None };
        let (mut pricer, columns, seeds, clock) = match taken {
            Some(w) => (w.pricer, w.columns, w.seeds, w.clock + 1),
            None => (Pricer::new(problem, index, settings.max_sweeps), Vec::new(), None, 1),
        };
        pricer.sweeps = 0;
        // Phase 2's pricing starts cold, above the fixed point: carrying the last solve's pricing values into it
        // took more sweeps on the paper's length curve (docs/benchmarks.md).
        pricer.warm = None;
        pricer.max_sweeps = settings.max_sweeps;
        let reg = regularizer(problem, &pricer.ssp);
        let obj_reg = if reg.is_some() {
            None
        } else {
            let k = problem.objective.as_usize();
            let m = (0..pricer.ssp.num_choices()).map(|c| pricer.ssp.cost(c, k)).fold(f64::INFINITY, f64::min);
            (m > 0.0 && m.is_finite()).then_some(m)
        };
        let ctx = Ctx {
            problem,
            pricer,
            settings,
            start,
            reg,
            obj_reg,
            clock,
            progress: None,
            profile: Profile::default(),
            sweep_budget: None,
        };
        (Session { ctx, columns, seeds, key }, warm)
    }

    /// Leaves the pricer, the seeds and the most recently used columns in `warm` (at most [`WARM_COLUMNS`] and
    /// [`WARM_BYTES`]).
    fn close(self, warm: Option<&mut Option<Warm>>) {
        let Some(slot) = warm else { return };
        let Session { ctx, mut columns, seeds, key } = self;
        // The occupations are for this solve's mixture only.
        columns.iter_mut().for_each(|c| c.occupation = None);
        let per_column = 4 * ctx.problem.model.num_states().max(1);
        let cap = WARM_COLUMNS.min(WARM_BYTES / per_column).max(1);
        if columns.len() > cap {
            // Stable: among equally recent columns the older ones (the seeds first) stay.
            let mut order: Vec<usize> = (0..columns.len()).collect();
            order.sort_by_key(|&i| std::cmp::Reverse(columns[i].used));
            let mut keep = vec![false; columns.len()];
            order.iter().take(cap).for_each(|&i| keep[i] = true);
            let mut k = keep.iter();
            columns.retain(|_| *k.next().expect("one flag per column"));
        }
        *slot = Some(Warm { key, pricer: ctx.pricer, columns, seeds, clock: ctx.clock });
    }
}

/// Column generation, phase 1 then phase 2, and the mixture's policy.
fn generate_columns(session: &mut Session<'_>) -> Result<Outcome, Error> {
    let Session { ctx, columns, seeds, .. } = session;
    let (problem, settings, start) = (ctx.problem, ctx.settings, ctx.start);
    let model = problem.model;
    let nk = model.cost_names().len();
    let (nb, nr) = (problem.bounds.len(), problem.reach.len());
    let stats = |iterations: u32, columns: usize, ctx: &Ctx<'_>| MethodStats::Decomposition {
        iterations,
        columns,
        sweeps: ctx.pricer.sweeps,
        profile: ctx.profile,
    };
    if ctx.pricer.ssp.stuck_initial > 0.0 {
        let mut out = Outcome::new(LpStatus::Infeasible, stats(0, 0, ctx));
        out.diagnosis = Some(Diagnosis::flow_infeasible(nr, Vec::new()));
        return Ok(out);
    }
    let goal = Goal { obj_cost: unit(nk, problem.objective.as_usize()), obj_reach: vec![0.0; nr], with_reach: true };
    let bound_costs: Vec<lcmdp::CostId> = problem.bounds.iter().map(|b| b.cost).collect();
    let columns0 = columns.len();
    let seeded = seeds.as_ref().is_some_and(|s| s.objective == problem.objective && s.bounds == bound_costs);
    if !seeded {
        *seeds = Some(seed(ctx, columns, &goal)?);
    }
    let stats = |iterations: u32, columns: &[Column], ctx: &Ctx<'_>| stats(iterations, columns.len() - columns0, ctx);

    // Phase 1: find a mixture that meets every bound, or prove that none exists.
    let p1 = ctx.generate(columns, &goal, true)?;
    let mut iterations = p1.iterations;
    if !p1.converged || p1.total > PHASE1_FEASIBLE {
        let (status, diagnosis) = if p1.lower_bound > PHASE1_FEASIBLE || p1.converged {
            (LpStatus::Infeasible, diagnose(ctx, columns)?)
        } else {
            let status = if p1.iterations >= settings.max_iter {
                LpStatus::MaxIterations
            } else if start.elapsed().as_secs_f64() > settings.time_limit {
                LpStatus::MaxTime
            } else {
                LpStatus::InsufficientProgress
            };
            (status, stalled("phase 1", status, &p1, ctx))
        };
        // The sweeps of the diagnosis's runs count too.
        let mut out = Outcome::new(status, stats(iterations, columns, ctx));
        out.diagnosis = Some(diagnosis);
        return Ok(out);
    }

    // Phase 2: optimise; every pricing solve starts from the last one's values, raised above the new fixed
    // point (`pricing::warm_start`).
    let p2 = ctx.generate(columns, &goal, false)?;
    iterations += p2.iterations;
    let Some(ms) = p2.master.as_ref() else {
        let mut out = Outcome::new(LpStatus::NumericalError, stats(iterations, columns, ctx));
        out.diagnosis = Some(stalled("phase 2", LpStatus::NumericalError, &p2, ctx));
        return Ok(out);
    };
    let support = support_of(ms);
    let costs: Vec<f64> = (0..nk).map(|k| support.iter().map(|&(i, w)| w * columns[i].costs[k]).sum()).collect();
    let objective = costs[problem.objective.as_usize()];
    let estimate = Estimate {
        reach_probabilities: (0..nr).map(|j| support.iter().map(|&(i, w)| w * columns[i].reach[j]).sum()).collect(),
        costs,
        bound_duals: p2.certified_price.as_ref().unwrap_or(&ms.price)[..nb].to_vec(),
        reach_duals: p2.certified_price.as_ref().unwrap_or(&ms.price)[nb..nb + nr].to_vec(),
    };
    let rel_gap = (objective - p2.lower_bound) / objective.abs().max(1.0);
    let status = if p2.converged {
        LpStatus::Optimal
    } else if rel_gap <= 100.0 * settings.gap_tolerance {
        LpStatus::AlmostOptimal
    } else if start.elapsed().as_secs_f64() > settings.time_limit {
        LpStatus::MaxTime
    } else if p2.iterations >= settings.max_iter {
        LpStatus::MaxIterations
    } else {
        LpStatus::InsufficientProgress
    };
    let diagnosis = (status != LpStatus::Optimal).then(|| stalled("phase 2", status, &p2, ctx));
    let mut policy = None;
    let mut occupation = None;
    let mut plans = Vec::new();
    let mut plan_values = Vec::new();
    if status.is_optimal() {
        let mix = mixture(ctx, columns, &support)?;
        policy = Some((mix.policy, mix.fallback));
        occupation = Some(mix.occupation);
        plans = plans_of(ctx, columns, &support)?;
        plan_values = mix.plan_values;
    }
    let mut out = Outcome::new(status, stats(iterations, columns, ctx));
    out.estimate = Some(estimate);
    out.occupation = occupation;
    out.policy = policy;
    out.plans = plans;
    out.plan_values = plan_values;
    out.lower_bound = p2.lower_bound;
    out.diagnosis = diagnosis;
    Ok(out)
}

/// The master solution's support: the columns of weight above [`MIN_WEIGHT`] of the largest, with their
/// weights renormalised to sum to 1.
fn support_of(ms: &MasterSolution) -> Vec<(usize, f64)> {
    let wmax = ms.w.iter().copied().fold(0.0, f64::max);
    let support: Vec<(usize, f64)> =
        ms.w.iter().enumerate().filter(|&(_, &w)| w > MIN_WEIGHT * wmax).map(|(i, &w)| (i, w)).collect();
    let total_w: f64 = support.iter().map(|(_, w)| w).sum();
    support.into_iter().map(|(i, w)| (i, w / total_w)).collect()
}

/// The unit vector `e_i` of length `len`.
fn unit(len: usize, i: usize) -> Vec<f64> {
    (0..len).map(|k| if k == i { 1.0 } else { 0.0 }).collect()
}

/// The initial columns: the objective alone, each bounded cost alone (with a ten-thousandth of the objective
/// where the cost alone is zero on some choice: a near-cheapest policy; the diagnosis of an infeasible problem
/// computes the exact minima itself), and for each spec the objective with a large
/// reward for meeting it (ten times the objective's unconstrained optimum), a policy that meets the spec as well
/// as it can while paying the objective for every step (a pure reach reward would leave zero-cost ties, whose
/// slow policies make value iteration crawl). The first seed of a fresh pricer renumbers its states.
fn seed(ctx: &mut Ctx<'_>, columns: &mut Vec<Column>, goal: &Goal) -> Result<Seeds, Error> {
    let problem = ctx.problem;
    let nk = problem.model.cost_names().len();
    let (nb, nr) = (problem.bounds.len(), problem.reach.len());
    let fresh = columns.is_empty();
    let mut reward = 1.0f64;
    for i in 0..1 + nb + nr {
        if ctx.sweep_budget.is_some_and(|b| ctx.pricer.sweeps > b) {
            return Err(Error::NotConverged { policy: "the initial policies", max_sweeps: ctx.pricer.max_sweeps });
        }
        let (mut cw, rw) = if i == 0 {
            (goal.obj_cost.clone(), goal.obj_reach.clone())
        } else if i <= nb {
            (unit(nk, problem.bounds[i - 1].cost.as_usize()), vec![0.0; nr])
        } else {
            let rw: Vec<f64> = unit(nr, i - 1 - nb).iter().map(|u| u * reward).collect();
            (goal.obj_cost.clone(), rw)
        };
        if !(1..=nb).contains(&i) {
            ctx.regularize(&mut cw, &rw, 1e-4);
        } else {
            // A bounded cost alone is usually zero on many choices (work done only by some actions), and value
            // iteration from below then crawls on long horizons; a little of the objective, when it costs every
            // choice something, makes the seed's costs positive (its column is then a near-cheapest policy; the
            // diagnosis computes the exact minimum itself).
            let cc = ctx.pricer.ssp.combined_cost(&cw);
            let obj = ctx.pricer.ssp.combined_cost(&goal.obj_cost);
            if !Ssp::positive_costs(&cc) && Ssp::positive_costs(&obj) {
                let top = |c: &[f64]| c.iter().copied().fold(0.0f64, f64::max);
                let eta = 1e-4 * top(&cc).max(f64::MIN_POSITIVE) / top(&obj);
                for (w, o) in cw.iter_mut().zip(&goal.obj_cost) {
                    *w += eta * o;
                }
            }
        }
        if i == 0 && fresh {
            // The first seed runs in the order of an estimate of its values, not in the hop distance (fewer
            // sweeps: docs/benchmarks.md).
            let cc = ctx.pricer.ssp.combined_cost(&cw);
            if Ssp::positive_costs(&cc) {
                let (order, estimate) = ctx.pricer.ssp.estimate(&cc);
                ctx.pricer.renumber(&order);
                // And it starts from twice the estimate, not from far above. The estimate itself is below the
                // fixed point in places, where the solve then climbs; twice is a margin for models whose slips
                // send more mass back than the estimate assumes.
                ctx.pricer.start_from(&cw, order.iter().map(|&i| 2.0 * estimate[i as usize]).collect());
            }
        }
        let priced = ctx.price(&cw, &rw, 1e-10, false);
        // The values to order the column's occupation by (in the slot order of the column's solve).
        let mut values = Some(&priced.values);
        if i == 0 {
            reward = 10.0 * priced.certified.abs().max(1.0);
            // Store the states in the order of the objective's values (how good policies flow): every later
            // sweep then reads memory in sequence and carries information along whole routes.
            if fresh && !priced.values.is_empty() {
                // The next seed starts from these values, in the new slot order; the slot order is now that of
                // this seed's values, which is what its column's occupation would sweep in anyway.
                let order = ctx.pricer.ssp.value_order(&priced.values);
                ctx.pricer.renumber(&order);
                values = None;
            }
        }
        if !Ctx::known(columns, &priced.pick) {
            let Some(c) = ctx.column(priced.pick, values.map(Vec::as_slice)) else {
                return Err(Error::NotConverged { policy: "an initial policy", max_sweeps: ctx.settings.max_sweeps });
            };
            columns.push(c);
        }
    }
    Ok(Seeds { objective: problem.objective, bounds: problem.bounds.iter().map(|b| b.cost).collect() })
}

/// The bounded cost with the largest smallest value over the choices of the solve, if that is positive.
fn regularizer(problem: &LpProblem<'_>, ssp: &Ssp) -> Option<(usize, f64)> {
    problem
        .bounds
        .iter()
        .enumerate()
        .map(|(b, bound)| {
            let k = bound.cost.as_usize();
            (b, (0..ssp.num_choices()).map(|c| ssp.cost(c, k)).fold(f64::INFINITY, f64::min))
        })
        .filter(|&(_, m)| m > 0.0 && m.is_finite())
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// The diagnosis of a run that ended with `status` before converging.
fn stalled(phase: &str, status: LpStatus, out: &CgOutcome, ctx: &Ctx<'_>) -> Diagnosis {
    let advice = match status {
        LpStatus::MaxIterations => "; raise solver.max_iter or loosen solver.gap_tolerance",
        LpStatus::NumericalError => " (the master lp failed)",
        _ => "; loosen solver.gap_tolerance",
    };
    Diagnosis::not_solved(
        format!(
            "column generation stopped in {phase} after {} iterations with objective {:.9} and certified lower \
             bound {:.9}{advice}",
            out.iterations, out.total, out.lower_bound
        ),
        ctx.nr(),
    )
}

/// Explains an infeasible problem: the minimum of each bounded cost (a pricing solve each) and the largest
/// probability of each spec that the cost bounds allow (a column generation each, over `columns`, which keep
/// what it generates).
fn diagnose(ctx: &mut Ctx<'_>, columns: &mut Vec<Column>) -> Result<Diagnosis, Error> {
    let nr = ctx.nr();
    let nk = ctx.problem.model.cost_names().len();
    // The certified minimum of each bounded cost alone: a pricing solve each, without regularization.
    let bounds: Vec<lcmdp::CostId> = ctx.problem.bounds.iter().map(|b| b.cost).collect();
    let min_costs = bounds
        .into_iter()
        .map(|k| (k, ctx.price(&unit(nk, k.as_usize()), &vec![0.0; nr], 1e-10, false).certified))
        .collect();
    let mut max_reach = vec![None; nr];
    let mut cost_bounds_feasible = Some(nr > 0);
    for j in 0..nr {
        let run = reach_run(ctx, columns, j, false)?;
        if run.feasible != Some(true) {
            cost_bounds_feasible = Some(false);
            break;
        }
        max_reach[j] = Some(run.probability.clamp(0.0, 1.0));
    }
    Ok(Diagnosis::infeasible(ctx.problem, min_costs, max_reach, cost_bounds_feasible))
}

/// How [`reach_run`] ended.
struct ReachRun {
    /// Whether the constraints are feasible (`None`: phase 1 did not decide).
    feasible: Option<bool>,
    /// The best probability found, achieved by the master's mixture (NaN unless phase 2 ran).
    probability: f64,
    /// A certified upper bound on the largest probability (NaN unless phase 2 ran).
    upper_bound: f64,
    /// Whether phase 2 converged (the two within the gap tolerance).
    converged: bool,
    /// Master solves, both phases.
    iterations: u32,
    /// The last master's support, `(column, weight)` (empty unless phase 2 ran).
    support: Vec<(usize, f64)>,
}

/// Maximises the probability of reach target `j` over mixtures that meet the cost bounds and, with
/// `with_reach`, the problem's reach bounds (the caller sets bound `j`'s own to 0). Seeds `columns` with the
/// policies that maximise `P_j` and that minimise each bounded cost.
fn reach_run(ctx: &mut Ctx<'_>, columns: &mut Vec<Column>, j: usize, with_reach: bool) -> Result<ReachRun, Error> {
    let problem = ctx.problem;
    let (nk, nr) = (ctx.nk(), ctx.nr());
    let goal = Goal { obj_cost: vec![0.0; nk], obj_reach: unit(nr, j), with_reach };
    let mut seeds: Vec<(Vec<f64>, Vec<f64>)> = vec![(goal.obj_cost.clone(), goal.obj_reach.clone())];
    seeds.extend(problem.bounds.iter().map(|b| (unit(nk, b.cost.as_usize()), vec![0.0; nr])));
    for (cw, rw) in &seeds {
        ctx.pricer.warm = None;
        let mut cw = cw.clone();
        ctx.regularize(&mut cw, rw, 1e-4);
        let priced = ctx.price(&cw, rw, 1e-12, false);
        if !Ctx::known(columns, &priced.pick)
            && let Some(c) = ctx.column(priced.pick, Some(&priced.values))
        {
            columns.push(c);
        }
    }
    ctx.pricer.warm = None;
    let p1 = ctx.generate(columns, &goal, true)?;
    let mut run = ReachRun {
        feasible: None,
        probability: f64::NAN,
        upper_bound: f64::NAN,
        converged: false,
        iterations: p1.iterations,
        support: Vec::new(),
    };
    if !(p1.converged && p1.total <= PHASE1_FEASIBLE) {
        run.feasible = (p1.lower_bound > PHASE1_FEASIBLE || p1.converged).then_some(false);
        return Ok(run);
    }
    run.feasible = Some(true);
    ctx.pricer.warm = None;
    let p2 = ctx.generate(columns, &goal, false)?;
    run.iterations += p2.iterations;
    // The objective is -P_j: the master's value is the best probability found, the lower bound on it the
    // certified upper bound on the probability.
    run.probability = -p2.master.as_ref().map_or(f64::NAN, |m| m.objective);
    run.upper_bound = (-p2.lower_bound).min(1.0);
    run.converged = p2.converged;
    run.support = p2.master.as_ref().map(support_of).unwrap_or_default();
    Ok(run)
}

/// The largest probability of reach bound `j` (see [`crate::max_reach_probability`]) by column generation.
pub(crate) fn max_reach(
    problem: &LpProblem<'_>,
    settings: &LpSettings,
    index: LpIndex,
    j: usize,
    warm: Option<&mut Option<Warm>>,
) -> Result<crate::ReachMax, Error> {
    let start = Instant::now();
    let (mut session, warm) = Session::open(problem, settings, &index, start, warm);
    let ctx = &mut session.ctx;
    let mut out = crate::ReachMax {
        status: LpStatus::Infeasible,
        probability: f64::NAN,
        upper_bound: f64::NAN,
        policy: None,
        stats: MethodStats::Decomposition {
            iterations: 0,
            columns: 0,
            sweeps: ctx.pricer.sweeps,
            profile: ctx.profile,
        },
        solve_seconds: 0.0,
    };
    if ctx.pricer.ssp.stuck_initial == 0.0 {
        let columns0 = session.columns.len();
        let run = reach_run(&mut session.ctx, &mut session.columns, j, true);
        let run = match run {
            Ok(run) => run,
            Err(e) => {
                session.close(warm);
                return Err(e);
            }
        };
        out.status = match run.feasible {
            Some(false) => LpStatus::Infeasible,
            None if run.iterations >= settings.max_iter => LpStatus::MaxIterations,
            None => LpStatus::InsufficientProgress,
            Some(true) if run.converged => LpStatus::Optimal,
            // As for a solve: within 100 times the gap tolerance is a usable answer.
            Some(true) if run.upper_bound - run.probability <= 100.0 * settings.gap_tolerance => {
                LpStatus::AlmostOptimal
            }
            Some(true) if start.elapsed().as_secs_f64() > settings.time_limit => LpStatus::MaxTime,
            Some(true) => LpStatus::InsufficientProgress,
        };
        if run.feasible == Some(true) {
            out.probability = run.probability.clamp(0.0, 1.0);
            out.upper_bound = run.upper_bound.max(out.probability);
        }
        // The mixture's policy (its columns' occupations to 1e-13); one whose occupation does not converge
        // leaves the probability without a policy.
        if out.status.is_optimal() && !run.support.is_empty() {
            out.policy = mixture(&mut session.ctx, &mut session.columns, &run.support)
                .ok()
                .map(|mix| (mix.policy, mix.fallback));
        }
        let ctx = &session.ctx;
        out.stats = MethodStats::Decomposition {
            iterations: run.iterations,
            columns: session.columns.len() - columns0,
            sweeps: ctx.pricer.sweeps,
            profile: ctx.profile,
        };
    }
    out.solve_seconds = start.elapsed().as_secs_f64();
    session.close(warm);
    Ok(out)
}

/// The mixture `support` as deterministic plans with their weights: each column's choice on the states of
/// the solve, [`Policy::toward_goal`] elsewhere.
fn plans_of(ctx: &Ctx<'_>, columns: &[Column], support: &[(usize, f64)]) -> Result<Vec<(f64, Policy)>, Error> {
    let model = ctx.problem.model;
    let toward = Policy::toward_goal(model, ctx.problem.keep_choice);
    support
        .iter()
        .map(|&(i, w)| {
            let lists: Vec<Vec<(ChoiceId, f64)>> = (0..model.num_states())
                .map(|s| {
                    let sid = StateId::new(s);
                    match columns[i].pick[s] {
                        _ if model.is_goal(sid) => Vec::new(),
                        u32::MAX => toward.entries(sid).collect(),
                        c => vec![(ChoiceId::new(c as usize), 1.0)],
                    }
                })
                .collect();
            Ok((w, Policy::from_lists(model, &lists)?))
        })
        .collect()
}

/// What [`mixture`] makes of the master's support.
struct Mixture {
    /// The stationary randomized policy.
    policy: Policy,
    /// `rho` per model choice.
    occupation: Vec<f64>,
    /// Per model state: whether it took the fallback.
    fallback: Vec<bool>,
    /// The values of each plan of the support, in order.
    plan_values: Vec<PlanValues>,
}

/// The stationary randomized policy of the mixture `support` (column, weight) of deterministic columns:
/// `pi(a|x) = sum_i w_i y_i(x) [pick_i(x) = a] / sum_i w_i y_i(x)` with `y_i` the columns' occupation measures, so
/// that it has the mixture's occupation measure (Altman 1999, Thm 6.1). Unvisited states take the heaviest
/// column's choice; states outside the solve take [`Policy::toward_goal`]. Returns the policy, the occupation
/// per model choice, the states that did not get the mixture and the values of the plans.
fn mixture(ctx: &mut Ctx<'_>, columns: &mut [Column], support: &[(usize, f64)]) -> Result<Mixture, Error> {
    let model: &Lcmdp = ctx.problem.model;
    let max_sweeps = ctx.settings.max_sweeps;
    let pricer = &ctx.pricer;
    // Every plan's occupation starts from its column's (to 1e-11), else from the last column's. Each start is
    // dropped once used.
    let timer = Instant::now();
    let last = pricer.last_occupation.as_deref();
    let starts: Vec<Option<Vec<f64>>> = support.iter().map(|&(i, _)| columns[i].occupation.take()).collect();
    let columns: &[Column] = columns;
    let occupations: Vec<Option<(Vec<f64>, usize, PlanValues)>> = support
        .par_iter()
        .zip(starts)
        .map(|(&(i, _), own)| {
            let local = pricer.ssp.to_local(&columns[i].pick);
            let (y, sweeps) = pricer.ssp.occupation(&local, 1e-13, max_sweeps, own.as_deref().or(last), None)?;
            let values = pricer.plan_values(&local, &y);
            Some((y, sweeps, values))
        })
        .collect();
    let elapsed = timer.elapsed();
    let mut ys = Vec::with_capacity(support.len());
    let mut plan_values = Vec::with_capacity(support.len());
    let mut swept = 0;
    for o in occupations {
        let (y, sweeps, values) = o.ok_or(Error::NotConverged { policy: "a column of the mixture", max_sweeps })?;
        swept += sweeps;
        ys.push(y);
        plan_values.push(values);
    }
    ctx.pricer.sweeps += swept;
    ctx.profile.mixture.add(swept, elapsed);
    let ssp = &ctx.pricer.ssp;
    let heaviest = support.iter().enumerate().max_by(|a, b| a.1.1.total_cmp(&b.1.1)).map(|(k, _)| k).unwrap_or(0);
    let n = ssp.n;
    let mut occupation = vec![0.0; model.num_choices()];
    let mut lists: Vec<Vec<(ChoiceId, f64)>> = vec![Vec::new(); model.num_states()];
    let mut fallback = vec![false; model.num_states()];
    for i in 0..n {
        let s = ssp.state[i] as usize;
        let list = &mut lists[s];
        for (k, &(col, w)) in support.iter().enumerate() {
            let mass = w * ys[k][i];
            if mass > 0.0 {
                let c = columns[col].pick[s];
                occupation[c as usize] += mass;
                let cid = ChoiceId::new(c as usize);
                match list.iter_mut().find(|(x, _)| *x == cid) {
                    Some(e) => e.1 += mass,
                    None => list.push((cid, mass)),
                }
            }
        }
        if list.is_empty() {
            let col = support.get(heaviest).map(|&(c, _)| c).unwrap_or(0);
            list.push((ChoiceId::new(columns[col].pick[s] as usize), 1.0));
            fallback[s] = true;
        }
        list.sort_by_key(|(c, _)| *c);
    }
    let mut toward: Option<Policy> = None;
    for s in 0..model.num_states() {
        let sid = StateId::new(s);
        if model.is_goal(sid) || !lists[s].is_empty() {
            continue;
        }
        let fb = toward.get_or_insert_with(|| Policy::toward_goal(model, ctx.problem.keep_choice));
        lists[s].extend(fb.entries(sid));
        fallback[s] = true;
    }
    Ok(Mixture { policy: Policy::from_lists(model, &lists)?, occupation, fallback, plan_values })
}
