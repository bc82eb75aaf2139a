"""Fixtures of the farm's integration tests: real footfall-broker and
footfall-worker processes on loopback, on free ports, each test's own, and
cleaned up whatever happens (their data directories in
pytest's tmp_path). Every process is stopped at teardown with SIGTERM and
judged (tests/lib/processes.py): it must exit 0, or by the signal the test
sent it, and leave no sanitizer report.

Every wait has a deadline: `until (condition, seconds)` polls and fails the
test with what it was waiting for. Nothing sleeps and hopes.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import msgpack
import pytest
import zmq

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "lib"))
from farmproc import free_port, until  # noqa: E402,F401  (the tests import them from here)
from processes import Processes  # noqa: E402
BUILD = Path(os.environ.get("FF_BUILD_DIR", REPO / "build"))
BIN = Path(os.environ.get("FF_FARM_BIN", BUILD / "bin"))
FOOTFALL = BIN / "footfall"
BROKER = BIN / "footfall-broker"
WORKER = BIN / "footfall-worker"


def run(args, input=None, timeout=120, check=True):
    result = subprocess.run([str(FOOTFALL)] + [str(a) for a in args], input=input,
                            capture_output=True, timeout=timeout)
    if check:
        assert result.returncode == 0, (args, result.returncode, result.stderr.decode())
    return result


class Farm:
    """A broker and its workers, as processes."""

    def __init__(self, directory):
        self.directory = Path(directory)
        self.port = free_port()
        self.endpoint = f"tcp://127.0.0.1:{self.port}"
        self.data = self.directory / "store"
        self.broker = None
        self.workers = []
        self.processes = Processes(self.directory)

    def _spawn(self, program, args, name):
        return self.processes.spawn([program, *args], name)

    def start_broker(self, *extra):
        self.broker = self._spawn(BROKER, ["--bind", self.endpoint, "--data", self.data,
                                           "--heartbeat", 250, "--liveness", 4, *extra], "broker")
        until(lambda: self.status(timeout=0.5) is not None, 20, "the broker to answer")
        return self.broker

    def start_worker(self, threads=1, *extra):
        worker = self._spawn(WORKER, ["--connect", self.endpoint, "--threads", threads,
                                      "--heartbeat", 250, "--liveness", 4, *extra],
                             f"worker{len(self.workers)}")
        self.workers.append(worker)
        return worker

    def status(self, timeout=2.0):
        result = subprocess.run([str(FOOTFALL), "status", "--server", self.endpoint, "--json",
                                 "--timeout", str(timeout), "--retries", "0"],
                                capture_output=True, timeout=30)
        if result.returncode != 0:
            return None
        return json.loads(result.stdout)

    def wait_for_workers(self, connections, seconds=20):
        def ready():
            s = self.status()
            return s and sum(w["connections"] for w in s["workers"]) >= connections
        until(ready, seconds, f"{connections} worker connections")

    def stop(self):
        """SIGTERM to every process still running, then judge each (raises)."""
        self.processes.stop()

    def log(self, name):
        return (self.directory / f"{name}.log").read_text(errors="replace")


@pytest.fixture
def farm(tmp_path):
    if not (BROKER.is_file() and WORKER.is_file()):
        pytest.fail(f"{BROKER} and {WORKER} must be built (make)")
    f = Farm(tmp_path)
    yield f
    f.stop()


@pytest.fixture(scope="session")
def terrains(tmp_path_factory):
    """A few generated terrains, shared by the session."""
    directory = tmp_path_factory.mktemp("terrains")
    made = {}
    for name, args in {"hills": ["hills", "--size", 20, "--separation", 0.05],
                       "plane": ["plane", "--size", 12, "--separation", 0.05],
                       "small": ["plane", "--size", 4, "--separation", 0.1]}.items():
        path = directory / f"{name}.ffb"
        run(["terrain", "gen", *args, "-o", path])
        made[name] = path
    return made


class Client:
    """A raw MDP/0.2 client: a DEALER, requests pipelined, FINALs by job."""

    def __init__(self, endpoint):
        self.socket = zmq.Context.instance().socket(zmq.DEALER)
        self.socket.linger = 0
        self.socket.connect(endpoint)

    def send(self, service, body):
        self.socket.send_multipart([b"MDPC02", b"\x01", service.encode(), body])

    def final(self, timeout_s=10.0):
        """The next FINAL's body, decoded; None when none came in time."""
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not self.socket.poll(int(left * 1000) + 1):
                return None
            frames = self.socket.recv_multipart()
            assert frames[0] == b"MDPC02" and len(frames) == 4, frames[:3]
            if frames[1] == b"\x03":
                return msgpack.unpackb(frames[3])

    def ask(self, service, body, timeout_s=10.0):
        """Send body (a dict, packed here) and wait for its FINAL."""
        self.send(service, msgpack.packb(body))
        return self.final(timeout_s)

    def close(self):
        self.socket.close()


@pytest.fixture
def clients():
    made = []

    def new(endpoint):
        c = Client(endpoint)
        made.append(c)
        return c
    yield new
    for c in made:
        c.close()
