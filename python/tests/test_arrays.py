"""The fork solved by hand, through the array API (derivation in crates/planner/src/lib.rs)."""

import numpy as np
import pytest

import lcmdp
from conftest import FORK_SETTINGS, fork_arrays


def fork_plan(**changes):
    arrays = fork_arrays()
    arrays.update(changes)
    return lcmdp.plan(lcmdp.model_from_arrays(**arrays), **FORK_SETTINGS)


def test_fork_optimum_duals_and_policy():
    plan = fork_plan()
    assert plan.status == "optimal" and plan.is_optimal
    assert plan.objective == pytest.approx(3.8, abs=1e-6)
    assert plan.costs["risk"] == pytest.approx(3.8, abs=1e-6)
    assert plan.costs["length"] == pytest.approx(1.7, abs=1e-6)
    assert plan.spec_probabilities["task"] == pytest.approx(0.7, abs=1e-6)
    # Pr >= 0.7 binds at price 5 - 1 = 4; the length bound (140) is slack.
    assert plan.duals["specs"]["task"] == pytest.approx(4.0, abs=1e-5)
    assert plan.duals["bounds"]["length"] == pytest.approx(0.0, abs=1e-6)
    assert plan.certified is True
    ev = plan.evaluation
    assert ev.costs["risk"] == pytest.approx(3.8, abs=1e-9)
    assert ev.spec_probabilities["task"] == pytest.approx(0.7, abs=1e-9)
    assert ev.absorption_probability == pytest.approx(1.0)

    pol = plan.policy
    assert pol.spec_names == ["task"]
    assert pol.memory.shape == (len(pol), 1)
    at0 = pol.state == 0
    probs = dict(zip(pol.action[at0], pol.probability[at0]))
    assert probs["long"] == pytest.approx(0.7, abs=1e-6)
    assert probs["short"] == pytest.approx(0.3, abs=1e-6)
    assert set(pol.action[pol.state == 2]) == {"go"}
    assert not pol.fallback[at0].any()
    # The report is report.json's layout.
    assert plan.report["schema_version"] == 1
    assert plan.report["model"]["source"] == "given"
    assert plan.report["experiment"]["specs"][0] == {
        "name": "task", "syntax": "language", "text": "(A+B+C)*D(D+C)*", "min_probability": 0.7}


def test_input_forms_give_the_same_plan():
    base = fork_plan()
    a = fork_arrays()
    # costs as a dict of columns, labels as masks, initial as a state index, CSR as a triple
    dense = a["transitions"]
    rows, cols = np.nonzero(dense)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=3))])
    other = lcmdp.model_from_arrays(
        choices_per_state=[2, 0, 1, 0],
        transitions=(indptr, cols, dense[rows, cols]),
        costs={"risk": [1, 2, 3], "length": [1, 1, 1]},
        labels={"A": np.array([1, 0, 0, 0], bool), "B": np.array([0, 1, 0, 0], bool),
                "C": np.array([0, 0, 1, 0], bool), "D": np.array([0, 0, 0, 1], bool)},
        initial=0,
        goal=[False, True, False, True],
        action_names=["short", "long", "go"],
    )
    p = lcmdp.plan(other, **FORK_SETTINGS)
    assert p.objective == pytest.approx(base.objective, abs=1e-12)
    assert p.duals["specs"]["task"] == pytest.approx(base.duals["specs"]["task"], abs=1e-9)
    def answer(lp):
        # the LP's section without what measures the run (its times)
        lp = dict(lp, solve_seconds=None)
        lp["attempts"] = [dict(a, seconds=None) for a in lp["attempts"]]
        return lp

    assert answer(p.report["lp"]) == answer(base.report["lp"])


def test_scipy_sparse_and_goal_self_loops():
    sparse = pytest.importorskip("scipy.sparse")
    # Goal states may carry Storm-style self-loops: their rows are dropped, as by the DRN reader.
    model = lcmdp.model_from_arrays(
        choices_per_state=[2, 1, 1, 1],
        transitions=sparse.csr_matrix(np.array(
            [[0, 1, 0, 0], [0, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 1], [0, 0, 0, 1.0]])),
        costs=np.array([[1, 1], [2, 1], [0, 0], [3, 1], [0, 0]], float),
        cost_names=["risk", "length"],
        labels=["A", "B", "C", "D"],
        initial=[1, 0, 0, 0],
        goal=[False, True, False, True],
        action_names=["short", "long", "stay", "go", "stay"],
    )
    assert (model.num_states, model.num_choices) == (4, 3)
    assert model.choices_per_state == [2, 0, 1, 0]
    plan = lcmdp.plan(model, **FORK_SETTINGS)
    assert plan.objective == pytest.approx(3.8, abs=1e-6)


def test_settings_as_a_toml_shaped_dict():
    model = lcmdp.model_from_arrays(**fork_arrays())
    config = {
        "spec": {"regex": "(A|B|C)*D(D|C)*", "min_probability": 0.7, "name": "task"},
        "objective": {"minimize": "risk"},
        "bound": [{"cost": "length", "max": 140.0}],
        "solver": {"method": "lp"},
        "simulation": {"trajectories": 200, "seed": 3},
    }
    plan = lcmdp.plan(model, config)
    assert plan.objective == pytest.approx(3.8, abs=1e-6)
    assert plan.report["experiment"]["method"] == "lp"
    assert plan.simulation["trajectories"] == 200
    # keywords override the dict
    plan = lcmdp.plan(model, config, specs=[("task", "(A | B | C) U (D & G (D | C))", 0.5, "ltl")],
                      simulation={"trajectories": 0})
    assert plan.objective == pytest.approx(0.5 * 1 + 0.5 * 5, abs=1e-6)
    assert plan.simulation is None


def test_drn_model_plans_like_the_arrays(root):
    model = lcmdp.read_drn("configs/models/fork.drn")
    assert (model.num_states, model.num_choices, model.cost_names) == (4, 3, ["risk", "length"])
    plan = lcmdp.plan(model, **FORK_SETTINGS)
    assert plan.objective == pytest.approx(3.8, abs=1e-6)


def test_thread_count_can_be_set():
    default = lcmdp.get_num_threads()
    try:
        lcmdp.set_num_threads(1)
        assert lcmdp.get_num_threads() == 1
        assert fork_plan().objective == pytest.approx(3.8, abs=1e-6)
    finally:
        lcmdp.set_num_threads(0)
    assert lcmdp.get_num_threads() == default


def test_policy_frame():
    pd = pytest.importorskip("pandas")
    df = fork_plan().policy_frame()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["state", "memory.task", "action", "probability", "fallback"]
    row = df[(df.state == 0) & (df.action == "long")]
    assert row.probability.iloc[0] == pytest.approx(0.7, abs=1e-6)
    assert df.groupby(["state", "memory.task"]).probability.sum().to_numpy() == pytest.approx(1.0)
