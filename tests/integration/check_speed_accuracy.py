#!/usr/bin/env python3
"""Checks and tabulates the aggregate of a speed-accuracy study.

    granctl -o json fetch results STUDY_ID --study > results.json
    tests/integration/check_speed_accuracy.py results.json [--markdown]

Checks, on the JSON: the reference succeeded; every run that failed (refused by validation, or
stopped by a runtime guard) has no values and a diagnostic; the restitution error of the dt
series shrinks monotonically as dt shrinks. For the packing's quantities (phi, z, beta, KS,
mean overlap) it prints the error of each dt against the chaos floor (the seed run: the same
setting with another seed), since below that floor a difference means nothing; these are
reported, not asserted. Exit 0 if the checks hold, 1 otherwise.
"""

import argparse
import json
import sys


def fmt(v, spec="%.3g"):
    return "—" if v is None else spec % v


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("results")
    ap.add_argument("--markdown", action="store_true", help="print the README table")
    args = ap.parse_args()
    body = json.load(open(args.results))
    sa = body["speed_accuracy"]
    quantities = sa["quantities"]
    runs = sa["runs"]
    failures = []
    ref = [r for r in runs if r["series"] == "reference"]
    if len(ref) != 1 or ref[0]["state"] != "succeeded":
        failures.append("the reference run did not succeed")
    for r in runs:
        if r["state"] == "failed":
            if r["wall_s"] is not None or not r.get("diagnostic"):
                failures.append("failed run %s has values or no diagnostic" % r["job"])
    dt = sorted((r for r in runs if r["series"] == "dt" and r["state"] == "succeeded"),
                key=lambda r: r["steps_per_collision"])
    e = [r["errors"]["restitution"] for r in dt]
    if len(e) < 2 or any(a < b for a, b in zip(e, e[1:])):
        failures.append("restitution errors do not shrink monotonically with dt: %r" % e)
    floor = sa.get("noise_floor", {})
    print("%-13s %s | chaos floor" % ("error of", " ".join("t_col/%-6g" % r["steps_per_collision"] for r in dt)))
    for q in quantities:
        print("%-13s %s | %s" % (q, " ".join("%-12s" % fmt(r["errors"][q]) for r in dt), fmt(floor.get(q))))
    if args.markdown:
        print()
        print("| run | dt [tau] | k_n | wall [s] | p-s/s | " + " | ".join(quantities) + " | Pareto |")
        print("|---|---|---|---|---|" + "---|" * len(quantities) + "---|")
        for r in runs:
            name = ("reference t_col/%g" % r["steps_per_collision"] if r["series"] == "reference"
                    else "seed + 1, t_col/%g" % r["steps_per_collision"] if r["series"] == "seed"
                    else "t_col/%g" % r["steps_per_collision"] if r["series"] == "dt"
                    else "k_n/%g" % (1 / r["kn_factor"]))
            if r["state"] != "succeeded":
                why = r.get("diagnostic", "")
                why = "refused (dt above the critical step)" if "critical time step" in why else \
                      "stopped: " + why.split("run failed: ")[-1].split(":")[0][:60]
                print("| %s | %s | %s | — | — | %s | %s |" % (
                    name, fmt(r["dt"]), fmt(r["kn"]), " | ".join(["—"] * len(quantities)), why))
                continue
            pareto = ", ".join(q for q, v in r["pareto"].items() if v)
            print("| %s | %s | %s | %s | %s | %s | %s |" % (
                name, fmt(r["dt"]), fmt(r["kn"]), fmt(r["wall_s"], "%.1f"),
                fmt(r["particle_steps_per_s"], "%.2e"),
                " | ".join(fmt(r["errors"][q], "%.2g") for q in quantities), pareto))
    for f in failures:
        print("FAILED: " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
