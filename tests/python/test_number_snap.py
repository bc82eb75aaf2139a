"""The Python writer snaps tiny magnitudes as the engine's writers do
(footfall.number.snap, ff_number_snap): the same bytes from the same walk."""
import json

from conftest import footfall
from footfall import Walk
from footfall.number import SNAP, format_walk_number, snap


def test_snap_is_the_engines_rule():
    assert SNAP == 1e-12
    assert snap(4.97e-17) == 0.0 and snap(-9.9e-13) == 0.0
    assert snap(2e-12) == 2e-12 and snap(-1.5e-12) == -1.5e-12
    assert snap(1e-12) == 0.0  # judged at float32: 9.9999998e-13
    assert format_walk_number(4.97e-17) == "0" and format_walk_number(2e-12) == "2e-12"


def test_a_walk_with_a_tiny_value_writes_the_c_bytes(terrains, tmp_path):
    made = json.loads(footfall(["walk", "--terrain", terrains["small"], "--rig", "biped",
                                "--steps", 2]).stdout)
    made["feet"][0]["keys"][1]["rot"][1] = 4.97e-17
    made["body"]["keys"][0]["pos"][0] = -9.9e-13
    made["feet"][1]["keys"][0]["pos"][2] = 3e-12
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(made))
    c = footfall(["export", path, "--format", "json"]).stdout
    assert Walk.load(path).to_json().encode() == c
    assert b"4.97e-17" not in c and b"9.9e-13" not in c and b"3e-12" in c
