"""Requests to the farm and their replies: one ZeroMQ DEALER socket speaking
MDP/0.2 (proto/PROTOCOL.md §1), with deadlines, retries and backoff.

``Transport.exchange`` carries ``Call``s (any iterable) to their replies, at most
``window`` in flight, by these rules:

- A reply is matched to its call by service and job id. A call without a
  job id (``footfall.terrain``, ``footfall.status``) is only ever alone in
  flight, and takes only a reply with the keys its request's reply has
  (or an error); PARTIALs and anything that does not decode are skipped.
- An attempt that gets no reply within ``timeout`` is sent again with the
  same job id: the broker joins a job still queued or running, or answers
  from its recent results, so the job runs once. When this client heard
  from the farm since the attempt was sent, the farm is alive and the job
  is queued behind others: that attempt does not count. After
  ``retries + 1`` attempts that heard nothing, the call fails with
  ``FootfallTimeout``; and when nothing at all came back since its first
  send, the farm is gone and every call left fails at once.
- In a single call (``refused_ends``), an attempt that heard nothing while
  every connection to the endpoint was refused (a socket monitor sees it)
  is the last, and its error says so: nothing listens there (as
  proto/ff_client.c's ff_client_call does).
- When every late attempt heard nothing, the socket may be dead (a broker
  restarted, a network gone): a new one is opened and every call in flight
  is sent again on it.
- ``busy`` or ``shutting_down``: the call rests 50 ms, doubling up to 1 s,
  or until one of this client's jobs leaves the farm, and goes again; once
  that would pass timeout x (retries + 1) from its first send, the farm's
  error is the call's.
- An exchange left by an exception (Ctrl-C, a callback's error) closes the
  socket, and so does a job-less call that timed out: a reply that comes
  late to a closed socket is never read, and never taken for another
  call's. The next call opens a new socket.

Every wait is bounded by the nearest deadline, and by a second.
"""

import heapq
import itertools
import math
import time
from collections import deque

import zmq

from . import protocol
from .errors import FootfallError, FootfallTimeout

__all__ = ["Call", "Transport", "load_curve_keys"]

_QUEUE_MAX = 100_000                  # messages a socket holds each way
_BUSY_FIRST, _BUSY_MOST = 0.05, 1.0   # seconds: the rest after a `busy`
_RECEIVE_MOST = 10_000                # replies taken in one pass


class Call:
    """One request: its service, job id (None for the job-less services),
    body, and in the end its ``reply`` (a dict) or its ``error``.

    ``body`` is bytes, or a function that makes them, called when the
    request is first sent; the bytes are dropped once the call is settled,
    so a long batch holds only the bodies in flight. ``expect``: keys a
    success reply must have for a job-less call to take it. ``index`` is the
    caller's (a batch's job number).
    """
    __slots__ = ("service", "job", "key", "index", "expect", "_body", "attempts", "deadline",
                 "give_up", "sent_at", "first_sent", "backoff", "reply", "error", "done")

    def __init__(self, service, body, job=None, index=0, expect=()):
        self.service, self.job, self.index, self.expect = service, job, index, expect
        self.key = (service, job)
        self._body = body
        self.attempts = 0
        self.deadline = self.give_up = self.sent_at = self.first_sent = None
        self.backoff = _BUSY_FIRST
        self.reply = self.error = None
        self.done = False

    @property
    def body(self):
        if callable(self._body):
            self._body = self._body()
        return self._body

    def settle(self, reply=None, error=None):
        self.reply, self.error, self.done = reply, error, True
        self._body = None

    def takes(self, reply):
        """Whether a reply matched by service and job is this call's."""
        if self.job is not None or reply.get("ok") is not True:
            return True
        return all(key in reply for key in self.expect)


def _load_certificate(path, what, need_secret):
    """A czmq certificate's (public, secret) keys, Z85 bytes (secret None
    when the file has none). ``footfall keygen NAME`` writes NAME (public)
    and NAME_secret (both): given NAME, a readable NAME_secret beside it is
    read for the secret key, as czmq's zcert_load does."""
    import os
    import zmq.auth
    if isinstance(path, bool) or not isinstance(path, (str, bytes, os.PathLike)):
        raise FootfallError("bad_request", f"{what}: {path!r} is not a file path")
    path = os.fsdecode(os.fspath(path))
    try:
        with open(path, "rb"):
            pass
    except OSError as e:
        raise FootfallError("io_error", f"{what}: {path}: {e.strerror}") from None

    def load(name):
        try:
            public, secret = zmq.auth.load_certificate(name)
        except (ValueError, OSError, UnicodeError, IndexError):
            return None, None
        good = lambda key: isinstance(key, bytes) and len(key) == 40
        return (public if good(public) else None), (secret if good(secret) else None)

    public, secret = load(path)
    secret_path = path
    if public is None:
        raise FootfallError("bad_input", f"{what}: {path}: not a CURVE certificate (no "
                            "curve/public-key of 40 Z85 characters: make one with "
                            "`footfall keygen`)")
    if secret is None and os.path.isfile(path + "_secret"):
        pair = load(path + "_secret")
        if pair[0] == public:
            secret, secret_path = pair[1], path + "_secret"
    if need_secret and secret is None:
        raise FootfallError("bad_input", f"{what}: {path}: the certificate has no secret key "
                            "(give the NAME_secret file `footfall keygen NAME` wrote, or NAME "
                            "beside a readable NAME_secret)")
    if not need_secret:
        return public, None  # the broker's public key only: its secret is not ours to read
    # The C programs' rules (proto/ff_curve.c), in the same words.
    mode = os.stat(secret_path).st_mode
    if mode & 0o077:
        raise FootfallError("bad_input", f"{what}: {secret_path}: a secret key other users may "
                            f"read or write (mode {mode & 0o7777:04o}): chmod 600 it")
    if zmq.curve_public(secret) != public:
        raise FootfallError("bad_input", f"{what}: {secret_path}: its secret key is not its "
                            "public key's (a damaged or hand-edited certificate: make a new one "
                            "with `footfall keygen`)")
    return public, secret


def load_curve_keys(curve_cert, server_key, names=("curve_cert", "server_key")):
    """CURVE's keys from certificate files: ``(public, secret, server)``
    (Z85 bytes), or None when neither file is given. ``names`` are what the
    errors call the two (``FootfallError``: ``bad_request`` for one without
    the other, ``io_error`` for a file that does not read, ``bad_input``
    for one that is not a certificate, or has no secret key where one is
    needed)."""
    if curve_cert is None and server_key is None:
        return None
    if curve_cert is None or server_key is None:
        raise FootfallError("bad_request", f"{names[0]} and {names[1]}: CURVE needs both (this "
                            "client's certificate and the broker's public one), or neither")
    public, secret = _load_certificate(curve_cert, names[0], True)
    server, _ = _load_certificate(server_key, names[1], False)
    return public, secret, server


def _bad_endpoint(endpoint):
    """Why an endpoint cannot be connected to, with the likely fix when it
    has no scheme (as proto/ff_client.c says it)."""
    if isinstance(endpoint, str) and "://" not in endpoint:
        return (f"cannot connect to '{endpoint}': not a ZeroMQ endpoint (no scheme): did you "
                f"mean tcp://{endpoint}?")
    return f"cannot connect to '{endpoint}': not a ZeroMQ endpoint"


class Transport:
    """The socket and the exchange loop (see the module's notes). ``curve``:
    ``(public, secret, server)`` Z85 keys (``load_curve_keys``), or None:
    every socket opened, the first and each after a reconnect, is then a
    CURVE client of that server."""

    def __init__(self, endpoint, timeout, retries, max_message, context=None, curve=None):
        self.endpoint = endpoint
        self.timeout = timeout
        self.retries = retries
        self.max_message = max_message
        self._curve = curve
        self._context = context or zmq.Context.instance()
        self._socket = None
        self._monitor = None
        self._refusals = 0          # connection attempts refused on the open socket
        self._connected = False     # whether it has ever connected
        self.refused_only = False   # the last socket closed saw refusals and never a connection
        self.closed = False
        self.socket()  # a malformed endpoint fails here, not at the first call

    # -- the socket ----------------------------------------------------------

    def socket(self):
        """The open socket, opened when there is none. LINGER 0: a closed
        socket drops what it has not sent, so it never holds up exit."""
        if self.closed:
            raise FootfallError("bad_request", "the client is closed")
        if self._socket is None:
            s = self._context.socket(zmq.DEALER)
            s.setsockopt(zmq.LINGER, 0)
            s.setsockopt(zmq.RCVHWM, _QUEUE_MAX)
            s.setsockopt(zmq.SNDHWM, _QUEUE_MAX)
            s.setsockopt(zmq.MAXMSGSIZE, self.max_message)
            if self._curve is not None:
                public, secret, server = self._curve
                s.setsockopt(zmq.CURVE_SERVERKEY, server)
                s.setsockopt(zmq.CURVE_PUBLICKEY, public)
                s.setsockopt(zmq.CURVE_SECRETKEY, secret)
            self._refusals, self._connected = 0, False
            try:
                self._monitor = s.get_monitor_socket(
                    zmq.EVENT_CONNECTED | zmq.EVENT_CONNECT_RETRIED)
            except zmq.ZMQError:
                self._monitor = None  # no monitor: refused is then told as silent
            try:
                s.connect(self.endpoint)
            except (zmq.ZMQError, TypeError):
                self._close_monitor(s)
                s.close(0)
                raise FootfallError("bad_request", _bad_endpoint(self.endpoint)) from None
            self._socket = s
        return self._socket

    def _read_monitor(self):
        """Take the monitor's events so far: libzmq reports a failed (mostly
        refused) TCP connect as EVENT_CONNECT_RETRIED, before it tries again."""
        while self._monitor is not None:
            try:
                frames = self._monitor.recv_multipart(flags=zmq.NOBLOCK)
            except zmq.ZMQError:
                return
            if not frames or len(frames[0]) != 6:
                continue
            event = int.from_bytes(frames[0][:2], "little")
            if event == zmq.EVENT_CONNECT_RETRIED and not self._connected:
                self._refusals += 1
            elif event == zmq.EVENT_CONNECTED:
                self._connected = True

    def refused(self):
        """True when every connection attempt so far on the open socket (or,
        with none open, the last one closed) was refused."""
        if self._socket is None:
            return self.refused_only
        self._read_monitor()
        return self._refusals > 0 and not self._connected

    def _close_monitor(self, s):
        if self._monitor is not None:
            try:
                s.disable_monitor()
            except zmq.ZMQError:
                pass
            self._monitor.close(0)
            self._monitor = None

    def drop(self):
        """Close the socket (what it has queued is lost); the next call
        opens another."""
        if self._socket is not None:
            self.refused_only = self.refused()
            self._close_monitor(self._socket)
            self._socket.close(0)
            self._socket = None

    def close(self):
        self.drop()
        self.closed = True

    # -- frames ----------------------------------------------------------------

    def _send(self, call, now, count=True):
        frames = [protocol.MDP_CLIENT, protocol.REQUEST, call.service.encode(), call.body]
        try:
            self.socket().send_multipart(frames, flags=zmq.NOBLOCK,
                                         copy=len(frames[3]) < 65536)
        except zmq.Again:
            return False  # the queue to the broker is full: try again in a moment
        if count:
            call.attempts += 1
        call.deadline = now + self.timeout
        if call.give_up is None:
            call.give_up = now + self.timeout * (self.retries + 1)
            call.first_sent = now
        call.sent_at = now
        return True

    def _receive(self, wait):
        """The FINALs that arrive within ``wait`` seconds (at least one
        poll): (service, reply dict) pairs."""
        socket = self.socket()
        got = []
        if not socket.poll(max(0, int(math.ceil(wait * 1000)))):
            return got
        while len(got) < _RECEIVE_MOST:
            try:
                frames = socket.recv_multipart(flags=zmq.NOBLOCK, copy=True)
            except zmq.Again:
                break
            if (len(frames) != 4 or frames[0] != protocol.MDP_CLIENT
                    or frames[1] != protocol.FINAL):
                continue
            reply = protocol.unpack_reply(frames[3], self.max_message)
            if reply is not None:
                got.append((frames[2].decode("utf-8", "replace"), reply))
        return got

    def timeout_error(self, call, refused=False):
        """The C client's words (proto/ff_client.c), the CURVE hint too: a
        broker that refuses this client's key answers nothing at all."""
        attempts = self.retries + 1
        if refused:
            return FootfallTimeout(
                f"{self.endpoint} refused the connection (attempt {call.attempts} of {attempts}): "
                "nothing listens there; is footfall-broker running, bound to that address and "
                "port?")
        hint = (", and with CURVE, does it allow this client (its public certificate in the "
                "broker's --allow directory, and --server-key the broker's public "
                "certificate)?" if self._curve is not None else
                "? (A broker run with --curve answers only CURVE clients: docs/security.md)")
        return FootfallTimeout(
            f"no reply from {self.endpoint} to {call.service} after {attempts} attempt"
            f"{'' if attempts == 1 else 's'} of %g s each: is the broker running{hint}"
            % self.timeout)

    # -- the exchange ----------------------------------------------------------

    def exchange(self, calls, window=1, on_done=None, refused_ends=False):
        """Carry the calls to their replies or errors (see the module's
        notes); ``on_done(call)`` is called, on this thread, as each call
        settles. ``calls`` may be any iterable: a call is taken from it only
        when there is room in flight, so a generator keeps a long batch's
        waiting jobs out of memory. ``refused_ends``: an attempt that heard
        nothing while every connection was refused is the last (as
        ff_client_call does; a batch, which outlives a broker's restart,
        keeps to its attempts)."""
        try:
            flight = _Flight(self, calls, window, on_done, refused_ends)
            flight.run()
        except BaseException:
            self.drop()  # what is in flight is abandoned: its replies must not be read
            raise
        if flight.jobless_timeout:
            self.drop()  # a late reply to it would look like the next call's

    def call(self, service, body, expect=()):
        """One job-less request and its reply (a dict); raises its error."""
        call = Call(service, body, expect=expect)
        self.exchange([call], refused_ends=True)
        if call.error is not None:
            raise call.error
        return call.reply


class _Flight:
    """The state of one exchange: calls waiting their turn, resting after a
    `busy`, and in flight."""

    def __init__(self, transport, calls, window, on_done, refused_ends=False):
        self.transport = transport
        self.refused_ends = refused_ends
        self.window = window
        self.on_done = on_done
        self.fresh = iter(calls)   # calls not yet taken
        self.waiting = deque()     # taken, to be sent (one back from resting goes first)
        self.resting = []          # heap of (when, n, call)
        self.flying = {}           # (service, job) -> call
        self.heard = time.monotonic()  # when anything last came back
        self.order = itertools.count()
        self.jobless_timeout = False
        self._more()

    def _more(self):
        """Take the next fresh call into ``waiting``; False when none is left."""
        call = next(self.fresh, None)
        if call is not None:
            self.waiting.append(call)
        return call is not None

    def _busy(self):
        return self.waiting or self.resting or self.flying

    def run(self):
        while self._busy():
            now = time.monotonic()
            if self._expire(now):
                return
            while self.resting and self.resting[0][0] <= now:
                self.waiting.appendleft(heapq.heappop(self.resting)[2])
            self._launch(now)
            if self._busy():
                self._take(self.transport._receive(self._wait(now)))

    def _settle(self, call, reply=None, error=None):
        self.flying.pop(call.key, None)
        call.settle(reply, error)
        if call.job is None and isinstance(error, FootfallTimeout):
            self.jobless_timeout = True
        if self.on_done:
            self.on_done(call)

    def _expire(self, now):
        """Deal with the attempts past their deadline; True when the farm is
        taken as gone (every call is then settled)."""
        late = [c for c in self.flying.values() if now >= c.deadline]
        if not late:
            return False
        silent = [c for c in late if c.sent_at >= self.heard]
        gone = False
        refused = self.refused_ends and bool(silent) and self.transport.refused()
        for c in silent:
            # refused all along: nothing listens there, more attempts would not help
            if c.attempts >= self.transport.retries + 1 or refused:
                self._settle(c, error=self.transport.timeout_error(c, refused))
                gone = gone or c.first_sent >= self.heard
        if gone:
            left = list(self.flying.values()) + list(self.waiting) + \
                [r[2] for r in self.resting]
            self.waiting.clear()
            self.resting.clear()
            for c in itertools.chain(left, self.fresh):
                self._settle(c, error=self.transport.timeout_error(c, refused))
            return True
        if len(silent) == len(late) and self.flying:
            self.transport.drop()
            resend = list(self.flying.values())
        else:
            resend = [c for c in late if not c.done]
        for c in resend:
            # counted only when it heard nothing: a late call on a farm that
            # answers others is queued there, not lost
            self.transport._send(c, now, count=c in silent)
        return False

    def _launch(self, now):
        while len(self.flying) < self.window and (self.waiting or self._more()):
            call = self.waiting[0]
            if call.key in self.flying:
                self.waiting.popleft()
                self._settle(call, error=FootfallError(
                    "job_conflict", f"job: '{call.job}' is already in flight"))
                continue
            if not self.transport._send(call, now):
                break
            self.flying[call.key] = self.waiting.popleft()
        if not self.waiting:
            self._more()  # so that the loop knows whether anything is left

    def _wait(self, now):
        wake = [c.deadline for c in self.flying.values()]
        if self.resting:
            wake.append(self.resting[0][0])
        if self.waiting and len(self.flying) < self.window:
            wake.append(now + 0.01)  # the socket was full: look again soon
        wait = min(wake) - now if wake else 0.05
        return min(max(wait, 0), 1.0)

    def _take(self, replies):
        for service, reply in replies:
            job = reply.get("job")
            call = self.flying.get((service, job or None))
            if call is None or not call.takes(reply):
                continue  # a late reply to a retry, or to an abandoned call
            self.heard = time.monotonic()
            error = protocol.reply_error(reply)
            if error is not None and error.code in ("busy", "shutting_down") \
                    and self.heard + call.backoff < call.give_up:
                del self.flying[call.key]
                call.attempts = max(call.attempts - 1, 0)
                heapq.heappush(self.resting, (self.heard + call.backoff, next(self.order), call))
                call.backoff = min(call.backoff * 2, _BUSY_MOST)
                continue
            self._settle(call, reply=reply if error is None else None, error=error)
            if self.resting:
                # a job of ours has left the farm: room for one that was refused busy
                self.waiting.appendleft(heapq.heappop(self.resting)[2])
