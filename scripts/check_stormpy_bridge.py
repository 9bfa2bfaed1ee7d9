#!/usr/bin/env python3
"""DEV-ONLY: Storm checks the stormpy bridge of the Python package (lcmdp.from_stormpy, Plan.to_stormpy).

Not part of CI (Storm's model checking stays out of it; CI's python/tests/test_stormpy.py only builds stormpy
models and compares arrays). Needs stormpy (checked with 2.0.0) and the lcmdp package installed:

    CARGO_TARGET_DIR="$PWD/target" pip install ./python && pip install stormpy==2.0.0
    python3 scripts/check_stormpy_bridge.py [--tol 1e-6]

For each case (PRISM models stormpy ships, built in memory, no file written):
1. Storm's own value of the query on the stormpy model (a multi-objective query, or Rmin/Rmax), against the
   planner's certified objective on `lcmdp.from_stormpy(model)`;
2. the plan's induced chain as a stormpy DTMC (`plan.to_stormpy()`), every formula of `plan.storm_properties()`
   checked by Storm's sparse engine in sound mode (relative precision 1e-10), against the plan's own exact
   evaluation (`plan.evaluation`).
Prints one line per number with the relative difference; exits 1 if an induced-chain number differs by more
than --tol (1e-9) or an objective from Storm's query by more than --objective-tol (1e-4: Storm's own default
precision for multi-objective queries).
"""

import argparse
import importlib.util
import os
import sys
import time

import stormpy
import stormpy.examples.files as files

import lcmdp

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# The PRISM program and its model built with every label, reward model and choice label (this folder is on
# sys.path when the script runs).
from export_prism_cases import build_full as build  # noqa: E402


def shipped(name, tmp):
    """A case of scripts/export_prism_cases.py (the programs of configs/coin2_16.toml and firewire.toml)."""
    spec = importlib.util.spec_from_file_location("export_prism_cases", os.path.join(ROOT, "scripts", "export_prism_cases.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    case = module.CASES[name]
    path = os.path.join(tmp, f"{name}.nm")
    with open(path, "w") as f:
        f.write(case["program"]())
    return path, case["goal"], case["query"]


def cases(tmp):
    mdp = os.path.join(files.testfile_dir, "mdp")
    coin, coin_goal, coin_query = shipped("coin2_16", tmp)
    fw, fw_goal, fw_query = shipped("firewire", tmp)
    return [
        dict(name="coin2_16", path=coin, goal=coin_goal, storm=coin_query,
             plan=dict(objective={"minimize": "steps"}, specs=[("heads", "F heads", 0.505, "ltl")], bounds={"work1": 1000})),
        dict(name="firewire", path=fw, goal=fw_goal, storm=fw_query,
             plan=dict(objective={"maximize": "time"}, specs=[("node1_root", "F node1_root", 0.6, "ltl")],
                       bounds={"time_sending": 5})),
        dict(name="csma2-2", path=os.path.join(mdp, "csma2-2.nm"), goal="all_delivered",
             storm='multi(R{"time"}min=? [F "all_delivered"], P<=0.2 [F "collision_max_backoff"])',
             plan=dict(objective="time", specs=[("no_backoff", "G !collision_max_backoff", 0.8, "ltl")])),
        dict(name="leader4", path=os.path.join(mdp, "leader4.nm"), goal="elected", storm='Rmin=? [F "elected"]',
             plan=dict(objective="rounds", specs=[("elected", ".*{elected}", 1.0, "regex")])),
        dict(name="two_dice", path=os.path.join(mdp, "two_dice.nm"), goal="done",
             storm='multi(R{"coinflips"}min=? [F "done"], P>=0.02 [F "twelve"])',
             plan=dict(objective="coinflips", specs=[("twelve", ".*{twelve}.*", 0.02, "regex")])),
        dict(name="die (DTMC)", path=files.prism_dtmc_die, goal="done", storm='R=? [F "done"]',
             plan=dict(objective="coin_flips", specs=[("six", "F six", 0.0, "ltl")])),
    ]


def storm_value(model, program, query):
    prop = stormpy.parse_properties(query, program)[0]
    result = stormpy.model_checking(model, prop)
    if result.is_qualitative():
        sys.exit(f"error: Storm answers {query} qualitatively ({result}): the query is not achievable")
    return result.get_value(model.initial_states[0])


def sound():
    env = stormpy.environments.sound()
    env.solver().native().precision = stormpy.Rational("1e-10")
    return env


def rel(a, b):
    return abs(a - b) / max(abs(a), abs(b), 1e-12)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tol", type=float, default=1e-9, help="induced DTMC vs the evaluation (default 1e-9)")
    ap.add_argument("--objective-tol", type=float, default=1e-4,
                    help="objective vs Storm's query, whose default precision is about 1e-4 for multi-objective "
                         "queries and 1e-6 for the others (default 1e-4)")
    ap.add_argument("--tmp", default="/tmp/lcmdp_check_stormpy_bridge")
    args = ap.parse_args()
    os.makedirs(args.tmp, exist_ok=True)
    worst, worst_objective = 0.0, 0.0
    print(f"stormpy {stormpy.__version__}, lcmdp {lcmdp.__version__}")
    for case in cases(args.tmp):
        program, model = build(case["path"])
        t = time.time()
        m = lcmdp.from_stormpy(model, goal=case["goal"])
        t_in = time.time() - t
        t = time.time()
        plan = lcmdp.plan(m, simulation={"trajectories": 0}, **case["plan"])
        t_plan = time.time() - t
        storm = storm_value(model, program, case["storm"])
        ours = plan.evaluation.costs[m.cost_names[0] if isinstance(case["plan"]["objective"], str) else
                                     list(case["plan"]["objective"].values())[0]]
        d = rel(ours, storm)
        print(f"{case['name']}: {model.nr_states} states, {model.nr_choices} choices; from_stormpy {t_in:.3f} s, "
              f"plan {t_plan:.3f} s, {plan.report['outcome']}")
        print(f"  objective: lcmdp {ours!r}, Storm {storm!r} ({case['storm']}), rel. diff {d:.1e}")
        worst_objective = max(worst_objective, d) if plan.certified else float("inf")
        t = time.time()
        dtmc = plan.to_stormpy()
        t_dtmc = time.time() - t
        env = sound()
        evaluation = plan.evaluation
        for key, formula in plan.storm_properties().items():
            kind, name = key.split(":", 1)
            prop = stormpy.parse_properties(formula)[0]
            value = stormpy.model_checking(dtmc, prop, environment=env).get_value(dtmc.initial_states[0])
            mine = evaluation.spec_probabilities[name] if kind == "spec" else evaluation.costs[name]
            d = rel(mine, value)
            worst = max(worst, d)
            print(f"  induced DTMC ({dtmc.nr_states} states, built in {t_dtmc:.3f} s) {formula}: Storm {value!r}, "
                  f"evaluation {mine!r}, rel. diff {d:.1e}")
    print(f"worst relative difference: objective vs Storm's query {worst_objective:.1e} (tolerance "
          f"{args.objective_tol:g}); induced DTMC vs evaluation {worst:.1e} (tolerance {args.tol:g})")
    sys.exit(0 if worst <= args.tol and worst_objective <= args.objective_tol else 1)


if __name__ == "__main__":
    main()
