"""The command-runner contract, and the Walk panel's promise: Maya is never
left hanging when the farm is gone, the command's error is shown in a
dialog, and nothing is keyed half-way.

The shell lines are the ones the MEL builds (ffShellLine, run by ffRun
through the interpreter's system(), which runs /bin/sh as Maya does on
Linux), against the real footfall command and, for the farm, a port where
no broker listens.
"""

import json
import math
import re
import sys
import time

import pytest

from conftest import free_port
from melrun import MelArray


def test_every_word_reaches_the_command_unchanged(tool, tmp_path):
    """Quotes, spaces, $, backquotes, ; and line ends in arguments are
    words, never shell syntax."""
    words = ["it's", 'say "hi"', "$HOME", "`id`", "a;b", "two\nlines", "", "*", "-o"]
    echo = tmp_path / "echo.py"
    echo.write_text("import json, sys\nprint(json.dumps(sys.argv[1:]))\n")
    script = tool.call("ffShellScript", MelArray("string", [sys.executable, str(echo)] + words),
                       str(tmp_path / "out.txt"), str(tmp_path / "err.txt"))
    (tmp_path / "run.sh").write_text(script)
    printed = tool.call("system", f"/bin/sh '{tmp_path}/run.sh'")
    assert printed == "footfall-status=0\n"
    assert json.loads((tmp_path / "out.txt").read_text()) == words


def test_run_reports_status_errors_and_output(tool, terrains, tmp_path):
    report = MelArray("string")
    status = tool.call("ffRun", ["terrain", "info", str(terrains["plane"])], report)
    assert status == 0
    assert json.loads(report.items[2])["points"] == 14400
    assert report.items[0] == ""
    (tmp_path / "bad.txt").write_text("1 2 3 0 1 0\n1 2\n")
    assert tool.call("ffRun", ["terrain", "info", str(tmp_path / "bad.txt")], report) == 65
    assert "bad.txt:2: expected 6 numbers" in report.items[0]
    assert tool.call("ffRun", ["terrain", "info", str(tmp_path / "none.txt")], report) == 66
    assert tool.call("ffRun", ["walk", "--no-such-option"], report) == 64
    # nothing left behind in the scratch folder
    assert list((tmp_path / "footfall").iterdir()) == []


def test_a_missing_command_says_how_to_set_it(tool):
    tool.it.option_vars["footfallCommand"] = "/nonexistent/footfall"
    report = MelArray("string")
    status = tool.call("ffRun", ["--version"], report)
    assert status == 127
    assert "set its full path" in tool.call("ffExitMeaning", status)


def test_a_lost_farm_is_status_69_within_the_timeout(tool, terrains, tmp_path):
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    args = tool.call("ffWalkArgs", str(terrains["plane"]), "biped", str(tmp_path / "w.mel"), 4,
                     12, 1.0, 24.0, 0.0, 0.0, 0.0, [0.0, 1.0, 0.0], [0.0, 0.0, 1.0],
                     [0.0, 1.0, 0.0])
    args = tool.call("ffAppendArgs", args, tool.call("ffServerArgs", endpoint, 0.5, 1))
    report = MelArray("string")
    started = time.monotonic()
    status = tool.call("ffRun", args, report)
    elapsed = time.monotonic() - started
    assert status == 69
    assert elapsed < 0.5 * 2 + 3, elapsed
    assert endpoint in report.items[0] and "is footfall-broker running" in report.items[0]
    assert "--timeout' '0.5' '--retries' '1'" in report.items[1]
    assert not (tmp_path / "w.mel").exists()
    message = tool.call("ffFailureMessage", "The walk", status, report)
    assert "the farm could not be reached: no reply within the timeout, after every retry (69)" \
        in message and "Nothing in the scene was changed." in message


def test_exit_meanings(tool):
    for status, words in ((64, "usage error"), (65, "bad data"), (66, "could not be opened"),
                          (69, "farm could not be reached"), (73, "could not be written"),
                          (75, "busy"), (-1, "printed no status"), (3, "exit status 3")):
        assert words in tool.call("ffExitMeaning", status)


# -- the Walk panel


def biped(tool, tmp_path, units="cm", parent=None):
    maya = tool.maya
    maya.units["linear"] = units
    maya.add_node("hips", "transform", (0, 100, 0), parent=parent)
    maya.add_node("L", "ikHandle", (10, 3, 0))
    maya.add_node("R", "ikHandle", (-10, 3, 0))
    if parent:
        maya.add_node(parent, "transform", (5, 0, 0))
    tool.open_window()
    tool.field("footfallCharFeetField", "text", "L R")
    tool.field("footfallCharBodyField", "text", "hips")
    tool.field("footfallCharRigField", "text", str(tmp_path / "rig.json"))
    tool.field("footfallCharStepField", "value1", 60)
    tool.call("footfallCharacterSetup")
    tool.maya.dialogs.clear()
    return maya


def press_walk(tool, terrain, steps=4):
    tool.field("footfallWalkTerrainField", "text", str(terrain))
    tool.field("footfallWalkStepsField", "value1", steps)
    tool.call("footfallWalk")


def walk_calls(tool):
    return [c for c in tool.footfall_lines() if "'walk'" in c]


def test_lost_farm_shows_the_error_and_keys_nothing(tool, terrains, tmp_path):
    maya = biped(tool, tmp_path)
    queue = len(maya.undo_queue)
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    tool.field("footfallWalkModeRadio", "select", 2)
    tool.field("footfallWalkEndpointField", "text", endpoint)
    tool.field("footfallWalkTimeoutField", "value1", 0.5)
    tool.field("footfallWalkRetriesField", "value1", 1)
    started = time.monotonic()
    press_walk(tool, terrains["plane"])
    assert time.monotonic() - started < 0.5 * 2 + 5
    [message] = tool.dialogs()
    assert message.startswith("The walk failed: the farm could not be reached")
    assert f"{endpoint} refused the connection" in message
    assert maya.key_count() == 0 and len(maya.undo_queue) == queue
    assert maya.units["linear"] == "cm"
    assert tool.it.option_vars["footfallEndpoint"] == endpoint


def test_a_bad_rig_is_bad_data_and_keys_nothing(tool, terrains, tmp_path):
    maya = biped(tool, tmp_path)
    rig = json.loads((tmp_path / "rig.json").read_text())
    rig["step_lenght"] = rig.pop("step_length")
    (tmp_path / "rig.json").write_text(json.dumps(rig))
    press_walk(tool, terrains["plane"])
    [message] = tool.dialogs()
    assert "bad data: an input was read but is invalid (65)" in message
    assert "'step_lenght' is not a rig field" in message
    assert maya.key_count() == 0


@pytest.mark.parametrize("spoil,words", [
    (lambda m: m.nodes["L"].locked.add("translateY"), "L.translateY is locked"),
    (lambda m: m.nodes.pop("R"), "R does not exist"),
    (lambda m: m.drive("hips", "rotateY", "hips_orientConstraint1", "orientConstraint"),
     "hips.rotateY is driven by hips_orientConstraint1 (orientConstraint)"),
    (lambda m: m.nodes["L"].attrs.pop("rotateZ"), "L.rotateZ does not exist"),
])
def test_nodes_are_checked_before_the_command_runs(spoil, words, tool, terrains, tmp_path):
    maya = biped(tool, tmp_path)
    spoil(maya)
    press_walk(tool, terrains["plane"])
    [message] = tool.dialogs()
    assert message.startswith("The walk did not run; nothing was keyed:") and words in message
    assert walk_calls(tool) == [] and maya.key_count() == 0


def test_animation_drivers_are_fine(tool, terrains, tmp_path):
    maya = biped(tool, tmp_path)
    maya.drive("L", "translateX", "L_translateX", "animCurveTL")
    press_walk(tool, terrains["plane"])
    assert tool.dialogs() == [] and maya.key_count() > 0


def test_a_walk_failing_part_way_is_taken_back(tool, terrains, tmp_path):
    maya = biped(tool, tmp_path)
    queue = list(maya.undo_queue)          # Character Setup's locators: the artist's undo
    assert queue
    maya.fail_after["setKeyframe"] = 40
    press_walk(tool, terrains["plane"])
    [message] = tool.dialogs()
    assert "stopped with an error" in message and "taken back" in message
    assert maya.calls["setKeyframe"] == 41
    assert maya.key_count() == 0
    assert maya.units == {"linear": "cm", "angle": "deg", "time": "film"}
    assert maya.undo_queue == queue and maya.chunks == []


def test_a_walk_is_one_undo_step(tool, terrains, tmp_path):
    maya = biped(tool, tmp_path)
    queue = len(maya.undo_queue)
    press_walk(tool, terrains["plane"])
    assert tool.dialogs() == []
    assert maya.key_count() > 0 and len(maya.undo_queue) == queue + 1
    assert maya.units["linear"] == "cm"
    tool.call("undo")
    assert maya.key_count() == 0 and maya.units["linear"] == "cm"
    # the script's summary: a natural biped's lead-in (ceil 1.25 steps), 4
    # steps of 12 frames, the last foot flat (ceil 0.2 step), its body
    # coming to rest (ceil 1.25 steps)
    # (the nodes: the feet, the body, then the upper body Character Setup
    # ticks by default, the biped template's)
    label = tool.value("footfallWalkStatus", "label")
    summary = re.search(r"Keyed hips L R L_ffPole R_ffPole hips_ffPelvis hips_ffChest "
                        r"hips_ffHead hips_ffL_arm hips_ffR_arm: 24 fps, frames 1 to (\d+), "
                        r"4 steps\. Script: ", label)
    assert summary and int(summary.group(1)) == 1 + 15 + 4 * 12 + 3 + 15, label


def test_warnings_of_the_walk_are_shown_after_keying(tool, terrains, tmp_path):
    maya = biped(tool, tmp_path)
    press_walk(tool, terrains["fine"], steps=12)       # a 3 m plane: the walk runs off it
    [message] = tool.dialogs()
    assert message.startswith("The walk was keyed, with warnings:")
    assert "footfall: warning: step" in message
    assert maya.key_count() > 0
    # the MEL's own warnings are the walk's, each of them shown in the dialog
    said = [line[len("footfall: warning: "):] for line in message.splitlines()
            if line.startswith("footfall: warning: ")]
    assert tool.it.warnings == said


def test_a_parented_node_asks_before_walking(tool, terrains, tmp_path):
    maya = biped(tool, tmp_path, parent="world_offset")
    maya.dialog_answers = ["Cancel"]
    press_walk(tool, terrains["plane"])
    assert "hips is under world_offset" in tool.dialogs()[-1]
    assert walk_calls(tool) == [] and maya.key_count() == 0
    maya.dialog_answers = ["Walk Anyway"]
    press_walk(tool, terrains["plane"])
    assert maya.key_count() > 0


def test_the_frame_rate_is_the_scenes(tool, terrains, tmp_path):
    maya = biped(tool, tmp_path)
    maya.units["time"] = "ntsc"
    press_walk(tool, terrains["plane"])
    assert "'--fps' '30'" in walk_calls(tool)[-1]
    assert tool.it.warnings == []         # the walk MEL finds the scene at its rate
    maya.units["time"] = "sec"
    maya.dialogs.clear()
    press_walk(tool, terrains["plane"])
    assert "is not a frame rate" in tool.dialogs()[-1]


def test_the_walk_starts_at_the_start_frame(tool, terrains, tmp_path):
    maya = biped(tool, tmp_path)
    tool.field("footfallWalkStartField", "value1", 101)
    press_walk(tool, terrains["plane"])
    assert maya.current_time == 101
    assert min(maya.keys[("L", "translateX")]) == 101


def test_windows_is_refused_plainly(tool, terrains, tmp_path):
    maya = biped(tool, tmp_path)
    tool.it.commands["about"] = lambda args: 1
    press_walk(tool, terrains["plane"])
    assert "Linux and macOS only" in tool.dialogs()[-1]
    assert walk_calls(tool) == []
    assert maya.key_count() == 0


@pytest.mark.parametrize("keep", [False, True])
def test_the_walk_sets_the_playback_range_unless_the_artist_keeps_theirs(tool, terrains,
                                                                          tmp_path, keep):
    """The walk's MEL sets Maya's playback range to the walk's frames, from
    its first to the whole frame holding its last key (the artist would
    otherwise play 1 to 120 whatever the walk's length); the optionVar
    footfallKeepPlaybackRange 1 keeps the artist's (docs/clients/maya-mel.md)."""
    maya = biped(tool, tmp_path)
    if keep:
        tool.it.option_vars["footfallKeepPlaybackRange"] = 1
    before = list(maya.playback)
    press_walk(tool, terrains["plane"])
    assert maya.key_count() > 0
    [done] = [p for p in tool.it.printed if p.startswith("Footfall: keyed ")]
    first, last = (float(x) for x in re.search(r"frames (\S+) to (\S+)", done).groups())
    if keep:
        assert maya.playback == before
    else:
        assert maya.playback == [math.floor(first), math.ceil(last)], (maya.playback, done)
        assert maya.playback != before
