"""The package's bodies are the C codec's bytes: proto/examples.md (generated
by the codec's own test) is the golden file, read here."""

import base64
import re

import pytest

from conftest import REPO
from footfall import protocol
from footfall.params import walk_params

TERRAIN = "0123456789abcdef" * 4


@pytest.fixture(scope="module")
def examples():
    text = (REPO / "proto" / "examples.md").read_text()
    found = {}
    for title, block in re.findall(r"### ([^\n]+)\n.*?\d+ bytes:\n\n```\n(.*?)```", text, re.S):
        found.setdefault(title, bytes.fromhex(block.replace("\n", " ")))
    sections = re.findall(r"^## (.+)$", text, re.M)
    assert "footfall.walk" in sections and "footfall.terrain" in sections
    return found


def test_a_walk_with_every_parameter_at_its_default_sends_no_params(examples):
    body = protocol.walk_request("walk-0001", None, TERRAIN, '{"template":"biped"}', "json",
                                 walk_params({"steps": 8, "fps": 24, "turn": 0}))
    assert body == examples["Request, every parameter at its default"]


def test_a_walk_with_every_key(examples):
    params = walk_params(dict(steps=40, step_length=0.35, step_height=0.1, frames_per_step=10,
                              start_frame=101, fps=30.0, turn=5, max_turn=45, slope_adapt=0.5,
                              at=(1, 2, 3), facing=[0, 0, 1], up=(0.0, 1.0, 0.0),
                              path=[(0, 0, 0), (1.5, 0.25, 2), (-3, 0.001, 4.125)],
                              style="natural", key_tolerance=0.005))
    body = protocol.walk_request("walk-0001", "artist.7", TERRAIN,
                                 '{"template":"spider","scale":0.5}', "mel", params)
    assert body == examples["Request, every key"]


def test_queries(examples):
    body = protocol.query_request("q.1", None, TERRAIN, [
        {"op": "snap", "p": [0.01, 5, 0.02]},
        {"op": "next", "from": [0.05, 0, 0.05], "dir": [0, 0, 1], "length": 1},
        {"op": "next", "from": [0.05, 0, 0.05], "dir": [0, 0, 1], "length": 1, "reach": 2.5,
         "max_angle": 60}])
    assert body == examples["Request"]


def test_terrain_requests(examples):
    data = base64.b64decode("RkZUQgEAAAAgY2h1bmsgb2YgYSB0ZXJyYWluAA==")
    assert protocol.terrain_request("has", TERRAIN) == examples["has: request"]
    assert protocol.terrain_request("put", TERRAIN, "artist.7", 0, 1234567, data) == \
        examples["put: request"]
    assert protocol.terrain_request("get", "fedcba9876543210" * 4, offset=0,
                                    length=4194304) == examples["get: request"]


def test_replies_decode(examples):
    walk = protocol.unpack_reply(examples["Reply"])
    assert walk["ok"] is True and walk["job"] == "walk-0001"
    assert walk["output"].startswith(b"setKeyframe")
    assert protocol.reply_error(walk) is None
    assert protocol.unpack_reply(examples["has: reply"])["has"] is True
    error = protocol.reply_error(protocol.unpack_reply(examples["An error reply (any service)"]))
    assert error.code == "bad_request" and "params.steps" in error.message and error.remote
    assert protocol.unpack_reply(b"\x81\xa1v\x02") is None      # another version
    assert protocol.unpack_reply(b"\x93\x01\x02") is None       # not a map
    assert protocol.unpack_reply(b"\x81\xa1v\x01\x00") is None  # bytes after the map
    assert protocol.unpack_reply(b"\xc1") is None               # never used


def test_an_unknown_error_code_is_internal_keeping_its_message():
    error = protocol.reply_error({"v": 1, "ok": False, "job": "j",
                                  "error": {"code": "on_fire", "message": "smoke"}})
    assert error.code == "internal" and error.message == "on_fire: smoke"


def test_numbers_cross_as_the_codec_writes_them():
    assert protocol.packb(protocol.number(24.0)) == b"\x18"
    assert protocol.packb(protocol.number(-0.0)) == b"\xcb" + b"\x80" + b"\0" * 7
    assert protocol.packb(protocol.number(2.0 ** 53)) == b"\xcf" + (2 ** 53).to_bytes(8, "big")
    assert protocol.packb(protocol.number(2.0 ** 54))[:1] == b"\xcb"
    assert protocol.packb(-33) == b"\xd0\xdf" and protocol.packb(-32) == b"\xe0"
    assert protocol.packb("x" * 31)[:1] == b"\xbf" and protocol.packb("x" * 32)[:2] == b"\xd9\x20"
    assert protocol.packb(b"ab") == b"\xc4\x02ab"


def test_the_style_goes_by_name_and_the_key_tolerance_as_a_number():
    """Both left out unless given (the rig's style; the engine's tolerance);
    given, even as the engine's own defaults, they are sent."""
    assert walk_params({"style": None, "key_tolerance": None}) == {}
    assert walk_params({"key_tolerance": 0.001, "style": "natural"}) == \
        {"style": "natural", "key_tolerance": 0.001}
    body = protocol.walk_request("w", None, TERRAIN, "{}", "json",
                                 walk_params({"style": "thesis", "key_tolerance": 0}))
    assert body.endswith(b"\x82\xa5style\xa6thesis\xadkey_tolerance\x00")


def test_a_default_is_left_out_only_when_it_is_the_same_bits():
    assert walk_params({"turn": 0, "fps": 24, "steps": 8, "max_turn": 30.0}) == {}
    assert walk_params({"turn": -0.0}) == {"turn": -0.0}
    assert walk_params({"path": [(1, 0, 1)]})["steps"] == 10000
    assert walk_params({"path": [(1, 0, 1)], "steps": 8}) == {"path": [(1, 0, 1)]}
    assert list(walk_params({"up": (0, 1, 0), "steps": 3, "at": (0, 0, 0)})) == \
        ["steps", "at", "up"]
