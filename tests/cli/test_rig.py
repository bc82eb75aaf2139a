"""Rigs: `rig template` for every kind and scale parses back through
`walk --rig FILE`; bad rig files are refused naming the field."""

import json

import pytest

from cli_helpers import EXIT_DATA, EXIT_NOINPUT, EXIT_OK, EXIT_USAGE, run, run_ok, run_ok_cached

KINDS = ["biped", "quadruped", "hexapod", "spider"]
FEET = {"biped": 2, "quadruped": 4, "hexapod": 6, "spider": 8}
GROUPS = {"biped": 2, "quadruped": 4, "hexapod": 2, "spider": 2}


def minimal_rig(**changes):
    """A valid one-foot rig, with fields replaced or (value None) removed."""
    rig = {"body": {"pivot": [0, 1, 0]},
           "feet": [{"name": "foot", "rest": [0, 0, 0], "group": "g"}],
           "step_length": 0.1}
    for key, value in changes.items():
        if value is None:
            rig.pop(key, None)
        else:
            rig[key] = value
    return rig


def walk_with_rig(tmp_path, terrain_path, rig, steps=1):
    path = tmp_path / "rig.json"
    path.write_text(rig if isinstance(rig, str) else json.dumps(rig))
    return path, run(["walk", "--terrain", terrain_path, "--rig", path, "--steps", steps])


@pytest.mark.parametrize("kind,scale", [("biped", 0.5), ("quadruped", 2.5), ("hexapod", 0.5),
                                        ("spider", 2.5), ("biped", 3)])
def test_template_at_every_scale_parses_back_through_walk(tmp_path, fine_plane, kind, scale):
    path = tmp_path / f"{kind}.json"
    run_ok(["rig", "template", kind, "--scale", scale, "-o", path])
    rig = json.loads(path.read_text())
    assert rig["format"] == "footfall.rig" and rig["version"] == 1
    assert rig["name"] == kind
    assert len(rig["feet"]) == FEET[kind]
    assert len(rig["gait"]) == GROUPS[kind]
    code, out, err = run(["walk", "--terrain", fine_plane, "--rig", path, "--steps", 0])
    assert code == EXIT_OK, err
    walk = json.loads(out)
    assert walk["rig"] == kind
    assert [f["name"] for f in walk["feet"]] == [f["name"] for f in rig["feet"]]


@pytest.mark.parametrize("kind", KINDS)
def test_template_scale_multiplies_every_size(kind):
    one = json.loads(run_ok_cached(["rig", "template", kind]))
    two = json.loads(run_ok(["rig", "template", kind, "--scale", 2]))
    assert two["step_length"] == pytest.approx(2 * one["step_length"])
    assert two["step_height"] == pytest.approx(2 * one["step_height"])
    assert two["body"]["pivot"] == pytest.approx([2 * v for v in one["body"]["pivot"]])
    for a, b in zip(one["feet"], two["feet"]):
        assert b["rest"] == pytest.approx([2 * v for v in a["rest"]])
    assert two["max_angle"] == one["max_angle"]


@pytest.mark.parametrize("kind", ["biped", "spider"])
def test_template_written_by_walk_equals_the_template_name(tmp_path, fine_plane, kind):
    path = tmp_path / "r.json"
    run_ok(["rig", "template", kind, "-o", path])
    by_name = run_ok_cached(["walk", "--terrain", fine_plane, "--rig", kind, "--steps", 3])
    by_file = run_ok(["walk", "--terrain", fine_plane, "--rig", path, "--steps", 3])
    assert by_name == by_file


def test_template_to_stdout_and_to_a_file_are_the_same(tmp_path):
    path = tmp_path / "b.json"
    run_ok(["rig", "template", "biped", "-o", path])
    assert run_ok(["rig", "template", "biped"]) == path.read_text()


@pytest.mark.parametrize("scale", ["0", "-1", "nan", "inf", "x", "1e400"])
def test_template_refuses_a_scale_that_is_not_positive_and_finite(scale):
    code, out, err = run(["rig", "template", "biped", "--scale", scale])
    assert code == EXIT_USAGE
    assert "--scale" in err
    assert out == ""


def test_rig_file_shadows_a_template_name(tmp_path, fine_plane):
    (tmp_path / "biped").write_text("not json")
    code, out, err = run(["walk", "--terrain", fine_plane, "--rig", "biped"], cwd=tmp_path)
    assert code == EXIT_DATA
    assert "biped:1:" in err


def test_tiny_scale_template_either_is_refused_or_parses_back(tmp_path, fine_plane):
    path = tmp_path / "tiny.json"
    code, out, err = run(["rig", "template", "biped", "--scale", "1e-9", "-o", path])
    if code == EXIT_OK:
        code, out, err = run(["walk", "--terrain", fine_plane, "--rig", path, "--steps", 0])
        assert code == EXIT_OK, err
    else:
        assert code == EXIT_USAGE and ("--scale" in err or "step_length" in err)


def test_large_scale_refusal_names_the_real_limit():
    code, out, err = run(["rig", "template", "biped", "--scale", 900])
    if code != EXIT_OK:
        assert code == EXIT_USAGE
        assert "1000" in err and "must be positive" not in err


# --------------------------------------------------------------------------
# Bad rig files


def test_minimal_rig_is_accepted(tmp_path, fine_plane):
    path, (code, out, err) = walk_with_rig(tmp_path, fine_plane, minimal_rig())
    assert code == EXIT_OK, err


@pytest.mark.parametrize(
    "text,position",
    [
        ('{"body": {"pivot": [0,1,0]},\n "step_length": 0.5', "2:19"),  # end of file
        ('{"body": {"pivot": [0,1,0]}, "feet": [}', "1:39"),  # the }
        ("", "1:0"),
        ('{"a": 1, "a": 2}', "1:"),
    ],
    ids=["unterminated", "bad_array", "empty", "duplicate_key"],
)
def test_malformed_json_exits_65_with_file_line_and_column(tmp_path, fine_plane, text, position):
    path, (code, out, err) = walk_with_rig(tmp_path, fine_plane, text)
    assert code == EXIT_DATA
    assert f"{path}:{position}" in err
    assert out == ""


@pytest.mark.parametrize(
    "rig,words",
    [
        (minimal_rig(colour="red"), "'colour' is not a rig field"),
        (minimal_rig(body={"pivot": [0, 1, 0], "mass": 3}), "body: 'mass' is not a rig field"),
        (minimal_rig(feet=[{"name": "f", "rest": [0, 0, 0], "group": "g", "toes": 5}]),
         "feet[0]: 'toes' is not a rig field"),
    ],
    ids=["top", "body", "foot"],
)
def test_unknown_field_exits_65_naming_it(tmp_path, fine_plane, rig, words):
    path, (code, out, err) = walk_with_rig(tmp_path, fine_plane, rig)
    assert code == EXIT_DATA
    assert f"{path}: " in err and words in err


BAD_NAMES = ["a;b", 'a"b', "a b", "1abc", "", "a" * 64, "é"]
NAME_FIELDS = ["foot", "group", "body", "rig", "gait"]


@pytest.mark.parametrize(
    "field,name",
    [("foot", n) for n in BAD_NAMES] + [(f, "a;b") for f in NAME_FIELDS[1:]],
)
def test_mel_unsafe_or_malformed_name_exits_65_naming_the_field(tmp_path, fine_plane, field,
                                                                name):
    rig = minimal_rig()
    where = {"foot": "feet[0].name", "group": "feet[0].group", "body": "body.name",
             "rig": "name", "gait": "gait[0]"}[field]
    if field == "foot":
        rig["feet"][0]["name"] = name
    elif field == "group":
        rig["feet"][0]["group"] = name
    elif field == "body":
        rig["body"]["name"] = name
    elif field == "rig":
        rig["name"] = name
    else:
        rig["gait"] = [name]
    path, (code, out, err) = walk_with_rig(tmp_path, fine_plane, rig)
    assert code == EXIT_DATA
    assert f"{where}: " in err and "is not a valid name" in err


@pytest.mark.parametrize("name", ["ns:foot", "|root|foot_9", "a" * 63])
def test_names_with_letters_digits_underscore_colon_and_bar_are_accepted(tmp_path, fine_plane,
                                                                         name):
    rig = minimal_rig()
    rig["feet"][0]["name"] = name
    path, (code, out, err) = walk_with_rig(tmp_path, fine_plane, rig, steps=0)
    assert code == EXIT_OK, err
    assert json.loads(out)["feet"][0]["name"] == name


@pytest.mark.parametrize(
    "rig,words",
    [
        (minimal_rig(step_length=None), "step_length: expected a number"),
        (minimal_rig(step_length=0), "step_length"),
        (minimal_rig(step_length=1e6), "step_length"),
        (minimal_rig(body=None), "body: expected an object"),
        (minimal_rig(body={"name": "b"}), "body.pivot: expected an array of 3 numbers"),
        (minimal_rig(body={"pivot": [0, "1", 0]}), "body.pivot[1]: expected a number"),
        (minimal_rig(body={"pivot": [0, 1e300, 0]}), "body.pivot[1]"),
        (minimal_rig(feet=None), "feet: expected a non-empty array"),
        (minimal_rig(feet=[]), "feet: expected a non-empty array"),
        (minimal_rig(feet=[{"name": "f", "group": "g"}]), "feet[0].rest"),
        (minimal_rig(feet=[{"name": "f", "rest": [0, 0, 0], "group": "g"},
                           {"name": "f", "rest": [1, 0, 0], "group": "g"}]),
         "feet[1].name: 'f' is used twice"),
        (minimal_rig(feet=[{"name": "f%d" % i, "rest": [i, 0, 0], "group": "g"}
                           for i in range(65)]), "more than the limit of 64"),
        (minimal_rig(gait=["g", "h"]), "gait: group 'h' has no feet"),
        (minimal_rig(gait=["h"]), "feet[0].group: 'g' is not in the gait"),
        (minimal_rig(gait=["g", "g"]), "gait[1]: group 'g' appears twice"),
        (minimal_rig(body_mode="floating"), "body_mode"),
        (minimal_rig(up=[0, 0, 0]), "up: must not be zero"),
        (minimal_rig(forward=[0, 1, 0]), "forward: must not be zero or parallel to up"),
        (minimal_rig(max_angle=181), "max_angle"),
        (minimal_rig(format="footfall.walk"), "format"),
        (minimal_rig(version=2), "version"),
        ([1, 2, 3], "expected a JSON object"),
    ],
    ids=lambda v: None if isinstance(v, (dict, list)) else v.split(":")[0].split(" ")[0],
)
def test_invalid_rig_exits_65_naming_the_field(tmp_path, fine_plane, rig, words):
    path, (code, out, err) = walk_with_rig(tmp_path, fine_plane, rig)
    assert code == EXIT_DATA
    assert f"{path}: " in err and words in err
    assert out == ""


def test_rig_file_over_one_mebibyte_exits_65_naming_the_limit(tmp_path, fine_plane):
    text = json.dumps(minimal_rig()) + " " * (1 << 20)
    path, (code, out, err) = walk_with_rig(tmp_path, fine_plane, text)
    assert code == EXIT_DATA
    assert "1048576" in err


def test_missing_rig_file_exits_66(tmp_path, fine_plane):
    code, out, err = run(["walk", "--terrain", fine_plane, "--rig", tmp_path / "none.json"])
    assert code == EXIT_NOINPUT
    assert "none.json" in err


def test_directory_as_rig_exits_66(tmp_path, fine_plane):
    code, out, err = run(["walk", "--terrain", fine_plane, "--rig", tmp_path])
    assert code == EXIT_NOINPUT
    assert str(tmp_path) in err


def test_rig_from_stdin(fine_plane):
    rig = run_ok_cached(["rig", "template", "hexapod"])
    code, out, err = run(["walk", "--terrain", fine_plane, "--rig", "-", "--steps", 3],
                         input=rig)
    assert code == EXIT_OK, err
    assert out == run_ok_cached(["walk", "--terrain", fine_plane, "--rig", "hexapod",
                                 "--steps", 3])
