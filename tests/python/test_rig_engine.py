"""footfall.Rig validates as the engine's ff_rig_validate does, bit for bit,
on rigs no template covers: tilted ups and forwards of any length, some
already perpendicular (and the hips such an up raises); soles of any size,
given or left to the foot_radius, and the ones it refuses, in its words. The
witness is the engine itself (conftest's engine_rig: a small program linked
with libfootfall that loads each rig file and writes it back, ff_rig_load and
ff_rig_write_json).
"""

import json
import random

import pytest

from conftest import footfall
from footfall import FootfallError, Rig


def test_rigs_with_any_frame_validate_to_the_engines_bits(engine_rig, tmp_path):
    base = json.loads(footfall(["rig", "template", "quadruped"]).stdout)
    generator = random.Random(7)
    rigs = []
    for i in range(400):
        rig = dict(base)
        rig["up"] = ([0, 1, 0] if i % 2 else
                     [generator.uniform(-0.5, 0.5), generator.uniform(0.5, 3),
                      generator.uniform(-0.5, 0.5)])
        rig["forward"] = ([generator.choice([5, 3, 0.7]), 0, generator.choice([1, 2, 0.1])]
                          if i % 5 == 0 else
                          [generator.uniform(-5, 5), generator.uniform(-0.5, 0.5),
                           generator.uniform(0.2, 5)])
        if i % 3 == 0:
            # the natural body's fields left out: each hip is then raised
            # along this up, and bob and sway follow from the legs
            for key in ("reach", "com", "bob", "sway", "duty_factor"):
                del rig[key]
            rig["feet"] = [{k: foot[k] for k in ("name", "rest", "group")}
                           for foot in rig["feet"]]
        rigs.append(rig)
    paths = []
    for i, rig in enumerate(rigs):
        paths.append(tmp_path / f"rig{i}.json")
        paths[-1].write_text(json.dumps(rig))
    expected = engine_rig(paths)
    for rig, engine_text in zip(rigs, expected):
        assert not engine_text.startswith("refused"), (rig, engine_text)
        ours = Rig.from_json(json.dumps(rig)).to_json()
        assert ours.rstrip("\n") == engine_text.rstrip("\n"), rig
        # and a canonical rig read again is itself (what ff_rig_validate now keeps)
        assert Rig.from_json(ours).to_json() == ours


def test_soles_validate_to_the_engines_bits_and_words(engine_rig, tmp_path):
    """The natural style's fields: a sole given (some the engine refuses:
    the key point off it, the ball past the toe), one left to the
    foot_radius (given or not), min_step_width and style given or not."""
    base = json.loads(footfall(["rig", "template", "biped"]).stdout)
    generator = random.Random(13)
    rigs = []
    for i in range(300):
        rig = dict(base)
        for key in ("sole", "style", "min_step_width", "foot_radius"):
            if generator.random() < 0.4:
                del rig[key]
        if "sole" in rig:
            length = generator.uniform(0.01, 0.5)
            heel = generator.uniform(-0.1, 1.1) * length
            rig["sole"] = {"length": length, "width": generator.uniform(0.005, 0.2),
                           "heel": max(heel, 0.0) if i % 7 else heel,
                           "ball": generator.uniform(0.0, 1.1) * (length - heel)}
        else:
            rig["step_length"] = generator.uniform(0.05, 2)
        if "min_step_width" in rig:
            rig["min_step_width"] = generator.choice([0, 1, generator.uniform(0, 1),
                                                      generator.uniform(1, 1.5)])
        if "style" in rig:
            rig["style"] = generator.choice(["natural", "thesis"])
        rigs.append(rig)
    paths = []
    for i, rig in enumerate(rigs):
        paths.append(tmp_path / f"rig{i}.json")
        paths[-1].write_text(json.dumps(rig))
    refused = 0
    for rig, path, engine_text in zip(rigs, paths, engine_rig(paths)):
        if engine_text.startswith("refused: "):
            refused += 1
            with pytest.raises(FootfallError) as e:
                Rig.load(path)
            assert e.value.message == engine_text[len("refused: "):], rig
            continue
        ours = Rig.load(path).to_json()
        assert ours.rstrip("\n") == engine_text.rstrip("\n"), rig
        assert Rig.from_json(ours).to_json() == ours
    assert 30 < refused < 270  # both kinds, plenty of each
