//! The planning problem resolved against its model: the one value that every stage, the certificate, the
//! trade-off session, the sweep and the Python bindings take.
//!
//! An [`Experiment`] is the input as written: names, strings, settings. [`Experiment::resolve`] checks it
//! against the loaded [`Model`] once and gives a [`Task`]: the objective and the bounds as the model's
//! [`CostId`]s, every spec with its DFA over the model's alphabet, the settings. A rule about the problem
//! lives here once: what a probability bound of 1 means ([`TaskSpec::is_sure`], [`Task::problem`]) and how a
//! right-hand side moves ([`Task::set`]).

use std::path::PathBuf;

use automaton::{Dfa, SpecSyntax};
use lcmdp::{ChoiceId, CostId, StateId};
use lp_solver::{CostBound, LpProblem, ReachBound, Sense};
use product::{BudgetCounter, Product};

use crate::experiment::{
    FigureSettings, ModelSource, Objective, PruneMode, SimulationSettings, SolverSettings, SpecForm, Within,
};
use crate::parameter::{Names, Parameter, Slot};
use crate::{Error, Experiment, Model};

/// Where the model came from, as report.json's `model.source` says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceKind {
    /// A DRN file.
    Drn,
    /// A terrain map.
    Terrain,
    /// A model built in code.
    Given,
}

/// A cost bound of a task: `E[cost] <= max`, with the cost's name.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskBound {
    /// The cost's name (the key of every per-bound map of the report).
    pub name: String,
    /// The cost and its bound.
    pub bound: CostBound,
}

/// A budget counter of a task: the total of one cost, counted in units of a resolution, up to a budget; one
/// memory component of the product ([`product::BudgetCounter`]). Chance bounds and specs with the same cost,
/// budget and resolution share one.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskCounter {
    /// The cost's name.
    pub cost_name: String,
    /// The cost.
    pub cost: CostId,
    /// The budget as written.
    pub budget: f64,
    /// The unit it is counted in (1 unless the experiment gives one).
    pub resolution: f64,
    /// The budget in units: `floor(budget / resolution)`.
    pub budget_units: u32,
    /// Per model choice, its cost in units: exact where the cost is a multiple of the resolution, else rounded
    /// up (conservative).
    pub units: Vec<u32>,
    /// Choices whose cost was rounded up (0: the counter is exact).
    pub rounded_choices: usize,
    /// Per model choice, its cost in units rounded down (equal to `units` where exact): the counter of the
    /// relaxation whose optimum bounds what the rounding up costs ([`Task::rounded_down`]).
    pub units_down: Vec<u32>,
}

impl TaskCounter {
    /// The product's counter.
    pub fn counter(&self) -> BudgetCounter {
        BudgetCounter::new(self.units.clone(), self.budget_units)
    }
}

/// A chance bound of a task: `P(total cost <= budget) >= min_probability`, through its counter.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskChance {
    /// Its name (the key of the report's `chance` maps).
    pub name: String,
    /// Which of [`Task::counters`] counts its cost.
    pub counter: usize,
    /// The probability bound; 1 asks for the budget to hold surely (as a sure spec, [`TaskSpec::is_sure`]).
    pub min_probability: f64,
}

impl TaskChance {
    /// Whether the budget must hold surely (`min_probability = 1`), decided on the product's graph as for a
    /// sure spec ([`TaskSpec::is_sure`]).
    pub fn is_sure(&self) -> bool {
        self.min_probability >= 1.0
    }
}

/// A spec of a task: its formula, its DFA over the model's alphabet and its probability bound.
#[derive(Debug, Clone)]
pub struct TaskSpec {
    name: String,
    form: SpecForm,
    dfa: Dfa,
    min_probability: f64,
    cosafe: Option<bool>,
    within: Option<usize>,
}

impl TaskSpec {
    /// Its name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The formula as written.
    pub fn form(&self) -> &SpecForm {
        &self.form
    }

    /// Its complete minimal DFA over the model's alphabet (DFA letter `y` is model symbol `y`).
    pub fn dfa(&self) -> &Dfa {
        &self.dfa
    }

    /// It must hold with at least this probability.
    pub fn min_probability(&self) -> f64 {
        self.min_probability
    }

    /// The counter ([`Task::counters`]) whose budget the spec must hold within, if any.
    pub fn within(&self) -> Option<usize> {
        self.within
    }

    /// For an LTL spec, whether the formula is syntactically co-safe; `None` for regex and language specs.
    pub fn syntactically_cosafe(&self) -> Option<bool> {
        self.cosafe
    }

    /// Whether the spec must hold surely (`min_probability = 1`): a property of the product's graph, met
    /// exactly by the policies that use only the choices of the almost-sure part of the product (`Prob1E` of
    /// its accepting states), not a bound the LP can hold (it would leave an interior point no interior).
    pub fn is_sure(&self) -> bool {
        self.min_probability >= 1.0
    }
}

/// The problem of an experiment resolved against its model (see the module docs).
#[derive(Debug, Clone)]
pub struct Task {
    file: Option<PathBuf>,
    file_hash: Option<String>,
    source: SourceKind,
    objective: CostId,
    objective_name: String,
    sense: Sense,
    bounds: Vec<TaskBound>,
    specs: Vec<TaskSpec>,
    chance: Vec<TaskChance>,
    counters: Vec<TaskCounter>,
    prune: PruneMode,
    solver: SolverSettings,
    simulation: SimulationSettings,
    figures: FigureSettings,
}

impl Experiment {
    /// Resolves this experiment against `model`: checks it ([`Experiment::check`]), finds the objective's and
    /// the bounds' costs, builds each spec's DFA over the model's alphabet.
    ///
    /// # Errors
    /// [`Error::Field`] for a cost the model does not have; [`Error::Spec`] for a spec that does not parse or
    /// names a letter or proposition no state carries; [`Error::Letters`] when a regex or language spec meets a
    /// model whose states do not carry one region letter each.
    pub fn resolve(&self, model: &Model) -> Result<Task, Error> {
        self.check()?;
        let m = &model.model;
        let cost_id = |field: &str, name: &str| -> Result<CostId, Error> {
            m.cost_id(name).ok_or_else(|| Error::Field {
                file: self.file_name(),
                field: field.to_string(),
                message: format!(
                    "no cost named '{name}' in {} (its reward models: {})",
                    model.file,
                    if m.cost_names().is_empty() { "none".to_string() } else { m.cost_names().join(", ") }
                ),
            })
        };
        let objective = cost_id("objective", self.objective.cost())?;
        let bounds = self
            .bounds
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let cost = cost_id(&format!("bound[{i}].cost"), &b.cost)?;
                Ok(TaskBound { name: b.cost.clone(), bound: CostBound { cost, max: b.max } })
            })
            .collect::<Result<_, Error>>()?;
        let dfas = build_automata(self, model)?;
        let mut counters: Vec<TaskCounter> = Vec::new();
        let mut counter_of = |w: &Within, at: &str| -> Result<usize, Error> {
            let c = resolve_counter(self, model, w, at, cost_id(&format!("{at}.cost"), &w.cost)?)?;
            Ok(
                match counters
                    .iter()
                    .position(|o| o.cost == c.cost && o.budget_units == c.budget_units && o.resolution == c.resolution)
                {
                    Some(i) => i,
                    None => {
                        counters.push(c);
                        counters.len() - 1
                    }
                },
            )
        };
        let many = self.specs.len() > 1;
        let mut within = Vec::with_capacity(self.specs.len());
        for (i, s) in self.specs.iter().enumerate() {
            let at = if many { format!("spec[{i}].within") } else { "spec.within".to_string() };
            within.push(s.within.as_ref().map(|w| counter_of(w, &at)).transpose()?);
        }
        let chance = self
            .chance
            .iter()
            .enumerate()
            .map(|(i, c)| {
                Ok(TaskChance {
                    name: c.name.clone(),
                    counter: counter_of(&c.budget, &format!("chance[{i}]"))?,
                    min_probability: c.min_probability,
                })
            })
            .collect::<Result<Vec<_>, Error>>()?;
        let specs = self
            .specs
            .iter()
            .zip(dfas)
            .zip(within)
            .map(|((s, dfa), within)| TaskSpec {
                name: s.name.clone(),
                form: s.form.clone(),
                dfa,
                min_probability: s.min_probability,
                cosafe: match &s.form {
                    SpecForm::Ltl(t) => automaton::ltl::Ltl::parse(t).ok().map(|l| l.is_syntactically_cosafe()),
                    _ => None,
                },
                within,
            })
            .collect();
        Ok(Task {
            file: self.file.clone(),
            file_hash: self.file_hash.clone(),
            source: match &self.model {
                ModelSource::Drn { .. } => SourceKind::Drn,
                ModelSource::Terrain(_) => SourceKind::Terrain,
                ModelSource::Given(_) => SourceKind::Given,
            },
            objective,
            objective_name: self.objective.cost().to_string(),
            sense: self.objective.sense(),
            bounds,
            specs,
            chance,
            counters,
            prune: self.prune,
            solver: self.solver.clone(),
            simulation: self.simulation.clone(),
            figures: self.figures.clone(),
        })
    }
}

impl Task {
    /// The experiment file (`None` for an experiment built in code).
    pub fn file(&self) -> Option<&std::path::Path> {
        self.file.as_deref()
    }

    /// [`crate::experiment::content_hash`] of the experiment file's text (`None` without a file).
    pub fn file_hash(&self) -> Option<&str> {
        self.file_hash.as_deref()
    }

    /// The file name for messages: the experiment file, or `<experiment>`.
    pub fn file_name(&self) -> String {
        self.file.as_ref().map_or_else(|| "<experiment>".to_string(), |f| f.display().to_string())
    }

    /// Where the model came from.
    pub fn source(&self) -> SourceKind {
        self.source
    }

    /// The objective's cost.
    pub fn objective(&self) -> CostId {
        self.objective
    }

    /// The objective's cost name.
    pub fn objective_name(&self) -> &str {
        &self.objective_name
    }

    /// Minimise or maximise.
    pub fn sense(&self) -> Sense {
        self.sense
    }

    /// The objective as the experiment writes it.
    pub fn objective_spec(&self) -> Objective {
        match self.sense {
            Sense::Minimize => Objective::Minimize(self.objective_name.clone()),
            Sense::Maximize => Objective::Maximize(self.objective_name.clone()),
        }
    }

    /// The cost bounds, in the experiment's order (at most one per cost).
    pub fn bounds(&self) -> &[TaskBound] {
        &self.bounds
    }

    /// The specs, in the experiment's order.
    pub fn specs(&self) -> &[TaskSpec] {
        &self.specs
    }

    /// The chance bounds, in the experiment's order.
    pub fn chance(&self) -> &[TaskChance] {
        &self.chance
    }

    /// The budget counters of the product's memory (after the DFAs), in order of first use: specs first.
    pub fn counters(&self) -> &[TaskCounter] {
        &self.counters
    }

    /// The task with every counter's costs rounded down instead of up (`None` when no counter rounds): its
    /// chance bounds and specs within a budget are looser than the true ones (a total rounded down is at most
    /// the true total), so its optimum bounds the true optimum from the other side than this task's, and the
    /// difference of the two bounds what the rounding costs.
    pub fn rounded_down(&self) -> Option<Task> {
        if self.counters.iter().all(|c| c.rounded_choices == 0) {
            return None;
        }
        let mut down = self.clone();
        for c in &mut down.counters {
            c.units = c.units_down.clone();
            c.rounded_choices = 0;
        }
        Some(down)
    }

    /// The index of chance bound `i`'s probability in an evaluation's `reach_probabilities` (which lists the
    /// specs, then the counters: [`Product::targets`]).
    pub fn chance_target(&self, i: usize) -> usize {
        self.specs.len() + self.chance[i].counter
    }

    /// The specs' DFAs, in order.
    pub fn automata(&self) -> impl Iterator<Item = &Dfa> {
        self.specs.iter().map(|s| &s.dfa)
    }

    /// The targets that must be reached surely, as indices into [`Product::targets`] (the specs' accepting
    /// states, then the counters' states within budget), increasing: the sure specs ([`TaskSpec::is_sure`]),
    /// then the counters of the sure chance bounds ([`TaskChance::is_sure`]).
    pub fn sure(&self) -> Vec<usize> {
        let n = self.specs.len();
        let mut sure: Vec<usize> = (0..n).filter(|&j| self.specs[j].is_sure()).collect();
        let mut counters: Vec<usize> = self.chance.iter().filter(|c| c.is_sure()).map(|c| n + c.counter).collect();
        counters.sort_unstable();
        counters.dedup();
        sure.extend(counters);
        sure
    }

    /// `[prune] mode`.
    pub fn prune_mode(&self) -> PruneMode {
        self.prune
    }

    /// `[solver]`.
    pub fn solver(&self) -> &SolverSettings {
        &self.solver
    }

    /// `[simulation]`.
    pub fn simulation(&self) -> &SimulationSettings {
        &self.simulation
    }

    /// `[figures]`.
    pub fn figures(&self) -> &FigureSettings {
        &self.figures
    }

    /// Runs `f` with the names a [`Parameter`] of this task resolves against.
    pub fn with_names<T>(&self, f: impl FnOnce(Names<'_>) -> T) -> T {
        let bounds: Vec<&str> = self.bounds.iter().map(|b| b.name.as_str()).collect();
        let specs: Vec<&str> = self.specs.iter().map(|s| s.name.as_str()).collect();
        let chance: Vec<&str> = self.chance.iter().map(|c| c.name.as_str()).collect();
        f(Names { bounds: &bounds, specs: &specs, chance: &chance })
    }

    /// Which bound or spec `p` is.
    ///
    /// # Errors
    /// A one-line message naming what there is instead.
    pub fn slot(&self, p: &Parameter) -> Result<Slot, String> {
        self.with_names(|names| p.resolve(names))
    }

    /// The value of a right-hand side.
    ///
    /// # Panics
    /// If `slot` is not one of this task's (slots come from [`Task::slot`]).
    pub fn value(&self, slot: Slot) -> f64 {
        match slot {
            Slot::Bound(i) => self.bounds[i].bound.max,
            Slot::Spec(j) => self.specs[j].min_probability,
            Slot::Chance(k) => self.chance[k].min_probability,
            Slot::ChanceBudget(k) => self.counters[self.chance[k].counter].budget,
        }
    }

    /// Moves the right-hand side `p` to `x`: a budget to any finite number, a probability bound within
    /// `[0, 1]`. A chance bound's budget is the product's (its counter): move it on the experiment
    /// ([`Experiment::set_value`](crate::Experiment::set_value)) and resolve the task again.
    ///
    /// # Errors
    /// [`Error::Field`] naming the parameter: it is not one of the task's, `x` is outside its domain, or it is a
    /// chance bound's budget.
    pub fn set(&mut self, p: &Parameter, x: f64) -> Result<(), Error> {
        let field = |message: String| Error::Field { file: self.file_name(), field: p.key(), message };
        let slot = self.slot(p).map_err(field)?;
        if let Slot::ChanceBudget(_) = slot {
            return Err(field(
                "a chance bound's budget is part of the product (its counter): set it on the experiment and \
                 resolve the task again"
                    .into(),
            ));
        }
        let (lo, hi) = p.domain();
        if !(x.is_finite() && x >= lo && x <= hi) {
            return Err(field(format!("{x} is outside [{lo}, {hi}]")));
        }
        self.set_slot(slot, x);
        Ok(())
    }

    /// Moves the right-hand side `slot` to `x`, unchecked (the trade-off session's inner loop; `x` is in the
    /// slot's domain there).
    /// A chance bound's budget is the product's: the trade-off session builds a product per budget and never
    /// moves one here.
    pub(crate) fn set_slot(&mut self, slot: Slot, x: f64) {
        match slot {
            Slot::Bound(i) => self.bounds[i].bound.max = x,
            Slot::Spec(j) => self.specs[j].min_probability = x,
            Slot::Chance(k) => self.chance[k].min_probability = x,
            Slot::ChanceBudget(_) => debug_assert!(false, "a chance budget is moved on the experiment"),
        }
    }

    /// The task with every sure spec and chance bound asked at probability 0 (what the trade-off session prunes
    /// for before it restricts each set of sure targets on its own).
    pub(crate) fn without_sure(&self) -> Task {
        let mut t = self.clone();
        t.specs.iter_mut().filter(|s| s.is_sure()).for_each(|s| s.min_probability = 0.0);
        t.chance.iter_mut().filter(|c| c.is_sure()).for_each(|c| c.min_probability = 0.0);
        t
    }

    /// The occupation-measure LP of this task over `product`, keeping the choices of `keep` (all with `None`):
    /// objective, cost bounds, one probability bound per spec. A sure spec whose accepting states every kept
    /// choice ends in (as after [`crate::Pipeline::prune`], which restricts the product to the almost-sure part)
    /// gets no LP bound: every occupation measure over `keep` meets it, and a bound that every feasible point
    /// meets with equality leaves an interior-point method no interior and the decomposition's master no slack.
    /// Its dual is then 0. A sure spec that keeps its bound here is out of reach of every policy
    /// ([`crate::Pipeline::solve`] says so without a solve).
    pub fn problem<'p>(&self, product: &'p Product, keep: Option<&'p [bool]>) -> LpProblem<'p> {
        LpProblem {
            model: product.model(),
            keep_choice: keep,
            objective: self.objective,
            sense: self.sense,
            bounds: self.bounds.iter().map(|b| b.bound).collect(),
            reach: self
                .specs
                .iter()
                .enumerate()
                .map(|(j, s)| ReachBound {
                    name: s.name.clone(),
                    target: product.accepting(j),
                    min_probability: match keep {
                        Some(keep) if s.is_sure() && surely_reached(product, product.accepting(j), keep) => 0.0,
                        _ => s.min_probability,
                    },
                })
                .chain(self.chance.iter().map(|c| ReachBound {
                    name: c.name.clone(),
                    target: product.within(c.counter),
                    min_probability: match keep {
                        Some(keep) if c.is_sure() && surely_reached(product, product.within(c.counter), keep) => 0.0,
                        _ => c.min_probability,
                    },
                }))
                .collect(),
        }
    }
}

/// The counter of budget `w` (field `at`) on cost `cost`: the cost of every model choice in units of the
/// resolution, exact where it is a multiple of it (within 1e-9 relative), else rounded up, which needs a
/// declared resolution.
fn resolve_counter(exp: &Experiment, model: &Model, w: &Within, at: &str, cost: CostId) -> Result<TaskCounter, Error> {
    let m = &model.model;
    let r = w.resolution.unwrap_or(1.0);
    let budget_units = (w.budget / r * (1.0 + 1e-12)).floor();
    let budget_units = budget_units as u32;
    let cap = budget_units.saturating_add(1);
    let mut rounded_choices = 0;
    let mut units = Vec::with_capacity(m.num_choices());
    let mut units_down = Vec::with_capacity(m.num_choices());
    for s in m.states() {
        for c in m.choices(s) {
            let v = m.cost(c, cost);
            let x = v / r;
            let near = x.round();
            let exact = (x - near).abs() <= 1e-9 * near.abs().max(1.0);
            let u = if exact {
                near
            } else if w.resolution.is_none() {
                return Err(Error::Field {
                    file: exp.file_name(),
                    field: format!("{at}.cost"),
                    message: format!(
                        "cost '{}' is not integer-valued (it is {v} on action '{}' of state {}); give `resolution = R`: \
                         each step's cost is then counted as the next multiple of R (rounded up, so the guarantee \
                         holds)",
                        w.cost,
                        m.action_name(c),
                        s.as_usize()
                    ),
                });
            } else {
                rounded_choices += 1;
                x.ceil()
            };
            let down = if exact { near } else { x.floor() };
            let to_units = |u: f64| if u >= f64::from(cap) { cap } else { u.max(0.0) as u32 };
            units.push(to_units(u));
            units_down.push(to_units(down));
        }
    }
    Ok(TaskCounter {
        cost_name: w.cost.clone(),
        cost,
        budget: w.budget,
        resolution: r,
        budget_units,
        units,
        rounded_choices,
        units_down,
    })
}

/// The first spec of `problem` asked surely that its LP still bounds: its accepting states are out of reach
/// of every policy with probability 1 (see [`Task::problem`]).
pub(crate) fn sure_out_of_reach(problem: &LpProblem<'_>) -> Option<usize> {
    problem.reach.iter().position(|r| r.min_probability >= 1.0)
}

/// Whether every occupation measure over the kept choices ends in a state of `acc` (a spec's accepting states,
/// a counter's states within budget): no kept choice moves to a goal state outside it, and every initial state
/// is either a goal in it or has a kept choice.
fn surely_reached(product: &Product, acc: &[bool], keep: &[bool]) -> bool {
    let pm = product.model();
    let bad = |t: usize| pm.is_goal(StateId::new(t)) && !acc[t];
    let initial_ok =
        pm.initial().iter().all(|&(s, _)| (pm.is_goal(s) && acc[s.as_usize()]) || pm.choice_range(s).any(|c| keep[c]));
    initial_ok
        && (0..pm.num_choices()).filter(|&c| keep[c]).all(|c| {
            let (ts, ps) = pm.successors(ChoiceId::new(c));
            ts.iter().zip(ps).all(|(&t, &p)| p == 0.0 || !bad(t as usize))
        })
}

/// A letter the spec names that a terrain experiment's regions give, but no cell of the resampled grid carries:
/// says why (a region smaller than a cell at this size, or one a later rectangle covers).
fn vanished(exp: &Experiment, m: &Model, e: automaton::Error) -> automaton::Error {
    let (ModelSource::Terrain(t), Some(layout)) = (&exp.model, &m.layout) else { return e };
    match e {
        automaton::Error::UnknownLetter { letter, letters, hint }
            if hint.is_empty() && t.region.iter().any(|r| r.letter == letter) =>
        {
            let hint = format!(
                "; the regions give letter {letter:?}, but no cell of the {} x {} grid has it: at this size its \
                 rectangles are covered by later ones or are smaller than a cell (use a larger terrain.size or \
                 --size)",
                layout.nrows(),
                layout.ncols()
            );
            automaton::Error::UnknownLetter { letter, letters, hint }
        }
        e => e,
    }
}

/// The DFA of every spec, over the model's symbols.
fn build_automata(exp: &Experiment, m: &Model) -> Result<Vec<Dfa>, Error> {
    let model = &m.model;
    let many = exp.specs.len() > 1;
    let mut letters: Option<Vec<u8>> = None;
    let mut dfas = Vec::with_capacity(exp.specs.len());
    for (i, spec) in exp.specs.iter().enumerate() {
        let field = if many { format!("spec[{i}]") } else { "spec".into() };
        let err =
            |source| Error::Spec { file: exp.file_name(), field: field.clone(), source: vanished(exp, m, source) };
        let sets = || -> Vec<Vec<String>> {
            model
                .labels()
                .symbols()
                .iter()
                .map(|set| set.iter().map(|p| model.labels().props()[p.as_usize()].clone()).collect())
                .collect()
        };
        let syntax = if matches!(spec.form, SpecForm::Regex(_)) { SpecSyntax::Regex } else { SpecSyntax::Language };
        let dfa = match &spec.form {
            SpecForm::Ltl(text) => Dfa::from_ltl(text, &sets()).map_err(err)?,
            // A spec with `{name}` or `"name"` reads label sets; without, region letters as in the paper.
            SpecForm::Regex(text) | SpecForm::Language(text) if automaton::uses_names(syntax, text) => {
                Dfa::from_named(syntax, text, &sets()).map_err(err)?
            }
            SpecForm::Regex(text) | SpecForm::Language(text) => {
                automaton::check_bare_names(text, model.labels().props()).map_err(err)?;
                if letters.is_none() {
                    letters = Some(
                        model
                            .labels()
                            .region_letters()
                            .map_err(|message| Error::Letters { file: m.file.clone(), message })?,
                    );
                }
                let letters = letters.as_deref().unwrap_or_default();
                if matches!(spec.form, SpecForm::Regex(_)) {
                    Dfa::from_regex(text, letters)
                } else {
                    Dfa::from_language(text, letters)
                }
                .map_err(err)?
            }
        };
        dfas.push(dfa);
    }
    Ok(dfas)
}
