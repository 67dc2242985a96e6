#!/usr/bin/env python3
"""Integration tests of granulard's defences against untrusted clients.

    trust_it.py TEST --granulard PATH --worker PATH

TEST is one of:
  query_guards  /v1/query: a query is answered within its time limit (+/- 0.5 s) whatever it
                calls; printf, fts3_tokenizer and load_extension are refused by name; /healthz
                answers within 50 ms (the slowest of 20 probes; best of up to three series)
                while 8 clients keep sending runaway queries; a full query pool answers 503
                query_busy.
  daemon_setup  deploy/granulard.conf.example documents every flag of `granulard --help` and
                starts the daemon; started as root the daemon warns on stderr, as nobody not.
  bearer_case   the Authorization scheme is case-insensitive (RFC 7235): "bearer TOKEN" and
                "BEARER TOKEN" pass, a wrong token or another scheme does not.

Each test starts the real daemon on 127.0.0.1:0 with a temporary data directory (the Daemon of
granular_it.py) and stops it by pid. Standard library only.
"""

import http.client
import json
import multiprocessing
import os
import re
import select
import shutil
import subprocess
import sys
import threading
import time
from urllib.parse import quote

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import granular_it  # noqa: E402
from granular_it import Daemon, check  # noqa: E402

LIMIT = 2.0  # --query-timeout of the query tests [s]
RUNAWAY = ("WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) "
           "SELECT COUNT(*) FROM c")


def query(d, sql, timeout=60):
    t0 = time.perf_counter()
    status, headers, data = d.request("GET", "/v1/query?sql=" + quote(sql), timeout=timeout)
    return status, json.loads(data), headers, time.perf_counter() - t0


def flood(host, port, headers, stop, results, clients=8):
    """Keeps `clients` connections sending RUNAWAY until `stop`; puts the list of (status,
    error code, Retry-After) on `results`. Runs in a child process."""
    outcomes = []
    lock = threading.Lock()

    def client():
        while not stop.is_set():
            conn = http.client.HTTPConnection(host, port, timeout=LIMIT + 10)
            try:
                conn.request("GET", "/v1/query?sql=" + quote(RUNAWAY), headers=headers)
                resp = conn.getresponse()
                code = json.loads(resp.read()).get("error", {}).get("code")
                with lock:
                    outcomes.append((resp.status, code, resp.getheader("Retry-After")))
                if resp.status == 503:  # Retry-After says 1 s; a quarter keeps the pool full
                    time.sleep(0.25)
            except OSError as e:
                with lock:
                    outcomes.append((0, str(e), None))
            finally:
                conn.close()
    threads = [threading.Thread(target=client) for _ in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    results.put(outcomes)


def test_query_guards(tmp):
    d = Daemon(os.path.join(tmp, "data"), "--query-timeout", str(LIMIT))
    try:
        status, ok, _, _ = query(d, "SELECT abs(-2), json_extract('{\"a\":3}', '$.a'), "
                                    "'{\"b\":4}' ->> 'b', 'xa' LIKE 'x%', "
                                    "(SELECT COUNT(*) FROM jobs)")
        check(status == 200 and ok["rows"] == [[2, 3, 4, 1, 0]], "allowed functions: %s" % ok)

        # Queries that once ran past the limit (printf looped in C for 17 s) or leaked a pointer.
        refused = {
            "SELECT length(printf('%.*c', 2000000000, 'a'))": "printf",
            "SELECT length(format('%.*c', 2000000000, 'a'))": "format",
            "SELECT hex(fts3_tokenizer('simple'))": "fts3_tokenizer",
            "SELECT load_extension('/lib/x86_64-linux-gnu/libc.so.6')": "load_extension",
            "SELECT instr(hex(zeroblob(500000)), hex(zeroblob(250000)) || '1')": "instr",
        }
        for sql, name in refused.items():
            status, body, _, elapsed = query(d, sql)
            print("%-72s %d %.3f s %s" % (sql[:72], status, elapsed, body.get("error", {})
                                           .get("message", "")[:60]))
            check(status == 403 and body["error"]["code"] == "forbidden_sql"
                  and ("function %s()" % name) in body["error"]["message"],
                  "%s: %d %s" % (sql, status, body))
            check(elapsed < LIMIT + 0.5, "%s took %.2f s" % (sql, elapsed))

        # Runaways that the allow-list lets through are stopped at the limit, +/- 0.5 s.
        runaways = [
            RUNAWAY,
            "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c LIMIT 100000000) "
            "SELECT x FROM c ORDER BY random() LIMIT 1",
            "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c LIMIT 100000000) "
            "SELECT group_concat(hex(x)) FROM c",
        ]
        for sql in runaways:
            status, body, _, elapsed = query(d, sql)
            print("runaway %-64s %d %.3f s %s" % (sql[-64:], status, elapsed,
                                                  body.get("error", {}).get("code")))
            check(status == 400 and body["error"]["code"] in ("query_timeout", "invalid_sql"),
                  "runaway: %d %s" % (status, body))
            if body["error"]["code"] == "query_timeout":
                check(abs(elapsed - LIMIT) <= 0.5, "runaway answered after %.2f s" % elapsed)

        # /healthz while 8 clients keep the query pool full of runaways.
        # the flood runs in a child process, so that its threads never hold up the probes
        context = multiprocessing.get_context("fork")
        stop = context.Event()
        results = context.Queue()
        flooder = context.Process(target=flood, args=(d.host, d.port, d.auth(), stop, results))
        flooder.start()
        time.sleep(0.5)
        # up to three series of 20 probes, so that one scheduling hiccup of a loaded machine
        # does not fail the test; the slowest probe of the best series must be under 50 ms
        series = []
        try:
            for _ in range(3):
                latencies = []
                for _ in range(20):
                    t0 = time.perf_counter()
                    conn = http.client.HTTPConnection(d.host, d.port, timeout=10)
                    conn.request("GET", "/healthz")
                    resp = conn.getresponse()
                    resp.read()
                    conn.close()
                    latencies.append(time.perf_counter() - t0)
                    check(resp.status == 200, "/healthz: %d" % resp.status)
                    time.sleep(0.1)
                latencies.sort()
                series.append(latencies)
                print("/healthz under 8 runaway clients: median %.1f ms, max %.1f ms over %d "
                      "probes" % (1e3 * latencies[len(latencies) // 2], 1e3 * latencies[-1],
                                  len(latencies)))
                if latencies[-1] < 0.050:
                    break
        finally:
            stop.set()
            outcomes = results.get(timeout=LIMIT + 30)
            flooder.join(timeout=30)
        timeouts = sum(1 for s, c, _ in outcomes if s == 400 and c == "query_timeout")
        busy = sum(1 for s, c, r in outcomes if s == 503 and c == "query_busy" and r == "1")
        print("flood outcomes: %d query_timeout, %d query_busy, %d total"
              % (timeouts, busy, len(outcomes)))
        check(timeouts + busy == len(outcomes), "unexpected outcomes: %s" % outcomes[:10])
        check(timeouts >= 2 and busy >= 1, "the pool did not fill: %s" % outcomes[:10])
        best = min(l[-1] for l in series)
        check(best < 0.050, "/healthz took up to %.1f ms in every series" % (1e3 * best))
        status, ok, _, _ = query(d, "SELECT 1")
        check(status == 200 and ok["rows"] == [[1]], "query after the flood: %s" % ok)
    finally:
        d.stop()


def test_bearer_case(tmp):
    d = granular_it.daemon_with_token(tmp)
    try:
        for header, want in [("bearer s3cret-token", 200), ("BEARER s3cret-token", 200),
                             ("Bearer s3cret-token", 200), ("bEaReR s3cret-token", 200),
                             ("bearer wrong", 401), ("bearers3cret-token", 401),
                             ("basic s3cret-token", 401), ("bearer", 401)]:
            # a route behind the token (/healthz is open to liveness probes)
            status, _, _ = d.request("GET", "/v1/studies", headers={"authorization": header})
            print("authorization: %-24s -> %d" % (header, status))
            check(status == want, "authorization %r: %d, expected %d" % (header, status, want))
    finally:
        d.stop()


def test_daemon_setup(tmp):
    """deploy/granulard.conf.example documents every flag and starts the daemon as it is; a
    daemon started as root warns on stderr, one started as another user does not."""
    example = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "deploy",
                           "granulard.conf.example")
    text = open(example).read()
    help_text = subprocess.run([granular_it.ARGS.granulard, "--help"], capture_output=True,
                               text=True, timeout=30).stdout
    options = re.findall(r"^\s+(?:-\w,)?--([a-z][a-z0-9-]+)", help_text, re.M)
    flags = sorted(set(options) - {"help", "config", "version"})
    check(len(flags) > 20, "too few flags in --help: %s" % flags)
    undocumented = [f for f in flags if not re.search(r"^#? ?%s = " % re.escape(f), text, re.M)]
    check(not undocumented, "keys missing from %s: %s" % (example, undocumented))
    print("the example config documents all %d keys" % len(flags))

    def start(*prefix):
        data = os.path.join(tmp, "data-%d" % len(prefix))
        os.makedirs(data)
        os.chmod(data, 0o777)
        os.chmod(tmp, 0o755)
        log = os.path.join(tmp, "setup-%d.log" % len(prefix))
        with open(log, "w") as err:
            proc = subprocess.Popen([*prefix, granular_it.ARGS.granulard, "--config", example,
                                     "--listen", "127.0.0.1:0", "--data-dir", data,
                                     "--worker", granular_it.ARGS.worker],
                                    stdout=subprocess.PIPE, stderr=err, text=True)
            try:
                ready, _, _ = select.select([proc.stdout], [], [], 30)
                line = proc.stdout.readline() if ready else ""
            finally:
                proc.terminate()
                proc.wait(timeout=60)
        check(line.startswith("listening on "), "with the example config: %r, %s"
              % (line, open(log).read()[-2000:]))
        return open(log).read()

    if os.geteuid() != 0:
        check("running as root" not in start(), "warned about root as uid %d" % os.geteuid())
        print("SKIPPED the root half: not running as root")
        return
    stderr = start()
    check("WARNING: running as root" in stderr, "no warning as root: %r" % stderr[-500:])
    print("as root: " + [l for l in stderr.splitlines() if "root" in l][0][:100])
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        print("SKIPPED the unprivileged half: setpriv (util-linux) is not installed")
        return
    stderr = start(setpriv, "--reuid=65534", "--regid=65534", "--clear-groups")
    check("running as root" not in stderr, "warned about root as nobody: %r" % stderr[-500:])
    print("as nobody: no warning")


TESTS = {"query_guards": test_query_guards, "bearer_case": test_bearer_case,
         "daemon_setup": test_daemon_setup}


def main():
    return granular_it.run_suite(TESTS, "granular-trust")


if __name__ == "__main__":
    sys.exit(main())
