#!/usr/bin/env python3
"""granular-worker end to end: results, bad specs, failed runs, interruption and resume.

Usage: worker_test.py PATH/TO/granular-worker
"""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import testing  # noqa: E402

WORKER = sys.argv.pop(1) if len(sys.argv) > 1 else "granular-worker"
SMALL = {"scene": "periodic-rough", "n": 200, "box": [5, 5], "mu": 0.5, "seed": 3,
         "fill": 0.35, "settle": {"max_time": 6}}


def run_worker(spec, out, extra=(), timeout=300):
    path = os.path.join(out, "spec.json")
    os.makedirs(out, exist_ok=True)
    with open(path, "w") as f:
        f.write(spec if isinstance(spec, str) else json.dumps(spec))
    return subprocess.run([WORKER, "run", path, "--out", out, *extra],
                          capture_output=True, text=True, timeout=timeout)


class WorkerTest(testing.TemporaryDirectoryTest):
    PREFIX = "granular-worker-"

    def test_small_job_writes_every_result(self):
        out = os.path.join(self.dir, "job")
        r = run_worker(SMALL, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        events = [json.loads(line) for line in r.stdout.splitlines()]
        self.assertEqual(events[0]["event"], "started")
        self.assertTrue(any(e["event"] == "progress" for e in events))
        self.assertEqual(events[-1], {"event": "done", "state": "succeeded", "step": 60000})
        with open(os.path.join(out, "result.json")) as f:
            result = json.load(f)
        self.assertEqual(result["state"], "succeeded")
        for key in ["n", "phi_bulk", "z_mean", "z_mean_no_rattlers", "height", "contacts",
                    "wall_contacts", "coulomb_fraction", "settled", "time"]:
            self.assertIn(key, result["packing"])
        for key in ["steps", "wall_s", "particle_steps_per_s", "threads", "engine_version",
                    "neighbour_builds", "fused_steps"]:
            self.assertIn(key, result["run"])
        # most steps of a pour do not rebuild the list, and run fused
        self.assertGreater(result["run"]["fused_steps"], result["run"]["steps"] // 2)
        self.assertLessEqual(result["run"]["fused_steps"], result["run"]["steps"])
        self.assertEqual(result["params"]["mu"], 0.5)
        self.assertAlmostEqual(result["params"]["kt"], 2e5 * 2 / 7)
        with open(os.path.join(out, "contacts.csv")) as f:
            header = f.readline().strip().split(",")
            rows = f.readlines()
        self.assertEqual(header[:13], "i,j,kind,fnx,fny,fnz,ftx,fty,ftz,cx,cy,cz,overlap".split(","))
        self.assertGreater(len(rows), 200)
        with open(os.path.join(out, "particles.csv")) as f:
            self.assertEqual(f.readline().strip(), "id,x,y,z,vx,vy,vz,wx,wy,wz,radius,frozen")
            self.assertGreaterEqual(len(f.readlines()), 200)
        self.assertTrue(os.path.exists(os.path.join(out, "plots", "pfn.svg")))
        self.assertFalse(os.path.exists(os.path.join(out, "checkpoint.bin")))
        self.assertFalse(os.path.exists(os.path.join(out, "packing.data")))  # only with --lammps

    def test_lammps_flag_writes_the_packing_for_lammps_and_ovito(self):
        out = os.path.join(self.dir, "job")
        spec = dict(SMALL, settle={"max_time": 1})
        r = run_worker(spec, out, ["--lammps"])
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "particles.csv")) as f:
            particles = [l.strip().split(",") for l in f.readlines()[1:]]
        with open(os.path.join(out, "contacts.csv")) as f:
            contacts = [l.strip().split(",") for l in f.readlines()[1:]]
        with open(os.path.join(out, "result.json")) as f:
            steps = json.load(f)["run"]["steps"]
        top = max(float(p[3]) + float(p[10]) for p in particles)
        for name, item, rows in (("particles.dump", "ATOMS", particles),
                                 ("contacts.dump", "ENTRIES", contacts)):
            with open(os.path.join(out, name)) as f:
                lines = f.read().splitlines()
            self.assertEqual(lines[:4], ["ITEM: TIMESTEP", str(steps), "ITEM: NUMBER OF " + item,
                                         str(len(rows))], name)
            self.assertEqual(lines[4:7], ["ITEM: BOX BOUNDS pp pp fm", "0 5", "0 5"], name)
            self.assertEqual(float(lines[7].split()[1]), top, name)
            self.assertEqual(len(lines), 9 + len(rows), name)
        with open(os.path.join(out, "particles.dump")) as f:
            first = f.read().splitlines()[9].split()
        self.assertEqual([float(v) for v in first[2:]], [float(v) for v in particles[0][1:11]])
        with open(os.path.join(out, "packing.data")) as f:
            data = f.read()
        self.assertIn("\n%d atoms\n2 atom types\n" % len(particles), data)  # the rough base: type 2
        self.assertIn("\n0 %r zlo zhi\n" % top, data)
        atoms, velocities = data.split("\nAtoms # sphere\n\n")[1].split("\nVelocities\n\n")
        self.assertEqual(len(atoms.splitlines()), len(particles))
        self.assertEqual([[float(v) for v in l.split()[1:]] for l in velocities.splitlines()],
                         [[float(v) for v in p[4:10]] for p in particles])

    def test_bad_specs_exit_2_naming_the_field(self):
        cases = [({"n": -5}, "n"), ({"mu": -0.1}, "mu"), ({"scene": "box"}, "scene"),
                 ({"colour": 1}, "colour"), ({"box": [1, 1]}, "box"), ({"dt": 0.01}, "dt"),
                 ({"settle": {"max_time": "long"}}, "settle.max_time"), ({"seed": 1.5}, "seed")]
        for spec, field in cases:
            r = run_worker(spec, os.path.join(self.dir, "bad"))
            self.assertEqual(r.returncode, 2, (spec, r.stderr))
            self.assertIn(field, r.stderr, spec)
            self.assertFalse(os.path.exists(os.path.join(self.dir, "bad", "result.json")))
        r = run_worker("{not json", os.path.join(self.dir, "bad"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("not valid JSON", r.stderr)
        r = run_worker({"dt": 0.01}, os.path.join(self.dir, "bad"))
        self.assertIn("critical time step", r.stderr)

    def test_blow_up_fails_with_a_diagnostic_and_no_result_tables(self):
        # springs far too soft for the weight of the pile: overlaps pass 5 % of d
        spec = dict(SMALL, kn=30, dt=1e-3, settle={"max_time": 40})
        out = os.path.join(self.dir, "blow")
        r = run_worker(spec, out)
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("overlap", r.stderr)
        with open(os.path.join(out, "result.json")) as f:
            result = json.load(f)
        self.assertEqual(result["state"], "failed")
        self.assertEqual(result["error"]["code"], "simulation_error")
        self.assertNotIn("packing", result)
        self.assertFalse(os.path.exists(os.path.join(out, "contacts.csv")))
        self.assertFalse(os.path.exists(os.path.join(out, "particles.csv")))

    def test_interrupted_job_resumes_to_the_identical_result(self):
        spec = dict(SMALL, settle={"max_time": 12})
        ref = os.path.join(self.dir, "ref")
        self.assertEqual(run_worker(spec, ref).returncode, 0)
        out = os.path.join(self.dir, "resumed")
        os.makedirs(out)
        with open(os.path.join(out, "spec.json"), "w") as f:
            json.dump(spec, f)
        p = subprocess.Popen([WORKER, "run", os.path.join(out, "spec.json"), "--out", out],
                             stdout=subprocess.PIPE, text=True)
        for line in p.stdout:  # interrupt once it has made progress
            if json.loads(line)["event"] == "progress" and json.loads(line)["step"] >= 20000:
                p.send_signal(signal.SIGTERM)
                break
        p.stdout.read()
        p.stdout.close()
        self.assertEqual(p.wait(timeout=60), 3)
        self.assertTrue(os.path.exists(os.path.join(out, "checkpoint.bin")))
        self.assertFalse(os.path.exists(os.path.join(out, "result.json")))
        r = subprocess.run([WORKER, "run", os.path.join(out, "spec.json"), "--out", out],
                           capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn('"event":"resumed"', r.stdout)
        for name in ["contacts.csv", "particles.csv"]:
            with open(os.path.join(ref, name), "rb") as a, open(os.path.join(out, name), "rb") as b:
                self.assertEqual(a.read(), b.read(), name)


if __name__ == "__main__":
    unittest.main(verbosity=2)
