"""`python3 -m footfall` prints what the C `footfall` prints: the same output,
messages and exit codes, on the same farm."""

import json
import os
import sys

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
    written = sorted(p.name for p in (tmp_path / "c").iterdir() if p.name[0] != ".")
    assert sorted(p.name for p in (tmp_path / "py").iterdir() if p.name[0] != ".") == written
    assert len(written) == 6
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
        names = sorted(p.name for p in (tmp_path / directory).iterdir())
        assert names == [".footfall-batch.jsonl", "w.usd"]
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
    assert py == c and py[0] == 69 and "refused the connection (attempt 1 of 2)" in py[2]


@pytest.fixture
def free_endpoint():
    from conftest import free_port
    return f"tcp://127.0.0.1:{free_port()}"


def test_commands_it_lacks_go_to_the_c_command(terrains):
    code, out, err = same(["terrain", "info", terrains["small"]])
    assert code == 0 and json.loads(out)["points"] == 1600


# ---------------------------------------------------------------------------
# The batch keeps its promises (issue 15), the C and the Python command alike

@pytest.mark.parametrize("command", ["c", "python"])
def test_a_broker_gone_mid_batch_ends_the_batch_within_its_attempts(make_farm, terrains,
                                                                    tmp_path, command):
    """The broker SIGTERMed with jobs in flight and more waiting: the batch
    gives up one timeout x attempts after the broker's last reply (not that
    for each job or each window of jobs), says why once, and exits 69 with
    the summary."""
    import signal
    import subprocess
    import time
    from conftest import BIN, PACKAGE, until
    import re
    farm = make_farm()
    farm.start_worker(1)
    farm.wait_for_workers(1)
    # 50 windows of 4 jobs: a batch that let each window wait out its 4 s
    # of attempts would take 200 s
    count = 200
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("".join(json.dumps({"terrain": str(terrains["hills"]), "rig": "biped",
                                        "out": f"w{i}.csv", "steps": 100 + i % 50}) + "\n"
                            for i in range(count)))
    out = tmp_path / "out"
    program = [str(BIN["footfall"])] if command == "c" else [sys.executable, "-m", "footfall"]
    batch = subprocess.Popen(program + ["batch", str(jobs), "--server", farm.endpoint, "-o",
                                        str(out), "--in-flight", "4", "--timeout", "2",
                                        "--retries", "1"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             env=dict(os.environ, PYTHONPATH=str(PACKAGE)))
    try:
        until(lambda: out.exists() and len(list(out.glob("*.csv"))) >= 1, 60,
              "the first output")
        farm.broker.send_signal(signal.SIGTERM)
        gone = time.monotonic()
        stdout, stderr = batch.communicate(timeout=60)
        took = time.monotonic() - gone
    finally:
        if batch.poll() is None:
            batch.kill()
            batch.wait()
    err = stderr.decode()
    assert batch.returncode == 69, err
    assert err.count("has answered nothing for") == 1, err
    why = [row for row in err.splitlines() if "has answered nothing for" in row][0]
    assert farm.endpoint in why and "giving up" in why, why
    # the batch's own measure of the silence: 2 s x 2 attempts, give or take
    # a wait's granularity (at most a second); and the whole ending far from
    # the 200 s of windows waiting in turn, even on a loaded machine
    silence = float(re.search(r"has answered nothing for ([0-9.]+) s", why).group(1))
    assert 4.0 <= silence < 5.5, why
    assert took < 30, (took, err)
    summary = [row for row in err.splitlines() if row.startswith("footfall batch: ")]
    assert len(summary) == 1 and summary[0].startswith(f"footfall batch: {count} jobs: "), err
    written = len(list(out.glob("*.csv")))
    assert f"{written} written, 0 skipped (already there), {count - written} failed" \
        in summary[0], err
    assert 0 < written < count


def test_a_missing_or_unreadable_terrain_fails_its_lines_alone(farm, terrains, tmp_path):
    """Relative paths are the jobs file's directory's; a terrain that is not
    there, or not a terrain, fails the lines naming it, with the file and the
    reason, and the other lines run: the same in C and Python."""
    import shutil
    here = tmp_path / "jobs"
    here.mkdir()
    shutil.copy(terrains["hills"], here / "hills.ffb")
    (here / "bad.ffb").write_text("garbage\n")
    jobs = here / "jobs.jsonl"
    jobs.write_text("".join(json.dumps(line) + "\n" for line in [
        {"terrain": "nosuch.ffb", "rig": "biped", "out": "a.json"},
        {"terrain": "hills.ffb", "rig": "biped", "out": "b.json", "steps": 3},
        {"terrain": "bad.ffb", "rig": "biped", "out": "c.json"},
        {"terrain": "nosuch.ffb", "rig": "biped", "out": "d.json"},
        {"terrain": str(here / "hills.ffb"), "rig": "quadruped", "out": "e.mel", "steps": 2},
    ]))
    runs = {}
    for name in ("c", "py"):
        run = footfall if name == "c" else pyfootfall
        result = run(["batch", "jobs/jobs.jsonl", "--server", farm.endpoint, "-o",
                      tmp_path / name], cwd=tmp_path, **({"check": False} if name == "c" else {}))
        runs[name] = (result.returncode, result.stderr.decode().splitlines())
        assert sorted(p.name for p in (tmp_path / name).iterdir()) == [
            ".footfall-batch.jsonl", "b.json", "e.mel"]
    assert runs["c"] == runs["py"]
    code, err = runs["c"]
    assert code == 65
    assert err[0] == "footfall batch: 5 jobs: 2 written, 0 skipped (already there), 3 failed"
    assert err[1] == "  line 1: terrain: jobs/nosuch.ffb: No such file or directory"
    assert err[2].startswith("  line 3: terrain: jobs/bad.ffb:1: ")
    assert err[3] == "  line 4: terrain: jobs/nosuch.ffb: No such file or directory"
    for name in ("b.json", "e.mel"):
        assert (tmp_path / "c" / name).read_bytes() == (tmp_path / "py" / name).read_bytes()


def test_a_changed_job_is_made_again_and_an_unchanged_one_skipped(farm, terrains, tmp_path):
    """The manifest beside the outputs (DIR/.footfall-batch.jsonl) records
    what made each: a line changed ("steps": 12 -> 4) is made again, the
    others skipped; an output there without its entry is made again. The C
    and the Python command read and write the same manifest."""
    hills = str(terrains["hills"])
    jobs = tmp_path / "jobs.jsonl"

    def write(steps):
        jobs.write_text("".join(json.dumps(line) + "\n" for line in [
            {"terrain": hills, "rig": "biped", "out": "a.json", "steps": steps},
            {"terrain": hills, "rig": "biped", "out": "b.mel", "steps": 3, "turn": 2.5},
            {"terrain": hills, "rig": "quadruped", "steps": 2, "at": [0, 0.1, 0]}]))

    def summary(result):
        rows = [r for r in result.stderr.decode().splitlines() if r.startswith("footfall batch: ")]
        assert len(rows) == 1, result.stderr.decode()
        return rows[0]

    for first, second in (("c", "py"), ("py", "c")):
        out = tmp_path / first
        run = {"c": lambda args: footfall(args, check=False), "py": pyfootfall}
        args = ["batch", jobs, "--server", farm.endpoint, "-o", out]
        write(12)
        made = run[first](args)
        assert made.returncode == 0, made.stderr.decode()
        assert summary(made) == "footfall batch: 3 jobs: 3 written, 0 skipped (already there), " \
                                "0 failed"
        manifest = [json.loads(row) for row in (out / ".footfall-batch.jsonl").read_text()
                    .splitlines()]
        assert {"a.json", "b.mel"} <= {e["out"] for e in manifest} and len(manifest) == 3
        assert all(set(e) == {"out", "request", "terrain", "engine"} for e in manifest)
        a = [e for e in manifest if e["out"] == "a.json"][0]
        assert json.loads(a["request"])["steps"] == 12 and a["terrain"] in a["request"]
        assert a["engine"] == farm.status()["broker"]["version"]
        # the other command, the same jobs: nothing to do
        same = run[second](args)
        assert same.returncode == 0 and summary(same).endswith(
            ": 0 written, 3 skipped (already there), 0 failed"), same.stderr.decode()
        # a changed line is made again, and its output is the new job's
        write(4)
        changed = run[second](args)
        assert summary(changed).endswith(": 1 written, 2 skipped (already there), 0 failed")
        expected = footfall(["walk", "--terrain", hills, "--rig", "biped", "--steps", 4]).stdout
        assert (out / "a.json").read_bytes() == expected
        # an output whose entry is not there (made by hand, or by an older
        # batch) is not trusted
        (out / ".footfall-batch.jsonl").write_text("not an entry\n")
        again = run[first](args)
        assert summary(again).endswith(": 3 written, 0 skipped (already there), 0 failed")
        assert "line 1 is not an entry" in again.stderr.decode()
        assert run[second](args).returncode == 0


def test_a_job_cannot_write_over_the_manifest(farm, terrains, tmp_path):
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text(json.dumps({"terrain": str(terrains["hills"]), "rig": "biped",
                                "out": ".footfall-batch.jsonl"}) + "\n")
    for run, name in ((lambda a: footfall(a, check=False), "c"), (pyfootfall, "py")):
        result = run(["batch", jobs, "--server", farm.endpoint, "-o", tmp_path / name])
        assert result.returncode == 65
        assert result.stderr.decode().splitlines()[1] == \
            "  line 1: \"out\": '.footfall-batch.jsonl' is the batch's manifest"


@pytest.mark.parametrize("command", ["c", "python"])
def test_an_interrupted_batch_ends_with_its_summary(make_farm, terrains, tmp_path, command):
    """^C (SIGINT) mid-batch: what is written stays written (and recorded),
    what is not done fails as not done, the summary is printed and the exit
    code is 130."""
    import signal
    import subprocess
    from conftest import BIN, PACKAGE, until
    farm = make_farm()
    farm.start_worker(1)
    farm.wait_for_workers(1)
    count = 40
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("".join(json.dumps({"terrain": str(terrains["hills"]), "rig": "biped",
                                        "out": f"w{i}.csv", "steps": 400 + i}) + "\n"
                            for i in range(count)))
    out = tmp_path / "out"
    program = [str(BIN["footfall"])] if command == "c" else [sys.executable, "-m", "footfall"]
    batch = subprocess.Popen(program + ["batch", str(jobs), "--server", farm.endpoint, "-o",
                                        str(out), "--in-flight", "2"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             env=dict(os.environ, PYTHONPATH=str(PACKAGE)))
    try:
        until(lambda: out.exists() and len(list(out.glob("*.csv"))) >= 1, 60,
              "the first output")
        batch.send_signal(signal.SIGINT)
        stdout, stderr = batch.communicate(timeout=30)
    finally:
        if batch.poll() is None:
            batch.kill()
            batch.wait()
    err = stderr.decode()
    assert batch.returncode == 130, err
    rows = err.splitlines()
    why = [row for row in rows if "interrupted;" in row]
    written = len(list(out.glob("*.csv")))
    assert why == [f"footfall: batch: interrupted; {count - written} jobs not done"], err
    summary = [row for row in rows if row.startswith("footfall batch: ")]
    assert summary == [f"footfall batch: {count} jobs: {written} written, 0 skipped (already "
                       f"there), {count - written} failed"], err
    assert sum(row.endswith(": not done: interrupted") for row in rows) == count - written
    recorded = (out / ".footfall-batch.jsonl").read_text().splitlines()
    assert len(recorded) == written
