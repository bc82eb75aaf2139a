"""The upper body's rig fields (engine/ff_rig.c since e1579b6): pelvis,
chest, head, shoulders, tail (each {"name", "rest"}), arms (with a side)
and each foot's knee pole target ({"name"}). footfall.Rig parses, defaults,
checks, rounds and writes them as the engine does: a rig file with nodes
reads to the engine's bytes (conftest's engine_rig: ff_rig_load then
ff_rig_write_json), its defaults for each role are the engine's, and a bad
node field is refused in the engine's words, naming the field."""

import json
import random

import pytest

from conftest import footfall
from footfall import FootfallError, Rig, RigBody, RigFoot, RigNode
from footfall.number import f32
from footfall.rig import DeclaredNode, NODE_ROLES

from test_rig_body_fields import through_both

KINDS = ["biped", "quadruped", "hexapod", "spider"]
SINGLE = ("pelvis", "chest", "head", "shoulders", "tail")


def template(kind):
    return json.loads(footfall(["rig", "template", kind]).stdout)


def with_nodes(rig, generator, rests=0.5):
    """The rig's JSON with a random upper body: any of the single roles, 0
    to 8 arms, a knee for some feet; each rest given or left out."""
    rig = json.loads(json.dumps(rig))

    def rest():
        return [round(generator.uniform(-1, 2), 4) for _ in range(3)]
    for role in SINGLE:
        if generator.random() < 0.6:
            rig[role] = {"name": f"{role}_n"}
            if generator.random() < rests:
                rig[role]["rest"] = rest()
    if generator.random() < 0.7:
        rig["arms"] = []
        for i in range(generator.randint(0, 8)):
            arm = {"name": f"arm{i}", "side": generator.choice(["left", "right"])}
            if generator.random() < rests:
                arm["rest"] = rest()
            rig["arms"].append(arm)
    for i, foot in enumerate(rig["feet"]):
        if generator.random() < 0.5:
            foot["knee"] = {"name": f"knee{i}"}
    return rig


def test_rig_files_with_nodes_read_as_the_engine_reads_them(engine_rig, tmp_path):
    """Every template with random nodes (rests given and left to the
    engine's defaults), tilted ups and forwards, bodies off the hips'
    middle, and feet all behind the pivot (shoulders with no fore hips):
    the same bytes from both, which read back to themselves."""
    generator = random.Random(14)
    rigs = []
    for i in range(240):
        base = template(KINDS[i % 4])
        if i % 3 == 1:
            base.update(up=[generator.uniform(-0.3, 0.3), 1, generator.uniform(-0.3, 0.3)],
                        forward=[generator.uniform(-1, 1), 0.2, 1])
        if i % 5 == 2:
            base["body"]["pivot"][0] += 0.05
            base["body"]["pivot"][2] += 0.3  # every hip behind it
            for foot in base["feet"]:
                foot.pop("hip"), foot.pop("leg_length")
        rigs.append(with_nodes(base, generator, rests=0.3 if i % 2 else 0))
    results = through_both(engine_rig, tmp_path, rigs)
    declared = 0
    for rig, (engine_text, ours) in zip(rigs, results):
        assert not engine_text.startswith("refused"), (rig, engine_text)
        assert ours == engine_text, rig
        again = Rig.from_json(ours)
        assert again.to_json().rstrip("\n") == ours and again == Rig.from_json(json.dumps(rig))
        declared += len(again.nodes())
    assert declared > 1000
    written = [ours + "\n" for _, ours in results]
    for text, (engine_text, ours) in zip(written, through_both(engine_rig, tmp_path, written)):
        assert ours == engine_text == text.rstrip("\n")


def test_the_specs_layout_and_defaults():
    """The biped template with a pelvis, chest, head, two arms and a knee,
    every rest left out: the rig-format's example, to the byte."""
    rig = Rig.template("biped")
    feet = [RigFoot(f.name, f.rest, f.group, f.hip, f.leg_length) for f in rig.feet]
    feet[0].knee = RigNode("L_pole")
    made = Rig(name="biped", body=rig.body, feet=feet, step_length=rig.step_length,
               step_height=rig.step_height, foot_radius=rig.foot_radius, sole=rig.sole,
               bob=rig.bob, sway=rig.sway, duty_factor=rig.duty_factor,
               pelvis=RigNode("pelvis"), chest={"name": "chest"}, head=RigNode("head"),
               arms=[RigNode("L_arm", side="left"), {"name": "R_arm", "side": "right"}])
    text = made.to_json()
    assert ', "leg_length": 1, "knee": {"name": "L_pole"}},\n' in text
    assert text.endswith(
        '  "duty_factor": 0.6,\n'
        '  "pelvis": {"name": "pelvis", "rest": [0, 1, 0]},\n'
        '  "chest": {"name": "chest", "rest": [0, 1.35, 0]},\n'
        '  "head": {"name": "head", "rest": [0, 1.7, 0]},\n'
        '  "arms": [\n'
        '    {"name": "L_arm", "side": "left", "rest": [0.18, 1.45, 0]},\n'
        '    {"name": "R_arm", "side": "right", "rest": [-0.18, 1.45, 0]}\n'
        '  ]\n}\n')
    assert made.pelvis == RigNode("pelvis", (0.0, 1.0, 0.0))
    assert made.arms[1] == RigNode("R_arm", (f32(-0.18), f32(1.45), 0.0), "right")
    assert made.feet[0].knee == RigNode("L_pole") and made.feet[1].knee is None
    assert made.nodes() == [
        DeclaredNode("pelvis", "pelvis", rest=(0.0, 1.0, 0.0)),
        DeclaredNode("chest", "chest", rest=(0.0, f32(1.35), 0.0)),
        DeclaredNode("head", "head", rest=(0.0, f32(1.7), 0.0)),
        DeclaredNode("L_arm", "arm", "left", rest=(f32(0.18), f32(1.45), 0.0)),
        DeclaredNode("R_arm", "arm", "right", rest=(f32(-0.18), f32(1.45), 0.0)),
        DeclaredNode("L_pole", "knee", foot="L_foot")]
    assert [n.role for n in made.nodes()] == ["pelvis", "chest", "head", "arm", "arm", "knee"]
    assert Rig.from_json(text) == made and Rig.from_json(text).to_json() == text
    # without nodes, nothing is written and nothing is listed
    plain = Rig(name="biped", body=rig.body, feet=[RigFoot(f.name, f.rest, f.group)
                                                    for f in rig.feet],
                step_length=rig.step_length)
    assert plain.nodes() == [] and plain.arms == [] and plain.pelvis is None
    assert '"arms"' not in plain.to_json() and '"knee"' not in plain.to_json()
    assert '"pelvis"' not in plain.to_json()


# Each template's upper body (ff_rig.c's s_template_nodes): named as the MEL
# tool's Character Setup names its locators for a body and feet of the
# template's names, the body's name then "_ffPelvis", ...; a foot's name
# then "_ffPole"
TEMPLATE_NODES = {
    "biped": [("pelvis", "_ffPelvis"), ("chest", "_ffChest"), ("head", "_ffHead"),
              ("arm", "_ffL_arm", "left"), ("arm", "_ffR_arm", "right")],
    "quadruped": [("pelvis", "_ffPelvis"), ("head", "_ffHead"),
                  ("shoulders", "_ffShoulders"), ("tail", "_ffTail")],
    "hexapod": [("head", "_ffHead")],
    "spider": [("head", "_ffHead")],
}


@pytest.mark.parametrize("kind", KINDS)
def test_every_template_declares_its_upper_body(kind):
    """The template's nodes, in the engine's order, a knee pole target for
    every foot; their rests the engine's defaults but the quadruped's pelvis,
    at its hind hips (its pivot is the middle of its back), at every scale;
    the bytes the command writes."""
    for scale in (1.0, 0.5, 3.7):
        rig = Rig.template(kind, scale)
        body = f"{kind}_body"
        want = [DeclaredNode(body + suffix, role, *side) for role, suffix, *side in
                TEMPLATE_NODES[kind]]
        want += [DeclaredNode(f.name + "_ffPole", "knee", foot=f.name) for f in rig.feet]
        assert [n._replace(rest=None) for n in rig.nodes()] == want
        assert all(n.rest is not None for n in rig.nodes() if n.role != "knee")
        text = footfall(["rig", "template", kind, "--scale", repr(scale)]).stdout.decode()
        assert rig.to_json() == text
        assert text.count('"knee": {"name": ') == len(rig.feet)
        # the rests a rig leaving them out gets (from the written hips, at
        # float32: to their precision)
        raw = json.loads(text)
        for role in SINGLE:
            if role in raw and not (kind == "quadruped" and role == "pelvis"):
                del raw[role]["rest"]
        for arm in raw.get("arms", []):
            del arm["rest"]
        defaulted = Rig.from_json(json.dumps(raw)).nodes()
        assert [n._replace(rest=None) for n in defaulted] == want
        for got, node in zip(defaulted, rig.nodes()):
            assert got.rest == pytest.approx(node.rest, rel=1e-6, abs=1e-9), got
        if kind == "quadruped":
            assert rig.pelvis.rest == (0.0, f32(0.6 * scale), f32(-0.4 * scale))
            hind = [f.hip for f in rig.feet if f.hip[2] < 0]
            assert rig.pelvis.rest == pytest.approx(tuple(sum(v) / 2 for v in zip(*hind)))


def test_a_quadrupeds_defaults():
    """The quadruped template's body: the shoulders at the mean of the fore
    hips, the head a quarter leg in front of them and 0.2 of the leg up, the
    tail a quarter leg behind the hind hips, the arms out by 1.8 times the
    hips' mean distance from the middle."""
    base = Rig.template("quadruped")
    rig = Rig.from_json(json.dumps(dict(
        json.loads(base.to_json()), pelvis={"name": "p"}, chest={"name": "c"},
        head={"name": "h"}, shoulders={"name": "s"}, tail={"name": "t"},
        arms=[{"name": "a", "side": "right"}])))
    legs = 0.6  # the hips over the feet at the pivot's height
    assert rig.pelvis.rest == (0.0, f32(0.6), 0.0)
    assert rig.chest.rest == (0.0, f32(0.6 + 0.35 * legs), 0.0)
    assert rig.shoulders.rest == (0.0, f32(0.6), f32(0.4))
    assert rig.head.rest == (0.0, f32(0.6 + 0.2 * legs), f32(0.4 + 0.25 * legs))
    assert rig.tail.rest == (0.0, f32(0.6), f32(-0.4 - 0.25 * legs))
    assert rig.arms[0].rest == (f32(-1.8 * 0.15), f32(0.6 + 0.45 * legs), 0.0)


def biped(**changes):
    """The biped template's JSON with `changes` (foot=... changes the first
    foot, foot2=... the second)."""
    rig = template("biped")
    for key, value in changes.items():
        if key in ("foot", "foot2"):
            rig["feet"][0 if key == "foot" else 1].update(value)
        else:
            rig[key] = value
    return rig


BAD = [
    (dict(pelvis="hips"), "pelvis: expected an object with a name"),
    (dict(pelvis=None), "pelvis: expected an object with a name"),
    (dict(chest={}), "chest.name: expected a string"),
    (dict(head={"name": None}), "head.name: expected a string"),
    (dict(head={"name": "9head"}), "head.name: '9head' is not a valid name (1 to 63 letters, "
                                   "digits, '_', ':' or '|', not starting with a digit)"),
    (dict(tail={"name": "t", "side": "left"}), "tail: 'side' is not a rig field"),
    (dict(shoulders={"name": "s", "rest": [0, 1]}), "shoulders.rest: expected an array of 3 "
                                                    "numbers"),
    (dict(shoulders={"name": "s", "rest": None}), "shoulders.rest: expected an array of 3 "
                                                  "numbers"),
    (dict(pelvis={"name": "p", "rest": [0, "1", 0]}), "pelvis.rest[1]: expected a number"),
    (dict(pelvis={"name": "p", "rest": [0, 2e9, 0]}), "pelvis.rest[1]: 2e+09 is out of range"),
    (dict(arms={"name": "a", "side": "left"}), "arms: expected an array"),
    (dict(arms=None), "arms: expected an array"),
    (dict(arms=[{"name": f"a{i}", "side": "left"} for i in range(9)]),
     "arms: 9 arms, more than the limit of 8"),
    (dict(arms=[{"name": "a"}]), 'arms[0].side: expected "left" or "right"'),
    (dict(arms=[{"name": "a", "side": "up"}]), 'arms[0].side: expected "left" or "right"'),
    (dict(arms=[{"name": "a", "side": "left"}, "b"]), "arms[1]: expected an object with a name"),
    (dict(arms=[{"name": "a", "side": "left", "hand": 1}]), "arms[0]: 'hand' is not a rig field"),
    (dict(foot={"knee": "L_pole"}), "feet[0].knee: expected an object with a name"),
    (dict(foot={"knee": None}), "feet[0].knee: expected an object with a name"),
    (dict(foot={"knee": {"name": "k", "rest": [0, 0, 0]}}), "feet[0].knee: 'rest' is not a "
                                                            "rig field"),
    (dict(foot2={"knee": {}}), "feet[1].knee.name: expected a string"),
    (dict(elbow={"name": "e"}), "'elbow' is not a rig field"),
    (dict(pelvis={"name": "L_foot"}), "pelvis.name: 'L_foot' already names a foot, the body or "
                                      "a node"),
    (dict(chest={"name": "biped_body"}), "chest.name: 'biped_body' already names a foot, the "
                                         "body or a node"),
    (dict(pelvis={"name": "n"}, arms=[{"name": "n", "side": "left"}]),
     "arms[0].name: 'n' already names a foot, the body or a node"),
    (dict(arms=[{"name": "n", "side": "left"}], foot2={"knee": {"name": "n"}}),
     "feet[1].knee.name: 'n' already names a foot, the body or a node"),
    (dict(foot={"knee": {"name": "n"}}, foot2={"knee": {"name": "n"}}),
     "feet[1].knee.name: 'n' already names a foot, the body or a node"),
    # the rig's other checks come first, as the engine makes them
    (dict(pelvis={"name": "L_foot"}, bob=5), "bob, sway: at most the leg's length (1)"),
]


def test_bad_node_fields_are_refused_naming_the_field(engine_rig, tmp_path):
    rigs = [biped(**changes) for changes, _ in BAD]
    results = through_both(engine_rig, tmp_path, rigs)
    for (changes, words), (engine_text, ours) in zip(BAD, results):
        assert engine_text.startswith("refused: ") and ours == engine_text, changes
        assert ours.endswith(": " + words), (changes, ours)


def test_bad_nodes_in_code_are_refused_in_the_engines_words():
    fields = dict(body=RigBody("b", (0, 1, 0)), feet=[RigFoot("f", (0, 0, 0), "g")],
                  step_length=0.5)
    cases = [
        (dict(pelvis="p"), "rig: pelvis: expected an object with a name"),
        (dict(head=RigNode("h", side="left")), "rig: head: 'side' is not a rig field"),
        (dict(chest=RigNode("c", rest=(0, 1))), "rig: chest.rest: expected an array of 3 numbers"),
        (dict(arms=[RigNode("a")]), 'rig: arms[0].side: expected "left" or "right"'),
        (dict(arms=RigNode("a", side="left")), "rig: arms: expected an array"),
        (dict(arms=[RigNode(f"a{i}", side="right") for i in range(9)]),
         "rig: arms: 9 arms, more than the limit of 8"),
        (dict(feet=[RigFoot("f", (0, 0, 0), "g", knee="k")]),
         "rig: feet[0].knee: expected an object with a name"),
        (dict(feet=[RigFoot("f", (0, 0, 0), "g", knee=RigNode("k", rest=(0, 0, 0)))]),
         "rig: feet[0].knee: 'rest' is not a rig field"),
        (dict(tail=RigNode("f")), "rig: tail.name: 'f' already names a foot, the body or a node"),
        (dict(pelvis=RigNode("3")), "rig: pelvis.name: '3' is not a valid name"),
    ]
    for changes, message in cases:
        with pytest.raises(FootfallError) as e:
            Rig(**dict(fields, **changes))
        assert e.value.code == "bad_input" and e.value.message.startswith(message), \
            (changes, e.value.message)


def test_the_roles_are_the_engines():
    """The roles' names and order as the rig and walk files spell them."""
    assert NODE_ROLES == ("pelvis", "chest", "head", "shoulders", "tail", "arm", "knee")
    rig = Rig(body=RigBody("b", (0, 1, 0)), step_length=0.5,
              feet=[RigFoot("f", (0, 0, 0), "g", knee={"name": "k"}),
                    RigFoot("e", (0.2, 0, 0), "h")],
              tail=RigNode("t"), arms=[RigNode("r", side="right"), RigNode("l", side="left")],
              pelvis=RigNode("p", rest=(0, 0.9, 0)))
    assert [(n.name, n.role, n.side, n.foot) for n in rig.nodes()] == [
        ("p", "pelvis", None, None), ("t", "tail", None, None), ("r", "arm", "right", None),
        ("l", "arm", "left", None), ("k", "knee", None, "f")]
    assert rig.pelvis.rest == (0.0, f32(0.9), 0.0)
