"""footfall serve: a broker and worker threads in one process, for an artist
without a farm. Started for real on a free loopback port; every wait has a
deadline; the process is stopped at teardown with SIGTERM and judged
(tests/lib/processes.py) whatever happens."""

import json
import signal
import subprocess

import pytest

from conftest import FOOTFALL, Processes, free_port, run, until


class Serve:
    def __init__(self, directory, *extra, expected=(0,)):
        self.endpoint = f"tcp://127.0.0.1:{free_port()}"
        self.store = directory / "store"
        self.processes = Processes(directory)
        self.process = self.processes.spawn(
            [FOOTFALL, "serve", "--bind", self.endpoint, "--data", self.store, *extra],
            f"serve-{self.endpoint.rsplit(':', 1)[1]}", expected=expected)
        self.log_path = self.process.log_path

    def status(self):
        result = subprocess.run([str(FOOTFALL), "status", "--server", self.endpoint, "--json",
                                 "--timeout", "0.5", "--retries", "0"],
                                capture_output=True, timeout=30)
        return json.loads(result.stdout) if result.returncode == 0 else None

    def threads(self):
        s = self.status()
        return s and sum(w["threads"] for w in s["workers"] if w.get("threads"))

    def stop(self, sig=signal.SIGINT):
        self.process.send_signal(sig)
        return self.process.wait(timeout=30)

    def log(self):
        return self.log_path.read_text(errors="replace")

    def close(self):
        self.processes.stop()


@pytest.fixture
def serve(tmp_path):
    made = []

    def start(*extra, expected=(0,)):
        s = Serve(tmp_path, *extra, expected=expected)
        made.append(s)
        return s
    yield start
    for s in made:
        s.close()


def test_serve_runs_walks_like_in_process_and_stops_cleanly_on_interrupt(serve, terrains,
                                                                         tmp_path):
    s = serve("--workers", 2)
    until(lambda: s.threads() == 2, 20, "serve's 2 worker threads to report")
    walk = ["walk", "--terrain", terrains["hills"], "--rig", "biped", "--steps", 10]
    local = run(walk).stdout
    remote = run(walk + ["--server", s.endpoint, "--timeout", 20]).stdout
    assert remote == local
    assert s.status()["jobs"]["done"] >= 1
    assert s.stop(signal.SIGINT) == 0
    assert "stopped" in s.log()
    # The store outlives the process: the terrain is there by its id.
    info = json.loads(run(["terrain", "info", terrains["hills"]]).stdout)
    assert any(info["id"] in p.name for p in s.store.rglob("*")), list(s.store.rglob("*"))


def test_serve_stops_on_sigterm_with_exit_0(serve):
    s = serve("--workers", 1)
    until(lambda: s.threads() == 1, 20, "serve's worker thread to report")
    assert s.stop(signal.SIGTERM) == 0


def test_a_second_serve_on_the_same_endpoint_is_a_clear_error(serve):
    first = serve("--workers", 1)
    until(lambda: first.status() is not None, 20, "the first serve to answer")
    second = serve("--bind", first.endpoint, "--workers", 1, expected=(69,))
    assert second.process.wait(timeout=30) == 69   # EX_UNAVAILABLE
    assert first.endpoint.split(":")[-1] in second.log()
    assert first.status() is not None


@pytest.mark.parametrize("args, named", [
    (["--workers", "0"], "--workers"),
    (["--workers", "lots"], "--workers"),
    (["--cache-mb", "-3"], "--cache-mb"),
    (["--frobnicate"], "--frobnicate"),
    (["extra"], "extra"),
])
def test_bad_serve_options_are_usage_errors_naming_the_option(args, named):
    result = run(["serve", *args], check=False, timeout=30)
    assert result.returncode == 64, result.stderr
    assert named in result.stderr.decode()


def test_a_walk_past_a_turn_comes_back_from_the_farm_with_its_terrain(serve, tmp_path):
    """walk --server --with-terrain reads the farm's walk JSON back to write
    it here: the spider's walk round the ball unwraps past 360 degrees, and
    once made the reader refuse it (issue 13). The same file as in-process."""
    ball = tmp_path / "ball.ffb"
    run(["terrain", "gen", "sphere", "--size", 2, "--separation", 0.02, "-o", ball])
    s = serve("--workers", 1)
    until(lambda: s.threads() == 1, 20, "serve's worker thread to report")
    walk = ["walk", "--terrain", ball, "--rig", "spider", "--steps", 200, "--at", "0,1.06,0",
            "--format", "glb", "--with-terrain"]
    local = run(walk).stdout
    remote = run(walk + ["--server", s.endpoint, "--timeout", 30]).stdout
    assert remote == local and local[:4] == b"glTF"
