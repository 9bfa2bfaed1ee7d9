"""Experiment files through lcmdp.run: the fork, and the paper's experiment equal to the command line's report."""

import json
import os
import shutil
import subprocess
import threading
import time

import pytest

import lcmdp
from conftest import ROOT

# HiGHS 1.16's optimum of the paper experiment's exported LP (docs/results.md, "Another solver on the same LP");
# the planner's answer is certified within 1e-6 of the optimum, as tests/cli.rs checks for the command line.
PAPER_OBJECTIVE = 564.2449319

# Report fields that measure the run, not the answer.
VOLATILE = [("timings",), ("memory",), ("lp", "solve_seconds"), ("simulation", "steps_per_second")] + [
    ("lp", "decomposition", "profile", part, "seconds") for part in ("seeds", "pricing", "columns", "mixture")
]


def strip(report):
    r = json.loads(json.dumps(report))
    for path in VOLATILE:
        d = r
        for k in path[:-1]:
            d = d.get(k) if isinstance(d, dict) else None
        if isinstance(d, dict):
            d.pop(path[-1], None)
    for attempt in (r.get("lp") or {}).get("attempts") or []:
        attempt.pop("seconds", None)
    return r


def cli():
    """The lcmdp binary: $LCMDP_BIN, else one cargo built in target/."""
    if os.environ.get("LCMDP_BIN"):
        return os.environ["LCMDP_BIN"]
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "lcmdp"
        if p.exists():
            return str(p)
    return shutil.which("lcmdp")


def test_fork_file(root):
    plan = lcmdp.run("configs/fork.toml")
    assert plan.objective == pytest.approx(3.8, abs=1e-6)
    assert plan.duals["specs"]["task"] == pytest.approx(4.0, abs=1e-5)
    assert plan.report["model"]["source"] == "drn"
    assert plan.report["experiment"]["file"] == "configs/fork.toml"


def test_bad_file_raises_with_the_file_name(root, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[model]\ndrn = "none.drn"\n[spec]\nregex = "A"\nmin_probability = 2\n[objective]\nminimize = "risk"\n')
    with pytest.raises(lcmdp.Error) as e:
        lcmdp.run(bad)
    assert str(e.value) == f"{bad}: spec.min_probability: 2 is not a probability in [0, 1]"


def test_paper_equals_the_command_line_report(root, tmp_path):
    # Planned in a thread: the GIL is released during the solve, so this thread keeps running meanwhile.
    result = {}
    worker = threading.Thread(target=lambda: result.update(plan=lcmdp.run("configs/paper.toml")))
    ticks = 0
    start = time.perf_counter()
    worker.start()
    while worker.is_alive():
        ticks += 1
        time.sleep(0.001)
    elapsed = time.perf_counter() - start
    plan = result["plan"]
    if elapsed > 0.2:
        assert ticks > 20, f"{ticks} ticks in {elapsed:.2f} s: the GIL was held"

    assert plan.status == "optimal" and plan.certified
    assert plan.objective == pytest.approx(PAPER_OBJECTIVE, rel=1e-6)
    assert plan.costs["length"] == pytest.approx(140.0, abs=1e-6)
    assert plan.spec_probabilities["task"] == pytest.approx(0.7, abs=1e-6)
    assert plan.duals["bounds"]["length"] == pytest.approx(0.123069, abs=1e-6)
    assert plan.duals["specs"]["task"] == pytest.approx(32.576711, abs=1e-6)
    assert plan.report["model"]["states"] == 2550 and plan.report["model"]["choices"] == 9996
    pol = plan.policy
    assert pol.memory.shape[1] == 1 and len(pol) > 5000
    assert (pol.probability > 0).all()

    binary = cli()
    if binary is None:
        pytest.skip("no lcmdp binary (cargo build) to compare with; the known values above were checked")
    out = tmp_path / "paper"
    subprocess.run([binary, "run", "configs/paper.toml", "--no-figures", "--no-policy", "--quiet", "--out", str(out)],
                   check=True, cwd=ROOT)
    expected = json.loads((out / "report.json").read_text())
    assert strip(plan.report) == strip(expected)
