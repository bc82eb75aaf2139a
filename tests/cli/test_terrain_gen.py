"""footfall terrain gen and terrain info: every kind, both formats, and what
info reports, checked against the file as Python reads it."""

import hashlib
import json
import math
import re
import struct

import pytest

from cli_helpers import (
    EXIT_CANTCREAT,
    EXIT_DATA,
    EXIT_OK,
    EXIT_USAGE,
    content_id,
    read_ascii_terrain,
    read_binary_terrain,
    run,
    run_bytes,
    run_ok,
    terrain_info,
)

KINDS = ["plane", "hills", "stairs", "wall", "sphere", "tilted", "bridge"]
SIZE, SEPARATION = 2, 0.05


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """Every kind generated as ASCII (.txt) and binary (.ffb)."""
    directory = tmp_path_factory.mktemp("gen")
    files = {}
    for kind in KINDS:
        for ext in ("txt", "ffb"):
            path = directory / f"{kind}.{ext}"
            run_ok(["terrain", "gen", kind, "--size", SIZE, "--separation", SEPARATION,
                    "-o", path])
            files[kind, ext] = path
    return files


@pytest.fixture(scope="module")
def infos(generated):
    """terrain info of every generated file."""
    return {key: terrain_info(path) for key, path in generated.items()}


@pytest.mark.parametrize("kind", KINDS)
def test_gen_writes_ascii_for_txt_and_binary_for_ffb(generated, kind):
    assert generated[kind, "txt"].read_bytes().startswith(b"# footfall terrain: ")
    assert generated[kind, "ffb"].read_bytes()[:4] == b"FFTB"


@pytest.mark.parametrize("kind", KINDS)
def test_gen_ascii_and_binary_hold_the_same_samples_in_the_same_order(generated, kind):
    ascii_samples = read_ascii_terrain(generated[kind, "txt"])
    version, flags, binary_samples, _ = read_binary_terrain(generated[kind, "ffb"])
    assert (version, flags) == (1, 0)
    assert len(ascii_samples) > 100
    # ASCII numbers are the shortest text that reads back as the same float32
    assert [tuple(f32(v) for v in s) for s in ascii_samples] == binary_samples


@pytest.mark.parametrize("kind", KINDS)
def test_info_reports_id_points_bounds_and_separation_of_the_file(generated, infos, kind):
    samples = read_ascii_terrain(generated[kind, "txt"])
    info = infos[kind, "txt"]
    assert set(info) == {"id", "points", "bounds", "separation"}
    assert re.fullmatch(r"[0-9a-f]{64}", info["id"])
    assert info["id"] == content_id(samples)
    assert info["points"] == len(samples)
    for axis in range(3):
        assert info["bounds"]["min"][axis] == min(s[axis] for s in samples)
        assert info["bounds"]["max"][axis] == max(s[axis] for s in samples)
    assert info["separation"] == pytest.approx(SEPARATION, rel=0.1)


@pytest.mark.parametrize("kind", KINDS)
def test_info_is_the_same_for_the_ascii_and_the_binary_file(infos, kind):
    assert infos[kind, "txt"] == infos[kind, "ffb"]


@pytest.mark.parametrize("kind", KINDS)
def test_binary_trailer_is_the_checksum_and_equals_the_content_id(generated, infos, kind):
    data = generated[kind, "ffb"].read_bytes()
    trailer = data[-32:]
    assert trailer == hashlib.blake2b(data[:-32], digest_size=32).digest()
    assert trailer.hex() == infos[kind, "ffb"]["id"]


@pytest.mark.parametrize("kind", KINDS)
def test_ascii_header_comment_states_count_and_id(generated, infos, kind):
    first = generated[kind, "txt"].read_text().splitlines()[0]
    info = infos[kind, "txt"]
    assert first == f"# footfall terrain: {info['points']} samples, id {info['id']}"


@pytest.mark.parametrize("kind", KINDS)
def test_normals_are_unit_length(generated, kind):
    for s in read_ascii_terrain(generated[kind, "txt"]):
        assert math.sqrt(s[3] ** 2 + s[4] ** 2 + s[5] ** 2) == pytest.approx(1, abs=1e-6)


@pytest.mark.parametrize("kind", ["hills", "sphere"])
def test_gen_is_deterministic_to_the_byte(tmp_path, generated, kind):
    for ext in ("txt", "ffb"):
        again = tmp_path / f"again.{ext}"
        run_ok(["terrain", "gen", kind, "--size", SIZE, "--separation", SEPARATION, "-o", again])
        assert again.read_bytes() == generated[kind, ext].read_bytes()


@pytest.mark.parametrize("kind", KINDS)
def test_kinds_are_centred_on_the_origin_within_the_size(infos, kind):
    info = infos[kind, "ffb"]
    lo, hi = info["bounds"]["min"], info["bounds"]["max"]
    for axis in (0, 2):
        assert lo[axis] == pytest.approx(-hi[axis], abs=SEPARATION)
        if kind != "tilted":  # X by X in its own plane, so wider along world X or Z
            assert -SIZE / 2 - 1e-6 <= lo[axis] and hi[axis] <= SIZE / 2 + 1e-6


def test_plane_has_size_over_separation_squared_samples_at_height_zero(generated):
    samples = read_ascii_terrain(generated["plane", "txt"])
    assert len(samples) == round(SIZE / SEPARATION) ** 2
    assert all(s[1] == 0 and s[3:] == (0, 1, 0) for s in samples)


def test_sphere_samples_lie_on_the_ball_with_outward_normals(generated):
    radius = SIZE / 2
    for s in read_ascii_terrain(generated["sphere", "txt"]):
        r = math.sqrt(s[0] ** 2 + s[1] ** 2 + s[2] ** 2)
        assert r == pytest.approx(radius, rel=1e-5)
        for a in range(3):
            assert s[3 + a] == pytest.approx(s[a] / r, abs=1e-5)


def test_tilted_plane_passes_through_the_origin_facing_its_normal(tmp_path):
    path = tmp_path / "t.txt"
    run_ok(["terrain", "gen", "tilted", "--size", 2, "--separation", 0.1,
            "--normal", "1,1,0", "-o", path])
    n = (1 / math.sqrt(2), 1 / math.sqrt(2), 0)
    for s in read_ascii_terrain(path):
        assert s[3:] == pytest.approx(n, abs=1e-6)
        assert s[0] * n[0] + s[1] * n[1] + s[2] * n[2] == pytest.approx(0, abs=1e-5)


@pytest.mark.parametrize("kind,height", [("wall", 0.7), ("bridge", 0.6)])
def test_height_sets_the_top_of_wall_and_bridge(tmp_path, kind, height):
    path = tmp_path / "k.ffb"
    run_ok(["terrain", "gen", kind, "--size", 2, "--separation", 0.05, "--height", height,
            "-o", path])
    assert terrain_info(path)["bounds"]["max"][1] == pytest.approx(height, abs=0.05)


def test_stairs_rise_in_whole_steps_of_the_height(tmp_path):
    path = tmp_path / "s.txt"
    run_ok(["terrain", "gen", "stairs", "--size", 3, "--separation", 0.05, "--height", 0.2,
            "-o", path])
    heights = {round(s[1], 4) for s in read_ascii_terrain(path) if s[4] > 0.99}
    assert len(heights) >= 3
    for h in heights:
        assert h / 0.2 == pytest.approx(round(h / 0.2), abs=1e-3)


def test_hills_seed_chooses_the_phases(tmp_path):
    ids = []
    for seed in (0, 1, 1):
        path = tmp_path / f"h{len(ids)}.ffb"
        run_ok(["terrain", "gen", "hills", "--size", 2, "--separation", 0.1, "--seed", seed,
                "-o", path])
        ids.append(terrain_info(path)["id"])
    assert ids[0] != ids[1]
    assert ids[1] == ids[2]


@pytest.mark.parametrize("ext,fmt,magic", [("txt", "binary", True), ("ffb", "ascii", False),
                                            ("ffb", "binary", True), ("txt", "ascii", False)])
def test_format_option_overrides_the_extension(tmp_path, ext, fmt, magic):
    path = tmp_path / f"out.{ext}"
    run_ok(["terrain", "gen", "plane", "--size", 1, "--separation", 0.1, "--format", fmt,
            "-o", path])
    assert (path.read_bytes()[:4] == b"FFTB") == magic
    assert terrain_info(path)["points"] == 100


def test_output_dash_writes_the_terrain_to_stdout(tmp_path):
    code, out, err = run_bytes(["terrain", "gen", "plane", "--size", 1, "--separation", 0.1,
                                "--format", "binary", "-o", "-"])
    assert code == EXIT_OK
    file = tmp_path / "x.ffb"
    run_ok(["terrain", "gen", "plane", "--size", 1, "--separation", 0.1, "-o", file])
    assert out == file.read_bytes()


def test_unwritable_output_exits_73_and_leaves_nothing(tmp_path):
    target = tmp_path / "missing" / "t.ffb"
    code, out, err = run(["terrain", "gen", "plane", "--size", 1, "-o", target])
    assert code == EXIT_CANTCREAT
    assert str(target) in err
    assert not (tmp_path / "missing").exists()


def test_output_onto_a_directory_exits_73_and_leaves_no_temporary(tmp_path):
    (tmp_path / "d").mkdir()
    code, out, err = run(["terrain", "gen", "plane", "--size", 1, "--separation", 0.1,
                          "-o", tmp_path / "d"])
    assert code == EXIT_CANTCREAT
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]
    assert list((tmp_path / "d").iterdir()) == []


def test_max_points_below_the_estimate_is_refused_naming_the_limit(tmp_path):
    code, out, err = run(["terrain", "gen", "plane", "--size", 2, "--separation", 0.05,
                          "--max-points", 1000, "-o", tmp_path / "p.ffb"])
    assert code == EXIT_DATA
    assert "1000" in err and "limit" in err
    assert not (tmp_path / "p.ffb").exists()


@pytest.mark.parametrize("kind", KINDS)
def test_max_points_equal_to_the_sample_count_is_enough(tmp_path, infos, kind):
    count = infos[kind, "ffb"]["points"]
    code, out, err = run(["terrain", "gen", kind, "--size", SIZE, "--separation", SEPARATION,
                          "--max-points", count, "-o", tmp_path / "t.ffb"])
    assert code == EXIT_OK, err


@pytest.mark.parametrize(
    "args,option",
    [
        (["plane", "--size", "0"], "--size"),
        (["plane", "--size", "1e9"], "--size"),
        (["plane", "--size", "1", "--separation", "2"], "--separation"),
        (["wall", "--size", "2", "--height", "-1"], "--height"),
        (["stairs", "--size", "2", "--height", "0"], "--height"),
        (["sphere", "--size", "1", "--separation", "0.0001"], "limit"),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else None,
)
def test_out_of_range_gen_options_are_refused_naming_the_option(tmp_path, args, option):
    code, out, err = run(["terrain", "gen", *args, "-o", tmp_path / "x.ffb"])
    assert code in (EXIT_USAGE, EXIT_DATA)
    assert option in err
    assert not (tmp_path / "x.ffb").exists()


@pytest.mark.parametrize("args", [["plane", "--size", "0"], ["plane", "--separation", "0"],
                                  ["wall", "--size", "2", "--height", "-1"]],
                         ids=lambda v: " ".join(v))
def test_out_of_range_gen_option_exits_64_like_walk_options(tmp_path, args):
    code, out, err = run(["terrain", "gen", *args, "-o", tmp_path / "x.ffb"])
    assert code == EXIT_USAGE


@pytest.mark.parametrize("value", ["nan", "inf", "1,2", "x"])
def test_non_finite_or_malformed_gen_numbers_exit_64(tmp_path, value):
    option = "--normal" if "," in value else "--size"
    args = ["tilted", option, value] if option == "--normal" else ["plane", option, value]
    code, out, err = run(["terrain", "gen", *args, "-o", tmp_path / "x.ffb"])
    assert code == EXIT_USAGE
    assert option in err


def test_tilted_with_a_zero_normal_is_refused(tmp_path):
    code, out, err = run(["terrain", "gen", "tilted", "--size", 1, "--separation", 0.25,
                          "--normal", "0,0,0", "-o", tmp_path / "t.txt"])
    assert code in (EXIT_USAGE, EXIT_DATA)
    assert "--normal" in err


def test_info_output_option_writes_the_json_to_a_file(tmp_path, small_plane):
    out = tmp_path / "info.json"
    code, stdout, err = run(["terrain", "info", small_plane, "-o", out])
    assert code == EXIT_OK and stdout == ""
    assert json.loads(out.read_text()) == terrain_info(small_plane)
