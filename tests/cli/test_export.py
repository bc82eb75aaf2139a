"""footfall export and footfall walk --format usda|gltf|glb: which format is
written (by name, by extension), that export of a walk's JSON writes the same
bytes as walk itself, --with-terrain and its checks, and the errors (missing
and bad files, a terrain that is not the walk's, an unwritable output, usage).
The files' contents are checked in the unit tests (test_write_export.c) and
by real importers and the Khronos validator in tests/export."""

import json
import struct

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
    terrain_info,
)

FORMATS = ["usda", "gltf", "glb"]


@pytest.fixture(scope="module")
def hills(terrain):
    """6 m hills at 0.1 m (3,600 samples)."""
    return terrain("hills", 6, 0.1)


@pytest.fixture(scope="module")
def walk_file(hills, tmp_path_factory):
    path = tmp_path_factory.mktemp("walk") / "walk.json"
    run_ok(["walk", "--terrain", hills, "--rig", "quadruped", "--steps", 6, "--turn", 4,
            "-o", path])
    return path


def walk_bytes(hills, *options):
    code, out, err = run_bytes(["walk", "--terrain", hills, "--rig", "quadruped", "--steps", 6,
                                "--turn", 4, *options])
    assert code == EXIT_OK, err
    return out


def looks_like(fmt, data):
    if fmt == "usda":
        return data.startswith(b"#usda 1.0\n")
    if fmt == "gltf":
        return json.loads(data)["asset"]["version"] == "2.0"
    return data[:4] == b"glTF" and struct.unpack_from("<I", data, 8)[0] == len(data)


@pytest.mark.parametrize("fmt", FORMATS)
def test_walk_writes_each_format_by_name_and_by_extension(hills, tmp_path, fmt):
    by_name = walk_bytes(hills, "--format", fmt)
    assert looks_like(fmt, by_name)
    out = tmp_path / f"walk.{fmt}"
    walk_bytes(hills, "-o", out)
    assert out.read_bytes() == by_name
    # --format wins over the extension
    other = tmp_path / "walk.json"
    walk_bytes(hills, "--format", fmt, "-o", other)
    assert other.read_bytes() == by_name


@pytest.mark.parametrize("fmt", FORMATS)
def test_export_writes_what_walk_writes(hills, walk_file, tmp_path, fmt):
    direct = walk_bytes(hills, "--format", fmt)
    code, out, err = run_bytes(["export", walk_file, "--format", fmt])
    assert code == EXIT_OK and err == "", err
    assert out == direct
    path = tmp_path / f"again.{fmt}"
    run_ok(["export", walk_file, "-o", path])
    assert path.read_bytes() == direct
    # with the terrain, as walk --with-terrain writes it, and larger
    with_terrain = walk_bytes(hills, "--format", fmt, "--with-terrain")
    code, out, err = run_bytes(["export", walk_file, "--format", fmt, "--with-terrain",
                                "--terrain", hills])
    assert code == EXIT_OK, err
    assert out == with_terrain and len(out) > len(direct) + 3600 * 24


def test_export_json_gives_back_the_walk(walk_file):
    code, out, err = run_bytes(["export", walk_file, "--format", "json"])
    assert code == EXIT_OK, err
    assert out == walk_file.read_bytes()


def test_with_terrain_carries_every_sample(hills):
    count = terrain_info(hills)["points"]
    usda = walk_bytes(hills, "--format", "usda", "--with-terrain").decode()
    points = usda.split("point3f[] points = [", 1)[1].split("]", 1)[0]
    assert points.count("(") == count
    gltf = json.loads(walk_bytes(hills, "--format", "gltf", "--with-terrain"))
    primitive = gltf["meshes"][0]["primitives"][0]
    assert primitive["mode"] == 0
    assert gltf["accessors"][primitive["attributes"]["POSITION"]]["count"] == count
    assert gltf["accessors"][primitive["attributes"]["NORMAL"]]["count"] == count


def test_export_refuses_a_terrain_that_is_not_the_walks(walk_file, terrain):
    other = terrain("plane", 2, 0.1)
    code, out, err = run(["export", walk_file, "--format", "glb", "--with-terrain",
                          "--terrain", other])
    assert code == EXIT_DATA and out == ""
    walk_terrain = json.loads(walk_file.read_text())["terrain"]
    assert terrain_info(other)["id"] in err and walk_terrain in err
    assert "give the walk's own terrain" in err


def test_export_names_a_bad_walk_json_and_its_line(tmp_path):
    bad = tmp_path / "bad.json"
    lines = '{\n  "format": "footfall.walk",\n  "version": 1,\n  "terrain": 12\n}\n'
    bad.write_text(lines)
    code, out, err = run(["export", bad, "--format", "usda"])
    assert code == EXIT_DATA and out == ""
    assert "bad.json" in err and "terrain" in err
    broken = tmp_path / "broken.json"
    broken.write_text('{\n  "format": "footfall.walk",\n  "version": 1,\n  [\n')
    code, out, err = run(["export", broken, "--format", "gltf"])
    assert code == EXIT_DATA and "broken.json:4" in err, err


def test_export_missing_files(walk_file, tmp_path):
    code, _, err = run(["export", tmp_path / "none.json", "--format", "usda"])
    assert code == EXIT_NOINPUT and "none.json" in err
    code, _, err = run(["export", walk_file, "--format", "usda", "--with-terrain",
                        "--terrain", tmp_path / "none.ffb"])
    assert code == EXIT_NOINPUT and "none.ffb" in err


def test_export_unwritable_output_leaves_nothing(walk_file, tmp_path):
    target = tmp_path / "no" / "such" / "walk.glb"
    code, _, err = run(["export", walk_file, "-o", target])
    assert code == EXIT_CANTCREAT and "walk.glb" in err
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize("args, message", [
    ([], "expected the walk's JSON file"),
    (["WALK", "--format", "fbx"], "not one of json, mel, anim, csv, svg, usda, gltf, glb"),
    (["WALK"], "give --format F (json, mel, anim, csv, svg, usda, gltf, glb)"),
    (["WALK", "-o", "walk.ma"], "-o walk.ma: the extension '.ma' names no format"),
    (["WALK", "--format", "usda", "--with-terrain"], "--with-terrain needs --terrain"),
    (["WALK", "--format", "usda", "--terrain", "T"], "--terrain is read only with --with-terrain"),
    (["WALK", "--format", "json", "--with-terrain", "--terrain", "T"],
     "--with-terrain: only usda, gltf, glb (the samples) and svg (drawn) show the terrain "
     "(the output is json)"),
    (["WALK", "--format", "mel", "--rig", "biped"], "--rig is read only for svg"),
    (["WALK", "WALK", "--format", "usda"], "unexpected argument"),
    (["WALK", "--format"], "--format needs a value"),
    (["WALK", "--frobnicate"], "unknown"),
    (["WALK", "--max-points", "0", "--format", "usda"], "--max-points"),
    # both from standard input: the second read would find it empty
    (["-", "--format", "glb", "--with-terrain", "--terrain", "-"],
     "the walk and --terrain cannot both be standard input (-)"),
])
def test_export_usage_errors(walk_file, args, message):
    args = [str(walk_file) if a == "WALK" else a for a in args]
    code, out, err = run(["export", *args], input=b"")  # never read: usage comes first
    assert code == EXIT_USAGE and out == "", err
    assert message in err, err


@pytest.mark.parametrize("fmt", ["json", "mel", "svg"])
def test_walk_with_terrain_only_for_the_formats_that_carry_it(hills, fmt):
    code, out, err = run(["walk", "--terrain", hills, "--rig", "biped", "--format", fmt,
                          "--with-terrain"])
    assert code == EXIT_USAGE and out == ""
    assert "--with-terrain: only usda, gltf and glb carry the terrain" in err


def test_walk_with_terrain_on_a_farm_refuses_a_terrain_on_stdin(hills):
    # The farm is sent the terrain, and its samples are read again here to
    # be added: a second read of standard input would find it empty. Refused
    # as usage before any connection (nothing listens on the endpoint).
    code, out, err = run(["walk", "--terrain", "-", "--rig", "biped", "--format", "glb",
                          "--with-terrain", "--server", "tcp://127.0.0.1:9", "--timeout", 1,
                          "--retries", 0], input=hills.read_bytes())
    assert code == EXIT_USAGE and out == "", err
    assert "give --terrain a file, not -" in err, err


def test_walk_names_the_new_formats_when_refusing_one(hills):
    code, _, err = run(["walk", "--terrain", hills, "--rig", "biped", "--format", "fbx"])
    assert code == EXIT_USAGE
    assert "json, mel, anim, csv, svg, usda, gltf, glb" in err


def test_export_help():
    out = run_ok(["export", "--help"])
    assert out.startswith("footfall export - ")
    for word in ("usda", "gltf", "glb", "--with-terrain", "--terrain"):
        assert word in out


def test_rig_names_become_usd_identifiers_and_stay_gltf_names(hills, tmp_path):
    rig = json.loads(run_ok(["rig", "template", "biped"]))
    rig["name"] = "crowd:biped"
    rig["body"]["name"] = "crowd:hips"
    rig["feet"][0]["name"] = "crowd:L_foot"
    rig["feet"][1]["name"] = "crowd_L_foot"  # the same identifier once ':' is '_'
    # the template's upper body in the namespace too, a knee clashing likewise
    upper = [rig[role] for role in ("pelvis", "chest", "head")] + rig["arms"]
    for node in upper:
        node["name"] = "crowd:" + node["name"]
    rig["feet"][0]["knee"]["name"] = "crowd:L_pole"
    rig["feet"][1]["knee"]["name"] = "crowd_L_pole"
    path = tmp_path / "rig.json"
    path.write_text(json.dumps(rig))
    code, out, err = run(["walk", "--terrain", hills, "--rig", path, "--steps", 2,
                          "--format", "usda"])
    assert code == EXIT_OK, err
    assert 'defaultPrim = "crowd_biped"' in out and '\ndef Xform "crowd_biped"\n' in out
    for name in ("crowd_L_foot", "crowd_L_foot_2", "crowd_hips", "crowd_biped_body_ffPelvis",
                 "crowd_biped_body_ffChest", "crowd_biped_body_ffHead",
                 "crowd_biped_body_ffL_arm", "crowd_biped_body_ffR_arm", "crowd_L_pole",
                 "crowd_L_pole_2"):
        assert f'    def Xform "{name}"\n' in out
    code, out, err = run(["walk", "--terrain", hills, "--rig", path, "--steps", 2,
                          "--format", "gltf"])
    assert code == EXIT_OK, err
    nodes = [node["name"] for node in json.loads(out)["nodes"]]
    assert nodes == ["crowd:L_foot", "crowd_L_foot", "crowd:hips"] + [
        node["name"] for node in upper] + ["crowd:L_pole", "crowd_L_pole"]


ALL_FORMATS = ["json", "mel", "anim", "csv", "svg", "usda", "gltf", "glb"]


@pytest.mark.parametrize("fmt", ALL_FORMATS)
def test_export_writes_every_format_walk_writes(hills, walk_file, tmp_path, fmt):
    # A farm's JSON becomes MEL (or any other) later: the bytes walk wrote.
    # The svg draws the terrain, as walk's does, when given it.
    terrain = ["--with-terrain", "--terrain", hills] if fmt == "svg" else []
    direct = walk_bytes(hills, "--format", fmt)
    code, out, err = run_bytes(["export", walk_file, "--format", fmt, *terrain])
    assert code == EXIT_OK and err == "", err
    assert out == direct
    path = tmp_path / f"again.{fmt}"
    run_ok(["export", walk_file, "-o", path, *terrain])
    assert path.read_bytes() == direct


def test_export_svg_of_a_rig_that_is_no_template_needs_its_rig(hills, tmp_path):
    rig = json.loads(run_ok(["rig", "template", "biped"]))
    rig["name"] = "hero"
    rig_file = tmp_path / "hero.json"
    rig_file.write_text(json.dumps(rig))
    walk = tmp_path / "hero-walk.json"
    run_ok(["walk", "--terrain", hills, "--rig", rig_file, "--steps", 4, "-o", walk])
    direct = run_bytes(["walk", "--terrain", hills, "--rig", rig_file, "--steps", 4,
                        "--format", "svg"])[1]
    code, out, err = run_bytes(["export", walk, "--format", "svg", "--with-terrain",
                                "--terrain", hills])
    assert code == EXIT_OK and out != direct
    assert f'the walk\'s rig "hero" is not a template with its feet' in err, err
    code, out, err = run_bytes(["export", walk, "--format", "svg", "--with-terrain",
                                "--terrain", hills, "--rig", rig_file])
    assert code == EXIT_OK and err == "" and out == direct, err
    code, _, err = run_bytes(["export", walk, "--format", "svg", "--rig", "quadruped"])
    assert code == EXIT_DATA
    assert "--rig quadruped: its feet are not the walk's" in err, err
