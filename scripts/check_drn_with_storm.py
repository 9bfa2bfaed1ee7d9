#!/usr/bin/env python3
"""DEV-ONLY check of the DRN reader/writer (crates/lcmdp/src/drn.rs) against Storm, through stormpy.

Not part of the test suite: it needs `pip install stormpy` (checked with stormpy 2.0.0). Run from the
workspace root:

    python3 scripts/check_drn_with_storm.py

1. Storm exports a few PRISM models to DRN (`storm_*.drn`: MDP with choice labels, state and action rewards
   and a quoted label; the same without choice labels; a DTMC with 1/3; an exact-arithmetic export with
   rationals).
2. The ignored test `drn_storm_dump` writes random models with our writer (`ours_*.drn`) and reads Storm's
   files with our reader; both give plain-text summaries.
3. Storm reads every file; the script rebuilds the summary from Storm's model (goal-state actions dropped,
   state rewards folded into action costs, as our semantics say) and compares line by line.
"""

import os
import subprocess
import sys
import tempfile

import stormpy
import stormpy.developer as dev
from stormpy.core._building import DirectEncodingParserOptions

PROGRAMS = {
    "mdp": """mdp
module m
  s : [0..3] init 0;
  [up] s=0 -> 0.5:(s'=1) + 0.5:(s'=2);
  [down] s=0 -> 0.25:(s'=0) + 0.75:(s'=3);
  [fwd] s=1 -> (s'=3);
  [] s>=2 -> true;
endmodule
rewards "risk"
  [up] true : 1.5;
  s=1 : 0.25;
endrewards
rewards "length"
  [up] true : 1;
  [down] true : 1;
  [fwd] true : 2;
endrewards
label "goal" = s>=2;
label "A" = s=0;
label "B" = s=1;
""",
    "dtmc": """dtmc
module m
  s : [0..3] init 0;
  [] s=0 -> 1/3:(s'=1) + 1/3:(s'=2) + 1/3:(s'=3);
  [] s=1 -> 0.1:(s'=0) + 0.9:(s'=3);
  [] s>=2 -> true;
endmodule
label "goal" = s>=2;
""",
}


def export_storm_files(d):
    for name, text in PROGRAMS.items():
        path = os.path.join(d, name + ".prism")
        with open(path, "w") as f:
            f.write(text)
        prog = stormpy.parse_prism_program(path)
        opts = stormpy.BuilderOptions(build_full=True)
        opts.set_build_choice_labels(True)
        opts.set_build_all_labels()
        opts.set_build_all_reward_models(True)
        model = stormpy.build_model(prog, options=opts)
        dev.export_sparse_model_as_drn(model, os.path.join(d, f"storm_{name}_labels.drn"), dev.DirectEncodingExporterOptions())
        plain = stormpy.build_model(prog)
        dev.export_sparse_model_as_drn(plain, os.path.join(d, f"storm_{name}_plain.drn"), dev.DirectEncodingExporterOptions())
        try:  # exact arithmetic: Storm writes rationals such as 1/3
            exact = stormpy.build_model[stormpy.Rational](prog, options=opts)
            dev.export_sparse_model_as_drn(exact, os.path.join(d, f"storm_{name}_exact.drn"), dev.DirectEncodingExporterOptions())
        except Exception as e:  # noqa: BLE001 - optional
            print(f"(no exact export for {name}: {e})")


def storm_summary(path):
    """The summary of our format, computed from Storm's reading of the file."""
    opts = DirectEncodingParserOptions()
    opts.build_choice_labeling = True
    m = stormpy.build_model_from_drn(path, options=opts)
    goal = {s for s in range(m.nr_states) if "goal" in m.labeling.get_labels_of_state(s)}
    names = list(m.reward_models.keys())
    lines = {"states": str(m.nr_states), "initial": " ".join(str(s) for s in sorted(m.initial_states))}
    body = []
    for s in m.states:
        body.append(f"labels {s.id} " + "|".join(sorted(m.labeling.get_labels_of_state(s.id))))
        if s.id in goal:
            continue
        for a in s.actions:
            c = m.transition_matrix.get_row_group_start(s.id) + a.id
            labs = sorted(m.choice_labeling.get_labels_of_choice(c)) if m.has_choice_labeling() else []
            action = "_".join(labs) if labs else "__NOLABEL__"
            costs = {}
            for n in names:
                rm = m.reward_models[n]
                v = 0.0
                if rm.has_state_rewards:
                    v += float(rm.state_rewards[s.id])
                if rm.has_state_action_rewards:
                    v += float(rm.state_action_rewards[c])
                costs[n] = v
            succ = sorted((t.column, float(t.value)) for t in a.transitions)
            body.append((s.id, action, costs, succ))
    return lines, names, body


def parse_ours(path):
    lines, body, names = {}, [], []
    with open(path) as f:
        for raw in f:
            raw = raw.rstrip("\n")
            key, _, rest = raw.partition(" ")
            if key in ("states", "initial"):
                lines[key] = rest
            elif key == "costs":
                names = rest.split()
            elif key == "labels":
                body.append(raw)
            elif key == "choice":
                s, action, rest = rest.split(" ", 2)
                cost_str, _, succ_str = rest.partition("] ")
                vals = [float(x) for x in cost_str.lstrip("[").rstrip("]").split(",") if x]
                succ = [(int(t), float(p)) for t, p in (x.split(":") for x in succ_str.split())]
                body.append((int(s), action, dict(zip(names, vals)), succ))
            elif key == "error":
                raise RuntimeError(raw)
    return lines, names, body


def compare(drn, summary):
    ours_lines, ours_names, ours_body = parse_ours(summary)
    storm_lines, storm_names, storm_body = storm_summary(drn)
    problems = []
    if ours_lines != storm_lines:
        problems.append(f"header: ours {ours_lines} storm {storm_lines}")
    if sorted(ours_names) != sorted(storm_names):
        problems.append(f"costs: ours {ours_names} storm {storm_names}")
    # Storm adds a 'deadlock' label that no state carries and 'init'; per-state label sets must agree.
    if len(ours_body) != len(storm_body):
        problems.append(f"{len(ours_body)} summary lines, storm {len(storm_body)}")
    for a, b in zip(ours_body, storm_body):
        if not same(a, b):
            problems.append(f"ours {a}\n      storm {b}")
    return problems


def close(x, y):
    # Storm 2.0 reads doubles through exact rationals and converts back by truncation (GMP's mpq_get_d), so
    # a value can come back 1 ulp below the shortest round-trip decimal we wrote: allow a relative 1e-15.
    return x == y or abs(x - y) <= 1e-15 * max(abs(x), abs(y))


def same(a, b):
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    (sa, aa, ca, ta), (sb, ab, cb, tb) = a, b
    if (sa, aa) != (sb, ab) or ca.keys() != cb.keys() or len(ta) != len(tb):
        return False
    if not all(close(ca[k], cb[k]) for k in ca):
        return False
    return all(t1 == t2 and close(p1, p2) for (t1, p1), (t2, p2) in zip(ta, tb))


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory() as d:
        export_storm_files(d)
        env = dict(os.environ, LCMDP_DRN_DIR=d)
        subprocess.run(
            ["cargo", "test", "-q", "-p", "lcmdp", "--test", "tests", "drn_storm_dump", "--", "--ignored"],
            cwd=root, env=env, check=True,
        )
        failures = 0
        files = sorted(f for f in os.listdir(d) if f.endswith(".drn"))
        for f in files:
            problems = compare(os.path.join(d, f), os.path.join(d, f[:-4] + ".summary"))
            status = "ok" if not problems else "MISMATCH"
            print(f"{f}: {status}")
            for p in problems[:5]:
                print("   ", p)
            failures += bool(problems)
        print(f"{len(files) - failures}/{len(files)} files agree between lcmdp and Storm")
        sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
