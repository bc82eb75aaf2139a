"""footfall.Client against a scripted broker (fake_broker.py): the faults a
real farm makes only by accident. Silence, garbage, the wrong job id, a
PARTIAL, an unknown code; a late reply; a farm whose queue is longer than
the timeout; an interrupted batch; uploads under one client name; a batch
too large to keep."""

import subprocess
import sys
import threading
import time
import tracemalloc

import pytest

from conftest import PACKAGE, until
from fake_broker import FakeBroker, body, error, final, ok_walk, partial
from footfall import BatchError, Client, FootfallError, FootfallTimeout, Terrain

TERRAIN = "ab" * 32
WALK = "footfall.walk"

# Time. A call's rules say when it must give up: timeout x attempts, a lower
# bound these tests hold exactly (ROUNDING is only the float sums' error).
# Above it a bound tells "gives up" from "hangs" or "waits once per job", and
# nothing finer, so it is that time plus MARGIN: these tests share two cores
# with ASan farms and other suites, where a thread can wait a few hundred ms
# for its turn; 3 s is several times that, and the regressions these bounds
# are for (a hang, stopped by `bounded` at 10 s; a wait per job) are far
# beyond it. What must happen "at once" is asserted by what the fake broker
# saw, not by a clock. DEADLINE: how long a test waits for something due
# within a second before it fails naming it.
ROUNDING = 1e-9
MARGIN = 3.0
DEADLINE = 10


def walk_on(endpoint, **options):
    with Client(endpoint, **options) as c:
        return c.walk(TERRAIN, "biped", format="mel")


def bounded(function, seconds=10):
    """function() in a thread, failing the test if it is still running after
    `seconds`: a regression to a hang must not hang the suite."""
    outcome = {}

    def run():
        try:
            outcome["value"] = function()
        except BaseException as e:  # handed to the test
            outcome["error"] = e
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"still running after {seconds} s: a hang"
    if "error" in outcome:
        raise outcome["error"]
    return outcome.get("value")


# ---------------------------------------------------------------------------
# Replies that are not answers


@pytest.mark.parametrize("reply", [
    lambda r: None,                                                    # accepts, never answers
    lambda r: [(0, final(r.service, b"\xc1 not msgpack"))],            # garbage
    lambda r: [(0, final(r.service, body(job="someone-else", ok=True, output=b"x",
                                          warnings=0)))],              # another job's
    lambda r: [(0, final("footfall.query", body(job=r.body["job"], ok=True, output=b"x",
                                                 warnings=0)))],      # another service's
    lambda r: [(0, final(r.service, body(v=2, job=r.body["job"], ok=True)))],  # version 2
    lambda r: [(0, partial(r.service, body(job=r.body["job"], ok=True, output=b"x",
                                            warnings=0)))],           # a PARTIAL alone
], ids=["silent", "garbage", "wrong-job", "wrong-service", "version-2", "partial-only"])
def test_what_is_not_a_reply_is_skipped_and_the_call_times_out(reply):
    with FakeBroker(reply) as farm:
        started = time.monotonic()
        with pytest.raises(FootfallTimeout) as e:
            bounded(lambda: walk_on(farm.endpoint, timeout=0.2, retries=1))
        elapsed = time.monotonic() - started
    assert 0.2 * 2 - ROUNDING <= elapsed < 0.2 * 2 + MARGIN, elapsed
    assert "after 2 attempts of 0.2 s" in e.value.message
    assert [r.body["job"] for r in farm.requests] == [farm.requests[0].body["job"]] * 2


def test_a_partial_is_skipped_and_the_final_taken():
    def reply(r):
        return [(0, partial(r.service, body(job=r.body["job"], ok=True, output=b"early",
                                            warnings=0))), (0.05, ok_walk(r, b"final"))]
    with FakeBroker(reply) as farm:
        assert walk_on(farm.endpoint, timeout=2) == b"final"


def test_an_unknown_error_code_is_internal_and_keeps_its_message():
    with FakeBroker(lambda r: [(0, error(r, "on_fire", "the rack is smoking"))]) as farm:
        with pytest.raises(FootfallError) as e:
            walk_on(farm.endpoint, timeout=2)
    assert e.value.code == "internal" and e.value.message == "on_fire: the rack is smoking"
    assert e.value.remote


def test_a_success_without_its_output_is_an_internal_error():
    reply = [lambda r: [(0, final(r.service, body(job=r.body["job"], ok=True)))],
             lambda r: [(0, final(r.service, body(job=r.body["job"], ok=True, output="text",
                                                  warnings=0)))]]
    for answer in reply:
        with FakeBroker(answer) as farm, pytest.raises(FootfallError) as e:
            walk_on(farm.endpoint, timeout=2)
        assert e.value.code == "internal" and "no output" in e.value.message


def test_query_answers_that_are_neither_hits_nor_errors_become_internal_errors():
    answers = [{"index": 3, "point": [1.0, 2.0, 3.0], "normal": [0.0, 1.0, 0.0]},
               {"index": "x", "point": 5}, {"index": 1}, [1, 2],
               {"error": {"code": "on_fire", "message": "m"}}, {"error": "bare"}]
    def answer(r):
        return [(0, final(r.service, body(job=r.body["job"], ok=True, answers=answers)))]
    with FakeBroker(answer) as farm, Client(farm.endpoint, timeout=2) as c:
        got = c.query(TERRAIN, [{"op": "snap", "p": [0, 0, 0]}] * len(answers))
    assert got[0] == {"index": 3, "point": (1.0, 2.0, 3.0), "normal": (0.0, 1.0, 0.0)}
    assert [a["error"]["code"] for a in got[1:]] == ["internal"] * 5
    assert got[4]["error"]["message"] == "on_fire: m"


# ---------------------------------------------------------------------------
# Late replies


def test_a_late_reply_is_never_taken_for_the_next_call():
    """A `has` that timed out is answered late; the next `has`, for another
    terrain, must not take that answer (job-less replies carry no id)."""
    other = "cd" * 32

    def reply(r):
        if r.body.get("op") == "has":
            late = r.body["terrain"] == TERRAIN
            return [(0.4 if late else 0.1, final(r.service, body(
                ok=True, has=late, size=100 if late else 0)))]
        return [(0, final(r.service, body(ok=True, broker={}, jobs={})))]

    def late_sent():
        return [s for s in farm.sent if s.request.body.get("terrain") == TERRAIN]
    with FakeBroker(reply) as farm, Client(farm.endpoint, timeout=0.25, retries=0) as c:
        with pytest.raises(FootfallTimeout):
            c.has_terrain(TERRAIN)
        # the next call only once the late reply has happened: a Client that
        # kept its socket would find it there, and take it
        until(late_sent, DEADLINE, "the late `has: true` to be sent")
        assert c.has_terrain(other) is False
        assert c.status() == {"broker": {}, "jobs": {}}


def test_a_reply_of_another_kind_is_not_taken_for_a_job_less_call():
    def reply(r):
        if r.service == "footfall.status":  # a `has` reply, as if it were late
            return [(0, final(r.service, body(ok=True, has=True, size=1))),
                    (0.05, final(r.service, body(ok=True, broker={"version": "x"}, jobs={})))]
    with FakeBroker(reply) as farm, Client(farm.endpoint, timeout=2) as c:
        assert c.status()["broker"] == {"version": "x"}


# ---------------------------------------------------------------------------
# A live farm with a long queue


def one_at_a_time(seconds):
    """A farm that finishes one job every `seconds`, in the order they came,
    answering a resent job (a join) when the job itself finishes."""
    finish = {}
    free = [time.monotonic()]

    def reply(r):
        if r.service != WALK:
            return None
        now = time.monotonic()
        job = r.body["job"]
        if job not in finish:
            free[0] = max(free[0], now) + seconds
            finish[job] = free[0]
        return [(max(finish[job] - now, 0), ok_walk(r, job.encode()))]
    return reply


def test_jobs_queued_longer_than_the_timeout_are_not_given_up_while_others_come_back():
    jobs = [{"terrain": TERRAIN, "rig": "biped", "format": "csv", "steps": 1 + i}
            for i in range(8)]
    with FakeBroker(one_at_a_time(0.1)) as farm:
        with Client(farm.endpoint, timeout=0.25, retries=0, in_flight=8) as c:
            results = bounded(lambda: c.batch(jobs))
        sent = [r.body["job"] for r in farm.requests]
    assert [r.decode() for r in results] == list(dict.fromkeys(sent))  # in the jobs' order
    assert len(sent) > 8  # the waiting ones were sent again, not failed


def test_a_farm_gone_mid_batch_still_fails_the_batch_at_once():
    answered = []

    def reply(r):  # two jobs answered, then silence
        if r.service == WALK and len(answered) < 2:
            answered.append(r.body["job"])
            return [(0, ok_walk(r))]
    jobs = [{"terrain": TERRAIN, "rig": "biped", "format": "csv", "steps": i} for i in range(20)]
    with FakeBroker(reply) as farm, Client(farm.endpoint, timeout=0.2, retries=1,
                                           in_flight=4) as c:
        started = time.monotonic()
        with pytest.raises(BatchError) as e:
            bounded(lambda: c.batch(jobs))
        elapsed = time.monotonic() - started
    assert len(e.value.failures) == 18
    assert all(isinstance(f, FootfallTimeout) for _, f in e.value.failures)
    # At once: the first window (4) and the two sent in the answered jobs'
    # places were all that went; the other 14 failed with them, unsent. A
    # batch that let each job wait out its own attempts would send all 20.
    sent = {r.body["job"] for r in farm.requests if r.service == WALK}
    assert len(sent) <= 4 + 2, len(sent)
    # Gone is seen one call's timeout x attempts after the farm fell silent.
    assert elapsed < 0.2 * 2 + MARGIN, elapsed


# ---------------------------------------------------------------------------
# Interrupted, closed, misused


def test_an_interrupted_batch_leaves_nothing_in_flight_on_the_client():
    def reply(r):
        if r.service == WALK:  # the first at once, the rest later
            return [(0.0 if r.count == 0 else 0.5, ok_walk(r, b"x" * 100_000))]
        return [(0, final(r.service, body(ok=True, broker={}, jobs={})))]

    def stop(done, total):
        raise KeyboardInterrupt  # as ^C would, from inside the exchange
    jobs = [{"terrain": TERRAIN, "rig": "biped", "format": "csv", "steps": i} for i in range(8)]
    with FakeBroker(reply) as farm, Client(farm.endpoint, timeout=5, in_flight=8) as c:
        threads = threading.enumerate()
        with pytest.raises(KeyboardInterrupt):
            c.batch(jobs, on_progress=stop)
        assert threading.enumerate() == threads  # the Client runs none of its own
        # their socket was closed: the 7 replies due at 0.5 s go nowhere, and
        # once the fake has sent all it scheduled, no more than those 7
        until(lambda: farm.undelivered >= 7, DEADLINE, "the 7 late replies to find no client")
        until(farm.idle, DEADLINE, "the fake broker to send every reply it scheduled")
        assert farm.undelivered == 7
        assert [s.delivered for s in farm.sent] == [True] + [False] * 7
        assert c.status() == {"broker": {}, "jobs": {}}  # and the Client goes on, on a new one


def test_a_callbacks_exception_ends_the_batch_and_propagates():
    with FakeBroker(lambda r: [(0, ok_walk(r))]) as farm, Client(farm.endpoint) as c:
        with pytest.raises(ZeroDivisionError):
            c.batch([{"terrain": TERRAIN, "rig": "biped", "format": "mel"}] * 3,
                    on_result=lambda i, r: 1 / 0)
        assert c.walk(TERRAIN, "biped", format="mel") == b"walked"


def test_ctrl_c_ends_the_command_at_once_with_130():
    with FakeBroker(lambda r: None) as farm:
        process = subprocess.Popen(
            [sys.executable, "-m", "footfall", "status", "--server", farm.endpoint,
             "--timeout", "30"], env={"PYTHONPATH": str(PACKAGE), "PATH": "/usr/bin:/bin"},
            stderr=subprocess.PIPE)
        try:
            until(lambda: farm.requests, DEADLINE, "the command to ask")
            process.send_signal(subprocess.signal.SIGINT)
            assert process.wait(timeout=5) == 130
            assert process.stderr.read().endswith(b"footfall: interrupted\n")
        finally:
            process.kill()
            process.wait()


def test_close_twice_use_after_close_and_the_with_block_on_an_exception():
    with FakeBroker(lambda r: [(0, ok_walk(r))]) as farm:
        c = Client(farm.endpoint)
        c.close()
        c.close()
        with pytest.raises(FootfallError, match="the client is closed"):
            c.walk(TERRAIN, "biped", format="mel")
        with pytest.raises(FootfallError, match="the client is closed"):
            c.upload_terrain(TERRAIN)
        with pytest.raises(RuntimeError):
            with Client(farm.endpoint) as c:
                raise RuntimeError("inside")
        with pytest.raises(FootfallError, match="the client is closed"):
            c.status()


def test_an_unclosed_client_does_not_hold_up_the_interpreters_exit():
    with FakeBroker(lambda r: None) as farm:
        script = (f"from footfall import Client\n"
                  f"c = Client({farm.endpoint!r}, timeout=0.1, retries=0)\n"
                  f"c.batch([{{'terrain': {TERRAIN!r}, 'rig': 'biped'}}] * 50, "
                  f"raise_errors=False)\n"
                  f"c._transport.socket()  # a socket open, with requests queued on it\n"
                  f"import time; print(time.monotonic())  # the exit begins\n")
        result = subprocess.run([sys.executable, "-c", script], timeout=20,
                                env={"PYTHONPATH": str(PACKAGE)}, capture_output=True)
        ended = time.monotonic()  # CLOCK_MONOTONIC: one clock for both processes
        assert result.returncode == 0, result.stderr
        # Only the exit is timed (not the start, not the batch): it has
        # nothing to wait for. One held up by the socket (LINGER -1) would
        # wait for ever, stopped by run's timeout.
        exit_took = ended - float(result.stdout.split()[-1])
        assert exit_took < MARGIN, exit_took


def test_a_bad_in_flight_is_refused_before_anything_is_sent():
    with FakeBroker(lambda r: [(0, ok_walk(r))]) as farm, Client(farm.endpoint) as c:
        for bad in (-1, 0, 10_001, 2.5, "8", True):
            with pytest.raises(FootfallError, match="in_flight"):
                bounded(lambda: c.batch([{"terrain": TERRAIN, "rig": "biped"}], in_flight=bad))
        assert farm.requests == []


# ---------------------------------------------------------------------------
# Uploads


def store(chunks):
    """A farm whose store holds nothing, and records each put."""
    def reply(r):
        op = r.body.get("op")
        if op == "has":
            return [(0, final(r.service, body(ok=True, has=False, size=0)))]
        if op == "put":
            chunks.append(r.body)
            received = r.body["offset"] + len(r.body["data"])
            return [(0, final(r.service, body(ok=True, received=received,
                                              complete=received == r.body["total"])))]
    return reply


def test_two_clients_of_one_name_upload_under_names_of_their_own():
    """The broker keeps an upload under its sender's name: two artists whose
    sessions share a name must not feed one upload (they would break it)."""
    terrain = Terrain.from_arrays([(0, 0, 0), (1, 0, 0)], [(0, 1, 0)] * 2)
    chunks = []
    with FakeBroker(store(chunks)) as farm:
        for name in ("shot042", "shot042", "x" * 64):
            with Client(farm.endpoint, client=name) as c:
                assert c.ensure_terrain(terrain) == (terrain.id, True)
    names = [chunk["client"] for chunk in chunks]
    assert len(set(names)) == 3 and names[0].startswith("shot042.")
    assert names[2].startswith("x" * 51 + ".") and len(names[2]) == 64


def test_an_upload_is_the_canonical_file_in_chunks_made_from_the_samples(tmp_path):
    import numpy as np
    rng = np.random.default_rng(5)
    terrain = Terrain.from_arrays(rng.uniform(-9, 9, (50_000, 3)), rng.normal(size=(50_000, 3)))
    chunks = []
    with FakeBroker(store(chunks)) as farm:
        with Client(farm.endpoint) as c:
            sent = []
            c.upload_terrain(terrain, on_progress=lambda done, total: sent.append((done, total)))
    data = b"".join(chunk["data"] for chunk in chunks)
    assert data == terrain.to_binary() and len(data) == terrain.binary_size
    assert [chunk["offset"] for chunk in chunks] == [0] + [d for d, _ in sent[:-1]]
    for offset, length in ((0, 7), (10, 20), (16, 24), (17, 1), (len(data) - 40, 100)):
        assert terrain.binary_chunk(offset, length) == data[offset:offset + length]


# ---------------------------------------------------------------------------
# A batch too large to keep


def test_a_streamed_batch_holds_only_what_is_in_flight():
    """With on_result, what a batch holds must not grow with its length: each
    job's request is made when it goes and dropped when it is answered."""
    def reply(r):
        if r.service == WALK:
            return [(0, ok_walk(r, b"x"))]

    def peak(count):
        jobs = [{"terrain": TERRAIN, "rig": "spider", "format": "csv", "steps": i % 90}
                for i in range(count)]
        got = []
        tracemalloc.start()
        try:
            c.batch(jobs, on_result=lambda i, r: got.append(r), raw=True)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
            assert len(got) == count
    with FakeBroker(reply, keep=False) as farm, Client(farm.endpoint, timeout=5) as c:
        small, large = peak(300), peak(2300)
    # 2,000 jobs more: a list slot each is all (a spider's request is 1.3 kB)
    assert large - small < 200_000, (small, large)
