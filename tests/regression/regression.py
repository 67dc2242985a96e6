#!/usr/bin/env python3
"""The golden packings: every output of granular-worker, byte for byte, against the committed copy.

Each spec in specs/ is run by the worker (with --lammps); its particle and contact tables,
and its result.json are compared byte for byte with golden/NAME/, the LAMMPS files and the
plots by SHA-256 (golden/NAME/files.sha256). The run's wall-clock and memory fields
(run.wall_s, run.particle_steps_per_s, run.peak_memory_bytes, run.bytes_per_particle) are the
only bytes masked. A refactor that is meant to change no
result must pass unchanged.

Usage:
  regression.py WORKER            compare (the CTest test regression.golden)
  regression.py WORKER --update   rewrite golden/ from this build: a deliberate change of
                                  results, whose diff is reviewed and committed
"""
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
SPECS = os.path.join(HERE, "specs")
GOLDEN = os.path.join(HERE, "golden")
TABLES = ["particles.csv", "contacts.csv"]
HASHED = ["packing.data", "particles.dump", "contacts.dump"]
TIMED = re.compile(r'"(wall_s|particle_steps_per_s|peak_memory_bytes|bytes_per_particle)":[^,}]+')


def masked_result(path):
    """result.json with the run's wall-clock numbers replaced by null (nothing else changes)."""
    with open(path) as f:
        return TIMED.sub(lambda m: '"%s":null' % m.group(1), f.read())


def file_hashes(job):
    """sha256sum-style lines for the LAMMPS files and every plot."""
    paths = HASHED + ["plots/" + p for p in sorted(os.listdir(os.path.join(job, "plots")))]
    lines = []
    for name in paths:
        with open(os.path.join(job, name), "rb") as f:
            lines.append("%s  %s\n" % (hashlib.sha256(f.read()).hexdigest(), name))
    return "".join(lines)


def run(worker, spec, out):
    r = subprocess.run([worker, "run", spec, "--out", out, "--lammps"],
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        sys.exit("regression: %s failed (exit %d): %s" % (spec, r.returncode, r.stderr))


def outputs(job):
    """name -> bytes of everything compared for one job directory."""
    files = {}
    for t in TABLES:
        with open(os.path.join(job, t), "rb") as f:
            files[t] = f.read()
    files["result.json"] = masked_result(os.path.join(job, "result.json")).encode()
    files["files.sha256"] = file_hashes(job).encode()
    return files


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    worker, update = sys.argv[1], "--update" in sys.argv[2:]
    names = sorted(f[:-5] for f in os.listdir(SPECS) if f.endswith(".json"))
    failures = []
    with tempfile.TemporaryDirectory(prefix="granular-regression-") as tmp:
        for name in names:
            job = os.path.join(tmp, name)
            run(worker, os.path.join(SPECS, name + ".json"), job)
            got = outputs(job)
            gold = os.path.join(GOLDEN, name)
            if update:
                staging = gold + ".new"
                shutil.rmtree(staging, ignore_errors=True)
                os.makedirs(staging)
                for f, data in got.items():
                    with open(os.path.join(staging, f), "wb") as out:
                        out.write(data)
                shutil.rmtree(gold, ignore_errors=True)
                os.rename(staging, gold)
                print("regression: wrote golden/%s" % name)
                continue
            for f, data in got.items():
                path = os.path.join(gold, f)
                if not os.path.exists(path):
                    failures.append("%s/%s: no golden copy (run with --update)" % (name, f))
                    continue
                with open(path, "rb") as g:
                    want = g.read()
                if want != data:
                    failures.append("%s/%s differs from the golden copy" % (name, f))
                    if f in ("result.json", "files.sha256"):
                        failures.append("  golden: %s\n  now:    %s" % (want[:400], data[:400]))
            print("regression: %s compared" % name)
    if failures:
        sys.exit("regression: FAILED\n" + "\n".join(failures))
    if not update:
        print("regression: %d golden packings byte-identical" % len(names))


if __name__ == "__main__":
    main()
