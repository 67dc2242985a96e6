#!/usr/bin/env python3
"""Time per particle-step of granular over the benchmark sizes, the sizes interleaved in each
round (so that a slow minute of a shared machine falls on all of them alike), medians over the
rounds. One thread is pinned to CPU 1 with taskset (the vCPUs of the
development VM are not equally fast); more threads are left to the OS. Usage:

    tests/bench/interleaved_sizes.py [--bench build/tests/bench/granular-scene-bench]
        [--threads 1] [--rounds 5] [--workdir bench-work]

The scenes are the side-by-side script's (bench-work/scene-N.data; run side_by_side.py once to
make them). Prints each size's median and range and the largest / smallest ratio.
"""
import argparse
import os
import re
import statistics
import subprocess
import sys

SIZES = [("2000", "10", "20000"), ("8000", "20", "5000"), ("32000", "40", "1250"), ("128000", "80", "312")]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--bench", default="build/tests/bench/granular-scene-bench")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--workdir", default="bench-work")
    args = p.parse_args()
    ns = {n: [] for n, _, _ in SIZES}
    for _ in range(args.rounds):
        for n, box, steps in SIZES:
            data = os.path.join(args.workdir, "scene-%s.data" % n)
            if not os.path.exists(data):
                sys.exit("missing %s: run tests/bench/side_by_side.py first" % data)
            pin = ["taskset", "-c", "1"] if args.threads == 1 else []
            out = subprocess.run(pin + [args.bench, "run", data, "--box", box, "--steps", steps,
                                        "--threads", str(args.threads)],
                                 capture_output=True, text=True, check=True).stdout
            rate = float(re.search(r'"particle_steps_per_s":([0-9.e+]+)', out).group(1))
            ns[n].append(1e9 / rate)
    med = {n: statistics.median(v) for n, v in ns.items()}
    for n, _, _ in SIZES:
        print("N %-7s %6.1f ns per particle-step  (%.1f - %.1f over %d rounds)" % (
            n, med[n], min(ns[n]), max(ns[n]), args.rounds))
    print("threads %d: largest / smallest %.2f, N 128000 / N 2000 %.2f" % (
        args.threads, max(med.values()) / min(med.values()), med["128000"] / med["2000"]))


if __name__ == "__main__":
    main()
