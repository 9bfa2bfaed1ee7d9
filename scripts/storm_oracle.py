#!/usr/bin/env python3
"""Development-only oracle: check a run of `lcmdp` against the Storm model checker (stormpy, from PyPI).

Usage:
    cargo run --release -- run EXPERIMENT.toml --export-product --export-model --out DIR
    python3 scripts/storm_oracle.py DIR [--model MODEL.drn --ltl "LTL formula"]

Checks, with Storm's own algorithms on the product that lcmdp built (DIR/product.drn, accepting states
labelled `accepting_<spec>`):
  1. the constrained optimum: Storm's multi-objective query
       multi(R{"<objective>"}min=? [C], R{"<bound cost>"}<=B [C], ..., P>=P_l [F "accepting_<spec>"])
     against lp.objective in DIR/report.json;
  2. the largest probability of the spec, Pmax=? [F "accepting_<spec>"], on the same product;
  3. with --model DIR/model.drn and --ltl: Storm's own LTL model checking (Storm builds its own product) of
     the ORIGINAL model, Pmax=? [LTL], which must equal 2. This checks lcmdp's product independently. For the
     paper's spec (A+B+C)*D(D+C)* on the finite word that ends at the goal, the LTL formula is
       ("A"|"B"|"C") U ("D" & (("D"|"C") U ("goal" & ("D"|"C"))))
Not part of CI: stormpy is large and optional.
"""
import argparse
import json
import sys

import stormpy


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--model")
    ap.add_argument("--ltl")
    args = ap.parse_args()
    report = json.load(open(f"{args.dir}/report.json"))
    exp = report["experiment"]
    product = stormpy.build_model_from_drn(f"{args.dir}/product.drn")
    init = product.initial_states[0]
    if report.get("schema_version") != 1:
        sys.exit(f"error: {args.dir}/report.json: expected schema_version 1 (rerun lcmdp run)")
    specs = exp["specs"]
    acc = f'"accepting_{specs[0]["name"]}"'
    sense = "min" if exp["objective"]["sense"] == "minimize" else "max"
    parts = [f'R{{"{exp["objective"]["cost"]}"}}{sense}=? [C]']
    parts += [f'R{{"{b["cost"]}"}}<={b["max"]} [C]' for b in exp["bounds"]]
    parts += [f'P>={s["min_probability"]} [F "accepting_{s["name"]}"]' for s in specs]
    query = "multi(" + ", ".join(parts) + ")"
    # Storm's multi-objective engine iterates to a relative precision of 1e-4 by default.
    storm = stormpy.model_checking(product, stormpy.parse_properties(query)[0]).get_value(init)
    ours = report["lp"]["objective"]
    print(f"product: {product.nr_states} states, {product.nr_choices} choices")
    print(f"query: {query}")
    print(f"storm multi-objective optimum: {storm}")
    print(f"lcmdp LP optimum:              {ours}")
    rel = abs(storm - ours) / max(1.0, abs(ours))
    print(f"relative difference: {rel:.2e}")
    pmax = stormpy.model_checking(product, stormpy.parse_properties(f"Pmax=? [F {acc}]")[0]).get_value(init)
    print(f"Pmax of the spec on lcmdp's product: {pmax}")
    ok = rel < 1e-4
    if args.model and args.ltl:
        model = stormpy.build_model_from_drn(args.model)
        ltl = stormpy.model_checking(model, stormpy.parse_properties(f"Pmax=? [ {args.ltl} ]")[0])
        p2 = ltl.get_value(model.initial_states[0])
        print(f"Pmax of the spec by Storm's own LTL product on the original model: {p2}")
        ok = ok and abs(p2 - pmax) < 1e-6
    print("AGREE" if ok else "DISAGREE")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
