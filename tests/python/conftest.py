"""Fixtures of the Python package's tests: real footfall-broker and
footfall-worker processes on free loopback ports, the C `footfall` command to
compare with, and a few terrains.

Binaries: the farm's from $FF_FARM_BIN (default build/bin), the command from
$FOOTFALL_BIN (default the farm's directory's footfall). Each is copied once
for the session (others rebuild build/ while the suite runs). Every wait has
a deadline (`until`); every process is stopped at teardown with SIGTERM and
judged (tests/lib/processes.py: exit 0 or the signal the test sent, no
sanitizer report).

Run: PYTHONPATH=clients/python /usr/bin/python3 -m pytest -q -p no:cacheprovider tests/python
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "clients" / "python"
sys.path.insert(0, str(PACKAGE))
sys.path.insert(0, str(REPO / "tests" / "lib"))
from farmproc import free_port, until  # noqa: E402  (shared with the other suites)
from processes import Processes, sanitizer_reports  # noqa: E402


def _path(variable, default):
    path = Path(os.environ.get(variable, default))
    return path if path.is_absolute() else REPO / path


FARM_BIN = _path("FF_FARM_BIN", REPO / "build" / "bin")
SOURCES = {"footfall": _path("FOOTFALL_BIN", FARM_BIN / "footfall"),
           "footfall-broker": FARM_BIN / "footfall-broker",
           "footfall-worker": FARM_BIN / "footfall-worker"}
BIN = {}


def parallel(function, items, workers=4):
    """[function(item) for item in items], run in threads: most of these tests
    wait on subprocesses, and the sanitizer builds start slowly."""
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(function, items))


def check_stderr(stderr):
    text = stderr.decode("utf-8", "replace") if isinstance(stderr, bytes) else stderr
    assert not sanitizer_reports(text), text


def footfall(args, input=None, check=True, cwd=None, timeout=120):
    """Run the C command; its CompletedProcess (bytes)."""
    result = subprocess.run([str(BIN["footfall"])] + [str(a) for a in args], input=input,
                            capture_output=True, timeout=timeout, cwd=cwd)
    check_stderr(result.stderr)
    if check:
        assert result.returncode == 0, (args, result.returncode, result.stderr.decode())
    return result


def pyfootfall(args, input=None, env=None, cwd=None, timeout=120):
    """Run `python3 -m footfall`; its CompletedProcess (bytes)."""
    environment = dict(os.environ, PYTHONPATH=str(PACKAGE), FOOTFALL_BIN=str(BIN["footfall"]))
    environment.update(env or {})
    return subprocess.run([sys.executable, "-m", "footfall"] + [str(a) for a in args],
                          input=input, capture_output=True, timeout=timeout, env=environment,
                          cwd=cwd)


_MANY = """\
import base64, io, json, sys
from footfall import cli
done = []
for argv in json.loads(sys.stdin.read()):
    out, err = io.BytesIO(), io.BytesIO()
    sys.stdout = io.TextIOWrapper(out, encoding="utf-8", write_through=True)
    sys.stderr = io.TextIOWrapper(err, encoding="utf-8", write_through=True)
    code = cli.main(argv)
    sys.stdout.flush()
    sys.stderr.flush()
    done.append([code, base64.b64encode(out.getvalue()).decode(), err.getvalue().decode()])
sys.__stdout__.write(json.dumps(done))
"""


def pyfootfall_many(arg_lists, timeout=120):
    """[(code, stdout bytes, stderr text)] of `python3 -m footfall ARGS` for
    each list of arguments, run one after another in one interpreter (the
    command's main, its streams captured): for the many quick runs whose
    interpreter start-ups would cost more than the commands themselves.
    Only for commands that neither read stdin nor run the C command."""
    import base64
    environment = dict(os.environ, PYTHONPATH=str(PACKAGE), FOOTFALL_BIN=str(BIN["footfall"]))
    result = subprocess.run([sys.executable, "-c", _MANY], capture_output=True, timeout=timeout,
                            input=json.dumps([[str(a) for a in args] for args in arg_lists]).encode(),
                            env=environment)
    assert result.returncode == 0, result.stderr.decode()
    return [(code, base64.b64decode(out), err) for code, out, err in json.loads(result.stdout)]


@pytest.fixture(scope="session", autouse=True)
def binaries(tmp_path_factory):
    directory = tmp_path_factory.mktemp("bin")
    for name, source in SOURCES.items():
        if not source.is_file():
            pytest.exit(f"{source} does not exist: build it (make; make test builds build/san) or set FF_FARM_BIN / "
                        "FOOTFALL_BIN", returncode=2)
        BIN[name] = directory / name
        shutil.copy2(source, BIN[name])
    os.environ["FOOTFALL_BIN"] = str(BIN["footfall"])  # for LocalEngine in this process
    yield BIN


class Farm:
    """A broker and its workers, as processes on a free loopback port."""

    def __init__(self, directory):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.port = free_port()
        self.endpoint = f"tcp://127.0.0.1:{self.port}"
        self.broker = None
        self.workers = []
        self.processes = Processes(self.directory)

    def _spawn(self, program, args, name):
        return self.processes.spawn([BIN[program], *args], name)

    def start_broker(self, *extra, store="store"):
        self.broker = self._spawn("footfall-broker", [
            "--bind", self.endpoint, "--data", self.directory / store, "--heartbeat", 250,
            "--liveness", 4, *extra], "broker")
        until(lambda: self.status() is not None, 20, "the broker to answer")
        return self

    def start_worker(self, threads=2):
        self.workers.append(self._spawn("footfall-worker", [
            "--connect", self.endpoint, "--threads", threads, "--heartbeat", 250,
            "--liveness", 4], f"worker{len(self.workers)}"))
        return self

    def status(self):
        result = subprocess.run([str(BIN["footfall"]), "status", "--server", self.endpoint,
                                 "--json", "--timeout", "0.5", "--retries", "0"],
                                capture_output=True, timeout=30)
        return json.loads(result.stdout) if result.returncode == 0 else None

    def wait_for_workers(self, connections, seconds=20):
        def ready():
            s = self.status()
            return s and sum(w["connections"] for w in s["workers"]) >= connections
        until(ready, seconds, f"{connections} worker connections")
        return self

    def stop(self):
        """SIGTERM (after SIGCONT) to every process still running, then judge
        each: raises naming any that ended badly."""
        self.processes.stop()

    def log(self, name):
        return (self.directory / f"{name}.log").read_text(errors="replace")


@pytest.fixture(scope="module")
def farm(tmp_path_factory):
    """A broker and one worker process of two threads, shared by a module."""
    f = Farm(tmp_path_factory.mktemp("farm"))
    try:
        f.start_broker()
        f.start_worker(2)
        f.wait_for_workers(2)
        yield f
    finally:
        f.stop()


@pytest.fixture
def make_farm(tmp_path):
    """make_farm(*broker_options) -> a Farm of this test's own (started broker,
    no workers yet); stopped at teardown."""
    made = []

    def make(*extra):
        f = Farm(tmp_path / f"farm{len(made)}")
        made.append(f)
        return f.start_broker(*extra)
    yield make
    for f in made:
        f.stop()


@pytest.fixture(scope="session")
def terrains(tmp_path_factory, binaries):
    """Generated terrains, shared by the session: hills (20 m, 0.05), fine
    (a 6 m plane at 0.02, for the hexapod and the spider), small (a 4 m plane:
    walks run off it), ball (a sphere)."""
    directory = tmp_path_factory.mktemp("terrains")
    made = {}
    for name, args in {"hills": ["hills", "--size", 20, "--separation", 0.05],
                       "fine": ["plane", "--size", 6, "--separation", 0.02],
                       "small": ["plane", "--size", 4, "--separation", 0.1],
                       "ball": ["sphere", "--size", 2, "--separation", 0.03]}.items():
        path = directory / f"{name}.ffb"
        footfall(["terrain", "gen", *args, "-o", path])
        made[name] = path
    return made


# The engine's own reading of rig files, which footfall.Rig is held to
DUMPER = r"""
#include "ff_buf.h"
#include "ff_rig.h"
#include <stdio.h>
#include <string.h>
int main (int argc, char **argv)
{
    for (int i = 1; i < argc; i++) {
        ff_rig_t rig;
        memset (&rig, 0, sizeof rig);
        ff_err_t err;
        ff_buf_t out;
        ff_buf_init (&out, 0);
        if (ff_rig_load (&rig, argv[i], &err) == 0 && ff_rig_write_json (&rig, &out) == 0)
            fwrite (out.data, 1, out.length, stdout);
        else
            printf ("refused: %s", err.message);
        fputs ("\n=====\n", stdout);
        ff_buf_free (&out);
    }
    return 0;
}
"""


@pytest.fixture(scope="session")
def engine_rig(tmp_path_factory):
    """engine([paths]): for each rig file, the text ff_rig_load then
    ff_rig_write_json make of it, or "refused: " and the engine's message."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    build = Path(os.environ.get("FF_BUILD_DIR", REPO / "build"))
    library = (build if build.is_absolute() else REPO / build) / "lib" / "libfootfall.a"
    if not compiler or not library.is_file():
        pytest.skip(f"needs a C compiler and {library} (make)")
    directory = tmp_path_factory.mktemp("rigdump")
    source, program = directory / "rigdump.c", directory / "rigdump"
    source.write_text(DUMPER)
    subprocess.run([compiler, "-std=c11", "-D_POSIX_C_SOURCE=200809L", "-fno-tree-slp-vectorize",
                    f"-I{REPO / 'engine'}", str(source), str(library), "-lsodium", "-ljansson",
                    "-lassimp", "-lm", "-o", str(program)], check=True, capture_output=True,
                   timeout=120)

    def engine(paths):
        result = subprocess.run([str(program)] + [str(p) for p in paths], capture_output=True,
                                text=True, timeout=120, check=True)
        return result.stdout.split("\n=====\n")[:len(paths)]
    return engine
