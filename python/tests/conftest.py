"""Shared fixtures: the fork of configs/fork.toml as arrays, the repository root."""

import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def root(monkeypatch):
    """Runs the test in the repository root, so that `configs/...` paths are the command line's."""
    monkeypatch.chdir(ROOT)
    return ROOT


def fork_arrays():
    """From state 0 (A): `short` to goal 1 (B) at risk 1, `long` to 2 (C) at risk 2, then `go` to goal 3 (D) at
    risk 3; every move has length 1."""
    return dict(
        choices_per_state=np.array([2, 0, 1, 0]),
        transitions=np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float),
        costs=np.array([[1.0, 1.0], [2.0, 1.0], [3.0, 1.0]]),
        cost_names=["risk", "length"],
        labels=[["A"], ["B"], ["C"], ["D"]],
        initial=np.array([1.0, 0, 0, 0]),
        goal=np.array([False, True, False, True]),
        action_names=["short", "long", "go"],
    )


FORK_SETTINGS = dict(objective="risk", specs=[("task", "(A+B+C)*D(D+C)*", 0.7)], bounds={"length": 140})
