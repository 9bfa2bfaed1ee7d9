//! Why a solve did not end optimally: the [`Diagnosis`] type, and the one place that turns the numbers both
//! methods find (each bounded cost's minimum, each reach bound's largest probability) into its messages and
//! [`Violation`]s.

use lcmdp::CostId;

use crate::{LpProblem, Sense};

/// What kind of non-optimal outcome.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiagnosisKind {
    /// The constraints cannot all be met.
    Infeasible,
    /// The objective is unbounded.
    Unbounded,
    /// The solver stopped without an answer (iteration or time limit, numerical trouble, insufficient
    /// progress), or with one of reduced accuracy only ([`crate::LpStatus::AlmostOptimal`]).
    NotSolved,
}

/// A constraint of the problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Constraint {
    /// The flow constraints alone (no goal reachable under `keep_choice`).
    Flow,
    /// `problem.bounds[i]`.
    Bound(usize),
    /// `problem.reach[j]`.
    Reach(usize),
}

/// One constraint that cannot be met, in numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violation {
    /// Which.
    pub constraint: Constraint,
    /// The required value (the bound's `max`, or the reach bound's `min_probability`; NaN for
    /// [`Constraint::Flow`]).
    pub required: f64,
    /// The best achievable value: for a bound the minimum expected cost with no other constraint (as in
    /// [`Diagnosis::min_costs`]), for a reach bound the largest probability the cost bounds allow (as in
    /// [`Diagnosis::max_reach_probability`]); NaN for [`Constraint::Flow`].
    pub best: f64,
}

/// Why a solve did not end optimally, in words and numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnosis {
    /// What kind of outcome it explains.
    pub kind: DiagnosisKind,
    /// One or two lines a person can read, e.g. `bound on 'length' cannot be met: the minimum expected length
    /// is 152.3 > 140`.
    pub message: String,
    /// The constraints that the diagnosis found cannot be met, in the order of the message's lines (flow, then
    /// cost bounds, then reach bounds). Empty when it could not single one out: when only the combination is
    /// infeasible, or for unbounded and unfinished solves.
    pub violations: Vec<Violation>,
    /// Whether the flow constraints alone (no bound at all) are feasible. They are for every valid model with
    /// all choices kept; a `keep_choice` mask under which no goal can be reached makes them infeasible. Only
    /// checked for infeasible outcomes (`true` otherwise).
    pub flow_feasible: bool,
    /// Whether the cost bounds alone (no reach bound) are feasible (`None` if not determined).
    pub cost_bounds_feasible: Option<bool>,
    /// Per [`crate::ReachBound`]: the largest probability the cost bounds allow (`None` if not computed, or if
    /// the cost bounds alone are infeasible). Computed for infeasible outcomes with reach bounds.
    pub max_reach_probability: Vec<Option<f64>>,
    /// Per [`crate::CostBound`]: its cost and the smallest expected value of that cost with no other
    /// constraint. Computed for infeasible outcomes.
    pub min_costs: Vec<(CostId, f64)>,
}

/// The message when not even the flow constraints can be met.
const FLOW_INFEASIBLE: &str = "no occupation measure satisfies the flow constraints even without bounds: from the \
                               initial states the kept choices never reach a goal state";

impl Diagnosis {
    /// Reach bound `j` of `problem` asks for probability 1, and no policy reaches its target surely (a graph
    /// property the caller has checked, e.g. with `prune::almost_sure`): infeasible, with no largest
    /// probability computed (it is below 1, possibly by less than any solver tolerance).
    pub fn unreachable_surely(problem: &LpProblem<'_>, j: usize) -> Diagnosis {
        let nr = problem.reach.len();
        let mut d = Diagnosis::plain(
            DiagnosisKind::Infeasible,
            format!(
                "reach bound '{}' cannot be met: it asks for probability 1, and under every policy the run ends, \
                 with positive probability, where '{}' cannot be accepted (a graph property, found before solving)",
                problem.reach[j].name, problem.reach[j].name
            ),
            nr,
        );
        d.violations = vec![Violation { constraint: Constraint::Reach(j), required: 1.0, best: f64::NAN }];
        d
    }

    /// A diagnosis with no numbers (for outcomes other than infeasibility).
    fn plain(kind: DiagnosisKind, message: String, num_reach: usize) -> Diagnosis {
        Diagnosis {
            kind,
            message,
            violations: Vec::new(),
            flow_feasible: true,
            cost_bounds_feasible: None,
            max_reach_probability: vec![None; num_reach],
            min_costs: Vec::new(),
        }
    }

    /// The flow constraints alone are infeasible (`min_costs`: whatever was computed before that was found).
    pub(crate) fn flow_infeasible(num_reach: usize, min_costs: Vec<(CostId, f64)>) -> Diagnosis {
        Diagnosis {
            kind: DiagnosisKind::Infeasible,
            message: FLOW_INFEASIBLE.into(),
            violations: vec![Violation { constraint: Constraint::Flow, required: f64::NAN, best: f64::NAN }],
            flow_feasible: false,
            cost_bounds_feasible: None,
            max_reach_probability: vec![None; num_reach],
            min_costs,
        }
    }

    /// An infeasible problem whose flow constraints are feasible, from the numbers of the auxiliary solves:
    /// `min_costs` per cost bound (in order; possibly fewer), `max_reach` per reach bound, and whether the cost
    /// bounds alone can be met. Every bound whose best value misses its requirement (beyond a relative 1e-7) gets a
    /// line and a [`Violation`]; if none does, the message says that only the combination is infeasible.
    pub(crate) fn infeasible(
        problem: &LpProblem<'_>,
        min_costs: Vec<(CostId, f64)>,
        max_reach: Vec<Option<f64>>,
        cost_bounds_feasible: Option<bool>,
    ) -> Diagnosis {
        let names = problem.model.cost_names();
        let mut lines = Vec::new();
        let mut violations = Vec::new();
        for (i, (b, &(k, v))) in problem.bounds.iter().zip(&min_costs).enumerate() {
            if v > b.max + slack(b.max) {
                lines.push(min_cost_line(&names[k.as_usize()], v, b.max));
                violations.push(Violation { constraint: Constraint::Bound(i), required: b.max, best: v });
            }
        }
        for (j, (r, p)) in problem.reach.iter().zip(&max_reach).enumerate() {
            if let Some(p) = *p
                && p < r.min_probability - slack(1.0)
            {
                lines.push(max_reach_line(&r.name, p, r.min_probability));
                violations.push(Violation { constraint: Constraint::Reach(j), required: r.min_probability, best: p });
            }
        }
        if lines.is_empty() {
            lines.push(together_line(problem, cost_bounds_feasible));
        }
        Diagnosis {
            kind: DiagnosisKind::Infeasible,
            message: lines.join("\n"),
            violations,
            flow_feasible: true,
            cost_bounds_feasible,
            max_reach_probability: max_reach,
            min_costs,
        }
    }

    /// The objective of `problem` is unbounded.
    pub(crate) fn unbounded(problem: &LpProblem<'_>) -> Diagnosis {
        let name = &problem.model.cost_names()[problem.objective.as_usize()];
        let verb = match problem.sense {
            Sense::Minimize => "minimising",
            Sense::Maximize => "maximising",
        };
        let message = format!(
            "{verb} '{name}' is unbounded: a cycle with positive '{name}' can be repeated without end while meeting \
             every bound"
        );
        Diagnosis::plain(DiagnosisKind::Unbounded, message, problem.reach.len())
    }

    /// The solver stopped without an answer (or with a reduced-accuracy one), as `message` explains.
    pub(crate) fn not_solved(message: String, num_reach: usize) -> Diagnosis {
        Diagnosis::plain(DiagnosisKind::NotSolved, message, num_reach)
    }
}

/// Tolerance for "the bound is violated" comparisons in the diagnosis.
fn slack(v: f64) -> f64 {
    1e-7 * v.abs().max(1.0)
}

/// A number for messages: up to 6 decimals, trailing zeros trimmed.
fn num(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// The diagnosis line of a cost bound below its cost's minimum.
fn min_cost_line(name: &str, min: f64, max: f64) -> String {
    format!("bound on '{name}' cannot be met: the minimum expected {name} is {} > {}", num(min), num(max))
}

/// The diagnosis line of a reach bound above the largest probability the cost bounds allow.
fn max_reach_line(name: &str, p: f64, min: f64) -> String {
    format!(
        "reach bound '{name}' cannot be met: the largest probability that the cost bounds allow is {} < {}",
        num(p),
        num(min)
    )
}

/// The diagnosis line when every bound can be met alone (`cost_bounds_feasible`: whether the cost bounds
/// can be met together).
fn together_line(problem: &LpProblem<'_>, cost_bounds_feasible: Option<bool>) -> String {
    let names = problem.model.cost_names();
    if cost_bounds_feasible == Some(false) && problem.bounds.len() > 1 {
        let list: Vec<String> = problem.bounds.iter().map(|b| format!("'{}'", names[b.cost.as_usize()])).collect();
        format!("the bounds on {} can each be met alone but not together", list.join(", "))
    } else if cost_bounds_feasible == Some(false) {
        "the cost bounds cannot be met".to_string()
    } else {
        "every bound can be met alone, but not all of them together".to_string()
    }
}
