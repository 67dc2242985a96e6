#!/usr/bin/env python3
"""Two builds of engine_bench side by side: A and B alternate in every round (so that a slow
minute of a shared machine falls on both alike), one thread pinned to CPU 1 with taskset;
prints each benchmark's median particle-steps per second of A and B over the rounds, their
ratio B / A (> 1: B is faster) and the median of the per-round ratios. Usage:

    tests/bench/ab_engine_bench.py A/engine_bench B/engine_bench [--rounds 5]
        [--filter 'forceKernel.*/13/|wholeStep/13/1'] [--min-time 0.5]

The default filter takes the benchmarks of the 13-cell crystal (8788 particles) on one thread.
"""
import argparse
import json
import statistics
import subprocess


def run(binary, pattern, min_time):
    out = subprocess.run(["taskset", "-c", "1", binary, "--benchmark_filter=" + pattern,
                          "--benchmark_min_time=%g" % min_time, "--benchmark_format=json"],
                         capture_output=True, text=True, check=True).stdout
    return {b["name"]: b["particle_steps_per_s"] for b in json.loads(out)["benchmarks"]}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--filter", default="forceKernel.*/13/|wholeStep/13/1")
    p.add_argument("--min-time", type=float, default=0.5)
    args = p.parse_args()
    rates = {"a": {}, "b": {}}
    for k in range(args.rounds):
        order = ("a", "b") if k % 2 == 0 else ("b", "a")
        for side in order:
            for name, rate in run(getattr(args, side), args.filter, args.min_time).items():
                rates[side].setdefault(name, []).append(rate)
    print("%-40s %14s %14s %8s %8s %s" % ("benchmark", "A [p-steps/s]", "B [p-steps/s]", "B/A",
                                            "median", "B/A per round"))
    for name in rates["a"]:
        a, b = rates["a"][name], rates["b"].get(name, [])
        if not b:
            continue
        ma, mb = statistics.median(a), statistics.median(b)
        ratios = [y / x for x, y in zip(a, b)]
        per = " ".join("%.3f" % r for r in ratios)
        print("%-40s %14.4g %14.4g %8.3f %8.3f %s" % (name, ma, mb, mb / ma,
                                                     statistics.median(ratios), per))


if __name__ == "__main__":
    main()
