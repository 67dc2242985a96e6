#!/usr/bin/env python3
"""Integration test of the Slurm executor on a real single-node Slurm cluster.

Brings up munged, slurmctld and slurmd (Debian's munge and slurm-wlm) under a temporary
directory with a private munge key and socket, free ports, their own state directories and pid
files; no systemd. Then, through the real granulard:

  1. a study with "executor": {"kind": "slurm", ...} runs as Slurm jobs, and its contacts are
     bitwise identical to the same study on the local executor (another daemon);
  2. a running Slurm job is cancelled (scancel; the job leaves the queue);
  3. granulard is SIGKILLed mid-study: the Slurm jobs go on, a restarted daemon adopts them
     (same Slurm job ids, no second sbatch); then it is stopped again (SIGTERM) until Slurm has
     forgotten the finished jobs, and the next daemon learns their outcome from the job
     directories (status.json) and ingests them.

Finally every job of the cluster is cancelled and exactly the daemons it started are stopped by
pid, also on failure. Skips (exit 77) only when the Slurm or munge programs are not installed.

    slurm_it.py --granulard PATH --worker PATH [--keep]
"""

import argparse
import json
import os
import pwd
import re
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import granular_it as it  # noqa: E402  (the Daemon helper and the checks)
from granular_it import Failure, check, submit, wait_job, read_contacts_csv, numeric_rows  # noqa: E402

SKIP = 77
PROGRAMS = {"munged": "munge", "slurmctld": "slurmctld", "slurmd": "slurmd",
            "sbatch": "slurm-client", "squeue": "slurm-client", "scancel": "slurm-client"}

# Small jobs: 300 particles poured for up to 8 tau (a second or two of CPU each).
SMALL = {"scene": "periodic-flat", "n": 300, "box": [6, 6], "settle": {"max_time": 8}}
# Jobs that run for a few seconds (no early settling), for cancel and restart.
LONG = {"scene": "periodic-flat", "n": 300, "box": [6, 6],
        "settle": {"max_time": 25, "ke_ratio": 1e-300, "max_displacement": 1e-300}}
SLURM = {"kind": "slurm", "partition": "debug", "time_limit": "10", "cpus_per_job": 1}


def find_program(name):
    for d in os.environ.get("PATH", "").split(":") + ["/usr/sbin", "/sbin"]:
        p = os.path.join(d, name)
        if d and os.access(p, os.X_OK):
            return p
    return None


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def read_pid(path, timeout=15):
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            with open(path) as f:
                text = f.read().strip()
            if text:
                return int(text)
        except (FileNotFoundError, ValueError):
            pass
        time.sleep(0.05)
    raise Failure("no pid in %s within %d s" % (path, timeout))


def alive(pid):
    try:
        with open("/proc/%d/stat" % pid) as f:
            return f.read().split(")")[-1].split()[0] not in ("Z", "X")
    except (FileNotFoundError, ProcessLookupError):
        return False


class Cluster:
    """munged + slurmctld + slurmd on this machine, all files under `root`."""

    def __init__(self, root, programs):
        self.root = root
        self.p = programs
        self.pids = {}  # name -> pid, exactly the processes this test started
        self.conf = os.path.join(root, "slurm.conf")
        self.env = dict(os.environ, SLURM_CONF=self.conf)

    def start(self):
        t0 = time.time()
        munge = os.path.join(self.root, "munge")
        os.makedirs(munge, mode=0o700)
        os.chmod(munge, 0o711)  # the socket's directory must be searchable by clients
        key = os.path.join(munge, "munge.key")
        with open(key, "wb") as f:
            f.write(os.urandom(1024))
        os.chmod(key, 0o400)
        self.socket = os.path.join(munge, "munge.socket")
        subprocess.run([self.p["munged"], "--force", "--socket", self.socket,
                        "--key-file", key, "--pid-file", os.path.join(munge, "munged.pid"),
                        "--log-file", os.path.join(munge, "munged.log"),
                        "--seed-file", os.path.join(munge, "munged.seed")],
                       check=True, timeout=30)
        self.pids["munged"] = read_pid(os.path.join(munge, "munged.pid"))

        node = subprocess.run([self.p["slurmd"], "-C"], capture_output=True, text=True,
                              check=True, timeout=30).stdout.splitlines()[0]
        node = re.sub(r"^NodeName=\S+", "NodeName=localhost NodeAddr=127.0.0.1", node)
        for d in ("state", "spool", "log"):
            os.makedirs(os.path.join(self.root, d))
        self.ctld_port, self.slurmd_port = free_port(), free_port()
        while self.slurmd_port == self.ctld_port:
            self.slurmd_port = free_port()
        r = self.root
        user = pwd.getpwuid(os.getuid()).pw_name  # root in CI
        conf = "\n".join([
            "# A single-node cluster for granular's Slurm integration test (deploy/slurm/ has",
            "# the annotated example).",
            "ClusterName=granulartest",
            "SlurmctldHost=localhost",
            "SlurmctldPort=%d" % self.ctld_port,
            "SlurmdPort=%d" % self.slurmd_port,
            "SlurmUser=%s" % user,
            "SlurmdUser=%s" % user,
            "AuthType=auth/munge",
            "CredType=cred/munge",
            "AuthInfo=socket=%s" % self.socket,
            "StateSaveLocation=%s/state" % r,
            "SlurmdSpoolDir=%s/spool" % r,
            "SlurmctldPidFile=%s/slurmctld.pid" % r,
            "SlurmdPidFile=%s/slurmd.pid" % r,
            "SlurmctldLogFile=%s/log/slurmctld.log" % r,
            "SlurmdLogFile=%s/log/slurmd.log" % r,
            "ProctrackType=proctrack/linuxproc",
            "TaskPlugin=task/none",
            "SelectType=select/cons_tres",
            "SelectTypeParameters=CR_Core",
            "AccountingStorageType=accounting_storage/none",
            "JobAcctGatherType=jobacct_gather/none",
            "JobCompType=jobcomp/none",
            "MpiDefault=none",
            "SchedulerType=sched/backfill",
            "SchedulerParameters=batch_sched_delay=0",
            "ReturnToService=2",
            "MinJobAge=2",   # finished jobs leave squeue within seconds: the test needs that
            "KillWait=2",
            "MaxArraySize=1001",
            node,
            "PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP",
            ""])
        with open(self.conf, "w") as f:
            f.write(conf)
        subprocess.run([self.p["slurmctld"], "-f", self.conf], check=True, env=self.env,
                       timeout=30)
        self.pids["slurmctld"] = read_pid(os.path.join(r, "slurmctld.pid"))
        subprocess.run([self.p["slurmd"], "-f", self.conf, "-N", "localhost"], check=True,
                       env=self.env, timeout=30)
        self.pids["slurmd"] = read_pid(os.path.join(r, "slurmd.pid"))
        deadline = time.time() + 60
        state = ""
        while time.time() < deadline:
            out = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True,
                                 env=self.env, timeout=30)
            state = out.stdout.strip()
            if state.startswith("idle"):
                break
            time.sleep(0.2)
        check(state.startswith("idle"), "the Slurm node is not idle within 60 s: %r" % state)
        print("cluster up in %.1f s: slurmctld :%d, slurmd :%d, node %s"
              % (time.time() - t0, self.ctld_port, self.slurmd_port, node.split()[0]))

    def squeue(self):
        out = subprocess.run([self.p["squeue"], "--json"], capture_output=True, text=True,
                             env=self.env, timeout=30)
        check(out.returncode == 0, "squeue --json: %s" % out.stderr)
        return {j["job_id"]: j for j in json.loads(out.stdout)["jobs"]}

    def stop(self):
        """Cancels every job of this private cluster, then stops the daemons it started."""
        if "slurmctld" in self.pids and alive(self.pids["slurmctld"]):
            try:
                ids = [str(i) for i, j in self.squeue().items()
                       if j["job_state"] not in ("COMPLETED", "CANCELLED", "FAILED", "TIMEOUT")]
                if ids:
                    subprocess.run([self.p["scancel"], *ids], env=self.env, timeout=30)
                    deadline = time.time() + 15
                    while time.time() < deadline and any(
                            j["job_state"] in ("RUNNING", "COMPLETING", "PENDING")
                            for j in self.squeue().values()):
                        time.sleep(0.2)
            except Exception as e:  # noqa: BLE001 - stopping goes on regardless
                print("while cancelling the cluster's jobs: %r" % e)
        for name in ("slurmd", "slurmctld", "munged"):
            pid = self.pids.get(name)
            if pid is None or not alive(pid):
                continue
            os.kill(pid, signal.SIGTERM)
            deadline = time.time() + 10
            while alive(pid) and time.time() < deadline:
                time.sleep(0.05)
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
            print("stopped %s (pid %d)" % (name, pid))


def daemon(data, cluster, *extra):
    return it.Daemon(data, "--slurm-conf", cluster.conf, "--slurm-poll-interval", "1",
                     "--jobs", "2", *extra)


def counting_squeue(tmp, real):
    """A squeue that counts its calls (one line each in the returned file), then runs the real one."""
    counter = os.path.join(tmp, "squeue-calls")
    wrapper = os.path.join(tmp, "squeue-counting")
    with open(wrapper, "w") as f:
        f.write("#!/bin/sh\necho \"$*\" >> '%s'\nexec '%s' \"$@\"\n" % (counter, real))
    os.chmod(wrapper, 0o755)
    return wrapper, counter


def count_lines(path):
    try:
        with open(path) as f:
            return sum(1 for _ in f)
    except FileNotFoundError:
        return 0


def contacts_of(d, job_id):
    status, _, body = d.request("GET", "/v1/jobs/%s/contacts?format=csv" % job_id)
    check(status == 200, "contacts of %s: %d" % (job_id, status))
    header, rows = read_contacts_csv(body.decode())
    cols = "i,j,fnx,fny,fnz,ftx,fty,ftz,cx,cy,cz,overlap".split(",")
    return numeric_rows(header, rows, cols)


def wait_progress(d, job_id, min_fraction, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        job = d.json("GET", "/v1/jobs/" + job_id)
        if job["state"] == "running" and job["progress"]["fraction"] >= min_fraction:
            return job
        check(job["state"] in ("queued", "running"), "job %s is %s" % (job_id, job["state"]))
        time.sleep(0.1)
    raise Failure("job %s not past fraction %.2f within %d s" % (job_id, min_fraction, timeout))


def log_text(d):
    with open(d.log_path) as f:
        return f.read()


def test(tmp, cluster):
    # -- 1. the same study on Slurm and locally: identical contacts ----------------------------
    t0 = time.time()
    wrapper, counter = counting_squeue(tmp, cluster.p["squeue"])
    ds = daemon(os.path.join(tmp, "slurm-data"), cluster, "--slurm-squeue", wrapper)
    study = {"name": "compare", "base": SMALL, "sweep": {"mu": [0.0, 0.5]}}
    try:
        _, on_slurm = submit(ds, dict(study, executor=SLURM))
        slurm_jobs = {}
        for j in on_slurm["jobs"]:
            done = wait_job(ds, j["id"], timeout=120)
            check(done["executor"] == "slurm" and done["slurm_job_id"], "not run by Slurm: %s"
                  % {k: done[k] for k in ("executor", "slurm_job_id", "worker_pid")})
            check(done["worker_pid"] is None, "a Slurm job has a local pid")
            check(done["executor_request"] == SLURM, "executor_request %s"
                  % done["executor_request"])
            slurm_jobs[j["id"]] = contacts_of(ds, j["id"])
        wall = time.time() - t0
        calls = count_lines(counter)
        print("slurm executor: %d jobs succeeded in %.1f s (Slurm jobs %s); squeue --json called "
              "%d times (poll interval 1 s)"
              % (len(slurm_jobs), wall,
                 [ds.json("GET", "/v1/jobs/" + i)["slurm_job_id"] for i in slurm_jobs], calls))
        check(1 <= calls <= wall / 1.0 + 2, "%d squeue calls in %.1f s with 2 jobs: not one per "
              "interval for all jobs" % (calls, wall))
        # a bad executor block is refused with the field named
        status, _, body = ds.request("POST", "/v1/studies",
                                     dict(study, executor={"kind": "slurm", "time_limit": "soon"}))
        check(status == 400 and json.loads(body)["error"]["field"] == "executor.time_limit",
              "bad time_limit: %d %s" % (status, body[:200]))

        # -- 2. cancel a running Slurm job ---------------------------------------------------
        _, c = submit(ds, {"name": "cancel", "base": dict(LONG, seed=13,
                                                          settle=dict(LONG["settle"], max_time=200)),
                           "executor": SLURM})
        jid = c["jobs"][0]["id"]
        job = wait_progress(ds, jid, 0.01)
        slurm_id = job["slurm_job_id"]
        check(cluster.squeue()[slurm_id]["job_state"] == "RUNNING", "Slurm job not RUNNING")
        t1 = time.time()
        ds.json("POST", "/v1/jobs/%s/cancel" % jid, expect=202)
        while True:
            state = ds.json("GET", "/v1/jobs/" + jid)["state"]
            listed = cluster.squeue().get(slurm_id)
            if state == "cancelled" and (listed is None or listed["job_state"] == "CANCELLED"):
                break
            check(time.time() - t1 < 15, "not cancelled within 15 s: %s, Slurm %s"
                  % (state, listed and listed["job_state"]))
            time.sleep(0.1)
        print("cancelled Slurm job %d at fraction %.2f in %.2f s (squeue: %s)"
              % (slurm_id, job["progress"]["fraction"], time.time() - t1,
                 listed["job_state"] if listed else "gone"))
        ds.json("POST", "/v1/jobs/%s/cancel" % jid, expect=409)
    finally:
        check(ds.stop() == 0, "slurm daemon exit code")

    t1 = time.time()
    dl = it.Daemon(os.path.join(tmp, "local-data"), "--jobs", "2")
    try:
        _, local = submit(dl, study)
        check(sorted(j["id"] for j in local["jobs"]) == sorted(slurm_jobs),
              "the executor changed the job ids")
        for j in local["jobs"]:
            done = wait_job(dl, j["id"], timeout=120)
            check(done["executor"] == "local" and done["slurm_job_id"] is None, "not local")
            a, b = contacts_of(dl, j["id"]), slurm_jobs[j["id"]]
            check(len(a) > 0 and a == b, "contacts of job %s differ between local (%d) and Slurm "
                  "(%d)" % (j["id"], len(a), len(b)))
            print("job %s: %d contacts, bitwise identical from the slurm and local executors"
                  % (j["id"], len(a)))
        print("local executor: %d jobs in %.1f s" % (len(local["jobs"]), time.time() - t1))
    finally:
        dl.stop()

    # -- 3. kill granulard mid-study; the Slurm jobs go on and are adopted ----------------------
    data = os.path.join(tmp, "restart-data")
    d1 = daemon(data, cluster)
    try:
        _, s = submit(d1, {"name": "restart", "base": LONG, "sweep": {"seed": [41, 42, 43]},
                           "executor": SLURM})
        ids = [j["id"] for j in s["jobs"]]
        wait_progress(d1, ids[0], 0.1)
        before = {i: d1.json("GET", "/v1/jobs/" + i) for i in ids}
    finally:
        d1.stop(signal.SIGKILL)
    slurm_ids = {i: j["slurm_job_id"] for i, j in before.items()}
    check(all(slurm_ids.values()), "not every job was submitted before the kill: %s" % slurm_ids)
    queue = cluster.squeue()
    states = {i: queue[slurm_ids[i]]["job_state"] for i in ids if slurm_ids[i] in queue}
    check(any(v == "RUNNING" for v in states.values()), "no Slurm job running after the kill: %s"
          % states)
    print("granulard SIGKILLed; its Slurm jobs go on: %s" % states)
    # as if it had died between sbatch and storing the Slurm job id: the comment tag must do
    untracked = next(i for i in ids if before[i]["state"] == "running")
    db = sqlite3.connect(os.path.join(data, "granular.sqlite"))
    with db:
        db.execute("UPDATE jobs SET slurm_job_id = NULL WHERE id = ?", (untracked,))
    db.close()

    d2 = daemon(data, cluster)
    try:
        deadline = time.time() + 20
        while time.time() < deadline and log_text(d2).count("adopted Slurm job") < len(
                [i for i in ids if before[i]["state"] == "running"]):
            time.sleep(0.1)
        adopted = log_text(d2).count("adopted Slurm job")
        check(adopted >= 1, "nothing adopted:\n" + log_text(d2))
        running = [i for i in ids if d2.json("GET", "/v1/jobs/" + i)["state"] == "running"]
        check(running, "no job running after the restart")
        step0 = d2.json("GET", "/v1/jobs/" + running[0])["progress"]["step"]
        deadline = time.time() + 30
        while time.time() < deadline:
            job = d2.json("GET", "/v1/jobs/" + running[0])
            if job["state"] != "running" or job["progress"]["step"] > step0:
                break
            time.sleep(0.2)
        print("restarted granulard adopted %d Slurm jobs (job %s by its comment tag alone) and "
              "follows their progress (job %s: step %d -> %d)"
              % (adopted, untracked, running[0], step0, job["progress"]["step"]))
        unfinished = []
        for i in ids:
            j = d2.json("GET", "/v1/jobs/" + i)
            check(j["slurm_job_id"] == slurm_ids[i], "job %s: Slurm job %s after the restart, %s "
                  "before (submitted twice?)" % (i, j["slurm_job_id"], slurm_ids[i]))
            if j["state"] != "succeeded":
                unfinished.append(i)
        check(unfinished, "every job ended while the second daemon ran: nothing is left to end "
              "while no daemon runs (make LONG longer)")
    finally:
        check(d2.stop() == 0, "SIGTERM exit code")   # graceful: Slurm jobs are left running

    # -- the jobs end while no daemon runs and Slurm forgets them: the job directory tells -------
    t2 = time.time()
    while any(v in cluster.squeue() for v in slurm_ids.values()):
        check(time.time() - t2 < 90, "Slurm still lists %s after 90 s" % slurm_ids)
        time.sleep(0.5)
    print("all Slurm jobs of the study ended and left squeue %.1f s after the daemon stopped"
          % (time.time() - t2))
    d3 = daemon(data, cluster)
    try:
        for i in ids:
            done = wait_job(d3, i, timeout=60)
            check(done["slurm_job_id"] == slurm_ids[i] and done["attempts"] == 0,
                  "job %s: Slurm job %s, attempts %d" % (i, done["slurm_job_id"], done["attempts"]))
            with open(os.path.join(data, "jobs", i, "status.json")) as f:
                status = json.load(f)
            check(status["state"] == "succeeded" and status["exit_code"] == 0,
                  "status.json %s" % status)
        # the jobs still running when the second daemon stopped (one may have ended between
        # its last answer and the stop, and was then ingested by it)
        forgotten = log_text(d3).count("no longer known to Slurm")
        check(1 <= forgotten <= len(unfinished), "expected %d jobs resolved from their "
              "directories, log says %d:\n%s" % (len(unfinished), forgotten, log_text(d3)))
        check(d3.json("GET", "/v1/studies/" + s["id"])["state"] == "succeeded", "study state")
        print("the next granulard found %d jobs forgotten by Slurm, read their status.json and "
              "ingested them; study succeeded" % forgotten)
    finally:
        d3.stop()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--granulard", required=True)
    parser.add_argument("--worker", required=True)
    parser.add_argument("--keep", action="store_true", help="keep the temporary directory")
    args = parser.parse_args()
    it.ARGS = args
    programs = {name: find_program(name) for name in list(PROGRAMS) + ["sinfo"]}
    missing = sorted(n for n, p in programs.items() if p is None)
    if missing:
        packages = sorted({PROGRAMS.get(n, "slurm-client") for n in missing})
        print("SKIPPED: the Slurm integration test needs %s (Debian packages slurm-wlm and munge:"
              " deploy/install-deps.sh installs them); not found: %s"
              % (", ".join(packages), ", ".join(missing)))
        return SKIP
    tmp = tempfile.mkdtemp(prefix="granular-it-slurm-")
    os.chmod(tmp, 0o755)
    t0 = time.time()
    cluster = Cluster(os.path.join(tmp, "cluster"), programs)
    ok = False
    try:
        os.makedirs(cluster.root)
        cluster.start()
        test(tmp, cluster)
        ok = True
    except (Failure, subprocess.SubprocessError, OSError) as e:
        print("FAILED: %s" % e)
        for dirpath, _, files in os.walk(tmp):
            for name in sorted(files):
                if name.endswith(".log") and not name.startswith("worker"):
                    path = os.path.join(dirpath, name)
                    with open(path, errors="replace") as f:
                        print("---- %s (tail)\n%s" % (path, f.read()[-3000:]))
        print("(data kept in %s)" % tmp)
    finally:
        cluster.stop()
    if not ok:
        return 1
    print("PASSED slurm in %.1f s" % (time.time() - t0))
    if not args.keep:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
