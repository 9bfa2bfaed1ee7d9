//! report.json, version 1: typed, documented, with a JSON Schema generated from these types
//! (`docs/report.schema.json`, see [`schema`]).
//!
//! One place for each fact: per-spec values live in maps keyed by spec name, per-cost values in maps keyed by
//! cost name (a cost has at most one bound), also when there is only one. Counts are integers; `null` appears
//! only where a value does not exist, and each such field says when.

use std::collections::BTreeMap;

use lp_solver::{Constraint, LpSolution, LpStatus, MethodStats};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::experiment::{Method, PruneMode, SpecForm};
use crate::task::SourceKind;
use crate::{Attempt, Certificate, Model, Outcome, Plan, Task, Timings};

/// The version of the report's layout written in `schema_version`. It changes when a key is renamed or
/// removed, or its meaning changes; adding keys keeps it.
pub const SCHEMA_VERSION: u32 = 1;

/// How a solve ended (report.json's `lp.status`; the names of [`LpStatus::as_str`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Solved to the requested tolerance.
    Optimal,
    /// Solved to the solver's reduced tolerance only.
    AlmostOptimal,
    /// The constraints cannot all be met.
    Infeasible,
    /// Infeasible to the reduced tolerance.
    AlmostInfeasible,
    /// The objective is unbounded.
    Unbounded,
    /// Unbounded to the reduced tolerance.
    AlmostUnbounded,
    /// The iteration limit was reached first.
    MaxIterations,
    /// The time limit was reached first.
    MaxTime,
    /// The solver failed numerically.
    NumericalError,
    /// The solver stopped making progress.
    InsufficientProgress,
    /// The solver did not finish.
    Interrupted,
}

impl From<LpStatus> for Status {
    fn from(s: LpStatus) -> Status {
        match s {
            LpStatus::Optimal => Status::Optimal,
            LpStatus::AlmostOptimal => Status::AlmostOptimal,
            LpStatus::Infeasible => Status::Infeasible,
            LpStatus::AlmostInfeasible => Status::AlmostInfeasible,
            LpStatus::Unbounded => Status::Unbounded,
            LpStatus::AlmostUnbounded => Status::AlmostUnbounded,
            LpStatus::MaxIterations => Status::MaxIterations,
            LpStatus::MaxTime => Status::MaxTime,
            LpStatus::NumericalError => Status::NumericalError,
            LpStatus::InsufficientProgress => Status::InsufficientProgress,
            LpStatus::Interrupted => Status::Interrupted,
        }
    }
}

impl From<Status> for LpStatus {
    fn from(s: Status) -> LpStatus {
        match s {
            Status::Optimal => LpStatus::Optimal,
            Status::AlmostOptimal => LpStatus::AlmostOptimal,
            Status::Infeasible => LpStatus::Infeasible,
            Status::AlmostInfeasible => LpStatus::AlmostInfeasible,
            Status::Unbounded => LpStatus::Unbounded,
            Status::AlmostUnbounded => LpStatus::AlmostUnbounded,
            Status::MaxIterations => LpStatus::MaxIterations,
            Status::MaxTime => LpStatus::MaxTime,
            Status::NumericalError => LpStatus::NumericalError,
            Status::InsufficientProgress => LpStatus::InsufficientProgress,
            Status::Interrupted => LpStatus::Interrupted,
        }
    }
}

impl Status {
    /// Its name in the report (`optimal`, `max_iterations`, ...).
    pub fn as_str(self) -> &'static str {
        LpStatus::from(self).as_str()
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Minimise or maximise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Sense {
    /// Minimise the objective.
    Minimize,
    /// Maximise it.
    Maximize,
}

impl From<lp_solver::Sense> for Sense {
    fn from(s: lp_solver::Sense) -> Sense {
        match s {
            lp_solver::Sense::Minimize => Sense::Minimize,
            lp_solver::Sense::Maximize => Sense::Maximize,
        }
    }
}

impl Sense {
    /// `minimize` or `maximize`.
    pub fn as_str(self) -> &'static str {
        match self {
            Sense::Minimize => "minimize",
            Sense::Maximize => "maximize",
        }
    }
}

/// The syntax of a spec.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Syntax {
    /// Standard regex syntax over region letters.
    Regex,
    /// The paper's formal-language syntax over region letters (`+` is union).
    Language,
    /// LTL on finite words over label names.
    Ltl,
}

impl From<&SpecForm> for Syntax {
    fn from(f: &SpecForm) -> Syntax {
        match f {
            SpecForm::Regex(_) => Syntax::Regex,
            SpecForm::Language(_) => Syntax::Language,
            SpecForm::Ltl(_) => Syntax::Ltl,
        }
    }
}

/// Where the model came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// A DRN file.
    Drn,
    /// A terrain map.
    Terrain,
    /// A model built in code.
    Given,
}

impl From<SourceKind> for Source {
    fn from(s: SourceKind) -> Source {
        match s {
            SourceKind::Drn => Source::Drn,
            SourceKind::Terrain => Source::Terrain,
            SourceKind::Given => Source::Given,
        }
    }
}

/// What kind of non-optimal outcome a diagnosis explains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum DiagnosisKind {
    /// The constraints cannot all be met.
    Infeasible,
    /// The objective is unbounded.
    Unbounded,
    /// The solver stopped without an answer, or with one of reduced accuracy only.
    NotSolved,
}

impl DiagnosisKind {
    /// `infeasible`, `unbounded` or `not_solved`.
    pub fn as_str(self) -> &'static str {
        match self {
            DiagnosisKind::Infeasible => "infeasible",
            DiagnosisKind::Unbounded => "unbounded",
            DiagnosisKind::NotSolved => "not_solved",
        }
    }
}

/// Which constraint a violation is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintKind {
    /// The flow constraints alone: no goal is reachable.
    Flow,
    /// A cost bound.
    Bound,
    /// A spec's probability bound.
    Spec,
}

impl ConstraintKind {
    /// `flow`, `bound` or `spec`.
    pub fn as_str(self) -> &'static str {
        match self {
            ConstraintKind::Flow => "flow",
            ConstraintKind::Bound => "bound",
            ConstraintKind::Spec => "spec",
        }
    }
}

/// How the exact evaluation was computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EvaluationMethod {
    /// One sparse LU factorisation.
    Lu,
    /// Gauss-Seidel sweeps with a rigorous error bound.
    Iterative,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Report {
    /// The layout's version: [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The planner that wrote it.
    pub planner: PlannerInfo,
    /// How the run ended: `certified` (exit 0), `uncertified` (a policy whose certificate fails: exit 5),
    /// `infeasible`, `unbounded` or `not_solved` (exit 1, with `lp.diagnosis`).
    pub outcome: Outcome,
    /// What was solved.
    pub experiment: ExperimentReport,
    /// The model's size.
    pub model: ModelReport,
    /// Per spec name: its DFA.
    pub automata: BTreeMap<String, AutomatonReport>,
    /// The product's size.
    pub product: ProductReport,
    /// What pruning kept.
    pub prune: PruneReport,
    /// The solver's answer.
    pub lp: SolutionReport,
    /// The exact evaluation of the policy; `null` when the solve gave no optimal policy.
    pub evaluation: Option<EvaluationReport>,
    /// The certificate; `null` when there is no evaluation.
    pub certificate: Option<CertificateReport>,
    /// The decomposition's answer as a mixture of deterministic plans (plans.json), with the solver's values of
    /// each plan, checked against the exact evaluation of the policy; `null` for the LP method (its interior-point answer is not such a mixture) and without an optimal policy.
    pub mixture: Option<MixtureReport>,
    /// The Monte Carlo simulation; `null` without an optimal policy or with `simulation.trajectories = 0`.
    pub simulation: Option<SimulationReport>,
    /// Per chance bound name (`[[chance]]`): its budget counter and its probability as solved, evaluated
    /// exactly and simulated; absent without chance bounds.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub chance: BTreeMap<String, ChanceReport>,
    /// Per bounded cost (an expectation bound by its cost's name, a chance bound by its name): under the returned
    /// policy, the probability that the total exceeds the bound and a few quantiles, exact on a budget counter
    /// over the product where the cost is integer-valued and that product small enough, and from the simulation;
    /// absent without a bound or an optimal policy.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub tails: BTreeMap<String, crate::tail::TailReport>,
    /// What rounding the budget counters' costs up (a `resolution` that is not exact) can cost: the certified
    /// bound of the task with those costs rounded down; absent when no counter rounds or without a certificate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rounding: Option<RoundingReport>,
    /// Memory of the process.
    pub memory: MemoryReport,
    /// Seconds per stage.
    pub timings: Timings,
}

/// Who wrote the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlannerInfo {
    /// The planner crate's version.
    pub version: String,
}

/// What was solved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ExperimentReport {
    /// The experiment file; `null` for an experiment built in code.
    pub file: Option<String>,
    /// The FNV-1a hash of the experiment file's text (`fnv1a64:` and 16 hex digits); `null` for an experiment
    /// not read from a file. `lcmdp collect` checks it against the hash of the job's file.
    pub file_hash: Option<String>,
    /// The objective.
    pub objective: ObjectiveReport,
    /// The specs, in the experiment's order.
    pub specs: Vec<SpecReport>,
    /// The cost bounds, in the experiment's order (at most one per cost).
    pub bounds: Vec<BoundReport>,
    /// `exact`, `paper` or `none`.
    pub prune_mode: PruneMode,
    /// The method asked for: `lp`, `decomposition` or `auto` (`lp.method` says which one ran).
    pub method: Method,
}

/// The objective.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveReport {
    /// The cost.
    pub cost: String,
    /// `minimize` or `maximize`.
    pub sense: Sense,
}

/// One spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpecReport {
    /// Its name: the key of every per-spec map.
    pub name: String,
    /// `regex`, `language` or `ltl`.
    pub syntax: Syntax,
    /// The formula.
    pub text: String,
    /// The probability it must hold with.
    pub min_probability: f64,
    /// The budget it must hold within (`within`); absent without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub within: Option<BudgetReport>,
}

/// A budget on the total of a cost, as a counter of the product's memory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BudgetReport {
    /// The cost.
    pub cost: String,
    /// The budget as written.
    pub budget: f64,
    /// The unit the cost is counted in (1 unless the experiment declares one).
    pub resolution: f64,
    /// `floor(budget / resolution)`: the counter takes the values 0 to this, and *over*.
    pub budget_units: u64,
    /// Model choices whose cost is not a multiple of the resolution and was rounded up (0: the counter is
    /// exact; else the guarantee is conservative).
    pub rounded_choices: u64,
}

/// The relaxation of [`crate::Rounding`]: the true optimum lies between its bound and the returned objective.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RoundingReport {
    /// The relaxation's solve status.
    pub status: Status,
    /// The objective of the relaxation's policy, evaluated exactly; `null` unless it solved.
    pub rounded_down_objective: Option<f64>,
    /// Its certified bound on its optimum (lower when minimising, upper when maximising); `null` without one.
    pub bound: Option<f64>,
    /// The most the true optimum can improve on the returned objective; `null` without a bound.
    pub gap: Option<f64>,
}

/// One chance bound: `P(total cost <= budget) >= min_probability`, the total taken up to the goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ChanceReport {
    /// The budget and its counter.
    pub budget: BudgetReport,
    /// The probability the total must stay within the budget with.
    pub min_probability: f64,
    /// The solver's prediction; `null` where it has none.
    pub lp: Option<f64>,
    /// The price of the bound (objective change per unit of probability), >= 0; `null` where there is none.
    pub dual: Option<f64>,
    /// The exact evaluation of the policy; `null` without one.
    pub exact: Option<f64>,
    /// The evaluation's error bound on it; `null` without one.
    pub error_bound: Option<f64>,
    /// The certificate's shortfall (0 when met); `null` without a certificate.
    pub violation: Option<f64>,
    /// How often the simulated runs stayed within the budget; `null` without a simulation.
    pub simulated: Option<SatisfactionReport>,
}

/// One cost bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoundReport {
    /// The bounded cost: the key of every per-bound map.
    pub cost: String,
    /// `E[cost] <= max`.
    pub max: f64,
}

/// The model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelReport {
    /// `drn`, `terrain` or `given` (built in code).
    pub source: Source,
    /// The DRN file or the terrain map; `null` for a model built in code.
    pub file: Option<String>,
    /// States.
    pub states: u64,
    /// Choices (state-action pairs).
    pub choices: u64,
    /// Transitions (non-zero probabilities).
    pub transitions: u64,
    /// The cost names, in the model's order.
    pub costs: Vec<String>,
    /// Distinct label sets.
    pub symbols: u64,
    /// Terrain worlds: the grid's rows and columns; `null` otherwise.
    pub grid: Option<[u64; 2]>,
}

/// The DFA of one spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AutomatonReport {
    /// States of the minimal complete DFA.
    pub states: u64,
    /// Accepting states.
    pub accepting: u64,
    /// Whether it has a rejecting sink.
    pub has_dead_state: bool,
    /// LTL specs: whether the formula is syntactically co-safe (the paper's fragment); `null` for regex and
    /// language specs.
    pub syntactically_cosafe: Option<bool>,
}

/// The product.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProductReport {
    /// States of the full product `|S| x |Q_1| x ...`.
    pub states_full: u64,
    /// Choices of the full product.
    pub choices_full: u64,
    /// States built (the reachable product, or the full one with `prune_mode = none`).
    pub states_built: u64,
    /// Choices built.
    pub choices_built: u64,
    /// Transitions built.
    pub transitions_built: u64,
}

/// Pruning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PruneReport {
    /// `exact`, `paper` or `none`.
    pub mode: PruneMode,
    /// LP variables of the full product: DFA state tuples x choices of the model.
    pub variables_unpruned: u64,
    /// LP variables of the reachable product before pruning; `null` with mode `none` (the full product was
    /// built).
    pub variables_reachable: Option<u64>,
    /// LP variables after pruning.
    pub variables_pruned: u64,
    /// Kept states.
    pub states_pruned: u64,
    /// Kept transient states (flow rows).
    pub transient_states_pruned: u64,
    /// Fixpoint rounds of the exact rule (0 otherwise).
    pub rounds: u64,
}

/// The solver's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SolutionReport {
    /// How the solve ended.
    pub status: Status,
    /// `lp` or `decomposition`: the method that ran.
    pub method: Method,
    /// The solver's objective; `null` when it has none (infeasible, unbounded).
    pub objective: Option<f64>,
    /// A certified lower bound on the optimum (minimisation); `null` when none was computed (maximisation,
    /// infeasible).
    pub lower_bound: Option<f64>,
    /// A certified upper bound on the optimum (maximisation); `null` when none was computed (minimisation,
    /// infeasible, or no dual-feasible vector found).
    pub upper_bound: Option<f64>,
    /// Per cost name: its expected total under the solver's occupation measure; `null` values without one.
    pub costs: BTreeMap<String, Option<f64>>,
    /// Per spec name: the solver's probability.
    pub specs: BTreeMap<String, SpecValue>,
    /// Prices of the constraints.
    pub duals: Duals,
    /// LP variables.
    pub variables: u64,
    /// LP constraints other than non-negativity.
    pub constraints: u64,
    /// Interior-point iterations (`lp`) or column-generation iterations (`decomposition`).
    pub iterations: u64,
    /// The decomposition's counters; `null` for the LP method.
    pub decomposition: Option<DecompositionReport>,
    /// Seconds of the solver alone.
    pub solve_seconds: f64,
    /// Product states where the policy mixes actions; `null` without a policy.
    pub randomized_states: Option<u64>,
    /// Transient product states that took the fallback action.
    pub fallback_states: u64,
    /// Why the outcome is not optimal; `null` when it is.
    pub diagnosis: Option<DiagnosisReport>,
    /// Every solve tried, in order: one, or with `solver.method = "auto"` the retries after an answer that was
    /// not certified (a tighter tolerance, the other method). The numbers above are those of the kept one.
    pub attempts: Vec<AttemptReport>,
}

/// One solve the planner tried.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AttemptReport {
    /// The method that ran.
    pub method: Method,
    /// Its tolerance: clarabel's for `lp`, the relative gap for `decomposition`.
    pub tolerance: f64,
    /// How the solve ended.
    pub status: Status,
    /// How the attempt ended, with its certificate.
    pub outcome: Outcome,
    /// The certificate's relative gap; `null` without a certificate (not optimal) or a bound.
    pub gap: Option<f64>,
    /// The certificate's largest bound or spec violation; `null` without a certificate.
    pub worst_violation: Option<f64>,
    /// Seconds of the solve, its evaluation and its certificate.
    pub seconds: f64,
    /// Whether this is the answer the report gives.
    pub kept: bool,
}

impl AttemptReport {
    /// The report of attempt `a`.
    pub fn new(a: &Attempt) -> Self {
        AttemptReport {
            method: match a.method {
                lp_solver::Method::Decomposition => Method::Decomposition,
                _ => Method::Lp,
            },
            tolerance: a.tolerance,
            status: a.status.into(),
            outcome: a.outcome,
            gap: a.gap.and_then(finite),
            worst_violation: a.worst_violation.and_then(finite),
            seconds: a.seconds,
            kept: a.kept,
        }
    }
}

/// A probability of a spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpecValue {
    /// The probability; `null` when the solver has none.
    pub probability: Option<f64>,
}

/// Dual prices, >= 0: the objective's change per unit of bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Duals {
    /// Per bounded cost: how much the objective improves per unit of extra budget.
    pub bounds: BTreeMap<String, Option<f64>>,
    /// Per spec name: how much the objective worsens per unit of required probability.
    pub specs: BTreeMap<String, Option<f64>>,
}

/// Column generation's counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DecompositionReport {
    /// Columns (deterministic policies) generated.
    pub columns: u64,
    /// Gauss-Seidel sweeps over the product in all.
    pub sweeps: u64,
    /// Where the sweeps and the time went. The rest of `lp.solve_seconds` is the master LPs, the construction
    /// and orders of the pricing problem, and the mixture's policy.
    pub profile: ProfileReport,
}

/// Where column generation spent its sweeps and time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProfileReport {
    /// The pricing solves of the initial columns (value iteration with its policy sweeps, the greedy policy and
    /// the certified value).
    pub seeds: WorkReport,
    /// The pricing solves of the column-generation iterations (both phases).
    pub pricing: WorkReport,
    /// The occupation measures of the new columns (their costs and probabilities).
    pub columns: WorkReport,
    /// The occupation measures of the mixture's plans (its randomized policy and the plans' values).
    pub mixture: WorkReport,
}

/// The work of one part of a decomposition solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WorkReport {
    /// Gauss-Seidel sweeps over the product.
    pub sweeps: u64,
    /// Wall time.
    pub seconds: f64,
}

impl From<lp_solver::Work> for WorkReport {
    fn from(w: lp_solver::Work) -> WorkReport {
        WorkReport { sweeps: w.sweeps as u64, seconds: w.time.as_secs_f64() }
    }
}

/// Why a solve did not end optimally.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DiagnosisReport {
    /// `infeasible`, `unbounded` or `not_solved`.
    pub kind: DiagnosisKind,
    /// The constraints found impossible to meet, each with the required and the best achievable value.
    pub violations: Vec<ViolationReport>,
    /// Per bounded cost: its smallest expected value with no other constraint (infeasible outcomes).
    pub min_costs: BTreeMap<String, f64>,
    /// Per spec name: the largest probability the cost bounds allow; `null` values where it was not computed.
    pub max_spec_probabilities: BTreeMap<String, Option<f64>>,
    /// The same in words.
    pub message: String,
}

/// One constraint that cannot be met.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ViolationReport {
    /// `bound`, `spec` or `flow` (no goal is reachable at all).
    pub constraint: ConstraintKind,
    /// The bounded cost or the spec's name; `null` for `flow`.
    pub name: Option<String>,
    /// The bound's `max` or the spec's `min_probability`; `null` for `flow`.
    pub required: Option<f64>,
    /// The best value achievable under the other bounds: the minimum expected cost, or the largest
    /// probability; `null` for `flow`.
    pub best: Option<f64>,
}

/// The exact evaluation of the policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EvaluationReport {
    /// `lu` or `iterative`.
    pub method: EvaluationMethod,
    /// Per cost name: its expected total.
    pub costs: BTreeMap<String, f64>,
    /// Per spec name: the probability the spec holds.
    pub specs: BTreeMap<String, SpecValue>,
    /// The probability of reaching a goal state.
    pub absorption_probability: f64,
    /// Rigorous bounds on the errors of the numbers above.
    pub error_bounds: ErrorBoundsReport,
}

/// Error bounds of an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ErrorBoundsReport {
    /// Per cost name.
    pub costs: BTreeMap<String, f64>,
    /// Per spec name.
    pub specs: BTreeMap<String, f64>,
}

/// The mixture of deterministic plans.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MixtureReport {
    /// Each plan: its weight and the solver's values of it.
    pub plans: Vec<PlanReport>,
    /// The weighted sums of the plans' values: the mixture's costs.
    pub costs: BTreeMap<String, f64>,
    /// The weighted sums of the plans' probabilities.
    pub specs: BTreeMap<String, SpecValue>,
    /// The largest difference between the mixture's numbers and the randomized policy's evaluation (relative
    /// to `max(1, |value|)` for costs): the two ways to execute the answer agree up to this.
    pub max_difference: f64,
}

/// One deterministic plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanReport {
    /// Its probability of being drawn.
    pub weight: f64,
    /// Per cost name: its expected total, from its occupation measure in the solver (no error bound; `lcmdp
    /// replay` of `plans.json` evaluates the plans exactly).
    pub costs: BTreeMap<String, f64>,
    /// Per spec name: its probability, from the same occupation measure.
    pub specs: BTreeMap<String, SpecValue>,
}

/// The certificate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CertificateReport {
    /// The certified lower bound on the optimum of a minimisation; `null` when maximising or when none was found.
    pub lower_bound: Option<f64>,
    /// The certified upper bound on the optimum of a maximisation; `null` when minimising or when none was found.
    pub upper_bound: Option<f64>,
    /// The policy's objective, evaluated exactly.
    pub objective: f64,
    /// The evaluation's error bound on it.
    pub evaluation_error: f64,
    /// Relative optimality gap, evaluation error included, against the lower bound (minimising) or the upper
    /// bound (maximising); `null` without a bound.
    pub gap: Option<f64>,
    /// Per bounded cost: the relative violation of its bound (0 when met).
    pub bound_violations: BTreeMap<String, f64>,
    /// Per spec name: how far its probability falls short (0 when met).
    pub spec_violations: BTreeMap<String, f64>,
    /// Per chance bound name: how far its probability falls short (0 when met); absent without chance bounds.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub chance_violations: BTreeMap<String, f64>,
    /// `solver.certificate_tolerance`.
    pub tolerance: f64,
    /// Whether the gap exists and it and every violation are within the tolerance.
    pub certified: bool,
}

/// The simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulationReport {
    /// Trajectories run.
    pub trajectories: u64,
    /// The seed.
    pub seed: u64,
    /// Trajectories that reached a goal state.
    pub goal_reached: u64,
    /// Trajectories stopped at `simulation.max_steps`.
    pub truncated: u64,
    /// Trajectories that met a state the policy has no action for.
    pub off_policy: u64,
    /// Per cost name: the mean total with its 95% interval.
    pub costs: BTreeMap<String, MeanReport>,
    /// Per spec name: how often it held.
    pub specs: BTreeMap<String, SatisfactionReport>,
    /// Steps per trajectory.
    pub steps: MeanReport,
    /// Simulation speed.
    pub steps_per_second: f64,
    /// The first `simulation.keep_paths` trajectories as state numbers of the model.
    pub paths: Vec<Vec<u64>>,
}

/// A mean with its standard deviation and 95% confidence interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MeanReport {
    /// The mean.
    pub mean: f64,
    /// The sample standard deviation; `null` with fewer than two trajectories.
    pub std_dev: Option<f64>,
    /// The 95% interval; `null` with fewer than two trajectories.
    pub ci95: Option<[f64; 2]>,
}

/// How often a spec held.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SatisfactionReport {
    /// Trajectories that satisfied it.
    pub satisfied: u64,
    /// `satisfied / trajectories`.
    pub probability: f64,
    /// Wilson's 95% interval.
    pub ci95: [f64; 2],
}

/// Memory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MemoryReport {
    /// Peak resident memory of the process in MB (Linux `VmHWM`); `null` where the system does not say.
    pub peak_rss_mb: Option<f64>,
}

/// The report's JSON Schema (draft 2020-12), generated from [`Report`]: what `docs/report.schema.json` holds.
pub fn schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(Report)).unwrap_or_default()
}

/// The peak resident memory of this process so far in MB (`VmHWM` of /proc/self/status; `None` where that
/// does not exist).
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn keyed<T, U>(
    names: impl IntoIterator<Item = impl AsRef<str>>,
    values: &[T],
    f: impl Fn(&T) -> U,
) -> BTreeMap<String, U> {
    names.into_iter().zip(values).map(|(n, v)| (n.as_ref().to_string(), f(v))).collect()
}

impl EvaluationReport {
    /// The report of an evaluation, with the model's cost names and the specs' names.
    pub fn new(e: &sim::Evaluation, costs: &[String], specs: &[&str]) -> Self {
        EvaluationReport {
            method: match e.method {
                sim::EvalMethod::Lu => EvaluationMethod::Lu,
                _ => EvaluationMethod::Iterative,
            },
            costs: keyed(costs, &e.costs, |&v| v),
            specs: keyed(specs.iter().copied(), &e.reach_probabilities, |&p| SpecValue { probability: finite(p) }),
            absorption_probability: e.absorption_probability,
            error_bounds: ErrorBoundsReport {
                costs: keyed(costs, &e.error_bounds.costs, |&v| v),
                specs: keyed(specs.iter().copied(), &e.error_bounds.reach_probabilities, |&v| v),
            },
        }
    }
}

impl ExperimentReport {
    /// What `task` asks.
    pub fn new(task: &Task) -> Self {
        ExperimentReport {
            file: task.file().map(|f| f.display().to_string()),
            file_hash: task.file_hash().map(String::from),
            objective: ObjectiveReport { cost: task.objective_name().to_string(), sense: task.sense().into() },
            specs: task
                .specs()
                .iter()
                .map(|s| SpecReport {
                    name: s.name().to_string(),
                    syntax: s.form().into(),
                    text: s.form().text().into(),
                    min_probability: s.min_probability(),
                    within: s.within().map(|i| BudgetReport::new(&task.counters()[i])),
                })
                .collect(),
            bounds: task.bounds().iter().map(|b| BoundReport { cost: b.name.clone(), max: b.bound.max }).collect(),
            prune_mode: task.prune_mode(),
            method: task.solver().method,
        }
    }
}

impl ModelReport {
    /// The size of `m`, from `source`.
    pub fn new(m: &Model, source: SourceKind) -> Self {
        let model = &m.model;
        ModelReport {
            source: source.into(),
            file: (source != SourceKind::Given).then(|| m.file.clone()),
            states: model.num_states() as u64,
            choices: model.num_choices() as u64,
            transitions: model.num_transitions() as u64,
            costs: model.cost_names().to_vec(),
            symbols: model.labels().symbols().len() as u64,
            grid: m.layout.as_ref().map(|l| [l.nrows() as u64, l.ncols() as u64]),
        }
    }
}

impl AutomatonReport {
    /// Per spec of `task`: its DFA.
    pub fn of(task: &Task) -> BTreeMap<String, AutomatonReport> {
        task.specs()
            .iter()
            .map(|s| {
                let d = s.dfa();
                let report = AutomatonReport {
                    states: d.num_states() as u64,
                    accepting: d.accepting().iter().filter(|&&a| a).count() as u64,
                    has_dead_state: d.dead().is_some(),
                    syntactically_cosafe: s.syntactically_cosafe(),
                };
                (s.name().to_string(), report)
            })
            .collect()
    }
}

impl ProductReport {
    /// The full and the built product's sizes.
    pub fn new(product: &product::Product) -> Self {
        let full = product.full_size();
        ProductReport {
            states_full: full.states,
            choices_full: full.choices,
            states_built: product.model().num_states() as u64,
            choices_built: product.model().num_choices() as u64,
            transitions_built: product.model().num_transitions() as u64,
        }
    }
}

impl PruneReport {
    /// What pruning with `mode` kept of `product`.
    pub fn new(product: &product::Product, pruned: &prune::Pruned, mode: PruneMode) -> Self {
        let stats = pruned.stats;
        PruneReport {
            mode,
            variables_unpruned: product.full_size().choices,
            variables_reachable: (mode != PruneMode::None).then_some(stats.variables_before as u64),
            variables_pruned: stats.variables_after as u64,
            states_pruned: stats.states_after as u64,
            transient_states_pruned: stats.transient_after as u64,
            rounds: stats.rounds as u64,
        }
    }
}

impl DiagnosisReport {
    /// The diagnosis `d` of a solve of `task`, with the model's cost names.
    pub fn new(d: &lp_solver::Diagnosis, task: &Task, costs: &[String]) -> Self {
        let spec_names = spec_names(task);
        DiagnosisReport {
            kind: match d.kind {
                lp_solver::DiagnosisKind::Infeasible => DiagnosisKind::Infeasible,
                lp_solver::DiagnosisKind::Unbounded => DiagnosisKind::Unbounded,
                lp_solver::DiagnosisKind::NotSolved => DiagnosisKind::NotSolved,
            },
            violations: d
                .violations
                .iter()
                .map(|v| {
                    let (constraint, name) = match v.constraint {
                        Constraint::Flow => (ConstraintKind::Flow, None),
                        Constraint::Bound(i) => (ConstraintKind::Bound, task.bounds().get(i).map(|b| b.name.clone())),
                        Constraint::Reach(j) => {
                            (ConstraintKind::Spec, task.specs().get(j).map(|s| s.name().to_string()))
                        }
                    };
                    ViolationReport { constraint, name, required: finite(v.required), best: finite(v.best) }
                })
                .collect(),
            min_costs: d
                .min_costs
                .iter()
                .filter(|(_, v)| v.is_finite())
                .map(|(c, v)| (costs[c.as_usize()].clone(), *v))
                .collect(),
            max_spec_probabilities: keyed(spec_names.iter().copied(), &d.max_reach_probability, |p| p.and_then(finite)),
            message: d.message.clone(),
        }
    }
}

impl DecompositionReport {
    /// The decomposition's counters of `stats`; `None` for the LP method.
    pub fn new(stats: &MethodStats) -> Option<Self> {
        match *stats {
            MethodStats::Decomposition { columns, sweeps, profile, .. } => Some(DecompositionReport {
                columns: columns as u64,
                sweeps: sweeps as u64,
                profile: ProfileReport {
                    seeds: profile.seeds.into(),
                    pricing: profile.pricing.into(),
                    columns: profile.columns.into(),
                    mixture: profile.mixture.into(),
                },
            }),
            MethodStats::Lp { .. } => None,
        }
    }
}

impl SolutionReport {
    /// The solver's answer `sol` to `task` after `attempts` (the kept one marked), with the model's cost
    /// names.
    pub fn new(sol: &LpSolution, task: &Task, costs: &[String], attempts: &[Attempt]) -> Self {
        let spec_names = spec_names(task);
        let bound_names: Vec<&str> = task.bounds().iter().map(|b| b.name.as_str()).collect();
        SolutionReport {
            status: sol.status.into(),
            method: match sol.method() {
                lp_solver::Method::Decomposition => Method::Decomposition,
                _ => Method::Lp,
            },
            objective: finite(sol.objective),
            lower_bound: finite(sol.lower_bound),
            upper_bound: finite(sol.upper_bound),
            costs: keyed(costs, &sol.costs, |&v| finite(v)),
            specs: keyed(spec_names.iter().copied(), &sol.reach_probabilities, |&p| SpecValue {
                probability: finite(p),
            }),
            duals: Duals {
                bounds: keyed(bound_names.iter().copied(), &sol.bound_duals, |&v| finite(v)),
                specs: keyed(spec_names.iter().copied(), &sol.reach_duals, |&v| finite(v)),
            },
            variables: sol.num_variables as u64,
            constraints: sol.num_constraints as u64,
            iterations: u64::from(sol.stats.iterations()),
            decomposition: DecompositionReport::new(&sol.stats),
            solve_seconds: sol.solve_seconds,
            randomized_states: sol.policy.as_ref().map(|p| p.num_randomized() as u64),
            fallback_states: sol.fallback_states as u64,
            diagnosis: sol.diagnosis.as_ref().map(|d| DiagnosisReport::new(d, task, costs)),
            attempts: attempts.iter().map(AttemptReport::new).collect(),
        }
    }
}

impl MixtureReport {
    /// The decomposition's mixture in `sol`, checked against the exact evaluation `e` of its policy; `None`
    /// without plans' values (the LP method).
    pub fn new(sol: &LpSolution, e: &sim::Evaluation, costs: &[String], specs: &[&str]) -> Option<Self> {
        let plan_values = &sol.plan_values;
        if plan_values.is_empty() {
            return None;
        }
        let weights: Vec<f64> = sol.plans.iter().map(|(w, _)| *w).collect();
        let weighted = |f: &dyn Fn(&lp_solver::PlanValues) -> f64| -> f64 {
            weights.iter().zip(plan_values).map(|(w, p)| w * f(p)).sum()
        };
        let mix_costs: Vec<f64> = (0..costs.len()).map(|k| weighted(&|p| p.costs[k])).collect();
        let mix_specs: Vec<f64> = (0..specs.len()).map(|j| weighted(&|p| p.reach_probabilities[j])).collect();
        let max_difference = mix_costs
            .iter()
            .zip(&e.costs)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
            .chain(mix_specs.iter().zip(&e.reach_probabilities).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        Some(MixtureReport {
            plans: weights
                .iter()
                .zip(plan_values)
                .map(|(&weight, p)| PlanReport {
                    weight,
                    costs: keyed(costs, &p.costs, |&v| v),
                    specs: keyed(specs.iter().copied(), &p.reach_probabilities, |&v| SpecValue {
                        probability: finite(v),
                    }),
                })
                .collect(),
            costs: keyed(costs, &mix_costs, |&v| v),
            specs: keyed(specs.iter().copied(), &mix_specs, |&v| SpecValue { probability: finite(v) }),
            max_difference,
        })
    }
}

impl CertificateReport {
    /// The certificate `c` of a plan of `task`.
    pub fn new(c: &Certificate, task: &Task) -> Self {
        let bound_names: Vec<&str> = task.bounds().iter().map(|b| b.name.as_str()).collect();
        CertificateReport {
            lower_bound: c.lower_bound,
            upper_bound: c.upper_bound,
            objective: c.objective,
            evaluation_error: c.evaluation_error,
            gap: c.gap,
            bound_violations: keyed(bound_names.iter().copied(), &c.bound_violations, |&v| v),
            spec_violations: keyed(spec_names(task).iter().copied(), &c.spec_violations, |&v| v),
            chance_violations: keyed(task.chance().iter().map(|c| c.name.as_str()), &c.chance_violations, |&v| v),
            tolerance: c.tolerance,
            certified: c.certified,
        }
    }
}

impl SimulationReport {
    /// The simulation `s` of a plan of `task` (seed `seed`), with the model's cost names.
    pub fn new(s: &sim::SimResult, task: &Task, costs: &[String]) -> Self {
        let two = s.trajectories >= 2;
        let mean = |m: &sim::Summary| MeanReport {
            mean: m.mean,
            std_dev: finite(m.std_dev).filter(|_| two),
            ci95: (two && m.ci95.iter().all(|v| v.is_finite())).then_some(m.ci95),
        };
        SimulationReport {
            trajectories: s.trajectories as u64,
            seed: task.simulation().seed,
            goal_reached: s.goal_reached as u64,
            truncated: s.truncated as u64,
            off_policy: s.off_policy as u64,
            costs: keyed(costs, &s.costs, mean),
            specs: spec_names(task)
                .iter()
                .zip(s.satisfied.iter().zip(&s.satisfaction))
                .map(|(n, (&k, p))| {
                    (n.to_string(), SatisfactionReport { satisfied: k as u64, probability: p.p, ci95: p.ci95 })
                })
                .collect(),
            steps: mean(&s.steps),
            steps_per_second: s.steps_per_second,
            paths: s.paths.iter().map(|p| p.iter().map(|x| x.as_usize() as u64).collect()).collect(),
        }
    }
}

impl BudgetReport {
    /// The report of counter `c`.
    pub fn new(c: &crate::task::TaskCounter) -> Self {
        BudgetReport {
            cost: c.cost_name.clone(),
            budget: c.budget,
            resolution: c.resolution,
            budget_units: u64::from(c.budget_units),
            rounded_choices: c.rounded_choices as u64,
        }
    }
}

impl ChanceReport {
    /// The chance bounds of `plan`, by name.
    pub fn of(plan: &Plan) -> BTreeMap<String, ChanceReport> {
        let task = &plan.task;
        let k = task.specs().len();
        let sol = &plan.solution;
        task.chance()
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let t = task.chance_target(i);
                let r = ChanceReport {
                    budget: BudgetReport::new(&task.counters()[c.counter]),
                    min_probability: c.min_probability,
                    lp: sol.reach_probabilities.get(k + i).copied().and_then(finite),
                    dual: sol.reach_duals.get(k + i).copied().and_then(finite),
                    exact: plan.evaluation.as_ref().map(|e| e.reach_probabilities[t]),
                    error_bound: plan.evaluation.as_ref().map(|e| e.error_bounds.reach_probabilities[t]),
                    violation: plan.certificate.as_ref().map(|cert| cert.chance_violations[i]),
                    simulated: plan.simulation.as_ref().map(|s| SatisfactionReport {
                        satisfied: s.satisfied[t] as u64,
                        probability: s.satisfaction[t].p,
                        ci95: s.satisfaction[t].ci95,
                    }),
                };
                (c.name.clone(), r)
            })
            .collect()
    }
}

fn spec_names(task: &Task) -> Vec<&str> {
    task.specs().iter().map(|s| s.name()).collect()
}

impl Plan {
    /// The report of this plan (memory is read from the running process).
    pub fn report(&self) -> Report {
        let task = &self.task;
        let costs = self.model.model.cost_names();
        let evaluation = self.evaluation.as_ref();
        Report {
            schema_version: SCHEMA_VERSION,
            planner: PlannerInfo { version: env!("CARGO_PKG_VERSION").to_string() },
            outcome: self.outcome(),
            experiment: ExperimentReport::new(task),
            model: ModelReport::new(&self.model, task.source()),
            automata: AutomatonReport::of(task),
            product: ProductReport::new(&self.product),
            prune: PruneReport::new(&self.product, &self.pruned, task.prune_mode()),
            lp: SolutionReport::new(&self.solution, task, costs, &self.attempts),
            evaluation: evaluation.map(|e| EvaluationReport::new(e, costs, &spec_names(task))),
            certificate: self.certificate.as_ref().map(|c| CertificateReport::new(c, task)),
            mixture: evaluation.and_then(|e| MixtureReport::new(&self.solution, e, costs, &spec_names(task))),
            simulation: self.simulation.as_ref().map(|s| SimulationReport::new(s, task, costs)),
            chance: ChanceReport::of(self),
            tails: self.tails.iter().cloned().collect(),
            rounding: self.rounding.as_ref().map(|r| RoundingReport {
                status: r.status.into(),
                rounded_down_objective: r.rounded_down_objective,
                bound: r.bound,
                gap: r.gap,
            }),
            memory: MemoryReport { peak_rss_mb: peak_rss_mb() },
            timings: self.timings,
        }
    }
}
