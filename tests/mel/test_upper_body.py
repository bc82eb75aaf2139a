"""The upper body's nodes in the Maya tool: Character Setup declares the
pelvis, chest, head, arms and knee pole targets the artist ticks, writes
them into the rig file (docs/rig-format.md) and builds a locator for each
at the top of the scene; a natural walk keys them, in the walk MEL's one
undo chunk, linear like the feet and the body, after the same checks; a
node missing from the scene is reported before anything is keyed, by the
Walk panel and by the walk MEL itself. A thesis walk keys no upper-body
node, so it does not need them.

The rig file Character Setup writes and the walk MEL's checks (its block
up to its undo chunk, as the Walk panel runs them: the nodes it checks) are
golden files
(tests/data/golden/mel/, FF_REGEN=1 rewrites them). The keys are checked
against the walk's JSON, as test_golden_walks.py checks the feet's: a
natural walk's keys are the engine's, which change as the engine is tuned,
so they have no golden file.
"""

import json

import pytest

import melcheck
from conftest import compare_golden, run
from melrun import MelArray
from test_golden_walks import (CASES, FACING_PLUS_Z, assert_keys_match, assert_plays,
                               set_up_character, walk, walk_json)

ALL_PARTS = ("pelvis", "chest", "head", "arms", "knees")
UPPER = ["hero:hips_ctrl_ffPelvis", "hero:hips_ctrl_ffChest", "hero:hips_ctrl_ffHead",
         "hero:hips_ctrl_ffL_arm", "hero:hips_ctrl_ffR_arm"]
POLES = ["hero:L_leg_ik_ffPole", "hero:R_leg_ik_ffPole"]


def checks_block(text):
    """The walk MEL's checks, as the Walk panel runs them (ffSplitWalkScript):
    its block from "{" to its undo chunk, closed with "}" (the header, whose
    frames are the engine's, left out)."""
    start = text.index("\n{\n") + 1
    return text[start:text.index("    undoInfo -openChunk")] + "}\n"


def test_character_setup_declares_the_upper_body_and_builds_its_locators(tool, footfall,
                                                                          terrains, tmp_path):
    case = CASES["biped_x"]
    text = set_up_character(tool, case, tmp_path / "hero.json", upper=ALL_PARTS)
    compare_golden("biped_x_upper.rig.json", text)
    rig = json.loads(text)
    assert list(rig)[-5:] == ["body_mode", "pelvis", "chest", "head", "arms"]
    assert [rig[p]["name"] for p in ("pelvis", "chest", "head")] == UPPER[:3]
    assert [(a["name"], a["side"]) for a in rig["arms"]] == [(UPPER[3], "left"),
                                                             (UPPER[4], "right")]
    assert [f["knee"] for f in rig["feet"]] == [{"name": p} for p in POLES]
    # the rests footfall gives a rig that leaves them out: the pelvis at the
    # pivot, the chest 0.35 and the head 0.7 of the leg (0.91 m) above, the
    # arms 0.45 of it up and out along the rig's left (-Z facing +X)
    assert rig["pelvis"]["rest"] == [0, 0, 0]
    assert rig["chest"]["rest"] == pytest.approx([0, 0.3185, 0])
    assert rig["head"]["rest"] == pytest.approx([0, 0.637, 0])
    assert rig["arms"][0]["rest"] == pytest.approx([0, 0.4095, -0.18])
    assert rig["arms"][1]["rest"] == pytest.approx([0, 0.4095, 0.18])
    # a locator per node, at the top of the scene, where its rest is (cm)
    maya = tool.maya
    for node in UPPER + POLES:
        assert node in maya.nodes and maya.nodes[node].parent is None, node
    assert maya.nodes[UPPER[1]].matrix[12:15] == pytest.approx([0, 126.85, 0])
    assert maya.nodes[UPPER[3]].matrix[12:15] == pytest.approx([0, 135.95, -18])
    assert maya.nodes[POLES[0]].matrix[12:15] == pytest.approx([45.5, 49.5, -10])
    status = maya.controls["footfallCharStatus"]["label"][0]
    assert "upper body " + " ".join(UPPER + POLES) in status
    # the engine reads the rig as declared, and walks its nodes
    path = tmp_path / "hero.json"
    walked = json.loads(run(footfall, "walk", "--terrain", terrains["hills"], "--rig", path,
                            "--at", "0,0.95,0", "--steps", 2).stdout)
    assert [(n["name"], n["role"]) for n in walked["nodes"]] == \
        list(zip(UPPER + POLES, ["pelvis", "chest", "head", "arm", "arm", "knee", "knee"]))


def test_setting_up_again_keeps_the_locators(tool, tmp_path):
    """A second Set Up Character moves the upper body's locators back to
    their rest places and keeps them (what the artist constrained to them
    stays constrained): no second locator, no "...1"."""
    case = CASES["biped_x"]
    set_up_character(tool, case, tmp_path / "hero.json", upper=ALL_PARTS)
    maya = tool.maya
    chest = maya.nodes[UPPER[1]]
    chest.matrix[12:15] = [5.0, 5.0, 5.0]
    tool.call("footfallCharacterSetup")
    assert tool.dialogs() == []
    assert maya.nodes[UPPER[1]] is chest
    assert chest.matrix[12:15] == pytest.approx([0, 126.85, 0])
    assert not [n for n in maya.nodes for u in UPPER + POLES if n != u and n.startswith(u)]
    # and one undo takes the second setup back whole
    tool.call("undo")
    assert chest.matrix[12:15] == pytest.approx([5, 5, 5])


def test_only_the_parts_ticked_are_declared(tool, tmp_path):
    case = CASES["biped_x"]
    rig = json.loads(set_up_character(tool, case, tmp_path / "r.json", upper=("head", "knees")))
    assert "pelvis" not in rig and "arms" not in rig and rig["head"]["name"] == UPPER[2]
    assert all("knee" in foot for foot in rig["feet"])
    # nothing ticked: the rig of before, no upper-body locator
    tool.maya.nodes.clear()
    plain = set_up_character(tool, case, tmp_path / "p.json")
    assert "pelvis" not in plain and "knee" not in plain and "arms" not in plain
    assert not [n for n in tool.maya.nodes if n.endswith(("_ffPelvis", "_ffPole"))]


def test_a_name_that_is_taken_is_refused_before_anything_is_made(tool, tmp_path):
    """An upper-body locator's name naming two nodes of the scene: Character
    Setup says so and writes nothing."""
    maya = tool.maya
    maya.add_node("grp|hero:hips_ctrl_ffHead")
    maya.add_node("other|hero:hips_ctrl_ffHead")
    case = CASES["biped_x"]
    rig_path = tmp_path / "r.json"
    maya.units["linear"] = case["units"]
    name, position = case["body"]
    maya.add_node(name, "transform", position, matrix=case["matrix"] + [0, 0, 0, 1])
    for foot, position in case["feet"]:
        maya.add_node(foot, "ikHandle", position)
    tool.open_window()
    maya.selection = [f for f, _ in case["feet"]] + [name]
    tool.call("footfallCharacterLoadSelection")
    tool.field("footfallCharRigField", "text", str(rig_path))
    tool.field("footfallCharHeadBox", "value1", 1)
    tool.call("footfallCharacterSetup")
    [message] = tool.dialogs()
    assert "hero:hips_ctrl_ffHead names more than one node" in message
    assert not rig_path.exists()


def test_a_natural_walk_keys_the_upper_body(tool, footfall, terrains, tmp_path):
    """The Walk panel's natural walk keys every upper-body locator: the
    walk's JSON node keys exactly, linear, played within 2 mm and 0.5
    degrees of the JSON and of the engine's path; one undo takes it all."""
    case = CASES["biped_x"]
    set_up_character(tool, case, tmp_path / "hero.json", upper=ALL_PARTS)
    script = walk(tool, case, terrains["hills"])
    text = script.read_text()
    assert melcheck.check([str(script)]) == []
    compare_golden("biped_x_upper.checks.mel", checks_block(text))
    # every node is checked before the first key, and keyed inside the chunk
    chunk = text.index("undoInfo -openChunk")
    for node in UPPER + POLES:
        assert f'"{node}"' in text[:chunk]
        assert text.index(f'-outTangentType linear "{node}";') > chunk
    assert text.index(f'"{POLES[-1]}";') < text.index("undoInfo -closeChunk")
    walked = walk_json(tool, footfall)
    assert [n["name"] for n in walked["nodes"]] == UPPER + POLES
    assert walked["steps_done"] == case["steps"], walked["warnings"]
    assert_keys_match(tool.maya, walked)
    assert {(t["in"], t["out"]) for t in tool.maya.tangents.values()} == {("linear", "linear")}
    assert_plays(tool.maya, walked, walked)
    assert_plays(tool.maya, walked, walk_json(tool, footfall, "--key-tolerance", 0))
    status = tool.maya.controls["footfallWalkStatus"]["label"][0]
    assert all(node in status for node in UPPER + POLES)
    keys = tool.maya.key_count()
    tool.call("undo")
    assert tool.maya.key_count() == 0 and keys > 0


def test_missing_upper_body_nodes_are_reported_before_anything_is_keyed(tool, terrains,
                                                                       tmp_path):
    """Locators deleted after Character Setup: the Walk panel names each
    missing one and runs nothing; nothing is keyed."""
    case = CASES["biped_x"]
    set_up_character(tool, case, tmp_path / "hero.json", upper=ALL_PARTS)
    del tool.maya.nodes[UPPER[2]]
    del tool.maya.nodes[POLES[1]]
    tool.field("footfallWalkTerrainField", "text", str(terrains["hills"]))
    tool.call("footfallWalk")
    [message] = tool.dialogs()
    assert "nothing was keyed" in message
    assert f"{UPPER[2]} does not exist" in message and f"{POLES[1]} does not exist" in message
    # and how to have them, or do without
    assert "the rig's upper-body nodes are missing" in message
    assert "make them with Character Setup (tick its Upper body boxes" in message
    assert "or delete their fields from the rig file" in message
    assert "or walk with Style thesis" in message
    assert tool.footfall_argv("walk") is None
    assert tool.maya.key_count() == 0


def test_the_walk_script_reports_missing_nodes_before_keying(tool, footfall, terrains,
                                                             tmp_path):
    """The walk MEL sourced on its own into a scene with the feet and the
    body but not all the upper body's nodes: its one error names every
    missing node, and not a key was set (its checks come before its undo
    chunk, so there is nothing to take back)."""
    case = CASES["biped_x"]
    set_up_character(tool, case, tmp_path / "hero.json", upper=ALL_PARTS)
    out = tmp_path / "w.mel"
    run(footfall, "walk", "--terrain", terrains["hills"], "--rig", tmp_path / "hero.json",
        "--at", "0,0.95,0", "--facing", "1,0,0", "--steps", 4, "-o", out)
    for node in (UPPER[0], UPPER[4], POLES[0]):
        del tool.maya.nodes[node]
    tool.maya.nodes[UPPER[1]].locked.add("rotateY")
    with pytest.raises(Exception) as raised:
        tool.it.run_source(out.read_text())
    message = str(raised.value)
    assert "Footfall: nothing was keyed:" in message
    for node in (UPPER[0], UPPER[4], POLES[0]):
        assert f"{node} does not exist" in message
    assert f"{UPPER[1]}.rotateY is locked" in message
    # how to have them (the rig is not a template's: its own file, edited)
    assert ("The rig's upper-body nodes are missing (a natural walk keys them too). Make them "
            "with the Footfall tool's Character Setup") in message
    assert ("Or walk a rig without them: delete the rig file's pelvis, chest, head and arms "
            "fields and each foot's knee, and walk again (or with --style thesis") in message
    assert tool.maya.key_count() == 0 and tool.maya.chunks == []
    # through the panel's runner: the same, said in a dialog
    assert "found the rig's nodes unfit" in tool.call("ffSourceWalk", str(out))
    assert tool.maya.key_count() == 0


def test_a_thesis_walk_does_not_need_the_upper_body(tool, footfall, terrains, tmp_path):
    """Style thesis: the walk keys the feet and the body only, so the
    upper body's locators need not be there."""
    case = CASES["biped_x"]
    set_up_character(tool, case, tmp_path / "hero.json", upper=ALL_PARTS)
    for node in UPPER + POLES:
        del tool.maya.nodes[node]
    walk(tool, case, terrains["hills"], style="thesis")
    walked = walk_json(tool, footfall)
    assert "nodes" not in walked
    assert_keys_match(tool.maya, walked)
    assert tool.call("ffWalkIsThesis", "from the rig", '{"style": "thesis"}') == 1
    assert tool.call("ffWalkIsThesis", "from the rig", '{"style": "natural"}') == 0
    assert tool.call("ffWalkIsThesis", "natural", '{"style" : "thesis"}') == 0


SPEC_RIG = """{
  "body": {"name": "hips", "pivot": [0, 1, 0]},
  "feet": [
    {"name": "L_ik", "rest": [0.1, 0, 0], "group": "L", "knee": {"name": "L_pole"}},
    {"name": "R_ik", "rest": [-0.1, 0, 0], "group": "R", "knee": {"name": "R_pole"}}
  ],
  "sole": {"length": 0.26, "width": 0.1},
  "pelvis": {"name": "pelvis", "rest": [0, 1, 0]},
  "chest": {"name": "chest"},
  "head": {"name": "ns:head", "rest": [0, 1.7, 0]},
  "shoulders": {"name": "shoulders"},
  "tail": {"name": "tail"},
  "arms": [
    {"name": "L_arm", "side": "left", "rest": [0.18, 1.45, 0]},
    {"name": "R_arm", "side": "right", "rest": [-0.18, 1.45, 0]}
  ]
}"""


def test_the_rig_reader_takes_the_upper_body_nodes(tool, footfall):
    found = MelArray("string")
    assert tool.call("ffRigUpperNodes", SPEC_RIG, found) == ""
    assert found.items == ["L_pole", "R_pole", "pelvis", "chest", "ns:head", "shoulders", "tail",
                           "L_arm", "R_arm"]
    # the feet and the body are read as before: no knee taken for a foot
    assert tool.call("ffRigNodes", SPEC_RIG, found) == ""
    assert found.items == ["hips", "L_ik", "R_ik"]
    for kind in ("biped", "quadruped", "hexapod", "spider"):
        text = run(footfall, "rig", "template", kind).stdout.decode()
        rig = json.loads(text)
        declared = [foot["knee"]["name"] for foot in rig["feet"] if "knee" in foot]
        declared += [rig[part]["name"] for part in ("pelvis", "chest", "head", "shoulders",
                                                    "tail") if part in rig]
        declared += [arm["name"] for arm in rig.get("arms", [])]
        assert tool.call("ffRigUpperNodes", text, found) == "" and found.items == declared
        assert tool.call("ffRigNodes", text, found) == ""
        assert found.items == [rig["body"]["name"]] + [f["name"] for f in rig["feet"]]
    assert "balance" in tool.call("ffRigUpperNodes", '{"arms": [{"name": "a"}', found)


def test_the_rig_written_with_nodes_is_footfalls_layout(tool, footfall, terrains, tmp_path):
    """ffRigJsonWithNodes lays the nodes out as footfall's own writer does
    (docs/rig-format.md's example), and footfall walks the file."""
    upper = MelArray("string", ["pelvis", "chest", "head", "L_arm", "R_arm"])
    roles = MelArray("string", ["pelvis", "chest", "head", "left arm", "right arm"])
    rests = [0, 0, 0, 0, 0.35, 0, 0, 0.7, 0, 0.18, 0.45, 0, -0.18, 0.45, 0]
    knees = MelArray("string", ["L_pole", ""])
    text = tool.call("ffRigJsonWithNodes", "r", "hips", [0.0, 0, 1], [0.0, 1, 0],
                     MelArray("string", ["L", "R"]), [0.1, -1, 0, -0.1, -1, 0],
                     MelArray("string", ["L", "R"]), MelArray("string", ["L", "R"]), 1.0, 0.1,
                     "upright", upper, roles, list(map(float, rests)), knees)
    lines = text.splitlines()
    assert lines[8] == ('    {"name": "L", "rest": [0.1, -1, 0], "group": "L", '
                        '"knee": {"name": "L_pole"}},')
    assert lines[9] == '    {"name": "R", "rest": [-0.1, -1, 0], "group": "R"}'
    assert lines[-9:] == ['  "body_mode": "upright",',
                          '  "pelvis": {"name": "pelvis", "rest": [0, 0, 0]},',
                          '  "chest": {"name": "chest", "rest": [0, 0.35, 0]},',
                          '  "head": {"name": "head", "rest": [0, 0.7, 0]},',
                          '  "arms": [',
                          '    {"name": "L_arm", "side": "left", "rest": [0.18, 0.45, 0]},',
                          '    {"name": "R_arm", "side": "right", "rest": [-0.18, 0.45, 0]}',
                          '  ]', '}']
    path = tmp_path / "r.json"
    path.write_text(text)
    walked = json.loads(run(footfall, "walk", "--terrain", terrains["plane"], "--rig", path,
                            "--at", "0,1,0", "--steps", 2).stdout)
    assert [n["name"] for n in walked["nodes"]] == ["pelvis", "chest", "head", "L_arm", "R_arm",
                                                    "L_pole"]
    # without nodes, ffRigJson's text is what it was
    plain = tool.call("ffRigJson", "r", "hips", [0.0, 0, 1], [0.0, 1, 0],
                      MelArray("string", ["L", "R"]), [0.1, -1, 0, -0.1, -1, 0],
                      MelArray("string", ["L", "R"]), MelArray("string", ["L", "R"]), 1.0, 0.1,
                      "upright")
    assert plain.endswith('  "body_mode": "upright"\n}\n') and "knee" not in plain


# ---------------------------------------------------------------------------
# The templates' upper body (ff_rig.c's s_template_nodes): every template
# declares nodes, named as Character Setup names its locators

TEMPLATES = ("biped", "quadruped", "hexapod", "spider")


def template_scene(tool, footfall, kind):
    """A scene of the template's own names, in metres, facing +Z: its body
    at its pivot, its feet at their rest places. The template's rig file."""
    rig = json.loads(run(footfall, "rig", "template", kind).stdout)
    maya = tool.maya
    maya.units["linear"] = "m"
    maya.add_node(rig["body"]["name"], "transform", rig["body"]["pivot"],
                  matrix=FACING_PLUS_Z + [0, 0, 0, 1])
    for foot in rig["feet"]:
        maya.add_node(foot["name"], "ikHandle", foot["rest"])
    return rig


def declared_nodes(rig):
    """A rig file's upper-body nodes, in a walk's order: the single roles,
    the arms, then the feet's knees."""
    names = [rig[role]["name"] for role in ("pelvis", "chest", "head", "shoulders", "tail")
             if role in rig]
    names += [arm["name"] for arm in rig.get("arms", [])]
    return names + [foot["knee"]["name"] for foot in rig["feet"] if "knee" in foot]


def template_walk(footfall, terrains, kind, tmp_path, fmt, *options, rig=None):
    """The walk of a template (or of the rig file `rig`, one of its kind) as
    footfall writes it, in `fmt`: 4 steps from where it stands, on a
    terrain fine enough for it."""
    small = kind in ("hexapod", "spider")
    out = tmp_path / f"walk_{len(list(tmp_path.iterdir()))}.{fmt}"
    run(footfall, "walk", "--terrain", terrains["fine" if small else "hills"], "--rig",
        rig or kind, "--steps", 4, "--format", fmt, "-o", out, *options)
    return out


@pytest.mark.parametrize("kind", TEMPLATES)
def test_character_setup_builds_the_nodes_a_template_walk_keys(kind, tool, footfall, terrains,
                                                               tmp_path):
    """A scene of a template's names, set up with Character Setup's boxes as
    Load Selection leaves them for that many feet: the rig file declares the
    template's upper body by the template's names, a locator for each is at
    the top of the scene, and the template's own walk MEL keys every node
    of it (the same keys as its JSON) with nothing refused."""
    rig = template_scene(tool, footfall, kind)
    maya = tool.maya
    tool.open_window()
    maya.selection = [f["name"] for f in rig["feet"]] + [rig["body"]["name"]]
    tool.call("footfallCharacterLoadSelection")
    tool.field("footfallCharGroupsField", "text", " ".join(f["group"] for f in rig["feet"]))
    tool.field("footfallCharGaitField", "text", " ".join(rig["gait"]))
    tool.field("footfallCharStepField", "value1", rig["step_length"])
    tool.field("footfallCharStepField", "value2", rig["step_height"])
    tool.field("footfallCharBodyModeMenu", "value", rig["body_mode"])
    tool.field("footfallCharRigField", "text", str(tmp_path / "set_up.json"))
    tool.call("footfallCharacterSetup")
    assert tool.dialogs() == []
    set_up = json.loads((tmp_path / "set_up.json").read_text())
    wanted = declared_nodes(rig)
    assert len(wanted) > len(rig["feet"])
    assert declared_nodes(set_up) == wanted
    for name in wanted:
        assert name in maya.nodes and maya.nodes[name].parent is None, name
    if kind in ("biped", "quadruped"):
        # hips over the feet, as the template's: the same rests (the
        # quadruped's pelvis at its hind hips), relative to the pivot
        pivot = rig["body"]["pivot"]
        for role in ("pelvis", "chest", "head", "shoulders", "tail"):
            assert (role in set_up) == (role in rig), role
            if role in rig:
                want = [a - b for a, b in zip(rig[role]["rest"], pivot)]
                assert set_up[role]["rest"] == pytest.approx(want, abs=1e-6), role
    script = template_walk(footfall, terrains, kind, tmp_path, "mel")
    tool.it.run_source(script.read_text())
    walked = json.loads(template_walk(footfall, terrains, kind, tmp_path, "json").read_text())
    assert [n["name"] for n in walked["nodes"]] == wanted
    assert_keys_match(maya, walked)


@pytest.mark.parametrize("kind", TEMPLATES)
def test_a_template_walk_refuses_a_scene_without_its_nodes_and_says_how(kind, tool, footfall,
                                                                        terrains, tmp_path):
    """The template's walk MEL sourced into a scene with its feet and body
    but not its upper body (set up before templates had one): one error
    names every missing node and says how to fix it, nothing is keyed; and
    the fix it gives works: the template written out, its node fields
    deleted, walks in the same scene, keying the feet and the body."""
    rig = template_scene(tool, footfall, kind)
    maya = tool.maya
    script = template_walk(footfall, terrains, kind, tmp_path, "mel")
    with pytest.raises(Exception) as raised:
        tool.it.run_source(script.read_text())
    message = str(raised.value)
    assert "Footfall: nothing was keyed:" in message
    for name in declared_nodes(rig):
        assert f"{name} does not exist" in message
    for name in [rig["body"]["name"]] + [f["name"] for f in rig["feet"]]:
        assert f"{name} does not exist" not in message
    fields = {"biped": "pelvis, chest, head and arms fields",
              "quadruped": "pelvis, head, shoulders and tail fields",
              "hexapod": "head field", "spider": "head field"}[kind]
    assert ("The rig's upper-body nodes are missing (a natural walk keys them too). Make them "
            "with the Footfall tool's Character Setup: its Upper body boxes build a locator "
            "for each") in message
    assert (f"Or walk a rig without them: footfall rig template {kind} -o rig.json, delete its "
            f"{fields} and each foot's knee, and walk with --rig rig.json (or with --style "
            "thesis, which keys the feet and the body only).") in message
    assert maya.key_count() == 0 and maya.chunks == []
    # the fix, as it says
    run(footfall, "rig", "template", kind, "-o", tmp_path / "rig.json")
    bare = json.loads((tmp_path / "rig.json").read_text())
    for role in ("pelvis", "chest", "head", "shoulders", "tail", "arms"):
        bare.pop(role, None)
    for foot in bare["feet"]:
        del foot["knee"]
    (tmp_path / "rig.json").write_text(json.dumps(bare))
    script = template_walk(footfall, terrains, kind, tmp_path, "mel", rig=tmp_path / "rig.json")
    tool.it.run_source(script.read_text())
    assert maya.key_count() > 0
    assert {node for node, _ in maya.keys} == {rig["body"]["name"]} | {
        f["name"] for f in rig["feet"]}
    # and a thesis walk of the template keys no upper body, so needs none
    for key in list(maya.keys):
        del maya.keys[key]
    script = template_walk(footfall, terrains, kind, tmp_path, "mel", "--style", "thesis")
    tool.it.run_source(script.read_text())
    assert {node for node, _ in maya.keys} == {rig["body"]["name"]} | {
        f["name"] for f in rig["feet"]}
