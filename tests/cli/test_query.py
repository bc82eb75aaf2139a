"""footfall query: one answer a line, in order; error answers naming the
line; and snap checked against a brute-force nearest sample in Python."""

import json
import math
import struct
import random
import re
import select
import subprocess

import pytest

import cli_helpers
from cli_helpers import (
    EXIT_CANTCREAT,
    EXIT_DATA,
    EXIT_NOINPUT,
    EXIT_OK,
    TIMEOUT,
    check_outcome,
    read_ascii_terrain,
    run,
    run_bytes,
)

ANSWER = re.compile(r'\{"index":\d+,"point":\[[^\[\]]+\],"normal":\[[^\[\]]+\]\}')
ERROR = re.compile(r'\{"error":"line (\d+): .*","code":"(bad_request|no_foothold|too_large)"\}')


def snap(p):
    return json.dumps({"op": "snap", "p": p})


def query(terrain_path, lines, *options):
    """Run the queries (a list of lines); returns (code, answer lines, stderr)."""
    text = "".join(line + "\n" for line in lines)
    code, out, err = run(["query", "--terrain", terrain_path, *options], input=text)
    assert out.endswith("\n") or out == ""
    return code, out.splitlines(), err


@pytest.fixture(scope="module")
def hills(terrain):
    """Small rolling hills (400 samples, ASCII) and their samples."""
    path = terrain("hills", 2, 0.1, "txt")
    return path, read_ascii_terrain(path)


def test_snap_next_and_normal_are_answered_in_order_one_line_each(fine_plane):
    lines = [snap([0.1, 0.5, 0.1]),
             '{"op":"next","from":[0,0,0],"dir":[0,0,1],"length":0.5}',
             '{"op":"normal","p":[0.3,0,0.3]}',
             snap([-1.5, -3, 1.5])]
    code, answers, err = query(fine_plane, lines)
    assert code == EXIT_OK, err
    assert len(answers) == 4
    for answer in answers:
        assert ANSWER.fullmatch(answer), answer
        assert set(json.loads(answer)) == {"index", "point", "normal"}
    points = [json.loads(a)["point"] for a in answers]
    assert points[0] == pytest.approx([0.1, 0, 0.1], abs=0.011)
    assert points[1] == pytest.approx([0, 0, 0.5], abs=0.011)
    assert points[2] == pytest.approx([0.3, 0, 0.3], abs=0.011)
    assert points[3] == pytest.approx([-1.5, 0, 1.5], abs=0.011)
    assert all(json.loads(a)["normal"] == [0, 1, 0] for a in answers)


def test_answer_index_names_the_sample_in_the_terrain_file(hills):
    path, samples = hills
    code, answers, err = query(path, [snap(list(s[:3])) for s in samples[::37]])
    assert code == EXIT_OK
    for answer, i in zip(answers, range(0, len(samples), 37)):
        hit = json.loads(answer)
        assert hit["index"] == i
        assert tuple(hit["point"]) == samples[i][:3]
        assert tuple(hit["normal"]) == samples[i][3:]


def _f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


def _nearest(samples, p):
    # The engine's arithmetic: double differences from float32 points,
    # dx*dx + dy*dy + dz*dz; ties go to the lower index. The ASCII file holds
    # the shortest decimals of float32 values: read back as doubles they are
    # not those values, so round them to float32 first, as the engine does.
    best, best_d2 = -1, math.inf
    for i, s in enumerate(samples):
        dx, dy, dz = _f32(s[0]) - p[0], _f32(s[1]) - p[1], _f32(s[2]) - p[2]
        d2 = dx * dx + dy * dy + dz * dz
        if d2 < best_d2:
            best, best_d2 = i, d2
    return best


@pytest.mark.parametrize("kind", ["hills", "sphere", "bridge"])
def test_snap_equals_brute_force_nearest_sample(terrain, kind):
    path = terrain(kind, 2, 0.1, "txt")
    samples = read_ascii_terrain(path)
    rng = random.Random(20050101)
    points = [[rng.uniform(-1.3, 1.3) for _ in range(3)] for _ in range(300)]
    points += [[rng.uniform(-50, 50) for _ in range(3)] for _ in range(50)]  # far away
    points += [[1e6, -1e6, 3e5], [0, 1e-3, 0]]
    code, answers, err = query(path, [snap(p) for p in points])
    assert code == EXIT_OK, err
    assert len(answers) == len(points)
    for p, answer in zip(points, answers):
        want = _nearest(samples, p)
        assert json.loads(answer)["index"] == want, f"snap {p}"


def test_snap_at_the_centre_of_a_sphere_is_the_nearest_sample(terrain):
    path = terrain("sphere", 2, 0.1, "txt")
    samples = read_ascii_terrain(path)
    code, answers, err = query(path, [snap([0, 0, 0]), snap([1e-7, 0, 0])])
    assert code == EXIT_OK
    assert [json.loads(a)["index"] for a in answers] == [
        _nearest(samples, [0, 0, 0]), _nearest(samples, [1e-7, 0, 0])]


def test_snap_ties_go_to_the_lower_index(terrain):
    # A plane at 0.25: every point midway between samples is an exact tie.
    path = terrain("plane", 2, 0.25, "txt")
    samples = read_ascii_terrain(path)
    points = [[x, 0.5, z] for x in (-0.5, 0, 0.5) for z in (-0.25, 0, 0.25)]
    code, answers, err = query(path, [snap(p) for p in points])
    assert code == EXIT_OK
    for p, answer in zip(points, answers):
        tied = [i for i, s in enumerate(samples)
                if math.isclose(math.dist(s[:3], p), min(math.dist(t[:3], p) for t in samples))]
        assert len(tied) >= 2
        assert json.loads(answer)["index"] == min(tied)


def test_normal_answers_the_nearest_sample_with_a_unit_normal(hills):
    path, samples = hills
    rng = random.Random(7)
    points = [[rng.uniform(-0.9, 0.9), 0.3, rng.uniform(-0.9, 0.9)] for _ in range(40)]
    code, normals, err = query(path, ['{"op":"normal","p":%s}' % json.dumps(p) for p in points])
    code2, snaps, err2 = query(path, [snap(p) for p in points])
    assert code == code2 == EXIT_OK
    for n, s in zip(normals, snaps):
        n, s = json.loads(n), json.loads(s)
        assert (n["index"], n["point"]) == (s["index"], s["point"])
        assert math.hypot(*n["normal"]) == pytest.approx(1, abs=1e-6)
        assert n["normal"][1] > 0.9  # gentle hills face up
        assert sum(a * b for a, b in zip(n["normal"], s["normal"])) > 0.95  # smoothed, not far


def test_next_lands_about_length_ahead_along_dir(fine_plane):
    lines = ['{"op":"next","from":[0,0,0],"dir":%s,"length":0.6}' % json.dumps(d)
             for d in ([0, 0, 1], [1, 0, 0], [-1, 0, -1], [0, 5, 1])]
    code, answers, err = query(fine_plane, lines)
    assert code == EXIT_OK
    for line, answer in zip(lines, answers):
        d = json.loads(line)["dir"]
        flat = math.hypot(d[0], d[2])
        want = [0.6 * d[0] / flat, 0, 0.6 * d[2] / flat]
        assert json.loads(answer)["point"] == pytest.approx(want, abs=0.03)


def test_next_honours_reach_and_max_angle(terrain):
    wall = terrain("wall", 2, 0.05, "ffb")
    lines = ['{"op":"next","from":[0,0,-0.5],"dir":[0,0,1],"length":0.6}',
             '{"op":"next","from":[0,0,-0.5],"dir":[0,0,1],"length":0.6,"max_angle":10}',
             '{"op":"next","from":[0,0,-0.5],"dir":[0,0,1],"length":0.6,"reach":0.01}']
    code, answers, err = query(wall, lines)
    assert code == EXIT_DATA
    first, flat, none = (json.loads(a) for a in answers)
    assert first["normal"] == pytest.approx([0, 0, -1], abs=1e-6)  # onto the wall's face
    assert flat["normal"] == [0, 1, 0]                               # only the floor
    assert none["code"] == "no_foothold" and none["error"].startswith("line 3: ")


BAD_LINES = [
    ("garbage", "not JSON"),
    ("[1,2,3]", "a query must be a JSON object"),
    ('{"p":[0,0,0]}', '"op" is missing'),
    ('{"op":"fly","p":[0,0,0]}', "'fly' is not one of snap, next, normal"),
    ('{"op":"snap"}', '"p" is missing'),
    ('{"op":"snap","p":[1,2]}', '"p" must be an array of 3 numbers'),
    ('{"op":"snap","p":[1,"2",3]}', '"p"[1] must be a number'),
    ('{"op":"snap","p":[0,0,0],"q":1}', '"q" is not a field of this query'),
    ('{"op":"snap","p":[1e13,0,0]}', "query limit"),
    ('{"op":"snap","p":[1e400,0,0]}', "not JSON"),
    ('{"op":"snap","p":[0,0,0],"p":[1,1,1]}', "duplicate"),
    ('{"op":"next","from":[0,0,0],"dir":[0,0,1]}', '"length" is missing'),
    ('{"op":"next","from":[0,0,0],"dir":[0,0,1],"length":0}', "length must be positive"),
    ('{"op":"next","from":[0,0,0],"dir":[0,0,0],"length":1}', "dir has zero length"),
    ('{"op":"next","from":[0,0,0],"dir":[0,1,0],"length":1}', "parallel to the surface normal"),
    ('{"op":"next","from":[0,0,0],"dir":[0,0,1],"length":1,"max_angle":181}', "max_angle"),
    ('{"op":"snap","p":[0,0,0]} trailing', "not JSON"),
]


@pytest.mark.parametrize("line,words", BAD_LINES, ids=[w for _, w in BAD_LINES])
def test_bad_line_gets_an_error_answer_naming_the_line_and_the_batch_goes_on(fine_plane, line,
                                                                             words):
    code, answers, err = query(fine_plane, [snap([0, 0, 0]), line, snap([1, 0, 1])])
    assert code == EXIT_DATA
    assert len(answers) == 3
    assert ANSWER.fullmatch(answers[0]) and ANSWER.fullmatch(answers[2])
    match = ERROR.fullmatch(answers[1])
    assert match, answers[1]
    assert match.group(1) == "2"
    error = json.loads(answers[1])
    assert list(error) == ["error", "code"]
    assert words in error["error"]
    assert "1 of 3 queries failed" in err


def test_all_bad_lines_in_one_batch_are_each_answered(fine_plane):
    lines = [line for line, _ in BAD_LINES]
    code, answers, err = query(fine_plane, lines)
    assert code == EXIT_DATA
    assert [int(ERROR.fullmatch(a).group(1)) for a in answers] == list(range(1, len(lines) + 1))


def test_blank_lines_are_skipped_but_counted(fine_plane):
    text = "\n   \n" + snap([0, 0, 0]) + "\n\t\r\n\nnope\n\n"
    code, out, err = run(["query", "--terrain", fine_plane], input=text)
    assert code == EXIT_DATA
    answers = out.splitlines()
    assert len(answers) == 2
    assert ANSWER.fullmatch(answers[0])
    assert json.loads(answers[1])["error"].startswith("line 6: ")


def test_only_blank_lines_answer_nothing_and_exit_0(fine_plane):
    code, out, err = run(["query", "--terrain", fine_plane], input="\n \n\t\n")
    assert (code, out) == (EXIT_OK, "")


def test_last_line_without_a_newline_is_answered(fine_plane):
    code, out, err = run(["query", "--terrain", fine_plane], input=snap([0, 0, 0]))
    assert code == EXIT_OK
    assert ANSWER.fullmatch(out.rstrip("\n"))


def test_crlf_lines_are_answered(fine_plane):
    code, out, err = run(["query", "--terrain", fine_plane],
                         input=snap([0, 0, 0]) + "\r\n" + snap([1, 0, 1]) + "\r\n")
    assert code == EXIT_OK
    assert len(out.splitlines()) == 2


def test_input_file_and_stdin_give_the_same_answers(tmp_path, fine_plane):
    lines = [snap([0.05 * i, 0, -0.03 * i]) for i in range(20)] + ["bad"]
    path = tmp_path / "q.jsonl"
    path.write_text("\n".join(lines) + "\n")
    from_file = run(["query", "--terrain", fine_plane, "--input", path])
    from_stdin = run(["query", "--terrain", fine_plane], input=path.read_text())
    from_dash = run(["query", "--terrain", fine_plane, "--input", "-"], input=path.read_text())
    assert from_file == from_stdin == from_dash
    assert from_file[0] == EXIT_DATA and len(from_file[1].splitlines()) == 21


def test_output_option_writes_the_answers_to_a_file(tmp_path, fine_plane):
    out = tmp_path / "a.jsonl"
    code, stdout, err = run(["query", "--terrain", fine_plane, "-o", out], input=snap([0, 0, 0]))
    assert code == EXIT_OK and stdout == ""
    assert ANSWER.fullmatch(out.read_text().rstrip("\n"))


def test_missing_input_file_exits_66(tmp_path, fine_plane):
    code, out, err = run(["query", "--terrain", fine_plane, "--input", tmp_path / "none.jsonl"])
    assert code == EXIT_NOINPUT
    assert "none.jsonl" in err


def test_directory_as_input_exits_66(tmp_path, fine_plane):
    code, out, err = run(["query", "--terrain", fine_plane, "--input", tmp_path])
    assert code == EXIT_NOINPUT


def test_unwritable_output_exits_73(tmp_path, fine_plane):
    code, out, err = run(["query", "--terrain", fine_plane, "-o", tmp_path / "no" / "a.jsonl"],
                         input=snap([0, 0, 0]))
    assert code == EXIT_CANTCREAT


def test_full_stdout_exits_73(fine_plane):
    with open("/dev/full", "wb") as full:
        code, out, err = run_bytes(["query", "--terrain", fine_plane],
                                   input=(snap([0, 0, 0]) + "\n").encode(), stdout=full)
    assert code == EXIT_CANTCREAT


def _padded_snap(length):
    line = snap([0, 0, 0])
    return line[:-1] + " " * (length - len(line)) + "}"


def test_a_line_of_65536_bytes_is_answered(fine_plane):
    code, answers, err = query(fine_plane, [_padded_snap(65536), snap([1, 0, 1])])
    assert code == EXIT_OK, err
    assert all(ANSWER.fullmatch(a) for a in answers)


@pytest.mark.parametrize("length", [65537, 70000, 1_000_000])
def test_an_overlong_line_gets_an_error_answer_and_the_batch_goes_on(fine_plane, length):
    code, answers, err = query(fine_plane, [snap([0, 0, 0]), _padded_snap(length),
                                            snap([1, 0, 1])])
    assert code == EXIT_DATA
    assert len(answers) == 3
    assert ANSWER.fullmatch(answers[0]) and ANSWER.fullmatch(answers[2])
    assert ERROR.fullmatch(answers[1]).group(1) == "2"


def test_an_overlong_line_is_answered_too_large_naming_the_limit(fine_plane):
    code, answers, err = query(fine_plane, [_padded_snap(70000)])
    error = json.loads(answers[0])
    assert error["code"] == "too_large"
    assert "65536" in error["error"]


@pytest.mark.parametrize("line", ['{"op":"a%s","p":[0,0,0]}' % ("é" * 30),
                                  '{"a%s":1,"op":"snap","p":[0,0,0]}' % ("é" * 40)],
                         ids=["op", "key"])
def test_error_answers_are_valid_utf8_json(fine_plane, line):
    code, out, err = run_bytes(["query", "--terrain", fine_plane],
                               input=(line + "\n").encode("utf-8"))
    assert code == EXIT_DATA
    answer = json.loads(out.decode("utf-8"))
    assert answer["code"] == "bad_request"


def test_nul_and_invalid_utf8_bytes_get_error_answers(fine_plane):
    lines = [b'{"op":"sn\x00ap","p":[0,0,0]}', b'{"op":"\xff","p":[0,0,0]}',
             b"\x00\x00\x00", snap([0, 0, 0]).encode()]
    code, out, err = run_bytes(["query", "--terrain", fine_plane],
                               input=b"\n".join(lines) + b"\n")
    assert code == EXIT_DATA
    answers = out.decode("utf-8").splitlines()
    assert len(answers) == 4
    assert [json.loads(a).get("code") for a in answers[:3]] == ["bad_request"] * 3
    assert ANSWER.fullmatch(answers[3])


def test_many_queries_in_one_batch(fine_plane):
    rng = random.Random(1)
    lines = [snap([rng.uniform(-2, 2), 0, rng.uniform(-2, 2)]) for _ in range(5000)]
    code, answers, err = query(fine_plane, lines)
    assert code == EXIT_OK
    assert len(answers) == 5000
    for line, answer in zip(lines[::250], answers[::250]):
        p = json.loads(line)["p"]
        assert json.loads(answer)["point"] == pytest.approx([p[0], 0, p[2]], abs=0.0142)


def test_max_points_below_the_terrain_is_refused_naming_the_limit(fine_plane):
    code, out, err = run(["query", "--terrain", fine_plane, "--max-points", 39999], input="")
    assert code == EXIT_DATA
    assert "39999" in err


def test_answers_come_back_one_by_one_on_a_pipe(fine_plane):
    # A program may write a query and wait for its answer before the next.
    process = subprocess.Popen([str(cli_helpers.FOOTFALL), "query", "--terrain", str(fine_plane)],
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE)
    try:
        for p in ([0, 0, 0], [1, 0, 1]):
            process.stdin.write((snap(p) + "\n").encode())
            process.stdin.flush()
            ready, _, _ = select.select([process.stdout], [], [], TIMEOUT)
            assert ready, "no answer before the input was closed"
            answer = process.stdout.readline().decode()
            assert json.loads(answer)["point"] == pytest.approx([p[0], 0, p[2]], abs=0.011)
        process.stdin.close()
        code = process.wait(timeout=TIMEOUT)
        err = process.stderr.read().decode()
        check_outcome(["query"], code, err)
        assert code == EXIT_OK
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
