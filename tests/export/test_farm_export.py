"""usda, gltf and glb from a farm: a worker writes them like any format, and
the bytes (the glb's binary too, as the reply's msgpack bin) equal the
in-process command's; --with-terrain asks the farm for the walk's JSON and
converts it locally, the same bytes again."""

import subprocess

import pytest

from conftest import BIN, TERRAIN_SAMPLES, footfall

OPTIONS = ["--rig", "hexapod", "--steps", 5, "--turn", 7]


@pytest.mark.parametrize("with_terrain", [False, True], ids=["plain", "terrain"])
def test_farm_writes_the_in_process_bytes(exports, farm, with_terrain):
    extra = ["--with-terrain"] if with_terrain else []
    for fmt in ("usda", "gltf", "glb"):
        local = footfall("walk", "--terrain", exports.terrain, *OPTIONS, "--format", fmt, *extra)
        result = subprocess.run([str(BIN["footfall"]), "walk", "--terrain", str(exports.terrain),
                                 *[str(o) for o in OPTIONS], "--format", fmt, *extra,
                                 "--server", farm.endpoint, "--timeout", "30"],
                                capture_output=True, timeout=90)
        assert result.returncode == 0, result.stderr.decode()
        assert result.stdout == local, fmt
        assert len(local) > (TERRAIN_SAMPLES * 24 if with_terrain else 1000)
