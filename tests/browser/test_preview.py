"""`footfall preview` pages in headless Chromium (Debian's, driven by
playwright-core: tests/browser/preview.mjs).

One module fixture makes the walks and their pages with the binary under test
(FOOTFALL_BIN, the ASan build in `make test`) and opens them all in one
browser run, which is most of the suite's time; the tests then judge what
each page showed:
- it loaded with no console error or warning and no page error, and asked
  for nothing beyond itself (every other request is refused and listed),
  served over http or opened as a file:// URL;
- setting the scrubber (an <input type=range>, filled as a user would) to a
  frame puts each foot exactly where the JSON's key says at a key's frame,
  and on the straight line between two keys in between (the page's own
  interpolation, docs/preview.md);
- with the rig known (a natural template walk's, or --rig), each foot is
  drawn as its sole, heel to toe where the key's pose puts them; the
  landings are the soles standing flat after each landing; a natural walk's
  swing arcs are its feet's played paths (through every key between lift and
  landing), a thesis walk's the parabola through start, mid and end;
- with the rig known, each leg is drawn from its hip on the body (the body's
  played position and rotation) to its foot: the knee of a reachable leg a
  half leg from both (the two-bone solve, bent towards the body's forward),
  a leg whose foot is beyond its length straight and red; the body's frame
  joins the hips; the "legs" check box hides and shows them; without the
  rig no legs are drawn;
- a walk with upper-body nodes (the HERO biped and the DOG quadruped of
  tests/cli/test_natural_upper.py, and every natural walk of a template:
  each template declares an upper body) draws them as sticks: each node where
  its track puts it, the spine from the body's pivot through them, each arm
  hanging along its node's down 0.6 of the mean leg, the head's line along
  its forward (level, facing the heading), each knee target a cross with a
  line to its knee, and a leg with a knee target bent towards it (on the
  side of the hip-foot line where the target is, one target moved behind
  and to the side by hand); without the rig the upper body is drawn all
  the same, Y up; the "upper body" check box hides and shows it; a walk
  without nodes (a thesis walk, a template's rig file with its node fields
  deleted) draws none and hides the box;
- a terrain above the sample bound is decimated and the page says so;
- text from the walk cannot end the page's <script> elements;
- a screenshot is kept in build/test-artifacts/preview.png.
"""

import json
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
NODE = os.environ.get("FF_NODE", "/usr/bin/node")
SCRIPT = REPO / "tests" / "browser" / "preview.mjs"
BROWSER_TIMEOUT = 120  # the whole browser run; it takes about 15 s
RUN_TIMEOUT = 60


def _path_from_env(name, default):
    path = Path(os.environ.get(name, default))
    return path if path.is_absolute() else REPO / path


ARTIFACTS = _path_from_env("FF_BUILD_DIR", "build") / "test-artifacts"

# Rigs with an upper body, as tests/cli/test_natural_upper.py declares them:
# every node's rest, every hip and leg length left to the engine's defaults.
HERO = {
    "name": "hero", "body": {"name": "hips", "pivot": [0, 1, 0]},
    "feet": [{"name": "L_ik", "rest": [0.1, 0, 0], "group": "L", "knee": {"name": "L_pole"}},
             {"name": "R_ik", "rest": [-0.1, 0, 0], "group": "R", "knee": {"name": "R_pole"}}],
    "step_length": 1.2,
    "pelvis": {"name": "pelvis"}, "chest": {"name": "chest"}, "head": {"name": "head"},
    "arms": [{"name": "L_arm", "side": "left"}, {"name": "R_arm", "side": "right"}],
}
DOG = {
    "name": "dog", "body": {"name": "dog_body", "pivot": [0, 0.6, 0]}, "body_mode": "aligned",
    "feet": [{"name": n, "rest": r, "group": n, "knee": {"name": n + "_pole"}}
             for n, r in (("LH", [0.15, 0, -0.4]), ("LF", [0.15, 0, 0.4]),
                          ("RH", [-0.15, 0, -0.4]), ("RF", [-0.15, 0, 0.4]))],
    "step_length": 0.6, "pelvis": {"name": "dog_pelvis"}, "head": {"name": "dog_head"},
    "shoulders": {"name": "dog_shoulders"}, "tail": {"name": "dog_tail"},
}
# The HERO page's left knee target, moved from half a leg in front of its
# knee to half a leg behind it and 0.6 m out to the left.
POLE_MOVED = [0.6, 0, -1.0]
# The upper body's sizes, fractions of the mean leg (docs/preview.md)
ARM_FRACTION, LOOK_FRACTION, CROSS_FRACTION = 0.6, 0.25, 0.12


class Footfall:
    """The binary under test, copied once: others rebuild build/ while the
    suite runs."""

    def __init__(self, directory):
        source = _path_from_env("FOOTFALL_BIN", "build/bin/footfall")
        if not source.is_file():
            pytest.exit(f"{source} does not exist: build it or set FOOTFALL_BIN", returncode=2)
        self.path = directory / "footfall"
        shutil.copy2(source, self.path)

    def __call__(self, *args, code=0):
        result = subprocess.run([str(self.path), *map(str, args)], capture_output=True,
                                text=True, timeout=RUN_TIMEOUT)
        for mark in ("AddressSanitizer", "LeakSanitizer", "runtime error"):
            assert mark not in result.stderr, result.stderr
        assert result.returncode == code, f"footfall {args}: exit {result.returncode}\n{result.stderr}"
        return result


def key_at(keys, frame):
    """A track's position at frame as the page draws it: the key at a key's
    frame, clamped at the ends, linear between keys (the same arithmetic)."""
    if frame <= keys[0]["frame"]:
        return keys[0]["pos"]
    if frame >= keys[-1]["frame"]:
        return keys[-1]["pos"]
    for a, b in zip(keys, keys[1:]):
        if a["frame"] <= frame < b["frame"]:
            if a["frame"] == frame:
                return a["pos"]
            t = (frame - a["frame"]) / (b["frame"] - a["frame"])
            return [x + (y - x) * t for x, y in zip(a["pos"], b["pos"])]
    raise AssertionError(f"frame {frame} not in the track")


def euler_at(keys, frame):
    """A track's Euler angles at frame as the page plays them (linear)."""
    if frame <= keys[0]["frame"]:
        return keys[0]["rot"]
    if frame >= keys[-1]["frame"]:
        return keys[-1]["rot"]
    for a, b in zip(keys, keys[1:]):
        if a["frame"] <= frame < b["frame"]:
            t = (frame - a["frame"]) / (b["frame"] - a["frame"])
            return [x + (y - x) * t for x, y in zip(a["rot"], b["rot"])]
    raise AssertionError(f"frame {frame} not in the track")


def rotate(rot, v):
    """v turned by Euler XYZ degrees, R = Rz Ry Rx (the walk's convention)."""
    x, y, z = (math.radians(a) for a in rot)
    v = [v[0], math.cos(x) * v[1] - math.sin(x) * v[2], math.sin(x) * v[1] + math.cos(x) * v[2]]
    v = [math.cos(y) * v[0] + math.sin(y) * v[2], v[1], -math.sin(y) * v[0] + math.cos(y) * v[2]]
    return [math.cos(z) * v[0] - math.sin(z) * v[1], math.sin(z) * v[0] + math.cos(z) * v[1], v[2]]


def along(point, *terms):
    """point + sum of scale * vector."""
    out = list(point)
    for scale, vector in terms:
        out = [p + scale * v for p, v in zip(out, vector)]
    return out


def rest_axes(rig):
    """The rig's rest forward, up and side (up x forward), as the engine
    makes them (the templates' forward is square to their up already)."""
    fwd, up = rig["forward"], rig["up"]
    side = [up[1] * fwd[2] - up[2] * fwd[1], up[2] * fwd[0] - up[0] * fwd[2],
            up[0] * fwd[1] - up[1] * fwd[0]]
    return fwd, up, side


def flat_after(keys, frame):
    """The foot-flat key after a landing: the first planted hold at or after it."""
    for a, b in zip(keys, keys[1:]):
        if a["frame"] >= frame and a["pos"] == b["pos"] and a["rot"] == b["rot"]:
            return a
    return {"frame": frame, "pos": key_at(keys, frame), "rot": euler_at(keys, frame)}


def frames_to_check(walk, most):
    """Every key frame of the walk (at most `most`, spread over the walk),
    each with the frame halfway to the next (quarter frames at most: the
    scrubber and the frame shown write them exactly)."""
    frames = sorted({k["frame"] for track in walk["feet"] + [walk["body"]] for k in track["keys"]})
    if len(frames) > most:
        frames = [frames[i * (len(frames) - 1) // (most - 1)] for i in range(most)]
    between = [(a + b) / 2 for a, b in zip(frames, frames[1:])]
    return sorted(set(frames + between))


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """Make the walks and pages, open them all in one browser run; returns
    {name: (walk JSON, terrain facts, page result)}."""
    directory = tmp_path_factory.mktemp("preview")
    ff = Footfall(directory)
    hills = directory / "hills.ffb"
    ff("terrain", "gen", "hills", "--size", 8, "--separation", 0.05, "-o", hills)
    # 201,601 samples: above the default bound of 200,000
    big = directory / "big.ffb"
    ff("terrain", "gen", "plane", "--size", 22.45, "--separation", 0.05, "-o", big)

    stairs = directory / "stairs.ffb"
    ff("terrain", "gen", "stairs", "--size", 6, "--separation", 0.02, "-o", stairs)

    made = {}
    rigs = {}

    def page(name, terrain, walk_args, preview_args=(), edit=None, frames=12, play=True,
             from_file=False, rig=None, rig_file=None):
        walk = directory / f"{name}.json"
        ff("walk", "--terrain", terrain, *walk_args, "-o", walk)
        if edit:
            data = json.loads(walk.read_text())
            edit(data)
            walk.write_text(json.dumps(data, indent=1))
        html = directory / f"{name}.html"
        ff("preview", walk, "--terrain", terrain, *preview_args, "-o", html)
        info = json.loads(ff("terrain", "info", terrain).stdout)
        made[name] = (json.loads(walk.read_text()), info, html, frames, play, from_file)
        rigs[name] = json.loads(ff("rig", "template", rig).stdout) if rig else None
        if rig_file:
            rigs[name] = json.loads(Path(rig_file).read_text())

    # a thesis biped at 11 frames a step: its mid keys fall on half frames;
    # drawn as before (no rig: boxes, discs, parabolas)
    page("biped", hills, ["--rig", "biped", "--steps", 5, "--frames-per-step", 11,
                          "--style", "thesis"])
    # a natural biped climbing stairs: the template's soles, its swings as played
    page("stairs", stairs, ["--rig", "biped", "--steps", 6, "--at", "0,1,-1.2"], frames=16,
         rig="biped")
    def spoil(data):
        data["warnings"] = ["</script><script>window.injected = 1</script><!-- a"]

    # six feet, three a step, coloured by normal, drawn from 5000 of the samples,
    # with markup in its warnings
    page("hexapod", hills, ["--rig", "hexapod", "--steps", 3], ["--colour", "normal",
                                                               "--max-samples", 5000,
                                                               "--rig", "hexapod"],
         edit=spoil, frames=8, rig="hexapod")
    page("big", big, ["--rig", "quadruped", "--steps", 2], frames=3, rig="quadruped")
    # a biped walk drawn with a rig whose left leg is too short for it (0.6 m
    # from a hip 1 m up): that leg overreaches at every frame, the right never
    short = json.loads(ff("rig", "template", "biped").stdout)
    short["feet"][0]["leg_length"] = 0.6
    short_rig = directory / "short.json"
    short_rig.write_text(json.dumps(short))
    page("reach", hills, ["--rig", "biped", "--steps", 3], ["--rig", short_rig], frames=10,
         play=False, rig_file=short_rig)
    # the upper body: the HERO biped of tests/cli/test_natural_upper.py, one
    # knee target moved by hand behind its knee and out to the left (+x: the
    # walk runs along +z), where no body-forward pole would bend it; the same
    # walk without its rig; the DOG, whose fore knee targets are behind
    hero_rig = directory / "hero.rig.json"
    hero_rig.write_text(json.dumps(HERO))
    dog_rig = directory / "dog.rig.json"
    dog_rig.write_text(json.dumps(DOG))

    def move_target(data):
        node = next(n for n in data["nodes"] if n["name"] == "L_pole")
        for key in node["keys"]:
            key["pos"] = along(key["pos"], (1, POLE_MOVED))

    page("hero", hills, ["--rig", hero_rig, "--steps", 4], ["--rig", hero_rig], edit=move_target,
         frames=10, play=False)
    page("hero_bare", hills, ["--rig", hero_rig, "--steps", 3], frames=6, play=False)
    page("dog", hills, ["--rig", dog_rig, "--steps", 3], ["--rig", dog_rig], frames=8, play=False)
    # no steps: one pose, nothing to play; opened from its file, as a double-click would
    plane = directory / "plane.ffb"
    ff("terrain", "gen", "plane", "--size", 2, "--separation", 0.05, "-o", plane)
    page("still", plane, ["--rig", "spider", "--steps", 0], frames=1, play=False, from_file=True,
         rig="spider")
    # a natural walk of a rig without nodes: the quadruped template, its
    # node fields deleted
    bare = json.loads(ff("rig", "template", "quadruped").stdout)
    for role in ("pelvis", "head", "shoulders", "tail"):
        del bare[role]
    for foot in bare["feet"]:
        del foot["knee"]
    bare_rig = directory / "bare.rig.json"
    bare_rig.write_text(json.dumps(bare))
    page("bare", hills, ["--rig", bare_rig, "--steps", 2], frames=4, play=False,
         rig_file=bare_rig)

    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    spec = {"pages": [{"html": str(html), "frames": frames_to_check(walk, frames),
                       "screenshot": str(ARTIFACTS / "preview.png") if name == "biped" else None,
                       "screenshotFrame": 20, "play": play, "fromFile": from_file}
                      for name, (walk, _, html, frames, play, from_file) in made.items()]}
    spec_path = directory / "spec.json"
    spec_path.write_text(json.dumps(spec))
    result = subprocess.run([NODE, str(SCRIPT), "check", str(spec_path)], capture_output=True,
                            text=True, timeout=BROWSER_TIMEOUT, cwd=REPO)
    assert result.returncode == 0, f"preview.mjs failed:\n{result.stderr}"
    shown = json.loads(result.stdout)["pages"]
    for (_, (*_, html, _, _, _)), one in zip(made.items(), shown):
        # the page's facts, as the viewer reads them
        found = re.search(r'<script type="application/json" id="ff-meta">(.*?)</script>',
                          html.read_text(), re.S)
        one["meta"] = json.loads(found.group(1))
    for name, one in zip(made, shown):
        if name in ("hero", "dog"):   # the rig's values as the engine filled them in
            rigs[name] = rig_from_meta(one["meta"])
    return {name: (walk, info, one, rigs[name])
            for (name, (walk, info, *_)), one in zip(made.items(), shown)}


def rig_from_meta(meta):
    """A rig file's fields as the page's facts carry them: a rig given as
    little as the HERO and the DOG are has its hips and leg lengths filled in
    by the engine."""
    return {"name": meta["rig"]["name"], "forward": meta["rig"]["forward"],
            "up": meta["rig"]["up"], "sole": meta["rig"]["sole"],
            "body": {"pivot": meta["legs"]["pivot"]}, "body_mode": meta["legs"]["body_mode"],
            "feet": meta["legs"]["feet"]}


NAMES = ["biped", "stairs", "hexapod", "big", "still", "reach", "hero", "hero_bare", "dog", "bare"]
PLAYING = ["biped", "stairs", "hexapod", "big"]
SOLES = ["stairs", "hexapod", "big", "still"]   # natural walks of a template: their soles


@pytest.mark.parametrize("name", NAMES)
def test_page_loads_clean_and_asks_for_nothing(pages, name):
    _, _, page, _ = pages[name]
    assert page["errors"] == []
    assert page["console"] == []
    assert page["refused"] == []
    assert page["requests"] == [page["url"]]
    if name == "still":
        assert page["url"].startswith("file:///")
    else:
        assert page["url"] == "http://footfall.invalid/walk.html"


@pytest.mark.parametrize("name", NAMES)
def test_the_page_describes_the_walk(pages, name):
    walk, _, page, _ = pages[name]
    # the terrain by its file's name beside its id (the page is made from hills.ffb etc.)
    title = re.fullmatch(r"footfall preview: (.+), (\d+) steps on (\S+) \(terrain ([0-9a-f]{12})\)",
                         page["title"])
    assert title, page["title"]
    assert title.group(1, 2) == (walk["rig"], str(walk["steps_done"]))
    assert title.group(3).endswith(".ffb") and "/" not in title.group(3)
    assert title.group(4) == walk["terrain"][:12]
    assert page["legend"] == [foot["name"] for foot in walk["feet"]]
    assert page["frameRange"] == [walk["start_frame"], walk["end_frame"]]
    assert page["scrubber"] == {"type": "range", "min": str(walk["start_frame"]),
                                "max": str(walk["end_frame"])}
    assert page["frozen"]
    assert page["playingAtLoad"] == (walk["end_frame"] > walk["start_frame"])
    assert page["playDisabled"] == (walk["end_frame"] == walk["start_frame"])
    assert page["clamped"] == [walk["start_frame"], walk["end_frame"]]


@pytest.mark.parametrize("name", NAMES)
def test_the_scrubber_puts_each_foot_where_the_json_says(pages, name):
    walk, _, page, _ = pages[name]
    assert len(page["frames"]) >= min(3, walk["steps_done"] + 1)
    exact = 0
    for shown in page["frames"]:
        frame = shown["asked"]
        assert shown["frame"] == frame
        assert not shown["playing"], "moving the scrubber pauses the walk"
        assert shown["shown"] == (str(int(frame)) if frame == int(frame) else f"{frame:.2f}")
        assert set(shown["feet"]) == {foot["name"] for foot in walk["feet"]}
        for foot in walk["feet"]:
            want = key_at(foot["keys"], frame)
            got = shown["feet"][foot["name"]]
            if any(k["frame"] == frame for k in foot["keys"]):
                assert got == want, f"{foot['name']} at key frame {frame}"
                exact += 1
            else:
                assert got == pytest.approx(want, abs=1e-9), f"{foot['name']} at frame {frame}"
        assert shown["body"] == pytest.approx(key_at(walk["body"]["keys"], frame), abs=1e-9)
    assert exact >= len(walk["feet"]), "some frames were key frames"


def test_half_frame_keys_are_reached(pages):
    walk, _, page, _ = pages["biped"]
    halves = [k["frame"] for k in walk["feet"][0]["keys"] if k["frame"] != int(k["frame"])]
    assert halves, "11 frames a step put the mid keys on half frames"
    asked = {shown["asked"] for shown in page["frames"]}
    assert set(halves) <= asked


@pytest.mark.parametrize("name", PLAYING)
def test_play_moves_the_frame_and_pause_stops_it(pages, name):
    assert pages[name][2]["play"] == {"moved": True, "stopped": True}


def test_all_samples_shown_below_the_bound(pages):
    _, info, page, _ = pages["biped"]
    assert page["samples"] == {"shown": info["points"], "total": info["points"]}
    assert page["note"] == f"showing all {info['points']} samples"


def test_samples_decimated_above_the_default_bound(pages):
    _, info, page, _ = pages["big"]
    assert info["points"] > 200000
    assert page["samples"] == {"shown": 200000, "total": info["points"]}
    assert page["note"] == f"showing 200000 of {info['points']} samples (decimated for display)"


def test_samples_decimated_to_max_samples(pages):
    _, info, page, _ = pages["hexapod"]
    assert page["samples"] == {"shown": 5000, "total": info["points"]}
    assert "showing 5000 of" in page["note"]


def test_walk_text_cannot_end_the_script(pages):
    walk, _, page, _ = pages["hexapod"]
    assert "</script>" in walk["warnings"][0]
    assert page["injected"] is None
    assert page["errors"] == []
    assert pages["biped"][2]["injected"] is None


def test_screenshot_kept_as_an_artifact(pages):
    _, _, page, _ = pages["biped"]
    shot = ARTIFACTS / "preview.png"
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert shot.stat().st_size > 20000
    # the terrain and the walk cover a good part of the canvas
    assert page["drawn"] > 0.1


@pytest.mark.parametrize("name", SOLES)
def test_each_foot_is_drawn_as_its_sole_where_its_key_puts_it(pages, name):
    walk, _, page, rig = pages[name]
    assert walk["style"] == "natural"
    fwd, up, _ = rest_axes(rig)
    sole = rig["sole"]
    for shown in page["frames"]:
        frame = shown["asked"]
        for foot in walk["feet"]:
            got = shown["soles"][foot["name"]]
            pos, rot = key_at(foot["keys"], frame), euler_at(foot["keys"], frame)
            forward = rotate(rot, fwd)
            heel = along(pos, (-sole["heel"], forward))
            toe = along(pos, (sole["length"] - sole["heel"], forward))
            assert got["heel"] == pytest.approx(heel, abs=1e-6), (foot["name"], frame)
            assert got["toe"] == pytest.approx(toe, abs=1e-6), (foot["name"], frame)
            assert got["up"] == pytest.approx(rotate(rot, up), abs=1e-6)
            assert got["width"] == pytest.approx(sole["width"], abs=1e-6)
    assert "Each foot is its sole" in page["how"] and "as played" in page["how"]


@pytest.mark.parametrize("name", ["stairs", "hexapod", "big"])
def test_natural_swing_arcs_follow_the_keys(pages, name):
    walk, _, page, _ = pages[name]
    assert len(page["arcs"]) == len(walk["steps"])
    for step, arc in zip(walk["steps"], page["arcs"]):
        assert arc["foot"] == step["foot"]
        keys = next(f["keys"] for f in walk["feet"] if f["name"] == step["foot"])
        want = [key_at(keys, step["start_frame"])]
        want += [k["pos"] for k in keys if step["start_frame"] < k["frame"] < step["end_frame"]]
        want.append(key_at(keys, step["end_frame"]))
        assert len(arc["points"]) == len(want) > 3
        for got, point in zip(arc["points"], want):   # float32 vertices
            assert got == pytest.approx(point, abs=1e-5), step
        # through the apex, the step's mid
        assert any(max(abs(a - b) for a, b in zip(p, step["mid"])) < 1e-5 for p in arc["points"])


@pytest.mark.parametrize("name", ["stairs", "hexapod", "big"])
def test_landings_are_soles_standing_flat(pages, name):
    walk, _, page, rig = pages[name]
    fwd, up, side = rest_axes(rig)
    sole, lift = rig["sole"], page["landingLift"]
    assert 0 < lift <= 0.1 * sole["length"] + 1e-12
    assert len(page["landings"]) == len(walk["steps"])
    for step, landing in zip(walk["steps"], page["landings"]):
        keys = next(f["keys"] for f in walk["feet"] if f["name"] == step["foot"])
        flat = flat_after(keys, step["end_frame"])
        assert flat["pos"] == step["end"], "the foot stands flat on its landing"
        axes = [rotate(flat["rot"], v) for v in (fwd, up, side)]
        toe, half = sole["length"] - sole["heel"], sole["width"] / 2
        want = [along(flat["pos"], (a, axes[0]), (c, axes[2]), (lift, axes[1]))
                for a, c in ((-sole["heel"], half), (-sole["heel"], -half), (toe, -half),
                             (toe, half))]
        for got, corner in zip(landing["corners"], want):
            assert got == pytest.approx(corner, abs=1e-5), step


def test_a_thesis_walk_is_drawn_as_before(pages):
    """No rig for a thesis walk: boxes, discs, and each arc the parabola
    through the step's start, mid and end (17 points, t = k / 16)."""
    walk, _, page, _ = pages["biped"]
    assert page["landings"] is None and page["landingLift"] == 0
    assert all(shown["soles"] is None for shown in page["frames"])
    assert "parabola" in page["how"] and "discs" in page["how"]
    for step, arc in zip(walk["steps"], page["arcs"]):
        assert len(arc["points"]) == 17
        for k, got in enumerate(arc["points"]):
            t = k / 16
            a, b, c = 2 * t * t - 3 * t + 1, -4 * t * t + 4 * t, 2 * t * t - t
            want = [a * s + b * m + c * e
                    for s, m, e in zip(step["start"], step["mid"], step["end"])]
            assert got == pytest.approx(want, abs=1e-5)


# pages that know the rig: its legs; and those whose rig file the test has whole
LEGS = ["stairs", "hexapod", "big", "still", "reach", "hero", "dog"]
LEG_FILES = ["stairs", "hexapod", "big", "still", "reach"]


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def norm(a):
    return math.sqrt(dot(a, a))


def hip_at(walk, rig, foot, frame):
    """A foot's hip in the world at frame: the body's played position plus
    its played rotation of the hip's offset from the pivot."""
    body = walk["body"]["keys"]
    hip = next(f["hip"] for f in rig["feet"] if f["name"] == foot)
    return along(key_at(body, frame), (1, rotate(euler_at(body, frame),
                                                 sub(hip, rig["body"]["pivot"]))))


def knee_for(hip, foot, length, poles):
    """The two-bone knee, thigh and shin each length / 2, bent towards the
    first pole not within POLE_LEAST (the sine of their angle) of the leg."""
    axis = [x / norm(sub(foot, hip)) for x in sub(foot, hip)]
    for pole in poles:
        square = along(pole, (-dot(pole, axis), axis))
        if norm(square) > 0.2 * norm(pole):
            break
    bend = [x / norm(square) for x in square]
    d = norm(sub(foot, hip))
    rise = math.sqrt(max(length * length / 4 - d * d / 4, 0))
    return along(hip, (d / 2, axis), (rise, bend))


def leg_poles(walk, rig, foot, frame, hip):
    """The poles a leg bends by, in order: its knee target's offset from the
    hip when the walk has one for the foot, the body's forward, an aligned
    rig's foot's forward, the body's up."""
    fwd, up, _ = rest_axes(rig)
    body_rot = euler_at(walk["body"]["keys"], frame)
    poles = [rotate(body_rot, fwd)]
    if rig["body_mode"] == "aligned":
        poles.append(rotate(euler_at(foot["keys"], frame), fwd))
    poles.append(rotate(body_rot, up))
    target = next((n for n in walk.get("nodes", []) if n["role"] == "knee"
                   and n["foot"] == foot["name"]), None)
    if target:
        poles.insert(0, sub(key_at(target["keys"], frame), hip))
    return poles


def test_the_page_carries_each_legs_hip_and_length(pages):
    for name in LEG_FILES:
        _, _, page, rig = pages[name]
        assert page["meta"]["legs"] == {
            "pivot": rig["body"]["pivot"], "body_mode": rig["body_mode"],
            "feet": [{"name": f["name"], "hip": f["hip"], "leg_length": f["leg_length"]}
                     for f in rig["feet"]]}, name
    assert "legs" not in pages["biped"][2]["meta"]


@pytest.mark.parametrize("name", LEGS)
def test_each_leg_runs_from_its_hip_on_the_body_to_its_foot(pages, name):
    walk, _, page, rig = pages[name]
    fwd, _, side = rest_axes(rig)
    pivot = rig["body"]["pivot"]
    names = [f["name"] for f in rig["feet"]]
    # the body's frame: each left hip joined to its right one (L1_foot to
    # R1_foot, LH_foot to RH_foot: the templates' hips pair across so), and
    # every hip to the pivot
    lefts = [f for f in rig["feet"] if dot(sub(f["hip"], pivot), side) > 0]
    for shown in page["frames"]:
        frame, legs = shown["asked"], shown["legs"]
        assert legs != "missing" and legs["shown"], frame
        assert list(legs["feet"]) == names
        hips = {}
        for foot in walk["feet"]:
            got = legs["feet"][foot["name"]]
            hips[foot["name"]] = hip_at(walk, rig, foot["name"], frame)
            assert got["hip"] == pytest.approx(hips[foot["name"]], abs=1e-5), (foot["name"], frame)
            assert got["foot"] == pytest.approx(key_at(foot["keys"], frame), abs=1e-5)
        body = key_at(walk["body"]["keys"], frame)
        want = [(hips[f["name"]], hips["R" + f["name"][1:]]) for f in lefts]
        want += [(hips[n], body) for n in names]
        assert len(legs["frame"]) == len(want) == len(lefts) + len(names)
        for c, d in want:
            assert any(a == pytest.approx(c, abs=1e-5) and b == pytest.approx(d, abs=1e-5)
                       for a, b in legs["frame"]), (frame, c, d)
    assert page["legsControl"] == {"checked": True, "hidden": False, "disabled": False}
    assert "legs run hip, knee, foot" in page["how"]


@pytest.mark.parametrize("name", LEGS)
def test_a_reachable_knee_is_half_a_leg_from_hip_and_foot(pages, name):
    walk, _, page, rig = pages[name]
    reachable = 0
    for shown in page["frames"]:
        frame = shown["asked"]
        for foot, spec in zip(walk["feet"], rig["feet"]):
            got = shown["legs"]["feet"][foot["name"]]
            hip, at = hip_at(walk, rig, foot["name"], frame), key_at(foot["keys"], frame)
            length = spec["leg_length"]
            if norm(sub(at, hip)) > length * (1 - 1e-6):
                continue   # out of reach (or at its very end): the next test's
            reachable += 1
            assert not got["overreach"] and got["colour"] == page["legColours"]["reach"]
            knee = got["knee"]
            assert norm(sub(knee, got["hip"])) == pytest.approx(length / 2, abs=1e-5)
            assert norm(sub(knee, got["foot"])) == pytest.approx(length / 2, abs=1e-5)
            poles = leg_poles(walk, rig, foot, frame, hip)
            assert knee == pytest.approx(knee_for(hip, at, length, poles), abs=1e-5), frame
            if name in ("stairs", "big", "reach"):
                # a biped's and a quadruped's knees bend towards the body's forward
                middle = [(h + f) / 2 for h, f in zip(hip, at)]
                assert dot(sub(knee, middle), poles[0]) > 0, (foot["name"], frame)
    assert reachable >= len(page["frames"]) * (1 if name == "reach" else len(walk["feet"]))


def test_an_overreaching_leg_is_drawn_straight_and_red(pages):
    walk, _, page, rig = pages["reach"]
    colours = page["legColours"]
    red = [int(colours["overreach"][i:i + 2], 16) for i in (1, 3, 5)]
    assert red[0] >= 0xc0 and max(red[1:]) <= 0x80, "overreaching legs are red"
    assert colours["reach"] != colours["overreach"]
    short = rig["feet"][0]
    assert short["name"] == "L_foot" and short["leg_length"] == 0.6
    for shown in page["frames"]:
        frame = shown["asked"]
        got = shown["legs"]["feet"]["L_foot"]
        hip = hip_at(walk, rig, "L_foot", frame)
        at = key_at(walk["feet"][0]["keys"], frame)
        distance = norm(sub(at, hip))
        assert distance > 0.6
        assert got["overreach"] and got["colour"] == colours["overreach"], frame
        # straight toward the foot: the knee a half leg along the line to it
        assert got["knee"] == pytest.approx(along(hip, (0.3 / distance, sub(at, hip))), abs=1e-5)
        assert got["foot"] == pytest.approx(at, abs=1e-5)
        assert not shown["legs"]["feet"]["R_foot"]["overreach"]
    assert "red where the foot is beyond the leg's length" in page["how"]


@pytest.mark.parametrize("name", LEGS)
def test_the_legs_check_box_hides_and_shows_them(pages, name):
    _, _, page, _ = pages[name]
    states = [{k: state[k] for k in ("checked", "shown", "redrawn")}
              for state in page["legsToggle"]]
    assert states == [{"checked": False, "shown": False, "redrawn": True},
                      {"checked": True, "shown": True, "redrawn": True}]


def test_without_the_rig_no_legs_are_drawn(pages):
    walk, _, page, rig = pages["biped"]
    assert rig is None and "legs" not in page["meta"]
    assert page["frames"] and all(shown["legs"] is None for shown in page["frames"])
    # the check box is there, hidden and off: nothing for it to show
    assert page["legsControl"] == {"checked": True, "hidden": True, "disabled": True}
    assert page["legsToggle"] is None
    assert "legs run" not in page["how"]


# walks with upper-body nodes: the HERO's and the DOG's, and every natural
# walk of a template (each declares an upper body); with the spine's
# segments each draws (a biped's pivot, pelvis, chest, head and two arms; a
# quadruped's pelvis and tail, shoulders and head; a hexapod's or a
# spider's head)
SPINES = {"hero": 5, "hero_bare": 5, "dog": 4, "stairs": 5, "reach": 5, "big": 4, "hexapod": 1,
          "still": 1}
UPPER = list(SPINES)
NO_UPPER = ["biped", "bare"]   # a thesis walk; a rig without nodes


def mean_leg(walk, rig):
    """The length the upper body is sized by: the rig's mean leg, or without
    the rig the body's mean distance to the feet at the first frame."""
    if rig:
        return sum(f["leg_length"] for f in rig["feet"]) / len(rig["feet"])
    body = walk["body"]["keys"][0]["pos"]
    return sum(norm(sub(f["keys"][0]["pos"], body)) for f in walk["feet"]) / len(walk["feet"])


def upper_axes(rig):
    """The rest axes the upper body is posed in: the rig's, else Y up, Z forward."""
    return rest_axes(rig) if rig else ([0, 0, 1], [0, 1, 0], [1, 0, 0])


def spine_for(walk):
    """The spine's segments by role, as node names (None: the body's pivot),
    then each arm's root joined to the chest (else the shoulders, else the
    pivot)."""
    roles = {n["role"]: n["name"] for n in walk["nodes"]}

    def chain(start, order):
        out, at = [], start
        for role in order:
            if role in roles:
                out.append((at, roles[role]))
                at = roles[role]
        return out
    if len(walk["feet"]) <= 2:
        trunk = chain(None, ["pelvis", "chest", "shoulders", "head"]) + \
            chain(roles.get("pelvis"), ["tail"])
    else:
        trunk = chain(None, ["pelvis", "tail"]) + chain(None, ["chest", "shoulders", "head"])
    shoulder = roles.get("chest", roles.get("shoulders"))
    return trunk + [(shoulder, n["name"]) for n in walk["nodes"] if n["role"] == "arm"]


@pytest.mark.parametrize("name", UPPER)
def test_the_nodes_are_drawn_where_their_tracks_put_them(pages, name):
    walk, _, page, rig = pages[name]
    assert walk["nodes"], "the rig declares an upper body"
    tracks = {n["name"]: n for n in walk["nodes"]}
    want = spine_for(walk)
    roles = {n["role"] for n in walk["nodes"]}
    assert len(want) == SPINES[name]
    for shown in page["frames"]:
        frame, upper = shown["asked"], shown["upper"]
        assert upper != "missing" and upper is not None and upper["shown"], frame
        assert list(upper["nodes"]) == list(tracks)
        at = {}
        for node in walk["nodes"]:
            got = upper["nodes"][node["name"]]
            assert got["role"] == node["role"]
            at[node["name"]] = key_at(node["keys"], frame)
            assert got["pos"] == pytest.approx(at[node["name"]], abs=1e-5), (node["name"], frame)
        at[None] = key_at(walk["body"]["keys"], frame)   # the pivot: the body as played
        assert len(upper["spine"]) == len(want)
        for (a, b), (got_a, got_b) in zip(want, upper["spine"]):
            assert got_a == pytest.approx(at[a], abs=1e-5), (a, b, frame)
            assert got_b == pytest.approx(at[b], abs=1e-5), (a, b, frame)
    names = {n["role"]: n["name"] for n in walk["nodes"]}
    if "tail" in roles:   # a quadruped: pelvis, tail behind the pivot; shoulders, head in front
        from_pivot = [pair for pair in want if None in pair]
        assert from_pivot == [(None, names["pelvis"]), (None, names["shoulders"])]
    if len(walk["feet"]) > 4:   # a hexapod's, a spider's: the pivot to the head
        assert want == [(None, names["head"])]
    assert page["upperControl"] == {"checked": True, "hidden": False, "disabled": False}
    assert "the upper body is sticks" in page["how"]


@pytest.mark.parametrize("name", UPPER)
def test_the_arms_hang_along_their_nodes_down(pages, name):
    walk, _, page, rig = pages[name]
    _, up, _ = upper_axes(rig)
    length = ARM_FRACTION * mean_leg(walk, rig)
    arms = [n for n in walk["nodes"] if n["role"] == "arm"]
    assert len(arms) == (2 if len(walk["feet"]) <= 2 else 0)   # a biped's
    swung = 0
    for shown in page["frames"]:
        frame, upper = shown["asked"], shown["upper"]
        assert upper["armLength"] == pytest.approx(length, rel=1e-12)
        assert list(upper["arms"]) == [a["name"] for a in arms]
        for arm in arms:
            got = upper["arms"][arm["name"]]
            root, rot = key_at(arm["keys"], frame), euler_at(arm["keys"], frame)
            down = [-v for v in rotate(rot, up)]
            assert got["root"] == pytest.approx(root, abs=1e-5)
            hand = along(root, (length, down))
            assert got["hand"] == pytest.approx(hand, abs=1e-5), (arm["name"], frame)
            # the swing shows: the hand is off the plumb line by the arm's turn
            swung += abs(rot[0]) > 3
    assert swung or not arms or len(page["frames"]) < 4


@pytest.mark.parametrize("name", UPPER)
def test_the_head_looks_level_along_the_heading(pages, name):
    walk, _, page, rig = pages[name]
    fwd, up, _ = upper_axes(rig)
    head = next(n for n in walk["nodes"] if n["role"] == "head")
    length = LOOK_FRACTION * mean_leg(walk, rig)
    for shown in page["frames"]:
        frame, got = shown["asked"], shown["upper"]["head"]
        pos = key_at(head["keys"], frame)
        assert got["pos"] == pytest.approx(pos, abs=1e-5)
        look = sub(got["look"], pos)
        forward = rotate(euler_at(head["keys"], frame), fwd)
        assert look == pytest.approx([length * v for v in forward], abs=1e-5), frame
        # level: square to gravity's up (+y on these terrains), within 0.5 deg
        assert abs(dot(look, up)) < length * math.sin(math.radians(0.5)), frame
        # facing the heading: the body's forward, laid level
        heading = rotate(euler_at(walk["body"]["keys"], frame), fwd)
        heading = along(heading, (-dot(heading, up), up))
        cosine = dot(look, heading) / norm(look) / norm(heading)
        assert cosine > math.cos(math.radians(1)), frame


@pytest.mark.parametrize("name", UPPER)
def test_each_knee_target_is_a_cross_with_a_line_to_its_knee(pages, name):
    walk, _, page, rig = pages[name]
    fwd, up, side = upper_axes(rig)
    size = CROSS_FRACTION * mean_leg(walk, rig)
    knees = [n for n in walk["nodes"] if n["role"] == "knee"]
    assert [k["foot"] for k in knees] == [f["name"] for f in walk["feet"]]
    for shown in page["frames"]:
        frame, upper = shown["asked"], shown["upper"]
        for node in knees:
            got = upper["knees"][node["name"]]
            target, rot = key_at(node["keys"], frame), euler_at(node["keys"], frame)
            assert got["foot"] == node["foot"]
            assert got["target"] == pytest.approx(target, abs=1e-5)
            for (a, b), axis in zip(got["cross"], (side, up, fwd)):
                half = [size / 2 * v for v in rotate(rot, axis)]
                assert a == pytest.approx(sub(target, half), abs=1e-5)
                assert b == pytest.approx(along(target, (1, half)), abs=1e-5)
            if rig is None:   # no legs: no knee to draw a line to
                assert got["knee"] is None
            else:
                knee = shown["legs"]["feet"][node["foot"]]["knee"]
                assert got["knee"] == pytest.approx(knee, abs=1e-6)


@pytest.mark.parametrize("name", ["hero", "dog"])
def test_a_knee_bends_towards_its_target(pages, name):
    """The two-bone solve bends the knee towards the knee target (its offset
    from the hip, less its part along the leg), as a DCC's IK does: the knee
    lies on the side of the hip-foot line where the target is, and exactly
    where the solve with that pole puts it."""
    walk, _, page, rig = pages[name]
    fwd, _, side = rest_axes(rig)
    targets = {n["foot"]: n for n in walk["nodes"] if n["role"] == "knee"}
    bent = {}
    for shown in page["frames"]:
        frame = shown["asked"]
        body_rot = euler_at(walk["body"]["keys"], frame)
        for foot, spec in zip(walk["feet"], rig["feet"]):
            hip, at = hip_at(walk, rig, foot["name"], frame), key_at(foot["keys"], frame)
            got = shown["legs"]["feet"][foot["name"]]["knee"]
            length = spec["leg_length"]
            d = norm(sub(at, hip))
            if d > length * (1 - 1e-3):
                continue   # straight: no bend to judge
            axis = [v / d for v in sub(at, hip)]
            target = key_at(targets[foot["name"]]["keys"], frame)

            def off(p):   # p's offset from the hip-foot line, square to it
                r = sub(p, hip)
                return along(r, (-dot(r, axis), axis))
            assert dot(off(got), off(target)) > 0, (foot["name"], frame)
            poles = leg_poles(walk, rig, foot, frame, hip)
            assert got == pytest.approx(knee_for(hip, at, length, poles), abs=1e-5)
            bent.setdefault(foot["name"], []).append(
                (dot(off(got), rotate(body_rot, fwd)), dot(off(got), rotate(body_rot, side))))
    assert set(bent) == set(targets)
    if name == "hero":
        # the moved target: the left knee bends back and out to the left; the right one ahead
        assert all(ahead < 0 and left > 0 for ahead, left in bent["L_ik"])
        assert all(ahead > 0 for ahead, _ in bent["R_ik"])
    else:
        # the DOG's fore knees bend back towards their targets, its hind knees ahead
        for foot in ("LF", "RF"):
            assert all(ahead < 0 for ahead, _ in bent[foot]), foot
        for foot in ("LH", "RH"):
            assert all(ahead > 0 for ahead, _ in bent[foot]), foot
    assert "towards its pole target" in page["how"]


@pytest.mark.parametrize("name", UPPER)
def test_the_upper_body_check_box_hides_and_shows_it(pages, name):
    _, _, page, rig = pages[name]
    legs = None if rig is None else True
    assert page["upperToggle"] == [
        {"checked": False, "shown": False, "legsShown": legs, "redrawn": True},
        {"checked": True, "shown": True, "legsShown": legs, "redrawn": True}]
    if rig is not None:   # the knee targets' lines go with the legs
        assert [state["kneeLines"] for state in page["legsToggle"]] == \
            [[False] * len(rig["feet"]), [True] * len(rig["feet"])]


def test_without_the_rig_the_upper_body_is_drawn_y_up(pages):
    walk, _, page, rig = pages["hero_bare"]
    assert rig is None and "legs" not in page["meta"] and "rig" not in page["meta"]
    assert page["legsControl"]["hidden"] and not page["upperControl"]["hidden"]
    assert all(shown["legs"] is None and shown["upper"]["shown"] for shown in page["frames"])
    assert "faint line" not in page["how"]


@pytest.mark.parametrize("name", NO_UPPER)
def test_a_walk_without_nodes_has_no_upper_body(pages, name):
    walk, _, page, _ = pages[name]
    assert "nodes" not in walk
    assert page["frames"] and all(shown["upper"] is None for shown in page["frames"])
    assert page["upperControl"] == {"checked": True, "hidden": True, "disabled": True}
    assert page["upperToggle"] is None
    assert "upper body" not in page["how"]


def test_each_foot_is_the_colour_the_svg_gives_it(pages, tmp_path):
    """The preview colours a foot as the walk's SVG does (one palette, foot
    by foot), in its legend as in its drawing; it once gave the feet hues of
    its own."""
    walk, _, page, _ = pages["hexapod"]
    path = tmp_path / "hexapod.json"
    path.write_text(json.dumps(walk))
    svg = tmp_path / "hexapod.svg"
    Footfall(tmp_path)("export", path, "--format", "svg", "-o", svg)
    legend = svg.read_text().split('<g id="legend">', 1)[1].split("</g>", 1)[0]
    drawn = re.findall(r'<rect [^>]*fill="(#[0-9a-f]{6})"/><text [^>]*>([^<]+)</text>', legend)
    assert [name for _, name in drawn] == [f["name"] for f in walk["feet"]]
    svg_colours = [colour for colour, _ in drawn]
    assert len(set(svg_colours)) == len(svg_colours) == 6
    assert page["footColours"] == svg_colours
    as_rgb = [f"rgb({int(c[1:3], 16)}, {int(c[3:5], 16)}, {int(c[5:7], 16)})" for c in svg_colours]
    assert page["legendColours"] == as_rgb
