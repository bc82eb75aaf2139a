"""`python3 -m footfall` prints what the C `footfall` prints: the same output,
messages and exit codes, on the same farm."""

import json

import pytest

from conftest import footfall, parallel, pyfootfall, pyfootfall_many
from footfall.cli_help import PAGES


def c_outcome(args, input=None, cwd=None):
    """The C command's (code, stdout, stderr text)."""
    c = footfall(args, input=input, check=False, cwd=cwd)
    return c.returncode, c.stdout, c.stderr.decode()


def both(args, input=None, cwd=None):
    """The Python command's and the C command's (code, stdout, stderr)."""
    py = pyfootfall(args, input=input, cwd=cwd)
    return (py.returncode, py.stdout, py.stderr.decode()), c_outcome(args, input, cwd)


def same(args, input=None, cwd=None):
    py, c = both(args, input, cwd)
    assert py == c, args
    return py


@pytest.mark.parametrize("fmt", ["json", "mel", "csv"])
def test_walk_on_a_farm_prints_what_the_c_command_prints(farm, terrains, fmt):
    code, out, err = same(["walk", "--terrain", terrains["hills"], "--rig", "spider", "--steps",
                           6, "--turn=2.5", "--format", fmt, "--server", farm.endpoint])
    assert code == 0 and out
    local = footfall(["walk", "--terrain", terrains["hills"], "--rig", "spider", "--steps", 6,
                      "--turn=2.5", "--format", fmt]).stdout
    assert out == local


def test_walk_options_output_files_and_strict(farm, terrains, tmp_path):
    route = tmp_path / "route.json"
    route.write_text(json.dumps([[1, 0, 3], [3, 0, 5]]))
    args = ["walk", "--terrain", terrains["hills"], "--rig", "quadruped", "--path", route,
            "--at", "0,0.6,-2", "--facing", "0.2,0,1", "--server", farm.endpoint]
    py = pyfootfall(args + ["-o", tmp_path / "py.anim"])
    c = footfall(args + ["-o", tmp_path / "c.anim"])
    assert py.returncode == 0 and py.stdout == c.stdout == b""
    assert (tmp_path / "py.anim").read_bytes() == (tmp_path / "c.anim").read_bytes()
    code, out, err = same(["walk", "--terrain", terrains["small"], "--rig", "biped", "--steps",
                           30, "--strict", "--server", farm.endpoint])
    assert code == 65 and "warning" in err and "--strict" in err


def test_numbers_read_as_the_c_command_reads_them(farm, terrains):
    code, out, err = same(["walk", "--terrain", terrains["hills"], "--rig", "biped", "--steps",
                           " 2", "--fps", " 30", "--at", "0.5, 1, 0x1p-1", "--turn", "+.5e1",
                           "--server", farm.endpoint])
    assert code == 0 and b'"fps": 30' in out


@pytest.mark.parametrize("options", [["--style", "thesis"],
                                     ["--style=natural", "--key-tolerance", " 0x1p-6"],
                                     ["--key-tolerance=0"]])
def test_the_style_and_key_tolerance_options_are_the_c_commands(farm, terrains, options):
    args = ["walk", "--terrain", terrains["hills"], "--rig", "quadruped", "--steps", 5,
            *options, "--format", "anim"]
    code, out, err = same(args + ["--server", farm.endpoint])
    assert code == 0 and out == footfall(args).stdout


def test_walk_without_a_server_runs_the_c_command(terrains):
    args = ["walk", "--terrain", terrains["hills"], "--rig", "biped", "--steps", 3]
    assert pyfootfall(args).stdout == footfall(args).stdout


def test_a_machine_without_the_c_build(farm, terrains, tmp_path):
    """The package alone (copied out of the repository, so no build/bin
    beside it), no $FOOTFALL_BIN, no footfall on PATH: the farm commands
    work, the others say what they need."""
    import shutil
    import subprocess
    import sys
    from conftest import PACKAGE
    shutil.copytree(PACKAGE / "footfall", tmp_path / "site" / "footfall")

    def run(*args):
        result = subprocess.run([sys.executable, "-m", "footfall", *map(str, args)],
                                env={"PYTHONPATH": str(tmp_path / "site"), "PATH": "/usr/bin:/bin"},
                                capture_output=True, timeout=60, cwd=tmp_path)
        return result.returncode, result.stdout, result.stderr.decode()
    walk = ["walk", "--terrain", terrains["hills"], "--rig", "biped", "--steps", 3]
    assert run(*walk, "--server", farm.endpoint)[:2] == (0, footfall(walk).stdout)
    code, out, err = run(*walk)
    assert code == 69 and "no --server ENDPOINT given, and no C footfall command" in err
    code, out, err = run("terrain", "info", terrains["small"])
    assert code == 69 and "'terrain' needs the C footfall command" in err
    assert run("rig", "template", "hexapod")[:2] == (0, footfall(["rig", "template",
                                                                  "hexapod"]).stdout)


def test_walk_without_a_server_or_a_c_command_says_so(terrains, tmp_path):
    result = pyfootfall(["walk", "--terrain", terrains["hills"], "--rig", "biped"],
                        env={"FOOTFALL_BIN": str(tmp_path / "none"), "PATH": "/usr/bin:/bin"})
    assert result.returncode == 69
    assert b"no --server ENDPOINT given, and no C footfall command" in result.stderr


def test_query_on_a_farm_answers_line_for_line(farm, terrains, tmp_path):
    lines = "\n".join([
        '{"op":"snap","p":[0,0,0]}', '{"op":"snap","p":[0.1,0.5,0.1]}',
        '{"op":"next","from":[0.075,0,0.075],"dir":[0,0,1],"length":0.5}', '',
        '{"op":"next","from":[0,5,0],"dir":[0,0,1],"length":0.5}', '{"op":"snap","p":[0,0]}',
        '{"op":"jump"}', '{"op":"snap","p":[0,0,0],"x":1}', '[1]', '{"p":[1,2,3]}',
        '{"op":"next","from":[0,0,0],"dir":[0,1,0],"length":1}',
        '{"op":"normal","p":[1e20,0,0]}', '{"op":"snap","p":[0,"a",0]}',
        '{"op":"next","from":[0,0,0],"dir":[0,0,1]}',
        '{"op":"next","from":[0,0,0],"dir":[0,0,1],"length":"x"}',
        '{"op":"next","from":[0,0,0],"dir":[0,0,1],"length":1,"reach":-1}',
        '{"op":"normal","p":[0.3,0,0.2]}\r', " " * 70000, '{"op":"snap","p":[1,0,1]}']) + "\n"
    path = tmp_path / "q.jsonl"
    path.write_text(lines)
    args = ["query", "--terrain", terrains["fine"], "--server", farm.endpoint]
    code, out, err = same(args + ["--input", path])
    assert code == 65 and out.count(b"\n") == 18 and "queries failed" in err
    assert same(args, input=lines.encode()) == (code, out, err)  # a pipe: one at a time
    local = footfall(["query", "--terrain", terrains["fine"], "--input", path], check=False)
    assert out == local.stdout


def test_upload_says_what_it_did(farm, tmp_path):
    path = tmp_path / "upload-me.ffb"
    footfall(["terrain", "gen", "hills", "--size", 2, "--seed", 99, "-o", path])
    first = pyfootfall(["upload", path, "--server", farm.endpoint])
    assert first.returncode == 0 and first.stdout.decode().endswith(f" {path} (uploaded)\n")
    code, out, err = same(["upload", path, "--server", farm.endpoint])
    assert code == 0 and out.decode().endswith("(already in the farm's store)\n")
    assert out.split()[0] == first.stdout.split()[0]


def test_status_as_a_table_and_as_json(farm):
    py = pyfootfall(["status", "--server", farm.endpoint, "--json"])
    c = footfall(["status", "--server", farm.endpoint, "--json"])
    mine, theirs = json.loads(py.stdout), json.loads(c.stdout)
    assert list(mine) == list(theirs) and mine["broker"]["endpoint"] == farm.endpoint
    assert [w["worker"] for w in mine["workers"]] == [w["worker"] for w in theirs["workers"]]
    table = pyfootfall(["status", "--server", farm.endpoint]).stdout.decode().splitlines()
    expected = footfall(["status", "--server", farm.endpoint]).stdout.decode().splitlines()
    assert table[0].startswith("broker    ") and len(table) == len(expected)
    assert table[4:] == expected[4:] or table[4].split() == expected[4].split()


def test_batch_writes_the_same_outputs_and_summary(farm, terrains, tmp_path):
    jobs = tmp_path / "jobs.jsonl"
    lines = [
        {"terrain": str(terrains["hills"]), "rig": "biped", "out": "a.mel", "steps": 7},
        {"terrain": str(terrains["hills"]), "rig": "spider", "steps": 5, "turn": 3},
        {"terrain": str(terrains["hills"]), "rig": "quadruped", "format": "csv",
         "path": [[1, 0, 3], [3, 0, 5]]},
        {"terrain": str(terrains["hills"]), "rig": "biped", "steps": 1.5},
        {"terrain": str(terrains["hills"]), "rig": "nosuch.json"},
        {"terrain": str(terrains["hills"]), "rig": "biped", "out": "../x"},
        {"terrain": str(terrains["hills"]), "rig": "biped", "fps": 5000, "out": "bad.json"},
        [1],
        {"terrain": str(terrains["hills"]), "rig": "biped", "format": "xml"},
        {"terrain": str(terrains["hills"]), "rig": "hexapod", "steps": 4, "at": [0, 0.1, 0]},
        {"terrain": str(terrains["hills"]), "rig": "biped", "steps": 3, "style": "thesis"},
        {"terrain": str(terrains["hills"]), "rig": "biped", "steps": 3, "style": "natural",
         "key_tolerance": 0.004, "format": "mel"},
        {"terrain": str(terrains["hills"]), "rig": "biped", "style": "brisk"},
        {"terrain": str(terrains["hills"]), "rig": "biped", "style": ["thesis"]},
        {"terrain": str(terrains["hills"]), "rig": "biped", "key_tolerance": -1, "out": "k.json"},
    ]
    jobs.write_text("\n".join(json.dumps(line) for line in lines) + "\n\n")
    # the C command first: a Python run after it with the same derived ids is
    # a conflict the Python command works round (the C one would not)
    c = footfall(["batch", jobs, "--server", farm.endpoint, "-o", tmp_path / "c"], check=False)
    py = pyfootfall(["batch", jobs, "--server", farm.endpoint, "-o", tmp_path / "py"])
    assert py.returncode == c.returncode == 65
    written = sorted(p.name for p in (tmp_path / "c").iterdir())
    assert sorted(p.name for p in (tmp_path / "py").iterdir()) == written and len(written) == 6
    for name in written:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "c" / name).read_bytes()
    summary = py.stderr.decode().splitlines()
    assert summary[0] == "footfall batch: 15 jobs: 6 written, 0 skipped (already there), " \
                         "9 failed"
    assert summary == c.stderr.decode().splitlines()[: len(summary)] or \
        [s.split(":")[0] for s in summary] == [s.split(":")[0] for s in
                                               c.stderr.decode().splitlines()]
    # the new keys' refusals, word for word in both
    for number, message in ((13, "\"style\": 'brisk' is not natural or thesis"),
                            (14, '"style" is not a job key, or not of its type'),
                            (15, "bad_request: params: key_tolerance: -1 is outside [0, 1000]")):
        for run in (py, c):
            rows = [r for r in run.stderr.decode().splitlines() if r.startswith(f"  line {number}")]
            assert len(rows) == 1 and rows[0].endswith(": " + message), (number, rows)
    again = pyfootfall(["batch", jobs, "--server", farm.endpoint, "-o", tmp_path / "py"])
    assert b"0 written, 6 skipped (already there), 9 failed" in again.stderr


def test_batch_reads_usd_names_as_the_walk_command_does(farm, terrains, tmp_path):
    """out "w.usd" is USD text (usda), "w.usdz" a failed job saying why, in
    both commands."""
    jobs = tmp_path / "jobs.jsonl"
    lines = [{"terrain": str(terrains["hills"]), "rig": "biped", "out": "w.usd", "steps": 3},
             {"terrain": str(terrains["hills"]), "rig": "biped", "out": "w.usdz", "steps": 3}]
    jobs.write_text("".join(json.dumps(line) + "\n" for line in lines))
    c = footfall(["batch", jobs, "--server", farm.endpoint, "-o", tmp_path / "c"], check=False)
    py = pyfootfall(["batch", jobs, "--server", farm.endpoint, "-o", tmp_path / "py"])
    assert py.returncode == c.returncode == 65
    for directory in ("c", "py"):
        assert sorted(p.name for p in (tmp_path / directory).iterdir()) == ["w.usd"]
    usd = (tmp_path / "c" / "w.usd").read_bytes()
    assert usd.startswith(b"#usda 1.0\n") and (tmp_path / "py" / "w.usd").read_bytes() == usd
    for run in (c, py):
        assert b"'w.usdz': Footfall writes USD as text, in a .usda or .usd file" in run.stderr


def test_rig_templates_are_the_c_commands():
    runs = [["rig", "template", kind, *scale] for kind in ("biped", "quadruped", "hexapod",
                                                           "spider") for scale in ([], ["--scale=0.25"])]
    for args, py, c in zip(runs, pyfootfall_many(runs), parallel(c_outcome, runs)):
        assert py == c and py[0] == 0, args


def test_every_command_has_help():
    pages = sorted(PAGES)
    words = [page.split() if page != "footfall" else [] for page in pages]
    runs = [w + ["--help"] for w in words] + [["help"] + w for w in words if w] + \
        [["walk", "--help", "--steps", "x"], ["rig", "template", "-h"]]
    outcomes = pyfootfall_many(runs)
    for page, (code, out, err) in zip(pages, outcomes):
        assert code == 0 and out.decode() == PAGES[page] and err == "", page
        assert out.startswith(b"footfall")
    for w, (code, out, err) in zip([w for w in words if w], outcomes[len(pages):]):
        assert (code, out.decode()) == (0, PAGES[" ".join(w)])
    assert outcomes[-2][:2] == (0, PAGES["walk"].encode())  # --help before a bad value wins
    assert outcomes[-1][:2] == (0, PAGES["rig template"].encode())
    assert set(PAGES) >= {"walk", "query", "upload", "status", "batch", "rig template"}


def test_help_and_rig_templates_need_neither_numpy_nor_zeromq():
    """They are what a Maya or Blender start-up, or a quick script, runs:
    numpy and ZeroMQ are imported only for a terrain or a farm."""
    import subprocess
    import sys
    from conftest import PACKAGE
    script = ("import io, sys\nfrom footfall import cli\nimport footfall\n"
              "for argv in (['--help'], ['walk', '--help'], ['batch', '--help'],\n"
              "             ['rig', 'template', 'spider']):\n"
              "    sys.stdout = io.TextIOWrapper(io.BytesIO())\n"
              "    assert cli.main(argv) == 0\n"
              "sys.__stdout__.write(' '.join(m for m in ('numpy', 'zmq') if m in sys.modules))\n")
    result = subprocess.run([sys.executable, "-c", script], env={"PYTHONPATH": str(PACKAGE)},
                            capture_output=True, timeout=60)
    assert result.returncode == 0 and result.stdout == b"", result.stderr


def test_no_command_prints_the_manual_on_stderr():
    runs = [[], ["rig"]]
    for (code, out, err), page, c in zip(pyfootfall_many(runs), ("footfall", "rig"),
                                        map(c_outcome, runs)):
        assert code == c[0] == 64 and out == c[1] == b"" and err == PAGES[page]


USAGE_ERRORS = [
    ["bogus"], ["help", "nothing"], ["rig", "foo"], ["rig", "template"],
    ["rig", "template", "dog"], ["rig", "template", "biped", "--scale", "0"],
    ["rig", "template", "biped", "--scale", "x"], ["rig", "template", "biped", "--bad"],
    ["upload"], ["upload", "x.ffb"], ["status"], ["status", "--server"], ["batch"],
    ["batch", "j.jsonl", "--server", "tcp://127.0.0.1:1"],
    ["walk", "--rig", "biped", "--server", "tcp://127.0.0.1:1"],
    ["walk", "--terrain", "t", "--server", "tcp://127.0.0.1:1"],
    ["walk", "--terrain", "t", "--rig", "biped", "--steps", "x"],
    ["walk", "--terrain", "t", "--rig", "biped", "--steps", "\u0663"],  # an Arabic-Indic 3
    ["walk", "--terrain", "t", "--rig", "biped", "--steps", "200000"],
    ["walk", "--terrain", "t", "--rig", "biped", "--fps", "0"],
    ["walk", "--terrain", "t", "--rig", "biped", "--step-length", "0"],
    ["walk", "--terrain", "t", "--rig", "biped", "--at", "1,2"],
    ["walk", "--terrain", "t", "--rig", "biped", "--turn=abc"],
    ["walk", "--terrain", "t", "--rig", "biped", "--bogus"],
    ["walk", "--terrain", "t", "--rig", "biped", "--steps"],
    ["walk", "--terrain", "t", "--rig", "biped", "extra"],
    ["walk", "--terrain", "t", "--rig", "biped", "--format", "xml"],
    ["walk", "--terrain", "t", "--rig", "biped", "--style", "brisk"],
    ["walk", "--terrain", "t", "--rig", "biped", "--style", "Thesis"],
    ["walk", "--terrain", "t", "--rig", "biped", "--style"],
    ["walk", "--terrain", "t", "--rig", "biped", "--key-tolerance", "2000"],
    ["walk", "--terrain", "t", "--rig", "biped", "--key-tolerance", "-1e-9"],
    ["walk", "--terrain", "t", "--rig", "biped", "--key-tolerance", "nan"],
    ["walk", "--terrain", "t", "--rig", "biped", "--key-tolerance", "1mm"],
    ["walk", "--terrain", "t", "--rig", "biped", "--timeout", "0", "--server", "x"],
    ["walk", "--terrain", "t", "--rig", "biped", "--retries", "101", "--server", "x"],
    ["walk", "--terrain", "t", "--rig", "biped", "--server", "nonsense"],
    ["query", "--server", "tcp://127.0.0.1:1"],
    ["query", "--terrain", "t", "extra", "--server", "tcp://127.0.0.1:1"],
]


def test_usage_errors_are_the_c_commands():
    mine, theirs = pyfootfall_many(USAGE_ERRORS), parallel(c_outcome, USAGE_ERRORS)
    different = [(args, py, c) for args, py, c in zip(USAGE_ERRORS, mine, theirs) if py != c]
    assert not different
    assert all(py[0] == 64 and py[1] == b"" for py in mine)


def test_farm_errors_are_the_c_commands(farm, terrains, tmp_path, free_endpoint):
    small = terrains["small"]
    cases = [args + ["--server", farm.endpoint] for args in (
        ["walk", "--terrain", tmp_path / "nosuch.ffb", "--rig", "biped"],
        ["walk", "--terrain", small, "--rig", tmp_path / "nosuch.json"],
        ["walk", "--terrain", small, "--rig", "biped", "--path", tmp_path / "nosuch"],
        ["walk", "--terrain", small, "--rig", "biped", "-o", tmp_path / "no" / "dir.json"],
        ["upload", tmp_path / "nosuch.ffb"],
        ["batch", tmp_path / "nosuch.jsonl", "-o", tmp_path / "out"],
        ["batch", tmp_path, "-o", tmp_path / "out"])]
    lost = ["walk", "--terrain", small, "--rig", "biped", "--server", free_endpoint,
            "--timeout", "0.2", "--retries", "1"]
    outcomes = parallel(both, cases + [lost])
    for args, (py, c) in zip(cases, outcomes):
        assert py == c, args
        assert py[0] in (66, 73) and py[2].startswith("footfall: ")
    py, c = outcomes[-1]
    assert py == c and py[0] == 69 and "no reply from" in py[2]


@pytest.fixture
def free_endpoint():
    from conftest import free_port
    return f"tcp://127.0.0.1:{free_port()}"


def test_commands_it_lacks_go_to_the_c_command(terrains):
    code, out, err = same(["terrain", "info", terrains["small"]])
    assert code == 0 and json.loads(out)["points"] == 1600
