"""What a walk or a query is asked with, checked once for every transport.

``walk_params`` checks the keyword parameters of ``walk`` (their names,
types, finiteness and the protocol's limits; the engine checks the ranges,
in the words of ``footfall walk``) and keeps only those to send: a
parameter equal to its default is left out, as the C codec leaves it out.
``resolve_rig`` turns what a caller names as a rig into a ``Rig``
(``rig_named``: the command line's file-or-template rule);
``check_queries`` checks a batch of queries; ``check_count`` the Client's
whole-number settings.
"""

import math
import os
from pathlib import Path

from .errors import FootfallError
from .protocol import FORMATS, MAX_QUERIES, PARAMS
from .rig import STYLES, TEMPLATES, Rig

__all__ = ["walk_params", "check_format", "resolve_rig", "rig_named", "check_queries",
           "check_count", "MAX_STEPS", "MAX_WAYPOINTS", "PATH_STEPS"]

MAX_STEPS = 100_000
MAX_WAYPOINTS = 10_000
#: With a path and no ``steps``, a walk goes on to the path's end, or this many steps.
PATH_STEPS = 10_000

_INTS = ("steps", "frames_per_step")
_EXACT = 1 << 53       # integers a double holds exactly
_INT64 = 1 << 63
_VECTORS = ("at", "facing", "up")


def _fail(where, what):
    return FootfallError("bad_request", f"{where}: {what}")


def _plain(value):
    """A numpy scalar as the Python number it holds."""
    if hasattr(value, "item") and not isinstance(value, (list, tuple)) \
            and getattr(value, "ndim", 0) == 0:
        return value.item()
    return value


def _real(value, where):
    """A finite number; an integer beyond 2^53 becomes the double the C
    side would make of it (msgpack carries integers only to 64 bits)."""
    value = _plain(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(where, "expected a number")
    if isinstance(value, int) and abs(value) > _EXACT:
        try:
            value = float(value)
        except OverflowError:
            raise _fail(where, "is too large for a double") from None
    if not math.isfinite(value):
        raise _fail(where, f"{value} is not finite")
    return value


def check_count(value, where, lo, hi):
    """A whole number from lo to hi (a numpy integer will do), for the
    Client's own settings: ``retries``, ``in_flight``."""
    value = _plain(value)
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise FootfallError("bad_request", f"{where}: {value!r} is not a whole number from "
                            f"{lo} to {hi}")
    return value


def _vector(value, where):
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__") or len(value) != 3:
        raise _fail(where, "expected [x, y, z] (3 numbers)")
    return tuple(_real(c, f"{where}[{i}]") for i, c in enumerate(value))


def _same(a, b):
    """Equal bit for bit: -0 is not 0, so leaving out a "default" never
    changes what the walk gets."""
    return float(a) == float(b) and math.copysign(1.0, float(a)) == math.copysign(1.0, float(b))


def walk_params(params):
    """The parameters to send, checked, in the codec's order (a dict).

    ``params``: steps, step_length, step_height, frames_per_step,
    start_frame, fps, turn, max_turn, slope_adapt, at, facing, up, path,
    style ("natural" or "thesis"; default: the rig's), key_tolerance (see
    PROTOCOL.md §4.1). With a ``path`` and no ``steps`` the walk may make up
    to 10,000 steps (it ends at the path's end), as ``footfall walk --path``.
    """
    for key in params:
        if key not in PARAMS:
            raise FootfallError("bad_request", f"params: '{key}' is not a walk parameter (one "
                                f"of {', '.join(PARAMS)})")
    given = {k: v for k, v in params.items() if v is not None}
    checked = {}
    for key in PARAMS:
        if key not in given:
            continue
        value, where = given[key], f"params.{key}"
        if key in _INTS:
            value = _plain(value)
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            if isinstance(value, bool) or not isinstance(value, int):
                raise _fail(where, "expected an integer")
            if not -_INT64 <= value < _INT64:
                raise _fail(where, f"{value} does not fit in 64 bits")
            if key == "steps" and not 0 <= value <= MAX_STEPS:
                raise FootfallError("too_large" if value > MAX_STEPS else "bad_request",
                                    f"{where}: {value} is outside [0, {MAX_STEPS}]")
        elif key in _VECTORS:
            value = _vector(value, where)
        elif key == "path":
            if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__"):
                raise _fail(where, "expected a list of waypoints [x, y, z]")
            if len(value) == 0:
                raise _fail(where, "expected at least one waypoint [x, y, z]")
            if len(value) > MAX_WAYPOINTS:
                raise FootfallError("too_large", f"{where}: {len(value)} waypoints, more than "
                                    f"the limit ({MAX_WAYPOINTS})")
            value = [_vector(p, f"{where}[{i}]") for i, p in enumerate(value)]
        elif key == "style":
            value = check_style(value, where)
        else:
            value = _real(value, where)
        checked[key] = value
    if "path" in checked and "steps" not in checked:
        checked["steps"] = PATH_STEPS
    out = {}
    for key in PARAMS:  # the codec's order; defaults left out
        if key not in checked:
            continue
        value, default = checked[key], PARAMS[key]
        if default is not None and (value == default if key in _INTS else _same(value, default)):
            continue
        out[key] = value
    return out


def check_style(style, where="params.style"):
    """A walk style's name, as the codec reads it: "natural" or "thesis"
    (the codec's words for any other)."""
    if not isinstance(style, str):
        raise _fail(where, "expected a string, natural or thesis")
    if style not in STYLES:
        raise _fail(where, f'"{_shown(style)}" is not one of {", ".join(STYLES)}')
    return style


def _shown(text, most=40):
    """Wire text in a message as the codec shows it (ff_proto.c's s_shown):
    its first 40 bytes, each byte not printable ASCII (or a quote) as '?',
    then "..." when there was more."""
    data = text.encode("utf-8", "surrogatepass")
    shown = "".join(chr(b) if 0x20 <= b < 0x7F and b != 0x22 else "?" for b in data[:most])
    return shown + ("..." if len(data) > most else "")


def check_format(format):
    if format not in FORMATS:
        raise FootfallError("bad_request", f"format: '{format}' is not one of "
                            f"{', '.join(FORMATS)}")
    return format


def resolve_rig(rig):
    """A Rig from what a caller gives: a Rig; a rig file's path; a template
    name (biped, quadruped, hexapod, spider; a file of that name wins, as
    with ``footfall walk --rig``); or the rig's JSON text."""
    if isinstance(rig, Rig):
        return rig
    if isinstance(rig, os.PathLike):
        return Rig.load(rig)
    if isinstance(rig, (bytes, bytearray)):
        return Rig.from_json(rig)
    if not isinstance(rig, str):
        raise FootfallError("bad_request", f"rig: expected a Rig, a file, a template name or "
                            f"JSON text, not {type(rig).__name__}")
    if rig.lstrip().startswith("{"):
        return Rig.from_json(rig)
    return rig_named(rig)


def rig_named(spec):
    """The rig ``footfall walk --rig SPEC`` uses: the file SPEC, or the
    template of that name when no such file exists."""
    if spec in TEMPLATES and not Path(spec).exists():
        return Rig.template(spec)
    return Rig.load(spec)


_QUERY_FIELDS = {"snap": ("op", "p"), "normal": ("op", "p"),
                 "next": ("op", "from", "dir", "length", "reach", "max_angle")}


def check_queries(queries):
    """The queries, checked: each a dict ``{"op": "snap", "p": [x, y, z]}``,
    ``{"op": "normal", "p": ...}`` or ``{"op": "next", "from": ..., "dir":
    ..., "length": L}`` (optionally ``reach``, ``max_angle``)."""
    if isinstance(queries, (str, bytes, dict)) or not hasattr(queries, "__len__"):
        raise FootfallError("bad_request", "queries: expected a list of query dicts")
    checked = []
    for i, q in enumerate(queries):
        where = f"queries[{i}]"
        if not isinstance(q, dict):
            raise _fail(where, "expected a dict")
        op = q.get("op")
        if not isinstance(op, str) or op not in _QUERY_FIELDS:
            raise _fail(f"{where}.op", f"'{op}' is not one of snap, next, normal")
        for key in q:
            if key not in _QUERY_FIELDS[op]:
                raise _fail(f"{where}.{key}", f"not a field of a {op} query")
        out = {"op": op}
        required = ("p",) if op != "next" else ("from", "dir", "length")
        for key in required:
            if key not in q:
                raise _fail(f"{where}.{key}", "is missing")
        for key in _QUERY_FIELDS[op][1:]:
            if key in q:
                if key in ("p", "from", "dir"):
                    out[key] = _vector(q[key], f"{where}.{key}")
                else:
                    out[key] = _real(q[key], f"{where}.{key}")
        checked.append(out)
    return checked


def split(items, size=MAX_QUERIES):
    """``items`` in consecutive slices of at most ``size``."""
    return [items[i:i + size] for i in range(0, len(items), size)]
