"""The driver's own accounting, against a fake broker (a ROUTER in a thread)
that misbehaves on purpose: a FINAL sent twice is a duplicate, wrong bytes
are a mismatch, a job never answered is lost, and a job answered only after
a retry on a new socket completes once, with no duplicate."""

import threading

import msgpack
import pytest
import zmq

from farmkit import free_port
from jobstream import Stream, protocol


class FakeBroker:
    """Answers walk requests by mode(job id, attempt) -> list of outputs to
    send (each a FINAL), or [] for no answer."""

    def __init__(self, expected, mode):
        self.ctx = zmq.Context()
        self.router = self.ctx.socket(zmq.ROUTER)
        self.port = free_port()
        self.router.bind(f"tcp://127.0.0.1:{self.port}")
        self.expected = expected
        self.mode = mode
        self.attempts = {}
        self.stop = False
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        while not self.stop:
            if not self.router.poll(20):
                continue
            frames = self.router.recv_multipart()
            body = msgpack.unpackb(frames[4], raw=False)
            job = body["job"]
            self.attempts[job] = self.attempts.get(job, 0) + 1
            for output in self.mode(job, self.attempts[job], self.expected(body)):
                reply = protocol.packb({"v": 1, "job": job, "ok": True, "output": output,
                                        "warnings": 0})
                self.router.send_multipart([frames[0], protocol.MDP_CLIENT, protocol.FINAL,
                                            frames[3], reply])

    def close(self):
        self.stop = True
        self.thread.join(5)
        self.router.close(linger=0)
        self.ctx.term()


@pytest.fixture
def fake(walk_variants):
    variants, _ = walk_variants
    by_key = {(v.terrain_id, v.rig_json, v.fmt, tuple(sorted(v.params.items()))): v.expected
              for v in variants}

    def expected(body):
        return by_key[(body["terrain"], body["rig"], body["format"],
                       tuple(sorted(body["params"].items())))]
    made = []

    def make(mode):
        b = FakeBroker(expected, mode)
        made.append(b)
        return b
    yield make
    for b in made:
        b.close()


def stream_on(broker, variants, **kw):
    args = dict(clients=2, jobs_per_client=10, window=3, attempt_s=0.3, total_s=5.0,
                linger_s=0.3)
    args.update(kw)
    return Stream(f"tcp://127.0.0.1:{broker.port}", variants, **args).run()


def test_clean_fake(fake, walk_variants):
    variants, _ = walk_variants
    s = stream_on(fake(lambda job, n, out: [out]), variants)
    assert s.assert_clean(20)["retries"] == 0


def test_duplicate_counted(fake, walk_variants):
    variants, _ = walk_variants
    s = stream_on(fake(lambda job, n, out: [out, out] if job.endswith(".j3") else [out]),
                  variants)
    c = s.counts()
    assert c["duplicates"] == 2 and c["lost"] == 0 and c["mismatched"] == 0, c


def test_two_results_are_a_duplicate(fake, walk_variants):
    variants, _ = walk_variants
    s = stream_on(fake(lambda job, n, out: [out, b"other"] if job.endswith(".j5") else [out]),
                  variants)
    c = s.counts()
    assert c["duplicates"] == 2 and c["mismatched"] == 0, c


def test_mismatch_counted(fake, walk_variants):
    variants, _ = walk_variants
    s = stream_on(fake(lambda job, n, out: [out + b" "] if job.endswith(".j1") else [out]),
                  variants)
    c = s.counts()
    assert c["mismatched"] == 2 and c["duplicates"] == 0 and c["lost"] == 0, c


def test_lost_counted(fake, walk_variants):
    variants, _ = walk_variants
    s = stream_on(fake(lambda job, n, out: [] if job.endswith(".j7") else [out]), variants,
                  total_s=2.0)
    c = s.counts()
    assert c["lost"] == 2 and c["completed"] == 18 and c["retries"] > 0, c


def test_retry_answered_once(fake, walk_variants):
    variants, _ = walk_variants
    # the first attempt of every fifth job goes unanswered: the lazy-pirate
    # resend on a new socket is answered, and nothing counts twice
    s = stream_on(fake(lambda job, n, out: [] if n == 1 and job.endswith(("0", "5"))
                       else [out]), variants)
    c = s.assert_clean(20)
    assert c["retries"] > 0, c
