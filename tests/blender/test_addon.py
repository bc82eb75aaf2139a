"""The Blender add-on, headless: Generate keys the feet and the body at the
walk's frames, on the terrain's surface, the same in-process and on a farm;
a failure keys nothing."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blender_harness import BLENDER, REPO, footfall, free_port, imported_terrain, run_blender

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "lib"))
from walkfigures import angle_between, euler_matrix, play  # noqa: E402

SEPARATION = 0.1


def biped(**settings):
    """A biped facing -Y (Blender's front) on hills."""
    base = {"steps": 6, "frames_per_step": 10, "step_length": 0.6, "step_height": 0.12,
            "separation": SEPARATION, "mode": "LOCAL"}
    base.update(settings)
    return {
        "terrain": {"kind": "hills", "n": 40, "size": 8, "height": 0.25},
        "feet": [{"name": "Foot.L", "location": [0.1, 1.5, 0.3]},
                 {"name": "Foot.R", "location": [-0.1, 1.5, 0.3]}],
        "body": {"name": "Hips", "location": [0, 1.5, 1.0]},
        "settings": base,
        "operations": ["generate"],
    }


def quadruped():
    """Four feet, each its own group (LH, LF, RH, RF), body aligned."""
    y = 1.0
    return {
        "terrain": {"kind": "hills", "n": 30, "size": 6, "height": 0.2},
        "feet": [{"name": "LH", "location": [0.15, y + 0.4, 0.2]},
                 {"name": "LF", "location": [0.15, y - 0.4, 0.2]},
                 {"name": "RH", "location": [-0.15, y + 0.4, 0.2]},
                 {"name": "RF", "location": [-0.15, y - 0.4, 0.2]}],
        "body": {"name": "Spine", "location": [0, y, 0.6]},
        "settings": {"steps": 8, "frames_per_step": 8, "step_length": 0.4,
                     "step_height": 0.08, "separation": 0.05, "body_mode": "ALIGNED",
                     "mode": "LOCAL"},
        "operations": ["generate"],
    }


def tilted():
    """A biped on a plane tilted towards (0.2, 0.3, 1), its body turned 90
    degrees so its -Y faces +X: it walks along +X."""
    return {
        "terrain": {"kind": "tilted", "n": 12, "size": 6, "normal": [0.2, 0.3, 1.0]},
        "feet": [{"name": "Foot.L", "location": [-2.0, 0.1, 0.5]},
                 {"name": "Foot.R", "location": [-2.0, -0.1, 0.5]}],
        "body": {"name": "Hips", "location": [-2.0, 0, 1.2], "rotation": [0, 0, 90]},
        "settings": {"steps": 5, "frames_per_step": 12, "step_length": 0.6,
                     "step_height": 0.1, "separation": SEPARATION, "mode": "LOCAL"},
        "operations": ["generate"],
    }


def expected_walk(out, settings, *options, start_frame=1, fps=24):
    """The same walk made by the C command from the rig and the terrain mesh
    the add-on exported (footfall terrain import of its PLY); options: more
    of footfall walk's (--style thesis, --key-tolerance 0)."""
    terrain, _id = imported_terrain(out["mesh"], out["separation"], Path(out["mesh"]).parent)
    return footfall("walk", "--terrain", terrain, "--rig", out["rig"],
                    "--steps", settings["steps"], "--frames-per-step",
                    settings["frames_per_step"], "--start-frame", start_frame, "--fps", fps,
                    "--turn", settings.get("turn", 0), *options).decode()


def walk_of(text):
    from footfall import Walk
    return Walk.from_json(text)


def nothing_keyed(out):
    for name, obj in out["objects"].items():
        assert obj["fcurves"] == {}, f"{name} was keyed: {sorted(obj['fcurves'])}"
        assert obj["rest"] is None, f"{name} kept a rest pose"
    assert out["walk"] is None


def interpolations(walk, track):
    """What each key's segment must be: a natural walk's all LINEAR (its keys
    are for linear playback); a thesis walk's LINEAR exactly over the planted
    holds (two identical keys), BEZIER elsewhere."""
    keys = track.keys
    if walk.style == "natural":
        return ["LINEAR"] * len(keys)
    return ["LINEAR" if i + 1 < len(keys) and keys[i].pos == keys[i + 1].pos
            and keys[i].rot == keys[i + 1].rot else "BEZIER" for i in range(len(keys))]


def check_keys(out, walk):
    """Every node's six F-curves hold the walk's keys: frames, values, and
    each segment's interpolation (interpolations)."""
    tracks = list(walk.feet) + [walk.body]
    assert list(out["objects"]) and len(out["objects"]) == len(tracks)
    for (name, obj), track in zip(out["objects"].items(), tracks):
        frames = [k.frame for k in track.keys]
        assert obj["rotation_mode"] == "XYZ"
        assert obj["rest"] is not None and len(obj["rest"]) == 16
        for path in ("location", "rotation_euler"):
            for axis in range(3):
                curve = obj["fcurves"][f"{path}[{axis}]"]
                assert [p[0] for p in curve] == pytest.approx(frames, abs=1e-4), (name, path)
                assert [p[2] for p in curve] == interpolations(walk, track), (name, path, axis)
                yield name, path, axis, curve, track


#: How far from the mesh a foot may stand while it holds still. A thesis
#: foot stands on a terrain sample, which lies on the mesh. A natural foot
#: stands on the plane fitted to the samples under its sole, raised onto the
#: highest of them, so its key point may be above the mesh between samples:
#: within the issue's 1 cm of support.
ON_SURFACE = {"thesis": lambda separation: 1e-3 * separation,
              "natural": lambda separation: 0.01}


def check_on_surface(out, separation, walk):
    """While a foot's keys hold still (a planted foot) it stands where its
    key says, on the mesh, and does not move."""
    planted = 0
    reach = ON_SURFACE[walk.style](separation)
    for name, rows in out["planted"].items():
        for row in rows:
            first = row["samples"][0]["position"]
            assert first == pytest.approx(row["key"], abs=1e-5), (name, row)
            for sample in row["samples"]:
                assert sample["distance"] < reach, (name, sample)
                assert sample["position"] == pytest.approx(first, abs=1e-6), (name, row)
                planted += 1
    assert planted > 0


@pytest.fixture(scope="module")
def biped_local(tmp_path_factory):
    directory = tmp_path_factory.mktemp("biped_local")
    config = biped()
    config["export_dir"] = str(directory)
    config["play"] = True
    return config, run_blender(directory, "walk_scene", config)


def test_biped_generate_keys_the_walk_on_the_surface(biped_local):
    config, out = biped_local
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    expected = expected_walk(out, config["settings"])
    assert out["walk"] == expected  # the add-on's walk is the C command's, byte for byte
    walk = walk_of(expected)
    assert walk.steps_done == 6 and walk.warnings == []
    assert out["sampled"]["sampler"] == "footfall terrain import"
    assert "footfall terrain import" in out["last_result"]
    for _name, path, axis, curve, track in check_keys(out, walk):
        for point, key in zip(curve, track.keys):
            want = key.pos[axis] if path == "location" else math.radians(key.rot[axis])
            assert point[1] == pytest.approx(want, abs=1e-5)
    check_on_surface(out, SEPARATION, walk)
    assert "6 of 6 steps" in out["last_result"]


def played_poses(out, name):
    """An object's location (metres) and rotation_euler (degrees) as Blender
    played its F-curves at every frame (walk_scene.py's "play")."""
    curves = out["played"]["curves"][name]
    location = np.array([curves[f"location[{i}]"] for i in range(3)]).T
    euler = np.degrees(np.array([curves[f"rotation_euler[{i}]"] for i in range(3)]).T)
    return location, euler


def assert_plays(out, walk, path):
    """Blender's F-curves of every node, at every frame of the walk, within
    2 mm and 0.5 degrees of `path` (a footfall.Walk with the walk's tracks)
    played linearly: the position, the rotation between, and each Euler
    angle. The biped's nodes are unrotated and unparented at rest, so their
    channels are the walk's own values."""
    frames = out["played"]["frames"]
    assert frames == [float(f) for f in range(int(walk.start_frame), int(walk.end_frame) + 1)]
    for name, track, reference in zip(out["objects"], walk.tracks(), path.tracks()):
        rest = np.array(out["objects"][name]["rest"]).reshape(4, 4)
        assert np.allclose(rest[:3, :3], np.eye(3)), name
        location, euler = played_poses(out, name)
        keys = reference.keys
        for i, frame in enumerate(frames):
            pos, rot = play(reference, frame)
            moved = float(np.linalg.norm(location[i] - pos))
            turned = angle_between(euler_matrix(euler[i]), rot)
            assert moved <= 0.002 and turned <= 0.5, (name, frame, moved, turned)
        for c in range(3):
            want = np.interp(frames, [k.frame for k in keys], [k.rot[c] for k in keys])
            assert np.max(np.abs(euler[:, c] - want)) <= 0.5, (name, c)


def test_a_natural_walk_is_keyed_linear_and_plays_the_engines_path(biped_local):
    """Generate's natural walk: every keyframe LINEAR, so Blender plays, at
    every frame, the walk JSON played linearly and the engine's own path
    (the same walk keyed every frame, --key-tolerance 0), within 2 mm and
    0.5 degrees. Bezier handles through the same keys would not."""
    config, out = biped_local
    walk = walk_of(out["walk"])
    assert walk.style == "natural"
    for obj in out["objects"].values():
        assert {p[2] for curve in obj["fcurves"].values() for p in curve} == {"LINEAR"}
    path = walk_of(expected_walk(out, config["settings"], "--key-tolerance", 0))
    assert path.key_tolerance == 0 and path.end_frame == walk.end_frame
    assert_plays(out, walk, walk)
    assert_plays(out, walk, path)


def test_a_thesis_walk_is_keyed_bezier_with_linear_holds(biped_local, tmp_path):
    """The same biped's walk made in the thesis style (footfall walk --style
    thesis) and keyed as Generate keys its walk: as before natural walks,
    Bezier between the lift, mid and land keys, linear over the planted
    holds, the feet on the surface while they hold."""
    config, local = biped_local
    thesis = tmp_path / "thesis.json"
    thesis.write_text(expected_walk(local, config["settings"], "--style", "thesis"))
    config = biped()
    config.update(operations=[], apply_walk=str(thesis), play=True)
    out = run_blender(tmp_path, "walk_scene", config)
    walk = walk_of(out["walk"])
    assert walk.style == "thesis" and walk.steps_done == 6
    for _name, path, axis, curve, track in check_keys(out, walk):
        for point, key in zip(curve, track.keys):
            want = key.pos[axis] if path == "location" else math.radians(key.rot[axis])
            assert point[1] == pytest.approx(want, abs=1e-5)
    check_on_surface(out, SEPARATION, walk)
    # Blender's Bezier is not the keys played linearly: that is the thesis walk's
    location, _euler = played_poses(out, "Foot.L")
    frames = out["played"]["frames"]
    linear = np.array([play(walk.feet[0], f)[0] for f in frames])
    assert np.max(np.linalg.norm(location - linear, axis=1)) > 0.005


def test_quadruped_generate(tmp_path):
    config = quadruped()
    config["export_dir"] = str(tmp_path)
    out = run_blender(tmp_path, "walk_scene", config)
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    expected = expected_walk(out, config["settings"])
    assert out["walk"] == expected
    walk = walk_of(expected)
    assert walk.steps_done == 8
    assert [s.group for s in walk.steps[:4]] == ["G1", "G2", "G3", "G4"]
    for _name, path, axis, curve, track in check_keys(out, walk):
        if path == "location":
            assert [p[1] for p in curve] == pytest.approx([k.pos[axis] for k in track.keys],
                                                          abs=1e-5)
    check_on_surface(out, 0.05, walk)


def test_tilted_plane_orients_feet_along_the_normal(tmp_path):
    config = tilted()
    config["export_dir"] = str(tmp_path)
    out = run_blender(tmp_path, "walk_scene", config)
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    walk = walk_of(out["walk"])
    assert out["walk"] == expected_walk(out, config["settings"])
    assert walk.steps_done == 5
    normal = [0.2, 0.3, 1.0]
    length = math.sqrt(sum(c * c for c in normal))
    normal = [c / length for c in normal]
    checked = 0
    for name, rows in out["planted"].items():
        for row in rows:
            if row["step"] >= 0:  # planted where a step landed: its normal_end
                want = walk.steps[row["step"]].normal_end
            else:
                want = next(s.normal_start for s in walk.steps if s.foot == name.replace(".", "_"))
            assert want == pytest.approx(normal, abs=1e-4)
            for sample in row["samples"]:
                up = sample["up"]
                assert sum(u * w for u, w in zip(up, want)) > 1 - 1e-6, (name, sample, want)
                checked += 1
    assert checked > 10
    # The foot's rotation keys are not zero: the tilt came through the Euler angles.
    foot = out["objects"]["Foot.L"]["fcurves"]
    assert abs(foot["rotation_euler[0]"][0][1]) > 0.1 or abs(foot["rotation_euler[1]"][0][1]) > 0.1
    # The body keeps its rest turn (90 degrees about Z) on top of the walk's rotation,
    # and walks along +X, the way its -Y faced.
    body = out["objects"]["Hips"]["fcurves"]
    assert all(abs(p[1] - math.pi / 2) < 1e-4 for p in body["rotation_euler[2]"])
    xs = [p[1] for p in body["location[0]"]]
    assert xs[-1] - xs[0] > 1.0
    check_on_surface(out, SEPARATION, walk)


def test_farm_gives_the_same_keys(tmp_path, farm, biped_local):
    _config, local = biped_local
    config = biped(mode="FARM", endpoint=farm.endpoint, timeout=20, retries=1)
    out = run_blender(tmp_path, "walk_scene", config)
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    assert out["walk"] == local["walk"]
    for name, obj in out["objects"].items():
        assert obj["fcurves"] == local["objects"][name]["fcurves"], name


def test_lost_farm_reports_and_keys_nothing(tmp_path):
    endpoint = f"tcp://127.0.0.1:{free_port()}"  # nothing listens here
    config = biped(mode="FARM", endpoint=endpoint, timeout=0.4, retries=1)
    out = run_blender(tmp_path, "walk_scene", config)
    operation = out["operations"][0]
    assert operation["result"] == ["CANCELLED"]
    assert "nothing was keyed" in operation["error"]
    assert "the farm did not answer" in operation["error"] and endpoint in operation["error"]
    assert operation["seconds"] < 0.4 * 2 + 10  # bounded by timeout x (retries + 1)
    nothing_keyed(out)


def test_bad_command_reports_and_keys_nothing(tmp_path):
    config = biped(command=str(tmp_path / "no-such-footfall"))
    out = run_blender(tmp_path, "walk_scene", config)
    operation = out["operations"][0]
    assert operation["result"] == ["CANCELLED"]
    assert "no-such-footfall" in operation["error"] and "nothing was keyed" in operation["error"]
    nothing_keyed(out)


def test_locked_channel_reports_and_keys_nothing(tmp_path):
    config = biped()
    config["feet"][0]["lock_location"] = ["Z"]
    out = run_blender(tmp_path, "walk_scene", config)
    operation = out["operations"][0]
    assert operation["result"] == ["CANCELLED"]
    assert "Foot.L.location[Z] is locked" in operation["error"]
    nothing_keyed(out)


def test_undo_removes_the_walk(tmp_path):
    config = biped(steps=2)
    config["undo_after"] = True
    config["measure"] = False
    out = run_blender(tmp_path, "walk_scene", config)
    assert out["operations"][0]["result"] == ["FINISHED"]
    nothing_keyed(out)


def test_clear_keys_restores_the_rest_pose(tmp_path):
    config = biped(steps=2)
    config["operations"] = ["generate", "clear"]
    config["measure"] = False
    out = run_blender(tmp_path, "walk_scene", config)
    assert [op["result"] for op in out["operations"]] == [["FINISHED"], ["FINISHED"]]
    for name, obj in out["objects"].items():
        assert obj["fcurves"] == {}, name
        assert obj["rest"] is None
    foot = out["objects"]["Foot.L"]["matrix_world"]
    assert [foot[0][3], foot[1][3], foot[2][3]] == pytest.approx([0.1, 1.5, 0.3], abs=1e-6)


def test_snap_puts_feet_on_the_terrain_without_keys(tmp_path):
    config = biped()
    config["operations"] = ["snap"]
    config["measure"] = False
    out = run_blender(tmp_path, "walk_scene", config)
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    foot = out["objects"]["Foot.L"]
    assert foot["fcurves"] == {}
    z = foot["matrix_world"][2][3]
    x, y = foot["matrix_world"][0][3], foot["matrix_world"][1][3]
    ground = 0.25 * math.sin(x * 1.1 + 0.3) * math.cos(y * 0.8)
    assert abs(z - ground) < 0.02  # on the ground (the grid's facets are 0.2 wide)
    assert abs(z - 0.3) > 0.05  # and moved there from where it stood


def test_generating_again_starts_from_the_same_rest(tmp_path, biped_local):
    """The second Generate walks from the stored rest pose, not from where the
    first walk left the feet: the same keys."""
    _config, local = biped_local
    config = biped()
    config["operations"] = ["generate", "generate"]
    config["measure"] = False
    out = run_blender(tmp_path, "walk_scene", config)
    assert [op["result"] for op in out["operations"]] == [["FINISHED"], ["FINISHED"]]
    assert out["walk"] == local["walk"]
    for name, obj in out["objects"].items():
        assert obj["fcurves"] == local["objects"][name]["fcurves"], name


def test_the_terrain_is_the_command_lines_import_of_the_mesh(tmp_path):
    """The terrain the add-on walks on (a moved, turned, scaled ground) has the
    id footfall terrain import gives the PLY the add-on hands it, and the
    PLY Blender's own exporter writes of the same object."""
    config = biped(steps=2)
    config["terrain"].update(location=[0.3, -0.2, 0.1], rotation=[4, -3, 20],
                             scale=[1.1, 0.9, 1.0])
    config["export_dir"] = str(tmp_path)
    config["measure"] = False
    out = run_blender(tmp_path, "walk_scene", config)
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    assert out["separation"] == "0.1"  # the panel's float32 0.1, as typed
    _path, mine = imported_terrain(out["mesh"], out["separation"], tmp_path, "mine")
    _path, blenders = imported_terrain(out["blender_mesh"], out["separation"], tmp_path,
                                       "blenders")
    walk = walk_of(out["walk"])
    assert walk.terrain == out["sampled"]["id"] == mine == blenders
    assert walk.steps_done == 2


def test_a_large_ground_is_imported_by_the_command(tmp_path):
    """A 20 x 20 m ground of 20 000 triangles at 0.05 m (about 108 000
    samples), as the artist's Generate makes it; docs/clients/blender.md
    gives the time it takes."""
    config = biped(steps=2, separation=0.05)
    config["terrain"] = {"kind": "hills", "n": 100, "size": 20, "height": 0.3}
    config["export_dir"] = str(tmp_path)
    config["measure"] = False
    out = run_blender(tmp_path, "walk_scene", config)
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    _path, imported = imported_terrain(out["mesh"], out["separation"], tmp_path)
    assert walk_of(out["walk"]).terrain == out["sampled"]["id"] == imported
    assert 0.9 < out["sampled"]["samples"] / (0.70 * 400 / 0.05 ** 2) < 1.15


def test_farm_without_the_command_samples_in_numpy(tmp_path, farm):
    """On a farm, with no footfall command on this machine, the mesh is
    sampled by footfall.sampling: another terrain id, and the walk is made."""
    config = biped(mode="FARM", endpoint=farm.endpoint, timeout=20, retries=1, steps=3)
    config["measure"] = True
    out = run_blender(tmp_path, "walk_scene", config,
                      env={"FOOTFALL_BIN": str(tmp_path / "no-footfall-here")})
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    assert out["sampled"]["sampler"] == "footfall.sampling"
    assert "footfall.sampling" in out["last_result"]
    walk = walk_of(out["walk"])
    assert walk.terrain == out["sampled"]["id"] and walk.steps_done == 3
    check_on_surface(out, SEPARATION, walk)


def test_an_import_error_is_reported_and_keys_nothing(tmp_path):
    """footfall terrain import's refusal (too many samples for the separation)
    in its own words, naming the object, and nothing keyed."""
    config = biped(separation=0.0001)
    out = run_blender(tmp_path, "walk_scene", config)
    operation = out["operations"][0]
    assert operation["result"] == ["CANCELLED"]
    error = operation["error"]
    assert "nothing was keyed" in error and "Ground's mesh" in error, error
    assert "max_points limit of 50000000" in error and "(exit_65)" in error, error
    assert "/tmp" not in error and "terrain.ply" not in error
    nothing_keyed(out)


def test_a_mesh_without_faces_is_reported_and_keys_nothing(tmp_path):
    config = biped()
    config["terrain"]["no_faces"] = True
    out = run_blender(tmp_path, "walk_scene", config)
    operation = out["operations"][0]
    assert operation["result"] == ["CANCELLED"]
    assert "Ground: the mesh has no faces" in operation["error"], operation["error"]
    nothing_keyed(out)


def test_parented_nodes_with_delta_transforms_land_on_the_surface(tmp_path):
    """Feet and body under a turned Root (Ctrl+P's parent inverse, the Root
    moved afterwards), with delta transforms, in a session that turned the
    add-on off and on twice: the keys put every node where the walk says,
    the feet on the mesh."""
    config = biped()
    config["others"] = [{"name": "Root", "location": [0.2, 0.1, 0.0], "rotation": [0, 0, 15],
                         "moved_to": [0.4, 0.3, 0.05]}]
    config["feet"][0].update(parent="Root", delta_location=[0.0, 0.0, 0.2])
    config["feet"][1].update(parent="Root", delta_rotation=[0, 0, 30])
    config["body"].update(parent="Root", delta_location=[0.05, 0, 0], delta_rotation=[0, 0, 10])
    config["register_cycles"] = 2
    config["export_dir"] = str(tmp_path)
    out = run_blender(tmp_path, "walk_scene", config)
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    assert out["walk"] == expected_walk(out, config["settings"])
    walk = walk_of(out["walk"])
    for (name, obj), track in zip(out["objects"].items(), walk.tracks()):
        world = obj["matrix_world"]  # at frame 1, the walk's first key
        assert [world[0][3], world[1][3], world[2][3]] == pytest.approx(track.keys[0].pos,
                                                                        abs=1e-5), name
    check_on_surface(out, SEPARATION, walk)


def test_a_foot_parented_to_the_body_is_refused(tmp_path):
    config = biped()
    config["feet"][0]["parent"] = "Hips"
    out = run_blender(tmp_path, "walk_scene", config)
    operation = out["operations"][0]
    assert operation["result"] == ["CANCELLED"]
    assert "Foot.L is a child of Hips, which the walk also moves" in operation["error"]
    nothing_keyed(out)


def test_objects_blender_does_not_evaluate_are_refused(tmp_path):
    """A terrain in an excluded collection and a body disabled in viewports
    have stale world matrices: named, and nothing keyed. (Here nothing
    else pulls them into the depsgraph; when something does, a child of
    theirs or a rebuilt relation, Blender evaluates them and the check lets
    them through.)"""
    config = biped()
    config["terrain"]["exclude"] = True
    config["body"]["hide_viewport"] = True
    out = run_blender(tmp_path, "walk_scene", config)
    operation = out["operations"][0]
    assert operation["result"] == ["CANCELLED"]
    for name in ("Ground", "Hips"):
        assert f"{name} is not in the view layer" in operation["error"], operation["error"]
    nothing_keyed(out)


def test_feet_beside_the_terrain_are_refused_by_generate_and_snap(tmp_path):
    """A foot 26 m off the ground's edge, another half a metre off it (less
    than a step): the engine's standing pose would carry them to the nearest
    ground; both operators name them and leave them."""
    config = biped()
    config["feet"][0]["location"] = [30, 1.5, 0.3]
    config["feet"][1]["location"] = [4.5, 1.5, 0.3]
    config["operations"] = ["generate", "snap"]
    out = run_blender(tmp_path, "walk_scene", config)
    for operation in out["operations"]:
        assert operation["result"] == ["CANCELLED"], operation
        for name in ("Foot.L", "Foot.R"):
            assert f"{name} is not over the terrain" in operation["error"], operation["error"]
    nothing_keyed(out)
    foot = out["objects"]["Foot.L"]["matrix_world"]
    assert [foot[0][3], foot[1][3], foot[2][3]] == pytest.approx([30, 1.5, 0.3], abs=1e-6)


def test_a_walk_of_no_steps_is_refused(tmp_path):
    """Feet at the ground's edge, facing off it: the first step finds no
    foothold; Generate says so in the walk's words and keys nothing."""
    config = biped()
    for spec in config["feet"] + [config["body"]]:
        spec["location"][1] = -3.95
    out = run_blender(tmp_path, "walk_scene", config)
    operation = out["operations"][0]
    assert operation["result"] == ["CANCELLED"], operation
    assert "the walk made 0 of 6 steps" in operation["error"]
    assert "found no foothold" in operation["error"], operation["error"]
    nothing_keyed(out)


def test_a_keying_failure_part_way_keys_nothing(tmp_path):
    """Blender refusing a key at the second node: reported, no traceback, the
    first node's keys dropped with it, the artist's own key and action as
    they were, no stray action left."""
    config = biped()
    config["feet"][0]["key_at"] = 200
    config["fail_keying_at"] = 2
    config["measure"] = False
    out = run_blender(tmp_path, "walk_scene", config)
    operation = out["operations"][0]
    assert operation["result"] == ["CANCELLED"], operation
    assert "nothing was keyed: keying failed: the test's failure at node 2" in operation["error"]
    assert "Traceback" not in operation["error"]
    foot = out["objects"].pop("Foot.L")
    assert sorted(foot["fcurves"]) == [f"location[{i}]" for i in range(3)]
    for i, value in enumerate([0.1, 1.5, 0.3]):
        [(frame, got, _interpolation)] = foot["fcurves"][f"location[{i}]"]
        assert (frame, got) == pytest.approx((200.0, value), abs=1e-6)
    assert foot["rest"] is None
    nothing_keyed(dict(out, walk=None))
    assert out["actions"] == ["Foot.LAction"]


def test_the_scenes_rate_and_first_frame_are_the_walks(tmp_path):
    """NTSC (30 / 1.001 fps) and a scene starting at frame 101: the walk is
    made at the scene's true rate and its keys start at frame 101; the
    artist's key at frame 200, outside the walk, is kept in its action."""
    config = biped(steps=2, frames_per_step=12)
    config.update(fps=30, fps_base=1.001, scene_start=101, measure=False)
    config["feet"][0]["key_at"] = 200
    out = run_blender(tmp_path, "walk_scene", config)
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    walk = walk_of(out["walk"])
    assert walk.fps == pytest.approx(30 / 1.001, abs=1e-5)
    # two steps of 12 frames from 101, with a natural biped's setting off
    # from rest before them and its feet rolling flat and its body settling
    # after (docs/how-walks-are-made.md): each at most a step and a half
    assert walk.start_frame == 101 and 101 + 2 * 12 <= walk.end_frame <= 101 + 5 * 12
    frames = [p[0] for p in out["objects"]["Foot.R"]["fcurves"]["location[0]"]]
    assert frames[0] == 101 and frames[-1] == pytest.approx(walk.end_frame)
    curve = out["objects"]["Foot.L"]["fcurves"]["location[0]"]
    assert [p[0] for p in curve[:-1]] == pytest.approx([k.frame for k in walk.feet[0].keys])
    assert curve[-1][:2] == pytest.approx([200.0, 0.1])
    assert out["actions"] == ["Foot.LAction", "Foot.RAction", "HipsAction"]


@pytest.mark.parametrize("set_range", [True, False])
def test_the_scenes_frame_range_becomes_the_walks(tmp_path, set_range):
    """After Generate the scene plays the walk's frames, from its first to
    the whole frame that holds its last key (Blender's default 1 to 250
    showed 100 frames of nothing after a walk ending at 145); "Set frame
    range" off leaves the artist's range as it was."""
    config = biped(steps=2, frames_per_step=12)
    config.update(scene_start=11, measure=False)
    config["settings"]["set_frame_range"] = set_range
    out = run_blender(tmp_path, "walk_scene", config)
    assert out["operations"][0]["result"] == ["FINISHED"], out["operations"]
    walk = walk_of(out["walk"])
    if set_range:
        assert out["frame_range"] == [11, math.ceil(walk.end_frame)], (out["frame_range"],
                                                                       walk.end_frame)
        assert out["frame_range"][1] < 250
    else:
        assert out["frame_range"] == [11, 250]


def test_a_body_linked_from_a_library_is_refused_by_every_operator(tmp_path):
    """The body (keyed in its library) linked in: Generate and Snap refuse
    it, and so does Clear keys, naming it, instead of a traceback."""
    config = biped()
    config["body"]["key_at"] = 200
    config["link_body"] = True
    config["operations"] = ["generate", "snap", "clear"]
    config["measure"] = False
    out = run_blender(tmp_path, "walk_scene", config)
    for operation in out["operations"]:
        assert operation["result"] == ["CANCELLED"], operation
        assert "Hips is linked from" in operation["error"], operation["error"]
        assert "Traceback" not in operation["error"]
    assert len(out["objects"]["Hips"]["fcurves"]) == 3  # its library keys, as they were


def test_the_addon_linked_into_blenders_addons_folder_finds_the_package(tmp_path):
    # The install docs/clients/blender.md gives: a link in the user's add-ons
    # folder, and no PYTHONPATH. The add-on must find clients/python beside
    # the link's target, not beside the link.
    addons = tmp_path / "scripts" / "addons"
    addons.mkdir(parents=True)
    (addons / "footfall_blender").symlink_to(REPO / "clients" / "blender" / "footfall_blender")
    out = tmp_path / "enabled.json"
    script = ("import addon_utils, json, sys\n"
              "module = addon_utils.enable('footfall_blender', default_set=True)\n"
              "import footfall\n"
              f"json.dump({{'enabled': module is not None, 'package': footfall.__file__}}, "
              f"open({str(out)!r}, 'w'))\n")
    environment = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    environment["BLENDER_USER_SCRIPTS"] = str(tmp_path / "scripts")
    result = subprocess.run([BLENDER, "-b", "--factory-startup", "--python-exit-code", "1",
                             "--python-expr", script], capture_output=True, timeout=300,
                            env=environment, cwd=tmp_path)
    assert result.returncode == 0, result.stderr.decode(errors="replace")[-3000:]
    found = json.loads(out.read_text())
    assert found["enabled"]
    assert Path(found["package"]).resolve().parent == REPO / "clients" / "python" / "footfall"
