"""What the Python test rigs of granular share: a temporary directory per test, a file written
into one, and stopping a process the test started. Standard library only; a test file adds
tests/ to sys.path and imports it."""

import os
import shutil
import signal
import subprocess
import tempfile
import unittest


def temporary_directory(test, prefix):
    """A new directory, removed when `test` (a unittest.TestCase) ends."""
    root = tempfile.mkdtemp(prefix=prefix)
    test.addCleanup(shutil.rmtree, root, True)
    return root


def file_in_temporary_directory(test, prefix, name, text):
    """A file NAME holding TEXT in a new directory removed when `test` ends; its path."""
    path = os.path.join(temporary_directory(test, prefix), name)
    with open(path, "w") as f:
        f.write(text)
    return path


def stop_process(proc, timeout=30):
    """SIGTERM, then SIGKILL after `timeout` seconds; waits for the process either way."""
    if proc.poll() is not None:
        return proc.returncode
    os.kill(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    return proc.returncode


class TemporaryDirectoryTest(unittest.TestCase):
    """A TestCase with a fresh directory `self.dir` per test, named after PREFIX."""

    PREFIX = "granular-test-"

    def setUp(self):
        self.dir = temporary_directory(self, self.PREFIX)
