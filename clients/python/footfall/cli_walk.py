"""``python3 -m footfall walk`` and ``query``: on a farm, or by the C command.

With ``--server`` the walk or the queries go to the farm and the output is
what ``footfall walk --server`` / ``footfall query --server`` print (the
same bytes as in-process). Without it the C command runs them, when this
machine has one; otherwise the command says so and exits 69.
"""

import json
import os
import stat
import sys

from . import jsontext
from .cli import (CANTCREAT, DATA, NOINPUT, OK, UNAVAILABLE, Failed, Progress, Usage,
                  farm_options, forward, parse_double, parse_int, parse_vector, warn,
                  write_output)
from .errors import FootfallError
from .number import format_number
from .params import rig_named
from .protocol import FORMATS, format_of_output

#: The extensions an output's format is read from, as the C command lists
#: them (CLI_EXTENSIONS in clients/cli/cli.h).
EXTENSIONS = ".json, .mel, .anim, .csv, .svg, .usda, .usd, .gltf, .glb"
from .rig import STYLES

__all__ = ["cmd_walk", "cmd_query"]

DEFAULT_MAX_POINTS = 50_000_000

_WALK_OPTIONS = {
    "terrain": True, "rig": True, "steps": True, "step-length": True, "step-height": True,
    "frames-per-step": True, "start-frame": True, "fps": True, "turn": True, "path": True,
    "max-turn": True, "slope-adapt": True, "at": True, "facing": True, "up": True,
    "style": True, "key-tolerance": True, "format": True, "output": True, "max-points": True,
    "strict": False}

# option -> (parameter, lo, hi, lo excluded)
_RANGES = {"step-length": ("step_length", 0, 1000, True),
           "step-height": ("step_height", 0, 1000, False),
           "start-frame": ("start_frame", -1e6, 1e6, False),
           "fps": ("fps", 1, 1000, False), "turn": ("turn", -180, 180, False),
           "max-turn": ("max_turn", 0, 180, True), "slope-adapt": ("slope_adapt", 0, 10, False),
           "key-tolerance": ("key_tolerance", 0, 1000, False)}

_NO_ENGINE = ("no --server ENDPOINT given, and no C footfall command here to run it "
              "in-process (set $FOOTFALL_BIN or put footfall on PATH, or use --server)")


def _in_range(option, text, lo, hi, open_lo):
    value = parse_double("walk", f"--{option}", text)
    if value < lo or value > hi or (open_lo and value == lo):
        raise Usage("walk", f"--{option}: %g is outside %s%g, %g]" %
                    (value, "(" if open_lo else "[", lo, hi))
    return value


def _load_path(file):
    """Waypoints: a JSON array of [x, y, z], or an object {"waypoints": [...]}."""
    if not os.path.exists(file):
        raise FootfallError("io_error", f"{file}: No such file or directory")
    if os.path.isdir(file):
        raise FootfallError("io_error", f"{file}: is a directory")
    try:
        with open(file, "rb") as f:
            text = f.read()
    except OSError as e:
        raise FootfallError("io_error", f"{file}: {e.strerror}") from None
    root = jsontext.load(text, file)
    points = root.get("waypoints") if isinstance(root, dict) else root
    if not isinstance(points, list) or not points:
        raise FootfallError("bad_input", f"{file}: expected an array of waypoints [x, y, z]")
    if len(points) > 10000:
        raise FootfallError("bad_input", f"{file}: {len(points)} waypoints, more than the limit "
                            "of 10000")
    for w, point in enumerate(points):
        if not (isinstance(point, list) and len(point) == 3
                and all(jsontext.is_number(c) for c in point)):
            raise FootfallError("bad_input", f"{file}: waypoint {w}: expected [x, y, z] numbers")
    return [tuple(float(c) for c in p) for p in points]


def cmd_walk(argv):
    read = farm_options("walk", argv, _WALK_OPTIONS)
    if read is None:
        return OK
    server, options, args = read
    params, values = {}, {"strict": False, "max-points": DEFAULT_MAX_POINTS}
    for name, value in options:
        if name == "steps":
            params["steps"] = parse_int("walk", "--steps", value, 0, 100000)
        elif name == "frames-per-step":
            params["frames_per_step"] = parse_int("walk", "--frames-per-step", value, 1, 100000)
        elif name == "max-points":
            values[name] = parse_int("walk", "--max-points", value, 1, 4000000000)
        elif name in _RANGES:
            key, lo, hi, open_lo = _RANGES[name]
            params[key] = _in_range(name, value, lo, hi, open_lo)
        elif name in ("at", "facing", "up"):
            params[name] = parse_vector("walk", f"--{name}", value)
        elif name == "style":
            if value not in STYLES:
                raise Usage("walk", f"--style: '{value}' is not a style (natural or thesis)")
            params["style"] = value
        elif name == "strict":
            values["strict"] = True
        else:
            values[name] = value
    if args:
        raise Usage("walk", f"unexpected argument '{args[0]}'")
    if "terrain" not in values:
        raise Usage("walk", "--terrain is required")
    if "rig" not in values:
        raise Usage("walk", "--rig is required")
    output = values.get("output")
    format = values.get("format")
    if format is not None and format not in FORMATS:
        raise Usage("walk", f"--format: '{format}' is not one of {', '.join(FORMATS)}")
    if format is None and output != "-":
        try:
            format = format_of_output(output)
        except ValueError as e:
            raise Usage("walk", f"-o {output}: {e}") from None
        base = output.rsplit("/", 1)[-1] if output else ""
        if format is None and "." in base:
            # as the C command refuses it: walk.ma once got JSON
            raise Usage("walk", f"-o {output}: the extension '.{base.rsplit('.', 1)[1]}' names "
                                f"no format Footfall writes ({EXTENSIONS}): give --format F, "
                                f"or an -o ending in one of them")
    format = format or "json"
    if server.endpoint is None:
        code = forward(["walk"] + list(argv))
        if code is None:
            raise Failed(UNAVAILABLE, _NO_ENGINE)
        return code
    rig = rig_named(values["rig"])
    if "path" in values:
        params["path"] = _load_path(values["path"])
    client = server.connect()
    try:
        terrain_id = _upload(client, values["terrain"], values["max-points"])
        data, warnings = client.walk_output(terrain_id, rig, format, **params)
    finally:
        client.close()
    if warnings:
        warn(f"the walk has {warnings} warning(s): they are in its output")
    write_output(output, data)
    if values["strict"] and warnings:
        raise Failed(DATA, f"--strict: the walk has {warnings} warning(s)")
    return OK


def _upload(client, path, max_points):
    """Read the terrain file and make sure the farm holds it; its id."""
    from .terrain import Terrain  # numpy: only when a terrain is read
    terrain = Terrain.load(path, max_points)
    progress = Progress("uploading")
    try:
        return client.upload_terrain(terrain, lambda sent, total: progress.update(sent / total))
    finally:
        progress.done()


# ---------------------------------------------------------------------------
# query

LINE_MAX = 65536
_BATCH = 10000
_CODES = {"bad_request": "bad_request", "too_large": "too_large", "no_foothold": "no_foothold"}
_POINT_FIELDS = ("op", "p")
_NEXT_FIELDS = ("op", "from", "dir", "length", "reach", "max_angle")


def _error_line(number, code, message):
    text = f"line {number}: {message}" if number else message
    return '{"error":' + jsontext.json_string(text) + f',"code":"{code}"}}\n'


def _hit_line(answer):
    point = ",".join(format_number(v) for v in answer["point"])
    normal = ",".join(format_number(v) for v in answer["normal"])
    return f'{{"index":{answer["index"]},"point":[{point}],"normal":[{normal}]}}\n'


def _vector_field(root, field):
    if field not in root:
        raise ValueError(f'"{field}" is missing')
    value = root[field]
    if not isinstance(value, list) or len(value) != 3:
        raise ValueError(f'"{field}" must be an array of 3 numbers')
    for i, item in enumerate(value):
        if not jsontext.is_number(item):
            raise ValueError(f'"{field}"[{i}] must be a number')
    return value


def _number_field(root, field, required):
    if field not in root:
        if required:
            raise ValueError(f'"{field}" is missing')
        return None
    if not jsontext.is_number(root[field]):
        raise ValueError(f'"{field}" must be a number')
    return root[field]


def parse_query_line(line):
    """One query line (bytes) as a query dict, checked as ff_query_parse
    checks it; ValueError with its message otherwise. (A line that is not
    JSON is described in Python's words: the C command quotes jansson.)"""
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(f"not JSON: unable to decode byte 0x{line[e.start]:02x} "
                         f"(column {e.start + 1})") from None
    try:
        root = json.loads(text, object_pairs_hook=jsontext._no_duplicates,
                          parse_constant=jsontext._no_constants,
                          parse_float=jsontext._finite_float)
    except json.JSONDecodeError as e:
        raise ValueError(f"not JSON: {e.msg} (column {e.colno})") from None
    except (ValueError, RecursionError) as e:
        raise ValueError(f"not JSON: {e} (column 1)") from None
    if not isinstance(root, (dict, list)):
        raise ValueError("not JSON: '[' or '{' expected (column 1)")
    if not isinstance(root, dict):
        raise ValueError("a query must be a JSON object")
    op = root.get("op")
    if not isinstance(op, str):
        raise ValueError('"op" is missing (one of snap, next, normal)')
    if op not in ("snap", "normal", "next"):
        raise ValueError(f"\"op\": '{op[:40]}' is not one of snap, next, normal")
    known = _NEXT_FIELDS if op == "next" else _POINT_FIELDS
    for key in root:
        if key not in known:
            raise ValueError(f'"{key[:60]}" is not a field of this query')
    if op != "next":
        return {"op": op, "p": _vector_field(root, "p")}
    query = {"op": op, "from": _vector_field(root, "from"), "dir": _vector_field(root, "dir"),
             "length": _number_field(root, "length", True)}
    for key in ("reach", "max_angle"):
        value = _number_field(root, key, False)
        if value is not None:
            query[key] = value
    return query


def _read_lines(stream):
    """(number, line, too_long) for every line, LF-terminated (the LF
    dropped, a CR kept: to JSON it is white space)."""
    number = 0
    while True:
        line = stream.readline(LINE_MAX + 1)
        if not line:
            return
        number += 1
        too_long = False
        if len(line) > LINE_MAX and not (len(line) == LINE_MAX + 1 and line.endswith(b"\n")):
            too_long = True
            rest = line
            while rest and not rest.endswith(b"\n"):
                rest = stream.readline(1 << 20)
        yield number, line.rstrip(b"\n") if not too_long else b"", too_long


def _is_blank(line):
    return all(c in b" \t\r" for c in line)


def cmd_query(argv):
    read = farm_options("query", argv, {"terrain": True, "input": True, "output": True,
                                        "max-points": True})
    if read is None:
        return OK
    server, options, args = read
    values = {"max-points": DEFAULT_MAX_POINTS}
    for name, value in options:
        if name == "max-points":
            values[name] = parse_int("query", "--max-points", value, 1, 4000000000)
        else:
            values[name] = value
    if args:
        raise Usage("query", f"unexpected argument '{args[0]}'")
    if "terrain" not in values:
        raise Usage("query", "--terrain is required")
    if server.endpoint is None:
        code = forward(["query"] + list(argv))
        if code is None:
            raise Failed(UNAVAILABLE, _NO_ENGINE)
        return code
    client = server.connect()
    try:
        terrain_id = _upload(client, values["terrain"], values["max-points"])
        return _answer_all(client, terrain_id, values.get("input"), values.get("output"))
    finally:
        client.close()


def _open_streams(source, target):
    if source and source != "-":
        try:
            stream = open(source, "rb")
        except IsADirectoryError:
            raise Failed(NOINPUT, f"{source}: is a directory") from None
        except OSError as e:
            raise Failed(NOINPUT, f"{source}: {e.strerror}") from None
    else:
        stream = sys.stdin.buffer
    info = os.fstat(stream.fileno())
    if stat.S_ISDIR(info.st_mode):
        raise Failed(NOINPUT, f"{source or '<stdin>'}: is a directory")
    interactive = not stat.S_ISREG(info.st_mode)
    if target and target != "-":
        try:
            out = open(target, "wb")
        except OSError as e:
            raise Failed(CANTCREAT, f"{target}: {e.strerror}") from None
    else:
        sys.stdout.flush()
        out = sys.stdout.buffer
    return stream, out, interactive


def _answer_all(client, terrain_id, source, target):
    stream, out, interactive = _open_streams(source, target)
    batch = 1 if interactive else _BATCH
    answered = failed = 0
    lines = _read_lines(stream)
    try:
        while True:
            pending, queries = [], []   # pending: a ready line, or the index of a query
            for number, line, too_long in lines:
                if not too_long and _is_blank(line):
                    continue
                if too_long:
                    pending.append(_error_line(number, "too_large",
                                               "longer than the 65536-byte line limit"))
                    failed += 1
                else:
                    try:
                        queries.append(parse_query_line(line))
                        pending.append((number, len(queries) - 1))
                    except ValueError as e:
                        pending.append(_error_line(number, "bad_request", str(e)))
                        failed += 1
                if len(pending) >= batch:
                    break
            if not pending:
                break
            answered += len(pending)
            answers = client.query(terrain_id, queries) if queries else []
            text = []
            for item in pending:
                if isinstance(item, str):
                    text.append(item)
                    continue
                number, index = item
                answer = answers[index]
                if "error" in answer:
                    error = answer["error"]
                    text.append(_error_line(number, _CODES.get(error["code"], "internal"),
                                            error["message"]))
                    failed += 1
                else:
                    text.append(_hit_line(answer))
            out.write("".join(text).encode("utf-8"))
            out.flush()
    except OSError as e:
        raise Failed(CANTCREAT, f"writing the answers failed: {e.strerror}") from None
    finally:
        if stream is not sys.stdin.buffer:
            stream.close()
        if out is not sys.stdout.buffer:
            out.close()
    if failed:
        raise Failed(DATA, f"{failed} of {answered} queries failed (see their error answers)")
    return OK
