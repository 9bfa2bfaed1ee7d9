#!/usr/bin/env python3
"""DEV-ONLY benchmark: lcmdp against Storm's multi-objective check on PRISM case studies that stormpy ships.

Not part of CI (it needs `pip install stormpy`; checked with stormpy 2.0.0). Run from the workspace root after
`cargo build --release`:

    python3 scripts/storm_real_models.py [--out DIR] [--repeats 3] [--lcmdp target/release/lcmdp]

For each case it builds the PRISM model with Storm (every label, reward model and choice label kept), exports it
to DRN, writes a matching experiment file, and times, on the same query:
- Storm: `stormpy.model_checking` of the multi-objective (or single-objective) query on the built model, with
  each of the min-max methods VALUE_ITERATION, Storm's default and POLICY_ITERATION (skipped where value
  iteration took more than 0.5 s: on coin2_16 policy iteration took 12x longer); building and exporting the model
  are not counted. The time quoted is the fastest method whose value agrees with lcmdp's certified value
  to 1e-4 relative (Storm's multi-objective precision is about 1e-4 by default), the median of the repeats.
- lcmdp: `lcmdp run EXP --quiet --no-figures` (auto method, certified answers only), the median of the repeats
  of report.json's timings after reading the model: automata + product + prune + solve + evaluation (the DRN
  parse is not counted, as Storm's model build is not), and the process's wall time for reference.
Prints a Markdown table (the one in docs/benchmarks.md, "Real models").
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time

import stormpy
import stormpy.developer as dev
import stormpy.examples.files as files

from export_prism_cases import build_full  # this folder is on sys.path when the script runs

MDP = os.path.join(files.testfile_dir, "mdp")


def read(name):
    return open(os.path.join(MDP, name)).read()


def coin(k):
    text = re.sub(r"const int K=\d+;", f"const int K={k};", read("coin2-2.nm"))
    text = text.replace("\t[] (pc1=", "\t[w1] (pc1=")
    text = text.replace("process1[pc1=pc2,coin1=coin2]", "process1[pc1=pc2,coin1=coin2,w1=w2]")
    return text + '\nrewards "work1"\n\t[w1] true : 1;\nendrewards\nlabel "heads" = pc1=3 & pc2=3 & coin1=1 & coin2=1;\n'


def firewire():
    text = read("firewire.nm").replace("const int delay;", "const int delay=3;")
    return text.replace("const double fast;", "const double fast=0.5;") + '\nlabel "node1_root" = s1=8 & s2=7;\n'


def slipgrid():
    text = read("slipgrid.nm").replace("rewards\n", 'rewards "steps"\n', 1)
    return text + '\nrewards "east"\n\t[east] true : 1;\nendrewards\n'


# name: (program, goal label, objective (sense, cost), bounds [(cost, max)], specs [(ltl, Storm path, p)])
CASES = {
    "coin2_16": (lambda: coin(16), "finished", ("min", "steps"), [("work1", 1000)], [("F heads", 'F "heads"', 0.505)]),
    "coin2_32": (lambda: coin(32), "finished", ("min", "steps"), [("work1", 7000)], [("F heads", 'F "heads"', 0.502)]),
    "firewire": (firewire, "elected", ("max", "time"), [("time_sending", 5)], [("F node1_root", 'F "node1_root"', 0.6)]),
    "csma2_2": (lambda: read("csma2-2.nm"), "all_delivered", ("min", "time"), [],
                [("!collision_max_backoff U all_delivered", '!"collision_max_backoff" U "all_delivered"', 0.8)]),
    "leader4": (lambda: read("leader4.nm"), "elected", ("min", "rounds"), [], []),
    "slipgrid": (slipgrid, "goal", ("min", "steps"), [("east", 5)], [("F pickup", 'F "pickup"', 0.5)]),
    "two_dice": (lambda: read("two_dice.nm"), "done", ("min", "coinflips"), [], [("F seven", 'F "seven"', 0.15)]),
}


def storm_query(goal, objective, bounds, specs):
    sense, cost = objective
    parts = [f'R{{"{cost}"}}{sense}=? [F "{goal}"]']
    parts += [f'R{{"{c}"}}<={m} [F "{goal}"]' for c, m in bounds]
    parts += [f'P>={p} [{path}]' for _, path, p in specs]
    return parts[0] if len(parts) == 1 else "multi(" + ", ".join(parts) + ")"


def toml(name, goal, objective, bounds, specs):
    sense, cost = objective
    lines = [f"# {name}: exported by scripts/storm_real_models.py", "[model]", f'drn = "{name}.drn"',
             f'goal_label = "{goal}"', ""]
    for k, (ltl, _, p) in enumerate(specs):
        lines += ["[[spec]]", f'ltl = "{ltl}"', f"min_probability = {p}", f'name = "spec{k}"', ""]
    if not specs:
        lines += ["[[spec]]", 'ltl = "true"', "min_probability = 0.0", 'name = "none"', ""]
    lines += ["[objective]", f'{"minimize" if sense == "min" else "maximize"} = "{cost}"', ""]
    for c, m in bounds:
        lines += ["[[bound]]", f'cost = "{c}"', f"max = {float(m)}", ""]
    lines += ["[simulation]", "trajectories = 0", ""]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="/tmp/lcmdp_real_models")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--lcmdp", default="target/release/lcmdp")
    ap.add_argument("--cases", default=",".join(CASES))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for name in args.cases.split(","):
        program_text, goal, objective, bounds, specs = CASES[name]
        source = os.path.join(args.out, f"{name}.nm")
        open(source, "w").write(program_text())
        program, model = build_full(source)
        # 17 significant digits: Storm's default of 10 rounds the probabilities (by up to about 1e-10).
        drn_options = dev.DirectEncodingExporterOptions()
        drn_options.output_precision = 17
        dev.export_sparse_model_as_drn(model, os.path.join(args.out, f"{name}.drn"), drn_options)
        exp = os.path.join(args.out, f"{name}.toml")
        open(exp, "w").write(toml(name, goal, objective, bounds, specs))
        # lcmdp.
        ours_t, walls, report = [], [], None
        for r in range(args.repeats):
            out = os.path.join(args.out, f"{name}_out")
            t0 = time.perf_counter()
            run = subprocess.run([args.lcmdp, "run", exp, "--quiet", "--no-figures", "--out", out],
                                 capture_output=True, text=True)
            walls.append(time.perf_counter() - t0)
            if run.returncode != 0:
                sys.exit(f"error: {name}: lcmdp exited {run.returncode}: {run.stderr.strip()}")
            report = json.load(open(os.path.join(out, "report.json")))
            t = report["timings"]
            ours_t.append(sum(t[k] for k in ("automata", "product", "prune", "solve", "evaluation")))
        ours = report["certificate"]["objective"]
        method = report["lp"]["method"]
        # Storm.
        prop = stormpy.parse_properties(storm_query(goal, objective, bounds, specs), program)[0]
        best = None
        vi_seconds = None
        for m in ("VALUE_ITERATION", "DEFAULT", "POLICY_ITERATION"):
            if m == "POLICY_ITERATION" and vi_seconds is not None and vi_seconds > 0.5:
                print(f"{name}: Storm POLICY_ITERATION skipped (value iteration took {vi_seconds:.1f} s; policy "
                      "iteration took 12x longer on coin2_16)", file=sys.stderr)
                continue
            env = stormpy.Environment()
            if m != "DEFAULT":
                mm = env.solver().min_max()
                mm.method = getattr(type(mm.method), m)
            times, value = [], None
            for r in range(args.repeats):
                t0 = time.perf_counter()
                res = stormpy.model_checking(model, prop, environment=env)
                times.append(time.perf_counter() - t0)
                value = res.get_value(model.initial_states[0])
            rel = abs(value - ours) / max(1.0, abs(ours))
            t = statistics.median(times)
            if m == "VALUE_ITERATION":
                vi_seconds = t
            print(f"{name}: Storm {m}: {value!r} in {t:.4f} s (rel. diff {rel:.1e})", file=sys.stderr)
            if rel <= 1e-4 and (best is None or t < best[0]):
                best = (t, m, value, rel)
        ours_s = statistics.median(ours_t)
        print(f"{name}: lcmdp {method} {ours!r} in {ours_s:.4f} s (wall {statistics.median(walls):.3f} s)",
              file=sys.stderr)
        rows.append((name, model.nr_states, model.nr_choices, ours_s, statistics.median(walls), method, ours, best))
    print("| model | states | choices | lcmdp s (wall s) | lcmdp method | Storm s (method) | Storm / lcmdp | "
          "lcmdp value (certified) | Storm value | relative difference |")
    print("|---|---:|---:|---:|---|---:|---:|---:|---:|---:|")
    for name, n, c, ours_s, wall, method, ours, best in rows:
        if best is None:
            print(f"| {name} | {n} | {c} | {ours_s:.4f} ({wall:.3f}) | {method} | no method agreed | | {ours:.10g} | | |")
            continue
        t, m, value, rel = best
        print(f"| {name} | {n} | {c} | {ours_s:.4f} ({wall:.3f}) | {method} | {t:.4f} ({m.lower()}) | "
              f"{t / ours_s:.1f}x | {ours:.10g} | {value:.10g} | {rel:.1e} |")


if __name__ == "__main__":
    main()
