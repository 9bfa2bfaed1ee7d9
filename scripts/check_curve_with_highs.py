#!/usr/bin/env python3
"""Development check: an exact trade-off curve (tradeoff.json of `lcmdp tradeoff`, method basis_walk) against
HiGHS's dual simplex, an independent vertex solver, with its right-hand-side ranging.

Usage: scripts/check_curve_with_highs.py CURVE_DIR EXPERIMENT.toml [--lcmdp target/release/lcmdp]
           [--size ROWS,COLS] [--pieces N] [--out DIR] [--tol-value 1e-6] [--tol-slope 1e-6] [--tol-position 1e-6]
       scripts/check_curve_with_highs.py --random SEED DIR [--states N] [--lcmdp ...]

`--random SEED DIR` first writes a seeded random model (DIR/random.drn: N states, 2 or 3 actions each, up to 3
successors, risk in [0, 1) and length in [1, 2), labels A to D, the last state the goal) and its experiment
(DIR/random.toml: least risk, the paper's task with probability >= 0.5 of its largest, a length budget, the
decomposition with gap tolerance 1e-10), computes the length curve (DIR/length) and the task curve (DIR/task) by
`lcmdp tradeoff`, and checks both as below.

Not part of CI: needs highspy (`python3 -m venv /tmp/venv-highs && /tmp/venv-highs/bin/pip install highspy`).

1. `lcmdp run EXPERIMENT --export-lp` writes the experiment's LP (lp.mps, the product and pruning the curve
   solved) at the experiment's own value of the varied parameter. The varied row is `bound_<cost>` (an `L` row
   whose right-hand side is the budget) or `reach_<name>` (a `G` row whose right-hand side is the probability
   minus the target's initial mass: the offset is read off the file). The LP's other rows do not depend on the
   parameter (the pruning does not depend on a bound's value; a probability of 1, a sure spec, is not checked).
2. For each checked piece `[from, to]` of the curve (all, or `--pieces N` evenly spread over them), the row's
   bound is set to the piece's midpoint and HiGHS's dual simplex solves the LP warm from the last basis. It
   compares
   - the optimal value with the piece's line at the midpoint (relative to max(1, |value|)),
   - the varied row's dual (the derivative of the value in the row's right-hand side, the same at every point
     of a basis' interval) with the piece's slope (relative to max(1, |slope|)),
   - the interval on which HiGHS's optimal basis stays optimal (`getRanging`, the row bound's down and up
     values) with the piece's ends (relative to max(1, |x|)). A basis interval can be shorter than the piece
     (a degenerate vertex, whose next basis has the same slope; or kinks merged into the piece) but never
     longer than the breakpoint's certified kink interval (`within`) allows: shorter ends are counted as
     `inside`, not as deviations.
   With `--pieces N` each checked piece's right neighbour is checked too, and the breakpoint between them: its
   `within` claims a kink of V there, and HiGHS's bases at the two midpoints leave V linear outside
   `[hi_left, lo_right]`, so that interval must meet `within` and end before the right midpoint.
3. Prints one line per piece and a summary: the largest relative deviations in value, slope and breakpoint
   position, how many ends were inside, how many slopes lie within their stated bound (the piece's
   `slope_error`, `2 (gap + e) / width`; README) and how many breakpoints' kink intervals HiGHS allows. Exits 1
   when a value or a position deviates by more than its tolerance, a slope by more than --tol-slope and its
   bound, or a kink interval is contradicted; 2 on bad input.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile


def rel(a, b):
    return abs(a - b) / max(1.0, abs(a), abs(b))


def random_model(seed, n, out):
    """Writes out/random.drn and out/random.toml (see the usage); returns the toml's path."""
    import random

    rng = random.Random(seed)
    labels = ["A", "B", "C", "D"]
    lines = [f"// random model, seed {seed}, {n} states", "@type: MDP", "@parameters", "", "@reward_models",
             "risk length", "@nr_states", str(n)]
    body = []
    choices = 0
    for s in range(n):
        label = "D" if s == n - 1 else rng.choice(labels)
        head = f"state {s}" + (" init" if s == 0 else "") + (" goal" if s == n - 1 else "") + f" {label}"
        body.append(head)
        if s == n - 1:
            body += ["\taction stay [0, 0]", f"\t\t{s} : 1"]
            choices += 1
            continue
        for a in range(rng.choice([2, 3])):
            risk, length = round(rng.random(), 6), round(1 + rng.random(), 6)
            # One successor further on (towards the goal), up to two anywhere.
            succ = {rng.randrange(s + 1, n): None}
            for _ in range(rng.randrange(0, 3)):
                succ[rng.randrange(0, n)] = None
            ws = [rng.randint(1, 9) for _ in succ]
            body.append(f"\taction a{a} [{risk}, {length}]")
            for t, w in zip(succ, ws):
                body.append(f"\t\t{t} : {w}/{sum(ws)}")
            choices += 1
    lines += ["@nr_choices", str(choices), "@model"] + body
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "random.drn"), "w") as f:
        f.write("\n".join(lines) + "\n")
    toml = os.path.join(out, "random.toml")
    with open(toml, "w") as f:
        f.write(f"""# random model, seed {seed} (scripts/check_curve_with_highs.py --random)
[model]
drn = "random.drn"
goal_label = "goal"

[spec]
language = "(A+B+C)*D(D+C)*"
min_probability = 0.0
name = "task"

[objective]
minimize = "risk"

[[bound]]
cost = "length"
max = 1000.0

[solver]
method = "decomposition"
gap_tolerance = 1e-10

[simulation]
trajectories = 0
""")
    return toml


def run_random(args):
    out = args.random[1]
    toml = random_model(int(args.random[0]), args.states, out)
    lcmdp = args.lcmdp

    def tradeoff(key, lo, hi, name):
        d = os.path.join(out, name)
        # Exit status 1 with tradeoff.json written: a curve with warnings (an unsolved part), checked all the same.
        done = subprocess.run([lcmdp, "tradeoff", toml, "--vary", key, "--from", str(lo), "--to", str(hi), "--out",
                               d, "--quiet"])
        if done.returncode not in (0, 1) or not os.path.exists(os.path.join(d, "tradeoff.json")):
            raise SystemExit(f"error: lcmdp tradeoff {toml} --vary {key} failed")
        with open(os.path.join(d, "tradeoff.json")) as f:
            return d, json.load(f)["curve"]

    def checked(d, c):
        print(f"== {d}: method {c['method']}, {len(c.get('pieces') or [])} pieces, fallback {c.get('fallback')}")
        if c["method"] != "basis_walk":
            return 1
        sub = argparse.Namespace(**vars(args))
        sub.curve_dir, sub.experiment, sub.out = d, toml, os.path.join(d, "lp")
        return check(sub)

    # The task curve at a slack budget first (its end is the largest probability), checked on the file as it is.
    d_task, task = tradeoff("spec.task.min_probability", 0.0, 1.0, "task")
    codes = [checked(d_task, task)]
    pmax = (task.get("feasible") or [0, 0])[1]
    # The length curve with the task at half its largest probability, from below the boundary to beyond the
    # slack point.
    with open(toml) as f:
        text = f.read()
    with open(toml, "w") as f:
        f.write(text.replace("min_probability = 0.0", f"min_probability = {0.5 * pmax!r}"))
    d_len, length = tradeoff("bound.length", 0.0, 5.0 * args.states, "length")
    codes.append(checked(d_len, length))
    return max(codes)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("curve_dir", nargs="?", help="the folder of tradeoff.json")
    ap.add_argument("experiment", nargs="?", help="the experiment file the curve was computed on")
    ap.add_argument("--random", nargs=2, metavar=("SEED", "DIR"), help="a seeded random model instead (see above)")
    ap.add_argument("--states", type=int, default=30, help="states of the --random model")
    ap.add_argument("--lcmdp", default="target/release/lcmdp")
    ap.add_argument("--size", help="as `lcmdp run --size` (when the curve was computed at that size)")
    ap.add_argument("--method", help="as `lcmdp run --method`")
    ap.add_argument("--pieces", type=int, default=0, help="check N pieces evenly spread (default: all)")
    ap.add_argument("--out", help="where lcmdp run writes lp.mps (default: a temporary folder)")
    ap.add_argument("--tol-value", type=float, default=1e-6)
    ap.add_argument("--tol-slope", type=float, default=1e-6)
    ap.add_argument("--tol-position", type=float, default=1e-6)
    ap.add_argument("--eval-error", type=float, default=1e-10,
                    help="the columns' evaluation error (relative) in the slope bound 2 (gap + e) / width")
    ap.add_argument("--quiet", action="store_true", help="only the summary")
    args = ap.parse_args()
    try:
        import highspy  # noqa: F401
    except ImportError:
        print("error: highspy is not installed (pip install highspy)", file=sys.stderr)
        return 2
    if args.random:
        return run_random(args)
    if not (args.curve_dir and args.experiment):
        ap.error("CURVE_DIR and EXPERIMENT are required (or --random SEED DIR)")
    return check(args)


def check(args):
    import highspy

    path = os.path.join(args.curve_dir, "tradeoff.json")
    try:
        with open(path) as f:
            curve = json.load(f)["curve"]
    except (OSError, ValueError, KeyError) as e:
        print(f"error: {path}: {e}", file=sys.stderr)
        return 2
    if curve is None or curve.get("method") != "basis_walk" or not curve.get("pieces"):
        print(f"error: {path}: curve.method is not basis_walk (or has no pieces)", file=sys.stderr)
        return 2
    param = curve["parameter"]
    if param["kind"] == "bound":
        row_name, ge = "bound_" + param["name"], False
    elif param["kind"] in ("spec", "chance"):
        row_name, ge = "reach_" + param["name"], True
    else:
        print(f"error: {path}: curve.parameter.kind {param['kind']!r}: expected bound, spec or chance", file=sys.stderr)
        return 2

    out = args.out or tempfile.mkdtemp(prefix="check_curve_")
    cmd = [args.lcmdp, "run", args.experiment, "--export-lp", "--no-figures", "--no-policy", "--quiet", "--out", out]
    if args.size:
        cmd += ["--size", args.size]
    if args.method:
        cmd += ["--method", args.method]
    subprocess.run(cmd, check=True)
    with open(os.path.join(out, "report.json")) as f:
        report = json.load(f)

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("solver", "simplex")
    h.setOptionValue("simplex_strategy", 1)  # dual
    h.setOptionValue("presolve", "off")  # ranging needs the basis of the LP itself
    # HiGHS's default 1e-7 feasibility tolerances leave 4e-8 of the paper LP's value; the curve is certified to
    # 1e-7 or better, so the reference is held to 1e-10.
    h.setOptionValue("primal_feasibility_tolerance", 1e-10)
    h.setOptionValue("dual_feasibility_tolerance", 1e-10)
    if h.readModel(os.path.join(out, "lp.mps")) == highspy.HighsStatus.kError:
        print(f"error: highs could not read {out}/lp.mps", file=sys.stderr)
        return 2
    lp = h.getLp()
    names = list(lp.row_names_)
    if row_name not in names:
        # `unique_name` sanitises the name: anything but [A-Za-z0-9_] becomes `_`.
        clean = "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in row_name)
        if clean not in names:
            print(f"error: {out}/lp.mps has no row {row_name}", file=sys.stderr)
            return 2
        row_name = clean
    r = names.index(row_name)
    # The file's right-hand side at the experiment's own value: the offset between the two.
    rhs0 = lp.row_lower_[r] if ge else lp.row_upper_[r]
    base = curve["base"]
    offset = rhs0 - base
    inf = highspy.kHighsInf

    def set_t(t):
        if ge:
            h.changeRowBounds(r, t + offset, inf)
        else:
            h.changeRowBounds(r, -inf, t + offset)

    # The run's own value at the experiment's parameter, as a check of the export.
    set_t(base)
    h.run()
    v0 = h.getInfo().objective_function_value
    print(f"{row_name}: offset {offset:.3e}; at the experiment's {base}: HiGHS {v0:.10f}, run {report['lp']['objective']:.10f}"
          f" ({rel(v0, report['lp']['objective']):.1e})")

    pieces = curve["pieces"]
    bp_at = {bp["x"]: bp for bp in curve.get("breakpoints", [])}
    idx = list(range(len(pieces)))
    if args.pieces and args.pieces < len(pieces):
        n = args.pieces
        idx = sorted({round(i * (len(pieces) - 1) / (n - 1)) for i in range(n)}) if n > 1 else [0]
        # Each checked piece with its right neighbour, so that the breakpoint between them is checked too.
        idx = sorted(set(idx) | {i + 1 for i in idx if i + 1 < len(pieces)})
    basis = {}  # piece -> (its midpoint, HiGHS's basis interval there)
    breaks = [0, 0]
    break_failures = []
    worst = {"value": (0.0, None), "slope": (0.0, None), "position": (0.0, None)}
    inside = ends = 0
    dual_sign = 1.0
    within_bound = [0, 0]
    slope_failures = []
    uncertified = []
    for i in idx:
        p = pieces[i]
        a, b = p["from"], p["to"]
        mid = 0.5 * (a + b)
        set_t(mid)
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            print(f"piece {i} [{a}, {b}]: HiGHS {h.modelStatusToString(h.getModelStatus())} at {mid}")
            worst["value"] = (math.inf, i)
            continue
        v = h.getInfo().objective_function_value
        line = p["value_from"] + p["slope"] * (mid - a)
        # HiGHS's row dual is d(objective)/d(row bound) for a minimisation.
        dual = dual_sign * h.getSolution().row_dual[r]
        rng = h.getRanging()
        status, ranging = (rng[0], rng[1]) if isinstance(rng, tuple) else (highspy.HighsStatus.kOk, rng)
        lo = ranging.row_bound_dn.value_[r] - offset
        hi = ranging.row_bound_up.value_[r] - offset
        if h.getBasis().row_status[r] == highspy.HighsBasisStatus.kBasic:
            # An inactive row (the slack part): the basis stays optimal from the row's activity on (a budget)
            # or up to it (a probability); its bound ranging says nothing of that.
            act = h.getSolution().row_value[r] - offset
            lo, hi = (-math.inf, act) if ge else (act, math.inf)
        dv, ds = rel(v, line), abs(dual - p["slope"]) / max(1.0, abs(p["slope"]))
        basis[i] = (mid, lo, hi)
        # The stated bound on a slope at the midpoint: the piece's `slope_error`, 2 (gap + e) / w (README,
        # "Trade-off curves"); for files without it, computed with e = --eval-error of the value.
        width = b - a
        gap = p.get("gap")
        if gap is not None and width > 0:
            bound = p.get("slope_error")
            if bound is None:
                bound = 2.0 * (gap + args.eval_error * max(1.0, abs(v))) / width
            within_bound[0] += 1
            if abs(dual - p["slope"]) <= bound + 1e-9 * max(1.0, abs(p["slope"])):
                within_bound[1] += 1
            elif ds > args.tol_slope:
                slope_failures.append(i)
        elif ds > args.tol_slope and gap is not None:
            slope_failures.append(i)
        if gap is None:
            # Not certified (the curve's `unsolved` part, where tradeoff.json's brackets hold): nothing is claimed.
            uncertified.append(i)
            continue
        for k, d in (("value", dv), ("slope", ds)):
            if d > worst[k][0]:
                worst[k] = (d, i)
        notes = []
        for end, got, side in ((a, lo, "from"), (b, hi, "to")):
            if not math.isfinite(got) or abs(got) >= 1e29:
                # Unbounded ranging on this side: the piece must end at the curve's end there.
                if (side == "from" and i > 0) or (side == "to" and i + 1 < len(pieces)):
                    notes.append(f"{side}: basis optimal without end, piece ends at {end}")
                    worst["position"] = (math.inf, i)
                continue
            ends += 1
            d = (got - end) / max(1.0, abs(end))
            shorter = (side == "from" and d > 0) or (side == "to" and d < 0)
            is_curve_end = (side == "from" and i == 0) or (side == "to" and i + 1 == len(pieces))
            if is_curve_end and shorter is False:
                continue  # the basis goes on beyond the curve's interval
            if shorter and abs(d) > args.tol_position:
                inside += 1
                notes.append(f"{side}: basis {got:.10g} inside {end:.10g}")
                continue
            # A basis that runs past the piece's end: allowed as far as the breakpoint's certified kink interval.
            w = bp_at.get(end, {}).get("within")
            if not shorter and w is not None and w[0] - 1e-9 * max(1.0, abs(end)) <= got <= w[1] + 1e-9 * max(1.0, abs(end)):
                continue
            if abs(d) > worst["position"][0]:
                worst["position"] = (abs(d), i)
        if not args.quiet:
            print(f"piece {i} [{a:.10g}, {b:.10g}] merged {p['merged']}: value {dv:.1e} slope {p['slope']:.9g} "
                  f"dual {dual:.9g} ({ds:.1e}) basis [{lo:.10g}, {hi:.10g}] {'; '.join(notes)}")
    # Each breakpoint between two checked pieces: `within` claims that V has a kink there. HiGHS's bases at the
    # two midpoints keep V linear on [mid_i, hi_i] and [lo_j, mid_j], so every kink between the midpoints lies
    # in [hi_i, lo_j]: the claim needs hi_i < mid_j and that interval to meet `within`.
    for i in idx:
        x = pieces[i]["to"]
        if i + 1 not in basis or i not in basis or x not in bp_at:
            continue
        w = bp_at[x].get("within")
        if w is None:
            continue
        (mid_i, _, hi_i), (mid_j, lo_j, _) = basis[i], basis[i + 1]
        hi_i, lo_j = max(hi_i, mid_i), min(lo_j, mid_j)
        slack = 1e-9 * max(1.0, abs(x))
        breaks[0] += 1
        if hi_i < mid_j and lo_j >= hi_i - slack and w[0] <= lo_j + slack and w[1] >= hi_i - slack:
            breaks[1] += 1
        else:
            break_failures.append(i)
            print(f"breakpoint {i} at {x:.12g}: within [{w[0]:.12g}, {w[1]:.12g}], but HiGHS's bases leave "
                  f"V linear outside [{hi_i:.12g}, {lo_j:.12g}] (midpoints {mid_i:.12g}, {mid_j:.12g})")
    print(f"breakpoints whose certified kink interval HiGHS's bases allow: {breaks[1]} of {breaks[0]}")
    print(f"checked {len(idx)} of {len(pieces)} pieces: max relative deviation value {worst['value'][0]:.1e} "
          f"(piece {worst['value'][1]}), slope {worst['slope'][0]:.1e} (piece {worst['slope'][1]}), breakpoint "
          f"position {worst['position'][0]:.1e} (piece {worst['position'][1]}); {inside} of {ends} basis ends "
          f"inside their piece; slopes within 2 (gap + e) / width: {within_bound[1]} of {within_bound[0]}")
    if uncertified:
        print(f"not certified (skipped): pieces {uncertified}")
    if slope_failures:
        print(f"slopes off by more than --tol-slope and outside 2 (gap + e) / width: pieces {slope_failures}")
    bad = worst["value"][0] > args.tol_value or slope_failures or break_failures
    bad = bad or worst["position"][0] > args.tol_position
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
