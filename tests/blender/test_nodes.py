"""The add-on's upper body, headless: each node the panel lists is declared
in the rig (its rest where its object or bone stands), and Generate keys
each mapped one, an object on its own channels, a pose bone on its channels
in its armature's action (worked out through the armature's space), all
linear, so Blender plays the engine's path; an unmapped node is declared
and skipped with a message; a bone the walk would move twice is refused."""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from blender_harness import run_blender
from test_addon import biped, expected_walk, walk_of

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "lib"))
from walkfigures import angle_between, play  # noqa: E402

#: The armature (moved and turned 8 degrees about Z) whose bones the chest,
#: the head and the left arm are: children of an unmapped spine bone that
#: is posed off its rest.
RIG = {"name": "Rig", "location": [0.02, 1.5, 0.0], "rotation": [0, 0, 8], "bones": [
    {"name": "spine", "head": [0, 0, 0.9], "tail": [0, 0, 1.1],
     "pose_location": [0, 0.01, 0.02]},
    {"name": "chest", "head": [0, 0, 1.2], "tail": [0, 0, 1.45], "parent": "spine"},
    {"name": "head", "head": [0, 0, 1.55], "tail": [0, 0.05, 1.75], "roll": 20,
     "parent": "spine"},
    {"name": "hand.L", "head": [0.2, 0, 1.35], "tail": [0.2, -0.1, 1.2], "parent": "spine"}]}
OTHERS = [{"name": "Pelvis", "location": [0, 1.5, 1.0]},
          {"name": "Root", "location": [0.0, 1.4, 0.0], "rotation": [0, 0, -10],
           "moved_to": [0.05, 1.45, 0.0]},
          {"name": "Hand.R", "location": [-0.2, 1.5, 1.35], "parent": "Root"},
          {"name": "Pole.L", "location": [0.1, 1.2, 0.5]}]
NODES = [{"role": "PELVIS", "target": "Pelvis"},
         {"role": "CHEST", "target": "Rig", "bone": "chest"},
         {"role": "HEAD", "target": "Rig", "bone": "head"},
         {"role": "ARM", "side": "LEFT", "target": "Rig", "bone": "hand.L"},
         {"role": "ARM", "side": "RIGHT", "target": "Hand.R"},
         {"role": "KNEE", "foot": 2},                       # mapped to nothing: skipped
         {"role": "KNEE", "foot": 1, "target": "Pole.L"}]   # listed after, keyed in order
MAPPED = ["Pelvis", "Rig bone chest", "Rig bone head", "Rig bone hand.L", "Hand.R", "Pole.L"]


def upper_biped(**settings):
    config = biped(**settings)
    config.update(json.loads(json.dumps({"others": OTHERS, "armatures": [RIG],
                                         "nodes": NODES})))
    return config


@pytest.fixture(scope="module")
def upper_local(tmp_path_factory):
    directory = tmp_path_factory.mktemp("upper_local")
    config = upper_biped()
    config.update(export_dir=str(directory), play=True, measure=False)
    return config, run_blender(directory, "walk_scene", config)


def test_generate_keys_every_mapped_node_and_skips_the_unmapped(upper_local):
    config, out = upper_local
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    expected = expected_walk(out, config["settings"])
    assert out["walk"] == expected  # the rig the add-on built, walked by the C command
    walk = walk_of(expected)
    assert [(n.name, n.role, n.side, n.foot) for n in walk.nodes] == [
        ("Pelvis", "pelvis", None, None), ("chest", "chest", None, None),
        ("head", "head", None, None), ("hand_L", "arm", "left", None),
        ("Hand_R", "arm", "right", None), ("Pole_L", "knee", None, "Foot_L"),
        ("Foot_R_pole", "knee", None, "Foot_R")]
    assert "1 node not keyed" in out["last_result"], out["last_result"]
    assert sorted(out["nodes"]) == sorted(MAPPED)
    tracks = dict(zip(MAPPED, [walk.node(n) for n in ("Pelvis", "chest", "head", "hand_L",
                                                      "Hand_R", "Pole_L")]))
    for name, track in tracks.items():
        node = out["nodes"][name]
        assert node["rotation_mode"] == "XYZ" and node["rest"] is not None, name
        assert sorted(node["fcurves"]) == sorted(f"{p}[{i}]" for p in ("location",
                                                                      "rotation_euler")
                                                 for i in range(3)), name
        for curve in node["fcurves"].values():
            assert [p[0] for p in curve] == pytest.approx(track.frames(), abs=1e-4), name
            assert {p[2] for p in curve} == {"LINEAR"}, name
    # the rig's rests are where the objects and bones stood
    rig = json.load(open(out["rig"]))
    head = np.array(out["nodes"]["Rig bone head"]["rest"]).reshape(4, 4)
    assert rig["head"]["rest"] == pytest.approx(list(head[:3, 3]), abs=1e-6)
    assert rig["pelvis"]["rest"] == pytest.approx([0, 1.5, 1.0], abs=1e-6)
    assert "knee" in rig["feet"][1] and "rest" not in rig["feet"][1]["knee"]


def test_each_mapped_node_plays_the_engines_path(upper_local):
    """Every mapped node's world matrix, as Blender evaluates the scene at
    every frame (bones through their armature and their posed parent),
    within 2 mm and 0.5 degrees of the engine's every-frame path
    (--key-tolerance 0): the position, and the rotation from its rest."""
    config, out = upper_local
    walk = walk_of(out["walk"])
    path = walk_of(expected_walk(out, config["settings"], "--key-tolerance", 0))
    names = {"Pelvis": "Pelvis", "Rig bone chest": "chest", "Rig bone head": "head",
             "Rig bone hand.L": "hand_L", "Hand.R": "Hand_R", "Pole.L": "Pole_L"}
    frames = list(range(int(math.ceil(walk.start_frame)), int(walk.end_frame) + 1))
    turned_most = 0.0
    for name, track_name in names.items():
        rest = np.array(out["nodes"][name]["rest"]).reshape(4, 4)[:3, :3]
        rest = rest / np.linalg.norm(rest, axis=0)
        reference = path.node(track_name)
        worlds = out["played_nodes"][name]
        assert len(worlds) == len(frames)
        for frame, world in zip(frames, worlds):
            world = np.array(world)
            pos, rot = play(reference, frame)
            moved = float(np.linalg.norm(world[:3, 3] - pos))
            rotation = world[:3, :3] / np.linalg.norm(world[:3, :3], axis=0)
            turned = angle_between(rotation @ rest.T, rot)
            assert moved <= 0.002 and turned <= 0.5, (name, frame, moved, turned)
            turned_most = max(turned_most, angle_between(rot, np.eye(3)))
    assert turned_most > 5  # the arms swing: the rotations are not all zero


def test_a_thesis_walk_skips_the_upper_body_with_a_message(upper_local, tmp_path):
    """A thesis walk keys no upper body: applied as Generate applies its
    walk, its feet and body are keyed and each mapped node skipped, said."""
    config, local = upper_local
    thesis = tmp_path / "thesis.json"
    thesis.write_text(expected_walk(local, config["settings"], "--style", "thesis"))
    config = upper_biped()
    config.update(operations=[], apply_walk=str(thesis), measure=False)
    out = run_blender(tmp_path, "walk_scene", config)
    walk = walk_of(out["walk"])
    assert walk.style == "thesis" and walk.nodes == []
    skipped = [w for w in out["apply_warnings"] if "a thesis walk keys no upper body" in w]
    assert len(skipped) == len(MAPPED), out["apply_warnings"]
    assert any("the knee of foot 2 (Foot_R_pole) has no object or bone" in w
               for w in out["apply_warnings"])
    for name in MAPPED:
        assert out["nodes"][name]["fcurves"] == {}, name
    assert out["objects"]["Foot.L"]["fcurves"]


def test_clear_keys_puts_the_nodes_back(tmp_path):
    """Generate, then Clear keys: every mapped node's channels gone, its
    rest forgotten, and it (a bone through its armature's space too)
    stands where it stood before the walk."""
    config = upper_biped(steps=2)
    config.update(operations=[], measure=False)
    before = run_blender(tmp_path / "before", "walk_scene", config) \
        if (tmp_path / "before").mkdir() is None else None
    config.update(operations=["generate", "clear"])
    out = run_blender(tmp_path, "walk_scene", config)
    assert [op["result"] for op in out["operations"]] == [["FINISHED"], ["FINISHED"]]
    for name in MAPPED:
        node = out["nodes"][name]
        assert node["fcurves"] == {} and node["rest"] is None, name
        assert np.allclose(node["matrix_world"], before["nodes"][name]["matrix_world"],
                           atol=1e-6), name


@pytest.mark.parametrize("change,words", [
    (lambda c: c["armatures"][0]["bones"][1].update(parent="hand.L"),
     "Rig bone chest is a child of Rig bone hand.L, which the walk also moves"),
    (lambda c: c["nodes"].append({"role": "TAIL", "target": "Rig", "bone": "tail"}),
     "node 8 (tail): Rig has no bone 'tail'"),
    (lambda c: c["nodes"].append({"role": "HEAD", "target": "Pole.L"}),
     "the head is listed twice (nodes 3 and 8)"),
    (lambda c: c["nodes"].append({"role": "SHOULDERS", "target": "Hips"}),
     "Hips is both a node (shoulders) and the body"),
    (lambda c: c["nodes"].append({"role": "TAIL", "target": "Pelvis"}),
     "Pelvis is listed as node 1 and node 8"),
    (lambda c: c["nodes"].append({"role": "KNEE", "foot": 3}),
     "node 8 (knee of foot 3): there is no foot 3"),
    (lambda c: c["armatures"][0]["bones"][2].update(lock_rotation=["Y"]),
     "Rig bone head.rotation_euler[Y] is locked"),
])
def test_bad_nodes_are_refused_and_nothing_is_keyed(tmp_path, change, words):
    config = upper_biped(steps=2)
    config["measure"] = False
    change(config)
    out = run_blender(tmp_path, "walk_scene", config)
    operation = out["operations"][0]
    assert operation["result"] == ["CANCELLED"], operation
    assert "nothing was keyed" in operation["error"] and words in operation["error"], \
        operation["error"]
    for name, node in out["nodes"].items():
        assert node["fcurves"] == {}, name
    assert out["walk"] is None
