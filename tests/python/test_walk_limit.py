"""The one bound on a walk's angles, shared by the engine and the Python model.

Rotations are unwrapped from key to key, so a walk that keeps turning or
rolling goes past ±360 degrees; the engine keeps every angle within
FF_EULER_LIMIT (engine/ff_rotation.h) and every reader of walks takes any
angle within it (docs/walk-format.md, Rotations). Here footfall.walk's
EULER_LIMIT is the engine's number, and the C reader (`footfall export`) and
footfall.Walk take and refuse exactly the same angles, in the same words.
"""

import json
import re
import shutil
import subprocess

import pytest

from conftest import REPO, footfall
from footfall import FootfallError, Walk
from footfall.walk import EULER_LIMIT

PRINTER = r"""
#include "ff_rotation.h"
#include <stdio.h>
int main (void)
{
    printf ("%d\n", FF_EULER_LIMIT);
    return 0;
}
"""


def test_the_limit_is_the_engines(tmp_path):
    compiler = shutil.which("cc") or shutil.which("gcc")
    if not compiler:
        pytest.skip("needs a C compiler")
    source, program = tmp_path / "limit.c", tmp_path / "limit"
    source.write_text(PRINTER)
    subprocess.run([compiler, "-std=c11", f"-I{REPO / 'engine'}", str(source), "-lm", "-o",
                    str(program)], check=True, capture_output=True, timeout=120)
    engine = int(subprocess.run([str(program)], capture_output=True, text=True, timeout=30,
                                check=True).stdout)
    assert EULER_LIMIT == engine == 36_000_360


@pytest.fixture(scope="module")
def walk_text(terrains):
    """A quadruped turning 30 degrees a step for 200 steps: its heading
    unwinds to 6000 degrees. The thesis style turns every step as asked;
    the natural one turns less where its feet would cross (here to under
    2000 degrees)."""
    return footfall(["walk", "--terrain", terrains["small"], "--rig", "quadruped",
                     "--steps", 200, "--turn", 30, "--style", "thesis"]).stdout


def largest_angle(walk):
    return max(abs(c) for track in walk.tracks() for key in track.keys for c in key.rot)


def test_a_walk_past_a_turn_reads_and_writes_back_in_both(walk_text, tmp_path):
    walk = Walk.from_json(walk_text)
    assert walk.steps_done == 200 and largest_angle(walk) > 5000
    assert walk.to_json().encode() == walk_text
    path = tmp_path / "walk.json"
    path.write_bytes(walk_text)
    assert footfall(["export", path, "--format", "json"]).stdout == walk_text


def at_angle(walk_text, value):
    """The walk with its body's first key's rot set to (value, -value, 0),
    as text written by hand."""
    raw = json.loads(walk_text)
    raw["body"]["keys"][0]["rot"] = [value, -value, 0]
    return json.dumps(raw)


@pytest.mark.parametrize("value,read", [
    (EULER_LIMIT, True),
    (EULER_LIMIT - 0.5, True),
    (EULER_LIMIT + 1, False),        # past it, though it would round to it at float32
    (EULER_LIMIT + 4, False),        # the next float32
    (1e300, False),
    (10 ** 400, False),              # a JSON integer no double holds
])
def test_the_engine_and_the_model_read_the_same_angles(walk_text, tmp_path, value, read):
    text = at_angle(walk_text, value)
    path = tmp_path / "walk.json"
    path.write_text(text)
    engine = footfall(["export", path, "--format", "json"], check=False)
    if read:
        assert engine.returncode == 0, engine.stderr.decode()
        assert Walk.from_json(text).to_json().encode() == engine.stdout
        return
    assert engine.returncode == 65
    with pytest.raises(FootfallError) as e:
        Walk.from_json(text, str(path))
    assert e.value.code == "bad_input"
    if isinstance(value, int) and value > 1e300:
        return  # jansson refuses the integer itself, in its own words
    assert engine.stderr.decode().strip() == f"footfall: {e.value.message}"
    assert e.value.message.endswith(f"body.keys[0].rot[0]: {float(value):.9g} is outside "
                                    f"[-{EULER_LIMIT}, {EULER_LIMIT}]")


def test_the_model_writes_no_angle_its_readers_would_refuse(walk_text):
    walk = Walk.from_json(walk_text)
    key = walk.body.keys[0]
    walk.body.keys[0] = key._replace(rot=(EULER_LIMIT, -EULER_LIMIT, 0))
    assert Walk.from_json(walk.to_json()).body.keys[0].rot == (EULER_LIMIT, -EULER_LIMIT, 0)
    # rounds to the limit at float32, which is what is written
    walk.body.keys[0] = key._replace(rot=(EULER_LIMIT + 1.5, 0, 0))
    assert Walk.from_json(walk.to_json()).body.keys[0].rot[0] == EULER_LIMIT
    walk.body.keys[0] = key._replace(rot=(0, 0, -EULER_LIMIT - 4))
    with pytest.raises(FootfallError) as e:
        walk.to_json()
    assert e.value.code == "bad_input"
    assert re.match(r"walk: body\.keys\[0\]\.rot\[2\]: -36000364 is past ±36000360 degrees",
                    e.value.message), e.value.message


def mutated(walk_text, where, value):
    """The walk with the field at `where` (keys and indices) set to value."""
    raw = json.loads(walk_text)
    node = raw
    for part in where[:-1]:
        node = node[part]
    node[where[-1]] = value
    return json.dumps(raw)


def field_name(where):
    out = ""
    for part in where:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


@pytest.mark.parametrize("where,value,read", [
    (("body", "keys", 0, "pos", 0), 1e9, True),
    (("body", "keys", 0, "pos", 0), 2e9, False),
    (("feet", 0, "keys", 1, "pos", 2), -1e39, False),     # past float32: was taken as -inf
    (("feet", 0, "keys", 1, "pos", 1), 10 ** 400, False),  # no double holds it: struct.error
    (("feet", 1, "keys", 0, "frame"), 5e6, False),
    (("steps", 0, "end", 0), 3e9, False),
    (("steps", 0, "normal_start", 1), 1.5, False),
    (("fps",), 2000, False),
    (("fps",), 0.5, False),
])
def test_the_engine_and_the_model_read_the_same_numbers(walk_text, tmp_path, where, value, read):
    """Every bound of the engine's walk reader (engine/ff_walk_read.c) is the
    model's too, in the same words: a walk one refuses the other refuses,
    and never with an exception other than FootfallError."""
    text = mutated(walk_text, where, value)
    path = tmp_path / "walk.json"
    path.write_text(text)
    engine = footfall(["export", path, "--format", "json"], check=False)
    if read:
        assert engine.returncode == 0, engine.stderr.decode()
        assert Walk.from_json(text).to_json().encode() == engine.stdout
        return
    assert engine.returncode == 65, engine.stderr.decode()
    with pytest.raises(FootfallError) as e:
        Walk.from_json(text, str(path))
    assert e.value.code == "bad_input"
    assert f": {field_name(where)}: " in e.value.message, e.value.message
    if isinstance(value, int) and value > 1e300:
        return  # jansson refuses the integer itself, in its own words
    assert engine.stderr.decode().strip() == f"footfall: {e.value.message}"
