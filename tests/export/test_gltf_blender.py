"""glTF and glb exports read by Blender 3.4's own glTF importer (headless):
every foot and the body is an object where the walk says, at every key frame
and between keys (LINEAR), turned as the keys' Euler angles say (and so
is every upper-body node of the walk whose rig declares them), and the
terrain (with --with-terrain) is a mesh whose vertices are the samples. One
Blender run reads all the files (conftest.py's blender_poses)."""

import itertools
import struct

import pytest

from conftest import TERRAIN_SAMPLES, WALKS, node_names, tracks
from walk_math import (Y_UP_TO_Z_UP, euler_xyz_matrix, from_blender, key_at, max_difference,
                       mul, position_at, transpose)

CASES = list(itertools.product(WALKS, ["gltf", "glb"], [False, True], ["walk", "export"]))
IDS = [f"{w}-{f}-{'terrain' if t else 'plain'}-{h}" for w, f, t, h in CASES]
TOLERANCE = 1e-4


def record_for(exports, blender_poses, case):
    path = exports.files[case]
    return exports.walks[case[0]], blender_poses[str(path)]


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_blender_imports_the_nodes(exports, blender_poses, case):
    walk, record = record_for(exports, blender_poses, case)
    assert record["result"] == ["FINISHED"]
    expected = {name: "EMPTY" for name in node_names(walk)}
    if case[2]:
        expected["terrain"] = "MESH"
    assert record["objects"] == expected


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_feet_and_body_are_where_the_walk_says(exports, blender_poses, case):
    walk, record = record_for(exports, blender_poses, case)
    keyed = tracks(walk)
    checked = 0
    for frame_text, poses in record["frames"].items():
        frame = float(frame_text)
        for name, keys in keyed.items():
            got = from_blender(poses[name]["pos"])
            want = position_at(keys, frame)
            assert max_difference(got, want) <= TOLERANCE, (name, frame, got, want)
            checked += 1
    # every key frame and one frame between each pair of keys, for each node
    assert checked >= sum(2 * len(keys) - 1 for keys in keyed.values())


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_rotations_at_the_keys_are_the_walks(exports, blender_poses, case):
    walk, record = record_for(exports, blender_poses, case)
    keyed = tracks(walk)
    checked = 0
    for frame_text, poses in record["frames"].items():
        for name, keys in keyed.items():
            key = key_at(keys, float(frame_text))
            if key is None:
                continue
            # Blender's rotation is the walk's seen in Blender's axes
            want = mul(Y_UP_TO_Z_UP, mul(euler_xyz_matrix(key["rot"]), transpose(Y_UP_TO_Z_UP)))
            assert max_difference(poses[name]["rot"], want) <= TOLERANCE, (name, key)
            checked += 1
    assert checked == sum(len({k["frame"] for k in keys}) for keys in keyed.values())


def terrain_samples(path):
    data = path.read_bytes()
    assert data[:4] == b"FFTB"
    count = struct.unpack_from("<Q", data, 8)[0]
    return [struct.unpack_from("<6f", data, 16 + 24 * i) for i in range(count)]


@pytest.mark.parametrize("case", [c for c in CASES if c[2] and c[0] == "biped"],
                         ids=[i for c, i in zip(CASES, IDS) if c[2] and c[0] == "biped"])
def test_the_terrain_mesh_is_the_samples(exports, blender_poses, case):
    _, record = record_for(exports, blender_poses, case)
    vertices = sorted(tuple(round(v, 5) for v in from_blender(p))
                      for p in record["meshes"]["terrain"])
    samples = sorted(tuple(round(v, 5) for v in s[:3]) for s in terrain_samples(exports.terrain))
    assert len(vertices) == len(samples) == TERRAIN_SAMPLES
    assert max_difference([list(v) for v in vertices], [list(s) for s in samples]) <= 1e-5
