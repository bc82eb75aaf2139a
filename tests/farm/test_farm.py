"""The farm, end to end: real broker and worker processes on loopback.

Remote output equals in-process output byte for byte; the terrain is uploaded
once; many clients at once; a worker killed mid-job and a broker restarted
mid-batch, with every job answered once and right; affinity; a corrupt upload
refused; malformed traffic answered or dropped while others are served; a
broker that is gone is a clear error after the timeout.
"""

import concurrent.futures
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import msgpack
import pytest
import zmq

from conftest import FOOTFALL, run, until


def walk_args(terrain, rig="biped", steps=8, *extra):
    return ["walk", "--terrain", terrain, "--rig", rig, "--steps", steps, *extra]


def local(args):
    return run(args).stdout


def remote(farm, args, *extra):
    return run(args + ["--server", farm.endpoint, *extra]).stdout


@pytest.fixture
def running(farm):
    farm.start_broker()
    farm.start_worker(threads=2)
    farm.start_worker(threads=1)
    farm.wait_for_workers(3)
    return farm


# ---------------------------------------------------------------------------
# The same bytes

@pytest.mark.parametrize("fmt", ["json", "mel", "anim", "csv", "svg", "usda", "gltf", "glb"])
def test_remote_walk_is_the_in_process_walk_byte_for_byte(running, terrains, fmt):
    args = walk_args(terrains["hills"], "biped", 10, "--turn", "4", "--format", fmt)
    assert remote(running, args) == local(args)


def test_remote_walk_with_a_path_and_placement_matches(running, terrains, tmp_path):
    path = tmp_path / "route.json"
    path.write_text(json.dumps({"waypoints": [[1, 0, 3], [3, 0, 5]]}))
    args = walk_args(terrains["plane"], "quadruped", 40, "--path", path, "--at", "0,0.6,-2",
                     "--facing", "0.2,0,1")
    assert remote(running, args) == local(args)


@pytest.mark.parametrize("options", [
    ["--style", "thesis"],
    ["--style", "natural"],
    ["--key-tolerance", "0"],
    ["--style", "natural", "--key-tolerance", "0.02", "--turn", "-9"],
    ["--style", "thesis", "--key-tolerance", "0.5"],  # (a thesis walk has no tolerance)
])
def test_the_style_and_key_tolerance_make_the_same_walk_on_the_farm(running, terrains, options):
    for fmt in ("json", "mel", "gltf"):
        args = walk_args(terrains["hills"], "quadruped", 6, "--format", fmt, *options)
        assert remote(running, args) == local(args), (fmt, options)


def test_a_rigs_style_is_the_farms_too_and_a_walks_style_overrides_it(running, terrains,
                                                                      tmp_path):
    rig = json.loads(run(["rig", "template", "biped"]).stdout)
    rig["style"] = "thesis"
    rig["sole"] = {"length": 0.3, "width": 0.12, "heel": 0.08, "ball": 0.16}
    rig["min_step_width"] = 0.25
    path = tmp_path / "thesis-biped.json"
    path.write_text(json.dumps(rig))
    walks = {}
    for options in ([], ["--style", "natural"]):
        args = walk_args(terrains["hills"], path, 6, *options)
        walks[len(options)] = remote(running, args)
        assert walks[len(options)] == local(args), options
    assert b'"style"' not in walks[0] and b'"style": "natural"' in walks[2]


def test_a_bad_style_or_key_tolerance_is_named(running, terrains):
    """On the command line before anything is sent; a tolerance out of
    range sent by hand, by the walk on the farm; a style the wire has no
    name for, by the codec."""
    for option, message in ((["--style", "brisk"], "--style: 'brisk' is not a style (natural "
                                                   "or thesis)"),
                            (["--key-tolerance", "2000"], "--key-tolerance: 2000 is outside "
                                                          "[0, 1000]"),
                            (["--key-tolerance", "-1e-3"], "--key-tolerance: -0.001 is outside "
                                                           "[0, 1000]")):
        result = run(walk_args(terrains["small"], "biped", 2, *option,
                               "--server", running.endpoint), check=False)
        assert result.returncode == 64 and message in result.stderr.decode(), option
    tid = run(["upload", terrains["small"], "--server", running.endpoint]).stdout.split()[0]
    rig = run(["rig", "template", "biped"]).stdout.decode()
    for key, value, message in (("key_tolerance", 2000, "params: key_tolerance: 2000 is outside "
                                                        "[0, 1000]"),
                                ("style", "brisk", 'params.style: "brisk" is not one of '
                                                   "natural, thesis"),
                                ("style", 1, "params.style: expected str, found int")):
        body = msgpack.packb({"v": 1, "job": f"bad-{key}-{value}", "terrain": tid.decode(),
                              "rig": rig, "format": "json", "params": {key: value}})
        reply = msgpack.unpackb(walk_request(running, body))
        assert reply["ok"] is False and reply["error"] == {"code": "bad_request",
                                                           "message": message}, reply


def test_remote_query_answers_are_the_in_process_answers(running, terrains):
    lines = ['{"op":"snap","p":[0.3,2,0.1]}',
             '{"op":"next","from":[0,0.5,0],"dir":[0,0,1],"length":0.6}',
             '{"op":"normal","p":[1,0,1]}',
             '{"op":"next","from":[0,0.5,0],"dir":[0,1,0],"length":0.6}',  # parallel: error
             'not json',
             '',
             '{"op":"snap","p":[1e30,0,0]}']
    stdin = ("\n".join(lines) + "\n").encode()
    args = ["query", "--terrain", terrains["hills"]]
    here = run(args, input=stdin, check=False)
    there = run(args + ["--server", running.endpoint], input=stdin, check=False)
    assert there.stdout == here.stdout
    assert there.returncode == here.returncode == 65  # some lines failed, in both


def test_the_terrain_is_uploaded_once_and_shared(running, terrains):
    first = run(["upload", terrains["small"], "--server", running.endpoint]).stdout.decode()
    second = run(["upload", terrains["small"], "--server", running.endpoint]).stdout.decode()
    assert "(uploaded)" in first
    assert "already in the farm's store" in second
    stored = list((running.data).rglob("*.ffb"))
    assert any(first.split()[0] in p.name for p in stored)


def test_an_upload_fits_a_broker_with_smaller_chunks(farm, terrains):
    # The client sends 1 MiB chunks; this broker takes 256 KiB: the client halves its
    # chunks on too_large instead of failing, and the terrain is stored whole.
    farm.start_broker("--max-chunk", 256 << 10, "--max-unsent", (256 << 10) + 4096)
    assert os.path.getsize(terrains["hills"]) > 1 << 20
    result = run(["upload", terrains["hills"], "--server", farm.endpoint])
    assert b"(uploaded)" in result.stdout
    assert farm.status()["broker"]["store_terrains"] == 1


# ---------------------------------------------------------------------------
# Many at once

def test_many_concurrent_clients_get_right_answers(running, terrains):
    args = [walk_args(terrains["hills"], "biped", 6 + i % 5, "--turn", i % 7) for i in range(24)]
    expected = [local(a) for a in args]
    with concurrent.futures.ThreadPoolExecutor(max_workers=12) as pool:
        got = list(pool.map(lambda a: remote(running, a), args))
    assert got == expected


def test_batch_writes_every_job_and_skips_them_on_a_second_run(running, terrains, tmp_path):
    jobs = tmp_path / "jobs.jsonl"
    out = tmp_path / "out"
    lines = []
    for i in range(30):
        lines.append(json.dumps({"terrain": str(terrains["hills"]), "rig": "biped",
                                 "out": f"walk{i}.json", "steps": 5 + i % 4, "turn": i}))
    jobs.write_text("\n".join(lines) + "\n")
    result = run(["batch", jobs, "--server", running.endpoint, "-o", out, "--in-flight", 8])
    assert b"30 written, 0 skipped" in result.stderr
    for i in range(30):
        expected = local(walk_args(terrains["hills"], "biped", 5 + i % 4, "--turn", i))
        assert (out / f"walk{i}.json").read_bytes() == expected
    again = run(["batch", jobs, "--server", running.endpoint, "-o", out])
    assert b"0 written, 30 skipped" in again.stderr
    # Outputs lost after the first run are written again: the next run is a
    # new process (a new default client name), and its jobs, under the same
    # ids, are the same requests, answered from the broker's results rather
    # than refused as conflicts.
    for i in (3, 17):
        (out / f"walk{i}.json").unlink()
    third = run(["batch", jobs, "--server", running.endpoint, "-o", out])
    assert b"2 written, 28 skipped" in third.stderr, third.stderr.decode()
    for i in (3, 17):
        expected = local(walk_args(terrains["hills"], "biped", 5 + i % 4, "--turn", i))
        assert (out / f"walk{i}.json").read_bytes() == expected


def test_a_batch_queued_longer_than_its_timeouts_completes_on_a_live_farm(farm, terrains,
                                                                          tmp_path):
    # One worker thread, 24 long walks, and attempts of 1 s: the last jobs
    # wait in the broker's queue far longer than all their attempts put
    # together. The farm answers other jobs all the while, so their resends
    # use up no attempt, and every job completes, once. The thesis style:
    # each walk must come back within the attempts' 3 s (the batch's one
    # clock: a broker silent that long is taken as gone), and a natural walk
    # of 6000 steps takes the sanitizer build longer than that.
    farm.start_broker()
    farm.start_worker(threads=1)
    farm.wait_for_workers(1)
    jobs = tmp_path / "jobs.jsonl"
    out = tmp_path / "out"
    count = 24
    jobs.write_text("".join(json.dumps({"terrain": str(terrains["hills"]), "rig": "biped",
                                        "out": f"w{i}.csv", "steps": 6000, "turn": 15 + i,
                                        "style": "thesis"})
                            + "\n" for i in range(count)))
    result = run(["batch", jobs, "--server", farm.endpoint, "-o", out, "--in-flight", count,
                  "--timeout", 1, "--retries", 2], check=False)
    assert result.returncode == 0, result.stderr.decode()
    assert f"{count} written, 0 skipped".encode() in result.stderr
    for i in (0, count - 1):
        expected = local(walk_args(terrains["hills"], "biped", 6000, "--turn", 15 + i,
                                   "--format", "csv", "--style", "thesis"))
        assert (out / f"w{i}.csv").read_bytes() == expected
    assert farm.status()["jobs"]["done"] == count  # each ran once


def test_a_batch_on_a_farm_that_stays_busy_ends(farm, terrains, tmp_path):
    # No worker and a queue of one: the first job waits in the queue, the
    # second is answered busy again and again. The busy one is given up after
    # its attempts' time. The queued one fails alone when its attempts hear
    # nothing (exit 65); or, when the busy answers kept it alive until the
    # broker fell silent, the batch gives up on it a timeout x attempts after
    # the last answer, saying so once (exit 69). It does not retry forever.
    farm.start_broker("--max-queue", 1)
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("".join(json.dumps({"terrain": str(terrains["plane"]), "rig": "biped",
                                        "out": f"w{i}.json", "steps": 2}) + "\n"
                            for i in range(2)))
    result = run(["batch", jobs, "--server", farm.endpoint, "-o", tmp_path / "out",
                  "--timeout", 0.3, "--retries", 1], check=False, timeout=60)
    stderr = result.stderr.decode()
    assert "0 written" in stderr and "2 failed" in stderr, stderr
    assert "busy for" in stderr, stderr
    silent = stderr.count(f"the broker at {farm.endpoint} has answered nothing for")
    if result.returncode == 69:
        assert silent == 1 and "not done: the broker is silent" in stderr, stderr
    else:
        assert result.returncode == 65 and silent == 0, stderr
        assert "no reply after 2 attempts" in stderr, stderr


def test_batch_reports_bad_lines_and_goes_on(running, terrains, tmp_path):
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("\n".join([
        json.dumps({"terrain": str(terrains["small"]), "rig": "biped", "out": "good.json"}),
        "{not json",
        json.dumps({"terrain": str(terrains["small"]), "rig": "biped", "steps": -4,
                    "out": "bad.json"}),
        json.dumps({"terrain": str(terrains["small"]), "rig": "biped", "colour": "red"}),
    ]) + "\n")
    result = run(["batch", jobs, "--server", running.endpoint, "-o", tmp_path / "out"],
                 check=False)
    assert result.returncode == 65
    err = result.stderr.decode()
    assert "1 written" in err and "3 failed" in err
    assert "line 2" in err and "line 3" in err and "line 4" in err and "colour" in err
    assert (tmp_path / "out" / "good.json").is_file()


def test_batch_lines_take_the_style_and_key_tolerance(running, terrains, tmp_path):
    hills = str(terrains["hills"])
    good = [({"style": "thesis", "out": "t.json"}, ["--style", "thesis"]),
            ({"style": "natural", "key_tolerance": 0, "out": "n.mel"},
             ["--style", "natural", "--key-tolerance", "0", "--format", "mel"]),
            ({"key_tolerance": 0.01, "turn": 5, "out": "k.json"},
             ["--key-tolerance", "0.01", "--turn", "5"])]
    bad = [({"style": "brisk"}, "\"style\": 'brisk' is not natural or thesis"),
           ({"style": 1}, "\"style\" is not a job key, or not of its type"),
           ({"key_tolerance": "1mm"}, "\"key_tolerance\" is not a job key, or not of its type"),
           ({"key_tolerance": 2000}, "bad_request: params: key_tolerance: 2000 is outside "
                                     "[0, 1000]")]
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("".join(json.dumps(dict(line, terrain=hills, rig="biped", steps=5)) + "\n"
                            for line, _ in good + bad))
    result = run(["batch", jobs, "--server", running.endpoint, "-o", tmp_path / "out"],
                 check=False)
    assert result.returncode == 65
    err = result.stderr.decode()
    assert "3 written, 0 skipped (already there), 4 failed" in err, err
    for line, options in good:
        expected = local(walk_args(hills, "biped", 5, *options))
        assert (tmp_path / "out" / line["out"]).read_bytes() == expected, line
    for number, (_, message) in enumerate(bad, len(good) + 1):
        assert any(row.startswith(f"  line {number}") and row.endswith(message)
                   for row in err.splitlines()), (number, message, err)


# ---------------------------------------------------------------------------
# Failures

def test_a_worker_killed_mid_job_has_its_job_done_elsewhere(farm, tmp_path):
    farm.start_broker()
    victim = farm.start_worker(threads=1)
    farm.wait_for_workers(1)
    # A large new terrain: the first job fetches and builds it, long enough
    # to kill the worker in the middle.
    big = tmp_path / "big.ffb"
    run(["terrain", "gen", "hills", "--size", 60, "--separation", 0.05, "-o", big])
    run(["upload", big, "--server", farm.endpoint])
    args = walk_args(big, "biped", 6)
    client = subprocess.Popen([str(FOOTFALL)] + [str(a) for a in args]
                              + ["--server", farm.endpoint, "--timeout", "30"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    until(lambda: (farm.status() or {}).get("jobs", {}).get("running", 0) >= 1, 20,
          "the job to start on the first worker")
    victim.send_signal(signal.SIGKILL)
    farm.start_worker(threads=1)
    out, err = client.communicate(timeout=120)
    assert client.returncode == 0, err.decode()
    assert out == local(args)
    status = farm.status()
    assert status["jobs"]["requeued"] >= 1
    assert status["jobs"]["done"] == 1  # answered once


def test_the_broker_restarted_mid_batch_the_batch_completes(farm, terrains, tmp_path):
    farm.start_broker()
    farm.start_worker(threads=2)
    farm.wait_for_workers(2)
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("\n".join(json.dumps({"terrain": str(terrains["plane"]), "rig": "biped",
                                          "out": f"w{i}.json", "steps": 400 + i})
                              for i in range(40)) + "\n")
    out = tmp_path / "out"
    batch = subprocess.Popen([str(FOOTFALL), "batch", str(jobs), "--server", farm.endpoint,
                              "-o", str(out), "--in-flight", "4", "--timeout", "2", "--retries",
                              "20"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    until(lambda: len(list(out.glob("*.json"))) >= 3 if out.exists() else False, 60,
          "the first outputs")
    farm.broker.send_signal(signal.SIGKILL)
    farm.broker.wait(timeout=10)
    farm.start_broker()  # same port, same store
    stdout, stderr = batch.communicate(timeout=300)
    assert batch.returncode == 0, stderr.decode()
    assert b"40 written" in stderr or b"failed" not in stderr
    for i in range(40):
        expected = local(walk_args(terrains["plane"], "biped", 400 + i))
        assert (out / f"w{i}.json").read_bytes() == expected
    # the store survived the restart
    again = run(["upload", terrains["plane"], "--server", farm.endpoint]).stdout.decode()
    assert "already in the farm's store" in again


def test_a_broker_that_is_gone_is_a_clear_error_after_the_timeout(terrains, tmp_path):
    from conftest import free_port
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    started = time.monotonic()
    result = run(walk_args(terrains["small"]) + ["--server", endpoint, "--timeout", 0.5,
                                                 "--retries", 1], check=False)
    took = time.monotonic() - started
    assert result.returncode == 69
    assert b"refused the connection" in result.stderr and endpoint.encode() in result.stderr
    assert took < 10


def test_a_timeout_below_a_millisecond_is_not_the_default(terrains):
    # 0.0004 s rounds up to 1 ms; rounding to 0 once meant ff_client's 10 s default.
    from conftest import free_port
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    started = time.monotonic()
    result = run(walk_args(terrains["small"]) + ["--server", endpoint, "--timeout", 0.0004,
                                                 "--retries", 0], check=False)
    assert result.returncode == 69
    assert time.monotonic() - started < 5


# ---------------------------------------------------------------------------
# Affinity and status

def test_the_second_job_on_a_terrain_hits_the_cache(running, terrains):
    remote(running, walk_args(terrains["hills"], "biped", 4))
    before = running.status()["cache"]
    remote(running, walk_args(terrains["hills"], "biped", 5))
    after = running.status()["cache"]
    assert after["hits"] == before["hits"] + 1
    holders = [w for w in running.status()["workers"]
               if any(len(t) == 64 for t in w["cached"])]
    assert holders, "no worker reports holding the terrain"


def test_status_prints_a_table_and_json(running):
    table = run(["status", "--server", running.endpoint]).stdout.decode()
    assert "worker" in table and "jobs" in table and "cache" in table
    data = running.status()
    assert set(data) >= {"broker", "jobs", "cache", "workers"}
    assert sum(w["threads"] for w in data["workers"]) == 3


# ---------------------------------------------------------------------------
# Bad traffic, straight on the wire

def mdp_request(socket, service, body):
    socket.send_multipart([b"MDPC02", b"\x01", service.encode(), body])


def mdp_final(socket, timeout_ms=5000):
    if not socket.poll(timeout_ms):
        return None
    return socket.recv_multipart()


def walk_request(farm, body):
    """A footfall.walk body sent as it is; the reply's body."""
    s = zmq.Context.instance().socket(zmq.DEALER)
    s.linger = 0
    s.connect(farm.endpoint)
    try:
        mdp_request(s, "footfall.walk", body)
        reply = mdp_final(s, 30000)
        assert reply is not None, "no reply"
        return reply[3]
    finally:
        s.close()


def test_a_corrupt_upload_is_refused_and_not_stored(running, terrains):
    data = bytearray(Path(terrains["small"]).read_bytes())
    terrain_id = data[-32:].hex()
    data[40] ^= 0x01  # one bit of one record: the bytes no longer hash to the id
    context = zmq.Context.instance()
    s = context.socket(zmq.DEALER)
    s.linger = 0
    s.connect(running.endpoint)
    body = msgpack.packb({"v": 1, "op": "put", "terrain": terrain_id, "offset": 0,
                          "total": len(data), "data": bytes(data)})
    mdp_request(s, "footfall.terrain", body)
    reply = msgpack.unpackb(mdp_final(s)[3])
    assert reply["ok"] is False and reply["error"]["code"] == "bad_request"
    mdp_request(s, "footfall.terrain", msgpack.packb({"v": 1, "op": "has",
                                                      "terrain": terrain_id}))
    assert msgpack.unpackb(mdp_final(s)[3])["has"] is False
    s.close()


def test_malformed_traffic_is_answered_or_dropped_and_others_are_served(running, terrains):
    context = zmq.Context.instance()
    bad = context.socket(zmq.DEALER)
    bad.linger = 0
    bad.connect(running.endpoint)
    garbage = [
        [b"hello"],
        [b"MDPC01", b"\x01", b"footfall.walk", b"x"],
        [b"MDPC02", b"\x09", b"footfall.walk", b"x"],
        [b"MDPC02", b"\x01"],
        [b"MDPC02", b"\x01", b"footfall.walk", b"\xc1\xff\x00"],
        [b"MDPC02", b"\x01", b"footfall.walk", msgpack.packb({"v": 99, "job": "a"})],
        [b"MDPC02", b"\x01", b"footfall.walk", msgpack.packb([1, 2, 3])],
        [b"MDPC02", b"\x01", b"no.such.service", msgpack.packb({"v": 1})],
        [b"MDPW02", b"\x04", b"addr", b"", b"x", b"y"],  # a FINAL from a stranger
        [b"MDPC02", b"\x01", b"footfall.query",
         msgpack.packb({"v": 1, "job": "q1", "terrain": "0" * 64, "queries": []})],
    ]
    for frames in garbage:
        bad.send_multipart(frames)
    # well-formed requests with bad bodies are answered with errors...
    codes = []
    while True:
        reply = mdp_final(bad, 2000)
        if reply is None:
            break
        if len(reply) == 4 and reply[0] == b"MDPC02":
            codes.append(msgpack.unpackb(reply[3]).get("error", {}).get("code"))
    assert "bad_request" in codes or "unsupported_version" in codes
    assert "unknown_service" in codes
    # ...and a good client is still served, the broker still up
    args = walk_args(terrains["small"], "biped", 3)
    assert remote(running, args) == local(args)
    assert running.broker.poll() is None
    bad.close()


def test_mmi_service_answers(running):
    context = zmq.Context.instance()
    s = context.socket(zmq.DEALER)
    s.linger = 0
    s.connect(running.endpoint)
    for service, expect in (("footfall.walk", b"200"), ("footfall.status", b"200"),
                            ("nothing.here", b"404")):
        mdp_request(s, "mmi.service", service.encode())
        reply = mdp_final(s)
        assert reply[3] == expect, service
    s.close()
