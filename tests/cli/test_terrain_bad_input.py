"""Bad terrain files: each one refused with exit 65 (66 when it cannot be
read at all) and a message naming the file and the line, sample or field.

Every reader is exercised through `terrain info`; the same loader serves
walk, query and convert, which are checked on a few of the cases."""

import struct

import pytest

from cli_helpers import (
    EXIT_DATA,
    EXIT_NOINPUT,
    EXIT_OK,
    binary_terrain_bytes,
    run,
    run_ok,
)

GOOD = "0 0 0 0 1 0\n1 0 0 0 1 0\n"

# (name, file text, words the message must hold after "FILE:LINE: ")
ASCII_CASES = [
    ("too_few_columns", GOOD + "1 2 3\n", 3, "expected 6 numbers", "found 3"),
    ("too_many_columns", GOOD + "1 2 3 0 1 0 7\n", 3, "expected 6 numbers", "found 7"),
    ("not_a_number", GOOD + "0 0 x 0 1 0\n", 3, "column 3", "'x' is not a number"),
    ("comma_separated", "0,0,0,0,1,0\n", 1, "column 1", "is not a number"),
    ("nan_coordinate", GOOD + "0 nan 0 0 1 0\n", 3, "y is not finite"),
    ("inf_coordinate", GOOD + "inf 0 0 0 1 0\n", 3, "x is not finite"),
    ("negative_inf", GOOD + "0 0 -inf 0 1 0\n", 3, "z is not finite"),
    ("nan_normal", GOOD + "0 0 0 0 nan 0\n", 3, "ny is not finite"),
    ("inf_normal", GOOD + "0 0 0 inf 0 0\n", 3, "nx is not finite"),
    ("overflowing_number", GOOD + "0 0 0 0 1e400 0\n", 3, "ny is not finite"),
    ("zero_normal", GOOD + "0 0 0 0 0 0\n", 3, "zero length"),
    ("tiny_normal", GOOD + "0 0 0 1e-300 0 0\n", 3, "zero length"),
    ("beyond_coordinate_limit", GOOD + "1e30 0 0 0 1 0\n", 3, "coordinate limit"),
    ("error_after_comments", "# a\n\n# b\n" + GOOD + "0 0 0 0 0 0\n", 6, "zero length"),
]


@pytest.mark.parametrize("case", ASCII_CASES, ids=[c[0] for c in ASCII_CASES])
def test_bad_ascii_line_exits_65_naming_file_and_line(tmp_path, case):
    name, text, line, *words = case
    path = tmp_path / f"{name}.txt"
    path.write_text(text)
    code, out, err = run(["terrain", "info", path])
    assert code == EXIT_DATA
    assert f"{path}:{line}: " in err
    for word in words:
        assert word in err
    assert out == ""


@pytest.mark.parametrize("text", ["", "\n\n  \n", "# only\n# comments\n", "   # x\n\t\n"])
def test_empty_or_comment_only_file_exits_65_saying_no_samples(tmp_path, text):
    path = tmp_path / "empty.txt"
    path.write_text(text)
    code, out, err = run(["terrain", "info", path])
    assert code == EXIT_DATA
    assert str(path) in err and "no samples" in err


def test_line_of_1024_bytes_is_read(tmp_path):
    line = "0 0 0 0 1 0"
    path = tmp_path / "wide.txt"
    path.write_text(line + " " * (1024 - len(line)) + "\n" + "#" * 1024 + "\n")
    assert '"points": 1' in run_ok(["terrain", "info", path])


@pytest.mark.parametrize("where", [1, 3])
def test_line_over_1024_bytes_exits_65_naming_the_line(tmp_path, where):
    lines = ["0 0 0 0 1 0"] * 3
    lines[where - 1] += " " * 1014  # 1025 bytes
    path = tmp_path / "long.txt"
    path.write_text("\n".join(lines) + "\n")
    code, out, err = run(["terrain", "info", path])
    assert code == EXIT_DATA
    assert f"{path}:{where}: line longer than 1024 bytes" in err


def test_a_very_long_line_is_refused_quickly(tmp_path):
    path = tmp_path / "huge.txt"
    path.write_bytes(b"0" * 5_000_000)
    code, out, err = run(["terrain", "info", path])
    assert code == EXIT_DATA
    assert f"{path}:1: line longer" in err


def test_normal_whose_length_overflows_is_normalised_or_refused(tmp_path):
    path = tmp_path / "overflow.txt"
    path.write_text("0 0 0 1e200 1e200 0\n1 0 0 0 1 0\n")
    copy = tmp_path / "copy.txt"
    code, out, err = run(["terrain", "convert", path, copy])
    if code == EXIT_OK:
        first = [line for line in copy.read_text().splitlines() if not line.startswith("#")][0]
        normal = [float(v) for v in first.split()[3:]]
        assert sum(v * v for v in normal) == pytest.approx(1)
    else:
        assert code == EXIT_DATA and f"{path}:1:" in err


# --------------------------------------------------------------------------
# Binary files


@pytest.fixture(scope="module")
def good_binary():
    """The bytes of a valid 100-sample binary terrain."""
    samples = [(x * 0.1, 0, z * 0.1, 0, 1, 0) for z in range(10) for x in range(10)]
    return binary_terrain_bytes(samples)


def _info(tmp_path, data, name="t.ffb"):
    path = tmp_path / name
    path.write_bytes(data)
    code, out, err = run(["terrain", "info", path])
    return path, code, err


def test_the_good_binary_fixture_is_read(tmp_path, good_binary):
    path, code, err = _info(tmp_path, good_binary)
    assert code == EXIT_OK, err


@pytest.mark.parametrize("cut", [4, 15])
def test_binary_cut_in_the_header_exits_65(tmp_path, good_binary, cut):
    path, code, err = _info(tmp_path, good_binary[:cut])
    assert code == EXIT_DATA
    assert f"{path}: truncated binary terrain" in err
    assert f"{cut} of 16 header bytes" in err


@pytest.mark.parametrize("cut", [16, 16 + 24 * 50 + 7, 16 + 24 * 100])
def test_binary_cut_in_the_records_exits_65(tmp_path, good_binary, cut):
    path, code, err = _info(tmp_path, good_binary[:cut])
    assert code == EXIT_DATA
    assert f"{path}: truncated binary terrain" in err
    assert "100 samples" in err


@pytest.mark.parametrize("missing", [1, 31])
def test_binary_cut_in_the_checksum_exits_65(tmp_path, good_binary, missing):
    path, code, err = _info(tmp_path, good_binary[:-missing])
    assert code == EXIT_DATA
    assert f"{path}: truncated binary terrain" in err


def test_binary_with_bytes_after_the_checksum_exits_65(tmp_path, good_binary):
    path, code, err = _info(tmp_path, good_binary + b"\0")
    assert code == EXIT_DATA
    assert f"{path}: oversized binary terrain" in err


@pytest.mark.parametrize("offset", [16, 16 + 24 * 42 + 5, -1, -32])
def test_binary_with_a_flipped_byte_fails_its_checksum(tmp_path, good_binary, offset):
    data = bytearray(good_binary)
    data[offset] ^= 0x10
    path, code, err = _info(tmp_path, bytes(data))
    assert code == EXIT_DATA
    assert f"{path}: checksum mismatch" in err


@pytest.mark.parametrize("version", [0, 2, 65535])
def test_binary_of_an_unknown_version_exits_65_naming_it(tmp_path, version):
    data = binary_terrain_bytes([(0, 0, 0, 0, 1, 0)], version=version)
    path, code, err = _info(tmp_path, data)
    assert code == EXIT_DATA
    assert f"{path}: binary terrain version {version} is not supported" in err


def test_binary_with_undefined_flags_exits_65(tmp_path):
    path, code, err = _info(tmp_path, binary_terrain_bytes([(0, 0, 0, 0, 1, 0)], flags=4))
    assert code == EXIT_DATA
    assert "flags 0x0004" in err


def test_binary_declaring_zero_samples_exits_65(tmp_path):
    path, code, err = _info(tmp_path, binary_terrain_bytes([]))
    assert code == EXIT_DATA
    assert f"{path}: the terrain has no samples" in err


@pytest.mark.parametrize("count", [99, 101, 2**32 + 100, 2**64 - 1])
def test_binary_whose_header_lies_about_the_count_exits_65(tmp_path, good_binary, count):
    data = good_binary[:8] + struct.pack("<Q", count) + good_binary[16:]
    path, code, err = _info(tmp_path, data)
    assert code == EXIT_DATA
    assert str(path) in err and str(count) in err


def test_binary_on_stdin_whose_header_lies_exits_65_without_allocating_it(good_binary):
    # A stream's size is unknown: the records must really arrive.
    data = good_binary[:8] + struct.pack("<Q", 40_000_000) + good_binary[16:]
    code, out, err = run(["terrain", "info", "-"], input=data)
    assert code == EXIT_DATA
    assert "<stdin>: truncated binary terrain" in err and "ends after 101" in err


@pytest.mark.parametrize(
    "bad,words",
    [
        ((float("nan"), 0, 0, 0, 1, 0), "x is not finite"),
        ((0, 0, float("inf"), 0, 1, 0), "z is not finite"),
        ((0, 0, 0, 0, float("-inf"), 0), "ny is not finite"),
        ((0, 0, 0, 0, 0, 0), "zero length"),
        ((0, 3e9, 0, 0, 1, 0), "coordinate limit"),
    ],
    ids=["nan", "inf", "inf_normal", "zero_normal", "far"],
)
def test_binary_with_a_bad_sample_and_a_good_checksum_exits_65_naming_the_sample(
        tmp_path, bad, words):
    samples = [(0, 0, 0, 0, 1, 0)] * 7 + [bad] + [(1, 0, 0, 0, 1, 0)]
    path, code, err = _info(tmp_path, binary_terrain_bytes(samples))
    assert code == EXIT_DATA
    assert f"{path}: sample 7: " in err and words in err


def test_a_file_starting_with_the_magic_is_read_as_binary(tmp_path):
    path, code, err = _info(tmp_path, b"FFTB 0 0 0 1 0\n", name="t.txt")
    assert code == EXIT_DATA
    assert "truncated binary terrain" in err


# --------------------------------------------------------------------------
# Files that cannot be read, and limits


def test_missing_terrain_exits_66_naming_it(tmp_path):
    code, out, err = run(["terrain", "info", tmp_path / "absent.ffb"])
    assert code == EXIT_NOINPUT
    assert f"{tmp_path / 'absent.ffb'}: No such file" in err


def test_directory_as_terrain_exits_66_saying_so(tmp_path):
    code, out, err = run(["terrain", "info", tmp_path])
    assert code == EXIT_NOINPUT
    assert f"{tmp_path}: is a directory" in err


@pytest.mark.parametrize("fixture", ["small_plane", "small_plane_ascii"])
def test_max_points_below_the_count_exits_65_naming_the_limit(request, fixture):
    path = request.getfixturevalue(fixture)
    code, out, err = run(["terrain", "info", path, "--max-points", 1599])
    assert code == EXIT_DATA
    assert str(path) in err and "1599" in err and "limit" in err
    assert run(["terrain", "info", path, "--max-points", 1600])[0] == EXIT_OK


@pytest.mark.parametrize("command", ["walk", "query", "convert"])
def test_every_command_refuses_a_bad_terrain_the_same_way(tmp_path, command):
    path = tmp_path / "bad.txt"
    path.write_text(GOOD + "0 0 nan 0 1 0\n")
    args = {
        "walk": ["walk", "--rig", "biped", "--terrain", path, "-o", tmp_path / "out.json"],
        "query": ["query", "--terrain", path, "-o", tmp_path / "out.json"],
        "convert": ["terrain", "convert", path, tmp_path / "out.json"],
    }[command]
    code, out, err = run(args, input="")
    assert code == EXIT_DATA
    assert f"{path}:3: z is not finite" in err
    assert not (tmp_path / "out.json").exists()


@pytest.mark.parametrize("command", [["walk", "--rig", "biped", "--terrain"],
                                     ["query", "--terrain"]])
def test_every_command_exits_66_for_a_missing_terrain(tmp_path, command):
    code, out, err = run(command + [tmp_path / "absent.ffb"], input="")
    assert code == EXIT_NOINPUT
    assert "absent.ffb" in err


def test_a_number_token_of_64_bytes_or_more_is_not_a_number(tmp_path):
    long_zero = "0." + "0" * 61 + "1"  # 64 bytes
    path = tmp_path / "token.txt"
    path.write_text(GOOD + f"0 {long_zero} 0 0 1 0\n")
    code, out, err = run(["terrain", "info", path])
    assert code == EXIT_DATA
    assert f"{path}:3: column 2: " in err and "is not a number" in err
    path.write_text(GOOD + f"0 {long_zero[:-2]}1 0 0 1 0\n")  # 63 bytes
    assert run(["terrain", "info", path])[0] == EXIT_OK


def test_cr_only_line_ends_are_refused(tmp_path):
    path = tmp_path / "mac.txt"
    path.write_bytes(b"0 0 0 0 1 0\r1 0 0 0 1 0\r")
    code, out, err = run(["terrain", "info", path])
    assert code == EXIT_DATA
    assert f"{path}:1: " in err
