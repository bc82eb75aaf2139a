"""Robustness: mutated and degenerate inputs of every kind. Whatever comes
in, footfall exits with one of 0/64/65/66/70/73, never by a signal, and
(under FOOTFALL_BIN=build/san/bin/footfall) with no AddressSanitizer or
UBSan report -- `run` checks all of that on every call. Here each case also
checks that a refusal says who refused and that an acceptance is well formed.

The mutations are pseudo-random with fixed seeds, so a failure reproduces."""

import hashlib
import json
import random
import struct

import pytest

from cli_helpers import EXIT_DATA, EXIT_NOINPUT, EXIT_OK, binary_terrain_bytes, run, run_bytes

GOOD_ASCII = "".join(f"{x * 0.1:g} {0.01 * x * z:g} {z * 0.1:g} 0 1 0\n"
                     for z in range(12) for x in range(12))
TOKENS = [b"nan", b"-inf", b"1e999", b"0x1p3", b"#", b"\t", b"\r", b"\0", b"\xff\xfe", b"-",
          b"1e-320", b"9" * 400, b" ", b"\n", b"+", b".", b"e5", b"FFTB", b"\xef\xbb\xbf"]


def mutate(data, rng, rounds=3):
    data = bytearray(data)
    for _ in range(rng.randint(1, rounds)):
        what = rng.random()
        at = rng.randrange(len(data) + 1)
        if what < 0.3 and data:
            data[min(at, len(data) - 1)] = rng.randrange(256)
        elif what < 0.55:
            data[at:at] = rng.choice(TOKENS)
        elif what < 0.75:
            del data[at:at + rng.randint(1, 40)]
        elif what < 0.9:
            data = data[:at]
        else:
            data[at:at] = data[:rng.randint(0, 200)]
    return bytes(data)


def assert_refusal_or_info(code, out, err, name):
    if code == EXIT_OK:
        info = json.loads(out)
        assert info["points"] >= 1 and len(info["id"]) == 64
    else:
        assert code == EXIT_DATA, err
        assert err.startswith("footfall: ") and name in err


@pytest.mark.parametrize("seed", range(2))
def test_mutated_ascii_terrains_are_read_or_refused_cleanly(tmp_path, seed):
    rng = random.Random(seed)
    for case in range(8):
        path = tmp_path / f"m{case}.txt"
        path.write_bytes(mutate(GOOD_ASCII.encode(), rng))
        code, out, err = run(["terrain", "info", path])
        assert_refusal_or_info(code, out, err, str(path))


@pytest.mark.parametrize("seed", range(2))
def test_mutated_binary_terrains_with_valid_checksums_are_read_or_refused_cleanly(tmp_path,
                                                                                   seed):
    rng = random.Random(100 + seed)
    samples = [(x * 0.1, 0, z * 0.1, 0, 1, 0) for z in range(8) for x in range(8)]
    for case in range(6):
        body = bytearray(binary_terrain_bytes(samples)[:-32])
        for _ in range(rng.randint(1, 6)):
            at = rng.randrange(4, len(body))
            body[at] = rng.randrange(256)
        if rng.random() < 0.3:  # a lying count
            body[8:16] = struct.pack("<Q", rng.choice([0, 1, 63, 65, 2**31, 2**64 - 1]))
        data = bytes(body) + hashlib.blake2b(bytes(body), digest_size=32).digest()
        path = tmp_path / f"b{case}.ffb"
        path.write_bytes(data)
        code, out, err = run(["terrain", "info", path])
        assert_refusal_or_info(code, out, err, str(path))


def test_random_float_bit_patterns_as_samples(tmp_path):
    rng = random.Random(7)
    specials = [0x7FC00000, 0x7F800000, 0xFF800000, 0x00000001, 0x80000000, 0x7F7FFFFF,
                0x4E6E6B28, 0xCE6E6B29]  # nan, inf, -inf, subnormal, -0, max, 1e9, <-1e9
    for case in range(5):
        words = [rng.choice(specials) if rng.random() < 0.3 else rng.getrandbits(32)
                 for _ in range(6 * 4)]
        body = b"FFTB" + struct.pack("<HHQ", 1, 0, 4) + struct.pack("<24I", *words)
        path = tmp_path / f"f{case}.ffb"
        path.write_bytes(body + hashlib.blake2b(body, digest_size=32).digest())
        code, out, err = run(["terrain", "info", path])
        assert_refusal_or_info(code, out, err, str(path))


@pytest.mark.parametrize("seed", range(3))
def test_mutated_rigs_are_loaded_or_refused_cleanly(tmp_path, small_plane, seed):
    rng = random.Random(200 + seed)
    template = run(["rig", "template", ["biped", "hexapod", "spider"][seed]])[1].encode()
    for case in range(4):
        path = tmp_path / f"r{case}.json"
        path.write_bytes(mutate(template, rng, rounds=2))
        code, out, err = run(["walk", "--terrain", small_plane, "--rig", path, "--steps", 2])
        if code == EXIT_OK:
            assert json.loads(out)["format"] == "footfall.walk"
        else:
            assert code == EXIT_DATA, err
            assert f"footfall: {path}" in err


def test_rigs_with_odd_but_valid_values_walk_or_are_refused_cleanly(tmp_path, fine_plane):
    rng = random.Random(300)
    for case in range(6):
        feet = [{"name": f"f{i}", "rest": [rng.uniform(-2, 2), rng.uniform(-1, 1),
                                          rng.uniform(-2, 2)],
                 "group": f"g{rng.randrange(3)}"} for i in range(rng.randint(1, 12))]
        rig = {"body": {"pivot": [rng.uniform(-3, 3) for _ in range(3)]}, "feet": feet,
               "forward": [rng.uniform(-1, 1) for _ in range(3)],
               "up": [rng.uniform(-1, 1) for _ in range(3)],
               "step_length": rng.choice([1e-6, 0.01, 0.3, 5, 1000]),
               "step_height": rng.choice([0, 0.1, 50]),
               "max_angle": rng.choice([0, 45, 180]),
               "body_mode": rng.choice(["upright", "aligned"])}
        path = tmp_path / f"odd{case}.json"
        path.write_text(json.dumps(rig))
        code, out, err = run(["walk", "--terrain", fine_plane, "--rig", path, "--steps", 4])
        if code == EXIT_OK:
            walk = json.loads(out)
            assert len(walk["feet"]) == len(feet)
        else:
            assert code == EXIT_DATA, err
            assert f"footfall: {path}" in err


def test_random_walk_parameters_never_crash(terrain):
    rng = random.Random(400)
    kinds = [terrain(k, 3, 0.05) for k in ("hills", "stairs", "wall", "sphere", "bridge")]
    for case in range(8):
        args = ["walk", "--terrain", rng.choice(kinds),
                "--rig", rng.choice(["biped", "quadruped", "hexapod", "spider"]),
                "--steps", rng.choice([0, 1, 5, 13]),
                "--format", rng.choice(["json", "mel", "anim", "csv", "svg"])]
        if rng.random() < 0.5:
            args += ["--turn", rng.uniform(-180, 180)]
        if rng.random() < 0.4:
            args += ["--step-length", rng.choice([1e-9, 0.05, 0.7, 30])]
        if rng.random() < 0.3:
            args += ["--slope-adapt", rng.uniform(0, 10)]
        if rng.random() < 0.4:
            args += ["--at", ",".join(f"{rng.uniform(-5, 5):g}" for _ in range(3))]
        if rng.random() < 0.4:
            args += ["--facing", ",".join(f"{rng.uniform(-1, 1):g}" for _ in range(3)),
                     "--up", ",".join(f"{rng.uniform(-1, 1):g}" for _ in range(3))]
        code, out, err = run(args)
        if code == EXIT_OK:
            assert out
        else:
            assert code in (64, 65), err
            assert err.startswith("footfall")


def test_degenerate_terrains_walk_and_answer_queries(tmp_path):
    terrains = {
        "one": "0 0 0 0 1 0\n",
        "duplicates": "1 2 3 0 1 0\n" * 3000,
        "far_apart": "-1e9 0 -1e9 0 1 0\n1e9 0 1e9 0 1 0\n0 0 0 0 1 0\n",
        "vertical_line": "".join(f"0 {i * 0.01:g} 0 1 0 0\n" for i in range(500)),
        "outlier": GOOD_ASCII + "5e8 5e8 5e8 0 1 0\n",
        "ceiling": "".join(f"{x * 0.05:g} 1 {z * 0.05:g} 0 -1 0\n"
                           for z in range(-20, 20) for x in range(-20, 20)),
    }
    queries = "\n".join([
        '{"op":"snap","p":[0,0,0]}',
        '{"op":"next","from":[0,0,0],"dir":[0,0,1],"length":1}',
        '{"op":"normal","p":[1,1,1]}',
        '{"op":"next","from":[1e11,-1e11,0],"dir":[1,1,1],"length":1e11,"reach":1e12}',
    ]) + "\n"
    for name, text in terrains.items():
        path = tmp_path / f"{name}.txt"
        path.write_text(text)
        code, out, err = run(["query", "--terrain", path], input=queries)
        assert code in (EXIT_OK, EXIT_DATA)
        assert len(out.splitlines()) == 4
        assert all("index" in json.loads(a) or "error" in json.loads(a) for a in out.splitlines())
        rigs = ("biped", "spider") if name in ("one", "duplicates", "ceiling") else ("hexapod",)
        for rig in rigs:
            code, out, err = run(["walk", "--terrain", path, "--rig", rig, "--steps", 4])
            assert code == EXIT_OK, err
            walk = json.loads(out)
            assert walk["steps_done"] == 4 or walk["warnings"]


def test_query_garbage_is_answered_line_for_line(fine_plane):
    rng = random.Random(500)
    seeds = [b'{"op":"snap","p":[0,0,0]}',
             b'{"op":"next","from":[0,0,0],"dir":[0,0,1],"length":0.3,"reach":1,"max_angle":90}',
             b'{"op":"normal","p":[0.5,1,0.5]}']
    lines = []
    for _ in range(400):
        line = mutate(rng.choice(seeds), rng, rounds=2).replace(b"\n", b" ")
        lines.append(line)
    code, out, err = run_bytes(["query", "--terrain", fine_plane], input=b"\n".join(lines) + b"\n")
    assert code in (EXIT_OK, EXIT_DATA)
    answered = [line for line in lines if line.strip(b" \t\r")]
    answers = out.split(b"\n")[:-1]
    assert len(answers) == len(answered)
    for answer in answers:
        assert answer.startswith(b'{"index":') or answer.startswith(b'{"error":"line ')


@pytest.mark.parametrize("seed", range(1))
def test_mutated_path_files_are_followed_or_refused_cleanly(tmp_path, biped_plane, seed):
    rng = random.Random(600 + seed)
    good = b'{"waypoints": [[0, 0, 0], [0, 0, 2.5], [1.5, 0.2, 3], [-2, 0, 1]]}'
    for case in range(5):
        path = tmp_path / f"p{case}.json"
        path.write_bytes(mutate(good, rng, rounds=2))
        code, out, err = run(["walk", "--terrain", biped_plane, "--rig", "biped",
                              "--path", path, "--steps", 12])
        if code == EXIT_OK:
            assert json.loads(out)["steps_done"] <= 12
        else:
            assert code == EXIT_DATA, err
            assert str(path) in err or "path[" in err


def test_random_bytes_as_meshes_are_refused_cleanly(tmp_path):
    rng = random.Random(700)
    for ext in ("obj", "stl", "ply", "gltf"):
        path = tmp_path / f"noise.{ext}"
        path.write_bytes(bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 3000))))
        code, out, err = run(["terrain", "import", path, "--separation", 0.1,
                              "-o", tmp_path / "t.txt"])
        assert code in (EXIT_DATA, EXIT_NOINPUT) and "noise" in err
        assert not (tmp_path / "t.txt").exists()


def test_mesh_text_mutations_are_imported_or_refused_cleanly(tmp_path):
    rng = random.Random(800)
    cube = ("v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\n"
            "v -1 1 1\nf 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 4 7 3\n"
            "f 4 8 7\nf 1 5 8\nf 1 8 4\nf 2 3 7\nf 2 7 6\n").encode()
    for case in range(4):
        path = tmp_path / f"c{case}.obj"
        path.write_bytes(mutate(cube, rng, rounds=2))
        out = tmp_path / f"c{case}.txt"
        code, stdout, err = run(["terrain", "import", path, "--separation", 0.2, "-o", out])
        if code == EXIT_OK:
            assert out.exists()
        else:
            assert code == EXIT_DATA, err
            assert path.name in err and not out.exists()
