"""footfall.maya and the upper body: a natural walk's nodes (pelvis, chest,
head, arms, knee pole targets) are keyed like the feet and the body, on the
transform or joint of their name or as `nodes` maps them, linear, playing
the engine's path; a node the scene lacks, or mapped to None, is skipped
with a warning; rig_from_scene declares the nodes at their world pivots."""

import json

import numpy as np
import pytest

from fake_cmds import CHANNELS, FakeCmds
from footfall import FootfallError, RigNode, Walk
from footfall import maya
from test_maya import assert_plays_the_path, mel_keys, recorded_keys

HERO = {
    "name": "hero", "body": {"name": "hips", "pivot": [0, 1, 0]},
    "feet": [{"name": "L_ik", "rest": [0.1, 0, 0], "group": "L", "knee": {"name": "L_pole"}},
             {"name": "R_ik", "rest": [-0.1, 0, 0], "group": "R", "knee": {"name": "R_pole"}}],
    "step_length": 1.0,
    "pelvis": {"name": "pelvis"}, "chest": {"name": "chest"}, "head": {"name": "head"},
    "arms": [{"name": "L_arm", "side": "left"}, {"name": "R_arm", "side": "right"}],
}
OPTIONS = ("--steps", 6, "--frames-per-step", 12, "--turn", 5)


@pytest.fixture(scope="module")
def hero_rig(tmp_path_factory):
    path = tmp_path_factory.mktemp("hero") / "hero.json"
    path.write_text(json.dumps(HERO))
    return path


@pytest.fixture
def hero(walk_pair, hero_rig):
    text, mel = walk_pair(hero_rig, *OPTIONS)
    return Walk.from_json(text), mel


def scene(walk, namespace="", leave_out=()):
    cmds = FakeCmds(linear="cm")
    prefix = f"{namespace}:" if namespace else ""
    for track in walk.tracks():
        if track.name not in leave_out:
            cmds.add(prefix + track.name)
    return cmds


def test_every_node_is_keyed_linear_as_the_walk_says(hero, walk_pair, hero_rig):
    walk, mel = hero
    assert [n.name for n in walk.nodes] == ["pelvis", "chest", "head", "L_arm", "R_arm",
                                            "L_pole", "R_pole"]
    cmds = scene(walk, namespace="hero")
    result = maya.apply_walk(walk, cmds, namespace="hero")
    assert result.nodes == [f"hero:{t.name}" for t in walk.tracks()]
    assert result.skipped == [] and result.keys == sum(len(t.keys) for t in walk.tracks())
    for track in walk.nodes:
        for c, attribute in enumerate(CHANNELS):
            want = {k.frame: ((tuple(k.pos) + tuple(k.rot))[c], "linear", "linear")
                    for k in track.keys}
            assert {t: (k["value"], k["in"], k["out"]) for t, k in
                    cmds.keys[(f"hero:{track.name}", attribute)].items()} == want, track.name
    assert cmds.chunk_log == [("open", "Footfall walk"), ("close",)]
    if "nodes pelvis" in mel.splitlines()[2]:  # the MEL output keys the nodes too
        assert recorded_keys(cmds) == mel_keys(mel, namespace="hero")
    # played as Maya plays linear keys: the engine's every-frame path, nodes included
    path = Walk.from_json(walk_pair(hero_rig, *OPTIONS, "--key-tolerance", 0)[0])
    plain = scene(walk)
    maya.apply_walk(walk, plain)
    frames = np.arange(walk.start_frame, walk.end_frame + 1)
    assert_plays_the_path(plain, walk, path, frames)
    assert any(abs(k.rot[0]) > 5 for k in walk.node("L_arm").keys)  # the arm swings


def test_nodes_the_scene_lacks_or_mapped_to_none_are_skipped_with_a_warning(hero):
    walk, _mel = hero
    cmds = scene(walk, leave_out=("head", "R_pole"))
    cmds.add("rig:L_hand_jnt")
    result = maya.apply_walk(walk, cmds, nodes={"L_arm": "rig:L_hand_jnt", "chest": None})
    assert result.skipped == ["chest", "head", "R_pole"]
    for name, words in (("chest", "the walk's chest chest is mapped to no node"),
                        ("head", "the walk's head head has no node in the scene (head does "
                                 "not exist"),
                        ("R_pole", "the walk's knee R_pole has no node in the scene")):
        assert any(words in w for w in cmds.warnings), (name, cmds.warnings)
    keyed = {node for node, _a in cmds.keys}
    assert keyed == {"L_ik", "R_ik", "hips", "pelvis", "rig:L_hand_jnt", "R_arm", "L_pole"}
    assert result.nodes == ["L_ik", "R_ik", "hips", "pelvis", "rig:L_hand_jnt", "R_arm",
                            "L_pole"]
    assert result.warnings[:3] == cmds.warnings[:3]
    # a node mapped by name to one the scene lacks is a mistake: refused, named
    cmds = scene(walk)
    with pytest.raises(FootfallError) as caught:
        maya.apply_walk(walk, cmds, nodes={"head": "rig:head_jnt"})
    assert "rig:head_jnt does not exist" in caught.value.message and cmds.keys == {}
    # and a locked channel of a node keys nothing
    cmds = scene(walk)
    cmds.nodes["L_arm"].locked.add("rotateX")
    with pytest.raises(FootfallError, match="L_arm.rotateX is locked"):
        maya.apply_walk(walk, cmds)
    assert cmds.keys == {}


def test_snap_puts_the_nodes_at_their_first_key(walk_pair, hero_rig):
    walk = Walk.from_json(walk_pair(hero_rig, "--steps", 0)[0])
    cmds = scene(walk, leave_out=("chest",))
    names = maya.snap_to_terrain(walk, cmds)
    assert "pelvis" in names and "chest" not in names and cmds.keys == {}
    key = walk.node("L_pole").keys[0]
    assert cmds.nodes["L_pole"].attributes["translateZ"] == pytest.approx(key.pos[2] * 100)
    assert any("chest has no node in the scene" in w for w in cmds.warnings)


def test_rig_from_scene_declares_the_nodes_at_their_pivots():
    cmds = FakeCmds(linear="cm")
    cmds.add("char:L_ik", translate=(0.12, 0.0, 0.05))
    cmds.add("char:R_ik", translate=(-0.12, 0.0, 0.05))
    cmds.add("char:hips", translate=(0, 0.9, 0.05))
    cmds.add("char:pelvis_jnt", translate=(0, 0.95, 0.0))
    cmds.add("char:head_jnt", translate=(0, 1.6, 0.02))
    cmds.add("char:L_hand_ctrl", translate=(0.25, 1.0, 0.0))
    cmds.add("char:L_knee_pole", translate=(0.12, 0.5, 0.6))
    rig = maya.rig_from_scene(["char:L_ik", "char:R_ik"], "char:hips", step_length=0.7,
                              cmds=cmds, namespace="char", pelvis="char:pelvis_jnt",
                              head="char:head_jnt", chest=RigNode("chest"),
                              arms=[("char:L_hand_ctrl", "left"),
                                    RigNode("R_hand", side="right")],
                              knees={"char:L_ik": "char:L_knee_pole"})
    assert [(n.name, n.role, n.side, n.foot) for n in rig.nodes()] == [
        ("pelvis_jnt", "pelvis", None, None), ("chest", "chest", None, None),
        ("head_jnt", "head", None, None), ("L_hand_ctrl", "arm", "left", None),
        ("R_hand", "arm", "right", None), ("L_knee_pole", "knee", None, "L_ik")]
    assert rig.pelvis.rest == pytest.approx((0, 0.95, 0))
    assert rig.head.rest == pytest.approx((0, 1.6, 0.02))
    assert rig.arms[0].rest == pytest.approx((0.25, 1.0, 0.0))
    assert rig.chest.rest == pytest.approx((0, 0.9 + 0.35 * 0.9, 0.05), abs=1e-6)  # default
    assert cmds.units["linear"] == "cm"
    with pytest.raises(FootfallError, match="char:tail_jnt does not exist"):
        maya.rig_from_scene(["char:L_ik"], "char:hips", step_length=0.7, cmds=cmds,
                            tail="char:tail_jnt")
    with pytest.raises(FootfallError, match="knees: 1 for 2 feet"):
        maya.rig_from_scene(["char:L_ik", "char:R_ik"], "char:hips", step_length=0.7,
                            cmds=cmds, knees=["char:L_knee_pole"])
    with pytest.raises(FootfallError, match='arms\\[0\\].side: expected "left" or "right"'):
        maya.rig_from_scene(["char:L_ik"], "char:hips", step_length=0.7, cmds=cmds,
                            arms=[("char:L_hand_ctrl", "up")])
