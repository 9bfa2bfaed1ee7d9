"""Plan on labeled constrained MDPs (Feyzabadi & Carpin) from Python.

The planning runs in the Rust library (``lcmdp._lcmdp``); this layer turns numpy, scipy.sparse and pandas
objects into its arguments and its answers back into arrays and data frames.

    import numpy as np, lcmdp
    model = lcmdp.model_from_arrays(
        choices_per_state=[2, 0, 1, 0],                       # state 0: short, long; state 2: go; 1, 3 goals
        transitions=np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], float),
        costs={"risk": [1, 2, 3], "length": [1, 1, 1]},
        labels=[["A"], ["B"], ["C"], ["D"]], initial=[1, 0, 0, 0], goal=[False, True, False, True],
        action_names=["short", "long", "go"])
    plan = lcmdp.plan(model, objective="risk", specs=[("task", "(A+B+C)*D(D+C)*", 0.7)], bounds={"length": 140})
    plan.objective, plan.duals["specs"]["task"]          # 3.8, 4.0
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _lcmdp
from ._lcmdp import Controller, Error, Model, get_num_threads, set_num_threads

__all__ = [
    "Controller",
    "Error",
    "Evaluation",
    "Model",
    "Plan",
    "Policy",
    "get_num_threads",
    "model_from_arrays",
    "from_stormpy",
    "plan",
    "read_drn",
    "run",
    "set_num_threads",
]

__version__ = _lcmdp.__version__


# ---- arrays in -----------------------------------------------------------------------------------------------


def _arr(x: Any, dtype: Any, name: str) -> Tuple[bytes, Tuple[int, ...]]:
    """Little-endian bytes and shape of `x` as `dtype`, for the native module."""
    try:
        a = np.asarray(x)
    except Exception as e:  # ragged lists and the like
        raise Error(f"{name}: not an array ({e})") from None
    if dtype is np.bool_:
        if a.dtype.kind not in "biu":
            raise Error(f"{name}: expected booleans, got an array of {a.dtype}")
    elif np.dtype(dtype).kind in "iu":
        if a.size and a.dtype.kind not in "iub":
            raise Error(f"{name}: expected integers, got an array of {a.dtype}")
    elif a.size and a.dtype.kind not in "biuf":
        raise Error(f"{name}: expected numbers, got an array of {a.dtype}")
    a = np.ascontiguousarray(a, dtype=np.dtype(dtype).newbyteorder("<"))
    return a.tobytes(), tuple(int(d) for d in a.shape)


def _csr(transitions: Any, num_states: int) -> Tuple[Any, Any, Any, Tuple[int, int]]:
    """(indptr, indices, data, shape) of a scipy.sparse matrix, a dense 2-d array or an (indptr, indices, data)
    triple (its shape: rows from indptr, one column per state)."""
    if hasattr(transitions, "tocsr") and hasattr(transitions, "shape"):  # scipy.sparse
        csr = transitions.tocsr()
        return csr.indptr, csr.indices, csr.data, tuple(int(d) for d in csr.shape)
    if isinstance(transitions, tuple) and len(transitions) == 3:
        indptr, indices, data = transitions
        indptr = np.asarray(indptr)
        return indptr, indices, data, (max(int(indptr.shape[0]) - 1, 0), num_states)
    dense = np.asarray(transitions, dtype=np.float64)
    if dense.ndim != 2:
        raise Error(
            f"transitions: shape {dense.shape}, expected a 2-d matrix (one row per choice, one column per state), "
            "a scipy.sparse matrix or an (indptr, indices, data) triple"
        )
    rows, cols = np.nonzero(dense)
    indptr = np.zeros(dense.shape[0] + 1, dtype=np.int64)
    np.add.at(indptr, rows + 1, 1)
    return np.cumsum(indptr), cols, dense[rows, cols], (int(dense.shape[0]), int(dense.shape[1]))


def _costs(costs: Any, cost_names: Optional[Sequence[str]]) -> Tuple[Any, List[str]]:
    if isinstance(costs, Mapping):
        if cost_names is not None:
            raise Error("cost_names: give the names as the keys of `costs` or as `cost_names`, not both")
        names = [str(k) for k in costs]
        cols = [np.asarray(v, dtype=np.float64) for v in costs.values()]
        for name, c in zip(names, cols):
            if c.ndim != 1 or c.shape != cols[0].shape:
                raise Error(f"costs['{name}']: shape {c.shape}, expected ({cols[0].shape[0]},) like the others (one entry per choice)")
        return np.stack(cols, axis=1) if cols else np.zeros((0, 0)), names
    if hasattr(costs, "columns") and hasattr(costs, "to_numpy"):  # a pandas DataFrame
        names = [str(c) for c in costs.columns] if cost_names is None else list(cost_names)
        return costs.to_numpy(dtype=np.float64), names
    if cost_names is None:
        raise Error("cost_names: give one name per column of `costs` (or pass `costs` as a dict name -> column)")
    return costs, [str(n) for n in cost_names]


def _labels(labels: Any, num_states: int) -> List[List[str]]:
    if labels is None:
        return [[] for _ in range(num_states)]
    if isinstance(labels, Mapping):
        out: List[List[str]] = [[] for _ in range(num_states)]
        for name, mask in labels.items():
            m = np.asarray(mask)
            if m.dtype.kind != "b":
                raise Error(f"labels['{name}']: expected a boolean mask over the states, got an array of {m.dtype}")
            if m.shape != (num_states,):
                raise Error(f"labels['{name}']: shape {m.shape}, expected ({num_states},) (one flag per state)")
            for s in np.flatnonzero(m):
                out[int(s)].append(str(name))
        return out
    out = []
    for i, names in enumerate(labels):
        if isinstance(names, str):
            out.append([names])
        else:
            out.append([str(n) for n in names])
    return out


def model_from_arrays(
    choices_per_state: Any,
    transitions: Any,
    costs: Any,
    cost_names: Optional[Sequence[str]] = None,
    labels: Any = None,
    initial: Any = None,
    goal: Any = None,
    action_names: Optional[Sequence[str]] = None,
) -> Model:
    """A model from arrays, checked like a DRN file (the same faults give the same messages, as ``lcmdp.Error``).

    - ``choices_per_state``: ``(n,)`` integers; the choices of state ``s`` are the next ``choices_per_state[s]``
      rows of ``transitions`` and ``costs`` (state-major). Rows of goal states are dropped (they absorb).
    - ``transitions``: ``(choices, n)``: a scipy.sparse matrix (CSR or any format), a dense array, or an
      ``(indptr, indices, data)`` CSR triple. Each row of a non-goal state sums to 1 (tolerance 1e-9).
    - ``costs``: ``(choices, k)`` array with ``cost_names`` (k names), or a dict name -> ``(choices,)`` column,
      or a pandas DataFrame (its columns are the names). Finite and >= 0.
    - ``labels``: one list of label names per state (a string for a single label), or a dict name -> boolean
      mask. Regex and language specs read each state's one single-letter label.
    - ``initial``: ``(n,)`` initial distribution (or a state index); ``goal``: ``(n,)`` boolean mask.
    - ``action_names``: one name per choice (default: the choice's index within its state, ``"0"``, ``"1"``).
    """
    cps = np.asarray(choices_per_state)
    n = int(cps.shape[0]) if cps.ndim == 1 else 0
    if initial is None:
        raise Error("initial: expected an initial distribution over the states (or a state index)")
    if goal is None:
        raise Error("goal: expected a boolean mask of the goal states")
    if np.ndim(initial) == 0 and np.asarray(initial).dtype.kind in "iu":
        s = int(initial)
        if not 0 <= s < n:
            raise Error(f"initial: state {s} is outside the model ({n} states)")
        initial = np.eye(1, n, s)[0]
    indptr, indices, data, shape = _csr(transitions, n)
    cost_matrix, names = _costs(costs, cost_names)
    return _lcmdp.model_from_arrays(
        _arr(cps, np.int64, "choices_per_state"),
        _arr(indptr, np.int64, "transitions.indptr"),
        _arr(indices, np.int64, "transitions.indices"),
        _arr(data, np.float64, "transitions.data"),
        shape,
        _arr(cost_matrix, np.float64, "costs"),
        names,
        _labels(labels, n),
        _arr(initial, np.float64, "initial"),
        _arr(goal, np.bool_, "goal"),
        None if action_names is None else [str(a) for a in action_names],
    )


def read_drn(path: Union[str, os.PathLike], goal_label: str = "goal") -> Model:
    """A model in Storm's DRN format (states labelled ``goal_label`` are the goal states)."""
    return Model.from_drn(os.fspath(path), goal_label)


def from_stormpy(
    model: Any,
    costs: Optional[Sequence[str]] = None,
    goal: Optional[str] = None,
    terminal: str = "goal",
) -> Model:
    """A model from a stormpy sparse MDP or DTMC (``stormpy.build_model`` of a PRISM or JANI model), the same
    ``Model`` that ``read_drn`` gives on Storm's DRN export of it (``stormpy.developer.export_sparse_model_as_drn``).

    - ``costs``: the reward models to take as costs, by name (default: all, in the model's order). Per choice, a
      cost is the state-action reward plus the state reward of its state plus the expected transition reward
      ``sum_t P(t | choice) R(choice, t)`` (exact for every expected total the planner computes). An unnamed
      reward model is named ``rew<i>`` (its column), as the DRN reader names it. Negative rewards are an error.
    - ``goal``: the label of the goal states (they absorb: their choices are dropped, as in the DRN route).
    - ``terminal``: what is done with *terminal* states, those whose every choice only loops back to the state
      itself (Storm gives each deadlock state such a self-loop when it builds a model, and labels it
      ``deadlock``): ``"goal"`` (default) makes them goal states too, so a trajectory ends there; ``"keep"``
      leaves them as they are (the DRN route: a terminal state that is not a goal is a trap, which the planner
      avoids or refuses); ``"error"`` raises ``lcmdp.Error`` naming a terminal state without the goal label.
      With ``goal=None`` the goal states are the terminal states.
    - Every label of the model is a label of the model here (``init``, ``deadlock`` and the goal label
      included); the initial distribution is uniform over stormpy's initial states; action names are the
      choice labels joined by ``_`` (``__NOLABEL__`` for none), or the choice's index within its state without
      a choice labeling, as the DRN exporter writes them.

    Exact, parametric, interval, continuous-time and partially observable models are ``lcmdp.Error``s.
    """
    from . import _stormpy

    return _stormpy.from_stormpy(model, costs=costs, goal=goal, terminal=terminal)


# ---- results out -----------------------------------------------------------------------------------------------


@dataclass
class Policy:
    """The optimal policy over the ORIGINAL model, one row per (state, memory, action): the controller's rules.

    ``memory`` is ``(rows, len(memory_names))``: the DFA state of each spec (``spec_names``), then the value of
    each budget counter of a chance bound (units spent, or budget + 1 once over), when the robot is in ``state``.
    ``fallback`` marks rules of states the optimal plan never reaches (they carry the move toward a goal).
    """

    state: np.ndarray
    memory: np.ndarray
    action: np.ndarray
    probability: np.ndarray
    fallback: np.ndarray
    spec_names: List[str]
    memory_names: List[str]

    def __len__(self) -> int:
        return int(self.state.shape[0])

    def frame(self):
        """The policy as a pandas DataFrame: columns ``state``, one ``memory.<name>`` column per spec and budget
        counter (``memory_names``), ``action``, ``probability``, ``fallback`` (needs pandas)."""
        import pandas as pd

        cols: Dict[str, Any] = {"state": self.state}
        for j, name in enumerate(self.memory_names):
            cols[f"memory.{name}"] = self.memory[:, j]
        cols.update(action=self.action, probability=self.probability, fallback=self.fallback)
        return pd.DataFrame(cols)


@dataclass
class Evaluation:
    """The exact evaluation of the returned policy (report.json's ``evaluation``)."""

    method: str
    costs: Dict[str, float]
    spec_probabilities: Dict[str, Optional[float]]
    absorption_probability: float
    error_bounds: Dict[str, Dict[str, float]]


class Plan:
    """The answer of one planning run. ``report`` is report.json as a dict; the common fields are attributes."""

    def __init__(self, native: "_lcmdp.Plan"):
        self._native = native
        self.report: Dict[str, Any] = json.loads(native.report_json())
        self._policy: Optional[Policy] = None

    def __repr__(self) -> str:
        return f"lcmdp.Plan(status={self.status!r}, objective={self.objective!r}, certified={self.certified!r})"

    @property
    def status(self) -> str:
        """``optimal``, ``infeasible``, ``unbounded`` or why the solver stopped."""
        return self.report["lp"]["status"]

    @property
    def is_optimal(self) -> bool:
        return self.status == "optimal"

    @property
    def objective(self) -> Optional[float]:
        """The solver's optimal objective (``None`` unless optimal)."""
        return self.report["lp"]["objective"]

    @property
    def lower_bound(self) -> Optional[float]:
        return self.report["lp"]["lower_bound"]

    @property
    def certified(self) -> Optional[bool]:
        """Whether the certificate proves the policy optimal within the bounds (``None`` without one)."""
        c = self.report.get("certificate")
        return None if c is None else c["certified"]

    @property
    def costs(self) -> Dict[str, Optional[float]]:
        """The solver's expected total of every cost."""
        return dict(self.report["lp"]["costs"])

    @property
    def spec_probabilities(self) -> Dict[str, Optional[float]]:
        """The solver's probability of every spec."""
        return {k: v["probability"] for k, v in self.report["lp"]["specs"].items()}

    @property
    def duals(self) -> Dict[str, Dict[str, Optional[float]]]:
        """``{"bounds": {cost: dual}, "specs": {spec: dual}}``: the prices of the constraints."""
        return {k: dict(v) for k, v in self.report["lp"]["duals"].items()}

    @property
    def evaluation(self) -> Optional[Evaluation]:
        """The exact evaluation of the policy (``None`` without an optimal policy)."""
        e = self.report.get("evaluation")
        if e is None:
            return None
        return Evaluation(
            method=e["method"],
            costs=dict(e["costs"]),
            spec_probabilities={k: v["probability"] for k, v in e["specs"].items()},
            absorption_probability=e["absorption_probability"],
            error_bounds={k: dict(v) for k, v in e["error_bounds"].items()},
        )

    @property
    def simulation(self) -> Optional[Dict[str, Any]]:
        """report.json's ``simulation`` (``None`` when none ran)."""
        return self.report.get("simulation")

    @property
    def model(self) -> Model:
        return self._native.model

    @property
    def policy(self) -> Optional[Policy]:
        """The optimal policy as arrays (``None`` unless optimal)."""
        if self._policy is None:
            cols = self._native.policy_columns()
            if cols is None:
                return None
            state, memory, action, prob, fallback, specs, names = cols
            self._policy = Policy(
                state=np.asarray(state, dtype=np.int64),
                memory=np.asarray(memory, dtype=np.int64).reshape(len(state), len(names)),
                action=np.asarray(action, dtype=object),
                probability=np.asarray(prob, dtype=np.float64),
                fallback=np.asarray(fallback, dtype=bool),
                spec_names=list(specs),
                memory_names=list(names),
            )
        return self._policy

    def policy_frame(self):
        """The policy as a pandas DataFrame (see ``Policy.frame``); ``None`` unless optimal."""
        p = self.policy
        return None if p is None else p.frame()

    def policy_file(self) -> Optional[Dict[str, Any]]:
        """policy.json as a dict (``None`` unless optimal)."""
        text = self._native.policy_json()
        return None if text is None else json.loads(text)

    def induced_model(self) -> Model:
        """The Markov chain the optimal policy induces on the product, as a ``Model`` (what ``lcmdp run
        --export-induced`` writes as induced.drn): one choice per transient state, the costs, the product's
        labels plus ``accepting_<spec>`` on each spec's accepting states, reachable states only."""
        return self._native.induced_model()

    def to_stormpy(self):
        """The plan as a stormpy model, to check it in Storm without files: the DTMC the optimal policy induces
        on the product of the model with the specs' DFAs (a randomized policy with memory, which a stormpy
        ``Scheduler`` cannot carry). ``stormpy.model_checking`` of ``storm_properties()`` on it gives every
        spec's probability and every cost's expected total, to compare with ``evaluation``. Labels:
        ``accepting_<spec>``, ``goal`` on exactly the goal states, ``init`` on exactly the initial state, and the
        model's other labels; one reward model per cost (state-action rewards, zero at goal states, which get a
        self-loop). With several initial states, one more state, the last, is the initial state and moves to
        them by the initial distribution at zero cost. Needs stormpy."""
        from . import _stormpy

        return _stormpy.induced_dtmc(self.induced_model())

    def storm_properties(self) -> Dict[str, str]:
        """``{"spec:<name>": 'P=? [F "accepting_<name>"]', "cost:<name>": 'R{"<name>"}=? [F "goal"]',
        "chance:<name>": 'P=? [F "within_<name>"]'}``: the formulas whose values on ``to_stormpy()`` are the plan's
        spec probabilities, expected costs and chance bounds' probabilities (the label of a chance bound is its
        name made an identifier: ``within_length_le_150`` for ``length<=150``)."""
        from . import _stormpy

        return _stormpy.storm_properties(self._native.spec_names, self.model.cost_names, self._native.chance_labels)

    def controller(self, seed: int = 0) -> Controller:
        """The policy as a controller over the original model, with its own generator seeded by ``seed``:
        ``start()``, then ``act()`` and ``observe(state)`` (or ``step()`` to draw the next state from the
        model) until ``act()`` returns ``None``."""
        return self._native.controller(seed)


# ---- planning --------------------------------------------------------------------------------------------------


def _spec_table(spec: Any, i: int) -> Dict[str, Any]:
    if isinstance(spec, Mapping):
        return dict(spec)
    if isinstance(spec, (tuple, list)) and len(spec) in (3, 4):
        name, text, p = spec[0], spec[1], spec[2]
        syntax = spec[3] if len(spec) == 4 else "language"
        if syntax not in ("language", "regex", "ltl"):
            raise Error(f"specs[{i}]: syntax '{syntax}' is not language, regex or ltl")
        return {"name": str(name), syntax: str(text), "min_probability": float(p)}
    raise Error(
        f"specs[{i}]: expected (name, text, min_probability[, syntax]) or a dict like "
        "{'name': ..., 'language' | 'regex' | 'ltl': ..., 'min_probability': ...}"
    )


def _chance_table(c: Any, i: int) -> Dict[str, Any]:
    if isinstance(c, Mapping):
        return dict(c)
    if isinstance(c, (tuple, list)) and len(c) == 3:
        return {"cost": str(c[0]), "budget": float(c[1]), "min_probability": float(c[2])}
    raise Error(
        f"chance[{i}]: expected (cost, budget, min_probability) or a dict like "
        "{'cost': ..., 'budget': ..., 'min_probability': ...[, 'resolution': ..., 'name': ...]}"
    )


def _plain(x: Any) -> Any:
    """numpy scalars and arrays to plain Python values, None entries of tables dropped."""
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items() if v is not None}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    return x


def _config(
    config: Optional[Mapping[str, Any]],
    objective: Any,
    minimize: Optional[str],
    maximize: Optional[str],
    specs: Any,
    bounds: Any,
    prune: Any,
    solver: Optional[Mapping[str, Any]],
    simulation: Optional[Mapping[str, Any]],
    chance: Any = None,
) -> Dict[str, Any]:
    table: Dict[str, Any] = dict(config or {})
    if sum(x is not None for x in (objective, minimize, maximize)) > 1:
        raise Error("objective: give one of `objective`, `minimize` and `maximize`")
    if isinstance(objective, str):
        table["objective"] = {"minimize": objective}
    elif isinstance(objective, Mapping):
        table["objective"] = dict(objective)
    elif objective is not None:
        raise Error("objective: expected a cost name (minimised) or {'minimize' | 'maximize': cost}")
    if minimize is not None:
        table["objective"] = {"minimize": minimize}
    if maximize is not None:
        table["objective"] = {"maximize": maximize}
    if specs is not None:
        if isinstance(specs, Mapping) or (isinstance(specs, tuple) and len(specs) in (3, 4) and isinstance(specs[1], str)):
            specs = [specs]
        table["spec"] = [_spec_table(s, i) for i, s in enumerate(specs)]
    if bounds is not None:
        if isinstance(bounds, Mapping):
            table["bound"] = [{"cost": str(c), "max": float(m)} for c, m in bounds.items()]
        else:
            table["bound"] = [dict(b) for b in bounds]
    if chance is not None:
        if isinstance(chance, Mapping) or (isinstance(chance, tuple) and len(chance) == 3 and isinstance(chance[0], str)):
            chance = [chance]
        table["chance"] = [_chance_table(c, i) for i, c in enumerate(chance)]
    if prune is not None:
        table["prune"] = {"mode": prune} if isinstance(prune, str) else dict(prune)
    for key, value in (("solver", solver), ("simulation", simulation)):
        if value is not None:
            table[key] = {**table.get(key, {}), **dict(value)}
    return _plain(table)


def plan(
    model: Model,
    config: Optional[Mapping[str, Any]] = None,
    *,
    objective: Any = None,
    minimize: Optional[str] = None,
    maximize: Optional[str] = None,
    specs: Any = None,
    bounds: Any = None,
    prune: Any = None,
    solver: Optional[Mapping[str, Any]] = None,
    simulation: Optional[Mapping[str, Any]] = None,
    chance: Any = None,
) -> Plan:
    """Plans on ``model`` (from ``model_from_arrays`` or ``read_drn``). The GIL is released while it runs.

    ``config`` is a dict shaped like the experiment file without its model (``spec``, ``objective``,
    ``bound``, ``prune``, ``solver``, ``simulation``); the keywords override it:

    - ``objective="risk"`` (minimised), or ``minimize=`` / ``maximize=``;
    - ``specs``: ``[(name, text, min_probability)]`` in the paper's language syntax (``+`` is union), a
      4-tuple ending in ``"regex"`` or ``"ltl"``, or dicts ``{"name", "language" | "regex" | "ltl",
      "min_probability"}``;
    - ``bounds``: ``{cost: max}`` or ``[{"cost", "max"}]``;
    - ``chance``: chance bounds ``P(total cost <= budget) >= min_probability``, ``[(cost, budget,
      min_probability)]`` or dicts of the file's ``[[chance]]`` keys (``resolution``, ``name``);
    - ``prune``: ``"exact"``, ``"paper"`` or ``"none"``; ``solver``, ``simulation``: dicts of the file's keys
      (``{"method": "lp"}``, ``{"trajectories": 0}``).

    Bad settings raise ``lcmdp.Error`` with the planner's message (naming the field as in the file).
    """
    if not isinstance(model, Model):
        raise TypeError("plan: the first argument is a model (lcmdp.model_from_arrays or lcmdp.read_drn)")
    table = _config(config, objective, minimize, maximize, specs, bounds, prune, solver, simulation, chance)
    return Plan(_lcmdp.plan(model, table))


def run(path: Union[str, os.PathLike]) -> Plan:
    """Loads an experiment file (TOML, as ``lcmdp run``) and plans it; the report is report.json's data."""
    return Plan(_lcmdp.run(os.fspath(path)))
