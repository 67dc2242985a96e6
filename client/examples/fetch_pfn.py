#!/usr/bin/env python3
"""Print a study's P(f_n) curves with the granular Python client.

    python3 client/examples/fetch_pfn.py http://127.0.0.1:8470 STUDY_ID
    python3 client/examples/fetch_pfn.py http://127.0.0.1:8470 STUDY_ID --statistic pfn_partial

One block per group of the study's results (its swept values, averaged over seeds): a header
"# pfn mu=0.1 samples=3 fit: a=.. b=.. beta=..", then f, P(f) and the stderr of P(f), one bin
per line; blocks are separated by a blank line (gnuplot's `index`). The token comes from
GRANCTL_TOKEN, else from the daemon's DATA/token (GRANULAR_DATA_DIR, default granular-data). Exit 0 when at least one curve was printed, 1 otherwise.
"""

import argparse
import os
import sys

try:
    import granular
except ImportError:  # run from a checkout without installing client/python
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
    import granular


def mean(entry):
    """An aggregate {"mean": m, ...} or a plain value -> m."""
    return entry.get("mean") if isinstance(entry, dict) else entry


def number(x):
    return "nan" if x is None else f"{x:.6g}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("server", help="granulard URL, e.g. http://127.0.0.1:8470")
    parser.add_argument("study", help="study ID (granctl studies lists them)")
    parser.add_argument("--statistic", default="pfn",
                        help="pfn (default), pfn_partial, pft, pfn_base or pfn_wall")
    args = parser.parse_args()
    try:
        results = granular.Client(args.server).study(args.study).results()
    except granular.GranularError as error:
        raise SystemExit(f"fetch_pfn: {error}")
    printed = 0
    for group in results["groups"]:
        label = " ".join(f"{k}={v}" for k, v in sorted(group["params"].items())) or "all"
        statistic = (group.get("statistics") or {}).get(args.statistic)
        if not statistic:
            print(f"# {label}: no {args.statistic} yet ({group.get('counts')})", file=sys.stderr)
            continue
        f, p = mean(statistic["f"]), statistic["p"]
        p_mean = mean(p)
        p_error = p.get("stderr") if isinstance(p, dict) else [None] * len(p_mean)
        fit = statistic.get("fit") or {}
        fit_text = " ".join(f"{k}={number(mean(fit.get(k)))}" for k in ("a", "b", "beta"))
        print(("\n\n" if printed else "") +
              f"# {args.statistic} {label} samples={group['samples']} fit: {fit_text}")
        print("# f\tP(f)\tstderr")
        for row in zip(f, p_mean, p_error):
            print("\t".join(number(x) for x in row))
        printed += 1
    if printed == 0:
        raise SystemExit(f"fetch_pfn: study {args.study} has no {args.statistic} curves yet")


if __name__ == "__main__":
    main()
