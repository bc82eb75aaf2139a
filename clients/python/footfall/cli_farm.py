"""``python3 -m footfall upload``, ``status`` and ``batch``: the farm commands.

They print what the C command's (clients/cli/cmd_farm.c, cmd_batch.c)
print: the same upload line, status table and JSON, batch summary, and the
same exit codes.
"""

import base64
import hashlib
import json
import os
import signal
import sys
import time

from . import jsontext
from .cli import (CANTCREAT, DATA, NOINPUT, OK, UNAVAILABLE, Failed, Progress, Usage,
                  farm_failure, farm_options, parse_int, write_output)
from .errors import FootfallError, FootfallTimeout
from .number import format_number
from .params import rig_named, walk_params
from .protocol import FORMATS, format_of_output, is_id
from .rig import STYLES

__all__ = ["cmd_upload", "cmd_status", "cmd_batch", "status_json", "status_table"]


def _require_server(command, server):
    if server.endpoint is None:
        raise Usage(command, "--server ENDPOINT is required")


# ---------------------------------------------------------------------------

def cmd_upload(argv):
    read = farm_options("upload", argv, {})
    if read is None:
        return OK
    server, _, args = read
    _require_server("upload", server)
    if len(args) != 1:
        raise Usage("upload", "expected one TERRAIN file")
    from .terrain import Terrain
    client = server.connect()
    progress = Progress("uploading")
    try:
        terrain = Terrain.load(args[0])
        tid, uploaded = client.ensure_terrain(
            terrain, lambda sent, total: progress.update(sent / total))
    finally:
        progress.done()
        client.close()
    what = "uploaded" if uploaded else "already in the farm's store"
    sys.stdout.write(f"{tid} {args[0]} ({what})\n")
    return OK


# ---------------------------------------------------------------------------

def status_json(value):
    """A decoded msgpack value as ff_mp_to_json renders it: compact, numbers
    as Footfall writes them, binaries in base64."""
    if value is None:
        return "null"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return format_number(value)
    if isinstance(value, str):
        return jsontext.json_string(value)
    if isinstance(value, bytes):
        return '"' + base64.b64encode(value).decode("ascii") + '"'
    if isinstance(value, list):
        return "[" + ",".join(status_json(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(
            (jsontext.json_string(k) if isinstance(k, str) else
             jsontext.json_string(status_json(k))) + ":" + status_json(v)
            for k, v in value.items()) + "}"
    return "null"


def _int(obj, key):
    value = obj.get(key) if isinstance(obj, dict) else None
    return value if isinstance(value, int) and not isinstance(value, bool) else 0


def status_table(status):
    """The status reply as ``footfall status`` prints it."""
    broker = status.get("broker") if isinstance(status.get("broker"), dict) else {}
    jobs = status.get("jobs") if isinstance(status.get("jobs"), dict) else {}
    cache = status.get("cache") if isinstance(status.get("cache"), dict) else {}
    version, uptime = broker.get("version"), broker.get("uptime_s")
    lines = ["broker    %s, up %.0f s, store: %d terrains, %d bytes%s" % (
        version if isinstance(version, str) else "?",
        uptime if isinstance(uptime, (int, float)) and not isinstance(uptime, bool) else 0.0,
        _int(broker, "store_terrains"), _int(broker, "store_bytes"),
        ", shutting down" if broker.get("shutting_down") is True else "")]
    lines.append("jobs      %d queued, %d running, %d done, %d failed, %d requeued, %d refused "
                 "busy" % tuple(_int(jobs, k) for k in ("queued", "running", "done", "failed",
                                                         "requeued", "rejected_busy")))
    rate = cache.get("hit_rate")
    rate = 100 * rate if isinstance(rate, (int, float)) and not isinstance(rate, bool) else 0.0
    lines.append("cache     %d hits, %d misses (hit rate %.1f%%)" % (
        _int(cache, "hits"), _int(cache, "misses"), rate))
    lines.append("")
    lines.append("%-34s %-16s %-20s %7s %7s %5s %5s %9s %15s  %s" % (
        "worker", "name", "host", "pid", "threads", "conns", "busy", "jobs", "cache MB",
        "cached terrains"))
    workers = status.get("workers") if isinstance(status.get("workers"), list) else []
    for w in workers:
        w = w if isinstance(w, dict) else {}
        name = w.get("worker") if isinstance(w.get("worker"), str) else ""
        mb = "%.1f/%.1f" % (_int(w, "cache_bytes") / 1048576.0, _int(w, "cache_limit") / 1048576.0)
        cached = w.get("cached") if isinstance(w.get("cached"), list) else []
        shown = []
        for k, t in enumerate(cached):
            if k == 3:
                shown.append("+%d more" % (len(cached) - 3))
                break
            shown.append(("" if k == 0 else " ") + (t[:12] if isinstance(t, str) else "?"))
        # who it is: older workers report none of these ("-")
        label = w.get("name") if isinstance(w.get("name"), str) else "-"
        host = w.get("host") if isinstance(w.get("host"), str) else "-"
        pid = str(_int(w, "pid")) if _int(w, "pid") > 0 else "-"
        lines.append("%-34.34s %-16.16s %-20.20s %7s %7d %5d %5d %9d %15s  %s" % (
            name or "(not reported yet)", label, host, pid, _int(w, "threads"), _int(w, "connections"),
            _int(w, "busy"), _int(w, "jobs_done"), mb, "".join(shown)))
    if not workers:
        lines.append("(no workers)")
    clients = status.get("clients") if isinstance(status.get("clients"), list) else []
    if clients:
        lines.append("")
        lines.append("%-40s %8s %8s" % ("client", "queued", "running"))
        for c in clients:
            c = c if isinstance(c, dict) else {}
            name = c.get("client") if isinstance(c.get("client"), str) else "?"
            lines.append("%-40.40s %8d %8d" % (name, _int(c, "queued"), _int(c, "running")))
    return "\n".join(lines) + "\n"


def cmd_status(argv):
    read = farm_options("status", argv, {"json": False})
    if read is None:
        return OK
    server, options, args = read
    _require_server("status", server)
    if args:
        raise Usage("status", f"unexpected argument '{args[0]}'")
    if not any(a == "--retries" or a.startswith("--retries=") for a in argv):
        server.retries = 0  # a look at the farm: one timeout, as in C (--retries asks for more)
    client = server.connect()
    try:
        reply = client._status_reply()  # the whole reply: --json prints it as the C command does
    finally:
        client.close()
    if options:  # --json
        write_output(None, (status_json(reply) + "\n").encode("utf-8"))
    else:
        sys.stdout.write(status_table(reply))
    return OK


# ---------------------------------------------------------------------------
# batch: one walk job a line

_JOB_KEYS = ("terrain", "rig", "out", "format", "job")
_FLOATS = ("step_length", "step_height", "start_frame", "fps", "turn", "max_turn", "slope_adapt",
           "key_tolerance")


class _Job:
    """A line of the jobs file: its number, job id and output file, the
    walk to ask for (a Client.batch job) while it is pending, how it ended,
    and its manifest entry's fields (the canonical request, the terrain)."""
    __slots__ = ("line", "job", "out", "walk", "state", "error", "request", "terrain")

    def __init__(self, line):
        self.line, self.job, self.out, self.walk = line, "", None, None
        self.state, self.error = "failed", ""
        self.request = self.terrain = None


MANIFEST = ".footfall-batch.jsonl"
INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a ^C, and as the C command exits


class _Manifest:
    """What made each output of a batch directory: DIR/.footfall-batch.jsonl,
    one {"out", "request", "terrain", "engine"} object a line, appended as
    each output is written, the last line naming an output counting. The C
    command's (clients/cli/batch_manifest.h), read and written alike."""

    def __init__(self, directory):
        self.path = os.path.join(directory, MANIFEST)
        self.entries, self.file = {}, None
        try:
            with open(self.path, "rb") as stream:
                warned = False
                for number, raw in enumerate(stream, 1):
                    if not raw.strip(b" \t\r\n") or self._read(raw) or warned:
                        continue
                    sys.stderr.write(f"footfall: warning: {self.path}: line {number} is not an "
                                     "entry (out, request, terrain, engine); its output, if any, "
                                     "is made again\n")
                    warned = True
        except FileNotFoundError:
            pass
        except IsADirectoryError:
            raise Failed(NOINPUT, f"{self.path}: read error") from None
        except OSError as e:
            raise Failed(NOINPUT, f"{self.path}: {e.strerror}") from None

    def _read(self, raw):
        try:
            entry = json.loads(raw)
        except ValueError:
            return False
        fields = [entry.get(k) for k in ("out", "request", "terrain", "engine")] \
            if isinstance(entry, dict) else []
        if len(fields) != 4 or not all(isinstance(f, str) for f in fields) \
                or "\n" in fields[1] or "\n" in fields[2]:
            return False
        self.entries[fields[0]] = tuple(fields[1:])
        return True

    def matches(self, out, request, terrain, engine):
        return self.entries.get(out) == (request, terrain, engine)

    def record(self, out, request, terrain, engine):
        """Append out's entry; ValueError naming the file when it cannot."""
        line = json.dumps({"out": out, "request": request, "terrain": terrain, "engine": engine},
                          separators=(",", ":"), ensure_ascii=False) + "\n"
        try:
            if self.file is None:
                self.file = open(self.path, "ab")
            self.file.write(line.encode("utf-8"))
            self.file.flush()
        except OSError as e:
            raise ValueError(f"{self.path[:400]}: cannot record the output: {e.strerror}") \
                from None
        self.entries[out] = (request, terrain, engine)

    def close(self):
        if self.file is not None:
            self.file.close()
            self.file = None


def _canonical_value(value):
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return format_number(value)
    if isinstance(value, list):
        return "[" + ",".join(_canonical_value(v) for v in value) + "]"
    return json.dumps(value, ensure_ascii=False, separators=(",", ":"))


def canonical_request(line, fmt, terrain_id, rig_json):
    """A job line's canonical request, as batch_manifest.h's
    cli_manifest_request writes it: the line's keys but out, job, terrain,
    rig and format, with format, rig (BLAKE2b-128 of its canonical JSON)
    and terrain (its id), sorted, integers as written and other numbers as
    the engine writes them."""
    fields = {k: v for k, v in line.items() if k not in _JOB_KEYS}
    fields.update(format=fmt, rig=hashlib.blake2b(rig_json.encode(), digest_size=16).hexdigest(),
                  terrain=terrain_id)
    return "{" + ",".join(f'"{k}":{_canonical_value(fields[k])}' for k in sorted(fields)) + "}"


def _vector(value, key):
    if not isinstance(value, list) or len(value) != 3:
        raise ValueError(f'"{key}" must be [x, y, z]')
    for a, item in enumerate(value):
        if not jsontext.is_number(item):
            raise ValueError(f'"{key}"[{a}] must be a number')
    return tuple(value)


def _job_params(line):
    """A line's walk parameters, as cmd_batch.c's s_params reads them."""
    params = {}
    for key, value in line.items():
        if key in _JOB_KEYS:
            continue
        integer = isinstance(value, int) and not isinstance(value, bool)
        if key in ("steps", "frames_per_step") and integer:
            params[key] = value
        elif key in _FLOATS and jsontext.is_number(value):
            params[key] = value
        elif key == "style" and isinstance(value, str):
            if value not in STYLES:
                raise ValueError(f"\"style\": '{value[:20]}' is not natural or thesis")
            params[key] = value
        elif key in ("at", "facing", "up"):
            params[key] = _vector(value, key)
        elif key == "path" and isinstance(value, list) and len(value) <= 10000:
            points = [_vector(p, "path") for p in value]
            if points:
                params["path"] = points
            if "steps" not in line:
                params["steps"] = 10000
        else:
            raise ValueError(f'"{key[:60]}" is not a job key, or not of its type')
    return params


class _Batch:
    def __init__(self, client, directory, jobs_path="-", manifest=None):
        self.client, self.directory, self.manifest = client, directory, manifest
        self.engine = None  # the farm's version, asked once
        # relative paths in a jobs file are its directory's (stdin: the cwd's)
        self.base = "" if jobs_path == "-" else (os.path.dirname(jobs_path) or ".")
        self.terrains, self.rigs = {}, {}
        self.jobs = []  # as read, kept when a terrain stops the batch part-way

    def resolve(self, path):
        return path if os.path.isabs(path) or not self.base else os.path.join(self.base, path)

    def rig_json(self, spec):
        if spec not in self.rigs:
            path = self.resolve(spec)
            try:
                self.rigs[spec] = rig_named(path if os.path.exists(path) else spec).to_json()
            except FootfallError as e:
                self.rigs[spec] = e
        if isinstance(self.rigs[spec], FootfallError):
            raise ValueError(self.rigs[spec].message)
        return self.rigs[spec]

    def terrain_id(self, path):
        """Read and upload the first time a line names the file. A file
        that cannot be read fails the lines naming it (ValueError); only the
        farm failing the upload stops the batch, as in the C command."""
        path = self.resolve(path)
        if path not in self.terrains:
            from .terrain import Terrain
            try:
                terrain = Terrain.load(path)
            except FootfallError as e:
                self.terrains[path] = ValueError(
                    "terrain: " + e.message if path in e.message else
                    f"terrain {path[:200]}: {e.message}")
            else:
                self.terrains[path] = self.client.upload_terrain(terrain)
        if isinstance(self.terrains[path], ValueError):
            raise self.terrains[path]
        return self.terrains[path]

    def engine_version(self):
        """The farm's version, as its broker reports it: the engine the
        manifest records as having made an output."""
        if self.engine is None:
            version = self.client.status().get("broker", {}).get("version")
            self.engine = version if isinstance(version, str) and version else "?"
        return self.engine

    def read(self, job, raw):
        try:
            line = jsontext.load(raw, "line")
        except FootfallError as e:
            raise ValueError("not JSON: " + e.message.split(": ", 1)[-1]) from None
        if not isinstance(line, dict):
            raise ValueError("a job must be a JSON object")
        terrain, rig = line.get("terrain"), line.get("rig")
        fmt, out, given = line.get("format"), line.get("out"), line.get("job")
        if not isinstance(terrain, str) or not isinstance(rig, str):
            raise ValueError('"terrain" and "rig" (strings) are required')
        given = given if isinstance(given, str) else None
        if given is not None and not is_id(given):
            raise ValueError(f"\"job\": '{given[:64]}' is not a job id")
        fmt = fmt if isinstance(fmt, str) else None
        if fmt is not None and fmt not in FORMATS:
            raise ValueError(f"\"format\": '{fmt[:20]}' is not one of {', '.join(FORMATS)}")
        out = out if isinstance(out, str) else None
        if out is not None and ("/" in out or out in ("..", "")):
            raise ValueError(f"\"out\": '{out[:60]}' must be a plain file name")
        if out == MANIFEST:
            raise ValueError(f"\"out\": '{MANIFEST}' is the batch's manifest")
        params = _job_params(line)
        rig_json = self.rig_json(rig)
        terrain_id = self.terrain_id(terrain)
        engine = self.engine_version()
        if fmt is None:
            try:
                fmt = format_of_output(out) or "json"
            except ValueError as e:
                raise ValueError(f"\"out\": '{out[:60]}': {e}") from None
        # the id: given, or the hash of what the job is, so a run again asks
        # for the same job and finds the broker's recent result
        job.job = given or hashlib.blake2b(raw + terrain_id.encode() + rig_json.encode(),
                                           digest_size=16).hexdigest()
        name = out or f"{job.job}.{fmt}"
        job.out = os.path.join(self.directory, name)
        job.request, job.terrain = canonical_request(line, fmt, terrain_id, rig_json), terrain_id
        if os.path.exists(job.out) and self.manifest.matches(name, job.request, terrain_id,
                                                             engine):
            job.state = "skipped"  # made from this very job: nothing to do
            return
        try:
            walk_params(params)
        except FootfallError as e:
            raise ValueError(f"{e.code}: {e.message}") from None
        job.walk = dict(params, terrain=terrain_id, rig=rig_json, format=fmt, job=job.job)
        job.state = "pending"


def _read_jobs(batch, path):
    jobs = batch.jobs
    try:
        stream = sys.stdin.buffer if path == "-" else open(path, "rb")
    except IsADirectoryError:
        raise Failed(NOINPUT, f"{path}: read error") from None  # opened, then unreadable, to C
    except OSError as e:
        raise Failed(NOINPUT, f"{path}: {e.strerror}") from None
    try:
        for number, raw in enumerate(stream, 1):
            if _interrupted[0]:
                break
            if not raw.strip(b" \t\r\n"):
                continue
            if len(jobs) == 1000000:
                raise Failed(DATA, f"{path}: more than 1000000 jobs")
            job = _Job(number)
            jobs.append(job)
            try:
                batch.read(job, raw)
            except ValueError as e:
                job.state, job.error = "failed", str(e)
    except OSError:
        raise Failed(NOINPUT, f"{path}: read error") from None
    finally:
        if stream is not sys.stdin.buffer:
            stream.close()
    return jobs


class _Silent(Exception):
    """The broker answered nothing for the batch's timeout x attempts."""


class _Interrupted(Exception):
    """^C, taken where the batch can stop cleanly (between replies)."""


_interrupted = [False]  # set by the batch's SIGINT handler


def _on_interrupt(signal_number, frame):
    _interrupted[0] = True


class _Watch:
    """The batch's one clock: the broker's last sign of life is any reply
    the transport receives, and when none has come for timeout x attempts
    the batch stops (``_Silent`` out of the receive), whatever each job's
    own attempts say. Client.batch alone gives up only after a job first
    sent since the last reply has used up its attempts: seconds more on a
    farm that went away with jobs queued.

    Until the transport offers this (an on-reply hook, or the clock itself),
    it wraps that one Transport's ``_receive`` for the batch's duration."""

    def __init__(self, client):
        self.transport = client._farm()
        self.limit = client.timeout * (client.retries + 1)
        self.life = time.monotonic()
        self.receive = self.transport._receive

    def _receive(self, wait):
        if _interrupted[0]:
            raise _Interrupted()
        got = self.receive(wait)
        now = time.monotonic()
        if got:
            self.life = now
        elif now - self.life >= self.limit:
            raise _Silent()
        return got

    def __enter__(self):
        self.life = time.monotonic()
        self.transport._receive = self._receive
        return self

    def __exit__(self, *_):
        self.transport._receive = self.receive


def _run(client, jobs, in_flight, endpoint, batch):
    """Every pending job on the farm (Client.batch), each output written as
    its reply comes. Returns OK, or UNAVAILABLE after saying once that the
    broker fell silent (Client.batch then fails every job left at once)."""
    pending = [j for j in jobs if j.state == "pending"]
    progress = Progress("batch")
    total, before = len(jobs), len(jobs) - len(pending)
    silent = False

    def write(index, result):
        job = pending[index]
        job.state = "failed"
        if isinstance(result, FootfallTimeout):
            job.error = "not done: the broker is silent"
        elif isinstance(result, FootfallError):
            job.error = "%.40s: %.400s" % (result.code, result.message)
        else:
            try:
                write_output(job.out, result)
            except Failed:
                job.error = f"{job.out}: cannot write"
                return
            try:
                batch.manifest.record(os.path.basename(job.out), job.request, job.terrain,
                                      batch.engine)
                job.state = "done"
            except ValueError as e:  # written, but a run again could not trust it
                job.error = str(e)

    def walks():
        for job in pending:
            walk, job.walk = job.walk, None  # held by the batch from here
            yield walk

    watch = _Watch(client)
    try:
        with watch:
            client.batch(walks(), in_flight=in_flight, raise_errors=False, on_result=write,
                         raw=True,
                         on_progress=lambda done, _: progress.update((before + done) / total))
    except _Silent:
        silent = True
    except _Interrupted:
        return INTERRUPTED
    finally:
        progress.done()
    left = 0
    for job in pending:
        if job.state == "pending" or job.error == "not done: the broker is silent":
            job.state, job.error = "failed", "not done: the broker is silent"
            left += 1
    if not left and not silent:
        return OK
    sys.stderr.write("footfall: batch: the broker at %s has answered nothing for %.1f s "
                     "(--timeout %.3g s x %d attempts); giving up on the %d job%s not done\n"
                     % (endpoint, time.monotonic() - watch.life, client.timeout,
                        client.retries + 1, left, "" if left == 1 else "s"))
    return UNAVAILABLE


def cmd_batch(argv):
    read = farm_options("batch", argv, {"in-flight": True, "output": True})
    if read is None:
        return OK
    server, options, args = read
    in_flight, directory = 16, None
    for name, value in options:
        if name == "in-flight":
            in_flight = parse_int("batch", "--in-flight", value, 1, 10000)
        else:
            directory = value
    if len(args) != 1:
        raise Usage("batch", "expected one JOBS.jsonl file")
    _require_server("batch", server)
    if directory is None:
        raise Usage("batch", "-o DIR is required")
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as e:
        raise Failed(CANTCREAT, f"{directory}: {e.strerror}") from None
    manifest = _Manifest(directory)
    client = server.connect(in_flight)
    batch, code = _Batch(client, directory, args[0], manifest), OK
    # ^C ends the batch where it can stop cleanly, with its summary
    _interrupted[0] = False
    before = signal.signal(signal.SIGINT, _on_interrupt)
    try:
        code = _run(client, _read_jobs(batch, args[0]), in_flight, server.endpoint, batch)
    except FootfallError as e:
        failure = farm_failure(e)
        sys.stderr.write(f"footfall: {failure.message}\n")
        code = failure.code
    except Failed as e:  # the jobs file: the summary follows all the same, as in C
        sys.stderr.write(f"footfall: {e.message}\n")
        code = e.code
    finally:
        signal.signal(signal.SIGINT, before)
        client.close()
        manifest.close()
    if _interrupted[0]:  # what is not done fails as not done
        left = 0
        for job in batch.jobs:
            if job.state == "pending":
                job.state, job.error = "failed", "not done: interrupted"
                left += 1
        sys.stderr.write(f"footfall: batch: interrupted; {left} job{'' if left == 1 else 's'} "
                         "not done\n")
        code = INTERRUPTED
    jobs = batch.jobs
    counts = {s: sum(1 for j in jobs if j.state == s) for s in ("done", "skipped", "failed")}
    sys.stderr.write("footfall batch: %d job%s: %d written, %d skipped (already there), "
                     "%d failed\n" % (len(jobs), "" if len(jobs) == 1 else "s", counts["done"],
                                      counts["skipped"], counts["failed"]))
    for job in jobs:
        if job.state == "failed":
            sys.stderr.write(f"  line {job.line}{' job ' if job.job else ''}{job.job}: "
                             f"{job.error}\n")
    if code == OK and counts["failed"]:
        code = DATA
    return code
