"""footfall walk: the walk JSON, step counts, output formats, determinism,
--strict, placement, paths, and the options it must refuse."""

import csv
import io
import json
import math
import re

import pytest

from cli_helpers import (
    EXIT_CANTCREAT,
    EXIT_DATA,
    EXIT_NOINPUT,
    EXIT_OK,
    EXIT_USAGE,
    run,
    run_bytes,
    run_ok,
    run_ok_cached,
    terrain_info,
)

FEET_PER_GROUP = {"biped": 1, "quadruped": 1, "hexapod": 3, "spider": 4}
GROUPS = {"biped": 2, "quadruped": 4, "hexapod": 2, "spider": 2}
TOP_KEYS = ["format", "version", "terrain", "rig", "fps", "start_frame", "end_frame",
            "steps_done", "rotation_order", "steps", "feet", "body", "warnings"]
# a natural walk (the default) also says how it plays back, and of a rig
# declaring an upper body (every template does) has its nodes after the body
NATURAL_KEYS = TOP_KEYS[:9] + ["style", "interpolation", "key_tolerance"] + TOP_KEYS[9:12] \
    + ["nodes"] + TOP_KEYS[12:]
STEP_KEYS = ["foot", "group", "start", "mid", "end", "normal_start", "normal_end",
             "start_frame", "end_frame"]


def walk_json(terrain_path, rig="biped", *options):
    return json.loads(run_ok_cached(["walk", "--terrain", terrain_path, "--rig", rig, *options]))


@pytest.fixture(scope="module")
def biped_walk(biped_plane):
    """An 8-step biped walk over a large plane, parsed (natural, the default)."""
    return walk_json(biped_plane, "biped", "--steps", 8)


@pytest.fixture(scope="module")
def thesis_walk(biped_plane):
    """The same walk in the thesis style: three keys a swing."""
    return walk_json(biped_plane, "biped", "--steps", 8, "--style", "thesis")


def same_pose(a, b):
    return a["pos"] == b["pos"] and a["rot"] == b["rot"]


def flat_after(keys, frame):
    """The first planted hold (two identical keys) at or after frame."""
    return next(a for a, b in zip(keys, keys[1:]) if a["frame"] >= frame and same_pose(a, b))


def plane_for(rig, biped_plane, fine_plane):
    return biped_plane if rig == "biped" else fine_plane


# --------------------------------------------------------------------------
# The walk JSON


@pytest.mark.parametrize("style", ["natural", "thesis"])
def test_default_output_is_the_walk_json_with_every_field_in_order(biped_plane, style):
    # a thesis walk's JSON is the format's first form; a natural walk's adds
    # style, interpolation and key_tolerance (docs/walk-format.md)
    options = [] if style == "natural" else ["--style", "thesis"]
    code, out, err = run(["walk", "--terrain", biped_plane, "--rig", "biped", *options])
    assert code == EXIT_OK, err
    walk = json.loads(out)
    assert list(walk) == (NATURAL_KEYS if style == "natural" else TOP_KEYS)
    assert walk["format"] == "footfall.walk" and walk["version"] == 1
    assert walk["rig"] == "biped" and walk["rotation_order"] == "xyz"
    assert walk["steps_done"] == 8  # the default
    assert walk["warnings"] == [] and err == ""
    assert all(list(step) == STEP_KEYS for step in walk["steps"])
    if style == "natural":
        assert walk["style"] == "natural" and walk["interpolation"] == "linear"
        assert [(n["name"], n["role"]) for n in walk["nodes"]] == [
            ("biped_body_ffPelvis", "pelvis"), ("biped_body_ffChest", "chest"),
            ("biped_body_ffHead", "head"), ("biped_body_ffL_arm", "arm"),
            ("biped_body_ffR_arm", "arm"), ("L_foot_ffPole", "knee"), ("R_foot_ffPole", "knee")]
        assert all(list(n) == ["name", "role"] + (["side"] if n["role"] == "arm" else [])
                   + (["foot"] if n["role"] == "knee" else []) + ["keys"] for n in walk["nodes"])
    else:
        assert "nodes" not in walk   # a thesis walk keys no upper body


def test_walk_names_the_terrain_by_its_content_id(biped_plane, biped_walk):
    assert biped_walk["terrain"] == terrain_info(biped_plane)["id"]


def test_feet_and_body_are_named_from_the_rig(biped_walk):
    assert [f["name"] for f in biped_walk["feet"]] == ["L_foot", "R_foot"]
    assert biped_walk["body"]["name"] == "biped_body"


@pytest.mark.parametrize("rig", ["biped", "quadruped", "hexapod", "spider"])
@pytest.mark.parametrize("steps", [3, 4])
def test_step_records_are_steps_times_feet_per_group(biped_plane, fine_plane, rig, steps):
    walk = walk_json(plane_for(rig, biped_plane, fine_plane), rig, "--steps", steps)
    assert walk["warnings"] == []
    assert walk["steps_done"] == steps
    assert len(walk["steps"]) == steps * FEET_PER_GROUP[rig]


@pytest.mark.parametrize("rig", ["biped", "hexapod", "spider", "quadruped"])
def test_groups_step_in_gait_order_each_moving_all_its_feet(biped_plane, fine_plane, rig):
    spec = json.loads(run_ok_cached(["rig", "template", rig]))
    members = {g: sorted(f["name"] for f in spec["feet"] if f["group"] == g) for g in spec["gait"]}
    walk = walk_json(plane_for(rig, biped_plane, fine_plane), rig, "--steps", 4)
    per = FEET_PER_GROUP[rig]
    for k in range(4):
        records = walk["steps"][k * per:(k + 1) * per]
        group = spec["gait"][k % len(spec["gait"])]
        assert {r["group"] for r in records} == {group}
        assert sorted(r["foot"] for r in records) == members[group]


FRAMES = ["--steps", 5, "--start-frame", 10, "--frames-per-step", 6, "--fps", 30]


def test_frames_follow_start_frame_and_frames_per_step(biped_plane):
    # the thesis' frames exactly: each step a slot, the walk ends with the last
    walk = walk_json(biped_plane, "biped", *FRAMES, "--style", "thesis")
    assert walk["fps"] == 30
    assert walk["start_frame"] == 10 and walk["end_frame"] == 10 + 5 * 6
    for k, step in enumerate(walk["steps"]):
        assert (step["start_frame"], step["end_frame"]) == (10 + 6 * k, 10 + 6 * (k + 1))


def test_natural_frames_follow_start_frame_and_frames_per_step(biped_plane):
    # each step is still a slot; the feet are keyed on the slots' frames and
    # densely within (every frame a swing moves, a roll's ends between
    # frames), and the walk ends once the last feet are flat: ceil (0.2
    # slot) after the last landing
    walk = walk_json(biped_plane, "biped", *FRAMES)
    assert walk["fps"] == 30 and walk["start_frame"] == 10
    # a biped sets off over ceil(1.25 x frames per step) frames first
    lead_in = math.ceil(1.25 * 6)
    for k, step in enumerate(walk["steps"]):
        assert (step["start_frame"], step["end_frame"]) == \
            (10 + lead_in + 6 * k + 0.6, 10 + lead_in + 6 * (k + 1) - 0.6), \
            "the biped's duty factor 0.6: its swing is 0.8 of its step, centred"
    # ... and, after the closing step, the body comes to rest over the feet
    # in as many more
    assert walk["end_frame"] == 10 + lead_in + 5 * 6 + math.ceil(0.2 * 6) + math.ceil(1.25 * 6)
    feet = {f["name"]: [k["frame"] for k in f["keys"]] for f in walk["feet"]}
    for step in walk["steps"]:
        frames = feet[step["foot"]]
        assert step["start_frame"] in frames and step["end_frame"] in frames
        inside = [f for f in frames if step["start_frame"] < f < step["end_frame"]]
        assert inside == list(range(math.ceil(step["start_frame"]),
                                    math.floor(step["end_frame"]) + 1)), \
            "a swing is keyed every frame at 6 frames a step"
    for frames in feet.values():
        assert all(10 <= f <= walk["end_frame"] for f in frames)
    # the body is solved at every frame (docs/walk-format.md): keyed from
    # start_frame to end_frame, between the steps too
    body = [k["frame"] for k in walk["body"]["keys"]]
    assert body[0] == 10 and body[-1] == walk["end_frame"] and body == sorted(set(body))
    assert len(body) > 2 * (len(walk["steps"]) + 1)


def test_each_foot_is_keyed_at_lift_mid_swing_and_landing(thesis_walk):
    # the thesis' three keys a swing: lift, mid (half way), land
    keys = {f["name"]: {k["frame"]: k["pos"] for k in f["keys"]} for f in thesis_walk["feet"]}
    for step in thesis_walk["steps"]:
        mid_frame = (step["start_frame"] + step["end_frame"]) / 2
        foot = keys[step["foot"]]
        assert foot[step["start_frame"]] == step["start"]
        assert foot[mid_frame] == step["mid"]
        assert foot[step["end_frame"]] == step["end"]


def test_natural_feet_are_keyed_at_lift_apex_and_landing(biped_walk):
    # a natural swing: keyed at its lift and its landing (the heel-off and
    # heel-strike poses, off the plant's key point), through its apex (the
    # step's mid, a key between), and the foot then stands flat on its end
    for step in biped_walk["steps"]:
        keys = next(f["keys"] for f in biped_walk["feet"] if f["name"] == step["foot"])
        frames = [k["frame"] for k in keys]
        assert step["start_frame"] in frames and step["end_frame"] in frames
        swing = [k for k in keys if step["start_frame"] < k["frame"] < step["end_frame"]]
        assert step["mid"] in [k["pos"] for k in swing]
        assert flat_after(keys, step["end_frame"])["pos"] == step["end"]


@pytest.mark.parametrize("style", ["natural", "thesis"])
def test_keys_are_in_frame_order_within_the_walk(biped_walk, thesis_walk, style):
    walk = biped_walk if style == "natural" else thesis_walk
    for track in walk["feet"] + [walk["body"]]:
        frames = [k["frame"] for k in track["keys"]]
        assert frames == sorted(frames) and len(set(frames)) == len(frames)
        assert frames[0] == walk["start_frame"]
        # every track, the body's too, spans the walk (a natural walk's
        # end_frame is after the last landing's heel strike)
        assert frames[-1] == walk["end_frame"]


def test_on_a_plane_feet_land_on_it_and_swing_above_it(thesis_walk):
    # the thesis' arc: its mid exactly the step height above the plane
    for step in thesis_walk["steps"]:
        assert step["start"][1] == 0 and step["end"][1] == 0
        assert step["normal_start"] == [0, 1, 0] and step["normal_end"] == [0, 1, 0]
        assert step["mid"][1] == pytest.approx(0.15)  # the biped's step height
    for foot in thesis_walk["feet"]:
        assert all(k["pos"][1] >= 0 for k in foot["keys"])


def test_natural_feet_land_on_a_plane_and_swing_above_it(biped_walk):
    # a natural swing's apex is at least the step height (more where the
    # ground between asks for it); the foot stands flat on the plane
    for step in biped_walk["steps"]:
        assert step["start"][1] == 0 and step["end"][1] == 0
        assert step["normal_start"] == [0, 1, 0] and step["normal_end"] == [0, 1, 0]
        assert step["mid"][1] >= 0.15 - 1e-6
    for foot in biped_walk["feet"]:
        assert all(k["pos"][1] >= 0 for k in foot["keys"])
        assert flat_after(foot["keys"], biped_walk["start_frame"])["rot"] == [0, 0, 0]


def test_biped_strides_forward_its_step_length(biped_walk):
    # After the first cycle's ramp every foot travels a whole step, until
    # the natural walk's closing step: half of one, to beside the other foot
    steps = biped_walk["steps"]
    for step in steps[2:-1]:
        travel = math.dist(step["start"], step["end"])
        assert travel == pytest.approx(1.2, abs=0.05)
        assert step["end"][2] > step["start"][2]
    close = steps[-1]
    assert math.dist(close["start"], close["end"]) == pytest.approx(0.6, abs=0.05)
    other = steps[-2]["end"]
    assert abs(close["end"][2] - other[2]) <= 0.05, "the feet end side by side" 


@pytest.mark.parametrize("style", ["natural", "thesis"])
def test_step_length_and_height_options_override_the_rig(biped_plane, style):
    walk = walk_json(biped_plane, "biped", "--steps", 4, "--step-length", 0.5,
                     "--step-height", 0.3, "--style", style)
    last = len(walk["steps"]) - 1
    for k, step in enumerate(walk["steps"][2:], 2):
        closing = style == "natural" and k == last  # half a step, to beside the other foot
        assert math.dist(step["start"], step["end"]) == \
            pytest.approx(0.25 if closing else 0.5, abs=0.05)
        if style == "thesis":
            assert step["mid"][1] == pytest.approx(0.3)
        else:  # the apex: the step height at least
            assert 0.3 - 1e-6 <= step["mid"][1] < 0.4


def test_steps_zero_only_snaps_the_feet(biped_plane):
    walk = walk_json(biped_plane, "biped", "--steps", 0)
    assert walk["steps_done"] == 0 and walk["steps"] == []
    assert all(len(f["keys"]) >= 1 for f in walk["feet"])


def test_terrain_from_stdin_gives_the_same_walk(small_plane):
    code, out, err = run_bytes(["walk", "--terrain", "-", "--rig", "biped", "--steps", 2],
                               input=small_plane.read_bytes())
    assert code == EXIT_OK, err
    assert out.decode() == run_ok(["walk", "--terrain", small_plane, "--rig", "biped",
                                   "--steps", 2])


# --------------------------------------------------------------------------
# Output formats and files

SIGNATURES = {
    "json": lambda text: json.loads(text)["format"] == "footfall.walk",
    "mel": lambda text: text.startswith("// Footfall ") and "setKeyframe" in text,
    "anim": lambda text: text.startswith("animVersion 1.1;"),
    "csv": lambda text: text.startswith("kind,name,frame,tx,ty,tz,rx,ry,rz\n"),
    "svg": lambda text: "<svg" in text and text.rstrip().endswith("</svg>"),
}


@pytest.mark.parametrize("fmt", list(SIGNATURES))
def test_output_extension_picks_the_format(tmp_path, biped_plane, fmt):
    out = tmp_path / f"walk.{fmt}"
    code, stdout, err = run(["walk", "--terrain", biped_plane, "--rig", "biped", "--steps", 3,
                             "-o", out])
    assert code == EXIT_OK, err
    assert stdout == ""
    assert SIGNATURES[fmt](out.read_text())


@pytest.mark.parametrize("fmt", list(SIGNATURES))
def test_format_option_overrides_the_extension(tmp_path, biped_plane, fmt):
    other = "csv" if fmt == "json" else "json"
    out = tmp_path / f"walk.{other}"
    run_ok(["walk", "--terrain", biped_plane, "--rig", "biped", "--steps", 3,
            "--format", fmt, "-o", out])
    assert SIGNATURES[fmt](out.read_text())
    assert out.read_text() == run_ok(["walk", "--terrain", biped_plane, "--rig", "biped",
                                      "--steps", 3, "--format", fmt])


def test_unknown_extension_writes_json_only_when_asked(tmp_path, biped_plane):
    # walk.data names no format: refused without --format (tests/cli/test_refusals.py)
    out = tmp_path / "walk.data"
    run_ok(["walk", "--terrain", biped_plane, "--rig", "biped", "--steps", 2, "-o", out,
            "--format", "json"])
    assert SIGNATURES["json"](out.read_text())


def test_csv_rows_are_the_json_keys(tmp_path, biped_plane):
    args = ["walk", "--terrain", biped_plane, "--rig", "hexapod", "--steps", 3]
    walk = json.loads(run_ok(args))
    rows = list(csv.reader(io.StringIO(run_ok(args + ["--format", "csv"]))))
    assert rows[0] == ["kind", "name", "frame", "tx", "ty", "tz", "rx", "ry", "rz"]
    expected = [("foot", f["name"], k) for f in walk["feet"] for k in f["keys"]]
    expected += [("body", walk["body"]["name"], k) for k in walk["body"]["keys"]]
    # the upper body's nodes, their role as the kind (none for a template yet)
    expected += [(n["role"], n["name"], k) for n in walk.get("nodes", []) for k in n["keys"]]
    assert len(rows) - 1 == len(expected)
    for row, (kind, name, key) in zip(rows[1:], expected):
        assert row[:2] == [kind, name]
        assert [float(v) for v in row[2:]] == [key["frame"]] + key["pos"] + key["rot"]


@pytest.mark.parametrize("fmt", ["json", "mel", "svg"])
def test_the_same_command_twice_gives_identical_bytes(tmp_path, fine_plane, fmt):
    outputs = []
    for i in range(2):
        out = tmp_path / f"w{i}.{fmt}"
        run_ok(["walk", "--terrain", fine_plane, "--rig", "spider", "--steps", 5, "--turn", 7,
                "-o", out])
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1] and len(outputs[0]) > 100


def test_ascii_and_binary_terrain_give_the_same_walk(small_plane, small_plane_ascii):
    a = run_ok(["walk", "--terrain", small_plane, "--rig", "biped", "--steps", 2])
    b = run_ok(["walk", "--terrain", small_plane_ascii, "--rig", "biped", "--steps", 2])
    assert a == b


def _listing(directory):
    return sorted(p.name for p in directory.iterdir())


@pytest.mark.parametrize("where", ["missing_dir", "onto_directory", "under_a_file"])
def test_unwritable_output_exits_73_and_leaves_no_partial_file(tmp_path, small_plane, where):
    (tmp_path / "dir").mkdir()
    (tmp_path / "file").write_text("x")
    target = {"missing_dir": tmp_path / "no" / "w.json", "onto_directory": tmp_path / "dir",
              "under_a_file": tmp_path / "file" / "w.json"}[where]
    before = _listing(tmp_path)
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "biped", "--steps", 2,
                          "-o", target])
    assert code == EXIT_CANTCREAT
    assert str(target) in err
    assert _listing(tmp_path) == before
    assert _listing(tmp_path / "dir") == []
    assert (tmp_path / "file").read_text() == "x"


def test_full_stdout_exits_73():
    with open("/dev/full", "wb") as full:
        code, out, err = run_bytes(["walk", "--terrain", "-", "--rig", "biped", "--steps", 1],
                                   input=b"0 0 0 0 1 0\n", stdout=full)
    assert code == EXIT_CANTCREAT
    assert "stdout" in err


def test_an_existing_output_is_replaced_whole(tmp_path, small_plane):
    out = tmp_path / "w.json"
    out.write_text("old content " * 10000)
    run_ok(["walk", "--terrain", small_plane, "--rig", "biped", "--steps", 1, "-o", out])
    assert json.loads(out.read_text())["steps_done"] == 1
    assert _listing(tmp_path) == ["w.json"]


# --------------------------------------------------------------------------
# Warnings and --strict

WARNING = re.compile(r"footfall: warning: step (\d+): .*\b(L_foot|R_foot)\b")


def test_walking_off_a_small_plane_warns_naming_step_and_foot(small_plane):
    # the thesis' walk ends where the plane does (a natural walk stays at
    # its edge: the test below)
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "biped", "--steps", 8,
                          "--style", "thesis"])
    assert code == EXIT_OK
    walk = json.loads(out)
    assert walk["steps_done"] < 8
    assert walk["warnings"]
    lines = [line for line in err.splitlines() if "warning" in line]
    assert lines == ["footfall: warning: " + w for w in walk["warnings"]]
    assert all(WARNING.match(line) for line in lines)
    last = WARNING.match(lines[-1])
    assert int(last.group(1)) == walk["steps_done"] + 1
    assert "no foothold" in lines[-1]


def test_a_natural_walk_at_a_planes_edge_warns_naming_step_and_foot(small_plane):
    # the natural style lands each sole where the plane still carries it (at
    # most 30% over its edge) and says, step by step, that the strides fell
    # short; no foot lands off the plane
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "biped", "--steps", 8])
    assert code == EXIT_OK
    walk = json.loads(out)
    assert walk["warnings"]
    lines = [line for line in err.splitlines() if "warning" in line]
    assert lines == ["footfall: warning: " + w for w in walk["warnings"]]
    assert all(WARNING.match(line) for line in lines)
    assert any("was asked but" in line for line in lines)
    # walking along +Z on a 2 m plane (its samples' cells end at z = 1)
    sole = json.loads(run_ok_cached(["rig", "template", "biped"]))["sole"]
    for step in walk["steps"]:
        toe = step["end"][2] + sole["length"] - sole["heel"]
        assert toe - 1 <= 0.3 * sole["length"] + 1e-6, step


def test_strict_exits_65_when_the_walk_has_warnings(tmp_path, small_plane):
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "biped", "--steps", 8,
                          "--strict"])
    assert code == EXIT_DATA
    assert WARNING.search(err)
    assert "--strict" in err


def test_strict_exits_0_for_a_walk_without_warnings(biped_plane):
    code, out, err = run(["walk", "--terrain", biped_plane, "--rig", "biped", "--steps", 4,
                          "--strict"])
    assert code == EXIT_OK, err
    assert err == ""


def test_spider_walks_a_plane_sampled_at_half_its_step_length(terrain):
    # Coarse for its steps, which it may say, but the plane does not end.
    plane = terrain("plane", 4, 0.04)
    code, out, err = run(["walk", "--terrain", plane, "--rig", "spider", "--steps", 4])
    assert code == EXIT_OK
    walk = json.loads(out)
    assert walk["steps_done"] == 4
    assert not [w for w in walk["warnings"] if "no foothold" in w or "ends" in w]


# --------------------------------------------------------------------------
# Placement, turns and paths


def test_at_puts_the_body_pivot_there(biped_plane):
    walk = walk_json(biped_plane, "biped", "--steps", 2, "--at", "2,1,-1")
    first = walk["body"]["keys"][0]["pos"]
    assert first == pytest.approx([2, 1, -1], abs=0.06)
    for step in walk["steps"]:
        assert step["start"][0] == pytest.approx(2, abs=0.2)


def test_facing_turns_the_walk(biped_plane):
    walk = walk_json(biped_plane, "biped", "--steps", 4, "--facing", "1,0,0")
    for step in walk["steps"]:
        assert step["end"][0] - step["start"][0] > 0.4
        assert step["end"][2] == pytest.approx(step["start"][2], abs=0.06)


def test_turn_turns_the_heading_each_step(biped_plane):
    walk = walk_json(biped_plane, "biped", "--steps", 6, "--turn", 20)
    headings = [math.degrees(math.atan2(s["end"][0] - s["start"][0], s["end"][2] - s["start"][2]))
                for s in walk["steps"]]
    assert headings == sorted(headings)
    assert 60 < headings[-1] - headings[0] < 120


def test_spider_placed_on_a_wall_climbs_it(terrain):
    wall = terrain("wall", 3, 0.02, "ffb", "--height", 1.5)
    walk = walk_json(wall, "spider", "--steps", 6, "--at", "0,0.5,-0.2", "--facing", "0,1,0",
                     "--up", "0,0,-1")
    assert walk["warnings"] == []
    for step in walk["steps"]:
        assert step["normal_end"] == [0, 0, -1]
        assert step["end"][1] > step["start"][1]
    assert walk["body"]["keys"][-1]["pos"][1] > walk["body"]["keys"][0]["pos"][1] + 0.1


@pytest.mark.parametrize("style", ["natural", "thesis"])
@pytest.mark.parametrize("form", ["array", "object"])
def test_path_file_leads_the_walk_to_its_last_waypoint(tmp_path, biped_plane, form, style):
    points = [[0, 0, 0], [0, 0, 3], [3, 0, 3]]
    path = tmp_path / "path.json"
    path.write_text(json.dumps(points if form == "array" else {"waypoints": points}))
    walk = walk_json(biped_plane, "biped", "--path", path, "--style", style)
    if style == "thesis":
        assert walk["warnings"] == []
    else:
        # the corner's turn would bring the feet nearer than min_step_width:
        # a natural walk turns less there, and says so
        assert walk["warnings"] and all("turned less than asked" in w for w in walk["warnings"])
    assert 5 < walk["steps_done"] < 40
    end = walk["body"]["keys"][-1]["pos"]
    assert math.hypot(end[0] - 3, end[2] - 3) < 0.5


def test_path_with_too_few_steps_warns_naming_the_next_waypoint(tmp_path, biped_plane):
    path = tmp_path / "path.json"
    path.write_text("[[0,0,0],[0,0,3],[3,0,3]]")
    code, out, err = run(["walk", "--terrain", biped_plane, "--rig", "biped", "--path", path,
                          "--steps", 3])
    assert code == EXIT_OK
    assert json.loads(out)["steps_done"] == 3
    assert "waypoint" in err


@pytest.mark.parametrize(
    "text,words",
    [
        ("not json", ":1:"),
        ('{"a": 1}', "expected an array of waypoints"),
        ("[]", "expected an array of waypoints"),
        ('"x"', ":1:"),
        ("[[0,0,0],[1,2]]", "waypoint 1: expected [x, y, z]"),
        ('[[0,0,0],[1,2,"3"]]', "waypoint 1: expected [x, y, z]"),
        ("[[0,0,0],[0,0,1],[1,2,3,4]]", "waypoint 2: expected [x, y, z]"),
        ("[1,2,3]", "waypoint 0: expected [x, y, z]"),
        ('{"waypoints": 5}', "expected an array of waypoints"),
        ("[[0,0,0],[1e300,0,0]]", "path[1]"),
    ],
    ids=["not_json", "no_waypoints_key", "empty", "string", "two_numbers", "string_number",
         "four_numbers", "flat", "waypoints_not_array", "far"],
)
def test_bad_path_file_exits_65_naming_the_waypoint(tmp_path, biped_plane, text, words):
    path = tmp_path / "path.json"
    path.write_text(text)
    code, out, err = run(["walk", "--terrain", biped_plane, "--rig", "biped", "--path", path])
    assert code == EXIT_DATA
    assert words in err
    assert out == ""


def test_path_with_more_than_10000_waypoints_is_refused_naming_the_limit(tmp_path, biped_plane):
    path = tmp_path / "path.json"
    path.write_text(json.dumps([[0, 0, i * 1e-3] for i in range(10001)]))
    code, out, err = run(["walk", "--terrain", biped_plane, "--rig", "biped", "--path", path])
    assert code == EXIT_DATA
    assert "10000" in err


def test_missing_path_file_exits_66(tmp_path, biped_plane):
    code, out, err = run(["walk", "--terrain", biped_plane, "--rig", "biped",
                          "--path", tmp_path / "none.json"])
    assert code == EXIT_NOINPUT
    assert "none.json" in err


def test_directory_as_path_file_exits_66(tmp_path, biped_plane):
    code, out, err = run(["walk", "--terrain", biped_plane, "--rig", "biped", "--path", tmp_path])
    assert code == EXIT_NOINPUT


# --------------------------------------------------------------------------
# Options that must be refused


BAD_VECTORS = ["1,2", "1,2,3,4", "a,b,c", "nan,0,0", "0,inf,0", "1e400,0,0", ",,", "1;2;3", ""]


@pytest.mark.parametrize(
    "option,value",
    [("--at", v) for v in BAD_VECTORS] + [(o, v) for o in ("--facing", "--up")
                                          for v in ("1,2", "0,nan,1")],
)
def test_bad_vector_option_exits_64_naming_the_option(small_plane, option, value):
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "biped", option, value])
    assert code == EXIT_USAGE
    assert f"{option}: '{value}' is not X,Y,Z" in err
    assert out == ""


@pytest.mark.parametrize("args,words", [(["--facing", "0,0,0"], "facing"),
                                        (["--up", "0,0,0"], "up"),
                                        (["--facing", "0,1,0"], "parallel")])
def test_degenerate_orientation_is_refused_naming_it(small_plane, args, words):
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "biped", *args])
    assert code in (EXIT_USAGE, EXIT_DATA)
    assert words in err
    assert out == ""


@pytest.mark.parametrize(
    "option,value",
    [("--steps", "-1"), ("--steps", "1000000000"), ("--steps", "2.5"), ("--steps", ""),
     ("--frames-per-step", "0"), ("--max-points", "0"), ("--fps", "nan"),
     ("--step-length", "inf"), ("--start-frame", "1e999")],
)
def test_malformed_number_option_exits_64_naming_it(small_plane, option, value):
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "biped", option, value])
    assert code == EXIT_USAGE
    assert option in err
    assert out == ""


@pytest.mark.parametrize(
    "option,value",
    [("--fps", "0"), ("--fps", "1e6"), ("--step-length", "0"), ("--step-length", "-1"),
     ("--step-height", "-1"), ("--turn", "181"), ("--max-turn", "0"), ("--slope-adapt", "-1"),
     ("--start-frame", "1e300")],
)
def test_out_of_range_option_exits_64_naming_it(small_plane, option, value):
    # Like --steps -1: a value the option cannot take is a usage error.
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "biped", option, value])
    assert code == EXIT_USAGE
    assert f"{option}: " in err and "outside" in err
    assert out == ""


def test_accepted_fps_is_written_as_a_positive_rate(small_plane):
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "biped", "--steps", 1,
                          "--fps", "1e-300"])
    if code == EXIT_OK:
        assert json.loads(out)["fps"] > 0
    else:
        assert code in (EXIT_USAGE, EXIT_DATA) and "fps" in err


def test_max_points_below_the_terrain_is_refused_naming_the_limit(small_plane):
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "biped",
                          "--max-points", 1000])
    assert code == EXIT_DATA
    assert "1000" in err and "limit" in err
