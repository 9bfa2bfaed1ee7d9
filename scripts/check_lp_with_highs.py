#!/usr/bin/env python3
"""Development check: solve DIR/lp.mps (written by lp_solver::write_mps) with HiGHS and compare with DIR/report.json.

Usage: scripts/check_lp_with_highs.py DIR [--tol 1e-6] [--solver simplex|ipm|both]

Reads `lp.status` and `lp.objective` from DIR/report.json (the runner's report, or any JSON with those keys),
solves the MPS with HiGHS (highspy: `pip install highspy`; if it is missing, scipy.optimize.linprog with
method="highs" on the MPS read by the small parser below), prints both optima and their relative difference
|a - b| / max(1, |b|), and exits 1 if the statuses differ or the optima differ by more than --tol (default 1e-6),
2 on a usage or input error. The MPS has no objective offset (lp_solver::LpExportInfo::objective_offset is 0),
so the file's optimum is compared as it is.
"""

import argparse
import json
import math
import os
import sys


def status_class(s):
    """Our report's status name -> 'optimal' / 'infeasible' / 'unbounded' / other."""
    if s in ("optimal", "almost_optimal"):
        return "optimal"
    return s


def solve_highspy(path, solver):
    import highspy

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("solver", solver)
    h.setOptionValue("presolve", "off" if solver == "ipm" else "on")
    status = h.readModel(path)
    if status == highspy.HighsStatus.kError:
        raise SystemExit(f"error: highs could not read {path}")
    h.run()
    ms = h.getModelStatus()
    name = h.modelStatusToString(ms)
    M = highspy.HighsModelStatus
    if ms == M.kOptimal:
        cls = "optimal"
    elif ms == M.kInfeasible:
        cls = "infeasible"
    elif ms in (M.kUnbounded, M.kUnboundedOrInfeasible):
        cls = "unbounded" if ms == M.kUnbounded else "infeasible_or_unbounded"
    else:
        cls = name
    obj = h.getInfo().objective_function_value if cls == "optimal" else float("nan")
    return cls, obj, f"highspy {solver} ({name})"


def read_mps(path):
    """A small free-MPS reader for what write_mps writes: returns (maximize, rows, cols, entries, rhs)."""
    maximize = False
    rows = []  # (name, type) of constraint rows
    obj_name = None
    cols = {}
    entries = []  # (row, col index, value)
    rhs = {}
    section = None
    with open(path) as f:
        for line in f:
            if not line.strip() or line.startswith("*"):
                continue
            fields = line.split()
            if not line[0].isspace():
                section = fields[0]
                if section == "OBJSENSE" and len(fields) > 1:
                    maximize = fields[1] == "MAX"
                continue
            if section == "OBJSENSE":
                maximize = fields[0] in ("MAX", "MAXIMIZE")
            elif section == "ROWS":
                if fields[0] == "N":
                    obj_name = obj_name or fields[1]
                else:
                    rows.append((fields[1], fields[0]))
            elif section == "COLUMNS":
                j = cols.setdefault(fields[0], len(cols))
                for k in range(1, len(fields) - 1, 2):
                    entries.append((fields[k], j, float(fields[k + 1])))
            elif section == "RHS":
                for k in range(1, len(fields) - 1, 2):
                    rhs[fields[k]] = float(fields[k + 1])
            elif section in ("BOUNDS", "RANGES"):
                raise SystemExit(f"error: {path}: section {section} is not supported by this reader")
    return maximize, obj_name, rows, cols, entries, rhs


def solve_scipy(path):
    import numpy as np
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix

    maximize, obj_name, rows, cols, entries, rhs = read_mps(path)
    n = len(cols)
    c = np.zeros(n)
    eq = {name: i for i, (name, t) in enumerate(r for r in rows if r[1] == "E")}
    ub_rows = [(name, t) for name, t in rows if t in ("L", "G")]
    ub = {name: (i, t) for i, (name, t) in enumerate(ub_rows)}
    ei, ej, ev, ui, uj, uv = [], [], [], [], [], []
    for r, j, v in entries:
        if r == obj_name:
            c[j] += v
        elif r in eq:
            ei.append(eq[r]); ej.append(j); ev.append(v)
        else:
            i, t = ub[r]
            ui.append(i); uj.append(j); uv.append(v if t == "L" else -v)
    b_eq = np.array([rhs.get(name, 0.0) for name, _ in rows if _ == "E"])
    b_ub = np.array([rhs.get(name, 0.0) * (1 if t == "L" else -1) for name, t in ub_rows])
    a_eq = coo_matrix((ev, (ei, ej)), shape=(len(b_eq), n)).tocsr() if len(b_eq) else None
    a_ub = coo_matrix((uv, (ui, uj)), shape=(len(b_ub), n)).tocsr() if len(b_ub) else None
    res = linprog(-c if maximize else c, A_ub=a_ub, b_ub=b_ub if len(b_ub) else None, A_eq=a_eq,
                  b_eq=b_eq if len(b_eq) else None, bounds=(0, None), method="highs")
    cls = {0: "optimal", 2: "infeasible", 3: "unbounded"}.get(res.status, f"scipy status {res.status}")
    obj = (-res.fun if maximize else res.fun) if cls == "optimal" else float("nan")
    return cls, obj, "scipy linprog(method='highs')"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", help="directory with lp.mps and report.json")
    ap.add_argument("--tol", type=float, default=1e-6, help="largest relative difference allowed (default 1e-6)")
    ap.add_argument("--solver", choices=("simplex", "ipm", "both"), default="both",
                    help="HiGHS method(s) with highspy (default both)")
    args = ap.parse_args()
    mps = os.path.join(args.dir, "lp.mps")
    rep = os.path.join(args.dir, "report.json")
    try:
        with open(rep) as f:
            lp = json.load(f)["lp"]
        ours_status, ours_obj = lp["status"], lp.get("objective")
    except (OSError, KeyError, ValueError) as e:
        print(f"error: {rep}: cannot read lp.status and lp.objective: {e}", file=sys.stderr)
        return 2
    if not os.path.exists(mps):
        print(f"error: {mps} does not exist", file=sys.stderr)
        return 2
    ours_obj = float("nan") if ours_obj is None else float(ours_obj)

    try:
        import highspy  # noqa: F401
        results = [solve_highspy(mps, s) for s in (("simplex", "ipm") if args.solver == "both" else (args.solver,))]
    except ImportError:
        results = [solve_scipy(mps)]

    ok = True
    ours_cls = status_class(ours_status)
    print(f"ours:  status {ours_status}, objective {ours_obj!r}")
    for cls, obj, who in results:
        rel = abs(obj - ours_obj) / max(1.0, abs(ours_obj)) if cls == "optimal" and ours_cls == "optimal" else None
        same = cls == ours_cls or (cls == "infeasible_or_unbounded" and ours_cls in ("infeasible", "unbounded"))
        line = f"highs: status {cls}, objective {obj!r} [{who}]"
        if rel is not None:
            line += f", relative difference {rel:.3e}"
        print(line)
        if not same:
            print(f"MISMATCH: status {cls} != {ours_status}")
            ok = False
        elif rel is not None and not (rel <= args.tol):
            print(f"MISMATCH: relative difference {rel:.3e} > {args.tol:g}")
            ok = False
    print("OK" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
