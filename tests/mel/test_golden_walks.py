"""The walks the Maya tool asks for, end to end, against golden files.

Each case builds a character in the stand-in Maya scene (namespaced IK
handles, 2, 4 or 6 feet, facing +X or +Z, scene units of cm or m), fills in
Character Setup and presses Set Up Character (the rig file is the MEL's
own), then fills in the Walk panel and presses Walk: the tool runs the real
footfall command, and sources the MEL it wrote into the stand-in scene.

Checked: the rig file and the walk MEL against tests/data/golden/mel/
(regenerate with FF_REGEN=1, then read the diff), the walk MEL with
melcheck, and the keys that landed on the stand-in's nodes against the
walk's JSON (the same command with --format json): every key of every
channel of every node, in metres and degrees, whatever the scene's unit,
and linear tangents on both sides of every planted hold. The farm run of
the same walk gives the same bytes.

The golden walks are thesis walks (the Walk panel's Style set to thesis):
their MEL is the 2005 tool's three keys a swing with spline tangents, byte
for byte what it was before the natural style became the default, so the
goldens keep guarding the thesis walk and the writer's spline form. The
natural walk (the default, many keys with linear tangents) of the same
characters is checked against its JSON and against the engine's own path,
played at every frame, instead of against a golden file.
"""

import json
import subprocess

import numpy as np
import pytest

import melcheck
from conftest import REGENERATE, REPO, compare_golden
from walkfigures import angle_between, euler_matrix, play

#: The Style the golden walks ask for (see above).
GOLDEN_STYLE = "thesis"
CHANNELS = ("translateX", "translateY", "translateZ", "rotateX", "rotateY", "rotateZ")

# Rows of a world matrix: the body's X, Y and Z axes, then its position.
FACING_PLUS_X = [0, 0, -1, 0, 0, 1, 0, 0, 1, 0, 0, 0]
FACING_PLUS_Z = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]

CASES = {
    "biped_x": dict(
        units="cm", body=("hero:hips_ctrl", (0, 95, 0)), matrix=FACING_PLUS_X,
        feet=[("hero:L_leg_ik", (0, 4, -10)), ("hero:R_leg_ik", (0, 4, 10))],
        groups="L R", gait="", step=(80, 12), mode="upright", terrain="hills",
        steps=6, frames=12, start=1, turn=0),
    "quadruped_z": dict(
        units="cm", body=("dog01:hips_ctrl", (0, 55, 0)), matrix=FACING_PLUS_Z,
        feet=[("dog01:LH_ik", (15, 3, -35)), ("dog01:LF_ik", (15, 3, 35)),
              ("dog01:RH_ik", (-15, 3, -35)), ("dog01:RF_ik", (-15, 3, 35))],
        groups="LH LF RH RF", gait="", step=(50, 8), mode="aligned", terrain="hills",
        steps=8, frames=10, start=101, turn=0),
    "hexapod_x": dict(
        units="m", body=("bug:body", (0.2, 0.08, 0.1)), matrix=FACING_PLUS_X,
        feet=[("bug:L1_ik", (0.3, 0.01, -0.05)), ("bug:R1_ik", (0.3, 0.01, 0.25)),
              ("bug:L2_ik", (0.2, 0.01, -0.05)), ("bug:R2_ik", (0.2, 0.01, 0.25)),
              ("bug:L3_ik", (0.1, 0.01, -0.05)), ("bug:R3_ik", (0.1, 0.01, 0.25))],
        groups="A B B A A B", gait="B A", step=(0.1, 0.03), mode="aligned", terrain="fine",
        steps=6, frames=8, start=1, turn=0),
    "biped_turn": dict(
        units="cm", body=("hero:hips_ctrl", (0, 95, 0)), matrix=FACING_PLUS_Z,
        feet=[("hero:L_leg_ik", (10, 4, 0)), ("hero:R_leg_ik", (-10, 4, 0))],
        groups="L R", gait="", step=(70, 10), mode="upright", terrain="hills",
        steps=8, frames=12, start=1, turn=15),
}


#: Character Setup's upper-body boxes, by part.
UPPER_BOXES = {"pelvis": "footfallCharPelvisBox", "chest": "footfallCharChestBox",
               "head": "footfallCharHeadBox", "shoulders": "footfallCharShouldersBox",
               "tail": "footfallCharTailBox", "arms": "footfallCharArmsBox",
               "knees": "footfallCharKneesBox"}


def set_up_character(tool, case, rig_path, upper=()):
    """Build the case's character, fill in Character Setup (ticking the
    upper-body boxes of `upper`, parts of UPPER_BOXES, and unticking the
    others; None leaves them as Load Selection set them) and press Set Up
    Character; the rig file's text."""
    maya = tool.maya
    maya.units["linear"] = case["units"]
    name, position = case["body"]
    maya.add_node(name, "transform", position, matrix=case["matrix"] + [0, 0, 0, 1])
    for foot, position in case["feet"]:
        maya.add_node(foot, "ikHandle", position)
    tool.open_window()
    maya.selection = [f for f, _ in case["feet"]] + [name]
    tool.call("footfallCharacterLoadSelection")
    tool.field("footfallCharGroupsField", "text", case["groups"])
    tool.field("footfallCharGaitField", "text", case["gait"])
    tool.field("footfallCharStepField", "value1", case["step"][0])
    tool.field("footfallCharStepField", "value2", case["step"][1])
    tool.field("footfallCharBodyModeMenu", "value", case["mode"])
    tool.field("footfallCharRigField", "text", str(rig_path))
    if upper is not None:
        for part, box in UPPER_BOXES.items():
            tool.field(box, "value1", int(part in upper))
    tool.call("footfallCharacterSetup")
    assert tool.dialogs() == []
    return rig_path.read_text()


def walk(tool, case, terrain, server=None, style=None):
    """Fill in the Walk panel and press Walk; style: the Style menu's item
    ("natural", "thesis"), or None to leave it at "from the rig"."""
    tool.field("footfallWalkTerrainField", "text", str(terrain))
    if style is not None:
        tool.field("footfallWalkStyleMenu", "value", style)
    tool.field("footfallWalkStepsField", "value1", case["steps"])
    tool.field("footfallWalkStepsField", "value2", case["frames"])
    tool.field("footfallWalkStartField", "value1", case["start"])
    tool.field("footfallWalkTurnField", "value1", case["turn"])
    if server:
        tool.field("footfallWalkModeRadio", "select", 2)
        tool.field("footfallWalkEndpointField", "text", server)
    tool.call("footfallWalk")
    assert tool.dialogs() == [], tool.dialogs()
    script = tool.last_walk_script()
    assert script and script.is_file()
    return script


def walk_json(tool, footfall, *options):
    """The walk of the last Walk press, as JSON: the same command line with
    --format json (and `options`, more of footfall walk's)."""
    argv = tool.footfall_argv("walk")
    argv[argv.index("--format") + 1] = "json"
    del argv[argv.index("-o"):argv.index("-o") + 2]
    argv = [a for a in argv]
    if "--server" in argv:
        del argv[argv.index("--server"):argv.index("--server") + 6]
    argv += [str(o) for o in options]
    result = subprocess.run([str(footfall)] + argv[1:], capture_output=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def assert_keys_match(maya, walk):
    """Every key of every track of the walk (feet, body, and the upper
    body's nodes when it has them) is on the stand-in's node, and no other
    key is; planted holds are linear."""
    channels = CHANNELS
    tracks = walk["feet"] + [walk["body"]] + walk.get("nodes", [])
    expected_count = 0
    for track in tracks:
        keys = track["keys"]
        for c, channel in enumerate(channels):
            curve = maya.keys.get((track["name"], channel), {})
            assert sorted(curve) == [float(k["frame"]) for k in keys], (track["name"], channel)
            for key in keys:
                value = (key["pos"] + key["rot"])[c]
                assert curve[float(key["frame"])] == pytest.approx(value, abs=1e-9), \
                    (track["name"], channel, key["frame"])
            expected_count += len(keys)
        # a planted hold stays flat: linear on its facing sides
        for before, after in zip(keys, keys[1:]):
            if before["pos"] == after["pos"] and before["rot"] == after["rot"]:
                for channel in channels:
                    assert maya.tangents[(track["name"], channel,
                                          float(before["frame"]))]["out"] == "linear"
                    assert maya.tangents[(track["name"], channel,
                                          float(after["frame"]))]["in"] == "linear"
    assert maya.key_count() == expected_count


@pytest.mark.parametrize("name", sorted(CASES))
def test_walk_of_a_character_set_up_in_maya(name, tool, terrains, footfall, tmp_path):
    case = CASES[name]
    rig = set_up_character(tool, case, tmp_path / "rigs" / f"{name}.json")
    compare_golden(f"{name}.rig.json", rig)
    script = walk(tool, case, terrains[case["terrain"]], style=GOLDEN_STYLE)
    assert tool.footfall_argv("walk")[-2:] == ["--style", GOLDEN_STYLE]
    text = script.read_text()
    compare_golden(f"{name}.mel", text)
    assert melcheck.check([str(script)]) == []
    walked = walk_json(tool, footfall)
    assert "style" not in walked  # a thesis walk's JSON, as before styles
    assert walked["steps_done"] == case["steps"], walked["warnings"]
    assert_keys_match(tool.maya, walked)
    assert tool.it.warnings == []       # nodes in rotate order xyz, a 24 fps scene
    # units are the scene's again, and the walk is one undo step
    assert tool.maya.units["linear"] == case["units"]
    keys = tool.maya.key_count()
    tool.call("undo")
    assert tool.maya.key_count() == 0 and keys > 0


def assert_plays(maya, walk, reference):
    """The stand-in's curves of every node of `walk` (its JSON), played as
    Maya plays linear tangents at every frame of the walk, within 2 mm and
    0.5 degrees of `reference` (a walk JSON with the same tracks) played
    linearly: the position, the rotation between, and each Euler angle."""
    frames = np.arange(walk["start_frame"], walk["end_frame"] + 1)
    mine = walk["feet"] + [walk["body"]] + walk.get("nodes", [])
    theirs = reference["feet"] + [reference["body"]] + reference.get("nodes", [])
    assert [t["name"] for t in mine] == [t["name"] for t in theirs]
    for track, other in zip(mine, theirs):
        got = np.array([maya.played(track["name"], c, frames) for c in CHANNELS]).T
        keys = other["keys"]
        played = (np.array([k["frame"] for k in keys], dtype=float),
                  np.array([k["pos"] for k in keys], dtype=float),
                  np.array([k["rot"] for k in keys], dtype=float))
        for frame, value in zip(frames, got):
            pos, rot = play(played, frame)
            moved = float(np.linalg.norm(value[:3] - pos))
            turned = angle_between(euler_matrix(value[3:]), rot)
            assert moved <= 0.002 and turned <= 0.5, (track["name"], frame, moved, turned)
        for c in range(3):
            want = np.interp(frames, played[0], played[2][:, c])
            assert np.max(np.abs(got[:, 3 + c] - want)) <= 0.5, (track["name"], CHANNELS[3 + c])


@pytest.mark.parametrize("name", ["biped_x", "hexapod_x"])
def test_a_natural_walk_is_keyed_linear_and_plays_the_engines_path(name, tool, terrains,
                                                                   footfall, tmp_path):
    """The golden characters' natural walk (Style left at "from the rig": the
    rig Character Setup writes has no style, so natural): many keys, every
    one linear in and out, no keyTangent; the keys the walk's; played at
    every frame, within 2 mm and 0.5 degrees of its JSON and of the
    engine's own path (the same walk with --key-tolerance 0); one undo
    step, in a cm scene as in a m one."""
    case = CASES[name]
    set_up_character(tool, case, tmp_path / f"{name}.json")
    script = walk(tool, case, terrains[case["terrain"]])
    assert "--style" not in tool.footfall_argv("walk")
    text = script.read_text()
    assert melcheck.check([str(script)]) == []
    assert "keyTangent" not in text and "-inTangentType linear -outTangentType linear" in text
    walked = walk_json(tool, footfall)
    assert (walked["style"], walked["interpolation"]) == ("natural", "linear")
    assert walked["steps_done"] == case["steps"], walked["warnings"]
    assert len(walked["feet"][0]["keys"]) > 3 * case["steps"]      # the swings sampled
    assert_keys_match(tool.maya, walked)
    assert {(t["in"], t["out"]) for t in tool.maya.tangents.values()} == {("linear", "linear")}
    path = walk_json(tool, footfall, "--key-tolerance", 0)
    assert path["key_tolerance"] == 0 and path["end_frame"] == walked["end_frame"]
    assert_plays(tool.maya, walked, walked)
    assert_plays(tool.maya, walked, path)
    assert tool.maya.units["linear"] == case["units"]
    keys = tool.maya.key_count()
    tool.call("undo")
    assert tool.maya.key_count() == 0 and keys > 0


def test_the_farm_walks_the_same_natural_walk(tool, terrains, farm, tmp_path):
    """A natural walk (no golden: the embedded walk is the reference) is the
    same bytes on the farm."""
    case = CASES["biped_x"]
    set_up_character(tool, case, tmp_path / "biped_x.json")
    embedded = walk(tool, case, terrains["hills"]).read_text()
    assert "-inTangentType linear" in embedded
    farmed = walk(tool, case, terrains["hills"], server=farm.endpoint).read_text()
    assert farmed == embedded


def test_the_walk_faces_where_the_body_faces(tool, terrains, tmp_path):
    """Facing +X, the biped walks along +X (the thesis required +Z)."""
    case = CASES["biped_x"]
    set_up_character(tool, case, tmp_path / "r.json")
    walk(tool, case, terrains["hills"])
    body = tool.maya.keys[("hero:hips_ctrl", "translateX")]
    first, last = body[min(body)], body[max(body)]
    sideways = tool.maya.keys[("hero:hips_ctrl", "translateZ")]
    # (its first step from standing and its closing step are half ones: 1.9 m)
    assert last - first > 1.7
    assert abs(sideways[max(sideways)] - sideways[min(sideways)]) < 0.3


def test_the_farm_walks_the_same_bytes(tool, terrains, farm, tmp_path):
    """The golden thesis walk on the farm, asked for by the rig file this
    time ("style": "thesis", the Style menu left at "from the rig"): the
    worker reads the style from the rig it is sent."""
    case = CASES["biped_x"]
    rig_path = tmp_path / "rigs" / "biped_x.json"
    set_up_character(tool, case, rig_path)
    rig = json.loads(rig_path.read_text())
    rig_path.write_text(json.dumps(dict(rig, style=GOLDEN_STYLE), indent=2))
    script = walk(tool, case, terrains["hills"], server=farm.endpoint)
    assert "--style" not in tool.footfall_argv("walk")
    command = next(c for c in reversed(tool.footfall_lines()) if "'walk'" in c)
    assert f"'--server' '{farm.endpoint}' '--timeout' '10' '--retries' '2'" in command
    compare_golden("biped_x.mel", script.read_text())


def test_the_docs_picture_is_the_tutorials_walk(tool, terrains, footfall, tmp_path):
    """docs/clients/maya-mel.md's picture is the walk its tutorial makes:
    the biped of biped_x, 12 steps turning 10 degrees a step, drawn by the
    same command line with --format svg (FF_REGEN=1 redraws it)."""
    case = dict(CASES["biped_x"], steps=12, turn=10)
    set_up_character(tool, case, tmp_path / "hero.json")
    # The tutorial walks in the thesis style, as the page says (its natural
    # walk warns that two swings were held to the step height and a turn cut)
    walk(tool, case, terrains["hills"], style=GOLDEN_STYLE)
    argv = tool.footfall_argv("walk")
    assert argv[argv.index("--turn") + 1] == "10" and argv[argv.index("--steps") + 1] == "12"
    argv[argv.index("--format") + 1] = "svg"
    argv[argv.index("-o") + 1] = str(tmp_path / "walk.svg")
    result = subprocess.run([str(footfall)] + argv[1:], capture_output=True, timeout=120)
    assert result.returncode == 0, result.stderr
    picture = REPO / "docs" / "images" / "mel-walk.svg"
    drawn = (tmp_path / "walk.svg").read_text()
    if REGENERATE:
        picture.write_text(drawn)
    assert picture.read_text() == drawn, "docs/images/mel-walk.svg is not the tutorial's walk"
