"""A natural walk's USD and glTF play back as the engine made it: at every
frame of the walk, each foot, the body and each upper-body node (the
"upper" walk's) as the reader plays the file is
within 2 mm and 0.5 degrees of the engine's path (the same walk made with
--key-tolerance 0, every frame a key: conftest.py's engine_paths). Issue
13, point 3's last sentence; tests/cli/test_format_playback.py does the same
for JSON, CSV, MEL and .anim, and test_usd_tinyusdz.py for the keys TinyUSDZ
reads.

- USD, read by usda_reader.py: time samples resolved as USD does (linear
  between samples, the stage's default), xformOp:translate then
  xformOp:rotateXYZ (each Euler angle interpolated on its own);
- glTF and glb, read by Blender 3.4's importer (conftest.py's blender_poses,
  one run for the whole suite): LINEAR samplers, translation lerped and
  rotation slerped, read back from Blender's evaluated objects.
"""

import itertools

import pytest

from conftest import WALKS, tracks, whole_frames
from usda_reader import Layer, local_transform
from walk_math import (Y_UP_TO_Z_UP, angle_between, euler_at, euler_xyz_matrix, from_blender,
                       mul, position_at, transpose)

POSITION = 0.002  # metres
DEGREES = 0.5


def path_tracks(engine):
    """Every track of the engine's path: feet, body, and the upper body's
    nodes when the rig declares them."""
    return tracks(engine)


def path_pose(keys, frame):
    """The engine's path at a frame: its every-frame keys, played linearly."""
    return position_at(keys, frame), euler_xyz_matrix(euler_at(keys, frame))


def miss(got_pos, got_rot, keys, frame):
    want_pos, want_rot = path_pose(keys, frame)
    distance = sum((a - b) ** 2 for a, b in zip(got_pos, want_pos)) ** 0.5
    return distance, angle_between(got_rot, want_rot)


def check_worst(misses, what):
    """misses: [(metres, degrees, node, frame)] over every node and frame."""
    assert misses, f"{what}: nothing was compared"
    far = max(misses, key=lambda m: m[0])
    turned = max(misses, key=lambda m: m[1])
    assert far[0] <= POSITION, f"{what}: {far[2]} at frame {far[3]} is {far[0]:.4f} m off the path"
    assert turned[1] <= DEGREES, (f"{what}: {turned[2]} at frame {turned[3]} is turned "
                                  f"{turned[1]:.3f} degrees off the path")


def test_the_walks_are_natural_and_reduced(exports, engine_paths):
    for name in WALKS:
        walk, engine = exports.walks[name], engine_paths[name]
        assert walk["style"] == "natural" and walk["interpolation"] == "linear"
        assert walk["steps_done"] >= 6, walk["warnings"]
        assert engine["steps"] == walk["steps"], "the path is the same walk"
    # the biped's keys are fewer than its path's: playback between keys counts
    keys = [sum(len(f["keys"]) for f in w["feet"])
            for w in (exports.walks["biped"], engine_paths["biped"])]
    assert keys[0] < keys[1]


# the layers without the terrain: with it, the prims' time samples are the
# same text (test_usda.py), and reading 14,400 points again would be slow
USD_CASES = list(itertools.product(WALKS, ["walk", "export"]))


@pytest.mark.parametrize("case", USD_CASES, ids=[f"{w}-{h}" for w, h in USD_CASES])
def test_usd_plays_the_engines_path(exports, engine_paths, case):
    name, how = case
    layer = Layer(exports.files[(name, "usda", False, how)].read_text())
    root = layer.prims[exports.walks[name]["rig"]]
    misses = []
    for node, keys in path_tracks(engine_paths[name]).items():
        prim = root.children[node]
        for frame in whole_frames(engine_paths[name]):
            pos, rot = local_transform(prim, frame)
            misses.append((*miss(pos, rot, keys, frame), node, frame))
    check_worst(misses, f"{name} usda ({how})")


GLTF_CASES = list(itertools.product(WALKS, ["gltf", "glb"], [False, True], ["walk", "export"]))


@pytest.mark.parametrize("case", GLTF_CASES,
                         ids=[f"{w}-{f}-{'terrain' if t else 'plain'}-{h}"
                              for w, f, t, h in GLTF_CASES])
def test_blender_plays_the_engines_path(exports, engine_paths, blender_poses, case):
    name = case[0]
    record = blender_poses[str(exports.files[case])]
    frames = {float(text): poses for text, poses in record["frames"].items()}
    misses = []
    for node, keys in path_tracks(engine_paths[name]).items():
        for frame in whole_frames(engine_paths[name]):
            pose = frames[float(frame)][node]
            # Blender's rotation is the walk's seen in Blender's axes: C R C^T
            rot = mul(transpose(Y_UP_TO_Z_UP), mul(pose["rot"], Y_UP_TO_Z_UP))
            misses.append((*miss(from_blender(pose["pos"]), rot, keys, frame), node, frame))
    check_worst(misses, f"{name} {case[1]} in Blender")
