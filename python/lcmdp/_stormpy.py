"""The bridge to stormpy (Storm's Python API): sparse models in, the plan's induced Markov chain out.

Imported only by ``lcmdp.from_stormpy`` and ``Plan.to_stormpy``; stormpy itself is imported only there, so the
package works without it.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _lcmdp
from ._lcmdp import Error

#: What ``from_stormpy`` does with terminal states (see its docstring).
TERMINAL_MODES = ("goal", "keep", "error")


def _model_kind(model: Any) -> str:
    """``"mdp"`` or ``"dtmc"`` for a sparse double model of stormpy; ``Error`` for anything else."""
    for attr in ("is_sparse_model", "transition_matrix", "labeling", "reward_models", "model_type"):
        if not hasattr(model, attr):
            raise Error(
                f"from_stormpy: expected a stormpy sparse model (stormpy.build_model(...)), got {type(model).__name__}"
            )
    if not model.is_sparse_model:
        raise Error("from_stormpy: a symbolic (dd) model; build it with the sparse engine (stormpy.build_model)")
    kind = str(model.model_type.name).lower()
    if kind not in ("mdp", "dtmc"):
        raise Error(
            f"from_stormpy: a {model.model_type.name} model; expected an MDP or a DTMC (discrete time, fully "
            "observable)"
        )
    if getattr(model, "has_parameters", False) or getattr(model, "supports_parameters", False):
        raise Error("from_stormpy: a parametric model; instantiate its parameters first")
    if getattr(model, "supports_uncertainty", False):
        raise Error("from_stormpy: an interval model; expected exact transition probabilities")
    if getattr(model, "is_exact", False):
        raise Error(
            "from_stormpy: an exact (rational) model; build it with double values (stormpy.build_model, not "
            "build_model[stormpy.Rational])"
        )
    return kind


def from_stormpy(
    model: Any,
    costs: Optional[Sequence[str]] = None,
    goal: Optional[str] = None,
    terminal: str = "goal",
) -> _lcmdp.Model:
    m = model
    kind = _model_kind(m)
    if terminal not in TERMINAL_MODES:
        raise Error(f"from_stormpy: terminal='{terminal}' is not one of {', '.join(TERMINAL_MODES)}")
    n = int(m.nr_states)
    M = m.transition_matrix
    rows = int(M.nr_rows)
    if kind == "mdp":
        first = [int(x) for x in m.nondeterministic_choice_indices]
    else:
        first = list(range(n + 1))
    if len(first) != n + 1 or first[-1] != rows:
        raise Error(f"from_stormpy: the transition matrix has {rows} rows in {len(first) - 1} row groups, expected {n} states")

    # The transitions, row by row (state-major, as Storm stores them).
    indptr = np.zeros(rows + 1, dtype=np.int64)
    cols: List[int] = []
    vals: List[float] = []
    for r in range(rows):
        for e in M.get_row(r):
            cols.append(int(e.column))
            vals.append(float(e.value))
        indptr[r + 1] = len(cols)
    indices = np.asarray(cols, dtype=np.int64)
    data = np.asarray(vals, dtype=np.float64)
    state_of_row = np.repeat(np.arange(n), np.diff(np.asarray(first)))

    # Terminal states: every successor of every choice is the state itself (Storm gives a deadlock state one
    # such self-loop when it builds a model, and labels it `deadlock`).
    leaves = np.ones(n, dtype=bool)
    row_of_entry = np.repeat(np.arange(rows), np.diff(indptr))
    away = (indices != state_of_row[row_of_entry]) & (data != 0)
    leaves[np.unique(state_of_row[row_of_entry[away]])] = False

    labels: List[List[str]] = [[] for _ in range(n)]
    names = sorted(m.labeling.get_labels())
    for name in names:
        for s in m.labeling.get_states(name):
            labels[int(s)].append(name)
    if goal is None and terminal != "goal":
        raise Error(f"from_stormpy: goal: name the goal label (terminal='{terminal}' leaves no other goal states)")
    goal_mask = np.zeros(n, dtype=bool)
    if goal is not None:
        if goal not in names:
            raise Error(f"from_stormpy: goal label '{goal}' is not a label of the model (labels: {', '.join(names)})")
        for s in m.labeling.get_states(goal):
            goal_mask[int(s)] = True
    stray = leaves & ~goal_mask
    if terminal == "goal":
        goal_mask |= leaves
    elif terminal == "error" and stray.any():
        s = int(np.flatnonzero(stray)[0])
        raise Error(
            f"from_stormpy: state {s} is terminal (only self-loops) but not labelled '{goal}' ({int(stray.sum())} such "
            f"states; its labels: {labels[s]}); pass terminal='goal' to make such states goals"
        )
    if not goal_mask.any():
        what = f"no state is labelled '{goal}'" if goal is not None else "no state is terminal"
        raise Error(f"from_stormpy: no goal state ({what}); pass goal='<label>' to name the goal states")

    # Costs: the chosen reward models, per choice: state-action reward + state reward + the expected transition
    # reward sum_t P(t | c) R(c, t).
    available = list(m.reward_models.keys())
    chosen = list(available) if costs is None else [str(c) for c in costs]
    for c in chosen:
        if c not in m.reward_models:
            shown = ", ".join(f"'{a}'" for a in available) or "none"
            raise Error(f"from_stormpy: costs: '{c}' is not a reward model of the model (reward models: {shown})")
    cost_names: List[str] = []
    columns = []
    for j, c in enumerate(chosen):
        rm = m.reward_models[c]
        col = np.zeros(rows)
        if rm.has_state_action_rewards:
            col += np.asarray(rm.state_action_rewards, dtype=np.float64)
        if rm.has_state_rewards:
            col += np.asarray(rm.state_rewards, dtype=np.float64)[state_of_row]
        if rm.has_transition_rewards:
            T = rm.transition_rewards
            for r in range(rows):
                reward = {int(e.column): float(e.value) for e in T.get_row(r)}
                if reward:
                    lo, hi = indptr[r], indptr[r + 1]
                    col[r] += sum(p * reward.get(int(t), 0.0) for t, p in zip(indices[lo:hi], data[lo:hi]))
        columns.append(col)
        cost_names.append(c if c else f"rew{j}")  # an unnamed reward model, named as the DRN reader names it

    # Action names as Storm's DRN exporter writes them: the choice's labels joined by '_' (`__NOLABEL__` for
    # none), or the choice's index within its state without a choice labeling.
    if m.has_choice_labeling():
        cl = m.choice_labeling
        action_names = ["_".join(sorted(cl.get_labels_of_choice(r))) or "__NOLABEL__" for r in range(rows)]
    else:
        action_names = [str(r - first[s]) for r, s in enumerate(state_of_row)]

    initial = np.zeros(n)
    inits = [int(s) for s in m.initial_states]
    if not inits:
        raise Error("from_stormpy: the model has no initial state")
    initial[inits] = 1.0 / len(inits)

    from . import model_from_arrays

    return model_from_arrays(
        choices_per_state=np.diff(np.asarray(first)),
        transitions=(indptr, indices, data),
        costs=np.stack(columns, axis=1) if columns else np.zeros((rows, 0)),
        cost_names=cost_names,
        labels=labels,
        initial=initial,
        goal=goal_mask,
        action_names=action_names,
    )


def induced_dtmc(chain: _lcmdp.Model) -> Any:
    """The stormpy ``SparseDtmc`` of the induced chain ``chain`` (an lcmdp Model with one choice per non-goal
    state): goal states get a self-loop and zero rewards, every cost is a reward model (state-action rewards),
    the labels are the chain's with ``init`` and ``goal`` set to exactly the initial and goal states. With
    several initial states, one more state (the last) is the initial state, moving to them by the initial
    distribution at zero cost."""
    import stormpy  # noqa: F401  (the error is the user's: stormpy is needed here)
    from stormpy import datastructures as ds, models as mo

    n = chain.num_states
    goal = np.asarray(chain.goal, dtype=bool)
    indptr, indices, data = chain.transitions()
    k = len(chain.cost_names)
    costs = np.asarray(chain.costs(), dtype=np.float64).reshape(-1, k) if k else np.zeros((len(indptr) - 1, 0))
    cps = np.asarray(chain.choices_per_state)
    if (cps[~goal] != 1).any():
        raise Error("to_stormpy: the induced chain has a state with several choices (internal)")
    initial = chain.initial
    extra = len(initial) > 1
    total = n + int(extra)
    r_rows, r_cols, r_vals = [], [], []
    rewards = np.zeros((total, k))
    row = 0
    for s in range(n):
        if goal[s]:
            r_rows.append(s), r_cols.append(s), r_vals.append(1.0)
            continue
        lo, hi = int(indptr[row]), int(indptr[row + 1])
        r_rows.extend([s] * (hi - lo))
        r_cols.extend(int(t) for t in indices[lo:hi])
        r_vals.extend(float(p) for p in data[lo:hi])
        rewards[s] = costs[row]
        row += 1
    if extra:
        for t, p in initial:
            r_rows.append(n), r_cols.append(int(t)), r_vals.append(float(p))
    builder = ds.SparseMatrixBuilder[float](rows=total, columns=total, entries=len(r_vals))
    builder.add_next_values(r_rows, r_cols, r_vals)
    matrix = builder.build()
    labeling = mo.StateLabeling(total)
    labels = chain.labels
    for name in sorted({p for ls in labels for p in ls} | {"init", "goal"}):
        labeling.add_label(name)
    for s, ls in enumerate(labels):
        for p in ls:
            if p not in ("init", "goal"):
                labeling.add_label_to_state(p, s)
    for s in np.flatnonzero(goal):
        labeling.add_label_to_state("goal", int(s))
    for s in [n] if extra else [t for t, _ in initial]:
        labeling.add_label_to_state("init", int(s))
    reward_models = {
        name: mo.SparseRewardModel[float](optional_state_action_reward_vector=[float(x) for x in rewards[:, j]])
        for j, name in enumerate(chain.cost_names)
    }
    components = mo.SparseModelComponents[float](
        transition_matrix=matrix, state_labeling=labeling, reward_models=reward_models, rate_transitions=False
    )
    return mo.SparseDtmc[float](components)


def storm_properties(
    spec_names: Sequence[str], cost_names: Sequence[str], chance_labels: Sequence[Tuple[str, str]] = ()
) -> Dict[str, str]:
    """The PCTL formulas that give, on the induced DTMC, each spec's probability, each cost's expectation and
    each chance bound's probability (``chance_labels``: its name and its label)."""
    out = {f"spec:{s}": f'P=? [F "accepting_{s}"]' for s in spec_names}
    out.update({f"cost:{c}": f'R{{"{c}"}}=? [F "goal"]' for c in cost_names})
    out.update({f"chance:{name}": f'P=? [F "{label}"]' for name, label in chance_labels})
    return out
