#!/usr/bin/env python3
"""Integration tests of granulard's durability: no job stuck in `running` or falsely failed, a
full disk answered as such.

    durable_it.py TEST --granulard PATH --worker PATH

TEST is one of:
  killed_worker  a running job's worker is SIGKILLed while another connection holds the
                 database's write lock for 25 s (every write of the daemon fails with "database
                 is locked" meanwhile); the daemon is not restarted. The job's requeue is retried,
                 then left to the reaper, which records it once the lock is gone: the job runs
                 again and succeeds with attempts = 1; reads are served throughout.
  disk_full      the data directory on an 8 MiB tmpfs (skipped, exit 77, where mounting is not
                 possible): a job waits below --min-free-space with its reason; with the disk
                 full, POST /v1/studies, cancel and DELETE answer 507 disk_full ("no space left on
                 device") while GET /healthz and /v1/jobs answer 200; a job whose disk fills while
                 it runs fails with error.code disk_full within 30 s (none stays running); no
                 empty or broken spec.json / result.json is ever in place; PRAGMA
                 integrity_check is ok throughout; once space is freed the failed study,
                 submitted again, runs from a clean directory and succeeds.

Each test starts the real daemon on 127.0.0.1:0 (the Daemon of granular_it.py) and stops it by
pid. Standard library only.
"""

import errno
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import granular_it  # noqa: E402
from granular_it import Daemon, check, submit, wait_job, wait_running  # noqa: E402

SKIP = 77
# about 3 s of a 300-particle pour: long enough to fill the disk under it, short to rerun
MEDIUM = {"scene": "periodic-flat", "n": 300, "box": [6, 6],
          "settle": {"max_time": 8, "ke_ratio": 1e-300, "max_displacement": 1e-300}}


def log_text(d):
    d.log.flush()
    return open(d.log_path).read()


def integrity(db_path):
    """PRAGMA integrity_check through a read-only connection."""
    con = sqlite3.connect("file:%s?mode=ro" % db_path, uri=True, timeout=10)
    try:
        return con.execute("PRAGMA integrity_check").fetchone()[0]
    finally:
        con.close()


def test_killed_worker(tmp):
    data = os.path.join(tmp, "data")
    d = Daemon(data, "--max-attempts", "3")
    try:
        spec = dict(MEDIUM, seed=21, settle=dict(MEDIUM["settle"], max_time=10))
        _, created = submit(d, {"name": "killed", "base": spec})
        jid = created["jobs"][0]["id"]
        job = wait_running(d, jid, min_fraction=0.05)
        lock = sqlite3.connect(os.path.join(data, "granular.sqlite"), isolation_level=None,
                               timeout=10)
        lock.execute("BEGIN IMMEDIATE")
        t0 = time.time()
        os.kill(job["worker_pid"], signal.SIGKILL)
        print("holding the write lock; killed worker %d at fraction %.2f"
              % (job["worker_pid"], job["progress"]["fraction"]))
        while time.time() - t0 < 25:
            status, _, body = d.request("GET", "/v1/jobs/" + jid)
            check(status == 200, "GET /v1/jobs/%s while locked: %d" % (jid, status))
            check(json.loads(body)["state"] == "running", "the row changed under the lock")
            time.sleep(1)
        lock.execute("ROLLBACK")
        lock.close()
        released = time.time()
        print("released the lock after %.1f s" % (released - t0))
        done = wait_job(d, jid, timeout=90)  # raises if it ends failed
        check(done["attempts"] == 1, "attempts %d, expected 1" % done["attempts"])
        log = log_text(d)
        check("left to the reaper" in log and "the reaper could requeue it" in log,
              "the reaper did not record the requeue:\n" + log[-3000:])
        print("requeued by the reaper, succeeded %.1f s after the lock was released"
              % (time.time() - released))
    finally:
        d.stop()


def statvfs_free(path):
    st = os.statvfs(path)
    return st.f_bavail * st.f_frsize


def fill(path, leave=0):
    """Grows the file `path` until its file system has about `leave` bytes free (0: until
    ENOSPC)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        for chunk in (1 << 20, 1 << 16, 1 << 12, 512, 1):
            block = b"\0" * chunk
            while statvfs_free(os.path.dirname(path)) >= leave + chunk:
                try:
                    os.write(fd, block)
                except OSError as e:
                    if e.errno != errno.ENOSPC:
                        raise
                    break
    finally:
        os.close(fd)


def shrink(path, by):
    size = os.path.getsize(path)
    os.truncate(path, max(0, size - by))


def check_job_files(data):
    """No empty or unparsable spec.json / analysis.json / result.json / status.json is in
    place; returns how many were checked."""
    checked = 0
    jobs = os.path.join(data, "jobs")
    for jid in os.listdir(jobs):
        for name in ("spec.json", "analysis.json", "result.json", "status.json"):
            path = os.path.join(jobs, jid, name)
            if not os.path.exists(path):
                continue
            text = open(path).read()
            check(len(text) > 0, "%s is empty" % path)
            try:
                json.loads(text)
            except ValueError as e:
                raise granular_it.Failure("%s does not parse: %s" % (path, e))
            checked += 1
    return checked


def expect_disk_full(d, method, path, body=None):
    status, _, data = d.request(method, path, body)
    check(status == 507, "%s %s with the disk full: %d %s" % (method, path, status, data[:300]))
    error = json.loads(data)["error"]
    check(error["code"] == "disk_full" and "no space left on device" in error["message"],
          "%s %s: %s" % (method, path, error))
    print("%s %s -> 507 %s" % (method, path, error["message"][:90]))


def test_disk_full(tmp):
    mount = os.path.join(tmp, "mnt")
    os.makedirs(mount)
    result = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", mount],
                            capture_output=True, text=True)
    if result.returncode != 0:
        print("SKIPPED: cannot mount a tmpfs (%s)" % (result.stderr.strip() or "not root?"))
        os.rmdir(mount)
        sys.exit(SKIP)
    d = None
    try:
        db = os.path.join(mount, "granular.sqlite")
        filler = os.path.join(mount, "filler")
        d = Daemon(mount, "--min-free-space", "2M")

        # a job on a disk with room
        _, a = submit(d, {"name": "before", "base": dict(granular_it.SMALL, seed=1)})
        wait_job(d, a["jobs"][0]["id"], timeout=60)
        check(integrity(db) == "ok", "integrity after the first job")

        # below the reserve a job waits, and says why
        fill(filler, leave=1 << 20)
        _, b = submit(d, {"name": "filling", "base": dict(MEDIUM, seed=2)})
        bid = b["jobs"][0]["id"]
        time.sleep(3)
        job = d.json("GET", "/v1/jobs/" + bid)
        check(job["state"] == "queued", "job %s is %s below the reserve" % (bid, job["state"]))
        check("--min-free-space" in (job["waiting_reason"] or ""), "reason: %r"
              % job["waiting_reason"])
        print("below the reserve: %s" % job["waiting_reason"])

        # the disk full: writes are refused as such, reads are served
        fill(filler)
        print("disk full: %d bytes free" % statvfs_free(mount))
        expect_disk_full(d, "POST", "/v1/studies", {"name": "full", "base": dict(MEDIUM, seed=3)})
        expect_disk_full(d, "POST", "/v1/jobs/%s/cancel" % bid)
        expect_disk_full(d, "DELETE", "/v1/studies/" + a["id"])
        for path in ("/healthz", "/v1/jobs", "/v1/jobs/%s/results" % a["jobs"][0]["id"]):
            status, _, _ = d.request("GET", path)
            check(status == 200, "GET %s with the disk full: %d" % (path, status))
        check(integrity(db) == "ok", "integrity with the disk full")

        # room for the job to start, then the disk fills under it
        shrink(filler, 3 << 20)
        job = wait_running(d, bid, timeout=30)
        fill(filler)
        t0 = time.time()
        print("job %s running (worker %d); disk full again" % (bid, job["worker_pid"]))
        while True:
            job = d.json("GET", "/v1/jobs/" + bid)
            if job["state"] != "running":
                break
            check(time.time() - t0 < 30, "job %s still running 30 s after the disk filled" % bid)
            time.sleep(0.2)
        print("job %s %s %.1f s after the disk filled: %s" % (bid, job["state"], time.time() - t0,
                                                             job["error"]))
        check(job["state"] == "failed" and job["error"]["code"] == "disk_full",
              "job %s: %s %s" % (bid, job["state"], job["error"]))
        check("no space left on device" in job["error"]["message"].lower(),
              "message: %s" % job["error"]["message"])
        running = d.json("GET", "/v1/jobs?state=running")["jobs"]
        check(not running, "jobs left running: %s" % [j["id"] for j in running])
        print("checked %d job files" % check_job_files(mount))
        check(integrity(db) == "ok", "integrity after the failed job")

        # space freed: the failed study, submitted again, runs and succeeds
        os.remove(filler)
        status, again = submit(d, {"name": "filling", "base": dict(MEDIUM, seed=2)})
        check(again["requeued_jobs"] == 1, "resubmission: %s" % again)
        done = wait_job(d, bid, timeout=60)
        check(done["attempts"] == 0, "attempts %d" % done["attempts"])
        check(os.path.isdir(os.path.join(mount, "jobs", bid, "attempt-1")),
              "the failed attempt's files were not set aside")
        print("resubmitted after freeing space: succeeded; checked %d job files"
              % check_job_files(mount))
        check(integrity(db) == "ok", "integrity at the end")
        check("internal error" not in log_text(d), "the daemon logged an internal error")
    finally:
        if d is not None:
            d.stop()
        subprocess.run(["umount", "-l", mount], capture_output=True)


TESTS = {"killed_worker": test_killed_worker, "disk_full": test_disk_full}


def main():
    return granular_it.run_suite(TESTS, "granular-durable")


if __name__ == "__main__":
    sys.exit(main())
