"""footfall.maya against a recording stand-in for maya.cmds: the keys and
tangents it sets are the walk's, and the same as the MEL output's (a
natural walk's linear, playing the engine's path; a thesis walk's spline
with flat holds); a problem with the scene keys nothing and names it; the
units are restored whatever happens."""

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from fake_cmds import CHANNELS, FakeCmds
from footfall import FootfallError, Walk
from footfall import maya
from footfall.number import f32

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "lib"))
from walkfigures import euler_matrix, angle_between, play  # noqa: E402

SET_KEY = re.compile(r'^\s*setKeyframe -time (\S+) -attribute "(\w+)" -value (\S+) '
                     r'-inTangentType (\w+) -outTangentType (\w+) "([^"]+)";$')
TANGENT = re.compile(r'^\s*keyTangent -edit -time (\S+) ((?:-attribute "\w+" )+)-lock false '
                     r'-(in|out)TangentType linear "([^"]+)";$')


def mel_keys(mel, namespace=""):
    """{(node, attribute): {time: (value, in, out)}} as the MEL script keys."""
    keys = {}
    prefix = f"{namespace}:" if namespace else ""
    for line in mel.splitlines():
        m = SET_KEY.match(line)
        if m:
            time, attribute, value, tin, tout, node = m.groups()
            # times at float32, the walk's: a natural walk keys 23.2 (0.2 of a slot)
            keys.setdefault((prefix + node, attribute), {})[f32(float(time))] = \
                [f32(float(value)), tin, tout]
            continue
        m = TANGENT.match(line)
        if m:
            time, attributes, side, node = m.groups()
            for attribute in re.findall(r'"(\w+)"', attributes):
                key = keys[(prefix + node, attribute)][f32(float(time))]
                key[1 if side == "in" else 2] = "linear"
    assert keys, "no setKeyframe line in the MEL"
    return {plug: {t: tuple(v) for t, v in times.items()} for plug, times in keys.items()}


def recorded_keys(cmds):
    """The keys the fake holds, values at float32 (the walk's precision: the
    MEL's decimals and the walk's floats are the same float32)."""
    return {plug: {t: (f32(k["value"]), k["in"], k["out"]) for t, k in times.items()}
            for plug, times in cmds.keys.items()}


def scene_for(walk, namespace="", linear="cm", angle="deg", time="film"):
    cmds = FakeCmds(linear=linear, angle=angle, time=time)
    prefix = f"{namespace}:" if namespace else ""
    for track in walk.tracks():
        cmds.add(prefix + track.name)
    return cmds


BIPED = ("biped", "--steps", 7, "--frames-per-step", 11, "--turn", 6, "--start-frame", 10)


@pytest.fixture
def biped(walk_pair):
    """A biped walk (natural, the default) with a turn, 11 frames a step."""
    text, mel = walk_pair(*BIPED)
    return Walk.from_json(text), mel


@pytest.fixture
def thesis_biped(walk_pair):
    """The same walk in the thesis style (lift, mid and land keys a swing,
    the mid keys on half frames): the spline keys with flat holds."""
    text, mel = walk_pair(*BIPED, "--style", "thesis")
    return Walk.from_json(text), mel


def curve_at(cmds, node, attribute, frames):
    """The stand-in's curve of one channel at `frames`, as Maya plays keys
    whose tangents are all linear: straight between keys, held past the
    ends. Asserts the tangents are linear (no other curve is played here)."""
    keys = cmds.keys[(node, attribute)]
    times = sorted(keys)
    for t in times:
        assert (keys[t]["in"], keys[t]["out"]) == ("linear", "linear"), (node, attribute, t)
        assert keys[t]["units"]["linear"] == "m" and keys[t]["units"]["angle"] == "deg"
    return np.interp(frames, times, [keys[t]["value"] for t in times])


def assert_plays_the_path(cmds, walk, path, frames):
    """Every node's recorded curves, at every frame, within 2 mm and 0.5
    degrees of `path` (a footfall.Walk with the same tracks) played
    linearly: the position, the rotation between, and each Euler angle."""
    for track, reference in zip(walk.tracks(), path.tracks()):
        played = np.stack([curve_at(cmds, track.name, a, frames) for a in CHANNELS], axis=1)
        for frame, got in zip(frames, played):
            pos, rot = play(reference, frame)
            moved = float(np.linalg.norm(got[:3] - pos))
            turned = angle_between(euler_matrix(got[3:]), rot)
            assert moved <= 0.002 and turned <= 0.5, (track.name, frame, moved, turned)
        keys = reference.keys
        for c in range(3):
            want = np.interp(frames, [k.frame for k in keys], [k.rot[c] for k in keys])
            assert np.max(np.abs(played[:, 3 + c] - want)) <= 0.5, (track.name, CHANNELS[3 + c])


def test_keys_and_tangents_are_the_walks_and_the_mels(thesis_biped):
    walk, mel = thesis_biped
    cmds = scene_for(walk)
    result = maya.apply_walk(walk, cmds)
    got = recorded_keys(cmds)
    assert got == mel_keys(mel)
    # and the walk's own keys, value for value
    for track in walk.tracks():
        for c, attribute in enumerate(CHANNELS):
            want = {k.frame: (tuple(k.pos) + tuple(k.rot))[c] for k in track.keys}
            assert {t: v[0] for t, v in got[(track.name, attribute)].items()} == want
            assert {t: k["value"] for t, k in cmds.keys[(track.name, attribute)].items()} == want
    assert result.keys == sum(len(t.keys) for t in walk.tracks())
    assert result.nodes == [t.name for t in walk.tracks()]
    assert any(t % 1 == 0.5 for t in got[("L_foot", "translateX")])  # mid keys on half frames
    holds = sum(1 for v in got[("L_foot", "translateX")].values() if v[2] == "linear")
    assert holds >= 3  # the planted holds' out sides are linear
    # every other side is spline, as before natural walks
    for track in walk.tracks():
        keys = track.keys
        for k, key in enumerate(keys):
            tangents = got[(track.name, "translateY")][key.frame][1:]
            held_in = k > 0 and keys[k - 1].pos == key.pos and keys[k - 1].rot == key.rot
            held_out = k + 1 < len(keys) and keys[k + 1].pos == key.pos \
                and keys[k + 1].rot == key.rot
            assert tangents == ("linear" if held_in else "spline",
                                "linear" if held_out else "spline"), (track.name, key.frame)


def test_a_natural_walk_is_keyed_linear_as_its_mel_keys_it(biped):
    """Every key of a natural walk linear in and out, set by setKeyframe
    itself (no keyTangent: its holds are linear with the rest), in one undo
    chunk; the keys are the walk's and the MEL's."""
    walk, mel = biped
    assert walk.style == "natural"
    cmds = scene_for(walk)
    result = maya.apply_walk(walk, cmds)
    got = recorded_keys(cmds)
    for track in walk.tracks():
        for c, attribute in enumerate(CHANNELS):
            want = {k.frame: ((tuple(k.pos) + tuple(k.rot))[c], "linear", "linear")
                    for k in track.keys}
            assert {t: (k["value"], k["in"], k["out"])
                    for t, k in cmds.keys[(track.name, attribute)].items()} == want
    assert all(c[2]["inTangentType"] == c[2]["outTangentType"] == "linear"
               for c in cmds.commands("setKeyframe"))
    assert cmds.commands("keyTangent") == []
    assert cmds.chunk_log == [("open", "Footfall walk"), ("close",)]
    assert result.keys == sum(len(t.keys) for t in walk.tracks())
    assert len(walk.foot("L_foot").keys) > 3 * 7  # many keys: the swings sampled
    assert got == mel_keys(mel)


def test_a_natural_walk_plays_the_engines_path_at_every_frame(biped, walk_pair):
    """The recorded keys played as Maya plays linear tangents, at every
    frame of the walk, against the walk JSON played linearly and against the
    engine's own path (the same walk keyed every frame, --key-tolerance 0):
    within 2 mm and 0.5 degrees."""
    walk, _mel = biped
    path = Walk.from_json(walk_pair(*BIPED, "--key-tolerance", 0)[0])
    assert path.key_tolerance == 0 and path.end_frame == walk.end_frame
    cmds = scene_for(walk, linear="ft", angle="rad")   # any units: keyed in m and deg
    maya.apply_walk(walk, cmds)
    frames = np.arange(walk.start_frame, walk.end_frame + 1)
    assert_plays_the_path(cmds, walk, walk, frames)
    assert_plays_the_path(cmds, walk, path, frames)


def test_quadruped_in_a_namespace_keys_what_the_mel_keys(walk_pair):
    text, mel = walk_pair("quadruped", "--steps", 9)
    walk = Walk.from_json(text)
    cmds = scene_for(walk, namespace="dog01")
    maya.apply_walk(walk, cmds, namespace="dog01:")
    assert recorded_keys(cmds) == mel_keys(mel, namespace="dog01")


@pytest.mark.parametrize("style", ["biped", "thesis_biped"])
def test_keys_go_in_metres_and_degrees_in_one_chunk_and_units_come_back(style, request):
    walk, _mel = request.getfixturevalue(style)
    cmds = scene_for(walk, linear="in", angle="rad")
    maya.apply_walk(walk, cmds)
    keyed = cmds.commands("setKeyframe") + cmds.commands("keyTangent")
    assert keyed and all(units["linear"] == "m" and units["angle"] == "deg"
                         for _c, _a, _k, units in keyed)
    assert cmds.units == {"linear": "in", "angle": "rad", "time": "film"}
    assert cmds.chunk_log == [("open", "Footfall walk"), ("close",)]
    names = [c[0] for c in cmds.calls]
    opened = max(i for i, c in enumerate(cmds.calls)
                 if c[0] == "undoInfo" and c[2]["openChunk"])
    closed = max(i for i, c in enumerate(cmds.calls)
                 if c[0] == "undoInfo" and c[2]["closeChunk"])
    first_key = names.index("setKeyframe")
    last_key = max(i for i, n in enumerate(names) if n in ("setKeyframe", "keyTangent"))
    assert opened < first_key and last_key < closed
    # every check (objExists, getAttr -lock) comes before the chunk
    assert max(i for i, n in enumerate(names) if n in ("objExists", "attributeQuery")) < opened


def test_a_missing_node_keys_nothing_and_is_named(biped):
    walk, _mel = biped
    cmds = scene_for(walk)
    del cmds.nodes["R_foot"]
    with pytest.raises(FootfallError) as caught:
        maya.apply_walk(walk, cmds)
    assert caught.value.code == "bad_input"
    assert "nothing was keyed" in caught.value.message
    assert "R_foot does not exist" in caught.value.message
    assert cmds.keys == {} and cmds.commands("setKeyframe") == []
    assert cmds.commands("undoInfo") == []
    assert cmds.units["linear"] == "cm"


def test_every_locked_missing_or_ambiguous_channel_is_named(biped):
    walk, _mel = biped
    cmds = scene_for(walk)
    cmds.nodes["L_foot"].locked.add("translateY")
    cmds.nodes["biped_body"].locked.add("rotateZ")
    del cmds.nodes["R_foot"].attributes["rotateX"]
    with pytest.raises(FootfallError) as caught:
        maya.apply_walk(walk, cmds)
    message = caught.value.message
    assert "L_foot.translateY is locked" in message
    assert "biped_body.rotateZ is locked" in message
    assert "R_foot.rotateX does not exist" in message
    assert cmds.keys == {}
    cmds = scene_for(walk)
    cmds.ambiguous.add("L_foot")
    with pytest.raises(FootfallError, match="L_foot names more than one node"):
        maya.apply_walk(walk, cmds)
    assert cmds.keys == {}


def test_a_maya_failure_part_way_is_undone_and_units_restored(biped):
    walk, _mel = biped
    cmds = scene_for(walk, linear="ft", angle="rad")
    cmds.fail_on = ("setKeyframe", 6 * len(walk.foot("L_foot").keys) + 3)  # R_foot's first key
    with pytest.raises(FootfallError) as caught:
        maya.apply_walk(walk, cmds)
    assert caught.value.code == "maya_error"
    assert "R_foot" in caught.value.message and "undone" in caught.value.message
    assert cmds.units == {"linear": "ft", "angle": "rad", "time": "film"}
    assert cmds.chunk_log == [("open", "Footfall walk"), ("close",)]
    assert cmds.commands("undo") and cmds.keys == {}  # no walk left half keyed


def test_units_are_restored_when_setting_them_fails(biped):
    walk, _mel = biped
    cmds = scene_for(walk, linear="mm")
    cmds.fail_on = ("currentUnit", 4)  # the 4th call: setting the angle unit to deg
    with pytest.raises(FootfallError):
        maya.apply_walk(walk, cmds)
    assert cmds.units["linear"] == "mm" and cmds.chunks == []


def test_scene_warnings_and_the_walks_warnings(walk_pair, hills):
    text, mel = walk_pair("biped", "--steps", 40, "--fps", 30)  # walks off the 12 m terrain
    walk = Walk.from_json(text)
    assert walk.warnings, "this walk should end at the terrain's edge with a warning"
    cmds = scene_for(walk, time="film")
    cmds.nodes["L_foot"].attributes["rotateOrder"] = 3
    result = maya.apply_walk(walk, cmds)
    assert any("L_foot has a rotate order other than xyz" in w for w in cmds.warnings)
    assert any("keyed at 30 fps (ntsc) but the scene's time unit is film" in w
               for w in cmds.warnings)
    assert cmds.warnings[-len(walk.warnings):] == walk.warnings
    assert result.warnings == cmds.warnings
    # the MEL warns the same way
    assert "(ntsc)" in mel and "rotate order other than xyz" in mel


def test_nodes_mapping_renames(biped):
    walk, _mel = biped
    cmds = FakeCmds()
    for name in ("hero:footL_ik", "hero:footR_ik", "hero:hips_ctrl"):
        cmds.add(name)
    maya.apply_walk(walk, cmds, nodes={"L_foot": "hero:footL_ik", "R_foot": "hero:footR_ik",
                                       "biped_body": "hero:hips_ctrl"})
    assert {node for node, _a in cmds.keys} == {"hero:footL_ik", "hero:footR_ik",
                                                "hero:hips_ctrl"}


def test_snap_sets_the_first_pose_without_keys(walk_pair):
    text, _mel = walk_pair("biped", "--steps", 0)
    walk = Walk.from_json(text)
    cmds = scene_for(walk, linear="cm")
    maya.snap_to_terrain(walk, cmds)
    assert cmds.keys == {}
    key = walk.foot("L_foot").keys[0]
    attributes = cmds.nodes["L_foot"].attributes
    assert attributes["translateY"] == pytest.approx(key.pos[1] * 100)  # stored in cm
    assert attributes["rotateX"] == pytest.approx(key.rot[0])
    assert cmds.units["linear"] == "cm"


def test_rig_from_scene_reads_world_pivots_in_metres():
    cmds = FakeCmds(linear="cm")
    cmds.add("char:L_ik", translate=(0.12, 0.0, 0.05))
    cmds.add("char:R_ik", translate=(-0.12, 0.0, 0.05))
    # the body turned 90 degrees about Y: its +Z faces world +X
    cmds.add("char:hips", translate=(0, 0.9, 0.05),
             matrix=[0, 0, -1, 0, 0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1])
    rig = maya.rig_from_scene(["char:L_ik", "char:R_ik"], "char:hips", step_length=0.7,
                              cmds=cmds, namespace="char")
    assert [f.name for f in rig.feet] == ["L_ik", "R_ik"] and rig.body.name == "hips"
    assert rig.feet[0].rest == pytest.approx((0.12, 0.0, 0.05))
    assert rig.body.pivot == pytest.approx((0, 0.9, 0.05))
    assert rig.up == pytest.approx((0, 1, 0)) and rig.forward == pytest.approx((1, 0, 0))
    assert [f.group for f in rig.feet] == ["G1", "G2"]
    assert cmds.units["linear"] == "cm"
    with pytest.raises(FootfallError, match="char:nope does not exist"):
        maya.rig_from_scene(["char:nope"], "char:hips", step_length=0.7, cmds=cmds)


def test_terrain_from_a_polygon_mesh():
    cmds = FakeCmds(linear="cm")
    n, size = 8, 4.0
    vertices = [(-size / 2 + size * i / n, 0.3, -size / 2 + size * j / n)
                for i in range(n + 1) for j in range(n + 1)]
    faces = [[i * (n + 1) + j, i * (n + 1) + j + 1, (i + 1) * (n + 1) + j + 1,
              (i + 1) * (n + 1) + j] for i in range(n) for j in range(n)]
    cmds.add_mesh("groundShape", vertices, faces)
    terrain = maya.terrain_from_meshes(["groundShape"], 0.2, cmds=cmds)
    points, normals = terrain.points, terrain.normals
    assert 0.85 < len(terrain) / (0.70 * size * size / 0.04) < 1.2
    assert all(abs(p[1] - 0.3) < 1e-6 for p in points)  # metres, on the mesh
    assert all(abs(nrm[1] - 1) < 1e-6 for nrm in normals)  # facing the scene's up
    assert max(abs(p[0]) for p in points) <= size / 2 + 1e-6
    assert cmds.units["linear"] == "cm"


def test_time_unit_names():
    assert [maya.time_unit(f) for f in (24, 25, 30, 48, 50, 60, 15)] == \
        ["film", "pal", "ntsc", "show", "palf", "ntscf", "game"]
    assert maya.time_unit(12) == "12fps" and maya.time_unit(23.976) == "23.976fps"
    assert math.isclose(23.976, float(maya.time_unit(23.976)[:-3]))


def test_meshes_maya_cannot_sample_are_named():
    """A mesh without vertices (Maya's xform finds no .vtx[*]), one without
    faces (polyInfo answers None) and a node that is not a mesh: each a
    FootfallError naming it, the units restored."""
    cmds = FakeCmds(linear="in")
    cmds.add_mesh("emptyShape", [], [])
    cmds.add_mesh("pointsShape", [(0, 0, 0), (1, 0, 0), (0, 0, 1)], [])
    cmds.add("locator1")
    for name, words in (("emptyShape", "is not a polygon mesh with vertices"),
                        ("pointsShape", "has no faces"),
                        ("locator1", "is not a polygon mesh with vertices")):
        with pytest.raises(FootfallError) as caught:
            maya.mesh_arrays([name], cmds=cmds)
        assert caught.value.code == "bad_input"
        assert f"{name} {words}" in caught.value.message, caught.value.message
        assert cmds.units["linear"] == "in"


def test_a_failure_with_undo_off_says_the_keys_set_stay(biped):
    """With Maya's undo off there is no chunk to undo: the error says so
    instead of claiming the walk was taken back."""
    walk, _mel = biped
    cmds = scene_for(walk)
    cmds.undo_enabled = False
    cmds.fail_on = ("setKeyframe", 3)
    with pytest.raises(FootfallError) as caught:
        maya.apply_walk(walk, cmds)
    assert caught.value.code == "maya_error"
    assert "undo is off" in caught.value.message and "undone" not in caught.value.message
    assert not cmds.commands("undo") and cmds.units["linear"] == "cm"
