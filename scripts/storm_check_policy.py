#!/usr/bin/env python3
"""Development-only check: Storm evaluates the policy that lcmdp returned (stormpy, from PyPI).

Usage:
    cargo run --release -- run EXPERIMENT.toml --export-induced --out DIR
    python3 scripts/storm_check_policy.py DIR [--tol 1e-6] [--timeout 900] [--modes exact,sound,default]

DIR/induced.drn is the Markov chain the optimal policy induces on the product (a DTMC: the costs are state
rewards, the accepting states of spec <name> are labelled `accepting_<name>`, the goal states `goal`).
With Storm's sparse DTMC engine the script computes, from the initial states,
  - for every spec in DIR/report.json:  P=? [F "accepting_<name>"]
  - for every cost of the model:        R{"<cost>"}=? [F "goal"]
(the chain is absorbing and its goal states have zero reward, so [F "goal"] is the total reward [C]; unlike
[C], it is infinite if the goal were not reached almost surely, which is itself a check), and compares them
with the report's exact evaluation (`evaluation.specs.<name>.probability`, `evaluation.costs.<cost>`).

Modes, tried in this order for every number that is not known yet:
  exact    the chain read with rational numbers (the decimals of the file, exactly) and solved exactly;
  sound    doubles, sound value iteration (Storm's default for doubles), to relative precision --precision;
  default  doubles, Storm's unsound default solver (Jacobi), to relative precision --precision.
Each mode runs in its own process with --timeout seconds (model building included); the numbers it did not
produce in time, or failed on, fall to the next mode. The table says which mode gave each number.
With several initial states (DRN reads them as a uniform distribution) the values are averaged.

Exits 0 if every number agrees within --tol (relative: |ours - storm| / max(|ours|, |storm|, 1e-12)), 1 if some
number differs, 2 if Storm gave no number for some quantity. Not part of CI: stormpy is large and optional.
"""
import argparse
import json
import multiprocessing as mp
import queue as queue_mod
import sys
import time

import stormpy

MODES = ("exact", "sound", "default")


def environment(mode, precision):
    if mode == "exact":
        return stormpy.environments.exact()
    env = stormpy.environments.sound() if mode == "sound" else stormpy.Environment()
    env.solver().native().precision = stormpy.Rational(repr(precision))
    return env


def worker(mode, path, queries, precision, out):
    """Builds the chain and checks `queries` [(key, formula)], putting one message per event on `out`."""
    try:
        t = time.time()
        model = stormpy.build_model_from_drn[stormpy.Rational if mode == "exact" else float](path)
        out.put(("built", mode, time.time() - t, model.nr_states, model.nr_transitions))
        env = environment(mode, precision)
        inits = list(model.initial_states)
    except Exception as e:  # noqa: BLE001 - any failure of Storm moves on to the next mode
        out.put(("failed", mode, f"{type(e).__name__}: {e}"))
        return
    for key, formula in queries:
        t = time.time()
        try:
            prop = stormpy.parse_properties(formula)[0]
            res = stormpy.model_checking(model, prop, only_initial_states=True, environment=env)
            vals = [res.get_value(s) for s in inits]
            if mode == "exact":
                total = vals[0]
                for v in vals[1:]:
                    total = total + v
                exact = total / stormpy.Rational(len(vals))
                value, text = float(exact), str(exact)
            else:
                value, text = sum(float(v) for v in vals) / len(vals), None
            out.put(("value", key, value, text, mode, time.time() - t))
        except Exception as e:  # noqa: BLE001
            out.put(("error", key, mode, f"{type(e).__name__}: {e}"))
    out.put(("done", mode))


def run_mode(mode, path, queries, precision, timeout, results, log):
    ctx = mp.get_context("fork")
    out = ctx.Queue()
    proc = ctx.Process(target=worker, args=(mode, path, queries, precision, out), daemon=True)
    start = time.time()
    proc.start()
    finished = False
    while not finished:
        left = timeout - (time.time() - start)
        if left <= 0:
            log.append(f"{mode}: stopped after the time limit of {timeout:.0f} s")
            break
        try:
            msg = out.get(timeout=min(left, 5.0))
        except queue_mod.Empty:
            if not proc.is_alive() and out.empty():
                log.append(f"{mode}: Storm's process ended without an answer (exit code {proc.exitcode})")
                break
            continue
        kind = msg[0]
        if kind == "built":
            log.append(f"{mode}: chain built in {msg[2]:.2f} s ({msg[3]} states, {msg[4]} transitions)")
        elif kind == "failed":
            log.append(f"{mode}: failed: {msg[2]}")
            finished = True
        elif kind == "value":
            _, key, value, text, m, seconds = msg
            results[key] = {"value": value, "text": text, "mode": m, "seconds": seconds}
        elif kind == "error":
            log.append(f"{mode}: {msg[1]}: {msg[3]}")
        elif kind == "done":
            finished = True
    if proc.is_alive():
        proc.terminate()
    proc.join()
    log.append(f"{mode}: {time.time() - start:.2f} s in all")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", help="the output folder of `lcmdp run ... --export-induced`")
    ap.add_argument("--tol", type=float, default=1e-6, help="relative tolerance (default 1e-6)")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mode (default 900)")
    ap.add_argument("--precision", type=float, default=1e-10,
                    help="relative precision of the sound and default solvers (default 1e-10)")
    ap.add_argument("--modes", default=",".join(MODES), help="modes to try, in order (default exact,sound,default)")
    args = ap.parse_args()
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    if any(m not in MODES for m in modes):
        sys.exit(f"error: --modes: expected a list of {', '.join(MODES)}, found '{args.modes}'")

    report = json.load(open(f"{args.dir}/report.json"))
    if report.get("schema_version") != 1:
        sys.exit(f"error: {args.dir}/report.json: expected schema_version 1 (rerun lcmdp run)")
    evaluation = report.get("evaluation")
    if not evaluation:
        sys.exit(f"error: {args.dir}/report.json has no evaluation (the solve was not optimal)")
    path = f"{args.dir}/induced.drn"
    objective = report["experiment"]["objective"]["cost"]

    # (key, label for the table, Storm's formula, our value)
    checks = []
    for s in report["experiment"]["specs"]:
        name = s["name"]
        checks.append((f"spec:{name}", f"Pr({name})", f'P=? [F "accepting_{name}"]',
                       evaluation["specs"][name]["probability"]))
    for cost in report["model"]["costs"]:
        token = "".join("_" if c.isspace() else c for c in cost)  # as the DRN writer names reward models
        label = f"E[{cost}]" + (" (objective)" if cost == objective else "")
        checks.append((f"cost:{cost}", label, f'R{{"{token}"}}=? [F "goal"]', evaluation["costs"][cost]))

    results, log = {}, []
    for mode in modes:
        todo = [(key, formula) for key, _, formula, _ in checks if key not in results]
        if not todo:
            break
        run_mode(mode, path, todo, args.precision, args.timeout, results, log)

    for line in log:
        print(line)
    print(f"{'quantity':<22} {'ours (lcmdp)':>22} {'Storm':>22}  {'mode':<8} {'rel. diff':>9} {'time':>9}")
    worst, missing = 0.0, []
    for key, label, formula, ours in checks:
        r = results.get(key)
        if r is None:
            missing.append(label)
            print(f"{label:<22} {ours:>22.15g} {'(no answer)':>22}")
            continue
        storm = r["value"]
        rel = abs(ours - storm) / max(abs(ours), abs(storm), 1e-12)
        worst = max(worst, rel)
        flag = "" if rel <= args.tol else "  <-- differs"
        print(f"{label:<22} {ours:>22.15g} {storm:>22.15g}  {r['mode']:<8} {rel:>9.1e} {r['seconds']:>7.2f} s{flag}")
        if r["text"] is not None and len(r["text"]) <= 80:
            print(f"{'':<22} {'exactly':>22} {r['text']:>22}")
    print(f"worst relative difference: {worst:.1e} (tolerance {args.tol:g})")
    if missing:
        print(f"NO ANSWER from Storm for: {', '.join(missing)}")
        sys.exit(2)
    ok = worst <= args.tol
    print("AGREE" if ok else "DISAGREE")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
