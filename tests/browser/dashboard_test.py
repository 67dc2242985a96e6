#!/usr/bin/env python3
"""The web dashboard in a real browser (headless Debian Chromium through Selenium).

Starts the real granulard on 127.0.0.1:0 with a temporary data directory (its dashboard files
found next to the binary, the default --web-root), submits real tiny studies and checks, in the
page: the studies table lists them; a study with a typo shows the API's field error; a running
job's progress advances without a reload; a finished job's plots load (naturalWidth > 0) and
its 3-D view draws (non-blank canvas pixels, decoded from a PNG screenshot); the SQL console
returns rows; the page of a 100-job study renders (its time printed); no request leaves for
another host; and with --token-file the page shows nothing until the token is entered. The
first daemon runs with its default token (DATA/token), entered in the page's token form as a
user would, and the page's own requests (same origin) pass the daemon's Origin check. Also
GET /v1/jobs/{id}/log over HTTP. Writes a screenshot of each page into --screenshots.

    dashboard_test.py --granulard PATH --worker PATH [--screenshots DIR]

Exit 77 (skipped) when selenium, chromium or chromedriver is missing.
"""

import argparse
import json
import os
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
import zlib
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import testing  # noqa: E402

try:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
except ImportError:  # pragma: no cover - exercised where the package is absent
    webdriver = None

TINY = {"scene": "periodic-flat", "n": 200, "box": [6, 6], "settle": {"max_time": 3}}
# small, but tall enough for a bulk region (phi, z, the P(f_n) fit): ~4e7 particle-steps
SMALL = {"scene": "periodic-rough", "n": 400, "box": [5, 5], "fill": 0.35, "settle": {"max_time": 10}}
# runs ~10 s without settling early, so that the page can watch its progress
RUNNING = {"scene": "periodic-flat", "n": 300, "box": [6, 6],
           "settle": {"max_time": 40, "ke_ratio": 1e-300, "max_displacement": 1e-300}}
TIMEOUT = 60.0


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


def wait_for(what, predicate, timeout=TIMEOUT, interval=0.2):
    """Polls predicate() until it returns a true value (returned) or the timeout passes."""
    deadline = time.monotonic() + timeout
    last_error = None
    while time.monotonic() < deadline:
        try:
            value = predicate()
            if value:
                return value
        except Exception as e:  # a stale element, a page in between: try again
            last_error = e
        time.sleep(interval)
    raise Failure("timed out waiting for %s%s" % (what, " (%r)" % last_error if last_error else ""))


class Daemon:
    """The real granulard on a free loopback port, stopped by its pid."""

    def __init__(self, granulard, worker, data_dir, *extra):
        self.log = open(data_dir + ".log", "w")
        self.proc = subprocess.Popen(
            [granulard, "--listen", "127.0.0.1:0", "--data-dir", data_dir, "--worker", worker,
             *extra], stdout=subprocess.PIPE, stderr=self.log, text=True)
        ready, _, _ = select.select([self.proc.stdout], [], [], 30)
        check(ready, "granulard printed nothing within 30 s")
        line = self.proc.stdout.readline().strip()
        check(line.startswith("listening on "), "unexpected first line %r" % line)
        self.base = "http://" + line[len("listening on "):]
        self.data_dir = data_dir
        try:  # the token the daemon created in DATA/token (none with --token-file)
            with open(os.path.join(data_dir, "token")) as f:
                self.token = f.readline().strip() or None
        except FileNotFoundError:
            self.token = None

    def request(self, method, path, body=None):
        headers = {"Content-Type": "application/json"}
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        data = json.dumps(body).encode() if body is not None else None
        req = urllib.request.Request(self.base + path, data=data, method=method, headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                return r.status, dict(r.headers), r.read()
        except urllib.error.HTTPError as e:
            return e.code, dict(e.headers), e.read()

    def json(self, method, path, body=None):
        status, _, data = self.request(method, path, body)
        check(200 <= status < 300, "%s %s: %d %s" % (method, path, status, data[:300]))
        return json.loads(data)

    def stop(self):
        testing.stop_process(self.proc, timeout=60)
        self.log.close()


def wait_state(daemon, job_id, states, timeout=120):
    return wait_for("job %s in %s" % (job_id, states),
                    lambda: daemon.json("GET", "/v1/jobs/" + job_id)["state"] in states, timeout)


def png_pixels(data):
    """Decodes an 8-bit RGB/RGBA, non-interlaced PNG (what Chromium writes): (w, h, rows)."""
    check(data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG")
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", chunk)
            check(depth == 8 and colour in (2, 6) and interlace == 0, "unsupported PNG")
            channels = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += chunk
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, previous = [], bytearray(stride)
    for y in range(height):
        start = y * (stride + 1)
        kind, line = raw[start], bytearray(raw[start + 1:start + 1 + stride])
        for x in range(stride):
            left = line[x - channels] if x >= channels else 0
            up = previous[x]
            corner = previous[x - channels] if x >= channels else 0
            if kind == 1:
                line[x] = (line[x] + left) & 255
            elif kind == 2:
                line[x] = (line[x] + up) & 255
            elif kind == 3:
                line[x] = (line[x] + (left + up) // 2) & 255
            elif kind == 4:
                p = left + up - corner
                pa, pb, pc = abs(p - left), abs(p - up), abs(p - corner)
                pred = left if pa <= pb and pa <= pc else (up if pb <= pc else corner)
                line[x] = (line[x] + pred) & 255
        rows.append([tuple(line[k:k + 3]) for k in range(0, stride, channels)])
        previous = line
    return width, height, rows


class Browser:
    def __init__(self, screenshots):
        options = webdriver.ChromeOptions()
        options.binary_location = shutil.which("chromium")
        for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                    "--window-size=1280,900", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                    "--disable-background-networking", "--disable-component-update",
                    "--no-first-run", "--disable-sync", "--disable-default-apps"):
            options.add_argument(arg)
        options.set_capability("goog:loggingPrefs", {"performance": "ALL", "browser": "ALL"})
        self.driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
        self.driver.set_page_load_timeout(30)
        self.screenshots = screenshots
        self.urls = set()

    def open(self, url):
        self.driver.get(url)

    def js(self, script, *args):
        return self.driver.execute_script(script, *args)

    def find(self, css):
        return self.driver.find_elements(By.CSS_SELECTOR, css)

    def texts(self, css):
        """The text of every element matching css, read at one moment (pages re-render)."""
        return self.js("return [...document.querySelectorAll(arguments[0])].map(e => e.innerText);", css)

    def page_state(self, route, key):
        """data-KEY of the page of ROUTE ('#/job/ID'), once it is the one shown; else None."""
        return self.js("const p = document.querySelector('.page'); "
                       "return p && p.dataset.route === arguments[0] ? p.dataset[arguments[1]] : null;",
                       route, key)

    def shot(self, name):
        path = os.path.join(self.screenshots, name + ".png")
        self.driver.save_screenshot(path)
        return path

    def collect_requests(self):
        """Every URL the page requested since the last call (Chrome's performance log)."""
        for entry in self.driver.get_log("performance"):
            message = json.loads(entry["message"])["message"]
            if message.get("method") == "Network.requestWillBeSent":
                self.urls.add(message["params"]["request"]["url"])
        return self.urls

    def errors(self):
        return [e for e in self.driver.get_log("browser") if e.get("level") == "SEVERE"]

    def quit(self):
        self.driver.quit()


def test_dashboard(args, tmp, browser, report):
    daemon = Daemon(args.granulard, args.worker, os.path.join(tmp, "data"), "--jobs", "2")
    try:
        small = daemon.json("POST", "/v1/studies", {
            "name": "browser-small", "base": SMALL, "sweep": {"mu": [0.1, 0.5], "seed": [1, 2]}})
        running = daemon.json("POST", "/v1/studies", {"name": "browser-running", "base": RUNNING})
        running_job = running["jobs"][0]["id"]
        base = daemon.base

        # the token form first: the token as a user reads it from DATA/token
        check(daemon.token, "no DATA/token")
        browser.open(base + "/")
        wait_for("the token form", lambda: browser.find("#login")[0].is_displayed())
        browser.find("#login-token")[0].send_keys(daemon.token)
        browser.find("#login-form button")[0].click()

        # the studies table lists both studies, newest first
        rows = wait_for("the studies table", lambda: (lambda r: r if len(r) >= 2 else None)(
            browser.texts("#studies-table tbody tr")))
        check("browser-running" in rows[0] and "browser-small" in rows[1],
              "studies not listed newest first: %r" % rows)

        # a running job's progress advances on the page without a reload
        wait_state(daemon, running_job, ("running",), 60)
        browser.open(base + "/#/job/" + running_job)
        browser.js("window.__notReloaded = true;")
        first = int(wait_for("the live step", lambda: (browser.find("#live")[0].get_attribute("data-step") or "0")
                             if browser.find("#live") else None))
        later = wait_for("the step to advance", lambda: int(browser.find("#live")[0].get_attribute("data-step"))
                         > first and int(browser.find("#live")[0].get_attribute("data-step")), 30)
        check(browser.js("return window.__notReloaded === true;"), "the page reloaded")
        check(browser.texts("#live-pss") != [""], "no particle-steps/s shown")
        report["progress"] = "step %d -> %d without a reload" % (first, later)
        browser.shot("job-running")

        # a study with a typo shows the API's field error next to the text
        browser.open(base + "/#/studies")
        area = wait_for("the submit form", lambda: browser.find("#study-spec"))[0]
        area.clear()
        area.send_keys(json.dumps({"name": "typo", "base": {"n": 200, "muu": 0.5}}))
        browser.find("#submit-study")[0].click()
        error = wait_for("the field error", lambda: browser.find("#submit-error"))[0]
        check("base.muu" in error.text and "unknown field" in error.text, "error shown: %r" % error.text)
        browser.shot("studies")

        # a finished job: its plots load and its 3-D view draws
        for job in small["jobs"]:
            wait_state(daemon, job["id"], ("succeeded",), 120)
        finished = small["jobs"][0]["id"]
        browser.open(base + "/#/job/" + finished)
        wait_for("the job page", lambda: browser.page_state("#/job/" + finished, "complete") == "true")
        plot_names = daemon.json("GET", "/v1/jobs/%s/plots" % finished)["plots"]
        check(len(plot_names) >= 5, "the job has few plots: %r" % plot_names)
        widths = wait_for("the plots to load", lambda: (lambda w: w if len(w) == len(plot_names) and all(w) else None)(
            browser.js("return [...document.querySelectorAll('#job-plots img')].map(i => i.complete ? i.naturalWidth : 0);")))
        check(all(w > 0 for w in widths), "a plot did not load: %r" % widths)
        canvas = wait_for("the 3-D canvas", lambda: browser.find("canvas#view3d"))[0]
        browser.js("arguments[0].scrollIntoView();", canvas)
        time.sleep(0.3)
        path = browser.shot("job-3d")
        with open(path, "rb") as f:
            width, height, pixels = png_pixels(f.read())
        rect = browser.js("const r = arguments[0].getBoundingClientRect(); return [r.left, r.top, r.width, r.height];", canvas)
        x0, y0 = int(rect[0]), int(rect[1])
        region = [pixels[y][x] for y in range(max(0, y0), min(height, y0 + int(rect[3])), 4)
                  for x in range(max(0, x0), min(width, x0 + int(rect[2])), 4)]
        background = max(set(region), key=region.count)
        drawn = sum(1 for p in region if max(abs(p[k] - background[k]) for k in range(3)) > 30)
        colours = len(set(region))
        check(drawn > 0.02 * len(region) and colours > 20,
              "the 3-D view looks blank: %d of %d sampled pixels differ from the background, %d colours"
              % (drawn, len(region), colours))
        report["3d"] = "%d of %d sampled canvas pixels drawn, %d colours" % (drawn, len(region), colours)
        info = browser.find("#view-info")[0].text
        browser.find("#view-slice")[0].click()
        sliced = wait_for("the slab", lambda: browser.find("#view-info")[0].text != info and browser.find("#view-info")[0].text)
        check(int(sliced.split()[0]) < int(info.split()[0]), "the slab kept every particle: %r, %r" % (info, sliced))
        browser.find("#view-see-through")[0].click()
        time.sleep(0.3)
        browser.shot("job-3d-network")
        check(len(browser.find("#downloads a")) == 8, "downloads missing")
        warnings = daemon.json("GET", "/v1/jobs/%s/results" % finished)["warnings"]
        check(warnings and browser.texts("#warnings li") == warnings,
              "the job's warnings %r are not listed: %r" % (warnings, browser.texts("#warnings li")))
        record = daemon.json("GET", "/v1/jobs/" + finished)
        provenance = browser.texts("#provenance")[0]
        check(record["hash"] in provenance and "local" in provenance and '"mu"' in provenance,
              "the provenance lacks the hash, executor or spec")
        neighbours = browser.find("#neighbours li")
        check(len(neighbours) == 2, "expected 2 neighbours (mu and seed), got %d" % len(neighbours))
        browser.js("window.scrollTo(0, 0);")
        browser.shot("job")

        # the study: one row per job, its plot, the scatter
        browser.open(base + "/#/study/" + small["id"])
        wait_for("the study page", lambda: browser.page_state("#/study/" + small["id"], "complete") == "true")
        check(len(browser.find("#params-table tbody tr")) == 4, "the parameter table has not 4 rows")
        header = browser.texts("#params-table thead th")
        check(header[:2] == ["mu", "seed"], "swept columns: %r" % header)
        study_widths = wait_for("the study plot", lambda: browser.js(
            "const i = [...document.querySelectorAll('#study-plots img')]; return i.length && i.every(x => x.complete && x.naturalWidth > 0) ? i.map(x => x.naturalWidth) : null;"))
        check(len(browser.find("#scatter circle")) == 4, "the scatter has not 4 points")
        browser.js("const s = document.getElementById('scatter-y'); s.value = 'wall_s';"
                   "s.dispatchEvent(new Event('change'));")
        check(len(browser.find("#scatter circle")) == 4, "the scatter of wall_s has not 4 points")
        browser.shot("study")
        report["study_plots"] = len(study_widths)

        # the SQL console returns rows
        browser.open(base + "/#/sql")
        wait_for("the console", lambda: browser.find("#sql-run"))[0].click()
        sql_rows = wait_for("query rows", lambda: browser.find("#sql-table tbody tr"))
        check(len(sql_rows) >= 1, "no rows")
        check("rows" in browser.find("#sql-status")[0].text, "no status")
        browser.shot("sql")

        # GET /v1/jobs/{id}/log: the worker's log, its last MiB
        log_path = os.path.join(daemon.data_dir, "jobs", finished, "worker.log")
        check(os.path.isfile(log_path), "the local executor wrote no worker.log")
        with open(log_path, "a") as f:
            f.write("x" * (1 << 20) + "\nlast line of the log\n")
        status, headers, body = daemon.request("GET", "/v1/jobs/%s/log" % finished)
        check(status == 200 and headers.get("Content-Type", "").startswith("text/plain"), "log: %d" % status)
        check(len(body) == 1 << 20 and body.endswith(b"last line of the log\n")
              and headers.get("X-Log-Truncated") == "true", "the log is not its last MiB")
        status, headers, body = daemon.request("GET", "/v1/jobs/%s/log" % ("0" * 16))
        check(status == 404 and json.loads(body)["error"]["code"] == "not_found", "log of no job: %d" % status)
        os.remove(log_path)
        status, _, body = daemon.request("GET", "/v1/jobs/%s/log" % finished)
        check(status == 404 and "no worker log" in json.loads(body)["error"]["message"], "no log: %d" % status)

        # the page of a study with 100 jobs: time to the rendered table
        big = daemon.json("POST", "/v1/studies", {"name": "browser-100", "base": TINY,
                                                  "sweep": {"seed": list(range(1, 101))}})
        def page_times(count=5):
            times = []
            for _ in range(count):
                browser.open("about:blank")
                browser.open(base + "/#/study/" + big["id"])
                rendered = wait_for("the 100-job table",
                                    lambda: browser.page_state("#/study/" + big["id"], "rendered"))
                check(len(browser.find("#params-table tbody tr")) == 100, "not 100 rows")
                times.append(round(float(rendered)))
            return times
        report["page_100_ms_while_2_workers_run"] = page_times()
        report["load_average"] = os.getloadavg()[0]
        browser.open(base + "/#/studies")
        listed = wait_for("the studies list", lambda: browser.page_state("#/studies", "rendered"))
        report["studies_list_ms_while_2_workers_run"] = round(float(listed))
        browser.open(base + "/#/study/" + big["id"])
        wait_for("the table", lambda: len(browser.find("#params-table tbody tr")) == 100)
        browser.shot("study-100")
        # the same with the daemon idle: what the page itself costs
        for job in big["jobs"]:
            daemon.request("POST", "/v1/jobs/%s/cancel" % job["id"])
        wait_for("no running worker", lambda: daemon.json("GET", "/healthz")["workers_running"] == 0)
        idle = page_times()
        report["page_100_ms_idle"] = idle
        report["page_100_ms_idle_median"] = sorted(idle)[len(idle) // 2]
        browser.open("about:blank")
        browser.open(base + "/#/studies")
        report["studies_list_ms_idle"] = round(float(wait_for(
            "the studies list", lambda: browser.page_state("#/studies", "rendered"))))

        # nothing but the daemon was asked for anything
        urls = browser.collect_requests()
        resources = browser.js("return performance.getEntriesByType('resource').map(e => e.name);")
        foreign = [u for u in list(urls) + resources
                   if not (u.startswith(base + "/") or u.startswith(("blob:", "data:", "about:")))]
        check(not foreign, "requests to other hosts: %r" % foreign[:5])
        check(len(urls) > 20, "the performance log saw only %d requests" % len(urls))
        report["requests"] = "%d requests, all to %s" % (len(urls), base)
        # the API's 4xx answers the page expects (the typo's 400) are logged too: not errors
        severe = [e["message"] for e in browser.errors()
                  if "Failed to load resource: the server responded with a status of 4" not in e["message"]]
        check(not severe, "console errors: %r" % severe[:5])
    finally:
        daemon.stop()


def test_token(args, tmp, browser, report):
    token_file = os.path.join(tmp, "token")
    with open(token_file, "w") as f:
        f.write("s3cret-token\n")
    daemon = Daemon(args.granulard, args.worker, os.path.join(tmp, "data-token"), "--token-file", token_file)
    try:
        daemon.token = "s3cret-token"
        daemon.json("POST", "/v1/studies", {"name": "secret-study", "base": TINY})
        browser.open(daemon.base + "/")
        wait_for("the token form", lambda: browser.find("#login")[0].is_displayed())
        time.sleep(0.5)
        body = browser.find("body")[0].text
        check("secret-study" not in body and not browser.find("#studies-table"), "data shown without the token")
        browser.shot("token")
        browser.find("#login-token")[0].send_keys("wrong")
        browser.find("#login-form button")[0].click()
        wait_for("the refusal", lambda: "refused" in browser.find("#login-error")[0].text)
        check(not browser.find("#studies-table"), "data shown with a wrong token")
        browser.find("#login-token")[0].send_keys("s3cret-token")
        browser.find("#login-form button")[0].click()
        rows = wait_for("the studies with the token", lambda: browser.texts("#studies-table tbody tr"))
        check("secret-study" in rows[0], "the study is not listed")
        check(browser.js("return sessionStorage.getItem('granular.token');") == "s3cret-token", "token not kept")
        browser.open(daemon.base + "/#/sql")  # a new page load in the tab: no second prompt
        wait_for("the console without a prompt", lambda: browser.find("#sql-run"))
        check(not browser.find("#login")[0].is_displayed(), "asked twice")
        report["token"] = "refused without and with a wrong token; shown with it"
    finally:
        daemon.stop()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--granulard", required=True)
    parser.add_argument("--worker", required=True)
    parser.add_argument("--screenshots", default=None)
    args = parser.parse_args()
    if webdriver is None or not shutil.which("chromium") or not shutil.which("chromedriver"):
        print("skipped: needs python3-selenium, chromium and chromium-driver")
        return 77
    tmp = tempfile.mkdtemp(prefix="granular-browser-")
    screenshots = args.screenshots or os.path.join(tmp, "screenshots")
    os.makedirs(screenshots, exist_ok=True)
    report = {}
    browser = Browser(screenshots)
    try:
        test_dashboard(args, tmp, browser, report)
        test_token(args, tmp, browser, report)
    except Failure as e:
        print("FAIL:", e)
        print("screenshots in", screenshots)
        return 1
    except Exception as e:  # a WebDriver error: the test failed, say where
        import traceback
        traceback.print_exc(limit=4)
        print("FAIL: %s: %s" % (type(e).__name__, str(e).splitlines()[0] if str(e) else ""))
        return 1
    finally:
        browser.quit()
        if args.screenshots:
            shutil.rmtree(tmp, ignore_errors=True)
    for key, value in report.items():
        print("%s: %s" % (key, value))
    print("screenshots in", screenshots)
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
