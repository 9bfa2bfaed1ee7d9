"""Bad arrays and settings raise lcmdp.Error (a ValueError) with the planner's text; the faults a DRN file can
also have give the DRN reader's words."""

import numpy as np
import pytest

import lcmdp
from conftest import FORK_SETTINGS, fork_arrays

FORK_DRN = """@type: MDP
@parameters

@reward_models
risk length
@nr_states
4
@nr_choices
3
@model
state 0 init A
	action short [1, 1]
		1 : 1
	action long [2, 1]
		2 : P_LONG
state 1 goal B
state 2 C
	action go [3, 1]
		3 : 1
state 3 goal D
"""


def array_error(**changes):
    arrays = fork_arrays()
    arrays.update(changes)
    with pytest.raises(lcmdp.Error) as e:
        lcmdp.model_from_arrays(**arrays)
    return str(e.value)


def drn_error(p_long="1", drn=FORK_DRN):
    with pytest.raises(lcmdp.Error) as e:
        lcmdp.Model.from_drn_string(drn.replace("P_LONG", p_long), name="fork.drn")
    return str(e.value)


def test_error_is_a_value_error():
    assert issubclass(lcmdp.Error, ValueError)


def test_the_drn_text_parses():
    assert lcmdp.Model.from_drn_string(FORK_DRN.replace("P_LONG", "1")).num_choices == 3


@pytest.mark.parametrize("changes, message", [
    (dict(transitions=np.zeros((3, 5))), "transitions: 5 columns, expected 4 (one per state)"),
    (dict(transitions=np.zeros((2, 4))), "transitions: 2 rows, expected 3 (one per choice: the sum of choices_per_state)"),
    (dict(transitions=np.zeros(4)), "transitions: shape (4,), expected a 2-d matrix"),
    (dict(choices_per_state=np.array([[2, 0], [1, 0]])), "choices_per_state: shape (2, 2), expected a 1-d array"),
    (dict(choices_per_state=np.array([2, 0, 1, -1])), "choices_per_state: state 3 has -1 choices, expected a count >= 0"),
    (dict(costs=np.ones((3, 3))), "costs: shape (3, 3), expected (3, 2) (one row per choice, one column per cost name)"),
    (dict(costs=np.ones(3)), "costs: shape (3,), expected (3, 2)"),
    (dict(goal=np.array([False, True, True])), "goal: shape (3,), expected (4,) (one entry per state)"),
    (dict(initial=np.ones((4, 1))), "initial: shape (4, 1), expected (4,) (one entry per state)"),
    (dict(labels=[["A"], ["B"]]), "labels: 2 label lists, expected 4 (one per state)"),
    (dict(action_names=["a", "b"]), "action_names: 2 names, expected 3 (one per choice)"),
    (dict(cost_names=["risk", "risk"]), "cost_names: 'risk' is given twice"),
    (dict(choices_per_state=np.array([2, 0, 0, 1])), "choices_per_state: state 2 has no action and is not a goal state"),
    (dict(initial=np.array([0.5, 0, 0, 0])), "initial distribution: probabilities sum to 0.5, expected 1 (tolerance 1e-9)"),
    (dict(initial=np.array([np.nan, 1, 0, 0])), "initial distribution: initial state 0 has probability NaN, expected a number > 0"),
    (dict(goal=np.zeros(4, bool), choices_per_state=np.array([1, 1, 1, 0])), "choices_per_state: state 3 has no action"),
])
def test_shapes_and_values(changes, message):
    assert array_error(**changes).startswith(message), array_error(**changes)


def test_row_sum_as_in_the_drn_reader():
    t = fork_arrays()["transitions"].copy()
    t[1, 2] = 0.9
    msg = array_error(transitions=t)
    assert msg == "transitions: row 1: probabilities of action 'long' of state 0 sum to 0.9, expected 1 (tolerance 1e-9)"
    drn = drn_error("0.9")
    assert drn == "fork.drn:14: probabilities of action 'long' of state 0 sum to 0.9, expected 1 (tolerance 1e-9)"
    assert msg.split(": ", 2)[2] == drn.split(": ", 1)[1]


def test_negative_and_nan_probabilities_as_in_the_drn_reader():
    t = fork_arrays()["transitions"].copy()
    t[1, 2] = -0.5
    msg = array_error(transitions=t)
    assert msg == "transitions: row 1: probability -0.5 to state 2 of state 0 is not a finite number >= 0"
    assert msg.split(": ", 2)[2] == drn_error("-0.5").split(": ", 1)[1]
    t[1, 2] = np.nan
    assert array_error(transitions=t) == (
        "transitions: row 1: probability NaN to state 2 of state 0 is not a finite number >= 0")
    t[1, 2] = np.inf
    assert "probability inf to state 2" in array_error(transitions=t)


def test_bad_costs_as_in_the_drn_reader():
    c = fork_arrays()["costs"].copy()
    c[1, 0] = -2.0
    msg = array_error(costs=c)
    assert msg == "costs: row 1: reward 'risk' of action 'long' of state 0 is -2, expected a finite number >= 0"
    drn = drn_error(drn=FORK_DRN.replace("action long [2, 1]", "action long [-2, 1]").replace("P_LONG", "1"))
    assert msg.split(": ", 2)[2] == drn.split(": ", 1)[1]
    c[1, 0] = np.nan
    assert array_error(costs=c) == (
        "costs: row 1: reward 'risk' of action 'long' of state 0 is NaN, expected a finite number >= 0")


def test_target_outside_and_unreachable_goal():
    assert array_error(transitions=(np.array([0, 1, 2, 3]), np.array([1, 9, 3]), np.ones(3))) == (
        "transitions: row 1 (state 0, action 'long'): target state 9 is outside the model (4 states)")
    # No goal reachable: state 0 loops on itself only.
    t = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0], [0, 0, 0, 1]])
    assert array_error(transitions=t) == "no goal state is reachable from initial state 0"
    assert array_error(goal=np.zeros(4, bool), choices_per_state=np.array([2, 1, 1, 1]),
                       transitions=np.vstack([np.eye(4), [[0, 0, 0, 1]]]), costs=np.ones((5, 2)),
                       action_names=list("abcde")) == "the model has no goal state"


def test_bad_inputs_of_other_kinds():
    assert array_error(costs=np.array([["a", "b"]] * 3)).startswith("costs: expected numbers")
    assert array_error(labels={"A": np.ones(3, bool)}) == "labels['A']: shape (3,), expected (4,) (one flag per state)"
    assert array_error(initial=7) == "initial: state 7 is outside the model (4 states)"


@pytest.mark.parametrize("settings, message", [
    (dict(specs=[("task", "(A+B+C)*D(D+C)*", 1.5)]), "<experiment>: spec.min_probability: 1.5 is not a probability in [0, 1]"),
    (dict(bounds={"fuel": 3}), "<experiment>: bound[0].cost: no cost named 'fuel'"),
    (dict(objective="fuel"), "<experiment>: objective: no cost named 'fuel'"),
    (dict(solver={"method": "simplex"}), "<experiment>: unknown variant `simplex`"),
    (dict(solver={"tolerance": 2.0}), "<experiment>: solver.tolerance: 2 is not in (0, 1)"),
    (dict(specs=[("task", "(A+B+C)*Z", 0.7)]), "<experiment>: spec: "),
    (dict(specs=[("task", "(A+B+C)*D", float("nan"))]), "<experiment>: spec.min_probability: NaN is not a probability in [0, 1]"),
    (dict(config={"model": {"drn": "x.drn"}}), "<experiment>: model: the model is the first argument of plan()"),
])
def test_bad_settings(settings, message):
    model = lcmdp.model_from_arrays(**fork_arrays())
    args = dict(FORK_SETTINGS)
    args.update(settings)
    with pytest.raises(lcmdp.Error) as e:
        lcmdp.plan(model, **args)
    assert str(e.value).startswith(message), str(e.value)


def test_infeasible_is_a_plan_not_an_error():
    model = lcmdp.model_from_arrays(**fork_arrays())
    plan = lcmdp.plan(model, objective="risk", specs=[("task", "(A+B+C)*D(D+C)*", 0.7)], bounds={"risk": 1.0})
    assert plan.status == "infeasible"
    assert plan.objective is None and plan.policy is None and plan.evaluation is None
    with pytest.raises(RuntimeError):
        plan.controller()
