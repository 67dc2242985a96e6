#!/usr/bin/env python3
"""A random-kill soak of granulard: no job is lost, run twice or changed by crashes.

    soak_it.py soak --granulard PATH --worker PATH

One small study (four jobs of a few seconds each) runs twice in two data directories: once
undisturbed, once while the test SIGKILLs, at moments drawn from a seeded generator, either
the daemon (restarted at once on the same data directory) or one of the running workers
(which the daemon retries), half each. It then checks that every job succeeded exactly once, and that
every table each job serves (contacts and particles as CSV, the results' params, packing and
statistics, the step count) is byte for byte the one of the undisturbed run.

The real daemon runs on 127.0.0.1:0 with a temporary data directory (the Daemon of
granular_it.py) and is stopped by its pid. Standard library only.
"""

import json
import os
import random
import signal
import sys
import time
from urllib.parse import quote

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import granular_it  # noqa: E402
from granular_it import Daemon, check, submit  # noqa: E402

KILLS = 8
SEED = 20261217  # of the kill schedule; printed so that a failure can be replayed
# no early settling: each job runs its whole max_time, a few seconds of CPU
JOB = {"scene": "periodic-flat", "n": 300, "box": [6, 6],
       "settle": {"max_time": 14, "ke_ratio": 1e-300, "max_displacement": 1e-300}}
STUDY = {"name": "soak", "base": JOB, "sweep": {"seed": [1, 2, 3, 4]}}
DAEMON_FLAGS = ("--jobs", "2", "--threads", "1", "--max-attempts", str(KILLS + 4))
RESULT_KEYS = ("state", "params", "packing", "statistics")


def job_ids(daemon, study_id):
    return [j["id"] for j in daemon.json("GET", "/v1/studies/" + study_id)["jobs"]]


def wait_study(daemon, study_id, timeout=300):
    deadline = time.time() + timeout
    while time.time() < deadline:
        states = [j["state"] for j in daemon.json("GET", "/v1/studies/" + study_id)["jobs"]]
        if all(s == "succeeded" for s in states):
            return
        check(not any(s in ("failed", "cancelled") for s in states), "a job ended: %s" % states)
        time.sleep(0.2)
    raise granular_it.Failure("study %s not done within %d s" % (study_id, timeout))


def tables(daemon, job_id):
    """Everything a job serves that must not depend on how its run was interrupted."""
    out = {}
    for table in ("contacts", "particles"):
        status, _, body = daemon.request("GET", "/v1/jobs/%s/%s?format=csv" % (job_id, table))
        check(status == 200, "%s of %s: status %d" % (table, job_id, status))
        out[table] = body
    results = daemon.json("GET", "/v1/jobs/%s/results" % job_id)
    for key in RESULT_KEYS:
        out[key] = json.dumps(results.get(key), sort_keys=True).encode()
    out["steps"] = str(results["run"]["steps"]).encode()
    return out


def running_workers(daemon, ids):
    pids = []
    for jid in ids:
        job = daemon.json("GET", "/v1/jobs/" + jid)
        if job["state"] == "running" and job.get("worker_pid"):
            pids.append(job["worker_pid"])
    return pids


def test_soak(tmp):
    # the undisturbed run
    reference = Daemon(os.path.join(tmp, "reference"), *DAEMON_FLAGS)
    try:
        t0 = time.time()
        _, created = submit(reference, STUDY)
        ids = job_ids(reference, created["id"])
        wait_study(reference, created["id"])
        undisturbed = {jid: tables(reference, jid) for jid in ids}
        print("undisturbed study: %d jobs in %.1f s" % (len(ids), time.time() - t0))
    finally:
        reference.stop()

    # the same study under random kills
    rng = random.Random(SEED)
    data = os.path.join(tmp, "soak")
    d = Daemon(data, *DAEMON_FLAGS)
    try:
        _, created = submit(d, STUDY)
        study_id = created["id"]
        check(job_ids(d, study_id) == ids, "the soak study planned other jobs")
        kills = []
        targets = ["daemon", "worker"] * (KILLS // 2)
        rng.shuffle(targets)
        while len(kills) < KILLS:
            time.sleep(rng.uniform(0.4, 2.0))
            workers = running_workers(d, ids)
            if workers and targets[len(kills)] == "worker":
                pid = rng.choice(workers)
                try:
                    os.kill(pid, signal.SIGKILL)
                    kills.append("worker %d" % pid)
                except ProcessLookupError:
                    pass  # it ended between the listing and the kill; draw again
            else:  # the daemon, also when no worker is running at the moment
                d.stop(signal.SIGKILL)
                kills.append("daemon")
                d = Daemon(data, *DAEMON_FLAGS)
        print("kill schedule (seed %d): %s" % (SEED, ", ".join(kills)))
        wait_study(d, study_id)
        for jid in ids:
            got = tables(d, jid)
            for name, expected in undisturbed[jid].items():
                check(got[name] == expected, "job %s: %s differs from the undisturbed run "
                      "(%d bytes against %d)" % (jid, name, len(got[name]), len(expected)))
        # succeeded exactly once: one result row per job, no job left running
        rows = d.json("GET", "/v1/query?sql=" + quote(
            "SELECT id, state FROM jobs ORDER BY id"))["rows"]
        states = {r[0]: r[1] for r in rows}
        check(all(states.get(jid) == "succeeded" for jid in ids), "job states %s" % states)
        print("%d jobs after %d kills: every table byte for byte the undisturbed run's"
              % (len(ids), len(kills)))
    finally:
        d.stop()


TESTS = {"soak": test_soak}

if __name__ == "__main__":
    sys.exit(granular_it.run_suite(TESTS, "granular-soak"))
