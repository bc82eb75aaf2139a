"""The broker's promises, tested with real processes and raw MDP/0.2 traffic:
bounded queues answer `busy` at once; one client's big batch does not starve
another's single walk; a job id sent twice runs once and both requests are
answered; a silent (stopped) worker's job goes elsewhere and its late reply is
dropped; SIGTERM finishes the work in flight, refuses new work and exits 0.

Each test starts its own broker and workers on free loopback ports (the
`farm` fixture); every wait has a deadline.
"""

import functools
import json
import signal
import subprocess
import time

import msgpack
import zmq

from conftest import FOOTFALL, run, until

# How long a reply "at once" is awaited (s). The test that uses it starts no
# worker, and the broker never expires a queued job, so a job it queued
# instead of refusing would never be answered: a reply at all, and the queue
# not grown, are what show "refused at once", not the clock. The round trip
# takes milliseconds; 5 s is the margin for the ASan broker on two shared,
# loaded cores; a broker that held the job would not answer late but never.
AT_ONCE = 5


def terrain_id(path):
    return json.loads(run(["terrain", "info", path]).stdout)["id"]


@functools.lru_cache(maxsize=None)
def rig_text(name="biped"):
    return run(["rig", "template", name]).stdout.decode()


def walk_body(job, terrain, steps=8, client=None, turn=0):
    params = {"steps": steps}
    if turn:
        params["turn"] = turn  # round and round: a long walk that stays on a small terrain
    body = {"v": 1, "job": job, "terrain": terrain, "rig": rig_text(), "format": "json",
            "params": params}
    if client:
        body["client"] = client
    return msgpack.packb(body)


def test_past_max_queue_a_request_is_busy_at_once_and_the_cli_exits_75(farm, terrains,
                                                                        clients):
    farm.start_broker("--max-queue", 3)  # no workers: every job stays queued
    run(["upload", terrains["small"], "--server", farm.endpoint])
    tid = terrain_id(terrains["small"])
    c = clients(farm.endpoint)
    for i in range(3):
        c.send("footfall.walk", walk_body(f"queued-{i}", tid))
    until(lambda: farm.status()["jobs"]["queued"] == 3, 10, "three jobs queued")
    c.send("footfall.walk", walk_body("one-too-many", tid))
    reply = c.final(AT_ONCE)
    assert reply is not None, f"no reply to the fourth job within {AT_ONCE} s"
    assert reply["ok"] is False and reply["job"] == "one-too-many"
    assert reply["error"]["code"] == "busy"
    assert "queue" in reply["error"]["message"]
    jobs = farm.status()["jobs"]
    assert jobs["queued"] == 3 and jobs["rejected_busy"] == 1, jobs  # refused, not queued
    result = run(["walk", "--terrain", terrains["small"], "--rig", "biped", "--server",
                  farm.endpoint, "--timeout", 5], check=False)
    assert result.returncode == 75, result.stderr
    assert b"busy" in result.stderr
    assert farm.status()["jobs"]["rejected_busy"] >= 2
    assert farm.status()["jobs"]["queued"] == 3  # the queue did not grow


def test_a_big_batch_does_not_starve_another_clients_single_walk(farm, terrains, clients):
    farm.start_broker()
    farm.start_worker(threads=1)  # one job at a time: the queue is where fairness shows
    farm.wait_for_workers(1)
    run(["upload", terrains["plane"], "--server", farm.endpoint])
    tid = terrain_id(terrains["plane"])
    batch = clients(farm.endpoint)
    total = 200
    for i in range(total):
        batch.send("footfall.walk", walk_body(f"batch-{i}", tid, steps=1000, client="farm-batch",
                                       turn=10))
    until(lambda: farm.status()["jobs"]["queued"] >= total // 2, 20, "the batch queued")
    interactive = run(["walk", "--terrain", terrains["plane"], "--rig", "biped", "--steps", 8,
                       "--server", farm.endpoint, "--timeout", 60])
    assert interactive.stdout.startswith(b"{")
    # The single walk was served while most of the batch still waited.
    status = farm.status()
    waiting = [c for c in status["clients"] if c["client"] == "farm-batch"]
    assert waiting and waiting[0]["queued"] >= total // 4, status["clients"]
    answered = 0
    while answered < total:
        reply = batch.final(60)
        assert reply is not None, f"only {answered} of {total} batch jobs answered"
        assert reply["ok"], reply
        answered += 1


def test_a_job_sent_twice_runs_once_and_both_requests_are_answered(farm, terrains, clients):
    farm.start_broker()
    run(["upload", terrains["small"], "--server", farm.endpoint])
    tid = terrain_id(terrains["small"])
    first, second = clients(farm.endpoint), clients(farm.endpoint)
    body = walk_body("the-same-job", tid, steps=6)
    first.send("footfall.walk", body)
    second.send("footfall.walk", body)  # a retry, say, from a new socket
    until(lambda: farm.status()["jobs"]["queued"] >= 1, 10, "the job queued")
    assert farm.status()["jobs"]["queued"] == 1  # joined, not queued twice
    farm.start_worker(threads=2)
    a, b = first.final(30), second.final(30)
    assert a and b and a["ok"] and b["ok"]
    assert a["output"] == b["output"]
    assert first.final(1) is None and second.final(1) is None  # one FINAL each
    assert farm.status()["jobs"]["done"] == 1
    # The same id for another request is a conflict, not a cached answer.
    first.send("footfall.walk", walk_body("the-same-job", tid, steps=7))
    conflict = first.final(10)
    assert conflict["ok"] is False and conflict["error"]["code"] == "job_conflict"


def test_a_stopped_worker_has_its_job_done_elsewhere_and_rejoins(farm, clients, tmp_path):
    farm.start_broker()  # heartbeat 250 ms, liveness 4: silent 1 s is gone
    slow = farm.start_worker(threads=1)
    farm.wait_for_workers(1)
    big = tmp_path / "big.ffb"  # fetching and building it takes long enough to stop the worker
    run(["terrain", "gen", "hills", "--size", 60, "--separation", 0.05, "-o", big])
    run(["upload", big, "--server", farm.endpoint])
    c = clients(farm.endpoint)
    c.send("footfall.walk", walk_body("stopped-mid-job", terrain_id(big), steps=5))
    until(lambda: farm.status()["jobs"]["running"] == 1, 20, "the job to start")
    slow.send_signal(signal.SIGSTOP)
    try:
        until(lambda: "silent too long" in farm.log("broker"), 20, "the broker to see silence")
        farm.start_worker(threads=1)
        reply = c.final(90)
        assert reply and reply["ok"] and reply["job"] == "stopped-mid-job", reply
    finally:
        slow.send_signal(signal.SIGCONT)
    # The stopped worker wakes, finds the broker silent, connects again and
    # finishes its old job's build; no second FINAL reaches the client.
    until(lambda: "built" in farm.log("worker0"), 90, "the woken worker to finish its build")
    farm.wait_for_workers(2)
    assert c.final(2) is None
    status = farm.status()
    assert status["jobs"]["done"] == 1 and status["jobs"]["requeued"] >= 1
    assert slow.poll() is None


class FakeWorker:
    """An MDP/0.2 worker on the wire, to misbehave exactly when told."""

    def __init__(self, endpoint):
        self.socket = zmq.Context.instance().socket(zmq.DEALER)
        self.socket.linger = 0
        self.socket.connect(endpoint)
        self.socket.send_multipart([b"MDPW02", b"\x01", b"footfall.worker"])

    def request(self, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.socket.poll(100):
                frames = self.socket.recv_multipart()
                if frames[1] == b"\x02":
                    return frames
        return None

    def final(self, address, body):
        report = msgpack.packb({"v": 1, "worker": "fake", "threads": 1, "cache_bytes": 0,
                                "cache_limit": 0, "cached": []})
        self.socket.send_multipart([b"MDPW02", b"\x04", address, b"", body, report])

    def disconnected(self, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.socket.poll(100) and self.socket.recv_multipart()[1] == b"\x06":
                return True
        return False


def test_a_silent_workers_late_final_is_dropped_and_the_client_answered_once(farm, terrains,
                                                                            clients):
    farm.start_broker()
    run(["upload", terrains["small"], "--server", farm.endpoint])
    fake = FakeWorker(farm.endpoint)
    c = clients(farm.endpoint)
    c.send("footfall.walk", walk_body("late-reply", terrain_id(terrains["small"]), steps=4))
    request = fake.request()
    assert request is not None, "the fake worker got no job"
    assert request[4] == b"footfall.walk"
    # Silent past liveness (no heartbeats): declared dead, the job requeued.
    until(lambda: "silent too long" in farm.log("broker"), 20, "the broker to see silence")
    farm.start_worker(threads=1)
    reply = c.final(30)
    assert reply and reply["ok"], reply
    # Now the late FINAL, claiming another output: dropped, DISCONNECT back.
    forged = msgpack.packb({"v": 1, "job": "late-reply", "ok": True, "output": b"not this",
                            "warnings": 0})
    fake.final(request[2], forged)
    assert fake.disconnected(), "the late worker was not sent DISCONNECT"
    until(lambda: "its FINAL is dropped" in farm.log("broker"), 10, "the late FINAL's log line")
    assert c.final(2) is None
    assert farm.status()["jobs"]["done"] == 1
    fake.socket.close()


def test_sigterm_finishes_work_in_flight_refuses_new_work_and_exits_0(farm, clients,
                                                                      tmp_path):
    farm.start_broker("--drain-timeout", 60000)
    farm.start_worker(threads=1)
    farm.wait_for_workers(1)
    big = tmp_path / "big.ffb"
    run(["terrain", "gen", "hills", "--size", 80, "--separation", 0.05, "-o", big])
    run(["upload", big, "--server", farm.endpoint])
    c = clients(farm.endpoint)
    c.send("footfall.walk", walk_body("in-flight", terrain_id(big), steps=5))
    until(lambda: farm.status()["jobs"]["running"] == 1, 20, "the job to start")
    farm.broker.send_signal(signal.SIGTERM)
    late = clients(farm.endpoint)
    late.send("footfall.walk", walk_body("too-late", terrain_id(big), steps=5))
    refused = late.final(10)
    assert refused and refused["ok"] is False, refused
    assert refused["error"]["code"] == "shutting_down"
    done = c.final(60)
    assert done and done["ok"] and done["job"] == "in-flight", done
    assert farm.broker.wait(timeout=60) == 0
    assert "disconnected" in farm.log("broker")
