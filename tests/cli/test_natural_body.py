"""The natural style's body, measured as a character TD measures it
(tests/lib/bodyfigures.py, from the walk JSON and the rig alone): every
standing leg within its reach, the body's height accelerating within the
documented bound, a biped's bob and sway on a level floor, a multiped's
centre of mass over its standing feet. For the four templates on a level
floor, hills, a 30 degree ramp (up, down, across) and stairs; the thesis
style's body untouched.

The bounds (docs/how-walks-are-made.md, "The body that walks"):
- a standing leg's hip-to-foot distance at most reach.max x leg_length in
  every frame (terrain sampled finely enough for the rig's steps: on
  coarser samples the landings are rounded and a spider's legs can be
  asked for more than they have; the walk warns);
- the body's vertical acceleration at most FF__BODY_ACCELERATION (4 m/s^2)
  x the mean leg length;
- a biped on a level floor stands on both feet 20% of the time (its duty
  factor 0.6), sways 2 to 4 cm and bobs 3 to 5 cm;
- every template sets off from rest and comes back to it, its speed
  changing by at most 0.05 m/s a frame at both ends;
- a multiped's centre of mass over its standing feet in 95% of frames on
  floors and hills, 90% on a 30 degree ramp.
"""

import json
import sys

import pytest

from cli_helpers import REPO, run, run_ok

sys.path.insert(0, str(REPO / "tests" / "lib"))
sys.path.insert(0, str(REPO / "clients" / "python"))
import bodyfigures  # noqa: E402
from footfall import Walk  # noqa: E402

ACCELERATION = 4.0  # FF__BODY_ACCELERATION, per metre of leg
TEMPLATES = ("biped", "quadruped", "hexapod", "spider")
RIGS = {}


def rig(kind):
    if kind not in RIGS:
        RIGS[kind] = json.loads(run_ok(["rig", "template", kind]))
    return RIGS[kind]


def mean_leg(kind):
    feet = rig(kind)["feet"]
    return sum(f["leg_length"] for f in feet) / len(feet)


def walk(terrain, kind, *args):
    code, out, err = run(["walk", "--terrain", terrain, "--rig", kind, *args])
    assert code == 0, err
    return Walk.from_json(out, "walk")


def check_body(w, kind, least=None, **options):
    f = bodyfigures.figures(w, rig(kind), **options)
    reach = rig(kind)["reach"]["max"]
    assert f["reach_over"] == 0, (
        f"{f['reach_over']:.1%} of standing legs beyond {reach}: the longest {f['reach_max']:.4f}")
    assert f["reach_max"] <= reach + 1e-4, f
    # and none bent below reach.min (`least`: where the walk warns that it could not)
    if least is None:
        least = rig(kind)["reach"]["min"]
        assert not any("below reach.min" in x for x in w.warnings), w.warnings
    assert f["reach_min"] >= least - 1e-4, f"a standing leg at {f['reach_min']:.4f} of its length"
    bound = ACCELERATION * mean_leg(kind)
    assert f["acceleration"] <= bound, f"vertical acceleration {f['acceleration']:.2f} > {bound}"
    return f


def separation(kind):
    # fine enough for the rig's shortest step (docs/rig-format.md, "Terrain resolution")
    return {"biped": 0.05, "quadruped": 0.03, "hexapod": 0.01, "spider": 0.01}[kind]


def size(kind):
    return {"biped": 12, "quadruped": 8, "hexapod": 4, "spider": 4}[kind]


@pytest.mark.parametrize("kind", TEMPLATES)
def test_level_floor(terrain, kind):
    floor = terrain("plane", size(kind), separation(kind))
    w = walk(floor, kind, "--steps", 12, "--at", f"0,{rig(kind)['body']['pivot'][1]},"
             f"{-size(kind) / 4}")
    f = check_body(w, kind)
    if kind == "biped":
        assert 0.03 <= f["bob"] <= 0.05, f"bob {f['bob']:.3f}"
        assert 0.02 <= f["sway"] <= 0.04, f"sway {f['sway']:.3f}"
        # duty factor 0.6: both feet down a tenth of the cycle either side of
        # each swing, 20% of the time (the first lift comes early: 19%)
        assert abs(f["double_support"] - 0.2) <= 0.02, f["double_support"]
    else:
        assert f["support"] >= 0.95, f"centre of mass over the feet in {f['support']:.0%}"


@pytest.mark.parametrize("kind", TEMPLATES)
def test_hills(terrain, kind):
    hills = terrain("hills", size(kind), separation(kind))
    w = walk(hills, kind, "--steps", 12)
    if kind == "spider":
        # The documented limitation: a spider's 12 cm legs over hills whose
        # bumps are of their size bend below reach.min in 6 frames (to 0.577),
        # where straightening them would take more than the acceleration bound
        # allows between its neighbours' lower limits; the walk says so.
        assert any("below reach.min" in x for x in w.warnings), w.warnings
        f = check_body(w, kind, least=0.57)
    else:
        f = check_body(w, kind)
    if kind != "biped":
        assert f["support"] >= 0.95, f"centre of mass over the feet in {f['support']:.0%}"


@pytest.mark.parametrize("facing", ["0,0,1", "0,0,-1", "1,0,0"])
@pytest.mark.parametrize("kind", ["biped", "quadruped"])
def test_a_thirty_degree_ramp(terrain, kind, facing):
    ramp = terrain("tilted", 10, 0.03, "ffb", "--normal", "0,0.866,-0.5")
    w = walk(ramp, kind, "--steps", 8, "--facing", facing)
    f = check_body(w, kind)
    if kind == "quadruped":
        assert f["support"] >= 0.90, f"centre of mass over the feet in {f['support']:.0%}"


def test_stairs(terrain):
    stairs = terrain("stairs", 6, 0.02, "ffb", "--height", 0.15, "--tread", 0.3)
    w = walk(stairs, "biped", "--steps", 8, "--at", "0,1,-1.2")
    check_body(w, "biped")


def test_the_body_is_keyed_between_the_steps(terrain):
    """The natural body moves at every frame (bob, sway, a smooth path);
    the thesis body keeps its key a step, to the byte as before."""
    floor = terrain("plane", 12, 0.05)
    natural = walk(floor, "biped", "--steps", 6)
    thesis = walk(floor, "biped", "--steps", 6, "--style", "thesis")
    assert len(thesis.body.keys) == thesis.steps_done + 1
    assert len(natural.body.keys) > 3 * (natural.steps_done + 1)
    heights = [k.pos[1] for k in natural.body.keys]
    assert max(heights) - min(heights) > 0.01  # it bobs
    assert max(heights) <= rig("biped")["body"]["pivot"][1]  # never above its rest height


def test_a_short_leg_is_warned_of(terrain, tmp_path):
    """A rig whose legs cannot reach the ground they stand on: the body is
    held as low as it goes and the walk says so."""
    r = dict(rig("biped"))
    r["feet"] = [dict(f, leg_length=0.05) for f in r["feet"]]
    r["bob"] = r["sway"] = 0
    path = tmp_path / "short.json"
    path.write_text(json.dumps(r))
    floor = terrain("plane", 12, 0.05)
    w = walk(floor, str(path), "--steps", 2)
    assert any("could not keep within its reach" in x for x in w.warnings), w.warnings


def test_the_biped_closes_its_feet_and_comes_to_rest(terrain):
    """The last step brings the feet side by side (within 5 cm along the
    walk), and the body slows to rest over them: its last frames' speed
    falls by at most 0.05 m/s a frame, to nothing, over the feet's centroid."""
    import numpy as np
    import walkfigures
    floor = terrain("plane", 12, 0.05)
    w = walk(floor, "biped", "--steps", 10, "--key-tolerance", 0)
    last = {s.foot: s for s in w.steps[-2:]}
    left, right = np.array(last["L_foot"].end), np.array(last["R_foot"].end)
    assert abs(left[2] - right[2]) <= 0.05, (left, right)
    body = walkfigures.keys_of(w.body)
    landed = max(s.end_frame for s in w.steps)
    frames = np.arange(int(landed), int(w.end_frame) + 1, dtype=float)
    pos = np.array([walkfigures.play(body, f)[0] for f in frames])
    velocity = np.diff(pos, axis=0) * w.fps
    change = np.linalg.norm(np.diff(velocity, axis=0), axis=1)
    assert change.max() <= 0.05, change.max()
    assert np.linalg.norm(velocity[-1]) <= 0.05, velocity[-1]
    centre = (left + right) / 2
    assert abs(pos[-1][0] - centre[0]) <= 0.01 and abs(pos[-1][2] - centre[2]) <= 0.01, \
        (pos[-1], centre)


def test_the_biped_sets_off_from_rest(terrain):
    """Before the first lift the feet stand while the body sets off: on the
    first frame it is over them and still, and its speed grows by at most
    0.05 m/s a frame until the first foot has landed."""
    import numpy as np
    import walkfigures
    floor = terrain("plane", 12, 0.05)
    w = walk(floor, "biped", "--steps", 6, "--key-tolerance", 0)
    first = w.steps[0]
    assert first.start_frame > w.start_frame + 12  # a lead-in of 15 frames, then 0.1 of a step
    body = walkfigures.keys_of(w.body)
    frames = np.arange(w.start_frame, first.end_frame + 1, dtype=float)
    pos = np.array([walkfigures.play(body, f)[0] for f in frames])
    velocity = np.diff(pos, axis=0) * w.fps
    assert np.linalg.norm(velocity[0]) <= 0.05, velocity[0]
    change = np.linalg.norm(np.diff(velocity, axis=0), axis=1)
    assert change.max() <= 0.05, change.max()
    feet = [walkfigures.play(walkfigures.keys_of(t), w.start_frame)[0] for t in w.feet]
    centre = sum(feet) / len(feet)
    assert abs(pos[0][0] - centre[0]) <= 0.01 and abs(pos[0][2] - centre[2]) <= 0.01, \
        (pos[0], centre)


@pytest.mark.parametrize("kind", ["quadruped", "hexapod", "spider"])
def test_a_multiped_sets_off_and_comes_to_rest(terrain, kind):
    """A multiped's feet stand while its body sets off from rest over them,
    and after its last step the body eases to rest over its feet: at both
    ends its speed changes by at most 0.05 m/s a frame, and it starts and
    ends still (within 0.05 m/s)."""
    import numpy as np
    import walkfigures
    floor = terrain("plane", size(kind), separation(kind))
    w = walk(floor, kind, "--steps", 4 * len(rig(kind)["gait"]), "--key-tolerance", 0,
             "--at", f"0,{rig(kind)['body']['pivot'][1]},{-size(kind) / 4}")
    assert w.steps_done == 4 * len(rig(kind)["gait"])
    first = min(s.start_frame for s in w.steps)
    assert first > w.start_frame + 12, first  # the lead-in: 15 frames
    body = walkfigures.keys_of(w.body)
    frames = np.arange(w.start_frame, w.end_frame + 1, dtype=float)
    pos = np.array([walkfigures.play(body, f)[0] for f in frames])
    velocity = np.diff(pos, axis=0) * w.fps
    change = np.linalg.norm(np.diff(velocity, axis=0), axis=1)
    ends = np.concatenate([change[:24], change[-24:]])
    assert ends.max() <= 0.05, ends.max()
    assert np.linalg.norm(velocity[0]) <= 0.05, velocity[0]
    assert np.linalg.norm(velocity[-1]) <= 0.05, velocity[-1]
    feet = [walkfigures.play(walkfigures.keys_of(t), w.start_frame)[0] for t in w.feet]
    centre = sum(feet) / len(feet)
    assert abs(pos[0][0] - centre[0]) <= 0.01 and abs(pos[0][2] - centre[2]) <= 0.01, \
        (pos[0], centre)


@pytest.mark.parametrize("kind", ["quadruped", "hexapod", "spider"])
def test_a_multiped_closes_its_feet(terrain, kind):
    """A multiped's last steps bring each group level with the group ahead:
    every foot ends in its rest place about one centre (within the
    terrain's sample spacing, to which landings are rounded, along the walk
    and across it), the closing strides falling by a group's share of a
    stride each."""
    import numpy as np
    floor = terrain("plane", size(kind), separation(kind))
    groups = len(rig(kind)["gait"])
    steps = 4 * groups
    w = walk(floor, kind, "--steps", steps,
             "--at", f"0,{rig(kind)['body']['pivot'][1]},{-size(kind) / 4}")
    assert w.steps_done == steps
    rest = {f["name"]: np.array(f["rest"]) for f in rig(kind)["feet"]}
    last = {}
    for s in w.steps:
        last[s.foot] = np.array(s.end)
    offsets = np.array([last[name] - rest[name] for name in rest])
    spacing = separation(kind) + 1e-3
    assert np.ptp(offsets[:, 0]) <= spacing and np.ptp(offsets[:, 2]) <= spacing, offsets
    length = rig(kind)["step_length"]
    starts = sorted({s.start_frame for s in w.steps})
    for k, frame in enumerate(starts[-(groups - 1):]):
        strides = [np.linalg.norm(np.array(s.end) - np.array(s.start))
                   for s in w.steps if s.start_frame == frame]
        want = length * (groups - 1 - k) / groups
        assert all(abs(x - want) <= max(0.1 * length, spacing) for x in strides), (k, strides, want)


@pytest.mark.parametrize("facing, sign", [("0,0,1", 1), ("0,0,-1", -1), ("1,0,0", 0)])
def test_an_upright_body_leans_into_a_climb(terrain, facing, sign):
    """Up a 30 degree ramp the biped's body leans forward (a third of the
    slope, at most 8 degrees), down it back, across it not at all; the lean
    changes by at most 0.5 degrees a frame."""
    import numpy as np
    import walkfigures
    ramp = terrain("tilted", 10, 0.03, "ffb", "--normal", "0,0.866,-0.5")
    w = walk(ramp, "biped", "--steps", 8, "--facing", facing, "--key-tolerance", 0)
    body = walkfigures.keys_of(w.body)
    frames = np.arange(w.start_frame, w.end_frame + 1, dtype=float)
    # the forward axis's angle below level: positive leans forward
    lean = np.array([np.degrees(np.arcsin(-(walkfigures.play(body, f)[1] @ [0, 0, 1])[1]))
                     for f in frames])
    middle = lean[len(lean) // 3: 2 * len(lean) // 3]
    if sign:
        assert np.all(sign * middle > 5) and np.all(np.abs(middle) <= 8 + 1e-3), middle
    else:
        assert np.all(np.abs(middle) < 0.5), middle
    assert np.abs(np.diff(lean)).max() <= 0.5 + 1e-3


def test_an_upright_body_banks_into_a_turn(terrain):
    """Turning, the biped's body tilts towards the turn's inside, as its
    speed and the turn ask (atan (v w / g): about 2 degrees at 10 degrees a
    step and 1.2 m/s), no more than 8 degrees, changing gently."""
    import numpy as np
    import walkfigures
    floor = terrain("plane", 14, 0.05)
    for turn in (10, -10):
        w = walk(floor, "biped", "--steps", 10, "--turn", turn, "--key-tolerance", 0)
        body = walkfigures.keys_of(w.body)
        frames = np.arange(w.start_frame, w.end_frame + 1, dtype=float)
        tilt = []
        for f in frames:
            m = walkfigures.play(body, f)[1]
            up, forward = m @ [0, 1, 0], m @ [0, 0, 1]
            left = np.cross([0, 1, 0], forward)
            left /= np.linalg.norm(left)
            tilt.append(np.degrees(np.arcsin(up @ left)))  # + leaning to the body's left
        tilt = np.array(tilt)
        middle = tilt[len(tilt) // 3: 2 * len(tilt) // 3]
        # a positive --turn turns about the body's up towards its left
        assert np.all(np.sign(turn) * middle > 0.5), middle
        assert np.abs(tilt).max() <= 8 + 1e-3 and np.abs(np.diff(tilt)).max() <= 0.5 + 1e-3


def test_a_spider_round_a_ball(terrain):
    """Round a 2 m ball the spider's standing legs keep their reach (its
    acceleration and balance are judged along gravity, which a ball turns
    about: the floor and slope tests hold them)."""
    ball = terrain("sphere", 2, 0.02)
    w = walk(ball, "spider", "--steps", 60, "--at", "0,1.06,0")
    f = bodyfigures.figures(w, rig("spider"))
    assert f["reach_over"] == 0 and f["reach_max"] <= rig("spider")["reach"]["max"] + 1e-4, f


@pytest.mark.parametrize("kind, steps", [("biped", 8), ("quadruped", 12)])
def test_an_imported_mesh(tmp_path, kind, steps):
    """Down an imported hill (tests/data/meshes/hill_down.ply): reach,
    acceleration and, for the quadruped, balance as on generated ground."""
    mesh = REPO / "tests" / "data" / "meshes" / "hill_down.ply"
    terrain = tmp_path / "mesh.ffb"
    run_ok(["terrain", "import", mesh, "--separation", 0.02, "-o", terrain])
    options = ["--step-length", 0.5] if kind == "biped" else []
    w = walk(terrain, kind, "--steps", steps, "--at", "0,3,-3.5", *options)
    f = check_body(w, kind)
    if kind == "quadruped":
        assert f["support"] >= 0.95, f"centre of mass over the feet in {f['support']:.0%}"
