"""usda, gltf and glb from a farm: a worker writes them like any format, and
the bytes (the glb's binary too, as the reply's msgpack bin) equal the
in-process command's; --with-terrain asks the farm for the walk's JSON and
converts it locally, the same bytes again."""

import subprocess

import pytest

from conftest import BIN, TERRAIN_SAMPLES, UPPER_RIG, footfall

# a hexapod, and a biped with an upper body (its nodes travel in the rig the
# farm is sent, and come back in every format)
OPTIONS = {"hexapod": ["--rig", "hexapod", "--steps", 5, "--turn", 7],
           "upper": ["--rig", UPPER_RIG, "--steps", 4, "--at", "0,1,-2.5"]}
CASES = [("hexapod", False), ("hexapod", True), ("upper", False)]


@pytest.mark.parametrize("rig, with_terrain", CASES,
                         ids=[f"{r}-{'terrain' if t else 'plain'}" for r, t in CASES])
def test_farm_writes_the_in_process_bytes(exports, farm, rig, with_terrain):
    options = OPTIONS[rig]
    extra = ["--with-terrain"] if with_terrain else []
    for fmt in ("usda", "gltf", "glb"):
        local = footfall("walk", "--terrain", exports.terrain, *options, "--format", fmt, *extra)
        result = subprocess.run([str(BIN["footfall"]), "walk", "--terrain", str(exports.terrain),
                                 *[str(o) for o in options], "--format", fmt, *extra,
                                 "--server", farm.endpoint, "--timeout", "30"],
                                capture_output=True, timeout=90)
        assert result.returncode == 0, result.stderr.decode()
        assert result.stdout == local, fmt
        assert len(local) > (TERRAIN_SAMPLES * 24 if with_terrain else 1000)
        if rig == "upper":
            assert b"L_pole" in local and b"pelvis" in local, fmt
