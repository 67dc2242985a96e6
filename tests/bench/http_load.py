#!/usr/bin/env python3
"""HTTP latency under load: wrk with many connections against a study's status and its
aggregated results, while jobs run. Prints wrk's latency percentiles for each endpoint.

    tests/bench/http_load.py --granulard build/server/granulard
        --worker build/server/worker/granular-worker [--connections 50] [--seconds 10]
        [--running 2] [--wrk wrk]

It starts granulard on a free loopback port with a temporary data directory, runs a small
finished study (4 jobs: two mu values, two seeds) so that its results have something to
aggregate, then queues RUNNING long jobs (one engine thread each) and, while they run, points
wrk (`--latency`, 2 threads) at GET /v1/studies/{id} and GET /v1/studies/{id}/results in turn.
A benchmark, not a test: it asserts nothing about the numbers.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
import granular_it  # noqa: E402
from granular_it import Daemon, submit, wait_job, wait_running  # noqa: E402

FINISHED = {"name": "load-finished",
            "base": {"scene": "periodic-flat", "n": 200, "box": [6, 6], "settle": {"max_time": 4}},
            "sweep": {"mu": [0.0, 0.5], "seed": [1, 2]}}
LONG = {"scene": "periodic-flat", "n": 2000, "box": [10, 10], "threads": 1,
        "settle": {"max_time": 600, "ke_ratio": 1e-300, "max_displacement": 1e-300}}


def percentiles(wrk_output):
    """{"50%": ms, ..., "99%": ms} and requests/s from `wrk --latency` output."""
    out = {}
    for label, value, unit in re.findall(r"^\s+(50|75|90|99)%\s+([0-9.]+)(us|ms|s)\s*$",
                                         wrk_output, re.M):
        scale = {"us": 1e-3, "ms": 1.0, "s": 1e3}[unit]
        out[label + "%"] = float(value) * scale
    rate = re.search(r"Requests/sec:\s+([0-9.]+)", wrk_output)
    out["requests_per_s"] = float(rate.group(1)) if rate else float("nan")
    errors = re.search(r"Non-2xx or 3xx responses:\s+(\d+)", wrk_output)
    out["non_2xx"] = int(errors.group(1)) if errors else 0
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--granulard", required=True)
    parser.add_argument("--worker", required=True)
    parser.add_argument("--wrk", default="wrk")
    parser.add_argument("--connections", type=int, default=50)
    parser.add_argument("--seconds", type=int, default=10)
    parser.add_argument("--running", type=int, default=2, help="jobs running during the load")
    args = parser.parse_args()
    if shutil.which(args.wrk) is None:
        sys.exit("http_load: %s not found (Debian: apt-get install wrk)" % args.wrk)
    granular_it.ARGS = argparse.Namespace(granulard=args.granulard, worker=args.worker)
    tmp = tempfile.mkdtemp(prefix="granular-http-load-")
    d = Daemon(os.path.join(tmp, "data"), "--jobs", str(args.running), "--http-threads", "4")
    try:
        _, finished = submit(d, FINISHED)
        for job in finished["jobs"]:
            wait_job(d, job["id"], timeout=600)
        _, long_study = submit(d, {"name": "load-running", "base": LONG,
                                   "sweep": {"seed": list(range(1, args.running + 1))}})
        for job in long_study["jobs"]:
            wait_running(d, job["id"])
        base = "http://%s:%d/v1/studies/%s" % (d.host, d.port, finished["id"])
        print("granulard with %d jobs running; wrk -c %d -d %ds -t 2 --latency"
              % (args.running, args.connections, args.seconds))
        print("%-34s %9s %9s %9s %9s %10s" % ("endpoint", "p50 ms", "p90 ms", "p99 ms",
                                               "req/s", "non-2xx"))
        for name, url in (("GET /v1/studies/{id}", base),
                          ("GET /v1/studies/{id}/results", base + "/results")):
            headers = []
            for key, value in d.auth().items():  # the daemon's token (DATA/token)
                headers += ["-H", "%s: %s" % (key, value)]
            run = subprocess.run([args.wrk, "-c", str(args.connections), "-d",
                                  "%ds" % args.seconds, "-t", "2", "--latency", *headers, url],
                                 capture_output=True, text=True, timeout=args.seconds + 60)
            p = percentiles(run.stdout)
            if p["non_2xx"]:
                print("note: %d responses were not 2xx" % p["non_2xx"])
            print("%-34s %9.2f %9.2f %9.2f %9.0f %10d" % (name, p.get("50%", float("nan")),
                                                          p.get("90%", float("nan")),
                                                          p.get("99%", float("nan")),
                                                          p["requests_per_s"], p["non_2xx"]))
        for job in long_study["jobs"]:
            state = d.json("GET", "/v1/jobs/" + job["id"])["state"]
            if state != "running":
                print("note: job %s was %s at the end, not running" % (job["id"], state))
    finally:
        d.stop()
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
