//! `lcmdp._lcmdp`: the native half of the Python package `lcmdp` (the Python half, `python/lcmdp/`, turns
//! numpy, scipy and pandas objects into the plain arguments taken here and the answers back into arrays).
//!
//! Arrays cross the boundary as little-endian bytes with their shape (`numpy.ndarray.tobytes()`), so the module
//! needs no numpy C API and one abi3 build serves every CPython >= 3.8. The model built from arrays goes
//! through [`lcmdp::LcmdpBuilder`]; the checks done here before it (shapes, row sums, probabilities, costs)
//! name the argument and the row, and then say what the DRN reader says for the same fault.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use lcmdp::{ChoiceId, Lcmdp, LcmdpBuilder, StateId};
use planner::controller::{Controller as RustController, Memory};
use planner::{Experiment, ModelSource};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use rand::{Rng, SeedableRng};

create_exception!(
    _lcmdp,
    Error,
    PyValueError,
    "Bad input: a malformed model, experiment or setting. The message is the planner's, naming the argument or field."
);

/// Threads for planning: 0 means rayon's default (one per core).
static NUM_THREADS: AtomicUsize = AtomicUsize::new(0);

fn input_error(message: impl Into<String>) -> PyErr {
    Error::new_err(message.into())
}

fn planner_error(e: planner::Error) -> PyErr {
    if e.is_input() { Error::new_err(e.to_string()) } else { PyRuntimeError::new_err(e.to_string()) }
}

/// An array argument: little-endian bytes and a shape.
type Arr<'py> = (Bound<'py, PyBytes>, Vec<usize>);

fn decode<const N: usize, T>(name: &str, a: &Arr<'_>, f: impl Fn([u8; N]) -> T) -> PyResult<Vec<T>> {
    let bytes = a.0.as_bytes();
    let count: usize = a.1.iter().product();
    if bytes.len() != count * N {
        return Err(PyRuntimeError::new_err(format!(
            "{name}: {} bytes for shape {:?} (internal: the Python layer passes {N}-byte items)",
            bytes.len(),
            a.1
        )));
    }
    Ok(bytes.chunks_exact(N).map(|c| f(c.try_into().unwrap_or([0; N]))).collect())
}

fn f64s(name: &str, a: &Arr<'_>) -> PyResult<Vec<f64>> {
    decode::<8, _>(name, a, f64::from_le_bytes)
}

fn i64s(name: &str, a: &Arr<'_>) -> PyResult<Vec<i64>> {
    decode::<8, _>(name, a, i64::from_le_bytes)
}

fn bools(name: &str, a: &Arr<'_>) -> PyResult<Vec<bool>> {
    decode::<1, _>(name, a, |b| b[0] != 0)
}

/// The plain arrays of a model, as [`model_from_arrays`] receives them.
struct ArrayModel {
    choices_per_state: (Vec<i64>, Vec<usize>),
    indptr: Vec<i64>,
    indices: Vec<i64>,
    data: Vec<f64>,
    shape: (usize, usize),
    costs: (Vec<f64>, Vec<usize>),
    cost_names: Vec<String>,
    labels: Vec<Vec<String>>,
    initial: (Vec<f64>, Vec<usize>),
    goal: (Vec<bool>, Vec<usize>),
    action_names: Option<Vec<String>>,
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// Checks the arrays and builds the model. Errors name the argument (and the row of the transition or cost
/// matrix), then give the DRN reader's text for the same fault.
fn build_model(a: ArrayModel) -> Result<Lcmdp, String> {
    let (cps, cps_shape) = &a.choices_per_state;
    if cps_shape.len() != 1 {
        return Err(format!(
            "choices_per_state: shape {}, expected a 1-d array with one count per state",
            shape_text(cps_shape)
        ));
    }
    let n = cps.len();
    if n == 0 {
        return Err("choices_per_state: expected at least one state".into());
    }
    if n > u32::MAX as usize - 1 {
        return Err(format!("choices_per_state: {n} states do not fit in u32 state ids"));
    }
    let mut first = Vec::with_capacity(n + 1);
    first.push(0usize);
    for (s, &k) in cps.iter().enumerate() {
        if k < 0 {
            return Err(format!("choices_per_state: state {s} has {k} choices, expected a count >= 0"));
        }
        first.push(first[s] + k as usize);
    }
    let m = first[n];
    let state_of_row = |r: usize| first.partition_point(|&f| f <= r) - 1;
    for (what, (v, shape)) in [("goal", (a.goal.0.len(), &a.goal.1)), ("initial", (a.initial.0.len(), &a.initial.1))] {
        if shape.len() != 1 || v != n {
            return Err(format!("{what}: shape {}, expected ({n},) (one entry per state)", shape_text(shape)));
        }
    }
    let goal = &a.goal.0;
    let (rows, cols) = a.shape;
    if rows != m {
        return Err(format!("transitions: {rows} rows, expected {m} (one per choice: the sum of choices_per_state)"));
    }
    if cols != n {
        return Err(format!("transitions: {cols} columns, expected {n} (one per state)"));
    }
    if a.indptr.len() != m + 1 {
        return Err(format!("transitions: indptr has {} entries, expected {}", a.indptr.len(), m + 1));
    }
    if a.indices.len() != a.data.len() {
        return Err(format!(
            "transitions: indices and data differ in length ({} and {} entries)",
            a.indices.len(),
            a.data.len()
        ));
    }
    let nnz = a.data.len();
    if a.indptr[0] != 0 || a.indptr.windows(2).any(|w| w[0] > w[1]) || a.indptr[m] != nnz as i64 {
        return Err(format!(
            "transitions: indptr must start at 0, be non-decreasing and end at the number of entries ({nnz})"
        ));
    }
    let k = a.cost_names.len();
    let (costs, costs_shape) = &a.costs;
    if costs_shape.len() != 2 || costs_shape[0] != m || costs_shape[1] != k {
        return Err(format!(
            "costs: shape {}, expected ({m}, {k}) (one row per choice, one column per cost name)",
            shape_text(costs_shape)
        ));
    }
    for (j, name) in a.cost_names.iter().enumerate() {
        if name.is_empty() || name.chars().any(char::is_whitespace) {
            return Err(format!("cost_names: '{name}' is not a name (non-empty, without whitespace)"));
        }
        if a.cost_names[..j].contains(name) {
            return Err(format!("cost_names: '{name}' is given twice"));
        }
    }
    if a.labels.len() != n {
        return Err(format!("labels: {} label lists, expected {n} (one per state)", a.labels.len()));
    }
    if let Some(names) = &a.action_names
        && names.len() != m
    {
        return Err(format!("action_names: {} names, expected {m} (one per choice)", names.len()));
    }
    let action = |r: usize| -> String {
        match &a.action_names {
            Some(names) => names[r].clone(),
            None => (r - first[state_of_row(r)]).to_string(),
        }
    };
    for s in 0..n {
        if !goal[s] && first[s] == first[s + 1] {
            return Err(format!(
                "choices_per_state: state {s} has no action and is not a goal state (goal[{s}] is False); a trajectory would be stuck there"
            ));
        }
    }
    let mut b = LcmdpBuilder::new(n, &a.cost_names);
    let mut successors = Vec::new();
    for r in 0..m {
        let s = state_of_row(r);
        let (lo, hi) = (a.indptr[r] as usize, a.indptr[r + 1] as usize);
        successors.clear();
        let mut sum = 0.0;
        for (&t, &p) in a.indices[lo..hi].iter().zip(&a.data[lo..hi]) {
            if t < 0 || t as usize >= n {
                return Err(format!(
                    "transitions: row {r} (state {s}, action '{}'): target state {t} is outside the model ({n} states)",
                    action(r)
                ));
            }
            // As in the DRN reader, the rows of goal states (they absorb) are dropped unchecked.
            if !goal[s] && (!p.is_finite() || p < 0.0) {
                return Err(format!(
                    "transitions: row {r}: probability {p} to state {t} of state {s} is not a finite number >= 0"
                ));
            }
            sum += p;
            successors.push((StateId::new(t as usize), p));
        }
        if goal[s] {
            continue;
        }
        if (sum - 1.0).abs() > lcmdp::ROW_SUM_TOLERANCE {
            let what = if successors.is_empty() { " (it has no transitions)" } else { "" };
            return Err(format!(
                "transitions: row {r}: probabilities of action '{}' of state {s} sum to {sum}, expected 1 (tolerance 1e-9){what}",
                action(r)
            ));
        }
        let row_costs: Vec<f64> = (0..k).map(|j| costs[r * k + j]).collect();
        if let Some((j, x)) = row_costs.iter().enumerate().find(|(_, x)| !x.is_finite() || **x < 0.0) {
            return Err(format!(
                "costs: row {r}: reward '{}' of action '{}' of state {s} is {x}, expected a finite number >= 0",
                a.cost_names[j],
                action(r)
            ));
        }
        b.add_choice(StateId::new(s), &action(r), &successors, &row_costs);
    }
    for (s, names) in a.labels.iter().enumerate() {
        for name in names {
            b.add_label(StateId::new(s), name);
        }
    }
    for (s, &g) in goal.iter().enumerate() {
        if g {
            b.set_goal(StateId::new(s));
        }
    }
    let initial: Vec<(StateId, f64)> =
        a.initial.0.iter().enumerate().filter(|(_, p)| **p != 0.0).map(|(s, &p)| (StateId::new(s), p)).collect();
    b.set_initial(&initial);
    b.build().map_err(|e| e.to_string())
}

/// A model: built from arrays ([`model_from_arrays`]) or read from a DRN file ([`Model::from_drn`]).
#[pyclass(frozen, module = "lcmdp._lcmdp")]
struct Model {
    model: Arc<Lcmdp>,
}

#[pymethods]
impl Model {
    /// Reads a model in Storm's DRN format; states labelled `goal_label` are the goal states.
    #[staticmethod]
    #[pyo3(signature = (path, goal_label = "goal"))]
    fn from_drn(path: &str, goal_label: &str) -> PyResult<Model> {
        let options = lcmdp::drn::DrnOptions::with_goal_label(goal_label);
        let model = lcmdp::drn::read_drn(Path::new(path), &options).map_err(|e| input_error(e.to_string()))?;
        Ok(Model { model: Arc::new(model) })
    }

    /// Parses the text of a DRN file (`name` appears in error messages).
    #[staticmethod]
    #[pyo3(signature = (text, goal_label = "goal", name = "<drn>"))]
    fn from_drn_string(text: &str, goal_label: &str, name: &str) -> PyResult<Model> {
        let options = lcmdp::drn::DrnOptions::with_goal_label(goal_label);
        let model = lcmdp::drn::parse_drn(text, name, &options).map_err(|e| input_error(e.to_string()))?;
        Ok(Model { model: Arc::new(model) })
    }

    /// The model in DRN format.
    fn to_drn(&self) -> String {
        lcmdp::drn::to_drn_string(&self.model)
    }

    /// States.
    #[getter]
    fn num_states(&self) -> usize {
        self.model.num_states()
    }

    /// Choices (goal states have none).
    #[getter]
    fn num_choices(&self) -> usize {
        self.model.num_choices()
    }

    /// Transitions (non-zeros of the transition matrix).
    #[getter]
    fn num_transitions(&self) -> usize {
        self.model.num_transitions()
    }

    /// The cost names, in column order.
    #[getter]
    fn cost_names(&self) -> Vec<String> {
        self.model.cost_names().to_vec()
    }

    /// Choices per state (0 for goal states).
    #[getter]
    fn choices_per_state(&self) -> Vec<u32> {
        self.model.row_groups().windows(2).map(|w| w[1] - w[0]).collect()
    }

    /// The action name of every choice.
    #[getter]
    fn action_names(&self) -> Vec<String> {
        (0..self.model.num_choices()).map(|c| self.model.action_name(ChoiceId::new(c)).to_string()).collect()
    }

    /// The label names of every state.
    #[getter]
    fn labels(&self) -> Vec<Vec<String>> {
        let l = self.model.labels();
        (0..self.model.num_states()).map(|s| l.state_props(StateId::new(s)).map(str::to_string).collect()).collect()
    }

    /// The goal mask.
    #[getter]
    fn goal(&self) -> Vec<bool> {
        self.model.goal_mask().to_vec()
    }

    /// The initial distribution as (state, probability) pairs.
    #[getter]
    fn initial(&self) -> Vec<(usize, f64)> {
        self.model.initial().iter().map(|&(s, p)| (s.as_usize(), p)).collect()
    }

    /// The transition matrix as CSR arrays `(indptr, indices, data)`, rows = choices.
    fn transitions(&self) -> (Vec<u64>, Vec<u32>, Vec<f64>) {
        let t = self.model.transitions();
        let indptr = t.symbolic().row_ptr().iter().map(|&x| u64::from(x)).collect();
        (indptr, t.symbolic().col_idx().to_vec(), t.val().to_vec())
    }

    /// The cost matrix, row-major (choices x costs).
    fn costs(&self) -> Vec<f64> {
        let c = self.model.costs();
        let mut out = Vec::with_capacity(c.nrows() * c.ncols());
        for r in 0..c.nrows() {
            for j in 0..c.ncols() {
                out.push(c[(r, j)]);
            }
        }
        out
    }

    fn __repr__(&self) -> String {
        format!(
            "lcmdp.Model({} states, {} choices, {} transitions, costs {:?})",
            self.model.num_states(),
            self.model.num_choices(),
            self.model.num_transitions(),
            self.model.cost_names()
        )
    }
}

/// Builds a model from arrays (see `lcmdp.model_from_arrays` for the Python signature, which prepares these).
#[pyfunction]
#[pyo3(signature = (choices_per_state, indptr, indices, data, shape, costs, cost_names, labels, initial, goal, action_names = None))]
#[allow(clippy::too_many_arguments)]
fn model_from_arrays(
    py: Python<'_>,
    choices_per_state: Arr<'_>,
    indptr: Arr<'_>,
    indices: Arr<'_>,
    data: Arr<'_>,
    shape: (usize, usize),
    costs: Arr<'_>,
    cost_names: Vec<String>,
    labels: Vec<Vec<String>>,
    initial: Arr<'_>,
    goal: Arr<'_>,
    action_names: Option<Vec<String>>,
) -> PyResult<Model> {
    let input = ArrayModel {
        choices_per_state: (i64s("choices_per_state", &choices_per_state)?, choices_per_state.1.clone()),
        indptr: i64s("indptr", &indptr)?,
        indices: i64s("indices", &indices)?,
        data: f64s("data", &data)?,
        shape,
        costs: (f64s("costs", &costs)?, costs.1.clone()),
        cost_names,
        labels,
        initial: (f64s("initial", &initial)?, initial.1.clone()),
        goal: (bools("goal", &goal)?, goal.1.clone()),
        action_names,
    };
    let model = py.allow_threads(|| build_model(input)).map_err(input_error)?;
    Ok(Model { model: Arc::new(model) })
}

/// Plans `exp` with the GIL released, in a pool of [`NUM_THREADS`] threads when set.
fn plan_released(py: Python<'_>, exp: Experiment) -> PyResult<Plan> {
    let threads = NUM_THREADS.load(Ordering::Relaxed);
    let result = py.allow_threads(move || {
        if threads == 0 {
            return Ok(planner::plan(&exp));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map(|pool| pool.install(|| planner::plan(&exp)))
            .map_err(|e| e.to_string())
    });
    let plan = result.map_err(PyRuntimeError::new_err)?.map_err(planner_error)?;
    let model = Arc::new(plan.model.model.clone());
    Ok(Plan { plan, model })
}

/// The experiment of a dict shaped like the experiment file without its model (`spec`, `objective`, `bound`,
/// `prune`, `solver`, `simulation`) over `model`: deserialised straight from the Python objects and checked by
/// the planner, as a file is.
fn experiment_from_dict(config: &Bound<'_, PyAny>, model: Arc<Lcmdp>) -> Result<Experiment, String> {
    if let Ok(table) = config.downcast::<pyo3::types::PyDict>() {
        for key in ["model", "terrain"] {
            if table.contains(key).unwrap_or(false) {
                return Err(format!(
                    "<experiment>: {key}: the model is the first argument of plan(); give no `{key}` table"
                ));
            }
        }
    }
    let mut de = pythonize::Depythonizer::from_object(config);
    let mut exp = Experiment::deserialize_with_model(&mut de, ModelSource::Given(model)).map_err(|e| {
        let text = e.to_string();
        if text.starts_with("<experiment>") { text } else { format!("<experiment>: {text}") }
    })?;
    exp.figures.enabled = false;
    Ok(exp)
}

/// Plans on `model` with the settings of `config` (a dict shaped like the experiment file).
#[pyfunction]
fn plan(py: Python<'_>, model: &Model, config: &Bound<'_, PyAny>) -> PyResult<Plan> {
    let exp = experiment_from_dict(config, model.model.clone()).map_err(input_error)?;
    plan_released(py, exp)
}

/// Loads an experiment file and plans it (the figures, drawn by the command line, are not drawn).
#[pyfunction]
fn run(py: Python<'_>, path: &str) -> PyResult<Plan> {
    let exp = Experiment::load(Path::new(path)).map_err(planner_error)?;
    plan_released(py, exp)
}

/// Sets the number of threads planning uses (0: one per core, rayon's default).
#[pyfunction]
fn set_num_threads(n: usize) {
    NUM_THREADS.store(n, Ordering::Relaxed);
}

/// The number of threads planning uses.
#[pyfunction]
fn get_num_threads() -> usize {
    match NUM_THREADS.load(Ordering::Relaxed) {
        0 => rayon::current_num_threads(),
        n => n,
    }
}

/// The answer of one planning run.
#[pyclass(frozen, module = "lcmdp._lcmdp")]
struct Plan {
    plan: planner::Plan,
    /// The original model, shared with the controllers.
    model: Arc<Lcmdp>,
}

/// The policy as flat columns: one row per (rule, action).
type PolicyColumns = (Vec<u64>, Vec<Vec<u32>>, Vec<String>, Vec<f64>, Vec<bool>, Vec<String>, Vec<String>);

#[pymethods]
impl Plan {
    /// report.json, as JSON text.
    fn report_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.plan.report()).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// Whether the solver proved optimality.
    #[getter]
    fn is_optimal(&self) -> bool {
        self.plan.is_optimal()
    }

    /// policy.json, as JSON text (`None` without an optimal policy).
    fn policy_json(&self) -> PyResult<Option<String>> {
        if !self.plan.is_optimal() {
            return Ok(None);
        }
        let file = self.plan.policy_file().map_err(planner_error)?;
        serde_json::to_string(&file).map(Some).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// The policy as columns `(state, memory, action, probability, fallback, spec_names, memory_names)`, one
    /// row per action of each rule of policy.json (`None` without an optimal policy); the memory is the specs'
    /// DFA states, then the budget counters' values (`memory_names`: the spec names, then the counter names).
    fn policy_columns(&self) -> PyResult<Option<PolicyColumns>> {
        if !self.plan.is_optimal() {
            return Ok(None);
        }
        let file = self.plan.policy_file().map_err(planner_error)?;
        let rows: usize = file.rules.iter().map(|r| r.actions.len()).sum();
        let mut out: PolicyColumns = (
            Vec::with_capacity(rows),
            Vec::with_capacity(rows),
            Vec::with_capacity(rows),
            Vec::with_capacity(rows),
            Vec::with_capacity(rows),
            file.specs.iter().map(|s| s.name.clone()).collect(),
            file.specs.iter().map(|s| s.name.clone()).chain(file.counters.iter().map(|c| c.name.clone())).collect(),
        );
        for r in &file.rules {
            for a in &r.actions {
                out.0.push(r.state);
                out.1.push(r.memory.clone());
                out.2.push(a.action.clone());
                out.3.push(a.probability);
                out.4.push(r.fallback);
            }
        }
        Ok(Some(out))
    }

    /// The optimal policy as a controller over the original model, with its own seeded generator.
    #[pyo3(signature = (seed = 0))]
    fn controller(&self, seed: u64) -> PyResult<Controller> {
        let file = self.plan.policy_file().map_err(planner_error)?;
        let specs = file.specs.iter().map(|s| s.name.clone()).collect();
        let counters = file.counters.iter().map(|c| c.name.clone()).collect();
        let controller = RustController::new(file, &self.model).map_err(planner_error)?;
        Ok(Controller {
            controller,
            model: self.model.clone(),
            rng: rand_pcg::Pcg64Mcg::seed_from_u64(seed),
            state: None,
            memory: None,
            last: None,
            specs,
            counters,
        })
    }

    /// The Markov chain the optimal policy induces on the product (what `lcmdp run --export-induced` writes as
    /// `induced.drn`): one choice per transient state, the costs, the product's labels plus
    /// `accepting_<spec>`, reachable states only. `lcmdp.Error` without an optimal policy.
    fn induced_model(&self) -> PyResult<Model> {
        if !self.plan.is_optimal() {
            return Err(input_error("the plan has no optimal policy, so no induced Markov chain"));
        }
        let chain = self.plan.induced_chain().map_err(planner_error)?;
        Ok(Model { model: Arc::new(chain) })
    }

    /// The spec names, in the plan's order.
    #[getter]
    fn spec_names(&self) -> Vec<String> {
        self.plan.task.specs().iter().map(|s| s.name().to_string()).collect()
    }

    /// Per chance bound: its name and the label of the induced chain's goal states within its budget
    /// (`within_length_le_150`).
    #[getter]
    fn chance_labels(&self) -> Vec<(String, String)> {
        self.plan.task.chance().iter().map(|c| (c.name.clone(), planner::within_label(&c.name))).collect()
    }

    /// The model planned on.
    #[getter]
    fn model(&self) -> Model {
        Model { model: self.model.clone() }
    }
}

/// The plan as a robot runs it: `start`, then `act` and `observe` until `act` returns `None` (at a goal).
#[pyclass(module = "lcmdp._lcmdp")]
struct Controller {
    controller: RustController,
    model: Arc<Lcmdp>,
    rng: rand_pcg::Pcg64Mcg,
    state: Option<StateId>,
    memory: Option<Memory>,
    last: Option<ChoiceId>,
    specs: Vec<String>,
    /// The budget counters' names (`length<=150`), in memory order after the specs.
    counters: Vec<String>,
}

impl Controller {
    fn check_state(&self, state: i64) -> PyResult<StateId> {
        if state < 0 || state as usize >= self.model.num_states() {
            return Err(input_error(format!(
                "state {state} is not a state of the model ({} states)",
                self.model.num_states()
            )));
        }
        Ok(StateId::new(state as usize))
    }

    fn current(&self) -> PyResult<(StateId, &Memory)> {
        match (self.state, &self.memory) {
            (Some(s), Some(m)) => Ok((s, m)),
            _ => Err(PyRuntimeError::new_err("call start() first")),
        }
    }
}

#[pymethods]
impl Controller {
    /// Starts a trajectory in `state` (default: one drawn from the initial distribution); returns the state.
    #[pyo3(signature = (state = None))]
    fn start(&mut self, state: Option<i64>) -> PyResult<usize> {
        let s = match state {
            Some(s) => self.check_state(s)?,
            None => {
                let u: f64 = self.rng.random();
                let initial = self.model.initial();
                let mut acc = 0.0;
                initial
                    .iter()
                    .find(|(_, p)| {
                        acc += p;
                        u < acc
                    })
                    .or(initial.last())
                    .map(|&(s, _)| s)
                    .ok_or_else(|| PyRuntimeError::new_err("the model has no initial state"))?
            }
        };
        self.memory = Some(self.controller.start(s));
        self.state = Some(s);
        self.last = None;
        Ok(s.as_usize())
    }

    /// Draws the action to take in the current state; `None` at a goal state (or where the plan has no rule).
    fn act(&mut self) -> PyResult<Option<String>> {
        let (s, memory) = self.current()?;
        let memory = memory.clone();
        let action = self.controller.act(s, &memory, &mut self.rng).map(|a| (a.name.to_string(), a.choice));
        self.last = action.as_ref().map(|a| a.1);
        Ok(action.map(|a| a.0))
    }

    /// Tells the controller the state the robot entered after the last action `act` drew (advances the memory:
    /// the DFAs by the state's label, the budget counters by the action's units).
    fn observe(&mut self, state: i64) -> PyResult<()> {
        let s = self.check_state(state)?;
        let taken = match self.last {
            Some(c) => c,
            // Without counters the action does not change the memory (the DFAs read labels only).
            None if self.counters.is_empty() => ChoiceId::new(0),
            None => {
                return Err(PyRuntimeError::new_err(
                    "call act() before observe(): the memory's budget counters add the units of the action taken",
                ));
            }
        };
        let memory = self.memory.as_mut().ok_or_else(|| PyRuntimeError::new_err("call start() first"))?;
        self.controller.observe(taken, s, memory);
        self.state = Some(s);
        self.last = None;
        Ok(())
    }

    /// Simulates the last action on the model: draws the next state, observes it, and returns it.
    fn step(&mut self) -> PyResult<usize> {
        let c = self.last.ok_or_else(|| PyRuntimeError::new_err("call act() first (and get an action)"))?;
        let (next, probs) = self.model.successors(c);
        let u: f64 = self.rng.random();
        let mut acc = 0.0;
        let k = probs
            .iter()
            .position(|p| {
                acc += p;
                u < acc
            })
            .unwrap_or(probs.len() - 1);
        let t = next[k] as i64;
        self.observe(t)?;
        Ok(t as usize)
    }

    /// The current state.
    #[getter]
    fn state(&self) -> Option<usize> {
        self.state.map(StateId::as_usize)
    }

    /// The memory: one DFA state per spec, then one value per budget counter (`memory_names`).
    #[getter]
    fn memory(&self) -> Option<Vec<u32>> {
        self.memory.as_ref().map(|m| m.states().to_vec())
    }

    /// Whether the current state is a goal state.
    #[getter]
    fn done(&self) -> bool {
        self.state.is_some_and(|s| self.model.is_goal(s))
    }

    /// Per spec (by name): whether it accepts with the current memory (at a goal: whether it held).
    #[getter]
    fn accepting(&self) -> PyResult<Vec<(String, bool)>> {
        let (_, memory) = self.current()?;
        Ok(self
            .specs
            .iter()
            .enumerate()
            .map(|(j, name)| (name.clone(), self.controller.accepting(memory, j)))
            .collect())
    }

    /// The spec names, in memory order.
    #[getter]
    fn spec_names(&self) -> Vec<String> {
        self.specs.clone()
    }

    /// The names of the memory's entries: the spec names, then the budget counters' (`length<=150`).
    #[getter]
    fn memory_names(&self) -> Vec<String> {
        self.specs.iter().chain(&self.counters).cloned().collect()
    }

    /// Per budget counter (by name): whether it is within its budget with the current memory (at a goal: whether
    /// the cost's total stayed within the budget).
    #[getter]
    fn within(&self) -> PyResult<Vec<(String, bool)>> {
        let (_, memory) = self.current()?;
        Ok(self
            .counters
            .iter()
            .enumerate()
            .map(|(i, name)| (name.clone(), self.controller.within(memory, i)))
            .collect())
    }
}

/// The native module.
#[pymodule]
fn _lcmdp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Model>()?;
    m.add_class::<Plan>()?;
    m.add_class::<Controller>()?;
    m.add_function(wrap_pyfunction!(model_from_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(set_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(get_num_threads, m)?)?;
    Ok(())
}
