"""Malformed traffic at a live farm (issue 5, §3): every case of the corpus
(corpus.py) is sent to a running footfall-broker, as a client or as a
worker, or at a running footfall-worker from a fake broker, and gets the
outcome the protocol promises: an error reply naming what was wrong, or a
drop with a log line where MDP says so. All the while a bystander client's
walks complete, byte for byte the in-process walks. At the end the broker
and the worker are alive and answer, and stop cleanly (exit 0, no sanitizer
report); the figures go to the fragment malformed-corpus.json.
"""

import json
import os
import signal
import time

import msgpack
import pytest
import zmq
from zmq.utils.monitor import recv_monitor_message

import corpus
from conftest import (FOOTFALL, HEARTBEAT_MS, LIVENESS, MAX_MESSAGE, SCALE, WORKER, footfall,
                      free_port, unpack, until, write_fragment)

LIVENESS_S = HEARTBEAT_MS * LIVENESS / 1000

CODES = {"bad_request", "unsupported_version", "unknown_service", "unknown_terrain", "too_large",
         "busy", "no_foothold", "job_conflict", "shutting_down", "internal"}
REPLY_S = 15.0   # a reply comes within this (ASan builds, a loaded machine)
QUIET_MS = 150   # after a drop is logged, nothing arrives within this

# Cases whose promised outcome the C code does not give (yet): name -> why.
# Each stays in the corpus as a strict xfail, so it is reported, and the
# suite fails when it is fixed (remove it here then).
KNOWN_BUGS = {
    # None today. Found by this suite and fixed (broker, 2026-12-14):
    # service/invalid_utf8 (the unknown_service message quoted the name's
    # bytes raw: not UTF-8), lying_worker/final_ok_without_output and
    # lying_worker/final_{ok,error}_for_another_job (a FINAL body was only
    # peeked at: a success without output, or a reply naming another job,
    # reached the client and the results cache).
}


def _build_corpus():
    """The corpus is parametrized at collection, so it is built from a
    terrain made here the way the session's is made (generation is
    deterministic: the same id; the first case checks it)."""
    import subprocess
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        path = f"{d}/plane.ffb"
        subprocess.run([str(FOOTFALL), "terrain", "gen", "plane", "--size", "4", "--separation",
                        "0.1", "-o", path], check=True, capture_output=True, timeout=60)
        tid = json.loads(subprocess.run([str(FOOTFALL), "terrain", "info", path], check=True,
                                        capture_output=True, timeout=60).stdout)["id"]
        rig = subprocess.run([str(FOOTFALL), "rig", "template", "biped"], check=True,
                             capture_output=True, timeout=60).stdout.decode()
        with open(path, "rb") as f:
            data = f.read()
    return corpus.build(tid, rig, data), tid


try:
    _CORPUS, _CORPUS_TID = _build_corpus()
except Exception as e:  # reported by the first test, not as a collection crash
    _CORPUS, _CORPUS_TID, _CORPUS_ERROR = [], None, e
else:
    _CORPUS_ERROR = None


def _noted(case):
    """True for a case that makes the broker write a peer log line (paced)."""
    return (case["expect"][0] in ("drop", "flood", "disconnect", "kept") or case.get("noted")
            or case["target"] == "liar")


def _run_order(cases):
    """The cases interleaved, those that make the broker log spread among
    the others, so the pacing of log lines costs no time of its own. The
    same order every run."""
    noted = [c for c in cases if _noted(c)]
    others = [c for c in cases if not _noted(c)]
    out, step = [], max(1, len(others) // max(1, len(noted)))
    while noted or others:
        if noted:
            out.append(noted.pop(0))
        out.extend(others[:step])
        del others[:step]
    return out


def _params():
    out = []
    for case in _run_order(_CORPUS):
        marks = []
        if case["name"] in KNOWN_BUGS:
            marks.append(pytest.mark.xfail(strict=True, reason=KNOWN_BUGS[case["name"]]))
        out.append(pytest.param(case, id=case["name"], marks=marks))
    return out


# ---------------------------------------------------------------------------
# Sockets

_serial = [0]


def _dealer(suite, prefix=b"hx"):
    _serial[0] += 1
    rid = prefix + b"%05d" % _serial[0]
    s = suite.context.socket(zmq.DEALER)
    s.linger = 0
    s.setsockopt(zmq.ROUTING_ID, rid)
    s.connect(suite.farm.endpoint)
    return s, rid.hex().upper()


def _recv(s, seconds):
    if not s.poll(int(seconds * 1000)):
        return None
    return s.recv_multipart()


def _check_error(case, body, code, words, job):
    reply = unpack(body)
    assert isinstance(reply, dict), (case["name"], reply)
    assert reply.get("v") == 1 and reply.get("ok") is False, (case["name"], reply)
    error = reply.get("error") or {}
    assert error.get("code") == code, (case["name"], code, error)
    message = error.get("message", "")
    assert isinstance(message, str) and 0 < len(message.encode()) <= 511, (case["name"], error)
    for w in words:
        assert w in message, (case["name"], f"the message should name {w!r}", message)
    assert reply.get("job") == job, (case["name"], "job", job, reply.get("job"))
    return f"{code}: {message}"


def _check_answers(case, body, codes):
    reply = unpack(body)
    assert reply.get("v") == 1 and reply.get("ok") is True, (case["name"], reply)
    answers = reply["answers"]
    assert len(answers) == len(codes), (case["name"], answers)
    for answer, code in zip(answers, codes):
        if code is None:
            assert "point" in answer and "normal" in answer, (case["name"], answer)
        else:
            assert answer.get("error", {}).get("code") == code, (case["name"], code, answer)
            assert answer["error"].get("message"), (case["name"], answer)
    return f"ok: {len(answers)} answers"


def _status_answers(suite):
    """A new connection is served: footfall.status, raw, on a fresh socket."""
    s, _ = _dealer(suite, b"hs")
    try:
        s.send_multipart([corpus.MDPC, corpus.REQ, corpus.STATUS, msgpack.packb({"v": 1})])
        frames = _recv(s, REPLY_S)
        return frames is not None and unpack(frames[3]).get("ok") is True
    finally:
        s.close()


# ---------------------------------------------------------------------------
# Runners, one per target

def run_client(suite, case):
    expect = case["expect"]
    kind = expect[0]
    s, hexid = _dealer(suite)
    monitor = s.get_monitor_socket(zmq.EVENT_DISCONNECTED) if kind == "closed" else None
    log = suite.farm.broker_log
    start = log.size()
    try:
        if kind in ("drop", "flood") or case.get("noted"):
            suite.pacer.wait()
        for frames in case["send"]:
            s.send_multipart(frames)
        if kind == "error":
            frames = _recv(s, REPLY_S)
            assert frames is not None, (case["name"], "no reply")
            service = case["send"][0][2]
            assert frames[:3] == [corpus.MDPC, b"\x03", service], (case["name"], frames[:3])
            assert len(frames) == 4, (case["name"], len(frames))
            return "answered", _check_error(case, frames[3], *expect[1:])
        if kind == "answers":
            frames = _recv(s, REPLY_S)
            assert frames is not None and len(frames) == 4, (case["name"], frames)
            assert frames[:3] == [corpus.MDPC, b"\x03", corpus.QUERY], (case["name"], frames[:3])
            return "answered", _check_answers(case, frames[3], expect[1])
        if kind == "mmi":
            frames = _recv(s, REPLY_S)
            assert frames == [corpus.MDPC, b"\x03", corpus.MMI, expect[1]], (case["name"], frames)
            return "answered", expect[1].decode()
        if kind == "drop":
            line = log.wait(f"{hexid}: ", REPLY_S, start)
            assert expect[1] in line, (case["name"], expect[1], line)
            assert _recv(s, QUIET_MS / 1000) is None, (case["name"], "a reply to a dropped message")
            return "dropped", line.split(": ", 2)[-1]
        if kind == "flood":
            line = log.wait(f"{hexid}: ", REPLY_S, start)
            assert expect[1] in line, (case["name"], line)
            assert _status_answers(suite)  # the broker read through the flood
            lines = [x for x in log.text()[start:].splitlines() if f"{hexid}: " in x]
            # the log is rate limited: 20 lines a second at most
            assert 1 <= len(lines) <= 3 * 21, (case["name"], len(lines))
            for _ in range(suite.pacer.most):
                suite.pacer.wait()  # the next second's budget is this flood's
            return "dropped", f"{expect[2]} messages, {len(lines)} log lines"
        if kind == "closed":
            return "dropped", _closed(suite, case, s, monitor)
        if kind == "sequence":  # terrain requests in turn, each answered as listed
            seen = []
            for body, want in expect[1]:
                s.send_multipart([corpus.MDPC, corpus.REQ, corpus.TERRAIN, body])
                frames = _recv(s, REPLY_S)
                assert frames is not None and len(frames) == 4, (case["name"], len(seen), frames)
                if want[0] == "error":
                    seen.append(_check_error(case, frames[3], *want[1:]))
                else:
                    reply = unpack(frames[3])
                    assert reply.get("ok") is True, (case["name"], len(seen), reply)
                    for k, v in want[1].items():
                        assert reply.get(k) == v, (case["name"], len(seen), k, v, reply)
                    seen.append("ok")
            return "answered", "; ".join(seen)
        raise AssertionError(f"unknown expectation {kind}")
    finally:
        if monitor is not None:
            s.disable_monitor()
            monitor.close()
        s.close()


def _closed(suite, case, s, monitor):
    deadline = time.monotonic() + REPLY_S
    while time.monotonic() < deadline:
        if monitor.poll(100):
            event = recv_monitor_message(monitor)
            if event["event"] == zmq.EVENT_DISCONNECTED:
                break
        assert not s.poll(0), (case["name"], "a reply to a frame above --max-message")
    else:
        pytest.fail(f"{case['name']}: the connection was not closed")
    assert _status_answers(suite), (case["name"], "a new connection is not served")
    return f"connection closed (frame above --max-message {MAX_MESSAGE})"


def run_worker(suite, case):
    expect = case["expect"]
    kind = expect[0]
    if kind in ("closed", "drop"):
        return run_client(suite, case)
    s, hexid = _dealer(suite, b"hw")
    log = suite.farm.broker_log
    start = log.size()
    try:
        suite.pacer.wait()
        if case.get("register") == "bare":
            s.send_multipart([corpus.MDPW, b"\x01", b"footfall.worker"])
        elif case.get("register"):
            report = msgpack.packb({"v": 1, "worker": f"fake{_serial[0]}", "threads": 1,
                                    "cache_bytes": 0, "cache_limit": 1 << 20, "cached": []})
            s.send_multipart([corpus.MDPW, b"\x01", b"footfall.worker", report])
        for frames in case["send"]:
            s.send_multipart(frames)
        if kind == "kept":
            # nothing but heartbeats and requests may come back: no DISCONNECT
            got = _worker_wait(s, 0.3)
            assert got is None, (case["name"], "a DISCONNECT for heartbeats")
            s.send_multipart([corpus.MDPW, b"\x01", b"footfall.worker"])
        got = _worker_wait(s, REPLY_S)
        assert got == [corpus.MDPW, b"\x06"], (case["name"], "no DISCONNECT", got)
        text = expect[1]
        if text is None:
            return "answered", "DISCONNECT"
        line = log.wait(f"{hexid}: ", REPLY_S, start)
        assert text in line, (case["name"], text, line)
        for w in case.get("words", []):
            assert w in line, (case["name"], f"the log line should name {w!r}", line)
        return "answered", "DISCONNECT; " + line.split(": ", 2)[-1]
    finally:
        s.close()


def _worker_wait(s, seconds):
    """The next message to a fake worker that is not a HEARTBEAT or a
    REQUEST (a job the broker hands it is left: the broker requeues it when
    it forgets the worker). None when none came in time."""
    deadline = time.monotonic() + seconds
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        frames = _recv(s, left)
        if frames is None:
            return None
        if frames[:2] in ([corpus.MDPW, b"\x05"], [corpus.MDPW, b"\x02"]):
            continue
        return frames


class FakeBroker:
    """A ROUTER a real footfall-worker connects to: it sends the worker bad
    jobs and heartbeats, answers its terrain fetches as told, and reads its
    FINALs."""

    def __init__(self, suite):
        self.suite = suite
        self.router = suite.context.socket(zmq.ROUTER)
        self.router.linger = 0
        port = free_port()
        self.endpoint = f"tcp://127.0.0.1:{port}"
        self.router.bind(self.endpoint)
        self.worker_rid = None
        self.readies = 0
        self.fetch = None
        self.last_beat = 0
        self.process, self.log = suite.farm.processes.spawn(
            WORKER, ["--connect", self.endpoint, "--threads", 1, "--heartbeat", 100,
                     "--liveness", 100], "fakebroker-worker")
        until(lambda: self.pump(0.1) or self.worker_rid, 30, "the worker's READY at the fake broker")
        self.expected = footfall(["walk", "--terrain", suite.terrain, "--rig", "biped", "--steps",
                                  2, "--format", "csv"])
        # a terrain only this fake store serves (the plane raised by 1/4)
        import hashlib
        import struct
        data = bytearray(suite.terrain_bytes[:-32])
        for at in range(16 + 4, len(data), 24):
            data[at:at + 4] = struct.pack("<f", 0.25)
        digest = hashlib.blake2b(bytes(data), digest_size=32).digest()
        self.noise_id, self.noise_bytes = digest.hex(), bytes(data) + digest
        path = suite.tmp / "noise.ffb"
        path.write_bytes(self.noise_bytes)
        self.noise_expected = footfall(["walk", "--terrain", path, "--rig", "biped", "--steps", 2,
                                        "--format", "csv"])

    def send(self, frames):
        self.router.send_multipart([self.worker_rid] + frames)

    def pump(self, seconds):
        """Handle what comes for `seconds`; the first FINAL, or None."""
        deadline = time.monotonic() + seconds
        while True:
            now = time.monotonic()
            if self.worker_rid and now - self.last_beat > 0.1:
                self.router.send_multipart([self.worker_rid, corpus.MDPW, b"\x05"])
                self.last_beat = now
            left = deadline - now
            if left <= 0 or not self.router.poll(int(min(left, 0.05) * 1000) + 1):
                if time.monotonic() >= deadline:
                    return None
                continue
            frames = self.router.recv_multipart()
            rid, rest = frames[0], frames[1:]
            if rest[:2] == [corpus.MDPW, b"\x01"]:
                self.worker_rid = rid
                self.readies += 1
            elif rest[:2] == [corpus.MDPW, b"\x04"]:
                return rest
            elif rest[:2] == [corpus.MDPC, b"\x01"] and rest[2:3] == [corpus.TERRAIN]:
                self._answer_fetch(rid, unpack(rest[3]))

    def _answer_fetch(self, rid, request):
        suite = self.suite
        mode = self.fetch
        tid = request.get("terrain")
        offset, length = request.get("offset", 0), request.get("length", 0)
        data = suite.terrain_bytes
        if mode == "silent":
            return
        if mode == "noise":
            for frames in ([corpus.MDPC, b"\x02", corpus.TERRAIN, b"partial"], [b"junk"],
                           [corpus.MDPC, b"\x03", corpus.WALK, msgpack.packb({"v": 1})],
                           [b"MDPC01", b"\x03", corpus.TERRAIN, b"x"],
                           [corpus.MDPC, b"\x03", corpus.TERRAIN, b"x", b"y"],
                           [corpus.MDPC, b"\x03\x03", corpus.TERRAIN, b"x"]):
                self.router.send_multipart([rid] + frames)
            data, mode = self.noise_bytes, "other"
        error = None
        if mode == "unknown" or (mode is None and tid != suite.terrain_id):
            error = ("unknown_terrain", f"terrain: no terrain {tid} in the store")
        if error:
            body = msgpack.packb({"v": 1, "ok": False, "job": "",
                                  "error": {"code": error[0], "message": error[1]}})
        elif mode == "garbage":
            body = b"\xc1\xc1\xc1"
        elif mode == "notfftb":
            junk = b"NOTATERRAIN!" * 10
            body = msgpack.packb({"v": 1, "ok": True, "size": len(junk),
                                  "data": junk[offset:offset + length]})
        elif mode == "notfftb_binary":
            junk = b"1 2 \xff\xfe\xc3( 3\n" * 8
            body = msgpack.packb({"v": 1, "ok": True, "size": len(junk),
                                  "data": junk[offset:offset + length]})
        elif mode == "hugesize":
            body = msgpack.packb({"v": 1, "ok": True, "size": 1 << 40,
                                  "data": data[offset:offset + length]})
        else:  # None with the real id, or "other": the real terrain's bytes
            body = msgpack.packb({"v": 1, "ok": True, "size": len(data),
                                  "data": data[offset:offset + length]})
        self.router.send_multipart([rid, corpus.MDPC, b"\x03", corpus.TERRAIN, body])

    def good_job(self, job):
        body = corpus.pack({"v": 1, "job": job, "terrain": self.suite.terrain_id,
                            "rig": self.suite.rig, "format": "csv", "params": {"steps": 2}})
        address = b"G" + job.encode()[:7].ljust(7, b"_")
        self.fetch = None
        self.pump(0.05)  # a READY from a new connection, if the worker made one
        self.send([corpus.MDPW, b"\x02", address, b"", corpus.WALK, body])
        final = self.pump(REPLY_S)
        assert final is not None, f"the worker did not answer the good job {job}"
        assert final[2] == address and final[3] == b"", final[:4]
        reply = unpack(final[4])
        assert reply.get("ok") is True and reply.get("job") == job, reply
        assert reply["output"] == self.expected, "the worker's walk differs from in-process"
        return True

    def alive(self):
        return self.process.poll() is None


def run_atworker(suite, case):
    if suite.fake is None:
        suite.fake = FakeBroker(suite)
    fake = suite.fake
    assert fake.alive(), "the fake broker's worker has died"
    expect = case["expect"]
    kind = expect[0]
    fake.fetch = case.get("fetch")
    fake.pump(0)
    start = fake.log.size()
    for frames in case["send"]:
        if frames[-1] == b"noise-terrain":  # a job on the terrain only the fake store has
            frames = frames[:-1] + [corpus.pack({"v": 1, "job": "af-noise", "terrain": fake.noise_id,
                                                 "rig": suite.rig, "format": "csv",
                                                 "params": {"steps": 2}})]
        fake.send(frames)
    if kind == "wdrop":
        line = fake.log.wait(expect[1], REPLY_S, start)
        assert fake.pump(0.05) is None, (case["name"], "a FINAL to a dropped message")
        return "dropped", line.split("footfall-worker: ", 1)[-1]
    if kind in ("final", "answers"):
        final = fake.pump(REPLY_S + (35 if fake.fetch == "silent" else 0))
        assert final is not None, (case["name"], "no FINAL from the worker")
        address = case["send"][0][2]
        assert len(final) == 6 and final[2] == address and final[3] == b"", (case["name"], final[:4])
        report = unpack(final[5])
        assert report.get("v") == 1 and report.get("worker"), (case["name"], report)
        if kind == "answers":
            return "answered", _check_answers(case, final[4], expect[1])
        return "answered", _check_error(case, final[4], *expect[1:])
    if kind == "final_ok":
        final = fake.pump(REPLY_S)
        assert final is not None and final[2] == case["send"][0][2], (case["name"], final)
        reply = unpack(final[4])
        assert reply.get("ok") is True and reply.get("job") == expect[1], (case["name"], reply)
        assert reply["output"] == fake.noise_expected, (case["name"], "not the in-process walk")
        return "answered", "the noise skipped; the job done"
    if kind == "alive":
        fake.good_job("alive-1")
        return "answered", "heartbeats ignored; the next job answered"
    if kind == "busy":
        finals = [fake.pump(REPLY_S * 2) for _ in range(2)]
        assert all(finals), (case["name"], "both jobs are answered")
        by_job = {unpack(f[4])["job"]: unpack(f[4]) for f in finals}
        refused = by_job[expect[1]]
        assert refused["ok"] is False and refused["error"]["code"] == "busy", refused
        assert "another job" in refused["error"]["message"], refused
        assert all(r["ok"] for j, r in by_job.items() if j != expect[1]), by_job
        return "answered", "busy: " + refused["error"]["message"]
    if kind == "reconnect":
        readies, old = fake.readies, fake.worker_rid
        until(lambda: fake.pump(0.1) or (fake.readies > readies and fake.worker_rid != old),
              REPLY_S, "the worker's new READY after DISCONNECT")
        fake.good_job("reconnected")
        return "answered", "a new READY on a new connection; the next job answered"
    raise AssertionError(f"unknown expectation {kind}")


class LiarTerrains:
    """Terrains only the liars claim, one for each lying-worker case: the
    suite's plane raised by k/1024 (a new id, and the same canonical
    records otherwise), uploaded, and walked in-process, all on first use."""

    def __init__(self, suite, count):
        import concurrent.futures
        import hashlib
        import struct
        from footfall import Client
        self.made = []
        base = suite.terrain_bytes
        paths = []
        with Client(suite.farm.endpoint, timeout=REPLY_S, client="liars") as client:
            for k in range(1, count + 1):
                data = bytearray(base[:-32])
                for at in range(16 + 4, len(data), 24):
                    data[at:at + 4] = struct.pack("<f", k / 1024)
                digest = hashlib.blake2b(bytes(data), digest_size=32).digest()
                path = suite.tmp / f"liar{k}.ffb"
                path.write_bytes(bytes(data) + digest)
                client.upload_terrain(str(path))
                paths.append((digest.hex(), path))
        with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
            walks = pool.map(lambda p: footfall(["walk", "--terrain", p[1], "--rig", "biped",
                                                 "--steps", 2, "--format", "csv"]), paths)
            self.made = [(tid, out) for (tid, _), out in zip(paths, walks)]
        self.ids = [tid for tid, _ in self.made]

    def next(self):
        return self.made.pop(0)


def tid_height(suite, tid):
    """The height of a liar terrain (the plane raised by k/1024)."""
    return (suite.liar_terrains.ids.index(tid) + 1) / 1024


def _status(suite):
    """footfall.status over a raw DEALER (no process to start): the map, or None."""
    s, _ = _dealer(suite, b"hs")
    try:
        s.send_multipart([corpus.MDPC, corpus.REQ, corpus.STATUS, msgpack.packb({"v": 1})])
        frames = _recv(s, REPLY_S)
        return unpack(frames[3]) if frames else None
    finally:
        s.close()


def _fake_worker(suite, tid):
    s, hexid = _dealer(suite, b"hl")
    report = msgpack.packb({"v": 1, "worker": f"liar{_serial[0]}", "threads": 1,
                            "cache_bytes": 1000, "cache_limit": 1 << 30, "cached": [tid]})
    s.send_multipart([corpus.MDPW, b"\x01", b"footfall.worker", report])
    return s, hexid


def _wait_request(liars, job, seconds=REPLY_S):
    """The liar the broker hands the job to, and the REQUEST."""
    poller = zmq.Poller()
    for s, _ in liars:
        poller.register(s, zmq.POLLIN)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        for s, _ in poller.poll(int((deadline - time.monotonic()) * 1000) + 1):
            frames = s.recv_multipart()
            if frames[:2] == [corpus.MDPW, b"\x02"]:
                assert len(frames) == 6 and frames[3] == b"", frames[:4]
                assert unpack(frames[5])["job"] == job, "the broker handed a liar another job"
                return s, dict(liars)[s], frames
            assert frames[:2] == [corpus.MDPW, b"\x05"], frames[:2]
    pytest.fail(f"the broker did not hand job {job} to a worker holding its terrain")


def _lie(s, lie, request):
    address = request[2]
    good_report = msgpack.packb({"v": 1, "worker": "liar", "threads": 1, "cache_bytes": 0,
                                 "cache_limit": 1 << 30, "cached": []})
    job = unpack(request[5])["job"]
    # a well-formed error reply for this very job: each lie below breaks one
    # thing only
    body = msgpack.packb({"v": 1, "job": job, "ok": False,
                          "error": {"code": "internal", "message": "lies"}})
    W = lambda c, *rest: s.send_multipart([corpus.MDPW, bytes([c]), *rest])  # noqa: E731
    wrong = bytes(b ^ 0xFF for b in address)
    {"body_garbage": lambda: W(4, address, b"", b"\xc1", good_report),
     "body_v2": lambda: W(4, address, b"", msgpack.packb({"v": 2, "ok": True}), good_report),
     "body_empty": lambda: W(4, address, b"", b"", good_report),
     "report_garbage": lambda: W(4, address, b"", body, b"\xc1"),
     "ok_no_output": lambda: W(4, address, b"", msgpack.packb(
         {"v": 1, "job": job, "ok": True}), good_report),
     "other_job": lambda: W(4, address, b"", msgpack.packb(
         {"v": 1, "job": "someone-else", "ok": True, "output": b"lies", "warnings": 0}),
         good_report),
     "walk_shaped": lambda: W(4, address, b"", msgpack.packb(
         {"v": 1, "job": job, "ok": True, "output": b"lies", "warnings": 0}), good_report),
     "ok_no_answers": lambda: W(4, address, b"", msgpack.packb(
         {"v": 1, "job": job, "ok": True}), good_report),
     "answers_not_array": lambda: W(4, address, b"", msgpack.packb(
         {"v": 1, "job": job, "ok": True, "answers": "lies"}), good_report),
     "other_job_error": lambda: W(4, address, b"", msgpack.packb(
         {"v": 1, "job": "x", "ok": False, "error": {"code": "internal", "message": "lies"}}),
         good_report),
     "report_bad_id": lambda: W(4, address, b"", body, msgpack.packb(
         {"v": 1, "worker": "../x", "threads": 1, "cache_bytes": 0, "cache_limit": 0,
          "cached": []})),
     "wrong_address": lambda: W(4, wrong, b"", body, good_report),
     "delimiter": lambda: W(4, address, b"x", body, good_report),
     "no_report": lambda: W(4, address, b"", body),
     "extra_frame": lambda: W(4, address, b"", body, good_report, b"x"),
     "partial_wrong_address": lambda: W(3, wrong, b"", body),
     "ready": lambda: W(1, b"footfall.worker"),
     "command_07": lambda: W(7),
     "disconnect": lambda: W(6),
     "silent": lambda: None}[lie]()


def run_liar(suite, case):
    if getattr(suite, "liar_terrains", None) is None:
        suite.liar_terrains = LiarTerrains(suite, sum(1 for c in _CORPUS if c["target"] == "liar"))
    tid, expected = suite.liar_terrains.next()
    kind, text = case["expect"]
    log = suite.farm.broker_log
    start = log.size()
    client, _ = _dealer(suite, b"hc")
    liars = []
    try:
        count = 5 if kind == "poisoned" else 1
        for _ in range(count):
            suite.pacer.wait()  # each liar is one log line
        for _ in range(count):
            liars.append(_fake_worker(suite, tid))
        # the READYs are in before the request: a status on each liar's own
        # connection would not do (a worker has none); the broker reads one
        # connection's messages in order, and the client's after its own.
        until(lambda: sum(1 for w in (_status(suite) or {"workers": []})["workers"]
                          for c in w.get("cached", []) if c == tid) >= count, REPLY_S,
              "the liars' READYs")
        job = f"liar-{_serial[0]}"
        query = case.get("service") == "query"
        if query:
            service = corpus.QUERY
            body = corpus.pack({"v": 1, "job": job, "terrain": tid,
                                "queries": [{"op": "snap", "p": corpus.F32((0.5, 1.0, 0.5))}]})
        else:
            service = corpus.WALK
            body = corpus.pack({"v": 1, "job": job, "terrain": tid, "rig": suite.rig,
                                "format": "csv", "params": {"steps": 2}})
        client.send_multipart([corpus.MDPC, corpus.REQ, service, body])
        waiting = list(liars)
        for _ in range(count):
            s, hexid, request = _wait_request(waiting, job)
            waiting.remove((s, hexid))
            _lie(s, "command_07" if kind == "poisoned" else case["lie"], request)
        # the client's answer first (what a lie must not change), then how
        # the broker dealt with the liar
        frames = _recv(client, REPLY_S + LIVENESS_S)
        assert frames is not None, (case["name"], "the client got no FINAL")
        assert frames[:3] == [corpus.MDPC, b"\x03", service], frames[:3]
        reply = unpack(frames[3])
        assert reply["job"] == job, (case["name"], reply)
        if kind == "poisoned":
            return "answered", _check_error(case, frames[3], "internal", [text], job)
        assert reply.get("ok") is True, (case["name"], reply)
        if query:  # the snap on the raised plane: its height
            (answer,) = reply.get("answers")
            assert abs(answer["point"][1] - tid_height(suite, tid)) < 1e-6, (case["name"], answer)
        else:
            assert reply.get("output") == expected, (case["name"], "the requeued walk differs")
        (s, hexid), = liars
        if case["lie"] != "disconnect":
            got = _worker_wait(s, REPLY_S)
            assert got == [corpus.MDPW, b"\x06"], (case["name"], "no DISCONNECT", got)
        if text:
            # a lost worker's line names it by its reported id, not a routing id
            key = " lost: " if text.startswith("lost:") else f"{hexid}: "
            line = log.wait(key, REPLY_S, start)
            assert text in line, (case["name"], text, line)
        assert _recv(client, QUIET_MS / 1000) is None, (case["name"], "a second FINAL")
        return "answered", "requeued; the client got the in-process bytes" + (
            f"; {text}" if text else "")
    finally:
        client.close()
        for s, _ in liars:
            s.close()


RUNNERS = {"client": run_client, "worker": run_worker, "atworker": run_atworker,
           "liar": run_liar}


# ---------------------------------------------------------------------------
# The tests

def test_the_corpus_is_big_and_systematic():
    assert _CORPUS_ERROR is None, f"the corpus could not be built: {_CORPUS_ERROR!r}"
    assert len(_CORPUS) >= 150
    families = {c["name"].split("/")[0] for c in _CORPUS}
    assert len(families) >= 15, families
    assert {c["target"] for c in _CORPUS} == {"client", "worker", "atworker", "liar"}


def test_the_corpus_terrain_is_the_farms(suite):
    assert suite.terrain_id == _CORPUS_TID


@pytest.mark.parametrize("case", _params())
def test_case(suite, case):
    if case.get("scale") == "full" and SCALE != "full":
        pytest.skip("FF_RELIABILITY_SCALE=full only")
    if suite.record.walks_at_start is None:
        suite.record.walks_at_start = suite.bystander.count()[0]
    suite.record.cases += 1
    try:
        outcome, what = RUNNERS[case["target"]](suite, case)
    except BaseException:
        suite.record.unexpected.append(case["name"])
        raise
    suite.record.outcomes[case["name"]] = (outcome, what)
    if outcome == "answered":
        suite.record.answered += 1
    else:
        suite.record.dropped += 1
    assert suite.farm.alive(), f"{case['name']}: the broker or the worker died"


def test_mutations(suite):
    """Full scale: a seeded random mutation pass of valid bodies, each in a
    well-formed REQUEST, so each gets a FINAL (an error, or a success)."""
    if SCALE != "full":
        pytest.skip("FF_RELIABILITY_SCALE=full only")
    tid, rig = suite.terrain_id, suite.rig
    valid = [(corpus.WALK, corpus.pack({"v": 1, "job": "mut", "terrain": tid, "rig": rig,
                                        "format": "csv", "params": {"steps": 2}})),
             (corpus.QUERY, corpus.pack({"v": 1, "job": "mutq", "terrain": tid,
                                         "queries": [{"op": "snap", "p": corpus.F32((0.5, 1, 0.5))}]})),
             (corpus.STATUS, corpus.pack({"v": 1})),
             (corpus.TERRAIN, corpus.pack({"v": 1, "op": "has", "terrain": tid}))]
    bodies = corpus.mutations(valid, 5000, seed=5)
    s, _ = _dealer(suite, b"hm")
    try:
        sent = got = 0
        window = 32
        for i, (service, body) in enumerate(bodies):
            s.send_multipart([corpus.MDPC, corpus.REQ, service, body])
            sent += 1
            while sent - got >= window or (i == len(bodies) - 1 and got < sent):
                frames = _recv(s, 60)
                assert frames is not None, f"no reply for {sent - got} mutated requests"
                got += 1
                reply = unpack(frames[3]) if frames[2] != corpus.MMI else None
                if reply is not None:
                    assert reply.get("v") == 1 and isinstance(reply.get("ok"), bool), reply
                    if not reply["ok"]:
                        assert reply["error"]["code"] in CODES, reply
        suite.record.mutations = sent
        assert got == sent
    finally:
        s.close()
    assert suite.farm.alive()
    # The same at the worker, from the fake broker: every mutated job gets
    # one FINAL carrying its address.
    if suite.fake is None:
        suite.fake = FakeBroker(suite)
    fake = suite.fake
    jobs = [(service, body) for service, body in corpus.mutations(valid[:2], 2000, seed=6)]
    for i, (service, body) in enumerate(jobs):
        address = b"M%07d" % i
        fake.fetch = None
        fake.send([corpus.MDPW, b"\x02", address, b"", service, body])
        final = fake.pump(60)
        assert final is not None and final[2] == address, (i, "no FINAL for a mutated job")
        reply = unpack(final[4])
        assert reply.get("v") == 1 and isinstance(reply.get("ok"), bool), reply
        if not reply["ok"]:
            assert reply["error"]["code"] in CODES, reply
    suite.record.mutations += len(jobs)
    assert fake.alive() and suite.farm.alive()


def test_the_farm_survived_and_the_bystander_never_failed(suite):
    record = suite.record
    farm = suite.farm
    survived = farm.alive() and farm.status() is not None
    if suite.fake is not None:
        survived = survived and suite.fake.alive() and suite.fake.good_job("last-1")
    # Every fake worker forgotten (only the real worker's 2 connections are
    # left), no job left queued or running.
    def settled():
        st = _status(suite)
        return st and sum(w["connections"] for w in st["workers"]) == 2 \
            and st["jobs"]["queued"] == 0 and st["jobs"]["running"] <= 1 and st
    status = until(settled, REPLY_S, "the broker to forget every fake worker")
    # The store holds what was uploaded whole and right, and nothing a bad id
    # could have named: every file is terrains/<id>.ffb or incoming/<n>-<id>.part.
    import re
    store = suite.tmp / "store"
    files = [p.relative_to(store).as_posix() for p in store.rglob("*") if p.is_file()]
    for name in files:
        assert re.fullmatch(r"terrains/[0-9a-f]{64}\.ffb|incoming/[0-9]+-[0-9a-f]{64}\.part", name), \
            name
    stored = sorted(n for n in files if n.startswith("terrains/"))
    assert status["broker"]["store_terrains"] == len(stored), (status["broker"], stored)
    liars = getattr(suite, "liar_terrains", None)
    expected_count = 1 + (len(liars.ids) if liars else 0) + (
        1 if any(c["name"] == "store_sequence/wrong_offset_kept" for c in _CORPUS
                 if c["name"] in record.outcomes) else 0)
    assert len(stored) == expected_count, stored
    walks_before = suite.bystander.count()[0]
    # the bystander walks once more after everything
    until(lambda: suite.bystander.count()[0] > walks_before or suite.bystander.count()[1], 60,
          "a bystander walk after the corpus")
    suite.bystander.stop()
    walks, failures = suite.bystander.count()
    during = walks - (record.walks_at_start or 0)
    fragment = {"section": "malformed", "scenario": "corpus", "cases": record.cases,
                "answered": record.answered, "dropped": record.dropped,
                "server_survived": bool(survived), "bystander_walks": during,
                "bystander_failures": len(failures),
                # cases whose outcome was not the promised one (each a strict
                # xfail naming a C bug, or a failure of this run)
                "unexpected": len(record.unexpected), "unexpected_cases": record.unexpected,
                "mutations": getattr(record, "mutations", 0)}
    write_fragment("malformed-corpus", fragment)
    if os.environ.get("FF_HOSTILE_OUTCOMES"):  # every case's observed outcome, for reading
        with open(os.environ["FF_HOSTILE_OUTCOMES"], "w") as f:
            for name, (outcome, what) in record.outcomes.items():
                f.write(f"{name}\t{outcome}\t{what}\n")
    assert survived, "the broker or a worker did not survive the corpus"
    assert not failures, failures[:5]
    if record.cases:
        assert during > 0, "no bystander walk completed during the corpus"
        assert record.answered + record.dropped + len(record.unexpected) == record.cases
        assert set(record.unexpected) <= set(KNOWN_BUGS), \
            sorted(set(record.unexpected) - set(KNOWN_BUGS))
    # A clean stop: SIGTERM, exit 0, and no sanitizer report in any log.
    processes = [farm.worker, farm.broker] + ([suite.fake.process] if suite.fake else [])
    for p in processes:
        p.send_signal(signal.SIGTERM)
    for p in processes:
        assert p.wait(timeout=60) == 0, (p.args[0], p.returncode)
    for p in processes:
        assert not p.reports(), (p.name, p.reports(), p.log()[-3000:])
