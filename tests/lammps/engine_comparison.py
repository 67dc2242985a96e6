#!/usr/bin/env python3
"""The same scene on both engines: granular and LAMMPS pour the identical column
for each seed (through granular-worker, "engine": "granular" | "lammps"); packing fraction
and coordination must agree within their seed-to-seed spread:

    |mean_lammps - mean_granular| <= max(K * sqrt(se_lammps^2 + se_granular^2), FLOOR)

(se: standard error over the seeds; K = --k; FLOOR = --floor-phi / --floor-z, default 0). A
standard error from 3 seeds is itself uncertain by a factor ~2 (at N = 300, seeds 1-3 spread
4x less than seeds 1-10), so the CTest run adds floors of about 1.5 single-seed standard
deviations measured over 10 seeds (phi 0.004, z 0.05-0.08 at N = 300): it catches a broken
pipeline, not a 1 % bias. The acceptance study uses K = 2 and no floor.
Prints both engines' values, mean +- standard error and the wall times. Exits 77 (CTest:
skipped) when lmp is not installed, 1 when they disagree.

With --fits the three parameters a, b, beta of the Eq. (1) fit of the bulk P(f_n) are held to
the same rule (no floor); a seed whose packing has no fit makes the comparison fail.

  engine_comparison.py --worker build/server/worker/granular-worker \\
      [--n 300] [--box 5] [--mu 0.5] [--seeds 1,2,3] [--ranks 1] [--threads 1] [--k 3] \\
      [--max-time 40] [--margin 2] [--floor-phi 0] [--floor-z 0] [--fits] [--workdir DIR]
      [--json FILE]
"""
import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time


def run_job(worker, spec, analysis, out):
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "spec.json"), "w") as f:
        json.dump(spec, f)
    with open(os.path.join(out, "analysis.json"), "w") as f:
        json.dump(analysis, f)
    t0 = time.time()
    r = subprocess.run([worker, "run", os.path.join(out, "spec.json"), "--out", out, "--analysis",
                        os.path.join(out, "analysis.json"), "--checkpoint-every", "0"],
                       capture_output=True, text=True)
    wall = time.time() - t0
    if r.returncode != 0:
        raise RuntimeError("worker failed (%d) for %s:\n%s" % (r.returncode, json.dumps(spec), r.stderr))
    with open(os.path.join(out, "result.json")) as f:
        result = json.load(f)
    p = result["packing"]
    row = {"phi": p["phi_bulk"], "z": p["z_mean"], "z_nr": p["z_mean_no_rattlers"],
           "criterion": p["settle_criterion"], "steps": result["run"]["steps"],
           "run_wall_s": result["run"]["wall_s"], "job_wall_s": wall}
    # the Eq. (1) fit of the bulk P(f_n): null (with fit_skipped) on too small a packing
    fit = result.get("statistics", {}).get("pfn", {}).get("fit")
    for key in FIT_KEYS:
        row[key] = fit[key] if fit and fit.get(key) is not None else None
    return row


FIT_KEYS = ("a", "b", "beta")


def mean_se(values):
    m = statistics.fmean(values)
    se = statistics.stdev(values) / math.sqrt(len(values)) if len(values) > 1 else float("nan")
    return m, se


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--worker", required=True)
    p.add_argument("--n", type=int, default=300)
    p.add_argument("--box", type=float, default=5.0)
    p.add_argument("--scene", default="periodic-rough")
    p.add_argument("--mu", type=float, default=0.5)
    p.add_argument("--seeds", default="1,2,3")
    p.add_argument("--ranks", type=int, default=1, help="LAMMPS MPI ranks")
    p.add_argument("--threads", type=int, default=1, help="granular threads")
    p.add_argument("--k", type=float, default=3.0)
    p.add_argument("--max-time", type=float, default=40.0)
    p.add_argument("--settle", default="{}",
                   help="more settle fields for both engines, as JSON (e.g. '{\"pe_ratio\": 1e-7}')")
    p.add_argument("--margin", type=float, default=2.0, help="bulk margins at base and top [d]")
    p.add_argument("--floor-phi", type=float, default=0.0, help="smallest limit for phi")
    p.add_argument("--floor-z", type=float, default=0.0, help="smallest limit for z")
    p.add_argument("--fits", action="store_true",
                   help="also compare the P(f_n) fit parameters a, b, beta")
    p.add_argument("--workdir")
    p.add_argument("--json", help="write the numbers here")
    args = p.parse_args()
    if shutil.which(os.environ.get("GRANULAR_LMP", "lmp")) is None:
        print("SKIPPED: lmp is not installed (the engine comparison needs LAMMPS)")
        return 77
    workdir = args.workdir or tempfile.mkdtemp(prefix="granular-compare-")
    base = {"scene": args.scene, "n": args.n, "box": [args.box, args.box], "mu": args.mu,
            "fill": 0.35, "settle": dict(json.loads(args.settle), max_time=args.max_time)}
    analysis = {"bulk_margin_base": args.margin, "bulk_margin_top": args.margin}
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = {"granular": [], "lammps": []}
    for seed in seeds:  # alternate the engines, so that machine load hits both alike
        for engine, cores in (("granular", args.threads), ("lammps", args.ranks)):
            spec = dict(base, seed=seed, engine=engine, threads=cores)
            r = run_job(args.worker, spec, analysis, os.path.join(workdir, "%s-%d" % (engine, seed)))
            r["seed"] = seed
            rows[engine].append(r)
            fit = "  ".join("%s %s" % (k, "—" if r[k] is None else "%.3f" % r[k]) for k in FIT_KEYS)
            print("%-8s seed %-3d phi %.4f  z %.3f  z(no rattlers) %.3f  %-10s %8d steps  %6.1f s  %s" %
                  (engine, seed, r["phi"], r["z"], r["z_nr"], r["criterion"], r["steps"], r["job_wall_s"],
                   fit), flush=True)
    summary, ok = {}, True
    compared = (("phi", "z") + (FIT_KEYS if args.fits else ())) if len(seeds) > 1 else ()
    if not compared:
        # one seed has no spread to judge a difference by: report the values only
        print("one seed: no standard error, so no agreement test (use --seeds 1,2,3 for one)")
    for key in compared:
        if any(r[key] is None for engine in rows for r in rows[engine]):
            print("%-4s missing in some packing (no fit): DISAGREE" % key)
            ok = False
            continue
        (mg, sg), (ml, sl) = mean_se([r[key] for r in rows["granular"]]), mean_se([r[key] for r in rows["lammps"]])
        floor = {"phi": args.floor_phi, "z": args.floor_z}.get(key, 0.0)
        limit = max(args.k * math.sqrt(sg * sg + sl * sl), floor)
        agree = abs(ml - mg) <= limit
        ok = ok and agree
        summary[key] = {"granular": [mg, sg], "lammps": [ml, sl], "difference": ml - mg, "limit": limit,
                        "agree": agree}
        print("%-4s granular %.4f +- %.4f   lammps %.4f +- %.4f   |diff| %.4f  limit (%g se, floor %g) %.4f  %s" %
              (key, mg, sg, ml, sl, abs(ml - mg), args.k, floor, limit, "agree" if agree else "DISAGREE"))
    for engine in rows:
        walls = [r["job_wall_s"] for r in rows[engine]]
        summary[engine + "_wall_s"] = walls
        print("%-8s wall times %s s (mean %.1f)" % (engine, ", ".join("%.1f" % w for w in walls),
                                                   statistics.fmean(walls)))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"args": vars(args), "rows": rows, "summary": summary}, f, indent=1)
    if not args.workdir:
        shutil.rmtree(workdir, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
