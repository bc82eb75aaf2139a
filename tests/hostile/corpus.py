"""The malformed-traffic corpus: families x variants, each case with the
outcome the protocol promises (proto/PROTOCOL.md, docs/broker.md,
docs/worker.md). Deterministic: the same list, in the same order, every run.

A case is a dict:

  name     unique, "family/variant"
  target   "client"   a DEALER speaking MDP/Client 0.2 (or not) to the broker
           "worker"   a DEALER speaking MDP/Worker 0.2 (or not) to the broker
           "atworker" a fake broker's ROUTER speaking to a real footfall-worker
  send     the messages, each a list of frames (the DEALER's; a fake broker
           puts the worker's routing id in front)
  expect   the outcome:
           ("error", code, [words], job)  a FINAL whose body is an error with
                 that code, a message holding every word, and that job id
           ("answers", [code or None])  a query batch accepted, each answer
                 an error with that code (None: a foothold)
           ("mmi", b"404")     mmi.service's plain answer
           ("drop", text)      no reply; the broker logs "<peer hex>: ...text..."
           ("closed",)         libzmq closes the connection (a frame above
                 --max-message): no reply, and a new connection is served
           ("disconnect", text or None)  (worker) DISCONNECT back, and the log
                 line when given
           ("kept", text)      (worker) still registered after it: a READY
                 sent next is "READY twice" and DISCONNECTed
           ("wdrop", text)     (atworker) no FINAL; the worker logs text
           ("final", code, [words], job)  (atworker) an error FINAL
           ("reconnect",)      (atworker) the worker connects again (a new READY)
  register (worker) send a valid READY first
  fetch    (atworker) how the fake broker answers the worker's terrain get
"""

import math
import struct

import msgpack

MDPC = b"MDPC02"
MDPW = b"MDPW02"
REQ = b"\x01"
WALK, QUERY, TERRAIN, STATUS, MMI = (b"footfall.walk", b"footfall.query", b"footfall.terrain",
                                     b"footfall.status", b"mmi.service")
NAN, INF = float("nan"), float("inf")
DELETE = object()


class Raw(bytes):
    """msgpack bytes put into a body as they are."""


def pack(value):
    """msgpack of value; Raw parts as they are, floats as float 64, lists of
    F32 as float 32."""
    if isinstance(value, Raw):
        return bytes(value)
    if isinstance(value, dict):
        n = len(value)
        head = bytes([0x80 | n]) if n < 16 else b"\xde" + struct.pack(">H", n)
        return head + b"".join(pack(k) + pack(v) for k, v in value.items())
    if isinstance(value, Pairs):
        n = len(value)
        head = bytes([0x80 | n]) if n < 16 else b"\xde" + struct.pack(">H", n)
        return head + b"".join(pack(k) + pack(v) for k, v in value)
    if isinstance(value, F32):
        return b"\x93" + b"".join(b"\xca" + struct.pack(">f", x) for x in value)
    if isinstance(value, list):
        n = len(value)
        head = bytes([0x90 | n]) if n < 16 else (b"\xdc" + struct.pack(">H", n) if n < 65536
                                                 else b"\xdd" + struct.pack(">I", n))
        return head + b"".join(pack(v) for v in value)
    return msgpack.packb(value, use_bin_type=True)


class Pairs(list):
    """A map written in this order, keys possibly repeated."""


class F32(tuple):
    """Three float 32 (sample coordinates)."""


def edit(base, **changes):
    body = dict(base)
    for k, v in changes.items():
        if v is DELETE:
            body.pop(k, None)
        else:
            body[k] = v
    return body


def raw_str(data):
    """A msgpack str holding these bytes as they are (UTF-8 or not)."""
    return Raw(b"\xd9" + bytes([len(data)]) + data)


def str32_claim(n=0xFFFFFFFF):
    return Raw(b"\xdb" + struct.pack(">I", n) + b"abc")


def bin32_claim(n=0xFFFFFFFF):
    return Raw(b"\xc6" + struct.pack(">I", n) + b"abc")


def array32_claim(n=0xFFFFFFFF):
    return Raw(b"\xdd" + struct.pack(">I", n) + b"\x01\x02")


def map32_claim(n=0xFFFFFFFF):
    return Raw(b"\xdf" + struct.pack(">I", n) + b"\xa1a\x01")


def build(tid, rig, terrain_bytes):
    """The corpus: a list of cases (dicts), deterministic."""
    cases = []

    def add(name, target, send, expect, **extra):
        cases.append(dict(name=name, target=target, send=send, expect=expect, **extra))

    def walk(job="w1", **changes):
        base = {"v": 1, "job": job, "terrain": tid, "rig": rig, "format": "csv",
                "params": {"steps": 2}}
        return edit(base, **changes) if job is not DELETE else edit(base, job=DELETE, **changes)

    def query(job="q1", **changes):
        base = {"v": 1, "job": job, "terrain": tid,
                "queries": [{"op": "snap", "p": F32((0.5, 1.0, 0.5))}]}
        return edit(base, **changes) if job is not DELETE else edit(base, job=DELETE, **changes)

    def client_req(service, body):
        return [[MDPC, REQ, service, body if isinstance(body, bytes) else pack(body)]]

    status_body = pack({"v": 1})

    # -- client framing: frame counts ---------------------------------------------
    noheader = "message dropped: no MDPC02 or MDPW02 header"
    add("frames/one_empty_frame", "client", [[b""]], ("drop", noheader))
    add("frames/header_only", "client", [[MDPC]], ("drop", "2 frames, not 5"))
    add("frames/two", "client", [[MDPC, REQ]], ("drop", "3 frames, not 5"))
    add("frames/three", "client", [[MDPC, REQ, STATUS]], ("drop", "4 frames, not 5"))
    add("frames/five", "client", [[MDPC, REQ, STATUS, status_body, status_body]],
        ("drop", "6 frames, not 5"))
    add("frames/eight", "client", [[MDPC, REQ, STATUS] + [status_body] * 5],
        ("drop", "9 frames, not 5"))
    add("frames/thirty", "client", [[MDPC, REQ, STATUS] + [b"x"] * 27], ("drop", "31 frames, not 5"))
    add("frames/five_hundred", "client", [[MDPC, REQ, STATUS] + [b""] * 497],
        ("drop", "501 frames, not 5"))
    add("frames/req_style_delimiter_first", "client", [[b"", MDPC, REQ, STATUS, status_body]],
        ("drop", noheader))
    add("frames/delimiter_after_header", "client", [[MDPC, b"", REQ, STATUS, status_body]],
        ("drop", "6 frames, not 5"))
    add("frames/delimiter_as_service", "client", [[MDPC, REQ, b"", status_body]],
        ("drop", "the service name is empty, too long or holds a NUL"))
    add("frames/hundred_thousand", "client", [[MDPC, REQ, STATUS] + [b""] * 99997],
        ("drop", "100001 frames, not 5"))
    add("frames/all_empty_five", "client", [[b"", b"", b"", b"", b""]], ("drop", noheader))

    # -- client framing: protocol headers --------------------------------------------
    for variant, header in [("mdpc01", b"MDPC01"), ("mdpw01_as_client", b"MDPW01"),
                            ("lowercase", b"mdpc02"), ("trailing_nul", b"MDPC02\x00"),
                            ("short", b"MDPC0"), ("doubled", b"MDPC02MDPC02"),
                            ("garbage", b"\xff\xfe\x00\x01\x80\x7f"), ("empty", b""),
                            ("http", b"GET / HTTP/1.1\r\n\r\n"), ("zmtp_greeting", b"\xff" + b"\x00" * 8 + b"\x7f")]:
        add(f"header/{variant}", "client", [[header, REQ, STATUS, status_body]], ("drop", noheader))

    # -- client framing: commands ----------------------------------------------------
    notreq = "not a REQUEST (command 0x01)"
    for variant, command in [("zero", b"\x00"), ("partial", b"\x02"), ("final", b"\x03"),
                             ("four", b"\x04"), ("disconnect", b"\x06"), ("ff", b"\xff"),
                             ("two_bytes", b"\x01\x01"), ("empty", b""), ("ascii_1", b"1")]:
        add(f"command/{variant}", "client", [[MDPC, command, STATUS, status_body]], ("drop", notreq))

    # -- services ---------------------------------------------------------------------
    badname = "the service name is empty, too long or holds a NUL"
    for variant, service in [("empty", b""), ("256_bytes", b"s" * 256), ("4k", b"s" * 4096),
                             ("nul_inside", b"footfall.walk\x00x"), ("nul_only", b"\x00"),
                             ("trailing_nul", b"footfall.status\x00")]:
        add(f"service/{variant}", "client", client_req(service, status_body), ("drop", badname))
    for variant, service in [("unknown", b"footfall.nope"), ("upper", b"FOOTFALL.WALK"),
                             ("trailing_space", b"footfall.walk "), ("255_bytes", b"s" * 255),
                             ("mmi_other", b"mmi.nothing"), ("worker_service", b"footfall.worker"),
                             ("invalid_utf8", b"\xc3\x28svc")]:
        # the name as far as it is printable ASCII (how other bytes are shown is the broker's)
        shown = service[:40].decode("ascii", "replace").split("\ufffd")[-1]
        add(f"service/{variant}", "client", client_req(service, walk(job=f"s-{variant}")),
            ("error", "unknown_service", ["service", shown], f"s-{variant}"))
    add("service/unknown_with_garbage_body", "client", client_req(b"footfall.nope", b"\xc1\xc1"),
        ("error", "unknown_service", ["footfall.nope"], ""))
    for variant, body, answer in [("empty_body", b"", b"404"), ("long_body", b"x" * 300, b"404"),
                                  ("nul_body", b"footfall.walk\x00", b"404"),
                                  ("mmi_name", b"mmi.anything", b"501"),
                                  ("msgpack_body", pack({"v": 1}), b"404")]:
        add(f"mmi/{variant}", "client", client_req(MMI, body), ("mmi", answer))

    # -- bad msgpack (walk, then status and terrain) ------------------------------------
    good = pack(walk(job="m1"))
    for variant, body, code, words, job in [
            ("empty", b"", "bad_request", [], ""),
            ("never_used_c1", b"\xc1", "bad_request", [], ""),
            ("empty_map", b"\x80", "bad_request", ["v"], ""),
            ("truncated_1", good[:1], "bad_request", [], ""),
            ("truncated_10", good[:10], "bad_request", [], ""),
            ("truncated_half", good[:len(good) // 2], "bad_request", [], "m1"),
            ("truncated_last", good[:-1], "bad_request", [], "m1"),
            ("trailing_byte", good + b"\x00", "bad_request", ["after its end"], "m1"),
            ("trailing_map", good + pack({"v": 1}), "bad_request", ["after its end"], "m1"),
            ("array", pack([1, 2, 3]), "bad_request", [], ""),
            ("int", pack(7), "bad_request", [], ""),
            ("string", pack("v"), "bad_request", [], ""),
            ("nil", pack(None), "bad_request", [], ""),
            ("bin", pack(b"\x80"), "bad_request", [], ""),
            ("int_key", pack(Pairs([(1, 1)])), "bad_request", [], ""),
            ("duplicate_v", pack(Pairs([("v", 1), ("v", 1), ("job", "m1")])), "bad_request",
             ["v", "twice"], "m1"),
            # two job ids: the reply names the one the broker's peek found last
            ("duplicate_job", pack(Pairs([("v", 1), ("job", "m1"), ("job", "m2")])), "bad_request",
             ["job", "twice"], "m2"),
            ("huge_key", pack(Pairs([("v", 1), ("k" * 5000, 1)])), "too_large", [], ""),
            ("4k_key", pack(Pairs([("v", 1), ("k" * 4096, 1)])), "bad_request", ["unknown key"], ""),
            ("invalid_utf8_key", pack(Pairs([("v", 1), (Raw(b"\xa2\xc3\x28"), 1)])), "bad_request",
             ["unknown key"], ""),
            ("ext_job", pack(Pairs([("v", 1), ("job", Raw(b"\xd4\x01\x00"))])), "bad_request",
             ["job"], ""),
            ("nesting_bomb_params", pack(walk(job="m2", params=Raw(b"\x91" * 100000 + b"\xc0"))),
             "bad_request", ["params"], "m2"),
            ("map_bomb_params", pack(walk(job="m3", params=Raw(b"\x81\xa1k" * 50000 + b"\xc0"))),
             "bad_request", ["params"], "m3"),
            ("nesting_bomb_before_v", pack(Pairs([("zz", Raw(b"\x91" * 100000 + b"\xc0")),
                                                  ("v", 2)])), "bad_request", ["zz"], ""),
            ("map32_claim_body", bytes(map32_claim()), "too_large",
             ["the body", "4294967295 entries", "limit"], ""),
            ("map16_claim_body", b"\xde\xff\xff\xa1v\x01", "too_large",
             ["the body", "65535 entries", "limit"], ""),
            ("str32_claim_job", pack(Pairs([("v", 1), ("job", str32_claim())])), "too_large",
             ["job"], ""),
            ("str32_claim_rig", pack(Pairs([("v", 1), ("job", "m4"), ("terrain", tid),
                                            ("rig", str32_claim())])), "too_large", ["rig"], "m4"),
            ("str32_claim_key", pack(Pairs([("v", 1), (str32_claim(), 1)])), "too_large", [], ""),
            ("bin32_claim_rig", pack(walk(job="m5", rig=bin32_claim())), "bad_request", ["rig"], "m5"),
            ("map32_claim_params", pack(walk(job="m6", params=map32_claim())), "too_large",
             ["params", "4294967295 entries", "limit"], "m6"),
            ("array32_claim_path", pack(walk(job="m7", params={"path": array32_claim()})),
             "too_large", ["params.path"], "m7"),
            ("array32_claim_at", pack(walk(job="m8", params={"at": array32_claim()})),
             "bad_request", ["params.at"], "m8"),
            ("str16_claim_format", pack(walk(job="m9", format=Raw(b"\xda\xff\xffcsv"))),
             "too_large", ["format", "65535 bytes", "4096"], "m9"),
            ("invalid_utf8_job", pack(walk(job=Raw(b"\xa2\xc3\x28"))), "bad_request", ["job"], ""),
            ("invalid_utf8_format", pack(walk(job="m10", format=Raw(b"\xa3\xff\xfe\xfd"))),
             "bad_request", ["format"], "m10"),
            ("invalid_utf8_terrain", pack(walk(job="m11", terrain=Raw(b"\xd9\x40" + b"\xff" * 64))),
             "bad_request", ["terrain"], "m11"),
            # the walk's style goes by name, its key tolerance as a finite number
            ("str32_claim_style", pack(walk(job="m12", params={"style": str32_claim()})),
             "too_large", ["params.style"], "m12"),
            ("bin_style", pack(walk(job="m13", params={"style": b"natural"})), "bad_request",
             ["params.style", "expected str"], "m13"),
            ("unknown_style", pack(walk(job="m14", params={"style": "\u00e9l\u00e9gant"})),
             "bad_request", ["params.style", "is not one of natural, thesis"], "m14"),
            ("nan_key_tolerance", pack(walk(job="m15", params={"key_tolerance": float("nan")})),
             "bad_request", ["params.key_tolerance", "finite"], "m15"),
            ("nil_key_tolerance", pack(walk(job="m16", params={"key_tolerance": None})),
             "bad_request", ["params.key_tolerance"], "m16")]:
        add(f"msgpack/{variant}", "client", client_req(WALK, body), ("error", code, words, job))
    for variant, body, code, words in [
            ("status_empty", b"", "bad_request", []),
            ("status_array", pack([1]), "bad_request", []),
            ("status_extra_key", pack({"v": 1, "x": 1}), "bad_request", ["x"]),
            ("status_truncated", b"\x81\xa1", "bad_request", []),
            ("status_str32_claim", pack(Pairs([("v", 1), (str32_claim(), 1)])), "too_large", [])]:
        add(f"msgpack/{variant}", "client", client_req(STATUS, body), ("error", code, words, ""))
    for variant, body, code, words in [
            ("terrain_empty", b"", "bad_request", []),
            ("terrain_truncated", pack({"v": 1, "op": "has", "terrain": tid})[:-3], "bad_request", []),
            ("terrain_bin32_claim_data", pack({"v": 1, "op": "put", "terrain": tid, "offset": 0,
                                               "total": len(terrain_bytes), "data": bin32_claim()}),
             "too_large", ["data"])]:
        add(f"msgpack/{variant}", "client", client_req(TERRAIN, body), ("error", code, words, ""))

    # -- versions ------------------------------------------------------------------------
    uv = "unsupported_version"
    for variant, body, code, words, job in [
            ("v2", walk(job="v-1", v=2), uv, ["v", "2"], "v-1"),
            ("v0", walk(job="v-2", v=0), uv, ["v"], "v-2"),
            ("v_negative", walk(job="v-3", v=-1), uv, ["v"], "v-3"),
            ("v_uint64_max", walk(job="v-4", v=2 ** 64 - 1), "bad_request", ["v"], "v-4"),
            ("v_string", walk(job="v-5", v="1"), "bad_request", ["v"], "v-5"),
            ("v_float", walk(job="v-6", v=1.0), "bad_request", ["v"], "v-6"),
            ("v_nil", walk(job="v-7", v=None), "bad_request", ["v"], "v-7"),
            ("v_missing", walk(job="v-8", v=DELETE), "bad_request", ["v", "missing"], "v-8"),
            ("v2_last_after_junk", Pairs([("job", "v-9"), ("colour", "red"), ("v", 2)]), uv, ["v"],
             "v-9"),
            ("v2_with_bad_everything", Pairs([("v", 2), ("job", 5), ("terrain", "../x"),
                                              ("params", [])]), uv, ["v"], "")]:
        add(f"version/{variant}", "client", client_req(WALK, pack(body)), ("error", code, words, job))
    add("version/query_v9", "client", client_req(QUERY, pack(query(job="v-10", v=9))),
        ("error", uv, ["v"], "v-10"))
    add("version/terrain_v2", "client", client_req(TERRAIN, pack({"v": 2, "op": "has", "terrain": tid})),
        ("error", uv, ["v"], ""))
    add("version/status_v2", "client", client_req(STATUS, pack({"v": 2})), ("error", uv, ["v"], ""))

    # -- job and client ids ----------------------------------------------------------------
    for variant, job in [("empty", ""), ("65_chars", "j" * 65), ("slash", "a/b"),
                         ("traversal", "../../etc/passwd"), ("space", "a b"), ("nul", "a\x00b"),
                         ("unicode", "j\u00e9"), ("int", 42), ("nil", None), ("array", ["a"]),
                         ("4k", "j" * 4096), ("5k", "j" * 5000)]:
        code = "too_large" if variant == "5k" else "bad_request"
        add(f"job/{variant}", "client", client_req(WALK, pack(walk(job=job))),
            ("error", code, ["job"], ""), both=True)
    add("job/missing", "client", client_req(WALK, pack(walk(job=DELETE))),
        ("error", "bad_request", ["job", "missing"], ""), both=True)
    for variant, value in [("slash", "a/b"), ("65_chars", "c" * 65), ("int", 7), ("empty", "")]:
        add(f"client/{variant}", "client", client_req(WALK, pack(walk(job=f"c-{variant}", client=value))),
            ("error", "bad_request", ["client"], f"c-{variant}"), both=True)

    # -- terrain ids ---------------------------------------------------------------------------
    bad_ids = [("traversal", "../../etc/passwd"), ("traversal_64", "../../../" + tid[9:]),
               ("63_digits", tid[:63]), ("65_digits", tid + "0"), ("uppercase", tid.upper()),
               ("not_hex", "g" * 64), ("nul", tid[:63] + "\x00"), ("empty", ""),
               ("absolute", "/etc/passwd"), ("spaces", " " * 64)]
    for variant, bad in bad_ids:
        add(f"terrain_id/walk_{variant}", "client", client_req(WALK, pack(walk(job=f"t-{variant}", terrain=bad))),
            ("error", "bad_request", ["terrain", "terrain id"], f"t-{variant}"), both=True)
    for variant, bad in bad_ids[:5]:
        add(f"terrain_id/query_{variant}", "client",
            client_req(QUERY, pack(query(job=f"tq-{variant}", terrain=bad))),
            ("error", "bad_request", ["terrain", "terrain id"], f"tq-{variant}"), both=True)
        for op, extra in [("has", {}), ("get", {"offset": 0, "length": 16}),
                          ("put", {"offset": 0, "total": 100, "data": b"FFTB"})]:
            add(f"terrain_id/{op}_{variant}", "client",
                client_req(TERRAIN, pack(dict({"v": 1, "op": op, "terrain": bad}, **extra))),
                ("error", "bad_request", ["terrain", "terrain id"], ""))
    for variant, value in [("int", 123), ("bin", bytes.fromhex(tid)), ("nil", None)]:
        add(f"terrain_id/walk_type_{variant}", "client",
            client_req(WALK, pack(walk(job=f"tt-{variant}", terrain=value))),
            ("error", "bad_request", ["terrain"], f"tt-{variant}"), both=True)
    add("terrain_id/walk_missing", "client", client_req(WALK, pack(walk(job="tm", terrain=DELETE))),
        ("error", "bad_request", ["terrain", "missing"], "tm"), both=True)
    add("terrain_id/walk_unknown", "client", client_req(WALK, pack(walk(job="tu", terrain="0" * 64))),
        ("error", "unknown_terrain", ["0" * 64], "tu"), both=True)
    add("terrain_id/query_unknown", "client", client_req(QUERY, pack(query(job="tqu", terrain="f" * 64))),
        ("error", "unknown_terrain", ["f" * 64], "tqu"), both=True)

    # -- walk: rig and format ---------------------------------------------------------------------
    for variant, value, code, words in [
            ("missing", DELETE, "bad_request", ["rig", "missing"]),
            ("empty", "", "bad_request", ["rig"]),
            ("not_json", "not json", "bad_request", ["rig"]),
            ("empty_object", "{}", "bad_request", ["rig"]),
            ("array", "[]", "bad_request", ["rig"]),
            ("int", 7, "bad_request", ["rig"]),
            ("over_1mib", " " * ((1 << 20) + 1), "too_large", ["rig"]),
            ("invalid_utf8", Raw(b"\xa3\xff\xfe\xfd"), "bad_request", ["rig"]),
            ("json_nesting_bomb", "[" * 100000 + "]" * 100000, "bad_request", ["rig"]),
            ("json_nan", rig.replace("[0, 1, 0]", "[NaN, 1, 0]", 1), "bad_request", ["rig"]),
            ("json_huge_number", rig.replace("[0, 1, 0]", "[1e999, 1, 0]", 1), "bad_request",
             ["rig"]),
            ("json_bad_token_utf8", raw_str(b'{"body": t\xc3('), "bad_request", ["rig"]),
            ("json_bad_token_latin1", raw_str(b'{"name": \xe9t\xe9}'), "bad_request",
             ["rig"])]:
        add(f"rig/{variant}", "client", client_req(WALK, pack(walk(job=f"r-{variant}", rig=value))),
            ("error", code, words, f"r-{variant}"), both=True)
    for variant, value in [("missing", DELETE), ("xml", "xml"), ("empty", ""), ("upper", "CSV"),
                           ("int", 1), ("nul", "csv\x00")]:
        words = ["format", "missing"] if value is DELETE else ["format"]
        add(f"format/{variant}", "client", client_req(WALK, pack(walk(job=f"f-{variant}", format=value))),
            ("error", "bad_request", words, f"f-{variant}"), both=True)

    # -- walk: params ---------------------------------------------------------------------------
    P = [("not_map_array", []), ("not_map_int", 5), ("not_map_str", "steps"), ("not_map_nil", None)]
    for variant, value in P:
        add(f"params/{variant}", "client", client_req(WALK, pack(walk(job=f"p-{variant}", params=value))),
            ("error", "bad_request", ["params"], f"p-{variant}"), both=True)
    params_cases = [
        ("unknown_key", {"colour": "red"}, "bad_request", ["params", "colour"]),
        ("duplicate_steps", Pairs([("steps", 2), ("steps", 3)]), "bad_request", ["steps", "twice"]),
        ("steps_negative", {"steps": -1}, "bad_request", ["params.steps"]),
        ("steps_min_int64", {"steps": -2 ** 63}, "bad_request", ["params.steps"]),
        ("steps_over_limit", {"steps": 100001}, "too_large", ["params.steps", "100000"]),
        ("steps_int32_max", {"steps": 2 ** 31 - 1}, "too_large", ["params.steps"]),
        ("steps_int64_max", {"steps": 2 ** 63 - 1}, "too_large", ["params.steps"]),
        ("steps_uint64_max", {"steps": 2 ** 64 - 1}, "bad_request", ["params.steps"]),
        ("steps_float", {"steps": 3.5}, "bad_request", ["params.steps"]),
        ("steps_string", {"steps": "8"}, "bad_request", ["params.steps"]),
        ("steps_nil", {"steps": None}, "bad_request", ["params.steps"]),
        ("steps_bool", {"steps": True}, "bad_request", ["params.steps"]),
        ("steps_nan", {"steps": NAN}, "bad_request", ["params.steps"]),
        ("frames_per_step_zero", {"frames_per_step": 0}, "bad_request", ["frames_per_step"]),
        ("frames_per_step_negative", {"frames_per_step": -12}, "bad_request", ["frames_per_step"]),
        ("frames_per_step_huge", {"frames_per_step": 2 ** 62}, "bad_request", ["frames_per_step"]),
        ("fps_zero", {"fps": 0}, "bad_request", ["fps"]),
        ("fps_negative", {"fps": -24}, "bad_request", ["fps"]),
        ("fps_huge", {"fps": 1e9}, "bad_request", ["fps"]),
        ("fps_nan", {"fps": NAN}, "bad_request", ["params.fps"]),
        ("fps_inf", {"fps": INF}, "bad_request", ["params.fps"]),
        ("step_length_nan", {"step_length": NAN}, "bad_request", ["params.step_length"]),
        ("step_length_inf", {"step_length": INF}, "bad_request", ["params.step_length"]),
        ("step_length_minus_inf", {"step_length": -INF}, "bad_request", ["params.step_length"]),
        ("step_length_negative", {"step_length": -1.0}, "bad_request", ["step_length"]),
        ("step_length_zero", {"step_length": 0.0}, "bad_request", ["step_length"]),
        ("step_length_enormous", {"step_length": 1e300}, "bad_request", ["step_length"]),
        ("step_height_nan", {"step_height": NAN}, "bad_request", ["params.step_height"]),
        ("step_height_inf", {"step_height": INF}, "bad_request", ["params.step_height"]),
        ("start_frame_nan", {"start_frame": NAN}, "bad_request", ["params.start_frame"]),
        ("start_frame_inf", {"start_frame": -INF}, "bad_request", ["params.start_frame"]),
        ("turn_nan", {"turn": NAN}, "bad_request", ["params.turn"]),
        ("turn_inf", {"turn": INF}, "bad_request", ["params.turn"]),
        ("max_turn_nan", {"max_turn": NAN}, "bad_request", ["params.max_turn"]),
        ("slope_adapt_inf", {"slope_adapt": INF}, "bad_request", ["params.slope_adapt"]),
        ("slope_adapt_float32_nan", {"slope_adapt": Raw(b"\xca\x7f\xc0\x00\x00")}, "bad_request",
         ["params.slope_adapt"]),
        ("at_nan", {"at": [NAN, 0.0, 0.0]}, "bad_request", ["params.at"]),
        ("at_inf", {"at": [0.0, INF, 0.0]}, "bad_request", ["params.at"]),
        ("at_float32_inf", {"at": F32((0.0, 0.0, INF))}, "bad_request", ["params.at"]),
        ("at_two", {"at": [0.0, 0.0]}, "bad_request", ["params.at", "3"]),
        ("at_four", {"at": [0.0, 0.0, 0.0, 0.0]}, "bad_request", ["params.at", "3"]),
        ("at_string", {"at": ["a", 0, 0]}, "bad_request", ["params.at"]),
        ("at_enormous", {"at": [1e300, 0.0, 0.0]}, "bad_request", ["at"]),
        ("facing_zero", {"facing": [0.0, 0.0, 0.0]}, "bad_request", ["facing"]),
        ("facing_nan", {"facing": [NAN, 0.0, 1.0]}, "bad_request", ["params.facing"]),
        ("up_zero", {"up": [0.0, 0.0, 0.0]}, "bad_request", ["up"]),
        ("up_minus_inf", {"up": [0.0, -INF, 0.0]}, "bad_request", ["params.up"]),
        ("path_not_array", {"path": "x"}, "bad_request", ["params.path"]),
        ("path_point_nan", {"path": [[0.0, 0.0, NAN]]}, "bad_request", ["params.path"]),
        ("path_point_inf", {"path": [[1.0, 0.0, 1.0], [INF, 0.0, 0.0]]}, "bad_request",
         ["params.path"]),
        ("path_point_two", {"path": [[0.0, 0.0]]}, "bad_request", ["params.path"]),
        ("path_over_limit", {"path": [[0, 0, i % 3] for i in range(10001)]}, "too_large",
         ["params.path", "10000"]),
        ("path_enormous", {"path": [[0.0, 0.0, 0.0], [1e300, 0.0, 1e300]]}, "bad_request",
         ["path"]),
    ]
    for variant, value, code, words in params_cases:
        add(f"params/{variant}", "client", client_req(WALK, pack(walk(job=f"p-{variant}", params=value))),
            ("error", code, words, f"p-{variant}"), both=True)

    # -- query bodies --------------------------------------------------------------------------
    snap = {"op": "snap", "p": F32((0.5, 1.0, 0.5))}
    for variant, value, code, words in [
            ("missing", DELETE, "bad_request", ["queries", "missing"]),
            ("not_array", {"op": "snap"}, "bad_request", ["queries"]),
            ("over_limit_claim", array32_claim(100001), "too_large", ["queries", "100000"]),
            ("claim_4g", array32_claim(), "too_large", ["queries"]),
            ("array16_claim", Raw(b"\xdc\xff\xff\x80"), "bad_request", ["queries"]),
            ("item_not_map", [1], "bad_request", ["queries[0]"]),
            ("op_missing", [{"p": F32((0, 0, 0))}], "bad_request", ["queries[0]", "op"]),
            ("op_unknown", [{"op": "jump", "p": F32((0, 0, 0))}], "bad_request", ["queries[0].op"]),
            ("op_int", [{"op": 5}], "bad_request", ["queries[0].op"]),
            ("p_nan", [snap, {"op": "snap", "p": F32((NAN, 0, 0))}], "bad_request", ["queries[1].p"]),
            ("p_inf", [{"op": "normal", "p": F32((0, INF, 0))}], "bad_request", ["queries[0].p"]),
            ("p_minus_inf", [{"op": "snap", "p": F32((0, 0, -INF))}], "bad_request", ["queries[0].p"]),
            ("p_two", [{"op": "snap", "p": Raw(b"\x92\xca\x00\x00\x00\x00\xca\x00\x00\x00\x00")}],
             "bad_request", ["queries[0].p"]),
            ("p_missing", [{"op": "snap"}], "bad_request", ["queries[0]", "p"]),
            ("snap_extra_from", [{"op": "snap", "p": F32((0, 0, 0)), "from": F32((0, 0, 0))}],
             "bad_request", ["queries[0]", "from"]),
            ("next_missing_length", [{"op": "next", "from": F32((0, 1, 0)), "dir": F32((0, 0, 1))}],
             "bad_request", ["queries[0]", "length"]),
            ("next_length_nan", [{"op": "next", "from": F32((0, 1, 0)), "dir": F32((0, 0, 1)),
                                  "length": NAN}], "bad_request", ["queries[0].length"]),
            ("next_length_inf", [{"op": "next", "from": F32((0, 1, 0)), "dir": F32((0, 0, 1)),
                                  "length": INF}], "bad_request", ["queries[0].length"]),
            ("next_reach_nan", [{"op": "next", "from": F32((0, 1, 0)), "dir": F32((0, 0, 1)),
                                 "length": 0.5, "reach": NAN}], "bad_request", ["queries[0].reach"]),
            ("next_max_angle_inf", [{"op": "next", "from": F32((0, 1, 0)), "dir": F32((0, 0, 1)),
                                     "length": 0.5, "max_angle": INF}], "bad_request",
             ["queries[0].max_angle"]),
            ("next_dir_nan", [{"op": "next", "from": F32((0, 1, 0)), "dir": F32((0, NAN, 1)),
                               "length": 0.5}], "bad_request", ["queries[0].dir"]),
            ("next_with_p", [{"op": "next", "p": F32((0, 1, 0)), "from": F32((0, 1, 0)),
                              "dir": F32((0, 0, 1)), "length": 0.5}], "bad_request", ["queries[0]", "p"])]:
        add(f"query/{variant}", "client", client_req(QUERY, pack(query(job=f"q-{variant}", queries=value))),
            ("error", code, words, f"q-{variant}"), both=True)
    # Accepted batches whose queries are answered one by one (PROTOCOL.md §4.2).
    for variant, value, codes in [
            ("empty_batch", [], []),
            ("point_out_of_range", [snap, {"op": "snap", "p": F32((1e30, 0, 0))}], [None, "bad_request"]),
            ("next_negative_length", [{"op": "next", "from": F32((0, 1, 0)), "dir": F32((0, 0, 1)),
                                       "length": -1.0}], ["bad_request"]),
            ("next_zero_dir", [{"op": "next", "from": F32((0, 1, 0)), "dir": F32((0, 0, 0)),
                                "length": 0.5}], ["bad_request"]),
            # a query's point is [float x3] (any float encoding; only samples are float 32)
            ("p_float64", [{"op": "snap", "p": [0.5, 1.0, 0.5]}], [None]),
            ("far_away_snap", [{"op": "snap", "p": F32((1e6, 1e6, 1e6))}], [None]),
            ("far_away_next", [{"op": "next", "from": F32((1e6, 0, 1e6)), "dir": F32((0, 0, 1)),
                                "length": 0.5}], ["no_foothold"])]:
        add(f"query_answers/{variant}", "client",
            client_req(QUERY, pack(query(job=f"qa-{variant}", queries=value))), ("answers", codes),
            both=True)

    # -- the terrain store ------------------------------------------------------------------------
    def terrain(**body):
        return client_req(TERRAIN, pack(dict({"v": 1}, **body)))
    size = len(terrain_bytes)
    other = "1" * 64
    for variant, send, code, words in [
            ("op_missing", terrain(terrain=tid), "bad_request", ["op"]),
            ("op_unknown", terrain(op="delete", terrain=tid), "bad_request", ["op"]),
            ("op_int", terrain(op=1, terrain=tid), "bad_request", ["op"]),
            ("has_extra_job", terrain(op="has", terrain=tid, job="x1"), "bad_request", ["job"]),
            ("has_extra_offset", terrain(op="has", terrain=tid, offset=0), "bad_request", ["offset"]),
            ("get_missing_length", terrain(op="get", terrain=tid, offset=0), "bad_request", ["length"]),
            ("get_offset_negative", terrain(op="get", terrain=tid, offset=-1, length=16), "bad_request",
             ["offset"]),
            ("get_offset_past_end", terrain(op="get", terrain=tid, offset=size + 1, length=16),
             "bad_request", ["offset"]),
            ("get_offset_huge", terrain(op="get", terrain=tid, offset=2 ** 63 - 1, length=16),
             "bad_request", ["offset"]),
            ("get_length_negative", terrain(op="get", terrain=tid, offset=0, length=-5), "bad_request",
             ["length"]),
            ("get_length_over_chunk", terrain(op="get", terrain=tid, offset=0, length=(1 << 20) + 1),
             "too_large", ["length", "1048577", "1048576"]),
            ("get_length_huge", terrain(op="get", terrain=tid, offset=0, length=2 ** 62),
             "too_large", ["length"]),
            ("get_unknown", terrain(op="get", terrain=other, offset=0, length=16), "unknown_terrain",
             [other]),
            ("put_offset_not_zero", terrain(op="put", terrain=other, offset=5, total=size,
                                            data=terrain_bytes[5:50]), "bad_request", ["offset", "5"]),
            ("put_total_zero", terrain(op="put", terrain=other, offset=0, total=0, data=b""),
             "bad_request", ["total"]),
            ("put_total_negative", terrain(op="put", terrain=other, offset=0, total=-1, data=b"F"),
             "bad_request", ["total"]),
            ("put_total_not_a_terrain_size", terrain(op="put", terrain=other, offset=0, total=2 ** 62,
                                                     data=terrain_bytes[:64]), "bad_request",
             ["total", "48 + 24 x N"]),
            ("put_total_huge", terrain(op="put", terrain=other, offset=0, total=48 + 24 * 2 ** 40,
                                       data=terrain_bytes[:64]), "too_large", []),
            ("put_data_string", terrain(op="put", terrain=other, offset=0, total=size, data="FFTB"),
             "bad_request", ["data"]),
            ("put_chunk_over_limit", terrain(op="put", terrain=other, offset=0, total=(2 << 20),
                                             data=b"\x00" * ((1 << 20) + 1)), "too_large",
             ["data", "1048577", "1048576"]),
            ("put_chunk_past_total", terrain(op="put", terrain=other, offset=0, total=10,
                                             data=terrain_bytes[:64]), "bad_request", ["total"]),
            ("put_bad_magic", terrain(op="put", terrain=other, offset=0, total=size,
                                      data=b"XXXX" + terrain_bytes[4:64]), "bad_request", []),
            ("put_bad_version", terrain(op="put", terrain=other, offset=0, total=size,
                                        data=terrain_bytes[:4] + b"\x09" + terrain_bytes[5:64]),
             "bad_request", []),
            ("put_count_mismatch", terrain(op="put", terrain=other, offset=0, total=size + 24,
                                           data=terrain_bytes[:64]), "bad_request", []),
    ]:
        add(f"store/{variant}", "client", send, ("error", code, words, ""), noted=variant.startswith("put"))
    # A whole upload that does not hash to its id, one with a NaN and one
    # with an infinite coordinate: refused, the store never poisoned.
    flipped = bytearray(terrain_bytes)
    flipped[-40] ^= 1
    add("store/put_hash_mismatch", "client",
        terrain(op="put", terrain=tid[:-1] + ("0" if tid[-1] != "0" else "1"), offset=0, total=size,
                data=bytes(terrain_bytes)), ("error", "bad_request", ["hash"], ""), noted=True)
    for variant, value in [("nan", NAN), ("inf", INF)]:
        poisoned = bytearray(terrain_bytes)
        poisoned[16:20] = struct.pack("<f", value)
        add(f"store/put_sample_{variant}", "client",
            terrain(op="put", terrain=other, offset=0, total=size, data=bytes(poisoned)),
            ("error", "bad_request", ["sample 0"], ""), noted=True)

    # An upload in chunks with a wrong chunk in the middle: refused naming
    # both offsets, the upload kept, and the right chunk then completes it.
    # (The terrain: the suite's plane raised by 1/8, a new id.)
    raised = bytearray(terrain_bytes[:-32])
    for at in range(16 + 4, len(raised), 24):
        raised[at:at + 4] = struct.pack("<f", 0.125)
    import hashlib
    digest = hashlib.blake2b(bytes(raised), digest_size=32).digest()
    raised = bytes(raised) + digest
    rid = digest.hex()
    half = 24 * 40 + 16

    def put(offset, data, total=len(raised)):
        return pack({"v": 1, "op": "put", "terrain": rid, "offset": offset, "total": total,
                     "data": data})
    add("store_sequence/wrong_offset_kept", "client", [], ("sequence", [
        (put(0, raised[:half]), ("ok", {"received": half, "complete": False})),
        (put(half + 24, raised[half + 24:]), ("error", "bad_request", [str(half + 24), str(half)], "")),
        (put(half - 24, raised[half - 24:]), ("error", "bad_request", [str(half - 24), str(half)], "")),
        (put(half, raised[half:], total=len(raised) + 24), ("error", "bad_request", ["total"], "")),
        (put(half, raised[half:]), ("ok", {"received": len(raised), "complete": True})),
        (pack({"v": 1, "op": "has", "terrain": rid}), ("ok", {"has": True, "size": len(raised)})),
        (pack({"v": 1, "op": "get", "terrain": rid, "offset": half, "length": 24}),
         ("ok", {"size": len(raised), "data": raised[half:half + 24]})),
        (pack({"v": 1, "op": "get", "terrain": rid, "offset": len(raised), "length": 16}),
         ("ok", {"size": len(raised), "data": b""})),  # at the end: nothing more
        (pack({"v": 1, "op": "get", "terrain": rid, "offset": len(raised) + 1, "length": 16}),
         ("error", "bad_request", ["offset"], "")),
    ]), noted=True)
    bad_last = bytearray(raised)
    bad_last[-1] ^= 1
    add("store_sequence/last_chunk_wrong_id", "client", [], ("sequence", [
        (pack({"v": 1, "op": "put", "terrain": "3" * 64, "offset": 0, "total": len(raised),
               "data": raised[:half]}), ("ok", {"received": half, "complete": False})),
        (pack({"v": 1, "op": "put", "terrain": "3" * 64, "offset": half, "total": len(raised),
               "data": raised[half:]}), ("error", "bad_request", ["hash"], "")),
        (pack({"v": 1, "op": "has", "terrain": "3" * 64}), ("ok", {"has": False, "size": 0})),
    ]), noted=True)

    # Uploads are bounded: 8 in progress started on one connection, the 9th
    # busy; another connection may still start one.
    def first_chunk(k):
        return (pack({"v": 1, "op": "put", "terrain": f"{0xa000 + k:064x}", "offset": 0,
                      "total": len(raised), "data": raised[:half]}),
                ("ok", {"received": half, "complete": False}))
    add("store_sequence/nine_uploads_on_one_connection", "client", [], ("sequence", [
        first_chunk(k) for k in range(8)] + [
        (first_chunk(8)[0], ("error", "busy", ["uploads in progress"], ""))]), noted=True)
    add("store_sequence/an_upload_on_another_connection", "client", [],
        ("sequence", [first_chunk(9)]), noted=True)
    add("mmi/one_mib_body", "client", client_req(MMI, b"x" * (1 << 20)), ("mmi", b"404"))

    # -- oversized frames (above --max-message) ------------------------------------------------------
    big = b"\x00" * ((2 << 20) + 1)
    add("oversized/walk_body", "client", [[MDPC, REQ, WALK, big]], ("closed",))
    add("oversized/service_frame", "client", [[MDPC, REQ, big, status_body]], ("closed",))
    add("oversized/header_frame", "client", [[big, REQ, STATUS, status_body]], ("closed",))
    add("oversized/put_chunk", "client", [[MDPC, REQ, TERRAIN, pack({"v": 1, "op": "put", "terrain": other,
                                                                      "offset": 0, "total": 3 << 20,
                                                                      "data": big})]], ("closed",))
    add("oversized/worker_ready_report", "worker", [[MDPW, b"\x01", b"footfall.worker", big]], ("closed",))

    # -- floods (bounded) ------------------------------------------------------------------------------
    add("flood/client_garbage_500", "client", [[b"junk"]] * 500, ("flood", noheader, 500))

    # -- as a worker, not registered ------------------------------------------------------------------
    W = lambda c, *rest: [MDPW, bytes([c]), *rest]  # noqa: E731
    report = lambda **ch: pack(edit({"v": 1, "worker": "fakeworker", "threads": 1,  # noqa: E731
                                     "cache_bytes": 0, "cache_limit": 1 << 20, "cached": []}, **ch))
    final_dropped = "unknown (late, or declared dead): its FINAL is dropped"
    for variant, msg, text in [
            ("heartbeat", W(5), None),
            ("partial", W(3, b"\x00" * 8, b"", b"body"), None),
            ("final", W(4, b"\x00" * 8, b"", pack({"v": 1}), report()), final_dropped),
            ("final_three_frames", W(4), final_dropped),
            ("unknown_command_07", W(7), None),
            ("command_zero", W(0), None),
            ("command_ff", W(0xFF, b"x"), None),
            ("ready_wrong_service", W(1, b"footfall.walk"), None),
            ("ready_no_service", W(1), None),
            ("ready_six_frames", W(1, b"footfall.worker", report(), b"x"), None),
            ("request_from_worker", W(2, b"a", b"", b"footfall.walk", b"x"), None)]:
        add(f"stranger/{variant}", "worker", [msg], ("disconnect", text))
    nocmd = "worker sent a message without a command byte: DISCONNECT"
    add("stranger/no_command", "worker", [[MDPW]], ("disconnect", nocmd))
    add("stranger/empty_command", "worker", [[MDPW, b""]], ("disconnect", nocmd))
    add("stranger/two_byte_command", "worker", [[MDPW, b"\x01\x01", b"footfall.worker"]],
        ("disconnect", nocmd))
    add("stranger/mdpw01_header", "worker", [[b"MDPW01", b"\x01", b"footfall.worker"]], ("drop", noheader))
    ready_bad = "worker READY: "
    for variant, rep, words in [
            ("not_msgpack", b"\xc1", []), ("v2", report(v=2), ["v"]),
            ("worker_id_slash", report(worker="a/b"), ["worker"]),
            ("worker_id_empty", report(worker=""), ["worker"]),
            ("worker_id_65", report(worker="w" * 65), ["worker"]),
            ("threads_zero", report(threads=0), ["threads"]),
            ("threads_1025", report(threads=1025), ["threads"]),
            ("threads_negative", report(threads=-1), ["threads"]),
            ("threads_nan", report(threads=NAN), ["threads"]),
            ("cache_bytes_negative", report(cache_bytes=-1), ["cache_bytes"]),
            ("cache_limit_string", report(cache_limit="1G"), ["cache_limit"]),
            ("cached_bad_id", report(cached=["../../etc/passwd"]), ["cached"]),
            ("cached_uppercase_id", report(cached=[tid.upper()]), ["cached"]),
            ("cached_over_limit", report(cached=[tid] * 10001), ["cached"]),
            ("cached_claim_4g", report(cached=array32_claim()), ["cached"]),
            ("missing_threads", report(threads=DELETE), ["threads"]),
            ("extra_key", report(colour="red"), ["colour"]),
            ("trailing_bytes", report() + b"\x00", []),
            ("str32_claim_worker", report(worker=str32_claim()), ["worker"])]:
        add(f"ready_report/{variant}", "worker", [W(1, b"footfall.worker", rep)],
            ("disconnect", ready_bad), words=words + [": sent DISCONNECT"])

    # -- as a worker, registered, then nonsense --------------------------------------------------------
    forgotten = ": sent DISCONNECT, forgotten"
    for variant, msg, text in [
            ("ready_twice", W(1, b"footfall.worker"), "READY twice" + forgotten),
            ("unknown_command", W(7), "an unknown command" + forgotten),
            ("command_ff", W(0xFF), "an unknown command" + forgotten),
            ("heartbeat_extra_frames", W(5, b"x"), "a HEARTBEAT with extra frames" + forgotten),
            ("final_never_given", W(4, b"\x01" * 8, b"", pack({"v": 1, "job": "x", "ok": True}), report()),
             "a FINAL for no job of its own, or malformed" + forgotten),
            ("final_short_address", W(4, b"\x01", b"", b"x", report()),
             "a FINAL for no job of its own, or malformed" + forgotten),
            ("final_four_frames", W(4, b"\x01" * 8, b""),
             "a FINAL for no job of its own, or malformed" + forgotten),
            ("partial_no_job", W(3, b"\x01" * 8, b"", b"x"), "a PARTIAL for no job of its own" + forgotten),
            ("no_command", [MDPW], nocmd),
            ("request_from_worker", W(2, b"a", b"", b"footfall.walk", b"x"), "an unknown command" + forgotten)]:
        add(f"registered/{variant}", "worker", [msg], ("disconnect", text), register=True)
    add("registered/heartbeat_flood_2000", "worker", [W(5)] * 2000, ("kept", "READY twice" + forgotten),
        register=True)
    add("registered/ready_without_report_then_ready", "worker", [W(1, b"footfall.worker")],
        ("disconnect", "READY twice" + forgotten), register="bare")
    add("registered/disconnect_then_heartbeat", "worker", [W(6), W(5)], ("disconnect", None),
        register=True)

    # -- a registered worker that is handed a real job, then lies ----------------------------
    # The fake worker's READY reports a grid of a terrain only it holds, so
    # the broker hands it the job (a cache hit); what it does with the job
    # must not reach the client: the job is requeued, run by the real
    # worker, and the client gets the in-process bytes.
    final_bad = "a FINAL for no job of its own, or malformed" + forgotten
    for variant, lie, text in [
            ("final_body_not_msgpack", "body_garbage", "worker "),
            ("final_body_v2", "body_v2", "worker v"),
            ("final_body_empty", "body_empty", "worker "),
            ("final_report_garbage", "report_garbage", "worker "),
            ("final_ok_without_output", "ok_no_output", "worker "),
            ("final_ok_for_another_job", "other_job", "worker "),
            ("final_error_for_another_job", "other_job_error", "worker "),
            ("final_report_bad_worker_id", "report_bad_id", "worker worker"),
            ("final_wrong_address", "wrong_address", final_bad),
            ("final_delimiter_not_empty", "delimiter", final_bad),
            ("final_no_report", "no_report", final_bad),
            ("final_extra_frame", "extra_frame", final_bad),
            ("partial_wrong_address", "partial_wrong_address", "a PARTIAL for no job of its own" + forgotten),
            ("ready_twice_while_running", "ready", "READY twice" + forgotten),
            ("unknown_command_while_running", "command_07", "an unknown command" + forgotten),
            ("disconnect_while_running", "disconnect", None),
            ("silent_while_running", "silent", "lost: silent too long (expired): 1 connection, 1 job requeued")]:
        add(f"lying_worker/{variant}", "liar", [], ("requeued", text), lie=lie)
    for variant, lie in [("query_final_walk_shaped", "walk_shaped"),
                         ("query_final_ok_without_answers", "ok_no_answers"),
                         ("query_final_answers_not_an_array", "answers_not_array")]:
        add(f"lying_worker/{variant}", "liar", [], ("requeued", "worker "), lie=lie, service="query")
    add("lying_worker/poison_job_five_deaths", "liar", [], ("poisoned", "5 times"), lie="poison")

    # -- at the worker, from a fake broker ------------------------------------------------------------------
    notmdp = "a message from the broker that is not MDP/0.2: dropped"
    good_job = pack(walk(job="aw-good"))
    for variant, msg, text in [
            ("header_mdpw01", [b"MDPW01", b"\x02", b"A" * 8, b"", WALK, good_job], notmdp),
            ("header_mdpc02", [MDPC, b"\x02", b"A" * 8, b"", WALK, good_job], notmdp),
            ("header_garbage", [b"\xff" * 6, b"\x02", b"A" * 8, b"", WALK, good_job], notmdp),
            ("header_only", [MDPW], notmdp),
            ("empty_frame", [b""], notmdp),
            ("command_two_bytes", [MDPW, b"\x02\x02", b"A" * 8, b"", WALK, good_job], notmdp),
            ("command_empty", [MDPW, b"", b"A" * 8, b"", WALK, good_job], notmdp),
            ("request_no_delimiter", [MDPW, b"\x02", b"A" * 8, WALK, good_job],
             "a malformed REQUEST (3 frames after the command): dropped"),
            ("request_no_frames", [MDPW, b"\x02"], "a malformed REQUEST (0 frames after the command): dropped"),
            ("request_one_frame", [MDPW, b"\x02", b"A" * 8],
             "a malformed REQUEST (1 frames after the command): dropped"),
            ("request_many_frames", [MDPW, b"\x02", b"A" * 8, b"", WALK, good_job, b"x", b"y"],
             "a malformed REQUEST (6 frames after the command): dropped"),
            ("request_empty_address", [MDPW, b"\x02", b"", b"", WALK, good_job],
             "a malformed REQUEST (4 frames after the command): dropped"),
            ("request_delimiter_not_empty", [MDPW, b"\x02", b"A" * 8, b"x", WALK, good_job],
             "a malformed REQUEST (4 frames after the command): dropped"),
            ("command_ready", [MDPW, b"\x01", b"footfall.worker"], "command 0x01 from the broker: ignored"),
            ("command_partial", [MDPW, b"\x03", b"A" * 8, b"", b"x"], "command 0x03 from the broker: ignored"),
            ("command_final", [MDPW, b"\x04", b"A" * 8, b"", b"x", b"y"], "command 0x04 from the broker: ignored"),
            ("command_07", [MDPW, b"\x07"], "command 0x07 from the broker: ignored"),
            ("command_ff", [MDPW, b"\xff"], "command 0xff from the broker: ignored")]:
        add(f"atworker_frames/{variant}", "atworker", [msg], ("wdrop", text))
    for variant, service, code in [("unknown_service", b"footfall.nope", "unknown_service"),
                                   ("status_service", STATUS, "unknown_service"),
                                   ("terrain_service", TERRAIN, "unknown_service"),
                                   ("empty_service", b"", "unknown_service"),
                                   ("nul_service", b"footfall.walk\x00", "unknown_service"),
                                   ("invalid_utf8_service", b"\xc3\x28svc", "unknown_service")]:
        add(f"atworker_service/{variant}", "atworker",
            [[MDPW, b"\x02", b"B" * 8, b"", service, pack(walk(job=f"as-{variant}"))]],
            ("final", code, ["service"], f"as-{variant}"))
    # The worker's terrain fetch answered with nonsense by the fake broker.
    fetch_id = "2" * 64
    for variant, fetch, code, words in [
            ("unknown_terrain", "unknown", "unknown_terrain", [fetch_id]),
            ("reply_not_msgpack", "garbage", "internal", []),
            ("another_terrains_bytes", "other", "internal", []),
            ("not_a_terrain", "notfftb", "internal", []),
            ("not_a_terrain_binary", "notfftb_binary", "internal", []),
            ("size_huge", "hugesize", "too_large", [])]:
        add(f"atworker_fetch/{variant}", "atworker",
            [[MDPW, b"\x02", b"C" * 8, b"", WALK, pack(walk(job=f"af-{variant}", terrain=fetch_id))]],
            ("final", code, words, f"af-{variant}"), fetch=fetch)
    # Noise on the fetch socket before the store's answer (a PARTIAL, frames
    # that are not MDP, a FINAL for another service): skipped, and the job
    # done with the terrain fetched. A store that never answers: the job
    # fails after the worker's fetch timeout (30 s: full scale only).
    add("atworker_fetch/noise_before_the_answer", "atworker",
        [[MDPW, b"\x02", b"N" * 8, b"", WALK, Raw(b"noise-terrain")]], ("final_ok", "af-noise"),
        fetch="noise")
    add("atworker_fetch/store_never_answers", "atworker",
        [[MDPW, b"\x02", b"S" * 8, b"", WALK, pack(walk(job="af-silent", terrain="4" * 64))]],
        ("final", "internal", ["did not answer within"], "af-silent"), fetch="silent", scale="full")
    add("atworker_flood/heartbeats_1000", "atworker", [[MDPW, b"\x05"]] * 1000, ("alive",))
    add("atworker_flood/requests_while_busy", "atworker",
        [[MDPW, b"\x02", b"D" * 8, b"", WALK,
          pack(walk(job="busy-a", params={"steps": 5000, "turn": 30, "step_length": 0.2}))],
         [MDPW, b"\x02", b"E" * 8, b"", WALK, pack(walk(job="busy-b"))]],
        ("busy", "busy-b"))
    add("atworker_disconnect/reconnects", "atworker", [[MDPW, b"\x06"]], ("reconnect",))

    # Every client body case is also a job sent at the worker (the broker's
    # checks are not the only ones: the worker decodes every job again).
    for case in list(cases):
        if case.get("both") and case["target"] == "client":
            (frames,) = case["send"]
            kind = case["expect"][0]
            name = "atworker_" + case["name"]
            msg = [MDPW, b"\x02", b"J" * 8, b"", frames[2], frames[3]]
            if kind == "error":
                _, code, words, job = case["expect"]
                fetch = "unknown" if code == "unknown_terrain" else None
                add(name, "atworker", [msg], ("final", code, words, job), fetch=fetch)
            elif kind == "answers":
                add(name, "atworker", [msg], ("answers", case["expect"][1]))
    names = [c["name"] for c in cases]
    assert len(names) == len(set(names)), "case names must be unique"
    return cases


def mutations(valid_bodies, count, seed):
    """A seeded random mutation pass: `count` (service, body) pairs, each a
    valid body with bytes flipped, cut, inserted or duplicated."""
    import random
    rng = random.Random(seed)
    out = []
    for _ in range(count):
        service, body = valid_bodies[rng.randrange(len(valid_bodies))]
        b = bytearray(body)
        for _ in range(rng.randint(1, 4)):
            op = rng.randrange(5)
            if not b:
                b = bytearray(b"\x80")
            at = rng.randrange(len(b))
            if op == 0:
                b[at] ^= 1 << rng.randrange(8)
            elif op == 1:
                b[at] = rng.choice([0x00, 0xc0, 0xc1, 0xca, 0xcb, 0xd9, 0xdb, 0xdc, 0xdd, 0xde,
                                    0xdf, 0xff, 0x7f, 0x80, 0x90, 0xa0])
            elif op == 2:
                del b[at:at + rng.randint(1, 8)]
            elif op == 3:
                b[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
            else:
                del b[at:]
        out.append((service, bytes(b)))
    return out


def is_finite(x):
    return isinstance(x, (int, float)) and math.isfinite(x)
