"""The natural style's upper body: the nodes a rig declares (pelvis, chest,
head, shoulders, tail, arms, knee pole targets), keyed from the walk's
body and feet and locked to the gait (docs/how-walks-are-made.md, "The
upper body"). Measured from the walk JSON alone: the pelvis yaws with the
stride and the chest against it, the arms swing opposite their side's
legs, the head stays level facing the heading, the knee targets lie in
front of the knees; every template declares an upper body and walks it;
the thesis style keys none; the file round-trips through the C reader; bad
node fields are refused by name.
"""

import json
import math
import sys

import numpy as np
import pytest

from cli_helpers import REPO, run, run_ok

sys.path.insert(0, str(REPO / "tests" / "lib"))
import walkfigures  # noqa: E402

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


def rig_file(tmp_path, rig, name="rig.json"):
    path = tmp_path / name
    path.write_text(json.dumps(rig))
    return path


def walk(terrain, rig, *args):
    code, out, err = run(["walk", "--terrain", terrain, "--rig", rig, *args])
    assert code == 0, err
    return json.loads(out), out


def angles(track):
    return np.array([k["rot"] for k in track["keys"]]), np.array([k["frame"] for k in track["keys"]])


def played(track, frames):
    keys = (np.array([k["frame"] for k in track["keys"]], dtype=float),
            np.array([k["pos"] for k in track["keys"]], dtype=float),
            np.array([k["rot"] for k in track["keys"]], dtype=float))
    out = [walkfigures.play(keys, f) for f in frames]
    return np.array([p for p, _ in out]), [m for _, m in out]


@pytest.fixture(scope="module")
def floor(terrain):
    return terrain("plane", 14, 0.05)


def test_the_nodes_a_rig_declares_are_keyed_in_its_order(floor, tmp_path):
    w, text = walk(floor, rig_file(tmp_path, HERO), "--steps", 8)
    nodes = [(n["name"], n["role"], n.get("side"), n.get("foot")) for n in w["nodes"]]
    assert nodes == [("pelvis", "pelvis", None, None), ("chest", "chest", None, None),
                     ("head", "head", None, None), ("L_arm", "arm", "left", None),
                     ("R_arm", "arm", "right", None), ("L_pole", "knee", None, "L_ik"),
                     ("R_pole", "knee", None, "R_ik")]
    for n in w["nodes"]:  # every track spans the walk
        assert n["keys"][0]["frame"] == w["start_frame"] and n["keys"][-1]["frame"] == w["end_frame"]
    # the C reader takes it back to the byte
    path = tmp_path / "w.json"
    path.write_text(text)
    assert run_ok(["export", path, "--format", "json"]) == text
    # the thesis style keys no node: its walks are as they were
    thesis, _ = walk(floor, rig_file(tmp_path, HERO), "--steps", 8, "--style", "thesis")
    assert "nodes" not in thesis


def test_pelvis_chest_arms_follow_the_gait(floor, tmp_path):
    w, _ = walk(floor, rig_file(tmp_path, HERO), "--steps", 10, "--key-tolerance", 0)
    frames = np.arange(w["start_frame"], w["end_frame"] + 1, dtype=float)
    tracks = {n["name"]: n for n in w["nodes"]}
    feet = {f["name"]: f for f in w["feet"]}
    left, _ = played(feet["L_ik"], frames)
    right, _ = played(feet["R_ik"], frames)
    stride = left[:, 2] - right[:, 2]  # the walk runs along +Z: the left foot ahead > 0
    yaw = lambda name: np.array([math.degrees(math.atan2(m[0, 2], m[2, 2]))  # noqa: E731
                                 for m in played(tracks[name], frames)[1]])
    pitch = lambda name: np.array([math.degrees(math.atan2(-m[1, 2], m[2, 2]))  # noqa: E731
                                   for m in played(tracks[name], frames)[1]])
    pelvis, chest = yaw("pelvis"), yaw("chest")
    # the leading leg's hip comes forward: the pelvis turns away from the leading side
    assert np.corrcoef(pelvis, stride)[0, 1] < -0.8
    assert 2 <= np.abs(pelvis).max() <= 5, np.abs(pelvis).max()
    assert np.corrcoef(chest, pelvis)[0, 1] < -0.8  # the chest counter-rotates
    # an arm swings opposite its side's leg: a turn about the side axis that
    # pitches its forward axis down carries a hanging arm back, so the left
    # arm's pitch follows the left foot's lead (back as the left leg goes forward)
    left_arm, right_arm = pitch("L_arm"), pitch("R_arm")
    assert np.corrcoef(left_arm, stride)[0, 1] > 0.8, "the left arm swings opposite the left leg"
    assert np.corrcoef(right_arm, stride)[0, 1] < -0.8
    assert 10 <= np.abs(left_arm).max() <= 25
    # and everything is still when the walk is: the first and last frames
    assert abs(pelvis[0]) < 0.5 and abs(left_arm[0]) < 0.5 and abs(left_arm[-1]) < 0.5


def test_the_head_is_steady_and_the_knees_point_ahead(floor, tmp_path):
    w, _ = walk(floor, rig_file(tmp_path, HERO), "--steps", 8, "--turn", 5)
    tracks = {n["name"]: n for n in w["nodes"]}
    frames = np.arange(w["start_frame"], w["end_frame"] + 1, dtype=float)
    _, heads = played(tracks["head"], frames)
    _, bodies = played(w["body"], frames)
    for head, body in zip(heads, bodies):
        assert head[:, 1] @ [0, 1, 0] > math.cos(math.radians(0.5))  # upright
        forward = body[:, 2] - (body[:, 2] @ [0, 1, 0]) * np.array([0, 1, 0])
        forward /= np.linalg.norm(forward)
        assert head[:, 2] @ forward > math.cos(math.radians(1))  # facing the heading
    # a knee's target: half a leg (1 m) in front of its hip-to-foot midpoint
    pole, _ = played(tracks["L_pole"], frames)
    foot, _ = played({"keys": w["feet"][0]["keys"]}, frames)
    body, rots = played(w["body"], frames)
    for k in range(0, len(frames), 7):
        hip = body[k] + rots[k] @ np.array([0.1, 0, 0])  # the default hip: rest raised, 1 m
        ahead = pole[k] - (hip + foot[k]) / 2
        assert np.linalg.norm(ahead) == pytest.approx(0.5, abs=1e-3)
        assert ahead @ rots[k][:, 2] == pytest.approx(0.5, abs=1e-3)


def test_a_quadrupeds_shoulders_tail_and_knees(terrain, tmp_path):
    hills = terrain("hills", 8, 0.03)
    w, _ = walk(hills, rig_file(tmp_path, DOG), "--steps", 12)
    roles = [n["role"] for n in w["nodes"]]
    assert roles == ["pelvis", "head", "shoulders", "tail", "knee", "knee", "knee", "knee"]
    tracks = {n["name"]: n for n in w["nodes"]}
    frames = np.arange(w["start_frame"], w["end_frame"] + 1, dtype=float)
    body, rots = played(w["body"], frames)
    fore, _ = played(tracks["LF_pole"], frames)
    hind, _ = played(tracks["LH_pole"], frames)
    # a fore leg's target behind its knee (an elbow), a hind leg's in front
    fore_foot, _ = played(next(f for f in w["feet"] if f["name"] == "LF"), frames)
    hind_foot, _ = played(next(f for f in w["feet"] if f["name"] == "LH"), frames)
    for k in range(0, len(frames), 9):
        hip_f = body[k] + rots[k] @ np.array([0.15, 0, 0.4])
        hip_h = body[k] + rots[k] @ np.array([0.15, 0, -0.4])
        assert (fore[k] - (hip_f + fore_foot[k]) / 2) @ rots[k][:, 2] < -0.2
        assert (hind[k] - (hip_h + hind_foot[k]) / 2) @ rots[k][:, 2] > 0.2
    # the head in front of the shoulders, the tail behind the hips
    head, _ = played(tracks["dog_head"], frames)
    tail, _ = played(tracks["dog_tail"], frames)
    assert all((head[k] - body[k]) @ rots[k][:, 2] > 0.4 for k in range(len(frames)))
    assert all((tail[k] - body[k]) @ rots[k][:, 2] < -0.4 for k in range(len(frames)))


# Each template's upper body (docs/rig-format.md, "The templates"): the body's
# name and the role's suffix, a knee pole target per foot after its foot
TEMPLATE_UPPER = {
    "biped": [("pelvis", "_ffPelvis"), ("chest", "_ffChest"), ("head", "_ffHead"),
              ("arm", "_ffL_arm"), ("arm", "_ffR_arm")],
    "quadruped": [("pelvis", "_ffPelvis"), ("head", "_ffHead"), ("shoulders", "_ffShoulders"),
                  ("tail", "_ffTail")],
    "hexapod": [("head", "_ffHead")],
    "spider": [("head", "_ffHead")],
}


@pytest.mark.parametrize("kind", sorted(TEMPLATE_UPPER))
def test_a_template_walk_keys_every_node_it_declares(terrain, tmp_path, kind):
    """A template walks (natural, the default) with a track for each node
    the template declares, in its order, each spanning the walk; the rest
    of the walk is the walk of the template without them. With --style
    thesis it keys none: no "nodes" key, the bytes of the template without
    them."""
    small = kind in ("hexapod", "spider")
    ground = terrain("plane", 6, 0.02) if small else terrain("hills", 12, 0.05)
    rig = json.loads(run_ok(["rig", "template", kind]))
    body = rig["body"]["name"]
    declared = [(body + suffix, role) for role, suffix in TEMPLATE_UPPER[kind]]
    declared += [(foot["name"] + "_ffPole", "knee") for foot in rig["feet"]]
    assert [foot["knee"]["name"] for foot in rig["feet"]] == [n for n, r in declared
                                                                 if r == "knee"]
    w, _ = walk(ground, kind, "--steps", 6)
    assert w["steps_done"] == 6, w["warnings"]
    assert [(n["name"], n["role"]) for n in w["nodes"]] == declared
    assert [n["foot"] for n in w["nodes"] if n["role"] == "knee"] == \
        [f["name"] for f in w["feet"]]
    for n in w["nodes"]:
        assert len(n["keys"]) >= 2, n["name"]
        assert n["keys"][0]["frame"] == w["start_frame"] and n["keys"][-1]["frame"] == w["end_frame"]
    bare = json.loads(json.dumps(rig))
    for role in ("pelvis", "chest", "head", "shoulders", "tail", "arms"):
        bare.pop(role, None)
    for foot in bare["feet"]:
        del foot["knee"]
    bare_path = rig_file(tmp_path, bare)
    without, _ = walk(ground, bare_path, "--steps", 6)
    assert "nodes" not in without and dict(w, nodes=None) == dict(without, nodes=None)
    thesis, text = walk(ground, kind, "--steps", 6, "--style", "thesis")
    assert "nodes" not in thesis and '"nodes"' not in text
    assert list(thesis)[list(thesis).index("body") + 1] == "warnings"
    assert text == walk(ground, bare_path, "--steps", 6, "--style", "thesis")[1]


@pytest.mark.parametrize("change, message", [
    (lambda r: r["arms"][0].update(side="up"), 'arms[0].side: expected "left" or "right"'),
    (lambda r: r["arms"][0].update(name="L_ik"),
     "arms[0].name: 'L_ik' already names a foot, the body or a node"),
    (lambda r: r["pelvis"].update(name="9x"), "pelvis.name: '9x' is not a valid name"),
    (lambda r: r["head"].update(size=3), "head: 'size' is not a rig field"),
    (lambda r: r["feet"][0]["knee"].update(rest=[0, 0, 0]),
     "feet[0].knee: 'rest' is not a rig field"),
    (lambda r: r.update(chest="chest"), "chest: expected an object with a name"),
    (lambda r: r.update(arms=[{"name": f"a{i}", "side": "left"} for i in range(9)]),
     "arms: 9 arms, more than the limit of 8"),
])
def test_bad_node_fields_are_named(floor, tmp_path, change, message):
    rig = json.loads(json.dumps(HERO))
    change(rig)
    code, _, err = run(["walk", "--terrain", floor, "--rig", rig_file(tmp_path, rig)])
    assert code != 0 and message in err, err


@pytest.mark.parametrize("change, message", [
    (lambda n: n[0].update(role="neck"), "nodes[0].role: expected pelvis, chest, head"),
    (lambda n: n.reverse(), "out of order"),
    (lambda n: n[3].update(side="middle"), 'nodes[3].side: expected "left" or "right"'),
    (lambda n: n[5].update(foot="nobody"), "nodes[5].foot: expected the name of one of the feet"),
    (lambda n: n[1].update(name="hips"), "nodes[1].name: 'hips' already names a foot"),
    (lambda n: n[0]["keys"][1].update(frame=-1e9), "nodes[0].keys[1].frame"),
])
def test_a_walks_bad_nodes_are_named_by_its_reader(floor, tmp_path, change, message):
    w, _ = walk(floor, rig_file(tmp_path, HERO), "--steps", 3)
    change(w["nodes"])
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(w))
    code, _, err = run(["export", path, "--format", "json"])
    assert code != 0 and message in err, err
