"""A scripted stand-in for the broker, for the faults a real one does not make
on demand: silence, garbage, a wrong job id, a PARTIAL, a late reply.

``FakeBroker(answer)`` binds a ROUTER on a free loopback port and runs a
thread that reads each client REQUEST and calls ``answer(request)``, where
``request`` has ``.service``, ``.body`` (the decoded msgpack map, or None)
and ``.count`` (how many requests came before). ``answer`` returns a list of
replies to send, each ``(delay_seconds, frames)``; ``final(...)``,
``partial(...)`` and ``body(...)`` build the frames. Replies are sent in
time order from the same thread. ``undelivered`` counts the replies whose
client socket had gone; ``sent`` lists every reply as it went out (a
``Sent``: the request it answers, its frames, whether a socket took it), so
a test can wait until a reply it scripted has really happened; ``idle()``
is true when no reply scheduled so far is still to go. ``stop()`` (or the
context manager) ends the thread and closes the socket; every wait is
bounded.
"""

import threading
import time

import msgpack
import zmq

from conftest import free_port

MDP = b"MDPC02"


def body(**fields):
    """A reply body: ``{"v": 1, **fields}`` as msgpack."""
    return msgpack.packb(dict({"v": 1}, **fields), use_bin_type=True)


def final(service, payload):
    return [MDP, b"\x03", service.encode(), payload]


def partial(service, payload):
    return [MDP, b"\x02", service.encode(), payload]


def ok_walk(request, output=b"walked"):
    """The FINAL of a successful walk (any format: its output is bytes)."""
    return final(request.service, body(job=request.body["job"], ok=True, output=output,
                                       warnings=0))


def error(request, code, message, job=None):
    return final(request.service, body(job=request.body.get("job", "") if job is None else job,
                                       ok=False, error={"code": code, "message": message}))


class Request:
    def __init__(self, service, raw, count):
        self.service = service
        self.raw = raw
        self.count = count
        try:
            self.body = msgpack.unpackb(raw, raw=False)
        except Exception:
            self.body = None


class Sent:
    """A reply as it went out: ``request`` (the Request it answers),
    ``frames``, ``delivered`` (False: its client's socket was gone) and
    ``at`` (time.monotonic() just after the send)."""

    def __init__(self, request, frames, delivered):
        self.request = request
        self.frames = frames
        self.delivered = delivered
        self.at = time.monotonic()


class FakeBroker:
    def __init__(self, answer, keep=True):
        self.answer = answer
        self.keep = keep      # False: requests and replies are not kept (a long batch)
        self.port = free_port()
        self.endpoint = f"tcp://127.0.0.1:{self.port}"
        self.requests = []   # every Request, in arrival order
        self.undelivered = 0  # replies for a client whose socket was gone
        self.count = 0        # requests received
        self.sent = []        # every Sent, in the order they went (when keep)
        self._scheduled = 0   # replies answer() asked for
        self._out = 0         # ... of them, gone out (sent, or found their client gone)
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._failure = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        if not self._ready.wait(10):
            raise RuntimeError("the fake broker did not start")
        if self._failure:
            raise self._failure

    def _run(self):
        context = zmq.Context.instance()
        socket = context.socket(zmq.ROUTER)
        socket.setsockopt(zmq.LINGER, 0)
        socket.setsockopt(zmq.ROUTER_MANDATORY, 1)  # a reply to a closed socket is counted
        try:
            socket.bind(self.endpoint)
        except zmq.ZMQError as e:
            self._failure = e
            self._ready.set()
            socket.close(0)
            return
        self._ready.set()
        due = []  # (when, order, identity, request, frames)
        order = 0
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                due.sort(key=lambda d: (d[0], d[1]))
                while due and due[0][0] <= now:
                    _, _, identity, request, frames = due.pop(0)
                    try:
                        socket.send_multipart([identity] + frames)
                        delivered = True
                    except zmq.ZMQError:
                        self.undelivered += 1
                        delivered = False
                    if self.keep:
                        self.sent.append(Sent(request, frames, delivered))
                    self._out += 1  # last: idle() is never true before the record
                wait = 50 if not due else max(0, min(50, int((due[0][0] - now) * 1000)))
                if not socket.poll(wait):
                    continue
                frames = socket.recv_multipart()
                identity, rest = frames[0], frames[1:]
                if len(rest) != 4 or rest[0] != MDP or rest[1] != b"\x01":
                    continue
                request = Request(rest[2].decode(), rest[3], self.count)
                self.count += 1
                if self.keep:
                    self.requests.append(request)
                for delay, reply in self.answer(request) or []:
                    due.append((time.monotonic() + delay, order, identity, request, reply))
                    self._scheduled += 1
                    order += 1
        finally:
            socket.close(0)

    def idle(self):
        """True when every reply scheduled so far has gone out (or found its
        client gone): nothing more will come unless another request does."""
        return self._out == self._scheduled

    def services(self):
        return [r.service for r in self.requests]

    def stop(self):
        self._stop.set()
        self._thread.join(10)
        assert not self._thread.is_alive(), "the fake broker's thread did not end"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
