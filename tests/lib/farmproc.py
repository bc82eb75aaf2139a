"""What the client suites' tests share: free loopback ports, waits with
deadlines, and a small real farm (one footfall-broker and one
footfall-worker as processes) to walk on.

Imported by tests/python, tests/mel and tests/blender (each puts tests/lib
on sys.path). tests/farm keeps its own richer Farm: it kills, stops and
restarts processes mid-test.
"""

import json
import socket
import subprocess
import time
from pathlib import Path

import pytest

from processes import Processes


def free_port():
    """A TCP port on 127.0.0.1 that nothing listens on just now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def until(condition, seconds, what):
    """Poll condition() until it is true and return its value; fail the test
    naming `what` after `seconds`. Nothing sleeps and hopes."""
    deadline = time.monotonic() + seconds
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {seconds} s waiting for {what}")
        time.sleep(0.05)


class SmallFarm:
    """A broker and one worker on a free loopback port, with fast
    heartbeats (250 ms, liveness 4) so a test sees a lost peer quickly.

    bin_dir holds footfall-broker and footfall-worker; footfall is the
    command that asks the broker for its status. Each process logs to
    NAME.log in directory; stop() stops every one with SIGTERM and judges
    how it ended (processes.py), raising when one ended badly."""

    def __init__(self, directory, bin_dir, footfall):
        self.directory = Path(directory)
        self.bin_dir = Path(bin_dir)
        self.footfall = Path(footfall)
        self.endpoint = f"tcp://127.0.0.1:{free_port()}"
        self.processes = Processes(self.directory)

    def spawn(self, program, args, name):
        return self.processes.spawn([self.bin_dir / program, *args], name)

    def status(self):
        """footfall status --json as a dict, or None while the broker does not answer."""
        result = subprocess.run([str(self.footfall), "status", "--server", self.endpoint,
                                 "--json", "--timeout", "0.5", "--retries", "0"],
                                capture_output=True, timeout=30)
        return json.loads(result.stdout) if result.returncode == 0 else None

    def start(self):
        for program in ("footfall-broker", "footfall-worker"):
            if not (self.bin_dir / program).is_file():
                pytest.fail(f"{self.bin_dir / program} must be built (make)")
        self.spawn("footfall-broker", ["--bind", self.endpoint, "--data",
                                       self.directory / "store", "--heartbeat", 250,
                                       "--liveness", 4], "broker")
        until(lambda: self.status() is not None, 20, "the broker to answer")
        self.spawn("footfall-worker", ["--connect", self.endpoint, "--threads", 1,
                                       "--heartbeat", 250, "--liveness", 4], "worker")

        def ready():
            status = self.status()
            return status and sum(w["connections"] for w in status["workers"]) >= 1
        until(ready, 20, "the worker to connect")
        return self

    def stop(self):
        self.processes.stop()
