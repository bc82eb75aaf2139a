"""What footfall refuses, or warns about, rather than get it wrong (issue 15,
section 3, and the first of section 4): an output name whose extension names
no format, a terrain coarser than the rig's stance, a rig name shadowed by something that is not a rig file, and the
"did you mean" of a misspelt command or option."""
import json

import pytest

from cli_helpers import EXIT_DATA, EXIT_NOINPUT, EXIT_OK, EXIT_USAGE, run, run_ok

WALK = ["--rig", "biped", "--steps", "2"]


@pytest.mark.parametrize("name", ["walk.ma", "walk.txt", "walk.fbx"])
def test_walk_refuses_an_extension_naming_no_format(tmp_path, small_plane, name):
    out = tmp_path / name
    code, stdout, err = run(["walk", "--terrain", small_plane, *WALK, "-o", out])
    assert code == EXIT_USAGE and stdout == ""
    extension = name.rsplit(".", 1)[1]
    assert f"-o {out}: the extension '.{extension}' names no format Footfall writes" in err
    assert ".json, .mel, .anim, .csv, .svg, .usda, .usd, .gltf, .glb" in err
    assert not out.exists()


def test_walk_writes_any_name_given_a_format(tmp_path, small_plane):
    out = tmp_path / "walk.ma"
    code, _, err = run(["walk", "--terrain", small_plane, *WALK, "--format", "mel",
                        "-o", out])
    assert code == EXIT_OK and "ends in" not in err, err
    assert out.read_text().startswith("// Footfall")
    # no extension at all is still JSON
    plain = tmp_path / "walk"
    run_ok(["walk", "--terrain", small_plane, *WALK, "-o", plain])
    assert json.loads(plain.read_text())["version"] == 1


def test_a_terrain_coarser_than_the_stance_is_warned_about(terrain):
    coarse = terrain("plane", 10, 0.2)
    code, out, err = run(["walk", "--terrain", coarse, "--rig", "biped", "--turn", 7,
                          "--steps", 8])
    assert code == EXIT_OK, err
    message = ("the terrain's samples are 0.2 apart, coarse for feet 0.2 apart across the "
               "body: landings are rounded to the nearest sample, and the feet may land in "
               "line or cross (sample the terrain at 0.1 or finer: half the feet's spacing)")
    assert message in err, err
    assert message in json.loads(out)["warnings"]
    fine = terrain("plane", 10, 0.1)
    code, _, err = run(["walk", "--terrain", fine, "--rig", "biped", "--turn", 7,
                        "--steps", 8])
    assert code == EXIT_OK and "across the body" not in err, err


def test_a_directory_shadowing_a_template_is_refused_by_name(tmp_path, small_plane):
    (tmp_path / "spider").mkdir()
    code, out, err = run(["walk", "--terrain", small_plane, "--rig", "spider"], cwd=tmp_path)
    assert code == EXIT_NOINPUT and out == ""
    assert "--rig spider: spider here is a directory, and shadows the template spider" in err
    (tmp_path / "mine").mkdir()
    code, _, err = run(["walk", "--terrain", small_plane, "--rig", "mine"], cwd=tmp_path)
    assert code == EXIT_NOINPUT and "--rig mine: is a directory, not a rig file" in err, err


def test_a_rig_file_named_as_a_template_wins_and_says_so(tmp_path, small_plane):
    rig = json.loads(run_ok(["rig", "template", "biped"]))
    rig["name"] = "from_the_file"
    (tmp_path / "biped").write_text(json.dumps(rig))
    code, out, err = run(["walk", "--terrain", small_plane, *WALK], cwd=tmp_path)
    assert code == EXIT_OK
    assert "warning: --rig biped: reading the rig file biped here, not the template biped" in err
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    template = run_ok(["walk", "--terrain", small_plane, *WALK], cwd=elsewhere)
    assert json.loads(out)["rig"] == "from_the_file" and out != template
    code, again, err = run(["walk", "--terrain", small_plane, "--rig", "./biped",
                            "--steps", "2"], cwd=tmp_path)
    assert code == EXIT_OK and again == out and "warning" not in err, err


@pytest.mark.parametrize("args, message", [
    (["wlak"], "'wlak' is not a command: did you mean 'walk'?"),
    (["exprot"], "'exprot' is not a command: did you mean 'export'?"),
    (["walk", "--stpes", "4"], "unknown option '--stpes': did you mean --steps?"),
    (["walk", "--step-lenght=1"], "unknown option '--step-lenght=1': did you mean --step-length?"),
    (["export", "w.json", "--fromat", "glb"], "unknown option '--fromat': did you mean --format?"),
])
def test_a_misspelt_command_or_option_gets_a_did_you_mean(args, message):
    code, out, err = run(args)
    assert code == EXIT_USAGE and out == ""
    assert message in err, err


@pytest.mark.parametrize("args", [["xyzzy"], ["walk", "--bogus"]])
def test_nothing_near_gets_no_guess(args):
    code, _, err = run(args)
    assert code == EXIT_USAGE and "did you mean" not in err, err


@pytest.mark.parametrize("page", ["terrain-gen", "rig-template", "terrain-info"])
def test_help_takes_a_page_by_its_dashed_name(page):
    assert run_ok(["help", page]) == run_ok(["help", *page.split("-")])
