"""Arguments are checked before anything is sent: every walk parameter's
name and type, finiteness, integers of any size, numpy numbers; queries;
the Client's own settings. Numbers read as C's strtod reads them."""

import math

import numpy as np
import pytest

from footfall import Client, FootfallError
from footfall.params import check_queries, walk_params
from footfall.protocol import walk_request
from footfall.strtod import parse_c_double

TERRAIN = "ab" * 32


@pytest.mark.parametrize("params,field", [
    ({"steps": "8"}, "params.steps: expected an integer"),
    ({"steps": 2.5}, "params.steps: expected an integer"),
    ({"steps": True}, "params.steps: expected an integer"),
    ({"steps": -1}, "params.steps: -1 is outside [0, 100000]"),
    ({"frames_per_step": 10 ** 30}, "params.frames_per_step: 1000000000000000000000000000000 "
                                    "does not fit in 64 bits"),
    ({"start_frame": 10 ** 400}, "params.start_frame: is too large for a double"),
    ({"fps": math.nan}, "params.fps: nan is not finite"),
    ({"turn": -math.inf}, "params.turn: -inf is not finite"),
    ({"turn": np.float32("inf")}, "params.turn: inf is not finite"),
    ({"step_length": "1"}, "params.step_length: expected a number"),
    ({"slope_adapt": [1]}, "params.slope_adapt: expected a number"),
    ({"at": (1, 2)}, "params.at: expected [x, y, z]"),
    ({"at": "1,2,3"}, "params.at: expected [x, y, z]"),
    ({"facing": (1, math.nan, 0)}, "params.facing[1]: nan is not finite"),
    ({"up": (0, True, 0)}, "params.up[1]: expected a number"),
    ({"path": []}, "params.path: expected at least one waypoint"),
    ({"path": [(0, 0, 0), (1, 2)]}, "params.path[1]: expected [x, y, z]"),
    ({"path": [(0, 0, 0)] * 10_001}, "params.path: 10001 waypoints, more than the limit"),
    ({"path": 5}, "params.path: expected a list of waypoints"),
    ({"colour": "red"}, "params: 'colour' is not a walk parameter"),
    ({"style": "brisk"}, 'params.style: "brisk" is not one of natural, thesis'),
    ({"style": "THESIS"}, 'params.style: "THESIS" is not one of natural, thesis'),
    ({"style": 'a "b"\n'}, 'params.style: "a ?b??" is not one of natural, thesis'),
    ({"style": "x" * 41}, 'params.style: "' + "x" * 40 + '..." is not one of natural, thesis'),
    ({"style": 0}, "params.style: expected a string, natural or thesis"),
    ({"style": ["natural"]}, "params.style: expected a string, natural or thesis"),
    ({"key_tolerance": "0.001"}, "params.key_tolerance: expected a number"),
    ({"key_tolerance": math.inf}, "params.key_tolerance: inf is not finite"),
])
def test_bad_parameters_are_named(params, field):
    with pytest.raises(FootfallError) as e:
        walk_params(params)
    assert e.value.code in ("bad_request", "too_large") and e.value.message.startswith(field)


def test_every_parameter_in_every_form_encodes():
    params = walk_params(dict(steps=np.int64(40), frames_per_step=10.0, start_frame=2 ** 60,
                              fps=np.float32(30), turn=np.float64(5), max_turn=45,
                              slope_adapt=0.5, at=np.array([1, 2, 3]), facing=[0, 0, 1],
                              up=(np.float32(0), 1, 0), path=np.array([[0, 0, 0], [1, 0, 2]]),
                              step_length=0.35, step_height=None))
    assert params["steps"] == 40 and type(params["steps"]) is int
    assert params["frames_per_step"] == 10 and params["start_frame"] == float(2 ** 60)
    assert "step_height" not in params  # None: not given
    walk_request("job-1", None, TERRAIN, "{}", "json", params)  # every value encodes


@pytest.mark.parametrize("queries,field", [
    ([{"op": ["snap"], "p": [0, 0, 0]}], r"queries\[0\]\.op: '\['snap'\]' is not one of"),
    ([{"op": {"a": 1}}], r"queries\[0\]\.op: .* is not one of"),
    ([{"p": [0, 0, 0]}], r"queries\[0\]\.op: 'None' is not one of"),
    ([{"op": "snap"}], r"queries\[0\]\.p: is missing"),
    ([{"op": "snap", "p": [0, math.nan, 0]}], r"queries\[0\]\.p\[1\]: nan is not finite"),
    ([{"op": "next", "from": [0, 0, 0], "dir": [0, 0, 1], "length": 10 ** 400}],
     r"queries\[0\]\.length: is too large"),
    ([{"op": "normal", "p": [0, 0, 0], "reach": 1}], r"queries\[0\]\.reach: not a field"),
    ([3], r"queries\[0\]: expected a dict"),
    ("snap", r"queries: expected a list"),
])
def test_bad_queries_are_named(queries, field):
    with pytest.raises(FootfallError, match=field):
        check_queries(queries)


@pytest.mark.parametrize("options,field", [
    (dict(timeout=0), "timeout"), (dict(timeout=math.inf), "timeout"),
    (dict(timeout="1"), "timeout"), (dict(retries=-1), "retries"), (dict(retries=1.5), "retries"),
    (dict(in_flight=0), "in_flight"), (dict(client="has space"), "client"),
    (dict(client="x" * 65), "client"), (dict(client=""), "client"),
])
def test_the_clients_settings_are_checked(options, field):
    with pytest.raises(FootfallError) as e:
        Client("tcp://127.0.0.1:1", **options)
    assert e.value.message.startswith(f"{field}: ")


def test_numpy_settings_will_do():
    with Client("tcp://127.0.0.1:1", timeout=np.float64(0.5), retries=np.int64(1),
                in_flight=np.int32(4)) as c:
        assert (c.timeout, c.retries, c.in_flight) == (0.5, 1, 4)


def test_job_ids_are_unique_across_clients_and_processes():
    import subprocess
    import sys
    from conftest import PACKAGE
    ids = set()
    for _ in range(3):
        with Client("tcp://127.0.0.1:1") as c:
            ids |= {c.new_job_id() for _ in range(1000)}
    script = "from footfall import Client\nprint(Client('tcp://127.0.0.1:1').new_job_id())\n"
    for _ in range(2):
        ids.add(subprocess.run([sys.executable, "-c", script], env={"PYTHONPATH": str(PACKAGE)},
                               capture_output=True, check=True, timeout=30).stdout.strip())
    assert len(ids) == 3002


@pytest.mark.parametrize("token,value", [
    (b"24", 24.0), (b" 24", 24.0), (b"\t\n\v\f\r-1.5", -1.5), (b"\r2", 2.0), (b" 0x1p3", 8.0),
    (b" inf", math.inf), (b"24 ", None), (b"  ", None), (b"", None), (b"1_0", None),
    (b" " * 60 + b"1234", None),  # 64 bytes or more: never a number, as in the engine
])
def test_numbers_read_as_strtod_reads_them(token, value):
    assert parse_c_double(token) == value
