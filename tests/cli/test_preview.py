"""footfall preview: the page it writes (read as bytes, without a browser:
tests/browser opens it) and the inputs it must refuse."""

import base64
import json
import re
import struct

import pytest

from cli_helpers import (
    EXIT_CANTCREAT,
    EXIT_DATA,
    EXIT_NOINPUT,
    EXIT_OK,
    EXIT_USAGE,
    read_ascii_terrain,
    run,
    run_ok,
    terrain_info,
)


@pytest.fixture(scope="module")
def hills(terrain):
    """3 m of hills at 0.05 m: 3600 samples, as text so Python reads them."""
    return terrain("hills", 3, 0.05, "txt")


@pytest.fixture(scope="module")
def walk(hills, tmp_path_factory):
    """A natural biped walk (the default style), made with the template."""
    path = tmp_path_factory.mktemp("preview") / "walk.json"
    run_ok(["walk", "--terrain", hills, "--rig", "biped", "--steps", 3, "-o", path])
    return path


@pytest.fixture(scope="module")
def thesis_walk(hills, tmp_path_factory):
    path = tmp_path_factory.mktemp("preview") / "thesis.json"
    run_ok(["walk", "--terrain", hills, "--rig", "biped", "--steps", 3, "--style", "thesis",
            "-o", path])
    return path


def rig_facts(rig):
    """What the page carries of a rig (its JSON as a dict)."""
    return {"name": rig["name"], "forward": rig["forward"], "up": rig["up"], "sole": rig["sole"]}


def script(page, element_id):
    """The text of the page's <script id=...> element."""
    found = re.search(rf'<script type="[^"]+" id="{element_id}">(.*?)</script>', page, re.S)
    assert found, f"no script {element_id}"
    return found.group(1)


def floats(page, element_id):
    data = base64.b64decode(script(page, element_id), validate=True)
    return struct.unpack(f"<{len(data) // 4}f", data)


def test_the_page_carries_the_walk_and_every_sample(hills, walk):
    page = run_ok(["preview", walk, "--terrain", hills])
    assert page.startswith("<!doctype html>")
    assert json.loads(script(page, "ff-walk")) == json.loads(walk.read_text())
    meta = json.loads(script(page, "ff-meta"))
    samples = read_ascii_terrain(hills)
    assert meta["samples_total"] == meta["samples_shown"] == len(samples)
    positions = floats(page, "ff-positions")
    assert len(positions) == 3 * len(samples)
    for i in (0, 1, len(samples) // 2, len(samples) - 1):
        assert list(positions[3 * i:3 * i + 3]) == pytest.approx(samples[i][:3], abs=1e-6)
    assert len(base64.b64decode(script(page, "ff-colours"))) == 3 * len(samples)
    assert f"showing all {len(samples)} samples" in page


def test_nothing_is_loaded_from_elsewhere(hills, walk):
    page = run_ok(["preview", walk, "--terrain", hills])
    assert "default-src 'none'" in page, "a CSP refuses anything the page would fetch"
    importmap = re.search(r'<script type="importmap">(.*?)</script>', page, re.S).group(1)
    imports = json.loads(importmap)["imports"]
    assert set(imports) == {"three", "three/addons/controls/OrbitControls.js"}
    assert all(url.startswith("data:text/javascript;base64,") for url in imports.values())
    three = base64.b64decode(imports["three"][len("data:text/javascript;base64,"):])
    assert b"REVISION" in three and b'"160"' in three
    assert re.findall(r"<script[^>]*\bsrc=", page) == []
    assert re.findall(r"<link\b", page) == []


def test_decimated_above_max_samples(hills, walk):
    page = run_ok(["preview", walk, "--terrain", hills, "--max-samples", 1000])
    samples = read_ascii_terrain(hills)
    meta = json.loads(script(page, "ff-meta"))
    assert meta["samples_shown"] == 1000 and meta["samples_total"] == len(samples)
    assert f"showing 1000 of {len(samples)} samples (decimated for display)" in page
    positions = floats(page, "ff-positions")
    assert len(positions) == 3000
    # evenly through the file's order, the first sample first
    for i in (0, 1, 500, 999):
        want = samples[i * len(samples) // 1000][:3]
        assert list(positions[3 * i:3 * i + 3]) == pytest.approx(want, abs=1e-6)


def test_coloured_by_normal(hills, walk):
    page = run_ok(["preview", walk, "--terrain", hills, "--colour", "normal"])
    colours = base64.b64decode(script(page, "ff-colours"))
    samples = read_ascii_terrain(hills)
    for i in (0, 7, len(samples) - 1):
        want = [round((n * 0.5 + 0.5) * 255) for n in samples[i][3:]]
        assert list(colours[3 * i:3 * i + 3]) == pytest.approx(want, abs=1)
    assert json.loads(script(page, "ff-meta"))["colour"] == "normal"


def test_the_same_inputs_make_the_same_page(hills, walk, tmp_path):
    run_ok(["preview", walk, "--terrain", hills, "-o", tmp_path / "a.html"])
    run_ok(["preview", walk, "--terrain", hills, "-o", tmp_path / "b.html"])
    assert (tmp_path / "a.html").read_bytes() == (tmp_path / "b.html").read_bytes()


def test_walk_text_is_kept_inside_its_script(hills, walk, tmp_path):
    data = json.loads(walk.read_text())
    data["warnings"] = ["</script><script>alert(1)</script><!--"]
    spoilt = tmp_path / "spoilt.json"
    spoilt.write_text(json.dumps(data))
    page = run_ok(["preview", spoilt, "--terrain", hills])
    assert "alert(1)" in page and "<script>alert" not in page
    assert json.loads(script(page, "ff-walk"))["warnings"] == data["warnings"]


def test_a_missing_walk_or_terrain(hills, walk, tmp_path):
    code, _, err = run(["preview", tmp_path / "nowhere.json", "--terrain", hills])
    assert code == EXIT_NOINPUT and "nowhere.json" in err
    code, _, err = run(["preview", walk, "--terrain", tmp_path / "none.ffb"])
    assert code == EXIT_NOINPUT and "none.ffb" in err


def test_bad_json_is_named_with_its_line(hills, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{\n  "format": "footfall.walk",\n  "version": 1,,\n}\n')
    code, _, err = run(["preview", bad, "--terrain", hills])
    assert code == EXIT_DATA
    assert re.search(r"bad\.json:3:\d+: ", err), err


def test_a_bad_field_is_named(hills, walk, tmp_path):
    data = json.loads(walk.read_text())
    data["feet"][1]["keys"][2]["pos"] = [1, 2]
    bad = tmp_path / "field.json"
    bad.write_text(json.dumps(data, indent=2))
    code, _, err = run(["preview", bad, "--terrain", hills])
    assert code == EXIT_DATA and "feet[1].keys[2].pos" in err


def test_another_terrain_is_refused_unless_forced(walk, terrain, tmp_path):
    other = terrain("plane", 3, 0.05)
    code, out, err = run(["preview", walk, "--terrain", other, "-o", tmp_path / "x.html"])
    walk_id = json.loads(walk.read_text())["terrain"]
    other_id = terrain_info(other)["id"]
    assert code == EXIT_DATA and walk_id in err and other_id in err and "--force" in err
    assert not (tmp_path / "x.html").exists()
    code, out, err = run(["preview", walk, "--terrain", other, "--force", "-o", tmp_path / "x.html"])
    assert code == EXIT_OK and "warning" in err and other_id in err
    assert (tmp_path / "x.html").read_text().startswith("<!doctype html>")


def test_an_unwritable_output(hills, walk, tmp_path):
    code, _, err = run(["preview", walk, "--terrain", hills, "-o", tmp_path / "no" / "walk.html"])
    assert code == EXIT_CANTCREAT and "walk.html" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, words", [
    ([], "a walk JSON file is required"),
    (["WALK"], "--terrain is required"),
    (["WALK", "--terrain", "T", "--max-samples", "0"], "--max-samples"),
    (["WALK", "--terrain", "T", "--max-samples", "5000001"], "--max-samples"),
    (["WALK", "--terrain", "T", "--colour", "pink"], "'pink' is not one of height, normal"),
    (["WALK", "--terrain", "T", "--bogus"], "--bogus"),
    (["WALK", "EXTRA", "--terrain", "T"], "unexpected argument 'EXTRA'"),
    (["WALK", "--terrain"], "--terrain needs a value"),
    (["WALK", "--terrain", "T", "--rig"], "--rig needs a value"),
    # both from standard input: the second read would find it empty
    (["-", "--terrain", "-"], "the walk and --terrain cannot both be standard input (-)"),
])
def test_usage_errors(args, words):
    code, out, err = run(["preview", *args], input=b"")  # never read: usage comes first
    assert code == EXIT_USAGE and words in err and out == ""


def test_a_natural_template_walk_draws_the_templates_soles(hills, walk):
    # the walk JSON names its rig; for a template, the page takes its sole
    code, page, err = run(["preview", walk, "--terrain", hills])
    assert code == EXIT_OK and err == "", err
    meta = json.loads(script(page, "ff-meta"))
    assert meta["rig"] == rig_facts(json.loads(run_ok(["rig", "template", "biped"])))
    # and the walk's JSON is carried as it is: the rig is the page's, not the walk's
    assert json.loads(script(page, "ff-walk")) == json.loads(walk.read_text())


def test_a_thesis_walk_is_drawn_as_before_unless_a_rig_is_given(hills, thesis_walk):
    page = run_ok(["preview", thesis_walk, "--terrain", hills])
    meta = json.loads(script(page, "ff-meta"))
    assert list(meta) == ["samples_total", "samples_shown", "colour", "height_range"]
    page = run_ok(["preview", thesis_walk, "--terrain", hills, "--rig", "biped"])
    assert json.loads(script(page, "ff-meta"))["rig"]["sole"]["length"] == 0.26


def test_rig_gives_the_walks_own_rig_file(hills, tmp_path):
    # a scaled template keeps the template's name: --rig gives its own sole
    rig = tmp_path / "big.json"
    run_ok(["rig", "template", "biped", "--scale", 1.5, "-o", rig])
    walk = tmp_path / "big_walk.json"
    run_ok(["walk", "--terrain", hills, "--rig", rig, "--steps", 2, "-o", walk])
    page = run_ok(["preview", walk, "--terrain", hills, "--rig", rig])
    assert json.loads(script(page, "ff-meta"))["rig"] == rig_facts(json.loads(rig.read_text()))
    assert json.loads(script(page, "ff-meta"))["rig"]["sole"]["length"] == pytest.approx(0.39)


def test_a_rig_that_is_not_a_template_needs_rig(hills, tmp_path):
    spec = json.loads(run_ok(["rig", "template", "biped"]))
    spec["name"] = "hero"
    rig = tmp_path / "hero.json"
    rig.write_text(json.dumps(spec))
    walk = tmp_path / "hero_walk.json"
    run_ok(["walk", "--terrain", hills, "--rig", rig, "--steps", 2, "-o", walk])
    code, page, err = run(["preview", walk, "--terrain", hills])
    assert code == EXIT_OK and "not a template" in err and "--rig" in err
    assert "rig" not in json.loads(script(page, "ff-meta"))
    page = run_ok(["preview", walk, "--terrain", hills, "--rig", rig])
    assert json.loads(script(page, "ff-meta"))["rig"]["name"] == "hero"


def test_a_rig_of_other_feet_is_refused(hills, walk, tmp_path):
    code, out, err = run(["preview", walk, "--terrain", hills, "--rig", "quadruped",
                          "-o", tmp_path / "x.html"])
    assert code == EXIT_DATA and out == ""
    assert "LH_foot, LF_foot, RH_foot, RF_foot" in err and "L_foot, R_foot" in err
    assert not (tmp_path / "x.html").exists()
    code, _, err = run(["preview", walk, "--terrain", hills, "--rig", tmp_path / "none.json"])
    assert code == EXIT_NOINPUT and "none.json" in err
    bad = tmp_path / "bad_rig.json"
    bad.write_text('{"format": "footfall.rig"}')
    code, _, err = run(["preview", walk, "--terrain", hills, "--rig", bad])
    assert code == EXIT_DATA and "bad_rig.json" in err


def test_help():
    out = run_ok(["preview", "--help"])
    assert out.startswith("footfall preview - ") and "--max-samples" in out and "--rig RIG" in out
