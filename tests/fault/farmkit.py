"""Real footfall-broker and footfall-worker processes for the fault and load
suites, optionally inside network namespaces the test creates
(tests/fault/README.md). Everything started here is stopped at stop() with
SIGTERM and judged (tests/lib/processes.py: exit 0 or the signal the test
sent, no sanitizer report), and every namespace, veth and relay removed,
whatever the test did.
"""

import ctypes
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import zmq

from jobstream import BIN, FOOTFALL, footfall, status, wait_for

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "lib"))
from processes import Processes  # noqa: E402

BROKER = BIN / "footfall-broker"
WORKER = BIN / "footfall-worker"
HERE = Path(__file__).resolve().parent
PY = sys.executable


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ip(*args, check=True):
    result = subprocess.run(["ip", *map(str, args)], capture_output=True, timeout=30)
    if check and result.returncode != 0:
        raise AssertionError(f"ip {' '.join(map(str, args))}: {result.stderr.decode().strip()}")
    return result


class Netns:
    """Two network namespaces, the broker's (ffPIDb) and the workers'
    (ffPIDw), joined by one veth pair: 10.213.N.1/24 on the broker's side,
    10.213.N.2/24 on the workers'. Nothing is addressed in the root
    namespace. ``context()`` gives a ZeroMQ context whose I/O threads live
    in the broker's namespace, so the test's clients reach the broker there
    without crossing the veth."""

    def __init__(self):
        pid = os.getpid() % 10000000
        self.ns_b, self.ns_w = f"ff{pid}b", f"ff{pid}w"
        self.dev_b, self.dev_w = f"ff{pid}vb", f"ff{pid}vw"
        self.net = f"10.213.{pid % 250}"
        self.addr_b, self.addr_w = f"{self.net}.1", f"{self.net}.2"
        self.made = []
        self._ctx = None

    @staticmethod
    def unavailable():
        """Why namespaces cannot be made here, or None."""
        if os.geteuid() != 0:
            return "network namespaces need root"
        if shutil.which("ip") is None:
            return "no `ip` command (iproute2)"
        probe = f"ffprobe{os.getpid()}"
        r = _ip("netns", "add", probe, check=False)
        if r.returncode != 0:
            return f"ip netns add failed: {r.stderr.decode().strip()}"
        _ip("netns", "del", probe, check=False)
        return None

    def create(self):
        for ns in (self.ns_b, self.ns_w):
            _ip("netns", "del", ns, check=False)   # a leftover of a killed run with our pid
            _ip("netns", "add", ns)
            self.made.append(ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        _ip("link", "add", self.dev_b, "type", "veth", "peer", "name", self.dev_w)
        _ip("link", "set", self.dev_b, "netns", self.ns_b)
        _ip("link", "set", self.dev_w, "netns", self.ns_w)
        _ip("-n", self.ns_b, "addr", "add", f"{self.addr_b}/24", "dev", self.dev_b)
        _ip("-n", self.ns_w, "addr", "add", f"{self.addr_w}/24", "dev", self.dev_w)
        _ip("-n", self.ns_b, "link", "set", self.dev_b, "up")
        _ip("-n", self.ns_w, "link", "set", self.dev_w, "up")
        return self

    def exec_prefix(self, ns):
        return ["ip", "netns", "exec", ns]

    def context(self):
        """A zmq.Context whose I/O threads run in the broker's namespace."""
        if self._ctx is None:
            box = {}

            def enter():
                try:
                    libc = ctypes.CDLL(None, use_errno=True)
                    fd = os.open(f"/run/netns/{self.ns_b}", os.O_RDONLY)
                    try:
                        if libc.setns(fd, 0x40000000) != 0:   # CLONE_NEWNET
                            raise OSError(ctypes.get_errno(), "setns")
                    finally:
                        os.close(fd)
                    ctx = zmq.Context()
                    ctx.socket(zmq.DEALER).close()   # starts the I/O threads here
                    box["ctx"] = ctx
                except Exception as e:
                    box["error"] = e
            t = threading.Thread(target=enter)
            t.start()
            t.join(10)
            if "error" in box:
                raise box["error"]
            self._ctx = box["ctx"]
        return self._ctx

    def link(self, up):
        _ip("-n", self.ns_w, "link", "set", self.dev_w, "up" if up else "down")

    def netem(self, spec):
        """Try tc netem on both ends of the veth (each end's egress, so both
        directions): None when it works, else why."""
        for ns, dev in ((self.ns_w, self.dev_w), (self.ns_b, self.dev_b)):
            r = subprocess.run(["tc", "-n", ns, "qdisc", "add", "dev", dev, "root", "netem",
                                *spec.split()], capture_output=True, timeout=30)
            if r.returncode != 0:
                self.netem_off()
                return r.stderr.decode().strip() or f"tc exit {r.returncode}"
        return None

    def netem_off(self):
        for ns, dev in ((self.ns_w, self.dev_w), (self.ns_b, self.dev_b)):
            subprocess.run(["tc", "-n", ns, "qdisc", "del", "dev", dev, "root"],
                           capture_output=True, timeout=30)

    def nft_loss(self, percent):
        """Drop percent % of the packets in and out of the workers' veth (nftables)."""
        rules = (f"table inet ffloss {{\n"
                 f" chain out {{\n"
                 f"  type filter hook output priority 0; policy accept;\n"
                 f"  oifname \"{self.dev_w}\" numgen random mod 100 < {percent} counter drop\n"
                 f" }}\n"
                 f" chain in {{\n"
                 f"  type filter hook input priority 0; policy accept;\n"
                 f"  iifname \"{self.dev_w}\" numgen random mod 100 < {percent} counter drop\n"
                 f" }}\n"
                 f"}}\n")
        r = subprocess.run(["ip", "netns", "exec", self.ns_w, "nft", "-f", "-"],
                           input=rules.encode(), capture_output=True, timeout=30)
        if r.returncode != 0:
            raise AssertionError(f"nft: {r.stderr.decode().strip()}")

    def nft_off(self):
        subprocess.run(["ip", "netns", "exec", self.ns_w, "nft", "delete", "table", "inet",
                        "ffloss"], capture_output=True, timeout=30)

    def destroy(self):
        if self._ctx is not None:
            self._ctx.destroy(linger=0)
            self._ctx = None
        for ns in self.made:
            # our own processes still in our namespaces (a test that failed mid-way)
            pids = _ip("netns", "pids", ns, check=False).stdout.decode().split()
            for pid in pids:
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except (ProcessLookupError, ValueError):
                    pass
            _ip("netns", "del", ns, check=False)   # removes the veth pair with it
        self.made = []


class Farm:
    """A broker and its workers as processes, with fast heartbeats.

    ``netns``: a Netns; the broker then runs in its broker namespace bound
    to the veth address, the workers in the workers' namespace, and
    ``worker_endpoint`` may be pointed at a relay."""

    def __init__(self, directory, heartbeat=100, liveness=3, netns=None):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.heartbeat = heartbeat
        self.liveness = liveness
        self.netns = netns
        self.port = free_port()
        host = netns.addr_b if netns else "127.0.0.1"
        self.endpoint = f"tcp://{host}:{self.port}"
        self.worker_endpoint = self.endpoint
        self.data = self.directory / "store"
        self.broker = None
        self.broker_log = None
        self.workers = []          # [(Process, log path)]
        self.others = []           # relays and the like
        self.processes = Processes(self.directory)
        self.ctx = netns.context() if netns else zmq.Context.instance()
        self.serial = 0

    def _spawn(self, program, args, name, ns=None):
        prefix = ["ip", "netns", "exec", ns] if ns else []
        p = self.processes.spawn([program, *args], name, prefix=prefix)
        return p, p.log_path

    def status(self, timeout=1.0):
        return status(self.endpoint, self.ctx, timeout)

    def start_broker(self, *extra):
        if not (BROKER.is_file() and WORKER.is_file()):
            raise AssertionError(f"{BROKER} and {WORKER} must be built (make)")
        self.serial += 1
        self.broker, self.broker_log = self._spawn(
            BROKER, ["--bind", self.endpoint, "--data", self.data, "--heartbeat", self.heartbeat,
                     "--liveness", self.liveness, *extra], f"broker{self.serial}",
            self.netns.ns_b if self.netns else None)
        wait_for(lambda: self.broker.poll() is not None or self.status(0.5) is not None, 30,
                 "the broker to answer")
        assert self.broker.poll() is None, self.read(self.broker_log)
        return self.broker

    def start_worker(self, threads=1, *extra):
        self.serial += 1
        # --verbose: each job it runs is a log line, counted by executions()
        p, path = self._spawn(WORKER, ["--connect", self.worker_endpoint, "--threads", threads,
                                       "--heartbeat", self.heartbeat, "--liveness",
                                       self.liveness, "--verbose", *extra],
                              f"worker{self.serial}",
                              self.netns.ns_w if self.netns else None)
        self.workers.append((p, path))
        return p

    def spawn_other(self, args, name, ns=None):
        p, path = self._spawn(args[0], args[1:], name, ns)
        self.others.append(p)
        return p, path

    def worker_id(self, process, seconds=20):
        """The worker's process id, from its start line in its log."""
        path = dict((p, l) for p, l in self.workers)[process]

        def found():
            m = re.search(r"worker ([0-9A-Za-z_.-]+): \d+ connections? to", self.read(path))
            return m.group(1) if m else None
        return wait_for(found, seconds, "the worker's start line")[0]

    def connections(self, s=None):
        s = s or self.status()
        return sum(w["connections"] for w in s["workers"]) if s else 0

    def wait_for_workers(self, connections, seconds=30):
        def ready():
            s = self.status()
            return s is not None and sum(w["connections"] for w in s["workers"]) >= connections
        wait_for(ready, seconds, f"{connections} worker connections")

    def worker_logs(self):
        """The text of every worker's log, those killed or replaced too."""
        return [p.log() for p in self.processes.all if p.name.startswith("worker")]

    def alive_workers(self):
        return [p for p, _ in self.workers if p.poll() is None]

    def upload(self, path):
        if self.netns:
            args = ["ip", "netns", "exec", self.netns.ns_b, str(FOOTFALL)]
        else:
            args = [str(FOOTFALL)]
        r = subprocess.run(args + ["upload", str(path), "--server", self.endpoint],
                           capture_output=True, timeout=60)
        assert r.returncode == 0, r.stderr.decode()

    def read(self, path):
        try:
            return Path(path).read_text(errors="replace")
        except FileNotFoundError:
            return ""

    def stop(self):
        """Stop and judge every process this farm started (processes.py);
        raises naming each that ended badly."""
        self.processes.stop()


__all__ = ["Farm", "Netns", "free_port", "footfall", "HERE", "PY"]
