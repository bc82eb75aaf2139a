"""USD exports read by the strict USDA reader (usda_reader.py: Debian's
Blender is built without USD, see there): the layer's metadata, one root
Xform (the defaultPrim) holding an Xform per foot, the body and each
upper-body node (beside the body, in the walk's order) with the rig's names, each prim's transform at every key frame and between keys as
USD resolves time samples (linear), rotateXYZ angles as the walk's, and the
terrain as a Points prim whose points and normals are the samples. The
reader is shown to refuse what USD refuses, so these checks can fail."""

import itertools
import math

import pytest

from conftest import TERRAIN_SAMPLES, WALKS, frames_to_check, node_names, tracks
from test_gltf_blender import terrain_samples
from usda_reader import Layer, UsdaError, local_transform, value_at
from walk_math import euler_xyz_matrix, key_at, max_difference, position_at

CASES = list(itertools.product(WALKS, [False, True], ["walk", "export"]))
IDS = [f"{w}-{'terrain' if t else 'plain'}-{h}" for w, t, h in CASES]


def layer_for(exports, case):
    name, with_terrain, how = case
    return exports.walks[name], Layer(exports.files[(name, "usda", with_terrain, how)].read_text())


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_layer_metadata_and_prims(exports, case):
    walk, layer = layer_for(exports, case)
    meta = layer.metadata
    assert meta["timeCodesPerSecond"] == walk["fps"] == meta["framesPerSecond"]
    assert meta["startTimeCode"] == walk["start_frame"]
    assert meta["endTimeCode"] == walk["end_frame"]
    assert meta["upAxis"] == "Y" and meta["metersPerUnit"] == 1
    assert list(layer.prims) == [walk["rig"]] == [meta["defaultPrim"]]
    root = layer.prims[walk["rig"]]
    assert root.type_name == "Xform"
    children = node_names(walk) + (["terrain"] if case[1] else [])
    assert list(root.children) == children
    for name in node_names(walk):
        prim = root.children[name]
        assert prim.type_name == "Xform" and not prim.children
        assert prim.attributes["xformOpOrder"].default == ["xformOp:translate",
                                                           "xformOp:rotateXYZ"]
        assert prim.attributes["xformOp:translate"].type_name == "double3"
        assert prim.attributes["xformOp:rotateXYZ"].type_name == "float3"


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_prims_move_as_the_walk(exports, case):
    walk, layer = layer_for(exports, case)
    root = layer.prims[walk["rig"]]
    for name, keys in tracks(walk).items():
        prim = root.children[name]
        # the time samples are the keys: the JSON's numbers exactly
        samples = prim.attributes["xformOp:translate"].samples
        assert [t for t, _ in samples] == sorted({k["frame"] for k in keys})
        for frame in frames_to_check(walk):
            translation, rotation = local_transform(prim, frame)
            assert max_difference(translation, position_at(keys, frame)) <= 1e-6, (name, frame)
            key = key_at(keys, frame)
            if key is not None:
                angles = value_at(prim.attributes["xformOp:rotateXYZ"], frame)
                assert list(angles) == key["rot"]
                assert list(translation) == key["pos"]
                assert max_difference(rotation, euler_xyz_matrix(key["rot"])) <= 1e-9


@pytest.mark.parametrize("case", [c for c in CASES if c[1]], ids=[i for c, i in zip(CASES, IDS)
                                                                 if c[1]])
def test_terrain_points_are_the_samples(exports, case):
    walk, layer = layer_for(exports, case)
    points = layer.prims[walk["rig"]].children["terrain"]
    assert points.type_name == "Points"
    samples = terrain_samples(exports.terrain)
    xyz = points.attributes["points"].default
    normals = points.attributes["normals"]
    assert points.attributes["points"].type_name == "point3f[]"
    assert normals.type_name == "normal3f[]" and normals.metadata == {"interpolation": "vertex"}
    assert len(xyz) == len(normals.default) == len(samples) == TERRAIN_SAMPLES
    # float32 values written as their shortest decimals read back exactly
    import struct
    f32 = lambda v: struct.unpack("<f", struct.pack("<f", v))[0]  # noqa: E731
    assert all(tuple(map(f32, p)) == s[:3] for p, s in zip(xyz, samples))
    assert all(tuple(map(f32, n)) == s[3:] for n, s in zip(normals.default, samples))
    assert all(abs(math.hypot(*n) - 1) < 1e-6 for n in normals.default)
    lo, hi = points.attributes["extent"].default
    for axis in range(3):
        assert f32(lo[axis]) == min(s[axis] for s in samples)
        assert f32(hi[axis]) == max(s[axis] for s in samples)


GOOD = """#usda 1.0
(
    defaultPrim = "r"
)

def Xform "r"
{
    def Xform "a"
    {
        double3 xformOp:translate.timeSamples = {
            1: (0, 0, 0),
            5: (1, 2, 3),
        }
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
}
"""


@pytest.mark.parametrize("bad, why", [
    (GOOD.replace("#usda 1.0", "#usda 2.0"), "not a USD ASCII layer"),
    (GOOD.replace('"a"', '"9a"'), "not an identifier"),
    (GOOD.replace('"a"', '"a:b"'), "not an identifier"),
    (GOOD.replace("5: (1, 2, 3)", "1: (1, 2, 3)"), "not increasing"),
    (GOOD.replace("5: (1, 2, 3)", "5: (1, 2)"), "expected 3 number"),
    (GOOD.replace('["xformOp:translate"]', '["xformOp:rotateXYZ"]'), "has no value"),
    (GOOD.replace("uniform token[]", "token[]"), r"uniform token\[\]"),
    (GOOD.replace("        uniform token[] xformOpOrder = [\"xformOp:translate\"]\n", ""),
     "without xformOpOrder"),
    (GOOD.replace("    }\n}", "    }\n    def Xform \"a\"\n    {\n    }\n}"), "defined twice"),
    (GOOD.replace("(0, 0, 0)", "(0, nan, 0)"), "expected"),
    (GOOD[:-3], "expected"),
])
def test_the_reader_refuses_what_usd_refuses(bad, why):
    Layer(GOOD)  # the good one reads
    with pytest.raises(UsdaError, match=why):
        Layer(bad)
