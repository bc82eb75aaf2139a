"""Every walk `footfall walk` writes is read back by every reader of walks:
`footfall export` to each format, `footfall preview`, and the Python model
(footfall.Walk, whose own write must be the engine's bytes).

A property test over the walks that stress the readers most: every terrain
kind `terrain gen` makes, with every rig template, 240 steps turning a little
(7 degrees a step), turning hard (-100 a step) and following a path round
and round. Turning and rolling walks unwrap their Euler angles far past
±360 degrees (docs/walk-format.md, "Continuous from key to key"), which is
what the readers once refused (issue 13: "rot[0]: 361.03815 is outside
[-360, 360]"). The terrains are coarse (a quarter of the rig's step between
samples) and the commands run in a thread pool, so the whole runs in tens of
seconds under ASan.
"""

import json
import math
import re
import struct
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from cli_helpers import REPO, run_bytes, run_ok

sys.path.insert(0, str(REPO / "clients" / "python"))
from footfall import Walk  # noqa: E402  (the package, from this checkout)

#: the kinds there were when this test was written: `terrain gen --help`
#: lists them all, and a kind added since is walked on too
KNOWN_KINDS = ["plane", "hills", "stairs", "wall", "sphere", "tilted", "bridge"]
#: each template's step length (footfall rig template NAME): terrains and
#: paths are sized by it, so every rig takes its 240 steps on the same shapes
TEMPLATES = {"biped": 1.2, "quadruped": 0.6, "hexapod": 0.1, "spider": 0.08}
STEPS = 240
#: how each walk is steered: its name, and its options (PATH: the path file)
WAYS = {"turn 7": ["--turn", 7], "turn -100": ["--turn", -100], "path": ["--path", "PATH"]}
EXPORTS = ["json", "usda", "gltf", "glb"]
#: a template's walks (a kind and a way each) run at once: the sanitizer
#: build is slow to start, and most of the time is spent waiting on processes
WORKERS = 4


def parallel(function, items):
    with ThreadPoolExecutor(max_workers=WORKERS) as pool:
        return list(pool.map(function, items))


def path_file(directory, step):
    """A circle of radius 2 steps, 8 waypoints a lap, 9 laps: the heading
    turns a full turn every lap, more than the walk's 240 steps can finish."""
    radius = 2 * step
    points = [[round(radius * math.sin(a * math.pi / 4), 6), 0,
               round(radius * math.cos(a * math.pi / 4) - radius, 6)] for a in range(1, 73)]
    path = directory / "path.json"
    path.write_text(json.dumps(points))
    return path


def looks_like(fmt, data):
    if fmt == "usda":
        return data.startswith(b"#usda 1.0\n")
    if fmt == "gltf":
        return json.loads(data)["asset"]["version"] == "2.0"
    return data[:4] == b"glTF" and struct.unpack_from("<I", data, 8)[0] == len(data)


def largest_angle(walk):
    return max(abs(c) for track in walk.tracks() for key in track.keys for c in key.rot)


def round_trip(name, terrain, walk_args, directory):
    """Walk, then read the walk back every way. Returns (steps done, the
    largest angle) or a string saying what refused it."""
    directory.mkdir()
    walk_path = directory / "walk.json"
    code, _, err = run_bytes(["walk", "--terrain", terrain, *walk_args, "-o", walk_path])
    if code:
        return f"{name}: walk exited {code}: {err.strip()}"
    written = walk_path.read_bytes()
    for fmt in EXPORTS:
        code, out, err = run_bytes(["export", walk_path, "--format", fmt])
        if code:
            return f"{name}: export --format {fmt} exited {code}: {err.strip()}"
        if fmt == "json" and out != written:
            return f"{name}: export --format json is not the bytes walk wrote"
        if fmt != "json" and not looks_like(fmt, out):
            return f"{name}: export --format {fmt} wrote no {fmt}"
    page = directory / "page.html"
    code, _, err = run_bytes(["preview", walk_path, "--terrain", terrain, "-o", page])
    if code:
        return f"{name}: preview exited {code}: {err.strip()}"
    if b"<html" not in page.read_bytes()[:200]:
        return f"{name}: preview wrote no page"
    try:
        walk = Walk.load(walk_path)
    except Exception as e:  # a refusal is what this test is looking for
        return f"{name}: footfall.Walk.load: {e}"
    if walk.to_json().encode("utf-8") != written:
        return f"{name}: footfall.Walk's to_json is not the bytes walk wrote"
    return walk.steps_done, largest_angle(walk)


@pytest.fixture(scope="module")
def kinds():
    """Every kind `footfall terrain gen --help` lists."""
    listed = run_ok(["terrain", "gen", "--help"]).split("Kinds", 1)[1].split("\n\n", 1)[0]
    found = re.findall(r"^  ([a-z]+) {2,}", listed, re.MULTILINE)
    assert set(KNOWN_KINDS) <= set(found), found
    return found


@pytest.fixture(scope="module")
def terrains(terrain, kinds):
    """terrains[template][kind]: (path, size), 24 steps across, a quarter of
    a step between samples (biped: 28.8 m at 0.3 m, 9,216 samples)."""
    made = {}
    for template, step in TEMPLATES.items():
        size, separation = round(24 * step, 6), round(step / 4, 6)
        made[template] = {kind: (terrain(kind, size, separation), size) for kind in kinds}
    return made


@pytest.mark.parametrize("template", TEMPLATES)
def test_every_walk_on_every_terrain_reads_back_everywhere(template, kinds, terrains, tmp_path):
    step = TEMPLATES[template]
    path = path_file(tmp_path, step)
    cases = []
    for kind in kinds:
        terrain, size = terrains[template][kind]
        #  on the ball, start on top of it (the rig's pivot is its centre)
        at = ["--at", f"0,{round(size / 2 * 1.03, 6)},0"] if kind == "sphere" else []
        for way, options in WAYS.items():
            direction = [path if o == "PATH" else o for o in options]
            args = ["--rig", template, "--steps", STEPS, *at, *direction]
            name = f"{template} on {kind}, {way}"
            cases.append((name, kind, way, terrain, args,
                          tmp_path / f"{kind}_{way.replace(' ', '')}"))
    results = parallel(lambda c: round_trip(c[0], c[3], c[4], c[5]), cases)
    failures = [r for r in results if isinstance(r, str)]
    assert not failures, f"{len(failures)} of {len(cases)} walks refused:\n" + "\n".join(failures)
    # The walks are long and turn: on every terrain kind one of the three at
    # least takes 200 steps with angles past a whole turn (else this test
    # would have stopped testing what it is for).
    for kind in kinds:
        long = [(steps, angle) for c, (steps, angle) in zip(cases, results)
                if c[1] == kind and steps >= 200 and angle > 360]
        assert long, f"{template} on {kind}: no walk took 200 steps past 360 degrees: " \
            + str([r for c, r in zip(cases, results) if c[1] == kind])


def test_the_spider_round_the_ball_of_issue_13(terrain, tmp_path):
    """The walk the bug was found on: its rotations unwrap to 361 degrees at
    key 233 of a foot, past 400 on the body."""
    ball = terrain("sphere", 2, 0.02)
    result = round_trip("spider round the ball", ball,
                        ["--rig", "spider", "--steps", 200, "--at", "0,1.06,0"],
                        tmp_path / "ball")
    assert not isinstance(result, str), result
    steps, angle = result
    assert steps == 200 and angle > 400
