"""LocalEngine: the same walks and queries as the Client, by the C command."""

import json

import pytest

from conftest import BIN
from footfall import Client, FootfallError, LocalEngine, Rig, Terrain, Walk
from footfall.local import exit_error, find_footfall


@pytest.fixture(scope="module")
def engine():
    return LocalEngine()


def test_it_finds_the_command_under_test(engine):
    assert engine.binary == str(BIN["footfall"]) == find_footfall()


def test_walks_equal_the_farms(engine, farm, terrains):
    with Client(farm.endpoint) as client:
        for fmt in ("json", "anim"):
            here = engine.walk(terrains["hills"], "biped", format=fmt, steps=6, turn=-4.25)
            there = client.walk(terrains["hills"], "biped", format=fmt, steps=6, turn=-4.25)
            assert (here.to_json() == there.to_json()) if fmt == "json" else (here == there)
        rig = Rig.template("quadruped", 1.5)
        route = [(1, 0, 2), (2.5, 0, 4)]
        here = engine.walk(Terrain.load(terrains["hills"]), rig, path=route, at=(0, 0.9, -1))
        there = client.walk(terrains["hills"], rig, path=route, at=(0, 0.9, -1))
        assert isinstance(here, Walk) and here.to_json() == there.to_json()
        queries = [{"op": "snap", "p": [1, 0, 1]}, {"op": "normal", "p": [0.5, 0.2, -3]},
                   {"op": "next", "from": [0, 5, 0], "dir": [0, 0, 1], "length": 0.5}]
        assert engine.query(terrains["hills"], queries) == client.query(terrains["hills"],
                                                                        queries)


def test_the_style_and_key_tolerance_are_the_farms(engine, farm, terrains):
    with Client(farm.endpoint) as client:
        for params in (dict(style="thesis"), dict(style="natural", key_tolerance=0),
                       dict(key_tolerance=0.03, turn=8)):
            for fmt in ("json", "mel"):
                here = engine.walk(terrains["hills"], "hexapod", format=fmt, steps=6, **params)
                there = client.walk(terrains["hills"], "hexapod", format=fmt, steps=6, **params)
                assert (here.to_json() == there.to_json()) if fmt == "json" else \
                    (here == there), (fmt, params)
    args = engine.walk_args("t.ffb", "biped", "json", dict(style="thesis", key_tolerance=0.5),
                            ".")
    assert args[-2:] == ["--style=thesis", "--key-tolerance=0.5"]


def test_a_bad_style_or_key_tolerance_is_named(engine, terrains):
    """A style is checked before the command runs, in the Client's words; a
    key_tolerance out of range is the command's to refuse, in its words."""
    with pytest.raises(FootfallError) as e:
        engine.walk(terrains["small"], "biped", style="brisk")
    assert (e.value.code, e.value.message) == \
        ("bad_request", 'params.style: "brisk" is not one of natural, thesis')
    with pytest.raises(FootfallError) as e:
        engine.walk(terrains["small"], "biped", key_tolerance=2000)
    assert (e.value.code, e.value.message) == ("usage",
                                               "--key-tolerance: 2000 is outside [0, 1000]")


def test_the_commands_errors_keep_its_exit_code_and_message(engine, terrains, tmp_path):
    bad = tmp_path / "rig.json"
    bad.write_text(json.dumps({"body": {"pivot": [0, 1, 0]}, "step_length": 1,
                               "feet": [{"name": "L.foot", "rest": [0, 0, 0], "group": "L"}]}))
    with pytest.raises(FootfallError) as e:
        engine.walk(terrains["small"], str(bad))
    assert e.value.code == "exit_65" and e.value.exit_code == 65
    assert e.value.message.startswith(f"{bad}: feet[0].name: 'L.foot' is not a valid name")
    with pytest.raises(FootfallError) as e:
        engine.walk(tmp_path / "nosuch.ffb", "biped")
    assert e.value.code == "exit_66" and "No such file or directory" in e.value.message
    with pytest.raises(FootfallError) as e:
        engine.walk(terrains["small"], "biped", fps=5000)
    assert e.value.code == "usage" and e.value.message == "--fps: 5000 is outside [1, 1000]"
    with pytest.raises(FootfallError, match="an id names a terrain on a farm"):
        engine.walk("ab" * 32, "biped")


def test_a_missing_command_is_named(tmp_path, monkeypatch):
    with pytest.raises(FootfallError) as e:
        LocalEngine(binary=tmp_path / "nothing")
    assert e.value.code == "unavailable" and "nothing" in e.value.message
    monkeypatch.setenv("FOOTFALL_BIN", str(tmp_path / "gone"))
    assert find_footfall() is None
    with pytest.raises(FootfallError, match="gone: not an executable footfall command"):
        LocalEngine()


def test_exit_errors_read_the_first_message_after_the_warnings():
    error = exit_error(65, b"footfall: warning: step 1: foot\nfootfall: --strict: the walk has "
                           b"1 warning(s)\n")
    assert error.code == "exit_65" and error.message == "--strict: the walk has 1 warning(s)"
    error = exit_error(64, "footfall walk: --terrain is required\nRun 'footfall walk --help' "
                           "for its options.\n")
    assert error.code == "usage" and error.message == "--terrain is required"
