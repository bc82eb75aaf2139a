"""What an output's name says about its format: `.usd` is USD (its text form,
which USD reads from a .usd as from a .usda), `.usdc` and `.usdz` are USD's
binary and zip forms, which Footfall does not write, and --format wins over
an extension that names another format, saying so."""
import pytest

from cli_helpers import run, run_ok

WALK = ["--rig", "biped", "--steps", "2"]


def test_walk_to_a_usd_file_writes_usd(tmp_path, small_plane):
    out = tmp_path / "walk.usd"
    run_ok(["walk", "--terrain", small_plane, *WALK, "-o", out])
    assert out.read_text() == run_ok(["walk", "--terrain", small_plane, *WALK,
                                      "--format", "usda"])


def test_export_to_a_usd_file_writes_usd(tmp_path, small_plane):
    walk = tmp_path / "walk.json"
    run_ok(["walk", "--terrain", small_plane, *WALK, "-o", walk])
    out = tmp_path / "walk.usd"
    run_ok(["export", walk, "-o", out])
    assert out.read_text().startswith("#usda 1.0\n")


@pytest.mark.parametrize("command", ["walk", "export"])
@pytest.mark.parametrize("extension", ["usdc", "usdz"])
def test_usd_binary_and_zip_names_are_refused(tmp_path, small_plane, command, extension):
    walk = tmp_path / "walk.json"
    run_ok(["walk", "--terrain", small_plane, *WALK, "-o", walk])
    out = tmp_path / f"walk.{extension}"
    args = (["walk", "--terrain", small_plane, *WALK] if command == "walk" else ["export", walk])
    code, _, stderr = run(args + ["-o", out])
    assert code == 64
    assert f"-o {out}: Footfall writes USD as text, in a .usda or .usd file" in stderr
    assert not out.exists()


def test_format_wins_over_an_extension_naming_another_and_says_so(tmp_path, small_plane):
    out = tmp_path / "walk.glb"
    code, _, stderr = run(["walk", "--terrain", small_plane, *WALK, "--format", "gltf",
                           "-o", out])
    assert code == 0
    assert f"warning: -o {out} ends in .glb, but --format gltf writes gltf there" in stderr
    assert out.read_text().startswith('{"asset"') or '"asset"' in out.read_text()[:200]


def test_an_extension_naming_no_format_is_not_mentioned(tmp_path, small_plane):
    out = tmp_path / "walk.out"
    code, _, stderr = run(["walk", "--terrain", small_plane, *WALK, "--format", "csv",
                           "-o", out])
    assert code == 0 and "ends in" not in stderr
