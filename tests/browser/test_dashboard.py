"""footfall-broker --http's status page in headless Chromium (Debian's,
driven by playwright-core: tests/browser/dashboard.mjs).

A broker with the dashboard and no worker: the page shows 0 workers; a
worker starts and the page, refreshing by itself, shows 1 (waited for with
a deadline, no reload) with its --name, host and pid; a second worker, 2; four walks through the farm,
and the page counts 4 jobs done at a rate above 0. Meanwhile the page logs no
console error and asks nothing of any origin but its broker's. A
screenshot is kept in build/test-artifacts/dashboard.png.
"""

import json
import os
import re
import select
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "lib"))
from farmproc import free_port, until  # noqa: E402
import processes  # noqa: E402

NODE = os.environ.get("FF_NODE", "/usr/bin/node")
SCRIPT = REPO / "tests" / "browser" / "dashboard.mjs"
BUILD = Path(os.environ.get("FF_BUILD_DIR", REPO / "build"))
BIN = Path(os.environ.get("FF_FARM_BIN", BUILD / "bin"))
FOOTFALL = Path(os.environ.get("FOOTFALL_BIN", BIN / "footfall"))
ARTIFACTS = (BUILD if BUILD.is_absolute() else REPO / BUILD) / "test-artifacts"
LINE_TIMEOUT = 40  # for one line from the browser script (a browser start is most of it)


class Processes(processes.Processes):
    """The broker, its workers and the browser script: stopped with SIGTERM
    at teardown and judged (tests/lib/processes.py)."""

    def log(self, name):
        return self.log_path(name).read_text(errors="replace")


@pytest.fixture
def processes(tmp_path):
    for program in ("footfall-broker", "footfall-worker"):
        if not (BIN / program).is_file():
            pytest.fail(f"{BIN / program} must be built (make)")
    p = Processes(tmp_path)
    yield p
    p.stop()


def read_event(process):
    """The browser script's next JSON line, within LINE_TIMEOUT."""
    ready, _, _ = select.select([process.stdout], [], [], LINE_TIMEOUT)
    if not ready:
        pytest.fail(f"dashboard.mjs said nothing for {LINE_TIMEOUT} s")
    line = process.stdout.readline()
    if not line:
        pytest.fail("dashboard.mjs ended without a word")
    return json.loads(line)


def tell(process, order):
    process.stdin.write(order + "\n")
    process.stdin.flush()


def footfall(args):
    result = subprocess.run([str(FOOTFALL)] + [str(a) for a in args], capture_output=True,
                            timeout=60)
    assert result.returncode == 0, (args, result.stderr.decode())
    return result


def start_worker(processes, endpoint, name):
    return processes.spawn([BIN / "footfall-worker", "--connect", endpoint, "--threads", 2,
                            "--heartbeat", 250, "--liveness", 4, "--name", name], name)


def test_the_page_shows_the_live_worker_count(processes):
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    processes.spawn([BIN / "footfall-broker", "--bind", endpoint, "--data",
                     processes.directory / "store", "--heartbeat", 250, "--liveness", 4,
                     "--http", "127.0.0.1:0"], "broker")
    found = until(lambda: re.search(r"dashboard on (http://127\.0\.0\.1:\d+/)",
                                    processes.log("broker")), 20, "the dashboard's address")
    url = found.group(1)

    def status():
        with urllib.request.urlopen(url + "status", timeout=5) as response:
            return json.loads(response.read())
    until(lambda: status()["ok"], 10, "/status to answer")

    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    screenshot = ARTIFACTS / "dashboard.png"
    if screenshot.exists():
        screenshot.unlink()
    browser = processes.spawn([NODE, SCRIPT, url, screenshot], "browser", cwd=REPO,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                              handles_term=False)
    first = read_event(browser)
    assert first["event"] == "shown" and first["live"], first
    assert first["workers"] == "0" and first["connections"] == "0", first

    worker0 = start_worker(processes, endpoint, "worker0")
    tell(browser, "expect worker-count 1")
    one = read_event(browser)
    assert one["event"] == "shown", one
    assert one["updates"] > first["updates"]  # the page refreshed itself, no reload
    assert len(status()["workers"]) == 1
    # who it is: its --name, host and pid, as the worker reports them
    [reported] = status()["workers"]
    assert reported["name"] == "worker0" and reported["pid"] == worker0.pid
    assert reported["host"] == re.sub(r"[^A-Za-z0-9_.-]", "_", socket.gethostname())[:64]
    tell(browser, f"expect-row workers worker0 {reported['host']} {reported['pid']}")
    assert read_event(browser)["event"] == "shown"

    start_worker(processes, endpoint, "worker1")
    until(lambda: len(status()["workers"]) == 2, 20, "the second worker in /status")
    tell(browser, "expect worker-count 2")
    assert read_event(browser)["event"] == "shown"

    # Walks through the farm: the page counts them, and their rate.
    terrain = processes.directory / "small.ffb"
    footfall(["terrain", "gen", "plane", "--size", 4, "--separation", 0.1, "-o", terrain])
    for steps in range(3, 7):
        footfall(["walk", "--terrain", terrain, "--rig", "biped", "--steps", steps, "--server",
                  endpoint])
    tell(browser, "expect jobs-done 4")
    assert read_event(browser)["event"] == "shown"
    tell(browser, "expect-not jobs-rate 0.0")
    rated = read_event(browser)
    assert rated["event"] == "shown" and float(rated["rate"]) > 0, rated

    tell(browser, "done")
    end = read_event(browser)
    assert end["event"] == "end", end
    assert end["errors"] == [], end["errors"]
    assert end["console"] == [], end["console"]
    assert end["refused"] == [], end["refused"]
    browser.wait(timeout=20)
    assert browser.returncode == 0
    assert screenshot.stat().st_size > 10000
    # (how the broker and workers end, and their logs, are judged at teardown)
