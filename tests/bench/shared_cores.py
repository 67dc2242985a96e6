#!/usr/bin/env python3
"""Runs sharing cores: COPIES granular runs of T threads each started at once, against one run
alone, on the same settled scene (what granulard --jobs N --threads T does when N x T exceeds
the cores). Prints the wall time of the steps alone and of each copy together, medians over the
rounds, and the ratio to running the copies one after the other (1.0: sharing costs nothing
over taking turns). Usage:

    tests/bench/shared_cores.py [--bench build/tests/bench/granular-scene-bench]
        [--threads 2] [--copies 2] [--steps 1500] [--rounds 3] [--workdir bench-work]

With --ceiling it measures instead what the machine gives two threads at all: per round, one
1-thread run alone, COPIES 1-thread runs at once (independent processes: no shared data, no
barriers) and one COPIES-thread run, and prints the throughput of the copies and of the
threaded run over the one alone. The first is the most a COPIES-thread speed-up can be on this
machine at that time (a shared VM's vCPUs may share a physical core or its memory bandwidth).

The scene is the side-by-side script's bench-work/scene-8000.data (run side_by_side.py once to
make it).
"""
import argparse
import os
import re
import statistics
import subprocess
import sys


def field(out, name):
    """A number of granular-scene-bench run's JSON line."""
    return float(re.search(r'"%s":([0-9.e+-]+)' % name, out).group(1))


def bench_cmd(args, data, threads):
    return [args.bench, "run", data, "--box", "20", "--steps", str(args.steps),
            "--threads", str(threads)]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--bench", default="build/tests/bench/granular-scene-bench")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--copies", type=int, default=2)
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--workdir", default="bench-work")
    p.add_argument("--ceiling", action="store_true",
                   help="the machine's ceiling for a COPIES-thread speed-up (see above)")
    args = p.parse_args()
    data = os.path.join(args.workdir, "scene-8000.data")
    if not os.path.exists(data):
        sys.exit("missing %s: run tests/bench/side_by_side.py first" % data)
    if args.ceiling:
        ceiling(args, data)
        return
    cmd = bench_cmd(args, data, args.threads)
    alone, together = [], []
    for _ in range(args.rounds):
        alone.append(field(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout, "wall_s"))
        procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True) for _ in range(args.copies)]
        outs = [pr.communicate()[0] for pr in procs]
        if any(pr.returncode != 0 for pr in procs):
            sys.exit("a run failed")
        together.append(max(field(o, "wall_s") for o in outs))
    a, t = statistics.median(alone), statistics.median(together)
    print("%d threads, %d steps: alone %.3f s; %d at once %.3f s each (%s)" % (
        args.threads, args.steps, a, args.copies, t, " ".join("%.3f" % x for x in together)))
    print("at once / one after the other: %.2f" % (t / (args.copies * a)))


def ceiling(args, data):
    def cmd(threads):
        return bench_cmd(args, data, threads)

    def rate(out):
        return field(out, "particle_steps_per_s")
    copies_over_one, threaded_over_one = [], []
    for _ in range(args.rounds):
        one = rate(subprocess.run(cmd(1), capture_output=True, text=True, check=True).stdout)
        procs = [subprocess.Popen(cmd(1), stdout=subprocess.PIPE, text=True) for _ in range(args.copies)]
        together = sum(rate(pr.communicate()[0]) for pr in procs)
        threaded = rate(subprocess.run(cmd(args.copies), capture_output=True, text=True, check=True).stdout)
        copies_over_one.append(together / one)
        threaded_over_one.append(threaded / one)
        print("round: 1 thread %.3g p-s/s; %d at once %.2fx; %d threads %.2fx" % (
            one, args.copies, together / one, args.copies, threaded / one))
    print("medians: %d independent 1-thread runs give %.2fx one alone; %d threads give %.2fx" % (
        args.copies, statistics.median(copies_over_one), args.copies,
        statistics.median(threaded_over_one)))


if __name__ == "__main__":
    main()
