#!/usr/bin/env python3
"""Development-only check of chance bounds (issue 25) against Storm's reward-bounded multi-objective model
checking (stormpy 2.0, outside CI).

Usage:
    python3 scripts/storm_chance.py EXPERIMENT.toml [--lcmdp PATH] [--out DIR] [--method lp] [--counter-product]
                                               [--size ROWS,COLS]

Runs `lcmdp run EXPERIMENT.toml` (which counts the budgets in its own product: the budget counters), then the
same experiment with its `[[chance]]` tables and `within` budgets removed and `--export-product` (the product
of the model with the specs' DFAs only, accepting states labelled `accepting_<spec>`), and asks Storm, on that
product, with Storm's own treatment of reward bounds:

    multi(R{"<objective>"}min=? [F "goal"],
          R{"<bound cost>"}<=B [C] ...,                        # expectation bounds
          P>=p [F "accepting_<spec>"] ...,                     # specs
          P>=p [F{"<cost>"}<=budget "accepting_<spec>"] ...,   # specs within a budget
          P>=q [F{"<cost>"}<=budget "goal"] ...)               # chance bounds

(the accepting states are goal states, which absorb, so "reach an accepting state with the cost at most the
budget" is "the spec holds and the total is within the budget"). Prints both optima and their relative
difference; exit 0 when they agree to 1e-4 (Storm's default precision), 1 otherwise, 2 when Storm fails.

With `--counter-product`, Storm gets lcmdp's own product instead (`--export-product` of the experiment as it is,
budget counters included: goal states within a chance bound's budget are labelled `within_<name>`, and a spec
within a budget is accepted only within it), with the chance bounds as plain reachability:

    multi(R{"<objective>"}min=? [F "goal"], ..., P>=p [F "accepting_<spec>"] ..., P>=q [F "within_<name>"] ...)

That checks the LP's optimum on the counter product with Storm's multi-objective engine (not the counter's
construction, which the reward-bounded query checks), and it answers where the reward-bounded query does not.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time


def strip_budgets(text):
    """The experiment without its [[chance]] tables and `within = ...` lines."""
    out, skip = [], False
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("[[chance]]"):
            skip = True
            continue
        if skip and s.startswith("["):
            skip = False
        if skip:
            continue
        if re.match(r"^within\s*=", s):
            continue
        out.append(line)
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("experiment")
    ap.add_argument("--lcmdp", default="target/release/lcmdp")
    ap.add_argument("--out", default=None)
    ap.add_argument("--method", default=None)
    ap.add_argument("--counter-product", action="store_true")
    ap.add_argument("--size", default=None, help="passed to lcmdp run (ROWS,COLS): the experiment rescaled")
    ap.add_argument("--storm-method", default=None,
                    help="Storm's min-max method (value_iteration, policy_iteration, linear_programming, "
                         "topological, optimistic_value_iteration, ...): its environment's minmax method")
    args = ap.parse_args()
    import stormpy

    out = args.out or tempfile.mkdtemp(prefix="storm-chance-")
    extra = ["--method", args.method] if args.method else []
    extra += ["--size", args.size] if args.size else []
    chance_dir = os.path.join(out, "chance")
    export = ["--export-product"] if args.counter_product else []
    subprocess.run([args.lcmdp, "run", args.experiment, "--quiet", "--no-figures", "--no-policy", "--out", chance_dir]
                   + extra + export, check=False)
    report = json.load(open(os.path.join(chance_dir, "report.json")))
    exp = report["experiment"]
    if args.counter_product:
        return ask(stormpy, os.path.join(chance_dir, "product.drn"), report, exp, counters=True,
                   method=args.storm_method)
    plain_toml = os.path.join(os.path.dirname(os.path.abspath(args.experiment)), ".storm_chance_plain.toml")
    with open(args.experiment) as f:
        text = f.read()
    with open(plain_toml, "w") as f:
        f.write(strip_budgets(text))
    plain_dir = os.path.join(out, "plain")
    try:
        subprocess.run([args.lcmdp, "run", plain_toml, "--quiet", "--no-figures", "--no-policy", "--export-product",
                        "--out", plain_dir] + extra, check=False)
    finally:
        os.remove(plain_toml)
    return ask(stormpy, os.path.join(plain_dir, "product.drn"), report, exp, counters=False,
               method=args.storm_method)


def within_label(name):
    """planner::within_label: the chance bound's name made an identifier (`length<=150` -> `within_length_le_150`)."""
    s = name.replace("<=", "_le_")
    return "within_" + "".join(ch if (ch.isascii() and ch.isalnum()) or ch == "_" else "_" for ch in s)


def ask(stormpy, drn, report, exp, counters, method=None):
    """Storm's multi-objective check of the experiment's query on the product `drn`; prints and exits."""
    product = stormpy.build_model_from_drn(drn)
    init = product.initial_states[0]
    sense = "min" if exp["objective"]["sense"] == "minimize" else "max"
    parts = [f'R{{"{exp["objective"]["cost"]}"}}{sense}=? [F "goal"]']
    parts += [f'R{{"{b["cost"]}"}}<={b["max"]} [C]' for b in exp["bounds"]]
    for s in exp["specs"]:
        w = s.get("within")
        bound = f'{{"{w["cost"]}"}}<={w["budget"]}' if w and not counters else ""
        parts.append(f'P>={s["min_probability"]} [F{bound} "accepting_{s["name"]}"]')
    for name, c in report.get("chance", {}).items():
        b = c["budget"]
        if counters:
            parts.append(f'P>={c["min_probability"]} [F "{within_label(name)}"]')
        else:
            parts.append(f'P>={c["min_probability"]} [F{{"{b["cost"]}"}}<={b["budget"]} "goal"]')
    query = "multi(" + ", ".join(parts) + ")"
    what = "with" if counters else "without"
    print(f"product {what} the counters: {product.nr_states} states, {product.nr_choices} choices")
    print(f"query: {query}")
    t = time.time()
    try:
        env = stormpy.Environment()
        minmax = env.solver().min_max()
        if method:
            minmax.method = getattr(type(minmax.method), method)
        print(f"storm's min-max method: {minmax.method}")
        result = stormpy.model_checking(product, stormpy.parse_properties(query)[0], environment=env)
    except Exception as e:  # Storm's own errors
        print(f"storm failed: {e}")
        sys.exit(2)
    storm = result.get_value(init)
    print(f"storm: {storm} ({time.time() - t:.2f} s)")
    ours = report["lp"]["objective"]
    cert = report.get("certificate") or {}
    print(f"lcmdp: {ours} (outcome {report['outcome']}, certified lower bound {cert.get('lower_bound')}, "
          f"product {report['product']['states_built']} states, solve {report['timings']['solve']:.2f} s)")
    if ours is None or storm is None:
        print("DISAGREE" if (ours is None) != (storm is None) else "AGREE (both infeasible)")
        sys.exit(0 if (ours is None) == (storm is None) else 1)
    rel = abs(storm - ours) / max(1.0, abs(ours))
    print(f"relative difference: {rel:.2e}")
    print("AGREE" if rel < 1e-4 else "DISAGREE")
    sys.exit(0 if rel < 1e-4 else 1)


if __name__ == "__main__":
    main()
