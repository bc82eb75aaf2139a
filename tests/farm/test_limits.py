"""Issue 5's new limits, with real processes: steps per walk job and
queries per batch, on the broker (--max-steps, --max-queries: refused
too_large before the job is queued, naming the limit and its value) and on
the worker (--max-steps, --max-queries: its decoder's limits). Raw MDP/0.2
requests, so the codes and messages are the broker's own; the footfall
command's exit code (65) for the same refusal.

Each test starts its own broker (and worker) on a free loopback port; every
wait has a deadline.
"""

import json

import msgpack

from conftest import run, until

# How long a refusal "at once" is awaited (s). The broker refuses these jobs
# before queueing them; the tests that await them start no worker, and a
# queued job is never expired, so one queued instead would never be
# answered: a reply at all, and an empty queue after it, are what show
# "refused before queueing", not the clock. The round trip takes
# milliseconds (the 8 MB batch about 0.1 s); 5 s is the margin for the
# ASan broker on two shared, loaded cores; a broker that queued the job
# would not answer late but never.
AT_ONCE = 5


def terrain_id(path):
    return json.loads(run(["terrain", "info", path]).stdout)["id"]


def walk(job, terrain, steps):
    rig = run(["rig", "template", "biped"]).stdout.decode()
    return {"v": 1, "job": job, "terrain": terrain, "rig": rig, "format": "json",
            "params": {"steps": steps}}


def queries(job, terrain, count):
    return {"v": 1, "job": job, "terrain": terrain,
            "queries": [{"op": "snap", "p": [0.1 * i, 1.0, 0.0]} for i in range(count)]}


def test_the_broker_refuses_too_many_steps_before_queueing(farm, terrains, clients):
    farm.start_broker("--max-steps", 10)  # no worker: a job it takes stays queued
    run(["upload", terrains["small"], "--server", farm.endpoint])
    tid = terrain_id(terrains["small"])
    c = clients(farm.endpoint)
    reply = c.ask("footfall.walk", walk("eleven", tid, 11), AT_ONCE)
    assert reply is not None, f"no refusal within {AT_ONCE} s"
    assert reply["ok"] is False and reply["job"] == "eleven"
    assert reply["error"]["code"] == "too_large"
    assert "params.steps: 11" in reply["error"]["message"]
    assert "--max-steps 10" in reply["error"]["message"]
    # Not even for an unknown terrain does it look further: the limit first.
    reply = c.ask("footfall.walk", walk("unknown", "0" * 64, 5000))
    assert reply["error"]["code"] == "too_large"
    status = farm.status()
    assert status["jobs"]["queued"] == 0 and status["jobs"]["rejected_busy"] == 0
    # At the limit it is queued (and waits for a worker).
    c.send("footfall.walk", msgpack.packb(walk("ten", tid, 10)))
    until(lambda: farm.status()["jobs"]["queued"] == 1, 10, "the ten-step walk to be queued")
    # The footfall command: the farm refused, exit 65, the limit named.
    result = run(["walk", "--terrain", terrains["small"], "--rig", "biped", "--steps", 12,
                  "--server", farm.endpoint, "--timeout", 5], check=False)
    assert result.returncode == 65, result.stderr
    assert b"too_large" in result.stderr and b"--max-steps 10" in result.stderr


def test_the_broker_refuses_too_many_queries_before_queueing(farm, terrains, clients):
    farm.start_broker("--max-queries", 5)
    run(["upload", terrains["small"], "--server", farm.endpoint])
    tid = terrain_id(terrains["small"])
    c = clients(farm.endpoint)
    reply = c.ask("footfall.query", queries("six", tid, 6))
    assert reply["ok"] is False and reply["job"] == "six"
    assert reply["error"]["code"] == "too_large"
    assert "queries: 6 in one batch" in reply["error"]["message"]
    assert "--max-queries 5" in reply["error"]["message"]
    # A huge declared batch is refused from its header alone, at once.
    big = queries("huge", tid, 1)
    big["queries"] = big["queries"] * 200000
    reply = c.ask("footfall.query", big, AT_ONCE)
    assert reply is not None, f"no refusal of the huge batch within {AT_ONCE} s"
    assert reply["error"]["code"] == "too_large"
    assert "queries: 200000" in reply["error"]["message"]
    assert farm.status()["jobs"]["queued"] == 0
    c.send("footfall.query", msgpack.packb(queries("five", tid, 5)))
    until(lambda: farm.status()["jobs"]["queued"] == 1, 10, "the five-query batch to be queued")


def test_the_workers_limits_are_its_decoders(farm, terrains, clients):
    farm.start_broker()
    farm.start_worker(1, "--max-steps", 10, "--max-queries", 3)
    farm.wait_for_workers(1)
    run(["upload", terrains["small"], "--server", farm.endpoint])
    tid = terrain_id(terrains["small"])
    c = clients(farm.endpoint)
    reply = c.ask("footfall.walk", walk("w-eleven", tid, 11), 30)
    assert reply["ok"] is False and reply["error"]["code"] == "too_large", reply
    assert "params.steps: 11" in reply["error"]["message"]
    assert "(10)" in reply["error"]["message"]
    reply = c.ask("footfall.walk", walk("w-ten", tid, 10), 30)
    assert reply["ok"] is True, reply
    reply = c.ask("footfall.query", queries("w-four", tid, 4), 30)
    assert reply["ok"] is False and reply["error"]["code"] == "too_large", reply
    assert "queries" in reply["error"]["message"]
    reply = c.ask("footfall.query", queries("w-three", tid, 3), 30)
    assert reply["ok"] is True and len(reply["answers"]) == 3, reply
    # The worker stays: the refusals were answers, not failures.
    assert [w["connections"] for w in farm.status()["workers"]] == [1]


def test_limit_options_are_checked(tmp_path):
    from conftest import BROKER, WORKER
    import subprocess
    for args, fragment in (([BROKER, "--data", tmp_path, "--max-steps", "100001"], "--max-steps"),
                           ([BROKER, "--data", tmp_path, "--max-queries", "0"], "--max-queries"),
                           ([BROKER, "--data", tmp_path, "--max-steps", "-1"], "--max-steps"),
                           ([WORKER, "--max-steps", "100001"], "--max-steps"),
                           ([WORKER, "--max-queries", "0"], "--max-queries"),
                           ([WORKER, "--max-queries"], "--max-queries needs a value")):
        result = subprocess.run([str(a) for a in args], capture_output=True, timeout=30)
        assert result.returncode == 64 and fragment in result.stderr.decode(), \
            (args, result.stderr)
