#!/usr/bin/env python3
"""Print a study's P(f_n) curves, using only granulard's HTTP API (Python standard library).

    python3 client/examples/fetch_pfn.py http://127.0.0.1:8470 STUDY_ID
    python3 client/examples/fetch_pfn.py http://127.0.0.1:8470 STUDY_ID --statistic pfn_partial

It reads GET /v1/studies/{id}/results (DESIGN section 5): one group per swept parameter value,
each statistic averaged over seeds as {"mean": [...], "stderr": [...], "n": N}. For every group
it prints a header line "# mu=0.1 samples=3 fit: a=.. b=.. beta=.." and then the columns
f, P(f), stderr of P(f), one bin per line, blocks separated by a blank line (gnuplot's `index`).
A bearer token, if the daemon wants one, comes from GRANCTL_TOKEN. Exit 0 when at least one
curve was printed, 1 otherwise.
"""

import argparse
import json
import os
import sys
import urllib.error
import urllib.parse
import urllib.request


def get_json(server, path):
    """GET server+path and decode its JSON body; raise SystemExit with a clear line on error."""
    request = urllib.request.Request(server.rstrip("/") + path)
    token = os.environ.get("GRANCTL_TOKEN")
    if token:
        request.add_header("Authorization", "Bearer " + token)
    try:
        with urllib.request.urlopen(request, timeout=60) as response:
            return json.load(response)
    except urllib.error.HTTPError as error:
        try:
            message = json.load(error)["error"]["message"]
        except (ValueError, KeyError, TypeError):
            message = error.reason
        raise SystemExit(f"fetch_pfn: {path}: HTTP {error.code}: {message}")
    except urllib.error.URLError as error:
        raise SystemExit(f"fetch_pfn: cannot reach {server}: {error.reason}")


def values(entry):
    """An aggregated array {"mean": [...], "stderr": [...]} or a plain list -> (mean, stderr)."""
    if isinstance(entry, dict):
        mean = entry.get("mean") or []
        error = entry.get("stderr") or [None] * len(mean)
        return mean, error
    if isinstance(entry, list):
        return entry, [None] * len(entry)
    return [], []


def scalar(entry):
    """An aggregated number {"mean": m, ...} or a plain number -> m (None if absent)."""
    if isinstance(entry, dict):
        return entry.get("mean")
    return entry


def number(x):
    return "nan" if x is None else f"{x:.6g}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("server", help="granulard URL, e.g. http://127.0.0.1:8470")
    parser.add_argument("study", help="study ID (granctl studies lists them)")
    parser.add_argument("--statistic", default="pfn",
                        help="pfn (default), pfn_partial, pft, pfn_base or pfn_wall")
    args = parser.parse_args()

    results = get_json(args.server, "/v1/studies/" + urllib.parse.quote(args.study) + "/results")
    printed = 0
    for group in results.get("groups", []):
        label = " ".join(f"{k}={v}" for k, v in sorted(group.get("params", {}).items())) or "all"
        statistic = (group.get("statistics") or {}).get(args.statistic)
        if not statistic:
            print(f"# {label}: no {args.statistic} yet (counts {group.get('counts')})",
                  file=sys.stderr)
            continue
        f, _ = values(statistic.get("f"))
        p, p_error = values(statistic.get("p"))
        fit = statistic.get("fit") or {}
        fit_text = " ".join(f"{k}={number(scalar(fit.get(k)))}" for k in ("a", "b", "beta"))
        if printed:
            print("\n")
        print(f"# {args.statistic} {label} samples={group.get('samples')} fit: {fit_text}")
        print("# f\tP(f)\tstderr")
        for fi, pi, ei in zip(f, p, p_error):
            print(f"{number(fi)}\t{number(pi)}\t{number(ei)}")
        printed += 1
    if printed == 0:
        raise SystemExit(f"fetch_pfn: study {args.study} has no {args.statistic} curves yet")


if __name__ == "__main__":
    main()
