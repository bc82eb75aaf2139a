"""footfall terrain convert: between ASCII and binary, samples, order and
content id unchanged; and the content id as Python computes it."""

import math
import struct

import pytest

from cli_helpers import (
    EXIT_CANTCREAT,
    EXIT_NOINPUT,
    EXIT_OK,
    EXIT_USAGE,
    binary_terrain_bytes,
    content_id,
    read_ascii_terrain,
    read_binary_terrain,
    run,
    run_ok,
    terrain_info,
)


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


@pytest.mark.parametrize("kind", ["hills", "sphere", "bridge"])
def test_ascii_to_binary_to_ascii_keeps_the_id_and_the_samples(tmp_path, terrain, kind):
    original = terrain(kind, 2, 0.1, "txt")
    binary, back = tmp_path / "t.ffb", tmp_path / "back.txt"
    run_ok(["terrain", "convert", original, binary])
    run_ok(["terrain", "convert", binary, back])
    ids = {terrain_info(p)["id"] for p in (original, binary, back)}
    assert len(ids) == 1
    assert read_ascii_terrain(back) == read_ascii_terrain(original)
    assert back.read_bytes() == original.read_bytes()
    _, _, samples, trailer = read_binary_terrain(binary)
    assert trailer.hex() == ids.pop()
    assert samples == [tuple(f32(v) for v in s) for s in read_ascii_terrain(original)]


def test_binary_to_binary_is_byte_identical(tmp_path, small_plane):
    out = tmp_path / "copy.ffb"
    run_ok(["terrain", "convert", small_plane, out])
    assert out.read_bytes() == small_plane.read_bytes()


@pytest.mark.parametrize("fmt,binary", [("binary", True), ("ascii", False)])
def test_convert_format_option_overrides_the_extension(tmp_path, small_plane, fmt, binary):
    out = tmp_path / ("out.txt" if binary else "out.ffb")
    run_ok(["terrain", "convert", small_plane, out, "--format", fmt])
    assert (out.read_bytes()[:4] == b"FFTB") == binary
    assert terrain_info(out)["id"] == terrain_info(small_plane)["id"]


def test_id_of_a_handwritten_terrain_is_blake2b_of_its_canonical_binary(tmp_path):
    # Unit normals are stored as given; others are normalised (in double,
    # then rounded to float32) before the id is taken.
    text = ("# three samples\n"
            "0 0 0 0 1 0\n"
            "1.5 -2.25 3 0 2 0\n"
            "\n"
            "  -1e-3\t4 5   3 0 4  # a comment\n")
    path = tmp_path / "hand.txt"
    path.write_text(text)
    normal = (3 / 5, 0, 4 / 5)
    canonical = [(0, 0, 0, 0, 1, 0), (1.5, -2.25, 3, 0, 1, 0), (-1e-3, 4, 5) + normal]
    canonical = [tuple(f32(v) for v in s) for s in canonical]
    info = terrain_info(path)
    assert info["points"] == 3
    assert info["id"] == content_id(canonical)
    binary = tmp_path / "hand.ffb"
    run_ok(["terrain", "convert", path, binary])
    assert binary.read_bytes() == binary_terrain_bytes(canonical)


def test_binary_with_non_unit_normals_reads_as_the_normalised_cloud(tmp_path):
    raw = [(0, 0, 0, 0, 2, 0), (1, 0, 0, 0, 0, -0.5)]
    path = tmp_path / "raw.ffb"
    path.write_bytes(binary_terrain_bytes(raw))
    canonical = [(0, 0, 0, 0, 1, 0), (1, 0, 0, 0, 0, -1)]
    assert terrain_info(path)["id"] == content_id(canonical)
    out = tmp_path / "canonical.ffb"
    run_ok(["terrain", "convert", path, out])
    assert read_binary_terrain(out)[2] == canonical


def test_crlf_lines_and_a_byte_order_mark_are_read(tmp_path):
    path = tmp_path / "dos.txt"
    path.write_bytes(b"\xef\xbb\xbf0 0 0 0 1 0\r\n1 0 0 0 1 0\r\n")
    assert terrain_info(path)["id"] == content_id([(0, 0, 0, 0, 1, 0), (1, 0, 0, 0, 1, 0)])


def test_a_terrain_read_from_stdin_has_the_same_id(small_plane, small_plane_ascii):
    want = terrain_info(small_plane)["id"]
    for path in (small_plane, small_plane_ascii):
        code, out, err = run(["terrain", "info", "-"], input=path.read_bytes())
        assert code == EXIT_OK, err
        assert f'"id": "{want}"' in out


def test_convert_of_a_missing_file_exits_66_and_writes_nothing(tmp_path):
    code, out, err = run(["terrain", "convert", tmp_path / "absent.txt", tmp_path / "o.ffb"])
    assert code == EXIT_NOINPUT
    assert "absent.txt" in err
    assert not (tmp_path / "o.ffb").exists()


def test_convert_to_an_unwritable_path_exits_73(tmp_path, small_plane):
    code, out, err = run(["terrain", "convert", small_plane, tmp_path / "no" / "o.ffb"])
    assert code == EXIT_CANTCREAT
    assert "o.ffb" in err


def test_convert_with_a_bad_format_exits_64_and_writes_nothing(tmp_path, small_plane):
    code, out, err = run(["terrain", "convert", small_plane, tmp_path / "o", "--format", "xml"])
    assert code == EXIT_USAGE
    assert "--format" in err and "xml" in err
    assert not (tmp_path / "o").exists()


def test_large_coordinates_round_trip_exactly(tmp_path):
    samples = [(1e9, -1e9, 123456.789, 0, 1, 0), (-0.000123, 7e-8, 1e-30, 1, 0, 0),
               (math.pi, math.e, -math.sqrt(2), 0, 0, 1)]
    path = tmp_path / "big.txt"
    path.write_text("".join(" ".join(repr(v) for v in s) + "\n" for s in samples))
    binary, back = tmp_path / "big.ffb", tmp_path / "back.txt"
    run_ok(["terrain", "convert", path, binary])
    run_ok(["terrain", "convert", binary, back])
    canonical = [tuple(f32(v) for v in s) for s in samples]
    assert read_binary_terrain(binary)[2] == canonical
    assert [tuple(f32(v) for v in s) for s in read_ascii_terrain(back)] == canonical
    assert terrain_info(back)["id"] == content_id(canonical)


def test_negative_zero_is_the_same_cloud_as_zero(tmp_path):
    positive = [(0, 0, 0, 0, 1, 0), (1, 0, 0, 0, 0, 1)]
    ascii_path = tmp_path / "negative.txt"
    ascii_path.write_text("-0 0 -0 0 1 -0\n1 -0 0 -0 0 1\n")
    binary_path = tmp_path / "negative.ffb"
    binary_path.write_bytes(binary_terrain_bytes([(-0.0, 0, -0.0, 0, 1, -0.0),
                                                  (1, -0.0, 0, -0.0, 0, 1)]))
    for path in (ascii_path, binary_path):
        assert terrain_info(path)["id"] == content_id(positive)
    out = tmp_path / "canonical.ffb"
    run_ok(["terrain", "convert", ascii_path, out])
    assert out.read_bytes() == binary_terrain_bytes(positive)
