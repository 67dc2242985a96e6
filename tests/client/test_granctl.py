#!/usr/bin/env python3
"""Integration tests of granctl (issue [4]): the real granctl against the real granulard and its
real granular-worker, on 127.0.0.1 with a free port and a temporary data dir.

    GRANCTL=... GRANULARD=... GRANULAR_WORKER=... GRANULAR_SOURCE_DIR=... \
        python3 tests/client/test_granctl.py -v [Results|ExitCodes|Progress]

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
GRANULARD = os.environ.get("GRANULARD", "granulard")
WORKER = os.environ.get("GRANULAR_WORKER", "")
SOURCE_DIR = os.environ.get(
    "GRANULAR_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

# A pour that settles (or reaches its time limit) in seconds with the real engine.
SMALL_BASE = {"scene": "periodic-rough", "n": 200, "box": [5, 5], "law": "hooke", "mu": 0.5,
              "seed": 1, "settle": {"max_time": 5}}

# Every name of DESIGN section 5's job results; a list names the keys of an object.
RESULT_NAMES = {
    "job": None, "state": None, "params": None,
    "packing": ["n", "phi_bulk", "z_mean", "z_mean_no_rattlers", "height", "contacts",
                "wall_contacts", "coulomb_fraction", "settled", "time"],
    "run": ["steps", "wall_s", "particle_steps_per_s", "threads", "engine_version"],
    "statistics": {
        "pfn": {"f": None, "p": None, "fit": ["a", "b", "beta", "stderr"]},
        "pfn_partial": None, "pft": None, "pfn_base": None, "pfn_wall": None,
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


class Daemon:
    """A granulard on 127.0.0.1:0 with a temporary data dir, stopped by its pid."""

    def __init__(self):
        self.root = tempfile.mkdtemp(prefix="granctl-test-")
        self.log_path = os.path.join(self.root, "granulard.log")
        command = [GRANULARD, "--listen", "127.0.0.1:0", "--data-dir",
                   os.path.join(self.root, "data"), "--jobs", "2", "--threads", "1"]
        if WORKER:
            command += ["--worker", WORKER]
        self.log = open(self.log_path, "wb")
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
        return env

    @classmethod
    def granctl(cls, *args, stdin=None, timeout=300):
        return subprocess.run([GRANCTL, *args], input=stdin, capture_output=True,
                              env=cls.env(), timeout=timeout, cwd=cls.work)

    @classmethod
    def http_get(cls, path):
        """(status, body bytes) of a direct GET."""
        try:
            with urllib.request.urlopen(cls.url + path, timeout=60) as response:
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
                self.assertEqual(result.stdout, body)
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
        result = self.granctl("fetch", "contacts", job, "-o", path)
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
            result = self.granctl("fetch", table, job, "--format", fmt, "-o", path)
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
        result = self.granctl("fetch", "plot", job, "pfn", "-o", path)
        self.assertEqual(result.returncode, 0, result.stderr.decode())
        with open(path, "rb") as f:
            self.assertIn(b"<svg", f.read(4096))
        missing = self.granctl("fetch", "plot", job, "no_such_plot", "-o",
                               os.path.join(self.work, "x.svg"))
        self.assertOneLineError(missing, 2, "no_such_plot")
        self.assertFalse(os.path.exists(os.path.join(self.work, "x.svg")))

    def test_fetch_pfn_example(self):
        script = os.path.join(SOURCE_DIR, "client", "examples", "fetch_pfn.py")
        result = subprocess.run([sys.executable, script, self.url, self.study_id],
                                capture_output=True, timeout=60)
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

    def test_unknown_id_exit_2(self):
        for args in (["status", "0123456789abcdef"], ["fetch", "results", "0123456789abcdef"],
                     ["cancel", "0123456789abcdef"]):
            with self.subTest(args=args):
                self.assertOneLineError(self.granctl(*args), 2, "0123456789abcdef")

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
        spec = {"name": "exit-fail",
                "base": dict(SMALL_BASE, kn=20, n=200, box=[4, 4], settle={"max_time": 10})}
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
                 ["query"], ["studies"], ["jobs"]]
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
        self.assertEqual(result.stdout, self.http_get(f"/v1/studies/{study['id']}")[1])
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


if __name__ == "__main__":
    unittest.main()
