"""The .usda files read by a USD implementation that is not ours: TinyUSDZ
(usd_tinyusdz.mjs runs its WebAssembly build in headless Chromium).

TinyUSDZ evaluates a stage at the default time: an attribute with only time
samples gives its earliest. So to read every key through it, each file is
also read cut at each key frame t (every time sample before t left out,
which is still a valid layer): the node's matrix must then be its first key
at or after t, as the walk JSON has it. That checks, for every key of every
foot and the body, that TinyUSDZ parses our syntax, finds the prims under the
defaultPrim (the upper body's nodes too, for the walk whose rig declares
them), and composes xformOp:translate and xformOp:rotateXYZ into the
transform the walk means (R = Rz Ry Rx, degrees).

And a natural walk's keys as TinyUSDZ read them, played back as USD plays
time samples (linear between samples, each rotateXYZ angle on its own), are
the engine's path (the walk made with --key-tolerance 0) within 2 mm and
0.5 degrees at every frame: the translations are TinyUSDZ's, the angles the
Euler XYZ of TinyUSDZ's matrices (on the branch of the layer's own). Its
WebAssembly API evaluates a stage at the default time only, so the frames
between keys are USD's rule applied to what it read; usda_reader.py
evaluates them itself (test_natural_playback.py)."""

import json
import math
import re
import subprocess

import pytest

from conftest import HERE, NODE, REPO, node_names, tracks, whole_frames
from walk_math import (angle_between, euler_at, euler_xyz_matrix, max_difference, position_at,
                       transpose)

TINYUSDZ = REPO / "tests" / "browser" / "node_modules" / "tinyusdz" / "tinyusdz.wasm"
SAMPLE = re.compile(r"^(\s*)(-?[0-9.e+-]+): \(")


def cut_before(text, frame):
    """The layer with every time sample before `frame` left out."""
    lines = []
    for line in text.splitlines(keepends=True):
        match = SAMPLE.match(line)
        if match and float(match.group(2)) < frame:
            continue
        lines.append(line)
    return "".join(lines)


def identifiers(text, kind="Xform"):
    """The names the layer gives the prims of a kind under its root, in order."""
    return re.findall(rf'^    def {kind} "([^"]+)"', text, re.MULTILINE)


@pytest.fixture(scope="module")
def cases(exports, tmp_path_factory):
    """[(walk name, path, frame or None)], each file once whole and once cut
    at each of its walk's key frames."""
    directory = tmp_path_factory.mktemp("tinyusdz")
    found = []
    for (name, fmt, with_terrain, how), path in sorted(exports.paths({"usda"}).items()):
        found.append((name, path, None))
        if with_terrain or how != "walk":
            continue
        walk = exports.walks[name]
        text = path.read_text()
        frames = sorted({key["frame"] for keys in tracks(walk).values() for key in keys})
        for frame in frames:
            cut = directory / f"{name}_from_{frame:g}.usda"
            cut.write_text(cut_before(text, frame))
            found.append((name, cut, frame))
    return found


@pytest.fixture(scope="module")
def report(cases):
    if not TINYUSDZ.is_file():
        pytest.fail(f"{TINYUSDZ} is missing: make deps installs it (npm ci in tests/browser)")
    result = subprocess.run([NODE, str(HERE / "usd_tinyusdz.mjs"),
                             *[str(path) for _, path, _ in cases]],
                            capture_output=True, timeout=120)
    assert result.returncode == 0, result.stderr.decode(errors="replace")[-3000:]
    return json.loads(result.stdout)


def first_key_from(keys, frame):
    """The track's first key at or after frame, or None: a track may end
    before another's last key (a natural walk's body before its feet), and
    then the cut leaves it no sample."""
    return next((key for key in keys if key["frame"] >= frame), None)


def expected_matrix(key):
    """USD's row-vector matrix: the rotation transposed, the translation last."""
    rotation = transpose(euler_xyz_matrix(key["rot"]))
    return [row + [0.0] for row in rotation] + [list(key["pos"]) + [1.0]]


def test_tinyusdz_reads_every_file_and_finds_the_walks_nodes(exports, cases, report):
    assert len(report) == len(cases)
    for name, path, _ in cases:
        record = report[str(path)]
        assert record["ok"], f"{path.name}: {record['error']}"
        root = record["root"]
        text = path.read_text()
        assert root["primName"] == re.search(r'defaultPrim = "([^"]+)"', text).group(1)
        # (TinyUSDZ builds no geometry for a Points prim: it lists it as a node)
        names = [child["primName"] for child in root["children"]]
        assert names == identifiers(text) + identifiers(text, "Points")
        assert len(identifiers(text)) == len(node_names(exports.walks[name]))
        assert len(identifiers(text, "Points")) == ("_terrain" in path.name)


def test_every_key_is_the_transform_tinyusdz_composes(exports, cases, report):
    checked = 0
    for name, path, frame in cases:
        walk = exports.walks[name]
        keyed = list(tracks(walk).values())
        children = report[str(path)]["root"]["children"]
        assert len(children) >= len(keyed)
        for track, child in zip(keyed, children):
            key = first_key_from(track, walk["start_frame"] if frame is None else frame)
            if key is None:
                continue
            flat = child["localMatrix"]
            got = [flat[row * 4:row * 4 + 4] for row in range(4)]
            difference = max_difference(got, expected_matrix(key))
            assert difference < 1e-5, (f"{path.name}: {child['primName']} at frame "
                                       f"{key['frame']}: off by {difference}\n{got}")
            checked += 1
    # every key frame of both walks was read, each node at each
    assert checked > 200


def test_a_cut_the_reader_would_see_wrongly_is_caught(exports, report, tmp_path):
    """The comparison can fail: a layer whose first sample was changed is off."""
    path = exports.files[("spider", "usda", False, "walk")]
    text = path.read_text()
    match = re.search(r"^(\s*)(-?[0-9.e+-]+): \((-?[0-9.e+-]+), ", text, re.MULTILINE)
    spoilt = tmp_path / "spoilt.usda"
    spoilt.write_text(text[:match.start(3)] + str(float(match.group(3)) + 0.5)
                      + text[match.end(3):])
    result = subprocess.run([NODE, str(HERE / "usd_tinyusdz.mjs"), str(spoilt)],
                            capture_output=True, timeout=120)
    assert result.returncode == 0, result.stderr.decode(errors="replace")
    child = json.loads(result.stdout)[str(spoilt)]["root"]["children"][0]
    key = exports.walks["spider"]["feet"][0]["keys"][0]
    assert abs(child["localMatrix"][12] - (key["pos"][0] + 0.5)) < 1e-5


def euler_of(rotation, near):
    """Euler XYZ degrees of R = Rz Ry Rx, on the branch nearest `near` (the
    layer's own angles, unwrapped past 180 as a walk's are)."""
    if math.hypot(rotation[0][0], rotation[1][0]) < 1e-6:
        return list(near)   # gimbal lock: any split is the same rotation
    y = math.degrees(math.asin(max(-1.0, min(1.0, -rotation[2][0]))))
    x = math.degrees(math.atan2(rotation[2][1], rotation[2][2]))
    z = math.degrees(math.atan2(rotation[1][0], rotation[0][0]))
    best = None
    for candidate in ([x, y, z], [x + 180, 180 - y, z + 180]):
        wrapped = [c + 360 * round((n - c) / 360) for c, n in zip(candidate, near)]
        distance = sum(abs(w - n) for w, n in zip(wrapped, near))
        if best is None or distance < best[0]:
            best = (distance, wrapped)
    return best[1]


def test_the_keys_tinyusdz_reads_play_the_engines_path(exports, cases, report, engine_paths):
    compared = 0
    for name in engine_paths:
        walk, engine = exports.walks[name], engine_paths[name]
        cuts = {frame: report[str(path)]["root"]["children"]
                for walk_name, path, frame in cases if walk_name == name and frame is not None}
        keyed = list(tracks(walk).values())
        paths = list(tracks(engine).values())
        assert len(keyed) == len(paths)
        for index, (keys, path) in enumerate(zip(keyed, paths)):
            # each key as TinyUSDZ composed it: the cut at its frame
            read = []
            for key in keys:
                flat = cuts[key["frame"]][index]["localMatrix"]
                rotation = transpose([flat[row * 4:row * 4 + 3] for row in range(3)])
                read.append({"frame": key["frame"], "pos": flat[12:15],
                             "rot": euler_of(rotation, key["rot"])})
            for frame in whole_frames(engine):
                got = position_at(read, frame)
                want = position_at(path, frame)
                distance = math.dist(got, want)
                assert distance <= 0.002, (name, index, frame, distance)
                turn = angle_between(euler_xyz_matrix(euler_at(read, frame)),
                                     euler_xyz_matrix(euler_at(path, frame)))
                assert turn <= 0.5, (name, index, frame, turn)
                compared += 1
    assert compared > 500
