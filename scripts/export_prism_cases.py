#!/usr/bin/env python3
"""DEV-ONLY: PRISM case studies that stormpy ships, exported to DRN for the planner, with Storm's own answer.

Not part of the test suite: it needs `pip install stormpy` (checked with stormpy 2.0.0). Run from the workspace
root:

    python3 scripts/export_prism_cases.py [--out DIR] [--check]

It writes, for each case, `DIR/<case>.drn` (Storm's DRN export of the model, every reward model and label
kept) and prints Storm's multi-objective value of the query. With `--check` it also runs `lcmdp run` on a
matching experiment file (`DIR/<case>.toml`, written beside it) and compares the two values.

The cases (the queries are the ones of the trust issue):

- `coin2_16`: the two-process coin consensus protocol (`coin2-2.nm` with K = 16), with the reward `work1` (1
  per move of process 1: its commands carry the action `w1`, process 2's `w2`) and the label `heads` (both
  processes decided heads).
  Query: min steps to `finished` s.t. E[work1] <= 1000 and P(F heads) >= 0.505. The committed
  `configs/models/coin2_16.drn` is this export.
- `firewire`: IEEE 1394 root contention (`firewire.nm`, delay = 3, fast = 0.5), with the label `node1_root`
  (node 1 is the root: s1 = 8 and s2 = 7), goal `elected`. Query: max time s.t. E[time_sending] <= 5 and
  P(F node1_root) >= 0.6 (a maximisation, certified by an upper bound).
"""

import argparse
import os
import re
import subprocess
import sys
import time

import stormpy
import stormpy.developer as dev
import stormpy.examples.files as files

COIN_EXTRA = """
rewards "work1"
	[w1] true : 1;
endrewards
label "heads" = pc1=3 & pc2=3 & coin1=1 & coin2=1;
"""


def firewire_program():
    text = open(files.prism_mdp_firewire).read()
    text = text.replace("const int delay;", "const int delay=3;").replace("const double fast;", "const double fast=0.5;")
    return text + '\nlabel "node1_root" = s1=8 & s2=7;\n'


def coin_program():
    text = open(files.prism_mdp_coin_2_2).read()
    text = re.sub(r"const int K=\d+;", "const int K=16;", text)
    # Process 1's moves (not its final loop) carry the action w1, process 2's w2: `work1` counts process 1's.
    text = text.replace("\t[] (pc1=", "\t[w1] (pc1=")
    text = text.replace("process1[pc1=pc2,coin1=coin2]", "process1[pc1=pc2,coin1=coin2,w1=w2]")
    return text + COIN_EXTRA


CASES = {
    "coin2_16": {
        "program": coin_program,
        "goal": "finished",
        "query": 'multi(R{"steps"}min=? [F "finished"], R{"work1"}<=1000 [F "finished"], P>=0.505 [F "heads"])',
        "toml": """# coin2-2.nm (K = 16) exported by Storm (scripts/export_prism_cases.py): min steps s.t. work1 <= 1000,
# P(F heads) >= 0.505 (Storm's multi-objective value: 3134.39999). Clarabel at its default tolerance (1e-9) returns
# a policy 1e-5 (relative) from the optimum whose probability falls 3e-6 short of 0.505: not certified (exit 5
# with `--method lp`); `auto` retries at 1e-10 and keeps the certified answer.
[model]
drn = "{drn}"
goal_label = "finished"

[spec]
ltl = "F heads"
min_probability = 0.505
name = "heads"

[objective]
minimize = "steps"

[[bound]]
cost = "work1"
max = 1000.0

[simulation]
trajectories = 0
""",
    },
    "firewire": {
        "program": firewire_program,
        "goal": "elected",
        "query": 'multi(R{"time"}max=? [F "elected"], R{"time_sending"}<=5 [F "elected"], P>=0.6 [F "node1_root"])',
        "toml": """# firewire.nm (delay = 3) exported by Storm (scripts/export_prism_cases.py): max time s.t. time_sending <= 5,
# P(F node1_root) >= 0.6.
[model]
drn = "{drn}"
goal_label = "elected"

[spec]
ltl = "F node1_root"
min_probability = 0.6
name = "node1_root"

[objective]
maximize = "time"

[[bound]]
cost = "time_sending"
max = 5.0

[simulation]
trajectories = 0
""",
    },
}


def build_full(source):
    """The PRISM program at `source` and its model, built by Storm with every label, reward model and choice
    label kept (what the planner's DRN reader needs)."""
    program = stormpy.parse_prism_program(source, prism_compatibility=True)
    options = stormpy.BuilderOptions(build_full=True)
    options.set_build_choice_labels(True)
    options.set_build_all_labels()
    options.set_build_all_reward_models(True)
    return program, stormpy.build_model(program, options=options)


def export(name, case, out):
    source = os.path.join(out, f"{name}.nm")
    with open(source, "w") as f:
        f.write(case["program"]())
    program, model = build_full(source)
    drn = os.path.join(out, f"{name}.drn")
    dev.export_sparse_model_as_drn(model, drn, dev.DirectEncodingExporterOptions())
    props = stormpy.parse_properties(case["query"], program)
    t = time.time()
    result = stormpy.model_checking(model, props[0])
    seconds = time.time() - t
    if result.is_qualitative():
        sys.exit(f"error: {name}: Storm answers {result}: the query's constraints are not achievable")
    value = result.get_value(model.initial_states[0])
    print(f"{name}: {model.nr_states} states, {model.nr_choices} choices; Storm {value!r} in {seconds:.2f} s")
    return drn, value


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="prism_cases")
    ap.add_argument("--check", action="store_true", help="also run lcmdp on each case and compare")
    ap.add_argument("--lcmdp", default=os.environ.get("LCMDP", "target/release/lcmdp"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    failed = False
    for name, case in CASES.items():
        drn, storm = export(name, case, args.out)
        toml = os.path.join(args.out, f"{name}.toml")
        with open(toml, "w") as f:
            f.write(case["toml"].replace("{drn}", os.path.basename(drn)))
        if not args.check:
            continue
        run = subprocess.run(
            [args.lcmdp, "run", toml, "--quiet", "--out", os.path.join(args.out, f"{name}_out")],
            capture_output=True, text=True)
        import json
        report = json.load(open(os.path.join(args.out, f"{name}_out", "report.json")))
        ours = report["certificate"]["objective"] if report.get("certificate") else None
        rel = abs(ours - storm) / max(1.0, abs(storm)) if ours is not None else float("nan")
        print(f"  lcmdp: exit {run.returncode}, outcome {report['outcome']}, exact {ours!r}, vs Storm {rel:.1e}")
        failed |= run.returncode != 0 or not rel <= 1e-6
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
