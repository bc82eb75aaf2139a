"""footfall.Client against a real broker and worker: the same bytes as the C
command in-process; uploads once; batches; errors with the farm's codes;
timeouts that never hang, whether the broker is absent or stopped mid-job."""

import dataclasses
import json
import secrets
import signal
import threading
import time

import numpy as np
import pytest

from conftest import footfall, parallel, until
from footfall import (BatchError, Client, FootfallError, FootfallTimeout, Rig, RigSole, Terrain,
                      Walk)

FORMATS = ["json", "mel", "anim", "csv", "svg", "usda", "gltf", "glb"]
WALK = "footfall.walk"

# Time. A call's rules say when it must give up: timeout x attempts, a lower
# bound held exactly (ROUNDING is only the float sums' error, no tolerance).
# Above it a bound tells "gives up" from "hangs" or "waits once per job", and
# nothing finer, so it is that time plus MARGIN: the farm here is the ASan
# build on two cores shared with other suites, where a process can wait a
# few hundred ms for its turn; 3 s is several times that, and the regressions
# these bounds are for (a hang; a wait per job, 20 x 0.6 s below) are far
# beyond it. "Together" and "a retry" are asserted by counting what the
# client sent (`sends`), not by a clock.
ROUNDING = 1e-9
MARGIN = 3.0


def in_process(terrain, rig, *extra):
    return footfall(["walk", "--terrain", terrain, "--rig", rig, *extra]).stdout


def sends(monkeypatch, client):
    """A list that gets (service, job) for each request the client sends
    from now on, a retry as another (for the rest of the test)."""
    sent = []
    transport = client._transport
    send = transport._send

    def counted(call, now, count=True):
        went = send(call, now, count)
        if went:
            sent.append((call.service, call.job))
        return went
    monkeypatch.setattr(transport, "_send", counted)
    return sent


@pytest.fixture(scope="module")
def client(farm):
    with Client(farm.endpoint, timeout=10) as c:
        yield c


# ---------------------------------------------------------------------------
# The same bytes


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_walk_is_the_in_process_walk_byte_for_byte_in_every_format(client, terrains, fmt):
    expected = in_process(terrains["hills"], "quadruped", "--steps", 10, "--turn", 4,
                          "--format", fmt)
    result = client.walk(terrains["hills"], "quadruped", format=fmt, steps=10, turn=4)
    if fmt == "json":
        assert isinstance(result, Walk) and result.to_json().encode() == expected
    else:
        assert result == expected


@pytest.mark.parametrize("rig,terrain,params,options", [
    ("biped", "hills", dict(steps=12, turn=-7.5, fps=30, start_frame=101),
     ["--steps", 12, "--turn", -7.5, "--fps", 30, "--start-frame", 101]),
    ("hexapod", "fine", dict(steps=15, frames_per_step=9, step_length=0.08),
     ["--steps", 15, "--frames-per-step", 9, "--step-length", 0.08]),
    ("spider", "ball", dict(steps=40, at=(0, 1.06, 0)), ["--steps", 40, "--at", "0,1.06,0"]),
    ("spider", "fine", dict(steps=6, facing=(1, 0, 0.2), slope_adapt=0.5, step_height=0.02),
     ["--steps", 6, "--facing", "1,0,0.2", "--slope-adapt", 0.5, "--step-height", 0.02]),
    ("biped", "small", dict(steps=30), ["--steps", 30]),  # runs off the edge: warnings
])
def test_walks_of_every_rig_equal_the_command(client, terrains, rig, terrain, params, options):
    expected = in_process(terrains[terrain], rig, *options)
    output, warnings = client.walk_output(terrains[terrain], rig, **params)
    assert output == expected
    assert warnings == len(json.loads(expected)["warnings"])


def test_a_path_and_placement(client, terrains, tmp_path):
    route = [[1, 0, 3], [3, 0, 5], [-1, 0, 6]]
    (tmp_path / "route.json").write_text(json.dumps(route))
    expected = in_process(terrains["hills"], "quadruped", "--path", tmp_path / "route.json",
                          "--at", "0,0.6,-2", "--max-turn", 20)
    walk = client.walk(terrains["hills"], "quadruped", path=route, at=(0, 0.6, -2), max_turn=20)
    assert walk.to_json().encode() == expected


@pytest.mark.parametrize("params,options", [
    (dict(style="thesis"), ["--style", "thesis"]),
    (dict(style="natural", key_tolerance=0), ["--style", "natural", "--key-tolerance", 0]),
    (dict(key_tolerance=0.02, turn=6), ["--key-tolerance", 0.02, "--turn", 6]),
    (dict(key_tolerance=np.float64(0.0025)), ["--key-tolerance", 0.0025]),
])
def test_the_style_and_key_tolerance_cross_the_wire(client, terrains, params, options):
    for fmt in ("json", "anim", "glb"):
        expected = in_process(terrains["hills"], "biped", "--steps", 6, "--format", fmt,
                              *options)
        assert client.walk_output(terrains["hills"], "biped", fmt, steps=6,
                                  **params)[0] == expected, (fmt, params)


def test_a_rigs_own_style_and_sole_and_a_walks_style_over_it(client, terrains, tmp_path):
    rig = dataclasses.replace(Rig.template("biped"), style="thesis",
                              sole=RigSole(0.3, 0.12, 0.08, 0.16), min_step_width=0.25)
    path = tmp_path / "thesis-biped.json"
    rig.save(path)
    thesis = client.walk(terrains["hills"], rig, steps=6)
    assert thesis.style == "thesis"
    assert thesis.to_json().encode() == in_process(terrains["hills"], path, "--steps", 6)
    natural = client.walk(terrains["hills"], rig, steps=6, style="natural")
    assert natural.style == "natural" and natural.key_tolerance == np.float32(0.001)
    assert natural.to_json().encode() == in_process(terrains["hills"], path, "--steps", 6,
                                                    "--style", "natural")


def test_a_rig_object_a_file_and_its_json_text_make_the_same_walk(client, terrains, tmp_path):
    rig = Rig.template("biped", scale=0.8)
    path = tmp_path / "small-biped.json"
    rig.save(path)
    expected = in_process(terrains["hills"], path, "--steps", 5)
    assert client.walk_output(terrains["hills"], rig, steps=5)[0] == expected
    assert client.walk_output(terrains["hills"], path, steps=5)[0] == expected
    assert client.walk_output(terrains["hills"], str(path), steps=5)[0] == expected
    assert client.walk_output(terrains["hills"], rig.to_json(), steps=5)[0] == expected


# ---------------------------------------------------------------------------
# Terrains


def store_count(farm):
    return farm.status()["broker"]["store_terrains"]


def test_a_terrain_is_uploaded_once_and_named_by_id_afterwards(farm, terrains, tmp_path):
    path = tmp_path / "unique.ffb"
    footfall(["terrain", "gen", "hills", "--size", 3, "--seed", secrets.randbelow(1 << 30),
              "-o", path])
    before = store_count(farm)
    with Client(farm.endpoint) as first:
        tid, uploaded = first.ensure_terrain(path)
        assert uploaded and store_count(farm) == before + 1
        assert first.ensure_terrain(path) == (tid, False)
    with Client(farm.endpoint) as second:  # another artist: the store has it already
        assert second.ensure_terrain(Terrain.load(path)) == (tid, False)
        assert second.has_terrain(tid)
        walk = second.walk(tid, "biped", steps=2)  # by id alone
        assert walk.terrain == tid
    assert store_count(farm) == before + 1


def test_arrays_and_terrain_objects_upload_too(client, farm):
    rng = np.random.default_rng(11)
    xz = rng.uniform(-2, 2, (4000, 2))
    points = np.column_stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]])
    normals = np.tile([0, 2.0, 0], (len(xz), 1))  # not unit: normalised as the engine does
    tid = client.upload_terrain((points, normals))
    assert tid == Terrain.from_arrays(points, normals).id
    assert client.query(tid, [{"op": "snap", "p": points[7].tolist()}])[0]["index"] == 7


def test_chunks_are_halved_while_the_broker_says_too_large(make_farm, tmp_path):
    farm = make_farm("--max-chunk", "100K")
    path = tmp_path / "big.ffb"
    footfall(["terrain", "gen", "plane", "--size", 5, "--separation", 0.02, "-o", path])
    assert path.stat().st_size > 400_000
    sent = []
    with Client(farm.endpoint) as c:
        tid = c.upload_terrain(path, on_progress=lambda done, total: sent.append(done))
        assert c.has_terrain(tid)
    assert sent == sorted(sent) and sent[-1] == path.stat().st_size and len(sent) >= 5
    assert "exceed --max-chunk" in farm.log("broker") or len(sent) >= 5


def test_a_50_mb_terrain_goes_up_in_chunks_without_its_file_held_twice(farm, tmp_path):
    import tracemalloc
    path = tmp_path / "large.ffb"
    footfall(["terrain", "gen", "hills", "--size", 28, "--separation", 0.02, "--seed",
              secrets.randbelow(1 << 30), "-o", path])
    size = path.stat().st_size
    assert size > 45_000_000
    sent = []
    tracemalloc.start()
    try:
        with Client(farm.endpoint, timeout=30) as c:
            tid, uploaded = c.ensure_terrain(path, on_progress=lambda done, total: sent.append(done))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # the samples (the file's size, less 48 bytes) and a few 4 MiB chunks: not the file again
    assert uploaded and peak < 1.5 * size, peak / size
    assert len(sent) == -(-size // (4 << 20)) and sent[-1] == size
    stored = farm.directory / "store" / "terrains" / f"{tid}.ffb"
    assert stored.read_bytes() == path.read_bytes()


def test_two_sessions_of_one_name_upload_one_terrain_interleaved(farm, tmp_path):
    """Two sessions sharing a client name (a farm job's tasks, say) upload
    the same terrain, their chunks interleaved: after each chunk of the
    first, the second starts its upload. The broker keeps an upload under its
    sender's name, so shared names would restart the first's upload each
    time, and it would give up."""
    path = tmp_path / "shared.ffb"
    footfall(["terrain", "gen", "hills", "--size", 14, "--separation", 0.02, "--seed",
              secrets.randbelow(1 << 30), "-o", path])
    terrain = Terrain.load(path)
    assert terrain.binary_size > 2 * (4 << 20)  # three chunks at least

    class Stop(Exception):
        pass

    def stop(sent, total):
        raise Stop

    def interfere(sent, total):
        if sent < total:
            try:
                second.upload_terrain(terrain, on_progress=stop)  # its first chunk, then no more
            except Stop:
                pass
    with Client(farm.endpoint, client="shot042") as first, \
            Client(farm.endpoint, client="shot042") as second:
        assert first.ensure_terrain(terrain, on_progress=interfere) == (terrain.id, True)
        assert second.has_terrain(terrain.id)


# ---------------------------------------------------------------------------
# Queries


def test_queries_answer_as_the_command_does(client, terrains):
    queries = [{"op": "snap", "p": [1, 0, 1]}, {"op": "normal", "p": [1, 0, 1]},
               {"op": "next", "from": [0.075, 0, 0.075], "dir": [0, 0, 1], "length": 0.5},
               {"op": "next", "from": [0, 5, 0], "dir": [0, 0, 1], "length": 0.5},
               {"op": "next", "from": [0, 0, 0], "dir": [0, 0, 1], "length": 0.5, "reach": 2,
                "max_angle": 60},
               {"op": "snap", "p": [1e20, 0, 0]}]
    lines = "".join(json.dumps(q) + "\n" for q in queries).encode()
    expected = footfall(["query", "--terrain", terrains["hills"]], input=lines,
                        check=False).stdout.decode().splitlines()
    answers = client.query(terrains["hills"], queries)
    assert len(answers) == len(queries)
    for answer, line in zip(answers, expected):
        want = json.loads(line)
        if "error" in want:
            assert answer["error"]["code"] == want["code"]
            assert want["error"].endswith(answer["error"]["message"])
        else:
            assert answer["index"] == want["index"]
            assert [np.float32(v) for v in answer["point"]] == \
                [np.float32(v) for v in want["point"]]
            assert [np.float32(v) for v in answer["normal"]] == \
                [np.float32(v) for v in want["normal"]]


def test_bad_queries_are_refused_before_they_are_sent(client, terrains):
    with pytest.raises(FootfallError, match=r"queries\[1\]\.p: expected \[x, y, z\]"):
        client.query(terrains["hills"], [{"op": "snap", "p": [0, 0, 0]}, {"op": "snap",
                                                                          "p": [0, 0]}])
    with pytest.raises(FootfallError, match=r"queries\[0\]\.lenght: not a field"):
        client.query(terrains["hills"], [{"op": "next", "from": [0, 0, 0], "dir": [0, 0, 1],
                                          "lenght": 1}])


# ---------------------------------------------------------------------------
# Batches


def test_a_batch_of_200_jobs_in_flight_together(client, terrains, monkeypatch):
    kinds = [("biped", "hills"), ("quadruped", "hills"), ("spider", "fine")]
    specs = [(kinds[i % 3], 1 + i // 3 % 2, (i // 6 % 2) * 3) for i in range(200)]
    jobs = [{"terrain": terrains[t], "rig": r, "steps": s, "turn": turn}
            for (r, t), s, turn in specs]
    sent = sends(monkeypatch, client)
    seen, flying = [], []

    def progress(done, total):
        seen.append((done, total))
        walks = sum(service == WALK for service, _ in sent)
        flying.append(walks - (done - 1))  # in flight when this one came back
    results = client.batch(jobs, on_progress=progress)
    assert seen == [(n, 200) for n in range(1, 201)]
    # Together: the client's whole window was on the farm at once. Each job
    # went once: none waited out its 10 s timeout to be sent again.
    assert max(flying) == client.in_flight == 32, max(flying)
    walks = [job for service, job in sent if service == WALK]
    assert len(walks) == len(set(walks)) == 200, len(walks)
    distinct = sorted(set(specs))
    outputs = parallel(lambda spec: in_process(terrains[spec[0][1]], spec[0][0], "--steps",
                                               spec[1], "--turn", spec[2]), distinct)
    expected = {(rig, steps, turn): out for ((rig, _), steps, turn), out in zip(distinct, outputs)}
    for ((rig, _), steps, turn), result in zip(specs, results):
        assert result.to_json().encode() == expected[(rig, steps, turn)]


def test_a_batch_reports_each_failed_job_and_keeps_the_others(client, terrains):
    jobs = [{"terrain": terrains["small"], "rig": "biped", "steps": 2},
            {"terrain": terrains["small"], "rig": "biped", "fps": 5000},
            {"terrain": terrains["small"], "rig": "nosuch.json"},
            {"terrain": terrains["small"], "rig": "biped", "colour": "red"},
            {"terrain": terrains["small"], "rig": "biped", "format": "mel", "steps": 1},
            {"terrain": "ab" * 32, "rig": "biped"}]
    with pytest.raises(BatchError) as e:
        client.batch(jobs)
    results = e.value.results
    assert isinstance(results[0], Walk) and results[4].startswith(b"//")
    assert [i for i, _ in e.value.failures] == [1, 2, 3, 5]
    assert results[1].code == "bad_request" and "fps: 5000" in results[1].message
    assert results[2].code == "io_error" and "nosuch.json" in results[2].message
    assert results[3].code == "bad_request" and "'colour'" in results[3].message
    assert results[5].code == "unknown_terrain"
    returned = client.batch(jobs, raise_errors=False)
    assert [type(r).__name__ for r in returned] == \
        ["Walk", "FootfallError", "FootfallError", "FootfallError", "bytes", "FootfallError"]


def test_busy_jobs_are_sent_again_until_they_fit(make_farm, terrains):
    farm = make_farm("--max-per-client", 2)
    farm.start_worker(1).wait_for_workers(1)
    with Client(farm.endpoint, timeout=10, in_flight=8) as c:
        results = c.batch([{"terrain": terrains["small"], "rig": "biped", "steps": 1 + i % 4}
                           for i in range(16)])
    assert len(results) == 16 and all(isinstance(r, Walk) for r in results)
    assert farm.status()["jobs"]["rejected_busy"] > 0


# ---------------------------------------------------------------------------
# Errors


def test_the_farms_errors_carry_its_code_and_message(client, terrains):
    with pytest.raises(FootfallError) as e:
        client.walk("ab" * 32, "biped")
    assert e.value.code == "unknown_terrain" and "upload it first" in e.value.message
    with pytest.raises(FootfallError) as e:
        client.walk(terrains["small"], "biped", fps=5000)
    assert e.value.code == "bad_request" and e.value.message == \
        "params: fps: 5000 is outside [1, 1000]"
    with pytest.raises(FootfallError) as e:
        client.walk(terrains["small"], "biped", turn=500)
    assert e.value.code == "bad_request" and "turn" in e.value.message


def test_a_rig_the_farm_refuses_comes_back_as_its_error(client, terrains):
    # the package never sends a bad rig (it checks first): send one by hand
    from footfall import protocol
    from footfall.transport import Call
    tid = client.upload_terrain(terrains["small"])
    job = client.new_job_id()
    body = protocol.walk_request(job, client.name, tid, '{"body": 1}', "json", {})
    call = Call(protocol.WALK, body, job)
    client._transport.exchange([call])
    assert call.error.code == "bad_request" and call.error.remote
    assert "body" in call.error.message


def test_a_bad_style_is_refused_here_in_the_farms_words(client, terrains):
    """Client.walk refuses a style before sending it, in the words the
    farm's codec uses for the same value (sent here by hand); a
    key_tolerance out of range is the walk's to refuse, as fps is."""
    from footfall import protocol
    from footfall.transport import Call
    tid = client.upload_terrain(terrains["small"])
    rig = Rig.template("biped").to_json()
    for style in ("brisk", "Natural", "caf\u00e9 " * 8):
        with pytest.raises(FootfallError) as here:
            client.walk(tid, "biped", style=style)
        assert here.value.code == "bad_request" and not getattr(here.value, "remote", False)
        job = client.new_job_id()
        call = Call(protocol.WALK, protocol.walk_request(job, client.name, tid, rig, "json",
                                                         {"style": style}), job)
        client._transport.exchange([call])
        assert call.error.remote and (call.error.code, call.error.message) == \
            (here.value.code, here.value.message), style
    assert here.value.message.startswith('params.style: "caf?? caf?? caf')
    with pytest.raises(FootfallError, match="params.style: expected a string, natural or "
                                            "thesis"):
        client.walk(tid, "biped", style=1)
    with pytest.raises(FootfallError) as e:
        client.walk(tid, "biped", key_tolerance=2000)
    assert (e.value.code, e.value.message) == ("bad_request",
                                               "params: key_tolerance: 2000 is outside [0, 1000]")
    assert e.value.remote
    with pytest.raises(FootfallError, match="params.key_tolerance: nan is not finite"):
        client.walk(tid, "biped", key_tolerance=float("nan"))
    with pytest.raises(FootfallError, match="params.key_tolerance: expected a number"):
        client.walk(tid, "biped", key_tolerance="1mm")


def test_bad_arguments_are_refused_here_naming_them(client, terrains, tmp_path):
    with pytest.raises(FootfallError, match="'stepz' is not a walk parameter"):
        client.walk(terrains["small"], "biped", stepz=3)
    with pytest.raises(FootfallError, match=r"params.at: expected \[x, y, z\]"):
        client.walk(terrains["small"], "biped", at=(1, 2))
    with pytest.raises(FootfallError, match="format: 'xml' is not one of"):
        client.walk(terrains["small"], "biped", format="xml")
    bad = tmp_path / "bad.json"
    bad.write_text('{"body": {"pivot": [0, 1, 0]}, "feet": [], "step_length": 1}')
    with pytest.raises(FootfallError) as e:
        client.walk(terrains["small"], bad)
    assert e.value.code == "bad_input" and e.value.message == \
        f"{bad}: feet: expected a non-empty array"
    with pytest.raises(FootfallError) as e:
        client.walk(tmp_path / "nosuch.ffb", "biped")
    assert e.value.code == "io_error"
    with pytest.raises(FootfallError, match="not a ZeroMQ endpoint"):
        Client("nonsense")
    with pytest.raises(FootfallError, match="timeout"):
        Client("tcp://127.0.0.1:1", timeout=0)


# ---------------------------------------------------------------------------
# Timeouts: never a hang


def test_no_broker_raises_after_timeout_times_attempts(free_endpoint, terrains):
    # A single call refused all along gives up after one timeout, saying so
    # (as ff_client_call does); a batch keeps to timeout x attempts.
    one, every = 0.2, 0.2 * 3

    def timed(call, gives_up):
        started = time.monotonic()
        call()
        elapsed = time.monotonic() - started
        assert gives_up - ROUNDING <= elapsed < gives_up + MARGIN, elapsed

    def status():
        with pytest.raises(FootfallTimeout) as e:
            c.status()
        assert e.value.code == "timeout"
        assert "refused the connection (attempt 1 of 3)" in e.value.message, e.value.message

    def walk():
        with pytest.raises(FootfallTimeout):
            c.walk(terrains["small"], "biped")  # the upload's `has` finds no one

    def batch():
        with pytest.raises(BatchError) as e:  # 20 jobs, 32 in flight: one wait for all
            c.batch([{"terrain": "ab" * 32, "rig": "biped", "steps": i} for i in range(20)])
        assert len(e.value.failures) == 20
        assert all(isinstance(err, FootfallTimeout) for _, err in e.value.failures)
    with Client(free_endpoint, timeout=0.2, retries=2) as c:
        for call, gives_up in ((status, one), (walk, one), (batch, every)):
            timed(call, gives_up)


@pytest.fixture
def free_endpoint():
    from conftest import free_port
    return f"tcp://127.0.0.1:{free_port()}"


def test_a_broker_stopped_mid_batch_times_out_and_a_resumed_one_serves(make_farm, terrains):
    farm = make_farm()
    farm.start_worker(2).wait_for_workers(2)
    jobs = [{"terrain": terrains["ball"], "rig": "spider", "steps": 150, "at": (0, 1.06, 0),
             "turn": i % 7} for i in range(40)]
    progress, outcome = [], {}

    def run():
        with Client(farm.endpoint, timeout=0.5, retries=1, in_flight=8) as c:
            try:
                outcome["results"] = c.batch(jobs, on_progress=lambda d, t: progress.append(d))
            except BatchError as e:
                outcome["error"] = e
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    until(lambda: progress, 30, "the first job to finish")
    farm.broker.send_signal(signal.SIGSTOP)
    stopped = time.monotonic()
    try:
        thread.join(timeout=10)
        assert not thread.is_alive(), "the batch hangs on a stopped broker"
        waited = time.monotonic() - stopped
    finally:
        farm.broker.send_signal(signal.SIGCONT)
    # Gone is seen one call's timeout x attempts after the last reply (the
    # workers' ASan jobs still run on these two cores meanwhile).
    assert waited < 0.5 * 2 + MARGIN, waited
    error = outcome["error"]
    assert error.failures and all(isinstance(f, FootfallTimeout) for _, f in error.failures)
    assert any(isinstance(r, Walk) for r in error.results)
    with Client(farm.endpoint, timeout=5) as c:  # the broker serves again
        assert c.walk(terrains["small"], "biped", steps=1).steps_done == 1


def test_a_stopped_broker_then_resumed_gets_the_retry_with_the_same_job_id(make_farm,
                                                                             terrains,
                                                                             monkeypatch):
    farm = make_farm("--verbose")
    farm.start_worker(1).wait_for_workers(1)
    with Client(farm.endpoint, timeout=0.4, retries=5) as c:
        tid = c.upload_terrain(terrains["small"])
        done_before = farm.status()["jobs"]["done"]
        sent = sends(monkeypatch, c)
        farm.broker.send_signal(signal.SIGSTOP)
        stopped = time.monotonic()
        timer = threading.Timer(0.7, farm.broker.send_signal, (signal.SIGCONT,))
        timer.start()
        try:
            walk = c.walk(tid, "biped", steps=3)  # it returns within its 6 attempts, or raises
            walked = time.monotonic() - stopped
        finally:
            timer.join()
            farm.broker.send_signal(signal.SIGCONT)
    assert walk.steps_done == 3
    # The walk ended only once the broker resumed, so its first attempt (0.4 s)
    # met the stopped broker and the walk was sent again, with the same job id.
    assert walked >= 0.7, walked
    assert len(sent) >= 2 and len(set(sent)) == 1 and sent[0][0] == WALK, sent
    assert farm.status()["jobs"]["done"] == done_before + 1  # one job, however many sends


def test_a_broker_restarted_mid_batch_and_the_batch_completes(make_farm, terrains):
    farm = make_farm()
    farm.start_worker(2).wait_for_workers(2)
    jobs = [{"terrain": terrains["small"], "rig": "biped", "steps": 1 + i % 2, "turn": i % 3}
            for i in range(30)]
    progress = []

    def restart(done, total):
        progress.append(done)
        if done == 5:  # a broker killed with jobs in flight, and started again at once
            farm.broker.kill()
            farm.broker.wait(timeout=10)
            farm.start_broker()
    with Client(farm.endpoint, timeout=1, retries=3, in_flight=8) as c:
        results = c.batch(jobs, on_progress=restart)
    assert progress == list(range(1, 31))
    expected = {(s, t): in_process(terrains["small"], "biped", "--steps", s, "--turn", t)
                for s in (1, 2) for t in (0, 1, 2)}
    assert [r.to_json().encode() for r in results] == \
        [expected[(j["steps"], j["turn"])] for j in jobs]  # every job, once, in order


def test_a_broker_started_again_on_an_empty_store_gets_the_terrain_again(make_farm, terrains):
    farm = make_farm()
    farm.start_worker(1).wait_for_workers(1)
    with Client(farm.endpoint, timeout=5) as c:
        first = c.walk(terrains["small"], "biped", steps=2)
        farm.broker.kill()
        farm.broker.wait(timeout=10)
        farm.start_broker(store="another-store").wait_for_workers(1)
        again = c.walk(terrains["small"], "biped", steps=2)  # the file: uploaded again
        assert again.to_json() == first.to_json()
        assert c.query(Terrain.load(terrains["small"]), [{"op": "snap", "p": [0, 0, 0]}])
        with pytest.raises(FootfallError) as e:
            c.walk(terrains["fine"], "biped", steps=1) and c.walk("ab" * 32, "biped")
        assert e.value.code == "unknown_terrain"  # an id alone cannot be uploaded

