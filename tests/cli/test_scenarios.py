"""End-to-end walks through the command on generated terrains: a biped on hills
and up stairs, a biped crossing a bridge over a floor, a spider up a wall and
round a sphere.

Each walk is made in both styles, natural (the default) and thesis. For each,
read from the command's JSON and checked against the terrain file the command
was given:
- every landing lies on the surface: a thesis landing is a sample of the
  terrain; a natural one stands on the plane fitted to the ground under its
  sole, raised onto the highest sample there, so its key point lies within
  the contact tolerance (1 cm at a 0.26 m sole, scaled with the sole) of the
  nearest sample, along that sample's normal;
- every swing's mid point lies outside the surface under it (on the side the
  nearest sample's normal faces) and more than half the rig's clearance from
  every sample;
- after the first gait cycle every stride is the step length asked for,
  within a quarter (or a sample or two), unless a warning names that step;
- the groups step in gait order.
"""

import json
import math
import struct

import pytest

from cli_helpers import read_binary_terrain, run_ok


class SampleIndex:
    """The terrain's samples in a hash of cubes, for nearest-sample lookups in
    Python (exact: it searches outwards until nothing nearer can remain)."""

    def __init__(self, samples, cell):
        self.samples = samples
        self.cell = cell
        self.cells = {}
        for i, s in enumerate(samples):
            self.cells.setdefault(self._key(s[:3]), []).append(i)

    def _key(self, p):
        return tuple(int(math.floor(v / self.cell)) for v in p)

    def nearest(self, p):
        cx, cy, cz = self._key(p)
        best, best_d2 = None, math.inf
        for ring in range(0, 64):
            for dx in range(-ring, ring + 1):
                for dy in range(-ring, ring + 1):
                    for dz in range(-ring, ring + 1):
                        if max(abs(dx), abs(dy), abs(dz)) != ring:
                            continue
                        for i in self.cells.get((cx + dx, cy + dy, cz + dz), ()):
                            s = self.samples[i]
                            d2 = sum((s[a] - p[a]) ** 2 for a in range(3))
                            if d2 < best_d2:
                                best, best_d2 = i, d2
            if best is not None and math.sqrt(best_d2) <= ring * self.cell:
                return best
        return best


STYLES = ["natural", "thesis"]


def walk(terrain_path, rig, style, *options):
    out = run_ok(["walk", "--terrain", terrain_path, "--rig", rig, "--style", style, *options])
    return json.loads(out)


def rig_values(rig, scale=1):
    return json.loads(run_ok(["rig", "template", rig, "--scale", scale]))


def f32(v):
    """A JSON number (written as the shortest decimal of a float32) back to
    that float32 value."""
    return struct.unpack("<f", struct.pack("<f", v))[0]


def check_walk(w, terrain_path, rig, style):
    _, _, samples, _ = read_binary_terrain(terrain_path)
    contact = 0.01 * rig["sole"]["length"] / 0.26
    points = {tuple(s[:3]) for s in samples}
    index = SampleIndex(samples, 0.2)
    clearance = rig["clearance"]
    length = rig["step_length"]
    groups = rig["gait"]
    warned = {int(text.split(":")[0].split()[1]) for text in w["warnings"]
              if text.startswith("step ")}
    # group moves in order: step records sharing a start frame are one move
    frames = sorted({s["start_frame"] for s in w["steps"]})
    for s in w["steps"]:
        move = frames.index(s["start_frame"])
        assert s["group"] == groups[move % len(groups)]
        # the landing is a terrain sample (thesis), on the ground under it
        # within the contact tolerance (natural)
        if style == "thesis":
            assert tuple(f32(v) for v in s["end"]) in points, (
                f"landing {s['end']} is not a sample of the terrain")
        else:
            near = samples[index.nearest(s["end"])]
            height = sum((s["end"][a] - near[a]) * near[3 + a] for a in range(3))
            assert abs(height) <= contact, (
                f"landing {s['end']} is {height:.4f} off the ground under it")
        # the mid point is outside the surface under it (on the side its
        # normal faces) and at least half the clearance from every sample
        # (over a convex edge "above" is along neither face's normal)
        if s["start"] != s["end"]:
            near = samples[index.nearest(s["mid"])]
            height = sum((s["mid"][a] - near[a]) * near[3 + a] for a in range(3))
            gap = math.dist(s["mid"], near[:3])
            assert height > 0 and gap > 0.5 * clearance, (
                f"mid {s['mid']} is only {gap:.4f} from the ground ({height:.4f} along its normal)")
        # strides as asked after the first cycle, or a warning says why (but
        # a natural walk's closing steps, docs/how-walks-are-made.md: a
        # biped's last, half a stride, to beside the other foot; a
        # multiped's last G - 1 of G groups on terrain fine for its steps,
        # each as far as its group lies behind the one ahead: (G - 1)/G,
        # ..., 1/G of a stride in a steady walk, and never more than one)
        moves, g = len(frames), len(groups)
        biped = len(rig["feet"]) == 2 and g == 2
        fine = not any("coarse for steps" in x for x in w["warnings"])  # the engine's own test
        closing = style == "natural" and (
            (biped and move == moves - 1 and move >= 2)
            or (not biped and fine and g >= 2 and moves >= 3 * g and move >= moves - (g - 1)))
        if closing and biped:
            assert abs(math.dist(s["start"], s["end"]) - length / 2) <= max(0.25 * length, 0.1)
        elif closing:
            assert math.dist(s["start"], s["end"]) <= length + max(0.25 * length, 0.1)
        elif move >= len(groups):
            stride = math.dist(s["start"], s["end"])
            if abs(stride - length) > max(0.25 * length, 0.1):
                assert move + 1 in warned, (
                    f"step {move + 1}: a stride of {stride:.3f} where {length} was asked, "
                    f"with no warning")


@pytest.fixture(scope="module")
def hills(terrain):
    return terrain("hills", 16, 0.05)


@pytest.mark.parametrize("style", STYLES)
def test_biped_on_hills(hills, style):
    w = walk(hills, "biped", style, "--steps", 12, "--at", "0,1,-6")
    check_walk(w, hills, rig_values("biped"), style)
    assert w["steps_done"] == 12
    # it went forward, along +Z: from z = -6, most of its 12 half-strides of
    # 0.6 m (the natural biped shortens its steps up and down steep slopes)
    assert w["steps"][-1]["end"][2] > -6 + 0.75 * 12 * 0.6


@pytest.mark.parametrize("style", STYLES)
def test_biped_up_stairs(terrain, style):
    stairs = terrain("stairs", 8, 0.05)
    w = walk(stairs, "biped", style, "--steps", 10, "--at", "0,1,-2")
    check_walk(w, stairs, rig_values("biped"), style)
    heights = [s["end"][1] for s in w["steps"]]
    assert max(heights) >= 0.9  # it climbed
    for s in w["steps"]:
        assert s["normal_end"][1] > 0.99, "a foot stood on a riser"


@pytest.mark.parametrize("style", STYLES)
def test_biped_crosses_the_bridge_and_stays_on_it(terrain, style):
    bridge = terrain("bridge", 16, 0.05)
    w = walk(bridge, "biped", style, "--steps", 20, "--at", "0,1.4,-6")
    check_walk(w, bridge, rig_values("biped"), style)
    assert w["steps_done"] == 20
    assert all(abs(s["end"][1] - 0.4) < 1e-6 for s in w["steps"]), "a foot left the deck"
    assert w["steps"][-1]["end"][2] > 4  # across, not round


@pytest.mark.parametrize("style", STYLES)
def test_spider_climbs_the_wall(terrain, tmp_path, style):
    wall = terrain("wall", 8, 0.02)
    rig_path = tmp_path / "spider.json"
    run_ok(["rig", "template", "spider", "--scale", 3, "-o", rig_path])
    w = walk(wall, rig_path, style, "--steps", 40, "--at", "0,0.18,-1.5")
    check_walk(w, wall, rig_values("spider", 3), style)
    assert w["steps_done"] == 40
    assert max(s["end"][1] for s in w["steps"]) > 0.5  # up the wall's face
    on_face = [s for s in w["steps"] if abs(s["end"][2]) < 1e-6 and s["end"][1] > 0.05]
    assert on_face, "no foot landed on the wall"


@pytest.mark.parametrize("style", STYLES)
def test_spider_goes_round_the_sphere(terrain, tmp_path, style):
    sphere = terrain("sphere", 4, 0.02)
    rig_path = tmp_path / "spider.json"
    run_ok(["rig", "template", "spider", "--scale", 2, "-o", rig_path])
    rig = rig_values("spider", 2)
    w = walk(sphere, rig_path, style, "--steps", 60, "--at", "0,2.12,0")
    check_walk(w, sphere, rig, style)
    assert w["steps_done"] == 60
    # on a sample (thesis), on a sole's plane touching the sphere (natural)
    within = 1e-5 if style == "thesis" else 0.01 * rig["sole"]["length"] / 0.26
    for s in w["steps"]:
        assert abs(math.dist(s["end"], (0, 0, 0)) - 2) < within
    assert min(s["end"][1] for s in w["steps"]) < 1.0  # well past the top
