"""footfall-broker --http: the farm's dashboard, against real processes.

/status is the text `footfall status --json` prints; /metrics parses as
Prometheus text and says the same numbers; only GET and HEAD, 404 elsewhere;
off unless asked (no port open); it serves through a drain (shutting_down
shown while a job finishes); and a slowloris client, many connections
dribbling bytes, slows neither walks through the broker nor /status for
others. Every wait has a deadline.
"""

import http.client
import json
import os
import re
import signal
import socket
import statistics
import subprocess
import threading
import time

import msgpack
import pytest
from prometheus_client.parser import text_string_to_metric_families

from conftest import BROKER, run, until

UPTIME = re.compile(rb'"uptime_s":[-+.eE0-9]+')


def dashboard(farm):
    """The dashboard's host and port, from the broker's log line."""
    found = until(lambda: re.search(r"dashboard on http://([0-9.]+):(\d+)/", farm.log("broker")),
                  20, "the dashboard's address in the broker's log")
    return found.group(1), int(found.group(2))


def request(address, path, method="GET", headers=None, timeout=5):
    """(status, headers as a dict with lower-case names, body)."""
    connection = http.client.HTTPConnection(*address, timeout=timeout)
    try:
        connection.request(method, path, headers=headers or {})
        response = connection.getresponse()
        return (response.status, {k.lower(): v for k, v in response.getheaders()},
                response.read())
    finally:
        connection.close()


def status_text(farm):
    """footfall status --json's bytes."""
    return run(["status", "--server", farm.endpoint, "--json", "--timeout", 5]).stdout


def listening_ports(pid):
    """The TCP ports a process listens on: its sockets' inodes matched in
    /proc/net/tcp and tcp6 (state 0A is LISTEN)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:  # closed meanwhile
            continue
        match = re.fullmatch(r"socket:\[(\d+)\]", target)
        if match:
            inodes.add(match.group(1))
    ports = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                fields = line.split()
                if fields[3] == "0A" and fields[9] in inodes:
                    ports.add(int(fields[1].rsplit(":", 1)[1], 16))
    return ports


def rig_text():
    return run(["rig", "template", "biped"]).stdout.decode()


def terrain_id(path):
    return json.loads(run(["terrain", "info", path]).stdout)["id"]


def walk_body(job, terrain, rig, steps=6, client=None):
    body = {"v": 1, "job": job, "terrain": terrain, "rig": rig, "format": "json",
            "params": {"steps": steps}}
    if client:
        body["client"] = client
    return body


@pytest.fixture
def served(farm, terrains):
    """A broker with the dashboard on a port of its choosing, one worker,
    and one walk done (so jobs, cache and the worker's cached terrains are
    not all zero)."""
    farm.start_broker("--http", "127.0.0.1:0")
    farm.start_worker(threads=2)
    farm.wait_for_workers(2)
    run(["walk", "--terrain", terrains["small"], "--rig", "biped", "--steps", 4, "--server",
         farm.endpoint])
    address = dashboard(farm)
    # The dashboard's snapshot is at most 250 ms behind: wait for it too.
    until(lambda: any(w["cached"] for w in json.loads(request(address, "/status")[2])["workers"]),
          20, "the worker's cached terrain in /status")
    return farm, address


# ---------------------------------------------------------------------------
# The same status

def test_status_is_the_text_footfall_status_json_prints(served):
    farm, address = served
    for _ in range(50):  # the farm is at rest: a few tries see one status three times
        before = status_text(farm)
        code, headers, served_text = request(address, "/status")
        after = status_text(farm)
        if UPTIME.sub(b"", before) == UPTIME.sub(b"", after) == UPTIME.sub(b"", served_text):
            break
    assert code == 200 and headers["content-type"] == "application/json"
    # Byte for byte, but for the uptime, which moves.
    assert UPTIME.sub(b"", served_text) == UPTIME.sub(b"", before), (served_text, before)
    uptime = json.loads(served_text)["broker"]["uptime_s"]
    # The snapshot is at most 250 ms old (1 s allowed for a slow sanitizer build).
    assert json.loads(before)["broker"]["uptime_s"] - 1.0 <= uptime
    assert uptime <= json.loads(after)["broker"]["uptime_s"] + 0.01
    status = json.loads(served_text)
    assert status["jobs"]["done"] >= 1 and status["workers"][0]["cached"]
    assert headers["cache-control"] == "no-store"


def test_the_status_follows_the_farm(served, terrains):
    farm, address = served
    done = json.loads(request(address, "/status")[2])["jobs"]["done"]
    run(["walk", "--terrain", terrains["small"], "--rig", "biped", "--steps", 5, "--server",
         farm.endpoint])
    until(lambda: json.loads(request(address, "/status")[2])["jobs"]["done"] == done + 1, 10,
          "/status to count the new job")


# ---------------------------------------------------------------------------
# Prometheus

def metrics(address):
    code, headers, body = request(address, "/metrics")
    assert code == 200
    assert headers["content-type"].startswith("text/plain; version=0.0.4")
    text = body.decode()
    families = {f.name: f for f in text_string_to_metric_families(text)}
    return text, families


def value(families, family, **labels):
    for sample in families[family].samples:
        # the labels asked for; a worker's samples carry name, host and pid too
        if all(sample.labels.get(k) == v for k, v in labels.items()) \
                and not sample.name.endswith("_created"):
            return sample.value
    raise AssertionError(f"no sample of {family} with {labels}")


def test_metrics_parse_as_prometheus_text_and_match_the_status(served):
    farm, address = served
    for _ in range(50):  # one status seen by both
        status = json.loads(request(address, "/status")[2])
        text, families = metrics(address)
        if value(families, "footfall_jobs_done") == status["jobs"]["done"] and \
                value(families, "footfall_worker_cached_terrains",
                      worker=status["workers"][0]["worker"]) == len(status["workers"][0]["cached"]):
            break
    w = status["workers"][0]
    [sample] = [x for x in families["footfall_worker_threads"].samples
                if x.labels["worker"] == w["worker"]]
    assert sample.labels == {"worker": w["worker"], "name": w.get("name", ""),
                             "host": w.get("host", ""), "pid": str(w.get("pid", ""))}, sample
    assert sample.labels["host"] and sample.labels["pid"]  # footfall-worker reports them
    for family in families.values():  # every family announced with HELP and TYPE
        assert f"# HELP {family.name}" in text or f"# HELP {family.name}_total" in text
        assert family.type in ("counter", "gauge"), family
        if family.type == "counter":
            assert all(s.name.endswith("_total") for s in family.samples), family
    jobs, cache, broker = status["jobs"], status["cache"], status["broker"]
    assert families["footfall_jobs_done"].type == "counter"
    assert value(families, "footfall_jobs_done") == jobs["done"] >= 1
    assert value(families, "footfall_jobs_failed") == jobs["failed"]
    assert value(families, "footfall_jobs_requeued") == jobs["requeued"]
    assert value(families, "footfall_jobs_rejected_busy") == jobs["rejected_busy"]
    assert value(families, "footfall_jobs_queued") == jobs["queued"]
    assert value(families, "footfall_jobs_running") == jobs["running"]
    assert value(families, "footfall_cache_hits") == cache["hits"]
    assert value(families, "footfall_cache_misses") == cache["misses"]
    assert value(families, "footfall_cache_hit_ratio") == cache["hit_rate"]
    assert value(families, "footfall_store_terrains") == broker["store_terrains"] == 1
    assert value(families, "footfall_store_bytes") == broker["store_bytes"]
    assert value(families, "footfall_broker_shutting_down") == 0
    assert value(families, "footfall_broker_info", version=broker["version"]) == 1
    assert value(families, "footfall_workers") == len(status["workers"]) == 1
    for w in status["workers"]:
        name = w["worker"]
        assert value(families, "footfall_worker_threads", worker=name) == w["threads"] == 2
        assert value(families, "footfall_worker_connections", worker=name) == w["connections"]
        assert value(families, "footfall_worker_busy_connections", worker=name) == w["busy"]
        assert value(families, "footfall_worker_jobs_done", worker=name) == w["jobs_done"]
        assert value(families, "footfall_worker_cache_bytes", worker=name) == w["cache_bytes"]
        assert value(families, "footfall_worker_cache_limit_bytes", worker=name) == \
            w["cache_limit"]
    assert 0 <= value(families, "footfall_dashboard_snapshot_age_seconds") < 5


def test_queues_per_client_are_labelled_samples(farm, terrains, clients):
    farm.start_broker("--http", "0")  # PORT alone: loopback; no workers: the jobs stay queued
    address = dashboard(farm)
    assert address[0] == "127.0.0.1"
    run(["upload", terrains["small"], "--server", farm.endpoint])
    tid, rig = terrain_id(terrains["small"]), rig_text()
    c = clients(farm.endpoint)
    # Named clients, and one that names none (its connection is its name).
    # The protocol's names are [A-Za-z0-9_.-]; the label escaping of quotes,
    # backslashes and line feeds is the unit test's (test_dashboard.c).
    for i, name in enumerate(["artist.anna", "farm-batch_7", "farm-batch_7", None]):
        c.send("footfall.walk", msgpack.packb(walk_body(f"queued-{i}", tid, rig, client=name)))
    until(lambda: len(json.loads(request(address, "/status")[2])["clients"]) == 3, 10,
          "the queued clients in /status")
    status = json.loads(request(address, "/status")[2])
    _, families = metrics(address)
    shown = {s.labels["client"]: s.value for s in families["footfall_client_jobs_queued"].samples}
    assert shown == {c["client"]: c["queued"] for c in status["clients"]}
    assert shown["artist.anna"] == 1 and shown["farm-batch_7"] == 2
    assert value(families, "footfall_jobs_queued") == 4
    assert value(families, "footfall_clients") == 3
    assert all(s.value == 0 for s in families["footfall_client_jobs_running"].samples)


def test_the_dashboard_serves_through_a_drain(farm, terrains, clients):
    # A silent worker holds the one job for as long as the test needs: its
    # liveness (10 s) outlasts it, and SIGCONT lets it finish.
    farm.start_broker("--http", "127.0.0.1:0", "--liveness", 40, "--drain-timeout", 20000)
    address = dashboard(farm)
    worker = farm.start_worker(threads=1)
    farm.wait_for_workers(1)
    run(["upload", terrains["small"], "--server", farm.endpoint])
    tid, rig = terrain_id(terrains["small"]), rig_text()
    c = clients(farm.endpoint)
    worker.send_signal(signal.SIGSTOP)
    try:
        c.send("footfall.walk", msgpack.packb(walk_body("held", tid, rig)))
        until(lambda: json.loads(request(address, "/status")[2])["jobs"]["running"] == 1, 10,
              "the job running on the stopped worker")
        farm.broker.send_signal(signal.SIGTERM)
        until(lambda: json.loads(request(address, "/status")[2])["broker"]["shutting_down"], 10,
              "/status to say shutting_down while the broker drains")
        _, families = metrics(address)
        assert value(families, "footfall_broker_shutting_down") == 1
        assert value(families, "footfall_jobs_running") == 1
    finally:
        worker.send_signal(signal.SIGCONT)
    reply = c.final(timeout_s=20)
    assert reply and reply["ok"], reply
    assert farm.broker.wait(timeout=20) == 0


# ---------------------------------------------------------------------------
# HTTP

def test_only_get_and_head_and_only_three_routes(served):
    farm, address = served
    assert request(address, "/nope")[0] == 404
    assert request(address, "/status/")[0] == 404
    for method in ("POST", "PUT", "DELETE", "OPTIONS"):
        code, headers, _ = request(address, "/status", method=method)
        assert code == 405 and headers["allow"] == "GET, HEAD", method
    code, headers, body = request(address, "/status", method="HEAD")
    assert code == 200 and body == b"" and int(headers["content-length"]) > 100
    code, headers, body = request(address, "/")
    assert code == 200 and headers["content-type"].startswith("text/html")
    assert b'id="worker-count"' in body
    assert "default-src 'none'" in headers["content-security-policy"]
    # Bound to loopback, it answers only to loopback names (DNS rebinding).
    assert request(address, "/status", headers={"Host": "attacker.example"})[0] == 403
    assert request(address, "/status", headers={"Host": f"attacker.example:{address[1]}"})[0] == 403
    assert request(address, "/status", headers={"Host": "localhost.attacker.example"})[0] == 403
    assert request(address, "/status", headers={"Host": "localhost:99999x"})[0] == 403
    assert request(address, "/status", headers={"Host": f"localhost:{address[1]}"})[0] == 200
    # an ssh tunnel from another local port sends that port: served
    assert request(address, "/status", headers={"Host": "localhost:9000"})[0] == 200
    assert request(address, "/status", headers={"Host": "127.0.0.1"})[0] == 200


def test_the_dashboard_is_off_by_default(farm):
    farm.start_broker()
    assert listening_ports(farm.broker.pid) == {farm.port}
    assert "dashboard on" not in farm.log("broker")


def test_with_http_the_broker_listens_on_both(farm):
    farm.start_broker("--http", "127.0.0.1:0")
    address = dashboard(farm)
    assert listening_ports(farm.broker.pid) == {farm.port, address[1]}


def test_a_bad_or_taken_address_is_a_clear_error(tmp_path):
    result = subprocess.run([str(BROKER), "--data", tmp_path / "d", "--http", "example.com:80"],
                            capture_output=True, timeout=30)
    assert result.returncode == 64
    assert b"--http 'example.com:80': not PORT, HOST:PORT" in result.stderr
    result = subprocess.run([str(BROKER), "--data", tmp_path / "d", "--http", ""],
                            capture_output=True, timeout=30)
    assert result.returncode == 64 and b"--http: needs PORT or HOST:PORT" in result.stderr
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = subprocess.run([str(BROKER), "--data", tmp_path / "d", "--bind",
                                 "tcp://127.0.0.1:0", "--http", str(port)],
                                capture_output=True, timeout=30)
    assert result.returncode == 69
    assert f"--http {port}: Address already in use".encode() in result.stderr


# ---------------------------------------------------------------------------
# A slow client

class Slowloris:
    """Many connections from 127.0.0.2, each sending a request's headers a
    byte at a time and never ending them; bounded: count connections, one
    byte each every `interval` s, until stop()."""

    def __init__(self, port, count=48, interval=0.1):
        self.sockets = []
        for _ in range(count):
            s = socket.socket()
            s.bind(("127.0.0.2", 0))
            s.settimeout(2)
            s.connect(("127.0.0.1", port))
            s.sendall(b"GET /status HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
            self.sockets.append(s)
        self.interval = interval
        self.stopped = threading.Event()
        self.closed = set()  # the connections the server closed
        self.thread = threading.Thread(target=self._dribble)
        self.thread.start()

    def _dribble(self):
        while not self.stopped.wait(self.interval):
            for i, s in enumerate(self.sockets):
                if i in self.closed:
                    continue
                try:
                    s.sendall(b"a")
                    s.setblocking(False)
                    if s.recv(1024) == b"":
                        self.closed.add(i)
                except BlockingIOError:
                    pass
                except OSError:
                    self.closed.add(i)
                finally:
                    s.settimeout(2)

    def stop(self):
        self.stopped.set()
        self.thread.join(10)
        for s in self.sockets:
            s.close()


def walk_seconds(client, tid, rig, count, prefix):
    """Each walk's time, asked one after the other (new job ids: each runs)."""
    times = []
    for i in range(count):
        start = time.monotonic()
        reply = client.ask("footfall.walk", walk_body(f"{prefix}-{i}", tid, rig), timeout_s=20)
        times.append(time.monotonic() - start)
        assert reply and reply["ok"], reply
    return times


def test_a_slowloris_client_slows_neither_walks_nor_the_status(farm, terrains, clients):
    farm.start_broker("--http", "127.0.0.1:0")
    address = dashboard(farm)
    farm.start_worker(threads=1)
    farm.wait_for_workers(1)
    run(["upload", terrains["small"], "--server", farm.endpoint])
    tid, rig = terrain_id(terrains["small"]), rig_text()
    c = clients(farm.endpoint)
    walk_seconds(c, tid, rig, 2, "warm")  # the worker loads the grid once
    quiet = statistics.median(walk_seconds(c, tid, rig, 10, "quiet"))

    slow = Slowloris(address[1])
    try:
        # Past its 32 connections an address is refused: the rest are closed.
        until(lambda: len(slow.closed) >= 48 - 32, 10, "the connections past the limit closed")
        busy = walk_seconds(c, tid, rig, 10, "slowloris")
        start = time.monotonic()
        code, _, body = request(address, "/status", timeout=5)
        status_seconds = time.monotonic() - start
        still_open = 48 - len(slow.closed)
    finally:
        slow.stop()
    assert code == 200 and json.loads(body)["ok"]
    assert still_open >= 16, "the slow connections that fit were dropped early"
    assert status_seconds < 2.0
    # Generous: the broker's loop never waits on HTTP; the bound is a factor
    # of three and 200 ms on the median walk.
    assert statistics.median(busy) < 3 * quiet + 0.2, (quiet, busy)
