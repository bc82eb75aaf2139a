"""Tiny magnitudes are written as 0 (docs/walk-format.md, "Numbers"): a value
whose float32 magnitude is below 1e-12 (rotY 4.97e-17, a rounding's
remainder) is 0 in every format, so a walk holding one writes the bytes of
the walk holding 0 there, and values at or above the threshold are kept."""
import json

import pytest

from cli_helpers import EXIT_OK, run_bytes, run_ok

FORMATS = ["json", "mel", "anim", "csv", "usda", "gltf", "glb"]


@pytest.fixture(scope="module")
def walks(terrain, tmp_path_factory):
    """The same natural walk three times: as made, with one rotation and one
    position set to 0, and with them set to tiny values instead."""
    plane = terrain("plane", 6, 0.05)
    directory = tmp_path_factory.mktemp("snap")
    made = json.loads(run_ok(["walk", "--terrain", plane, "--rig", "biped", "--steps", 2]))

    def variant(name, rot, pos):
        walk = json.loads(json.dumps(made))
        walk["feet"][0]["keys"][1]["rot"][1] = rot
        walk["body"]["keys"][0]["pos"][0] = pos
        path = directory / f"{name}.json"
        path.write_text(json.dumps(walk))
        return path

    return {"zero": variant("zero", 0, 0), "tiny": variant("tiny", 4.97e-17, -9.9e-13),
            "kept": variant("kept", 2e-12, -1.5e-12)}


def export(path, fmt):
    code, out, err = run_bytes(["export", path, "--format", fmt])
    assert code == EXIT_OK, err
    return out


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_tiny_value_is_written_as_zero_in_every_format(walks, fmt):
    assert export(walks["tiny"], fmt) == export(walks["zero"], fmt)


def test_values_at_the_threshold_are_kept(walks):
    # judged at float32: 1e-12 itself is float32 9.9999998e-13, and snaps
    text = export(walks["kept"], "json").decode()
    assert '"rot": [0, 2e-12, 0]' in text and '"pos": [-1.5e-12, ' in text
    mel = export(walks["kept"], "mel").decode()
    assert "-value 0.000000000002 " in mel and "-value -0.0000000000015 " in mel
    for fmt in ("anim", "csv", "usda", "glb"):
        assert export(walks["kept"], fmt) != export(walks["zero"], fmt), fmt
