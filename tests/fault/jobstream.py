"""The job-stream driver of the fault and load suites (tests/fault/README.md).

It drives walk jobs at a farm over raw pyzmq DEALER sockets speaking
MDP/0.2, so it sees every FINAL the broker sends:

- many clients, each with its own DEALER, its own client name and a bounded
  window of jobs in flight; clients are spread over threads (``threads``),
  each thread polling its clients' sockets;
- a deadline per attempt: when a job has waited ``attempt_s`` on a socket,
  its client closes that socket (linger 0), opens a new one and sends every
  job it has in flight again, with the SAME job ids (lazy pirate): the broker
  joins a retry to the job still running or answers it from its results;
- a ``busy`` or ``shutting_down`` answer is sent again after a short pause
  on the same socket;
- a bounded total time (``total_s``): what has not completed then is lost.

Per job it records every send (by socket), every FINAL received (by
socket), the result bytes and the latency (first send to the accepted
FINAL). Bodies are encoded by the package's own codec
(clients/python/footfall/protocol.py, imported, not copied); every result is
compared byte for byte with the in-process result of the same request (the
``footfall walk`` command, computed once per variant by ``make_variants``).

Counts (``Stream.counts``): sent, completed, failed (an error FINAL other
than busy/shutting_down), lost, duplicates, mismatched, retries. What the
clients see cannot show a job run twice whose second answer went to a
socket already closed by a retry, so ``executions`` counts runs at the
source too: every worker logs each job as it starts (--verbose).
"""

import collections
import dataclasses
import hashlib
import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
if str(REPO / "clients" / "python") not in sys.path:
    sys.path.insert(0, str(REPO / "clients" / "python"))

import zmq  # noqa: E402
from footfall import protocol  # noqa: E402

BIN = Path(os.environ.get("FF_FARM_BIN", REPO / "build" / "bin")).resolve()
FOOTFALL = Path(os.environ.get("FOOTFALL_BIN", REPO / "build" / "bin" / "footfall")).resolve()
SCALE = os.environ.get("FF_RELIABILITY_SCALE", "short")
if SCALE not in ("short", "full"):
    raise RuntimeError(f"FF_RELIABILITY_SCALE must be short or full, not {SCALE!r}")
FULL = SCALE == "full"

RETRY_CODES = ("busy", "shutting_down")

#: every Stream started, so that a fixture can stop them when a test fails
STREAMS = []


def footfall(args, timeout=120):
    """Run the footfall command; its stdout as bytes (it must succeed)."""
    deadline = time.monotonic() + 60
    while True:
        try:
            result = subprocess.run([str(FOOTFALL)] + [str(a) for a in args],
                                    capture_output=True, timeout=timeout)
            break
        except OSError as e:   # another session may be relinking the binary just now
            if time.monotonic() > deadline:
                raise AssertionError(f"cannot run {FOOTFALL}: {e}")
            time.sleep(0.2)
    if result.returncode != 0:
        raise AssertionError(f"footfall {' '.join(map(str, args))}: exit {result.returncode}: "
                             f"{result.stderr.decode(errors='replace')}")
    return result.stdout


@dataclasses.dataclass
class Variant:
    """One walk request and its in-process result."""

    name: str
    terrain_id: str
    rig_json: str
    fmt: str
    params: dict
    expected: bytes

    def body(self, job, client):
        return protocol.walk_request(job, client, self.terrain_id, self.rig_json, self.fmt,
                                     self.params)


def make_terrain(directory, name, kind, size, separation):
    path = Path(directory) / f"{name}.ffb"
    if not path.exists():
        footfall(["terrain", "gen", kind, "--size", size, "--separation", separation, "-o", path])
    info = json.loads(footfall(["terrain", "info", path]))
    return path, info["id"]


_FLAGS = {"steps": "--steps", "turn": "--turn", "frames_per_step": "--frames-per-step"}


def make_variants(directory, heavy=False):
    """12 distinct cheap walk requests (2 terrains x 3 rigs x 2 step counts,
    formats json and csv alternating, some turning) with their in-process
    results, and the terrain files to upload. ``heavy``: 4 long walks
    (1500 and 3000 steps circling on a 30 m plane, tens of ms each), so that
    a busy worker is nearly always inside a walk."""
    directory = Path(directory)
    if heavy:
        terrains = [make_terrain(directory, "field", "plane", 30, 0.1)]
        kinds, steps = ("biped", "quadruped"), (1500, 3000)
    else:
        terrains = [make_terrain(directory, "plane", "plane", 4, 0.1),
                    make_terrain(directory, "hills", "hills", 6, 0.1)]
        kinds, steps = ("biped", "quadruped", "hexapod"), (2, 5)
    rigs = {}
    for kind in kinds:
        rig = directory / f"{kind}.json"
        if not rig.exists():
            rig.write_bytes(footfall(["rig", "template", kind]))
        rigs[kind] = rig
    variants = []
    n = 0
    for t_path, t_id in terrains:
        for kind, rig in rigs.items():
            for s in steps:
                fmt = "csv" if heavy else ("json", "csv")[n % 2]
                params = {"steps": s}
                if heavy:
                    params["turn"] = 20
                elif n % 3 == 1:
                    params["turn"] = 5
                args = ["walk", "--terrain", t_path, "--rig", rig, "--format", fmt]
                for key, value in params.items():
                    args += [_FLAGS[key], value]
                expected = footfall(args)
                variants.append(Variant(f"{t_path.stem}-{kind}-{s}-{fmt}", t_id,
                                        rig.read_text(), fmt, params, expected))
                n += 1
    assert len({v.expected for v in variants}) == len(variants), "variants must differ"
    return variants, [p for p, _ in terrains]


class Job:
    __slots__ = ("id", "variant", "client", "sends", "finals", "results", "first_send",
                 "last_send", "done_at", "result", "error", "socket_gen", "resend_at")

    def __init__(self, job_id, variant, client):
        self.id = job_id
        self.variant = variant
        self.client = client
        self.sends = {}      # socket generation -> sends of this job on it
        self.finals = {}     # socket generation -> FINALs of this job received on it
        self.results = set()  # distinct outputs (hashes) of its ok FINALs
        self.first_send = None
        self.last_send = None
        self.done_at = None
        self.result = None
        self.error = None
        self.socket_gen = None
        self.resend_at = None


class _Client:
    def __init__(self, stream, name, index, count):
        self.stream = stream
        self.name = name
        self.index = index
        self.count = count        # jobs to send in all
        self.made = 0             # jobs made (sent) so far: made on demand
        self.inflight = {}        # id -> Job
        self.socket = None
        self.gen = 0
        self.by_id = {}
        self.open()

    @property
    def todo(self):
        return self.made < self.count

    def new_job(self):
        i = self.made
        self.made += 1
        variants = self.stream.variants
        job = Job(f"{self.name}.j{i}", variants[(self.index * 7 + i) % len(variants)], self.name)
        self.by_id[job.id] = job
        self.stream.jobs.append(job)
        return job

    def open(self):
        if self.socket is not None:
            self.socket.close(linger=0)
        self.gen += 1
        s = self.stream.ctx.socket(zmq.DEALER)
        s.setsockopt(zmq.LINGER, 0)
        s.setsockopt(zmq.RCVHWM, 0)
        s.setsockopt(zmq.SNDHWM, 0)
        s.connect(self.stream.endpoint)
        self.socket = s

    def send(self, job, now):
        body = job.variant.body(job.id, self.name)
        self.socket.send_multipart([protocol.MDP_CLIENT, protocol.REQUEST,
                                    protocol.WALK.encode(), body])
        job.sends[self.gen] = job.sends.get(self.gen, 0) + 1
        job.socket_gen = self.gen
        if job.first_send is None:
            job.first_send = now
        job.last_send = now
        job.resend_at = None

    def receive(self, now):
        while True:
            try:
                frames = self.socket.recv_multipart(flags=zmq.NOBLOCK)
            except zmq.Again:
                return
            if len(frames) != 4 or frames[0] != protocol.MDP_CLIENT:
                self.stream.malformed += 1
                continue
            if frames[1] == protocol.PARTIAL:
                continue
            reply = protocol.unpack_reply(frames[3])
            job = self.by_id.get(reply.get("job")) if reply else None
            if job is None:
                self.stream.malformed += 1
                continue
            job.finals[self.gen] = job.finals.get(self.gen, 0) + 1
            if reply.get("ok") is True:
                output = reply.get("output")
                job.results.add(hashlib.blake2b(output if isinstance(output, bytes) else b"")
                                .digest())
                if job.done_at is None:
                    job.done_at = now
                    job.result = output
                    self.inflight.pop(job.id, None)
                    self.stream.completions.append(now)
            else:
                code, message = protocol.failure(reply.get("error"))
                if code in RETRY_CODES and job.done_at is None:
                    job.resend_at = now + 0.05
                    self.stream.refused += 1
                elif job.done_at is None:
                    job.error = f"{code}: {message}"
                    job.done_at = now
                    self.inflight.pop(job.id, None)

    def step(self, now):
        """Fill the window, resend what is due; the time of the next deadline."""
        while self.todo and len(self.inflight) < self.stream.window and not self.stream.finishing:
            job = self.new_job()
            self.inflight[job.id] = job
            self.send(job, now)
        expired = [j for j in self.inflight.values()
                   if j.resend_at is None and now - j.last_send > self.stream.attempt_s]
        if expired:
            # lazy pirate: a new socket, every job in flight sent again on it
            self.stream.retry_times.append(now)
            self.stream.retries += len(self.inflight)
            self.open()
            for job in list(self.inflight.values()):
                self.send(job, now)
        for job in list(self.inflight.values()):
            if job.resend_at is not None and now >= job.resend_at:
                self.send(job, now)
        due = [j.last_send + self.stream.attempt_s for j in self.inflight.values()]
        due += [j.resend_at for j in self.inflight.values() if j.resend_at is not None]
        return min(due) if due else now + 0.05

    def idle(self):
        return not self.inflight and (not self.todo or self.stream.finishing)


class Stream:
    """Walk jobs from ``clients`` clients, ``jobs_per_client`` each, every
    job one of ``variants`` (round robin), at most ``window`` in flight per
    client. ``ctx`` may be a context made in another network namespace."""

    def __init__(self, endpoint, variants, clients=4, jobs_per_client=50, window=4,
                 attempt_s=3.0, total_s=60.0, threads=None, ctx=None, tag=None, linger_s=0.3):
        self.endpoint = endpoint
        self.ctx = ctx or zmq.Context.instance()
        self.window = window
        self.attempt_s = attempt_s
        self.total_s = total_s
        self.linger_s = linger_s
        tag = tag or f"r{os.getpid()}x{int(time.monotonic() * 1000) % 100000000}"
        self.jobs = []
        self.clients = []
        self.variants = variants
        for c in range(clients):
            self.clients.append(_Client(self, f"{tag}.c{c}", c, jobs_per_client))
        self.completions = []   # monotonic times of accepted FINALs
        self.retry_times = []   # monotonic times of lazy-pirate resets
        self.retries = 0
        self.refused = 0
        self.malformed = 0
        self.errors = []
        self.started = None
        self.ended = None
        self._stop = False
        self.finishing = False
        n = threads or 1
        self._groups = [self.clients[i::n] for i in range(n)]
        self._threads = []

    # -- running -----------------------------------------------------------

    def start(self):
        STREAMS.append(self)
        self.started = time.monotonic()
        self._deadline = self.started + self.total_s
        for group in self._groups:
            t = threading.Thread(target=self._run, args=(group,), daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def _run(self, group):
        try:
            poller = zmq.Poller()
            sockets = {}
            while not self._stop:
                now = time.monotonic()
                if now > self._deadline or all(c.idle() for c in group):
                    break
                due = min(c.step(now) for c in group)
                for c in group:
                    if sockets.get(c) is not c.socket:
                        if c in sockets:
                            try:
                                poller.unregister(sockets[c])
                            except KeyError:
                                pass
                        poller.register(c.socket, zmq.POLLIN)
                        sockets[c] = c.socket
                wait = max(0.0, min(due, self._deadline) - time.monotonic())
                ready = dict(poller.poll(timeout=min(wait, 0.05) * 1000))
                now = time.monotonic()
                for c in group:
                    if c.socket in ready:
                        c.receive(now)
            # stay on the sockets a little, to see any FINAL sent twice
            end = time.monotonic() + self.linger_s
            while time.monotonic() < end:
                ready = dict(poller.poll(timeout=20))
                now = time.monotonic()
                for c in group:
                    if c.socket in ready:
                        c.receive(now)
        except Exception as e:  # a driver bug must fail the test, not hang it
            self.errors.append(repr(e))
        finally:
            for c in group:
                c.socket.close(linger=0)

    def join(self):
        for t in self._threads:
            t.join(self.total_s + 30)
            assert not t.is_alive(), "a stream thread did not end"
        self.ended = time.monotonic()
        assert not self.errors, self.errors
        return self

    def run(self):
        return self.start().join()

    def stop(self):
        self._stop = True

    def finish(self):
        """Send no new job: the stream ends once the jobs in flight are answered."""
        self.finishing = True

    # -- progress and results ---------------------------------------------

    def completed_count(self):
        return len(self.completions)

    def wait_completed(self, n, seconds):
        """Wait until n jobs have completed (fails after seconds)."""
        deadline = time.monotonic() + seconds
        while len(self.completions) < n:
            if time.monotonic() > deadline:
                raise AssertionError(f"the stream completed {len(self.completions)} jobs, "
                                     f"not {n}, in {seconds} s")
            time.sleep(0.01)

    def rate(self, t_from, t_to):
        """Completions per second between two monotonic times."""
        n = sum(1 for t in list(self.completions) if t_from <= t < t_to)
        return n / max(t_to - t_from, 1e-6)

    def inflight_at(self, t):
        """The jobs sent and not yet answered at monotonic time t."""
        return [j for j in self.jobs if j.first_send is not None and j.first_send <= t
                and (j.done_at is None or j.done_at > t)]

    def recover_ms(self, t):
        """From t to the answer of the last job in flight at t (None when one
        never completed)."""
        affected = self.inflight_at(t)
        if any(j.done_at is None for j in affected):
            return None
        if not affected:
            return 0.0
        return (max(j.done_at for j in affected) - t) * 1000.0

    def recovers_ms(self, times):
        """recover_ms from each of times; every job in flight at each must
        have completed."""
        recovers = [self.recover_ms(t) for t in times]
        assert None not in recovers, f"a job in flight at a fault never completed: {recovers}"
        return recovers

    def wind_down(self, more=0, seconds=60):
        """Once the faults are over: wait for `more` further completions,
        send no new job, wait for the threads, and check the counts
        (assert_clean's, returned)."""
        if more:
            self.wait_completed(self.completed_count() + more, seconds)
        self.finish()
        self.join()
        return self.assert_clean()

    def counts(self):
        sent = [j for j in self.jobs if j.first_send is not None]
        completed = [j for j in sent if j.result is not None]
        failed = [j for j in sent if j.result is None and j.error is not None]
        lost = [j for j in sent if j.done_at is None]
        dup = [j for j in sent if len(j.results) > 1
               or any(n > j.sends.get(g, 0) for g, n in j.finals.items())]
        mismatched = [j for j in completed if j.result != j.variant.expected]
        lat = sorted((j.done_at - j.first_send) * 1000.0 for j in completed)
        return {"sent": len(sent), "completed": len(completed), "failed": len(failed),
                "lost": len(lost), "duplicates": len(dup), "mismatched": len(mismatched),
                "retries": self.retries, "refused": self.refused, "malformed": self.malformed,
                "p50_ms": percentile(lat, 50), "p99_ms": percentile(lat, 99),
                "max_ms": lat[-1] if lat else None,
                "errors": sorted({j.error for j in failed})[:5],
                "lost_ids": [j.id for j in lost][:5], "duplicate_ids": [j.id for j in dup][:5],
                "mismatched_ids": [j.id for j in mismatched][:5]}

    def jobs_per_s(self):
        if not self.completions:
            return 0.0
        return len(self.completions) / max(max(self.completions) - self.started, 1e-6)

    def assert_clean(self, total=None):
        c = self.counts()
        msg = json.dumps(c)
        assert c["lost"] == 0, msg
        assert c["duplicates"] == 0, msg
        assert c["mismatched"] == 0, msg
        assert c["failed"] == 0, msg
        assert c["malformed"] == 0, msg
        assert c["completed"] == c["sent"] > 0, msg
        if total is not None:
            assert c["sent"] == total and c["completed"] == total, msg
        return c


#: The worker's line as a job starts (footfall-worker --verbose, docs/worker.md).
RUN_LINE = re.compile(r" footfall-worker: job (\S+): footfall\.walk: running$", re.MULTILINE)


def executions(stream, worker_logs, reruns_allowed):
    """The stream's jobs as the workers ran them, from their logs' texts:
    {"executions": runs in all, "reruns_allowed": ..., "unexecuted": jobs
    completed that no worker logged running}. Asserts that every completed
    job was run, and that no job was run more often than the farm's own
    requeues (and the scenario's other reasons, in reruns_allowed) explain:
    a job the broker handed out twice while its first run was healthy is a
    duplicate, whether or not any client saw its second answer."""
    ids = {j.id for j in stream.jobs}
    runs = collections.Counter(m.group(1) for text in worker_logs
                               for m in RUN_LINE.finditer(text) if m.group(1) in ids)
    completed = [j for j in stream.jobs if j.result is not None]
    unexecuted = [j.id for j in completed if runs[j.id] == 0]
    reruns = sum(n - 1 for n in runs.values() if n > 1)
    record = {"executions": sum(runs.values()), "reruns_allowed": reruns_allowed,
              "unexecuted": len(unexecuted)}
    assert not unexecuted, (f"{len(unexecuted)} completed job(s) no worker logged running "
                            f"(is --verbose on?): {unexecuted[:5]}")
    twice = sorted((j, n) for j, n in runs.items() if n > 1)
    assert reruns <= reruns_allowed, (
        f"{reruns} rerun(s), more than the {reruns_allowed} the faults explain: {twice[:10]}")
    return record


def percentile(values, p):
    """The p-th percentile (nearest rank) of sorted values, or None."""
    if not values:
        return None
    k = max(0, min(len(values) - 1, int(-(-len(values) * p // 100)) - 1))
    return round(values[k], 3)


# ---------------------------------------------------------------------------
# The broker's status, on its own DEALER

def status(endpoint, ctx=None, timeout=1.0):
    """The broker's footfall.status reply as a dict, or None without an
    answer in timeout seconds."""
    ctx = ctx or zmq.Context.instance()
    s = ctx.socket(zmq.DEALER)
    s.setsockopt(zmq.LINGER, 0)
    try:
        s.connect(endpoint)
        s.send_multipart([protocol.MDP_CLIENT, protocol.REQUEST, protocol.STATUS.encode(),
                          protocol.status_request()])
        if not s.poll(int(timeout * 1000)):
            return None
        frames = s.recv_multipart()
        if len(frames) != 4 or frames[1] != protocol.FINAL:
            return None
        reply = protocol.unpack_reply(frames[3])
        return reply if reply and reply.get("ok") else None
    finally:
        s.close(linger=0)


def call(endpoint, service, body, ctx=None, timeout=10.0):
    """One request, its decoded FINAL (None without one in time)."""
    ctx = ctx or zmq.Context.instance()
    s = ctx.socket(zmq.DEALER)
    s.setsockopt(zmq.LINGER, 0)
    try:
        s.connect(endpoint)
        s.send_multipart([protocol.MDP_CLIENT, protocol.REQUEST, service.encode(), body])
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if not s.poll(50):
                continue
            frames = s.recv_multipart()
            if len(frames) == 4 and frames[1] == protocol.FINAL:
                return protocol.unpack_reply(frames[3])
        return None
    finally:
        s.close(linger=0)


def wait_for(condition, seconds, what, interval=0.02):
    """Poll condition() until true; (its value, the monotonic time it became
    true). Fails naming what after seconds."""
    deadline = time.monotonic() + seconds
    while True:
        value = condition()
        if value:
            return value, time.monotonic()
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {seconds} s waiting for {what}")
        time.sleep(interval)


# ---------------------------------------------------------------------------
# Fragments (docs/reliability.md)

def write_fragment(section, scenario, record):
    """Write $FF_RELIABILITY_OUT/<section>-<scenario>.json atomically (not
    when the variable is unset). Returns the record."""
    record = {"section": section, "scenario": scenario, **record}
    out = os.environ.get("FF_RELIABILITY_OUT")
    if out:
        directory = Path(out)
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / f"{section}-{scenario}.json"
        tmp = directory / f".{section}-{scenario}.json.{os.getpid()}.tmp"
        tmp.write_text(json.dumps(record, indent=1) + "\n")
        os.replace(tmp, path)
    return record


def fault_record(stream, detect_ms, recover_ms, note, runs, extra=None):
    """A fault scenario's fragment: the stream's counts, the runs counted at
    the source (executions()), the times and the note."""
    c = stream.counts()
    record = {"sent": c["sent"], "completed": c["completed"], "lost": c["lost"],
              "duplicates": c["duplicates"], "mismatched": c["mismatched"], **runs,
              "detect_ms": None if detect_ms is None else round(detect_ms, 1),
              "recover_ms": None if recover_ms is None else round(recover_ms, 1),
              "note": note}
    if extra:
        record.update(extra)
    return record


def stop_streams():
    """Stop every stream still running (a test that failed mid-way) and wait
    for its threads, a few seconds at most."""
    while STREAMS:
        stream = STREAMS.pop()
        stream.stop()
        for t in stream._threads:
            t.join(5)
