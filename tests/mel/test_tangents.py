"""The tangents a walk's MEL sets, as the stand-in takes, records and plays
them.

A natural walk's MEL (footfall walk --format mel) keys every key with
linear tangents, in and out, and sets no others: its keys are what linear
playback needs to follow the engine's path within the walk's key_tolerance,
so Maya, playing them as lines, plays that path. Maya takes a flag by its
long or its short name (`-inTangentType linear` or `-itt linear`): so does
the stand-in, and so does melcheck. A thesis walk's MEL (the golden files)
keys spline tangents with linear planted holds; test_golden_walks.py has it.
"""

import json
import re

import numpy as np
import pytest

import melcheck
from conftest import run
from walkfigures import angle_between, euler_matrix, play

CHANNELS = ("translateX", "translateY", "translateZ", "rotateX", "rotateY", "rotateZ")
TEMPLATES = {"biped": "hills", "quadruped": "hills", "hexapod": "fine", "spider": "fine"}


def test_the_stand_in_takes_tangent_flags_by_either_name(tool):
    """setKeyframe and keyTangent with the long flags and the short ones
    record the same keys and tangents; melcheck passes both."""
    maya = tool.maya
    maya.units["linear"] = "m"
    for name in ("long", "short"):
        maya.add_node(name)
    both = ('setKeyframe -time 1 -attribute "translateX" -value 0 -inTangentType linear '
            '-outTangentType linear "long";\n'
            'setKeyframe -time 11 -attribute "translateX" -value 1 -inTangentType spline '
            '-outTangentType spline "long";\n'
            'keyTangent -edit -time 11 -attribute "translateX" -lock false '
            '-inTangentType linear "long";\n'
            'setKeyframe -t 1 -at "translateX" -v 0 -itt linear -ott linear "short";\n'
            'setKeyframe -t 11 -at "translateX" -v 1 -itt spline -ott spline "short";\n'
            'keyTangent -e -t 11 -at "translateX" -lock false -itt linear "short";\n')
    assert melcheck.check_source(both) == []
    tool.it.run_source(both)
    for name in ("long", "short"):
        assert maya.keys[(name, "translateX")] == {1.0: 0.0, 11.0: 1.0}
        assert maya.tangents[(name, "translateX", 1.0)] == {"in": "linear", "out": "linear",
                                                            "lock": True}
        assert maya.tangents[(name, "translateX", 11.0)] == {"in": "linear", "out": "spline",
                                                             "lock": False}
        # linear on both facing sides: a line, held past the last key
        assert maya.played(name, "translateX", [0, 1, 6, 11, 12]) == \
            pytest.approx([0, 0, 0.5, 1, 1])


def test_the_stand_in_plays_only_lines_and_wants_tangents_said(tool):
    maya = tool.maya
    maya.add_node("n")
    tool.it.run_source('setKeyframe -t 1 -at "translateY" -v 0 -itt spline -ott spline "n";\n'
                       'setKeyframe -t 5 -at "translateY" -v 1 -itt linear -ott linear "n";\n')
    with pytest.raises(ValueError, match="not linear"):
        maya.played("n", "translateY", [3])
    with pytest.raises(Exception, match="give -inTangentType and -outTangentType"):
        tool.it.run_source('setKeyframe -t 1 -at "translateZ" -v 0 "n";\n')


def walk_files(footfall, terrain, kind, stem, *options):
    """(MEL text, walk JSON) of one walk of a template, written to
    stem.mel and stem.json."""
    mel, out = stem.with_suffix(".mel"), stem.with_suffix(".json")
    args = ["walk", "--terrain", terrain, "--rig", kind, "--steps", 6, *options]
    run(footfall, *args, "--format", "mel", "-o", mel)
    run(footfall, *args, "--format", "json", "-o", out)
    return mel.read_text(), json.loads(out.read_text())


def tracks(walk):
    """Every track of a walk JSON: the feet, the body, the upper body's nodes
    (a template may declare them)."""
    return walk["feet"] + [walk["body"]] + walk.get("nodes", [])


def source_walk(tool, mel, walk):
    """The walk's nodes made in the stand-in and its MEL sourced."""
    for track in tracks(walk):
        tool.maya.add_node(track["name"])
    tool.it.run_source(mel)


def assert_plays(maya, walk, reference):
    """Every node's curves, played at every frame of the walk, within 2 mm
    and 0.5 degrees of `reference` (a walk JSON) played linearly: the
    position, the rotation between, and each Euler angle."""
    frames = np.arange(walk["start_frame"], walk["end_frame"] + 1)
    assert [t["name"] for t in tracks(walk)] == [t["name"] for t in tracks(reference)]
    for track, other in zip(tracks(walk), tracks(reference)):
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


@pytest.mark.parametrize("kind", sorted(TEMPLATES))
def test_a_natural_walks_mel_keys_linear_and_plays_the_engines_path(kind, tool, footfall,
                                                                    terrains, tmp_path):
    """Every template's natural walk MEL: each key linear in and out, no
    keyTangent; sourced into the stand-in, its curves played at every frame
    are within 2 mm and 0.5 degrees of its walk JSON played linearly and of
    the engine's own path (the walk with --key-tolerance 0)."""
    terrain = terrains[TEMPLATES[kind]]
    mel, walk = walk_files(footfall, terrain, kind, tmp_path / kind)
    _mel, path = walk_files(footfall, terrain, kind, tmp_path / "every_frame", "--key-tolerance",
                            0)
    assert walk["style"] == "natural" and path["key_tolerance"] == 0
    keyed = re.findall(r"^\s*setKeyframe .*-inTangentType (\w+) -outTangentType (\w+) ", mel,
                       re.MULTILINE)
    assert keyed and set(keyed) == {("linear", "linear")}
    assert "keyTangent" not in mel
    source_walk(tool, mel, walk)
    assert tool.maya.key_count() == 6 * sum(len(t["keys"]) for t in tracks(walk))
    assert {(t["in"], t["out"]) for t in tool.maya.tangents.values()} == {("linear", "linear")}
    assert_plays(tool.maya, walk, walk)
    assert_plays(tool.maya, walk, path)


def test_a_natural_walk_with_short_tangent_flags_keys_the_same(tool, footfall, terrains,
                                                               tmp_path):
    """The natural biped's MEL with -itt/-ott for -inTangentType and
    -outTangentType (Maya's short names) keys the same curves."""
    mel, walk = walk_files(footfall, terrains["hills"], "biped", tmp_path / "biped")
    short = mel.replace("-inTangentType ", "-itt ").replace("-outTangentType ", "-ott ")
    assert short != mel and melcheck.check_source(short) == []
    source_walk(tool, mel, walk)
    keys, tangents = dict(tool.maya.keys), dict(tool.maya.tangents)
    tool.maya.keys.clear()
    tool.maya.tangents.clear()
    tool.it.run_source(short)
    assert tool.maya.keys == keys and tool.maya.tangents == tangents
