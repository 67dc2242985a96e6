#!/usr/bin/env python3
"""granular-worker with "engine": "lammps" end to end.

A tiny pour runs on LAMMPS through the worker and comes back as the same result files: every
stored contact overlaps, the Coulomb cap holds, the run block names LAMMPS and its version.
Scenes LAMMPS cannot model are refused (exit 2); a missing lmp fails the job (exit 1, no
tables); SIGTERM stops LAMMPS (exit 3). Exits 77 (CTest: skipped) when lmp is not installed.

Usage: lammps_backend_test.py PATH/TO/granular-worker
"""
import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import testing  # noqa: E402

WORKER = sys.argv.pop(1) if len(sys.argv) > 1 else "granular-worker"
TINY = {"scene": "periodic-flat", "n": 150, "box": [5, 5], "mu": 0.5, "seed": 2, "fill": 0.35,
        "engine": "lammps", "settle": {"max_time": 30}}


def run_worker(spec, out, env=None, timeout=300):
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, "spec.json")
    with open(path, "w") as f:
        json.dump(spec, f)
    return subprocess.run([WORKER, "run", path, "--out", out], capture_output=True, text=True,
                          timeout=timeout, env=env)


def vector(row, keys):
    return [float(row[k]) for k in keys]


def norm(v):
    return math.sqrt(sum(x * x for x in v))


class LammpsBackendTest(testing.TemporaryDirectoryTest):
    PREFIX = "granular-lammps-"

    def test_tiny_pour_gives_a_packing_with_sound_contacts(self):
        out = os.path.join(self.dir, "job")
        t0 = time.time()
        r = run_worker(TINY, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        events = [json.loads(line) for line in r.stdout.splitlines()]
        self.assertEqual(events[0]["event"], "started")
        self.assertEqual(events[0]["engine"], "lammps")
        self.assertTrue(any(e["event"] == "progress" for e in events))
        self.assertEqual(events[-1]["state"], "succeeded")
        with open(os.path.join(out, "result.json")) as f:
            result = json.load(f)
        run, packing = result["run"], result["packing"]
        self.assertEqual(run["engine"], "lammps")
        self.assertEqual(run["mpi_ranks"], 1)
        self.assertTrue(run["lammps_version"], run)
        self.assertEqual(result["params"]["engine"], "lammps")
        self.assertIn(packing["settle_criterion"], ["kinetic", "structural", "energy", "time_limit"])
        self.assertEqual(packing["n"], 150)
        self.assertGreater(run["steps"], 0)
        with open(os.path.join(out, "particles.csv")) as f:
            particles = list(csv.DictReader(f))
        self.assertEqual(len(particles), 150)
        self.assertEqual([int(p["id"]) for p in particles], list(range(150)))
        with open(os.path.join(out, "contacts.csv")) as f:
            contacts = list(csv.DictReader(f))
        kinds = {c["kind"] for c in contacts}
        self.assertEqual(kinds, {"pp", "pw"})
        self.assertGreater(len(contacts), 150)
        z = {int(p["id"]): float(p["z"]) for p in particles}
        worst = 0.0
        for c in contacts:
            self.assertGreater(float(c["overlap"]), 0.0, c)
            self.assertLess(float(c["overlap"]), 0.05, c)
            fn = norm(vector(c, ["fnx", "fny", "fnz"]))
            ft = norm(vector(c, ["ftx", "fty", "ftz"]))
            n = vector(c, ["nx", "ny", "nz"])
            self.assertAlmostEqual(norm(n), 1.0, places=9)
            # the tangential force lies in the tangent plane
            self.assertLess(abs(sum(a * b for a, b in zip(n, vector(c, ["ftx", "fty", "ftz"])))), 1e-9 * max(fn, 1.0))
            worst = max(worst, ft / (0.5 * fn) if fn > 0 else 0.0)
            if c["kind"] == "pw":
                self.assertEqual(c["wall"], "base")
                self.assertEqual(c["j"], "")
                self.assertAlmostEqual(float(c["overlap"]), 0.5 - z[int(c["i"])], places=12)
            else:
                self.assertLess(int(c["i"]), int(c["j"]))
        self.assertLessEqual(worst, 1.0 + 1e-9, "Coulomb cap broken")
        # the force on each settled particle nearly balances its weight
        net = {i: [0.0, 0.0, -1.0] for i in z}
        for c in contacts:
            f = [a + b for a, b in zip(vector(c, ["fnx", "fny", "fnz"]), vector(c, ["ftx", "fty", "ftz"]))]
            net[int(c["i"])] = [a + b for a, b in zip(net[int(c["i"])], f)]
            if c["j"] != "":
                net[int(c["j"])] = [a - b for a, b in zip(net[int(c["j"])], f)]
        residual = sorted(norm(v) for v in net.values())
        self.assertLess(residual[len(residual) // 2], 0.05, residual[-5:])
        self.assertTrue(os.path.exists(os.path.join(out, "plots", "pfn.svg")))
        print("tiny LAMMPS pour: %d contacts, %s after %d steps, %.1f s" %
              (len(contacts), packing["settle_criterion"], run["steps"], time.time() - t0))

    def test_the_energy_criterion_ends_a_lammps_pour_as_it_ends_the_engines(self):
        # the kinetic and structural criteria made unreachable: the deck's energy criterion
        # (kinetic energy below pe_ratio of m g z, held pe_hold_steps) must end the pour
        spec = dict(TINY, settle={"max_time": 30, "ke_ratio": 1e-300, "max_displacement": 1e-300,
                                  "pe_hold_steps": 20000})
        out = os.path.join(self.dir, "job")
        r = run_worker(spec, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "result.json")) as f:
            result = json.load(f)
        self.assertEqual(result["packing"]["settle_criterion"], "energy", result["packing"])
        self.assertTrue(result["packing"]["settled"])
        self.assertLess(result["run"]["steps"], 300000)
        with open(os.path.join(out, "particles.csv")) as f:
            particles = list(csv.DictReader(f))
        ke = sum(0.5 * (float(p["vx"]) ** 2 + float(p["vy"]) ** 2 + float(p["vz"]) ** 2) +
                 0.05 * (float(p["wx"]) ** 2 + float(p["wy"]) ** 2 + float(p["wz"]) ** 2)
                 for p in particles)
        pe = sum(float(p["z"]) for p in particles)
        self.assertLess(ke, 1e-6 * pe)

    def test_a_scene_lammps_cannot_model_is_a_bad_spec(self):
        spec = dict(TINY, scene="cylinder", diameter=6, law="hertz")
        spec.pop("box")
        r = run_worker(spec, os.path.join(self.dir, "cyl"))
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("field engine", r.stderr)
        self.assertIn("law = hertz", r.stderr)

    def test_unknown_engine_is_a_bad_spec(self):
        r = run_worker(dict(TINY, engine="gromacs"), os.path.join(self.dir, "bad"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("engine", r.stderr)

    def test_missing_lmp_fails_the_job_without_tables(self):
        out = os.path.join(self.dir, "missing")
        env = dict(os.environ, GRANULAR_LMP="/nonexistent/lmp")
        r = run_worker(TINY, out, env=env)
        self.assertEqual(r.returncode, 1, r.stderr)
        with open(os.path.join(out, "result.json")) as f:
            result = json.load(f)
        self.assertEqual(result["state"], "failed")
        self.assertEqual(result["error"]["code"], "lammps_missing")
        self.assertIn("GRANULAR_LMP", result["error"]["message"])
        for name in ["particles.csv", "contacts.csv"]:
            self.assertFalse(os.path.exists(os.path.join(out, name)))

    def test_lammps_error_fails_the_job_with_its_message(self):
        # an executable that is not LAMMPS: exits 1 with an error line
        fake = os.path.join(self.dir, "fake-lmp")
        with open(fake, "w") as f:
            f.write("#!/bin/sh\necho 'ERROR: Unrecognized command: boom (src/input.cpp:1)'\nexit 1\n")
        os.chmod(fake, 0o755)
        out = os.path.join(self.dir, "error")
        r = run_worker(TINY, out, env=dict(os.environ, GRANULAR_LMP=fake))
        self.assertEqual(r.returncode, 1, r.stderr)
        with open(os.path.join(out, "result.json")) as f:
            error = json.load(f)["error"]
        self.assertEqual(error["code"], "lammps_error")
        self.assertIn("Unrecognized command: boom", error["message"])
        self.assertFalse(os.path.exists(os.path.join(out, "contacts.csv")))

    def test_blow_up_is_caught_by_the_guard(self):
        # springs far too soft for the load: the overlap guard stops LAMMPS' run
        out = os.path.join(self.dir, "soft")
        r = run_worker(dict(TINY, kn=20, gamma_n=1, dt=2e-3), out)
        self.assertEqual(r.returncode, 1, r.stderr)
        with open(os.path.join(out, "result.json")) as f:
            error = json.load(f)["error"]
        self.assertEqual(error["code"], "simulation_error")
        self.assertIn("overlap", error["message"])
        self.assertGreater(error["step"], 0)

    def test_sigterm_stops_lammps(self):
        out = os.path.join(self.dir, "long")
        os.makedirs(out)
        path = os.path.join(out, "spec.json")
        with open(path, "w") as f:
            json.dump(dict(TINY, n=400, settle={"max_time": 500}), f)
        p = subprocess.Popen([WORKER, "run", path, "--out", out], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        for line in p.stdout:
            if json.loads(line)["event"] == "progress":
                break
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=30)
        self.assertEqual(p.returncode, 3, err)
        self.assertIn("LAMMPS stopped", err)
        self.assertFalse(os.path.exists(os.path.join(out, "result.json")))


if __name__ == "__main__":
    if shutil.which(os.environ.get("GRANULAR_LMP", "lmp")) is None:
        print("SKIPPED: lmp is not installed (LAMMPS backend tests need it)")
        sys.exit(77)
    unittest.main(verbosity=2)
