"""A client of granulard's HTTP API: standard library (urllib) and NumPy only."""

import csv
import io
import json
import os
import sys
import time
import urllib.error
import urllib.parse
import urllib.request

import numpy as np

from .errors import ConnectionFailed, JobFailed, error_for

DEFAULT_URL = "http://127.0.0.1:8470"
#: granulard's default --data-dir (relative to the working directory, as the daemon's is).
DEFAULT_DATA_DIR = "granular-data"

#: The contacts table: column name and NumPy type (j is -1 for a wall contact).
CONTACT_DTYPE = np.dtype(
    [("i", "i8"), ("j", "i8"), ("kind", "U2")]
    + [(name, "f8") for name in ("fnx", "fny", "fnz", "ftx", "fty", "ftz", "cx", "cy", "cz",
                                 "overlap", "nx", "ny", "nz")]
    + [("wall", "U16")])

#: The particles table.
PARTICLE_DTYPE = np.dtype(
    [("id", "i8")]
    + [(name, "f8") for name in ("x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "radius")]
    + [("frozen", "?")])

PENDING = ("queued", "running")


def _table(text, dtype):
    """CSV text (with its header) as a structured array, or a DataFrame when pandas is there."""
    reader = csv.reader(io.StringIO(text))
    header = next(reader, [])
    if header != list(dtype.names):
        raise ValueError(f"unexpected columns {header}, expected {list(dtype.names)}")
    rows = []
    for row in reader:
        values = []
        for value, name in zip(row, dtype.names):
            kind = dtype[name].kind
            if kind == "i":
                values.append(int(value) if value != "" else -1)
            elif kind == "f":
                values.append(float(value))
            elif kind == "b":
                values.append(value == "1")
            else:
                values.append(value)
        rows.append(tuple(values))
    array = np.array(rows, dtype=dtype)
    try:
        import pandas
    except ImportError:
        return array
    return pandas.DataFrame(array)


def _first_line(path):
    with open(path) as f:
        token = f.readline().strip()
    if not token:
        raise ValueError(f"the token file {path} is empty")
    return token


def find_token(token=None, token_file=None, data_dir=None):
    """The bearer token, from the first of: ``token``; the first line of ``token_file``; env
    GRANCTL_TOKEN; DATA/token where DATA is ``data_dir``, else env GRANULAR_DATA_DIR, else
    granulard's default (granular-data). None when none of them gives one (a daemon started
    with --no-auth)."""
    if token:
        return token
    if token_file:
        return _first_line(token_file)
    if os.environ.get("GRANCTL_TOKEN"):
        return os.environ["GRANCTL_TOKEN"]
    data_dir = data_dir or os.environ.get("GRANULAR_DATA_DIR") or DEFAULT_DATA_DIR
    path = os.path.join(data_dir, "token")
    return _first_line(path) if os.path.exists(path) else None


class Client:
    """A connection to one granulard: ``Client("http://127.0.0.1:8470")``. The token is
    ``token``, else the first line of ``token_file``, else env GRANCTL_TOKEN, else the daemon's
    DATA/token (``data_dir``, else env GRANULAR_DATA_DIR, else granular-data): find_token."""

    def __init__(self, url=None, token=None, timeout=120.0, token_file=None, data_dir=None):
        self.url = (url or os.environ.get("GRANCTL_SERVER") or DEFAULT_URL).rstrip("/")
        if "://" not in self.url:
            self.url = "http://" + self.url
        self.token = find_token(token, token_file, data_dir)
        self.timeout = timeout

    # ---- HTTP

    def request(self, method, path, body=None, params=None):
        """One request; returns the body's bytes, raises the typed error of any non-2xx."""
        url = self.url + path
        given = {k: v for k, v in (params or {}).items() if v is not None}
        if given:
            url += "?" + urllib.parse.urlencode(given)
        data = None
        request = urllib.request.Request(url, method=method)
        if body is not None:
            data = body if isinstance(body, bytes) else json.dumps(body).encode()
            request.add_header("Content-Type", "application/json")
        if self.token:
            request.add_header("Authorization", "Bearer " + self.token)
        try:
            with urllib.request.urlopen(request, data=data, timeout=self.timeout) as response:
                return response.read()
        except urllib.error.HTTPError as error:
            raise error_for(error.code, error.read()) from None
        except (urllib.error.URLError, OSError) as error:
            reason = getattr(error, "reason", error)
            raise ConnectionFailed(f"cannot reach {self.url}: {reason} (is granulard running?)")

    def get_json(self, path, params=None):
        """GET a JSON body."""
        return json.loads(self.request("GET", path, params=params))

    # ---- the API

    def health(self):
        """GET /healthz: status and versions (needs no token)."""
        return self.get_json("/healthz")

    def submit(self, spec, dry_run=False):
        """Submits a study spec (a dict, or the path of a JSON file) and returns its Study.
        ``dry_run=True`` validates it and returns the plan (a dict) without queueing."""
        if isinstance(spec, (str, os.PathLike)):
            with open(spec, "rb") as f:
                body = f.read()
        else:
            body = json.dumps(spec).encode()
        params = {"dry_run": 1} if dry_run else None
        answer = json.loads(self.request("POST", "/v1/studies", body, params))
        return answer if dry_run else Study(self, answer)

    def study(self, study_id):
        """The study with this id."""
        return Study(self, self.get_json(f"/v1/studies/{_segment(study_id)}"))

    def job(self, job_id):
        """The job with this id."""
        return Job(self, self.get_json(f"/v1/jobs/{_segment(job_id)}"))

    def studies(self, limit=None):
        """The studies, newest first."""
        listed = self.get_json("/v1/studies", {"limit": limit})["studies"]
        return [Study(self, s) for s in listed]

    def jobs(self, state=None, study=None, limit=None):
        """The jobs, newest first; ``state`` and ``study`` filter them."""
        listed = self.get_json("/v1/jobs", {"state": state, "study": study, "limit": limit})
        return [Job(self, j) for j in listed["jobs"]]

    def query(self, sql):
        """A read-only SQL query on the store: a list of rows, each a dict column -> value."""
        answer = self.get_json("/v1/query", {"sql": sql})
        columns = answer["columns"]
        return [dict(zip(columns, row)) if isinstance(row, list) else row
                for row in answer["rows"]]


def _segment(text):
    return urllib.parse.quote(str(text), safe="")


class _Resource:
    """A job or a study: its last seen JSON in ``data``."""

    _path = ""

    def __init__(self, client, data):
        self.client = client
        self.data = data

    @property
    def id(self):
        """The full id."""
        return self.data["id"]

    @property
    def state(self):
        """queued, running, succeeded, failed or cancelled (as last seen; see refresh)."""
        return self.data["state"]

    def refresh(self):
        """Reads the current state from the server; returns self."""
        self.data = self.client.get_json(f"{self._path}/{_segment(self.id)}")
        return self

    def plot(self, name):
        """An SVG plot (its text) by name, e.g. "pfn" or "pfn_small_force"."""
        return self.client.request("GET", f"{self._path}/{_segment(self.id)}/plots/"
                                          f"{_segment(name)}.svg").decode()

    def plots(self):
        """The names of the plots there are."""
        return self.client.get_json(f"{self._path}/{_segment(self.id)}/plots")["plots"]

    def __repr__(self):
        return f"<{type(self).__name__} {self.id} {self.data.get('state', '?')}>"


class Job(_Resource):
    """One packing job."""

    _path = "/v1/jobs"

    @property
    def params(self):
        """The job's full parameters."""
        return self.data.get("params") or {}

    def results(self):
        """The job's results: packing, run and statistics blocks (a dict)."""
        return self.client.get_json(f"/v1/jobs/{_segment(self.id)}/results")

    def contacts(self):
        """The contacts: a NumPy structured array (CONTACT_DTYPE), or a DataFrame with pandas."""
        text = self.client.request("GET", f"/v1/jobs/{_segment(self.id)}/contacts",
                                   params={"format": "csv"}).decode()
        return _table(text, CONTACT_DTYPE)

    def particles(self):
        """The particles: a NumPy structured array (PARTICLE_DTYPE), or a DataFrame."""
        text = self.client.request("GET", f"/v1/jobs/{_segment(self.id)}/particles",
                                   params={"format": "csv"}).decode()
        return _table(text, PARTICLE_DTYPE)

    def log(self):
        """The worker's log (its stderr) as text."""
        return self.client.request("GET", f"/v1/jobs/{_segment(self.id)}/log").decode()

    def cancel(self):
        """Cancels the job (Conflict once it has ended)."""
        self.data = json.loads(self.client.request("POST", f"/v1/jobs/{_segment(self.id)}/cancel",
                                                   b"{}"))
        return self

    def wait(self, progress=True, interval=1.0, timeout=None):
        """Waits until the job has ended; raises JobFailed unless it succeeded."""
        _wait(self, lambda: [self.refresh().data], progress, interval, timeout)
        return self


class Study(_Resource):
    """A study: a sweep of jobs."""

    _path = "/v1/studies"

    @property
    def name(self):
        return self.data.get("name", "")

    def jobs(self):
        """The study's jobs, in sweep order."""
        by_id = {j["id"]: j for j in self.client.get_json(
            "/v1/jobs", {"study": self.id, "limit": 10000})["jobs"]}
        members = self.client.get_json(f"/v1/studies/{_segment(self.id)}")["jobs"]
        return [Job(self.client, dict(by_id.get(m["id"], m), sweep=m.get("sweep")))
                for m in members]

    def results(self):
        """The study's results aggregated over seeds (a dict with "groups")."""
        return self.client.get_json(f"/v1/studies/{_segment(self.id)}/results")

    def delete(self):
        """Deletes the study and those of its jobs no other study uses."""
        return json.loads(self.client.request("DELETE", f"/v1/studies/{_segment(self.id)}"))

    def wait(self, progress=True, interval=1.0, timeout=None):
        """Waits until every job has ended, with a text progress bar on a terminal's stderr;
        raises JobFailed if any failed or was cancelled. Returns self."""
        _wait(self, lambda: [j.data for j in self.jobs()], progress, interval, timeout)
        self.refresh()
        return self


def _wait(resource, poll, progress, interval, timeout):
    """Polls until no job is pending; draws a bar on stderr when it is a terminal."""
    bar = progress and sys.stderr.isatty()
    deadline = None if timeout is None else time.monotonic() + timeout
    while True:
        jobs = poll()
        pending = [j for j in jobs if j["state"] in PENDING]
        if bar:
            fractions = [1.0 if j["state"] not in PENDING else
                         float((j.get("progress") or {}).get("fraction", 0.0))
                         if isinstance(j.get("progress"), dict) else float(j.get("progress") or 0)
                         for j in jobs]
            done = sum(fractions) / max(len(fractions), 1)
            width = 30
            filled = int(done * width)
            sys.stderr.write(f"\r{resource.id} [{'#' * filled}{'.' * (width - filled)}] "
                             f"{100 * done:5.1f}%  {len(jobs) - len(pending)}/{len(jobs)} done")
            sys.stderr.flush()
        if not pending:
            break
        if deadline is not None and time.monotonic() > deadline:
            raise TimeoutError(f"{resource.id}: {len(pending)} jobs still pending")
        time.sleep(interval)
    if bar:
        sys.stderr.write("\n")
    bad = [j for j in jobs if j["state"] != "succeeded"]
    if bad:
        first = bad[0]
        error = first.get("error") or {}
        detail = error.get("message", "") if isinstance(error, dict) else str(error)
        raise JobFailed(f"{len(bad)} of {len(jobs)} jobs did not succeed (job {first['id']} "
                        f"{first['state']}{': ' + detail.strip().splitlines()[-1] if detail.strip() else ''})",
                        code=first["state"])
