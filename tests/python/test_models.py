"""Walk, Rig and Terrain round trips against the engine's own bytes, and
their errors in the engine's words."""

import json
import struct
import hashlib

import numpy as np
import pytest

from conftest import footfall, parallel
from footfall import (FootfallError, Key, Rig, RigBody, RigFoot, RigSole, Step, Terrain, Track,
                      Walk)
from footfall.jsontext import json_string
from footfall.number import f32

KINDS = ["biped", "quadruped", "hexapod", "spider"]


# ---------------------------------------------------------------------------
# Walk


def walk_cases(terrains, tmp_path):
    route = tmp_path / "route.json"
    route.write_text(json.dumps({"waypoints": [[1, 0, 3], [3, 0, 5], [-2, 0, 6]]}))
    h, fine, small, ball = (terrains[k] for k in ("hills", "fine", "small", "ball"))
    return [
        [h, "biped", "--steps", 12],
        [h, "quadruped", "--steps", 16, "--turn", 7],
        [fine, "hexapod", "--steps", 20, "--turn", -3.5],
        [fine, "spider", "--steps", 20],
        [ball, "spider", "--steps", 60, "--at", "0,1.06,0"],
        [h, "quadruped", "--path", route, "--at", "0,0.6,-2", "--facing", "0.2,0,1"],
        [small, "biped", "--steps", 40],                          # ends early: warnings
        [small, "spider", "--steps", 8],                          # too coarse: 0 steps
        [h, "biped", "--steps", 0],                               # no steps at all
        [h, "biped", "--steps", 5, "--frames-per-step", 11, "--start-frame", 999999.5,
         "--fps", 29.97],
        [h, "biped", "--steps", 3, "--frames-per-step", 99999, "--start-frame", -1000000],
        [h, "biped", "--steps", 9, "--slope-adapt", 2, "--step-length", 0.7,
         "--step-height", 0.3],
    ]


def test_walks_read_and_write_back_byte_for_byte(terrains, tmp_path):
    warned = 0
    cases = walk_cases(terrains, tmp_path)
    texts = parallel(lambda case: footfall(["walk", "--terrain", case[0], "--rig", case[1],
                                            *case[2:]]).stdout, cases)
    for (terrain, rig, *extra), text in zip(cases, texts):
        walk = Walk.from_json(text)
        assert walk.to_json().encode() == text, (rig, extra)
        assert Walk.from_json(text.decode()).to_json().encode() == text
        warned += bool(walk.warnings)
    assert warned >= 2  # the cases include walks with warnings


def test_walk_fields(terrains):
    # the thesis style: whole-frame keys and end_frame = start + steps x
    # frames_per_step are its shape (a natural walk's follow)
    text = footfall(["walk", "--terrain", terrains["hills"], "--rig", "biped", "--steps", 4,
                     "--style", "thesis"])
    walk = Walk.from_json(text.stdout)
    raw = json.loads(text.stdout)
    assert walk.steps_done == 4 and walk.rig == "biped" and len(walk.terrain) == 64
    assert [t.name for t in walk.tracks()] == ["L_foot", "R_foot", "biped_body"]
    left = walk.foot("L_foot")
    assert left.keys[0].frame == 1 and len(left.keys[0].pos) == 3
    assert left.frames() == [k["frame"] for k in raw["feet"][0]["keys"]]
    assert walk.steps[0].foot == "L_foot" and walk.steps[0].group == "L"
    assert walk.end_frame == walk.start_frame + 4 * 12
    assert walk.style == "thesis" and walk.key_tolerance is None
    with pytest.raises(KeyError):
        walk.foot("nobody")


def test_a_natural_walks_fields(terrains):
    text = footfall(["walk", "--terrain", terrains["hills"], "--rig", "biped", "--steps", 4,
                     "--key-tolerance", "0.004"])
    walk = Walk.from_json(text.stdout)
    raw = json.loads(text.stdout)
    assert (raw["style"], raw["interpolation"], raw["key_tolerance"]) == ("natural", "linear",
                                                                          0.004)
    assert walk.style == "natural" and walk.key_tolerance == f32(0.004)
    left = walk.foot("L_foot")
    assert left.frames() == [f32(k["frame"]) for k in raw["feet"][0]["keys"]]
    assert left.frames() != [round(f) for f in left.frames()]  # keys between frames too
    # a biped sets off over ceil(1.25 x frames_per_step) frames before its first
    # step, and after its closing step's landing (its swing ends 0.1 of a step
    # early: duty factor 0.6) its feet roll flat (ceil(0.2 x frames_per_step))
    # and its body comes to rest over them (ceil(1.25 x frames_per_step))
    assert walk.end_frame == walk.start_frame + 15 + 4 * 12 + 3 + 15
    assert walk.end_frame == f32(walk.steps[-1].end_frame + 1.2) + 3 + 15


def test_a_walk_written_by_hand_gets_the_engines_escapes():
    walk = Walk(terrain="0" * 64, rig="r", fps=24, start_frame=1, end_frame=1, steps_done=0,
                steps=[], feet=[], body=Track("b", []),
                warnings=['quote " backslash \\ tab \t newline \n bell \x07 \u00e9 \U0001f600'])
    text = walk.to_json()
    assert '"quote \\" backslash \\\\ tab \\u0009 newline \\u000a bell \\u0007 \u00e9 ' \
           '\U0001f600"' in text
    assert Walk.from_json(text).to_json() == text


def code_walk(**changes):
    fields = dict(terrain="0" * 64, rig="hero", fps=np.float32(30), start_frame=1, end_frame=13,
                  steps_done=np.int64(1),
                  steps=[Step("L", "g", (0, 0, 0), np.array([0, 0.2, 0.3]), [0, 0, 0.6],
                              (0, 1, 0), (0, 1, 0), 1, 13)],
                  feet=[Track("L", [Key(1, (0, 0, 0), (0, 0, 0)), (13, (0, 0, 0.6), (0, 0, 0))])],
                  body=Track("hips", [Key(np.float64(1), (0, 1, 0), (0, 0, 0))]),
                  warnings=["step 1: null island"])
    fields.update(changes)
    return Walk(**fields)


def test_a_walk_made_in_code_writes_what_its_readers_read():
    text = code_walk().to_json()
    walk = Walk.from_json(text)
    assert walk.to_json() == text and walk.fps == 30 and walk.steps_done == 1
    assert walk.feet[0].keys[1] == (13, (0, 0, f32(0.6)), (0, 0, 0))


@pytest.mark.parametrize("changes,words", [
    (dict(fps=float("nan")), "walk: fps: nan is not finite"),
    (dict(end_frame=1e39), "walk: end_frame: 1e+39 is not finite as a float32"),
    (dict(start_frame="1"), "walk: start_frame: expected a number"),
    (dict(steps_done=1.5), "walk: steps_done: expected a whole number"),
    (dict(steps_done=True), "walk: steps_done: expected a whole number"),
    (dict(rig=None), "walk: rig: expected a string"),
    (dict(rig="\udc80"), "walk: rig: character 0 is not Unicode text"),
    (dict(rotation_order="zyx"), "walk: rotation_order: 'zyx': only xyz is written"),
    (dict(warnings="oops"), "walk: warnings: expected a list"),
    (dict(body=None), "walk: body: expected a Track"),
    (dict(steps=[(1, 2)]), "walk: steps[0]: expected a Step"),
    (dict(feet=[Track("L", [(1, (0, 0), (0, 0, 0))])]),
     "walk: feet[0].keys[0].pos: expected (x, y, z)"),
    (dict(feet=[Track("L", [(1, (0, 0, 0, 0), (0, 0, 0))])]),
     "walk: feet[0].keys[0].pos: expected (x, y, z)"),
    (dict(feet=[Track("L", [(float("inf"), (0, 0, 0), (0, 0, 0))])]),
     "walk: feet[0].keys[0].frame: inf is not finite"),
    (dict(feet=[Track("L", 5)]), "walk: feet[0].keys: expected a list"),
])
def test_a_walk_made_in_code_that_its_readers_would_refuse_is_not_written(changes, words):
    with pytest.raises(FootfallError) as e:
        code_walk(**changes).to_json()
    assert e.value.code == "bad_input" and e.value.message.startswith(words)


def test_models_are_saved_whole_or_not_at_all(tmp_path):
    terrain = Terrain.from_arrays([(0, 0, 0), (1, 0, 0)], [(0, 1, 0)] * 2)
    for model, name, load in ((Rig.template("biped"), "r.json", Rig.load),
                              (code_walk(), "w.json", Walk.load),
                              (terrain, "t.ffb", Terrain.load)):
        model.save(tmp_path / name)
        written = (tmp_path / name).read_bytes()
        assert written == (model.to_binary() if model is terrain else model.to_json().encode())
        load(tmp_path / name)
        with pytest.raises(FootfallError) as e:
            model.save(tmp_path / "no" / name)
        assert e.value.code == "io_error" and str(tmp_path / "no" / name) in e.value.message
    before = (tmp_path / "w.json").read_bytes()
    with pytest.raises(FootfallError, match="walk: fps"):
        code_walk(fps=float("nan")).save(tmp_path / "w.json")
    assert (tmp_path / "w.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "t.ffb", "w.json"]


def test_json_strings_are_escaped_as_the_engine_escapes_them(terrains):
    # the engine quotes a bad op back in its error answer, through ff_buf_json_string
    odd = 'a"b\\c\x01\x1f\u00e9\u4e2d\U0001f600'
    line = json.dumps({"op": odd, "p": [0, 0, 0]}) + "\n"
    result = footfall(["query", "--terrain", terrains["small"]], input=line.encode(), check=False)
    message = f"line 1: \"op\": '{odd}' is not one of snap, next, normal"
    assert result.stdout.decode() == '{"error":' + json_string(message) + \
        ',"code":"bad_request"}\n'


@pytest.mark.parametrize("text,words", [
    ("{", "walk:1:2:"),
    ('{"format": "footfall.walk"}', "walk: version: is missing"),
    ("[]", "walk: walk: expected an object"),
])
def test_bad_walk_json_names_what_is_wrong(text, words):
    with pytest.raises(FootfallError) as e:
        Walk.from_json(text)
    assert e.value.code == "bad_input" and e.value.message.startswith(words)


def test_a_bad_walk_field_is_named(terrains):
    raw = json.loads(footfall(["walk", "--terrain", terrains["hills"], "--rig", "biped",
                               "--steps", 2]).stdout)
    raw["steps"][1]["mid"] = [0, 1]
    with pytest.raises(FootfallError, match=r"steps\[1\]\.mid: expected an array of 3 numbers"):
        Walk.from_json(json.dumps(raw))
    raw["steps"][1]["mid"] = [0, 1, 2]
    raw["feet"][0]["keys"][2]["frame"] = "x"
    with pytest.raises(FootfallError, match=r"feet\[0\]\.keys\[2\]\.frame: expected a number"):
        Walk.from_json(json.dumps(raw))
    raw["feet"][0]["keys"][2]["frame"] = 1
    raw["colour"] = "red"
    with pytest.raises(FootfallError, match="'colour' is not a walk field"):
        Walk.from_json(json.dumps(raw))


# ---------------------------------------------------------------------------
# Rig


@pytest.mark.parametrize("kind", KINDS)
def test_templates_equal_the_commands_at_every_scale(kind):
    scales = (1, 0.5, 2.5, 0.01, 100, 3.7, 0.1234567, 17.25, 0.001)
    results = parallel(lambda scale: footfall(["rig", "template", kind, "--scale",
                                               repr(float(scale))], check=False), scales)
    for scale, result in zip(scales, results):
        if result.returncode != 0:
            with pytest.raises(FootfallError) as e:
                Rig.template(kind, scale)
            assert e.value.message in result.stderr.decode()
            continue
        assert Rig.template(kind, scale).to_json() == result.stdout.decode()
        assert Rig.from_json(result.stdout).to_json() == result.stdout.decode()


def test_a_rig_built_in_code_gets_the_engines_defaults(tmp_path):
    """... the natural style's too: a sole the size the foot_radius
    suggests, min_step_width 0.5."""
    rig = Rig(name="dog", body=RigBody("dog01:hips_ctrl", (0, 0.55, 0)),
              feet=[RigFoot("dog01:LH_ik", (0.12, 0, -0.35), "LH"),
                    RigFoot("dog01:LF_ik", (0.12, 0, 0.35), "LF"),
                    RigFoot("dog01:RH_ik", (-0.12, 0, -0.35), "RH"),
                    RigFoot("dog01:RF_ik", (-0.12, 0, 0.35), "RF")],
              forward=(0, 0.3, 2), step_length=0.5, body_mode="aligned")
    assert rig.gait == ["LH", "LF", "RH", "RF"]
    assert rig.max_angle == 120 and rig.foot_radius == np.float32(0.5 / 8)
    width = 0.5 / 8 * 5 / 3
    assert rig.style == "natural" and rig.min_step_width == 0.5
    assert rig.sole == RigSole(f32(2.6 * width), f32(width), f32(0.6 * width), f32(1.4 * width))
    # the engine reads the same fields to the same rig: feed it through a walk's rig
    source = tmp_path / "dog.json"
    source.write_text(json.dumps({"name": "dog", "body": {"name": "dog01:hips_ctrl",
                                                          "pivot": [0, 0.55, 0]},
                                  "forward": [0, 0.3, 2], "feet": [
                                      {"name": f.name, "rest": list(f.rest), "group": f.group}
                                      for f in rig.feet],
                                  "step_length": 0.5, "body_mode": "aligned"}))
    assert Rig.load(source).to_json() == rig.to_json()


def minimal(**changes):
    rig = {"body": {"pivot": [0, 1, 0]},
           "feet": [{"name": "foot", "rest": [0, 0, 0], "group": "g"}], "step_length": 0.1}
    for key, value in changes.items():
        if value is None:
            rig.pop(key, None)
        else:
            rig[key] = value
    return rig


BAD_RIGS = [
    minimal(colour="red"),
    minimal(body={"pivot": [0, 1, 0], "mass": 3}),
    minimal(feet=[{"name": "f", "rest": [0, 0, 0], "group": "g", "toes": 5}]),
    minimal(step_length=None),
    minimal(step_length=0),
    minimal(body_mode="Aligned"),
    minimal(feet=[{"name": "L.foot", "rest": [0, 0, 0], "group": "g"}]),
    minimal(feet=[{"name": "2nd_leg", "rest": [0, 0, 0], "group": "g"}]),
    minimal(feet=[{"name": "a", "rest": [0, 0, 0], "group": "g"},
                  {"name": "a", "rest": [1, 0, 0], "group": "g"}]),
    minimal(feet=[{"name": "a", "rest": [0, 0, 0]}]),
    minimal(gait=["g", "M"]),
    minimal(gait=["h"]),
    minimal(gait=["g", "g"]),
    minimal(forward=[0, 2, 0]),
    minimal(up=[0, 0, 0]),
    minimal(body={"pivot": [0, 1]}),
    minimal(body={"pivot": [0, 1, 2e9]}),
    minimal(body={"name": "foot", "pivot": [0, 1, 0]}),
    minimal(max_angle=360),
    minimal(version=2),
    minimal(format="footfall.walk"),
    minimal(name=None, step_height=-1),
    minimal(name=3),
    minimal(feet=[]),
    minimal(feet=[{"name": f"f{i}", "rest": [0, 0, 0], "group": "g"} for i in range(65)]),
    minimal(step_height=None, clearance="x"),
    minimal(body=None),
    ["not", "an", "object"],
    minimal(style="brisk"),
    minimal(style=1),
    minimal(sole=[0.2, 0.1, 0.05, 0.1]),
    minimal(sole={"length": 0.2, "width": 0.1, "heel": 0.05}),
    minimal(sole={"length": 0.2, "width": 0.1, "heel": 0.05, "ball": 0.1, "toe": 0.05}),
    minimal(sole={"length": -0.2, "width": 0.1, "heel": 0.05, "ball": 0.1}),
    minimal(sole={"length": 0.2, "width": "0.1", "heel": 0.05, "ball": 0.1}),
    minimal(sole={"length": 0, "width": 0.1, "heel": 0, "ball": 0.1}),
    minimal(sole={"length": 0.2, "width": 0, "heel": 0.05, "ball": 0.1}),
    minimal(sole={"length": 0.2, "width": 0.1, "heel": 0.2, "ball": 0.1}),
    minimal(sole={"length": 0.2, "width": 0.1, "heel": 0.05, "ball": 0}),
    minimal(sole={"length": 0.2, "width": 0.1, "heel": 0.05, "ball": 0.16}),
    minimal(min_step_width=1.5),
    minimal(min_step_width="half"),
    # the natural body's fields (test_rig_body_fields.py has the rest)
    minimal(feet=[{"name": "f", "rest": [0, 0, 0], "group": "g", "hip": [0, 1]}]),
    minimal(feet=[{"name": "f", "rest": [0, 0, 0], "group": "g", "leg_length": 0}]),
    minimal(body={"pivot": [0, 0, 0]}),
    minimal(reach={"max": 0.9, "mid": 0.5}),
    minimal(reach={"max": 0.5}),
    minimal(com=[0, 1]),
    minimal(bob=2),
    minimal(sway=-1),
    minimal(duty_factor=0.99),
    minimal(feet=[{"name": "a", "rest": [0, 0, 0], "group": "g"},
                  {"name": "b", "rest": [1, 0, 0], "group": "h"}], duty_factor=0.3),
]


def test_bad_rigs_are_refused_in_the_engines_words(tmp_path, terrains):
    paths = []
    for i, rig in enumerate(BAD_RIGS):
        paths.append(tmp_path / f"rig{i}.json")
        paths[-1].write_text(json.dumps(rig))
    results = parallel(lambda path: footfall(["walk", "--terrain", terrains["small"], "--rig",
                                              path, "--steps", 0], check=False), paths)
    for rig, path, result in zip(BAD_RIGS, paths, results):
        assert result.returncode == 65, rig
        with pytest.raises(FootfallError) as e:
            Rig.load(path)
        assert e.value.code == "bad_input"
        assert result.stderr.decode() == f"footfall: {e.value.message}\n", rig


def test_the_natural_styles_rig_fields_round_trip(tmp_path, terrains):
    """style, sole and min_step_width: written as the engine writes them,
    read back to the same rig by the engine and by Rig; a rig from before
    them gets the engine's defaults; a sole all zero is a sole left out."""
    feet = [RigFoot("L_ik", (0.12, 0, 0), "L"), RigFoot("R_ik", (-0.12, 0, 0), "R")]
    rig = Rig(name="hero", body=RigBody("hips", (0, 0.9, 0)), feet=feet, step_length=0.9,
              style="thesis", sole=RigSole(0.27, 0.095, 0.07, 0.15), min_step_width=0.3)
    text = rig.to_json()
    assert '"body_mode": "upright",\n  "style": "thesis",\n  "sole": {"length": 0.27, ' \
           '"width": 0.095, "heel": 0.07, "ball": 0.15},\n  "min_step_width": 0.3,\n' \
           '  "reach": ' in text
    assert Rig.from_json(text).to_json() == text
    assert Rig(name="hero", body=RigBody("hips", (0, 0.9, 0)), feet=feet, step_length=0.9,
               style="thesis", sole={"length": 0.27, "width": 0.095, "heel": 0.07,
                                     "ball": 0.15}, min_step_width=0.3) == rig
    path = tmp_path / "hero.json"
    rig.save(path)
    # the engine reads it to the same rig: a walk in it names the same
    # style (a thesis walk has no "style" field) and the command writes it back
    walk = footfall(["walk", "--terrain", terrains["hills"], "--rig", path, "--steps", 2]).stdout
    assert b'"style"' not in walk
    old = json.loads(text)
    for key in ("style", "sole", "min_step_width"):
        del old[key]
    (tmp_path / "old.json").write_text(json.dumps(old))
    before = Rig.load(tmp_path / "old.json")
    width = old["foot_radius"] * 5 / 3  # the number in the file, before float32
    assert before.style == "natural" and before.min_step_width == 0.5
    assert before.sole == RigSole(f32(2.6 * width), f32(width), f32(0.6 * width),
                                  f32(1.4 * width))
    zero = dict(old, sole={"length": 0, "width": 0, "heel": 0, "ball": 0})
    assert Rig.from_json(json.dumps(zero)) == before


@pytest.mark.parametrize("sole,message", [
    (RigSole(0.2, 0.1, 0.2, 0.1), "rig: sole.heel: 0.2 must be in [0, sole.length 0.2): the key "
                                  "point lies on the sole"),
    (RigSole(0.2, 0.1, 0.05, 0.2), "rig: sole.ball: 0.2 must be in (0, sole.length - sole.heel "
                                   "= 0.15]: the ball lies in front of the key point, not past "
                                   "the toe"),
    (RigSole(0, 0.1, 0, 0.1), "rig: sole.length: 0 must be in (0, 1000]"),
    (RigSole(0.2, -1, 0, 0.1), "rig: sole.width: -1 is outside [0, 1000]"),
    (RigSole(0.2, 0.1, None, 0.1), "rig: sole.heel: missing (a sole gives all four of length, "
                                   "width, heel and ball)"),
    ({"length": 0.2, "width": 0.1, "heel": 0, "ball": 0.1, "arch": 1},
     "rig: sole: 'arch' is not a rig field"),
    ((0.2, 0.1, 0, 0.1), "rig: sole: expected an object with length, width, heel and ball"),
])
def test_a_bad_sole_in_code_is_refused_in_the_engines_words(sole, message):
    with pytest.raises(FootfallError) as e:
        Rig(body=RigBody("b", (0, 1, 0)), feet=[RigFoot("f", (0, 0, 0), "g")], step_length=0.5,
            sole=sole)
    assert e.value.code == "bad_input" and e.value.message == message


def test_a_bad_style_or_step_width_in_code_is_refused():
    base = dict(body=RigBody("b", (0, 1, 0)), feet=[RigFoot("f", (0, 0, 0), "g")],
                step_length=0.5)
    with pytest.raises(FootfallError, match='rig: style: expected "natural" or "thesis"$'):
        Rig(style="Natural", **base)
    with pytest.raises(FootfallError, match=r"rig: min_step_width: -0.1 is outside \[0, 1\]$"):
        Rig(min_step_width=-0.1, **base)


def test_rig_files_that_do_not_read(tmp_path):
    with pytest.raises(FootfallError) as e:
        Rig.load(tmp_path / "nosuch.json")
    assert e.value.code == "io_error" and "No such file" in e.value.message
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (1 << 20) + b"{}")
    with pytest.raises(FootfallError, match="larger than the 1048576-byte limit for a rig"):
        Rig.load(big)
    broken = tmp_path / "broken.json"
    broken.write_text('{"body": {"pivot": [0,1,0]},\n "step_length": 0.5')
    with pytest.raises(FootfallError, match=f"{broken}:2:"):
        Rig.load(broken)
    with pytest.raises(FootfallError, match="'dog' is not a template"):
        Rig.template("dog")


# ---------------------------------------------------------------------------
# Terrain


def test_terrains_read_in_both_formats_have_the_engines_id(terrains, tmp_path):
    for name, path in terrains.items():
        info = json.loads(footfall(["terrain", "info", path]).stdout)
        binary = Terrain.load(path)
        assert binary.id == info["id"] and len(binary) == info["points"]
        assert binary.to_binary() == path.read_bytes()
        assert [f32(v) for v in info["bounds"]["min"]] == list(binary.bounds()[0])
        assert [f32(v) for v in info["bounds"]["max"]] == list(binary.bounds()[1])
        if len(binary) > 20000:
            continue  # ASCII in Python costs about 10 us a sample: the small ones will do
        ascii_path = tmp_path / f"{name}.txt"
        footfall(["terrain", "convert", path, ascii_path])
        text = Terrain.load(ascii_path)
        assert text.id == info["id"]
        assert text.to_ascii() == ascii_path.read_text()
        mine = tmp_path / f"{name}-mine.ffb"
        text.save(mine)
        assert mine.read_bytes() == path.read_bytes()


def test_arrays_are_canonicalised_as_the_engine_canonicalises(tmp_path):
    rng = np.random.default_rng(3)
    points = rng.uniform(-50, 50, (500, 3))
    normals = rng.normal(size=(500, 3)) * rng.choice([1e-6, 1, 3, 1e120], (500, 1))
    points[0] = (-0.0, 0.0, -0.0)
    lines = "".join(" ".join(repr(float(v)) for v in list(p) + list(n)) + "\n"
                    for p, n in zip(points, normals))
    (tmp_path / "t.txt").write_text(lines)
    info = json.loads(footfall(["terrain", "info", tmp_path / "t.txt"]).stdout)
    terrain = Terrain.from_arrays(points, normals)
    assert terrain.id == info["id"]
    assert terrain.points.dtype == np.float32 and not terrain.points.flags.writeable
    assert np.allclose(np.linalg.norm(terrain.normals, axis=1), 1, atol=1e-6)
    assert Terrain.from_arrays(points.tolist(), [tuple(n) for n in normals]).id == terrain.id
    assert terrain.point(0) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("points,normals,words", [
    ([(0, 0, 0)], [(0, 0, 0)], "arrays: sample 0: normal (0 0 0) has zero length"),
    ([(0, 0, 0), (float("nan"), 0, 0)], [(0, 1, 0)] * 2, "arrays: sample 1: x is not finite"),
    ([(0, 2e9, 0)], [(0, 1, 0)], "arrays: sample 0: y 2e+09 is beyond the coordinate limit"),
    ([(0, 0, 0)], [(0, 1, 0), (0, 1, 0)], "arrays: 1 points but 2 normals"),
    ([], [], "arrays: the terrain has no samples"),
    ([(0, 0)], [(0, 1)], "arrays: points must have the shape (N, 3)"),
])
def test_bad_arrays_name_the_sample(points, normals, words):
    with pytest.raises(FootfallError) as e:
        Terrain.from_arrays(points, normals)
    assert e.value.code == "bad_input" and e.value.message.startswith(words)


def fftb(records, count=None, version=1, flags=0, tail=b"", checksum=True):
    body = b"FFTB" + struct.pack("<HHQ", version, flags,
                                 len(records) if count is None else count)
    body += b"".join(struct.pack("<6f", *r) for r in records)
    return body + (hashlib.blake2b(body, digest_size=32).digest() if checksum else b"\0" * 32) \
        + tail


UP = (0, 0, 0, 0, 1, 0)
BAD_TERRAINS = {
    "empty": b"", "comments": b"# a\n\n  # b\n", "five": b"1 2 3 4 5\n",
    "seven": b"1 2 3 4 5 6 7\n", "word": b"1 2 x 0 1 0\n", "comma": b"1,5 2 3 0 1 0\n",
    "nan": b"nan 0 0 0 1 0\n", "inf_normal": b"0 0 0 0 inf 0\n", "far": b"2e9 0 0 0 1 0\n",
    "zero_normal": b"0 0 0 0 0 0\n", "bare_hex": b"0x 0 0 0 1 0\n", "cr_inside": b"1 0\r2 0 1 0\n",
    "long_line": b"1 0 0 0 1 0" + b" " * 1020 + b"\n", "underscore": b"1_0 0 0 0 1 0\n",
    "long_token": b"1" + b"0" * 70 + b" 0 0 0 1 0\n", "nul": b"1\x00 0 0 0 1 0\n",
    "nbsp": b"\xc2\xa01 0 0 0 1 0\n", "exponent": b"1e 0 0 0 1 0\n",
    "line_3": b"1 0 0 0 1 0\n\n1 0 0 0 0 0\n", "tiny_normal": b"0 0 0 1e-13 0 0\n",
    "-inf": b"-Infinity 0 0 0 1 0\n", "nan_chars": b"nan(x1) 0 0 0 1 0\n",
    "b_header": b"FFTB\x01\x00", "b_version": fftb([UP], version=2),
    "b_flags": fftb([UP], flags=5), "b_none": fftb([], count=0), "b_count": fftb([UP], count=2),
    "b_short": fftb([UP])[:-1], "b_nan": fftb([UP, (float("nan"), 0, 0, 0, 1, 0)]),
    "b_checksum": fftb([UP], checksum=False), "b_tail": fftb([UP], tail=b"x"),
    "b_zero_normal": fftb([(0, 0, 0, 0, 0, 0)]), "b_huge": fftb([UP], count=10 ** 12),
}
GOOD_TERRAINS = {
    "bom_crlf": b"\xef\xbb\xbf# Maya\r\n\r\n1 0 2  0 1 0   # first\r\n\t3 0 4\t0 1 0\r\n",
    "hex": b"0x1p3 0 0x.8 0 1 0\n", "plain_forms": b"+.5 -0 1. 0 2 0\n1E2 .5 -3e-2 0 0 1",
    "huge_normal": b"0 0 0 1e200 1e200 0\n", "line_1024": b"1 0 0 0 1 0" + b" " * 1013 + b"\n",
    "b_unnormalised": fftb([(0, 0, 0, 0, 2, 0)]),
    "cr_token": b"0 0 \r2 0 1 0\n",  # strtod skips the CR before the 2
}


def test_terrain_files_read_as_the_engine_reads_them(tmp_path):
    files = {**BAD_TERRAINS, **GOOD_TERRAINS}
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    results = parallel(lambda name: footfall(["terrain", "info", tmp_path / name], check=False),
                       list(files))
    for name, result in zip(files, results):
        path = tmp_path / name
        if result.returncode == 0:
            assert Terrain.load(path).id == json.loads(result.stdout)["id"], name
            assert name in GOOD_TERRAINS
        else:
            assert name in BAD_TERRAINS
            with pytest.raises(FootfallError) as e:
                Terrain.load(path)
            assert e.value.code == "bad_input"
            assert result.stderr.decode() == f"footfall: {e.value.message}\n", name


def test_terrain_files_that_do_not_open(tmp_path):
    with pytest.raises(FootfallError) as e:
        Terrain.load(tmp_path / "nosuch.ffb")
    assert e.value.code == "io_error" and e.value.message.endswith("No such file or directory")
    with pytest.raises(FootfallError, match="is a directory") as e:
        Terrain.load(tmp_path)
    assert e.value.code == "io_error"
    with pytest.raises(FootfallError, match="3 samples exceed the limit of 2"):
        Terrain.from_bytes(fftb([UP, UP, UP]), max_points=2)
    with pytest.raises(FootfallError, match=r"x:2: more than 1 samples \(the terrain limit\)"):
        Terrain.from_bytes(b"0 0 0 0 1 0\n1 1 1 0 1 0\n", name="x", max_points=1)
