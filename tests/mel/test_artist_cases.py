"""The tool in the scenes artists really have: a body on a wall, groups and
components selected, trimmed NURBS, frozen transforms, folders and paths
with spaces and quotes, a login shell that is not sh, and Maya's own
LD_LIBRARY_PATH in the environment."""

import json
import os
import shlex
import shutil
import subprocess

import pytest

import mayastub
import melrun
from conftest import SCRIPTS, Tool, run
from melrun import Flag, MelArray, MelError
from test_formats import grid_mesh, hill, terrain_points
from test_runner import biped, press_walk

# Rows of a world matrix: the body's X, Y and Z axes. On a wall facing +X:
# its up (+Y) is world +X, it faces (+Z) up the wall, world +Y.
ON_A_WALL = [0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 0, 0]


def test_a_body_on_a_wall_walks_up_it(tool, footfall, tmp_path):
    """A four-legged character stuck to a wall (its up along world X) walks
    the way it faces, up the wall, its feet on the wall."""
    wall = tmp_path / "wall.ffb"
    run(footfall, "terrain", "gen", "tilted", "--normal", "1,0,0", "--size", 4,
        "--separation", 0.02, "-o", wall)
    maya = tool.maya
    maya.units["linear"] = "cm"
    maya.add_node("gecko", "transform", (8, 0, 0), matrix=ON_A_WALL + [8, 0, 0, 1])
    feet = {"LF": (1, 15, 10), "RF": (1, 15, -10), "LH": (1, -15, 10), "RH": (1, -15, -10)}
    for name, position in feet.items():
        maya.add_node(name, "ikHandle", position)
    tool.open_window()
    tool.field("footfallCharFeetField", "text", "LF RF LH RH")
    tool.field("footfallCharBodyField", "text", "gecko")
    tool.field("footfallCharGroupsField", "text", "A B B A")
    tool.field("footfallCharStepField", "value1", 12)
    tool.field("footfallCharStepField", "value2", 3)
    tool.field("footfallCharBodyModeMenu", "value", "aligned")
    tool.field("footfallCharClusterMenu", "value", "groups")
    tool.field("footfallCharRigField", "text", str(tmp_path / "gecko.json"))
    tool.call("footfallCharacterSetup")
    assert tool.dialogs() == []
    rig = json.loads((tmp_path / "gecko.json").read_text())
    assert rig["up"] == [1, 0, 0] and rig["forward"] == [0, 1, 0]
    # the targets sit half a 12 cm step up the wall from their feet
    assert maya.nodes["LF_ffTarget"].matrix[12:15] == pytest.approx([1, 21, 10])
    tool.field("footfallWalkTerrainField", "text", str(wall))
    tool.field("footfallWalkStepsField", "value1", 6)
    tool.field("footfallWalkStepsField", "value2", 8)
    tool.call("footfallWalk")
    assert tool.dialogs() == []
    for name in feet:
        curve = maya.keys[(name, "translateX")]
        # metres: planted on the wall, never into it, lifted off it about as
        # high as the step (a natural swing rises as high as its sole needs
        # to clear the wall, heel and toe rolling, so it may pass 3 cm)
        assert all(-1e-6 < x < 2 * 0.03 for x in curve.values())
        assert max(curve.values()) > 0.03 / 2
        assert abs(curve[min(curve)]) < 1e-6 and abs(curve[max(curve)]) < 1e-6
    body_y = maya.keys[("gecko", "translateY")]
    assert body_y[max(body_y)] - body_y[min(body_y)] > 0.2


def test_a_group_and_a_component_select_their_shapes(tool, footfall, tmp_path):
    maya = tool.maya
    maya.add_node("terrain_grp", "transform")
    maya.add_node("hill", "transform", parent="terrain_grp")
    maya.add_surface(mayastub.Surface("hillShape", hill), parent="hill")
    maya.add_mesh(grid_mesh("ledgeShape", 100, 2, 300), parent="ledge")
    maya.add_mesh(grid_mesh("hiddenShape", 100, 2, -500), parent="ledge2")
    maya.nodes["ledge"].parent = "terrain_grp"
    # the group, and faces of a mesh selected in component mode
    tool.terrain_from_selection(["terrain_grp", "hiddenShape.f[0:3]"], 10, tmp_path / "t.txt")
    assert tool.dialogs() == []
    info = json.loads(run(footfall, "terrain", "info", tmp_path / "t.txt").stdout)
    assert info["bounds"]["max"][1] == pytest.approx(3.05, abs=0.06)      # the ledge
    assert info["bounds"]["min"][1] == pytest.approx(-5.0, abs=0.01)      # the faces' mesh
    assert tool.value("footfallCharSurfaceField", "text") == "hill ledge ledge2"


def test_a_trimmed_surface_gives_samples_only_where_it_is_kept(tool, footfall, tmp_path):
    """pointOnSurfaceInfo samples the whole untrimmed surface: a trimmed one
    is tessellated (nurbsToPoly keeps only what the trims keep) and sampled
    by footfall terrain import; the polygon copy is deleted."""
    maya = tool.maya
    maya.add_surface(mayastub.Surface("hillShape", hill, keep=lambda u, v: u < 0.5),
                     parent="hill")
    maya.add_surface(mayastub.Surface("wholeShape", hill), parent="whole")
    tool.terrain_from_selection(["hill"], 10, tmp_path / "t.txt")
    assert tool.dialogs() == []
    xs = [row[0] for row in terrain_points(tmp_path / "t.txt")]
    assert len(xs) > 150
    assert max(xs) < 0.05 and min(xs) < -1.9          # the kept half: x from -2 to 0
    assert not [n for n in maya.nodes if n.startswith("nurbsToPoly")]
    assert "'import'" in " ".join(tool.footfall_lines())


def test_a_frozen_control_is_warned_about(tool, terrains, tmp_path):
    """Frozen transforms move a control's rotate pivot away from its
    translate: the walk keys translate, so the foot would land off."""
    maya = biped(tool, tmp_path)
    maya.nodes["L"].pivot = [0.0, 8.0, 4.0]
    maya.nodes["hips"].pivot = [0.0, 0.0, 50.0]
    tool.call("footfallCharacterSetup")
    assert "the rotate pivot of L is 0.089442719 m from its translate" in tool.dialogs()[-1]
    assert "the rotate pivot of hips is 0.5 m" in tool.dialogs()[-1]
    maya.dialog_answers = ["Cancel"]
    press_walk(tool, terrains["plane"])
    assert "frozen transforms?" in tool.dialogs()[-1]
    assert maya.key_count() == 0


def test_scripts_in_a_folder_with_spaces_and_quotes(tmp_path, footfall):
    folder = tmp_path / 'Bob\'s "Maya" scripts'
    folder.mkdir()
    for script in SCRIPTS.glob("*.mel"):
        shutil.copy(script, folder)
    (tmp_path / "home").mkdir()
    it = melrun.Interpreter(str(tmp_path / "home"))
    mayastub.Maya(it, str(tmp_path / "home"))
    it.load(str(folder / "footfall.mel"))
    it.call("footfallLoadScripts")
    assert it.proc_files["ffFormatFloat"] == str(folder / "footfallUtil.mel")
    assert it.call("footfallScriptsFolder") == str(folder) + "/"


def test_a_whole_session_in_a_home_with_spaces_and_quotes(tmp_path, footfall, terrains):
    """Maya's temp folder, the rig file and the terrain file all with
    spaces and quotes: set up, walk and snap."""
    home = tmp_path / 'it\'s a "home"'
    home.mkdir()
    tool = Tool(home, footfall)
    terrain = home / 'the "plane".ffb'
    shutil.copy(terrains["plane"], terrain)
    maya = biped(tool, home)
    tool.field("footfallCharRigField", "text", str(home / "rig's.json"))
    tool.call("footfallCharacterSetup")
    press_walk(tool, terrain)
    assert tool.dialogs() == [] and maya.key_count() > 0
    tool.call("footfallSnapCharacter")
    assert tool.dialogs() == []
    tool.assert_maya_left_whole()


def only_plain_words(run):
    """system() as a login shell that is not sh would run it (tcsh, fish):
    the line may hold nothing but words in single quotes."""
    def system(args):
        line = str(args[0])
        assert set(line) & set(';&|<>$`"\\\n*?()') == set(), line
        assert shlex.split(line)[0] == "/bin/sh" and len(shlex.split(line)) == 2, line
        return run(args)
    return system


def test_the_command_line_is_two_plain_words_for_any_shell(tool, terrains, tmp_path):
    tool.it.commands["system"] = only_plain_words(tool.it.commands["system"])
    maya = biped(tool, tmp_path)
    press_walk(tool, terrains["plane"])
    assert tool.dialogs() == [] and maya.key_count() > 0


def test_mayas_library_path_is_not_the_commands(tool, terrains, tmp_path, monkeypatch):
    """Maya's LD_LIBRARY_PATH leads to its own libraries first; a broken
    libz there stops the footfall command loading, unless the tool drops
    it."""
    maya_lib = tmp_path / "maya" / "lib"
    maya_lib.mkdir(parents=True)
    (maya_lib / "libz.so.1").write_bytes(b"not a library")
    (maya_lib / "libstdc++.so.6").write_bytes(b"not a library")
    environment = dict(os.environ, LD_LIBRARY_PATH=str(maya_lib))
    direct = subprocess.run([str(tool.it.option_vars["footfallCommand"]), "--version"],
                            env=environment, capture_output=True, timeout=60)
    assert direct.returncode != 0                  # the trap is real
    monkeypatch.setenv("LD_LIBRARY_PATH", str(maya_lib))
    report = MelArray("string")
    assert tool.call("ffRun", ["terrain", "info", str(terrains["plane"])], report) == 0


def test_the_session_number_is_mayas_process_id(tool):
    name = tool.call("ffScratchFile", "x", ".txt")
    assert f"_{os.getpid()}_" in name


def test_setting_up_again_replaces_every_locator(tool, tmp_path):
    """The target and central locators, and the upper body's the panel
    ticks by default (the biped template's: pelvis, chest, head, arms, knee
    pole targets): a second setup makes them again, no more."""
    maya = biped(tool, tmp_path)
    first = sorted(n for n in maya.nodes if "_ff" in n)
    assert first == ["L_ffPole", "L_ffTarget", "R_ffPole", "R_ffTarget", "hips_ffCentre1",
                     "hips_ffChest", "hips_ffHead", "hips_ffL_arm", "hips_ffPelvis",
                     "hips_ffR_arm"]
    tool.call("footfallCharacterSetup")
    assert sorted(n for n in maya.nodes if "_ff" in n) == first


def test_a_remembered_axis_that_is_not_one_is_ignored(tool):
    tool.it.option_vars["footfallForwardAxis"] = "sideways"
    tool.it.option_vars["footfallUpAxis"] = "-X"
    tool.open_window()
    assert tool.call("optionMenuGrp", Flag("query"), Flag("value"),
                     "footfallCharForwardMenu") == "+Z"
    assert tool.call("optionMenuGrp", Flag("query"), Flag("value"),
                     "footfallCharUpMenu") == "-X"


def test_fields_give_what_maya_gives(tool):
    """A float field gives a float, an int field an int, whatever a test put
    in them; a query the stand-in does not know is an error."""
    tool.open_window()
    tool.field("footfallCharStepField", "value1", "12")
    tool.field("footfallWalkStepsField", "value1", 7.9)
    query = Flag("query")
    assert tool.call("floatFieldGrp", query, Flag("value1"),
                     "footfallCharStepField") == 12.0
    assert tool.call("intFieldGrp", query, Flag("value1"),
                     "footfallWalkStepsField") == 7
    with pytest.raises(MelError):
        tool.call("floatFieldGrp", query, Flag("value"), "footfallCharStepField")


def test_each_rig_walks_along_its_own_body_axes(tool, terrains, tmp_path):
    """Two characters set up with different forward axes: each walks along
    the axis given for it, not the one given last."""
    maya = tool.maya
    maya.units["linear"] = "cm"
    # Both bodies turned 90 degrees about Y: +Z faces world +X, +X faces -Z.
    turned = [0, 0, -1, 0, 0, 1, 0, 0, 1, 0, 0, 0]
    for body, z in (("a_body", -100), ("b_body", 100)):
        maya.add_node(body, "transform", (0, 100, z), matrix=turned + [0, 100, z, 1])
        maya.add_node(body + "_L", "ikHandle", (0, 3, z - 10))
        maya.add_node(body + "_R", "ikHandle", (0, 3, z + 10))
    tool.open_window()
    for body, forward in (("a_body", "+Z"), ("b_body", "+X")):
        tool.field("footfallCharFeetField", "text", f"{body}_L {body}_R")
        tool.field("footfallCharBodyField", "text", body)
        tool.field("footfallCharForwardMenu", "value", forward)
        tool.field("footfallCharStepField", "value1", 50)
        tool.field("footfallCharLocatorsBox", "value1", 0)
        tool.field("footfallCharRigField", "text", str(tmp_path / f"{body}.json"))
        tool.call("footfallCharacterSetup")
    assert tool.dialogs() == []
    tool.field("footfallWalkRigField", "text", str(tmp_path / "a_body.json"))
    press_walk(tool, terrains["hills"])
    assert "'--facing' '1,0,0'" in tool.footfall_lines()[-1]
    tool.field("footfallWalkRigField", "text", str(tmp_path / "b_body.json"))
    press_walk(tool, terrains["hills"])
    assert "'--facing' '0,0,-1'" in tool.footfall_lines()[-1]


@pytest.mark.parametrize("text", [
    '{"body": {"name": ""}, "feet": [{"name": "L"}]}',
    '{"body": {"name": "a\\"b"}, "feet": [{"name": "L"}]}',
])
def test_rig_reader_refuses_what_would_throw_it_off(tool, text):
    found = MelArray("string")
    assert "empty string or an escaped quote" in tool.call("ffRigNodes", text, found)
