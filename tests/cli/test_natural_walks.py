"""The natural style's walks, measured as a character TD measures them
(tests/lib/walkfigures.py, from the walk JSON and the terrain alone): soles
on the ground and never inside it, swings that clear it as every format
plays them back, eased swings with one speed peak, a heel that rolls off
the ball, turns that never cross the feet. On stairs of several rises and
treads, up, down and at an angle to the flight; hills, a 30 degree ramp up,
down and across; a wall and a sphere for the spider; an imported mesh; a
level floor.

The figures' bounds (docs/how-walks-are-made.md says each):
- no landing with ground inside its sole (more than the contact tolerance,
  1 cm at a 0.26 m sole): no toe in a riser;
- the sole's plane within 5 mm (RMS) of the ground carrying it;
- at most 30% of a sole over nothing;
- no swing's sole inside the ground at any frame, under Euler or spherical
  interpolation;
- forward speed at lift and landing at most 0.1 of the swing's mean, one peak.
"""

import json
import math
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import REPO, run, run_ok

sys.path.insert(0, str(REPO / "tests" / "lib"))
sys.path.insert(0, str(REPO / "clients" / "python"))
import walkfigures as wf  # noqa: E402
from footfall import Walk  # noqa: E402

RIGS = {}


def rig(kind):
    if kind not in RIGS:
        RIGS[kind] = json.loads(run_ok(["rig", "template", kind]))
    return RIGS[kind]


def contact(kind):
    return 0.01 * rig(kind)["sole"]["length"] / 0.26


def walk(terrain, kind, *args, name="walk"):
    """The natural walk's JSON as a Walk (and its warnings)."""
    code, out, err = run(["walk", "--terrain", terrain, "--rig", kind, *args])
    assert code == 0, err
    return Walk.from_json(out, name)


def check_feet(w, kind, terrain_path, cell):
    """Every figure of the feet; returns them for the test to say more."""
    for track in w.tracks():  # every track spans the walk: none stops early
        assert track.keys[0].frame == w.start_frame and track.keys[-1].frame == w.end_frame, (
            track.name, track.keys[0].frame, track.keys[-1].frame, w.start_frame, w.end_frame)
    ground = wf.Ground.load(terrain_path, cell=cell)
    r = rig(kind)
    landings = wf.landing_figures(w, r, ground, contact=contact(kind))
    assert landings, "no foot-flat hold to measure"
    inside = [x for x in landings if x["inside"] > contact(kind)]
    assert not inside, f"{len(inside)} landings with ground inside the sole: {inside[:3]}"
    worst = max(x["plane_error"] for x in landings)
    assert worst <= 0.005 * r["sole"]["length"] / 0.26, f"sole plane error {worst:.4f}"
    over = max(x["overhang"] for x in landings)
    assert over <= 0.3 + 1e-9, f"{over:.0%} of a sole over nothing"
    for slerped in (False, True):
        gaps = wf.swing_clearance(w, r, ground, slerped=slerped)
        bad = [g for g in gaps if g[3] < -1e-4]
        assert not bad, f"swings inside the ground ({'slerp' if slerped else 'euler'}): {bad[:3]}"
    for foot, speeds in wf.swing_speeds(w):
        if len(speeds) < 4 or sum(speeds) < 1e-6:
            continue
        mean = sum(speeds) / len(speeds)
        assert speeds[0] <= 0.1 * mean and speeds[-1] <= 0.1 * mean, (foot, speeds)
        assert peaks(speeds) == 1, (foot, speeds)
    return landings


def peaks(speeds):
    """The local maxima of a speed profile, a run of (nearly) equal speeds
    counting once: linear playback moves at a constant speed between keys."""
    top = max(speeds)
    runs = []
    for v in speeds:
        if runs and abs(v - runs[-1]) <= 0.02 * top:
            continue
        runs.append(v)
    return sum(1 for i in range(len(runs))
               if (i == 0 or runs[i] > runs[i - 1]) and (i == len(runs) - 1 or runs[i] > runs[i + 1])
               and runs[i] > 0.1 * top)


@pytest.fixture(scope="module")
def pool():
    with ThreadPoolExecutor(max_workers=4) as p:
        yield p


# ---------------------------------------------------------------------------
# Stairs

FLIGHTS = [(0.15, 0.30), (0.18, 0.25), (0.12, 0.36)]


@pytest.mark.parametrize("rise, tread", FLIGHTS)
def test_stairs_up_down_and_at_an_angle(terrain, rise, tread, pool):
    stairs = terrain("stairs", 6, 0.02, "ffb", "--height", rise, "--tread", tread)
    top = math.floor(3 / tread) * rise
    cases = {
        "up": ["--steps", 8, "--at", "0,1,-1.2"],
        "down": ["--steps", 8, "--at", f"0,{top + 1},2.6", "--facing", "0,0,-1"],
        "angled": ["--steps", 8, "--at", "-0.4,1,-1.2", "--facing", "0.34,0,0.94"],
    }
    walks = dict(zip(cases, pool.map(lambda a: walk(stairs, "biped", *a), cases.values())))
    for name, w in walks.items():
        assert w.steps_done >= 6, (name, w.warnings)
        check_feet(w, "biped", stairs, 0.04)
    # the flight was climbed (and come down): the feet end a rise apart or more
    assert walks["up"].steps[-1].end[1] >= 4 * rise
    assert walks["down"].steps[-1].end[1] <= top - 4 * rise


# ---------------------------------------------------------------------------
# Other ground

@pytest.mark.parametrize("kind", ["biped", "quadruped", "hexapod", "spider"])
def test_hills(terrain, kind):
    hills = terrain("hills", 20, 0.05)
    w = walk(hills, kind, "--steps", 24, "--turn", 3)
    check_feet(w, kind, hills, 0.1)


def test_hills_sampled_as_coarsely_as_the_sole_is_wide(terrain):
    """One column of samples under the sole: its tilt across cannot be
    fitted, and must not be (a fit to that column once turned the sole 77
    degrees and the walk ended before its first step)."""
    hills = terrain("hills", 10, 0.1)
    w = walk(hills, "biped", "--steps", 8)
    assert w.steps_done == 8, w.warnings
    ground = wf.Ground.load(hills, cell=0.2)
    for s in w.steps:
        for point, normal in ((s.start, s.normal_start), (s.end, s.normal_end)):
            near = ground.near(np.asarray(point), 0.25)
            assert len(near), point
            mean = ground.normals[near].mean(axis=0)
            mean /= np.linalg.norm(mean)
            tilt = math.degrees(math.acos(min(1.0, float(np.dot(normal, mean)))))
            assert tilt <= 10, (s.foot, point, normal, tilt)


def test_the_step_width_holds_on_ground_sloping_along_and_across(terrain):
    """Hills slope along the walk and across it at once: the heading laid on
    the ground leans downhill, and feet aimed along it landed aside by a few
    centimetres a step, which the planted feet handed on as the track; the
    width swung from 0.09 to 0.33 m and turns of 3.6 degrees were capped.
    Aimed square to the body's side, the width stays near its rest 0.2 m."""
    hills = terrain("hills", 24, 0.04)
    w = walk(hills, "biped", "--steps", 30, "--turn", 3.6, "--at", "0,1,0")
    assert w.steps_done == 30, w.warnings
    assert not [x for x in w.warnings if "turned less than asked" in x], w.warnings
    widths = [width for _, _, width in wf.step_widths(w, rig("biped"))]
    assert max(widths) <= 0.28, widths


def test_the_ground_the_foot_stands_on_touches_the_sole_as_the_landing_judged(terrain, tmp_path):
    """A sole's plane rests on its highest support, and ground just too high
    to support it may lie up to the contact tolerance above it (a hollow's
    far side). The swing leaving that stance must take it as the landing
    did, not as the sole inside the ground: the MEL tutorial's character
    (a rig with no sole of its own, 0.91 m legs) warned twice that its
    swings came 0.9 and 1.2 cm inside their clearance at the lift."""
    hills = terrain("hills", 12, 0.05)
    hero = tmp_path / "hero.json"
    hero.write_text(json.dumps({
        "format": "footfall.rig", "version": 1, "name": "hips_ctrl",
        "body": {"name": "hero:hips_ctrl", "pivot": [0, 0, 0]},
        "forward": [1, 0, 0], "up": [0, 1, 0],
        "feet": [{"name": "hero:L_leg_ik", "rest": [0, -0.91, -0.1], "group": "L"},
                 {"name": "hero:R_leg_ik", "rest": [0, -0.91, 0.1], "group": "R"}],
        "gait": ["L", "R"], "step_length": 0.8, "step_height": 0.12, "body_mode": "upright"}))
    w = walk(hills, str(hero), "--steps", 12, "--turn", 10, "--at", "0,0.95,0",
             "--facing", "1,0,0")
    assert w.steps_done == 12, w.warnings
    assert not [x for x in w.warnings if "inside its clearance" in x], w.warnings


def test_the_walk_ends_at_the_edge_instead_of_stepping_in_place(terrain):
    """A sole laid back from the edge lands no nearer the ideal point than
    its foot stands: the walk ends there, as the thesis walk does."""
    plane = terrain("plane", 4, 0.05)
    code, out, err = run(["walk", "--terrain", plane, "--rig", "biped", "--steps", 10])
    assert code == 0, err
    w = Walk.from_json(out, "edge")
    assert 3 <= w.steps_done < 10, w.warnings
    assert "the terrain ends or drops away" in err, err
    for s in w.steps:
        travel = math.dist(s.start, s.end)
        assert travel >= 0.1, (s.foot, s.start, s.end)


@pytest.mark.parametrize("facing", ["0,0,1", "0,0,-1", "1,0,0"], ids=["up", "down", "across"])
def test_a_thirty_degree_ramp(terrain, facing):
    ramp = terrain("tilted", 10, 0.03, "ffb", "--normal", "0,0.866,-0.5")
    w = walk(ramp, "biped", "--steps", 8, "--facing", facing)
    check_feet(w, "biped", ramp, 0.06)


def test_the_spider_on_a_wall_and_round_a_sphere(terrain, pool):
    wall = terrain("wall", 6, 0.02)
    ball = terrain("sphere", 2, 0.02)
    walls, balls = pool.map(lambda a: walk(*a), [
        (wall, "spider", "--steps", 60, "--at", "0,0.06,-1"),
        (ball, "spider", "--steps", 60, "--at", "0,1.06,0")])
    check_feet(walls, "spider", wall, 0.04)
    check_feet(balls, "spider", ball, 0.04)
    # up the wall: the feet end well above the floor
    assert max(s.end[1] for s in walls.steps) > 0.3


def test_an_imported_mesh(tmp_path):
    mesh = REPO / "tests" / "data" / "meshes" / "hill_down.ply"
    terrain = tmp_path / "mesh.ffb"
    run_ok(["terrain", "import", mesh, "--separation", 0.02, "-o", terrain])
    info = json.loads(run_ok(["terrain", "info", terrain]))
    lo, hi = info["bounds"]["min"], info["bounds"]["max"]
    at = f"{(lo[0] + hi[0]) / 2},{hi[1] + 1},{lo[2] + 0.3}"
    w = walk(terrain, "biped", "--steps", 4, "--at", at, "--step-length", 0.5)
    check_feet(w, "biped", terrain, 0.04)


# ---------------------------------------------------------------------------
# The stance

def test_the_heel_rolls_off_the_ball_and_strikes_first(terrain):
    plane = terrain("plane", 8, 0.05)
    w = walk(plane, "biped", "--steps", 6)
    r = rig("biped")
    rf = wf.RigFrame(r)
    track = w.foot("L_foot")
    keys = wf.keys_of(track)
    for s in w.steps[1:]:
        if s.foot != "L_foot":
            continue
        # heel-off: from the last foot-flat key to the lift, the ball stays put
        holds = [h for h in wf.plants(w) if h[0] == "L_foot" and h[2] <= s.start_frame]
        hold = holds[-1]
        p0, m0 = wf.play(keys, hold[2])
        ball0 = p0 + (m0 @ rf.forward) * rf.ball
        p1, m1 = wf.play(keys, s.start_frame)
        ball1 = p1 + (m1 @ rf.forward) * rf.ball
        assert np.linalg.norm(ball1 - ball0) <= 0.001, (ball0, ball1)
        assert p1[1] - p0[1] >= 0.03, "the ankle key rose less than 3 cm before lift"
        # heel strike: the toe up at landing, the heel lowest
        p, m = wf.play(keys, s.end_frame)
        toe = p + (m @ rf.forward) * (rf.length - rf.heel)
        heel = p - (m @ rf.forward) * rf.heel
        assert toe[1] > heel[1] + 0.02


# ---------------------------------------------------------------------------
# Turns

@pytest.mark.parametrize("turn", [30, 60])
def test_turns_never_cross_the_feet(terrain, turn):
    plane = terrain("plane", 30, 0.05)
    w = walk(plane, "biped", "--steps", 24, "--turn", turn)
    widths = wf.step_widths(w, rig("biped"))
    assert min(width for _, _, width in widths) >= 0.5 * 0.2 - 1e-6, widths
    if turn == 60:
        assert any("turned less than asked" in x for x in w.warnings), w.warnings


def test_a_square_path_never_crosses_the_feet(terrain, tmp_path):
    plane = terrain("plane", 30, 0.05)
    path = tmp_path / "square.json"
    path.write_text(json.dumps({"waypoints": [[0, 0, 6], [6, 0, 6], [6, 0, 0], [0, 0, 0]]}))
    w = walk(plane, "biped", "--steps", 60, "--path", path)
    widths = wf.step_widths(w, rig("biped"))
    assert widths and min(width for _, _, width in widths) >= 0.5 * 0.2 - 1e-6


# ---------------------------------------------------------------------------
# Keys

def test_the_keys_play_the_engines_path_within_the_tolerance(terrain):
    hills = terrain("hills", 20, 0.05)
    args = ["--steps", 10, "--turn", 5, "--frames-per-step", 36]
    keyed = walk(hills, "biped", *args)
    path = walk(hills, "biped", *args, "--key-tolerance", 0)   # every frame a key
    assert sum(len(t.keys) for t in keyed.feet) < 0.9 * sum(len(t.keys) for t in path.feet)
    for a, b in zip(keyed.feet, path.feet):
        ka, kb = wf.keys_of(a), wf.keys_of(b)
        for f in np.arange(keyed.start_frame, keyed.end_frame + 1):
            for slerped in (False, True):
                pa, ma = wf.play(ka, f, slerped)
                pb, mb = wf.play(kb, f, slerped)
                assert np.linalg.norm(pa - pb) <= 0.002, (a.name, f)
                assert wf.angle_between(ma, mb) <= 0.5, (a.name, f)
    # a planted foot holds with identical keys
    assert wf.plants(keyed)


def test_the_walk_says_how_it_plays_back(terrain):
    plane = terrain("plane", 8, 0.05)
    text = run_ok(["walk", "--terrain", plane, "--rig", "biped", "--steps", 2])
    head = json.loads(text)
    assert head["style"] == "natural" and head["interpolation"] == "linear"
    assert head["key_tolerance"] == pytest.approx(0.001)
    thesis = json.loads(run_ok(["walk", "--terrain", plane, "--rig", "biped", "--steps", 2,
                                "--style", "thesis"]))
    assert "style" not in thesis and "interpolation" not in thesis
