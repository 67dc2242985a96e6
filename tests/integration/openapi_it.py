#!/usr/bin/env python3
"""Every error code of the OpenAPI document, produced by the real daemon.

    openapi_it.py errors --granulard PATH --worker PATH

For each code of the document's ErrorCode enum (server/http/openapi.json) a recipe sends the
request that provokes it and checks the status and the code; a code without a recipe, or a
recipe for a code the document does not list, fails the test. Every response passes the
document's checks as well (granular_it's Daemon.request; the raw-socket ones here by hand),
and GET /v1/openapi.json serves the source file byte for byte. Three daemons on 127.0.0.1:0
with temporary data directories: one behind a token with small limits and a small quota of
queued particle-steps; one whose worker cannot run the engine's checks (500 internal), with a
long query time limit (400 result_too_large); one whose data directory is an 8 MiB tmpfs,
filled to the last byte (507 disk_full). Where no tmpfs can be mounted (not root) the disk_full
recipe alone is skipped, saying so; the code is then still produced, and its response checked
against the document, by durable_it.py disk_full (CTest integration.durable_disk_full) wherever
that can mount one.
"""

import json
import os
import subprocess
import sys
import threading
import time
from urllib.parse import quote

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import durable_it  # noqa: E402
import granular_it  # noqa: E402
import openapi_check  # noqa: E402
from granular_it import LONG, Daemon, check  # noqa: E402

TOKEN = "openapi-token"
AUTH = {"Authorization": "Bearer " + TOKEN}
QUERY_TIMEOUT = 1.5  # --query-timeout [s]
RUNAWAY = ("WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) "
           "SELECT COUNT(*) FROM c")
UNKNOWN_ID = "0123456789abcdef"
# --max-queued-particle-steps of the main daemon: room for the long study (300 particles for
# 120 tau at dt = 1e-4, 3.6e8), not for a study of 2000 particles for 100 tau (2e9)
MAX_QUEUED_PARTICLE_STEPS = 1e9


def call(d, method, path, body=None, headers=None, auth=True):
    """One request (checked against the document by Daemon.request): (status, parsed body)."""
    status, _, data = d.request(method, path, body, dict(AUTH if auth else {}, **(headers or {})))
    try:
        return status, json.loads(data)
    except ValueError:
        return status, data


def raw(d, method, path, data):
    """A request written to the socket as it is; the response's status and body, checked
    against the document for METHOD PATH."""
    reply = granular_it.raw_http(d, data)
    check(reply.startswith(b"HTTP/1.1 "), "not an HTTP response: %r" % reply[:200])
    head, _, body = reply.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    headers = dict(line.split(": ", 1) for line in lines[1:] if ": " in line)
    status = int(lines[0].split(" ")[1])
    problems = openapi_check.check_response(method, path, status, headers, body)
    check(not problems, "the response is not the documented one:\n  " + "\n  ".join(problems))
    return status, json.loads(body)


class Recipes:
    """One method per error code: provokes it and returns (status, body)."""

    def __init__(self, d, broken, full, long_study):
        """`full`: the daemon on a tmpfs, or the reason there is none (a string)."""
        self.d, self.broken, self.full, self.long_study = d, broken, full, long_study

    def q(self, sql, d=None):
        return call(d or self.d, "GET", "/v1/query?sql=" + quote(sql),
                    headers=None if d is None else d.auth(), auth=d is None)

    def malformed_request(self):
        return raw(self.d, "GET", "/v1/jobs", b"GET /v1/jobs HTTP/1.1\r\nHost: x\r\n"
                   b"Authorization: Bearer " + TOKEN.encode() + b"\r\nContent-Length: zz\r\n\r\n")

    def invalid_json(self):
        return call(self.d, "POST", "/v1/studies", "{")

    def invalid_spec(self):
        return call(self.d, "POST", "/v1/studies", {"base": {"mu": -1}})

    def unknown_parameter(self):
        return call(self.d, "GET", "/v1/jobs?colour=red")

    def invalid_parameter(self):
        return call(self.d, "GET", "/v1/studies?limit=0")

    def missing_parameter(self):
        return call(self.d, "GET", "/v1/query")

    def invalid_sql(self):
        return self.q("SELEC 1")

    def query_timeout(self):
        return self.q(RUNAWAY)

    def result_too_large(self):
        # 80 rows of a 512 KiB string (doubled from 8 characters; a value may hold 1 MiB): more
        # JSON than the 32 MiB a result may hold. On the daemon with the long --query-timeout:
        # the query workers run niced, and on a loaded machine 40 MiB of rows can take longer
        # than the main daemon's 1.5 s
        return self.q("WITH RECURSIVE s(x) AS (SELECT 'abcdefgh' UNION ALL SELECT x || x FROM s "
                      "WHERE length(x) < 500000), c(k) AS (SELECT 1 UNION ALL SELECT k + 1 FROM c "
                      "LIMIT 80) SELECT x FROM s, c WHERE length(x) >= 500000", self.broken)

    def unauthorized(self):
        return call(self.d, "GET", "/v1/studies", auth=False)

    def bad_host(self):
        # DNS rebinding: a name that is neither the listen address, a loopback name nor an
        # --allowed-host, with the daemon's port
        return call(self.d, "GET", "/v1/jobs",
                    headers={"Host": "rebound.evil.example:%d" % self.d.port})

    def forbidden_origin(self):
        # another site's page calling the daemon from a browser
        return call(self.d, "GET", "/v1/jobs", headers={"Origin": "http://evil.example"})

    def quota_exceeded(self):
        # 2000 x 100 / 1e-4 = 2e9 particle-steps on top of the long job's 3.6e8: above the quota
        return call(self.d, "POST", "/v1/studies",
                    {"name": "too-much", "base": {"scene": "periodic-flat", "n": 2000,
                                                  "settle": {"max_time": 100}}})

    def disk_full(self):
        if isinstance(self.full, str):
            return None  # skipped, with the reason printed by test_errors
        durable_it.fill(os.path.join(self.full.data_dir, "filler"))
        return call(self.full, "POST", "/v1/studies",
                    {"name": "no-room", "base": granular_it.SMALL}, headers=self.full.auth(),
                    auth=False)

    def forbidden_sql(self):
        return self.q("DELETE FROM jobs")

    def not_found(self):
        return call(self.d, "GET", "/v1/jobs/" + UNKNOWN_ID)

    def method_not_allowed(self):
        return call(self.d, "DELETE", "/v1/studies")

    def not_ready(self):
        return call(self.d, "GET", "/v1/jobs/%s/results" % self.long_study["jobs"][0]["id"])

    def missing_series(self):
        # a paper figure of a study without series: the long study is one base, so it has none
        # of the series Fig. 1 needs
        return call(self.d, "GET", "/v1/studies/%s/plots/fig1.svg" % self.long_study["id"])

    def not_finished(self):
        return call(self.d, "DELETE", "/v1/studies/" + self.long_study["id"])

    def job_finished(self):
        path = "/v1/jobs/%s/cancel" % self.long_study["jobs"][0]["id"]
        status, _ = call(self.d, "POST", path)
        check(status in (202, 409), "cancel: %d" % status)
        return call(self.d, "POST", path)

    def body_too_large(self):
        return call(self.d, "POST", "/v1/studies", " " * 4096 + "{}")  # --max-body-bytes 1024

    def header_too_large(self):
        return call(self.d, "GET", "/v1/studies", headers={"X-Padding": "p" * 20000})

    def internal(self):
        # the engine's checks at submission cannot run: the daemon's worker is /bin/false (its
        # token is the one it created in its DATA/token)
        return call(self.broken, "POST", "/v1/studies", {"name": "no-worker", "base": {"n": 10}},
                    headers=self.broken.auth(), auth=False)

    def query_busy(self):
        # --http-threads 2: one query worker and no queue; a runaway holds the worker. A
        # SELECT 1 that reaches the worker first makes the runaway itself the busy one: then
        # the runaway is sent again (at most 5 times)
        status, body = None, None
        for _ in range(5):
            runaway = threading.Thread(target=self.q, args=(RUNAWAY,))
            runaway.start()
            try:
                deadline = time.time() + QUERY_TIMEOUT * 0.8
                while runaway.is_alive() and time.time() < deadline:
                    status, body = self.q("SELECT 1")
                    if status == 503:
                        return status, body
                    time.sleep(0.02)
            finally:
                runaway.join(timeout=QUERY_TIMEOUT + 30)
        return status, body


# the status of each code (docs/http-api.md, Errors)
STATUS = {"malformed_request": 400, "invalid_json": 400, "invalid_spec": 400,
          "unknown_parameter": 400, "invalid_parameter": 400, "missing_parameter": 400,
          "invalid_sql": 400, "query_timeout": 400, "result_too_large": 400, "unauthorized": 401,
          "bad_host": 403, "forbidden_origin": 403, "forbidden_sql": 403, "not_found": 404,
          "method_not_allowed": 405, "not_ready": 409, "job_finished": 409, "not_finished": 409,
          "missing_series": 409,
          "body_too_large": 413, "quota_exceeded": 429, "header_too_large": 431,
          "internal": 500, "query_busy": 503, "disk_full": 507}


def mount_tmpfs(mount):
    """An 8 MiB tmpfs at `mount`: None, or why it could not be mounted."""
    os.makedirs(mount)
    result = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", mount],
                            capture_output=True, text=True)
    if result.returncode == 0:
        return None
    os.rmdir(mount)
    return "cannot mount a tmpfs (%s)" % (result.stderr.strip() or "not root?")


def test_errors(tmp):
    document = openapi_check.load_document()
    codes = document["components"]["schemas"]["ErrorCode"]["enum"]
    recipes = sorted(name for name in vars(Recipes) if not name.startswith("_") and name != "q")
    check(sorted(codes) == recipes and sorted(STATUS) == recipes,
          "codes without a recipe: %s; recipes of undocumented codes: %s"
          % (sorted(set(codes) - set(recipes)), sorted(set(recipes) - set(codes))))
    token = os.path.join(tmp, "token")
    with open(token, "w") as f:
        f.write(TOKEN + "\n")
    d = Daemon(os.path.join(tmp, "data"), "--token-file", token, "--max-body-bytes", "1024",
               "--query-timeout", str(QUERY_TIMEOUT), "--http-threads", "2", "--jobs", "1",
               "--max-queued-particle-steps", "%g" % MAX_QUEUED_PARTICLE_STEPS)
    broken = full = None
    mount = os.path.join(tmp, "mnt")
    no_mount = mount_tmpfs(mount)
    try:
        broken = Daemon(os.path.join(tmp, "broken"), "--query-timeout", "60", worker="/bin/false")
        full = no_mount or Daemon(mount)
        status, _, served = d.request("GET", "/v1/openapi.json", headers=AUTH)
        with open(openapi_check.DOCUMENT_PATH, "rb") as f:
            check(status == 200 and served == f.read(),
                  "GET /v1/openapi.json: %d, not the bytes of server/http/openapi.json" % status)
        status, long_study = call(d, "POST", "/v1/studies", {"name": "long", "base": LONG})
        check(status == 202, "long study: %d %s" % (status, long_study))
        r = Recipes(d, broken, full, long_study)
        failures = []
        skipped = []
        # job_finished cancels the long job, which not_ready, not_finished and quota_exceeded
        # need queued or running
        for code in sorted(codes, key=lambda c: c == "job_finished"):
            produced = getattr(r, code)()
            if produced is None:
                print("SKIP %-20s %s; integration.durable_disk_full produces it (and checks its "
                      "response against the document) where a tmpfs can be mounted"
                      % (code, no_mount))
                skipped.append(code)
                continue
            status, body = produced
            got = body.get("error", {}).get("code") if isinstance(body, dict) else None
            ok = status == STATUS[code] and got == code
            print("%-4s %-20s %d %s" % ("ok" if ok else "FAIL", code, status,
                                        json.dumps(body)[:110] if isinstance(body, dict) else body[:80]))
            if not ok:
                failures.append("%s: %d %s" % (code, status, got))
        check(not failures, "codes not produced as documented: %s" % failures)
        check(d.alive() and broken.alive() and (no_mount or full.alive()), "a daemon died")
        print("%d of the %d documented error codes produced%s"
              % (len(codes) - len(skipped), len(codes),
                 "; skipped: %s" % skipped if skipped else ""))
    finally:
        d.stop()
        if broken is not None:
            broken.stop()
        if isinstance(full, Daemon):
            full.stop()
        if not no_mount:
            subprocess.run(["umount", "-l", mount], capture_output=True)


TESTS = {"errors": test_errors}


def main():
    return granular_it.run_suite(TESTS, "granular-openapi")


if __name__ == "__main__":
    sys.exit(main())
