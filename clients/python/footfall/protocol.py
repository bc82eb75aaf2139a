"""The farm's wire format (proto/PROTOCOL.md): MDP/0.2 frames, msgpack bodies.

This is the only module that knows the bytes. Bodies are encoded here by
hand, the way the C codec (proto/ff_proto.c) writes them: keys in the
codec's order, every integer in its smallest form, an integral number as an
integer (``fps`` 24 is one byte), any other number as float 64, a walk
parameter left out when it is the default. (Terrain samples, float 32 on
the wire, cross only inside the FFTB bytes of a ``put``.) Replies are
decoded with python3-msgpack, every size bounded; the float 32 points of
query answers decode exactly to Python floats.
"""

import math
import re
import struct

import msgpack

from .errors import KNOWN_CODES, FootfallError

__all__ = ["MDP_CLIENT", "REQUEST", "PARTIAL", "FINAL", "is_id", "packb", "unpack_reply",
           "walk_request", "query_request", "terrain_request", "status_request",
           "reply_error", "failure", "WALK", "QUERY", "TERRAIN", "STATUS", "FORMATS", "PARAMS",
           "MAX_MESSAGE", "MAX_CHUNK", "MAX_QUERIES", "REPLY_KEYS", "USD_AS_TEXT",
           "format_of_output"]

MDP_CLIENT = b"MDPC02"
REQUEST, PARTIAL, FINAL = b"\x01", b"\x02", b"\x03"
WALK, QUERY, TERRAIN, STATUS = "footfall.walk", "footfall.query", "footfall.terrain", \
    "footfall.status"
VERSION = 1
FORMATS = ("json", "mel", "anim", "csv", "svg", "usda", "gltf", "glb")
USD_AS_TEXT = ("Footfall writes USD as text, in a .usda or .usd file (usdcat converts it to "
               ".usdc; usdzip packs a .usdz)")


def format_of_output(name):
    """The format an output file's extension gives, as the footfall command
    reads it: a format's own name, or usda for .usd (USD reads its text form
    from a .usd too); None when it names none. Raises ValueError (saying
    USD_AS_TEXT) for .usdc and .usdz, which are never written."""
    base = name.rsplit("/", 1)[-1] if name else ""
    extension = base.rsplit(".", 1)[1] if "." in base else ""
    if extension in ("usdc", "usdz"):
        raise ValueError(USD_AS_TEXT)
    if extension == "usd":
        return "usda"
    return extension if extension in FORMATS else None
MAX_MESSAGE = 64 << 20
MAX_CHUNK = 4 << 20
MAX_QUERIES = 100_000

#: The keys a success reply has, by service (and by op for the store):
#: how a reply that carries no job id is told from another's.
REPLY_KEYS = {WALK: ("output", "warnings"), QUERY: ("answers",), STATUS: ("broker", "jobs"),
              "has": ("has", "size"), "put": ("received", "complete"), "get": ("size", "data")}

#: The walk parameters, in the order the codec writes them, with their
#: defaults (None: sent only when given).
PARAMS = {"steps": 8, "step_length": None, "step_height": None, "frames_per_step": 12,
          "start_frame": 1.0, "fps": 24.0, "turn": 0.0, "max_turn": 30.0, "slope_adapt": 0.0,
          "at": None, "facing": None, "up": None, "path": None, "style": None,
          "key_tolerance": None}


_ID = re.compile(r"[A-Za-z0-9_.-]{1,64}\Z")


def is_id(text):
    """True for a job id or a client name: 1 to 64 of ``[A-Za-z0-9_.-]``."""
    return isinstance(text, str) and _ID.match(text) is not None


# ---------------------------------------------------------------------------
# msgpack, written as msgpack-c writes it

_u8, _u16, _u32, _u64 = (struct.Struct(f">{c}").pack for c in "BHIQ")
_i8, _i16, _i32, _i64 = (struct.Struct(f">{c}").pack for c in "bhiq")
_f64 = struct.Struct(">d").pack


def _int(out, v):
    if v >= 0:
        if v < 128:
            out.append(v)
        elif v < 1 << 8:
            out += b"\xcc" + _u8(v)
        elif v < 1 << 16:
            out += b"\xcd" + _u16(v)
        elif v < 1 << 32:
            out += b"\xce" + _u32(v)
        elif v < 1 << 64:
            out += b"\xcf" + _u64(v)
        else:
            raise OverflowError(f"{v} does not fit in 64 bits")
    elif v >= -32:
        out += _i8(v)
    elif v >= -(1 << 7):
        out += b"\xd0" + _i8(v)
    elif v >= -(1 << 15):
        out += b"\xd1" + _i16(v)
    elif v >= -(1 << 31):
        out += b"\xd2" + _i32(v)
    elif v >= -(1 << 63):
        out += b"\xd3" + _i64(v)
    else:
        raise OverflowError(f"{v} does not fit in 64 bits")


def _length(out, n, fix, fix_max, codes):
    if n < fix_max and fix is not None:
        out.append(fix | n)
    elif n < 1 << 8 and codes[0] is not None:
        out += codes[0] + _u8(n)
    elif n < 1 << 16:
        out += codes[1] + _u16(n)
    else:
        out += codes[2] + _u32(n)


def _pack(out, v):
    if v is None:
        out.append(0xC0)
    elif v is True:
        out.append(0xC3)
    elif v is False:
        out.append(0xC2)
    elif isinstance(v, int):
        _int(out, v)
    elif isinstance(v, float):
        out += b"\xcb" + _f64(v)
    elif isinstance(v, str):
        data = v.encode("utf-8")
        _length(out, len(data), 0xA0, 32, (b"\xd9", b"\xda", b"\xdb"))
        out += data
    elif isinstance(v, (bytes, bytearray, memoryview)):
        data = bytes(v)
        _length(out, len(data), None, 0, (b"\xc4", b"\xc5", b"\xc6"))
        out += data
    elif isinstance(v, (list, tuple)):
        _length(out, len(v), 0x90, 16, (None, b"\xdc", b"\xdd"))
        for item in v:
            _pack(out, item)
    elif isinstance(v, dict):
        _length(out, len(v), 0x80, 16, (None, b"\xde", b"\xdf"))
        for key, item in v.items():
            _pack(out, key)
            _pack(out, item)
    else:
        raise TypeError(f"cannot encode {type(v).__name__}")


def packb(value):
    """``value`` as msgpack bytes (dicts keep their order)."""
    out = bytearray()
    _pack(out, value)
    return bytes(out)


def number(v):
    """A number the way the codec sends it (s_write_number): an integral
    value within 2^53, not -0, as an integer; anything else as float 64."""
    if isinstance(v, int):
        return v
    if v == math.floor(v) and abs(v) <= 9007199254740992.0 and not (
            v == 0 and math.copysign(1.0, v) < 0):
        return int(v)
    return float(v)


# ---------------------------------------------------------------------------
# Requests

def _head(job, client):
    body = {"v": VERSION}
    if job is not None:
        body["job"] = job
    if client:
        body["client"] = client
    return body


def walk_request(job, client, terrain, rig_json, format, params):
    """A footfall.walk body. ``params`` holds only the parameters to send
    (see footfall.params), already checked."""
    body = _head(job, client)
    body["terrain"] = terrain
    body["rig"] = rig_json
    body["format"] = format
    sent = {}
    for key in PARAMS:
        if key not in params:
            continue
        value = params[key]
        if key in ("steps", "frames_per_step"):
            sent[key] = int(value)
        elif key in ("at", "facing", "up"):
            sent[key] = [number(c) for c in value]
        elif key == "path":
            sent[key] = [[number(c) for c in point] for point in value]
        elif key == "style":
            sent[key] = value  # by name: "natural" or "thesis"
        else:
            sent[key] = number(value)
    body["params"] = sent
    return packb(body)


def query_request(job, client, terrain, queries):
    """A footfall.query body; ``queries`` are checked query dicts."""
    body = _head(job, client)
    body["terrain"] = terrain
    encoded = []
    for q in queries:
        if q["op"] == "next":
            item = {"op": "next", "from": [number(c) for c in q["from"]],
                    "dir": [number(c) for c in q["dir"]], "length": number(q["length"])}
            for key in ("reach", "max_angle"):
                if key in q:
                    item[key] = number(q[key])
        else:
            item = {"op": q["op"], "p": [number(c) for c in q["p"]]}
        encoded.append(item)
    body["queries"] = encoded
    return packb(body)


def terrain_request(op, terrain, client=None, offset=None, total=None, data=None, length=None):
    """A footfall.terrain body: op ``has``, ``put`` (offset, total, data) or
    ``get`` (offset, length)."""
    body = {"v": VERSION, "op": op}
    if client:
        body["client"] = client
    body["terrain"] = terrain
    if op != "has":
        body["offset"] = offset
    if op == "put":
        body["total"] = total
        body["data"] = data
    if op == "get":
        body["length"] = length
    return packb(body)


def status_request():
    return packb({"v": VERSION})


# ---------------------------------------------------------------------------
# Replies

def unpack_reply(data, max_size=MAX_MESSAGE):
    """A reply body as a dict, or None when it is not one (a reply that
    cannot be read is dropped: its request will be sent again)."""
    try:
        value = msgpack.unpackb(data, raw=False, strict_map_key=True, max_bin_len=max_size,
                                max_str_len=max_size, max_array_len=max_size,
                                max_map_len=max_size)
    except Exception:  # msgpack raises many kinds for bad bytes: all mean "not a reply"
        return None
    if not isinstance(value, dict) or value.get("v") != VERSION:
        return None
    return value


def failure(error):
    """``(code, message)`` of an error map ``{"code", "message"}``, a
    reply's or a query answer's: a code this package does not know is
    ``internal``, and the message keeps it (PROTOCOL.md §3)."""
    if not isinstance(error, dict):
        return "internal", "the reply is neither a success nor an error"
    code = error.get("code") if isinstance(error.get("code"), str) else "internal"
    message = error.get("message") if isinstance(error.get("message"), str) else ""
    if code not in KNOWN_CODES:
        return "internal", f"{code}: {message}"
    return code, message


def reply_error(reply):
    """The FootfallError an ``ok: false`` reply carries, or None for a
    success. Its ``remote`` is True: the farm refused."""
    if reply.get("ok") is True:
        return None
    error = FootfallError(*failure(reply.get("error")))
    error.remote = True
    return error
