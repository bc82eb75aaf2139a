"""The upper body's nodes in every format. A walk whose rig declares an
upper body (conftest.py's "upper" walk, tests/data/rigs/upper_biped.json:
pelvis, chest, head, two arms, two knee pole targets) carries each node's
track wherever it carries the body's:

- USD and glTF/glb: read for every walk of the suite by TinyUSDZ, our
  strict USD reader and Blender (test_usd_tinyusdz.py, test_usda.py,
  test_gltf_blender.py, test_natural_playback.py), nodes included, since
  conftest.tracks lists them; here, the prims' place beside the body and
  the glTF nodes' extras (role, side, foot);
- MEL, Maya .anim and CSV: decoded here by tests/cli/maya_curves.py (Maya's
  tangent rules, written from its documentation, refusing any segment that
  is not linear on both sides) and compared with the walk JSON's node keys
  at every key and every frame, and with the engine's path (the walk made
  with --key-tolerance 0) within 2 mm and 0.5 degrees, as
  test_natural_playback.py does for the feet; the order of the tracks, the
  MEL's checks before its one undo chunk, the CSV's kind column.

And a thesis walk of the same rig keys no node, so every format writes the
bytes of the rig without an upper body; the SVG draws no node (a natural
walk's picture is the same with and without them).
"""

import csv
import io
import json
import re
import sys

import pytest

from conftest import REPO, UPPER_RIG, WALKS, footfall, node_names, tracks, whole_frames
from walk_math import angle_between, euler_at, euler_xyz_matrix, position_at

sys.path.insert(0, str(REPO / "tests" / "cli"))
from maya_curves import anim_curves, csv_curves, mel_curves, pose  # noqa: E402

DECODERS = {"mel": mel_curves, "anim": anim_curves, "csv": csv_curves}
ROLES = {"pelvis": "pelvis", "chest": "chest", "head": "head", "L_arm": "arm", "R_arm": "arm",
         "L_pole": "knee", "R_pole": "knee"}


@pytest.fixture(scope="module")
def texts(exports):
    """The upper walk as MEL, .anim and CSV (the JSON: exports.walks)."""
    return {fmt: footfall("walk", "--terrain", exports.terrain, *WALKS["upper"], "--format",
                          fmt).decode()
            for fmt in DECODERS}


def test_the_walk_has_its_rigs_nodes(exports):
    walk = exports.walks["upper"]
    assert [(n["name"], n["role"]) for n in walk["nodes"]] == list(ROLES.items())
    assert [n.get("side") for n in walk["nodes"][3:5]] == ["left", "right"]
    assert [n.get("foot") for n in walk["nodes"][5:]] == ["L_foot", "R_foot"]
    assert all(len(n["keys"]) > 10 for n in walk["nodes"])
    assert node_names(walk)[-7:] == list(ROLES)


@pytest.mark.parametrize("fmt", sorted(DECODERS))
def test_each_nodes_curves_are_its_keys(exports, texts, fmt):
    """Every node's six curves, as Maya (or a linear reader of the CSV)
    builds them: a key at each of the JSON's key frames and nowhere else,
    and the JSON's track played linearly at every key and every frame."""
    walk = exports.walks["upper"]
    curves = DECODERS[fmt](texts[fmt])
    assert sorted({node for node, _ in curves}) == sorted(node_names(walk))
    compared = 0
    for node in walk["nodes"]:
        keys = node["keys"]
        frames = sorted({key["frame"] for key in keys})
        for channel in ("translateX", "rotateZ"):
            assert curves[(node["name"], channel)].times == frames, (node["name"], channel)
        for frame in sorted(set(frames) | set(whole_frames(walk))):
            pos, rot = pose(curves, node["name"], frame)
            assert pos == pytest.approx(position_at(keys, frame), abs=1e-6), (node, frame)
            assert rot == pytest.approx(euler_at(keys, frame), abs=1e-4), (node, frame)
            compared += 1
    assert compared > 7 * 60


@pytest.mark.parametrize("fmt", sorted(DECODERS))
def test_each_node_plays_the_engines_path(exports, engine_paths, texts, fmt):
    curves = DECODERS[fmt](texts[fmt])
    engine = engine_paths["upper"]
    for node in engine["nodes"]:
        for frame in whole_frames(engine):
            pos, rot = pose(curves, node["name"], frame)
            distance = sum((a - b) ** 2 for a, b in zip(pos, position_at(node["keys"], frame)))
            assert distance ** 0.5 <= 0.002, (fmt, node["name"], frame)
            turned = angle_between(euler_xyz_matrix(rot),
                                   euler_xyz_matrix(euler_at(node["keys"], frame)))
            assert turned <= 0.5, (fmt, node["name"], frame, turned)


def test_the_mel_checks_every_node_then_keys_it_in_one_undo_chunk(exports, texts):
    walk, mel = exports.walks["upper"], texts["mel"]
    lines = mel.splitlines()
    assert lines[2].endswith(", nodes " + " ".join(ROLES))     # the header names them
    assert lines[3].startswith("// 24 fps, frames ")            # the summary line stays 4th
    listed = re.search(r"string \$ffNodes\[\] = \{(.*)\};", mel).group(1)
    assert re.findall(r'"([^"]+)"', listed) == node_names(walk)
    opened, closed = mel.index("undoInfo -openChunk"), mel.index("undoInfo -closeChunk")
    assert mel.count("undoInfo -openChunk") == 1
    assert mel.index("error (") < opened < mel.index("setKeyframe")
    for name, keys in tracks(walk).items():
        first = mel.index(f'-outTangentType linear "{name}";')
        assert opened < first and mel.rindex(f'"{name}";') < closed, name
        assert mel.count(f'-outTangentType linear "{name}";') == 6 * len(keys)
    assert "keyTangent" not in mel
    total = sum(len(keys) for keys in tracks(walk).values())
    assert f'print "Footfall: keyed {total} keys, frames ' in mel


def test_the_anim_has_a_curve_set_per_node_in_order(exports, texts):
    walk = exports.walks["upper"]
    order = []
    for node, index in re.findall(r"^anim \S+ \S+ (\S+) 0 0 (\d);$", texts["anim"], re.MULTILINE):
        if not order or order[-1][0] != node:
            order.append((node, []))
        order[-1][1].append(int(index))
    assert [node for node, _ in order] == node_names(walk)
    assert all(indices == [0, 1, 2, 3, 4, 5] for _, indices in order)


def test_the_csv_kind_is_the_nodes_role(exports, texts):
    walk = exports.walks["upper"]
    rows = list(csv.reader(io.StringIO(texts["csv"])))[1:]
    runs = []
    for kind, name, *_ in rows:
        if not runs or runs[-1] != (kind, name):
            runs.append((kind, name))
    assert runs == ([("foot", f["name"]) for f in walk["feet"]]
                    + [("body", walk["body"]["name"])]
                    + [(n["role"], n["name"]) for n in walk["nodes"]])
    assert len(rows) == sum(len(keys) for keys in tracks(walk).values())


def test_usd_prims_of_the_nodes_are_beside_the_body(exports):
    text = exports.files[("upper", "usda", False, "walk")].read_text()
    names = re.findall(r'^    def Xform "([^"]+)"', text, re.MULTILINE)
    assert names == node_names(exports.walks["upper"])          # all children of the root
    assert not re.search(r'^        def ', text, re.MULTILINE)   # none under another


@pytest.mark.parametrize("how", ["walk", "export"])
def test_gltf_nodes_say_their_role(exports, how):
    walk = exports.walks["upper"]
    gltf = json.loads(exports.files[("upper", "gltf", False, how)].read_text())
    nodes = gltf["nodes"]
    assert [n["name"] for n in nodes] == node_names(walk)
    assert all("extras" not in n for n in nodes[:3])
    for node, declared in zip(nodes[3:], walk["nodes"]):
        want = {key: declared[key] for key in ("role", "side", "foot") if key in declared}
        assert node["extras"] == {"footfall": want}
    channels = gltf["animations"][0]["channels"]
    animated = sorted({c["target"]["node"] for c in channels})
    assert animated == list(range(len(nodes))) and len(channels) == 2 * len(nodes)
    assert "skins" not in gltf


def test_a_thesis_walk_of_the_rig_writes_no_node(exports, tmp_path):
    """The rig with its upper body, walked in the thesis style, gives every
    format's bytes of the same rig without one; and the SVG of its natural
    walk is the one without nodes (the SVG draws none)."""
    rig = json.loads(UPPER_RIG.read_text())
    for part in ("pelvis", "chest", "head", "arms"):
        del rig[part]
    for foot in rig["feet"]:
        del foot["knee"]
    plain = tmp_path / "plain.json"
    plain.write_text(json.dumps(rig))
    options = WALKS["upper"][2:]
    for fmt in ("json", "mel", "anim", "csv", "usda", "gltf", "glb", "svg"):
        walked = [footfall("walk", "--terrain", exports.terrain, "--rig", path, *options,
                           "--style", "thesis", "--format", fmt) for path in (UPPER_RIG, plain)]
        assert walked[0] == walked[1], fmt
    pictures = [footfall("walk", "--terrain", exports.terrain, "--rig", path, *options,
                         "--format", "svg") for path in (UPPER_RIG, plain)]
    assert pictures[0] == pictures[1]
