"""The natural body's rig fields (engine/ff_rig.c since bd0476a): each foot's
hip and leg_length, reach {max, min}, com, bob, sway and duty_factor.
footfall.Rig reads, defaults, checks and writes them as the engine does: the
templates are `footfall rig template`'s bytes at any scale, a rig file that
leaves them out (or gives some) reads to the rig the engine reads, and a bad
value is refused in the engine's words, naming the field. The witness for
files is the engine itself, through conftest's engine_rig (ff_rig_load then
ff_rig_write_json)."""

import json
import math
import random

import pytest

from conftest import footfall, parallel
from footfall import FootfallError, Rig, RigBody, RigFoot, RigReach
from footfall.number import f32

KINDS = ["biped", "quadruped", "hexapod", "spider"]
BODY_FIELDS = ("reach", "com", "bob", "sway", "duty_factor")
FOOT_FIELDS = ("hip", "leg_length")


def template_text(kind, scale=1.0):
    return footfall(["rig", "template", kind, "--scale", repr(float(scale))]).stdout.decode()


def without_body_fields(text):
    """A rig's JSON with the natural body's fields taken out: a rig file
    written before them."""
    rig = json.loads(text)
    for key in BODY_FIELDS:
        del rig[key]
    for foot in rig["feet"]:
        for key in FOOT_FIELDS:
            del foot[key]
    return rig


def through_both(engine_rig, tmp_path, rigs):
    """[(engine's text or 'refused: ...', Rig.load's text or its error)]."""
    paths = []
    for i, rig in enumerate(rigs):
        paths.append(tmp_path / f"rig{i}.json")
        paths[-1].write_text(rig if isinstance(rig, str) else json.dumps(rig))
    results = []
    for path, engine_text in zip(paths, engine_rig(paths)):
        try:
            ours = Rig.load(path).to_json()
        except FootfallError as e:
            ours = "refused: " + e.message
        results.append((engine_text.rstrip("\n"), ours.rstrip("\n")))
    return results


# ---------------------------------------------------------------------------
# The templates, byte for byte


@pytest.mark.parametrize("kind", KINDS)
def test_templates_write_the_body_fields_the_command_writes(kind):
    scales = (1, 0.25, 3.7, 0.001, 40)
    texts = parallel(lambda scale: template_text(kind, scale), scales)
    for scale, text in zip(scales, texts):
        assert '"hip": [' in text and '"duty_factor": ' in text
        rig = Rig.template(kind, scale)
        assert rig.to_json() == text, scale
        assert Rig.from_json(text).to_json() == text, scale
        assert Rig.from_json(text) == rig


def test_the_templates_body_values():
    """ff_rig_template's numbers: bob and sway scaled; the hexapod's and the
    spider's hips near the body with the rest pose at 85% of the leg, the
    others' hips over the feet at the pivot's height."""
    expected = {"biped": (0.045, 0.03, 0.6), "quadruped": (0.01, 0.005, 0.75),
                "hexapod": (0.002, 0.0, 0.5), "spider": (0.002, 0.0, 0.5)}
    for kind, (bob, sway, duty) in expected.items():
        for scale in (1.0, 2.5):
            rig = Rig.template(kind, scale)
            assert (rig.bob, rig.sway, rig.duty_factor) == (f32(bob * scale), f32(sway * scale),
                                                            f32(duty)), kind
            assert rig.reach == RigReach(f32(0.97), f32(0.6)) and rig.com == rig.body.pivot
            for foot in rig.feet:
                if kind in ("hexapod", "spider"):
                    assert foot.hip[1] == rig.body.pivot[1]
                    assert foot.hip == pytest.approx((0.3 * foot.rest[0], rig.body.pivot[1],
                                                      0.6 * foot.rest[2]), rel=1e-6)
                    assert math.dist(foot.hip, foot.rest) / foot.leg_length == \
                        pytest.approx(0.85, rel=1e-6)
                else:
                    assert foot.hip == (foot.rest[0], rig.body.pivot[1], foot.rest[2])
                    assert foot.leg_length == rig.body.pivot[1]


# ---------------------------------------------------------------------------
# Defaults: a rig file from before the fields, and rigs built in code


def test_rig_files_without_the_fields_get_the_engines_defaults(engine_rig, tmp_path):
    """Every template less its body fields, with tilted ups, more feet and
    groups (1 to 8: the duty factor's default follows the groups), feet
    above and below the pivot, read by the engine and by Rig to the same
    bytes or the same refusal."""
    rigs = []
    for kind in KINDS:
        base = without_body_fields(template_text(kind))
        rigs.append(base)
        rigs.append(dict(base, up=[0.2, 1, -0.1], forward=[0.3, 0.1, 1]))
        rigs.append(dict(base, body={"name": "hips", "pivot": [0.05, 0.3, -0.02]}))
    generator = random.Random(5)
    for groups in range(1, 9):
        for feet_per_group in (1, 2):
            feet = []
            for g in range(groups):
                for k in range(feet_per_group):
                    feet.append({"name": f"f{g}_{k}", "group": f"G{g}",
                                 "rest": [generator.uniform(-0.5, 0.5),
                                          generator.uniform(-0.1, 0.1),
                                          generator.uniform(-0.5, 0.5)]})
            rigs.append({"body": {"pivot": [0, generator.uniform(0.2, 1.5), 0]}, "feet": feet,
                         "step_length": generator.uniform(0.1, 1),
                         "up": [generator.uniform(-0.2, 0.2), 1, generator.uniform(-0.2, 0.2)]})
    results = through_both(engine_rig, tmp_path, rigs)
    for rig, (engine_text, ours) in zip(rigs, results):
        assert ours == engine_text, rig
    assert sum(text.startswith("refused") for text, _ in results) == 0
    # and what was written reads back as the engine reads it back: to itself
    # (6 gait groups too: the default duty factor 5/6 rounds to a float32
    # below 5/6, within the checks' 1e-6)
    written = [ours + "\n" for _, ours in results]
    again = through_both(engine_rig, tmp_path, written)
    for text, (engine_text, ours) in zip(written, again):
        assert ours == engine_text
        assert ours == text.rstrip("\n"), ours


def test_a_rig_built_in_code_gets_the_body_defaults():
    rig = Rig(body=RigBody("hips", (0, 0.9, 0)), step_length=0.8,
              feet=[RigFoot("L", (0.1, 0.05, 0), "L"), RigFoot("R", (-0.1, 0, 0.02), "R")])
    assert rig.feet[0].hip == (f32(0.1), f32(0.9), 0.0)
    assert rig.feet[0].leg_length == f32(0.9 - 0.05) and rig.feet[1].leg_length == f32(0.9)
    legs = (0.9 - 0.05) / 2 + 0.9 / 2
    assert rig.reach == RigReach(f32(0.97), f32(0.6)) and rig.com == (0.0, f32(0.9), 0.0)
    assert rig.bob == f32(0.035 * legs) and rig.sway == f32(0.03 * legs)
    assert rig.duty_factor == f32(0.6)
    four = Rig(body=RigBody("b", (0, 1, 0)), step_length=0.5,
               feet=[RigFoot(f"f{i}", (i % 2 - 0.5, 0, i // 2 - 0.5), f"g{i}") for i in range(4)])
    assert four.bob == f32(0.01) and four.sway == 0 and four.duty_factor == f32(0.75)
    # the engine's "built in code with zeros" rule, which its reader follows
    # too: a hip of zeros without a length and a duty factor of 0 are left out
    zeros = Rig(body=RigBody("hips", (0, 0.9, 0)), step_length=0.8,
                feet=[RigFoot("L", (0.1, 0.05, 0), "L", (0, 0, 0)),
                      RigFoot("R", (-0.1, 0, 0.02), "R", (0, 0, 0))], duty_factor=0)
    assert zeros == rig
    # (a reach of zeros is not: the reader refuses a reach.max below 0.05)
    with pytest.raises(FootfallError, match=r"rig: reach.max: 0 is outside \[0.05, 1.5\]$"):
        Rig(body=RigBody("hips", (0, 0.9, 0)), step_length=0.8, feet=rig.feet,
            reach=RigReach(0, 0))


# ---------------------------------------------------------------------------
# Round trips


def test_every_body_field_round_trips(engine_rig, tmp_path):
    feet = [RigFoot("L_ik", (0.12, 0, 0), "L", hip=(0.1, 0.85, 0.01), leg_length=0.9),
            RigFoot("R_ik", (-0.12, 0, 0), "R", hip=(-0.1, 0.85, 0.01))]
    rig = Rig(name="hero", body=RigBody("hips", (0, 0.9, 0)), feet=feet, step_length=0.9,
              reach=RigReach(max=1.1, min=0.3), com=(0, 0.95, 0.05), bob=0.04, sway=0.02,
              duty_factor=0.7)
    assert rig.feet[0].hip == (f32(0.1), f32(0.85), f32(0.01))
    assert rig.feet[0].leg_length == f32(0.9)
    assert rig.feet[1].leg_length == f32(math.dist((-0.1, 0.85, 0.01), (-0.12, 0, 0)))
    assert rig.reach == RigReach(f32(1.1), f32(0.3)) and rig.com == (0, f32(0.95), f32(0.05))
    assert (rig.bob, rig.sway, rig.duty_factor) == (f32(0.04), f32(0.02), f32(0.7))
    text = rig.to_json()
    assert ', "hip": [0.1, 0.85, 0.01], "leg_length": 0.9},\n' in text
    assert text.endswith('"min_step_width": 0.5,\n  "reach": {"max": 1.1, "min": 0.3},\n'
                         '  "com": [0, 0.95, 0.05],\n  "bob": 0.04,\n  "sway": 0.02,\n'
                         '  "duty_factor": 0.7\n}\n')
    assert Rig.from_json(text) == rig and Rig.from_json(text).to_json() == text
    # the same rig from a dict of its fields
    assert Rig(name="hero", body=RigBody("hips", (0, 0.9, 0)), feet=feet, step_length=0.9,
               reach={"max": 1.1, "min": 0.3}, com=[0, 0.95, 0.05], bob=0.04, sway=0.02,
               duty_factor=0.7) == rig
    # each field alone, in a file the engine reads to the same bytes
    base = without_body_fields(template_text("biped"))
    given = [("reach", {"max": 0.9}), ("reach", {"min": 0.1}), ("reach", {}),
             ("reach", {"max": 1.5, "min": 0}), ("com", [0.01, 0.8, -0.02]), ("bob", 0),
             ("bob", 0.1), ("sway", 0), ("sway", 0.05), ("duty_factor", 0.95),
             ("duty_factor", 0.5), ("duty_factor", 0)]
    rigs = [dict(base, **{key: value}) for key, value in given]
    for hip, leg in (([0.1, 0.95, 0.02], None), (None, 1.1), ([0.1, 0.95, 0.02], 1.2),
                     ([0, 0, 0], None), ([0, 0, 0], 0.9), (None, 1e-5)):
        rig = json.loads(json.dumps(base))
        for foot in rig["feet"]:
            if hip is not None:
                foot["hip"] = hip
            if leg is not None:
                foot["leg_length"] = leg
        rigs.append(rig)
    results = through_both(engine_rig, tmp_path, rigs)
    for rig, (engine_text, ours) in zip(rigs, results):
        assert not engine_text.startswith("refused"), (rig, engine_text)
        assert ours == engine_text, rig
        assert Rig.from_json(ours).to_json().rstrip("\n") == ours


def test_random_body_fields_read_as_the_engine_reads_them(engine_rig, tmp_path):
    """Any mix of the fields given or left out, in range or not (some the
    engine refuses when it checks the rig whole: reach min above max, a
    duty factor below 1 - 1/groups, a bob longer than the legs)."""
    generator = random.Random(29)
    bases = [without_body_fields(template_text(kind)) for kind in KINDS]
    rigs = []
    for i in range(400):
        rig = json.loads(json.dumps(generator.choice(bases)))
        legs = rig["body"]["pivot"][1]
        for foot in rig["feet"]:
            if generator.random() < 0.3:
                foot["hip"] = [foot["rest"][0] * generator.uniform(0, 1),
                               generator.uniform(0, 2 * legs), foot["rest"][2]]
            if generator.random() < 0.3:
                foot["leg_length"] = generator.uniform(1e-6, 2 * legs)
        if generator.random() < 0.5:
            rig["reach"] = {k: generator.uniform(lo, 1.5) for k, lo in (("max", 0.05),
                                                                         ("min", 0))
                            if generator.random() < 0.7}
        if generator.random() < 0.3:
            rig["com"] = [generator.uniform(-0.1, 0.1) for _ in range(3)]
        for key in ("bob", "sway"):
            if generator.random() < 0.4:
                rig[key] = generator.uniform(0, 1.2 * legs)
        if generator.random() < 0.5:
            rig["duty_factor"] = generator.choice([0, 0.95, generator.uniform(0, 0.95)])
        rigs.append(rig)
    refused = 0
    for rig, (engine_text, ours) in zip(rigs, through_both(engine_rig, tmp_path, rigs)):
        refused += engine_text.startswith("refused: ")
        assert ours == engine_text, rig
        if not ours.startswith("refused"):
            assert Rig.from_json(ours).to_json().rstrip("\n") == ours
    assert 40 < refused < 360  # both kinds, plenty of each


# ---------------------------------------------------------------------------
# Bad values, named


def biped(**changes):
    """The biped template's file less its body fields, with `changes`
    (foot=... changes the first foot)."""
    rig = without_body_fields(template_text("biped"))
    for key, value in changes.items():
        if key == "foot":
            rig["feet"][0].update(value)
        else:
            rig[key] = value
    return rig


BAD = [
    (dict(foot={"hip": [0, 1]}), "feet[0].hip: expected an array of 3 numbers"),
    (dict(foot={"hip": "up"}), "feet[0].hip: expected an array of 3 numbers"),
    (dict(foot={"hip": None}), "feet[0].hip: expected an array of 3 numbers"),
    (dict(foot={"hip": [0, None, 0]}), "feet[0].hip[1]: expected a number"),
    (dict(foot={"hip": [0, 2e9, 0]}), "feet[0].hip[1]: 2e+09 is out of range"),
    (dict(foot={"leg_length": 0}), r"feet[0].leg_length: 0 is outside [1e-06, 1000]"),
    (dict(foot={"leg_length": 1001}), r"feet[0].leg_length: 1001 is outside [1e-06, 1000]"),
    (dict(foot={"leg_length": "long"}), "feet[0].leg_length: expected a number"),
    (dict(foot={"leg_length": None}), "feet[0].leg_length: expected a number"),
    (dict(foot={"leg_length": 1e-6}), "feet[0].leg_length: 1e-06 must be in (0, 1000] (give "
                                      "the leg's hip above its rest position, or its length)"),
    (dict(foot={"hip": [0.1, 0, 0]}), "feet[0].leg_length: 0 must be in (0, 1000] (give the "
                                      "leg's hip above its rest position, or its length)"),
    (dict(foot={"knees": [0, 0.5, 0]}), "feet[0]: 'knees' is not a rig field"),
    (dict(body={"name": "hips", "pivot": [0, 0, 0]}),
     "feet[0].leg_length: 0 must be in (0, 1000] (give the leg's hip above its rest position, "
     "or its length)"),
    (dict(reach=[0.97, 0.6]), "reach: expected an object with max and min"),
    (dict(reach=None), "reach: expected an object with max and min"),
    (dict(reach={"max": 0.9, "mid": 0.7}), "reach: 'mid' is not a rig field"),
    (dict(reach={"max": 0.01}), "reach.max: 0.01 is outside [0.05, 1.5]"),
    (dict(reach={"max": 1.6}), "reach.max: 1.6 is outside [0.05, 1.5]"),
    (dict(reach={"max": "far"}), "reach.max: expected a number"),
    (dict(reach={"min": -0.1}), "reach.min: -0.1 is outside [0, 1.5]"),
    (dict(reach={"min": None}), "reach.min: expected a number"),
    (dict(reach={"max": 0.5, "min": 0.6}), "reach: min 0.6 and max 0.5 must be 0 <= min < max "
                                           "<= 1.5"),
    (dict(reach={"max": 0.5}), "reach: min 0.6 and max 0.5 must be 0 <= min < max <= 1.5"),
    (dict(reach={"min": 0.97}), "reach: min 0.97 and max 0.97 must be 0 <= min < max <= 1.5"),
    (dict(com=[0, 1]), "com: expected an array of 3 numbers"),
    (dict(com={"x": 0}), "com: expected an array of 3 numbers"),
    (dict(com=[0, "1", 0]), "com[1]: expected a number"),
    (dict(com=[0, 0, -3e9]), "com[2]: -3e+09 is out of range"),
    (dict(bob=-0.01), "bob: -0.01 is outside [0, 1000]"),
    (dict(bob=1001), "bob: 1001 is outside [0, 1000]"),
    (dict(bob="some"), "bob: expected a number"),
    (dict(bob=None), "bob: expected a number"),
    (dict(bob=1.5), "bob, sway: at most the leg's length (1)"),
    (dict(sway=-1), "sway: -1 is outside [0, 1000]"),
    (dict(sway=True), "sway: expected a number"),
    (dict(sway=1.01), "bob, sway: at most the leg's length (1)"),
    (dict(duty_factor=0.995), "duty_factor: 0.995 is outside [0, 0.99]"),
    (dict(duty_factor=0.96), "duty_factor: 0.96, but with 2 gait groups a foot stands at least "
                             "0.5 of the cycle (one group in the air at a time) and at most 0.95"),
    (dict(duty_factor=-0.5), "duty_factor: -0.5 is outside [0, 0.99]"),
    (dict(duty_factor="half"), "duty_factor: expected a number"),
    (dict(duty_factor=0.4), "duty_factor: 0.4, but with 2 gait groups a foot stands at least "
                            "0.5 of the cycle (one group in the air at a time) and at most 0.95"),
]


def test_bad_body_fields_are_refused_naming_the_field(engine_rig, tmp_path):
    rigs = [biped(**changes) for changes, _ in BAD]
    results = through_both(engine_rig, tmp_path, rigs)
    for (changes, words), (engine_text, ours) in zip(BAD, results):
        assert engine_text.startswith("refused: ") and ours == engine_text, changes
        assert ours.endswith(": " + words), (changes, ours)
    # a quadruped's four groups: its legs stand at least 3/4 of the cycle
    quadruped = dict(without_body_fields(template_text("quadruped")), duty_factor=0.7)
    (engine_text, ours), = through_both(engine_rig, tmp_path, [quadruped])
    assert ours == engine_text and ours.endswith(
        ": duty_factor: 0.7, but with 4 gait groups a foot stands at least 0.75 of the cycle "
        "(one group in the air at a time) and at most 0.95")


def test_bad_body_fields_in_files_are_refused_by_the_command(tmp_path, terrains):
    """The command's words too (footfall walk reads the rig before it walks)."""
    rigs = [biped(**changes) for changes, _ in BAD[::4]]
    paths = []
    for i, rig in enumerate(rigs):
        paths.append(tmp_path / f"bad{i}.json")
        paths[-1].write_text(json.dumps(rig))
    results = parallel(lambda path: footfall(["walk", "--terrain", terrains["small"], "--rig",
                                              path, "--steps", 0], check=False), paths)
    for path, result in zip(paths, results):
        assert result.returncode == 65
        with pytest.raises(FootfallError) as e:
            Rig.load(path)
        assert result.stderr.decode() == f"footfall: {e.value.message}\n"


@pytest.mark.parametrize("changes,message", [
    (dict(reach=RigReach(0.5, 0.6)), "rig: reach: min 0.6 and max 0.5 must be 0 <= min < max "
                                     "<= 1.5"),
    (dict(reach=(0.9, 0.5)), "rig: reach: expected an object with max and min"),
    (dict(reach={"max": 0.9, "low": 0.5}), "rig: reach: 'low' is not a rig field"),
    (dict(com=(0, 1)), "rig: com: expected an array of 3 numbers"),
    (dict(bob=2), "rig: bob, sway: at most the leg's length (1)"),
    (dict(sway=-0.1), "rig: sway: -0.1 is outside [0, 1000]"),
    (dict(duty_factor=0.995), "rig: duty_factor: 0.995 is outside [0, 0.99]"),
    (dict(duty_factor=0.99), "rig: duty_factor: 0.99, but with 1 gait groups a foot stands at "
                             "least 0 of the cycle (one group in the air at a time) and at "
                             "most 0.95"),
    (dict(feet=[RigFoot("f", (0, 0, 0), "g", hip=(0, 1))]),
     "rig: feet[0].hip: expected an array of 3 numbers"),
    (dict(feet=[RigFoot("f", (0, 0, 0), "g", leg_length=-1)]),
     "rig: feet[0].leg_length: -1 is outside [1e-06, 1000]"),
    (dict(feet=[RigFoot("f", (0, 0, 0), "g", hip=(0, 0.5e-6, 0))]),
     "rig: feet[0].leg_length: 5e-07 must be in (0, 1000] (give the leg's hip above its rest "
     "position, or its length)"),
])
def test_bad_body_fields_in_code_are_refused_in_the_engines_words(changes, message):
    fields = dict(body=RigBody("b", (0, 1, 0)), feet=[RigFoot("f", (0, 0, 0), "g")],
                  step_length=0.5)
    fields.update(changes)
    with pytest.raises(FootfallError) as e:
        Rig(**fields)
    assert e.value.code == "bad_input" and e.value.message == message
