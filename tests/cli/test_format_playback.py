"""A natural walk plays back as the engine made it, in every format the
command writes for a DCC or a pipeline: the walk JSON (linear, as it says),
CSV, MEL and Maya .anim (their curves decoded and evaluated by Maya's
tangent rules: tests/cli/maya_curves.py, which also insists every tangent
is linear). Issue 13, point 3's last sentence.

The engine's path is the same walk made with `--key-tolerance 0`: every
frame a key (the clearance search does not depend on the tolerance, so it
is the very path the default keys approximate). At every frame of the walk,
each foot and the body as the format plays it must be within 2 mm and 0.5
degrees of that path; so must every upper-body node (each template declares
some). USD (our reader and TinyUSDZ) and glTF (Blender)
have the same check in tests/export/test_natural_playback.py.
"""

import json
import math
import sys

import numpy as np
import pytest

import maya_curves
from cli_helpers import REPO, run_ok
from maya_curves import NotLinear, anim_curves, csv_curves, json_curves, mel_curves, pose

sys.path.insert(0, str(REPO / "tests" / "lib"))
import walkfigures as wf  # noqa: E402

POSITION = 0.002  # metres
DEGREES = 0.5

# A biped over hills turning, slowly (30 frames a step: the reducer keeps
# fewer keys than frames, so playback between keys is what is checked), a
# hexapod at 30 fps with 11 frames a step (keys between frames), a spider
# round a sphere (its feet turn all the way).
WALKS = {
    "biped": (("hills", 16, 0.05), ["--rig", "biped", "--steps", 8, "--turn", 5,
                                    "--frames-per-step", 30, "--at", "0,1,-4"]),
    "hexapod": (("hills", 16, 0.05), ["--rig", "hexapod", "--steps", 6, "--turn", -6,
                                      "--fps", 30, "--frames-per-step", 11]),
    "spider": (("sphere", 2, 0.02), ["--rig", "spider", "--steps", 24, "--at", "0,1.06,0"]),
}
DECODERS = {"json": json_curves, "csv": csv_curves, "mel": mel_curves, "anim": anim_curves}


@pytest.fixture(scope="module")
def walks(terrain):
    """{name: (walk JSON, the engine's path JSON, {format: text})}."""
    made = {}
    for name, ((kind, size, separation), options) in WALKS.items():
        path = terrain(kind, size, separation)
        args = ["walk", "--terrain", path, *options]
        texts = {fmt: run_ok(args + ["--format", fmt]) for fmt in DECODERS}
        made[name] = (json.loads(texts["json"]), json.loads(run_ok(args + ["--key-tolerance", 0])),
                      texts)
    return made


def played(track):
    """A JSON track's keys as walkfigures plays them: (frames, positions,
    rotations)."""
    keys = track["keys"]
    return (np.array([k["frame"] for k in keys], dtype=float),
            np.array([k["pos"] for k in keys], dtype=float),
            np.array([k["rot"] for k in keys], dtype=float))


def frames_of(walk):
    """Every whole frame of the walk, and its last frame."""
    first, last = walk["start_frame"], walk["end_frame"]
    frames = [first + i for i in range(int(math.floor(last - first)) + 1)]
    return frames + ([last] if frames[-1] != last else [])


def tracks_of(walk):
    """Every track of a walk: the feet, the body, the upper body's nodes
    (every template declares some)."""
    return walk["feet"] + [walk["body"]] + walk.get("nodes", [])


def worst_miss(curves, engine):
    """The largest position and rotation difference, over every node and
    every frame, between the curves as played and the engine's path; with
    where each was."""
    worst = {"position": (0.0, None), "degrees": (0.0, None)}
    for track in tracks_of(engine):
        keys = played(track)
        for frame in frames_of(engine):
            pos, rot = pose(curves, track["name"], frame)
            want_pos, want_rot = wf.play(keys, frame)
            miss = math.dist(pos, want_pos)
            if miss > worst["position"][0]:
                worst["position"] = (miss, (track["name"], frame))
            turn = wf.angle_between(wf.euler_matrix(rot), want_rot)
            if turn > worst["degrees"][0]:
                worst["degrees"] = (turn, (track["name"], frame))
    return worst


@pytest.mark.parametrize("fmt", list(DECODERS))
@pytest.mark.parametrize("name", list(WALKS))
def test_each_format_plays_the_engines_path(walks, name, fmt):
    walk, engine, texts = walks[name]
    assert walk["style"] == "natural" and walk["steps_done"] > 3, walk["warnings"]
    curves = DECODERS[fmt](texts[fmt])
    # the feet, the body and the template's upper body (a knee a foot)
    nodes = [track["name"] for track in tracks_of(walk)]
    assert len(walk["nodes"]) > len(walk["feet"])
    assert [n["name"] for n in engine["nodes"]] == [n["name"] for n in walk["nodes"]]
    assert {node for node, _ in curves} == set(nodes)
    # every key of the JSON, no more: the format carries the walk's keys
    for track in tracks_of(walk):
        times = sorted({float(k["frame"]) for k in track["keys"]})
        for channel in maya_curves.CHANNELS:
            assert curves[(track["name"], channel)].times == times, (track["name"], channel)
    worst = worst_miss(curves, engine)
    assert worst["position"][0] <= POSITION, f"{fmt}: off the engine's path by {worst['position']}"
    assert worst["degrees"][0] <= DEGREES, \
        f"{fmt}: turned off the engine's path by {worst['degrees']}"


@pytest.mark.parametrize("fmt", ["mel", "anim"])
def test_maya_gets_linear_tangents_on_every_key(walks, fmt):
    for name, (walk, _, texts) in walks.items():
        curves = DECODERS[fmt](texts[fmt])
        assert {t for curve in curves.values() for t in curve.tangent_types()} == {"linear"}, name
    assert "keyTangent" not in walks["biped"][2]["mel"]


def test_the_default_keys_are_fewer_than_the_path(walks):
    walk, engine, _ = walks["biped"]
    keys = sum(len(foot["keys"]) for foot in walk["feet"])
    assert keys < 0.9 * sum(len(foot["keys"]) for foot in engine["feet"])


def test_the_checks_can_fail(walks, terrain):
    """A thesis walk's spline MEL is not evaluated as if it were linear; a
    natural walk's MEL with one key moved 5 mm is off the path."""
    hills = terrain("hills", 16, 0.05)
    thesis = run_ok(["walk", "--terrain", hills, "--rig", "biped", "--steps", 4,
                     "--style", "thesis", "--format", "mel"])
    curves = mel_curves(thesis)
    with pytest.raises(NotLinear, match="spline"):
        pose(curves, "L_foot", 4.5)
    walk, engine, texts = walks["biped"]
    key = walk["feet"][0]["keys"][5]
    line = next(line for line in texts["mel"].splitlines()
                if f'-time {key["frame"]:g} -attribute "translateY"' in line
                and line.endswith('"L_foot";'))
    value = line.split(" -value ")[1].split(" ")[0]
    spoilt = texts["mel"].replace(line, line.replace(f" -value {value} ",
                                                     f" -value {float(value) + 0.005!r} "))
    worst = worst_miss(mel_curves(spoilt), engine)
    assert worst["position"][0] > POSITION and worst["position"][1][0] == "L_foot"
