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
