"""The export suite: walks written as .usda, .gltf and .glb by `footfall
walk` and `footfall export`, then read by readers that are not Footfall's:
Blender 3.4's glTF importer (one headless Blender run imports every glTF and
glb file and reports the objects' world poses at the frames asked), the
Khronos glTF validator (one node run over every file), and, for USD,
TinyUSDZ (an independent C++ USD reader, as WebAssembly in headless Chromium:
test_usd_tinyusdz.py) and the strict reader in usda_reader.py (Debian's
Blender is built without USD, and OpenUSD is not packaged for Debian 12).

Run: FOOTFALL_BIN=build/bin/footfall /usr/bin/python3 -m pytest -q -p no:cacheprovider tests/export
(tests/run sets FOOTFALL_BIN and FF_FARM_BIN to the sanitizer builds.)
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO / "tests" / "lib"))
from farmproc import SmallFarm  # noqa: E402

BUILD = Path(os.environ.get("FF_BUILD_DIR", REPO / "build")).resolve()
FOOTFALL = Path(os.environ.get("FOOTFALL_BIN", BUILD / "bin" / "footfall")).resolve()
FARM_BIN = Path(os.environ.get("FF_FARM_BIN", BUILD / "bin")).resolve()
BLENDER = os.environ.get("BLENDER", shutil.which("blender") or "/usr/bin/blender")
NODE = shutil.which("node") or "/usr/bin/node"
VALIDATOR = REPO / "tests" / "browser" / "node_modules" / "gltf-validator"
BLENDER_SECONDS = 120

# The walks, natural (the default style): a biped over hills at 24 fps, a
# spider turning at 30 fps with odd frames per step (keys between frames),
# and a biped whose rig declares an upper body (tests/data/rigs/
# upper_biped.json: pelvis, chest, head, arms, knee pole targets), whose
# nodes every format carries beside the feet and the body.
# The hills are sampled at 0.05 m, finer than the biped's sole is wide (at
# 0.1 m no landing near its first step carries the whole sole: the natural
# walk ended after 0 steps), and the biped starts where its 8 steps stay
# on them, at 24 frames a step (so that its keys are fewer than its frames:
# what readers play between keys is checked against the engine's path).
TERRAIN_SAMPLES = 14400  # hills, 6 m at 0.05 m
UPPER_RIG = REPO / "tests" / "data" / "rigs" / "upper_biped.json"
WALKS = {
    "biped": ["--rig", "biped", "--steps", 8, "--turn", 5, "--at", "0,1,-2.5",
              "--frames-per-step", 24],
    "spider": ["--rig", "spider", "--steps", 6, "--turn", -6, "--fps", 30,
               "--frames-per-step", 9],
    "upper": ["--rig", UPPER_RIG, "--steps", 6, "--turn", 4, "--at", "0,1,-2.5",
              "--frames-per-step", 12],
}


# The programs under test, copied once for the session (binaries() below):
# other engineers rebuild build/ while the suite runs.
BIN = {"footfall": FOOTFALL, "farm": FARM_BIN}


def footfall(*args, timeout=120):
    result = subprocess.run([str(BIN["footfall"])] + [str(a) for a in args],
                            capture_output=True, timeout=timeout)
    assert result.returncode == 0, (args, result.stderr.decode())
    return result.stdout


@pytest.fixture(scope="session", autouse=True)
def binaries(tmp_path_factory):
    """footfall, footfall-broker and footfall-worker copied to one place, so
    every test of the session runs the same programs."""
    directory = tmp_path_factory.mktemp("bin")
    for path in (FOOTFALL, FARM_BIN / "footfall-broker", FARM_BIN / "footfall-worker"):
        if not path.is_file():
            pytest.fail(f"{path} must be built (make)")
        shutil.copy2(path, directory / path.name)
    BIN.update(footfall=directory / "footfall", farm=directory)
    yield BIN
    BIN.update(footfall=FOOTFALL, farm=FARM_BIN)


class Exports:
    """The terrain, each walk's JSON, and its exports: files[(walk, fmt,
    terrain?, how)] -> path, how being "walk" or "export"."""

    def __init__(self, directory):
        self.directory = directory
        self.terrain = directory / "hills.ffb"
        footfall("terrain", "gen", "hills", "--size", 6, "--separation", 0.05, "-o", self.terrain)
        self.walks, self.files = {}, {}
        for name, options in WALKS.items():
            path = directory / f"{name}.json"
            footfall("walk", "--terrain", self.terrain, *options, "-o", path)
            self.walks[name] = json.loads(path.read_text())
            for fmt in ("usda", "gltf", "glb"):
                for with_terrain in (False, True):
                    extra = ["--with-terrain"] if with_terrain else []
                    stem = f"{name}{'_terrain' if with_terrain else ''}"
                    out = directory / f"{stem}.{fmt}"
                    footfall("walk", "--terrain", self.terrain, *options, *extra, "-o", out)
                    self.files[(name, fmt, with_terrain, "walk")] = out
                    converted = directory / f"{stem}_exported.{fmt}"
                    terrain = ["--terrain", self.terrain] if with_terrain else []
                    footfall("export", path, *extra, *terrain, "-o", converted)
                    self.files[(name, fmt, with_terrain, "export")] = converted

    def paths(self, formats):
        return {key: path for key, path in self.files.items() if key[1] in formats}


def tracks(walk):
    """{node name: keys} of every track of a walk JSON, in the order every
    writer writes them: the feet, the body, then the upper body's nodes
    (docs/walk-format.md's "nodes", in the rig's order; none in most walks)."""
    found = {foot["name"]: foot["keys"] for foot in walk["feet"]}
    found[walk["body"]["name"]] = walk["body"]["keys"]
    for node in walk.get("nodes", []):
        found[node["name"]] = node["keys"]
    return found


def node_names(walk):
    return list(tracks(walk))


def whole_frames(walk):
    """Every whole frame from the walk's start frame to its end, and the end."""
    first, last = walk["start_frame"], walk["end_frame"]
    frames = [first + i for i in range(int(last - first) + 1)]
    return frames + ([last] if frames[-1] != last else [])


def frames_to_check(walk):
    """Every key frame of every track, a point inside each interval between
    two keys (where the importer's interpolation is checked), and every
    frame of the walk (where its playback is compared with the engine's
    path: test_natural_playback.py)."""
    frames = set(whole_frames(walk))
    for track in tracks(walk).values():
        times = [key["frame"] for key in track]
        frames.update(times)
        frames.update(a + 0.375 * (b - a) for a, b in zip(times, times[1:]) if b > a)
    return sorted(frames)


@pytest.fixture(scope="session")
def exports(tmp_path_factory):
    return Exports(tmp_path_factory.mktemp("exports"))


@pytest.fixture(scope="session")
def engine_paths(exports):
    """Each walk made again with --key-tolerance 0: every frame a key, the
    engine's own path (its clearance search does not depend on the
    tolerance, so this is the path the default keys approximate)."""
    return {name: json.loads(footfall("walk", "--terrain", exports.terrain, *options,
                                      "--key-tolerance", 0))
            for name, options in WALKS.items()}


@pytest.fixture(scope="session")
def blender_poses(exports, tmp_path_factory):
    """One Blender run over every .gltf and .glb: {path: record}."""
    if not Path(BLENDER).is_file():
        pytest.fail(f"blender not found ({BLENDER}); make deps installs it")
    directory = tmp_path_factory.mktemp("blender")
    files = []
    for (name, _, _, _), path in exports.paths({"gltf", "glb"}).items():
        walk = exports.walks[name]
        files.append({"path": str(path), "fps": walk["fps"], "names": node_names(walk),
                      "frames": frames_to_check(walk)})
    config, out = directory / "config.json", directory / "poses.json"
    config.write_text(json.dumps({"files": files}))
    result = subprocess.run([BLENDER, "-b", "--factory-startup", "--python-exit-code", "1",
                             "--python", str(HERE / "scripts" / "import_gltf.py"), "--",
                             str(config), str(out)],
                            capture_output=True, timeout=BLENDER_SECONDS, cwd=directory)
    log = result.stdout.decode(errors="replace") + result.stderr.decode(errors="replace")
    (directory / "blender.log").write_text(log)
    assert result.returncode == 0, f"blender failed ({result.returncode}):\n{log[-4000:]}"
    return json.loads(out.read_text())


@pytest.fixture(scope="session")
def validation(exports):
    """The Khronos validator's report on every .gltf and .glb: {path: report}."""
    if not (VALIDATOR / "package.json").is_file():
        pytest.fail(f"{VALIDATOR} is missing: make deps installs it (npm ci in tests/browser)")
    paths = [str(p) for p in exports.paths({"gltf", "glb"}).values()]
    result = subprocess.run([NODE, str(HERE / "validate.mjs"), *paths], capture_output=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr.decode()
    return json.loads(result.stdout)


@pytest.fixture
def farm(tmp_path):
    f = SmallFarm(tmp_path, BIN["farm"], BIN["footfall"])
    try:
        f.start()
        yield f
    finally:
        f.stop()
