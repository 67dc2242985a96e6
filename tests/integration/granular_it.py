#!/usr/bin/env python3
"""Integration tests of granulard.

Each test starts the real daemon on 127.0.0.1:0 with a temporary data directory, reads its
`listening on HOST:PORT` line, drives it over HTTP and stops it by pid. Every response that
`Daemon.request` receives is checked against the OpenAPI document (openapi_check.py): a status,
media type or JSON body the document does not describe fails the test. Standard library and
python3-jsonschema.

    granular_it.py TEST --granulard PATH --worker PATH

TEST is one of: lifecycle, graceful, kill_restart, crash_cancel, bad_requests, load, query,
auth, access, speed_accuracy. The daemons run with their default token (DATA/token), which the
requests read as a client would.
"""

import argparse
import csv
import http.client
import io
import json
import os
import re
import select
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import openapi_check  # noqa: E402

ARGS = None

# A small job: a few seconds of physics for ~150 particles (fractions of a second of CPU).
SMALL = {"scene": "periodic-flat", "n": 150, "box": [6, 6], "settle": {"max_time": 3}}
# A longer job: no early settling, so that it runs for a predictable number of seconds.
LONG = {"scene": "periodic-flat", "n": 300, "box": [6, 6],
        "settle": {"max_time": 120, "ke_ratio": 1e-300, "max_displacement": 1e-300}}


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


def read_token(data_dir):
    """The token granulard keeps in DATA/token, or None (--no-auth, --token-file)."""
    try:
        with open(os.path.join(data_dir, "token")) as f:
            return f.readline().strip() or None
    except FileNotFoundError:
        return None


class Daemon:
    """The real granulard, started on a free loopback port; its requests carry the token it
    created in DATA/token, as a client that reads it there would."""

    def __init__(self, data_dir, *extra, worker=None):
        """Started with `--worker` WORKER (default: the one on the command line) and `extra`."""
        self.data_dir = data_dir
        self.log_path = os.path.join(os.path.dirname(data_dir), "granulard-%d.log" % time.time_ns())
        self.log = open(self.log_path, "w")
        cmd = [ARGS.granulard, "--listen", "127.0.0.1:0", "--data-dir", data_dir,
               "--worker", worker or ARGS.worker, "--checkpoint-every", "1", *extra]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self.log, text=True)
        ready, _, _ = select.select([self.proc.stdout], [], [], 30)
        check(ready, "granulard printed nothing within 30 s")
        line = self.proc.stdout.readline().strip()
        check(line.startswith("listening on "), "unexpected first line %r" % line)
        host, port = line[len("listening on "):].rsplit(":", 1)
        self.host, self.port = host, int(port)
        self.token = read_token(data_dir)

    def auth(self):
        """The Authorization header a client that read DATA/token sends ({} without one)."""
        return {"Authorization": "Bearer " + self.token} if self.token else {}

    def request(self, method, path, body=None, headers=None, timeout=30):
        """One request; without `headers`, with the token of DATA/token (as granctl reads it);
        with `headers`, exactly those."""
        conn = http.client.HTTPConnection(self.host, self.port, timeout=timeout)
        try:
            if isinstance(body, (dict, list)):
                body = json.dumps(body)
            conn.request(method, path, body=body, headers=self.auth() if headers is None else headers)
            resp = conn.getresponse()
            data = resp.read()
            headers = dict(resp.getheaders())
        finally:
            conn.close()
        problems = openapi_check.check_response(method, path, resp.status, headers, data)
        check(not problems, "the response is not the documented one:\n  " + "\n  ".join(problems))
        return resp.status, headers, data

    def json(self, method, path, body=None, expect=200, headers=None):
        status, _, data = self.request(method, path, body, headers)
        check(status == expect, "%s %s: status %d (expected %d): %s"
              % (method, path, status, expect, data[:500]))
        return json.loads(data)

    def alive(self):
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGTERM, timeout=60):
        if self.proc.poll() is None:
            os.kill(self.proc.pid, sig)
            self.proc.wait(timeout=timeout)
        self.log.close()
        return self.proc.returncode


def submit(daemon, study, expect=None):
    status, _, data = daemon.request("POST", "/v1/studies", study)
    check(status in ((expect,) if expect else (200, 201, 202)),
          "submit: status %d: %s" % (status, data[:500]))
    return status, json.loads(data)


def wait_job(daemon, job_id, states=("succeeded",), timeout=300):
    deadline = time.time() + timeout
    while time.time() < deadline:
        job = daemon.json("GET", "/v1/jobs/" + job_id)
        if job["state"] in states:
            return job
        if job["state"] in ("failed", "cancelled") and job["state"] not in states:
            raise Failure("job %s ended %s: %s" % (job_id, job["state"], job.get("error")))
        time.sleep(0.1)
    raise Failure("job %s not %s within %d s" % (job_id, states, timeout))


def wait_running(daemon, job_id, min_fraction=0.0, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        job = daemon.json("GET", "/v1/jobs/" + job_id)
        if job["state"] == "running" and job["worker_pid"] and \
                job["progress"]["fraction"] >= min_fraction:
            return job
        check(job["state"] in ("queued", "running"), "job %s is %s" % (job_id, job["state"]))
        time.sleep(0.05)
    raise Failure("job %s not running within %d s" % (job_id, timeout))


def process_gone(pid):
    """True once pid is neither running nor a zombie."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            return f.read().split(")")[-1].split()[0] in ("Z", "X")
    except (FileNotFoundError, ProcessLookupError):  # it went away between open and read
        return True


def read_contacts_csv(text):
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    return header, body


def numeric_rows(header, rows, columns):
    idx = [header.index(c) for c in columns]
    out = []
    for r in rows:
        out.append(tuple(float(r[k]) if r[k] not in ("",) else None for k in idx))
    return out


# ---------------------------------------------------------------------------------------------
# 1. A study of 3 mu x 2 seeds runs to succeeded; everything is served; resubmission reuses.

def test_lifecycle(tmp):
    d = Daemon(os.path.join(tmp, "data"), "--jobs", "2")
    try:
        study = {"name": "friction", "base": SMALL,
                 "sweep": {"mu": [0.0, 0.1, 0.5], "seed": [1, 2]}}
        status, created = submit(d, study)
        check(status == 202, "first submission: status %d" % status)
        check(len(created["jobs"]) == 6 and created["new_jobs"] == 6, "6 new jobs expected")
        for job in created["jobs"]:
            wait_job(d, job["id"], timeout=300)
        s = d.json("GET", "/v1/studies/" + created["id"])
        check(s["state"] == "succeeded" and s["counts"]["succeeded"] == 6, "study not succeeded")
        # the daemon aggregates a study when its jobs end, before anyone asks for its results
        db = sqlite3.connect("file:%s?mode=ro" % os.path.join(d.data_dir, "granular.sqlite"),
                             uri=True, timeout=10)
        try:
            deadline = time.monotonic() + 15
            while True:
                cached = db.execute(
                    "SELECT c.body FROM study_cache c JOIN studies s ON s.key = c.study "
                    "WHERE s.id = ? AND c.name = 'results'", (created["id"],)).fetchone()
                if cached and sum(g["samples"] for g in json.loads(cached[0])["groups"]) == 6:
                    break
                check(time.monotonic() < deadline,
                      "the study's results were not aggregated within 15 s of its last job: %s"
                      % (cached[0][:200] if cached else None))
                time.sleep(0.2)
        finally:
            db.close()
        listed = d.json("GET", "/v1/studies")["studies"]
        check(any(x["id"] == created["id"] for x in listed), "study not listed")
        by_study = d.json("GET", "/v1/jobs?study=%s&state=succeeded" % created["id"])["jobs"]
        check(len(by_study) == 6, "jobs?study=&state= listed %d" % len(by_study))

        for job in created["jobs"]:
            jid = job["id"]
            r = d.json("GET", "/v1/jobs/%s/results" % jid)
            for key in ("job", "state", "params", "packing", "run", "statistics"):
                check(key in r, "results lack %s" % key)
            check(r["job"] == jid and r["state"] == "succeeded", "results job/state")
            for key in ("n", "height", "contacts", "wall_contacts", "settled", "time"):
                check(key in r["packing"], "packing lacks %s" % key)
            check("pfn" in r["statistics"], "statistics lack pfn")
            status, headers, body = d.request("GET", "/v1/jobs/%s/contacts?format=csv" % jid)
            check(status == 200 and headers.get("Content-Type") == "text/csv", "contacts csv")
            header, rows = read_contacts_csv(body.decode())
            check(header[:13] == "i,j,kind,fnx,fny,fnz,ftx,fty,ftz,cx,cy,cz,overlap".split(","),
                  "contacts header %s" % header)
            check(len(rows) == r["packing"]["contacts"] + r["packing"]["wall_contacts"] or
                  len(rows) >= r["packing"]["contacts"],
                  "contacts rows %d vs packing %s" % (len(rows), r["packing"]["contacts"]))
            cj = d.json("GET", "/v1/jobs/%s/contacts?format=json" % jid)
            check(len(cj["contacts"]) == len(rows), "json and csv contact counts differ")
            if rows:
                first = cj["contacts"][0]
                check(float(rows[0][3]) == first["fnx"] and rows[0][2] == first["kind"],
                      "json and csv contacts differ")
            p = d.json("GET", "/v1/jobs/%s/particles" % jid)
            check(len(p["particles"]) >= SMALL["n"], "particles served: %d" % len(p["particles"]))
            status, _, pcsv = d.request("GET", "/v1/jobs/%s/particles?format=csv" % jid)
            check(status == 200 and pcsv.decode().startswith(
                "id,x,y,z,vx,vy,vz,wx,wy,wz,radius,frozen\n"), "particles csv")
            # the LAMMPS dump frame: the periodic cell of the spec (box [6, 6]), every particle
            status, headers, dump = d.request("GET", "/v1/jobs/%s/particles?format=lammps" % jid)
            lines = dump.decode().splitlines()
            check(status == 200 and headers.get("Content-Type") == "text/plain" and
                  lines[4:7] == ["ITEM: BOX BOUNDS pp pp fm", "0 6", "0 6"] and
                  int(lines[3]) == len(p["particles"]) == len(lines) - 9,
                  "particles?format=lammps: %s" % lines[:9])
            plots = d.json("GET", "/v1/jobs/%s/plots" % jid)["plots"]
            check("pfn" in plots, "no pfn plot: %s" % plots)
            status, headers, svg = d.request("GET", "/v1/jobs/%s/plots/pfn.svg" % jid)
            check(status == 200 and headers.get("Content-Type") == "image/svg+xml" and
                  b"<svg" in svg[:2000], "pfn.svg not served")

        agg = d.json("GET", "/v1/studies/%s/results" % created["id"])
        check(agg["group_by"] == ["mu"], "group_by %s" % agg["group_by"])
        check(len(agg["groups"]) == 3, "3 groups expected, got %d" % len(agg["groups"]))
        for g in agg["groups"]:
            check(g["samples"] == 2 and sorted(g["seeds"]) == [1, 2], "2 seeds per group")
            phi = g["packing"]["height"]
            check("mean" in phi and "stderr" in phi and phi["n"] == 2, "aggregate of height")
            pfn = g["statistics"]["pfn"]
            check(isinstance(pfn["p"]["mean"], list) and
                  len(pfn["p"]["mean"]) == len(pfn["p"]["stderr"]), "aggregate of pfn.p")

        # the study picture: small-force P(f_n), one curve per mu
        listed = d.json("GET", "/v1/studies/%s/plots" % created["id"])["plots"]
        check(listed == ["pfn_small_force"], "study plots listed: %s" % listed)
        status, headers, svg = d.request("GET", "/v1/studies/%s/plots/pfn_small_force.svg"
                                         % created["id"])
        check(status == 200 and headers.get("Content-Type") == "image/svg+xml" and
              b"<svg" in svg[:2000], "pfn_small_force.svg not served: %d" % status)
        status, _, _ = d.request("GET", "/v1/studies/%s/plots/nothing.svg" % created["id"])
        check(status == 404, "an unknown study plot gave %d" % status)

        jobs_before = len(d.json("GET", "/v1/jobs")["jobs"])
        status, again = submit(d, study)
        check(status == 200 and again["new_jobs"] == 0 and not again["created"],
              "resubmission created something: %d %s" % (status, again.get("new_jobs")))
        check(again["id"] == created["id"], "resubmission gave another study id")
        check(len(d.json("GET", "/v1/jobs")["jobs"]) == jobs_before, "job count changed")
        # the same jobs inside another study are reused as well
        status, other = submit(d, {"name": "other", "base": SMALL, "sweep": {"mu": [0.1]},
                                   "analysis": {}})
        check(other["reused_jobs"] == 1 and other["new_jobs"] == 0 and status == 201,
              "identical job in a new study not reused: %s" % other)
        metrics = d.request("GET", "/metrics")[2].decode()
        for name in ("granular_queue_depth", "granular_jobs{state=\"succeeded\"} 6",
                     "granular_http_requests_total", "granular_http_request_duration_seconds"):
            check(name in metrics, "metrics lack %s" % name)
        health = d.json("GET", "/healthz")
        check(health["status"] == "ok", "healthz")
    finally:
        check(d.stop() == 0, "daemon exit code not 0 after SIGTERM")


# ---------------------------------------------------------------------------------------------
# 2. SIGKILL the daemon while a job runs, restart: same contacts as an uninterrupted run.

def test_kill_restart(tmp):
    data = os.path.join(tmp, "data")
    d = Daemon(data)
    spec = dict(LONG, settle=dict(LONG["settle"], max_time=60), seed=7)
    _, created = submit(d, {"name": "kill", "base": spec})
    jid = created["jobs"][0]["id"]
    job = wait_running(d, jid, min_fraction=0.25)
    checkpoint = os.path.join(data, "jobs", jid, "checkpoint.bin")
    deadline = time.time() + 30
    while not os.path.exists(checkpoint) and time.time() < deadline:
        time.sleep(0.05)
    check(os.path.exists(checkpoint), "no checkpoint before the kill")
    killed_at = job["progress"]["fraction"]
    d.stop(signal.SIGKILL)
    print("killed the daemon at fraction %.2f; worker pid %s" % (killed_at, job["worker_pid"]))

    d2 = Daemon(data)
    try:
        done = wait_job(d2, jid, timeout=600)
        check(done["attempts"] == 0, "a resumed job counts no failed attempt")
        status, _, body = d2.request("GET", "/v1/jobs/%s/contacts?format=csv" % jid)
        check(status == 200, "contacts after restart")
        served_header, served = read_contacts_csv(body.decode())
        log = open(os.path.join(data, "jobs", jid, "worker.log")).read()
        print("worker log after resume:\n" + log[-800:])

        # the same job, uninterrupted, straight from the worker
        ref_dir = os.path.join(tmp, "reference")
        os.makedirs(ref_dir)
        with open(os.path.join(ref_dir, "spec.json"), "w") as f:
            json.dump(done["params"], f)
        t0 = time.time()
        subprocess.run([ARGS.worker, "run", os.path.join(ref_dir, "spec.json"), "--out", ref_dir],
                       check=True, stdout=subprocess.DEVNULL)
        print("uninterrupted run: %.1f s" % (time.time() - t0))
        ref_header, ref = read_contacts_csv(open(os.path.join(ref_dir, "contacts.csv")).read())
        cols = "i,j,fnx,fny,fnz,ftx,fty,ftz,cx,cy,cz,overlap".split(",")
        a = numeric_rows(served_header, served, cols)
        b = numeric_rows(ref_header, ref, cols)
        check(len(a) == len(b), "contact counts differ: %d vs %d" % (len(a), len(b)))
        check(a == b, "contacts differ from the uninterrupted run")
        print("resumed job: %d contacts, bitwise equal to the uninterrupted run" % len(a))
    finally:
        d2.stop()


# ---------------------------------------------------------------------------------------------
# 3. A SIGKILLed worker is retried (and fails after the limit); cancel ends within 2 s.

def test_crash_cancel(tmp):
    d = Daemon(os.path.join(tmp, "data"), "--jobs", "2", "--max-attempts", "2")
    try:
        _, a = submit(d, {"name": "crash-once", "base": dict(LONG, seed=11,
                                                             settle=dict(LONG["settle"], max_time=20))})
        jid = a["jobs"][0]["id"]
        job = wait_running(d, jid, min_fraction=0.05)
        os.kill(job["worker_pid"], signal.SIGKILL)
        done = wait_job(d, jid, timeout=300)
        check(done["attempts"] == 1, "attempts after one crash: %d" % done["attempts"])
        print("crashed once, retried, succeeded (attempts = 1)")

        _, b = submit(d, {"name": "crash-twice", "base": dict(LONG, seed=12)})
        jid = b["jobs"][0]["id"]
        for attempt in range(2):
            job = wait_running(d, jid, min_fraction=0.0)
            pid = job["worker_pid"]
            os.kill(pid, signal.SIGKILL)
            deadline = time.time() + 10
            while d.json("GET", "/v1/jobs/" + jid)["worker_pid"] == pid and time.time() < deadline:
                time.sleep(0.05)
        failed = wait_job(d, jid, states=("failed",), timeout=60)
        check(failed["error"]["code"] == "worker_crashed", "error %s" % failed["error"])
        check("SIGKILL" in failed["error"]["message"], "reason %s" % failed["error"]["message"])
        check(failed["attempts"] == 2, "attempts %d" % failed["attempts"])
        print("crashed twice: failed with %r" % failed["error"]["message"])

        _, c = submit(d, {"name": "cancel", "base": dict(LONG, seed=13)})
        jid = c["jobs"][0]["id"]
        job = wait_running(d, jid, min_fraction=0.01)
        pid = job["worker_pid"]
        t0 = time.time()
        d.json("POST", "/v1/jobs/%s/cancel" % jid, expect=202)
        while True:
            state = d.json("GET", "/v1/jobs/" + jid)["state"]
            if state == "cancelled" and process_gone(pid):
                break
            check(time.time() - t0 < 2.0, "not cancelled with its worker gone within 2 s")
            time.sleep(0.01)
        print("cancelled in %.3f s, worker %d gone" % (time.time() - t0, pid))
        d.json("POST", "/v1/jobs/%s/cancel" % jid, expect=409)
        # a queued job is cancelled without ever starting
        _, e = submit(d, {"name": "cancel-queued", "base": dict(LONG, seed=14),
                          "sweep": {"mu": [0.1, 0.2, 0.3]}})
        last = e["jobs"][-1]["id"]
        d.json("POST", "/v1/jobs/%s/cancel" % last, expect=202)
        check(d.json("GET", "/v1/jobs/" + last)["state"] == "cancelled", "queued cancel")
        for j in e["jobs"][:-1]:
            d.request("POST", "/v1/jobs/%s/cancel" % j["id"])
    finally:
        d.stop()


# ---------------------------------------------------------------------------------------------
# 4. A table of bad requests, each with its status and error field; the daemon stays up.

BAD_STUDIES = [
    # (body, expected status, expected code, expected field)
    ("{", 400, "invalid_json", None),
    ("", 400, "invalid_json", None),
    ('{"base": {"mu": NaN}}', 400, "invalid_json", None),
    ('{"base": {}} {"base": {}}', 400, "invalid_json", None),
    ("[1, 2]", 400, "invalid_spec", None),
    ({"bogus": 1}, 400, "invalid_spec", "bogus"),
    ({"name": 5}, 400, "invalid_spec", "name"),
    ({"base": 3}, 400, "invalid_spec", "base"),
    ({"analysis": []}, 400, "invalid_spec", "analysis"),
    ({"analysis": {"fit_method": "lsq"}}, 400, "invalid_spec", "analysis.fit_method"),
    ({"analysis": {"fit_method": 2}}, 400, "invalid_spec", "analysis.fit_method"),
    ({"base": {"mu": -0.1}}, 400, "invalid_spec", "base.mu"),
    ({"base": {"n": 0}}, 400, "invalid_spec", "base.n"),
    ({"base": {"n": "many"}}, 400, "invalid_spec", "base.n"),
    ({"base": {"n": 1.5}}, 400, "invalid_spec", "base.n"),
    ({"base": {"box": [1, 1]}}, 400, "invalid_spec", "base.box"),
    ({"base": {"box": [10]}}, 400, "invalid_spec", "base.box"),
    ({"base": {"n": 2000000, "box": [4, 4], "fill": 0.01}}, 400, "invalid_spec", "base.n"),
    ({"base": {"dt": 0.01}}, 400, "invalid_spec", "base.dt"),
    ({"base": {"law": "coulomb"}}, 400, "invalid_spec", "base.law"),
    ({"base": {"scene": "sphere"}}, 400, "invalid_spec", "base.scene"),
    ({"base": {"fill": 0.9}}, 400, "invalid_spec", "base.fill"),
    ({"base": {"settle": {"max_time": -1}}}, 400, "invalid_spec", "base.settle.max_time"),
    ({"base": {"settle": {"bogus": 1}}}, 400, "invalid_spec", "base.settle.bogus"),
    ({"base": {"colour": "red"}}, 400, "invalid_spec", "base.colour"),
    ({"sweep": {"mu": []}}, 400, "invalid_spec", "sweep.mu"),
    ({"sweep": {"mu": 0.1}}, 400, "invalid_spec", "sweep.mu"),
    ({"sweep": {"mu": [0.1, -1]}}, 400, "invalid_spec", "sweep.mu"),
    ({"sweep": {"colour": [1]}}, 400, "invalid_spec", "sweep.colour"),
    ({"sweep": {"seed": list(range(40)), "mu": [0.1] * 30}}, 400, "invalid_spec", "sweep"),
    ('{"base": {"mu": 1e999}}', 400, None, None),
]

BAD_REQUESTS = [
    # (method, path, expected status, expected code, expected field)
    ("GET", "/v1/nothing", 404, "not_found", None),
    ("GET", "/web/..", 404, "not_found", None),
    ("GET", "/web/Makefile", 404, "not_found", None),
    ("POST", "/", 405, "method_not_allowed", None),
    ("DELETE", "/v1/studies", 405, "method_not_allowed", None),
    ("PUT", "/v1/jobs/0123456789abcdef", 405, "method_not_allowed", None),
    ("GET", "/v1/jobs/0123456789abcdef/cancel", 405, "method_not_allowed", None),
    ("GET", "/v1/jobs/0123456789abcdef", 404, "not_found", None),
    ("GET", "/v1/studies/0123456789abcdef", 404, "not_found", None),
    ("GET", "/v1/studies/0123456789abcdef/results", 404, "not_found", None),
    ("POST", "/v1/jobs/0123456789abcdef/cancel", 404, "not_found", None),
    ("GET", "/v1/jobs/0123456789abcdef/results", 404, "not_found", None),
    ("GET", "/v1/jobs/0123456789abcdef/plots/pfn.svg", 404, "not_found", None),
    ("GET", "/v1/jobs?state=bogus", 400, "invalid_parameter", "state"),
    ("GET", "/v1/jobs?limit=0", 400, "invalid_parameter", "limit"),
    ("GET", "/v1/jobs?limit=ten", 400, "invalid_parameter", "limit"),
    ("GET", "/v1/jobs?colour=red", 400, "unknown_parameter", "colour"),
    ("GET", "/v1/jobs?study=0123456789abcdef", 404, "not_found", "study"),
    ("GET", "/v1/jobs/0123456789abcdef/contacts?format=xml", 400, "invalid_parameter", "format"),
    ("GET", "/v1/query", 400, "missing_parameter", "sql"),
    ("GET", "/v1/query?sql=DELETE%20FROM%20jobs", 403, "forbidden_sql", "sql"),
    ("GET", "/v1/query?sql=SELEC%201", 400, "invalid_sql", "sql"),
    ("GET", "/v1/query?sql=SELECT%20*%20FROM%20nowhere", 400, "invalid_sql", "sql"),
]


def raw_http(daemon, data):
    with socket.create_connection((daemon.host, daemon.port), timeout=10) as s:
        s.sendall(data)
        chunks = []
        while True:
            try:
                c = s.recv(65536)
            except (ConnectionResetError, socket.timeout):
                break
            if not c:
                break
            chunks.append(c)
        return b"".join(chunks)


def test_bad_requests(tmp):
    d = Daemon(os.path.join(tmp, "data"), "--max-body-bytes", "65536")
    failures = []
    count = 0
    try:
        def expect_error(label, status, data, want_status, want_code, want_field):
            nonlocal count
            count += 1
            try:
                body = json.loads(data)
                err = body["error"]
                ok = status == want_status and isinstance(err.get("message"), str)
                if want_code is not None:
                    ok = ok and err["code"] == want_code and err.get("field") == want_field
                detail = "%d %s" % (status, err)
            except (ValueError, KeyError) as e:
                ok, detail = False, "%d unparsable error body %r (%s)" % (status, data[:200], e)
            print("%-4s %-70s -> %s" % ("ok" if ok else "FAIL", label[:70], detail[:150]))
            if not ok:
                failures.append(label)

        for body, want_status, want_code, want_field in BAD_STUDIES:
            text = body if isinstance(body, str) else json.dumps(body)
            status, _, data = d.request("POST", "/v1/studies", text)
            expect_error("POST /v1/studies " + text, status, data, want_status, want_code,
                         want_field)
        for method, path, want_status, want_code, want_field in BAD_REQUESTS:
            status, headers, data = d.request(method, path)
            expect_error(method + " " + path, status, data, want_status, want_code, want_field)
            if want_status == 405:
                check("Allow" in headers, "405 without Allow")
        status, _, data = d.request("POST", "/v1/studies", "x" * 100000)
        expect_error("POST /v1/studies (100 kB body, limit 64 kB)", status, data, 413,
                     "body_too_large", None)
        reply = raw_http(d, b"GARBAGE\r\n\r\n")
        status = int(reply.split(b" ")[1]) if reply.startswith(b"HTTP/1.1") else 0
        expect_error("raw 'GARBAGE' request line", status, reply.split(b"\r\n\r\n", 1)[-1],
                     400, "malformed_request", None)
        reply = raw_http(d, b"GET /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Length: zz\r\n\r\n")
        status = int(reply.split(b" ")[1]) if reply.startswith(b"HTTP/1.1") else 0
        expect_error("raw request with a bad Content-Length", status,
                     reply.split(b"\r\n\r\n", 1)[-1], 400, "malformed_request", None)
        # nothing was half-written: no study or job exists after all those requests
        check(d.json("GET", "/v1/studies")["studies"] == [], "a bad request created a study")
        check(d.json("GET", "/v1/jobs")["jobs"] == [], "a bad request created a job")
        check(d.alive() and d.json("GET", "/healthz")["status"] == "ok", "daemon down")
        print("%d bad requests, %d failures" % (count, len(failures)))
        check(count >= 25, "fewer than 25 cases")
        check(not failures, "failed cases: %s" % failures)
    finally:
        d.stop()


# ---------------------------------------------------------------------------------------------
# 5. 50 concurrent clients x 200 GETs while jobs run: no errors; p50/p99 latency.

def test_load(tmp):
    d = Daemon(os.path.join(tmp, "data"), "--jobs", "2", "--http-threads", "4")
    try:
        _, small = submit(d, {"name": "served", "base": SMALL})
        wait_job(d, small["jobs"][0]["id"])
        _, running = submit(d, {"name": "busy", "base": LONG, "sweep": {"seed": [21, 22, 23]}})
        wait_running(d, running["jobs"][0]["id"])
        done_id = small["jobs"][0]["id"]
        paths = ["/healthz", "/v1/jobs/" + done_id, "/v1/studies/" + running["id"],
                 "/v1/jobs?state=running", "/v1/jobs/%s/results" % done_id,
                 "/v1/jobs/%s/contacts?format=csv" % done_id, "/v1/studies", "/metrics"]
        clients, per_client = 50, 200
        latencies, errors = [], []
        lock = threading.Lock()
        start_barrier = threading.Barrier(clients)

        def client(k):
            conn = http.client.HTTPConnection(d.host, d.port, timeout=30)
            mine, bad = [], []
            start_barrier.wait()
            for n in range(per_client):
                path = paths[(k + n) % len(paths)]
                t0 = time.perf_counter()
                try:
                    conn.request("GET", path, headers=d.auth())
                    resp = conn.getresponse()
                    resp.read()
                    if resp.status != 200:
                        bad.append("%s: %d" % (path, resp.status))
                except Exception as e:  # noqa: BLE001 - every failure counts
                    bad.append("%s: %r" % (path, e))
                    conn.close()
                    conn = http.client.HTTPConnection(d.host, d.port, timeout=30)
                mine.append(time.perf_counter() - t0)
            conn.close()
            with lock:
                latencies.extend(mine)
                errors.extend(bad)

        threads = [threading.Thread(target=client, args=(k,)) for k in range(clients)]
        t0 = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.perf_counter() - t0
        still_running = d.json("GET", "/v1/jobs?state=running")["jobs"]
        latencies.sort()
        p50 = latencies[len(latencies) // 2] * 1e3
        p99 = latencies[int(len(latencies) * 0.99)] * 1e3
        print("LOAD: %d clients x %d GETs = %d requests in %.2f s (%.0f req/s), errors %d, "
              "p50 %.2f ms, p99 %.2f ms, max %.2f ms; jobs running meanwhile: %d"
              % (clients, per_client, len(latencies), wall, len(latencies) / wall, len(errors),
                 p50, p99, latencies[-1] * 1e3, len(still_running)))
        # the daemon's own view: time from request parsed to response written (histogram)
        buckets = {}
        for line in d.request("GET", "/metrics")[2].decode().splitlines():
            if line.startswith("granular_http_request_duration_seconds_bucket{"):
                le = line.split('le="')[1].split('"')[0]
                buckets[le] = buckets.get(le, 0) + int(line.rsplit(" ", 1)[1])
        total = buckets.get("+Inf", 0)
        bounds = sorted((float(k), v) for k, v in buckets.items() if k != "+Inf")

        def server_quantile(q):
            for bound, count in bounds:
                if count >= q * total:
                    return "<= %g ms" % (bound * 1e3)
            return "> %g ms" % (bounds[-1][0] * 1e3)
        print("LOAD (daemon-side histogram over %d requests): p50 %s, p99 %s"
              % (total, server_quantile(0.5), server_quantile(0.99)))
        sums, counts = {}, {}
        for line in d.request("GET", "/metrics")[2].decode().splitlines():
            for name, into in (("_sum{", sums), ("_count{", counts)):
                if line.startswith("granular_http_request_duration_seconds" + name):
                    into[line.split('route="')[1].split('"')[0]] = float(line.rsplit(" ", 1)[1])
        for route in sorted(sums):
            if counts.get(route):
                print("  %-40s mean %.3f ms over %d" % (route, sums[route] / counts[route] * 1e3,
                                                        counts[route]))
        check(len(latencies) == clients * per_client, "requests lost")
        check(not errors, "errors: %s" % errors[:10])
        check(len(still_running) >= 1, "no job was running during the load")
        for j in running["jobs"]:
            d.request("POST", "/v1/jobs/%s/cancel" % j["id"])
    finally:
        d.stop()


# ---------------------------------------------------------------------------------------------
# 6. /v1/query refuses writes and stops a runaway query at its time limit.

def test_query(tmp):
    d = Daemon(os.path.join(tmp, "data"), "--query-timeout", "0.5", "--query-max-rows", "100")
    try:
        _, s = submit(d, {"name": "q", "base": SMALL})
        wait_job(d, s["jobs"][0]["id"])
        from urllib.parse import quote

        def q(sql):
            status, _, data = d.request("GET", "/v1/query?sql=" + quote(sql))
            return status, json.loads(data)

        status, ok = q("SELECT id, state FROM jobs")
        check(status == 200 and ok["rows"] == [[s["jobs"][0]["id"], "succeeded"]], "select: %s" % ok)
        status, ok = q("SELECT COUNT(*) AS n, kind FROM contacts GROUP BY kind")
        check(status == 200 and ok["columns"] == ["n", "kind"], "group by")
        status, ok = q("WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c "
                       "LIMIT 1000) SELECT x FROM c")
        check(status == 200 and ok["row_count"] == 100 and ok["truncated"], "row limit")
        forbidden = [
            "INSERT INTO studies (id, name, spec, created_at) VALUES ('x', 'x', '{}', 0)",
            "UPDATE jobs SET state = 'failed'",
            "DELETE FROM contacts",
            "REPLACE INTO plots (job, name, svg) VALUES (1, 'x', 'y')",
            "DROP TABLE contacts",
            "CREATE TABLE evil (x)",
            "ALTER TABLE jobs ADD COLUMN evil",
            "ATTACH DATABASE '%s' AS evil" % os.path.join(tmp, "evil.sqlite"),
            "DETACH DATABASE main",
            "PRAGMA user_version = 99",
            "PRAGMA journal_mode = DELETE",
            "PRAGMA query_only = 0",
            "VACUUM",
            "BEGIN IMMEDIATE",
            "WITH x AS (SELECT 1) DELETE FROM jobs",
            "SELECT 1; DELETE FROM jobs",
        ]
        for sql in forbidden:
            status, body = q(sql)
            check(status in (400, 403) and body["error"]["field"] == "sql",
                  "%r: %d %s" % (sql, status, body))
            print("refused %-70r %d %s" % (sql, status, body["error"]["code"]))
        check(not os.path.exists(os.path.join(tmp, "evil.sqlite")), "ATTACH created a file")
        t0 = time.perf_counter()
        status, body = q("WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) "
                         "SELECT COUNT(*) FROM c")
        elapsed = time.perf_counter() - t0
        print("runaway query stopped after %.3f s: %d %s" % (elapsed, status, body["error"]))
        check(status == 400 and body["error"]["code"] == "query_timeout", "runaway not stopped")
        check(elapsed < 2.0, "runaway took %.2f s with a 0.5 s limit" % elapsed)
        status, ok = q("SELECT COUNT(*) FROM jobs WHERE state = 'succeeded'")
        check(status == 200 and ok["rows"] == [[1]], "data changed by refused queries")
        check(d.json("GET", "/v1/jobs/%s/results" % s["jobs"][0]["id"])["state"] == "succeeded",
              "results gone")
    finally:
        d.stop()


# ---------------------------------------------------------------------------------------------
# Token authentication and the non-loopback rule.

def daemon_with_token(tmp, token="s3cret-token"):
    """A daemon in TMP/data whose token is `token`, from the file TMP/token."""
    token_file = os.path.join(tmp, "token")
    with open(token_file, "w") as f:
        f.write(token + "\n")
    return Daemon(os.path.join(tmp, "data"), "--token-file", token_file)


def test_auth(tmp):
    d = daemon_with_token(tmp)
    try:
        for headers, want in [({}, 401), ({"Authorization": "Bearer wrong"}, 401),
                              ({"Authorization": "Bearer s3cret-toke"}, 401),
                              ({"Authorization": "Basic s3cret-token"}, 401),
                              ({"Authorization": "Bearer s3cret-token"}, 200)]:
            status, _, body = d.request("GET", "/v1/studies", headers=headers)
            check(status == want, "auth %s: %d" % (headers, status))
            if want == 401:
                check(json.loads(body)["error"]["code"] == "unauthorized", "401 body")
        status, _, _ = d.request("GET", "/healthz")  # the liveness probe needs no token
        check(status == 200, "healthz without a token: %d" % status)
    finally:
        d.stop()
    proc = subprocess.run([ARGS.granulard, "--listen", "0.0.0.0:0", "--data-dir",
                           os.path.join(tmp, "open"), "--worker", ARGS.worker, "--no-auth"],
                          capture_output=True, text=True, timeout=30)
    check(proc.returncode == 2 and "--no-auth" in proc.stderr and "listening" not in proc.stdout,
          "non-loopback with --no-auth: rc %d %s" % (proc.returncode, proc.stderr))
    print("non-loopback bind with --no-auth refused: " + proc.stderr.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------------------
# Access by default: DATA/token, the Host and Origin checks, the quotas, --no-auth.

DOCS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs", "http-api.md")


def documented_routes():
    """(method, path) of every row of docs/http-api.md's route table, parameters filled in."""
    rows = re.findall(r"^\| `(GET|POST|DELETE)` \| \[`([^`]+)`\]", open(DOCS).read(), re.M)
    return [(m, p.replace("{id}", "0123456789abcdef").replace("{name}", "pfn")) for m, p in rows]


def start_fails(tmp, name, *extra):
    """Starts granulard expecting it to refuse; its (exit code, stderr)."""
    proc = subprocess.run([ARGS.granulard, "--listen", "127.0.0.1:0", "--data-dir",
                           os.path.join(tmp, name), "--worker", ARGS.worker, *extra],
                          capture_output=True, text=True, timeout=30)
    check("listening" not in proc.stdout, "%s: it started: %s" % (name, proc.stderr))
    return proc.returncode, proc.stderr


def test_access(tmp):
    data = os.path.join(tmp, "data")
    d = Daemon(data)
    try:
        # a token of 256 random bits, private to the daemon's user
        path = os.path.join(data, "token")
        check(os.path.isfile(path) and not os.path.islink(path), "no DATA/token file")
        mode = os.stat(path).st_mode & 0o777
        check(mode == 0o600, "DATA/token has mode %o" % mode)
        check(re.fullmatch(r"[0-9a-f]{64}", d.token or ""), "token %r" % d.token)
        open_routes = {("GET", "/healthz"), ("GET", "/"), ("GET", "/web/pfn")}
        routes = documented_routes()
        check(len(routes) >= 20, "too few routes in %s: %d" % (DOCS, len(routes)))
        for method, route in routes:
            status, headers, body = d.request(method, route, headers={})
            if (method, route) in open_routes:
                check(status != 401, "%s %s without a token: 401" % (method, route))
                continue
            check(status == 401 and json.loads(body)["error"]["code"] == "unauthorized"
                  and headers.get("WWW-Authenticate") == "Bearer",
                  "%s %s without a token: %d %s" % (method, route, status, body[:200]))
            status, _, _ = d.request(method, route)
            check(status != 401, "%s %s with the token: 401" % (method, route))
        print("%d documented routes: 401 without the token but %s" % (len(routes), sorted(open_routes)))

        # cross-site requests and DNS rebinding
        own = "http://127.0.0.1:%d" % d.port
        invalid = '{"base": {"mu": -1}}'  # a study that passes the checks is refused as 400
        for method, route in (("POST", "/v1/jobs/0123456789abcdef/cancel"),
                              ("DELETE", "/v1/studies/0123456789abcdef"),
                              ("POST", "/v1/studies"), ("GET", "/v1/query?sql=SELECT%201"),
                              ("GET", "/v1/jobs")):
            for origin in ("http://evil.example", "http://localhost:%d" % (d.port + 1), "null"):
                status, _, body = d.request(method, route, invalid,
                                            headers=dict(d.auth(), Origin=origin))
                check(status == 403 and json.loads(body)["error"]["code"] == "forbidden_origin",
                      "%s %s from %s: %d %s" % (method, route, origin, status, body[:200]))
            status, _, body = d.request(method, route, invalid,
                                        headers=dict(d.auth(), Origin=own))
            check(status not in (401, 403), "%s %s from %s: %d" % (method, route, own, status))
        status, _, body = d.request("GET", "/v1/jobs", headers=dict(
            d.auth(), Host="rebound.evil.example:%d" % d.port))
        check(status == 403 and json.loads(body)["error"]["code"] == "bad_host",
              "a foreign Host: %d %s" % (status, body[:200]))
        status, _, _ = d.request("GET", "/v1/jobs", headers=dict(d.auth(),
                                                                 Host="localhost:%d" % d.port))
        check(status == 200, "Host localhost: %d" % status)
        print("foreign Origin: 403 forbidden_origin; foreign Host: 403 bad_host")
    finally:
        d.stop()
    token = d.token
    d = Daemon(data, "--allowed-host", "granular.lab", "--max-threads-per-job", "2",
               "--max-queued-particle-steps", "3e7")
    try:
        check(d.token == token, "a restart made a new token")
        status, _, _ = d.request("GET", "/v1/jobs", headers=dict(d.auth(), Host="granular.lab:80"))
        check(status == 200, "an --allowed-host: %d" % status)
        # quotas: threads per job; n x max_time / dt over the queued and running jobs
        base = {"scene": "periodic-flat", "n": 100, "box": [6, 6], "settle": {"max_time": 100}}
        body = d.json("POST", "/v1/studies", {"base": dict(base, threads=4)}, expect=429)
        check(body["error"]["code"] == "quota_exceeded" and body["error"].get("field") == "threads"
              and "--max-threads-per-job 2" in body["error"]["message"], "threads: %r" % body)
        body = d.json("POST", "/v1/studies", {"base": base, "sweep": {"seed": [1, 2, 3, 4]}},
                      expect=429)
        message = body["error"]["message"]
        check(body["error"]["code"] == "quota_exceeded" and "4e+08" in message
              and "3e+07" in message, "particle-steps: %r" % body)
        print("quotas: " + message)
        status, _ = submit(d, {"base": dict(base, settle={"max_time": 2}), "sweep": {"seed": [1]}})
        check(status in (201, 202), "a study within the quotas: %d" % status)
    finally:
        d.stop()

    # refusals of a token file someone else could have planted or read
    for name, plant, needle in (
            ("symlink", lambda p: os.symlink("/etc/hostname", p), "symlink"),
            ("directory", os.mkdir, "not a regular file"),
            ("readable", lambda p: (open(p, "w").write("t\n"), os.chmod(p, 0o644)), "0644")):
        os.makedirs(os.path.join(tmp, name))
        plant(os.path.join(tmp, name, "token"))
        rc, stderr = start_fails(tmp, name)
        check(rc == 2 and needle in stderr and "token" in stderr,
              "%s token file: rc %d %s" % (name, rc, stderr))
        print("%s DATA/token refused: %s" % (name, stderr.strip().splitlines()[-1][:110]))

    # --no-auth: said loudly, no token file, no token asked
    d = Daemon(os.path.join(tmp, "open"), "--no-auth")
    try:
        check(d.token is None, "--no-auth wrote a token file")
        check(d.json("GET", "/v1/jobs", headers={})["jobs"] == [], "--no-auth asked for a token")
    finally:
        d.stop()
    log = open(d.log_path).read()
    check("WARNING: --no-auth" in log, "no warning for --no-auth: %r" % log[-500:])
    rc, stderr = start_fails(tmp, "both", "--no-auth", "--token-file", path)
    check(rc == 2 and "excludes" in stderr, "--no-auth with --token-file: rc %d %s" % (rc, stderr))


# ---------------------------------------------------------------------------------------------
# SIGTERM: running workers checkpoint, their jobs go back to queued and resume after a restart.

def test_graceful(tmp):
    data = os.path.join(tmp, "data")
    d = Daemon(data)
    _, s = submit(d, {"name": "graceful", "base": dict(LONG, seed=31)})
    jid = s["jobs"][0]["id"]
    job = wait_running(d, jid, min_fraction=0.05)
    t0 = time.time()
    check(d.stop(signal.SIGTERM) == 0, "exit code after SIGTERM")
    print("daemon stopped %.2f s after SIGTERM; worker %d gone: %s"
          % (time.time() - t0, job["worker_pid"], process_gone(job["worker_pid"])))
    check(process_gone(job["worker_pid"]), "worker outlived the daemon")
    check(os.path.exists(os.path.join(data, "jobs", jid, "checkpoint.bin")), "no checkpoint")
    d2 = Daemon(data)
    try:
        resumed = wait_running(d2, jid)
        check(resumed["attempts"] == 0, "a graceful stop counted an attempt")
        deadline = time.time() + 30
        while d2.json("GET", "/v1/jobs/" + jid)["progress"]["step"] == 0 and time.time() < deadline:
            time.sleep(0.05)
        step = d2.json("GET", "/v1/jobs/" + jid)["progress"]["step"]
        print("resumed at step %d (stopped at fraction %.2f)" % (step, job["progress"]["fraction"]))
        check(step > job["progress"]["step"], "did not resume from the checkpoint")
        d2.json("POST", "/v1/jobs/%s/cancel" % jid, expect=202)
    finally:
        d2.stop()


# ---------------------------------------------------------------------------------------------
# A speed-accuracy study of a tiny scene through the daemon: the dt series, the k_n series and
# the reference run as ordinary jobs, and the probe job; the engine refuses the dt past the limit
# and no unstable run writes a result; the aggregate JSON, the chart and the stability map.

SA_BASE = {"scene": "periodic-flat", "n": 150, "box": [5, 5], "mu": 0.5, "settle": {"max_time": 20}}
SA_STUDY = {"name": "sa-tiny", "kind": "speed-accuracy", "base": SA_BASE,
            "analysis": {"bulk_margin_base": 1.5, "bulk_margin_top": 1.5},
            "speed_accuracy": {"steps_per_collision": [1.2, 1.5, 6, 12, 25],
                               "kn_factors": [0.1], "reference_steps_per_collision": 50}}


def test_speed_accuracy(tmp):
    data = os.path.join(tmp, "data")
    d = Daemon(data, "--jobs", "2")
    try:
        # validation names the field
        for bad, field in (({**SA_STUDY, "kind": "fast"}, "kind"),
                           ({**SA_STUDY, "speed_accuracy": {"kn_factors": [2]}}, "speed_accuracy.kn_factors"),
                           ({**SA_STUDY, "speed_accuracy": {"reference_steps_per_collision": 10}},
                            "speed_accuracy.reference_steps_per_collision"),
                           ({**SA_STUDY, "sweep": {"mu": [0, 1]}}, "sweep"),
                           ({**SA_STUDY, "base": {**SA_BASE, "mu": -1}}, "base.mu")):
            body = d.json("POST", "/v1/studies", bad, expect=400)
            check(body["error"].get("field") == field, "field %r, expected %r" % (body["error"], field))
        status, study = submit(d, SA_STUDY, expect=202)
        # 8 settings and the probe job that measures them (restitution, stability map)
        check(len(study["jobs"]) == 9, "9 jobs expected, got %d" % len(study["jobs"]))
        probes = [j for j in study["jobs"] if j["sweep"].get("series") == "probe"]
        check(len(probes) == 1, "one probe job expected: %r" % probes)
        for job in study["jobs"]:
            wait_job(d, job["id"], states=("succeeded", "failed"), timeout=300)
        check(d.json("GET", "/v1/jobs/" + probes[0]["id"])["state"] == "succeeded", "the probe job failed")
        results = d.json("GET", "/v1/studies/%s/results" % study["id"])
        check(results["kind"] == "speed-accuracy", "kind %r" % results.get("kind"))
        sa = results["speed_accuracy"]
        runs = {(r["series"], r["steps_per_collision"] if r["series"] != "kn" else r["kn_factor"]): r
                for r in sa["runs"]}
        print("speed-accuracy runs:")
        for r in sa["runs"]:
            print("  %-9s %6s %-9s wall %s  errors %s" % (
                r["series"], r["steps_per_collision"] if r["series"] != "kn" else r["kn_factor"],
                r["state"], r["wall_s"], {q: (round(v, 5) if v is not None else None)
                                          for q, v in r["errors"].items()}))
        ref = runs[("reference", 50)]
        check(ref["state"] == "succeeded" and sa["reference"] == ref["job"], "reference %r" % ref)
        # past the limit: refused by the engine's validation, no result written or stored
        for spc in (1.2, 1.5):
            r = runs[("dt", spc)]
            check(r["state"] == "failed", "t_col/%g: %s" % (spc, r["state"]))
            check("critical time step" in r.get("diagnostic", ""), "diagnostic %r" % r.get("diagnostic"))
            check(not os.path.exists(os.path.join(data, "jobs", r["job"], "result.json")),
                  "a refused job wrote result.json")
            status, _, _ = d.request("GET", "/v1/jobs/%s/results" % r["job"])
            check(status == 409, "results of a refused job: %d" % status)
            check(r["wall_s"] is None and r["errors"]["phi_bulk"] is None, "values of a refused run")
        seed = runs[("seed", 25)]
        check(seed["state"] == "succeeded" and sa["noise_floor"]["phi_bulk"] is not None,
              "seed run %r" % seed)
        stable = sorted((spc, r) for (series, spc), r in runs.items() if series == "dt" and spc >= 6)
        for spc, r in stable:
            check(r["state"] == "succeeded", "t_col/%g: %s %s" % (spc, r["state"], r.get("diagnostic")))
            for q in sa["quantities"]:
                check(r["errors"][q] is not None and r["errors"][q] >= 0, "t_col/%g: error of %s" % (spc, q))
            check(r["wall_s"] > 0 and r["particle_steps_per_s"] > 0, "cost of t_col/%g" % spc)
        # the errors shrink toward the reference as dt shrinks: the binary collision is
        # deterministic; the packing's quantities of so small a pile are dominated by the
        # chaos of the pour (see README "Speed and accuracy"), so here they are only reported
        e = [r["errors"]["restitution"] for _, r in stable]
        check(all(a >= b for a, b in zip(e, e[1:])) and e[0] > 2 * e[-1],
              "restitution errors do not shrink with dt: %r" % e)
        check(any(r["on_pareto_front"] for _, r in stable), "no run on the Pareto front")
        soft = runs[("kn", 0.1)]
        check(soft["state"] == "succeeded" and abs(soft["kn"] - 2e4) < 1e-6, "softened run %r" % soft)
        check(soft["values"]["mean_overlap"] > 5 * ref["values"]["mean_overlap"],
              "a 10x softer spring must overlap more: %r" % soft["values"])
        # the stability map: Hooke's energy-growth boundary within 10 % of sqrt(1 - gamma dt/2)
        laws = {law["law"]: law for law in results["stability"]["laws"]}
        for b in laws["hooke"]["boundaries"]:
            check(abs(b["energy_grows"] / b["analytic"] - 1) < 0.1, "boundary %r" % b)
        # the model the jobs ran
        job = d.json("GET", "/v1/jobs/%s/results" % ref["job"])
        model = job["run"]["model"]
        check(model["law"] == "hooke" and model["friction"] and not model["tangential_damping"]
              and model["rotation"] and model["frozen"] == 0
              and model["boundaries"] == ["periodic_x", "periodic_y", "flat_base"]
              and "pfn" in model["statistics"], "run.model %r" % model)
        check(job["packing"]["mean_overlap"] > 0, "mean overlap")
        # the pictures, over HTTP and through granctl
        plots = d.json("GET", "/v1/studies/%s/plots" % study["id"])["plots"]
        check("speed-accuracy" in plots and "stability" in plots, "plots %r" % plots)
        for name in ("speed-accuracy", "stability"):
            status, headers, body = d.request("GET", "/v1/studies/%s/plots/%s.svg" % (study["id"], name))
            check(status == 200 and b"<svg" in body[:2000], "%s.svg: %d" % (name, status))
        if ARGS.granctl:
            out = os.path.join(tmp, "chart.svg")
            proc = subprocess.run([ARGS.granctl, "--server", "http://%s:%d" % (d.host, d.port),
                                   "--data-dir", data, "fetch", "plot", study["id"], "speed-accuracy", "-O", out],
                                  capture_output=True, text=True, timeout=60)
            check(proc.returncode == 0 and b"<svg" in open(out, "rb").read()[:2000],
                  "granctl fetch plot: %d %s" % (proc.returncode, proc.stderr))
    finally:
        d.stop()


TESTS = {"graceful": test_graceful, "lifecycle": test_lifecycle, "kill_restart": test_kill_restart,
         "crash_cancel": test_crash_cancel, "bad_requests": test_bad_requests,
         "load": test_load, "query": test_query, "auth": test_auth, "access": test_access,
         "speed_accuracy": test_speed_accuracy}


def run_suite(tests, prefix, argv=None):
    """Runs the test named on the command line from `tests` in a temporary directory (kept,
    with the daemon logs' tails printed, when it fails); the exit code."""
    global ARGS
    parser = argparse.ArgumentParser()
    parser.add_argument("test", choices=sorted(tests))
    parser.add_argument("--granulard", required=True)
    parser.add_argument("--worker", required=True)
    parser.add_argument("--granctl", help="the granctl binary (tests that also drive the CLI)")
    parser.add_argument("--keep", action="store_true", help="keep the temporary directory")
    ARGS = parser.parse_args(argv)
    tmp = tempfile.mkdtemp(prefix="%s-%s-" % (prefix, ARGS.test))
    t0 = time.time()
    try:
        tests[ARGS.test](tmp)
    except Failure as e:
        print("FAILED: %s" % e)
        for name in sorted(os.listdir(tmp)):
            if name.endswith(".log"):
                print("---- %s (tail)\n%s" % (name, open(os.path.join(tmp, name)).read()[-3000:]))
        print("(data kept in %s)" % tmp)
        return 1
    print("PASSED %s in %.1f s" % (ARGS.test, time.time() - t0))
    if not ARGS.keep:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


def main():
    return run_suite(TESTS, "granular-it")


if __name__ == "__main__":
    sys.exit(main())
