"""The Khronos glTF validator (gltf-validator from npm) on every .gltf and
.glb export, with and without the terrain: no error, no warning, and of the
informational notes only NODE_EMPTY (the feet and the body are transforms
with no mesh: locators, as in Maya), one per such node; the upper body's
nodes are such transforms too, but with extras (their role), which the
validator does not count as empty."""

import itertools

import pytest

from conftest import TERRAIN_SAMPLES, WALKS, node_names

CASES = list(itertools.product(WALKS, ["gltf", "glb"], [False, True], ["walk", "export"]))
IDS = [f"{w}-{f}-{'terrain' if t else 'plain'}-{h}" for w, f, t, h in CASES]


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_valid_gltf(exports, validation, case):
    report = validation[str(exports.files[case])]
    walk = exports.walks[case[0]]
    assert report["errors"] == 0 and report["warnings"] == 0, report["messages"]
    assert report["hints"] == 0, report["messages"]
    # the feet and the body: an upper-body node carries extras (its role),
    # which the validator does not count as empty
    nodes = len(node_names(walk)) - len(walk.get("nodes", []))
    assert report["infos"] == nodes, report["messages"]
    assert all(" NODE_EMPTY " in m for m in report["messages"]), report["messages"]
    info = report["info"]
    assert info["animationCount"] == 1
    assert info["totalVertexCount"] == (TERRAIN_SAMPLES if case[2] else 0)
    storage = info["resources"][0]["storage"]
    assert storage == ("glb" if case[1] == "glb" else "data-uri")
