//! The certificate decides: a solve whose answer cannot be certified is not the end of a run. With
//! `solver.method = "auto"` the planner tries again, with a tighter tolerance and then the other method, keeps
//! the first certified answer (or, when none is, the best), and records every attempt; with an explicit method
//! it keeps the one answer. Either way the [`Outcome`] of an uncertified answer is
//! [`Outcome::Uncertified`], never [`Outcome::Certified`].

use std::time::Instant;

use lp_solver::{LpSettings, LpSolution, LpStatus, Method, Sense, WarmStart};
use product::Product;
use prune::Pruned;
use sim::Evaluation;

use crate::{Certificate, Error, Pipeline, Task};

/// Above this many LP variables a decomposition that could not certify its answer is not retried with the LP
/// (clarabel's time grows about as variables^1.8: 25 s at 83,000 variables, 850 s at 751,000).
pub const LP_RETRY_MAX_VARIABLES: usize = 200_000;

/// The smallest tolerance a retry asks of clarabel.
pub const MIN_LP_TOLERANCE: f64 = 1e-12;

/// How a plan ended, as the command line's exit status says it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Optimal, and the certificate holds: the policy is within the tolerance of optimal and meets every bound
    /// (exit 0).
    Certified,
    /// The solver returned a policy, but its certificate fails: its exact evaluation is further from the
    /// certified bound than the tolerance, or it violates a bound (exit 5). Not an answer to rely on.
    Uncertified,
    /// The constraints cannot all be met (exit 1, with a diagnosis).
    Infeasible,
    /// The objective is unbounded (exit 1, with a diagnosis).
    Unbounded,
    /// The solver stopped without an answer (exit 1, with a diagnosis).
    NotSolved,
}

impl Outcome {
    /// The outcome of `solution` with its certificate.
    pub fn of(solution: &LpSolution, certificate: Option<&Certificate>) -> Outcome {
        match solution.status {
            LpStatus::Optimal if certificate.is_some_and(|c| c.certified) => Outcome::Certified,
            LpStatus::Optimal => Outcome::Uncertified,
            s if s.is_infeasible() => Outcome::Infeasible,
            s if s.is_unbounded() => Outcome::Unbounded,
            _ => Outcome::NotSolved,
        }
    }

    /// Its name: `certified`, `uncertified`, `infeasible`, `unbounded` or `not_solved`.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Certified => "certified",
            Outcome::Uncertified => "uncertified",
            Outcome::Infeasible => "infeasible",
            Outcome::Unbounded => "unbounded",
            Outcome::NotSolved => "not_solved",
        }
    }

    /// The command line's exit status: 0 certified, 5 uncertified, 1 infeasible, unbounded or not solved.
    pub fn exit_code(self) -> u8 {
        match self {
            Outcome::Certified => 0,
            Outcome::Uncertified => 5,
            Outcome::Infeasible | Outcome::Unbounded | Outcome::NotSolved => 1,
        }
    }
}

/// One solve the planner tried.
#[derive(Debug, Clone, PartialEq)]
pub struct Attempt {
    /// The method that ran.
    pub method: Method,
    /// Its tolerance: clarabel's (`solver.tolerance`) for the LP, the relative gap (`solver.gap_tolerance`) for
    /// the decomposition.
    pub tolerance: f64,
    /// How the solve ended.
    pub status: LpStatus,
    /// How the attempt ended, with its certificate.
    pub outcome: Outcome,
    /// The certificate's relative gap (`None` without a certificate or a bound).
    pub gap: Option<f64>,
    /// The certificate's largest bound or spec violation (`None` without a certificate).
    pub worst_violation: Option<f64>,
    /// Seconds of the solve, its evaluation and its certificate.
    pub seconds: f64,
    /// Whether this is the kept answer.
    pub kept: bool,
}

/// A solve with the exact evaluation and the certificate of its policy (when it has one), and every attempt
/// that led to it.
#[derive(Debug)]
pub struct Certified {
    /// The kept answer.
    pub solution: LpSolution,
    /// The exact evaluation of its policy.
    pub evaluation: Option<Evaluation>,
    /// Its certificate.
    pub certificate: Option<Certificate>,
    /// Every attempt, in order; the kept one is marked [`Attempt::kept`].
    pub attempts: Vec<Attempt>,
}

impl Certified {
    /// How the kept answer ended.
    pub fn outcome(&self) -> Outcome {
        Outcome::of(&self.solution, self.certificate.as_ref())
    }
}

/// How bad an attempt is, for keeping the best when none is certified: certified first, then uncertified by
/// its worst number, then the rest.
fn rank(a: &Attempt) -> (u8, f64) {
    let worst = a.gap.unwrap_or(f64::INFINITY).max(a.worst_violation.unwrap_or(f64::INFINITY));
    match a.outcome {
        Outcome::Certified => (0, 0.0),
        Outcome::Uncertified => (1, if worst.is_nan() { f64::INFINITY } else { worst }),
        Outcome::Infeasible | Outcome::Unbounded => (2, 0.0),
        Outcome::NotSolved => (3, 0.0),
    }
}

impl Pipeline<'_> {
    /// The solve stage with its certificate ([`Pipeline::solve`], then [`Pipeline::evaluate`] and
    /// [`Certificate::new`] of an optimal policy). With `solver.method = "auto"` an answer that is not certified
    /// (or a solve that stopped without one) is tried again: the LP with its tolerance divided by 10 and by 100
    /// (down to [`MIN_LP_TOLERANCE`]), then the decomposition when minimising; the decomposition with its gap
    /// tolerance divided by 100, then the LP up to [`LP_RETRY_MAX_VARIABLES`] variables. The first certified
    /// attempt is kept, else the best one; an infeasible or unbounded answer is not retried.
    ///
    /// # Errors
    /// As [`Pipeline::solve`] and [`Pipeline::evaluate`].
    pub fn solve_certified(
        &mut self,
        task: &Task,
        product: &Product,
        pruned: &Pruned,
        mut warm: Option<&mut WarmStart>,
    ) -> Result<Certified, Error> {
        let first = task.solver().lp_settings();
        let retry = task.solver().method == crate::Method::Auto;
        let mut attempts = Vec::new();
        let mut best: Option<(LpSolution, Option<Evaluation>, Option<Certificate>, usize)> = None;
        let mut queue = vec![first.clone()];
        let mut tried_followups = false;
        while let Some(settings) = queue.pop() {
            let t = Instant::now();
            let solution = self.solve(task, product, pruned, &settings, warm.as_deref_mut())?;
            let (evaluation, certificate) =
                match solution.policy.as_ref().filter(|_| solution.status == LpStatus::Optimal) {
                    Some(policy) => {
                        let e = self.evaluate(product, policy)?;
                        let c = Certificate::new(&solution, &e, task);
                        (Some(e), Some(c))
                    }
                    None => (None, None),
                };
            let outcome = Outcome::of(&solution, certificate.as_ref());
            let ran = solution.method();
            attempts.push(Attempt {
                method: ran,
                tolerance: if ran == Method::Lp { settings.tol } else { settings.gap_tolerance },
                status: solution.status,
                outcome,
                gap: certificate.as_ref().and_then(|c| c.gap),
                worst_violation: certificate.as_ref().map(Certificate::worst_violation),
                seconds: t.elapsed().as_secs_f64(),
                kept: false,
            });
            let k = attempts.len() - 1;
            if best.as_ref().is_none_or(|b| rank(&attempts[k]) < rank(&attempts[b.3])) {
                best = Some((solution, evaluation, certificate, k));
            }
            let done = matches!(outcome, Outcome::Certified | Outcome::Infeasible | Outcome::Unbounded);
            if done || !retry {
                break;
            }
            if !tried_followups {
                tried_followups = true;
                queue = followups(&first, ran, task.sense(), pruned.stats.variables_after);
                queue.reverse();
            }
        }
        let (solution, evaluation, certificate, kept) = best
            .ok_or_else(|| Error::Internal { stage: crate::Stage::Solve, message: "no solve was attempted".into() })?;
        attempts[kept].kept = true;
        Ok(Certified { solution, evaluation, certificate, attempts })
    }
}

/// The retries after a first attempt with `first` that ran `ran` and was not certified, in order.
fn followups(first: &LpSettings, ran: Method, sense: Sense, variables: usize) -> Vec<LpSettings> {
    let lp = |tol: f64| LpSettings { method: Method::Lp, tol: tol.max(MIN_LP_TOLERANCE), ..first.clone() };
    let decomposition = |gap: f64| LpSettings { method: Method::Decomposition, gap_tolerance: gap, ..first.clone() };
    let mut out = Vec::new();
    match ran {
        Method::Lp => {
            for f in [10.0, 100.0] {
                if first.tol / f >= MIN_LP_TOLERANCE * 0.999 {
                    out.push(lp(first.tol / f));
                }
            }
            if sense == Sense::Minimize {
                out.push(decomposition(first.gap_tolerance));
            }
        }
        _ => {
            out.push(decomposition((first.gap_tolerance / 100.0).max(1e-12)));
            if variables <= LP_RETRY_MAX_VARIABLES {
                out.push(lp(first.tol));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The retries auto queues, in order (the end-to-end run of them is `tests/trust.rs`): after an uncertified
    /// LP at 1e-9, the LP at 1e-10 and 1e-11, then (minimising) the decomposition; after an uncertified
    /// decomposition, the decomposition at a gap 100 times tighter, then the LP while the problem is small enough.
    #[test]
    fn retries_tighten_then_switch_method() {
        let first = LpSettings { tol: 1e-9, gap_tolerance: 1e-7, ..LpSettings::default() };
        // (Tolerances to one digit: 1e-9 / 10 is not 1e-10 in binary.)
        let what = |q: &[LpSettings]| {
            q.iter()
                .map(|s| (s.method, format!("{:.0e}", s.tol), format!("{:.0e}", s.gap_tolerance)))
                .collect::<Vec<_>>()
        };
        let row = |m: Method, tol: &str, gap: &str| (m, tol.to_string(), gap.to_string());
        assert_eq!(
            what(&followups(&first, Method::Lp, Sense::Minimize, 10)),
            [
                row(Method::Lp, "1e-10", "1e-7"),
                row(Method::Lp, "1e-11", "1e-7"),
                row(Method::Decomposition, "1e-9", "1e-7")
            ]
        );
        assert_eq!(what(&followups(&first, Method::Lp, Sense::Maximize, 10)).len(), 2);
        assert_eq!(
            what(&followups(&first, Method::Decomposition, Sense::Minimize, 10)),
            [row(Method::Decomposition, "1e-9", "1e-9"), row(Method::Lp, "1e-9", "1e-7")]
        );
        let big = followups(&first, Method::Decomposition, Sense::Minimize, LP_RETRY_MAX_VARIABLES + 1);
        assert_eq!(what(&big), [row(Method::Decomposition, "1e-9", "1e-9")]);
        // The LP's tolerance never goes below the smallest clarabel is asked for.
        let tight = LpSettings { tol: 1e-11, ..first };
        assert_eq!(what(&followups(&tight, Method::Lp, Sense::Maximize, 10)), [row(Method::Lp, "1e-12", "1e-7")]);
    }
}
