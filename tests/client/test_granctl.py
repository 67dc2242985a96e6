#!/usr/bin/env python3
"""Integration tests of granctl: the real granctl against the real granulard and its
real granular-worker, on 127.0.0.1 with a free port and a temporary data dir.

    GRANCTL=... GRANULARD=... GRANULAR_WORKER=... GRANULAR_SOURCE_DIR=... \
        python3 tests/client/test_granctl.py -v [Results|ExitCodes|Progress|Polish|Daemons|Restart]

CTest sets the environment (tests/client/CMakeLists.txt). Python 3 standard library only.
"""

import fcntl
import json
import os
import pty
import re
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import termios
import threading
import time
import unittest
import urllib.error
import urllib.parse
import urllib.request

GRANCTL = os.environ.get("GRANCTL", "granctl")
# the examples use the granular package, which needs NumPy: the system's Python has it
EXAMPLE_PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
GRANULARD = os.environ.get("GRANULARD", "granulard")
WORKER = os.environ.get("GRANULAR_WORKER", "")
SOURCE_DIR = os.environ.get(
    "GRANULAR_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

# A pour that settles (or reaches its time limit) in seconds with the real engine.
SMALL_BASE = {"scene": "periodic-rough", "n": 200, "box": [5, 5], "law": "hooke", "mu": 0.5,
              "seed": 1, "settle": {"max_time": 5}}

# Every name of a job's results; a list names the keys of an object.
RESULT_NAMES = {
    "job": None, "state": None, "params": None, "warnings": None,
    "packing": ["n", "phi_bulk", "z_mean", "z_mean_no_rattlers", "height", "contacts",
                "wall_contacts", "coulomb_fraction", "settled", "time"],
    "run": ["steps", "wall_s", "particle_steps_per_s", "threads", "engine_version"],
    "statistics": {
        "pfn": {"f": None, "p": None,
                "fit": ["method", "a", "b", "beta", "stderr", "deviance_per_dof", "bins",
                        "range"]},
        "pfn_partial": {"partial": ["excluded", "excluded_fraction", "bulk_mean_force"]}, "pft": None, "pfn_base": None, "pfn_wall": None,
        "force_correlation": ["r", "normal", "tangential"],
        "contact_rdf": ["r", "g"],
        "contact_angles": ["theta_deg", "all", "strong", "fcut"],
        "networks": ["fcut", "contacts_above", "force_above", "coordination", "mean_cluster_size"],
        "phi_profile": ["z", "phi"],
    },
}

# A pour whose results carry every statistic: a cylinder (flat base and side wall), mu > 0
# (tangential forces), and bulk margins small enough that the small pile has a bulk. ~5 s.
CYLINDER_BASE = {"scene": "cylinder", "n": 300, "diameter": 6, "law": "hooke", "mu": 0.5,
                 "seed": 1, "fill": 0.35, "settle": {"max_time": 15}}
CYLINDER_ANALYSIS = {"fcut": 2.0, "bulk_margin_base": 1, "bulk_margin_top": 1,
                     "bulk_margin_wall": 1}

# The golden cylinder: its bulk holds 6 particles, and it ends on its time limit. ~5 s.
NARROW_CYLINDER = {"scene": "cylinder", "n": 600, "diameter": 8, "mu": 0.3, "seed": 7,
                   "settle": {"max_time": 12}}

CONTACT_COLUMNS = "i,j,kind,fnx,fny,fnz,ftx,fty,ftz,cx,cy,cz,overlap"


def missing_names(value, required, prefix=""):
    """Dotted paths of the names in `required` that `value` lacks."""
    missing = []
    items = required.items() if isinstance(required, dict) else ((k, None) for k in required)
    for key, sub in items:
        path = prefix + key
        if not isinstance(value, dict) or key not in value:
            missing.append(path)
        elif sub is not None and isinstance(value[key], dict):
            missing += missing_names(value[key], sub, path + ".")
        elif sub is not None and value[key] is not None:
            missing.append(path + " (not an object)")
    return missing


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: The token of each running daemon, by URL: what a client that read DATA/token sends.
TOKENS = {}


class Daemon:
    """A granulard on 127.0.0.1:0 with a temporary data dir, stopped by its pid. granctl finds
    its token as a user's would: GRANULAR_DATA_DIR names the data directory."""

    def __init__(self, extra=(), port=0, root=None, prefix=()):
        """`extra`: more flags; `port`: a fixed port; `root`: reuse a data dir; `prefix`: a
        command to run the daemon under (e.g. nice)."""
        self.root = root or tempfile.mkdtemp(prefix="granctl-test-")
        self.owns_root = root is None
        self.data_dir = os.path.join(self.root, "data")
        self.log_path = os.path.join(self.root, "granulard.log")
        command = [*prefix, GRANULARD, "--listen", f"127.0.0.1:{port}", "--data-dir",
                   self.data_dir, "--jobs", "2", "--threads", "1", *extra]
        if WORKER:
            command += ["--worker", WORKER]
        self.log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=self.log)
        self.url = None
        deadline = time.monotonic() + 60
        line = b""
        while time.monotonic() < deadline and self.proc.poll() is None:
            ready, _, _ = select.select([self.proc.stdout], [], [], 0.5)
            if not ready:
                continue
            line = self.proc.stdout.readline()
            match = re.match(rb"listening on (\S+)", line)
            if match:
                self.url = "http://" + match.group(1).decode()
                break
        if self.url is None:
            self.stop()
            raise RuntimeError("granulard did not print 'listening on': " + self.tail())
        # keep draining stdout so that the daemon never blocks on a full pipe
        threading.Thread(target=self._drain, daemon=True).start()
        TOKENS[self.url] = self.token

    @property
    def token(self):
        """The token the daemon keeps in DATA/token (None with --no-auth or --token-file)."""
        try:
            with open(os.path.join(self.data_dir, "token")) as f:
                return f.readline().strip() or None
        except FileNotFoundError:
            return None

    def _drain(self):
        for chunk in iter(lambda: self.proc.stdout.read1(4096), b""):
            self.log.write(chunk)

    def tail(self):
        try:
            with open(self.log_path, "rb") as f:
                return f.read()[-3000:].decode(errors="replace")
        except OSError:
            return ""

    def stop(self):
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.kill(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.log.close()
        if self.owns_root:
            shutil.rmtree(self.root, ignore_errors=True)


class DaemonTestCase(unittest.TestCase):
    """Starts one daemon for the class; helpers to run granctl and to GET directly."""

    @classmethod
    def setUpClass(cls):
        cls.daemon = Daemon()
        # class cleanups run even when a subclass's setUpClass fails after this point, so a
        # failed setup never leaves a daemon behind
        cls.addClassCleanup(cls.daemon.stop)
        cls.url = cls.daemon.url
        cls.work = tempfile.mkdtemp(prefix="granctl-work-")
        cls.addClassCleanup(shutil.rmtree, cls.work, True)

    @classmethod
    def env(cls):
        env = {k: v for k, v in os.environ.items() if not k.startswith("GRANCTL_")}
        env["GRANCTL_SERVER"] = cls.url
        env["GRANULAR_DATA_DIR"] = cls.daemon.data_dir
        return env

    @classmethod
    def granctl(cls, *args, stdin=None, timeout=300):
        return subprocess.run([GRANCTL, *args], input=stdin, capture_output=True,
                              env=cls.env(), timeout=timeout, cwd=cls.work)

    @classmethod
    def http_get(cls, path):
        """(status, body bytes) of a direct GET."""
        request = urllib.request.Request(cls.url + path)
        if cls.daemon.token:
            request.add_header("Authorization", "Bearer " + cls.daemon.token)
        try:
            with urllib.request.urlopen(request, timeout=60) as response:
                return response.status, response.read()
        except urllib.error.HTTPError as error:
            return error.code, error.read()

    @classmethod
    def write_spec(cls, name, spec):
        path = os.path.join(cls.work, name)
        with open(path, "w") as f:
            json.dump(spec, f)
        return path

    @classmethod
    def submit(cls, spec, *args):
        """Submits a spec; returns the study JSON the server answered."""
        path = cls.write_spec(spec["name"] + ".json", spec)
        result = cls.granctl("submit", path, "-o", "json", *args)
        if result.returncode not in (0, 1):
            raise AssertionError(f"submit failed ({result.returncode}): {result.stderr.decode()}")
        return json.loads(result.stdout), result

    def assertOneLineError(self, result, code, *needles):
        stderr = result.stderr.decode()
        self.assertEqual(result.returncode, code, stderr)
        lines = [l for l in stderr.splitlines() if l.strip()]
        self.assertEqual(len(lines), 1, f"expected one line on stderr, got: {stderr!r}")
        self.assertTrue(lines[0].startswith("granctl: "), lines[0])
        for needle in needles:
            self.assertIn(needle, lines[0])


class Results(DaemonTestCase):
    """Acceptance 1 and 4: submit --wait, fetch results, byte-identical -o json, the Python example."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        spec = {"name": "client-results", "base": CYLINDER_BASE,
                "sweep": {"mu": [0.1, 0.5], "seed": [1, 2]}, "analysis": CYLINDER_ANALYSIS}
        cls.study, cls.submitted = cls.submit(spec, "--wait")
        cls.study_id = cls.study["id"]
        cls.job_ids = [j["id"] for j in cls.study["jobs"]]

    def test_submit_wait_succeeds(self):
        self.assertEqual(self.submitted.returncode, 0,
                         self.submitted.stderr.decode() + self.daemon.tail())
        self.assertEqual(len(self.job_ids), 4)
        self.assertEqual(self.study["state"], "succeeded")
        self.assertTrue(all(j["state"] == "succeeded" for j in self.study["jobs"]))
        # -o json: progress went to stderr, stdout is only the study
        self.assertIn(self.study_id, self.submitted.stderr.decode())

    def test_fetch_results_carries_every_design_name(self):
        for job in self.job_ids:
            result = self.granctl("fetch", "results", job)
            self.assertEqual(result.returncode, 0, result.stderr.decode())
            body = json.loads(result.stdout)
            self.assertEqual(missing_names(body, RESULT_NAMES), [], f"job {job}")
            self.assertEqual(body["job"], job)
            self.assertEqual(body["state"], "succeeded")
            self.assertGreater(len(body["statistics"]["pfn"]["f"]), 0)

    def test_json_output_is_byte_identical(self):
        job = self.job_ids[0]
        sql = "SELECT id, state FROM jobs ORDER BY id"
        cases = [
            (["fetch", "results", job], f"/v1/jobs/{job}/results"),
            (["fetch", "results", self.study_id], f"/v1/studies/{self.study_id}/results"),
            (["fetch", "results", "--study", self.study_id], f"/v1/studies/{self.study_id}/results"),
            (["status", job, "-o", "json"], f"/v1/jobs/{job}"),
            (["status", self.study_id, "-o", "json"], f"/v1/studies/{self.study_id}"),
            (["-o", "json", "studies"], "/v1/studies"),
            (["jobs", "--study", self.study_id, "-o", "json"], f"/v1/jobs?study={self.study_id}"),
            (["query", sql, "-o", "json"], "/v1/query?sql=" + urllib.parse.quote(sql)),
            (["fetch", "plot", job, "-o", "json"], f"/v1/jobs/{job}/plots"),
        ]
        for args, path in cases:
            with self.subTest(args=args):
                result = self.granctl(*args)
                self.assertEqual(result.returncode, 0, result.stderr.decode())
                status, body = self.http_get(path)
                self.assertEqual(status, 200)
                self.assertEqual(result.stdout, body if body.endswith(b"\n") else body + b"\n")
                json.loads(result.stdout)

    def test_study_results_aggregate_over_seeds(self):
        result = self.granctl("fetch", "results", self.study_id)
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        body = json.loads(result.stdout)
        self.assertEqual(len(body["groups"]), 2)
        for group in body["groups"]:
            self.assertEqual(group["samples"], 2)
            self.assertIn("mean", group["statistics"]["pfn"]["p"])

    def test_table_output(self):
        for args in (["fetch", "results", self.job_ids[0], "-o", "table"],
                     ["fetch", "results", self.study_id, "-o", "table"],
                     ["status", self.study_id], ["status", self.job_ids[0]], ["studies"],
                     ["jobs"], ["status"], ["query", "SELECT count(*) AS n FROM jobs"]):
            with self.subTest(args=args):
                result = self.granctl(*args)
                self.assertEqual(result.returncode, 0, result.stderr.decode())
                self.assertTrue(result.stdout.strip())
        table = self.granctl("fetch", "results", self.study_id, "-o", "table").stdout.decode()
        self.assertIn("mu=0.1", table)
        self.assertIn("±", table)

    def test_fetch_contacts_streams_csv_and_json(self):
        job = self.job_ids[1]
        path = os.path.join(self.work, "contacts.csv")
        result = self.granctl("fetch", "contacts", job, "-O", path)
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        with open(path, "rb") as f:
            written = f.read()
        self.assertTrue(written.decode().startswith(CONTACT_COLUMNS), written[:200])
        self.assertGreater(written.count(b"\n"), 10)
        self.assertEqual(written, self.http_get(f"/v1/jobs/{job}/contacts?format=csv")[1])
        as_json = self.granctl("fetch", "contacts", job, "--format", "json")
        self.assertEqual(as_json.returncode, 0, as_json.stderr.decode())
        self.assertEqual(len(json.loads(as_json.stdout)["contacts"]), written.count(b"\n") - 1)
        particles = self.granctl("fetch", "particles", job)
        self.assertEqual(particles.returncode, 0, particles.stderr.decode())
        self.assertTrue(particles.stdout.startswith(b"id,x,y,z,"))

    def test_fetch_lammps_formats(self):
        """The LAMMPS dump and data files carry the stored numbers exactly, and LAMMPS reads them."""
        job = self.job_ids[1]
        params = json.loads(self.granctl("fetch", "results", job).stdout)
        steps, diameter = params["run"]["steps"], params["params"]["diameter"]

        def fetch(table, fmt):
            path = os.path.join(self.work, f"{table}.{fmt}")
            result = self.granctl("fetch", table, job, "--format", fmt, "-O", path, "--force")
            self.assertEqual(result.returncode, 0, result.stderr.decode())
            with open(path) as f:
                return path, f.read()

        csv_particles = [l.split(",") for l in self.granctl(
            "fetch", "particles", job).stdout.decode().splitlines()[1:]]
        csv_contacts = [l.split(",") for l in self.granctl(
            "fetch", "contacts", job).stdout.decode().splitlines()[1:]]
        top = max(float(p[3]) + float(p[10]) for p in csv_particles)
        box = [[-diameter / 2, diameter / 2], [-diameter / 2, diameter / 2], [0.0, top]]

        def frame(text, count_item, columns):
            lines = text.splitlines()
            self.assertEqual(lines[0:2], ["ITEM: TIMESTEP", str(steps)])
            self.assertEqual(lines[2], "ITEM: NUMBER OF " + count_item)
            self.assertEqual(lines[4], "ITEM: BOX BOUNDS fm fm fm")  # the cylinder
            self.assertEqual([[float(v) for v in l.split()] for l in lines[5:8]], box)
            self.assertEqual(lines[8], columns)
            rows = [l.split() for l in lines[9:]]
            self.assertEqual(len(rows), int(lines[3]))
            return rows

        _, dump = fetch("particles", "lammps")
        atoms = frame(dump, "ATOMS",
                      "ITEM: ATOMS id type x y z vx vy vz omegax omegay omegaz radius")
        self.assertEqual(len(atoms), len(csv_particles))
        for a, c in zip(atoms, csv_particles):  # id+1; type 1 mobile, 2 frozen; the same doubles
            self.assertEqual(int(a[0]), int(c[0]) + 1)
            self.assertEqual(a[1], "2" if c[11] == "1" else "1")
            self.assertEqual([float(v) for v in a[2:]], [float(v) for v in c[1:11]])

        _, local = fetch("contacts", "lammps")
        entries = frame(local, "ENTRIES",
                        "ITEM: ENTRIES i j kind fnx fny fnz ftx fty ftz cx cy cz overlap")
        self.assertEqual(len(entries), len(csv_contacts))
        kinds = {("pp", ""): "1", ("pf", ""): "2", ("pw", "base"): "3", ("pw", "cylinder"): "4"}
        for e, c in zip(entries, csv_contacts):
            self.assertEqual(int(e[0]), int(c[0]) + 1)
            self.assertEqual(int(e[1]), int(c[1]) + 1 if c[1] else 0)
            self.assertEqual(e[2], kinds[(c[2], c[16])])
            self.assertEqual([float(v) for v in e[3:]], [float(v) for v in c[3:13]])
        self.assertEqual({e[2] for e in entries}, {"1", "3", "4"})  # the cylinder's walls too

        data_path, data = fetch("particles", "lammps-data")
        head, rest = data.split("\nAtoms # sphere\n\n")
        atom_lines, velocity_lines = rest.split("\nVelocities\n\n")
        self.assertIn(f"\n{len(csv_particles)} atoms\n", head)
        for line, c in zip(atom_lines.splitlines(), csv_particles):
            f = line.split()
            self.assertEqual([int(f[0]), float(f[2])], [int(c[0]) + 1, 2 * float(c[10])])
            self.assertAlmostEqual(float(f[3]) * 3.141592653589793 / 6 * float(f[2]) ** 3, 1.0,
                                   places=12)  # unit mass
            self.assertEqual([float(v) for v in f[4:7]], [float(v) for v in c[1:4]])
        self.assertEqual([[float(v) for v in l.split()[1:]] for l in velocity_lines.splitlines()],
                         [[float(v) for v in c[4:10]] for c in csv_particles])

        bad = self.granctl("fetch", "contacts", job, "--format", "lammps-data")
        self.assertEqual(bad.returncode, 2, bad.stderr.decode())
        status, body = self.http_get(f"/v1/jobs/{job}/contacts?format=lammps-data")
        self.assertEqual(status, 400)
        self.assertEqual(json.loads(body)["error"]["field"], "format")
        self.assertIn("json, csv or lammps", json.loads(body)["error"]["message"])

        lmp = shutil.which(os.environ.get("GRANULAR_LMP", "lmp"))
        if lmp is None:
            print("lmp not installed: LAMMPS's reading of the files not checked", file=sys.stderr)
            return
        # LAMMPS reads the data file, its velocities zeroed, then the dump's back in; it writes
        # what it holds at full precision: the stored doubles again (and unit masses)
        deck = os.path.join(self.work, "in.read")
        out = os.path.join(self.work, "lammps.dump")
        with open(deck, "w") as f:
            f.write(f"units lj\natom_style sphere\nboundary fm fm fm\nread_data {data_path}\n"
                    "velocity all set 0 0 0\n"
                    f"read_dump {os.path.join(self.work, 'particles.lammps')} {steps} "
                    "x y z vx vy vz box no\n"
                    f"write_dump all custom {out} id type x y z vx vy vz mass "
                    "modify sort id format float %.17g\n")
        run = subprocess.run([lmp, "-in", deck, "-log", "none", "-screen", "none"],
                             cwd=self.work, capture_output=True, timeout=120)
        self.assertEqual(run.returncode, 0, run.stdout.decode()[-2000:] + run.stderr.decode())
        with open(out) as f:
            back = [l.split() for l in f.read().split("mass\n", 1)[1].splitlines()]
        self.assertEqual(len(back), len(csv_particles))
        for b, c in zip(back, csv_particles):
            self.assertEqual(int(b[0]), int(c[0]) + 1)
            self.assertEqual([float(v) for v in b[2:8]], [float(v) for v in c[1:7]])
            self.assertAlmostEqual(float(b[8]), 1.0, places=12)

    def test_fetch_plot(self):
        job = self.job_ids[0]
        listing = json.loads(self.granctl("-o", "json", "fetch", "plot", job).stdout)
        self.assertIn("pfn", listing["plots"])
        path = os.path.join(self.work, "pfn.svg")
        result = self.granctl("fetch", "plot", job, "pfn", "-O", path)
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        with open(path, "rb") as f:
            self.assertIn(b"<svg", f.read(4096))
        missing = self.granctl("fetch", "plot", job, "no_such_plot", "-O",
                               os.path.join(self.work, "x.svg"))
        self.assertOneLineError(missing, 1, "no_such_plot")
        self.assertFalse(os.path.exists(os.path.join(self.work, "x.svg")))

    def test_fetch_pfn_example(self):
        script = os.path.join(SOURCE_DIR, "client", "examples", "fetch_pfn.py")
        result = subprocess.run([EXAMPLE_PYTHON, script, self.url, self.study_id],
                                capture_output=True, timeout=60, env=self.env())
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        text = result.stdout.decode()
        self.assertEqual(text.count("# pfn "), 2, text[:500])
        self.assertIn("mu=0.1", text)
        rows = [l for l in text.splitlines() if l and not l.startswith("#")]
        self.assertGreater(len(rows), 5)
        for row in rows:
            self.assertEqual(len(row.split("\t")), 3, row)
            float(row.split("\t")[0])


class ExitCodes(DaemonTestCase):
    """Acceptance 2: exit codes 0, 1, 2 and one clear line on stderr."""

    def test_usage_errors_exit_2(self):
        self.assertOneLineError(self.granctl("frobnicate"), 2, "unknown verb 'frobnicate'")
        self.assertOneLineError(self.granctl("status", "--no-such-flag"), 2, "--no-such-flag")
        self.assertOneLineError(self.granctl("-o", "xml", "jobs"), 2, "xml")
        self.assertOneLineError(self.granctl(), 2, "verb")
        self.assertOneLineError(self.granctl("fetch"), 2)
        self.assertOneLineError(self.granctl("jobs", "--state", "sleeping"), 2, "sleeping")

    def test_bad_files_exit_2(self):
        self.assertOneLineError(self.granctl("submit", os.path.join(self.work, "absent.json")),
                                2, "cannot read", "absent.json")
        broken = os.path.join(self.work, "broken.json")
        with open(broken, "w") as f:
            f.write('{"name": "x",\n "base": {"n": 200,,}}')
        self.assertOneLineError(self.granctl("submit", broken), 2, "broken.json:2:", "JSON")
        self.assertOneLineError(self.granctl("submit", "-", stdin=b"[1, 2]"), 2, "not a JSON object")
        # the server rejects an unknown field with 400 naming it: exit 2
        spec = {"name": "bad-field", "base": dict(SMALL_BASE, colour="red")}
        result = self.granctl("submit", self.write_spec("bad-field.json", spec))
        self.assertOneLineError(result, 2, "colour", "HTTP 400")
        spec = {"name": "bad-range", "base": dict(SMALL_BASE, mu=-0.1)}
        result = self.granctl("submit", self.write_spec("bad-range.json", spec))
        self.assertOneLineError(result, 2, "mu", "HTTP 400")

    def test_unknown_id_exit_1(self):
        """Not found is a failure (1), not a usage error (2)."""
        for args in (["status", "0123456789abcdef"], ["fetch", "results", "0123456789abcdef"],
                     ["cancel", "0123456789abcdef"], ["fetch", "contacts", "0123456789abcdef"],
                     ["logs", "0123456789abcdef"], ["delete", "0123456789abcdef"]):
            with self.subTest(args=args):
                self.assertOneLineError(self.granctl(*args), 1, "0123456789abcdef")
        # usage stays 2
        self.assertOneLineError(self.granctl("status", "--no-such-flag"), 2)

    def test_server_down_exit_1(self):
        port = free_port()
        result = subprocess.run([GRANCTL, "--server", f"http://127.0.0.1:{port}", "jobs"],
                                capture_output=True, env=self.env(), timeout=60)
        self.assertOneLineError(result, 1, f"cannot connect to http://127.0.0.1:{port}",
                                "connection refused", "is granulard running")
        env = dict(self.env(), GRANCTL_SERVER=f"http://127.0.0.1:{port}")
        result = subprocess.run([GRANCTL, "studies"], capture_output=True, env=env, timeout=60)
        self.assertOneLineError(result, 1, "cannot connect")

    def test_success_and_failed_job(self):
        ok, result = self.submit({"name": "exit-ok", "base": SMALL_BASE}, "--wait")
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        self.assertEqual(ok["state"], "succeeded")
        # soft springs: the pile sinks into itself and the worker stops with an overlap diagnostic
        # (dt 1e-3: the step may not be below 1/1000 of their collision time, 0.5 tau)
        spec = {"name": "exit-fail",
                "base": dict(SMALL_BASE, kn=20, dt=1e-3, n=200, box=[4, 4],
                             settle={"max_time": 10})}
        failed, result = self.submit(spec, "--wait")
        stderr = result.stderr.decode()
        self.assertEqual(result.returncode, 1, stderr + self.daemon.tail())
        self.assertEqual(failed["state"], "failed")
        self.assertRegex(stderr.splitlines()[-1], r"^granctl: 1 of 1 jobs failed \(job \w+: .+\)")
        job = failed["jobs"][0]["id"]
        # results of a failed job: 409, exit 1, with the job's diagnostic
        self.assertOneLineError(self.granctl("fetch", "results", job), 1, "failed", "HTTP 409")
        watch = self.granctl("status", job, "--watch")
        self.assertEqual(watch.returncode, 1)
        # cancelling an ended job: 409, exit 1
        self.assertOneLineError(self.granctl("cancel", job), 1, "HTTP 409")

    def test_help_on_every_verb(self):
        verbs = [[], ["submit"], ["status"], ["fetch"], ["fetch", "results"],
                 ["fetch", "contacts"], ["fetch", "particles"], ["fetch", "plot"], ["cancel"],
                 ["query"], ["studies"], ["jobs"], ["delete"], ["logs"], ["version"],
                 ["completion"], ["man"]]
        for verb in verbs:
            with self.subTest(verb=verb):
                result = self.granctl(*verb, "--help")
                self.assertEqual(result.returncode, 0, result.stderr.decode())
                self.assertIn(b"Example:", result.stdout)
                self.assertIn(b"granctl", result.stdout)


def run_in_pty(argv, env, timeout=120, columns=120):
    """Runs argv under a pseudo-terminal; returns (exit code, everything it wrote)."""
    pid, fd = pty.fork()
    if pid == 0:
        try:
            os.execve(argv[0], argv, env)
        finally:
            os._exit(127)
    fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", 40, columns, 0, 0))
    output = b""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.5)
        if not ready:
            continue
        try:
            chunk = os.read(fd, 65536)
        except OSError:  # EIO: the child closed the terminal
            break
        if not chunk:
            break
        output += chunk
    else:
        os.kill(pid, signal.SIGKILL)
    os.close(fd)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status), output


class Progress(DaemonTestCase):
    """Acceptance 3: --watch draws bars on a terminal and plain lines elsewhere; cancel."""

    # long enough that a watcher polling every 0.2 s sees it run
    LONGER = CYLINDER_BASE

    def test_watch_on_a_terminal_redraws_bars(self):
        study, _ = self.submit({"name": "watch-tty", "base": self.LONGER, "sweep": {"seed": [1, 2]}})
        code, output = run_in_pty([GRANCTL, "status", study["id"], "--watch", "--interval", "0.2"],
                                  self.env())
        text = output.decode(errors="replace")
        self.assertEqual(code, 0, text[-2000:])
        redraws = len(re.findall(r"\x1b\[\d+A", text))
        self.assertGreaterEqual(redraws, 2, text[-2000:])  # redrawn in place, more than once
        bars = re.findall(r"\[[#.]{24}\]", text)
        self.assertGreater(len(bars), 4)
        self.assertIn("[" + "#" * 24 + "]", text)  # finished bars are full
        self.assertRegex(text, r"running\s+\[[#.]{24}\] [\d.]+%  step \d+/\d+")
        self.assertRegex(text, r"p-steps/s")
        self.assertIn("ETA", text)
        self.assertIn("seed=1", text)

    def test_submit_wait_on_a_terminal(self):
        spec = {"name": "wait-tty", "base": dict(self.LONGER, seed=7)}
        path = self.write_spec("wait-tty.json", spec)
        code, output = run_in_pty([GRANCTL, "submit", path, "--wait", "--interval", "0.2"],
                                  self.env())
        text = output.decode(errors="replace")
        self.assertEqual(code, 0, text[-2000:])
        self.assertRegex(text, r"\x1b\[\d+A")
        self.assertIn("granctl fetch results", text)

    def test_watch_without_terminal_prints_lines(self):
        study, _ = self.submit({"name": "watch-plain", "base": self.LONGER, "sweep": {"seed": [3, 4]}})
        result = self.granctl("status", study["id"], "--watch", "--interval", "0.2")
        text = result.stdout.decode()
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        self.assertNotIn("\x1b", text)
        self.assertNotIn("\r", text)
        lines = text.splitlines()
        self.assertGreaterEqual(len(lines), 3)
        for job in study["jobs"]:
            self.assertTrue(any(job["id"] in l and "succeeded" in l for l in lines), text)
        # -o json: lines on stderr, the study's body on stdout
        result = self.granctl("status", study["id"], "--watch", "-o", "json")
        self.assertEqual(result.returncode, 0)
        self.assertEqual(result.stdout, self.http_get(f"/v1/studies/{study['id']}")[1] + b"\n")
        self.assertIn(b"succeeded", result.stderr)

    def test_cancel(self):
        spec = {"name": "to-cancel", "base": dict(SMALL_BASE, n=3000, box=[10, 10],
                                                  settle={"max_time": 200})}
        study, _ = self.submit(spec)
        job = study["jobs"][0]["id"]
        result = self.granctl("cancel", job)
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        deadline = time.monotonic() + 60
        state = None
        while time.monotonic() < deadline:
            state = json.loads(self.granctl("status", job, "-o", "json").stdout)["state"]
            if state == "cancelled":
                break
            time.sleep(0.3)
        self.assertEqual(state, "cancelled")
        watch = self.granctl("status", study["id"], "--watch")
        self.assertEqual(watch.returncode, 1)
        self.assertIn(b"cancelled", watch.stderr)


BUILD_DIR = os.environ.get("GRANULAR_BUILD_DIR", "")


def http_request(url, method="GET", body=None, token=None):
    """(status, body bytes, content type) of one request, with `token`, by default the token of
    the daemon serving `url` ("" for none)."""
    if token is None:
        token = next((t for base, t in TOKENS.items() if url.startswith(base + "/")), None)
    request = urllib.request.Request(url, data=body, method=method)
    if body is not None:
        request.add_header("Content-Type", "application/json")
    if token:
        request.add_header("Authorization", "Bearer " + token)
    try:
        with urllib.request.urlopen(request, timeout=60) as response:
            return response.status, response.read(), response.headers.get("Content-Type", "")
    except urllib.error.HTTPError as error:
        return error.code, error.read(), error.headers.get("Content-Type", "")


def too_precise(text):
    """The decimal numbers in `text` with more than 4 significant digits."""
    return [m for m in re.findall(r"\d+\.\d+", text)
            if len(m.replace(".", "").lstrip("0")) > 4]


class Polish(DaemonTestCase):
    """One test per friction point of granctl's interface (files, validation, order, tables,
    prefixes, exit codes, output, the extra verbs)."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.spec = {"name": "dt-sweep", "base": SMALL_BASE, "sweep": {"dt": [1e-4, 2e-4]}}
        cls.study, result = cls.submit(cls.spec, "--wait")
        if result.returncode != 0:
            raise AssertionError(result.stderr.decode() + cls.daemon.tail())
        cls.study_id = cls.study["id"]
        cls.job_ids = [j["id"] for j in cls.study["jobs"]]
        # a pile with a bulk, so that its P(f_n) has a fit with standard errors
        fitted, result = cls.submit({"name": "fitted", "base": dict(CYLINDER_BASE, n=600),
                                     "analysis": CYLINDER_ANALYSIS}, "--wait")
        if result.returncode != 0:
            raise AssertionError(result.stderr.decode() + cls.daemon.tail())
        cls.fitted_job = fitted["jobs"][0]["id"]
        # the golden cylinder (tests/regression/specs/cylinder.json): D = 8 and n = 600 leave 6
        # particles in the default bulk region, and the run ends on its time limit
        cls.narrow_spec = {"name": "narrow", "base": NARROW_CYLINDER}
        narrow, result = cls.submit(cls.narrow_spec, "--wait")
        if result.returncode != 0:
            raise AssertionError(result.stderr.decode() + cls.daemon.tail())
        cls.narrow_study = narrow["id"]
        cls.narrow_job = narrow["jobs"][0]["id"]

    def test_files_are_capital_O_and_never_overwritten_silently(self):
        job = self.job_ids[0]
        result = self.granctl("fetch", "contacts", job, "-o", "json")
        self.assertOneLineError(result, 2, "-O")
        self.assertFalse(os.path.exists(os.path.join(self.work, "json")))
        path = os.path.join(self.work, "c.csv")
        self.assertEqual(self.granctl("fetch", "contacts", job, "-O", path).returncode, 0)
        with open(path, "rb") as f:
            first = f.read()
        self.assertTrue(first.startswith(b"i,j,kind"))
        again = self.granctl("fetch", "plot", job, "pfn", "-O", path)
        self.assertOneLineError(again, 2, "exists", "--force")
        with open(path, "rb") as f:
            self.assertEqual(f.read(), first)
        forced = self.granctl("fetch", "plot", job, "pfn", "-O", path, "--force")
        self.assertEqual(forced.returncode, 0, forced.stderr.decode())
        with open(path, "rb") as f:
            self.assertIn(b"<svg", f.read(4096))
        self.assertEqual([n for n in os.listdir(self.work) if n.startswith(".c.csv")], [])

    def test_analysis_block_validated_at_submit_and_dry_run(self):
        bad = {"name": "typo", "base": SMALL_BASE, "analysis": {"f_cut": 2}}
        result = self.granctl("submit", self.write_spec("typo.json", bad))
        self.assertOneLineError(result, 2, "analysis.f_cut", "HTTP 400")
        status, body, _ = http_request(self.url + "/v1/studies", "POST", json.dumps(bad).encode())
        self.assertEqual(status, 400)
        self.assertEqual(json.loads(body)["error"]["field"], "analysis.f_cut")
        dry = self.write_spec("dry.json", {"name": "dry", "base": dict(SMALL_BASE, seed=99)})
        result = self.granctl("submit", dry, "--dry-run", "-o", "json")
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        plan = json.loads(result.stdout)
        self.assertTrue(plan["dry_run"])
        self.assertEqual(plan["new_jobs"], 1)
        listed = json.loads(self.http_get("/v1/studies")[1])["studies"]
        self.assertNotIn(plan["id"], [s["id"] for s in listed])
        self.assertOneLineError(self.granctl("submit", self.write_spec("typo.json", bad),
                                             "--dry-run"), 2, "analysis.f_cut")

    def test_lists_are_newest_first(self):
        ids = []
        for k in range(3):
            study, result = self.submit(dict(self.spec, name=f"order-{k}"))
            ids.append(study["id"])
            time.sleep(0.01)
        listed = json.loads(self.granctl("studies", "--limit", "2", "-o", "json").stdout)
        self.assertEqual([s["id"] for s in listed["studies"]], [ids[2], ids[1]])
        table = self.granctl("studies").stdout.decode().splitlines()
        self.assertTrue(table[1].startswith(ids[2]), table)
        newest = json.loads(self.granctl("jobs", "--limit", "1", "-o", "json").stdout)["jobs"]
        all_jobs = json.loads(self.http_get("/v1/jobs")[1])["jobs"]
        self.assertEqual(newest[0]["id"], all_jobs[0]["id"])
        created = [j["created_at"] for j in all_jobs]
        self.assertEqual(created, sorted(created, reverse=True))

    def test_jobs_table_shows_swept_parameters_study_settled_error(self):
        result = self.granctl("jobs", "--study", self.study_id)
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        lines = result.stdout.decode().splitlines()
        header = lines[0].split()
        for column in ("JOB", "STUDY", "STATE", "DT", "SETTLED", "ERROR"):
            self.assertIn(column, header)
        rows = lines[1:]
        self.assertEqual(len(rows), 2)
        self.assertNotEqual(rows[0].split()[1:], rows[1].split()[1:])  # the dt column differs
        dt = header.index("DT")
        self.assertEqual(sorted(r.split()[dt] for r in rows), ["0.0001", "0.0002"])
        self.assertTrue(all(r.split()[1] == self.study_id[:12] for r in rows))
        self.assertTrue(all(r.split()[header.index("SETTLED")] in ("yes", "no") for r in rows))
        studies = self.granctl("studies").stdout.decode()
        row = next(l for l in studies.splitlines() if l.startswith(self.study_id))
        self.assertIn("succeeded", row)
        self.assertIn("2 (2 succeeded)", row)
        self.assertIn("STATE", studies.splitlines()[0])

    def test_warnings_and_an_unsettled_success_are_shown(self):
        # the results: warnings, and a skipped fit as null with its reason
        narrow = json.loads(self.granctl("fetch", "results", self.narrow_job).stdout)
        self.assertFalse(narrow["packing"]["settled"])
        self.assertEqual(narrow["packing"]["bulk_particles"], 6)
        warnings = narrow["warnings"]
        self.assertIn("not settled: the run ended on time_limit at t = 12 before a settle "
                      "criterion held", warnings)
        self.assertIn("bulk holds 6 particles (fewer than 100): phi_bulk and z_mean unreliable",
                      warnings)
        tiny = json.loads(self.granctl("fetch", "results", self.job_ids[0]).stdout)
        pfn = tiny["statistics"]["pfn"]
        self.assertIsNone(pfn["fit"])
        self.assertRegex(pfn["fit_skipped"], r"^\d+ samples in the fit range, at least 100 needed$")
        self.assertIn("pfn fit skipped: " + pfn["fit_skipped"], tiny["warnings"])
        table = self.granctl("fetch", "results", self.job_ids[0], "-o", "table").stdout.decode()
        self.assertIn("  pfn          skipped: " + pfn["fit_skipped"] + "\n", table)
        fitted = json.loads(self.granctl("fetch", "results", self.fitted_job).stdout)
        self.assertEqual(fitted["statistics"]["pfn"]["fit"]["method"], "poisson")
        partial = fitted["statistics"]["pfn_partial"]["partial"]
        self.assertGreaterEqual(partial["excluded_fraction"], 0.0)
        self.assertGreater(partial["bulk_mean_force"], 1.0)
        # granctl status JOB and STUDY, and submit --wait, show both
        job = self.granctl("status", self.narrow_job)
        self.assertEqual(job.returncode, 0, job.stderr.decode())
        text = job.stdout.decode()
        self.assertIn("state    succeeded (time limit, not settled)\n", text)
        self.assertIn("warning  bulk holds 6 particles", text)
        study = self.granctl("status", self.narrow_study)
        text = study.stdout.decode()
        self.assertIn("succeeded (time limit, not settled)", text)
        self.assertIn("\nwarnings\n  %s  not settled: " % self.narrow_job, text)
        self.assertIn("\n  %s  bulk holds 6 particles" % self.narrow_job, text)
        again = self.granctl("submit", self.write_spec("narrow.json", self.narrow_spec), "--wait")
        self.assertEqual(again.returncode, 0, again.stderr.decode())
        text = again.stdout.decode()
        self.assertIn("job %s: succeeded (time limit, not settled)" % self.narrow_job, text)
        self.assertIn("  %s  bulk holds 6 particles" % self.narrow_job, text)

    def test_unique_prefixes_are_accepted(self):
        job = self.job_ids[0]
        for args in (["status", job[:12]], ["fetch", "results", job[:8]],
                     ["status", self.study_id[:12], "-o", "json"], ["logs", job[:12]],
                     ["jobs", "--study", self.study_id[:10]]):
            with self.subTest(args=args):
                result = self.granctl(*args)
                self.assertEqual(result.returncode, 0, result.stderr.decode())
        self.assertEqual(json.loads(self.granctl("fetch", "results", job[:10]).stdout)["job"], job)
        # seventeen ids share a first hex digit with another one: ambiguous, candidates listed
        for k in range(17):
            self.submit(dict(self.spec, name=f"many-{k}"))
        ids = [s["id"] for s in json.loads(self.http_get("/v1/studies?limit=100")[1])["studies"]]
        ids += [j["id"] for j in json.loads(self.http_get("/v1/jobs")[1])["jobs"]]
        first = next(c for c in "0123456789abcdef" if sum(i.startswith(c) for i in ids) > 1)
        result = self.granctl("status", first)
        self.assertOneLineError(result, 2, "ambiguous")
        for candidate in [i for i in ids if i.startswith(first)][:2]:
            self.assertIn(candidate, result.stderr.decode())

    def test_output_newline_times_numbers_errors(self):
        result = self.granctl("studies", "-o", "json")
        self.assertTrue(result.stdout.endswith(b"\n"))
        job = self.job_ids[0]
        table = self.granctl("status", job).stdout.decode()
        self.assertRegex(table, r"created\s+\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ")
        self.assertNotRegex(table, r"\dE-?\d")  # no 1E-8, no 6.47E0
        self.assertEqual(too_precise(table), [])
        results = json.loads(self.granctl("fetch", "results", self.fitted_job).stdout)
        fit = results["statistics"]["pfn"]["fit"]
        self.assertIsInstance(fit["stderr"]["beta"], float)
        text = self.granctl("fetch", "results", self.fitted_job, "-o", "table").stdout.decode()
        line = next(l for l in text.splitlines() if l.strip().startswith("pfn "))
        self.assertRegex(line, r"a=\S+ ± \S+  b=\S+ ± \S+  beta=\S+ ± \S+")
        self.assertNotRegex(text, r"\dE-?\d")
        self.assertEqual(too_precise(text), [])

    def test_logs_delete_version(self):
        job = self.job_ids[1]
        result = self.granctl("logs", job)
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        with open(os.path.join(self.daemon.data_dir, "jobs", job, "worker.log"), "rb") as f:
            self.assertEqual(result.stdout, f.read())
        # two studies share the jobs: deleting one keeps them, deleting the other removes them
        a, _ = self.submit(dict(self.spec, name="share-a", base=dict(SMALL_BASE, seed=5)), "--wait")
        b, _ = self.submit(dict(self.spec, name="share-b", base=dict(SMALL_BASE, seed=5)))
        shared = [j["id"] for j in a["jobs"]]
        result = self.granctl("delete", a["id"])
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        self.assertIn("kept 2", result.stdout.decode())
        self.assertOneLineError(self.granctl("status", a["id"]), 1, a["id"])
        for j in shared:
            self.assertEqual(self.granctl("status", j).returncode, 0)
        self.assertEqual(self.granctl("delete", b["id"][:12]).returncode, 0)
        for j in shared:
            self.assertEqual(self.granctl("status", j).returncode, 1)
        version = self.granctl("version")
        self.assertEqual(version.returncode, 0, version.stderr.decode())
        self.assertRegex(version.stdout.decode(), r"client\s+granctl \d+\.\d+")
        self.assertRegex(version.stdout.decode(), r"server\s+granulard \d+\.\d+")

    def test_watch_and_wait_are_one_flag_and_suggestions(self):
        for args in (["status", self.study_id, "--wait"], ["status", self.job_ids[0], "--watch"]):
            self.assertEqual(self.granctl(*args).returncode, 0)
        study, result = self.submit(dict(self.spec, name="watch-flag"), "--watch")
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        self.assertOneLineError(self.granctl("fetch", "result", self.study_id), 2,
                                "did you mean 'results'")
        self.assertOneLineError(self.granctl("fetch", "plots", self.study_id), 2,
                                "did you mean 'plot'")
        self.assertOneLineError(self.granctl("stauts"), 2, "did you mean 'status'")
        self.assertOneLineError(self.granctl("status", "--wach"), 2, "did you mean --watch")

    def test_completion_and_man_page(self):
        script = self.granctl("completion", "bash").stdout.decode()
        probe = ('source /dev/stdin; COMP_WORDS=(granctl fetch co); COMP_CWORD=2; _granctl; '
                 'echo "${COMPREPLY[@]}"; COMP_WORDS=(granctl fetch plot J --f); COMP_CWORD=4; '
                 '_granctl; echo "${COMPREPLY[@]}"')
        out = subprocess.run(["bash", "-c", probe], input=script.encode(), capture_output=True,
                             timeout=30)
        self.assertEqual(out.stdout.decode().splitlines(), ["contacts", "--force"],
                         out.stderr.decode())
        self.assertTrue(self.granctl("completion", "zsh").stdout.startswith(b"#compdef granctl"))
        man = self.granctl("man").stdout.decode()
        self.assertTrue(man.startswith(".TH GRANCTL 1"))
        for verb in ("submit", "status", "fetch contacts", "delete", "logs", "completion"):
            self.assertIn(f'.SS "granctl {verb}', man)
        self.assertIn("\\-\\-dry\\-run", man)
        if shutil.which("groff"):
            render = subprocess.run(["groff", "-man", "-Tutf8", "-ww"], input=man.encode(),
                                    capture_output=True, timeout=30)
            self.assertEqual(render.returncode, 0)
            self.assertEqual(render.stderr, b"", render.stderr.decode())

    def test_cmake_install_puts_programs_man_page_and_completions(self):
        if not BUILD_DIR:
            self.skipTest("GRANULAR_BUILD_DIR not set")
        prefix = tempfile.mkdtemp(prefix="granctl-install-")
        self.addCleanup(shutil.rmtree, prefix, True)
        result = subprocess.run(["cmake", "--install", BUILD_DIR, "--prefix", prefix],
                                capture_output=True, timeout=120)
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        for program in ("granctl", "granulard", "granular-worker"):
            path = os.path.join(prefix, "bin", program)
            self.assertTrue(os.access(path, os.X_OK), path)
            version = subprocess.run([path, "--version"], capture_output=True, timeout=30)
            self.assertEqual(version.returncode, 0, program)
            self.assertIn(program.encode(), version.stdout)
        with open(os.path.join(prefix, "share", "man", "man1", "granctl.1")) as f:
            self.assertTrue(f.read().startswith(".TH GRANCTL 1"))
        for path in ("share/bash-completion/completions/granctl", "share/zsh/site-functions/_granctl"):
            with open(os.path.join(prefix, path)) as f:
                self.assertIn("_granctl", f.read())


class Daemons(unittest.TestCase):
    """The daemon's side of the interface: data-dir lock, config keys, versions, /healthz,
    the workers' niceness."""

    def start(self, **kwargs):
        daemon = Daemon(**kwargs)
        self.addCleanup(daemon.stop)
        return daemon

    def test_data_dir_is_locked(self):
        first = self.start()
        second = subprocess.run([GRANULARD, "--listen", "127.0.0.1:0", "--data-dir",
                                 first.data_dir] + (["--worker", WORKER] if WORKER else []),
                                capture_output=True, timeout=30)
        self.assertEqual(second.returncode, 75, second.stdout.decode() + second.stderr.decode())
        self.assertIn(b"in use by another granulard", second.stderr)
        self.assertIn(str(first.proc.pid).encode(), second.stderr)
        self.assertEqual(second.stdout, b"")

    def test_unknown_config_key_and_versions(self):
        root = tempfile.mkdtemp(prefix="granctl-config-")
        self.addCleanup(shutil.rmtree, root, True)
        config = os.path.join(root, "granulard.toml")
        with open(config, "w") as f:
            f.write("jobs = 2\njobz = 3\n")
        result = subprocess.run([GRANULARD, "--config", config, "--data-dir",
                                 os.path.join(root, "data"), "--listen", "127.0.0.1:0"],
                                capture_output=True, timeout=30)
        self.assertEqual(result.returncode, 2)
        self.assertIn(b"jobz", result.stderr)
        for program, name in ((GRANULARD, b"granulard"), (WORKER or "granular-worker",
                                                         b"granular-worker"),
                              (GRANCTL, b"granctl")):
            version = subprocess.run([program, "--version"], capture_output=True, timeout=30)
            self.assertEqual(version.returncode, 0, program)
            self.assertRegex(version.stdout, name + rb" \d+\.\d+\.\d+")

    def test_healthz_is_open_and_the_rest_needs_the_token(self):
        root = tempfile.mkdtemp(prefix="granctl-token-")
        self.addCleanup(shutil.rmtree, root, True)
        token_file = os.path.join(root, "token")
        with open(token_file, "w") as f:
            f.write("s3cret\n")
        daemon = self.start(extra=["--token-file", token_file])
        status, body, _ = http_request(daemon.url + "/healthz")
        self.assertEqual(status, 200)
        self.assertEqual(json.loads(body)["status"], "ok")
        self.assertEqual(http_request(daemon.url + "/v1/jobs", token="")[0], 401)
        self.assertEqual(http_request(daemon.url + "/metrics", token="")[0], 401)
        self.assertEqual(http_request(daemon.url + "/v1/jobs", token="s3cret")[0], 200)

    def test_granctl_finds_the_daemons_token(self):
        """--token-file, then GRANCTL_TOKEN, then DATA/token of --data-dir, GRANULAR_DATA_DIR or
        ./granular-data (granulard's default --data-dir)."""
        daemon = self.start()
        self.assertRegex(daemon.token or "", r"^[0-9a-f]{64}$")
        cwd = tempfile.mkdtemp(prefix="granctl-cwd-")
        self.addCleanup(shutil.rmtree, cwd, True)
        bare = {k: v for k, v in os.environ.items()
                if not k.startswith("GRANCTL_") and k != "GRANULAR_DATA_DIR"}
        bare["GRANCTL_SERVER"] = daemon.url

        def run(*args, **env):
            return subprocess.run([GRANCTL, *args, "jobs", "-o", "json"], capture_output=True,
                                  env=dict(bare, **env), cwd=cwd, timeout=60)

        refused = run()
        self.assertEqual(refused.returncode, 2, refused.stderr.decode())
        self.assertIn(b"HTTP 401", refused.stderr)
        self.assertIn(b"--data-dir", refused.stderr)
        self.assertEqual(run("--data-dir", daemon.data_dir).returncode, 0)
        self.assertEqual(run(GRANULAR_DATA_DIR=daemon.data_dir).returncode, 0)
        os.symlink(daemon.data_dir, os.path.join(cwd, "granular-data"))
        result = run()
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        self.assertEqual(json.loads(result.stdout), {"jobs": []})
        # GRANCTL_TOKEN wins over DATA/token, --token-file over both
        self.assertEqual(run("--data-dir", daemon.data_dir, GRANCTL_TOKEN="wrong").returncode, 2)
        token_file = os.path.join(cwd, "my-token")
        with open(token_file, "w") as f:
            f.write(daemon.token + "\n")
        self.assertEqual(run("--token-file", token_file, GRANCTL_TOKEN="wrong").returncode, 0)
        # documented in --help, the manual page and the completions
        help_text = subprocess.run([GRANCTL, "--help"], capture_output=True, timeout=30).stdout
        self.assertIn(b"--data-dir", help_text)
        man = subprocess.run([GRANCTL, "man"], capture_output=True, timeout=30).stdout
        self.assertIn(b"GRANULAR_DATA_DIR", man)
        self.assertIn(b"data\\-dir", man)
        bash = subprocess.run([GRANCTL, "completion", "bash"], capture_output=True, timeout=30).stdout
        self.assertIn(b"--data-dir", bash)

    def test_workers_inherit_the_daemons_niceness(self):
        daemon = self.start(extra=["--worker-nice", "3"], prefix=["nice", "-n", "5"])
        spec = {"name": "nice", "base": dict(SMALL_BASE, n=3000, box=[10, 10],
                                             settle={"max_time": 200})}
        status, body, _ = http_request(daemon.url + "/v1/studies", "POST", json.dumps(spec).encode())
        self.assertIn(status, (201, 202), body)
        job = json.loads(body)["jobs"][0]["id"]
        niceness = None
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and niceness is None:
            record = json.loads(http_request(daemon.url + "/v1/jobs/" + job)[1])
            pid = record.get("worker_pid")
            if record["state"] == "running" and pid:
                try:
                    with open(f"/proc/{pid}/stat") as f:
                        niceness = int(f.read().rsplit(")", 1)[1].split()[16])
                except OSError:
                    pass
            time.sleep(0.2)
        http_request(daemon.url + f"/v1/jobs/{job}/cancel", "POST", b"{}")
        self.assertEqual(niceness, 8)


class Restart(unittest.TestCase):
    """A watcher rides out a daemon restart."""

    def test_watch_survives_a_daemon_restart(self):
        port = free_port()
        daemon = Daemon(port=port)
        root = daemon.root
        self.addCleanup(shutil.rmtree, root, True)
        env = {k: v for k, v in os.environ.items() if not k.startswith("GRANCTL_")}
        env["GRANCTL_SERVER"] = daemon.url
        env["GRANULAR_DATA_DIR"] = daemon.data_dir
        spec = {"name": "restart", "base": dict(CYLINDER_BASE, seed=11)}
        status, body, _ = http_request(daemon.url + "/v1/studies", "POST", json.dumps(spec).encode())
        self.assertIn(status, (201, 202), body)
        study = json.loads(body)["id"]
        watcher = subprocess.Popen([GRANCTL, "status", study, "--watch", "--interval", "0.2"],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
        try:
            time.sleep(1.5)
            daemon.owns_root = False
            daemon.stop()
            time.sleep(3)
            self.assertIsNone(watcher.poll(), "the watcher gave up while the daemon was away")
            daemon = Daemon(port=port, root=root)
            out, err = watcher.communicate(timeout=240)
        finally:
            if watcher.poll() is None:
                watcher.kill()
                watcher.wait()
            daemon.stop()
        self.assertEqual(watcher.returncode, 0, err.decode())
        self.assertIn(b"retrying", err)
        self.assertIn(b"succeeded", out)


if __name__ == "__main__":
    unittest.main()
