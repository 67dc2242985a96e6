#!/usr/bin/env python3
"""Integration test of the reproduction report of the paper (Silbert, Grest & Landry 2002).

    report_it.py silbert2002 --granulard PATH --worker PATH --granctl PATH

silbert2002: submits a scaled-down copy of client/examples/silbert2002-quick.json (the same
series; every N divided by SCALE, the settling time and the bulk margins shortened by the test)
to the real daemon, waits for it, and checks GET /v1/studies/{id}/report.json: every figure 1-9
and 11-13 with an SVG that parses as XML; every claim with a number and its standard error or a
not_computed reason; each verdict recomputed here from ours, the paper's value and the margin
max(2 SE, tolerance). The HTML report holds every figure inline, with no script and no link;
the plots list names the figures, a plain study gets none (409 missing_series) and a series
spec with a bad field is a 400 naming it (series[2].base.n). `granctl fetch report` writes the
page, refuses to overwrite it and overwrites it with --force.

The daemon is the Daemon of granular_it.py (127.0.0.1:0, a temporary data directory, stopped by
its pid). Standard library only.
"""

import copy
import json
import math
import os
import re
import subprocess
import sys
import time
import xml.etree.ElementTree as ElementTree

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import granular_it  # noqa: E402
from granular_it import Daemon, check, submit  # noqa: E402

QUICK = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "client", "examples",
                     "silbert2002-quick.json")
SCALE = 5          # every N of the quick study divided by this
MIN_N = 150        # but no fewer particles
FIGURES = ["fig%d" % k for k in (1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13)]


def scaled_study():
    """The quick study with every N divided by SCALE, short settling and thin bulk margins."""
    study = json.load(open(QUICK))
    study = copy.deepcopy(study)
    study["name"] = "silbert2002-it"
    for series in study["series"]:
        base = series["base"]
        if "n" in base:
            base["n"] = max(MIN_N, base["n"] // SCALE)
        if "n" in series.get("sweep", {}):
            series["sweep"]["n"] = [max(MIN_N, n // SCALE) for n in series["sweep"]["n"]]
        base["settle"] = {"max_time": 12}
    study["analysis"] = dict(study.get("analysis", {}), bulk_margin_base=1.0, bulk_margin_top=1.0,
                             bulk_margin_wall=1.0)
    return study


def expected_verdict(claim):
    """The verdict recomputed from the claim's numbers (the rule of docs/reproduction.md)."""
    ours = claim["ours"]
    mean, se = ours["mean"], ours["standard_error"]
    if claim["reason"] is not None or mean is None or se is None:
        return "not_computed"
    paper = claim["paper"]
    value, tol = paper["value"], paper["tolerance"] or 0.0
    margin = max(2.0 * se, tol)
    kind = claim["kind"]
    if kind == "value":
        ok = abs(mean - value) <= margin
    elif kind == "greater":
        ok = mean > value - margin
    elif kind == "less":
        ok = mean < value + margin
    elif kind == "range":
        ok = value - margin <= mean <= paper["upper"] + margin
    else:
        raise granular_it.Failure("claim %s: unknown kind %r" % (claim["id"], kind))
    return "agrees" if ok else "differs"


def check_claims(report):
    claims = report["claims"]
    check(len(claims) >= 40, "only %d claims in the report" % len(claims))
    ids = [c["id"] for c in claims]
    check(len(set(ids)) == len(ids), "claim ids repeat")
    computed = 0
    for c in claims:
        for key in ("figure", "source", "words", "measure", "sentence"):
            check(c.get(key) not in (None, ""), "claim %s lacks %s" % (c["id"], key))
        verdict = c["verdict"]
        check(verdict == expected_verdict(c),
              "claim %s: verdict %s, recomputed %s (%s)" % (c["id"], verdict,
                                                           expected_verdict(c), c))
        if verdict == "not_computed":
            check(isinstance(c["reason"], str) and c["reason"],
                  "claim %s not computed without a reason" % c["id"])
            continue
        computed += 1
        mean, se = c["ours"]["mean"], c["ours"]["standard_error"]
        check(isinstance(mean, (int, float)) and isinstance(se, (int, float)) and se >= 0,
              "claim %s: ours %r +- %r" % (c["id"], mean, se))
        check(c["ours"]["seeds"] >= 2, "claim %s judged on %d seeds" % (c["id"], c["ours"]["seeds"]))
        if c["kind"] == "value" and se > 0:
            dev = (mean - c["paper"]["value"]) / se
            check(math.isclose(c["deviation_se"], dev, rel_tol=1e-9, abs_tol=1e-9),
                  "claim %s: deviation %r, recomputed %r" % (c["id"], c["deviation_se"], dev))
        if verdict == "differs":
            check("differs by" in c["sentence"], "claim %s: sentence %r" % (c["id"], c["sentence"]))
    # the scaled packings are small, yet most measures exist for them
    check(computed >= len(claims) // 2,
          "only %d of %d claims computed: %s" % (computed, len(claims),
                                                [(c["id"], c["reason"]) for c in claims
                                                 if c["verdict"] == "not_computed"]))
    by_id = {c["id"]: c for c in claims}
    check(by_id["fig2.full.beta"]["paper"]["value"] == 1.35, "fig2.full.beta is not the paper's")
    check(by_id["fig8.grows"]["verdict"] == "not_computed", "fig8.grows has no measure")
    return computed


def test_silbert2002(tmp):
    d = Daemon(os.path.join(tmp, "data"), "--jobs", "2")
    try:
        # a bad field of a series is named from the study's root
        bad = scaled_study()
        bad["series"][2]["base"]["n"] = -3
        status, _, body = d.request("POST", "/v1/studies", bad)
        err = json.loads(body)["error"]
        check(status == 400 and err["field"] == "series[2].base.n",
              "bad series field: %d %s" % (status, err))

        t0 = time.time()
        study = scaled_study()
        status, created = submit(d, study)
        series_names = [s["name"] for s in study["series"]]
        check(created["spec"]["series"][0]["name"] == series_names[0], "the spec is not stored")
        # the mu = 0.5 point of the friction series is the smallest N of the size series
        shared = [j for j in created["jobs"] if "also" in j["sweep"]]
        check(len(shared) == 2 and shared[0]["sweep"]["also"][0]["series"] == "size",
              "shared jobs: %s" % shared)
        deadline = time.time() + 170
        while time.time() < deadline:
            s = d.json("GET", "/v1/studies/" + created["id"])
            if s["state"] not in ("queued", "running"):
                break
            time.sleep(1)
        check(s["state"] == "succeeded", "study %s: %s" % (s["state"], s["counts"]))
        print("the scaled study ran in %.0f s (%d jobs)" % (time.time() - t0, len(created["jobs"])))

        # the results group by series
        results = d.json("GET", "/v1/studies/%s/results" % created["id"])
        check("series" in results["group_by"], "results group_by %s" % results["group_by"])
        sizes = [g for g in results["groups"] if g["params"].get("series") == "size"]
        check(len(sizes) == 2 and all(g["samples"] == 2 for g in sizes),
              "size groups: %s" % [(g["params"], g["samples"]) for g in sizes])

        plots = d.json("GET", "/v1/studies/%s/plots" % created["id"])["plots"]
        check(all(f in plots for f in FIGURES) and "fig10" not in plots, "plots: %s" % plots)
        status, headers, svg = d.request("GET", "/v1/studies/%s/plots/fig4.svg" % created["id"])
        check(status == 200 and headers.get("Content-Type") == "image/svg+xml", "fig4.svg")
        ElementTree.fromstring(svg)

        report = d.json("GET", "/v1/studies/%s/report.json" % created["id"])
        figures = {f["name"]: f for f in report["figures"]}
        for name in FIGURES:
            check(name in figures, "report lacks %s" % name)
            check(isinstance(figures[name]["svg"], str), "%s: no svg (%s)"
                  % (name, figures[name].get("reason")))
            try:
                ElementTree.fromstring(figures[name]["svg"].encode())
            except ElementTree.ParseError as e:
                raise granular_it.Failure("%s: the svg is not XML: %s" % (name, e))
            check(figures[name]["claims"] or name in ("fig10",), "%s has no claims" % name)
        computed = check_claims(report)
        for c in report["claims"]:
            print("  %-24s %-13s %s" % (c["id"], c["verdict"], c["sentence"]))
        print("%d of %d claims computed" % (computed, len(report["claims"])))

        status, headers, html = d.request("GET", "/v1/studies/%s/report" % created["id"])
        html = html.decode()
        check(status == 200 and headers.get("Content-Type", "").startswith("text/html"), "report")
        for name in FIGURES:
            check('<section id="%s">' % name in html, "the HTML report lacks %s" % name)
        check(html.count("<svg") >= len(FIGURES) + 2, "the HTML report has %d svgs"
              % html.count("<svg"))
        ids = re.findall(r'\sid="([^"]*)"', html)
        check(len(ids) == len(set(ids)), "the HTML report repeats ids: %s"
              % sorted({i for i in ids if ids.count(i) > 1})[:5])
        lowered = html.lower()
        check("<script" not in lowered and "src=" not in lowered and "href=" not in lowered and
              "<link" not in lowered, "the HTML report links or runs something")

        # a plain study has no paper figures
        plain = {"name": "plain", "base": dict(study["series"][0]["base"], mu=0.5, n=MIN_N),
                 "sweep": {"seed": [1]}}
        _, plain_created = submit(d, plain)
        plain_plots = d.json("GET", "/v1/studies/%s/plots" % plain_created["id"])["plots"]
        check(not any(p.startswith("fig") for p in plain_plots), "plain plots %s" % plain_plots)
        status, _, body = d.request("GET", "/v1/studies/%s/plots/fig2.svg" % plain_created["id"])
        check(status == 409 and json.loads(body)["error"]["code"] == "missing_series",
              "fig2 of a plain study: %d %s" % (status, body[:200]))
        status, _, _ = d.request("GET", "/v1/studies/%s/plots/fig10.svg" % created["id"])
        check(status == 404, "fig10 (a schematic) is no plot: %d" % status)

        # granctl fetch report: -O, no silent overwrite, --force
        server = "http://%s:%d" % (d.host, d.port)
        out = os.path.join(tmp, "report.html")
        # the daemon's token from its DATA/token, as a user on the same machine gives it
        cmd = [granular_it.ARGS.granctl, "--server", server, "--data-dir", d.data_dir, "fetch",
               "report", created["id"], "-O", out]
        first = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        check(first.returncode == 0 and open(out).read().startswith("<!DOCTYPE html>"),
              "granctl fetch report: %d %s" % (first.returncode, first.stderr))
        again = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        check(again.returncode != 0, "granctl fetch report overwrote %s" % out)
        forced = subprocess.run(cmd + ["--force"], capture_output=True, text=True, timeout=60)
        check(forced.returncode == 0, "granctl fetch report --force: %s" % forced.stderr)
    finally:
        d.stop()


TESTS = {"silbert2002": test_silbert2002}


def main():
    return granular_it.run_suite(TESTS, "granular-report")


if __name__ == "__main__":
    sys.exit(main())
