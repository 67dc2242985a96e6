#!/usr/bin/env python3
"""The Python package granular-client (client/python) against a real granulard.

    GRANULARD=... GRANULAR_WORKER=... GRANULAR_SOURCE_DIR=... python3 tests/python/test_granular.py

Installs the package the way a user would, into a fresh virtual environment
(python3 -m venv --system-site-packages; pip install --no-build-isolation ./client/python),
then runs the tests with that environment's Python, so that they import the installed package,
not the source tree. The daemon runs on 127.0.0.1 with a free port and a temporary data dir.
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest
import urllib.request

SOURCE_DIR = os.environ.get(
    "GRANULAR_SOURCE_DIR",
    os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
IN_VENV = "GRANULAR_TEST_VENV" in os.environ


def install_and_run():
    """Creates the venv, installs the package into it, reruns this file there."""
    root = tempfile.mkdtemp(prefix="granular-venv-")
    try:
        venv = os.path.join(root, "venv")
        subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", venv], check=True,
                       timeout=300)
        python = os.path.join(venv, "bin", "python")
        # a copy of the package, so that the build leaves nothing in the source tree
        source = os.path.join(root, "src")
        shutil.copytree(os.path.join(SOURCE_DIR, "client", "python"), source)
        subprocess.run([os.path.join(venv, "bin", "pip"), "install", "--no-build-isolation",
                        "--no-index", "--quiet", source], check=True, timeout=300)
        env = dict(os.environ, GRANULAR_TEST_VENV=venv)
        return subprocess.run([python, os.path.abspath(__file__), *sys.argv[1:]], env=env,
                              cwd=root, timeout=1200).returncode
    finally:
        shutil.rmtree(root, ignore_errors=True)


if IN_VENV:
    import numpy as np

    import granular

    sys.path.insert(0, os.path.join(SOURCE_DIR, "tests", "client"))
    from test_granctl import CYLINDER_ANALYSIS, CYLINDER_BASE, SMALL_BASE, Daemon, free_port


class Package(unittest.TestCase):
    """submit, wait, results, tables as arrays, plots, logs, query, every error type."""

    @classmethod
    def setUpClass(cls):
        cls.daemon = Daemon()
        cls.addClassCleanup(cls.daemon.stop)
        # the token as a user's script finds it: in the daemon's data directory
        cls.client = granular.Client(cls.daemon.url, data_dir=cls.daemon.data_dir)
        spec = {"name": "python", "base": SMALL_BASE, "sweep": {"mu": [0.1, 0.5]}}
        cls.study = cls.client.submit(spec).wait(progress=True)

    def test_installed_not_the_source_tree(self):
        self.assertTrue(granular.__file__.startswith(os.environ["GRANULAR_TEST_VENV"]),
                        granular.__file__)

    def test_submit_wait_results(self):
        self.assertEqual(self.study.state, "succeeded")
        jobs = self.study.jobs()
        self.assertEqual(len(jobs), 2)
        self.assertEqual(sorted(j.params["mu"] for j in jobs), [0.1, 0.5])
        groups = self.study.results()["groups"]
        self.assertEqual(len(groups), 2)
        result = jobs[0].results()
        self.assertEqual(result["job"], jobs[0].id)
        self.assertIn("pfn", result["statistics"])
        self.assertEqual(self.client.study(self.study.id).id, self.study.id)
        listed = self.client.studies()
        self.assertIn(self.study.id, [s.id for s in listed])
        created = [s.data["created_at"] for s in listed]
        self.assertEqual(created, sorted(created, reverse=True))  # newest first
        self.assertEqual(len(self.client.studies(limit=1)), 1)
        self.assertEqual({j.id for j in self.client.jobs(study=self.study.id)}, {j.id for j in jobs})

    def test_tables_are_structured_arrays(self):
        job = self.study.jobs()[0]
        contacts = job.contacts()
        request = urllib.request.Request(f"{self.daemon.url}/v1/jobs/{job.id}/contacts?format=csv",
                                         headers={"Authorization": "Bearer " + self.daemon.token})
        with urllib.request.urlopen(request, timeout=60) as response:
            csv_rows = response.read().decode().count("\n") - 1
        self.assertGreater(csv_rows, 10)
        self.assertEqual(len(contacts), csv_rows)
        array = np.asarray(contacts.to_records(index=False)) if hasattr(contacts, "to_records") \
            else contacts
        self.assertEqual(array.dtype.names[:3], ("i", "j", "kind"))
        self.assertTrue(np.all(np.isfinite(array["fnz"])))
        self.assertTrue(set(array["kind"]) <= {"pp", "pf", "pw"})
        particles = job.particles()
        self.assertEqual(len(particles), job.results()["packing"]["n"] + job.results()["packing"]["frozen"])
        self.assertTrue(np.all(np.asarray(particles["radius"]) > 0))

    def test_plot_log_query_dry_run(self):
        job = self.study.jobs()[1]
        self.assertIn("pfn", job.plots())
        self.assertIn("<svg", job.plot("pfn"))
        self.assertIn("<svg", self.study.plot("pfn_small_force"))
        with open(os.path.join(self.daemon.data_dir, "jobs", job.id, "worker.log")) as f:
            self.assertEqual(job.log(), f.read())
        rows = self.client.query("SELECT count(*) AS n FROM jobs")
        self.assertEqual(rows, [{"n": len(self.client.jobs())}])
        plan = self.client.submit({"name": "dry", "base": dict(SMALL_BASE, seed=42)}, dry_run=True)
        self.assertTrue(plan["dry_run"])
        self.assertEqual(plan["new_jobs"], 1)
        self.assertEqual(self.client.query("SELECT count(*) AS n FROM jobs"), rows)
        path = os.path.join(tempfile.mkdtemp(), "spec.json")
        self.addCleanup(shutil.rmtree, os.path.dirname(path), True)
        with open(path, "w") as f:
            json.dump({"name": "from-a-file", "base": SMALL_BASE, "sweep": {"mu": [0.1]}}, f)
        self.assertEqual(self.client.submit(path).wait(progress=False).state, "succeeded")

    def test_errors_are_typed(self):
        with self.assertRaises(granular.NotFound) as caught:
            self.client.job("0123456789abcdef")
        self.assertEqual((caught.exception.status, caught.exception.code), (404, "not_found"))
        with self.assertRaises(granular.BadRequest) as caught:
            self.client.submit({"name": "typo", "base": SMALL_BASE, "analysis": {"f_cut": 2}})
        self.assertEqual(caught.exception.field, "analysis.f_cut")
        self.assertEqual(caught.exception.code, "invalid_spec")
        with self.assertRaises(granular.BadRequest) as caught:
            self.client.submit({"name": "range", "base": dict(SMALL_BASE, mu=-1)})
        self.assertEqual(caught.exception.field, "base.mu")
        with self.assertRaises(granular.Forbidden) as caught:
            self.client.query("DELETE FROM jobs")
        self.assertEqual(caught.exception.status, 403)
        with self.assertRaises(granular.Conflict) as caught:
            self.study.jobs()[0].cancel()
        self.assertEqual(caught.exception.status, 409)
        with self.assertRaises(granular.ConnectionFailed):
            granular.Client(f"http://127.0.0.1:{free_port()}").health()
        # soft springs: the pile sinks into itself and the job fails (dt 1e-3: the step may not
        # be below 1/1000 of their collision time, 0.5 tau)
        failing = {"name": "fails", "base": dict(SMALL_BASE, kn=20, dt=1e-3, box=[4, 4],
                                                 settle={"max_time": 10})}
        with self.assertRaises(granular.JobFailed):
            self.client.submit(failing).wait(progress=False, interval=0.2)
        # the default quota of threads per job (64)
        with self.assertRaises(granular.QuotaExceeded) as caught:
            self.client.submit({"name": "greedy", "base": dict(SMALL_BASE, threads=100)})
        self.assertEqual((caught.exception.status, caught.exception.code, caught.exception.field),
                         (429, "quota_exceeded", "threads"))
        for kind in (granular.NotFound, granular.BadRequest, granular.Conflict,
                     granular.Unauthorized, granular.Forbidden, granular.ServerError, granular.ConnectionFailed,
                     granular.JobFailed, granular.QuotaExceeded):
            self.assertTrue(issubclass(kind, granular.GranularError))

    def test_unauthorized_without_the_token(self):
        root = tempfile.mkdtemp(prefix="granular-token-")
        self.addCleanup(shutil.rmtree, root, True)
        token = os.path.join(root, "token")
        with open(token, "w") as f:
            f.write("t0ken\n")
        daemon = Daemon(extra=["--token-file", token])
        self.addCleanup(daemon.stop)
        with self.assertRaises(granular.Unauthorized) as caught:
            granular.Client(daemon.url).studies()
        self.assertEqual(caught.exception.code, "unauthorized")
        self.assertEqual(granular.Client(daemon.url, token="t0ken").studies(), [])
        self.assertEqual(granular.Client(daemon.url, token_file=token).studies(), [])
        self.assertEqual(granular.Client(daemon.url).health()["status"], "ok")

    def test_the_token_is_found_where_the_daemon_keeps_it(self):
        """token=, token_file=, GRANCTL_TOKEN, then DATA/token: data_dir=, GRANULAR_DATA_DIR,
        ./granular-data (granulard's default --data-dir)."""
        root = tempfile.mkdtemp(prefix="granular-find-")
        self.addCleanup(shutil.rmtree, root, True)
        data = os.path.join(root, "granular-data")
        daemon = Daemon(root=root)  # its data directory is ROOT/data
        self.addCleanup(daemon.stop)
        saved = {k: os.environ.pop(k, None) for k in ("GRANCTL_TOKEN", "GRANULAR_DATA_DIR")}
        cwd = os.getcwd()
        self.addCleanup(os.chdir, cwd)

        def restore():
            for key, value in saved.items():
                os.environ.pop(key, None)
                if value is not None:
                    os.environ[key] = value
        self.addCleanup(restore)
        with self.assertRaises(granular.Unauthorized):
            granular.Client(daemon.url).studies()
        self.assertEqual(granular.Client(daemon.url, data_dir=daemon.data_dir).studies(), [])
        os.environ["GRANULAR_DATA_DIR"] = daemon.data_dir
        self.assertEqual(granular.Client(daemon.url).studies(), [])
        self.assertEqual(granular.find_token(), daemon.token)
        del os.environ["GRANULAR_DATA_DIR"]
        os.chdir(root)
        os.symlink("data", data)  # ./granular-data: the daemon's default --data-dir
        self.assertEqual(granular.find_token(), daemon.token)
        self.assertEqual(granular.Client(daemon.url).studies(), [])
        os.environ["GRANCTL_TOKEN"] = "from-env"
        self.assertEqual(granular.find_token(), "from-env")
        self.assertEqual(granular.find_token(data_dir=daemon.data_dir), "from-env")
        other = os.path.join(root, "other-token")
        with open(other, "w") as f:
            f.write("from-file\n")
        self.assertEqual(granular.find_token(token_file=other), "from-file")
        self.assertEqual(granular.find_token("given", token_file=other), "given")
        del os.environ["GRANCTL_TOKEN"]


class Examples(unittest.TestCase):
    """client/examples/fetch_pfn.py and fig4.py on a small friction study."""

    def test_fetch_pfn_and_fig4(self):
        daemon = Daemon()
        self.addCleanup(daemon.stop)
        client = granular.Client(daemon.url, data_dir=daemon.data_dir)
        env = dict(os.environ, GRANULAR_DATA_DIR=daemon.data_dir)
        spec = {"name": "fig4", "base": dict(CYLINDER_BASE, n=600), "analysis": CYLINDER_ANALYSIS,
                "sweep": {"mu": [0.0, 0.5]}}
        study = client.submit(spec).wait(progress=False)
        work = tempfile.mkdtemp(prefix="granular-fig4-")
        self.addCleanup(shutil.rmtree, work, True)
        examples = os.path.join(SOURCE_DIR, "client", "examples")
        pfn = subprocess.run([sys.executable, os.path.join(examples, "fetch_pfn.py"), daemon.url,
                              study.id], capture_output=True, timeout=120, env=env)
        self.assertEqual(pfn.returncode, 0, pfn.stderr.decode())
        self.assertEqual(pfn.stdout.decode().count("# pfn "), 2)
        fig = subprocess.run([sys.executable, os.path.join(examples, "fig4.py"), daemon.url,
                              study.id], capture_output=True, timeout=120, cwd=work, env=env)
        self.assertEqual(fig.returncode, 0, fig.stderr.decode())
        lines = fig.stdout.decode().splitlines()
        self.assertRegex(lines[0], r"^# f_n/<f_n>\tP\(mu=0(\.0)?\)\tP\(mu=0\.5\)$")
        self.assertGreater(len(lines), 3)
        for line in lines[1:]:
            self.assertEqual(len(line.split("\t")), 3)
            self.assertLessEqual(float(line.split("\t")[0]), 1.0)
        with open(os.path.join(work, "fig4.svg")) as f:
            self.assertIn("<svg", f.read(4096))


if __name__ == "__main__":
    if not IN_VENV:
        sys.exit(install_and_run())
    unittest.main()
