"""The farm client: walks, queries, batches and terrain uploads on a Footfall
farm (proto/PROTOCOL.md), over footfall.transport."""

import itertools
import math
import os
import re
import secrets
import socket as _socket

from . import protocol
from .errors import BatchError, FootfallError, FootfallTimeout
from .params import check_count, check_format, check_queries, resolve_rig, split, walk_params
from .terrain import Terrain
from .terrain_id import is_terrain_id, named_id
from .transport import Call, Transport, load_curve_keys
from .walk import Walk

__all__ = ["Client"]

_CHUNK_MIN = 64 << 10
_UPLOAD_RESTARTS = 3
_WINDOW_MOST = 10_000


def _default_name():
    """A fairness key for this session: host, process, and a random tag."""
    host = _socket.gethostname()[:40] or "host"
    name = f"{host}-{os.getpid()}-{secrets.token_hex(2)}"
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)


class Client:
    """A client of a Footfall farm: a broker and its workers.

    ::

        from footfall import Client, Rig
        with Client("tcp://farm:5555", timeout=10, retries=2) as farm:
            walk = farm.walk("hills.ffb", "biped", steps=12, turn=4)
            print(walk.end_frame, [t.name for t in walk.tracks()])
            mel = farm.walk("hills.ffb", Rig.load("dog.json"), format="mel", steps=8)
            answers = farm.query("hills.ffb", [{"op": "snap", "p": [1, 0, 1]}])
            results = farm.batch([{"terrain": "hills.ffb", "rig": "spider", "steps": n}
                                  for n in range(200)], on_progress=print)

    Arguments:

    - ``endpoint``: the broker, e.g. ``tcp://farm:5555``
      (``footfall serve`` or ``footfall-broker`` listens there).
    - ``timeout``: seconds to wait for each attempt's reply (default 10).
      A walk that takes the farm longer than timeout x (retries + 1) to
      make fails: raise it for very long walks.
    - ``retries``: attempts after the first, with the same job id, so the
      job runs once (default 2). A farm that does not answer at all raises
      ``FootfallTimeout`` after timeout x (retries + 1) seconds: a client
      never hangs. While the farm answers other jobs of this client, a job
      still waiting in its queue is sent again without using up an attempt.
      A request the broker is too ``busy`` for is sent again after a
      growing pause (50 ms to 1 s), or as soon as one of this client's jobs
      leaves the farm, within the same bound.
    - ``client``: the fairness key the broker queues by (1 to 64 of
      ``[A-Za-z0-9_.-]``; default: host, process and a random tag). Clients
      may share one; their uploads are kept apart all the same.
    - ``in_flight``: how many jobs ``batch`` keeps on the farm at once
      (default 32, at most 10,000).
    - ``curve_cert`` and ``server_key``: CURVE encryption and
      authentication (docs/security.md), for a broker run with ``--curve``:
      this client's certificate (``footfall keygen NAME`` writes NAME and
      NAME_secret; give either, the secret key is needed) and the broker's
      public certificate, as the C command's ``--cert`` and
      ``--server-key``. Both or neither (default: a plain connection).
      Every socket the Client opens uses them. A broker that does not
      allow this client's key never answers: ``FootfallTimeout``.
    - ``max_message``: the largest reply taken, in bytes (default the
      protocol's frame limit, 64 MiB); ``context``: the ``zmq.Context`` to
      use (default the process's).

    Terrains: wherever a terrain is asked for, give a ``Terrain``, a terrain
    file's path (either format), ``(points, normals)``, or a content id (64
    hex digits) the farm's store already holds. A terrain is uploaded only
    when the store lacks it, and asked about once per Client.

    Rigs: a ``Rig``, a rig file's path, a template name (``biped``,
    ``quadruped``, ``hexapod``, ``spider``; a file of that name wins), or a
    rig's JSON text.

    Errors: a ``FootfallError`` whose ``code`` is the farm's
    (``bad_request``, ``unknown_terrain``, ``too_large``, ``busy``, ...,
    PROTOCOL.md §3) and whose ``message`` names the field or limit;
    ``FootfallTimeout`` (code ``timeout``) when the farm did not answer.
    Arguments are checked before anything is sent (``bad_request`` naming
    the parameter). Local problems (a terrain file that does not read)
    raise ``FootfallError`` with ``bad_input`` or ``io_error``.

    A call interrupted (Ctrl-C, or an exception from a callback) abandons
    what it had in flight: the socket is closed, so late replies are never
    read, and the next call opens another. ``close()`` (or leaving a
    ``with`` block, by an exception too) closes the Client for good; a
    closed or forgotten Client never holds up the interpreter's exit.

    One Client is one ZeroMQ socket: use it from one thread at a time (make
    one per thread).
    """

    def __init__(self, endpoint="tcp://127.0.0.1:5555", timeout=10.0, retries=2, client=None,
                 in_flight=32, max_message=protocol.MAX_MESSAGE, context=None, curve_cert=None,
                 server_key=None):
        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) \
                or not (math.isfinite(timeout) and 0 < timeout <= 86400):
            raise FootfallError("bad_request", f"timeout: {timeout!r} is not in (0, 86400] "
                                "seconds")
        retries = check_count(retries, "retries", 0, 100)
        in_flight = check_count(in_flight, "in_flight", 1, _WINDOW_MOST)
        name = client if client is not None else _default_name()
        if not protocol.is_id(name):
            raise FootfallError("bad_request", f"client: {name!r} is not 1 to 64 of "
                                "[A-Za-z0-9_.-]")
        self.endpoint = endpoint
        self.timeout = float(timeout)
        self.retries = retries
        self.name = name
        self.in_flight = in_flight
        curve = load_curve_keys(curve_cert, server_key)
        self.curve = curve is not None
        self._transport = Transport(endpoint, self.timeout, retries, max_message, context, curve)
        self._session = secrets.token_hex(6)
        # the broker keeps an upload under its sender's name: this one's own,
        # so that two Clients named alike never feed one upload
        self._uploader = f"{name[:51]}.{self._session}"
        self._jobs = itertools.count(1)
        self._uploaded = set()    # ids the farm's store holds, as far as this Client knows
        self._terrain_files = {}  # (path, size, mtime) -> id: a file is read once

    def close(self):
        """Close the socket (what is unsent is dropped). Safe twice; any
        call afterwards raises ``FootfallError``."""
        self._transport.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self):
        return f"<footfall.Client {self.endpoint} timeout={self.timeout} retries={self.retries}>"

    def new_job_id(self):
        """A job id unique to this Client: a random prefix and a counter."""
        return f"py{self._session}.{next(self._jobs)}"

    def _farm(self):
        """The transport to the farm; FootfallError once this Client is
        closed (checked first, before a terrain file is read for nothing)."""
        self._transport.socket()
        return self._transport

    # -- terrains --------------------------------------------------------------

    def upload_terrain(self, terrain, on_progress=None):
        """Make sure the farm's store holds the terrain; return its id.

        ``terrain``: a Terrain, a terrain file's path, or ``(points,
        normals)``. The store is asked first (``has``); only when it lacks
        the terrain is its canonical binary form put, in chunks of 4 MiB
        (halved while the broker says ``too_large``), each made from the
        samples as it is sent. ``on_progress(sent, total)`` (bytes) is
        called after each chunk (an upload the broker lost part-way, to a
        restart, starts again from 0). A terrain is asked about once per
        Client.
        """
        return self.ensure_terrain(terrain, on_progress)[0]

    def ensure_terrain(self, terrain, on_progress=None):
        """As ``upload_terrain``, returning ``(id, uploaded)``: whether the
        bytes had to be sent."""
        self._farm()
        given = named_id(terrain)
        if given is not None:
            if not self._has(given):
                raise FootfallError("unknown_terrain", f"terrain: the farm's store has no "
                                    f"terrain {given}: give its file (or a Terrain) to upload it")
            return given, False
        known = self._known_file(terrain)
        if known is not None:
            return known, False
        terrain = self._as_terrain(terrain)
        if self._has(terrain.id):
            return terrain.id, False
        self._put(terrain, on_progress)
        return terrain.id, True

    def has_terrain(self, terrain_id):
        """True when the farm's store holds the terrain with this id."""
        if not is_terrain_id(terrain_id):
            raise FootfallError("bad_request", "terrain: not 64 lowercase hex digits")
        return self._has(terrain_id)

    def _has(self, tid):
        if tid not in self._uploaded:
            reply = self._farm().call(protocol.TERRAIN,
                                      protocol.terrain_request("has", tid, self.name),
                                      protocol.REPLY_KEYS["has"])
            if reply.get("has") is not True:
                return False
            self._uploaded.add(tid)
        return True

    def _put(self, terrain, on_progress):
        tid, total = terrain.id, terrain.binary_size
        offset, chunk, restarts = 0, protocol.MAX_CHUNK, 0
        while True:
            length = min(chunk, total - offset)
            body = protocol.terrain_request("put", tid, self._uploader, offset, total,
                                            terrain.binary_chunk(offset, length))
            try:
                reply = self._farm().call(protocol.TERRAIN, body, protocol.REPLY_KEYS["put"])
            except FootfallError as e:
                if e.code == "too_large" and chunk > _CHUNK_MIN:
                    chunk //= 2  # refused before anything was kept: send less
                    continue
                if e.code == "bad_request" and e.message.startswith("offset:") \
                        and restarts < _UPLOAD_RESTARTS:
                    # a retried chunk the broker had already taken, or a broker
                    # restarted mid-upload: start again (offset 0 restarts it)
                    offset, restarts = 0, restarts + 1
                    continue
                raise
            offset += length
            complete = reply.get("complete") is True
            if on_progress:
                on_progress(total if complete else offset, total)
            if complete:
                break
            if offset >= total:
                raise FootfallError("internal", f"the broker took every byte of terrain {tid} "
                                    "but did not complete it")
        self._uploaded.add(tid)

    def _known_file(self, terrain):
        """The id of a terrain file this Client read before (the same size
        and time) and the store holds, else None: a file is read once."""
        key = _file_key(terrain)
        known = self._terrain_files.get(key)
        return known if known in self._uploaded else None

    def _as_terrain(self, terrain):
        if isinstance(terrain, Terrain):
            return terrain
        if isinstance(terrain, (tuple, list)) and len(terrain) == 2:
            return Terrain.from_arrays(terrain[0], terrain[1])
        if isinstance(terrain, (str, os.PathLike)):
            loaded = Terrain.load(os.fspath(terrain))
            key = _file_key(terrain)
            if key is not None:
                self._terrain_files[key] = loaded.id
            return loaded
        raise FootfallError("bad_request", "terrain: expected a Terrain, a file, (points, "
                            f"normals) or a terrain id, not {type(terrain).__name__}")

    def _terrain_id(self, terrain):
        given = named_id(terrain)
        if given is not None:
            return given  # an id: the farm says unknown_terrain if its store lacks it
        return self.upload_terrain(terrain)

    def _lost_terrain(self, call, terrain, terrain_id):
        """True when the farm no longer holds a terrain this Client uploaded
        (a broker started again on another store): it is forgotten, so the
        next try uploads it again."""
        if call.error is None or call.error.code != "unknown_terrain" \
                or named_id(terrain) is not None:
            return False
        self._uploaded.discard(terrain_id)
        return True

    # -- walks -----------------------------------------------------------------

    def walk(self, terrain, rig, format="json", **params):
        """Generate a walk on the farm.

        Returns a ``Walk`` for ``format="json"``, else the output's bytes
        (``mel``, ``anim``, ``csv``, ``svg``, ``usda``, ``gltf``, ``glb``):
        the same bytes ``footfall walk`` writes in-process. Parameters (PROTOCOL.md §4.1, all
        optional): ``steps`` (8), ``frames_per_step`` (12), ``start_frame``
        (1), ``fps`` (24), ``step_length``, ``step_height`` (the rig's),
        ``turn`` (degrees a step), ``max_turn`` (30), ``slope_adapt`` (0),
        ``at``, ``facing``, ``up`` ((x, y, z) placement), ``path`` (a list
        of waypoints; without ``steps`` the walk then goes to its end, up to
        10,000 steps), ``style`` (``"natural"`` or ``"thesis"``; default the
        rig's) and ``key_tolerance`` (the natural style's, 0.001). A walk
        that ends early is a success: read ``walk.warnings``.
        """
        output, _ = self.walk_output(terrain, rig, format, **params)
        return _result(output, format)

    def walk_output(self, terrain, rig, format="json", **params):
        """As ``walk``, but the output's bytes in every format, and the
        number of warnings the walk carries: ``(output, warnings)``."""
        self._farm()
        check_format(format)
        sent = walk_params(params)
        rig_json = resolve_rig(rig).to_json()
        for again in (False, True):
            terrain_id = self._terrain_id(terrain)
            call = self._walk_call(terrain_id, rig_json, format, sent)
            self._farm().exchange([call], refused_ends=True)
            if again or not self._lost_terrain(call, terrain, terrain_id):
                break
        if call.error is not None:
            raise call.error
        return _output(call.reply)

    def _walk_call(self, terrain_id, rig_json, format, params, job=None, index=0):
        job = job or self.new_job_id()
        return Call(protocol.WALK, lambda: protocol.walk_request(
            job, self.name, terrain_id, rig_json, format, params), job, index)

    # -- queries ---------------------------------------------------------------

    def query(self, terrain, queries):
        """Answer terrain queries on the farm, in order.

        ``queries``: dicts as docs/query-format.md has them:
        ``{"op": "snap", "p": [x, y, z]}``, ``{"op": "normal", "p": ...}``,
        ``{"op": "next", "from": ..., "dir": ..., "length": L}`` (optionally
        ``"reach"``, ``"max_angle"``). Returns one answer per query:
        ``{"index": i, "point": (x, y, z), "normal": (x, y, z)}``, or
        ``{"error": {"code": ..., "message": ...}}`` for a query that failed
        (``no_foothold``, or ``bad_request`` naming the field). Large lists
        go in several requests, in flight together.
        """
        self._farm()
        parts = split(check_queries(queries))
        for again in (False, True):
            terrain_id = self._terrain_id(terrain)
            calls = []
            for i, part in enumerate(parts):
                job = self.new_job_id()
                calls.append(Call(protocol.QUERY, protocol.query_request(
                    job, self.name, terrain_id, part), job, i))
            self._farm().exchange(calls, window=self.in_flight)
            if again or not any(self._lost_terrain(c, terrain, terrain_id) for c in calls):
                break
        answers = []
        for call, part in zip(calls, parts):
            if call.error is not None:
                raise call.error
            got = call.reply.get("answers")
            if not isinstance(got, list) or len(got) != len(part):
                raise FootfallError("internal", f"the farm answered "
                                    f"{len(got) if isinstance(got, list) else 0} of "
                                    f"{len(part)} queries")
            answers += [_answer(a) for a in got]
        return answers

    # -- status ----------------------------------------------------------------

    def status(self):
        """What the farm is doing (PROTOCOL.md §4.5), as a dict: ``broker``,
        ``jobs``, ``cache``, ``workers``, ``clients``."""
        reply = self._status_reply()
        return {k: v for k, v in reply.items() if k not in ("v", "ok")}

    def _status_reply(self):
        return self._farm().call(protocol.STATUS, protocol.status_request(),
                                 protocol.REPLY_KEYS[protocol.STATUS])

    # -- batches ---------------------------------------------------------------

    def batch(self, jobs, on_progress=None, in_flight=None, raise_errors=True, on_result=None,
              raw=False):
        """Many walks on the farm at once; the results in the jobs' order.

        ``jobs``: dicts, each ``{"terrain": ..., "rig": ..., "format":
        "json", ...walk parameters}`` and optionally ``"job"``, an id of your
        own (reuse it to find a recent result again). Terrains are uploaded
        first, each once. Up to ``in_flight`` jobs (1 to 10,000; the
        Client's, 32 by default) are on the farm at a time; the others wait
        here, their requests made only when they go. A job with no reply is
        sent again with the same id (see ``Client``); one the farm is busy
        for waits and goes again.

        ``on_progress(done, total)`` is called as each job settles (done
        grows by one each call, up to total), on the calling thread.
        ``on_result(index, result)``, also on the calling thread, gets each
        job's result (or its ``FootfallError``) as it settles, in whatever
        order the farm finishes them; then the results are not kept (their
        places in the returned list are None), so a batch of any size holds
        only what is in flight: write each one out as it comes. An exception
        from either callback stops the batch (the jobs in flight still run
        on the farm) and propagates.

        Each result is a ``Walk`` (json) or bytes; with ``raw``, the
        output's bytes in every format, JSON included (as ``walk_output``).
        When a job fails (a bad parameter, a rig that does not read, the
        farm's refusal, no reply in time), the others still run; then, with
        ``raise_errors`` (the default), ``BatchError`` is raised after every
        job has settled, carrying ``.results`` (each job's result, or its
        ``FootfallError``) and ``.failures`` (``(index, error)`` pairs); with
        ``raise_errors=False`` the results are returned with the errors in
        place of the failed jobs' results. When a job gets no reply at all
        while nothing else comes back either, the farm is taken as gone and
        every job left fails with ``FootfallTimeout`` at once (a batch takes
        about timeout x (retries + 1), not that for each job). A farm that
        cannot be reached while uploading raises ``FootfallTimeout``.
        """
        self._farm()
        window = self.in_flight if in_flight is None else \
            check_count(in_flight, "in_flight", 1, _WINDOW_MOST)
        jobs = list(jobs)
        total = len(jobs)
        results = [None] * total
        formats, rigs, terrains = {}, {}, {}
        settled = [0]

        def settle(index, result):
            if on_result is None or isinstance(result, FootfallError):
                results[index] = result
            settled[0] += 1
            if on_result is not None:
                on_result(index, result)
            if on_progress is not None:
                on_progress(settled[0], total)

        # first every rig and terrain, each read (and uploaded) once; then
        # the calls, each made only when there is room for it in flight
        for job in jobs:
            self._batch_inputs(job, rigs, terrains)

        def calls():
            for index, job in enumerate(jobs):
                try:
                    yield self._batch_call(index, job, formats, rigs, terrains)
                except FootfallError as e:
                    settle(index, e)

        def done(call):
            format = formats.pop(call.index)
            result = call.error
            if result is None:
                try:
                    result = _result(_output(call.reply)[0], "raw" if raw else format)
                except FootfallError as e:
                    result = e
            settle(call.index, result)

        self._farm().exchange(calls(), window=window, on_done=done)
        failures = [(i, r) for i, r in enumerate(results) if isinstance(r, FootfallError)]
        if failures and raise_errors:
            raise BatchError(results, failures)
        return results

    def _batch_inputs(self, job, rigs, terrains):
        """Read a job's rig and upload its terrain, unless an earlier job's
        were the same; a failure is kept for _batch_call to report (only
        losing the farm stops the batch)."""
        if not isinstance(job, dict):
            return
        if "rig" in job:
            _remember(rigs, _input_key(job["rig"]), lambda: resolve_rig(job["rig"]).to_json())
        if "terrain" in job:
            _remember(terrains, _input_key(job["terrain"]),
                      lambda: self._terrain_id(job["terrain"]))

    def _batch_call(self, index, job, formats, rigs, terrains):
        """A job's Call, its arguments checked."""
        if not isinstance(job, dict):
            raise FootfallError("bad_request", f"job {index}: expected a dict")
        params = {k: v for k, v in job.items() if k not in ("terrain", "rig", "format", "job")}
        for key in ("terrain", "rig"):
            if key not in job:
                raise FootfallError("bad_request", f"job {index}: '{key}' is required")
        format = check_format(job.get("format", "json"))
        job_id = job.get("job")
        if job_id is not None and not protocol.is_id(job_id):
            raise FootfallError("bad_request", f"job {index}: job: {job_id!r} is not a job id")
        sent = walk_params(params)
        rig_json = _recall(rigs, _input_key(job["rig"]))
        terrain_id = _recall(terrains, _input_key(job["terrain"]))
        formats[index] = format
        return self._walk_call(terrain_id, rig_json, format, sent, job_id, index)


def _file_key(terrain):
    """What tells a terrain file's version apart: its real path, size and
    modification time; None for what is not a file."""
    if not isinstance(terrain, (str, os.PathLike)):
        return None
    try:
        info = os.stat(terrain)
    except OSError:
        return None
    return os.path.realpath(terrain), info.st_size, info.st_mtime_ns


def _input_key(value):
    """What tells one job's rig or terrain from another's: a name (a path,
    an id, a template, JSON text) by its text, an object by its identity
    (the batch's job list holds it for the batch's length)."""
    if isinstance(value, (str, bytes, os.PathLike)):
        return os.fspath(value)
    return id(value)


def _remember(cache, key, make):
    """Keep make()'s value for key, or the FootfallError it raised (a batch
    names a bad rig or terrain file in every job that uses it, but reads it
    once); made once. Losing the farm is raised at once."""
    if key not in cache:
        try:
            cache[key] = make()
        except FootfallTimeout:
            raise
        except FootfallError as e:
            cache[key] = e


def _recall(cache, key):
    """What _remember kept for key: the value, or its error raised again."""
    value = cache[key]
    if isinstance(value, FootfallError):
        raise value
    return value


def _output(reply):
    """A walk reply's ``(output, warnings)``, checked."""
    output, warnings = reply.get("output"), reply.get("warnings")
    if not isinstance(output, bytes) or isinstance(warnings, bool) \
            or not isinstance(warnings, int):
        raise FootfallError("internal", "the farm's walk reply has no output")
    return output, warnings


def _result(output, format):
    """What a walk returns: a Walk for JSON (unless ``raw``), else bytes."""
    return Walk.from_json(output, "the farm's walk") if format == "json" else output


def _is_vector(value):
    return isinstance(value, list) and len(value) == 3 and all(
        isinstance(c, (int, float)) and not isinstance(c, bool) for c in value)


def _answer(answer):
    """One query answer, points and normals as tuples; anything that is not
    a hit or an error becomes an ``internal`` error answer."""
    if isinstance(answer, dict) and "error" in answer:
        code, message = protocol.failure(answer["error"])
        return {"error": {"code": code, "message": message}}
    if isinstance(answer, dict) and isinstance(answer.get("index"), int) \
            and not isinstance(answer["index"], bool) and _is_vector(answer.get("point")) \
            and _is_vector(answer.get("normal")):
        return {"index": answer["index"], "point": tuple(answer["point"]),
                "normal": tuple(answer["normal"])}
    return {"error": {"code": "internal", "message": "the farm's answer is neither a hit nor "
                      "an error"}}
