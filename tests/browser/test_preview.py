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
- a terrain above the sample bound is decimated and the page says so;
- text from the walk cannot end the page's <script> elements;
- a screenshot is kept in build/test-artifacts/preview.png.
"""

import json
import os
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

    made = {}

    def page(name, terrain, walk_args, preview_args=(), edit=None, frames=12, play=True,
             from_file=False):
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

    # a biped at 11 frames a step: its mid keys fall on half frames
    page("biped", hills, ["--rig", "biped", "--steps", 5, "--frames-per-step", 11])
    def spoil(data):
        data["warnings"] = ["</script><script>window.injected = 1</script><!-- a"]

    # six feet, three a step, coloured by normal, drawn from 5000 of the samples,
    # with markup in its warnings
    page("hexapod", hills, ["--rig", "hexapod", "--steps", 3], ["--colour", "normal",
                                                               "--max-samples", 5000],
         edit=spoil, frames=8)
    page("big", big, ["--rig", "quadruped", "--steps", 2], frames=3)
    # no steps: one pose, nothing to play; opened from its file, as a double-click would
    plane = directory / "plane.ffb"
    ff("terrain", "gen", "plane", "--size", 2, "--separation", 0.05, "-o", plane)
    page("still", plane, ["--rig", "spider", "--steps", 0], frames=1, play=False, from_file=True)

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
    return {name: (walk, info, one)
            for (name, (walk, info, *_)), one in zip(made.items(), shown)}


NAMES = ["biped", "hexapod", "big", "still"]
PLAYING = ["biped", "hexapod", "big"]


@pytest.mark.parametrize("name", NAMES)
def test_page_loads_clean_and_asks_for_nothing(pages, name):
    _, _, page = pages[name]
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
    walk, _, page = pages[name]
    assert page["title"] == f"footfall preview: {walk['rig']}, {walk['steps_done']} steps"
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
    walk, _, page = pages[name]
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
    walk, _, page = pages["biped"]
    halves = [k["frame"] for k in walk["feet"][0]["keys"] if k["frame"] != int(k["frame"])]
    assert halves, "11 frames a step put the mid keys on half frames"
    asked = {shown["asked"] for shown in page["frames"]}
    assert set(halves) <= asked


@pytest.mark.parametrize("name", PLAYING)
def test_play_moves_the_frame_and_pause_stops_it(pages, name):
    assert pages[name][2]["play"] == {"moved": True, "stopped": True}


def test_all_samples_shown_below_the_bound(pages):
    _, info, page = pages["biped"]
    assert page["samples"] == {"shown": info["points"], "total": info["points"]}
    assert page["note"] == f"showing all {info['points']} samples"


def test_samples_decimated_above_the_default_bound(pages):
    _, info, page = pages["big"]
    assert info["points"] > 200000
    assert page["samples"] == {"shown": 200000, "total": info["points"]}
    assert page["note"] == f"showing 200000 of {info['points']} samples (decimated for display)"


def test_samples_decimated_to_max_samples(pages):
    _, info, page = pages["hexapod"]
    assert page["samples"] == {"shown": 5000, "total": info["points"]}
    assert "showing 5000 of" in page["note"]


def test_walk_text_cannot_end_the_script(pages):
    walk, _, page = pages["hexapod"]
    assert "</script>" in walk["warnings"][0]
    assert page["injected"] is None
    assert page["errors"] == []
    assert pages["biped"][2]["injected"] is None


def test_screenshot_kept_as_an_artifact(pages):
    _, _, page = pages["biped"]
    shot = ARTIFACTS / "preview.png"
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert shot.stat().st_size > 20000
    # the terrain and the walk cover a good part of the canvas
    assert page["drawn"] > 0.1
