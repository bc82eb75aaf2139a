"""The hostile-input suite's fixtures: a real footfall-broker and
footfall-worker on loopback, a bystander client that keeps walking all the
while (every walk must equal the in-process bytes), the broker's log read as
it grows, and a fake broker (a ROUTER) that a second footfall-worker connects
to, so that bad jobs can be sent at a worker too.

Every wait has a deadline; every process is stopped at teardown with
SIGTERM and judged (tests/lib/processes.py), also on failure. The binaries come from FF_FARM_BIN (footfall-broker,
footfall-worker; default build/bin) and FOOTFALL_BIN (the footfall command;
default build/bin/footfall). Under ASan a memory error aborts the process,
and the survival checks fail.
"""

import collections
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import msgpack
import pytest
import zmq

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "clients" / "python"))
sys.path.insert(0, str(REPO / "tests" / "lib"))
from farmproc import free_port, until  # noqa: E402  (shared with the other suites)
import processes  # noqa: E402

BIN = Path(os.environ.get("FF_FARM_BIN", REPO / "build" / "bin"))
FOOTFALL = Path(os.environ.get("FOOTFALL_BIN", REPO / "build" / "bin" / "footfall"))
BROKER = BIN / "footfall-broker"
WORKER = BIN / "footfall-worker"
SCALE = os.environ.get("FF_RELIABILITY_SCALE", "short")

# The broker's frame limit for this suite: small, so that an oversized frame
# is cheap to send, and above the protocol's 1 MiB rig limit, so that the rig
# limit is reachable with a frame the broker accepts. --max-chunk must be
# 4 KiB below it.
MAX_MESSAGE = 2 << 20
MAX_CHUNK = 1 << 20
HEARTBEAT_MS = 250
LIVENESS = 8


def footfall(args, input=None, timeout=60):
    result = subprocess.run([str(FOOTFALL)] + [str(a) for a in args], input=input,
                            capture_output=True, timeout=timeout)
    assert result.returncode == 0, (args, result.returncode, result.stderr.decode())
    return result.stdout


class Log:
    """A process's log file, read as it grows."""

    def __init__(self, path):
        self.path = Path(path)

    def text(self):
        return self.path.read_text(errors="replace") if self.path.exists() else ""

    def wait(self, needle, seconds, start=0):
        """The first line from byte `start` on holding `needle`; fails after `seconds`."""
        def found():
            text = self.text()[start:]
            for line in text.splitlines():
                if needle in line:
                    return line
            return None
        return until(found, seconds, f"a log line holding {needle!r} in {self.path.name}")

    def size(self):
        return len(self.text())


class Processes(processes.Processes):
    """Every process the suite starts, stopped with SIGTERM at teardown and
    judged (tests/lib/processes.py); spawn also hands back its Log."""

    def spawn(self, program, args, name):
        process = super().spawn([program, *args], name)
        return process, Log(process.log_path)


class Bystander(threading.Thread):
    """A Python footfall.Client that walks again and again, every walk checked
    against the in-process bytes. Counts walks and failures (with why)."""

    def __init__(self, endpoint, terrain, expected):
        super().__init__(daemon=True)
        self.endpoint = endpoint
        self.terrain = terrain
        self.expected = expected  # [(params, bytes)]
        self.walks = 0
        self.failures = []
        self.halt = threading.Event()
        self.lock = threading.Lock()

    def run(self):
        from footfall import Client
        with Client(self.endpoint, timeout=10.0, retries=2, client="bystander") as client:
            i = 0
            while not self.halt.is_set() and i < 100000:
                params, want = self.expected[i % len(self.expected)]
                i += 1
                try:
                    got, _ = client.walk_output(str(self.terrain), "biped", "csv", **params)
                    ok = got == want
                    why = None if ok else f"walk {params}: output differs from in-process"
                except Exception as e:  # every failure is counted, whatever it is
                    ok, why = False, f"walk {params}: {type(e).__name__}: {e}"
                with self.lock:
                    if ok:
                        self.walks += 1
                    else:
                        self.failures.append(why)
                # paced (at most ~50 walks a second): steady traffic all
                # through the corpus without taking the machine's cores
                self.halt.wait(0.02)

    def count(self):
        with self.lock:
            return self.walks, list(self.failures)

    def stop(self):
        self.halt.set()
        self.join(timeout=30)
        assert not self.is_alive(), "the bystander did not stop within 30 s"


class Farm:
    """The real farm: one broker, one worker (2 threads), a stored terrain."""

    def __init__(self, processes, directory):
        self.processes = processes
        self.directory = Path(directory)
        self.endpoint = f"tcp://127.0.0.1:{free_port()}"
        self.broker = self.worker = None
        self.broker_log = self.worker_log = None

    def status(self, timeout=1.0):
        result = subprocess.run([str(FOOTFALL), "status", "--server", self.endpoint, "--json",
                                 "--timeout", str(timeout), "--retries", "0"],
                                capture_output=True, timeout=30)
        return json.loads(result.stdout) if result.returncode == 0 else None

    def start(self):
        for program in (BROKER, WORKER, FOOTFALL):
            if not program.is_file():
                pytest.fail(f"{program} must be built (make)")
        self.broker, self.broker_log = self.processes.spawn(
            BROKER, ["--bind", self.endpoint, "--data", self.directory / "store",
                     "--heartbeat", HEARTBEAT_MS, "--liveness", LIVENESS,
                     "--max-message", MAX_MESSAGE, "--max-chunk", MAX_CHUNK], "broker")
        until(lambda: self.status() is not None, 30, "the broker to answer status")
        self.worker, self.worker_log = self.processes.spawn(
            WORKER, ["--connect", self.endpoint, "--threads", 2, "--heartbeat", HEARTBEAT_MS,
                     "--liveness", LIVENESS], "worker")

        def ready():
            s = self.status()
            return s and sum(w["connections"] for w in s["workers"]) >= 2
        until(ready, 30, "the worker's 2 connections")
        return self

    def alive(self):
        return self.broker.poll() is None and self.worker.poll() is None


class Pacer:
    """The broker logs at most 20 peer lines a second (more are held back):
    cases that expect a log line are spaced so that at most `most` fall in
    any second, and every expected line is written."""

    def __init__(self, most=16):
        self.most = most
        self.times = collections.deque()

    def wait(self):
        while True:
            now = time.monotonic()
            while self.times and now - self.times[0] > 1.05:
                self.times.popleft()
            if len(self.times) < self.most:
                self.times.append(now)
                return
            time.sleep(max(0.005, 1.06 - (now - self.times[0])))


class Recorder:
    """What the corpus measured, for the fragment."""

    def __init__(self):
        self.cases = 0
        self.answered = 0
        self.dropped = 0
        self.outcomes = {}
        self.unexpected = []
        self.walks_at_start = None


class Suite:
    """Everything the corpus tests share (module scope)."""

    def __init__(self, farm, bystander, terrain, terrain_id, terrain_bytes, rig, tmp):
        self.farm = farm
        self.bystander = bystander
        self.terrain = terrain
        self.terrain_id = terrain_id
        self.terrain_bytes = terrain_bytes
        self.rig = rig
        self.tmp = Path(tmp)
        self.pacer = Pacer()
        self.record = Recorder()
        self.context = zmq.Context.instance()
        self.fake = None  # the fake broker and its worker, started on first use


def _expected_walks(terrain):
    walks = []
    for i in range(4):
        params = {"steps": 3 + i, "turn": 5 * i}
        args = ["walk", "--terrain", terrain, "--rig", "biped", "--steps", params["steps"],
                "--turn", params["turn"], "--format", "csv"]
        walks.append((params, footfall(args)))
    return walks


@pytest.fixture(scope="session")
def suite(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hostile")
    processes = Processes(tmp)
    bystander = None
    try:
        terrain = tmp / "plane.ffb"
        footfall(["terrain", "gen", "plane", "--size", 4, "--separation", 0.1, "-o", terrain])
        terrain_id = json.loads(footfall(["terrain", "info", terrain]))["id"]
        rig = footfall(["rig", "template", "biped"]).decode()
        farm = Farm(processes, tmp).start()
        footfall(["upload", terrain, "--server", farm.endpoint])
        bystander = Bystander(farm.endpoint, terrain, _expected_walks(terrain))
        bystander.start()
        until(lambda: bystander.count()[0] >= 1 or bystander.count()[1], 60,
              "the bystander's first walk")
        s = Suite(farm, bystander, terrain, terrain_id, terrain.read_bytes(), rig, tmp)
        yield s
    finally:
        if bystander is not None and bystander.is_alive():
            bystander.halt.set()
            bystander.join(timeout=30)
        processes.stop()


def write_fragment(name, data):
    """$FF_RELIABILITY_OUT/<name>.json, atomically; nothing when unset."""
    out = os.environ.get("FF_RELIABILITY_OUT")
    if not out:
        return None
    directory = Path(out)
    directory.mkdir(parents=True, exist_ok=True)
    fd, temp = tempfile.mkstemp(dir=directory, prefix=f".{name}.", suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=1, sort_keys=True)
        f.write("\n")
    os.replace(temp, directory / f"{name}.json")
    return directory / f"{name}.json"


def unpack(body):
    return msgpack.unpackb(body, raw=False, strict_map_key=False)
