"""The controller in a Python loop: simulated frequencies within their confidence interval of the exact values."""

import math

import pytest

import lcmdp
from conftest import FORK_SETTINGS, fork_arrays


@pytest.fixture(scope="module")
def plan():
    return lcmdp.plan(lcmdp.model_from_arrays(**fork_arrays()), **FORK_SETTINGS)


def episode(c, start=None):
    """One trajectory; returns the actions taken and whether the task held."""
    c.start(start)
    actions = []
    while (a := c.act()) is not None:
        actions.append(a)
        c.step()
    assert c.done
    return actions, dict(c.accepting)["task"]


def within(successes, n, p, sigmas=4.0):
    return abs(successes / n - p) <= sigmas * math.sqrt(p * (1 - p) / n)


def test_frequencies_within_their_interval(plan):
    n = 4000
    c = plan.controller(seed=7)
    long = held = 0
    for _ in range(n):
        actions, ok = episode(c)
        long += actions[0] == "long"
        held += ok
        assert actions in (["short"], ["long", "go"])
    p_long = dict(zip(plan.policy.action[plan.policy.state == 0], plan.policy.probability[plan.policy.state == 0]))["long"]
    assert p_long == pytest.approx(0.7, abs=1e-6)
    assert within(long, n, p_long), long
    assert within(held, n, plan.evaluation.spec_probabilities["task"]), held


def test_seeded_and_step_by_step(plan):
    a, b = [], []
    ca, cb = plan.controller(seed=11), plan.controller(seed=11)
    for _ in range(50):
        a.append(episode(ca)[0])
        b.append(episode(cb)[0])
    assert a == b
    assert len(set(map(tuple, a))) == 2  # both ways occur

    # observe() by hand, as a robot would report where it landed.
    c = plan.controller(seed=1)
    assert c.start(0) == 0 and c.state == 0 and c.spec_names == ["task"]
    memory0 = c.memory
    while c.act() != "long":
        c.start(0)
    c.observe(2)
    assert c.memory == memory0 and not c.done  # C keeps the DFA in (A+B+C)*
    assert c.act() == "go"
    c.observe(3)
    assert c.memory != memory0 and c.done and c.act() is None and c.accepting == [("task", True)]


def test_misuse_raises(plan):
    c = plan.controller()
    with pytest.raises(RuntimeError, match="call start"):
        c.act()
    c.start()
    with pytest.raises(lcmdp.Error, match="state 9 is not a state of the model"):
        c.observe(9)
    with pytest.raises(RuntimeError, match="call act"):
        c.step()


def test_a_chance_plan_runs_with_its_budget_counter():
    """The fork with P(length <= 1) >= 0.25 in place of its length bound (tests/chance.rs derives it by hand:
    risk 3.8, short (length 1) at 0.3). The policy's memory is the task's DFA state then the counter
    (``memory_names``); at every goal the controller says "within" exactly when the run took one move, and the
    frequency of that is within its interval of the exact chance probability."""
    settings = dict(FORK_SETTINGS, bounds={}, chance=[("length", 1, 0.25)])
    plan = lcmdp.plan(lcmdp.model_from_arrays(**fork_arrays()), **settings)
    assert plan.is_optimal and plan.certified
    assert plan.objective == pytest.approx(3.8, abs=1e-7)
    chance = plan.report["chance"]["length<=1"]
    assert chance["exact"] == pytest.approx(0.3, abs=1e-6)
    assert plan.policy.memory_names == ["task", "length<=1"] and plan.policy.memory.shape[1] == 2
    assert plan.storm_properties()["chance:length<=1"] == 'P=? [F "within_length_le_1"]'
    c = plan.controller(seed=5)
    assert c.memory_names == ["task", "length<=1"]
    n, inside = 2000, 0
    for _ in range(n):
        actions, _ = episode(c)
        ok = dict(c.within)["length<=1"]
        assert ok == (len(actions) == 1), actions
        inside += ok
    assert within(inside, n, chance["exact"]), inside
    # The counter adds the units of the action taken: observe() needs act() first.
    c.start(0)
    with pytest.raises(RuntimeError, match="call act"):
        c.observe(1)
