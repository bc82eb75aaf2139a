"""The files the Maya tool writes, by its own MEL code run in the
interpreter stand-in: numbers, rig files, the rig file reader, terrain
samples of NURBS surfaces, the OBJ of polygon meshes, the footfall command
accepting every one of them, and the walk's placement from the scene.

Samples of what the MEL writes are kept as golden files
(tests/data/golden/mel/terrain_nurbs_sample.txt, mesh_sample.obj); the
footfall command must read them as they are.
"""

import json
import math
import random
import struct

import pytest

import mayastub
from conftest import GOLDEN, compare_golden, run
from melrun import MelArray


def f32(value):
    return struct.unpack("f", struct.pack("f", value))[0]


# -- numbers


def test_numbers_are_plain_decimals_close_to_the_value(tool):
    generator = random.Random(4)
    values = [0.0, -0.0, 1.0, -2.0, 0.1, 1e-9, 5e-10, 4e-10, 1999999999.0, 0.0375, 123456.789]
    values += [generator.uniform(-1, 1) * 10 ** generator.randint(-6, 8) for _ in range(400)]
    for value in values:
        text = tool.call("ffFormatFloat", value)
        assert "e" not in text and text != "-0", (value, text)
        # nine decimals, within what a double holds of the value itself
        assert abs(float(text) - value) <= max(5.01e-10, abs(value) * 1e-15), (value, text)
        # a float32 (what terrains and walks hold) reads back as itself
        single = f32(value)
        if abs(single) >= 0.01:
            text = tool.call("ffFormatFloat", single)
            assert f32(float(text)) == single, (single, text)
    assert tool.call("ffFormatFloat", 2.5e9) == "2.5e+09"     # beyond every limit


def test_quoting_for_mel_json_and_sh(tool):
    assert tool.call("ffSourceCommand", 'a"b\\c') == 'source "a\\"b\\\\c"'
    assert tool.call("ffJsonQuote", 'a"b\\') == '"a\\"b\\\\"'
    assert tool.call("ffShellQuote", "it's") == "'it'\\''s'"
    assert tool.call("ffReplaceAll", "aaa", "a", "aa") == "aaaaaa"


def test_units_and_frame_rates(tool):
    assert [tool.call("ffLinearUnitInMetres", u) for u in ("mm", "cm", "m", "in", "ft", "x")] \
        == [0.001, 0.01, 1.0, 0.0254, 0.3048, 0.0]
    assert [tool.call("ffFramesPerSecond", u) for u in
            ("game", "film", "pal", "ntsc", "show", "palf", "ntscf", "23.976fps", "120fps",
             "29.97df", "sec", "millisec")] == \
        [15, 24, 25, 30, 48, 50, 60, 23.976, 120, 29.97, 0, 0]


# -- rig files


def rig_json(tool, feet, rests, groups, gait, forward=(0, 0, 1), up=(0, 1, 0)):
    return tool.call("ffRigJson", "test_rig", "ns:body", list(forward), list(up),
                     MelArray("string", feet), list(map(float, rests)),
                     MelArray("string", groups), MelArray("string", gait), 0.5, 0.1, "upright")


def test_rig_file_is_the_template_layout_and_walks(tool, footfall, terrains, tmp_path):
    text = rig_json(tool, ["ns:L_ik", "ns:R_ik"], [0.1, -1, 0, -0.1, -1, 0], ["L", "R"],
                    ["L", "R"])
    rig = json.loads(text)
    assert list(rig) == ["format", "version", "name", "body", "forward", "up", "feet", "gait",
                         "step_length", "step_height", "body_mode"]
    template = run(footfall, "rig", "template", "biped").stdout.decode()
    # the same spacing as footfall's own writer, line by line
    assert text.splitlines()[:3] == template.splitlines()[:3]
    assert text.splitlines()[8] == "    {\"name\": \"ns:L_ik\", \"rest\": [0.1, -1, 0], " \
                                   "\"group\": \"L\"},"
    path = tmp_path / "rig.json"
    path.write_text(text)
    run(footfall, "walk", "--terrain", terrains["plane"], "--rig", path, "--at", "0,1,0",
        "-o", tmp_path / "w.json")


READ_CASES = [
    ('{"body": {"pivot": [0, 1, 0]}, "feet": [{"name": "L", "rest": [0.1, 0, 0], "group": "A"}],'
     ' "step_length": 1}', ["body", "L"]),
    ('{"feet": [{"rest": [1, 2, 3], "name": "a:b", "group": "x"},{"group": "y", "name": "c|d",'
     ' "rest": [0,0,0]}], "step_length": 1, "body": {"pivot": [0,0,0], "name": "hips"}}',
     ["hips", "a:b", "c|d"]),
]


@pytest.mark.parametrize("text,nodes", READ_CASES)
def test_rig_reader_takes_the_nodes(tool, text, nodes):
    found = MelArray("string")
    assert tool.call("ffRigNodes", text, found) == ""
    assert found.items == nodes


def test_rig_reader_reads_every_template(tool, footfall):
    for kind in ("biped", "quadruped", "hexapod", "spider"):
        text = run(footfall, "rig", "template", kind).stdout.decode()
        rig = json.loads(text)
        found = MelArray("string")
        assert tool.call("ffRigNodes", text, found) == ""
        assert found.items == [rig["body"]["name"]] + [f["name"] for f in rig["feet"]]


def test_rig_reader_refuses_what_is_not_a_rig(tool):
    found = MelArray("string")
    assert "no feet" in tool.call("ffRigNodes", '{"body": {"name": "x"}}', found)
    assert "balance" in tool.call("ffRigNodes", '{"feet": [{"name": "a"}', found)


def test_groups_and_gait(tool):
    groups = MelArray("string")
    assert tool.call("ffParseGroups", "", 3, groups) == "" and groups.items == ["G1", "G2", "G3"]
    assert "2 groups for 3 feet" in tool.call("ffParseGroups", "A B", 3, groups)
    assert "gait group of foot 2" in tool.call("ffParseGroups", "A 2B", 2, groups)
    tool.call("ffParseGroups", "A B B A", 4, groups)
    gait = MelArray("string")
    assert tool.call("ffGaitOrder", groups, "", gait) == "" and gait.items == ["A", "B"]
    assert tool.call("ffGaitOrder", groups, "B A", gait) == "" and gait.items == ["B", "A"]
    assert "twice" in tool.call("ffGaitOrder", groups, "A A B", gait)
    assert "no foot" in tool.call("ffGaitOrder", groups, "A B C", gait)
    assert "leaves out group 'B'" in tool.call("ffGaitOrder", groups, "A", gait)
    assert tool.call("ffFootClusters", groups, MelArray("string", ["A", "B"]), "pairs").items \
        == ["0 1", "2 3"]
    assert tool.call("ffFootClusters", groups, MelArray("string", ["A", "B"]), "groups").items \
        == ["0 3", "1 2"]


def yaw_matrix(degrees, position):
    """A body turned `degrees` about +Y: its +Z axis faces (sin, 0, cos)."""
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    return [c, 0, -s, 0, 0, 1, 0, 0, s, 0, c, 0] + list(position) + [1]


@pytest.mark.parametrize("units,yaw", [("cm", 30), ("in", -120), ("m", 200), ("mm", 90)])
def test_the_walk_starts_where_the_feet_stand(units, yaw, tool, footfall, terrains, tmp_path):
    """Set up in any unit and facing, then walked: each foot's first key is
    its scene position (in metres), snapped to the floor; the body walks the
    way it faces."""
    per_metre = 1 / mayastub.METRES[units]
    maya = tool.maya
    maya.units["linear"] = units
    a = math.radians(yaw)
    forward = (math.sin(a), 0, math.cos(a))
    side = (math.cos(a), 0, -math.sin(a))
    body = (0.3 * per_metre, 1.0 * per_metre, -0.2 * per_metre)
    maya.add_node("c1:body", "transform", body, matrix=yaw_matrix(yaw, body)[:12] + [0, 0, 0, 1])
    feet = {}
    for name, offset in (("c1:L", 0.12), ("c1:R", -0.12)):
        position = tuple(body[i] + offset * side[i] * per_metre for i in (0, 2))
        feet[name] = (position[0], 0.02 * per_metre, position[1])
        maya.add_node(name, "ikHandle", feet[name])
    tool.open_window()
    tool.field("footfallCharFeetField", "text", "c1:L c1:R")
    tool.field("footfallCharBodyField", "text", "c1:body")
    tool.field("footfallCharStepField", "value1", 0.6 * per_metre)
    tool.field("footfallCharStepField", "value2", 0.1 * per_metre)
    tool.field("footfallCharRigField", "text", str(tmp_path / "rig.json"))
    tool.call("footfallCharacterSetup")
    assert tool.dialogs() == []
    rig = json.loads((tmp_path / "rig.json").read_text())
    assert rig["forward"] == pytest.approx(forward, abs=1e-6)
    assert rig["step_length"] == pytest.approx(0.6)
    tool.field("footfallWalkTerrainField", "text", str(terrains["plane"]))
    tool.field("footfallWalkStepsField", "value1", 4)
    tool.call("footfallWalk")
    assert tool.dialogs() == []
    for name, position in feet.items():
        start = [maya.keys[(name, f"translate{axis}")][1.0] for axis in "XYZ"]
        assert start[0] == pytest.approx(position[0] / per_metre, abs=0.04)
        assert start[1] == pytest.approx(0.0, abs=1e-6)
        assert start[2] == pytest.approx(position[2] / per_metre, abs=0.04)
    curve_x = maya.keys[("c1:body", "translateX")]
    curve_z = maya.keys[("c1:body", "translateZ")]
    travel = (curve_x[max(curve_x)] - curve_x[1.0], curve_z[max(curve_z)] - curve_z[1.0])
    # 4 steps of 0.6: the first (from standing) and a natural biped's last
    # (closing its feet) are half steps, so the body travels 0.9 m
    assert travel[0] * forward[0] + travel[1] * forward[2] > 0.8


def press_set_up(tool, feet, body, rig, fields=()):
    """Fill in Character Setup (feet, body, rig file, and the other fields
    as ((control, flag), value) pairs) and press Set Up Character."""
    tool.open_window()
    tool.field("footfallCharFeetField", "text", feet)
    tool.field("footfallCharBodyField", "text", body)
    tool.field("footfallCharRigField", "text", str(rig))
    for (control, flag), value in fields:
        tool.field(control, flag, value)
    tool.call("footfallCharacterSetup")


def test_character_setup_refuses_bad_fields_and_writes_nothing(tool, tmp_path):
    maya = tool.maya
    maya.add_node("body", "transform", (0, 100, 0))
    maya.add_node("L", "ikHandle", (10, 0, 0))
    maya.add_node("L.bad", "ikHandle", (-10, 0, 0))
    press_set_up(tool, "L L.bad missing", "body", tmp_path / "rig.json",
                 [(("footfallCharGroupsField", "text"), "A B")])
    message = tool.dialogs()[-1]
    assert message.startswith("Character Setup did not run:")
    assert "foot missing does not exist" in message
    assert "'L.bad' holds a character" in message
    assert "2 groups for 3 feet" in message
    assert not (tmp_path / "rig.json").exists() and maya.made == []


def test_character_setup_refuses_a_body_facing_along_its_up(tool, tmp_path):
    tool.maya.add_node("body", "transform", (0, 100, 0))
    tool.maya.add_node("L", "ikHandle", (10, 0, 0))
    press_set_up(tool, "L", "body", tmp_path / "rig.json",
                 [(("footfallCharForwardMenu", "value"), "+Y")])
    assert "point the same way" in tool.dialogs()[-1]
    assert not (tmp_path / "rig.json").exists()


def test_locators_half_a_step_ahead_under_normal_constrained_centres(tool, tmp_path):
    maya = tool.maya
    maya.add_node("body", "transform", (0, 100, 0), matrix=yaw_matrix(90, (0, 100, 0)))
    for name, z in (("L1", -10), ("R1", 10), ("L2", -10), ("R2", 10)):
        maya.add_node(name, "ikHandle", (30 if name.endswith("1") else -30, 0, z))
    maya.add_node("ground", "mesh")
    tool.open_window()
    tool.field("footfallCharFeetField", "text", "L1 R1 L2 R2")
    tool.field("footfallCharBodyField", "text", "body")
    tool.field("footfallCharStepField", "value1", 40)
    tool.field("footfallCharSurfaceField", "text", "ground")
    tool.field("footfallCharRigField", "text", str(tmp_path / "rig.json"))
    tool.call("footfallCharacterSetup")
    assert tool.dialogs() == []
    centres = [n for n in maya.made if "_ffCentre" in n]
    targets = [n for n in maya.made if n.endswith("_ffTarget")]
    assert len(centres) == 2 and len(targets) == 4
    assert all(maya.nodes[c].parent == "body" for c in centres)
    assert maya.nodes["L1_ffTarget"].parent == centres[0]
    # facing +X: half of the 40 cm step ahead of the foot, along +X
    assert maya.nodes["L1_ffTarget"].matrix[12:15] == pytest.approx([50, 0, -10])
    assert maya.nodes[centres[1]].matrix[12:15] == pytest.approx([-30, 0, 0])
    constraint = maya.constraints[0]
    assert constraint["targets"] == ["ground"] and constraint["object"] == centres[0]
    assert constraint["flags"]["aimVector"] == ["0", "1", "0"]
    assert constraint["flags"]["worldUpObject"] == ["body"]
    # set up again: the old locators are replaced, not doubled; one undo step each
    tool.call("footfallCharacterSetup")
    assert len([n for n in maya.nodes if "_ffCentre" in n]) == 2
    assert len(maya.undo_queue) == 2


# -- terrains


def hill(u, v):
    """A 4 m by 2 m hill patch, in cm."""
    return (u * 400 - 200, 30 * math.sin(math.pi * u) * math.sin(math.pi * v), v * 200 - 100)


def terrain_points(path):
    rows = []
    for line in open(path):
        line = line.split("#", 1)[0].split()
        if line:
            rows.append([float(x) for x in line])
    return rows


def test_nurbs_surface_sampled_at_the_separation(tool, footfall, tmp_path):
    maya = tool.maya
    maya.add_surface(mayastub.Surface("hillShape", hill))
    tool.terrain_from_selection(["hillShape"], 10, tmp_path / "hill.txt")       # cm
    assert tool.dialogs() == []
    info = json.loads(run(footfall, "terrain", "info", tmp_path / "hill.txt").stdout)
    surface = mayastub.Surface("s", hill)
    along_u = max(surface.isoparm_length("v", v) for v in (0, 0.5, 1)) / 100
    along_v = max(surface.isoparm_length("u", u) for u in (0, 0.5, 1)) / 100
    expected = (math.ceil(along_u / 0.1) + 1) * (math.ceil(along_v / 0.1) + 1)
    assert info["points"] == expected
    assert 0.05 < info["separation"] <= 0.1
    for x, y, z, nx, ny, nz in terrain_points(tmp_path / "hill.txt"):
        u, v = (x + 2) / 4, (z + 1) / 2
        assert y == pytest.approx(0.3 * math.sin(math.pi * u) * math.sin(math.pi * v), abs=1e-6)
        assert math.isclose(nx * nx + ny * ny + nz * nz, 1, abs_tol=1e-5) and ny > 0
    assert "footfallTerrainStatus" in maya.controls
    assert str(info["points"]) in tool.value("footfallTerrainStatus", "label")
    assert tool.it.option_vars["footfallTerrainPath"] == str(tmp_path / "hill.txt")
    assert tool.value("footfallWalkTerrainField", "text") == str(tmp_path / "hill.txt")
    # the pointOnSurfaceInfo node and the measuring curves are gone
    assert maya.infos == {} and not [n for n in maya.nodes if n.startswith("duplicated")]


def test_closed_surface_has_no_seam_twice(tool, footfall, tmp_path):
    def tube(u, v):
        a = 2 * math.pi * u
        return (100 * math.cos(a), 100 * math.sin(a), 300 * v)
    tool.maya.add_surface(mayastub.Surface("tubeShape", tube, form=(2, 0)))
    tool.terrain_from_selection(["tubeShape"], 20, tmp_path / "tube.ffb")
    assert tool.dialogs() == []
    assert (tmp_path / "tube.ffb").read_bytes()[:4] == b"FFTB"
    run(footfall, "terrain", "convert", tmp_path / "tube.ffb", tmp_path / "tube.txt")
    points = [tuple(round(c, 6) for c in row[:3]) for row in terrain_points(tmp_path / "tube.txt")]
    assert len(points) == len(set(points))
    around = math.ceil(2 * math.pi * 1.0 / 0.2)
    assert len(points) == around * (math.ceil(3.0 / 0.2) + 1)


def grid_mesh(name, size_cm, cells, lift):
    points = [(i * size_cm / cells - size_cm / 2, lift + 0.1 * (i * size_cm / cells),
               j * size_cm / cells - size_cm / 2)
              for i in range(cells + 1) for j in range(cells + 1)]
    faces = [[i * (cells + 1) + j, i * (cells + 1) + j + 1, (i + 1) * (cells + 1) + j + 1,
              (i + 1) * (cells + 1) + j] for i in range(cells) for j in range(cells)]
    return mayastub.Mesh(name, points, faces)


def test_mesh_written_as_obj_and_sampled_by_footfall(tool, footfall, tmp_path):
    maya = tool.maya
    maya.add_mesh(grid_mesh("groundShape", 200, 4, 0))
    maya.add_mesh(grid_mesh("ledgeShape", 100, 2, 300))
    obj = tmp_path / "mesh.obj"
    faces = tool.call("ffWriteMeshObj", MelArray("string", ["groundShape", "ledgeShape"]),
                      str(obj), 0.01)
    assert faces == 16 + 4
    text = obj.read_text()
    compare_golden("mesh_sample.obj", text)
    lines = text.splitlines()
    assert lines[2] == "v -1 0 -1"              # cm to metres
    assert "f 1 2 7 6" in lines
    assert "f 26 27 30 29" in lines            # the second mesh's vertices follow the first's
    tool.terrain_from_selection(["groundShape", "ledgeShape"], 5, tmp_path / "mesh.txt")
    assert tool.dialogs() == []
    command = next(line for line in tool.footfall_lines() if "'import'" in line)
    assert "'--separation' '0.05' '--up' '0,1,0'" in command
    info = json.loads(run(footfall, "terrain", "info", tmp_path / "mesh.txt").stdout)
    area = 2 * 2 * math.sqrt(1 + 0.1 ** 2) + 1 * 1 * math.sqrt(1 + 0.1 ** 2)
    assert 0.8 * 0.70 * area / 0.05 ** 2 < info["points"] < 1.2 * 0.70 * area / 0.05 ** 2
    assert info["bounds"]["max"][1] == pytest.approx(3.1, abs=0.01)


def test_nurbs_and_meshes_together_make_one_terrain(tool, footfall, tmp_path):
    maya = tool.maya
    maya.add_surface(mayastub.Surface("hillShape", hill), parent="hill")
    maya.add_mesh(grid_mesh("groundShape", 200, 4, -50), parent="ground")
    maya.add_node("camera1", "camera")
    # a transform, a shape and a camera
    tool.terrain_from_selection(["hill", "groundShape", "camera1"], 10, tmp_path / "both.txt")
    assert tool.dialogs() == []
    assert any("camera1 (camera)" in w for w in tool.it.warnings)
    info = json.loads(run(footfall, "terrain", "info", tmp_path / "both.txt").stdout)
    assert info["bounds"]["min"][1] == pytest.approx(-0.5, abs=0.01)
    assert info["bounds"]["max"][1] == pytest.approx(0.3, abs=0.01)
    leftovers = [p.name for p in (tmp_path / "footfall").iterdir()]
    assert leftovers == []                     # scratch files removed
    # the terrain's surfaces (their transforms) are offered to Character
    # Setup's normal constraints
    assert tool.value("footfallCharSurfaceField", "text") == "hill ground"


def test_nurbs_sample_file_as_the_mel_writes_it(tool, footfall, tmp_path):
    tool.maya.add_surface(mayastub.Surface("hillShape", hill))
    path = tool.call("ffNurbsTerrain", MelArray("string", ["hillShape"]), 0.5, 0.01)
    text = open(path).read()
    compare_golden("terrain_nurbs_sample.txt", text)
    assert text.startswith("# Footfall for Maya: NURBS surfaces sampled in world space, metres\n"
                           "# x y z nx ny nz\n")
    info = json.loads(run(footfall, "terrain", "info", GOLDEN / "terrain_nurbs_sample.txt").stdout)
    surface = mayastub.Surface("s", hill)
    along_u = max(surface.isoparm_length("v", v) for v in (0, 0.5, 1)) / 100
    along_v = max(surface.isoparm_length("u", u) for u in (0, 0.5, 1)) / 100
    expected = (math.ceil(along_u / 0.5) + 1) * (math.ceil(along_v / 0.5) + 1)
    assert info["points"] == len(terrain_points(path)) == expected


def test_too_many_samples_are_refused_before_sampling(tool, tmp_path):
    tool.maya.add_surface(mayastub.Surface("hillShape", hill))
    tool.terrain_from_selection(["hillShape"], 0.1, tmp_path / "t.txt")   # 1 mm: 8 million
    assert "samples at this separation, more than 4000000" in tool.dialogs()[-1]
    assert not (tmp_path / "t.txt").exists()


def test_load_existing_terrain_checks_it(tool, terrains, tmp_path):
    tool.open_window()
    tool.maya.file_dialog_answers = [str(terrains["plane"])]
    tool.call("footfallTerrainLoad")
    assert tool.dialogs() == []
    assert tool.value("footfallWalkTerrainField", "text") == str(terrains["plane"])
    assert "14400 samples" in tool.value("footfallTerrainStatus", "label")
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 3\n")
    tool.maya.file_dialog_answers = [str(bad)]
    tool.call("footfallTerrainLoad")
    assert "bad data" in tool.dialogs()[-1] and "expected 6 numbers" in tool.dialogs()[-1]
    assert tool.value("footfallWalkTerrainField", "text") == str(terrains["plane"])


# -- snap


def test_snap_character_to_terrain(tool, terrains, tmp_path):
    maya = tool.maya
    maya.add_node("body", "transform", (1, 100, 2))
    maya.add_node("L", "ikHandle", (11, 7, 2))
    maya.add_node("R", "ikHandle", (-9, 3, 2))
    (tmp_path / "rig.json").write_text(
        '{"body": {"name": "body", "pivot": [0, 0, 0]}, "feet": ['
        '{"name": "L", "rest": [0.1, -1, 0], "group": "L"},'
        '{"name": "R", "rest": [-0.1, -1, 0], "group": "R"}], "step_length": 0.5}\n')
    tool.open_window()
    tool.field("footfallWalkTerrainField", "text", str(terrains["plane"]))
    tool.field("footfallWalkRigField", "text", str(tmp_path / "rig.json"))
    before = len(maya.undo_queue)
    tool.call("footfallSnapCharacter")
    assert tool.dialogs() == []
    # the plane's samples sit every 5 cm at odd multiples of 2.5 cm, at y = 0
    assert maya.nodes["L"].matrix[12:15] == pytest.approx([12.5, 0, 2.5])
    assert maya.nodes["R"].matrix[12:15] == pytest.approx([-7.5, 0, 2.5])
    assert maya.nodes["body"].matrix[12:15] == pytest.approx([2.5, 95, 2.5])
    assert len(maya.undo_queue) == before + 1
    tool.call("undo")
    assert maya.nodes["L"].matrix[12:15] == pytest.approx([11, 7, 2])
    assert maya.nodes["body"].matrix[12:15] == pytest.approx([1, 100, 2])


@pytest.mark.parametrize("line,problem,point", [
    ('{"index":7,"point":[1,-2.5e-07,3],"normal":[0,1,0]}', "", [1, -2.5e-07, 3]),
    ('{"error":"line 2: no foothold within reach","code":"no_foothold"}',
     "line 2: no foothold within reach", []),
    ('{"error":"","code":"internal"}', "an error answer", []),
    ('{"point":[]}', "not an answer", []),
    ('{"point":[1,2]}', "not an answer", []),
    ("garbage", "not an answer", []),
])
def test_query_answers_are_read(tool, line, problem, point):
    found = MelArray("float")
    said = tool.call("ffAnswerPoint", line, found)
    assert said.startswith(problem) and (problem or said == "")
    assert found.items == point


def test_terrain_info_fields_are_read(tool, footfall, terrains):
    info = run(footfall, "terrain", "info", terrains["plane"]).stdout.decode()
    assert tool.call("ffJsonField", info, "points") == "14400"
    assert tool.call("ffJsonField", info, "id") == json.loads(info)["id"]
    assert tool.call("ffJsonField", info, "nothing") == ""
    assert tool.call("ffJsonField", '{"id":}', "id") == ""
